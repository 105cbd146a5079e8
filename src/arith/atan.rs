//! The `f64` arctangent of the closed forms (segment, arc, triangle), with one division
//! and no slow path: `libm`'s correctly rounded `atan2` was a tenth of a golden frame.
//!
//! `atan2(y, x)` folds `(|x|, |y|)` into the octant `n = min, d = max`, reduces `n / d`
//! to `|z| <= 7/16` without a second division (`z = n / d`, `(2n - d) / (2d + n)` about
//! `atan(1/2)` or `(n - d) / (n + d)` about `atan(1)`; both numerators are exact by
//! Sterbenz's lemma), evaluates fdlibm's minimax polynomial for `atan` on `|z| <= 7/16`
//! (its published coefficients, error below 2^-57 relative), and unfolds the octant with
//! two-part constants. Against `f64::atan2`: 1 ulp at most over 400 000 random pairs
//! (`matches_libm_within_two_ulp` allows 2), a relative 2.2e-16 — the field tolerance is
//! `refine_tol · T = 1e-3 T`. Zeros, infinities and NaN take `f64::atan2` itself.
//! The hardware model's arctangent is its CORDIC unit and does not come here.

// The constants are written as published (fdlibm), more digits than a double holds.
#![allow(clippy::excessive_precision)]

/// fdlibm `atan` coefficients on `|z| <= 7/16`: `atan z = z - z³ (A0 + A1 z² + …)`.
const A: [f64; 11] = [
    3.333_333_333_333_293_18e-1,
    -1.999_999_999_987_648_32e-1,
    1.428_571_427_250_346_64e-1,
    -1.111_111_040_546_235_58e-1,
    9.090_887_133_436_506_56e-2,
    -7.691_876_205_044_829_99e-2,
    6.661_073_137_387_531_21e-2,
    -5.833_570_133_790_573_49e-2,
    4.976_877_994_615_932_36e-2,
    -3.653_157_274_421_691_55e-2,
    1.628_582_011_536_578_24e-2,
];

/// `atan(1/2)` and `atan(1)` = π/4 as a high part and the rest.
const ATAN_HALF: (f64, f64) = (4.636_476_090_008_060_935e-1, 2.269_877_745_296_168_709e-17);
const QUARTER_PI: (f64, f64) = (std::f64::consts::FRAC_PI_4, 3.061_616_997_868_383_018e-17);
/// π/2 and π as a high part and the rest.
const HALF_PI: (f64, f64) = (std::f64::consts::FRAC_PI_2, 6.123_233_995_736_766_036e-17);
const PI: (f64, f64) = (std::f64::consts::PI, 1.224_646_799_147_353_207e-16);

/// `atan z - z` for `|z| <= 7/16`; the polynomial in `z²` by Estrin's scheme (short
/// dependency chains).
#[inline]
fn atan_tail(z: f64) -> f64 {
    let x = z * z;
    let (x2, x4) = (x * x, x * x * (x * x));
    let x8 = x4 * x4;
    let q0 = (A[0] + A[1] * x) + (A[2] + A[3] * x) * x2;
    let q1 = (A[4] + A[5] * x) + (A[6] + A[7] * x) * x2;
    let q2 = (A[8] + A[9] * x) + A[10] * x2;
    -z * (x * ((q0 + q1 * x4) + q2 * x8))
}

/// Four-quadrant arctangent of `y / x` in `[-π, π]`, as `f64::atan2` to 2 ulp.
#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    let (ax, ay) = (x.abs(), y.abs());
    let (n, d) = if ay > ax { (ax, ay) } else { (ay, ax) };
    if !(d > 0.0 && d < f64::INFINITY) {
        return f64::atan2(y, x);
    }
    // atan(n / d) in [0, π/4] as a high part `h` and a low part `l`.
    let (h, l) = if n < 0.4375 * d {
        let z = n / d;
        (z, atan_tail(z))
    } else if n < 0.6875 * d {
        let z = (2.0 * n - d) / (2.0 * d + n);
        (ATAN_HALF.0, (ATAN_HALF.1 + atan_tail(z)) + z)
    } else {
        let z = (n - d) / (n + d);
        (QUARTER_PI.0, (QUARTER_PI.1 + atan_tail(z)) + z)
    };
    // Unfold the octant: π/2 - a when |y| > |x|, then π - a when x < 0.
    let (h, l) = if ay > ax {
        (HALF_PI.0, HALF_PI.1 - l - h)
    } else {
        (0.0, h + l)
    };
    let a = if x < 0.0 {
        PI.0 + (PI.1 - l - h)
    } else {
        h + l
    };
    a.copysign(y)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ulps(a: f64, b: f64) -> u64 {
        if a == b {
            return 0;
        }
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    #[test]
    fn matches_libm_within_two_ulp() {
        let mut s = 0x1234_5678_9abc_def0u64;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        };
        let mut worst = 0;
        for i in 0..400_000 {
            // Random magnitudes over 2^±40 and random signs, and near-octant boundaries.
            let r = next();
            let e = |b: u64| ((b % 81) as i32 - 40) as f64;
            let m = |b: u64| 1.0 + (b >> 12) as f64 / (1u64 << 52) as f64;
            let mut x = m(next()) * e(r).exp2();
            let mut y = m(next()) * e(r >> 8).exp2();
            if i % 4 == 0 {
                y = x
                    * [0.4375, 0.6875, 1.0, 0.5][(r >> 16) as usize % 4]
                    * (1.0 + ((r >> 20) % 64) as f64 * 1e-15 - 32e-15);
            }
            if r & (1 << 40) != 0 {
                x = -x;
            }
            if r & (1 << 41) != 0 {
                y = -y;
            }
            worst = worst.max(ulps(atan2(y, x), f64::atan2(y, x)));
        }
        assert!(worst <= 2, "worst error {worst} ulp");
    }

    #[test]
    fn special_values_as_libm() {
        let v = [0.0, -0.0, 1.0, -1.0, 1e-310, f64::INFINITY, -f64::INFINITY];
        for &y in &v {
            for &x in &v {
                let (a, b) = (atan2(y, x), f64::atan2(y, x));
                assert!(ulps(a, b) <= 2, "atan2({y}, {x}) = {a}, libm {b}");
                assert_eq!(
                    a.is_sign_negative(),
                    b.is_sign_negative(),
                    "sign of atan2({y}, {x})"
                );
            }
        }
        assert!(atan2(f64::NAN, 1.0).is_nan() && atan2(1.0, f64::NAN).is_nan());
    }
}
