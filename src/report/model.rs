//! The renderers a frame can come from, behind one call, so that `render`, `compare` and
//! later sweeps treat them alike. A new model (the bit-accurate `hw`) is one more variant
//! and one more field of [`ModelOptions`].

use crate::frame::{Frame, RenderStats};
use crate::scene::Scene;
use crate::{golden, pipeline, reference};

/// A renderer of convolution surfaces.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Model {
    /// The five units in `f64` over the quadtree and depth trees.
    Golden,
    /// The brute-force judge: dense sampling of the exact field.
    Reference,
    /// The five units in the runtime fixed-point formats of a hardware configuration.
    Hw,
}

impl Model {
    /// Every model, in the order help texts list them.
    pub const ALL: [Model; 3] = [Model::Golden, Model::Reference, Model::Hw];

    /// The name used on the command line and in reports.
    pub fn name(self) -> &'static str {
        match self {
            Model::Golden => "golden",
            Model::Reference => "reference",
            Model::Hw => "hw",
        }
    }

    /// The model of a name.
    pub fn from_name(s: &str) -> Option<Model> {
        Model::ALL.into_iter().find(|m| m.name() == s)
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
            Model::Hw => {
                let r = crate::hw::render(scene, &opts.hw, &opts.hw_source, false)?;
                let mut stats = r.stats;
                stats.datapaths = Some(r.datapaths);
                stats.units = Some(r.units.iter().map(|u| u.name()).collect());
                Ok((r.frame, stats))
            }
        }
    }
}

impl std::fmt::Display for Model {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Each model's own options; a model reads only its field.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelOptions {
    /// The golden (f64) model's algorithm parameters.
    pub golden: pipeline::Options,
    /// The reference's sampling density and budget.
    pub reference: reference::Options,
    /// The hardware model's configuration (formats, algorithm parameters).
    pub hw: crate::hw::HwConfig,
    /// The file `hw` came from, named in messages; `hw_model/default.toml` by default.
    pub hw_source: std::path::PathBuf,
}

impl Default for ModelOptions {
    fn default() -> Self {
        Self {
            golden: pipeline::Options::default(),
            reference: reference::Options::default(),
            hw: crate::hw::HwConfig::default_config(),
            hw_source: "hw_model/default.toml".into(),
        }
    }
}
