//! The float golden model: the five units in `f64`, driven over the quadtree and the
//! depth trees. (Placeholder: the API others call.)

use crate::frame::{Frame, RenderStats};
use crate::scene::Scene;

/// Which envelope test the envelope tester and binary-depth unit use (ALGORITHM.md §3.3).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum EnvelopeTest {
    /// The paper's eq. (10)–(11): `|Aii|` in the bound.
    Paper,
    /// Sign-aware: a square term adds only `max(0, Aii)` to the upper bound.
    #[default]
    Tight,
}

/// Algorithm parameters shared by the golden and hardware models.
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    pub envelope: EnvelopeTest,
    /// Binary-depth levels per pixel.
    pub depth_levels: u32,
    /// Sub-intervals each primitive's depth interval is split into (the paper: 2).
    pub subintervals: u32,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            envelope: EnvelopeTest::Tight,
            depth_levels: 12,
            subintervals: 2,
        }
    }
}

/// Render `scene` at its image size with the golden model.
pub fn render(scene: &Scene, _opts: &Options) -> (Frame, RenderStats) {
    let f = Frame::new(scene.image.width, scene.image.height, scene.image.background);
    (
        f,
        RenderStats {
            model: "golden".into(),
            ..Default::default()
        },
    )
}
