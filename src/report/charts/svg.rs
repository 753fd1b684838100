//! From drawing code to an SVG string, and from the string to a file.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::ChartError;

/// Runs `draw` on a white `width` × `height` canvas and returns the SVG text.
pub(crate) fn render<F>(width: u32, height: u32, draw: F) -> Result<String, ChartError>
where
    F: FnOnce(&DrawingArea<SVGBackend, Shift>) -> Result<(), ChartError>,
{
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (width, height)).into_drawing_area();
        root.fill(&WHITE)?;
        draw(&root)?;
        root.present()?;
    }
    Ok(xml_safe(out))
}

/// The SVG with every character XML 1.0 forbids (control characters other
/// than tab, line feed and carriage return) replaced by U+FFFD. The backend
/// escapes `<`, `&` and quotes but passes these through, and one of them in
/// a label (say, from a hand-edited model file) makes the whole chart
/// unreadable to every viewer. Study labels are refused at entry; this
/// keeps a chart valid whatever reaches it.
fn xml_safe(svg: String) -> String {
    let bad = |c: char| c.is_control() && !matches!(c, '\t' | '\n' | '\r');
    if !svg.contains(bad) {
        return svg;
    }
    svg.chars()
        .map(|c| if bad(c) { '\u{fffd}' } else { c })
        .collect()
}

/// Writes `svg` to `path` atomically: into a temporary file beside it, then
/// renamed over the target, so a reader never sees half a chart and an
/// interrupted run leaves the previous chart intact.
pub fn write_svg(path: &Path, svg: &str) -> std::io::Result<()> {
    // The shared atomic write: its temporary file names the host and pid,
    // so two writers of the same chart never share one, and a killed
    // writer's is swept.
    crate::util::atomic::write_atomic(path, svg.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_and_replaces_atomically() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("chart.svg");
        write_svg(&path, "<svg>1</svg>").unwrap();
        write_svg(&path, "<svg>2</svg>").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "<svg>2</svg>");
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(left.len(), 1, "no temporary file is left behind");
    }

    #[test]
    fn a_missing_folder_is_made_and_a_file_in_its_place_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("no/such/folder/chart.svg");
        write_svg(&path, "<svg/>").unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "<svg/>");
        std::fs::write(dir.path().join("file"), "x").unwrap();
        let e = write_svg(&dir.path().join("file/chart.svg"), "<svg/>").unwrap_err();
        assert!(e.to_string().contains("file"), "{e}");
    }

    #[test]
    fn render_gives_an_svg_document_of_the_asked_size() {
        let svg = render(300, 200, |_| Ok(())).unwrap();
        assert!(svg.starts_with("<svg"));
        assert!(svg.contains("width=\"300\"") && svg.contains("height=\"200\""));
    }

    #[test]
    fn control_characters_in_text_leave_valid_xml() {
        let svg = render(200, 100, |root| {
            root.draw(&Text::new(
                "a\u{1}b <c> & \"d\"\tline",
                (10, 50),
                ("sans-serif", 12),
            ))?;
            Ok(())
        })
        .unwrap();
        assert!(!svg.contains('\u{1}'));
        assert!(
            svg.contains("a\u{fffd}b &lt;c&gt; &amp; &quot;d&quot;"),
            "{svg}"
        );
        // resvg's XML parser reads it.
        let tree = resvg::usvg::Tree::from_str(&svg, &resvg::usvg::Options::default());
        assert!(tree.is_ok(), "{:?}", tree.err());
    }
}
