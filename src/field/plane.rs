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
    /// `c` times the unit-density field at `p` for kernel width `s` (`sf` its value), with
    /// `c π / s²` one constant: the reciprocal of `s² (1 + s² δ²)` and its derivative
    /// vanish in a fixed-point field datapath on stiff planes.
    #[inline]
    pub fn field<R: Real>(&self, p: V3<R>, s: R, sf: f64, c: f64) -> R {
        let delta = (p - V3::lit(s, self.point)).dot(V3::lit(s, self.normal));
        let s2 = s * s;
        s.lit(c * std::f64::consts::PI / (sf * sf)) * (s.lit(1.0) + s2 * delta * delta).recip()
    }
}
