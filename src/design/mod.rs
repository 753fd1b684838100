//! Designs: which runs a study makes. Samplers (full factorial, Latin
//! hypercube, D-optimal), all built in coded units (−1 … +1) and written in
//! natural units, and the efficiency report of any design.
//!
//! `generate` turns a study's `[design]` table ([`SamplerSpec`]) into a
//! [`Design`]; `report` rates any design for a model; `write_design` writes
//! both.

pub mod bench;
pub mod candidates;
pub mod condition;
pub mod d_optimal;
pub mod efficiency;
pub mod factorial;
pub mod lhs;
mod linalg;
mod rng;
pub mod spacefill;
pub mod spec;
pub mod table;
pub mod write;

pub use candidates::read_points;
pub use efficiency::{DesignReport, report, summary_line};
pub use spec::{LhsCriterion, SamplerSpec};
pub use write::write_design;

use crate::factor::{Factor, Scale};
use crate::fit::terms::{Term, model_row};
use std::path::Path;

/// A design: one row per run, one value per factor.
#[derive(Clone, Debug, PartialEq)]
pub struct Design {
    /// Coded units, −1 … +1 (log10 factors coded on their log scale).
    pub coded: Vec<Vec<f64>>,
    /// Natural units.
    pub natural: Vec<Vec<f64>>,
    /// How the design was made (sampler, settings, seed, what was found).
    pub origin: String,
}

impl Design {
    /// A design from coded rows; natural values follow from the factors.
    pub fn from_coded(coded: Vec<Vec<f64>>, factors: &[Factor], origin: String) -> Self {
        let natural = coded
            .iter()
            .map(|r| {
                factors
                    .iter()
                    .zip(r)
                    .map(|(f, &c)| f.from_coded(c))
                    .collect()
            })
            .collect();
        Design {
            coded,
            natural,
            origin,
        }
    }
}

/// Why a design could not be made. Each message says what to change.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum DesignError {
    #[error("the design has no factors; list at least one factor in the study")]
    NoFactors,
    #[error("factor `{name}`: {message}")]
    BadFactor { name: String, message: String },
    #[error(
        "the model's terms are for {got} factors but the study has {want}; build the terms from the study's factors"
    )]
    TermsMismatch { got: usize, want: usize },
    #[error("n = {n} is smaller than the {p} model terms; raise n to at least {p} or drop terms")]
    TooFewRuns { n: usize, p: usize },
    #[error(
        "n = {n} asks for {free} runs from the candidates, but only {available} distinct candidates are left ({detail}); lower n, or give more candidates"
    )]
    TooManyRuns {
        n: usize,
        free: usize,
        available: usize,
        detail: String,
    },
    #[error(
        "the {fixed} kept runs and centre points exceed n = {n}; raise n to at least {fixed} or keep fewer runs"
    )]
    FixedExceedN { fixed: usize, n: usize },
    #[error(
        "the kept runs and centre points support {rank} of the {p} model terms, and the {free} runs left to choose cannot add the {missing} missing ones; raise n to at least {need}"
    )]
    NotEnoughFreeRuns {
        rank: usize,
        p: usize,
        free: usize,
        missing: usize,
        need: usize,
    },
    #[error(
        "the candidate set cannot estimate the model (rank {rank} of {p} terms): {detail}.{hint} Drop those terms, add levels or candidates, or loosen the exclusion"
    )]
    Aliased {
        detail: String,
        rank: usize,
        p: usize,
        hint: String,
    },
    #[error(
        "no candidate points are left ({detail}); loosen the exclusion or give more candidates"
    )]
    NoCandidates { detail: String },
    #[error(
        "the full factorial has {count} runs, more than the {max} a candidate set may have; give fewer levels or a candidate table"
    )]
    TooManyCandidates { count: usize, max: usize },
    #[error(
        "{what} {row}: {factor} = {value} is outside the factor's range {low} … {high}; widen the range or drop the row"
    )]
    OutOfRange {
        what: String,
        row: usize,
        factor: String,
        value: f64,
        low: f64,
        high: f64,
    },
    #[error("exclude condition `{text}`, column {column}: {message}")]
    Condition {
        text: String,
        column: usize,
        message: String,
    },
    #[error("{setting} must be at least {min}; it is {value}")]
    BadSetting {
        setting: &'static str,
        min: usize,
        value: usize,
    },
    #[error(
        "no start found a non-singular design ({detail}); this should not happen, please report it"
    )]
    NoDesign { detail: String },
    #[error("{path}: {message}")]
    Table { path: String, message: String },
    #[error("cannot write {path}: {message}")]
    Write { path: String, message: String },
}

/// Make the design a study's `[design]` table asks for.
///
/// `terms` is the model the design is for (the D-optimal criterion uses
/// it; the other samplers ignore it); `seed` is the study's seed;
/// `base_dir` resolves relative table paths (the study file's folder).
pub fn generate(
    spec: &SamplerSpec,
    factors: &[Factor],
    terms: &[Term],
    seed: u64,
    base_dir: &Path,
) -> Result<Design, DesignError> {
    check_factors(factors)?;
    if let Some(t) = terms.iter().find(|t| t.powers.len() != factors.len()) {
        return Err(DesignError::TermsMismatch {
            got: t.powers.len(),
            want: factors.len(),
        });
    }
    let k = factors.len();
    match spec {
        SamplerSpec::FullFactorial { center_points } => {
            let size = factorial::full_factorial_size(factors).unwrap_or(usize::MAX);
            if size > 10_000_000 {
                return Err(DesignError::TooManyCandidates {
                    count: size,
                    max: 10_000_000,
                });
            }
            let mut coded = factorial::full_factorial_coded(factors);
            let c = center_points.unwrap_or(0);
            coded.extend(std::iter::repeat_n(vec![0.0; k], c));
            let levels: Vec<String> = factors.iter().map(|f| f.levels.to_string()).collect();
            let origin = format!(
                "full_factorial: {} x levels ({} runs) + {c} centre points",
                levels.join(" x "),
                size
            );
            Ok(Design::from_coded(coded, factors, origin))
        }
        SamplerSpec::LatinHypercube {
            n,
            criterion,
            iterations,
            starts,
            center_points,
        } => {
            if *n == 0 {
                return Err(DesignError::BadSetting {
                    setting: "n",
                    min: 1,
                    value: 0,
                });
            }
            let starts = starts.unwrap_or(spec::DEFAULT_LHS_STARTS);
            if starts == 0 {
                return Err(DesignError::BadSetting {
                    setting: "starts",
                    min: 1,
                    value: 0,
                });
            }
            let settings = lhs::LhsSettings {
                n: *n,
                d: k,
                criterion: criterion.unwrap_or_default(),
                iterations: iterations.unwrap_or(spec::DEFAULT_LHS_ITERATIONS),
                starts,
                seed,
            };
            let cube = lhs::latin_hypercube(&settings);
            let mut coded: Vec<Vec<f64>> = cube
                .points
                .iter()
                .map(|r| r.iter().map(|u| 2.0 * u - 1.0).collect())
                .collect();
            let c = center_points.unwrap_or(0);
            coded.extend(std::iter::repeat_n(vec![0.0; k], c));
            let crit = match settings.criterion {
                LhsCriterion::Cd => "centred L2 discrepancy",
                LhsCriterion::Maximin => "maximin (phi_16)",
            };
            let origin = format!(
                "latin_hypercube: n = {n}, midpoints of strata, optimised for {crit} by ESE ({} iterations, best of {starts} chains: chain {}, value {:.6e}), seed {seed}, + {c} centre points",
                settings.iterations, cube.best_start, cube.value
            );
            Ok(Design::from_coded(coded, factors, origin))
        }
        SamplerSpec::DOptimal {
            n,
            starts,
            candidates,
            keep,
            center_points,
            exclude,
        } => d_optimal_design(
            DOptimalArgs {
                n: *n,
                starts: starts.unwrap_or(spec::DEFAULT_STARTS),
                candidates: candidates.as_ref().map(|p| base_dir.join(p)),
                keep: keep.as_ref().map(|p| base_dir.join(p)),
                center_points: center_points.unwrap_or(0),
                exclude: exclude.as_deref(),
            },
            factors,
            terms,
            seed,
        ),
    }
}

fn check_factors(factors: &[Factor]) -> Result<(), DesignError> {
    if factors.is_empty() {
        return Err(DesignError::NoFactors);
    }
    for f in factors {
        let bad = |message: String| DesignError::BadFactor {
            name: f.name.clone(),
            message,
        };
        if !(f.low.is_finite() && f.high.is_finite()) || f.low >= f.high {
            return Err(bad(format!(
                "low ({}) must be below high ({}), both finite",
                f.low, f.high
            )));
        }
        if f.scale == Scale::Log10 && f.low <= 0.0 {
            return Err(bad(format!(
                "a log10 factor needs a positive range; low is {}",
                f.low
            )));
        }
        if f.levels == 0 {
            return Err(bad("levels must be at least 1".into()));
        }
    }
    Ok(())
}

struct DOptimalArgs<'a> {
    n: usize,
    starts: usize,
    candidates: Option<std::path::PathBuf>,
    keep: Option<std::path::PathBuf>,
    center_points: usize,
    exclude: Option<&'a str>,
}

fn d_optimal_design(
    a: DOptimalArgs<'_>,
    factors: &[Factor],
    terms: &[Term],
    seed: u64,
) -> Result<Design, DesignError> {
    let p = terms.len();
    let k = factors.len();
    if a.starts == 0 {
        return Err(DesignError::BadSetting {
            setting: "starts",
            min: 1,
            value: 0,
        });
    }
    if a.n < p {
        return Err(DesignError::TooFewRuns { n: a.n, p });
    }
    let (cands, cand_what) =
        candidates::candidate_set(factors, a.candidates.as_deref(), a.exclude)?;
    let kept: Vec<Vec<f64>> = match &a.keep {
        Some(path) => {
            let nat = read_points(path, factors)?;
            candidates::code_points(&nat, factors, "kept run")?
        }
        None => Vec::new(),
    };
    let centres = vec![vec![0.0; k]; a.center_points];
    let n_fixed = kept.len() + centres.len();
    if n_fixed > a.n {
        return Err(DesignError::FixedExceedN {
            fixed: n_fixed,
            n: a.n,
        });
    }
    let n_free = a.n - n_fixed;
    if n_free > cands.len() {
        return Err(DesignError::TooManyRuns {
            n: a.n,
            free: n_free,
            available: cands.len(),
            detail: cand_what,
        });
    }

    let fixed_rows: Vec<Vec<f64>> = kept
        .iter()
        .chain(&centres)
        .map(|x| model_row(terms, x))
        .collect();
    let cand_rows: Vec<Vec<f64>> = cands.iter().map(|x| model_row(terms, x)).collect();

    // Can the candidates (with the fixed runs) estimate every term at all?
    let all: Vec<Vec<f64>> = fixed_rows.iter().chain(&cand_rows).cloned().collect();
    let dependent = linalg::dependent_columns(&all, p);
    if !dependent.is_empty() {
        return Err(aliased_error(&dependent, factors, terms, &cands));
    }
    let mut basis = linalg::GrowingBasis::new();
    for r in &fixed_rows {
        basis.try_add(r);
    }
    let rank_fixed = basis.rank();
    if rank_fixed + n_free < p {
        return Err(DesignError::NotEnoughFreeRuns {
            rank: rank_fixed,
            p,
            free: n_free,
            missing: p - rank_fixed,
            need: n_fixed + p - rank_fixed,
        });
    }

    let problem = d_optimal::Exchange::new(&cand_rows, &fixed_rows, p, n_free);
    let found = if n_free == 0 {
        problem
            .log_det_of(&[])
            .map(|ld| d_optimal::Exchanged {
                chosen: Vec::new(),
                log_det: ld,
                best_start: 0,
                starts_at_best: 0,
                starts_ok: 0,
            })
            .ok_or_else(|| DesignError::NotEnoughFreeRuns {
                rank: rank_fixed,
                p,
                free: 0,
                missing: p - rank_fixed,
                need: n_fixed + p - rank_fixed,
            })?
    } else {
        problem
            .best_of(a.starts, seed)
            .ok_or_else(|| DesignError::NoDesign {
                detail: cand_what.clone(),
            })?
    };

    let mut coded = kept.clone();
    coded.extend(found.chosen.iter().map(|&j| cands[j].clone()));
    coded.extend(centres);
    let origin = format!(
        "d_optimal: modified Fedorov exchange, best of {} starts (start {}, {} of {} non-singular starts within 1e-6 of it), log det(X'X) = {:.4} (natural log, coded), seed {seed}; {cand_what}; {} kept runs, {} centre points, {} runs chosen",
        a.starts,
        found.best_start,
        found.starts_at_best,
        found.starts_ok,
        found.log_det,
        kept.len(),
        a.center_points,
        n_free
    );
    Ok(Design::from_coded(coded, factors, origin))
}

fn aliased_error(
    dependent: &[usize],
    factors: &[Factor],
    terms: &[Term],
    cands: &[Vec<f64>],
) -> DesignError {
    let names: Vec<String> = factors.iter().map(|f| f.name.clone()).collect();
    let listed: Vec<String> = dependent
        .iter()
        .map(|&j| format!("`{}`", terms[j].name(&names)))
        .collect();
    let mut hint = String::new();
    for (i, f) in factors.iter().enumerate() {
        let mut levels: Vec<i64> = cands.iter().map(|c| (c[i] * 1e9).round() as i64).collect();
        levels.sort_unstable();
        levels.dedup();
        let max_power = terms.iter().map(|t| t.powers[i]).max().unwrap_or(0) as usize;
        if levels.len() <= max_power {
            hint.push_str(&format!(
                " Factor `{}` takes {} distinct value{} among the candidates, but the model has it to the power {max_power}, which needs at least {} levels.",
                f.name,
                levels.len(),
                if levels.len() == 1 { "" } else { "s" },
                max_power + 1
            ));
        }
    }
    let detail = if listed.len() == 1 {
        format!(
            "{} is a linear combination of the terms before it",
            listed[0]
        )
    } else {
        format!(
            "{} are linear combinations of the terms before them",
            listed.join(", ")
        )
    };
    DesignError::Aliased {
        detail,
        rank: terms.len() - dependent.len(),
        p: terms.len(),
        hint,
    }
}
