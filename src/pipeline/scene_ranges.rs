//! A scene study's factor ranges, checked at their ends before any run.
//!
//! The scene refuses impossible settings (a restitution outside (0, 1], a
//! funnel whose outlet is wider than its top), but only once a run lays a
//! point's values over it: a range that reaches past such a bound passed
//! `check` and then failed at every run that touched its end. Laying each
//! factor's low and high over the study's scene, one at a time, finds
//! that at `check`, located at the end that is out of bounds.

use crate::scene::SceneParams;
use crate::study::Study;
use crate::util::source::Source;

/// Refuse a factor whose low or high the study's scene cannot take.
/// Factors that are not scene parameters (an external program's own) are
/// not the scene's to judge.
pub fn check(study: &Study, factors: &[crate::factor::Factor]) -> Result<(), String> {
    // The simulator's own set-up says what is wrong with the scene itself.
    let Ok(scene) = study.scene_settings() else {
        return Ok(());
    };
    for (i, f) in factors.iter().enumerate() {
        for (key, end) in [("low", f.low), ("high", f.high)] {
            let mut p = SceneParams::new();
            if p.set(&f.name, end).is_err() {
                break;
            }
            if let Err(e) = p.apply(&scene) {
                return Err(study.located_entry(
                    "factors",
                    i,
                    key,
                    &format!(
                        "factor `{}` at its {key} = {end} makes a scene that cannot run ({e})",
                        f.name
                    ),
                    "keep the factor's range inside what the scene allows (the message names the bound)",
                ));
            }
        }
    }
    Ok(())
}
