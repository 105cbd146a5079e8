//! The brute force of the paper's comparison: per pixel ray, fixed steps through the full
//! field of every primitive, no shells and no certificates.
//!
//! Step rule: `h = max(L / steps_per_feature, (t_far − t_near) / max_steps)` with the
//! reference's feature length `L = min_i R_i · min(1, B_i)`
//! ([`crate::reference::feature_length`]); by default `L / 4`. The field is summed at
//! `t_near` and then every `h`; the first sample at or above `T` brackets a crossing with
//! the sample before it, and bisection narrows the bracket to
//! [`crate::reference::BISECTION_TOL`] of the depth range. A hit at `t_near` means the
//! near plane clips the solid. Anything thinner than `h` along the ray can be stepped over:
//! that is the price of a fixed step, and the coverage column shows it.

use super::{Work, shade_hit};
use crate::arith::V3;
use crate::camera::{Camera, Ray};
use crate::frame::{Frame, Pixel};
use crate::reference::{BISECTION_TOL, feature_length};
use crate::scene::Scene;
use rayon::prelude::*;

/// The march's step rule.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// Steps per feature length `L`.
    pub steps_per_feature: u32,
    /// At most this many steps between near and far (bounds the work per ray; then the
    /// step exceeds `L / steps_per_feature`).
    pub max_steps: u32,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            steps_per_feature: 4,
            max_steps: 1 << 16,
        }
    }
}

/// The step `h` the march takes along `ray`.
pub fn step(scene: &Scene, ray: &Ray, opts: &Options) -> f64 {
    (feature_length(scene) / opts.steps_per_feature.max(1) as f64)
        .max((ray.t_far - ray.t_near) / opts.max_steps.max(1) as f64)
}

/// An upper bound of the field evaluations [`render`] spends: every ray's steps from near
/// to far (rays stop at their hit, so the real count is lower) and a full bisection, each
/// over every primitive.
pub fn max_evals(scene: &Scene, opts: &Options) -> u64 {
    let (w, h) = (scene.image.width, scene.image.height);
    let cam = Camera::new(&scene.camera, w, h);
    // The steps of the rays through the corners and the centre: the most of them.
    let steps = [
        (0, 0),
        (w - 1, 0),
        (0, h - 1),
        (w - 1, h - 1),
        (w / 2, h / 2),
    ]
    .into_iter()
    .map(|(i, j)| {
        let ray = cam.ray(i, j);
        ((ray.t_far - ray.t_near) / step(scene, &ray, opts)).ceil() as u64 + 1
    })
    .max()
    .unwrap_or(0);
    // A bracket of at most the depth range halves to BISECTION_TOL of it.
    let bisection = (1.0 / BISECTION_TOL).log2().ceil() as u64 + 1;
    let steps = steps + bisection;
    steps
        .saturating_mul(w as u64 * h as u64)
        .saturating_mul(scene.primitives.len() as u64)
}

/// The total field at `p`; counts one evaluation per primitive.
fn total(scene: &Scene, p: glam::DVec3, evals: &mut u64) -> f64 {
    let q = V3::from(p);
    *evals += scene.primitives.len() as u64;
    scene.primitives.iter().map(|prim| prim.field(q)).sum()
}

/// The first crossing of `T` along `ray`, or `None`.
pub fn trace(scene: &Scene, ray: &Ray, opts: &Options, evals: &mut u64) -> Option<f64> {
    if scene.primitives.is_empty() {
        return None;
    }
    let thr = scene.threshold;
    if total(scene, ray.at(ray.t_near), evals) >= thr {
        return Some(ray.t_near);
    }
    let h = step(scene, ray, opts);
    let tol = BISECTION_TOL * (scene.camera.far - scene.camera.near);
    let mut a = ray.t_near;
    while a < ray.t_far {
        let mut b = (a + h).min(ray.t_far);
        if total(scene, ray.at(b), evals) >= thr {
            while b - a > tol {
                let m = 0.5 * (a + b);
                if m <= a || m >= b {
                    break;
                }
                if total(scene, ray.at(m), evals) >= thr {
                    b = m;
                } else {
                    a = m;
                }
            }
            return Some(0.5 * (a + b));
        }
        a = b;
    }
    None
}

/// Render `scene` at its image size, telling `progress` how many rows are done; rows in
/// parallel, the same result for any thread count. `shell_tests` stays 0: the march has no shells.
pub fn render(
    scene: &Scene,
    opts: &Options,
    progress: crate::progress::Progress<'_>,
) -> (Frame, Work) {
    let (w, h) = (scene.image.width, scene.image.height);
    let mut frame = Frame::new(w, h, scene.image.background);
    let cam = Camera::new(&scene.camera, w, h);
    let all: Vec<usize> = (0..scene.primitives.len()).collect();
    let rows = crate::progress::Counter::new(progress, h as u64);
    let work = frame
        .pixels
        .par_chunks_mut(w.max(1) as usize)
        .enumerate()
        .map(|(j, row)| {
            let mut work = Work::default();
            for (i, px) in row.iter_mut().enumerate() {
                let ray = cam.ray(i as u32, j as u32);
                let mut evals = 0;
                let hit = trace(scene, &ray, opts, &mut evals);
                work.field_evals += evals;
                if let Some(t) = hit {
                    work.pixels_hit += 1;
                    *px = shade_hit(scene, &ray, t, all.iter().copied());
                } else {
                    *px = Pixel::miss(scene.image.background);
                }
                px.cost.field_evals = u32::try_from(evals).unwrap_or(u32::MAX);
            }
            rows.tick();
            work
        })
        .reduce(Work::default, Work::sum);
    (frame, work)
}
