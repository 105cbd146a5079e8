//! Constants read on every evaluation (a primitive's coordinates, kernel width, weight),
//! converted into a fixed-point datapath once.
//!
//! Converting a float is most of the cost of a constant in the hardware model, and the
//! closed forms and field bounds convert the same few per primitive at every sample. A
//! [`Lits`] keeps the raw words of the first datapath that reads it; every read is still
//! a counted constant of that datapath (the same op count, range and overflow record as
//! [`Real::lit`]), so the statistics cannot tell the two apart. Other datapaths, and
//! values the conversion's fast path does not take (NaN, ±∞, far out of range), convert
//! as [`Real::lit`] does.
//!
//! A clone starts with no raw words: a configuration sweep renders each point from its
//! own clone of the scene, so every point's formats get the fast path, not only the
//! first point's.
//!
//! [`Real::lit`]: super::Real::lit

use super::datapath::Datapath;
use std::sync::OnceLock;

/// `N` float constants and, once read in fixed point, their raw words in that datapath.
#[derive(Debug)]
pub struct Lits<const N: usize> {
    xs: [f64; N],
    fx: OnceLock<Raw<N>>,
}

/// The raw words of one datapath (`None`: the value takes the general conversion).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Raw<const N: usize> {
    pub dp: Datapath,
    pub raw: [Option<i64>; N],
}

impl<const N: usize> Clone for Lits<N> {
    /// The same constants, with no datapath's raw words yet (see the module doc).
    fn clone(&self) -> Self {
        Self::new(self.xs)
    }
}

impl<const N: usize> Lits<N> {
    /// The constants `xs`.
    pub const fn new(xs: [f64; N]) -> Self {
        Self {
            xs,
            fx: OnceLock::new(),
        }
    }

    /// Constant `i` as a float.
    #[inline(always)]
    pub fn get(&self, i: usize) -> f64 {
        self.xs[i]
    }

    /// The floats.
    #[inline(always)]
    pub fn values(&self) -> [f64; N] {
        self.xs
    }

    /// The raw words of `dp`, if they were formed for it.
    #[inline(always)]
    pub(crate) fn raw_in(&self, dp: Datapath) -> Option<&Raw<N>> {
        self.fx.get().filter(|r| r.dp == dp)
    }

    /// Forms the raw words of `dp` (`raw` converts one value, `None` for the general
    /// path) unless another datapath's are kept; `true` when `dp`'s are kept now.
    #[cold]
    pub(crate) fn fill(&self, dp: Datapath, raw: impl Fn(f64) -> Option<i64>) -> bool {
        let r = self.fx.get_or_init(|| Raw {
            dp,
            raw: self.xs.map(&raw),
        });
        r.dp == dp
    }
}

impl Lits<3> {
    /// A world-space vector's components.
    pub const fn vec(v: glam::DVec3) -> Self {
        Self::new([v.x, v.y, v.z])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arith::format::Format;

    #[test]
    fn a_clone_keeps_the_values_and_forms_its_own_datapaths_words() {
        let a = Datapath::with_format("lits_a", Format::signed(24, 16)).unwrap();
        let b = Datapath::with_format("lits_b", Format::signed(32, 20)).unwrap();
        let word = |frac: i32| move |x: f64| Some((x * f64::from(1 << frac)) as i64);
        let l = Lits::new([0.5, -2.25]);
        assert!(l.fill(a, word(16)));
        // The original keeps `a`'s words only; a clone starts empty and takes `b`'s.
        assert!(!l.fill(b, word(20)));
        let c = l.clone();
        assert_eq!(c.values(), l.values());
        assert!(c.raw_in(a).is_none());
        assert!(c.fill(b, word(20)));
        assert_eq!(c.raw_in(b).unwrap().raw, [Some(1 << 19), Some(-(9 << 18))]);
        assert_eq!(l.raw_in(a).unwrap().raw, [Some(1 << 15), Some(-(9 << 14))]);
    }
}
