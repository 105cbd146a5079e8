//! Exact error measurements of the function units' kernels over their whole input
//! ranges, shared by `tests/function_units.rs` (which checks them against the documented
//! bounds) and `examples/function_unit_errors.rs` (which prints the table of
//! docs/fixed-point.md). Include it with `#[path = ...] mod funit_error;`.

#![allow(dead_code)]

use convpipe::arith::fixed::{Atan2Unit, RecipUnit, SqrtUnit};

/// A seeded generator.
pub struct Rng(pub u64);

impl Rng {
    /// The next 64 random bits (SplitMix64).
    pub fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
}

/// `a · b` as 256 bits `(hi, lo)`.
pub fn mul256(a: u128, b: u128) -> (u128, u128) {
    let (a1, a0) = (a >> 64, a & u64::MAX as u128);
    let (b1, b0) = (b >> 64, b & u64::MAX as u128);
    let (p00, p01, p10, p11) = (a0 * b0, a0 * b1, a1 * b0, a1 * b1);
    let mid = (p00 >> 64) + (p01 & u64::MAX as u128) + (p10 & u64::MAX as u128);
    let lo = (p00 & u64::MAX as u128) | (mid << 64);
    let hi = p11 + (p01 >> 64) + (p10 >> 64) + (mid >> 64);
    (hi, lo)
}

/// `(a − b) / 2^s` as the nearest f64 (256-bit operands).
pub fn diff_f64(a: (u128, u128), b: (u128, u128), s: i32) -> f64 {
    let (neg, (hi, lo)) = if a >= b {
        (false, sub256(a, b))
    } else {
        (true, sub256(b, a))
    };
    let v = (hi as f64 * 2f64.powi(128) + lo as f64) * 2f64.powi(-s);
    if neg { -v } else { v }
}

pub fn sub256(a: (u128, u128), b: (u128, u128)) -> (u128, u128) {
    let (lo, borrow) = a.1.overflowing_sub(b.1);
    (a.0 - b.0 - borrow as u128, lo)
}

/// Kernel inputs over `[lo, hi)`: both ends of table intervals of `2^step_log2` (where
/// the table's error peaks; at most 4096 of them), then uniform noise.
pub fn inputs(rng: &mut Rng, lo: u128, hi: u128, step_log2: u32, noise: usize) -> Vec<u128> {
    let count = (hi - lo) >> step_log2;
    let stride = (count >> 12).max(1);
    let mut v: Vec<u128> = (0..count)
        .step_by(stride as usize)
        .flat_map(|k| {
            let a = lo + (k << step_log2);
            [a, a + (1u128 << step_log2) - 1]
        })
        .collect();
    v.extend(
        (0..noise).map(|_| lo + ((rng.next() as u128) << 64 | rng.next() as u128) % (hi - lo)),
    );
    v
}

/// Max relative error of the reciprocal kernel, exactly: `|y·m − 2^126| / 2^126`.
pub fn recip_error(u: &RecipUnit, noise: usize) -> f64 {
    let k = u.build();
    let mut rng = Rng(1);
    inputs(&mut rng, 1 << 63, 1 << 64, 63 - u.table_bits as u32, noise)
        .into_iter()
        .map(|m| {
            let y = k.eval(m as u64) as u128;
            ((y * m) as i128 - (1i128 << 126)).unsigned_abs() as f64 * 2f64.powi(-126)
        })
        .fold(0.0, f64::max)
}

/// Max relative errors of the reciprocal-square-root kernel and of `sqrt = d·r`, from
/// the exact `δ = d·r² − 1` and `δ = s²/d − 1`.
pub fn sqrt_errors(u: &SqrtUnit, noise: usize) -> (f64, f64) {
    let k = u.build();
    let mut rng = Rng(2);
    let rel = |delta: f64| (delta / (1.0 + (1.0 + delta).sqrt())).abs();
    let (mut er, mut es) = (0f64, 0f64);
    for dm in inputs(&mut rng, 1 << 63, 1 << 65, 65 - u.table_bits as u32, noise) {
        let r = k.eval(dm) as u128;
        // d·r² − 1 = (dm·r² − 2^189) / 2^189
        er = er.max(rel(diff_f64(mul256(dm, r * r), (1 << 61, 0), 189)));
        let s = k.eval_sqrt(dm) as u128;
        // s²/d − 1 = (s²·2^65 − dm·2^124) / (dm·2^124)
        let d = diff_f64(mul256(s * s, 1 << 65), mul256(dm, 1 << 124), 124) / dm as f64;
        es = es.max(rel(d));
    }
    (er, es)
}

/// Max absolute error (radians) of the CORDIC kernel against f64 `atan2`, over all
/// directions, magnitudes from 2^59 to 2^60, and the axes and diagonals.
pub fn atan2_error(u: &Atan2Unit, noise: usize) -> f64 {
    let k = u.build();
    let mut rng = Rng(3);
    let one = 2f64.powi(60);
    let mut pts: Vec<(i64, i64)> = Vec::new();
    for q in 0..8 {
        let t = q as f64 * std::f64::consts::FRAC_PI_4;
        pts.push(((t.sin() * one * 0.75) as i64, (t.cos() * one * 0.75) as i64));
    }
    for _ in 0..noise {
        let t = (rng.next() >> 11) as f64 * 2f64.powi(-53) * std::f64::consts::TAU;
        let r = one * (0.5 + 0.5 * (rng.next() >> 11) as f64 * 2f64.powi(-53));
        pts.push(((t.sin() * r) as i64, (t.cos() * r) as i64));
    }
    pts.into_iter()
        .map(|(y, x)| {
            let z = k.eval(y, x) as f64 * 2f64.powi(-60);
            (z - (y as f64).atan2(x as f64)).abs()
        })
        .fold(0.0, f64::max)
}

/// f64's own resolution around angles of order 1, allowed on top of the CORDIC bound.
pub const F64_SLACK: f64 = 2.0 * f64::EPSILON * std::f64::consts::PI;

pub fn recip(table_bits: u8, iterations: u8) -> RecipUnit {
    RecipUnit {
        table_bits,
        iterations,
        out: None,
    }
}

pub fn sqrt_unit(table_bits: u8, iterations: u8) -> SqrtUnit {
    SqrtUnit {
        table_bits,
        iterations,
        out: None,
    }
}

pub const RECIP_SETTINGS: [(u8, u8); 12] = [
    (1, 0),
    (1, 4),
    (4, 0),
    (4, 1),
    (4, 2),
    (6, 1),
    (8, 0),
    (8, 1),
    (8, 2),
    (10, 1),
    (12, 0),
    (16, 0),
];
pub const SQRT_SETTINGS: [(u8, u8); 11] = [
    (2, 0),
    (2, 4),
    (4, 0),
    (4, 1),
    (4, 2),
    (6, 1),
    (8, 0),
    (8, 1),
    (8, 2),
    (10, 1),
    (12, 0),
];
pub const ATAN2_SETTINGS: [u8; 8] = [4, 8, 12, 16, 24, 32, 40, 48];
