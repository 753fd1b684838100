//! The solution regions of a calibration: where in the free factors every
//! target is met (each prediction within its scale of the target), as
//! connected regions with their extent.
//!
//! # Method
//! The free factors' box is sampled on a regular grid in coded units (41
//! points a side for one or two free factors, 21 for three, fewer above, at
//! most about 70 000 cells). A cell is feasible when the surrogates at its
//! centre meet every target. Feasible cells within two grid steps of each
//! other in every factor (one step above three free factors) belong to one
//! region (a flood fill): a thin valley of solutions, narrower than a cell
//! where it runs steeply across the grid, stays one region, and two sets
//! of solutions closer than that (5 % of a range) are one answer anyway. A region is reported with its cell count, its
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

/// The coded centre of grid cell `k` of a grid of `n` points a side in
/// `dim` free factors (the first factor varies fastest).
pub fn cell_centre(k: usize, dim: usize, n: usize) -> Vec<f64> {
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
    let centre = |k: usize| cell_centre(k, dim, n);
    let ok: Vec<bool> = (0..total).map(|k| feasible(&centre(k))).collect();
    let coords = |k: usize| -> Vec<usize> {
        let mut idx = k;
        (0..dim)
            .map(|_| {
                let i = idx % n;
                idx /= n;
                i
            })
            .collect()
    };
    // Neighbours: every cell within `reach` grid steps in each factor.
    let reach: isize = if dim <= 3 { 2 } else { 1 };
    let side = (2 * reach + 1) as usize;
    let offsets: Vec<Vec<isize>> = (0..side.pow(dim as u32))
        .map(|mut k| {
            (0..dim)
                .map(|_| {
                    let o = (k % side) as isize - reach;
                    k /= side;
                    o
                })
                .collect::<Vec<isize>>()
        })
        .filter(|o| o.iter().any(|&x| x != 0))
        .collect();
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
            let at = coords(k);
            for off in &offsets {
                let mut nb = 0;
                let mut stride = 1;
                let mut inside = true;
                for d in 0..dim {
                    let c = at[d] as isize + off[d];
                    if c < 0 || c >= n as isize {
                        inside = false;
                        break;
                    }
                    nb += c as usize * stride;
                    stride *= n;
                }
                if inside && ok[nb] && label[nb] == usize::MAX {
                    label[nb] = id;
                    stack.push(nb);
                }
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

/// A region in the report: natural units, named factors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SolutionRegion {
    /// 1 = the largest.
    pub rank: usize,
    /// Feasible grid cells in it, and its share of the free factors' box.
    pub cells: usize,
    pub share: f64,
    /// (factor, low, high) per free factor, natural units.
    pub extent: Vec<(String, f64, f64)>,
    /// The best grid point in it, natural units of the free factors.
    pub best: Vec<(String, f64)>,
    /// Distinct minima of the inversion that fall in it.
    pub minima: usize,
}

/// Describe `regions` in natural units: `to_natural(d, u)` maps coded
/// value `u` of free factor `d` to its natural value; `minima` are the
/// inversion's minima (coded), counted into the region that holds them.
pub fn describe(
    regions: &Regions,
    names: &[String],
    to_natural: &dyn Fn(usize, f64) -> f64,
    minima: &[Vec<f64>],
) -> Vec<SolutionRegion> {
    let total = regions.per_side.pow(names.len() as u32).max(1);
    regions
        .regions
        .iter()
        .enumerate()
        .map(|(k, r)| SolutionRegion {
            rank: k + 1,
            cells: r.cells,
            share: r.cells as f64 / total as f64,
            extent: r
                .extent_coded
                .iter()
                .enumerate()
                .map(|(d, (a, b))| (names[d].clone(), to_natural(d, *a), to_natural(d, *b)))
                .collect(),
            best: r
                .best_coded
                .iter()
                .enumerate()
                .map(|(d, u)| (names[d].clone(), to_natural(d, *u)))
                .collect(),
            minima: minima.iter().filter(|m| r.holds(m)).count(),
        })
        .collect()
}

/// A response that is not a target: its name, its prediction at a coded
/// free point and its fit's RMSE.
pub struct OtherResponse<'a> {
    pub name: String,
    pub predict: &'a dyn Fn(&[f64]) -> f64,
    pub rmse: f64,
}

/// A region counts as long in a factor when it spans more than this share
/// of the factor's range: the targets then leave that factor open.
pub const LONG_SHARE: f64 = 0.5;

/// What separates the points of `region` (coded, free factors `free` of
/// the study's `names`): the longest free factor if the region is long in
/// it, the targets blind to it (`target_terms`: per target, the factor
/// indices its model's terms hold) and the other responses' spread across
/// the region's feasible `cells` (`others`: name, prediction at a coded
/// free point, RMSE). None when the region is short in every factor.
pub fn separation(
    region: &Region,
    cells: &[Vec<f64>],
    free: &[usize],
    names: &[String],
    range: &dyn Fn(usize) -> f64,
    target_terms: &[(String, Vec<usize>)],
    others: &[OtherResponse<'_>],
) -> Option<Separation> {
    let widths = region.widths();
    let (d, w) = widths
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.total_cmp(b.1))
        .map(|(d, w)| (d, *w))?;
    if w / 2.0 <= LONG_SHARE {
        return None;
    }
    let factor = names[free[d]].clone();
    let blind: Vec<String> = target_terms
        .iter()
        .filter(|(_, fs)| !fs.contains(&free[d]))
        .map(|(t, _)| t.clone())
        .collect();
    let mut separating: Vec<(String, f64)> = others
        .iter()
        .filter(|o| o.rmse > 0.0 && o.rmse.is_finite())
        .map(|o| {
            let (lo, hi) = cells
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |a, c| {
                    let v = (o.predict)(c);
                    (a.0.min(v), a.1.max(v))
                });
            (o.name.clone(), (hi - lo) / o.rmse)
        })
        .filter(|(_, s)| s.is_finite())
        .collect();
    separating.sort_by(|a, b| b.1.total_cmp(&a.1));
    let mut advice = format!(
        "the targets leave {factor} open: the region spans {:.0} % of its range",
        50.0 * w
    );
    if !blind.is_empty() {
        advice.push_str(&format!(
            "; {} do not depend on it at all (no model term holds it)",
            blind.join(", ")
        ));
    }
    match separating.first() {
        Some((r, s)) if *s >= 2.0 => advice.push_str(&format!(
            "; measuring {r} in the laboratory would pick one point: its prediction changes by {s:.1} RMSEs across the region"
        )),
        _ => advice.push_str("; no other response changes by two RMSEs across the region"),
    }
    advice.push_str(&format!("; or fix {factor} at a measured value"));
    Some(Separation {
        factor,
        width: range(free[d]) * w / 2.0,
        targets_blind_to_it: blind,
        separating_responses: separating,
        advice,
    })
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
            assert!(
                (w[0] - 0.4).abs() < 0.06 && (w[1] - 0.4).abs() < 0.06,
                "{w:?}"
            );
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
        assert!(
            find_regions(3, &|_: &[f64]| false, &|_: &[f64]| 0.0)
                .regions
                .is_empty()
        );
    }

    #[test]
    fn a_long_region_names_the_blind_target_and_the_separating_response() {
        // Feasible: a band along u0 (the target depends on u1 only).
        let r = find_regions(2, &|u: &[f64]| u[1].abs() < 0.1, &|u: &[f64]| u[1].abs());
        assert_eq!(r.regions.len(), 1);
        let cells: Vec<Vec<f64>> = r.feasible.iter().map(|c| c.0.clone()).collect();
        let names = vec!["a".to_string(), "b".to_string()];
        let other = |u: &[f64]| 3.0 * u[0];
        let flat = |_: &[f64]| 1.0;
        let sep = separation(
            &r.regions[0],
            &cells,
            &[0, 1],
            &names,
            &|_| 0.5,
            &[("aor".into(), vec![1])],
            &[
                OtherResponse {
                    name: "mdot".into(),
                    predict: &other,
                    rmse: 0.5,
                },
                OtherResponse {
                    name: "tke".into(),
                    predict: &flat,
                    rmse: 0.1,
                },
            ],
        )
        .expect("the band is long in a");
        assert_eq!(sep.factor, "a");
        assert!((sep.width - 0.5).abs() < 1e-9, "{sep:?}");
        assert_eq!(sep.targets_blind_to_it, vec!["aor".to_string()]);
        // mdot changes by 6 across [-1, 1], 12 RMSEs; tke not at all.
        assert_eq!(sep.separating_responses[0].0, "mdot");
        assert!((sep.separating_responses[0].1 - 12.0).abs() < 1e-9);
        assert!(sep.advice.contains("mdot"), "{}", sep.advice);
        // A small disc is short in both: nothing to separate.
        let d = find_regions(2, &|u: &[f64]| u[0].hypot(u[1]) < 0.3, &|_: &[f64]| 0.0);
        assert!(separation(&d.regions[0], &[], &[0, 1], &names, &|_| 1.0, &[], &[]).is_none());
        let desc = describe(
            &d,
            &names,
            &|_, u| 10.0 * u,
            &[vec![0.0, 0.0], vec![0.9, 0.9]],
        );
        assert_eq!(desc[0].minima, 1);
        assert!(desc[0].extent[0].1 < 0.0 && desc[0].extent[0].2 > 0.0);
    }
}
