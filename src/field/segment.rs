//! Segment primitive: the Cauchy kernel integrated along `a → b` (docs/algorithm.md §1.2).
//!
//! Two evaluations of the same integral, chosen by value so dual numbers follow the branch:
//!
//! - docs/algorithm.md's atan2 form, everywhere except in a thin cone around the axis beyond an end;
//! - beyond an end and near the axis, where the atan2 form's two terms cancel (relative loss
//!   about `z²/2`, `z = s·(distance past the end)/P`), a series in `1/z` whose terms are all
//!   computed without cancellation.

use super::series;
use crate::arith::{Lits, Real, V3};
use glam::DVec3;

/// The series is used where both ends are at least this many kernel widths (`P/s`) away
/// along the axis: the atan2 form then would lose `Z_SWITCH²/2` ≈ 32 ulps at most.
const Z_SWITCH: f64 = 8.0;

/// A segment's frame: start `a`, unit direction `u`, length `l > 0`.
#[derive(Clone, Debug)]
pub struct Segment {
    /// Start `a`, world space; the axial coordinate is `x = (p − a)·u`.
    pub a: DVec3,
    /// Unit direction `(b − a)/l`.
    pub u: DVec3,
    /// Length `l = |b − a| > 0`, finite.
    pub l: f64,
    /// `a`, `u` and `l` for the datapaths (see [`Lits`]).
    la: Lits<3>,
    lu: Lits<3>,
    ll: Lits<1>,
}

impl Segment {
    /// Frame of the segment `a → b`; `None` if it has no direction (`a == b`).
    pub fn new(a: DVec3, b: DVec3) -> Option<Self> {
        let l = (b - a).length();
        (l > 0.0 && l.is_finite()).then(|| {
            let u = (b - a) / l;
            Self {
                a,
                u,
                l,
                la: Lits::vec(a),
                lu: Lits::vec(u),
                ll: Lits::new([l]),
            }
        })
    }

    /// Unit-density field at `p` for kernel width `s`.
    #[inline]
    pub fn field<R: Real>(&self, p: V3<R>, s: R) -> R {
        let one = s.lit(1.0);
        let l = s.lit_of(&self.ll, 0);
        let d = p - V3::lit_of(s, &self.la);
        let x = d.dot(V3::lit_of(s, &self.lu));
        // Squared distance from the axis, from the rejection (no |d|² - x² cancellation).
        let rho2 = (d - V3::lit_of(s, &self.lu).scale(x)).length_squared();
        let s2 = s * s;
        let p2 = one + s2 * rho2;
        let pp = p2.sqrt();
        let zero = s.zero_like();
        // Distance past the nearer end, when p lies beyond an end.
        let past = if x < zero {
            Some(-x)
        } else if x > l {
            Some(x - l)
        } else {
            None
        };
        match past {
            Some(tn) if s * tn >= s.lit(Z_SWITCH) * pp => far_axis(s, pp, tn, l),
            _ => {
                let lx = l - x;
                let ea = one + s2 * (rho2 + x * x);
                let eb = one + s2 * (rho2 + lx * lx);
                let m = s2 * x * lx;
                let two = s.lit(2.0);
                // Divide as soon as possible: `p2 · ea · eb` and `s · p2 · pp` grow like
                // (s·distance)⁶ and (s·distance)³ and overflow a fixed-point field datapath
                // a few kernel widths off a stiff segment, while every quotient here stays
                // of the order of the inputs.
                l / (two * ea) * ((p2 + m) / p2) / eb
                    + (s * l * pp).atan2(p2 - m) / (two * s) / p2 / pp
            }
        }
    }
}

impl Segment {
    /// Its constants by name, for the root solver's memory image ([`super::table`]).
    pub(crate) fn visit(&mut self, v: &mut super::table::Visitor<'_>) {
        use super::table::{lits, vec3};
        vec3(v, "a", &mut self.la);
        vec3(v, "u", &mut self.lu);
        lits(v, ["l"], &mut self.ll);
        let [ax, ay, az] = self.la.values();
        let [ux, uy, uz] = self.lu.values();
        (self.a, self.u, self.l) = (
            DVec3::new(ax, ay, az),
            DVec3::new(ux, uy, uz),
            self.ll.get(0),
        );
    }
}

/// `F = (J(yn) - J(yf)) / (s P³)` with `J(y) = (atan y - y/(1+y²))/2` and `y = P/(s τ)` at
/// the near (`tn`) and far (`tn + l`) ends; `yn - yf = P l / (s tn tf)` is exact.
fn far_axis<R: Real>(s: R, pp: R, tn: R, l: R) -> R {
    let tf = tn + l;
    let yn = pp / (s * tn);
    let yf = pp / (s * tf);
    let dy = pp * l / (s * tn * tf);
    series::j_diff(yn, yf, dy) / (s * pp * pp * pp)
}
