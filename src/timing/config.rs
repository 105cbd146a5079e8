//! Timing parameters from `hw_model/*.toml`: per unit latency, initiation interval, lanes
//! and items in flight; the root solver's steps, field evaluators and shared function
//! units; per link FIFO depth and the FIFO width; traversal contexts and their stacks;
//! the pipeline discipline; memory; clock (docs/hardware-config.md).

use crate::field::Kind;
use crate::pipeline::{FunctionUnit, LinkId, UnitId};
use serde::{Deserialize, Serialize};

/// One unit's timing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnitTiming {
    /// Cycles from issuing an operation to its result (a dependent step waits for it).
    pub latency: u32,
    /// Cycles between operations a lane accepts (1 = fully pipelined).
    pub interval: u32,
    /// Operations issued in parallel.
    pub lanes: u32,
    /// Items the unit holds at once (issued and not yet left), which is what hides its
    /// latency: omitted, the unit's default ([`UnitId`]'s [`default_in_flight`]).
    #[serde(default)]
    pub in_flight: u32,
}

/// The documented default of `units.<unit>.in_flight`: what a straightforward design
/// of each unit holds (docs/hardware.md §Timing model).
pub const fn default_in_flight(u: UnitId) -> u32 {
    match u {
        UnitId::CoefficientTransformer | UnitId::EnvelopeTester => 4,
        UnitId::PerturbationMax => 6,
        UnitId::BinaryDepth => 8,
        UnitId::RootSolver => 32,
    }
}

impl UnitTiming {
    /// Cycles an item of `ops` independent operations occupies the unit's issue port.
    #[inline]
    pub fn occupancy(&self, ops: u32) -> u64 {
        let lanes = self.lanes.max(1) as u64;
        (ops.max(1) as u64).div_ceil(lanes) * self.interval.max(1) as u64
    }

    /// Items in flight, at least one.
    #[inline]
    pub fn in_flight(&self) -> u32 {
        self.in_flight.max(1)
    }

    /// The issue slots of a unit whose items are chains of dependent steps (the
    /// binary-depth unit, the root solver): each of its `in_flight` contexts is bound to
    /// a lane, which serves its contexts in a fixed round robin, so a context may issue
    /// once every `slot` cycles ([`Slots`]).
    pub fn slots(&self) -> Slots {
        let f = self.in_flight();
        let lanes = self.lanes.clamp(1, f);
        Slots {
            slot: (f.div_ceil(lanes) * self.interval.max(1)) as u64,
        }
    }
}

/// The issue slots of one context of a unit with dependent steps (see
/// [`UnitTiming::slots`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Slots {
    /// Cycles between a context's issue slots: `ceil(in_flight / lanes) · interval`.
    pub slot: u64,
}

impl Slots {
    /// Cycles from a step's slot to the first slot at which a step depending on its
    /// result (`latency` cycles later) can issue: at least one slot.
    #[inline]
    pub fn wait(&self, latency: u32) -> u64 {
        (latency as u64).max(1).div_ceil(self.slot) * self.slot
    }
}

/// The issue cost and latency of one kind of step of the root solver (a field
/// evaluation of one primitive kind, or a polynomial step).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepTiming {
    /// Cycles from the step's issue to its result (function units not included).
    pub latency: u32,
    /// Issue slots one step occupies in its lane.
    pub interval: u32,
}

impl StepTiming {
    const fn new(latency: u32, interval: u32) -> Self {
        Self { latency, interval }
    }
}

/// The field evaluator of each primitive kind (one per kind in every root-solver lane).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FieldTiming {
    /// A point skeleton's evaluator.
    pub point: StepTiming,
    /// A segment's.
    pub segment: StepTiming,
    /// An arc's (two `atan2` terms).
    pub arc: StepTiming,
    /// A triangle's (three edges).
    pub triangle: StepTiming,
    /// A plane's.
    pub plane: StepTiming,
}

impl Default for FieldTiming {
    /// Latencies from the closed forms' multiply depth (a product in 3 cycles, docs/
    /// hardware.md §Timing model); a triangle's three edges and an arc's two `atan2`
    /// terms share one evaluator, so they take more issue slots.
    fn default() -> Self {
        Self {
            point: StepTiming::new(12, 1),
            segment: StepTiming::new(24, 1),
            arc: StepTiming::new(30, 2),
            triangle: StepTiming::new(30, 3),
            plane: StepTiming::new(12, 1),
        }
    }
}

impl FieldTiming {
    /// The evaluator of `kind`.
    pub fn get(&self, kind: Kind) -> StepTiming {
        match kind {
            Kind::Point => self.point,
            Kind::Segment => self.segment,
            Kind::Arc => self.arc,
            Kind::Triangle => self.triangle,
            Kind::Plane => self.plane,
        }
    }
}

/// A function unit shared by the root solver's lanes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SharedTiming {
    /// Cycles from a call to its result.
    pub latency: u32,
    /// Cycles between calls one of its lanes accepts.
    pub interval: u32,
    /// Calls accepted in parallel.
    pub lanes: u32,
}

fn recip_default() -> SharedTiming {
    SharedTiming {
        latency: 8,
        interval: 1,
        lanes: 4,
    }
}

fn sqrt_default() -> SharedTiming {
    SharedTiming {
        latency: 10,
        interval: 1,
        lanes: 2,
    }
}

fn atan2_default() -> SharedTiming {
    SharedTiming {
        latency: 40,
        interval: 1,
        lanes: 2,
    }
}

fn polynomial_default() -> StepTiming {
    StepTiming::new(3, 1)
}

/// The root solver: its lanes (ray engines), the rays in flight, the field evaluators,
/// the polynomial datapath and the function units its lanes share.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RootSolverTiming {
    /// Cycles of a ray's setup (sorting its interval ends into pieces) and of handing on
    /// its result, once per ray.
    pub latency: u32,
    /// Cycles between issue slots of one lane.
    pub interval: u32,
    /// Lanes: ray engines, each with its own field evaluators and polynomial datapath.
    pub lanes: u32,
    /// Rays in flight over all lanes (omitted: [`default_in_flight`]).
    #[serde(default)]
    pub in_flight: u32,
    /// Per primitive kind, one field evaluation (value and `df/dt`).
    #[serde(default)]
    pub field: FieldTiming,
    /// The polynomial datapath: a piece's bookkeeping, a Hermite-to-Bernstein
    /// conversion, a de Casteljau halving.
    #[serde(default = "polynomial_default")]
    pub polynomial: StepTiming,
    /// The reciprocal unit (and division).
    #[serde(default = "recip_default")]
    pub recip: SharedTiming,
    /// The (reciprocal) square root unit.
    #[serde(default = "sqrt_default")]
    pub sqrt: SharedTiming,
    /// The CORDIC `atan2` unit.
    #[serde(default = "atan2_default")]
    pub atan2: SharedTiming,
}

impl RootSolverTiming {
    /// The lanes' own timing, as every unit has it.
    pub fn unit(&self) -> UnitTiming {
        UnitTiming {
            latency: self.latency,
            interval: self.interval,
            lanes: self.lanes,
            in_flight: self.in_flight,
        }
    }

    /// Function unit `f`.
    pub fn function_unit(&self, f: FunctionUnit) -> SharedTiming {
        match f {
            FunctionUnit::Recip => self.recip,
            FunctionUnit::Sqrt => self.sqrt,
            FunctionUnit::Atan2 => self.atan2,
        }
    }
}

/// The five units' timing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnitsTiming {
    /// `[units.coefficient_transformer]`.
    pub coefficient_transformer: UnitTiming,
    /// `[units.perturbation_max]`.
    pub perturbation_max: UnitTiming,
    /// `[units.envelope_tester]`.
    pub envelope_tester: UnitTiming,
    /// `[units.binary_depth]`.
    pub binary_depth: UnitTiming,
    /// `[units.root_solver]`, with its steps and function units.
    pub root_solver: RootSolverTiming,
}

impl UnitsTiming {
    /// The timing of unit `u`.
    pub fn get(&self, u: UnitId) -> UnitTiming {
        match u {
            UnitId::CoefficientTransformer => self.coefficient_transformer,
            UnitId::PerturbationMax => self.perturbation_max,
            UnitId::EnvelopeTester => self.envelope_tester,
            UnitId::BinaryDepth => self.binary_depth,
            UnitId::RootSolver => self.root_solver.unit(),
        }
    }

    /// Every omitted `in_flight` (0) set to its unit's [`default_in_flight`].
    pub fn resolve_defaults(&mut self) {
        for (u, f) in [
            (
                UnitId::CoefficientTransformer,
                &mut self.coefficient_transformer.in_flight,
            ),
            (
                UnitId::PerturbationMax,
                &mut self.perturbation_max.in_flight,
            ),
            (UnitId::EnvelopeTester, &mut self.envelope_tester.in_flight),
            (UnitId::BinaryDepth, &mut self.binary_depth.in_flight),
            (UnitId::RootSolver, &mut self.root_solver.in_flight),
        ] {
            if *f == 0 {
                *f = default_in_flight(u);
            }
        }
    }
}

fn default_width() -> u32 {
    512
}

/// FIFO depths of the links between units, in beats of `width` bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FifoDepths {
    /// Traversal contexts → coefficient transformer.
    pub ctx_to_ct: u32,
    /// Coefficient transformer → perturbation max unit (or envelope tester without one).
    pub ct_to_pmu: u32,
    /// Perturbation max unit → envelope tester.
    pub pmu_to_et: u32,
    /// Envelope tester → binary-depth unit (pixel leaves).
    pub et_to_bdu: u32,
    /// Binary-depth unit → root solver.
    pub bdu_to_rs: u32,
    /// Root solver → framebuffer.
    pub rs_to_fb: u32,
    /// Bits of one beat: an item of `b` bits is `ceil(b / width)` entries of its FIFO
    /// and crosses the link in as many cycles (omitted: 512).
    #[serde(default = "default_width")]
    pub width: u32,
}

impl FifoDepths {
    /// The depth of link `l`.
    pub fn get(&self, l: LinkId) -> u32 {
        match l {
            LinkId::CtxToCt => self.ctx_to_ct,
            LinkId::CtToPmu => self.ct_to_pmu,
            LinkId::PmuToEt => self.pmu_to_et,
            LinkId::EtToBdu => self.et_to_bdu,
            LinkId::BduToRs => self.bdu_to_rs,
            LinkId::RsToFb => self.rs_to_fb,
        }
    }

    /// The depth of link `l`, to change it.
    pub fn get_mut(&mut self, l: LinkId) -> &mut u32 {
        match l {
            LinkId::CtxToCt => &mut self.ctx_to_ct,
            LinkId::CtToPmu => &mut self.ct_to_pmu,
            LinkId::PmuToEt => &mut self.pmu_to_et,
            LinkId::EtToBdu => &mut self.et_to_bdu,
            LinkId::BduToRs => &mut self.bdu_to_rs,
            LinkId::RsToFb => &mut self.rs_to_fb,
        }
    }

    /// Every link at the same depth, of the default width.
    pub fn uniform(d: u32) -> Self {
        Self {
            ctx_to_ct: d,
            ct_to_pmu: d,
            pmu_to_et: d,
            et_to_bdu: d,
            bdu_to_rs: d,
            rs_to_fb: d,
            width: default_width(),
        }
    }
}

/// What a unit does while a finished item cannot leave (its output FIFO is full).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Discipline {
    /// The whole unit holds (one enable for every stage, as a pipeline without skid
    /// buffers has): nothing issues and every item in it waits as many cycles.
    #[default]
    Stall,
    /// The unit keeps issuing while it has room for items, which wait inside it for the
    /// output (a buffer per stage, or an output buffer of `in_flight` entries).
    Elastic,
}

/// The memory behind the chip: one channel shared by every requester, first come first
/// served, and the on-chip buffers that keep traffic off it (docs/hardware.md
/// §Memory).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MemoryConfig {
    /// Bytes the channel moves per cycle.
    pub bytes_per_cycle: f64,
    /// Cycles from a read's last byte on the channel to its data at the requester.
    pub latency: u32,
    /// On-chip bytes for the coefficient sets of the tiles on the traversal stacks
    /// (shared by every context); a tile that does not fit spills to memory.
    pub coefficient_buffer: u64,
    /// On-chip bytes for primitive records; the records that do not fit are read from
    /// memory at every field evaluation of their primitive.
    pub primitive_buffer: u64,
    /// Bytes the framebuffer writes per pixel (colour and depth).
    pub pixel_bytes: u32,
}

impl Default for MemoryConfig {
    fn default() -> Self {
        Self {
            bytes_per_cycle: 32.0,
            latency: 100,
            coefficient_buffer: 64 * 1024,
            primitive_buffer: 16 * 1024,
            pixel_bytes: 8,
        }
    }
}

/// Everything the timing model needs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TimingConfig {
    /// Clock for frames per second.
    pub clock_mhz: f64,
    /// Tiles in flight in the CT → PMU → ET loop, each with its own depth-first stack.
    pub contexts: u32,
    /// Entries of one context's on-chip stack.
    pub stack_depth: u32,
    /// What a unit does while its output is blocked.
    pub discipline: Discipline,
    /// Per unit timing.
    pub units: UnitsTiming,
    /// Per link FIFO depth, and the beat width.
    pub fifos: FifoDepths,
    /// The memory channel and on-chip buffers.
    pub memory: MemoryConfig,
    /// Bits of a shell coefficient (the coefficient datapath's word).
    pub coef_bits: u32,
    /// Bits of a perturbation bound.
    pub pert_bits: u32,
    /// Bits of a field-datapath word (distances along the ray, primitive records).
    pub field_bits: u32,
}

impl Default for TimingConfig {
    fn default() -> Self {
        let u = |latency, lanes, in_flight| UnitTiming {
            latency,
            interval: 1,
            lanes,
            in_flight,
        };
        Self {
            clock_mhz: 500.0,
            contexts: 8,
            stack_depth: 32,
            discipline: Discipline::Stall,
            units: UnitsTiming {
                coefficient_transformer: u(2, 4, 4),
                perturbation_max: u(4, 1, 6),
                envelope_tester: u(2, 2, 4),
                binary_depth: u(3, 1, 8),
                root_solver: RootSolverTiming {
                    latency: 8,
                    interval: 1,
                    lanes: 4,
                    in_flight: 32,
                    field: FieldTiming::default(),
                    polynomial: polynomial_default(),
                    recip: recip_default(),
                    sqrt: sqrt_default(),
                    atan2: atan2_default(),
                },
            },
            fifos: FifoDepths::uniform(4),
            memory: MemoryConfig::default(),
            coef_bits: 48,
            pert_bits: 48,
            field_bits: 64,
        }
    }
}
