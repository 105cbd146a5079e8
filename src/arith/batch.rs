//! Batched fixed point: one datapath's operations on plain words, counted once per call.
//!
//! [`Fx`] checks its format and updates its datapath's counters in a thread-local table
//! at every operation: right for code that mixes datapaths, but most of the hardware
//! model's time in a unit that runs one datapath's formula (a field evaluation, a field
//! bound, a ray's root). [`Word`] runs the same generic code (every unit is written once,
//! against [`Real`]) on raw `i64` words of one datapath. While a [`Batch`] is open, this
//! thread's batch state holds that datapath's format, read once, and sums the op counts
//! by class, the extremes and the function-unit calls; [`Batch::commit`] records them
//! into the datapath's counter and the thread's function-unit count in one step each. A
//! word is 8 bytes and names no datapath, so the units' registers and buffers are plain
//! integers.
//!
//! Every operation gives the raw word [`Fx`] gives and counts it in the same class, as
//! long as every result fits the format and takes `Fx`'s fast path. Anything else — a
//! result out of the format's range (an overflow), a shift or rounding the fast path
//! leaves, a function unit with its own output datapath, a value of another datapath —
//! spoils the batch: the caller drops its results, records nothing and runs the same
//! code on [`Fx`], which records the overflow as it always does. So the statistics and
//! the bits cannot tell a batched call from an unbatched one.
//!
//! One batch is open per thread at a time ([`Batch::open`] refuses a second); words are
//! only meaningful while theirs is open.

use super::counters::{self, ADD, CLASSES, CONST, MUL, OTHER};
use super::datapath::Datapath;
use super::fixed::{Fx, f64_parts, fast_raw, normalise_even, round_shr64};
use super::{Lits, Real};
use std::cell::UnsafeCell;
use std::cmp::Ordering;
use std::fmt;
use std::ops::{Add, Mul, Neg, Sub};
use std::sync::atomic::{AtomicBool, Ordering as AtomicOrdering};

/// Whether batches open at all (see [`set_enabled`]).
static ENABLED: AtomicBool = AtomicBool::new(true);

/// Lets batches open (the default) or not, process-wide. Without them every unit runs
/// on [`Fx`] operation by operation: the reference the batched arithmetic must equal bit
/// for bit and count for count (`tests/batched_arithmetic.rs` renders both ways).
pub fn set_enabled(on: bool) {
    ENABLED.store(on, AtomicOrdering::Relaxed);
}

/// This thread's open batch: the datapath's format and the counts and extremes so far.
struct State {
    /// The open batch's datapath (`None`: no batch is open).
    dp: Option<Datapath>,
    /// Fractional bits, 1..=63.
    frac: u32,
    /// 1 when the format rounds to nearest (`rnd`), 0 for `trn`.
    rnd: u64,
    ops: [u64; CLASSES],
    /// The extremes as one unsigned range check, `seen_lo + [0, seen_len)` (empty while
    /// `seen_len` is 0): a result inside changes nothing but its count.
    seen_lo: i64,
    seen_len: u64,
    /// The extremes of this thread's results so far, the batch's included.
    min: i64,
    max: i64,
    /// A result left `Fx`'s fast path (see the module doc).
    spoiled: bool,
    /// Function-unit calls of the batch, by [`counters::FU_RECIP`] … index: added to the
    /// thread's count when the batch commits (a dropped batch's calls are made again by
    /// the unbatched run, which counts them).
    fu: [u64; 3],
}

thread_local! {
    // Not a `RefCell`: every access is one of the short, non-reentrant functions below.
    static STATE: UnsafeCell<State> = const {
        UnsafeCell::new(State {
            dp: None,
            frac: 1,
            rnd: 0,
            ops: [0; CLASSES],
            seen_lo: 0,
            seen_len: 0,
            min: i64::MAX,
            max: i64::MIN,
            spoiled: false,
            fu: [0; 3],
        })
    };
}

#[cfg(test)]
thread_local! {
    static COMMITTED: std::cell::Cell<u64> = const { std::cell::Cell::new(0) };
}

/// This thread's batch state.
#[inline(always)]
fn state() -> *mut State {
    STATE.with(|s| s.get())
}

/// Runs `f` on this thread's batch state.
#[inline(always)]
fn with<T>(f: impl FnOnce(&mut State) -> T) -> T {
    // SAFETY: the state is this thread's; every `f` here is a short update that calls
    // nothing that reaches the state again (`widen` and `spoil` take it as their own
    // argument), so no other reference to it is live meanwhile.
    f(unsafe { &mut *state() })
}

impl State {
    /// `seen_lo`/`seen_len` from `min`/`max` ([`counters::seen_range`]).
    #[inline]
    fn reseen(&mut self) {
        (self.seen_lo, self.seen_len) = counters::seen_range(self.min, self.max);
    }

    /// A result `q` of class `class`: counted, and the extremes widened if it lies
    /// outside them (its range is checked once, in [`Batch::commit`]).
    #[inline(always)]
    fn fit(&mut self, q: i64, class: usize) -> Word {
        self.ops[class] += 1;
        if q.wrapping_sub(self.seen_lo) as u64 >= self.seen_len {
            widen(self, q);
        }
        Word(q)
    }

    /// [`Fx`]'s exit for a function unit's `i64` result `x` at `f` fractional bits.
    #[inline(always)]
    fn finish64(&mut self, x: i64, f: i32) -> Word {
        match f - self.frac as i32 {
            0 => self.fit(x, OTHER),
            s @ 1..=63 => self.fit(round_shr64(x, s as u32, self.rnd), OTHER),
            _ => spoil(self),
        }
    }

    /// A constant `x` as [`Fx::from_f64`] forms it.
    #[inline(always)]
    fn constant(&mut self, x: f64) -> Word {
        match self.dp.and_then(|dp| fast_raw(x, dp)) {
            Some(q) => self.fit(q, CONST),
            None => constant_general(self, x),
        }
    }
}

/// A result outside the extremes so far: they widen.
#[cold]
#[inline(never)]
fn widen(s: &mut State, q: i64) {
    s.min = s.min.min(q);
    s.max = s.max.max(q);
    s.reseen();
}

/// A result that left the fast path: the batch is dropped.
#[cold]
#[inline(never)]
fn spoil(s: &mut State) -> Word {
    s.spoiled = true;
    Word(0)
}

/// [`State::constant`] of an `x` whose exponent the fast path leaves: far below the LSB
/// (a sine of π) or far above the word (an overflow, so the batch is spoiled).
#[inline(never)]
fn constant_general(s: &mut State, x: f64) -> Word {
    if !x.is_finite() || s.dp.is_none() {
        return spoil(s);
    }
    let (m, e) = f64_parts(x);
    // The value is `m · 2^t` LSBs.
    let t = e + s.frac as i32;
    if t >= 0 {
        return match i64::try_from(m << t.min(63)) {
            Ok(q) if t < 63 => s.fit(q, CONST),
            _ => spoil(s),
        };
    }
    // Beyond 120 bits to drop, `|m| < 2^53` rounds as it does at 120 (to 0 or -1).
    let k = t.unsigned_abs().min(120);
    let q = (m >> k) + ((m >> (k - 1)) & s.rnd as i128);
    s.fit(q as i64, CONST)
}

/// An open batch of one datapath on this thread (see the module doc). Dropping it
/// without [`Batch::commit`] records nothing.
pub struct Batch {
    dp: Datapath,
    id: u32,
    lo: i64,
    hi: i64,
}

impl Batch {
    /// Opens a batch of `x`'s datapath, when its every operation has a word fast path (a
    /// word held in an `i64` rounding by `trn` or `rnd`, 1..=63 fractional bits, function
    /// units whose results stay in the datapath) and no batch is open on this thread.
    #[inline]
    pub fn open(x: Fx) -> Option<Batch> {
        let dp = x.datapath();
        let i = dp.info();
        let simple = i.fast
            && !i.u64word
            && i.mul_shift != 0
            && i.recip_out.is_none()
            && i.sqrt_out.is_none()
            && i.atan2_out.is_none();
        if !simple || !ENABLED.load(AtomicOrdering::Relaxed) || with(|s| s.dp.is_some()) {
            return None;
        }
        // Start from the thread's extremes: most results then lie within them.
        let (min, max) = counters::fit_range(i.id);
        with(|s| {
            *s = State {
                dp: Some(dp),
                frac: i.frac as u32,
                rnd: i.rnd_bit,
                ops: [0; CLASSES],
                seen_lo: 0,
                seen_len: 0,
                min,
                max,
                spoiled: false,
                fu: [0; 3],
            };
            s.reseen();
        });
        Some(Batch {
            dp,
            id: i.id,
            lo: i.lo64,
            hi: i.hi64,
        })
    }

    /// [`Batch::open`] for a value of generic code: a batch of `x`'s datapath when `R` is
    /// fixed point (so the batch's words can come back as `R`, see [`Batch::value`]).
    #[inline]
    pub fn of<R: Real>(x: R) -> Option<Batch> {
        x.as_fx()
            .filter(|&fx| R::from_fx(fx).is_some())
            .and_then(Batch::open)
    }

    /// [`Batch::word_of`] a value of generic code.
    #[inline(always)]
    pub fn word<R: Real>(&self, x: R) -> Word {
        self.word_of(x.as_fx())
    }

    /// A word as a value of generic code (`None` unless `R` is fixed point; never for a
    /// batch from [`Batch::of`]). Not counted, as [`Batch::fx`].
    #[inline(always)]
    pub fn value<R: Real>(&self, w: Word) -> Option<R> {
        R::from_fx(self.fx(w))
    }

    /// `x` as a word: a register read, not counted. A value of another datapath (or
    /// none: `x` was not fixed point) spoils the batch (the call then runs unbatched).
    #[inline(always)]
    pub fn word_of(&self, x: Option<Fx>) -> Word {
        match x {
            // The batch's datapath holds its words in an `i64` (see `Batch::open`).
            Some(x) if x.datapath() == self.dp => Word(x.word()),
            _ => with(spoil),
        }
    }

    /// `x`, a value of any datapath, as a word of this batch's format when it is exactly
    /// one (a register of another datapath read for an exact compare: not counted);
    /// otherwise, or when `x` is not fixed point, the batch is spoiled.
    #[inline]
    pub fn word_exact<R: Real>(&self, x: R) -> Word {
        let Some(x) = x.as_fx() else {
            return with(spoil);
        };
        if x.datapath() == self.dp {
            return Word(x.word());
        }
        let (raw, from) = (x.raw(), x.datapath().info().frac);
        let to = self.dp.info().frac;
        let q = if to >= from {
            let k = (to - from) as u32;
            (k < 64)
                .then(|| raw.checked_shl(k).filter(|q| q >> k == raw))
                .flatten()
        } else {
            let k = (from - to).unsigned_abs().min(127);
            (raw & ((1i128 << k) - 1) == 0).then_some(raw >> k)
        };
        match q.and_then(|q| i64::try_from(q).ok()) {
            Some(q) if q >= self.lo && q <= self.hi => Word(q),
            _ => with(spoil),
        }
    }

    /// A word's value as [`Fx`] (not counted: the result was counted when formed). Only
    /// a committed batch's words are values of the format (see [`Batch::commit`]).
    #[inline(always)]
    pub fn fx(&self, w: Word) -> Fx {
        Fx::from_word(w.0, self.dp)
    }

    /// Records the batch's counts and extremes into the datapath's counter and closes
    /// it; or records nothing and returns `false` when a result left the fast path (the
    /// caller then runs the call again on [`Fx`]).
    #[inline]
    pub fn commit(self) -> bool {
        let (ok, ops, min, max, fu) = with(|s| {
            let ok = !s.spoiled && (s.min > s.max || (s.min >= self.lo && s.max <= self.hi));
            (ok, s.ops, s.min, s.max, s.fu)
        });
        if ok && ops.iter().any(|&n| n != 0) {
            counters::record_fits(self.id, ops, min, max);
        }
        if ok && fu.iter().any(|&n| n != 0) {
            counters::count_function_units(fu);
        }
        #[cfg(test)]
        COMMITTED.with(|c| c.set(c.get() + ok as u64));
        ok
    }

    /// Batches committed on this thread so far (tests check that a path is batched).
    #[cfg(test)]
    pub(crate) fn committed() -> u64 {
        COMMITTED.with(|c| c.get())
    }
}

impl Drop for Batch {
    fn drop(&mut self) {
        with(|s| {
            s.dp = None;
        });
    }
}

/// A raw word of the open [`Batch`]'s datapath: the [`Real`] the batched code runs on.
#[derive(Clone, Copy, Default)]
pub struct Word(i64);

impl Word {
    /// `f` of two words, counted in `class`; `None` (the fast path left) spoils.
    #[inline(always)]
    fn with(self, o: Word, f: impl FnOnce(i64, i64, &State) -> Option<i64>, class: usize) -> Self {
        with(|s| match f(self.0, o.0, s) {
            Some(q) => s.fit(q, class),
            None => spoil(s),
        })
    }

    /// `f` of one word, counted in `class`; `None` spoils.
    #[inline(always)]
    fn map(self, f: impl FnOnce(i64) -> Option<i64>, class: usize) -> Self {
        with(|s| match f(self.0) {
            Some(q) => s.fit(q, class),
            None => spoil(s),
        })
    }
}

impl Real for Word {
    #[inline(always)]
    fn lit(self, x: f64) -> Self {
        with(|s| s.constant(x))
    }

    #[inline(always)]
    fn lit_of<const N: usize>(self, c: &Lits<N>, i: usize) -> Self {
        with(|s| {
            if let Some(dp) = s.dp
                && let Some(r) = c.raw_in(dp)
                && let Some(q) = r.raw[i]
            {
                return s.fit(q, CONST);
            }
            lit_of_slow(s, c, i)
        })
    }

    #[inline(always)]
    fn zero_like(self) -> Self {
        with(|s| s.fit(0, CONST))
    }

    #[inline(always)]
    fn cast(self, _like: Self) -> Self {
        // Into its own datapath: `Fx::to` rounds nothing off and counts the result.
        self.map(Some, OTHER)
    }

    #[inline]
    fn to_f64(self) -> f64 {
        self.0 as f64 * super::format::pow2(-(with(|s| s.frac) as i32))
    }

    #[inline(always)]
    fn shr(self, n: u32) -> Self {
        with(|s| match n {
            0 => s.fit(self.0, OTHER),
            1..=63 => s.fit(round_shr64(self.0, n, s.rnd), OTHER),
            _ => spoil(s),
        })
    }

    #[inline(always)]
    fn shl(self, n: u32) -> Self {
        self.map(
            |x| {
                if n > 62 {
                    return None;
                }
                i64::try_from((x as i128) << n).ok()
            },
            OTHER,
        )
    }

    #[inline(always)]
    fn abs(self) -> Self {
        self.map(i64::checked_abs, OTHER)
    }

    #[inline(always)]
    fn sqrt(self) -> Self {
        with(|s| {
            s.fu[counters::FU_SQRT] += 1;
            let (x, Some(i)) = (self.0, s.dp.map(Datapath::info)) else {
                return spoil(s);
            };
            if x <= 0 {
                return s.fit(0, OTHER);
            }
            let (dm, e) = normalise_even(x as u64, s.frac as i32);
            match i64::try_from(i.rsqrt.eval_sqrt(dm)) {
                Ok(r) => s.finish64(r, 62 - e / 2),
                Err(_) => spoil(s),
            }
        })
    }

    #[inline(always)]
    fn recip(self) -> Self {
        with(|s| {
            s.fu[counters::FU_RECIP] += 1;
            let (x, Some(i)) = (self.0, s.dp.map(Datapath::info)) else {
                return spoil(s);
            };
            if x == 0 {
                // `1/0` saturates: an overflow, recorded by the unbatched run.
                return spoil(s);
            }
            let mag = x.unsigned_abs();
            let lz = mag.leading_zeros();
            let f = 62 + 64 - lz as i32 - s.frac as i32;
            match i64::try_from(i.recip.eval(mag << lz)) {
                Ok(y) => s.finish64(if x < 0 { -y } else { y }, f),
                Err(_) => spoil(s),
            }
        })
    }

    #[inline(always)]
    fn atan2(self, x: Self) -> Self {
        with(|s| {
            s.fu[counters::FU_ATAN2] += 1;
            let (yr, xr, Some(i)) = (self.0, x.0, s.dp.map(Datapath::info)) else {
                return spoil(s);
            };
            if yr == 0 && xr == 0 {
                return s.fit(0, OTHER);
            }
            // As `Fx::atan2` with both operands at `frac` fractional bits: scaled by one
            // power of two so the larger has 60 bits.
            let frac = s.frac as i32;
            let top = |r: i64| 64 - r.unsigned_abs().leading_zeros() as i32 - frac;
            let emax = match (yr != 0, xr != 0) {
                (true, true) => top(yr).max(top(xr)),
                (true, false) => top(yr),
                _ => top(xr),
            };
            let k = 60 - emax - frac;
            let scale = |r: i64| -> i64 {
                if r == 0 {
                    0
                } else if k >= 0 {
                    ((r as i128) << k) as i64
                } else {
                    ((r as i128) >> (-k).min(127)) as i64
                }
            };
            s.finish64(i.cordic.eval(scale(yr), scale(xr)), 60)
        })
    }
}

/// [`Real::lit_of`] when `c` keeps no raw word of the batch's datapath for constant `i`.
#[inline(never)]
fn lit_of_slow<const N: usize>(s: &mut State, c: &Lits<N>, i: usize) -> Word {
    let Some(dp) = s.dp else {
        return spoil(s);
    };
    if c.raw_in(dp).is_none() {
        c.fill(dp, |x| fast_raw(x, dp));
    }
    s.constant(c.get(i))
}

impl PartialEq for Word {
    #[inline(always)]
    fn eq(&self, o: &Self) -> bool {
        self.0 == o.0
    }
}

impl PartialOrd for Word {
    #[inline(always)]
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.0.cmp(&o.0))
    }
}

impl Add for Word {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        self.with(o, |a, b, _| a.checked_add(b), ADD)
    }
}

impl Sub for Word {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        self.with(o, |a, b, _| a.checked_sub(b), ADD)
    }
}

impl Mul for Word {
    type Output = Self;
    /// `Fx`'s fast products: `p · 2^-frac`, truncated or rounded to nearest.
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        self.with(
            o,
            |a, b, st| {
                // `s` is 1..=63 (see `Batch::open`): one double-word shift.
                let s = st.frac & 63;
                let p = a as i128 * b as i128;
                let sh = p >> s;
                let (q, top) = (sh as i64, (sh >> 64) as i64);
                if top != q >> 63 {
                    return None;
                }
                if st.rnd == 0 {
                    return Some(q);
                }
                q.checked_add((((p as u64) >> (s - 1)) & 1) as i64)
            },
            MUL,
        )
    }
}

impl Neg for Word {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map(i64::checked_neg, OTHER)
    }
}

super::derived_ops!(Word);

impl fmt::Debug for Word {
    /// `1.25@field`, as [`Fx`] prints.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let dp = with(|s| s.dp.map_or("closed batch", |d| d.name()));
        write!(f, "{}@{}", self.to_f64(), dp)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arith::format::{Format, Overflow, Round};
    use crate::arith::stats;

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
        let c = Lits::new([std::f64::consts::FRAC_1_SQRT_2, -3.0e-12]);
        for (name, f) in formats {
            let dp = Datapath::with_format(name, f).unwrap();
            let mut next = stream(f.bits as u64);
            let (mut batched, mut unbatched) = (0, 0);
            for _ in 0..3000 {
                // Values below 8 in magnitude: most formulas fit, a few overflow.
                let bits = (f.frac as u32 + 3).min(f.bits as u32 - 1);
                let x = [0; 4].map(|_| Fx::from_raw((next(bits)) as i128, dp));
                let calls = |since: [u64; 3]| {
                    let now = counters::function_unit_calls();
                    [0, 1, 2].map(|k| now[k] - since[k])
                };
                stats::reset();
                let fu = counters::function_unit_calls();
                let want = formula(x, &c);
                let want_fu = calls(fu);
                let want_stats = stats::take();
                let fu = counters::function_unit_calls();
                let b = Batch::open(x[0]).expect("a fast format batches");
                assert!(Batch::open(x[1]).is_none(), "one batch per thread");
                let got = b.fx(formula(x.map(|v| b.word_of(Some(v))), &c));
                if b.commit() {
                    batched += 1;
                    assert_eq!(got.raw(), want.raw(), "{name}: {x:?}");
                    assert_eq!(stats::take(), want_stats, "{name}: {x:?}");
                    assert_eq!(calls(fu), want_fu, "{name}: {x:?}");
                } else {
                    unbatched += 1;
                    // Nothing was recorded: the caller runs the call unbatched.
                    assert_eq!(stats::take(), stats::DatapathStats::default(), "{name}");
                    assert_eq!(calls(fu), [0; 3], "{name}");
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
        assert!(Batch::open(conv.lit(1.0)).is_none());
        let wide = Datapath::with_format("batch_test_u64", Format::unsigned(64, 32)).unwrap();
        assert!(Batch::open(wide.lit(1.0)).is_none());
        // A value of another datapath spoils a batch.
        let a = Datapath::with_format("batch_test_a", Format::signed(32, 16)).unwrap();
        let b = Batch::open(a.lit(1.0)).unwrap();
        let _ = b.word_of(Some(conv.lit(1.0)));
        assert!(!b.commit());
    }
}
