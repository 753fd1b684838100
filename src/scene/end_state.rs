//! The one code that measures a scene's end states, whoever simulated them:
//! the filled funnel (porosity), the discharge record (flow) and the settled
//! heap (both angles of repose). repose's own run (`stages`) and the
//! LIGGGHTS dumps (`sim::external::liggghts`) both call it, so two programs
//! are always compared on the same measurement.

use crate::scene::measure::{
    self, AorMeasurement, AorOptions, BedOptions, ControlCylinder, FlowMeasurement, FunnelBore,
    HeapFrame, PorosityMeasurement,
};
use crate::scene::settings::{ControlVolumeKind, SceneSettings};

/// What the porosity was measured in, for the record.
#[derive(Clone, Debug, PartialEq)]
pub struct PorosityRecord {
    pub measurement: PorosityMeasurement,
    /// The control volume's extent: (lowest z, highest z, largest radius), m.
    pub extent: (f64, f64, f64),
    /// The lowest point of the bed's surface over the volume, m (`None` for
    /// a fixed cylinder, whose top is checked against the surface instead).
    pub surface_z: Option<f64>,
}

/// The funnel's bore of a scene.
pub fn bore(s: &SceneSettings) -> FunnelBore {
    let g = s.geometry();
    FunnelBore {
        z_outlet: g.z_outlet,
        z_cone_bottom: g.z_cone_bottom,
        z_cone_top: g.z_cone_top,
        r_outlet: g.r_outlet,
        r_top: g.r_top,
    }
}

/// Porosity of the filled, settled funnel (grain centres and radii, m).
/// `Err` says why it could not be measured (the bed does not cover the
/// control volume).
pub fn fill_porosity(
    s: &SceneSettings,
    positions: &[[f64; 3]],
    radii: &[f64],
) -> Result<PorosityRecord, String> {
    let cvs = &s.measure.porosity_cv;
    let g = s.geometry();
    let d = 2.0 * s.grain_radius();
    match cvs.kind {
        ControlVolumeKind::Bed => {
            let opts = BedOptions {
                wall_clearance: cvs.wall_clearance_diameters * d,
                surface_clearance: cvs.surface_clearance_diameters * d,
                slab: 0.5 * d,
                grain_diameter: d,
            };
            let bed = measure::bed_volume(&bore(s), positions, radii, &opts)
                .map_err(|e| format!("porosity not measured: {e}"))?;
            let m = measure::porosity_of_stack(&bed.slabs, positions, radii)?;
            let top = bed.slabs.last().expect("a bed volume has slabs");
            let widest = bed.slabs.iter().map(|c| c.radius).fold(0.0, f64::max);
            Ok(PorosityRecord {
                measurement: m,
                extent: (bed.slabs[0].z_min, top.z_max, widest),
                surface_z: Some(bed.surface_z),
            })
        }
        ControlVolumeKind::Cylinder => {
            let z0 = g.z_cone_bottom + 1e-3 * cvs.bottom_mm;
            let cv = ControlCylinder {
                axis_xy: [0.0, 0.0],
                radius: 1e-3 * cvs.radius_mm,
                z_min: z0,
                z_max: z0 + 1e-3 * cvs.height_mm,
            };
            // The bed surface over the control volume: the lowest of the
            // highest grain tops in its four quadrants, counting every grain
            // that reaches into the cylinder (centre within its radius plus
            // the grain's), so that a quadrant is not empty merely because
            // coarse grains are centred just outside it.
            let mut tops = [f64::NEG_INFINITY; 4];
            for (p, r) in positions.iter().zip(radii) {
                if p[0].hypot(p[1]) <= cv.radius + r {
                    let k = ((p[1].atan2(p[0]) + std::f64::consts::PI) / std::f64::consts::TAU
                        * 4.0) as usize;
                    tops[k.min(3)] = tops[k.min(3)].max(p[2] + r);
                }
            }
            let surface = tops.iter().copied().fold(f64::INFINITY, f64::min);
            if surface < cv.z_max {
                return Err(format!(
                    "porosity not measured: the settled bed's surface ({:.1} mm above the cone's narrow end) is below the top of the control volume ({:.1} mm); lower measure.porosity_cv.height_mm or bottom_mm, or add powder",
                    (surface - g.z_cone_bottom) * 1e3,
                    (cv.z_max - g.z_cone_bottom) * 1e3
                ));
            }
            let m = measure::porosity(&cv, positions, radii)?;
            Ok(PorosityRecord {
                measurement: m,
                extent: (cv.z_min, cv.z_max, cv.radius),
                surface_z: None,
            })
        }
    }
}

/// A solid fraction above random close packing (0.64) and its funnel's
/// wall layer: no settled bed of spheres in the funnel is denser, so the
/// powder's volume at it puts the default common volume below every bed's
/// surface, with room for the surface's roughness at the walls.
pub const DENSEST_BED: f64 = 0.70;

/// The top of the funnel's common volume, m: `measure.porosity_funnel_height_mm`
/// above the outlet, or where the powder would stand at [`DENSEST_BED`].
pub fn funnel_common_top(s: &SceneSettings) -> f64 {
    let g = s.geometry();
    match s.measure.porosity_funnel_height_mm {
        Some(h) => g.z_outlet + 1e-3 * h,
        None => g.height_holding(s.powder_mass() / (s.powder.density_kg_m3 * DENSEST_BED)),
    }
}

/// Porosity in the funnel's common volume (`porosity_funnel_pct`): the
/// funnel's inside, to its walls, from the stopper to [`funnel_common_top`],
/// the same volume for every run of a scene, as the published study
/// measured "in the funnel". The grains cannot cross the walls and the
/// stopper, so the solid volume is exactly the grains' parts below the top
/// plane. With `measure.porosity_funnel_radius_mm` it is a post-processor's
/// clip instead: the whole grains whose centres lie in that cylinder, over
/// its volume. `Err` when the settled bed's surface dips below the top.
pub fn funnel_porosity(
    s: &SceneSettings,
    positions: &[[f64; 3]],
    radii: &[f64],
) -> Result<PorosityRecord, String> {
    let g = s.geometry();
    let d = 2.0 * s.grain_radius();
    let top = funnel_common_top(s);
    let opts = BedOptions {
        wall_clearance: 0.0,
        surface_clearance: 0.0,
        slab: 0.5 * d,
        grain_diameter: d,
    };
    let covered = measure::bed_volume(&bore(s), positions, radii, &opts)
        .map_err(|e| format!("funnel porosity not measured: {e}"))?;
    let surface = covered.slabs.last().map_or(f64::NEG_INFINITY, |c| c.z_max);
    if surface < top {
        return Err(format!(
            "funnel porosity not measured: the settled bed's surface dips to {:.1} mm above the outlet, below the common volume's top at {:.1} mm; lower measure.porosity_funnel_height_mm",
            (surface - g.z_outlet) * 1e3,
            (top - g.z_outlet) * 1e3
        ));
    }
    let (inside, rad): (Vec<[f64; 3]>, Vec<f64>) = positions
        .iter()
        .zip(radii)
        .filter(|(p, _)| p[2] > g.z_outlet)
        .map(|(p, r)| (*p, *r))
        .unzip();
    let (solid, volume) = match s.measure.porosity_funnel_radius_mm {
        None => (
            measure::solid_below(&inside, &rad, top),
            g.funnel_volume_below(top),
        ),
        // A clip of the grains' centres, whole grains counted.
        Some(r_mm) => {
            let r = 1e-3 * r_mm;
            let solid = inside
                .iter()
                .zip(&rad)
                .filter(|(p, _)| p[2] <= top && p[0].hypot(p[1]) <= r)
                .map(|(_, r)| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
                .sum();
            (solid, std::f64::consts::PI * r * r * (top - g.z_outlet))
        }
    };
    let cut = inside
        .iter()
        .zip(&rad)
        .filter(|(p, r)| (p[2] - top).abs() < **r)
        .count();
    let below = inside
        .iter()
        .zip(&rad)
        .filter(|(p, r)| p[2] - **r < top)
        .count();
    Ok(PorosityRecord {
        measurement: PorosityMeasurement {
            porosity_pct: 100.0 * (1.0 - solid / volume),
            solid_volume: solid,
            control_volume: volume,
            spheres_inside: below,
            spheres_cut: cut,
        },
        extent: (g.z_outlet, top, g.cone_radius_at(top.max(g.z_cone_bottom))),
        surface_z: Some(surface),
    })
}

/// The angle-of-repose measurement of the settled heap: the grains below
/// the outlet (centres and radii, m) on the container floor.
pub fn heap_angle(
    s: &SceneSettings,
    positions: &[[f64; 3]],
    radii: &[f64],
) -> Result<AorMeasurement, String> {
    let g = s.geometry();
    let (hp, hr): (Vec<[f64; 3]>, Vec<f64>) = positions
        .iter()
        .zip(radii)
        .filter(|(p, _)| p[2] < g.z_outlet)
        .map(|(p, r)| (*p, *r))
        .unzip();
    let m = &s.measure;
    let opts = AorOptions {
        sectors: m.aor_sectors,
        min_heap_height: m.aor_min_heap_diameters,
        band: (m.aor_band[0], m.aor_band[1]),
        ..AorOptions::default()
    };
    let frame = HeapFrame {
        axis_xy: [0.0, 0.0],
        floor_z: 0.0,
        container_radius: g.container_radius,
    };
    measure::angle_of_repose(&hp, &hr, &frame, &opts)
}

/// A response's value, or the reason it has none.
pub type Measured = (&'static str, Result<f64, String>);

/// The fill's responses: `porosity_pct` in the scene's control volume (the
/// interior bed or a cylinder) and `porosity_funnel_pct` in the funnel's
/// common volume, with the record of the first.
pub fn fill_responses(
    s: &SceneSettings,
    positions: &[[f64; 3]],
    radii: &[f64],
) -> (Vec<Measured>, Option<PorosityRecord>) {
    let bed = fill_porosity(s, positions, radii);
    let funnel = funnel_porosity(s, positions, radii);
    let record = bed.as_ref().ok().cloned();
    (
        vec![
            ("porosity_pct", bed.map(|r| r.measurement.porosity_pct)),
            (
                "porosity_funnel_pct",
                funnel.map(|r| r.measurement.porosity_pct),
            ),
        ],
        record,
    )
}

/// One 1 ms sample of the discharge record: time since the opening (s),
/// mass below the outlet (g), and the grains' translational kinetic energy
/// (J) where recorded.
pub type DischargeSample = (f64, f64, Option<f64>);

/// The discharge's responses from its 1 ms record, the first sample at the
/// opening: `mdot_g_per_25ms` (the steady part of the 25 ms samples) and
/// `na_tke_mj_per_s` (over the time 99 % has left), and the published
/// protocol's `mdot_total_g_per_25ms` and `na_tke_total_mj_per_s` (the whole
/// discharge over whole 25 ms intervals, the whole record). Also the steady
/// flow's measurement.
pub fn discharge_responses(rows: &[DischargeSample]) -> (Vec<Measured>, Option<FlowMeasurement>) {
    let none = || Err("no grain left the funnel".to_string());
    // Every 25 ms sample and the last one (the end of the discharge
    // rarely falls on the 25 ms grid).
    let on_grid = |t: f64| ((t * 1e3).round() as i64) % 25 == 0;
    let mut samples: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| on_grid(r.0))
        .map(|r| (r.0, r.1))
        .collect();
    if let Some(l) = rows.last()
        && !on_grid(l.0)
    {
        samples.push((l.0, l.1));
    }
    let ke: Vec<(f64, f64)> = rows.iter().filter_map(|r| r.2.map(|k| (r.0, k))).collect();
    let no_ke = || Err("the discharge record has no kinetic energy".to_string());
    let flow = measure::mass_flow(&samples);
    let (mdot, na) = match &flow {
        Some(f) => (
            Ok(f.mdot_g_per_25ms),
            measure::na_tke(&ke, f.discharge_time_s).map_or_else(no_ke, Ok),
        ),
        None => (none(), none()),
    };
    let mass: Vec<(f64, f64)> = rows.iter().map(|r| (r.0, r.1)).collect();
    let (mdot_total, na_total) = match measure::total_flow(&mass) {
        Some(f) => (
            Ok(f.mdot_g_per_25ms),
            measure::na_tke_total(&ke, f.discharge_time_s).map_or_else(no_ke, Ok),
        ),
        None => (none(), none()),
    };
    (
        vec![
            ("mdot_g_per_25ms", mdot),
            ("na_tke_mj_per_s", na),
            ("mdot_total_g_per_25ms", mdot_total),
            ("na_tke_total_mj_per_s", na_total),
        ],
        flow,
    )
}

/// The side-view angle (`aor_side_deg`) of the settled heap: the outline
/// of the grains below the outlet seen from `measure.side_views`
/// directions, 0 when no heap formed.
pub fn side_view_angle(
    s: &SceneSettings,
    positions: &[[f64; 3]],
    radii: &[f64],
) -> Result<f64, String> {
    let g = s.geometry();
    let (hp, hr): (Vec<[f64; 3]>, Vec<f64>) = positions
        .iter()
        .zip(radii)
        .filter(|(p, _)| p[2] < g.z_outlet)
        .map(|(p, r)| (*p, *r))
        .unzip();
    let opts = measure::SideViewOptions {
        views: s.measure.side_views,
        min_heap_height: s.measure.aor_min_heap_diameters,
        band: (s.measure.aor_band[0], s.measure.aor_band[1]),
        ..measure::SideViewOptions::default()
    };
    let frame = HeapFrame {
        axis_xy: [0.0, 0.0],
        floor_z: 0.0,
        container_radius: g.container_radius,
    };
    measure::side_view_angle(&hp, &hr, &frame, &opts)?
        .angle_deg
        .ok_or_else(|| "side-view angle not reported: no view saw both flanks".to_string())
}

/// The heap's responses: both angles of [`angle_responses`] and the
/// side-view angle, with the warnings and the flank measurement.
pub fn heap_responses(
    s: &SceneSettings,
    positions: &[[f64; 3]],
    radii: &[f64],
) -> (Vec<Measured>, Vec<String>, Option<AorMeasurement>) {
    let side = ("aor_side_deg", side_view_angle(s, positions, radii));
    match heap_angle(s, positions, radii) {
        Ok(m) => {
            let (mut angles, warnings) = angle_responses(s, &m);
            angles.push(side);
            (angles, warnings, Some(m))
        }
        Err(e) => (
            vec![("aor_deg", Err(e.clone())), ("aor_cone_deg", Err(e)), side],
            Vec::new(),
            None,
        ),
    }
}

/// The two angles as responses: `aor_deg` (flank fit) and `aor_cone_deg`
/// (fixed-funnel atan(2h/D)), each a value or the reason it is not one, plus
/// warnings for the run's record. No heap is an angle of 0; a heap that
/// reaches the container wall has no angle of its own.
pub fn angle_responses(s: &SceneSettings, m: &AorMeasurement) -> (Vec<Measured>, Vec<String>) {
    let mut warnings = Vec::new();
    if m.spread_to_wall {
        warnings.push(
            "loose grains spread to the container wall (a slippery floor, or a container too narrow)".into(),
        );
    }
    let both =
        |r: Result<f64, String>, c: Result<f64, String>| vec![("aor_deg", r), ("aor_cone_deg", c)];
    if m.no_heap {
        warnings.push(format!(
            "no heap formed: its height is {:.1} grain diameters, below measure.aor_min_heap_diameters = {}; angle of repose 0",
            m.heap_height / m.grain_diameter.max(f64::MIN_POSITIVE),
            s.measure.aor_min_heap_diameters
        ));
        return (both(Ok(0.0), Ok(0.0)), warnings);
    }
    if m.toe_at_wall {
        let why = format!(
            "angle of repose not reported: the heap's toe reaches the container wall, so the slope is partly the container's; widen container.diameter_mm (now {})",
            s.container.diameter_mm
        );
        warnings.push(why.clone());
        return (both(Err(why.clone()), Err(why)), warnings);
    }
    let flank = m.angle_deg.ok_or_else(|| {
        "angle of repose not reported: too few surface points on the flanks (fewer than 3 per sector in a pair)".to_string()
    });
    if let Err(w) = &flank {
        warnings.push(w.clone());
    }
    let cone = m
        .cone_angle_deg
        .ok_or_else(|| "fixed-funnel angle not reported: the heap has no base".to_string());
    (both(flank, cone), warnings)
}

/// The outlet ring in which a heap that has grown up to the funnel stands,
/// in grain radii outside the outlet's rim; grains hanging from an arch in
/// the outlet stay inside the rim.
pub const OUTLET_RING_RADII: f64 = 8.0;
/// A heap whose top in that ring comes this close to the outlet, in grain
/// diameters, closes it (the fixed-height method's end).
pub const HEAP_AT_OUTLET_DIAMETERS: f64 = 4.0;

/// How a discharge that has stopped ended, judged from the final state
/// (grain centres and radii, m) and the number of grains filled: `Ok` with
/// a note when the funnel emptied, only a hold-up stayed on its walls, or
/// the heap grew up to the outlet; `Err` with the reason when the powder
/// arched over the outlet (blocked).
pub fn discharge_end(
    s: &SceneSettings,
    positions: &[[f64; 3]],
    radii: &[f64],
    filled: usize,
) -> Result<Option<String>, String> {
    let g = s.geometry();
    let r = s.grain_radius();
    let left = positions.iter().filter(|p| p[2] >= g.z_outlet).count();
    if left == 0 {
        return Ok(None);
    }
    if left as f64 <= s.stages.holdup_fraction * filled as f64 {
        return Ok(Some(format!(
            "{left} of {filled} grains stayed on the funnel walls"
        )));
    }
    let ring = (g.r_outlet, g.r_outlet + OUTLET_RING_RADII * r);
    let heap_top = positions
        .iter()
        .zip(radii)
        .filter(|(p, _)| p[2] < g.z_outlet)
        .filter(|(p, _)| (ring.0..=ring.1).contains(&p[0].hypot(p[1])))
        .map(|(p, r)| p[2] + r)
        .fold(0.0, f64::max);
    if heap_top >= g.z_outlet - HEAP_AT_OUTLET_DIAMETERS * 2.0 * r {
        return Ok(Some(format!(
            "the heap reached the outlet and stopped the flow with {left} grains in the funnel"
        )));
    }
    Err(format!(
        "blocked: {left} of {filled} grains ({:.0} %) still in the funnel when the discharge stopped (the powder arched over the outlet)",
        100.0 * left as f64 / filled.max(1) as f64
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A column of grains on the axis, resting on the stopper, and a
    /// surface of grains above the common volume: the exact measure takes
    /// the part of the column below the top, the clip its whole grains
    /// whose centres lie below it.
    #[test]
    fn the_common_volume_exactly_and_as_a_clip() {
        let mut s = SceneSettings::default();
        let g = s.geometry();
        let r = s.grain_radius();
        let top_mm = 2.5;
        s.measure.porosity_funnel_height_mm = Some(top_mm);
        let top = g.z_outlet + 1e-3 * top_mm;
        let mut pos: Vec<[f64; 3]> = (0..40)
            .map(|k| [0.0, 0.0, g.z_outlet + r + 2.0 * r * k as f64])
            .collect();
        // A flat layer across the cone high above the top: the surface.
        let z_s = g.z_cone_bottom + 0.01;
        let reach = g.cone_radius_at(z_s) - 2.0 * r;
        let mut x = -reach;
        while x <= reach {
            let mut y = -reach;
            while y <= reach {
                if x.hypot(y) <= reach {
                    pos.push([x, y, z_s]);
                }
                y += 1.5 * r;
            }
            x += 1.5 * r;
        }
        let rad = vec![r; pos.len()];
        let v = |r: f64| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        // 2.5 mm holds three whole grains of 690 µm and 0.43 mm of the
        // fourth (a cap of height h: π h² (3R − h) / 3).
        let h = 2.5e-3 - 3.0 * 2.0 * r;
        let solid = 3.0 * v(r) + std::f64::consts::PI * h * h * (3.0 * r - h) / 3.0;
        let exact = funnel_porosity(&s, &pos, &rad).unwrap();
        let want = 100.0 * (1.0 - solid / g.funnel_volume_below(top));
        assert!(
            (exact.measurement.porosity_pct - want).abs() < 1e-9,
            "{exact:?} {want}"
        );
        // The clip counts the fourth grain whole (its centre at 2.41 mm).
        s.measure.porosity_funnel_radius_mm = Some(3.0);
        let clip = funnel_porosity(&s, &pos, &rad).unwrap();
        let cyl = std::f64::consts::PI * 9e-6 * 2.5e-3;
        let want = 100.0 * (1.0 - 4.0 * v(r) / cyl);
        assert!(
            (clip.measurement.porosity_pct - want).abs() < 1e-9,
            "{clip:?} {want}"
        );
        // A top above the bed's surface is refused.
        s.measure.porosity_funnel_height_mm = Some(25.0);
        assert!(
            funnel_porosity(&s, &pos, &rad)
                .unwrap_err()
                .contains("dips")
        );
    }
}
