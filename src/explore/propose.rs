//! `convpipe propose`: the fewest fractional bits per datapath that meet an error target,
//! shared out by the error budget.
//!
//! Integer bits come from the range analysis (with its safety margin). The error budget's
//! quantization entries at the given formats (each datapath in its format, the others
//! wide: [`super::budget`]) say how much of the error each datapath takes now. The target,
//! less the wide model's own error against golden (the floor no format removes), is then
//! shared out one datapath at a time, the smallest share first: each gets an equal part
//! of what is left, and a binary search over its fractional bits (the others wide) finds
//! the fewest whose own error stays within that part; what it leaves unused goes to the
//! datapaths after it, so the ones that take the most now get the most room. Depth p99s
//! are shared in quadrature, as the budget's independent parts add (docs/rendering.md
//! §The error budget), coverage mismatches as a plain sum. The budget's parts add only
//! approximately, so the combination is then checked on its own; while it misses the
//! target, every searched datapath gets one more fractional bit.

use super::budget::{WideModels, wide_models, with_given};
use super::ranges::{RangeReport, Slot, analyze};
use super::run::{PointResult, evaluate};
use crate::Error;
use crate::arith::format::Format;
use crate::cost::CostModel;
use crate::frame::Frame;
use crate::hw::HwConfig;
use crate::report::{Comparison, compare};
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

/// One evaluation of the search: the datapath at `frac` fractional bits, the others wide,
/// against the wide model.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Trial {
    /// Fractional bits tried.
    pub frac: i32,
    /// Its error against the wide model.
    pub depth_p99_lsb16: f64,
    /// Its coverage mismatch against the wide model, a fraction of the pixels.
    pub coverage_mismatch_frac: f64,
    /// Within the datapath's allowance.
    pub met: bool,
}

/// The search for one datapath.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Choice {
    /// The slot's TOML path (`formats.coefficient`, …).
    pub key: String,
    /// Its format in the given configuration.
    pub given: Format,
    /// Integer bits from the range analysis, margin included.
    pub int_bits: i32,
    /// The datapath's quantization entry at the given format (its error against the wide
    /// model), which orders the search.
    pub given_error: Share,
    /// Its part of the quantization error at the given formats (`given_error`'s depth p99
    /// over the sum of every searched datapath's; 0 when they are all 0).
    pub share: f64,
    /// What the target left it when its turn came.
    pub allowance: Share,
    /// Fewest fractional bits within the allowance alone (the others wide); `None` when
    /// even the most did not.
    pub frac_alone: Option<i32>,
    /// Its own error at `frac_alone` (or at the most fractional bits when `None`).
    pub error_alone: Share,
    /// In the proposed configuration.
    pub proposed: Format,
    /// Every evaluation of the search, in the order made.
    pub trials: Vec<Trial>,
}

/// An error in the two figures a target bounds.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Share {
    /// `depth_p99_lsb16`.
    pub depth_lsb16: f64,
    /// `coverage_mismatch_frac`.
    pub coverage: f64,
}

impl Share {
    /// The two figures of a comparison.
    pub fn of(c: &Comparison) -> Self {
        Share {
            depth_lsb16: c.depth_p99_lsb16,
            coverage: c.coverage_mismatch_frac,
        }
    }

    /// Whether both figures are at most `limit`'s.
    pub fn within(&self, limit: &Share) -> bool {
        self.depth_lsb16 <= limit.depth_lsb16 && self.coverage <= limit.coverage
    }
}

/// The proposal.
pub struct Proposal {
    /// The proposed configuration.
    pub config: HwConfig,
    /// Per datapath, in the order they were narrowed (smallest share first).
    pub choices: Vec<Choice>,
    /// The range analysis the integer bits came from.
    pub ranges: RangeReport,
    /// The wide model against golden: the part of the target no format can take back.
    pub floor: Comparison,
    /// The proposed configuration, checked (with timing and cost).
    pub check: PointResult,
    /// Rounds of "one more fractional bit everywhere" the combination needed.
    pub bumps: u32,
    /// Whether the checked combination meets the target.
    pub met: bool,
    /// The target searched for.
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
/// `target`; `jobs` renders of the budget run at once.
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
    let wide = wide_models(scene, cfg, source, jobs)?;
    let floor = compare(&golden, &wide.wide.frame, depth_range(scene));
    let given_error = |slot: Slot| {
        wide.datapaths
            .iter()
            .find(|(s, _)| *s == slot)
            .map(|(_, r)| Share::of(&compare(&wide.wide.frame, &r.frame, depth_range(scene))))
            .unwrap_or_default()
    };
    let mut slots: Vec<(Slot, Format, i32, Share)> = Slot::all(cfg)
        .into_iter()
        .filter_map(|s| {
            let given = s.get(cfg)?;
            let int = ranges.proposed_int_bits(s)?.clamp(1, 63);
            Some((s, given, int, given_error(s)))
        })
        .collect();
    // The smallest share first (a stable sort: ties keep the slots' order).
    slots.sort_by(|a, b| {
        (a.3.depth_lsb16, a.3.coverage)
            .partial_cmp(&(b.3.depth_lsb16, b.3.coverage))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let total: f64 = slots.iter().map(|s| s.3.depth_lsb16).sum();
    // Depth p99s of separate datapaths add as independent errors, in quadrature
    // (docs/rendering.md §The error budget): what is left is kept as a square.
    // Coverage mismatches are counts and add as they are.
    let mut left_sq = target.depth_lsb16.powi(2) - floor.depth_p99_lsb16.powi(2);
    let mut left_coverage = target.coverage - floor.coverage_mismatch_frac;
    let mut choices = Vec::new();
    for (k, &(slot, given, int, now)) in slots.iter().enumerate() {
        let n = (slots.len() - k) as f64;
        let allowance = Share {
            depth_lsb16: (left_sq.max(0.0) / n).sqrt(),
            coverage: left_coverage / n,
        };
        let mut c = search(scene, source, &wide, cfg, allowance, slot, given, int)?;
        c.given_error = now;
        c.share = if total > 0.0 {
            now.depth_lsb16 / total
        } else {
            0.0
        };
        left_sq -= c.error_alone.depth_lsb16.powi(2);
        left_coverage -= c.error_alone.coverage;
        choices.push(c);
    }
    let mut fracs: Vec<i32> = choices
        .iter()
        .map(|c| c.frac_alone.unwrap_or(64 - c.int_bits))
        .collect();
    let mut bumps = 0;
    loop {
        let mut prop = cfg.clone();
        for ((slot, given, int, _), &f) in slots.iter().zip(&fracs) {
            slot.set(&mut prop, format_with(*given, *int, f));
        }
        let check = evaluate(scene, &prop, source, &golden, &cost, true)?;
        let met = target.met(&check.error);
        let maxed = slots
            .iter()
            .zip(&fracs)
            .all(|((_, _, int, _), &f)| f >= 64 - int);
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
                floor,
                check,
                bumps,
                met,
                target,
            });
        }
        bumps += 1;
        for ((_, _, int, _), f) in slots.iter().zip(fracs.iter_mut()) {
            *f = (*f + 1).min(64 - int);
        }
    }
}

fn depth_range(scene: &Scene) -> f64 {
    scene.camera.far - scene.camera.near
}

/// The fewest fractional bits of `slot` whose error against the wide model, with the
/// other datapaths wide, stays within `allowance`.
#[allow(clippy::too_many_arguments)]
fn search(
    scene: &Scene,
    source: &Path,
    wide: &WideModels,
    cfg: &HwConfig,
    allowance: Share,
    slot: Slot,
    given: Format,
    int: i32,
) -> Result<Choice, Error> {
    let mut trials = Vec::new();
    let base = with_given(&wide.config, cfg, slot);
    let wide_frame: &Frame = &wide.wide.frame;
    let mut trial = |frac: i32| -> Result<Share, Error> {
        let mut c = base.clone();
        slot.set(&mut c, format_with(given, int, frac));
        let r = crate::hw::render(&scene.clone(), &c, source, false)?;
        let e = Share::of(&compare(wide_frame, &r.frame, depth_range(scene)));
        trials.push(Trial {
            frac,
            depth_p99_lsb16: e.depth_lsb16,
            coverage_mismatch_frac: e.coverage,
            met: e.within(&allowance),
        });
        Ok(e)
    };
    let (mut lo, mut hi) = ((1 - int).max(0), 64 - int);
    let widest = trial(hi)?;
    let (frac_alone, error_alone) = if !widest.within(&allowance) {
        (None, widest)
    } else {
        // Invariant: `hi` meets the allowance with error `best`; everything below `lo`
        // was not tried or fails.
        let mut best = widest;
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            let e = trial(mid)?;
            if e.within(&allowance) {
                (hi, best) = (mid, e);
            } else {
                lo = mid + 1;
            }
        }
        (Some(hi), best)
    };
    Ok(Choice {
        key: slot.key().to_string(),
        given,
        int_bits: int,
        given_error: Share::default(),
        share: 0.0,
        allowance,
        frac_alone,
        error_alone,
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
                "# {}: {} -> {} ({} integer bits from the range probe; share {:.1}% of the\n\
                 #   quantization error at the given formats, left {:.3} LSB16 and {:.3e} coverage)\n",
                c.key,
                c.given,
                c.proposed,
                c.int_bits,
                100.0 * c.share,
                c.allowance.depth_lsb16,
                c.allowance.coverage
            );
        }
        s += "\n";
        s += &self.config.to_toml();
        s
    }

    /// A few lines for the terminal.
    pub fn summary(&self) -> String {
        let f = &self.floor;
        let mut s = format!(
            "wide model vs golden (what no format removes): depth p99 {:.4} LSB16, coverage mismatch {:.3e}; datapaths narrowed smallest share first:\n",
            f.depth_p99_lsb16, f.coverage_mismatch_frac
        );
        for c in &self.choices {
            let alone = match c.frac_alone {
                Some(f) => {
                    let d = c.given.frac as i32 - f;
                    let than = match d {
                        0 => "as many as given".to_string(),
                        d if d > 0 => format!("{d} fewer than given"),
                        d => format!("{} more than given", -d),
                    };
                    format!("the target leaves it {f} fractional bits, {than}")
                }
                None => format!(
                    "its allowance is not met even at {} fractional bits",
                    64 - c.int_bits
                ),
            };
            s += &format!(
                "{:<26} {:<14} -> {:<14} ({alone}; {} trials)\n",
                c.key,
                c.given.to_string(),
                c.proposed.to_string(),
                c.trials.len()
            );
            s += &format!(
                "    share {:.1}% of the quantization error at the given formats ({:.4} LSB16); left {:.4} LSB16 and {:.3e} coverage, takes {:.4} LSB16 and {:.3e} alone\n",
                100.0 * c.share,
                c.given_error.depth_lsb16,
                c.allowance.depth_lsb16,
                c.allowance.coverage,
                c.error_alone.depth_lsb16,
                c.error_alone.coverage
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
