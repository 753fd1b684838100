//! Hierarchical backward elimination: drop the least significant term while
//! its p-value is above the threshold, never a term that a kept term
//! contains (a factor's linear term stays while any interaction or square of
//! it stays; the intercept always stays).

use serde::{Deserialize, Serialize};

use super::terms::Term;

/// One removal.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Removal {
    pub term: String,
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub p: f64,
}

/// What the elimination did.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct SelectionLog {
    #[serde(deserialize_with = "crate::util::serde_nan::f64_or_nan")]
    pub alpha: f64,
    pub start_terms: usize,
    pub removed: Vec<Removal>,
}

/// Indices of the terms that may be removed now.
pub fn removable(terms: &[Term]) -> Vec<usize> {
    (0..terms.len())
        .filter(|&j| {
            let t = &terms[j];
            !t.is_intercept()
                && !terms
                    .iter()
                    .enumerate()
                    .any(|(k, u)| k != j && t.divides(u))
        })
        .collect()
}

/// Of the removable terms, the one with the largest p, if above `alpha`.
pub fn next_removal(terms: &[Term], p_values: &[f64], alpha: f64) -> Option<usize> {
    removable(terms)
        .into_iter()
        .filter(|&j| p_values[j] > alpha || p_values[j].is_nan())
        .max_by(|&a, &b| {
            let pa = if p_values[a].is_nan() {
                f64::INFINITY
            } else {
                p_values[a]
            };
            let pb = if p_values[b].is_nan() {
                f64::INFINITY
            } else {
                p_values[b]
            };
            pa.total_cmp(&pb)
        })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::terms::full_quadratic;

    #[test]
    fn linear_terms_stay_while_their_children_stay() {
        let t = full_quadratic(2); // 1, a, b, a:b, a^2, b^2
        let r = removable(&t);
        assert_eq!(r, vec![3, 4, 5]);
        // Even with a huge p, `a` cannot go before `a:b` and `a^2`.
        let p = [0.0, 0.99, 0.01, 0.2, 0.3, 0.01];
        assert_eq!(next_removal(&t, &p, 0.05), Some(4));
    }
}
