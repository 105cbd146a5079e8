//! Per-ray bounding shells as in Sherstyuk (1999): every ray is tested against every
//! shell ([`super::ray_shell::interval`], one test per ray per shell), and the primitives
//! of the shells it meets get that shell's interval; then the same root solver as the
//! subdivision model runs inside the intervals. The only difference from [`crate::golden`]
//! is how the intervals are found: one ray at a time instead of tiles culled in groups.

use super::{Work, ray_shell, shade_hit};
use crate::arith::V3;
use crate::camera::Camera;
use crate::frame::{Frame, Pixel};
use crate::pipeline;
use crate::scene::Scene;
use crate::shell::Shell;
use crate::units::field_bound::Bound;
use crate::units::root_solver::{RayR, RootSolver, RootWork, Scratch, Span};
use rayon::prelude::*;

/// Render `scene` at its image size with its `shells` (from
/// [`crate::scene::shells`]); rows in parallel, the same result for any thread count;
/// `progress` is told how many rows are done.
pub fn render(
    scene: &Scene,
    shells: &[Shell],
    opts: &pipeline::RootOptions,
    progress: crate::progress::Progress<'_>,
) -> (Frame, Work) {
    let (w, h) = (scene.image.width, scene.image.height);
    let mut frame = Frame::new(w, h, scene.image.background);
    let cam = Camera::new(&scene.camera, w, h);
    let bounds: Vec<Bound> = scene.primitives.iter().map(Bound::new).collect();
    let solver = RootSolver {
        prims: &scene.primitives,
        bounds: &bounds,
        threshold: scene.threshold,
        opts,
    };
    let rows = crate::progress::Counter::new(progress, h as u64);
    let work = frame
        .pixels
        .par_chunks_mut(w.max(1) as usize)
        .enumerate()
        .map(|(j, row)| {
            let mut work = Work::default();
            let mut spans: Vec<Span<f64>> = Vec::new();
            let mut scratch = Scratch::new();
            for (i, px) in row.iter_mut().enumerate() {
                let ray = cam.ray(i as u32, j as u32);
                spans.clear();
                for s in shells {
                    work.shell_tests += 1;
                    let hull =
                        ray_shell::interval(&s.form, ray.origin, ray.dir, ray.t_near, ray.t_far);
                    let Some((ta, tb)) = hull.filter(|(a, b)| b > a) else {
                        continue;
                    };
                    spans.extend(s.primitives.iter().map(|&p| Span {
                        prim: p as u32,
                        ta,
                        tb,
                    }));
                }
                let rr = RayR {
                    origin: V3::from(ray.origin),
                    dir: V3::from(ray.dir),
                };
                let mut rw = RootWork::default();
                let hit = solver.solve(&rr, &spans, &mut scratch, &mut rw);
                work.field_evals += rw.field_evals;
                *px = match hit {
                    Some(t) => {
                        work.pixels_hit += 1;
                        let active = spans.iter().filter(|s| s.ta <= t && t <= s.tb);
                        shade_hit(scene, &ray, t, active.map(|s| s.prim as usize))
                    }
                    None => Pixel::miss(scene.image.background),
                };
                px.cost.field_evals = u32::try_from(rw.field_evals).unwrap_or(u32::MAX);
            }
            rows.tick();
            work
        })
        .reduce(Work::default, Work::sum);
    (frame, work)
}
