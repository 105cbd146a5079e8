//! Radii of the ε-support `{ f_i >= ε }` as offsets of the skeleton, from bounds that hold
//! everywhere (proofs in `docs/shells.md`).
//!
//! All bounds rest on one rearrangement argument: a point `p` at distance `>= D` from the
//! skeleton sees every skeleton element at distance `>= D`; since the kernel `h` decreases
//! with distance, the field at `p` is at most the field of the same measure packed as close
//! to `p` as that constraint allows.
//!
//! - point: exact;
//! - segment of length `L`: at most the field at distance `D` from the midpoint of a segment
//!   of length `L` (tighter than docs/algorithm.md's infinite line; equal for `L → ∞`);
//! - triangle of area `A`: at most the field at height `D` above the centre of a disc of
//!   area `A`, `π/s² · (1/(1+s²D²) - 1/(1+s²(D²+A/π)))` (tighter than both the infinite
//!   plane and `A·h(D)`);
//! - arc of length `L`: `L·h(D)` (docs/algorithm.md's; it is attained on the axis of a full circle);
//! - plane: exact.
//!
//! Each radius carries a relative margin of `1e-9`.

use crate::field::{Primitive, Skeleton};
use std::f64::consts::PI;

/// Relative margin added to every radius (covers rounding in the closed forms).
const MARGIN: f64 = 1e-9;

/// `D` such that `f_p < eps` at every point farther than `D` from the skeleton; `None`
/// when `f_p < eps` everywhere.
pub fn support_radius(p: &Primitive, eps: f64) -> Option<f64> {
    support_radius_of(&p.skeleton, p.s, p.w, eps)
}

/// [`support_radius`] from the skeleton, kernel width `s` and weight `w`.
pub fn support_radius_of(skeleton: &Skeleton, s: f64, w: f64, eps: f64) -> Option<f64> {
    if !(eps > 0.0 && s > 0.0 && w > 0.0) {
        return None;
    }
    let k = w / eps;
    let d = match skeleton {
        // (1 + s²D²)² = w/ε
        Skeleton::Point { .. } => offset_from_y(k.sqrt(), s)?,
        Skeleton::Segment { a, b } => segment_radius((*b - *a).length(), s, k)?,
        Skeleton::Triangle {
            vertices: [a, b, c],
        } => {
            let area = 0.5 * (*b - *a).cross(*c - *a).length();
            // π/s² · c'/(y (y + c')) = 1/k with y = 1 + s²D², c' = s²A/π.
            let cc = s * s * area / PI;
            let kk = k * PI * cc / (s * s);
            offset_from_y(0.5 * (-cc + (cc * cc + 4.0 * kk).sqrt()), s)?
        }
        Skeleton::Arc { start, angle, .. } => {
            let l = start.length() * angle;
            offset_from_y((k * l).sqrt(), s)?
        }
        // π / (s² (1 + s²D²)) = 1/k
        Skeleton::Plane { .. } => offset_from_y(k * PI / (s * s), s)?,
    };
    Some(d * (1.0 + MARGIN))
}

/// `D` from `y = 1 + s²D²`; `None` when `y <= 1` (the bound is below ε at `D = 0`).
fn offset_from_y(y: f64, s: f64) -> Option<f64> {
    (y > 1.0 && y.is_finite()).then(|| (y - 1.0).sqrt() / s)
}

/// Unit-density field of a segment of length `l` at distance `dist` from its midpoint,
/// perpendicular: `∫_{-l/2}^{l/2} dt / (1 + s²(D² + t²))²`.
pub fn segment_midpoint_field(l: f64, s: f64, dist: f64) -> f64 {
    let p2 = 1.0 + s * s * dist * dist;
    let p = p2.sqrt();
    let h = 0.5 * l;
    h / (p2 * (p2 + s * s * h * h)) + (s * h / p).atan() / (s * p2 * p)
}

/// Least `D` with `segment_midpoint_field(l, s, D) <= 1/k`, by bisection.
fn segment_radius(l: f64, s: f64, k: f64) -> Option<f64> {
    let target = 1.0 / k;
    if segment_midpoint_field(l, s, 0.0) <= target {
        return None;
    }
    // The infinite line's radius bounds it from above (π/(2s P³) >= the segment's field);
    // a zero-length segment is a point, whose radius bounds it too.
    let line = offset_from_y((k * PI / (2.0 * s)).powf(2.0 / 3.0), s);
    let point = offset_from_y((k * l).sqrt(), s);
    let mut hi = match (line, point) {
        (Some(a), Some(b)) => a.min(b),
        (Some(a), None) | (None, Some(a)) => a,
        (None, None) => return None,
    };
    let mut lo = 0.0;
    // Make sure `hi` is valid (it is by the bounds above; guard against rounding).
    while segment_midpoint_field(l, s, hi) > target {
        hi *= 1.0 + 1e-6;
    }
    while hi - lo > 1e-14 * hi {
        let mid = 0.5 * (lo + hi);
        if segment_midpoint_field(l, s, mid) > target {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    /// Gauss–Legendre-free check: dense midpoint sum of the kernel along the segment.
    #[test]
    fn midpoint_field_matches_quadrature() {
        let (l, s, d) = (3.0, 1.7, 0.8);
        let n = 200_000;
        let dt = l / n as f64;
        let q: f64 = (0..n)
            .map(|i| {
                let t = -0.5 * l + (i as f64 + 0.5) * dt;
                dt / (1.0 + s * s * (d * d + t * t)).powi(2)
            })
            .sum();
        assert!((segment_midpoint_field(l, s, d) / q - 1.0).abs() < 1e-8);
    }

    #[test]
    fn radii_are_below_the_specs_bounds_and_make_the_bound_equal_eps() {
        let (s, w, eps) = (2.0, 3.0, 0.01);
        let k = w / eps;
        let seg = Skeleton::Segment {
            a: DVec3::ZERO,
            b: DVec3::new(4.0, 0.0, 0.0),
        };
        let d = support_radius_of(&seg, s, w, eps).unwrap();
        let line = ((k * PI / (2.0 * s)).powf(2.0 / 3.0) - 1.0).sqrt() / s;
        assert!(d < line);
        assert!((w * segment_midpoint_field(4.0, s, d) / eps - 1.0).abs() < 1e-6);
        let tri = Skeleton::Triangle {
            vertices: [DVec3::ZERO, DVec3::X, DVec3::Y],
        };
        let d = support_radius_of(&tri, s, w, eps).unwrap();
        let plane = ((k * PI / (s * s)) - 1.0).sqrt() / s;
        let mass = ((k * 0.5).sqrt() - 1.0).sqrt() / s;
        assert!(d < plane && d < mass, "{d} {plane} {mass}");
    }
}
