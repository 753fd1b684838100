//! Full angle-of-repose runs of small scenes (seconds each).

use repose::scene::{SceneParams, SceneSettings, run_scene};
use std::path::Path;

fn quick() -> SceneSettings {
    SceneSettings::from_toml_file(Path::new("studies/quickstart-scene.toml")).unwrap()
}

#[test]
#[ignore]
fn quick_preset_one_run() {
    let s = quick();
    let t = std::time::Instant::now();
    let o = run_scene(&s, &SceneParams::new(), &[], 1, None).unwrap();
    println!("{:#?}", o.responses);
    println!("blocked {:?}\nwarnings {:#?}\nstages {:#?}", o.blocked, o.warnings, o.stages);
    println!("grains {} mass {} dt {} model {} wall {:.1}s", o.grains, o.mass_g, o.dt_s, o.contact_model, t.elapsed().as_secs_f64());
    println!("aor {:?}", o.aor.as_ref().map(|a| (a.angle_deg, a.heap_height, a.sector_spread_deg, &a.pair_means_deg)));
    println!("flow {:?}", o.flow);
}
