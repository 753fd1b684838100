//! The solution regions of a calibration: where in the free factors every
//! target is met (each prediction within its scale of the target), as
//! connected regions with their extent.
//!
//! # Method
//! The free factors' box is sampled on a regular grid in coded units (41
//! points a side for one or two free factors, 21 for three, fewer above, at
//! most about 70 000 cells). A cell is feasible when the surrogates at its
//! centre meet every target. Feasible cells that share a face belong to one
//! region (a flood fill). A region is reported with its cell count, its
//! extent in each free factor (the range of its cells' centres, widened by
//! half a cell each side) and its best cell (the lowest objective).
//!
//! Two minima of the inversion in one region are one answer with a spread,
//! not two answers: a valley of equally good points (a curve of solutions)
//! is one long region, and its length in a factor says that the targets do
//! not pin that factor down. Two regions are two different answers.
//!
//! # Separating what the targets cannot
//! When a region is long in a factor, [`Separation`] says why and what
//! would help: the targets whose models do not depend on that factor at all
//! (no term contains it), and the other responses (not targets) whose
//! predictions change most across the region, in units of their fit's RMSE,
//! each of which, measured in the laboratory, would pick one point of the
//! region; or fixing the factor itself at a measured value.

use serde::{Deserialize, Serialize};

/// One connected region of feasible points.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Region {
    /// Feasible grid cells in it.
    pub cells: usize,
    /// Extent per free factor, coded (−1 … 1): (low, high).
    pub extent_coded: Vec<(f64, f64)>,
    /// The best cell's centre (coded) and objective.
    pub best_coded: Vec<f64>,
    pub best_objective: f64,
}

impl Region {
    /// The region's width per free factor, coded.
    pub fn widths(&self) -> Vec<f64> {
        self.extent_coded.iter().map(|(a, b)| b - a).collect()
    }

    /// Does the region hold this coded point (within its extent)?
    pub fn holds(&self, coded: &[f64]) -> bool {
        coded
            .iter()
            .zip(&self.extent_coded)
            .all(|(x, (a, b))| *x >= a - 1e-12 && *x <= b + 1e-12)
    }
}

/// The feasible grid: its resolution, the feasible cells' centres (coded)
/// and the regions they form, largest first.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Regions {
    /// Grid points per free factor.
    pub per_side: usize,
    /// Every feasible cell's centre, coded, with the index of its region.
    pub feasible: Vec<(Vec<f64>, usize)>,
    pub regions: Vec<Region>,
}

/// Grid points per side for `dim` free factors.
pub fn per_side(dim: usize) -> usize {
    match dim {
        0 => 1,
        1 | 2 => 41,
        3 => 21,
        d => ((70_000f64).powf(1.0 / d as f64).floor() as usize).max(3),
    }
}

/// The regions of `feasible(u)` over the coded box [−1, 1]^dim, with
/// `objective(u)` to rank points inside a region.
pub fn find_regions(
    dim: usize,
    feasible: &dyn Fn(&[f64]) -> bool,
    objective: &dyn Fn(&[f64]) -> f64,
) -> Regions {
    let n = per_side(dim);
    let total = n.pow(dim as u32);
    let centre = |k: usize| -> Vec<f64> {
        let mut idx = k;
        (0..dim)
            .map(|_| {
                let i = idx % n;
                idx /= n;
                if n == 1 {
                    0.0
                } else {
                    -1.0 + 2.0 * i as f64 / (n - 1) as f64
                }
            })
            .collect()
    };
    let ok: Vec<bool> = (0..total).map(|k| feasible(&centre(k))).collect();
    let mut label = vec![usize::MAX; total];
    let mut regions = Vec::new();
    let half = if n > 1 { 1.0 / (n - 1) as f64 } else { 1.0 };
    for start in 0..total {
        if !ok[start] || label[start] != usize::MAX {
            continue;
        }
        let id = regions.len();
        let mut stack = vec![start];
        label[start] = id;
        let mut members = Vec::new();
        while let Some(k) = stack.pop() {
            members.push(k);
            let mut stride = 1;
            for _ in 0..dim {
                let i = (k / stride) % n;
                for nb in [
                    (i > 0).then(|| k - stride),
                    (i + 1 < n).then(|| k + stride),
                ]
                .into_iter()
                .flatten()
                {
                    if ok[nb] && label[nb] == usize::MAX {
                        label[nb] = id;
                        stack.push(nb);
                    }
                }
                stride *= n;
            }
        }
        let pts: Vec<Vec<f64>> = members.iter().map(|&k| centre(k)).collect();
        let extent_coded = (0..dim)
            .map(|d| {
                let lo = pts.iter().map(|p| p[d]).fold(f64::INFINITY, f64::min);
                let hi = pts.iter().map(|p| p[d]).fold(f64::NEG_INFINITY, f64::max);
                ((lo - half).max(-1.0), (hi + half).min(1.0))
            })
            .collect();
        let (best_coded, best_objective) = pts
            .iter()
            .map(|p| (p.clone(), objective(p)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .expect("a region has a cell");
        regions.push(Region {
            cells: members.len(),
            extent_coded,
            best_coded,
            best_objective,
        });
    }
    // Largest first; relabel the cells to match.
    let mut order: Vec<usize> = (0..regions.len()).collect();
    order.sort_by(|&a, &b| regions[b].cells.cmp(&regions[a].cells));
    let mut rank = vec![0; regions.len()];
    for (r, &o) in order.iter().enumerate() {
        rank[o] = r;
    }
    let feasible_cells = (0..total)
        .filter(|&k| ok[k])
        .map(|k| (centre(k), rank[label[k]]))
        .collect();
    let regions = order.into_iter().map(|o| regions[o].clone()).collect();
    Regions {
        per_side: n,
        feasible: feasible_cells,
        regions,
    }
}

/// What the targets cannot pin down in a region, and what would.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Separation {
    /// The free factor along which the region is longest.
    pub factor: String,
    /// Its width in the region, in natural units.
    pub width: f64,
    /// Targets whose model has no term in that factor.
    pub targets_blind_to_it: Vec<String>,
    /// Other responses by how much their prediction changes across the
    /// region, in RMSEs of their fit, largest first.
    pub separating_responses: Vec<(String, f64)>,
    /// The advice in words.
    pub advice: String,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_discs_are_two_regions_and_a_band_is_one() {
        // Feasible: two discs of radius 0.2 around (±0.5, 0).
        let f = |u: &[f64]| {
            ((u[0] - 0.5).powi(2) + u[1].powi(2)).sqrt() < 0.2
                || ((u[0] + 0.5).powi(2) + u[1].powi(2)).sqrt() < 0.2
        };
        let obj = |u: &[f64]| (u[0].abs() - 0.5).powi(2) + u[1].powi(2);
        let r = find_regions(2, &f, &obj);
        assert_eq!(r.per_side, 41);
        assert_eq!(r.regions.len(), 2);
        for reg in &r.regions {
            let w = reg.widths();
            assert!((w[0] - 0.4).abs() < 0.06 && (w[1] - 0.4).abs() < 0.06, "{w:?}");
            assert!((reg.best_coded[0].abs() - 0.5).abs() < 1e-12 && reg.best_coded[1] == 0.0);
            assert!(reg.holds(&reg.best_coded));
        }
        assert_eq!(r.feasible.len(), r.regions[0].cells + r.regions[1].cells);
        // A curved band (a curve of solutions): one region, long in both.
        let band = |u: &[f64]| (u[1] - u[0] * u[0] + 0.5).abs() < 0.06;
        let r = find_regions(2, &band, &|u: &[f64]| (u[1] - u[0] * u[0] + 0.5).abs());
        assert_eq!(r.regions.len(), 1, "{:?}", r.regions);
        assert!(r.regions[0].widths()[0] > 1.9);
        // Nothing feasible: no region.
        assert!(find_regions(3, &|_: &[f64]| false, &|_: &[f64]| 0.0).regions.is_empty());
    }
}
