//! Summaries of a sample: mean, standard deviation, quantiles, histogram.
//! All serial and in a fixed order, so they are identical run to run.

use serde::{Deserialize, Serialize};

/// The probabilities every summary reports.
pub const PROBABILITIES: [f64; 7] = [0.025, 0.05, 0.25, 0.5, 0.75, 0.95, 0.975];

/// Mean, standard deviation and quantiles of one distribution.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Sample size; 0 when the summary is of a known distribution
    /// (the simulator's noise, a normal) rather than of a sample.
    pub n: usize,
    pub mean: f64,
    /// Sample standard deviation (n − 1 in the denominator).
    pub sd: f64,
    /// `(probability, value)` for each of [`PROBABILITIES`].
    pub quantiles: Vec<(f64, f64)>,
}

impl Summary {
    /// Summarise a sample (sorted inside; the slice is not kept).
    pub fn of_sample(values: &[f64]) -> Summary {
        let n = values.len();
        let (mean, var) = mean_var(values);
        let mut sorted = values.to_vec();
        sorted.sort_by(f64::total_cmp);
        Summary {
            n,
            mean,
            sd: var.sqrt(),
            quantiles: PROBABILITIES
                .iter()
                .map(|&p| (p, quantile_sorted(&sorted, p)))
                .collect(),
        }
    }

    /// Summarise `Normal(mean, sd²)` exactly.
    pub fn of_normal(mean: f64, sd: f64) -> Summary {
        use statrs::distribution::{ContinuousCDF, Normal};
        let z = Normal::standard();
        Summary {
            n: 0,
            mean,
            sd,
            quantiles: PROBABILITIES
                .iter()
                .map(|&p| (p, mean + sd * z.inverse_cdf(p)))
                .collect(),
        }
    }

    /// The value at probability `p`, if it is one of [`PROBABILITIES`].
    pub fn quantile(&self, p: f64) -> Option<f64> {
        self.quantiles
            .iter()
            .find(|(q, _)| (q - p).abs() < 1e-12)
            .map(|(_, v)| *v)
    }
}

/// Mean and sample variance (n − 1), two-pass for accuracy.
pub fn mean_var(values: &[f64]) -> (f64, f64) {
    let n = values.len();
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let mean = values.iter().sum::<f64>() / n as f64;
    if n == 1 {
        return (mean, 0.0);
    }
    let ss: f64 = values.iter().map(|v| (v - mean) * (v - mean)).sum();
    (mean, ss / (n - 1) as f64)
}

pub use crate::util::stats::quantile_sorted;

/// Running count, mean and sum of squared deviations, combinable (Chan et
/// al.) so per-chunk statistics merge in chunk order.
#[derive(Clone, Copy, Debug, Default)]
pub struct Moments {
    pub n: f64,
    pub mean: f64,
    pub m2: f64,
}

impl Moments {
    pub fn of(values: &[f64]) -> Moments {
        let n = values.len() as f64;
        if values.is_empty() {
            return Moments::default();
        }
        let mean = values.iter().sum::<f64>() / n;
        let m2 = values.iter().map(|v| (v - mean) * (v - mean)).sum();
        Moments { n, mean, m2 }
    }
    pub fn merge(self, o: Moments) -> Moments {
        if self.n == 0.0 {
            return o;
        }
        if o.n == 0.0 {
            return self;
        }
        let n = self.n + o.n;
        let d = o.mean - self.mean;
        Moments {
            n,
            mean: self.mean + d * o.n / n,
            m2: self.m2 + o.m2 + d * d * self.n * o.n / n,
        }
    }
    /// Sample variance (n − 1).
    pub fn variance(&self) -> f64 {
        if self.n > 1.0 {
            self.m2 / (self.n - 1.0)
        } else {
            0.0
        }
    }
}

/// Counts of two samples over shared bins, for one chart: the spread from
/// the inputs alone and the spread with every source together.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Histogram {
    /// `bins + 1` bin edges, increasing; bin `i` is `[edges[i], edges[i+1])`
    /// (the last bin includes its upper edge).
    pub edges: Vec<f64>,
    /// Counts of the input-only sample per bin.
    pub input: Vec<u64>,
    /// Counts of the all-sources sample per bin.
    pub total: Vec<u64>,
}

impl Histogram {
    /// `bins` equal bins spanning both samples.
    pub fn new(input: &[f64], total: &[f64], bins: usize) -> Histogram {
        let bins = bins.max(1);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &v in input.iter().chain(total) {
            if v.is_finite() {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
        if !lo.is_finite() {
            (lo, hi) = (0.0, 1.0);
        }
        if hi - lo <= 1e-12 * lo.abs().max(1.0) {
            // A constant response: one visible bin around it.
            let w = 0.5 * lo.abs().max(1.0) * 1e-6;
            (lo, hi) = (lo - w, hi + w);
        }
        let width = (hi - lo) / bins as f64;
        let edges: Vec<f64> = (0..=bins).map(|i| lo + width * i as f64).collect();
        let count = |values: &[f64]| {
            let mut c = vec![0u64; bins];
            for &v in values {
                if v.is_finite() {
                    let i = (((v - lo) / width) as usize).min(bins - 1);
                    c[i] += 1;
                }
            }
            c
        };
        Histogram {
            edges,
            input: count(input),
            total: count(total),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_match_numpy() {
        // numpy.quantile([1, 2, 3, 4, 10], [0.025, 0.5, 0.975]) = [1.1, 3., 9.4]
        let s = Summary::of_sample(&[4.0, 1.0, 10.0, 3.0, 2.0]);
        assert!((s.quantile(0.025).unwrap() - 1.1).abs() < 1e-12);
        assert!((s.quantile(0.5).unwrap() - 3.0).abs() < 1e-12);
        assert!((s.quantile(0.975).unwrap() - 9.4).abs() < 1e-12);
        // numpy.std([1, 2, 3, 4, 10], ddof=1) = 3.5355339059327378
        assert!((s.sd - 3.5355339059327378).abs() < 1e-12);
    }

    #[test]
    fn normal_quantiles() {
        // scipy.stats.norm.ppf(0.975) = 1.959963984540054
        let s = Summary::of_normal(1.0, 2.0);
        assert!((s.quantile(0.975).unwrap() - (1.0 + 2.0 * 1.959963984540054)).abs() < 1e-9);
    }

    #[test]
    fn merged_moments_equal_whole() {
        let v: Vec<f64> = (0..100).map(|i| ((i * 37) % 11) as f64).collect();
        let whole = Moments::of(&v);
        let parts = Moments::of(&v[..33]).merge(Moments::of(&v[33..]));
        assert!((whole.variance() - parts.variance()).abs() < 1e-12);
        assert!((whole.mean - parts.mean).abs() < 1e-12);
    }

    #[test]
    fn histogram_counts_everything() {
        let h = Histogram::new(&[0.0, 0.5, 1.0], &[0.25, 1.0], 4);
        assert_eq!(h.input.iter().sum::<u64>(), 3);
        assert_eq!(h.total, vec![0, 1, 0, 1]);
    }
}
