//! The timing model's fast-forward over quiescent cycles is exact: the same run (cycles,
//! every unit counter, every FIFO statistic, the occupancy history, the waveform) as
//! ticking every cycle, over scenes and timing configurations that stress different
//! units.

use convpipe::pipeline::{Datapaths, WorkTree};
use convpipe::scene::Scene;
use convpipe::timing::{Discipline, FifoDepths, Machine, TimingConfig};
use convpipe::traversal::{Setup, Traversal};
use std::path::Path;

fn work(name: &str, w: u32, h: u32) -> (WorkTree, bool) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name);
    let scene = Scene::load(&path).unwrap().with_size(w, h);
    let shells = scene.shells();
    let setup = Setup::new(&scene, &shells).unwrap();
    let opts = convpipe::pipeline::Options::default();
    let dp = Datapaths {
        coef: 0.0,
        pert: 0.0,
        field: 0.0,
    };
    let (_, _, tree) = Traversal::new(&scene, &setup, &opts, dp).render_recorded();
    let pmu = shells.iter().any(|s| s.form.perturbation_count() > 0);
    (tree, pmu)
}

/// The bit-accurate model's work (with its function-unit calls) of a bundled scene.
fn hw_work(name: &str, w: u32, h: u32) -> (WorkTree, bool) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name);
    let scene = Scene::load(&path).unwrap().with_size(w, h);
    let cfg = convpipe::hw::HwConfig::default_config();
    let r = convpipe::hw::render(&scene, &cfg, Path::new("default.toml"), true).unwrap();
    (r.work.unwrap(), convpipe::hw::has_pmu(&r.units))
}

/// The default, and configurations that stress every mechanism: one context and FIFOs
/// one beat deep, many contexts and deep FIFOs, odd latencies and intervals, both
/// disciplines, narrow beats, stacks and coefficient buffers that spill, a narrow memory
/// channel with no primitive buffer, few items in flight and busy function units.
fn configs() -> Vec<TimingConfig> {
    let base = convpipe::hw::HwConfig::default_config().timing();
    let mut v = vec![base];
    for (k, (contexts, depth, lanes, latency)) in
        [(1, 1, 1, 1), (32, 64, 8, 40), (2, 3, 1, 7), (4, 2, 3, 5)]
            .into_iter()
            .enumerate()
    {
        let mut c = base;
        c.contexts = contexts;
        c.fifos = FifoDepths::uniform(depth);
        c.fifos.width = [64, 512, 100, 33][k];
        c.units.root_solver.lanes = lanes;
        c.units.binary_depth.lanes = lanes.max(2) / 2;
        c.units.coefficient_transformer.latency = latency;
        c.units.envelope_tester.interval = 1 + latency % 3;
        c.discipline = if k % 2 == 0 {
            Discipline::Elastic
        } else {
            Discipline::Stall
        };
        c.stack_depth = [1, 64, 3, 2][k];
        c.memory.coefficient_buffer = [0, 1 << 20, 700, 3000][k];
        c.memory.bytes_per_cycle = [0.3, 64.0, 3.0, 1.5][k];
        c.memory.latency = [7, 200, 0, 31][k];
        c.memory.primitive_buffer = [0, 1 << 20, 100, 0][k];
        c.units.binary_depth.in_flight = [1, 64, 3, 5][k];
        c.units.root_solver.in_flight = [1, 64, 2, 7][k];
        c.units.root_solver.atan2.lanes = 1;
        c.units.root_solver.recip.interval = 1 + k as u32;
        c.units.perturbation_max.in_flight = [1, 16, 2, 3][k];
        v.push(c);
    }
    v
}

#[test]
fn fast_forward_gives_the_cycle_by_cycle_run() {
    for (name, w, h) in [
        ("fig8.toml", 40, 24),
        ("fig5.toml", 32, 32),
        ("uniform.toml", 24, 24),
        ("stress/empty_view.toml", 16, 16),
        ("stress/image_1x1.toml", 1, 1),
    ] {
        let (tree, pmu) = if name == "fig8.toml" {
            hw_work(name, w, h)
        } else {
            work(name, w, h)
        };
        for cfg in configs() {
            let traced = |m: Machine| {
                let mut m = m;
                m.record_trace();
                m.run().unwrap().0
            };
            let fast = traced(Machine::new(&tree, &cfg, pmu));
            let slow = traced(Machine::new(&tree, &cfg, pmu).cycle_by_cycle());
            assert_eq!(fast, slow, "{name} {cfg:?}");
            assert!(fast.cycles > 0);
            assert!(!fast.events.is_empty());
        }
    }
}

#[test]
fn fast_forward_keeps_the_waveform() {
    let (tree, pmu) = work("fig8.toml", 24, 24);
    let cfg: TimingConfig = convpipe::hw::HwConfig::default_config().timing();
    for window in [0..u64::MAX, 500..2500] {
        let dump = |m: Machine| {
            let mut m = m;
            m.record_vcd(window.clone());
            let (run, vcd) = m.run().unwrap();
            let mut text = Vec::new();
            vcd.unwrap()
                .write(&mut text, "test", cfg.clock_mhz)
                .unwrap();
            (run, text)
        };
        let fast = dump(Machine::new(&tree, &cfg, pmu));
        let slow = dump(Machine::new(&tree, &cfg, pmu).cycle_by_cycle());
        assert_eq!(fast.0, slow.0);
        assert!(fast.1 == slow.1, "waveforms differ for {window:?}");
    }
}
