//! Plane primitive: `F = π / (s² (1 + s² δ²))`.

use super::Scale;
use crate::arith::{Lits, Real, V3};
use glam::DVec3;

/// A plane skeleton `n·p = n·point`, `n` unit.
#[derive(Clone, Debug)]
pub struct Plane {
    point: Lits<3>,
    normal: Lits<3>,
}

impl Plane {
    /// The plane through `point` with unit normal `normal`.
    pub fn new(point: DVec3, normal: DVec3) -> Self {
        Self {
            point: Lits::vec(point),
            normal: Lits::vec(normal),
        }
    }

    /// The constants of `c · F` beyond `s`: `c π / s²` (`sf` is `s`).
    pub(crate) fn scale(sf: f64, c: f64) -> [f64; 2] {
        [c * std::f64::consts::PI / (sf * sf), 0.0]
    }

    /// `c` times the unit-density field at `p` for kernel width `s`, with `c π / s²` one
    /// constant: the reciprocal of `s² (1 + s² δ²)` and its derivative vanish in a
    /// fixed-point field datapath on stiff planes.
    #[inline]
    pub(crate) fn field<R: Real>(&self, p: V3<R>, s: R, k: &Scale) -> R {
        let delta = (p - V3::lit_of(s, &self.point)).dot(V3::lit_of(s, &self.normal));
        let s2 = s * s;
        s.lit_of(&k.k, 1) * (s.lit(1.0) + s2 * delta * delta).recip()
    }

    /// Its constants by name, for the root solver's memory image ([`super::table`]).
    pub(crate) fn visit(&mut self, v: &mut super::table::Visitor<'_>) {
        super::table::vec3(v, "point", &mut self.point);
        super::table::vec3(v, "normal", &mut self.normal);
    }
}
