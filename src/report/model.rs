//! The renderers a frame can come from, behind one call, so that `render`, `compare` and
//! later sweeps treat them alike. A new model (the bit-accurate `hw`) is one more variant
//! and one more field of [`ModelOptions`].

use crate::frame::{Frame, RenderStats};
use crate::scene::Scene;
use crate::{golden, reference};

/// A renderer of convolution surfaces.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Model {
    /// The five units in `f64` over the quadtree and depth trees.
    Golden,
    /// The brute-force judge: dense sampling of the exact field.
    Reference,
}

impl Model {
    /// Every model, in the order help texts list them.
    pub const ALL: [Model; 2] = [Model::Golden, Model::Reference];

    /// The name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Model::Golden => "golden",
            Model::Reference => "reference",
        }
    }

    /// Render `scene` at its image size; a model may refuse a scene it cannot set up.
    pub fn render(
        self,
        scene: &Scene,
        opts: &ModelOptions,
    ) -> Result<(Frame, RenderStats), crate::Error> {
        match self {
            Model::Golden => golden::render(scene, &opts.golden),
            Model::Reference => Ok(reference::render_with(scene, &opts.reference)),
        }
    }
}

impl std::fmt::Display for Model {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Each model's own options; a model reads only its field.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ModelOptions {
    pub golden: golden::Options,
    pub reference: reference::Options,
}
