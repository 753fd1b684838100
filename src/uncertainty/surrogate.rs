//! The models this stage evaluates: anything that maps a point in natural
//! units to a response. Kept apart from the fitting layer on purpose: the
//! fitting layer converts its models to a [`PolynomialSurrogate`] (or wraps
//! them in a closure), and nothing here needs to know how they were fitted.

use crate::factor::{Factor, Scale};
use crate::fit::terms::Term;
use serde::{Deserialize, Serialize};

/// A response model: `x` holds one value per factor, in natural units
/// (not coded, not log10).
pub trait Surrogate: Sync {
    fn n_inputs(&self) -> usize;
    fn predict(&self, x: &[f64]) -> f64;

    /// Evaluate many points at once: `xs` holds `out.len()` rows of
    /// [`Surrogate::n_inputs`] values each. Override it when a model can
    /// share work between points; the default calls `predict` row by row.
    fn predict_rows(&self, xs: &[f64], out: &mut [f64]) {
        let k = self.n_inputs().max(1);
        for (row, o) in xs.chunks_exact(k).zip(out.iter_mut()) {
            *o = self.predict(row);
        }
    }

    /// The polynomial behind this model, if it is one: the exact Sobol
    /// indices need the coefficients, not only predictions.
    fn as_polynomial(&self) -> Option<&PolynomialSurrogate> {
        None
    }
}

impl<S: Surrogate + ?Sized> Surrogate for Box<S> {
    fn n_inputs(&self) -> usize {
        (**self).n_inputs()
    }
    fn predict(&self, x: &[f64]) -> f64 {
        (**self).predict(x)
    }
    fn predict_rows(&self, xs: &[f64], out: &mut [f64]) {
        (**self).predict_rows(xs, out)
    }
    fn as_polynomial(&self) -> Option<&PolynomialSurrogate> {
        (**self).as_polynomial()
    }
}

impl<S: Surrogate + ?Sized> Surrogate for &S {
    fn n_inputs(&self) -> usize {
        (**self).n_inputs()
    }
    fn predict(&self, x: &[f64]) -> f64 {
        (**self).predict(x)
    }
    fn predict_rows(&self, xs: &[f64], out: &mut [f64]) {
        (**self).predict_rows(xs, out)
    }
    fn as_polynomial(&self) -> Option<&PolynomialSurrogate> {
        (**self).as_polynomial()
    }
}

/// A closure as a surrogate (a closure alone does not know how many inputs
/// it takes, so the count travels with it).
pub struct FnSurrogate<F> {
    n_inputs: usize,
    f: F,
}

/// Wrap `f` (taking `n_inputs` values in natural units) as a [`Surrogate`].
pub fn from_fn<F: Fn(&[f64]) -> f64 + Sync>(n_inputs: usize, f: F) -> FnSurrogate<F> {
    FnSurrogate { n_inputs, f }
}

impl<F: Fn(&[f64]) -> f64 + Sync> Surrogate for FnSurrogate<F> {
    fn n_inputs(&self) -> usize {
        self.n_inputs
    }
    fn predict(&self, x: &[f64]) -> f64 {
        (self.f)(x)
    }
}

/// A polynomial response surface:
/// `y = Σ_t c_t · Π_i z_i^{p_ti}` with `z_i = (m_i − centre_i) / scale_i`
/// and `m_i = x_i`, or `log10(x_i)` where `log10[i]`.
///
/// `centre`/`scale` are whatever standardisation the fit used (coded units,
/// z-scores, or 0/1 for raw values); only their meaning above matters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolynomialSurrogate {
    pub terms: Vec<Term>,
    pub coefficients: Vec<f64>,
    pub centre: Vec<f64>,
    pub scale: Vec<f64>,
    pub log10: Vec<bool>,
}

/// Largest factor count evaluated without a heap allocation per point.
const STACK_FACTORS: usize = 16;

impl PolynomialSurrogate {
    /// A polynomial in the factors' coded units (−1 … +1 over each range,
    /// on the log10 scale for log10 factors), as the designs use.
    pub fn coded(terms: Vec<Term>, coefficients: Vec<f64>, factors: &[Factor]) -> Self {
        let (centre, scale): (Vec<f64>, Vec<f64>) = factors
            .iter()
            .map(|f| {
                let (lo, hi) = f.model_bounds();
                (0.5 * (lo + hi), 0.5 * (hi - lo))
            })
            .unzip();
        let log10 = factors.iter().map(|f| f.scale == Scale::Log10).collect();
        PolynomialSurrogate {
            terms,
            coefficients,
            centre,
            scale,
            log10,
        }
    }

    /// Check the parts fit together; the message says which does not.
    pub fn validate(&self) -> Result<(), String> {
        let k = self.centre.len();
        if self.scale.len() != k || self.log10.len() != k {
            return Err(format!(
                "polynomial has {} centres, {} scales and {} log10 flags; they must be equal (one per factor)",
                k,
                self.scale.len(),
                self.log10.len()
            ));
        }
        if self.terms.len() != self.coefficients.len() {
            return Err(format!(
                "polynomial has {} terms but {} coefficients",
                self.terms.len(),
                self.coefficients.len()
            ));
        }
        if let Some(t) = self.terms.iter().find(|t| t.powers.len() != k) {
            return Err(format!(
                "a term has {} powers but the polynomial has {} factors",
                t.powers.len(),
                k
            ));
        }
        if let Some(i) = self.scale.iter().position(|s| !s.is_finite() || *s == 0.0) {
            return Err(format!(
                "scale of factor {i} is {}; it must be finite and non-zero",
                self.scale[i]
            ));
        }
        if let Some(i) = self.centre.iter().position(|c| !c.is_finite()) {
            return Err(format!("centre of factor {i} is not finite"));
        }
        if let Some(i) = self.coefficients.iter().position(|c| !c.is_finite()) {
            return Err(format!("coefficient {i} is not finite"));
        }
        Ok(())
    }

    #[inline]
    fn eval_into(&self, x: &[f64], z: &mut [f64]) -> f64 {
        for (i, zi) in z.iter_mut().enumerate() {
            let m = if self.log10[i] { x[i].log10() } else { x[i] };
            *zi = (m - self.centre[i]) / self.scale[i];
        }
        let mut y = 0.0;
        for (t, c) in self.terms.iter().zip(&self.coefficients) {
            y += c * t.eval(z);
        }
        y
    }
}

impl Surrogate for PolynomialSurrogate {
    fn n_inputs(&self) -> usize {
        self.centre.len()
    }

    fn predict(&self, x: &[f64]) -> f64 {
        let k = self.centre.len();
        if k <= STACK_FACTORS {
            let mut z = [0.0; STACK_FACTORS];
            self.eval_into(x, &mut z[..k])
        } else {
            let mut z = vec![0.0; k];
            self.eval_into(x, &mut z)
        }
    }

    fn predict_rows(&self, xs: &[f64], out: &mut [f64]) {
        // Flatten each term into the list of factor indices it multiplies
        // (x_i x_j → [i, j], x_i² → [i, i]) once per batch, so a point costs
        // one multiply per power instead of a pass over every factor.
        let k = self.centre.len().max(1);
        let mut factors: Vec<usize> = Vec::new();
        let mut ends: Vec<usize> = Vec::with_capacity(self.terms.len());
        for t in &self.terms {
            for (i, &p) in t.powers.iter().enumerate() {
                factors.extend(std::iter::repeat_n(i, p as usize));
            }
            ends.push(factors.len());
        }
        let mut z = vec![0.0; self.centre.len()];
        for (row, o) in xs.chunks_exact(k).zip(out.iter_mut()) {
            for (i, zi) in z.iter_mut().enumerate() {
                let m = if self.log10[i] {
                    row[i].log10()
                } else {
                    row[i]
                };
                *zi = (m - self.centre[i]) / self.scale[i];
            }
            let mut y = 0.0;
            let mut start = 0;
            for (&end, c) in ends.iter().zip(&self.coefficients) {
                let mut v = *c;
                for &i in &factors[start..end] {
                    v *= z[i];
                }
                y += v;
                start = end;
            }
            *o = y;
        }
    }

    fn as_polynomial(&self) -> Option<&PolynomialSurrogate> {
        Some(self)
    }
}

/// Everything this stage needs about one response: the fitted model, its
/// bootstrap refits (may be empty) and the simulator's seed-to-seed
/// standard deviation from repeated runs (if known).
pub struct ResponseModels {
    pub response: String,
    pub model: Box<dyn Surrogate>,
    pub bootstrap: Vec<Box<dyn Surrogate>>,
    pub noise_sd: Option<f64>,
}

impl ResponseModels {
    /// Check every model takes `k` inputs and the noise is a valid sd.
    pub fn validate(&self, k: usize) -> Result<(), String> {
        if self.model.n_inputs() != k {
            return Err(format!(
                "the model takes {} inputs but the study has {k} factors",
                self.model.n_inputs()
            ));
        }
        if let Some(b) = self.bootstrap.iter().position(|m| m.n_inputs() != k) {
            return Err(format!(
                "bootstrap model {b} takes {} inputs but the study has {k} factors",
                self.bootstrap[b].n_inputs()
            ));
        }
        for m in std::iter::once(&self.model).chain(&self.bootstrap) {
            if let Some(p) = m.as_polynomial() {
                p.validate()?;
            }
        }
        if let Some(s) = self.noise_sd
            && !(s.is_finite() && s >= 0.0)
        {
            return Err(format!(
                "the seed-to-seed noise sd is {s}; it must be a finite number >= 0"
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn evaluates_the_stated_formula() {
        // y = 1 + 2 z0 − 3 z0 z1 + 0.5 z1², z0 = (x0 − 1)/2, z1 = (log10 x1 − 2)/1
        let terms = vec![
            Term::intercept(2),
            Term::linear(2, 0),
            Term::interaction(2, 0, 1),
            Term::square(2, 1),
        ];
        let p = PolynomialSurrogate {
            terms,
            coefficients: vec![1.0, 2.0, -3.0, 0.5],
            centre: vec![1.0, 2.0],
            scale: vec![2.0, 1.0],
            log10: vec![false, true],
        };
        p.validate().unwrap();
        let x = [4.0, 1000.0];
        let (z0, z1) = (1.5, 1.0);
        let want = 1.0 + 2.0 * z0 - 3.0 * z0 * z1 + 0.5 * z1 * z1;
        assert!((p.predict(&x) - want).abs() < 1e-12);
        let mut out = [0.0; 2];
        p.predict_rows(&[4.0, 1000.0, 1.0, 100.0], &mut out);
        assert!((out[0] - want).abs() < 1e-12);
        assert!((out[1] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn rejects_mismatched_parts() {
        let p = PolynomialSurrogate {
            terms: vec![Term::intercept(2)],
            coefficients: vec![1.0, 2.0],
            centre: vec![0.0, 0.0],
            scale: vec![1.0, 1.0],
            log10: vec![false, false],
        };
        assert!(p.validate().unwrap_err().contains("coefficients"));
    }
}
