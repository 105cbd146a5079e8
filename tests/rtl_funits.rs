//! The function units' reference RTL (`hw_model/rtl/funits/`) against the bit-accurate
//! model: vector sets of `convpipe::vectors::funits` for edge-case and random operands,
//! in several operand and output formats and table and iteration settings, pass every
//! bench of `hw_model/rtl/run_bench.py`, and a flipped result bit fails it.
//!
//! Needs cocotb 2.x and a simulator, as `tests/rtl_vectors.rs` does; skipped with a
//! message without them (and on purpose with `CONVPIPE_SKIP_RTL=1`).

use convpipe::arith::fixed::{Datapath, Format, Overflow, Round};
use convpipe::arith::funits::{Atan2Unit, FunctionUnits, RecipUnit, SqrtUnit};
use convpipe::vectors::funits::{self, FunitVectors};
use std::path::Path;
use std::process::Command;

#[path = "common/bench.rs"]
mod bench;
use bench::{run_bench, simulator, stream, temp_dir};

/// Edge-case operands of `f` and `random` more: uniform words, and words of every
/// magnitude (a random word shifted right by a random amount, either sign).
fn operands(f: Format, random: usize, seed: u64) -> Vec<u64> {
    let mut r = stream(seed);
    let bits = u32::from(f.bits);
    let mask = if bits == 64 {
        u64::MAX
    } else {
        (1u64 << bits) - 1
    };
    let mut out = funits::edge_operands(f);
    for k in 0..random {
        let w = r();
        let w = if k % 2 == 0 {
            w
        } else {
            let v = (w >> 1) >> (r() % u64::from(bits));
            if f.signed && r() & 1 == 1 {
                v.wrapping_neg()
            } else {
                v
            }
        };
        out.push(w & mask);
    }
    out
}

/// The three units of `dp` over its operands, named `<prefix>.<function>`.
fn unit_sets(prefix: &str, dp: Datapath, random: usize, seed: u64) -> Vec<FunitVectors> {
    let ops = operands(dp.format(), random, seed);
    let mut r = stream(seed ^ 0xa5a5);
    let mut pairs: Vec<(u64, u64)> = Vec::new();
    // Every edge pair of a few edge words (signs, zeros, ends), then random pairs.
    let few: Vec<u64> = ops
        .iter()
        .copied()
        .step_by((ops.len() / 12).max(1))
        .collect();
    for &y in &few {
        for &x in &few {
            pairs.push((y, x));
        }
    }
    for _ in 0..random {
        pairs.push((
            ops[(r() % ops.len() as u64) as usize],
            ops[(r() % ops.len() as u64) as usize],
        ));
    }
    vec![
        funits::recip(&format!("{prefix}.recip"), dp, &ops),
        funits::sqrt(&format!("{prefix}.sqrt"), dp, &ops),
        funits::atan2(&format!("{prefix}.atan2"), dp, &pairs),
    ]
}

/// Every bench of the set passes every vector and says so.
fn all_pass(dir: &Path, sets: &[FunitVectors], env: &[(&str, &str)]) {
    let (code, out) = run_bench(dir, &[], env);
    assert_eq!(code, Some(0), "benches on {}:\n{out}", dir.display());
    for v in sets {
        let want = format!("{}: {} passed, 0 failed", v.unit, v.count);
        assert!(out.lines().any(|l| l == want), "{want}:\n{out}");
    }
}

/// The field datapath of the default configuration (s64.32 sat, the default units).
#[test]
fn function_units_match_the_default_field_datapath() {
    let Some(_) = simulator() else { return };
    let f = Format::signed(64, 32).with_overflow(Overflow::Sat);
    let dp = Datapath::new("rtl_funits_field", f, &FunctionUnits::default()).unwrap();
    let dir = temp_dir("default");
    let sets = unit_sets("field", dp, 600, 1);
    funits::write_set(&dir, &sets).unwrap();
    all_pass(&dir, &sets, &[]);
    // A flipped result bit in each unit's responses fails its bench at that transaction.
    for v in &sets {
        let file = dir.join(format!("{}.resp.hex", v.unit));
        let good = std::fs::read_to_string(&file).unwrap();
        let mut ls: Vec<String> = good.lines().map(String::from).collect();
        let k = ls.len() / 2;
        let last = ls[k].pop().unwrap();
        ls[k].push(char::from_digit(last.to_digit(16).unwrap() ^ 1, 16).unwrap());
        std::fs::write(&file, ls.join("\n") + "\n").unwrap();
        let (code, out) = run_bench(&dir, &[&v.unit], &[]);
        assert_eq!(
            code,
            Some(1),
            "{}: passed a corrupted vector:\n{out}",
            v.unit
        );
        assert!(
            out.contains(&format!("{}: {} passed, 1 failed", v.unit, v.count - 1))
                && out.contains(&format!("transaction {k}")),
            "{}:\n{out}",
            v.unit
        );
        std::fs::write(&file, good).unwrap();
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Narrow, unsigned and odd formats, output formats of their own, every rounding mode,
/// small and large tables, zero to four iterations, short and long CORDIC.
#[test]
fn function_units_match_other_formats_and_settings() {
    let Some(sim) = simulator() else { return };
    // Each setting is a new build: Icarus builds in a second, Verilator in a minute.
    // (CONVPIPE_RTL_SIM, when set, decides instead.)
    let icarus = Command::new("iverilog").arg("-V").output().is_ok()
        && std::env::var_os("CONVPIPE_RTL_SIM").is_none();
    let env: &[(&str, &str)] = if icarus && sim != "icarus" {
        &[("CONVPIPE_RTL_SIM", "icarus")]
    } else {
        &[]
    };
    let fmt = |signed: bool, bits, frac, round, overflow| {
        let f = if signed {
            Format::signed(bits, frac)
        } else {
            Format::unsigned(bits, frac)
        };
        f.with_round(round).with_overflow(overflow)
    };
    let cases = [
        (
            "narrow",
            fmt(true, 24, 12, Round::Rnd, Overflow::Wrap),
            FunctionUnits {
                recip: RecipUnit {
                    table_bits: 4,
                    iterations: 1,
                    out: Some(fmt(true, 32, 24, Round::RndConv, Overflow::Sat)),
                },
                sqrt: SqrtUnit {
                    table_bits: 5,
                    iterations: 0,
                    out: Some(fmt(true, 20, 10, Round::Rnd, Overflow::Sat)),
                },
                atan2: Atan2Unit {
                    iterations: 16,
                    stage_iterations: 3,
                    out: Some(fmt(true, 16, 13, Round::RndConv, Overflow::Wrap)),
                },
            },
        ),
        (
            "unsigned",
            fmt(false, 40, 44, Round::Trn, Overflow::Sat),
            FunctionUnits {
                recip: RecipUnit {
                    table_bits: 11,
                    iterations: 3,
                    out: Some(fmt(false, 48, -4, Round::Rnd, Overflow::Wrap)),
                },
                sqrt: SqrtUnit {
                    table_bits: 2,
                    iterations: 4,
                    out: None,
                },
                atan2: Atan2Unit {
                    iterations: 60,
                    stage_iterations: 0,
                    out: Some(fmt(true, 64, 61, Round::Rnd, Overflow::Sat)),
                },
            },
        ),
        (
            "wide",
            fmt(true, 64, 20, Round::RndConv, Overflow::Wrap),
            FunctionUnits {
                recip: RecipUnit {
                    table_bits: 1,
                    iterations: 4,
                    out: None,
                },
                sqrt: SqrtUnit {
                    table_bits: 12,
                    iterations: 2,
                    out: Some(fmt(true, 12, 2, Round::Trn, Overflow::Wrap)),
                },
                atan2: Atan2Unit {
                    iterations: 1,
                    stage_iterations: 1,
                    out: None,
                },
            },
        ),
    ];
    let dir = temp_dir("formats");
    let mut sets = Vec::new();
    for (k, (name, f, units)) in cases.iter().enumerate() {
        let dp = Datapath::new(&format!("rtl_funits_{name}"), *f, units).unwrap();
        sets.extend(unit_sets(name, dp, 300, 10 + k as u64));
    }
    funits::write_set(&dir, &sets).unwrap();
    all_pass(&dir, &sets, env);
    let _ = std::fs::remove_dir_all(&dir);
}
