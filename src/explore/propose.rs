//! `convpipe propose`: the fewest fractional bits per datapath that meet an error target.
//!
//! Integer bits come from the range analysis (with its safety margin). Then, per datapath,
//! a binary search over its fractional bits with every other datapath held at the given
//! configuration finds the fewest that meet the target (the error falls as bits grow; the
//! search assumes it does so monotonically and checks its upper end first). The
//! combination is then checked on its own; while it misses the target, every searched
//! datapath gets one more fractional bit.

use super::ranges::{RangeReport, Slot, analyze};
use super::run::{PointResult, evaluate, run_indexed};
use crate::Error;
use crate::arith::format::Format;
use crate::cost::CostModel;
use crate::frame::Frame;
use crate::hw::HwConfig;
use crate::report::Comparison;
use crate::scene::Scene;
use std::path::Path;

/// What counts as good enough, against golden.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Target {
    /// Largest accepted `depth_p99_lsb16`.
    pub depth_lsb16: f64,
    /// Largest accepted `coverage_mismatch_frac`.
    pub coverage: f64,
}

impl Target {
    /// Whether `e` meets the target.
    pub fn met(&self, e: &Comparison) -> bool {
        e.depth_p99_lsb16 <= self.depth_lsb16 && e.coverage_mismatch_frac <= self.coverage
    }
}

/// One evaluation of the search.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Trial {
    pub frac: i32,
    pub depth_p99_lsb16: f64,
    pub coverage_mismatch_frac: f64,
    pub met: bool,
}

/// The search for one datapath.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Choice {
    /// The slot's TOML path (`formats.coefficient`, …).
    pub key: String,
    pub given: Format,
    pub int_bits: i32,
    /// Fewest fractional bits meeting the target alone; `None` when even the most did not.
    pub frac_alone: Option<i32>,
    /// In the proposed configuration.
    pub proposed: Format,
    pub trials: Vec<Trial>,
}

/// The proposal.
pub struct Proposal {
    pub config: HwConfig,
    pub choices: Vec<Choice>,
    pub ranges: RangeReport,
    /// The proposed configuration, checked (with timing and cost).
    pub check: PointResult,
    /// Rounds of "one more fractional bit everywhere" the combination needed.
    pub bumps: u32,
    pub met: bool,
    pub target: Target,
}

/// `like` with `int_bits` integer and `frac` fractional bits.
fn format_with(like: Format, int_bits: i32, frac: i32) -> Format {
    Format {
        bits: (int_bits + frac).clamp(1, 64) as u8,
        frac: frac.clamp(i8::MIN as i32, i8::MAX as i32) as i8,
        ..like
    }
}

/// Largest bump rounds of the combination check.
const MAX_BUMPS: u32 = 8;

/// Search `scene` under `cfg` for the fewest fractional bits per datapath meeting
/// `target`; `jobs` datapaths are searched at once.
pub fn propose(
    scene: &Scene,
    cfg: &HwConfig,
    source: &Path,
    target: Target,
    margin_bits: i32,
    jobs: usize,
) -> Result<Proposal, Error> {
    let ranges = analyze(scene, cfg, source, margin_bits)?;
    let (golden, _) = crate::golden::render(scene, &cfg.options())?;
    let cost = CostModel::bundled();
    let slots: Vec<(Slot, Format, i32)> = Slot::all(cfg)
        .into_iter()
        .filter_map(|s| {
            let given = s.get(cfg)?;
            let int = ranges.proposed_int_bits(s)?.clamp(1, 63);
            Some((s, given, int))
        })
        .collect();
    let choices = run_indexed(
        jobs,
        slots.len(),
        |k| {
            let (slot, given, int) = slots[k];
            search(scene, cfg, source, &golden, &cost, target, slot, given, int)
        },
        || {},
    )?;
    let mut fracs: Vec<i32> = choices
        .iter()
        .map(|c| c.frac_alone.unwrap_or(64 - c.int_bits))
        .collect();
    let mut bumps = 0;
    loop {
        let mut prop = cfg.clone();
        for ((slot, given, int), &f) in slots.iter().zip(&fracs) {
            slot.set(&mut prop, format_with(*given, *int, f));
        }
        let check = evaluate(scene, &prop, source, &golden, &cost, true)?;
        let met = target.met(&check.error);
        let maxed = slots
            .iter()
            .zip(&fracs)
            .all(|((_, _, int), &f)| f >= 64 - int);
        if met || bumps >= MAX_BUMPS || maxed {
            let choices = choices
                .into_iter()
                .zip(&fracs)
                .map(|(mut c, &f)| {
                    c.proposed = format_with(c.given, c.int_bits, f);
                    c
                })
                .collect();
            return Ok(Proposal {
                config: prop,
                choices,
                ranges,
                check,
                bumps,
                met,
                target,
            });
        }
        bumps += 1;
        for ((_, _, int), f) in slots.iter().zip(fracs.iter_mut()) {
            *f = (*f + 1).min(64 - int);
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn search(
    scene: &Scene,
    cfg: &HwConfig,
    source: &Path,
    golden: &Frame,
    cost: &CostModel,
    target: Target,
    slot: Slot,
    given: Format,
    int: i32,
) -> Result<Choice, Error> {
    let mut trials = Vec::new();
    let mut trial = |frac: i32| -> Result<bool, Error> {
        let mut c = cfg.clone();
        slot.set(&mut c, format_with(given, int, frac));
        let r = evaluate(scene, &c, source, golden, cost, false)?;
        let met = target.met(&r.error);
        trials.push(Trial {
            frac,
            depth_p99_lsb16: r.error.depth_p99_lsb16,
            coverage_mismatch_frac: r.error.coverage_mismatch_frac,
            met,
        });
        Ok(met)
    };
    let (mut lo, mut hi) = ((1 - int).max(0), 64 - int);
    let frac_alone = if !trial(hi)? {
        None
    } else {
        // Invariant: `hi` meets the target; everything below `lo` was not tried or fails.
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if trial(mid)? {
                hi = mid;
            } else {
                lo = mid + 1;
            }
        }
        Some(hi)
    };
    Ok(Choice {
        key: slot.key().to_string(),
        given,
        int_bits: int,
        frac_alone,
        proposed: given,
        trials,
    })
}

impl Proposal {
    /// The proposed configuration file: a comment saying where it came from, then the
    /// configuration.
    pub fn config_text(&self, scene: &Path, source: &Path) -> String {
        let e = &self.check.error;
        let mut s = format!(
            "# Proposed by `convpipe propose {} --hw {}`: target depth p99 <= {} LSB16 and\n\
             # coverage mismatch <= {}; measured {:.3} LSB16 and {:.3e} ({}met).\n",
            scene.display(),
            source.display(),
            self.target.depth_lsb16,
            self.target.coverage,
            e.depth_p99_lsb16,
            e.coverage_mismatch_frac,
            if self.met { "" } else { "NOT " },
        );
        for c in &self.choices {
            s += &format!(
                "# {}: {} -> {} ({} integer bits from the range probe)\n",
                c.key, c.given, c.proposed, c.int_bits
            );
        }
        s += "\n";
        s += &self.config.to_toml();
        s
    }

    /// A few lines for the terminal.
    pub fn summary(&self) -> String {
        let mut s = String::new();
        for c in &self.choices {
            let alone = match c.frac_alone {
                Some(f) => format!("{f} fractional bits meet the target alone"),
                None => "the target is not met alone even at 64 bits".to_string(),
            };
            s += &format!(
                "{:<26} {:<14} -> {:<14} ({alone}; {} trials)\n",
                c.key,
                c.given.to_string(),
                c.proposed.to_string(),
                c.trials.len()
            );
        }
        let e = &self.check.error;
        s += &format!(
            "combination{}: depth p99 {:.3} LSB16 (target {}), coverage mismatch {:.3e} (target {}): {}\n",
            if self.bumps > 0 {
                format!(" after {} extra bit(s)", self.bumps)
            } else {
                String::new()
            },
            e.depth_p99_lsb16,
            self.target.depth_lsb16,
            e.coverage_mismatch_frac,
            self.target.coverage,
            if self.met { "met" } else { "NOT met" }
        );
        s += &format!(
            "cycles {}, area {:.0} gates, overflows {}\n",
            self.check.cycles(),
            self.check.cost.total,
            self.check.overflows()
        );
        s
    }
}
