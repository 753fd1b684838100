//! Half-space plane wall.

use super::{Feature, Hit};
use crate::dem::particles::Vec3;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    pub point: Vec3,
    /// Unit normal towards the particles.
    pub normal: Vec3,
}

impl Plane {
    #[inline]
    pub fn distance(&self, x: &Vec3) -> f64 {
        (x - self.point).dot(&self.normal)
    }

    #[inline]
    pub fn hit(&self, x: &Vec3, r: f64) -> Option<Hit> {
        let d = self.distance(x);
        (d < r).then_some(Hit {
            delta: r - d,
            en: self.normal,
            h: d,
            feature: Feature::Primitive,
        })
    }

    pub fn triangles(&self, extent: f64) -> Vec<[Vec3; 3]> {
        let (u, v) = super::frame(&self.normal);
        let c = self.point;
        let (a, b, cc, d) = (
            c + (u + v) * extent,
            c + (v - u) * extent,
            c - (u + v) * extent,
            c + (u - v) * extent,
        );
        vec![[a, b, cc], [a, cc, d]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overlap_is_radius_minus_height() {
        let p = Plane {
            point: Vec3::zeros(),
            normal: Vec3::z(),
        };
        let h = p.hit(&Vec3::new(1.0, 2.0, 0.4), 0.5).unwrap();
        assert!((h.delta - 0.1).abs() < 1e-15);
        assert!(p.hit(&Vec3::new(0.0, 0.0, 0.6), 0.5).is_none());
    }
}
