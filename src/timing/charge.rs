//! What each item of recorded work costs the machine, in one place for the simulation
//! ([`super::sim`]) and the bounds beside it ([`super::bounds`]): issue-port occupancy,
//! the duration of a chain of dependent steps, payload bits and beats, memory bytes
//! (docs/hardware.md §Timing model).

use super::config::{RootSolverTiming, TimingConfig, UnitTiming};
use crate::field::Kind;
use crate::pipeline::{FunctionUnit, PixelWork, RayWork, TileWork};

/// Bits of an item's header on a link: its position, quadtree level and context.
pub const HEADER_BITS: u64 = 64;
/// Words of one coefficient set (a quadric's ten coefficients).
pub const SET_WORDS: u64 = 10;
/// Bits naming a primitive in a span.
pub const PRIMITIVE_ID_BITS: u64 = 32;

/// Words (of the field datapath) of one primitive's record, which a field evaluation
/// reads: its skeleton and its kernel's two constants (`s` and the weight).
pub const fn record_words(kind: Kind) -> u64 {
    match kind {
        // Centre; s, weight.
        Kind::Point => 5,
        // Two ends.
        Kind::Segment => 8,
        // Centre, normal, start, angle.
        Kind::Arc => 12,
        // Three vertices, normal.
        Kind::Triangle => 14,
        // A point, the normal.
        Kind::Plane => 8,
    }
}

/// `ceil(bits / width)`, at least one beat.
#[inline]
pub fn beats(bits: u64, width: u32) -> u32 {
    bits.div_ceil(width.max(1) as u64).max(1) as u32
}

/// Bytes of `bits`.
#[inline]
pub fn bytes(bits: u64) -> u64 {
    bits.div_ceil(8)
}

/// The payload of the items on each link, in bits, from the configuration's formats.
#[derive(Clone, Copy, Debug)]
pub struct Payload {
    coef: u64,
    pert: u64,
    field: u64,
    pixel_bytes: u64,
    /// Bits of one beat.
    pub width: u32,
}

impl Payload {
    /// The payloads of `cfg`'s formats.
    pub fn new(cfg: &TimingConfig) -> Self {
        Self {
            coef: cfg.coef_bits as u64,
            pert: cfg.pert_bits as u64,
            field: cfg.field_bits as u64,
            pixel_bytes: cfg.memory.pixel_bytes as u64,
            width: cfg.fifos.width,
        }
    }

    /// A tile holding `sets` coefficient sets: its stack entry and its item into the
    /// coefficient transformer.
    #[inline]
    pub fn tile_bits(&self, sets: u32) -> u64 {
        HEADER_BITS + sets as u64 * SET_WORDS * self.coef
    }

    /// A tile's four children out of the coefficient transformer: the sets it formed.
    #[inline]
    pub fn children_bits(&self, ct_ops: u32) -> u64 {
        self.tile_bits(ct_ops)
    }

    /// The children with their perturbation bounds, out of the perturbation max unit.
    #[inline]
    pub fn bounded_bits(&self, ct_ops: u32, pmu_ops: u32) -> u64 {
        self.tile_bits(ct_ops) + pmu_ops as u64 * self.pert
    }

    /// A pixel leaf into the binary-depth unit: its live shells' coefficient sets.
    #[inline]
    pub fn leaf_bits(&self, sets: u32) -> u64 {
        self.tile_bits(sets)
    }

    /// A pixel into the root solver: its spans (primitive, entry and exit distance).
    #[inline]
    pub fn spans_bits(&self, spans: u32) -> u64 {
        HEADER_BITS + spans as u64 * (PRIMITIVE_ID_BITS + 2 * self.field)
    }

    /// A shaded pixel into the framebuffer.
    #[inline]
    pub fn pixel_bits(&self) -> u64 {
        HEADER_BITS + 8 * self.pixel_bytes
    }

    /// Bytes of one primitive record of `kind`.
    #[inline]
    pub fn record_bytes(&self, kind: Kind) -> u64 {
        bytes(record_words(kind) * self.field)
    }

    /// Beats of `bits`.
    #[inline]
    pub fn beats(&self, bits: u64) -> u32 {
        beats(bits, self.width)
    }

    /// The beats of a tile's item on each link of the loop: into the coefficient
    /// transformer, out of it, and out of the perturbation max unit.
    pub fn tile_beats(&self, w: &TileWork) -> [u32; 3] {
        [
            self.beats(self.tile_bits(w.quadrics)),
            self.beats(self.children_bits(w.ct_ops)),
            self.beats(self.bounded_bits(w.ct_ops, w.pmu_ops)),
        ]
    }

    /// The beats of a pixel's item into the binary-depth unit, the root solver and the
    /// framebuffer.
    pub fn pixel_beats(&self, w: &PixelWork) -> [u32; 3] {
        [
            self.beats(self.leaf_bits(w.quadrics)),
            self.beats(self.spans_bits(w.spans)),
            self.beats(self.pixel_bits()),
        ]
    }
}

/// The cycles one item holds an entry of a pipelined unit (coefficient transformer,
/// perturbation max unit, envelope tester) at least: from its first operation's issue to
/// its result (its last operation issues an interval before the port frees), and a
/// cycle at least.
#[inline]
pub fn pipelined_hold(t: &UnitTiming, ops: u32) -> u64 {
    (t.occupancy(ops) - t.interval.max(1) as u64 + t.latency as u64).max(1)
}

/// The cycles a binary-depth search chain of `steps` depth cells holds its context:
/// every cell waits for the last one's envelope test (`latency`), at the context's issue
/// slots.
#[inline]
pub fn depth_duration(t: &UnitTiming, steps: u32) -> u64 {
    steps.max(1) as u64 * t.slots().wait(t.latency)
}

/// The function units' latency on one field evaluation's path: the ray's calls of each
/// unit per evaluation times its latency, rounded up.
fn function_latency(r: &RayWork, rs: &RootSolverTiming) -> u32 {
    let e = r.evals_total() as u64;
    if e == 0 {
        return 0;
    }
    let sum: u64 = FunctionUnit::ALL
        .iter()
        .map(|&f| r.fu[f as usize] as u64 * rs.function_unit(f).latency as u64)
        .sum();
    sum.div_ceil(e) as u32
}

/// The cycles a ray holds its root-solver context, function units and memory aside: its
/// setup, each round of field evaluations (issued back to back on the kind's evaluator,
/// then waiting for the last one and its function units), each piece's bookkeeping, and
/// each conversion and halving (a dependent chain on the polynomial datapath), at the
/// context's issue slots. A pixel without spans takes one slot.
pub fn ray_duration(r: Option<&RayWork>, rs: &RootSolverTiming) -> u64 {
    let s = rs.unit().slots();
    let slot = s.slot;
    let Some(r) = r else {
        return slot;
    };
    let phi = function_latency(r, rs);
    let mut d = s.wait(rs.latency);
    for k in Kind::ALL {
        let e = r.evals[k as usize] as u64;
        let q = (r.rounds[k as usize] as u64).min(e);
        let st = rs.field.get(k);
        let iv = st.interval.max(1) as u64;
        d += (e - q) * iv * slot + q * ((iv - 1) * slot + s.wait(st.latency + phi));
    }
    let p = rs.polynomial;
    let piv = p.interval.max(1) as u64;
    d += r.pieces as u64 * piv * slot;
    d += (r.conversions + r.halvings) as u64 * ((piv - 1) * slot + s.wait(p.latency));
    d
}

/// The issue slots a ray takes in its lane (its lane work): one for its setup, each
/// evaluation's slots on its kind's evaluator, each polynomial step's.
pub fn ray_slots(r: Option<&RayWork>, rs: &RootSolverTiming) -> u64 {
    let Some(r) = r else {
        return 1;
    };
    let mut n = 1;
    for k in Kind::ALL {
        n += r.evals[k as usize] as u64 * rs.field.get(k).interval.max(1) as u64;
    }
    n + (r.pieces + r.conversions + r.halvings) as u64 * rs.polynomial.interval.max(1) as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dependent_steps_wait_for_their_latency_unless_interleaved() {
        let mut t = UnitTiming {
            latency: 3,
            interval: 1,
            lanes: 2,
            in_flight: 2,
        };
        // One context per lane: every step waits the whole latency.
        assert_eq!(depth_duration(&t, 10), 30);
        // Four contexts per lane: a context's slot comes every 4 cycles.
        t.in_flight = 8;
        assert_eq!(depth_duration(&t, 10), 40);
        // Ten times the latency with few contexts costs ten times the cycles.
        t.in_flight = 2;
        t.latency = 30;
        assert_eq!(depth_duration(&t, 10), 300);
    }

    #[test]
    fn a_ray_pays_each_part_of_its_work() {
        let rs = TimingConfig::default().units.root_solver;
        let base = RayWork {
            evals: [4, 0, 0, 0, 0],
            rounds: [2, 0, 0, 0, 0],
            pieces: 1,
            conversions: 1,
            halvings: 10,
            ..RayWork::default()
        };
        let d0 = ray_duration(Some(&base), &rs);
        let more = |f: &dyn Fn(&mut RayWork)| {
            let mut r = base;
            f(&mut r);
            ray_duration(Some(&r), &rs)
        };
        assert!(more(&|r| r.halvings += 1) > d0);
        assert!(more(&|r| r.rounds[0] += 1) > d0);
        assert!(more(&|r| r.fu[FunctionUnit::Atan2 as usize] += 8) > d0);
        // A triangle evaluation costs more than a point's.
        let tri = more(&|r| {
            r.evals = [0, 0, 0, 4, 0];
            r.rounds = [0, 0, 0, 2, 0];
        });
        assert!(tri > d0);
        assert!(ray_slots(Some(&base), &rs) <= d0 / rs.unit().slots().slot);
    }
}
