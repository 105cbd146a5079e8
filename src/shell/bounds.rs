//! Axis-aligned boxes around the inside of quadrics and free forms, for sampling and
//! volume estimates.
//!
//! The inside of `F + Σ (Q_k)₊²` lies in `{F >= 0} ∪ ⋃ {Q_k > 0}`: where the base is
//! negative a perturbation must be positive to help. So the box of a free form is the union
//! of the boxes of its base and (recursively) its perturbations.

use super::mvee::sym_eigen;
use super::{FreeForm, Quadric};
use glam::DVec3;

/// Where a quadric or free form is inside.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Extent {
    /// Nowhere.
    Empty,
    /// Within the box `[lo, hi]`.
    Bounded(DVec3, DVec3),
    /// Not known to be bounded (slabs, cylinders, hyperboloids, ...).
    Unbounded,
}

impl Extent {
    /// The smallest extent containing both.
    pub fn union(self, o: Extent) -> Extent {
        match (self, o) {
            (Extent::Empty, e) | (e, Extent::Empty) => e,
            (Extent::Unbounded, _) | (_, Extent::Unbounded) => Extent::Unbounded,
            (Extent::Bounded(a, b), Extent::Bounded(c, d)) => Extent::Bounded(a.min(c), b.max(d)),
        }
    }
}

/// The box of `{ q >= 0 }`: bounded exactly when the quadratic part is negative definite
/// (an ellipsoid).
pub fn quadric_extent(q: &Quadric) -> Extent {
    let m = q.to_matrix();
    let s = [0, 1, 2].map(|i| [0, 1, 2].map(|j| m.col(j)[i]));
    let (vals, vecs) = sym_eigen(s);
    let scale = vals.iter().map(|v| v.abs()).fold(0.0, f64::max);
    let definite = vals.iter().all(|v| *v < -1e-14 * scale);
    if scale.is_nan() || scale <= 0.0 || !definite {
        return Extent::Unbounded;
    }
    // F = (x - o)ᵀ S (x - o) + F(o), o = -S⁻¹ b / 2 with b the linear part.
    let b = DVec3::new(m.col(3)[0], m.col(3)[1], m.col(3)[2]) * 2.0;
    let mut o = DVec3::ZERO;
    for k in 0..3 {
        o -= vecs[k] * (vecs[k].dot(b) / (2.0 * vals[k]));
    }
    let fo = q.value(o);
    if fo.is_nan() || fo < 0.0 {
        return Extent::Empty;
    }
    // Half-extent along world axis i: sqrt(F(o) · ((-S)⁻¹)_ii).
    let mut e2 = DVec3::ZERO;
    for k in 0..3 {
        e2 += vecs[k] * vecs[k] * (fo / -vals[k]);
    }
    let e = DVec3::new(e2.x.sqrt(), e2.y.sqrt(), e2.z.sqrt()) * (1.0 + 1e-9);
    Extent::Bounded(o - e, o + e)
}

/// The box of the inside of `f` (see the module doc).
pub fn free_form_extent(f: &FreeForm) -> Extent {
    f.perturbations
        .iter()
        .fold(quadric_extent(&f.base), |acc, q| {
            acc.union(free_form_extent(q))
        })
}

/// `free_form_extent` as a box; `None` when empty or unbounded.
pub fn free_form_box(f: &FreeForm) -> Option<(DVec3, DVec3)> {
    match free_form_extent(f) {
        Extent::Bounded(lo, hi) => Some((lo, hi)),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ellipsoid_box_is_tight() {
        let q = Quadric::ellipsoid(
            DVec3::new(1.0, 2.0, 3.0),
            [DVec3::X, DVec3::Y, DVec3::Z],
            [3.0, 2.0, 1.0],
        )
        .scaled(5.0);
        let Extent::Bounded(lo, hi) = quadric_extent(&q) else {
            panic!()
        };
        assert!((lo - DVec3::new(-2.0, 0.0, 2.0)).length() < 1e-6);
        assert!((hi - DVec3::new(4.0, 4.0, 4.0)).length() < 1e-6);
        // A slab is unbounded, the negated ellipsoid's inside has no box either.
        let slab = Quadric::new([-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        assert_eq!(quadric_extent(&slab), Extent::Unbounded);
        let shrunk = Quadric::new([-1.0, -1.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0]);
        assert_eq!(quadric_extent(&shrunk), Extent::Empty);
    }
}
