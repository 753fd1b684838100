//! The picture of a run's settled heap from what the run kept: its end
//! state (a dump of positions and radii) and the scene it ran in, with the
//! run's own factor values applied, since a factor may move a wall (the
//! outlet's height, the dish's size). `repose picture` draws any stored
//! run; `run` draws the first confirming run of a calibration into the
//! report, so a user sees the heap they calibrated.

use std::path::Path;

use super::charts::heap::{FunnelOutline, HeapInput, HeapWalls, heap_picture};
use crate::scene::{SceneParams, SceneSettings};

/// The heap picture (SVG) of the dump at `dump`, in `scene` with `values`
/// (factor name, value) applied; `name` says which run it is in the title.
pub fn heap_svg(
    dump: &Path,
    scene: &SceneSettings,
    values: &[(String, f64)],
    name: &str,
) -> Result<(String, usize), String> {
    let mut params = SceneParams::new();
    for (k, v) in values {
        params.set(k, *v)?;
    }
    let s = params.apply(scene)?;
    let g = s.geometry();
    let (pos, rad) = crate::scene::dump::read_dump(dump)?;
    let grains = pos.len();
    let input = HeapInput {
        title: format!("Heap of {name}: {grains} grains"),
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
    let svg = heap_picture(&input).map_err(|e| e.to_string())?;
    Ok((svg, grains))
}
