//! `report.html`: one self-contained page (images and plots inline, no network) with the
//! three images side by side, unit utilisation bars, FIFO occupancy over time, the error
//! summary and the configuration.

use super::Simulation;
use crate::frame::{Frame, heat, srgb};
use std::fmt::Write as _;

fn base64(bytes: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let b = [c[0], *c.get(1).unwrap_or(&0), *c.get(2).unwrap_or(&0)];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= c.len() {
                s.push(T[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

fn png_data_uri(w: u32, h: u32, rgb: &[u8]) -> String {
    let mut buf = Vec::new();
    let enc = image::codecs::png::PngEncoder::new(&mut buf);
    use image::ImageEncoder;
    if enc
        .write_image(rgb, w, h, image::ExtendedColorType::Rgb8)
        .is_err()
    {
        return String::new();
    }
    format!("data:image/png;base64,{}", base64(&buf))
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn image(title: &str, f: &Frame, rgb: &[u8]) -> String {
    format!(
        "<figure><img src=\"{}\" width=\"{}\" alt=\"{title}\"><figcaption>{title}</figcaption></figure>",
        png_data_uri(f.width, f.height, rgb),
        f.width.min(384)
    )
}

fn utilisation_svg(s: &Simulation) -> String {
    let t = &s.timing;
    let c = t.cycles.max(1) as f64;
    let (w, row) = (560.0, 26.0);
    let mut o = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" font-family=\"sans-serif\" font-size=\"12\">",
        w + 200.0,
        row * t.units.len() as f64 + 30.0
    );
    for (k, (name, u)) in t.units.iter().enumerate() {
        let y = k as f64 * row + 4.0;
        let mut x = 190.0;
        let _ = write!(o, "<text x=\"0\" y=\"{}\">{}</text>", y + 14.0, esc(name));
        for (v, color) in [
            (u.busy, "#2a9d8f"),
            (u.stalled, "#e76f51"),
            (u.starved, "#cfd8dc"),
        ] {
            let len = w * v as f64 / c;
            let _ = write!(
                o,
                "<rect x=\"{x:.1}\" y=\"{y}\" width=\"{len:.1}\" height=\"18\" fill=\"{color}\"/>"
            );
            x += len;
        }
    }
    let y = row * t.units.len() as f64 + 20.0;
    let _ = write!(
        o,
        "<text x=\"190\" y=\"{y}\"><tspan fill=\"#2a9d8f\">■ busy</tspan>  <tspan fill=\"#e76f51\">■ stalled</tspan>  <tspan fill=\"#90a4ae\">■ starved</tspan></text></svg>"
    );
    o
}

fn occupancy_svg(s: &Simulation) -> String {
    let (w, h) = (700.0, 220.0);
    let n = s.history.len().max(2);
    let top = s
        .history
        .iter()
        .flat_map(|r| r.iter().copied())
        .max()
        .unwrap_or(1)
        .max(1) as f64;
    let colors = [
        "#264653", "#2a9d8f", "#e9c46a", "#f4a261", "#e76f51", "#6d597a",
    ];
    let mut o = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{}\" font-family=\"sans-serif\" font-size=\"12\">",
        w + 170.0,
        h + 40.0
    );
    let _ = write!(
        o,
        "<rect x=\"40\" y=\"10\" width=\"{w}\" height=\"{h}\" fill=\"none\" stroke=\"#999\"/><text x=\"0\" y=\"20\">{top}</text><text x=\"0\" y=\"{}\">0</text><text x=\"40\" y=\"{}\">cycle 0</text><text x=\"{}\" y=\"{}\">cycle {}</text>",
        h + 10.0,
        h + 28.0,
        w - 40.0,
        h + 28.0,
        s.timing.cycles
    );
    for (k, name) in s.fifo_names.iter().enumerate() {
        let mut pts = String::new();
        for (i, r) in s.history.iter().enumerate() {
            let x = 40.0 + w * i as f64 / (n - 1) as f64;
            let y = 10.0 + h - h * r.get(k).copied().unwrap_or(0) as f64 / top;
            let _ = write!(pts, "{x:.1},{y:.1} ");
        }
        let c = colors[k % colors.len()];
        let _ = write!(
            o,
            "<polyline points=\"{pts}\" fill=\"none\" stroke=\"{c}\" stroke-width=\"1\"/><text x=\"{}\" y=\"{}\" fill=\"{c}\">{}</text>",
            w + 50.0,
            24.0 + 16.0 * k as f64,
            esc(name)
        );
    }
    o + "</svg>"
}

/// The error budget against the reference, one row per source (empty without it).
fn budget_section(s: &Simulation) -> String {
    let Some(b) = &s.error_budget else {
        return String::new();
    };
    let mut o = String::from(
        "<h2>Error budget against the reference</h2><table><tr><th>source</th><th>models</th><th>coverage</th><th>depth p99</th><th>p99 LSB16</th><th>depth max</th><th>max LSB16</th><th>normal max °</th></tr>",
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
    o + "</table>"
}

pub(super) fn render(s: &Simulation) -> String {
    let depth_range = s.error.depth_range;
    let g = &s.golden;
    let hw = &s.hw.frame;
    let mut o = String::new();
    let _ = write!(
        o,
        "<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>convpipe: {}</title><style>body{{font-family:sans-serif;margin:2em;max-width:1300px}}figure{{display:inline-block;margin:0 1em 1em 0}}img{{image-rendering:pixelated;border:1px solid #ccc}}table{{border-collapse:collapse}}td,th{{padding:2px 10px;border-bottom:1px solid #eee;text-align:right}}td:first-child,th:first-child{{text-align:left}}pre{{background:#f6f6f6;padding:1em;overflow:auto}}</style></head><body>",
        esc(&s.scene_name)
    );
    let t = &s.timing;
    let _ = write!(
        o,
        "<h1>{}</h1><p>{} × {} pixels · <b>{} cycles</b> · <b>{:.1} fps</b> at {} MHz · {:.3} pixels/cycle · bottleneck <b>{}</b> (efficiency {:.2}) · {} contexts</p>",
        esc(&s.scene_name),
        g.width,
        g.height,
        t.cycles,
        t.fps,
        t.clock_mhz,
        t.pixels_per_cycle,
        esc(&t.bottleneck),
        t.efficiency,
        t.contexts
    );
    o += "<h2>Images</h2>";
    o += &image("golden (f64)", g, &srgb::rgb8(g));
    o += &image("hw (fixed point)", hw, &srgb::rgb8(hw));
    o += &image(
        "difference (depth error / coverage)",
        g,
        &heat::diff_rgb8(g, hw, depth_range),
    );
    o += "<h2>Unit utilisation</h2>";
    o += &utilisation_svg(s);
    o += "<table><tr><th>unit</th><th>items</th><th>ops</th><th>busy</th><th>stalled</th><th>starved</th><th>lanes</th><th>latency</th><th>interval</th></tr>";
    for (name, u) in &t.units {
        let _ = write!(
            o,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
            esc(name),
            u.items,
            u.ops,
            u.busy,
            u.stalled,
            u.starved,
            u.lanes,
            u.latency,
            u.interval
        );
    }
    o += "</table><h2>FIFO occupancy over time</h2>";
    o += &occupancy_svg(s);
    o += "<table><tr><th>FIFO</th><th>depth</th><th>max</th><th>mean</th><th>cycles full</th></tr>";
    for (name, f) in &t.fifos {
        let _ = write!(
            o,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{:.3}</td><td>{}</td></tr>",
            esc(name),
            f.depth,
            f.max_occupancy,
            f.mean_occupancy,
            f.full_cycles
        );
    }
    let e = &s.error;
    o += "</table><h2>Error against the golden model</h2><table>";
    for (k, v) in [
        (
            "coverage mismatch (pixels)",
            e.coverage_mismatch.to_string(),
        ),
        (
            "coverage mismatch (fraction)",
            format!("{:.3e}", e.coverage_mismatch_frac),
        ),
        ("depth RMSE", format!("{:.3e}", e.depth_rmse)),
        (
            "depth p99 |error|",
            format!("{:.3e} ({:.2} LSB16)", e.depth_p99_abs, e.depth_p99_lsb16),
        ),
        ("depth max |error|", format!("{:.3e}", e.depth_max_abs)),
        (
            "normal mean / max (deg)",
            format!("{:.4} / {:.4}", e.normal_mean_deg, e.normal_max_deg),
        ),
        ("PSNR (dB)", format!("{:.2}", e.psnr_db)),
        ("overflows", s.hw.datapaths.overflows().to_string()),
    ] {
        let _ = write!(o, "<tr><td>{k}</td><td>{v}</td></tr>");
    }
    o += "</table>";
    o += &budget_section(s);
    o += "<h2>Datapaths</h2><table><tr><th>datapath</th><th>format</th><th>ops</th><th>wraps</th><th>saturations</th><th>min</th><th>max</th></tr>";
    for (name, c) in &s.hw.datapaths.datapaths {
        let _ = write!(
            o,
            "<tr><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.4e}</td><td>{:.4e}</td></tr>",
            esc(name),
            esc(&format!("{:?}", c.format)),
            c.ops,
            c.wraps,
            c.saturations,
            c.min,
            c.max
        );
    }
    let _ = write!(
        o,
        "</table><h2>Units instantiated</h2><p>{}</p><h2>Configuration</h2><p>{}</p><pre>{}</pre><p>Simulator wall time {:.0} ms; timing model {:.1} M cycles/s ({:.1} M per CPU second of its thread).</p></body></html>",
        esc(&crate::pipeline::unit::list(&s.hw.units)),
        esc(&s.config_source.display().to_string()),
        esc(&s.config.to_toml()),
        s.wall_ms,
        t.sim_cycles_per_s / 1e6,
        t.sim_cycles_per_cpu_s / 1e6
    );
    o
}
