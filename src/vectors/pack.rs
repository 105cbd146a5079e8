//! Each unit's transactions as packed words: the layouts the manifest describes and the
//! hex lines of the stimulus and response files.

use super::layout::{Layout, bits_for};
use super::record::Transactions;
use crate::arith::fixed::{Format, Fx};
use crate::pipeline::EnvelopeTest;
use crate::pipeline::UnitId;
use crate::units::Coefs;

/// Width of a quadtree level field (levels to the pixel, and depth levels).
pub const LEVEL_BITS: u32 = 8;
/// Width of a tile or pixel coordinate field.
pub const XY_BITS: u32 = 16;
/// Width of a perturbation's parent index (trees have at most 64 nodes).
pub const PARENT_BITS: u32 = 6;

/// Coefficient names in the paper's order (eq. 7), most significant first in a word.
pub const COEF_NAMES: [&str; 10] = [
    "a11", "a22", "a33", "a12", "a13", "a23", "a14", "a24", "a34", "a44",
];

/// One unit's vectors, ready to write.
#[derive(Clone, Debug)]
pub struct UnitVectors {
    pub unit: UnitId,
    pub stim: Layout,
    pub resp: Layout,
    /// One line per transaction, each ending in `\n`.
    pub stim_hex: String,
    pub resp_hex: String,
    pub count: usize,
}

/// Collects rows of field values and packs them.
struct Rows {
    unit: UnitId,
    stim: Layout,
    resp: Layout,
    stim_hex: String,
    resp_hex: String,
    count: usize,
}

impl Rows {
    fn new(unit: UnitId, stim: Layout, resp: Layout) -> Self {
        Self {
            unit,
            stim,
            resp,
            stim_hex: String::new(),
            resp_hex: String::new(),
            count: 0,
        }
    }

    fn push(&mut self, stim: &[u64], resp: &[u64]) {
        self.stim.hex(stim, &mut self.stim_hex);
        self.stim_hex.push('\n');
        self.resp.hex(resp, &mut self.resp_hex);
        self.resp_hex.push('\n');
        self.count += 1;
    }

    fn done(self) -> UnitVectors {
        UnitVectors {
            unit: self.unit,
            stim: self.stim,
            resp: self.resp,
            stim_hex: self.stim_hex,
            resp_hex: self.resp_hex,
            count: self.count,
        }
    }
}

fn coefs(l: &mut Layout, prefix: &str, f: Format) {
    for n in COEF_NAMES {
        l.fixed(format!("{prefix}{n}"), f);
    }
}

/// The word of `x`, which must be in the field's format `f` (else the manifest would
/// describe other bits than the file holds).
fn word(x: Fx, f: Format) -> u64 {
    assert_eq!(x.format(), f, "a value outside its field's format");
    x.to_bits()
}

fn push_coefs(v: &mut Vec<u64>, c: &Coefs<Fx>, f: Format) {
    v.extend(c.iter().map(|&x| word(x, f)));
}

fn tight(t: EnvelopeTest) -> u64 {
    (t == EnvelopeTest::Tight) as u64
}

/// `±1` as a bit: 1 for `+1`.
fn plus(s: i8) -> u64 {
    (s > 0) as u64
}

/// The coefficient transformer: parent tile, child `(i, j)`, one quadric in; its child
/// coefficients out.
pub fn coefficient_transformer(t: &Transactions, coef: Format) -> UnitVectors {
    let mut s = Layout::new();
    s.uint("level", LEVEL_BITS)
        .uint("tx", XY_BITS)
        .uint("ty", XY_BITS)
        .flag("i")
        .flag("j");
    coefs(&mut s, "", coef);
    let mut r = Layout::new();
    coefs(&mut r, "", coef);
    let mut rows = Rows::new(UnitId::CoefficientTransformer, s, r);
    let (mut sv, mut rv) = (Vec::new(), Vec::new());
    for x in &t.ct {
        sv.clear();
        rv.clear();
        sv.extend([
            x.level as u64,
            x.tx as u64,
            x.ty as u64,
            plus(x.i),
            plus(x.j),
        ]);
        push_coefs(&mut sv, &x.input, coef);
        push_coefs(&mut rv, &x.output, coef);
        rows.push(&sv, &rv);
    }
    rows.done()
}

/// The envelope tester: base coefficients, the perturbation bound `R` (in the
/// perturbation format) and the variant in; the cull bit and the upper bound out.
pub fn envelope_tester(t: &Transactions, coef: Format, pert: Format) -> UnitVectors {
    let mut s = Layout::new();
    coefs(&mut s, "", coef);
    s.fixed("r", pert).flag("tight");
    let mut r = Layout::new();
    r.flag("outside").fixed("upper", coef);
    let mut rows = Rows::new(UnitId::EnvelopeTester, s, r);
    let (mut sv, mut rv) = (Vec::new(), Vec::new());
    for x in &t.et {
        sv.clear();
        rv.clear();
        push_coefs(&mut sv, &x.base, coef);
        sv.extend([word(x.r, pert), tight(x.test)]);
        rv.extend([x.outside as u64, word(x.upper, coef)]);
        rows.push(&sv, &rv);
    }
    rows.done()
}

/// Node fields shared by the perturbation max and binary-depth units: node count, live
/// mask, parents of nodes `1..nmax`, coefficients of nodes `0..nmax` (zero padded).
fn tree_fields(l: &mut Layout, nmax: usize, coef: Format) {
    l.uint("nodes", bits_for(nmax as u64))
        .uint("mask", nmax as u32);
    for k in 1..nmax {
        l.uint(format!("parent{k}"), PARENT_BITS);
    }
    for k in 0..nmax {
        coefs(l, &format!("node{k}_"), coef);
    }
}

fn push_tree(
    v: &mut Vec<u64>,
    (nodes, parents, mask): (&[Coefs<Fx>], &[u8], u64),
    nmax: usize,
    coef: Format,
) {
    v.extend([nodes.len() as u64, mask]);
    for k in 1..nmax {
        v.push(parents.get(k).map_or(0, |&p| p as u64));
    }
    for k in 0..nmax {
        match nodes.get(k) {
            Some(c) => push_coefs(v, c, coef),
            None => v.extend([0; 10]),
        }
    }
}

/// The perturbation max unit: a shell's node coefficients over a tile, its tree and live
/// mask in; `R` (in the perturbation format) and the new mask out. `nmax` is the largest tree of the scene.
pub fn perturbation_max(t: &Transactions, coef: Format, pert: Format, nmax: usize) -> UnitVectors {
    let mut s = Layout::new();
    s.flag("tight");
    tree_fields(&mut s, nmax, coef);
    let mut r = Layout::new();
    r.fixed("r", pert).uint("mask", nmax as u32);
    let mut rows = Rows::new(UnitId::PerturbationMax, s, r);
    let (mut sv, mut rv) = (Vec::new(), Vec::new());
    for x in &t.pmu {
        sv.clear();
        rv.clear();
        sv.push(tight(x.test));
        push_tree(&mut sv, (&x.nodes, &x.parents, x.mask_in), nmax, coef);
        rv.extend([word(x.r, pert), x.mask_out]);
        rows.push(&sv, &rv);
    }
    rows.done()
}

/// The binary-depth unit: a pixel's column coefficients of one shell and the leaf range
/// in; the first and last leaf cell out (`found = 0`, cells 0, when every leaf is culled).
/// With depth coherence (`coherent`), two flags follow `py`: `tile` (the coherence tile's
/// own search) and `within` (a pixel search inside its tile's interval); without it the
/// word is as before, so vectors of the paper's scheme do not change.
pub fn binary_depth(
    t: &Transactions,
    coef: Format,
    nmax: usize,
    levels: u32,
    coherent: bool,
) -> UnitVectors {
    let mut s = Layout::new();
    s.uint("px", XY_BITS).uint("py", XY_BITS);
    if coherent {
        s.flag("tile").flag("within");
    }
    s.flag("tight")
        .uint("levels", LEVEL_BITS)
        .uint("leaf_lo", levels)
        .uint("leaf_hi", levels);
    tree_fields(&mut s, nmax, coef);
    let mut r = Layout::new();
    r.flag("found").uint("first", levels).uint("last", levels);
    let mut rows = Rows::new(UnitId::BinaryDepth, s, r);
    let (mut sv, mut rv) = (Vec::new(), Vec::new());
    for x in &t.bdu {
        sv.clear();
        rv.clear();
        sv.extend([x.px as u64, x.py as u64]);
        if coherent {
            sv.extend([x.tile as u64, x.within as u64]);
        }
        sv.extend([tight(x.test), x.levels as u64, x.leaves.0, x.leaves.1]);
        push_tree(&mut sv, (&x.nodes, &x.parents, x.mask), nmax, coef);
        match x.result {
            Some((a, b)) => rv.extend([1, a, b]),
            None => rv.extend([0, 0, 0]),
        }
        rows.push(&sv, &rv);
    }
    rows.done()
}

/// The root solver: a pixel's ray and its spans (padded to the most any pixel has, with a
/// count) in; the hit flag and distance out (`t = 0` on a miss).
pub fn root_solver(t: &Transactions, field: Format, primitives: usize) -> UnitVectors {
    let smax = t.rs.iter().map(|x| x.spans.len()).max().unwrap_or(1).max(1);
    let pbits = bits_for(primitives.saturating_sub(1) as u64);
    let mut s = Layout::new();
    s.uint("px", XY_BITS)
        .uint("py", XY_BITS)
        .uint("spans", bits_for(smax as u64));
    for n in [
        "origin_x", "origin_y", "origin_z", "dir_x", "dir_y", "dir_z",
    ] {
        s.fixed(n, field);
    }
    for k in 0..smax {
        s.uint(format!("span{k}_prim"), pbits)
            .fixed(format!("span{k}_ta"), field)
            .fixed(format!("span{k}_tb"), field);
    }
    let mut r = Layout::new();
    r.flag("hit").fixed("t", field);
    let mut rows = Rows::new(UnitId::RootSolver, s, r);
    let (mut sv, mut rv) = (Vec::new(), Vec::new());
    for x in &t.rs {
        sv.clear();
        rv.clear();
        sv.extend([x.px as u64, x.py as u64, x.spans.len() as u64]);
        sv.extend(x.origin.iter().chain(&x.dir).map(|&v| word(v, field)));
        for k in 0..smax {
            match x.spans.get(k) {
                Some(&(p, a, b)) => sv.extend([p as u64, word(a, field), word(b, field)]),
                None => sv.extend([0, 0, 0]),
            }
        }
        match x.hit {
            Some(h) => rv.extend([1, word(h, field)]),
            None => rv.extend([0, 0]),
        }
        rows.push(&sv, &rv);
    }
    rows.done()
}
