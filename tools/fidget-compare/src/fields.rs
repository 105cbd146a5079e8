//! Each primitive's field `fᵢ = wᵢ Fᵢ(p; sᵢ)` as a fidget [`Tree`], one closed form per kind
//! (docs/algorithm.md §1.2, the same frames and `w`, `s` as `convpipe::field`).
//!
//! docs/algorithm.md's forms, valid everywhere, plus those of convpipe's stability branches that
//! `f32` needs (measured by [`crate::check`]): the segment's series far out along its axis,
//! and for stiff arcs (`s r ≥ 30`) the far-side form and an exact `atan2` denominator near
//! the circle. Not ported: the triangle's far-field rule and end-on series, and the arc's
//! near-axis form (`f32` does without them on every bundled scene). Where a form needs a
//! data-dependent choice (the arc's unwrapped angle, the triangle's interior and exterior
//! sums, the branches above) it is a [`select`] or a 0/1 [`less`] mask, each branch finite
//! where it is not chosen (or discarded by the `and` choice).

use convpipe::field::triangle::Triangle;
use convpipe::field::{Primitive, Skeleton};
use fidget::context::Tree;
use glam::DVec3;
use std::f64::consts::PI;

/// `x, y, z` as trees.
#[derive(Clone)]
struct P3 {
    x: Tree,
    y: Tree,
    z: Tree,
}

impl P3 {
    fn axes() -> Self {
        let (x, y, z) = Tree::axes();
        Self { x, y, z }
    }

    /// `self − c`.
    fn minus(&self, c: DVec3) -> Self {
        Self {
            x: self.x.clone() - c.x as f32,
            y: self.y.clone() - c.y as f32,
            z: self.z.clone() - c.z as f32,
        }
    }

    /// `self · u` for a constant `u`.
    fn dot(&self, u: DVec3) -> Tree {
        self.x.clone() * u.x as f32 + self.y.clone() * u.y as f32 + self.z.clone() * u.z as f32
    }

    fn length_squared(&self) -> Tree {
        self.x.square() + self.y.square() + self.z.square()
    }
}

fn k(v: f64) -> Tree {
    Tree::constant(v as f32)
}

/// `a` where `cond ≠ 0`, else `b`: fidget's `and` / `or` choices, so its tape simplification
/// drops the branch an interval proves unused.
fn select(cond: Tree, a: Tree, b: Tree) -> Tree {
    cond.and(a) + cond.not().and(b)
}

/// 1 where `a < b`, else 0.
fn less(a: Tree, b: Tree) -> Tree {
    b.compare(a).max(0.0f32)
}

/// `fᵢ` of one primitive (its own field, ≥ 0).
pub fn primitive(p: &Primitive) -> Tree {
    let (s, w) = (p.s, p.w);
    let at = P3::axes();
    match &p.skeleton {
        Skeleton::Point { center } => point(&at, *center, s, w),
        Skeleton::Segment { a, b } => segment(&at, *a, *b, s, w),
        Skeleton::Arc {
            center,
            normal,
            start,
            angle,
        } => arc(&at, *center, *normal, *start, *angle, s, w),
        Skeleton::Triangle { vertices } => match Triangle::new(*vertices) {
            Some(t) => triangle(&at, &t, s, w),
            // Not reached: convpipe reduced such a triangle to a segment or a point.
            None => k(0.0),
        },
        Skeleton::Plane { point, normal } => plane(&at, *point, *normal, s, w),
    }
}

/// `fᵢ` where `p` is within its ε-support (docs/algorithm.md §2's radius `d`, measured from a
/// superset of the skeleton's offset: a torus for an arc, a lower bound of the distance
/// for a triangle), else 0 — the golden model's truncation at its shells, written as an
/// `and` choice so that fidget's tape simplification drops `fᵢ` from tiles outside it.
/// `None` where `fᵢ < ε` everywhere.
pub fn truncated(p: &Primitive, eps: f64) -> Option<Tree> {
    let d = p.support_distance(eps)?;
    if !d.is_finite() {
        return Some(primitive(p));
    }
    let at = P3::axes();
    let dist2 = match &p.skeleton {
        Skeleton::Point { center } => at.minus(*center).length_squared(),
        Skeleton::Segment { a, b } => {
            let l = a.distance(*b);
            let u = (*b - *a) / l;
            let r = at.minus(*a);
            let x = r.dot(u);
            let xc = x.clone().min(l as f32).max(0.0f32);
            let off = P3 {
                x: r.x - xc.clone() * u.x as f32,
                y: r.y - xc.clone() * u.y as f32,
                z: r.z - xc * u.z as f32,
            };
            off.length_squared()
        }
        Skeleton::Arc {
            center,
            normal,
            start,
            ..
        } => {
            let r = start.length();
            let e1 = *start / r;
            let e2 = normal.cross(e1);
            let q = at.minus(*center);
            let rho = (q.dot(e1).square() + q.dot(e2).square()).sqrt();
            (rho - r as f32).square() + q.dot(*normal).square()
        }
        Skeleton::Triangle { vertices } => {
            let tri = Triangle::new(*vertices)?;
            let q = at.minus(tri.foot);
            let (u, v) = (q.dot(tri.u), q.dot(tri.v));
            let corners = [[-tri.a1, 0.0], [tri.a2, 0.0], [0.0, tri.h]];
            // Outside distance to the nearest edge line: a lower bound of the in-plane
            // distance to the triangle.
            let mut out = k(0.0);
            for i in 0..3 {
                let (o, e) = (corners[i], corners[(i + 1) % 3]);
                let len = (e[0] - o[0]).hypot(e[1] - o[1]);
                let n = [-(e[1] - o[1]) / len, (e[0] - o[0]) / len];
                let delta = (u.clone() - o[0] as f32) * n[0] as f32
                    + (v.clone() - o[1] as f32) * n[1] as f32;
                out = out.max(-delta);
            }
            q.dot(tri.normal).square() + out.square()
        }
        Skeleton::Plane { point, normal } => at.minus(*point).dot(*normal).square(),
    };
    let inside = k(d * d).compare(dist2).max(0.0f32);
    Some(inside.and(primitive(p)))
}

/// `w / (1 + s²|p − c|²)²`, as `(√w / q)²`.
fn point(at: &P3, c: DVec3, s: f64, w: f64) -> Tree {
    let q = at.minus(c).length_squared() * (s * s) as f32 + 1.0f32;
    (k(w.sqrt()) / q).square()
}

/// docs/algorithm.md's second segment form (the one that keeps its accuracy far along the
/// axis; docs/field.md gives its `f32` error): `l (P² + m) / (2 P² eₐ e_b) + atan2(s l P, P² − m) / (2 s P³)`, `m = s² x (l − x)`.
fn segment(at: &P3, a: DVec3, b: DVec3, s: f64, w: f64) -> Tree {
    let l = a.distance(b);
    let u = (b - a) / l;
    let d = at.minus(a);
    let x = d.dot(u);
    // Squared distance from the axis from the rejection (no |d|² − x² cancellation).
    let r = P3 {
        x: d.x.clone() - x.clone() * u.x as f32,
        y: d.y.clone() - x.clone() * u.y as f32,
        z: d.z.clone() - x.clone() * u.z as f32,
    };
    let rho2 = r.length_squared();
    let s2 = (s * s) as f32;
    let p2 = rho2.clone() * s2 + 1.0f32;
    let pp = p2.sqrt();
    let lx = k(l) - x.clone();
    let ea = (rho2.clone() + x.square()) * s2 + 1.0f32;
    let eb = (rho2 + lx.square()) * s2 + 1.0f32;
    let m = x.clone() * lx * s2;
    let first = k(w * l / 2.0) / ea * ((p2.clone() + m.clone()) / p2.clone()) / eb;
    let second = (pp.clone() * (s * l) as f32).atan2(p2.clone() - m) * (w / (2.0 * s)) as f32
        / p2.clone()
        / pp.clone();
    // Beyond an end, at least `AXIS_SWITCH` kernel widths (P/s) past it, the two terms
    // cancel (a loss of (s·past/P)² ulps: 6e-4 at 100 in f32); there F = (J(yn) − J(yf))/(sP³)
    // with y = P/(s τ) at the near and far ends, a series in y ≤ 1/8 without cancellation.
    const AXIS_SWITCH: f64 = 8.0;
    let past = (-x.clone()).max(x - l as f32);
    let beyond = less(pp.clone() * AXIS_SWITCH as f32, past.clone() * s as f32);
    // Clamped so that the unselected branch stays finite (y ≤ 1/8 everywhere).
    let tn = past.max(pp.clone() * (AXIS_SWITCH / s) as f32);
    let tf = tn.clone() + l as f32;
    let yn = pp.clone() / (tn.clone() * s as f32);
    let yf = pp.clone() / (tf.clone() * s as f32);
    let dy = pp.clone() * l as f32 / (tn * tf * s as f32);
    let far = j_diff(&yn, &yf, dy) * w as f32 / (pp.clone() * p2 * s as f32);
    select(beyond, far, first + second)
}

/// `J(hi) − J(lo)` for `0 ≤ lo ≤ hi ≤ 1/8`, `d = hi − lo` given exactly: `J(y) = (atan y −
/// y/(1 + y²))/2 = Σₖ (−1)^(k+1) k/(2k+1) y^(2k+1)` and `hi^(2k+1) − lo^(2k+1) = d·hₖ`, `hₖ`
/// a sum of positive terms (convpipe's `series::j_diff`); 6 terms: the tail is below 1e-10.
fn j_diff(hi: &Tree, lo: &Tree, d: Tree) -> Tree {
    let mut h = k(1.0);
    let mut lo_pow = k(1.0);
    let mut sum = k(0.0);
    for n in 1..=6 {
        for _ in 0..2 {
            lo_pow *= lo.clone();
            h = hi.clone() * h + lo_pow.clone();
        }
        let term = h.clone() * (n as f64 / (2 * n + 1) as f64) as f32;
        sum = if n % 2 == 1 { sum + term } else { sum - term };
    }
    d * sum
}

/// docs/algorithm.md's `G(ψ)` form with every `sin ψ`, `cos ψ` multiplied by `ρ` (no `1/ρ`, no
/// trigonometry): `w r [G(θ − φ0) − G(−φ0) + n 2π b/K³]`, the `n 2π` being `+2π` exactly
/// where the principal sum of the two `atan2` terms is ≤ 0 (the unwrapped angle lies in
/// `(0, 2π]`); a full circle is `2π w r b / K³`. Normalised by `b` as convpipe's arc is.
fn arc(at: &P3, center: DVec3, normal: DVec3, start: DVec3, angle: f64, s: f64, w: f64) -> Tree {
    let r = start.length();
    let e1 = start / r;
    let e2 = normal.cross(e1);
    let d = at.minus(center);
    let (x, y, z) = (d.dot(e1), d.dot(e2), d.dot(normal));
    let s2 = s * s;
    let rho2 = x.square() + y.square();
    let z2 = z.square();
    let b = (rho2.clone() + z2.clone() + (r * r) as f32) * s2 as f32 + 1.0f32;
    let kk = 2.0 * r * s2; // c = kk ρ
    let q = k(kk) / b.clone(); // c / (b ρ)
    let rho = rho2.sqrt();
    // K²/b² = (b − c)(b + c)/b², with b − c = 1 + s²((ρ − r)² + z²) exact.
    let bmc = ((rho.clone() - r as f32).square() + z2.clone()) * s2 as f32 + 1.0f32;
    let k2n = bmc.clone() / b.clone() * (q.clone() * rho.clone() + 1.0f32);
    let kkn = k2n.sqrt();
    let k3n = k2n.clone() * kkn.clone();
    let cr = w * r;
    let full = angle >= 2.0 * PI * (1.0 - 1e-12);
    if full {
        return k(2.0 * PI * cr) / b.clone() / (b * k3n);
    }
    let (sn, cs) = angle.sin_cos();
    // ρ cos ψ2, ρ sin ψ2 at ψ2 = θ − φ0: the point seen from the last end's direction.
    let x2 = x.clone() * cs as f32 + y.clone() * sn as f32;
    let y2 = x.clone() * sn as f32 - y.clone() * cs as f32;
    let e_start = ((x.clone() - r as f32).square() + y.square() + z2.clone()) * s2 as f32 + 1.0f32;
    let e_end = ((x2.clone() - r as f32).square() + y2.square() + z2) * s2 as f32 + 1.0f32;
    let qr2 = q.clone() * rho2;
    let stiff = s * r >= FAR_SIDE_SR;
    // `ρ cos ψ − qρ² = (ρ(b cos ψ − c))/b`; for a stiff arc, near the circle and the peak
    // (qρ ≈ 1, cos ψ ≈ 1) that difference cancels, and it is written as
    // `−ρ² sin²ψ/(ρ + ρ cos ψ) + ρ β/b` (both exact) where `cos ψ > 0`.
    let denominator = |xx: &Tree, yy: &Tree| {
        let plain = xx.clone() - qr2.clone();
        if !stiff {
            return plain;
        }
        let exact =
            -yy.square() / (rho.clone() + xx.clone()) + rho.clone() * bmc.clone() / b.clone();
        select(less(k(0.0), xx.clone()), exact, plain)
    };
    let a1 = (kkn.clone() * y.clone()).atan2(denominator(&x, &y));
    let a2 = (kkn * y2.clone()).atan2(denominator(&x2, &y2));
    let sum = a1 + a2;
    // A sum within `TINY` of 0 is an angle near 0 or near 2π, which only θ tells apart.
    const TINY: f64 = 1e-5;
    let t0 = if angle > PI { TINY } else { -TINY };
    let theta = sum.clone() + less(sum, k(t0)) * (2.0 * PI) as f32;
    let bk2 = b.clone() * k2n;
    let c2n = (q.clone() * rho.clone()).square();
    let g_form = (q.clone() * y2.clone()) * cr as f32 / bk2.clone() / e_end
        + (q.clone() * y.clone()) * cr as f32 / bk2 / e_start
        + theta * cr as f32 / b.clone() / (b.clone() * k3n.clone());
    if !stiff {
        return g_form;
    }
    // Stiff arcs: where the kernel's peak (the point's own direction φ0) is off the arc and
    // the point is off the axis, the G(ψ) ends cancel (a loss of ~(s r)² ulps); there
    // convpipe's far-side form: with χ = ψ − π, τ = tan(χ/2), ε = τ √(β/α), α = b + c,
    // β = b − c, the integral is (2/K³)[2b J(ε) + β ε/(1 + ε²)] between the ends.
    let phi0 = y.clone().atan2(x.clone());
    let phi0 = phi0.clone() + less(phi0, k(0.0)) * (2.0 * PI) as f32;
    const MARGIN: f64 = 1e-3;
    let peak_off = less(k(angle + MARGIN), phi0.clone()) * less(phi0, k(2.0 * PI - MARGIN));
    let far = peak_off * less(k(0.25), c2n);
    let ratio = (bmc.clone() / (b.clone() + rho.clone() * kk as f32)).sqrt();
    // ε at an end seen as (ρ cos ψ, ρ sin ψ), from whichever of the two half-angle forms
    // has the larger denominator.
    let eps = |xx: Tree, yy: Tree| {
        select(
            less(xx.clone(), k(0.0)),
            -(yy.clone() * ratio.clone()) / (rho.clone() - xx.clone()),
            -((rho.clone() + xx) * ratio.clone()) / yy,
        )
    };
    let e1 = eps(x, -y);
    let e2 = eps(x2, y2);
    let dj = j_odd(&e2) - j_odd(&e1);
    // ε/(1 + ε²) as 1/(ε + 1/ε): 0 also at ε = 0 and ε = ±∞.
    let ratio_of = |e: &Tree| (e.clone() + e.recip()).recip();
    let dr = ratio_of(&e2) - ratio_of(&e1);
    let far_form = k(2.0 * cr) / b.clone() / (b.clone() * k3n) * (dj * 2.0f32 + bmc / b * dr);
    select(far, far_form, g_form)
}

/// Arcs with `s r` at least this take the far-side form where it applies (in `f32` the
/// G(ψ) form's `(s r)²` ulps stay below 1e-4 under it).
const FAR_SIDE_SR: f64 = 30.0;

/// `J(ε) = (atan ε − ε/(1 + ε²))/2`, odd: directly for `|ε| ≥ 1/4` (no cancellation
/// there), else its power series (`j_diff(y, 0, y)`), evaluated on `|ε|` clamped to 1/4 so
/// that the unselected branch stays finite.
fn j_odd(e: &Tree) -> Tree {
    let a = e.abs();
    let direct = (a.atan() - (a.clone() + a.recip()).recip()) * 0.5f32;
    let small = a.clone().min(0.25f32);
    let series = j_diff(&small, &k(0.0), small.clone());
    e.compare(0.0f32) * select(less(a, k(0.25)), series, direct)
}

/// convpipe's two edge sums (src/field/triangle.rs), selected by where the point projects:
/// inside (or near) the triangle `Σₑ (δ/W) Bₑ / (2 q s⁴)`, exact everywhere but cancelling
/// outside; outside `−Σₑ Iₑ / (2 s⁴)` with `Iₑ = atan2(q Y, X)/q + Bₑ/(W(W + |δ|))`, odd
/// in `δ`. Per edge `δ` is the in-plane distance (inward), `τa < τb` the ends along it,
/// `W² = q + δ²`, `Bₑ = atan2(W L, W² + τa τb)`, `q = 1/s² + t²`.
fn triangle(at: &P3, tri: &Triangle, s: f64, w: f64) -> Tree {
    let d = at.minus(tri.foot);
    let (u, v, t) = (d.dot(tri.u), d.dot(tri.v), d.dot(tri.normal));
    let q = t.square() + (1.0 / (s * s)) as f32;
    let corners = [[-tri.a1, 0.0], [tri.a2, 0.0], [0.0, tri.h]];
    let mut inside = k(0.0);
    let mut outside = k(0.0);
    let mut min_delta: Option<Tree> = None;
    for i in 0..3 {
        let (o, e) = (corners[i], corners[(i + 1) % 3]);
        let (dx, dy) = (e[0] - o[0], e[1] - o[1]);
        let len = dx.hypot(dy);
        let tg = [dx / len, dy / len];
        let n = [-tg[1], tg[0]];
        let ru = u.clone() - o[0] as f32;
        let rv = v.clone() - o[1] as f32;
        let along = ru.clone() * tg[0] as f32 + rv.clone() * tg[1] as f32;
        let delta = ru * n[0] as f32 + rv * n[1] as f32;
        let tatb = -along.clone() * (k(len) - along);
        let w2 = q.clone() + delta.square();
        let wr = w2.sqrt();
        let be = (wr.clone() * len as f32).atan2(w2.clone() + tatb.clone());
        inside += delta.clone() / wr.clone() * be.clone();
        let dl = delta.abs();
        let y = (dl.clone() * wr.clone() - tatb.clone()) * len as f32 / (wr.clone() + dl.clone());
        let x = (dl.square() + tatb.clone()) * (w2 + tatb)
            + dl.clone() * wr.clone() * (len * len) as f32;
        let ie = (q.clone() * y).atan2(x) / q.clone() + be / (wr.clone() * (wr + dl));
        outside += delta.compare(0.0f32) * ie;
        min_delta = Some(match min_delta {
            None => delta,
            Some(m) => m.min(delta),
        });
    }
    let kk = w / (2.0 * s.powi(4));
    let margin = -1e-3 * (tri.a1 + tri.a2);
    let out = less(min_delta.unwrap_or_else(|| k(0.0)), k(margin));
    select(out, -outside * kk as f32, inside * kk as f32 / q)
}

/// `w π / (s² (1 + s² δ²))`.
fn plane(at: &P3, point: DVec3, normal: DVec3, s: f64, w: f64) -> Tree {
    let delta = at.minus(point).dot(normal);
    k(w * PI / (s * s)) / (delta.square() * (s * s) as f32 + 1.0f32)
}
