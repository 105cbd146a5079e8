//! Batched fixed point: one datapath's operations on plain words, counted once per call.
//!
//! [`Fx`] checks its format and updates its datapath's counters in a thread-local table
//! at every operation: right for code that mixes datapaths, but most of the hardware
//! model's time in a unit that runs one datapath's formula (a field evaluation, a field
//! bound). [`Word`] runs the same generic code (every unit is written once, against
//! [`Real`]) on raw `i64` words of one datapath, reading its format from one [`Batch`]
//! that the call owns; the batch sums the op counts by class and keeps the extremes, and
//! [`Batch::commit`] records them into the datapath's counter in one step
//! ([`stats::record_fits`]). Inlined, the format is loop-invariant and the counts and
//! extremes live in registers.
//!
//! Every operation gives the raw word [`Fx`] gives and counts it in the same class, as
//! long as every result fits the format and takes `Fx`'s fast path. Anything else — a
//! result out of the format's range (an overflow), a shift or rounding the fast path
//! leaves, a constant that takes the general conversion, a function unit with its own
//! output datapath — marks the batch spoiled: the caller drops its results, records
//! nothing and runs the same code on [`Fx`], which records the overflow as it always does.
//! So the statistics and the bits cannot tell a batched call from an unbatched one.

use super::datapath::Datapath;
use super::fixed::{Fx, fast_raw, normalise_even, round_shr64};
use super::stats::{self, ADD, CLASSES, CONST, MUL, OTHER};
use super::{Lits, Real};
use std::cell::Cell;
use std::cmp::Ordering;
use std::fmt;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// One call's view of a datapath: its format, read once, and the counts and extremes of
/// the results formed so far.
pub struct Batch {
    dp: Datapath,
    info: &'static super::datapath::Info,
    frac: i32,
    lo: i64,
    hi: i64,
    /// 1 when the format rounds to nearest (`rnd`), 0 for `trn`.
    rnd: u64,
    ops: [Cell<u64>; CLASSES],
    /// The extremes as one unsigned range check, `seen_lo + [0, seen_len)` (empty while
    /// `seen_len` is 0): a result inside changes nothing but its count.
    seen_lo: Cell<i64>,
    seen_len: Cell<u64>,
    /// The extremes of this thread's results so far, this batch's included.
    min: Cell<i64>,
    max: Cell<i64>,
    /// A result left `Fx`'s fast path (see the module doc).
    spoiled: Cell<bool>,
}

impl Batch {
    /// A batch of `x`'s datapath, when its every operation has a word fast path: a word
    /// held in an `i64` rounding by `trn` or `rnd`, 1..=63 fractional bits, and function
    /// units whose results stay in the datapath.
    #[inline]
    pub fn of(x: Fx) -> Option<Batch> {
        let dp = x.datapath();
        let i = dp.info();
        let simple = i.fast
            && !i.u64word
            && i.mul_shift != 0
            && i.recip_out.is_none()
            && i.sqrt_out.is_none()
            && i.atan2_out.is_none();
        if !simple {
            return None;
        }
        // Start from the thread's extremes: most results then lie within them.
        let (min, max) = stats::fit_range(i.id);
        let b = Batch {
            dp,
            info: i,
            frac: i.frac,
            lo: i.lo64,
            hi: i.hi64,
            rnd: i.rnd_bit,
            ops: Default::default(),
            seen_lo: Cell::new(0),
            seen_len: Cell::new(0),
            min: Cell::new(min),
            max: Cell::new(max),
            spoiled: Cell::new(false),
        };
        b.reseen();
        Some(b)
    }

    /// `seen_lo`/`seen_len` from `min`/`max` (empty also when they span all 2^64 words,
    /// which only costs speed).
    #[inline]
    fn reseen(&self) {
        let (min, max) = (self.min.get(), self.max.get());
        if min <= max {
            self.seen_lo.set(min);
            self.seen_len
                .set((max.wrapping_sub(min) as u64).wrapping_add(1));
        }
    }

    /// A result outside the extremes so far: they widen.
    #[cold]
    #[inline(never)]
    fn widen(&self, q: i64) {
        self.min.set(self.min.get().min(q));
        self.max.set(self.max.get().max(q));
        self.reseen();
    }

    /// `x` as a word: a register read, not counted. A value of another datapath (or
    /// none: `x` was not fixed point) spoils the batch (the call then runs unbatched).
    #[inline(always)]
    pub fn word_of(&self, x: Option<Fx>) -> Word<'_> {
        match x {
            Some(x) if x.datapath() == self.dp => Word {
                raw: x.raw() as i64,
                b: self,
            },
            _ => self.spoil(),
        }
    }

    /// A word's value as [`Fx`] (not counted: the result was counted when formed).
    #[inline(always)]
    pub fn fx(&self, w: Word<'_>) -> Fx {
        Fx::from_bits(w.raw as u64, self.dp)
    }

    /// Records the batch's counts and extremes into the datapath's counter, or nothing
    /// and `false` when a result left the fast path (the caller then runs the call again
    /// on [`Fx`]).
    #[inline]
    pub fn commit(self) -> bool {
        let (min, max) = (self.min.get(), self.max.get());
        if self.spoiled.get() || (min <= max && (min < self.lo || max > self.hi)) {
            return false;
        }
        let ops = self.ops.each_ref().map(Cell::get);
        if ops.iter().any(|&n| n != 0) {
            stats::record_fits(self.info.id, ops, min, max);
        }
        true
    }

    /// A result `q` of class `class`: counted and its extremes kept (its range is checked
    /// once, in [`Batch::commit`]).
    #[inline(always)]
    fn fit(&self, q: i64, class: usize) -> Word<'_> {
        let c = &self.ops[class];
        c.set(c.get() + 1);
        if q.wrapping_sub(self.seen_lo.get()) as u64 >= self.seen_len.get() {
            self.widen(q);
        }
        Word { raw: q, b: self }
    }

    /// A result that left the fast path: the batch is dropped.
    #[cold]
    #[inline(never)]
    fn spoil(&self) -> Word<'_> {
        self.spoiled.set(true);
        Word { raw: 0, b: self }
    }

    /// [`Fx`]'s exit for a function unit's `i64` result `x` at `f` fractional bits.
    #[inline(always)]
    fn finish64(&self, x: i64, f: i32) -> Word<'_> {
        let s = f - self.frac;
        match s {
            0 => self.fit(x, OTHER),
            1..=63 => self.fit(round_shr64(x, s as u32, self.rnd), OTHER),
            _ => self.spoil(),
        }
    }

    /// A constant `x` as [`Fx::from_f64`] forms it.
    #[inline(always)]
    fn constant(&self, x: f64) -> Word<'_> {
        match fast_raw(x, self.dp) {
            Some(q) => self.fit(q, CONST),
            None => self.constant_general(x),
        }
    }

    /// [`Batch::constant`] of a finite `x` whose exponent the fast path leaves: far below
    /// the LSB (a sine of π) or far above the word (an overflow, so the batch is spoiled).
    #[inline(never)]
    fn constant_general(&self, x: f64) -> Word<'_> {
        if !x.is_finite() {
            return self.spoil();
        }
        let b = x.to_bits();
        let e = ((b >> 52) & 0x7ff) as i32;
        let m = b & ((1u64 << 52) - 1);
        let (m, e) = if e == 0 {
            (m, -1074)
        } else {
            (m | 1u64 << 52, e - 1075)
        };
        let m = if x < 0.0 { -(m as i128) } else { m as i128 };
        // The value is `m · 2^t` LSBs.
        let t = e + self.frac;
        if t >= 0 {
            return match i64::try_from(m << t.min(63)) {
                Ok(q) if t < 63 => self.fit(q, CONST),
                _ => self.spoil(),
            };
        }
        // Beyond 120 bits to drop, `|m| < 2^53` rounds as it does at 120 (to 0 or -1).
        let s = t.unsigned_abs().min(120);
        let q = (m >> s) + ((m >> (s - 1)) & self.rnd as i128);
        self.fit(q as i64, CONST)
    }
}

/// A raw word of a [`Batch`]'s datapath: the [`Real`] the batched code runs on.
#[derive(Clone, Copy)]
pub struct Word<'b> {
    raw: i64,
    b: &'b Batch,
}

impl<'b> Word<'b> {
    #[inline(always)]
    fn with(self, o: Word<'_>, f: impl FnOnce(i64, i64) -> Option<i64>, class: usize) -> Self {
        match f(self.raw, o.raw) {
            Some(q) => self.b.fit(q, class),
            None => self.b.spoil(),
        }
    }
}

impl Real for Word<'_> {
    #[inline(always)]
    fn lit(self, x: f64) -> Self {
        self.b.constant(x)
    }

    #[inline(always)]
    fn lit_of<const N: usize>(self, c: &Lits<N>, i: usize) -> Self {
        if let Some(r) = c.raw_in(self.b.dp)
            && let Some(q) = r.raw[i]
        {
            return self.b.fit(q, CONST);
        }
        lit_of_slow(self.b, c, i)
    }

    #[inline(always)]
    fn zero_like(self) -> Self {
        self.b.fit(0, CONST)
    }

    #[inline(always)]
    fn cast(self, _like: Self) -> Self {
        // Into its own datapath: `Fx::to` rounds nothing off and counts the result.
        self.b.fit(self.raw, OTHER)
    }

    #[inline]
    fn to_f64(self) -> f64 {
        self.raw as f64 * super::format::pow2(-self.b.frac)
    }

    #[inline(always)]
    fn shr(self, n: u32) -> Self {
        match n {
            0 => self.b.fit(self.raw, OTHER),
            1..=63 => self.b.fit(round_shr64(self.raw, n, self.b.rnd), OTHER),
            _ => self.b.spoil(),
        }
    }

    #[inline(always)]
    fn shl(self, n: u32) -> Self {
        if n > 62 {
            return self.b.spoil();
        }
        let q = (self.raw as i128) << n;
        match i64::try_from(q) {
            Ok(q) => self.b.fit(q, OTHER),
            Err(_) => self.b.spoil(),
        }
    }

    #[inline(always)]
    fn abs(self) -> Self {
        match self.raw.checked_abs() {
            Some(q) => self.b.fit(q, OTHER),
            None => self.b.spoil(),
        }
    }

    #[inline(always)]
    fn sqrt(self) -> Self {
        let b = self.b;
        if self.raw <= 0 {
            return b.fit(0, OTHER);
        }
        let (dm, e) = normalise_even(self.raw as u64, b.frac);
        match i64::try_from(b.info.rsqrt.eval_sqrt(dm)) {
            Ok(s) => b.finish64(s, 62 - e / 2),
            Err(_) => b.spoil(),
        }
    }

    #[inline(always)]
    fn recip(self) -> Self {
        let b = self.b;
        let x = self.raw;
        if x == 0 {
            // `1/0` saturates: an overflow, recorded by the unbatched run.
            return b.spoil();
        }
        let mag = x.unsigned_abs();
        let lz = mag.leading_zeros();
        let f = 62 + 64 - lz as i32 - b.frac;
        match i64::try_from(b.info.recip.eval(mag << lz)) {
            Ok(y) => b.finish64(if x < 0 { -y } else { y }, f),
            Err(_) => b.spoil(),
        }
    }

    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        let b = self.b;
        let (yr, xr) = (self.raw, x.raw);
        if yr == 0 && xr == 0 {
            return b.fit(0, OTHER);
        }
        // As `Fx::atan2` with both operands at `frac` fractional bits: scaled by one power
        // of two so the larger has 60 bits.
        let top = |r: i64| 64 - r.unsigned_abs().leading_zeros() as i32 - b.frac;
        let emax = match (yr != 0, xr != 0) {
            (true, true) => top(yr).max(top(xr)),
            (true, false) => top(yr),
            _ => top(xr),
        };
        let k = 60 - emax - b.frac;
        let scale = |r: i64| -> i64 {
            if r == 0 {
                0
            } else if k >= 0 {
                ((r as i128) << k) as i64
            } else {
                ((r as i128) >> (-k).min(127)) as i64
            }
        };
        b.finish64(b.info.cordic.eval(scale(yr), scale(xr)), 60)
    }
}

/// [`Real::lit_of`] when `c` keeps no raw word of the batch's datapath for constant `i`.
#[inline(never)]
fn lit_of_slow<'b, const N: usize>(b: &'b Batch, c: &Lits<N>, i: usize) -> Word<'b> {
    if c.raw_in(b.dp).is_none() {
        c.fill(b.dp, |x| fast_raw(x, b.dp));
    }
    b.constant(c.get(i))
}

impl PartialEq for Word<'_> {
    #[inline(always)]
    fn eq(&self, o: &Self) -> bool {
        self.raw == o.raw
    }
}

impl PartialOrd for Word<'_> {
    #[inline(always)]
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.raw.cmp(&o.raw))
    }
}

impl Add for Word<'_> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        self.with(o, i64::checked_add, ADD)
    }
}

impl Sub for Word<'_> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        self.with(o, i64::checked_sub, ADD)
    }
}

impl Mul for Word<'_> {
    type Output = Self;
    /// `Fx`'s fast products: `p · 2^-frac`, truncated or rounded to nearest.
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        // `s` is 1..=63 (see `Batch::of`): one double-word shift.
        let (s, rnd) = (self.b.frac as u32 & 63, self.b.rnd);
        self.with(
            o,
            |a, b| {
                let p = a as i128 * b as i128;
                let sh = p >> s;
                let (q, top) = (sh as i64, (sh >> 64) as i64);
                if top != q >> 63 {
                    return None;
                }
                if rnd == 0 {
                    return Some(q);
                }
                q.checked_add((((p as u64) >> (s - 1)) & 1) as i64)
            },
            MUL,
        )
    }
}

impl Div for Word<'_> {
    type Output = Self;
    /// `self · recip(o)`, as [`Fx`] divides.
    #[inline(always)]
    #[allow(clippy::suspicious_arithmetic_impl)] // division is a multiply by design
    fn div(self, o: Self) -> Self {
        self * o.recip()
    }
}

impl Neg for Word<'_> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        match self.raw.checked_neg() {
            Some(q) => self.b.fit(q, OTHER),
            None => self.b.spoil(),
        }
    }
}

impl AddAssign for Word<'_> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}

impl SubAssign for Word<'_> {
    #[inline(always)]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}

impl MulAssign for Word<'_> {
    #[inline(always)]
    fn mul_assign(&mut self, o: Self) {
        *self = *self * o;
    }
}

impl fmt::Debug for Word<'_> {
    /// `1.25@field`, as [`Fx`] prints.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}@{}", self.to_f64(), self.b.dp.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arith::format::{Format, Overflow, Round};

    /// Every operation a unit uses, in one formula (constants from a [`Lits`] and inline).
    fn formula<R: Real>(x: [R; 4], c: &Lits<2>) -> R {
        let [a, b, d, e] = x;
        let z = a.zero_like();
        let s = a * b + z + (d - e).abs() - b.shr(3) + e.shl(2);
        let q = (a * a + b * b).sqrt() + ((d.abs() + a.lit(0.25)).recip() * a.lit_of(c, 1)).max(z);
        let g = a.atan2(b) + d.atan() - (-e).min(a.lit(0.125)) + (s / q.max(a.lit(0.5)));
        let h = if g > s { g.cast(a) } else { s - a.lit(1e-30) };
        h * a.lit_of(c, 0) + a.lit(3.0).sq()
    }

    /// A stream of words of up to `bits` bits, as many short as long.
    fn stream(seed: u64) -> impl FnMut(u32) -> i64 {
        let mut s = seed;
        move |bits| {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let sh = ((s >> 58) as u32 % bits.max(2)).max(1);
            ((s >> 3) as i64) >> (61 - sh.min(61))
        }
    }

    #[test]
    fn batched_words_give_fx_bits_and_counts() {
        let formats = [
            ("batch_test_64_32", Format::signed(64, 32)),
            (
                "batch_test_48_40_rnd",
                Format::signed(48, 40).with_round(Round::Rnd),
            ),
            (
                "batch_test_24_12_wrap",
                Format::signed(24, 12).with_overflow(Overflow::Wrap),
            ),
            (
                "batch_test_40_20_rnd_wrap",
                Format::signed(40, 20)
                    .with_round(Round::Rnd)
                    .with_overflow(Overflow::Wrap),
            ),
        ];
        let c = Lits::new([0.7071067811865476, -3.0e-12]);
        for (name, f) in formats {
            let dp = Datapath::with_format(name, f).unwrap();
            let mut next = stream(f.bits as u64);
            let (mut batched, mut unbatched) = (0, 0);
            for _ in 0..3000 {
                // Values below 8 in magnitude: most formulas fit, a few overflow.
                let bits = (f.frac as u32 + 3).min(f.bits as u32 - 1);
                let x = [0; 4].map(|_| Fx::from_raw((next(bits)) as i128, dp));
                stats::reset();
                let want = formula(x, &c);
                let want_stats = stats::take();
                let b = Batch::of(x[0]).expect("a fast format batches");
                let got = b.fx(formula(x.map(|v| b.word_of(Some(v))), &c));
                if b.commit() {
                    batched += 1;
                    assert_eq!(got.raw(), want.raw(), "{name}: {x:?}");
                    assert_eq!(stats::take(), want_stats, "{name}: {x:?}");
                } else {
                    unbatched += 1;
                    // Nothing was recorded: the caller runs the call unbatched.
                    assert_eq!(stats::take(), stats::DatapathStats::default(), "{name}");
                }
            }
            assert!(batched > 1000, "{name}: {batched} batched, {unbatched} not");
        }
    }

    #[test]
    fn formats_without_a_word_fast_path_do_not_batch() {
        let conv = Datapath::with_format(
            "batch_test_conv",
            Format::signed(32, 16).with_round(Round::RndConv),
        )
        .unwrap();
        assert!(Batch::of(conv.lit(1.0)).is_none());
        let wide = Datapath::with_format("batch_test_u64", Format::unsigned(64, 32)).unwrap();
        assert!(Batch::of(wide.lit(1.0)).is_none());
        // A value of another datapath spoils a batch.
        let a = Datapath::with_format("batch_test_a", Format::signed(32, 16)).unwrap();
        let b = Batch::of(a.lit(1.0)).unwrap();
        let _ = b.word_of(Some(conv.lit(1.0)));
        assert!(!b.commit());
    }
}
