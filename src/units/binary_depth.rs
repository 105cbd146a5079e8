//! Binary-depth unit: below a pixel's quadtree leaf, the box is halved in depth only
//! (the binary tree whose root is the leaf). Searching front to back finds the shell's
//! first entry, back to front its last exit, each to `levels` halvings.

use super::coefficient_transformer::{Coefs, depth_child};
use super::envelope_tester::{outside, upper_bound};
use super::perturbation_max::{self, Tree};
use crate::arith::Real;
use crate::golden::EnvelopeTest;

/// Work done by one search, for the statistics.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DepthWork {
    /// Depth cells transformed (one per live shell node set).
    pub steps: u64,
    /// Envelope tests.
    pub tests: u64,
    /// Perturbation bounds computed.
    pub pmu_runs: u64,
}

/// The shell's depth interval in a pixel's column, as leaf-cell indices
/// `(first, last)` at depth `levels` (cell `c` spans NDC depth
/// `[-1 + 2c/2^levels, -1 + 2(c+1)/2^levels]`), or `None` if every leaf is culled.
pub fn interval<R: Real>(
    coefs: &[Coefs<R>],
    tree: &Tree,
    mask: u64,
    levels: u32,
    test: EnvelopeTest,
    scratch: &mut Vec<Coefs<R>>,
    work: &mut DepthWork,
) -> Option<(u64, u64)> {
    let n = tree.len();
    scratch.clear();
    scratch.resize((levels as usize + 1) * n, coefs[0]);
    scratch[..n].copy_from_slice(&coefs[..n]);
    let first = search(scratch, tree, mask, 0, 0, levels, test, true, work)?;
    let last = search(scratch, tree, mask, 0, 0, levels, test, false, work)?;
    Some((first, last))
}

/// Depth-first search from the cell at `level` whose coefficients are in
/// `scratch[level*n ..]`; near child first when `front`.
#[allow(clippy::too_many_arguments)]
fn search<R: Real>(
    scratch: &mut [Coefs<R>],
    tree: &Tree,
    mask: u64,
    level: u32,
    cell: u64,
    levels: u32,
    test: EnvelopeTest,
    front: bool,
    work: &mut DepthWork,
) -> Option<u64> {
    if level == levels {
        return Some(cell);
    }
    let n = tree.len();
    let order: [i8; 2] = if front { [-1, 1] } else { [1, -1] };
    for k in order {
        let (head, tail) = scratch.split_at_mut((level as usize + 1) * n);
        let parent = &head[level as usize * n..];
        let child = &mut tail[..n];
        for q in 0..n {
            if mask & (1 << q) != 0 {
                child[q] = depth_child(&parent[q], k);
            }
        }
        work.steps += 1;
        let (r, m) = if n > 1 {
            work.pmu_runs += 1;
            perturbation_max::bound(child, tree, mask, test)
        } else {
            (child[0][0].zero_like(), mask)
        };
        work.tests += 1;
        if outside(upper_bound(&child[0], test), r) {
            continue;
        }
        let c = 2 * cell + if k > 0 { 1 } else { 0 };
        if let Some(found) = search(scratch, tree, m, level + 1, c, levels, test, front, work) {
            return Some(found);
        }
    }
    None
}
