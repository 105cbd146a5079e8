//! Coefficient transformer: the quadtree step (eq. 9) and the binary depth step (§3.2).
//!
//! Both substitute a half of the box for the whole, `x = (x' + i)/2`, so every new
//! coefficient is a shift and an add of the old ones: no multiplier in this unit.

use crate::arith::Real;
use crate::shell::quadric::idx::*;

/// Coefficients of a quadric over the normalised box `[-1, 1]³`, in the paper's order.
pub type Coefs<R> = [R; 10];

/// `x` or `-x` by a sign `±1`.
#[inline(always)]
fn signed<R: Real>(x: R, sign: i8) -> R {
    x.neg_if(sign < 0)
}

/// Eq. (9): the coefficients of screen child `(i, j)`, `i, j = ±1` (`i = -1` the left half,
/// `j = +1` the upper half), over its own normalised box.
#[inline]
pub fn quad_child<R: Real>(a: &Coefs<R>, i: i8, j: i8) -> Coefs<R> {
    let mut c = *a;
    c[A11] = a[A11].shr(2);
    c[A22] = a[A22].shr(2);
    c[A12] = a[A12].shr(2);
    c[A13] = a[A13].shr(1);
    c[A23] = a[A23].shr(1);
    c[A14] = a[A14].shr(1) + signed(a[A11].shr(1), i) + signed(a[A12].shr(2), j);
    c[A24] = a[A24].shr(1) + signed(a[A12].shr(2), i) + signed(a[A22].shr(1), j);
    c[A34] = a[A34] + signed(a[A13].shr(1), i) + signed(a[A23].shr(1), j);
    let a44s = a[A44] + signed(a[A14].shr(2), i) + signed(a[A24].shr(2), j);
    c[A44] = a44s + signed(c[A14].shr(1), i) + signed(c[A24].shr(1), j);
    c
}

/// The seven coefficients a depth step changes (every one but `A11`, `A22`, `A12`), as
/// the binary-depth unit keeps a depth cell: indices [`cell::C33`] … [`cell::C44`].
pub type DepthCell<R> = [R; 7];

/// Indices into a [`DepthCell`].
pub mod cell {
    /// `A33`.
    pub const C33: usize = 0;
    /// `A13`.
    pub const C13: usize = 1;
    /// `A23`.
    pub const C23: usize = 2;
    /// `A14`.
    pub const C14: usize = 3;
    /// `A24`.
    pub const C24: usize = 4;
    /// `A34`.
    pub const C34: usize = 5;
    /// `A44`.
    pub const C44: usize = 6;
}

/// The depth cell of coefficients `a` (its seven coefficients a depth step changes).
#[inline(always)]
pub fn depth_cell<R: Copy>(a: &Coefs<R>) -> DepthCell<R> {
    [a[A33], a[A13], a[A23], a[A14], a[A24], a[A34], a[A44]]
}

/// Coefficients with `a`'s `A11`, `A22`, `A12` and the other seven from the cell `c`.
#[inline(always)]
pub fn with_cell<R: Copy>(a: &Coefs<R>, c: &DepthCell<R>) -> Coefs<R> {
    let mut out = *a;
    (out[A33], out[A13], out[A23]) = (c[cell::C33], c[cell::C13], c[cell::C23]);
    (out[A14], out[A24], out[A34], out[A44]) =
        (c[cell::C14], c[cell::C24], c[cell::C34], c[cell::C44]);
    out
}

/// The binary depth step on a depth cell: the cell of depth child `k = ±1` (`k = -1` the
/// near half), formed value by value (no copy of the parent), so it can stay in
/// registers.
#[inline(always)]
pub fn depth_step<R: Real>(a: &DepthCell<R>, k: i8) -> DepthCell<R> {
    use cell::*;
    let c33 = a[C33].shr(2);
    let c13 = a[C13].shr(1);
    let c23 = a[C23].shr(1);
    let c34 = a[C34].shr(1) + signed(a[C33].shr(1), k);
    let c14 = a[C14] + signed(a[C13].shr(1), k);
    let c24 = a[C24] + signed(a[C23].shr(1), k);
    let c44 = a[C44] + signed(a[C34].shr(1), k) + a[C33].shr(2);
    [c33, c13, c23, c14, c24, c34, c44]
}

/// The binary depth step: coefficients of depth child `k = ±1` (`k = -1` the near half).
#[inline(always)]
pub fn depth_child<R: Real>(a: &Coefs<R>, k: i8) -> Coefs<R> {
    with_cell(a, &depth_step(&depth_cell(a), k))
}

/// Block floating point (docs/algorithm.md §5): when every live quadric of a shell has fallen
/// below a quarter of full scale (its base) or a half (its perturbations), scale the base
/// by 4 and the perturbations by 2 — shifts that keep `F + Σ Q²` scaled by one positive
/// factor, so no sign and no cull decision changes, while fixed point keeps its fraction
/// bits in use. Only for shells whose perturbations are not nested (a nested one would
/// need a scale of √2). Returns whether it shifted.
pub fn renormalize<R: Real>(
    nodes: &mut [Coefs<R>],
    tree: &super::perturbation_max::Tree,
    mask: u64,
) -> bool {
    if tree.parent.iter().skip(1).any(|&p| p != 0) {
        return false;
    }
    let small = |c: &Coefs<R>, limit: f64| {
        let l = c[0].lit(limit);
        c.iter().all(|x| x.abs() < l)
    };
    if !small(&nodes[0], 0.25) {
        return false;
    }
    for (k, c) in nodes.iter().enumerate().skip(1) {
        if mask & (1 << k) != 0 && !small(c, 0.5) {
            return false;
        }
    }
    for x in nodes[0].iter_mut() {
        *x = x.shl(2);
    }
    for (k, c) in nodes.iter_mut().enumerate().skip(1) {
        if mask & (1 << k) != 0 {
            for x in c.iter_mut() {
                *x = x.shl(1);
            }
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arith::V3;
    use crate::shell::Quadric;

    fn lcg(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    #[test]
    fn steps_equal_direct_substitution() {
        let mut s = 7u64;
        for _ in 0..200 {
            let q = Quadric::new(std::array::from_fn(|_| lcg(&mut s) * 3.0));
            let p = V3::new(lcg(&mut s), lcg(&mut s), lcg(&mut s));
            for (i, j) in [(-1, -1), (-1, 1), (1, -1), (1, 1)] {
                let c = Quadric::new(quad_child(&q.a, i, j));
                let x = V3::new((p.x + i as f64) / 2.0, (p.y + j as f64) / 2.0, p.z);
                assert!((c.eval(p) - q.eval(x)).abs() < 1e-12);
            }
            for k in [-1, 1] {
                let c = Quadric::new(depth_child(&q.a, k));
                let x = V3::new(p.x, p.y, (p.z + k as f64) / 2.0);
                assert!((c.eval(p) - q.eval(x)).abs() < 1e-12);
            }
        }
    }
}
