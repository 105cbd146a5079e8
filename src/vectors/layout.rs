//! Packing of one transaction into one wide word: fields listed most significant first,
//! each at a bit offset from the LSB, written as fixed-width hex that `$readmemh` reads
//! as it is.

use crate::arith::fixed::Format;
use serde::Serialize;

/// What a field's bits mean.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// A fixed-point word of the field's `format` (two's complement when signed).
    Fixed,
    /// An unsigned integer (tile or pixel coordinate, index, count, mask).
    Uint,
    /// One bit.
    Flag,
}

/// One field of a word.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Field {
    /// The field's name in the manifest and the benches (`depth_lo`, `coef3`, ...).
    pub name: String,
    /// Bit offset of the field's LSB from the word's LSB.
    pub offset: u32,
    /// Width in bits.
    pub width: u32,
    /// How the bits are read: fixed point, unsigned integer or flag.
    pub kind: Kind,
    /// The fixed-point format of a `Fixed` field.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub format: Option<Format>,
    /// The format written compactly (`s48.40 sat`), for people reading the manifest.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub format_text: Option<String>,
}

/// The fields of one word, most significant first, tiling bits `word_bits - 1 .. 0`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Layout {
    fields: Vec<Field>,
}

impl Layout {
    /// An empty layout; fields are appended below the ones already there.
    pub fn new() -> Self {
        Self::default()
    }

    fn push(&mut self, name: String, width: u32, kind: Kind, format: Option<Format>) {
        assert!((1..=64).contains(&width), "field {name}: width {width}");
        for f in &mut self.fields {
            f.offset += width;
        }
        self.fields.push(Field {
            name,
            offset: 0,
            width,
            kind,
            format_text: format.map(|f| f.to_string()),
            format,
        });
    }

    /// An unsigned integer field of `width` bits.
    pub fn uint(&mut self, name: impl Into<String>, width: u32) -> &mut Self {
        self.push(name.into(), width, Kind::Uint, None);
        self
    }

    /// A one-bit field.
    pub fn flag(&mut self, name: impl Into<String>) -> &mut Self {
        self.push(name.into(), 1, Kind::Flag, None);
        self
    }

    /// A fixed-point field as wide as its format.
    pub fn fixed(&mut self, name: impl Into<String>, format: Format) -> &mut Self {
        self.push(name.into(), format.bits as u32, Kind::Fixed, Some(format));
        self
    }

    /// The fields, most significant first.
    pub fn fields(&self) -> &[Field] {
        &self.fields
    }

    /// Total width: the sum of the field widths.
    pub fn word_bits(&self) -> u32 {
        self.fields.iter().map(|f| f.width).sum()
    }

    /// Hex digits per line: the word, zero-extended to a whole number of digits.
    pub fn hex_digits(&self) -> u32 {
        self.word_bits().div_ceil(4).max(1)
    }

    /// Pack one transaction's field values (in field order; each holds the field's low
    /// `width` bits) into a hex line of [`Self::hex_digits`] digits, most significant first.
    pub fn hex(&self, values: &[u64], out: &mut String) {
        debug_assert_eq!(values.len(), self.fields.len());
        let digits = self.hex_digits() as usize;
        let mut limbs = vec![0u64; (digits * 4).div_ceil(64)];
        for (f, &v) in self.fields.iter().zip(values) {
            let v = if f.width == 64 {
                v
            } else {
                v & ((1u64 << f.width) - 1)
            };
            let (limb, bit) = ((f.offset / 64) as usize, f.offset % 64);
            limbs[limb] |= v << bit;
            if bit + f.width > 64 {
                limbs[limb + 1] |= v >> (64 - bit);
            }
        }
        for d in (0..digits).rev() {
            let nib = (limbs[d / 16] >> ((d % 16) * 4)) & 0xf;
            out.push(char::from_digit(nib as u32, 16).unwrap_or('0'));
        }
    }
}

/// Bits needed to hold every integer in `0..=max` (at least 1).
pub fn bits_for(max: u64) -> u32 {
    (64 - max.leading_zeros()).max(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fields_tile_the_word_msb_first() {
        let f = Format::signed(12, 4);
        let mut l = Layout::new();
        l.uint("a", 3).flag("b").fixed("c", f);
        let offs: Vec<(u32, u32)> = l.fields().iter().map(|f| (f.offset, f.width)).collect();
        assert_eq!(offs, vec![(13, 3), (12, 1), (0, 12)]);
        assert_eq!(l.word_bits(), 16);
        let mut s = String::new();
        // a = 0b101, b = 1, c = -1 (all ones in 12 bits).
        l.hex(&[5, 1, u64::MAX], &mut s);
        assert_eq!(s, "bfff");
    }

    #[test]
    fn fields_straddling_limbs_keep_their_bits() {
        let mut l = Layout::new();
        l.uint("hi", 7).uint("mid", 64).uint("lo", 60);
        let mut s = String::new();
        l.hex(&[0x55, 0x0123_4567_89ab_cdef, 0xfff_ffff_ffff_fff0], &mut s);
        assert_eq!(l.hex_digits(), 33);
        // 131 bits: 0x55 over 7 bits, then the 64-bit word, then 60 bits.
        let want = (0x55u128 << 124) | (0x0123_4567_89ab_cdefu128 << 60) | 0xfff_ffff_ffff_fff0u128;
        // The top digit holds bits 128..131: (0x55 << 124) >> 128 = 0x5.
        assert_eq!(&s[..1], "5");
        assert_eq!(&s[1..], format!("{:032x}", want));
        assert_eq!(bits_for(0), 1);
        assert_eq!(bits_for(1), 1);
        assert_eq!(bits_for(2), 2);
        assert_eq!(bits_for(63), 6);
        assert_eq!(bits_for(64), 7);
    }
}
