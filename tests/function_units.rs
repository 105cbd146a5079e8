//! Each function unit's error over its whole input range stays within its documented bound
//! (`error_bound()`), for several parameter settings; kernel errors are measured exactly
//! in integers (so they are not limited by f64's 2^-53), CORDIC's against f64 `atan2`.
//! End to end through `Fx`, the output format adds at most one LSB (`trn`).
//!
//! `cargo test --release --test function_units -- --ignored --nocapture` prints the table
//! of measured errors that `docs/fixed-point.md` shows.

use convpipe::arith::Real;
use convpipe::arith::fixed::{Atan2Unit, Datapath, Format, FunctionUnits, Fx, RecipUnit, SqrtUnit};

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
}

/// `a · b` as 256 bits `(hi, lo)`.
fn mul256(a: u128, b: u128) -> (u128, u128) {
    let (a1, a0) = (a >> 64, a & u64::MAX as u128);
    let (b1, b0) = (b >> 64, b & u64::MAX as u128);
    let (p00, p01, p10, p11) = (a0 * b0, a0 * b1, a1 * b0, a1 * b1);
    let mid = (p00 >> 64) + (p01 & u64::MAX as u128) + (p10 & u64::MAX as u128);
    let lo = (p00 & u64::MAX as u128) | (mid << 64);
    let hi = p11 + (p01 >> 64) + (p10 >> 64) + (mid >> 64);
    (hi, lo)
}

/// `(a − b) / 2^s` as the nearest f64 (256-bit operands).
fn diff_f64(a: (u128, u128), b: (u128, u128), s: i32) -> f64 {
    let (neg, (hi, lo)) = if a >= b {
        (false, sub256(a, b))
    } else {
        (true, sub256(b, a))
    };
    let v = (hi as f64 * 2f64.powi(128) + lo as f64) * 2f64.powi(-s);
    if neg { -v } else { v }
}

fn sub256(a: (u128, u128), b: (u128, u128)) -> (u128, u128) {
    let (lo, borrow) = a.1.overflowing_sub(b.1);
    (a.0 - b.0 - borrow as u128, lo)
}

/// Kernel inputs over `[lo, hi)`: both ends of table intervals of `2^step_log2` (where
/// the table's error peaks; at most 4096 of them), then uniform noise.
fn inputs(rng: &mut Rng, lo: u128, hi: u128, step_log2: u32, noise: usize) -> Vec<u128> {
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
fn recip_error(u: &RecipUnit, noise: usize) -> f64 {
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
fn sqrt_errors(u: &SqrtUnit, noise: usize) -> (f64, f64) {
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
fn atan2_error(u: &Atan2Unit, noise: usize) -> f64 {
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
const F64_SLACK: f64 = 2.0 * f64::EPSILON * std::f64::consts::PI;

fn recip(table_bits: u8, iterations: u8) -> RecipUnit {
    RecipUnit {
        table_bits,
        iterations,
        out: None,
    }
}

fn sqrt_unit(table_bits: u8, iterations: u8) -> SqrtUnit {
    SqrtUnit {
        table_bits,
        iterations,
        out: None,
    }
}

const RECIP_SETTINGS: [(u8, u8); 12] = [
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
const SQRT_SETTINGS: [(u8, u8); 11] = [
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
const ATAN2_SETTINGS: [u8; 8] = [4, 8, 12, 16, 24, 32, 40, 48];

#[test]
fn reciprocal_within_its_bound() {
    for (t, n) in RECIP_SETTINGS {
        let u = recip(t, n);
        let e = recip_error(&u, 3000);
        assert!(
            e <= u.error_bound(),
            "recip t={t} n={n}: {e:e} > {:e}",
            u.error_bound()
        );
        // The bound is not vacuous: the table alone is within 4× of it.
        if n == 0 {
            assert!(e > u.error_bound() / 4.0, "recip t={t}: {e:e} ≪ bound");
        }
    }
}

#[test]
fn square_root_within_its_bound() {
    for (t, n) in SQRT_SETTINGS {
        let u = sqrt_unit(t, n);
        let (er, es) = sqrt_errors(&u, 3000);
        let b = u.error_bound();
        assert!(
            er <= b && es <= b,
            "sqrt t={t} n={n}: rsqrt {er:e}, sqrt {es:e} > {b:e}"
        );
        if n == 0 {
            assert!(er > b / 4.0, "rsqrt t={t}: {er:e} ≪ bound");
        }
    }
}

#[test]
fn atan2_within_its_bound() {
    for n in ATAN2_SETTINGS {
        let u = Atan2Unit {
            iterations: n,
            out: None,
        };
        let e = atan2_error(&u, 4000);
        assert!(
            e <= u.error_bound() + F64_SLACK,
            "atan2 n={n}: {e:e} > {:e}",
            u.error_bound()
        );
        if n <= 32 {
            assert!(e > u.error_bound() / 8.0, "atan2 n={n}: {e:e} ≪ bound");
        }
    }
}

/// Through `Fx`: operand normalisation, kernel and output rounding together stay within
/// the kernel bound plus one output LSB (`trn`), across signs and magnitudes.
#[test]
fn end_to_end_through_fx_within_bound_plus_one_lsb() {
    let out = Format::signed(40, 24);
    let units = FunctionUnits {
        recip: RecipUnit {
            out: Some(out),
            ..recip(6, 1)
        },
        sqrt: SqrtUnit {
            out: Some(out),
            ..sqrt_unit(6, 1)
        },
        atan2: Atan2Unit {
            iterations: 20,
            out: Some(out),
        },
    };
    let d = Datapath::new("fu_test_in", Format::signed(32, 16), &units).unwrap();
    let lsb = out.lsb();
    let mut rng = Rng(4);
    for _ in 0..20_000 {
        let raw = (rng.next() as i64 >> (32 + rng.next() % 31)) as i128;
        let x = Fx::from_raw(raw, d);
        let (v, w) = (
            x.to_f64(),
            Fx::from_raw((rng.next() as i64 >> 33) as i128, d),
        );
        if raw != 0 && (1.0 / v).abs() < out.max_value() {
            let e = (x.recip().to_f64() - 1.0 / v).abs();
            assert!(
                e <= units.recip.error_bound() / v.abs() + lsb,
                "recip {v}: {e:e}"
            );
        }
        if v > 0.0 {
            let e = (x.sqrt().to_f64() - v.sqrt()).abs();
            assert!(
                e <= units.sqrt.error_bound() * v.sqrt() + lsb,
                "sqrt {v}: {e:e}"
            );
            if 1.0 / v.sqrt() < out.max_value() {
                let e = (x.rsqrt().to_f64() - 1.0 / v.sqrt()).abs();
                assert!(
                    e <= units.sqrt.error_bound() / v.sqrt() + lsb,
                    "rsqrt {v}: {e:e}"
                );
            }
        }
        let e = (x.atan2(w).to_f64() - v.atan2(w.to_f64())).abs();
        let bound = units.atan2.error_bound() + 2f64.powi(-58) + lsb + F64_SLACK;
        assert!(e <= bound, "atan2({v}, {}) : {e:e}", w.to_f64());
    }
}

/// Prints the table in `docs/fixed-point.md` (`-- --ignored --nocapture`).
#[test]
#[ignore]
fn print_error_table() {
    let l2 = |e: f64| {
        if e > 0.0 {
            format!("2^{:.1}", e.log2())
        } else {
            "0".into()
        }
    };
    println!("| unit | table_bits | iterations | ROM | measured max error | bound |");
    println!("| --- | --- | --- | --- | --- | --- |");
    for (t, n) in RECIP_SETTINGS {
        let u = recip(t, n);
        let e = recip_error(&u, 200_000);
        let rom = format!("{} × {} b", 1u32 << t, t + 5);
        println!(
            "| recip | {t} | {n} | {rom} | {} | {} |",
            l2(e),
            l2(u.error_bound())
        );
    }
    for (t, n) in SQRT_SETTINGS {
        let u = sqrt_unit(t, n);
        let (er, es) = sqrt_errors(&u, 200_000);
        let rom = format!("{} × {} b", 3u32 << (t - 2), t + 5);
        let m = format!("rsqrt {}, sqrt {}", l2(er), l2(es));
        println!(
            "| sqrt | {t} | {n} | {rom} | {m} | {} |",
            l2(u.error_bound())
        );
    }
    for n in ATAN2_SETTINGS {
        let u = Atan2Unit {
            iterations: n,
            out: None,
        };
        let e = atan2_error(&u, 200_000);
        println!(
            "| atan2 | — | {n} | {n} × 60 b | {} rad | {} rad |",
            l2(e),
            l2(u.error_bound())
        );
    }
}
