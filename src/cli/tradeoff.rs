//! `repose tradeoff`: the speed–accuracy trade of the angle-of-repose scene
//! and of the surrogate.
//!
//! - `plan`: write the scene trade's design table (every setting, point and
//!   seed) beside its study; its runs go through the results store
//!   (`repose run-point`, `repose run --simulate-only`, `repose submit`);
//! - `summarise`: the table, the frontier chart and the two chosen scenes
//!   ("faithful", "fast") from the stored runs;
//! - `surrogate`: the surrogate's trade on the published data (prediction
//!   error against the number of runs), and with `--dem` on DEM designs.

use crate::pipeline;
use crate::scene::SceneSettings;
use crate::store::Store;
use crate::tradeoff::{dem_surrogate, output, plan, summary, surrogate, surrogate_chart};
use anyhow::{Context, anyhow, bail};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
pub struct TradeoffArgs {
    #[command(subcommand)]
    pub what: TradeoffCommand,
}

#[derive(clap::Subcommand)]
pub enum TradeoffCommand {
    /// Write the scene trade's design table (rows are only ever appended)
    Plan {
        /// The trade's study file; its table is written beside it.
        #[arg(default_value = "studies/tradeoff-5g.toml")]
        study: PathBuf,
    },
    /// Summarise the stored runs: table, frontier chart, chosen scenes
    Summarise {
        /// The trade's study file.
        #[arg(default_value = "studies/tradeoff-5g.toml")]
        study: PathBuf,
        /// Its results store (default out/<study name>).
        #[arg(long)]
        store: Option<PathBuf>,
        /// Folder for tradeoff.md, .csv, .json and tradeoff_frontier.svg.
        #[arg(long, default_value = "figures")]
        out: PathBuf,
        /// Also write the chosen scenes here as `scene-fast.toml` and
        /// `scene-faithful.toml` (e.g. `studies`).
        #[arg(long)]
        presets_dir: Option<PathBuf>,
    },
    /// The surrogate's trade: prediction error against design size
    Surrogate {
        /// Folder for the tables and charts.
        #[arg(long, default_value = "figures")]
        out: PathBuf,
        /// Folder of the published tables.
        #[arg(long, default_value = "data")]
        data: PathBuf,
        /// Also run it on a DEM study: full factorial, Latin hypercube and
        /// D-optimal designs of the quickstart's factors run through
        /// the base scene, judged on an independent test set.
        #[arg(long)]
        dem: bool,
        /// The DEM trade's base scene preset.
        #[arg(long, default_value = "studies/scene-5g-fast.toml")]
        base: PathBuf,
        /// Seeds per (method, design size).
        #[arg(long, default_value_t = 8)]
        seeds: u64,
    },
}

pub fn run(a: TradeoffArgs) -> anyhow::Result<()> {
    match a.what {
        TradeoffCommand::Plan { study } => plan_table(&study),
        TradeoffCommand::Summarise {
            study,
            store,
            out,
            presets_dir,
        } => summarise(&study, store.as_deref(), &out, presets_dir.as_deref()),
        TradeoffCommand::Surrogate {
            out,
            data,
            dem,
            base,
            seeds,
        } => {
            std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
            surrogate_trade(&out, &data, seeds)?;
            if dem {
                dem_surrogate_trade(&out, &base)?;
            }
            Ok(())
        }
    }
}

/// The base scene of the trade's study (its `[scene]` table).
fn base_scene(study: &Path) -> anyhow::Result<SceneSettings> {
    SceneSettings::from_toml_file(study).map_err(|e| anyhow!(e))
}

/// The design table a study names (`[design] table = "..."`), resolved.
fn table_path(study: &Path) -> anyhow::Result<PathBuf> {
    let text = crate::util::input::read_text(study)
        .with_context(|| format!("reading {}", study.display()))?;
    let doc: toml::Table = text
        .parse()
        .with_context(|| format!("parsing {}", study.display()))?;
    let name = doc
        .get("design")
        .and_then(|d| d.get("table"))
        .and_then(|t| t.as_str())
        .ok_or_else(|| anyhow!("{}: [design] names no table", study.display()))?;
    Ok(study.parent().unwrap_or(Path::new(".")).join(name))
}

fn plan_table(study: &Path) -> anyhow::Result<()> {
    let base = base_scene(study)?;
    let settings = plan::settings(&base);
    let csv = plan::design_csv(&settings);
    let path = table_path(study)?;
    if let Ok(old) = std::fs::read_to_string(&path) {
        plan::appends_only(&old, &csv).map_err(|e| anyhow!("{}: {e}", path.display()))?;
    }
    crate::util::atomic::write_atomic(&path, csv.as_bytes())
        .with_context(|| format!("writing {}", path.display()))?;
    let rows = csv.lines().count() - 1;
    crate::say!(
        "{}: {rows} runs ({} settings at {} points)",
        path.display(),
        settings.len(),
        plan::POINTS.len()
    );
    Ok(())
}

fn summarise(
    study_path: &Path,
    store: Option<&Path>,
    out: &Path,
    presets_dir: Option<&Path>,
) -> anyhow::Result<()> {
    let study = super::common::load_study(Some(study_path))?;
    let store_dir = super::common::out_dir(&study, store);
    let base = base_scene(study_path)?;
    let settings = plan::settings(&base);
    let points = pipeline::design_points(&study)?;
    let records = pipeline::stored_records(&study, &points, &Store::open(&store_dir)?)?;
    let mut runs = Vec::new();
    for rec in records.iter().flatten() {
        let Some((setting, point, seed)) = plan::parse_label(&rec.run) else {
            bail!(
                "{}: run label `{}` is not setting/point/seed",
                store_dir.display(),
                rec.run
            );
        };
        runs.push(summary::TradeRun {
            setting: setting.to_string(),
            point: point.to_string(),
            seed,
            responses: rec.result.responses.clone(),
            failure: rec.result.failure.clone(),
            wall_s: rec.result.wall_s,
            particle_steps: rec.result.particle_steps.unwrap_or(0.0),
        });
    }
    if runs.is_empty() {
        bail!(
            "{}: no stored run yet; run the points first (repose run-point {} --index I)",
            store_dir.display(),
            study_path.display()
        );
    }
    let scene_of = |s: &plan::Setting| -> Result<(usize, f64), crate::tradeoff::TradeoffError> {
        let sc = s.knobs.scene(&base)?;
        Ok((sc.grain_count(), sc.time_step().0))
    };
    let t = summary::summarise(&settings, &runs, &scene_of).map_err(|e| anyhow!(e))?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let md = output::markdown(&t);
    let header = format!(
        "# The scene's speed–accuracy trade

Made with `repose tradeoff summarise {}` from the runs of `{}` ({} of {} stored). The reference is `{}`; every setting ran at the points C (mu_s 0.48, mu_r 0.4, e 0.3255), H (0.85, 0.75, 0.6) and L (0.1, 0.05, 0.051).

",
        study_path.display(),
        study_path.display(),
        runs.len(),
        points.len(),
        study.scene.as_ref().and_then(|s| s.get("preset")).and_then(|p| p.as_str()).unwrap_or("the study's scene")
    );
    std::fs::write(out.join("tradeoff.md"), format!("{header}{md}"))?;
    output::write_csv(&t, &out.join("tradeoff.csv")).map_err(|e| anyhow!(e))?;
    let json = serde_json::json!({ "summary": t, "runs": runs });
    std::fs::write(
        out.join("tradeoff.json"),
        serde_json::to_string_pretty(&json)?,
    )?;
    match output::frontier_svg(
        &t,
        "Angle-of-repose scene: error against cost (5 g reference)",
    ) {
        Ok(svg) => {
            output::write_chart(&out.join("tradeoff_frontier.svg"), &svg).map_err(|e| anyhow!(e))?
        }
        Err(e) => crate::say!("frontier chart not drawn: {e}"),
    }
    if let Some(dir) = presets_dir {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        for (name, pick, why) in [
            (
                "fast",
                &t.fast,
                "the cheapest whose angle of repose stays within 1° and porosity within 0.5 points of the reference at every point",
            ),
            (
                "faithful",
                &t.faithful,
                "the cheapest whose angle of repose and porosity stay within the reference's seed spread at every point",
            ),
        ] {
            let row = t
                .rows
                .iter()
                .find(|r| &r.setting.name == pick)
                .expect("a chosen row");
            let scene = row.setting.knobs.scene(&base).map_err(|e| anyhow!(e))?;
            let errors: Vec<String> = row
                .points
                .iter()
                .map(|p| {
                    let e = |k: &str| p.responses.get(k).map_or(f64::NAN, |s| s.error);
                    format!(
                        "{} {:+.2}° / {:+.2} pts",
                        p.point,
                        e("aor_deg"),
                        e("porosity_pct")
                    )
                })
                .collect();
            let text = format!(
                "Scene \"{name}\": setting `{pick}` of the trade against the 5 g reference ({}), {why}.
Measured error (angle / porosity) at each point: {}.
Cost per run: {:.3e} particle-steps, {:.1} s wall on one core, {} grains.
Made by `repose tradeoff summarise {} --presets-dir {}`.
A study includes it with   [scene]  preset = \"scene-{name}.toml\"",
                study_path.display(),
                errors.join(", "),
                row.mean_particle_steps,
                row.mean_wall_s,
                row.grains,
                study_path.display(),
                dir.display()
            );
            output::write_preset(&scene, &dir.join(format!("scene-{name}.toml")), &text)
                .map_err(|e| anyhow!(e))?;
        }
    }
    crate::say!("{md}");
    Ok(())
}

fn surrogate_trade(out: &Path, data: &Path, seeds: u64) -> anyhow::Result<()> {
    let responses = [
        "aor_deg",
        "porosity_pct",
        "mdot_g_per_25ms",
        "na_tke_mj_per_s",
    ];
    let mut rows = Vec::new();
    let mut names = Vec::new();
    for file in ["spherolac100_table3.csv", "inhalac251_table4.csv"] {
        let t = surrogate::load_table(&data.join(file), &responses).map_err(|e| anyhow!(e))?;
        let n = t.coded.len();
        let p = crate::fit::terms::full_quadratic(t.factors.len()).len();
        // From just above the term count to five runs short of all of them
        // (five held out at least), in five steps.
        let lo = p + 2;
        let hi = n - 5;
        let sizes: Vec<usize> = (0..5).map(|i| lo + (hi - lo) * i / 4).collect();
        crate::say_err!(
            "surrogate trade: {} ({n} runs, {p} terms), sizes {sizes:?}",
            t.name
        );
        rows.extend(surrogate::trade(&t, &sizes, seeds));
        names.push(t.name.clone());
    }
    let md = surrogate_chart::trade_markdown(&rows);
    std::fs::write(out.join("surrogate_trade.md"), &md)?;
    std::fs::write(
        out.join("surrogate_trade.json"),
        serde_json::to_string_pretty(&rows)?,
    )?;
    let svg = surrogate_chart::trade_svg(&rows, &names).map_err(|e| anyhow!(e))?;
    output::write_chart(&out.join("surrogate_trade.svg"), &svg).map_err(|e| anyhow!(e))?;
    crate::say!("{md}");
    Ok(())
}

fn dem_surrogate_trade(out: &Path, base_path: &Path) -> anyhow::Result<()> {
    let base = SceneSettings::from_toml_file(base_path).map_err(|e| anyhow!(e))?;
    // The quickstart's factors and their ranges, from the embedded study
    // itself rather than a copy of it (figures/dem_surrogate_trade.md was
    // made when the quickstart also varied μs).
    let quickstart = super::common::load_study(None)?;
    let plan = dem_surrogate::DemTradePlan {
        name: format!("DEM, {}", base_path.display()),
        factors: quickstart.factors.clone(),
        // From two runs above the terms of a three-factor full quadratic
        // (a saturated design leaves no residual to select terms with) to 20.
        sizes: vec![12, 16, 20],
        test_runs: 20,
        replicates: 4,
        responses: vec![
            "aor_deg".into(),
            "porosity_pct".into(),
            "mdot_g_per_25ms".into(),
            "na_tke_mj_per_s".into(),
        ],
        seed: 8,
    };
    let pb = indicatif::ProgressBar::new(0);
    pb.set_style(
        indicatif::ProgressStyle::with_template("DEM surrogate trade {bar:30} {pos} runs  {msg}")
            .expect("valid template"),
    );
    let log = |p: &dem_surrogate::DemPoint| {
        pb.inc(1);
        if let Some(f) = &p.failure {
            pb.println(format!("run at {:?} failed: {f}", p.x));
        }
    };
    let trade = dem_surrogate::dem_trade(&base, &plan, &log).map_err(|e| anyhow!(e))?;
    pb.finish_and_clear();
    let mut md = surrogate_chart::trade_markdown(&trade.rows);
    md.push_str("\nNoise floor (centre-point seed-to-seed sd / test-set sd): ");
    let floor: Vec<String> = trade
        .noise_floor
        .iter()
        .map(|(k, v)| format!("{k} {v:.3}"))
        .collect();
    md.push_str(&floor.join(", "));
    md.push_str(&format!(
        ".\n{} scene runs in {:.0} s.\n",
        trade.runs.len(),
        trade.wall_s
    ));
    std::fs::write(out.join("dem_surrogate_trade.md"), &md)?;
    std::fs::write(
        out.join("dem_surrogate_trade.json"),
        serde_json::to_string_pretty(&trade)?,
    )?;
    let svg = surrogate_chart::trade_svg(&trade.rows, std::slice::from_ref(&plan.name))
        .map_err(|e| anyhow!(e))?;
    output::write_chart(&out.join("dem_surrogate_trade.svg"), &svg).map_err(|e| anyhow!(e))?;
    crate::say!("{md}");
    Ok(())
}
