//! Timing of the samplers on the published designs' configurations, for
//! `repose bench design`: the published D-optimal sizes (5 factors × 3
//! levels, 40 runs, 21 terms; 6 × 3, 53 runs, 729 candidates, 28 terms) with
//! default starts, and the Latin hypercubes compared with scipy.

use super::{SamplerSpec, generate, report};
use crate::factor::Factor;
use crate::fit::terms::full_quadratic;
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// One timed case.
#[derive(Clone, Debug, Serialize)]
pub struct BenchLine {
    pub case: String,
    /// Wall time of `generate`, seconds.
    pub seconds: f64,
    /// What the sampler optimised: log det(X'X) (natural log, coded) for
    /// D-optimal, the squared centred L2 discrepancy for LHS.
    pub criterion: String,
    pub value: f64,
    pub threads: usize,
    /// CPU time of the whole process over the case (all threads), where the
    /// system reports it (Linux); wall time on a shared machine depends on
    /// the other load, CPU time much less.
    pub cpu_seconds: Option<f64>,
}

/// CPU time (user + system, all threads) of this process so far, from
/// `/proc/self/stat` (Linux; fields 14 and 15 in clock ticks of 1/100 s,
/// the fixed USER_HZ of the proc interface). `None` elsewhere.
pub fn process_cpu_seconds() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/self/stat").ok()?;
    // The command name (field 2) is in parentheses and may hold spaces.
    let rest = &text[text.rfind(')')? + 2..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = fields.get(11)?.parse().ok()?;
    let stime: f64 = fields.get(12)?.parse().ok()?;
    Some((utime + stime) / 100.0)
}

/// Run every case once with `seed`.
pub fn bench_design(seed: u64) -> Vec<BenchLine> {
    let threads = rayon::current_num_threads();
    let mut out = Vec::new();
    for (k, n) in [(5usize, 40usize), (6, 53)] {
        let factors: Vec<Factor> = (0..k)
            .map(|i| Factor::new(&format!("x{i}"), -1.0, 1.0))
            .collect();
        let terms = full_quadratic(k);
        let spec = SamplerSpec::DOptimal {
            n,
            starts: None,
            candidates: None,
            keep: None,
            center_points: None,
            exclude: None,
        };
        let (c0, t0) = (process_cpu_seconds(), Instant::now());
        let result = generate(&spec, &factors, &terms, seed, Path::new("."));
        let seconds = t0.elapsed().as_secs_f64();
        let cpu_seconds = process_cpu_seconds().zip(c0).map(|(b, a)| b - a);
        if let Ok(d) = result {
            out.push(BenchLine {
                case: format!(
                    "d_optimal {k} factors x 3 levels ({} candidates), {n} runs, {} terms, 100 starts",
                    3usize.pow(k as u32),
                    terms.len()
                ),
                seconds,
                criterion: "log det(X'X)".into(),
                value: report(&d.coded, &terms).log_det_xtx.unwrap_or(f64::NEG_INFINITY),
                threads,
                cpu_seconds,
            });
        }
    }
    for (n, d) in [(20usize, 3usize), (40, 5), (53, 6)] {
        let factors: Vec<Factor> = (0..d)
            .map(|i| Factor::new(&format!("x{i}"), 0.0, 1.0))
            .collect();
        let spec = SamplerSpec::LatinHypercube {
            n,
            criterion: None,
            iterations: None,
            starts: None,
            center_points: None,
        };
        let (c0, t0) = (process_cpu_seconds(), Instant::now());
        let result = generate(&spec, &factors, &[], seed, Path::new("."));
        let seconds = t0.elapsed().as_secs_f64();
        let cpu_seconds = process_cpu_seconds().zip(c0).map(|(b, a)| b - a);
        if let Ok(des) = result {
            out.push(BenchLine {
                case: format!("latin_hypercube n {n}, d {d}, centred L2 discrepancy"),
                seconds,
                criterion: "CD^2".into(),
                value: report(&des.coded, &[]).centered_l2_discrepancy,
                threads,
                cpu_seconds,
            });
        }
    }
    out
}
