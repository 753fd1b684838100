//! The apparatus: the funnel, the catching container, and the geometry
//! derived from them in metres.

use serde::{Deserialize, Serialize};

/// The funnel: a cone frustum above an outlet pipe, steel by default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FunnelSettings {
    /// Inner diameter at the top of the cone, mm.
    pub top_diameter_mm: f64,
    /// Inner diameter of the outlet (and of the outlet pipe), mm.
    pub outlet_diameter_mm: f64,
    /// Cone half-angle measured from the vertical axis, degrees.
    pub half_angle_deg: f64,
    /// Length of the straight outlet pipe below the cone, mm (0: none).
    pub pipe_length_mm: f64,
    /// Height of the outlet (the pipe's lower end) above the floor, mm.
    pub outlet_height_mm: f64,
    /// Young's modulus of the funnel, Pa (steel).
    pub young_pa: f64,
    /// Poisson's ratio of the funnel.
    pub poisson: f64,
    /// How the solver builds the funnel's walls.
    pub walls: FunnelWalls,
}

/// The funnel's walls in repose's solver.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FunnelWalls {
    /// An exact cone frustum and cylinder.
    Primitive,
    /// The triangle mesh LIGGGHTS gets ([`Geometry::funnel_triangles`],
    /// 64 facets around), as a funnel read from a drawing would be: the
    /// same scene both ways, to measure what a mesh wall costs.
    Mesh,
}

impl Default for FunnelSettings {
    fn default() -> Self {
        FunnelSettings {
            top_diameter_mm: 40.0,
            outlet_diameter_mm: 10.0,
            half_angle_deg: 30.0,
            pipe_length_mm: 10.0,
            outlet_height_mm: 30.0,
            young_pa: 200e9,
            poisson: 0.28,
            walls: FunnelWalls::Primitive,
        }
    }
}

/// The catching container: a flat floor inside a cylindrical wall, glass.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ContainerSettings {
    /// Inner diameter, mm; wide enough that the heap's toe stays clear.
    pub diameter_mm: f64,
    /// Height of the side wall above the floor, mm.
    pub wall_height_mm: f64,
    /// Young's modulus of floor and wall, Pa (glass).
    pub young_pa: f64,
    /// Poisson's ratio of floor and wall.
    pub poisson: f64,
}

impl Default for ContainerSettings {
    fn default() -> Self {
        ContainerSettings {
            diameter_mm: 100.0,
            wall_height_mm: 10.0,
            young_pa: 67.8e9,
            poisson: 0.21,
        }
    }
}

/// Derived geometry in metres, z up, floor at z = 0, axis at x = y = 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Geometry {
    /// Outlet (pipe's lower end) height.
    pub z_outlet: f64,
    /// The cone's narrow end (pipe top).
    pub z_cone_bottom: f64,
    /// The cone's wide end.
    pub z_cone_top: f64,
    pub r_outlet: f64,
    pub r_top: f64,
    pub container_radius: f64,
    pub container_wall_height: f64,
}

impl Geometry {
    /// Inner radius of the cone at height z (between its ends).
    pub fn cone_radius_at(&self, z: f64) -> f64 {
        let f = (z - self.z_cone_bottom) / (self.z_cone_top - self.z_cone_bottom);
        self.r_outlet + (self.r_top - self.r_outlet) * f
    }
    /// The funnel (outlet pipe and cone) as triangles, `facets` around
    /// (vertices on the true surface, in metres): the mesh LIGGGHTS is given
    /// and the solver's `walls = "mesh"`.
    pub fn funnel_triangles(&self, facets: usize) -> Vec<[[f64; 3]; 3]> {
        let rings: Vec<(f64, f64)> = if self.z_cone_bottom > self.z_outlet {
            vec![
                (self.z_outlet, self.r_outlet),
                (self.z_cone_bottom, self.r_outlet),
                (self.z_cone_top, self.r_top),
            ]
        } else {
            vec![
                (self.z_cone_bottom, self.r_outlet),
                (self.z_cone_top, self.r_top),
            ]
        };
        band_triangles(&rings, facets)
    }
    /// The container's side wall, a cylinder of `container_radius` from the
    /// floor to `container_wall_height`, as triangles, `facets` around
    /// (vertices on the true surface): the mesh LIGGGHTS is given for a
    /// wall that ends at its rim.
    pub fn container_wall_triangles(&self, facets: usize) -> Vec<[[f64; 3]; 3]> {
        band_triangles(
            &[
                (0.0, self.container_radius),
                (self.container_wall_height, self.container_radius),
            ],
            facets,
        )
    }
    /// Inner volume of pipe and cone, m³.
    pub fn funnel_volume(&self) -> f64 {
        self.funnel_volume_below(self.z_cone_top)
    }
    /// Inner volume of the funnel from the outlet up to height `z` (clamped
    /// to the funnel), m³.
    pub fn funnel_volume_below(&self, z: f64) -> f64 {
        use std::f64::consts::PI;
        let z = z.clamp(self.z_outlet, self.z_cone_top);
        let a = self.r_outlet;
        let pipe = PI * a * a * (z.min(self.z_cone_bottom) - self.z_outlet);
        if z <= self.z_cone_bottom {
            return pipe;
        }
        let b = self.cone_radius_at(z);
        pipe + PI * (z - self.z_cone_bottom) * (a * a + a * b + b * b) / 3.0
    }
    /// The height up to which the funnel's inside holds `volume` m³ (the
    /// funnel top if it holds less), by bisection of the volume below.
    pub fn height_holding(&self, volume: f64) -> f64 {
        let (mut lo, mut hi) = (self.z_outlet, self.z_cone_top);
        if self.funnel_volume_below(hi) <= volume {
            return hi;
        }
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if self.funnel_volume_below(mid) < volume {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }
}

/// Facets around the funnel's triangle mesh (LIGGGHTS' STL and
/// `walls = "mesh"`): the polygon's flats sit 0.12 % of the radius inside
/// the circle, under a tenth of a grain at the quick scene's funnel top.
pub const FUNNEL_FACETS: usize = 64;

/// Facets around the container's side wall mesh (LIGGGHTS' STL of a wall
/// that ends at its rim): twice the funnel's, as the dish is wider; the
/// flats sit 0.03 % of the radius inside the circle, 7.5 µm in a 50 mm
/// dish, where the heap's toe may lean on it.
pub const CONTAINER_FACETS: usize = 128;

/// The surface of revolution through the `(z, radius)` rings, bottom to
/// top, as triangles, `facets` around (vertices on the rings).
fn band_triangles(rings: &[(f64, f64)], facets: usize) -> Vec<[[f64; 3]; 3]> {
    let pt = |z: f64, r: f64, k: usize| {
        let a = std::f64::consts::TAU * k as f64 / facets as f64;
        [r * a.cos(), r * a.sin(), z]
    };
    let mut out = Vec::with_capacity(2 * facets * rings.len().saturating_sub(1));
    for w in rings.windows(2) {
        let ((z0, r0), (z1, r1)) = (w[0], w[1]);
        for k in 0..facets {
            let (a, b) = (pt(z0, r0, k), pt(z0, r0, k + 1));
            let (c, d) = (pt(z1, r1, k + 1), pt(z1, r1, k));
            out.push([a, b, c]);
            out.push([a, c, d]);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::settings::SceneSettings;

    #[test]
    fn funnel_mesh_lies_on_the_pipe_and_cone_and_faces_one_way() {
        let mut s = SceneSettings::default();
        let g = s.geometry();
        let tris = g.funnel_triangles(FUNNEL_FACETS);
        // Two triangles per facet, for the pipe and for the cone.
        assert_eq!(tris.len(), 2 * FUNNEL_FACETS * 2);
        for t in &tris {
            for v in t {
                let (r, z) = ((v[0] * v[0] + v[1] * v[1]).sqrt(), v[2]);
                let want = if z <= g.z_cone_bottom + 1e-12 {
                    g.r_outlet
                } else {
                    g.cone_radius_at(z)
                };
                assert!(
                    (r - want).abs() < 1e-12,
                    "vertex off the surface: r {r} at z {z}"
                );
                assert!(z >= g.z_outlet - 1e-12 && z <= g.z_cone_top + 1e-12);
            }
            // Every normal points the same way across the axis (outwards,
            // by the right-hand rule), so no facet is flipped.
            let [a, b, c] = *t;
            let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
            let w = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
            let n = [u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2]];
            let m = [(a[0] + b[0] + c[0]) / 3.0, (a[1] + b[1] + c[1]) / 3.0];
            assert!(n[0] * m[0] + n[1] * m[1] > 0.0, "a facet is flipped");
        }
        // The volume below a height: the pipe's cylinder, then the
        // frustum, and the height holding a volume inverts it.
        let pipe = std::f64::consts::PI * g.r_outlet.powi(2) * (g.z_cone_bottom - g.z_outlet);
        assert!((g.funnel_volume_below(g.z_cone_bottom) - pipe).abs() < 1e-15);
        assert!((g.funnel_volume_below(0.0)).abs() < 1e-15);
        let z = 0.5 * (g.z_cone_bottom + g.z_cone_top);
        let v = g.funnel_volume_below(z);
        assert!((g.height_holding(v) - z).abs() < 1e-12);
        assert_eq!(g.height_holding(1.0), g.z_cone_top);
        // Without a pipe, the cone alone.
        s.funnel.pipe_length_mm = 0.0;
        assert_eq!(s.geometry().funnel_triangles(8).len(), 16);
    }

    #[test]
    fn the_dish_wall_mesh_stands_on_the_floor_up_to_the_rim() {
        let mut s = SceneSettings::default();
        s.container.wall_height_mm = 5.0;
        let g = s.geometry();
        let tris = g.container_wall_triangles(CONTAINER_FACETS);
        assert_eq!(tris.len(), 2 * CONTAINER_FACETS);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in tris.iter().flatten() {
            let r = v[0].hypot(v[1]);
            assert!(
                (r - g.container_radius).abs() < 1e-12,
                "vertex off the wall: r {r}"
            );
            lo = lo.min(v[2]);
            hi = hi.max(v[2]);
        }
        assert_eq!((lo, hi), (0.0, 5e-3));
    }
}
