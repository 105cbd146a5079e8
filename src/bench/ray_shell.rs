//! The per-ray bounding-volume test of Sherstyuk (1999), for a quadric free form: along a
//! ray `p = o + t d` every quadric of the free-form tree is a quadratic in `t`, solved in
//! closed form. A perturbation only adds where its own quadric is positive (eq. 8), so the
//! free form's inside lies in the union of the inside sets of all its quadrics; the hull of
//! that union within `[t_near, t_far]` is the ray's interval, conservative by construction.

use crate::shell::{FreeForm, Quadric};
use glam::DVec3;

/// `a t² + b t + c`: a quadric along a ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quadratic {
    /// Coefficient of `t²`.
    pub a: f64,
    /// Coefficient of `t`.
    pub b: f64,
    /// Constant term: the quadric's value at the ray's origin.
    pub c: f64,
}

impl Quadratic {
    /// Quadric `q` along the ray `o + t d` (the paper's convention: cross and linear terms
    /// carry no factor 2).
    pub fn along(q: &Quadric, o: DVec3, d: DVec3) -> Self {
        let k = &q.a;
        let a = k[0] * d.x * d.x
            + k[1] * d.y * d.y
            + k[2] * d.z * d.z
            + k[3] * d.x * d.y
            + k[4] * d.x * d.z
            + k[5] * d.y * d.z;
        let b = 2.0 * (k[0] * o.x * d.x + k[1] * o.y * d.y + k[2] * o.z * d.z)
            + k[3] * (o.x * d.y + o.y * d.x)
            + k[4] * (o.x * d.z + o.z * d.x)
            + k[5] * (o.y * d.z + o.z * d.y)
            + k[6] * d.x
            + k[7] * d.y
            + k[8] * d.z;
        Self {
            a,
            b,
            c: q.value(o),
        }
    }

    /// Value at `t`.
    #[inline]
    pub fn at(&self, t: f64) -> f64 {
        (self.a * t + self.b) * t + self.c
    }

    /// The hull `[t1, t2]` of `{ t ∈ [lo, hi] : value ≥ 0 }`, or `None` when empty. Real
    /// roots inside `(lo, hi)` split the range; each piece is inside or outside as a whole,
    /// decided at its midpoint (the stable root formula keeps the roots accurate).
    pub fn inside_hull(&self, lo: f64, hi: f64) -> Option<(f64, f64)> {
        if hi.is_nan() || lo.is_nan() || hi < lo {
            return None;
        }
        let mut cuts = [lo, hi, hi, hi];
        let mut n = 1;
        for r in self.roots().into_iter().flatten() {
            if r > lo && r < hi {
                cuts[n] = r;
                n += 1;
            }
        }
        cuts[n] = hi;
        let cuts = &mut cuts[..=n];
        cuts.sort_by(f64::total_cmp);
        let mut hull: Option<(f64, f64)> = None;
        for w in cuts.windows(2) {
            let (p, q) = (w[0], w[1]);
            let inside = if q > p {
                self.at(0.5 * (p + q)) >= 0.0
            } else {
                self.at(p) >= 0.0
            };
            if inside {
                hull = Some(match hull {
                    None => (p, q),
                    Some((a, _)) => (a, q),
                });
            }
        }
        hull
    }

    /// The real roots, by the cancellation-free formula.
    fn roots(&self) -> [Option<f64>; 2] {
        let (a, b, c) = (self.a, self.b, self.c);
        let scale = a.abs().max(b.abs()).max(c.abs());
        if scale == 0.0 || !scale.is_finite() {
            return [None, None];
        }
        if a.abs() <= 1e-14 * scale {
            return if b != 0.0 {
                [Some(-c / b), None]
            } else {
                [None, None]
            };
        }
        let disc = b * b - 4.0 * a * c;
        if disc < 0.0 {
            return [None, None];
        }
        let q = -0.5 * (b + b.signum() * disc.sqrt());
        if q == 0.0 {
            return [Some(0.0), None];
        }
        [Some(q / a), Some(c / q)]
    }
}

/// The ray's interval in the free form `f`: the hull of every tree quadric's inside set
/// within `[lo, hi]`, or `None` when the ray misses them all.
pub fn interval(f: &FreeForm, o: DVec3, d: DVec3, lo: f64, hi: f64) -> Option<(f64, f64)> {
    let mut hull = Quadratic::along(&f.base, o, d).inside_hull(lo, hi);
    for q in &f.perturbations {
        if let Some((a, b)) = interval(q, o, d, lo, hi) {
            hull = Some(match hull {
                None => (a, b),
                Some((x, y)) => (x.min(a), y.max(b)),
            });
        }
    }
    hull
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(s: &mut u64) -> f64 {
        *s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((*s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    #[test]
    fn the_quadratic_is_the_quadric_along_the_ray() {
        let mut s = 3u64;
        for _ in 0..200 {
            let q = Quadric::new(std::array::from_fn(|_| lcg(&mut s)));
            let o = DVec3::new(lcg(&mut s), lcg(&mut s), lcg(&mut s)) * 3.0;
            let d = DVec3::new(lcg(&mut s), lcg(&mut s), lcg(&mut s));
            let p = Quadratic::along(&q, o, d);
            for t in [-2.0, 0.0, 0.7, 3.0] {
                let want = q.value(o + d * t);
                assert!((p.at(t) - want).abs() < 1e-9 * (1.0 + want.abs()));
            }
        }
    }

    #[test]
    fn the_interval_holds_every_inside_sample() {
        let mut s = 9u64;
        let mut rays_inside = 0;
        for _ in 0..200 {
            let base = Quadric::ellipsoid(
                DVec3::new(lcg(&mut s), lcg(&mut s), 5.0 + lcg(&mut s)),
                [DVec3::X, DVec3::Y, DVec3::Z],
                [
                    0.5 + lcg(&mut s).abs(),
                    0.3 + lcg(&mut s).abs(),
                    0.4 + lcg(&mut s).abs(),
                ],
            );
            let pert = Quadric::ellipsoid(
                DVec3::new(lcg(&mut s), lcg(&mut s), 5.0 + lcg(&mut s)),
                [DVec3::X, DVec3::Y, DVec3::Z],
                [0.3, 0.6, 0.2],
            )
            .scaled(3.0);
            let f = FreeForm {
                base,
                perturbations: vec![FreeForm::plain(pert)],
            };
            let d = DVec3::new(0.2 * lcg(&mut s), 0.2 * lcg(&mut s), 1.0).normalize();
            let hull = interval(&f, DVec3::ZERO, d, 1.0, 20.0);
            let mut any = false;
            for k in 0..=2000 {
                let t = 1.0 + 19.0 * k as f64 / 2000.0;
                if f.value(d * t) >= 0.0 {
                    any = true;
                    let (a, b) = hull.expect("an inside sample but no interval");
                    assert!(a <= t + 1e-9 && t <= b + 1e-9, "t={t} outside [{a}, {b}]");
                }
            }
            rays_inside += any as u32;
        }
        assert!(rays_inside > 50, "only {rays_inside} rays met a shell");
    }

    #[test]
    fn an_outward_quadric_gives_the_outer_hull() {
        // 1 - x² ≥ 0 with x = t - 5: inside on [4, 6].
        let p = Quadratic {
            a: -1.0,
            b: 10.0,
            c: -24.0,
        };
        let (a, b) = p.inside_hull(0.0, 10.0).expect("inside");
        assert!((a - 4.0).abs() < 1e-12 && (b - 6.0).abs() < 1e-12);
        assert_eq!(p.inside_hull(7.0, 10.0), None);
        // x² - 1 ≥ 0: inside outside [4, 6]; the hull is the whole range.
        let n = Quadratic {
            a: 1.0,
            b: -10.0,
            c: 24.0,
        };
        assert_eq!(n.inside_hull(0.0, 10.0), Some((0.0, 10.0)));
        assert_eq!(n.inside_hull(4.5, 5.5), None);
    }
}
