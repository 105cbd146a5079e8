//! The work of a unit whose slot holds its reference RTL (docs/correlate.md §Real units):
//! the bit-accurate model's transactions of the frame (`convpipe vectors`), reordered so
//! that each item of the trace finds its own at a known line, beside the responses the
//! RTL must give. The shells need only counts; a real unit needs the data.
//!
//! A tile unit's vectors carry the parent tile (`level`, `tx`, `ty`), so each
//! transaction goes to the trace's tile of that position, per tile in walk order. The
//! envelope tester's screen-extent culls take an operation of the unit and have no
//! vector: they come last in their tile, unflagged. The perturbation max unit's words
//! are repacked into its ports' order (node `k` at bus slot `k`), for an instance of
//! `NMAX` nodes: the largest tree rounded up to 4 or the next power of two (as the
//! unit's bench builds it).

use crate::Error;
use crate::arith::fixed::{Format, Overflow, Round};
use crate::hw::HwConfig;
use crate::pipeline::{TileWork, UnitId, WorkTree};
use crate::progress::Progress;
use crate::scene::Scene;
use crate::timing::bounds::visited;
use crate::vectors::{self, Options, Target, UnitEntry};
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::Path;

/// The units that can sit in their slot as reference RTL.
pub const WIRED: [UnitId; 4] = [
    UnitId::CoefficientTransformer,
    UnitId::PerturbationMax,
    UnitId::EnvelopeTester,
    UnitId::BinaryDepth,
];

/// How a wired unit's vectors become its slot's work.
struct Wiring {
    unit: UnitId,
    /// The trace files' prefix (`ct` → `ct_first.hex`, `ct.stim.hex`, `ct.resp.hex`)
    /// and the top's parameters' (`CT_N_OPS`, ...).
    file: &'static str,
    param: &'static str,
    /// The tile's operations in the timing model.
    ops: fn(&TileWork) -> u32,
    /// Whether a tile may have operations without a vector (they are padded).
    padded: bool,
    /// The low bits of the vector words as the RTL slices them (a flagged word), or
    /// `None`: a tree unit, whose words are repacked into its ports' order.
    layout: Option<fn(&UnitEntry, &HwConfig) -> bool>,
}

fn offset(e: &UnitEntry, name: &str) -> Option<(u32, u32)> {
    e.stimulus
        .fields
        .iter()
        .find(|x| x.name == name)
        .map(|x| (x.offset, x.width))
}

const WIRINGS: [Wiring; 3] = [
    Wiring {
        unit: UnitId::CoefficientTransformer,
        file: "ct",
        param: "CT",
        ops: |w| w.ct_ops,
        padded: false,
        // {i, j, a11 .. a44}; the response a11 .. a44.
        layout: Some(|e, cfg| {
            let w = cfg.formats.coefficient.bits as u32;
            offset(e, "i") == Some((10 * w + 1, 1))
                && offset(e, "j") == Some((10 * w, 1))
                && offset(e, "a44") == Some((0, w))
                && e.response.word_bits == 10 * w
        }),
    },
    Wiring {
        unit: UnitId::EnvelopeTester,
        file: "et",
        param: "ET",
        ops: |w| w.et_ops,
        padded: true,
        // {a11 .. a44, r, tight}; the response {outside, upper}.
        layout: Some(|e, cfg| {
            let w = cfg.formats.coefficient.bits as u32;
            let pw = cfg.formats.perturbation.bits as u32;
            offset(e, "tight") == Some((0, 1))
                && offset(e, "r") == Some((1, pw))
                && offset(e, "a44") == Some((pw + 1, w))
                && offset(e, "a11") == Some((pw + 1 + 9 * w, w))
                && e.response.word_bits == w + 1
        }),
    },
    Wiring {
        unit: UnitId::PerturbationMax,
        file: "pmu",
        param: "PMU",
        ops: |w| w.pmu_ops,
        padded: false,
        layout: None,
    },
];

fn wiring(u: UnitId) -> Option<&'static Wiring> {
    WIRINGS.iter().find(|w| w.unit == u)
}

/// What [`write()`] gives the run.
#[derive(Clone, Debug, Default)]
pub struct RealWork {
    /// The top's extra `-G` lines (one per line, as `params.f`): the units' formats,
    /// operation counts and word widths.
    pub params: String,
    /// Per real unit, the results its RTL must check (its transactions with a vector).
    pub expected: Vec<(UnitId, u64)>,
}

/// Writes the real units' work into the trace directory `trace`. Fails on a unit not
/// wired, on a configuration the wiring cannot take, and when the vectors and the work
/// tree disagree.
pub fn write(
    trace: &Path,
    scene: &Scene,
    cfg: &HwConfig,
    cfg_source: &Path,
    tree: &WorkTree,
    units: &[UnitId],
) -> Result<RealWork, Error> {
    check(cfg, cfg_source, units)?;
    if units.is_empty() {
        return Ok(RealWork::default());
    }
    let dir = trace.join("vectors");
    let opts = Options {
        units: Some(units.iter().map(|&u| Target::Unit(u)).collect()),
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
    let mut params = format_params("COEF", cfg.formats.coefficient);
    let mut expected = Vec::new();
    params += &format_params("PERT", cfg.formats.perturbation);
    for &u in units {
        let Some(entry) = m.units.get(u.name()) else {
            return Err(Error::input(
                &dir.join("manifest.json"),
                "units",
                format!(
                    "no vectors of {}: the scene does not instantiate it",
                    u.name()
                ),
            ));
        };
        params += &match wiring(u) {
            Some(w) => tile_unit(trace, &dir, entry, cfg, tree, w)?,
            None => pixel_unit(trace, &dir, entry, cfg, tree)?,
        };
        expected.push((u, entry.count));
    }
    Ok(RealWork { params, expected })
}

/// Refuses, before any work, what the wiring of `units` cannot take under `cfg`.
pub fn check(cfg: &HwConfig, cfg_source: &Path, units: &[UnitId]) -> Result<(), Error> {
    for &u in units {
        if wiring(u).is_none() && u != UnitId::BinaryDepth {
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

/// A format's `-G` lines beside its width: `NAME_FRAC`, `NAME_SIGNED`, `NAME_ROUND`
/// (0 trn, 1 rnd, 2 rnd_conv), `NAME_OVF` (0 wrap, 1 sat).
fn format_params(name: &str, f: Format) -> String {
    let round = match f.round {
        Round::Trn => 0,
        Round::Rnd => 1,
        Round::RndConv => 2,
    };
    let ovf = match f.overflow {
        Overflow::Wrap => 0,
        Overflow::Sat => 1,
    };
    format!(
        "-G{name}_FRAC={}\n-G{name}_SIGNED={}\n-G{name}_ROUND={round}\n-G{name}_OVF={ovf}\n",
        f.frac, f.signed as u8
    )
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

fn tile_unit(
    trace: &Path,
    dir: &Path,
    entry: &UnitEntry,
    cfg: &HwConfig,
    tree: &WorkTree,
    w: &Wiring,
) -> Result<String, Error> {
    let stim_path = dir.join(&entry.stimulus.file);
    let resp_path = dir.join(&entry.response.file);
    let (Some(level), Some(tx), Some(ty)) = (
        offset(entry, "level"),
        offset(entry, "tx"),
        offset(entry, "ty"),
    ) else {
        return Err(layout_error(dir, w.unit));
    };
    if w.layout.is_some_and(|f| !f(entry, cfg)) {
        return Err(layout_error(dir, w.unit));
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
    // A flagged word: each stimulus line under a leading digit whose top bit is the
    // word's MSB, 8 (a vector) or 0 (a pad); a tree unit's: its ports' order.
    let digits = entry.stimulus.hex_digits as usize;
    let pad = "0".repeat(digits + 1);
    let tree_shape = if w.layout.is_none() {
        Some(TreeShape::of(entry, &stim).ok_or_else(|| layout_error(dir, w.unit))?)
    } else {
        None
    };
    let line = |k: usize| -> (String, String) {
        let r = resp.get(k).copied().unwrap_or("0");
        match &tree_shape {
            Some(t) => t.repack(entry, stim[k], r),
            None => (format!("8{}", stim[k]), r.to_string()),
        }
    };
    let (tiles, _) = visited(tree);
    let (mut first, mut s_out, mut r_out) = (String::new(), String::new(), String::new());
    let mut n = 0usize;
    for &(l, x, y) in &tiles {
        let ops = by_tile.remove(&(l, x, y)).unwrap_or_default();
        let want = (w.ops)(tree.tile(l, x, y)) as usize;
        if ops.len() > want || (!w.padded && ops.len() != want) || want == 0 {
            return Err(Error::input(
                &stim_path,
                "",
                format!(
                    "tile (level {l}, {x}, {y}): {} transactions, the work tree says {want} \
                     operations (the vectors and the timing model's work disagree)",
                    ops.len()
                ),
            ));
        }
        let _ = writeln!(first, "{n:08x}");
        for &k in &ops {
            let (a, b) = line(k);
            let _ = writeln!(s_out, "{a}");
            let _ = writeln!(r_out, "{b}");
        }
        for _ in ops.len()..want {
            let _ = writeln!(s_out, "{pad}");
            r_out += "0\n";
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
    let f = w.file;
    for (name, text) in [
        (format!("{f}_first.hex"), first),
        (format!("{f}.stim.hex"), s_out),
        (format!("{f}.resp.hex"), r_out),
    ] {
        let p = trace.join(name);
        std::fs::write(&p, text).map_err(|e| Error::io(&p, e))?;
    }
    let p = w.param;
    Ok(match &tree_shape {
        Some(t) => format!(
            "-G{p}_N_OPS={}\n-G{p}_NMAX={}\n-G{p}_NB={}\n-G{p}_PB={}\n-G{p}_RTL=1\n",
            n.max(1),
            t.nmax,
            t.nb,
            t.pb
        ),
        None => format!(
            "-G{p}_N_OPS={}\n-G{p}_STIM_W={}\n-G{p}_RESP_W={}\n-G{p}_RTL=1\n",
            n.max(1),
            4 * (digits + 1),
            entry.response.word_bits,
        ),
    })
}

/// A tree unit's instance (the perturbation max and binary-depth units): `nmax` node
/// slots, `nb` bits of node count, `pb` of parent index, `w` of coefficient.
struct TreeShape {
    nmax: u32,
    nb: u32,
    pb: u32,
    w: u32,
}

impl TreeShape {
    /// The instance the vectors need: their largest tree, rounded up to 4 nodes or the
    /// next power of two (never more than the mask holds), as the units' benches build it.
    fn of(e: &UnitEntry, stim: &[&str]) -> Option<TreeShape> {
        let nodes = offset(e, "nodes")?;
        let mask = offset(e, "mask")?;
        let w = offset(e, "node0_a11")?.1;
        let most = stim
            .iter()
            .map(|l| field(l, nodes.0, nodes.1))
            .max()
            .unwrap_or(1)
            .min(mask.1 as u64) as u32;
        let nmax = if most <= 1 {
            1
        } else {
            most.next_power_of_two().max(4)
        };
        let pb = offset(e, "parent1").map_or(1, |p| p.1);
        Some(TreeShape {
            nmax,
            nb: 32 - nmax.leading_zeros(),
            pb,
            w,
        })
    }

    /// `mask` cut to the instance's slots.
    fn slots(&self, mask: u64) -> u64 {
        mask & ((1u64 << self.nmax.min(63)) - 1)
    }

    /// Writes a stimulus's tree into `b` in the units' ports' order from bit 0
    /// (coefficients, node `k` at `k · 10 · w` with a11 highest; parents, node `k` at
    /// `k · pb`; mask; node count) and returns the bit after it. `get` reads a field of
    /// the stimulus by name.
    fn put_tree(&self, b: &mut Bits, get: &dyn Fn(&str) -> u64) -> u32 {
        let nodes = get("nodes").min(u64::from(self.nmax)) as u32;
        let coef = 10 * self.w;
        for k in 0..nodes {
            for (c, n) in crate::vectors::pack::COEF_NAMES.iter().enumerate() {
                let at = k * coef + (9 - c as u32) * self.w;
                b.put(at, self.w, get(&format!("node{k}_{n}")));
            }
        }
        let pbase = self.nmax * coef;
        for k in 1..nodes {
            b.put(pbase + k * self.pb, self.pb, get(&format!("parent{k}")));
        }
        let mbase = pbase + self.nmax * self.pb;
        b.put(mbase, self.nmax, self.slots(get("mask")));
        b.put(mbase + self.nmax, self.nb, u64::from(nodes));
        mbase + self.nmax + self.nb
    }

    /// The perturbation max unit's stimulus `{tight, tree}` and response `{mask, R}` in
    /// its ports' order, as hex.
    fn repack(&self, e: &UnitEntry, stim: &str, resp: &str) -> (String, String) {
        let get = |name: &str| offset(e, name).map_or(0, |(o, w)| field(stim, o, w));
        let mut b = Bits::default();
        let at = self.put_tree(&mut b, &get);
        b.put(at, 1, get("tight"));
        let rfield = |name: &str| e.response.fields.iter().find(|f| f.name == name);
        let rget = |name: &str| rfield(name).map_or(0, |f| field(resp, f.offset, f.width));
        let pw = rfield("r").map_or(0, |f| f.width);
        let mut r = Bits::default();
        r.put(0, pw, rget("r"));
        r.put(pw, self.nmax, self.slots(rget("mask")));
        (b.hex(at + 1), r.hex(pw + self.nmax))
    }
}

/// A wide word built field by field.
#[derive(Default)]
struct Bits(Vec<u64>);

impl Bits {
    /// Sets `width` (at most 64) bits from bit `at` to `v`.
    fn put(&mut self, at: u32, width: u32, v: u64) {
        for b in 0..width {
            let bit = (at + b) as usize;
            if self.0.len() <= bit / 64 {
                self.0.resize(bit / 64 + 1, 0);
            }
            if v >> b & 1 == 1 {
                self.0[bit / 64] |= 1 << (bit % 64);
            }
        }
    }

    /// The low `bits` bits as hex, most significant digit first.
    fn hex(&self, bits: u32) -> String {
        let digits = bits.div_ceil(4) as usize;
        (0..digits)
            .rev()
            .map(|d| {
                let bit = d * 4;
                let word = self.0.get(bit / 64).copied().unwrap_or(0);
                let nib = (word >> (bit % 64)) & 0xf;
                char::from_digit(nib as u32, 16).unwrap_or('0')
            })
            .collect()
    }
}

/// The binary-depth unit's work: its searches grouped by the pixel the timing model
/// charges them to (a depth-coherence tile's own searches, which come first in the
/// stream, to the pixel whose searches follow them), in the trace's pixel order:
/// `bdu_first.hex` holds each pixel's `{count, first}`, `bdu.stim.hex` the searches in
/// the unit's ports' order `{within, tight, levels, leaf_lo, leaf_hi, nodes, mask,
/// parents, coefficients}`, `bdu.resp.hex` `{found, first, last}`.
fn pixel_unit(
    trace: &Path,
    dir: &Path,
    entry: &UnitEntry,
    cfg: &HwConfig,
    tree: &WorkTree,
) -> Result<String, Error> {
    let u = UnitId::BinaryDepth;
    let stim_path = dir.join(&entry.stimulus.file);
    let resp_path = dir.join(&entry.response.file);
    let read = |p: &Path| std::fs::read_to_string(p).map_err(|e| Error::io(p, e));
    let (stim, resp) = (read(&stim_path)?, read(&resp_path)?);
    let stim: Vec<&str> = stim.lines().collect();
    let resp: Vec<&str> = resp.lines().collect();
    let (Some(px), Some(py), Some(lo), Some(lv)) = (
        offset(entry, "px"),
        offset(entry, "py"),
        offset(entry, "leaf_lo"),
        offset(entry, "levels"),
    ) else {
        return Err(layout_error(dir, u));
    };
    let levels = lo.1;
    let t = TreeShape::of(entry, &stim).ok_or_else(|| layout_error(dir, u))?;
    let tile = offset(entry, "tile");
    let (_, pixels) = visited(tree);
    let reached: std::collections::HashSet<(u32, u32)> = pixels.iter().copied().collect();
    // A depth-coherence tile's own searches (at its top-left pixel) belong to the first
    // pixel of it the walk reaches: depth first, so the first in Z order.
    let side = crate::pipeline::coherence_level(tree.levels, cfg.depth.tile_levels)
        .map_or(1, |l| 1u32 << (tree.levels - l));
    let first_reached = |(ox, oy): (u32, u32)| {
        (0..side * side)
            .map(|z| {
                let (mut x, mut y) = (0, 0);
                for b in 0..16 {
                    x |= (z >> (2 * b) & 1) << b;
                    y |= (z >> (2 * b + 1) & 1) << b;
                }
                (ox + x, oy + y)
            })
            .find(|p| reached.contains(p))
    };
    let mut by_pixel: HashMap<(u32, u32), (Vec<usize>, Vec<usize>)> = HashMap::new();
    for (k, line) in stim.iter().enumerate() {
        let at = (
            field(line, px.0, px.1) as u32,
            field(line, py.0, py.1) as u32,
        );
        if tile.is_some_and(|(o, w)| field(line, o, w) == 1) {
            let Some(p) = first_reached(at) else {
                return Err(Error::input(
                    &stim_path,
                    "",
                    format!("a depth-coherence tile search at {at:?} whose tile reaches no pixel"),
                ));
            };
            by_pixel.entry(p).or_default().0.push(k);
        } else {
            by_pixel.entry(at).or_default().1.push(k);
        }
    }
    let get = |line: &str, name: &str| offset(entry, name).map_or(0, |(o, w)| field(line, o, w));
    let word = |line: &str| -> String {
        let get = |name: &str| get(line, name);
        let mut b = Bits::default();
        let mut at = t.put_tree(&mut b, &get);
        for (name, bits) in [
            ("leaf_hi", levels),
            ("leaf_lo", levels),
            ("levels", lv.1),
            ("tight", 1),
            ("within", 1),
        ] {
            b.put(at, bits, get(name));
            at += bits;
        }
        b.hex(at)
    };
    let (mut first, mut s_out, mut r_out) = (String::new(), String::new(), String::new());
    let mut n = 0usize;
    for &(x, y) in &pixels {
        let (mut ops, own) = by_pixel.remove(&(x, y)).unwrap_or_default();
        ops.extend(own);
        let _ = writeln!(first, "{:08x}{n:08x}", ops.len());
        for &k in &ops {
            let _ = writeln!(s_out, "{}", word(stim[k]));
            let _ = writeln!(r_out, "{}", resp.get(k).copied().unwrap_or("0"));
        }
        n += ops.len();
    }
    if let Some(((x, y), (t, o))) = by_pixel.into_iter().next() {
        return Err(Error::input(
            &stim_path,
            "",
            format!(
                "{} searches of pixel ({x}, {y}), which the timing model never replays",
                t.len() + o.len()
            ),
        ));
    }
    for (name, text) in [
        ("bdu_first.hex", first),
        ("bdu.stim.hex", s_out),
        ("bdu.resp.hex", r_out),
    ] {
        let p = trace.join(name);
        std::fs::write(&p, text).map_err(|e| Error::io(&p, e))?;
    }
    Ok(format!(
        "-GBDU_N_OPS={}\n-GBDU_NMAX={}\n-GBDU_NB={}\n-GBDU_PB={}\n-GBDU_LEVELS={levels}\n\
         -GBDU_LB={}\n-GBDU_RENORM={}\n-GBDU_RTL=1\n",
        n.max(1),
        t.nmax,
        t.nb,
        t.pb,
        lv.1,
        cfg.algorithm.renormalize as u8,
    ))
}

fn layout_error(dir: &Path, u: UnitId) -> Error {
    Error::input(
        &dir.join("manifest.json"),
        format!("units.{}.stimulus", u.name()),
        "not the word layout the pipeline top's real unit reads (docs/correlate.md §Real \
         units)",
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
