//! How the simulator's time and memory grow with image size and primitive count
//! (issue 9, item 3): each point is a separate `convpipe render` process under
//! `/usr/bin/time -v`, so its maximum resident set size is its own. Writes
//! `scale.csv` and `scale.svg` (time and memory against pixels and against primitives)
//! into `$SCALE_OUT` (default `target/scale`); docs/performance.md shows the result.
//!
//! Run with `cargo bench --bench scale`. Knobs (environment): `SCALE_SIZES` (default
//! `256,512,1024,2048,4096`), `SCALE_HW_MAX` (largest size for the hardware model,
//! default 512), `SCALE_UNIFORM_MAX` (largest size for `uniform.toml`, default 1024),
//! `SCALE_COUNTS` (default `10,100,1000,10000,100000`), `SCALE_HW_COUNT_MAX` (most
//! primitives for the hardware model, default 1000), `SCALE_COUNT_SIZE`
//! (image side of the count sweep, default 256), `CONVPIPE_BIN` (the binary to measure),
//! `SCALE_PLOT_ONLY=FILE.csv` (redraw `scale.svg` from an earlier `scale.csv`, measure
//! nothing).
//! Not part of the test suite.
//!
//! The count sweep's scenes are `n` points placed uniformly per unit volume in the view
//! pyramid between depths 2.5 and 18 (as `scenes/uniform.toml`), with radius
//! `0.12 · (1000 / n)^(1/3)` so that the scene stays "many small objects spread evenly"
//! at every `n` (the spheres fill the same fraction of the volume).

use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The binary measured: `$CONVPIPE_BIN` if set (a fixed copy, while others rebuild), else
/// the one cargo built with this bench.
fn bin() -> String {
    std::env::var("CONVPIPE_BIN").unwrap_or_else(|_| env!("CARGO_BIN_EXE_convpipe").into())
}

/// One measured run.
struct Row {
    sweep: String,
    scene: String,
    model: String,
    side: u32,
    primitives: usize,
    render_ms: f64,
    process_s: f64,
    max_rss_mb: f64,
}

fn env_list(name: &str, default: &str) -> Vec<u64> {
    std::env::var(name)
        .unwrap_or_else(|_| default.into())
        .split(',')
        .filter_map(|s| s.trim().parse().ok())
        .collect()
}

/// Deterministic uniform numbers in `[0, 1)`.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `n` points spread evenly through the view pyramid (see the module docs).
fn points_scene(n: usize) -> String {
    let (z0, z1, t) = (2.5f64, 18.0f64, (20.0f64.to_radians()).tan());
    let radius = 0.12 * (1000.0 / n as f64).cbrt();
    let mut s = String::new();
    let _ = write!(
        s,
        "name = \"{n} points\"\nthreshold = 0.5\nshell_cutoff = 0.01\n\n\
         [camera]\nprojection = \"perspective\"\neye = [0.0, 0.0, 0.0]\n\
         target = [0.0, 0.0, 1.0]\nup = [0.0, 1.0, 0.0]\nfov_y_deg = 40.0\nnear = 1.0\nfar = 20.0\n\n\
         [image]\nwidth = 256\nheight = 256\nbackground = [0.05, 0.05, 0.08]\n\n\
         [light]\ndirection = [-0.4, 0.6, -0.7]\nambient = 0.15\n"
    );
    let mut rng = Lcg(2002 + n as u64);
    for _ in 0..n {
        // Uniform per volume: z³ uniform between z0³ and z1³.
        let z = (z0.powi(3) + rng.next() * (z1.powi(3) - z0.powi(3))).cbrt();
        let half = (t * z - radius).max(0.0);
        let x = half * (2.0 * rng.next() - 1.0);
        let y = half * (2.0 * rng.next() - 1.0);
        let c = [
            0.3 + 0.6 * rng.next(),
            0.3 + 0.6 * rng.next(),
            0.3 + 0.6 * rng.next(),
        ];
        let _ = write!(
            s,
            "\n[[primitive]]\nkind = \"point\"\ncenter = [{x:.5}, {y:.5}, {z:.5}]\n\
             radius = {radius:.5}\ncolor = [{:.3}, {:.3}, {:.3}]\n",
            c[0], c[1], c[2]
        );
    }
    s
}

/// Render `scene` with `model` at `side`² in its own process; `None` if it failed.
fn measure(dir: &Path, scene: &Path, model: &str, side: u32) -> Option<(f64, f64, f64)> {
    let stats = dir.join("stats.json");
    let out = Command::new("/usr/bin/time")
        .arg("-v")
        .arg(bin())
        .arg("render")
        .arg(scene)
        .args([
            "--model",
            model,
            "--width",
            &side.to_string(),
            "--height",
            &side.to_string(),
        ])
        .arg("-o")
        .arg(dir.join("out.png"))
        .arg("--stats")
        .arg(&stats)
        .output()
        .ok()?;
    if !out.status.success() {
        eprintln!(
            "{}: {}",
            scene.display(),
            String::from_utf8_lossy(&out.stderr)
        );
        return None;
    }
    let err = String::from_utf8_lossy(&out.stderr);
    let field = |key: &str| {
        err.lines()
            .find_map(|l| l.trim().strip_prefix(key).map(|v| v.trim().to_string()))
    };
    let rss_kb: f64 = field("Maximum resident set size (kbytes):")?.parse().ok()?;
    let wall = field("Elapsed (wall clock) time (h:mm:ss or m:ss):")?;
    let process_s = wall
        .split(':')
        .fold(0.0, |acc, p| acc * 60.0 + p.parse::<f64>().unwrap_or(0.0));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&stats).ok()?).ok()?;
    Some((v["wall_ms"].as_f64()?, process_s, rss_kb / 1024.0))
}

fn main() {
    // `cargo bench` passes `--bench`; arguments are ignored.
    let out_dir =
        PathBuf::from(std::env::var("SCALE_OUT").unwrap_or_else(|_| "target/scale".into()));
    std::fs::create_dir_all(&out_dir).expect("output directory");
    let work = std::env::temp_dir().join(format!("convpipe-scale-{}", std::process::id()));
    std::fs::create_dir_all(&work).expect("temp directory");
    let scenes = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let sizes = env_list("SCALE_SIZES", "256,512,1024,2048,4096");
    let hw_max = env_list("SCALE_HW_MAX", "512")
        .first()
        .copied()
        .unwrap_or(512);
    let counts = env_list("SCALE_COUNTS", "10,100,1000,10000,100000");
    let count_side = env_list("SCALE_COUNT_SIZE", "256")
        .first()
        .copied()
        .unwrap_or(256) as u32;
    if let Ok(csv) = std::env::var("SCALE_PLOT_ONLY") {
        let rows = read_csv(Path::new(&csv));
        if let Err(e) = plot(&rows, &out_dir.join("scale.svg")) {
            eprintln!("plot: {e}");
        }
        return;
    }
    let mut rows = Vec::new();
    let mut push = |row: Row| {
        eprintln!(
            "{:<6} {:<10} {:<7} {:>5}² {:>7} prims: render {:>10.1} ms, process {:>7.2} s, max RSS {:>8.1} MB",
            row.sweep,
            row.scene,
            row.model,
            row.side,
            row.primitives,
            row.render_ms,
            row.process_s,
            row.max_rss_mb
        );
        rows.push(row);
    };
    let uniform_max = env_list("SCALE_UNIFORM_MAX", "1024")
        .first()
        .copied()
        .unwrap_or(1024);
    for (name, prims, top) in [("fig8", 9, u64::MAX), ("uniform", 1000, uniform_max)] {
        let path = scenes.join(format!("{name}.toml"));
        for &side in sizes.iter().filter(|&&s| s <= top) {
            for model in ["golden", "hw"] {
                if model == "hw" && side > hw_max {
                    continue;
                }
                if let Some((ms, s, mb)) = measure(&work, &path, model, side as u32) {
                    push(Row {
                        sweep: "size".into(),
                        scene: name.into(),
                        model: model.into(),
                        side: side as u32,
                        primitives: prims,
                        render_ms: ms,
                        process_s: s,
                        max_rss_mb: mb,
                    });
                }
            }
        }
    }
    let hw_count_max = env_list("SCALE_HW_COUNT_MAX", "1000")
        .first()
        .copied()
        .unwrap_or(1000);
    for &n in &counts {
        let path = work.join(format!("points_{n}.toml"));
        std::fs::write(&path, points_scene(n as usize)).expect("write a scene");
        for model in ["golden", "hw"] {
            if model == "hw" && n > hw_count_max {
                continue;
            }
            if let Some((ms, s, mb)) = measure(&work, &path, model, count_side) {
                push(Row {
                    sweep: "count".into(),
                    scene: format!("points_{n}"),
                    model: model.into(),
                    side: count_side,
                    primitives: n as usize,
                    render_ms: ms,
                    process_s: s,
                    max_rss_mb: mb,
                });
            }
        }
    }
    let mut csv =
        String::from("sweep,scene,model,side,pixels,primitives,render_ms,process_s,max_rss_mb\n");
    for r in &rows {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{:.2},{:.3},{:.1}",
            r.sweep,
            r.scene,
            r.model,
            r.side,
            r.side as u64 * r.side as u64,
            r.primitives,
            r.render_ms,
            r.process_s,
            r.max_rss_mb
        );
    }
    std::fs::write(out_dir.join("scale.csv"), csv).expect("write scale.csv");
    if let Err(e) = plot(&rows, &out_dir.join("scale.svg")) {
        eprintln!("plot: {e}");
    }
    let _ = std::fs::remove_dir_all(&work);
    eprintln!("wrote {}", out_dir.join("scale.csv").display());
}

/// The rows of a `scale.csv` this bench wrote.
fn read_csv(path: &Path) -> Vec<Row> {
    let text = std::fs::read_to_string(path).expect("read the CSV");
    text.lines()
        .skip(1)
        .filter_map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (f.len() == 9).then(|| Row {
                sweep: f[0].into(),
                scene: f[1].into(),
                model: f[2].into(),
                side: f[3].parse().unwrap_or(0),
                primitives: f[5].parse().unwrap_or(0),
                render_ms: f[6].parse().unwrap_or(0.0),
                process_s: f[7].parse().unwrap_or(0.0),
                max_rss_mb: f[8].parse().unwrap_or(0.0),
            })
        })
        .collect()
}

/// Four log-log panels: render time and max RSS, against pixels and against primitives.
fn plot(rows: &[Row], path: &Path) -> Result<(), Box<dyn std::error::Error>> {
    let root = SVGBackend::new(path, (1100, 800)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((2, 2));
    let series: [(&str, &str, &str, RGBColor); 6] = [
        ("size", "fig8", "golden", BLUE),
        ("size", "fig8", "hw", RED),
        ("size", "uniform", "golden", GREEN),
        ("size", "uniform", "hw", MAGENTA),
        ("count", "", "golden", BLUE),
        ("count", "", "hw", RED),
    ];
    for (k, panel) in panels.iter().enumerate() {
        let sweep = if k % 2 == 0 { "size" } else { "count" };
        let memory = k >= 2;
        let pick = |r: &Row| -> (f64, f64) {
            let x = if sweep == "size" {
                r.side as f64 * r.side as f64
            } else {
                r.primitives as f64
            };
            (x, if memory { r.max_rss_mb } else { r.render_ms })
        };
        let pts: Vec<(f64, f64)> = rows.iter().filter(|r| r.sweep == sweep).map(pick).collect();
        if pts.is_empty() {
            continue;
        }
        let (x0, x1) = pts
            .iter()
            .fold((f64::MAX, 0.0f64), |(a, b), p| (a.min(p.0), b.max(p.0)));
        let (y0, y1) = pts
            .iter()
            .fold((f64::MAX, 0.0f64), |(a, b), p| (a.min(p.1), b.max(p.1)));
        let title = format!(
            "{} against {}",
            if memory {
                "max RSS (MB)"
            } else {
                "render time (ms)"
            },
            if sweep == "size" {
                "pixels"
            } else {
                "primitives (points, 256²)"
            }
        );
        let mut chart = ChartBuilder::on(panel)
            .caption(title, ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(55)
            .build_cartesian_2d(
                (x0 * 0.8..x1 * 1.25).log_scale(),
                (y0.max(1e-3) * 0.8..y1 * 1.25).log_scale(),
            )?;
        chart
            .configure_mesh()
            .x_desc(if sweep == "size" {
                "pixels"
            } else {
                "primitives"
            })
            .y_desc(if memory { "MB" } else { "ms" })
            .x_label_formatter(&|x| format!("{x:.0e}"))
            .y_label_formatter(&|y| format!("{y}"))
            .draw()?;
        for (sw, scene, model, color) in series {
            if sw != sweep {
                continue;
            }
            let mut s: Vec<(f64, f64)> = rows
                .iter()
                .filter(|r| {
                    r.sweep == sw && r.model == model && (scene.is_empty() || r.scene == scene)
                })
                .map(pick)
                .collect();
            s.sort_by(|a, b| a.0.total_cmp(&b.0));
            if s.is_empty() {
                continue;
            }
            let label = if scene.is_empty() {
                model.to_string()
            } else {
                format!("{scene} {model}")
            };
            chart
                .draw_series(LineSeries::new(s.clone(), color.stroke_width(2)))?
                .label(label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                });
            chart.draw_series(s.into_iter().map(|p| Circle::new(p, 3, color.filled())))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()?;
    }
    root.present()?;
    Ok(())
}
