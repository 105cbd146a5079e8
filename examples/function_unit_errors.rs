//! Prints the table of the function units' measured kernel errors against their bounds
//! that `docs/fixed-point.md` shows:
//!
//! ```text
//! cargo run --release --example function_unit_errors
//! ```

#[path = "../tests/common/funit_error.rs"]
mod funit_error;

use convpipe::arith::fixed::Atan2Unit;
use funit_error::*;

fn main() {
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
            ..Atan2Unit::default()
        };
        let e = atan2_error(&u, 200_000);
        println!(
            "| atan2 | — | {n} | {n} × 60 b | {} rad | {} rad |",
            l2(e),
            l2(u.error_bound())
        );
    }
}
