//! Fixed-point formats: `{ bits, frac, signed, round, overflow }`, chosen at run time.
//!
//! A format says which integers a register holds and what they mean: a word of `bits`
//! bits (two's complement when `signed`) whose integer value `raw` stands for
//! `raw · 2^-frac`. `round` and `overflow` say how an exact result is brought into it
//! (see `docs/fixed-point.md` for the definitions and worked examples). The mode names are
//! the HLS ones hardware engineers know (`ap_fixed`'s `AP_TRN`, `AP_RND`, `AP_RND_CONV`,
//! `AP_WRAP`, `AP_SAT`).

use serde::{Deserialize, Serialize};
use std::fmt;

/// How an exact result with more fractional bits than the destination is rounded.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Round {
    /// Toward −∞ (drop the extra bits): the cheapest, and the HLS default.
    #[default]
    Trn,
    /// To nearest, exact halves toward +∞ (add half an LSB, then drop).
    Rnd,
    /// To nearest, exact halves to the even neighbour (unbiased).
    RndConv,
}

/// What happens when a rounded result does not fit the word.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Overflow {
    /// Keep the low `bits` bits (modular arithmetic): free in hardware, the HLS default.
    #[default]
    Wrap,
    /// Clamp to the nearest representable value.
    Sat,
}

/// A fixed-point format. Construct it literally or from TOML, then check it with
/// [`Format::validate`] (deserialisation validates by itself).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "FormatSpec")]
pub struct Format {
    /// Word width, 1..=64.
    pub bits: u8,
    /// Fractional bits: the LSB weighs `2^-frac`. May be negative (LSB above 1) or larger
    /// than `bits` (all bits below the binary point).
    pub frac: i8,
    /// Two's complement when true, unsigned otherwise.
    pub signed: bool,
    /// Rounding of results with more fractional bits.
    pub round: Round,
    /// Handling of results outside the range.
    pub overflow: Overflow,
}

/// The TOML form: `{ bits = 24, frac = 16, signed = true, round = "trn", overflow = "wrap" }`,
/// `signed`, `round` and `overflow` optional.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FormatSpec {
    bits: u8,
    frac: i8,
    #[serde(default = "default_signed")]
    signed: bool,
    #[serde(default)]
    round: Round,
    #[serde(default)]
    overflow: Overflow,
}

fn default_signed() -> bool {
    true
}

impl TryFrom<FormatSpec> for Format {
    type Error = FormatError;
    fn try_from(s: FormatSpec) -> Result<Self, FormatError> {
        let f = Format {
            bits: s.bits,
            frac: s.frac,
            signed: s.signed,
            round: s.round,
            overflow: s.overflow,
        };
        f.validate()?;
        Ok(f)
    }
}

/// Why a format or function-unit configuration is impossible; the message names the key.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum FormatError {
    /// `bits` outside 1..=64 (words are held in 64 bits, products in 128).
    #[error("bits = {0}: must be in 1..=64")]
    Bits(u8),
    /// A function-unit parameter outside its range.
    #[error("{key} = {value}: must be in {range}")]
    Param {
        /// The TOML key, e.g. `recip.table_bits`.
        key: &'static str,
        /// The rejected value.
        value: i64,
        /// The accepted range.
        range: &'static str,
    },
}

impl Format {
    /// A signed format with the default modes (`trn`, `wrap`).
    pub const fn signed(bits: u8, frac: i8) -> Self {
        Self {
            bits,
            frac,
            signed: true,
            round: Round::Trn,
            overflow: Overflow::Wrap,
        }
    }

    /// An unsigned format with the default modes (`trn`, `wrap`).
    pub const fn unsigned(bits: u8, frac: i8) -> Self {
        Self {
            signed: false,
            ..Self::signed(bits, frac)
        }
    }

    /// The same format with another rounding mode.
    pub const fn with_round(self, round: Round) -> Self {
        Self { round, ..self }
    }

    /// The same format with another overflow mode.
    pub const fn with_overflow(self, overflow: Overflow) -> Self {
        Self { overflow, ..self }
    }

    /// Checks that the format can exist.
    pub fn validate(&self) -> Result<(), FormatError> {
        if !(1..=64).contains(&self.bits) {
            return Err(FormatError::Bits(self.bits));
        }
        Ok(())
    }

    /// Integer bits including the sign bit (`bits - frac`), as `ap_fixed<W, I>` counts them.
    pub const fn int_bits(&self) -> i32 {
        self.bits as i32 - self.frac as i32
    }

    /// The smallest raw integer of the word.
    pub const fn min_raw(&self) -> i128 {
        if self.signed {
            -(1i128 << (self.bits - 1))
        } else {
            0
        }
    }

    /// The largest raw integer of the word.
    pub const fn max_raw(&self) -> i128 {
        if self.signed {
            (1i128 << (self.bits - 1)) - 1
        } else {
            (1i128 << self.bits) - 1
        }
    }

    /// The weight of one LSB, `2^-frac`.
    pub fn lsb(&self) -> f64 {
        pow2(-(self.frac as i32))
    }

    /// The smallest value, `min_raw · 2^-frac`.
    pub fn min_value(&self) -> f64 {
        self.min_raw() as f64 * self.lsb()
    }

    /// The largest value, `max_raw · 2^-frac`.
    pub fn max_value(&self) -> f64 {
        self.max_raw() as f64 * self.lsb()
    }
}

/// `2^e` exactly, for the exponents formats and shifts produce (normal range of f64).
#[inline]
pub(crate) fn pow2(e: i32) -> f64 {
    let e = e.clamp(-1022, 1023);
    f64::from_bits(((e + 1023) as u64) << 52)
}

impl fmt::Display for Format {
    /// `s24.16` (signed, 24 bits, 16 fractional), then any non-default mode: `s24.16 rnd sat`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s = if self.signed { 's' } else { 'u' };
        write!(f, "{s}{}.{}", self.bits, self.frac)?;
        match self.round {
            Round::Trn => {}
            Round::Rnd => write!(f, " rnd")?,
            Round::RndConv => write!(f, " rnd_conv")?,
        }
        if self.overflow == Overflow::Sat {
            write!(f, " sat")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn toml_table_parses_with_defaults() {
        let f: Format = toml::from_str("bits = 24\nfrac = 16").unwrap();
        assert_eq!(f, Format::signed(24, 16));
        let f: Format = toml::from_str(
            "bits = 8\nfrac = -2\nsigned = false\nround = \"rnd_conv\"\noverflow = \"sat\"",
        )
        .unwrap();
        assert_eq!(
            f,
            Format::unsigned(8, -2)
                .with_round(Round::RndConv)
                .with_overflow(Overflow::Sat)
        );
    }

    #[test]
    fn unknown_keys_and_impossible_formats_are_errors_naming_the_key() {
        let e = toml::from_str::<Format>("bits = 24\nfrac = 16\nfrc = 3").unwrap_err();
        assert!(e.to_string().contains("frc"), "{e}");
        let e = toml::from_str::<Format>("bits = 65\nfrac = 16").unwrap_err();
        assert!(e.to_string().contains("bits = 65"), "{e}");
        let e = toml::from_str::<Format>("bits = 0\nfrac = 0").unwrap_err();
        assert!(e.to_string().contains("bits = 0"), "{e}");
        let e = toml::from_str::<Format>("bits = 8\nfrac = 0\nround = \"nearest\"").unwrap_err();
        assert!(e.to_string().contains("nearest"), "{e}");
    }

    #[test]
    fn ranges_follow_the_word() {
        let f = Format::signed(8, 4);
        assert_eq!((f.min_raw(), f.max_raw()), (-128, 127));
        assert_eq!((f.min_value(), f.max_value()), (-8.0, 7.9375));
        let u = Format::unsigned(64, 0);
        assert_eq!(u.max_raw(), u64::MAX as i128);
        assert_eq!(Format::signed(1, 0).min_raw(), -1);
        assert_eq!(Format::signed(16, 20).lsb(), 2f64.powi(-20));
        assert_eq!(Format::signed(24, 16).int_bits(), 8);
    }

    #[test]
    fn display_is_compact() {
        assert_eq!(Format::signed(24, 16).to_string(), "s24.16");
        let f = Format::unsigned(8, -2)
            .with_round(Round::Rnd)
            .with_overflow(Overflow::Sat);
        assert_eq!(f.to_string(), "u8.-2 rnd sat");
    }
}
