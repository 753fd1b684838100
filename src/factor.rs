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
    ///
    /// The ends are the declared bounds exactly, and a value inside −1 … +1
    /// lies inside them: the arithmetic misses by an ulp (0.1 to 0.9 coded
    /// −1 gave 0.5 − 0.4 = 0.09999999999999998, and a log10 factor's power
    /// of ten may round either way), and a level just outside the range is
    /// refused as such by every stage after.
    pub fn from_coded(&self, coded: f64) -> f64 {
        if coded == -1.0 {
            return self.low;
        }
        if coded == 1.0 {
            return self.high;
        }
        let (lo, hi) = self.model_bounds();
        let v = self.from_model(0.5 * (lo + hi) + 0.5 * coded * (hi - lo));
        if (-1.0..=1.0).contains(&coded) {
            v.clamp(self.low, self.high)
        } else {
            v
        }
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

    /// A design's levels lie exactly inside the declared range: a factor
    /// from 0.1 to 0.9 had the low level 0.09999999999999998, outside its
    /// own range, refused by every later stage. Over many ranges (seeded,
    /// linear and log10), the ends are the bounds and no level leaves them.
    #[test]
    fn levels_lie_exactly_inside_the_declared_range() {
        use rand::{RngExt, SeedableRng};
        // 0.5 (0.1 + 0.9) - 0.5 (0.9 - 0.1) is 0.09999999999999998.
        let f = Factor::new("mu_r", 0.1, 0.9);
        assert_eq!(f.natural_levels(), vec![0.1, 0.5, 0.9]);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(11);
        for _ in 0..2000 {
            let low: f64 = rng.random_range(1e-6..10.0);
            let high = low * rng.random_range(1.001..1e4);
            for scale in [Scale::Linear, Scale::Log10] {
                let mut f = Factor::new("x", low, high);
                f.scale = scale;
                f.levels = rng.random_range(2..12);
                let l = f.natural_levels();
                assert_eq!((l[0], l[l.len() - 1]), (low, high), "{f:?}");
                assert!(l.iter().all(|v| (low..=high).contains(v)), "{f:?}: {l:?}");
            }
        }
    }
}
