//! convpipe's golden model side by side with fidget on the same scene.
//!
//! fidget (github.com/mkeeter/fidget) renders an implicit surface `f(x, y, z) < 0` into a
//! heightmap: JIT-compiled `f32` code, interval arithmetic that proves tiles of the voxel
//! column empty or full, then point evaluation of the voxels left. We give it the scene's
//! total field `T − Σ wᵢ Fᵢ(p; sᵢ)` in the camera's NDC cube (so its voxel columns are our
//! pixels' rays and its voxels our depth cells) and compare its depth and coverage with
//! the golden model's, and the two wall times, each from the scene to the image.
//!
//! Every primitive kind (point, segment, arc, triangle, plane) is a closed form in
//! [`fields`]; before rendering, [`check`] compares each with convpipe's own field at
//! sample points and stops if they disagree. Shells (the scenes' `ellipsoid` bases and
//! perturbations) are not fields and fidget gets none: it renders the untruncated sum, or
//! with `--supports` each field truncated to its ε-support as the golden model's shells do.

mod check;
mod fields;

use anyhow::{Context, Result, bail};
use clap::Parser;
use convpipe::camera::Camera;
use convpipe::scene::Scene;
use fidget::context::Tree;
use fidget::jit::JitShape;
use fidget::raster::voxel::{RenderConfig, RenderSize};
use fidget::shape::ShapeVars;
use glam::{DMat4, DVec4};
use std::path::PathBuf;
use std::time::Instant;

/// Command line.
#[derive(Parser)]
struct Args {
    /// A scene.
    scene: PathBuf,
    /// Image width and height (square).
    #[arg(long, default_value_t = 1024)]
    size: u32,
    /// fidget's voxels per pixel column (its depth resolution, uniform in NDC depth).
    #[arg(long, default_value_t = 1024)]
    depth: u32,
    /// Timed runs of each renderer; the best is reported.
    #[arg(long, default_value_t = 3)]
    runs: u32,
    /// Field check: sample points per primitive.
    #[arg(long, default_value_t = 4000)]
    check_samples: usize,
    /// Field check: at most this many primitives of each kind (evenly spread).
    #[arg(long, default_value_t = 16)]
    check_per_kind: usize,
    /// Give fidget the golden model's truncation: each primitive's field only within its
    /// ε-support (ε = shell_cutoff · T), as a mask fidget's tape simplification prunes on.
    #[arg(long)]
    supports: bool,
    /// Run the field check only, no rendering.
    #[arg(long)]
    check_only: bool,
}

fn main() -> std::process::ExitCode {
    match run(Args::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            // One line, the scene named: the user fixes the input and runs again.
            eprintln!("fidget-compare: {e}");
            std::process::ExitCode::from(2)
        }
    }
}

fn run(args: Args) -> Result<()> {
    for (name, v) in [
        ("--size", args.size as usize),
        ("--depth", args.depth as usize),
        ("--runs", args.runs as usize),
        ("--check-samples", args.check_samples),
        ("--check-per-kind", args.check_per_kind),
    ] {
        if v == 0 {
            bail!("{name} must be at least 1");
        }
    }
    let scene = Scene::load(&args.scene)
        .map_err(|e| anyhow::anyhow!("{e}"))?
        .with_size(args.size, args.size);
    field_check(&scene, &args)?;
    if args.check_only {
        return Ok(());
    }
    let cam = Camera::new(&scene.camera, args.size, args.size);
    let field = total_field(&scene, args.supports);
    let model = ndc_cube_to_world(&cam, args.size, args.depth);

    // Interleaved runs (fidget, golden, fidget, …) so that the load of a shared machine
    // falls on both alike; best of `runs`, wall and process CPU time (all threads).
    let (mut fidget_t, mut golden_t) = (Times::none(), Times::none());
    let mut heights = Vec::new();
    let mut frame = None;
    let vars = ShapeVars::new();
    for _ in 0..args.runs {
        // fidget: build (JIT) and render.
        let start = Times::now();
        let shape = JitShape::from(field.clone());
        let bound = shape
            .bind(&vars)
            .map_err(|e| anyhow::anyhow!("fidget: {e}"))?;
        let cfg = RenderConfig {
            image_size: RenderSize::new(args.size, args.size, args.depth),
            world_to_model: model,
        };
        let image = cfg.run(bound);
        fidget_t = fidget_t.best(start.elapsed());
        heights = image.iter().map(|p| p.depth).collect();

        // convpipe golden (its time includes building the shells).
        let start = Times::now();
        let (f, _) = convpipe::golden::render(&scene, &Default::default())
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        golden_t = golden_t.best(start.elapsed());
        frame = Some(f);
    }
    let frame = frame.context("no run")?;

    // Agreement: fidget's surface (between its top filled voxel `k − 1` and `k`) against
    // the golden hit, in scene units; `voxel(k)` is minus the NDC depth there.
    let dz = 2.0 / args.depth as f64;
    let voxel = |k: u32| (k as f64 - 0.5) * dz - 1.0;
    let (mut only_f, mut only_g, mut errs, mut voxel_sizes) = (0usize, 0usize, vec![], vec![]);
    for j in 0..args.size {
        for i in 0..args.size {
            let idx = (j * args.size + i) as usize;
            let k = heights[idx];
            let g = &frame.pixels[idx];
            match (k > 0, g.hit()) {
                (true, false) => only_f += 1,
                (false, true) => only_g += 1,
                (true, true) => {
                    let ray = cam.ray(i, j);
                    // fidget's z grows towards the eye; NDC depth grows away from it.
                    let t_of = |zf: f64| cam.t_at_eye_z(&ray, cam.ndc_to_eye_z(-zf));
                    let t = t_of(voxel(k));
                    errs.push((t - g.t).abs());
                    voxel_sizes.push((t_of(voxel(k) - dz) - t_of(voxel(k))).abs() * 0.5);
                }
                (false, false) => {}
            }
        }
    }
    let p99 = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v.get((v.len() as f64 * 0.99) as usize)
            .copied()
            .unwrap_or(0.0)
    };
    let n = (args.size * args.size) as f64;
    println!(
        "{}: {} primitives, {}² pixels, fidget {} voxels per column{}",
        scene.name,
        scene.primitives.len(),
        args.size,
        args.depth,
        if args.supports {
            ", fidget's fields truncated to their ε-supports (--supports)"
        } else {
            ""
        }
    );
    println!(
        "renderer | wall ms | CPU ms (user + sys, all threads) | pixels hit   (best of {})",
        args.runs
    );
    println!(
        "fidget (JIT, f32, interval-pruned voxels) | {:.1} | {:.0} | {}",
        fidget_t.wall_ms,
        fidget_t.cpu_ms,
        heights.iter().filter(|&&k| k > 0).count()
    );
    println!(
        "convpipe golden (f64, shells + subdivision + root solver) | {:.1} | {:.0} | {}",
        golden_t.wall_ms,
        golden_t.cpu_ms,
        frame.pixels.iter().filter(|p| p.hit()).count()
    );
    println!(
        "golden ÷ fidget: wall {:.2}, CPU {:.2}; coverage: {only_f} pixels only fidget, {only_g} only golden ({:.4} %)",
        golden_t.wall_ms / fidget_t.wall_ms,
        golden_t.cpu_ms / fidget_t.cpu_ms,
        100.0 * (only_f + only_g) as f64 / n
    );
    println!(
        "depth |fidget − golden| p99 {:.3e} scene units (fidget's half voxel there: p99 {:.3e})",
        p99(&mut errs),
        p99(&mut voxel_sizes)
    );
    Ok(())
}

/// Wall and process CPU time, in ms.
#[derive(Clone, Copy)]
struct Times {
    wall_ms: f64,
    cpu_ms: f64,
}

/// A start mark: the instant and the process's CPU time then.
struct Mark(Instant, f64);

impl Times {
    fn none() -> Self {
        Self {
            wall_ms: f64::INFINITY,
            cpu_ms: f64::INFINITY,
        }
    }

    fn now() -> Mark {
        Mark(Instant::now(), cpu_ms())
    }

    fn best(self, t: Times) -> Self {
        Self {
            wall_ms: self.wall_ms.min(t.wall_ms),
            cpu_ms: self.cpu_ms.min(t.cpu_ms),
        }
    }
}

impl Mark {
    fn elapsed(&self) -> Times {
        Times {
            wall_ms: self.0.elapsed().as_secs_f64() * 1e3,
            cpu_ms: cpu_ms() - self.1,
        }
    }
}

/// The process's user + system CPU time so far (all threads), from `/proc/self/stat`
/// (clock ticks of 10 ms; NaN where there is no such file).
fn cpu_ms() -> f64 {
    let Ok(stat) = std::fs::read_to_string("/proc/self/stat") else {
        return f64::NAN;
    };
    // Fields after the parenthesised command name: state is field 3, utime 14, stime 15.
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<f64> = rest
        .split_whitespace()
        .skip(11)
        .take(2)
        .filter_map(|v| v.parse().ok())
        .collect();
    if f.len() == 2 {
        (f[0] + f[1]) * 10.0
    } else {
        f64::NAN
    }
}

/// `T − Σ fᵢ`: negative inside, as fidget expects; with `supports`, each `fᵢ` truncated
/// to its ε-support ([`fields::truncated`]).
fn total_field(scene: &Scene, supports: bool) -> Tree {
    let eps = scene.shell_cutoff * scene.threshold;
    let mut sum = Tree::constant(0.0);
    for p in &scene.primitives {
        if supports {
            if let Some(f) = fields::truncated(p, eps) {
                sum += f;
            }
        } else {
            sum += fields::primitive(p);
        }
    }
    Tree::constant(scene.threshold as f32) - sum
}

/// [`check::primitive`] on up to `check_per_kind` primitives of each kind; prints one line
/// per primitive and fails on the first beyond [`check::MAX_REL`].
fn field_check(scene: &Scene, args: &Args) -> Result<()> {
    let chosen = check::chosen(&scene.primitives, args.check_per_kind);
    println!(
        "field check: fidget tree (f32, JIT point and bulk evaluators) vs convpipe Primitive::field (f64), \
         {} samples each, {} of {} primitives; relative error where f > {:e} of the peak",
        args.check_samples,
        chosen.len(),
        scene.primitives.len(),
        check::FLOOR
    );
    let mut worst: Option<check::Agreement> = None;
    for i in chosen {
        let a = check::primitive(i, &scene.primitives[i], scene.threshold, args.check_samples)?;
        println!(
            "  primitive {:>4} {:<8} | {} samples counted | max rel {:.2e} | max |Δ|/T {:.2e} \
             | interval looseness median {:.2} p90 {:.2}",
            a.index, a.kind, a.counted, a.max_rel, a.max_abs_t, a.looseness[0], a.looseness[1]
        );
        if worst.as_ref().is_none_or(|w| a.max_rel > w.max_rel) {
            worst = Some(a);
        }
    }
    println!(
        "  (interval looseness: fidget's interval width over a box {} kernel width(s) wide \
         ÷ the field's range sampled in it; 1 is tight)",
        check::BOX_WIDTHS
    );
    if let Some(w) = worst {
        println!(
            "  worst: max rel {:.2e} (primitive {}, {})",
            w.max_rel, w.index, w.kind
        );
        // NaN fails too.
        if w.max_rel.is_nan() || w.max_rel > check::MAX_REL {
            bail!(
                "{}: field check failed: primitive {} ({}) is off by {:.2e} relative at [{}, {}, {}] \
                 (limit {:e})",
                scene.source.display(),
                w.index,
                w.kind,
                w.max_rel,
                w.worst.x,
                w.worst.y,
                w.worst.z,
                check::MAX_REL
            );
        }
    }
    Ok(())
}

/// fidget's render cube (after its screen map `(i − W/2) · 2/m`, `m = min(W, H, D)`: y up,
/// z towards the eye, rows offset by one) to world space through the camera's NDC, with the half-pixel
/// shift that puts fidget's sample columns on our pixel centres.
fn ndc_cube_to_world(cam: &Camera, size: u32, depth: u32) -> nalgebra::Matrix4<f32> {
    let world_to_ndc = cam.eye_to_ndc() * cam.world_to_eye();
    // fidget scales all three axes by 2 / min(W, H, D).
    let m = size.min(depth) as f64;
    let (sx, sz, h) = (m / size as f64, m / depth as f64, 1.0 / size as f64);
    let cube_to_ndc = DMat4::from_cols(
        DVec4::new(sx, 0.0, 0.0, 0.0),
        DVec4::new(0.0, sx, 0.0, 0.0),
        DVec4::new(0.0, 0.0, -sz, 0.0),
        DVec4::new(h, h, 0.0, 1.0),
    );
    let m = world_to_ndc.inverse() * cube_to_ndc;
    let c = m.to_cols_array();
    nalgebra::Matrix4::from_column_slice(&c.map(|v| v as f32))
}
