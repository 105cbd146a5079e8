//! A tapped fixed-point arithmetic: [`Tap`] is [`Fx`] with every operation also noted on a
//! per-thread tape — how its exact result was rounded (down, up, an exact half) and
//! whether it overflowed (saturated or wrapped), per datapath — and every function-unit
//! operand. The vector walk runs on it (`Traversal<Tap>`): the same bits as `Fx` (each
//! operation is `Fx`'s), observed, while renders run on `Fx` and pay nothing.
//!
//! A probe hook takes what the tape noted since the previous hook ([`take_events`],
//! [`take_funits`]): the operations of the unit transaction it reports, because the walk
//! of one block runs on one thread and the units run one after the other (see
//! `docs/test-vectors.md`, "Coverage").

use crate::arith::fixed::{Datapath, Format, Fx, Overflow, Round};
use crate::arith::{Lits, Real};
use std::cell::RefCell;
use std::cmp::Ordering;
use std::ops::{Add, Mul, Neg, Sub};

/// What one operation did, as bits of an event mask.
pub mod event {
    /// The result saturated (also `1/0`, and ±∞ converted).
    pub const SAT: u8 = 1;
    /// The result wrapped.
    pub const WRAP: u8 = 2;
    /// The exact result was rounded down (toward −∞).
    pub const DOWN: u8 = 4;
    /// The exact result was rounded up (toward +∞).
    pub const UP: u8 = 8;
    /// The exact result lay exactly halfway between two words (`rnd`, `rnd_conv` decide).
    pub const TIE: u8 = 16;
    /// A NaN was converted (it becomes 0).
    pub const INVALID: u8 = 32;
    /// Every event, with its name in coverage reports, in report order.
    pub const ALL: [(u8, &str); 6] = [
        (SAT, "saturate"),
        (WRAP, "wrap"),
        (DOWN, "round_down"),
        (UP, "round_up"),
        (TIE, "round_tie"),
        (INVALID, "invalid"),
    ];
}

/// A function-unit call the tape saw: its operand words.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FunitOp {
    /// `recip(x)`.
    Recip(Fx),
    /// `sqrt(x)`.
    Sqrt(Fx),
    /// `atan2(y, x)`.
    Atan2(Fx, Fx),
}

/// The tape of one thread.
#[derive(Default)]
struct Tape {
    /// Events per datapath since they were last taken.
    events: Vec<(Datapath, u8)>,
    /// Function-unit operands since they were last taken, while `log` is on.
    funits: Vec<FunitOp>,
    log: bool,
}

thread_local! {
    static TAPE: RefCell<Tape> = RefCell::new(Tape::default());
}

#[inline]
fn note(dp: Datapath, mask: u8) {
    if mask == 0 {
        return;
    }
    TAPE.with_borrow_mut(|t| match t.events.iter_mut().find(|(d, _)| *d == dp) {
        Some((_, m)) => *m |= mask,
        None => t.events.push((dp, mask)),
    });
}

/// The events noted on this thread for each of `dps` since they were last taken (0 for
/// none), which are cleared; the other datapaths' events stay.
pub fn take_events(dps: &[Datapath]) -> Vec<u8> {
    TAPE.with_borrow_mut(|t| {
        dps.iter()
            .map(|dp| match t.events.iter().position(|(d, _)| d == dp) {
                Some(i) => t.events.swap_remove(i).1,
                None => 0,
            })
            .collect()
    })
}

/// Clears this thread's tape (at the start of a part of the walk, and at each pixel).
pub fn reset() {
    TAPE.with_borrow_mut(|t| {
        t.events.clear();
        t.funits.clear();
    });
}

/// Turns the logging of function-unit operands on this thread on or off.
pub fn log_funits(on: bool) {
    TAPE.with_borrow_mut(|t| {
        t.log = on;
        t.funits.clear();
    });
}

/// The function-unit operands logged on this thread since they were last taken.
pub fn take_funits() -> Vec<FunitOp> {
    TAPE.with_borrow_mut(|t| std::mem::take(&mut t.funits))
}

fn log(op: FunitOp) {
    TAPE.with_borrow_mut(|t| {
        if t.log {
            t.funits.push(op);
        }
    });
}

/// `e · 2^-s` rounded to an integer by `mode` (`s > 0`), as `docs/fixed-point.md` §3
/// defines it, and the direction it went.
fn round_dir(e: i128, s: i32, mode: Round) -> (i128, u8) {
    // Below half an LSB only the sign and "less than half" matter (|e| < 2^127 ≤ 2^(s-1)).
    let (e, s) = if s >= 128 { (e.signum(), 2) } else { (e, s) };
    let q = e >> s;
    let rem = (e as u128) & ((1u128 << s) - 1);
    if rem == 0 {
        return (q, 0);
    }
    let half = 1u128 << (s - 1);
    let tie = if rem == half { event::TIE } else { 0 };
    let up = match mode {
        Round::Trn => false,
        Round::Rnd => rem >= half,
        Round::RndConv => rem > half || (rem == half && q & 1 == 1),
    };
    if up {
        (q + 1, event::UP | tie)
    } else {
        (q, event::DOWN | tie)
    }
}

/// The events of bringing the exact value `e · 2^-fe` into `f` (`None`: too wide to
/// tell, nothing noted).
fn classify(e: i128, fe: i32, f: Format) -> u8 {
    let s = fe - i32::from(f.frac);
    let (q, dir) = if s > 0 {
        round_dir(e, s, f.round)
    } else {
        match u32::try_from(-s).ok().and_then(|k| checked_shl(e, k)) {
            Some(q) => (q, 0),
            None => return overflowed(f),
        }
    };
    if q < f.min_raw() || q > f.max_raw() {
        overflowed(f)
    } else {
        dir
    }
}

fn overflowed(f: Format) -> u8 {
    match f.overflow {
        Overflow::Sat => event::SAT,
        Overflow::Wrap => event::WRAP,
    }
}

/// `x · 2^k` when it fits an `i128`.
fn checked_shl(x: i128, k: u32) -> Option<i128> {
    if x == 0 {
        return Some(0);
    }
    if k >= 127 {
        return None;
    }
    let y = x << k;
    (y >> k == x).then_some(y)
}

/// A finite float as `m · 2^-fe` exactly.
fn float_parts(x: f64) -> (i128, i32) {
    let b = x.to_bits();
    let e = ((b >> 52) & 0x7ff) as i32;
    let m = b & ((1u64 << 52) - 1);
    let (m, e) = if e == 0 {
        (m, -1074)
    } else {
        (m | 1u64 << 52, e - 1075)
    };
    (if x < 0.0 { -(m as i128) } else { m as i128 }, -e)
}

/// Notes the events of converting the float `x` into `dp`.
fn note_lit(x: f64, dp: Datapath) {
    let f = dp.format();
    let mask = if x.is_nan() {
        event::INVALID
    } else if x.is_infinite() {
        event::SAT
    } else {
        let (m, fe) = float_parts(x);
        classify(m, fe, f)
    };
    note(dp, mask);
}

/// The exact sum `a + sign · b` at the finer of the two LSBs, when it fits.
fn exact_sum(a: Fx, b: Fx, sign: i128) -> Option<(i128, i32)> {
    let (fa, fb) = (i32::from(a.format().frac), i32::from(b.format().frac));
    let f = fa.max(fb);
    let xa = checked_shl(a.raw(), (f - fa) as u32)?;
    let xb = checked_shl(b.raw(), (f - fb) as u32)?.checked_mul(sign)?;
    Some((xa.checked_add(xb)?, f))
}

/// `Fx` with every operation noted on this thread's tape (see the module doc).
#[derive(Clone, Copy, Debug)]
pub struct Tap(pub Fx);

impl Tap {
    /// The value.
    pub fn fx(self) -> Fx {
        self.0
    }

    /// The word as the RTL holds it.
    pub fn bits(self) -> u64 {
        self.0.to_bits()
    }

    fn unary(self, r: Fx, e: Option<(i128, i32)>) -> Tap {
        if let Some((e, fe)) = e {
            note(r.datapath(), classify(e, fe, r.format()));
        }
        Tap(r)
    }

    /// A function unit's result `r`: at an end of its format (or `1/0`) it counts as a
    /// saturation; the kernel's own rounding is the unit's (its vectors check it).
    fn funit(r: Fx, zero_operand: bool) -> Tap {
        let f = r.format();
        let end = r.raw() == f.max_raw() || (f.signed && r.raw() == f.min_raw());
        if zero_operand || end {
            note(r.datapath(), overflowed(f) & event::SAT);
        }
        Tap(r)
    }
}

impl PartialEq for Tap {
    fn eq(&self, o: &Self) -> bool {
        self.0 == o.0
    }
}

impl PartialOrd for Tap {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        self.0.partial_cmp(&o.0)
    }
}

impl Add for Tap {
    type Output = Tap;
    fn add(self, o: Tap) -> Tap {
        let r = self.0 + o.0;
        self.unary(r, exact_sum(self.0, o.0, 1))
    }
}

impl Sub for Tap {
    type Output = Tap;
    fn sub(self, o: Tap) -> Tap {
        let r = self.0 - o.0;
        self.unary(r, exact_sum(self.0, o.0, -1))
    }
}

impl Mul for Tap {
    type Output = Tap;
    fn mul(self, o: Tap) -> Tap {
        let r = self.0 * o.0;
        let fe = i32::from(self.0.format().frac) + i32::from(o.0.format().frac);
        let e = self.0.raw().checked_mul(o.0.raw()).map(|e| (e, fe));
        self.unary(r, e)
    }
}

impl Neg for Tap {
    type Output = Tap;
    fn neg(self) -> Tap {
        let f = i32::from(self.0.format().frac);
        self.unary(-self.0, Some((-self.0.raw(), f)))
    }
}

crate::arith::derived_ops!(Tap);

impl Real for Tap {
    fn lit(self, x: f64) -> Self {
        note_lit(x, self.0.datapath());
        Tap(self.0.lit(x))
    }

    fn lit_of<const N: usize>(self, c: &Lits<N>, i: usize) -> Self {
        note_lit(c.get(i), self.0.datapath());
        Tap(self.0.lit_of(c, i))
    }

    fn to_f64(self) -> f64 {
        self.0.to_f64()
    }

    fn shr(self, n: u32) -> Self {
        let f = i32::from(self.0.format().frac) + n.min(600) as i32;
        self.unary(self.0.shr(n), Some((self.0.raw(), f)))
    }

    fn shl(self, n: u32) -> Self {
        let f = i32::from(self.0.format().frac) - n.min(600) as i32;
        self.unary(self.0.shl(n), Some((self.0.raw(), f)))
    }

    fn abs(self) -> Self {
        let f = i32::from(self.0.format().frac);
        self.unary(self.0.abs(), Some((self.0.raw().abs(), f)))
    }

    fn sqrt(self) -> Self {
        log(FunitOp::Sqrt(self.0));
        Tap::funit(self.0.sqrt(), false)
    }

    fn recip(self) -> Self {
        log(FunitOp::Recip(self.0));
        Tap::funit(self.0.recip(), self.0.raw() == 0)
    }

    fn atan2(self, x: Self) -> Self {
        log(FunitOp::Atan2(self.0, x.0));
        Tap(self.0.atan2(x.0))
    }

    fn cast(self, like: Self) -> Self {
        let f = i32::from(self.0.format().frac);
        self.unary(self.0.cast(like.0), Some((self.0.raw(), f)))
    }

    fn zero_like(self) -> Self {
        Tap(self.0.zero_like())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arith::fixed::{Format, Overflow, Round};

    fn dp(name: &str, f: Format) -> Datapath {
        Datapath::with_format(name, f).unwrap()
    }

    #[test]
    fn rounding_and_overflow_are_noted_per_datapath() {
        let f = Format {
            round: Round::Rnd,
            overflow: Overflow::Sat,
            ..Format::signed(8, 2)
        };
        let d = dp("tap_test_rnd", f);
        reset();
        let x = Tap(Fx::from_raw(3, d)); // 0.75
        // 0.75 / 2 = 0.375: halfway between 0.25 and 0.5, `rnd` goes up.
        let h = x.shr(1);
        assert_eq!(h.0.raw(), 2);
        assert_eq!(take_events(&[d]), vec![event::UP | event::TIE]);
        // 0.75 / 4 = 0.1875: below half of 0.25: down to 0.
        assert_eq!(x.shr(2).0.raw(), 1);
        assert_eq!(take_events(&[d]), vec![event::UP]);
        let big = Tap(Fx::from_raw(127, d));
        let s = big + big;
        assert_eq!(s.0.raw(), 127);
        assert_eq!(take_events(&[d]), vec![event::SAT]);
        // A product rounds once: 0.75 · 0.75 = 0.5625 → 0.5 (down).
        assert_eq!((x * x).0.raw(), 2);
        assert_eq!(take_events(&[d]), vec![event::DOWN]);
        let w = dp("tap_test_wrap", Format::signed(6, 0));
        let y = Tap(Fx::from_raw(31, w));
        assert_eq!((y + y).0.raw(), -2);
        assert_eq!(take_events(&[w, d]), vec![event::WRAP, 0]);
        let _ = y.lit(f64::NAN);
        let _ = y.lit(0.5);
        // NaN is invalid; 0.5 lies halfway between 0 and 1 and truncates down.
        assert_eq!(
            take_events(&[w]),
            vec![event::INVALID | event::DOWN | event::TIE]
        );
        // Nothing noted for exact results.
        let _ = y - y;
        let _ = x.lit(0.25);
        assert_eq!(take_events(&[w, d]), vec![0, 0]);
    }

    #[test]
    fn function_units_log_their_operands_and_saturate_on_zero() {
        let d = dp(
            "tap_test_funits",
            Format {
                overflow: Overflow::Sat,
                ..Format::signed(32, 16)
            },
        );
        log_funits(true);
        let z = Tap(d.zero());
        let r = z.recip();
        assert_eq!(r.0.raw(), d.format().max_raw());
        let two = z.lit(2.0);
        let _ = two.sqrt();
        let _ = two.atan2(z);
        let ops = take_funits();
        log_funits(false);
        assert_eq!(
            ops,
            vec![
                FunitOp::Recip(d.zero()),
                FunitOp::Sqrt(two.0),
                FunitOp::Atan2(two.0, d.zero())
            ]
        );
        assert_eq!(take_events(&[d])[0] & event::SAT, event::SAT);
    }
}
