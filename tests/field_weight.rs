//! R and B to `s` and `w` (docs/algorithm.md §1.1): an isolated primitive's field is `T` at its
//! reference point, at distance `R` from the skeleton, so its surface lies there; degenerate
//! skeletons reduce as docs/algorithm.md says; bad input is an error naming the scene-file key; and
//! the ε-support distances of §2 bound the field.

use convpipe::field::{Kind, Material, Primitive, PrimitiveError, Skeleton};
use glam::DVec3;
use std::f64::consts::PI;

/// SplitMix64, seeded: the same primitives every run.
struct Rng(u64);

impl Rng {
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.unit()
    }
    fn log_range(&mut self, a: f64, b: f64) -> f64 {
        (a.ln() + (b.ln() - a.ln()) * self.unit()).exp()
    }
    fn direction(&mut self) -> DVec3 {
        loop {
            let v = DVec3::new(
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            );
            let l2 = v.length_squared();
            if l2 > 1e-4 && l2 <= 1.0 {
                return v / l2.sqrt();
            }
        }
    }
    fn point(&mut self) -> DVec3 {
        DVec3::new(
            self.range(-3.0, 3.0),
            self.range(-3.0, 3.0),
            self.range(-3.0, 3.0),
        )
    }
}

fn material(radius: f64, roundness: f64) -> Material {
    Material {
        radius,
        roundness,
        color: [0.5; 3],
    }
}

/// A random skeleton of each kind.
fn skeleton(kind: Kind, rng: &mut Rng) -> Skeleton {
    match kind {
        Kind::Point => Skeleton::Point {
            center: rng.point(),
        },
        Kind::Segment => {
            let a = rng.point();
            Skeleton::Segment {
                a,
                b: a + rng.direction() * rng.log_range(0.1, 4.0),
            }
        }
        Kind::Arc => {
            let normal = rng.direction() * rng.range(0.5, 3.0);
            let start = normal.normalize().any_orthonormal_vector() * rng.log_range(0.2, 3.0);
            let angle = if rng.unit() < 0.2 {
                2.0 * PI
            } else {
                rng.range(0.05, 2.0 * PI)
            };
            Skeleton::Arc {
                center: rng.point(),
                normal,
                start,
                angle,
            }
        }
        Kind::Triangle => {
            let c = rng.point();
            let size = rng.log_range(0.2, 3.0);
            Skeleton::Triangle {
                vertices: [0; 3].map(|_| c + rng.direction() * size),
            }
        }
        Kind::Plane => Skeleton::Plane {
            point: rng.point(),
            normal: rng.direction() * rng.range(0.5, 3.0),
        },
    }
}

/// The reference point of §1.1 computed here from the (reduced) skeleton, independently
/// of the library: the base point on the skeleton and the admissible directions' test.
fn expected_base(sk: &Skeleton) -> DVec3 {
    match sk {
        Skeleton::Point { center } => *center,
        Skeleton::Segment { a, b } => 0.5 * (*a + *b),
        Skeleton::Arc {
            center,
            normal,
            start,
            angle,
        } => {
            let mid = 0.5 * angle;
            *center + start * mid.cos() + normal.cross(*start) * mid.sin()
        }
        Skeleton::Triangle { vertices } => (vertices[0] + vertices[1] + vertices[2]) / 3.0,
        Skeleton::Plane { point, .. } => *point,
    }
}

/// Does `dir` point the way §1.1 prescribes for this skeleton?
fn direction_ok(sk: &Skeleton, base: DVec3, dir: DVec3) -> bool {
    let tol = 1e-12;
    match sk {
        Skeleton::Point { .. } => true,
        Skeleton::Segment { a, b } => dir.dot((*b - *a).normalize()).abs() < tol,
        Skeleton::Arc { center, .. } => dir.dot((base - *center).normalize()) > 1.0 - tol,
        Skeleton::Triangle {
            vertices: [a, b, c],
        } => dir.dot((*b - *a).cross(*c - *a).normalize()).abs() > 1.0 - tol,
        Skeleton::Plane { normal, .. } => dir.dot(*normal).abs() > 1.0 - tol,
    }
}

/// Distance from the base along `dir` where the field crosses `t`, by bisection.
fn crossing(p: &Primitive, base: DVec3, dir: DVec3, t: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, p.material.radius);
    while p.field(convpipe::arith::V3::from(base + dir * hi)) > t {
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if p.field(convpipe::arith::V3::from(base + dir * mid)) > t {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn surface_lies_at_distance_r_from_the_skeleton() {
    let mut rng = Rng(11);
    for kind in Kind::ALL {
        for _ in 0..40 {
            let sk = skeleton(kind, &mut rng);
            let (radius, roundness) = (rng.log_range(0.02, 2.0), rng.log_range(0.2, 5.0));
            let t = rng.log_range(0.1, 10.0);
            let p = Primitive::new(kind, sk, material(radius, roundness), t).expect("valid");
            assert_eq!(p.kind(), kind);
            assert!((p.s - 1.0 / (roundness * radius)).abs() <= 1e-15 * p.s);
            let (q, dir) = p.reference_point();
            let base = expected_base(&p.skeleton);
            assert!(
                (dir.length() - 1.0).abs() < 1e-14,
                "{kind:?}: direction not unit"
            );
            assert!(
                direction_ok(&p.skeleton, base, dir),
                "{kind:?}: direction {dir}"
            );
            assert!(
                q.distance(base + dir * radius) <= 1e-12 * (1.0 + base.length()),
                "{kind:?}: q {q}"
            );
            let f = p.field(convpipe::arith::V3::from(q));
            assert!((f - t).abs() <= 1e-9 * t, "{kind:?}: f(q) = {f}, T = {t}");
            let d = crossing(&p, base, dir, t);
            assert!(
                (d - radius).abs() <= 1e-9 * radius,
                "{kind:?}: surface at {d}, R = {radius}"
            );
        }
    }
}

#[test]
fn isolated_point_weight_is_the_spec_formula() {
    for (radius, roundness, t) in [(0.5, 1.0, 0.5), (0.1, 0.3, 2.0), (3.0, 4.0, 0.01)] {
        let p = Primitive::new(
            Kind::Point,
            Skeleton::Point { center: DVec3::ONE },
            material(radius, roundness),
            t,
        )
        .expect("valid");
        let w = t * (1.0 + 1.0 / (roundness * roundness)).powi(2);
        assert!((p.w - w).abs() <= 1e-14 * w, "w = {} vs {w}", p.w);
    }
}

#[test]
fn degenerate_skeletons_reduce_and_keep_their_radius() {
    let c = DVec3::new(0.3, -1.2, 2.0);
    let n = DVec3::new(0.0, 0.0, 2.0);
    let cases = [
        (
            Kind::Segment,
            Skeleton::Segment { a: c, b: c },
            Kind::Point,
            c,
        ),
        (
            Kind::Arc,
            Skeleton::Arc {
                center: c,
                normal: n,
                start: DVec3::X,
                angle: 0.0,
            },
            Kind::Point,
            c + DVec3::X,
        ),
        (
            Kind::Arc,
            Skeleton::Arc {
                center: c,
                normal: n,
                start: DVec3::ZERO,
                angle: 1.0,
            },
            Kind::Point,
            c,
        ),
        (
            Kind::Triangle,
            Skeleton::Triangle {
                vertices: [c, c + DVec3::X * 0.4, c + DVec3::X * 2.0],
            },
            Kind::Segment,
            c + DVec3::X,
        ),
        (
            Kind::Triangle,
            Skeleton::Triangle { vertices: [c; 3] },
            Kind::Point,
            c,
        ),
    ];
    for (declared, sk, reduced, base) in cases {
        let p = Primitive::new(declared, sk, material(0.3, 0.8), 0.5).expect("valid");
        assert_eq!(p.kind(), reduced, "{declared:?}");
        assert_eq!(p.declared, declared);
        assert!(
            expected_base(&p.skeleton).distance(base) < 1e-15,
            "{declared:?}: {:?}",
            p.skeleton
        );
        if let Skeleton::Segment { a, b } = p.skeleton {
            // The longest edge of the collinear triangle.
            assert!((a.distance(b) - 2.0).abs() < 1e-15);
        }
        let (q, _) = p.reference_point();
        let f = p.field(convpipe::arith::V3::from(q));
        assert!((f - 0.5).abs() <= 1e-9 * 0.5, "{declared:?}: f(q) = {f}");
    }
}

#[test]
fn arc_normal_is_normalised_and_start_projected_within_tolerance() {
    let start = DVec3::new(1.5, 0.0, 1.5e-7);
    let sk = Skeleton::Arc {
        center: DVec3::ZERO,
        normal: DVec3::new(0.0, 0.0, 5.0),
        start,
        angle: PI,
    };
    let p = Primitive::new(Kind::Arc, sk, material(0.2, 1.0), 0.5).expect("within tolerance");
    let Skeleton::Arc {
        normal, start: s2, ..
    } = p.skeleton
    else {
        panic!("not an arc")
    };
    assert_eq!(normal, DVec3::Z);
    assert_eq!(s2.z, 0.0);
    assert!((s2.length() - start.length()).abs() < 1e-15);
    // A start typed with four digits is perpendicular enough.
    let typed = Skeleton::Arc {
        center: DVec3::ZERO,
        normal: DVec3::ONE,
        start: DVec3::new(0.8165, -0.4082, -0.4082),
        angle: 1.0,
    };
    assert!(Primitive::new(Kind::Arc, typed, material(0.2, 1.0), 0.5).is_ok());
}

fn expect_error(kind: Kind, sk: Skeleton, m: Material, t: f64, field: &str) {
    match Primitive::new(kind, sk.clone(), m, t) {
        Err(PrimitiveError::Invalid { field: f, message }) => {
            assert_eq!(f, field, "{sk:?}: {message}");
            assert!(!message.is_empty());
        }
        Ok(_) => panic!("{sk:?} with {m:?} accepted; expected an error on {field}"),
    }
}

#[test]
fn bad_input_names_the_scene_key() {
    let good = material(0.5, 1.0);
    let pt = Skeleton::Point {
        center: DVec3::ZERO,
    };
    for r in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        expect_error(Kind::Point, pt.clone(), material(r, 1.0), 0.5, "radius");
    }
    for b in [0.0, -2.0, f64::NAN, f64::INFINITY] {
        expect_error(Kind::Point, pt.clone(), material(0.5, b), 0.5, "roundness");
    }
    let mut bad_color = good;
    bad_color.color[1] = f64::NAN;
    expect_error(Kind::Point, pt.clone(), bad_color, 0.5, "color");
    for t in [0.0, -1.0, f64::NAN] {
        expect_error(Kind::Point, pt.clone(), good, t, "threshold");
    }
    expect_error(Kind::Segment, pt.clone(), good, 0.5, "kind");
    let nan = DVec3::new(0.0, f64::NAN, 0.0);
    expect_error(
        Kind::Point,
        Skeleton::Point { center: nan },
        good,
        0.5,
        "center",
    );
    expect_error(
        Kind::Segment,
        Skeleton::Segment {
            a: nan,
            b: DVec3::X,
        },
        good,
        0.5,
        "a",
    );
    expect_error(
        Kind::Segment,
        Skeleton::Segment {
            a: DVec3::X,
            b: DVec3::INFINITY,
        },
        good,
        0.5,
        "b",
    );
    let arc = |normal: DVec3, start: DVec3, angle: f64| Skeleton::Arc {
        center: DVec3::ZERO,
        normal,
        start,
        angle,
    };
    expect_error(
        Kind::Arc,
        arc(DVec3::ZERO, DVec3::X, 1.0),
        good,
        0.5,
        "normal",
    );
    expect_error(Kind::Arc, arc(nan, DVec3::X, 1.0), good, 0.5, "normal");
    expect_error(
        Kind::Arc,
        arc(DVec3::Z, DVec3::new(1.0, 0.0, 0.1), 1.0),
        good,
        0.5,
        "start",
    );
    expect_error(Kind::Arc, arc(DVec3::Z, nan, 1.0), good, 0.5, "start");
    for a in [-0.1, 2.0 * PI + 1e-3, f64::NAN, f64::INFINITY] {
        expect_error(
            Kind::Arc,
            arc(DVec3::Z, DVec3::X, a),
            good,
            0.5,
            "angle_deg",
        );
    }
    let arc_center = Skeleton::Arc {
        center: nan,
        normal: DVec3::Z,
        start: DVec3::X,
        angle: 1.0,
    };
    expect_error(Kind::Arc, arc_center, good, 0.5, "center");
    expect_error(
        Kind::Triangle,
        Skeleton::Triangle {
            vertices: [DVec3::ZERO, DVec3::X, nan],
        },
        good,
        0.5,
        "vertices",
    );
    let plane = |point: DVec3, normal: DVec3| Skeleton::Plane { point, normal };
    expect_error(
        Kind::Plane,
        plane(DVec3::ZERO, DVec3::ZERO),
        good,
        0.5,
        "normal",
    );
    expect_error(Kind::Plane, plane(nan, DVec3::Z), good, 0.5, "point");
    // R·B so small that s overflows.
    expect_error(Kind::Point, pt, material(1e-200, 1e-200), 0.5, "radius");
}

/// Points at distance `d` from the skeleton, spread over it (§2's supports are offsets of
/// the skeleton by `d`).
fn points_at_distance(sk: &Skeleton, d: f64, rng: &mut Rng) -> Vec<DVec3> {
    let mut out = Vec::new();
    for _ in 0..60 {
        let p = match sk {
            Skeleton::Point { center } => *center + rng.direction() * d,
            Skeleton::Segment { a, b } => {
                let u = (*b - *a).normalize();
                let t = rng.range(-0.2, 1.2);
                let r = rng.direction();
                if t < 0.0 {
                    *a + if r.dot(u) < 0.0 { r } else { -r } * d
                } else if t > 1.0 {
                    *b + if r.dot(u) > 0.0 { r } else { -r } * d
                } else {
                    *a + (*b - *a) * t + (r - u * r.dot(u)).normalize() * d
                }
            }
            Skeleton::Arc {
                center,
                normal,
                start,
                angle,
            } => {
                let phi = rng.range(0.0, *angle);
                let radial = (start * phi.cos() + normal.cross(*start) * phi.sin()).normalize();
                let alpha = rng.range(-PI / 2.0, PI / 2.0);
                *center
                    + radial * start.length()
                    + (radial * alpha.cos() + *normal * alpha.sin()) * d
            }
            Skeleton::Triangle {
                vertices: [a, b, c],
            } => {
                let n = (*b - *a).cross(*c - *a).normalize();
                let (x, y) = (rng.unit(), rng.unit());
                let (x, y) = if x + y > 1.0 {
                    (1.0 - x, 1.0 - y)
                } else {
                    (x, y)
                };
                let sign = if rng.unit() < 0.5 { -1.0 } else { 1.0 };
                *a + (*b - *a) * x + (*c - *a) * y + n * (sign * d)
            }
            Skeleton::Plane { point, normal } => {
                let t = normal.any_orthonormal_vector() * rng.range(-10.0, 10.0);
                *point + t + *normal * d
            }
        };
        out.push(p);
    }
    out
}

#[test]
fn support_distance_bounds_the_field() {
    let mut rng = Rng(12);
    for kind in Kind::ALL {
        for _ in 0..20 {
            let sk = skeleton(kind, &mut rng);
            let m = material(rng.log_range(0.05, 1.0), rng.log_range(0.3, 3.0));
            let t = 0.5;
            let p = Primitive::new(kind, sk, m, t).expect("valid");
            let eps = rng.log_range(1e-4, 0.5) * t;
            let d = p
                .support_distance(eps)
                .expect("T > ε: the support is not empty");
            // Beyond the support the field is below ε, everywhere we look.
            for q in points_at_distance(&p.skeleton, d, &mut rng) {
                let f = p.field(convpipe::arith::V3::from(q));
                assert!(
                    f <= eps * (1.0 + 1e-12),
                    "{kind:?}: f = {f} > ε = {eps} at distance {d}"
                );
            }
            // The support contains the surface: d ≥ R.
            assert!(d >= p.material.radius, "{kind:?}: d = {d} < R");
            if kind == Kind::Point {
                // A sphere is exact: the field is ε on it.
                let f = p.field(convpipe::arith::V3::from(
                    p.reference_point().0 + DVec3::Z * (d - m.radius),
                ));
                assert!((f - eps).abs() <= 1e-12 * eps, "point: {f} vs {eps}");
            }
        }
        // ε at least the peak of the field: empty support.
        let p =
            Primitive::new(kind, skeleton(kind, &mut rng), material(0.5, 1.0), 0.5).expect("valid");
        assert_eq!(p.support_distance(1e6), None, "{kind:?}");
    }
}

#[test]
fn measure_and_extent() {
    let seg = Primitive::new(
        Kind::Segment,
        Skeleton::Segment {
            a: DVec3::ZERO,
            b: DVec3::new(0.0, 3.0, 4.0),
        },
        material(0.5, 1.0),
        0.5,
    )
    .expect("valid");
    assert!((seg.measure() - 5.0).abs() < 1e-15 && (seg.extent() - 5.0).abs() < 1e-15);
    let arc = Primitive::new(
        Kind::Arc,
        Skeleton::Arc {
            center: DVec3::ZERO,
            normal: DVec3::Z,
            start: DVec3::X * 2.0,
            angle: PI / 2.0,
        },
        material(0.5, 1.0),
        0.5,
    )
    .expect("valid");
    assert!((arc.measure() - PI).abs() < 1e-15);
    assert!((arc.extent() - 2.0 * 2f64.sqrt()).abs() < 1e-14);
    let tri = Primitive::new(
        Kind::Triangle,
        Skeleton::Triangle {
            vertices: [DVec3::ZERO, DVec3::X * 3.0, DVec3::Y * 4.0],
        },
        material(0.5, 1.0),
        0.5,
    )
    .expect("valid");
    assert!((tri.measure() - 6.0).abs() < 1e-15 && (tri.extent() - 5.0).abs() < 1e-15);
}
