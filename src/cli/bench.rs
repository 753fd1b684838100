//! `repose bench`: time the DEM solver on the scenes of `benches/liggghts`
//! (heap of 2000 spheres, Hertz–Mindlin + EPSD2, and + SJKR; 1 and 2
//! threads) and a settled 20 000-sphere bed, or (`--scene funnel`) whole
//! angle-of-repose runs of the embedded scene presets at the published
//! centre point, with their end states; print a table or JSON.

use crate::dem::bench::{bed_scene, heap_scene};
use crate::scene::SceneSettings;
use crate::scene::bench::{FunnelTiming, same_end_state, time_funnel};
use crate::scene::settings::FunnelWalls;
use anyhow::Context;
use std::time::Instant;

#[derive(clap::Args)]
pub struct BenchArgs {
    /// Print the results as a JSON list instead of a table.
    #[arg(long)]
    pub json: bool,
    /// Thread counts to run (repeatable); default 1 and 2.
    #[arg(long = "threads")]
    pub threads: Vec<usize>,
    /// Steps per heap run (the LIGGGHTS scripts use 50 000).
    #[arg(long, default_value_t = 50_000)]
    pub steps: u64,
    /// Steps timed on the settled bed.
    #[arg(long, default_value_t = 2_000)]
    pub bed_steps: u64,
    /// Particles in the bed.
    #[arg(long, default_value_t = 20_000)]
    pub bed_particles: usize,
    /// Skip the bed.
    #[arg(long)]
    pub no_bed: bool,
    /// Steps per call of the stepper in the heap and bed scenes (default:
    /// all in one call). The funnel scenes call it every millisecond of
    /// simulated time; the touching counts are sampled at each call's end.
    #[arg(long)]
    pub call_steps: Option<u64>,
    /// Only these scenes: heap_hm, heap_sjkr, bed (the default is these
    /// three), and the whole angle-of-repose run of a scene preset at the
    /// published centre point: funnel_quick (quickstart-scene.toml),
    /// funnel_5g_fast (scene-5g-fast.toml), funnel_5g (scene-5g.toml, about
    /// 10 minutes on one core); `funnel` is funnel_quick and funnel_5g_fast.
    /// A `_mesh` scene (funnel_quick_mesh, funnel_5g_fast_mesh) builds the
    /// same funnel from the triangle mesh LIGGGHTS gets (`walls = "mesh"`).
    #[arg(long = "scene")]
    pub scenes: Vec<String>,
}

#[derive(serde::Serialize)]
struct Row {
    scene: String,
    model: String,
    threads: usize,
    particles: usize,
    steps: u64,
    seconds: f64,
    particle_steps_per_s: f64,
    bytes_per_particle: f64,
    contacts_per_particle: f64,
    neighbor_pairs_per_particle: f64,
    /// The contact tests a particle-step made over the timed steps (the
    /// funnel scenes report the same).
    per_particle_step: crate::dem::ContactWorkRates,
}

fn timed(
    scene: &str,
    threads: usize,
    steps: u64,
    call_steps: Option<u64>,
    build: &(dyn Fn() -> anyhow::Result<crate::dem::Simulation> + Sync),
) -> anyhow::Result<Row> {
    let call_steps = call_steps.unwrap_or(steps);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("building the thread pool")?;
    pool.install(|| {
        let mut sim = build()?;
        let ps0 = sim.particle_steps();
        let work0 = sim.contact_work();
        let t0 = Instant::now();
        // Stepped in calls of `call_steps` (the funnel scene calls the
        // stepper every millisecond); the touching counts are sampled at
        // the end of each call.
        let mut left = steps;
        while left > 0 {
            let k = call_steps.clamp(1, left);
            sim.step(k)?;
            left -= k;
        }
        let secs = t0.elapsed().as_secs_f64();
        let ps = (sim.particle_steps() - ps0) as f64;
        let n = sim.len().max(1) as f64;
        Ok(Row {
            scene: scene.to_string(),
            model: sim.model().to_string(),
            threads,
            particles: sim.len(),
            steps,
            seconds: secs,
            particle_steps_per_s: ps / secs,
            bytes_per_particle: sim.memory_bytes() as f64 / n,
            contacts_per_particle: 2.0 * sim.contact_count() as f64 / n,
            neighbor_pairs_per_particle: sim.neighbor_pairs() as f64 / n,
            per_particle_step: sim.contact_work().since(&work0).per_particle_step(),
        })
    })
}

/// The funnel scenes, by bench name: the embedded preset each runs.
/// A funnel scene of the bench: its name, the embedded preset it runs and
/// how the funnel's walls are built.
#[derive(Clone, Copy)]
struct FunnelScene {
    name: &'static str,
    preset: &'static str,
    walls: FunnelWalls,
}

const fn funnel(name: &'static str, preset: &'static str, walls: FunnelWalls) -> FunnelScene {
    FunnelScene {
        name,
        preset,
        walls,
    }
}

const FUNNEL_SCENES: [FunnelScene; 5] = [
    funnel(
        "funnel_quick",
        "quickstart-scene.toml",
        FunnelWalls::Primitive,
    ),
    funnel(
        "funnel_quick_mesh",
        "quickstart-scene.toml",
        FunnelWalls::Mesh,
    ),
    funnel(
        "funnel_5g_fast",
        "scene-5g-fast.toml",
        FunnelWalls::Primitive,
    ),
    funnel(
        "funnel_5g_fast_mesh",
        "scene-5g-fast.toml",
        FunnelWalls::Mesh,
    ),
    funnel("funnel_5g", "scene-5g.toml", FunnelWalls::Primitive),
];
const SOLVER_SCENES: [&str; 3] = ["heap_hm", "heap_sjkr", "bed"];

pub fn run(args: BenchArgs) -> anyhow::Result<()> {
    let threads = if args.threads.is_empty() {
        vec![1, 2]
    } else {
        args.threads.clone()
    };
    if let Some(&t) = threads
        .iter()
        .find(|&&t| t == 0 || t > crate::sim::dem::MAX_THREADS)
    {
        anyhow::bail!(
            "--threads {t}: a thread count is 1 to {}",
            crate::sim::dem::MAX_THREADS
        );
    }
    let mut scenes = Vec::new();
    for s in &args.scenes {
        match s.as_str() {
            "funnel" => scenes.extend(["funnel_quick", "funnel_5g_fast"].map(String::from)),
            s if SOLVER_SCENES.contains(&s) || FUNNEL_SCENES.iter().any(|f| f.name == s) => {
                scenes.push(s.to_string())
            }
            other => anyhow::bail!(
                "--scene {other}: unknown bench scene; the scenes are {}, {} and funnel",
                SOLVER_SCENES.join(", "),
                FUNNEL_SCENES.map(|f| f.name).join(", ")
            ),
        }
    }
    let funnels: Vec<FunnelScene> = FUNNEL_SCENES
        .into_iter()
        .filter(|f| scenes.iter().any(|s| s == f.name))
        .collect();
    if !funnels.is_empty() {
        if scenes.iter().any(|s| SOLVER_SCENES.contains(&s.as_str())) {
            anyhow::bail!(
                "--scene: the solver scenes ({}) and the funnel scenes time different things and print different tables; run them in two commands",
                SOLVER_SCENES.join(", ")
            );
        }
        return run_funnels(&funnels, &threads, args.json);
    }
    let want = |s: &str| scenes.is_empty() || scenes.iter().any(|x| x == s);
    let mut rows = Vec::new();
    for &t in &threads {
        if want("heap_hm") {
            rows.push(timed("heap_hm", t, args.steps, args.call_steps, &|| {
                Ok(heap_scene(false, 49979687)?)
            })?);
        }
        if want("heap_sjkr") {
            rows.push(timed("heap_sjkr", t, args.steps, args.call_steps, &|| {
                Ok(heap_scene(true, 49979687)?)
            })?);
        }
        if !args.no_bed && want("bed") {
            let n = args.bed_particles;
            rows.push(timed("bed", t, args.bed_steps, args.call_steps, &|| {
                Ok(bed_scene(n, 2000, 7)?)
            })?);
        }
        if !args.json {
            for r in rows.iter().filter(|r| r.threads == t) {
                crate::say_err!(
                    "done: {} threads {} ({:.2} s)",
                    r.scene,
                    r.threads,
                    r.seconds
                );
            }
        }
    }
    if args.json {
        crate::say!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        crate::say!(
            "{:<10} {:<22} {:>7} {:>9} {:>7} {:>9} {:>14} {:>9} {:>9} {:>9}",
            "scene",
            "model",
            "threads",
            "particles",
            "steps",
            "seconds",
            "p-steps/s",
            "B/part",
            "cont/p",
            "pairs/ps"
        );
        // cont/p: contacts per particle at the end; pairs/ps: near-list
        // pairs per particle-step over the timed steps.
        for r in &rows {
            crate::say!(
                "{:<10} {:<22} {:>7} {:>9} {:>7} {:>9.3} {:>14.4e} {:>9.0} {:>9.2} {:>9.2}",
                r.scene,
                r.model,
                r.threads,
                r.particles,
                r.steps,
                r.seconds,
                r.particle_steps_per_s,
                r.bytes_per_particle,
                r.contacts_per_particle,
                r.per_particle_step.pairs
            );
        }
        for r in &rows {
            crate::say!(
                "{} {}: {}",
                r.scene,
                r.threads,
                work_line(&r.per_particle_step)
            );
        }
    }
    Ok(())
}

/// Time each funnel scene at each thread count (seed 1) and print the runs
/// with their end states, and whether the thread count changed the end
/// state (it must not: the trajectory is the same for any thread count).
fn run_funnels(funnels: &[FunnelScene], threads: &[usize], json: bool) -> anyhow::Result<()> {
    let dir = crate::study::embedded::materialise()
        .context("writing the embedded scene presets to the temporary folder")?;
    let mut out = Vec::new();
    for scene in funnels {
        let (name, preset) = (scene.name, scene.preset);
        let mut settings = SceneSettings::from_toml_file(&dir.join(preset))
            .map_err(|e| anyhow::anyhow!("{preset}: {e}"))?;
        settings.funnel.walls = scene.walls;
        let mut runs: Vec<FunnelTiming> = Vec::new();
        for &t in threads {
            let r = time_funnel(&settings, t, 1).with_context(|| format!("{name}, {t} threads"))?;
            crate::say_err!(
                "done: {name} threads {t} ({:.1} s, {:.3e} particle-steps/s)",
                r.seconds,
                r.particle_steps_per_s
            );
            runs.push(r);
        }
        let same = runs.windows(2).all(|w| same_end_state(&w[0], &w[1]));
        out.push(serde_json::json!({
            "scene": name,
            "preset": preset,
            "runs": runs,
            "same_end_state_for_every_thread_count": same,
        }));
        if !json {
            print_funnel(scene, &runs, same);
        }
    }
    if json {
        crate::say!("{}", serde_json::to_string_pretty(&out)?);
    }
    Ok(())
}

fn print_funnel(scene: &FunnelScene, runs: &[FunnelTiming], same: bool) {
    let one = runs.iter().find(|r| r.threads == 1).map(|r| r.seconds);
    let walls = match scene.walls {
        FunnelWalls::Mesh => ", funnel as a triangle mesh",
        FunnelWalls::Primitive => "",
    };
    crate::say!(
        "{} ({}{walls}, centre point, seed 1)",
        scene.name,
        scene.preset
    );
    crate::say!(
        "{:>7} {:>7} {:>11} {:>9} {:>12} {:>7}  {:<36} end state",
        "threads",
        "grains",
        "p-steps",
        "seconds",
        "p-steps/s",
        "speedup",
        "stages (s)"
    );
    for r in runs {
        let stages: Vec<String> = r
            .stage_seconds
            .iter()
            .map(|(s, t)| format!("{s} {t:.1}"))
            .collect();
        let end: Vec<String> = ["aor_deg", "aor_cone_deg", "porosity_pct", "mdot_g_per_25ms"]
            .iter()
            .filter_map(|k| r.end_state.get(*k).map(|v| format!("{k} {v:.3}")))
            .collect();
        let speedup = one.map_or("–".to_string(), |s| format!("{:.2}", s / r.seconds));
        crate::say!(
            "{:>7} {:>7} {:>11.4e} {:>9.1} {:>12.4e} {:>7}  {:<36} {}{}",
            r.threads,
            r.grains,
            r.particle_steps as f64,
            r.seconds,
            r.particle_steps_per_s,
            speedup,
            stages.join(", "),
            end.join(", "),
            r.blocked
                .as_ref()
                .map_or(String::new(), |b| format!(" (blocked: {b})"))
        );
    }
    if let Some(r) = runs.first() {
        crate::say!("{}", work_line(&r.per_particle_step));
        for s in &r.stage_work {
            crate::say!(
                "  {:<9} {:.3e} particle-steps at {:.3e}/s; {}",
                s.stage,
                s.particle_steps as f64,
                s.particle_steps_per_s,
                work_line(&s.per_particle_step)
            );
        }
    }
    crate::say!(
        "same end state, bit for bit, at every thread count: {}",
        if same { "yes" } else { "NO" }
    );
}

/// One line on the contact work per particle-step.
fn work_line(w: &crate::dem::ContactWorkRates) -> String {
    format!(
        "per particle-step: {:.2} neighbour pairs, {:.2} in the near lists (evaluated), {:.2} touching; {:.2} wall candidates, {:.2} touching; {:.1} % of steps filtered the near lists, {:.2} % rebuilt them (touching counts sampled at the end of stepper calls, at least 64 steps apart)",
        w.pairs,
        w.near_pairs,
        w.touching_pairs,
        w.wall_candidates,
        w.touching_walls,
        100.0 * w.filter_share,
        100.0 * w.rebuild_share
    )
}
