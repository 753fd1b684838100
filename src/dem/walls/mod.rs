//! Walls: plane, a cylinder (two-sided), a cone frustum (funnel), a disk (a
//! removable stopper) and triangle meshes. A wall reports, for a particle
//! centre, which of its parts ("sub" ids: 0 for primitives, the triangle for
//! meshes) are within reach, and the contact with one part.

// Validation is written `!(x > 0.0)` on purpose: NaN must fail it.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod cone;
pub mod cylinder;
pub mod disk;
pub mod mesh;
pub mod plane;
pub mod stl;

use crate::dem::particles::Vec3;
pub use cone::ConeFrustum;
pub use cylinder::Cylinder;
pub use disk::Disk;
pub use mesh::TriMesh;
pub use plane::Plane;
use std::sync::Arc;

/// Which feature of a mesh triangle the contact point lies on; used to drop
/// duplicate contacts at shared edges and vertices.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Feature {
    #[default]
    Primitive,
    Face,
    /// Edge between welded vertices (lower, higher).
    Edge(u32, u32),
    Vertex(u32),
}

/// A contact of a sphere with a wall part.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hit {
    /// Overlap r - h.
    pub delta: f64,
    /// Unit normal from the wall to the sphere centre.
    pub en: Vec3,
    /// Centre-to-wall distance.
    pub h: f64,
    pub feature: Feature,
}

impl Hit {
    /// The contact of a sphere of radius `r` whose centre sits at `offset`
    /// from the nearest wall point, if it overlaps (a centre exactly on the
    /// wall has no normal and is left to the other walls).
    #[inline]
    pub fn from_offset(offset: Vec3, r: f64, feature: Feature) -> Option<Hit> {
        let h2 = offset.norm_squared();
        if h2 >= r * r || h2 == 0.0 {
            return None;
        }
        let h = h2.sqrt();
        Some(Hit {
            delta: r - h,
            en: offset / h,
            h,
            feature,
        })
    }
}

/// A wall's geometry. Build with the constructors; meshes are shared
/// (`Arc`) so cloning a wall is cheap.
#[derive(Clone, Debug)]
pub enum Wall {
    Plane(Plane),
    Cylinder(Cylinder),
    Cone(ConeFrustum),
    Disk(Disk),
    Mesh(Arc<TriMesh>),
}

/// A wall geometry that is not valid.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
#[error("invalid wall: {0}")]
pub struct WallError(pub String);

fn unit(v: Vec3, what: &str) -> Result<Vec3, WallError> {
    let n = v.norm();
    if !(n.is_finite() && n > 0.0) {
        return Err(WallError(format!(
            "{what} must be a non-zero finite vector"
        )));
    }
    Ok(v / n)
}

impl Wall {
    /// Infinite plane through `point`; particles live on the side `normal`
    /// points to (a half-space wall, like LIGGGHTS `zplane`).
    pub fn plane(point: Vec3, normal: Vec3) -> Result<Self, WallError> {
        Ok(Wall::Plane(Plane {
            point,
            normal: unit(normal, "plane normal")?,
        }))
    }

    /// A cylinder of `radius` around the axis through `point` along `axis`,
    /// touched from inside or outside; `span` = Some((lo, hi)) bounds it
    /// along the axis (distances from `point`), None makes it infinite.
    pub fn cylinder(
        point: Vec3,
        axis: Vec3,
        radius: f64,
        span: Option<(f64, f64)>,
    ) -> Result<Self, WallError> {
        Wall::tube(point, axis, radius, span, false)
    }

    /// A bounded cylinder from `lo` to `hi` along the axis whose upper end
    /// is a free edge grains can land on: a dish's wall.
    pub fn rim(point: Vec3, axis: Vec3, radius: f64, span: (f64, f64)) -> Result<Self, WallError> {
        Wall::tube(point, axis, radius, Some(span), true)
    }

    fn tube(
        point: Vec3,
        axis: Vec3,
        radius: f64,
        span: Option<(f64, f64)>,
        rim: bool,
    ) -> Result<Self, WallError> {
        if !(radius > 0.0 && radius.is_finite()) {
            return Err(WallError("cylinder radius must be positive".into()));
        }
        if let Some((lo, hi)) = span
            && !(lo < hi)
        {
            return Err(WallError("cylinder span must have lo < hi".into()));
        }
        Ok(Wall::Cylinder(Cylinder {
            point,
            axis: unit(axis, "cylinder axis")?,
            radius,
            span,
            rim,
        }))
    }

    /// Cone frustum (a funnel) around the axis through `point` along `axis`:
    /// radius `r0` at axial distance `s0`, `r1` at `s1` (s0 < s1). The surface
    /// is two-sided; the ends are open.
    pub fn cone_frustum(
        point: Vec3,
        axis: Vec3,
        s0: f64,
        r0: f64,
        s1: f64,
        r1: f64,
    ) -> Result<Self, WallError> {
        if !(s0 < s1) || !(r0 >= 0.0) || !(r1 >= 0.0) || !(r0 + r1 > 0.0) {
            return Err(WallError(
                "cone frustum needs s0 < s1 and radii >= 0, not both 0".into(),
            ));
        }
        Ok(Wall::Cone(ConeFrustum::new(
            point,
            unit(axis, "cone axis")?,
            s0,
            r0,
            s1,
            r1,
        )))
    }

    /// Flat disk of `radius` centred at `centre` (two-sided): a stopper.
    pub fn disk(centre: Vec3, normal: Vec3, radius: f64) -> Result<Self, WallError> {
        if !(radius > 0.0 && radius.is_finite()) {
            return Err(WallError("disk radius must be positive".into()));
        }
        Ok(Wall::Disk(Disk {
            centre,
            normal: unit(normal, "disk normal")?,
            radius,
        }))
    }

    /// A triangle mesh (two-sided).
    pub fn mesh(mesh: TriMesh) -> Self {
        Wall::Mesh(Arc::new(mesh))
    }

    /// Call `out(sub)` for every part whose surface is closer than `reach`
    /// to `x`.
    pub(crate) fn candidates(&self, x: &Vec3, reach: f64, out: &mut impl FnMut(u32)) {
        match self {
            Wall::Plane(p) => {
                if p.distance(x) < reach {
                    out(0)
                }
            }
            Wall::Cylinder(c) => {
                if c.within(x, reach) {
                    out(0)
                }
            }
            Wall::Cone(c) => {
                if c.distance(x) < reach {
                    out(0)
                }
            }
            Wall::Disk(d) => {
                if d.distance(x) < reach {
                    out(0)
                }
            }
            Wall::Mesh(m) => m.candidates(x, reach, out),
        }
    }

    /// The contact of a sphere (centre `x`, radius `r`) with part `sub`.
    /// Inlined into the particle pass: returned through memory, the hit's
    /// fields were stored in pieces and reloaded whole, a store-forwarding
    /// stall that cost more than the test itself.
    #[inline(always)]
    pub(crate) fn hit(&self, sub: u32, x: &Vec3, r: f64) -> Option<Hit> {
        match self {
            Wall::Plane(p) => p.hit(x, r),
            Wall::Cylinder(c) => c.hit(x, r),
            Wall::Cone(c) => c.hit(x, r),
            Wall::Disk(d) => d.hit(x, r),
            Wall::Mesh(m) => m.hit(sub, x, r),
        }
    }

    /// Triangles approximating the wall for output (VTK): primitives are
    /// tessellated within `extent` of the origin for infinite ones.
    pub fn triangles(&self, extent: f64) -> Vec<[Vec3; 3]> {
        match self {
            Wall::Plane(p) => p.triangles(extent),
            Wall::Cylinder(c) => c.triangles(extent),
            Wall::Cone(c) => c.triangles(),
            Wall::Disk(d) => d.triangles(),
            Wall::Mesh(m) => m.triangles(),
        }
    }
}

/// Two unit vectors completing `a` to a right-handed orthonormal frame.
pub(crate) fn frame(a: &Vec3) -> (Vec3, Vec3) {
    let t = if a.x.abs() < 0.9 {
        Vec3::x()
    } else {
        Vec3::y()
    };
    let u = a.cross(&t).normalize();
    let v = a.cross(&u);
    (u, v)
}

/// Triangles of a ring of `n` quads between circles (centre c0, radius r0)
/// and (c1, r1) around axis `a`.
pub(crate) fn ring(a: &Vec3, c0: Vec3, r0: f64, c1: Vec3, r1: f64, n: usize) -> Vec<[Vec3; 3]> {
    let (u, v) = frame(a);
    let p = |c: Vec3, r: f64, k: usize| {
        let t = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
        c + (u * t.cos() + v * t.sin()) * r
    };
    let mut out = Vec::with_capacity(2 * n);
    for k in 0..n {
        let (a0, a1) = (p(c0, r0, k), p(c0, r0, k + 1));
        let (b0, b1) = (p(c1, r1, k), p(c1, r1, k + 1));
        out.push([a0, a1, b1]);
        out.push([a0, b1, b0]);
    }
    out
}
