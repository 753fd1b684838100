//! `repose picture`: a small stored run drawn as SVG, read back by resvg's
//! XML parser; one circle per grain in the top view of a single layer, a
//! grain beyond the dish counted and not drawn, and colours that grow
//! lighter with height.

const STUDY: &str = r#"
[study]
name = "picture"

[simulator]
kind = "dem"

[scene.powder]
grains = 300
diameter_um = 2000

[scene.container]
diameter_mm = 40

[[factors]]
name = "mu_s"
low = 0.2
high = 0.8
levels = 5

[design]
kind = "full_factorial"

[[responses]]
name = "aor_deg"
"#;

/// The circles of each view's grains group, as (cy, fill).
fn views(svg: &str) -> Vec<Vec<(f64, String)>> {
    svg.split("<g class=\"grains\"")
        .skip(1)
        .map(|group| {
            let group = &group[..group.find("</g>").unwrap()];
            group
                .split("<circle ")
                .skip(1)
                .map(|c| {
                    let attr = |name: &str| {
                        let at = c.find(&format!("{name}=\"")).unwrap() + name.len() + 2;
                        c[at..].split('"').next().unwrap().to_string()
                    };
                    (attr("cy").parse().unwrap(), attr("fill"))
                })
                .collect()
        })
        .collect()
}

fn luminance(hex: &str) -> f64 {
    let c = |k: usize| u8::from_str_radix(&hex[1 + 2 * k..3 + 2 * k], 16).unwrap() as f64;
    0.2126 * c(0) + 0.7152 * c(1) + 0.0722 * c(2)
}

#[test]
fn a_small_heap_is_drawn_a_circle_a_grain_coloured_by_height() {
    let dir = tempfile::tempdir().unwrap();
    let study = dir.path().join("picture.toml");
    std::fs::write(&study, STUDY).unwrap();
    let run = dir.path().join("runs/point-0002");
    std::fs::create_dir_all(&run).unwrap();
    // 25 grains of 1 mm radius 3 mm apart, each a little higher than the
    // last, and one that bounced out onto the floor 0.2 m away.
    let mut rows = String::new();
    for k in 0..25 {
        let (x, y, z) = (
            -0.006 + 0.003 * (k % 5) as f64,
            -0.006 + 0.003 * (k / 5) as f64,
            0.001 + 0.0002 * k as f64,
        );
        rows.push_str(&format!("{} {x} {y} {z} 0.001\n", k + 1));
    }
    rows.push_str("99 0.2 0 0.001 0.001\n");
    std::fs::write(
        run.join("heap.dump"),
        format!(
            "ITEM: TIMESTEP\n10\nITEM: NUMBER OF ATOMS\n26\nITEM: BOX BOUNDS ff ff ff\n-1 1\n-1 1\n0 1\nITEM: ATOMS id x y z radius\n{rows}"
        ),
    )
    .unwrap();
    std::fs::write(
        dir.path().join("runs/point-0002.json"),
        r#"{"schema":"repose.run/1","index":1,"run":"2","values":{"mu_s":0.5},"seed":1,"simulator":"x","result":{"status":"done","failure":null,"responses":{},"missing":{},"wall_s":1.0,"particle_steps":1.0,"notes":[]}}"#,
    )
    .unwrap();
    let svg_path = dir.path().join("heap.svg");
    crate::common::repose_ok(&[
        "picture".as_ref(),
        run.as_os_str(),
        "--study".as_ref(),
        study.as_os_str(),
        "--out".as_ref(),
        svg_path.as_os_str(),
    ]);
    let svg = std::fs::read_to_string(&svg_path).unwrap();
    let tree = resvg::usvg::Tree::from_str(&svg, &resvg::usvg::Options::default());
    assert!(tree.is_ok(), "well-formed SVG: {:?}", tree.err());
    assert!(svg.contains("Heap of point-0002 (run 2: mu_s 0.5): 26 grains"));
    // Every caption, tick and title lies on the canvas, measured in a real
    // font (the colour bar's caption once ran past the right edge).
    crate::charts_render::check_measured("heap picture", &svg);
    assert!(
        svg.contains("1 grain on the floor beyond the dish"),
        "{svg}"
    );
    let v = views(&svg);
    assert_eq!(v.len(), 2, "a side view and a top view");
    // From above, a single layer: every grain in the dish shows.
    assert_eq!(v[1].len(), 25);
    // From the side, the grains in a row along y overlap but each stands
    // a millimetre higher than the one in front of it, so each shows.
    assert_eq!(v[0].len(), 25);
    // In the side view cy is the height: the colour lightens with it.
    let mut side = v[0].clone();
    side.sort_by(|a, b| a.0.total_cmp(&b.0));
    for pair in side.windows(2) {
        assert!(
            luminance(&pair[1].1) > luminance(&pair[0].1),
            "{pair:?} darker higher up"
        );
    }
    // The walls: the dish's outline in both views, the funnel's in the side.
    assert_eq!(svg.matches("<g class=\"walls\"").count(), 2);
    assert!(
        svg.contains("<circle cx=\"0\" cy=\"0\" r=\"20\"/>"),
        "the dish from above"
    );
}
