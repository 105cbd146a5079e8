//! The work of a unit whose slot holds its reference RTL (docs/correlate.md §Real units):
//! the bit-accurate model's transactions of the frame (`convpipe vectors`), reordered so
//! that each item of the trace finds its own at a known line, beside the responses the
//! RTL must give. The shells need only counts; a real unit needs the data.
//!
//! The coefficient transformer's vectors carry the parent tile (`level`, `tx`, `ty`), so
//! each transaction goes to the trace's tile of that position; per tile, in walk order.

use crate::Error;
use crate::arith::fixed::{Overflow, Round};
use crate::hw::HwConfig;
use crate::pipeline::{UnitId, WorkTree};
use crate::progress::Progress;
use crate::scene::Scene;
use crate::timing::bounds::visited;
use crate::vectors::{self, Options, Target};
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

/// The units that can sit in their slot as reference RTL.
pub const WIRED: [UnitId; 1] = [UnitId::CoefficientTransformer];

/// Writes the real units' work into the trace directory `trace` and returns the top's
/// extra `-G` lines (one per line, as `params.f`): the unit's formats, its operation
/// count and word widths. Fails on a unit not wired, on a configuration the wiring
/// cannot take, and when the vectors and the work tree disagree.
pub fn write(
    trace: &Path,
    scene: &Scene,
    cfg: &HwConfig,
    cfg_source: &Path,
    tree: &WorkTree,
    units: &[UnitId],
) -> Result<String, Error> {
    let mut params = String::new();
    for &u in units {
        match u {
            UnitId::CoefficientTransformer => {
                params += &coefficient_transformer(trace, scene, cfg, cfg_source, tree)?
            }
            _ => {
                return Err(Error::input(
                    Path::new("<command line>"),
                    "--rtl-units",
                    format!(
                        "{}: no reference RTL is wired into its slot yet (wired: {})",
                        u.name(),
                        WIRED.map(|w| w.name()).join(", ")
                    ),
                ));
            }
        }
    }
    Ok(params)
}

/// Refuses, before any work, what the wiring of `units` cannot take under `cfg`.
pub fn check(cfg: &HwConfig, cfg_source: &Path, units: &[UnitId]) -> Result<(), Error> {
    for &u in units {
        if !WIRED.contains(&u) {
            return Err(Error::input(
                Path::new("<command line>"),
                "--rtl-units",
                format!(
                    "{}: no reference RTL is wired into its slot yet (wired: {}); use \
                     `none` or a wired unit",
                    u.name(),
                    WIRED.map(|w| w.name()).join(", ")
                ),
            ));
        }
        if cfg.timing().units.get(u).latency == 0 {
            return Err(Error::input(
                cfg_source,
                format!("units.{}.latency", u.name()),
                "0 with the unit's reference RTL in its slot: a result in the cycle of its \
                 input would reach the slot while the slot decides that cycle; use 1 or more",
            ));
        }
    }
    Ok(())
}

/// One field of a hex word: `width` (at most 64) bits from bit `offset`.
fn field(hex: &str, offset: u32, width: u32) -> u64 {
    let digits = hex.as_bytes();
    let mut v = 0u64;
    for b in 0..width {
        let bit = offset + b;
        let d = (bit / 4) as usize;
        if d >= digits.len() {
            break;
        }
        let c = digits[digits.len() - 1 - d] as char;
        let nib = c.to_digit(16).unwrap_or(0) as u64;
        v |= (nib >> (bit % 4) & 1) << b;
    }
    v
}

fn coefficient_transformer(
    trace: &Path,
    scene: &Scene,
    cfg: &HwConfig,
    cfg_source: &Path,
    tree: &WorkTree,
) -> Result<String, Error> {
    let unit = UnitId::CoefficientTransformer;
    let dir = trace.join("vectors");
    let opts = Options {
        units: Some(vec![Target::Unit(unit)]),
        ..Options::default()
    };
    let m = vectors::run_with(
        scene,
        &cfg.to_toml(),
        cfg_source,
        &opts,
        &dir,
        Progress::NONE,
    )?;
    let entry = m
        .units
        .get(unit.name())
        .expect("the coefficient transformer is always instantiated");
    let stim_path = dir.join(&entry.stimulus.file);
    let resp_path = dir.join(&entry.response.file);
    let f = cfg.formats.coefficient;
    let w = f.bits as u32;
    let by_name = |n: &str| entry.stimulus.fields.iter().find(|x| x.name == n);
    let offset = |n: &str| by_name(n).map(|x| (x.offset, x.width));
    // The RTL takes {i, j, a11 .. a44} as the stimulus word's low bits.
    let layout_ok = offset("i") == Some((10 * w + 1, 1))
        && offset("j") == Some((10 * w, 1))
        && offset("a44") == Some((0, w))
        && entry.response.word_bits == 10 * w;
    let (Some(level), Some(tx), Some(ty)) = (offset("level"), offset("tx"), offset("ty")) else {
        return Err(layout_error(&dir));
    };
    if !layout_ok {
        return Err(layout_error(&dir));
    }
    let read = |p: &Path| std::fs::read_to_string(p).map_err(|e| Error::io(p, e));
    let (stim, resp) = (read(&stim_path)?, read(&resp_path)?);
    let stim: Vec<&str> = stim.lines().collect();
    let resp: Vec<&str> = resp.lines().collect();
    let mut by_tile: HashMap<(u32, u32, u32), Vec<usize>> = HashMap::new();
    for (k, line) in stim.iter().enumerate() {
        let key = (
            field(line, level.0, level.1) as u32,
            field(line, tx.0, tx.1) as u32,
            field(line, ty.0, ty.1) as u32,
        );
        by_tile.entry(key).or_default().push(k);
    }
    let (tiles, _) = visited(tree);
    let (mut first, mut s_out, mut r_out) = (String::new(), String::new(), String::new());
    let mut n = 0usize;
    for &(l, x, y) in &tiles {
        let ops = by_tile.remove(&(l, x, y)).unwrap_or_default();
        let want = tree.tile(l, x, y).ct_ops as usize;
        if ops.len() != want || want == 0 {
            return Err(Error::input(
                &stim_path,
                "",
                format!(
                    "tile (level {l}, {x}, {y}): {} transactions, the work tree says {want} \
                     (the vectors and the timing model's work disagree)",
                    ops.len()
                ),
            ));
        }
        let _ = writeln!(first, "{n:08x}");
        for k in ops {
            s_out += stim[k];
            s_out.push('\n');
            r_out += resp.get(k).copied().unwrap_or("0");
            r_out.push('\n');
        }
        n += want;
    }
    if let Some(((l, x, y), ops)) = by_tile.into_iter().next() {
        return Err(Error::input(
            &stim_path,
            "",
            format!(
                "{} transactions of tile (level {l}, {x}, {y}), which the timing model never \
                 replays",
                ops.len()
            ),
        ));
    }
    for (name, text) in [
        ("ct_first.hex", first),
        ("ct.stim.hex", s_out),
        ("ct.resp.hex", r_out),
    ] {
        let p = trace.join(name);
        std::fs::write(&p, text).map_err(|e| Error::io(&p, e))?;
    }
    let round = match f.round {
        Round::Trn => 0,
        Round::Rnd => 1,
        Round::RndConv => 2,
    };
    let ovf = match f.overflow {
        Overflow::Wrap => 0,
        Overflow::Sat => 1,
    };
    Ok(format!(
        "-GCOEF_FRAC={}\n-GCOEF_SIGNED={}\n-GCOEF_ROUND={round}\n-GCOEF_OVF={ovf}\n\
         -GCT_N_OPS={}\n-GCT_STIM_W={}\n-GCT_RESP_W={}\n-GCT_RTL=1\n",
        f.frac,
        f.signed as u8,
        n.max(1),
        entry.stimulus.word_bits,
        entry.response.word_bits,
    ))
}

fn layout_error(dir: &Path) -> Error {
    Error::input(
        &dir.join("manifest.json"),
        "units.coefficient_transformer.stimulus",
        "not the word layout the pipeline top's real unit reads ({level, tx, ty, i, j, a11 .. \
         a44}, the response a11 .. a44)",
    )
}

#[cfg(test)]
mod tests {
    use super::field;

    #[test]
    fn fields_are_read_from_the_least_significant_digit() {
        // 0x1f5 = 1 1111 0101
        assert_eq!(field("1f5", 0, 4), 5);
        assert_eq!(field("1f5", 2, 4), 0b1101);
        assert_eq!(field("1f5", 8, 1), 1);
        assert_eq!(field("1f5", 9, 8), 0);
    }
}
