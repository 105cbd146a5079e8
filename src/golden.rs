//! The float golden model: the five units in `f64`, driven by [`crate::traversal`].

use crate::frame::{Frame, RenderStats};
use crate::pipeline::{Datapaths, Options};
use crate::scene::Scene;
use crate::traversal::{Setup, Traversal};

/// Render `scene` at its image size with the golden model.
pub fn render(scene: &Scene, opts: &Options) -> Result<(Frame, RenderStats), crate::Error> {
    let start = std::time::Instant::now();
    let shells = scene.shells();
    let setup = Setup::new(scene, &shells)?;
    let (frame, mut stats) = render_prepared(scene, &setup, opts);
    stats.wall_ms = start.elapsed().as_secs_f64() * 1e3;
    Ok((frame, stats))
}

/// [`render`] with the scene's shells already projected into the root box (`setup`), so
/// that models rendering one scene build its shells once.
pub fn render_prepared(scene: &Scene, setup: &Setup, opts: &Options) -> (Frame, RenderStats) {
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
    );
    let (frame, counters) = t.render();
    let ms = start.elapsed().as_secs_f64() * 1e3;
    (frame, counters.to_stats("golden", ms))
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
