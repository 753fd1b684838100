//! The heap at the calibrated point: the first confirming run's settled
//! heap, drawn into `calibration/heap.svg` and shown in the report, so a
//! user sees the heap the calibration chose and not only its numbers.
//! Runs that kept no end state (a replay, an external program, a DEM study
//! with `dumps = false`) have no picture, and the report says nothing of it.

use std::path::Path;

use crate::calibrate::CalibrationReport;
use crate::layout::OutputLayout;
use crate::observe::{Event, Observer};
use crate::report::markdown::Section;
use crate::scene::remeasure::HEAP_DUMP;
use crate::study::Study;

/// The picture's file inside the calibration folder.
pub const HEAP_SVG: &str = "heap.svg";

/// Draw the first confirming run's heap and return the report's section,
/// or None when that run kept no heap. A picture that cannot be drawn is a
/// warning: it never costs the report.
pub fn section(
    study: &Study,
    cal: &CalibrationReport,
    out: &Path,
    obs: &dyn Observer,
) -> Option<Section> {
    let layout = OutputLayout::new(out);
    let dump = layout.confirm_work_dir(0).join(HEAP_DUMP);
    // Only a confirmation that ran now: a folder left by an earlier one
    // would show another point's heap.
    let confirmed = cal.confirmation.rows.iter().any(|r| r.simulated.is_some());
    if !confirmed || !dump.is_file() {
        return None;
    }
    let drawn = (|| -> Result<String, String> {
        let scene = study.scene_settings()?;
        let values: Vec<(String, f64)> = cal
            .chosen()
            .point
            .iter()
            .map(|p| (p.name.clone(), p.value))
            .collect();
        let at: Vec<String> = values
            .iter()
            .map(|(k, v)| format!("{k} {}", crate::util::fmt::fmt_num(*v)))
            .collect();
        let name = format!("the first confirming run ({})", at.join(", "));
        let (svg, _) = crate::report::heap_figure::heap_svg(&dump, &scene, &values, &name)?;
        let path = layout.calibration_file(HEAP_SVG);
        crate::report::charts::write_svg(&path, &svg)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(name)
    })();
    match drawn {
        Ok(name) => Some(Section {
            title: "The heap at the calibrated point".into(),
            body: format!(
                "The settled heap of {name}, seen from the side and from above, each grain coloured by its height.\n\n![the heap at the calibrated point](calibration/{HEAP_SVG})"
            ),
        }),
        Err(e) => {
            obs.event(Event::Warning(format!("heap picture not drawn: {e}")));
            None
        }
    }
}
