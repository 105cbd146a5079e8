//! The analytic bounds printed beside the simulation (docs/simulate.md §Bounds): lower
//! bounds on the frame's cycles from the recorded work alone (and, for memory, the
//! run's traffic), each one limit taken by itself. The simulation is never below any of
//! them; where one limit dominates it is close to the largest.

use super::charge::{self, Payload};
use super::config::TimingConfig;
use super::sim::Run;
use crate::pipeline::{CHILDREN, FunctionUnit, UnitId, WorkTree, child_position};
use serde::Serialize;
use std::collections::BTreeMap;

/// One unit's bounds, in cycles.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct UnitBound {
    /// `Σ ops · interval / lanes`: the work spread over every lane.
    pub work: f64,
    /// `Σ ⌈ops / lanes⌉ · interval` per item (a pipelined unit's item does not share its
    /// issue cycles); for a unit of dependent chains, `⌈Σ issue slots / lanes⌉`.
    pub issue: u64,
    /// A unit of dependent chains: `Σ chain duration / in_flight`, and the longest chain
    /// (0 for the pipelined units).
    pub dependency: u64,
}

/// Every bound of one frame.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct Bounds {
    /// Per unit that exists, by name.
    pub units: BTreeMap<String, UnitBound>,
    /// Per function unit of the root solver: `calls · interval / lanes`.
    pub function_units: BTreeMap<String, u64>,
    /// The CT → PMU → ET loop: every tile's round trip (its beats on the three links and
    /// its hold in each unit) summed, over the contexts.
    pub context_loop: u64,
    /// All memory traffic over the channel's bytes per cycle.
    pub memory: u64,
    /// The largest bound and its name (a unit, `root_solver.<function unit>`,
    /// `"context_loop"` or `"memory"`).
    pub largest: u64,
    /// The name of the largest bound.
    pub largest_name: String,
    /// `cycles` split into what each kind of limit explains (fractions summing to 1):
    /// the lanes' work, lane fragmentation (`issue − work`), dependency (the chains, the
    /// context loop and the function units above that), memory above that, and the rest
    /// (pipeline loss: the limits meeting each other, fill and drain).
    pub efficiency: Efficiency,
}

/// The frame's cycles split by limit ([`Bounds::efficiency`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Efficiency {
    /// Largest `work` bound over the cycles: 1 when the busiest unit never waits.
    pub work: f64,
    /// Lost to items that do not fill every lane.
    pub lane_fragmentation: f64,
    /// Lost to dependent steps, the context loop's round trip and function units.
    pub dependency: f64,
    /// Lost to the memory channel.
    pub memory: f64,
    /// The rest: limits that meet, pipeline fill and drain, blocked outputs.
    pub pipeline: f64,
}

impl Bounds {
    /// The bounds of `tree`'s work under `cfg` (`pmu`: the perturbation max unit
    /// exists), with the memory traffic of `run`.
    pub fn new(tree: &WorkTree, cfg: &TimingConfig, pmu: bool, run: &Run) -> Self {
        let pay = Payload::new(cfg);
        let u = &cfg.units;
        // Pipelined units: (Σ ops, Σ ⌈ops / lanes⌉ · II) of CT, PMU, ET.
        let mut tile_ops = [(0u64, 0u64); 3];
        let mut round_trips = 0u64;
        let pipelined = [
            u.coefficient_transformer,
            u.perturbation_max,
            u.envelope_tester,
        ];
        let (tiles, pixels) = visited(tree);
        for &(level, x, y) in &tiles {
            let w = tree.tile(level, x, y);
            let ops = [w.ct_ops, w.pmu_ops, w.et_ops];
            for k in 0..3 {
                if k == 1 && !pmu {
                    continue;
                }
                tile_ops[k].0 += ops[k] as u64;
                tile_ops[k].1 += pipelined[k].occupancy(ops[k]);
            }
            let b = pay.tile_beats(w);
            let mut rt = b[0] as u64 + charge::pipelined_hold(&pipelined[0], ops[0]);
            rt += b[1] as u64 + charge::pipelined_hold(&pipelined[2], ops[2]);
            if pmu {
                rt += b[2] as u64 + charge::pipelined_hold(&pipelined[1], ops[1]);
            }
            round_trips += rt;
        }
        let mut units = BTreeMap::new();
        for (k, id) in [
            UnitId::CoefficientTransformer,
            UnitId::PerturbationMax,
            UnitId::EnvelopeTester,
        ]
        .into_iter()
        .enumerate()
        {
            if k == 1 && !pmu {
                continue;
            }
            let t = pipelined[k];
            units.insert(
                id.name().to_string(),
                UnitBound {
                    work: tile_ops[k].0 as f64 * t.interval.max(1) as f64 / t.lanes.max(1) as f64,
                    issue: tile_ops[k].1,
                    dependency: 0,
                },
            );
        }
        // Chained units: the binary-depth unit's cells, the root solver's rays.
        let (bdu, rs) = (u.binary_depth, u.root_solver);
        let (mut cells, mut depth_sum, mut depth_max) = (0u64, 0u64, 0u64);
        let (mut slots, mut ray_sum, mut ray_max) = (0u64, 0u64, 0u64);
        let mut calls = [0u64; 3];
        for &(x, y) in &pixels {
            let p = tree.pixel(x, y);
            cells += p.bdu_ops as u64;
            let d = charge::depth_duration(&bdu, p.bdu_ops);
            depth_sum += d;
            depth_max = depth_max.max(d);
            let ray = tree.ray(p);
            slots += charge::ray_slots(ray, &rs);
            let d = charge::ray_duration(ray, &rs);
            ray_sum += d;
            ray_max = ray_max.max(d);
            if let Some(r) = ray {
                for (n, &f) in calls.iter_mut().zip(&r.fu) {
                    *n += f as u64;
                }
            }
        }
        let per = |t: &super::config::UnitTiming, n: u64| UnitBound {
            work: n as f64 * t.interval.max(1) as f64 / t.lanes.max(1) as f64,
            issue: (n * t.interval.max(1) as u64).div_ceil(t.lanes.max(1) as u64),
            dependency: 0,
        };
        let mut b = per(&bdu, cells);
        b.dependency = (depth_sum.div_ceil(bdu.in_flight() as u64)).max(depth_max);
        units.insert(UnitId::BinaryDepth.name().to_string(), b);
        let rt = rs.unit();
        let mut b = per(&rt, slots);
        b.dependency = (ray_sum.div_ceil(rt.in_flight() as u64)).max(ray_max);
        units.insert(UnitId::RootSolver.name().to_string(), b);
        let function_units: BTreeMap<String, u64> = FunctionUnit::ALL
            .iter()
            .map(|&f| {
                let t = rs.function_unit(f);
                let n = calls[f as usize] * t.interval.max(1) as u64;
                (
                    format!("root_solver.{}", f.name()),
                    n.div_ceil(t.lanes.max(1) as u64),
                )
            })
            .collect();
        let context_loop = round_trips.div_ceil(cfg.contexts.max(1) as u64);
        let memory = (run.memory.total() as f64 / cfg.memory.bytes_per_cycle).ceil() as u64;
        // The largest, and the cycles split by kind of limit.
        let mut largest = (0u64, String::new());
        let mut take = |v: u64, name: &str| {
            if v > largest.0 || largest.1.is_empty() {
                largest = (v, name.to_string());
            }
        };
        let (mut work, mut issue, mut dep) = (0f64, 0u64, 0u64);
        for (name, b) in &units {
            take(b.issue.max(b.dependency), name);
            work = work.max(b.work);
            issue = issue.max(b.issue);
            dep = dep.max(b.dependency);
        }
        for (name, &v) in &function_units {
            take(v, name);
            dep = dep.max(v);
        }
        take(context_loop, "context_loop");
        take(memory, "memory");
        let cycles = run.cycles.max(1) as f64;
        let issue = (issue as f64).max(work);
        let dep = (dep.max(context_loop) as f64).max(issue);
        let mem = (memory as f64).max(dep);
        let efficiency = Efficiency {
            work: work / cycles,
            lane_fragmentation: (issue - work) / cycles,
            dependency: (dep - issue) / cycles,
            memory: (mem - dep) / cycles,
            pipeline: 1.0 - mem / cycles,
        };
        Self {
            units,
            function_units,
            context_loop,
            memory,
            largest: largest.0,
            largest_name: largest.1,
            efficiency,
        }
    }
}

/// A tile's quadtree level and position.
pub type TilePos = (u32, u32, u32);

/// The tiles (`(level, x, y)`) and pixels (`(x, y)`) the timing model replays: the root
/// and every surviving child, depth first; a 1×1 image's one pixel if it was reached.
pub fn visited(tree: &WorkTree) -> (Vec<TilePos>, Vec<(u32, u32)>) {
    let (mut tiles, mut pixels) = (Vec::new(), Vec::new());
    if tree.levels == 0 {
        if tree.pixels.first().is_some_and(|p| p.reached) {
            pixels.push((0, 0));
        }
        return (tiles, pixels);
    }
    let mut stack = vec![(0u32, 0u32, 0u32)];
    while let Some((level, x, y)) = stack.pop() {
        tiles.push((level, x, y));
        let w = tree.tile(level, x, y);
        for (k, &c) in CHILDREN.iter().enumerate() {
            if w.survivors & (1 << k) != 0 {
                let (cx, cy) = child_position(x, y, c);
                if level + 1 == tree.levels {
                    pixels.push((cx, cy));
                } else {
                    stack.push((level + 1, cx, cy));
                }
            }
        }
    }
    (tiles, pixels)
}
