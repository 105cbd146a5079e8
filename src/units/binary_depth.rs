//! Binary-depth unit: below a pixel's quadtree leaf, the box is halved in depth only
//! (the binary tree whose root is the leaf). Searching front to back finds the shell's
//! first entry, back to front its last exit, each to `levels` halvings.

use super::coefficient_transformer::{Coefs, depth_child};
use super::envelope_tester::{outside, upper_bound, upper_bound_in_depth};
use super::perturbation_max::{self, Tree};
use crate::arith::batch::Batch;
use crate::arith::format::Round;
use crate::arith::{Real, counters};
use crate::pipeline::EnvelopeTest;
use std::cell::RefCell;

/// Work done by one search, for the statistics.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DepthWork {
    /// Depth cells transformed (one per live shell node set).
    pub steps: u64,
    /// Envelope tests.
    pub tests: u64,
    /// Perturbation bounds computed.
    pub pmu_runs: u64,
    /// Depth cells culled by the shell's depth range alone (no transform, no test).
    pub range_culls: u64,
    /// Block-floating-point shifts.
    pub renormalizations: u64,
}

/// One shell's depth search in one column: what stays fixed while it runs. The
/// traversal, the vector walk and the RTL test bench build it once and ask for the
/// column's interval ([`Query::interval`]) or, below a tile that already searched,
/// the restricted one ([`Query::interval_within`]).
pub struct Query<'a, R> {
    /// The shell's free-form tree.
    pub tree: &'a Tree,
    /// Live quadrics of the tree at the column's root.
    pub mask: u64,
    /// Depth levels of the search (leaf cells `0..2^levels`).
    pub levels: u32,
    /// The leaf cells searched, `(lo, hi)` inclusive (the shell's depth range, or the
    /// tile's interval inside it); cells wholly outside are culled without a transform.
    pub leaves: (u64, u64),
    /// Which envelope test decides a cell.
    pub test: EnvelopeTest,
    /// Block floating point after each step.
    pub renormalize: bool,
    /// The perturbation bound's datapath zero (the format the search runs in).
    pub pert: R,
}

impl<R: Real> Query<'_, R> {
    /// The shell's depth interval in the column whose root coefficients are `coefs`, as
    /// leaf-cell indices `(first, last)` at depth `levels` (cell `c` spans NDC depth
    /// `[-1 + 2c/2^levels, -1 + 2(c+1)/2^levels]`), or `None` if every leaf is culled.
    pub fn interval(
        &self,
        coefs: &[Coefs<R>],
        scratch: &mut Vec<Coefs<R>>,
        work: &mut DepthWork,
    ) -> Option<(u64, u64)> {
        load_root(coefs, self.tree.len(), self.levels, scratch);
        both_ends(scratch, self, self.mask, (0, 0), work)
    }

    /// [`Query::interval`] for a pixel whose quadtree tile already bounded the shell to
    /// `leaves` (the tile's own search, a box containing the pixel's): the search starts
    /// at the deepest depth cell holding all of `leaves`, whose coefficients are stepped
    /// down the path from the pixel's root without envelope tests (skipping a test only
    /// culls less). The path's steps are counted as depth steps, not tests.
    pub fn interval_within(
        &self,
        coefs: &[Coefs<R>],
        scratch: &mut Vec<Coefs<R>>,
        work: &mut DepthWork,
    ) -> Option<(u64, u64)> {
        let (lo, hi) = self.leaves;
        let (levels, mask, tree) = (self.levels, self.mask, self.tree);
        if lo > hi || levels == 0 {
            return None;
        }
        // Depth level of the common ancestor of `lo` and `hi`, and its index there.
        let differ = (64 - (lo ^ hi).leading_zeros()).min(levels);
        let start = levels - differ;
        let cell = lo >> differ;
        let n = tree.len();
        load_root(coefs, n, levels, scratch);
        if R::FLOAT && !self.renormalize && n == 1 && mask & 1 != 0 {
            // A lone quadric in floating point: the path in registers, the step's sign a
            // bit (`depth_child`'s operations in its order).
            let mut cur = coefs[0];
            for l in 0..start {
                cur = depth_child_float(&cur, (cell >> (start - 1 - l)) & 1);
            }
            work.steps += u64::from(start);
            return base_ends(scratch, cur, self, (start, cell), work);
        }
        if !self.renormalize
            && n == 1
            && mask & 1 != 0
            && let Some(cur) = descend_batched(&coefs[0], (start, cell))
        {
            work.steps += u64::from(start);
            return base_ends(scratch, cur, self, (start, cell), work);
        }
        for l in 0..start {
            let k: i8 = if (cell >> (start - 1 - l)) & 1 != 0 {
                1
            } else {
                -1
            };
            let (head, tail) = scratch.split_at_mut((l as usize + 1) * n);
            let parent = &head[l as usize * n..];
            let child = &mut tail[..n];
            for q in 0..n {
                child[q] = if mask & (1 << q) != 0 {
                    depth_child(&parent[q], k)
                } else {
                    parent[q]
                };
            }
            work.steps += 1;
            if self.renormalize && super::coefficient_transformer::renormalize(child, tree, mask) {
                work.renormalizations += 1;
            }
        }
        both_ends(scratch, self, mask, (start, cell), work)
    }
}

/// A lone quadric's coefficients at the cell `(start, cell)`, stepped down from `root`
/// on one [`Batch`] of its datapath (the steps' bits and counts, recorded once); `None`
/// when `R` is not fixed point or a step left the batch's fast path.
fn descend_batched<R: Real>(root: &Coefs<R>, (start, cell): (u32, u64)) -> Option<Coefs<R>> {
    let b = Batch::of(root[0])?;
    let mut cur = root.map(|x| b.word(x));
    for l in 0..start {
        let k = if (cell >> (start - 1 - l)) & 1 != 0 {
            1
        } else {
            -1
        };
        cur = depth_child(&cur, k);
    }
    let mut out = *root;
    for (o, w) in out.iter_mut().zip(cur) {
        *o = b.value(w)?;
    }
    b.commit().then_some(out)
}

/// Put the pixel's root coefficients at level 0 of `scratch`, grown to `levels + 1`
/// levels of `n` quadrics (levels below 0 are always written before they are read, so
/// the buffer is only grown, never cleared).
fn load_root<R: Real>(coefs: &[Coefs<R>], n: usize, levels: u32, scratch: &mut Vec<Coefs<R>>) {
    let need = (levels as usize + 1) * n;
    if scratch.len() < need {
        scratch.resize(need, coefs[0]);
    }
    scratch[..n].copy_from_slice(&coefs[..n]);
}

/// First entry and last exit from the depth cell `(level, cell)`, whose coefficients are
/// at `scratch[level * n ..]`.
fn both_ends<R: Real>(
    scratch: &mut [Coefs<R>],
    ctx: &Query<R>,
    mask: u64,
    (level, cell): (u32, u64),
    work: &mut DepthWork,
) -> Option<(u64, u64)> {
    if ctx.tree.len() == 1 && mask & 1 != 0 {
        // A lone base quadric (no perturbations): the same steps and tests, with the
        // current cell's coefficients in registers.
        return base_ends(scratch, scratch[level as usize], ctx, (level, cell), work);
    }
    let first = search(scratch, ctx, mask, level, cell, true, work)?;
    let last = search(scratch, ctx, mask, level, cell, false, work)?;
    Some((first, last))
}

/// [`both_ends`] for a lone base quadric whose cell `(level, cell)` has coefficients
/// `root`; `scratch` serves as the stack.
fn base_ends<R: Real>(
    scratch: &mut [Coefs<R>],
    root: Coefs<R>,
    ctx: &Query<R>,
    (level, cell): (u32, u64),
    work: &mut DepthWork,
) -> Option<(u64, u64)> {
    let first = search_base(scratch, root, ctx, (level, cell), true, work)?;
    let last = search_base(scratch, root, ctx, (level, cell), false, work)?;
    Some((first, last))
}

/// [`depth_child`] of floating-point coefficients toward child `bit` (0 the near one),
/// the same operations in `f64` with the sign as a bit instead of a branch.
#[inline(always)]
fn depth_child_float<R: Real>(a: &Coefs<R>, bit: u64) -> Coefs<R> {
    use crate::shell::quadric::idx::*;
    let m = (bit ^ 1) << 63;
    let sg = |x: f64| f64::from_bits(x.to_bits() ^ m);
    let f = |i: usize| a[i].to_f64();
    let like = a[A44];
    let mut c = *a;
    c[A33] = like.lit(f(A33) * 0.25);
    c[A13] = like.lit(f(A13) * 0.5);
    c[A23] = like.lit(f(A23) * 0.5);
    c[A34] = like.lit(f(A34) * 0.5 + sg(f(A33) * 0.5));
    c[A14] = like.lit(f(A14) + sg(f(A13) * 0.5));
    c[A24] = like.lit(f(A24) + sg(f(A23) * 0.5));
    c[A44] = like.lit((f(A44) + sg(f(A34) * 0.5)) + f(A33) * 0.25);
    c
}

/// [`search`] for a shell of one live quadric: no perturbation bound, so `R` is the
/// datapath's zero (`ctx.pert`) and the mask never changes. The same depth-first order,
/// steps, tests and range culls, as a loop: the current cell's coefficients stay in
/// registers, `stack[l]` keeps the path's cell at level `l` for trying its other child,
/// and a range-culled first child is passed over without a branch (a cell that overlaps
/// the leaves has a child that does). The counters are kept in locals and added once.
/// Without block floating point, a start that holds a leaf searches on plain scalars:
/// `f64` for floating point, raw words for fixed point whose format allows it.
fn search_base<R: Real>(
    stack: &mut [Coefs<R>],
    root: Coefs<R>,
    ctx: &Query<R>,
    (level, cell): (u32, u64),
    front: bool,
    work: &mut DepthWork,
) -> Option<u64> {
    let (levels, (lo, hi)) = (ctx.levels, ctx.leaves);
    if level == levels {
        return Some(cell);
    }
    // A start holding no leaf is left to the loop's range culls.
    let top = levels - level;
    let holds = lo <= hi && cell >= lo >> top && cell <= hi >> top;
    if holds && !ctx.renormalize {
        if R::FLOAT {
            return match ctx.test {
                EnvelopeTest::Tight => {
                    search_float::<R, true>(stack, root, ctx, (level, cell), front, work)
                }
                EnvelopeTest::Paper => {
                    search_float::<R, false>(stack, root, ctx, (level, cell), front, work)
                }
            };
        }
        if let Some(found) = search_fixed(&root, ctx, (level, cell), front, work) {
            return found;
        }
    }
    search_base_loop(stack, root, ctx, (level, cell), front, work)
}

/// [`search_base`] for every datapath (the floating-point path's reference).
fn search_base_loop<R: Real>(
    stack: &mut [Coefs<R>],
    root: Coefs<R>,
    ctx: &Query<R>,
    (level, cell): (u32, u64),
    front: bool,
    work: &mut DepthWork,
) -> Option<u64> {
    let levels = ctx.levels;
    let (lo, hi) = ctx.leaves;
    if level == levels {
        return Some(cell);
    }
    // The child tried first: the near one (bit 0) from the front.
    let first = u64::from(!front);
    let (mut lvl, mut cell, mut cur) = (level, cell, root);
    // Children of `cell` already tried (in the search's order).
    let mut tried = 0u64;
    let mut w = DepthWork::default();
    let found = loop {
        let span = levels - lvl - 1;
        // A child `c` holds no leaf of `lo..=hi` when it precedes `lo`'s ancestor at its
        // level or follows `hi`'s.
        let (lo_at, hi_at) = (lo >> span, hi >> span);
        let culled = |c: u64| (c < lo_at) | (c > hi_at);
        let next = if tried == 0 {
            let skip = culled(2 * cell + first);
            w.range_culls += u64::from(skip);
            tried = 1 + u64::from(skip);
            if skip & culled(2 * cell + (first ^ 1)) {
                // Only where `lo > hi`: a cell that overlaps the leaves has a child that does.
                w.range_culls += 1;
                None
            } else {
                Some(first ^ u64::from(skip))
            }
        } else if tried == 1 {
            tried = 2;
            let skip = culled(2 * cell + (first ^ 1));
            w.range_culls += u64::from(skip);
            (!skip).then_some(first ^ 1)
        } else {
            None
        };
        let Some(bit) = next else {
            // Both children done: back to the parent's next child.
            if lvl == level {
                break None;
            }
            lvl -= 1;
            cur = stack[lvl as usize];
            tried = if cell & 1 == first { 1 } else { 2 };
            cell >>= 1;
            continue;
        };
        let k: i8 = if bit != 0 { 1 } else { -1 };
        let mut child = depth_child(&cur, k);
        w.steps += 1;
        let upper = if ctx.renormalize {
            if super::coefficient_transformer::renormalize(
                std::slice::from_mut(&mut child),
                ctx.tree,
                1,
            ) {
                w.renormalizations += 1;
            }
            upper_bound(&child, ctx.test)
        } else {
            // Without block floating point the column's A11, A22, A12 stay the root's.
            upper_bound_in_depth(&child, &root, ctx.test)
        };
        w.tests += 1;
        if outside(upper, ctx.pert) {
            continue;
        }
        if lvl + 1 == levels {
            break Some(2 * cell + bit);
        }
        stack[lvl as usize] = cur;
        (lvl, cell, cur, tried) = (lvl + 1, 2 * cell + bit, child, 0);
    };
    add_work(work, &w);
    found
}

/// A lone quadric's depth cell as [`search_cells`] keeps it: A13, A23, A33, A14, A24,
/// A34, A44 (a depth step leaves A11, A22 and A12 alone).
type Cell<S> = [S; 7];

/// The arithmetic of [`search_cells`] on plain scalars `S`: the depth step and envelope
/// test of a lone quadric's cell, and the path's cells kept for their second children.
trait CellSearch {
    type S: Copy;
    /// The child of `a` toward `bit` (0 the near one) and whether the envelope test culls
    /// it; `None` abandons the search.
    fn child(&mut self, a: &Cell<Self::S>, bit: u64) -> Option<(Cell<Self::S>, bool)>;
    /// Keeps the path's cell at level `lvl`.
    fn push(&mut self, lvl: u32, a: &Cell<Self::S>);
    /// The path's cell at level `lvl`, as kept.
    fn pop(&self, lvl: u32) -> Cell<Self::S>;
}

/// [`search_base_loop`] for a start `(level, cell)` below `levels` that holds a leaf of
/// `lo..=hi`, on the cells of `k`: the same cells in the same order, the cell in
/// registers and the step's `±` a bit. Returns the leaf found, the steps (each one test)
/// and the range culls, or `None` when `k` abandons.
fn search_cells<K: CellSearch>(
    k: &mut K,
    root: Cell<K::S>,
    levels: u32,
    (lo, hi): (u64, u64),
    (level, cell): (u32, u64),
    front: bool,
) -> Option<(Option<u64>, u64, u64)> {
    let first = u64::from(!front);
    let (mut lvl, mut cell, mut cur) = (level, cell, root);
    let (mut steps, mut culls) = (0u64, 0u64);
    let culled = |lvl: u32, c: u64| {
        let span = levels - lvl - 1;
        (c < lo >> span) | (c > hi >> span)
    };
    // The child of `cell` tested next, and whether the other one is still to try. The
    // cell holds a leaf of `lo..=hi`, so where its first child is culled its second is
    // not.
    let skip = culled(lvl, 2 * cell + first);
    culls += u64::from(skip);
    let (mut bit, mut second_left) = (first ^ u64::from(skip), !skip);
    let found = 'search: loop {
        let (child, out) = k.child(&cur, bit)?;
        steps += 1;
        if !out {
            let c = 2 * cell + bit;
            if lvl + 1 == levels {
                break Some(c);
            }
            k.push(lvl, &cur);
            (lvl, cell, cur) = (lvl + 1, c, child);
            let skip = culled(lvl, 2 * cell + first);
            culls += u64::from(skip);
            (bit, second_left) = (first ^ u64::from(skip), !skip);
            continue;
        }
        if second_left {
            // The first child failed: the second, unless culled.
            second_left = false;
            if culled(lvl, 2 * cell + (first ^ 1)) {
                culls += 1;
            } else {
                bit = first ^ 1;
                continue;
            }
        }
        // Both children done: up to the nearest cell on the path whose second child is
        // still to try.
        loop {
            if lvl == level {
                break 'search None;
            }
            lvl -= 1;
            let from_first = cell & 1 == first;
            cell >>= 1;
            if !from_first {
                continue;
            }
            if culled(lvl, 2 * cell + (first ^ 1)) {
                culls += 1;
                continue;
            }
            cur = k.pop(lvl);
            (bit, second_left) = (first ^ 1, false);
            continue 'search;
        }
    };
    Some((found, steps, culls))
}

/// The cell of a lone quadric's search as the seven scalars of [`Cell`].
#[inline(always)]
fn cell_of<R: Copy, S>(a: &Coefs<R>, f: impl Fn(R) -> S) -> Cell<S> {
    use crate::shell::quadric::idx::*;
    [
        f(a[A13]),
        f(a[A23]),
        f(a[A33]),
        f(a[A14]),
        f(a[A24]),
        f(a[A34]),
        f(a[A44]),
    ]
}

/// Floating point in `f64` (`to_f64` and `lit` are exact there); `TIGHT` the envelope
/// test. Each value is formed by the same operations in the same order as
/// [`depth_child`] and [`upper_bound_in_depth`], so every decision is the same.
struct FloatCells<'s, R, const TIGHT: bool> {
    stack: &'s mut [Coefs<R>],
    like: R,
    pert: f64,
    /// The bound's terms a depth step leaves alone: `|A12|` and the first two squares.
    a12: f64,
    sq01: f64,
}

impl<R: Real, const TIGHT: bool> CellSearch for FloatCells<'_, R, TIGHT> {
    type S = f64;

    #[inline(always)]
    fn child(&mut self, a: &Cell<f64>, bit: u64) -> Option<(Cell<f64>, bool)> {
        let [a13, a23, a33, a14, a24, a34, a44] = *a;
        // `signed(x, k)`: the near child (`bit` 0, `k = -1`) negates.
        let m = (bit ^ 1) << 63;
        let sg = |x: f64| f64::from_bits(x.to_bits() ^ m);
        let h13 = a13 * 0.5;
        let h23 = a23 * 0.5;
        let h33 = a33 * 0.5;
        let q33 = a33 * 0.25;
        let h34 = a34 * 0.5;
        let c14 = a14 + sg(h13);
        let c24 = a24 + sg(h23);
        let c34 = h34 + sg(h33);
        let c44 = (a44 + sg(h34)) + q33;
        let lin = self.a12
            + Real::abs(h13)
            + Real::abs(h23)
            + Real::abs(c14)
            + Real::abs(c24)
            + Real::abs(c34);
        let sq = if TIGHT {
            self.sq01 + Real::max(q33, 0.0)
        } else {
            self.sq01 + Real::abs(q33)
        };
        let u = c44 + (sq + lin);
        let out = (u < 0.0) & (self.pert < -u);
        Some(([h13, h23, q33, c14, c24, c34, c44], out))
    }

    #[inline(always)]
    fn push(&mut self, lvl: u32, a: &Cell<f64>) {
        use crate::shell::quadric::idx::*;
        let (p, l) = (&mut self.stack[lvl as usize], self.like);
        let [a13, a23, a33, a14, a24, a34, a44] = *a;
        (p[A13], p[A23], p[A33]) = (l.lit(a13), l.lit(a23), l.lit(a33));
        (p[A14], p[A24], p[A34], p[A44]) = (l.lit(a14), l.lit(a24), l.lit(a34), l.lit(a44));
    }

    #[inline(always)]
    fn pop(&self, lvl: u32) -> Cell<f64> {
        cell_of(&self.stack[lvl as usize], R::to_f64)
    }
}

/// [`search_base_loop`] for floating point without block floating point (the golden
/// model; `TIGHT` the envelope test), on [`FloatCells`]: the same cells in the same
/// order and the same counters, the stack keeping only the seven coefficients a depth
/// step changes. For a start that holds a leaf.
fn search_float<R: Real, const TIGHT: bool>(
    stack: &mut [Coefs<R>],
    root: Coefs<R>,
    ctx: &Query<R>,
    (level, cell): (u32, u64),
    front: bool,
    work: &mut DepthWork,
) -> Option<u64> {
    use crate::shell::quadric::idx::*;
    let col: Coefs<f64> = root.map(|x| x.to_f64());
    // The first two square terms of the bound are the column's.
    let sq01 = if TIGHT {
        Real::max(col[A11], 0.0) + Real::max(col[A22], 0.0)
    } else {
        Real::abs(col[A11]) + Real::abs(col[A22])
    };
    let mut k = FloatCells::<R, TIGHT> {
        stack,
        like: ctx.pert,
        pert: ctx.pert.to_f64(),
        a12: Real::abs(col[A12]),
        sq01,
    };
    let start = cell_of(&col, |x| x);
    let (found, steps, culls) =
        search_cells(&mut k, start, ctx.levels, ctx.leaves, (level, cell), front)?;
    work.steps += steps;
    work.tests += steps;
    work.range_culls += culls;
    found
}

/// Rounding modes of [`FixedCells`], as const parameters.
const TRN: u8 = 0;
const RND: u8 = 1;
const RND_CONV: u8 = 2;

/// The widest coefficient format [`FixedCells`] takes: every value a step forms from
/// in-range operands stays below `2^(bits + 4)` in magnitude, so no `i64` op overflows.
const FIXED_MAX_BITS: u32 = 58;

/// Fixed point on the raw words of one datapath (signed or unsigned, at most
/// [`FIXED_MAX_BITS`] wide), rounding by `MODE` (`TIGHT` the envelope test): each
/// value formed by the same operations, roundings and order as [`depth_child`],
/// [`upper_bound_in_depth`] and [`outside`] through `Fx`. No result is recorded: the
/// cells count the steps whose operations differ (near children negate four halves;
/// a negative bound is negated for the compare) and keep the least and greatest result
/// (over a set that dominates the rest), and abandon at the first step whose results
/// leave the format's range (an overflow, whose wrap or saturation the generic path
/// keeps exactly).
struct FixedCells<'s, const TIGHT: bool, const MODE: u8> {
    stack: &'s mut [Cell<i64>; 64],
    /// `|A12|` and the first two square terms, as [`upper_bound_in_depth`] forms them.
    a12: i64,
    sq01: i64,
    /// A cell is culled when its bound is below this (see [`cull_threshold`]).
    cut: i64,
    /// The format's range.
    lo: i64,
    hi: i64,
    /// The least and greatest result so far (0, a constant of every step, included).
    min: i64,
    max: i64,
    /// Steps toward a near child, and tests whose bound was negative.
    near: u64,
    negative: u64,
}

thread_local! {
    /// [`FixedCells`]' stack, one per thread: a stack made per search would be cleared
    /// each time (a `memset` that cost more than the search).
    static FIXED_STACK: RefCell<[Cell<i64>; 64]> = const { RefCell::new([[0; 7]; 64]) };
}

/// `x · 2^-s` rounded by `MODE` (`s` 1 or 2): `Fx::shr`'s result.
#[inline(always)]
fn shr_round<const MODE: u8>(x: i64, s: u32) -> i64 {
    let q = x >> s;
    match MODE {
        TRN => q,
        RND => q + ((x >> (s - 1)) & 1),
        _ => {
            let (r, half) = (x & ((1 << s) - 1), 1 << (s - 1));
            q + i64::from((r > half) | ((r == half) & (q & 1 == 1)))
        }
    }
}

impl<const TIGHT: bool, const MODE: u8> CellSearch for FixedCells<'_, TIGHT, MODE> {
    type S = i64;

    #[inline(always)]
    fn child(&mut self, a: &Cell<i64>, bit: u64) -> Option<(Cell<i64>, bool)> {
        let [a13, a23, a33, a14, a24, a34, a44] = *a;
        // `signed(x, k)`: the near child (`bit` 0) negates, `(x ^ -1) + 1`.
        let s = bit as i64 - 1;
        let sg = |x: i64| (x ^ s) - s;
        let h = |x| shr_round::<MODE>(x, 1);
        // `depth_child`: A33/4, A13/2, A23/2, then the sums.
        let (q33, h13, h23) = (shr_round::<MODE>(a33, 2), h(a13), h(a23));
        let (h34, h33) = (h(a34), h(a33));
        let (n33, n13, n23, n34) = (sg(h33), sg(h13), sg(h23), sg(h34));
        let c34 = h34 + n33;
        let c14 = a14 + n13;
        let c24 = a24 + n23;
        let t44 = a44 + n34;
        let c44 = t44 + q33;
        // `upper_bound_in_depth` (its zero, the abs values and partial sums are at least
        // 0 and at most `sum`).
        let lin = self.a12 + h13.abs() + h23.abs() + c14.abs() + c24.abs() + c34.abs();
        let sq = self.sq01 + if TIGHT { q33.max(0) } else { q33.abs() };
        let sum = sq + lin;
        let u = c44 + sum;
        // `outside`: another zero, and `-u` where `u < 0`.
        self.near += bit ^ 1;
        self.negative += u64::from(u < 0);
        // The extremes: `q33` lies between `h33` and 0, the values below `sum` at or
        // above 0, and `c44 <= u`.
        // (As trees: the running extremes wait on one compare per step, not on 21.)
        let low = (h13.min(h23).min(h33.min(h34)))
            .min(n13.min(n23).min(n33.min(n34)))
            .min(c34.min(c14).min(c24.min(t44)).min(c44));
        let high = (h33.max(n33).max(h34.max(n34))).max(t44.max(u).max((-u).max(sum)));
        self.min = self.min.min(low);
        self.max = self.max.max(high);
        if (self.min < self.lo) | (self.max > self.hi) {
            return None;
        }
        Some(([h13, h23, q33, c14, c24, c34, c44], u < self.cut))
    }

    #[inline(always)]
    fn push(&mut self, lvl: u32, a: &Cell<i64>) {
        self.stack[lvl as usize] = *a;
    }

    #[inline(always)]
    fn pop(&self, lvl: u32) -> Cell<i64> {
        self.stack[lvl as usize]
    }
}

/// The bound `u` (raw, `frac` fractional bits) of a cell is culled, `u < 0 && r < -u`
/// for the perturbation bound `r` (raw `p`, `frac_r` fractional bits), exactly when
/// `u < -t` for the `t >= 0` returned: for a raw `v = -u >= 1`, `p · 2^-frac_r < v ·
/// 2^-frac` holds exactly when `v > floor(p · 2^(frac - frac_r))`.
fn cull_threshold(p: i128, frac_r: i32, frac: i32) -> i64 {
    if p <= 0 {
        return 0;
    }
    let d = frac - frac_r;
    let t = if d >= 63 {
        i128::MAX
    } else if d >= 0 {
        p << d
    } else {
        p >> d.unsigned_abs().min(127)
    };
    t.min(i64::MAX as i128) as i64
}

/// [`search_base_loop`] on [`FixedCells`] for a start that holds a leaf, when every
/// coefficient of `root` is a fixed-point value of one datapath whose format they take:
/// the same result and counters, and the datapath's statistics recorded in one batch as
/// the generic path records them op by op. `None` (nothing counted, nothing recorded)
/// when the format does not allow it or a result would overflow.
fn search_fixed<R: Real>(
    root: &Coefs<R>,
    ctx: &Query<R>,
    start: (u32, u64),
    front: bool,
    work: &mut DepthWork,
) -> Option<Option<u64>> {
    use crate::shell::quadric::idx::*;
    let pert = ctx.pert.as_fx()?;
    let dp = root[A44].as_fx()?.datapath();
    let mut raw = [0i64; 10];
    for (r, x) in raw.iter_mut().zip(root) {
        let x = x.as_fx()?;
        if x.datapath() != dp {
            return None;
        }
        *r = x.raw() as i64;
    }
    let i = dp.info();
    if i.u64word || u32::from(i.format.bits) > FIXED_MAX_BITS || ctx.levels > 64 {
        return None;
    }
    let cut = -cull_threshold(pert.raw(), pert.datapath().info().frac, i.frac);
    let run = match (ctx.test, i.format.round) {
        (EnvelopeTest::Tight, Round::Trn) => run_fixed::<true, TRN>,
        (EnvelopeTest::Tight, Round::Rnd) => run_fixed::<true, RND>,
        (EnvelopeTest::Tight, Round::RndConv) => run_fixed::<true, RND_CONV>,
        (EnvelopeTest::Paper, Round::Trn) => run_fixed::<false, TRN>,
        (EnvelopeTest::Paper, Round::Rnd) => run_fixed::<false, RND>,
        (EnvelopeTest::Paper, Round::RndConv) => run_fixed::<false, RND_CONV>,
    };
    let range = (i.lo64, i.hi64);
    let (found, steps, ops, (min, max)) =
        run(&raw, range, cut, (ctx.levels, ctx.leaves), start, front)?;
    if steps > 0 {
        counters::record_fits(i.id, ops, min, max);
    }
    work.steps += steps;
    work.tests += steps;
    work.range_culls += found.1;
    Some(found.0)
}

/// What [`run_fixed`] found: the search's result and range culls, its steps, the op
/// counts per class and the extremes of the results.
type FixedRun = (
    (Option<u64>, u64),
    u64,
    [u64; counters::CLASSES],
    (i64, i64),
);

/// [`search_fixed`]'s search for one envelope test and rounding mode.
fn run_fixed<const TIGHT: bool, const MODE: u8>(
    raw: &[i64; 10],
    (lo, hi): (i64, i64),
    cut: i64,
    (levels, leaves): (u32, (u64, u64)),
    start: (u32, u64),
    front: bool,
) -> Option<FixedRun> {
    use crate::shell::quadric::idx::*;
    let sq01 = if TIGHT {
        raw[A11].max(0) + raw[A22].max(0)
    } else {
        raw[A11].abs() + raw[A22].abs()
    };
    FIXED_STACK.with_borrow_mut(|stack| {
        let mut k = FixedCells::<TIGHT, MODE> {
            stack,
            a12: raw[A12].abs(),
            sq01,
            cut,
            lo,
            hi,
            min: 0,
            max: 0,
            near: 0,
            negative: 0,
        };
        let cell = cell_of(raw, |x| x);
        let (found, steps, culls) = search_cells(&mut k, cell, levels, leaves, start, front)?;
        // Per step: `depth_child`'s 9 shifts and 5 adds, the bound's zero, 6 abs values
        // (9 for the paper's test) and 9 adds, `outside`'s zero; negations counted apart.
        let abs = if TIGHT { 6 } else { 9 };
        let mut ops = [0; counters::CLASSES];
        ops[counters::ADD] = 14 * steps;
        ops[counters::CONST] = 2 * steps;
        ops[counters::OTHER] = (9 + abs) * steps + 4 * k.near + k.negative;
        Some(((found, culls), steps, ops, (k.min, k.max)))
    })
}

fn add_work(work: &mut DepthWork, w: &DepthWork) {
    work.steps += w.steps;
    work.tests += w.tests;
    work.range_culls += w.range_culls;
    work.renormalizations += w.renormalizations;
    work.pmu_runs += w.pmu_runs;
}

/// Depth-first search from the cell at `level` whose coefficients are in
/// `scratch[level*n ..]`; near child first when `front`.
fn search<R: Real>(
    scratch: &mut [Coefs<R>],
    ctx: &Query<R>,
    mask: u64,
    level: u32,
    cell: u64,
    front: bool,
    work: &mut DepthWork,
) -> Option<u64> {
    let (tree, levels, test) = (ctx.tree, ctx.levels, ctx.test);
    if level == levels {
        return Some(cell);
    }
    let n = tree.len();
    let order: [i8; 2] = if front { [-1, 1] } else { [1, -1] };
    for k in order {
        let c = 2 * cell + if k > 0 { 1 } else { 0 };
        let span = levels - level - 1;
        if (c << span) > ctx.leaves.1 || (((c + 1) << span) - 1) < ctx.leaves.0 {
            work.range_culls += 1;
            continue;
        }
        let (head, tail) = scratch.split_at_mut((level as usize + 1) * n);
        let parent = &head[level as usize * n..];
        let child = &mut tail[..n];
        // The base quadric's new coefficients stay in registers for the envelope test
        // (reading them back from `child` stalls on the stores just made).
        let mut base = if mask & 1 != 0 {
            depth_child(&parent[0], k)
        } else {
            child[0]
        };
        child[0] = base;
        for q in 1..n {
            if mask & (1 << q) != 0 {
                child[q] = depth_child(&parent[q], k);
            }
        }
        work.steps += 1;
        if ctx.renormalize && super::coefficient_transformer::renormalize(child, tree, mask) {
            work.renormalizations += 1;
            base = child[0];
        }
        let (r, m) = if n > 1 {
            work.pmu_runs += 1;
            perturbation_max::bound(child, tree, mask, test, ctx.pert)
        } else {
            (ctx.pert, mask)
        };
        work.tests += 1;
        if outside(upper_bound(&base, test), r) {
            continue;
        }
        if let Some(found) = search(scratch, ctx, m, level + 1, c, front, work) {
            return Some(found);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arith::datapath::Datapath;
    use crate::arith::format::{Format, Overflow};
    use crate::arith::stats;

    /// A deterministic stream of 53-bit integers (an LCG's high bits), seeded.
    fn stream(seed: u64) -> impl FnMut() -> u64 {
        let mut s = seed;
        move || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            s >> 11
        }
    }

    /// A 53-bit draw as a number in `[-1, 1)`.
    fn unit(x: u64) -> f64 {
        (x as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }

    /// A random lone quadric's query over a random leaf range (reversed, i.e. empty,
    /// when `empty`), alternating the envelope tests by `i`; its quadric mostly negative
    /// at the centre (`offset` below zero) so that many columns miss the shell.
    fn random_case<'t>(
        r: &mut impl FnMut() -> u64,
        tree: &'t Tree,
        i: usize,
        (max_levels, offset, empty): (u64, f64, bool),
    ) -> (Coefs<f64>, Query<'t, f64>) {
        let mut q: Coefs<f64> = std::array::from_fn(|_| unit(r()));
        q[9] -= offset;
        let levels = 1 + (r() % max_levels) as u32;
        let cells = 1u64 << levels;
        let (a, b) = (r() % cells, r() % cells);
        let leaves = if empty {
            (a.max(b), a.min(b))
        } else {
            (a.min(b), a.max(b))
        };
        let test = if i.is_multiple_of(2) {
            EnvelopeTest::Tight
        } else {
            EnvelopeTest::Paper
        };
        let ctx = Query {
            tree,
            mask: 1,
            levels,
            leaves,
            test,
            renormalize: false,
            pert: 0.0,
        };
        (q, ctx)
    }

    /// The recursive search the loop replaced, kept as its reference.
    fn reference<R: Real>(
        parent: &Coefs<R>,
        ctx: &Query<R>,
        (level, cell): (u32, u64),
        front: bool,
        work: &mut DepthWork,
    ) -> Option<u64> {
        if level == ctx.levels {
            return Some(cell);
        }
        let order: [i8; 2] = if front { [-1, 1] } else { [1, -1] };
        let span = ctx.levels - level - 1;
        for k in order {
            let c = 2 * cell + u64::from(k > 0);
            if (c << span) > ctx.leaves.1 || (((c + 1) << span) - 1) < ctx.leaves.0 {
                work.range_culls += 1;
                continue;
            }
            let child = depth_child(parent, k);
            work.steps += 1;
            work.tests += 1;
            if outside(upper_bound(&child, ctx.test), ctx.pert) {
                continue;
            }
            if let Some(found) = reference(&child, ctx, (level + 1, c), front, work) {
                return Some(found);
            }
        }
        None
    }

    /// The floating-point depth step is `depth_child` bit for bit.
    #[test]
    fn float_depth_step_is_depth_child() {
        let mut r = stream(3);
        for _ in 0..2000 {
            let q: Coefs<f64> = std::array::from_fn(|_| unit(r()) * 32.0);
            for (bit, k) in [(0, -1), (1, 1)] {
                let want = depth_child(&q, k).map(f64::to_bits);
                assert_eq!(depth_child_float(&q, bit).map(f64::to_bits), want);
            }
        }
    }

    /// A restricted search in floating point (the path in registers) finds what the
    /// path of `depth_child` steps and the recursion find, with the same counters.
    #[test]
    fn float_interval_within_is_the_path_and_the_recursion() {
        let mut r = stream(9);
        let tree = Tree { parent: vec![0] };
        let mut scratch = Vec::new();
        let mut found = 0;
        for i in 0..2000 {
            let (q, ctx) = random_case(&mut r, &tree, i, (12, 2.0, false));
            let levels = ctx.levels;
            let (lo, hi) = ctx.leaves;
            let differ = (64 - (lo ^ hi).leading_zeros()).min(levels);
            let (start, cell) = (levels - differ, lo >> differ);
            let mut want_work = DepthWork {
                steps: u64::from(start),
                ..DepthWork::default()
            };
            let mut cur = q;
            for l in 0..start {
                let k = if (cell >> (start - 1 - l)) & 1 != 0 {
                    1
                } else {
                    -1
                };
                cur = depth_child(&cur, k);
            }
            let want = reference(&cur, &ctx, (start, cell), true, &mut want_work).and_then(|f| {
                reference(&cur, &ctx, (start, cell), false, &mut want_work).map(|l| (f, l))
            });
            let mut work = DepthWork::default();
            let got = ctx.interval_within(&[q], &mut scratch, &mut work);
            assert_eq!(got, want, "case {i}");
            assert_eq!(work, want_work, "case {i}");
            found += usize::from(got.is_some());
        }
        assert!(found > 200 && found < 1800, "{found} of 2000 found");
    }

    /// The loop visits the cells of the recursion in its order: the same ends and the same
    /// steps, tests and range culls, for either envelope test, any depth range (also an
    /// empty one, `lo > hi`) and any start.
    #[test]
    fn lone_quadric_search_is_the_recursion() {
        let mut r = stream(5);
        let tree = Tree { parent: vec![0] };
        let mut stack = Vec::new();
        let mut found = 0;
        for i in 0..4000 {
            let (q, ctx) = random_case(&mut r, &tree, i, (10, 3.0, i % 17 == 0));
            let (levels, leaves) = (ctx.levels, ctx.leaves);
            let cells = 1u64 << levels;
            let level = (r() % u64::from(levels + 1)) as u32;
            let cell = leaves.0.min(cells - 1) >> (levels - level);
            stack.resize(levels as usize + 1, q);
            for front in [true, false] {
                let (mut w0, mut w1) = (DepthWork::default(), DepthWork::default());
                let want = reference(&q, &ctx, (level, cell), front, &mut w0);
                let got = search_base_loop(&mut stack, q, &ctx, (level, cell), front, &mut w1);
                assert_eq!(got, want, "case {i}");
                assert_eq!(w1, w0, "case {i}");
                // The floating-point path against the loop.
                let mut w2 = DepthWork::default();
                let fast = search_base(&mut stack, q, &ctx, (level, cell), front, &mut w2);
                assert_eq!(fast, want, "case {i}");
                assert_eq!(w2, w0, "case {i}");
                found += usize::from(got.is_some());
            }
        }
        // Both outcomes occur often enough for the comparison to mean something.
        assert!(found > 1000 && found < 7000, "{found} of 8000 found");
    }

    /// Which fixed-point searches a format must see: never the generic fallback, some
    /// fallbacks (it overflows), or no fast search at all (too wide).
    #[derive(Clone, Copy, PartialEq, Debug)]
    enum Expect {
        Fast,
        Overflows,
        Generic,
    }

    /// Coefficient formats for the fixed-point tests, with the scale of the random
    /// quadric: fraction bits from 10 to 50, every rounding mode, both overflow modes,
    /// an unsigned word, formats narrow enough to overflow and ones too wide.
    fn fixed_formats() -> Vec<(Format, f64, Expect)> {
        use Expect::*;
        use Overflow::{Sat, Wrap};
        use Round::{Rnd, RndConv, Trn};
        let f = |bits, frac, round, overflow| {
            Format::signed(bits, frac)
                .with_round(round)
                .with_overflow(overflow)
        };
        vec![
            (f(48, 40, Trn, Sat), 1.0, Fast),
            (f(32, 20, Rnd, Wrap), 1.0, Fast),
            (f(40, 30, RndConv, Sat), 1.0, Fast),
            (f(58, 50, RndConv, Wrap), 1.0, Fast),
            (f(20, 10, Trn, Wrap), 3.0, Fast),
            (f(12, 9, Trn, Sat), 1.0, Overflows),
            (f(10, 6, Rnd, Wrap), 2.0, Overflows),
            (f(11, 8, RndConv, Sat), 1.0, Overflows),
            (Format::unsigned(20, 12).with_round(Rnd), 1.0, Overflows),
            (f(59, 50, Trn, Sat), 1.0, Generic),
            (f(64, 54, Trn, Sat), 1.0, Generic),
        ]
    }

    /// The fixed-point search on raw words gives what the generic loop gives through
    /// `Fx`: the same ends, the same counters and the same datapath statistics (ops per
    /// class, extremes, overflows), recorded on top of earlier results; where a result
    /// would overflow it records nothing and the loop runs instead.
    #[test]
    fn fixed_search_is_the_loop_with_the_same_statistics() {
        let mut r = stream(13);
        let tree = Tree { parent: vec![0] };
        let mut stack = Vec::new();
        let perts = [
            Datapath::with_format("bdu_test_pert_a", Format::signed(48, 24)).unwrap(),
            Datapath::with_format("bdu_test_pert_b", Format::signed(40, 44)).unwrap(),
        ];
        for (fi, (format, scale, expect)) in fixed_formats().into_iter().enumerate() {
            let dp = Datapath::with_format(&format!("bdu_test_coef_{fi}"), format).unwrap();
            let (mut fast, mut generic, mut found) = (0, 0, 0);
            for i in 0..400 {
                let (q, c) = random_case(&mut r, &tree, i, (10, 3.0, i % 17 == 0));
                let q = q.map(|x| if format.signed { x * scale } else { x.abs() });
                let pv = match i % 4 {
                    0 | 1 => 0.0,
                    2 => unit(r()).abs() * 0.5,
                    _ => unit(r()) * 0.01,
                };
                let ctx = Query {
                    tree: c.tree,
                    mask: c.mask,
                    levels: c.levels,
                    leaves: c.leaves,
                    test: c.test,
                    renormalize: false,
                    pert: perts[i % 2].lit(pv),
                };
                let (levels, leaves) = (ctx.levels, ctx.leaves);
                let level = (r() % u64::from(levels + 1)) as u32;
                let cell = leaves.0.min((1 << levels) - 1) >> (levels - level);
                // Earlier results in the datapath, which the search's extend or not.
                let earlier = unit(r()) * 2.0;
                let qx = q.map(|x| dp.lit(x));
                stack.resize(levels as usize + 1, qx);
                for front in [true, false] {
                    let mut runs = Vec::new();
                    for fixed in [false, true] {
                        stats::reset();
                        let _ = dp.lit(earlier);
                        let mut w = DepthWork::default();
                        let at = (level, cell);
                        let got = if fixed {
                            search_base(&mut stack, qx, &ctx, at, front, &mut w)
                        } else {
                            search_base_loop(&mut stack, qx, &ctx, at, front, &mut w)
                        };
                        runs.push((got, w, stats::take()));
                    }
                    assert_eq!(runs[1], runs[0], "format {fi} case {i}");
                    found += usize::from(runs[0].0.is_some());
                    // The raw-word search alone, where it applies: all or nothing.
                    let top = levels - level;
                    let (lo, hi) = leaves;
                    if level == levels || lo > hi || cell < lo >> top || cell > hi >> top {
                        continue;
                    }
                    stats::reset();
                    let _ = dp.lit(earlier);
                    let mut w = DepthWork::default();
                    let direct = search_fixed(&qx, &ctx, (level, cell), front, &mut w);
                    let st = stats::take();
                    match direct {
                        Some(got) => {
                            fast += 1;
                            assert_eq!((got, w, st), runs[0], "format {fi} case {i}");
                        }
                        None => {
                            generic += 1;
                            assert_eq!(w, DepthWork::default(), "format {fi} case {i}");
                            let ops = st.get(dp.name()).map(|c| c.ops);
                            assert_eq!(ops, Some(1), "format {fi} case {i}");
                        }
                    }
                }
            }
            let seen = (fast > 0, generic > 0);
            let want = match expect {
                Expect::Fast => (true, false),
                Expect::Overflows => (true, true),
                Expect::Generic => (false, true),
            };
            assert_eq!(seen, want, "format {fi}: {fast} fast, {generic} generic");
            // (An unsigned quadric is never negative: every search of a range finds.)
            let (least, most) = if format.signed { (50, 750) } else { (700, 800) };
            assert!(
                (least..=most).contains(&found),
                "format {fi}: {found} of 800 found"
            );
        }
    }
}
