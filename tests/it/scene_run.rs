//! Full angle-of-repose runs of tiny scenes (a few hundred coarse grains,
//! seconds each), checking the run's logic: stages, responses, blocking,
//! errors, determinism, output. The physics trends are in `scene_physics.rs`.

use repose::scene::{SceneError, SceneParams, SceneSettings, run_scene};
use std::path::Path;

/// 300 grains of 2 mm in a small funnel: the cheapest scene that still
/// discharges and heaps.
pub(crate) fn tiny() -> SceneSettings {
    SceneSettings::from_toml_table_str(
        r#"
[funnel]
top_diameter_mm = 30.0
outlet_diameter_mm = 12.0
pipe_length_mm = 4.0
outlet_height_mm = 12.0
[container]
diameter_mm = 80.0
[powder]
grains = 300
diameter_um = 2000.0
young_pa = 5.0e6
[stages]
fill_cap_s = 0.6
discharge_cap_s = 2.0
blocked_time_s = 0.15
heap_cap_s = 0.4
"#,
    )
    .unwrap()
}

fn all() -> Vec<String> {
    Vec::new()
}

#[test]
fn tiny_scene_runs_every_stage_and_is_repeatable() {
    let s = tiny();
    let a = run_scene(&s, &SceneParams::new(), &all(), 7, None).unwrap();
    assert!(a.blocked.is_none(), "{:?} {:?}", a.blocked, a.warnings);
    for k in [
        "porosity_pct",
        "mdot_g_per_25ms",
        "na_tke_mj_per_s",
        "ct_h",
        "particle_steps",
    ] {
        assert!(
            a.responses.contains_key(k),
            "{k} missing: {:?}",
            a.responses
        );
    }
    assert_eq!(a.grains, 300);
    let p = a.responses["porosity_pct"];
    // Settled frictional spheres: between dense random (36 %) and a very loose bed (60 %).
    assert!(p > 30.0 && p < 60.0, "porosity {p}");
    // All the powder left (the series starts at 0 g and ends at the fill).
    let last = a.series.last().unwrap();
    assert!((last.discharged_g - a.mass_g).abs() < 1e-9 && last.in_funnel_g.abs() < 1e-9);
    assert!(a.series.windows(2).all(|w| w[1].t_s > w[0].t_s));
    assert!(a.responses["mdot_g_per_25ms"] > 0.0 && a.responses["na_tke_mj_per_s"] > 0.0);
    assert_eq!(a.particle_steps as f64, a.responses["particle_steps"]);
    assert_eq!(
        a.stages
            .iter()
            .map(|s| s.stage.as_str())
            .collect::<Vec<_>>(),
        ["fill", "discharge", "heap"]
    );
    // Either an angle or a warning saying why not.
    assert!(a.responses.contains_key("aor_deg") || !a.warnings.is_empty());

    // Same seed, same run (ct_h aside).
    let b = run_scene(&s, &SceneParams::new(), &all(), 7, None).unwrap();
    let strip = |m: &std::collections::BTreeMap<String, f64>| {
        let mut m = m.clone();
        m.remove("ct_h");
        m
    };
    assert_eq!(strip(&a.responses), strip(&b.responses));

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("series.csv");
    a.write_time_series_csv(&path).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(text.starts_with("t_s,discharged_g,in_funnel_g,ke_translational_j\n"));
    assert_eq!(text.lines().count(), a.series.len() + 1);
}

#[test]
fn the_published_protocol_inserts_over_time_opens_on_time_and_records_the_landing() {
    // The published timeline on the tiny scene: grains inserted over
    // 0.2 s, the outlet opened at 0.35 s whatever the bed does, and the
    // record kept until the last grain can have landed.
    let mut s = tiny();
    s.fill.insertion_s = 0.2;
    s.stages.open_at_s = Some(0.35);
    s.stages.record_landing = true;
    // Grains of 2 mm leave a surface too rough for the default common
    // volume (the powder at 0.70 solid): measure up to 5 mm.
    s.measure.porosity_funnel_height_mm = Some(5.0);
    let o = run_scene(&s, &SceneParams::new(), &all(), 7, None).unwrap();
    assert!(o.blocked.is_none(), "{:?} {:?}", o.blocked, o.warnings);
    assert_eq!(o.grains, 300);
    let fill = &o.stages[0];
    assert!((fill.end_time_s - 0.35).abs() < 1e-9, "{fill:?}");
    assert!(
        fill.reason.starts_with("opened at 0.350 s"),
        "{}",
        fill.reason
    );
    let dis = &o.stages[1];
    assert!(dis.reason.contains("last grain landed"), "{}", dis.reason);
    // The record goes on for the free fall from the outlet (12 mm: 49 ms)
    // after the funnel is empty.
    let empty = o
        .series
        .iter()
        .find(|r| r.in_funnel_g <= 1e-12)
        .unwrap()
        .t_s;
    let last = o.series.last().unwrap().t_s;
    let fall = (2.0 * 0.012 / 9.81f64).sqrt();
    assert!(
        last - empty >= fall - 1.5e-3 && last - empty <= fall + 1.5e-3,
        "{empty} {last}"
    );
    // The published measurements beside repose's own.
    for k in [
        "aor_side_deg",
        "porosity_funnel_pct",
        "mdot_total_g_per_25ms",
        "na_tke_total_mj_per_s",
    ] {
        assert!(
            o.responses.contains_key(k),
            "{k}: {:?} {:?}",
            o.responses,
            o.warnings
        );
    }
    // The total flow is the whole mass over whole 25 ms intervals.
    let n = o.mass_g / o.responses["mdot_total_g_per_25ms"];
    assert!((n - n.round()).abs() < 1e-9, "{n}");
    // Inserting over time is not the same fill as releasing the cloud at
    // once: a seeded, repeatable and different run.
    let again = run_scene(&s, &SceneParams::new(), &all(), 7, None).unwrap();
    assert_eq!(again.particle_steps, o.particle_steps);
    assert_eq!(again.responses["porosity_pct"], o.responses["porosity_pct"]);
    let at_once = run_scene(&tiny(), &SceneParams::new(), &all(), 7, None).unwrap();
    assert_ne!(
        at_once.responses["porosity_pct"],
        o.responses["porosity_pct"]
    );
    // Refused: opening before the last insertion, and a packed fill over time.
    let mut bad = tiny();
    bad.fill.insertion_s = 0.5;
    bad.stages.open_at_s = Some(0.4);
    let e = bad.validate().unwrap_err();
    assert!(
        e.contains("stages.open_at_s") && e.contains("after the last insertion"),
        "{e}"
    );
    bad.stages.open_at_s = None;
    bad.fill.method = repose::scene::settings::FillMethod::Packed;
    assert!(bad.validate().unwrap_err().contains("fill.insertion_s"));
}

#[test]
fn porosity_only_stops_after_the_fill() {
    let mut s = tiny();
    let dir = tempfile::tempdir().unwrap();
    let vtk = dir.path().join("vtk");
    s.output.vtk_dir = Some(vtk.to_string_lossy().into_owned());
    let wanted = ["porosity_pct".to_string()];
    let o = run_scene(&s, &SceneParams::new(), &wanted, 3, None).unwrap();
    assert!(o.responses.contains_key("porosity_pct"), "{:?}", o.warnings);
    assert!(!o.responses.contains_key("aor_deg") && !o.responses.contains_key("mdot_g_per_25ms"));
    assert!(o.series.is_empty());
    assert_eq!(o.stages.len(), 1);
    // The snapshot of the only stage run: particles and walls.
    for f in ["fill_particles.vtk", "fill_walls.vtk"] {
        let text = std::fs::read_to_string(vtk.join(f)).unwrap();
        assert!(text.starts_with("# vtk DataFile"), "{f}");
    }
    assert!(!vtk.join("heap_particles.vtk").exists());
}

#[test]
fn cohesive_powder_blocks_a_narrow_outlet() {
    // the model chapter's cohesive extreme (C 70 000 J/m³, mu_s 0.8, mu_r 0.7) over
    // an outlet of 3.5 grain diameters: the powder arches.
    let mut s = tiny();
    s.funnel.outlet_diameter_mm = 7.0;
    // With the solver of dem 1b7b423 this extreme (soft 2 mm grains,
    // C 70 000 J/m³) goes unstable at 20 % of the Rayleigh time (overlap 20 R
    // during the fill; at dem 30acd2a it ran); 10 % is stable.
    s.time.step_fraction = 0.1;
    let p = SceneParams::new()
        .with("c_j_per_m3", 70000.0)
        .unwrap()
        .with("mu_s", 0.8)
        .unwrap()
        .with("mu_r", 0.7)
        .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("blocked.csv");
    s.output.time_series_csv = Some(csv.to_string_lossy().into_owned());
    let o = run_scene(&s, &p, &all(), 1, None).unwrap();
    // The series of a blocked run is saved too: it shows the flow stopping.
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), o.series.len() + 1);
    let why = o.blocked.expect("expected a blocked funnel");
    assert!(why.starts_with("blocked"), "{why}");
    assert!(o.contact_model.contains("sjkr"));
    // Only the fill responses and the costs are reported.
    assert!(!o.responses.contains_key("mdot_g_per_25ms") && !o.responses.contains_key("aor_deg"));
    assert!(o.responses.contains_key("ct_h"));
    // It ended within its blocked time of the last grain leaving, well before the cap.
    assert!(o.series.last().unwrap().t_s < s.stages.discharge_cap_s);
}

#[test]
fn errors_are_values() {
    let s = tiny();
    let e = run_scene(&s, &SceneParams::new(), &["aor".to_string()], 1, None).unwrap_err();
    assert!(e.to_string().contains("aor_deg"), "{e}");
    let p = SceneParams::new().with("mu_s", -1.0).unwrap();
    let e = run_scene(&s, &p, &all(), 1, None).unwrap_err();
    assert!(matches!(e, SceneError::Settings(_)), "{e}");
    // An overlap limit no contact can meet: the run stops as an instability
    // with its cause, not with numbers.
    let mut t = tiny();
    t.time.max_overlap_ratio = 1e-6;
    match run_scene(&t, &SceneParams::new(), &all(), 1, None) {
        Err(SceneError::Solver { stage, failure }) => {
            assert_eq!(stage, "fill");
            assert!(failure.to_string().contains("overlap"), "{failure}");
        }
        other => panic!("expected a solver failure, got {other:?}"),
    }
}

#[test]
fn presets_load_and_the_5g_preset_is_the_default_scene() {
    let q = SceneSettings::from_toml_file(Path::new("studies/quickstart-scene.toml")).unwrap();
    assert_eq!(q.powder.grains, Some(3000));
    // The physics study varies the outlet from 6 to 12 mm on this preset.
    for d in [6.0, 8.0, 12.0] {
        let mut v = q.clone();
        v.funnel.outlet_diameter_mm = d;
        v.validate().unwrap();
    }
    let five = SceneSettings::from_toml_file(Path::new("studies/scene-5g.toml")).unwrap();
    assert_eq!(five, SceneSettings::default());
}

#[test]
#[ignore]
fn quick_preset_one_run() {
    // cargo test --release --test it scene_run:: -- --ignored --nocapture
    let s = SceneSettings::from_toml_file(Path::new("studies/quickstart-scene.toml")).unwrap();
    let t = std::time::Instant::now();
    let o = run_scene(&s, &SceneParams::new(), &all(), 1, None).unwrap();
    println!("{:#?}", o.responses);
    println!(
        "blocked {:?}\nwarnings {:#?}\nstages {:#?}",
        o.blocked, o.warnings, o.stages
    );
    println!(
        "grains {} mass {} dt {} model {} wall {:.1}s",
        o.grains,
        o.mass_g,
        o.dt_s,
        o.contact_model,
        t.elapsed().as_secs_f64()
    );
    println!(
        "aor {:?}",
        o.aor.as_ref().map(|a| (
            a.angle_deg,
            a.heap_height,
            a.sector_spread_deg,
            &a.pair_means_deg
        ))
    );
    println!("flow {:?}", o.flow);
}

#[test]
fn each_missing_response_keeps_its_own_reason() {
    // Two responses missing for two reasons: the common volume's top above
    // the bed, and a container so narrow that the heap's toe reaches its
    // wall. Each keeps its reason, not the run's last warning.
    let mut s = tiny();
    s.container.diameter_mm = 32.0;
    s.measure.porosity_funnel_height_mm = Some(19.0);
    let o = run_scene(&s, &SceneParams::new(), &all(), 7, None).unwrap();
    assert!(o.blocked.is_none(), "{:?} {:?}", o.blocked, o.warnings);
    let funnel = &o.missing["porosity_funnel_pct"];
    assert!(
        funnel.starts_with("funnel porosity not measured"),
        "{funnel}"
    );
    let aor = &o.missing["aor_deg"];
    assert!(aor.contains("container wall"), "{aor}");
    assert!(!o.missing.contains_key("porosity_pct"), "{:?}", o.missing);
}
