//! `repose measure STUDY`: measure the stored runs of a DEM study again from
//! the end states they kept (`fill.dump`, `series.csv`, `heap.dump`),
//! with today's measurements and without simulating: a table of every
//! response the scene can give, one row per run.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};

use crate::scene::{self, SceneParams};
use crate::store::Store;

#[derive(clap::Args)]
pub struct MeasureArgs {
    /// The study file (TOML) whose runs to measure.
    pub study: PathBuf,
    /// Output folder (default out/<study name>).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Only these design points, 1-based (repeat the flag); default all.
    #[arg(long)]
    pub index: Vec<usize>,
    /// Only these responses (repeat the flag); default every response the
    /// scene measures.
    #[arg(long)]
    pub response: Vec<String>,
    /// Write the table as JSON to this file as well.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

pub fn run(args: MeasureArgs) -> Result<()> {
    let study = super::common::load_study(Some(&args.study))?;
    let kind = match &study.simulator {
        crate::study::SimulatorSpec::Other { kind, .. } => kind.as_str(),
        crate::study::SimulatorSpec::Replay { .. } => "replay",
    };
    if kind != "dem" {
        bail!(
            "{}: `repose measure` measures the end states of repose's own DEM runs; this study's simulator is `{kind}`",
            args.study.display()
        );
    }
    let out = super::common::out_dir(&study, args.out.as_deref());
    let settings = study
        .scene_settings()
        .map_err(anyhow::Error::msg)
        .with_context(|| format!("{}", args.study.display()))?;
    let names: Vec<String> = if args.response.is_empty() {
        scene::RESPONSES
            .iter()
            .filter(|r| **r != "ct_h")
            .map(|r| r.to_string())
            .collect()
    } else {
        for r in &args.response {
            if !scene::RESPONSES.contains(&r.as_str()) {
                bail!(
                    "--response {r}: the scene measures {}",
                    scene::RESPONSES.join(", ")
                );
            }
        }
        args.response.clone()
    };
    let store = Store::open(&out).with_context(|| format!("{}", out.display()))?;
    let points = crate::pipeline::design_points(&study)?;
    let wanted: Vec<usize> = if args.index.is_empty() {
        (1..=points.len()).collect()
    } else {
        args.index.clone()
    };
    let mut table = Vec::new();
    crate::say!("point\t{}", names.join("\t"));
    for n in wanted {
        if n == 0 || n > points.len() {
            bail!("--index {n}: the design has points 1 to {}", points.len());
        }
        let Some(rec) = store.load(n - 1)? else {
            continue;
        };
        let mut params = SceneParams::new();
        for (k, v) in &rec.values {
            params.set(k, *v).map_err(anyhow::Error::msg)?;
        }
        let s = params.apply(&settings).map_err(anyhow::Error::msg)?;
        let measured = match scene::remeasure::remeasure(&s, &store.work_dir(n - 1)) {
            Ok(m) => m,
            Err(why) => {
                crate::say!("{n}\t{why}");
                continue;
            }
        };
        let mut row = serde_json::Map::new();
        row.insert("point".into(), n.into());
        let cells: Vec<String> = names
            .iter()
            .map(
                |name| match measured.iter().find(|m| m.0 == name.as_str()) {
                    Some((_, Ok(v))) => {
                        row.insert(name.clone(), (*v).into());
                        format!("{v:.4}")
                    }
                    Some((_, Err(why))) => {
                        row.insert(format!("{name}_missing"), why.clone().into());
                        "-".to_string()
                    }
                    None => "-".to_string(),
                },
            )
            .collect();
        crate::say!("{n}\t{}", cells.join("\t"));
        table.push(serde_json::Value::Object(row));
    }
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&table)?;
        crate::util::atomic::write_atomic(path, text.as_bytes())
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}
