//! Root solver: along one pixel's ray, the field of each live primitive is replaced by C¹
//! piecewise cubics (Hermite from `f` and `df/dt` at the nodes of its depth interval),
//! the interval ends are sorted, the cubics of the primitives active on each piece are
//! summed, and the first root of `p(t) = T` is isolated in Bernstein form by de Casteljau
//! halving (shifts and adds). The paper's two sub-intervals are the default; an adaptive
//! check against the exact field at each piece's midpoint splits pieces where one cubic
//! is not accurate enough (stiff fields), bounded and counted.
//!
//! Stability measures (docs/algorithm.md §5, `docs/stability.md`), all exact or bounded:
//!
//! - **Field clamp.** Each primitive's contribution is clamped at `C = field_clamp · T`
//!   (`C >= T`) before summing. This leaves the set `{ Σ f_i >= T }`, and so the first root,
//!   exactly unchanged: if some `f_i >= C` the sum is `>= T` with or without the clamp,
//!   otherwise nothing was clamped. It bounds the field datapath's range (a stiff
//!   primitive's own field reaches `w ≈ T (1 + 1/B²)²`), and every kink it introduces lies
//!   past the first root. Its derivative is clamped to `|df_i/dt| <= 2 s f_i`, which the
//!   exact field satisfies (the kernel `(1 + s²r²)⁻²` has `|∇k| <= 2 s k` and each `f_i`
//!   is a positive integral of it), and the value to the primitive's rigorous field bound
//!   at the point: only values broken by the arithmetic are changed (stiff fields in
//!   fixed point: a saturated denominator invents field far from the primitive). A float
//!   arithmetic (`Real::FLOAT`) skips the bound: its value is within rounding of the exact
//!   field, so the bound binds only by rounding (points and planes, whose bound is their
//!   closed form), which no image or depth map sees.
//! - **Root check.** A root found on an accepted piece is checked against the exact
//!   field; when it is off by more than `refine_tol · T`, the piece is split at the root
//!   (which brackets the true one) and solved again.
//! - **Tangent roots.** A piece whose cubic stays below `T` but within the error bound
//!   of it, or touches `T` without crossing, may hide a double root or invent one: the
//!   exact field at the cubic's peak decides (`tangent_roots`).
//! - **Per-ray budget.** All splits of one ray together are bounded by
//!   `ray_refine_budget`; when it is spent the pieces are taken as they are
//!   (`refine_budget_hits`), so no configuration makes a ray run unbounded.

// `!(a > b)` is deliberate here: a NaN compares false and must take the conservative
// branch (no piece, no root), which `a <= b` would not.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

use crate::arith::batch::{Batch, Word};
use crate::arith::stats::function_unit_calls;
use crate::arith::{Dual, Real, V3};
use crate::field::Primitive;
use crate::pipeline::RootOptions;
use std::cell::RefCell;

/// One primitive's depth interval along the ray.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Span<R> {
    /// Index into the scene's primitives.
    pub prim: u32,
    /// Entry and exit distance, `ta <= tb`.
    pub ta: R,
    /// Exit distance along the ray's unit direction (see `ta`).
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
    /// Runs of pieces skipped at once because the primitives' field bounds over the
    /// run's stretch of the ray sum below `T` (their pieces are not examined).
    pub run_skips: u64,
    /// Rays whose refinement budget ran out.
    pub refine_budget_hits: u64,
    /// Near-tangent pieces decided by the exact field (a hit kept or refused).
    pub tangent_roots: u64,
    /// Roots whose exact field was off by more than the tolerance (piece split there).
    pub root_checks_failed: u64,
    /// Field values clamped at `field_clamp · T`, and derivatives clamped to `2 s f`.
    pub field_clamps: u64,
    /// Field evaluations by primitive kind (`field::Kind` order): what the timing model
    /// charges each kind's evaluator.
    pub evals_by_kind: [u64; 5],
    /// Rounds of evaluations by kind: a round is the evaluations one point needs (the
    /// active primitives' fields at a piece end, its midpoint, a root or a peak), which
    /// are independent of each other while each round depends on the one before; a round
    /// counts once for every kind it evaluated.
    pub rounds_by_kind: [u64; 5],
    /// Hermite-to-Bernstein conversions (one per piece whose root is isolated).
    pub conversions: u64,
    /// De Casteljau halvings that locate a near-tangent piece's peak (the root
    /// isolation's own halvings are `bisections`).
    pub peak_halvings: u64,
    /// Roots checked against the exact field (`root_check`).
    pub root_checks: u64,
    /// Function-unit calls of the ray's fixed-point arithmetic (`arith::stats::FU_RECIP`
    /// order: reciprocal, square root, atan2); 0 in floating point.
    pub fu_calls: [u64; 3],
    /// Splits of the current ray (for the budget).
    ray_refinements: u64,
}

impl RootWork {
    /// Add another worker's counts.
    pub fn add(&mut self, o: &RootWork) {
        self.field_evals += o.field_evals;
        self.pieces += o.pieces;
        self.refinements += o.refinements;
        self.bisections += o.bisections;
        self.bound_skips += o.bound_skips;
        self.run_skips += o.run_skips;
        self.refine_budget_hits += o.refine_budget_hits;
        self.tangent_roots += o.tangent_roots;
        self.root_checks_failed += o.root_checks_failed;
        self.field_clamps += o.field_clamps;
        for k in 0..5 {
            self.evals_by_kind[k] += o.evals_by_kind[k];
            self.rounds_by_kind[k] += o.rounds_by_kind[k];
        }
        self.conversions += o.conversions;
        self.peak_halvings += o.peak_halvings;
        self.root_checks += o.root_checks;
        for k in 0..3 {
            self.fu_calls[k] += o.fu_calls[k];
        }
    }

    /// Counts a round for every kind evaluated since `before` (the evaluations by kind
    /// at the round's start).
    #[inline]
    fn round_since(&mut self, before: &[u64; 5]) {
        for (r, (now, was)) in self
            .rounds_by_kind
            .iter_mut()
            .zip(self.evals_by_kind.iter().zip(before))
        {
            *r += u64::from(now > was);
        }
    }

    /// Adds the function-unit calls made since `before` ([`function_unit_calls`]).
    #[inline]
    fn add_fu_since(&mut self, before: [u64; 3]) {
        let now = function_unit_calls();
        for k in 0..3 {
            self.fu_calls[k] += now[k] - before[k];
        }
    }

    /// The stability counters, under their stats names (`RenderStats::extra`).
    pub fn stability_counters(&self) -> [(&'static str, u64); 4] {
        [
            ("refine_budget_hits", self.refine_budget_hits),
            ("tangent_roots", self.tangent_roots),
            ("root_checks_failed", self.root_checks_failed),
            ("field_clamps", self.field_clamps),
        ]
    }

    /// May the current ray split one more piece? Counts the first refusal per ray.
    fn may_split(&mut self, budget: u32) -> bool {
        if self.ray_refinements < u64::from(budget) {
            self.ray_refinements += 1;
            return true;
        }
        if self.ray_refinements == u64::from(budget) {
            self.ray_refinements += 1;
            self.refine_budget_hits += 1;
        }
        false
    }
}

/// A ray in the field datapath's format.
#[derive(Clone, Copy, Debug)]
pub struct RayR<R> {
    /// Where the ray starts: the eye, or the pixel's point on the eye plane (orthographic).
    pub origin: V3<R>,
    /// Unit direction: `t` along it is distance, as in [`Span`].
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
    /// Per node, whether its field is formed (nodes are evaluated when first used).
    formed: Vec<bool>,
    /// Per span, its last exact `(t, f, df/dt)` at a piece end.
    last: Vec<Option<(R, R, R)>>,
    /// The sweep over the pieces ([`Sweep`]).
    sweep: Sweep,
    /// Runs of pieces still to visit, by breakpoint index, the front one last.
    runs: Vec<(u32, u32)>,
}

impl<R> Scratch<R> {
    /// Empty buffers.
    pub fn new() -> Self {
        Self {
            nodes: Vec::new(),
            breaks: Vec::new(),
            active: Vec::new(),
            formed: Vec::new(),
            last: Vec::new(),
            sweep: Sweep::default(),
            runs: Vec::new(),
        }
    }
}

thread_local! {
    /// The buffers of the rays solved on a [`Batch`]'s words (per worker, as [`Scratch`]
    /// is for the rays solved on their own values).
    static WORDS: RefCell<(Scratch<Word>, Vec<Span<Word>>)> =
        RefCell::new((Scratch::new(), Vec::new()));
}

/// Below this many spans the pieces' active spans are found by testing every span on
/// every piece; from it on by [`Sweep`] (the same spans in the same order).
const SWEEP_MIN: usize = 8;

/// The fewest pieces a run the root solver tries to skip at once has (shorter runs go
/// piece by piece).
const RUN_MIN: u32 = 4;

/// The spans active on each piece of a ray with many spans, without testing every span
/// on every piece: a span is active on the pieces from the breakpoint of its entry to
/// the one of its exit (both are breakpoints), so the pieces are swept in order with a
/// bit per span set at its entry and cleared at its exit.
#[derive(Debug, Default)]
struct Sweep {
    /// `(breakpoint index, span)` of the entries and of the exits, each sorted.
    starts: Vec<(u32, u32)>,
    ends: Vec<(u32, u32)>,
    /// The spans active on the current piece, a bit each.
    live: Vec<u64>,
    /// The next entry and exit to apply.
    next_start: usize,
    next_end: usize,
}

impl Sweep {
    /// Prepares the sweep over the pieces between `breaks`, or `false` when they are not
    /// strictly increasing or a span end is not one of them (NaN, unordered values): the
    /// plain test decides then.
    fn start<R: Real>(&mut self, spans: &[Span<R>], breaks: &[R]) -> bool {
        if !breaks.windows(2).all(|w| w[0] < w[1]) {
            return false;
        }
        self.starts.clear();
        self.ends.clear();
        let at = |t: R| {
            let i = breaks.partition_point(|x| *x < t);
            (i < breaks.len() && breaks[i] == t).then_some(i as u32)
        };
        for (k, s) in spans.iter().enumerate() {
            let (Some(ia), Some(ib)) = (at(s.ta), at(s.tb)) else {
                return false;
            };
            self.starts.push((ia, k as u32));
            self.ends.push((ib, k as u32));
        }
        self.starts.sort_unstable();
        self.ends.sort_unstable();
        self.live.clear();
        self.live.resize(spans.len().div_ceil(64), 0);
        self.next_start = 0;
        self.next_end = 0;
        true
    }

    /// The spans active on piece `j` (from `breaks[j]` to `breaks[j + 1]`) into
    /// `active`, in span order; pieces are visited in increasing `j`.
    fn piece(&mut self, j: u32, active: &mut Vec<u32>) {
        while let Some(&(i, k)) = self.starts.get(self.next_start)
            && i <= j
        {
            self.live[k as usize / 64] |= 1 << (k % 64);
            self.next_start += 1;
        }
        while let Some(&(i, k)) = self.ends.get(self.next_end)
            && i <= j
        {
            self.live[k as usize / 64] &= !(1 << (k % 64));
            self.next_end += 1;
        }
        active.clear();
        for (w, &bits) in self.live.iter().enumerate() {
            let mut b = bits;
            while b != 0 {
                active.push(w as u32 * 64 + b.trailing_zeros());
                b &= b - 1;
            }
        }
    }
}

/// The point `origin + dir · t` of `ray` on dual numbers, `t` the variable: what the
/// field evaluator gets along a ray (its value parts are the point, its derivative parts
/// the direction).
#[inline]
pub fn ray_point<R: Real>(ray: &RayR<R>, t: R) -> V3<Dual<R, 1>> {
    let td = Dual::<R, 1>::var(t, 0);
    let lift = |o: R, d: R| td * Dual::constant(d) + Dual::constant(o);
    V3::new(
        lift(ray.origin.x, ray.dir.x),
        lift(ray.origin.y, ray.dir.y),
        lift(ray.origin.z, ray.dir.z),
    )
}

/// Field and `df/dt` of one primitive at `t`.
#[inline]
pub fn eval_at<R: Real>(p: &Primitive, ray: &RayR<R>, t: R) -> (R, R) {
    let f = p.field(ray_point(ray, t));
    (f.v, f.d[0])
}

/// [`eval_at`] with the stability clamp: the value in `[0, min(cap, U(x))]`, `U` the
/// primitive's rigorous field bound at the point (the derivative 0 where `cap` binds), and
/// `|df/dt| <= 2 s f` (the exact field's own bounds, see the module doc). On the exact
/// field nothing changes; a value the arithmetic broke (a saturated denominator far from a
/// stiff primitive reads as a field of 25 where it is 1e-10) is brought back into range.
#[inline]
fn eval_clamped<R: Real>(
    p: &Primitive,
    bound: &super::field_bound::Bound,
    ray: &RayR<R>,
    t: R,
    cap: Option<R>,
    work: &mut RootWork,
) -> (R, R) {
    let (f, d) = eval_at(p, ray, t);
    let Some(cap) = cap else {
        return (f, d);
    };
    let zero = f.zero_like();
    // The bound first: a broken value above the cap must not pass as a clamped hit. A
    // float closed form is within rounding of the exact field, which the bound bounds.
    let u = if R::FLOAT {
        f
    } else {
        bound.upper(ray.origin + ray.dir * t, zero)
    };
    let f = if f > u {
        work.field_clamps += 1;
        u
    } else if f < zero {
        // Every primitive's field is positive.
        work.field_clamps += 1;
        zero
    } else {
        f
    };
    if f >= cap {
        if f > cap || d != zero {
            work.field_clamps += 1;
        }
        return (cap, zero);
    }
    let lim = f * f.lit_of(p.clamp_slope(), 0);
    if d > lim {
        work.field_clamps += 1;
        (f, lim)
    } else if d < zero - lim {
        work.field_clamps += 1;
        (f, zero - lim)
    } else {
        (f, d)
    }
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
pub fn bernstein<R: Real>(a: R, b: R, pa: (R, R), pb: (R, R), t: R) -> [R; 4] {
    let third = (b - a) * a.lit(1.0 / 3.0);
    [
        pa.0 - t,
        pa.0 + third * pa.1 - t,
        pb.0 - third * pb.1 - t,
        pb.0 - t,
    ]
}

/// First `t` in `[a, b]` where the cubic with control points `c` reaches 0 from below
/// (or `a` if it starts at or above 0), by de Casteljau halving: at most `levels` deep and
/// `budget` halvings in all (each one spent is a bisection). A leaf that touches 0 without
/// crossing is a tangent candidate: `touch` decides it (true: a hit there).
fn first_root<R: Real, F: FnMut(R) -> bool>(
    c: [R; 4],
    a: R,
    b: R,
    levels: u32,
    budget: &mut u32,
    touch: &mut F,
) -> Option<R> {
    let zero = a.zero_like();
    if c[0] >= zero {
        return Some(a);
    }
    if c[1] < zero && c[2] < zero && c[3] < zero {
        return None;
    }
    if levels == 0 || *budget == 0 {
        // Nearly linear here: the chord's crossing, or the middle for a touching root.
        if c[3] >= zero {
            let k = c[0] / (c[0] - c[3]);
            return Some(a + (b - a) * k);
        }
        let m = a + (b - a).shr(1);
        return touch(m).then_some(m);
    }
    *budget -= 1;
    let (l, r) = split(c);
    let m = a + (b - a).shr(1);
    first_root(l, a, m, levels - 1, budget, touch)
        .or_else(|| first_root(r, m, b, levels - 1, budget, touch))
}

/// The first root of the cubic with control points `c` on `[a, b]` (or `a` when it
/// starts at or above 0; `None` when it stays below), by de Casteljau halving at most
/// `levels` deep with a budget of `16 · levels` halvings; the halvings spent are added to
/// `bisections`, and `touch` decides a leaf that touches 0 without crossing
/// (docs/units.md, root solver step 4).
pub fn isolate<R: Real, F: FnMut(R) -> bool>(
    c: [R; 4],
    a: R,
    b: R,
    levels: u32,
    bisections: &mut u64,
    touch: &mut F,
) -> Option<R> {
    let full = 16 * levels.max(1);
    let mut budget = full;
    let r = first_root(c, a, b, levels, &mut budget, touch);
    *bisections += u64::from(full - budget);
    r
}

/// De Casteljau halves of a cubic's control points.
#[inline]
pub fn split<R: Real>(c: [R; 4]) -> ([R; 4], [R; 4]) {
    let l1 = (c[0] + c[1]).shr(1);
    let m12 = (c[1] + c[2]).shr(1);
    let r2 = (c[2] + c[3]).shr(1);
    let l2 = (l1 + m12).shr(1);
    let r1 = (m12 + r2).shr(1);
    let mid = (l2 + r1).shr(1);
    ([c[0], l1, l2, mid], [mid, r1, r2, c[3]])
}

/// Largest control point.
#[inline]
fn hull_max<R: Real>(c: &[R; 4]) -> R {
    c[0].max(c[1]).max(c[2]).max(c[3])
}

/// Where on `[a, b]` the cubic `c` peaks, to `(b - a) / 2^PEAK_LEVELS`: halving, keeping
/// the half whose control polygon reaches higher (shifts, adds and compares).
fn peak<R: Real>(mut c: [R; 4], mut a: R, mut b: R) -> R {
    for _ in 0..PEAK_LEVELS {
        let (l, r) = split(c);
        let m = a + (b - a).shr(1);
        if hull_max(&l) >= hull_max(&r) {
            (c, b) = (l, m);
        } else {
            (c, a) = (r, m);
        }
    }
    a + (b - a).shr(1)
}

/// Halvings that locate a near-tangent piece's peak.
const PEAK_LEVELS: u32 = 10;

/// The solver for one scene: its primitives, threshold and parameters.
pub struct RootSolver<'a> {
    /// The scene's primitives, indexed by [`Span::prim`].
    pub prims: &'a [Primitive],
    /// Field bounds of the same primitives (the adaptive check's safe skip).
    pub bounds: &'a [super::field_bound::Bound],
    /// Iso-level `T`: a root is where the summed field crosses `T` (docs/algorithm.md §3.4).
    pub threshold: f64,
    /// The `[root_solver]` parameters (sub-intervals, adaptive check, root halvings).
    pub opts: &'a RootOptions,
}

impl<'a> RootSolver<'a> {
    /// The first hit along `ray` given the live primitives' spans, or `None`.
    ///
    /// In fixed point the ray is solved on one [`Batch`] of the field datapath (its
    /// statistics recorded once per ray); a ray whose arithmetic leaves the batch's fast
    /// path is solved again on [`Fx`](crate::arith::fixed::Fx), with the same bits and
    /// counts either way.
    pub fn solve<R: Real>(
        &self,
        ray: &RayR<R>,
        spans: &[Span<R>],
        scratch: &mut Scratch<R>,
        work: &mut RootWork,
    ) -> Option<R> {
        let fu = function_unit_calls();
        if let Some(b) = Batch::of(spans.first()?.ta) {
            let before = *work;
            let hit = WORDS.with_borrow_mut(|(scratch_w, spans_w)| {
                let w = |x: R| b.word(x);
                let v = |x: V3<R>| V3::new(w(x.x), w(x.y), w(x.z));
                let ray_w = RayR {
                    origin: v(ray.origin),
                    dir: v(ray.dir),
                };
                spans_w.clear();
                spans_w.extend(spans.iter().map(|s| Span {
                    prim: s.prim,
                    ta: w(s.ta),
                    tb: w(s.tb),
                }));
                self.solve_on(&ray_w, spans_w, scratch_w, work)
            });
            let hit: Option<Option<R>> = hit.map(|h| b.value(h));
            if !matches!(hit, Some(None)) && b.commit() {
                work.add_fu_since(fu);
                return hit.flatten();
            }
            *work = before;
        }
        let fu = function_unit_calls();
        let hit = self.solve_on(ray, spans, scratch, work);
        work.add_fu_since(fu);
        hit
    }

    /// [`RootSolver::solve`] on any arithmetic (the batch's words or the values).
    fn solve_on<R: Real>(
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
        let cap = self.cap(proto);
        work.ray_refinements = 0;
        let nsub = self.opts.subintervals.max(1) as usize;
        let stride = nsub + 1;
        // Per-span nodes: each primitive's own field at its own nodes (the paper's scheme),
        // formed when a piece first needs them.
        scratch.nodes.clear();
        scratch.formed.clear();
        scratch.breaks.clear();
        scratch.last.clear();
        let zero = proto.zero_like();
        for s in spans {
            let len = s.tb - s.ta;
            for k in 0..stride {
                let t = if k == 0 {
                    s.ta
                } else if k == nsub {
                    s.tb
                } else {
                    s.ta + len * proto.lit(k as f64 / nsub as f64)
                };
                scratch.nodes.push((t, zero, zero));
                scratch.formed.push(false);
                scratch.breaks.push(t);
            }
            scratch.last.push(None);
        }
        scratch
            .breaks
            .sort_by(|x, y| x.partial_cmp(y).unwrap_or(std::cmp::Ordering::Equal));
        scratch.breaks.dedup_by(|x, y| !(*x > *y));
        let breaks = std::mem::take(&mut scratch.breaks);
        let mut ctx = RayCtx {
            solver: self,
            ray,
            spans,
            nodes: &mut scratch.nodes,
            formed: &mut scratch.formed,
            stride,
            last: &mut scratch.last,
            active: std::mem::take(&mut scratch.active),
            work,
            tt,
            tol: tt * tt.lit(self.opts.refine_tol),
            cap,
        };
        let mut hit = None;
        let sweep = spans.len() >= SWEEP_MIN && scratch.sweep.start(spans, &breaks);
        // The pieces front to back, a run of them at a time: with the adaptive check, a run
        // of at least RUN_MIN pieces whose primitives' field bounds on the run's whole
        // stretch of the ray stay below `T` is skipped at once (each of its pieces would
        // be skipped by its own, tighter, bound), and a run that cannot be skipped is
        // halved, front half first.
        let runs = &mut scratch.runs;
        runs.clear();
        runs.push((0, breaks.len().saturating_sub(1) as u32));
        'runs: while let Some((j0, j1)) = runs.pop() {
            if self.opts.adaptive && j1 - j0 >= RUN_MIN {
                let (a, b) = (breaks[j0 as usize], breaks[j1 as usize]);
                if ctx.run_bound(a, b) < tt {
                    ctx.work.run_skips += 1;
                    continue;
                }
                let m = j0 + (j1 - j0) / 2;
                runs.push((m, j1));
                runs.push((j0, m));
                continue;
            }
            for j in j0..j1 {
                let (a, b) = (breaks[j as usize], breaks[j as usize + 1]);
                if sweep {
                    // Spans entering before `b` and leaving after `a`: the test below.
                    scratch.sweep.piece(j, &mut ctx.active);
                }
                if !(b > a) {
                    continue;
                }
                if !sweep {
                    ctx.active.clear();
                    for (k, s) in spans.iter().enumerate() {
                        if !(s.ta > a) && !(s.tb < b) {
                            ctx.active.push(k as u32);
                        }
                    }
                }
                if ctx.active.is_empty() {
                    continue;
                }
                ctx.work.pieces += 1;
                let found = ctx.piece(a, b, End::Cubic(b), End::Cubic(b), 0);
                if found.is_some() {
                    hit = found;
                    break 'runs;
                }
            }
        }
        scratch.active = ctx.active;
        scratch.breaks = breaks;
        hit
    }

    /// The clamp value `field_clamp · T` (never below `T`), or `None` when off.
    fn cap<R: Real>(&self, proto: R) -> Option<R> {
        let k = self.opts.field_clamp;
        (k > 0.0 && k.is_finite()).then(|| proto.lit(self.threshold * k.max(1.0)))
    }
}

/// One ray being solved: what every piece of it reads (the ray, its spans and nodes, the
/// threshold and tolerances), the primitives active on the current piece, and its counts.
struct RayCtx<'s, 'r, R> {
    solver: &'s RootSolver<'s>,
    ray: &'r RayR<R>,
    spans: &'r [Span<R>],
    /// Per-span node data, `stride` per span, and the last exact piece end (as in
    /// [`Scratch`]).
    nodes: &'r mut [(R, R, R)],
    formed: &'r mut [bool],
    stride: usize,
    last: &'r mut [Option<(R, R, R)>],
    /// Spans active on the current piece.
    active: Vec<u32>,
    work: &'r mut RootWork,
    /// Threshold `T`, accepted error `refine_tol · T`, clamp value.
    tt: R,
    tol: R,
    cap: Option<R>,
}

impl<R: Real> RayCtx<'_, '_, R> {
    /// An upper bound of the field on the stretch `[a, b]` of the ray: the sum of the
    /// field bounds on that stretch of the primitives whose spans overlap it, formed until
    /// it reaches `T`.
    fn run_bound(&mut self, a: R, b: R) -> R {
        let half = (b - a).shr(1);
        let ray = self.ray;
        let mid = ray.origin + ray.dir * (a + half);
        let (xa, xb) = (ray.origin + ray.dir * a, ray.origin + ray.dir * b);
        let mut upper = a.zero_like();
        for s in self.spans {
            if upper >= self.tt {
                break;
            }
            if s.ta < b && s.tb > a {
                let bound = &self.solver.bounds[s.prim as usize];
                upper += bound.upper_on(xa, xb, mid, half);
            }
        }
        upper
    }

    /// Exact (clamped) sum of the active primitives' field and `df/dt` at `t`.
    fn exact(&mut self, t: R) -> (R, R) {
        let before = self.work.evals_by_kind;
        let zero = t.zero_like();
        let mut sum = (zero, zero);
        for i in 0..self.active.len() {
            let (f, d) = self.eval(self.active[i] as usize, t);
            sum = (sum.0 + f, sum.1 + d);
        }
        self.work.round_since(&before);
        sum
    }

    /// Exact field at a piece end. An end is a node of every span that starts or ends
    /// there, and often the end of the piece before: the values known there are taken,
    /// not evaluated again (the same values, bit for bit).
    fn exact_end(&mut self, t: R) -> (R, R) {
        let before = self.work.evals_by_kind;
        let zero = t.zero_like();
        let mut sum = (zero, zero);
        for i in 0..self.active.len() {
            let k = self.active[i] as usize;
            let node = (0..self.stride).find(|&j| self.nodes[k * self.stride + j].0 == t);
            let (f, d) = match (node, self.last[k]) {
                (Some(j), _) => self.node(k * self.stride + j),
                (None, Some((tl, f, d))) if tl == t => (f, d),
                (None, _) => {
                    let (f, d) = self.eval(k, t);
                    self.last[k] = Some((t, f, d));
                    (f, d)
                }
            };
            sum = (sum.0 + f, sum.1 + d);
        }
        self.work.round_since(&before);
        sum
    }

    /// Span `k`'s primitive's exact (clamped) field and `df/dt` at `t`, counted.
    #[inline]
    fn eval(&mut self, k: usize, t: R) -> (R, R) {
        let i = self.spans[k].prim as usize;
        let (p, bound) = (&self.solver.prims[i], &self.solver.bounds[i]);
        self.work.field_evals += 1;
        self.work.evals_by_kind[p.kind() as usize] += 1;
        eval_clamped(p, bound, self.ray, t, self.cap, self.work)
    }

    /// Node `n`'s field and `df/dt`, formed now if it was not yet.
    fn node(&mut self, n: usize) -> (R, R) {
        if !self.formed[n] {
            let (t, k) = (self.nodes[n].0, n / self.stride);
            let (f, d) = self.eval(k, t);
            self.nodes[n] = (t, f, d);
            self.formed[n] = true;
        }
        (self.nodes[n].1, self.nodes[n].2)
    }

    /// Sum of the active primitives' cubics at `t` on the piece between two breakpoints
    /// that ends at `b`.
    fn cubic_at(&mut self, t: R, b: R) -> (R, R) {
        let before = self.work.evals_by_kind;
        let zero = t.zero_like();
        let mut sum = (zero, zero);
        let nsub = self.stride - 1;
        for i in 0..self.active.len() {
            let k = self.active[i] as usize;
            let first = k * self.stride;
            let m = (0..nsub)
                .find(|&m| !(self.nodes[first + m + 1].0 < b))
                .unwrap_or(nsub - 1);
            let (n0, n1) = (first + m, first + m + 1);
            let ((f0, d0), (f1, d1)) = (self.node(n0), self.node(n1));
            let (t0, t1) = (self.nodes[n0].0, self.nodes[n1].0);
            let (v, d) = hermite((t0, f0, d0), (t1, f1, d1), t);
            sum = (sum.0 + v, sum.1 + d);
        }
        self.work.round_since(&before);
        sum
    }

    /// The end data a piece's cubic uses at `t` (formed now if it was deferred).
    fn value(&mut self, t: R, e: &mut End<R>) -> (R, R) {
        match *e {
            End::Sum(v) | End::Exact(v) => v,
            End::Cubic(b) => {
                let v = self.cubic_at(t, b);
                *e = End::Sum(v);
                v
            }
            End::Deferred => {
                let v = self.exact_end(t);
                *e = End::Exact(v);
                v
            }
        }
    }

    /// The exact field at an end.
    fn exact_at(&mut self, t: R, e: End<R>) -> (R, R) {
        match e {
            End::Exact(v) => v,
            End::Cubic(_) | End::Sum(_) | End::Deferred => self.exact_end(t),
        }
    }

    /// One piece with end data `ea`, `eb`.
    fn piece(&mut self, a: R, b: R, mut ea: End<R>, mut eb: End<R>, level: u32) -> Option<R> {
        let opts = self.solver.opts;
        let tt = self.tt;
        if !opts.adaptive {
            let (pa, pb) = (self.value(a, &mut ea), self.value(b, &mut eb));
            let c = bernstein(a, b, pa, pb, tt);
            self.work.conversions += 1;
            let bisections = &mut self.work.bisections;
            return isolate(c, a, b, opts.root_levels, bisections, &mut |_| true);
        }
        let half = (b - a).shr(1);
        let m = a + half;
        // Safe skip: the field cannot reach T anywhere on the piece.
        let ray = self.ray;
        let mid = ray.origin + ray.dir * m;
        let mut upper = a.zero_like();
        let mut stiff = 0.0f64;
        let ends = opts
            .segment_bound
            .then(|| (ray.origin + ray.dir * a, ray.origin + ray.dir * b));
        for &k in &self.active {
            let p = self.spans[k as usize].prim as usize;
            stiff = stiff.max(self.solver.prims[p].s);
            // Bounds are positive: once the sum reaches T the rest cannot skip the piece.
            if upper < tt {
                let bound = &self.solver.bounds[p];
                upper += match ends {
                    Some((xa, xb)) => bound.upper_on(xa, xb, mid, half),
                    None => bound.upper(mid, half),
                };
            }
        }
        if upper < tt {
            self.work.bound_skips += 1;
            return None;
        }
        if level < opts.max_refine {
            let long = (b - a).to_f64() * stiff > opts.max_piece_widths;
            if long && self.work.may_split(opts.ray_refine_budget) {
                // Split whatever the midpoint says: nothing is evaluated until a part
                // survives its own bound and needs its ends.
                self.work.refinements += 1;
                let exact = |e: End<R>| match e {
                    End::Cubic(_) | End::Sum(_) => End::Deferred,
                    e => e,
                };
                let (ea, eb) = (exact(ea), exact(eb));
                return self
                    .piece(a, m, ea, End::Deferred, level + 1)
                    .or_else(|| self.piece(m, b, End::Deferred, eb, level + 1));
            }
            if !long {
                let (pa, pb) = (self.value(a, &mut ea), self.value(b, &mut eb));
                let fm = self.exact(m);
                let (pm, _) = hermite((a, pa.0, pa.1), (b, pb.0, pb.1), m);
                let err = (fm.0 - pm).abs();
                if err > self.tol && self.work.may_split(opts.ray_refine_budget) {
                    self.work.refinements += 1;
                    let (xa, xb) = (self.exact_at(a, ea), self.exact_at(b, eb));
                    return self
                        .piece(a, m, End::Exact(xa), End::Exact(fm), level + 1)
                        .or_else(|| self.piece(m, b, End::Exact(fm), End::Exact(xb), level + 1));
                }
            }
        }
        self.accepted(a, b, ea, eb, level)
    }

    /// A piece the adaptive check accepted (adaptive mode): its first root, with the
    /// tangent decision and the check of the root against the exact field.
    fn accepted(&mut self, a: R, b: R, mut ea: End<R>, mut eb: End<R>, level: u32) -> Option<R> {
        let opts = self.solver.opts;
        let (tt, tol) = (self.tt, self.tol);
        let (pa, pb) = (self.value(a, &mut ea), self.value(b, &mut eb));
        let c = bernstein(a, b, pa, pb, tt);
        self.work.conversions += 1;
        let zero = a.zero_like();
        let levels = opts.root_levels;
        if opts.tangent_check && c[0] < zero && c[3] < zero && hull_max(&c) < zero {
            // Below T but within the error bound of it: a double root may hide here.
            if hull_max(&c) + tol >= zero {
                self.work.tangent_roots += 1;
                let tp = peak(c, a, b);
                self.work.peak_halvings += u64::from(PEAK_LEVELS);
                let fp = self.exact(tp);
                if fp.0 < tt {
                    return None;
                }
                // The exact field reaches T by the peak: a crossing lies in [a, tp].
                let xa = self.exact_at(a, ea);
                let cl = bernstein(a, tp, xa, fp, tt);
                self.work.conversions += 1;
                return isolate(cl, a, tp, levels, &mut self.work.bisections, &mut |_| true);
            }
            return None;
        }
        let tangent = opts.tangent_check;
        let mut bisections = 0;
        let r = isolate(c, a, b, levels, &mut bisections, &mut |t| {
            if !tangent {
                return true;
            }
            self.work.tangent_roots += 1;
            self.exact(t).0 >= tt
        });
        self.work.bisections += bisections;
        let r = r?;
        if !opts.root_check || r <= a || level >= opts.max_refine {
            return Some(r);
        }
        let fr = self.exact(r);
        self.work.root_checks += 1;
        if (fr.0 - tt).abs() <= tol || !self.work.may_split(opts.ray_refine_budget) {
            return Some(r);
        }
        // Off by more than the tolerance: split at the root, which brackets the true one.
        self.work.root_checks_failed += 1;
        self.work.refinements += 1;
        let (xa, xb) = (self.exact_at(a, ea), self.exact_at(b, eb));
        self.piece(a, r, End::Exact(xa), End::Exact(fr), level + 1)
            .or_else(|| self.piece(r, b, End::Exact(fr), End::Exact(xb), level + 1))
    }
}

/// What a piece knows of the field at one of its ends.
#[derive(Clone, Copy, Debug)]
enum End<R> {
    /// The sum of the active primitives' cubics on the piece between two breakpoints
    /// ending at the given one, not formed yet (nor the nodes it needs).
    Cubic(R),
    /// That sum, formed.
    Sum((R, R)),
    /// The exact (clamped) field and `df/dt`.
    Exact((R, R)),
    /// The exact field, not formed yet: a long piece's split point, formed only when a
    /// part next to it survives its bound.
    Deferred,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::{Material, Skeleton};
    use crate::units::field_bound::Bound;
    use glam::DVec3;

    /// Primitives of one material on `skeletons` (threshold 0.5), and their bounds.
    fn prims_and_bounds(
        skeletons: impl IntoIterator<Item = Skeleton>,
    ) -> (Vec<Primitive>, Vec<Bound>) {
        let m = Material {
            radius: 0.3,
            roundness: 0.7,
            color: [0.5; 3],
        };
        let prims: Vec<Primitive> = skeletons
            .into_iter()
            .map(|sk| Primitive::new(sk.kind(), sk, m, 0.5).unwrap())
            .collect();
        let bounds = prims.iter().map(Bound::new).collect();
        (prims, bounds)
    }

    /// The solver of `prims` at threshold 0.5.
    fn solver<'a>(
        prims: &'a [Primitive],
        bounds: &'a [Bound],
        opts: &'a RootOptions,
    ) -> RootSolver<'a> {
        RootSolver {
            prims,
            bounds,
            threshold: 0.5,
            opts,
        }
    }

    /// Point primitives at `centers`, and the first hit along +z from the origin with the
    /// given spans `(prim, ta, tb)`.
    fn solve_points(centers: &[DVec3], spans: &[(u32, f64, f64)]) -> (Option<f64>, RootWork) {
        let (prims, bounds) =
            prims_and_bounds(centers.iter().map(|&center| Skeleton::Point { center }));
        let opts = RootOptions::default();
        let solver = solver(&prims, &bounds, &opts);
        let ray = RayR {
            origin: V3::from(DVec3::ZERO),
            dir: V3::from(DVec3::Z),
        };
        let spans: Vec<Span<f64>> = spans
            .iter()
            .map(|&(prim, ta, tb)| Span { prim, ta, tb })
            .collect();
        let mut work = RootWork::default();
        let hit = solver.solve(&ray, &spans, &mut Scratch::new(), &mut work);
        (hit, work)
    }

    #[test]
    fn spans_past_the_hit_cost_no_field_evaluation() {
        let centers = [DVec3::new(0.0, 0.01, 2.0), DVec3::new(0.0, 0.01, 6.0)];
        let (alone, w1) = solve_points(&centers, &[(0, 1.0, 3.0)]);
        let (both, w2) = solve_points(&centers, &[(0, 1.0, 3.0), (1, 5.0, 7.0)]);
        let t = alone.expect("the near point is hit");
        assert!((1.6..2.0).contains(&t), "hit at {t}");
        assert_eq!(alone, both, "a span behind the hit changes nothing");
        assert!(w1.field_evals > 0);
        assert_eq!(w1.field_evals, w2.field_evals);
    }

    /// The sweep finds the spans the plain test finds, in the same order, on every piece
    /// (spans sharing ends, nested, empty, and touching).
    #[test]
    fn the_sweep_finds_the_active_spans_of_the_plain_test() {
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = |n: u64| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state % n
        };
        let mut sweep = Sweep::default();
        for round in 0..200 {
            let n = SWEEP_MIN + (round % 70);
            let spans: Vec<Span<f64>> = (0..n)
                .map(|k| {
                    // Ends on a coarse grid, so many spans share them.
                    let ta = next(40) as f64 * 0.25;
                    let tb = ta + next(12) as f64 * 0.25;
                    Span {
                        prim: k as u32,
                        ta,
                        tb,
                    }
                })
                .collect();
            let mut breaks: Vec<f64> = spans
                .iter()
                .flat_map(|s| [s.ta, 0.5 * (s.ta + s.tb), s.tb])
                .collect();
            breaks.sort_by(|x, y| x.partial_cmp(y).unwrap());
            breaks.dedup_by(|x, y| !(*x > *y));
            assert!(sweep.start(&spans, &breaks));
            let mut active = Vec::new();
            for (j, w) in breaks.windows(2).enumerate() {
                sweep.piece(j as u32, &mut active);
                let plain: Vec<u32> = (0..n as u32)
                    .filter(|&k| {
                        let s = &spans[k as usize];
                        !(s.ta > w[0]) && !(s.tb < w[1])
                    })
                    .collect();
                assert_eq!(active, plain, "round {round}, piece {j}");
            }
        }
        let nan = [Span {
            prim: 0,
            ta: f64::NAN,
            tb: 1.0,
        }];
        assert!(!sweep.start(&nan, &[1.0]), "an unordered end falls back");
    }

    /// A ray solved on a batch's words gives the bits, the counts and the statistics of
    /// the same ray solved on `Fx` (which it is while another batch is open), on every
    /// primitive kind, near and far, hit and missed.
    #[test]
    fn batched_rays_match_unbatched_ones() {
        use crate::arith::batch::Batch;
        use crate::arith::datapath::Datapath;
        use crate::arith::fixed::{Format, Fx};
        use crate::arith::stats;
        let skeletons = [
            Skeleton::Point {
                center: DVec3::new(0.05, 0.02, 2.0),
            },
            Skeleton::Segment {
                a: DVec3::new(-0.5, 0.1, 3.0),
                b: DVec3::new(0.5, -0.1, 3.2),
            },
            Skeleton::Arc {
                center: DVec3::new(0.0, 0.0, 4.0),
                normal: DVec3::Y,
                start: DVec3::X * 0.4,
                angle: 3.0,
            },
            Skeleton::Triangle {
                vertices: [
                    DVec3::new(-0.4, -0.4, 5.0),
                    DVec3::new(0.4, -0.3, 5.1),
                    DVec3::new(0.0, 0.5, 5.2),
                ],
            },
            Skeleton::Plane {
                point: DVec3::new(0.0, 0.0, 7.0),
                normal: DVec3::new(0.1, 0.0, -1.0).normalize(),
            },
        ];
        let (prims, bounds) = prims_and_bounds(skeletons);
        let opts = RootOptions::default();
        let solver = solver(&prims, &bounds, &opts);
        let dp = Datapath::with_format("rs_test_batch_field", Format::signed(64, 32)).unwrap();
        let other = Datapath::with_format("rs_test_batch_other", Format::signed(32, 16)).unwrap();
        let (mut batched, mut hits) = (0, 0);
        for k in 0..60 {
            let (x, y) = ((k % 8) as f64 * 0.35 - 1.2, (k / 8) as f64 * 0.3 - 1.0);
            let fp = dp.lit(0.0);
            let ray = RayR {
                origin: V3::lit(fp, DVec3::new(x, y, 0.0)),
                dir: V3::lit(fp, DVec3::new(x * 0.02, -y * 0.01, 1.0).normalize()),
            };
            let spans: Vec<Span<Fx>> = [
                (0, 1.0, 3.0),
                (1, 2.0, 4.2),
                (2, 3.0, 5.0),
                (3, 4.0, 6.5),
                (4, 6.0, 9.0),
            ]
            .iter()
            .skip(k % 3)
            .filter(|s| s.0 != 4 || k % 4 == 0)
            .map(|&(prim, ta, tb)| Span {
                prim,
                ta: fp.lit(ta),
                tb: fp.lit(tb),
            })
            .collect();
            let run = |hold: bool| {
                let guard = hold.then(|| Batch::open(other.lit(0.0)).unwrap());
                stats::reset();
                let mut work = RootWork::default();
                let commits = Batch::committed();
                let hit = solver.solve(&ray, &spans, &mut Scratch::new(), &mut work);
                let was_batched = Batch::committed() > commits;
                drop(guard);
                (hit.map(|h| h.raw()), work, stats::take(), was_batched)
            };
            let (want, got) = (run(true), run(false));
            assert!(!want.3, "ray {k}: a second batch opened");
            assert_eq!((got.0, got.1), (want.0, want.1), "ray {k}");
            assert_eq!(got.2, want.2, "ray {k}: statistics");
            batched += got.3 as u32;
            hits += want.0.is_some() as u32;
        }
        assert!(
            batched > 50 && hits > 10 && hits < 60,
            "{batched} batched, {hits} hits"
        );
    }

    #[test]
    fn pieces_skipped_by_their_bound_form_no_node() {
        // A point 3 radii off the ray: its field stays below T on the whole span.
        let (hit, w) = solve_points(&[DVec3::new(0.9, 0.0, 2.0)], &[(0, 1.0, 3.0)]);
        assert_eq!(hit, None);
        assert!(w.bound_skips > 0);
        assert_eq!(w.field_evals, 0);
    }
}
