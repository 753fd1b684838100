//! What the inversion minimises: how far the surrogates' predictions at a
//! point are from the targets.
//!
//! Least squares (the default): Σᵢ wᵢ ((predᵢ − targetᵢ)/scaleᵢ)².
//! The scale of a target is its `tolerance` when the study gives one; else
//! the model's residual standard deviation (RMSE, carried back to the
//! response's units through its transform), since a deviation smaller
//! than the fit's own scatter cannot be told apart from zero; else (an exact
//! fit, RMSE 0) 1 % of |target| (1 for a zero target), so the objective stays
//! defined. The same scale says whether a target is met: |pred − target| ≤
//! scale.
//!
//! Desirability (Derringer & Suich 1980, two-sided "target is best" with
//! exponents s = t = 1): dᵢ = 1 − |predᵢ − targetᵢ| / Δᵢ inside the window
//! Δᵢ = 3 scaleᵢ, 0 outside; overall D = (Πᵢ dᵢ^wᵢ)^(1/Σwᵢ), and the
//! objective is 1 − D. Where D is 0 the surface is flat and a search could
//! not move, so 10⁻⁶ × the least-squares objective is added as a tie-break
//! that points back towards the window without changing the ranking inside it.

use serde::{Deserialize, Serialize};

use crate::factor::Factor;
use crate::fit::{FittedModel, Transform};

/// A calibration target: the laboratory's value of a response.
#[derive(Clone, Debug)]
pub struct Target {
    pub response: String,
    pub value: f64,
    pub weight: f64,
    pub tolerance: Option<f64>,
}

/// Half-width of the desirability window in scales.
pub const DESIRABILITY_WINDOW: f64 = 3.0;
/// Weight of the least-squares tie-break added to 1 − D.
pub const DESIRABILITY_TIE_BREAK: f64 = 1e-6;

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectiveKind {
    LeastSquares,
    Desirability,
}

impl ObjectiveKind {
    pub fn describe(&self) -> String {
        match self {
            ObjectiveKind::LeastSquares => {
                "scaled weighted least squares, sum of w ((pred - target)/scale)^2".into()
            }
            ObjectiveKind::Desirability => format!(
                "Derringer-Suich desirability, 1 - D with a two-sided linear d per target on a window of +/- {DESIRABILITY_WINDOW} scales (plus {DESIRABILITY_TIE_BREAK:e} x least squares as a tie-break)"
            ),
        }
    }
}

/// A target with the scale it is measured in.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScaledTarget {
    pub response: String,
    pub value: f64,
    pub weight: f64,
    pub scale: f64,
    /// Where the scale came from (tolerance, model RMSE, 1 % of target).
    pub scale_source: String,
}

impl ScaledTarget {
    /// The scale of `target` for the model of its response.
    pub fn new(target: &Target, model: &FittedModel) -> Self {
        let from_rmse = rmse_in_units(&model.transform, target.value, model.rmse);
        let (scale, scale_source) = match (target.tolerance, from_rmse) {
            (Some(t), _) => (t, "tolerance".to_string()),
            (None, Some(s)) => (s, "model RMSE (no tolerance given)".to_string()),
            (None, None) if target.value != 0.0 => (
                0.01 * target.value.abs(),
                "1 % of the target (no tolerance given, exact fit)".to_string(),
            ),
            (None, None) => (
                1.0,
                "1 (no tolerance given, exact fit, zero target)".to_string(),
            ),
        };
        ScaledTarget {
            response: target.response.clone(),
            value: target.value,
            weight: target.weight,
            scale,
            scale_source,
        }
    }

    /// Is a prediction within one scale of the target?
    pub fn met(&self, predicted: f64) -> bool {
        (predicted - self.value).abs() <= self.scale
    }
}

/// The model's RMSE in the response's units at `target`: the RMSE is on
/// the fitted (transformed) scale, so it is carried back through the
/// transform by a central difference, (T⁻¹(w + s) − T⁻¹(w − s))/2 at
/// w = T(target). None when there is no usable RMSE or the transform cannot
/// take the target.
pub fn rmse_in_units(transform: &Transform, target: f64, rmse: f64) -> Option<f64> {
    if !(rmse.is_finite() && rmse > 0.0 && transform.accepts(target)) {
        return None;
    }
    let w = transform.apply(target);
    let s = 0.5 * (transform.invert(w + rmse) - transform.invert(w - rmse));
    (s.is_finite() && s > 0.0).then_some(s)
}

/// A response surface with a given set of coefficients on standardised
/// factors: the fitted model itself, or one of its bootstrap models.
#[derive(Clone, Debug)]
pub struct Surrogate<'a> {
    pub model: &'a FittedModel,
    pub coef: Vec<f64>,
}

impl<'a> Surrogate<'a> {
    pub fn fitted(model: &'a FittedModel) -> Self {
        Surrogate {
            model,
            coef: model.coefficients_std(),
        }
    }

    /// Bootstrap model `j` of `model`, if it has one.
    pub fn bootstrap(model: &'a FittedModel, j: usize) -> Option<Self> {
        let d = model.bootstrap.as_ref()?.draws.get(j)?;
        Some(Surrogate {
            model,
            coef: d.clone(),
        })
    }

    /// Prediction in the response's units at a natural point:
    /// transform⁻¹(Σⱼ coefⱼ · rowⱼ(x)), without allocating.
    pub fn predict(&self, natural: &[f64]) -> f64 {
        let f = &self.model.factors;
        let mut w = 0.0;
        for (t, c) in self.model.terms.iter().zip(&self.coef) {
            let mut v = *c;
            for (i, &p) in t.powers.iter().enumerate() {
                if p > 0 {
                    v *= f[i].standardise(natural[i]).powi(i32::from(p));
                }
            }
            w += v;
        }
        self.model.transform.invert(w)
    }
}

/// The calibration problem: which factors are free, what the fixed ones
/// hold, and the targets.
#[derive(Clone, Debug)]
pub struct Problem {
    pub factors: Vec<Factor>,
    /// A full natural point with the fixed values filled in (free entries
    /// are overwritten).
    pub base: Vec<f64>,
    /// Indices of the free factors, in study order.
    pub free: Vec<usize>,
    pub targets: Vec<ScaledTarget>,
    pub kind: ObjectiveKind,
}

impl Problem {
    /// Natural point from the coded values (−1 … 1) of the free factors.
    pub fn point(&self, coded: &[f64]) -> Vec<f64> {
        let mut x = self.base.clone();
        for (&i, &u) in self.free.iter().zip(coded) {
            x[i] = self.factors[i].from_coded(u.clamp(-1.0, 1.0));
        }
        x
    }

    /// Coded values of the free factors of a natural point.
    pub fn coded(&self, natural: &[f64]) -> Vec<f64> {
        self.free
            .iter()
            .map(|&i| self.factors[i].to_coded(natural[i]))
            .collect()
    }

    /// The objective of predictions `pred` (one per target).
    pub fn objective(&self, pred: &[f64]) -> f64 {
        let ls: f64 = self
            .targets
            .iter()
            .zip(pred)
            .map(|(t, p)| t.weight * ((p - t.value) / t.scale).powi(2))
            .sum();
        match self.kind {
            ObjectiveKind::LeastSquares => ls,
            ObjectiveKind::Desirability => {
                let wsum: f64 = self.targets.iter().map(|t| t.weight).sum();
                let mut log_d = 0.0;
                let mut zero = false;
                for (t, p) in self.targets.iter().zip(pred) {
                    let d = 1.0 - (p - t.value).abs() / (DESIRABILITY_WINDOW * t.scale);
                    if d <= 0.0 || !d.is_finite() {
                        zero = true;
                        break;
                    }
                    log_d += t.weight * d.ln();
                }
                let big_d = if zero { 0.0 } else { (log_d / wsum).exp() };
                1.0 - big_d + DESIRABILITY_TIE_BREAK * ls
            }
        }
    }
}

/// The objective of a problem under one set of surrogates (one per target).
pub struct Objective<'p, 'm> {
    pub problem: &'p Problem,
    pub surrogates: Vec<Surrogate<'m>>,
}

impl Objective<'_, '_> {
    pub fn predictions(&self, natural: &[f64]) -> Vec<f64> {
        self.surrogates.iter().map(|s| s.predict(natural)).collect()
    }

    /// Objective at coded free-factor values; non-finite predictions (a
    /// transform pushed past its domain) count as infinitely bad.
    pub fn at_coded(&self, coded: &[f64]) -> f64 {
        let x = self.problem.point(coded);
        let v = self.problem.objective(&self.predictions(&x));
        if v.is_finite() { v } else { f64::INFINITY }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn problem(kind: ObjectiveKind) -> Problem {
        Problem {
            factors: vec![Factor::new("a", 0.0, 1.0)],
            base: vec![0.0],
            free: vec![0],
            targets: vec![
                ScaledTarget {
                    response: "y".into(),
                    value: 10.0,
                    weight: 2.0,
                    scale: 0.5,
                    scale_source: "tolerance".into(),
                },
                ScaledTarget {
                    response: "z".into(),
                    value: 1.0,
                    weight: 1.0,
                    scale: 1.0,
                    scale_source: "tolerance".into(),
                },
            ],
            kind,
        }
    }

    #[test]
    fn rmse_carried_through_the_transform() {
        // Log: (10 e^0.01 − 10 e^−0.01)/2 = 10 sinh(0.01).
        let s = rmse_in_units(&Transform::Log, 10.0, 0.01).unwrap();
        assert!((s - 10.0 * 0.01f64.sinh()).abs() < 1e-12, "{s}");
        let s = rmse_in_units(&Transform::None, 3.0, 0.2).unwrap();
        assert!((s - 0.2).abs() < 1e-14, "{s}");
        assert_eq!(rmse_in_units(&Transform::Log, -1.0, 0.2), None);
        assert_eq!(rmse_in_units(&Transform::None, 3.0, 0.0), None);
    }

    #[test]
    fn least_squares_by_hand() {
        // 2·((11 − 10)/0.5)² + 1·((0 − 1)/1)² = 8 + 1.
        let p = problem(ObjectiveKind::LeastSquares);
        assert!((p.objective(&[11.0, 0.0]) - 9.0).abs() < 1e-12);
        assert_eq!(p.objective(&[10.0, 1.0]), 0.0);
    }

    #[test]
    fn desirability_by_hand() {
        let p = problem(ObjectiveKind::Desirability);
        // d₁ = 1 − 0.75/1.5 = 0.5, d₂ = 1 − 1.5/3 = 0.5; D = 0.5.
        let ls = 2.0 * (0.75f64 / 0.5).powi(2) + 1.5f64.powi(2);
        let v = p.objective(&[10.75, 2.5]);
        assert!(
            (v - (0.5 + DESIRABILITY_TIE_BREAK * ls)).abs() < 1e-12,
            "{v}"
        );
        // Outside the window: D = 0, only the tie-break differs.
        assert!(p.objective(&[20.0, 1.0]) > 1.0);
        assert!(p.objective(&[20.0, 1.0]) < p.objective(&[30.0, 1.0]));
    }
}
