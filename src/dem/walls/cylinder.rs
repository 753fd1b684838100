//! A cylinder wall, optionally bounded along its axis: a thin tube with an
//! inside and an outside (the outlet pipe, the dish's rim). A grain inside
//! is pushed towards the axis, one outside (one that bounced over the
//! funnel's rim and falls past the pipe) away from it; each side only
//! within a radius of the surface. A bounded tube whose upper end is free
//! (`rim`, a dish's wall) also has that end's edge: a grain coming down
//! onto the rim meets the edge, where without it the wall would appear
//! around it at once, a grain deep, when its centre passed the end.

use super::{Feature, Hit};
use crate::dem::particles::Vec3;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cylinder {
    pub point: Vec3,
    pub axis: Vec3,
    pub radius: f64,
    pub span: Option<(f64, f64)>,
    /// The span's upper end is a free edge that grains can touch.
    pub rim: bool,
}

impl Cylinder {
    /// Axial coordinate, radial vector and its length.
    #[inline]
    fn split(&self, x: &Vec3) -> (f64, Vec3, f64) {
        let d = x - self.point;
        let s = d.dot(&self.axis);
        let q = d - self.axis * s;
        let rho = q.norm();
        (s, q, rho)
    }

    pub fn within(&self, x: &Vec3, reach: f64) -> bool {
        let (s, _, rho) = self.split(x);
        if let Some((lo, hi)) = self.span
            && (s < lo - reach || s > hi + reach)
        {
            return false;
        }
        (self.radius - rho).abs() < reach
    }

    #[inline]
    pub fn hit(&self, x: &Vec3, r: f64) -> Option<Hit> {
        let (s, q, rho) = self.split(x);
        if let Some((lo, hi)) = self.span {
            if self.rim && s > hi {
                return self.edge_hit(s - hi, q, rho, r);
            }
            if s < lo || s > hi {
                return None;
            }
        }
        let h = self.radius - rho;
        if h >= r || rho <= 0.0 {
            return None;
        }
        if h >= 0.0 {
            return Some(Hit {
                delta: r - h,
                en: -q / rho,
                h,
                feature: Feature::Primitive,
            });
        }
        // Outside: the same surface seen from the other side.
        let h = -h;
        (h < r).then(|| Hit {
            delta: r - h,
            en: q / rho,
            h,
            feature: Feature::Primitive,
        })
    }

    /// The contact with the rim's edge, a circle: `above` the grain's
    /// height over the end, `q`/`rho` its radial vector and length. It
    /// meets the side's contact continuously at the end's plane.
    fn edge_hit(&self, above: f64, q: Vec3, rho: f64, r: f64) -> Option<Hit> {
        let out = rho - self.radius;
        let h = above.hypot(out);
        if h >= r || h <= 0.0 || rho <= 0.0 {
            return None;
        }
        Some(Hit {
            delta: r - h,
            en: (self.axis * above + q / rho * out) / h,
            h,
            feature: Feature::Primitive,
        })
    }

    pub fn triangles(&self, extent: f64) -> Vec<[Vec3; 3]> {
        let (lo, hi) = self.span.unwrap_or((-extent, extent));
        super::ring(
            &self.axis,
            self.point + self.axis * lo,
            self.radius,
            self.point + self.axis * hi,
            self.radius,
            48,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inside_contact_points_to_axis() {
        let c = Cylinder {
            point: Vec3::zeros(),
            axis: Vec3::z(),
            radius: 1.0,
            span: None,
            rim: false,
        };
        let h = c.hit(&Vec3::new(0.95, 0.0, 3.0), 0.1).unwrap();
        assert!((h.delta - 0.05).abs() < 1e-14);
        assert!((h.en - Vec3::new(-1.0, 0.0, 0.0)).norm() < 1e-14);
        assert!(c.hit(&Vec3::new(0.5, 0.0, 0.0), 0.1).is_none());
    }

    #[test]
    fn outside_contact_points_away_and_far_outside_there_is_none() {
        let c = Cylinder {
            point: Vec3::zeros(),
            axis: Vec3::z(),
            radius: 1.0,
            span: Some((0.0, 1.0)),
            rim: false,
        };
        // A grain just outside the tube's wall touches it from outside.
        let h = c.hit(&Vec3::new(0.0, 1.04, 0.5), 0.1).unwrap();
        assert!((h.delta - 0.06).abs() < 1e-14, "{}", h.delta);
        assert!((h.en - Vec3::new(0.0, 1.0, 0.0)).norm() < 1e-14);
        assert!((h.h - 0.04).abs() < 1e-14);
        // Far outside (a grain that fell past the pipe): no contact, and
        // not a candidate, where it used to read as a huge overlap.
        let far = Vec3::new(0.0, 23.0, 0.5);
        assert!(c.hit(&far, 0.1).is_none());
        assert!(!c.within(&far, 0.2));
        assert!(c.within(&Vec3::new(0.0, 1.15, 0.5), 0.2));
        // Beyond the span, neither side touches.
        assert!(c.hit(&Vec3::new(0.0, 1.04, 1.5), 0.1).is_none());
    }

    /// A grain coming down onto a rim's edge, its centre just outside the
    /// wall's surface: without the edge it meets nothing until its centre
    /// passes the end, then the whole wall at once; with it the overlap
    /// grows from zero and matches the side's at the end's plane.
    #[test]
    fn a_rim_has_an_edge_and_it_meets_the_side_continuously() {
        let mut c = Cylinder {
            point: Vec3::zeros(),
            axis: Vec3::z(),
            radius: 1.0,
            span: Some((0.0, 1.0)),
            rim: false,
        };
        let r = 0.1;
        let path = |z: f64| Vec3::new(1.01, 0.0, z);
        // The old tube: nothing above the end, then 0.09 at once.
        assert!(c.hit(&path(1.0 + 1e-9), r).is_none());
        let side = c.hit(&path(1.0 - 1e-9), r).unwrap();
        assert!((side.delta - 0.09).abs() < 1e-7, "{}", side.delta);
        c.rim = true;
        // Coming down: no contact a radius above, then a growing overlap.
        assert!(c.hit(&path(1.0 + 0.0996), r).is_none());
        let mut last = 0.0;
        for k in (1..=99).rev() {
            let h = c.hit(&path(1.0 + 1e-3 * k as f64), r).unwrap();
            assert!(h.delta > last, "{k} {}", h.delta);
            last = h.delta;
        }
        let top = c.hit(&path(1.0 + 1e-9), r).unwrap();
        assert!((top.delta - side.delta).abs() < 1e-7);
        assert!(
            (top.en - side.en).norm() < 1e-6,
            "{:?} {:?}",
            top.en,
            side.en
        );
        // Straight above the edge the normal points up, out of the wall.
        let up = c.hit(&Vec3::new(1.0, 0.0, 1.05), r).unwrap();
        assert!((up.delta - 0.05).abs() < 1e-12);
        assert!((up.en - Vec3::z()).norm() < 1e-12);
        // Inside the dish, the edge pushes inwards and up.
        let inside = c.hit(&Vec3::new(0.95, 0.0, 1.05), r).unwrap();
        assert!(inside.en.x < 0.0 && inside.en.z > 0.0);
        // The lower end stays open.
        assert!(c.hit(&Vec3::new(1.01, 0.0, -1e-9), r).is_none());
    }
}
