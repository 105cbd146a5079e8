//! `J(y) = (atan y - y/(1 + y²))/2 = ∫_0^y t²/(1 + t²)² dt` and its differences without
//! cancellation: the tail of a Cauchy-kernel line integral seen from far along the line
//! (segment beyond an end, arc beyond an end on the far side of its circle).

use crate::arith::Real;

/// Below this `|y|` the power series is used (terms shrink by `y² ≤ 1/16`).
pub(crate) const SERIES_MAX: f64 = 0.25;
/// Terms for `|y| ≤ SERIES_MAX`: the tail is below 1e-17 of the first term.
const TERMS: usize = 14;

/// `J(hi) - J(lo)` for `0 ≤ lo ≤ hi`, given `d = hi - lo` computed exactly by the caller:
/// `J = Σ_k (-1)^(k+1) k/(2k+1) y^(2k+1)` and `hi^(2k+1) - lo^(2k+1) = d·h_2k(hi, lo)`,
/// `h_j = Σ hi^i lo^(j-i)` a sum of positive terms, so nothing cancels.
pub(crate) fn j_diff<R: Real>(hi: R, lo: R, d: R) -> R {
    if hi > hi.lit(SERIES_MAX) {
        // Direct: the two parts' ratio to the result is at most (1 + y²)/y² ≈ 17.
        let one = hi.lit(1.0);
        let datan = d.atan2(one + hi * lo);
        let drat = d * (one - hi * lo) / ((one + hi * hi) * (one + lo * lo));
        return (datan - drat) / hi.lit(2.0);
    }
    let mut h = hi.lit(1.0);
    let mut lo_pow = hi.lit(1.0);
    let mut sum = hi.zero_like();
    for k in 1..=TERMS {
        for _ in 0..2 {
            lo_pow *= lo;
            h = hi * h + lo_pow;
        }
        let term = h * hi.lit(k as f64 / (2 * k + 1) as f64);
        if k % 2 == 1 {
            sum += term;
        } else {
            sum -= term;
        }
    }
    d * sum
}

/// `J(y)` for `y ≥ 0`.
pub(crate) fn j<R: Real>(y: R) -> R {
    j_diff(y, y.zero_like(), y)
}

/// `K(y) = ∫_0^y dt/(1 + t²)² = (atan y + y/(1 + y²))/2` for `0 ≤ y ≤ 1` (both parts
/// positive): `J(1/y) = π/4 - K(y)`, the tail of `J` without its large argument.
pub(crate) fn k<R: Real>(y: R) -> R {
    let one = y.lit(1.0);
    (y.atan() + y / (one + y * y)) / y.lit(2.0)
}
