//! The cost model: only the units a scene instantiates are priced, widths and lanes drive
//! it, the bundled constants are `hw_model/cost.toml`, and `simulate` reports the area and
//! the achievable clock, warning when the configured clock is above it.

use convpipe::cost::{CostModel, estimate};
use convpipe::hw::{HwConfig, has_pmu, instantiated_units, tree_nodes};
use convpipe::pipeline::Instance;
use convpipe::scene::Scene;
use convpipe::simulate::{SimulateOptions, simulate};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn units_of(scene: &str) -> (Vec<Instance>, usize) {
    let s = Scene::load(&root().join("scenes").join(scene)).unwrap();
    let shells = s.shells();
    (instantiated_units(&s, &shells), tree_nodes(&shells))
}

#[test]
fn bundled_constants_are_the_file() {
    let file = CostModel::load(&root().join("hw_model/cost.toml")).unwrap();
    assert_eq!(file, CostModel::bundled());
    let e = CostModel::parse("[weights]\nadder_bit = 1.0\n", Path::new("c.toml")).unwrap_err();
    assert!(e.to_string().contains("c.toml"), "{e}");
    // Every unit with RTL is calibrated, and the file records how well: over a design of
    // 20 points or more, but for the function units, whose fit is short of its design
    // (docs/exploration.md, "Calibration").
    use convpipe::synth::Target;
    for t in Target::ALL {
        let c = file.calibrated(t).unwrap_or_else(|| panic!("{}", t.name()));
        let f = c
            .fit
            .unwrap_or_else(|| panic!("{} has no fit record", t.name()));
        let function_unit = matches!(t, Target::Recip | Target::Sqrt | Target::Atan2);
        assert!(function_unit || f.area.points >= 20, "{}", t.name());
        assert!(f.area.points >= 3, "{}", t.name());
    }
}

#[test]
fn only_the_units_a_scene_needs_are_priced() {
    let cfg = HwConfig::default_config();
    let fig8 = units_of("fig8.toml");
    let fig5 = units_of("fig5.toml");
    let uniform = units_of("uniform.toml");
    for (units, nodes) in [&fig8, &fig5, &uniform] {
        let r = estimate(&cfg, units, *nodes);
        assert!(r.unpriced.is_empty(), "{:?}", r.unpriced);
        for u in &r.per_unit {
            assert!(
                units.iter().any(|i| i.name() == u.name)
                    || u.name.starts_with("fifo.")
                    || u.name == "contexts",
                "{} priced but not instantiated",
                u.name
            );
        }
        assert_eq!(
            r.per_unit.iter().any(|u| u.name == "fifo.pmu_to_et"),
            has_pmu(units)
        );
    }
    // Points only: no segment, arc or triangle field units, no sqrt or atan2: cheaper
    // than fig. 8, which uses every kind.
    let points = estimate(&cfg, &uniform.0, uniform.1);
    let all = estimate(&cfg, &fig8.0, fig8.1);
    assert!(
        !points
            .per_unit
            .iter()
            .any(|u| u.name == "root_solver.atan2")
    );
    assert!(points.total < all.total);
    // fig. 5's explicit shell has perturbations: a perturbation max unit is priced.
    let r = estimate(&cfg, &fig5.0, fig5.1);
    assert!(r.per_unit.iter().any(|u| u.name == "perturbation_max"));
    // A larger tree: bigger perturbation max and binary-depth units.
    let bdu = |nodes| {
        estimate(&cfg, &fig5.0, nodes)
            .per_unit
            .into_iter()
            .find(|u| u.name == "binary_depth")
            .unwrap()
            .area
    };
    assert!(bdu(8) > bdu(4));
}

#[test]
fn widths_and_lanes_drive_the_cost() {
    let (units, nodes) = units_of("fig8.toml");
    let estimate = |c: &HwConfig, u: &[Instance]| estimate(c, u, nodes);
    let base = HwConfig::default_config();
    let c0 = estimate(&base, &units);
    let mut narrow = base.clone();
    narrow.formats.field.bits = 32;
    narrow.formats.coefficient.bits = 32;
    assert!(estimate(&narrow, &units).total < c0.total);
    let mut lanes = base.clone();
    lanes.units.root_solver.lanes *= 2;
    let c1 = estimate(&lanes, &units);
    for (a, b) in c0.per_unit.iter().zip(&c1.per_unit) {
        assert_eq!(a.name, b.name);
        if a.name.starts_with("root_solver") {
            assert_eq!(b.total, 2.0 * a.total, "{}", a.name);
        } else {
            assert_eq!(b.total, a.total, "{}", a.name);
        }
    }
    let mut fifo = base.clone();
    fifo.fifos.bdu_to_rs *= 2;
    let r = estimate(&fifo, &units);
    let of = |r: &convpipe::cost::CostReport| {
        r.per_unit
            .iter()
            .find(|u| u.name == "fifo.bdu_to_rs")
            .unwrap()
            .total
    };
    assert_eq!(of(&r), 2.0 * of(&c0));
}

#[test]
fn simulate_reports_the_cost() {
    let scene = Scene::load(&root().join("scenes/fig8.toml"))
        .unwrap()
        .with_size(16, 16);
    let cfg = HwConfig::default_config();
    let sim = simulate(
        &scene,
        &cfg,
        Path::new("hw_model/default.toml"),
        &SimulateOptions::default(),
    )
    .unwrap();
    assert_eq!(sim.cost, estimate(&cfg, &sim.hw.units, sim.hw.tree_nodes));
    let json = sim.report_json();
    assert_eq!(json["cost"]["total"].as_f64(), Some(sim.cost.total));
    let summary = sim.summary();
    assert!(
        summary.contains("area:") && summary.contains("gates"),
        "{summary}"
    );
    // The achievable clock, and a warning exactly when the configured one is above it.
    let fmax = sim.cost.clock.fmax_mhz.unwrap();
    assert_eq!(json["fmax_mhz"].as_f64(), Some(fmax));
    assert!(summary.contains("achievable clock:"), "{summary}");
    assert_eq!(
        summary.contains("warning: timing.clock_mhz"),
        cfg.timing.clock_mhz > fmax
    );
    // The default configuration's clock is one its units reach (docs/hardware.md).
    assert!(
        cfg.timing.clock_mhz <= fmax,
        "{} > {fmax}",
        cfg.timing.clock_mhz
    );
    for clock in [fmax * 0.5, fmax * 2.0] {
        let mut c = cfg.clone();
        c.timing.clock_mhz = clock;
        let s = simulate(
            &scene,
            &c,
            Path::new("clock.toml"),
            &SimulateOptions::default(),
        )
        .unwrap();
        assert_eq!(s.clock_warning().is_some(), clock > fmax, "{clock}");
        assert_eq!(s.report_json()["clock_warning"].is_string(), clock > fmax);
    }
}

#[test]
fn simulate_reports_the_timing_models_wall_and_cpu_time() {
    let scene = Scene::load(&root().join("scenes/fig5.toml"))
        .unwrap()
        .with_size(64, 64);
    let sim = simulate(
        &scene,
        &HwConfig::default_config(),
        Path::new("hw_model/default.toml"),
        &SimulateOptions::default(),
    )
    .unwrap();
    let json = sim.report_json();
    let cycles = json["cycles"].as_f64().unwrap();
    let (wall, cpu) = (sim.timing_ms, sim.timing_cpu_ms);
    assert!(wall > 0.0);
    let rate = |key: &str| json[key].as_f64().unwrap();
    assert!(
        (rate("sim_cycles_per_s") - cycles / (wall / 1e3)).abs() <= 1e-6 * rate("sim_cycles_per_s")
    );
    if cfg!(target_os = "linux") {
        // One thread's CPU time within an interval is at most the interval.
        assert!(cpu > 0.0 && cpu <= wall, "cpu {cpu} ms, wall {wall} ms");
        let per_cpu = rate("sim_cycles_per_cpu_s");
        assert!((per_cpu - cycles / (cpu / 1e3)).abs() <= 1e-6 * per_cpu);
        assert!(sim.summary().contains("M simulated cycles per CPU second"));
        assert!(sim.stats_txt().contains("host.sim_cycles_per_cpu_s"));
    }
}
