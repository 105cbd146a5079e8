//! `report.html`: one self-contained page (images, charts and script inline, nothing
//! fetched) for the architect reading a run: the figures that matter first, what made the
//! report, the images with the difference image's colour scale, where each unit's cycles
//! went and what blocked it, every FIFO's occupancy over the frame, area per unit, the
//! error against golden, the datapaths in hardware notation and the configuration.
//!
//! The page is a list of sections, one function each ([`SECTIONS`]), so a new figure
//! slots in as one more function.

use super::Simulation;
use super::page::{document, esc, png_data_uri, si, ticks};
use crate::arith::format::{Format, Overflow, Round};
use crate::frame::{Frame, heat, srgb};
use crate::pipeline::{LinkId, UnitId};
use crate::report::compare::PSNR_CAP_DB;
use std::fmt::Write as _;

/// What the area model counts in (the cost model's unit).
const AREA_UNIT: &str = "NAND2-equivalent gates";

/// The page's sections, in order.
const SECTIONS: &[fn(&Simulation) -> String] = &[
    summary,
    provenance,
    images,
    utilisation,
    bounds,
    fifos,
    area,
    error,
    budget_section,
    datapaths,
    configuration,
];

/// The whole page.
pub(super) fn render(s: &Simulation) -> String {
    let body: String = SECTIONS.iter().map(|f| f(s)).collect();
    document(&format!("convpipe: {}", s.scene_name), &body)
}

/// A format as hardware people write it: `s48.40 trn/sat` (sign, bits, fraction bits,
/// rounding, overflow).
pub fn notation(f: &Format) -> String {
    let round = match f.round {
        Round::Trn => "trn",
        Round::Rnd => "rnd",
        Round::RndConv => "rnd_conv",
    };
    let overflow = match f.overflow {
        Overflow::Wrap => "wrap",
        Overflow::Sat => "sat",
    };
    format!(
        "{}{}.{} {round}/{overflow}",
        if f.signed { 's' } else { 'u' },
        f.bits,
        f.frac
    )
}

/// The units the run has, in pipeline order, with their figures.
fn units_in_order(s: &Simulation) -> Vec<(UnitId, &crate::timing::report::UnitReport)> {
    UnitId::ALL
        .into_iter()
        .filter_map(|u| s.timing.units.get(u.name()).map(|r| (u, r)))
        .collect()
}

fn has_pmu(s: &Simulation) -> bool {
    crate::hw::has_pmu(&s.hw.units)
}

/// The analytic lower bounds beside the simulated frame, the cycle split, what blocked
/// each unit, and per FIFO the depth that would cost at most 1 % (`report.json`'s
/// `bounds`, `blocked_by`, `depth_for_1pct`; docs/simulate.md, "Bounds").
fn bounds(s: &Simulation) -> String {
    let t = &s.timing;
    let b = &t.bounds;
    let pct = |x: u64| 100.0 * x as f64 / t.cycles.max(1) as f64;
    let mut o = String::from("<section id=\"bounds\"><h2>Bounds beside the simulation</h2>");
    let _ = write!(
        o,
        "<p>The frame took {} cycles; the largest bound is <b>{}</b>, {} cycles ({:.1} % of the frame).</p>",
        t.cycles,
        esc(&b.largest_name),
        b.largest,
        pct(b.largest)
    );
    o += "<table><tr><th>bound</th><th>work (ops · interval / lanes)</th><th>issue</th><th>dependency</th><th>share of the frame</th></tr>";
    for (name, u) in &b.units {
        let most = u.issue.max(u.dependency);
        let _ = write!(
            o,
            "<tr><td>{}</td><td>{:.0}</td><td>{}</td><td>{}</td><td>{:.1} %</td></tr>",
            esc(name),
            u.work,
            u.issue,
            u.dependency,
            pct(most)
        );
    }
    for (name, c) in &b.function_units {
        let _ = write!(
            o,
            "<tr><td>{}</td><td>{c}</td><td></td><td></td><td>{:.1} %</td></tr>",
            esc(name),
            pct(*c)
        );
    }
    for (name, c) in [("context loop", b.context_loop), ("memory", b.memory)] {
        let _ = write!(
            o,
            "<tr><td>{name}</td><td>{c}</td><td></td><td></td><td>{:.1} %</td></tr>",
            pct(c)
        );
    }
    let e = &b.efficiency;
    let _ = write!(
        o,
        "</table><p>Cycles split: work {:.1} %, lane fragmentation {:.1} %, dependency {:.1} %, memory {:.1} %, pipeline {:.1} %.</p>",
        100.0 * e.work,
        100.0 * e.lane_fragmentation,
        100.0 * e.dependency,
        100.0 * e.memory,
        100.0 * e.pipeline
    );
    o += "<h3>What blocked each unit (cycles)</h3><table><tr><th>unit</th><th>blocked by</th></tr>";
    for (name, u) in &t.units {
        let by: Vec<String> = u
            .blocked_by
            .iter()
            .map(|(k, v)| format!("{} {v}", esc(k)))
            .collect();
        let _ = write!(
            o,
            "<tr><td>{}</td><td class=\"l\">{}</td></tr>",
            esc(name),
            if by.is_empty() {
                "nothing".to_string()
            } else {
                by.join(", ")
            }
        );
    }
    o += "</table><h3>FIFO depth within 1 % of the frame</h3><table><tr><th>FIFO</th><th>depth (beats)</th><th>depth for 1 %</th><th>cycles at each occupancy 0, 1, 2, …</th></tr>";
    for (name, f) in &t.fifos {
        let hist: Vec<String> = f.histogram.iter().map(|c| c.to_string()).collect();
        let _ = write!(
            o,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td class=\"l\">{}</td></tr>",
            esc(name),
            f.depth,
            f.depth_for_1pct.map_or("—".to_string(), |d| d.to_string()),
            hist.join(", ")
        );
    }
    o + "</table></section>"
}

/// The error budget against the reference, one row per source (empty without it).
fn budget_section(s: &Simulation) -> String {
    let Some(b) = &s.error_budget else {
        return String::new();
    };
    let mut o = String::from(
        "<section id=\"budget\"><h2>Error budget against the reference</h2><table><tr><th>source</th><th>models</th><th>coverage</th><th>depth p99</th><th>p99 LSB16</th><th>depth max</th><th>max LSB16</th><th>normal max °</th></tr>",
    );
    for e in b.rows() {
        let models = match (&e.format, e.source) {
            (Some(f), _) => format!("wide → {f}"),
            (None, "interaction") => "total − sum of parts".to_string(),
            (None, _) => format!("{} → {}", e.from, e.to),
        };
        let m = &e.metrics;
        let _ = write!(
            o,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{:.3e}</td><td>{:.4}</td><td>{:.3e}</td><td>{:.4}</td><td>{:.4}</td></tr>",
            esc(&e.name()),
            esc(&models),
            m.coverage_mismatch,
            m.depth_p99_abs,
            m.depth_p99_lsb16,
            m.depth_max_abs,
            m.depth_max_lsb16,
            m.normal_max_deg
        );
    }
    o + "</table></section>"
}

/// The links the run has, in pipeline order, by the names reports give them.
fn links_in_order(s: &Simulation) -> Vec<(LinkId, &'static str)> {
    let pmu = has_pmu(s);
    LinkId::ALL
        .into_iter()
        .filter(|l| l.exists(pmu))
        .map(|l| (l, l.name_in(pmu)))
        .filter(|(_, n)| s.timing.fifos.contains_key(*n))
        .collect()
}

fn pct(part: u64, whole: u64) -> f64 {
    100.0 * part as f64 / whole.max(1) as f64
}

/// Whether the shaded images are identical (compare reports [`PSNR_CAP_DB`] then).
fn identical(s: &Simulation) -> bool {
    s.error.psnr_db >= PSNR_CAP_DB
}

fn psnr_text(s: &Simulation) -> String {
    if identical(s) {
        "identical images".into()
    } else {
        format!("{:.1} dB", s.error.psnr_db)
    }
}

fn card(o: &mut String, k: &str, v: &str) {
    let _ = write!(
        o,
        "<div class=\"card\"><div class=\"k\">{}</div><div class=\"v\">{v}</div></div>",
        esc(k)
    );
}

/// The title, one sentence of the throughput, and the figures to act on.
fn summary(s: &Simulation) -> String {
    let t = &s.timing;
    let mut o = format!(
        "<header id=\"summary\"><h1>{}</h1><p class=\"lead\">{} × {} pixels in <b>{} cycles</b>: \
<b>{:.1} frames per second</b> at {} MHz ({:.4} pixels per cycle). Bottleneck: <b>{}</b> \
(efficiency {:.2}); {} traversal contexts.</p><div class=\"cards\">",
        esc(&s.scene_name),
        s.golden.width,
        s.golden.height,
        t.cycles,
        t.fps,
        t.clock_mhz,
        t.pixels_per_cycle,
        esc(&t.bottleneck),
        t.efficiency,
        t.contexts
    );
    card(&mut o, "cycles per frame", &t.cycles.to_string());
    card(
        &mut o,
        &format!("fps at {} MHz", t.clock_mhz),
        &format!("{:.1}", t.fps),
    );
    card(&mut o, "bottleneck", &esc(&t.bottleneck));
    card(
        &mut o,
        &format!("area ({AREA_UNIT})"),
        &format!("{:.0}", s.cost.total),
    );
    card(
        &mut o,
        "coverage mismatch (pixels)",
        &s.error.coverage_mismatch.to_string(),
    );
    card(
        &mut o,
        "depth p99 error (16-bit LSB)",
        &format!("{:.3}", s.error.depth_p99_lsb16),
    );
    card(&mut o, "PSNR hw vs golden", &psnr_text(s));
    card(&mut o, "overflows", &s.hw.datapaths.overflows().to_string());
    o += "</div></header>";
    o
}

/// What made the report: the files with their digests, the command and the version.
fn provenance(s: &Simulation) -> String {
    let p = &s.provenance;
    let digest = |d: &Option<String>| match d {
        Some(h) => format!("<code>{}</code>", esc(h)),
        None => "<span class=\"muted\">unknown</span>".into(),
    };
    let mut o = String::from(
        "<section id=\"provenance\"><h2>What made this report</h2><table>\
<tr><th>input</th><th class=\"l\">file</th><th class=\"l\">SHA-256</th></tr>",
    );
    let _ = write!(
        o,
        "<tr><td>scene</td><td class=\"l\"><code>{}</code></td><td class=\"l\">{}</td></tr>",
        esc(&s.scene_source.display().to_string()),
        digest(&p.scene_sha256)
    );
    for i in &p.imports {
        let _ = write!(
            o,
            "<tr><td>imported by the scene</td><td class=\"l\"><code>{}</code></td><td class=\"l\">{}</td></tr>",
            esc(&i.file.display().to_string()),
            digest(&i.sha256)
        );
    }
    let _ = write!(
        o,
        "<tr><td>configuration</td><td class=\"l\"><code>{}</code></td><td class=\"l\">{}</td></tr></table>",
        esc(&s.config_source.display().to_string()),
        digest(&p.config_sha256)
    );
    let cmd = if p.command_line.is_empty() {
        "<span class=\"muted\">a library call (no command line)</span>".to_string()
    } else {
        format!("<code>{}</code>", esc(&p.command_line))
    };
    let _ = write!(
        o,
        "<p>Command: {cmd}<br>convpipe {}</p></section>",
        env!("CARGO_PKG_VERSION")
    );
    o
}

fn figure(title: &str, f: &Frame, rgb: &[u8]) -> String {
    format!(
        "<figure><img src=\"{}\" width=\"{}\" alt=\"{}\"><figcaption>{}</figcaption></figure>",
        png_data_uri(f.width, f.height, rgb),
        f.width.clamp(64, 384),
        esc(title),
        esc(title)
    )
}

fn rgb_hex(c: [u8; 3]) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// The difference image's colour scale: the ramp over the decades of relative depth
/// error, and the flat colours of coverage.
fn diff_scale(s: &Simulation) -> String {
    let (lo, hi) = heat::DIFF_DECADES;
    let (x0, w, y0, h) = (20.0, 480.0, 18.0, 16.0);
    let mut o = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"760\" height=\"92\" viewBox=\"0 0 760 92\" \
font-family=\"sans-serif\" font-size=\"12\" role=\"img\" aria-label=\"colour scale of the difference image\">\
<text x=\"{x0}\" y=\"12\">|t_hw − t_golden| / (far − near), where both hit (far − near = {} scene units)</text>",
        s.error.depth_range
    );
    let n = 96;
    for i in 0..n {
        let x = i as f64 / (n - 1) as f64;
        let _ = write!(
            o,
            "<rect x=\"{:.2}\" y=\"{y0}\" width=\"{:.2}\" height=\"{h}\" fill=\"{}\"/>",
            x0 + w * i as f64 / n as f64,
            w / n as f64 + 0.3,
            rgb_hex(heat::ramp(0.1 + 0.9 * x))
        );
    }
    let _ = write!(
        o,
        "<rect x=\"{x0}\" y=\"{y0}\" width=\"{w}\" height=\"{h}\" fill=\"none\" stroke=\"#555\"/>"
    );
    let decades = (hi - lo) as i32;
    for k in 0..=decades {
        let x = x0 + w * k as f64 / decades as f64;
        let label = match k {
            0 => format!("≤1e{}", lo as i32),
            k if k == decades => format!("≥1e{}", hi as i32),
            k => format!("1e{}", lo as i32 + k),
        };
        let _ = write!(
            o,
            "<line x1=\"{x:.1}\" y1=\"{}\" x2=\"{x:.1}\" y2=\"{}\" stroke=\"#333\"/>\
<text x=\"{x:.1}\" y=\"{}\" text-anchor=\"middle\">{label}</text>",
            y0 + h,
            y0 + h + 4.0,
            y0 + h + 17.0
        );
    }
    let _ = write!(
        o,
        "<text x=\"{}\" y=\"{}\">exact matches are the darkest colour</text>",
        x0 + w + 12.0,
        y0 + 12.0
    );
    let mut x = x0;
    for (c, label) in [
        ([0, 0, 0], "both miss"),
        (heat::ONLY_A, "only golden hits"),
        (heat::ONLY_B, "only hw hits"),
    ] {
        let _ = write!(
            o,
            "<rect x=\"{x}\" y=\"70\" width=\"14\" height=\"14\" fill=\"{}\" stroke=\"#555\"/>\
<text x=\"{}\" y=\"81\">{label}</text>",
            rgb_hex(c),
            x + 19.0
        );
        x += 150.0;
    }
    o + "</svg>"
}

/// The golden, hw and difference images, and the difference image's scale.
fn images(s: &Simulation) -> String {
    let (g, hw) = (&s.golden, &s.hw.frame);
    let mut o = String::from("<section id=\"images\"><h2>Images</h2>");
    o += &figure("golden model (f64)", g, &srgb::rgb8(g));
    o += &figure("bit-accurate model (fixed point)", hw, &srgb::rgb8(hw));
    o += &figure(
        "difference: depth error where both hit, coverage where one does",
        g,
        &heat::diff_rgb8(g, hw, s.error.depth_range),
    );
    o += "<div>";
    o += &diff_scale(s);
    o += "</div></section>";
    o
}

const BUSY: &str = "#1b7f6e";
const STALLED: &str = "#c0392b";
const STARVED: &str = "#9aa5b1";

/// Stacked bars of busy / stalled / starved per unit on a 0–100 % axis.
fn utilisation_svg(s: &Simulation) -> String {
    let t = &s.timing;
    let units = units_in_order(s);
    let (x0, w, row, top) = (210.0, 540.0, 30.0, 26.0);
    let height = top + row * units.len() as f64 + 34.0;
    let mut o = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"960\" height=\"{height}\" viewBox=\"0 0 960 {height}\" \
font-family=\"sans-serif\" font-size=\"12\" role=\"img\" aria-label=\"unit utilisation\">"
    );
    // Legend.
    let mut lx = x0;
    for (c, label) in [
        (BUSY, "busy (issuing)"),
        (STALLED, "stalled (output FIFO full)"),
        (STARVED, "starved (no input)"),
    ] {
        let _ = write!(
            o,
            "<rect x=\"{lx}\" y=\"4\" width=\"12\" height=\"12\" fill=\"{c}\"/><text x=\"{}\" y=\"14\">{label}</text>",
            lx + 16.0
        );
        lx += 185.0;
    }
    // Grid and axis.
    let axis_y = top + row * units.len() as f64;
    for k in 0..=4 {
        let x = x0 + w * k as f64 / 4.0;
        let _ = write!(
            o,
            "<line x1=\"{x}\" y1=\"{top}\" x2=\"{x}\" y2=\"{}\" stroke=\"#d9d9d9\"/>\
<text x=\"{x}\" y=\"{}\" text-anchor=\"middle\">{} %</text>",
            axis_y + 4.0,
            axis_y + 17.0,
            25 * k
        );
    }
    let _ = write!(
        o,
        "<line x1=\"{x0}\" y1=\"{axis_y}\" x2=\"{}\" y2=\"{axis_y}\" stroke=\"#333\"/>\
<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">share of the frame's {} cycles</text>",
        x0 + w,
        x0 + w / 2.0,
        axis_y + 31.0,
        t.cycles
    );
    for (k, (u, r)) in units.iter().enumerate() {
        let y = top + k as f64 * row + 5.0;
        let bottleneck = u.name() == t.bottleneck;
        let _ = write!(
            o,
            "<text x=\"0\" y=\"{}\"{}>{}{}</text>",
            y + 14.0,
            if bottleneck {
                " font-weight=\"bold\""
            } else {
                ""
            },
            u.name(),
            if bottleneck { " (bottleneck)" } else { "" }
        );
        let mut x = x0;
        for (v, c, what, ink) in [
            (r.busy, BUSY, "busy", "#fff"),
            (r.stalled, STALLED, "stalled", "#fff"),
            (r.starved, STARVED, "starved", "#111"),
        ] {
            let p = pct(v, t.cycles);
            let len = w * p / 100.0;
            let _ = write!(
                o,
                "<rect x=\"{x:.1}\" y=\"{y}\" width=\"{len:.1}\" height=\"20\" fill=\"{c}\">\
<title>{} {what}: {v} cycles ({p:.1} %)</title></rect>",
                u.name()
            );
            if len >= 44.0 {
                let _ = write!(
                    o,
                    "<text x=\"{:.1}\" y=\"{}\" text-anchor=\"middle\" fill=\"{ink}\">{p:.1} %</text>",
                    x + len / 2.0,
                    y + 14.0
                );
            }
            x += len;
        }
        let _ = write!(
            o,
            "<text x=\"{}\" y=\"{}\">{:.1} / {:.1} / {:.1} %</text>",
            x0 + w + 10.0,
            y + 14.0,
            pct(r.busy, t.cycles),
            pct(r.stalled, t.cycles),
            pct(r.starved, t.cycles)
        );
    }
    o + "</svg>"
}

/// What drains or fills a link, in words.
fn far_end(link: LinkId, has_pmu: bool, downstream: bool) -> String {
    let unit = if downstream {
        link.consumer(has_pmu)
    } else {
        link.producer()
    };
    match (unit, downstream) {
        (Some(u), _) => u.name().to_string(),
        (None, true) => "the framebuffer".into(),
        (None, false) => "the traversal contexts".into(),
    }
}

/// Per unit, one line saying what blocked it: its output FIFO while it was stalled, its
/// input FIFO while it starved (derived from the unit's and the FIFOs' counters).
fn stall_lines(s: &Simulation) -> String {
    let t = &s.timing;
    let pmu = has_pmu(s);
    let mut o = String::from("<ul class=\"why\">");
    for (u, r) in units_in_order(s) {
        let out = u.output_link();
        let inp = u.input_link(pmu);
        let full = t
            .fifos
            .get(out.name_in(pmu))
            .map(|f| pct(f.full_cycles, t.cycles));
        let mut parts = Vec::new();
        if r.stalled > 0 {
            parts.push(format!(
                "stalled {:.1} % on a full <code>{}</code> (its output FIFO{}; {} could not take more)",
                pct(r.stalled, t.cycles),
                out.name_in(pmu),
                full.map(|f| format!(", full {f:.1} % of the frame"))
                    .unwrap_or_default(),
                far_end(out, pmu, true)
            ));
        }
        if r.starved > 0 {
            parts.push(format!(
                "starved {:.1} % on an empty <code>{}</code> (its input; {} had nothing for it)",
                pct(r.starved, t.cycles),
                inp.name_in(pmu),
                far_end(inp, pmu, false)
            ));
        }
        if parts.is_empty() {
            parts.push("never waited".into());
        }
        let _ = write!(
            o,
            "<li><b>{}</b>: busy {:.1} %; {}.</li>",
            u.name(),
            pct(r.busy, t.cycles),
            parts.join("; ")
        );
    }
    o + "</ul>"
}

/// Where each unit's cycles went and what blocked it, with the counters.
fn utilisation(s: &Simulation) -> String {
    let mut o = String::from("<section id=\"utilisation\"><h2>Unit utilisation</h2>");
    o += &utilisation_svg(s);
    o += "<h3>What each unit waited for</h3>";
    o += &stall_lines(s);
    o += "<table><tr><th>unit</th><th>items</th><th>ops</th><th>busy</th><th>stalled</th>\
<th>starved</th><th>utilisation</th><th>lanes</th><th>latency</th><th>interval</th></tr>";
    for (u, r) in units_in_order(s) {
        let _ = write!(
            o,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.1} %</td>\
<td>{}</td><td>{}</td><td>{}</td></tr>",
            u.name(),
            r.items,
            r.ops,
            r.busy,
            r.stalled,
            r.starved,
            100.0 * r.utilization,
            r.lanes,
            r.latency,
            r.interval
        );
    }
    o + "</table></section>"
}

/// Columns of one FIFO's occupancy chart.
const BINS: usize = 380;

/// One FIFO's occupancy over the frame, on its own 0..depth axis: per column of the
/// chart the range it took (band) and its mean (line).
fn fifo_chart(s: &Simulation, k: usize, name: &str, depth: u32) -> String {
    let t = &s.timing;
    let (x0, w, y0, h) = (60.0, 760.0, 8.0, 56.0);
    let samples: Vec<u32> = s
        .history
        .iter()
        .map(|r| r.get(k).copied().unwrap_or(0))
        .collect();
    let n = samples.len();
    let bins = n.clamp(1, BINS);
    let cycles = t.cycles.max(1) as f64;
    let depth_f = depth.max(1) as f64;
    let y_of = |v: f64| y0 + h - h * (v / depth_f).min(1.0);
    let mut rows = Vec::with_capacity(bins);
    for b in 0..bins {
        let (lo, hi) = (b * n / bins, ((b + 1) * n / bins).max(b * n / bins + 1));
        let part = &samples[lo.min(n)..hi.min(n)];
        if part.is_empty() {
            continue;
        }
        let mn = *part.iter().min().unwrap_or(&0);
        let mx = *part.iter().max().unwrap_or(&0);
        let mean = part.iter().map(|&v| v as f64).sum::<f64>() / part.len() as f64;
        let x = x0 + w * (lo as f64 * s.history_stride as f64 / cycles).min(1.0);
        let x1 = x0 + w * (hi as f64 * s.history_stride as f64 / cycles).min(1.0);
        rows.push((x, x1, mn, mx, mean));
    }
    let bin_cycles = cycles / bins as f64;
    let occ: Vec<String> = rows
        .iter()
        .map(|r| format!("{},{},{:.1}", r.2, r.3, r.4))
        .collect();
    let mut o = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"900\" height=\"96\" viewBox=\"0 0 900 96\" \
font-family=\"sans-serif\" font-size=\"11\" role=\"img\" aria-label=\"occupancy of {name}\" \
data-fifo=\"{name}\" data-occ=\"{}\" data-x0=\"{x0}\" data-w=\"{w}\" data-bin-cycles=\"{bin_cycles:.1}\">\
<rect x=\"{x0}\" y=\"{y0}\" width=\"{w}\" height=\"{h}\" fill=\"#fbfbfb\" stroke=\"#999\"/>",
        occ.join(";")
    );
    // Occupancy axis: 0, the half when it is whole, the depth ("full").
    let mut marks = vec![0, depth];
    if depth >= 4 && depth.is_multiple_of(2) {
        marks.push(depth / 2);
    }
    for m in marks {
        let y = y_of(m as f64);
        let _ = write!(
            o,
            "<line x1=\"{}\" y1=\"{y:.1}\" x2=\"{}\" y2=\"{y:.1}\" stroke=\"#ccc\"{}/>\
<text x=\"{}\" y=\"{:.1}\" text-anchor=\"end\">{m}{}</text>",
            x0 - 4.0,
            x0 + w,
            if m == depth {
                " stroke-dasharray=\"4 3\""
            } else {
                ""
            },
            x0 - 6.0,
            y + 4.0,
            if m == depth { " full" } else { "" }
        );
    }
    // Band of the range, then the mean.
    if !rows.is_empty() {
        let mut band = String::new();
        for r in &rows {
            let _ = write!(
                band,
                "{:.1},{:.1} {:.1},{:.1} ",
                r.0,
                y_of(r.3 as f64),
                r.1,
                y_of(r.3 as f64)
            );
        }
        for r in rows.iter().rev() {
            let _ = write!(
                band,
                "{:.1},{:.1} {:.1},{:.1} ",
                r.1,
                y_of(r.2 as f64),
                r.0,
                y_of(r.2 as f64)
            );
        }
        let mean: String = rows
            .iter()
            .map(|r| format!("{:.1},{:.1} ", (r.0 + r.1) / 2.0, y_of(r.4)))
            .collect();
        let _ = write!(
            o,
            "<polygon points=\"{band}\" fill=\"#9ecae1\" stroke=\"none\"/>\
<polyline points=\"{mean}\" fill=\"none\" stroke=\"#08306b\" stroke-width=\"1.4\"/>"
        );
    }
    // Cycle ticks.
    for c in ticks(t.cycles as f64, 6) {
        let x = x0 + w * c / cycles;
        let _ = write!(
            o,
            "<line x1=\"{x:.1}\" y1=\"{}\" x2=\"{x:.1}\" y2=\"{}\" stroke=\"#333\"/>\
<text x=\"{x:.1}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
            y0 + h,
            y0 + h + 4.0,
            y0 + h + 16.0,
            si(c)
        );
    }
    let _ = write!(
        o,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"end\" class=\"muted\">cycle</text>\
<line class=\"cursor\" x1=\"0\" y1=\"{y0}\" x2=\"0\" y2=\"{}\" stroke=\"#d94801\" visibility=\"hidden\"/>\
<text class=\"readout\" x=\"{}\" y=\"{}\" text-anchor=\"end\" fill=\"#d94801\"></text></svg>",
        x0 + w + 40.0,
        y0 + h + 16.0,
        y0 + h,
        x0 + w,
        y0 + h + 30.0
    );
    o
}

/// Every FIFO's occupancy chart in pipeline order, each on its own depth, and the table.
fn fifos(s: &Simulation) -> String {
    let t = &s.timing;
    let pmu = has_pmu(s);
    let mut o = String::from(
        "<section id=\"fifos\"><h2>FIFO occupancy over the frame</h2><p class=\"muted\">One chart \
per FIFO in pipeline order, each on its own depth: the band is the range of the occupancy \
over each column's cycles, the line its mean. Hover a chart for its figures.</p>",
    );
    for (link, name) in links_in_order(s) {
        let Some(f) = t.fifos.get(name) else {
            continue;
        };
        let k = s.fifo_names.iter().position(|n| n == name);
        let _ = write!(
            o,
            "<p class=\"chart-title\"><b><code>{name}</code></b> ({} → {}): depth {}, largest \
occupancy {}, mean {:.2}, full {:.1} % of the frame</p>",
            far_end(link, pmu, false),
            far_end(link, pmu, true),
            f.depth,
            f.max_occupancy,
            f.mean_occupancy,
            pct(f.full_cycles, t.cycles)
        );
        match k {
            Some(k) => o += &fifo_chart(s, k, name, f.depth),
            None => o += "<p class=\"muted\">no occupancy history recorded</p>",
        }
    }
    o += "<table><tr><th>FIFO</th><th>depth</th><th>largest</th><th>mean</th><th>cycles full</th>\
<th>full</th></tr>";
    for (_, name) in links_in_order(s) {
        if let Some(f) = t.fifos.get(name) {
            let _ = write!(
                o,
                "<tr><td><code>{name}</code></td><td>{}</td><td>{}</td><td>{:.3}</td><td>{}</td><td>{:.1} %</td></tr>",
                f.depth,
                f.max_occupancy,
                f.mean_occupancy,
                f.full_cycles,
                pct(f.full_cycles, t.cycles)
            );
        }
    }
    o + "</table></section>"
}

/// Area per unit: bars on one scale, and the table of the area model's terms.
fn area(s: &Simulation) -> String {
    let c = &s.cost;
    let top = c.per_unit.iter().map(|u| u.total).fold(0.0, f64::max);
    let (x0, w, row) = (230.0, 500.0, 20.0);
    let height = row * c.per_unit.len() as f64 + 8.0;
    let mut o = format!(
        "<section id=\"area\"><h2>Area per unit</h2><p>Total <b>{:.0} {AREA_UNIT}</b> \
(<code>hw_model/cost.toml</code>'s constants; lanes × (logic + storage)).</p>\
<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"960\" height=\"{height}\" viewBox=\"0 0 960 {height}\" \
font-family=\"sans-serif\" font-size=\"12\" role=\"img\" aria-label=\"area per unit\">",
        c.total
    );
    for (k, u) in c.per_unit.iter().enumerate() {
        let y = k as f64 * row + 4.0;
        let len = if top > 0.0 { w * u.total / top } else { 0.0 };
        let sub = u.name.contains('.') && !u.name.starts_with("fifo.");
        let _ = write!(
            o,
            "<text x=\"{}\" y=\"{}\">{}</text><rect x=\"{x0}\" y=\"{y}\" width=\"{len:.1}\" height=\"14\" \
fill=\"{}\"><title>{}: {:.0} {AREA_UNIT}</title></rect><text x=\"{:.1}\" y=\"{}\">{:.0} ({:.1} %)</text>",
            if sub { 14.0 } else { 0.0 },
            y + 11.0,
            esc(&u.name),
            if sub { "#6baed6" } else { "#2171b5" },
            esc(&u.name),
            u.total,
            x0 + len + 6.0,
            y + 11.0,
            u.total,
            100.0 * u.total / c.total.max(1e-300)
        );
    }
    o += "</svg><table><tr><th>unit</th><th>lanes</th><th>width (bits)</th><th>area per lane</th>\
<th>logic depth (gates)</th><th>total</th><th>share</th></tr>";
    for u in &c.per_unit {
        let _ = write!(
            o,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{:.0}</td><td>{}</td><td>{:.0}</td><td>{:.1} %</td></tr>",
            esc(&u.name),
            u.lanes,
            u.width,
            u.area,
            u.logic_depth.map_or("—".to_string(), |d| format!("{d:.0}")),
            u.total,
            100.0 * u.total / c.total.max(1e-300)
        );
    }
    o += "</table>";
    if !c.unpriced.is_empty() {
        let _ = write!(
            o,
            "<p class=\"flag\">No cost recipe (priced 0): {}</p>",
            esc(&c.unpriced.join(", "))
        );
    }
    o + "</section>"
}

/// The error of the bit-accurate image against the golden one.
fn error(s: &Simulation) -> String {
    let e = &s.error;
    let mut o =
        String::from("<section id=\"error\"><h2>Error against the golden model</h2><table>");
    let psnr = if identical(s) {
        "<span class=\"ok\">identical shaded images</span> (no difference to measure; \
report.json records the cap, 200 dB)"
            .to_string()
    } else {
        format!("{:.2} dB", e.psnr_db)
    };
    for (k, v) in [
        (
            "coverage mismatch",
            format!(
                "{} of {} pixels ({:.4} %)",
                e.coverage_mismatch,
                e.pixels,
                100.0 * e.coverage_mismatch_frac
            ),
        ),
        ("pixels both models hit", e.pixels_both_hit.to_string()),
        (
            "depth RMS error",
            format!("{:.3e} scene units", e.depth_rmse),
        ),
        (
            "depth p99 |error|",
            format!(
                "{:.3e} scene units ({:.3} 16-bit LSB)",
                e.depth_p99_abs, e.depth_p99_lsb16
            ),
        ),
        (
            "depth max |error|",
            format!("{:.3e} scene units", e.depth_max_abs),
        ),
        (
            "normal angle, mean / max",
            format!("{:.4} / {:.4} degrees", e.normal_mean_deg, e.normal_max_deg),
        ),
        ("PSNR of the shaded images", psnr),
        (
            "overflows (wraps + saturations)",
            s.hw.datapaths.overflows().to_string(),
        ),
    ] {
        let _ = write!(o, "<tr><td>{k}</td><td class=\"l\">{v}</td></tr>");
    }
    o + "</table></section>"
}

/// A value a format holds, short.
fn num(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-3..1e6).contains(&a) {
        format!("{v:.4e}")
    } else {
        let s = format!("{v:.6}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// The values a datapath held, with an end beyond its format said as what the format did
/// with it (saturated, wrapped) instead of a number the register cannot hold.
fn held(c: &crate::arith::stats::Counts) -> String {
    if c.ops == 0 || c.min > c.max {
        return "<span class=\"muted\">no results</span>".into();
    }
    let f = &c.format;
    let what = match f.overflow {
        Overflow::Sat => "saturated",
        Overflow::Wrap => "wrapped",
    };
    let count = match f.overflow {
        Overflow::Sat => c.saturations,
        Overflow::Wrap => c.wraps,
    };
    let lo = if c.min < f.min_value() {
        format!(
            "<span class=\"flag\">below the format: {what} at {}</span>",
            num(f.min_value())
        )
    } else {
        num(c.min)
    };
    let hi = if c.max > f.max_value() {
        format!(
            "<span class=\"flag\">above the format: {what} at {}</span>",
            num(f.max_value())
        )
    } else {
        num(c.max)
    };
    let mut o = format!("{lo} … {hi}");
    if c.min < f.min_value() || c.max > f.max_value() {
        let need = c
            .proposed_int_bits(f.signed)
            .map(|b| {
                format!(
                    "; the values needed {b} integer bits, the format has {}",
                    f.bits as i32 - f.frac as i32
                )
            })
            .unwrap_or_default();
        let _ = write!(
            o,
            " <span class=\"flag\">({count} results {what}{need})</span>"
        );
    }
    o
}

/// Per datapath: its format in hardware notation, the range it can hold, what it held.
fn datapaths(s: &Simulation) -> String {
    let mut o = String::from(
        "<section id=\"datapaths\"><h2>Datapaths</h2><table><tr><th>datapath</th><th class=\"l\">format</th>\
<th class=\"l\">the format holds</th><th>results</th><th>wraps</th><th>saturations</th>\
<th class=\"l\">values formed (before overflow handling)</th></tr>",
    );
    for (name, c) in &s.hw.datapaths.datapaths {
        let f = &c.format;
        let _ = write!(
            o,
            "<tr><td>{}</td><td class=\"l\"><code>{}</code></td><td class=\"l\">{} … {} (LSB 2<sup>{}</sup>)</td>\
<td>{}</td><td>{}</td><td>{}</td><td class=\"l\">{}</td></tr>",
            esc(name),
            notation(f),
            num(f.min_value()),
            num(f.max_value()),
            -(f.frac as i32),
            c.ops,
            c.wraps,
            c.saturations,
            held(c)
        );
    }
    o += "</table><p class=\"muted\">Format notation: <code>s</code>/<code>u</code> signed or \
unsigned, word bits, fraction bits, rounding (<code>trn</code> truncate, <code>rnd</code>, \
<code>rnd_conv</code>) / overflow (<code>wrap</code>, <code>sat</code>).</p></section>";
    o
}

/// The instantiated units, the configuration text and the simulator's own time.
fn configuration(s: &Simulation) -> String {
    let t = &s.timing;
    format!(
        "<section id=\"configuration\"><h2>Configuration</h2><p>Units instantiated: {}</p>\
<p>From <code>{}</code>:</p><pre>{}</pre><p class=\"muted\">Simulator wall time {:.0} ms; \
timing model {:.1} M cycles/s ({:.1} M per CPU second of its thread).</p></section>",
        esc(&crate::pipeline::unit::list(&s.hw.units)),
        esc(&s.config_source.display().to_string()),
        esc(&s.config.to_toml()),
        s.wall_ms,
        t.sim_cycles_per_s / 1e6,
        t.sim_cycles_per_cpu_s / 1e6
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_read_as_hardware_notation() {
        let mut f = Format::signed(48, 40);
        f.overflow = Overflow::Sat;
        assert_eq!(notation(&f), "s48.40 trn/sat");
        let mut u = Format::unsigned(16, 0);
        u.round = Round::RndConv;
        assert_eq!(notation(&u), "u16.0 rnd_conv/wrap");
    }
}
