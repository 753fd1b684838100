//! STL meshes: ASCII and binary files parse to the same triangles, and a
//! sphere dropped on a mesh floor comes to rest at the Hertz static overlap
//! delta = (m g / (4/3 Y* sqrt R))^(2/3) — once, even on a vertex shared by
//! six triangles and on a shared edge (each contact counted once).

use repose::dem::walls::stl;
use repose::dem::*;

const R: f64 = 0.001;
const Y: f64 = 2.6e7;
const NU: f64 = 0.3;
const RHO: f64 = 1500.0;

/// A floor of 2 x n x n triangles over [-h, h]^2 at z = 0.
fn floor(n: usize, h: f64) -> Vec<[Vec3; 3]> {
    let p = |i: usize, j: usize| {
        Vec3::new(
            -h + 2.0 * h * i as f64 / n as f64,
            -h + 2.0 * h * j as f64 / n as f64,
            0.0,
        )
    };
    let mut t = Vec::new();
    for i in 0..n {
        for j in 0..n {
            // alternate diagonals so interior vertices join 4 or 8 triangles
            if (i + j) % 2 == 0 {
                t.push([p(i, j), p(i + 1, j), p(i + 1, j + 1)]);
                t.push([p(i, j), p(i + 1, j + 1), p(i, j + 1)]);
            } else {
                t.push([p(i, j), p(i + 1, j), p(i, j + 1)]);
                t.push([p(i + 1, j), p(i + 1, j + 1), p(i, j + 1)]);
            }
        }
    }
    t
}

#[test]
fn ascii_and_binary_stl_parse_alike() {
    let tris = floor(4, 0.01);
    let dir = tempfile::tempdir().unwrap();
    let a = dir.path().join("a.stl");
    let b = dir.path().join("b.stl");
    std::fs::write(&a, stl::write_ascii(&tris)).unwrap();
    std::fs::write(&b, stl::write_binary(&tris)).unwrap();
    let ta = stl::read(&a).unwrap();
    let tb = stl::read(&b).unwrap();
    assert_eq!(ta.len(), 32);
    assert_eq!(tb.len(), 32);
    for (x, y) in ta.iter().zip(&tb) {
        for k in 0..3 {
            // binary STL stores f32
            assert!((x[k] - y[k]).norm() < 1e-9);
        }
    }
    for (x, y) in ta.iter().zip(&tris) {
        for k in 0..3 {
            assert!((x[k] - y[k]).norm() < 1e-12);
        }
    }
    let m = TriMesh::from_stl(&b, 1.0).unwrap();
    assert_eq!(m.n_triangles(), 32);
    assert!(stl::parse(b"garbage").is_err());
}

fn rest_height(x: f64, y: f64) -> f64 {
    let mat = Material {
        young: Y,
        poisson: NU,
        density: RHO,
    };
    let c = PairCoeffs {
        restitution: 0.3,
        sliding_friction: 0.5,
        rolling_friction: 0.0,
        cohesion: 0.0,
    };
    let mut s = Simulation::new(SimConfig {
        materials: vec![mat],
        pairs: vec![(0, 0, c)],
        gravity: Vec3::new(0.0, 0.0, -9.81),
        dt: 0.2 * rayleigh_time(R, RHO, Y, NU),
        skin: 0.5 * R,
        guards: Guards::default(),
    })
    .unwrap();
    s.add_wall(Wall::mesh(TriMesh::new(&floor(4, 0.01), 1.0).unwrap()), 0)
        .unwrap();
    s.add_particle(
        Vec3::new(x, y, R * 1.05),
        Vec3::zeros(),
        Vec3::zeros(),
        R,
        0,
    )
    .unwrap();
    s.step(40_000).unwrap();
    assert!(s.velocities()[0].norm() < 1e-4);
    s.positions()[0].z
}

#[test]
fn sphere_rests_on_mesh_floor_at_hertz_overlap() {
    let mass = 4.0 / 3.0 * std::f64::consts::PI * R.powi(3) * RHO;
    let ys = Y / (2.0 * (1.0 - NU * NU));
    let d = (mass * 9.81 / (4.0 / 3.0 * ys * R.sqrt())).powf(2.0 / 3.0);
    // face interior, a vertex shared by 8 triangles (origin), a shared edge
    for (x, y) in [(0.0012, 0.0031), (0.0, 0.0), (0.0025, 0.0)] {
        let z = rest_height(x, y);
        let got = R - z;
        assert!(
            (got - d).abs() / d < 0.01,
            "at ({x}, {y}): overlap {got} vs Hertz {d}"
        );
    }
}
