//! Point primitive: `F = 1 / (1 + s²|p - c|²)²`.

use crate::arith::{Real, V3};
use glam::DVec3;

/// A point skeleton.
#[derive(Clone, Debug)]
pub struct Point {
    pub center: DVec3,
}

impl Point {
    /// Unit-density field at `p` for kernel width `s`.
    #[inline]
    pub fn field<R: Real>(&self, p: V3<R>, s: R) -> R {
        let d = p - V3::lit(s, self.center);
        let one = s.lit(1.0);
        let q = one + s * s * d.length_squared();
        (q * q).recip()
    }
}
