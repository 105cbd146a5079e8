//! Comparison metrics on constructed frames, the file writers, and the `render` and
//! `compare` command lines.

use convpipe::frame::heat::{self, CostMetric};
use convpipe::frame::{Frame, Pixel, PixelCost, pfm, png, srgb};
use convpipe::report::{PSNR_CAP_DB, compare};
use glam::DVec3;
use std::path::PathBuf;
use std::process::Command;

/// A `w × h` frame whose pixels all hit at depth 5 facing the viewer, in mid grey.
fn solid(w: u32, h: u32) -> Frame {
    let mut f = Frame::new(w, h, [0.0; 3]);
    for p in &mut f.pixels {
        *p = Pixel {
            t: 5.0,
            normal: -DVec3::Z,
            rgb: [0.2, 0.2, 0.2],
            cost: PixelCost::default(),
        };
    }
    f
}

/// A fresh directory for one test's files.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("convpipe-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn identical_frames_have_no_error_and_capped_psnr() {
    let a = solid(10, 10);
    let c = compare(&a, &a.clone(), 19.0);
    assert_eq!(c.pixels, 100);
    assert_eq!(c.pixels_both_hit, 100);
    assert_eq!(c.coverage_mismatch, 0);
    assert_eq!(c.coverage_mismatch_frac, 0.0);
    assert_eq!(
        (c.depth_rmse, c.depth_p99_abs, c.depth_max_abs),
        (0.0, 0.0, 0.0)
    );
    assert_eq!((c.normal_mean_deg, c.normal_max_deg), (0.0, 0.0));
    assert_eq!(c.psnr_db, PSNR_CAP_DB);
    assert_eq!(c.depth_range, 19.0);
}

#[test]
fn one_flipped_pixel_is_one_coverage_mismatch_outside_the_depth_metrics() {
    let a = solid(8, 4);
    let mut b = a.clone();
    *b.at_mut(3, 2) = Pixel::miss([0.0; 3]);
    let c = compare(&a, &b, 10.0);
    assert_eq!(c.coverage_mismatch, 1);
    assert_eq!(c.coverage_mismatch_frac, 1.0 / 32.0);
    assert_eq!(c.pixels_both_hit, 31);
    assert_eq!(c.depth_max_abs, 0.0);
    // Grey 0.2 is sRGB 124 against a black miss: MSE = 3·124² / 96.
    let mse = 3.0 * 124.0f64.powi(2) / 96.0;
    assert!((c.psnr_db - 10.0 * (255.0f64.powi(2) / mse).log10()).abs() < 1e-9);
    assert_eq!(srgb::to_u8(0.2), 124);
}

#[test]
fn known_depth_offsets_give_known_rmse_and_percentiles() {
    let a = solid(10, 10);
    let mut b = a.clone();
    for (k, p) in b.pixels.iter_mut().enumerate() {
        p.t += 0.01 * (k + 1) as f64 * if k % 2 == 0 { 1.0 } else { -1.0 };
    }
    let c = compare(&a, &b, 65.535);
    let rmse = ((1..=100).map(|k| (0.01 * k as f64).powi(2)).sum::<f64>() / 100.0).sqrt();
    assert!((c.depth_rmse - rmse).abs() < 1e-12);
    // Nearest rank: the 99th smallest of 0.01, …, 1.00.
    assert!(
        (c.depth_p99_abs - 0.99).abs() < 1e-12,
        "{}",
        c.depth_p99_abs
    );
    assert!((c.depth_max_abs - 1.0).abs() < 1e-12);
    // One 16-bit LSB of a 65.535 range is 0.001.
    assert!((c.depth_p99_lsb16 - 990.0).abs() < 1e-6);
    assert_eq!(c.psnr_db, PSNR_CAP_DB, "depth does not change the colour");
}

#[test]
fn normal_angles_are_measured_in_degrees_over_common_hits() {
    let a = solid(5, 2);
    let mut b = a.clone();
    let ang = 10f64.to_radians();
    b.at_mut(1, 1).normal = DVec3::new(ang.sin(), 0.0, -ang.cos());
    let c = compare(&a, &b, 1.0);
    assert!((c.normal_max_deg - 10.0).abs() < 1e-9);
    assert!((c.normal_mean_deg - 1.0).abs() < 1e-9);
}

#[test]
fn comparison_serialises_every_metric() {
    let c = compare(&solid(2, 2), &solid(2, 2), 1.0);
    let v: serde_json::Value = serde_json::to_value(&c).unwrap();
    for k in [
        "pixels",
        "coverage_mismatch",
        "coverage_mismatch_frac",
        "depth_rmse",
        "depth_p99_abs",
        "depth_max_abs",
        "depth_range",
        "depth_p99_lsb16",
        "normal_mean_deg",
        "normal_max_deg",
        "psnr_db",
    ] {
        assert!(v[k].is_number(), "{k} missing or not a number");
    }
    assert!(c.table().lines().count() >= 11);
}

#[test]
fn pfm_round_trips_with_the_bottom_row_first_and_inf_for_misses() {
    let mut f = Frame::new(3, 2, [0.0; 3]);
    for (k, p) in f.pixels.iter_mut().enumerate() {
        if k != 4 {
            p.t = 1.5 + k as f64;
        }
    }
    let dir = scratch("pfm");
    let path = dir.join("depth.pfm");
    pfm::write_depth(&path, &f).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    let header = b"Pf\n3 2\n-1.0\n";
    assert_eq!(&bytes[..header.len()], header);
    assert_eq!(bytes.len(), header.len() + 6 * 4);
    let val = |k: usize| {
        let o = header.len() + 4 * k;
        f32::from_le_bytes(bytes[o..o + 4].try_into().unwrap())
    };
    // The file's first row is the frame's bottom row (pixels 3, 4, 5).
    assert_eq!([val(0), val(1), val(2)], [4.5, f32::INFINITY, 6.5]);
    assert_eq!([val(3), val(4), val(5)], [1.5, 2.5, 3.5]);
    let back = pfm::read(&path).unwrap();
    assert_eq!((back.width, back.height), (3, 2));
    assert_eq!(back.data, pfm::depth(&f));
    // Big-endian files (positive scale) read too; garbage does not.
    let mut be = b"Pf\n1 1\n1.0\n".to_vec();
    be.extend_from_slice(&2.25f32.to_be_bytes());
    assert_eq!(pfm::decode(&be).unwrap().data, vec![2.25]);
    assert!(pfm::decode(b"P6\n1 1\n255\nabc").is_err());
    assert!(pfm::decode(b"Pf\n2 2\n-1.0\n\0\0\0\0").is_err());
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn png_holds_the_srgb_encoded_image() {
    let mut f = solid(4, 3);
    f.at_mut(2, 1).rgb = [1.0, 0.0, 0.5];
    let dir = scratch("png");
    let path = dir.join("a.png");
    png::write_shaded(&path, &f).unwrap();
    let img = image::open(&path).unwrap().to_rgb8();
    assert_eq!(img.dimensions(), (4, 3));
    assert_eq!(img.get_pixel(2, 1).0, [255, 0, srgb::to_u8(0.5)]);
    assert_eq!(img.get_pixel(0, 0).0, [124; 3]);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn heat_maps_mark_cost_and_disagreement() {
    let mut f = solid(3, 1);
    for (k, p) in f.pixels.iter_mut().enumerate() {
        p.cost = PixelCost {
            tiles: k as u32,
            tests: 10 * k as u32,
            field_evals: 100 * k as u32,
        };
    }
    let rgb = heat::cost_rgb8(&f, CostMetric::Total);
    assert_eq!(&rgb[0..3], heat::ramp(0.0));
    assert_eq!(&rgb[6..9], heat::ramp(1.0));
    let mut b = f.clone();
    b.pixels[0] = Pixel::miss([0.0; 3]);
    b.pixels[2].t += 1e-2 * 7.0;
    let d = heat::diff_rgb8(&f, &b, 7.0);
    assert_eq!(&d[0..3], heat::ONLY_A);
    assert_eq!(
        &d[3..6],
        heat::ramp(0.1),
        "an exact match is the ramp's dark end"
    );
    assert_eq!(&d[6..9], heat::ramp(1.0), "1e-2 of the range tops the ramp");
    let dir = scratch("heat");
    heat::write_cost(&dir.join("c.png"), &f, CostMetric::FieldEvals).unwrap();
    heat::write_diff(&dir.join("d.png"), &f, &b, 7.0).unwrap();
    assert_eq!(
        image::open(dir.join("d.png"))
            .unwrap()
            .to_rgb8()
            .get_pixel(0, 0)
            .0,
        heat::ONLY_A
    );
    let _ = std::fs::remove_dir_all(dir);
}

const SCENE: &str = r#"
name = "cli test"
threshold = 0.5
shell_cutoff = 0.01

[camera]
projection = "perspective"
eye = [0.0, 0.0, -5.0]
target = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov_y_deg = 30.0
near = 1.0
far = 10.0

[image]
width = 64
height = 64
background = [0.0, 0.0, 0.0]

[light]
direction = [0.0, 0.0, -1.0]
ambient = 0.2

[[primitive]]
kind = "point"
center = [0.0, 0.0, 0.0]
radius = 0.8
color = [0.8, 0.4, 0.2]
"#;

fn convpipe(args: &[&str], dir: &std::path::Path) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_convpipe"))
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap()
}

#[test]
fn render_writes_every_requested_file() {
    let dir = scratch("cli-render");
    std::fs::write(dir.join("ball.toml"), SCENE).unwrap();
    let out = convpipe(
        &[
            "render",
            "ball.toml",
            "--model",
            "reference",
            "--width",
            "12",
            "--height",
            "10",
            "--depth",
            "d.pfm",
            "--stats",
            "s.json",
            "--cost",
            "c.png",
        ],
        &dir,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let img = image::open(dir.join("ball.png")).unwrap();
    assert_eq!(
        (img.width(), img.height()),
        (12, 10),
        "default output is <stem>.png"
    );
    let depth = pfm::read(&dir.join("d.pfm")).unwrap();
    assert_eq!((depth.width, depth.height), (12, 10));
    // The centre pixel looks at the ball's front, 5 − 0.8 ahead.
    let t = depth.data[5 * 12 + 6];
    assert!((t - 4.2).abs() < 0.05, "centre depth {t}");
    let stats: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("s.json")).unwrap()).unwrap();
    for k in [
        "tiles_visited",
        "envelope_tests",
        "depth_steps",
        "field_evals",
        "pixels_hit",
        "wall_ms",
    ] {
        assert!(stats[k].is_number(), "stats lack {k}");
    }
    assert!(stats["pixels_hit"].as_u64().unwrap() > 0);
    assert!(dir.join("c.png").exists());
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn compare_of_a_model_with_itself_is_exact() {
    let dir = scratch("cli-compare");
    std::fs::write(dir.join("ball.toml"), SCENE).unwrap();
    let out = convpipe(
        &[
            "compare",
            "ball.toml",
            "--a",
            "reference",
            "--b",
            "reference",
            "--width",
            "8",
            "--height",
            "8",
            "--json",
            "m.json",
        ],
        &dir,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(
        table.contains("coverage_mismatch") && table.contains("psnr_db"),
        "{table}"
    );
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("m.json")).unwrap()).unwrap();
    assert_eq!(m["pixels"], 64);
    assert_eq!(m["coverage_mismatch"], 0);
    assert_eq!(m["depth_max_abs"], 0.0);
    assert_eq!(m["psnr_db"], PSNR_CAP_DB);
    assert_eq!(m["a"], "reference");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn bad_input_exits_with_code_2() {
    let dir = scratch("cli-bad");
    for args in [
        &["render", "missing.toml"][..],
        &["render", "x.toml", "--width", "0"],
        &["render", "x.toml", "--model", "nonsense"],
        &[
            "compare",
            "missing.toml",
            "--a",
            "golden",
            "--b",
            "reference",
        ],
    ] {
        let out = convpipe(args, &dir);
        assert_eq!(
            out.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(!out.stderr.is_empty());
    }
    let _ = std::fs::remove_dir_all(dir);
}
