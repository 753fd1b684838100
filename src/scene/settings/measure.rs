//! How the scene's end states are measured.

use serde::{Deserialize, Serialize};

/// Measurement settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MeasureSettings {
    /// Azimuthal sectors of the angle-of-repose measurement (even, >= 2).
    pub aor_sectors: usize,
    /// Below this heap height, in grain diameters, no heap formed (angle 0).
    pub aor_min_heap_diameters: f64,
    /// Height band of the flank fit, fractions of the heap height.
    pub aor_band: [f64; 2],
    /// The porosity control volume: a vertical cylinder on the funnel axis.
    pub porosity_cv: ControlVolumeSettings,
    /// View directions of the side-view angle `aor_side_deg` over half a
    /// turn. Written only when it differs from 4, so that the set-up
    /// fingerprints of the scenes without it stay.
    #[serde(skip_serializing_if = "is_four")]
    pub side_views: usize,
    /// The top of the funnel's common volume (`porosity_funnel_pct`), mm
    /// above the outlet: the funnel's inside, to its walls, from the
    /// stopper up to this height, the same for every run of the scene.
    /// Left out, it is where the powder would stand at a solid fraction of
    /// 0.70, denser than any settled bed of spheres, so below its surface.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub porosity_funnel_height_mm: Option<f64>,
    /// Measure the common volume as a post-processor clips it instead: the
    /// grains whose centres lie in a vertical cylinder of this radius, mm,
    /// on the axis from the stopper up to the common volume's top, their
    /// whole volume over the cylinder's. A radius larger than the outlet's
    /// counts a margin around the pipe's wall as volume, as a clip drawn
    /// on the funnel's nominal drawing over a faceted mesh does. Left out,
    /// the common volume is the funnel's inside to its walls, measured
    /// exactly.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub porosity_funnel_radius_mm: Option<f64>,
}

/// The default number of side views.
pub const SIDE_VIEWS: usize = 4;

fn is_four(v: &usize) -> bool {
    *v == SIDE_VIEWS
}

impl Default for MeasureSettings {
    fn default() -> Self {
        MeasureSettings {
            aor_sectors: 8,
            aor_min_heap_diameters: 3.0,
            aor_band: [0.2, 0.8],
            porosity_cv: ControlVolumeSettings::default(),
            side_views: SIDE_VIEWS,
            porosity_funnel_height_mm: None,
            porosity_funnel_radius_mm: None,
        }
    }
}

/// Which control volume the porosity is measured in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControlVolumeKind {
    /// The whole bed in the funnel: a stack of coaxial slabs that follows
    /// the pipe and the cone, `wall_clearance_diameters` grain diameters
    /// clear of every wall (the stopper included) and
    /// `surface_clearance_diameters` below the lowest point of the bed's
    /// surface above it. Large, so its seed-to-seed spread is small.
    Bed,
    /// A fixed vertical cylinder on the axis: `radius_mm`, `height_mm`,
    /// its bottom `bottom_mm` above the cone's narrow end.
    Cylinder,
}

/// The porosity control volume.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlVolumeSettings {
    pub kind: ControlVolumeKind,
    /// Bed: clearance from the funnel walls and the stopper, grain diameters.
    pub wall_clearance_diameters: f64,
    /// Bed: clearance below the bed's surface, grain diameters.
    pub surface_clearance_diameters: f64,
    /// Cylinder: radius, mm.
    pub radius_mm: f64,
    /// Cylinder: height of its bottom above the cone's narrow end (top of
    /// the pipe), mm.
    pub bottom_mm: f64,
    /// Cylinder: height, mm.
    pub height_mm: f64,
}

impl Default for ControlVolumeSettings {
    fn default() -> Self {
        ControlVolumeSettings {
            kind: ControlVolumeKind::Bed,
            wall_clearance_diameters: 1.0,
            surface_clearance_diameters: 2.0,
            radius_mm: 5.0,
            bottom_mm: 3.0,
            height_mm: 9.0,
        }
    }
}
