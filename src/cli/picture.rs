//! `repose picture RUN --study STUDY`: one SVG picture of a stored run's
//! settled heap (`heap.dump`, or any dump file), a side view and a top
//! view of the grains coloured by height with the scene's walls outlined,
//! for a look at a run without ParaView.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

use crate::report::charts::heap::{FunnelOutline, HeapInput, HeapWalls, heap_picture};
use crate::scene::remeasure::HEAP_DUMP;
use crate::scene::{SceneParams, SceneSettings};
use crate::store::RunRecord;
use crate::util::source::Source;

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
    let base = study.base_dir().map_err(anyhow::Error::msg)?;
    let scene = SceneSettings::from_table(&study.scene.clone().unwrap_or_default(), &base)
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
    let mut params = SceneParams::new();
    if let Some(r) = &record {
        for (k, v) in &r.values {
            params.set(k, *v).map_err(anyhow::Error::msg)?;
        }
    }
    let s = params.apply(&scene).map_err(anyhow::Error::msg)?;
    let g = s.geometry();
    let (pos, rad) = crate::scene::dump::read_dump(&dump).map_err(anyhow::Error::msg)?;
    let name = match &record {
        Some(r) => {
            let values: Vec<String> = r.values.iter().map(|(k, v)| format!("{k} {v}")).collect();
            format!(
                "{} (run {}: {})",
                folder.file_name().unwrap_or_default().to_string_lossy(),
                r.run,
                values.join(", ")
            )
        }
        None => dump.display().to_string(),
    };
    let input = HeapInput {
        title: format!("Heap of {name}: {} grains", pos.len()),
        grains: pos.into_iter().zip(rad).collect(),
        walls: HeapWalls {
            container_radius: g.container_radius,
            container_wall_height: g.container_wall_height,
            funnel: Some(FunnelOutline {
                z_outlet: g.z_outlet,
                z_cone_bottom: g.z_cone_bottom,
                z_cone_top: g.z_cone_top,
                r_outlet: g.r_outlet,
                r_top: g.r_top,
            }),
        },
    };
    let svg = heap_picture(&input)?;
    crate::report::charts::write_svg(&args.out, &svg)
        .with_context(|| format!("writing {}", args.out.display()))?;
    crate::say!(
        "{}: {} ({} kB){}",
        args.out.display(),
        input.title,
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
