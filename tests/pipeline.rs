//! Properties of the traversal and the timing model that no single unit shows: work left
//! out where a scene does not need it, live lists that only shrink, timing that never
//! changes a pixel, no deadlock, cycle counts that respond to lanes and contexts, and
//! waveforms that agree with the counters.

use convpipe::pipeline::{Datapaths, WorkTree};
use convpipe::scene::Scene;
use convpipe::timing::{FifoDepths, Machine, TimingConfig, TimingReport};
use convpipe::traversal::{Setup, Traversal};
use std::path::Path;

fn scene(name: &str, size: u32) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name);
    Scene::load(&path).unwrap().with_size(size, size)
}

fn work(scene: &Scene) -> (WorkTree, bool) {
    let shells = scene.shells();
    let setup = Setup::new(scene, &shells).unwrap();
    let opts = convpipe::pipeline::Options::default();
    let dp = Datapaths {
        coef: 0.0,
        pert: 0.0,
        field: 0.0,
    };
    let t = Traversal::new(scene, &setup, &opts, dp);
    let (_, _, tree) = t.render_recorded();
    let pmu = shells.iter().any(|s| s.form.perturbation_count() > 0);
    (tree, pmu)
}

fn run(tree: &WorkTree, pmu: bool, cfg: &TimingConfig) -> TimingReport {
    let (r, _) = Machine::new(tree, cfg, pmu).run().unwrap();
    assert_eq!(
        r.pixels_written,
        tree.pixels.iter().filter(|p| p.reached).count() as u64
    );
    TimingReport::new(&r, cfg, tree, pmu)
}

#[test]
fn perturbation_max_unit_runs_only_for_perturbations() {
    let opts = convpipe::pipeline::Options::default();
    let (_, plain) = convpipe::golden::render(&scene("fig1.toml", 32), &opts).unwrap();
    assert_eq!(plain.extra["pmu_runs"], 0);
    let (_, perturbed) = convpipe::golden::render(&scene("fig5.toml", 32), &opts).unwrap();
    assert!(perturbed.extra["pmu_runs"] > 0);
    let fig1 = scene("fig1.toml", 32);
    let units = convpipe::hw::instantiated_units(&fig1, &fig1.shells());
    assert!(!convpipe::hw::has_pmu(&units));
}

#[test]
fn live_lists_only_shrink_going_down() {
    for name in ["fig5.toml", "fig8.toml"] {
        let (tree, _) = work(&scene(name, 64));
        for l in 1..tree.levels {
            let (cols, rows) = tree.grid(l);
            for (tx, ty) in (0..rows).flat_map(|ty| (0..cols).map(move |tx| (tx, ty))) {
                let t = tree.tile(l, tx, ty);
                let parent = tree.tile(l - 1, tx / 2, ty / 2);
                assert!(t.live <= parent.live, "{name}: level {l} tile {tx},{ty}");
                let k = (ty % 2) * 2 + tx % 2;
                if t.live > 0 {
                    assert!(parent.survivors & (1 << k) != 0);
                }
            }
        }
    }
}

#[test]
fn work_tree_holds_the_image_not_the_padded_square() {
    // 100×3 pads to a 128×128 quadtree; only the tiles and pixels over the image are held.
    let s = Scene::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/fig8.toml"))
        .unwrap()
        .with_size(100, 3);
    let (tree, pmu) = work(&s);
    assert_eq!(tree.levels, 7);
    assert_eq!(tree.pixels.len(), 300);
    for l in 0..tree.levels {
        let (cols, rows) = tree.grid(l);
        let side = 1u32 << (tree.levels - l);
        assert_eq!((cols, rows), (100u32.div_ceil(side), 3u32.div_ceil(side)));
        assert_eq!(tree.tiles[l as usize].len(), (cols * rows) as usize);
        // Children outside the image are never computed, so never survive.
        for (tx, ty) in (0..rows).flat_map(|ty| (0..cols).map(move |tx| (tx, ty))) {
            let t = tree.tile(l, tx, ty);
            for k in 0..4u32 {
                let (cx, cy) = (2 * tx + k % 2, 2 * ty + k / 2);
                if t.computed & (1 << k) != 0 {
                    assert!(
                        cx * side / 2 < 100 && cy * side / 2 < 3,
                        "level {l} {tx},{ty}"
                    );
                }
            }
        }
    }
    assert!(tree.pixels.iter().any(|p| p.reached));
    let r = run(&tree, pmu, &TimingConfig::default());
    assert!(r.cycles > 0);
}

#[test]
fn no_deadlock_with_depth_one_fifos_and_one_context() {
    for name in [
        "fig1.toml",
        "fig2.toml",
        "fig3.toml",
        "fig4.toml",
        "fig5.toml",
        "fig8.toml",
        "uniform.toml",
    ] {
        let (tree, pmu) = work(&scene(name, 32));
        let cfg = TimingConfig {
            contexts: 1,
            fifos: FifoDepths::uniform(1),
            ..TimingConfig::default()
        };
        let r = run(&tree, pmu, &cfg);
        assert!(r.cycles > 0, "{name}");
    }
}

#[test]
fn cycles_respect_the_work_bound_and_respond_to_lanes_and_contexts() {
    let (tree, pmu) = work(&scene("fig8.toml", 64));
    let base = TimingConfig::default();
    let r = run(&tree, pmu, &base);
    for u in r.units.values() {
        let bound = u.ops as f64 / u.lanes as f64 * u.interval as f64;
        assert!(
            r.cycles as f64 >= bound.floor(),
            "{} cycles < bound {bound}",
            r.cycles
        );
    }
    // Doubling the bottleneck's lanes lowers the cycle count.
    let mut wider = base;
    fn lanes<'a>(c: &'a mut TimingConfig, name: &str) -> &'a mut u32 {
        match name {
            "coefficient_transformer" => &mut c.units.coefficient_transformer.lanes,
            "perturbation_max" => &mut c.units.perturbation_max.lanes,
            "envelope_tester" => &mut c.units.envelope_tester.lanes,
            "binary_depth" => &mut c.units.binary_depth.lanes,
            _ => &mut c.units.root_solver.lanes,
        }
    }
    *lanes(&mut wider, &r.bottleneck) *= 2;
    let r2 = run(&tree, pmu, &wider);
    assert!(
        r2.cycles < r.cycles,
        "{}: {} -> {}",
        r.bottleneck,
        r.cycles,
        r2.cycles
    );
    // One context with long latencies is slower.
    let mut slow = base;
    slow.contexts = 1;
    slow.units.coefficient_transformer.latency = 50;
    slow.units.envelope_tester.latency = 50;
    let r3 = run(&tree, pmu, &slow);
    assert!(r3.cycles > r.cycles);
}

#[test]
fn timing_never_changes_the_image() {
    let s = scene("fig5.toml", 32);
    let cfg = convpipe::hw::HwConfig::default_config();
    let hash = |f: &convpipe::frame::Frame| {
        f.pixels.iter().fold(0xcbf29ce484222325u64, |h, p| {
            (h ^ p.t.to_bits()).wrapping_mul(0x100000001b3)
        })
    };
    let mut seen = Vec::new();
    for (contexts, depth, lanes, latency) in
        [(1, 1, 1, 1), (4, 2, 2, 8), (32, 64, 8, 40), (2, 16, 1, 3)]
    {
        let mut c = cfg.clone();
        c.timing.contexts = contexts;
        c.fifos = FifoDepths::uniform(depth);
        c.units.root_solver.lanes = lanes;
        c.units.coefficient_transformer.latency = latency;
        let sim =
            convpipe::simulate::simulate(&s, &c, Path::new("test"), &Default::default()).unwrap();
        seen.push((hash(&sim.hw.frame), sim.timing.cycles));
    }
    assert!(seen.iter().all(|s| s.0 == seen[0].0), "{seen:?}");
    assert!(seen.iter().any(|s| s.1 != seen[0].1), "{seen:?}");
}

#[test]
fn vcd_parses_and_matches_the_counters() {
    let (tree, pmu) = work(&scene("fig2.toml", 32));
    let cfg = TimingConfig::default();
    let mut m = Machine::new(&tree, &cfg, pmu);
    m.record_vcd(0..u64::MAX);
    let (run, vcd) = m.run().unwrap();
    let mut text = Vec::new();
    vcd.unwrap()
        .write(&mut text, "test", cfg.clock_mhz)
        .unwrap();
    let mut parser = vcd::Parser::new(&text[..]);
    let header = parser.parse_header().unwrap();
    // The default clock is 500 MHz: a 2 ns period, two 1 ns time units per cycle.
    assert_eq!(cfg.clock_mhz, 500.0);
    assert_eq!(header.timescale, Some((1, vcd::TimescaleUnit::NS)));
    let per_cycle = 2;
    let busy = header
        .find_var(&["convpipe", "root_solver", "busy"])
        .expect("root_solver.busy declared")
        .code;
    // Count the cycles the busy wire is high.
    let (mut t, mut last_t, mut level, mut high) = (0u64, 0u64, false, 0u64);
    for cmd in parser {
        match cmd.unwrap() {
            vcd::Command::Timestamp(ts) => {
                // The closing time of an unbounded window saturates.
                if ts != u64::MAX {
                    assert_eq!(ts % per_cycle, 0, "a time between cycles");
                }
                t = ts / per_cycle
            }
            vcd::Command::ChangeScalar(code, v) if code == busy => {
                if level {
                    high += t - last_t;
                }
                level = v == vcd::Value::V1;
                last_t = t;
            }
            _ => {}
        }
    }
    if level {
        high += run.cycles - last_t;
    }
    let rs = run
        .units
        .iter()
        .find(|u| u.0 == convpipe::pipeline::UnitId::RootSolver)
        .unwrap()
        .2;
    assert_eq!(high, rs.busy);
}
