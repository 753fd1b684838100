//! `repose learning-curve STUDY`: runs to a calibrated answer, one-shot
//! designs against adaptive refinement, on a replay study's table.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};

use crate::pipeline::learning::{CurveSpec, LearningCurve, learning_curve};
use crate::report::charts::{LearningInput, learning_graph, write_svg};
use crate::util::atomic::write_atomic;

#[derive(clap::Args)]
pub struct LearningArgs {
    /// A study whose simulator is a replay of a table (the pool of runs),
    /// with a [calibration].
    pub study: PathBuf,
    /// The model, as a formula (default: the study's).
    #[arg(long)]
    pub terms: Option<String>,
    /// Smallest one-shot design and the adaptive start.
    #[arg(long, default_value_t = 10)]
    pub start: usize,
    /// Largest design.
    #[arg(long, default_value_t = 40)]
    pub max: usize,
    /// Runs added per adaptive round.
    #[arg(long, default_value_t = 4)]
    pub add: usize,
    /// Repeats (seeds of the exchange).
    #[arg(long, default_value_t = 3)]
    pub repeats: usize,
    /// Distance from the full table's answer that counts as there.
    #[arg(long, default_value_t = 0.02)]
    pub within: f64,
    /// Measure the distance on these calibrated factors only
    /// (comma-separated; default all).
    #[arg(long, value_delimiter = ',')]
    pub on: Vec<String>,
    /// Move the targets to the full table's predictions at this point
    /// (`mu_r=0.58,e=0.566`): reachable targets whose answer is known.
    #[arg(long, value_delimiter = ',')]
    pub targets_at: Vec<String>,
    /// Write NAME.json and NAME.svg (e.g. figures/learning_curve_spherolac100).
    #[arg(long)]
    pub out: PathBuf,
}

fn summary(c: &LearningCurve) -> String {
    let full: Vec<String> = c
        .full
        .iter()
        .map(|(n, v)| format!("{n} = {v:.4}"))
        .collect();
    let adaptive: Vec<String> = c
        .adaptive_runs_needed
        .iter()
        .map(|r| r.map_or("not within".into(), |r| r.to_string()))
        .collect();
    let moved: Vec<String> = c
        .targets_moved_to
        .iter()
        .map(|(r, v)| format!("{r} = {v:.4}"))
        .collect();
    format!(
        "{}: {}full table ({} runs) answer {}; model {}\n  one-shot D-optimal: within {} from {} runs (median of {} repeats)\n  adaptive from {}: within {} from {} runs (per repeat)",
        c.study,
        if moved.is_empty() {
            String::new()
        } else {
            format!("targets moved to {}; ", moved.join(", "))
        },
        c.pool,
        full.join(", "),
        c.terms.join(" + "),
        c.spec.within,
        c.one_shot_runs_needed
            .map_or("no size up to the maximum".into(), |r| r.to_string()),
        c.spec.repeats,
        c.spec.start,
        c.spec.within,
        adaptive.join(", ")
    ) + &c
        .looser
        .iter()
        .map(|l| {
            let a: Vec<String> = l
                .adaptive
                .iter()
                .map(|r| r.map_or("not within".into(), |r| r.to_string()))
                .collect();
            format!(
                "\n  within {}: one-shot from {}, adaptive from {}",
                l.within,
                l.one_shot
                    .map_or("no size up to the maximum".into(), |r| r.to_string()),
                a.join(", ")
            )
        })
        .collect::<String>()
}

pub fn run(a: LearningArgs) -> Result<()> {
    let study = super::common::load_study(Some(&a.study))?;
    if a.start == 0
        || a.max < a.start
        || a.add == 0
        || a.repeats == 0
        || a.within.is_nan()
        || a.within <= 0.0
    {
        bail!("need 0 < --start ≤ --max, --add ≥ 1, --repeats ≥ 1 and --within > 0");
    }
    let spec = CurveSpec {
        start: a.start,
        max: a.max,
        add: a.add,
        repeats: a.repeats,
        within: a.within,
        formula: a.terms.clone(),
        on: a.on.clone(),
        targets_at: a
            .targets_at
            .iter()
            .map(|kv| {
                let (k, v) = kv
                    .split_once('=')
                    .with_context(|| format!("--targets-at {kv}: write factor=value"))?;
                let v: f64 = v
                    .trim()
                    .parse()
                    .with_context(|| format!("--targets-at {kv}: `{v}` is not a number"))?;
                Ok((k.trim().to_string(), v))
            })
            .collect::<Result<_>>()?,
    };
    // The inversions write their files somewhere: a scratch folder, removed.
    let scratch = std::env::temp_dir().join(format!("repose-learning-{}", std::process::id()));
    std::fs::create_dir_all(&scratch).with_context(|| format!("creating {}", scratch.display()))?;
    let c = learning_curve(&study, &spec, &scratch);
    let _ = std::fs::remove_dir_all(&scratch);
    let c = c?;
    crate::say!("{}", summary(&c));
    let json = a.out.with_extension("json");
    write_atomic(&json, serde_json::to_string_pretty(&c)?.as_bytes())?;
    let input = LearningInput {
        title: format!("{}: runs to the calibrated answer", c.study),
        one_shot: c.one_shot.iter().map(|p| (p.runs, p.distance)).collect(),
        one_shot_median: c.one_shot_median.clone(),
        adaptive: c
            .adaptive
            .iter()
            .map(|t| t.iter().map(|p| (p.runs, p.distance)).collect())
            .collect(),
        within: spec.within,
        y_label: "largest |Δ| of the calibrated factors from the full table's answer".into(),
    };
    let svg = learning_graph(&input)?;
    let path = a.out.with_extension("svg");
    write_svg(&path, &svg)?;
    crate::say!("wrote {} and {}", json.display(), path.display());
    Ok(())
}
