//! Plane primitive: `F = π / (s² (1 + s² δ²))`.

use crate::arith::{Real, V3};
use glam::DVec3;

/// A plane skeleton `n·p = n·point`, `n` unit.
#[derive(Clone, Debug)]
pub struct Plane {
    pub point: DVec3,
    pub normal: DVec3,
}

impl Plane {
    /// Unit-density field at `p` for kernel width `s`.
    #[inline]
    pub fn field<R: Real>(&self, p: V3<R>, s: R) -> R {
        let delta = (p - V3::lit(s, self.point)).dot(V3::lit(s, self.normal));
        let s2 = s * s;
        s.lit(std::f64::consts::PI) * (s2 * (s.lit(1.0) + s2 * delta * delta)).recip()
    }
}
