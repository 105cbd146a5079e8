//! Root solver: along one pixel's ray, the field of each live primitive is replaced by C¹
//! piecewise cubics (Hermite from `f` and `df/dt` at the nodes of its depth interval),
//! the interval ends are sorted, the cubics of the primitives active on each piece are
//! summed, and the first root of `p(t) = T` is isolated in Bernstein form by de Casteljau
//! halving (shifts and adds). The paper's two sub-intervals are the default; an adaptive
//! check against the exact field at each piece's midpoint splits pieces where one cubic
//! is not accurate enough (stiff fields), bounded and counted.

use crate::arith::{Dual, Real, V3};
use crate::field::Primitive;

/// Root solver parameters.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Options {
    /// Uniform sub-intervals per primitive interval (the paper: 2, split at `t_mid`).
    pub subintervals: u32,
    /// Check each piece against the exact field at its midpoint and split it when the
    /// cubic is off by more than `refine_tol · T`.
    pub adaptive: bool,
    /// Accepted midpoint error, as a fraction of the threshold `T`.
    pub refine_tol: f64,
    /// Most halvings of one piece by the adaptive check.
    pub max_refine: u32,
    /// Longest piece the adaptive check accepts, in kernel widths `1/s` of its stiffest
    /// active primitive: shorter than the field's features, so no peak hides between
    /// samples.
    pub max_piece_widths: f64,
    /// De Casteljau halvings that isolate a root (depth precision `piece / 2^levels`).
    pub root_levels: u32,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            subintervals: 2,
            adaptive: true,
            refine_tol: 1e-3,
            max_refine: 12,
            max_piece_widths: 2.0,
            root_levels: 24,
        }
    }
}

/// One primitive's depth interval along the ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Span<R> {
    /// Index into the scene's primitives.
    pub prim: u32,
    /// Entry and exit distance, `ta <= tb`.
    pub ta: R,
    pub tb: R,
}

/// Work done for one ray, for the statistics.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RootWork {
    /// Primitive field evaluations (value and `df/dt` at one point).
    pub field_evals: u64,
    /// Pieces examined.
    pub pieces: u64,
    /// Pieces split by the adaptive check.
    pub refinements: u64,
    /// De Casteljau halvings.
    pub bisections: u64,
    /// Pieces skipped because the primitives' field bounds sum below `T`.
    pub bound_skips: u64,
}

/// A ray in the field datapath's format.
#[derive(Clone, Copy, Debug)]
pub struct RayR<R> {
    pub origin: V3<R>,
    pub dir: V3<R>,
}

/// Reusable per-worker buffers, so a frame allocates nothing per pixel.
#[derive(Debug, Default)]
pub struct Scratch<R> {
    /// Node data per span: `(t, f, df/dt)`, `subintervals + 1` per span.
    nodes: Vec<(R, R, R)>,
    /// Sorted breakpoints.
    breaks: Vec<R>,
    /// Spans active on the current piece.
    active: Vec<u32>,
}

impl<R> Scratch<R> {
    /// Empty buffers.
    pub fn new() -> Self {
        Self {
            nodes: Vec::new(),
            breaks: Vec::new(),
            active: Vec::new(),
        }
    }
}

/// Field and `df/dt` of one primitive at `t`.
#[inline]
pub fn eval_at<R: Real>(p: &Primitive, ray: &RayR<R>, t: R) -> (R, R) {
    let td = Dual::<R, 1>::var(t, 0);
    let lift = |o: R, d: R| td * Dual::constant(d) + Dual::constant(o);
    let q = V3::new(
        lift(ray.origin.x, ray.dir.x),
        lift(ray.origin.y, ray.dir.y),
        lift(ray.origin.z, ray.dir.z),
    );
    let f = p.field(q);
    (f.v, f.d[0])
}

/// Hermite cubic through `(t0, f0, d0)`, `(t1, f1, d1)`: value and derivative at `t`.
#[inline]
fn hermite<R: Real>(n0: (R, R, R), n1: (R, R, R), t: R) -> (R, R) {
    let (t0, f0, d0) = n0;
    let (t1, f1, d1) = n1;
    let h = t1 - t0;
    let one = h.lit(1.0);
    let zero = h.zero_like();
    if !(h > zero) {
        return (f0, d0);
    }
    let ih = h.recip();
    let s = (t - t0) * ih;
    let s2 = s * s;
    let s3 = s2 * s;
    let two = h.lit(2.0);
    let three = h.lit(3.0);
    let h00 = two * s3 - three * s2 + one;
    let h10 = s3 - two * s2 + s;
    let h01 = three * s2 - two * s3;
    let h11 = s3 - s2;
    let v = h00 * f0 + h10 * h * d0 + h01 * f1 + h11 * h * d1;
    let six = h.lit(6.0);
    let g00 = (six * s2 - six * s) * ih;
    let g10 = three * s2 - h.lit(4.0) * s + one;
    let g01 = (six * s - six * s2) * ih;
    let g11 = three * s2 - two * s;
    let d = g00 * f0 + g10 * d0 + g01 * f1 + g11 * d1;
    (v, d)
}

/// Bernstein control points of `p - T` on `[a, b]` from Hermite end data.
#[inline]
fn bernstein<R: Real>(a: R, b: R, pa: (R, R), pb: (R, R), t: R) -> [R; 4] {
    let third = (b - a) * a.lit(1.0 / 3.0);
    [
        pa.0 - t,
        pa.0 + third * pa.1 - t,
        pb.0 - third * pb.1 - t,
        pb.0 - t,
    ]
}

/// First `t` in `[a, b]` where the cubic with control points `c` reaches 0 from below
/// (or `a` if it starts at or above 0), by de Casteljau halving.
fn first_root<R: Real>(
    c: [R; 4],
    a: R,
    b: R,
    level: u32,
    levels: u32,
    budget: &mut u32,
    work: &mut RootWork,
) -> Option<R> {
    let zero = a.zero_like();
    if c[0] >= zero {
        return Some(a);
    }
    if c[1] < zero && c[2] < zero && c[3] < zero {
        return None;
    }
    if level >= levels || *budget == 0 {
        // Nearly linear here: the chord's crossing, or the middle for a touching root.
        if c[3] >= zero {
            let k = c[0] / (c[0] - c[3]);
            return Some(a + (b - a) * k);
        }
        return Some(a + (b - a).shr(1));
    }
    *budget -= 1;
    work.bisections += 1;
    let l1 = (c[0] + c[1]).shr(1);
    let m12 = (c[1] + c[2]).shr(1);
    let r2 = (c[2] + c[3]).shr(1);
    let l2 = (l1 + m12).shr(1);
    let r1 = (m12 + r2).shr(1);
    let mid = (l2 + r1).shr(1);
    let m = a + (b - a).shr(1);
    first_root([c[0], l1, l2, mid], a, m, level + 1, levels, budget, work)
        .or_else(|| first_root([mid, r1, r2, c[3]], m, b, level + 1, levels, budget, work))
}

/// The solver for one scene: its primitives, threshold and parameters.
pub struct RootSolver<'a> {
    pub prims: &'a [Primitive],
    /// Field bounds of the same primitives (the adaptive check's safe skip).
    pub bounds: &'a [super::field_bound::Bound],
    pub threshold: f64,
    pub opts: &'a Options,
}

impl<'a> RootSolver<'a> {
    /// The first hit along `ray` given the live primitives' spans, or `None`.
    pub fn solve<R: Real>(
        &self,
        ray: &RayR<R>,
        spans: &[Span<R>],
        scratch: &mut Scratch<R>,
        work: &mut RootWork,
    ) -> Option<R> {
        if spans.is_empty() {
            return None;
        }
        let proto = spans[0].ta;
        let tt = proto.lit(self.threshold);
        let nsub = self.opts.subintervals.max(1) as usize;
        let stride = nsub + 1;
        // Per-span nodes: each primitive's own field at its own nodes (the paper's scheme).
        scratch.nodes.clear();
        scratch.breaks.clear();
        for s in spans {
            let p = &self.prims[s.prim as usize];
            let len = s.tb - s.ta;
            for k in 0..stride {
                let t = if k == 0 {
                    s.ta
                } else if k == nsub {
                    s.tb
                } else {
                    s.ta + len * proto.lit(k as f64 / nsub as f64)
                };
                let (f, d) = eval_at(p, ray, t);
                work.field_evals += 1;
                scratch.nodes.push((t, f, d));
                scratch.breaks.push(t);
            }
        }
        scratch
            .breaks
            .sort_by(|x, y| x.partial_cmp(y).unwrap_or(std::cmp::Ordering::Equal));
        scratch.breaks.dedup_by(|x, y| !(*x > *y));
        let breaks = std::mem::take(&mut scratch.breaks);
        let mut hit = None;
        for w in breaks.windows(2) {
            let (a, b) = (w[0], w[1]);
            if !(b > a) {
                continue;
            }
            scratch.active.clear();
            for (k, s) in spans.iter().enumerate() {
                if !(s.ta > a) && !(s.tb < b) {
                    scratch.active.push(k as u32);
                }
            }
            if scratch.active.is_empty() {
                continue;
            }
            work.pieces += 1;
            // Sum of the active primitives' cubics on this piece.
            let zero = a.zero_like();
            let (mut pa, mut pb) = ((zero, zero), (zero, zero));
            for &k in &scratch.active {
                let nodes = &scratch.nodes[k as usize * stride..(k as usize + 1) * stride];
                let m = (0..nsub)
                    .find(|&m| !(nodes[m + 1].0 < b))
                    .unwrap_or(nsub - 1);
                let (va, da) = hermite(nodes[m], nodes[m + 1], a);
                let (vb, db) = hermite(nodes[m], nodes[m + 1], b);
                pa = (pa.0 + va, pa.1 + da);
                pb = (pb.0 + vb, pb.1 + db);
            }
            let active = std::mem::take(&mut scratch.active);
            let found = self.piece(ray, spans, &active, a, b, pa, pb, tt, 0, false, work);
            scratch.active = active;
            if found.is_some() {
                hit = found;
                break;
            }
        }
        scratch.breaks = breaks;
        hit
    }

    /// Exact sum of the active primitives' field and `df/dt` at `t`.
    fn exact<R: Real>(
        &self,
        ray: &RayR<R>,
        spans: &[Span<R>],
        active: &[u32],
        t: R,
        work: &mut RootWork,
    ) -> (R, R) {
        let zero = t.zero_like();
        let mut sum = (zero, zero);
        for &k in active {
            let (f, d) = eval_at(&self.prims[spans[k as usize].prim as usize], ray, t);
            sum = (sum.0 + f, sum.1 + d);
        }
        work.field_evals += active.len() as u64;
        sum
    }

    /// One piece with cubic end data `pa`, `pb` (exact when `exact_ends`).
    #[allow(clippy::too_many_arguments)]
    fn piece<R: Real>(
        &self,
        ray: &RayR<R>,
        spans: &[Span<R>],
        active: &[u32],
        a: R,
        b: R,
        pa: (R, R),
        pb: (R, R),
        tt: R,
        level: u32,
        exact_ends: bool,
        work: &mut RootWork,
    ) -> Option<R> {
        let c = bernstein(a, b, pa, pb, tt);
        let levels = self.opts.root_levels;
        if self.opts.adaptive {
            let half = (b - a).shr(1);
            let m = a + half;
            // Safe skip: the field cannot reach T anywhere on the piece.
            let mid = ray.origin + ray.dir * m;
            let mut upper = a.zero_like();
            let mut stiff = 0.0f64;
            for &k in active {
                let p = spans[k as usize].prim as usize;
                upper += self.bounds[p].upper(mid, half);
                stiff = stiff.max(self.prims[p].s);
            }
            if upper < tt {
                work.bound_skips += 1;
                return None;
            }
            if level < self.opts.max_refine {
                let long = (b - a).to_f64() * stiff > self.opts.max_piece_widths;
                let fm = self.exact(ray, spans, active, m, work);
                let (pm, _) = hermite((a, pa.0, pa.1), (b, pb.0, pb.1), m);
                let err = (fm.0 - pm).abs();
                if long || err > tt * tt.lit(self.opts.refine_tol) {
                    work.refinements += 1;
                    let (ea, eb) = if exact_ends {
                        (pa, pb)
                    } else {
                        (
                            self.exact(ray, spans, active, a, work),
                            self.exact(ray, spans, active, b, work),
                        )
                    };
                    return self
                        .piece(ray, spans, active, a, m, ea, fm, tt, level + 1, true, work)
                        .or_else(|| {
                            self.piece(ray, spans, active, m, b, fm, eb, tt, level + 1, true, work)
                        });
                }
            }
        }
        let mut budget = 16 * levels.max(1);
        first_root(c, a, b, 0, levels, &mut budget, work)
    }
}
