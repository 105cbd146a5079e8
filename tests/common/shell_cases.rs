//! Primitives of every kind over a range of radius and roundness, and a scene to hold
//! them, shared by `tests/shell_conservative.rs` and `examples/shell_tightness.rs`.
//! Include it with `#[path = ...] mod shell_cases;`.

#![allow(dead_code)]

use convpipe::field::{Material, Primitive, Skeleton};
use convpipe::scene::{CameraSpec, ExplicitShell, ImageSpec, Light, Projection, Scene};
use glam::DVec3;
use std::path::PathBuf;

/// A scene of `primitives` and explicit `shells` seen from `-12 z`.
pub fn scene(
    primitives: Vec<Primitive>,
    shells: Vec<ExplicitShell>,
    threshold: f64,
    cutoff: f64,
) -> Scene {
    Scene {
        name: "test".into(),
        source: PathBuf::from("test.toml"),
        threshold,
        shell_cutoff: cutoff,
        blend_loss: convpipe::shell::overlap::BLEND_LOSS,
        camera: CameraSpec {
            projection: Projection::Perspective,
            eye: DVec3::new(0.0, 0.0, -12.0),
            target: DVec3::ZERO,
            up: DVec3::Y,
            fov_y_deg: 40.0,
            half_height: 2.0,
            near: 1.0,
            far: 30.0,
        },
        image: ImageSpec {
            width: 64,
            height: 64,
            background: [0.0; 3],
        },
        light: Light {
            direction: DVec3::Y,
            ambient: 0.1,
        },
        primitives,
        shells,
        imports: Vec::new(),
    }
}

/// A primitive of `sk` with radius `r` and roundness `b` at threshold `t`.
pub fn prim(sk: Skeleton, r: f64, b: f64, t: f64) -> Primitive {
    let m = Material {
        radius: r,
        roundness: b,
        color: [0.5; 3],
    };
    Primitive::new(sk.kind(), sk, m, t).unwrap()
}

/// An arc of `deg` degrees and radius `r`.
pub fn arc(deg: f64, r: f64) -> Skeleton {
    Skeleton::Arc {
        center: DVec3::new(0.1, -0.2, 0.3),
        normal: DVec3::new(0.0, 0.6, 0.8),
        start: DVec3::new(r, 0.0, 0.0),
        angle: deg.to_radians(),
    }
}

/// Every kind, with stiff (B = 0.05), medium and soft (B = 8) fields, long segments, big and
/// small triangles, arcs of 30°, 180°, 270° and 360°.
pub fn cases(materials: &[(f64, f64)]) -> Vec<(String, Skeleton, f64, f64)> {
    let seg = |l: f64| Skeleton::Segment {
        a: DVec3::new(-0.5 * l, 0.1, 0.0),
        b: DVec3::new(0.5 * l, -0.2, 0.3),
    };
    let tri = |k: f64| Skeleton::Triangle {
        vertices: [
            DVec3::new(0.1, 0.0, 0.2),
            DVec3::new(0.1 + k, 0.1 * k, 0.0),
            DVec3::new(0.3 * k, 0.8 * k, 0.2 * k),
        ],
    };
    let mut v = Vec::new();
    for &(r, b) in materials {
        v.push((
            "point".to_string(),
            Skeleton::Point {
                center: DVec3::new(0.3, 0.1, -0.2),
            },
            r,
            b,
        ));
        v.push(("segment".to_string(), seg(2.0), r, b));
        v.push(("long segment".to_string(), seg(12.0), r, b));
        v.push(("triangle".to_string(), tri(1.0), r, b));
        v.push(("big triangle".to_string(), tri(6.0), r, b));
        v.push(("small triangle".to_string(), tri(0.1), r, b));
        for deg in [30.0, 180.0, 270.0, 360.0] {
            v.push((format!("arc {deg}°"), arc(deg, 2.0), r, b));
        }
        v.push((
            "plane".to_string(),
            Skeleton::Plane {
                point: DVec3::new(0.0, -1.0, 0.0),
                normal: DVec3::new(0.0, 1.0, 0.2).normalize(),
            },
            r,
            b,
        ));
    }
    v
}
