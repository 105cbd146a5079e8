//! Point primitive: `F = 1 / (1 + s²|p - c|²)²`.

use super::Scale;
use crate::arith::{Lits, Real, V3};
use glam::DVec3;

/// A point skeleton.
#[derive(Clone, Debug)]
pub struct Point {
    center: Lits<3>,
}

impl Point {
    /// The point `center`.
    pub fn new(center: DVec3) -> Self {
        Self {
            center: Lits::vec(center),
        }
    }

    /// The constants of `c · F` beyond `s`: `1 / √c`.
    pub(crate) fn scale(c: f64) -> [f64; 2] {
        [1.0 / c.sqrt(), 0.0]
    }

    /// `c` times the unit-density field at `p` for kernel width `s`, as `(√c / q)²`: a
    /// stiff point's `1 / q²` falls below the field format's LSB a few kernel widths out,
    /// and its derivative `-(1/q²)²·…` to 0 already at its surface (`w = 8e4`, `q = 400`),
    /// while `√c / q` and its derivative keep their digits wherever `c / q²` is near T.
    #[inline]
    pub(crate) fn field<R: Real>(&self, p: V3<R>, s: R, k: &Scale) -> R {
        let d = p - V3::lit_of(s, &self.center);
        let one = s.lit(1.0);
        let q = one + s * s * d.length_squared();
        let u = (q * s.lit_of(&k.k, 1)).recip();
        u * u
    }

    /// Its constants by name, for the root solver's memory image ([`super::table`]).
    pub(crate) fn visit(&mut self, v: &mut super::table::Visitor<'_>) {
        super::table::vec3(v, "center", &mut self.center);
    }
}
