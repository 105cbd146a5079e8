//! Point primitive: `F = 1 / (1 + s²|p - c|²)²`.

use crate::arith::{Real, V3};
use glam::DVec3;

/// A point skeleton.
#[derive(Clone, Debug)]
pub struct Point {
    pub center: DVec3,
}

impl Point {
    /// `c` times the unit-density field at `p` for kernel width `s`, as `(√c / q)²`: a
    /// stiff point's `1 / q²` falls below the field format's LSB a few kernel widths out,
    /// and its derivative `-(1/q²)²·…` to 0 already at its surface (`w = 8e4`, `q = 400`),
    /// while `√c / q` and its derivative keep their digits wherever `c / q²` is near T.
    #[inline]
    pub fn field<R: Real>(&self, p: V3<R>, s: R, c: f64) -> R {
        let d = p - V3::lit(s, self.center);
        let one = s.lit(1.0);
        let q = one + s * s * d.length_squared();
        let u = (q * s.lit(1.0 / c.sqrt())).recip();
        u * u
    }
}
