//! No input makes convpipe panic.
//!
//! - Random scenes (every kind, extreme radii and roundness, huge and tiny coordinates,
//!   degenerate cameras, NaN and infinities, tiny images) go through the whole library:
//!   parse, shell check, golden, hardware and simulate. Each step either succeeds with a
//!   well-formed frame or returns an input error; none panics.
//! - Random hardware configurations (any widths, fraction bits, modes, levels,
//!   sub-intervals) do the same on a scene with every primitive kind.
//! - Malformed files through every command of the binary: exit code 2 and one line on
//!   stderr.
//! - Outputs are atomic: a finished run leaves no temporary file, and a run interrupted
//!   by SIGINT leaves no file under a target name.

use convpipe::check::check_shell;
use convpipe::hw::{self, HwConfig};
use convpipe::scene::Scene;
use convpipe::simulate::{SimulateOptions, simulate};
use convpipe::{Error, golden};
use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

mod common;

const BIN: &str = env!("CARGO_BIN_EXE_convpipe");

// ---------------------------------------------------------------------------------------
// Random scenes as TOML text.

/// A number as TOML writes it (`nan`, `inf`, `-inf` included).
fn toml_f64(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 { "inf".into() } else { "-inf".into() }
    } else {
        format!("{x:?}")
    }
}

fn toml_v3(v: [f64; 3]) -> String {
    format!(
        "[{}, {}, {}]",
        toml_f64(v[0]),
        toml_f64(v[1]),
        toml_f64(v[2])
    )
}

/// A coordinate: mostly ordinary, sometimes tiny, huge or at the 1e15 limit.
fn coord() -> impl Strategy<Value = f64> {
    prop_oneof![
        9 => -4.0..4.0f64,
        1 => Just(0.0),
        1 => prop::sample::select(vec![1e-12, -1e-9, 1e4, -1e4, 1e9, 1e15, -1e15]),
    ]
}

fn v3() -> impl Strategy<Value = [f64; 3]> {
    [coord(), coord(), coord()]
}

/// A direction: mostly any, sometimes an axis, rarely zero (which is invalid).
fn direction() -> impl Strategy<Value = [f64; 3]> {
    prop_oneof![
        12 => [-1.0..1.0f64, -1.0..1.0f64, -1.0..1.0f64],
        4 => prop::sample::select(vec![[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]]),
        1 => Just([0.0, 0.0, 0.0]),
    ]
}

/// `radius`: ordinary, or the extremes the format allows.
fn radius() -> impl Strategy<Value = f64> {
    prop_oneof![
        7 => 0.02..1.5f64,
        3 => prop::sample::select(vec![1e-9, 1e-6, 1e-2, 10.0, 1e6, 1e15]),
    ]
}

/// `roundness` B, the stiff (0.05) and soft (8) cases of the stress suite and beyond.
fn roundness() -> impl Strategy<Value = f64> {
    prop_oneof![
        1 => 0.3..3.0f64,
        1 => prop::sample::select(vec![1e-4, 0.01, 0.05, 1.0, 8.0, 100.0, 1e6]),
    ]
}

/// The largest coordinate magnitude of some points.
fn largest(points: &[[f64; 3]]) -> f64 {
    points.iter().flatten().fold(0.0, |m, x| m.max(x.abs()))
}

/// One `[[primitive]]` table of any kind. A third of the radii are a fraction (1e-7 to
/// 0.1) of the primitive's largest coordinate, so that huge coordinates also come with
/// radii the format admits there (a kernel of at least 1e-10 of them).
fn primitive() -> impl Strategy<Value = String> {
    let radius = prop_oneof![
        2 => radius().prop_map(|r| (r, false)),
        1 => (-7.0..-1.0f64).prop_map(|e| (10f64.powf(e), true)),
    ];
    let common = (
        radius,
        roundness(),
        [0.0..=1.0f64, 0.0..=1.0f64, 0.0..=1.0f64],
    );
    let kind = prop_oneof![
        3 => v3().prop_map(|c| (format!("kind = \"point\"\ncenter = {}", toml_v3(c)), largest(&[c]))),
        2 => (v3(), v3()).prop_map(|(a, b)| {
            (format!("kind = \"segment\"\na = {}\nb = {}", toml_v3(a), toml_v3(b)), largest(&[a, b]))
        }),
        2 => (v3(), 0usize..3, -3.0..3.0f64, 0.0..=360.0f64).prop_map(|(c, axis, r, angle)| {
            // An axis normal and a start perpendicular to it (r = 0: a point).
            let mut n = [0.0; 3];
            n[axis] = 1.0;
            let mut s = [0.0; 3];
            s[(axis + 1) % 3] = r;
            let text = format!(
                "kind = \"arc\"\ncenter = {}\nnormal = {}\nstart = {}\nangle_deg = {}",
                toml_v3(c),
                toml_v3(n),
                toml_v3(s),
                toml_f64(angle)
            );
            (text, largest(&[c]) + r.abs())
        }),
        2 => (v3(), v3(), v3()).prop_map(|(a, b, c)| {
            let text = format!(
                "kind = \"triangle\"\nvertices = [{}, {}, {}]",
                toml_v3(a),
                toml_v3(b),
                toml_v3(c)
            );
            (text, largest(&[a, b, c]))
        }),
        1 => (v3(), direction()).prop_map(|(p, n)| {
            (format!("kind = \"plane\"\npoint = {}\nnormal = {}", toml_v3(p), toml_v3(n)), largest(&[p]))
        }),
    ];
    (kind, common).prop_map(|((k, big), ((r, relative), b, c))| {
        let r = if relative { r * big.max(1.0) } else { r };
        format!(
            "[[primitive]]\n{k}\nradius = {}\nroundness = {}\ncolor = {}\n",
            toml_f64(r),
            toml_f64(b),
            toml_v3(c)
        )
    })
}

/// The `[camera]` table: ordinary or extreme (fov near 0 and 180°, near/far up to 1e9,
/// the eye anywhere, any view direction and up).
fn camera() -> impl Strategy<Value = String> {
    let near = prop_oneof![
        4 => 0.05..2.0f64,
        1 => prop::sample::select(vec![1e-9, 1e-4, 100.0]),
    ];
    let ratio = prop_oneof![
        4 => 2.0..50.0f64,
        1 => prop::sample::select(vec![1.0 + 1e-9, 1e5, 1e9]),
    ];
    let fov = prop_oneof![
        4 => 10.0..120.0f64,
        1 => prop::sample::select(vec![1e-6, 0.5, 179.9]),
    ];
    let half_height = prop_oneof![4 => 0.01..10.0f64, 1 => Just(1e-9), 1 => Just(1e15)];
    let eye = prop_oneof![4 => Just([0.0, 0.0, -6.0]), 3 => v3()];
    let look = prop_oneof![4 => Just([0.0, 0.0, 1.0]), 2 => direction()];
    let up = prop_oneof![4 => Just([0.0, 1.0, 0.0]), 1 => direction()];
    (any::<bool>(), eye, look, up, fov, half_height, near, ratio).prop_map(
        |(ortho, eye, look, up, fov, hh, near, ratio)| {
            let target = [eye[0] + look[0], eye[1] + look[1], eye[2] + look[2]];
            let proj = if ortho {
                format!(
                    "projection = \"orthographic\"\nhalf_height = {}",
                    toml_f64(hh)
                )
            } else {
                format!(
                    "projection = \"perspective\"\nfov_y_deg = {}",
                    toml_f64(fov)
                )
            };
            format!(
                "[camera]\n{proj}\neye = {}\ntarget = {}\nup = {}\nnear = {}\nfar = {}\n",
                toml_v3(eye),
                toml_v3(target),
                toml_v3(up),
                toml_f64(near),
                toml_f64(near * ratio)
            )
        },
    )
}

/// An optional explicit shell around primitive 0: an ellipsoid, or a random quadric
/// with a perturbation.
fn shell() -> impl Strategy<Value = String> {
    prop_oneof![
        3 => Just(String::new()),
        1 => (v3(), [radius(), radius(), radius()]).prop_map(|(c, r)| {
            format!(
                "[[shell]]\nprimitives = [0]\nbase = {{ kind = \"ellipsoid\", center = {}, radii = {} }}\n",
                toml_v3(c),
                toml_v3(r)
            )
        }),
        1 => prop::collection::vec(coord(), 10).prop_map(|a| {
            let c: Vec<String> = a.iter().map(|x| toml_f64(*x)).collect();
            format!(
                "[[shell]]\nprimitives = [0]\nbase = {{ kind = \"quadric\", coefficients = [{}] }}\n\
                 perturbations = [ {{ kind = \"ellipsoid\", center = [0.0, 0.0, 0.0], radii = [1.0, 1.0, 1.0] }} ]\n",
                c.join(", ")
            )
        }),
    ]
}

/// A whole scene file, valid but for accidents (a zero direction, a shell without
/// primitives); images are tiny so that every scene renders in milliseconds.
fn valid_scene_text() -> impl Strategy<Value = String> {
    (
        prop_oneof![4 => Just(0.5), 1 => prop::sample::select(vec![1e-9, 1e6])],
        prop_oneof![4 => Just(0.01), 1 => prop::sample::select(vec![1e-9, 0.999])],
        camera(),
        1u32..=4,
        1u32..=4,
        prop::collection::vec(primitive(), 0..5),
        shell(),
    )
        .prop_map(|(t, cut, cam, w, h, prims, shell)| {
            format!(
                "name = \"fuzz\"\nthreshold = {}\nshell_cutoff = {}\n\n{cam}\n[image]\nwidth = {w}\nheight = {h}\n\n{}\n{shell}",
                toml_f64(t),
                toml_f64(cut),
                prims.join("\n")
            )
        })
}

/// `text` with its `k`-th number (mod their count) replaced by `bad`.
fn corrupt(text: &str, k: usize, bad: &str) -> String {
    let is_delim = |c: char| " ,[]{}=\n".contains(c);
    let mut spans = Vec::new();
    let mut start = None;
    for (i, c) in text.char_indices().chain([(text.len(), '\n')]) {
        match (start, is_delim(c)) {
            (None, false) => start = Some(i),
            (Some(s), true) => {
                if text[s..i].parse::<f64>().is_ok() {
                    spans.push(s..i);
                }
                start = None;
            }
            _ => {}
        }
    }
    match spans.get(k % spans.len().max(1)) {
        Some(r) => format!("{}{bad}{}", &text[..r.start], &text[r.end..]),
        None => text.to_string(),
    }
}

/// Mostly valid scenes; a quarter with one number made invalid (not finite, zero,
/// negative, too large, a string, an array, past the size limits).
fn scene_text() -> impl Strategy<Value = String> {
    let bad = prop::sample::select(vec![
        "nan",
        "inf",
        "-inf",
        "0",
        "0.0",
        "-1",
        "-1e-300",
        "1e300",
        "2e15",
        "100000",
        "4294967296",
        "\"x\"",
        "[]",
        "[1.0]",
        "true",
    ]);
    (
        valid_scene_text(),
        prop::option::weighted(0.25, (any::<usize>(), bad)),
    )
        .prop_map(|(text, c)| match c {
            Some((k, bad)) => corrupt(&text, k, bad),
            None => text,
        })
}

/// Most generated scenes are valid, so the fuzz reaches the renderers.
#[test]
fn most_generated_scenes_are_valid() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let strategy = scene_text();
    let n = 400;
    let valid = (0..n)
        .filter(|_| {
            let text = strategy.new_tree(&mut runner).unwrap().current();
            Scene::parse(&text, Path::new("fuzz.toml")).is_ok()
        })
        .count();
    eprintln!("{valid} of {n} generated scenes are valid");
    assert!(
        valid * 2 > n,
        "only {valid} of {n} generated scenes are valid"
    );
}

// ---------------------------------------------------------------------------------------
// The pipeline every generated input goes through.

/// An error is an input error naming the source, one line, exit code 2.
fn assert_clean_error(e: &Error, source: &str) {
    let msg = e.to_string();
    assert_eq!(e.exit_code(), 2, "{msg}");
    assert!(
        msg.starts_with(source),
        "error does not name {source}: {msg}"
    );
    assert!(!msg.contains('\n'), "error spans lines: {msg:?}");
}

/// Frames have the scene's size, no NaN anywhere and colours in [0, 1]; with `in_range`,
/// every hit also lies between its ray's near and far planes.
fn assert_frame(frame: &convpipe::frame::Frame, scene: &Scene, model: &str, in_range: bool) {
    let (w, h) = (scene.image.width, scene.image.height);
    assert_eq!((frame.width, frame.height), (w, h), "{model}");
    assert_eq!(frame.pixels.len(), (w * h) as usize, "{model}");
    let cam = convpipe::camera::Camera::new(&scene.camera, w, h);
    for (k, p) in frame.pixels.iter().enumerate() {
        assert!(!p.t.is_nan(), "{model}: t is NaN");
        assert!(
            p.t.is_finite() || p.t == f64::INFINITY,
            "{model}: t = {}",
            p.t
        );
        assert!(!p.normal.is_nan(), "{model}: normal {:?}", p.normal);
        let rgb_ok = p.rgb.iter().all(|c| (0.0..=1.0).contains(c));
        assert!(rgb_ok, "{model}: rgb {:?}", p.rgb);
        if in_range && p.hit() {
            let ray = cam.ray(k as u32 % w, k as u32 / w);
            let slack = 1e-9 * ray.t_far.abs().max(1.0);
            assert!(
                p.t >= ray.t_near - slack && p.t <= ray.t_far + slack,
                "{model}: hit at t = {} outside [{}, {}]",
                p.t,
                ray.t_near,
                ray.t_far
            );
        }
    }
}

/// Load, check, render golden and hw, and simulate; every step succeeds or returns a
/// clean input error. `hw_in_range`: also hold the hardware's hits to the ray's range
/// (a format too narrow for the depth range gives wrong depths, not a panic).
fn pipeline(text: &str, cfg: &HwConfig, hw_in_range: bool) {
    let source = Path::new("fuzz.toml");
    let scene = match Scene::parse(text, source) {
        Ok(s) => s,
        Err(e) => return assert_clean_error(&e, "fuzz.toml"),
    };
    for shell in scene.shells() {
        let c = check_shell(&scene, &shell, 64, 1);
        assert!(c.violations <= c.samples, "{c:?}");
        assert!(!c.max_field_outside.is_nan(), "{c:?}");
    }
    match golden::render(&scene, &cfg.options()) {
        Ok((frame, _)) => assert_frame(&frame, &scene, "golden", true),
        Err(e) => assert_clean_error(&e, "fuzz.toml"),
    }
    let cfg_src = Path::new("fuzz-hw.toml");
    match hw::render(&scene, cfg, cfg_src, false) {
        Ok(r) => assert_frame(&r.frame, &scene, "hw", hw_in_range),
        Err(e) => assert_clean_error(&e, "fuzz"),
    }
    match simulate(&scene, cfg, cfg_src, &SimulateOptions::default()) {
        Ok(sim) => {
            assert_frame(&sim.golden, &scene, "simulate golden", true);
            assert_frame(&sim.hw.frame, &scene, "simulate hw", hw_in_range);
            assert!(sim.timing.cycles > 0 || scene.image.width * scene.image.height == 0);
        }
        Err(e) => assert_clean_error(&e, "fuzz"),
    }
}

/// At least `n` cases; more with `PROPTEST_CASES=N` for a longer campaign.
fn cases(n: u32) -> ProptestConfig {
    let d = ProptestConfig::default();
    ProptestConfig {
        cases: d.cases.max(n),
        max_shrink_iters: 64,
        ..d
    }
}

proptest! {
    #![proptest_config(cases(256))]

    /// Random scenes through load, check, golden, hw and simulate: no panic.
    #[test]
    fn random_scenes_never_panic(text in scene_text()) {
        pipeline(&text, &HwConfig::default_config(), true);
    }
}

// ---------------------------------------------------------------------------------------
// The fuzzer's saved cases.

/// The inputs of `robustness.proptest-regressions` (`cc HASH # shrinks to text = "…"`),
/// unescaped.
fn saved_cases() -> Vec<String> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/robustness.proptest-regressions");
    let text = std::fs::read_to_string(&path).unwrap();
    text.lines()
        .filter_map(|l| l.split_once("# shrinks to text = \""))
        .map(|(_, rest)| {
            let quoted = rest.strip_suffix('"').expect("a quoted string");
            let mut out = String::new();
            let mut it = quoted.chars();
            while let Some(c) = it.next() {
                if c != '\\' {
                    out.push(c);
                    continue;
                }
                match it.next() {
                    Some('n') => out.push('\n'),
                    Some('t') => out.push('\t'),
                    Some('r') => out.push('\r'),
                    Some(c @ ('"' | '\\' | '\'')) => out.push(c),
                    other => panic!("unexpected escape {other:?} in {path:?}"),
                }
            }
            out
        })
        .collect()
}

/// Every saved case runs clean, and where it renders no model hits a pixel where the
/// field says the surface is not (the arc case once read an infinite field everywhere and
/// hit every pixel): a saved scene loads and renders golden, hw and reference, or is
/// refused at load with one line; a saved configuration renders the every-kind scene.
#[test]
fn saved_cases_render_no_spurious_hit() {
    let cases = saved_cases();
    assert!(cases.len() >= 3, "{} saved cases", cases.len());
    for text in &cases {
        pipeline_checked(text);
    }
    // What the arc case rendered (every pixel hit, at any depth) is caught: its threshold
    // is refused at load now; within the limit, the same arc's field is nowhere near T.
    let arc = cases.iter().find(|c| c.contains("kind = \"arc\"")).unwrap();
    let e = Scene::parse(arc, Path::new("fuzz.toml")).unwrap_err();
    assert!(e.to_string().contains("threshold: 1e300"), "{e}");
    let scene = Scene::parse(
        &arc.replace("threshold = 1e300", "threshold = 1e280"),
        Path::new("fuzz.toml"),
    )
    .unwrap();
    let (mut frame, _) = golden::render(&scene, &HwConfig::default_config().options()).unwrap();
    assert_eq!(frame.pixels.iter().filter(|p| p.hit()).count(), 0);
    for (k, p) in frame.pixels.iter_mut().enumerate() {
        p.t = 1.0 + k as f64;
    }
    let bad = common::spurious_hits(&scene, &frame, 0.0);
    assert_eq!(bad.len(), frame.pixels.len(), "{bad:#?}");
}

/// [`pipeline`], and then the hits of the golden and reference frames (and the hardware's
/// on scenes under the default configuration) against the field.
fn pipeline_checked(text: &str) {
    let is_config = text.contains("[formats]");
    let (scene_text, cfg) = if is_config {
        match HwConfig::parse(text, Path::new("fuzz-hw.toml")) {
            Ok(c) => (ALL_KINDS, c),
            Err(e) => return assert_clean_error(&e, "fuzz-hw.toml"),
        }
    } else {
        (text, HwConfig::default_config())
    };
    pipeline(scene_text, &cfg, !is_config);
    let scene = match Scene::parse(scene_text, Path::new("fuzz.toml")) {
        Ok(s) => s,
        Err(e) => return assert_clean_error(&e, "fuzz.toml"),
    };
    let (golden, _) = golden::render(&scene, &cfg.options()).unwrap();
    let (reference, _) = convpipe::reference::render_with(&scene, &Default::default());
    let mut frames = vec![("golden", golden, 0.0), ("reference", reference, 0.0)];
    if !is_config {
        let hw = hw::render(&scene, &cfg, Path::new("fuzz-hw.toml"), false).unwrap();
        frames.push(("hw", hw.frame, 1e-3));
    }
    for (model, frame, rel) in frames {
        let bad = common::spurious_hits(&scene, &frame, rel);
        assert!(bad.is_empty(), "{model}: {bad:#?}\n{text}");
    }
}

// ---------------------------------------------------------------------------------------
// Random hardware configurations.

/// A format line: any widths and fraction bits the TOML types admit, any modes.
fn format_line() -> impl Strategy<Value = String> {
    (
        prop_oneof![3 => 8u32..=64, 1 => prop::sample::select(vec![0u32, 1, 2, 65, 200])],
        prop_oneof![3 => 0i32..=64, 1 => prop::sample::select(vec![-128i32, -20, 100, 127])],
        any::<bool>(),
        prop::sample::select(vec!["trn", "rnd", "rnd_conv"]),
        prop::sample::select(vec!["wrap", "sat"]),
    )
        .prop_map(|(bits, frac, signed, round, overflow)| {
            format!(
                "{{ bits = {bits}, frac = {frac}, signed = {signed}, round = \"{round}\", overflow = \"{overflow}\" }}"
            )
        })
}

/// The default configuration with its algorithm and format keys replaced.
fn config_text() -> impl Strategy<Value = String> {
    let levels = prop_oneof![3 => 1u32..=20, 1 => prop::sample::select(vec![0u32, 30, 31])];
    let sub = prop_oneof![3 => 1u32..=8, 1 => prop::sample::select(vec![0u32, 64, 65])];
    // Refinement settings stay where the worst case (2^max_refine splits per piece) is
    // affordable; see `tight_refinement_is_bounded_per_ray` for the rest.
    let tol = prop::sample::select(vec![1e-5, 1e-3, 0.5, 0.0, -1.0, f64::NAN, f64::INFINITY]);
    let refine = prop::sample::select(vec![0u32, 1, 6, 12, 25]);
    let widths = prop::sample::select(vec![0.5, 2.0, 1e9, 0.0, -1.0, f64::NAN, f64::INFINITY]);
    let root = prop::sample::select(vec![0u32, 1, 8, 24, 40, 41]);
    (
        (levels, sub, tol, refine, widths, root),
        (format_line(), format_line(), any::<bool>(), any::<bool>()),
    )
        .prop_map(
            |((levels, sub, tol, refine, widths, root), (coef, field, renorm, paper))| {
                let mut t = hw::config::DEFAULT_TOML.to_string();
                let mut set = |key: &str, value: String| {
                    let start = t
                        .lines()
                        .find(|l| l.starts_with(&format!("{key} =")))
                        .unwrap_or_else(|| panic!("default config has no `{key}`"))
                        .to_string();
                    t = t.replacen(&start, &format!("{key} = {value}"), 1);
                };
                set("levels", levels.to_string());
                set("subintervals", sub.to_string());
                set("refine_tol", toml_f64(tol));
                set("max_refine", refine.to_string());
                set("max_piece_widths", toml_f64(widths));
                set("root_levels", root.to_string());
                set("coefficient", coef);
                set("field", field);
                set("renormalize", renorm.to_string());
                set(
                    "envelope",
                    if paper { "\"paper\"" } else { "\"tight\"" }.into(),
                );
                t
            },
        )
}

/// Every primitive kind in a small view, for the configuration fuzz.
const ALL_KINDS: &str = r#"
name = "all kinds"
threshold = 0.5
[camera]
eye = [0.0, 1.0, -6.0]
target = [0.0, 0.0, 0.0]
fov_y_deg = 40.0
near = 1.0
far = 20.0
[image]
width = 5
height = 4
[[primitive]]
kind = "point"
center = [0.0, 0.5, 0.0]
radius = 0.5
[[primitive]]
kind = "segment"
a = [-1.0, 0.0, 0.0]
b = [1.0, 0.0, 0.0]
radius = 0.3
roundness = 0.05
[[primitive]]
kind = "arc"
center = [0.0, 0.0, 1.0]
normal = [0.0, 0.0, 1.0]
start = [1.0, 0.0, 0.0]
angle_deg = 270.0
radius = 0.2
roundness = 8.0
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
primitives = [0]
base = { kind = "ellipsoid", center = [0.0, 0.5, 0.0], radii = [1.5, 1.5, 1.5] }
perturbations = [ { kind = "ellipsoid", center = [0.0, 1.0, 0.0], radii = [1.0, 1.0, 1.0] } ]
"#;

proptest! {
    #![proptest_config(cases(128))]

    /// Random configurations: parse to a configuration or a clean error; a configuration
    /// that parses renders (hw and golden) and simulates without panic.
    #[test]
    fn random_configurations_never_panic(text in config_text()) {
        let cfg = match HwConfig::parse(&text, Path::new("fuzz-hw.toml")) {
            Ok(c) => c,
            Err(e) => return { assert_clean_error(&e, "fuzz-hw.toml"); Ok(()) },
        };
        pipeline(ALL_KINDS, &cfg, false);
    }
}

/// A valid configuration whose worst case is 2^24 adaptive splits per piece: the root
/// solver's refinement must be bounded per ray (bounded and counted); the per-ray
/// budget (`root_solver.ray_refine_budget`, 4096) caps it (unbounded, a 5×4 image ran for
/// minutes).
#[test]
fn tight_refinement_is_bounded_per_ray() {
    let text = hw::config::DEFAULT_TOML
        .replacen("refine_tol = 1e-3", "refine_tol = 1e-9", 1)
        .replacen("max_refine = 12", "max_refine = 24", 1);
    let cfg = HwConfig::parse(&text, Path::new("tight.toml")).unwrap();
    let scene = Scene::parse(ALL_KINDS, Path::new("all.toml")).unwrap();
    let (_, stats) = golden::render(&scene, &cfg.options()).unwrap();
    let pixels = u64::from(scene.image.width * scene.image.height);
    assert!(
        stats.extra["refinements"] <= pixels * 4096,
        "{:?}",
        stats.extra
    );
}

// ---------------------------------------------------------------------------------------
// The binary on malformed files.

/// A fresh directory for one test's files.
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("convpipe-robust-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

/// Exit code 2, one line `convpipe: ...` on stderr naming `what`, no panic.
fn assert_exit2(out: &Output, what: &str, context: &str) {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{context}: panic: {stderr}");
    assert_eq!(out.status.code(), Some(2), "{context}: stderr = {stderr}");
    let lines: Vec<&str> = stderr.lines().collect();
    if what.is_empty() {
        // clap's own usage errors span several lines; they still name no file.
        assert!(!lines.is_empty(), "{context}: nothing on stderr");
    } else {
        assert_eq!(lines.len(), 1, "{context}: want one line, got {stderr:?}");
        assert!(lines[0].starts_with("convpipe: "), "{context}: {stderr}");
        assert!(
            lines[0].contains(what),
            "{context}: `{what}` not named: {stderr}"
        );
    }
}

/// A small valid scene the malformed cases break.
const BASE: &str = r#"name = "base"
threshold = 0.5

[camera]
eye = [0.0, 0.0, -6.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov_y_deg = 40.0
near = 1.0
far = 20.0

[image]
width = 8
height = 6

[light]
direction = [-0.4, 0.8, -0.6]

[[primitive]]
kind = "plane"
point = [0.0, -1.0, 0.0]
normal = [0.0, 1.0, 0.0]
radius = 0.2

[[primitive]]
kind = "arc"
center = [0.0, 0.0, 0.0]
normal = [0.0, 0.0, 1.0]
start = [1.0, 0.0, 0.0]
angle_deg = 180.0
radius = 0.3
"#;

fn broken(from: &str, to: &str) -> String {
    assert_eq!(BASE.matches(from).count(), 1, "`{from}` must occur once");
    BASE.replacen(from, to, 1)
}

/// Each scene-reading command on `path`, with the outputs in `dir`.
fn every_command(path: &Path, dir: &Path) -> Vec<(String, Output)> {
    let p = path.to_str().unwrap();
    let out = |n: &str| dir.join(n).to_string_lossy().into_owned();
    let cmds: Vec<Vec<String>> = vec![
        vec!["check".into(), p.into(), "--samples".into(), "100".into()],
        vec!["field".into(), p.into(), "--at".into(), "0,0,0".into()],
        vec!["render".into(), p.into(), "-o".into(), out("r.png")],
        vec![
            "compare".into(),
            p.into(),
            "--a".into(),
            "golden".into(),
            "--b".into(),
            "reference".into(),
        ],
        vec!["simulate".into(), p.into(), "-o".into(), out("sim")],
    ];
    cmds.into_iter()
        .map(|c| {
            let args: Vec<&str> = c.iter().map(String::as_str).collect();
            (c.join(" "), run(&args))
        })
        .collect()
}

/// No file at all was written into `dir` (not even a temporary one).
fn assert_empty_dir(dir: &Path, context: &str) {
    let left: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name())
        .collect();
    assert!(left.is_empty(), "{context}: left {left:?}");
}

#[test]
fn malformed_files_exit_2_from_every_command() {
    let dir = temp_dir("malformed");
    let outs = temp_dir("malformed-out");
    // (name, text, what the message must name)
    let cases: Vec<(&str, String, &str)> = vec![
        (
            "bad_toml",
            broken("threshold = 0.5", "threshold = = 0.5"),
            "threshold",
        ),
        ("unclosed", broken("[image]", "[image"), "unclosed"),
        (
            "wrong_type",
            broken("width = 8", "width = \"eight\""),
            "image.width",
        ),
        (
            "float_size",
            broken("width = 8", "width = 8.5"),
            "image.width",
        ),
        (
            "short_vector",
            broken("eye = [0.0, 0.0, -6.0]", "eye = [0.0, -6.0]"),
            "camera.eye",
        ),
        (
            "table_as_number",
            broken("[light]\n", "light = 3\n[light2]\n"),
            "light",
        ),
        (
            "nan_threshold",
            broken("threshold = 0.5", "threshold = nan"),
            "threshold",
        ),
        (
            "nan_coordinate",
            broken("eye = [0.0, 0.0, -6.0]", "eye = [nan, 0.0, -6.0]"),
            "camera.eye",
        ),
        ("inf_far", broken("far = 20.0", "far = inf"), "camera.far"),
        (
            "neg_inf_radius",
            broken("radius = 0.3", "radius = -inf"),
            "primitive[1].radius",
        ),
        (
            "zero_width",
            broken("width = 8", "width = 0"),
            "image.width",
        ),
        (
            "negative_height",
            broken("height = 6", "height = -6"),
            "image.height",
        ),
        (
            "zero_radius",
            broken("radius = 0.2", "radius = 0.0"),
            "primitive[0].radius",
        ),
        (
            "negative_radius",
            broken("radius = 0.3", "radius = -0.3"),
            "primitive[1].radius",
        ),
        (
            "zero_fov",
            broken("fov_y_deg = 40.0", "fov_y_deg = 0.0"),
            "camera.fov_y_deg",
        ),
        (
            "zero_near",
            broken("near = 1.0", "near = 0.0"),
            "camera.near",
        ),
        (
            "far_before_near",
            broken("far = 20.0", "far = 0.5"),
            "camera",
        ),
        (
            "zero_plane_normal",
            broken("normal = [0.0, 1.0, 0.0]", "normal = [0.0, 0.0, 0.0]"),
            "primitive[0].normal",
        ),
        (
            "zero_arc_normal",
            broken("normal = [0.0, 0.0, 1.0]", "normal = [0.0, 0.0, 0.0]"),
            "primitive[1].normal",
        ),
        (
            "zero_light",
            broken(
                "direction = [-0.4, 0.8, -0.6]",
                "direction = [0.0, 0.0, 0.0]",
            ),
            "light.direction",
        ),
        (
            "zero_up",
            broken("up = [0.0, 1.0, 0.0]", "up = [0.0, 0.0, 0.0]"),
            "camera.up",
        ),
        (
            "huge_image",
            broken("width = 8\nheight = 6", "width = 100000\nheight = 100000"),
            "image",
        ),
        ("empty", String::new(), "empty"),
    ];
    for (name, text, what) in &cases {
        let path = dir.join(format!("{name}.toml"));
        std::fs::write(&path, text).unwrap();
        for (cmd, out) in every_command(&path, &outs) {
            assert_exit2(&out, what, &format!("{name}: {cmd}"));
        }
    }
    // Not text at all, a directory, a missing file.
    let binary = dir.join("binary.toml");
    std::fs::write(&binary, [0xffu8, 0xfe, 0x00, 0x80, b'\n']).unwrap();
    let subdir = dir.join("adir.toml");
    std::fs::create_dir_all(&subdir).unwrap();
    for p in [binary, subdir, dir.join("missing.toml")] {
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        for (cmd, out) in every_command(&p, &outs) {
            assert_exit2(&out, &name, &cmd);
        }
    }
    assert_empty_dir(&outs, "failed runs");
}

#[test]
fn huge_images_and_bad_options_exit_2() {
    let dir = temp_dir("options");
    let scene = dir.join("base.toml");
    std::fs::write(&scene, BASE).unwrap();
    let s = scene.to_str().unwrap();
    let png = dir.join("x.png");
    let o = png.to_str().unwrap();
    // A 100 000² image on the command line is refused by the option parser.
    for args in [
        vec![
            "render", s, "-o", o, "--width", "100000", "--height", "100000",
        ],
        vec!["render", s, "-o", o, "--width", "0"],
        vec!["render", s, "-o", o, "--height", "-3"],
        vec!["render", s, "-o", o, "--depth-levels", "0"],
        vec!["render", s, "-o", o, "--subintervals", "100000"],
        vec!["simulate", s, "-o", o, "--width", "70000"],
        vec!["compare", s, "--a", "golden", "--b", "nonsense"],
    ] {
        assert_exit2(&run(&args), "", &args.join(" "));
    }
    // Within the side limit but over the pixel limit, in the file: the scene check
    // refuses it.
    let wide = dir.join("wide.toml");
    let text = broken("width = 8\nheight = 6", "width = 65536\nheight = 65536");
    std::fs::write(&wide, text).unwrap();
    let args = ["render", wide.to_str().unwrap(), "-o", o];
    assert_exit2(&run(&args), "image", &args.join(" "));
    assert!(!png.exists());
}

/// `--width 65536 --height 65536` passes the option parser (each side is allowed); the
/// size overrides must obey the 2^28-pixel limit like the file's `[image]` (unchecked,
/// the render aborted allocating 240 GB).
#[test]
fn size_overrides_obey_the_pixel_limit() {
    let dir = temp_dir("override");
    let scene = dir.join("base.toml");
    std::fs::write(&scene, BASE).unwrap();
    let png = dir.join("x.png");
    for cmd in ["render", "simulate", "compare"] {
        let mut args = vec![cmd, scene.to_str().unwrap()];
        match cmd {
            "compare" => args.extend(["--a", "golden", "--b", "golden"]),
            _ => args.extend(["-o", png.to_str().unwrap()]),
        }
        args.extend(["--width", "65536", "--height", "65536"]);
        assert_exit2(&run(&args), "image", &args.join(" "));
    }
    assert!(!png.exists());
}

#[test]
fn malformed_hw_configurations_exit_2() {
    let dir = temp_dir("hwcfg");
    let scene = dir.join("base.toml");
    std::fs::write(&scene, BASE).unwrap();
    let base = hw::config::DEFAULT_TOML;
    let swap = |from: &str, to: &str| {
        assert_eq!(base.matches(from).count(), 1, "`{from}` must occur once");
        base.replacen(from, to, 1)
    };
    let cases = [
        ("syntax", swap("levels = 12", "levels = = 12"), "levels"),
        (
            "zero_bits",
            swap("bits = 48, frac = 40", "bits = 0, frac = 40"),
            "coefficient",
        ),
        (
            "wide_bits",
            swap("bits = 64, frac = 32", "bits = 65, frac = 32"),
            "field",
        ),
        (
            "byte_overflow",
            swap("bits = 64, frac = 32", "bits = 300, frac = 32"),
            "field",
        ),
        (
            "zero_levels",
            swap("levels = 12", "levels = 0"),
            "depth.levels",
        ),
        (
            "nan_tol",
            swap("refine_tol = 1e-3", "refine_tol = nan"),
            "refine_tol",
        ),
        (
            "bad_mode",
            swap(
                "frac = 32, overflow = \"sat\"",
                "frac = 32, overflow = \"clip\"",
            ),
            "formats.field.overflow",
        ),
        (
            "unknown_key",
            swap("[depth]", "[depth]\ndepht = 3"),
            "depth",
        ),
        (
            "zero_lanes",
            swap("lanes = 8", "lanes = 0"),
            "units.root_solver.lanes",
        ),
    ];
    let out = dir.join("out");
    for (name, text, what) in &cases {
        let cfg = dir.join(format!("{name}.toml"));
        std::fs::write(&cfg, text).unwrap();
        let args = [
            "simulate",
            scene.to_str().unwrap(),
            "--hw",
            cfg.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
        ];
        assert_exit2(&run(&args), what, name);
    }
    assert!(
        !out.exists(),
        "a failed simulate created its output directory"
    );
}

/// A million and one primitives: refused with exit code 2, not an abort. It parses a
/// 70 MB file (about 7 s and 3 GB on the CI machine), hence ignored by default.
#[test]
#[ignore = "70 MB of TOML, 3 GB of memory: run with --ignored"]
fn a_million_primitives_are_refused() {
    let dir = temp_dir("million");
    let mut text = BASE.split("[[primitive]]").next().unwrap().to_string();
    for i in 0..1_000_001u32 {
        text.push_str(&format!(
            "[[primitive]]\nkind = \"point\"\ncenter = [{}.0, 0.5, 0.25]\nradius = 0.1\n",
            i % 1000
        ));
    }
    let path = dir.join("million.toml");
    std::fs::write(&path, text).unwrap();
    let out = run(&["check", path.to_str().unwrap()]);
    assert_exit2(&out, "1000000", "a million and one primitives");
}

/// The image limit (2^28 pixels) admits frames that need ~15 GB (56 bytes a pixel):
/// such a render must fail cleanly rather than abort on allocation (the command line
/// reserves the frames fallibly first); run under a memory limit.
#[test]
fn a_frame_too_big_for_memory_is_an_error() {
    let dir = temp_dir("bigframe");
    let scene = dir.join("base.toml");
    std::fs::write(&scene, BASE).unwrap();
    let png = dir.join("x.png");
    let out = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "ulimit -v 4000000; exec {BIN} render {} -o {} --width 16384 --height 16384",
            scene.display(),
            png.display()
        ))
        .output()
        .unwrap();
    assert_exit2(&out, "image", "16384² under a 4 GB limit");
}

// ---------------------------------------------------------------------------------------
// Atomic outputs.

/// Names in `dir` (recursively) that are convpipe temporaries.
fn temporaries(dir: &Path) -> Vec<PathBuf> {
    let mut v = Vec::new();
    let Ok(rd) = std::fs::read_dir(dir) else {
        return v;
    };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            v.extend(temporaries(&p));
        } else if p.to_string_lossy().contains(".convpipe-tmp-") {
            v.push(p);
        }
    }
    v
}

#[test]
fn finished_runs_leave_complete_files_and_no_temporaries() {
    let dir = temp_dir("atomic");
    let scene = dir.join("base.toml");
    std::fs::write(&scene, BASE).unwrap();
    let s = scene.to_str().unwrap();
    let f = |n: &str| dir.join(n).to_string_lossy().into_owned();
    let runs: Vec<Vec<String>> = vec![
        vec![
            "render",
            s,
            "-o",
            &f("a.png"),
            "--depth",
            &f("a.pfm"),
            "--stats",
            &f("a.json"),
            "--cost",
            &f("c.png"),
        ]
        .into_iter()
        .map(String::from)
        .collect(),
        vec![
            "compare",
            s,
            "--a",
            "golden",
            "--b",
            "reference",
            "--json",
            &f("cmp.json"),
            "--diff",
            &f("diff.png"),
        ]
        .into_iter()
        .map(String::from)
        .collect(),
        vec!["check", s, "--samples", "200", "--json", &f("check.json")]
            .into_iter()
            .map(String::from)
            .collect(),
        vec!["simulate", s, "-o", &f("sim"), "--vcd", &f("sim.vcd")]
            .into_iter()
            .map(String::from)
            .collect(),
    ];
    for r in &runs {
        let args: Vec<&str> = r.iter().map(String::as_str).collect();
        let out = run(&args);
        assert_eq!(
            out.status.code(),
            Some(0),
            "{}: {}",
            r.join(" "),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    for png in [
        "a.png",
        "c.png",
        "diff.png",
        "sim/golden.png",
        "sim/hw.png",
        "sim/diff.png",
    ] {
        let bytes = std::fs::read(dir.join(png)).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{png} is not a PNG");
        assert!(
            bytes.ends_with(&[0xae, 0x42, 0x60, 0x82]),
            "{png} lacks its IEND chunk"
        );
    }
    for json in ["a.json", "cmp.json", "check.json", "sim/report.json"] {
        let text = std::fs::read_to_string(dir.join(json)).unwrap();
        serde_json::from_str::<serde_json::Value>(&text).unwrap_or_else(|e| panic!("{json}: {e}"));
    }
    let pfm = std::fs::read(dir.join("a.pfm")).unwrap();
    assert!(pfm.starts_with(b"Pf\n8 6\n"), "a.pfm header");
    assert!(pfm.len() >= 8 * 6 * 4, "a.pfm is short");
    assert_eq!(temporaries(&dir), Vec::<PathBuf>::new());
}

#[test]
fn an_unwritable_output_is_an_error_and_leaves_no_temporary() {
    let dir = temp_dir("unwritable");
    let scene = dir.join("base.toml");
    std::fs::write(&scene, BASE).unwrap();
    // The target is a directory; and its parent is a file.
    let target_dir = dir.join("taken.png");
    std::fs::create_dir_all(&target_dir).unwrap();
    let file = dir.join("plain");
    std::fs::write(&file, "x").unwrap();
    for o in [target_dir.clone(), file.join("x.png")] {
        let out = run(&["render", scene.to_str().unwrap(), "-o", o.to_str().unwrap()]);
        // The message names the target, or the parent that is in the way.
        assert_exit2(&out, &dir.display().to_string(), &o.display().to_string());
    }
    assert_eq!(temporaries(&dir), Vec::<PathBuf>::new());
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
}

/// Interrupt `args` with SIGINT as soon as `trigger` says so (polled every 0.2 ms, for
/// at most a minute); returns whether it was still running when interrupted.
fn interrupt(args: &[&str], trigger: impl Fn() -> bool) -> bool {
    let mut child = Command::new(BIN)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    let mut sent = false;
    while start.elapsed() < Duration::from_secs(60) {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if trigger() {
            let ok = Command::new("kill")
                .args(["-INT", &child.id().to_string()])
                .status()
                .unwrap()
                .success();
            sent = ok;
            break;
        }
        std::thread::sleep(Duration::from_micros(200));
    }
    if !sent {
        let _ = child.kill();
    }
    let status = child.wait().unwrap();
    sent && !status.success()
}

/// A render big enough to be interrupted while it computes.
fn big_render_args(scene: &Path, dir: &Path) -> Vec<String> {
    vec![
        "render".into(),
        scene.to_string_lossy().into_owned(),
        "-o".into(),
        dir.join("out.png").to_string_lossy().into_owned(),
        "--depth".into(),
        dir.join("out.pfm").to_string_lossy().into_owned(),
        "--width".into(),
        "1500".into(),
        "--height".into(),
        "1500".into(),
    ]
}

#[test]
fn sigint_while_rendering_leaves_no_files() {
    let dir = temp_dir("sigint-render");
    let scene = dir.join("base.toml");
    std::fs::write(&scene, BASE).unwrap();
    let out = temp_dir("sigint-render-out");
    let args = big_render_args(&scene, &out);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    // Interrupt once the process has run a little: it is then loading or rendering.
    let t0 = Instant::now();
    interrupt(&args, || t0.elapsed() > Duration::from_millis(150));
    assert_empty_dir(&out, "render interrupted while computing");
    let sim = dir.join("sim");
    let s = scene.to_str().unwrap();
    let t0 = Instant::now();
    interrupt(
        &[
            "simulate",
            s,
            "-o",
            sim.to_str().unwrap(),
            "--width",
            "900",
            "--height",
            "900",
        ],
        || t0.elapsed() > Duration::from_millis(150),
    );
    assert!(
        !sim.exists() || std::fs::read_dir(&sim).unwrap().next().is_none(),
        "simulate left files"
    );
}

/// SIGINT while an output is being written (its temporary exists) must leave neither
/// the target nor the temporary: the handler removes the registered temporaries and
/// exits 130.
#[test]
fn sigint_while_writing_leaves_no_temporaries() {
    let dir = temp_dir("sigint-write");
    let scene = dir.join("base.toml");
    std::fs::write(&scene, BASE).unwrap();
    let out = temp_dir("sigint-write-out");
    let args = big_render_args(&scene, &out);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let interrupted = interrupt(&args, || !temporaries(&out).is_empty());
    assert!(
        interrupted,
        "the render finished before a temporary appeared"
    );
    assert_eq!(temporaries(&out), Vec::<PathBuf>::new(), "temporaries left");
    // A target that exists is complete; the one being written does not exist.
    let png = out.join("out.png");
    if png.exists() {
        let bytes = std::fs::read(&png).unwrap();
        assert!(
            bytes.ends_with(&[0xae, 0x42, 0x60, 0x82]),
            "out.png is partial"
        );
    }
}
