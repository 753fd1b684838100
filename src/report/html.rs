//! `report.html`: the report as one self-contained page, from the same
//! markdown as `report.md`.
//!
//! A markdown file opens as plain text outside a code forge, and its charts
//! are links to files beside it. The page carries everything itself: the
//! markdown is rendered by pulldown-cmark, every chart it shows or links
//! (an SVG under the output folder) is embedded as a data URI in a numbered
//! figure with its caption, the headings get anchors and a contents list,
//! and the style sheet is inline with print rules. There is no script, so
//! the page works offline and from a mail attachment. Links to the tables
//! (CSV, JSON) stay relative: they work while the page sits in its folder.
//!
//! The charts are embedded as `<img>` data URIs rather than inline `<svg>`
//! elements: each chart then keeps its own document, so identifiers that
//! two charts share cannot clash, and a browser reports each as an image
//! with a natural size (what the browser test checks).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use base64::Engine as _;
use pulldown_cmark::{CowStr, Event, HeadingLevel, Options, Parser, Tag};

/// Largest chart embedded: a bigger file stays a link (a chart repose
/// draws is far smaller; a planted huge file must not bloat the page).
const MAX_EMBEDDED_BYTES: u64 = 16 << 20;

/// Write `report.html` beside `report.md`: `markdown` rendered, with the
/// charts it names under `root` embedded.
pub fn write_html(root: &Path, title: &str, markdown: &str) -> std::io::Result<PathBuf> {
    let page = render(root, title, markdown);
    let path = root.join("report.html");
    crate::util::atomic::write_atomic(&path, page.as_bytes())?;
    Ok(path)
}

/// Write `report.html` again from the `report.md` under `root`, as it is
/// now: `plot` and `fit` redraw charts the page embeds. Nothing when there
/// is no `report.md` yet (the first `run` writes both).
pub fn refresh(root: &Path) -> std::io::Result<Option<PathBuf>> {
    let md = root.join("report.md");
    let text = match crate::util::atomic::read_plain(&md) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(e),
    };
    let title = text
        .lines()
        .find_map(|l| l.strip_prefix("# "))
        .unwrap_or("report")
        .to_string();
    write_html(root, &title, &text).map(Some)
}

/// A heading of the contents list.
struct Heading {
    level: usize,
    id: String,
    text: String,
}

/// The whole page for `markdown`, with charts under `root` embedded.
pub fn render(root: &Path, title: &str, markdown: &str) -> String {
    // Raw HTML in the markdown (a study's title or description) is shown
    // as text: the page carries no markup a study file wrote.
    let events: Vec<Event<'_>> = Parser::new_ext(
        markdown,
        Options::ENABLE_TABLES | Options::ENABLE_STRIKETHROUGH,
    )
    .map(|e| match e {
        Event::Html(t) | Event::InlineHtml(t) => Event::Text(t),
        e => e,
    })
    .collect();
    let mut out: Vec<Event<'_>> = Vec::with_capacity(events.len());
    let mut headings: Vec<Heading> = Vec::new();
    let mut figures = 0usize;
    let mut i = 0;
    while i < events.len() {
        match &events[i] {
            Event::Start(Tag::Heading { level, .. }) => {
                let end = closing(&events, i);
                let inner = &events[i + 1..end];
                let text = plain_text(inner);
                let id = unique_id(&slug(&text), &headings);
                let mut html = String::new();
                pulldown_cmark::html::push_html(&mut html, inner.iter().cloned());
                let n = level_number(*level);
                out.push(Event::Html(CowStr::from(format!(
                    "<h{n} id=\"{id}\">{html}</h{n}>\n"
                ))));
                headings.push(Heading { level: n, id, text });
                i = end + 1;
            }
            Event::Start(Tag::Paragraph) => {
                let end = closing(&events, i);
                let inner = &events[i + 1..end];
                match figures_only(root, inner) {
                    Some(charts) => {
                        for (file, caption) in charts {
                            figures += 1;
                            out.push(Event::Html(CowStr::from(figure(
                                root, &file, &caption, figures,
                            ))));
                        }
                    }
                    None => {
                        out.push(events[i].clone());
                        out.extend(inline_charts(root, inner, &mut figures));
                        out.push(events[end].clone());
                    }
                }
                i = end + 1;
            }
            e => {
                out.push(e.clone());
                i += 1;
            }
        }
    }
    let mut body = String::new();
    pulldown_cmark::html::push_html(&mut body, out.into_iter());
    page(title, &contents(&headings), &body)
}

/// Index of the event that closes the one opened at `start`.
fn closing(events: &[Event<'_>], start: usize) -> usize {
    let mut depth = 0usize;
    for (k, e) in events.iter().enumerate().skip(start) {
        match e {
            Event::Start(_) => depth += 1,
            Event::End(_) => {
                depth -= 1;
                if depth == 0 {
                    return k;
                }
            }
            _ => {}
        }
    }
    events.len() - 1
}

fn level_number(level: HeadingLevel) -> usize {
    match level {
        HeadingLevel::H1 => 1,
        HeadingLevel::H2 => 2,
        HeadingLevel::H3 => 3,
        HeadingLevel::H4 => 4,
        HeadingLevel::H5 => 5,
        HeadingLevel::H6 => 6,
    }
}

fn plain_text(events: &[Event<'_>]) -> String {
    let mut s = String::new();
    for e in events {
        match e {
            Event::Text(t) | Event::Code(t) => s.push_str(t),
            Event::SoftBreak | Event::HardBreak => s.push(' '),
            _ => {}
        }
    }
    s
}

/// A heading's anchor: lower-case letters and digits, words joined by '-'.
pub fn slug(text: &str) -> String {
    let mut s = String::new();
    for c in text.chars().flat_map(char::to_lowercase) {
        if c.is_alphanumeric() {
            s.push(c);
        } else if !s.ends_with('-') && !s.is_empty() {
            s.push('-');
        }
    }
    let s = s.trim_end_matches('-').to_string();
    if s.is_empty() { "section".into() } else { s }
}

fn unique_id(base: &str, taken: &[Heading]) -> String {
    let mut id = base.to_string();
    let mut k = 1;
    while taken.iter().any(|h| h.id == id) {
        k += 1;
        id = format!("{base}-{k}");
    }
    id
}

/// The chart file a destination names, when it is an SVG under `root`
/// that exists and is small enough to embed.
fn chart_file(root: &Path, dest: &str) -> Option<PathBuf> {
    let rel = Path::new(dest);
    let is_local = !dest.contains("://")
        && rel.is_relative()
        && rel
            .components()
            .all(|c| matches!(c, std::path::Component::Normal(_)));
    if !is_local || rel.extension().is_none_or(|e| e != "svg") {
        return None;
    }
    let path = root.join(rel);
    let meta = std::fs::symlink_metadata(&path).ok()?;
    (meta.is_file() && meta.len() <= MAX_EMBEDDED_BYTES).then_some(path)
}

/// A paragraph that holds only charts (images, or links to SVG charts,
/// with white space between): its charts and captions, each a figure of
/// its own.
fn figures_only(root: &Path, inner: &[Event<'_>]) -> Option<Vec<(PathBuf, String)>> {
    let mut charts = Vec::new();
    let mut i = 0;
    while i < inner.len() {
        match &inner[i] {
            Event::Start(Tag::Image { dest_url, .. })
            | Event::Start(Tag::Link { dest_url, .. }) => {
                let end = closing(inner, i);
                let file = chart_file(root, dest_url)?;
                charts.push((file, plain_text(&inner[i + 1..end])));
                i = end + 1;
            }
            Event::Text(t) if t.trim().is_empty() => i += 1,
            Event::SoftBreak | Event::HardBreak => i += 1,
            _ => return None,
        }
    }
    (!charts.is_empty()).then_some(charts)
}

/// A paragraph's events with every image of a chart embedded in place.
fn inline_charts<'a>(root: &Path, inner: &[Event<'a>], figures: &mut usize) -> Vec<Event<'a>> {
    let mut out = Vec::with_capacity(inner.len());
    let mut i = 0;
    while i < inner.len() {
        if let Event::Start(Tag::Image { dest_url, .. }) = &inner[i] {
            let end = closing(inner, i);
            if let Some(file) = chart_file(root, dest_url) {
                let alt = plain_text(&inner[i + 1..end]);
                *figures += 1;
                out.push(Event::InlineHtml(CowStr::from(image(&file, &alt))));
                i = end + 1;
                continue;
            }
        }
        out.push(inner[i].clone());
        i += 1;
    }
    out
}

fn image(file: &Path, alt: &str) -> String {
    match std::fs::read(file) {
        Ok(bytes) => format!(
            "<img src=\"data:image/svg+xml;base64,{}\" alt=\"{}\">",
            base64::engine::general_purpose::STANDARD.encode(bytes),
            escape(alt)
        ),
        Err(e) => format!(
            "<span class=\"missing\">[{}: {}]</span>",
            escape(alt),
            escape(&e.to_string())
        ),
    }
}

fn figure(root: &Path, file: &Path, caption: &str, n: usize) -> String {
    let name = file
        .strip_prefix(root)
        .unwrap_or(file)
        .to_string_lossy()
        .into_owned();
    format!(
        "<figure id=\"figure-{n}\">\n{}\n<figcaption>Figure {n}: {} <span class=\"file\">({})</span></figcaption>\n</figure>\n",
        image(file, caption),
        escape(caption),
        escape(&name)
    )
}

fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    pulldown_cmark_escape::escape_html(&mut out, s).expect("a String takes every write");
    out
}

/// The contents list: the second- and third-level headings.
fn contents(headings: &[Heading]) -> String {
    let mut s = String::from("<nav class=\"contents\">\n<h2>Contents</h2>\n<ul>\n");
    let mut open_sub = false;
    for h in headings.iter().filter(|h| (2..=3).contains(&h.level)) {
        if h.level == 3 && !open_sub {
            s.push_str("<ul>\n");
            open_sub = true;
        } else if h.level == 2 && open_sub {
            s.push_str("</ul>\n");
            open_sub = false;
        }
        let _ = writeln!(s, "<li><a href=\"#{}\">{}</a></li>", h.id, escape(&h.text));
    }
    if open_sub {
        s.push_str("</ul>\n");
    }
    s.push_str("</ul>\n</nav>\n");
    s
}

const STYLE: &str = "
body { font-family: system-ui, -apple-system, 'Segoe UI', sans-serif; line-height: 1.45;
       max-width: 60rem; margin: 2rem auto; padding: 0 1rem; color: #1d1d1f; }
h1 { font-size: 1.7rem; } h2 { border-bottom: 1px solid #ccc; margin-top: 2.2rem; }
table { border-collapse: collapse; margin: 1rem 0; font-size: 0.9rem; display: block; overflow-x: auto; }
th, td { border: 1px solid #ccc; padding: 0.25rem 0.5rem; text-align: left; }
th { background: #f2f2f2; }
code { background: #f4f4f4; padding: 0 0.2rem; }
figure { margin: 1.5rem 0; text-align: center; page-break-inside: avoid; }
figure img { max-width: 100%; height: auto; }
figcaption { font-size: 0.9rem; color: #444; margin-top: 0.3rem; }
figcaption .file { color: #888; }
nav.contents { background: #fafafa; border: 1px solid #ddd; padding: 0.5rem 1.2rem; }
nav.contents h2 { border: none; margin-top: 0.5rem; font-size: 1.1rem; }
.missing { color: #b00020; }
@media print {
  body { max-width: none; margin: 0; font-size: 10pt; }
  nav.contents { display: none; }
  h2 { page-break-after: avoid; }
  a { color: inherit; text-decoration: none; }
  table { display: table; }
}
";

fn page(title: &str, contents: &str, body: &str) -> String {
    // The contents list goes under the report's title (its first heading).
    let (top, rest) = match body.find("</h1>\n") {
        Some(k) => body.split_at(k + "</h1>\n".len()),
        None => ("", body),
    };
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n<meta name=\"generator\" content=\"repose {}\">\n<title>{}</title>\n<style>{STYLE}</style>\n</head>\n<body>\n<main>\n{top}{contents}{rest}</main>\n</body>\n</html>\n",
        env!("CARGO_PKG_VERSION"),
        escape(title)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const SVG: &str = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"10\" height=\"10\"><rect width=\"10\" height=\"10\"/></svg>";

    fn folder() -> tempfile::TempDir {
        let d = tempfile::tempdir().unwrap();
        std::fs::create_dir(d.path().join("charts")).unwrap();
        std::fs::write(d.path().join("charts/a.svg"), SVG).unwrap();
        std::fs::write(d.path().join("charts/b.svg"), SVG).unwrap();
        d
    }

    #[test]
    fn charts_are_embedded_as_numbered_figures_and_tables_kept() {
        let d = folder();
        let md = "# T\n\n## Fits\n\n![Pareto of effects](charts/a.svg)\n\n[Diagnostics](charts/b.svg)\n\n| a | b |\n|---|---|\n| 1 | 2 |\n\n[table](fits.csv)\n";
        let html = render(d.path(), "T", md);
        let b64 = base64::engine::general_purpose::STANDARD.encode(SVG);
        assert_eq!(html.matches(&b64).count(), 2, "{html}");
        assert!(html.contains("Figure 1: Pareto of effects"));
        assert!(html.contains("Figure 2: Diagnostics"));
        assert!(html.contains("<td>2</td>"));
        assert!(html.contains("<a href=\"fits.csv\">table</a>"));
        assert!(
            !html.contains("<p><figure"),
            "a figure is never inside a paragraph"
        );
        assert!(html.contains("<a href=\"#fits\">Fits</a>"));
        assert!(html.contains("<h2 id=\"fits\">Fits</h2>"));
        let (title, nav) = (html.find("<h1").unwrap(), html.find("<nav").unwrap());
        assert!(title < nav, "the contents list follows the title");
    }

    #[test]
    fn two_charts_on_one_line_are_two_figures() {
        let d = folder();
        let html = render(d.path(), "T", "![a](charts/a.svg) ![b](charts/b.svg)\n");
        assert!(
            html.contains("Figure 1: a") && html.contains("Figure 2: b"),
            "{html}"
        );
    }

    #[test]
    fn nothing_outside_the_folder_or_missing_is_embedded() {
        let d = folder();
        let outside = tempfile::NamedTempFile::new().unwrap();
        std::fs::write(outside.path(), SVG).unwrap();
        let md = format!(
            "![x]({})\n\n![y](../a.svg)\n\n![z](charts/none.svg)\n\n![w](https://example.org/a.svg)\n",
            outside.path().display()
        );
        let html = render(d.path(), "T", &md);
        assert!(!html.contains("base64"), "{html}");
        assert!(!html.contains("<figure"));
    }

    #[test]
    fn text_is_escaped_and_anchors_are_unique() {
        let d = folder();
        let html = render(d.path(), "a <b> & c", "## R²\n\n## R²\n\nx < y\n");
        assert!(html.contains("<title>a &lt;b&gt; &amp; c</title>"));
        assert!(
            html.contains("id=\"r²\"") && html.contains("id=\"r²-2\""),
            "{html}"
        );
        assert!(html.contains("x &lt; y"));
        let raw = render(
            d.path(),
            "T",
            "<script>alert(1)</script>\n\nA <b>bold</b> claim\n",
        );
        assert!(!raw.contains("<script>") && !raw.contains("<b>"), "{raw}");
        assert_eq!(
            slug("Against the reference: Table 9"),
            "against-the-reference-table-9"
        );
        assert_eq!(slug("***"), "section");
    }

    #[test]
    fn refresh_renders_the_report_beside_it_and_skips_a_folder_without_one() {
        let d = folder();
        assert_eq!(refresh(d.path()).unwrap(), None);
        std::fs::write(
            d.path().join("report.md"),
            "# My study\n\n![a](charts/a.svg)\n",
        )
        .unwrap();
        let page = std::fs::read_to_string(refresh(d.path()).unwrap().unwrap()).unwrap();
        assert!(page.contains("<title>My study</title>") && page.contains("Figure 1: a"));
    }

    #[test]
    fn the_page_has_no_script() {
        let d = folder();
        let html = render(d.path(), "T", "## A\n\n![a](charts/a.svg)\n");
        assert!(!html.to_lowercase().contains("<script"));
        assert!(html.starts_with("<!DOCTYPE html>"));
        assert!(html.contains("@media print"));
    }
}
