//! Envelope tester: bounds of a quadric over the normalised box and the cull decision of
//! eqs. (10)–(11).

use super::coefficient_transformer::{Coefs, DepthCell, depth_cell};
use crate::arith::Real;
use crate::pipeline::EnvelopeTest;
use crate::shell::quadric::idx::*;

/// An upper bound of the quadric over `[-1, 1]³`. The paper (eq. 10) bounds
/// `|F - A44| <= S`; the sign-aware test uses `x² ∈ [0, 1]`, so a square term adds only
/// `max(0, Aii)`.
#[inline]
pub fn upper_bound<R: Real>(a: &Coefs<R>, test: EnvelopeTest) -> R {
    upper_bound_of(*a, test)
}

/// [`upper_bound`] of coefficients given by value (the same operations), so a caller that
/// has just formed them can test them from registers.
#[inline(always)]
pub fn upper_bound_of<R: Real>(a: Coefs<R>, test: EnvelopeTest) -> R {
    upper_bound_in_depth(&a, &a, test)
}

/// [`upper_bound`] of a depth cell's coefficients `a` whose `A11`, `A22` and `A12` (which
/// a depth step leaves alone) are read from `column`, the column's root: the same
/// operations, but a loop over depth cells sees those three terms as its invariants.
#[inline(always)]
pub fn upper_bound_in_depth<R: Real>(a: &Coefs<R>, column: &Coefs<R>, test: EnvelopeTest) -> R {
    upper_bound_cell(column, &depth_cell(a), test)
}

/// [`upper_bound`] of the depth cell `c` in the column whose root is `column` (which gives
/// `A11`, `A22` and `A12`): the same operations.
#[inline(always)]
pub fn upper_bound_cell<R: Real>(column: &Coefs<R>, c: &DepthCell<R>, test: EnvelopeTest) -> R {
    use super::coefficient_transformer::cell::*;
    let zero = c[C44].zero_like();
    let lin = column[A12].abs()
        + c[C13].abs()
        + c[C23].abs()
        + c[C14].abs()
        + c[C24].abs()
        + c[C34].abs();
    let sq = match test {
        EnvelopeTest::Paper => column[A11].abs() + column[A22].abs() + c[C33].abs(),
        EnvelopeTest::Tight => column[A11].max(zero) + column[A22].max(zero) + c[C33].max(zero),
    };
    c[C44] + (sq + lin)
}

/// Eq. (11): is the box outside the shell, given the bound `r >= 0` of its perturbations
/// there? `upper + r < 0`, decided by an exact compare (`r < -upper`) so that the two
/// datapaths' formats never meet in an adder.
#[inline]
pub fn outside<R: Real>(base_upper: R, r: R) -> bool {
    outside_by(base_upper, |minus_upper| r < minus_upper)
}

/// [`outside`] with the compare `r < -upper` left to `below`, for a caller whose `r`
/// lies in another arithmetic (a batch of the coefficient datapath compares its
/// `-upper` with the perturbation datapath's `r`): the same operations.
#[inline]
pub fn outside_by<R: Real>(base_upper: R, below: impl FnOnce(R) -> bool) -> bool {
    // Both decisions are formed and combined (one branch on the outcome, not two), and
    // `-upper` is a negation only where `upper` is negative.
    let negative = base_upper < base_upper.zero_like();
    negative & below(base_upper.neg_if(negative))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arith::V3;
    use crate::shell::Quadric;

    #[test]
    fn upper_bound_bounds_and_tight_is_tighter() {
        let mut s = 11u64;
        let mut r = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        for _ in 0..300 {
            let q = Quadric::new(std::array::from_fn(|_| r() * 2.0));
            let up = upper_bound(&q.a, EnvelopeTest::Paper);
            let ut = upper_bound(&q.a, EnvelopeTest::Tight);
            assert!(ut <= up);
            for _ in 0..50 {
                let p = V3::new(r(), r(), r());
                assert!(q.eval(p) <= ut + 1e-12);
            }
        }
    }
}
