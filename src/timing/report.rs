//! Throughput figures from a run: cycles, fps at the clock, pixels per cycle, the
//! bottleneck and the efficiency, per-unit and per-FIFO counters.

use super::config::TimingConfig;
use super::sim::Run;
use std::collections::BTreeMap;

/// One unit's figures in `report.json`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct UnitReport {
    pub items: u64,
    pub ops: u64,
    pub busy: u64,
    pub stalled: u64,
    pub starved: u64,
    pub lanes: u32,
    pub latency: u32,
    pub interval: u32,
    /// `busy / cycles`.
    pub utilization: f64,
}

/// One FIFO's figures in `report.json`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct FifoReport {
    pub depth: u32,
    pub max_occupancy: u32,
    pub mean_occupancy: f64,
    pub full_cycles: u64,
}

/// The timing model's summary of one frame.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct TimingReport {
    pub cycles: u64,
    pub clock_mhz: f64,
    pub fps: f64,
    pub pixels_per_cycle: f64,
    /// The unit that was busy the most cycles.
    pub bottleneck: String,
    /// `max over units of (ops / lanes · interval) / cycles`: 1 when the bottleneck unit
    /// never waits.
    pub efficiency: f64,
    pub contexts: u32,
    pub units: BTreeMap<String, UnitReport>,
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
