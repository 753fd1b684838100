//! Every check of a scene's settings, each problem named with its key and
//! the fix.

use super::{ControlVolumeKind, FillMethod, SceneSettings};

/// A bulk solid fraction to size the fill (random loose packing of spheres,
/// about 0.55–0.60; the loose end is the safe one for capacity).
const LOOSE_SOLID_FRACTION: f64 = 0.55;

impl SceneSettings {
    /// Check every setting; the message lists each problem with its key and
    /// the fix.
    pub fn validate(&self) -> Result<(), String> {
        let mut e: Vec<String> = Vec::new();
        self.check_positive(&mut e);
        self.check_shapes(&mut e);
        self.check_powder(&mut e);
        self.check_contacts(&mut e);
        self.check_time_and_stages(&mut e);
        self.check_measure(&mut e);
        self.output.check(&mut e);
        if !e.is_empty() {
            return Err(e.join("\n"));
        }
        // Relations between settings (only meaningful once each is valid).
        self.check_relations(&mut e);
        self.check_porosity_volume(&mut e);
        if e.is_empty() {
            Ok(())
        } else {
            Err(e.join("\n"))
        }
    }

    /// The settings that must be positive numbers.
    fn check_positive(&self, e: &mut Vec<String>) {
        let f = &self.funnel;
        positive(e, "funnel.top_diameter_mm", f.top_diameter_mm);
        positive(e, "funnel.outlet_diameter_mm", f.outlet_diameter_mm);
        positive(e, "funnel.outlet_height_mm", f.outlet_height_mm);
        positive(e, "funnel.young_pa", f.young_pa);
        let c = &self.container;
        positive(e, "container.diameter_mm", c.diameter_mm);
        positive(e, "container.wall_height_mm", c.wall_height_mm);
        positive(e, "container.young_pa", c.young_pa);
        let p = &self.powder;
        positive(e, "powder.diameter_um", p.diameter_um);
        positive(e, "powder.density_kg_m3", p.density_kg_m3);
        positive(e, "powder.young_pa", p.young_pa);
        if let Some(y) = p.cohesion_reference_young_pa {
            positive(e, "powder.cohesion_reference_young_pa", y);
        }
        let t = &self.time;
        positive(e, "time.skin_diameters", t.skin_diameters);
        positive(e, "time.max_overlap_ratio", t.max_overlap_ratio);
        positive(e, "time.energy_growth", t.energy_growth);
        positive(e, "time.energy_growth_cohesive", t.energy_growth_cohesive);
        let s = &self.stages;
        positive(e, "stages.settle_ke_j_per_kg", s.settle_ke_j_per_kg);
        positive(e, "stages.check_interval_s", s.check_interval_s);
        positive(e, "stages.fill_cap_s", s.fill_cap_s);
        positive(e, "stages.discharge_cap_s", s.discharge_cap_s);
        positive(e, "stages.blocked_time_s", s.blocked_time_s);
        positive(e, "stages.heap_cap_s", s.heap_cap_s);
        let cv = &self.measure.porosity_cv;
        if cv.kind == ControlVolumeKind::Cylinder {
            positive(e, "measure.porosity_cv.radius_mm", cv.radius_mm);
            positive(e, "measure.porosity_cv.height_mm", cv.height_mm);
        }
    }

    /// The funnel's shape, the fill's and the measure's clearances, and the
    /// Poisson ratios.
    fn check_shapes(&self, e: &mut Vec<String>) {
        let (f, c, p) = (&self.funnel, &self.container, &self.powder);
        let cv = &self.measure.porosity_cv;
        for (key, v) in [
            (
                "measure.porosity_cv.wall_clearance_diameters",
                cv.wall_clearance_diameters,
            ),
            (
                "measure.porosity_cv.surface_clearance_diameters",
                cv.surface_clearance_diameters,
            ),
            ("fill.drop_mm", self.fill.drop_mm),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                e.push(format!("scene.{key} = {v} must be 0 or more"));
            }
        }
        if !(self.fill.solid_fraction > 0.0 && self.fill.solid_fraction <= 0.35) {
            e.push(format!(
                "scene.fill.solid_fraction = {} must lie in (0, 0.35]: random insertion cannot place grains more densely (0.2 is usual)",
                self.fill.solid_fraction
            ));
        }
        if !(f.pipe_length_mm.is_finite() && f.pipe_length_mm >= 0.0) {
            e.push(format!(
                "scene.funnel.pipe_length_mm = {} must be 0 or more",
                f.pipe_length_mm
            ));
        }
        if !(f.half_angle_deg > 1.0 && f.half_angle_deg < 80.0) {
            e.push(format!(
                "scene.funnel.half_angle_deg = {} must lie between 1 and 80 (measured from the vertical axis)",
                f.half_angle_deg
            ));
        }
        if f.top_diameter_mm <= f.outlet_diameter_mm {
            e.push(format!(
                "scene.funnel.top_diameter_mm = {} must exceed funnel.outlet_diameter_mm = {}",
                f.top_diameter_mm, f.outlet_diameter_mm
            ));
        }
        for (key, nu) in [
            ("funnel.poisson", f.poisson),
            ("container.poisson", c.poisson),
            ("powder.poisson", p.poisson),
        ] {
            if !(-1.0 < nu && nu < 0.5) {
                e.push(format!("scene.{key} = {nu} must lie in (-1, 0.5)"));
            }
        }
    }

    /// How much powder, and its spread of sizes.
    fn check_powder(&self, e: &mut Vec<String>) {
        let p = &self.powder;
        match (p.mass_g, p.grains) {
            (Some(_), Some(_)) => e.push(
                "scene.powder: give mass_g or grains, not both (remove one of them)".to_string(),
            ),
            (None, None) => e.push("scene.powder: give mass_g (g) or grains (a count)".to_string()),
            (Some(m), None) if !(m.is_finite() && m > 0.0) => e.push(format!(
                "scene.powder.mass_g = {m} must be a positive number"
            )),
            (None, Some(0)) => e.push("scene.powder.grains must be at least 1".to_string()),
            _ => {}
        }
        if !(0.0..0.3).contains(&p.polydispersity) {
            e.push(format!(
                "scene.powder.polydispersity = {} must lie in [0, 0.3) (relative std of the radius)",
                p.polydispersity
            ));
        }
    }

    /// The contact coefficients of each pair of materials.
    fn check_contacts(&self, e: &mut Vec<String>) {
        let floor = self.particle_floor.resolve(&self.particle_particle);
        for (key, pair) in [
            ("particle_particle", &self.particle_particle),
            ("particle_funnel", &self.particle_funnel),
            ("particle_floor", &floor),
            ("particle_wall", &self.particle_wall),
        ] {
            if !(pair.restitution > 0.0 && pair.restitution <= 1.0) {
                e.push(format!(
                    "scene.{key}.restitution = {} must lie in (0, 1]",
                    pair.restitution
                ));
            }
            for (k, v) in [
                ("sliding_friction", pair.sliding_friction),
                ("rolling_friction", pair.rolling_friction),
                ("cohesion_j_per_m3", pair.cohesion_j_per_m3),
            ] {
                if !(v.is_finite() && v >= 0.0) {
                    e.push(format!("scene.{key}.{k} = {v} must be 0 or more"));
                }
            }
        }
    }

    /// The time step and the stages' criteria.
    fn check_time_and_stages(&self, e: &mut Vec<String>) {
        let (t, s) = (&self.time, &self.stages);
        if !(t.step_fraction > 0.0 && t.step_fraction <= 1.0) {
            e.push(format!(
                "scene.time.step_fraction = {} must lie in (0, 1] (a fraction of the Rayleigh time; 0.2 or less is usual)",
                t.step_fraction
            ));
        }
        if s.blocked_time_s >= s.discharge_cap_s {
            e.push(format!(
                "scene.stages.blocked_time_s = {} must be shorter than stages.discharge_cap_s = {}",
                s.blocked_time_s, s.discharge_cap_s
            ));
        }
        let fill = &self.fill;
        if !(fill.insertion_s.is_finite() && fill.insertion_s >= 0.0) {
            e.push(format!(
                "scene.fill.insertion_s = {} must be 0 (the whole cloud at once) or a positive time in s",
                fill.insertion_s
            ));
        } else if fill.insertion_s > 0.0 && fill.method == FillMethod::Packed {
            e.push(format!(
                "scene.fill.insertion_s = {} inserts grains over time, which only a poured fill does; remove it or set fill.method = \"poured\"",
                fill.insertion_s
            ));
        }
        if let Some(t) = s.open_at_s
            && !(t.is_finite() && t > fill.insertion_s.max(0.0))
        {
            e.push(format!(
                "scene.stages.open_at_s = {t} must be a time in s after the last insertion (fill.insertion_s = {}); the published protocol opens at 1.3 s after inserting for 1 s",
                fill.insertion_s
            ));
        }
        if !(0.0..0.5).contains(&s.holdup_fraction) {
            e.push(format!(
                "scene.stages.holdup_fraction = {} must lie in [0, 0.5)",
                s.holdup_fraction
            ));
        }
    }

    /// The angle-of-repose measurement.
    fn check_measure(&self, e: &mut Vec<String>) {
        let m = &self.measure;
        if m.aor_sectors < 2 || !m.aor_sectors.is_multiple_of(2) {
            e.push(format!(
                "scene.measure.aor_sectors = {} must be even and at least 2 (each sector is paired with its opposite)",
                m.aor_sectors
            ));
        }
        if !(0.0 <= m.aor_band[0] && m.aor_band[0] < m.aor_band[1] && m.aor_band[1] <= 1.0) {
            e.push(format!(
                "scene.measure.aor_band = {:?} must satisfy 0 <= low < high <= 1",
                m.aor_band
            ));
        }
        if !(1..=360).contains(&m.side_views) {
            e.push(format!(
                "scene.measure.side_views = {} must lie between 1 and 360 (4 is usual)",
                m.side_views
            ));
        }
        if let Some(h) = m.porosity_funnel_height_mm
            && !(h.is_finite() && h > 0.0)
        {
            e.push(format!(
                "scene.measure.porosity_funnel_height_mm = {h} must be a positive height above the outlet, mm (or leave it out for the height of the powder at random close packing)"
            ));
        }
        if let Some(r) = m.porosity_funnel_radius_mm
            && !(r.is_finite() && r > 0.0)
        {
            e.push(format!(
                "scene.measure.porosity_funnel_radius_mm = {r} must be a positive radius, mm (or leave it out to measure the funnel's inside to its walls)"
            ));
        }
        if m.aor_min_heap_diameters.is_nan() || m.aor_min_heap_diameters < 0.0 {
            e.push("scene.measure.aor_min_heap_diameters must be 0 or more".to_string());
        }
    }

    /// The funnel, container and powder against each other and the grain
    /// size.
    fn check_relations(&self, e: &mut Vec<String>) {
        let (f, c, p) = (&self.funnel, &self.container, &self.powder);
        let g = self.geometry();
        let d = 2.0 * self.grain_radius();
        if 2.0 * g.r_outlet < 3.0 * d {
            e.push(format!(
                "scene.funnel.outlet_diameter_mm = {} is less than 3 grain diameters ({:.2} mm): no grain flow is possible; widen the outlet or lower powder.diameter_um",
                f.outlet_diameter_mm,
                3e3 * d
            ));
        }
        if g.container_radius < g.r_top {
            e.push(format!(
                "scene.container.diameter_mm = {} is narrower than the funnel top ({} mm); widen the container so the heap's toe stays clear of its wall",
                c.diameter_mm, f.top_diameter_mm
            ));
        }
        if g.z_outlet < 3.0 * d {
            e.push(format!(
                "scene.funnel.outlet_height_mm = {} leaves less than 3 grain diameters below the outlet; raise it",
                f.outlet_height_mm
            ));
        }
        let bulk = self.powder_mass() / (p.density_kg_m3 * LOOSE_SOLID_FRACTION);
        if bulk > 0.9 * g.funnel_volume() {
            e.push(format!(
                "scene.powder: {:.2} g of powder fill about {:.1} cm³ loosely, more than 90 % of the funnel ({:.1} cm³); raise funnel.top_diameter_mm or lower powder.mass_g",
                self.powder_mass() * 1e3,
                bulk * 1e6,
                g.funnel_volume() * 1e6
            ));
        }
        if self.fill.method == FillMethod::Poured {
            let cloud = self.pour_cloud();
            if cloud.radius <= 2.0 * d {
                e.push(format!(
                    "scene.funnel.top_diameter_mm = {} leaves no room to pour grains of {:.0} µm from above it; widen the funnel top or use fill.method = \"packed\"",
                    f.top_diameter_mm, p.diameter_um
                ));
            }
        }
    }

    /// The porosity's control volume against the funnel's walls.
    fn check_porosity_volume(&self, e: &mut Vec<String>) {
        let (g, d) = (self.geometry(), 2.0 * self.grain_radius());
        if let Some(h) = self.measure.porosity_funnel_height_mm
            && g.z_outlet + 1e-3 * h > g.z_cone_top
        {
            e.push(format!(
                "scene.measure.porosity_funnel_height_mm = {h} puts the common volume's top above the funnel top ({:.1} mm above the outlet); lower it",
                (g.z_cone_top - g.z_outlet) * 1e3
            ));
        }
        let cv = &self.measure.porosity_cv;
        let z0 = g.z_cone_bottom + 1e-3 * cv.bottom_mm;
        let z1 = z0 + 1e-3 * cv.height_mm;
        if cv.kind == ControlVolumeKind::Bed {
            // The bed volume places itself; nothing to check against the walls.
        } else if !(cv.bottom_mm.is_finite() && z0 >= g.z_outlet) {
            e.push(format!(
                "scene.measure.porosity_cv.bottom_mm = {} puts the control volume below the outlet; it is measured from the cone's narrow end and may be negative only down to -funnel.pipe_length_mm",
                cv.bottom_mm
            ));
        } else if z1 > g.z_cone_top {
            e.push(format!(
                "scene.measure.porosity_cv: its top ({:.1} mm above the cone's narrow end) is above the funnel top ({:.1} mm); lower bottom_mm or height_mm",
                cv.bottom_mm + cv.height_mm,
                (g.z_cone_top - g.z_cone_bottom) * 1e3
            ));
        } else {
            // Narrowest funnel radius over the control volume's height.
            let r_wall = if z0 < g.z_cone_bottom {
                g.r_outlet
            } else {
                g.cone_radius_at(z0)
            };
            if 1e-3 * cv.radius_mm + d > r_wall {
                e.push(format!(
                    "scene.measure.porosity_cv.radius_mm = {} comes within one grain diameter of the funnel wall (radius {:.2} mm at its bottom); lower radius_mm or raise bottom_mm",
                    cv.radius_mm,
                    r_wall * 1e3
                ));
            }
        }
    }
}

/// Add a problem unless `v` is a positive number.
fn positive(e: &mut Vec<String>, key: &str, v: f64) {
    if !(v.is_finite() && v > 0.0) {
        e.push(format!("scene.{key} = {v} must be a positive number"));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_names_keys_and_fixes() {
        let mut s = SceneSettings::default();
        s.funnel.outlet_diameter_mm = 1.0;
        s.powder.grains = Some(10);
        s.time.step_fraction = 3.0;
        s.particle_particle.restitution = 0.0;
        let e = s.validate().unwrap_err();
        assert!(e.contains("not both"), "{e}");
        assert!(e.contains("scene.time.step_fraction"), "{e}");
        assert!(e.contains("scene.particle_particle.restitution"), "{e}");
        let mut s = SceneSettings::default();
        s.funnel.outlet_diameter_mm = 1.5;
        let e = s.validate().unwrap_err();
        assert!(
            e.contains("outlet_diameter_mm") && e.contains("widen"),
            "{e}"
        );
        let mut s = SceneSettings::default();
        s.powder.mass_g = Some(50.0);
        assert!(s.validate().unwrap_err().contains("top_diameter_mm"));
        let mut s = SceneSettings::default();
        s.measure.porosity_cv.kind = ControlVolumeKind::Cylinder;
        s.measure.porosity_cv.radius_mm = 6.5;
        assert!(s.validate().unwrap_err().contains("porosity_cv.radius_mm"));
        let mut s = SceneSettings::default();
        s.fill.solid_fraction = 0.5;
        assert!(s.validate().unwrap_err().contains("fill.solid_fraction"));
    }
}
