//! The float golden model: the five units in `f64`, driven by [`crate::traversal`].
//!
//! With [`exact_roots`] options the same model finds the exact first root of the field it
//! sums (each live primitive on its shell's depth interval), so the error budget
//! (`explore::budget`) can tell the root solver's piecewise cubics from the shells' cut.

use crate::frame::{Frame, RenderStats};
use crate::pipeline::{Datapaths, Options, RootOptions};
use crate::progress::Progress;
use crate::scene::Scene;
use crate::traversal::{Setup, Traversal};

/// Render `scene` at its image size with the golden model.
pub fn render(scene: &Scene, opts: &Options) -> Result<(Frame, RenderStats), crate::Error> {
    render_with(scene, opts, Progress::NONE)
}

/// [`render`], telling `progress` how many of the frame's blocks are done.
pub fn render_with(
    scene: &Scene,
    opts: &Options,
    progress: Progress<'_>,
) -> Result<(Frame, RenderStats), crate::Error> {
    let start = std::time::Instant::now();
    let shells = scene.shells();
    let setup = Setup::new(scene, &shells)?;
    let (frame, mut stats) = render_prepared(scene, &setup, opts, progress);
    stats.wall_ms = start.elapsed().as_secs_f64() * 1e3;
    Ok((frame, stats))
}

/// [`render`] with the scene's shells already projected into the root box (`setup`), so
/// that models rendering one scene build its shells once; `progress` is told the blocks
/// done.
pub fn render_prepared(
    scene: &Scene,
    setup: &Setup,
    opts: &Options,
    progress: Progress<'_>,
) -> (Frame, RenderStats) {
    let start = std::time::Instant::now();
    let t = Traversal::new(
        scene,
        setup,
        opts,
        Datapaths {
            coef: 0.0f64,
            pert: 0.0f64,
            field: 0.0f64,
        },
    )
    .with_progress(progress);
    let (frame, counters) = t.render();
    let ms = start.elapsed().as_secs_f64() * 1e3;
    (frame, counters.to_stats("golden", ms))
}

/// Accepted field error of the exact-root settings, a fraction of `T`: 10⁷ below the
/// default `refine_tol`, and far above `f64`'s rounding of a field sum (about 10⁻¹⁵ T).
pub const EXACT_REFINE_TOL: f64 = 1e-10;

/// The options `opts` with a root solver that finds the exact first root of the same
/// field: every other setting (envelope test, depth search, shells, field clamp,
/// sub-intervals) is kept, so the rays, their live primitives and their depth intervals
/// are the ones `opts` gives, and only the piecewise cubics' error goes away.
///
/// The same adaptive solver runs with its checks tightened until they bind everywhere:
/// each piece's cubic must match the exact field at its midpoint to [`EXACT_REFINE_TOL`]
/// `· T` (or `refine_tol / 1000` when that is smaller), pieces are at most half a kernel
/// width long, every root is checked against the exact field to the same tolerance (and
/// the piece split there when it is off), near-tangent pieces are decided by the exact
/// field, and the depth and budget limits are raised (24 halvings per piece, 40 per root,
/// 2²⁰ splits per ray) so that none of them binds: `extra.refine_budget_hits` of the
/// render says whether one did. A root is then within `tol / |df/dt|` of the exact one,
/// and a crossing can be missed only where the field exceeds `T` by less than `tol`.
/// Measured on fig. 5 and fig. 8 at 128²: tightening the tolerance to 10⁻¹² moves no
/// depth by more than 2·10⁻⁸ scene units (the defaults' own interpolation error is about
/// 3·10⁻⁴), and on fig. 5, whose one free-form shell cuts nothing, the exact-root model
/// and the reference agree to 6·10⁻¹⁰ (the reference's bisection tolerance).
pub fn exact_roots(opts: &Options) -> Options {
    let r = &opts.root;
    Options {
        root: RootOptions {
            adaptive: true,
            refine_tol: EXACT_REFINE_TOL.min(r.refine_tol / 1000.0),
            max_refine: 24,
            max_piece_widths: r.max_piece_widths.min(0.5),
            root_levels: 40,
            ray_refine_budget: 1 << 20,
            root_check: true,
            tangent_check: true,
            ..r.clone()
        },
        ..opts.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Depth coherence only narrows each pixel's search to what its tile could not cull:
    /// no pixel loses its hit, and the depth search does less work.
    #[test]
    fn depth_coherence_keeps_every_hit() {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/fig8.toml");
        let scene = Scene::load(&p).expect("fig8 loads").with_size(48, 40);
        let per_pixel = Options {
            depth_tile_levels: 0,
            ..Options::default()
        };
        let alone = render(&scene, &per_pixel).expect("renders");
        let tiled = Options {
            depth_tile_levels: 2,
            ..Options::default()
        };
        let coherent = render(&scene, &tiled).expect("renders");
        for (a, b) in alone.0.pixels.iter().zip(&coherent.0.pixels) {
            if a.t.is_finite() {
                assert!(b.t.is_finite(), "a pixel lost its hit");
                assert!((a.t - b.t).abs() <= 1e-6 * a.t.abs().max(1.0));
            }
        }
        let tests = |s: &RenderStats| s.extra["depth_tests"];
        assert!(tests(&coherent.1) < tests(&alone.1));
    }
}
