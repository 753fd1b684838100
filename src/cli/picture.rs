//! `repose picture RUN --study STUDY`: one SVG picture of a stored run's
//! settled heap (`heap.dump`, or any dump file), a side view and a top
//! view of the grains coloured by height with the scene's walls outlined,
//! for a look at a run without ParaView.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

use crate::report::heap_figure::heap_svg;
use crate::scene::remeasure::HEAP_DUMP;
use crate::store::RunRecord;

#[derive(clap::Args)]
pub struct PictureArgs {
    /// A run's folder (its `heap.dump` is drawn) or a dump file.
    pub run: PathBuf,
    /// The study the run belongs to: its scene gives the walls.
    #[arg(long)]
    pub study: PathBuf,
    /// The SVG file to write.
    #[arg(long, default_value = "heap.svg")]
    pub out: PathBuf,
}

pub fn run(args: PictureArgs) -> Result<()> {
    let (dump, folder) = if args.run.is_dir() {
        (args.run.join(HEAP_DUMP), args.run.clone())
    } else {
        let folder = args.run.parent().map(Path::to_path_buf).unwrap_or_default();
        (args.run.clone(), folder)
    };
    if !dump.exists() {
        bail!(
            "{}: no such dump; give a run folder holding {HEAP_DUMP} (a run of a study whose [simulator] keeps dumps) or a dump file",
            dump.display()
        );
    }
    let study = super::common::load_study(Some(&args.study))?;
    let scene = study
        .scene_settings()
        .map_err(anyhow::Error::msg)
        .with_context(|| format!("{}", args.study.display()))?;
    // The run's own factor values, from the record the store keeps beside
    // its folder (`point-0008.json` beside `point-0008/`): a factor may
    // move a wall (the outlet's height, the dish's size).
    let record_path = folder.with_extension("json");
    let record: Option<RunRecord> = match std::fs::read_to_string(&record_path) {
        Ok(text) => Some(
            serde_json::from_str(&text)
                .with_context(|| format!("{}: not a run record", record_path.display()))?,
        ),
        Err(_) => None,
    };
    let values: Vec<(String, f64)> = record
        .as_ref()
        .map(|r| r.values.iter().map(|(k, v)| (k.clone(), *v)).collect())
        .unwrap_or_default();
    let name = match &record {
        Some(r) => {
            let at: Vec<String> = r
                .values
                .iter()
                .map(|(k, v)| format!("{k} {}", crate::util::fmt::fmt_num(*v)))
                .collect();
            format!(
                "{} (run {}: {})",
                folder.file_name().unwrap_or_default().to_string_lossy(),
                r.run,
                at.join(", ")
            )
        }
        None => dump.display().to_string(),
    };
    let (svg, grains) = heap_svg(&dump, &scene, &values, &name).map_err(anyhow::Error::msg)?;
    crate::report::charts::write_svg(&args.out, &svg)
        .with_context(|| format!("writing {}", args.out.display()))?;
    crate::say!(
        "{}: heap of {name}, {grains} grains ({} kB){}",
        args.out.display(),
        svg.len() / 1000,
        if record.is_none() {
            format!(
                "; no run record at {}, so the walls are the study's scene as written",
                record_path.display()
            )
        } else {
            String::new()
        }
    );
    Ok(())
}
