//! Memory images: what a target's RTL reads besides its stimulus, as `$readmemh` files
//! `DIR/<target>.<name>.mem.hex` (one word a line, address 0 first), each described in
//! the manifest like a stimulus word (fields, formats) with its depth.
//!
//! - `coefficient_transformer.shells`: every node of every shell over the root tile,
//!   the traversal's level-0 input.
//! - `root_solver.primitives`: per primitive its kind and its slot in the kind's table;
//!   `root_solver.<kind>`: per primitive of that kind every constant its closed form, its
//!   field bound and the clamp read, in the field format (docs/units.md, root solver);
//!   `root_solver.triangle_rule`: the triangles' far-field rule (144 points each);
//!   `root_solver.consts`: the threshold and every constant the solver forms from the
//!   configuration; `root_solver.depth`: the eye depth of every leaf-cell boundary (the
//!   leaf-to-depth mapping of the spans).
//! - `root_solver.field.<kind>.table` (and `.rule`): the kind's table for the field
//!   evaluator alone.
//! - `root_solver.{recip,sqrt,atan2}.*`: the function units' ROMs.

use super::layout::{Layout, bits_for};
use super::pack::{COEF_NAMES, KIND_BITS, PARENT_BITS, Shape};
use super::target::Target;
use super::{MemoryInfo, WordInfo};
use crate::Error;
use crate::arith::fixed::{Datapath, Format, Fx};
use crate::camera::Camera;
use crate::field::{Kind, Primitive};
use crate::pipeline::{FunctionUnit, RootOptions, UnitId};
use crate::scene::Projection;
use crate::traversal::Setup;
use crate::units::field_bound::Bound;
use std::io::Write;
use std::path::Path;

/// One memory image: its layout and rows.
#[derive(Clone, Debug)]
pub struct Memory {
    /// What it is; the file is `<target>.<name>.mem.hex`.
    pub name: String,
    /// One row's fields.
    pub layout: Layout,
    /// The rows' field values.
    pub rows: Vec<Vec<u64>>,
}

impl Memory {
    fn new(name: impl Into<String>, layout: Layout) -> Self {
        Memory {
            name: name.into(),
            layout,
            rows: Vec::new(),
        }
    }

    /// The image as `$readmemh` text, one row per line (what [`Memory::write`] writes).
    pub fn hex(&self) -> String {
        let mut out = String::new();
        for r in &self.rows {
            self.layout.hex(r, &mut out);
            out.push('\n');
        }
        out
    }

    /// Writes it as `dir/<target>.<name>.mem.hex`; its manifest entry.
    pub fn write(&self, dir: &Path, target: &str) -> Result<MemoryInfo, Error> {
        let file = format!("{target}.{}.mem.hex", self.name);
        let p = dir.join(&file);
        let f = std::fs::File::create(&p).map_err(|e| Error::io(&p, e))?;
        let mut w = std::io::BufWriter::new(f);
        let mut line = String::new();
        for r in &self.rows {
            line.clear();
            self.layout.hex(r, &mut line);
            line.push('\n');
            w.write_all(line.as_bytes()).map_err(|e| Error::io(&p, e))?;
        }
        w.flush().map_err(|e| Error::io(&p, e))?;
        Ok(MemoryInfo {
            name: self.name.clone(),
            depth: self.rows.len(),
            word: WordInfo::of(&file, &self.layout),
        })
    }
}

/// What the memory images are made of.
pub struct Sources<'a> {
    /// The configuration's layouts.
    pub shape: &'a Shape,
    /// The field datapath.
    pub field: Datapath,
    /// The coefficient datapath.
    pub coef: Datapath,
    /// The scene's primitives and threshold.
    pub prims: &'a [Primitive],
    /// See `prims`.
    pub threshold: f64,
    /// The shells over the root box, the camera.
    pub setup: &'a Setup,
    /// The root solver's options.
    pub root: &'a RootOptions,
}

/// A kind's code in `root_solver.primitives`.
pub fn kind_code(k: Kind) -> u64 {
    Kind::ALL.iter().position(|&x| x == k).unwrap_or(0) as u64
}

/// The field word of the float `x` (converted as the model converts its constants).
fn fw(x: f64, dp: Datapath) -> u64 {
    Fx::from_f64(x, dp).to_bits()
}

/// Every constant name of a kind's table row: the closed form's, then the bound's
/// (`bound.` before each).
pub fn table_names(kind: Kind) -> Vec<String> {
    let mut n = Primitive::constant_names(kind);
    let proto = Primitive::from_constants(
        kind,
        &vec![1.0; n.len()],
        &if kind == Kind::Triangle {
            vec![[0.0; 4]; triangle_rule_len()]
        } else {
            Vec::new()
        },
    );
    if let Some(p) = proto {
        n.extend(
            Bound::new(&p)
                .constants()
                .into_iter()
                .map(|(b, _)| format!("bound.{b}")),
        );
    }
    n
}

/// Points of a triangle's far-field rule.
pub fn triangle_rule_len() -> usize {
    let t = Primitive::new(
        Kind::Triangle,
        crate::field::Skeleton::Triangle {
            vertices: [glam::DVec3::ZERO, glam::DVec3::X, glam::DVec3::Y],
        },
        crate::field::Material {
            radius: 1.0,
            roundness: 1.0,
            color: [0.5; 3],
        },
        0.5,
    )
    .expect("a valid triangle");
    t.rule_constants().len()
}

/// The layout of a kind's table row: every constant a field word, flags one bit.
fn table_layout(kind: Kind, f: Format) -> Layout {
    let mut l = Layout::new();
    for n in table_names(kind) {
        if is_flag(&n) {
            l.flag(n);
        } else {
            l.fixed(n, f);
        }
    }
    l
}

fn is_flag(name: &str) -> bool {
    matches!(name, "full" | "folded")
}

/// A kind's table: one row per primitive of the kind, in scene order.
fn kind_table(name: &str, kind: Kind, src: &Sources<'_>) -> Memory {
    let mut m = Memory::new(name, table_layout(kind, src.field.format()));
    for p in src.prims.iter().filter(|p| p.kind() == kind) {
        let mut row = Vec::new();
        let consts = p.constants();
        let bound = Bound::new(p).constants();
        for (n, v) in consts.iter().chain(&bound) {
            row.push(if is_flag(n) {
                u64::from(*v >= 0.5)
            } else {
                fw(*v, src.field)
            });
        }
        m.rows.push(row);
    }
    m
}

/// The triangles' far-field rules, `triangle_rule_len()` rows per triangle.
fn rule_table(name: &str, src: &Sources<'_>) -> Memory {
    let mut l = Layout::new();
    for n in ["x", "y", "z", "cw"] {
        l.fixed(n, src.field.format());
    }
    let mut m = Memory::new(name, l);
    for p in src.prims.iter().filter(|p| p.kind() == Kind::Triangle) {
        for r in p.rule_constants() {
            m.rows.push(r.iter().map(|&x| fw(x, src.field)).collect());
        }
    }
    m
}

/// The names of `root_solver.consts`' fields, in order (fixed by the configuration).
fn consts_layout(src: &Sources<'_>) -> (Layout, Vec<u64>) {
    let f = src.field.format();
    let o = src.root;
    let dp = src.field;
    let cam: &Camera = &src.setup.camera;
    let mut l = Layout::new();
    let mut v = Vec::new();
    let fixed = |l: &mut Layout, v: &mut Vec<u64>, n: &str, x: Fx| {
        l.fixed(n, f);
        v.push(x.to_bits());
    };
    let t = Fx::from_f64(src.threshold, dp);
    fixed(&mut l, &mut v, "t", t);
    let rt = Fx::from_f64(o.refine_tol, dp);
    fixed(&mut l, &mut v, "refine_tol", rt);
    fixed(&mut l, &mut v, "tol", t * rt);
    let k = o.field_clamp;
    let cap = if k > 0.0 && k.is_finite() {
        Fx::from_f64(src.threshold * k.max(1.0), dp)
    } else {
        dp.zero()
    };
    fixed(&mut l, &mut v, "cap", cap);
    fixed(&mut l, &mut v, "third", Fx::from_f64(1.0 / 3.0, dp));
    let nsub = o.subintervals.max(1);
    for m in 1..nsub {
        let x = Fx::from_f64(f64::from(m) / f64::from(nsub), dp);
        fixed(&mut l, &mut v, &format!("node{m}"), x);
    }
    fixed(
        &mut l,
        &mut v,
        "max_piece_widths",
        Fx::from_f64(o.max_piece_widths, dp),
    );
    fixed(&mut l, &mut v, "near", Fx::from_f64(cam.near, dp));
    fixed(&mut l, &mut v, "far", Fx::from_f64(cam.far, dp));
    for (n, x) in [
        ("forward_x", cam.forward.x),
        ("forward_y", cam.forward.y),
        ("forward_z", cam.forward.z),
    ] {
        fixed(&mut l, &mut v, n, Fx::from_f64(x, dp));
    }
    for (n, b) in [
        ("clamp", k > 0.0 && k.is_finite()),
        ("adaptive", o.adaptive),
        ("root_check", o.root_check),
        ("tangent_check", o.tangent_check),
        ("segment_bound", o.segment_bound),
        ("perspective", cam.projection == Projection::Perspective),
    ] {
        l.flag(n);
        v.push(u64::from(b));
    }
    for (n, x, bits) in [
        ("subintervals", u64::from(nsub), 7),
        ("max_refine", u64::from(o.max_refine), 5),
        ("root_levels", u64::from(o.root_levels), 6),
        ("ray_refine_budget", u64::from(o.ray_refine_budget), 21),
    ] {
        l.uint(n, bits);
        v.push(x);
    }
    (l, v)
}

/// The memory images of `target`.
pub fn of(target: Target, src: &Sources<'_>) -> Vec<Memory> {
    let f = src.field.format();
    match target {
        Target::Unit(UnitId::CoefficientTransformer) => {
            let mut l = Layout::new();
            l.uint("shell", bits_for(u64::from(src.shape.shells.max(1) - 1)))
                .uint("node", PARENT_BITS)
                .uint("parent", PARENT_BITS);
            for n in COEF_NAMES {
                l.fixed(n, src.coef.format());
            }
            let mut m = Memory::new("shells", l);
            for (k, s) in src.setup.shells.iter().enumerate() {
                if s.extent.is_some_and(|e| e.empty) {
                    continue;
                }
                for (q, c) in s.coefs.iter().enumerate() {
                    let mut row = vec![k as u64, q as u64, u64::from(s.tree.parent[q])];
                    row.extend(c.iter().map(|&x| Fx::from_f64(x, src.coef).to_bits()));
                    m.rows.push(row);
                }
            }
            vec![m]
        }
        Target::Unit(UnitId::RootSolver) => {
            let mut l = Layout::new();
            l.uint("kind", KIND_BITS)
                .uint("slot", src.shape.prim_bits());
            let mut prims = Memory::new("primitives", l);
            let mut slots = [0u64; 5];
            for p in src.prims {
                let k = kind_code(p.kind()) as usize;
                prims.rows.push(vec![k as u64, slots[k]]);
                slots[k] += 1;
            }
            let mut out = vec![prims];
            for k in Kind::ALL {
                if src.prims.iter().any(|p| p.kind() == k) {
                    out.push(kind_table(k.name(), k, src));
                }
            }
            if src.prims.iter().any(|p| p.kind() == Kind::Triangle) {
                out.push(rule_table("triangle_rule", src));
            }
            let (l, v) = consts_layout(src);
            let mut c = Memory::new("consts", l);
            c.rows.push(v);
            out.push(c);
            let mut l = Layout::new();
            l.fixed("z", f);
            let mut d = Memory::new("depth", l);
            let levels = src.shape.depth_levels;
            let cells = (1u64 << levels) as f64;
            let cam = &src.setup.camera;
            for k in 0..=(1u64 << levels) {
                let zn = -1.0 + 2.0 * k as f64 / cells;
                d.rows.push(vec![fw(cam.ndc_to_eye_z(zn), src.field)]);
            }
            out.push(d);
            out
        }
        Target::Field(k) => {
            let mut v = vec![kind_table("table", k, src)];
            if k == Kind::Triangle {
                v.push(rule_table("rule", src));
            }
            v
        }
        Target::Function(u) => funit_memories(u, src.field),
        _ => Vec::new(),
    }
}

/// A function unit's ROMs, as memory images: 64-bit words at the kernel's scale.
pub fn funit_memories(u: FunctionUnit, dp: Datapath) -> Vec<Memory> {
    let rom = |name: &str, f: Format, words: Vec<u64>| {
        let mut l = Layout::new();
        l.fixed("word", f);
        let mut m = Memory::new(name, l);
        m.rows = words.into_iter().map(|w| vec![w]).collect();
        m
    };
    let kernel = Format::unsigned(64, crate::arith::funits::KERNEL_FRAC as i8);
    let cordic = Format::signed(64, crate::arith::funits::CORDIC_FRAC as i8);
    let i = dp.info();
    match u {
        FunctionUnit::Recip => vec![rom("table", kernel, i.recip.table().to_vec())],
        FunctionUnit::Sqrt => vec![rom("table", kernel, i.rsqrt.table().to_vec())],
        FunctionUnit::Atan2 => {
            let angles = i.cordic.angles().iter().map(|&a| a as u64).collect();
            vec![
                rom("angles", cordic, angles),
                rom("consts", cordic, super::funits::cordic_consts().to_vec()),
            ]
        }
    }
}
