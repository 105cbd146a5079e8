//! The binary on bad input: every malformed scene gives exit code 2 and one line on stderr
//! naming the file and the field, never a panic; `field` prints parseable JSON with the
//! contract's keys; `check` fails on a shell that is too small.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_convpipe");

/// A valid scene with all five kinds and one explicit shell, which the cases break one
/// field at a time. Primitive indices: 0 point, 1 segment, 2 arc, 3 triangle, 4 plane.
const GOOD: &str = r#"
name = "cli input"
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
width = 64
height = 48
background = [0.05, 0.05, 0.08]

[light]
direction = [-0.4, 0.8, -0.6]
ambient = 0.15

[[primitive]]
kind = "point"
center = [0.0, 0.5, 0.0]
radius = 0.5
roundness = 1.0

[[primitive]]
kind = "segment"
a = [-1.0, 0.0, 0.0]
b = [1.0, 0.0, 0.0]
radius = 0.3

[[primitive]]
kind = "arc"
center = [0.0, 0.0, 1.0]
normal = [0.0, 0.0, 1.0]
start = [1.0, 0.0, 0.0]
angle_deg = 270.0
radius = 0.2

[[primitive]]
kind = "triangle"
vertices = [[-1.0, -1.0, 0.5], [1.0, -1.0, 0.5], [0.0, 0.2, 0.8]]
radius = 0.1

[[primitive]]
kind = "plane"
point = [0.0, -2.0, 0.0]
normal = [0.0, 1.0, 0.0]
radius = 0.1

[[shell]]
primitives = [0, 1]
base = { kind = "ellipsoid", center = [0.0, 0.2, 0.0], radii = [2.0, 1.5, 1.5] }
perturbations = [ { kind = "ellipsoid", center = [0.0, 0.6, 0.0], radii = [1.0, 1.0, 1.0] } ]
"#;

/// A fresh directory for this test's files.
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("convpipe-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

/// `GOOD` with `from` replaced by `to`, which must occur exactly once.
fn variant(from: &str, to: &str) -> String {
    assert_eq!(GOOD.matches(from).count(), 1, "`{from}` must occur once");
    GOOD.replacen(from, to, 1)
}

/// 1-based line of the first occurrence of `needle`.
fn line_of(text: &str, needle: &str) -> usize {
    text[..text.find(needle).unwrap()].matches('\n').count() + 1
}

/// Asserts the input-error contract and returns the stderr line.
fn assert_input_error(out: &Output, file: &str, field: &str) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{file}: stderr = {stderr}");
    assert!(!stderr.contains("panicked"), "{file}: panic: {stderr}");
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 1, "{file}: want one line, got {stderr:?}");
    assert!(lines[0].contains(file), "{file}: file not named: {stderr}");
    if !field.is_empty() {
        assert!(
            lines[0].contains(&format!(" {field}: ")),
            "{file}: field `{field}` not named: {stderr}"
        );
    }
    assert!(out.stdout.is_empty(), "{file}: printed on stdout too");
    lines[0].to_string()
}

#[test]
fn good_scene_passes_validation() {
    let dir = temp_dir("good");
    let p = write(&dir, "good.toml", GOOD);
    let out = run(&["field", p.to_str().unwrap(), "--at", "0,0,0"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn malformed_scenes_exit_2_with_one_line_naming_the_field() {
    let dir = temp_dir("bad");
    // (file stem, broken text, field path the message must name, a word it must contain)
    let syntax_line = format!("line {}", line_of(GOOD, "radius = 0.3"));
    let cases: Vec<(&str, String, &str, &str)> = vec![
        (
            "syntax",
            variant("radius = 0.3", "radius = 0.3.0"),
            "primitive[1].radius",
            &syntax_line,
        ),
        (
            "wrong_type",
            variant("radius = 0.3", "radius = \"thick\""),
            "primitive[1].radius",
            "expected a number",
        ),
        (
            "missing_key",
            variant("near = 1.0\n", ""),
            "camera.near",
            "missing",
        ),
        (
            "missing_table",
            variant(
                "[image]\nwidth = 64\nheight = 48\nbackground = [0.05, 0.05, 0.08]\n",
                "",
            ),
            "image",
            "missing",
        ),
        (
            "unknown_key",
            variant("radius = 0.2", "radius = 0.2\ncolour = [1.0, 0.0, 0.0]"),
            "primitive[2].colour",
            "unknown field",
        ),
        (
            "unknown_top_key",
            variant(
                "shell_cutoff = 0.01",
                "shell_cutoff = 0.01\nthreshhold = 2.0",
            ),
            "threshhold",
            "unknown field",
        ),
        (
            "nan",
            variant("center = [0.0, 0.5, 0.0]", "center = [0.0, nan, 0.0]"),
            "primitive[0].center[1]",
            "finite",
        ),
        (
            "inf",
            variant("threshold = 0.5", "threshold = inf"),
            "threshold",
            "finite",
        ),
        (
            "negative_radius",
            variant("radius = 0.3", "radius = -1.0"),
            "primitive[1].radius",
            "> 0",
        ),
        (
            "zero_roundness",
            variant("roundness = 1.0", "roundness = 0.0"),
            "primitive[0].roundness",
            "> 0",
        ),
        (
            "zero_normal",
            variant("normal = [0.0, 1.0, 0.0]", "normal = [0.0, 0.0, 0.0]"),
            "primitive[4].normal",
            "zero",
        ),
        (
            "kernel_too_narrow",
            variant("radius = 0.5\n", "radius = 1e-61\n"),
            "primitive[0].radius",
            "outside [1e-60, 1e60]",
        ),
        (
            "kernel_too_wide",
            variant("roundness = 1.0", "roundness = 1e61"),
            "primitive[0].radius",
            "outside [1e-60, 1e60]",
        ),
        (
            "kernel_too_narrow_for_the_coordinates",
            variant("a = [-1.0, 0.0, 0.0]", "a = [-1e12, 0.0, 0.0]"),
            "primitive[1].radius",
            "at most 1e10",
        ),
        (
            "field_too_large",
            variant("threshold = 0.5", "threshold = 1e300"),
            "threshold",
            "at most 1e300",
        ),
        (
            "closed_form_overflows",
            variant(
                "[0.0, 0.2, 0.8]]\nradius = 0.1",
                "[0.0, 0.2, 0.8]]\nradius = 1e14\nroundness = 10.0",
            )
            .replacen("threshold = 0.5", "threshold = 1e250", 1),
            "threshold",
            "overflows primitive[3]'s closed form",
        ),
        (
            "arc_not_perpendicular",
            variant("start = [1.0, 0.0, 0.0]", "start = [1.0, 0.0, 0.5]"),
            "primitive[2].start",
            "perpendicular",
        ),
        (
            "arc_angle",
            variant("angle_deg = 270.0", "angle_deg = 400.0"),
            "primitive[2].angle_deg",
            "360",
        ),
        (
            "near_ge_far",
            variant("far = 20.0", "far = 1.0"),
            "camera.far",
            "greater",
        ),
        (
            "near_zero",
            variant("near = 1.0", "near = 0.0"),
            "camera.near",
            "> 0",
        ),
        (
            "eye_is_target",
            variant("eye = [0.0, 0.0, -6.0]", "eye = [0.0, 0.0, 0.0]"),
            "camera.target",
            "differ",
        ),
        (
            "up_parallel",
            variant("up = [0.0, 1.0, 0.0]", "up = [0.0, 0.0, 2.0]"),
            "camera.up",
            "parallel",
        ),
        (
            "fov",
            variant("fov_y_deg = 40.0", "fov_y_deg = 180.0"),
            "camera.fov_y_deg",
            "(0, 180)",
        ),
        (
            "image_zero_wide",
            variant("width = 64", "width = 0"),
            "image.width",
            ">= 1",
        ),
        (
            "image_too_big",
            variant("width = 64\nheight = 48", "width = 65536\nheight = 65536"),
            "image",
            "2^28",
        ),
        (
            "image_side_too_big",
            variant("width = 64", "width = 70000"),
            "image.width",
            "65536",
        ),
        (
            "shell_index_out_of_range",
            variant("primitives = [0, 1]", "primitives = [0, 7]"),
            "shell[0].primitives[1]",
            "out of range",
        ),
        (
            "shell_index_negative",
            variant("primitives = [0, 1]", "primitives = [-1, 1]"),
            "shell[0].primitives[0]",
            "out of range",
        ),
        (
            "shell_radius",
            variant("radii = [2.0, 1.5, 1.5]", "radii = [2.0, 1.5, -1.5]"),
            "shell[0].base.radii[2]",
            "> 0",
        ),
        (
            "shell_axes",
            variant(
                "radii = [2.0, 1.5, 1.5] }",
                "radii = [2.0, 1.5, 1.5], axes = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 0.0, 1.0]] }",
            ),
            "shell[0].base.axes[2]",
            "perpendicular",
        ),
        (
            "shell_quadric_nan",
            variant(
                "{ kind = \"ellipsoid\", center = [0.0, 0.6, 0.0], radii = [1.0, 1.0, 1.0] }",
                "{ kind = \"quadric\", coefficients = [-1.0, -1.0, -1.0, 0.0, 0.0, 0.0, 0.0, nan, 0.0, 1.0] }",
            ),
            "shell[0].perturbations[0].coefficients[7]",
            "finite",
        ),
        (
            "perturbation_without_kind",
            variant(
                "{ kind = \"ellipsoid\", center = [0.0, 0.6, 0.0], radii = [1.0, 1.0, 1.0] }",
                "{ center = [0.0, 0.6, 0.0], radii = [1.0, 1.0, 1.0] }",
            ),
            "shell[0].perturbations[0].kind",
            "missing",
        ),
        (
            "primitive_in_two_shells",
            format!(
                "{GOOD}\n[[shell]]\nprimitives = [1]\nbase = {{ kind = \"ellipsoid\", center = [0.0, 0.0, 0.0], radii = [1.0, 1.0, 1.0] }}\n"
            ),
            "shell[1].primitives[0]",
            "already in shell[0]",
        ),
        (
            "unknown_kind",
            variant("kind = \"triangle\"", "kind = \"blob\""),
            "primitive[3].kind",
            "unknown kind",
        ),
        (
            "key_of_other_kind",
            variant("kind = \"point\"", "kind = \"point\"\na = [0.0, 0.0, 0.0]"),
            "primitive[0].a",
            "takes no",
        ),
        (
            "vertex_nan",
            variant("[0.0, 0.2, 0.8]", "[0.0, 0.2, nan]"),
            "primitive[3].vertices[2][2]",
            "finite",
        ),
        (
            "vertex_count",
            variant(", [0.0, 0.2, 0.8]]", "]"),
            "primitive[3].vertices",
            "length 3",
        ),
        (
            "ambient",
            variant("ambient = 0.15", "ambient = 2.0"),
            "light.ambient",
            "[0, 1]",
        ),
        (
            "shell_cutoff",
            variant("shell_cutoff = 0.01", "shell_cutoff = 1.0"),
            "shell_cutoff",
            "(0, 1)",
        ),
        (
            "blend_loss",
            variant(
                "shell_cutoff = 0.01",
                "shell_cutoff = 0.01\nblend_loss = 0.0",
            ),
            "blend_loss",
            "(0, 1]",
        ),
        (
            "blend_loss_nan",
            variant(
                "shell_cutoff = 0.01",
                "shell_cutoff = 0.01\nblend_loss = nan",
            ),
            "blend_loss",
            "finite",
        ),
    ];
    for (stem, text, field, word) in &cases {
        let name = format!("{stem}.toml");
        let p = write(&dir, &name, text);
        for cmd in ["check", "field"] {
            let mut args = vec![cmd, p.to_str().unwrap()];
            if cmd == "field" {
                args.extend(["--at", "0,0,0"]);
            }
            let line = assert_input_error(&run(&args), &name, field);
            assert!(line.contains(word), "{name}: `{word}` not in: {line}");
        }
    }
}

#[test]
fn missing_file_and_bad_options_exit_2_in_one_line() {
    let dir = temp_dir("opts");
    let missing = dir.join("nope.toml");
    assert_input_error(&run(&["check", missing.to_str().unwrap()]), "nope.toml", "");
    let good = write(&dir, "good.toml", GOOD);
    for at in ["1,2", "1,x,3", "1,2,inf"] {
        let out = run(&["field", good.to_str().unwrap(), "--at", at]);
        assert_input_error(&out, "<command line>", "--at");
    }
    let out = run(&["check", good.to_str().unwrap(), "--samples", "0"]);
    assert_input_error(&out, "<command line>", "--samples");
}

#[test]
fn field_prints_the_contract_json() {
    let dir = temp_dir("field");
    let p = write(&dir, "good.toml", GOOD);
    let out = run(&["field", p.to_str().unwrap(), "--at", "0.3,-0.2,0.1"]);
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let value = v["value"].as_f64().unwrap();
    let grad: Vec<f64> = v["gradient"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(grad.len(), 3);
    let prims = v["primitives"].as_array().unwrap();
    let kinds = ["point", "segment", "arc", "triangle", "plane"];
    assert_eq!(prims.len(), kinds.len());
    let (mut sum, mut gsum) = (0.0, [0.0; 3]);
    for (i, p) in prims.iter().enumerate() {
        assert_eq!(p["index"].as_u64(), Some(i as u64));
        assert_eq!(p["kind"].as_str(), Some(kinds[i]));
        let f = p["value"].as_f64().unwrap();
        assert!(
            f > 0.0,
            "primitive {i}: the Cauchy kernel is positive everywhere"
        );
        sum += f;
        let g = p["gradient"].as_array().unwrap();
        assert_eq!(g.len(), 3);
        for (acc, x) in gsum.iter_mut().zip(g) {
            *acc += x.as_f64().unwrap();
        }
    }
    assert!((sum - value).abs() <= 1e-12 * value.abs());
    for (s, g) in gsum.iter().zip(&grad) {
        assert!((s - g).abs() <= 1e-12 * (1.0 + g.abs()));
    }
    // The same numbers as the library's.
    let scene = convpipe::scene::Scene::parse(GOOD, Path::new("good.toml")).unwrap();
    let (f, g) = scene.field_grad(glam::DVec3::new(0.3, -0.2, 0.1));
    assert!((f - value).abs() <= 1e-12 * f.abs());
    for (a, b) in g.to_array().iter().zip(&grad) {
        assert!((a - b).abs() <= 1e-12 * (1.0 + g.length()));
    }
}

#[test]
fn check_reports_a_too_small_explicit_shell() {
    let dir = temp_dir("check");
    // The base ellipsoid cuts through the point's sphere of radius 0.5 and the segment.
    let small = variant(
        "base = { kind = \"ellipsoid\", center = [0.0, 0.2, 0.0], radii = [2.0, 1.5, 1.5] }\nperturbations = [ { kind = \"ellipsoid\", center = [0.0, 0.6, 0.0], radii = [1.0, 1.0, 1.0] } ]",
        "base = { kind = \"ellipsoid\", center = [0.0, 0.3, 0.0], radii = [0.5, 0.4, 0.4] }",
    );
    let p = write(&dir, "small.toml", &small);
    let json = dir.join("small.json");
    let out = run(&[
        "check",
        p.to_str().unwrap(),
        "--samples",
        "20000",
        "--json",
        json.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    assert!(stdout.contains("FAIL"), "{stdout}");
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(v["ok"].as_bool(), Some(false));
    let shell0 = &v["shells"][0];
    assert_eq!(shell0["primitives"], serde_json::json!([0, 1]));
    assert!(shell0["violations"].as_u64().unwrap() > 0);
    assert!(shell0["max_field_outside"].as_f64().unwrap() >= 1.0);
    // Only the broken shell fails: the automatic shells of the other three pass.
    let shells = v["shells"].as_array().unwrap();
    assert_eq!(shells.len(), 4);
    for s in &shells[1..] {
        assert_eq!(s["violations"].as_u64(), Some(0), "{s}");
    }
}

#[test]
fn check_passes_a_generous_shell_and_writes_json() {
    let dir = temp_dir("check_ok");
    let p = write(&dir, "good.toml", GOOD);
    let json = dir.join("out/report.json");
    let out = run(&[
        "check",
        p.to_str().unwrap(),
        "--samples",
        "20000",
        "--json",
        json.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}");
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(v["ok"].as_bool(), Some(true));
    assert_eq!(v["total_violations"].as_u64(), Some(0));
    for s in v["shells"].as_array().unwrap() {
        assert_eq!(s["samples"].as_u64(), Some(20000));
    }
}
