//! What a run writes besides its responses.

use serde::{Deserialize, Serialize};

/// Optional output of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSettings {
    /// Write VTK snapshots (particles and walls) at the end of each stage
    /// into this directory (created if missing); none when omitted.
    pub vtk_dir: Option<String>,
    /// Write the 1 ms time series (time, discharged mass, mass in the
    /// funnel, kinetic energy) to this CSV file; none when omitted (the
    /// outcome still holds it, see `SceneOutcome::write_time_series_csv`).
    pub time_series_csv: Option<String>,
    /// Write the end states of the fill and of the heap as `fill.dump` and
    /// `heap.dump` (LIGGGHTS' custom dump format, `scene::dump`) into this
    /// directory, so the run can be measured again without simulating it.
    pub dump_dir: Option<String>,
    /// Write a ParaView time series of the whole run (fill, discharge,
    /// heap): the grains every this many milliseconds of simulated time,
    /// and at the end of each stage, as VTK XML `.vtp` files with a
    /// `series.pvd` collection (`dem::frames`); none when omitted. A whole
    /// number from 1 up.
    /// (Read as any number, so that 0, -5 and 2.5 get the same message
    /// naming the key, not serde's "expected u64".)
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frames_every_ms: Option<f64>,
    /// The series' folder (default `frames`). In a campaign a relative
    /// folder is taken inside each run's own folder, so runs do not
    /// overwrite each other's frames.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frames_dir: Option<String>,
    /// Deflate the frames' arrays (zlib, VTK's `vtkZLibDataCompressor`);
    /// default false (raw binary: larger, quicker to write and to read).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub frames_zlib: Option<bool>,
}

/// The series' folder when `frames_dir` is not given.
pub const FRAMES_DIR: &str = "frames";

impl OutputSettings {
    /// The frames asked for: every how many ms, the folder, and whether
    /// deflated.
    pub fn frames(&self) -> Option<(u64, &str, bool)> {
        let every = self.frames_every_ms?;
        Some((
            every.max(1.0) as u64,
            self.frames_dir.as_deref().unwrap_or(FRAMES_DIR),
            self.frames_zlib.unwrap_or(false),
        ))
    }

    /// The settings of the output that must hold whatever the rest says.
    pub(super) fn check(&self, e: &mut Vec<String>) {
        match self.frames_every_ms {
            Some(v) if !(v >= 1.0 && v.fract() == 0.0 && v <= u32::MAX as f64) => e.push(format!(
                "scene.output.frames_every_ms = {v} must be a whole number of milliseconds from 1 up (a frame every 10 ms is 10; leave the key out for no frames)"
            )),
            Some(_) => {}
            None => {
                for (key, set) in [
                    ("frames_dir", self.frames_dir.is_some()),
                    ("frames_zlib", self.frames_zlib.is_some()),
                ] {
                    if set {
                        e.push(format!(
                            "scene.output.{key} is set but scene.output.frames_every_ms is not, so no frame would be written: add frames_every_ms = 10 (a frame every 10 ms of simulated time) or remove {key}"
                        ));
                    }
                }
            }
        }
        if self.frames_dir.as_deref() == Some("") {
            e.push(
                "scene.output.frames_dir = \"\" names no folder: give a folder such as \"frames\""
                    .to_string(),
            );
        }
    }
}
