//! Each target's words: the stimulus, response (and stream) layouts the manifest
//! describes, fixed by the configuration alone ([`Shape`]: its formats, its `[limits]` and
//! the options that add fields), never by what a frame recorded — so one configuration
//! gives one set of ports.

use super::layout::{Layout, bits_for};
use super::target::Target;
use crate::arith::fixed::{Datapath, Format, Fx};
use crate::hw::HwConfig;
use crate::pipeline::{EnvelopeTest, FunctionUnit, Stage, UnitId};

/// Width of a quadtree level field (levels to the pixel, and depth levels).
pub const LEVEL_BITS: u32 = 8;
/// Width of a tile or pixel coordinate field.
pub const XY_BITS: u32 = 16;
/// Width of a perturbation's parent index (trees have at most 64 nodes).
pub const PARENT_BITS: u32 = 6;
/// Width of a primitive kind code (`root_solver.primitives`: point 0, segment 1, arc 2,
/// triangle 3, plane 4).
pub const KIND_BITS: u32 = 3;

/// Coefficient names in the paper's order (eq. 7), most significant first in a word.
pub const COEF_NAMES: [&str; 10] = [
    "a11", "a22", "a33", "a12", "a13", "a23", "a14", "a24", "a34", "a44",
];

/// What fixes every layout: the configuration's formats, limits and options.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shape {
    /// `formats.coefficient`, `formats.perturbation`, `formats.field`.
    pub coef: Format,
    /// See `coef`.
    pub pert: Format,
    /// See `coef`.
    pub field: Format,
    /// The function units' output formats (the field format where a unit has no `out`).
    pub recip_out: Format,
    /// See `recip_out`.
    pub sqrt_out: Format,
    /// See `recip_out`.
    pub atan2_out: Format,
    /// Node slots of a shell's tree (`limits.perturbations_per_shell + 1`).
    pub nodes: usize,
    /// `depth.levels`: leaf-cell bits.
    pub depth_levels: u32,
    /// Depth coherence on (`depth.tile_levels > 0`): the binary-depth word's `tile` and
    /// `within` flags.
    pub coherent: bool,
    /// `limits.spans_per_ray`, `limits.primitives`, `limits.shells_per_tile`.
    pub spans: u32,
    /// See `spans`.
    pub prims: u32,
    /// See `spans`.
    pub shells: u32,
    /// `root_solver.root_levels`: the isolation's depth (its budget is 16 times it).
    pub root_levels: u32,
}

impl Shape {
    /// The shape of `cfg` with its field datapath `field` (which knows its function units'
    /// output formats).
    pub fn new(cfg: &HwConfig, field: Datapath) -> Shape {
        let outs = funit_outputs(field);
        Shape {
            coef: cfg.formats.coefficient,
            pert: cfg.formats.perturbation,
            field: cfg.formats.field,
            recip_out: outs[0].format(),
            sqrt_out: outs[1].format(),
            atan2_out: outs[2].format(),
            nodes: cfg.limits.nodes(),
            depth_levels: cfg.depth.levels,
            coherent: cfg.depth.tile_levels > 0,
            spans: cfg.limits.spans_per_ray,
            prims: cfg.limits.primitives,
            shells: cfg.limits.shells_per_tile,
            root_levels: cfg.root_solver.root_levels,
        }
    }

    /// Bits of a primitive index.
    pub fn prim_bits(&self) -> u32 {
        bits_for(u64::from(self.prims.max(1) - 1))
    }
}

/// The output datapaths of `dp`'s reciprocal, square-root and CORDIC units (`dp` itself
/// where a unit has no `out` format).
pub fn funit_outputs(dp: Datapath) -> [Datapath; 3] {
    let i = dp.info();
    [
        i.recip_out.unwrap_or(dp),
        i.sqrt_out.unwrap_or(dp),
        i.atan2_out.unwrap_or(dp),
    ]
}

/// One target's words.
#[derive(Clone, Debug)]
pub struct Words {
    /// One line per transaction of `<target>.stim.hex`.
    pub stim: Layout,
    /// One line per transaction of `<target>.resp.hex`.
    pub resp: Layout,
    /// A stream of items that follow a transaction, `count` of them (its stimulus field
    /// of that name): the root solver's spans, in `<target>.<name>.hex`.
    pub stream: Option<(&'static str, Layout)>,
}

fn coefs(l: &mut Layout, prefix: &str, f: Format) {
    for n in COEF_NAMES {
        l.fixed(format!("{prefix}{n}"), f);
    }
}

/// The tree fields of the perturbation max and binary-depth units: node count, live
/// mask, parents of nodes `1..nodes`, coefficients of nodes `0..nodes` (zero padded).
fn tree_fields(l: &mut Layout, nodes: usize, coef: Format) {
    l.uint("nodes", bits_for(nodes as u64))
        .uint("mask", nodes as u32);
    for k in 1..nodes {
        l.uint(format!("parent{k}"), PARENT_BITS);
    }
    for k in 0..nodes {
        coefs(l, &format!("node{k}_"), coef);
    }
}

/// The parent tile and the child of a tile unit's transaction (the tile units' first
/// fields): `level`, `tx`, `ty`, `i`, `j`.
fn child_at(l: &mut Layout) {
    l.uint("level", LEVEL_BITS)
        .uint("tx", XY_BITS)
        .uint("ty", XY_BITS)
        .flag("i")
        .flag("j");
}

fn point(l: &mut Layout, prefix: &str, f: Format) {
    for c in ["x", "y", "z"] {
        l.fixed(format!("{prefix}{c}"), f);
    }
}

/// The words of `t` under `sh`.
pub fn words(t: Target, sh: &Shape) -> Words {
    let (mut s, mut r) = (Layout::new(), Layout::new());
    let mut stream = None;
    match t {
        Target::Unit(UnitId::CoefficientTransformer) => {
            child_at(&mut s);
            coefs(&mut s, "", sh.coef);
            coefs(&mut r, "", sh.coef);
        }
        Target::Unit(UnitId::PerturbationMax) => {
            child_at(&mut s);
            s.flag("tight");
            tree_fields(&mut s, sh.nodes, sh.coef);
            r.fixed("r", sh.pert).uint("mask", sh.nodes as u32);
        }
        Target::Unit(UnitId::EnvelopeTester) => {
            child_at(&mut s);
            coefs(&mut s, "", sh.coef);
            s.fixed("r", sh.pert).flag("tight");
            r.flag("outside").fixed("upper", sh.coef);
        }
        Target::Unit(UnitId::BinaryDepth) => {
            s.uint("px", XY_BITS).uint("py", XY_BITS);
            if sh.coherent {
                s.flag("tile").flag("within");
            }
            let lv = sh.depth_levels;
            s.flag("tight")
                .uint("levels", LEVEL_BITS)
                .uint("leaf_lo", lv)
                .uint("leaf_hi", lv);
            tree_fields(&mut s, sh.nodes, sh.coef);
            r.flag("found").uint("first", lv).uint("last", lv);
        }
        Target::Unit(UnitId::RootSolver) => {
            s.uint("px", XY_BITS)
                .uint("py", XY_BITS)
                .uint("spans", bits_for(u64::from(sh.spans)));
            point(&mut s, "origin_", sh.field);
            point(&mut s, "dir_", sh.field);
            let mut sp = Layout::new();
            sp.uint("prim", sh.prim_bits())
                .fixed("ta", sh.field)
                .fixed("tb", sh.field);
            stream = Some(("spans", sp));
            r.flag("hit").fixed("t", sh.field);
            point(&mut r, "grad_", sh.field);
        }
        Target::Function(FunctionUnit::Recip) => {
            s.fixed("x", sh.field);
            r.fixed("recip", sh.recip_out);
        }
        Target::Function(FunctionUnit::Sqrt) => {
            s.fixed("x", sh.field);
            r.fixed("sqrt", sh.sqrt_out).fixed("rsqrt", sh.sqrt_out);
        }
        Target::Function(FunctionUnit::Atan2) => {
            s.fixed("y", sh.field).fixed("x", sh.field);
            r.fixed("atan2", sh.atan2_out);
        }
        Target::Field(_) => {
            s.uint("slot", sh.prim_bits());
            point(&mut s, "", sh.field);
            point(&mut s, "d", sh.field);
            r.fixed("f", sh.field).fixed("df", sh.field);
        }
        Target::Stage(Stage::Bernstein) => {
            for n in ["a", "b", "fa", "da", "fb", "db", "t"] {
                s.fixed(n, sh.field);
            }
            for n in ["c0", "c1", "c2", "c3"] {
                r.fixed(n, sh.field);
            }
        }
        Target::Stage(Stage::Split) => {
            for n in ["c0", "c1", "c2", "c3"] {
                s.fixed(n, sh.field);
            }
            for n in ["l1", "l2", "mid", "r1", "r2"] {
                r.fixed(n, sh.field);
            }
        }
        Target::Stage(Stage::Isolate) => {
            for n in ["c0", "c1", "c2", "c3", "a", "b"] {
                s.fixed(n, sh.field);
            }
            r.flag("found")
                .fixed("r", sh.field)
                .uint("halvings", bits_for(16 * u64::from(sh.root_levels.max(1))));
        }
    }
    Words {
        stim: s,
        resp: r,
        stream,
    }
}

/// The word of `x`, which must be in the field's format `f` (else the manifest would
/// describe other bits than the file holds).
pub fn word(x: Fx, f: Format) -> u64 {
    assert_eq!(x.format(), f, "a value outside its field's format");
    x.to_bits()
}

/// `1` for the sign-aware envelope test.
pub fn tight(t: EnvelopeTest) -> u64 {
    (t == EnvelopeTest::Tight) as u64
}

/// `±1` as a bit: 1 for `+1`.
pub fn plus(s: i8) -> u64 {
    (s > 0) as u64
}

/// The tree fields' values: node count, mask, parents of nodes `1..nodes`, every node's
/// coefficients (the tree's own, then zeros up to `nodes` slots).
pub fn tree_values(
    v: &mut Vec<u64>,
    (coefs, parents, mask): (&[[Fx; 10]], &[u8], u64),
    nodes: usize,
    coef: Format,
) {
    v.extend([coefs.len() as u64, mask]);
    for k in 1..nodes {
        v.push(parents.get(k).map_or(0, |&p| u64::from(p)));
    }
    for k in 0..nodes {
        match coefs.get(k) {
            Some(c) => v.extend(c.iter().map(|&x| word(x, coef))),
            None => v.extend([0; 10]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two configurations that differ only in a limit give different words; the layouts
    /// tile their words (the manifest's promise).
    #[test]
    fn limits_fix_the_words() {
        let cfg = HwConfig::default_config();
        let dp = crate::hw::datapaths(&cfg, std::path::Path::new("default"))
            .unwrap()
            .field
            .datapath();
        let sh = Shape::new(&cfg, dp);
        let rs = words(Target::Unit(UnitId::RootSolver), &sh);
        assert_eq!(rs.stim.fields()[2].name, "spans");
        assert_eq!(rs.stim.fields()[2].width, 11);
        let (_, spans) = rs.stream.unwrap();
        assert_eq!(spans.fields()[0].width, 14);
        let bdu = words(Target::Unit(UnitId::BinaryDepth), &sh);
        let mask = bdu.stim.fields().iter().find(|f| f.name == "mask").unwrap();
        assert_eq!(mask.width, 4);
        let mut few = sh;
        few.nodes = 1;
        let bdu1 = words(Target::Unit(UnitId::BinaryDepth), &few);
        assert_eq!(
            bdu.stim.word_bits() - bdu1.stim.word_bits(),
            // Three more nodes' coefficients and parents, three more mask bits, and a
            // node count of 3 bits (0..=4) instead of 1.
            3 * 480 + 3 * PARENT_BITS + 3 + 2
        );
    }
}
