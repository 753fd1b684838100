//! From the runs to the trade-off table: per setting, the seed mean and
//! spread of every response, its error against the reference mean, the
//! cost, the frontier (settings no other setting beats on both cost and
//! error) and the "fast" and "faithful" choices.

// Checks are written `!(x <= limit)` on purpose: a NaN must fail them.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use super::study::{Knob, RunRecord, Setting};
use statrs::statistics::Statistics;
use std::collections::BTreeMap;

/// The responses compared (the scene's, cost aside).
pub const COMPARED: &[&str] = &[
    "aor_deg",
    "porosity_pct",
    "mdot_g_per_25ms",
    "na_tke_mj_per_s",
];

/// One response of one setting.
#[derive(Clone, Debug, serde::Serialize)]
pub struct ResponseStats {
    /// Mean over the seeds that gave the response.
    pub mean: f64,
    /// Sample standard deviation over the seeds (the noise floor).
    pub sd: f64,
    pub n: usize,
    /// mean − reference mean.
    pub error: f64,
    /// |error| / |reference mean|, %.
    pub rel_error_pct: f64,
}

/// One row of the trade-off table.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Row {
    pub setting: Setting,
    pub runs: usize,
    pub failed: usize,
    pub responses: BTreeMap<String, ResponseStats>,
    /// Largest relative error over the compared responses measured, %.
    pub max_rel_error_pct: f64,
    /// Responses the reference measured and this setting did not.
    pub missing: Vec<String>,
    /// Whether every response's error lies within twice the noise floor
    /// (the larger of this setting's and the reference's seed spread, over
    /// the square root of the seed count, as a standard error of the
    /// difference of two means).
    pub within_noise: bool,
    pub mean_wall_s: f64,
    pub mean_particle_steps: f64,
    pub grains: usize,
    pub dt_s: f64,
    /// On the frontier (no setting is both cheaper and more accurate).
    pub frontier: bool,
}

/// Sample mean and standard deviation (NaN below two values).
fn mean_sd(v: &[f64]) -> (f64, f64) {
    (v.mean(), v.std_dev())
}

/// Build the table. The first setting is the reference.
pub fn summarise(settings: &[Setting], runs: &[RunRecord]) -> Result<Vec<Row>, String> {
    let values = |name: &str, resp: &str| -> Vec<f64> {
        runs.iter()
            .filter(|r| r.setting == name)
            .filter_map(|r| r.responses.as_ref()?.get(resp).copied())
            .filter(|v| v.is_finite())
            .collect()
    };
    let reference = settings
        .iter()
        .find(|s| s.knob == Knob::Reference)
        .ok_or("the plan has no reference setting")?;
    let mut ref_stats = BTreeMap::new();
    for &r in COMPARED {
        let v = values(&reference.name, r);
        if !v.is_empty() {
            ref_stats.insert(r, mean_sd(&v));
        }
    }
    if ref_stats.is_empty() {
        return Err("the reference setting gave no response in any seed".into());
    }
    let mut rows = Vec::new();
    for s in settings {
        let mine: Vec<&RunRecord> = runs.iter().filter(|r| r.setting == s.name).collect();
        let ok: Vec<&&RunRecord> = mine.iter().filter(|r| r.responses.is_some()).collect();
        let mut responses = BTreeMap::new();
        let mut max_rel: f64 = 0.0;
        let mut within = true;
        let mut missing = Vec::new();
        for (&r, &(rm, rsd)) in &ref_stats {
            let v = values(&s.name, r);
            if v.is_empty() {
                // Not measured in any seed (e.g. the control volume is not
                // full with less powder): not comparable, so not "within
                // noise", and left out of the largest error.
                within = false;
                missing.push(r.to_string());
                continue;
            }
            let (m, sd) = mean_sd(&v);
            let err = m - rm;
            let rel = if rm != 0.0 {
                100.0 * err.abs() / rm.abs()
            } else {
                f64::NAN
            };
            let noise = sd.max(rsd);
            let n = v.len().min(ok.len().max(1)) as f64;
            if !(err.abs() <= 2.0 * noise * (2.0 / n).sqrt()) {
                within = false;
            }
            if rel.is_finite() {
                max_rel = max_rel.max(rel);
            }
            responses.insert(
                r.to_string(),
                ResponseStats {
                    mean: m,
                    sd,
                    n: v.len(),
                    error: err,
                    rel_error_pct: rel,
                },
            );
        }
        let nrun = mine.len().max(1) as f64;
        rows.push(Row {
            setting: s.clone(),
            runs: mine.len(),
            failed: mine.len() - ok.len(),
            responses,
            max_rel_error_pct: max_rel,
            missing,
            within_noise: within,
            mean_wall_s: mine.iter().map(|r| r.wall_seconds).sum::<f64>() / nrun,
            mean_particle_steps: mine.iter().map(|r| r.particle_steps as f64).sum::<f64>() / nrun,
            grains: mine.iter().map(|r| r.grains).max().unwrap_or(0),
            dt_s: mine.iter().map(|r| r.dt_s).fold(0.0, f64::max),
            frontier: false,
        });
    }
    // The frontier over the non-reference settings: not dominated in
    // (particle-steps, max relative error).
    let n = rows.len();
    for i in 0..n {
        let (ci, ei) = (rows[i].mean_particle_steps, rows[i].max_rel_error_pct);
        if !ei.is_finite() || rows[i].failed > 0 || !rows[i].missing.is_empty() {
            continue;
        }
        let dominated = (0..n).any(|j| {
            j != i
                && rows[j].failed == 0
                && rows[j].missing.is_empty()
                && rows[j].setting.knob != Knob::Reference
                && rows[j].mean_particle_steps <= ci
                && rows[j].max_rel_error_pct <= ei
                && (rows[j].mean_particle_steps < ci || rows[j].max_rel_error_pct < ei)
        });
        rows[i].frontier = !dominated && rows[i].setting.knob != Knob::Reference;
    }
    Ok(rows)
}

/// The named presets picked from the measured table.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Choice {
    pub fast: String,
    pub fast_why: String,
    pub faithful: String,
    pub faithful_why: String,
}

/// "faithful": the cheapest setting whose every response lies within the
/// noise floor of the reference (the reference itself if none is cheaper);
/// "fast": the cheapest setting on the frontier whose largest relative error
/// is at most `fast_tolerance_pct`.
pub fn choose(rows: &[Row], fast_tolerance_pct: f64) -> Choice {
    let ok = |r: &&Row| r.failed == 0 && r.max_rel_error_pct.is_finite();
    fn cheapest(it: Vec<&Row>) -> Option<&Row> {
        it.into_iter()
            .min_by(|a, b| a.mean_particle_steps.total_cmp(&b.mean_particle_steps))
    }
    let reference = rows
        .iter()
        .find(|r| r.setting.knob == Knob::Reference)
        .expect("summarise always returns the reference");
    let faithful = cheapest(
        rows.iter()
            .filter(ok)
            .filter(|r| r.within_noise || r.setting.knob == Knob::Reference)
            .collect(),
    )
    .unwrap_or(reference);
    let fast = cheapest(
        rows.iter()
            .filter(ok)
            .filter(|r| {
                r.frontier && r.missing.is_empty() && r.max_rel_error_pct <= fast_tolerance_pct
            })
            .collect(),
    )
    .unwrap_or(faithful);
    Choice {
        fast: fast.setting.name.clone(),
        fast_why: format!(
            "cheapest frontier setting with every response within {fast_tolerance_pct} % of the reference (largest error {:.1} %, {:.3e} particle-steps)",
            fast.max_rel_error_pct, fast.mean_particle_steps
        ),
        faithful: faithful.setting.name.clone(),
        faithful_why: format!(
            "cheapest setting whose every response lies within the reference's noise floor (largest error {:.1} %, {:.3e} particle-steps)",
            faithful.max_rel_error_pct, faithful.mean_particle_steps
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn setting(name: &str, knob: Knob) -> Setting {
        Setting {
            name: name.into(),
            knob,
            d_um: 1000.0,
            mass_g: 1.0,
            young_pa: 1e7,
            step_fraction: 0.1,
            settle_ke_j_per_kg: 2e-5,
        }
    }

    fn run(name: &str, seed: u64, aor: f64, cost: u64) -> RunRecord {
        RunRecord {
            setting: name.into(),
            seed,
            responses: Some([("aor_deg".to_string(), aor)].into()),
            failure: None,
            wall_seconds: 1.0,
            particle_steps: cost,
            grains: 10,
            dt_s: 1e-5,
            warnings: vec![],
        }
    }

    /// Hand-computed: reference angles 30, 32, 34 (mean 32, sd 2); "a" 33,
    /// 35, 37 (mean 35, sd 2, error 3 = 9.375 %, inside the noise band
    /// 2 · 2 · sqrt(2/3) = 3.27); "b" 40, 40, 40 (error 8 = 25 %, outside).
    /// Costs 1000 / 500 / 100: neither "a" nor "b" beats the other on both.
    #[test]
    fn errors_noise_frontier_and_choice_by_hand() {
        let s = vec![
            setting("ref", Knob::Reference),
            setting("a", Knob::StepFraction),
            setting("b", Knob::StepFraction),
        ];
        let mut runs = vec![];
        for (i, a) in [30.0, 32.0, 34.0].iter().enumerate() {
            runs.push(run("ref", i as u64, *a, 1000));
        }
        for (i, a) in [33.0, 35.0, 37.0].iter().enumerate() {
            runs.push(run("a", i as u64, *a, 500));
        }
        for i in 0..3 {
            runs.push(run("b", i, 40.0, 100));
        }
        let rows = summarise(&s, &runs).unwrap();
        let a = &rows[1].responses["aor_deg"];
        assert!((a.mean - 35.0).abs() < 1e-12 && (a.sd - 2.0).abs() < 1e-12);
        assert!((a.rel_error_pct - 9.375).abs() < 1e-12);
        assert!(rows[1].within_noise && !rows[2].within_noise);
        assert!(rows[1].frontier && rows[2].frontier && !rows[0].frontier);
        let c = choose(&rows, 10.0);
        assert_eq!((c.fast.as_str(), c.faithful.as_str()), ("a", "a"));
        let c = choose(&rows, 30.0);
        assert_eq!(c.fast, "b");
    }
}
