//! Triangle primitive: the Cauchy kernel integrated over a triangle, area measure
//! (docs/algorithm.md §1.2), divided by `2 q s⁴` (not HyperFun's `2 q s`).
//!
//! The frame is docs/algorithm.md's: origin at the foot `f` of the altitude from the vertex opposite
//! the longest edge `A1A2`, `û` along that edge, `v̂` towards `A3`, so in-plane coordinates
//! are `A1 = (-a1, 0)`, `A2 = (a2, 0)`, `A3 = (0, h)`. docs/algorithm.md's three terms
//! `(k/A)(…) + (m/B)(…) + (v/C)(…)` are one term per edge of the whole triangle (the two
//! halves' shared altitude terms cancel): for an edge at in-plane distance `δ` from the
//! point's projection (positive inside), whose ends lie at `τa < τb` along it,
//! `W² = q + δ²` and `B_e = atan(τb/W) - atan(τa/W)`, the term is `(δ/W)·B_e` (for
//! `A1A2`: `δ = v`, `W = C`; for `A1A3`: `δ/W = k/A`; for `A2A3`: `δ/W = m/B`), and
//! `F = Σ_e (δ/W) B_e / (2 q s⁴)` with `q = 1/s² + t²` (`t` the distance from the plane, so
//! `q ≥ 1/s²`: it never vanishes, also in the plane).
//!
//! That sum is exact everywhere and has no cancellation over the triangle. Outside it, its
//! terms are `O(1)` while their sum is `O(q)` (a loss of `(s·size)²·(distance/size)³`
//! ulps in the plane), because `Σ_e (δ/W) B_e = Σ_e A_e - q Σ_e I_e` where `A_e` is the
//! planar angle the edge subtends (`Σ A_e = 0` outside) and
//! `I_e = δ ∫ dτ / ((δ² + τ²)(W² + τ²))`. So outside (clear of the boundary) we evaluate
//! `F = -Σ_e I_e / (2 s⁴)` with each `I_e` written so the factor `q` is exact:
//! `I_e = atan2(q Y, X)/q + B_e/(W(W + δ))` (`A_e - B_e` as the argument of a product), or,
//! when the edge is seen end-on from far along its own line, the cancellation-free series
//! in `1/τ` (the segment's device). The 2π of an inside point is never formed.

use super::Scale;
use crate::arith::{Lits, Real, V3};
use glam::DVec3;

/// Points clear of every edge line by more than this fraction of the longest edge, on the
/// outside, take the exterior form (near the boundary the interior form loses at most
/// `(s · margin)²` ulps, and the exterior form would need the angles at the vertices).
const EXTERIOR_MARGIN: f64 = 1e-3;
/// The end-on series is used when the nearer end is at least this many `W` away along the
/// edge's line; its tail is then below 1e-17.
const END_ON_SWITCH: f64 = 8.0;
const SERIES_TERMS: usize = 10;
/// Points farther than this many longest edges from the centroid use the far-field rule.
pub const FAR_FIELD: f64 = 8.0;
/// Gauss–Legendre nodes per direction of the far-field rule (exact to total degree 2m-2).
const FAR_NODES: usize = 12;

/// One edge in the triangle's plane coordinates: start `o`, unit tangent `t`
/// (counterclockwise), inward unit normal `n` and length, as `[o, t, n, len]`.
#[derive(Clone, Debug)]
struct Edge(Lits<7>);

impl Edge {
    fn new(a: [f64; 2], b: [f64; 2]) -> Self {
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len = dx.hypot(dy);
        let t = [dx / len, dy / len];
        Self(Lits::new([a[0], a[1], t[0], t[1], -t[1], t[0], len]))
    }
}

/// Slots of an [`Edge`]'s constants.
const O0: usize = 0;
const O1: usize = 1;
const T0: usize = 2;
const T1: usize = 3;
const N0: usize = 4;
const N1: usize = 5;
const LEN: usize = 6;

/// A proper triangle's frame: altitude foot `f`, unit `û` along the longest edge, `v̂`
/// towards the opposite vertex, unit normal `n̂ = û × v̂`, and the lengths `a1`, `a2`, `h`.
#[derive(Clone, Debug)]
pub struct Triangle {
    /// Foot `f` of the altitude from `A3` onto the longest edge `A1A2`: the frame's origin
    /// (docs/algorithm.md §1.2).
    pub foot: DVec3,
    /// Unit `û` along the longest edge, from `A1` towards `A2`.
    pub u: DVec3,
    /// Unit `v̂` from the foot towards the opposite vertex `A3`.
    pub v: DVec3,
    /// Unit normal `û × v̂` of the triangle's plane.
    pub normal: DVec3,
    /// `|A1 − f| ≥ 0`: `A1` sits at `(−a1, 0)` in plane coordinates.
    pub a1: f64,
    /// `|A2 − f| ≥ 0`: `A2` sits at `(a2, 0)`; `a1 + a2` is the longest edge's length.
    pub a2: f64,
    /// The altitude `|A3 − f| > 0`: `A3` sits at `(0, h)`.
    pub h: f64,
    edges: [Edge; 3],
    /// `foot`, `u`, `v`, `normal` and the centroid for the datapaths (see [`Lits`]).
    frame: [Lits<3>; 5],
    /// The squared distance from the centroid beyond which the far-field rule is used,
    /// and the exterior form's margin (negative).
    far2_margin: Lits<2>,
    /// Far-field cubature: points and weights (area measure).
    rule: Vec<(Lits<3>, f64)>,
}

impl Triangle {
    /// Frame of the triangle; `None` when its longest edge or its altitude is zero.
    pub fn new(vertices: [DVec3; 3]) -> Option<Self> {
        let [a1v, a2v, a3v] = longest_edge_first(vertices);
        let edge = a2v - a1v;
        let len = edge.length();
        if !(len > 0.0 && len.is_finite()) {
            return None;
        }
        let u = edge / len;
        let a1 = (a3v - a1v).dot(u);
        let foot = a1v + u * a1;
        let up = a3v - foot;
        let h = up.length();
        if !(h > 0.0 && h.is_finite()) {
            return None;
        }
        let v = up / h;
        let a2 = len - a1;
        let (p1, p2, p3) = ([-a1, 0.0], [a2, 0.0], [0.0, h]);
        let normal = u.cross(v);
        let centroid = (a1v + a2v + a3v) / 3.0;
        Some(Self {
            foot,
            u,
            v,
            normal,
            a1,
            a2,
            h,
            edges: [Edge::new(p1, p2), Edge::new(p2, p3), Edge::new(p3, p1)],
            frame: [foot, u, v, normal, centroid].map(Lits::vec),
            far2_margin: Lits::new([(FAR_FIELD * len).powi(2), -EXTERIOR_MARGIN * (a1 + a2)]),
            rule: duffy_rule(a1v, a2v, a3v)
                .into_iter()
                .map(|(x, w)| (Lits::vec(x), w))
                .collect(),
        })
    }

    /// Area `(a1 + a2) h / 2`.
    pub fn area(&self) -> f64 {
        0.5 * (self.a1 + self.a2) * self.h
    }

    /// The constants of `c · F` beyond `s`: `c / (2 s⁴)` (`sf` is `s`).
    pub(crate) fn scale(sf: f64, c: f64) -> [f64; 2] {
        [c / (2.0 * sf.powi(4)), 0.0]
    }

    /// `c` times the unit-density field at `p` for kernel width `s`. `c` and `1 / (2 s⁴)`
    /// are folded into one constant: on a stiff triangle `s⁴` alone overflows a
    /// fixed-point field datapath.
    pub(crate) fn field<R: Real>(&self, p: V3<R>, s: R, k: &Scale) -> R {
        let [foot, fu, fv, fnormal, centroid] = &self.frame;
        let fm = &self.far2_margin;
        if (p - V3::lit_of(s, centroid)).length_squared() >= s.lit_of(fm, 0) {
            return self.far_field(p, s, k);
        }
        let d = p - V3::lit_of(s, foot);
        let u = d.dot(V3::lit_of(s, fu));
        let v = d.dot(V3::lit_of(s, fv));
        let t = d.dot(V3::lit_of(s, fnormal));
        let s2 = s * s;
        let q = s2.recip() + t * t;
        // Per edge: δ (inward), τa, τb, W², W, B_e.
        let edge = |e: &Edge| {
            let e = &e.0;
            let ru = u - s.lit_of(e, O0);
            let rv = v - s.lit_of(e, O1);
            let along = ru * s.lit_of(e, T0) + rv * s.lit_of(e, T1);
            let delta = ru * s.lit_of(e, N0) + rv * s.lit_of(e, N1);
            let len = s.lit_of(e, LEN);
            let ta = -along;
            let tb = len - along;
            let w2 = q + delta * delta;
            let w = w2.sqrt();
            let b = (w * len).atan2(w2 + ta * tb);
            EdgeAt {
                delta,
                ta,
                tb,
                len,
                w,
                b,
            }
        };
        let geo = [
            edge(&self.edges[0]),
            edge(&self.edges[1]),
            edge(&self.edges[2]),
        ];
        let margin = s.lit_of(fm, 1);
        let outside = geo.iter().any(|g| g.delta < margin);
        let k = s.lit_of(&k.k, 1);
        if outside {
            let sum = geo.iter().fold(s.zero_like(), |acc, g| acc + g.integral(q));
            -(sum * k)
        } else {
            let sum = geo
                .iter()
                .fold(s.zero_like(), |acc, g| acc + g.delta / g.w * g.b);
            sum * k / q
        }
    }
}

impl Triangle {
    /// Far from the triangle the edge terms cancel (a loss of `(L/h)·(D/L)²` ulps); there the
    /// kernel is analytic over the triangle with a complex radius ≥ 0.41 D, so a fixed
    /// Gauss rule converges like `(0.67 L / 0.41 D)^(2m)` — below 1e-16 at `D ≥ 8 L`.
    fn far_field<R: Real>(&self, p: V3<R>, s: R, k: &Scale) -> R {
        let one = s.lit(1.0);
        let s2 = s * s;
        self.rule
            .iter()
            .zip(&k.rule)
            .fold(s.zero_like(), |acc, ((x, _), cw)| {
                let e = one + s2 * (p - V3::lit_of(s, x)).length_squared();
                acc + s.lit_of(cw, 0) / e / e
            })
    }

    /// Its constants by name, for the root solver's memory image ([`super::table`]); the
    /// far-field rule's points are [`Triangle::visit_rule`]'s.
    pub(crate) fn visit(&mut self, v: &mut super::table::Visitor<'_>) {
        use super::table::{lits, vec3};
        for (name, l) in ["foot", "u", "v", "normal", "centroid"]
            .into_iter()
            .zip(&mut self.frame)
        {
            vec3(v, name, l);
        }
        let names = [
            [
                "edge0.o0",
                "edge0.o1",
                "edge0.t0",
                "edge0.t1",
                "edge0.n0",
                "edge0.n1",
                "edge0.len",
            ],
            [
                "edge1.o0",
                "edge1.o1",
                "edge1.t0",
                "edge1.t1",
                "edge1.n0",
                "edge1.n1",
                "edge1.len",
            ],
            [
                "edge2.o0",
                "edge2.o1",
                "edge2.t0",
                "edge2.t1",
                "edge2.n0",
                "edge2.n1",
                "edge2.len",
            ],
        ];
        for (n, e) in names.into_iter().zip(&mut self.edges) {
            lits(v, n, &mut e.0);
        }
        lits(v, ["far2", "margin"], &mut self.far2_margin);
    }

    /// Point `k` of the far-field rule (`x`, `y`, `z`), by name.
    pub(crate) fn visit_rule(&mut self, k: usize, v: &mut super::table::Visitor<'_>) {
        super::table::lits(v, ["x", "y", "z"], &mut self.rule[k].0);
    }

    /// Points of the far-field rule.
    pub(crate) fn rule_len(&self) -> usize {
        self.rule.len()
    }

    /// The far-field rule's weights times `c`, each one constant.
    pub(crate) fn rule_weights(&self, c: f64) -> Vec<Lits<1>> {
        self.rule.iter().map(|(_, w)| Lits::new([c * w])).collect()
    }
}

/// Gauss–Legendre nodes and weights on `[0, 1]`, by Newton's method on `P_m`.
fn gauss_legendre(m: usize) -> Vec<(f64, f64)> {
    (0..m)
        .map(|i| {
            let mut x = (std::f64::consts::PI * (i as f64 + 0.75) / (m as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (mut p0, mut p1) = (1.0, x);
                for k in 2..=m {
                    let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
                    p0 = p1;
                    p1 = p2;
                }
                dp = m as f64 * (x * p1 - p0) / (x * x - 1.0);
                let dx = p1 / dp;
                x -= dx;
                if dx.abs() < 1e-16 {
                    break;
                }
            }
            (0.5 * (1.0 + x), 1.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// A product Gauss rule on the triangle through the Duffy map
/// `a + ξ(b - a) + ξη(c - b)` (Jacobian `2·area·ξ`), exact to total degree `2m - 2`.
fn duffy_rule(a: DVec3, b: DVec3, c: DVec3) -> Vec<(DVec3, f64)> {
    let gl = gauss_legendre(FAR_NODES);
    let area2 = (b - a).cross(c - a).length();
    let mut rule = Vec::with_capacity(gl.len() * gl.len());
    for &(xi, wx) in &gl {
        for &(eta, wy) in &gl {
            rule.push((
                a + (b - a) * xi + (c - b) * (xi * eta),
                area2 * xi * wx * wy,
            ));
        }
    }
    rule
}

/// One edge as seen from the point.
struct EdgeAt<R> {
    delta: R,
    ta: R,
    tb: R,
    len: R,
    w: R,
    b: R,
}

impl<R: Real> EdgeAt<R> {
    /// `I_e = δ ∫_τa^τb dτ / ((δ² + τ²)(W² + τ²))`, odd in `δ`, without a `1/q` cancellation.
    fn integral(&self, q: R) -> R {
        let zero = q.zero_like();
        let neg = self.delta < zero;
        let dl = if neg { -self.delta } else { self.delta };
        let (ta, tb, len, w) = (self.ta, self.tb, self.len, self.w);
        let tatb = ta * tb;
        let near = if ta.abs() < tb.abs() {
            ta.abs()
        } else {
            tb.abs()
        };
        let i = if tatb > zero && near >= q.lit(END_ON_SWITCH) * w {
            // σ = 1/τ: I = δ (σa - σb) Σ_n (-1)^n h_n(δ², W²) H_{2n+2}(σa, σb) / (2n+3),
            // with σa - σb = len/(τa τb) and every H a sum of positive terms.
            let (sa, sb) = (ta.recip(), tb.recip());
            let (a, b) = (dl * dl, w * w);
            let one = q.lit(1.0);
            // h_n(a, b) = Σ a^i b^(n-i): h_n = a h_{n-1} + b^n.
            let (mut hn, mut b_pow) = (one, one);
            // H_m(σa, σb) = σa H_{m-1} + σb^m, kept at m = 2n + 2.
            let (mut hm, mut sb_pow) = (one, one);
            let mut sum = zero;
            for n in 0..SERIES_TERMS {
                if n > 0 {
                    b_pow *= b;
                    hn = a * hn + b_pow;
                }
                for _ in 0..2 {
                    sb_pow *= sb;
                    hm = sa * hm + sb_pow;
                }
                let term = hn * hm * q.lit(1.0 / (2 * n + 3) as f64);
                if n % 2 == 0 {
                    sum += term;
                } else {
                    sum -= term;
                }
            }
            dl * len / tatb * sum
        } else {
            // (A_e - (δ/W) B_e)/q = (A_e - B_e)/q + B_e/(W(W + δ)), where A_e - B_e is the
            // argument of (δ² + τaτb + iδL)·conj(W² + τaτb + iWL), whose imaginary part
            // carries the exact factor W - δ = q/(W + δ).
            let y = len * (dl * w - tatb) / (w + dl);
            let x = (dl * dl + tatb) * (w * w + tatb) + dl * w * len * len;
            (q * y).atan2(x) / q + self.b / (w * (w + dl))
        };
        if neg { -i } else { i }
    }
}

/// The vertices reordered so that the first two span the longest edge.
fn longest_edge_first([p0, p1, p2]: [DVec3; 3]) -> [DVec3; 3] {
    let l01 = p0.distance_squared(p1);
    let l12 = p1.distance_squared(p2);
    let l20 = p2.distance_squared(p0);
    if l01 >= l12 && l01 >= l20 {
        [p0, p1, p2]
    } else if l12 >= l20 {
        [p1, p2, p0]
    } else {
        [p2, p0, p1]
    }
}
