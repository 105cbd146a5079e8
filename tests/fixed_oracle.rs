//! Our fixed point against the `fixed` crate (an independent implementation), bit for bit,
//! for every word `fixed` has (8/16/32/64 bits, signed and unsigned) at several `frac`
//! values, on random operands (seeded splitmix64), plus formats `fixed` cannot express
//! (odd widths, negative `frac`, `frac > bits`, every rounding mode) against a small
//! reference written with Euclidean division instead of shifts and masks.
//!
//! Which rounding `fixed` 1.31 uses, from its source and docs, and our matching mode:
//!
//! | `fixed` operation | its rounding | ours |
//! | --- | --- | --- |
//! | `wrapping_/saturating_` `add`, `sub`, `neg`, `abs` | exact | any mode, `wrap`/`sat` |
//! | `wrapping_/saturating_mul`, `_mul_add` with another `MulFrac` | double-width product shifted right: toward −∞ | `trn` |
//! | `wrapping_shr` (`rhs < bits`) | arithmetic shift: toward −∞ | `trn` |
//! | `wrapping_shl` (`rhs < bits`) | bits shifted out | `wrap` |
//! | fixed → fixed `wrapping_/saturating_from_num` | extra fractional bits discarded: toward −∞ | `trn` |
//! | f64 → fixed `wrapping_/saturating_from_num` | nearest, ties to even | `rnd_conv` |
//! | `wrapping_round_ties_even` | nearest, ties to even | `rnd_conv` into `frac = 0` |
//! | `round` | nearest, ties away from zero | none (not compared) |
//! | `(x + ½).floor()` | — | `rnd` (ties toward +∞) into `frac = 0` |
//! | `to_num::<f64>` | nearest, ties to even | `to_f64` |
//! | comparisons across types | exact | exact |

use convpipe::arith::Real;
use convpipe::arith::fixed::{Datapath, Format, Fx, Overflow, Round};
use fixed::traits::{Fixed, FixedSigned};
use fixed::types::extra::*;
use fixed::{FixedI8, FixedI16, FixedI32, FixedI64, FixedU8, FixedU16, FixedU32, FixedU64};
use std::fmt::Debug;

/// splitmix64: small, seedable, no dependency.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }
}

fn mask(n: u32) -> u64 {
    if n == 64 { u64::MAX } else { (1u64 << n) - 1 }
}

/// A word of `n` bits: edge values, full-width noise, or small magnitudes of either sign
/// (so that products and sums sometimes fit and sometimes overflow).
fn word(rng: &mut Rng, n: u32) -> u64 {
    let w = match rng.below(8) {
        0 => [
            0,
            1,
            u64::MAX,
            1u64 << (n - 1),
            mask(n - 1),
            1u64 << (n - 1) | 1,
        ][rng.below(6) as usize],
        1..=3 => rng.next(),
        _ => {
            let m = rng.next() >> (64 - n + rng.below(n as u64) as u32);
            if rng.below(2) == 0 {
                m
            } else {
                m.wrapping_neg()
            }
        }
    };
    w & mask(n)
}

fn nbits<F: Fixed>() -> u32 {
    F::INT_NBITS + F::FRAC_NBITS
}

/// The word of a `fixed` value, as the low `bits` bits.
fn bits_of<F: Fixed>(x: F) -> u64 {
    let v: i128 = TryInto::<i128>::try_into(x.to_bits())
        .ok()
        .expect("bits fit i128");
    v as u64 & mask(nbits::<F>())
}

/// The `fixed` value with word `w`.
fn from_word<F: Fixed>(w: u64) -> F {
    let n = nbits::<F>();
    let v = if F::IS_SIGNED {
        (((w << (64 - n)) as i64) >> (64 - n)) as i128
    } else {
        w as i128
    };
    F::from_bits(
        TryFrom::<i128>::try_from(v)
            .ok()
            .expect("word fits its type"),
    )
}

/// Our datapath with the word of `F`.
fn dp_of<F: Fixed>(round: Round, overflow: Overflow) -> Datapath {
    let f = Format {
        bits: nbits::<F>() as u8,
        frac: F::FRAC_NBITS as i8,
        signed: F::IS_SIGNED,
        round,
        overflow,
    };
    Datapath::with_format("oracle", f).unwrap()
}

fn same<F: Fixed>(ours: Fx, theirs: F, what: &str, ops: &dyn Debug) {
    assert_eq!(
        ours.to_bits(),
        bits_of(theirs),
        "{what} on {} with {ops:?}: ours {ours:?}, fixed {theirs}",
        std::any::type_name::<F>()
    );
}

const SAMPLES: usize = 1500;

/// Every same-format operation on random operands of `F`.
fn same_format<F: Fixed>(seed: u64) {
    let (n, fr) = (nbits::<F>(), F::FRAC_NBITS);
    let mut rng = Rng(seed);
    let w = dp_of::<F>(Round::Trn, Overflow::Wrap);
    let s = dp_of::<F>(Round::Trn, Overflow::Sat);
    let fw = dp_of::<F>(Round::RndConv, Overflow::Wrap);
    let fs = dp_of::<F>(Round::RndConv, Overflow::Sat);
    let int = |round| {
        let f = Format::signed((n - fr) as u8, 0).with_round(round);
        Datapath::with_format(
            "oracle_int",
            Format {
                signed: F::IS_SIGNED,
                ..f
            },
        )
        .unwrap()
    };
    let ints = (fr > 0 && fr < n).then(|| (int(Round::Trn), int(Round::Rnd), int(Round::RndConv)));
    for _ in 0..SAMPLES {
        let (wa, wb) = (word(&mut rng, n), word(&mut rng, n));
        let (a, b): (F, F) = (from_word(wa), from_word(wb));
        let (aw, bw) = (Fx::from_bits(wa, w), Fx::from_bits(wb, w));
        let (as_, bs) = (Fx::from_bits(wa, s), Fx::from_bits(wb, s));
        let ops = (a, b);
        same(aw + bw, a.wrapping_add(b), "wrapping_add", &ops);
        same(as_ + bs, a.saturating_add(b), "saturating_add", &ops);
        same(aw - bw, a.wrapping_sub(b), "wrapping_sub", &ops);
        same(as_ - bs, a.saturating_sub(b), "saturating_sub", &ops);
        same(aw * bw, a.wrapping_mul(b), "wrapping_mul", &ops);
        same(as_ * bs, a.saturating_mul(b), "saturating_mul", &ops);
        same(-aw, a.wrapping_neg(), "wrapping_neg", &ops);
        same(-as_, a.saturating_neg(), "saturating_neg", &ops);
        let k = rng.below(n as u64) as u32;
        same(aw.shl(k), a.wrapping_shl(k), "wrapping_shl", &(a, k));
        same(aw.shr(k), a.wrapping_shr(k), "wrapping_shr", &(a, k));
        assert_eq!(aw.partial_cmp(&bw), a.partial_cmp(&b), "cmp {ops:?}");
        assert_eq!(
            aw.to_f64().to_bits(),
            a.to_num::<f64>().to_bits(),
            "to_f64 {a}"
        );
        if let Some((int_trn, int_rnd, int_conv)) = ints {
            // Rounding to an integer word of n − frac bits.
            let int_bits = |x: F| (bits_of(x) >> fr) & mask(n - fr);
            assert_eq!(
                aw.to(int_trn).to_bits(),
                int_bits(a.wrapping_floor()),
                "floor {a}"
            );
            let conv = a.wrapping_round_ties_even();
            assert_eq!(
                aw.to(int_conv).to_bits(),
                int_bits(conv),
                "round_ties_even {a}"
            );
            let half = F::from_bits(TryFrom::<i128>::try_from(1i128 << (fr - 1)).ok().unwrap());
            let up = a.wrapping_add(half).wrapping_floor();
            assert_eq!(
                aw.to(int_rnd).to_bits(),
                int_bits(up),
                "(x + 1/2).floor() {a}"
            );
        }
        // f64 → fixed: a value on, half-way between, or between grid points, sometimes
        // beyond the range.
        let lsb = 2f64.powi(-(fr as i32));
        let x = match rng.below(4) {
            0 => aw.to_f64() + 0.5 * lsb,
            1 => aw.to_f64() + (rng.next() >> 11) as f64 * 2f64.powi(-53) * lsb,
            2 => aw.to_f64() * 2f64.powi(rng.below(12) as i32),
            _ => -aw.to_f64() - 0.5 * lsb,
        };
        same(
            Fx::from_f64(x, fw),
            F::wrapping_from_num(x),
            "wrapping_from_num(f64)",
            &x,
        );
        same(
            Fx::from_f64(x, fs),
            F::saturating_from_num(x),
            "saturating_from_num(f64)",
            &x,
        );
    }
}

/// `abs` exists for signed words only.
fn signed_abs<F: FixedSigned>(seed: u64) {
    let n = nbits::<F>();
    let mut rng = Rng(seed);
    let w = dp_of::<F>(Round::Trn, Overflow::Wrap);
    let s = dp_of::<F>(Round::Trn, Overflow::Sat);
    for _ in 0..SAMPLES {
        let wa = word(&mut rng, n);
        let a: F = from_word(wa);
        same(
            Fx::from_bits(wa, w).abs(),
            a.wrapping_abs(),
            "wrapping_abs",
            &a,
        );
        same(
            Fx::from_bits(wa, s).abs(),
            a.saturating_abs(),
            "saturating_abs",
            &a,
        );
    }
}

/// Conversion `A → B` and comparison across the two types.
fn cross<A: Fixed + PartialOrd<B>, B: Fixed>(seed: u64) {
    let (na, nb) = (nbits::<A>(), nbits::<B>());
    let mut rng = Rng(seed);
    let aw = dp_of::<A>(Round::Trn, Overflow::Wrap);
    let bw = dp_of::<B>(Round::Trn, Overflow::Wrap);
    let bs = dp_of::<B>(Round::Trn, Overflow::Sat);
    for _ in 0..SAMPLES {
        let (wa, wb) = (word(&mut rng, na), word(&mut rng, nb));
        let (a, b): (A, B) = (from_word(wa), from_word(wb));
        let (x, y) = (Fx::from_bits(wa, aw), Fx::from_bits(wb, bw));
        same(x.to(bw), B::wrapping_from_num(a), "wrapping_from_num", &a);
        same(
            x.to(bs),
            B::saturating_from_num(a),
            "saturating_from_num",
            &a,
        );
        assert_eq!(x.partial_cmp(&y), a.partial_cmp(&b), "cmp {a} {b}");
        assert_eq!(x == y, a.partial_cmp(&b) == Some(std::cmp::Ordering::Equal));
    }
}

/// Multiplication across formats: `a · m` into `a`'s format, against `fixed`'s
/// `mul_add(m, 0)` whose `m` has other fractional bits.
macro_rules! cross_mul {
    ($name:ident, $A:ty, $M:ty, $seed:expr) => {
        #[test]
        fn $name() {
            let (na, nm) = (nbits::<$A>(), nbits::<$M>());
            let mut rng = Rng($seed);
            let aw = dp_of::<$A>(Round::Trn, Overflow::Wrap);
            let as_ = dp_of::<$A>(Round::Trn, Overflow::Sat);
            let mw = dp_of::<$M>(Round::Trn, Overflow::Wrap);
            for _ in 0..SAMPLES {
                let (wa, wm) = (word(&mut rng, na), word(&mut rng, nm));
                let (a, m): ($A, $M) = (from_word(wa), from_word(wm));
                let y = Fx::from_bits(wm, mw);
                let ops = (a, m);
                let t = a.wrapping_mul_add(m, <$A>::ZERO);
                same(Fx::from_bits(wa, aw) * y, t, "wrapping_mul_add", &ops);
                let t = a.saturating_mul_add(m, <$A>::ZERO);
                same(Fx::from_bits(wa, as_) * y, t, "saturating_mul_add", &ops);
            }
        }
    };
}

macro_rules! same_format_tests {
    ($($name:ident: $T:ty,)*) => {$(
        #[test]
        fn $name() {
            same_format::<$T>(0x5eed ^ nbits::<$T>() as u64 ^ ((<$T>::FRAC_NBITS as u64) << 8));
        }
    )*};
}

same_format_tests! {
    i8f0: FixedI8<U0>, i8f3: FixedI8<U3>, i8f7: FixedI8<U7>, i8f8: FixedI8<U8>,
    u8f0: FixedU8<U0>, u8f4: FixedU8<U4>, u8f8: FixedU8<U8>,
    i16f0: FixedI16<U0>, i16f5: FixedI16<U5>, i16f15: FixedI16<U15>, i16f16: FixedI16<U16>,
    u16f8: FixedU16<U8>, u16f16: FixedU16<U16>,
    i32f0: FixedI32<U0>, i32f16: FixedI32<U16>, i32f31: FixedI32<U31>, i32f32: FixedI32<U32>,
    u32f12: FixedU32<U12>, u32f32: FixedU32<U32>,
    i64f0: FixedI64<U0>, i64f20: FixedI64<U20>, i64f48: FixedI64<U48>, i64f64: FixedI64<U64>,
    u64f0: FixedU64<U0>, u64f33: FixedU64<U33>, u64f64: FixedU64<U64>,
}

#[test]
fn abs_of_signed_words() {
    signed_abs::<FixedI8<U3>>(1);
    signed_abs::<FixedI16<U16>>(2);
    signed_abs::<FixedI32<U0>>(3);
    signed_abs::<FixedI64<U40>>(4);
}

#[test]
fn conversions_and_comparisons_across_formats() {
    cross::<FixedI16<U8>, FixedI8<U4>>(11);
    cross::<FixedI32<U16>, FixedI16<U8>>(12);
    cross::<FixedI8<U4>, FixedI32<U20>>(13);
    cross::<FixedU16<U8>, FixedI8<U2>>(14);
    cross::<FixedI16<U4>, FixedU8<U6>>(15);
    cross::<FixedI64<U40>, FixedI32<U16>>(16);
    cross::<FixedU64<U32>, FixedI64<U60>>(17);
    cross::<FixedI32<U0>, FixedI8<U8>>(18);
    cross::<FixedU8<U8>, FixedU64<U0>>(19);
    cross::<FixedI64<U0>, FixedU64<U64>>(20);
}

cross_mul!(mul_i32f16_by_i32f8, FixedI32<U16>, FixedI32<U8>, 21);
cross_mul!(mul_i16f4_by_i16f12, FixedI16<U4>, FixedI16<U12>, 22);
cross_mul!(mul_u64f32_by_u64f60, FixedU64<U32>, FixedU64<U60>, 23);
cross_mul!(mul_i64f20_by_i64f50, FixedI64<U20>, FixedI64<U50>, 24);
cross_mul!(mul_u8f2_by_u8f7, FixedU8<U2>, FixedU8<U7>, 25);
cross_mul!(mul_i8f0_by_i8f8, FixedI8<U0>, FixedI8<U8>, 26);
cross_mul!(mul_u64f0_by_u64f64, FixedU64<U0>, FixedU64<U64>, 27);

/// Reference arithmetic for any format: exact value `num · 2^-den`, rounding by Euclidean
/// division, overflow by modular reduction (no shifts or masks, unlike the model).
mod reference {
    use convpipe::arith::fixed::{Format, Overflow, Round};

    pub fn round(num: i128, den: i32, to: Format) -> i128 {
        let s = den - to.frac as i32;
        let q = if s <= 0 {
            num * 2i128.pow((-s) as u32)
        } else {
            let d = 2i128.pow(s as u32);
            let (q, r) = (num.div_euclid(d), num.rem_euclid(d));
            match to.round {
                Round::Trn => q,
                Round::Rnd => q + (2 * r >= d) as i128,
                Round::RndConv => q + (2 * r > d || (2 * r == d && q.rem_euclid(2) == 1)) as i128,
            }
        };
        let (lo, hi) = (to.min_raw(), to.max_raw());
        match to.overflow {
            Overflow::Sat => q.clamp(lo, hi),
            Overflow::Wrap => (q - lo).rem_euclid(hi - lo + 1) + lo,
        }
    }
}

fn random_format(rng: &mut Rng) -> Format {
    let round = [Round::Trn, Round::Rnd, Round::RndConv][rng.below(3) as usize];
    let overflow = [Overflow::Wrap, Overflow::Sat][rng.below(2) as usize];
    Format {
        bits: 1 + rng.below(40) as u8,
        frac: rng.below(57) as i8 - 16,
        signed: rng.below(3) != 0,
        round,
        overflow,
    }
}

fn random_raw(rng: &mut Rng, f: Format) -> i128 {
    let w = word(rng, f.bits as u32);
    if f.signed {
        (((w << (64 - f.bits)) as i64) >> (64 - f.bits)) as i128
    } else {
        w as i128
    }
}

#[test]
fn formats_fixed_cannot_express_match_the_reference() {
    let mut rng = Rng(0xfeed);
    for case in 0..400 {
        let (fa, fb, fc) = (
            random_format(&mut rng),
            random_format(&mut rng),
            random_format(&mut rng),
        );
        let (a, b, c) = (
            Datapath::with_format("oracle_ref_a", fa).unwrap(),
            Datapath::with_format("oracle_ref_b", fb).unwrap(),
            Datapath::with_format("oracle_ref_c", fc).unwrap(),
        );
        let (da, db) = (fa.frac as i32, fb.frac as i32);
        for _ in 0..60 {
            let (ra, rb) = (random_raw(&mut rng, fa), random_raw(&mut rng, fb));
            let (x, y) = (Fx::from_raw(ra, a), Fx::from_raw(rb, b));
            let ctx = format!("case {case}: {fa} {ra} ∘ {fb} {rb}");
            // Common denominator for sums: the larger frac.
            let d = da.max(db);
            let (na, nb) = (
                ra * 2i128.pow((d - da) as u32),
                rb * 2i128.pow((d - db) as u32),
            );
            assert_eq!((x + y).raw(), reference::round(na + nb, d, fa), "add {ctx}");
            assert_eq!((x - y).raw(), reference::round(na - nb, d, fa), "sub {ctx}");
            assert_eq!(
                (x * y).raw(),
                reference::round(ra * rb, da + db, fa),
                "mul {ctx}"
            );
            assert_eq!(x.to(c).raw(), reference::round(ra, da, fc), "to {fc} {ctx}");
            let k = rng.below(40) as u32;
            assert_eq!(
                x.shr(k).raw(),
                reference::round(ra, da + k as i32, fa),
                "shr {k} {ctx}"
            );
            assert_eq!(
                x.shl(k).raw(),
                reference::round(ra, da - k as i32, fa),
                "shl {k} {ctx}"
            );
            assert_eq!(x.partial_cmp(&y), (na.partial_cmp(&nb)), "cmp {ctx}");
            // A float with up to 53 significant bits around the format's LSB.
            let m = (rng.next() >> (11 + rng.below(40))) as i128
                * if rng.below(2) == 0 { 1 } else { -1 };
            let e = rng.below(40) as i32 - 20 - da;
            let xf = m as f64 * 2f64.powi(e);
            assert_eq!(
                Fx::from_f64(xf, a).raw(),
                reference::round(m, -e, fa),
                "from_f64 {xf:e} {ctx}"
            );
        }
    }
}

/// `num · 2^-den` rounded into `to`'s LSB, before overflow handling (what the counters'
/// ranges record); `None` from 2^125 LSBs on (the model records those as ±∞).
fn rounded(num: i128, den: i32, to: Format) -> Option<i128> {
    let s = den - to.frac as i32;
    let q = if s <= 0 {
        num.checked_mul(2i128.checked_pow((-s) as u32)?)?
    } else {
        rounded_down(num, s as u32, to.round)
    };
    (q.unsigned_abs() < 1 << 125).then_some(q)
}

fn rounded_down(num: i128, s: u32, round: Round) -> i128 {
    let d = 2i128.pow(s);
    let (q, r) = (num.div_euclid(d), num.rem_euclid(d));
    match round {
        Round::Trn => q,
        Round::Rnd => q + (r >= d / 2) as i128,
        Round::RndConv => q + (r > d / 2 || (r == d / 2 && q.rem_euclid(2) == 1)) as i128,
    }
}

/// The expected counters of one datapath: every result formed, in order.
#[derive(Default)]
struct Expect {
    ops: u64,
    wraps: u64,
    sats: u64,
    range: Option<(i128, i128)>,
}

impl Expect {
    /// One result formed in format `f` from the exact value `num · 2^-den`: its raw word,
    /// `None` (and not counted) when the reference cannot hold it.
    fn result(&mut self, num: Option<i128>, den: i32, f: Format) -> Option<i128> {
        let q = rounded(num?, den, f)?;
        self.ops += 1;
        let (lo, hi) = self.range.unwrap_or((q, q));
        self.range = Some((lo.min(q), hi.max(q)));
        if (f.min_raw()..=f.max_raw()).contains(&q) {
            return Some(q);
        }
        Some(match f.overflow {
            Overflow::Sat => {
                self.sats += 1;
                q.clamp(f.min_raw(), f.max_raw())
            }
            Overflow::Wrap => {
                self.wraps += 1;
                (q - f.min_raw()).rem_euclid(f.max_raw() - f.min_raw() + 1) + f.min_raw()
            }
        })
    }
}

/// A wide format (33..=64 bits, where the fast `i64` paths and their edges are): every
/// mode, `frac` from −4 to 70 with 0, 1, 63, 64 and `bits` likely.
fn wide_format(rng: &mut Rng) -> Format {
    let round = [Round::Trn, Round::Rnd, Round::RndConv][rng.below(3) as usize];
    let overflow = [Overflow::Wrap, Overflow::Sat][rng.below(2) as usize];
    let bits = [33, 47, 48, 63, 64, 64][rng.below(6) as usize];
    let frac = match rng.below(6) {
        0 => 0,
        1 => 1,
        2 => [63, 64][rng.below(2) as usize],
        3 => bits as i8,
        _ => rng.below(75) as i8 - 4,
    };
    Format {
        bits,
        frac,
        signed: rng.below(4) != 0,
        round,
        overflow,
    }
}

/// A raw word of `f`: its limits, ±1, 0, or random.
fn wide_raw(rng: &mut Rng, f: Format) -> i128 {
    match rng.below(4) {
        0 => [
            f.min_raw(),
            f.max_raw(),
            0,
            1,
            -1,
            f.max_raw() - 1,
            f.min_raw() + 1,
        ][rng.below(7) as usize]
            .clamp(f.min_raw(), f.max_raw()),
        _ => random_raw(rng, f),
    }
}

/// The operations with fast paths (`+`, `-`, `*`, `neg`, `abs`, `shr`, constants,
/// comparisons) on wide formats against the reference, bit for bit, and the counters
/// (operations, wraps, saturations, ranges) they leave against the ones expected.
#[test]
fn wide_formats_and_their_counters_match_the_reference() {
    use convpipe::arith::stats;
    let mut rng = Rng(0x6464);
    for case in 0..300 {
        let (fa, fb) = (wide_format(&mut rng), wide_format(&mut rng));
        // Same format half the time (the fast paths), else another one, whose sums with
        // the first stay within the reference's i128.
        let near = (fa.frac as i32 - fb.frac as i32).abs() <= 56;
        let fb = if rng.below(2) == 0 || !near { fa } else { fb };
        let a = Datapath::with_format("oracle_wide_a", fa).unwrap();
        let b = Datapath::with_format("oracle_wide_b", fb).unwrap();
        let (da, db) = (fa.frac as i32, fb.frac as i32);
        stats::reset();
        let mut expect = Expect::default();
        for _ in 0..40 {
            let (ra, rb) = (wide_raw(&mut rng, fa), wide_raw(&mut rng, fb));
            let (x, y) = (Fx::from_bits(ra as u64, a), Fx::from_bits(rb as u64, b));
            assert_eq!((x.raw(), y.raw()), (ra, rb), "operands, case {case}");
            let ctx = format!("case {case}: {fa} {ra} ∘ {fb} {rb}");
            let d = da.max(db);
            let (na, nb) = (
                ra * 2i128.pow((d - da) as u32),
                rb * 2i128.pow((d - db) as u32),
            );
            if let Some(e) = expect.result(Some(na + nb), d, fa) {
                assert_eq!((x + y).raw(), e, "add {ctx}");
            }
            if let Some(e) = expect.result(Some(na - nb), d, fa) {
                assert_eq!((x - y).raw(), e, "sub {ctx}");
            }
            if let Some(e) = expect.result(ra.checked_mul(rb), da + db, fa) {
                assert_eq!((x * y).raw(), e, "mul {ctx}");
            }
            if let Some(e) = expect.result(Some(-ra), da, fa) {
                assert_eq!((-x).raw(), e, "neg {ctx}");
            }
            if let Some(e) = expect.result(Some(ra.abs()), da, fa) {
                assert_eq!(x.abs().raw(), e, "abs {ctx}");
            }
            let k = [0, 1, 2, 62, 63, 64, 65, rng.below(70) as u32][rng.below(8) as usize];
            if let Some(e) = expect.result(Some(ra), da + k as i32, fa) {
                assert_eq!(x.shr(k).raw(), e, "shr {k} {ctx}");
            }
            assert_eq!(x.partial_cmp(&y), na.partial_cmp(&nb), "cmp {ctx}");
            // A constant with its LSB 0..=11 bits above or 1..=66 bits below `a`'s LSB.
            let m = (rng.next() >> (11 + rng.below(50))) as i128
                * if rng.below(2) == 0 { 1 } else { -1 };
            let t = [0, 9, 10, 11, -1, -62, -63, -64, -66][rng.below(9) as usize];
            let xf = m as f64 * 2f64.powi(t - da);
            if let Some(e) = expect.result(Some(m), da - t, fa) {
                assert_eq!(Fx::from_f64(xf, a).raw(), e, "from_f64 {xf:e} {ctx}");
            }
            if let Some(e) = expect.result(Some(0), 0, fa) {
                assert_eq!(x.zero_like().raw(), e, "zero {ctx}");
            }
        }
        let st = stats::take();
        let c = st.get("oracle_wide_a").expect("counted");
        let (lo, hi) = expect.range.unwrap();
        assert_eq!(
            (c.ops, c.wraps, c.saturations, c.invalid),
            (expect.ops, expect.wraps, expect.sats, 0),
            "counts, case {case}: {fa} · {fb}"
        );
        let lsb = fa.lsb();
        assert_eq!(
            (c.min, c.max),
            (lo as f64 * lsb, hi as f64 * lsb),
            "range, case {case}: {fa} · {fb}"
        );
        assert!(st.get("oracle_wide_b").is_none(), "b formed no results");
    }
}
