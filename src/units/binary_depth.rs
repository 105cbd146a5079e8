//! Binary-depth unit: below a pixel's quadtree leaf, the box is halved in depth only
//! (the binary tree whose root is the leaf). Searching front to back finds the shell's
//! first entry, back to front its last exit, each to `levels` halvings
//! (docs/units.md §Binary-depth unit).
//!
//! One search, written once against [`Real`]: depth first over the depth cells, the near
//! child first from the front, each cell stepped from its parent by the depth step and
//! tested by the envelope test (with the perturbation max unit's bound when the shell has
//! perturbations), cells outside the searched leaves culled by integer compares alone.
//! The golden model runs it in `f64`; the hardware model runs a lone quadric's search on
//! one [`Batch`] of the coefficient datapath (raw words, counted once per search) and
//! everything else on [`Fx`](crate::arith::fixed::Fx), with the same bits and counts
//! either way.

use super::coefficient_transformer::{
    Coefs, DepthCell, depth_cell, depth_child, depth_step, renormalize, with_cell,
};
use super::envelope_tester::{outside, upper_bound_cell};
use super::perturbation_max::{self, Tree};
use crate::arith::Real;
use crate::arith::batch::{Batch, Word};
use crate::pipeline::EnvelopeTest;
use crate::shell::quadric::idx::A44;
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

impl DepthWork {
    /// Adds another search's work.
    pub fn add(&mut self, o: &DepthWork) {
        self.steps += o.steps;
        self.tests += o.tests;
        self.pmu_runs += o.pmu_runs;
        self.range_culls += o.range_culls;
        self.renormalizations += o.renormalizations;
    }
}

/// One shell's depth search in one column: what stays fixed while it runs. The
/// traversal and the RTL test benches build it once and ask for the column's interval
/// ([`Query::interval`]) or, below a tile that already searched, the restricted one
/// ([`Query::interval_within`]).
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
    /// The perturbation bound of a shell without perturbations: the perturbation
    /// datapath's zero (the format the bounds are formed in).
    pub pert: R,
}

/// The binary-depth unit's depth stack, kept by the caller and reused search to search:
/// per level of the path, the base quadric's depth cell and (for a shell with
/// perturbations, or with block floating point) the level's whole node set.
#[derive(Clone, Debug, Default)]
pub struct DepthStack<R> {
    /// Level `l`'s node set at `l · n ..` (`n` quadrics per set).
    nodes: Vec<Coefs<R>>,
    /// Level `l`'s base cell.
    cells: Vec<DepthCell<R>>,
}

impl<R> DepthStack<R> {
    /// An empty stack (it grows to the deepest search's size and stays).
    pub const fn new() -> Self {
        Self {
            nodes: Vec::new(),
            cells: Vec::new(),
        }
    }
}

thread_local! {
    /// The depth stack of the searches run on a [`Batch`]'s words (per worker, as the
    /// caller's stack is for the searches run on their own values).
    static WORDS: RefCell<DepthStack<Word>> = const { RefCell::new(DepthStack::new()) };
}

/// Most depth levels a search takes (the per-level masks live in a fixed array).
pub const MAX_LEVELS: u32 = 63;

impl<R: Real> Query<'_, R> {
    /// The shell's depth interval in the column whose root coefficients are `coefs`, as
    /// leaf-cell indices `(first, last)` at depth `levels` (cell `c` spans NDC depth
    /// `[-1 + 2c/2^levels, -1 + 2(c+1)/2^levels]`), or `None` if every leaf is culled.
    pub fn interval(
        &self,
        coefs: &[Coefs<R>],
        stack: &mut DepthStack<R>,
        work: &mut DepthWork,
    ) -> Option<(u64, u64)> {
        self.run(coefs, (0, 0), stack, work)
    }

    /// [`Query::interval`] for a pixel whose quadtree tile already bounded the shell to
    /// `leaves` (the tile's own search, a box containing the pixel's): the search starts
    /// at the deepest depth cell holding all of `leaves`, whose coefficients are stepped
    /// down the path from the pixel's root without envelope tests (skipping a test only
    /// culls less). The path's steps are counted as depth steps, not tests.
    pub fn interval_within(
        &self,
        coefs: &[Coefs<R>],
        stack: &mut DepthStack<R>,
        work: &mut DepthWork,
    ) -> Option<(u64, u64)> {
        let (lo, hi) = self.leaves;
        if lo > hi || self.levels == 0 {
            return None;
        }
        // Depth level of the common ancestor of `lo` and `hi`, and its index there.
        let differ = (64 - (lo ^ hi).leading_zeros()).min(self.levels);
        self.run(coefs, (self.levels - differ, lo >> differ), stack, work)
    }

    /// The search from the cell `start`, on one batch of the coefficient datapath when
    /// the arithmetic allows (a lone quadric in fixed point without block floating
    /// point: one datapath throughout), else on `R` itself.
    fn run(
        &self,
        coefs: &[Coefs<R>],
        start: (u32, u64),
        stack: &mut DepthStack<R>,
        work: &mut DepthWork,
    ) -> Option<(u64, u64)> {
        if self.tree.len() == 1
            && !self.renormalize
            && let Some(b) = Batch::of(coefs[0][A44])
        {
            let before = *work;
            let found = WORDS.with_borrow_mut(|words| {
                let q = Query {
                    tree: self.tree,
                    mask: self.mask,
                    levels: self.levels,
                    leaves: self.leaves,
                    test: self.test,
                    renormalize: false,
                    pert: b.word_exact(self.pert),
                };
                q.ends(&[coefs[0].map(|x| b.word(x))], start, words, work)
            });
            if b.commit() {
                return found;
            }
            *work = before;
        }
        self.ends(coefs, start, stack, work)
    }

    /// First entry and last exit from the cell `(start, cell)`, whose coefficients are
    /// stepped there from the column's root `coefs` without tests.
    fn ends(
        &self,
        coefs: &[Coefs<R>],
        (start, cell): (u32, u64),
        stack: &mut DepthStack<R>,
        work: &mut DepthWork,
    ) -> Option<(u64, u64)> {
        let n = self.tree.len();
        let levels = self.levels as usize + 1;
        // The stack grows, and a level is written before it is read: never cleared.
        if stack.nodes.len() < levels * n {
            stack.nodes.resize(levels * n, coefs[0]);
        }
        if stack.cells.len() < levels {
            stack.cells.resize(levels, depth_cell(&coefs[0]));
        }
        let nodes = &mut stack.nodes;
        nodes[..n].copy_from_slice(&coefs[..n]);
        for l in 0..start as usize {
            let k: i8 = if (cell >> (start as usize - 1 - l)) & 1 != 0 {
                1
            } else {
                -1
            };
            let (head, tail) = nodes.split_at_mut((l + 1) * n);
            let (parent, child) = (&head[l * n..], &mut tail[..n]);
            for q in 0..n {
                child[q] = if self.mask & (1 << q) != 0 {
                    depth_child(&parent[q], k)
                } else {
                    parent[q]
                };
            }
            work.steps += 1;
            if self.renormalize && renormalize(child, self.tree, self.mask) {
                work.renormalizations += 1;
            }
        }
        stack.cells[start as usize] = depth_cell(&stack.nodes[start as usize * n]);
        // A lone quadric's search has no perturbation bounds and no masks to keep, and
        // without block floating point a cell's A11, A22 and A12 are the column's: the
        // same search, with that (and the envelope test) known when it is compiled.
        let tight = self.test == EnvelopeTest::Tight;
        let search = match (n == 1, self.renormalize, tight) {
            (true, false, true) => Self::search::<true, false, true>,
            (true, false, false) => Self::search::<true, false, false>,
            (true, true, true) => Self::search::<true, true, true>,
            (true, true, false) => Self::search::<true, true, false>,
            (false, false, true) => Self::search::<false, false, true>,
            (false, false, false) => Self::search::<false, false, false>,
            (false, true, true) => Self::search::<false, true, true>,
            (false, true, false) => Self::search::<false, true, false>,
        };
        let first = search(self, stack, (start, cell), true, work)?;
        let last = search(self, stack, (start, cell), false, work)?;
        Some((first, last))
    }

    /// Depth first from the cell `(level, cell)` (its base cell at `stack.cells[level]`,
    /// its node set at `stack.nodes[level · n ..]`) to the first leaf of `leaves` no
    /// envelope test culls: the near child first when `front`. Each child's base cell is
    /// stepped from its parent's (in registers) and so is every live perturbation, the
    /// perturbation max unit bounds the perturbations (clearing the ones out of play
    /// there and below), and the envelope test decides the child; a child holding no
    /// leaf of `leaves` is culled before any step. `LONE`: the shell is one quadric;
    /// `RENORM`: block floating point (`self.renormalize`), which also scales a cell's
    /// `A11`, `A22`, `A12` (without it they are the column's); `TIGHT`: the sign-aware
    /// envelope test (`self.test`). The counters are kept in locals and added once.
    fn search<const LONE: bool, const RENORM: bool, const TIGHT: bool>(
        &self,
        stack: &mut DepthStack<R>,
        (level, cell): (u32, u64),
        front: bool,
        work: &mut DepthWork,
    ) -> Option<u64> {
        let (levels, (lo, hi)) = (self.levels, self.leaves);
        if level >= levels {
            return Some(cell);
        }
        debug_assert!(levels <= MAX_LEVELS && RENORM == self.renormalize);
        let test = if TIGHT {
            EnvelopeTest::Tight
        } else {
            EnvelopeTest::Paper
        };
        debug_assert_eq!(test, self.test);
        let n = if LONE { 1 } else { self.tree.len() };
        let DepthStack { nodes, cells } = stack;
        // The start's base gives every cell's A11, A22, A12 without block floating point
        // (a depth step leaves them alone); with it, each cell's own base does, kept in
        // its node set.
        let column = nodes[level as usize * n];
        // The live nodes at each level of the path (a lone quadric's never change).
        let mut masks = [0u64; MAX_LEVELS as usize + 1];
        if !LONE {
            masks[level as usize] = self.mask;
        }
        let culled = |lvl: u32, c: u64| {
            let span = levels - lvl - 1;
            (c < lo >> span) | (c > hi >> span)
        };
        // The child tried first: the near one (bit 0) from the front.
        let first = u64::from(!front);
        let (mut lvl, mut cell) = (level, cell);
        let mut cur = cells[lvl as usize];
        let mut w = DepthWork::default();
        // The child of `cell` tested next, and whether the other one is still to try.
        // Where the first child is culled the second is tried (a cell that holds a leaf
        // of `lo..=hi` has a child that does; only where `lo > hi` can both be culled).
        let skip = culled(lvl, 2 * cell + first);
        w.range_culls += u64::from(skip);
        let (mut bit, mut second_left) = (first ^ u64::from(skip), !skip);
        let mut both_culled = skip && culled(lvl, 2 * cell + bit);
        let found = 'search: loop {
            if both_culled {
                w.range_culls += 1;
                both_culled = false;
                second_left = false;
            } else {
                let k: i8 = if bit != 0 { 1 } else { -1 };
                let mask = if LONE { self.mask } else { masks[lvl as usize] };
                let child = (lvl as usize + 1) * n;
                // (The base is live at every cell: the perturbation max unit clears only
                // perturbations.)
                let mut base = if mask & 1 != 0 {
                    depth_step(&cur, k)
                } else {
                    cur
                };
                if !LONE {
                    let (head, tail) = nodes.split_at_mut(child);
                    let parent = &head[lvl as usize * n..];
                    for q in 1..n {
                        if mask & (1 << q) != 0 {
                            tail[q] = depth_child(&parent[q], k);
                        }
                    }
                }
                w.steps += 1;
                let top = if RENORM {
                    let (head, set) = nodes.split_at_mut(child);
                    set[0] = with_cell(&head[lvl as usize * n], &base);
                    if renormalize(&mut set[..n], self.tree, mask) {
                        w.renormalizations += 1;
                        base = depth_cell(&set[0]);
                    }
                    set[0]
                } else {
                    column
                };
                let (r, m) = if LONE {
                    (self.pert, mask)
                } else {
                    w.pmu_runs += 1;
                    let set = &nodes[child..child + n];
                    perturbation_max::bound(set, self.tree, mask, test, self.pert)
                };
                w.tests += 1;
                if !outside(upper_bound_cell(&top, &base, test), r) {
                    let c = 2 * cell + bit;
                    if lvl + 1 == levels {
                        break Some(c);
                    }
                    cells[lvl as usize + 1] = base;
                    if !LONE {
                        masks[lvl as usize + 1] = m;
                    }
                    (lvl, cell, cur) = (lvl + 1, c, base);
                    let skip = culled(lvl, 2 * cell + first);
                    w.range_culls += u64::from(skip);
                    (bit, second_left) = (first ^ u64::from(skip), !skip);
                    both_culled = skip && culled(lvl, 2 * cell + bit);
                    continue;
                }
            }
            if second_left {
                // The first child failed: the second, unless culled.
                second_left = false;
                if culled(lvl, 2 * cell + (first ^ 1)) {
                    w.range_culls += 1;
                } else {
                    bit = first ^ 1;
                    continue;
                }
            }
            // Both children done: up to the nearest cell on the path whose second child
            // is still to try.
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
                    w.range_culls += 1;
                    continue;
                }
                cur = cells[lvl as usize];
                (bit, second_left) = (first ^ 1, false);
                continue 'search;
            }
        };
        work.add(&w);
        found
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arith::datapath::Datapath;
    use crate::arith::fixed::Fx;
    use crate::arith::format::{Format, Overflow, Round};
    use crate::arith::stats;
    use crate::units::envelope_tester::upper_bound;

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

    /// The search as a recursion over the depth cells, the definition the loop keeps:
    /// for each child in order, culled by the leaf range, or stepped (every live node),
    /// renormalised, bounded by the perturbation max unit and tested; the first leaf
    /// that passes.
    fn reference<R: Real>(
        stack: &mut [Coefs<R>],
        q: &Query<R>,
        mask: u64,
        (level, cell): (u32, u64),
        front: bool,
        work: &mut DepthWork,
    ) -> Option<u64> {
        if level == q.levels {
            return Some(cell);
        }
        let n = q.tree.len();
        let order: [i8; 2] = if front { [-1, 1] } else { [1, -1] };
        let span = q.levels - level - 1;
        for k in order {
            let c = 2 * cell + u64::from(k > 0);
            if (c << span) > q.leaves.1 || (((c + 1) << span) - 1) < q.leaves.0 {
                work.range_culls += 1;
                continue;
            }
            let (head, tail) = stack.split_at_mut((level as usize + 1) * n);
            let parent = &head[level as usize * n..];
            let child = &mut tail[..n];
            for i in 0..n {
                if mask & (1 << i) != 0 {
                    child[i] = depth_child(&parent[i], k);
                }
            }
            work.steps += 1;
            if q.renormalize && renormalize(child, q.tree, mask) {
                work.renormalizations += 1;
            }
            let (r, m) = if n > 1 {
                work.pmu_runs += 1;
                perturbation_max::bound(child, q.tree, mask, q.test, q.pert)
            } else {
                (q.pert, mask)
            };
            work.tests += 1;
            if outside(upper_bound(&child[0], q.test), r) {
                continue;
            }
            if let Some(found) = reference(stack, q, m, (level + 1, c), front, work) {
                return Some(found);
            }
        }
        None
    }

    /// Both ends by [`reference`] from the column root `coefs`, stepped down to `start`
    /// without tests first.
    fn reference_ends<R: Real>(
        q: &Query<R>,
        coefs: &[Coefs<R>],
        (start, cell): (u32, u64),
        work: &mut DepthWork,
    ) -> Option<(u64, u64)> {
        let n = q.tree.len();
        let mut stack = vec![coefs[0]; (q.levels as usize + 1) * n];
        stack[..n].copy_from_slice(coefs);
        for l in 0..start as usize {
            let k = if (cell >> (start as usize - 1 - l)) & 1 != 0 {
                1
            } else {
                -1
            };
            for i in 0..n {
                stack[(l + 1) * n + i] = if q.mask & (1 << i) != 0 {
                    depth_child(&stack[l * n + i], k)
                } else {
                    stack[l * n + i]
                };
            }
            work.steps += 1;
            let child = &mut stack[(l + 1) * n..(l + 2) * n];
            if q.renormalize && renormalize(child, q.tree, q.mask) {
                work.renormalizations += 1;
            }
        }
        let first = reference(&mut stack, q, q.mask, (start, cell), true, work)?;
        let last = reference(&mut stack, q, q.mask, (start, cell), false, work)?;
        Some((first, last))
    }

    /// The start of a restricted search over `leaves` (`lo <= hi`): the deepest cell
    /// holding them.
    fn within_start((lo, hi): (u64, u64), levels: u32) -> (u32, u64) {
        let differ = (64 - (lo ^ hi).leading_zeros()).min(levels);
        (levels - differ, lo >> differ)
    }

    /// A random case: nodes, tree, levels, leaf range, envelope test, block floating point.
    type Case = (Vec<Coefs<f64>>, Tree, u32, (u64, u64), EnvelopeTest, bool);

    /// A random free form: a base mostly negative at the centre (so many columns miss
    /// the shell) and up to `max_perts` perturbations, nested at random; its query over a
    /// random leaf range (reversed, i.e. empty, when `empty`), alternating the envelope
    /// tests and block floating point by `i`.
    fn random_case(
        r: &mut impl FnMut() -> u64,
        i: usize,
        (max_levels, max_perts, empty): (u64, usize, bool),
    ) -> Case {
        let perts = if max_perts == 0 {
            0
        } else {
            (r() % (max_perts as u64 + 1)) as usize
        };
        let mut nodes = Vec::new();
        let mut parent = vec![0u8];
        let mut base: Coefs<f64> = std::array::from_fn(|_| unit(r()));
        base[9] -= 2.0;
        nodes.push(base);
        for k in 1..=perts {
            let mut q: Coefs<f64> = std::array::from_fn(|_| unit(r()) * 0.6);
            q[9] -= 0.3;
            nodes.push(q);
            parent.push((r() % k as u64) as u8);
        }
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
        let renorm = i % 5 == 4;
        (nodes, Tree { parent }, levels, leaves, test, renorm)
    }

    /// The loop visits the cells of the recursion in its order: the same ends and the same
    /// steps, tests, bounds, renormalisations and range culls, for either envelope test,
    /// with and without perturbations and block floating point, any depth range (also an
    /// empty one, `lo > hi`), from the root and from a coherence tile's start.
    #[test]
    fn the_search_is_the_recursion() {
        let mut r = stream(5);
        let mut stack = DepthStack::new();
        let (mut found, mut with_perts) = (0, 0);
        for i in 0..6000 {
            let (nodes, tree, levels, leaves, test, renormalize) =
                random_case(&mut r, i, (10, 3, i % 17 == 0));
            with_perts += usize::from(tree.len() > 1);
            let q = Query {
                tree: &tree,
                mask: tree.full_mask(),
                levels,
                leaves,
                test,
                renormalize,
                pert: 0.0,
            };
            let (mut w0, mut w1) = (DepthWork::default(), DepthWork::default());
            let want = reference_ends(&q, &nodes, (0, 0), &mut w0);
            let got = q.interval(&nodes, &mut stack, &mut w1);
            assert_eq!(got, want, "case {i}");
            assert_eq!(w1, w0, "case {i}");
            found += usize::from(got.is_some());
            // The restricted search: the path to the common ancestor, then the search.
            if leaves.0 <= leaves.1 {
                let (mut w0, mut w1) = (DepthWork::default(), DepthWork::default());
                let want = reference_ends(&q, &nodes, within_start(leaves, levels), &mut w0);
                let got = q.interval_within(&nodes, &mut stack, &mut w1);
                assert_eq!(got, want, "case {i} within");
                assert_eq!(w1, w0, "case {i} within");
            }
        }
        // Both outcomes and both kinds of shell occur often enough to mean something.
        assert!(found > 600 && found < 5400, "{found} of 6000 found");
        assert!(with_perts > 3000, "{with_perts} with perturbations");
    }

    /// Coefficient formats for the fixed-point tests, with the scale of the random
    /// quadric: fraction bits from 10 to 54, every rounding mode, both overflow modes,
    /// an unsigned word, formats narrow enough to overflow.
    fn fixed_formats() -> Vec<(Format, f64)> {
        use Overflow::{Sat, Wrap};
        use Round::{Rnd, RndConv, Trn};
        let f = |bits, frac, round, overflow| {
            Format::signed(bits, frac)
                .with_round(round)
                .with_overflow(overflow)
        };
        vec![
            (f(48, 40, Trn, Sat), 1.0),
            (f(32, 20, Rnd, Wrap), 1.0),
            (f(40, 30, RndConv, Sat), 1.0),
            (f(58, 50, RndConv, Wrap), 1.0),
            (f(20, 10, Trn, Wrap), 3.0),
            (f(12, 9, Trn, Sat), 1.0),
            (f(10, 6, Rnd, Wrap), 2.0),
            (f(11, 8, RndConv, Sat), 1.0),
            (Format::unsigned(20, 12).with_round(Rnd), 1.0),
            (f(59, 50, Trn, Sat), 1.0),
            (f(64, 54, Trn, Sat), 1.0),
        ]
    }

    /// In fixed point the search gives what the recursion gives on `Fx` op by op: the
    /// same ends, the same counters and the same datapath statistics (ops, extremes,
    /// overflows), recorded on top of earlier results — whether it ran on one batch of
    /// raw words (a lone quadric in a format that allows it) or on `Fx`; and lone
    /// quadrics in the formats a batch takes do run batched.
    #[test]
    fn fixed_point_search_has_the_recursions_bits_and_statistics() {
        let mut r = stream(13);
        let mut stack = DepthStack::new();
        let perts = [
            Datapath::with_format("bdu_test_pert_a", Format::signed(48, 24)).unwrap(),
            Datapath::with_format("bdu_test_pert_b", Format::signed(40, 44)).unwrap(),
        ];
        for (fi, (format, scale)) in fixed_formats().into_iter().enumerate() {
            let dp = Datapath::with_format(&format!("bdu_test_coef_{fi}"), format).unwrap();
            let (mut found, mut batched) = (0, 0);
            for i in 0..300 {
                let perts_max = if i % 3 == 0 { 2 } else { 0 };
                let (nodes, tree, levels, leaves, test, renormalize) =
                    random_case(&mut r, i, (10, perts_max, i % 17 == 0));
                let nodes: Vec<Coefs<Fx>> = nodes
                    .iter()
                    .map(|c| c.map(|x| dp.lit(if format.signed { x * scale } else { x.abs() })))
                    .collect();
                let q = Query {
                    tree: &tree,
                    mask: tree.full_mask(),
                    levels,
                    leaves,
                    test,
                    renormalize,
                    pert: perts[i % 2].zero(),
                };
                // Earlier results in the datapath, which the search's extend or not.
                let earlier = unit(r()) * 2.0;
                let within = i % 2 == 1 && leaves.0 <= leaves.1;
                let mut runs = Vec::new();
                for ours in [false, true] {
                    stats::reset();
                    let _ = dp.lit(earlier);
                    let mut w = DepthWork::default();
                    let got = if ours {
                        let before = Batch::committed();
                        let got = if within {
                            q.interval_within(&nodes, &mut stack, &mut w)
                        } else {
                            q.interval(&nodes, &mut stack, &mut w)
                        };
                        batched += Batch::committed() - before;
                        got
                    } else {
                        let start = if within {
                            within_start(leaves, levels)
                        } else {
                            (0, 0)
                        };
                        reference_ends(&q, &nodes, start, &mut w)
                    };
                    runs.push((got, w, stats::take()));
                }
                assert_eq!(runs[1], runs[0], "format {fi} case {i}");
                found += usize::from(runs[0].0.is_some());
            }
            // The formats a batch takes (words held in an i64, rounding by trn or rnd,
            // 1..=63 fraction bits: here all but rnd_conv) run batched; the others never
            // do.
            let batchable = format.round != Round::RndConv;
            assert_eq!(batched > 0, batchable, "format {fi}: {batched} batched");
            assert!(found > 20, "format {fi}: {found} of 300 found");
        }
    }
}
