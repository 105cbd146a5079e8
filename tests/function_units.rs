//! Each function unit's error over its whole input range stays within its documented bound
//! (`error_bound()`), for several parameter settings; kernel errors are measured exactly
//! in integers (so they are not limited by f64's 2^-53), CORDIC's against f64 `atan2`.
//! End to end through `Fx`, the output format adds at most one LSB (`trn`).
//!
//! `cargo run --release --example function_unit_errors` prints the table of measured errors
//! that `docs/fixed-point.md` shows.

use convpipe::arith::Real;
use convpipe::arith::fixed::{Atan2Unit, Datapath, Format, FunctionUnits, Fx, RecipUnit, SqrtUnit};

#[path = "common/funit_error.rs"]
mod funit_error;

use funit_error::*;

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
            ..Atan2Unit::default()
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
            ..Atan2Unit::default()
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
