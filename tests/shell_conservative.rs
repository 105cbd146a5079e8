//! Conservativeness of every shell by sampling (docs/algorithm.md §2): automatic shells of every
//! kind over a range of R and B leave no point with `f_i >= ε` outside; the offset-body
//! covers contain their body; an explicit shell that is too small is reported.

use convpipe::check;
use convpipe::field::{Kind, Material, Primitive, Skeleton};
use convpipe::scene::{ExplicitShell, Scene};
use convpipe::shell::{auto, rng::SplitMix64};
use glam::DVec3;
use std::path::PathBuf;

#[path = "common/shell_cases.rs"]
mod shell_cases;

use shell_cases::*;

#[test]
fn automatic_shells_have_no_violations() {
    let t = 0.5;
    for (name, sk, r, b) in cases(&[(0.4, 1.0), (0.3, 0.05), (0.2, 8.0)]) {
        let p = prim(sk, r, b, t);
        let kind = p.kind();
        let sc = scene(vec![p], vec![], t, 0.01);
        let shells = sc.shells();
        assert_eq!(shells.len(), 1, "{name}");
        let c = check::check_shell(&sc, &shells[0], 20_000, 11);
        let what = format!("{name} R={r} B={b}: {c:?}");
        assert_eq!(c.kind, format!("auto:{}", kind.name()), "{what}");
        assert_eq!(c.samples, 20_000, "{what}");
        assert_eq!(c.violations, 0, "{what}");
        assert!(c.max_field_outside < 0.01, "{what}");
        // The shell holds the region, so the volume ratio is at least 1 (up to Monte Carlo
        // noise), and it is tight.
        let tight = c.tightness.expect("region sampled");
        assert!((0.97..1.8).contains(&tight), "{what}");
        // Near-boundary samples get close to ε: the shell is not loose everywhere.
        assert!(c.max_field_outside > 0.005, "{what}");
    }
}

#[test]
fn other_cutoffs_and_thresholds_have_no_violations() {
    for (t, cutoff) in [(1.0, 0.001), (0.2, 0.1), (3.0, 0.3)] {
        let all = cases(&[(1.0, 0.5)]);
        for (name, sk, r, b) in [all[1].clone(), all[4].clone(), all[8].clone()] {
            let p = prim(sk, r, b, t);
            let sc = scene(vec![p], vec![], t, cutoff);
            let shells = sc.shells();
            let c = check::check_shell(&sc, &shells[0], 20_000, 5);
            assert_eq!(c.violations, 0, "{name} T={t} cutoff={cutoff}: {c:?}");
            assert!(
                c.max_field_outside < cutoff,
                "{name} T={t} cutoff={cutoff}: {c:?}"
            );
        }
    }
}

/// Tiny radii 1e4 from the origin (`scenes/stress/tiny_far.toml`): the world-space quadric
/// mixes terms of order `(c / r)² = 1e11` into the value at its boundary, so the shell is
/// grown by `auto::far_pad` (before: 4 samples with `f >= ε` outside the point's sphere).
/// In the scene the three blend, so each shell is held to its own, smaller cut.
#[test]
fn shells_far_from_the_origin_hold_their_cut() {
    let t = 0.5;
    let point = Skeleton::Point {
        center: DVec3::new(10000.012, 10000.008, 10000.0),
    };
    let segment = Skeleton::Segment {
        a: DVec3::new(9999.97, 9999.975, 10000.01),
        b: DVec3::new(10000.03, 9999.985, 10000.02),
    };
    for (sk, r) in [(point, 0.008), (segment, 0.006)] {
        let p = prim(sk, r, 1.0, t);
        let sc = scene(vec![p], vec![], t, 0.01);
        let c = check::check_shell(&sc, &sc.shells()[0], 20_000, 7);
        assert_eq!(c.violations, 0, "{c:?}");
        assert!(c.max_field_outside < 0.01, "{c:?}");
    }
    assert!(auto::far_pad(1.0, 0.5) == 1.0, "no padding near the origin");
    let file = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("scenes/stress/tiny_far.toml");
    let sc = Scene::load(&file).unwrap();
    for (k, sh) in sc.shells().iter().enumerate() {
        assert!(
            sh.level < sc.shell_cutoff * sc.threshold,
            "shell {k} blends"
        );
        let c = check::check_shell(&sc, sh, 20_000, 7);
        assert_eq!(c.violations, 0, "shell {k}: {c:?}");
        assert!(
            c.max_field_outside * sc.threshold < sh.level,
            "shell {k}: {c:?}"
        );
    }
}

#[test]
fn exact_kinds_are_exact() {
    for (sk, name) in [
        (
            Skeleton::Point {
                center: DVec3::new(1.0, 2.0, 0.5),
            },
            "point",
        ),
        (
            Skeleton::Plane {
                point: DVec3::new(0.0, -1.0, 0.0),
                normal: DVec3::new(0.3, 1.0, 0.1).normalize(),
            },
            "plane",
        ),
    ] {
        let p = prim(sk, 0.5, 1.0, 0.5);
        let sc = scene(vec![p], vec![], 0.5, 0.01);
        let c = check::check_shell(&sc, &sc.shells()[0], 40_000, 3);
        assert_eq!(c.violations, 0, "{name}");
        // Sphere and slab are the region itself; what is left is sampling noise.
        let tight = c.tightness.unwrap();
        assert!((tight - 1.0).abs() < 0.01, "{name}: {c:?}");
        assert!(c.max_field_outside > 0.0099, "{name}: {c:?}");
    }
}

#[test]
fn degenerate_skeletons_get_the_reduced_kinds_shell() {
    let p = Primitive::new(
        Kind::Segment,
        Skeleton::Segment {
            a: DVec3::ONE,
            b: DVec3::ONE,
        },
        Material {
            radius: 0.5,
            roundness: 1.0,
            color: [0.5; 3],
        },
        0.5,
    )
    .unwrap();
    let sc = scene(vec![p], vec![], 0.5, 0.01);
    let c = check::check_shell(&sc, &sc.shells()[0], 10_000, 3);
    assert_eq!(c.kind, "auto:point");
    assert_eq!(c.violations, 0);
}

/// Points of `skeleton ⊕ B(d)`: a random skeleton point plus a random offset of length < d.
fn body_points(sk: &Skeleton, d: f64, n: usize, rng: &mut SplitMix64) -> Vec<DVec3> {
    (0..n)
        .map(|_| {
            let k = match sk {
                Skeleton::Segment { a, b } => a.lerp(*b, rng.unit()),
                Skeleton::Triangle {
                    vertices: [a, b, c],
                } => {
                    let (mut u, mut v) = (rng.unit(), rng.unit());
                    if u + v > 1.0 {
                        (u, v) = (1.0 - u, 1.0 - v);
                    }
                    *a + (*b - *a) * u + (*c - *a) * v
                }
                Skeleton::Arc {
                    center,
                    normal,
                    start,
                    angle,
                } => {
                    let phi = angle * rng.unit();
                    *center + *start * phi.cos() + normal.cross(*start) * phi.sin()
                }
                _ => unreachable!(),
            };
            // Bias towards the boundary, where a cover would fail.
            k + rng.direction() * d * (1.0 - 1e-3 * rng.unit())
        })
        .collect()
}

#[test]
fn offset_body_covers_contain_the_body() {
    let mut rng = SplitMix64::new(99);
    let mut with_perturbations = 0;
    let skels = [
        (
            Skeleton::Segment {
                a: DVec3::ZERO,
                b: DVec3::new(8.0, 1.0, -0.5),
            },
            0.6,
        ),
        (
            Skeleton::Segment {
                a: DVec3::ZERO,
                b: DVec3::new(0.5, 0.0, 0.0),
            },
            2.0,
        ),
        (
            Skeleton::Triangle {
                vertices: [
                    DVec3::ZERO,
                    DVec3::new(5.0, 0.0, 0.0),
                    DVec3::new(1.0, 4.0, 0.3),
                ],
            },
            0.4,
        ),
        (arc(270.0, 2.0), 0.3),
        (arc(360.0, 1.0), 1.5),
    ];
    for (sk, d) in skels {
        let pts = body_points(&sk, d, 4_000, &mut rng);
        for form in auto::candidates(&sk, d) {
            with_perturbations += (form.perturbation_count() > 0) as usize;
            let out = pts.iter().filter(|x| !form.contains(**x)).count();
            assert_eq!(
                out,
                0,
                "{sk:?} d={d}: {} perturbations",
                form.perturbation_count()
            );
        }
    }
    // The perturbation path is exercised.
    assert!(with_perturbations >= 5, "{with_perturbations}");
}

fn two_segments(t: f64) -> Vec<Primitive> {
    vec![
        prim(
            Skeleton::Segment {
                a: DVec3::new(-1.5, 0.0, 0.0),
                b: DVec3::new(0.0, 0.0, 0.0),
            },
            0.4,
            1.0,
            t,
        ),
        prim(
            Skeleton::Segment {
                a: DVec3::new(0.0, 0.0, 0.0),
                b: DVec3::new(1.0, 1.0, 0.0),
            },
            0.3,
            0.5,
            t,
        ),
    ]
}

fn ellipsoid(c: DVec3, r: [f64; 3]) -> convpipe::shell::FreeForm {
    convpipe::shell::FreeForm::plain(convpipe::shell::Quadric::ellipsoid(
        c,
        [DVec3::X, DVec3::Y, DVec3::Z],
        r,
    ))
}

#[test]
fn too_small_explicit_shell_is_reported() {
    let t = 0.5;
    let small = ExplicitShell {
        primitives: vec![0, 1],
        form: ellipsoid(DVec3::new(-0.2, 0.2, 0.0), [0.8, 0.5, 0.3]),
    };
    let sc = scene(two_segments(t), vec![small], t, 0.01);
    let shells = sc.shells();
    assert_eq!(
        shells.len(),
        1,
        "the explicit shell replaces both automatic shells"
    );
    let c = check::check_shell(&sc, &shells[0], 20_000, 1);
    assert_eq!(c.kind, "explicit");
    assert!(c.violations > 0, "{c:?}");
    assert!(c.max_field_outside >= 1.0, "{c:?}");
    assert!(
        c.tightness.unwrap() < 1.0,
        "a shell smaller than the surface: {c:?}"
    );
}

#[test]
fn generous_explicit_shell_passes_and_reports_what_it_cuts_off() {
    let t = 0.5;
    // A perturbation at the second segment's end grows the base (the paper's fig. 5 style).
    let mut form = ellipsoid(DVec3::new(-0.3, 0.3, 0.0), [2.4, 1.9, 1.3]);
    form.perturbations
        .push(ellipsoid(DVec3::new(1.0, 1.0, 0.0), [0.9, 0.9, 0.9]));
    let sc = scene(
        two_segments(t),
        vec![ExplicitShell {
            primitives: vec![0, 1],
            form,
        }],
        t,
        0.01,
    );
    let c = check::check_shell(&sc, &sc.shells()[0], 20_000, 1);
    assert_eq!(c.violations, 0, "{c:?}");
    assert!(
        c.max_field_outside > 0.0 && c.max_field_outside < 1.0,
        "{c:?}"
    );
    assert!(c.tightness.unwrap() > 1.0, "{c:?}");
}

#[test]
fn checks_are_deterministic() {
    let t = 0.5;
    let sc = scene(two_segments(t), vec![], t, 0.01);
    let shells = sc.shells();
    assert_eq!(shells.len(), 2);
    let a = check::check_shell(&sc, &shells[1], 5_000, 42);
    let b = check::check_shell(&sc, &shells[1], 5_000, 42);
    assert_eq!(a, b);
    let f1 = auto::shell_for_skeleton(
        &Skeleton::Segment {
            a: DVec3::ZERO,
            b: DVec3::X,
        },
        0.7,
    );
    let f2 = auto::shell_for_skeleton(
        &Skeleton::Segment {
            a: DVec3::ZERO,
            b: DVec3::X,
        },
        0.7,
    );
    assert_eq!(f1, f2);
}
