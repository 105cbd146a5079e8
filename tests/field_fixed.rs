//! Stiff primitives (B = 0.05) in the hardware's field format (`s64.32`, saturating): the
//! field and its derivative along a ray keep their digits at and around the primitive's
//! own surface (a stiff point's `1/q²` and its derivative `-(1/q²)²·…` underflowed
//! the format, a stiff triangle's `s⁴` overflowed it, a stiff arc's far-side form
//! overflowed beyond its ends).

use convpipe::arith::fixed::{Datapath, Format, Fx};
use convpipe::arith::format::Overflow;
use convpipe::arith::{Dual, Real, V3};
use convpipe::field::{Kind, Material, Primitive, Skeleton};
use glam::DVec3;

fn field_format() -> Datapath {
    let f = Format::signed(64, 32).with_overflow(Overflow::Sat);
    Datapath::with_format("field-fixed-test", f).unwrap()
}

/// `f` and `df/dt` at `o + t d` in the fixed-point format.
fn field_dt_fixed(p: &Primitive, o: DVec3, d: DVec3, t: f64, dp: Datapath) -> (f64, f64) {
    let t = Dual::<Fx, 1>::var(Fx::from_f64(t, dp), 0);
    let q = V3::new(
        t * t.lit(d.x) + t.lit(o.x),
        t * t.lit(d.y) + t.lit(o.y),
        t * t.lit(d.z) + t.lit(o.z),
    );
    let f = p.field(q);
    (f.v.to_f64(), f.d[0].to_f64())
}

fn stiff(kind: Kind, skeleton: Skeleton, radius: f64) -> Primitive {
    let m = Material {
        radius,
        roundness: 0.05,
        color: [1.0; 3],
    };
    Primitive::new(kind, skeleton, m, 0.5).expect("valid")
}

#[test]
fn stiff_fields_and_their_derivatives_keep_their_digits_in_fixed_point() {
    let t_iso = 0.5;
    let tri = [
        DVec3::new(-0.6, -0.4, 0.0),
        DVec3::new(0.7, -0.3, 0.0),
        DVec3::new(0.1, 0.6, 0.0),
    ];
    let prims = [
        stiff(
            Kind::Point,
            Skeleton::Point {
                center: DVec3::new(0.2, -0.1, 0.3),
            },
            0.3,
        ),
        stiff(
            Kind::Plane,
            Skeleton::Plane {
                point: DVec3::new(0.0, -1.0, 0.0),
                normal: DVec3::Y,
            },
            0.3,
        ),
        stiff(Kind::Triangle, Skeleton::Triangle { vertices: tri }, 0.05),
    ];
    let dp = field_format();
    for p in &prims {
        // A ray along the reference direction through the own surface (f = T at t = 1),
        // sampled from a few kernel widths inside to a few outside.
        let (q, dir) = p.reference_point();
        let (o, d) = (q + dir, -dir);
        let width = 1.0 / p.s;
        for k in -3..=6 {
            let t = 1.0 + f64::from(k) * width;
            let (f, df) = p.field_dt(o, d, t);
            let (fx, dfx) = field_dt_fixed(p, o, d, t, dp);
            let what = format!("{:?} at t = 1 {:+} widths", p.kind(), k);
            assert!((fx - f).abs() <= 1e-5 * t_iso, "{what}: f {fx} vs {f}");
            assert!(
                (dfx - df).abs() <= 1e-4 * df.abs() + 1e-6 * t_iso * p.s,
                "{what}: df/dt {dfx} vs {df}"
            );
        }
        // At the surface the field falls steeply outwards (the stiff kernel).
        let (_, dfx) = field_dt_fixed(p, o, d, 1.0, dp);
        assert!(
            dfx > 0.5 * t_iso / p.material.radius,
            "{:?}: {dfx}",
            p.kind()
        );
    }
}

/// Beyond the ends of a stiff arc (the kernel's peak just off the arc), where the far-side
/// form's `tan(χ/2)` grows without bound: value and derivative match `f64`.
#[test]
fn a_stiff_arc_beyond_its_ends_keeps_its_digits_in_fixed_point() {
    let t_iso = 0.5;
    let (center, normal, r) = (DVec3::new(0.0, -0.9, 0.3), DVec3::Y, 1.0);
    let start = DVec3::new(r, 0.0, 0.0);
    let angle = 220f64.to_radians();
    let sk = Skeleton::Arc {
        center,
        normal,
        start,
        angle,
    };
    let p = stiff(Kind::Arc, sk, 0.15);
    let dp = field_format();
    let e1 = start / r;
    let e2 = normal.cross(e1);
    let d = DVec3::new(0.3, -0.5, 0.8).normalize();
    for past in [1e-4, 1e-3, 1e-2, 5e-2] {
        for phi in [angle + past, -past] {
            for (radial, up) in [(1.15, 0.0), (1.0, 0.14), (0.9, -0.11)] {
                let x = center + r * radial * (phi.cos() * e1 + phi.sin() * e2) + up * normal;
                let (f, df) = p.field_dt(x, d, 0.0);
                let (fx, dfx) = field_dt_fixed(&p, x, d, 0.0, dp);
                let what = format!("{past} rad past an end, {radial} r, {up} up");
                assert!(f > 1e-3 * t_iso, "{what}: the point sees the arc ({f})");
                assert!((fx - f).abs() <= 1e-5 * t_iso, "{what}: f {fx} vs {f}");
                assert!(
                    (dfx - df).abs() <= 1e-4 * df.abs() + 1e-5 * t_iso * p.s,
                    "{what}: df/dt {dfx} vs {df}"
                );
            }
        }
    }
}
