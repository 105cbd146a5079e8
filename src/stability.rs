//! The stress suite (`scenes/stress/`): every scene through the reference, the golden model
//! and the bit-accurate model, and one Markdown table of how far apart they are, which
//! datapaths overflowed and which numerical fixes fired (docs/algorithm.md §5).
//!
//! The golden model runs with the configuration's algorithm parameters, so that
//! `hw vs golden` measures the arithmetic alone and `golden vs reference` the algorithm.
//! A scene that fails to load or render, or panics, becomes a row saying so instead of
//! ending the run: the suite exists to find such scenes.

use crate::frame::RenderStats;
use crate::hw::HwConfig;
use crate::report::{Comparison, compare};
use crate::scene::Scene;
use crate::scene::validate::MAX_IMAGE_PIXELS;
use crate::{golden, hw, reference};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// `extra` counters that measure ordinary work rather than a fix firing; every other
/// key (including ones added later) is reported as a fix.
pub const WORK_COUNTERS: &[&str] = &[
    "tiles_culled",
    "pmu_runs",
    "depth_tests",
    "pieces",
    "bisections",
    "pixels_reached",
    "spans",
];

/// Largest `golden vs reference` coverage mismatch, as a fraction of the pixels, that
/// still passes: about one pixel in 500, the share of silhouette pixels whose centre lies
/// within rounding of the surface at 128².
pub const COVERAGE_TOL: f64 = 2e-3;

/// Largest `golden vs reference` 99th-percentile depth error, in 16-bit depth LSBs, that
/// still passes (a 16-bit depth buffer would see at most this many codes of error).
pub const DEPTH_P99_LSB16_TOL: f64 = 16.0;

/// Largest `hw vs golden` coverage mismatch fraction that passes.
pub const HW_COVERAGE_TOL: f64 = 2e-3;

/// Largest `hw vs golden` 99th-percentile depth error in 16-bit LSBs that passes.
pub const HW_DEPTH_P99_LSB16_TOL: f64 = 1.0;

/// What to run.
#[derive(Clone, Debug)]
pub struct Options {
    /// The directory whose `*.toml` files are the suite (in name order).
    pub scenes_dir: PathBuf,
    /// The hardware configuration the bit-accurate model runs (its algorithm parameters
    /// also drive the golden model).
    pub hw: HwConfig,
    /// The file `hw` came from (`--hw`), named in messages and in the report.
    pub hw_source: PathBuf,
    /// Override every scene's image width (`--width`, `1 ..= 65536`).
    pub width: Option<u32>,
    /// Override every scene's image height (`--height`, `1 ..= 65536`); with the width at
    /// most 2^28 pixels, like `[image]`.
    pub height: Option<u32>,
    /// The judge's sampling.
    pub reference: reference::Options,
    /// Called with each scene's file name as it starts (for a progress display).
    pub progress: Option<fn(&str)>,
}

/// Host time of each model on one scene, milliseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct WallMs {
    /// The reference (the judge).
    pub reference: f64,
    /// The golden (f64) model.
    pub golden: f64,
    /// The bit-accurate model.
    pub hw: f64,
}

/// The measurements of one scene that ran to the end.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Measured {
    /// Image width rendered, pixels (after any override).
    pub width: u32,
    /// Image height rendered, pixels (after any override).
    pub height: u32,
    /// Primitives in the scene.
    pub primitives: usize,
    /// Golden judged by the reference.
    pub golden_vs_reference: Comparison,
    /// Hardware judged by golden.
    pub hw_vs_golden: Comparison,
    /// Hardware overflows (wraps plus saturations) per datapath, only those with any.
    pub overflows: BTreeMap<String, u64>,
    /// NaN inputs converted into hardware datapaths, per datapath, only those with any.
    pub invalid: BTreeMap<String, u64>,
    /// Fix counters (`extra` minus [`WORK_COUNTERS`]) of golden and hw, `(golden, hw)`,
    /// only those nonzero in either.
    pub fixes: BTreeMap<String, (u64, u64)>,
    /// Host time of each model (not judged; speed belongs to benchmarks).
    pub wall_ms: WallMs,
}

impl Measured {
    /// The reasons this scene fails the tolerances; empty when it passes.
    pub fn failures(&self) -> Vec<String> {
        let mut v = Vec::new();
        let golden = (COVERAGE_TOL, DEPTH_P99_LSB16_TOL, 1);
        exceeded(
            &mut v,
            "golden vs reference",
            &self.golden_vs_reference,
            golden,
        );
        let hw = (HW_COVERAGE_TOL, HW_DEPTH_P99_LSB16_TOL, 2);
        exceeded(&mut v, "hw vs golden", &self.hw_vs_golden, hw);
        v
    }
}

/// Pushes a line per tolerance `c` exceeds: `(coverage fraction, depth p99 in LSB16,
/// digits of the LSB16 figure)`.
fn exceeded(
    v: &mut Vec<String>,
    pair: &str,
    c: &Comparison,
    (cov, depth, digits): (f64, f64, usize),
) {
    if c.coverage_mismatch_frac > cov {
        v.push(format!(
            "{pair}: {} pixels of coverage differ ({:.2} %)",
            c.coverage_mismatch,
            100.0 * c.coverage_mismatch_frac
        ));
    }
    if c.depth_p99_lsb16 > depth {
        v.push(format!(
            "{pair}: depth p99 {:.3e} = {:.digits$} LSB16",
            c.depth_p99_abs, c.depth_p99_lsb16
        ));
    }
}

/// How one scene of the suite went.
#[derive(Clone, Debug, serde::Serialize)]
pub enum Outcome {
    /// All three models ran.
    Measured(Box<Measured>),
    /// The scene or a model returned an error (the message).
    Error(String),
    /// A model panicked (the panic message): always a bug.
    Panic(String),
}

/// One row of the table.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Row {
    /// The scene's file name.
    pub file: String,
    /// The scene's `name` (the file stem when it did not load).
    pub name: String,
    /// Measurements, or why there are none.
    pub outcome: Outcome,
}

/// The whole suite's results.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Suite {
    /// The directory the scenes came from ([`Options::scenes_dir`]).
    pub scenes_dir: PathBuf,
    /// The hardware configuration's file ([`Options::hw_source`]).
    pub hw_source: PathBuf,
    /// One row per scene file, in name order.
    pub rows: Vec<Row>,
}

impl Suite {
    /// Scenes that errored or panicked.
    pub fn broken(&self) -> usize {
        self.rows
            .iter()
            .filter(|r| !matches!(r.outcome, Outcome::Measured(_)))
            .count()
    }
}

/// The suite's scene files: `*.toml` directly in `dir`, in name order.
pub fn scene_files(dir: &Path) -> Result<Vec<PathBuf>, crate::Error> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| crate::Error::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && p.extension().is_some_and(|x| x == "toml"))
        .collect();
    v.sort();
    Ok(v)
}

/// The message a panic carried.
fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        s.to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "(no message)".into()
    }
}

/// `extra` minus the work counters.
fn fix_counters(s: &RenderStats) -> impl Iterator<Item = (&String, u64)> {
    s.extra
        .iter()
        .filter(|(k, _)| !WORK_COUNTERS.contains(&k.as_str()))
        .map(|(k, v)| (k, *v))
}

/// Run the three models on one loaded scene.
fn measure(scene: &Scene, opts: &Options) -> Result<Measured, crate::Error> {
    let (rf, rs) = reference::render_with(scene, &opts.reference);
    let (gf, gs) = golden::render(scene, &opts.hw.options())?;
    let hwr = hw::render(scene, &opts.hw, &opts.hw_source, false)?;
    let range = scene.camera.far - scene.camera.near;
    let mut fixes: BTreeMap<String, (u64, u64)> = BTreeMap::new();
    for (k, v) in fix_counters(&gs) {
        fixes.entry(k.clone()).or_default().0 = v;
    }
    for (k, v) in fix_counters(&hwr.stats) {
        fixes.entry(k.clone()).or_default().1 = v;
    }
    fixes.retain(|_, (g, h)| *g > 0 || *h > 0);
    let dp = &hwr.datapaths.datapaths;
    Ok(Measured {
        width: gf.width,
        height: gf.height,
        primitives: scene.primitives.len(),
        golden_vs_reference: compare(&gf, &rf, range),
        hw_vs_golden: compare(&hwr.frame, &gf, range),
        overflows: dp
            .iter()
            .filter(|(_, c)| c.overflows() > 0)
            .map(|(k, c)| (k.clone(), c.overflows()))
            .collect(),
        invalid: dp
            .iter()
            .filter(|(_, c)| c.invalid > 0)
            .map(|(k, c)| (k.clone(), c.invalid))
            .collect(),
        fixes,
        wall_ms: WallMs {
            reference: rs.wall_ms,
            golden: gs.wall_ms,
            hw: hwr.stats.wall_ms,
        },
    })
}

/// Load, size and measure one scene file, catching errors and panics.
pub fn run_scene(path: &Path, opts: &Options) -> Row {
    let file = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let stem = path
        .file_stem()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let scene = match Scene::load(path) {
        Ok(s) => {
            let (w, h) = (s.image.width, s.image.height);
            let (w, h) = (opts.width.unwrap_or(w), opts.height.unwrap_or(h));
            if u64::from(w) * u64::from(h) > MAX_IMAGE_PIXELS {
                return Row {
                    file,
                    name: s.name,
                    outcome: Outcome::Error(format!(
                        "{w} x {h} = {} pixels; at most {MAX_IMAGE_PIXELS} (2^28)",
                        u64::from(w) * u64::from(h)
                    )),
                };
            }
            s.with_size(w, h)
        }
        Err(e) => {
            return Row {
                file,
                name: stem,
                outcome: Outcome::Error(e.to_string()),
            };
        }
    };
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| measure(&scene, opts)));
    let outcome = match result {
        Ok(Ok(m)) => Outcome::Measured(Box::new(m)),
        Ok(Err(e)) => Outcome::Error(e.to_string()),
        Err(p) => Outcome::Panic(panic_message(p.as_ref())),
    };
    Row {
        file,
        name: scene.name.clone(),
        outcome,
    }
}

/// Size overrides obey the scene format's limits (`Scene::with_size` does not check).
fn check_size(opts: &Options) -> Result<(), crate::Error> {
    let cl = Path::new("<command line>");
    for (name, v) in [("--width", opts.width), ("--height", opts.height)] {
        if let Some(v) = v.filter(|v| !(1..=65536).contains(v)) {
            return Err(crate::Error::input(
                cl,
                name,
                format!("must be in 1..=65536, got {v}"),
            ));
        }
    }
    if let (Some(w), Some(h)) = (opts.width, opts.height) {
        let px = u64::from(w) * u64::from(h);
        if px > MAX_IMAGE_PIXELS {
            return Err(crate::Error::input(
                cl,
                "--width",
                format!("{w} x {h} = {px} pixels; at most {MAX_IMAGE_PIXELS} (2^28)"),
            ));
        }
    }
    Ok(())
}

/// Run every scene of `opts.scenes_dir`.
pub fn run(opts: &Options) -> Result<Suite, crate::Error> {
    check_size(opts)?;
    let files = scene_files(&opts.scenes_dir)?;
    let rows = files
        .iter()
        .map(|p| {
            if let Some(f) = opts.progress {
                f(&p.file_name().unwrap_or_default().to_string_lossy());
            }
            run_scene(p, opts)
        })
        .collect();
    Ok(Suite {
        scenes_dir: opts.scenes_dir.clone(),
        hw_source: opts.hw_source.clone(),
        rows,
    })
}

/// A count with its share of the pixels.
fn coverage(c: &Comparison) -> String {
    if c.coverage_mismatch == 0 {
        "0".into()
    } else {
        format!(
            "{} ({:.2} %)",
            c.coverage_mismatch,
            100.0 * c.coverage_mismatch_frac
        )
    }
}

/// Depth p99 in scene units and 16-bit LSBs; `–` when no pixel was hit by both.
fn depth(c: &Comparison) -> String {
    if c.pixels_both_hit == 0 {
        "–".into()
    } else {
        format!("{:.2e} / {:.2}", c.depth_p99_abs, c.depth_p99_lsb16)
    }
}

fn normal(c: &Comparison) -> String {
    if c.pixels_both_hit == 0 {
        "–".into()
    } else {
        format!("{:.2e}", c.normal_mean_deg)
    }
}

/// `name n` pairs joined, or `–`.
fn counts(m: &BTreeMap<String, u64>) -> String {
    if m.is_empty() {
        return "–".into();
    }
    m.iter()
        .map(|(k, v)| format!("{k} {v}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Keeps a message from breaking the table.
fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace('\n', " ")
}

/// What each column means; written above the table.
pub const LEGEND: &str = "\
Columns: **g↔ref** is the golden model judged by the brute-force reference, **hw↔g** the
bit-accurate model judged by golden (with the configuration's algorithm parameters, so
it measures the arithmetic alone). **cov** is the number of pixels exactly one of the two
hit (and their share). **depth p99** is the 99th percentile of |t_a − t_b| over pixels
both hit, in scene units / in LSBs of a 16-bit depth buffer over `far − near`. **normal**
is the mean angle between the normals, degrees. **overflows** lists the hardware
datapaths that wrapped or saturated (and NaN inputs, `nan`), with counts. **fixes
fired** lists every nonzero `extra` counter of the render stats that is not plain work,
as golden/hw (e.g. `refinements`: adaptive root-solver splits; `bound_skips`: pieces
skipped by a rigorous field bound; `extent_culls`, `depth_range_culls`: shells culled by
their screen and depth extents; `field_clamps`, `root_checks_failed`, `tangent_roots`,
`refine_budget_hits`: the root solver's stability measures, see `docs/stability.md`).
**ms** is host time of reference / golden / hw.
A scene **fails** when g↔ref coverage exceeds 0.2 % of the pixels or its depth p99
exceeds 16 LSB16, or hw↔g coverage exceeds 0.2 % or its depth p99 exceeds 1 LSB16.
";

impl Suite {
    /// The Markdown document: a heading, the legend, the table and the list of failures.
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(s, "# Stability: the stress suite\n");
        let _ = writeln!(
            s,
            "Output of `convpipe stability --scenes {} --hw {}`.\n",
            self.scenes_dir.display(),
            self.hw_source.display()
        );
        let _ = writeln!(s, "{LEGEND}");
        let _ = writeln!(
            s,
            "| scene | size | g↔ref cov | g↔ref depth p99 | g↔ref normal ° | hw↔g cov | \
             hw↔g depth p99 | hw↔g normal ° | overflows | fixes fired (golden/hw) | \
             ms (ref/golden/hw) | verdict |"
        );
        let _ = writeln!(s, "|{}", "---|".repeat(12));
        for r in &self.rows {
            match &r.outcome {
                Outcome::Measured(m) => {
                    let mut ov = counts(&m.overflows);
                    if !m.invalid.is_empty() {
                        let nan: BTreeMap<String, u64> = m
                            .invalid
                            .iter()
                            .map(|(k, v)| (format!("{k} nan"), *v))
                            .collect();
                        ov = if ov == "–" {
                            counts(&nan)
                        } else {
                            format!("{ov}, {}", counts(&nan))
                        };
                    }
                    let fixes = if m.fixes.is_empty() {
                        "–".to_string()
                    } else {
                        m.fixes
                            .iter()
                            .map(|(k, (g, h))| format!("{k} {g}/{h}"))
                            .collect::<Vec<_>>()
                            .join(", ")
                    };
                    let verdict = if m.failures().is_empty() {
                        "ok"
                    } else {
                        "**FAIL**"
                    };
                    let w = &m.wall_ms;
                    let _ = writeln!(
                        s,
                        "| `{}` | {}×{} | {} | {} | {} | {} | {} | {} | {} | {} | {:.0}/{:.0}/{:.0} | {} |",
                        r.file,
                        m.width,
                        m.height,
                        coverage(&m.golden_vs_reference),
                        depth(&m.golden_vs_reference),
                        normal(&m.golden_vs_reference),
                        coverage(&m.hw_vs_golden),
                        depth(&m.hw_vs_golden),
                        normal(&m.hw_vs_golden),
                        ov,
                        fixes,
                        w.reference,
                        w.golden,
                        w.hw,
                        verdict
                    );
                }
                Outcome::Error(e) => {
                    let _ = writeln!(
                        s,
                        "| `{}` | error: {} |{}",
                        r.file,
                        cell(e),
                        " |".repeat(10)
                    );
                }
                Outcome::Panic(e) => {
                    let _ = writeln!(
                        s,
                        "| `{}` | **PANIC**: {} |{}",
                        r.file,
                        cell(e),
                        " |".repeat(10)
                    );
                }
            }
        }
        let _ = writeln!(s, "\n## What failed\n");
        let mut any = false;
        for r in &self.rows {
            let reasons = match &r.outcome {
                Outcome::Measured(m) => m.failures(),
                Outcome::Error(e) => vec![format!("error: {e}")],
                Outcome::Panic(e) => vec![format!("panic: {e}")],
            };
            for why in reasons {
                any = true;
                let _ = writeln!(s, "- `{}` ({}): {}", r.file, r.name, why);
            }
        }
        if !any {
            let _ = writeln!(s, "Nothing: every scene is within the tolerances.");
        }
        s
    }

    /// Write [`Suite::markdown`] to `path` atomically.
    pub fn write_markdown(&self, path: &Path) -> Result<(), crate::Error> {
        crate::io::write_bytes(path, self.markdown().as_bytes())
    }
}
