//! A fitted model (from the fitting layer) as this stage's surrogates: the
//! polynomial on standardised factors, one polynomial per bootstrap draw of
//! the coefficients, and the back-transform when the response was fitted on
//! a log or Box–Cox scale.

use super::surrogate::{PolynomialSurrogate, ResponseModels, Surrogate};
use crate::factor::Scale;
use crate::fit::model::FittedModel;
use crate::fit::transform::Transform;

/// A polynomial fitted to a transformed response, predicting in the
/// response's own units. It does not expose the polynomial: exact Sobol
/// indices of the polynomial would be those of the transformed response.
pub struct BackTransformed {
    pub polynomial: PolynomialSurrogate,
    pub transform: Transform,
}

impl Surrogate for BackTransformed {
    fn n_inputs(&self) -> usize {
        self.polynomial.n_inputs()
    }
    fn predict(&self, x: &[f64]) -> f64 {
        self.transform.invert(self.polynomial.predict(x))
    }
    fn predict_rows(&self, xs: &[f64], out: &mut [f64]) {
        self.polynomial.predict_rows(xs, out);
        for y in out.iter_mut() {
            *y = self.transform.invert(*y);
        }
    }
}

/// The polynomial with these coefficients on `model`'s standardised
/// factors (`z = (model value − mean)/sd`, model value log10 for log10 factors).
pub fn polynomial(model: &FittedModel, coefficients: Vec<f64>) -> PolynomialSurrogate {
    PolynomialSurrogate {
        terms: model.term_list(),
        coefficients,
        centre: model.factors.iter().map(|f| f.mean).collect(),
        scale: model.factors.iter().map(|f| f.sd).collect(),
        log10: model
            .factors
            .iter()
            .map(|f| f.scale == Scale::Log10)
            .collect(),
    }
}

fn surrogate(model: &FittedModel, coefficients: Vec<f64>) -> Box<dyn Surrogate> {
    let p = polynomial(model, coefficients);
    match model.transform {
        Transform::None => Box::new(p),
        t => Box::new(BackTransformed {
            polynomial: p,
            transform: t,
        }),
    }
}

/// Everything the stage needs about one fitted response: the fit, its
/// bootstrap draws (if the fit was bootstrapped) and the simulator's
/// seed-to-seed sd (if known from repeated runs).
pub fn response_models(model: &FittedModel, noise_sd: Option<f64>) -> ResponseModels {
    let bootstrap = model
        .bootstrap
        .as_ref()
        .map(|b| {
            b.draws
                .iter()
                .filter(|d| d.len() == model.terms.len())
                .map(|d| surrogate(model, d.clone()))
                .collect()
        })
        .unwrap_or_default();
    ResponseModels {
        response: model.response.clone(),
        model: surrogate(model, model.coefficients_std()),
        bootstrap,
        noise_sd,
    }
}
