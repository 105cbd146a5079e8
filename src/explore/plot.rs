//! Plots of a sweep table (plotters): depth error and coverage mismatch against cycles and
//! against area with the Pareto frontier drawn, and both errors against each varied key.
//!
//! `.svg` or `.png` by the file's extension. SVG is the robust choice: its text is plain
//! `<text>` elements, whereas PNG text is rasterised from a system font. Laying out labels
//! needs a system font either way (found through fontconfig); where none is installed the
//! plot is drawn without any text rather than not at all, and [`Written::without_text`]
//! says so.
//!
//! Errors are on log axes (they span decades); an error of exactly 0 is drawn as a
//! triangle on a grey line marked "error 0", a tenth below the smallest non-zero value.
//! In SVG every mark carries its point's number and configuration as a hover title, and
//! where a panel has 12 points or fewer each is labelled `#point`.

use super::table::Table;
use crate::Error;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// How a plot came out.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Written {
    /// No usable font was found, so labels and titles were left out.
    pub without_text: bool,
}

/// One row's numbers.
struct Data {
    depth: Vec<f64>,
    coverage: Vec<f64>,
    cycles: Vec<f64>,
    cost: Vec<f64>,
    pareto: Vec<bool>,
    pareto_cost: Vec<bool>,
    /// Rows that share no hit pixel with golden: no depth error to plot.
    unmeasured: Vec<bool>,
    /// Per varied key: its name, the x of every row, and value labels for non-numbers.
    keys: Vec<(String, Vec<f64>, Option<Vec<String>>)>,
    /// Per row: `#point (key = value, …)`, the SVG's hover title of its marks.
    labels: Vec<String>,
    /// Per row: `#point`, the label drawn beside a mark where a panel has few.
    names: Vec<String>,
}

fn bools(t: &Table, name: &str, source: &Path) -> Result<Vec<bool>, Error> {
    let c = t
        .column(name)
        .ok_or_else(|| Error::input(source, name, "column missing"))?;
    Ok(t.rows.iter().map(|r| r[c].trim() == "true").collect())
}

impl Data {
    fn of(t: &Table, source: &Path) -> Result<Self, Error> {
        let mut keys = Vec::new();
        for k in t.keys() {
            let c = t.column(&k).expect("a key is a column");
            let cells: Vec<&str> = t.rows.iter().map(|r| r[c].trim()).collect();
            let nums: Option<Vec<f64>> = cells.iter().map(|s| s.parse::<f64>().ok()).collect();
            match nums {
                Some(x) => keys.push((k, x, None)),
                None => {
                    let mut names: Vec<String> = Vec::new();
                    let x = cells
                        .iter()
                        .map(|s| match names.iter().position(|n| n == s) {
                            Some(i) => i as f64,
                            None => {
                                names.push(s.to_string());
                                (names.len() - 1) as f64
                            }
                        })
                        .collect();
                    keys.push((k, x, Some(names)));
                }
            }
        }
        let key_cols: Vec<(String, usize)> = t
            .keys()
            .into_iter()
            .filter_map(|k| t.column(&k).map(|c| (k, c)))
            .collect();
        let names: Vec<String> = t.rows.iter().map(|r| format!("#{}", r[0].trim())).collect();
        let labels = t
            .rows
            .iter()
            .zip(&names)
            .map(|(r, n)| {
                let cfg: Vec<String> = key_cols
                    .iter()
                    .map(|(k, c)| format!("{k} = {}", r[*c].trim()))
                    .collect();
                format!("{n} ({})", cfg.join(", "))
            })
            .collect();
        Ok(Data {
            labels,
            names,
            depth: t.floats("depth_p99_abs", source)?,
            coverage: t.floats("coverage_mismatch_frac", source)?,
            cycles: t.floats("cycles", source)?,
            cost: t.floats("area", source)?,
            pareto: bools(t, "pareto", source)?,
            pareto_cost: bools(t, "pareto_area", source)?,
            unmeasured: t
                .error_keys(source)?
                .iter()
                .map(|k| !super::pareto::measurable(k))
                .collect(),
            keys,
        })
    }
}

/// A tick label: plain for ordinary magnitudes, exponent form for large or tiny ones.
fn number(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.2e}")
    } else if v.fract() == 0.0 {
        format!("{v:.0}")
    } else {
        let s = format!("{v:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

/// A linear axis range around `v` with a margin, never empty.
fn span(v: &[f64]) -> std::ops::Range<f64> {
    let f: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    let lo = f.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = f.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !lo.is_finite() {
        return 0.0..1.0;
    }
    let pad = if hi > lo {
        0.05 * (hi - lo)
    } else {
        lo.abs().max(1.0) * 0.05
    };
    (lo - pad)..(hi + pad)
}

/// A log axis range for errors, and the value zeros are drawn at.
fn log_span(v: &[f64]) -> (std::ops::Range<f64>, f64) {
    let pos: Vec<f64> = v
        .iter()
        .copied()
        .filter(|x| x.is_finite() && *x > 0.0)
        .collect();
    let lo = pos.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = pos.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !lo.is_finite() {
        return (1e-7..1.0, 1e-6);
    }
    let floor = lo / 10.0;
    (floor / 2.0..hi * 3.0, floor)
}

struct Panel<'a> {
    title: String,
    x_desc: String,
    y_desc: &'a str,
    x: &'a [f64],
    y: &'a [f64],
    /// Frontier membership per row, drawn as a line through the members by x.
    frontier: Option<&'a [bool]>,
    /// Join the least y per distinct x (error against a key).
    best_per_x: bool,
    /// Rows drawn as crosses on the top edge instead of at their y (depth panels: the
    /// rows that drew nothing golden drew).
    unmeasured: Option<&'a [bool]>,
    x_names: Option<&'a [String]>,
    /// Per row: the hover title and the short label of its mark.
    labels: &'a [String],
    names: &'a [String],
}

/// Where fewer points than this share a panel, each mark gets its `#point` beside it.
const LABEL_BELOW: usize = 13;

/// A mark's place on the SVG canvas and its hover title.
type Hover = (i32, i32, String);

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
    text: bool,
    hover: &mut Vec<Hover>,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let skip = |i: usize| p.unmeasured.is_some_and(|u| u[i]);
    let measured: Vec<f64> = (0..p.y.len())
        .filter(|&i| !skip(i))
        .map(|i| p.y[i])
        .collect();
    let (yr, floor) = log_span(&measured);
    let xr = span(p.x);
    let y_at = |y: f64| if y > 0.0 && y.is_finite() { y } else { floor };
    let mut b = ChartBuilder::on(area);
    b.margin(12);
    if text {
        b.caption(&p.title, ("sans-serif", 18))
            .x_label_area_size(44)
            .y_label_area_size(72);
    }
    let mut chart = b
        .build_cartesian_2d(xr, yr.clone().log_scale())
        .map_err(e)?;
    let int_x = p.x_names.is_some() || p.x.iter().all(|x| x.fract() == 0.0);
    {
        let mut mesh = chart.configure_mesh();
        if text {
            mesh.x_desc(p.x_desc.as_str()).y_desc(p.y_desc);
            mesh.y_label_formatter(&|v| format!("{v:.0e}"));
            let names = p.x_names.map(|n| n.to_vec()).unwrap_or_default();
            let named = p.x_names.is_some();
            let x_label = |v: &f64| {
                let i = v.round();
                let on_int = (v - i).abs() < 1e-6 * v.abs().max(1.0);
                match (named, int_x) {
                    (true, _) if on_int && i >= 0.0 => {
                        names.get(i as usize).cloned().unwrap_or_default()
                    }
                    (true, _) => String::new(),
                    (false, true) if !on_int => String::new(),
                    _ => number(*v),
                }
            };
            if named {
                mesh.x_labels(names.len().max(2));
            }
            mesh.x_label_formatter(&x_label);
            mesh.draw().map_err(e)?;
        } else {
            mesh.x_labels(0).y_labels(0).draw().map_err(e)?;
        }
    }
    if measured.contains(&0.0) {
        let xr = span(p.x);
        chart
            .draw_series(LineSeries::new(
                [(xr.start, floor), (xr.end, floor)],
                BLACK.mix(0.3).stroke_width(1),
            ))
            .map_err(e)?;
        if text {
            chart
                .draw_series(std::iter::once(Text::new(
                    "error 0",
                    (xr.start + 0.02 * (xr.end - xr.start), floor * 1.6),
                    ("sans-serif", 12),
                )))
                .map_err(e)?;
        }
    }
    let rows: Vec<usize> = (0..p.x.len())
        .filter(|&i| p.x[i].is_finite() && !skip(i))
        .collect();
    let pts: Vec<(f64, f64)> = rows.iter().map(|&i| (p.x[i], y_at(p.y[i]))).collect();
    let top = yr.end / 1.6;
    let nothing: Vec<(f64, f64)> = (0..p.x.len())
        .filter(|&i| p.x[i].is_finite() && skip(i))
        .map(|i| (p.x[i], top))
        .collect();
    chart
        .draw_series(
            nothing
                .iter()
                .map(|&q| Cross::new(q, 5, BLACK.stroke_width(2))),
        )
        .map_err(e)?;
    if text && !nothing.is_empty() {
        let xr = span(p.x);
        chart
            .draw_series(std::iter::once(Text::new(
                "x: drew nothing golden drew",
                (xr.start + 0.02 * (xr.end - xr.start), top / 2.5),
                ("sans-serif", 12),
            )))
            .map_err(e)?;
    }
    // A point of error 0 gets its own mark (a triangle on the "error 0" line), others a dot.
    let zero = |i: usize| p.y[i] == 0.0;
    chart
        .draw_series(
            rows.iter()
                .zip(&pts)
                .filter(|(i, _)| !zero(**i))
                .map(|(_, &q)| Circle::new(q, 3, BLUE.mix(0.6).filled())),
        )
        .map_err(e)?;
    chart
        .draw_series(
            rows.iter()
                .zip(&pts)
                .filter(|(i, _)| zero(**i))
                .map(|(_, &q)| TriangleMarker::new(q, 5, GREEN.mix(0.9).filled())),
        )
        .map_err(e)?;
    if text && pts.len() < LABEL_BELOW {
        chart
            .draw_series(
                rows.iter().zip(&pts).map(|(&i, &q)| {
                    Text::new(p.names[i].clone(), q, ("sans-serif", 11)).into_dyn()
                }),
            )
            .map_err(e)?;
    }
    for (&i, q) in rows.iter().zip(&pts) {
        let (px, py) = chart.backend_coord(q);
        hover.push((px, py, p.labels[i].clone()));
    }
    if let Some(on) = p.frontier {
        let mut f: Vec<(f64, f64)> =
            p.x.iter()
                .zip(p.y)
                .zip(on)
                .filter(|((x, _), on)| **on && x.is_finite())
                .map(|((&x, &y), _)| (x, y_at(y)))
                .collect();
        f.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
        chart
            .draw_series(LineSeries::new(f.iter().copied(), RED.stroke_width(2)))
            .map_err(e)?;
        chart
            .draw_series(f.iter().map(|&q| Circle::new(q, 5, RED.stroke_width(2))))
            .map_err(e)?;
    }
    if p.best_per_x {
        let mut best: Vec<(f64, f64)> = Vec::new();
        let mut sorted = pts.clone();
        sorted.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
        for q in sorted {
            if best.last().is_none_or(|l| l.0 != q.0) {
                best.push(q);
            }
        }
        chart
            .draw_series(LineSeries::new(best, BLACK.stroke_width(1)))
            .map_err(e)?;
    }
    Ok(())
}

const DEPTH: &str = "depth p99 |t_hw - t_golden|, scene units";
const COVERAGE: &str = "coverage mismatch, fraction of pixels";
const CYCLES: &str = "cycles per frame";
const COST: &str = "area, gates (NAND2 equivalents)";

fn draw_all<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    d: &Data,
    text: bool,
    hover: &mut Vec<Hover>,
) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let rows = 2 + d.keys.len();
    let areas = root.split_evenly((rows, 2));
    let mut panels = vec![
        Panel {
            title: "depth error against cycles (red: Pareto frontier)".into(),
            x_desc: CYCLES.into(),
            y_desc: DEPTH,
            x: &d.cycles,
            y: &d.depth,
            frontier: Some(&d.pareto),
            best_per_x: false,
            unmeasured: Some(&d.unmeasured),
            x_names: None,
            labels: &d.labels,
            names: &d.names,
        },
        Panel {
            title: "depth error against area (red: Pareto frontier)".into(),
            x_desc: COST.into(),
            y_desc: DEPTH,
            x: &d.cost,
            y: &d.depth,
            frontier: Some(&d.pareto_cost),
            best_per_x: false,
            unmeasured: Some(&d.unmeasured),
            x_names: None,
            labels: &d.labels,
            names: &d.names,
        },
        Panel {
            title: "coverage mismatch against cycles (red: Pareto frontier)".into(),
            x_desc: CYCLES.into(),
            y_desc: COVERAGE,
            x: &d.cycles,
            y: &d.coverage,
            frontier: Some(&d.pareto),
            best_per_x: false,
            unmeasured: None,
            x_names: None,
            labels: &d.labels,
            names: &d.names,
        },
        Panel {
            title: "coverage mismatch against area (red: Pareto frontier)".into(),
            x_desc: COST.into(),
            y_desc: COVERAGE,
            x: &d.cost,
            y: &d.coverage,
            frontier: Some(&d.pareto_cost),
            best_per_x: false,
            unmeasured: None,
            x_names: None,
            labels: &d.labels,
            names: &d.names,
        },
    ];
    for (k, x, names) in &d.keys {
        for (y, y_desc, what, unmeasured) in [
            (&d.depth, DEPTH, "depth error", Some(&d.unmeasured[..])),
            (&d.coverage, COVERAGE, "coverage mismatch", None),
        ] {
            panels.push(Panel {
                title: format!("{what} against {k} (line: best per value)"),
                x_desc: k.clone(),
                y_desc,
                x,
                y,
                frontier: None,
                best_per_x: true,
                unmeasured,
                x_names: names.as_deref(),
                labels: &d.labels,
                names: &d.names,
            });
        }
    }
    for (a, p) in areas.iter().zip(&panels) {
        draw_panel(a, p, text, hover)?;
    }
    root.present().map_err(|e| e.to_string())
}

/// Draws the whole figure into encoded file bytes.
type Renderer = fn(&Data, (u32, u32), bool) -> Result<Vec<u8>, String>;

/// Panel size in pixels.
const PANEL: (u32, u32) = (640, 420);

fn render_svg(d: &Data, size: (u32, u32), text: bool) -> Result<Vec<u8>, String> {
    let mut s = String::new();
    let mut hover = Vec::new();
    {
        let root = SVGBackend::with_string(&mut s, size).into_drawing_area();
        draw_all(root, d, text, &mut hover)?;
    }
    // Each mark's configuration on hover: an invisible disc over it with a <title>.
    let mut titles = String::new();
    for (x, y, label) in hover {
        titles += &format!(
            "<circle cx=\"{x}\" cy=\"{y}\" r=\"6\" fill=\"#000\" fill-opacity=\"0\"><title>{}</title></circle>\n",
            label
                .replace('&', "&amp;")
                .replace('<', "&lt;")
                .replace('>', "&gt;")
        );
    }
    if let Some(end) = s.rfind("</svg>") {
        s.insert_str(end, &titles);
    }
    Ok(s.into_bytes())
}

fn render_png(d: &Data, size: (u32, u32), text: bool) -> Result<Vec<u8>, String> {
    let mut buf = vec![255u8; size.0 as usize * size.1 as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buf, size).into_drawing_area();
        draw_all(root, d, text, &mut Vec::new())?;
    }
    let img = image::RgbImage::from_raw(size.0, size.1, buf).ok_or("bad image buffer")?;
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png)
        .map_err(|e| e.to_string())?;
    Ok(out.into_inner())
}

/// The renderer for `path`'s extension, or the one-line error for any other.
fn renderer(path: &Path) -> Result<Renderer, Error> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "svg" => Ok(render_svg),
        "png" => Ok(render_png),
        _ => Err(Error::input(
            Path::new("<command line>"),
            "--plot",
            format!("{}: the file must end in .svg or .png", path.display()),
        )),
    }
}

/// Check, before a sweep runs, that a plot can be written to `path`: a known extension
/// and a place to write it.
pub fn check_path(path: &Path) -> Result<(), Error> {
    renderer(path)?;
    crate::io::check_output_file(path, "--plot")
}

/// Plot `table` (read from `source`) to `path` (`.svg` or `.png`), atomically.
pub fn write(table: &Table, source: &Path, path: &Path) -> Result<Written, Error> {
    let d = Data::of(table, source)?;
    let size = (PANEL.0 * 2, PANEL.1 * (2 + d.keys.len() as u32));
    let render = renderer(path)?;
    let (bytes, without_text) = match render(&d, size, true) {
        Ok(b) => (b, false),
        Err(_) => (
            render(&d, size, false)
                .map_err(|e| Error::input(path, "", format!("plotting failed: {e}")))?,
            true,
        ),
    };
    crate::io::write_bytes(path, &bytes)?;
    Ok(Written { without_text })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table() -> Table {
        let keys = vec![
            "formats.coefficient.frac".to_string(),
            "algorithm.envelope".to_string(),
        ];
        let h = super::super::table::header(&keys);
        let col = |n: &str| h.iter().position(|x| x == n).unwrap();
        let mut rows = Vec::new();
        for (i, (frac, env, err, cyc)) in [
            (20, "tight", 1e-3, 100.0),
            (30, "tight", 0.0, 120.0),
            (20, "paper", 2e-3, 90.0),
            (30, "paper", 1e-6, 110.0),
        ]
        .into_iter()
        .enumerate()
        {
            let mut r = vec!["0".to_string(); h.len()];
            r[0] = i.to_string();
            r[1] = frac.to_string();
            r[2] = env.to_string();
            r[col("pixels_both_hit")] = "4".into();
            r[col("depth_p99_abs")] = err.to_string();
            r[col("cycles")] = cyc.to_string();
            r[col("area")] = (frac * 10).to_string();
            r[col("pareto")] = "false".into();
            r[col("pareto_area")] = "false".into();
            rows.push(r);
        }
        let mut t = Table { header: h, rows };
        t.recompute_pareto(Path::new("t")).unwrap();
        t
    }

    #[test]
    fn both_formats_render_with_and_without_text() {
        let d = Data::of(&table(), Path::new("t")).unwrap();
        let size = (PANEL.0 * 2, PANEL.1 * 4);
        for text in [true, false] {
            // Text needs a system font; where there is none, only the text-free plot is
            // required to work.
            if let Ok(svg) = render_svg(&d, size, text) {
                let s = String::from_utf8(svg).unwrap();
                assert!(s.starts_with("<svg") && s.contains("<circle"), "{text}");
            } else {
                assert!(text, "the text-free SVG must always render");
            }
            if let Ok(png) = render_png(&d, size, text) {
                assert_eq!(&png[1..4], b"PNG");
            } else {
                assert!(text, "the text-free PNG must always render");
            }
        }
    }

    #[test]
    fn svg_marks_carry_their_configuration_and_error_zero_its_own_mark() {
        let d = Data::of(&table(), Path::new("t")).unwrap();
        let size = (PANEL.0 * 2, PANEL.1 * 4);
        let s = String::from_utf8(render_svg(&d, size, false).unwrap()).unwrap();
        // Every mark of every panel has a hover title naming its point and configuration:
        // 4 rows in 4 cost/cycle panels and 2 panels per key, row 1 on each of them.
        let title = "<title>#1 (formats.coefficient.frac = 30, algorithm.envelope = tight)</title>";
        assert_eq!(s.matches(title).count(), 8, "{s}");
        assert_eq!(s.matches("<title>#").count(), 4 * 8);
        // Row 1's depth error is 0: its depth marks are triangles, not dots.
        assert!(s.contains("<polygon"), "no triangle for the error-0 point");
    }

    #[test]
    fn axis_ranges_are_never_empty() {
        assert_eq!(span(&[]), 0.0..1.0);
        let r = span(&[5.0, 5.0]);
        assert!(r.start < 5.0 && r.end > 5.0);
        let (r, floor) = log_span(&[0.0, 1e-3, 1e-1]);
        assert!(r.start < floor && floor < 1e-3 && r.end > 1e-1);
        let (r, floor) = log_span(&[0.0]);
        assert!(r.start < floor && floor < r.end);
    }
}
