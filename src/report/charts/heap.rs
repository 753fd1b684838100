//! A picture of a run's end state without ParaView: a side view and a top
//! view of the grains as circles coloured by height (one colour bar for
//! both), the walls outlined, a scale bar in millimetres.
//!
//! The SVG is written by hand, not through plotters: plotters' backend
//! rounds every coordinate to a whole pixel, which at a readable size
//! moves a 0.7 mm grain by a fifth of its size. Each view is a group
//! scaled from millimetres, its circles' coordinates rounded to 0.01 mm.
//!
//! Size: a heap of 19 000 grains would be 19 000 circles per view, most of
//! them behind others. Each view keeps a coarse depth buffer, cells of a
//! fifth of the smallest grain's diameter (about a pixel at the picture's
//! scale): grains are visited nearest first, each covers the cells whose
//! centres its disk holds, and a grain whose every cell is covered
//! already is left out. What could show of a grain left out is thinner
//! than a cell. The grains kept are drawn farthest first, so the nearer
//! ones paint over them as in the view.

use std::fmt::Write as _;

use super::ChartError;
use super::style::{FONT, INK, LABEL_PX, MARGIN, NOTE_PX, REFERENCE, TICK_PX, TITLE_PX, fmt_num};
use crate::util::xml::xml_escape;

/// The walls to outline (lengths in m, the floor at z = 0, the axis at
/// x = y = 0).
#[derive(Clone, Debug)]
pub struct HeapWalls {
    pub container_radius: f64,
    pub container_wall_height: f64,
    /// The funnel: outlet height, cone's narrow and wide ends' heights,
    /// outlet and top radii.
    pub funnel: Option<FunnelOutline>,
}

#[derive(Clone, Debug)]
pub struct FunnelOutline {
    pub z_outlet: f64,
    pub z_cone_bottom: f64,
    pub z_cone_top: f64,
    pub r_outlet: f64,
    pub r_top: f64,
}

/// What to draw.
#[derive(Clone, Debug)]
pub struct HeapInput {
    pub title: String,
    /// Centres and radii (m).
    pub grains: Vec<([f64; 3], f64)>,
    pub walls: HeapWalls,
}

/// Width (px) of the widest view.
const VIEW_PX: f64 = 900.0;
/// Depth-buffer cells per smallest grain diameter.
const CELLS_PER_DIAMETER: f64 = 5.0;
/// The colour bar's caption.
const BAR_CAPTION: &str = "height of centre (mm)";

/// Space (px) between the views and beside the colour bar.
const GAP: f64 = 28.0;
const BAR_W: f64 = 18.0;

/// Viridis at nine stops (perceptually uniform, its lightness rising from
/// end to end, readable in grey and with the common colour-vision
/// deficiencies); between stops the colour is interpolated linearly.
const VIRIDIS: [[f64; 3]; 9] = [
    [68.0, 1.0, 84.0],
    [71.0, 44.0, 122.0],
    [59.0, 81.0, 139.0],
    [44.0, 113.0, 142.0],
    [33.0, 144.0, 141.0],
    [39.0, 173.0, 129.0],
    [92.0, 200.0, 99.0],
    [170.0, 220.0, 50.0],
    [253.0, 231.0, 37.0],
];

/// The colour of `t` in [0, 1] (clamped), as 8-bit RGB.
pub fn height_colour(t: f64) -> [u8; 3] {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let x = t * (VIRIDIS.len() - 1) as f64;
    let k = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = x - k as f64;
    let (a, b) = (VIRIDIS[k], VIRIDIS[k + 1]);
    [0, 1, 2].map(|c| (a[c] + (b[c] - a[c]) * f).round() as u8)
}

fn hex(c: [u8; 3]) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// A length in mm, rounded to 0.01 mm, without trailing zeros.
fn mm(v: f64) -> String {
    let s = format!("{:.2}", v);
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.')
    } else {
        &s
    };
    if s == "-0" {
        "0".to_string()
    } else {
        s.to_string()
    }
}

/// A grain seen in one view: its centre on the picture plane (mm, the
/// second coordinate upward), its radius (mm), its depth (smaller is
/// nearer the viewer) and its height (for its colour).
#[derive(Clone, Copy)]
struct Seen {
    u: f64,
    v: f64,
    r: f64,
    depth: f64,
    z: f64,
}

/// The grains that can show, farthest first.
fn visible(mut seen: Vec<Seen>) -> Vec<Seen> {
    if seen.is_empty() {
        return seen;
    }
    let r_min = seen.iter().map(|s| s.r).fold(f64::INFINITY, f64::min);
    let cell = 2.0 * r_min / CELLS_PER_DIAMETER;
    let (mut u0, mut v0, mut u1, mut v1) = (f64::INFINITY, f64::INFINITY, f64::MIN, f64::MIN);
    for s in &seen {
        u0 = u0.min(s.u - s.r);
        v0 = v0.min(s.v - s.r);
        u1 = u1.max(s.u + s.r);
        v1 = v1.max(s.v + s.r);
    }
    let nu = ((u1 - u0) / cell).ceil() as usize + 1;
    let nv = ((v1 - v0) / cell).ceil() as usize + 1;
    let mut covered = vec![false; nu * nv];
    seen.sort_by(|a, b| a.depth.total_cmp(&b.depth));
    let mut kept = Vec::new();
    for s in seen {
        let range = |c: f64, lo: f64, n: usize| {
            let a = (((c - s.r - lo) / cell).floor().max(0.0) as usize).min(n - 1);
            let b = (((c + s.r - lo) / cell).floor().max(0.0) as usize).min(n - 1);
            a..=b
        };
        let (iu, iv) = (range(s.u, u0, nu), range(s.v, v0, nv));
        let mut shows = false;
        let mut inside = Vec::new();
        for i in iu {
            for j in iv.clone() {
                // A cell belongs to the disk that holds its centre.
                let cu = u0 + (i as f64 + 0.5) * cell - s.u;
                let cv = v0 + (j as f64 + 0.5) * cell - s.v;
                if cu.hypot(cv) < s.r {
                    shows |= !covered[i * nv + j];
                    inside.push(i * nv + j);
                }
            }
        }
        if shows {
            for k in inside {
                covered[k] = true;
            }
            kept.push(s);
        }
    }
    kept.reverse();
    kept
}

/// A box in mm: lowest and highest u and v.
#[derive(Clone, Copy)]
struct Frame {
    u0: f64,
    u1: f64,
    v0: f64,
    v1: f64,
}

impl Frame {
    fn width(&self) -> f64 {
        self.u1 - self.u0
    }
    fn height(&self) -> f64 {
        self.v1 - self.v0
    }
}

/// The SVG of the heap: title, side view (from −y: x across, z up), top
/// view (from above: x across, y up), colour bar of the height, scale bar.
pub fn heap_picture(input: &HeapInput) -> Result<String, ChartError> {
    let chart = "heap picture";
    if input.grains.is_empty() {
        return Err(ChartError::Empty {
            chart,
            what: "no grains".into(),
        });
    }
    if let Some(bad) = input
        .grains
        .iter()
        .find(|(x, r)| !(x.iter().all(|c| c.is_finite()) && *r > 0.0 && r.is_finite()))
    {
        return Err(ChartError::Invalid {
            chart,
            what: format!("a grain at {:?} of radius {} m", bad.0, bad.1),
        });
    }
    let w = &input.walls;
    let k = 1e3; // m to mm
    let grains: Vec<([f64; 3], f64)> = input
        .grains
        .iter()
        .map(|(x, r)| (x.map(|c| c * k), r * k))
        .collect();
    let (rc, hc) = (w.container_radius * k, w.container_wall_height * k);
    let (z_lo, z_hi) = grains
        .iter()
        .fold((f64::INFINITY, f64::MIN), |(a, b), (x, _)| {
            (a.min(x[2]), b.max(x[2]))
        });
    let span = (z_hi - z_lo).max(1e-9);
    let colour = |z: f64| hex(height_colour((z - z_lo) / span));

    // Frames of the two views: the dish and the funnel, with a margin. A
    // grain that bounced out over the rim onto the floor beyond would
    // shrink the heap to a speck; it is left out and counted instead.
    let pad = 3.0;
    let r_view = rc.max(w.funnel.as_ref().map_or(0.0, |f| f.r_top * k)) + pad;
    // The side view reaches up to the pipe's top (the cone above it is
    // cut at the frame: it would double the picture's height for nothing).
    let top_z = grains
        .iter()
        .filter(|(x, _)| x[0].hypot(x[1]) <= r_view)
        .fold(hc, |a, (x, r)| a.max(x[2] + r))
        .max(w.funnel.as_ref().map_or(0.0, |f| f.z_cone_bottom * k));
    let side = Frame {
        u0: -r_view,
        u1: r_view,
        v0: -pad,
        v1: top_z + pad,
    };
    let top = Frame {
        u0: -r_view,
        u1: r_view,
        v0: -r_view,
        v1: r_view,
    };
    let in_view = |x: &[f64; 3]| x[0].abs() <= r_view && x[1].abs() <= r_view;
    let outside = grains.iter().filter(|(x, _)| !in_view(x)).count();
    // One scale for both views, the wider filling VIEW_PX.
    let s = VIEW_PX / side.width().max(top.width());
    let m = MARGIN as f64;
    let title_h = TITLE_PX * 1.6;
    let note_h = NOTE_PX * 1.4;
    let label_h = LABEL_PX * 1.5;
    let side_y = m + title_h + note_h + label_h;
    let top_y = side_y + side.height() * s + GAP + label_h;
    let bottom = top_y + top.height() * s;
    let scale_h = 40.0;
    let views_w = side.width().max(top.width()) * s;
    let bar_x = m + views_w + GAP;
    // Room for the bar's tick labels and for its caption under it, measured
    // as every chart measures its text.
    let caption_w = super::style::text_width(BAR_CAPTION, NOTE_PX);
    let width = bar_x + (BAR_W + 90.0).max(caption_w) + m;
    let height = bottom + scale_h + m;

    let mut svg = String::with_capacity(80 * grains.len());
    let _ = writeln!(
        svg,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{:.0}\" height=\"{:.0}\" viewBox=\"0 0 {:.0} {:.0}\" font-family=\"{FONT}\">",
        width, height, width, height
    );
    let ink = hex([INK.0, INK.1, INK.2]);
    let grey = hex([REFERENCE.0, REFERENCE.1, REFERENCE.2]);
    let _ = writeln!(
        svg,
        "<rect width=\"100%\" height=\"100%\" fill=\"#ffffff\"/>"
    );
    let _ = writeln!(
        svg,
        "<text x=\"{m}\" y=\"{:.1}\" font-size=\"{TITLE_PX}\" font-weight=\"bold\" fill=\"{ink}\">{}</text>",
        m + TITLE_PX,
        xml_escape(&input.title)
    );

    // The side view: x across, z up, depth y (the viewer at −y).
    let side_seen: Vec<Seen> = grains
        .iter()
        .filter(|(x, _)| in_view(x))
        .map(|(x, r)| Seen {
            u: x[0],
            v: x[2],
            r: *r,
            depth: x[1],
            z: x[2],
        })
        .collect();
    let top_seen: Vec<Seen> = grains
        .iter()
        .filter(|(x, _)| in_view(x))
        .map(|(x, r)| Seen {
            u: x[0],
            v: x[1],
            r: *r,
            depth: -x[2],
            z: x[2],
        })
        .collect();
    if outside > 0 {
        let _ = writeln!(
            svg,
            "<text x=\"{m}\" y=\"{:.1}\" font-size=\"{NOTE_PX}\" fill=\"{ink}\">{}</text>",
            m + title_h + NOTE_PX * 0.2,
            xml_escape(&format!(
                "{} on the floor beyond the dish, outside the views",
                super::style::count(outside, "grain")
            ))
        );
    }
    let side_kept = visible(side_seen);
    let top_kept = visible(top_seen);
    let n = grains.len();
    for (id, caption, y, kept, frame, walls) in [
        (
            "side",
            format!(
                "Side view (from −y), coloured by height: {} of {n} grains drawn, the rest hidden behind them",
                side_kept.len()
            ),
            side_y,
            &side_kept,
            side,
            side_walls(w, k),
        ),
        (
            "top",
            format!(
                "Top view (from above), coloured by height: {} of {n} grains drawn, the rest hidden below them",
                top_kept.len()
            ),
            top_y,
            &top_kept,
            top,
            top_walls(w, k),
        ),
    ] {
        let _ = writeln!(
            svg,
            "<text x=\"{m}\" y=\"{:.1}\" font-size=\"{LABEL_PX}\" fill=\"{ink}\">{}</text>",
            y - LABEL_PX * 0.5,
            xml_escape(&caption)
        );
        // The view's group: millimetres, v upward.
        let _ = writeln!(
            svg,
            "<g transform=\"translate({:.2} {:.2}) scale({:.5} {:.5})\">",
            m - frame.u0 * s,
            y + frame.v1 * s,
            s,
            -s
        );
        // Everything in the view stays within its frame.
        let _ = writeln!(
            svg,
            "<clipPath id=\"{id}\"><rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"/></clipPath>",
            mm(frame.u0),
            mm(frame.v0),
            mm(frame.width()),
            mm(frame.height())
        );
        let _ = writeln!(svg, "<g clip-path=\"url(#{id})\">");
        let _ = writeln!(svg, "<g class=\"grains\" stroke=\"none\">");
        for g in kept.iter() {
            let _ = writeln!(
                svg,
                "<circle cx=\"{}\" cy=\"{}\" r=\"{}\" fill=\"{}\"/>",
                mm(g.u),
                mm(g.v),
                mm(g.r),
                colour(g.z)
            );
        }
        let _ = writeln!(svg, "</g>");
        let stroke = 1.5 / s;
        let _ = writeln!(
            svg,
            "<g class=\"walls\" fill=\"none\" stroke=\"{grey}\" stroke-width=\"{:.4}\">",
            stroke
        );
        for wall in walls {
            svg.push_str(&wall.replace("DASH", &format!("{:.3}", 6.0 / s)));
            svg.push('\n');
        }
        let _ = writeln!(svg, "</g>\n</g>\n</g>");
    }

    // The colour bar: the height from the lowest grain centre to the highest.
    let bar_top = side_y;
    let bar_h = (bottom - side_y).min(320.0);
    let _ = writeln!(
        svg,
        "<defs><linearGradient id=\"height\" x1=\"0\" y1=\"1\" x2=\"0\" y2=\"0\">"
    );
    for i in 0..=16 {
        let t = i as f64 / 16.0;
        let _ = writeln!(
            svg,
            "<stop offset=\"{t:.4}\" stop-color=\"{}\"/>",
            hex(height_colour(t))
        );
    }
    let _ = writeln!(svg, "</linearGradient></defs>");
    let _ = writeln!(
        svg,
        "<rect x=\"{bar_x:.1}\" y=\"{bar_top:.1}\" width=\"{BAR_W}\" height=\"{bar_h:.1}\" fill=\"url(#height)\" stroke=\"{ink}\" stroke-width=\"1\"/>"
    );
    for i in 0..=4 {
        let t = i as f64 / 4.0;
        let y = bar_top + bar_h * (1.0 - t);
        let _ = writeln!(
            svg,
            "<line x1=\"{:.1}\" y1=\"{y:.1}\" x2=\"{:.1}\" y2=\"{y:.1}\" stroke=\"{ink}\"/><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"{TICK_PX}\" fill=\"{ink}\">{}</text>",
            bar_x + BAR_W,
            bar_x + BAR_W + 5.0,
            bar_x + BAR_W + 8.0,
            y + TICK_PX * 0.35,
            fmt_num(z_lo + span * t)
        );
    }
    let _ = writeln!(
        svg,
        "<text x=\"{bar_x:.1}\" y=\"{:.1}\" font-size=\"{NOTE_PX}\" fill=\"{ink}\">{BAR_CAPTION}</text>",
        bar_top + bar_h + NOTE_PX * 1.6
    );

    // The scale bar: a round length near a fifth of the view's width.
    let len = nice_length(views_w / s / 5.0);
    let y = bottom + scale_h * 0.45;
    let _ = writeln!(
        svg,
        "<path d=\"M{m:.1} {:.1}v6h{:.2}v-6\" fill=\"none\" stroke=\"{ink}\" stroke-width=\"2\"/><text x=\"{:.1}\" y=\"{:.1}\" font-size=\"{TICK_PX}\" fill=\"{ink}\">{} mm</text>",
        y - 6.0,
        len * s,
        m + len * s + 8.0,
        y + TICK_PX * 0.35,
        fmt_num(len)
    );
    svg.push_str("</svg>\n");
    Ok(svg)
}

/// 1, 2 or 5 times a power of ten, at most `v` (and at least 0.01).
fn nice_length(v: f64) -> f64 {
    let p = 10f64.powf(v.max(0.01).log10().floor());
    [5.0, 2.0, 1.0]
        .into_iter()
        .map(|f| f * p)
        .find(|l| *l <= v)
        .unwrap_or(p)
}

/// The walls' outlines in the side view (mm): container floor and walls,
/// funnel cone and pipe.
fn side_walls(w: &HeapWalls, k: f64) -> Vec<String> {
    let (rc, hc) = (w.container_radius * k, w.container_wall_height * k);
    let mut out = vec![format!(
        "<path d=\"M{} {}V0H{}V{}\"/>",
        mm(-rc),
        mm(hc),
        mm(rc),
        mm(hc)
    )];
    if let Some(f) = &w.funnel {
        for side in [-1.0, 1.0] {
            out.push(format!(
                "<path d=\"M{} {}L{} {}L{} {}\"/>",
                mm(side * f.r_outlet * k),
                mm(f.z_outlet * k),
                mm(side * f.r_outlet * k),
                mm(f.z_cone_bottom * k),
                mm(side * f.r_top * k),
                mm(f.z_cone_top * k)
            ));
        }
    }
    out
}

/// The walls' outlines in the top view: the container's wall, and the
/// funnel's top and outlet dashed (they hang above the heap).
fn top_walls(w: &HeapWalls, k: f64) -> Vec<String> {
    let mut out = vec![format!(
        "<circle cx=\"0\" cy=\"0\" r=\"{}\"/>",
        mm(w.container_radius * k)
    )];
    if let Some(f) = &w.funnel {
        for r in [f.r_top, f.r_outlet] {
            out.push(format!(
                "<circle cx=\"0\" cy=\"0\" r=\"{}\" stroke-dasharray=\"DASH\"/>",
                mm(r * k)
            ));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn walls() -> HeapWalls {
        HeapWalls {
            container_radius: 0.02,
            container_wall_height: 0.005,
            funnel: Some(FunnelOutline {
                z_outlet: 0.03,
                z_cone_bottom: 0.035,
                z_cone_top: 0.05,
                r_outlet: 0.005,
                r_top: 0.015,
            }),
        }
    }

    fn luminance(c: [u8; 3]) -> f64 {
        0.2126 * c[0] as f64 + 0.7152 * c[1] as f64 + 0.0722 * c[2] as f64
    }

    #[test]
    fn the_height_colours_grow_lighter_from_low_to_high() {
        let mut last = -1.0;
        for i in 0..=200 {
            let l = luminance(height_colour(i as f64 / 200.0));
            assert!(l > last, "step {i}: {l} after {last}");
            last = l;
        }
        assert_eq!(height_colour(-1.0), height_colour(0.0));
        assert_eq!(height_colour(2.0), [253, 231, 37]);
    }

    #[test]
    fn a_grain_behind_a_bigger_one_is_left_out_and_the_rest_drawn_far_first() {
        let at = |u: f64, depth: f64, r: f64| Seen {
            u,
            v: 0.0,
            r,
            depth,
            z: 0.0,
        };
        let kept = visible(vec![
            at(0.0, 5.0, 0.5),
            at(0.0, 1.0, 1.0),
            at(3.0, 9.0, 0.5),
        ]);
        let depths: Vec<f64> = kept.iter().map(|s| s.depth).collect();
        assert_eq!(depths, [9.0, 1.0]);
        // Beside it, partly in view, it stays.
        let kept = visible(vec![at(0.8, 5.0, 0.5), at(0.0, 1.0, 1.0)]);
        assert_eq!(kept.len(), 2);
    }

    #[test]
    fn lengths_round_to_a_hundredth_of_a_millimetre() {
        assert_eq!(mm(12.3456), "12.35");
        assert_eq!(mm(-0.001), "0");
        assert_eq!(mm(3.0), "3");
        assert_eq!(nice_length(23.0), 20.0);
        assert_eq!(nice_length(7.0), 5.0);
    }

    #[test]
    fn empty_and_broken_inputs_are_refused() {
        let mut input = HeapInput {
            title: "t".into(),
            grains: vec![],
            walls: walls(),
        };
        assert!(heap_picture(&input).is_err());
        input.grains.push(([0.0, 0.0, f64::NAN], 0.001));
        assert!(heap_picture(&input).is_err());
    }
}
