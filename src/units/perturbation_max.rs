//! Perturbation max unit: eq. (12) over a box, for a shell's whole perturbation tree.
//!
//! A perturbation whose free form is negative over the whole box is out of play there
//! and in every sub-box: its bit is cleared from the live mask and never set again. The
//! rest are bounded by `max(0, U_k)²`, where `U_k` is the upper bound of `Q_k` (its base
//! quadric's bound plus its own perturbations' bounds).

use super::coefficient_transformer::Coefs;
use super::envelope_tester::upper_bound;
use crate::arith::Real;
use crate::pipeline::EnvelopeTest;

/// Largest number of quadrics (base plus perturbations) one shell may have: the live mask
/// is one 64-bit word.
pub const MAX_NODES: usize = 64;

/// A shell's free-form tree flattened in pre-order: node 0 is the base quadric, node `k > 0`
/// a perturbation of node `parent[k] < k`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Tree {
    /// `parent[0]` is unused (0).
    pub parent: Vec<u8>,
}

impl Tree {
    /// Number of quadrics.
    pub fn len(&self) -> usize {
        self.parent.len()
    }
    /// A tree of only a base quadric?
    pub fn is_empty(&self) -> bool {
        self.parent.len() <= 1
    }
    /// The mask with every node live.
    pub fn full_mask(&self) -> u64 {
        if self.len() >= 64 {
            u64::MAX
        } else {
            (1u64 << self.len()) - 1
        }
    }
}

/// The bound `R` of the base's perturbations over the box, and the new live mask.
/// `coefs[k]` must hold node `k`'s coefficients over the box for every live `k`; the
/// bounds are formed in the datapath of `pert` (squares outgrow the coefficients).
#[inline]
pub fn bound<R: Real>(
    coefs: &[Coefs<R>],
    tree: &Tree,
    mask: u64,
    test: EnvelopeTest,
    pert: R,
) -> (R, u64) {
    let n = tree.len();
    let zero = pert.zero_like();
    let mut acc = [zero; MAX_NODES];
    let mut mask = mask;
    for k in (1..n).rev() {
        if mask & (1 << k) == 0 {
            continue;
        }
        let u = acc[k] + upper_bound(&coefs[k], test).cast(pert);
        if u < zero {
            mask &= !(1u64 << k);
        } else {
            let p = tree.parent[k] as usize;
            acc[p] += u * u;
        }
    }
    // A perturbation under a dead one is dead too.
    for k in 1..n {
        if mask & (1 << tree.parent[k]) == 0 {
            mask &= !(1u64 << k);
        }
    }
    (acc[0], mask)
}
