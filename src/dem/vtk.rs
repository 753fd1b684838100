//! Legacy VTK writers for ParaView: particles as points with radius,
//! velocity, angular velocity and id; walls as triangle polydata. Off the
//! hot path.

use crate::dem::particles::Vec3;
use std::io::{BufWriter, Write};
use std::path::Path;

pub fn write_particles(
    path: &Path,
    x: &[Vec3],
    r: &[f64],
    v: &[Vec3],
    w: &[Vec3],
    id: &[u64],
) -> std::io::Result<()> {
    let mut f = BufWriter::new(std::fs::File::create(path)?);
    let n = x.len();
    writeln!(
        f,
        "# vtk DataFile Version 3.0\nrepose particles\nASCII\nDATASET POLYDATA"
    )?;
    writeln!(f, "POINTS {n} double")?;
    for p in x {
        writeln!(f, "{:e} {:e} {:e}", p.x, p.y, p.z)?;
    }
    writeln!(f, "VERTICES {n} {}", 2 * n)?;
    for i in 0..n {
        writeln!(f, "1 {i}")?;
    }
    writeln!(
        f,
        "POINT_DATA {n}\nSCALARS radius double 1\nLOOKUP_TABLE default"
    )?;
    for q in r {
        writeln!(f, "{q:e}")?;
    }
    writeln!(f, "SCALARS id double 1\nLOOKUP_TABLE default")?;
    for q in id {
        writeln!(f, "{q}")?;
    }
    for (name, a) in [("velocity", v), ("omega", w)] {
        writeln!(f, "VECTORS {name} double")?;
        for p in a {
            writeln!(f, "{:e} {:e} {:e}", p.x, p.y, p.z)?;
        }
    }
    f.flush()
}

pub fn write_triangles(path: &Path, tris: &[[Vec3; 3]]) -> std::io::Result<()> {
    let mut f = BufWriter::new(std::fs::File::create(path)?);
    let n = tris.len();
    writeln!(
        f,
        "# vtk DataFile Version 3.0\nrepose walls\nASCII\nDATASET POLYDATA"
    )?;
    writeln!(f, "POINTS {} double", 3 * n)?;
    for t in tris {
        for p in t {
            writeln!(f, "{:e} {:e} {:e}", p.x, p.y, p.z)?;
        }
    }
    writeln!(f, "POLYGONS {n} {}", 4 * n)?;
    for k in 0..n {
        writeln!(f, "3 {} {} {}", 3 * k, 3 * k + 1, 3 * k + 2)?;
    }
    f.flush()
}
