//! Flat disk (two-sided): the funnel's stopper.

use super::{Feature, Hit};
use crate::dem::particles::Vec3;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Disk {
    pub centre: Vec3,
    pub normal: Vec3,
    pub radius: f64,
}

impl Disk {
    #[inline]
    fn offset(&self, x: &Vec3) -> Vec3 {
        let d = x - self.centre;
        let s = d.dot(&self.normal);
        let q = d - self.normal * s;
        let rho2 = q.norm_squared();
        if rho2 <= self.radius * self.radius {
            self.normal * s
        } else {
            let rho = rho2.sqrt();
            d - q * (self.radius / rho)
        }
    }

    pub fn distance(&self, x: &Vec3) -> f64 {
        self.offset(x).norm()
    }

    #[inline]
    pub fn hit(&self, x: &Vec3, r: f64) -> Option<Hit> {
        Hit::from_offset(self.offset(x), r, Feature::Primitive)
    }

    pub fn triangles(&self) -> Vec<[Vec3; 3]> {
        let (u, v) = super::frame(&self.normal);
        let n = 48;
        (0..n)
            .map(|k| {
                let t0 = 2.0 * std::f64::consts::PI * k as f64 / n as f64;
                let t1 = 2.0 * std::f64::consts::PI * (k + 1) as f64 / n as f64;
                [
                    self.centre,
                    self.centre + (u * t0.cos() + v * t0.sin()) * self.radius,
                    self.centre + (u * t1.cos() + v * t1.sin()) * self.radius,
                ]
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn face_and_rim_contacts() {
        let d = Disk {
            centre: Vec3::zeros(),
            normal: Vec3::z(),
            radius: 1.0,
        };
        let h = d.hit(&Vec3::new(0.5, 0.0, -0.05), 0.1).unwrap();
        assert!((h.delta - 0.05).abs() < 1e-14 && h.en.z < 0.0);
        // beyond the rim: distance to the rim circle
        let h = d.hit(&Vec3::new(1.06, 0.0, 0.08), 0.2).unwrap();
        assert!((h.h - 0.1).abs() < 1e-12);
    }
}
