//! Field bound: an upper bound of one primitive's field over a ball (a piece of a ray
//! seen from its midpoint), from a lower bound of the distance to the skeleton and the
//! kernel's monotone bounds of docs/algorithm.md §2 (a convex primitive's field is at most that
//! of its infinite extension at the same distance; an arc's at most `L · h(d)`).
//!
//! The root solver skips a piece whose bounds sum to less than `T`: no root can be there,
//! whatever a coarse cubic says, and no field sample is spent on it.

use crate::arith::{Lits, Real, V3};
use crate::field::table::{Visitor, lits, vec3};
use crate::field::{Primitive, Skeleton};

/// Constants of one primitive's bound, precomputed in `f64` (and converted once into the
/// datapath that reads them, see [`Lits`]).
#[derive(Clone, Debug)]
pub struct Bound {
    kind: BoundKind,
    /// `s`, `w` of the primitive.
    sw: Lits<2>,
}

#[derive(Clone, Debug)]
enum BoundKind {
    /// Distance to a point.
    Point { c: Lits<3> },
    /// Distance to a segment `a + u x`, `x ∈ [0, l]`; bounded by the infinite line's field.
    Segment { a: Lits<3>, u: Lits<3>, l: Lits<1> },
    /// Distance to a triangle, bounded below by the distance to its plane and to its
    /// circumscribed ball; the plane's field bounds it.
    Triangle {
        o: Lits<3>,
        n: Lits<3>,
        c: Lits<3>,
        r: Lits<1>,
    },
    /// Distance to an arc, bounded below by the distance to its full circle; `L · h`.
    Arc {
        c: Lits<3>,
        n: Lits<3>,
        r: Lits<1>,
        len: Lits<1>,
    },
    /// Distance to a plane.
    Plane { o: Lits<3>, n: Lits<3> },
}

impl Bound {
    /// The bound of primitive `p`.
    pub fn new(p: &Primitive) -> Self {
        let v = Lits::vec;
        let kind = match &p.skeleton {
            Skeleton::Point { center } => BoundKind::Point { c: v(*center) },
            Skeleton::Segment { a, b } => {
                let l = (*b - *a).length();
                BoundKind::Segment {
                    a: v(*a),
                    u: v((*b - *a) / l),
                    l: Lits::new([l]),
                }
            }
            Skeleton::Triangle { vertices: t } => {
                let n = (t[1] - t[0]).cross(t[2] - t[0]).normalize();
                let c = (t[0] + t[1] + t[2]) / 3.0;
                let r = t.iter().map(|x| (*x - c).length()).fold(0.0, f64::max);
                BoundKind::Triangle {
                    o: v(t[0]),
                    n: v(n),
                    c: v(c),
                    r: Lits::new([r]),
                }
            }
            Skeleton::Arc {
                center,
                normal,
                start,
                angle,
            } => BoundKind::Arc {
                c: v(*center),
                n: v(*normal),
                r: Lits::new([start.length()]),
                len: Lits::new([start.length() * angle]),
            },
            Skeleton::Plane { point, normal } => BoundKind::Plane {
                o: v(*point),
                n: v(*normal),
            },
        };
        Self {
            kind,
            sw: Lits::new([p.s, p.w]),
        }
    }

    /// Walks its constants by name (docs/units.md, "Field evaluator"): the skeleton's frame, then
    /// `s` and `w`; export reads them, import writes them.
    fn visit(&mut self, v: &mut Visitor<'_>) {
        match &mut self.kind {
            BoundKind::Point { c } => vec3(v, "c", c),
            BoundKind::Segment { a, u, l } => {
                vec3(v, "a", a);
                vec3(v, "u", u);
                lits(v, ["l"], l);
            }
            BoundKind::Triangle { o, n, c, r } => {
                vec3(v, "o", o);
                vec3(v, "n", n);
                vec3(v, "c", c);
                lits(v, ["r"], r);
            }
            BoundKind::Arc { c, n, r, len } => {
                vec3(v, "c", c);
                vec3(v, "n", n);
                lits(v, ["r"], r);
                lits(v, ["len"], len);
            }
            BoundKind::Plane { o, n } => {
                vec3(v, "o", o);
                vec3(v, "n", n);
            }
        }
        lits(v, ["s", "w"], &mut self.sw);
    }

    /// Every constant the bound reads, by name, in the table's order.
    pub fn constants(&self) -> Vec<(String, f64)> {
        let mut out = Vec::new();
        self.clone()
            .visit(&mut |n: &str, x: &mut f64| out.push((n.to_string(), *x)));
        out
    }

    /// The bound of `like`'s kind whose constants are `values` ([`Bound::constants`]'
    /// order); `None` when their number does not match.
    pub fn from_constants(like: &Primitive, values: &[f64]) -> Option<Bound> {
        let mut b = Bound::new(like);
        if values.len() != b.constants().len() {
            return None;
        }
        let mut it = values.iter();
        b.visit(&mut |_: &str, x: &mut f64| {
            if let Some(&y) = it.next() {
                *x = y;
            }
        });
        Some(b)
    }

    /// An upper bound of the primitive's field over the ball of radius `rad` around `p`.
    #[inline]
    pub fn upper<R: Real>(&self, p: V3<R>, rad: R) -> R {
        let z = rad.zero_like();
        let d = self.distance(p, z);
        self.at_distance(d, rad, z)
    }

    /// The distance from `p` to the skeleton as the bound measures it (to the
    /// circumscribed shapes of the module doc).
    #[inline]
    fn distance<R: Real>(&self, p: V3<R>, z: R) -> R {
        let v = |c: &Lits<3>| V3::lit_of(z, c);
        match &self.kind {
            BoundKind::Point { c } => (p - v(c)).length_squared().sqrt(),
            BoundKind::Segment { a, u, l } => {
                let dp = p - v(a);
                let x = dp.dot(v(u)).max(z).min(z.lit_of(l, 0));
                let foot = v(u) * x;
                (dp - foot).length_squared().sqrt()
            }
            BoundKind::Triangle { o, n, c, r } => {
                let dn = (p - v(o)).dot(v(n)).abs();
                let dc = (p - v(c)).length_squared().sqrt() - z.lit_of(r, 0);
                dn.max(dc)
            }
            BoundKind::Arc { c, n, r, .. } => {
                let dp = p - v(c);
                let h = dp.dot(v(n));
                let rho = (dp.length_squared() - h * h).max(z).sqrt();
                let e = rho - z.lit_of(r, 0);
                (e * e + h * h).sqrt()
            }
            BoundKind::Plane { o, n } => (p - v(o)).dot(v(n)).abs(),
        }
    }

    /// The bound over a ball of radius `rad` whose centre is at distance `d` from the
    /// skeleton: the kernel's monotone bound at `max(d - rad, 0)`.
    #[inline]
    fn at_distance<R: Real>(&self, d: R, rad: R, z: R) -> R {
        let one = rad.lit(1.0);
        let s = rad.lit_of(&self.sw, 0);
        let s2 = s * s;
        let w = rad.lit_of(&self.sw, 1);
        let pi = rad.lit(std::f64::consts::PI);
        let d = (d - rad).max(z);
        match &self.kind {
            BoundKind::Point { .. } => {
                let q = one + s2 * d * d;
                w * (q * q).recip()
            }
            BoundKind::Segment { .. } => {
                let q = one + s2 * d * d;
                w * pi * (s.shl(1) * q * q.sqrt()).recip()
            }
            BoundKind::Triangle { .. } | BoundKind::Plane { .. } => {
                w * pi * (s2 * (one + s2 * d * d)).recip()
            }
            BoundKind::Arc { len, .. } => {
                let q = one + s2 * d * d;
                w * rad.lit_of(len, 0) * (q * q).recip()
            }
        }
    }

    /// An upper bound of the primitive's field on the straight piece from `xa` to `xb`
    /// (midpoint `mid`, half length `half`): the ball bound of [`Bound::upper`], tightened
    /// by the piece's own least distance where it has a closed form — to a point (the
    /// point–segment distance), to a plane, a triangle's plane or an arc's plane (an
    /// affine distance is least at an end unless it changes sign); for a point or a plane
    /// that least distance is exact, so the ball is not formed. A long piece passing far
    /// from a skeleton is then known empty at once instead of after halvings.
    pub fn upper_on<R: Real>(&self, xa: V3<R>, xb: V3<R>, mid: V3<R>, half: R) -> R {
        let z = half.zero_like();
        let signed_least = |o: &Lits<3>, n: &Lits<3>| {
            let (o, n) = (V3::lit_of(z, o), V3::lit_of(z, n));
            let (ha, hb) = ((xa - o).dot(n), (xb - o).dot(n));
            if (ha < z) != (hb < z) {
                z
            } else {
                ha.abs().min(hb.abs())
            }
        };
        let least = match &self.kind {
            BoundKind::Point { c } => {
                let c = V3::lit_of(z, c);
                let v = xb - xa;
                let w0 = c - xa;
                let vv = v.length_squared();
                let k = if vv > z {
                    (w0.dot(v) * vv.recip()).max(z).min(z.lit(1.0))
                } else {
                    z
                };
                return self.at_distance((w0 - v * k).length_squared().sqrt(), z, z);
            }
            // Exact least distances: at least the ball's, which is not needed.
            BoundKind::Plane { o, n } => return self.at_distance(signed_least(o, n), z, z),
            BoundKind::Triangle { o, n, .. } => signed_least(o, n),
            BoundKind::Arc { c, n, .. } => signed_least(c, n),
            BoundKind::Segment { .. } => z,
        };
        let ball = (self.distance(mid, z) - half).max(z);
        self.at_distance(ball.max(least), z, z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::{Kind, Material};
    use glam::DVec3;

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
                let d = DVec3::new(rnd(&mut seed), rnd(&mut seed), rnd(&mut seed));
                let d = d.normalize_or_zero();
                let (xa, xb) = (c - d * rad, c + d * rad);
                let up = b.upper_on(V3::from(xa), V3::from(xb), V3::from(c), rad);
                assert!(
                    up <= u * (1.0 + 1e-12),
                    "{kind:?}: piece bound {up} above ball {u}"
                );
                for _ in 0..20 {
                    let d = DVec3::new(rnd(&mut seed), rnd(&mut seed), rnd(&mut seed));
                    let q = c + d.normalize_or_zero() * rad * rnd(&mut seed).abs();
                    let f = p.field(V3::from(q));
                    assert!(f <= u * (1.0 + 1e-9), "{kind:?}: field {f} above bound {u}");
                    // Samples on the piece itself, against the piece bound.
                    let x = xa + (xb - xa) * (0.5 + 0.5 * rnd(&mut seed));
                    let f = p.field(V3::from(x));
                    assert!(
                        f <= up * (1.0 + 1e-9),
                        "{kind:?}: field {f} above piece bound {up}"
                    );
                }
            }
        }
    }
}
