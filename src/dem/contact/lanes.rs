//! The numbers the contact law computes with: one contact at a time (`f64`)
//! or two at once ([`F2`], the two lanes of an SSE2 register on x86_64).
//!
//! The law is written once, generic over [`Real`]. Every lane operation is
//! the IEEE operation of the scalar one (add, sub, mul, div, sqrt are
//! exactly rounded in both; nothing is fused or reordered), so a contact
//! gives the same bits whichever lane computed it, and a trajectory does
//! not depend on how contacts were paired into lanes.
//!
//! Why lanes: the law is a chain of dependent square roots and divisions
//! (distance, sqrt(R* delta), sqrt(S_n m*), the Coulomb and rolling limits)
//! that waits on the divider; two contacts in one register go through the
//! chain together.

use crate::dem::particles::Vec3;
use std::ops::{Add, AddAssign, Div, Mul, Neg, Sub, SubAssign};

/// A number of one or more lanes.
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// Lanes per number.
    const LANES: usize;
    /// A per-lane condition.
    type Mask: Copy;
    fn splat(x: f64) -> Self;
    /// The number whose lane `l` is `f(l)`.
    fn gather(f: impl Fn(usize) -> f64) -> Self;
    fn lane(self, l: usize) -> f64;
    fn sqrt(self) -> Self;
    fn abs(self) -> Self;
    fn gt(self, o: Self) -> Self::Mask;
    /// Whether the condition holds in any lane.
    fn any(m: Self::Mask) -> bool;
    /// `a` in the lanes where `m` holds, else `b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
}

impl Real for f64 {
    const LANES: usize = 1;
    type Mask = bool;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        x
    }
    #[inline(always)]
    fn gather(f: impl Fn(usize) -> f64) -> Self {
        f(0)
    }
    #[inline(always)]
    fn lane(self, _: usize) -> f64 {
        self
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn gt(self, o: Self) -> bool {
        self > o
    }
    #[inline(always)]
    fn any(m: bool) -> bool {
        m
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m { a } else { b }
    }
}

#[cfg(target_arch = "x86_64")]
pub use sse2::F2;

#[cfg(not(target_arch = "x86_64"))]
pub use portable::F2;

#[cfg(target_arch = "x86_64")]
mod sse2 {
    use super::Real;
    use std::arch::x86_64::*;
    use std::ops::{Add, Div, Mul, Neg, Sub};

    // SAFETY (every `unsafe` below): the intrinsics need SSE2 and nothing
    // else, and SSE2 is part of the x86_64 baseline, so every CPU that runs
    // this build has it.

    /// Two f64 lanes in an SSE2 register (part of every x86_64 CPU).
    #[derive(Clone, Copy, Debug)]
    pub struct F2(__m128d);

    macro_rules! binop {
        ($tr:ident, $f:ident, $intr:ident) => {
            impl $tr for F2 {
                type Output = F2;
                #[inline(always)]
                fn $f(self, o: F2) -> F2 {
                    unsafe { F2($intr(self.0, o.0)) }
                }
            }
        };
    }
    binop!(Add, add, _mm_add_pd);
    binop!(Sub, sub, _mm_sub_pd);
    binop!(Mul, mul, _mm_mul_pd);
    binop!(Div, div, _mm_div_pd);

    impl Neg for F2 {
        type Output = F2;
        #[inline(always)]
        fn neg(self) -> F2 {
            // Flip the sign bits, as scalar negation does.
            unsafe { F2(_mm_xor_pd(self.0, _mm_set1_pd(-0.0))) }
        }
    }

    impl Real for F2 {
        const LANES: usize = 2;
        type Mask = __m128d;
        #[inline(always)]
        fn splat(x: f64) -> Self {
            unsafe { F2(_mm_set1_pd(x)) }
        }
        #[inline(always)]
        fn gather(f: impl Fn(usize) -> f64) -> Self {
            let (lo, hi) = (f(0), f(1));
            unsafe { F2(_mm_set_pd(hi, lo)) }
        }
        #[inline(always)]
        fn lane(self, l: usize) -> f64 {
            debug_assert!(l < 2, "lane {l} of two");
            unsafe {
                if l == 0 {
                    _mm_cvtsd_f64(self.0)
                } else {
                    _mm_cvtsd_f64(_mm_unpackhi_pd(self.0, self.0))
                }
            }
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            unsafe { F2(_mm_sqrt_pd(self.0)) }
        }
        #[inline(always)]
        fn abs(self) -> Self {
            unsafe { F2(_mm_andnot_pd(_mm_set1_pd(-0.0), self.0)) }
        }
        #[inline(always)]
        fn gt(self, o: Self) -> __m128d {
            unsafe { _mm_cmpgt_pd(self.0, o.0) }
        }
        #[inline(always)]
        fn any(m: __m128d) -> bool {
            unsafe { _mm_movemask_pd(m) != 0 }
        }
        #[inline(always)]
        fn select(m: __m128d, a: Self, b: Self) -> Self {
            unsafe { F2(_mm_or_pd(_mm_and_pd(m, a.0), _mm_andnot_pd(m, b.0))) }
        }
    }
}

// Compiled in the tests everywhere, so the fallback is checked too.
#[cfg(any(not(target_arch = "x86_64"), test))]
mod portable {
    use super::Real;
    use std::ops::{Add, Div, Mul, Neg, Sub};

    /// Two f64 lanes (plain pairs where there is no SSE2).
    #[derive(Clone, Copy, Debug)]
    pub struct F2([f64; 2]);

    macro_rules! binop {
        ($tr:ident, $f:ident, $op:tt) => {
            impl $tr for F2 {
                type Output = F2;
                #[inline(always)]
                fn $f(self, o: F2) -> F2 {
                    F2([self.0[0] $op o.0[0], self.0[1] $op o.0[1]])
                }
            }
        };
    }
    binop!(Add, add, +);
    binop!(Sub, sub, -);
    binop!(Mul, mul, *);
    binop!(Div, div, /);

    impl Neg for F2 {
        type Output = F2;
        #[inline(always)]
        fn neg(self) -> F2 {
            F2([-self.0[0], -self.0[1]])
        }
    }

    impl Real for F2 {
        const LANES: usize = 2;
        type Mask = [bool; 2];
        #[inline(always)]
        fn splat(x: f64) -> Self {
            F2([x, x])
        }
        #[inline(always)]
        fn gather(f: impl Fn(usize) -> f64) -> Self {
            F2([f(0), f(1)])
        }
        #[inline(always)]
        fn lane(self, l: usize) -> f64 {
            self.0[l]
        }
        #[inline(always)]
        fn sqrt(self) -> Self {
            F2([self.0[0].sqrt(), self.0[1].sqrt()])
        }
        #[inline(always)]
        fn abs(self) -> Self {
            F2([self.0[0].abs(), self.0[1].abs()])
        }
        #[inline(always)]
        fn gt(self, o: Self) -> [bool; 2] {
            [self.0[0] > o.0[0], self.0[1] > o.0[1]]
        }
        #[inline(always)]
        fn any(m: [bool; 2]) -> bool {
            m[0] || m[1]
        }
        #[inline(always)]
        fn select(m: [bool; 2], a: Self, b: Self) -> Self {
            F2([
                if m[0] { a.0[0] } else { b.0[0] },
                if m[1] { a.0[1] } else { b.0[1] },
            ])
        }
    }
}

/// A 3-vector of [`Real`]s: with `F2`, the same component of two vectors.
/// The products are spelt out in nalgebra's order (dot: (x x' + y y') +
/// z z'), so the scalar law gives the bits it gave with nalgebra.
#[derive(Clone, Copy, Debug)]
pub struct V3<S> {
    pub x: S,
    pub y: S,
    pub z: S,
}

impl<S: Real> V3<S> {
    #[inline(always)]
    pub fn zeros() -> Self {
        let z = S::splat(0.0);
        V3 { x: z, y: z, z }
    }
    /// Lane `l` of each component is component of `f(l)`.
    #[inline(always)]
    pub fn gather(f: impl Fn(usize) -> Vec3) -> Self {
        V3 {
            x: S::gather(|l| f(l).x),
            y: S::gather(|l| f(l).y),
            z: S::gather(|l| f(l).z),
        }
    }
    #[inline(always)]
    pub fn lane(self, l: usize) -> Vec3 {
        Vec3::new(self.x.lane(l), self.y.lane(l), self.z.lane(l))
    }
    #[inline(always)]
    pub fn dot(&self, o: &Self) -> S {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    #[inline(always)]
    pub fn norm_squared(&self) -> S {
        self.dot(self)
    }
    #[inline(always)]
    pub fn cross(&self, o: &Self) -> Self {
        V3 {
            x: self.y * o.z - self.z * o.y,
            y: self.z * o.x - self.x * o.z,
            z: self.x * o.y - self.y * o.x,
        }
    }
    #[inline(always)]
    pub fn select(m: S::Mask, a: Self, b: Self) -> Self {
        V3 {
            x: S::select(m, a.x, b.x),
            y: S::select(m, a.y, b.y),
            z: S::select(m, a.z, b.z),
        }
    }
}

impl From<Vec3> for V3<f64> {
    #[inline(always)]
    fn from(v: Vec3) -> Self {
        V3 {
            x: v.x,
            y: v.y,
            z: v.z,
        }
    }
}

impl From<V3<f64>> for Vec3 {
    #[inline(always)]
    fn from(v: V3<f64>) -> Self {
        Vec3::new(v.x, v.y, v.z)
    }
}

impl<S: Real> Add for V3<S> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        V3 {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }
}

impl<S: Real> Sub for V3<S> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        V3 {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }
}

impl<S: Real> AddAssign for V3<S> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}

impl<S: Real> SubAssign for V3<S> {
    #[inline(always)]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}

impl<S: Real> Neg for V3<S> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        V3 {
            x: -self.x,
            y: -self.y,
            z: -self.z,
        }
    }
}

/// Each component times a number.
impl<S: Real> Mul<S> for V3<S> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, k: S) -> Self {
        V3 {
            x: self.x * k,
            y: self.y * k,
            z: self.z * k,
        }
    }
}

/// Each component divided by a number (a true division, as nalgebra's).
impl<S: Real> Div<S> for V3<S> {
    type Output = Self;
    #[inline(always)]
    fn div(self, k: S) -> Self {
        V3 {
            x: self.x / k,
            y: self.y / k,
            z: self.z / k,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every operation of the two lanes gives the bits of the scalar one,
    /// lane by lane, on awkward values (subnormal, huge, negative zero).
    fn lanes_are_the_scalar_operations<F: Real>() {
        let xs = [1.0e-310, -0.0, 3.7, -2.5e300, 0.1, 7.0, 1.0 / 3.0, 2.0];
        for &a0 in &xs {
            for &b0 in &xs {
                let (a1, b1) = (b0 * 0.5 + 1.0, a0 - 2.0);
                let a = F::gather(|l| [a0, a1][l]);
                let b = F::gather(|l| [b0, b1][l]);
                let pairs: [(F, [f64; 2]); 6] = [
                    (a + b, [a0 + b0, a1 + b1]),
                    (a - b, [a0 - b0, a1 - b1]),
                    (a * b, [a0 * b0, a1 * b1]),
                    (a / b, [a0 / b0, a1 / b1]),
                    (-a, [-a0, -a1]),
                    (a.abs().sqrt(), [a0.abs().sqrt(), a1.abs().sqrt()]),
                ];
                for (got, want) in pairs {
                    for (l, w) in want.iter().enumerate() {
                        assert_eq!(got.lane(l).to_bits(), w.to_bits(), "{a0} {b0} lane {l}");
                    }
                }
                let m = a.gt(b);
                let s = F::select(m, a, b);
                assert_eq!(F::any(m), a0 > b0 || a1 > b1);
                assert_eq!(
                    s.lane(0).to_bits(),
                    (if a0 > b0 { a0 } else { b0 }).to_bits()
                );
                assert_eq!(
                    s.lane(1).to_bits(),
                    (if a1 > b1 { a1 } else { b1 }).to_bits()
                );
            }
        }
    }

    #[test]
    fn simd_lanes_are_the_scalar_operations() {
        lanes_are_the_scalar_operations::<F2>();
    }

    #[test]
    fn portable_lanes_are_the_scalar_operations() {
        lanes_are_the_scalar_operations::<portable::F2>();
    }

    /// The vector products are nalgebra's, bit for bit.
    #[test]
    fn vector_products_match_nalgebra() {
        let a = Vec3::new(0.3, -1.7e-3, 2.9);
        let b = Vec3::new(-4.1, 0.77, 1.0e-5);
        let (va, vb) = (V3::<f64>::from(a), V3::<f64>::from(b));
        assert_eq!(va.dot(&vb).to_bits(), a.dot(&b).to_bits());
        assert_eq!(va.norm_squared().to_bits(), a.norm_squared().to_bits());
        assert_eq!(Vec3::from(va.cross(&vb)), a.cross(&b));
        assert_eq!(Vec3::from(va / 3.3), a / 3.3);
    }
}
