//! Bit-accurate runtime fixed point: [`Fx`], a raw integer tagged with its [`Datapath`].
//!
//! Every operation forms its exact result in a wide integer (`i128`, with a sticky bit
//! where an operand's bits lie far below the destination's LSB: this changes no result),
//! then rounds it into the destination format by its [`Round`] mode and brings it into
//! the word by its [`Overflow`] mode. The destination is the left operand's datapath (as
//! [`Real`] requires), a conversion's target, or a function unit's output datapath.
//! `docs/fixed-point.md` gives each definition with worked examples; RTL that follows
//! them gets the same bits.
//!
//! Division `a / b` is `a · recip(b)`: `b`'s reciprocal unit (into its output format),
//! then a multiply into `a`'s format — the hardware has no divider.

use super::counters::{self, ADD, CONST, MUL, OTHER};
use super::format::pow2;
use super::{Lits, Real};
use std::cmp::Ordering;
use std::fmt;
use std::ops::{Add, Mul, Neg, Sub};

pub use super::datapath::Datapath;
pub use super::format::{Format, FormatError, Overflow, Round};
pub use super::funits::{Atan2Unit, FunctionUnits, RecipUnit, SqrtUnit};

/// A fixed-point value: the integer `raw` standing for `raw · 2^-frac` of its datapath's
/// format. 16 bytes, `Copy`.
#[derive(Clone, Copy)]
pub struct Fx {
    /// Sign-extended (signed) or zero-extended (unsigned) word; an unsigned 64-bit word
    /// holds its bit pattern.
    raw: i64,
    dp: Datapath,
}

/// Largest right shift done directly; beyond it the operand is first compressed into a
/// sticky bit (decision points stay even, so no rounding mode can tell).
const MAX_SHR: u32 = 125;
/// Shifts past this are all alike (everything is below the LSB or above the word).
const MAX_SHIFT: u32 = 600;

/// `floor(x / 2^k)` with the discarded bits OR-ed into bit 0 ("jamming"). Exact for every
/// rounding done afterwards at 2 or more bits above bit 0.
#[inline]
fn jam(x: i128, k: u32) -> i128 {
    if k == 0 {
        return x;
    }
    let (q, exact) = if k >= 127 {
        let q = x >> 127;
        (
            q,
            if k == 127 {
                (x as u128) << 1 == 0
            } else {
                x == 0
            },
        )
    } else {
        (x >> k, (x as u128) & ((1u128 << k) - 1) == 0)
    };
    q | (!exact as i128)
}

/// `x · 2^-s`, `s ≥ 1`, rounded to an integer by `mode`.
#[inline]
fn round_shr(x: i128, s: u32, mode: Round) -> i128 {
    let (x, s) = if s > MAX_SHR {
        (jam(x, s - MAX_SHR), MAX_SHR)
    } else {
        (x, s)
    };
    let q = x >> s;
    match mode {
        Round::Trn => q,
        Round::Rnd => {
            let r = (x as u128) & ((1u128 << s) - 1);
            q + (r >= 1u128 << (s - 1)) as i128
        }
        Round::RndConv => {
            let r = (x as u128) & ((1u128 << s) - 1);
            let half = 1u128 << (s - 1);
            q + (r > half || (r == half && q & 1 == 1)) as i128
        }
    }
}

/// `x · 2^k` if its magnitude stays below `2^126` (room for one more 64-bit addend).
#[inline]
fn shl_small(x: i128, k: u32) -> Option<i128> {
    if x == 0 {
        return Some(0);
    }
    if k > 125 {
        return None;
    }
    let t = x >> (126 - k);
    (t == 0 || t == -1).then(|| x << k)
}

/// The exact value `x · 2^-f` into `dp`.
#[inline(always)]
fn finish(x: i128, f: i32, dp: Datapath, class: usize) -> Fx {
    let i = dp.info();
    let s = f - i.frac;
    let q = if s == 0 {
        x
    } else if s > 0 {
        round_shr(x, (s as u32).min(MAX_SHIFT), i.format.round)
    } else {
        let k = (s.unsigned_abs()).min(MAX_SHIFT);
        match shl_small(x, k) {
            Some(q) => q,
            None => {
                let low = if k < 128 { (x as u128) << k } else { 0 };
                return overflow_big(low, x < 0, dp);
            }
        }
    };
    fit(q, dp, class)
}

/// [`finish`] for a function unit's result `x` held in an `i64`: a `fast` destination
/// with at most 63 bits to round off takes one `i64` shift (the same result and count).
#[inline(always)]
fn finish64(x: i64, f: i32, dp: Datapath) -> Fx {
    let i = dp.info();
    let s = f - i.frac;
    if i.fast && (0..=63).contains(&s) {
        let q = if s == 0 {
            x
        } else {
            round_shr64(x, s as u32, i.rnd_bit)
        };
        return fit64(q, dp, OTHER);
    }
    finish(x as i128, f, dp, OTHER)
}

/// A rounded raw integer `q` into the word of `dp`, counted in `class`.
#[inline(always)]
fn fit(q: i128, dp: Datapath, class: usize) -> Fx {
    let i = dp.info();
    if !i.u64word {
        // Every word but the unsigned 64-bit one lies within `i64`.
        return match i64::try_from(q) {
            Ok(q) => fit64(q, dp, class),
            Err(_) => overflow(q, dp),
        };
    }
    fit_u64word(q, dp)
}

/// [`fit`] into an unsigned 64-bit word.
#[cold]
#[inline(never)]
fn fit_u64word(q: i128, dp: Datapath) -> Fx {
    let i = dp.info();
    if q >= i.lo && q <= i.hi {
        counters::record(i.id, q);
        Fx { raw: q as i64, dp }
    } else {
        overflow(q, dp)
    }
}

/// [`fit`] for a result already in an `i64`, into a datapath whose word is held in an
/// `i64` (every format but unsigned 64-bit): the fast paths' exit. A result within the
/// range of earlier results is only counted; the rest goes to [`fit64_new`].
#[inline(always)]
fn fit64(q: i64, dp: Datapath, class: usize) -> Fx {
    let i = dp.info();
    debug_assert!(!i.u64word);
    if counters::count_seen(i.slot, q, class) {
        return Fx { raw: q, dp };
    }
    fit64_new(q, dp, class)
}

/// [`fit64`] for a result outside the range seen so far: the format's range check.
#[cold]
#[inline(never)]
fn fit64_new(q: i64, dp: Datapath, class: usize) -> Fx {
    let i = dp.info();
    if q >= i.lo64 && q <= i.hi64 {
        counters::record_fit(i.id, q, class);
        Fx { raw: q, dp }
    } else {
        overflow(q as i128, dp)
    }
}

/// `x · 2^-s` rounded to an integer, `1 ≤ s ≤ 63`, in a `fast` format whose `rnd_bit`
/// is given ([`round_shr`] in `i64`): `rnd` adds one when the first dropped bit is set
/// (the remainder is at least half an LSB).
#[inline(always)]
pub(super) fn round_shr64(x: i64, s: u32, rnd_bit: u64) -> i64 {
    if rnd_bit == 0 {
        return x >> s;
    }
    (x >> s) + ((x >> (s - 1)) & 1)
}

/// The low `bits` bits of `w`, sign- or zero-extended as the format says.
#[inline]
fn wrap_word(w: u64, dp: Datapath) -> i64 {
    let f = dp.info().format;
    let sh = 64 - f.bits as u32;
    if f.signed {
        ((w << sh) as i64) >> sh
    } else {
        ((w << sh) >> sh) as i64
    }
}

#[cold]
fn overflow(q: i128, dp: Datapath) -> Fx {
    let i = dp.info();
    let sat = i.format.overflow == Overflow::Sat;
    counters::record_overflow(i.id, q, sat);
    let raw = if sat {
        (if q < i.lo { i.lo } else { i.hi }) as i64
    } else {
        wrap_word(q as u64, dp)
    };
    Fx { raw, dp }
}

/// A value beyond ±2^126 LSBs (so outside every word): `low` holds its low bits.
#[cold]
fn overflow_big(low: u128, negative: bool, dp: Datapath) -> Fx {
    let i = dp.info();
    let sat = i.format.overflow == Overflow::Sat;
    let pre = if negative { i128::MIN } else { i128::MAX };
    counters::record_overflow(i.id, pre, sat);
    let raw = if sat {
        (if negative { i.lo } else { i.hi }) as i64
    } else {
        wrap_word(low as u64, dp)
    };
    Fx { raw, dp }
}

/// The largest value of `dp`, counted as a saturation in either overflow mode (the
/// answer of `1/0` and `1/sqrt(x ≤ 0)`).
#[cold]
fn saturate_max(dp: Datapath) -> Fx {
    let i = dp.info();
    counters::record_overflow(i.id, i128::MAX, true);
    Fx {
        raw: i.hi as i64,
        dp,
    }
}

/// A product of two unsigned 64-bit words at or above `2^127`, `p · 2^-f`, into `dp`.
#[cold]
fn finish_u128(p: u128, f: i32, dp: Datapath) -> Fx {
    let s = f - dp.info().frac;
    if s >= 3 {
        // Jamming one bit keeps the rounding exact (s − 1 ≥ 2) and makes p fit an i128.
        return finish(((p >> 1) | (p & 1)) as i128, f - 1, dp, MUL);
    }
    // At most 2 bits go: the result is at least 2^125 LSBs and overflows any word.
    let low = if s > 0 {
        let s = s as u32;
        let q = p >> s;
        let r = p & ((1u128 << s) - 1);
        let half = 1u128 << (s - 1);
        let up = match dp.info().format.round {
            Round::Trn => false,
            Round::Rnd => r >= half,
            Round::RndConv => r > half || (r == half && q & 1 == 1),
        };
        q + up as u128
    } else {
        let k = s.unsigned_abs();
        if k < 128 { p << k } else { 0 }
    };
    overflow_big(low, false, dp)
}

/// `xa · 2^-fa + xb · 2^-fb` into `dp`, whose fractional bits are `fa`.
#[inline(always)]
fn add_aligned(xa: i128, fa: i32, xb: i128, fb: i32, dp: Datapath) -> Fx {
    if fb == fa {
        return fit(xa + xb, dp, ADD);
    }
    if fb < fa {
        // b is coarser: scale it up to a's LSB, exactly.
        let d = (fa - fb).unsigned_abs().min(MAX_SHIFT);
        match shl_small(xb, d) {
            Some(b) => fit(xa + b, dp, ADD),
            None => {
                let b = if d < 128 { (xb as u128) << d } else { 0 };
                overflow_big((xa as u128).wrapping_add(b), xb < 0, dp)
            }
        }
    } else {
        // b is finer: keep at most 62 of its bits below a's LSB, the rest sticky.
        let d = (fb - fa) as u32;
        if d <= 62 {
            finish((xa << d) + xb, fb, dp, ADD)
        } else {
            let b = jam(xb, (d - 62).min(MAX_SHIFT));
            finish((xa << 62) + b, fa + 62, dp, ADD)
        }
    }
}

/// [`Real::shr`] for the shifts and formats its fast path leaves.
#[inline(never)]
fn shr_general(x: Fx, n: u32) -> Fx {
    let n = n.min(MAX_SHIFT) as i32;
    finish(x.raw(), x.dp.info().frac + n, x.dp, OTHER)
}

/// `a + xb · 2^-frac(b)`: [`add_aligned`] out of line, for the cases the fast path of
/// `+` and `-` leaves (two datapaths, unsigned 64-bit words, 64-bit overflow).
#[inline(never)]
fn add_general(a: Fx, xb: i128, b: Datapath) -> Fx {
    add_aligned(a.raw(), a.dp.info().frac, xb, b.info().frac, a.dp)
}

/// [`Fx::cmp_value`] across datapaths, or of unsigned 64-bit words.
#[inline(never)]
fn cmp_mixed(x: Fx, o: Fx) -> Ordering {
    let (a, b) = (x.dp.info(), o.dp.info());
    if a.frac == b.frac && !(a.u64word | b.u64word) {
        return x.raw.cmp(&o.raw);
    }
    let (fa, fb) = (a.frac, b.frac);
    let (xa, xb) = (x.raw(), o.raw());
    match fa.cmp(&fb) {
        Ordering::Equal => xa.cmp(&xb),
        Ordering::Less => cmp_scaled(xa, (fb - fa) as u32, xb),
        Ordering::Greater => cmp_scaled(xb, (fa - fb) as u32, xa).reverse(),
    }
}

/// Compares `x · 2^d` with `y` (`d ≥ 0`; `x`, `y` within ±2^64).
#[inline]
fn cmp_scaled(x: i128, d: u32, y: i128) -> Ordering {
    match shl_small(x, d) {
        Some(xs) => xs.cmp(&y),
        None if x > 0 => Ordering::Greater,
        None => Ordering::Less,
    }
}

impl Fx {
    /// The raw integer (the value is `raw · 2^-frac`).
    #[inline]
    pub fn raw(self) -> i128 {
        if self.dp.info().u64word {
            self.raw as u64 as i128
        } else {
            self.raw as i128
        }
    }

    /// The word as the RTL sees it: the low `bits` bits of `raw`.
    #[inline]
    pub fn to_bits(self) -> u64 {
        let sh = 64 - self.dp.info().format.bits as u32;
        ((self.raw as u64) << sh) >> sh
    }

    /// The value whose word is the low `bits` bits of `bits` (not counted: no result is
    /// formed, a register is loaded).
    #[inline]
    pub fn from_bits(bits: u64, dp: Datapath) -> Self {
        Fx {
            raw: wrap_word(bits, dp),
            dp,
        }
    }

    /// The word as held (sign-extended; an unsigned 64-bit word's bit pattern).
    #[inline(always)]
    pub(super) fn word(self) -> i64 {
        self.raw
    }

    /// The word `raw` of `dp`, already within its format (a batch's result, see
    /// [`super::batch`]): not counted, not checked.
    #[inline(always)]
    pub(super) fn from_word(raw: i64, dp: Datapath) -> Self {
        Fx { raw, dp }
    }

    /// The integer `raw` as a raw value of `dp`, overflowed as its format says.
    #[inline]
    pub fn from_raw(raw: i128, dp: Datapath) -> Self {
        fit(raw, dp, OTHER)
    }

    /// `x` into `dp`: the float's exact value, rounded and overflowed as `dp`'s format
    /// says; ±∞ saturate (in either overflow mode), NaN gives 0 and counts as invalid.
    #[inline(always)]
    pub fn from_f64(x: f64, dp: Datapath) -> Self {
        match fast_raw(x, dp) {
            Some(q) => fit64(q, dp, CONST),
            None => Self::from_f64_general(x, dp),
        }
    }

    #[inline(never)]
    fn from_f64_general(x: f64, dp: Datapath) -> Self {
        if x == 0.0 {
            // The units' most frequent constant: the same result and count as below.
            return fit(0, dp, CONST);
        }
        if x.is_nan() {
            counters::record_invalid(dp.info().id);
            return Fx { raw: 0, dp };
        }
        if x.is_infinite() {
            let i = dp.info();
            counters::record_overflow(i.id, if x > 0.0 { i128::MAX } else { i128::MIN }, true);
            let raw = (if x > 0.0 { i.hi } else { i.lo }) as i64;
            return Fx { raw, dp };
        }
        let (m, e) = f64_parts(x);
        finish(m, -e, dp, CONST)
    }

    /// This value in `dp`'s format (rounded and overflowed as that format says).
    #[inline]
    pub fn to(self, dp: Datapath) -> Self {
        finish(self.raw(), self.dp.info().frac, dp, OTHER)
    }

    /// The datapath the value belongs to.
    #[inline]
    pub fn datapath(self) -> Datapath {
        self.dp
    }

    /// Its format.
    #[inline]
    pub fn format(self) -> Format {
        self.dp.info().format
    }

    /// Exact comparison of the values, whatever the formats.
    #[inline(always)]
    pub fn cmp_value(self, o: Self) -> Ordering {
        // One datapath (the common case) compares its words, with no format read but one.
        if self.dp == o.dp && !self.dp.info().u64word {
            return self.raw.cmp(&o.raw);
        }
        cmp_mixed(self, o)
    }

    /// `1 / sqrt(self)` by the reciprocal-square-root unit, into its output format;
    /// `self ≤ 0` gives the largest value (a saturation).
    pub fn rsqrt(self) -> Self {
        counters::count_function_unit(counters::FU_SQRT);
        let i = self.dp.info();
        let dest = i.sqrt_out.unwrap_or(self.dp);
        let x = self.raw();
        if x <= 0 {
            return saturate_max(dest);
        }
        let (dm, e) = normalise_even(x as u64, i.frac);
        let r = i.rsqrt.eval(dm);
        match i64::try_from(r) {
            Ok(r) => finish64(r, 62 + e / 2, dest),
            Err(_) => finish(r as i128, 62 + e / 2, dest, OTHER),
        }
    }
}

/// A finite `x` as `m · 2^e` exactly (`m` the signed significand, subnormals included).
#[inline]
pub(super) fn f64_parts(x: f64) -> (i128, i32) {
    let b = x.to_bits();
    let e = ((b >> 52) & 0x7ff) as i32;
    let m = b & ((1u64 << 52) - 1);
    let (m, e) = if e == 0 {
        (m, -1074)
    } else {
        (m | 1u64 << 52, e - 1075)
    };
    (if x < 0.0 { -(m as i128) } else { m as i128 }, e)
}

/// `x · 2^-frac = d · 2^e` with `d = dm / 2^65 ∈ [1/4, 1)` and `e` even.
#[inline]
pub(super) fn normalise_even(x: u64, frac: i32) -> (u128, i32) {
    let lz = x.leading_zeros();
    let m = (x << lz) as u128;
    let e = 64 - lz as i32 - frac;
    if e.rem_euclid(2) == 0 {
        (m << 1, e)
    } else {
        (m, e + 1)
    }
}

/// The raw integer [`Fx::from_f64`] forms on its fast path (before the word's range
/// check, which [`fit64`] does), or `None` when `x` takes the general path.
#[inline(always)]
pub(super) fn fast_raw(x: f64, dp: Datapath) -> Option<i64> {
    let i = dp.info();
    if i.fast && x.is_finite() {
        let b = x.to_bits();
        let e = ((b >> 52) & 0x7ff) as i32;
        if e != 0 {
            // A normal float: `m · 2^(e − 1075)`, that is `m · 2^t` LSBs.
            let m = ((b & ((1u64 << 52) - 1)) | 1u64 << 52) as i64;
            let m = if x < 0.0 { -m } else { m };
            let t = e - 1075 + i.frac;
            if (0..=9).contains(&t) {
                return Some(m << t);
            }
            if (-63..0).contains(&t) {
                return Some(round_shr64(m, t.unsigned_abs(), i.rnd_bit));
            }
        } else if x == 0.0 {
            return Some(0);
        }
    }
    None
}

/// Values of a datapath (here, beside [`Fx`], so that the registry knows nothing of the
/// values it describes).
impl Datapath {
    /// `x` in this datapath's format (rounded and overflowed as the format says).
    #[inline]
    pub fn lit(self, x: f64) -> Fx {
        Fx::from_f64(x, self)
    }

    /// Zero.
    #[inline]
    pub fn zero(self) -> Fx {
        Fx::from_raw(0, self)
    }

    /// The largest value of the format.
    pub fn max(self) -> Fx {
        Fx::from_raw(self.info().hi, self)
    }

    /// The smallest value of the format.
    pub fn min(self) -> Fx {
        Fx::from_raw(self.info().lo, self)
    }
}

/// [`Real::lit_of`] when `c` holds no raw word of `dp` for constant `i`: the plain
/// conversion, after forming `c`'s raw words for `dp` if none are kept yet.
#[inline(never)]
fn lit_of_slow<const N: usize>(c: &Lits<N>, i: usize, dp: Datapath) -> Fx {
    if c.raw_in(dp).is_none() {
        c.fill(dp, |x| fast_raw(x, dp));
    }
    Fx::from_f64(c.get(i), dp)
}

impl Real for Fx {
    #[inline(always)]
    fn as_fx(self) -> Option<Fx> {
        Some(self)
    }

    #[inline(always)]
    fn from_fx(x: Fx) -> Option<Self> {
        Some(x)
    }

    #[inline(always)]
    fn lit(self, x: f64) -> Self {
        Fx::from_f64(x, self.dp)
    }

    /// The raw word kept in `c` for this datapath, counted as [`Real::lit`] counts it.
    #[inline(always)]
    fn lit_of<const N: usize>(self, c: &Lits<N>, i: usize) -> Self {
        if let Some(r) = c.raw_in(self.dp)
            && let Some(q) = r.raw[i]
        {
            return fit64(q, self.dp, CONST);
        }
        lit_of_slow(c, i, self.dp)
    }

    #[inline(always)]
    fn zero_like(self) -> Self {
        if self.dp.info().u64word {
            fit(0, self.dp, CONST)
        } else {
            fit64(0, self.dp, CONST)
        }
    }

    #[inline]
    fn cast(self, like: Self) -> Self {
        self.to(like.dp)
    }

    /// `raw · 2^-frac`, exact when `raw` has at most 53 significant bits, else nearest.
    #[inline]
    fn to_f64(self) -> f64 {
        let i = self.dp.info();
        // Both conversions round to nearest, as the `i128` one would (no library call).
        let r = if i.u64word {
            self.raw as u64 as f64
        } else {
            self.raw as f64
        };
        r * pow2(-i.frac)
    }

    #[inline(always)]
    fn shr(self, n: u32) -> Self {
        let i = self.dp.info();
        if i.fast && (1..=63).contains(&n) {
            return fit64(round_shr64(self.raw, n, i.rnd_bit), self.dp, OTHER);
        }
        shr_general(self, n)
    }

    #[inline]
    fn shl(self, n: u32) -> Self {
        let n = n.min(MAX_SHIFT) as i32;
        finish(self.raw(), self.dp.info().frac - n, self.dp, OTHER)
    }

    #[inline(always)]
    fn abs(self) -> Self {
        if !self.dp.info().u64word
            && let Some(q) = self.raw.checked_abs()
        {
            return fit64(q, self.dp, OTHER);
        }
        fit(self.raw().abs(), self.dp, OTHER)
    }

    /// By the reciprocal-square-root unit: `d · r`; `self ≤ 0` gives 0.
    fn sqrt(self) -> Self {
        let i = self.dp.info();
        counters::count_function_unit(counters::FU_SQRT);
        let dest = i.sqrt_out.unwrap_or(self.dp);
        let x = self.raw();
        if x <= 0 {
            return fit(0, dest, OTHER);
        }
        let (dm, e) = normalise_even(x as u64, i.frac);
        let s = i.rsqrt.eval_sqrt(dm);
        match i64::try_from(s) {
            Ok(s) => finish64(s, 62 - e / 2, dest),
            Err(_) => finish(s as i128, 62 - e / 2, dest, OTHER),
        }
    }

    /// By the reciprocal unit, into its output format; `1/0` gives the largest value (a
    /// saturation), the sign follows the operand.
    fn recip(self) -> Self {
        let i = self.dp.info();
        counters::count_function_unit(counters::FU_RECIP);
        let dest = i.recip_out.unwrap_or(self.dp);
        let x = self.raw();
        if x == 0 {
            return saturate_max(dest);
        }
        let mag = x.unsigned_abs() as u64;
        let lz = mag.leading_zeros();
        let y = i.recip.eval(mag << lz);
        // |x| = (m / 2^64) · 2^(64 − lz − frac), so 1/|x| = y · 2^-62 · 2^-(64 − lz − frac).
        let f = 62 + 64 - lz as i32 - i.frac;
        match i64::try_from(y) {
            Ok(y) => finish64(if x < 0 { -y } else { y }, f, dest),
            Err(_) => {
                let y = y as i128;
                finish(if x < 0 { -y } else { y }, f, dest, OTHER)
            }
        }
    }

    /// By the CORDIC unit of `self`'s datapath, into its output format. Both operands
    /// are scaled by one power of two so the larger has 60 bits (the smaller truncated).
    fn atan2(self, x: Self) -> Self {
        let i = self.dp.info();
        counters::count_function_unit(counters::FU_ATAN2);
        let dest = i.atan2_out.unwrap_or(self.dp);
        let (yr, yf) = (self.raw(), i.frac);
        let (xr, xf) = (x.raw(), x.dp.info().frac);
        if yr == 0 && xr == 0 {
            return fit(0, dest, OTHER);
        }
        let top = |r: i128, f: i32| 128 - r.unsigned_abs().leading_zeros() as i32 - f;
        let emax = match (yr != 0, xr != 0) {
            (true, true) => top(yr, yf).max(top(xr, xf)),
            (true, false) => top(yr, yf),
            _ => top(xr, xf),
        };
        let scale = |r: i128, f: i32| -> i64 {
            let k = 60 - emax - f;
            if r == 0 {
                0
            } else if k >= 0 {
                (r << k) as i64
            } else {
                (r >> (-k).min(127)) as i64
            }
        };
        let z = i.cordic.eval(scale(yr, yf), scale(xr, xf));
        finish64(z, 60, dest)
    }
}

impl PartialEq for Fx {
    #[inline(always)]
    fn eq(&self, o: &Self) -> bool {
        self.cmp_value(*o) == Ordering::Equal
    }
}

impl PartialOrd for Fx {
    #[inline(always)]
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp_value(*o))
    }
}

impl Add for Fx {
    type Output = Fx;
    #[inline(always)]
    fn add(self, o: Fx) -> Fx {
        // One datapath is the common case: its words add with one format read.
        if self.dp == o.dp
            && !self.dp.info().u64word
            && let Some(q) = self.raw.checked_add(o.raw)
        {
            return fit64(q, self.dp, ADD);
        }
        add_general(self, o.raw(), o.dp)
    }
}

impl Sub for Fx {
    type Output = Fx;
    #[inline(always)]
    fn sub(self, o: Fx) -> Fx {
        if self.dp == o.dp
            && !self.dp.info().u64word
            && let Some(q) = self.raw.checked_sub(o.raw)
        {
            return fit64(q, self.dp, ADD);
        }
        add_general(self, -o.raw(), o.dp)
    }
}

impl Mul for Fx {
    type Output = Fx;
    #[inline(always)]
    fn mul(self, o: Fx) -> Fx {
        let (a, b) = (self.dp.info(), o.dp.info());
        // The product has `a.frac + b.frac` fractional bits and goes into `a`'s format:
        // `b.frac` bits are rounded off. The fast path needs `a` to be `fast` and `trn`
        // (every default format: nothing to add) and `b` a `mul_shift`: one AND.
        let s = a.trn_mask & b.mul_shift;
        if s != 0 {
            let p = self.raw as i128 * o.raw as i128;
            // `p · 2^-s` (`s < 64`: one double-word shift), its low 64 bits (`q`), the
            // bits above them (`top`).
            let sh = p >> (s & 63);
            let (q, top) = (sh as i64, (sh >> 64) as i64);
            if top == q >> 63 {
                return fit64(q, self.dp, MUL);
            }
            return overflow(sh, self.dp);
        }
        mul_rnd(self, o)
    }
}

/// `a · b` for the cases the `trn` fast path of `*` leaves: a `fast` format rounding by
/// `rnd` in `i64`, the rest by [`mul_general`].
#[inline(never)]
fn mul_rnd(x: Fx, y: Fx) -> Fx {
    let (a, b) = (x.dp.info(), y.dp.info());
    let s = if a.fast { b.mul_shift } else { 0 };
    if s != 0 {
        let p = x.raw as i128 * y.raw as i128;
        let sh = p >> s;
        let (q, top) = (sh as i64, (sh >> 64) as i64);
        // The rounding bit: the first one dropped, added when the format rounds.
        let up = ((p as u64) >> (s - 1)) & a.rnd_bit;
        if top == q >> 63
            && let Some(q) = q.checked_add(up as i64)
        {
            return fit64(q, x.dp, MUL);
        }
        return overflow(sh + up as i128, x.dp);
    }
    mul_general(x, y)
}

/// `a · b` for the cases the fast path of `*` leaves (unsigned 64-bit words, products
/// with no or more than 63 bits to round off, `rnd_conv`).
#[inline(never)]
fn mul_general(x: Fx, y: Fx) -> Fx {
    let (a, b) = (x.dp.info(), y.dp.info());
    let f = a.frac + b.frac;
    if !(a.u64word || b.u64word) {
        return finish(x.raw as i128 * y.raw as i128, f, x.dp, MUL);
    }
    let p = x.raw().unsigned_abs() * y.raw().unsigned_abs();
    let negative = (x.raw() < 0) != (y.raw() < 0);
    if p <= i128::MAX as u128 {
        let p = p as i128;
        finish(if negative { -p } else { p }, f, x.dp, MUL)
    } else {
        // Only two unsigned 64-bit words multiply to 2^127 or more: p is positive.
        finish_u128(p, f, x.dp)
    }
}

impl Neg for Fx {
    type Output = Fx;
    #[inline(always)]
    fn neg(self) -> Fx {
        if !self.dp.info().u64word
            && let Some(q) = self.raw.checked_neg()
        {
            return fit64(q, self.dp, OTHER);
        }
        fit(-self.raw(), self.dp, OTHER)
    }
}

super::derived_ops!(Fx);

impl fmt::Debug for Fx {
    /// `1.25@coefficients`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}@{}", self.to_f64(), self.dp.name())
    }
}

impl fmt::Display for Fx {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.to_f64())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arith::stats;

    fn dp(name: &str, f: Format) -> Datapath {
        Datapath::with_format(name, f).unwrap()
    }

    fn s84(round: Round, overflow: Overflow) -> Datapath {
        dp(
            "fx_test_s8.4",
            Format::signed(8, 4)
                .with_round(round)
                .with_overflow(overflow),
        )
    }

    /// The worked examples of `docs/fixed-point.md`, one mode at a time.
    #[test]
    fn worked_examples() {
        use Overflow::*;
        use Round::*;
        let v = |x: Fx| x.to_f64();
        // Add 2.5 + 6.0 = 8.5 (raw 136) does not fit s8.4.
        let (w, s) = (s84(Trn, Wrap), s84(Trn, Sat));
        assert_eq!(v(w.lit(2.5) + w.lit(6.0)), -7.5);
        assert_eq!(v(s.lit(2.5) + s.lit(6.0)), 7.9375);
        // Products 0.375 · 0.75 (raw 72 at 8 fractional bits = 4.5 LSB), its negative,
        // and 0.6875 · 0.5 (5.5 LSB).
        for (round, p, n, q) in [(Trn, 4, -5, 5), (Rnd, 5, -4, 6), (RndConv, 4, -4, 6)] {
            let d = s84(round, Wrap);
            assert_eq!((d.lit(0.375) * d.lit(0.75)).raw(), p, "{round:?}");
            assert_eq!((d.lit(-0.375) * d.lit(0.75)).raw(), n, "{round:?}");
            assert_eq!((d.lit(0.6875) * d.lit(0.5)).raw(), q, "{round:?}");
        }
        // Shift right: −11 / 4 = −2.75 → −3 in every mode; shift left overflows.
        for round in [Trn, Rnd, RndConv] {
            assert_eq!(s84(round, Wrap).lit(-0.6875).shr(2).raw(), -3);
        }
        assert_eq!(v(w.lit(1.5).shl(3)), -4.0);
        assert_eq!(v(s.lit(1.5).shl(3)), 7.9375);
        // Conversion s8.4 → s6.2 of 2.6875 (10.75 LSB) and of 7.9375 (31.75 LSB).
        for (round, a, b) in [(Trn, 10, 31), (Rnd, 11, -32), (RndConv, 11, -32)] {
            let to = dp("fx_test_s6.2", Format::signed(6, 2).with_round(round));
            assert_eq!(w.lit(2.6875).to(to).raw(), a, "{round:?}");
            assert_eq!(w.max().to(to).raw(), b, "{round:?}");
        }
        let to = dp(
            "fx_test_s6.2",
            Format::signed(6, 2)
                .with_round(Rnd)
                .with_overflow(Overflow::Sat),
        );
        assert_eq!(w.max().to(to).raw(), 31);
        // From f64: 0.1 is 1.6 LSB.
        assert_eq!(s84(Trn, Wrap).lit(0.1).raw(), 1);
        assert_eq!(s84(Rnd, Wrap).lit(0.1).raw(), 2);
        assert_eq!(s84(RndConv, Wrap).lit(0.1).raw(), 2);
        // Across formats: 1.0 (s8.4) + 53 · 2^-10 (s16.10) = 16.828 LSB of s8.4.
        let fine = dp("fx_test_s16.10", Format::signed(16, 10));
        assert_eq!((w.lit(1.0) + Fx::from_raw(53, fine)).raw(), 16);
        assert_eq!((s84(Rnd, Wrap).lit(1.0) + Fx::from_raw(53, fine)).raw(), 17);
        assert_eq!(Fx::from_raw(1, w), Fx::from_raw(64, fine));
        assert!(Fx::from_raw(1, w) < Fx::from_raw(65, fine));
        // Unsigned underflow: 1 − 2 in u8.4.
        let uw = dp("fx_test_u8.4", Format::unsigned(8, 4));
        let us = dp(
            "fx_test_u8.4",
            Format::unsigned(8, 4).with_overflow(Overflow::Sat),
        );
        assert_eq!(v(uw.lit(1.0) - uw.lit(2.0)), 15.0);
        assert_eq!(v(us.lit(1.0) - us.lit(2.0)), 0.0);
    }

    /// The reciprocal example of `docs/fixed-point.md`.
    #[test]
    fn recip_worked_example() {
        let units = FunctionUnits {
            recip: RecipUnit {
                table_bits: 4,
                iterations: 1,
                out: None,
            },
            ..FunctionUnits::default()
        };
        let d = Datapath::new("fx_test_recip_ex", Format::signed(16, 12), &units).unwrap();
        let k = units.recip.build();
        assert_eq!(k.table()[8] >> (62 - 8), 334);
        let y = k.eval(0xC000_0000_0000_0000) as f64 * 2f64.powi(-62);
        assert!((y - 1.3046875 * (2.0 - 0.75 * 1.3046875)).abs() < 1e-15);
        assert_eq!(d.lit(0.75).recip().raw(), 5458);
    }

    #[test]
    fn fx_is_two_words() {
        assert_eq!(std::mem::size_of::<Fx>(), 16);
    }

    #[test]
    fn jamming_changes_no_rounding() {
        let mut state = 0x1234_5678_9abc_def0u64;
        let mut next = || {
            state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^ (z >> 31)
        };
        for _ in 0..20_000 {
            let x = (((next() as u128) << 64 | next() as u128) as i128) >> (next() % 100 + 2);
            let s = (next() % 120 + 3) as u32;
            let k = (next() % (s as u64 - 1)) as u32;
            for mode in [Round::Trn, Round::Rnd, Round::RndConv] {
                assert_eq!(
                    round_shr(jam(x, k), s - k, mode),
                    round_shr(x, s, mode),
                    "{x} {s} {k}"
                );
            }
        }
    }

    #[test]
    fn round_shr_matches_euclidean_division() {
        for x in -300i128..300 {
            for s in 1..6u32 {
                let d = 1i128 << s;
                let (q, r) = (x.div_euclid(d), x.rem_euclid(d));
                assert_eq!(round_shr(x, s, Round::Trn), q);
                assert_eq!(round_shr(x, s, Round::Rnd), q + (2 * r >= d) as i128);
                let conv = q + (2 * r > d || (2 * r == d && q % 2 != 0)) as i128;
                assert_eq!(round_shr(x, s, Round::RndConv), conv);
            }
        }
    }

    #[test]
    fn extreme_shifts_and_products_are_defined() {
        let u = dp("fx_test_u64.0", Format::unsigned(64, 0));
        let us = dp(
            "fx_test_u64.0",
            Format::unsigned(64, 0).with_overflow(Overflow::Sat),
        );
        let m = Fx::from_raw(u64::MAX as i128, u);
        assert_eq!((m * m).to_bits(), 1); // (2^64 − 1)² mod 2^64
        assert_eq!(
            (Fx::from_raw(u64::MAX as i128, us) * m).raw(),
            u64::MAX as i128
        );
        // u64.64 · u64.0: (2^64−1)²·2^-64 truncated is 2^64 − 2 (fits).
        let uf = dp("fx_test_u64.64", Format::unsigned(64, 64));
        let p = Fx::from_raw(u64::MAX as i128, u) * Fx::from_raw(u64::MAX as i128, uf);
        assert_eq!(p.raw(), u64::MAX as i128 - 1);
        let s = dp("fx_test_s32.16", Format::signed(32, 16));
        let one = s.lit(1.0);
        assert_eq!(one.shr(200).raw(), 0);
        assert_eq!((-one).shr(200).raw(), -1);
        assert_eq!(one.shl(1000).raw(), 0); // wraps: all bits shifted out
        let ss = dp(
            "fx_test_s32.16",
            Format::signed(32, 16).with_overflow(Overflow::Sat),
        );
        assert_eq!(ss.lit(-1.0).shl(1000), ss.min());
        assert_eq!(ss.lit(1e300), ss.max());
        assert_eq!(ss.lit(f64::NEG_INFINITY), ss.min());
        assert_eq!(s.lit(f64::NAN).raw(), 0);
        assert_eq!(s.lit(5e-324).raw(), 0);
        assert_eq!(s.lit(-5e-324).raw(), -1);
        // Coarse + very fine: the fine bits only decide the rounding.
        let tiny = dp("fx_test_s64.127", Format::signed(64, 127));
        let r = dp(
            "fx_test_s16.-8",
            Format::signed(16, -8).with_round(Round::Rnd),
        );
        let half = Fx::from_raw(128, r).shr(8); // 0.5 LSB of r… rounds up to 1 LSB = 256
        assert_eq!(half.raw(), 1);
        assert_eq!((Fx::from_raw(3, r) + Fx::from_raw(1, tiny)).raw(), 3);
        assert_eq!((Fx::from_raw(3, r) - Fx::from_raw(1, tiny)).raw(), 3);
        assert!(Fx::from_raw(1, tiny) > r.zero());
        assert!(Fx::from_raw(-1, tiny) < r.zero());
    }

    #[test]
    fn function_units_basic_values() {
        let d = dp("fx_test_fu", Format::signed(32, 20));
        let near = |a: Fx, b: f64| (a.to_f64() - b).abs() < 4e-6;
        assert!(near(d.lit(4.0).recip(), 0.25));
        assert!(near(d.lit(-0.3).recip(), -1.0 / 0.3));
        assert!(near(d.lit(2.0).sqrt(), 2f64.sqrt()));
        assert!(near(d.lit(0.015625).rsqrt(), 8.0));
        assert!(near(d.lit(0.5).rsqrt(), 2f64.sqrt()));
        assert!(near(
            d.lit(1.0).atan2(d.lit(-1.0)),
            0.75 * std::f64::consts::PI
        ));
        assert!(near(
            d.lit(-1.0).atan2(d.lit(0.0)),
            -std::f64::consts::FRAC_PI_2
        ));
        assert!(near(d.lit(3.0) / d.lit(4.0), 0.75));
        assert_eq!(d.zero().recip(), d.max());
        assert_eq!(d.lit(-1.0).sqrt(), d.zero());
        assert_eq!(d.zero().atan2(d.zero()), d.zero());
    }

    #[test]
    fn counters_see_ranges_overflows_and_invalid_inputs() {
        stats::reset();
        let w = dp("fx_test_stats_w", Format::signed(8, 4));
        let s = dp(
            "fx_test_stats_s",
            Format::signed(8, 4).with_overflow(Overflow::Sat),
        );
        let _ = w.lit(2.5) + w.lit(6.0);
        let _ = s.lit(-7.0) - s.lit(3.0);
        let _ = s.lit(f64::NAN);
        let st = stats::take();
        let cw = st.get("fx_test_stats_w").unwrap();
        assert_eq!((cw.ops, cw.wraps, cw.saturations), (3, 1, 0));
        assert_eq!((cw.min, cw.max), (2.5, 8.5));
        assert_eq!(cw.proposed_int_bits(true), Some(5));
        let cs = st.get("fx_test_stats_s").unwrap();
        assert_eq!((cs.ops, cs.wraps, cs.saturations, cs.invalid), (4, 0, 1, 1));
        assert_eq!((cs.min, cs.max), (-10.0, 3.0));
        assert!(stats::take().datapaths.is_empty());
    }
}
