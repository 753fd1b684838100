//! The stage's results as data (`uncertainty.json`), tables
//! (`sobol.csv`, `propagation.csv`), charts (SVG) and a `report.md` section.

use super::dist::Marginal;
use super::propagate::Propagation;
use super::sobol::SobolResult;
use super::stats::{PROBABILITIES, Summary};
use super::{UncertaintyError, UncertaintySettings, charts};
use crate::factor::Factor;
use crate::util::stats::sig4;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One factor's input as used.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InputSummary {
    pub factor: String,
    pub distribution: String,
    /// Truncation range (the factor's range), natural units.
    pub low: f64,
    pub high: f64,
    /// Fraction of the untruncated distribution inside the range.
    pub mass_in_range: f64,
    pub nominal: f64,
}

impl InputSummary {
    pub fn list(marginals: &[Marginal], factors: &[Factor]) -> Vec<InputSummary> {
        marginals
            .iter()
            .zip(factors)
            .map(|(m, f)| InputSummary {
                factor: f.name.clone(),
                distribution: m.description.clone(),
                low: m.low,
                high: m.high,
                mass_in_range: m.mass_in_range,
                nominal: m.nominal,
            })
            .collect()
    }
}

/// Everything about one response.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResponseUncertainty {
    pub response: String,
    pub propagation: Propagation,
    pub sobol: SobolResult,
}

/// The stage's whole result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct UncertaintyReport {
    pub seed: u64,
    pub settings: UncertaintySettings,
    /// The propagation's inputs.
    pub inputs: Vec<InputSummary>,
    /// The distributions the Sobol indices were computed under.
    pub sobol_inputs: Vec<InputSummary>,
    pub responses: Vec<ResponseUncertainty>,
}

/// A response name as a file-name fragment.
pub fn slug(name: &str) -> String {
    name.chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect()
}

fn csv_text(rows: Vec<Vec<String>>) -> Result<String, UncertaintyError> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let fail = |e: String| UncertaintyError::Write {
        path: PathBuf::from("(csv)"),
        message: e,
    };
    for r in rows {
        w.write_record(&r).map_err(|e| fail(e.to_string()))?;
    }
    let bytes = w.into_inner().map_err(|e| fail(e.to_string()))?;
    String::from_utf8(bytes).map_err(|e| fail(e.to_string()))
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(String::new, |v| v.to_string())
}

fn pct(p: f64) -> String {
    format!("q{}", 100.0 * p)
}

impl UncertaintyReport {
    pub fn to_json(&self) -> Result<String, UncertaintyError> {
        serde_json::to_string_pretty(self).map_err(|e| UncertaintyError::Write {
            path: PathBuf::from("uncertainty.json"),
            message: e.to_string(),
        })
    }

    /// One row per (response, factor).
    pub fn sobol_csv(&self) -> Result<String, UncertaintyError> {
        let mut rows = vec![
            [
                "response",
                "factor",
                "S1",
                "S1_low",
                "S1_high",
                "S1_sd",
                "ST",
                "ST_low",
                "ST_high",
                "ST_sd",
                "S1_exact",
                "ST_exact",
                "base_samples",
                "confidence",
            ]
            .map(String::from)
            .to_vec(),
        ];
        for r in &self.responses {
            for f in &r.sobol.indices {
                rows.push(vec![
                    r.response.clone(),
                    f.factor.clone(),
                    f.first.value.to_string(),
                    f.first.low.to_string(),
                    f.first.high.to_string(),
                    f.first.sd.to_string(),
                    f.total.value.to_string(),
                    f.total.low.to_string(),
                    f.total.high.to_string(),
                    f.total.sd.to_string(),
                    opt(f.exact_first),
                    opt(f.exact_total),
                    r.sobol.base_samples.to_string(),
                    r.sobol.confidence.to_string(),
                ]);
            }
        }
        csv_text(rows)
    }

    /// One row per (response, component): input, model, noise, total.
    pub fn propagation_csv(&self) -> Result<String, UncertaintyError> {
        let mut head: Vec<String> = ["response", "component", "n", "mean", "sd"]
            .map(String::from)
            .to_vec();
        head.extend(PROBABILITIES.iter().map(|&p| pct(p)));
        head.extend(["variance_part", "variance_share"].map(String::from));
        let mut rows = vec![head];
        for r in &self.responses {
            let p = &r.propagation;
            let v = &p.variance;
            let (si, sm, sn) = v.shares();
            let parts: [(&str, Option<&Summary>, f64, f64); 4] = [
                ("input", Some(&p.input), v.input, si),
                ("model", p.model.as_ref(), v.model, sm),
                ("noise", p.noise.as_ref(), v.noise, sn),
                ("total", Some(&p.total), v.sum, 1.0),
            ];
            for (name, s, part, share) in parts {
                let Some(s) = s else { continue };
                let mut row = vec![
                    r.response.clone(),
                    name.to_string(),
                    s.n.to_string(),
                    s.mean.to_string(),
                    s.sd.to_string(),
                ];
                row.extend(s.quantiles.iter().map(|(_, q)| q.to_string()));
                row.push(part.to_string());
                row.push(share.to_string());
                rows.push(row);
            }
        }
        csv_text(rows)
    }

    /// File names of a response's two charts.
    pub fn chart_names(response: &str) -> (String, String) {
        let s = slug(response);
        (format!("uncertainty_{s}.svg"), format!("sobol_{s}.svg"))
    }

    /// Write `uncertainty.json`, `sobol.csv`, `propagation.csv` and the
    /// charts into `dir` (created if missing); returns the paths written.
    pub fn write(&self, dir: &Path) -> Result<Vec<PathBuf>, UncertaintyError> {
        let io = |path: &Path, e: String| UncertaintyError::Write {
            path: path.to_path_buf(),
            message: e,
        };
        std::fs::create_dir_all(dir).map_err(|e| io(dir, e.to_string()))?;
        let mut files: Vec<(String, String)> = vec![
            ("uncertainty.json".into(), self.to_json()?),
            ("sobol.csv".into(), self.sobol_csv()?),
            ("propagation.csv".into(), self.propagation_csv()?),
        ];
        for r in &self.responses {
            let (h, s) = Self::chart_names(&r.response);
            let hist = charts::histogram_svg(&r.propagation, &r.response)
                .map_err(|e| io(&dir.join(&h), e))?;
            let sob = charts::sobol_svg(&r.sobol).map_err(|e| io(&dir.join(&s), e))?;
            files.push((h, hist));
            files.push((s, sob));
        }
        let mut written = Vec::new();
        for (name, text) in files {
            let path = dir.join(name);
            // Atomic, as every file of the store: a link planted at a
            // chart's name is replaced, never written through.
            crate::util::atomic::write_atomic(&path, text.as_bytes())
                .map_err(|e| io(&path, e.to_string()))?;
            written.push(path);
        }
        Ok(written)
    }

    /// The `report.md` section; chart links are `{charts}{file}` (e.g.
    /// `charts = "uncertainty/"` when the charts sit in that folder next to
    /// `report.md`).
    pub fn markdown(&self, charts: &str) -> String {
        let mut md = String::new();
        let _ = writeln!(md, "## Uncertainty\n");
        let _ = writeln!(
            md,
            "Monte Carlo propagation with {} draws (seed {}). Inputs, truncated to each factor's range:\n",
            self.settings.samples, self.seed
        );
        let _ = writeln!(
            md,
            "| factor | distribution | range | mass in range | nominal |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|");
        for i in &self.inputs {
            let _ = writeln!(
                md,
                "| {} | {} | [{}, {}] | {:.4} | {} |",
                i.factor,
                i.distribution,
                i.low,
                i.high,
                i.mass_in_range,
                sig4(i.nominal)
            );
        }
        let _ = writeln!(
            md,
            "\nSpread of each response: inputs alone (fitted model), model alone (bootstrap refits at the nominal point), simulator noise alone (seed-to-seed sd), and all together. The variance split is the law of total variance, Var Y = Var_X E[Y|X] + E_X Var_M f_M(X) + σ².\n"
        );
        let _ = writeln!(
            md,
            "| response | source | mean | sd | 2.5 % | 50 % | 97.5 % | share of variance |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
        for r in &self.responses {
            let p = &r.propagation;
            let (si, sm, sn) = p.variance.shares();
            let rows = [
                ("inputs", Some(&p.input), Some(si)),
                ("model", p.model.as_ref(), Some(sm)),
                ("noise", p.noise.as_ref(), Some(sn)),
                ("total", Some(&p.total), None),
            ];
            for (name, s, share) in rows {
                let Some(s) = s else { continue };
                let q = |p: f64| s.quantile(p).map_or("".into(), sig4);
                let _ = writeln!(
                    md,
                    "| {} | {} | {} | {} | {} | {} | {} | {} |",
                    r.response,
                    name,
                    sig4(s.mean),
                    sig4(s.sd),
                    q(0.025),
                    q(0.5),
                    q(0.975),
                    share.map_or("100 %".into(), |x| format!("{:.1} %", 100.0 * x))
                );
            }
        }
        let over = if self.settings.sobol_over == super::SobolOver::Ranges {
            "each factor uniform over its range (log-uniform for log10 factors)"
        } else {
            "the input distributions above"
        };
        let _ = writeln!(
            md,
            "\nSobol indices under {over}: Saltelli sampling (N = {}), Saltelli-2010 first-order and Jansen total estimators, {:.0} % bootstrap intervals ({} resamples); exact values from the polynomial's coefficients where available.\n",
            self.settings.sobol_samples,
            100.0 * self.settings.confidence,
            self.settings.sobol_bootstrap
        );
        let _ = writeln!(
            md,
            "| response | factor | S1 | S1 interval | ST | ST interval | exact S1 | exact ST |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
        for r in &self.responses {
            for f in &r.sobol.indices {
                let _ = writeln!(
                    md,
                    "| {} | {} | {:.3} | [{:.3}, {:.3}] | {:.3} | [{:.3}, {:.3}] | {} | {} |",
                    r.response,
                    f.factor,
                    f.first.value,
                    f.first.low,
                    f.first.high,
                    f.total.value,
                    f.total.low,
                    f.total.high,
                    f.exact_first.map_or("".into(), |v| format!("{v:.3}")),
                    f.exact_total.map_or("".into(), |v| format!("{v:.3}")),
                );
            }
            if let Some(n) = &r.sobol.note {
                let _ = writeln!(md, "\n{}: {n}\n", r.response);
            }
        }
        let _ = writeln!(md);
        for r in &self.responses {
            let (h, s) = Self::chart_names(&r.response);
            let _ = writeln!(
                md,
                "![spread of {0}]({charts}{h}) ![Sobol indices of {0}]({charts}{s})\n",
                r.response
            );
        }
        md
    }
}
