//! Triangle mesh wall with a cell grid over triangles. Vertices are welded
//! (equal coordinates) so contacts at shared edges and vertices can be
//! recognised and counted once.

use super::{Feature, Hit};
use crate::dem::particles::Vec3;
use std::collections::HashMap;

#[derive(Clone, Debug)]
pub struct TriMesh {
    verts: Vec<Vec3>,
    tris: Vec<[u32; 3]>,
    lo: Vec3,
    cell: f64,
    dims: [usize; 3],
    cell_start: Vec<u32>,
    cell_tris: Vec<u32>,
}

impl TriMesh {
    /// Build from triangles (metres), scaled by `scale` (e.g. 1e-3 for a CAD
    /// file in millimetres). Degenerate triangles are dropped.
    pub fn new(triangles: &[[Vec3; 3]], scale: f64) -> Result<Self, super::WallError> {
        let mut index: HashMap<[u64; 3], u32> = HashMap::new();
        let mut verts = Vec::new();
        let mut tris = Vec::new();
        for t in triangles {
            let p = t.map(|v| v * scale);
            if (p[1] - p[0]).cross(&(p[2] - p[0])).norm_squared() == 0.0 {
                continue;
            }
            let ids = p.map(|v| {
                *index
                    .entry([v.x.to_bits(), v.y.to_bits(), v.z.to_bits()])
                    .or_insert_with(|| {
                        verts.push(v);
                        (verts.len() - 1) as u32
                    })
            });
            tris.push(ids);
        }
        if tris.is_empty() {
            return Err(super::WallError(
                "mesh has no non-degenerate triangles".into(),
            ));
        }
        let mut lo = verts[0];
        let mut hi = verts[0];
        for v in &verts {
            lo = lo.inf(v);
            hi = hi.sup(v);
        }
        let mean_edge: f64 = tris
            .iter()
            .map(|t| (verts[t[1] as usize] - verts[t[0] as usize]).norm())
            .sum::<f64>()
            / tris.len() as f64;
        let ext = hi - lo;
        let diag = ext.norm().max(1e-12);
        let cell = mean_edge.max(diag / 128.0);
        let dims = [0, 1, 2].map(|k| ((ext[k] / cell).floor() as usize + 1).max(1));
        let ncell = dims[0] * dims[1] * dims[2];
        let mut lists: Vec<Vec<u32>> = vec![Vec::new(); ncell];
        for (k, t) in tris.iter().enumerate() {
            let a = verts[t[0] as usize];
            let (mut tl, mut th) = (a, a);
            for &v in &t[1..] {
                tl = tl.inf(&verts[v as usize]);
                th = th.sup(&verts[v as usize]);
            }
            let c0 = cell_of(&lo, cell, &dims, &tl);
            let c1 = cell_of(&lo, cell, &dims, &th);
            for ix in c0[0]..=c1[0] {
                for iy in c0[1]..=c1[1] {
                    for iz in c0[2]..=c1[2] {
                        lists[(iz * dims[1] + iy) * dims[0] + ix].push(k as u32);
                    }
                }
            }
        }
        let mut cell_start = Vec::with_capacity(ncell + 1);
        let mut cell_tris = Vec::new();
        cell_start.push(0);
        for l in &lists {
            cell_tris.extend_from_slice(l);
            cell_start.push(cell_tris.len() as u32);
        }
        Ok(Self {
            verts,
            tris,
            lo,
            cell,
            dims,
            cell_start,
            cell_tris,
        })
    }

    /// Read an STL file (ASCII or binary), coordinates times `scale`.
    pub fn from_stl(path: &std::path::Path, scale: f64) -> anyhow::Result<Self> {
        let t = super::stl::read(path)?;
        Ok(Self::new(&t, scale)?)
    }

    pub fn n_triangles(&self) -> usize {
        self.tris.len()
    }

    fn corners(&self, k: u32) -> [Vec3; 3] {
        self.tris[k as usize].map(|v| self.verts[v as usize])
    }

    pub fn triangles(&self) -> Vec<[Vec3; 3]> {
        (0..self.tris.len() as u32)
            .map(|k| self.corners(k))
            .collect()
    }

    /// Triangles closer than `reach` to `x`, in increasing index.
    pub(crate) fn candidates(&self, x: &Vec3, reach: f64, out: &mut impl FnMut(u32)) {
        let r = Vec3::repeat(reach);
        let c0 = cell_of(&self.lo, self.cell, &self.dims, &(x - r));
        let c1 = cell_of(&self.lo, self.cell, &self.dims, &(x + r));
        let mut found: Vec<u32> = Vec::new();
        for iz in c0[2]..=c1[2] {
            for iy in c0[1]..=c1[1] {
                for ix in c0[0]..=c1[0] {
                    let c = (iz * self.dims[1] + iy) * self.dims[0] + ix;
                    found.extend_from_slice(
                        &self.cell_tris
                            [self.cell_start[c] as usize..self.cell_start[c + 1] as usize],
                    );
                }
            }
        }
        found.sort_unstable();
        found.dedup();
        for k in found {
            let (p, _) = closest_on_triangle(x, &self.corners(k));
            if (x - p).norm_squared() < reach * reach {
                out(k);
            }
        }
    }

    // Large; kept out of the pass (meshes are rare in the inner loop).
    #[inline(never)]
    pub(crate) fn hit(&self, k: u32, x: &Vec3, r: f64) -> Option<Hit> {
        let t = self.tris[k as usize];
        let (p, region) = closest_on_triangle(x, &self.corners(k));
        let o = x - p;
        if o.norm_squared() >= r * r {
            return None;
        }
        let edge = |a: u32, b: u32| Feature::Edge(a.min(b), a.max(b));
        let feature = match region {
            Region::Face => Feature::Face,
            Region::Vertex(i) => Feature::Vertex(t[i]),
            Region::Edge(i, j) => edge(t[i], t[j]),
        };
        Hit::from_offset(o, r, feature)
    }

    /// Whether triangle `k` contains the feature `f`.
    pub(crate) fn touches(&self, k: u32, f: Feature) -> bool {
        let t = self.tris[k as usize];
        match f {
            Feature::Edge(a, b) => t.contains(&a) && t.contains(&b),
            Feature::Vertex(v) => t.contains(&v),
            _ => false,
        }
    }
}

fn cell_of(lo: &Vec3, cell: f64, dims: &[usize; 3], x: &Vec3) -> [usize; 3] {
    [0, 1, 2].map(|k| (((x[k] - lo[k]) / cell).floor().max(0.0) as usize).min(dims[k] - 1))
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Region {
    Face,
    Vertex(usize),
    Edge(usize, usize),
}

/// Closest point on a triangle and the feature it lies on (Ericson,
/// Real-Time Collision Detection, 5.1.5).
pub(crate) fn closest_on_triangle(p: &Vec3, t: &[Vec3; 3]) -> (Vec3, Region) {
    let (a, b, c) = (t[0], t[1], t[2]);
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(&ap);
    let d2 = ac.dot(&ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Region::Vertex(0));
    }
    let bp = p - b;
    let d3 = ab.dot(&bp);
    let d4 = ac.dot(&bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Region::Vertex(1));
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, Region::Edge(0, 1));
    }
    let cp = p - c;
    let d5 = ab.dot(&cp);
    let d6 = ac.dot(&cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Region::Vertex(2));
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, Region::Edge(0, 2));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, Region::Edge(1, 2));
    }
    let denom = 1.0 / (va + vb + vc);
    let v = vb * denom;
    let w = vc * denom;
    (a + ab * v + ac * w, Region::Face)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_point_regions() {
        let t = [Vec3::zeros(), Vec3::x(), Vec3::y()];
        let (p, r) = closest_on_triangle(&Vec3::new(0.2, 0.2, 1.0), &t);
        assert_eq!(r, Region::Face);
        assert!((p - Vec3::new(0.2, 0.2, 0.0)).norm() < 1e-15);
        let (p, r) = closest_on_triangle(&Vec3::new(-1.0, -1.0, 0.0), &t);
        assert_eq!((p, r), (Vec3::zeros(), Region::Vertex(0)));
        let (p, r) = closest_on_triangle(&Vec3::new(0.5, -1.0, 0.3), &t);
        assert_eq!(r, Region::Edge(0, 1));
        assert!((p - Vec3::new(0.5, 0.0, 0.0)).norm() < 1e-15);
        let (p, r) = closest_on_triangle(&Vec3::new(1.0, 1.0, 0.0), &t);
        assert_eq!(r, Region::Edge(1, 2));
        assert!((p - Vec3::new(0.5, 0.5, 0.0)).norm() < 1e-15);
    }
}
