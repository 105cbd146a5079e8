//! The brute-force reference renderer (placeholder): per pixel ray, the exact field of all
//! primitives sampled densely and refined by bisection. No shells, no NDC, no polynomials.

use crate::frame::{Frame, RenderStats};
use crate::scene::Scene;

/// Render `scene` at its image size by dense sampling of the exact field.
pub fn render(scene: &Scene) -> (Frame, RenderStats) {
    let f = Frame::new(scene.image.width, scene.image.height, scene.image.background);
    (
        f,
        RenderStats {
            model: "reference".into(),
            ..Default::default()
        },
    )
}
