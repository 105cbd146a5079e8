//! The arithmetic the units are written against.
//!
//! Every unit and every closed form is generic over [`Real`], so the float golden model
//! (`f64`) and the bit-accurate hardware model (runtime fixed-point formats, see
//! [`fixed`]) are the same code instantiated twice. Forward-mode [`dual`] numbers over any
//! `Real` give exact derivatives of the same code (field gradients, `df/dt` along a ray).
//!
//! Conventions a `Real` must honour:
//! - a binary operation's result takes the format of its left operand (for `f64`, trivially);
//! - [`Real::lit`] makes a constant in the format of `self`, so generic code never names a
//!   width;
//! - `shr`/`shl` are exact scalings by powers of two before the destination's rounding.

pub mod atan;
pub mod batch;
pub(crate) mod counters;
pub mod datapath;
pub mod dual;
pub mod fixed;
pub mod format;
pub mod funits;
pub mod lits;
pub mod stats;
pub mod vec3;

pub use dual::Dual;
pub use lits::Lits;
pub use vec3::V3;

use std::fmt::Debug;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// `/` as a product with the reciprocal (the hardware has no divider: a function unit
/// and a multiply), and `+=`, `-=`, `*=` by `+`, `-`, `*`, for a fixed-point [`Real`].
macro_rules! derived_ops {
    ($t:ty) => {
        impl std::ops::Div for $t {
            type Output = Self;
            #[inline(always)]
            #[allow(clippy::suspicious_arithmetic_impl)] // division is a multiply by design
            fn div(self, o: Self) -> Self {
                self * o.recip()
            }
        }
        impl std::ops::AddAssign for $t {
            #[inline(always)]
            fn add_assign(&mut self, o: Self) {
                *self = *self + o;
            }
        }
        impl std::ops::SubAssign for $t {
            #[inline(always)]
            fn sub_assign(&mut self, o: Self) {
                *self = *self - o;
            }
        }
        impl std::ops::MulAssign for $t {
            #[inline(always)]
            fn mul_assign(&mut self, o: Self) {
                *self = *self * o;
            }
        }
    };
}
pub(crate) use derived_ops;

/// A number the pipeline's datapaths compute with.
pub trait Real:
    Copy
    + Debug
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
{
    /// A constant `x` in the same format as `self` (rounded as that format rounds).
    fn lit(self, x: f64) -> Self;
    /// Constant `i` of `c` in the format of `self`: [`Real::lit`] of `c.get(i)`, with the
    /// same result and count; fixed point converts it once per datapath ([`lits`]).
    #[inline(always)]
    fn lit_of<const N: usize>(self, c: &Lits<N>, i: usize) -> Self {
        self.lit(c.get(i))
    }
    /// The value as a float, for reports and comparisons (exact for `f64`, and for fixed point
    /// up to 53 significant bits; the nearest float beyond).
    fn to_f64(self) -> f64;
    /// `self · 2^-n`, exact before the destination format's rounding.
    fn shr(self, n: u32) -> Self;
    /// `self · 2^n`, exact before the destination format's overflow handling.
    fn shl(self, n: u32) -> Self;
    /// Absolute value.
    fn abs(self) -> Self;
    /// Square root; a function unit in hardware. Negative input gives 0.
    fn sqrt(self) -> Self;
    /// `1 / self`; a function unit in hardware.
    fn recip(self) -> Self;
    /// Four-quadrant arctangent of `self / x`, in `(-π, π]`; a function unit in hardware.
    fn atan2(self, x: Self) -> Self;
    /// Floating point: relative rounding only, never saturating, so a closed form stays
    /// within rounding of the exact field (the root solver then skips its repair).
    const FLOAT: bool = false;
    /// The value as fixed point (`None` for floats): a kernel that runs one datapath's
    /// operations on its raw words, recording their counts in one batch, starts from it.
    #[inline(always)]
    fn as_fx(self) -> Option<fixed::Fx> {
        None
    }
    /// The fixed-point value `x` as `Self` (`None` unless `Self` is [`fixed::Fx`]): how a
    /// batched kernel's results ([`batch`]) come back into generic code.
    #[inline(always)]
    fn from_fx(_x: fixed::Fx) -> Option<Self> {
        None
    }

    /// Zero in the format of `self`.
    #[inline]
    fn zero_like(self) -> Self {
        self.lit(0.0)
    }
    /// `-self` when `neg`, else `self` (the `±` of a step toward a child): a negation
    /// when it is one.
    #[inline(always)]
    fn neg_if(self, neg: bool) -> Self {
        if neg { -self } else { self }
    }
    /// `max(self, o)`; on equality `self`.
    #[inline]
    fn max(self, o: Self) -> Self {
        if o > self { o } else { self }
    }
    /// `min(self, o)`; on equality `self`.
    #[inline]
    fn min(self, o: Self) -> Self {
        if o < self { o } else { self }
    }
    /// Arctangent, `atan2(self, 1)`.
    #[inline]
    fn atan(self) -> Self {
        self.atan2(self.lit(1.0))
    }
    /// `self²`.
    #[inline]
    fn sq(self) -> Self {
        self * self
    }
    /// `self` converted into the format of `like` (rounded and overflowed as that format
    /// does): the explicit crossing from one datapath to another.
    fn cast(self, like: Self) -> Self;
}

impl Real for f64 {
    const FLOAT: bool = true;
    #[inline]
    fn lit(self, x: f64) -> Self {
        x
    }
    #[inline]
    fn cast(self, _like: Self) -> Self {
        self
    }
    #[inline]
    fn to_f64(self) -> f64 {
        self
    }
    #[inline]
    fn shr(self, n: u32) -> Self {
        self * f64::powi(2.0, -(n as i32))
    }
    #[inline]
    fn shl(self, n: u32) -> Self {
        self * f64::powi(2.0, n as i32)
    }
    #[inline]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline]
    fn sqrt(self) -> Self {
        if self > 0.0 { f64::sqrt(self) } else { 0.0 }
    }
    #[inline]
    fn recip(self) -> Self {
        1.0 / self
    }
    #[inline]
    fn atan2(self, x: Self) -> Self {
        atan::atan2(self, x)
    }
    #[inline]
    fn atan(self) -> Self {
        f64::atan(self)
    }
    /// The sign bit flipped when `neg`: `-self` bit for bit, without a branch.
    #[inline(always)]
    fn neg_if(self, neg: bool) -> Self {
        f64::from_bits(self.to_bits() ^ (u64::from(neg) << 63))
    }
}
