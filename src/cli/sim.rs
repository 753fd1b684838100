//! `repose sim SCENE.toml`: run one DEM simulation described by a set-up
//! file (see `repose::dem::setup`) with a progress bar.

use crate::dem::setup::{Event, Setup};
use anyhow::Context;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
pub struct SimArgs {
    /// The set-up file (TOML).
    pub scene: PathBuf,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

pub fn run(args: SimArgs) -> anyhow::Result<()> {
    let setup = Setup::load(&args.scene)?;
    let base = args
        .scene
        .parent()
        .map(|p| p.to_path_buf())
        .unwrap_or_default();
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(t) = args.threads {
        builder = builder.num_threads(t);
    }
    let pool = builder.build().context("building the thread pool")?;
    pool.install(|| simulate(&setup, &args.scene, &base, args.quiet))
}

fn simulate(
    setup: &Setup,
    file: &std::path::Path,
    base: &std::path::Path,
    quiet: bool,
) -> anyhow::Result<()> {
    let prep = setup
        .build(base)
        .with_context(|| format!("{}", file.display()))?;
    let mut sim = prep.sim;
    let mut events = prep.events.into_iter().peekable();
    let dt = sim.dt();
    let duration = setup.simulation.duration;
    let total = (duration / dt).ceil() as u64;
    let out = &setup.output;
    if let Some(d) = &out.dir {
        std::fs::create_dir_all(base.join(d))
            .with_context(|| format!("creating {}", d.display()))?;
    }
    let vtk_every = out.vtk_every.map(|t| ((t / dt).round() as u64).max(1));
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(total)
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:40} {pos}/{len} steps  {msg}  [{elapsed_precise} < {eta_precise}]",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let t0 = Instant::now();
    let mut frame = 0usize;
    let write_frame = |sim: &crate::dem::Simulation, frame: usize| -> anyhow::Result<()> {
        if let Some(d) = &out.dir {
            let dir = base.join(d);
            sim.write_vtk_particles(&dir.join(format!("particles_{frame:05}.vtk")))?;
            sim.write_vtk_walls(&dir.join(format!("walls_{frame:05}.vtk")), 0.1)?;
        }
        Ok(())
    };
    // Event notes go above the bar, or to stderr when it is hidden.
    let say = |msg: String| {
        if quiet {
            crate::say_err!("{msg}");
        } else {
            bar.println(msg);
        }
    };
    let mut done = 0u64;
    while done < total {
        // Events due now.
        while let Some((t, _)) = events.peek() {
            if *t > sim.time() + 0.5 * dt {
                break;
            }
            let Some((t, ev)) = events.next() else { break };
            match ev {
                Event::Insert(ins) => {
                    let r = sim
                        .insert(&ins)
                        .with_context(|| format!("insertion at t = {t} s"))?;
                    say(format!(
                        "t = {t:.4} s: inserted {} particles ({:.4e} kg)",
                        r.inserted, r.mass
                    ));
                }
                Event::DisableWall(id) => {
                    sim.set_wall_enabled(id, false);
                    say(format!("t = {t:.4} s: wall {} removed", id.0));
                }
            }
        }
        if let Some(every) = vtk_every
            && done.is_multiple_of(every)
        {
            write_frame(&sim, frame)?;
            frame += 1;
        }
        // Step to the next event, frame or 1000 steps, whichever is first.
        let mut n = (total - done).min(1000);
        if let Some(every) = vtk_every {
            n = n.min(every - done % every);
        }
        if let Some((t, _)) = events.peek() {
            let k = ((t - sim.time()) / dt).round().max(1.0) as u64;
            n = n.min(k);
        }
        sim.step(n)?;
        done += n;
        if let Some(z) = out.remove_below {
            sim.remove_particles(|p| p.position.z < z);
        }
        bar.set_position(done);
        bar.set_message(format!(
            "t {:.4} s  n {}  KE {:.3e} J",
            sim.time(),
            sim.len(),
            sim.kinetic_energy().total()
        ));
    }
    if vtk_every.is_some() {
        write_frame(&sim, frame)?;
    }
    bar.finish_and_clear();
    let secs = t0.elapsed().as_secs_f64();
    crate::say!(
        "simulated {:.4} s in {} steps ({}) with {} particles: {:.2} s wall, {:.3e} particle-steps/s; kinetic energy {:.4e} J, max overlap {:.4} R",
        sim.time(),
        sim.steps(),
        sim.model(),
        sim.len(),
        secs,
        sim.particle_steps() as f64 / secs,
        sim.kinetic_energy().total(),
        sim.max_overlap_ratio()
    );
    Ok(())
}
