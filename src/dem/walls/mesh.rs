//! Triangle mesh wall with a cell grid over triangles. Vertices are welded
//! (equal coordinates) so contacts at shared edges and vertices can be
//! recognised and counted once.

use super::{Feature, Hit};
use crate::dem::particles::Vec3;
use std::collections::HashMap;

#[derive(Clone, Debug)]
pub struct TriMesh {
    /// Each triangle's welded vertex indices (shared edges and vertices are
    /// recognised by them).
    tris: Vec<[u32; 3]>,
    /// Each triangle's corners, contiguous (the contact test reads them
    /// every step; through `verts` it would chase three indices).
    corners: Vec<[Vec3; 3]>,
    /// Each triangle's unit normal: a sphere farther than its radius from
    /// the plane cannot touch the triangle, a test of one dot product.
    normals: Vec<Vec3>,
    lo: Vec3,
    hi: Vec3,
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
        let corners: Vec<[Vec3; 3]> = tris.iter().map(|t| t.map(|v| verts[v as usize])).collect();
        let normals: Vec<Vec3> = corners
            .iter()
            .map(|[a, b, c]| (b - a).cross(&(c - a)).normalize())
            .collect();
        // A triangle goes into the cells it passes through (within half a
        // cell diagonal of the cell's centre), not every cell of its
        // bounding box: a long slanted facet (a funnel's cone) has a box
        // far larger than itself, and every cell of it would hand the
        // triangle to every grain there.
        let half_diag = 0.5 * cell * 3f64.sqrt();
        let mut lists: Vec<Vec<u32>> = vec![Vec::new(); ncell];
        for (k, t) in corners.iter().enumerate() {
            let (mut tl, mut th) = (t[0], t[0]);
            for v in &t[1..] {
                tl = tl.inf(v);
                th = th.sup(v);
            }
            let c0 = cell_of(&lo, cell, &dims, &tl);
            let c1 = cell_of(&lo, cell, &dims, &th);
            for ix in c0[0]..=c1[0] {
                for iy in c0[1]..=c1[1] {
                    for iz in c0[2]..=c1[2] {
                        let centre = lo
                            + Vec3::new(ix as f64 + 0.5, iy as f64 + 0.5, iz as f64 + 0.5) * cell;
                        let (p, _) = closest_on_triangle(&centre, t);
                        // (a hair over the diagonal: a facet that only
                        // grazes a corner must not be lost to rounding)
                        if (centre - p).norm() <= half_diag * (1.0 + 1e-9) {
                            lists[(iz * dims[1] + iy) * dims[0] + ix].push(k as u32);
                        }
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
            tris,
            corners,
            normals,
            lo,
            hi,
            cell,
            dims,
            cell_start,
            cell_tris,
        })
    }

    /// Read an STL file (ASCII or binary), coordinates times `scale`.
    pub fn from_stl(path: &std::path::Path, scale: f64) -> Result<Self, crate::dem::DemError> {
        let t = super::stl::read(path)?;
        Ok(Self::new(&t, scale)?)
    }

    pub fn n_triangles(&self) -> usize {
        self.tris.len()
    }

    fn corners(&self, k: u32) -> [Vec3; 3] {
        self.corners[k as usize]
    }

    pub fn triangles(&self) -> Vec<[Vec3; 3]> {
        (0..self.tris.len() as u32)
            .map(|k| self.corners(k))
            .collect()
    }

    /// Whether `x` lies `d` or farther from triangle `k`'s plane, so no
    /// closer than `d` to the triangle: one dot product before the
    /// closest-point test, which would give the same answer.
    #[inline]
    fn plane_beyond(&self, k: u32, x: &Vec3, d: f64) -> bool {
        let k = k as usize;
        self.normals[k].dot(&(x - self.corners[k][0])).abs() >= d
    }

    /// Triangles closer than `reach` to `x`, in increasing index.
    pub(crate) fn candidates(&self, x: &Vec3, reach: f64, out: &mut impl FnMut(u32)) {
        let r = Vec3::repeat(reach);
        // A grain whose reach misses the mesh's box has no candidate (the
        // cell lookup would clamp it onto the grid's edge cells: every grain
        // of a heap under a funnel would test the funnel's lowest facets).
        if (0..3).any(|k| x[k] + reach < self.lo[k] || x[k] - reach > self.hi[k]) {
            return;
        }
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
            if self.plane_beyond(k, x, reach) {
                continue;
            }
            let (p, _) = closest_on_triangle(x, &self.corners[k as usize]);
            if (x - p).norm_squared() < reach * reach {
                out(k);
            }
        }
    }

    // Large; kept out of the pass (meshes are rare in the inner loop).
    #[inline(never)]
    pub(crate) fn hit(&self, k: u32, x: &Vec3, r: f64) -> Option<Hit> {
        if self.plane_beyond(k, x, r) {
            return None;
        }
        let t = self.tris[k as usize];
        let (p, region) = closest_on_triangle(x, &self.corners[k as usize]);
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

    /// The cell lists hold a triangle only where it passes, so they must
    /// still find every triangle a brute-force search finds: long slanted
    /// facets (a funnel's cone, 64 around) and grains inside, outside and
    /// beyond the mesh's box.
    #[test]
    fn candidates_equal_brute_force_on_a_cone_of_slivers() {
        let n = 64;
        let ring = |z: f64, r: f64, k: usize| {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            Vec3::new(r * a.cos(), r * a.sin(), z)
        };
        let mut tris = Vec::new();
        for k in 0..n {
            let (a, b) = (ring(0.0, 0.005, k), ring(0.0, 0.005, k + 1));
            let (c, d) = (ring(0.026, 0.02, k + 1), ring(0.026, 0.02, k));
            tris.push([a, b, c]);
            tris.push([a, c, d]);
        }
        let mesh = TriMesh::new(&tris, 1.0).unwrap();
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut uniform = |lo: f64, hi: f64| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            lo + (hi - lo) * ((state >> 11) as f64 / (1u64 << 53) as f64)
        };
        let reach = 0.001;
        for _ in 0..20_000 {
            let x = Vec3::new(
                uniform(-0.025, 0.025),
                uniform(-0.025, 0.025),
                uniform(-0.005, 0.031),
            );
            let mut fast = Vec::new();
            mesh.candidates(&x, reach, &mut |k| fast.push(k));
            let brute: Vec<u32> = (0..mesh.n_triangles() as u32)
                .filter(|&k| {
                    let (p, _) = closest_on_triangle(&x, &mesh.corners(k));
                    (x - p).norm_squared() < reach * reach
                })
                .collect();
            assert_eq!(fast, brute, "at {x:?}");
        }
    }
}
