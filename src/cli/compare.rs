//! `repose compare A B`: two campaigns of the same points side by side
//! (repose's solver and LIGGGHTS on one scene, say), from their stores.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};

use crate::pipeline;
use crate::report::compare::{self, RunView};
use crate::store::Store;

#[derive(clap::Args)]
pub struct CompareArgs {
    /// The first study (its runs' labels name their point: `C/1`, `C/2`, ...).
    pub a: PathBuf,
    /// The second study, run at the same points.
    pub b: PathBuf,
    /// The first study's store (default out/<its name>).
    #[arg(long)]
    pub store_a: Option<PathBuf>,
    /// The second study's store (default out/<its name>).
    #[arg(long)]
    pub store_b: Option<PathBuf>,
    /// Compare the rise of a response between two points, as
    /// `response:from:to` (repeatable).
    #[arg(long, default_value = "porosity_pct:C:H")]
    pub rise: Vec<String>,
    /// Write NAME.md and NAME.json (e.g. figures/crosscheck_liggghts).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

fn campaign(path: &Path, store: Option<&Path>) -> Result<(String, compare::Campaign, Vec<String>)> {
    let study = super::common::load_study(Some(path))?;
    let dir = super::common::out_dir(&study, store);
    let points = pipeline::design_points(&study)?;
    let records = pipeline::stored_records(&study, &points, &Store::open(&dir)?)?;
    let stored: Vec<_> = records.iter().flatten().collect();
    if stored.is_empty() {
        bail!("{}: no stored run of {}", dir.display(), path.display());
    }
    let c = compare::group(stored.iter().map(|r| RunView {
        label: &r.run,
        responses: &r.result.responses,
        failed: r.result.failure.is_some(),
        wall_s: r.result.wall_s,
        particle_steps: r.result.particle_steps,
    }));
    let responses = study.responses.iter().map(|r| r.name.clone()).collect();
    Ok((study.name.clone(), c, responses))
}

pub fn run(args: CompareArgs) -> Result<()> {
    let (na, a, responses) = campaign(&args.a, args.store_a.as_deref())?;
    let (nb, b, _) = campaign(&args.b, args.store_b.as_deref())?;
    let rises: Vec<(&str, &str, &str)> = args
        .rise
        .iter()
        .map(|r| {
            let p: Vec<&str> = r.split(':').collect();
            match p.as_slice() {
                [x, y, z] => Ok((*x, *y, *z)),
                _ => bail!("--rise {r}: write response:from:to, e.g. porosity_pct:C:H"),
            }
        })
        .collect::<Result<_>>()?;
    let c = compare::compare(&na, &a, &nb, &b, &responses, &rises);
    let md = c.markdown();
    if let Some(out) = &args.out {
        if let Some(dir) = out.parent() {
            std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        }
        let head = format!(
            "# {na} against {nb}\n\nMade with `repose compare {} {}`; the runs of each point grouped by their label, means ± seed standard deviations (runs).\n\n",
            args.a.display(),
            args.b.display()
        );
        std::fs::write(out.with_extension("md"), format!("{head}{md}"))?;
        std::fs::write(
            out.with_extension("json"),
            serde_json::to_string_pretty(&c)?,
        )?;
    }
    crate::say!("{md}");
    Ok(())
}
