//! Prints the tightness table of `docs/shells.md`: for each kind and material, the
//! automatic shell's volume over its region's, violations, the largest field found
//! outside (a fraction of the cut), its perturbations and the time it took to build:
//!
//! ```text
//! cargo run --release --example shell_tightness
//! ```

#[path = "../tests/common/shell_cases.rs"]
mod shell_cases;

use convpipe::check;
use shell_cases::*;

fn main() {
    let t = 0.5;
    for (name, sk, r, b) in cases(&[(0.4, 1.0), (0.3, 0.05), (0.2, 8.0), (1.0, 0.5)]) {
        let p = prim(sk, r, b, t);
        let t0 = std::time::Instant::now();
        let sc = scene(vec![p], vec![], t, 0.01);
        let shells = sc.shells();
        let built = t0.elapsed();
        let c = check::check_shell(&sc, &shells[0], 400_000, 17);
        println!(
            "| {name} | {r} | {b} | {:.3} | {} | {:.4} | {} | {:.0?} |",
            c.tightness.unwrap_or(f64::NAN),
            c.violations,
            c.max_field_outside / 0.01,
            shells[0].form.perturbation_count(),
            built
        );
    }
}
