//! The surrogate's trade on a DEM study: real designs of the design
//! samplers (full factorial, Latin hypercube, D-optimal) run through the
//! angle-of-repose scene, each fitted with the full quadratic and backward
//! selection, and judged on an independent Latin-hypercube test set run the
//! same way. The published tables cannot show this: their runs are one
//! fixed D-optimal design, so a full factorial or a Latin hypercube can only
//! be imitated by subsets of it.
//!
//! The error is the held-out RMSE divided by the standard deviation of the
//! response over the test set (1 = no better than its mean), as in
//! [`super::surrogate`]; the scene's own noise floor (replicates of the
//! centre point with other packing seeds, divided by the same sd) is the
//! least any surrogate can reach.

use super::surrogate::{Method, TradeRow, held_out_rmse};
use crate::design::{self, SamplerSpec};
use crate::factor::Factor;
use crate::fit::ResponseData;
use crate::fit::terms::full_quadratic;
use crate::scene::{SceneParams, SceneSettings, run_scene};
use rayon::prelude::*;
use statrs::statistics::Statistics;
use std::collections::BTreeMap;

/// The plan of the DEM surrogate trade.
#[derive(Clone, Debug)]
pub struct DemTradePlan {
    pub name: String,
    pub factors: Vec<Factor>,
    /// Design sizes of the Latin-hypercube and D-optimal designs (the full
    /// factorial has its own size, levels^k).
    pub sizes: Vec<usize>,
    /// Runs of the independent test set.
    pub test_runs: usize,
    /// Centre-point replicates for the noise floor.
    pub replicates: usize,
    pub responses: Vec<String>,
    pub seed: u64,
}

/// One scene run of the trade.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DemPoint {
    /// Natural factor values.
    pub x: Vec<f64>,
    pub seed: u64,
    /// Response values; empty when the run failed or was blocked.
    pub y: BTreeMap<String, f64>,
    pub failure: Option<String>,
    pub wall_s: f64,
}

/// The trade's result: its rows (as the replay trade's), the noise floor
/// per response, and every run.
#[derive(Clone, Debug, serde::Serialize)]
pub struct DemTrade {
    pub rows: Vec<TradeRow>,
    /// Centre-point seed-to-seed sd over the test set's sd, per response.
    pub noise_floor: Vec<(String, f64)>,
    pub runs: Vec<DemPoint>,
    pub wall_s: f64,
}

fn natural_rows(
    spec: &SamplerSpec,
    factors: &[Factor],
    seed: u64,
) -> Result<Vec<Vec<f64>>, super::TradeoffError> {
    let terms = full_quadratic(factors.len());
    Ok(design::generate(spec, factors, &terms, seed, std::path::Path::new("."))?.natural)
}

/// Run `points` through the scene (in parallel on the current pool; each
/// run's own result does not depend on that), `log` after each run.
fn run_points(
    scene: &SceneSettings,
    factors: &[Factor],
    points: &[(Vec<f64>, u64)],
    log: &(dyn Fn(&DemPoint) + Sync),
) -> Vec<DemPoint> {
    points
        .par_iter()
        .map(|(x, seed)| {
            let clock = std::time::Instant::now();
            let mut p = SceneParams::new();
            let mut failure = None;
            for (f, v) in factors.iter().zip(x) {
                if let Err(e) = p.set(&f.name, *v) {
                    failure = Some(e);
                }
            }
            let mut y = BTreeMap::new();
            if failure.is_none() {
                match run_scene(scene, &p, &[], *seed, None) {
                    Ok(o) if o.blocked.is_some() => {
                        failure = o.blocked.map(|b| format!("blocked: {b}"));
                    }
                    Ok(o) => y = o.responses,
                    Err(e) => failure = Some(e.to_string()),
                }
            }
            let pt = DemPoint {
                x: x.clone(),
                seed: *seed,
                y,
                failure,
                wall_s: clock.elapsed().as_secs_f64(),
            };
            log(&pt);
            pt
        })
        .collect()
}

/// Run the trade. Every design point gets its own packing seed (from the
/// plan's seed and the point), so a point shared by two designs (the
/// D-optimal designs are subsets of the full factorial) is run once.
pub fn dem_trade(
    scene: &SceneSettings,
    plan: &DemTradePlan,
    log: &(dyn Fn(&DemPoint) + Sync),
) -> Result<DemTrade, super::TradeoffError> {
    let clock = std::time::Instant::now();
    let k = plan.factors.len();
    let mut designs: Vec<(Method, usize, Vec<Vec<f64>>)> = Vec::new();
    let ff = natural_rows(
        &SamplerSpec::FullFactorial {
            center_points: None,
        },
        &plan.factors,
        plan.seed,
    )?;
    designs.push((Method::FullFactorial, ff.len(), ff));
    for &n in &plan.sizes {
        let lhs = natural_rows(
            &SamplerSpec::LatinHypercube {
                n,
                criterion: None,
                iterations: None,
                starts: None,
                center_points: None,
            },
            &plan.factors,
            plan.seed + n as u64,
        )?;
        designs.push((Method::LatinHypercube, n, lhs));
        let dopt = natural_rows(
            &SamplerSpec::DOptimal {
                n,
                starts: None,
                candidates: None,
                keep: None,
                center_points: None,
                exclude: None,
            },
            &plan.factors,
            plan.seed + n as u64,
        )?;
        designs.push((Method::DOptimal, n, dopt));
    }
    let test = natural_rows(
        &SamplerSpec::LatinHypercube {
            n: plan.test_runs,
            criterion: None,
            iterations: None,
            starts: None,
            center_points: None,
        },
        &plan.factors,
        plan.seed ^ 0x7e57,
    )?;
    // Unique training points (bitwise), each with its seed.
    let key = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<u64>>();
    let mut unique: BTreeMap<Vec<u64>, usize> = BTreeMap::new();
    let mut points: Vec<(Vec<f64>, u64)> = Vec::new();
    for (_, _, rows) in &designs {
        for x in rows {
            unique.entry(key(x)).or_insert_with(|| {
                points.push((x.clone(), plan.seed.wrapping_add(1 + points.len() as u64)));
                points.len() - 1
            });
        }
    }
    let n_train = points.len();
    for (i, x) in test.iter().enumerate() {
        points.push((x.clone(), plan.seed.wrapping_add(10_000 + i as u64)));
    }
    let centre: Vec<f64> = plan.factors.iter().map(|f| f.from_coded(0.0)).collect();
    for r in 0..plan.replicates {
        points.push((centre.clone(), plan.seed.wrapping_add(20_000 + r as u64)));
    }
    let runs = run_points(scene, &plan.factors, &points, log);
    let (train_runs, rest) = runs.split_at(n_train);
    let (test_runs, reps) = rest.split_at(plan.test_runs);

    let terms = full_quadratic(k);
    let mut rows = Vec::new();
    let mut floor = Vec::new();
    let test_sd: Vec<f64> = plan
        .responses
        .iter()
        .map(|r| {
            let v: Vec<f64> = test_runs
                .iter()
                .filter_map(|p| p.y.get(r).copied())
                .collect();
            if v.len() > 2 { v.std_dev() } else { f64::NAN }
        })
        .collect();
    for (r, name) in plan.responses.iter().enumerate() {
        let v: Vec<f64> = reps.iter().filter_map(|p| p.y.get(name).copied()).collect();
        floor.push((
            name.clone(),
            if v.len() > 1 {
                v.std_dev() / test_sd[r]
            } else {
                f64::NAN
            },
        ));
    }
    for (method, n, rows_x) in &designs {
        let idx: Vec<usize> = rows_x.iter().map(|x| unique[&key(x)]).collect();
        let mut nrmse = Vec::new();
        let mut failed = 0;
        for (r, name) in plan.responses.iter().enumerate() {
            let data = ResponseData {
                response: name.clone(),
                unit: String::new(),
                factors: plan.factors.clone(),
                runs: idx.iter().map(|i| format!("{}", i + 1)).collect(),
                x: idx.iter().map(|&i| train_runs[i].x.clone()).collect(),
                y: idx
                    .iter()
                    .map(|&i| {
                        let p = &train_runs[i];
                        p.y.get(name).copied().ok_or_else(|| {
                            p.failure.clone().unwrap_or_else(|| "not measured".into())
                        })
                    })
                    .collect(),
            };
            let test = test_runs
                .iter()
                .filter_map(|p| p.y.get(name).map(|&y| (&p.x[..], y)));
            let e =
                held_out_rmse(&data, &terms, plan.seed, test).map_or(f64::NAN, |e| e / test_sd[r]);
            if !e.is_finite() {
                failed += 1;
            }
            nrmse.push((name.clone(), e));
        }
        rows.push(TradeRow::new(
            plan.name.clone(),
            *method,
            *n,
            nrmse,
            failed,
            1,
        ));
    }
    rows.sort_by_key(|r| (r.runs, r.method as u8));
    Ok(DemTrade {
        rows,
        noise_floor: floor,
        runs,
        wall_s: clock.elapsed().as_secs_f64(),
    })
}
