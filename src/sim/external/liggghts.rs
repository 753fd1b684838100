//! The LIGGGHTS angle-of-repose scene: the same scene as repose's own DEM
//! (the study's `[scene]` table with the design point's parameters laid
//! over it), written as `{{scene.*}}` placeholder values and a funnel STL
//! mesh for the template `templates/liggghts/in.aor`, and LIGGGHTS' dumps
//! measured by `scene::measure` so both simulators are measured alike.
//!
//! Material types: 1 particles, 2 funnel (steel), 3 container floor,
//! 4 container side wall. Stage lengths are the scene's caps (LIGGGHTS has
//! no rest criterion in its input language, so each stage runs its whole
//! cap; the caps must be long enough for the powder to come to rest).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use serde::Deserialize;

use super::output::Parsed;
use crate::scene::measure::{
    AorOptions, ControlCylinder, HeapFrame, angle_of_repose, mass_flow, porosity,
};
use crate::scene::params::SceneParams;
use crate::scene::settings::{PairSettings, SceneSettings};
use crate::study::{Origin, Study};

/// The placeholders this module fills.
pub const SCENE_KEYS: &[&str] = &[
    "scene.radius",
    "scene.density",
    "scene.grains",
    "scene.young_list",
    "scene.poisson_list",
    "scene.e_matrix",
    "scene.mu_s_matrix",
    "scene.mu_r_matrix",
    "scene.c_matrix",
    "scene.dt",
    "scene.skin",
    "scene.fill_steps",
    "scene.discharge_steps",
    "scene.heap_steps",
    "scene.flow_every",
    "scene.z_outlet",
    "scene.r_container",
    "scene.ins_radius",
    "scene.ins_zlo",
    "scene.ins_zhi",
    "scene.box_xy",
    "scene.box_zhi",
    "scene.funnel_stl",
];

/// Responses the dump measurement gives.
pub const RESPONSES: &[&str] = &[
    "aor_deg",
    "porosity_pct",
    "mdot_g_per_25ms",
    "discharge_time_s",
];

/// The funnel mesh repose writes into each run folder.
pub const FUNNEL_STL: &str = "funnel.stl";

/// `[simulator.output] kind = "liggghts_dump"`: the files the template writes.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DumpOutput {
    /// Particles at rest in the closed funnel (porosity), default `fill.dump`.
    #[serde(default = "d_fill")]
    pub porosity_dump: String,
    /// Particles at the end (angle of repose), default `heap.dump`.
    #[serde(default = "d_heap")]
    pub heap_dump: String,
    /// `time count` lines: grains below the outlet since it opened, default `flow.txt`.
    #[serde(default = "d_flow")]
    pub flow_file: String,
}
fn d_fill() -> String {
    "fill.dump".into()
}
fn d_heap() -> String {
    "heap.dump".into()
}
fn d_flow() -> String {
    "flow.txt".into()
}

/// The study's scene, checked once.
#[derive(Clone, Debug)]
pub struct SceneContext {
    base: SceneSettings,
}

/// One run's scene: its settings, placeholder values and cost.
#[derive(Clone, Debug)]
pub struct SceneRun {
    pub settings: SceneSettings,
    pub values: BTreeMap<String, String>,
    pub grains: usize,
    pub particle_steps: f64,
    pub notes: Vec<String>,
}

/// The smallest prime above 10 000 + (seed mod 10⁸): LIGGGHTS' random
/// generators take only primes larger than 10 000.
pub fn seed_prime(seed: u64) -> u64 {
    let mut n = 10_001 + seed % 100_000_000;
    let is_prime = |n: u64| {
        n % 2 == 1
            && (3..)
                .step_by(2)
                .take_while(|d| d * d <= n)
                .all(|d| !n.is_multiple_of(d))
    };
    while !is_prime(n) {
        n += 1;
    }
    n
}

impl SceneContext {
    pub fn from_study(study: &Study) -> Result<SceneContext, String> {
        let table = study.scene.as_ref().ok_or_else(|| {
            format!(
                "{}: [simulator.output] kind = \"liggghts_dump\" measures the angle-of-repose scene, but the study has no [scene] table",
                study.display_name()
            )
        })?;
        let base_dir = match &study.origin {
            Origin::File(p) => p.parent().unwrap_or(Path::new(".")).to_path_buf(),
            Origin::Embedded(_) => ".".into(),
        };
        let base = SceneSettings::from_table(table, &base_dir).map_err(|e| {
            study
                .sub_table_error(&["scene"], &e, "correct the scene setting named")
                .to_string()
        })?;
        if base.powder.polydispersity > 0.0 {
            return Err(study
                .sub_table_error(
                    &["scene", "powder", "polydispersity"],
                    &"the LIGGGHTS template inserts monodisperse grains",
                    "set scene.powder.polydispersity = 0 for the LIGGGHTS simulator",
                )
                .to_string());
        }
        for f in &study.factors {
            SceneParams::new()
                .set(&f.name, f.low.max(1.0))
                .map_err(|e| {
                    study
                        .sub_table_error(
                            &["factors"],
                            &e,
                            "name each factor after the scene parameter it sets",
                        )
                        .to_string()
                })?;
        }
        Ok(SceneContext { base })
    }

    /// The scene of one design point, its placeholder values and the mesh.
    pub fn prepare(
        &self,
        names: &[String],
        values: &[f64],
        dir: &Path,
    ) -> Result<SceneRun, String> {
        let mut p = SceneParams::new();
        for (n, v) in names.iter().zip(values) {
            p.set(n, *v)?;
        }
        let s = p.apply(&self.base)?;
        let g = s.geometry();
        let r = s.grain_radius();
        let grains = match s.powder.grains {
            Some(n) => n,
            None => (s.powder_mass() / s.grain_mass()).round().max(1.0) as usize,
        };
        // Step: a fraction of the Rayleigh time, shortened so that 1 ms is
        // a whole number of steps (as repose's solver does: exact sampling).
        let pw = &s.powder;
        let shear = pw.young_pa / (2.0 * (1.0 + pw.poisson));
        let t_r = std::f64::consts::PI * s.min_grain_radius() * (pw.density_kg_m3 / shear).sqrt()
            / (0.1631 * pw.poisson + 0.8766);
        let per_ms = (1e-3 / (s.time.step_fraction * t_r)).ceil().max(1.0);
        let dt = 1e-3 / per_ms;
        let steps = |secs: f64| ((secs * 1e3).round().max(1.0) * per_ms) as u64;
        let fill = steps(s.stages.fill_cap_s);
        let discharge = steps(s.stages.discharge_cap_s);
        let heap = steps(s.stages.heap_cap_s);
        // Insertion: a cylinder above the cone's wide end, tall enough for
        // the grains at a solid fraction of 0.2 (insert/pack's random
        // sequential packing reaches about 0.3); they fall into the funnel.
        let ins_radius = g.r_top - 1.5 * r;
        if ins_radius <= 2.0 * r {
            return Err(format!(
                "the funnel's top radius {:.2} mm is too small for grains of radius {:.3} mm",
                g.r_top * 1e3,
                r * 1e3
            ));
        }
        let v_grain = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
        let height =
            grains as f64 * v_grain / (0.2 * std::f64::consts::PI * ins_radius * ins_radius);
        let ins_zlo = g.z_cone_top + 2.0 * r;
        let ins_zhi = ins_zlo + height.max(4.0 * r);
        let pp = &s.particle_particle;
        let floor = s.particle_floor.resolve(pp);
        let pairs: [&PairSettings; 4] = [pp, &s.particle_funnel, &floor, &s.particle_wall];
        let matrix = |f: &dyn Fn(&PairSettings) -> f64| -> String {
            let mut out = String::new();
            for i in 0..4 {
                for j in 0..4 {
                    // Particle with type k: that pair; wall with wall never
                    // touch (any value; the funnel's is used).
                    let k = match (i, j) {
                        (0, k) | (k, 0) => k,
                        _ => 1,
                    };
                    let _ = write!(out, "{} ", f(pairs[k]));
                }
            }
            out.trim_end().to_string()
        };
        let mut v = BTreeMap::new();
        let num = super::template::number;
        v.insert("scene.radius".into(), num(r));
        v.insert("scene.density".into(), num(pw.density_kg_m3));
        v.insert("scene.grains".into(), grains.to_string());
        v.insert(
            "scene.young_list".into(),
            [
                pw.young_pa,
                s.funnel.young_pa,
                s.container.young_pa,
                s.container.young_pa,
            ]
            .map(num)
            .join(" "),
        );
        v.insert(
            "scene.poisson_list".into(),
            [
                pw.poisson,
                s.funnel.poisson,
                s.container.poisson,
                s.container.poisson,
            ]
            .map(num)
            .join(" "),
        );
        v.insert("scene.e_matrix".into(), matrix(&|p| p.restitution));
        v.insert("scene.mu_s_matrix".into(), matrix(&|p| p.sliding_friction));
        v.insert("scene.mu_r_matrix".into(), matrix(&|p| p.rolling_friction));
        v.insert("scene.c_matrix".into(), matrix(&|p| p.cohesion_j_per_m3));
        v.insert("scene.dt".into(), num(dt));
        v.insert("scene.skin".into(), num(s.time.skin_diameters * 2.0 * r));
        v.insert("scene.fill_steps".into(), fill.to_string());
        v.insert("scene.discharge_steps".into(), discharge.to_string());
        v.insert("scene.heap_steps".into(), heap.to_string());
        v.insert("scene.flow_every".into(), (25 * per_ms as u64).to_string());
        v.insert("scene.z_outlet".into(), num(g.z_outlet));
        v.insert("scene.r_container".into(), num(g.container_radius));
        v.insert("scene.ins_radius".into(), num(ins_radius));
        v.insert("scene.ins_zlo".into(), num(ins_zlo));
        v.insert("scene.ins_zhi".into(), num(ins_zhi));
        v.insert("scene.box_xy".into(), num(g.container_radius + 4.0 * r));
        v.insert("scene.box_zhi".into(), num(ins_zhi + 4.0 * r));
        v.insert("scene.funnel_stl".into(), FUNNEL_STL.into());
        write_funnel_stl(&s, &dir.join(FUNNEL_STL))?;
        Ok(SceneRun {
            particle_steps: grains as f64 * (fill + discharge + heap) as f64,
            notes: vec![format!(
                "LIGGGHTS scene: {grains} grains of {:.0} µm, dt = {:.4e} s, stages {fill} + {discharge} + {heap} steps",
                2e6 * r,
                dt
            )],
            settings: s,
            values: v,
            grains,
        })
    }
}

/// The funnel (outlet pipe and cone) as an ASCII STL surface, 64 facets
/// around: LIGGGHTS' `primitive` walls have no cone, so repose writes the
/// mesh from the same geometry its own solver uses.
pub fn write_funnel_stl(s: &SceneSettings, path: &Path) -> Result<(), String> {
    let g = s.geometry();
    const N: usize = 64;
    let rings: Vec<(f64, f64)> = if g.z_cone_bottom > g.z_outlet {
        vec![
            (g.z_outlet, g.r_outlet),
            (g.z_cone_bottom, g.r_outlet),
            (g.z_cone_top, g.r_top),
        ]
    } else {
        vec![(g.z_cone_bottom, g.r_outlet), (g.z_cone_top, g.r_top)]
    };
    let pt = |z: f64, r: f64, k: usize| {
        let a = std::f64::consts::TAU * k as f64 / N as f64;
        [r * a.cos(), r * a.sin(), z]
    };
    let mut out = String::from("solid funnel\n");
    let mut facet = |a: [f64; 3], b: [f64; 3], c: [f64; 3]| {
        let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
        let w = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
        let n = [
            u[1] * w[2] - u[2] * w[1],
            u[2] * w[0] - u[0] * w[2],
            u[0] * w[1] - u[1] * w[0],
        ];
        let l = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt().max(1e-300);
        let _ = writeln!(
            out,
            "facet normal {:e} {:e} {:e}\nouter loop",
            n[0] / l,
            n[1] / l,
            n[2] / l
        );
        for p in [a, b, c] {
            let _ = writeln!(out, "vertex {:.9e} {:.9e} {:.9e}", p[0], p[1], p[2]);
        }
        out.push_str("endloop\nendfacet\n");
    };
    for w in rings.windows(2) {
        let ((z0, r0), (z1, r1)) = (w[0], w[1]);
        for k in 0..N {
            let (a, b) = (pt(z0, r0, k), pt(z0, r0, k + 1));
            let (c, d) = (pt(z1, r1, k + 1), pt(z1, r1, k));
            facet(a, b, c);
            facet(a, c, d);
        }
    }
    out.push_str("endsolid funnel\n");
    std::fs::write(path, out).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// Centres and radii of the last snapshot of a LIGGGHTS `custom` dump with
/// columns x y z radius.
pub fn read_dump(path: &Path) -> Result<(Vec<[f64; 3]>, Vec<f64>), String> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            format!("LIGGGHTS wrote no dump {}", path.display())
        } else {
            format!("cannot read {}: {e}", path.display())
        }
    })?;
    let mut last: Option<(Vec<[f64; 3]>, Vec<f64>)> = None;
    let mut lines = text.lines().enumerate();
    while let Some((_, line)) = lines.next() {
        let Some(cols) = line.strip_prefix("ITEM: ATOMS") else {
            continue;
        };
        let cols: Vec<&str> = cols.split_whitespace().collect();
        let col = |n: &str| {
            cols.iter().position(|c| *c == n).ok_or_else(|| {
                format!(
                    "{}: the dump has no column `{n}` (columns: {})",
                    path.display(),
                    cols.join(" ")
                )
            })
        };
        let (ix, iy, iz, ir) = (col("x")?, col("y")?, col("z")?, col("radius")?);
        let (mut pos, mut rad) = (Vec::new(), Vec::new());
        for (n, row) in lines.by_ref() {
            if row.starts_with("ITEM:") {
                break;
            }
            let f: Vec<&str> = row.split_whitespace().collect();
            let get = |i: usize| -> Result<f64, String> {
                f.get(i).and_then(|t| t.parse().ok()).ok_or_else(|| {
                    format!(
                        "{} line {}: not a particle row: `{row}`",
                        path.display(),
                        n + 1
                    )
                })
            };
            pos.push([get(ix)?, get(iy)?, get(iz)?]);
            rad.push(get(ir)?);
        }
        last = Some((pos, rad));
    }
    last.ok_or_else(|| format!("{}: no `ITEM: ATOMS` snapshot", path.display()))
}

/// `time count` rows of LIGGGHTS' `fix print` (comment lines skipped).
pub fn read_flow(path: &Path) -> Result<Vec<(f64, f64)>, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("LIGGGHTS wrote no flow file {}: {e}", path.display()))?;
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let f: Vec<f64> = line
            .split_whitespace()
            .filter_map(|t| t.parse().ok())
            .collect();
        if f.len() < 2 {
            return Err(format!(
                "{} line {}: expected `time count`, got `{line}`",
                path.display(),
                n + 1
            ));
        }
        // `fix print` repeats the last sample at the end of a run: keep
        // strictly increasing times only.
        if out.last().is_none_or(|l: &(f64, f64)| f[0] > l.0) {
            out.push((f[0], f[1]));
        }
    }
    // At the opening no grain is below the plug (its first print is one
    // interval later).
    if out.first().is_some_and(|f| f.0 > 0.0) {
        out.insert(0, (0.0, 0.0));
    }
    Ok(out)
}

impl DumpOutput {
    /// The responses from the run's dumps, by repose's own measurements.
    pub fn measure(&self, dir: &Path, run: &SceneRun, wanted: &[String]) -> Result<Parsed, String> {
        let s = &run.settings;
        let g = s.geometry();
        let m = &s.measure;
        let mut p = Parsed::default();
        // Porosity: the settled, closed funnel.
        let (pos, rad) = read_dump(&dir.join(&self.porosity_dump))?;
        let cv = ControlCylinder {
            axis_xy: [0.0, 0.0],
            radius: m.porosity_cv.radius_mm * 1e-3,
            z_min: g.z_cone_bottom + m.porosity_cv.bottom_mm * 1e-3,
            z_max: g.z_cone_bottom + (m.porosity_cv.bottom_mm + m.porosity_cv.height_mm) * 1e-3,
        };
        let inserted = pos.len();
        match porosity(&cv, &pos, &rad) {
            Ok(ph) => {
                p.values.insert("porosity_pct".into(), ph.porosity_pct);
            }
            Err(e) => {
                p.missing.insert("porosity_pct".into(), e);
            }
        }
        // Mass flow: grains below the outlet, sampled every 25 ms.
        let grain_g = s.grain_mass() * 1e3;
        let flow: Vec<(f64, f64)> = read_flow(&dir.join(&self.flow_file))?
            .into_iter()
            .map(|(t, n)| (t, n * grain_g))
            .collect();
        let (hpos, hrad) = read_dump(&dir.join(&self.heap_dump))?;
        let left = hpos.iter().filter(|x| x[2] > g.z_outlet).count();
        if inserted > 0 && left as f64 > s.stages.holdup_fraction * inserted as f64 {
            return Err(format!(
                "blocked funnel: {left} of {inserted} grains still in the funnel after the discharge cap of {} s",
                s.stages.discharge_cap_s
            ));
        }
        match mass_flow(&flow) {
            Some(f) => {
                p.values.insert("mdot_g_per_25ms".into(), f.mdot_g_per_25ms);
                p.values
                    .insert("discharge_time_s".into(), f.discharge_time_s);
            }
            None => {
                for k in ["mdot_g_per_25ms", "discharge_time_s"] {
                    p.missing
                        .insert(k.into(), "no grain left the funnel".into());
                }
            }
        }
        // Angle of repose: the heap, i.e. the grains below the outlet.
        let (heap_pos, heap_rad): (Vec<[f64; 3]>, Vec<f64>) = hpos
            .iter()
            .zip(&hrad)
            .filter(|(x, _)| x[2] < g.z_outlet)
            .map(|(x, r)| (*x, *r))
            .unzip();
        let frame = HeapFrame {
            axis_xy: [0.0, 0.0],
            floor_z: 0.0,
            container_radius: g.container_radius,
        };
        let opts = AorOptions {
            sectors: m.aor_sectors,
            min_heap_height: m.aor_min_heap_diameters,
            band: (m.aor_band[0], m.aor_band[1]),
            ..AorOptions::default()
        };
        match angle_of_repose(&heap_pos, &heap_rad, &frame, &opts) {
            Ok(a) if a.toe_at_wall => {
                p.missing.insert(
                    "aor_deg".into(),
                    "the heap's toe reaches the container wall: the angle is the container's"
                        .into(),
                );
            }
            Ok(a) => match a.angle_deg {
                Some(v) => {
                    p.values.insert("aor_deg".into(), v);
                }
                None => {
                    p.missing.insert(
                        "aor_deg".into(),
                        "too few heap sectors could be fitted".into(),
                    );
                }
            },
            Err(e) => {
                p.missing.insert("aor_deg".into(), e);
            }
        }
        for w in wanted {
            if !p.values.contains_key(w) && !p.missing.contains_key(w) {
                p.missing.insert(
                    w.clone(),
                    format!(
                        "the LIGGGHTS dump measurement gives {} only",
                        RESPONSES.join(", ")
                    ),
                );
            }
        }
        p.values.retain(|k, _| wanted.contains(k));
        p.missing.retain(|k, _| wanted.contains(k));
        Ok(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seed_primes_are_prime_and_large() {
        for s in [0u64, 1, 7, 12345, u64::MAX] {
            let p = seed_prime(s);
            assert!(p > 10_000);
            assert!(
                (2..p)
                    .take_while(|d| d * d <= p)
                    .all(|d| !p.is_multiple_of(d)),
                "{p}"
            );
        }
        assert_eq!(seed_prime(0), 10_007); // first prime above 10 000
    }

    #[test]
    fn dump_reader_takes_the_last_snapshot() {
        let d = tempfile::tempdir().unwrap();
        let f = d.path().join("a.dump");
        std::fs::write(
            &f,
            "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS mm mm mm\n0 1\n0 1\n0 1\nITEM: ATOMS id x y z radius\n1 0 0 0 0.1\n\
             ITEM: TIMESTEP\n5\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS mm mm mm\n0 1\n0 1\n0 1\nITEM: ATOMS id x y z radius\n1 1 2 3 0.5\n2 4 5 6 0.25\n",
        )
        .unwrap();
        let (p, r) = read_dump(&f).unwrap();
        assert_eq!(p, vec![[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]);
        assert_eq!(r, vec![0.5, 0.25]);
    }
}
