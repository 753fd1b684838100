//! The surrogate's own trade: how the prediction error of the fitted
//! quadratic falls with the number of runs, for three ways of choosing the
//! runs, replayed on the published data.
//!
//! The candidate set is the recorded runs of a published table (40 for
//! SpheroLac 100, 53 for InhaLac 251). For each design size n and each
//! method a subset of n recorded runs is chosen, the full quadratic with
//! backward selection is fitted to it with [`crate::fit::fit_response`], and
//! the root-mean-square prediction error is measured on the recorded runs
//! left out. Methods (the design samplers of `src/design/` are not merged
//! yet, so the subset selection lives here, over the recorded runs):
//!
//! - `d_optimal`: Fedorov-style exchange from a random start, swapping a
//!   chosen run for a left-out one while log det(X'X) of the full quadratic
//!   model matrix (coded factors) grows;
//! - `maximin`: a space-filling subset (the Latin-hypercube design's aim):
//!   greedy farthest-point selection from a random first run, then exchanges
//!   that raise the smallest pairwise distance in coded space;
//! - `random`: a uniformly random subset (the baseline).
//!
//! Each (method, n) is repeated with several seeds; the error is the RMSE
//! divided by the standard deviation of the response over all recorded runs
//! (1 = no better than predicting the mean), averaged over the seeds.

use crate::factor::Factor;
use crate::fit::terms::{Term, full_quadratic, model_row};
use crate::fit::{FitOptions, ResponseData, TransformChoice, fit_response};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use std::path::Path;

/// One published table: factor columns, response columns, values.
#[derive(Clone, Debug)]
pub struct Table {
    pub name: String,
    pub factors: Vec<Factor>,
    pub responses: Vec<String>,
    /// Coded (−1 … 1) factor values per run.
    pub coded: Vec<Vec<f64>>,
    /// Natural factor values per run.
    pub natural: Vec<Vec<f64>>,
    /// Response values per run, by response.
    pub y: Vec<Vec<f64>>,
}

/// Read a published CSV (`run`, factor columns, response columns); the
/// factors are the columns before `aor_deg`, their bounds the recorded
/// extremes (the published designs sit on their three levels).
pub fn load_table(path: &Path, responses: &[&str]) -> Result<Table, super::TradeoffError> {
    let at = |message: String| super::TradeoffError::File {
        path: path.display().to_string(),
        message,
    };
    let mut r = csv::Reader::from_path(path).map_err(|e| at(e.to_string()))?;
    let head: Vec<String> = r
        .headers()
        .map_err(|e| at(e.to_string()))?
        .iter()
        .map(String::from)
        .collect();
    let first_resp = head
        .iter()
        .position(|h| h == "aor_deg")
        .ok_or_else(|| at("no aor_deg column".into()))?;
    let fcols: Vec<usize> = (1..first_resp).collect();
    let rcols: Vec<usize> = responses
        .iter()
        .map(|n| {
            head.iter()
                .position(|h| h == n)
                .ok_or_else(|| at(format!("no column {n}")))
        })
        .collect::<Result<_, _>>()?;
    let mut natural = Vec::new();
    let mut y = vec![Vec::new(); rcols.len()];
    for rec in r.records() {
        let rec = rec.map_err(|e| at(e.to_string()))?;
        let num = |c: usize| -> Result<f64, super::TradeoffError> {
            rec[c]
                .trim()
                .parse::<f64>()
                .map_err(|e| at(format!("column {}: {e}", head[c])))
        };
        natural.push(
            fcols
                .iter()
                .map(|&c| num(c))
                .collect::<Result<Vec<_>, _>>()?,
        );
        // A response cell that is not a number (e.g. "blocked") is a run
        // without that response: NaN here, left out of fits and errors.
        for (k, &c) in rcols.iter().enumerate() {
            y[k].push(rec[c].trim().parse::<f64>().unwrap_or(f64::NAN));
        }
    }
    let factors: Vec<Factor> = fcols
        .iter()
        .enumerate()
        .map(|(j, &c)| {
            let lo = natural.iter().map(|r| r[j]).fold(f64::INFINITY, f64::min);
            let hi = natural
                .iter()
                .map(|r| r[j])
                .fold(f64::NEG_INFINITY, f64::max);
            Factor::new(&head[c], lo, hi)
        })
        .collect();
    let coded = natural
        .iter()
        .map(|r| factors.iter().zip(r).map(|(f, v)| f.to_coded(*v)).collect())
        .collect();
    Ok(Table {
        name: path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default(),
        factors,
        responses: responses.iter().map(|s| s.to_string()).collect(),
        coded,
        natural,
        y,
    })
}

/// How the subset of runs is chosen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    DOptimal,
    Maximin,
    Random,
    /// A real Latin-hypercube design (DEM trade only).
    LatinHypercube,
    /// The full factorial of the factors' levels (DEM trade only).
    FullFactorial,
}

impl Method {
    /// The subset methods of the replay trade.
    pub const ALL: [Method; 3] = [Method::DOptimal, Method::Maximin, Method::Random];
    /// Every method, in table-column order.
    pub const EVERY: [Method; 5] = [
        Method::DOptimal,
        Method::Maximin,
        Method::Random,
        Method::LatinHypercube,
        Method::FullFactorial,
    ];
    pub fn label(&self) -> &'static str {
        match self {
            Method::DOptimal => "D-optimal (exchange)",
            Method::Maximin => "space-filling (maximin)",
            Method::Random => "random",
            Method::LatinHypercube => "Latin hypercube",
            Method::FullFactorial => "full factorial",
        }
    }
}

/// log det of X'X for the rows `idx` (−∞ when singular), by Cholesky.
fn log_det_info(rows: &[Vec<f64>], idx: &[usize]) -> f64 {
    let p = rows[0].len();
    let mut a = vec![0.0; p * p];
    for &i in idx {
        let r = &rows[i];
        for u in 0..p {
            for v in 0..=u {
                a[u * p + v] += r[u] * r[v];
            }
        }
    }
    let mut logdet = 0.0;
    for j in 0..p {
        let mut d = a[j * p + j];
        for k in 0..j {
            d -= a[j * p + k] * a[j * p + k];
        }
        if d <= 1e-10 {
            return f64::NEG_INFINITY;
        }
        let l = d.sqrt();
        a[j * p + j] = l;
        logdet += 2.0 * l.ln();
        for i in j + 1..p {
            let mut s = a[i * p + j];
            for k in 0..j {
                s -= a[i * p + k] * a[j * p + k];
            }
            a[i * p + j] = s / l;
        }
    }
    logdet
}

fn dist2(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum()
}

fn min_dist(points: &[Vec<f64>], idx: &[usize]) -> f64 {
    let mut m = f64::INFINITY;
    for (a, &i) in idx.iter().enumerate() {
        for &j in &idx[a + 1..] {
            m = m.min(dist2(&points[i], &points[j]));
        }
    }
    m
}

/// Choose `n` of the table's runs by `method`, seeded.
pub fn choose_subset(
    table: &Table,
    terms: &[Term],
    n: usize,
    method: Method,
    seed: u64,
) -> Vec<usize> {
    let total = table.coded.len();
    let mut rng = rand_pcg::Pcg64::seed_from_u64(seed);
    let mut all: Vec<usize> = (0..total).collect();
    all.shuffle(&mut rng);
    match method {
        Method::Random => all[..n].to_vec(),
        Method::LatinHypercube | Method::FullFactorial => unreachable!(
            "{} is a real design (dem_surrogate.rs), not a subset of recorded runs",
            method.label()
        ),
        Method::DOptimal => {
            let rows: Vec<Vec<f64>> = table.coded.iter().map(|x| model_row(terms, x)).collect();
            exchange(all, n, |idx| log_det_info(&rows, idx))
        }
        Method::Maximin => {
            // Greedy farthest point from the (random) first run.
            let pts = &table.coded;
            let mut chosen = vec![all[0]];
            while chosen.len() < n {
                let next = all
                    .iter()
                    .filter(|i| !chosen.contains(i))
                    .max_by(|&&a, &&b| {
                        let da = chosen
                            .iter()
                            .map(|&c| dist2(&pts[a], &pts[c]))
                            .fold(f64::INFINITY, f64::min);
                        let db = chosen
                            .iter()
                            .map(|&c| dist2(&pts[b], &pts[c]))
                            .fold(f64::INFINITY, f64::min);
                        da.total_cmp(&db)
                    })
                    .copied()
                    .expect("n is below the run count");
                chosen.push(next);
            }
            let rest: Vec<usize> = all.into_iter().filter(|i| !chosen.contains(i)).collect();
            chosen.extend(rest);
            exchange(chosen, n, |idx| min_dist(pts, idx))
        }
    }
}

/// First-improvement exchange: the first `n` of `order` are the design;
/// swap one in for one out while `score` grows (at most 50 sweeps).
fn exchange(mut order: Vec<usize>, n: usize, score: impl Fn(&[usize]) -> f64) -> Vec<usize> {
    let mut best = score(&order[..n]);
    for _ in 0..50 {
        let mut improved = false;
        for i in 0..n {
            for j in n..order.len() {
                order.swap(i, j);
                let s = score(&order[..n]);
                if s > best + 1e-12 * best.abs().max(1.0) {
                    best = s;
                    improved = true;
                } else {
                    order.swap(i, j);
                }
            }
        }
        if !improved {
            break;
        }
    }
    order.truncate(n);
    order
}

/// Fit the full quadratic with backward selection (α 0.05, no transform)
/// to `data` and return the RMSE of its predictions at the held-out
/// (natural x, observed y) points; `None` when the fit fails or nothing is
/// held out.
pub fn held_out_rmse<'a>(
    data: &ResponseData,
    terms: &[Term],
    seed: u64,
    test: impl Iterator<Item = (&'a [f64], f64)>,
) -> Option<f64> {
    let opts = FitOptions {
        terms: terms.to_vec(),
        select: true,
        alpha: 0.05,
        transform: TransformChoice::None,
        bootstrap: None,
        seed,
        exclude: Vec::new(),
    };
    let m = fit_response(data, &opts).ok()?;
    let errs: Vec<f64> = test.map(|(x, y)| (m.predict(x) - y).powi(2)).collect();
    let mse = errs.iter().sum::<f64>() / errs.len() as f64;
    mse.is_finite().then(|| mse.sqrt())
}

/// One cell of the trade table.
#[derive(Clone, Debug, serde::Serialize)]
pub struct TradeRow {
    pub table: String,
    pub method: Method,
    pub runs: usize,
    /// Normalised held-out RMSE per response (mean over seeds).
    pub nrmse: Vec<(String, f64)>,
    /// Mean of `nrmse` over the responses.
    pub mean_nrmse: f64,
    /// Seeds whose fit failed (too few runs left after dropping, ...).
    pub failed_fits: usize,
    pub seeds: usize,
}

impl TradeRow {
    /// A row from its scores; the mean is over the responses whose score
    /// is finite (NaN when none is).
    pub fn new(
        table: String,
        method: Method,
        runs: usize,
        nrmse: Vec<(String, f64)>,
        failed_fits: usize,
        seeds: usize,
    ) -> Self {
        let finite: Vec<f64> = nrmse
            .iter()
            .map(|p| p.1)
            .filter(|v| v.is_finite())
            .collect();
        let mean_nrmse = if finite.is_empty() {
            f64::NAN
        } else {
            finite.iter().sum::<f64>() / finite.len() as f64
        };
        TradeRow {
            table,
            method,
            runs,
            nrmse,
            mean_nrmse,
            failed_fits,
            seeds,
        }
    }
}

/// The trade for one table over the design sizes `sizes`.
pub fn trade(table: &Table, sizes: &[usize], seeds: u64) -> Vec<TradeRow> {
    let k = table.factors.len();
    let terms = full_quadratic(k);
    let sd: Vec<f64> = table
        .y
        .iter()
        .map(|v| {
            let v: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
            let m = v.iter().sum::<f64>() / v.len() as f64;
            (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() as f64 - 1.0)).sqrt()
        })
        .collect();
    let mut out = Vec::new();
    for &n in sizes {
        for method in Method::ALL {
            let mut sums = vec![0.0; table.responses.len()];
            let mut counts = vec![0usize; table.responses.len()];
            let mut failed = 0;
            for seed in 0..seeds {
                let subset = choose_subset(table, &terms, n, method, 1000 * n as u64 + seed);
                let held: Vec<usize> = (0..table.coded.len())
                    .filter(|i| !subset.contains(i))
                    .collect();
                for (r, name) in table.responses.iter().enumerate() {
                    let data = ResponseData {
                        response: name.clone(),
                        unit: String::new(),
                        factors: table.factors.clone(),
                        runs: subset.iter().map(|i| format!("{}", i + 1)).collect(),
                        x: subset.iter().map(|&i| table.natural[i].clone()).collect(),
                        y: subset
                            .iter()
                            .map(|&i| {
                                let v = table.y[r][i];
                                if v.is_finite() {
                                    Ok(v)
                                } else {
                                    Err("not recorded (blocked)".to_string())
                                }
                            })
                            .collect(),
                    };
                    let test = held
                        .iter()
                        .filter(|&&i| table.y[r][i].is_finite())
                        .map(|&i| (&table.natural[i][..], table.y[r][i]));
                    match held_out_rmse(&data, &terms, seed, test) {
                        Some(rmse) => {
                            sums[r] += rmse / sd[r];
                            counts[r] += 1;
                        }
                        None => failed += 1,
                    }
                }
            }
            let nrmse: Vec<(String, f64)> = table
                .responses
                .iter()
                .zip(sums.iter().zip(&counts))
                .map(|(n, (s, c))| (n.clone(), if *c > 0 { s / *c as f64 } else { f64::NAN }))
                .collect();
            out.push(TradeRow::new(
                table.name.clone(),
                method,
                n,
                nrmse,
                failed,
                seeds as usize,
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// det of X'X for X = [[1,0],[0,2],[1,1]]: X'X = [[2,1],[1,5]], det 9.
    #[test]
    fn log_det_by_hand() {
        let rows = vec![vec![1.0, 0.0], vec![0.0, 2.0], vec![1.0, 1.0]];
        assert!((log_det_info(&rows, &[0, 1, 2]) - 9f64.ln()).abs() < 1e-12);
        assert_eq!(log_det_info(&rows, &[0]), f64::NEG_INFINITY);
    }

    /// On the line 0, 1, 2, 3, 10 the maximin pair of two is {0, 10}.
    #[test]
    fn maximin_picks_the_extremes() {
        let t = Table {
            name: "t".into(),
            factors: vec![Factor::new("x", 0.0, 10.0)],
            responses: vec![],
            coded: [0.0, 1.0, 2.0, 3.0, 10.0]
                .iter()
                .map(|v| vec![*v])
                .collect(),
            natural: vec![],
            y: vec![],
        };
        let mut s = choose_subset(&t, &full_quadratic(1), 2, Method::Maximin, 3);
        s.sort();
        assert_eq!(s, vec![0, 4]);
    }
}
