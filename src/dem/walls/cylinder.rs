//! Inside of a cylinder, optionally bounded along its axis.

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
        self.radius - rho < reach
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
        Some(Hit {
            delta: r - h,
            en: -q / rho,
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
}
