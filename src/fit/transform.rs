//! Response transforms (log, Box–Cox) and the diagnostic that says when the
//! residuals ask for one.
//!
//! Box–Cox follows Box & Cox (1964): w = (y^λ − 1) / (λ ġ^(λ−1)) with ġ the
//! geometric mean, so the residual sums of squares of different λ compare
//! directly; the profile log-likelihood is −n/2 · ln(RSS(λ)/n).

use serde::{Deserialize, Serialize};

use super::ols::LeastSquares;

/// A transform applied to a response before fitting. Predictions are
/// transformed back (they are then medians, not means, of the response).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Transform {
    #[default]
    None,
    /// Natural logarithm.
    Log,
    /// (y^λ − 1)/λ (λ = 0 is the log).
    BoxCox { lambda: f64 },
}

impl Transform {
    pub fn apply(&self, y: f64) -> f64 {
        match *self {
            Transform::None => y,
            Transform::Log => y.ln(),
            Transform::BoxCox { lambda } if lambda.abs() < 1e-12 => y.ln(),
            Transform::BoxCox { lambda } => (y.powf(lambda) - 1.0) / lambda,
        }
    }
    pub fn invert(&self, w: f64) -> f64 {
        match *self {
            Transform::None => w,
            Transform::Log => w.exp(),
            Transform::BoxCox { lambda } if lambda.abs() < 1e-12 => w.exp(),
            Transform::BoxCox { lambda } => {
                let base = lambda * w + 1.0;
                if base <= 0.0 {
                    0.0
                } else {
                    base.powf(1.0 / lambda)
                }
            }
        }
    }
    /// Does the transform accept this value?
    pub fn accepts(&self, y: f64) -> bool {
        match self {
            Transform::None => y.is_finite(),
            _ => y.is_finite() && y > 0.0,
        }
    }
    pub fn describe(&self) -> String {
        match self {
            Transform::None => "none".into(),
            Transform::Log => "natural log".into(),
            Transform::BoxCox { lambda } => format!("Box–Cox, lambda = {lambda:.4}"),
        }
    }
}

/// What the profile likelihood of Box–Cox says about the response.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct TransformAdvice {
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub lambda: f64,
    /// 95 % profile-likelihood interval for λ (χ²₁ cut-off 3.841).
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub lambda_low: f64,
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub lambda_high: f64,
    /// Is λ = 1 (no transform) outside the interval?
    pub transform_recommended: bool,
    pub message: String,
}

const LAMBDA_RANGE: (f64, f64) = (-3.0, 3.0);

/// Profile log-likelihood of λ (up to a constant) for the given model matrix.
fn profile_loglik(ls: &LeastSquares, y: &[f64], log_gm: f64, lambda: f64) -> f64 {
    let gm = log_gm.exp();
    let w: Vec<f64> = y
        .iter()
        .map(|&v| {
            if lambda.abs() < 1e-12 {
                v.ln() * gm
            } else {
                (v.powf(lambda) - 1.0) / (lambda * gm.powf(lambda - 1.0))
            }
        })
        .collect();
    let b = ls.solve(&w);
    let rss = residual_ss(ls, &w, &b);
    let n = y.len() as f64;
    -0.5 * n * (rss / n).ln()
}

fn residual_ss(ls: &LeastSquares, w: &[f64], b: &[f64]) -> f64 {
    // |w|² − |Qᵀw|² would lose digits; recompute through the fitted values.
    let fitted = ls.fitted_from_coefficients(b);
    w.iter().zip(&fitted).map(|(a, f)| (a - f).powi(2)).sum()
}

/// Maximum-likelihood λ in [−3, 3] by golden-section search on a grid bracket.
pub fn boxcox_lambda(ls: &LeastSquares, y: &[f64]) -> Option<TransformAdvice> {
    if y.iter().any(|&v| !(v > 0.0 && v.is_finite())) {
        return None;
    }
    let log_gm = y.iter().map(|v| v.ln()).sum::<f64>() / y.len() as f64;
    let f = |l: f64| profile_loglik(ls, y, log_gm, l);
    // Coarse grid, then golden section around the best grid point.
    let grid: Vec<f64> = (0..=60).map(|i| LAMBDA_RANGE.0 + i as f64 * 0.1).collect();
    let (mut best_i, mut best) = (0, f64::NEG_INFINITY);
    for (i, &l) in grid.iter().enumerate() {
        let v = f(l);
        if v > best {
            best = v;
            best_i = i;
        }
    }
    let lo = grid[best_i.saturating_sub(1)];
    let hi = grid[(best_i + 1).min(grid.len() - 1)];
    let lambda = golden_max(&f, lo, hi, 1e-10);
    let lmax = f(lambda);
    let cut = lmax - 0.5 * 3.841_458_820_694_124;
    let below = |l: f64| f(l) < cut;
    let lambda_low = bisect_edge(&below, lambda, LAMBDA_RANGE.0);
    let lambda_high = bisect_edge(&below, lambda, LAMBDA_RANGE.1);
    let recommended = !(lambda_low..=lambda_high).contains(&1.0);
    let message = if !recommended {
        format!(
            "no transform needed: lambda = {lambda:.2} (95 % interval {lambda_low:.2} to {lambda_high:.2}) includes 1"
        )
    } else if (lambda_low..=lambda_high).contains(&0.0) {
        format!(
            "the residuals ask for a log transform: lambda = {lambda:.2} (95 % interval {lambda_low:.2} to {lambda_high:.2}) excludes 1 and includes 0; set transform = {{ kind = \"log\" }}"
        )
    } else {
        format!(
            "the residuals ask for a transform: lambda = {lambda:.2} (95 % interval {lambda_low:.2} to {lambda_high:.2}) excludes 1; set transform = {{ kind = \"box_cox\", lambda = {lambda:.2} }}"
        )
    };
    Some(TransformAdvice {
        lambda,
        lambda_low,
        lambda_high,
        transform_recommended: recommended,
        message,
    })
}

fn golden_max(f: &dyn Fn(f64) -> f64, mut a: f64, mut b: f64, tol: f64) -> f64 {
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let mut c = b - g * (b - a);
    let mut d = a + g * (b - a);
    let (mut fc, mut fd) = (f(c), f(d));
    while (b - a).abs() > tol {
        if fc > fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d);
        }
    }
    0.5 * (a + b)
}

/// The point between `inside` (where `below` is false) and `edge` where the
/// likelihood crosses the cut; `edge` itself if it never does.
fn bisect_edge(below: &dyn Fn(f64) -> bool, inside: f64, edge: f64) -> f64 {
    if !below(edge) {
        return edge;
    }
    let (mut a, mut b) = (inside, edge);
    for _ in 0..60 {
        let m = 0.5 * (a + b);
        if below(m) {
            b = m;
        } else {
            a = m;
        }
    }
    0.5 * (a + b)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn transforms_round_trip() {
        for t in [
            Transform::None,
            Transform::Log,
            Transform::BoxCox { lambda: 0.5 },
            Transform::BoxCox { lambda: 0.0 },
            Transform::BoxCox { lambda: -1.2 },
        ] {
            for y in [0.3, 1.0, 7.5] {
                assert!((t.invert(t.apply(y)) - y).abs() < 1e-12, "{t:?} {y}");
            }
        }
    }
}
