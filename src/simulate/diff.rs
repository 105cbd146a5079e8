//! Two simulations side by side (`convpipe diff A/report.json B/report.json`,
//! `simulate --baseline CONFIG`): throughput, bottleneck, per-unit utilisation, FIFO
//! maxima, area and error of each, with the delta B − A, in the terminal and as a page.
//! It reads the `report.json`s `simulate` writes, so two runs made months apart compare
//! as well as two made now.

use super::page::{document, esc};
use crate::Error;
use crate::pipeline::{LinkId, UnitId};
use serde_json::Value;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The figures of one `report.json` a diff compares.
#[derive(Clone, Debug, PartialEq)]
pub struct Figures {
    /// The file read.
    pub file: PathBuf,
    /// The scene's name and file.
    pub scene: String,
    /// The scene file the run read.
    pub scene_file: String,
    /// The configuration file the run read.
    pub config_file: String,
    /// SHA-256 of the configuration text, when the report has it.
    pub config_sha256: Option<String>,
    /// Image size.
    pub width: u64,
    /// Image size.
    pub height: u64,
    /// Cycles of the frame.
    pub cycles: u64,
    /// Clock, MHz.
    pub clock_mhz: f64,
    /// Frames per second at the clock.
    pub fps: f64,
    /// Pixels per cycle.
    pub pixels_per_cycle: f64,
    /// The unit that bounds the frame.
    pub bottleneck: String,
    /// Per unit (by name): busy share of the frame, stalled share, starved share.
    pub units: BTreeMap<String, [f64; 3]>,
    /// Per FIFO (by name): its depth and largest occupancy.
    pub fifos: BTreeMap<String, (u64, u64)>,
    /// Total area, adder-bit equivalents.
    pub area: f64,
    /// Area per unit (the cost model's rows), in its order.
    pub area_units: Vec<(String, f64)>,
    /// Pixels one model hit and the other did not.
    pub coverage_mismatch: u64,
    /// 99th percentile of |depth error| in 16-bit LSBs of the depth range.
    pub depth_p99_lsb16: f64,
    /// Largest |depth error|, scene units.
    pub depth_max_abs: f64,
    /// Largest normal angle error, degrees.
    pub normal_max_deg: f64,
    /// PSNR of the shaded images, dB (200 = identical).
    pub psnr_db: f64,
    /// Results that wrapped or saturated, over every datapath.
    pub overflows: u64,
}

/// The PSNR `compare` reports for identical images.
const IDENTICAL_DB: f64 = crate::report::compare::PSNR_CAP_DB;

fn missing(file: &Path, key: &str, want: &str) -> Error {
    Error::input(
        file,
        key,
        format!("expected {want}; is this a report.json written by `convpipe simulate`?"),
    )
}

impl Figures {
    /// Read the figures of a `report.json`; a missing or mistyped key is an input error
    /// naming it.
    pub fn from_json(v: &Value, file: &Path) -> Result<Self, Error> {
        let at = |key: &str| -> Option<&Value> { key.split('.').try_fold(v, |v, k| v.get(k)) };
        let u = |key: &str| {
            at(key)
                .and_then(Value::as_u64)
                .ok_or_else(|| missing(file, key, "a whole number"))
        };
        let f = |key: &str| {
            at(key)
                .and_then(Value::as_f64)
                .ok_or_else(|| missing(file, key, "a number"))
        };
        let s = |key: &str| {
            at(key)
                .and_then(Value::as_str)
                .map(str::to_string)
                .ok_or_else(|| missing(file, key, "a string"))
        };
        let obj = |key: &str| {
            at(key)
                .and_then(Value::as_object)
                .ok_or_else(|| missing(file, key, "a table"))
        };
        let mut units = BTreeMap::new();
        for (name, r) in obj("units")? {
            let share = |k: &str| {
                r.get(k)
                    .and_then(Value::as_f64)
                    .ok_or_else(|| missing(file, &format!("units.{name}.{k}"), "a number"))
            };
            let cycles = u("cycles")?.max(1) as f64;
            units.insert(
                name.clone(),
                [
                    share("busy")? / cycles,
                    share("stalled")? / cycles,
                    share("starved")? / cycles,
                ],
            );
        }
        let mut fifos = BTreeMap::new();
        for (name, r) in obj("fifos")? {
            let n = |k: &str| {
                r.get(k)
                    .and_then(Value::as_u64)
                    .ok_or_else(|| missing(file, &format!("fifos.{name}.{k}"), "a whole number"))
            };
            fifos.insert(name.clone(), (n("depth")?, n("max_occupancy")?));
        }
        let area_units = at("cost.per_unit")
            .and_then(Value::as_array)
            .ok_or_else(|| missing(file, "cost.per_unit", "a list"))?
            .iter()
            .enumerate()
            .map(|(k, r)| {
                let name = r.get("name").and_then(Value::as_str);
                let total = r.get("total").and_then(Value::as_f64);
                match (name, total) {
                    (Some(n), Some(t)) => Ok((n.to_string(), t)),
                    _ => Err(missing(
                        file,
                        &format!("cost.per_unit[{k}]"),
                        "a name and a total",
                    )),
                }
            })
            .collect::<Result<Vec<_>, _>>()?;
        let overflows = obj("datapaths")?
            .values()
            .map(|d| {
                ["wraps", "saturations"]
                    .iter()
                    .filter_map(|k| d.get(*k).and_then(Value::as_u64))
                    .sum::<u64>()
            })
            .sum();
        Ok(Figures {
            file: file.to_path_buf(),
            scene: s("scene")?,
            scene_file: s("scene_file")?,
            config_file: s("config_file")?,
            config_sha256: at("provenance.config_sha256")
                .and_then(Value::as_str)
                .map(str::to_string),
            width: u("width")?,
            height: u("height")?,
            cycles: u("cycles")?,
            clock_mhz: f("clock_mhz")?,
            fps: f("fps")?,
            pixels_per_cycle: f("pixels_per_cycle")?,
            bottleneck: s("bottleneck")?,
            units,
            fifos,
            area: f("cost.total")?,
            area_units,
            coverage_mismatch: u("error.coverage_mismatch")?,
            depth_p99_lsb16: f("error.depth_p99_lsb16")?,
            depth_max_abs: f("error.depth_max_abs")?,
            normal_max_deg: f("error.normal_max_deg")?,
            psnr_db: f("error.psnr_db")?,
            overflows,
        })
    }

    /// Read a `report.json` file.
    pub fn read(file: &Path) -> Result<Self, Error> {
        let text = std::fs::read_to_string(file).map_err(|e| match e.kind() {
            std::io::ErrorKind::NotFound => Error::input(
                file,
                "",
                "no such file; give a report.json or the directory `simulate --out` wrote it to",
            ),
            _ => Error::io(file, e),
        })?;
        let v: Value = serde_json::from_str(&text)
            .map_err(|e| Error::input(file, "", format!("not JSON: {e}")))?;
        Self::from_json(&v, file)
    }
}

/// Which way a figure is better.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Better {
    /// Fewer is better (cycles, area, error).
    Lower,
    /// More is better (fps, PSNR).
    Higher,
    /// Neither (a share of time, a depth).
    Neither,
}

/// One figure's value in one report.
#[derive(Clone, Debug, PartialEq)]
pub enum Val {
    /// A count: printed and differenced as a plain integer.
    Count(i128),
    /// A real with this many decimals.
    Real(f64, usize),
    /// A real printed in scientific notation.
    Sci(f64),
    /// A share of the frame (0..1), printed in %, differenced in percentage points.
    Share(f64),
    /// A PSNR, dB; the cap means identical images.
    Psnr(f64),
    /// A name (bottleneck, file).
    Text(String),
    /// The report has no such figure (a unit or FIFO only one pipeline has).
    Absent,
}

impl Val {
    /// As a table cell.
    pub fn show(&self) -> String {
        match self {
            Val::Count(n) => n.to_string(),
            Val::Real(v, d) => format!("{v:.d$}"),
            Val::Sci(v) => format!("{v:.3e}"),
            Val::Share(v) => format!("{:.1} %", 100.0 * v),
            Val::Psnr(v) if *v >= IDENTICAL_DB => "identical".into(),
            Val::Psnr(v) => format!("{v:.2} dB"),
            Val::Text(s) => s.clone(),
            Val::Absent => "—".into(),
        }
    }
}

/// A signed integer delta as engineers write one: `+1234`, `-1234`, `0`.
pub fn signed(d: i128) -> String {
    if d > 0 {
        format!("+{d}")
    } else {
        d.to_string()
    }
}

fn signed_real(d: f64, decimals: usize) -> String {
    let s = format!("{d:+.decimals$}");
    if s.trim_start_matches(['+', '-'])
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        format!("{:.decimals$}", 0.0)
    } else {
        s
    }
}

/// One line of a diff: a figure in A and in B, and how B differs.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// What the figure is.
    pub name: String,
    /// In the baseline (A).
    pub a: Val,
    /// In the run compared (B).
    pub b: Val,
    /// Which way is better.
    pub better: Better,
}

impl Row {
    fn new(name: impl Into<String>, a: Val, b: Val, better: Better) -> Self {
        Row {
            name: name.into(),
            a,
            b,
            better,
        }
    }

    /// B − A in the figure's own terms (`+1234`, `-3.2 pp`, `changed`), and B relative
    /// to A (`+12.5 %`) where that means something.
    pub fn delta(&self) -> (String, String) {
        let rel = |a: f64, b: f64| {
            if a == b || a == 0.0 || !a.is_finite() || !b.is_finite() {
                String::new()
            } else if (b / a).abs() >= 10.0 {
                let k = b / a;
                let d = if k.abs() >= 100.0 { 0 } else { 1 };
                format!("{k:.d$}× A")
            } else {
                signed_real(100.0 * (b - a) / a.abs(), 1) + " %"
            }
        };
        match (&self.a, &self.b) {
            (Val::Count(a), Val::Count(b)) => (signed(b - a), rel(*a as f64, *b as f64)),
            (Val::Real(a, d), Val::Real(b, _)) => (signed_real(b - a, *d), rel(*a, *b)),
            (Val::Sci(a), Val::Sci(b)) => {
                let d = b - a;
                let s = if d == 0.0 {
                    "0".into()
                } else {
                    format!("{d:+.3e}")
                };
                (s, rel(*a, *b))
            }
            (Val::Share(a), Val::Share(b)) => {
                (signed_real(100.0 * (b - a), 1) + " pp", String::new())
            }
            (Val::Psnr(a), Val::Psnr(b)) => match (*a >= IDENTICAL_DB, *b >= IDENTICAL_DB) {
                (true, true) => ("both identical".into(), String::new()),
                (false, false) => (signed_real(b - a, 2) + " dB", String::new()),
                (false, true) => ("now identical".into(), String::new()),
                (true, false) => ("no longer identical".into(), String::new()),
            },
            (Val::Text(a), Val::Text(b)) if a == b => ("same".into(), String::new()),
            (Val::Text(_), Val::Text(_)) => ("changed".into(), String::new()),
            (Val::Absent, Val::Absent) => (String::new(), String::new()),
            (Val::Absent, _) => ("only in B".into(), String::new()),
            (_, Val::Absent) => ("only in A".into(), String::new()),
            _ => ("changed".into(), String::new()),
        }
    }

    /// Whether B is better (`Some(true)`), worse (`Some(false)`) or neither.
    pub fn verdict(&self) -> Option<bool> {
        let num = |v: &Val| match v {
            Val::Count(n) => Some(*n as f64),
            Val::Real(x, _) | Val::Sci(x) | Val::Share(x) | Val::Psnr(x) => Some(*x),
            _ => None,
        };
        let (a, b) = (num(&self.a)?, num(&self.b)?);
        // Equal as printed is equal: no colour on a `0.0 pp`.
        if a == b
            || !self
                .delta()
                .0
                .chars()
                .any(|c| c.is_ascii_digit() && c != '0')
        {
            return None;
        }
        match self.better {
            Better::Lower => Some(b < a),
            Better::Higher => Some(b > a),
            Better::Neither => None,
        }
    }
}

/// A titled group of rows.
#[derive(Clone, Debug, PartialEq)]
pub struct Section {
    /// The group's title.
    pub title: &'static str,
    /// Its rows.
    pub rows: Vec<Row>,
}

/// Names in pipeline order: the units' (or FIFOs') known order first, the rest after.
fn ordered<'a>(known: &[&str], names: impl Iterator<Item = &'a String>) -> Vec<String> {
    let mut all: Vec<String> = names.cloned().collect();
    all.sort_by_key(|n| {
        (
            known.iter().position(|k| k == n).unwrap_or(usize::MAX),
            n.clone(),
        )
    });
    all.dedup();
    all
}

/// The sections of a diff of `a` (the baseline) and `b`.
pub fn sections(a: &Figures, b: &Figures) -> Vec<Section> {
    use Better::*;
    let count = |n: u64| Val::Count(n as i128);
    let mut out = vec![Section {
        title: "Throughput",
        rows: vec![
            Row::new("cycles per frame", count(a.cycles), count(b.cycles), Lower),
            Row::new(
                "frames per second",
                Val::Real(a.fps, 2),
                Val::Real(b.fps, 2),
                Higher,
            ),
            Row::new(
                "pixels per cycle",
                Val::Real(a.pixels_per_cycle, 5),
                Val::Real(b.pixels_per_cycle, 5),
                Higher,
            ),
            Row::new(
                "bottleneck",
                Val::Text(a.bottleneck.clone()),
                Val::Text(b.bottleneck.clone()),
                Neither,
            ),
        ],
    }];
    let unit_order: Vec<&str> = UnitId::ALL.iter().map(|u| u.name()).collect();
    let mut util = Vec::new();
    for name in ordered(&unit_order, a.units.keys().chain(b.units.keys())) {
        for (k, what) in [(0, "busy"), (1, "stalled"), (2, "starved")] {
            let v = |f: &Figures| f.units.get(&name).map_or(Val::Absent, |s| Val::Share(s[k]));
            util.push(Row::new(format!("{name} {what}"), v(a), v(b), Neither));
        }
    }
    out.push(Section {
        title: "Unit utilisation (share of each run's frame)",
        rows: util,
    });
    let mut link_order: Vec<&str> = Vec::new();
    for l in LinkId::ALL {
        for pmu in [true, false] {
            if l.exists(pmu) && !link_order.contains(&l.name_in(pmu)) {
                link_order.push(l.name_in(pmu));
            }
        }
    }
    let mut fifos = Vec::new();
    for name in ordered(&link_order, a.fifos.keys().chain(b.fifos.keys())) {
        let v = |f: &Figures, k: usize| {
            f.fifos
                .get(&name)
                .map_or(Val::Absent, |d| count(if k == 0 { d.0 } else { d.1 }))
        };
        fifos.push(Row::new(
            format!("{name} largest occupancy"),
            v(a, 1),
            v(b, 1),
            Neither,
        ));
        fifos.push(Row::new(format!("{name} depth"), v(a, 0), v(b, 0), Neither));
    }
    out.push(Section {
        title: "FIFOs",
        rows: fifos,
    });
    let area_order: Vec<&str> = a.area_units.iter().map(|(n, _)| n.as_str()).collect();
    let area_names: Vec<String> = a
        .area_units
        .iter()
        .chain(&b.area_units)
        .map(|(n, _)| n.clone())
        .collect();
    let mut area = vec![Row::new(
        "total (adder-bit equivalents)",
        Val::Count(a.area.round() as i128),
        Val::Count(b.area.round() as i128),
        Lower,
    )];
    for name in ordered(&area_order, area_names.iter()) {
        let v = |f: &Figures| {
            f.area_units
                .iter()
                .find(|(n, _)| *n == name)
                .map_or(Val::Absent, |(_, t)| Val::Count(t.round() as i128))
        };
        area.push(Row::new(name.clone(), v(a), v(b), Lower));
    }
    out.push(Section {
        title: "Area",
        rows: area,
    });
    out.push(Section {
        title: "Error against the golden model",
        rows: vec![
            Row::new(
                "coverage mismatch (pixels)",
                count(a.coverage_mismatch),
                count(b.coverage_mismatch),
                Lower,
            ),
            Row::new(
                "depth p99 |error| (16-bit LSB)",
                Val::Real(a.depth_p99_lsb16, 4),
                Val::Real(b.depth_p99_lsb16, 4),
                Lower,
            ),
            Row::new(
                "depth max |error| (scene units)",
                Val::Sci(a.depth_max_abs),
                Val::Sci(b.depth_max_abs),
                Lower,
            ),
            Row::new(
                "normal max error (degrees)",
                Val::Real(a.normal_max_deg, 4),
                Val::Real(b.normal_max_deg, 4),
                Lower,
            ),
            Row::new(
                "PSNR of the shaded images",
                Val::Psnr(a.psnr_db),
                Val::Psnr(b.psnr_db),
                Higher,
            ),
            Row::new(
                "overflows (wraps + saturations)",
                count(a.overflows),
                count(b.overflows),
                Lower,
            ),
        ],
    });
    out
}

/// What the reader must know before the numbers: the inputs, and when the two runs
/// rendered different work.
pub fn caveats(a: &Figures, b: &Figures) -> Vec<String> {
    let mut out = Vec::new();
    if a.scene_file != b.scene_file || a.scene != b.scene {
        out.push(format!(
            "the reports are of different scenes ({} and {}): the deltas compare different work",
            a.scene_file, b.scene_file
        ));
    }
    if (a.width, a.height) != (b.width, b.height) {
        out.push(format!(
            "the images differ in size ({}x{} and {}x{})",
            a.width, a.height, b.width, b.height
        ));
    }
    if a.config_sha256.is_some() && a.config_sha256 == b.config_sha256 {
        out.push("both runs read the same configuration text".into());
    }
    if a.clock_mhz != b.clock_mhz {
        out.push(format!(
            "the clocks differ ({} and {} MHz): compare cycles and fps both",
            a.clock_mhz, b.clock_mhz
        ));
    }
    out
}

/// The diff for a terminal: the inputs, then per section a table of A, B, B − A and the
/// relative change.
pub fn text(a: &Figures, b: &Figures) -> String {
    let mut o = format!(
        "A: {} ({} with {})\nB: {} ({} with {})\n",
        a.file.display(),
        a.scene_file,
        a.config_file,
        b.file.display(),
        b.scene_file,
        b.config_file
    );
    for c in caveats(a, b) {
        let _ = writeln!(o, "note: {c}");
    }
    let secs = sections(a, b);
    let w0 = secs
        .iter()
        .flat_map(|s| &s.rows)
        .map(|r| r.name.chars().count())
        .max()
        .unwrap_or(0);
    let cells: Vec<Vec<[String; 4]>> = secs
        .iter()
        .map(|s| {
            s.rows
                .iter()
                .map(|r| {
                    let (d, rel) = r.delta();
                    [r.a.show(), r.b.show(), d, rel]
                })
                .collect()
        })
        .collect();
    let w: Vec<usize> = (0..4)
        .map(|k| {
            cells
                .iter()
                .flatten()
                .map(|c| c[k].chars().count())
                .max()
                .unwrap_or(0)
                .max(["A", "B", "B - A", ""][k].len())
        })
        .collect();
    let pad = |s: &str, n: usize| format!("{}{s}", " ".repeat(n.saturating_sub(s.chars().count())));
    for (s, rows) in secs.iter().zip(&cells) {
        let _ = writeln!(
            o,
            "\n{}\n  {}  {}  {}  {}",
            s.title,
            " ".repeat(w0),
            pad("A", w[0]),
            pad("B", w[1]),
            pad("B - A", w[2])
        );
        for (r, c) in s.rows.iter().zip(rows) {
            let line = format!(
                "  {}{}  {}  {}  {}  {}",
                r.name,
                " ".repeat(w0.saturating_sub(r.name.chars().count())),
                pad(&c[0], w[0]),
                pad(&c[1], w[1]),
                pad(&c[2], w[2]),
                pad(&c[3], w[3])
            );
            let _ = writeln!(o, "{}", line.trim_end());
        }
    }
    o
}

/// Paired bars of each unit's busy share in A and B on a 0–100 % axis.
fn busy_svg(a: &Figures, b: &Figures) -> String {
    let unit_order: Vec<&str> = UnitId::ALL.iter().map(|u| u.name()).collect();
    let names = ordered(&unit_order, a.units.keys().chain(b.units.keys()));
    let (x0, w, row, top) = (210.0, 520.0, 34.0, 24.0);
    let h = top + row * names.len() as f64 + 30.0;
    let mut o = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"900\" height=\"{h}\" viewBox=\"0 0 900 {h}\" \
font-family=\"sans-serif\" font-size=\"12\" role=\"img\" aria-label=\"busy share per unit, A and B\">\
<rect x=\"{x0}\" y=\"4\" width=\"12\" height=\"12\" fill=\"#9aa5b1\"/><text x=\"{}\" y=\"14\">A (baseline)</text>\
<rect x=\"{}\" y=\"4\" width=\"12\" height=\"12\" fill=\"#1b7f6e\"/><text x=\"{}\" y=\"14\">B</text>",
        x0 + 16.0,
        x0 + 130.0,
        x0 + 146.0
    );
    let axis = top + row * names.len() as f64;
    for k in 0..=4 {
        let x = x0 + w * k as f64 / 4.0;
        let _ = write!(
            o,
            "<line x1=\"{x}\" y1=\"{top}\" x2=\"{x}\" y2=\"{}\" stroke=\"#d9d9d9\"/>\
<text x=\"{x}\" y=\"{}\" text-anchor=\"middle\">{} %</text>",
            axis + 4.0,
            axis + 17.0,
            25 * k
        );
    }
    for (k, name) in names.iter().enumerate() {
        let y = top + row * k as f64 + 3.0;
        let _ = write!(o, "<text x=\"0\" y=\"{}\">{}</text>", y + 17.0, esc(name));
        for (j, (f, c)) in [(a, "#9aa5b1"), (b, "#1b7f6e")].into_iter().enumerate() {
            let v = f.units.get(name).map_or(0.0, |s| s[0]);
            let yy = y + 14.0 * j as f64;
            let _ = write!(
                o,
                "<rect x=\"{x0}\" y=\"{yy}\" width=\"{:.1}\" height=\"12\" fill=\"{c}\">\
<title>{} busy in {}: {:.1} %</title></rect><text x=\"{:.1}\" y=\"{}\" font-size=\"11\">{:.1} %</text>",
                w * v,
                esc(name),
                ["A", "B"][j],
                100.0 * v,
                x0 + w * v + 5.0,
                yy + 10.0,
                100.0 * v
            );
        }
    }
    o + "</svg>"
}

/// The diff as one self-contained page.
pub fn html(a: &Figures, b: &Figures) -> String {
    let mut o = format!(
        "<header id=\"summary\"><h1>{} — A against B</h1><table>\
<tr><th></th><th class=\"l\">report</th><th class=\"l\">scene</th><th class=\"l\">configuration</th>\
<th class=\"l\">configuration SHA-256 (first 16 digits)</th></tr>",
        esc(&b.scene)
    );
    for (k, f) in [("A (baseline)", a), ("B", b)] {
        let sha = f.config_sha256.as_deref().unwrap_or("unknown");
        let _ = write!(
            o,
            "<tr><td>{k}</td><td class=\"l\"><code>{}</code></td><td class=\"l\"><code>{}</code></td>\
<td class=\"l\"><code>{}</code></td><td class=\"l\"><code title=\"{sha}\">{}</code></td></tr>",
            esc(&f.file.display().to_string()),
            esc(&f.scene_file),
            esc(&f.config_file),
            esc(&sha.chars().take(16).collect::<String>()),
            sha = esc(sha)
        );
    }
    o += "</table>";
    let cav = caveats(a, b);
    if !cav.is_empty() {
        o += "<ul class=\"why\">";
        for c in cav {
            let _ = write!(o, "<li>{}</li>", esc(&c));
        }
        o += "</ul>";
    }
    let (d, rel) = Row::new(
        "",
        Val::Count(a.cycles as i128),
        Val::Count(b.cycles as i128),
        Better::Lower,
    )
    .delta();
    let _ = write!(
        o,
        "<p class=\"lead\">B takes <b>{} cycles</b> against A's {} (<b>{d}</b>{}); \
bottleneck {} in A, {} in B.</p></header>",
        b.cycles,
        a.cycles,
        if rel.is_empty() {
            String::new()
        } else {
            format!(", {rel}")
        },
        esc(&a.bottleneck),
        esc(&b.bottleneck)
    );
    o += "<section id=\"busy\"><h2>Busy share per unit</h2>";
    o += &busy_svg(a, b);
    o += "</section>";
    for s in sections(a, b) {
        let _ = write!(
            o,
            "<section class=\"diff\"><h2>{}</h2><table><tr><th>figure</th><th>A</th><th>B</th>\
<th>B − A</th><th>relative</th></tr>",
            esc(s.title)
        );
        for r in &s.rows {
            let (d, rel) = r.delta();
            let class = match r.verdict() {
                Some(true) => " class=\"better\"",
                Some(false) => " class=\"worse\"",
                None => "",
            };
            let _ = write!(
                o,
                "<tr><td>{}</td><td>{}</td><td>{}</td><td{class}>{}</td><td{class}>{}</td></tr>",
                esc(&r.name),
                esc(&r.a.show()),
                esc(&r.b.show()),
                esc(&d),
                esc(&rel)
            );
        }
        o += "</table></section>";
    }
    o += "<p class=\"muted\">Deltas are B − A: counts as plain integers, shares in percentage \
points (pp); green where B is better, red where it is worse.</p>";
    document(&format!("convpipe diff: {}", b.scene), &o)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deltas_are_signed_in_the_figures_own_terms() {
        assert_eq!(signed(1234), "+1234");
        assert_eq!(signed(-1234), "-1234");
        assert_eq!(signed(0), "0");
        let r = |a, b| Row::new("x", a, b, Better::Lower).delta();
        assert_eq!(r(Val::Count(1000), Val::Count(2234)).0, "+1234");
        assert_eq!(r(Val::Count(1000), Val::Count(1250)).1, "+25.0 %");
        assert_eq!(r(Val::Count(1000), Val::Count(1000)).1, "");
        assert_eq!(r(Val::Real(0.5, 1), Val::Real(50.0, 1)).1, "100× A");
        assert_eq!(r(Val::Share(0.5), Val::Share(0.25)).0, "-25.0 pp");
        assert_eq!(r(Val::Real(1.0, 2), Val::Real(1.0, 2)).0, "0.00");
        assert_eq!(r(Val::Psnr(200.0), Val::Psnr(200.0)).0, "both identical");
        assert_eq!(r(Val::Psnr(80.0), Val::Psnr(200.0)).0, "now identical");
        assert_eq!(r(Val::Text("a".into()), Val::Text("b".into())).0, "changed");
        assert_eq!(r(Val::Absent, Val::Count(3)).0, "only in B");
        let worse = Row::new("c", Val::Count(1), Val::Count(2), Better::Lower);
        assert_eq!(worse.verdict(), Some(false));
        let same = Row::new("e", Val::Real(1.0, 2), Val::Real(1.001, 2), Better::Lower);
        assert_eq!(same.verdict(), None);
    }
}
