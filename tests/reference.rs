//! The reference renderer on cases with a known answer, and its march against a brute-force
//! scan of the same field.

use convpipe::arith::V3;
use convpipe::camera::Camera;
use convpipe::field::{Material, Primitive, Skeleton};
use convpipe::frame::Frame;
use convpipe::reference::{self, BISECTION_TOL, Options};
use convpipe::scene::{CameraSpec, ImageSpec, Light, Projection, Scene};
use glam::DVec3;
use rayon::prelude::*;

const T: f64 = 0.5;

fn prim(skeleton: Skeleton, radius: f64, roundness: f64, color: [f64; 3]) -> Primitive {
    let m = Material {
        radius,
        roundness,
        color,
    };
    Primitive::new(skeleton.kind(), skeleton, m, T).expect("valid primitive")
}

fn point(center: DVec3, radius: f64, roundness: f64) -> Primitive {
    prim(
        Skeleton::Point { center },
        radius,
        roundness,
        [0.9, 0.5, 0.3],
    )
}

/// A scene looking from `eye` at the origin, `near = 1`, `far = 10`.
fn scene(projection: Projection, eye: DVec3, primitives: Vec<Primitive>, size: u32) -> Scene {
    Scene {
        name: "test".into(),
        source: "test.toml".into(),
        threshold: T,
        shell_cutoff: 0.01,
        blend_loss: convpipe::shell::overlap::BLEND_LOSS,
        camera: CameraSpec {
            projection,
            eye,
            target: DVec3::ZERO,
            up: DVec3::Y,
            fov_y_deg: 30.0,
            half_height: 1.0,
            near: 1.0,
            far: 10.0,
        },
        image: ImageSpec {
            width: size,
            height: size,
            background: [0.0, 0.0, 0.1],
        },
        light: Light {
            direction: DVec3::new(0.3, 0.5, -1.0).normalize(),
            ambient: 0.2,
        },
        primitives,
        shells: Vec::new(),
        imports: Vec::new(),
    }
}

fn depth_range(s: &Scene) -> f64 {
    s.camera.far - s.camera.near
}

#[test]
fn a_point_seen_orthographically_is_the_sphere_of_radius_r() {
    let eye = DVec3::new(0.0, 0.0, -5.0);
    for (radius, roundness) in [(0.6, 1.0), (0.6, 0.4), (0.45, 2.5)] {
        let s = scene(
            Projection::Orthographic,
            eye,
            vec![point(DVec3::ZERO, radius, roundness)],
            24,
        );
        let (frame, stats) = reference::render(&s);
        let cam = Camera::new(&s.camera, 24, 24);
        let tol = 1e-9 * depth_range(&s);
        let mut checked = 0;
        for j in 0..24 {
            for i in 0..24 {
                let ray = cam.ray(i, j);
                let rho2 = ray.origin.x.powi(2) + ray.origin.y.powi(2);
                let px = frame.at(i, j);
                if rho2 < (radius * 0.999f64).powi(2) {
                    let t = 5.0 - (radius * radius - rho2).sqrt();
                    assert!(
                        (px.t - t).abs() <= tol,
                        "R={radius} B={roundness} ({i},{j}): {} vs {t}",
                        px.t
                    );
                    let n = ray.at(t) / radius;
                    assert!(
                        (px.normal - n).length() < 1e-6,
                        "normal {} vs {n}",
                        px.normal
                    );
                    checked += 1;
                } else if rho2 > (radius * 1.001f64).powi(2) {
                    assert!(!px.hit(), "({i},{j}) outside the sphere hit at {}", px.t);
                }
            }
        }
        assert!(checked > 50, "only {checked} interior pixels");
        assert_eq!(
            stats.pixels_hit,
            frame.pixels.iter().filter(|p| p.hit()).count() as u64
        );
    }
}

#[test]
fn a_plane_is_hit_at_its_offset_by_r() {
    let plane = prim(
        Skeleton::Plane {
            point: DVec3::new(0.0, 0.0, 0.5),
            normal: DVec3::Z,
        },
        0.3,
        1.0,
        [0.2, 0.8, 0.4],
    );
    let eye = DVec3::new(0.0, 0.0, -5.0);
    for projection in [Projection::Orthographic, Projection::Perspective] {
        let s = scene(projection, eye, vec![plane.clone()], 16);
        let (frame, _) = reference::render(&s);
        let cam = Camera::new(&s.camera, 16, 16);
        for j in 0..16 {
            for i in 0..16 {
                let ray = cam.ray(i, j);
                // Depth along forward (+z) of the surface z = 0.5 − R, from the eye at −5.
                let t = (5.5 - 0.3) / ray.dir.dot(DVec3::Z);
                let px = frame.at(i, j);
                assert!(
                    (px.t - t).abs() <= 1e-9 * depth_range(&s),
                    "{projection:?} ({i},{j}): {} vs {t}",
                    px.t
                );
                assert!(
                    (px.normal + DVec3::Z).length() < 1e-9,
                    "normal {}",
                    px.normal
                );
            }
        }
    }
}

#[test]
fn the_near_plane_clips_a_solid_around_the_eye() {
    let eye = DVec3::new(0.0, 0.0, -5.0);
    let s = scene(
        Projection::Perspective,
        eye,
        vec![point(DVec3::new(0.0, 0.0, -3.5), 1.0, 1.0)],
        8,
    );
    let (frame, _) = reference::render(&s);
    let cam = Camera::new(&s.camera, 8, 8);
    for j in 0..8 {
        for i in 0..8 {
            // The near plane (1 ahead of the eye) is inside the ball of radius 1 at 1.5 ahead.
            assert_eq!(frame.at(i, j).t, cam.ray(i, j).t_near);
        }
    }
}

#[test]
fn nothing_beyond_the_far_plane_is_seen() {
    let eye = DVec3::new(0.0, 0.0, -5.0);
    let s = scene(
        Projection::Perspective,
        eye,
        vec![point(DVec3::new(0.0, 0.0, 6.0), 0.5, 1.0)],
        8,
    );
    let (frame, stats) = reference::render(&s);
    assert!(frame.pixels.iter().all(|p| !p.hit()));
    assert_eq!(stats.pixels_hit, 0);
}

/// Every kind, blended, stiff and soft, with grazing parts.
fn zoo(projection: Projection, size: u32) -> Scene {
    let prims = vec![
        point(DVec3::new(-0.6, 0.4, 0.0), 0.35, 1.0),
        point(DVec3::new(-0.15, 0.45, 0.1), 0.25, 0.5),
        prim(
            Skeleton::Segment {
                a: DVec3::new(0.2, -0.6, 0.0),
                b: DVec3::new(0.9, 0.5, 0.3),
            },
            0.2,
            1.5,
            [0.3, 0.5, 0.9],
        ),
        prim(
            Skeleton::Arc {
                center: DVec3::new(-0.3, -0.5, 0.0),
                normal: DVec3::new(0.0, 1.0, 0.3).normalize(),
                start: DVec3::new(0.5, 0.0, 0.0),
                angle: 4.5,
            },
            0.1,
            0.8,
            [0.9, 0.9, 0.2],
        ),
        prim(
            Skeleton::Triangle {
                vertices: [
                    DVec3::new(0.3, 0.6, 0.5),
                    DVec3::new(1.0, 0.9, 0.8),
                    DVec3::new(0.6, 1.1, 0.2),
                ],
            },
            0.08,
            1.0,
            [0.6, 0.2, 0.7],
        ),
    ];
    scene(projection, DVec3::new(1.0, 1.5, -4.5), prims, size)
}

#[test]
fn the_march_finds_the_first_crossing_a_fine_scan_finds() {
    for projection in [Projection::Perspective, Projection::Orthographic] {
        let s = zoo(projection, 14);
        let (frame, _) = reference::render(&s);
        let cam = Camera::new(&s.camera, 14, 14);
        let tol = BISECTION_TOL * depth_range(&s);
        let f = |p: DVec3| {
            s.primitives
                .iter()
                .map(|q| q.field(V3::from(p)))
                .sum::<f64>()
        };
        let hits: u32 = (0..14u32 * 14)
            .into_par_iter()
            .map(|k| {
                let (i, j) = (k % 14, k / 14);
                let ray = cam.ray(i, j);
                let px = frame.at(i, j);
                // A uniform scan a few times finer than the reference's dense step.
                let n = 12_000;
                let h = (ray.t_far - ray.t_near) / n as f64;
                let first = (0..=n)
                    .map(|k| ray.t_near + k as f64 * h)
                    .find(|&t| f(ray.at(t)) >= T);
                match first {
                    None => {
                        assert!(
                            !px.hit(),
                            "({i},{j}) the scan misses, the reference hits at {}",
                            px.t
                        );
                        0
                    }
                    Some(tb) => {
                        assert!(
                            px.hit(),
                            "({i},{j}) the scan hits at {tb}, the reference misses"
                        );
                        // Not later than the scan; earlier only at a real crossing.
                        assert!(
                            px.t <= tb + tol,
                            "({i},{j}) reference {} after scan {tb}",
                            px.t
                        );
                        assert!(px.t >= tb - h - tol || f(ray.at(px.t + tol)) >= T);
                        if px.t > ray.t_near {
                            assert!(f(ray.at(px.t - tol)) < T && f(ray.at(px.t + tol)) >= T);
                        }
                        1
                    }
                }
            })
            .sum();
        assert!(hits > 20, "{projection:?}: only {hits} hits");
    }
}

#[test]
fn counters_add_up_and_the_image_does_not_depend_on_threads() {
    let s = zoo(Projection::Perspective, 24);
    let (frame, stats) = reference::render(&s);
    let per_pixel: u64 = frame.pixels.iter().map(|p| p.cost.field_evals as u64).sum();
    assert_eq!(stats.field_evals, per_pixel);
    assert_eq!(stats.model, "reference");
    assert!(stats.extra["samples"] * s.primitives.len() as u64 <= stats.field_evals);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let (single, stats1) = pool.install(|| reference::render(&s));
    assert_eq!(frame, single);
    assert_eq!(stats.field_evals, stats1.field_evals);
}

#[test]
fn max_samples_bounds_the_dense_steps_of_every_ray() {
    let s = zoo(Projection::Perspective, 6);
    let opts = Options {
        density: 1_000_000,
        max_samples: 200,
    };
    let cam = Camera::new(&s.camera, 6, 6);
    for j in 0..6 {
        for i in 0..6 {
            let tr = reference::trace(&s, &cam.ray(i, j), &opts);
            assert!(tr.counters.dense_steps <= 200, "{:?}", tr.counters);
        }
    }
}

#[test]
fn shading_blends_the_colours_of_the_primitives_by_field() {
    // Two points of different colours side by side: the left half leans to the left colour.
    let mut a = point(DVec3::new(-0.3, 0.0, 0.0), 0.45, 1.0);
    let mut b = point(DVec3::new(0.3, 0.0, 0.0), 0.45, 1.0);
    a.material.color = [1.0, 0.0, 0.0];
    b.material.color = [0.0, 0.0, 1.0];
    let s = scene(
        Projection::Orthographic,
        DVec3::new(0.0, 0.0, -5.0),
        vec![a, b],
        16,
    );
    let (frame, _): (Frame, _) = reference::render(&s);
    // Screen right is world −x for this camera: pick the pixels by their rays.
    let cam = Camera::new(&s.camera, 16, 16);
    let (il, ir) = if cam.ray(4, 8).origin.x < 0.0 {
        (4, 11)
    } else {
        (11, 4)
    };
    let (l, r) = (frame.at(il, 8), frame.at(ir, 8));
    assert!(l.hit() && r.hit());
    assert!(
        l.rgb[0] > l.rgb[2] && r.rgb[2] > r.rgb[0],
        "{:?} {:?}",
        l.rgb,
        r.rgb
    );
}
