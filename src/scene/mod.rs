//! Scenes: the TOML file format ([`file`](mod@file)), its validation with field paths in errors, and
//! the validated model every other module reads.

pub mod file;
mod import;
pub(crate) mod locate;
pub mod obj;
pub mod shells;
pub mod validate;

pub use validate::check_image_size;

use crate::field::Primitive;
use crate::shell::FreeForm;
use glam::DVec3;
use std::path::{Path, PathBuf};

/// How the camera projects.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Projection {
    /// Rays from `eye` through each pixel, `fov_y_deg` high (`projection = "perspective"`,
    /// the default; docs/scene-format.md `[camera]`).
    Perspective,
    /// Parallel rays along the view direction from a view `2 · half_height` high
    /// (`projection = "orthographic"`).
    Orthographic,
}

/// The `[camera]` table, validated.
#[derive(Clone, Debug, PartialEq)]
pub struct CameraSpec {
    /// `camera.projection`: how rays leave the eye.
    pub projection: Projection,
    /// Where the view looks from, world space.
    pub eye: DVec3,
    /// The point the view looks at; `target − eye` (never zero) is `forward`.
    pub target: DVec3,
    /// Which way is up on screen: unit, not parallel to `target − eye`
    /// (default `[0, 1, 0]`).
    pub up: DVec3,
    /// Vertical field of view, degrees (perspective).
    pub fov_y_deg: f64,
    /// Half the view's height in scene units (orthographic).
    pub half_height: f64,
    /// Near and far bound the depth along `forward`; `0 < near < far`.
    pub near: f64,
    /// Far end of that depth range, scene units along `forward`.
    pub far: f64,
}

/// The `[image]` table, validated.
#[derive(Clone, Debug, PartialEq)]
pub struct ImageSpec {
    /// `>= 1`, any size.
    pub width: u32,
    /// `>= 1`, any size; `width` and `height` within the limits of docs/scene-format.md
    /// `[image]` (each `<= 65536`, at most 2^28 pixels).
    pub height: u32,
    /// Linear RGB of pixels whose ray misses.
    pub background: [f64; 3],
}

/// The `[light]` table, validated.
#[derive(Clone, Debug, PartialEq)]
pub struct Light {
    /// Unit vector towards the light.
    pub direction: DVec3,
    /// Ambient term in `[0, 1]`.
    pub ambient: f64,
}

/// A `[[shell]]` of the file: one free form replacing the automatic shells of its primitives.
#[derive(Clone, Debug)]
pub struct ExplicitShell {
    /// Indices into `Scene::primitives`.
    pub primitives: Vec<usize>,
    /// World-space free form, inside where `>= 0`.
    pub form: FreeForm,
}

/// A validated scene.
#[derive(Clone, Debug)]
pub struct Scene {
    /// The file's `name`, or its stem.
    pub name: String,
    /// The file it came from (for messages and reports).
    pub source: PathBuf,
    /// Iso-level `T > 0`.
    pub threshold: f64,
    /// `ε / T`, in `(0, 1)`.
    pub shell_cutoff: f64,
    /// What a blend of a few automatic shells may lose together, as a fraction of `T`
    /// in `(0, 1]` (`shell::overlap`): smaller is more exact blends, wider shells.
    pub blend_loss: f64,
    /// The view (`[camera]`).
    pub camera: CameraSpec,
    /// The image size and background (`[image]`).
    pub image: ImageSpec,
    /// The light (`[light]`, its defaults when the table is absent).
    pub light: Light,
    /// The `[[primitive]]`s, then each `[[import]]`'s, in file order: shells and reports
    /// refer to them by this index.
    pub primitives: Vec<Primitive>,
    /// The `[[shell]]`s, each replacing its primitives' automatic shells.
    pub shells: Vec<ExplicitShell>,
    /// Files whose primitives the scene imported (`[[import]]`), as resolved, in order.
    pub imports: Vec<PathBuf>,
}

impl Scene {
    /// Read and validate a scene file.
    pub fn load(path: &Path) -> Result<Scene, crate::Error> {
        file::load(path)
    }

    /// Parse and validate scene text; `source` names it in errors.
    pub fn parse(text: &str, source: &Path) -> Result<Scene, crate::Error> {
        file::parse(text, source)
    }

    /// The same scene at another image size.
    pub fn with_size(mut self, width: u32, height: u32) -> Scene {
        self.image.width = width;
        self.image.height = height;
        self
    }

    /// The total field of all primitives and its gradient at `p` (exact, no shells).
    pub fn field_grad(&self, p: DVec3) -> (f64, DVec3) {
        self.primitives.iter().fold((0.0, DVec3::ZERO), |acc, q| {
            let (f, g) = q.field_grad(p);
            (acc.0 + f, acc.1 + g)
        })
    }
}
