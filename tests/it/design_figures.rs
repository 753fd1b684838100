//! The design figure: where the D-optimal search lands on the 6-factor,
//! 53-run case, against the published design and two references (a
//! 2000-start Fedorov search, the approximate-design upper bound).
//! `cargo test --release --test it design_figures:: -- --ignored` writes
//! `figures/design_dopt_starts.svg`.

use plotters::prelude::*;
use repose::design::d_optimal::Exchange;
use repose::design::factorial::full_factorial_coded;
use repose::fit::terms::{full_quadratic, model_row};
use repose::study::Factor;

#[test]
#[ignore]
fn figure_d_optimal_starts() {
    let factors: Vec<Factor> = (0..6)
        .map(|i| Factor::new(&format!("x{i}"), -1.0, 1.0))
        .collect();
    let terms = full_quadratic(6);
    let cands: Vec<Vec<f64>> = full_factorial_coded(&factors)
        .iter()
        .map(|x| model_row(&terms, x))
        .collect();
    let ex = Exchange::new(&cands, &[], terms.len(), 53);
    let seed = 1;
    let mut starts: Vec<f64> = ex
        .all_starts(100, seed)
        .into_iter()
        .flatten()
        .map(|r| r.0)
        .collect();
    starts.sort_by(|a, b| b.total_cmp(a));
    let polished = ex.best_of(100, seed).unwrap().log_det;

    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/figures/design_dopt_starts.svg"
    );
    let root = SVGBackend::new(path, (720, 440)).into_drawing_area();
    root.fill(&WHITE).unwrap();
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "D-optimal, 6 factors x 3 levels, 53 runs, 28 terms (seed 1)",
            ("sans-serif", 18),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(0f64..100f64, 91.6f64..93.3f64)
        .unwrap();
    chart
        .configure_mesh()
        .x_desc("start, sorted by its local optimum")
        .y_desc("log det(X'X), coded, natural log")
        .draw()
        .unwrap();
    chart
        .draw_series(
            starts
                .iter()
                .enumerate()
                .map(|(i, &v)| Circle::new((i as f64 + 0.5, v), 3, BLUE.filled())),
        )
        .unwrap()
        .label("local optimum of one start (modified Fedorov)")
        .legend(|(x, y)| Circle::new((x + 10, y), 3, BLUE.filled()));
    let refs = [
        (
            polished,
            "ours: best starts polished (default settings)",
            RED,
        ),
        (92.52, "2000-start Fedorov", GREEN),
        (91.73, "published design", BLACK),
        (93.18, "approximate-design upper bound", MAGENTA),
    ];
    for (v, label, colour) in refs {
        chart
            .draw_series(LineSeries::new(
                [(0.0, v), (100.0, v)],
                colour.stroke_width(2),
            ))
            .unwrap()
            .label(format!("{label}: {v:.2}"))
            .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], colour.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::LowerLeft)
        .draw()
        .unwrap();
    root.present().unwrap();
    println!(
        "wrote {path}: polished {polished:.4}, best start {:.4}",
        starts[0]
    );
}
