//! `repose sim SCENE.toml`: run one DEM simulation described by a set-up
//! file (see `repose::dem::setup`) with a progress bar.

use crate::dem::frames::FrameSeries;
use crate::dem::setup::{Event, Setup};
use crate::dem::vtp::Compression;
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
    /// Write a ParaView time series: the particles every N ms of simulated
    /// time (and at the end) as VTK XML `.vtp` files with a `series.pvd`
    /// collection, the walls whenever they change.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub frames_every_ms: Option<u64>,
    /// The series' folder (default: `frames` beside the set-up file).
    #[arg(long, value_name = "DIR", requires = "frames_every_ms")]
    pub frames_dir: Option<PathBuf>,
    /// Deflate the frames' arrays (zlib, as VTK's vtkZLibDataCompressor).
    #[arg(long, requires = "frames_every_ms")]
    pub frames_zlib: bool,
}

/// The time series `repose sim` was asked for.
struct FramesAsked {
    every_ms: u64,
    dir: PathBuf,
    compression: Compression,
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
    let frames = args.frames_every_ms.map(|every_ms| FramesAsked {
        every_ms,
        dir: args
            .frames_dir
            .clone()
            .unwrap_or_else(|| base.join(crate::scene::settings::FRAMES_DIR)),
        compression: if args.frames_zlib {
            Compression::Zlib
        } else {
            Compression::None
        },
    });
    pool.install(|| simulate(&setup, &args.scene, &base, args.quiet, frames.as_ref()))
}

fn simulate(
    setup: &Setup,
    file: &std::path::Path,
    base: &std::path::Path,
    quiet: bool,
    frames: Option<&FramesAsked>,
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
    // The step of the k-th frame of the time series: the step nearest
    // k·N ms, so the frames keep to the millisecond grid whatever dt.
    let frame_step = |k: u64| -> Option<u64> {
        frames.map(|f| (k as f64 * f.every_ms as f64 * 1e-3 / dt).round() as u64)
    };
    let mut frames_taken = 0u64;
    let mut series = match frames {
        Some(f) => Some(
            FrameSeries::create(&f.dir, f.compression, 0.1)
                .with_context(|| format!("creating {}", f.dir.display()))?,
        ),
        None => None,
    };
    // The step of the last frame, so the end state is not taken twice.
    let mut framed_at: Option<u64> = None;
    let mut take = |sim: &crate::dem::Simulation, done: u64| -> anyhow::Result<()> {
        if let Some(s) = &mut series
            && framed_at != Some(done)
        {
            framed_at = Some(done);
            s.write(sim)
                .with_context(|| format!("frame at {:.4} s", sim.time()))?;
        }
        Ok(())
    };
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
        while frame_step(frames_taken).is_some_and(|k| k <= done) {
            take(&sim, done)?;
            frames_taken += 1;
        }
        // Step to the next event, frame or 1000 steps, whichever is first.
        let mut n = (total - done).min(1000);
        if let Some(every) = vtk_every {
            n = n.min(every - done % every);
        }
        if let Some(k) = frame_step(frames_taken) {
            n = n.min(k - done);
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
    // The end state (once).
    take(&sim, done)?;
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
