//! Input distributions: what the study file says about each factor, and the
//! truncated, validated sampler built from it.
//!
//! Every value is in the factor's natural units, also for a log10 factor
//! (a lognormal is the usual choice there). Every distribution is truncated
//! to the factor's range `[low, high]` because the surrogate is only fitted
//! there: a sample is drawn with rand_distr and redrawn while it falls
//! outside (rejection). That is exact, and cheap because a distribution that
//! puts less than [`MIN_MASS_IN_RANGE`] of its mass in the range is refused
//! (it is almost surely a unit or range mistake). A uniform is intersected
//! with the range and needs no rejection.

use crate::factor::{Factor, Scale};
use rand::Rng;
use rand::distr::Distribution as _;
use rand_distr::{LogNormal, Normal, Triangular, Uniform};
use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, Normal as NormalCdf};
use std::collections::BTreeMap;

/// A distribution refused if less than this fraction of it lies in range.
pub const MIN_MASS_IN_RANGE: f64 = 1e-3;

/// One factor's distribution as written in the study file, e.g.
/// `mu_s = { kind = "normal", mean = 0.61, sd = 0.03 }`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum Distribution {
    /// Gaussian with this mean and standard deviation.
    Normal { mean: f64, sd: f64 },
    /// `ln x ~ Normal(mu, sigma²)`. Give exactly one of `median`
    /// (natural units, `= exp(mu)`) or `mu` (of `ln x`); `sigma` is the
    /// standard deviation of `ln x` (the geometric standard deviation is
    /// `exp(sigma)`).
    Lognormal {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        median: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        mu: Option<f64>,
        sigma: f64,
    },
    /// Uniform in natural units; `low`/`high` default to the factor's range.
    Uniform {
        #[serde(default, skip_serializing_if = "Option::is_none")]
        low: Option<f64>,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        high: Option<f64>,
    },
    /// Triangular with its peak at `mode`.
    Triangular { low: f64, mode: f64, high: f64 },
    /// Held at one value (no uncertainty).
    Fixed { value: f64 },
}

/// A factor's name with its distribution.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputDistribution {
    pub factor: String,
    pub distribution: Distribution,
}

impl InputDistribution {
    pub fn new(factor: &str, distribution: Distribution) -> Self {
        InputDistribution {
            factor: factor.to_string(),
            distribution,
        }
    }
}

/// A problem with an input, naming the factor.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("uncertainty input `{factor}`: {message}")]
pub struct InputError {
    pub factor: String,
    pub message: String,
}

fn err(factor: &Factor, message: String) -> InputError {
    InputError {
        factor: factor.name.clone(),
        message,
    }
}

/// The study's map `factor → distribution` as one input per factor, in the
/// factors' order. A factor the map does not name is held fixed at
/// `point[i]` when a point is given (the calibrated parameter set), else at
/// its centre (`from_coded(0)`, the geometric centre for a log10 factor).
pub fn resolve_inputs(
    map: &BTreeMap<String, Distribution>,
    factors: &[Factor],
    point: Option<&[f64]>,
) -> Result<Vec<InputDistribution>, InputError> {
    if let Some(name) = map.keys().find(|n| !factors.iter().any(|f| &f.name == *n)) {
        let known: Vec<&str> = factors.iter().map(|f| f.name.as_str()).collect();
        return Err(InputError {
            factor: name.clone(),
            message: format!(
                "not a factor of the study; the factors are: {}",
                known.join(", ")
            ),
        });
    }
    if let Some(p) = point
        && p.len() != factors.len()
    {
        return Err(InputError {
            factor: "(point)".into(),
            message: format!(
                "the point has {} values for {} factors",
                p.len(),
                factors.len()
            ),
        });
    }
    Ok(factors
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let d = map.get(&f.name).cloned().unwrap_or(Distribution::Fixed {
                value: point.map_or_else(|| f.from_coded(0.0), |p| p[i]),
            });
            InputDistribution::new(&f.name, d)
        })
        .collect())
}

/// The distribution a sampler draws from before truncation.
#[derive(Clone, Debug)]
enum Shape {
    Normal(Normal<f64>),
    LogNormal(LogNormal<f64>),
    /// Already restricted to the range `[a, b]`: no rejection needed.
    Uniform {
        d: Uniform<f64>,
        a: f64,
        b: f64,
    },
    /// Uniform on the log10 scale between two log10 values.
    LogUniform(Uniform<f64>),
    Triangular(Triangular<f64>),
    Fixed(f64),
}

/// A validated, truncated distribution for one factor.
#[derive(Clone, Debug)]
pub struct Marginal {
    shape: Shape,
    /// Truncation bounds (the factor's range), natural units.
    pub low: f64,
    pub high: f64,
    /// Fraction of the untruncated distribution inside `[low, high]`.
    pub mass_in_range: f64,
    /// A single representative value: the mean of a normal, the median of a
    /// lognormal, the mode of a triangular, the midpoint of a uniform, the
    /// fixed value; clamped to the range.
    pub nominal: f64,
    /// Human-readable form, e.g. `normal(mean 0.61, sd 0.03)`.
    pub description: String,
}

fn finite(f: &Factor, what: &str, v: f64) -> Result<f64, InputError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(err(f, format!("{what} is {v}; it must be a finite number")))
    }
}

impl Marginal {
    /// Build the truncated sampler for `factor`, or say what is wrong.
    pub fn new(d: &Distribution, factor: &Factor) -> Result<Self, InputError> {
        let (lo, hi) = (factor.low, factor.high);
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(err(
                factor,
                format!("the factor's range [{lo}, {hi}] must be finite with low < high"),
            ));
        }
        let range = format!("[{lo}, {hi}]");
        let (shape, mass, nominal, description) = match *d {
            Distribution::Normal { mean, sd } => {
                finite(factor, "mean", mean)?;
                finite(factor, "sd", sd)?;
                if sd <= 0.0 {
                    return Err(err(
                        factor,
                        format!("sd is {sd}; it must be > 0 (use kind = \"fixed\" for no spread)"),
                    ));
                }
                let cdf = NormalCdf::new(mean, sd).map_err(|e| err(factor, e.to_string()))?;
                let mass = normal_mass(&cdf, lo, hi);
                let n = Normal::new(mean, sd).map_err(|e| err(factor, e.to_string()))?;
                (
                    Shape::Normal(n),
                    mass,
                    mean,
                    format!("normal(mean {mean}, sd {sd})"),
                )
            }
            Distribution::Lognormal { median, mu, sigma } => {
                let mu = match (median, mu) {
                    (Some(m), None) => {
                        finite(factor, "median", m)?;
                        if m <= 0.0 {
                            return Err(err(factor, format!("median is {m}; it must be > 0")));
                        }
                        m.ln()
                    }
                    (None, Some(mu)) => finite(factor, "mu", mu)?,
                    _ => {
                        return Err(err(
                            factor,
                            "a lognormal needs exactly one of `median` (natural units) or `mu` (mean of ln x)"
                                .into(),
                        ));
                    }
                };
                finite(factor, "sigma", sigma)?;
                if sigma <= 0.0 {
                    return Err(err(
                        factor,
                        format!("sigma is {sigma}; it must be > 0 (it is the sd of ln x)"),
                    ));
                }
                if hi <= 0.0 {
                    return Err(err(
                        factor,
                        format!("a lognormal is positive but the range {range} is not"),
                    ));
                }
                let cdf = NormalCdf::new(mu, sigma).map_err(|e| err(factor, e.to_string()))?;
                let ln_lo = if lo > 0.0 { lo.ln() } else { f64::NEG_INFINITY };
                let mass = normal_mass(&cdf, ln_lo, hi.ln());
                let n = LogNormal::new(mu, sigma).map_err(|e| err(factor, e.to_string()))?;
                (
                    Shape::LogNormal(n),
                    mass,
                    mu.exp(),
                    format!("lognormal(median {}, sigma {sigma})", mu.exp()),
                )
            }
            Distribution::Uniform { low, high } => {
                let a = finite(factor, "low", low.unwrap_or(lo))?;
                let b = finite(factor, "high", high.unwrap_or(hi))?;
                if a >= b {
                    return Err(err(
                        factor,
                        format!("uniform low {a} must be below high {b}"),
                    ));
                }
                let (ta, tb) = (a.max(lo), b.min(hi));
                if ta > tb {
                    return Err(err(
                        factor,
                        format!("uniform [{a}, {b}] does not overlap the factor's range {range}"),
                    ));
                }
                let u = Uniform::new_inclusive(ta, tb).map_err(|e| err(factor, e.to_string()))?;
                (
                    Shape::Uniform { d: u, a: ta, b: tb },
                    (tb - ta) / (b - a),
                    0.5 * (ta + tb),
                    format!("uniform({a}, {b})"),
                )
            }
            Distribution::Triangular { low, mode, high } => {
                finite(factor, "low", low)?;
                finite(factor, "mode", mode)?;
                finite(factor, "high", high)?;
                if !(low < high && low <= mode && mode <= high) {
                    return Err(err(
                        factor,
                        format!(
                            "triangular needs low <= mode <= high and low < high; got low {low}, mode {mode}, high {high}"
                        ),
                    ));
                }
                let t = Triangular::new(low, high, mode).map_err(|e| err(factor, e.to_string()))?;
                let mass =
                    triangular_cdf(hi, low, mode, high) - triangular_cdf(lo, low, mode, high);
                (
                    Shape::Triangular(t),
                    mass,
                    mode,
                    format!("triangular(low {low}, mode {mode}, high {high})"),
                )
            }
            Distribution::Fixed { value } => {
                finite(factor, "value", value)?;
                if value < lo || value > hi {
                    return Err(err(
                        factor,
                        format!("fixed value {value} is outside the factor's range {range}"),
                    ));
                }
                (Shape::Fixed(value), 1.0, value, format!("fixed({value})"))
            }
        };
        if mass < MIN_MASS_IN_RANGE {
            return Err(err(
                factor,
                format!(
                    "only {:.3e} of {description} lies in the factor's range {range}; check the units or widen the range",
                    mass
                ),
            ));
        }
        Ok(Marginal {
            shape,
            low: lo,
            high: hi,
            mass_in_range: mass,
            nominal: nominal.clamp(lo, hi),
            description,
        })
    }

    /// Uniform over the factor's whole range, on its own scale (log-uniform
    /// for a log10 factor): the reading of "over the whole range" that the
    /// designs and the global sensitivity indices use.
    pub fn whole_range(factor: &Factor) -> Result<Self, InputError> {
        match factor.scale {
            Scale::Linear => Marginal::new(
                &Distribution::Uniform {
                    low: None,
                    high: None,
                },
                factor,
            ),
            Scale::Log10 => {
                let (lo, hi) = factor.model_bounds();
                if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                    return Err(err(
                        factor,
                        format!(
                            "a log10 factor needs 0 < low < high; got [{}, {}]",
                            factor.low, factor.high
                        ),
                    ));
                }
                let u = Uniform::new_inclusive(lo, hi).map_err(|e| err(factor, e.to_string()))?;
                Ok(Marginal {
                    shape: Shape::LogUniform(u),
                    low: factor.low,
                    high: factor.high,
                    mass_in_range: 1.0,
                    nominal: factor.from_coded(0.0),
                    description: format!("log-uniform({}, {})", factor.low, factor.high),
                })
            }
        }
    }

    /// One draw inside `[low, high]`.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        let draw = |rng: &mut R| -> f64 {
            match &self.shape {
                Shape::Normal(d) => d.sample(rng),
                Shape::LogNormal(d) => d.sample(rng),
                Shape::Uniform { d, .. } => d.sample(rng),
                Shape::LogUniform(d) => 10f64.powf(d.sample(rng)),
                Shape::Triangular(d) => d.sample(rng),
                Shape::Fixed(v) => *v,
            }
        };
        loop {
            let x = draw(rng);
            if x >= self.low && x <= self.high {
                return x;
            }
            // 10^u can round a hair past a bound; clamp rather than redraw.
            if matches!(self.shape, Shape::LogUniform(_)) {
                return x.clamp(self.low, self.high);
            }
        }
    }

    /// Does this input never vary?
    pub fn is_fixed(&self) -> bool {
        matches!(self.shape, Shape::Fixed(_))
    }

    /// If the input is uniform on the factor's model scale (the scale the
    /// polynomial is written on) or fixed, that interval on the model scale
    /// (equal ends when fixed): what the exact Sobol indices need. A
    /// `uniform` on a log10 factor is uniform in natural units, not on the
    /// log scale, so it has none.
    pub fn model_scale_interval(&self, factor: &Factor) -> Option<(f64, f64)> {
        match (&self.shape, factor.scale) {
            (Shape::Fixed(v), _) => Some((factor.to_model(*v), factor.to_model(*v))),
            (Shape::Uniform { a, b, .. }, Scale::Linear) => Some((*a, *b)),
            (Shape::LogUniform(_), Scale::Log10) => Some(factor.model_bounds()),
            _ => None,
        }
    }
}

fn normal_mass(cdf: &NormalCdf, lo: f64, hi: f64) -> f64 {
    // Work in whichever tail keeps precision: sf for an upper tail.
    let m = cdf.sf(lo) - cdf.sf(hi);
    let m2 = cdf.cdf(hi) - cdf.cdf(lo);
    m.max(m2).clamp(0.0, 1.0)
}

fn triangular_cdf(x: f64, a: f64, c: f64, b: f64) -> f64 {
    if x <= a {
        0.0
    } else if x >= b {
        1.0
    } else if x <= c {
        (x - a) * (x - a) / ((b - a) * (c - a))
    } else {
        1.0 - (b - x) * (b - x) / ((b - a) * (b - c))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn mu_s() -> Factor {
        Factor::new("mu_s", 0.1, 0.85)
    }

    #[test]
    fn reads_the_study_syntax() {
        let m: BTreeMap<String, Distribution> = toml::from_str(
            r#"
            mu_s = { kind = "normal", mean = 0.61, sd = 0.03 }
            e = { kind = "lognormal", median = 2e8, sigma = 0.5 }
            r = { kind = "triangular", low = 0.1, mode = 0.2, high = 0.4 }
            c = { kind = "uniform" }
            d = { kind = "fixed", value = 3.0 }
            "#,
        )
        .unwrap();
        assert_eq!(
            m["mu_s"],
            Distribution::Normal {
                mean: 0.61,
                sd: 0.03
            }
        );
        assert!(matches!(
            m["c"],
            Distribution::Uniform {
                low: None,
                high: None
            }
        ));
        let bad: Result<BTreeMap<String, Distribution>, _> =
            toml::from_str(r#"mu_s = { kind = "normal", mean = 0.61, sd = 0.03, sigma = 1 }"#);
        assert!(bad.unwrap_err().to_string().contains("sigma"));
        let bad: Result<BTreeMap<String, Distribution>, _> =
            toml::from_str(r#"mu_s = { kind = "gaussian", mean = 0.61, sd = 0.03 }"#);
        assert!(bad.is_err());
    }

    #[test]
    fn clear_messages() {
        let f = mu_s();
        let e = Marginal::new(&Distribution::Normal { mean: 0.5, sd: 0.0 }, &f).unwrap_err();
        assert!(e.to_string().contains("sd is 0"), "{e}");
        let e = Marginal::new(&Distribution::Normal { mean: 5.0, sd: 0.1 }, &f).unwrap_err();
        assert!(e.to_string().contains("lies in the factor's range"), "{e}");
        let e = Marginal::new(&Distribution::Fixed { value: 2.0 }, &f).unwrap_err();
        assert!(e.to_string().contains("outside"), "{e}");
        let e = Marginal::new(
            &Distribution::Lognormal {
                median: Some(1.0),
                mu: Some(0.0),
                sigma: 1.0,
            },
            &f,
        )
        .unwrap_err();
        assert!(e.to_string().contains("exactly one"), "{e}");
    }

    #[test]
    fn mass_of_a_normal_in_range() {
        // 0.61 ± 0.03 on [0.1, 0.85]: essentially all of it (8 sd to the top).
        let m = Marginal::new(
            &Distribution::Normal {
                mean: 0.61,
                sd: 0.03,
            },
            &mu_s(),
        )
        .unwrap();
        assert!((m.mass_in_range - 1.0).abs() < 1e-12);
        // Mean at the upper bound: half the mass.
        let m = Marginal::new(
            &Distribution::Normal {
                mean: 0.85,
                sd: 0.03,
            },
            &mu_s(),
        )
        .unwrap();
        assert!((m.mass_in_range - 0.5).abs() < 1e-12);
        let mut rng = rand_pcg::Pcg64::seed_from_u64(1);
        assert!((0..10_000).all(|_| m.sample(&mut rng) <= 0.85));
    }

    #[test]
    fn unlisted_factors_are_fixed() {
        let fs = vec![mu_s(), Factor::new("e", 0.2, 0.8)];
        let mut map = BTreeMap::new();
        map.insert(
            "mu_s".to_string(),
            Distribution::Normal {
                mean: 0.61,
                sd: 0.03,
            },
        );
        let r = resolve_inputs(&map, &fs, Some(&[0.6, 0.3])).unwrap();
        assert_eq!(r[1].distribution, Distribution::Fixed { value: 0.3 });
        let r = resolve_inputs(&map, &fs, None).unwrap();
        assert_eq!(r[1].distribution, Distribution::Fixed { value: 0.5 });
        map.insert("x".into(), Distribution::Fixed { value: 1.0 });
        assert!(resolve_inputs(&map, &fs, None).is_err());
    }
}
