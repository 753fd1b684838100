//! A factor of a study: its range, its levels and how it is coded.

use serde::{Deserialize, Serialize};

/// How a factor is spaced between its bounds. A log10 factor (Young's
/// modulus) is designed, coded and fitted on the log10 of its value.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Scale {
    #[default]
    Linear,
    Log10,
}

/// A factor: a named input varied between `low` and `high` in natural units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Factor {
    /// Name used in formulas, tables and the simulator (`mu_s`).
    pub name: String,
    /// Human-readable name for charts (`sliding friction`).
    pub label: String,
    /// Unit of the natural value (`-`, `Pa`, `µm`).
    pub unit: String,
    pub low: f64,
    pub high: f64,
    /// Number of levels for level-based designs (>= 2).
    pub levels: usize,
    pub scale: Scale,
}

impl Factor {
    /// A linear factor with three levels (handy for tests and examples).
    pub fn new(name: &str, low: f64, high: f64) -> Self {
        Factor {
            name: name.to_string(),
            label: name.to_string(),
            unit: "-".to_string(),
            low,
            high,
            levels: 3,
            scale: Scale::Linear,
        }
    }

    /// The value the models see: the natural value, or its log10.
    #[inline]
    pub fn to_model(&self, natural: f64) -> f64 {
        match self.scale {
            Scale::Linear => natural,
            Scale::Log10 => natural.log10(),
        }
    }

    /// Inverse of [`Factor::to_model`].
    #[inline]
    pub fn from_model(&self, model: f64) -> f64 {
        match self.scale {
            Scale::Linear => model,
            Scale::Log10 => 10f64.powf(model),
        }
    }

    /// Bounds on the model scale.
    pub fn model_bounds(&self) -> (f64, f64) {
        (self.to_model(self.low), self.to_model(self.high))
    }

    /// Natural value → coded value in −1 … +1.
    pub fn to_coded(&self, natural: f64) -> f64 {
        let (lo, hi) = self.model_bounds();
        (2.0 * self.to_model(natural) - (lo + hi)) / (hi - lo)
    }

    /// Coded value in −1 … +1 → natural value.
    pub fn from_coded(&self, coded: f64) -> f64 {
        let (lo, hi) = self.model_bounds();
        self.from_model(0.5 * (lo + hi) + 0.5 * coded * (hi - lo))
    }

    /// The levels, evenly spaced on the factor's scale, coded.
    pub fn coded_levels(&self) -> Vec<f64> {
        let n = self.levels.max(1);
        if n == 1 {
            return vec![0.0];
        }
        (0..n)
            .map(|i| -1.0 + 2.0 * i as f64 / (n - 1) as f64)
            .collect()
    }

    /// The levels in natural units (log-spaced for a log10 factor).
    pub fn natural_levels(&self) -> Vec<f64> {
        self.coded_levels()
            .into_iter()
            .map(|c| self.from_coded(c))
            .collect()
    }

    /// Axis label: `sliding friction mu_s (-)`.
    pub fn axis_label(&self) -> String {
        if self.label == self.name {
            format!("{} ({})", self.name, self.unit)
        } else {
            format!("{} {} ({})", self.label, self.name, self.unit)
        }
    }
}

/// A natural point in coded units, factor by factor.
pub fn coded_point(factors: &[Factor], natural: &[f64]) -> Vec<f64> {
    factors
        .iter()
        .zip(natural)
        .map(|(f, v)| f.to_coded(*v))
        .collect()
}

/// A coded point in natural units, factor by factor.
pub fn natural_point(factors: &[Factor], coded: &[f64]) -> Vec<f64> {
    factors
        .iter()
        .zip(coded)
        .map(|(f, u)| f.from_coded(*u))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn log_levels_are_log_spaced() {
        let mut y = Factor::new("y", 2.6e7, 2.6e9);
        y.scale = Scale::Log10;
        let l = y.natural_levels();
        assert!((l[1] / 2.6e8 - 1.0).abs() < 1e-12, "{l:?}");
        assert!((y.to_coded(2.6e9) - 1.0).abs() < 1e-12);
        assert!((y.from_coded(-1.0) / 2.6e7 - 1.0).abs() < 1e-12);
    }

    #[test]
    fn coding_round_trips() {
        let f = Factor::new("mu_s", 0.1, 0.85);
        for x in [0.1, 0.3, 0.85] {
            assert!((f.from_coded(f.to_coded(x)) - x).abs() < 1e-14);
        }
        assert!((f.to_coded(0.475)).abs() < 1e-12);
    }
}
