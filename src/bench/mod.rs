//! The paper's claim measured (docs/algorithm.md §4): one scene drawn three ways — `march`
//! (fixed steps through every primitive's field, no shells), `rays-bv` (per-ray bounding
//! shells, Sherstyuk 1999) and `subdivision` (this algorithm, [`crate::golden`]) — each
//! judged against [`crate::reference`], with the work each one did.
//!
//! Counting, the same for all three: `shell_tests` is one per shell per ray (`rays-bv`)
//! or per tile or depth cell (`subdivision`: envelope tests plus the integer screen-extent
//! rejections, which decide a shell for a tile as well); `field_evals` is one primitive's
//! field at one point, spent finding the hit. The normal at the hit is not counted in any
//! method. Automatic shells are built once before the clock starts (their construction is
//! shared by `rays-bv` and `subdivision` and reported apart as `shells_ms`).

pub mod march;
pub mod ray_shell;
pub mod rays_bv;

use crate::camera::Ray;
use crate::frame::{Frame, Pixel, shade};
use crate::scene::Scene;
use crate::{golden, pipeline, reference};
use glam::DVec3;
use std::fmt::Write as _;
use std::time::Instant;

/// The three ways to draw a scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Fixed-step marching of the full field, no shells.
    March,
    /// Every ray against every shell, then the root solver inside the intervals.
    RaysBv,
    /// Recursive subdivision of object space (the golden model).
    Subdivision,
}

impl Method {
    /// All three, in the order of the table.
    pub const ALL: [Method; 3] = [Method::March, Method::RaysBv, Method::Subdivision];

    /// The name in tables, JSON and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Method::March => "march",
            Method::RaysBv => "rays-bv",
            Method::Subdivision => "subdivision",
        }
    }
}

impl std::fmt::Display for Method {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| format!("unknown method `{s}` (march, rays-bv, subdivision)"))
    }
}

/// Work one method did on one frame; sums over rows in any order (deterministic).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Work {
    /// Shell tests: one per shell per ray (`rays-bv`), or per tile or depth cell
    /// (`subdivision`: envelope tests plus screen-extent rejections); see the module doc.
    pub shell_tests: u64,
    /// Of `shell_tests`, those of the per-pixel depth search (`subdivision` only).
    pub depth_tests: u64,
    /// One primitive's field at one point, spent finding the hit (normals not counted).
    pub field_evals: u64,
    /// Pixels whose ray found the surface.
    pub pixels_hit: u64,
}

impl Work {
    /// The sum of two counts.
    pub fn sum(a: Work, b: Work) -> Work {
        Work {
            shell_tests: a.shell_tests + b.shell_tests,
            depth_tests: a.depth_tests + b.depth_tests,
            field_evals: a.field_evals + b.field_evals,
            pixels_hit: a.pixels_hit + b.pixels_hit,
        }
    }
}

/// A hit pixel at `t` along `ray`: normal from the gradient of the `active` primitives,
/// shaded as every model shades ([`crate::frame::shade`]).
pub(crate) fn shade_hit(
    scene: &Scene,
    ray: &Ray,
    t: f64,
    active: impl Iterator<Item = usize>,
) -> Pixel {
    let p = ray.at(t);
    let mut grad = DVec3::ZERO;
    let mut weights = Vec::new();
    for k in active {
        let (f, g) = scene.primitives[k].field_grad(p);
        grad += g;
        weights.push((k, f));
    }
    let len = grad.length();
    let normal = if len > 0.0 && len.is_finite() {
        -grad / len
    } else {
        -ray.dir
    };
    Pixel {
        t,
        normal,
        rgb: shade(scene, normal, &weights),
        cost: Default::default(),
    }
}

/// Parameters of the three methods and of the judge.
#[derive(Clone, Debug, Default)]
pub struct Options {
    /// The fixed-step march's step size and step budget.
    pub march: march::Options,
    /// Subdivision's options; `rays-bv` shares its root solver options.
    pub golden: pipeline::Options,
    /// The judge's sampling density and budget.
    pub reference: reference::Options,
}

/// One row of the table (and of the JSON `methods` list).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct MethodResult {
    /// Which method this row measures.
    pub method: Method,
    /// [`Work::shell_tests`] of the method's frame.
    pub shell_tests: u64,
    /// Of `shell_tests`, those of the per-pixel depth search (`subdivision` only): the
    /// rest are tests of whole tiles.
    pub depth_tests: u64,
    /// [`Work::field_evals`] of the method's frame.
    pub field_evals: u64,
    /// Host wall time of the render, milliseconds (shells built beforehand, not included).
    pub wall_ms: f64,
    /// Against the reference: the fraction of all pixels exactly one of the two hit.
    pub coverage_mismatch_frac: f64,
    /// Against the reference, over the pixels both hit: the 99th percentile of
    /// `|t − t_ref|`, scene units.
    pub depth_p99_abs: f64,
    /// Pixels whose ray found the surface.
    pub pixels_hit: u64,
}

/// The whole comparison on one scene.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Report {
    /// The scene's name.
    pub scene: String,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Primitives in the scene.
    pub primitives: usize,
    /// Shells of the scene ([`Scene::shells`]): the explicit ones, then one automatic shell
    /// per other primitive with a non-empty support.
    pub shells: usize,
    /// Building the automatic shells (once, before the methods run).
    pub shells_ms: f64,
    /// The reference render (the judge).
    pub reference_ms: f64,
    /// One row per method, in the order asked for.
    pub methods: Vec<MethodResult>,
}

/// Draw `scene` with one method; the frame and the work.
pub fn render(
    scene: &Scene,
    method: Method,
    opts: &Options,
) -> Result<(Frame, Work), crate::Error> {
    match method {
        Method::March => Ok(march::render(scene, &opts.march)),
        Method::RaysBv => {
            let shells = scene.shells();
            Ok(rays_bv::render(scene, &shells, &opts.golden.root))
        }
        Method::Subdivision => {
            let (frame, stats) = golden::render(scene, &opts.golden)?;
            let extent = stats.extra.get("extent_culls").copied().unwrap_or(0);
            Ok((
                frame,
                Work {
                    shell_tests: stats.envelope_tests + extent,
                    depth_tests: stats.extra.get("depth_tests").copied().unwrap_or(0),
                    field_evals: stats.field_evals,
                    pixels_hit: stats.pixels_hit,
                },
            ))
        }
    }
}

/// A step of [`run_with`], announced before it starts: a long comparison (the march on a
/// big scene runs for minutes) tells its user what it is doing and how much is left.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Stage {
    /// Building the automatic shells.
    Shells,
    /// The reference render (the judge).
    Reference,
    /// One method; for the march, at most this many field evaluations
    /// ([`march::max_evals`]).
    Method(Method, Option<u64>),
}

impl std::fmt::Display for Stage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Stage::Shells => f.write_str("building shells"),
            Stage::Reference => f.write_str("reference render"),
            Stage::Method(m, None) => write!(f, "{m}"),
            Stage::Method(m, Some(n)) => {
                write!(f, "{m} (at most {n:.2e} field evaluations)", n = *n as f64)
            }
        }
    }
}

/// Render `scene` with the reference and with each of `methods`, and compare.
pub fn run(scene: &Scene, methods: &[Method], opts: &Options) -> Result<Report, crate::Error> {
    run_with(scene, methods, opts, |_| {})
}

/// [`run`], calling `stage` as each step starts.
pub fn run_with(
    scene: &Scene,
    methods: &[Method],
    opts: &Options,
    mut stage: impl FnMut(Stage),
) -> Result<Report, crate::Error> {
    stage(Stage::Shells);
    let start = Instant::now();
    let shells = scene.shells();
    let shells_ms = ms(start);
    stage(Stage::Reference);
    let start = Instant::now();
    let (judge, _) = reference::render_with(scene, &opts.reference);
    let reference_ms = ms(start);
    let range = scene.camera.far - scene.camera.near;
    let mut rows = Vec::new();
    for &m in methods {
        let bound = (m == Method::March).then(|| march::max_evals(scene, &opts.march));
        stage(Stage::Method(m, bound));
        let start = Instant::now();
        let (frame, work) = render(scene, m, opts)?;
        let wall_ms = ms(start);
        let cmp = crate::report::compare(&frame, &judge, range);
        rows.push(MethodResult {
            method: m,
            shell_tests: work.shell_tests,
            depth_tests: work.depth_tests,
            field_evals: work.field_evals,
            wall_ms,
            coverage_mismatch_frac: cmp.coverage_mismatch_frac,
            depth_p99_abs: cmp.depth_p99_abs,
            pixels_hit: work.pixels_hit,
        });
    }
    Ok(Report {
        scene: scene.name.clone(),
        width: scene.image.width,
        height: scene.image.height,
        primitives: scene.primitives.len(),
        shells: shells.len(),
        shells_ms,
        reference_ms,
        methods: rows,
    })
}

fn ms(start: Instant) -> f64 {
    start.elapsed().as_secs_f64() * 1e3
}

impl Report {
    /// The table the command prints, then the ratios the paper's claim is about.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{} {}×{}: {} primitives, {} shells (built in {:.0} ms), reference {:.0} ms",
            self.scene,
            self.width,
            self.height,
            self.primitives,
            self.shells,
            self.shells_ms,
            self.reference_ms
        );
        let _ = writeln!(
            s,
            "{:<12} {:>14} {:>14} {:>14} {:>10} {:>10} {:>10} {:>10}",
            "method",
            "shell_tests",
            "(depth)",
            "field_evals",
            "wall_ms",
            "cov_mism",
            "depth_p99",
            "hits"
        );
        for r in &self.methods {
            let _ = writeln!(
                s,
                "{:<12} {:>14} {:>14} {:>14} {:>10.1} {:>10.2e} {:>10.2e} {:>10}",
                r.method.name(),
                r.shell_tests,
                r.depth_tests,
                r.field_evals,
                r.wall_ms,
                r.coverage_mismatch_frac,
                r.depth_p99_abs,
                r.pixels_hit
            );
        }
        let get = |m: Method| self.methods.iter().find(|r| r.method == m);
        for (a, b) in [
            (Method::March, Method::RaysBv),
            (Method::RaysBv, Method::Subdivision),
            (Method::March, Method::Subdivision),
        ] {
            if let (Some(x), Some(y)) = (get(a), get(b)) {
                let _ = writeln!(
                    s,
                    "{a} / {b}: field_evals ×{}, wall ×{}",
                    ratio(x.field_evals as f64, y.field_evals as f64),
                    ratio(x.wall_ms, y.wall_ms)
                );
            }
        }
        s
    }
}

/// `x / y` to three decimals, or `-` when undefined.
fn ratio(x: f64, y: f64) -> String {
    if y > 0.0 && x.is_finite() {
        format!("{:.3}", x / y)
    } else {
        "-".into()
    }
}
