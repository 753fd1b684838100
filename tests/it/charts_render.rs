//! Renders every chart type from synthetic inputs and checks what a reader
//! relies on: the text is there and large enough, the plot area holds drawn
//! content (rasterised with resvg), nothing lies outside the canvas, labels do
//! not collide, and the same input gives the same bytes. The extremes (one
//! term, a zero effect, 80 terms, a log-scale factor, a blocked
//! run) each render. `cargo test --test it charts_render:: -- --ignored` writes the
//! example SVGs under `figures/chart_examples/`.

use std::path::Path;

use repose::report::charts::*;

// ---------------------------------------------------------------- SVG reading

/// One SVG element as plotters writes it: tag, attributes, text content.
#[derive(Debug, Clone)]
struct Elem {
    tag: String,
    attrs: Vec<(String, String)>,
    text: String,
}

impl Elem {
    fn attr(&self, name: &str) -> Option<&str> {
        self.attrs
            .iter()
            .find(|(k, _)| k == name)
            .map(|(_, v)| v.as_str())
    }
    fn num(&self, name: &str) -> f64 {
        self.attr(name)
            .and_then(|v| v.trim_end_matches("px").parse().ok())
            .unwrap_or_else(|| panic!("<{}> lacks numeric {name}: {:?}", self.tag, self.attrs))
    }
    fn points(&self) -> Vec<(f64, f64)> {
        self.attr("points")
            .unwrap_or("")
            .split_whitespace()
            .map(|p| {
                let (x, y) = p.split_once(',').expect("x,y pair");
                (x.parse().unwrap(), y.parse().unwrap())
            })
            .collect()
    }
}

fn unescape(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&apos;", "'")
        .replace("&amp;", "&")
}

/// A small scanner for the flat SVG plotters writes (no nesting beyond <svg>).
fn elements(svg: &str) -> Vec<Elem> {
    let mut out = vec![];
    let mut rest = svg;
    while let Some(start) = rest.find('<') {
        rest = &rest[start + 1..];
        if rest.starts_with('/') || rest.starts_with('?') || rest.starts_with('!') {
            continue;
        }
        let end = rest.find('>').expect("tag is closed");
        let head = &rest[..end];
        let self_closing = head.ends_with('/');
        let head = head.trim_end_matches('/');
        let (tag, mut attr_text) = head.split_once(char::is_whitespace).unwrap_or((head, ""));
        let mut attrs = vec![];
        while let Some(eq) = attr_text.find("=\"") {
            let name = attr_text[..eq].trim().to_string();
            let after = &attr_text[eq + 2..];
            let close = after.find('"').expect("attribute closed");
            attrs.push((name, unescape(&after[..close])));
            attr_text = &after[close + 1..];
        }
        rest = &rest[end + 1..];
        let mut text = String::new();
        if tag == "text" && !self_closing {
            let close = rest.find("</text>").expect("text closed");
            text = unescape(rest[..close].trim());
            rest = &rest[close..];
        }
        out.push(Elem {
            tag: tag.to_string(),
            attrs,
            text,
        });
    }
    out
}

fn canvas_size(svg: &str) -> (f64, f64) {
    let root = elements(svg)
        .into_iter()
        .find(|e| e.tag == "svg")
        .expect("svg root");
    (root.num("width"), root.num("height"))
}

/// Axis-aligned box (x0, y0, x1, y1).
type BBox = (f64, f64, f64, f64);

/// Generous estimate of where a `<text>` element's glyphs fall: 0.55 em per
/// character (sans-serif average), ascent 0.75 em, descent 0.22 em, after
/// plotters' anchor, `dy` and rotation.
fn text_box(e: &Elem) -> BBox {
    let (x, y) = (e.num("x"), e.num("y"));
    let fs = e.num("font-size");
    let w = e.text.chars().count() as f64 * 0.55 * fs;
    let (u0, u1) = match e.attr("text-anchor").unwrap_or("start") {
        "middle" => (-w / 2.0, w / 2.0),
        "end" => (-w, 0.0),
        _ => (0.0, w),
    };
    let baseline = match e.attr("dy").unwrap_or("0") {
        "0.76em" => 0.76 * fs,
        "0.5ex" => 0.25 * fs,
        "-0.5ex" => -0.25 * fs,
        other => panic!("unexpected dy {other}"),
    };
    let (v0, v1) = (baseline - 0.75 * fs, baseline + 0.22 * fs);
    let angle = e
        .attr("transform")
        .map(|t| {
            t.trim_start_matches("rotate(")
                .split(',')
                .next()
                .unwrap()
                .trim()
                .parse::<f64>()
                .unwrap()
        })
        .unwrap_or(0.0);
    let corners = [(u0, v0), (u1, v0), (u0, v1), (u1, v1)].map(|(u, v)| {
        let (s, c) = angle.to_radians().sin_cos();
        (x + u * c - v * s, y + u * s + v * c)
    });
    let xs = corners.map(|p| p.0);
    let ys = corners.map(|p| p.1);
    (
        xs.iter().cloned().fold(f64::INFINITY, f64::min),
        ys.iter().cloned().fold(f64::INFINITY, f64::min),
        xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
        ys.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
    )
}

fn element_box(e: &Elem) -> Option<BBox> {
    let from_points = |p: &[(f64, f64)]| {
        if p.is_empty() {
            return None;
        }
        let f = |g: fn(f64, f64) -> f64, s: f64, sel: fn(&(f64, f64)) -> f64| {
            p.iter().map(sel).fold(s, g)
        };
        Some((
            f(f64::min, f64::INFINITY, |q| q.0),
            f(f64::min, f64::INFINITY, |q| q.1),
            f(f64::max, f64::NEG_INFINITY, |q| q.0),
            f(f64::max, f64::NEG_INFINITY, |q| q.1),
        ))
    };
    match e.tag.as_str() {
        "rect" => {
            let (x, y) = (e.num("x"), e.num("y"));
            Some((x, y, x + e.num("width"), y + e.num("height")))
        }
        "line" => from_points(&[(e.num("x1"), e.num("y1")), (e.num("x2"), e.num("y2"))]),
        "polyline" | "polygon" => from_points(&e.points()),
        "circle" => {
            let (x, y, r) = (e.num("cx"), e.num("cy"), e.num("r"));
            Some((x - r, y - r, x + r, y + r))
        }
        "text" => Some(text_box(e)),
        "svg" => None,
        other => panic!("unexpected element <{other}>"),
    }
}

fn overlap(a: BBox, b: BBox) -> f64 {
    let w = a.2.min(b.2) - a.0.max(b.0);
    let h = a.3.min(b.3) - a.1.max(b.1);
    if w > 0.0 && h > 0.0 { w * h } else { 0.0 }
}

// ------------------------------------------------------- measured text

/// DejaVu Sans, regular and bold: what Debian's browsers draw `sans-serif`
/// in, and wider than Liberation or Arial, so text that fits in it fits in
/// them. `.ci/install.sh` installs it (fonts-dejavu-core).
const DEJAVU: [&str; 2] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/truetype/dejavu/DejaVuSans-Bold.ttf",
];

fn font_database() -> std::sync::Arc<resvg::usvg::fontdb::Database> {
    static DB: std::sync::OnceLock<std::sync::Arc<resvg::usvg::fontdb::Database>> =
        std::sync::OnceLock::new();
    DB.get_or_init(|| {
        let mut db = resvg::usvg::fontdb::Database::new();
        for path in DEJAVU {
            let data = std::fs::read(path).unwrap_or_else(|e| {
                panic!("{path}: {e}; the measured text check needs DejaVu Sans (apt-get install fonts-dejavu-core)")
            });
            db.load_font_data(data);
        }
        db.set_sans_serif_family("DejaVu Sans");
        std::sync::Arc::new(db)
    })
    .clone()
}

/// Every text of `svg` as laid out in DejaVu Sans: (text, box).
fn measured_texts(svg: &str) -> Vec<(String, BBox)> {
    let opt = resvg::usvg::Options {
        fontdb: font_database(),
        ..Default::default()
    };
    let tree = resvg::usvg::Tree::from_str(svg, &opt).expect("usvg parses the chart");
    fn walk(g: &resvg::usvg::Group, out: &mut Vec<(String, BBox)>) {
        for node in g.children() {
            match node {
                resvg::usvg::Node::Group(g) => walk(g, out),
                resvg::usvg::Node::Text(t) => {
                    let b = t.abs_bounding_box();
                    let text: String = t.chunks().iter().map(|c| c.text().to_string()).collect();
                    out.push((
                        text.trim().to_string(),
                        (
                            b.left() as f64,
                            b.top() as f64,
                            b.right() as f64,
                            b.bottom() as f64,
                        ),
                    ));
                }
                _ => {}
            }
        }
    }
    let mut out = vec![];
    walk(tree.root(), &mut out);
    out
}

/// No text is clipped: each `<text>` laid out in a real font lies inside
/// the canvas (1 px of anti-aliasing slack), and no title is shortened with
/// an ellipsis. A text the font could not lay out would be missing from the
/// tree, so the counts must agree: a missing font fails here, never passes.
pub(crate) fn check_measured(name: &str, svg: &str) {
    let (w, h) = canvas_size(svg);
    let drawn = elements(svg)
        .into_iter()
        .filter(|e| e.tag == "text" && !e.text.trim().is_empty())
        .collect::<Vec<_>>();
    let measured = measured_texts(svg);
    assert_eq!(
        measured.len(),
        drawn.len(),
        "{name}: {} texts laid out of {}",
        measured.len(),
        drawn.len()
    );
    let tol = 1.0;
    for (text, b) in &measured {
        assert!(
            b.0 >= -tol && b.1 >= -tol && b.2 <= w + tol && b.3 <= h + tol,
            "{name}: {text:?} measured at {b:?} leaves the {w}×{h} canvas (clipped)"
        );
    }
    for t in drawn.iter().filter(|e| e.num("font-size") >= 20.0) {
        assert!(
            !t.text.trim().ends_with('…'),
            "{name}: the title is cut: {:?}",
            t.text
        );
    }
}

// ------------------------------------------------------------------- checks

/// Everything every chart must satisfy; `must_say` lists texts (title, axis
/// descriptions, legend entries) that must appear in some `<text>` element.
fn check_chart(name: &str, svg: &str, must_say: &[&str]) {
    let (w, h) = canvas_size(svg);
    let elems = elements(svg);
    let texts: Vec<&Elem> = elems.iter().filter(|e| e.tag == "text").collect();

    // Text present and at least 12 px.
    for s in must_say {
        assert!(
            texts.iter().any(|t| t.text.contains(s)),
            "{name}: no text holds {s:?}; texts: {:?}",
            texts.iter().map(|t| &t.text).collect::<Vec<_>>()
        );
    }
    for t in &texts {
        assert!(
            t.num("font-size") >= 12.0,
            "{name}: {:?} is smaller than 12 px",
            t.text
        );
    }

    check_layout(name, svg);

    // Rasterised: the drawing (without text, resvg is built without fonts)
    // stays on the canvas and the lower part of the chart, where the plots
    // are, holds coloured data pixels, not just grey axes and grid.
    let tree = resvg::usvg::Tree::from_str(svg, &resvg::usvg::Options::default())
        .unwrap_or_else(|e| panic!("{name}: usvg cannot parse the SVG: {e}"));
    let bb = tree.root().abs_stroke_bounding_box();
    assert!(
        bb.left() >= -1.5
            && bb.top() >= -1.5
            && bb.right() <= w as f32 + 1.5
            && bb.bottom() <= h as f32 + 1.5,
        "{name}: rendered drawing {bb:?} leaves the canvas"
    );
    let mut pixmap = resvg::tiny_skia::Pixmap::new(w as u32, h as u32).unwrap();
    resvg::render(
        &tree,
        resvg::tiny_skia::Transform::identity(),
        &mut pixmap.as_mut(),
    );
    let pw = w as usize;
    let first_row = (h as usize) * 3 / 10;
    let coloured = pixmap.pixels()[first_row * pw..]
        .iter()
        .filter(|p| {
            let (r, g, b) = (p.red() as i32, p.green() as i32, p.blue() as i32);
            p.alpha() > 0 && r.max(g).max(b) - r.min(g).min(b) > 40
        })
        .count();
    assert!(
        coloured > 150,
        "{name}: only {coloured} coloured pixels in the plot area"
    );
}

/// Geometry checks on the SVG text: every element inside the canvas, no two
/// texts overlapping.
fn check_layout(name: &str, svg: &str) {
    check_measured(name, svg);
    let (w, h) = canvas_size(svg);
    let elems = elements(svg);
    let texts: Vec<&Elem> = elems.iter().filter(|e| e.tag == "text").collect();

    // Nothing outside the canvas (strokes may reach 1.5 px past a coordinate).
    for e in &elems {
        if let Some(b) = element_box(e) {
            let tol = 1.5;
            assert!(
                b.0 >= -tol && b.1 >= -tol && b.2 <= w + tol && b.3 <= h + tol,
                "{name}: <{}> {:?} at {b:?} leaves the {w}×{h} canvas",
                e.tag,
                e.text
            );
        }
    }

    // No two texts collide (1 px² of anti-aliasing slack).
    for (i, a) in texts.iter().enumerate() {
        for b in &texts[i + 1..] {
            let o = overlap(text_box(a), text_box(b));
            assert!(
                o <= 1.0,
                "{name}: {:?} and {:?} overlap by {o:.1} px²",
                a.text,
                b.text
            );
        }
    }
}

fn check_deterministic<T: Clone>(name: &str, input: &T, draw: impl Fn(&T) -> String) {
    let a = draw(input);
    let b = draw(&input.clone());
    assert_eq!(a, b, "{name}: same input, different bytes");
}

// ----------------------------------------------------------------- fixtures

/// A smooth deterministic stand-in for noise.
fn wiggle(i: usize) -> f64 {
    ((i as f64) * 2.399_963).sin() * 0.5 + ((i as f64) * 0.7).cos() * 0.3
}

fn pareto_typical() -> ParetoInput {
    let terms = [
        "μs", "μr", "e", "Y", "ρ", "μs·μr", "μs·e", "μs·Y", "μs·ρ", "μr·e", "μr·Y", "μr·ρ", "e·Y",
        "e·ρ", "Y·ρ", "μs²", "μr²", "e²", "Y²", "ρ²",
    ];
    ParetoInput {
        title: "Pareto graph of effects: angle of repose".into(),
        response_label: "angle of repose (°)".into(),
        effects: terms
            .iter()
            .enumerate()
            .map(|(i, t)| {
                (
                    t.to_string(),
                    9.0 * wiggle(i) + if i < 2 { 6.0 } else { 0.0 },
                )
            })
            .collect(),
        threshold: 2.306,
        value_kind: EffectKind::TValue,
        order: ParetoOrder::Signed,
    }
}

fn pareto_one_term() -> ParetoInput {
    ParetoInput {
        title: "Pareto graph of effects: one-term model".into(),
        response_label: "bulk density (kg/m³)".into(),
        effects: vec![("μs".into(), -4.2)],
        threshold: 2.0,
        value_kind: EffectKind::StandardisedEffect,
        order: ParetoOrder::Signed,
    }
}

fn pareto_with_zero() -> ParetoInput {
    ParetoInput {
        title: "Pareto graph of effects: a term with no effect".into(),
        response_label: "discharge time (s)".into(),
        effects: vec![
            ("μs".into(), 3.5),
            ("μr".into(), 0.0),
            ("μs·μr".into(), -1.0),
        ],
        threshold: 2.571,
        value_kind: EffectKind::TValue,
        order: ParetoOrder::Signed,
    }
}

fn pareto_80(order: ParetoOrder) -> ParetoInput {
    ParetoInput {
        title: "Pareto graph of effects: 80 terms".into(),
        response_label: "angle of repose (°)".into(),
        effects: (0..80)
            .map(|i| {
                (
                    format!("x{}·x{}", i / 9 + 1, i % 9 + 1),
                    6.0 * wiggle(i + 3),
                )
            })
            .collect(),
        threshold: 1.99,
        value_kind: EffectKind::TValue,
        order,
    }
}

/// A hand-built surface y = 30 + 4 μs − 2 μr² + 3 log10(Y/1e7), with one run
/// blocked (no response) and deterministic scatter.
fn adjusted_input() -> AdjustedInput {
    let mu_s: Vec<f64> = (0..15).map(|i| 0.2 + 0.05 * (i % 5) as f64).collect();
    let mu_r: Vec<f64> = (0..15).map(|i| 0.05 + 0.1 * ((i / 5) % 3) as f64).collect();
    let young: Vec<f64> = (0..15)
        .map(|i| 10f64.powf(6.0 + 0.5 * (i % 7) as f64))
        .collect();
    let resid: Vec<f64> = (0..15)
        .map(|i| if i == 6 { f64::NAN } else { 0.8 * wiggle(i) })
        .collect();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let (m_s, m_r) = (mean(&mu_s), mean(&mu_r));
    let m_ly = mean(&young.iter().map(|y| y.log10()).collect::<Vec<_>>());
    let f_s = move |x: f64| 30.0 + 4.0 * x - 2.0 * m_r * m_r + 3.0 * (m_ly - 7.0);
    let f_r = move |x: f64| 30.0 + 4.0 * m_s - 2.0 * x * x + 3.0 * (m_ly - 7.0);
    let f_y = move |x: f64| 30.0 + 4.0 * m_s - 2.0 * m_r * m_r + 3.0 * (x.log10() - 7.0);
    let grid = |lo: f64, hi: f64, log: bool| -> Vec<f64> {
        (0..=20)
            .map(|i| {
                let t = i as f64 / 20.0;
                if log {
                    10f64.powf(lo.log10() + t * (hi.log10() - lo.log10()))
                } else {
                    lo + t * (hi - lo)
                }
            })
            .collect()
    };
    let panel = |label: &str, x: &[f64], f: &dyn Fn(f64) -> f64, lo: f64, hi: f64, log: bool| {
        let xs = grid(lo, hi, log);
        AdjustedPanel {
            factor_label: label.into(),
            log_x: log,
            points: partial_residual_points(x, f, &resid).unwrap(),
            line: xs.iter().map(|&x| (x, f(x))).collect(),
            band: xs.iter().map(|&x| (x, f(x) - 0.6, f(x) + 0.6)).collect(),
        }
    };
    AdjustedInput {
        title: "Adjusted response graph: angle of repose".into(),
        response_label: "angle of repose (°)".into(),
        panels: vec![
            panel("sliding friction μs (-)", &mu_s, &f_s, 0.2, 0.4, false),
            panel("rolling friction μr (-)", &mu_r, &f_r, 0.05, 0.25, false),
            panel("Young's modulus Y (Pa)", &young, &f_y, 1e6, 1e9, true),
        ],
        notes: vec!["Band: 95 % confidence of the model's mean.".into()],
    }
}

/// The adjusted fixture with Y squeezed into 2e6 … 5e6 Pa (less than a
/// decade on its log axis) and five panels, so the grid has two rows.
fn narrow_log_input() -> AdjustedInput {
    let mut narrow = adjusted_input();
    let squeeze = |x: f64| 2e6 + (x.log10() - 6.0) * 1e6;
    let p = &mut narrow.panels[2];
    p.points.iter_mut().for_each(|q| q.0 = squeeze(q.0));
    p.line.iter_mut().for_each(|q| q.0 = squeeze(q.0));
    p.band.iter_mut().for_each(|q| q.0 = squeeze(q.0));
    narrow.panels.push(narrow.panels[0].clone());
    narrow.panels.push(narrow.panels[1].clone());
    narrow
}

fn diagnostics_input() -> DiagnosticsInput {
    DiagnosticsInput {
        title: "Diagnostics: angle of repose".into(),
        response_label: "angle of repose (°)".into(),
        runs: (0..17)
            .map(|i| {
                let obs = 28.0 + 0.8 * i as f64;
                FittedRun {
                    id: format!("{}", i + 1),
                    observed: obs,
                    fitted: obs + 0.9 * wiggle(i),
                }
            })
            .collect(),
        omitted: vec![
            OmittedRun {
                id: "18".into(),
                reason: "blocked".into(),
            },
            OmittedRun {
                id: "19".into(),
                reason: "missing".into(),
            },
        ],
    }
}

fn series_input() -> SeriesInput {
    let run = |k: usize, total: f64, tau: f64, with_energy: bool| {
        let t: Vec<f64> = (0..=160).map(|i| i as f64 * 0.0125).collect();
        let m: Vec<f64> = t.iter().map(|t| total * (1.0 - (-t / tau).exp())).collect();
        let e: Vec<f64> = t
            .iter()
            .map(|t| 40.0 * (t / tau) * (-t / tau).exp())
            .collect();
        RunSeries {
            label: format!("run {k}"),
            time_s: t,
            discharged_mass_g: m,
            mass_flow_g: None,
            kinetic_energy_mj: with_energy.then_some(e),
        }
    };
    SeriesInput {
        title: "Discharge of three runs".into(),
        runs: vec![
            run(1, 50.0, 0.4, true),
            run(2, 48.0, 0.6, true),
            run(3, 45.0, 0.9, false),
        ],
        flow_window_s: 0.025,
    }
}

// -------------------------------------------------------------------- tests

#[test]
fn pareto_graph_renders_with_its_text() {
    let input = pareto_typical();
    let svg = pareto_graph(&input).unwrap();
    check_chart(
        "pareto",
        &svg,
        &[
            "Pareto graph of effects: angle of repose",
            "t value",
            "model term",
            "μs·μr",
            "μr²",
            "threshold ±2.306",
            "positive, significant",
            "angle of repose (°)",
        ],
    );
    check_deterministic("pareto", &input, |i| pareto_graph(i).unwrap());
}

#[test]
fn pareto_bars_run_from_largest_positive_to_largest_negative() {
    let input = pareto_typical();
    let svg = pareto_graph(&input).unwrap();
    // Term names are drawn left to right in bar order.
    let mut drawn: Vec<(f64, String)> = elements(&svg)
        .into_iter()
        .filter(|e| e.tag == "text" && input.effects.iter().any(|(n, _)| *n == e.text))
        .map(|e| (e.num("x"), e.text))
        .collect();
    drawn.sort_by(|a, b| a.0.total_cmp(&b.0));
    let value = |n: &str| input.effects.iter().find(|(m, _)| m == n).unwrap().1;
    let values: Vec<f64> = drawn.iter().map(|(_, n)| value(n)).collect();
    assert_eq!(values.len(), input.effects.len());
    assert!(values.windows(2).all(|w| w[0] >= w[1]), "{values:?}");
    assert!(values[0] > 0.0 && *values.last().unwrap() < 0.0);
}

#[test]
fn pareto_extremes_render() {
    let one = pareto_graph(&pareto_one_term()).unwrap();
    check_chart(
        "pareto one term",
        &one,
        &["μs", "standardised effect", "negative, significant"],
    );

    let zero = pareto_graph(&pareto_with_zero()).unwrap();
    check_chart("pareto zero effect", &zero, &["μr", "μs·μr"]);
    // The zero bar is still marked: a cap line at the zero level over its slot.
    let zero_caps = elements(&zero)
        .into_iter()
        .filter(|e| e.tag == "polyline" && e.attr("stroke-width") == Some("2"))
        .filter(|e| {
            let p = e.points();
            p.len() == 2 && p[0].1 == p[1].1 && (p[1].0 - p[0].0) > 10.0 && (p[1].0 - p[0].0) < 60.0
        })
        .count();
    assert!(
        zero_caps >= 3,
        "every bar, the zero one included, has its cap"
    );

    for order in [ParetoOrder::Signed, ParetoOrder::Magnitude] {
        let input = pareto_80(order);
        let svg = pareto_graph(&input).unwrap();
        check_chart("pareto 80 terms", &svg, &["x1·x1", "x9·x8", "80 terms"]);
        let names = elements(&svg)
            .into_iter()
            .filter(|e| e.tag == "text" && e.text.starts_with('x') && e.text.contains('·'))
            .count();
        assert_eq!(names, 80, "every term is named");
    }
}

#[test]
fn adjusted_response_graph_renders() {
    let input = adjusted_input();
    let svg = adjusted_response_graph(&input).unwrap();
    check_chart(
        "adjusted",
        &svg,
        &[
            "Adjusted response graph",
            "sliding friction μs (-)",
            "Young's modulus Y (Pa), log scale",
            "adjusted angle of repose (°)",
            "95 % confidence band",
            "1 run without a response (blocked or missing), not shown",
        ],
    );
    // The log axis is labelled in natural units: decades of Pa appear.
    let texts: Vec<String> = elements(&svg).into_iter().map(|e| e.text).collect();
    assert!(
        texts.iter().any(|t| t == "1e7") && texts.iter().any(|t| t == "1e8"),
        "{texts:?}"
    );
    check_deterministic("adjusted", &input, |i| adjusted_response_graph(i).unwrap());

    // A log factor spanning less than a decade, and five panels (two rows).
    let svg = adjusted_response_graph(&narrow_log_input()).unwrap();
    check_chart(
        "adjusted narrow log",
        &svg,
        &["Young's modulus Y (Pa), log scale"],
    );
    let ticks: Vec<String> = elements(&svg)
        .into_iter()
        .filter(|e| e.tag == "text" && e.text.ends_with("e6"))
        .map(|e| e.text)
        .collect();
    assert!(
        ticks.len() >= 3,
        "round ticks on a narrow log axis: {ticks:?}"
    );
    assert!(
        ticks.iter().all(|t| t.len() <= 5),
        "no long mantissas: {ticks:?}"
    );
}

/// Distance from `p` to the polyline `line`.
fn distance_to(line: &[(f64, f64)], p: (f64, f64)) -> f64 {
    line.windows(2)
        .map(|s| {
            let (a, b) = (s[0], s[1]);
            let (dx, dy) = (b.0 - a.0, b.1 - a.1);
            let len2 = dx * dx + dy * dy;
            let t = if len2 == 0.0 {
                0.0
            } else {
                (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / len2).clamp(0.0, 1.0)
            };
            ((a.0 + t * dx - p.0).powi(2) + (a.1 + t * dy - p.1).powi(2)).sqrt()
        })
        .fold(f64::INFINITY, f64::min)
}

/// For y = a + b·x1 + c·x2 exactly, fitted by itself, the residuals are 0 and
/// the adjusted points of x1 are a + b·x1 + c·mean(x2): they lie on x1's
/// effect line. Checked on the drawn SVG (circle centres against the drawn
/// line, in pixels), and the check is shown to catch points off the line.
#[test]
fn adjusted_points_of_an_exactly_linear_model_lie_on_the_effect_line() {
    let (a, b, c) = (10.0, 3.0, -2.0);
    let x1: Vec<f64> = (0..9).map(|i| (i % 3) as f64).collect();
    let x2: Vec<f64> = (0..9).map(|i| (i / 3) as f64 * 0.5).collect();
    let y: Vec<f64> = x1.iter().zip(&x2).map(|(p, q)| a + b * p + c * q).collect();
    let fitted = y.clone(); // the model is the truth, so it fits exactly
    let residuals: Vec<f64> = y.iter().zip(&fitted).map(|(o, f)| o - f).collect();
    let mean_x2 = x2.iter().sum::<f64>() / x2.len() as f64;
    let effect = |x: f64| a + b * x + c * mean_x2;

    let draw = |res: &[f64]| {
        let input = AdjustedInput {
            title: "exactly linear".into(),
            response_label: "y (-)".into(),
            panels: vec![AdjustedPanel {
                factor_label: "x1 (-)".into(),
                log_x: false,
                points: partial_residual_points(&x1, effect, res).unwrap(),
                line: vec![(0.0, effect(0.0)), (2.0, effect(2.0))],
                band: vec![
                    (0.0, effect(0.0) - 1.0, effect(0.0) + 1.0),
                    (2.0, effect(2.0) - 1.0, effect(2.0) + 1.0),
                ],
            }],
            notes: vec![],
        };
        adjusted_response_graph(&input).unwrap()
    };
    // Data points are the circles drawn at 0.85 opacity (the legend's marker
    // is opaque); the effect line is the sloped 2 px blue polyline.
    let offsets = |svg: &str| -> Vec<f64> {
        let elems = elements(svg);
        let line = elems
            .iter()
            .filter(|e| {
                e.tag == "polyline"
                    && e.attr("stroke").map(|s| s.eq_ignore_ascii_case("#0072B2")) == Some(true)
            })
            .map(|e| e.points())
            .find(|p| p.len() >= 2 && p[0].1 != p[p.len() - 1].1)
            .expect("sloped effect line");
        elems
            .iter()
            .filter(|e| e.tag == "circle" && e.attr("opacity") == Some("0.85"))
            .map(|e| distance_to(&line, (e.num("cx"), e.num("cy"))))
            .collect()
    };

    let on = offsets(&draw(&residuals));
    assert_eq!(on.len(), 9, "one point per run");
    // plotters rounds coordinates to whole pixels: half a pixel on each end.
    assert!(on.iter().all(|d| *d <= 1.5), "{on:?}");

    let shifted: Vec<f64> = (0..9).map(|i| if i == 4 { 2.0 } else { 0.0 }).collect();
    let off = offsets(&draw(&shifted));
    assert!(
        off.iter().any(|d| *d > 10.0),
        "a residual of 2 moves its point off the line: {off:?}"
    );
}

#[test]
fn diagnostic_charts_render_and_name_the_blocked_runs() {
    let input = diagnostics_input();
    let note = "2 runs not shown: 18 (blocked), 19 (missing).";
    let all = diagnostics_graph(&input).unwrap();
    check_chart(
        "diagnostics",
        &all,
        &[
            "Predicted against observed",
            "Residuals against fitted",
            "Normal quantile plot of residuals",
            "observed angle of repose (°)",
            "standard normal quantile (-)",
            "1:1 line",
            note,
        ],
    );
    for (name, svg) in [
        ("pred-obs", predicted_vs_observed_graph(&input).unwrap()),
        ("resid", residuals_vs_fitted_graph(&input).unwrap()),
        ("qq", normal_quantile_graph(&input).unwrap()),
    ] {
        check_chart(name, &svg, &[note, "run"]);
    }
    check_deterministic("diagnostics", &input, |i| diagnostics_graph(i).unwrap());

    // A single run still draws (no SD for the normal line; it is flat).
    let mut one = input.clone();
    one.runs.truncate(1);
    check_chart(
        "diagnostics one run",
        &diagnostics_graph(&one).unwrap(),
        &["1 run in the fit"],
    );
}

#[test]
fn time_series_chart_renders() {
    let input = series_input();
    let svg = time_series_graph(&input).unwrap();
    check_chart(
        "series",
        &svg,
        &[
            "Discharge of three runs",
            "discharged mass (g)",
            "mass flow (g per 25 ms)",
            "kinetic energy (mJ)",
            "time (s)",
            "run 1",
            "run 3",
            "No kinetic energy recorded: run 3.",
        ],
    );
    check_deterministic("series", &input, |i| time_series_graph(i).unwrap());

    // Nine runs: the colours repeat from run 8 on, dashed so that runs 1 and 8 differ.
    let mut many = input.clone();
    for k in 4..=9 {
        let mut r = many.runs[k % 3].clone();
        r.label = format!("run {k}");
        r.discharged_mass_g
            .iter_mut()
            .for_each(|m| *m *= 1.0 - 0.04 * k as f64);
        many.runs.push(r);
    }
    let svg = time_series_graph(&many).unwrap();
    check_chart("series nine runs", &svg, &["run 9"]);
    let blue_dashes = elements(&svg)
        .into_iter()
        .filter(|e| e.tag == "polyline" && e.attr("stroke") == Some("#0072B2"))
        .count();
    assert!(
        blue_dashes > 20,
        "run 8 is drawn dashed ({blue_dashes} dashes)"
    );

    // A run without samples is named in a note, the others still draw.
    let mut gap = input.clone();
    gap.runs.push(RunSeries {
        label: "run 4".into(),
        time_s: vec![],
        discharged_mass_g: vec![],
        mass_flow_g: None,
        kinetic_energy_mj: None,
    });
    check_chart(
        "series gap",
        &time_series_graph(&gap).unwrap(),
        &["No samples, not shown: run 4."],
    );
}

#[test]
fn inconsistent_inputs_are_errors_not_panics() {
    let mut s = series_input();
    s.runs[0].discharged_mass_g.pop();
    assert!(time_series_graph(&s).is_err());
    let mut d = diagnostics_input();
    d.runs[0].observed = f64::NAN;
    let msg = diagnostics_graph(&d).unwrap_err().to_string();
    assert!(msg.contains("run 1"), "{msg}");
    let mut a = adjusted_input();
    a.panels[2].points[0].0 = -1.0;
    assert!(adjusted_response_graph(&a).is_err());
}

/// Any term count, names of any length, zeros, ties and one dominant term:
/// the Pareto graph stays on its canvas with no colliding labels. Seeded, so
/// every run checks the same cases.
#[test]
fn pareto_stays_legible_for_arbitrary_models() {
    use proptest::prelude::*;
    let mut runner = seeded_runner(48);
    let term = (
        "[a-zμ]{1,3}(·[a-zμ]{1,3}){0,3}²?",
        prop_oneof![Just(0.0), -50.0..50.0f64, -1e4..1e4f64],
    );
    let model = (
        proptest::collection::vec(term, 1..=90),
        0.0..5.0f64,
        any::<bool>(),
    );
    runner
        .run(&model, |(effects, threshold, signed)| {
            let input = ParetoInput {
                title: "arbitrary".into(),
                response_label: "r (-)".into(),
                effects,
                threshold,
                value_kind: EffectKind::TValue,
                order: if signed {
                    ParetoOrder::Signed
                } else {
                    ParetoOrder::Magnitude
                },
            };
            let svg = pareto_graph(&input).unwrap();
            check_layout("pareto arbitrary", &svg);
            Ok(())
        })
        .unwrap();
}

fn seeded_runner(cases: u32) -> proptest::test_runner::TestRunner {
    use proptest::test_runner::{Config, RngSeed, TestRunner};
    TestRunner::new(Config {
        cases,
        rng_seed: RngSeed::Fixed(6),
        failure_persistence: None,
        ..Config::default()
    })
}

/// Scales from 1e-4 to 1e8, offsets, log and linear factors, blocked runs:
/// the adjusted response graph and the diagnostics stay on their canvas with
/// no colliding labels.
#[test]
fn panels_stay_legible_at_any_scale() {
    use proptest::prelude::*;
    let scale = prop_oneof![Just(1e-4), Just(1.0), Just(1e3), Just(1e8)];
    let case = (
        scale.clone(),
        -1e3..1e3f64,
        scale,
        1usize..=6,
        any::<bool>(),
        proptest::collection::vec((0.0..1.0f64, -1.0..1.0f64), 1..30),
    );
    seeded_runner(40)
        .run(&case, |(xs, x0, ys, n_panels, blocked, runs)| {
            let panel = |k: usize| {
                let log = k % 2 == 1;
                let x = |u: f64| {
                    if log {
                        xs * 10f64.powf(3.0 * u)
                    } else {
                        x0 + xs * u
                    }
                };
                let y = |u: f64| ys * (u - 0.5) * (k as f64 + 1.0);
                AdjustedPanel {
                    factor_label: format!("factor {k} (unit)"),
                    log_x: log,
                    points: runs
                        .iter()
                        .enumerate()
                        .map(|(i, &(u, e))| {
                            (
                                x(u),
                                if blocked && i == 0 {
                                    f64::NAN
                                } else {
                                    y(u) + ys * 0.1 * e
                                },
                            )
                        })
                        .collect(),
                    line: (0..=10)
                        .map(|i| (x(i as f64 / 10.0), y(i as f64 / 10.0)))
                        .collect(),
                    band: (0..=10)
                        .map(|i| {
                            let u = i as f64 / 10.0;
                            (x(u), y(u) - 0.1 * ys, y(u) + 0.1 * ys)
                        })
                        .collect(),
                }
            };
            let input = AdjustedInput {
                title: "arbitrary".into(),
                response_label: "response (unit)".into(),
                panels: (0..n_panels).map(panel).collect(),
                notes: vec![],
            };
            check_layout(
                "adjusted arbitrary",
                &adjusted_response_graph(&input).unwrap(),
            );
            let d = DiagnosticsInput {
                title: "arbitrary".into(),
                response_label: "response (unit)".into(),
                runs: runs
                    .iter()
                    .enumerate()
                    .map(|(i, &(u, e))| FittedRun {
                        id: i.to_string(),
                        observed: x0 * ys + ys * u,
                        fitted: x0 * ys + ys * (u + 0.1 * e),
                    })
                    .collect(),
                omitted: vec![],
            };
            check_layout("diagnostics arbitrary", &diagnostics_graph(&d).unwrap());
            Ok(())
        })
        .unwrap();
}

#[test]
fn long_axis_descriptions_wrap_instead_of_being_cut() {
    let mut d = diagnostics_input();
    d.response_label = "mass flow rate of the discharge (g per 25 ms)".into();
    let svg = diagnostics_graph(&d).unwrap();
    check_chart(
        "diagnostics long label",
        &svg,
        &["predicted mass flow rate", "of the discharge (g per 25 ms)"],
    );
    assert!(
        !elements(&svg).iter().any(|e| e.text.ends_with('…')),
        "two lines hold the whole description"
    );
}

#[test]
fn many_omitted_runs_are_all_named_on_wrapped_note_lines() {
    let mut d = diagnostics_input();
    d.omitted = (100..140)
        .map(|i| OmittedRun {
            id: format!("run {i}"),
            reason: "blocked".into(),
        })
        .collect();
    let svg = predicted_vs_observed_graph(&d).unwrap();
    check_chart("diagnostics many omitted", &svg, &["40 runs not shown"]);
    let notes: String = elements(&svg)
        .iter()
        .filter(|e| e.tag == "text")
        .map(|e| e.text.clone())
        .collect::<Vec<_>>()
        .join(" ");
    for i in 100..140 {
        assert!(
            notes.contains(&format!("run {i} (blocked)")),
            "run {i} is named"
        );
    }
}

#[test]
fn exact_fit_and_long_names_still_draw() {
    // Zero residuals everywhere: the residual axes open around 0.
    let mut d = diagnostics_input();
    d.runs.iter_mut().for_each(|r| r.fitted = r.observed);
    check_chart(
        "diagnostics exact fit",
        &diagnostics_graph(&d).unwrap(),
        &["Residuals against fitted"],
    );
    // Term names longer than any slot are rotated and shortened, never cut by the canvas.
    let mut p = pareto_with_zero();
    p.effects[0].0 = "a very long term name from a study with verbose factor names".repeat(2);
    let svg = pareto_graph(&p).unwrap();
    check_chart("pareto long names", &svg, &["a very long term name"]);
    assert!(
        elements(&svg).iter().any(|e| e.text.ends_with('…')),
        "shortened with an ellipsis"
    );
}

/// The checker itself catches text off the canvas and colliding labels.
#[test]
#[should_panic(expected = "leaves the")]
fn checker_catches_text_off_the_canvas() {
    let svg = r#"<svg width="100" height="50" viewBox="0 0 100 50" xmlns="http://www.w3.org/2000/svg">
<text x="90" y="10" dy="0.76em" text-anchor="start" font-family="sans-serif" font-size="13">too far right</text>
</svg>"#;
    check_chart("bad", svg, &[]);
}

/// Measured, not estimated: nine capital Ws fit the 0.55 em estimate
/// (64 px from x = 10 on a 100 px canvas) but not DejaVu Sans (about 1 em
/// each).
#[test]
#[should_panic(expected = "clipped")]
fn measured_check_catches_wide_glyphs_the_estimate_lets_through() {
    let svg = r#"<svg width="100" height="50" viewBox="0 0 100 50" xmlns="http://www.w3.org/2000/svg">
<text x="10" y="10" dy="0.76em" text-anchor="start" font-family="sans-serif" font-size="13">WWWWWWWWW</text>
</svg>"#;
    check_measured("wide", svg);
}

#[test]
#[should_panic(expected = "the title is cut")]
fn measured_check_catches_a_cut_title() {
    let svg = r#"<svg width="300" height="50" viewBox="0 0 300 50" xmlns="http://www.w3.org/2000/svg">
<text x="150" y="10" dy="0.76em" text-anchor="middle" font-family="sans-serif" font-size="20" font-weight="bold">Adjusted response o…</text>
</svg>"#;
    check_measured("cut", svg);
}

#[test]
#[should_panic(expected = "overlap")]
fn checker_catches_colliding_text() {
    let svg = r#"<svg width="300" height="50" viewBox="0 0 300 50" xmlns="http://www.w3.org/2000/svg">
<text x="10" y="10" dy="0.76em" text-anchor="start" font-family="sans-serif" font-size="13">first label</text>
<text x="40" y="12" dy="0.76em" text-anchor="start" font-family="sans-serif" font-size="13">second</text>
</svg>"#;
    check_chart("bad", svg, &[]);
}

/// Writes the example charts; run with `-- --ignored`.
#[test]
#[ignore]
fn write_chart_examples() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("figures/chart_examples");
    std::fs::create_dir_all(&dir).unwrap();
    let charts = [
        (
            "pareto_typical.svg",
            pareto_graph(&pareto_typical()).unwrap(),
        ),
        (
            "pareto_one_term.svg",
            pareto_graph(&pareto_one_term()).unwrap(),
        ),
        (
            "pareto_zero_effect.svg",
            pareto_graph(&pareto_with_zero()).unwrap(),
        ),
        (
            "pareto_80_terms.svg",
            pareto_graph(&pareto_80(ParetoOrder::Signed)).unwrap(),
        ),
        (
            "pareto_80_terms_magnitude.svg",
            pareto_graph(&pareto_80(ParetoOrder::Magnitude)).unwrap(),
        ),
        (
            "adjusted_response.svg",
            adjusted_response_graph(&adjusted_input()).unwrap(),
        ),
        (
            "adjusted_response_narrow_log.svg",
            adjusted_response_graph(&narrow_log_input()).unwrap(),
        ),
        (
            "diagnostics.svg",
            diagnostics_graph(&diagnostics_input()).unwrap(),
        ),
        (
            "time_series.svg",
            time_series_graph(&series_input()).unwrap(),
        ),
        (
            "refinement_regions.svg",
            regions_graph(&regions_input()).unwrap(),
        ),
    ];
    for (name, svg) in charts {
        write_svg(&dir.join(name), &svg).unwrap();
    }
}

/// Three refinement rounds whose region shrinks about one chosen point.
fn regions_input() -> RegionsInput {
    let round = |k: usize, w: f64| RoundRegions {
        label: format!("round {k} ({} runs)", 10 + 8 * k),
        regions: vec![vec![(0.5 - w, 0.5 + w), (0.4 - w / 2.0, 0.4 + w / 2.0)]],
        trust: vec![(0.45 - w, 0.55 + w), (0.35 - w, 0.45 + w)],
        chosen: vec![0.5, 0.4],
    };
    RegionsInput {
        title: "quickstart: solution regions by round".into(),
        axes: vec![
            ("rolling friction (-)".into(), 0.2, 0.75),
            ("restitution (-)".into(), 0.3, 0.6),
        ],
        rounds: vec![round(0, 0.15), round(1, 0.08), round(2, 0.03)],
    }
}

#[test]
fn refinement_regions_and_learning_curve_render() {
    let regions = regions_input();
    let svg = regions_graph(&regions).unwrap();
    check_chart(
        "regions",
        &svg,
        &["round 0 (10 runs)", "round 2 (26 runs)", "restitution"],
    );
    check_deterministic("regions", &(), |_| regions_graph(&regions).unwrap());
    // The major grid only: plotters' default minor mesh drew a line every
    // tenth of a tick over the regions (over a hundred grid lines).
    let grid_lines = svg.matches("stroke=\"#E0E0E0\"").count();
    assert!(
        (4..=30).contains(&grid_lines),
        "{grid_lines} grid lines in the regions chart"
    );
    let curve = LearningInput {
        title: "spherolac100-paper: runs to the calibrated answer".into(),
        one_shot: (14..=40).map(|n| (n, 0.5 / (n as f64 - 12.0))).collect(),
        one_shot_median: (14..=40).map(|n| (n, 0.5 / (n as f64 - 12.0))).collect(),
        adaptive: vec![
            (0..7)
                .map(|k| (14 + 4 * k, 0.3 / (1.0 + k as f64)))
                .collect(),
        ],
        within: 0.02,
        y_label: "largest |Δ| from the full table's answer".into(),
    };
    let svg = learning_graph(&curve).unwrap();
    check_chart(
        "learning curve",
        &svg,
        &["simulator runs", "adaptive refinement"],
    );
}

/// The time-series chart draws at most `max_runs` runs, and its title says
/// when it leaves some out.
#[test]
fn the_time_series_title_says_when_runs_are_left_out() {
    let d = tempfile::tempdir().unwrap();
    let layout = repose::layout::OutputLayout::new(d.path());
    let committed = Path::new(env!("CARGO_MANIFEST_DIR")).join("figures/quickstart/runs");
    let mut points = Vec::new();
    for i in 0..3 {
        let to = layout.point_series(i);
        std::fs::create_dir_all(to.parent().unwrap()).unwrap();
        let from = committed.join(format!("point-{:04}/series.csv", i + 1));
        std::fs::copy(from, to).unwrap();
        points.push(((i + 1).to_string(), vec![0.4, 0.051]));
    }
    let names = vec!["mu_r".to_string(), "e".to_string()];
    let chart = d.path().join("charts/time_series.svg");
    for (max, title) in [
        (2, "Discharge of 2 of the 3 simulated runs"),
        (8, "Discharge of the simulated runs"),
    ] {
        let written =
            repose::report::figures::write_time_series_chart(d.path(), &points, &names, max)
                .unwrap()
                .unwrap();
        assert_eq!(written, chart);
        let svg = std::fs::read_to_string(&chart).unwrap();
        assert!(svg.contains(title), "max {max}: no {title:?}");
        assert_eq!(svg.matches("run 3 (mu_r").count(), usize::from(max > 2));
    }
}
