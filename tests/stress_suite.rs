//! The stress suite (`scenes/stress/`): every case is there with
//! a header saying what it stresses, the suite runs through `convpipe::stability` without
//! an error or a panic, and the cases whose right answer is known exactly get it.

use convpipe::hw::HwConfig;
use convpipe::scene::Scene;
use convpipe::stability::{self, Measured, Options, Outcome, Row};
use std::path::{Path, PathBuf};

mod common;

fn suite_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/stress")
}

/// The stress cases, by file.
const CASES: &[&str] = &[
    "stiff.toml",
    "soft.toml",
    "tiny_far.toml",
    "near_far_1e5.toml",
    "grazing_segment.toml",
    "grazing_plane.toml",
    "coincident_1000.toml",
    "uniform_10k.toml",
    "near_plane_cross.toml",
    "eye_in_shell.toml",
    "eye_in_surface.toml",
    "image_1x1.toml",
    "image_1000x3.toml",
    "overlap_shells.toml",
    "empty_view.toml",
    "arc_thin_1e6.toml",
    "arc_thin_1e8.toml",
    "segment_thin_1e8.toml",
    "far_1e15.toml",
];

fn options(size: Option<(u32, u32)>) -> Options<'static> {
    Options {
        scenes_dir: suite_dir(),
        hw: HwConfig::default_config(),
        hw_source: PathBuf::from("hw_model/default.toml"),
        width: size.map(|s| s.0),
        height: size.map(|s| s.1),
        reference: convpipe::reference::Options::default(),
        progress: convpipe::progress::Progress::NONE,
    }
}

fn measured(row: &Row) -> &Measured {
    match &row.outcome {
        Outcome::Measured(m) => m,
        other => panic!("{}: {other:?}", row.file),
    }
}

#[test]
fn every_case_is_there_with_a_header_and_loads() {
    let files = stability::scene_files(&suite_dir()).unwrap();
    let names: Vec<String> = files
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    for c in CASES {
        assert!(names.iter().any(|n| n == c), "missing {c}");
    }
    for p in &files {
        let text = std::fs::read_to_string(p).unwrap();
        let header: Vec<&str> = text.lines().take_while(|l| l.starts_with('#')).collect();
        assert!(
            header.iter().any(|l| l.contains("Stress:")),
            "{}: no `# Stress: ...` header",
            p.display()
        );
        let scene = Scene::load(p).unwrap_or_else(|e| panic!("{e}"));
        assert!(scene.name.starts_with("Stress: "), "{}", p.display());
        // Modest default sizes keep the suite to minutes.
        assert!(
            scene.image.width * scene.image.height <= 128 * 128,
            "{}",
            p.display()
        );
    }
    let prims = |f: &str| Scene::load(&suite_dir().join(f)).unwrap().primitives.len();
    assert_eq!(prims("coincident_1000.toml"), 1000);
    assert_eq!(prims("uniform_10k.toml"), 10_000);
}

#[test]
fn the_generated_scenes_match_their_script() {
    let out = std::env::temp_dir().join(format!("convpipe-gen-stress-{}", std::process::id()));
    std::fs::create_dir_all(&out).unwrap();
    let status = std::process::Command::new("python3")
        .arg(suite_dir().join("gen_stress.py"))
        .arg(&out)
        .status();
    let Ok(status) = status else {
        eprintln!("python3 not found: skipping the regeneration check");
        return;
    };
    assert!(status.success());
    for f in ["coincident_1000.toml", "uniform_10k.toml"] {
        let fresh = std::fs::read_to_string(out.join(f)).unwrap();
        let committed = std::fs::read_to_string(suite_dir().join(f)).unwrap();
        assert!(
            fresh == committed,
            "{f} differs from gen_stress.py's output"
        );
    }
}

/// The whole suite at 10×10 (the reference is brute force): every scene runs, nothing
/// panics, and the table has one well-formed row per scene.
#[test]
fn the_suite_runs_and_tabulates_every_scene() {
    let suite = stability::run(&options(Some((10, 10)))).unwrap();
    assert_eq!(suite.rows.len(), CASES.len());
    assert_eq!(suite.broken(), 0, "{:#?}", suite.rows);
    let md = suite.markdown();
    let table: Vec<&str> = md.lines().filter(|l| l.starts_with('|')).collect();
    assert_eq!(table.len(), 2 + CASES.len(), "{md}");
    let columns = table[0].matches('|').count();
    for line in &table {
        assert_eq!(line.matches('|').count(), columns, "ragged row: {line}");
    }
    for r in &suite.rows {
        let m = measured(r);
        assert_eq!((m.width, m.height), (10, 10), "{}", r.file);
        assert!(md.contains(&format!("`{}`", r.file)));
    }
    // Nothing in view: no model hits anything.
    let empty = suite
        .rows
        .iter()
        .find(|r| r.file == "empty_view.toml")
        .unwrap();
    let m = measured(empty);
    assert_eq!(m.golden_vs_reference.pixels_both_hit, 0);
    assert_eq!(m.golden_vs_reference.coverage_mismatch, 0);
    assert_eq!(m.hw_vs_golden.coverage_mismatch, 0);
}

/// The cases with an exactly known answer, at their own sizes: the 1×1 and 1000×3
/// images keep their shape and agree with the reference; with the eye inside the solid
/// every model hits every pixel at the near plane.
#[test]
fn degenerate_images_and_the_eye_inside_agree_with_the_reference() {
    let opts = options(None);
    for (file, size) in [
        ("image_1x1.toml", (1, 1)),
        ("image_1000x3.toml", (1000, 3)),
        ("eye_in_surface.toml", (128, 128)),
    ] {
        let row = stability::run_scene(&suite_dir().join(file), &opts);
        let m = measured(&row);
        assert_eq!((m.width, m.height), size, "{file}");
        assert!(m.failures().is_empty(), "{file}: {:?}", m.failures());
        let g = &m.golden_vs_reference;
        assert!(g.pixels_both_hit > 0, "{file}: nothing hit");
    }
    let row = stability::run_scene(&suite_dir().join("eye_in_surface.toml"), &opts);
    let m = measured(&row);
    assert_eq!(m.golden_vs_reference.pixels_both_hit, 128 * 128);
    assert!(m.golden_vs_reference.depth_max_abs < 1e-9);
    assert_eq!(m.hw_vs_golden.pixels_both_hit, 128 * 128);
}

/// Blends at the format's default cutoff (1e-2): the truncations of the few shells that
/// meet where the surface lies share [`convpipe::shell::overlap::BLEND_LOSS`], and a
/// primitive cut off on a soft neighbour's surface cuts by that neighbour's softness
/// (before: near_plane_cross 56, eye_in_shell 43 LSB16 at 48², both from shells cut at
/// ε each, seen at grazing incidence and on a B = 3 floor).
#[test]
fn few_blending_shells_keep_golden_within_the_depth_bar() {
    let cfg = HwConfig::default_config();
    for file in ["near_plane_cross.toml", "eye_in_shell.toml"] {
        let scene = Scene::load(&suite_dir().join(file))
            .unwrap()
            .with_size(48, 48);
        let (g, _) = convpipe::golden::render(&scene, &cfg.options()).unwrap();
        let (r, _) = convpipe::reference::render_with(&scene, &Default::default());
        let c = convpipe::report::compare(&g, &r, scene.camera.far - scene.camera.near);
        assert!(c.pixels_both_hit > 100, "{file}: nothing hit");
        assert!(
            c.depth_p99_lsb16 <= stability::DEPTH_P99_LSB16_TOL,
            "{file}: depth p99 {} LSB16",
            c.depth_p99_lsb16
        );
        assert!(
            c.coverage_mismatch_frac <= stability::COVERAGE_TOL,
            "{file}: {} pixels of coverage differ",
            c.coverage_mismatch
        );
    }
}

/// `blend_loss` trades error for work: without the blend limit (`blend_loss = 1`) the
/// shells of blending primitives are narrower, so the frame takes fewer field
/// evaluations, and its depth error against the reference is larger (at 48²: fig8 2.6
/// against 11.6 LSB16, near_plane_cross 2.0 against 44).
#[test]
fn blend_loss_trades_depth_error_for_field_evaluations() {
    let cfg = HwConfig::default_config();
    let fig8 = suite_dir().join("../fig8.toml");
    for path in [fig8, suite_dir().join("near_plane_cross.toml")] {
        let base = Scene::load(&path).unwrap().with_size(48, 48);
        let (r, _) = convpipe::reference::render_with(&base, &Default::default());
        let run = |blend_loss: f64| {
            let mut scene = base.clone();
            scene.blend_loss = blend_loss;
            let (g, stats) = convpipe::golden::render(&scene, &cfg.options()).unwrap();
            let c = convpipe::report::compare(&g, &r, scene.camera.far - scene.camera.near);
            (c.depth_p99_lsb16, stats.field_evals)
        };
        let (tight_err, tight_work) = run(convpipe::shell::overlap::BLEND_LOSS);
        let (loose_err, loose_work) = run(1.0);
        let name = path.display();
        assert!(
            tight_work > loose_work,
            "{name}: {tight_work} vs {loose_work} field evaluations"
        );
        assert!(
            tight_err < loose_err,
            "{name}: {tight_err} vs {loose_err} LSB16"
        );
    }
}

/// The command writes the document atomically, exits 0 when every scene ran and 1 when
/// one could not (here: a scene that does not load), and refuses impossible sizes.
#[test]
fn the_command_writes_the_table_and_reports_broken_scenes() {
    let bin = env!("CARGO_BIN_EXE_convpipe");
    let dir = std::env::temp_dir().join(format!("convpipe-stability-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let scenes = dir.join("scenes");
    std::fs::create_dir_all(&scenes).unwrap();
    for f in ["image_1x1.toml", "empty_view.toml"] {
        std::fs::copy(suite_dir().join(f), scenes.join(f)).unwrap();
    }
    let out = dir.join("out.md");
    let run = |extra: &[&str]| {
        let mut args = vec!["stability", "--scenes", scenes.to_str().unwrap()];
        args.extend(["--out", out.to_str().unwrap()]);
        args.extend(extra);
        std::process::Command::new(bin)
            .args(&args)
            .output()
            .unwrap()
    };
    let o = run(&["--width", "4", "--height", "3"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let md = std::fs::read_to_string(&out).unwrap();
    assert!(md.starts_with("# Stability"));
    assert!(
        md.contains("| `image_1x1.toml` | 4×3 |") && md.contains("| `empty_view.toml` | 4×3 |")
    );
    assert!(
        md.contains("Nothing: every scene is within the tolerances."),
        "{md}"
    );

    std::fs::write(scenes.join("broken.toml"), "threshold = nan\n").unwrap();
    let o = run(&["--width", "4", "--height", "3"]);
    assert_eq!(o.status.code(), Some(1));
    let md = std::fs::read_to_string(&out).unwrap();
    assert!(md.contains("| `broken.toml` | error: "), "{md}");

    let o = run(&["--width", "65536", "--height", "65536"]);
    assert_eq!(o.status.code(), Some(2));
    let left: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains("convpipe-tmp"))
        .collect();
    assert!(left.is_empty(), "{left:?}");
}

/// The extremes of the closed forms at their own sizes: where the field cannot
/// reach `T` (thin arcs at `s·r` = 1e6 and 1e8 under `T` = 1e290, their rays 1.5 kernel
/// widths from the tube along it and past its end) no model hits anything, although
/// golden evaluates the field there; where it can (a segment of `s·l` = 1e8 seen end-on,
/// primitives at 9e14 with the smallest radii the format admits there) golden agrees with
/// the reference within the suite's tolerances. In every frame each hit is where the field
/// says the surface is.
#[test]
fn the_extremes_hit_only_where_the_field_reaches_the_threshold() {
    let cfg = HwConfig::default_config();
    for file in [
        "arc_thin_1e6.toml",
        "arc_thin_1e8.toml",
        "segment_thin_1e8.toml",
        "far_1e15.toml",
    ] {
        let scene = Scene::load(&suite_dir().join(file)).unwrap();
        let (g, stats) = convpipe::golden::render(&scene, &cfg.options()).unwrap();
        let (r, _) = convpipe::reference::render_with(&scene, &Default::default());
        let hw = convpipe::hw::render(&scene, &cfg, Path::new("default.toml"), false).unwrap();
        for (model, frame) in [("golden", &g), ("reference", &r)] {
            let bad = common::spurious_hits(&scene, frame, 0.0);
            assert!(bad.is_empty(), "{file}: {model}: {bad:#?}");
        }
        let hits = |f: &convpipe::frame::Frame| f.pixels.iter().filter(|p| p.hit()).count();
        let c = convpipe::report::compare(&g, &r, scene.camera.far - scene.camera.near);
        if file.starts_with("arc_thin") {
            assert!(stats.field_evals > 100_000, "{file}: {}", stats.field_evals);
            assert_eq!((hits(&g), hits(&r), hits(&hw.frame)), (0, 0, 0), "{file}");
        } else {
            assert!(c.pixels_both_hit > 500, "{file}: {c:?}");
            assert!(
                c.coverage_mismatch_frac <= stability::COVERAGE_TOL,
                "{file}: {c:?}"
            );
            assert!(
                c.depth_p99_lsb16 <= stability::DEPTH_P99_LSB16_TOL,
                "{file}: {c:?}"
            );
        }
    }
}
