//! The bed control volume: the powder in the closed funnel below its
//! surface, clear of the walls.
//!
//! # Method
//! The funnel's bore is an outlet pipe (radius `r_outlet`, closed at
//! `z_outlet` by the stopper) under a cone that widens to `r_top`. The
//! control volume is a stack of coaxial slabs (cylinders) inside it: each
//! slab's radius is the bore's narrowest radius over the slab minus the wall
//! clearance, measured normal to the wall (`clearance / cos(half-angle)` in
//! the cone), so no point of the volume comes closer to a wall than the
//! clearance; the lowest slab starts the clearance above the stopper. The
//! top of the stack is the highest level that lies the surface clearance
//! below the bed's surface everywhere above the volume: the surface is the
//! highest grain top in each square column of 1.5 grain diameters, and
//! every column that reaches over the top slab must rise that far above it.
//! The porosity of the stack is then measured exactly, sphere by sphere
//! ([`super::porosity::porosity_of_stack`]).
//!
//! # Why this volume
//! The wall layer of a packing is looser than its interior (grains cannot
//! interpenetrate the wall), and the top grain layer of a poured bed is
//! looser still; a volume that stays a grain clear of both measures the bed
//! itself. It holds most of the bed, so the sampling noise of a small
//! cylinder on the axis (a few hundred grains) becomes that of thousands.

use super::porosity::ControlCylinder;

/// The inside of the closed funnel, m (z up, axis at x = y = 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FunnelBore {
    /// Height of the outlet (the stopper while the funnel is closed).
    pub z_outlet: f64,
    /// Height of the cone's narrow end (the top of the pipe).
    pub z_cone_bottom: f64,
    /// Height of the cone's wide end.
    pub z_cone_top: f64,
    pub r_outlet: f64,
    pub r_top: f64,
}

impl FunnelBore {
    /// Radius of the bore at height z (the pipe below the cone).
    pub fn radius_at(&self, z: f64) -> f64 {
        if z <= self.z_cone_bottom {
            return self.r_outlet;
        }
        let f = (z - self.z_cone_bottom) / (self.z_cone_top - self.z_cone_bottom);
        self.r_outlet + (self.r_top - self.r_outlet) * f
    }

    /// Cosine of the cone's half-angle (from the vertical axis).
    fn cos_half_angle(&self) -> f64 {
        let h = self.z_cone_top - self.z_cone_bottom;
        h / h.hypot(self.r_top - self.r_outlet)
    }

    /// Radius of a slab starting at `z` that stays `clearance` from the wall.
    fn slab_radius(&self, z: f64, clearance: f64) -> f64 {
        if z < self.z_cone_bottom {
            self.r_outlet - clearance
        } else {
            self.radius_at(z) - clearance / self.cos_half_angle()
        }
    }
}

/// The bed volume found for one packing.
#[derive(Clone, Debug, PartialEq)]
pub struct BedVolume {
    /// The slabs, bottom to top.
    pub slabs: Vec<ControlCylinder>,
    /// The lowest surface point over the top slab, m.
    pub surface_z: f64,
}

/// How the bed volume is placed (lengths in m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BedOptions {
    /// Clearance from the walls and the stopper.
    pub wall_clearance: f64,
    /// Clearance below the bed's surface.
    pub surface_clearance: f64,
    /// Slab thickness (a staircase finer than a grain follows the cone).
    pub slab: f64,
    /// The mean grain diameter (the surface columns are 1.5 of it wide).
    pub grain_diameter: f64,
}

/// The bed control volume of the grains given (centres, radii, m).
pub fn bed_volume(
    bore: &FunnelBore,
    positions: &[[f64; 3]],
    radii: &[f64],
    opts: &BedOptions,
) -> Result<BedVolume, String> {
    if positions.len() != radii.len() {
        return Err(format!(
            "bed volume: {} positions but {} radii",
            positions.len(),
            radii.len()
        ));
    }
    let d = opts.grain_diameter;
    if !(d > 0.0 && opts.slab > 0.0 && opts.wall_clearance >= 0.0 && opts.surface_clearance >= 0.0)
    {
        return Err(format!("bed volume: invalid options {opts:?}"));
    }
    // The surface: highest grain top per square column.
    let col = 1.5 * d;
    let n = (bore.r_top / col).ceil() as i64;
    let side = (2 * n) as usize;
    let mut tops = vec![f64::NEG_INFINITY; side * side];
    let index = |x: f64| ((x / col).floor() as i64 + n).clamp(0, 2 * n - 1) as usize;
    for (p, &r) in positions.iter().zip(radii) {
        if p[2] <= bore.z_outlet {
            continue;
        }
        let k = index(p[0]) * side + index(p[1]);
        tops[k] = tops[k].max(p[2] + r);
    }
    // The columns that reach over a disk of radius `rad` on the axis: their
    // nearest point to the axis lies inside it.
    let lowest_top_over = |rad: f64| -> f64 {
        let mut low = f64::INFINITY;
        for i in 0..side {
            for j in 0..side {
                let near = |k: usize| {
                    let (a, b) = ((k as i64 - n) as f64 * col, (k as i64 - n + 1) as f64 * col);
                    if a <= 0.0 && b >= 0.0 {
                        0.0
                    } else {
                        a.abs().min(b.abs())
                    }
                };
                if near(i).hypot(near(j)) < rad {
                    low = low.min(tops[i * side + j]);
                }
            }
        }
        low
    };
    let bottom = bore.z_outlet + opts.wall_clearance;
    let highest = tops.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !highest.is_finite() {
        return Err("bed volume: no grain in the funnel".to_string());
    }
    // Scan down from the highest surface point to the first level the
    // surface covers by the clearance everywhere over the volume there.
    let step = d / 8.0;
    let mut top = highest - opts.surface_clearance;
    let surface_z = loop {
        if top <= bottom + step {
            return Err(format!(
                "bed volume: the bed's surface does not cover any level {:.2} mm below it and {:.2} mm above the stopper (a bed too shallow or with a hole)",
                opts.surface_clearance * 1e3,
                opts.wall_clearance * 1e3
            ));
        }
        let rad = bore.slab_radius(top, opts.wall_clearance);
        let low = lowest_top_over(rad.max(0.0));
        if low >= top + opts.surface_clearance {
            break low;
        }
        top -= step;
    };
    // Slabs from the bottom to the top, split where the pipe meets the cone.
    let mut slabs = Vec::new();
    let mut z = bottom;
    while z < top - 1e-12 {
        let mut z1 = (z + opts.slab).min(top);
        if z < bore.z_cone_bottom && z1 > bore.z_cone_bottom {
            z1 = bore.z_cone_bottom;
        }
        let radius = bore.slab_radius(z, opts.wall_clearance);
        if radius > 0.0 {
            slabs.push(ControlCylinder {
                axis_xy: [0.0, 0.0],
                radius,
                z_min: z,
                z_max: z1,
            });
        }
        z = z1;
    }
    if slabs.is_empty() {
        return Err(format!(
            "bed volume: the wall clearance of {:.2} mm leaves no room in the bore",
            opts.wall_clearance * 1e3
        ));
    }
    Ok(BedVolume { slabs, surface_z })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::measure::porosity::porosity_of_stack;

    fn bore() -> FunnelBore {
        FunnelBore {
            z_outlet: 0.03,
            z_cone_bottom: 0.04,
            z_cone_top: 0.04 + 0.015 / 30f64.to_radians().tan(),
            r_outlet: 0.005,
            r_top: 0.02,
        }
    }

    /// A simple cubic lattice of touching spheres (spacing 2r) filling the
    /// bore up to `level`, keeping every sphere wholly inside the bore.
    fn lattice_bed(b: &FunnelBore, r: f64, level: f64) -> (Vec<[f64; 3]>, Vec<f64>) {
        let a = 2.0 * r;
        let mut pos = Vec::new();
        let n = (b.r_top / a) as i64 + 1;
        let mut k = 0;
        loop {
            let z = b.z_outlet + r + k as f64 * a;
            if z + r > level {
                break;
            }
            let cos = b.cos_half_angle();
            for i in -n..=n {
                for j in -n..=n {
                    let (x, y) = (i as f64 * a, j as f64 * a);
                    let rho = x.hypot(y);
                    // inside the bore at the sphere's lowest and highest point
                    let room = b.radius_at(z - r).min(b.radius_at(z + r));
                    let need = if z - r < b.z_cone_bottom { r } else { r / cos };
                    if rho + need <= room {
                        pos.push([x, y, z]);
                    }
                }
            }
            k += 1;
        }
        let radii = vec![r; pos.len()];
        (pos, radii)
    }

    #[test]
    fn slabs_stay_clear_of_the_walls_and_the_surface() {
        let b = bore();
        let r = 0.0005;
        let level = 0.055;
        let (pos, rad) = lattice_bed(&b, r, level);
        let opts = BedOptions {
            wall_clearance: 2.0 * r,
            surface_clearance: 4.0 * r,
            slab: r,
            grain_diameter: 2.0 * r,
        };
        let v = bed_volume(&b, &pos, &rad, &opts).unwrap();
        let top = v.slabs.last().unwrap().z_max;
        // The lattice's top layer has tops at most `level`; the volume ends
        // at least the clearance below the lowest covering top.
        assert!(
            top <= v.surface_z - 4.0 * r + 1e-12,
            "{top} {}",
            v.surface_z
        );
        assert!(top > level - 4.0 * r - 2.0 * 2.0 * r, "top {top} too low");
        assert!((v.slabs[0].z_min - (b.z_outlet + 2.0 * r)).abs() < 1e-12);
        for s in &v.slabs {
            // every point of every slab is at least the clearance from the
            // wall, measured normal to it
            for z in [s.z_min, s.z_max] {
                let gap = if z <= b.z_cone_bottom {
                    b.r_outlet - s.radius
                } else {
                    (b.radius_at(z) - s.radius) * b.cos_half_angle()
                };
                assert!(gap >= 2.0 * r - 1e-12, "slab {s:?}: gap {gap}");
            }
            assert!(s.z_min < b.z_cone_bottom || s.z_min >= b.z_cone_bottom);
            assert!(!(s.z_min < b.z_cone_bottom && s.z_max > b.z_cone_bottom + 1e-12));
        }
        // Inside the lattice, away from walls and surface: simple cubic,
        // 1 - π/6 = 47.64 %, up to the cut of the slabs through the layers
        // (a slab stack that starts and ends between layers).
        let p = porosity_of_stack(&v.slabs, &pos, &rad).unwrap();
        assert!((p.porosity_pct - 47.64).abs() < 3.0, "{p:?}");
    }

    #[test]
    fn a_hole_in_the_surface_lowers_the_top() {
        let b = bore();
        let r = 0.0005;
        let (mut pos, mut rad) = lattice_bed(&b, r, 0.058);
        let opts = BedOptions {
            wall_clearance: 2.0 * r,
            surface_clearance: 2.0 * r,
            slab: r,
            grain_diameter: 2.0 * r,
        };
        let full = bed_volume(&b, &pos, &rad, &opts).unwrap();
        // Dig a crater 3 mm deep and 3 mm wide on the axis.
        let keep: Vec<bool> = pos
            .iter()
            .map(|p| !(p[0].hypot(p[1]) < 0.0015 && p[2] > 0.058 - 0.003))
            .collect();
        let mut k = 0;
        pos.retain(|_| {
            k += 1;
            keep[k - 1]
        });
        rad.truncate(pos.len());
        let dug = bed_volume(&b, &pos, &rad, &opts).unwrap();
        let (t0, t1) = (
            full.slabs.last().unwrap().z_max,
            dug.slabs.last().unwrap().z_max,
        );
        assert!(t1 < t0 - 0.002, "crater: top {t1} vs {t0}");
    }

    #[test]
    fn empty_and_shallow_beds_are_errors() {
        let b = bore();
        let opts = BedOptions {
            wall_clearance: 0.001,
            surface_clearance: 0.001,
            slab: 0.0005,
            grain_diameter: 0.001,
        };
        assert!(
            bed_volume(&b, &[], &[], &opts)
                .unwrap_err()
                .contains("no grain")
        );
        let shallow = [[0.0, 0.0, 0.0305]];
        assert!(
            bed_volume(&b, &shallow, &[0.0005], &opts)
                .unwrap_err()
                .contains("too shallow")
        );
    }
}
