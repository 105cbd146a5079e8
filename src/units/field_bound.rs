//! Field bound: an upper bound of one primitive's field over a ball (a piece of a ray
//! seen from its midpoint), from a lower bound of the distance to the skeleton and the
//! kernel's monotone bounds of ALGORITHM.md §2 (a convex primitive's field is at most that
//! of its infinite extension at the same distance; an arc's at most `L · h(d)`).
//!
//! The root solver skips a piece whose bounds sum to less than `T`: no root can be there,
//! whatever a coarse cubic says, and no field sample is spent on it.

use crate::arith::{Real, V3};
use crate::field::{Primitive, Skeleton};
use glam::DVec3;

/// Constants of one primitive's bound, precomputed in `f64`.
#[derive(Clone, Debug)]
pub struct Bound {
    kind: BoundKind,
    /// `w`, `s` of the primitive.
    w: f64,
    s: f64,
}

#[derive(Clone, Debug)]
enum BoundKind {
    /// Distance to a point.
    Point { c: DVec3 },
    /// Distance to a segment `a + u x`, `x ∈ [0, l]`; bounded by the infinite line's field.
    Segment { a: DVec3, u: DVec3, l: f64 },
    /// Distance to a triangle, bounded below by the distance to its plane and to its
    /// circumscribed ball; the plane's field bounds it.
    Triangle {
        o: DVec3,
        n: DVec3,
        c: DVec3,
        r: f64,
    },
    /// Distance to an arc, bounded below by the distance to its full circle; `L · h`.
    Arc {
        c: DVec3,
        n: DVec3,
        r: f64,
        len: f64,
    },
    /// Distance to a plane.
    Plane { o: DVec3, n: DVec3 },
}

impl Bound {
    /// The bound of primitive `p`.
    pub fn new(p: &Primitive) -> Self {
        let kind = match &p.skeleton {
            Skeleton::Point { center } => BoundKind::Point { c: *center },
            Skeleton::Segment { a, b } => {
                let l = (*b - *a).length();
                BoundKind::Segment {
                    a: *a,
                    u: (*b - *a) / l,
                    l,
                }
            }
            Skeleton::Triangle { vertices: v } => {
                let n = (v[1] - v[0]).cross(v[2] - v[0]).normalize();
                let c = (v[0] + v[1] + v[2]) / 3.0;
                let r = v.iter().map(|x| (*x - c).length()).fold(0.0, f64::max);
                BoundKind::Triangle { o: v[0], n, c, r }
            }
            Skeleton::Arc {
                center,
                normal,
                start,
                angle,
            } => BoundKind::Arc {
                c: *center,
                n: *normal,
                r: start.length(),
                len: start.length() * angle,
            },
            Skeleton::Plane { point, normal } => BoundKind::Plane {
                o: *point,
                n: *normal,
            },
        };
        Self {
            kind,
            w: p.w,
            s: p.s,
        }
    }

    /// An upper bound of the primitive's field over the ball of radius `rad` around `p`.
    pub fn upper<R: Real>(&self, p: V3<R>, rad: R) -> R {
        let z = rad.zero_like();
        let one = rad.lit(1.0);
        let s = rad.lit(self.s);
        let s2 = s * s;
        let w = rad.lit(self.w);
        let pi = rad.lit(std::f64::consts::PI);
        let near = |d: R| (d - rad).max(z);
        match &self.kind {
            BoundKind::Point { c } => {
                let d = near((p - V3::lit(rad, *c)).length_squared().sqrt());
                let q = one + s2 * d * d;
                w * (q * q).recip()
            }
            BoundKind::Segment { a, u, l } => {
                let dp = p - V3::lit(rad, *a);
                let x = dp.dot(V3::lit(rad, *u)).max(z).min(rad.lit(*l));
                let foot = V3::lit(rad, *u) * x;
                let d = near((dp - foot).length_squared().sqrt());
                let q = one + s2 * d * d;
                w * pi * (s.shl(1) * q * q.sqrt()).recip()
            }
            BoundKind::Triangle { o, n, c, r } => {
                let dn = (p - V3::lit(rad, *o)).dot(V3::lit(rad, *n)).abs();
                let dc = (p - V3::lit(rad, *c)).length_squared().sqrt() - rad.lit(*r);
                let d = near(dn.max(dc));
                w * pi * (s2 * (one + s2 * d * d)).recip()
            }
            BoundKind::Arc { c, n, r, len } => {
                let dp = p - V3::lit(rad, *c);
                let h = dp.dot(V3::lit(rad, *n));
                let rho = (dp.length_squared() - h * h).max(z).sqrt();
                let e = rho - rad.lit(*r);
                let d = near((e * e + h * h).sqrt());
                let q = one + s2 * d * d;
                w * rad.lit(*len) * (q * q).recip()
            }
            BoundKind::Plane { o, n } => {
                let d = near((p - V3::lit(rad, *o)).dot(V3::lit(rad, *n)).abs());
                w * pi * (s2 * (one + s2 * d * d)).recip()
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::{Kind, Material};

    fn rnd(s: &mut u64) -> f64 {
        *s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    #[test]
    fn bounds_every_sample_in_the_ball() {
        let m = Material {
            radius: 0.3,
            roundness: 0.7,
            color: [0.5; 3],
        };
        let prims = [
            (
                Kind::Point,
                Skeleton::Point {
                    center: DVec3::new(0.1, 0.2, 0.0),
                },
            ),
            (
                Kind::Segment,
                Skeleton::Segment {
                    a: DVec3::new(-1.0, 0.0, 0.0),
                    b: DVec3::new(1.0, 0.3, 0.2),
                },
            ),
            (
                Kind::Triangle,
                Skeleton::Triangle {
                    vertices: [DVec3::ZERO, DVec3::X, DVec3::new(0.2, 0.9, 0.1)],
                },
            ),
            (
                Kind::Arc,
                Skeleton::Arc {
                    center: DVec3::ZERO,
                    normal: DVec3::Z,
                    start: DVec3::X * 0.8,
                    angle: 4.0,
                },
            ),
            (
                Kind::Plane,
                Skeleton::Plane {
                    point: DVec3::ZERO,
                    normal: DVec3::Y,
                },
            ),
        ];
        let mut seed = 5u64;
        for (kind, sk) in prims {
            let p = Primitive::new(kind, sk, m, 0.5).unwrap();
            let b = Bound::new(&p);
            for _ in 0..300 {
                let c = DVec3::new(rnd(&mut seed), rnd(&mut seed), rnd(&mut seed)) * 2.0;
                let rad = rnd(&mut seed).abs() * 0.5;
                let u = b.upper(V3::from(c), rad);
                for _ in 0..20 {
                    let d = DVec3::new(rnd(&mut seed), rnd(&mut seed), rnd(&mut seed));
                    let q = c + d.normalize_or_zero() * rad * rnd(&mut seed).abs();
                    let f = p.field(V3::from(q));
                    assert!(f <= u * (1.0 + 1e-9), "{kind:?}: field {f} above bound {u}");
                }
            }
        }
    }
}
