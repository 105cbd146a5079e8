//! Throughput figures from a run: cycles, fps at the clock, pixels per cycle, the
//! bottleneck and the efficiency, per-unit and per-FIFO counters.

use super::config::TimingConfig;
use super::sim::Run;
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
    /// `busy / cycles`.
    pub utilization: f64,
}

/// One FIFO's figures in `report.json`.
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
    /// The unit that was busy the most cycles.
    pub bottleneck: String,
    /// `max over units of (ops / lanes · interval) / cycles`: 1 when the bottleneck unit
    /// never waits.
    pub efficiency: f64,
    /// Traversal contexts (tiles in flight), from the configuration.
    pub contexts: u32,
    /// Per unit, by its name (`coefficient_transformer`, ...).
    pub units: BTreeMap<String, UnitReport>,
    /// Per FIFO link, by its name (`ct_to_et`, ...).
    pub fifos: BTreeMap<String, FifoReport>,
    /// Simulated cycles per second of host (wall) time (filled by the caller).
    pub sim_cycles_per_s: f64,
    /// Simulated cycles per second of the timing model's thread CPU time (filled by the
    /// caller; 0 where the platform does not tell it, see [`super::thread_cpu`]).
    pub sim_cycles_per_cpu_s: f64,
}

impl TimingReport {
    /// Summarise `run` of a `pixels`-pixel frame.
    pub fn new(run: &Run, cfg: &TimingConfig, pixels: u64) -> Self {
        let cycles = run.cycles.max(1);
        let mut units = BTreeMap::new();
        let mut bottleneck = ("", 0u64);
        let mut bound = 0.0f64;
        for (unit, t, c) in &run.units {
            let name = unit.name();
            if c.busy > bottleneck.1 || bottleneck.0.is_empty() {
                bottleneck = (name, c.busy);
            }
            let lower = c.ops as f64 / t.lanes.max(1) as f64 * t.interval.max(1) as f64;
            bound = bound.max(lower);
            units.insert(
                name.to_string(),
                UnitReport {
                    items: c.items,
                    ops: c.ops,
                    busy: c.busy,
                    stalled: c.stalled,
                    starved: c.starved,
                    lanes: t.lanes,
                    latency: t.latency,
                    interval: t.interval,
                    utilization: c.busy as f64 / cycles as f64,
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
                    },
                )
            })
            .collect();
        Self {
            cycles: run.cycles,
            clock_mhz: cfg.clock_mhz,
            fps: cfg.clock_mhz * 1e6 / cycles as f64,
            pixels_per_cycle: pixels as f64 / cycles as f64,
            bottleneck: bottleneck.0.to_string(),
            efficiency: bound / cycles as f64,
            contexts: cfg.contexts,
            units,
            fifos,
            sim_cycles_per_s: 0.0,
            sim_cycles_per_cpu_s: 0.0,
        }
    }
}
