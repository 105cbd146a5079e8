//! Range analysis: the values each datapath must hold, the integer bits that needs, and
//! how the given configuration fares, as MATLAB's Fixed-Point Tool proposes integer bits.
//!
//! The "float model" ranges come from a range probe: the hardware model itself with every
//! format widened to a 64-bit saturating word. The probe first runs with 40 integer bits
//! (24 fractional) to find the magnitudes, then again with the integer bits that needs
//! plus two (at most [`PROBE_MAX_INT_BITS`]) and every remaining bit fractional, repeating
//! while anything saturates, so its values follow the float model closely (the report gives the probe's own error against
//! golden to show it). Instrumenting the `f64` golden model instead would need counters
//! in its arithmetic; the probe reuses the hardware model's range logging as it is.

use super::run::evaluate;
use crate::Error;
use crate::arith::format::{Format, Overflow};
use crate::arith::stats::{Counts, DatapathStats};
use crate::cost::CostModel;
use crate::hw::HwConfig;
use crate::report::Comparison;
use crate::scene::Scene;
use std::path::Path;

/// A configurable format: `formats.<name>` or a function unit's `out`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Slot {
    /// `formats.coefficient`: the shells' coefficients and bounds.
    Coefficient,
    /// `formats.perturbation`: the perturbation max unit's bounds.
    Perturbation,
    /// `formats.field`: the root solver.
    Field,
    /// `function_units.recip.out`, when set.
    RecipOut,
    /// `function_units.sqrt.out`, when set.
    SqrtOut,
    /// `function_units.atan2.out`, when set.
    Atan2Out,
}

impl Slot {
    /// The slot's TOML path.
    pub fn key(self) -> &'static str {
        match self {
            Slot::Coefficient => "formats.coefficient",
            Slot::Perturbation => "formats.perturbation",
            Slot::Field => "formats.field",
            Slot::RecipOut => "function_units.recip.out",
            Slot::SqrtOut => "function_units.sqrt.out",
            Slot::Atan2Out => "function_units.atan2.out",
        }
    }

    /// The slot's short name in reports (`coefficient`, `recip.out`, …).
    pub fn name(self) -> &'static str {
        match self {
            Slot::Coefficient => "coefficient",
            Slot::Perturbation => "perturbation",
            Slot::Field => "field",
            Slot::RecipOut => "recip.out",
            Slot::SqrtOut => "sqrt.out",
            Slot::Atan2Out => "atan2.out",
        }
    }

    /// The slot whose format datapath `name` has (`coefficient`, `field.recip`, …).
    pub fn of_datapath(name: &str) -> Option<Slot> {
        match name.rsplit('.').next()? {
            "coefficient" if name == "coefficient" => Some(Slot::Coefficient),
            "perturbation" if name == "perturbation" => Some(Slot::Perturbation),
            "field" if name == "field" => Some(Slot::Field),
            "recip" => Some(Slot::RecipOut),
            "sqrt" => Some(Slot::SqrtOut),
            "atan2" => Some(Slot::Atan2Out),
            _ => None,
        }
    }

    /// The format in `cfg`, `None` for a function unit without its own output format.
    pub fn get(self, cfg: &HwConfig) -> Option<Format> {
        let fu = &cfg.function_units;
        match self {
            Slot::Coefficient => Some(cfg.formats.coefficient),
            Slot::Perturbation => Some(cfg.formats.perturbation),
            Slot::Field => Some(cfg.formats.field),
            Slot::RecipOut => fu.recip.out,
            Slot::SqrtOut => fu.sqrt.out,
            Slot::Atan2Out => fu.atan2.out,
        }
    }

    /// Set the format in `cfg`.
    pub fn set(self, cfg: &mut HwConfig, f: Format) {
        let fu = &mut cfg.function_units;
        match self {
            Slot::Coefficient => cfg.formats.coefficient = f,
            Slot::Perturbation => cfg.formats.perturbation = f,
            Slot::Field => cfg.formats.field = f,
            Slot::RecipOut => fu.recip.out = Some(f),
            Slot::SqrtOut => fu.sqrt.out = Some(f),
            Slot::Atan2Out => fu.atan2.out = Some(f),
        }
    }

    /// Every slot `cfg` configures.
    pub fn all(cfg: &HwConfig) -> Vec<Slot> {
        [
            Slot::Coefficient,
            Slot::Perturbation,
            Slot::Field,
            Slot::RecipOut,
            Slot::SqrtOut,
            Slot::Atan2Out,
        ]
        .into_iter()
        .filter(|s| s.get(cfg).is_some())
        .collect()
    }
}

/// One datapath's ranges.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct DatapathRange {
    /// The datapath's name in the counters (`coefficient`, `field`, `field.recip`…).
    pub datapath: String,
    /// Its format in the given configuration.
    pub format: Format,
    /// Smallest value the range probe saw.
    pub min: f64,
    /// Largest value the range probe saw.
    pub max: f64,
    /// Results the probe still clamped (values beyond any 64-bit word: `1/0` and the like).
    pub probe_saturations: u64,
    /// The fewest integer bits (sign included) holding `[min, max]`.
    pub int_bits: Option<i32>,
    /// `int_bits` plus the safety margin.
    pub proposed_int_bits: Option<i32>,
    /// The given format's integer bits, `bits − frac`.
    pub given_int_bits: i32,
    /// The given configuration's wraps plus saturations on this scene.
    pub overflows: u64,
    /// Results formed in the given configuration.
    pub ops: u64,
}

/// What [`analyze`] found.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct RangeReport {
    /// Per datapath (`coefficient`, `field`, a function unit's own `out` format), its range
    /// and integer bits (docs/exploration.md, `convpipe ranges`).
    pub datapaths: Vec<DatapathRange>,
    /// Integer bits the final probe ran with, per slot key.
    pub probe_int_bits: Vec<(String, i32)>,
    /// The probe against golden (how closely it follows the float model).
    pub probe_error: Comparison,
    /// The given configuration against golden.
    pub given_error: Comparison,
    /// Safety margin added to `int_bits` for `proposed_int_bits` (`--margin`, default 1).
    pub margin_bits: i32,
}

/// The probe keeps at least 16 fractional bits: values beyond ±2^47 (`1/0` and the like)
/// saturate and are counted, not ranged.
pub const PROBE_MAX_INT_BITS: i32 = 48;

fn wide(like: Format, int_bits: i32) -> Format {
    let int_bits = int_bits.clamp(1, 63);
    Format {
        bits: 64,
        frac: (64 - int_bits).clamp(i8::MIN as i32, i8::MAX as i32) as i8,
        signed: true,
        round: like.round,
        overflow: Overflow::Sat,
    }
}

fn needed(c: &Counts) -> i32 {
    c.proposed_int_bits(true).unwrap_or(63)
}

/// Integer bits of every slot in the probe's first pass, which finds the magnitudes.
pub const PROBE_START_INT_BITS: i32 = 40;

/// The first pass's integer bits: [`PROBE_START_INT_BITS`] for every slot.
pub fn probe_start(slots: &[Slot]) -> Vec<(Slot, i32)> {
    slots.iter().map(|&s| (s, PROBE_START_INT_BITS)).collect()
}

/// The next pass's integer bits per slot: what `stats` saw (the largest over the
/// datapaths that share the slot) plus two, at most [`PROBE_MAX_INT_BITS`]; a slot that
/// formed no result keeps its bits from `prev`.
pub fn next_probe_bits(
    slots: &[Slot],
    stats: &DatapathStats,
    prev: &[(Slot, i32)],
) -> Vec<(Slot, i32)> {
    slots
        .iter()
        .map(|&s| {
            let seen = stats
                .datapaths
                .iter()
                .filter(|(n, _)| Slot::of_datapath(n) == Some(s))
                .map(|(_, c)| needed(c))
                .max();
            let old = prev
                .iter()
                .find(|p| p.0 == s)
                .map_or(PROBE_START_INT_BITS, |p| p.1);
            let b = seen.map_or(old, |b| (b + 2).min(PROBE_MAX_INT_BITS));
            (s, b)
        })
        .collect()
}

/// Whether the probe is done after pass `pass` (0 the first) ran with `bits`, formed
/// `overflows` and asks for `next`: a later pass that overflowed nothing, or one that
/// asks for what it had.
pub fn probe_settled(
    pass: u32,
    overflows: u64,
    bits: &[(Slot, i32)],
    next: &[(Slot, i32)],
) -> bool {
    (pass > 0 && overflows == 0) || next == bits
}

/// Most passes of the probe.
pub const PROBE_PASSES: u32 = 4;

/// The range probe's configuration: `cfg` with every slot a 64-bit saturating word of
/// `bits[slot]` integer bits.
pub fn probe_config(cfg: &HwConfig, bits: &[(Slot, i32)]) -> HwConfig {
    let mut p = cfg.clone();
    for &(s, b) in bits {
        let like = s.get(cfg).unwrap_or(cfg.formats.field);
        s.set(&mut p, wide(like, b));
    }
    p
}

/// Range analysis of `scene` under `cfg`; `margin_bits` is added to the integer bits the
/// probe needed.
pub fn analyze(
    scene: &Scene,
    cfg: &HwConfig,
    source: &Path,
    margin_bits: i32,
) -> Result<RangeReport, Error> {
    let (golden, _) = crate::golden::render(scene, &cfg.options())?;
    let cost = CostModel::bundled();
    let slots = Slot::all(cfg);
    let mut bits = probe_start(&slots);
    let mut probe = None;
    for pass in 0..PROBE_PASSES {
        let r = evaluate(
            scene,
            &probe_config(cfg, &bits),
            source,
            &golden,
            &cost,
            false,
        )?;
        let next = next_probe_bits(&slots, &r.datapaths, &bits);
        let settled = probe_settled(pass, r.datapaths.overflows(), &bits, &next);
        probe = Some(r);
        if settled {
            break;
        }
        bits = next;
    }
    let probe = probe.expect("at least one pass");
    let given = evaluate(scene, cfg, source, &golden, &cost, false)?;
    let mut datapaths = Vec::new();
    for (name, c) in &probe.datapaths.datapaths {
        let g = given.datapaths.get(name);
        let Some(slot) = Slot::of_datapath(name) else {
            continue;
        };
        let format = slot.get(cfg).unwrap_or(cfg.formats.field);
        let int_bits = (c.saturations == 0).then(|| needed(c));
        datapaths.push(DatapathRange {
            datapath: name.clone(),
            format,
            min: c.min,
            max: c.max,
            probe_saturations: c.saturations,
            int_bits,
            proposed_int_bits: int_bits.map(|b| b + margin_bits),
            given_int_bits: format.int_bits(),
            overflows: g.map_or(0, Counts::overflows),
            ops: g.map_or(0, |g| g.ops),
        });
    }
    Ok(RangeReport {
        datapaths,
        probe_int_bits: bits
            .iter()
            .filter(|(s, _)| {
                let seen = |n: &String| Slot::of_datapath(n) == Some(*s);
                probe.datapaths.datapaths.keys().any(seen)
            })
            .map(|(s, b)| (s.key().to_string(), *b))
            .collect(),
        probe_error: probe.error,
        given_error: given.error,
        margin_bits,
    })
}

impl RangeReport {
    /// The integer bits to give `slot`: the largest proposal over its datapaths; where
    /// the probe saturated (no finite range), the given format's integer bits.
    pub fn proposed_int_bits(&self, slot: Slot) -> Option<i32> {
        self.datapaths
            .iter()
            .filter(|d| Slot::of_datapath(&d.datapath) == Some(slot))
            .map(|d| d.proposed_int_bits.unwrap_or(d.given_int_bits))
            .max()
    }

    /// An aligned table for the terminal.
    pub fn table(&self) -> String {
        let mut s = format!(
            "{:<14} {:<14} {:>12} {:>12} {:>8} {:>8} {:>8} {:>10}\n",
            "datapath", "format", "min", "max", "int", "+margin", "given", "overflows"
        );
        for d in &self.datapaths {
            let ib = |b: Option<i32>| match b {
                Some(b) => b.to_string(),
                None => format!("64+ ({} sat)", d.probe_saturations),
            };
            s += &format!(
                "{:<14} {:<14} {:>12.4e} {:>12.4e} {:>8} {:>8} {:>8} {:>10}\n",
                d.datapath,
                d.format.to_string(),
                d.min,
                d.max,
                ib(d.int_bits),
                ib(d.proposed_int_bits),
                d.given_int_bits,
                d.overflows
            );
        }
        let e = &self.probe_error;
        s += &format!(
            "integer bits include the sign; margin {} bit(s). Range probe (s64 words, {}) vs golden: depth p99 {:.3} LSB16, coverage mismatch {}\n",
            self.margin_bits,
            self.probe_int_bits
                .iter()
                .map(|(k, b)| format!("{k} {b} int bits"))
                .collect::<Vec<_>>()
                .join(", "),
            e.depth_p99_lsb16,
            e.coverage_mismatch
        );
        let g = &self.given_error;
        s += &format!(
            "given configuration vs golden: depth p99 {:.3} LSB16, coverage mismatch {}\n",
            g.depth_p99_lsb16, g.coverage_mismatch
        );
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn datapath_names_map_to_their_slots() {
        assert_eq!(Slot::of_datapath("coefficient"), Some(Slot::Coefficient));
        assert_eq!(Slot::of_datapath("field"), Some(Slot::Field));
        assert_eq!(Slot::of_datapath("field.recip"), Some(Slot::RecipOut));
        assert_eq!(Slot::of_datapath("coefficient.atan2"), Some(Slot::Atan2Out));
        assert_eq!(Slot::of_datapath("other"), None);
        let cfg = HwConfig::default_config();
        assert_eq!(
            Slot::all(&cfg),
            [Slot::Coefficient, Slot::Perturbation, Slot::Field]
        );
        let p = probe_config(&cfg, &[(Slot::Coefficient, 5)]);
        assert_eq!(p.formats.coefficient.bits, 64);
        assert_eq!(p.formats.coefficient.frac, 59);
        assert_eq!(p.formats.coefficient.overflow, Overflow::Sat);
        assert_eq!(p.formats.field, cfg.formats.field);
    }
}
