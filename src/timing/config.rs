//! Timing parameters from `hw_model/*.toml`: per unit latency, initiation interval and
//! lanes; per link FIFO depth; traversal contexts; clock.

use crate::pipeline::{LinkId, UnitId};
use serde::{Deserialize, Serialize};

/// One unit's timing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnitTiming {
    /// Cycles from issuing an item's last operation to its result.
    pub latency: u32,
    /// Cycles between operations a lane accepts (1 = fully pipelined).
    pub interval: u32,
    /// Operations issued in parallel.
    pub lanes: u32,
}

impl UnitTiming {
    /// Cycles an item of `ops` operations occupies the unit's issue port.
    #[inline]
    pub fn occupancy(&self, ops: u32) -> u64 {
        let lanes = self.lanes.max(1) as u64;
        (ops.max(1) as u64).div_ceil(lanes) * self.interval.max(1) as u64
    }
}

/// The five units' timing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UnitsTiming {
    pub coefficient_transformer: UnitTiming,
    pub perturbation_max: UnitTiming,
    pub envelope_tester: UnitTiming,
    pub binary_depth: UnitTiming,
    pub root_solver: UnitTiming,
}

impl UnitsTiming {
    /// The timing of unit `u`.
    pub fn get(&self, u: UnitId) -> UnitTiming {
        match u {
            UnitId::CoefficientTransformer => self.coefficient_transformer,
            UnitId::PerturbationMax => self.perturbation_max,
            UnitId::EnvelopeTester => self.envelope_tester,
            UnitId::BinaryDepth => self.binary_depth,
            UnitId::RootSolver => self.root_solver,
        }
    }
}

/// FIFO depths of the links between units.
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

    /// Every link at the same depth.
    pub fn uniform(d: u32) -> Self {
        Self {
            ctx_to_ct: d,
            ct_to_pmu: d,
            pmu_to_et: d,
            et_to_bdu: d,
            bdu_to_rs: d,
            rs_to_fb: d,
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
    pub units: UnitsTiming,
    pub fifos: FifoDepths,
}

impl Default for TimingConfig {
    fn default() -> Self {
        let u = |latency, lanes| UnitTiming {
            latency,
            interval: 1,
            lanes,
        };
        Self {
            clock_mhz: 500.0,
            contexts: 8,
            units: UnitsTiming {
                coefficient_transformer: u(2, 4),
                perturbation_max: u(4, 1),
                envelope_tester: u(2, 2),
                binary_depth: u(3, 1),
                root_solver: u(40, 4),
            },
            fifos: FifoDepths::uniform(4),
        }
    }
}
