//! `repose bench`: time the DEM solver on the scenes of `benches/liggghts`
//! (heap of 2000 spheres, Hertz–Mindlin + EPSD2, and + SJKR; 1 and 2
//! threads) and a settled 20 000-sphere bed; print a table or JSON.

use crate::dem::bench::{bed_scene, heap_scene};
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
    /// Only these scenes (heap_hm, heap_sjkr, bed); default all.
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
}

fn timed(
    scene: &str,
    threads: usize,
    steps: u64,
    build: &(dyn Fn() -> anyhow::Result<crate::dem::Simulation> + Sync),
) -> anyhow::Result<Row> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .context("building the thread pool")?;
    pool.install(|| {
        let mut sim = build()?;
        let ps0 = sim.particle_steps();
        let t0 = Instant::now();
        sim.step(steps)?;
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
        })
    })
}

pub fn run(args: BenchArgs) -> anyhow::Result<()> {
    let threads = if args.threads.is_empty() {
        vec![1, 2]
    } else {
        args.threads.clone()
    };
    let want = |s: &str| args.scenes.is_empty() || args.scenes.iter().any(|x| x == s);
    let mut rows = Vec::new();
    for &t in &threads {
        if want("heap_hm") {
            rows.push(timed("heap_hm", t, args.steps, &|| {
                Ok(heap_scene(false, 49979687)?)
            })?);
        }
        if want("heap_sjkr") {
            rows.push(timed("heap_sjkr", t, args.steps, &|| {
                Ok(heap_scene(true, 49979687)?)
            })?);
        }
        if !args.no_bed && want("bed") {
            let n = args.bed_particles;
            rows.push(timed("bed", t, args.bed_steps, &|| {
                Ok(bed_scene(n, 2000, 7)?)
            })?);
        }
        if !args.json {
            for r in rows.iter().filter(|r| r.threads == t) {
                eprintln!(
                    "done: {} threads {} ({:.2} s)",
                    r.scene, r.threads, r.seconds
                );
            }
        }
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
    } else {
        println!(
            "{:<10} {:<22} {:>7} {:>9} {:>7} {:>9} {:>14} {:>9} {:>9}",
            "scene",
            "model",
            "threads",
            "particles",
            "steps",
            "seconds",
            "p-steps/s",
            "B/part",
            "cont/p"
        );
        for r in &rows {
            println!(
                "{:<10} {:<22} {:>7} {:>9} {:>7} {:>9.3} {:>14.4e} {:>9.0} {:>9.2}",
                r.scene,
                r.model,
                r.threads,
                r.particles,
                r.steps,
                r.seconds,
                r.particle_steps_per_s,
                r.bytes_per_particle,
                r.contacts_per_particle
            );
        }
    }
    Ok(())
}
