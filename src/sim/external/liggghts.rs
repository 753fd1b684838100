//! The LIGGGHTS angle-of-repose scene: the same scene as repose's own DEM
//! (the study's `[scene]` table with the design point's parameters laid
//! over it), written as `{{scene.*}}` placeholder values and STL meshes for
//! the templates `templates/liggghts/in.aor` (a cloud poured at once, the
//! outlet opened at rest) and `in.aor-published` (the published protocol:
//! poured over `fill.insertion_s`, opened at `stages.open_at_s`, the record
//! kept until the last grain landed, a dish wall that ends at its rim), and
//! LIGGGHTS' dumps measured by `scene::end_state` so both simulators are
//! measured alike.
//!
//! Which protocol a template runs is read from the placeholders it uses
//! ([`TemplateFeatures`]); a scene setting the template cannot reproduce is
//! refused when the study is loaded, never ignored.
//!
//! Material types: 1 particles, 2 funnel (steel), 3 container floor,
//! 4 container side wall. The stages end on the scene's criteria, written as
//! loops in the template (rest: kinetic energy per kilogram below the
//! threshold, checked every `stages.check_interval_s`; discharge: the funnel
//! empty or idle for `stages.blocked_time_s`, checked every 25 ms), each
//! within its cap; the discharge record is then cut where repose's own
//! 1 ms loop ends it ([`cut_record`]).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use serde::Deserialize;

use super::output::Parsed;
use crate::scene::dump::read_dump;
use crate::scene::end_state;
use crate::scene::params::SceneParams;
use crate::scene::settings::{PairSettings, SceneSettings};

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
    "scene.check_steps",
    "scene.settle_ke",
    "scene.fill_min_steps",
    "scene.fill_checks",
    "scene.dis_check_steps",
    "scene.discharge_checks",
    "scene.blocked_checks",
    "scene.heap_min_steps",
    "scene.heap_checks",
    "scene.flow_every",
    "scene.z_outlet",
    "scene.r_container",
    "scene.ins_radius",
    "scene.ins_zlo",
    "scene.ins_zhi",
    "scene.box_xy",
    "scene.box_zhi",
    "scene.funnel_stl",
    // The published protocol (`in.aor-published`).
    "scene.slab_zhi",
    "scene.ins_rate",
    "scene.ins_every",
    "scene.open_steps",
    "scene.landing_steps",
    "scene.dish_stl",
];

/// What a LIGGGHTS template reproduces of the scene's protocol, known from
/// the scene placeholders it uses: each setting beyond the first template's
/// protocol has a placeholder only a template that runs it needs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TemplateFeatures {
    /// `{{scene.ins_rate}}`: the fill over time (`insert/rate/region` for
    /// `fill.insertion_s`); without it the whole cloud is inserted at once.
    pub stream: bool,
    /// `{{scene.open_steps}}`: the outlet opens at `stages.open_at_s`;
    /// without it, once the fill is at rest.
    pub open_at: bool,
    /// `{{scene.landing_steps}}`: the record goes on for the fall from the
    /// outlet to the floor (`stages.record_landing`).
    pub landing: bool,
    /// `{{scene.dish_stl}}`: the container's side wall is a mesh up to its
    /// rim; without it, an infinite cylinder.
    pub rim: bool,
}

impl TemplateFeatures {
    /// The features of a template's text.
    pub fn of(text: &str) -> Result<TemplateFeatures, String> {
        let used = super::template::placeholders(text)?;
        let has = |k: &str| used.iter().any(|u| u == k);
        Ok(TemplateFeatures {
            stream: has("scene.ins_rate"),
            open_at: has("scene.open_steps"),
            landing: has("scene.landing_steps"),
            rim: has("scene.dish_stl"),
        })
    }
}

/// A scene setting the template cannot reproduce: the key's path in the
/// study, why, and the fix.
struct Refusal {
    path: &'static [&'static str],
    why: String,
    fix: &'static str,
}

const PUBLISHED: &str = "templates/liggghts/in.aor-published";
const AT_ONCE: &str = "templates/liggghts/in.aor";

/// The first setting of `s` that a template with features `f` cannot run,
/// if any (`Ok` otherwise).
fn refusal(s: &SceneSettings, f: TemplateFeatures) -> Result<(), Refusal> {
    use crate::scene::settings::{FillMethod, InsertInto};
    if s.powder.polydispersity > 0.0 {
        return Err(Refusal {
            path: &["scene", "powder", "polydispersity"],
            why: "the LIGGGHTS templates insert monodisperse grains".into(),
            fix: "set scene.powder.polydispersity = 0 for the LIGGGHTS simulator",
        });
    }
    if s.fill.method != FillMethod::Poured {
        return Err(Refusal {
            path: &["scene", "fill", "method"],
            why: "the LIGGGHTS templates pour the powder".into(),
            fix: "set scene.fill.method = \"poured\" for the LIGGGHTS simulator",
        });
    }
    if s.fill.insert_into != InsertInto::Above {
        return Err(Refusal {
            path: &["scene", "fill", "insert_into"],
            why: "the LIGGGHTS templates insert above the funnel top, not into its cone".into(),
            fix: "remove scene.fill.insert_into for the LIGGGHTS simulator",
        });
    }
    let streamed = s.fill.insertion_s > 0.0;
    if streamed && !f.stream {
        return Err(Refusal {
            path: &["scene", "fill", "insertion_s"],
            why: format!(
                "scene.fill.insertion_s = {} pours the grains over time, but the template inserts the whole cloud at once",
                s.fill.insertion_s
            ),
            fix: "use the template templates/liggghts/in.aor-published, or remove fill.insertion_s",
        });
    }
    if !streamed && f.stream {
        return Err(Refusal {
            path: &["scene", "fill"],
            why: format!(
                "the template ({PUBLISHED}) pours the grains over scene.fill.insertion_s, but the scene inserts them at once (insertion_s = 0)"
            ),
            fix: "set scene.fill.insertion_s, or use the template templates/liggghts/in.aor",
        });
    }
    match (s.stages.open_at_s, f.open_at) {
        (Some(t), false) => {
            return Err(Refusal {
                path: &["scene", "stages", "open_at_s"],
                why: format!(
                    "scene.stages.open_at_s = {t} opens the outlet at a fixed time, but the template opens it once the fill is at rest"
                ),
                fix: "use the template templates/liggghts/in.aor-published, or remove stages.open_at_s",
            });
        }
        (None, true) => {
            return Err(Refusal {
                path: &["scene", "stages"],
                why: format!(
                    "the template ({PUBLISHED}) opens the outlet at scene.stages.open_at_s, but the scene has none (it opens at rest)"
                ),
                fix: "set scene.stages.open_at_s, or use the template templates/liggghts/in.aor",
            });
        }
        _ => {}
    }
    if s.stages.record_landing && !f.landing {
        return Err(Refusal {
            path: &["scene", "stages", "record_landing"],
            why: format!(
                "scene.stages.record_landing records the discharge until the last grain has landed, but the template ({AT_ONCE}) ends it when the funnel is empty"
            ),
            fix: "use the template templates/liggghts/in.aor-published, or remove stages.record_landing",
        });
    }
    Ok(())
}

/// Responses the dump measurement gives.
pub const RESPONSES: &[&str] = &[
    "aor_deg",
    "aor_cone_deg",
    "aor_side_deg",
    "porosity_pct",
    "porosity_funnel_pct",
    "mdot_g_per_25ms",
    "na_tke_mj_per_s",
    "mdot_total_g_per_25ms",
    "na_tke_total_mj_per_s",
    "discharge_time_s",
];

/// The funnel mesh repose writes into each run folder.
pub const FUNNEL_STL: &str = "funnel.stl";
/// The container's side wall mesh, for a template with its rim.
pub const DISH_STL: &str = "dish.stl";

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
    /// `time count [ke [above]]` lines: grains below (and above) the outlet
    /// since it opened, default `flow.txt`.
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
    features: TemplateFeatures,
}

impl SceneContext {
    /// The study's scene, before any factor is laid over it.
    pub fn base(&self) -> &SceneSettings {
        &self.base
    }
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
    /// The study's scene for the template `template` (its text; `None`
    /// when the command gets no template, which then runs the first
    /// protocol). A setting the template cannot run is refused, located.
    pub fn from_setup(
        setup: &crate::sim::Setup<'_>,
        template: Option<&str>,
    ) -> Result<SceneContext, String> {
        let table = setup.scene.ok_or_else(|| {
            format!(
                "{}: [simulator.output] kind = \"liggghts_dump\" measures the angle-of-repose scene, but the study has no [scene] table",
                setup.source.name()
            )
        })?;
        let base_dir = setup.source.base_dir()?;
        let base = SceneSettings::from_table(table, &base_dir).map_err(|e| {
            setup
                .source
                .located(&["scene"], &e, "correct the scene setting named")
        })?;
        let features = match template {
            Some(text) => TemplateFeatures::of(text).map_err(|e| {
                setup
                    .source
                    .located(&["simulator", "template"], &e, "correct the template")
            })?,
            None => TemplateFeatures::default(),
        };
        refusal(&base, features).map_err(|r| {
            // A key set by the scene's preset is not in the study's text:
            // point at the deepest table of the path the study has.
            let mut depth = 1;
            let mut at = table;
            while depth < r.path.len()
                && let Some(v) = at.get(r.path[depth])
            {
                depth += 1;
                match v.as_table() {
                    Some(t) => at = t,
                    None => break,
                }
            }
            let why = if depth < r.path.len() {
                format!("{} (from the scene's preset)", r.why)
            } else {
                r.why
            };
            setup.source.located(&r.path[..depth], &why, r.fix)
        })?;
        for f in setup.factors {
            SceneParams::new()
                .set(&f.name, f.low.max(1.0))
                .map_err(|e| {
                    setup.source.located(
                        &["factors"],
                        &e,
                        "name each factor after the scene parameter it sets",
                    )
                })?;
        }
        Ok(SceneContext { base, features })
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
        let f = self.features;
        refusal(&s, f).map_err(|r| r.why)?;
        let g = s.geometry();
        let r = s.grain_radius();
        let grains = s.grain_count();
        let pw = &s.powder;
        let (dt, per_ms) = s.time_step();
        let per_ms = per_ms as f64;
        let steps = |secs: f64| ((secs * 1e3).round().max(1.0) * per_ms) as u64;
        let st = &s.stages;
        let check_ms = (st.check_interval_s * 1e3).round().max(1.0);
        let check = (check_ms * per_ms) as u64;
        let checks = |secs: f64| ((secs * 1e3 / check_ms).ceil().max(0.0)) as u64;
        // The poured fill: the cloud above the funnel top (the same as
        // repose's, `SceneSettings::pour_cloud`), the rest criterion checked
        // after the free-fall time from its top to the outlet plus 50 ms.
        let cloud = s.pour_cloud();
        let fill_min_s = (2.0 * (cloud.z_max - g.z_outlet) / 9.81).sqrt() + 0.05;
        let fill_min = ((fill_min_s * 1e3 / check_ms).ceil() * check_ms * per_ms) as u64;
        let fill_checks = checks(st.fill_cap_s - fill_min as f64 * dt);
        let dis_check = steps(0.025);
        let discharge_checks = ((st.discharge_cap_s / 0.025).ceil()) as u64;
        let blocked_checks = ((st.blocked_time_s / 0.025).ceil().max(1.0)) as u64;
        let heap_min = steps(0.05);
        let heap_checks = checks(st.heap_cap_s - 0.05);
        let (ins_radius, ins_zlo, ins_zhi) = (cloud.radius, cloud.z_min, cloud.z_max);
        if ins_radius <= 2.0 * r {
            return Err(format!(
                "the funnel's top radius {:.2} mm is too small for grains of radius {:.3} mm",
                g.r_top * 1e3,
                r * 1e3
            ));
        }
        let in_force = s.contact_pairs();
        let pairs: [&PairSettings; 4] = in_force.each_ref();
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
        v.insert("scene.check_steps".into(), check.to_string());
        v.insert("scene.settle_ke".into(), num(st.settle_ke_j_per_kg));
        v.insert("scene.fill_min_steps".into(), fill_min.to_string());
        v.insert("scene.fill_checks".into(), fill_checks.max(1).to_string());
        v.insert("scene.dis_check_steps".into(), dis_check.to_string());
        v.insert(
            "scene.discharge_checks".into(),
            discharge_checks.to_string(),
        );
        v.insert("scene.blocked_checks".into(), blocked_checks.to_string());
        v.insert("scene.heap_min_steps".into(), heap_min.to_string());
        v.insert("scene.heap_checks".into(), heap_checks.max(1).to_string());
        v.insert("scene.flow_every".into(), (per_ms as u64).to_string());
        v.insert("scene.z_outlet".into(), num(g.z_outlet));
        v.insert("scene.r_container".into(), num(g.container_radius));
        v.insert("scene.ins_radius".into(), num(ins_radius));
        v.insert("scene.ins_zlo".into(), num(ins_zlo));
        v.insert("scene.ins_zhi".into(), num(ins_zhi));
        v.insert("scene.box_xy".into(), num(g.container_radius + 4.0 * r));
        // The fill over time (`stages::SceneRun::stream`): a batch every
        // 1 ms into `SceneSettings::stream_slab` (the cloud's radius and
        // base, which ins_radius and ins_zlo give), the count growing
        // linearly to the powder's.
        let (_, _, slab_zhi) = s.stream_slab();
        let top = if f.stream {
            ins_zhi.max(slab_zhi)
        } else {
            ins_zhi
        };
        v.insert("scene.box_zhi".into(), num(top + 4.0 * r));
        v.insert("scene.slab_zhi".into(), num(slab_zhi));
        v.insert(
            "scene.ins_rate".into(),
            num(grains as f64 / s.fill.insertion_s.max(f64::MIN_POSITIVE)),
        );
        v.insert("scene.ins_every".into(), (per_ms as u64).to_string());
        // The fixed timeline: the outlet opens this long after the first
        // batch (repose's fill ends on a whole millisecond too).
        let open_steps = s
            .stages
            .open_at_s
            .map_or(0, |t| ((t * 1e3).round() * per_ms) as u64);
        v.insert("scene.open_steps".into(), open_steps.to_string());
        // The record after the funnel is empty: the free fall from the
        // outlet to the floor, in whole milliseconds after the 25 ms check
        // that found it empty (at or after the 1 ms row repose would have),
        // so the record reaches where repose's loop ends it.
        let landing_steps = if st.record_landing {
            ((s.landing_fall_s() * 1e3 - 1e-6).ceil().max(1.0) * per_ms) as u64
        } else {
            0
        };
        v.insert("scene.landing_steps".into(), landing_steps.to_string());
        v.insert("scene.funnel_stl".into(), FUNNEL_STL.into());
        v.insert("scene.dish_stl".into(), DISH_STL.into());
        write_stl(
            "funnel",
            &g.funnel_triangles(crate::scene::settings::FUNNEL_FACETS),
            &dir.join(FUNNEL_STL),
        )?;
        let mut notes = vec![format!(
            "LIGGGHTS scene: {grains} grains of {:.0} µm poured{}, dt = {:.4e} s",
            2e6 * r,
            if f.stream {
                format!(" over {} s", s.fill.insertion_s)
            } else {
                String::new()
            },
            dt
        )];
        if f.rim {
            write_stl(
                "dish",
                &g.container_wall_triangles(crate::scene::settings::CONTAINER_FACETS),
                &dir.join(DISH_STL),
            )?;
        } else {
            notes.push(format!(
                "the template's container wall is an infinite cylinder: the rim at {} mm is not reproduced",
                s.container.wall_height_mm
            ));
        }
        let fill_steps = if f.open_at {
            open_steps
        } else {
            steps(st.fill_cap_s)
        };
        let caps = fill_steps + steps(st.discharge_cap_s) + landing_steps + steps(st.heap_cap_s);
        Ok(SceneRun {
            // An upper bound (every stage to its cap); the log's loop counts
            // replace it after the run.
            particle_steps: grains as f64 * caps as f64,
            notes,
            settings: s,
            values: v,
            grains,
        })
    }
}

/// Triangles as an ASCII STL surface named `name`. LIGGGHTS' `primitive`
/// walls have no cone and no cylinder that ends, so repose writes the
/// funnel (outlet pipe and cone, 64 facets around) and the dish's side wall
/// as meshes from the same geometry its own solver uses
/// ([`Geometry::funnel_triangles`](crate::scene::settings::Geometry::funnel_triangles),
/// also the solver's `walls = "mesh"`, and
/// [`Geometry::container_wall_triangles`](crate::scene::settings::Geometry::container_wall_triangles)).
pub fn write_stl(name: &str, triangles: &[[[f64; 3]; 3]], path: &Path) -> Result<(), String> {
    let mut out = format!("solid {name}\n");
    for &[a, b, c] in triangles {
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
    }
    let _ = writeln!(out, "endsolid {name}");
    std::fs::write(path, out).map_err(|e| format!("cannot write {}: {e}", path.display()))
}

/// Particle-steps of a LIGGGHTS log: the sum over its runs (each ending in
/// a `Loop time of T on P procs for N steps with M atoms` line) of the
/// atoms integrated over the run's steps. A run's thermo rows (`Step` and
/// `Atoms` columns, printed at its first and last step and every
/// `thermo` steps between) give the atoms as they change, by the
/// trapezoid rule; a pour's M is only its last count, and N × M would
/// count every grain from its first step. A run without rows that span its
/// N steps counts N × M.
pub fn log_particle_steps(log: &str) -> Option<f64> {
    let mut total = 0.0;
    let mut found = false;
    // The columns of the current thermo header, and the run's (step, atoms).
    let mut columns: Option<(usize, usize)> = None;
    let mut rows: Vec<(f64, f64)> = Vec::new();
    for line in log.lines() {
        let w: Vec<&str> = line.split_whitespace().collect();
        if line.trim().starts_with("Loop time of ") {
            let at = |key: &str| w.iter().position(|t| *t == key).and_then(|i| w.get(i + 1));
            if let (Some(n), Some(m)) = (at("for"), at("with"))
                && let (Ok(n), Ok(m)) = (n.parse::<f64>(), m.parse::<f64>())
            {
                let span = rows.first().zip(rows.last()).map(|(a, b)| b.0 - a.0);
                total += if span == Some(n) && n > 0.0 {
                    rows.windows(2)
                        .map(|p| (p[1].0 - p[0].0) * 0.5 * (p[0].1 + p[1].1))
                        .sum::<f64>()
                } else {
                    n * m
                };
                found = true;
            }
            columns = None;
            rows.clear();
            continue;
        }
        let step = w.iter().position(|t| *t == "Step");
        let atoms = w.iter().position(|t| *t == "Atoms");
        if let (Some(i), Some(j)) = (step, atoms) {
            columns = Some((i, j));
            rows.clear();
            continue;
        }
        if let Some((i, j)) = columns
            && let (Some(Ok(s)), Some(Ok(a))) = (
                w.get(i).map(|t| t.parse::<f64>()),
                w.get(j).map(|t| t.parse::<f64>()),
            )
        {
            rows.push((s, a));
        }
    }
    found.then_some(total)
}

/// One row of the discharge record: time since opening (s), grains below
/// the outlet, and, when printed, the translational kinetic energy (J) and
/// the grains above the outlet.
pub type FlowRow = (f64, f64, Option<f64>, Option<f64>);

/// `time count [ke [above]]` rows of LIGGGHTS' `fix print` (comment lines
/// skipped).
pub fn read_flow(path: &Path) -> Result<Vec<FlowRow>, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("LIGGGHTS wrote no flow file {}: {e}", path.display()))?;
    let mut out: Vec<FlowRow> = Vec::new();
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
                "{} line {}: expected `time count [ke [above]]`, got `{line}`",
                path.display(),
                n + 1
            ));
        }
        // `fix print` repeats the last sample at the end of a run: keep
        // strictly increasing times only.
        if out.last().is_none_or(|l| f[0] > l.0) {
            out.push((f[0], f[1], f.get(2).copied(), f.get(3).copied()));
        }
    }
    // A record without its opening row (`in.aor`: the first print is one
    // interval later): at the opening no grain has passed the stopper's
    // plane yet.
    if out.first().is_some_and(|f| f.0 > 0.0) {
        out.insert(0, (0.0, 0.0, None, None));
    }
    Ok(out)
}

/// The discharge record cut where repose's own loop
/// (`stages::SceneRun::discharge`, sampling every 1 ms) ends it once the
/// funnel is empty: at the first row with no grain above the outlet, or
/// with `stages.record_landing` at the first row the fall from the outlet
/// to the floor later. The templates check for an empty funnel every 25 ms
/// only, and run on past that row; the rest (the heap at rest) would lower
/// the record's mean kinetic energy. The grains above the outlet are the
/// row's own count where printed, else those filled less those below. A
/// record whose funnel never empties is kept whole (it ended blocked or at
/// its cap).
pub fn cut_record<'a>(rows: &'a [FlowRow], s: &SceneSettings, filled: usize) -> &'a [FlowRow] {
    let above = |r: &FlowRow| r.3.unwrap_or(filled as f64 - r.1);
    let Some(empty) = rows.iter().position(|r| above(r) <= 0.0) else {
        return rows;
    };
    let end = if s.stages.record_landing {
        let until = rows[empty].0 + s.landing_fall_s() - 1e-9;
        match rows[empty..].iter().position(|r| r.0 >= until) {
            Some(k) => empty + k,
            None => rows.len() - 1,
        }
    } else {
        empty
    };
    &rows[..=end]
}

/// Each measured response into the values, or its reason into the missing.
fn keep(p: &mut Parsed, measured: Vec<end_state::Measured>) {
    for (name, v) in measured {
        match v {
            Ok(v) => {
                p.values.insert(name.into(), v);
            }
            Err(e) => {
                p.missing.insert(name.into(), e);
            }
        }
    }
}

impl DumpOutput {
    /// The responses from the run's dumps, by the scene's own end-state
    /// measurement (`scene::end_state`), as for repose's solver. `log` is
    /// LIGGGHTS' log, read for the particle-steps it ran.
    pub fn measure(
        &self,
        dir: &Path,
        run: &SceneRun,
        wanted: &[String],
        log: Option<&Path>,
    ) -> Result<Parsed, String> {
        let s = &run.settings;
        let mut p = Parsed::default();
        // Porosity: the settled, closed funnel.
        let (pos, rad) = read_dump(&dir.join(&self.porosity_dump))?;
        let inserted = pos.len();
        // A fill over time that has not placed every grain by the opening
        // is not the scene (repose's own fails the same way).
        if s.fill.insertion_s > 0.0 && inserted < run.grains {
            return Err(format!(
                "fill: LIGGGHTS inserted only {inserted} of {} grains by the opening; the slab above the funnel is too crowded at this rate: raise fill.insertion_s or widen funnel.top_diameter_mm",
                run.grains
            ));
        }
        keep(&mut p, end_state::fill_responses(s, &pos, &rad).0);
        // A funnel still holding powder after the discharge blocked.
        let (hpos, hrad) = read_dump(&dir.join(&self.heap_dump))?;
        end_state::discharge_end(s, &hpos, &hrad, inserted)?;
        // The flow and NA-TKE from the 1 ms record, as repose's solver
        // measures its own.
        let grain_g = s.grain_mass() * 1e3;
        let flow = read_flow(&dir.join(&self.flow_file))?;
        let rows: Vec<end_state::DischargeSample> = cut_record(&flow, s, inserted)
            .iter()
            .map(|r| (r.0, r.1 * grain_g, r.2))
            .collect();
        let (mut measured, flow) = end_state::discharge_responses(&rows);
        measured.push((
            "discharge_time_s",
            flow.map(|f| f.discharge_time_s)
                .ok_or_else(|| "no grain left the funnel".to_string()),
        ));
        keep(&mut p, measured);
        // The angles of the heap.
        keep(&mut p, end_state::heap_responses(s, &hpos, &hrad).0);
        if let Some(log) = log
            && let Ok(text) = std::fs::read_to_string(log)
        {
            p.particle_steps = log_particle_steps(&text);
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
    fn log_particle_steps_sums_the_loops() {
        let log = "Loop time of 1.5 on 1 procs for 100 steps with 20 atoms\n\
                   junk\nLoop time of 2 on 1 procs for 50 steps with 40 atoms\n";
        assert_eq!(log_particle_steps(log), Some(4000.0));
        assert_eq!(log_particle_steps("nothing"), None);
    }

    /// A pour's run: its atoms rise from 0 to 30 over 100 steps, and the
    /// thermo rows give the integral (0·10 + 10·… by the trapezoid rule),
    /// not 100 × 30; a run whose rows do not span its steps counts N × M.
    #[test]
    fn log_particle_steps_integrates_the_atoms_of_a_pour() {
        let log = "    Step    Atoms         KinEng            CPU \n\
                   \x20      0        0              0              0 \n\
                   \x20     50       10      1.2e-05     0.1 \n\
                   \x20    100       30      1.5e-05     0.3 \n\
                   Loop time of 0.3 on 1 procs for 100 steps with 30 atoms\n\
                   \x20   Step    Atoms         KinEng            CPU \n\
                   \x20    100       30      1.5e-05     0 \n\
                   Loop time of 0.1 on 1 procs for 20 steps with 30 atoms\n";
        // 50·(0 + 10)/2 + 50·(10 + 30)/2 = 250 + 1000, then 20 × 30.
        assert_eq!(log_particle_steps(log), Some(1250.0 + 600.0));
    }

    #[test]
    fn the_cohesion_matrix_is_the_scaled_cohesion_in_force() {
        let mut base = SceneSettings::default();
        base.powder.grains = Some(100);
        base.powder.mass_g = None;
        base.powder.cohesion_reference_young_pa = Some(base.powder.young_pa * 5.0);
        base.particle_particle.cohesion_j_per_m3 = 5e4;
        let ctx = SceneContext {
            base,
            features: TemplateFeatures::default(),
        };
        let dir = tempfile::tempdir().unwrap();
        let run = ctx.prepare(&[], &[], dir.path()).unwrap();
        let c = &run.values["scene.c_matrix"];
        let first: f64 = c.split_whitespace().next().unwrap().parse().unwrap();
        let expect = run.settings.contact_pairs()[0].cohesion_j_per_m3;
        assert!((first / expect - 1.0).abs() < 1e-9, "{c}");
        assert!((expect / (5e4 * 0.2f64.powf(2.0 / 3.0)) - 1.0).abs() < 1e-12);
    }

    const PUBLISHED_TEXT: &str = include_str!("../../../templates/liggghts/in.aor-published");
    const AT_ONCE_TEXT: &str = include_str!("../../../templates/liggghts/in.aor");

    fn published_fast() -> SceneSettings {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/studies/scene-published-fast.toml"
        );
        SceneSettings::from_toml_file(Path::new(path)).unwrap()
    }

    /// The values of the words after `key` on the template's line that
    /// starts with `start`.
    fn after<'a>(text: &'a str, start: &str, key: &str, n: usize) -> Vec<&'a str> {
        let line = text
            .lines()
            .find(|l| l.trim_start().starts_with(start) && l.contains(key))
            .unwrap_or_else(|| panic!("no line `{start} … {key}`"));
        let w: Vec<&str> = line.split_whitespace().collect();
        let i = w.iter().position(|t| *t == key).unwrap();
        w[i + 1..i + 1 + n].to_vec()
    }

    #[test]
    fn the_templates_say_which_protocol_they_run() {
        let all = TemplateFeatures {
            stream: true,
            open_at: true,
            landing: true,
            rim: true,
        };
        assert_eq!(TemplateFeatures::of(PUBLISHED_TEXT).unwrap(), all);
        assert_eq!(
            TemplateFeatures::of(AT_ONCE_TEXT).unwrap(),
            TemplateFeatures::default()
        );
        // Every scene placeholder of both templates is one repose fills.
        for t in [PUBLISHED_TEXT, AT_ONCE_TEXT] {
            for p in super::super::template::placeholders(t).unwrap() {
                assert!(p == "seed_prime" || SCENE_KEYS.contains(&p.as_str()), "{p}");
            }
        }
    }

    #[test]
    fn a_template_refuses_the_protocol_it_does_not_run() {
        let s = published_fast();
        let at_once = TemplateFeatures::default();
        let published = TemplateFeatures::of(PUBLISHED_TEXT).unwrap();
        assert!(refusal(&s, published).is_ok());
        // The first template, step by step through the published settings.
        let mut t = s.clone();
        let r = refusal(&t, at_once).unwrap_err();
        assert_eq!(r.path, ["scene", "fill", "insertion_s"]);
        assert!(r.why.contains("at once") && r.fix.contains("in.aor-published"));
        t.fill.insertion_s = 0.0;
        t.stages.open_at_s = None;
        assert_eq!(
            refusal(&t, at_once).unwrap_err().path,
            ["scene", "stages", "record_landing"]
        );
        t.stages.record_landing = false;
        assert!(refusal(&t, at_once).is_ok());
        // ... and the published template, the first protocol.
        assert_eq!(refusal(&t, published).unwrap_err().path, ["scene", "fill"]);
        t.fill.insertion_s = 1.0;
        assert_eq!(
            refusal(&t, published).unwrap_err().path,
            ["scene", "stages"]
        );
        // Settings neither template runs.
        let mut u = s.clone();
        u.fill.insert_into = crate::scene::settings::InsertInto::Funnel;
        assert_eq!(
            refusal(&u, published).unwrap_err().path,
            ["scene", "fill", "insert_into"]
        );
        let mut u = s;
        u.powder.polydispersity = 0.1;
        assert_eq!(
            refusal(&u, published).unwrap_err().path,
            ["scene", "powder", "polydispersity"]
        );
    }

    /// The published scene's fast version at run 24 (L) filled into
    /// `in.aor-published`: every placeholder has its value, and the values
    /// are the scene's.
    #[test]
    fn the_published_template_is_filled_with_the_published_scene() {
        let base = published_fast();
        let ctx = SceneContext {
            base,
            features: TemplateFeatures::of(PUBLISHED_TEXT).unwrap(),
        };
        let dir = tempfile::tempdir().unwrap();
        let names = ["mu_s", "mu_r", "e"].map(String::from);
        let run = ctx
            .prepare(&names, &[0.1, 0.05, 0.051], dir.path())
            .unwrap();
        let s = &run.settings;
        let mut values = run.values.clone();
        values.insert("seed_prime".into(), seed_prime(7).to_string());
        let text = super::super::template::render(PUBLISHED_TEXT, &values).unwrap();
        assert!(!text.contains("{{"));
        let (dt, per_ms) = s.time_step();
        let num = |t: &str| t.parse::<f64>().unwrap();
        // 5 g of 690 µm grains, poured over 1 s: a batch every 1 ms.
        let n = s.grain_count();
        assert_eq!(n, 18923);
        let ins = |k: &str| num(after(&text, "nparticles", k, 1)[0]);
        assert_eq!(ins("nparticles"), n as f64);
        assert_eq!(ins("particlerate"), n as f64 / 1.0);
        assert_eq!(ins("insert_every"), per_ms as f64);
        assert!((ins("particlerate") * ins("insert_every") * dt - n as f64 / 1000.0).abs() < 1e-9);
        // The slab: the pour cloud's radius on the funnel top, 8 radii tall.
        let g = s.geometry();
        let r = s.grain_radius();
        let cloud = s.pour_cloud();
        let slab: Vec<f64> = after(&text, "region", "cylinder", 6)[3..]
            .iter()
            .map(|t| num(t))
            .collect();
        assert_eq!(slab[0], cloud.radius);
        assert_eq!(slab[1], g.z_cone_top);
        assert!((slab[2] - (g.z_cone_top + 8.0 * r)).abs() < 1e-15);
        assert!((cloud.radius - (0.020 - 1.5 * r)).abs() < 1e-15);
        // Opened at 1.3 s; the record goes on for the fall from 60 mm
        // (110.6 ms, 111 whole ms).
        let run_steps: Vec<u64> = text
            .lines()
            .filter_map(|l| l.trim().strip_prefix("run"))
            .filter_map(|l| l.split_whitespace().next()?.parse().ok())
            .collect();
        assert_eq!(run_steps[0], 1300 * per_ms);
        assert!(text.contains(&format!(
            "\"${{nin}} == 0 && {} > 0\" then \"run {} pre no post no\"",
            111 * per_ms,
            111 * per_ms
        )));
        assert_eq!(num(after(&text, "timestep", "timestep", 1)[0]), dt);
        assert_eq!(num(after(&text, "fix  pwall", "zplane", 1)[0]), 0.06);
        // The walls' materials: row 3 is the floor's own frictions (0.115
        // and 0.2, not the grains' 0.1 and 0.05), row 4 the dish wall's.
        let matrix = |k: &str| -> Vec<f64> {
            after(&text, "fix", k, 18)[2..]
                .iter()
                .map(|t| num(t))
                .collect()
        };
        let mu_s = matrix("coefficientFriction");
        let mu_r = matrix("coefficientRollingFriction");
        let e = matrix("coefficientRestitution");
        assert_eq!((mu_s[0], mu_r[0], e[0]), (0.1, 0.05, 0.051));
        assert_eq!((mu_s[2], mu_r[2], e[2]), (0.115, 0.2, 0.2));
        assert_eq!((mu_s[8], mu_r[8]), (0.115, 0.2));
        assert_eq!((mu_s[3], mu_r[3], e[3]), (0.115, 0.2, 0.2));
        assert_eq!(
            after(&text, "fix  m1", "peratomtype", 4),
            ["5200000", "200000000000", "67800000000", "67800000000"]
        );
        // Both meshes in the one wall fix, the dish's 128 facets around at
        // 25 mm, from the floor to the 5 mm rim.
        assert!(text.contains("mesh n_meshes 2 meshes funnel dish"));
        assert!(text.contains("file dish.stl type 4"));
        let stl = std::fs::read_to_string(dir.path().join(DISH_STL)).unwrap();
        assert_eq!(stl.matches("endfacet").count(), 256);
        for l in stl.lines().filter_map(|l| l.strip_prefix("vertex ")) {
            let v: Vec<f64> = l.split_whitespace().map(num).collect();
            assert!((v[0].hypot(v[1]) - 0.025).abs() < 1e-9, "{l}");
            assert!(v[2] == 0.0 || (v[2] - 0.005).abs() < 1e-12, "{l}");
        }
        assert!(dir.path().join(FUNNEL_STL).exists());
        assert_eq!(run.notes.len(), 1, "{:?}", run.notes);
    }

    /// The record is cut where repose's 1 ms loop ends: the first row with
    /// the funnel empty, plus the fall with `record_landing`.
    #[test]
    fn the_record_ends_where_repose_ends_it() {
        let mut s = published_fast();
        let fall = s.landing_fall_s();
        assert!((fall - 0.1106).abs() < 1e-4);
        // 10 grains leave one per ms from 1 ms; the run goes on to 300 ms.
        let rows: Vec<FlowRow> = (0..=300)
            .map(|k| {
                let out = (k as f64).min(10.0);
                (k as f64 * 1e-3, out, Some(1.0), Some(10.0 - out))
            })
            .collect();
        let cut = cut_record(&rows, &s, 10);
        assert_eq!(cut.len(), 10 + 111 + 1);
        assert!((cut.last().unwrap().0 - 0.121).abs() < 1e-12);
        s.stages.record_landing = false;
        assert_eq!(cut_record(&rows, &s, 10).len(), 11);
        // Without the above column, the grains filled less those below.
        let three: Vec<FlowRow> = rows.iter().map(|r| (r.0, r.1, r.2, None)).collect();
        assert_eq!(cut_record(&three, &s, 10).len(), 11);
        // Never empty (blocked): kept whole.
        assert_eq!(cut_record(&three, &s, 11).len(), 301);
    }
}
