//! From the stored runs of the trade to its table: per setting and point,
//! the seed mean and spread of every response and its error against the
//! reference's mean at the same point; per setting, its cost and whether it
//! keeps the reference's answer. Two choices follow:
//! - **faithful**: the cheapest setting whose angle of repose and porosity
//!   stay within the reference's seed spread (its pooled standard deviation
//!   over the points) at every point;
//! - **fast**: the cheapest whose angle stays within 1° and porosity within
//!   0.5 points at every point.

// Checks are written `!(x <= limit)` on purpose: a NaN must fail them.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::plan::{Knob, POINTS, Setting};
use std::collections::BTreeMap;

/// The responses compared (the scene's, cost aside).
pub const COMPARED: &[&str] = &[
    "aor_deg",
    "aor_cone_deg",
    "porosity_pct",
    "mdot_g_per_25ms",
    "na_tke_mj_per_s",
];

/// The responses the choices are judged on, with the "fast" tolerance.
pub const JUDGED: [(&str, f64); 2] = [("aor_deg", 1.0), ("porosity_pct", 0.5)];

/// One stored run of the trade, as the summary needs it.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct TradeRun {
    pub setting: String,
    pub point: String,
    pub seed: usize,
    /// Responses measured (none when the run failed).
    pub responses: BTreeMap<String, f64>,
    pub failure: Option<String>,
    pub wall_s: f64,
    pub particle_steps: f64,
}

/// One response of one setting at one point.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Stat {
    pub mean: f64,
    /// Sample standard deviation over the seeds (NaN for one seed).
    pub sd: f64,
    pub n: usize,
    /// mean − the reference's mean at the point.
    pub error: f64,
}

/// A setting at one point.
#[derive(Clone, Debug, serde::Serialize)]
pub struct PointRow {
    pub point: String,
    pub runs: usize,
    pub failed: usize,
    pub responses: BTreeMap<String, Stat>,
}

/// One row of the trade table.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Row {
    pub setting: Setting,
    pub points: Vec<PointRow>,
    /// Every planned run is stored.
    pub complete: bool,
    pub runs: usize,
    pub failed: usize,
    pub mean_wall_s: f64,
    pub mean_particle_steps: f64,
    pub grains: usize,
    pub dt_s: f64,
    /// Largest |error| over the points, per judged response.
    pub max_abs_error: BTreeMap<String, f64>,
    /// Largest judged error in units of the fast tolerance (1° and 0.5
    /// points): at most 1 is "fast".
    pub score: f64,
    pub faithful: bool,
    pub fast: bool,
    /// Not dominated in (cost, score) by another complete setting.
    pub frontier: bool,
}

/// The trade table and its choices.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Summary {
    pub rows: Vec<Row>,
    /// The reference's seed standard deviation per response, pooled over
    /// the points (the faithful tolerance).
    pub reference_sd: BTreeMap<String, f64>,
    pub faithful: String,
    pub fast: String,
}

use crate::util::stats::mean_sd;

/// A setting's grain count and time step (s), from its scene.
pub type SceneSize<'a> = &'a dyn Fn(&Setting) -> Result<(usize, f64), super::TradeoffError>;

/// Build the table from the runs; `scene` gives each setting's grain count
/// and time step.
pub fn summarise(
    settings: &[Setting],
    runs: &[TradeRun],
    scene: SceneSize<'_>,
) -> Result<Summary, super::TradeoffError> {
    let reference = settings
        .iter()
        .find(|s| s.knob == Knob::Reference)
        .ok_or_else(|| super::TradeoffError::Plan("the plan has no reference setting".into()))?;
    let values = |set: &str, point: &str, resp: &str| -> Vec<f64> {
        runs.iter()
            .filter(|r| r.setting == set && r.point == point)
            .filter_map(|r| r.responses.get(resp).copied())
            .filter(|v| v.is_finite())
            .collect()
    };
    // Reference means per point and pooled standard deviations.
    let mut ref_mean: BTreeMap<(&str, &str), f64> = BTreeMap::new();
    let mut reference_sd = BTreeMap::new();
    for &resp in COMPARED {
        let (mut ss, mut df) = (0.0, 0.0);
        for p in &POINTS {
            let v = values(&reference.name, p.name, resp);
            if v.is_empty() {
                continue;
            }
            let (m, sd) = mean_sd(&v);
            ref_mean.insert((p.name, resp), m);
            if v.len() > 1 {
                ss += sd * sd * (v.len() - 1) as f64;
                df += (v.len() - 1) as f64;
            }
        }
        if df > 0.0 {
            reference_sd.insert(resp.to_string(), (ss / df).sqrt());
        }
    }
    let mut rows = Vec::new();
    for set in settings {
        let mine: Vec<&TradeRun> = runs.iter().filter(|r| r.setting == set.name).collect();
        let mut points = Vec::new();
        let mut max_abs_error: BTreeMap<String, f64> = BTreeMap::new();
        let mut judged_everywhere = true;
        for p in &POINTS {
            let here: Vec<&&TradeRun> = mine.iter().filter(|r| r.point == p.name).collect();
            let failed = here.iter().filter(|r| r.failure.is_some()).count();
            let mut responses = BTreeMap::new();
            for &resp in COMPARED {
                let v = values(&set.name, p.name, resp);
                let Some(&rm) = ref_mean.get(&(p.name, resp)) else {
                    continue;
                };
                if v.is_empty() {
                    continue;
                }
                let (m, sd) = mean_sd(&v);
                responses.insert(
                    resp.to_string(),
                    Stat {
                        mean: m,
                        sd,
                        n: v.len(),
                        error: m - rm,
                    },
                );
            }
            for (resp, _) in JUDGED {
                match responses.get(resp) {
                    Some(s) => {
                        let e = max_abs_error.entry(resp.to_string()).or_insert(0.0);
                        *e = e.max(s.error.abs());
                    }
                    None => judged_everywhere = false,
                }
            }
            points.push(PointRow {
                point: p.name.to_string(),
                runs: here.len(),
                failed,
                responses,
            });
        }
        let failed = mine.iter().filter(|r| r.failure.is_some()).count();
        let complete = mine.len() >= set.seeds * POINTS.len();
        let n = mine.len().max(1) as f64;
        let (grains, dt_s) = scene(set)?;
        let score = if judged_everywhere {
            JUDGED
                .iter()
                .map(|(r, tol)| max_abs_error.get(*r).copied().unwrap_or(f64::NAN) / tol)
                .fold(0.0, f64::max)
        } else {
            f64::NAN
        };
        let usable = complete && failed == 0 && judged_everywhere;
        let faithful = usable
            && JUDGED.iter().all(|(r, _)| {
                let tol = reference_sd.get(*r).copied().unwrap_or(f64::NAN);
                max_abs_error.get(*r).is_some_and(|e| *e <= tol)
            });
        rows.push(Row {
            setting: set.clone(),
            points,
            complete,
            runs: mine.len(),
            failed,
            mean_wall_s: mine.iter().map(|r| r.wall_s).sum::<f64>() / n,
            mean_particle_steps: mine.iter().map(|r| r.particle_steps).sum::<f64>() / n,
            grains,
            dt_s,
            max_abs_error,
            score,
            faithful,
            fast: usable && score <= 1.0,
            frontier: false,
        });
    }
    let eligible = |r: &Row| r.complete && r.failed == 0 && r.score.is_finite();
    for i in 0..rows.len() {
        if !eligible(&rows[i]) || rows[i].setting.knob == Knob::Reference {
            continue;
        }
        let (c, e) = (rows[i].mean_particle_steps, rows[i].score);
        let dominated = rows.iter().enumerate().any(|(j, o)| {
            j != i
                && eligible(o)
                && o.setting.knob != Knob::Reference
                && o.mean_particle_steps <= c
                && o.score <= e
                && (o.mean_particle_steps < c || o.score < e)
        });
        rows[i].frontier = !dominated;
    }
    let cheapest = |pick: &dyn Fn(&Row) -> bool| {
        rows.iter()
            .filter(|r| r.setting.knob != Knob::Reference && pick(r))
            .min_by(|a, b| a.mean_particle_steps.total_cmp(&b.mean_particle_steps))
            .map(|r| r.setting.name.clone())
    };
    let faithful = cheapest(&|r| r.faithful).unwrap_or_else(|| reference.name.clone());
    let fast = cheapest(&|r| r.fast).unwrap_or_else(|| faithful.clone());
    Ok(Summary {
        rows,
        reference_sd,
        faithful,
        fast,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tradeoff::plan::SceneKnobs;

    fn setting(name: &str, knob: Knob, seeds: usize) -> Setting {
        Setting {
            name: name.into(),
            knob,
            knobs: SceneKnobs {
                mass_g: 1.0,
                d_um: 1000.0,
                youngs_modulus: 1e7,
                step_fraction: 0.2,
                settle_ke_j_per_kg: 2e-5,
                fill_solid_fraction: 0.2,
                damped_step: false,
            },
            seeds,
        }
    }

    fn run(set: &str, point: &str, seed: usize, aor: f64, por: f64, cost: f64) -> TradeRun {
        TradeRun {
            setting: set.into(),
            point: point.into(),
            seed,
            responses: [
                ("aor_deg".to_string(), aor),
                ("porosity_pct".to_string(), por),
            ]
            .into(),
            failure: None,
            wall_s: cost / 1e6,
            particle_steps: cost,
        }
    }

    /// Hand-computed. Reference angles 30, 32, 34 at every point (sd 2) and
    /// porosity 45, 45.5, 46 (sd 0.5): pooled sd 2° and 0.5 points. "a" is
    /// off by +1.5° and -0.4 points at every point: within the spread
    /// (faithful), not within 1° (not fast; score 1.5). "b" is off by +0.8°
    /// and +0.2 at C and H but +0.9° and -0.45 at L: fast (score 0.9).
    #[test]
    fn errors_choices_and_frontier_by_hand() {
        let s = vec![
            setting("ref", Knob::Reference, 3),
            setting("a", Knob::StepFraction, 1),
            setting("b", Knob::Combined, 1),
            setting("c", Knob::PowderMass, 2),
        ];
        let mut runs = vec![];
        for p in ["C", "H", "L"] {
            for (k, (a, q)) in [(30.0, 45.0), (32.0, 45.5), (34.0, 46.0)]
                .iter()
                .enumerate()
            {
                runs.push(run("ref", p, k + 1, *a, *q, 1000.0));
            }
            runs.push(run("a", p, 1, 33.5, 45.1, 500.0));
            let (da, dq) = if p == "L" { (0.9, -0.45) } else { (0.8, 0.2) };
            runs.push(run("b", p, 1, 32.0 + da, 45.5 + dq, 100.0));
        }
        // "c" has run only one of its six rows.
        runs.push(run("c", "C", 1, 32.0, 45.5, 10.0));
        let sz = |_: &Setting| Ok((10, 1e-5));
        let t = summarise(&s, &runs, &sz).unwrap();
        assert!((t.reference_sd["aor_deg"] - 2.0).abs() < 1e-12);
        assert!((t.reference_sd["porosity_pct"] - 0.5).abs() < 1e-12);
        let a = &t.rows[1];
        assert!((a.max_abs_error["aor_deg"] - 1.5).abs() < 1e-12);
        assert!(a.faithful && !a.fast && (a.score - 1.5).abs() < 1e-12);
        let b = &t.rows[2];
        assert!(b.fast && b.faithful && (b.score - 0.9).abs() < 1e-12);
        assert!((b.points[2].responses["porosity_pct"].error + 0.45).abs() < 1e-12);
        assert!(!t.rows[3].complete && !t.rows[3].fast && !t.rows[3].frontier);
        // b is cheaper and more accurate: a is dominated.
        assert!(b.frontier && !a.frontier);
        assert_eq!((t.faithful.as_str(), t.fast.as_str()), ("b", "b"));
    }
}
