//! Function units: reciprocal, reciprocal square root (and square root), atan2, as exact
//! integer algorithms whose table sizes and iteration counts are parameters.
//!
//! Each unit has a normalised integer *kernel* (what the RTL implements and test vectors
//! exercise) and a configuration ([`FunctionUnits`], from the `hw_model` TOML). The
//! fixed-point wrapper in [`super::fixed`] normalises the operand by its leading-zero
//! count, calls the kernel and rounds the kernel's result into the unit's output format.
//! Internal words are fixed at 62 fractional bits (60 for CORDIC), so the parameters
//! alone decide the algorithmic error; the output format adds its own rounding.
//! Tables are computed with integer arithmetic only (no float), so every platform gets
//! the same ROM contents.

use super::format::{Format, FormatError};
use serde::{Deserialize, Serialize};
use std::hint::select_unpredictable;
use std::sync::OnceLock;

/// Fractional bits of the reciprocal and reciprocal-square-root kernels' results.
pub const KERNEL_FRAC: u32 = 62;
/// Fractional bits of the CORDIC datapath: its inputs' scale and its angle's LSB.
pub const CORDIC_FRAC: u32 = 60;

/// The function-unit parameters of one datapath (TOML table `[function_units]` or the like).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "FunctionUnitsSpec")]
pub struct FunctionUnits {
    /// `1/x`, also used by division (`a / b = a · recip(b)`).
    pub recip: RecipUnit,
    /// `sqrt(x)` and `1/sqrt(x)`, one reciprocal-square-root kernel.
    pub sqrt: SqrtUnit,
    /// `atan2(y, x)` by CORDIC vectoring.
    pub atan2: Atan2Unit,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields, default)]
#[derive(Default)]
struct FunctionUnitsSpec {
    recip: RecipUnit,
    sqrt: SqrtUnit,
    atan2: Atan2Unit,
}

impl TryFrom<FunctionUnitsSpec> for FunctionUnits {
    type Error = FormatError;
    fn try_from(s: FunctionUnitsSpec) -> Result<Self, FormatError> {
        let u = FunctionUnits {
            recip: s.recip,
            sqrt: s.sqrt,
            atan2: s.atan2,
        };
        u.validate()?;
        Ok(u)
    }
}

/// Reciprocal: a table indexed by the `table_bits` bits after the leading one, then
/// Newton–Raphson steps `y ← y (2 − d y)`, each squaring the relative error.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RecipUnit {
    /// Table address bits (2^table_bits words of table_bits + 5 bits), 1..=16.
    pub table_bits: u8,
    /// Newton–Raphson iterations, 0..=4.
    pub iterations: u8,
    /// Output format; the operand's format when absent.
    pub out: Option<Format>,
}

/// Reciprocal square root: a table over `d ∈ [1/4, 1)` addressed by its top
/// `table_bits` bits, then Newton–Raphson steps `r ← r (3 − d r²) / 2`; `sqrt(d) = d · r`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SqrtUnit {
    /// Table address bits (3/4 · 2^table_bits words of table_bits + 5 bits), 2..=16.
    pub table_bits: u8,
    /// Newton–Raphson iterations, 0..=4.
    pub iterations: u8,
    /// Output format; the operand's format when absent.
    pub out: Option<Format>,
}

/// Four-quadrant arctangent: quadrant pre-rotation, then CORDIC vectoring steps.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Atan2Unit {
    /// CORDIC iterations, 1..=60; each adds about one bit.
    pub iterations: u8,
    /// Rotations per pipeline register stage of the RTL (0: a combinational datapath),
    /// 0..=60: the unit has [`Atan2Unit::stages`] register stages. The results do not
    /// depend on it; the clock and the latency do (docs/hardware.md, "Function units").
    pub stage_iterations: u8,
    /// Output format (radians); the `y` operand's format when absent.
    pub out: Option<Format>,
}

impl Default for RecipUnit {
    fn default() -> Self {
        Self {
            table_bits: 8,
            iterations: 2,
            out: None,
        }
    }
}

impl Default for SqrtUnit {
    fn default() -> Self {
        Self {
            table_bits: 8,
            iterations: 2,
            out: None,
        }
    }
}

impl Default for Atan2Unit {
    fn default() -> Self {
        Self {
            iterations: 40,
            stage_iterations: 8,
            out: None,
        }
    }
}

fn check(key: &'static str, v: u8, lo: u8, hi: u8, range: &'static str) -> Result<(), FormatError> {
    if (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(FormatError::Param {
            key,
            value: v as i64,
            range,
        })
    }
}

impl FunctionUnits {
    /// Checks every parameter and output format.
    pub fn validate(&self) -> Result<(), FormatError> {
        check("recip.table_bits", self.recip.table_bits, 1, 16, "1..=16")?;
        check("recip.iterations", self.recip.iterations, 0, 4, "0..=4")?;
        check("sqrt.table_bits", self.sqrt.table_bits, 2, 16, "2..=16")?;
        check("sqrt.iterations", self.sqrt.iterations, 0, 4, "0..=4")?;
        check("atan2.iterations", self.atan2.iterations, 1, 60, "1..=60")?;
        check(
            "atan2.stage_iterations",
            self.atan2.stage_iterations,
            0,
            60,
            "0..=60",
        )?;
        for f in [self.recip.out, self.sqrt.out, self.atan2.out]
            .into_iter()
            .flatten()
        {
            f.validate()?;
        }
        Ok(())
    }

    /// The same parameters with every output format cleared: what a unit's output
    /// datapath computes with (its results stay in its own format).
    pub fn without_outputs(mut self) -> Self {
        self.recip.out = None;
        self.sqrt.out = None;
        self.atan2.out = None;
        self
    }
}

/// Table words carry this many fractional bits beyond the address bits.
const TABLE_EXTRA: u32 = 4;

impl RecipUnit {
    /// A documented bound on the kernel's relative error, `|y·d − 1|`, before the output
    /// format's rounding: the table's `1.0625 · 2^-(t+1)`, squared by each iteration,
    /// plus `2^-59` per iteration for the internal truncations.
    pub fn error_bound(&self) -> f64 {
        let mut e = 1.0625 * 2f64.powi(-(self.table_bits as i32 + 1));
        for _ in 0..self.iterations {
            e = e * e + 2f64.powi(-59);
        }
        e.max(2f64.powi(-59))
    }

    /// The reciprocal kernel ready to run (its table built once per process).
    pub fn build(&self) -> RecipKernel {
        let t = self.table_bits as u32;
        RecipKernel {
            table: recip_table(t),
            t,
            iterations: self.iterations as u32,
        }
    }
}

impl SqrtUnit {
    /// A documented bound on the kernel's relative error `|r·sqrt(d) − 1|` (and of
    /// `d·r` against `sqrt(d)`), before output rounding: the table's `1.07 · 2^-t`,
    /// then `ε ← 1.5 ε² + 0.5 ε³ + 2^-59` per iteration.
    pub fn error_bound(&self) -> f64 {
        let mut e = 1.07 * 2f64.powi(-(self.table_bits as i32));
        for _ in 0..self.iterations {
            e = 1.5 * e * e + 0.5 * e * e * e + 2f64.powi(-59);
        }
        e.max(2f64.powi(-58))
    }

    /// The reciprocal-square-root kernel ready to run.
    pub fn build(&self) -> RsqrtKernel {
        let t = self.table_bits as u32;
        RsqrtKernel {
            table: rsqrt_table(t),
            t,
            iterations: self.iterations as u32,
        }
    }
}

impl Atan2Unit {
    /// Register stages of the RTL's datapath: one after the quadrant pre-rotation and one
    /// after every `stage_iterations` rotations (0 for a combinational datapath). The
    /// unit's latency is at least this plus its output register.
    pub fn stages(&self) -> u32 {
        match self.stage_iterations {
            0 => 0,
            k => 1 + u32::from(self.iterations).div_ceil(u32::from(k)),
        }
    }

    /// A documented bound on the kernel's absolute error in radians, before output
    /// rounding: the CORDIC residual `atan(2^-(n-1))` plus `n · 2^-57` for truncations.
    pub fn error_bound(&self) -> f64 {
        let n = self.iterations as i32;
        2f64.powi(-(n - 1)).atan() + n as f64 * 2f64.powi(-57)
    }

    /// The CORDIC kernel ready to run.
    pub fn build(&self) -> CordicKernel {
        CordicKernel {
            angles: &cordic_angles()[..self.iterations as usize],
        }
    }
}

/// The reciprocal kernel of a configured unit.
#[derive(Clone, Copy, Debug)]
pub struct RecipKernel {
    table: &'static [u64],
    t: u32,
    iterations: u32,
}

impl RecipKernel {
    /// `y ≈ 1/d` with `d = m / 2^64 ∈ [1/2, 1)` (so `m ≥ 2^63`), `y` at
    /// [`KERNEL_FRAC`] fractional bits, `y ≤ 2^63`. Every step truncates.
    #[inline]
    pub fn eval(&self, m: u64) -> u64 {
        debug_assert!(m >> 63 == 1);
        let idx = ((m << 1) >> (64 - self.t)) as usize;
        // Every word fits 64 bits: `y ≤ 1/d + 2^-61 < 2^63 + 4`, so `d·y < 2` and
        // `0 < c ≤ 2^63` (`tests::kernels_match_their_128_bit_forms` checks it).
        let mut y = self.table[idx];
        for _ in 0..self.iterations {
            let e = ((m as u128 * y as u128) >> 64) as u64; // d·y, 62 fractional bits
            let c = (2u64 << KERNEL_FRAC) - e; // 2 − d·y
            y = ((y as u128 * c as u128) >> KERNEL_FRAC) as u64;
        }
        y
    }

    /// The table words (ROM contents), at [`KERNEL_FRAC`] fractional bits.
    pub fn table(&self) -> &'static [u64] {
        self.table
    }
}

/// The reciprocal-square-root kernel of a configured unit.
#[derive(Clone, Copy, Debug)]
pub struct RsqrtKernel {
    table: &'static [u64],
    t: u32,
    iterations: u32,
}

impl RsqrtKernel {
    /// `r ≈ 1/sqrt(d)` with `d = dm / 2^65 ∈ [1/4, 1)` (so `2^63 ≤ dm < 2^65`), `r` at
    /// [`KERNEL_FRAC`] fractional bits. Every step truncates.
    #[inline]
    pub fn eval(&self, dm: u128) -> u64 {
        debug_assert!((1u128 << 63..1u128 << 65).contains(&dm));
        let idx = (dm >> (65 - self.t)) as usize - (1usize << (self.t - 2));
        // `r` and `c` fit 64 bits (`r ≲ 2^63`, `c ≤ 3·2^62`); `dm` has 65, so `dm · r2`
        // is a 64×64 product plus `r2` shifted up when bit 64 of `dm` is set.
        let mut r = self.table[idx];
        for _ in 0..self.iterations {
            let r2 = ((r as u128 * r as u128) >> 64) as u64; // r², 60 fractional bits
            let dr2 = mul_65(dm, r2) >> 63; // d·r², 62 fractional bits
            let c = (3u128 << KERNEL_FRAC).saturating_sub(dr2) as u64; // 3 − d·r²
            r = ((r as u128 * c as u128) >> (KERNEL_FRAC + 1)) as u64; // r (3 − d r²) / 2
        }
        r
    }

    /// `sqrt(d) ≈ d · r` for the same `dm`, at [`KERNEL_FRAC`] fractional bits.
    #[inline]
    pub fn eval_sqrt(&self, dm: u128) -> u64 {
        let r = self.eval(dm);
        (mul_65(dm, r) >> 65) as u64
    }

    /// The table words (ROM contents, addresses from `2^(t-2)`), at [`KERNEL_FRAC`]
    /// fractional bits.
    pub fn table(&self) -> &'static [u64] {
        self.table
    }
}

/// `a · b` for `a < 2^65`, wrapping at 2^128 as a `u128` product does.
#[inline(always)]
fn mul_65(a: u128, b: u64) -> u128 {
    let lo = a as u64 as u128 * b as u128;
    if a >> 64 != 0 {
        lo.wrapping_add((b as u128) << 64)
    } else {
        lo
    }
}

/// The CORDIC kernel of a configured unit.
#[derive(Clone, Copy, Debug)]
pub struct CordicKernel {
    angles: &'static [i64],
}

impl CordicKernel {
    /// `atan2(y, x)` of integers with `|x|, |y| ≤ 2^60` at [`CORDIC_FRAC`] fractional
    /// bits, clamped to `[−π, π]`; `atan2(0, 0) = 0`. For `x < 0` the vector is first
    /// turned by ∓π/2 into the right half-plane.
    #[inline]
    pub fn eval(&self, y: i64, x: i64) -> i64 {
        if x == 0 && y == 0 {
            return 0;
        }
        let c = consts();
        let (mut x, mut y, mut z) = if x >= 0 {
            (x, y, 0)
        } else if y >= 0 {
            (y, -x, c.half_pi)
        } else {
            (-y, x, -c.half_pi)
        };
        for (i, &a) in self.angles.iter().enumerate() {
            // Rotate toward y = 0: by +a when y ≥ 0, by −a otherwise. Both rotations are
            // formed and one selected without a branch (the direction is a coin toss to a
            // branch predictor), so each step waits only on the sign of `y`.
            let neg = y < 0;
            let (dx, dy) = (y >> i, x >> i);
            x = select_unpredictable(neg, x - dx, x + dx);
            y = select_unpredictable(neg, y + dy, y - dy);
            z = select_unpredictable(neg, z - a, z + a);
        }
        z.clamp(-c.pi, c.pi)
    }

    /// The angle table `atan(2^-i)` (ROM contents), at [`CORDIC_FRAC`] fractional bits.
    pub fn angles(&self) -> &'static [i64] {
        self.angles
    }
}

/// `round(n / d)` for positive integers.
fn div_round(n: u128, d: u128) -> u128 {
    (2 * n + d) / (2 * d)
}

/// Entry `i` is `1 / mid_i` for the midpoint `mid_i` of `[1/2 + i·2^-(t+1), …)`, rounded
/// to `t + 4` fractional bits, then placed at [`KERNEL_FRAC`].
fn build_recip_table(t: u32) -> Box<[u64]> {
    let w = t + TABLE_EXTRA;
    (0..1u128 << t)
        .map(|i| {
            // mid = (2^(t+1) + 2i + 1) / 2^(t+2)
            let e = div_round(1u128 << (w + t + 2), (1u128 << (t + 1)) + 2 * i + 1);
            (e << (KERNEL_FRAC - w)) as u64
        })
        .collect()
}

/// Entry for address `i ∈ [2^(t-2), 2^t)` is `1 / sqrt(mid_i)` with
/// `mid_i = (2i + 1) / 2^(t+1)`, rounded to `t + 4` fractional bits via an integer square
/// root, then placed at [`KERNEL_FRAC`].
fn build_rsqrt_table(t: u32) -> Box<[u64]> {
    let w = t + TABLE_EXTRA;
    (1u64 << (t - 2)..1u64 << t)
        .map(|i| {
            // 2^w / sqrt(mid) = sqrt(z), z = 2^(2w + t + 1) / (2i + 1); round(sqrt z) =
            // (floor(sqrt(floor(4z))) + 1) / 2.
            let z4 = (1u64 << (2 * w + t + 3)) / (2 * i + 1);
            let e = (z4.isqrt() + 1) >> 1;
            e << (KERNEL_FRAC - w)
        })
        .collect()
}

static RECIP_TABLES: [OnceLock<Box<[u64]>>; 17] = [const { OnceLock::new() }; 17];
static RSQRT_TABLES: [OnceLock<Box<[u64]>>; 17] = [const { OnceLock::new() }; 17];

fn recip_table(t: u32) -> &'static [u64] {
    RECIP_TABLES[t as usize].get_or_init(|| build_recip_table(t))
}

fn rsqrt_table(t: u32) -> &'static [u64] {
    RSQRT_TABLES[t as usize].get_or_init(|| build_rsqrt_table(t))
}

/// `atan(1/n) · 2^120` by its alternating series, in integers (each term truncated).
fn atan_inv_120(n: i128) -> i128 {
    let mut p = (1i128 << 120) / n;
    let (mut sum, mut k) = (0i128, 0i128);
    while p != 0 {
        let term = p / (2 * k + 1);
        sum += if k % 2 == 0 { term } else { -term };
        p /= n * n;
        k += 1;
    }
    sum
}

/// `v · 2^-60`, rounded to nearest.
fn from_120(v: i128) -> i64 {
    ((v + (1i128 << 59)) >> 60) as i64
}

/// π and π/2 at [`CORDIC_FRAC`] fractional bits.
struct Consts {
    pi: i64,
    half_pi: i64,
}

fn pi_120() -> i128 {
    // Machin: π = 16 atan(1/5) − 4 atan(1/239).
    16 * atan_inv_120(5) - 4 * atan_inv_120(239)
}

fn consts() -> &'static Consts {
    static C: OnceLock<Consts> = OnceLock::new();
    C.get_or_init(|| {
        let pi = pi_120();
        Consts {
            pi: from_120(pi),
            half_pi: from_120(pi / 2),
        }
    })
}

/// `atan(2^-i)` for `i < 60` at [`CORDIC_FRAC`] fractional bits.
fn cordic_angles() -> &'static [i64] {
    static A: OnceLock<Box<[i64]>> = OnceLock::new();
    A.get_or_init(|| {
        (0..60)
            .map(|i| {
                if i == 0 {
                    from_120(pi_120() / 4)
                } else {
                    from_120(atan_inv_120(1i128 << i))
                }
            })
            .collect()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constants_are_right_to_the_last_float_bit() {
        let c = consts();
        let lsb = 2f64.powi(-(CORDIC_FRAC as i32));
        assert!((c.pi as f64 * lsb - std::f64::consts::PI).abs() < 1e-15);
        assert!((c.half_pi as f64 * lsb - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
        for (i, &a) in cordic_angles().iter().enumerate() {
            let exact = 2f64.powi(-(i as i32)).atan();
            assert!(
                (a as f64 * lsb - exact).abs() <= exact * 1e-15 + lsb,
                "i={i}"
            );
        }
    }

    #[test]
    fn tables_approximate_their_midpoints() {
        for t in [1, 4, 8] {
            let tab = recip_table(t);
            assert_eq!(tab.len(), 1 << t);
            for (i, &e) in tab.iter().enumerate() {
                let mid = 0.5 + (i as f64 + 0.5) * 2f64.powi(-(t as i32 + 1));
                let y = e as f64 * 2f64.powi(-62);
                assert!(
                    (y * mid - 1.0).abs() <= 2f64.powi(-(t as i32 + 4)),
                    "t={t} i={i}"
                );
            }
        }
        for t in [2, 5, 9] {
            let tab = rsqrt_table(t);
            assert_eq!(tab.len(), 3 << (t - 2));
            for (j, &e) in tab.iter().enumerate() {
                let i = j + (1 << (t - 2));
                let mid = (2.0 * i as f64 + 1.0) * 2f64.powi(-(t as i32 + 1));
                let r = e as f64 * 2f64.powi(-62);
                assert!(
                    (r * mid.sqrt() - 1.0).abs() <= 2f64.powi(-(t as i32 + 4)),
                    "t={t} i={i}"
                );
            }
        }
    }

    /// The kernels as first written, every word a `u128`.
    fn recip_128(k: &RecipKernel, m: u64) -> u64 {
        let idx = ((m << 1) >> (64 - k.t)) as usize;
        let mut y = k.table[idx] as u128;
        for _ in 0..k.iterations {
            let e = (m as u128 * y) >> 64;
            let c = (2u128 << KERNEL_FRAC) - e;
            y = (y * c) >> KERNEL_FRAC;
        }
        y as u64
    }

    fn rsqrt_128(k: &RsqrtKernel, dm: u128) -> (u64, u64) {
        let idx = (dm >> (65 - k.t)) as usize - (1usize << (k.t - 2));
        let mut r = k.table[idx] as u128;
        for _ in 0..k.iterations {
            let r2 = (r * r) >> 64;
            let dr2 = (dm * r2) >> 63;
            let c = (3u128 << KERNEL_FRAC).saturating_sub(dr2);
            r = (r * c) >> (KERNEL_FRAC + 1);
        }
        (r as u64, ((dm * r) >> 65) as u64)
    }

    #[test]
    fn kernels_match_their_128_bit_forms() {
        let mut state = 0x0123_4567_89ab_cdefu64;
        let mut next = move || {
            state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = state;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^ (z >> 31)
        };
        for t in 1..=16u8 {
            for iterations in 0..=4u8 {
                let rk = RecipUnit {
                    table_bits: t,
                    iterations,
                    out: None,
                }
                .build();
                // Both ends of every table interval, and random mantissas.
                let step = 1u64 << (63 - t as u32);
                let ends = (0..1u64 << t).flat_map(|i| {
                    let a = (1u64 << 63) + i * step;
                    [a, a + step - 1]
                });
                for m in ends.chain((0..2000).map(|_| next() | 1 << 63)) {
                    assert_eq!(
                        rk.eval(m),
                        recip_128(&rk, m),
                        "t={t} n={iterations} m={m:#x}"
                    );
                }
                if t < 2 {
                    continue;
                }
                let sk = SqrtUnit {
                    table_bits: t,
                    iterations,
                    out: None,
                }
                .build();
                let step = 1u128 << (65 - t as u32);
                let ends = (1u128 << (t - 2)..1u128 << t).flat_map(|i| {
                    let a = i * step;
                    [a, a + step - 1]
                });
                let random = (0..2000).map(|_| {
                    let w = (next() as u128) << 1 | (next() & 1) as u128;
                    w.max(1 << 63)
                });
                for dm in ends.chain(random) {
                    assert_eq!(
                        (sk.eval(dm), sk.eval_sqrt(dm)),
                        rsqrt_128(&sk, dm),
                        "t={t} n={iterations} dm={dm:#x}"
                    );
                }
            }
        }
    }

    #[test]
    fn parameters_out_of_range_are_errors_naming_the_key() {
        let e = toml::from_str::<FunctionUnits>("recip = { table_bits = 20 }").unwrap_err();
        assert!(e.to_string().contains("recip.table_bits = 20"), "{e}");
        let e = toml::from_str::<FunctionUnits>("atan2 = { iterations = 0 }").unwrap_err();
        assert!(e.to_string().contains("atan2.iterations = 0"), "{e}");
        let e = toml::from_str::<FunctionUnits>("sqrt = { tablebits = 3 }").unwrap_err();
        assert!(e.to_string().contains("tablebits"), "{e}");
        let e = toml::from_str::<FunctionUnits>("cbrt = { iterations = 3 }").unwrap_err();
        assert!(e.to_string().contains("cbrt"), "{e}");
        let u: FunctionUnits = toml::from_str(
            "recip = { table_bits = 6, iterations = 1, out = { bits = 32, frac = 20 } }",
        )
        .unwrap();
        assert_eq!(u.recip.table_bits, 6);
        assert_eq!(u.recip.out, Some(Format::signed(32, 20)));
        assert_eq!(u.sqrt, SqrtUnit::default());
    }
}
