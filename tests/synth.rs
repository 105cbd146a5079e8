//! `convpipe synth` and the calibrated cost model against Yosys: a configuration that is
//! not in the repository synthesizes with the flip-flops its pipeline holds and the model
//! within 15 % of Yosys; the model predicts Yosys within 15 % at points its fit did not
//! see; `sweep --cost synth` prices a scene from synthesis with an area that grows with
//! the bits; bad input fails in one line before any work.
//!
//! The Yosys runs are small (narrow words, small trees and tables) and cached (the
//! default cache, `CONVPIPE_SYNTH_CACHE` or ~/.cache/convpipe/synth), so a second run
//! synthesizes nothing. Where Yosys is absent the tests that need it say so and pass; CI
//! installs it and sets `CONVPIPE_REQUIRE_YOSYS=1`, which makes that a failure.

use convpipe::cost::{CostModel, fit};
use convpipe::explore::Table;
use convpipe::synth::{Synthesizer, Target, Yosys, default_cache_dir};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_convpipe");

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("convpipe-synth-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// Whether Yosys is here; without it (and without CONVPIPE_REQUIRE_YOSYS) a test skips.
fn yosys(test: &str) -> bool {
    if Yosys::available() {
        return true;
    }
    assert!(
        std::env::var_os("CONVPIPE_REQUIRE_YOSYS").is_none(),
        "CONVPIPE_REQUIRE_YOSYS is set but yosys is not runnable"
    );
    eprintln!("{test}: skipped: yosys not found (apt-get install yosys)");
    false
}

fn run(args: &[&str], envs: &[(&str, &str)]) -> Output {
    let mut c = Command::new(BIN);
    c.args(args).current_dir(root());
    for (k, v) in envs {
        c.env(k, v);
    }
    c.output().unwrap()
}

fn ok(out: &Output) -> String {
    assert!(
        out.status.success(),
        "exit {:?}\nstdout: {}\nstderr: {}",
        out.status.code(),
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The default configuration with narrow formats, short pipelines, small function units:
/// a configuration no file of the repository holds.
fn small_config(coef_bits: u8) -> String {
    let text = convpipe::hw::config::DEFAULT_TOML;
    let swap = |t: String, from: &str, to: &str| {
        assert_eq!(t.matches(from).count(), 1, "`{from}`");
        t.replacen(from, to, 1)
    };
    let mut t = swap(
        text.to_string(),
        "coefficient = { bits = 48, frac = 40, overflow = \"sat\" }",
        &format!(
            "coefficient = {{ bits = {coef_bits}, frac = {}, round = \"rnd\", overflow = \"sat\" }}",
            coef_bits - 4
        ),
    );
    t = swap(
        t,
        "perturbation = { bits = 48, frac = 24, overflow = \"sat\" }",
        "perturbation = { bits = 14, frac = 6, overflow = \"wrap\" }",
    );
    t = swap(
        t,
        "field = { bits = 64, frac = 32, overflow = \"sat\" }",
        "field = { bits = 18, frac = 10, overflow = \"sat\" }",
    );
    t = swap(t, "levels = 12 ", "levels = 5 ");
    t += "\n[function_units]\nrecip = { table_bits = 4, iterations = 0 }\n\
          sqrt = { table_bits = 4, iterations = 0 }\natan2 = { iterations = 6 }\n";
    t
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

fn unit<'a>(report: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    report["units"]
        .as_array()
        .unwrap()
        .iter()
        .find(|u| u["name"] == name)
        .unwrap_or_else(|| panic!("no unit {name} in {report}"))
}

#[test]
fn synth_reports_a_configuration_not_in_the_repository() {
    if !yosys("synth_reports_a_configuration_not_in_the_repository") {
        return;
    }
    let cfg = tmp("small14.toml");
    std::fs::write(&cfg, small_config(14)).unwrap();
    let out = tmp("small14.json");
    let args = [
        "synth",
        "--hw",
        cfg.to_str().unwrap(),
        "--units",
        "coefficient_transformer,envelope_tester,root_solver",
        "--json",
        out.to_str().unwrap(),
    ];
    let text = ok(&run(&args, &[]));
    assert!(text.contains("coefficient_transformer"), "{text}");
    let r = json(&out);
    let ct = unit(&r, "coefficient_transformer");
    assert_eq!(ct["source"], "synth");
    assert_eq!(ct["params"]["W"], 14);
    assert_eq!(ct["params"]["ROUND"], 1);
    assert_eq!(ct["params"]["LATENCY"], 2);
    // The cells add up, and the flip-flops are the handshake's pipeline: two stages of
    // ten 14-bit coefficients and a valid bit (Yosys merges the duplicated sign bits of
    // the shifted coefficients).
    let cells: u64 = ct["cells"]
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert_eq!(cells, ct["cell_count"].as_u64().unwrap());
    let regs = ct["registers"].as_u64().unwrap();
    assert!((250..=2 * 141).contains(&regs), "{regs}");
    assert!(ct["logic_depth"].as_f64().unwrap() > 10.0);
    let lanes = ct["lanes"].as_f64().unwrap();
    assert_eq!(
        ct["total"].as_f64().unwrap(),
        lanes * ct["area"].as_f64().unwrap()
    );
    // The calibrated model, at a width its fit did not see, within 15 %.
    for u in ["coefficient_transformer", "envelope_tester"] {
        let e = unit(&r, u)["model_error"].as_f64().unwrap();
        assert!(e.abs() < 0.15, "{u}: model off by {:.1} %", 100.0 * e);
    }
    // The root solver has no RTL: composed of synthesized operators, which are reported.
    let rs = unit(&r, "root_solver");
    assert_eq!(rs["source"], "composed");
    assert!(rs["note"].as_str().unwrap().contains("fx_mul"));
    assert!(rs["area"].as_f64().unwrap() > 0.0);
    assert_eq!(unit(&r, "fx_mul")["params"]["W"], 18);
    assert!(r["fmax_mhz"].as_f64().unwrap() > 0.0);

    // Again: every result comes from the cache.
    ok(&run(&args, &[]));
    let again = json(&out);
    for u in again["units"].as_array().unwrap() {
        if u["top"].is_string() {
            assert_eq!(u["cached"], true, "{}", u["name"]);
        }
    }
    assert_eq!(unit(&again, "coefficient_transformer")["area"], ct["area"]);
}

#[test]
fn the_calibrated_model_predicts_yosys_at_points_the_fit_did_not_see() {
    if !yosys("the_calibrated_model_predicts_yosys_at_points_the_fit_did_not_see") {
        return;
    }
    let synth = Synthesizer::new(Yosys::find().unwrap(), default_cache_dir());
    let model = CostModel::bundled();
    // Two held-out points of each unit whose model meets 15 % (the same points as the
    // first held-out points of `convpipe synth --fit`, so a refit has them cached); the
    // reciprocal and square-root units' held-out points (within 10.2 %, `synth --fit`)
    // take minutes of Yosys each, too long for CI: docs/exploration.md, "Calibration".
    let mut shapes = Vec::new();
    for t in [
        Target::CoefficientTransformer,
        Target::PerturbationMax,
        Target::EnvelopeTester,
        Target::BinaryDepth,
        Target::Atan2,
        Target::Add,
        Target::Mul,
    ] {
        shapes.extend(fit::held_out(t, 2));
    }
    let results =
        convpipe::synth::parallel(2, shapes.len(), |i| synth.synthesize(&shapes[i]), || {})
            .unwrap();
    let mut worst = (0.0f64, String::new());
    for (s, r) in shapes.iter().zip(&results) {
        let yosys = r.netlist.area().unwrap();
        let predicted = model.calibrated(s.target).unwrap().area(s);
        let e = (predicted - yosys).abs() / yosys;
        if e > worst.0 {
            worst = (
                e,
                format!(
                    "{} {:?}: model {predicted:.0}, yosys {yosys:.0}",
                    s.target.name(),
                    s.params
                ),
            );
        }
    }
    assert!(
        worst.0 < 0.15,
        "off by {:.1} %: {}",
        100.0 * worst.0,
        worst.1
    );
}

fn two_points_scene() -> PathBuf {
    let p = tmp("two_points.toml");
    std::fs::write(
        &p,
        r#"name = "two points"
threshold = 0.5
shell_cutoff = 0.01

[camera]
projection = "perspective"
eye = [0.0, 0.0, -6.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov_y_deg = 40.0
near = 1.0
far = 20.0

[image]
width = 16
height = 12
background = [0.05, 0.05, 0.08]

[light]
direction = [-0.4, 0.8, -0.6]
ambient = 0.15

[[primitive]]
kind = "point"
center = [-0.5, 0.0, 0.0]
radius = 0.7
roundness = 1.0
color = [0.9, 0.6, 0.3]

[[primitive]]
kind = "point"
center = [0.6, 0.2, 0.5]
radius = 0.6
roundness = 1.0
color = [0.3, 0.6, 0.9]
"#,
    )
    .unwrap();
    p
}

#[test]
fn a_sweep_priced_by_synthesis_grows_with_the_bits_and_agrees_with_the_model() {
    if !yosys("a_sweep_priced_by_synthesis_grows_with_the_bits_and_agrees_with_the_model") {
        return;
    }
    let cfg = tmp("sweep16.toml");
    std::fs::write(&cfg, small_config(16)).unwrap();
    let scene = two_points_scene();
    let sweep = |cost: &str, csv: &Path| {
        ok(&run(
            &[
                "sweep",
                scene.to_str().unwrap(),
                "--hw",
                cfg.to_str().unwrap(),
                "--vary",
                "formats.coefficient.bits=14,18,22",
                "--cost",
                cost,
                "--jobs",
                "2",
                "--csv",
                csv.to_str().unwrap(),
            ],
            &[],
        ));
        Table::read(csv).unwrap()
    };
    let syn = sweep("synth", &tmp("synth.csv"));
    let model = sweep("model", &tmp("model.csv"));
    let c = syn.column("area_source").unwrap();
    assert!(syn.rows.iter().all(|r| r[c] == "synth"));
    let c = model.column("area_source").unwrap();
    assert!(model.rows.iter().all(|r| r[c] == "model"));
    let a = syn.floats("area", Path::new("synth.csv")).unwrap();
    let m = model.floats("area", Path::new("model.csv")).unwrap();
    assert!(a[0] < a[1] && a[1] < a[2], "{a:?}");
    for (s, m) in a.iter().zip(&m) {
        assert!((m - s).abs() / s < 0.15, "synth {s}, model {m}");
    }
    // The clock columns: the achievable clock and the frame rate at it.
    let f = syn.floats("fmax_mhz", Path::new("synth.csv")).unwrap();
    let fps = syn.floats("fps_at_fmax", Path::new("synth.csv")).unwrap();
    let cycles = syn.floats("cycles", Path::new("synth.csv")).unwrap();
    for i in 0..3 {
        assert!(f[i] > 0.0);
        assert!((fps[i] - f[i] * 1e6 / cycles[i]).abs() <= 1e-9 * fps[i]);
    }
}

#[test]
fn bad_synth_input_fails_in_one_line_before_any_work() {
    let out = run(&["synth", "--units", "coefficient_transformer,bogus"], &[]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bogus") && err.lines().count() == 1, "{err}");
    // No yosys: say how to install it.
    let out = run(
        &["synth", "--units", "fx_add"],
        &[("CONVPIPE_YOSYS", "/nonexistent/yosys")],
    );
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("apt-get install yosys") && err.lines().count() == 1,
        "{err}"
    );
    let out = run(
        &[
            "sweep",
            "scenes/fig2.toml",
            "--cost",
            "synth",
            "--vary",
            "depth.levels=4,5",
        ],
        &[("CONVPIPE_YOSYS", "/nonexistent/yosys")],
    );
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("yosys"));
    let cfg = tmp("bad_gate.toml");
    std::fs::write(
        &cfg,
        convpipe::hw::config::DEFAULT_TOML.replacen(
            "gate_delay_ps = 20.0",
            "gate_delay_ps = -1.0",
            1,
        ),
    )
    .unwrap();
    let out = run(&["synth", "--hw", cfg.to_str().unwrap()], &[]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("timing.gate_delay_ps"));
}
