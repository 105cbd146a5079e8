//! What the timing model charges, seen from outside: latency costs what it would in RTL
//! when few items are in flight, more latency never makes a frame faster, the frame is at
//! least every analytic bound and close to the largest where one limit dominates, a
//! narrow memory moves the bottleneck to memory, the event log is complete, and a run at
//! the depth it needed is the same run.

use convpipe::pipeline::WorkTree;
use convpipe::scene::Scene;
use convpipe::timing::sim::EventKind;
use convpipe::timing::{Discipline, Machine, TimingConfig, TimingReport};
use std::path::Path;

/// The bit-accurate model's work of a bundled scene (with its function-unit calls).
fn hw_work(name: &str, size: u32) -> (WorkTree, bool) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name);
    let scene = Scene::load(&path).unwrap().with_size(size, size);
    let cfg = convpipe::hw::HwConfig::default_config();
    let r = convpipe::hw::render(&scene, &cfg, Path::new("default.toml"), true).unwrap();
    (r.work.unwrap(), convpipe::hw::has_pmu(&r.units))
}

fn base() -> TimingConfig {
    convpipe::hw::HwConfig::default_config().timing()
}

fn report(tree: &WorkTree, pmu: bool, cfg: &TimingConfig) -> TimingReport {
    let (r, _) = Machine::new(tree, cfg, pmu).run().unwrap();
    TimingReport::new(&r, cfg, tree, pmu)
}

/// Every bound of `r`, by name.
fn bounds(r: &TimingReport) -> Vec<(String, u64)> {
    let b = &r.bounds;
    let mut v: Vec<(String, u64)> = b
        .units
        .iter()
        .flat_map(|(n, u)| {
            [
                (format!("{n}.work"), u.work.floor() as u64),
                (format!("{n}.issue"), u.issue),
                (format!("{n}.dependency"), u.dependency),
            ]
        })
        .collect();
    v.extend(b.function_units.iter().map(|(n, &c)| (n.clone(), c)));
    v.push(("context_loop".into(), b.context_loop));
    v.push(("memory".into(), b.memory));
    v
}

#[test]
fn latency_with_few_items_in_flight_costs_in_proportion() {
    let (tree, pmu) = hw_work("fig8.toml", 32);
    let mut c = base();
    // One search per lane: every depth step waits the whole latency.
    c.units.binary_depth.in_flight = c.units.binary_depth.lanes;
    c.units.binary_depth.latency = 20;
    let short = report(&tree, pmu, &c);
    c.units.binary_depth.latency = 200;
    let long = report(&tree, pmu, &c);
    assert_eq!(short.bottleneck, "binary_depth");
    let ratio = long.cycles as f64 / short.cycles as f64;
    assert!((8.0..=10.5).contains(&ratio), "×10 latency: ×{ratio}");
}

/// Latency in the front end never buys cycles beyond the reordering it causes: pixels
/// reach the root solver in another order, which packs its rays differently (within
/// 2 % here: 1.6 % at most, elastic, latency 80 against 20; docs/hardware.md §Timing
/// model).
#[test]
fn more_latency_never_makes_a_frame_faster() {
    let (tree, pmu) = hw_work("fig8.toml", 32);
    for discipline in [Discipline::Stall, Discipline::Elastic] {
        let mut c = base();
        c.discipline = discipline;
        let mut most = 0u64;
        for latency in [2, 5, 20, 80, 320] {
            c.units.envelope_tester.latency = latency;
            c.units.coefficient_transformer.latency = latency;
            let r = report(&tree, pmu, &c);
            assert!(
                r.cycles as f64 >= most as f64 * 0.98,
                "{discipline:?} latency {latency}: {} after {most}",
                r.cycles
            );
            most = most.max(r.cycles);
        }
        // A hundredfold latency costs.
        c.units.envelope_tester.latency = 200;
        c.units.envelope_tester.in_flight = 1;
        let r = report(&tree, pmu, &c);
        assert!(r.cycles > most, "{discipline:?}");
    }
}

#[test]
fn cycles_are_at_least_every_bound_and_near_the_largest_when_one_dominates() {
    let (tree, pmu) = hw_work("fig8.toml", 32);
    let mut narrow = base();
    narrow.memory.bytes_per_cycle = 0.05;
    let mut one_context = base();
    one_context.contexts = 1;
    one_context.units.envelope_tester.latency = 1000;
    let mut slow_bdu = base();
    slow_bdu.units.binary_depth.latency = 100;
    for (name, cfg, dominant) in [
        ("default", base(), None),
        ("narrow memory", narrow, Some("memory")),
        ("one context", one_context, Some("context_loop")),
        ("slow BDU", slow_bdu, Some("binary_depth")),
    ] {
        let r = report(&tree, pmu, &cfg);
        for (b, v) in bounds(&r) {
            assert!(r.cycles >= v, "{name}: {} cycles < {b} {v}", r.cycles);
        }
        let split = r.bounds.efficiency;
        let sum = split.work
            + split.lane_fragmentation
            + split.dependency
            + split.memory
            + split.pipeline;
        assert!((sum - 1.0).abs() < 1e-9, "{name}: {split:?}");
        if let Some(d) = dominant {
            assert_eq!(r.bottleneck, d, "{name}");
            let close = r.bounds.largest as f64 / r.cycles as f64;
            assert!(close > 0.9, "{name}: largest bound {close} of the frame");
        }
    }
}

#[test]
fn the_event_log_is_complete_and_agrees_with_the_report() {
    let (tree, pmu) = hw_work("fig8.toml", 24);
    let cfg = base();
    let mut m = Machine::new(&tree, &cfg, pmu);
    m.record_trace();
    let (run, _) = m.run().unwrap();
    let r = TimingReport::new(&run, &cfg, &tree, pmu);
    let count = |k: EventKind, part: Option<u16>| {
        run.events
            .iter()
            .filter(|e| e.kind == k && part.is_none_or(|p| e.part == p))
            .count() as u64
    };
    for (unit, _, c) in &run.units {
        let part = Some(unit.index() as u16);
        assert_eq!(count(EventKind::Issue, part), c.items, "{}", unit.name());
        assert_eq!(count(EventKind::Retire, part), c.items, "{}", unit.name());
    }
    for (name, f) in &run.fifos {
        let link = convpipe::pipeline::LinkId::ALL
            .iter()
            .find(|id| id.name_in(pmu) == *name)
            .unwrap();
        assert_eq!(count(EventKind::Push, Some(link.index() as u16)), f.pushes);
        assert_eq!(count(EventKind::Pop, Some(link.index() as u16)), f.pushes);
    }
    assert_eq!(count(EventKind::Write, None), r.pixels_written);
    let filled: u64 = run
        .events
        .iter()
        .filter(|e| e.kind == EventKind::Fill)
        .map(|e| e.arg as u64)
        .sum();
    assert_eq!(filled, r.background_written);
    assert_eq!(
        r.pixels_written + r.background_written,
        (tree.width * tree.height) as u64
    );
    // Every event lies inside the frame, in cycle order.
    assert!(run.events.windows(2).all(|w| w[0].cycle <= w[1].cycle));
    assert!(run.events.iter().all(|e| e.cycle <= run.cycles));
}

#[test]
fn a_depth_from_the_one_needed_up_gives_the_same_run_and_a_budget_stops_a_run() {
    // fig5 has the perturbation max unit, so every link exists; shallow and deep FIFOs.
    let (tree, pmu) = hw_work("fig5.toml", 32);
    for depth in [2, 8] {
        let mut cfg = base();
        for l in convpipe::pipeline::LinkId::ALL {
            *cfg.fifos.get_mut(l) = depth;
        }
        let (run, _) = Machine::new(&tree, &cfg, pmu).run().unwrap();
        for l in convpipe::pipeline::LinkId::ALL {
            let need = run.depth_needed[l.index()];
            assert!((1..=depth).contains(&need), "{l:?}: {need} of {depth}");
            let mut c = cfg;
            *c.fifos.get_mut(l) = need;
            let (same, _) = Machine::new(&tree, &c, pmu).run().unwrap();
            // Only the statistics that name the depth can differ.
            assert_eq!(same.cycles, run.cycles, "{l:?} at {need}");
            assert_eq!(same.units, run.units, "{l:?} at {need}");
            assert_eq!(same.memory, run.memory, "{l:?} at {need}");
            assert_eq!(same.history, run.history, "{l:?} at {need}");
            if need > 1 {
                // One beat less refuses a push that entered: a different run.
                *c.fifos.get_mut(l) = need - 1;
                let (other, _) = Machine::new(&tree, &c, pmu).run().unwrap();
                assert_ne!(
                    (other.units, other.history),
                    (run.units.clone(), run.history.clone()),
                    "{l:?} at {}",
                    need - 1
                );
            }
        }
        // A budget the frame meets changes nothing; one it misses stops the run.
        let mut m = Machine::new(&tree, &cfg, pmu);
        m.give_up_after(run.cycles);
        assert_eq!(m.run().unwrap().0, run);
        let mut m = Machine::new(&tree, &cfg, pmu);
        m.give_up_after(run.cycles - 1);
        assert_eq!(
            m.run().unwrap_err(),
            convpipe::timing::SimError::OverLimit(run.cycles - 1)
        );
    }
}
