//! `simulate --trace DIR`: the work the timing model replays and its per-item event
//! log, as `$readmemh` files an RTL test bench loads, with a `manifest.json` naming
//! every file's word layout and counts (docs/simulate.md §Trace). An RTL implementation
//! of the pipeline driven by the same work can be compared with the model item by item.

use super::bounds::visited;
use super::sim::{EventKind, Run, item_id};
use crate::pipeline::WorkTree;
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

/// Writes the trace of `run` (which recorded its events) of `tree` into `dir`:
/// `events.hex`, `tiles.hex`, `pixels.hex`, `rays.hex` and `manifest.json`.
pub fn write(
    dir: &Path,
    tree: &WorkTree,
    run: &Run,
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
        },
    });
    for (name, text) in [
        ("events.hex", ev),
        ("tiles.hex", ts),
        ("pixels.hex", ps),
        ("rays.hex", rs),
        (
            "manifest.json",
            serde_json::to_string_pretty(&manifest).unwrap_or_default(),
        ),
    ] {
        crate::io::write_bytes(&dir.join(name), text.as_bytes())?;
    }
    Ok(())
}
