//! `simulate --trace DIR`: the work the timing model replays and its per-item event
//! log, as `$readmemh` files an RTL test bench loads, with a `manifest.json` naming
//! every file's word layout and counts (docs/simulate.md §Trace). An RTL implementation
//! of the pipeline driven by the same work can be compared with the model item by item.

use super::bounds::visited;
use super::charge::{self, Payload};
use super::config::{Discipline, TimingConfig};
use super::sim::{EventKind, Run, item_id};
use crate::field::Kind;
use crate::pipeline::{CHILDREN, FunctionUnit, UnitId, WorkTree, child_position};
use std::fmt::Write as _;
use std::path::Path;

/// One field of a trace word: its name and its width in hex digits (4 bits each).
type Field = (&'static str, usize);

/// `events.hex`: `cycle kind part item arg`, 168 bits.
pub const EVENT_FIELDS: [Field; 5] = [
    ("cycle", 16),
    ("kind", 2),
    ("part", 4),
    ("item", 12),
    ("arg", 8),
];
/// `tiles.hex`: the tiles replayed, depth first.
pub const TILE_FIELDS: [Field; 7] = [
    ("item", 12),
    ("ct_ops", 8),
    ("pmu_ops", 8),
    ("et_ops", 8),
    ("quadrics", 8),
    ("survivors", 2),
    ("computed", 2),
];
/// `pixels.hex`: the pixels reached, in the order the envelope tester's parents are
/// replayed (the BDU's input order may differ: contexts interleave).
pub const PIXEL_FIELDS: [Field; 5] = [
    ("item", 12),
    ("bdu_ops", 8),
    ("spans", 8),
    ("quadrics", 8),
    ("ray", 8),
];
/// `rays.hex`: per ray (`ray` − 1 of `pixels.hex`), the root solver's work.
pub const RAY_FIELDS: [Field; 17] = [
    ("evals_point", 8),
    ("evals_segment", 8),
    ("evals_arc", 8),
    ("evals_triangle", 8),
    ("evals_plane", 8),
    ("rounds_point", 8),
    ("rounds_segment", 8),
    ("rounds_arc", 8),
    ("rounds_triangle", 8),
    ("rounds_plane", 8),
    ("pieces", 8),
    ("conversions", 8),
    ("halvings", 8),
    ("root_checks", 8),
    ("atan2", 8),
    ("recip", 8),
    ("sqrt", 8),
];

/// `tree.hex`: per tile of `tiles.hex` (same order), each child `k` (top-left,
/// top-right, bottom-left, bottom-right): the line of its record in `tiles.hex` (a tile
/// child) or `pixels.hex` (a pixel child) when it survived, and its pixels inside the
/// image when it was culled (the background the framebuffer writes).
pub const TREE_FIELDS: [Field; 8] = [
    ("child0", 8),
    ("cull0", 8),
    ("child1", 8),
    ("cull1", 8),
    ("child2", 8),
    ("cull2", 8),
    ("child3", 8),
    ("cull3", 8),
];

/// One line of hex words, fields most significant first.
fn line(out: &mut String, fields: &[Field], values: &[u64]) {
    for (&(_, w), &v) in fields.iter().zip(values) {
        let _ = write!(out, "{v:0w$x}");
    }
    out.push('\n');
}

/// The layout of one file in the manifest: its word width and fields, lsb of each.
fn layout(fields: &[Field], rows: usize) -> serde_json::Value {
    let bits: usize = fields.iter().map(|f| 4 * f.1).sum();
    let mut lsb = bits;
    let f: Vec<_> = fields
        .iter()
        .map(|&(name, w)| {
            lsb -= 4 * w;
            serde_json::json!({"name": name, "msb": lsb + 4 * w - 1, "lsb": lsb})
        })
        .collect();
    serde_json::json!({"word_bits": bits, "words": rows, "fields": f})
}

/// Writes the trace of `run` (which recorded its events) of `tree` under `cfg` into
/// `dir`: `events.hex`, `tiles.hex`, `pixels.hex`, `rays.hex`, `tree.hex`,
/// `manifest.json`, and `params.f`, the parameters of the RTL pipeline top
/// (`hw_model/rtl/pipeline/pipeline_top.v`) for this configuration and work.
pub fn write(
    dir: &Path,
    tree: &WorkTree,
    run: &Run,
    cfg: &TimingConfig,
    has_pmu: bool,
    header: serde_json::Value,
) -> Result<(), crate::Error> {
    std::fs::create_dir_all(dir).map_err(|e| crate::Error::io(dir, e))?;
    let mut ev = String::with_capacity(run.events.len() * 43);
    let mut by_kind = std::collections::BTreeMap::<String, u64>::new();
    for e in &run.events {
        line(
            &mut ev,
            &EVENT_FIELDS,
            &[e.cycle, e.kind as u64, e.part as u64, e.item, e.arg as u64],
        );
        let name = serde_json::to_value(e.kind)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default();
        *by_kind.entry(name).or_default() += 1;
    }
    let (tiles, pixels) = visited(tree);
    let mut ts = String::new();
    for &(level, x, y) in &tiles {
        let w = tree.tile(level, x, y);
        line(
            &mut ts,
            &TILE_FIELDS,
            &[
                item_id(level, x, y),
                w.ct_ops as u64,
                w.pmu_ops as u64,
                w.et_ops as u64,
                w.quadrics as u64,
                w.survivors as u64,
                w.computed as u64,
            ],
        );
    }
    let mut ps = String::new();
    for &(x, y) in &pixels {
        let p = tree.pixel(x, y);
        line(
            &mut ps,
            &PIXEL_FIELDS,
            &[
                item_id(tree.levels, x, y),
                p.bdu_ops as u64,
                p.spans as u64,
                p.quadrics as u64,
                p.ray as u64,
            ],
        );
    }
    let tile_line: std::collections::HashMap<_, _> =
        tiles.iter().enumerate().map(|(i, &t)| (t, i)).collect();
    let pixel_line: std::collections::HashMap<_, _> =
        pixels.iter().enumerate().map(|(i, &p)| (p, i)).collect();
    let mut tr = String::new();
    let mut culls = 0usize;
    for &(level, x, y) in &tiles {
        let w = tree.tile(level, x, y);
        let mut v = Vec::with_capacity(8);
        for (k, &c) in CHILDREN.iter().enumerate() {
            let (cx, cy) = child_position(x, y, c);
            let child = if w.survivors & (1 << k) == 0 {
                u32::MAX as usize
            } else if level + 1 == tree.levels {
                pixel_line[&(cx, cy)]
            } else {
                tile_line[&(level + 1, cx, cy)]
            };
            let cull = if w.computed & !w.survivors & (1 << k) != 0 {
                culls += 1;
                pixels_inside(tree, level + 1, cx, cy)
            } else {
                0
            };
            v.extend([child as u64, cull as u64]);
        }
        line(&mut tr, &TREE_FIELDS, &v);
    }
    let params = rtl_params(tree, cfg, has_pmu, tiles.len(), pixels.len(), culls);
    let mut rs = String::new();
    for r in &tree.rays {
        let mut v: Vec<u64> = r.evals.iter().chain(&r.rounds).map(|&n| n as u64).collect();
        v.extend([r.pieces, r.conversions, r.halvings, r.root_checks].map(u64::from));
        v.extend(r.fu.iter().map(|&n| n as u64));
        line(&mut rs, &RAY_FIELDS, &v);
    }
    let kinds: serde_json::Map<_, _> = [
        EventKind::Issue,
        EventKind::Retire,
        EventKind::Push,
        EventKind::Pop,
        EventKind::StackPush,
        EventKind::StackPop,
        EventKind::Steal,
        EventKind::Spill,
        EventKind::Refill,
        EventKind::Write,
        EventKind::Fill,
        EventKind::Cull,
    ]
    .iter()
    .map(|&k| {
        let name = serde_json::to_value(k).unwrap_or_default();
        (
            name.as_str().unwrap_or_default().to_string(),
            (k as u8).into(),
        )
    })
    .collect();
    let manifest = serde_json::json!({
        "format": "convpipe timing trace 1",
        "run": header,
        "cycles": run.cycles,
        "item_id": "level << 40 | y << 20 | x (pixels at level = levels)",
        "levels": tree.levels,
        "width": tree.width,
        "height": tree.height,
        "event_kinds": kinds,
        "parts": {
            "units": "0 coefficient_transformer, 1 perturbation_max, 2 envelope_tester, 3 binary_depth, 4 root_solver, 5 framebuffer, 6 dispatch",
            "links": "0 ctx_to_ct, 1 ct_to_pmu (ct_to_et without a PMU), 2 pmu_to_et, 3 et_to_bdu, 4 bdu_to_rs, 5 rs_to_fb",
            "contexts": "stack_push, stack_pop, steal, spill, refill: the context index"
        },
        "events_by_kind": by_kind,
        "files": {
            "events.hex": layout(&EVENT_FIELDS, run.events.len()),
            "tiles.hex": layout(&TILE_FIELDS, tiles.len()),
            "pixels.hex": layout(&PIXEL_FIELDS, pixels.len()),
            "rays.hex": layout(&RAY_FIELDS, tree.rays.len()),
            "tree.hex": layout(&TREE_FIELDS, tiles.len()),
        },
        "params.f": "the -G parameter lines of hw_model/rtl/pipeline/pipeline_top.v for this configuration and work",
    });
    for (name, text) in [
        ("events.hex", ev),
        ("tiles.hex", ts),
        ("pixels.hex", ps),
        ("rays.hex", rs),
        ("tree.hex", tr),
        ("params.f", params),
        (
            "manifest.json",
            serde_json::to_string_pretty(&manifest).unwrap_or_default(),
        ),
    ] {
        crate::io::write_bytes(&dir.join(name), text.as_bytes())?;
    }
    Ok(())
}

/// The pixels of child tile `(x, y)` at `level` inside the image.
fn pixels_inside(tree: &WorkTree, level: u32, x: u32, y: u32) -> u32 {
    let side = 1u32 << (tree.levels - level);
    let (x0, y0) = (x * side, y * side);
    side.min(tree.width.saturating_sub(x0)) * side.min(tree.height.saturating_sub(y0))
}

/// `params.f`: one `-GNAME=value` line per parameter of the RTL pipeline top, from the
/// configuration (raw values: the RTL applies the model's `max(1, ·)` itself) and the
/// work's sizes; the primitive buffer's residency is the model's
/// (`sim::record_residency`).
fn rtl_params(
    tree: &WorkTree,
    cfg: &TimingConfig,
    has_pmu: bool,
    tiles: usize,
    pixels: usize,
    culls: usize,
) -> String {
    let mut v: Vec<(String, u64)> = vec![
        ("LEVELS".into(), tree.levels as u64),
        ("IMG_W".into(), tree.width as u64),
        ("IMG_H".into(), tree.height as u64),
        ("N_TILES".into(), tiles.max(1) as u64),
        ("N_PIXELS".into(), pixels.max(1) as u64),
        ("N_RAYS".into(), tree.rays.len().max(1) as u64),
        ("HAS_PMU".into(), has_pmu as u64),
        ("STALL".into(), (cfg.discipline == Discipline::Stall) as u64),
        ("CONTEXTS".into(), cfg.contexts.max(1) as u64),
        ("STACK_DEPTH".into(), cfg.stack_depth.max(1) as u64),
        (
            "COEF_BUF".into(),
            cfg.memory.coefficient_buffer.min(i32::MAX as u64),
        ),
    ];
    for u in UnitId::ALL {
        let t = cfg.units.get(u);
        let p = match u {
            UnitId::CoefficientTransformer => "CT",
            UnitId::PerturbationMax => "PMU",
            UnitId::EnvelopeTester => "ET",
            UnitId::BinaryDepth => "BDU",
            UnitId::RootSolver => "RS",
        };
        v.extend([
            (format!("{p}_LAT"), t.latency as u64),
            (format!("{p}_IV"), t.interval as u64),
            (format!("{p}_LANES"), t.lanes as u64),
            (format!("{p}_INFL"), t.in_flight() as u64),
            (format!("{p}_RTL"), 0),
        ]);
    }
    let rs = &cfg.units.root_solver;
    for k in Kind::ALL {
        let s = rs.field.get(k);
        v.push((format!("FLD_LAT_{}", k as usize), s.latency as u64));
        v.push((format!("FLD_IV_{}", k as usize), s.interval as u64));
    }
    v.push(("POLY_LAT".into(), rs.polynomial.latency as u64));
    v.push(("POLY_IV".into(), rs.polynomial.interval as u64));
    for f in FunctionUnit::ALL {
        let t = rs.function_unit(f);
        v.push((format!("FU_LAT_{}", f as usize), t.latency as u64));
        v.push((format!("FU_IV_{}", f as usize), t.interval as u64));
        v.push((format!("FU_LANES_{}", f as usize), t.lanes as u64));
    }
    let f = &cfg.fifos;
    v.extend([
        ("D_CTX_CT".into(), f.ctx_to_ct.max(1) as u64),
        ("D_CT_PMU".into(), f.ct_to_pmu.max(1) as u64),
        ("D_PMU_ET".into(), f.pmu_to_et.max(1) as u64),
        ("D_ET_BDU".into(), f.et_to_bdu.max(1) as u64),
        ("D_BDU_RS".into(), f.bdu_to_rs.max(1) as u64),
        ("D_RS_FB".into(), f.rs_to_fb.max(1) as u64),
        ("BEAT_W".into(), f.width.max(1) as u64),
        ("COEF_BITS".into(), cfg.coef_bits as u64),
        ("PERT_BITS".into(), cfg.pert_bits as u64),
        ("FIELD_BITS".into(), cfg.field_bits as u64),
        ("PIXEL_BYTES".into(), cfg.memory.pixel_bytes as u64),
        (
            "MEM_BW".into(),
            ((cfg.memory.bytes_per_cycle * 65536.0).round() as u64).max(1),
        ),
        ("MEM_LAT".into(), cfg.memory.latency as u64),
    ]);
    // The primitive buffer holds the records of the scene's first primitives that fit.
    let pay = Payload::new(cfg);
    let (missing, count, used) =
        super::sim::record_residency(tree, &pay, cfg.memory.primitive_buffer);
    for k in Kind::ALL {
        let i = k as usize;
        v.push((format!("REC_MISS_{i}"), missing[i]));
        v.push((format!("REC_CNT_{i}"), count[i].max(1)));
        v.push((format!("REC_WORDS_{i}"), charge::record_words(k)));
    }
    v.push(("SCENE_HELD".into(), used));
    // Storage bounds: every tile could spill from one context; every cull waits for
    // the framebuffer at once.
    v.push(("SPILL_MAX".into(), tiles.max(1) as u64));
    v.push(("FILLQ".into(), culls.max(1) as u64));
    let mut s = String::new();
    for (name, val) in v {
        let _ = writeln!(s, "-G{name}={val}");
    }
    s
}
