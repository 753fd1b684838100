//! Where a study's outputs live: one type owns every path under the output
//! folder, so no stage spells a file name of its own and a reader of this
//! file sees the whole tree.
//!
//! ```text
//! OUT/
//!   design.csv, design_report.json     the design (natural units; efficiency)
//!   runs/point-NNNN.json               one record per design point
//!   runs/point-NNNN/                   that run's own files (series, dumps, logs)
//!   results.csv                        every point, finished or not
//!   models/RESPONSE.json               the fitted models
//!   tables/RESPONSE_*.csv|json         coefficients, natural units, ANOVA, diagnostics
//!   fits.csv, fits.json                one row per response
//!   charts/*.svg                       Pareto, adjusted response, diagnostics, series
//!   calibration/                       calibration.json, solutions.csv, confirmation.csv,
//!                                      confirm/run-K.json (the final answer when refined)
//!   refine/                            points.csv (added runs), round-K.json, refine.json,
//!                                      regions.svg, round-K/ (that round's models and calibration)
//!   runs/claims/point-NNNN             the claim of a point being run (store/claim.rs)
//!   uncertainty/                       propagation and Sobol indices
//!   slurm/                             array scripts, logs, running markers
//!   report.md
//! ```

use std::path::{Path, PathBuf};

/// The output folder of one study.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OutputLayout {
    root: PathBuf,
}

impl OutputLayout {
    pub fn new(root: impl Into<PathBuf>) -> Self {
        OutputLayout { root: root.into() }
    }

    pub fn root(&self) -> &Path {
        &self.root
    }

    pub fn design_csv(&self) -> PathBuf {
        self.root.join("design.csv")
    }
    pub fn design_report(&self) -> PathBuf {
        self.root.join("design_report.json")
    }
    pub fn runs_dir(&self) -> PathBuf {
        self.root.join("runs")
    }
    /// The record of design point `index` (0-based).
    pub fn point_record(&self, index: usize) -> PathBuf {
        self.runs_dir().join(format!("point-{:04}.json", index + 1))
    }
    /// The folder of design point `index`'s own files.
    pub fn point_dir(&self, index: usize) -> PathBuf {
        self.runs_dir().join(format!("point-{:04}", index + 1))
    }
    /// The claims of points being run.
    pub fn claims_dir(&self) -> PathBuf {
        self.runs_dir().join("claims")
    }
    /// A run's discharge series (written by the DEM simulator).
    pub fn point_series(&self, index: usize) -> PathBuf {
        self.point_dir(index).join("series.csv")
    }
    pub fn results_csv(&self) -> PathBuf {
        self.root.join("results.csv")
    }
    pub fn models_dir(&self) -> PathBuf {
        self.root.join("models")
    }
    pub fn model(&self, response: &str) -> PathBuf {
        self.models_dir().join(format!("{response}.json"))
    }
    pub fn tables_dir(&self) -> PathBuf {
        self.root.join("tables")
    }
    /// `tables/RESPONSE_KIND.EXT` (kind: coefficients, natural, anova, diagnostics).
    pub fn table(&self, response: &str, kind: &str, ext: &str) -> PathBuf {
        self.tables_dir().join(format!("{response}_{kind}.{ext}"))
    }
    /// `fits.EXT` (csv or json): one row per response.
    pub fn fits(&self, ext: &str) -> PathBuf {
        self.root.join(format!("fits.{ext}"))
    }
    pub fn charts_dir(&self) -> PathBuf {
        self.root.join("charts")
    }
    pub fn chart(&self, file: &str) -> PathBuf {
        self.charts_dir().join(file)
    }
    pub fn calibration_dir(&self) -> PathBuf {
        self.root.join("calibration")
    }
    pub fn calibration_file(&self, file: &str) -> PathBuf {
        self.calibration_dir().join(file)
    }
    /// The confirming runs' records and folders.
    pub fn confirm_dir(&self) -> PathBuf {
        self.calibration_dir().join("confirm")
    }
    /// Confirming run `k` (0-based): its record.
    pub fn confirm_record(&self, k: usize) -> PathBuf {
        self.confirm_dir().join(format!("run-{}.json", k + 1))
    }
    /// Confirming run `k`'s own files.
    pub fn confirm_work_dir(&self, k: usize) -> PathBuf {
        self.confirm_dir().join(format!("run-{}", k + 1))
    }
    /// The claim a process holds while it runs confirming run `k`.
    pub fn confirm_claim(&self, k: usize) -> PathBuf {
        self.claims_dir().join(format!("confirm-{}", k + 1))
    }
    /// The adaptive refinement's rounds.
    pub fn refine_dir(&self) -> PathBuf {
        self.root.join("refine")
    }
    /// The record of refinement round `k`.
    pub fn refine_round(&self, k: usize) -> PathBuf {
        self.refine_dir().join(format!("round-{k}.json"))
    }
    pub fn uncertainty_dir(&self) -> PathBuf {
        self.root.join("uncertainty")
    }
    pub fn slurm_dir(&self) -> PathBuf {
        self.root.join("slurm")
    }
    pub fn report(&self) -> PathBuf {
        self.root.join("report.md")
    }
    /// Every folder repose makes under the root, parents first.
    pub fn folders(&self) -> Vec<PathBuf> {
        vec![
            self.runs_dir(),
            self.claims_dir(),
            self.models_dir(),
            self.tables_dir(),
            self.charts_dir(),
            self.calibration_dir(),
            self.confirm_dir(),
            self.refine_dir(),
            self.uncertainty_dir(),
            self.slurm_dir(),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_are_under_the_root() {
        let l = OutputLayout::new("out/q");
        assert_eq!(
            l.point_record(0),
            PathBuf::from("out/q/runs/point-0001.json")
        );
        assert_eq!(
            l.point_series(11),
            PathBuf::from("out/q/runs/point-0012/series.csv")
        );
        assert_eq!(
            l.model("aor_deg"),
            PathBuf::from("out/q/models/aor_deg.json")
        );
        assert_eq!(
            l.table("aor_deg", "anova", "csv"),
            PathBuf::from("out/q/tables/aor_deg_anova.csv")
        );
        assert_eq!(
            l.confirm_record(2),
            PathBuf::from("out/q/calibration/confirm/run-3.json")
        );
        assert_eq!(
            l.refine_round(1),
            PathBuf::from("out/q/refine/round-1.json")
        );
    }
}
