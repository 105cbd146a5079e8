//! From the scene's words to an evaluable primitive: validation, reduction of degenerate
//! skeletons, `s = 1/(B R)` and the weight `w` of docs/algorithm.md §1.1, and the ε-support
//! distances of §2.
//!
//! The weight is set with the closed form itself at the reference point, so `w·F(q) = T`
//! holds to rounding for every kind, including reduced ones.

use super::arc::Arc;
use super::plane::Plane;
use super::point::Point;
use super::segment::Segment;
use super::triangle::Triangle;
use super::{Eval, Kind, Material, Primitive, PrimitiveError, Skeleton};
use crate::arith::V3;
use glam::DVec3;
use std::f64::consts::PI;

/// Lengths at most this fraction of the skeleton's coordinates are zero: a segment, arc or
/// triangle edge that short is a point, a triangle that flat is its longest edge.
pub const DEGENERATE_REL: f64 = 1e-12;
/// How far from perpendicular an arc's `start` may be (|n̂·start| / |start|, the cosine of
/// the angle between them: 1e-3 is 0.06°, enough for vectors typed with 3–4 digits); within
/// it, `start` is projected onto the arc's plane, its length kept.
pub const ARC_PERPENDICULAR_TOL: f64 = 1e-3;

pub(crate) fn build(
    declared: Kind,
    skeleton: Skeleton,
    material: Material,
    threshold: f64,
) -> Result<Primitive, PrimitiveError> {
    check_material(&material)?;
    if !(threshold.is_finite() && threshold > 0.0) {
        return Err(invalid(
            "threshold",
            format!("must be a finite number > 0, got {threshold}"),
        ));
    }
    if declared != skeleton.kind() {
        return Err(invalid(
            "kind",
            format!(
                "declared {} but given a {} skeleton",
                declared.name(),
                skeleton.kind().name()
            ),
        ));
    }
    let (skeleton, eval) = reduce(skeleton)?;
    let s = 1.0 / (material.roundness * material.radius);
    if !(s.is_finite() && s > 0.0) {
        return Err(invalid(
            "radius",
            format!(
                "radius × roundness = {} is out of range",
                material.roundness * material.radius
            ),
        ));
    }
    let proto = Primitive::from_parts(declared, skeleton, material, s, 1.0, eval);
    let (q, _) = proto.reference_point();
    let f_ref = proto.unit_field(V3::from(q));
    let w = threshold / f_ref;
    if !(w.is_finite() && w > 0.0) {
        return Err(invalid(
            "radius",
            format!(
                "radius {} and roundness {} give a field that cannot be represented",
                material.radius, material.roundness
            ),
        ));
    }
    let Primitive { skeleton, eval, .. } = proto;
    Ok(Primitive::from_parts(
        declared, skeleton, material, s, w, eval,
    ))
}

fn invalid(field: &'static str, message: String) -> PrimitiveError {
    PrimitiveError::Invalid { field, message }
}

fn check_material(m: &Material) -> Result<(), PrimitiveError> {
    if !(m.radius.is_finite() && m.radius > 0.0) {
        return Err(invalid(
            "radius",
            format!("must be a finite number > 0, got {}", m.radius),
        ));
    }
    if !(m.roundness.is_finite() && m.roundness > 0.0) {
        return Err(invalid(
            "roundness",
            format!("must be a finite number > 0, got {}", m.roundness),
        ));
    }
    if !m.color.iter().all(|c| c.is_finite()) {
        return Err(invalid(
            "color",
            format!("must be finite, got {:?}", m.color),
        ));
    }
    Ok(())
}

fn finite(field: &'static str, v: DVec3) -> Result<DVec3, PrimitiveError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(invalid(
            field,
            format!("must be finite, got [{}, {}, {}]", v.x, v.y, v.z),
        ))
    }
}

fn unit_normal(v: DVec3) -> Result<DVec3, PrimitiveError> {
    let v = finite("normal", v)?;
    let n = v.normalize_or_zero();
    if n == DVec3::ZERO || !n.is_finite() {
        return Err(invalid("normal", "must be a non-zero vector".into()));
    }
    Ok(n)
}

/// Is `len` zero next to the coordinates it was measured between?
fn negligible(len: f64, scale: f64) -> bool {
    len <= DEGENERATE_REL * scale || len == 0.0
}

fn point(center: DVec3) -> (Skeleton, Eval) {
    (Skeleton::Point { center }, Eval::Point(Point::new(center)))
}

fn segment(a: DVec3, b: DVec3) -> (Skeleton, Eval) {
    match Segment::new(a, b) {
        Some(e) if !negligible(e.l, a.length().max(b.length())) => {
            (Skeleton::Segment { a, b }, Eval::Segment(e))
        }
        _ => point(0.5 * (a + b)),
    }
}

/// Validate a skeleton and reduce it to the kind its closed form can evaluate.
fn reduce(sk: Skeleton) -> Result<(Skeleton, Eval), PrimitiveError> {
    Ok(match sk {
        Skeleton::Point { center } => point(finite("center", center)?),
        Skeleton::Segment { a, b } => segment(finite("a", a)?, finite("b", b)?),
        Skeleton::Arc {
            center,
            normal,
            start,
            angle,
        } => {
            let center = finite("center", center)?;
            let normal = unit_normal(normal)?;
            let start = finite("start", start)?;
            let deg = angle.to_degrees();
            if !(0.0..=2.0 * PI * (1.0 + 1e-12)).contains(&angle) {
                return Err(invalid(
                    "angle_deg",
                    format!("must be in (0, 360], got {deg}"),
                ));
            }
            let r = start.length();
            if negligible(r, center.length()) {
                return Ok(point(center));
            }
            let off = normal.dot(start) / r;
            if off.abs() > ARC_PERPENDICULAR_TOL {
                return Err(invalid(
                    "start",
                    format!(
                        "must be perpendicular to normal (the cosine between them is {off:.3e})"
                    ),
                ));
            }
            let e1 = (start - normal * normal.dot(start)).normalize();
            let e = Arc::new(center, normal, e1, r, angle.min(2.0 * PI));
            if negligible(e.length(), center.length() + r) {
                return Ok(point(e.at(0.5 * e.angle)));
            }
            let skeleton = Skeleton::Arc {
                center,
                normal,
                start: e1 * r,
                angle: e.angle,
            };
            (skeleton, Eval::Arc(e))
        }
        Skeleton::Triangle { vertices } => {
            for v in vertices {
                finite("vertices", v)?;
            }
            let [p0, p1, p2] = vertices;
            let scale = p0.length().max(p1.length()).max(p2.length());
            let edges = [(p0, p1), (p1, p2), (p2, p0)];
            let (la, lb) = edges
                .into_iter()
                .max_by(|x, y| {
                    x.0.distance_squared(x.1)
                        .total_cmp(&y.0.distance_squared(y.1))
                })
                .unwrap_or((p0, p1));
            let longest = la.distance(lb);
            if negligible(longest, scale) {
                return Ok(point((p0 + p1 + p2) / 3.0));
            }
            match Triangle::new(vertices) {
                Some(e) if !negligible(e.h, longest) => {
                    (Skeleton::Triangle { vertices }, Eval::Triangle(e))
                }
                _ => segment(la, lb),
            }
        }
        Skeleton::Plane { point, normal } => {
            let point = finite("point", point)?;
            let normal = unit_normal(normal)?;
            (
                Skeleton::Plane { point, normal },
                Eval::Plane(Plane::new(point, normal)),
            )
        }
    })
}

/// The reference point `q` at distance `R` from the skeleton (§1.1) and the unit direction
/// from the skeleton to it.
pub(crate) fn reference(sk: &Skeleton, radius: f64) -> (DVec3, DVec3) {
    let (base, dir) = match sk {
        Skeleton::Point { center } => (*center, DVec3::Z),
        Skeleton::Segment { a, b } => (
            0.5 * (*a + *b),
            (*b - *a).normalize().any_orthonormal_vector(),
        ),
        Skeleton::Arc {
            center,
            normal,
            start,
            angle,
        } => {
            let r = start.length();
            let e1 = *start / r;
            let e2 = normal.cross(e1);
            let (sn, cs) = (0.5 * angle).sin_cos();
            let dir = cs * e1 + sn * e2;
            (*center + r * dir, dir)
        }
        Skeleton::Triangle {
            vertices: [a, b, c],
        } => {
            let n = (*b - *a).cross(*c - *a).normalize();
            ((*a + *b + *c) / 3.0, n)
        }
        Skeleton::Plane { point, normal } => (*point, *normal),
    };
    (base + radius * dir, dir)
}

/// Length of a segment or arc, area of a triangle; 0 for a point, ∞ for a plane.
pub(crate) fn measure(sk: &Skeleton) -> f64 {
    match sk {
        Skeleton::Point { .. } => 0.0,
        Skeleton::Segment { a, b } => a.distance(*b),
        Skeleton::Arc { start, angle, .. } => start.length() * angle,
        Skeleton::Triangle {
            vertices: [a, b, c],
        } => 0.5 * (*b - *a).cross(*c - *a).length(),
        Skeleton::Plane { .. } => f64::INFINITY,
    }
}

/// Largest distance between two points of the skeleton; 0 for a point, ∞ for a plane.
pub(crate) fn extent(sk: &Skeleton) -> f64 {
    match sk {
        Skeleton::Point { .. } => 0.0,
        Skeleton::Segment { a, b } => a.distance(*b),
        Skeleton::Arc { start, angle, .. } => {
            // The chord of the arc, or the diameter once the arc passes a half circle.
            let r = start.length();
            if *angle >= PI {
                2.0 * r
            } else {
                2.0 * r * (0.5 * angle).sin()
            }
        }
        Skeleton::Triangle {
            vertices: [a, b, c],
        } => a.distance(*b).max(b.distance(*c)).max(c.distance(*a)),
        Skeleton::Plane { .. } => f64::INFINITY,
    }
}

pub(crate) fn support_distance(p: &Primitive, eps: f64) -> Option<f64> {
    if eps.is_nan() {
        return None;
    }
    if eps <= 0.0 {
        // Every point has f ≥ 0 ≥ ε.
        return Some(f64::INFINITY);
    }
    let (w, s) = (p.w, p.s);
    let arg = match p.kind() {
        Kind::Point => (w / eps).sqrt() - 1.0,
        Kind::Segment => (w * PI / (2.0 * s * eps)).powf(2.0 / 3.0) - 1.0,
        Kind::Triangle | Kind::Plane => w * PI / (s * s * eps) - 1.0,
        Kind::Arc => (w * measure(&p.skeleton) / eps).sqrt() - 1.0,
    };
    (arg > 0.0).then(|| arg.sqrt() / s)
}
