//! What each target adds: how much of the free factors' box meets every
//! target, and how much would with each target left out.
//!
//! A laboratory can often measure one more response than a study targets,
//! the funnel's flow time (Ph. Eur. 2.9.16) beside the angle and the bulk
//! porosity, and wants to know before measuring it whether it would pin the
//! answer down. This is answered on the surrogates alone: on the same grid
//! as the solution regions ([`super::regions::per_side`] points a side,
//! coded), a cell is feasible for a set of targets when each prediction at
//! its centre is within the target's scale. The feasible share and extent
//! with every target, against those with target `t` left out, say how much
//! `t` narrows the solutions: a share kept near 1 means the other targets
//! already imply it; a share kept near 0 means it picks a small part of
//! what they allow.

use serde::{Deserialize, Serialize};

use super::regions::{cell_centre, per_side};

/// The feasible cells of one set of targets.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Coverage {
    /// Feasible grid cells, and their share of the free factors' box.
    pub cells: usize,
    pub share: f64,
    /// (factor, low, high) per free factor in natural units: the feasible
    /// cells' centres widened by half a cell, within the box. Empty when
    /// no cell is feasible.
    pub extent: Vec<(String, f64, f64)>,
}

/// One target left out.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct LeftOut {
    pub response: String,
    /// What the other targets allow without it.
    pub without: Coverage,
    /// The share of that which also meets this target (cells with every
    /// target over cells without this one; None when the others allow
    /// nothing).
    pub kept: Option<f64>,
}

/// Every target's contribution to the solution set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Narrowing {
    /// With every target.
    pub all: Coverage,
    /// Per target, in target order.
    pub left_out: Vec<LeftOut>,
}

/// The narrowing of `targets` (their response names, in order) over the
/// coded box of `names.len()` free factors: `met(u)` says per target
/// whether the prediction at coded point `u` meets it, and
/// `to_natural(d, u)` maps coded value `u` of free factor `d` to its
/// natural value.
pub fn narrowing(
    targets: &[String],
    names: &[String],
    met: &dyn Fn(&[f64]) -> Vec<bool>,
    to_natural: &dyn Fn(usize, f64) -> f64,
) -> Narrowing {
    let dim = names.len();
    let n = per_side(dim);
    let total = n.pow(dim as u32);
    let centre = |k: usize| cell_centre(k, dim, n);
    let half = if n > 1 { 1.0 / (n - 1) as f64 } else { 1.0 };
    let cells: Vec<(Vec<f64>, Vec<bool>)> = (0..total)
        .map(|k| {
            let u = centre(k);
            let m = met(&u);
            (u, m)
        })
        .collect();
    let coverage = |skip: Option<usize>| -> Coverage {
        let feasible: Vec<&Vec<f64>> = cells
            .iter()
            .filter(|(_, m)| m.iter().enumerate().all(|(t, &ok)| ok || Some(t) == skip))
            .map(|(u, _)| u)
            .collect();
        let extent = if feasible.is_empty() {
            Vec::new()
        } else {
            (0..dim)
                .map(|d| {
                    let lo = feasible.iter().map(|u| u[d]).fold(f64::INFINITY, f64::min);
                    let hi = feasible
                        .iter()
                        .map(|u| u[d])
                        .fold(f64::NEG_INFINITY, f64::max);
                    let (a, b) = ((lo - half).max(-1.0), (hi + half).min(1.0));
                    (names[d].clone(), to_natural(d, a), to_natural(d, b))
                })
                .collect()
        };
        Coverage {
            cells: feasible.len(),
            share: feasible.len() as f64 / total.max(1) as f64,
            extent,
        }
    };
    let all = coverage(None);
    let left_out = targets
        .iter()
        .enumerate()
        .map(|(t, response)| {
            let without = coverage(Some(t));
            let kept = (without.cells > 0).then(|| all.cells as f64 / without.cells as f64);
            LeftOut {
                response: response.clone(),
                without,
                kept,
            }
        })
        .collect();
    Narrowing { all, left_out }
}

impl Narrowing {
    /// The report's lines: a sentence and a table, or nothing for fewer
    /// than two targets (one target left out leaves no target).
    pub fn section(&self) -> String {
        use std::fmt::Write;
        if self.left_out.len() < 2 {
            return String::new();
        }
        let pct = |s: f64| crate::util::fmt::fmt_num(100.0 * s);
        let extent = |c: &Coverage| {
            if c.extent.is_empty() {
                "none".to_string()
            } else {
                c.extent
                    .iter()
                    .map(|(f, a, b)| {
                        format!(
                            "{f} {} to {}",
                            crate::util::fmt::fmt_num(*a),
                            crate::util::fmt::fmt_num(*b)
                        )
                    })
                    .collect::<Vec<_>>()
                    .join(", ")
            }
        };
        let mut s = String::new();
        let _ = writeln!(
            s,
            "\n**What each target adds** (the surrogates on the regions' grid): every target is met on {} % of the free factors' box ({}).\n",
            pct(self.all.share),
            extent(&self.all)
        );
        let _ = writeln!(
            s,
            "| left out | share of the box without it | extent without it | share it keeps |\n|---|---|---|---|"
        );
        for l in &self.left_out {
            let _ = writeln!(
                s,
                "| {} | {} % | {} | {} |",
                l.response,
                pct(l.without.share),
                extent(&l.without),
                l.kept.map_or("–".into(), |k| format!("{} %", pct(k)))
            );
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(n: usize) -> Vec<String> {
        ["x", "y", "z"][..n].iter().map(|s| s.to_string()).collect()
    }

    /// Two targets on independent factors, each met on a band: |x| ≤ 0.5
    /// and y ≥ 0. On the 41-point grid, x's band holds the 21 centres
    /// −0.5 … 0.5 and y's the 21 centres 0 … 1: every target on 21 × 21
    /// cells, x's alone on 21 × 41, y's alone on 41 × 21.
    #[test]
    fn independent_bands_multiply() {
        let targets = vec!["a".to_string(), "b".to_string()];
        let met = |u: &[f64]| vec![u[0].abs() <= 0.5 + 1e-12, u[1] >= -1e-12];
        let n = narrowing(&targets, &names(2), &met, &|_, u| u);
        assert_eq!(n.all.cells, 21 * 21);
        assert!((n.all.share - 441.0 / 1681.0).abs() < 1e-12);
        // Without a: only y ≥ 0.
        assert_eq!(n.left_out[0].without.cells, 41 * 21);
        assert!((n.left_out[0].kept.unwrap() - 21.0 / 41.0).abs() < 1e-12);
        // Without b: only |x| ≤ 0.5.
        assert_eq!(n.left_out[1].without.cells, 21 * 41);
        // Extents widen the centres by half a cell (0.025), inside the box.
        let (_, a, b) = &n.all.extent[0];
        assert!((a + 0.525).abs() < 1e-12 && (b - 0.525).abs() < 1e-12);
        let (_, a, b) = &n.all.extent[1];
        assert!((a + 0.025).abs() < 1e-12 && (b - 1.0).abs() < 1e-12);
    }

    /// A target implied by another keeps everything the other allows; one
    /// never met empties the set, and what it leaves out is reported.
    #[test]
    fn implied_and_impossible_targets() {
        let targets = vec![
            "wide".to_string(),
            "narrow".to_string(),
            "never".to_string(),
        ];
        let met = |u: &[f64]| vec![u[0] <= 0.5, u[0] <= 0.0, false];
        let n = narrowing(&targets, &names(1), &met, &|_, u| 10.0 * u);
        assert_eq!(n.all.cells, 0);
        assert!(n.all.extent.is_empty());
        assert_eq!(n.left_out[2].without.cells, 21);
        // Natural units: coded −1 … 0 (+ half a cell) is −10 … 0.25.
        let (f, a, b) = &n.left_out[2].without.extent[0];
        assert_eq!(f, "x");
        assert!((a + 10.0).abs() < 1e-12 && (b - 0.25).abs() < 1e-12);
        // Without "wide" the others still hold "never": nothing to keep.
        assert_eq!(n.left_out[0].kept, None);
        assert_eq!(n.left_out[2].kept, Some(0.0));
        let section = n.section();
        assert!(section.contains("| never | 51.22 % |"), "{section}");
        assert!(section.contains("met on 0 % of"), "{section}");
    }

    /// One target has nothing to leave out: no section.
    #[test]
    fn one_target_has_no_section() {
        let targets = vec!["a".to_string()];
        let n = narrowing(
            &targets,
            &names(2),
            &|u: &[f64]| vec![u[0] > 0.0],
            &|_, u| u,
        );
        assert_eq!(n.left_out.len(), 1);
        assert!(n.section().is_empty());
    }
}
