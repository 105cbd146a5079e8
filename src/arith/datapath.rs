//! Datapaths: a named format with its function units, as the handle every [`Fx`] carries.
//!
//! Design (why a leaked `&'static`): a fixed-point value must know its format, its
//! function-unit parameters and which counters to bump, on every operation, on every
//! rayon worker, at the cost of one pointer. [`Datapath::new`] builds the description once
//! at configuration time and interns it in a process-wide registry (same name, format and
//! units give the same handle, so repeated renders and sweeps do not grow memory without
//! bound); the description is immutable and `'static`, so every thread reads the same
//! configuration with no lock, no thread-local install step and no reference counting.
//! Results therefore cannot depend on which thread computes them.
//!
//! [`Fx`]: super::fixed::Fx

use super::counters::{self, Slot};
use super::format::{Format, FormatError, Round};
use super::funits::{CordicKernel, FunctionUnits, RecipKernel, RsqrtKernel};
use std::fmt;
use std::sync::Mutex;

/// A configured datapath (`coefficients`, `field`, …): the format its registers share
/// and the function units it owns. Cheap to copy (one pointer); compare by identity.
#[derive(Clone, Copy)]
pub struct Datapath(&'static Info);

/// Everything an operation needs, precomputed.
pub(crate) struct Info {
    pub name: String,
    pub id: u32,
    /// Where this thread's counter of `id` is (see [`Slot`]).
    pub slot: Slot,
    pub format: Format,
    pub units: FunctionUnits,
    pub frac: i32,
    pub lo: i128,
    pub hi: i128,
    /// `lo` and `hi` as `i64`, for the fast paths (not for an unsigned 64-bit word).
    pub lo64: i64,
    pub hi64: i64,
    /// Unsigned 64-bit word: `raw` holds the bit pattern, read it as `u64`.
    pub u64word: bool,
    /// The fast paths may round into this format: its word is held in an `i64` and it
    /// rounds by `trn` or `rnd` (each fast path still checks its operands).
    pub fast: bool,
    /// `fast` and rounding by `trn` (every default format), as a mask (all ones or 0),
    /// to AND with a right operand's `mul_shift`: the product's fast path.
    pub trn_mask: u32,
    /// Added to a right shift's result when its first dropped bit is set: 1 for `rnd`,
    /// 0 for `trn` (what `fast` formats need).
    pub rnd_bit: u64,
    /// As the right operand of a product: the bits its fast path rounds off (`frac`),
    /// or 0 when that path does not apply (`frac` outside 1..=63, unsigned 64-bit word).
    pub mul_shift: u32,
    pub recip: RecipKernel,
    pub rsqrt: RsqrtKernel,
    pub cordic: CordicKernel,
    pub recip_out: Option<Datapath>,
    pub sqrt_out: Option<Datapath>,
    pub atan2_out: Option<Datapath>,
}

static REGISTRY: Mutex<Vec<&'static Info>> = Mutex::new(Vec::new());

impl Datapath {
    /// The datapath `name` with `format` and function units `units`. A unit with an `out`
    /// format gets its own output datapath `name.recip`, `name.sqrt` or `name.atan2`.
    pub fn new(name: &str, format: Format, units: &FunctionUnits) -> Result<Self, FormatError> {
        format.validate()?;
        units.validate()?;
        let mut reg = REGISTRY.lock().unwrap_or_else(|e| e.into_inner());
        Ok(intern(&mut reg, name, format, units))
    }

    /// [`Datapath::new`] with the default function units.
    pub fn with_format(name: &str, format: Format) -> Result<Self, FormatError> {
        Self::new(name, format, &FunctionUnits::default())
    }

    #[inline]
    pub(crate) fn info(self) -> &'static Info {
        self.0
    }

    /// The name counters are reported under.
    pub fn name(self) -> &'static str {
        &self.0.name
    }

    /// The format of its registers.
    pub fn format(self) -> Format {
        self.0.format
    }

    /// Its function-unit parameters.
    pub fn units(self) -> FunctionUnits {
        self.0.units
    }

    /// The output datapaths of its function units that differ from itself.
    pub fn unit_outputs(self) -> impl Iterator<Item = Datapath> {
        [self.0.recip_out, self.0.sqrt_out, self.0.atan2_out]
            .into_iter()
            .flatten()
    }

    /// The stats index; `None` if no datapath has that id.
    pub(crate) fn by_id(id: u32) -> Option<Self> {
        let reg = REGISTRY.lock().unwrap_or_else(|e| e.into_inner());
        reg.get(id as usize).map(|i| Datapath(i))
    }
}

fn intern(
    reg: &mut Vec<&'static Info>,
    name: &str,
    format: Format,
    units: &FunctionUnits,
) -> Datapath {
    if let Some(i) = reg
        .iter()
        .find(|i| i.name == name && i.format == format && i.units == *units)
    {
        return Datapath(i);
    }
    let inner = units.without_outputs();
    let mut out = |suffix: &str, f: Option<Format>| {
        f.map(|f| intern(reg, &format!("{name}.{suffix}"), f, &inner))
    };
    let recip_out = out("recip", units.recip.out);
    let sqrt_out = out("sqrt", units.sqrt.out);
    let atan2_out = out("atan2", units.atan2.out);
    let u64word = !format.signed && format.bits == 64;
    let info: &'static Info = Box::leak(Box::new(Info {
        name: name.to_string(),
        id: reg.len() as u32,
        slot: Slot::of(reg.len() as u32),
        format,
        units: *units,
        frac: format.frac as i32,
        lo: format.min_raw(),
        hi: format.max_raw(),
        lo64: format.min_raw() as i64,
        hi64: format.max_raw() as i64,
        u64word,
        fast: !u64word && format.round != Round::RndConv,
        trn_mask: if !u64word && format.round == Round::Trn {
            u32::MAX
        } else {
            0
        },
        rnd_bit: (format.round == Round::Rnd) as u64,
        mul_shift: if !u64word && (1..=63).contains(&format.frac) {
            format.frac as u32
        } else {
            0
        },
        recip: units.recip.build(),
        rsqrt: units.sqrt.build(),
        cordic: units.atan2.build(),
        recip_out,
        sqrt_out,
        atan2_out,
    }));
    reg.push(info);
    counters::register(reg.len());
    Datapath(info)
}

impl PartialEq for Datapath {
    fn eq(&self, o: &Self) -> bool {
        std::ptr::eq(self.0, o.0)
    }
}
impl Eq for Datapath {}

impl fmt::Debug for Datapath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}<{}>", self.0.name, self.0.format)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arith::funits::RecipUnit;

    #[test]
    fn same_description_same_handle() {
        let f = Format::signed(24, 16);
        let a = Datapath::with_format("dp_test_same", f).unwrap();
        let b = Datapath::with_format("dp_test_same", f).unwrap();
        let c = Datapath::with_format("dp_test_same", Format::signed(24, 15)).unwrap();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert_eq!(Datapath::by_id(a.info().id), Some(a));
    }

    #[test]
    fn unit_outputs_are_their_own_datapaths() {
        let units = FunctionUnits {
            recip: RecipUnit {
                out: Some(Format::signed(32, 20)),
                ..RecipUnit::default()
            },
            ..FunctionUnits::default()
        };
        let d = Datapath::new("dp_test_out", Format::signed(24, 16), &units).unwrap();
        let outs: Vec<_> = d.unit_outputs().collect();
        assert_eq!(outs.len(), 1);
        assert_eq!(outs[0].name(), "dp_test_out.recip");
        assert_eq!(outs[0].format(), Format::signed(32, 20));
        assert_eq!(outs[0].units().recip.out, None);
    }

    #[test]
    fn impossible_formats_are_errors() {
        assert!(Datapath::with_format("dp_test_bad", Format::signed(0, 0)).is_err());
        assert!(Datapath::with_format("dp_test_bad", Format::signed(65, 0)).is_err());
    }
}
