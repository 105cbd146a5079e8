//! `bench-methods`: the JSON names the three methods with every key, each
//! method draws what the reference draws, and subdivision spends fewer field evaluations
//! than the march where the paper says it should shine (many small points spread evenly).

use convpipe::bench::{self, Method};
use convpipe::scene::Scene;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_convpipe");

fn scene_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name)
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("convpipe-bench-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn the_json_has_the_three_methods_and_their_keys() {
    let dir = temp_dir("json");
    let json = dir.join("out.json");
    let out = Command::new(BIN)
        .args(["bench-methods"])
        .arg(scene_path("fig2.toml"))
        .args(["--width", "24", "--height", "20", "--json"])
        .arg(&json)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = String::from_utf8_lossy(&out.stdout);
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let methods = v["methods"].as_array().expect("a methods list");
    let names: Vec<&str> = methods
        .iter()
        .map(|m| m["method"].as_str().unwrap())
        .collect();
    assert_eq!(names, ["march", "rays-bv", "subdivision"]);
    for m in methods {
        for k in ["shell_tests", "field_evals"] {
            assert!(m[k].is_u64(), "{}: {k} = {}", m["method"], m[k]);
        }
        for k in ["wall_ms", "coverage_mismatch_frac", "depth_p99_abs"] {
            let x = m[k].as_f64().unwrap_or(-1.0);
            assert!(x >= 0.0 && x.is_finite(), "{}: {k} = {}", m["method"], m[k]);
        }
        assert!(m["field_evals"].as_u64().unwrap() > 0);
        assert!(table.contains(m["method"].as_str().unwrap()));
    }
    // The march has no shells; the others test some.
    assert_eq!(methods[0]["shell_tests"], 0);
    assert!(methods[1]["shell_tests"].as_u64().unwrap() > 0);
    assert!(methods[2]["shell_tests"].as_u64().unwrap() > 0);
    // rays-bv tests every shell once per ray.
    let shells = v["shells"].as_u64().unwrap();
    assert_eq!(
        methods[1]["shell_tests"].as_u64().unwrap(),
        shells * 24 * 20
    );
    assert_eq!(v["width"], 24);
    assert_eq!(v["height"], 20);
}

#[test]
fn an_unknown_method_is_an_input_error() {
    let out = Command::new(BIN)
        .args(["bench-methods"])
        .arg(scene_path("fig2.toml"))
        .args(["--methods", "march,sorcery"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("sorcery"));
}

#[test]
fn every_method_draws_what_the_reference_draws() {
    for (name, size) in [("fig2.toml", 40), ("fig8.toml", 32)] {
        let scene = Scene::load(&scene_path(name))
            .unwrap()
            .with_size(size, size);
        let range = scene.camera.far - scene.camera.near;
        let mut stages = Vec::new();
        let report = bench::run_with(
            &scene,
            &Method::ALL,
            &bench::Options::default(),
            |s| stages.push(s),
            convpipe::progress::Progress::NONE,
        )
        .unwrap();
        assert_eq!(report.methods.len(), 3);
        // Every step is announced once, in order; the march's bound holds.
        assert_eq!(stages[..2], [bench::Stage::Shells, bench::Stage::Reference]);
        let announced: Vec<Method> = stages[2..]
            .iter()
            .map(|s| match s {
                bench::Stage::Method(m, _) => *m,
                other => panic!("{name}: unexpected stage {other}"),
            })
            .collect();
        assert_eq!(announced, Method::ALL);
        let Some(bench::Stage::Method(_, Some(bound))) = stages.get(2) else {
            panic!("{name}: the march announced no bound");
        };
        assert!(
            report.methods[0].field_evals <= *bound,
            "{name}: march spent {} evaluations, bound {bound}",
            report.methods[0].field_evals
        );
        for r in &report.methods {
            assert!(r.pixels_hit > 0, "{name} {}: nothing drawn", r.method);
            assert!(
                r.coverage_mismatch_frac <= 2e-3,
                "{name} {}: coverage mismatch {}",
                r.method,
                r.coverage_mismatch_frac
            );
            assert!(
                r.depth_p99_abs <= 1e-3 * range,
                "{name} {}: depth p99 {}",
                r.method,
                r.depth_p99_abs
            );
        }
    }
}

/// `n³` small points on a jittered grid through the view volume, like `uniform.toml`.
fn spread_points(n: u32) -> Scene {
    let mut s = String::from(
        "threshold = 0.5\nshell_cutoff = 0.01\n\
         [camera]\nprojection = \"perspective\"\neye = [0.0, 0.0, 0.0]\n\
         target = [0.0, 0.0, 1.0]\nup = [0.0, 1.0, 0.0]\nfov_y_deg = 40.0\nnear = 1.0\nfar = 12.0\n\
         [image]\nwidth = 24\nheight = 24\nbackground = [0.0, 0.0, 0.0]\n\
         [light]\ndirection = [0.0, 0.0, -1.0]\nambient = 0.2\n",
    );
    let mut seed = 7u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let z = 3.0 + 7.0 * (k as f64 + 0.5 + 0.3 * rnd()) / n as f64;
                let half = 0.3 * z;
                let x = half * (2.0 * (i as f64 + 0.5 + 0.3 * rnd()) / n as f64 - 1.0);
                let y = half * (2.0 * (j as f64 + 0.5 + 0.3 * rnd()) / n as f64 - 1.0);
                let _ = write!(
                    s,
                    "[[primitive]]\nkind = \"point\"\ncenter = [{x}, {y}, {z}]\nradius = 0.1\n"
                );
            }
        }
    }
    Scene::parse(&s, Path::new("spread.toml")).unwrap()
}

#[test]
fn subdivision_evaluates_less_than_the_march_on_spread_points() {
    let scene = spread_points(5);
    let opts = bench::Options::default();
    let (_, march) = bench::render(&scene, Method::March, &opts).unwrap();
    let (_, sub) = bench::render(&scene, Method::Subdivision, &opts).unwrap();
    let (_, bv) = bench::render(&scene, Method::RaysBv, &opts).unwrap();
    assert!(sub.pixels_hit > 0 && sub.pixels_hit == march.pixels_hit);
    assert!(
        sub.field_evals * 10 < march.field_evals,
        "subdivision {} vs march {}",
        sub.field_evals,
        march.field_evals
    );
    // Per-ray shells cut the march's work too, but pay a test per ray per shell.
    assert!(bv.field_evals * 10 < march.field_evals);
    assert_eq!(bv.shell_tests, 125 * 24 * 24);
}
