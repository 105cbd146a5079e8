//! The brute-force reference renderer, the judge of the golden model: per pixel ray, the
//! exact field of *all* primitives (no shells, no NDC, no polynomials), marched from the
//! near plane to the far plane and the first crossing of `f = T` refined by bisection.
//!
//! # The sampling rule
//!
//! Every step is either *certified* or *dense*:
//!
//! - **Certified.** Take a sample `m`, a point `p` with `|p − m| ≤ ρ`, and a skeleton
//!   point `r` at distance `a = |m − r|`; then `|p − r| ≥ (a − ρ)₊`, and the Cauchy kernel
//!   `h(r) = (1 + s²r²)⁻²` grows from `m` to `p` at most by
//!   `G(x, δ) = ((1 + x²) / (1 + (x − δ)₊²))²` with `x = s a`, `δ = s ρ`. `G` rises in `x`
//!   to its peak `x*⁴` at `x* = (δ + √(δ² + 4)) / 2` (where `x*(x* − δ) = 1`) and falls
//!   after, so if every skeleton point is at least `d` away, the growth is at most
//!   `x*⁴` when `s d ≤ x*` and `G(s d, δ)` otherwise. Integrating over the skeleton (point,
//!   segment, arc, triangle, plane: all carry a nonnegative measure) bounds the
//!   primitive: `f_i(p) ≤ growth_i(ρ) · f_i(m)` for `w_i > 0`, whatever its closed form.
//!   The distance bound `d` comes from plain geometry: a ball holding the skeleton (the
//!   point itself; a segment's midpoint and half-length; a triangle's centroid and
//!   farthest vertex; an arc's centre and radius or its midpoint and half-chord) or a
//!   plane's exact distance. The march gives every primitive the same growth budget
//!   `K = T (1 − CERTIFY_MARGIN) / Σ f_i⁺(m)` and jumps the smallest `ρ_i` with
//!   `growth_i(ρ_i) = K` (closed form): then `f < T` on the whole jump, and no crossing can
//!   be missed there. The margin [`CERTIFY_MARGIN`] absorbs rounding in the closed forms.
//!   Far from every primitive the jumps grow like the distance, as in sphere tracing.
//! - **Dense.** Where the certified jump is shorter than `h_min` (the field is within a few
//!   per cent of `T`: near the surface and along grazing rays) the march takes a plain step
//!   `h_min = max(L / density, (t_far − t_near) / max_samples)` with the feature length
//!   `L = min_i R_i · min(1, B_i)` (the smallest isolated radius, or kernel width `B·R` for
//!   stiff primitives).
//!
//! Residual risk: only dense steps can miss anything, and only a piece of solid whose chord
//! along the ray is shorter than `h_min` and that sits where the certificate failed — a
//! ray grazing a sphere of radius `R` misses it when it passes within about
//! `h_min² / (8R)` (`R / 32768` at the default density for an isolated point) of tangency,
//! and a neck or blob thinner than `h_min` can be stepped over. Inside a dense bracket the
//! bisection finds *a* crossing, the first one unless two lie within `h_min`. Reports count
//! dense steps (`extra.dense_steps`) so a run shows how much of it relied on density.
//!
//! # The hit
//!
//! If `f(t_near) ≥ T` the near plane clips the solid and the hit is `t_near` exactly.
//! Otherwise the first sample with `f ≥ T` brackets a crossing with the sample before it,
//! and bisection narrows the bracket to [`BISECTION_TOL`] × `(far − near)`; the hit is the
//! bracket's midpoint. Normal `−∇f / |∇f|` (outward; `−dir` where the gradient vanishes),
//! weights the primitives' fields there, shading by [`crate::frame::shade`].

use crate::arith::V3;
use crate::camera::{Camera, Ray};
use crate::field::Skeleton;
use crate::frame::{Frame, Pixel, PixelCost, RenderStats, shade};
use crate::scene::Scene;
use glam::DVec3;
use rayon::prelude::*;

/// Bisection stops when the bracket is this fraction of the depth range `far − near`.
pub const BISECTION_TOL: f64 = 1e-10;

/// A certified jump keeps the bound below `T · (1 − CERTIFY_MARGIN)`, so that rounding in
/// the closed forms cannot turn a certificate false.
pub const CERTIFY_MARGIN: f64 = 1e-6;

/// The sampling knobs of the reference (see the module docs for the rule).
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// Dense steps per feature length `L`: `h_min = L / density`.
    pub density: u32,
    /// At most this many dense steps fit between near and far: it bounds the work per ray
    /// (and then `h_min` exceeds `L / density`).
    pub max_samples: u32,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            density: 64,
            max_samples: 1 << 20,
        }
    }
}

/// Work done along one ray.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RayCounters {
    /// Points of the march where the field was summed (including `t_near`).
    pub samples: u64,
    /// March steps of length `h_min` taken because no certificate reached that far.
    pub dense_steps: u64,
    /// Bisection halvings.
    pub bisections: u64,
    /// Primitive field evaluations (one primitive at one point).
    pub field_evals: u64,
}

impl std::ops::AddAssign for RayCounters {
    fn add_assign(&mut self, o: Self) {
        self.samples += o.samples;
        self.dense_steps += o.dense_steps;
        self.bisections += o.bisections;
        self.field_evals += o.field_evals;
    }
}

/// What one ray found.
#[derive(Clone, Debug, PartialEq)]
pub struct RayTrace {
    /// Hit distance along the unit direction; `+inf` on a miss.
    pub t: f64,
    /// Unit outward normal at the hit (zero on a miss).
    pub normal: DVec3,
    /// Every primitive's field at the hit, `(index, f_i)` (empty on a miss).
    pub weights: Vec<(usize, f64)>,
    /// The work the march along this ray took.
    pub counters: RayCounters,
}

/// The smallest surface feature the dense steps resolve: `min_i R_i · min(1, B_i)`
/// (`+inf` for a scene without primitives).
pub fn feature_length(scene: &Scene) -> f64 {
    scene
        .primitives
        .iter()
        .map(|p| p.material.radius * p.material.roundness.min(1.0))
        .fold(f64::INFINITY, f64::min)
}

/// Where a skeleton lies, for a lower bound of the distance from a point to it.
#[derive(Clone, Copy, Debug)]
enum Extent {
    /// The skeleton lies in this ball.
    Ball { center: DVec3, radius: f64 },
    /// The skeleton is this plane.
    Plane { point: DVec3, normal: DVec3 },
}

impl Extent {
    fn of(skeleton: &Skeleton) -> Self {
        match *skeleton {
            Skeleton::Point { center } => Extent::Ball {
                center,
                radius: 0.0,
            },
            Skeleton::Segment { a, b } => Extent::Ball {
                center: 0.5 * (a + b),
                radius: 0.5 * (b - a).length(),
            },
            Skeleton::Arc {
                center,
                normal,
                start,
                angle,
            } => {
                // Every arc point is `r` from the centre, and at most `2 r sin(θ/4)` from the
                // arc's midpoint (half the angle away at most); the smaller ball serves.
                let r = start.length();
                let chord = 2.0 * r * (0.25 * angle).sin();
                if chord < r {
                    let h = 0.5 * angle;
                    let mid = center + start * h.cos() + normal.cross(start) * h.sin();
                    Extent::Ball {
                        center: mid,
                        radius: chord * (1.0 + 1e-12),
                    }
                } else {
                    Extent::Ball { center, radius: r }
                }
            }
            Skeleton::Triangle { vertices } => {
                let c = (vertices[0] + vertices[1] + vertices[2]) / 3.0;
                let radius = vertices
                    .iter()
                    .map(|v| (*v - c).length())
                    .fold(0.0, f64::max);
                Extent::Ball {
                    center: c,
                    radius: radius * (1.0 + 1e-12),
                }
            }
            Skeleton::Plane { point, normal } => Extent::Plane { point, normal },
        }
    }

    /// A lower bound of the distance from `p` to the skeleton.
    #[inline]
    fn distance(&self, p: DVec3) -> f64 {
        match *self {
            Extent::Ball { center, radius } => ((p - center).length() - radius).max(0.0),
            Extent::Plane { point, normal } => (p - point).dot(normal).abs(),
        }
    }
}

/// Per-scene constants of the march.
struct Tracer<'a> {
    scene: &'a Scene,
    opts: &'a Options,
    /// `s_i`, and whether `w_i > 0` (the others only lower the field).
    s: Vec<f64>,
    positive: Vec<bool>,
    extent: Vec<Extent>,
    feature: f64,
    tol: f64,
}

/// Per-ray scratch: each primitive's field at the last sample and `s_i ·` its distance
/// bound there.
struct Scratch {
    vals: Vec<f64>,
    xd: Vec<f64>,
}

impl Scratch {
    fn new(n: usize) -> Self {
        Self {
            vals: vec![0.0; n],
            xd: vec![0.0; n],
        }
    }
}

impl<'a> Tracer<'a> {
    fn new(scene: &'a Scene, opts: &'a Options) -> Self {
        let prims = &scene.primitives;
        Self {
            scene,
            opts,
            s: prims.iter().map(|p| p.s).collect(),
            positive: prims.iter().map(|p| p.w > 0.0).collect(),
            extent: prims.iter().map(|p| Extent::of(&p.skeleton)).collect(),
            feature: feature_length(scene),
            tol: BISECTION_TOL * (scene.camera.far - scene.camera.near),
        }
    }

    /// Sum the field at `p`.
    fn eval(&self, p: DVec3, vals: &mut [f64], c: &mut RayCounters) -> f64 {
        let q = V3::from(p);
        let mut sum = 0.0;
        for (v, prim) in vals.iter_mut().zip(&self.scene.primitives) {
            *v = prim.field(q);
            sum += *v;
        }
        c.field_evals += vals.len() as u64;
        c.samples += 1;
        sum
    }

    /// Sum the field at a march sample, keeping what [`Self::certified_jump`] needs.
    fn eval_sample(&self, p: DVec3, sc: &mut Scratch, c: &mut RayCounters) -> f64 {
        for ((x, e), s) in sc.xd.iter_mut().zip(&self.extent).zip(&self.s) {
            *x = s * e.distance(p);
        }
        self.eval(p, &mut sc.vals, c)
    }

    /// A jump `ρ` over which the field provably stays below `T (1 − margin)`.
    ///
    /// With `x = s a` (a skeleton point at distance `a ≥ d` from the sample) and
    /// `δ = s ρ`, the kernel grows at most by `((1 + x²) / (1 + (x − δ)₊²))²`, which rises
    /// to its peak `x*⁴` at `x* = (δ + √(δ² + 4)) / 2` and falls after; so a primitive
    /// grows at most by `x*⁴` if `s d ≤ x*`, else by the value at `x = s d`. Each primitive
    /// is given the same growth budget `K = limit / Σ f_i⁺`, and the jump is the smallest
    /// `ρ_i` that keeps primitive `i` within `K`.
    fn certified_jump(&self, sc: &Scratch) -> f64 {
        let limit = self.scene.threshold * (1.0 - CERTIFY_MARGIN);
        let mut sum = 0.0;
        for (v, pos) in sc.vals.iter().zip(&self.positive) {
            if *pos && *v > 0.0 {
                sum += *v;
            }
        }
        if sum >= limit {
            return 0.0;
        }
        let q = (limit / sum.max(f64::MIN_POSITIVE)).sqrt().sqrt();
        let (q2, base) = (q * q, q - 1.0 / q);
        let mut rho = f64::INFINITY;
        for (((v, pos), s), xd) in sc.vals.iter().zip(&self.positive).zip(&self.s).zip(&sc.xd) {
            if *pos && *v > 0.0 {
                let delta = if q >= *xd {
                    base
                } else {
                    xd - ((1.0 + xd * xd) / q2 - 1.0).max(0.0).sqrt()
                };
                rho = rho.min(delta / s);
            }
        }
        rho.max(0.0)
    }

    /// March `ray` and refine its first crossing.
    fn trace(&self, ray: &Ray, sc: &mut Scratch) -> RayTrace {
        let mut c = RayCounters::default();
        let t_thr = self.scene.threshold;
        let span = ray.t_far - ray.t_near;
        let h_min = (self.feature / self.opts.density.max(1) as f64)
            .max(span / self.opts.max_samples.max(1) as f64);
        let mut a = ray.t_near;
        let t_hit = if self.eval_sample(ray.at(a), sc, &mut c) >= t_thr {
            Some(a)
        } else {
            let mut hit = None;
            while a < ray.t_far {
                let jump = self.certified_jump(sc);
                let step = if jump >= h_min {
                    jump
                } else {
                    c.dense_steps += 1;
                    h_min
                };
                let b = (a + step).min(ray.t_far);
                if self.eval_sample(ray.at(b), sc, &mut c) >= t_thr {
                    hit = Some(self.bisect(ray, a, b, &mut sc.vals, &mut c));
                    break;
                }
                a = b;
            }
            hit
        };
        match t_hit {
            None => RayTrace {
                t: f64::INFINITY,
                normal: DVec3::ZERO,
                weights: Vec::new(),
                counters: c,
            },
            Some(t) => {
                let p = ray.at(t);
                let mut grad = DVec3::ZERO;
                let mut weights = Vec::with_capacity(self.scene.primitives.len());
                for (i, prim) in self.scene.primitives.iter().enumerate() {
                    let (f, g) = prim.field_grad(p);
                    grad += g;
                    weights.push((i, f));
                }
                c.field_evals += weights.len() as u64;
                let len = grad.length();
                let normal = if len > 0.0 && len.is_finite() {
                    -grad / len
                } else {
                    -ray.dir
                };
                RayTrace {
                    t,
                    normal,
                    weights,
                    counters: c,
                }
            }
        }
    }

    /// Narrow `[a, b]` with `f(a) < T ≤ f(b)` to the tolerance; the midpoint.
    fn bisect(
        &self,
        ray: &Ray,
        mut a: f64,
        mut b: f64,
        vals: &mut [f64],
        c: &mut RayCounters,
    ) -> f64 {
        while b - a > self.tol {
            let m = 0.5 * (a + b);
            if m <= a || m >= b {
                break;
            }
            c.bisections += 1;
            if self.eval(ray.at(m), vals, c) >= self.scene.threshold {
                b = m;
            } else {
                a = m;
            }
        }
        0.5 * (a + b)
    }
}

/// Trace one ray of `scene` (tools and tests probe single pixels with it).
pub fn trace(scene: &Scene, ray: &Ray, opts: &Options) -> RayTrace {
    let tracer = Tracer::new(scene, opts);
    tracer.trace(ray, &mut Scratch::new(scene.primitives.len()))
}

/// Render `scene` at its image size with the default [`Options`].
pub fn render(scene: &Scene) -> (Frame, RenderStats) {
    render_with(scene, &Options::default())
}

/// Render `scene` at its image size; rows in parallel, the result independent of the
/// thread count.
pub fn render_with(scene: &Scene, opts: &Options) -> (Frame, RenderStats) {
    render_progress(scene, opts, crate::progress::Progress::NONE)
}

/// [`render_with`], telling `progress` how many rows are done.
pub fn render_progress(
    scene: &Scene,
    opts: &Options,
    progress: crate::progress::Progress<'_>,
) -> (Frame, RenderStats) {
    let start = std::time::Instant::now();
    let (w, h) = (scene.image.width, scene.image.height);
    let mut frame = Frame::new(w, h, scene.image.background);
    let mut total = RayCounters::default();
    let mut hits = 0u64;
    if w > 0 && h > 0 {
        let cam = Camera::new(&scene.camera, w, h);
        let tracer = Tracer::new(scene, opts);
        let rows = crate::progress::Counter::new(progress, h as u64);
        (total, hits) = frame
            .pixels
            .par_chunks_mut(w as usize)
            .enumerate()
            .map(|(j, row)| {
                let mut sc = Scratch::new(scene.primitives.len());
                let mut sum = RayCounters::default();
                let mut hits = 0u64;
                for (i, px) in row.iter_mut().enumerate() {
                    let tr = tracer.trace(&cam.ray(i as u32, j as u32), &mut sc);
                    sum += tr.counters;
                    let cost = PixelCost {
                        tiles: 0,
                        tests: 0,
                        field_evals: u32::try_from(tr.counters.field_evals).unwrap_or(u32::MAX),
                    };
                    if tr.t.is_finite() {
                        hits += 1;
                        *px = Pixel {
                            t: tr.t,
                            normal: tr.normal,
                            rgb: shade(scene, tr.normal, &tr.weights),
                            cost,
                        };
                    } else {
                        px.cost = cost;
                    }
                }
                rows.tick();
                (sum, hits)
            })
            .reduce(
                || (RayCounters::default(), 0),
                |(mut a, ha), (b, hb)| {
                    a += b;
                    (a, ha + hb)
                },
            );
    }
    let mut stats = RenderStats {
        model: "reference".into(),
        field_evals: total.field_evals,
        pixels_hit: hits,
        wall_ms: start.elapsed().as_secs_f64() * 1e3,
        ..Default::default()
    };
    stats.extra.insert("samples".into(), total.samples);
    stats.extra.insert("dense_steps".into(), total.dense_steps);
    stats.extra.insert("bisections".into(), total.bisections);
    (frame, stats)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::{Material, Primitive};
    use crate::scene::{CameraSpec, ImageSpec, Light, Projection};

    /// `G` at its worst over skeleton points at scaled distance `≥ xd`, for `δ = s ρ`.
    fn growth(delta: f64, xd: f64) -> f64 {
        let xs = 0.5 * (delta + (delta * delta + 4.0).sqrt());
        if xd <= xs {
            xs.powi(4)
        } else {
            ((1.0 + xd * xd) / (1.0 + (xd - delta).powi(2))).powi(2)
        }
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
        fn vec(&mut self, half: f64) -> DVec3 {
            DVec3::new(self.next(), self.next(), self.next()) * (2.0 * half) - DVec3::splat(half)
        }
        fn unit(&mut self) -> DVec3 {
            loop {
                let v = self.vec(1.0);
                if v.length_squared() > 1e-6 && v.length_squared() <= 1.0 {
                    return v.normalize();
                }
            }
        }
    }

    fn prim(skeleton: Skeleton, radius: f64, roundness: f64) -> Primitive {
        let m = Material {
            radius,
            roundness,
            color: [0.5, 0.6, 0.7],
        };
        Primitive::new(skeleton.kind(), skeleton, m, 0.5).expect("valid primitive")
    }

    /// One primitive of every kind, stiff and soft.
    fn zoo() -> Vec<Primitive> {
        let z = DVec3::Z;
        vec![
            prim(
                Skeleton::Point {
                    center: DVec3::new(0.3, -0.2, 0.1),
                },
                0.4,
                1.0,
            ),
            prim(
                Skeleton::Point {
                    center: DVec3::new(-1.0, 0.5, 0.4),
                },
                0.2,
                0.3,
            ),
            prim(
                Skeleton::Segment {
                    a: DVec3::new(-1.0, 0.0, 0.0),
                    b: DVec3::new(1.0, 0.5, 0.2),
                },
                0.3,
                2.0,
            ),
            prim(
                Skeleton::Arc {
                    center: DVec3::ZERO,
                    normal: z,
                    start: DVec3::new(1.0, 0.0, 0.0),
                    angle: 1.0,
                },
                0.2,
                0.7,
            ),
            prim(
                Skeleton::Arc {
                    center: DVec3::new(0.0, 1.0, 0.0),
                    normal: DVec3::Y,
                    start: DVec3::new(0.0, 0.0, 0.8),
                    angle: 5.5,
                },
                0.25,
                1.5,
            ),
            prim(
                Skeleton::Triangle {
                    vertices: [
                        DVec3::new(-1.0, -1.0, 0.5),
                        DVec3::new(1.2, -0.8, 0.3),
                        DVec3::new(0.1, 1.0, -0.4),
                    ],
                },
                0.2,
                1.0,
            ),
            prim(
                Skeleton::Plane {
                    point: DVec3::new(0.0, -2.0, 0.0),
                    normal: DVec3::Y,
                },
                0.3,
                1.0,
            ),
        ]
    }

    fn scene(primitives: Vec<Primitive>) -> Scene {
        Scene {
            name: "zoo".into(),
            source: "zoo.toml".into(),
            threshold: 0.5,
            shell_cutoff: 0.01,
            blend_loss: crate::shell::overlap::BLEND_LOSS,
            camera: CameraSpec {
                projection: Projection::Perspective,
                eye: DVec3::new(0.0, 0.0, -6.0),
                target: DVec3::ZERO,
                up: DVec3::Y,
                fov_y_deg: 40.0,
                half_height: 2.0,
                near: 1.0,
                far: 20.0,
            },
            image: ImageSpec {
                width: 8,
                height: 8,
                background: [0.0; 3],
            },
            light: Light {
                direction: DVec3::new(0.0, 0.0, -1.0),
                ambient: 0.2,
            },
            primitives,
            shells: Vec::new(),
            imports: Vec::new(),
        }
    }

    #[test]
    fn growth_peak_is_where_the_derivative_vanishes() {
        for delta in [0.0, 0.01, 0.3, 1.0, 5.0] {
            let xs = 0.5 * (delta + (delta * delta + 4.0f64).sqrt());
            assert!((xs * (xs - delta) - 1.0).abs() < 1e-12);
            // The peak beats every sampled x.
            for k in 0..2000 {
                let x = k as f64 * 0.005;
                let g = ((1.0 + x * x) / (1.0 + (x - delta).max(0.0).powi(2))).powi(2);
                assert!(g <= growth(delta, 0.0) * (1.0 + 1e-12), "δ={delta} x={x}");
                assert!(g <= growth(delta, x.min(xs)) * (1.0 + 1e-12));
            }
        }
    }

    #[test]
    fn every_kind_grows_at_most_by_the_bound() {
        let mut rng = Lcg(7);
        for p in zoo() {
            let ext = Extent::of(&p.skeleton);
            for _ in 0..400 {
                let m = rng.vec(3.0);
                let rho = 2.0 * rng.next() * rng.next();
                // A random point of the ball, and the point straight towards the skeleton.
                let toward = match ext {
                    Extent::Ball { center, .. } => (center - m).normalize_or_zero(),
                    Extent::Plane { point, normal } => normal * -(m - point).dot(normal).signum(),
                };
                let fm = p.field(V3::from(m));
                let bound = growth(p.s * rho, p.s * ext.distance(m)) * fm;
                for q in [m + rng.unit() * rho * rng.next().sqrt(), m + toward * rho] {
                    let fq = p.field(V3::from(q));
                    assert!(
                        fq <= bound * (1.0 + 1e-9),
                        "{:?} m={m} q={q}: {fq} > {bound}",
                        p.kind()
                    );
                }
            }
        }
    }

    #[test]
    fn extents_hold_their_skeletons() {
        for p in zoo() {
            let ext = Extent::of(&p.skeleton);
            let samples: Vec<DVec3> = match p.skeleton {
                Skeleton::Point { center } => vec![center],
                Skeleton::Segment { a, b } => {
                    (0..=20).map(|k| a.lerp(b, k as f64 / 20.0)).collect()
                }
                Skeleton::Arc {
                    center,
                    normal,
                    start,
                    angle,
                } => (0..=50)
                    .map(|k| {
                        let phi = angle * k as f64 / 50.0;
                        center + start * phi.cos() + normal.cross(start) * phi.sin()
                    })
                    .collect(),
                Skeleton::Triangle {
                    vertices: [a, b, c],
                } => (0..=10)
                    .flat_map(|i| (0..=10 - i).map(move |j| (i, j)))
                    .map(|(i, j)| {
                        let (u, v) = (i as f64 / 10.0, j as f64 / 10.0);
                        a + (b - a) * u + (c - a) * v
                    })
                    .collect(),
                Skeleton::Plane { point, normal } => {
                    let t = normal.any_orthonormal_vector();
                    vec![point, point + t * 5.0, point - normal.cross(t) * 3.0]
                }
            };
            for s in samples {
                assert!(ext.distance(s) < 1e-9, "{:?}: {s} outside", p.kind());
            }
        }
    }

    #[test]
    fn a_certified_jump_keeps_the_whole_ball_below_the_threshold() {
        let sc_scene = scene(zoo());
        let opts = Options::default();
        let tracer = Tracer::new(&sc_scene, &opts);
        let mut sc = Scratch::new(sc_scene.primitives.len());
        let mut c = RayCounters::default();
        let mut rng = Lcg(11);
        let mut tested = 0;
        for _ in 0..3000 {
            let m = rng.vec(3.0);
            if tracer.eval_sample(m, &mut sc, &mut c) >= sc_scene.threshold {
                continue;
            }
            let rho = tracer.certified_jump(&sc);
            if !(rho > 0.0 && rho.is_finite()) {
                continue;
            }
            tested += 1;
            for _ in 0..8 {
                let q = m + rng.unit() * rho * rng.next().cbrt();
                let (f, _) = sc_scene.field_grad(q);
                assert!(f < sc_scene.threshold, "m={m} ρ={rho} q={q}: f={f}");
            }
        }
        assert!(tested > 1000, "only {tested} samples below T");
    }
}
