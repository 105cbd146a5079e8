//! The timing model's fast-forward over quiescent cycles is exact: the same run (cycles,
//! every unit counter, every FIFO statistic, the occupancy history, the waveform) as
//! ticking every cycle, over scenes and timing configurations that stress different
//! units.

use convpipe::pipeline::{Datapaths, WorkTree};
use convpipe::scene::Scene;
use convpipe::timing::{FifoDepths, Machine, TimingConfig};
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

fn configs() -> Vec<TimingConfig> {
    let base = convpipe::hw::HwConfig::default_config().timing();
    let mut v = vec![base];
    for (contexts, depth, lanes, latency) in [(1, 1, 1, 1), (32, 64, 8, 40), (2, 3, 1, 7)] {
        let mut c = base;
        c.contexts = contexts;
        c.fifos = FifoDepths::uniform(depth);
        c.units.root_solver.lanes = lanes;
        c.units.binary_depth.lanes = lanes.max(2) / 2;
        c.units.coefficient_transformer.latency = latency;
        c.units.envelope_tester.interval = 1 + latency % 3;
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
        let (tree, pmu) = work(name, w, h);
        for cfg in configs() {
            let (fast, _) = Machine::new(&tree, &cfg, pmu).run().unwrap();
            let (slow, _) = Machine::new(&tree, &cfg, pmu)
                .cycle_by_cycle()
                .run()
                .unwrap();
            assert_eq!(fast, slow, "{name} {cfg:?}");
            assert!(fast.cycles > 0);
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
