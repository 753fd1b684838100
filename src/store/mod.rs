//! Results of a campaign: one file per design point, written atomically the
//! moment the point finishes, and the combined table.
//!
//! Layout under the output folder:
//! `runs/point-0001.json` … (schema `repose.run/1`: the point, its factor
//! values, seed, simulator, status and result) and `results.csv` (one row per
//! design point: run, index, factors, status, each response, reason).
//! Running a study again loads the finished points and redoes none of them.
//! `runs/claims/` holds the claims of points being run ([`claim`]), so
//! that processes sharing the store never run a point twice.

pub mod claim;

use crate::layout::OutputLayout;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::sim::{RunResult, Status};

pub const RUN_SCHEMA: &str = "repose.run/1";

/// One finished design point as stored.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    pub schema: String,
    pub index: usize,
    pub run: String,
    /// Factor values in natural units, by name.
    pub values: BTreeMap<String, f64>,
    pub seed: u64,
    pub simulator: String,
    /// The simulator's set-up fingerprint ([`crate::sim::Simulator::setup_fingerprint`]);
    /// absent in records made before repose kept one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub setup: Option<String>,
    pub result: RunResult,
}

/// Run one design point and make its record: the one place a run becomes
/// a record, whoever asks (a campaign, a Slurm task, a confirming run).
pub fn run_point(sim: &dyn crate::sim::Simulator, req: &crate::sim::RunRequest<'_>) -> RunRecord {
    RunRecord {
        schema: RUN_SCHEMA.into(),
        index: req.index,
        run: req.run.to_string(),
        values: req
            .factor_names
            .iter()
            .cloned()
            .zip(req.values.iter().copied())
            .collect(),
        seed: req.seed,
        simulator: sim.describe(),
        setup: sim.setup_fingerprint(),
        result: sim.run(req).bounded(),
    }
}

/// A stored record that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum StoreError {
    #[error(
        "{path}:{line}:{column}: not a readable run record ({message}); move it aside to run the point again"
    )]
    Unreadable {
        path: String,
        line: usize,
        column: usize,
        message: String,
    },
    #[error("{path}: run schema `{found}` is not `{RUN_SCHEMA}`")]
    Schema { path: String, found: String },
    #[error("{path}: {inner}")]
    Io { path: String, inner: std::io::Error },
    #[error(
        "{path} was made with another simulator set-up (fingerprint {found}, this study's is {setup}): the scene, the program or its input changed since it ran; use another --out folder, or move the old runs aside to run them again"
    )]
    OtherSetup {
        path: String,
        found: String,
        setup: String,
    },
}

/// A folder of the store that is a symbolic link is refused: every write
/// through it would land outside the store (another user's folder, on a
/// store several share). The output folder itself may be a link: the user
/// chose it.
fn refuse_link(folder: &Path) -> std::io::Result<()> {
    match std::fs::symlink_metadata(folder) {
        Ok(m) if m.file_type().is_symlink() => Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!(
                "{} is a symbolic link: repose writes only into folders it made, so that nothing lands outside the store; replace the link with a folder (move its contents in)",
                folder.display()
            ),
        )),
        _ => Ok(()),
    }
}

/// Remove a symbolic link at `path` (the link itself: what it names is
/// left as it is). A run's folder is the store's to make.
pub fn unlink_planted(path: &Path) {
    if std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink()) {
        let _ = std::fs::remove_file(path);
    }
}

/// The store of one study's output folder.
pub struct Store {
    layout: OutputLayout,
}

impl Store {
    /// Open (or create) the store in `out`, sweeping the temporary files a
    /// killed writer left there.
    pub fn open(out: &Path) -> std::io::Result<Store> {
        let layout = OutputLayout::new(out);
        for folder in layout.folders() {
            refuse_link(&folder)?;
        }
        let runs = layout.runs_dir();
        std::fs::create_dir_all(&runs)
            .map_err(|e| std::io::Error::new(e.kind(), format!("{}: {e}", runs.display())))?;
        crate::util::atomic::sweep_stale(out);
        crate::util::atomic::sweep_stale(&runs);
        Ok(Store { layout })
    }

    /// The claim marker of a point.
    pub fn claim_path(&self, index: usize) -> PathBuf {
        claim::marker_path(self.dir(), index)
    }

    pub fn dir(&self) -> &Path {
        self.layout.root()
    }

    pub fn point_path(&self, index: usize) -> PathBuf {
        self.layout.point_record(index)
    }

    /// A folder for a run's own files (time series, snapshots, logs).
    pub fn work_dir(&self, index: usize) -> PathBuf {
        self.layout.point_dir(index)
    }

    /// [`Self::work_dir`] for a run about to start: a link planted at its
    /// name is removed first (the link, not what it names), so the run
    /// writes into the store and nowhere else.
    pub fn run_dir(&self, index: usize) -> PathBuf {
        let dir = self.work_dir(index);
        unlink_planted(&dir);
        dir
    }

    /// Save a finished point, atomically.
    pub fn save(&self, rec: &RunRecord) -> std::io::Result<()> {
        let text = serde_json::to_string_pretty(rec).map_err(std::io::Error::other)?;
        crate::util::atomic::write_atomic(&self.point_path(rec.index), text.as_bytes())
    }

    /// The stored record of a point, if it finished. A file that cannot be
    /// read is an error naming it (never silently redone: it may hold hours
    /// of work).
    pub fn load(&self, index: usize) -> Result<Option<RunRecord>, StoreError> {
        let path = self.point_path(index);
        let at = || path.display().to_string();
        match crate::util::atomic::read_plain(&path) {
            Ok(text) => {
                let rec: RunRecord =
                    serde_json::from_str(&text).map_err(|e| StoreError::Unreadable {
                        path: at(),
                        line: e.line(),
                        column: e.column(),
                        message: e.to_string(),
                    })?;
                if rec.schema != RUN_SCHEMA {
                    return Err(StoreError::Schema {
                        path: at(),
                        found: rec.schema,
                    });
                }
                Ok(Some(rec))
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(inner) => Err(StoreError::Io { path: at(), inner }),
        }
    }

    /// Is the stored record the same design point (same factor values)?
    pub fn matches(rec: &RunRecord, names: &[String], values: &[f64]) -> bool {
        names.len() == rec.values.len()
            && names.iter().zip(values).all(|(n, v)| {
                rec.values.get(n).is_some_and(|s| {
                    let scale = s.abs().max(v.abs()).max(1e-300);
                    (s - v).abs() <= 1e-12 * scale
                })
            })
    }

    /// Was the stored record made under this set-up? A record or a
    /// simulator without a fingerprint cannot tell, and counts as the same.
    pub fn same_setup(rec: &RunRecord, setup: Option<&str>) -> bool {
        match (rec.setup.as_deref(), setup) {
            (Some(a), Some(b)) => a == b,
            _ => true,
        }
    }

    /// Point `index`'s stored record, refused when it was made under
    /// another set-up than `setup`.
    pub fn check_setup(
        &self,
        index: usize,
        rec: &RunRecord,
        setup: Option<&str>,
    ) -> Result<(), StoreError> {
        if Self::same_setup(rec, setup) {
            return Ok(());
        }
        Err(StoreError::OtherSetup {
            path: self.point_path(index).display().to_string(),
            found: rec.setup.clone().unwrap_or_default(),
            setup: setup.unwrap_or_default().to_string(),
        })
    }

    /// Write `results.csv`: every design point, finished or not.
    pub fn write_table(
        &self,
        names: &[String],
        responses: &[String],
        points: &[(String, Vec<f64>)],
        records: &[Option<RunRecord>],
    ) -> std::io::Result<PathBuf> {
        let mut w = csv::Writer::from_writer(Vec::new());
        let mut header: Vec<String> = vec!["run".into(), "index".into()];
        header.extend(names.iter().cloned());
        header.push("status".into());
        header.extend(responses.iter().cloned());
        header.extend(["wall_s".into(), "particle_steps".into(), "reason".into()]);
        w.write_record(&header).map_err(std::io::Error::other)?;
        for (i, ((run, x), rec)) in points.iter().zip(records).enumerate() {
            let mut row: Vec<String> = vec![run.clone(), (i + 1).to_string()];
            row.extend(x.iter().map(|v| format!("{v}")));
            match rec {
                None => {
                    row.push("pending".into());
                    row.extend(responses.iter().map(|_| String::new()));
                    row.extend([String::new(), String::new(), String::new()]);
                }
                Some(r) => {
                    row.push(match r.result.status {
                        Status::Done => "done".into(),
                        Status::Failed => "failed".into(),
                    });
                    for resp in responses {
                        row.push(
                            r.result
                                .responses
                                .get(resp)
                                .map_or(String::new(), |v| format!("{v}")),
                        );
                    }
                    row.push(format!("{:.3}", r.result.wall_s));
                    row.push(
                        r.result
                            .particle_steps
                            .map_or(String::new(), |v| format!("{v}")),
                    );
                    let mut why: Vec<String> = r.result.failure.iter().cloned().collect();
                    if r.result.failure.is_none() {
                        why.extend(r.result.missing.iter().map(|(k, v)| format!("{k}: {v}")));
                    }
                    row.push(why.join("; "));
                }
            }
            w.write_record(&row).map_err(std::io::Error::other)?;
        }
        let bytes = w
            .into_inner()
            .map_err(|e| std::io::Error::other(e.to_string()))?;
        let path = self.layout.results_csv();
        crate::util::atomic::write_atomic(&path, &bytes)?;
        Ok(path)
    }
}
