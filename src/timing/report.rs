//! Throughput figures from a run: cycles, fps at the clock, pixels per cycle, the
//! analytic bounds beside them and the bottleneck they name, the efficiency split by
//! limit, per-unit counters with stall attribution, per-FIFO occupancy histograms, the
//! contexts' and stacks' occupancy, memory traffic and the function units' calls.

use super::bounds::Bounds;
use super::config::TimingConfig;
use super::sim::{LoopStats, Run, Traffic};
use crate::pipeline::{FunctionUnit, WorkTree};
use std::collections::BTreeMap;

/// One unit's figures in `report.json`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct UnitReport {
    /// Items the unit accepted (tiles, depth cells, rays; see `timing::sim::UnitCounters`).
    pub items: u64,
    /// Operations issued, in the unit's own work measure (quadric transforms, bounds, tests, depth cells, field evaluations).
    pub ops: u64,
    /// Cycles the unit issued operations.
    pub busy: u64,
    /// Cycles the unit could not issue because a finished item could not leave (its output FIFO was full).
    pub stalled: u64,
    /// Cycles the unit could not issue for want of input.
    pub starved: u64,
    /// Parallel lanes, from the configuration.
    pub lanes: u32,
    /// Cycles from an operation's issue to its result, from the configuration.
    pub latency: u32,
    /// Initiation interval: cycles between issues on one lane, from the configuration.
    pub interval: u32,
    /// Items the unit holds at once (`units.<unit>.in_flight`).
    pub in_flight: u32,
    /// `busy / cycles`.
    pub utilization: f64,
    /// Most finished items waiting inside the unit for its output at once.
    pub held_max: u64,
    /// Who held this unit up, in cycles: its full output FIFO (by link name; the unit
    /// stalled), and item-cycles its items waited for each busy function unit
    /// (`root_solver.<unit>`) and for memory (`memory`).
    pub blocked_by: BTreeMap<String, u64>,
}

/// One FIFO's figures in `report.json` (occupancies in beats).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FifoReport {
    /// Capacity in items, from the configuration's `[fifos]`.
    pub depth: u32,
    /// The most items it held at once.
    pub max_occupancy: u32,
    /// Items held, averaged over the frame's cycles.
    pub mean_occupancy: f64,
    /// Cycles it was full (its producer could not push).
    pub full_cycles: u64,
    /// Items and beats that passed through.
    pub pushes: u64,
    /// Beats that passed through.
    pub beats: u64,
    /// Cycles that ended with each occupancy (index: beats held).
    pub histogram: Vec<u64>,
    /// The smallest depth at which the frame takes at most 1 % more cycles, the other
    /// FIFOs as configured (filled by `simulate`, which re-runs the timing model;
    /// `None` when not measured).
    pub depth_for_1pct: Option<u32>,
}

/// The memory channel's figures in `report.json`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MemoryReport {
    /// `memory.bytes_per_cycle`.
    pub bytes_per_cycle: f64,
    /// `memory.latency`.
    pub latency: u32,
    /// Bytes and requests by who moved them ([`Traffic::name`]).
    pub bytes: BTreeMap<String, u64>,
    /// Requests by who made them.
    pub requests: BTreeMap<String, u64>,
    /// All bytes moved.
    pub total_bytes: u64,
    /// `total_bytes / bytes_per_cycle / cycles`.
    pub utilization: f64,
    /// Cycles the framebuffer had a pixel to write but the channel was busy.
    pub framebuffer_wait: u64,
}

/// A function unit's figures in `report.json`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FunctionUnitReport {
    /// Calls booked by the root solver's rays.
    pub calls: u64,
    /// Its configured latency, interval and lanes.
    pub latency: u32,
    /// See `latency`.
    pub interval: u32,
    /// See `latency`.
    pub lanes: u32,
    /// `calls · interval / lanes / cycles`.
    pub utilization: f64,
}

/// The timing model's summary of one frame.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TimingReport {
    /// Cycles for the frame.
    pub cycles: u64,
    /// The configuration's clock, MHz.
    pub clock_mhz: f64,
    /// Frames per second at that clock: `clock_mhz · 1e6 / cycles`.
    pub fps: f64,
    /// Pixels of the image per cycle of the frame.
    pub pixels_per_cycle: f64,
    /// The limit with the largest bound ([`Bounds::largest_name`]): a unit, a root-solver
    /// function unit, `"context_loop"` or `"memory"`.
    pub bottleneck: String,
    /// The busiest unit's work over the cycles ([`super::bounds::Efficiency::work`]): 1
    /// when it never waits.
    pub efficiency: f64,
    /// Traversal contexts (tiles in flight), from the configuration.
    pub contexts: u32,
    /// Per unit, by its name (`coefficient_transformer`, ...).
    pub units: BTreeMap<String, UnitReport>,
    /// Per FIFO link, by its name (`ct_to_et`, ...).
    pub fifos: BTreeMap<String, FifoReport>,
    /// The analytic bounds, the efficiency split by limit.
    pub bounds: Bounds,
    /// Contexts busy and stack entries per cycle, spills and refills.
    pub context_stats: LoopStats,
    /// The memory channel: traffic by source, utilization and framebuffer wait.
    pub memory: MemoryReport,
    /// Per root-solver function unit, by name (`recip`, `sqrt`, `atan2`): calls,
    /// latency, interval, lanes and utilization.
    pub function_units: BTreeMap<String, FunctionUnitReport>,
    /// Shaded and background pixels written.
    pub pixels_written: u64,
    /// Background pixels written.
    pub background_written: u64,
    /// Simulated cycles per second of host (wall) time (filled by the caller).
    pub sim_cycles_per_s: f64,
    /// Simulated cycles per second of the timing model's thread CPU time (filled by the
    /// caller; 0 where the platform does not tell it, see [`super::thread_cpu`]).
    pub sim_cycles_per_cpu_s: f64,
}

impl TimingReport {
    /// Summarise `run` of `tree`'s work under `cfg` (`pmu`: the perturbation max unit
    /// exists).
    pub fn new(run: &Run, cfg: &TimingConfig, tree: &WorkTree, pmu: bool) -> Self {
        let pixels = tree.width as u64 * tree.height as u64;
        let cycles = run.cycles.max(1);
        let bounds = Bounds::new(tree, cfg, pmu, run);
        let link_of: BTreeMap<_, _> = run
            .fifos
            .iter()
            .enumerate()
            .map(|(i, (n, _))| (i, n.to_string()))
            .collect();
        let mut units = BTreeMap::new();
        for (i, (unit, t, c)) in run.units.iter().enumerate() {
            let mut blocked_by = BTreeMap::new();
            // The units in pipeline order write the links after the first in order.
            if let Some(out) = link_of.get(&(i + 1)) {
                blocked_by.insert(out.clone(), c.stalled);
            }
            for f in FunctionUnit::ALL {
                let w = c.waits[f as usize];
                if w > 0 {
                    blocked_by.insert(format!("root_solver.{}", f.name()), w);
                }
            }
            if c.waits[3] > 0 {
                blocked_by.insert("memory".to_string(), c.waits[3]);
            }
            units.insert(
                unit.name().to_string(),
                UnitReport {
                    items: c.items,
                    ops: c.ops,
                    busy: c.busy,
                    stalled: c.stalled,
                    starved: c.starved,
                    lanes: t.lanes,
                    latency: t.latency,
                    interval: t.interval,
                    in_flight: t.in_flight(),
                    utilization: c.busy as f64 / cycles as f64,
                    held_max: c.held_max,
                    blocked_by,
                },
            );
        }
        let fifos = run
            .fifos
            .iter()
            .map(|(name, s)| {
                (
                    name.to_string(),
                    FifoReport {
                        depth: s.depth,
                        max_occupancy: s.max_occupancy,
                        mean_occupancy: s.occupancy_sum as f64 / cycles as f64,
                        full_cycles: s.full_cycles,
                        pushes: s.pushes,
                        beats: s.beats,
                        histogram: s.histogram.clone(),
                        depth_for_1pct: None,
                    },
                )
            })
            .collect();
        let m = &run.memory;
        let by = |v: &[u64; 6]| -> BTreeMap<String, u64> {
            Traffic::ALL
                .iter()
                .map(|t| (t.name().to_string(), v[*t as usize]))
                .collect()
        };
        let memory = MemoryReport {
            bytes_per_cycle: cfg.memory.bytes_per_cycle,
            latency: cfg.memory.latency,
            bytes: by(&m.bytes),
            requests: by(&m.requests),
            total_bytes: m.total(),
            utilization: m.total() as f64 / cfg.memory.bytes_per_cycle / cycles as f64,
            framebuffer_wait: m.framebuffer_wait,
        };
        let function_units = run
            .function_units
            .iter()
            .map(|(f, t, calls)| {
                (
                    f.name().to_string(),
                    FunctionUnitReport {
                        calls: *calls,
                        latency: t.latency,
                        interval: t.interval,
                        lanes: t.lanes,
                        utilization: (*calls * t.interval.max(1) as u64) as f64
                            / t.lanes.max(1) as f64
                            / cycles as f64,
                    },
                )
            })
            .collect();
        Self {
            cycles: run.cycles,
            clock_mhz: cfg.clock_mhz,
            fps: cfg.clock_mhz * 1e6 / cycles as f64,
            pixels_per_cycle: pixels as f64 / cycles as f64,
            bottleneck: bounds.largest_name.clone(),
            efficiency: bounds.efficiency.work,
            contexts: cfg.contexts,
            units,
            fifos,
            bounds,
            context_stats: run.contexts.clone(),
            memory,
            function_units,
            pixels_written: run.pixels_written,
            background_written: run.background_written,
            sim_cycles_per_s: 0.0,
            sim_cycles_per_cpu_s: 0.0,
        }
    }
}
