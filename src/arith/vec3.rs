//! A 3-vector over any [`Real`], for datapaths (world geometry uses `glam::DVec3`).

use super::Real;
use glam::DVec3;
use std::ops::{Add, Mul, Neg, Sub};

/// A 3-vector whose components are datapath numbers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct V3<R> {
    /// The x component.
    pub x: R,
    /// The y component.
    pub y: R,
    /// The z component.
    pub z: R,
}

impl<R: Real> V3<R> {
    /// A vector from its components.
    #[inline(always)]
    pub fn new(x: R, y: R, z: R) -> Self {
        Self { x, y, z }
    }
    /// A world-space vector as a constant in the format of `like`.
    #[inline(always)]
    pub fn lit(like: R, v: DVec3) -> Self {
        Self::new(like.lit(v.x), like.lit(v.y), like.lit(v.z))
    }
    /// [`V3::lit`] of constants converted once per datapath (see [`super::lits`]).
    #[inline(always)]
    pub fn lit_of(like: R, v: &super::Lits<3>) -> Self {
        Self::new(like.lit_of(v, 0), like.lit_of(v, 1), like.lit_of(v, 2))
    }
    /// Dot product.
    #[inline(always)]
    pub fn dot(self, o: Self) -> R {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// Cross product.
    #[inline(always)]
    pub fn cross(self, o: Self) -> Self {
        Self::new(
            self.y * o.z - self.z * o.y,
            self.z * o.x - self.x * o.z,
            self.x * o.y - self.y * o.x,
        )
    }
    /// Squared length.
    #[inline(always)]
    pub fn length_squared(self) -> R {
        self.dot(self)
    }
    /// Scale by a scalar.
    #[inline(always)]
    pub fn scale(self, k: R) -> Self {
        Self::new(self.x * k, self.y * k, self.z * k)
    }
}

impl From<DVec3> for V3<f64> {
    #[inline(always)]
    fn from(v: DVec3) -> Self {
        Self::new(v.x, v.y, v.z)
    }
}

impl<R: Real> Add for V3<R> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}

impl<R: Real> Sub for V3<R> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Self::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}

impl<R: Real> Neg for V3<R> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Self::new(-self.x, -self.y, -self.z)
    }
}

impl<R: Real> Mul<R> for V3<R> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, k: R) -> Self {
        self.scale(k)
    }
}
