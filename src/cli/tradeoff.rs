//! `repose tradeoff`: the speed–accuracy study of the angle-of-repose scene
//! (reference and one-knob cheaper settings, several seeds each; table,
//! frontier chart, "fast" and "faithful" presets) and the surrogate's trade
//! on the published data (prediction error against the number of runs).

use crate::scene::SceneSettings;
use crate::tradeoff::{dem_surrogate, output, study, summary, surrogate, surrogate_chart};
use anyhow::{Context, anyhow};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct TradeoffArgs {
    /// Folder for the table, charts and presets.
    #[arg(long, default_value = "tradeoff-out")]
    pub out: PathBuf,
    /// Packing seeds per setting (at least 3 for a noise floor).
    #[arg(long, default_value_t = 3)]
    pub seeds: usize,
    /// Fewer settings and a cheaper reference (to measure the cost first).
    #[arg(long)]
    pub quick: bool,
    /// Base scene preset (the quick preset by default).
    #[arg(long, default_value = "studies/quickstart-scene.toml")]
    pub base: PathBuf,
    /// Largest relative error (%) of any response the "fast" preset may have.
    #[arg(long, default_value_t = 10.0)]
    pub fast_tolerance: f64,
    /// Also write the presets here as `scene-fast.toml` and
    /// `scene-faithful.toml` (e.g. `studies`).
    #[arg(long)]
    pub presets_dir: Option<PathBuf>,
    /// Summarise the scene runs already in OUT/tradeoff.json (same base,
    /// seeds and --quick) instead of running them again: redraws the table
    /// and chart and rewrites the presets.
    #[arg(long)]
    pub reuse: bool,
    /// Only the surrogate trade (no scene runs).
    #[arg(long)]
    pub surrogate_only: bool,
    /// Skip the surrogate trade.
    #[arg(long)]
    pub no_surrogate: bool,
    /// Folder of the published tables.
    #[arg(long, default_value = "data")]
    pub data: PathBuf,
    /// Also run the surrogate trade on a DEM study: full factorial, Latin
    /// hypercube and D-optimal designs of the quickstart's three factors run
    /// through the base scene, judged on an independent test set.
    #[arg(long)]
    pub dem_surrogate: bool,
    /// Seeds per (method, design size) in the surrogate trade.
    #[arg(long, default_value_t = 8)]
    pub surrogate_seeds: u64,
}

pub fn run(a: TradeoffArgs) -> anyhow::Result<()> {
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let clock = std::time::Instant::now();
    if !a.surrogate_only {
        scene_trade(&a)?;
    }
    if !a.no_surrogate {
        surrogate_trade(&a)?;
    }
    if a.dem_surrogate {
        dem_surrogate_trade(&a)?;
    }
    eprintln!("tradeoff: done in {:.1} s", clock.elapsed().as_secs_f64());
    Ok(())
}

fn scene_trade(a: &TradeoffArgs) -> anyhow::Result<()> {
    if a.seeds < 2 {
        return Err(anyhow!(
            "--seeds must be at least 2 to measure a noise floor (3 or more advised)"
        ));
    }
    let base = SceneSettings::from_toml_file(&a.base).map_err(|e| anyhow!(e))?;
    let plan = study::plan(&base, a.seeds, a.quick);
    eprintln!(
        "tradeoff: {} settings x {} seeds on {}",
        plan.settings.len(),
        plan.seeds.len(),
        a.base.display()
    );
    let runs = if a.reuse {
        let path = a.out.join("tradeoff.json");
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("--reuse reads {}", path.display()))?;
        let v: serde_json::Value = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a trade-off record", path.display()))?;
        let runs: Vec<study::RunRecord> = serde_json::from_value(v["runs"].clone())
            .with_context(|| format!("{}: its `runs` list", path.display()))?;
        for s in &plan.settings {
            if !runs.iter().any(|r| r.setting == s.name) {
                return Err(anyhow!(
                    "{}: no runs of setting `{}`; run without --reuse, or with the --seeds and --quick of the saved trade",
                    path.display(),
                    s.name
                ));
            }
        }
        runs
    } else {
        study::run_plan(&base, &plan, |r| {
            eprintln!(
                "  {:14} seed {}  {:6.1} s  {:.3e} particle-steps  {}",
                r.setting,
                r.seed,
                r.wall_seconds,
                r.particle_steps as f64,
                match (&r.responses, &r.failure) {
                    (Some(m), _) => m
                        .iter()
                        .map(|(k, v)| format!("{k} {v:.3}"))
                        .collect::<Vec<_>>()
                        .join(" "),
                    (None, Some(f)) => format!("FAILED: {f}"),
                    (None, None) => String::new(),
                }
            )
        })
        .map_err(|e| anyhow!(e))?
    };
    let rows = summary::summarise(&plan.settings, &runs).map_err(|e| anyhow!(e))?;
    let choice = summary::choose(&rows, a.fast_tolerance);
    let md = output::markdown(&rows, &choice);
    std::fs::write(a.out.join("tradeoff.md"), &md)?;
    output::write_csv(&rows, &a.out.join("tradeoff.csv")).map_err(|e| anyhow!(e))?;
    let json = serde_json::json!({ "plan": plan, "rows": rows, "runs": runs, "choice": choice });
    std::fs::write(
        a.out.join("tradeoff.json"),
        serde_json::to_string_pretty(&json)?,
    )?;
    let svg = output::frontier_svg(&rows, &choice, "Angle-of-repose scene: error against cost")
        .map_err(|e| anyhow!(e))?;
    output::write_chart(&a.out.join("tradeoff_frontier.svg"), &svg).map_err(|e| anyhow!(e))?;
    if let Some(dir) = &a.presets_dir {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        for (name, why) in [
            ("fast", &choice.fast_why),
            ("faithful", &choice.faithful_why),
        ] {
            let pick = if name == "fast" {
                &choice.fast
            } else {
                &choice.faithful
            };
            let setting = plan
                .settings
                .iter()
                .find(|s| &s.name == pick)
                .expect("the choice names a planned setting");
            let scene = setting.scene(&base).map_err(|e| anyhow!(e))?;
            let row = rows.iter().find(|r| &r.setting.name == pick).expect("row");
            let figures: Vec<String> = row
                .responses
                .iter()
                .map(|(k, v)| format!("{k} {:.3} ± {:.3} (error {:+.3})", v.mean, v.sd, v.error))
                .collect();
            let header = format!(
                "Scene preset \"{name}\" chosen by `repose tradeoff` from the measured frontier:\nsetting `{pick}` over {}: {why}.\nMeasured ({} seeds): {}.\nMean wall time {:.1} s, {:.3e} particle-steps, {} grains.\nA study includes it with   [scene]  preset = \"scene-{name}.toml\"",
                a.base.display(),
                row.runs,
                figures.join("; "),
                row.mean_wall_s,
                row.mean_particle_steps,
                row.grains
            );
            output::write_preset(&scene, &dir.join(format!("scene-{name}.toml")), &header)
                .map_err(|e| anyhow!(e))?;
        }
    }
    println!("{md}");
    Ok(())
}

fn surrogate_trade(a: &TradeoffArgs) -> anyhow::Result<()> {
    let responses = [
        "aor_deg",
        "porosity_pct",
        "mdot_g_per_25ms",
        "na_tke_mj_per_s",
    ];
    let mut rows = Vec::new();
    let mut names = Vec::new();
    for file in ["spherolac100_table3.csv", "inhalac251_table4.csv"] {
        let t = surrogate::load_table(&a.data.join(file), &responses).map_err(|e| anyhow!(e))?;
        let n = t.coded.len();
        let p = crate::fit::terms::full_quadratic(t.factors.len()).len();
        // From just above the term count to five runs short of all of them
        // (five held out at least), in five steps.
        let lo = p + 2;
        let hi = n - 5;
        let sizes: Vec<usize> = (0..5).map(|i| lo + (hi - lo) * i / 4).collect();
        eprintln!(
            "surrogate trade: {} ({n} runs, {p} terms), sizes {sizes:?}",
            t.name
        );
        rows.extend(surrogate::trade(&t, &sizes, a.surrogate_seeds));
        names.push(t.name.clone());
    }
    let md = surrogate_chart::trade_markdown(&rows);
    std::fs::write(a.out.join("surrogate_trade.md"), &md)?;
    std::fs::write(
        a.out.join("surrogate_trade.json"),
        serde_json::to_string_pretty(&rows)?,
    )?;
    let svg = surrogate_chart::trade_svg(&rows, &names).map_err(|e| anyhow!(e))?;
    output::write_chart(&a.out.join("surrogate_trade.svg"), &svg).map_err(|e| anyhow!(e))?;
    println!("{md}");
    Ok(())
}

fn dem_surrogate_trade(a: &TradeoffArgs) -> anyhow::Result<()> {
    let base = SceneSettings::from_toml_file(&a.base).map_err(|e| anyhow!(e))?;
    // The quickstart's factors (μs, μr, e and their ranges), from the
    // embedded study itself rather than a copy of it.
    let quickstart = super::common::load_study(None)?;
    let plan = dem_surrogate::DemTradePlan {
        name: format!("DEM, {}", a.base.display()),
        factors: quickstart.factors.clone(),
        // From two runs above the ten terms of the full quadratic (a
        // saturated design leaves no residual to select terms with) to 20.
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
    std::fs::write(a.out.join("dem_surrogate_trade.md"), &md)?;
    std::fs::write(
        a.out.join("dem_surrogate_trade.json"),
        serde_json::to_string_pretty(&trade)?,
    )?;
    let svg = surrogate_chart::trade_svg(&trade.rows, std::slice::from_ref(&plan.name))
        .map_err(|e| anyhow!(e))?;
    output::write_chart(&a.out.join("dem_surrogate_trade.svg"), &svg).map_err(|e| anyhow!(e))?;
    println!("{md}");
    Ok(())
}
