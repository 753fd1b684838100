//! STL reader, ASCII and binary. Returns the triangles' vertices; normals in
//! the file are ignored (contacts are two-sided).

use crate::dem::particles::Vec3;

#[derive(Debug, thiserror::Error)]
pub enum StlError {
    #[error("cannot read STL file {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("STL: {0}")]
    Format(String),
}

/// Parse STL bytes (ASCII if it starts with `solid` and is not a binary file
/// of consistent size; binary otherwise).
pub fn parse(bytes: &[u8]) -> Result<Vec<[Vec3; 3]>, StlError> {
    let binary_size_ok = bytes.len() >= 84 && {
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        bytes.len() == 84 + 50 * n
    };
    let starts_solid = bytes.len() >= 5 && bytes[..5].eq_ignore_ascii_case(b"solid");
    if starts_solid && !binary_size_ok {
        parse_ascii(bytes)
    } else if binary_size_ok {
        parse_binary(bytes)
    } else {
        Err(StlError::Format(
            "neither ASCII (starting with 'solid') nor binary (84 + 50 n bytes)".into(),
        ))
    }
}

pub fn read(path: &std::path::Path) -> Result<Vec<[Vec3; 3]>, StlError> {
    let bytes = std::fs::read(path).map_err(|source| StlError::Io {
        path: path.display().to_string(),
        source,
    })?;
    parse(&bytes)
}

fn parse_binary(b: &[u8]) -> Result<Vec<[Vec3; 3]>, StlError> {
    let n = u32::from_le_bytes([b[80], b[81], b[82], b[83]]) as usize;
    let f = |o: usize| f32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]) as f64;
    let mut out = Vec::with_capacity(n);
    for k in 0..n {
        let o = 84 + 50 * k + 12;
        let v = |j: usize| Vec3::new(f(o + 12 * j), f(o + 12 * j + 4), f(o + 12 * j + 8));
        out.push([v(0), v(1), v(2)]);
    }
    Ok(out)
}

fn parse_ascii(b: &[u8]) -> Result<Vec<[Vec3; 3]>, StlError> {
    let text = std::str::from_utf8(b)
        .map_err(|_| StlError::Format("ASCII STL is not valid UTF-8".into()))?;
    let mut out = Vec::new();
    let mut cur: Vec<Vec3> = Vec::with_capacity(3);
    for (ln, line) in text.lines().enumerate() {
        let mut it = line.split_whitespace();
        match it.next() {
            Some("vertex") => {
                let mut c = [0.0; 3];
                for v in &mut c {
                    *v = it
                        .next()
                        .and_then(|s| s.parse::<f64>().ok())
                        .ok_or_else(|| StlError::Format(format!("line {}: bad vertex", ln + 1)))?;
                }
                cur.push(Vec3::new(c[0], c[1], c[2]));
            }
            Some("endloop") => {
                if cur.len() != 3 {
                    return Err(StlError::Format(format!(
                        "line {}: a facet has {} vertices, expected 3",
                        ln + 1,
                        cur.len()
                    )));
                }
                out.push([cur[0], cur[1], cur[2]]);
                cur.clear();
            }
            _ => {}
        }
    }
    if out.is_empty() {
        return Err(StlError::Format("no facets found".into()));
    }
    Ok(out)
}

/// Write triangles as binary STL (used by tests and tools).
pub fn write_binary(tris: &[[Vec3; 3]]) -> Vec<u8> {
    let mut b = vec![0u8; 80];
    b.extend_from_slice(&(tris.len() as u32).to_le_bytes());
    for t in tris {
        let n = (t[1] - t[0]).cross(&(t[2] - t[0]));
        let n = if n.norm() > 0.0 { n.normalize() } else { n };
        for v in std::iter::once(&n).chain(t.iter()) {
            for c in [v.x, v.y, v.z] {
                b.extend_from_slice(&(c as f32).to_le_bytes());
            }
        }
        b.extend_from_slice(&[0, 0]);
    }
    b
}

/// Write triangles as ASCII STL.
pub fn write_ascii(tris: &[[Vec3; 3]]) -> String {
    use std::fmt::Write;
    let mut s = String::from("solid repose\n");
    for t in tris {
        let n = (t[1] - t[0]).cross(&(t[2] - t[0]));
        let n = if n.norm() > 0.0 { n.normalize() } else { n };
        let _ = writeln!(
            s,
            "  facet normal {:e} {:e} {:e}\n    outer loop",
            n.x, n.y, n.z
        );
        for v in t {
            let _ = writeln!(s, "      vertex {:e} {:e} {:e}", v.x, v.y, v.z);
        }
        s.push_str("    endloop\n  endfacet\n");
    }
    s.push_str("endsolid repose\n");
    s
}
