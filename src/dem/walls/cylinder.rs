//! A cylinder wall, optionally bounded along its axis: a thin tube with an
//! inside and an outside (the outlet pipe, the dish's rim). A grain inside
//! is pushed towards the axis, one outside (one that bounced over the
//! funnel's rim and falls past the pipe) away from it; each side only
//! within a radius of the surface.

use super::{Feature, Hit};
use crate::dem::particles::Vec3;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cylinder {
    pub point: Vec3,
    pub axis: Vec3,
    pub radius: f64,
    pub span: Option<(f64, f64)>,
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
        if let Some((lo, hi)) = self.span
            && (s < lo || s > hi)
        {
            return None;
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
}
