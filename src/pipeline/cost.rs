//! A campaign's cost before it runs, and beside what it measured as it
//! runs: the simulator's expected particle-steps for every point (for the
//! DEM, `scene::cost`), scaled by what the store's finished runs measured,
//! turned into CPU-hours and wall time on this machine at the rate the
//! finished runs ran.

use crate::sim::{Simulator, Status};
use crate::store::RunRecord;
use crate::study::Study;

use super::Point;

/// Particle-steps a second on one core before any run is measured: the
/// 5 g reference ran at 6.5e6 alone on a core of the development machine,
/// 4-6e6 beside another run.
pub const PRIOR_RATE: f64 = 6.0e6;

/// The estimate for a campaign.
#[derive(Clone, Debug, PartialEq)]
pub struct CampaignCost {
    /// Points still to run, and their expected particle-steps.
    pub pending_runs: usize,
    pub pending_particle_steps: f64,
    /// Finished runs: measured particle-steps, and what the uncalibrated
    /// prior expected for the same runs.
    pub done_runs: usize,
    pub done_particle_steps: f64,
    pub done_prior: f64,
    /// Measured over prior (1 before any run).
    pub scale: f64,
    /// Particle-steps per second of one run (measured median, or the prior).
    pub rate: f64,
    /// Runs at once and threads per run.
    pub workers: usize,
    pub threads_per_run: usize,
    pub pending_cpu_h: f64,
    pub pending_wall_s: f64,
    /// Wall time of the longest run to go, s.
    pub longest_pending_s: f64,
}

/// The cost of `points` with `records` stored; `None` when the simulator
/// cannot say what a run costs.
pub fn estimate(
    study: &Study,
    sim: &dyn Simulator,
    points: &[Point],
    records: &[Option<RunRecord>],
) -> Option<CampaignCost> {
    let requests = super::PointRequests::new(study);
    let work = std::path::PathBuf::new();
    let prior = |i: usize| sim.expected_particle_steps(&requests.request(i, &points[i], &work));
    prior(0)?;
    let mut ratios = Vec::new();
    let mut rates = Vec::new();
    let (mut done_runs, mut done_ps, mut done_prior) = (0, 0.0, 0.0);
    let mut pending = Vec::new();
    for (i, rec) in records.iter().enumerate() {
        match rec {
            Some(r) if r.result.status == Status::Done => {
                if let (Some(ps), Some(p)) = (r.result.particle_steps, prior(i)) {
                    done_runs += 1;
                    done_ps += ps;
                    done_prior += p;
                    ratios.push(ps / p);
                    if r.result.wall_s > 0.0 {
                        rates.push(ps / r.result.wall_s);
                    }
                }
            }
            Some(_) => {}
            None => pending.push(i),
        }
    }
    let scale = median(&mut ratios).unwrap_or(1.0);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads_per_run = sim.threads_per_run().unwrap_or(cores).max(1);
    let workers = if sim.parallel_runs() {
        rayon::current_num_threads().max(1)
    } else {
        1
    };
    // A run on every core gains far less than the cores (the solver scales
    // poorly within one small run): the prior takes the square root.
    let rate = median(&mut rates).unwrap_or(PRIOR_RATE * (threads_per_run as f64).sqrt());
    let pending_each: Vec<f64> = pending
        .iter()
        .filter_map(|&i| prior(i))
        .map(|p| p * scale)
        .collect();
    let pending_ps: f64 = pending_each.iter().sum();
    let pending_s: Vec<f64> = pending_each.iter().map(|p| p / rate).collect();
    let longest_pending_s = pending_s.iter().fold(0.0_f64, |a, &b| a.max(b));
    let run_s = pending_ps / rate;
    Some(CampaignCost {
        pending_runs: pending.len(),
        pending_particle_steps: pending_ps,
        done_runs,
        done_particle_steps: done_ps,
        done_prior,
        scale,
        rate,
        workers,
        threads_per_run,
        pending_cpu_h: run_s * threads_per_run as f64 / 3600.0,
        pending_wall_s: makespan(&pending_s, workers),
        longest_pending_s,
    })
}

/// When the last of runs taking `run_s` (in queue order) ends, with
/// `workers` of them at a time, each worker taking the next run in the
/// queue when its own ends, as the simulate stage's workers do. Three equal
/// runs on two workers take two runs' time, not one and a half.
fn makespan(run_s: &[f64], workers: usize) -> f64 {
    let mut free = vec![0.0_f64; workers.max(1)];
    for &s in run_s {
        let first = free
            .iter_mut()
            .min_by(|a, b| a.total_cmp(b))
            .expect("at least one worker");
        *first += s;
    }
    free.into_iter().fold(0.0, f64::max)
}

fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

/// "3 h 20 min", "14 min", "40 s".
pub fn duration(s: f64) -> String {
    if s >= 3600.0 {
        format!(
            "{} h {:02} min",
            (s / 3600.0) as u64,
            ((s % 3600.0) / 60.0) as u64
        )
    } else if s >= 60.0 {
        format!("{:.0} min", s / 60.0)
    } else {
        format!("{s:.0} s")
    }
}

/// How much longer than expected a Slurm task may run before it is killed.
pub const TIME_MARGIN: f64 = 3.0;

/// A Slurm time limit (`D-HH:MM:SS`, at least 10 minutes) for a task that
/// tries `attempts` times a run expected to take `run_s`.
pub fn slurm_time_limit(run_s: f64, attempts: u32) -> String {
    let s = (run_s * TIME_MARGIN * attempts.max(1) as f64)
        .max(600.0)
        .ceil() as u64;
    let (d, h, m, sec) = (s / 86400, (s % 86400) / 3600, (s % 3600) / 60, s % 60);
    if d > 0 {
        format!("{d}-{h:02}:{m:02}:{sec:02}")
    } else {
        format!("{h:02}:{m:02}:{sec:02}")
    }
}

impl CampaignCost {
    /// The lines `check` and `status` print.
    pub fn lines(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.done_runs > 0 {
            out.push(format!(
                "measured: {} runs, {:.3e} particle-steps (the prior expected {:.3e}, {:+.0} %), {:.2e} particle-steps/s a run",
                self.done_runs,
                self.done_particle_steps,
                self.done_prior,
                100.0 * (self.done_particle_steps / self.done_prior - 1.0),
                self.rate
            ));
        }
        if self.pending_runs > 0 {
            out.push(format!(
                "estimated cost of the {} runs to go: {:.3e} particle-steps, {:.2} CPU-hours, about {} on this machine ({} run(s) at a time, {} thread(s) each){}",
                self.pending_runs,
                self.pending_particle_steps,
                self.pending_cpu_h,
                duration(self.pending_wall_s),
                self.workers,
                self.threads_per_run,
                if self.done_runs == 0 {
                    "; from the scene's cost model, not yet calibrated by finished runs"
                } else {
                    "; calibrated by the finished runs"
                }
            ));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_wall_time_is_when_the_last_worker_ends() {
        use super::makespan;
        assert_eq!(makespan(&[10.0; 3], 2), 20.0);
        assert_eq!(makespan(&[10.0; 10], 2), 50.0);
        assert_eq!(makespan(&[10.0; 3], 1), 30.0);
        assert_eq!(makespan(&[], 2), 0.0);
        // Queue order: a long run started first overlaps the short ones,
        // started last it runs alone after them.
        assert_eq!(makespan(&[30.0, 1.0, 1.0, 1.0], 2), 30.0);
        assert_eq!(makespan(&[1.0, 1.0, 1.0, 30.0], 2), 31.0);
        assert_eq!(makespan(&[30.0, 1.0, 1.0], 4), 30.0);
    }

    #[test]
    fn slurm_limits_carry_the_margin_and_a_floor() {
        assert_eq!(super::slurm_time_limit(100.0, 1), "00:10:00");
        assert_eq!(super::slurm_time_limit(700.0, 2), "01:10:00");
        assert_eq!(super::slurm_time_limit(40_000.0, 1), "1-09:20:00");
    }
}
