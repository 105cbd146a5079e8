//! R and B to kernel width `s` and weight `w` (ALGORITHM.md §1.1), reduction of degenerate
//! skeletons, and the ε-support distances of §2. Placeholder: points and planes only.

use super::{Eval, Kind, Material, Primitive, PrimitiveError, Skeleton};

pub(crate) fn build(
    declared: Kind,
    skeleton: Skeleton,
    material: Material,
    threshold: f64,
) -> Result<Primitive, PrimitiveError> {
    let s = 1.0 / (material.roundness * material.radius);
    let (eval, f_ref) = match &skeleton {
        Skeleton::Point { center } => {
            let b2 = material.roundness * material.roundness;
            (
                Eval::Point(super::point::Point { center: *center }),
                1.0 / ((1.0 + 1.0 / b2) * (1.0 + 1.0 / b2)),
            )
        }
        Skeleton::Plane { point, normal } => {
            let e = super::plane::Plane {
                point: *point,
                normal: *normal,
            };
            let d = material.radius;
            (Eval::Plane(e), std::f64::consts::PI / (s * s * (1.0 + s * s * d * d)))
        }
        _ => {
            return Err(PrimitiveError::Invalid {
                field: "kind",
                message: "not implemented yet".into(),
            });
        }
    };
    let w = threshold / f_ref;
    Ok(Primitive::from_parts(declared, skeleton, material, s, w, eval))
}

pub(crate) fn support_distance(p: &Primitive, eps: f64) -> Option<f64> {
    let (w, s) = (p.w, p.s);
    let arg = match p.kind() {
        Kind::Point => (w / eps).sqrt() - 1.0,
        Kind::Segment => (w * std::f64::consts::PI / (2.0 * s * eps)).powf(2.0 / 3.0) - 1.0,
        Kind::Triangle | Kind::Plane => w * std::f64::consts::PI / (s * s * eps) - 1.0,
        Kind::Arc => f64::NAN,
    };
    (arg > 0.0).then(|| arg.sqrt() / s)
}
