//! Function-unit vectors: the reciprocal, square-root and CORDIC units of one
//! [`Datapath`], fed given operand words, as stimulus and response lines with the same
//! field layouts and manifest entries as the pipeline units (fields by name, formats), and
//! the units' tables as `$readmemh` memory images.
//!
//! Each function is one RTL unit (`hw_model/rtl/funits/`): the operand word in the
//! datapath's format in, the result word in the unit's output format out, exactly as
//! `Fx::recip`, `Fx::sqrt`, `Fx::rsqrt` and `Fx::atan2` form them. The square-root unit
//! answers both `sqrt` and `rsqrt` (one kernel). A unit named `U` writes `U.stim.hex`,
//! `U.resp.hex` and `U.<memory>.mem.hex`; its manifest entry ([`FunitEntry`]) names the
//! function, the kernel parameters and the memory images.

use super::layout::Layout;
use super::memory::{Memory, funit_memories};
use super::{MemoryInfo, WordInfo};
use crate::Error;
use crate::arith::Real;
use crate::arith::fixed::{Datapath, Format, Fx};
use crate::pipeline::FunctionUnit;
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::Path;

/// Which function a unit computes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Function {
    /// `1/x`.
    Recip,
    /// `sqrt(x)` and `1/sqrt(x)`, one reciprocal-square-root kernel.
    Sqrt,
    /// `atan2(y, x)` by CORDIC.
    Atan2,
}

/// One function unit's vectors, ready to write.
#[derive(Clone, Debug)]
pub struct FunitVectors {
    /// The unit's name, which also names its files (e.g. `root_solver.recip`).
    pub unit: String,
    /// What it computes.
    pub function: Function,
    /// The operand datapath's name.
    pub datapath: String,
    /// The stimulus word.
    pub stim: Layout,
    /// The response word.
    pub resp: Layout,
    /// One line per transaction, each ending in `\n`.
    pub stim_hex: String,
    /// See `stim_hex`.
    pub resp_hex: String,
    /// Transactions.
    pub count: usize,
    /// Kernel parameters (`table_bits`, `iterations`), as the RTL's parameters.
    pub params: BTreeMap<&'static str, i64>,
    /// The unit's ROMs.
    pub memories: Vec<Memory>,
}

/// A function unit's manifest entry: the pipeline units' fields, plus what the RTL needs
/// to instantiate the unit (the same as `convpipe vectors` writes for its sub-units).
#[derive(Clone, Debug, Serialize)]
pub struct FunitEntry {
    /// What it computes.
    pub function: Function,
    /// The operand datapath's name.
    pub datapath: String,
    /// The stimulus word.
    pub stimulus: WordInfo,
    /// The response word.
    pub response: WordInfo,
    /// Transactions: lines in each file.
    pub count: usize,
    /// Always false: every operand given is written.
    pub limited: bool,
    /// Kernel parameters.
    pub params: BTreeMap<&'static str, i64>,
    /// The ROMs' images.
    pub memories: Vec<MemoryInfo>,
}

impl FunitVectors {
    /// Its manifest entry, its ROM images written into `dir`.
    pub fn entry(&self, dir: &Path) -> Result<FunitEntry, Error> {
        let info = |l: &Layout, ext: &str| WordInfo::of(&format!("{}.{ext}.hex", self.unit), l);
        Ok(FunitEntry {
            function: self.function,
            datapath: self.datapath.clone(),
            stimulus: info(&self.stim, "stim"),
            response: info(&self.resp, "resp"),
            count: self.count,
            limited: false,
            params: self.params.clone(),
            memories: self
                .memories
                .iter()
                .map(|m| m.write(dir, &self.unit))
                .collect::<Result<_, _>>()?,
        })
    }

    /// The stimulus and response files: `(name, contents)`.
    pub fn files(&self) -> Vec<(String, String)> {
        vec![
            (format!("{}.stim.hex", self.unit), self.stim_hex.clone()),
            (format!("{}.resp.hex", self.unit), self.resp_hex.clone()),
        ]
    }
}

/// The output datapaths of `dp`'s units (the operand's own where a unit has no `out`).
fn outputs(dp: Datapath) -> (Datapath, Datapath, Datapath) {
    let i = dp.info();
    (
        i.recip_out.unwrap_or(dp),
        i.sqrt_out.unwrap_or(dp),
        i.atan2_out.unwrap_or(dp),
    )
}

/// Packs rows of operand words and result values.
struct Rows {
    stim: Layout,
    resp: Layout,
    stim_hex: String,
    resp_hex: String,
    count: usize,
}

impl Rows {
    fn new(stim: Layout, resp: Layout) -> Self {
        Self {
            stim,
            resp,
            stim_hex: String::new(),
            resp_hex: String::new(),
            count: 0,
        }
    }

    fn push(&mut self, stim: &[u64], resp: &[Fx]) {
        self.stim.hex(stim, &mut self.stim_hex);
        self.stim_hex.push('\n');
        let r: Vec<u64> = resp.iter().map(|x| x.to_bits()).collect();
        self.resp.hex(&r, &mut self.resp_hex);
        self.resp_hex.push('\n');
        self.count += 1;
    }

    fn done(
        self,
        unit: &str,
        function: Function,
        dp: Datapath,
        params: BTreeMap<&'static str, i64>,
        memories: Vec<Memory>,
    ) -> FunitVectors {
        FunitVectors {
            unit: unit.to_string(),
            function,
            datapath: dp.name().to_string(),
            stim: self.stim,
            resp: self.resp,
            stim_hex: self.stim_hex,
            resp_hex: self.resp_hex,
            count: self.count,
            params,
            memories,
        }
    }
}

/// The reciprocal unit of `dp` on `operands` (words of `dp`'s format).
pub fn recip(unit: &str, dp: Datapath, operands: &[u64]) -> FunitVectors {
    let (out, _, _) = outputs(dp);
    let mut s = Layout::new();
    s.fixed("x", dp.format());
    let mut r = Layout::new();
    r.fixed("recip", out.format());
    let mut rows = Rows::new(s, r);
    for &w in operands {
        let x = Fx::from_bits(w, dp);
        rows.push(&[x.to_bits()], &[x.recip()]);
    }
    let u = dp.units().recip;
    let params = BTreeMap::from([
        ("table_bits", i64::from(u.table_bits)),
        ("iterations", i64::from(u.iterations)),
    ]);
    let mems = funit_memories(FunctionUnit::Recip, dp);
    rows.done(unit, Function::Recip, dp, params, mems)
}

/// The square-root unit of `dp` on `operands`: both `sqrt` and `rsqrt` of each.
pub fn sqrt(unit: &str, dp: Datapath, operands: &[u64]) -> FunitVectors {
    let (_, out, _) = outputs(dp);
    let mut s = Layout::new();
    s.fixed("x", dp.format());
    let mut r = Layout::new();
    r.fixed("sqrt", out.format()).fixed("rsqrt", out.format());
    let mut rows = Rows::new(s, r);
    for &w in operands {
        let x = Fx::from_bits(w, dp);
        rows.push(&[x.to_bits()], &[x.sqrt(), x.rsqrt()]);
    }
    let u = dp.units().sqrt;
    let params = BTreeMap::from([
        ("table_bits", i64::from(u.table_bits)),
        ("iterations", i64::from(u.iterations)),
    ]);
    let mems = funit_memories(FunctionUnit::Sqrt, dp);
    rows.done(unit, Function::Sqrt, dp, params, mems)
}

/// The CORDIC unit of `dp` on `(y, x)` operand pairs (both words of `dp`'s format).
pub fn atan2(unit: &str, dp: Datapath, operands: &[(u64, u64)]) -> FunitVectors {
    let (_, _, out) = outputs(dp);
    let mut s = Layout::new();
    s.fixed("y", dp.format()).fixed("x", dp.format());
    let mut r = Layout::new();
    r.fixed("atan2", out.format());
    let mut rows = Rows::new(s, r);
    for &(wy, wx) in operands {
        let (y, x) = (Fx::from_bits(wy, dp), Fx::from_bits(wx, dp));
        rows.push(&[y.to_bits(), x.to_bits()], &[y.atan2(x)]);
    }
    let u = dp.units().atan2;
    let params = BTreeMap::from([
        ("iterations", i64::from(u.iterations)),
        ("stage_iters", i64::from(u.stage_iterations)),
    ]);
    let mems = funit_memories(FunctionUnit::Atan2, dp);
    rows.done(unit, Function::Atan2, dp, params, mems)
}

/// The CORDIC unit's constants image: π and π/2 at its 60 fractional bits.
pub fn cordic_consts() -> [u64; 2] {
    let pi = pi_120();
    [from_120(pi) as u64, from_120(pi / 2) as u64]
}

/// `atan(1/n) · 2^120` by its alternating series in integers: the CORDIC unit's own
/// derivation of π (`src/arith/funits.rs`), repeated here for its constants' image.
fn atan_inv_120(n: i128) -> i128 {
    let mut p = (1i128 << 120) / n;
    let (mut sum, mut k) = (0i128, 0i128);
    while p != 0 {
        let term = p / (2 * k + 1);
        sum += if k % 2 == 0 { term } else { -term };
        p /= n * n;
        k += 1;
    }
    sum
}

/// π · 2^120 by Machin's formula.
fn pi_120() -> i128 {
    16 * atan_inv_120(5) - 4 * atan_inv_120(239)
}

/// `v · 2^-60`, rounded to nearest: a constant at the CORDIC datapath's 60 fractional bits.
fn from_120(v: i128) -> i64 {
    ((v + (1i128 << 59)) >> 60) as i64
}

/// Operand words of format `f` that a function unit's edge cases need: zero, one LSB
/// either way, the smallest and largest words, every power of two (and its negation)
/// that the word holds, and one and its neighbours where the word holds one.
pub fn edge_operands(f: Format) -> Vec<u64> {
    let bits = u32::from(f.bits);
    let mask = if bits == 64 {
        u64::MAX
    } else {
        (1u64 << bits) - 1
    };
    let word = |raw: i128| (raw as u64) & mask;
    let (lo, hi) = (f.min_raw(), f.max_raw());
    let mut out = vec![word(0), word(1), word(lo), word(hi), word(hi - 1)];
    if f.signed {
        out.push(word(-1));
        out.push(word(lo + 1));
    }
    for k in 0..bits {
        let p = 1i128 << k;
        if p <= hi {
            out.push(word(p));
            out.push(word(p + 1));
            out.push(word(p - 1));
            if f.signed {
                out.push(word(-p));
            }
        }
    }
    if (0..bits as i32 - 1).contains(&i32::from(f.frac)) {
        let one = 1i128 << f.frac;
        out.extend([word(one), word(one + 1), word(one - 1)]);
    }
    out.sort_unstable();
    out.dedup();
    out
}

/// Write function-unit vector sets into `dir` (created if missing): every unit's files
/// and a `manifest.json` whose `units` holds their entries, marked as a vector set of
/// this tool so that `convpipe vectors` may replace it.
pub fn write_set(dir: &Path, sets: &[FunitVectors]) -> Result<(), Error> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let mut units: BTreeMap<String, FunitEntry> = BTreeMap::new();
    for v in sets {
        for (name, text) in v.files() {
            let p = dir.join(name);
            std::fs::write(&p, text).map_err(|e| Error::io(&p, e))?;
        }
        units.insert(v.unit.clone(), v.entry(dir)?);
    }
    let manifest = serde_json::json!({
        "generator": "convpipe vectors",
        "convpipe_version": env!("CARGO_PKG_VERSION"),
        "order": "operands in the order given",
        "units": units,
    });
    let p = dir.join("manifest.json");
    let text = serde_json::to_string_pretty(&manifest).unwrap_or_default() + "\n";
    std::fs::write(&p, text).map_err(|e| Error::io(&p, e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arith::funits::{Atan2Unit, FunctionUnits, RecipUnit, SqrtUnit};

    fn dp(name: &str, f: Format, units: FunctionUnits) -> Datapath {
        Datapath::new(name, f, &units).unwrap()
    }

    #[test]
    fn results_are_the_datapath_functions_in_their_output_formats() {
        let units = FunctionUnits {
            recip: RecipUnit {
                table_bits: 5,
                iterations: 1,
                out: Some(Format::signed(40, 20)),
            },
            sqrt: SqrtUnit::default(),
            atan2: Atan2Unit {
                iterations: 12,
                stage_iterations: 4,
                out: Some(Format::signed(16, 13)),
            },
        };
        let d = dp("vectors_funits_test", Format::signed(32, 16), units);
        let ops = edge_operands(d.format());
        let v = recip("t.recip", d, &ops);
        assert_eq!(v.count, ops.len());
        assert_eq!(v.resp.fields()[0].format, Some(Format::signed(40, 20)));
        assert_eq!(v.memories[0].rows.len(), 32);
        let line = v
            .resp_hex
            .lines()
            .nth(ops.iter().position(|&w| w == 1 << 16).unwrap());
        // 1/1 = 1 at 20 fractional bits, within the kernel's documented error.
        let r = u64::from_str_radix(line.unwrap(), 16).unwrap() as i64;
        let tol = (d.units().recip.error_bound() * (1 << 20) as f64).ceil() as i64 + 1;
        assert!((r - (1 << 20)).abs() <= tol, "{r:#x} (tolerance {tol})");
        let s = sqrt("t.sqrt", d, &ops);
        assert_eq!(s.resp.fields().len(), 2);
        assert_eq!(s.memories[0].rows.len(), 3 << 6);
        let a = atan2("t.atan2", d, &[(1 << 16, 0), (0, 0)]);
        assert_eq!(a.memories[0].rows.len(), 12);
        let dir = std::env::temp_dir().join(format!("convpipe-funits-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let e = a.entry(&dir).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(e.memories[1].name, "consts");
        assert_eq!(e.memories[1].depth, 2);
        assert_eq!(e.response.fields[0].name, "atan2");
        // atan2(1, 0) = π/2 in s16.13: 12868 LSBs (within the 12 iterations' error).
        let z = u64::from_str_radix(a.resp_hex.lines().next().unwrap(), 16).unwrap() as i64;
        assert!((z - 12868).abs() <= 8, "{z}");
        assert_eq!(a.resp_hex.lines().nth(1), Some("0000"));
    }

    #[test]
    fn edge_operands_hold_the_ends_and_powers_of_two() {
        let f = Format::signed(12, 4);
        let e = edge_operands(f);
        for w in [0u64, 1, 0x7ff, 0x800, 0xfff, 0x10, 0x400, 0xc00] {
            assert!(e.contains(&w), "{w:#x} missing");
        }
        assert!(e.iter().all(|&w| w < 1 << 12));
        let u = edge_operands(Format::unsigned(64, 70));
        assert!(u.contains(&u64::MAX) && u.contains(&(1 << 63)));
    }
}
