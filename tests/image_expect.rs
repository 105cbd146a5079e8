//! Image-level tests in the manner of fidget: tiny renders compared with committed
//! expectations in `tests/expected/`. `CONVPIPE_BLESS=1 cargo test --release --test
//! image_expect` rewrites them; review the diff of the text files before committing.
//!
//! To add a model's expectations, render a frame and call [`expect`] (or
//! `expect::check` with own tolerances) with a new name.

use convpipe::field::{Material, Primitive, Skeleton};
#[path = "common/expect.rs"]
mod expect;

use convpipe::frame::{Frame, Pixel};
use convpipe::reference;
use convpipe::scene::{CameraSpec, ImageSpec, Light, Projection, Scene};
use expect::Tolerance;
use glam::DVec3;
use std::path::{Path, PathBuf};

/// Where the expectations live.
fn expected_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/expected")
}

/// Check `frame` against `tests/expected/NAME.txt` with the default tolerances.
fn expect(name: &str, frame: &Frame) {
    expect_with(name, frame, &Tolerance::default());
}

/// Check `frame` against `tests/expected/NAME.txt`.
fn expect_with(name: &str, frame: &Frame, tol: &Tolerance) {
    if let Err(msg) = expect::check(&expected_dir(), name, frame, tol) {
        panic!("{msg}");
    }
}

const T: f64 = 0.5;

fn prim(skeleton: Skeleton, radius: f64, roundness: f64, color: [f64; 3]) -> Primitive {
    let m = Material {
        radius,
        roundness,
        color,
    };
    Primitive::new(skeleton.kind(), skeleton, m, T).expect("valid primitive")
}

fn scene(projection: Projection, eye: DVec3, primitives: Vec<Primitive>) -> Scene {
    Scene {
        name: "expect".into(),
        source: "expect.toml".into(),
        threshold: T,
        shell_cutoff: 0.01,
        blend_loss: convpipe::shell::overlap::BLEND_LOSS,
        camera: CameraSpec {
            projection,
            eye,
            target: DVec3::ZERO,
            up: DVec3::Y,
            fov_y_deg: 35.0,
            half_height: 1.2,
            near: 1.0,
            far: 12.0,
        },
        image: ImageSpec {
            width: 32,
            height: 32,
            background: [0.05, 0.05, 0.08],
        },
        light: Light {
            direction: DVec3::new(-0.4, 0.8, -0.6).normalize(),
            ambient: 0.15,
        },
        primitives,
        shells: Vec::new(),
        imports: Vec::new(),
    }
}

/// One point, orthographic: a disc.
pub fn point_ortho() -> Scene {
    let p = prim(
        Skeleton::Point {
            center: DVec3::ZERO,
        },
        0.8,
        1.0,
        [0.9, 0.6, 0.4],
    );
    scene(
        Projection::Orthographic,
        DVec3::new(0.0, 0.0, -5.0),
        vec![p],
    )
}

/// Two points and a segment blending, perspective.
pub fn blend() -> Scene {
    let prims = vec![
        prim(
            Skeleton::Point {
                center: DVec3::new(-0.7, 0.3, 0.0),
            },
            0.5,
            1.0,
            [0.9, 0.3, 0.3],
        ),
        prim(
            Skeleton::Point {
                center: DVec3::new(0.1, 0.5, 0.2),
            },
            0.35,
            0.6,
            [0.3, 0.9, 0.3],
        ),
        prim(
            Skeleton::Segment {
                a: DVec3::new(-0.2, -0.8, 0.0),
                b: DVec3::new(0.9, 0.2, 0.1),
            },
            0.25,
            1.2,
            [0.3, 0.4, 0.9],
        ),
    ];
    scene(Projection::Perspective, DVec3::new(0.5, 0.8, -5.0), prims)
}

/// A ring (arc), a triangle and a ball over a floor plane seen at a low angle.
pub fn floor() -> Scene {
    let prims = vec![
        prim(
            Skeleton::Plane {
                point: DVec3::new(0.0, -0.9, 0.0),
                normal: DVec3::Y,
            },
            0.1,
            1.0,
            [0.6, 0.6, 0.6],
        ),
        prim(
            Skeleton::Arc {
                center: DVec3::new(-0.5, 0.1, 0.0),
                normal: DVec3::new(0.2, 0.3, -1.0).normalize(),
                start: DVec3::new(0.0, 0.55, 0.165),
                angle: 2.0 * std::f64::consts::PI,
            },
            0.12,
            1.0,
            [0.9, 0.8, 0.2],
        ),
        prim(
            Skeleton::Triangle {
                vertices: [
                    DVec3::new(0.3, -0.4, 0.3),
                    DVec3::new(1.1, -0.2, 0.6),
                    DVec3::new(0.7, 0.7, 0.0),
                ],
            },
            0.1,
            0.8,
            [0.5, 0.3, 0.8],
        ),
        prim(
            Skeleton::Point {
                center: DVec3::new(0.2, -0.5, -0.6),
            },
            0.3,
            1.0,
            [0.9, 0.4, 0.2],
        ),
    ];
    scene(Projection::Perspective, DVec3::new(0.0, 0.3, -5.0), prims)
}

#[test]
fn reference_point_ortho() {
    expect(
        "reference_point_ortho",
        &reference::render(&point_ortho()).0,
    );
}

#[test]
fn reference_blend() {
    expect("reference_blend", &reference::render(&blend()).0);
}

#[test]
fn reference_floor() {
    expect("reference_floor", &reference::render(&floor()).0);
}

/// The harness itself: a frame matches its own text, and a changed frame fails with maps of
/// both and markers where they differ.
#[test]
fn the_harness_reports_a_readable_diff() {
    let frame = reference::render(&point_ortho()).0;
    let text = expect::to_text(&frame);
    let tol = Tolerance::default();
    assert!(expect::compare_text("self", &text, &frame, &tol).is_ok());
    let mut changed = frame.clone();
    let (w, h) = (changed.width, changed.height);
    *changed.at_mut(0, 0) = Pixel {
        t: 3.0,
        ..*frame.at(w / 2, h / 2)
    };
    *changed.at_mut(w / 2, h / 2) = Pixel::miss([0.0; 3]);
    changed.at_mut(w / 2 + 1, h / 2).t += 1e-3;
    let msg = expect::compare_text("changed", &text, &changed, &tol).unwrap_err();
    assert!(
        msg.contains("2 coverage") && msg.contains("1 depth"),
        "{msg}"
    );
    let rows: Vec<&str> = msg
        .lines()
        .filter(|l| l.split_whitespace().count() == 3)
        .collect();
    assert!(
        rows.iter()
            .any(|r| r.ends_with(&format!("+{}", ".".repeat(w as usize - 1)))),
        "{msg}"
    );
    assert!(msg.contains('-') && msg.contains('d') && msg.contains(expect::BLESS_ENV));
    // Within tolerances nothing fails; size changes and broken files are reported.
    let loose = Tolerance {
        depth_abs: 1.0,
        coverage: 2,
        ..tol
    };
    let mut near = frame.clone();
    near.at_mut(w / 2, h / 2).t += 1e-3;
    assert!(expect::compare_text("loose", &text, &near, &loose).is_ok());
    let small = Frame::new(2, 2, [0.0; 3]);
    assert!(
        expect::compare_text("size", &text, &small, &tol)
            .unwrap_err()
            .contains("32×32")
    );
    assert!(expect::compare_text("broken", "nonsense", &frame, &tol).is_err());
    assert!(expect::check(&expected_dir(), "../escape", &frame, &tol).is_err());
}
