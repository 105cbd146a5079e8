//! The error budget (docs/rendering.md §The error budget) and the proposals it drives
//! (docs/exploration.md §`convpipe propose`), on bundled scenes at a small size: a
//! datapath's format moves its own quantization entry and no other, the wide
//! configuration has no quantization or interaction left, the shells' cut vanishes where
//! nothing is cut, the parts bound the total, the exact-root model is converged, the
//! reports carry the budget, and `propose` narrows the smallest share first within what
//! the target leaves each datapath.

use convpipe::arith::format::Format;
use convpipe::explore::budget::{BudgetOptions, Known, measure, wide_models};
use convpipe::explore::{Target, propose};
use convpipe::hw::HwConfig;
use convpipe::report::ErrorBudget;
use convpipe::report::budget::Entry;
use convpipe::scene::Scene;
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_convpipe");
const SIZE: u32 = 32;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scene(name: &str) -> Scene {
    Scene::load(&root().join(format!("scenes/{name}.toml")))
        .unwrap()
        .with_size(SIZE, SIZE)
}

fn budget(scene: &Scene, cfg: &HwConfig) -> ErrorBudget {
    measure(
        scene,
        cfg,
        Path::new("test.toml"),
        Known::default(),
        &BudgetOptions::default(),
    )
    .unwrap()
}

/// `f` with `frac` fractional bits and `bits` bits, its modes kept.
fn narrowed(f: Format, bits: u8, frac: i8) -> Format {
    Format { bits, frac, ..f }
}

/// The entry's figures, its format aside.
fn figures(e: &Entry) -> Entry {
    Entry {
        format: None,
        ..e.clone()
    }
}

#[test]
fn narrowing_one_datapath_moves_its_own_entry_and_no_other() {
    let s = scene("fig5");
    let cfg = HwConfig::default_config();
    let base = budget(&s, &cfg);
    let names = ["coefficient", "perturbation", "field"];
    for name in names {
        assert!(base.quantization_of(name).is_some(), "{name} missing");
    }
    for name in names {
        let mut narrow = cfg.clone();
        let f = &mut narrow.formats;
        match name {
            "coefficient" => f.coefficient = narrowed(f.coefficient, 24, 18),
            "perturbation" => f.perturbation = narrowed(f.perturbation, 24, 10),
            _ => f.field = narrowed(f.field, 32, 14),
        }
        let b = budget(&s, &narrow);
        let own = b.quantization_of(name).unwrap();
        let was = base.quantization_of(name).unwrap();
        assert!(
            own.metrics.depth_max_abs > was.metrics.depth_max_abs
                && own.metrics.depth_p99_abs >= was.metrics.depth_p99_abs,
            "{name}: {:?} after {:?}",
            own.metrics,
            was.metrics
        );
        assert_eq!(b.truncation, base.truncation, "{name}");
        assert_eq!(b.interpolation, base.interpolation, "{name}");
        assert_eq!(b.wide_formats, base.wide_formats, "{name}");
        for other in ["floor"].into_iter().chain(names).filter(|&o| o != name) {
            assert_eq!(
                figures(b.quantization_of(other).unwrap()),
                figures(base.quantization_of(other).unwrap()),
                "narrowing {name} moved {other}"
            );
        }
    }
}

#[test]
fn the_wide_configuration_leaves_no_datapath_entry_and_no_interaction() {
    let s = scene("fig8");
    let cfg = HwConfig::default_config();
    let wide = wide_models(&s, &cfg, Path::new("test.toml"), 2).unwrap();
    let b = budget(&s, &wide.config);
    let base = budget(&s, &cfg);
    let zero = |e: &Entry| {
        let m = &e.metrics;
        m.coverage_mismatch == 0
            && m.depth_max_abs == 0.0
            && m.depth_p99_abs == 0.0
            // The residual of the normals' chords is left with f64's rounding.
            && m.normal_max_deg < 1e-12
    };
    for e in &b.quantization[1..] {
        assert!(zero(e), "{}: {:?}", e.name(), e.metrics);
    }
    assert!(zero(&b.interaction), "{:?}", b.interaction.metrics);
    // The wide model does not depend on the formats it starts from.
    assert_eq!(b.quantization[0], base.quantization[0]);
    assert_eq!(b.wide_formats, base.wide_formats);
}

#[test]
fn the_parts_and_the_interaction_bound_the_total() {
    for (name, cfg) in [
        ("fig8", "hw_model/narrow.toml"),
        ("fig5", "hw_model/narrow.toml"),
        ("fig5", "hw_model/default.toml"),
    ] {
        let s = scene(name);
        let b = budget(&s, &HwConfig::load(&root().join(cfg)).unwrap());
        // Every model hits the same pixels here, so the depth figures share one
        // population, and per pixel |total| <= sum of |part| + |interaction|.
        for e in b.rows() {
            assert_eq!(e.metrics.coverage_mismatch, 0, "{name} {cfg} {}", e.name());
        }
        let sum: f64 = b
            .parts()
            .chain([&b.interaction])
            .map(|e| e.metrics.depth_max_abs)
            .sum();
        let total = b.total.metrics.depth_max_abs;
        assert!(
            total <= sum * (1.0 + 1e-12),
            "{name} {cfg}: {total} > {sum}"
        );
        assert!(total > 0.0);
        // Normals: the chords add, and a small angle is its chord to 1 part in 10^3.
        let sum: f64 = b
            .parts()
            .chain([&b.interaction])
            .map(|e| e.metrics.normal_max_deg)
            .sum();
        let total = b.total.metrics.normal_max_deg;
        assert!(
            total <= sum * (1.0 + 1e-3),
            "{name} {cfg}: {total}° > {sum}°"
        );
    }
}

#[test]
fn the_shells_cut_nothing_on_fig5_and_the_exact_roots_are_converged() {
    // Fig. 5's one free-form shell holds every primitive on the whole ray: what is left
    // between the exact-root model and the reference is the reference's bisection.
    let s = scene("fig5");
    let cfg = HwConfig::default_config();
    let b = budget(&s, &cfg);
    assert_eq!(b.exact_refine_budget_hits, 0);
    assert!(
        b.truncation.metrics.depth_max_abs < 1e-8,
        "{:?}",
        b.truncation
    );
    assert!(
        b.interpolation.metrics.depth_p99_abs > 1e-5,
        "{:?}",
        b.interpolation
    );
    // Tightening the exact-root model's tolerance a thousandfold moves no depth by more
    // than a ten-thousandth of the default's interpolation error.
    let exact = convpipe::golden::exact_roots(&cfg.options());
    let tighter = convpipe::golden::exact_roots(&exact);
    assert!(tighter.root.refine_tol < exact.root.refine_tol / 100.0);
    let (a, _) = convpipe::golden::render(&s, &exact).unwrap();
    let (t, st) = convpipe::golden::render(&s, &tighter).unwrap();
    assert_eq!(st.extra.get("refine_budget_hits").copied().unwrap_or(0), 0);
    let c = convpipe::report::compare(&a, &t, s.camera.far - s.camera.near);
    assert_eq!(c.coverage_mismatch, 0);
    assert!(
        c.depth_max_abs < 1e-4 * b.interpolation.metrics.depth_p99_abs,
        "{} against {}",
        c.depth_max_abs,
        b.interpolation.metrics.depth_p99_abs
    );
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("convpipe-budget-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

fn run(args: &[&str]) {
    let out = Command::new(BIN)
        .args(args)
        .current_dir(root())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn simulate_and_compare_report_the_same_budget_and_simulate_skips_it_unasked() {
    let size = SIZE.to_string();
    let sim = tmp("sim");
    let sim_s = sim.to_str().unwrap();
    let common = [
        "--width",
        &size,
        "--height",
        &size,
        "--hw",
        "hw_model/narrow.toml",
    ];
    let mut args = vec!["simulate", "scenes/fig5.toml", "--budget", "-o", sim_s];
    args.extend(common);
    run(&args);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(sim.join("report.json")).unwrap()).unwrap();
    let eb = &json["error_budget"];
    let names: Vec<&str> = eb["quantization"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e["datapath"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["floor", "coefficient", "perturbation", "field"]);
    for k in ["truncation", "interpolation", "interaction", "total"] {
        for f in [
            "coverage_mismatch",
            "depth_p99_abs",
            "depth_p99_lsb16",
            "depth_max_abs",
        ] {
            assert!(eb[k][f].is_number(), "{k}.{f}: {eb}");
        }
    }
    let stats = std::fs::read_to_string(sim.join("stats.txt")).unwrap();
    assert!(
        stats.contains("budget.quantization.field.depth_p99_lsb16 "),
        "{stats}"
    );
    assert!(stats.contains("budget.interaction.depth_max_abs "));
    let html = std::fs::read_to_string(sim.join("report.html")).unwrap();
    assert!(html.contains("Error budget against the reference"));

    let cj = tmp("compare.json");
    let mut args = vec!["compare", "scenes/fig5.toml", "--budget", "--json"];
    args.push(cj.to_str().unwrap());
    args.extend(common);
    run(&args);
    let c: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&cj).unwrap()).unwrap();
    assert_eq!(c["error_budget"], *eb);

    let quiet = tmp("quiet");
    let mut args = vec!["simulate", "scenes/fig5.toml", "-o"];
    args.push(quiet.to_str().unwrap());
    args.extend(common);
    run(&args);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(quiet.join("report.json")).unwrap()).unwrap();
    assert!(json.get("error_budget").is_none());
    assert!(
        !std::fs::read_to_string(quiet.join("stats.txt"))
            .unwrap()
            .contains("budget.")
    );
    // The images do not depend on the budget.
    for f in ["golden.png", "hw.png"] {
        assert_eq!(
            std::fs::read(sim.join(f)).unwrap(),
            std::fs::read(quiet.join(f)).unwrap(),
            "{f}"
        );
    }
}

#[test]
fn propose_narrows_the_smallest_share_first_within_what_the_target_leaves() {
    let s = scene("fig5");
    let cfg = HwConfig::load(&root().join("hw_model/narrow.toml")).unwrap();
    let target = Target {
        depth_lsb16: 4.0,
        coverage: 0.01,
    };
    let p = propose(&s, &cfg, Path::new("narrow.toml"), target, 1, 2).unwrap();
    let keys: Vec<&str> = p.choices.iter().map(|c| c.key.as_str()).collect();
    assert_eq!(keys.len(), 3, "{keys:?}");
    for w in p.choices.windows(2) {
        assert!(
            w[0].given_error.depth_lsb16 <= w[1].given_error.depth_lsb16,
            "{keys:?}"
        );
    }
    let shares: f64 = p.choices.iter().map(|c| c.share).sum();
    assert!((shares - 1.0).abs() < 1e-9, "{shares}");
    let mut used = 0.0;
    for c in &p.choices {
        let f = c
            .frac_alone
            .unwrap_or_else(|| panic!("{}: not met alone", c.key));
        assert!(c.error_alone.within(&c.allowance), "{}", c.key);
        // The fewest: one bit fewer misses the allowance (when it was tried).
        if let Some(t) = c.trials.iter().find(|t| t.frac == f - 1) {
            assert!(!t.met, "{}", c.key);
        }
        used += c.error_alone.depth_lsb16.powi(2);
    }
    // Shared in quadrature: the datapaths' own errors fit in what the floor leaves.
    assert!(used <= target.depth_lsb16.powi(2) - p.floor.depth_p99_lsb16.powi(2) + 1e-12);
    assert!(p.met, "{}", p.summary());
    assert!(p.summary().contains("the target leaves it"));
}
