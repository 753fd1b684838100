//! Cone frustum (a funnel wall): the surface of revolution of the segment
//! from (s0, r0) to (s1, r1) in the (axial, radial) plane. Two-sided; the
//! distance is to the segment, so the open rims act as edges.

use super::{Feature, Hit};
use crate::dem::particles::Vec3;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConeFrustum {
    pub point: Vec3,
    pub axis: Vec3,
    pub s0: f64,
    pub r0: f64,
    pub s1: f64,
    pub r1: f64,
    /// Segment direction (s1 - s0, r1 - r0) / length^2, cached.
    ds: f64,
    dr: f64,
    inv_len2: f64,
}

impl ConeFrustum {
    pub fn new(point: Vec3, axis: Vec3, s0: f64, r0: f64, s1: f64, r1: f64) -> Self {
        let (ds, dr) = (s1 - s0, r1 - r0);
        Self {
            point,
            axis,
            s0,
            r0,
            s1,
            r1,
            ds,
            dr,
            inv_len2: 1.0 / (ds * ds + dr * dr),
        }
    }

    /// Vector from the closest surface point to `x`, in 3-D.
    #[inline]
    fn offset(&self, x: &Vec3) -> Vec3 {
        let d = x - self.point;
        let s = d.dot(&self.axis);
        let q = d - self.axis * s;
        let rho = q.norm();
        let u = if rho > 0.0 {
            q / rho
        } else {
            super::frame(&self.axis).0
        };
        let t =
            (((s - self.s0) * self.ds + (rho - self.r0) * self.dr) * self.inv_len2).clamp(0.0, 1.0);
        let (cs, cr) = (self.s0 + t * self.ds, self.r0 + t * self.dr);
        self.axis * (s - cs) + u * (rho - cr)
    }

    pub fn distance(&self, x: &Vec3) -> f64 {
        self.offset(x).norm()
    }

    #[inline]
    pub fn hit(&self, x: &Vec3, r: f64) -> Option<Hit> {
        Hit::from_offset(self.offset(x), r, Feature::Primitive)
    }

    pub fn triangles(&self) -> Vec<[Vec3; 3]> {
        super::ring(
            &self.axis,
            self.point + self.axis * self.s0,
            self.r0,
            self.point + self.axis * self.s1,
            self.r1,
            48,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distance_to_a_45_degree_funnel() {
        // Radius equals the height: the surface is the line rho = s; a point
        // at (s, rho) = (1, 0) lies 1/sqrt(2) from it (geometry).
        let c = ConeFrustum::new(Vec3::zeros(), Vec3::z(), 0.0, 0.0001, 2.0, 2.0001);
        let d = c.distance(&Vec3::new(0.0, 0.0, 1.0));
        assert!((d - (0.5f64).sqrt()).abs() < 1e-3);
        let h = c.hit(&Vec3::new(0.9, 0.0, 1.0), 0.1).unwrap();
        // point at rho 0.9, s 1: distance (1 - 0.9 + 0.0001)/sqrt 2
        assert!((h.h - 0.1001 / 2f64.sqrt()).abs() < 1e-9);
        assert!(h.en.x < 0.0 && h.en.z > 0.0);
    }
}
