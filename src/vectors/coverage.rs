//! Coverage: the corner cases a target's transactions hit, per transaction a bit set, per
//! target a count of the transactions that hit each case (`docs/test-vectors.md`,
//! "Coverage" lists them).
//!
//! Two kinds of case: what an operation of one of the target's datapaths did — saturate,
//! wrap, round down, round up, land on an exact half (a tie), convert a NaN — as the tapped
//! arithmetic saw it ([`super::tap`]), and each outcome of the target's decisions (a tile
//! culled or kept, a ray hit or missed, a tangent root, an exhausted budget, …).

use super::tap::event;
use super::target::Target;
use crate::arith::fixed::{Datapath, Format, Overflow, Round};
use crate::pipeline::{FunctionUnit, Stage, UnitId};
use serde::Serialize;
use std::collections::BTreeMap;

/// The decisions of a target, by case name.
fn decisions(t: Target) -> &'static [&'static str] {
    match t {
        Target::Unit(UnitId::CoefficientTransformer) => &[],
        Target::Unit(UnitId::PerturbationMax) => &[
            "tight",
            "paper",
            "node_dropped",
            "node_kept",
            "dead_node_in",
            "dropped_with_parent",
        ],
        Target::Unit(UnitId::EnvelopeTester) => &[
            "tight",
            "paper",
            "outside",
            "inside",
            "upper_negative",
            "kept_by_r",
        ],
        Target::Unit(UnitId::BinaryDepth) => &[
            "tight",
            "paper",
            "found",
            "not_found",
            "single_leaf",
            "range_cull",
            "envelope_cull",
            "tile_search",
            "within_search",
            "renormalized",
            "empty_range",
        ],
        Target::Unit(UnitId::RootSolver) => &[
            "hit",
            "miss",
            "one_span",
            "several_spans",
            "refinement",
            "bound_skip",
            "tangent_root",
            "root_check_failed",
            "budget_exhausted",
            "field_clamp",
        ],
        Target::Function(FunctionUnit::Recip) => &["zero", "negative", "positive"],
        Target::Function(FunctionUnit::Sqrt) => &["not_positive", "positive"],
        Target::Function(FunctionUnit::Atan2) => {
            &["origin", "quadrant1", "quadrant2", "quadrant3", "quadrant4"]
        }
        Target::Field(_) => &["zero_field", "positive_field", "negative_field"],
        Target::Stage(Stage::Bernstein) => &["starts_above", "all_below", "crossing"],
        Target::Stage(Stage::Split) => &[],
        Target::Stage(Stage::Isolate) => &["found", "none", "at_start", "budget_spent"],
    }
}

/// A target's cases: its datapaths' events, then its decisions; bit `k` of a
/// transaction's set is case `k`.
#[derive(Clone, Debug)]
pub struct Cases {
    /// The datapaths whose events count, with the names reports give them.
    pub datapaths: Vec<(Datapath, String)>,
    names: Vec<String>,
    /// Cases the configuration rules out (a wrap in a saturating format, rounding up
    /// under `trn`, …).
    impossible: Vec<bool>,
}

impl Cases {
    /// The cases of `t`, whose datapaths are `dps` (`(datapath, name, is a function
    /// unit's output)`).
    pub fn new(t: Target, dps: &[(Datapath, &str, bool)]) -> Cases {
        let mut names = Vec::new();
        let mut impossible = Vec::new();
        for &(dp, name, out) in dps {
            let f = dp.format();
            for (ev, ev_name) in event::ALL {
                names.push(format!("{name}.{ev_name}"));
                impossible.push(ruled_out(f, ev, out) || !computes(t, ev));
            }
        }
        for d in decisions(t) {
            names.push((*d).to_string());
            impossible.push(false);
        }
        assert!(names.len() <= 64, "{t}: too many cases");
        Cases {
            datapaths: dps.iter().map(|&(d, n, _)| (d, n.to_string())).collect(),
            names,
            impossible,
        }
    }

    /// The bit of a decision case.
    pub fn bit(&self, name: &str) -> u64 {
        let k = self
            .names
            .iter()
            .position(|n| n == name)
            .unwrap_or_else(|| panic!("no case {name}"));
        1 << k
    }

    /// The bits of `name` when `on`.
    pub fn when(&self, name: &str, on: bool) -> u64 {
        if on { self.bit(name) } else { 0 }
    }

    /// The bits of the events `masks` (one per datapath, in [`Cases::datapaths`] order).
    pub fn events(&self, masks: &[u8]) -> u64 {
        let mut bits = 0u64;
        for (i, &m) in masks.iter().enumerate() {
            for (k, (ev, _)) in event::ALL.iter().enumerate() {
                if m & ev != 0 {
                    bits |= 1 << (i * event::ALL.len() + k);
                }
            }
        }
        bits
    }

    /// The datapaths, in event-mask order.
    pub fn dps(&self) -> Vec<Datapath> {
        self.datapaths.iter().map(|(d, _)| *d).collect()
    }

    /// The case names.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The report of `counts` (per case) for the manifest.
    pub fn report(&self, frame: &[u64], directed: &[u64]) -> Coverage {
        let mut cases = BTreeMap::new();
        for (k, n) in self.names.iter().enumerate() {
            cases.insert(
                n.clone(),
                CaseCount {
                    frame: frame[k],
                    directed: directed[k],
                    possible: !self.impossible[k],
                },
            );
        }
        Coverage { cases }
    }

    /// How many cases there are.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// No case at all.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
}

/// Can target `t`'s own operations produce event `ev` at all? The envelope tester only
/// adds, negates, takes absolute values and maxima of words of one format
/// (`units::envelope_tester::upper_bound`): exact but for overflow, so it never rounds
/// and converts no constant (no NaN); its datapath cases are saturation and wrap alone.
fn computes(t: Target, ev: u8) -> bool {
    match t {
        Target::Unit(UnitId::EnvelopeTester) => matches!(ev, event::SAT | event::WRAP),
        _ => true,
    }
}

/// Does format `f` rule event `ev` out? (`out`: a function unit's output, whose `1/0`
/// saturates whatever the overflow mode.)
fn ruled_out(f: Format, ev: u8, out: bool) -> bool {
    match ev {
        event::WRAP => f.overflow == Overflow::Sat,
        event::SAT => f.overflow == Overflow::Wrap && !out,
        event::UP => f.round == Round::Trn,
        _ => false,
    }
}

/// One target's coverage in the manifest.
#[derive(Clone, Debug, Serialize)]
pub struct Coverage {
    /// Per case: the transactions of the frame and the directed ones that hit it.
    pub cases: BTreeMap<String, CaseCount>,
}

/// How many transactions hit one case.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct CaseCount {
    /// Transactions from the frame.
    pub frame: u64,
    /// Directed transactions (`--directed`).
    pub directed: u64,
    /// False where the configuration rules the case out.
    pub possible: bool,
}
