//! Automatic conservative shells per primitive kind. Placeholder: spheres and slabs only.

use super::{FreeForm, Quadric};
use crate::field::{Primitive, Skeleton};
use glam::DVec3;

/// The automatic shell of `p`, containing `{ f_p >= eps }`; `None` when that set is empty.
pub fn shell_for(p: &Primitive, eps: f64) -> Option<FreeForm> {
    let d = p.support_distance(eps)?;
    match &p.skeleton {
        Skeleton::Point { center } => Some(FreeForm::plain(Quadric::ellipsoid(
            *center,
            [DVec3::X, DVec3::Y, DVec3::Z],
            [d; 3],
        ))),
        Skeleton::Plane { point, normal } => {
            // d² - (n·(x - point))² >= 0
            let n = *normal;
            let c = n.dot(*point);
            Some(FreeForm::plain(Quadric::new([
                -n.x * n.x,
                -n.y * n.y,
                -n.z * n.z,
                -2.0 * n.x * n.y,
                -2.0 * n.x * n.z,
                -2.0 * n.y * n.z,
                2.0 * c * n.x,
                2.0 * c * n.y,
                2.0 * c * n.z,
                d * d - c * c,
            ])))
        }
        _ => None,
    }
}
