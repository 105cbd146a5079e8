//! The scene file format: serde structs that mirror the TOML schema key for key
//! (`docs/scene-format.md`). Unknown keys are errors, so a misspelt key never silently falls
//! back to a default. Everything here is raw: [`super::validate`] turns it into a
//! [`Scene`] and says which field is wrong.

use super::Scene;
use super::locate;
use serde::Deserialize;
use std::path::Path;

/// Scene files larger than this are refused before parsing: a million primitives take
/// about 150 MB of TOML, so anything bigger is a mistake, not a scene.
pub const MAX_FILE_BYTES: u64 = 256 << 20;

/// Read and validate a scene file.
pub fn load(path: &Path) -> Result<Scene, crate::Error> {
    let meta = std::fs::metadata(path).map_err(|e| crate::Error::io(path, e))?;
    if meta.len() > MAX_FILE_BYTES {
        return Err(crate::Error::input(
            path,
            "",
            format!(
                "file is {} bytes; scene files are limited to {MAX_FILE_BYTES} bytes",
                meta.len()
            ),
        ));
    }
    let bytes = std::fs::read(path).map_err(|e| crate::Error::io(path, e))?;
    let text = String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        crate::Error::input(
            path,
            "",
            format!("not UTF-8 text (bad byte at offset {at}); TOML files must be UTF-8"),
        )
    })?;
    parse(&text, path)
}

/// Parse and validate scene text; `source` names it in errors.
pub fn parse(text: &str, source: &Path) -> Result<Scene, crate::Error> {
    let raw = parse_raw(text, source)?;
    super::validate::validate(raw, source)
}

/// Parse scene text into the raw file structs, mapping TOML and type errors to one line
/// with the field path and line.
pub fn parse_raw(text: &str, source: &Path) -> Result<SceneFile, crate::Error> {
    toml::from_str::<SceneFile>(text).map_err(|e| locate::toml_error(text, source, &e))
}

fn default_shell_cutoff() -> f64 {
    0.01
}

fn default_blend_loss() -> f64 {
    crate::shell::overlap::BLEND_LOSS
}

/// The whole file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Shown in reports; defaults to the file's stem.
    pub name: Option<String>,
    /// Iso-level `T`.
    pub threshold: f64,
    /// `ε / T` of the automatic shells.
    #[serde(default = "default_shell_cutoff")]
    pub shell_cutoff: f64,
    /// Fraction of `T` a blend of a few automatic shells may lose together.
    #[serde(default = "default_blend_loss")]
    pub blend_loss: f64,
    /// `[camera]` (required): the view the image is rendered from.
    pub camera: CameraFile,
    /// `[image]` (required): image size and background.
    pub image: ImageFile,
    /// `[light]` (optional): the directional light and ambient term of the shading.
    #[serde(default)]
    pub light: LightFile,
    /// `[[primitive]]` tables, in file order (their index is the one shells name).
    #[serde(default)]
    pub primitive: Vec<PrimitiveFile>,
    /// `[[shell]]` tables.
    #[serde(default)]
    pub shell: Vec<ShellFile>,
    /// `[[import]]` tables: primitives from OBJ files, after the `[[primitive]]`s.
    #[serde(default)]
    pub import: Vec<ImportFile>,
}

/// One `[[import]]`: the skeletons of a Wavefront OBJ file, each with one material,
/// placed by a transform (`p' = translate + R(rotate_deg) · scale · p`, rotations about
/// x, then y, then z).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImportFile {
    /// The OBJ file, relative to the scene file.
    pub file: String,
    /// `R` of every primitive.
    pub radius: f64,
    /// `B` of every primitive.
    #[serde(default = "default_roundness")]
    pub roundness: f64,
    /// Colour of every primitive (linear RGB).
    #[serde(default = "default_color")]
    pub color: [f64; 3],
    /// Uniform scale, applied first.
    #[serde(default = "default_scale")]
    pub scale: f64,
    /// Rotation in degrees about x, then y, then z, applied after the scale.
    #[serde(default)]
    pub rotate_deg: [f64; 3],
    /// Translation, applied last.
    #[serde(default)]
    pub translate: [f64; 3],
}

fn default_scale() -> f64 {
    1.0
}

/// `projection = "perspective" | "orthographic"`.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum ProjectionFile {
    /// Rays leave the eye through the pixel centres (`fov_y_deg` sets the view).
    #[default]
    Perspective,
    /// Parallel rays along the view direction (`half_height` sets the view).
    Orthographic,
}

fn default_up() -> [f64; 3] {
    [0.0, 1.0, 0.0]
}

/// `[camera]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraFile {
    /// `projection`; defaults to perspective.
    #[serde(default)]
    pub projection: ProjectionFile,
    /// `eye`: where the view looks from, scene units.
    pub eye: [f64; 3],
    /// `target`: the point the view looks at; must differ from `eye`.
    pub target: [f64; 3],
    /// `up`: which way is up on screen; defaults to `[0, 1, 0]`, must be non-zero and not
    /// parallel to `target − eye`.
    #[serde(default = "default_up")]
    pub up: [f64; 3],
    /// Required for perspective; derived from `half_height` otherwise.
    pub fov_y_deg: Option<f64>,
    /// Required for orthographic; derived from `fov_y_deg` otherwise.
    pub half_height: Option<f64>,
    /// `near`: start of the depth range along the view direction, `0 < near < far`.
    pub near: f64,
    /// `far`: end of the depth range along the view direction.
    pub far: f64,
}

/// The background when a file gives none: a dark blue-grey that no default colour matches.
pub const DEFAULT_BACKGROUND: [f64; 3] = [0.05, 0.05, 0.08];

fn default_background() -> [f64; 3] {
    DEFAULT_BACKGROUND
}

/// `[image]`. Sizes are read as signed so that `-1` gets a range message, not a type one.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImageFile {
    /// `width` in pixels, `1 ..= 65536` (any size, not only powers of two).
    pub width: i64,
    /// `height` in pixels, `1 ..= 65536`; `width · height ≤ 2^28`.
    pub height: i64,
    /// `background`: linear RGB, each in `[0, 1]`, of pixels whose ray misses the surface;
    /// defaults to [`DEFAULT_BACKGROUND`].
    #[serde(default = "default_background")]
    pub background: [f64; 3],
}

/// The light when a file gives none: from the upper left, in front of the default camera.
pub const DEFAULT_LIGHT_DIRECTION: [f64; 3] = [-0.4, 0.8, -0.6];
/// The ambient term when a file gives none.
pub const DEFAULT_AMBIENT: f64 = 0.15;

fn default_light_direction() -> [f64; 3] {
    DEFAULT_LIGHT_DIRECTION
}

fn default_ambient() -> f64 {
    DEFAULT_AMBIENT
}

/// `[light]`; the whole table is optional.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightFile {
    /// `direction`: towards the light, non-zero (normalised on load); defaults to
    /// [`DEFAULT_LIGHT_DIRECTION`].
    #[serde(default = "default_light_direction")]
    pub direction: [f64; 3],
    /// `ambient`: the ambient term of the shading, in `[0, 1]`; defaults to
    /// [`DEFAULT_AMBIENT`].
    #[serde(default = "default_ambient")]
    pub ambient: f64,
}

impl Default for LightFile {
    fn default() -> Self {
        Self {
            direction: DEFAULT_LIGHT_DIRECTION,
            ambient: DEFAULT_AMBIENT,
        }
    }
}

/// Roundness `B` when a primitive gives none.
pub const DEFAULT_ROUNDNESS: f64 = 1.0;
/// Colour when a primitive gives none: a neutral grey (linear RGB).
pub const DEFAULT_COLOR: [f64; 3] = [0.6, 0.6, 0.6];

fn default_roundness() -> f64 {
    DEFAULT_ROUNDNESS
}

fn default_color() -> [f64; 3] {
    DEFAULT_COLOR
}

/// One `[[primitive]]`. The kind's own keys are optional here so that serde keeps exact
/// spans (an internally tagged enum would lose them); validation demands the ones the
/// kind needs and rejects the ones it does not take.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PrimitiveFile {
    /// `point | segment | arc | triangle | plane`.
    pub kind: String,
    /// `R`.
    pub radius: f64,
    /// `B`.
    #[serde(default = "default_roundness")]
    pub roundness: f64,
    /// `color`: linear RGB, each in `[0, 1]`; defaults to [`DEFAULT_COLOR`].
    #[serde(default = "default_color")]
    pub color: [f64; 3],
    /// Point, arc.
    pub center: Option<[f64; 3]>,
    /// Segment: the first end.
    pub a: Option<[f64; 3]>,
    /// Segment: the second end (`a = b` makes a point).
    pub b: Option<[f64; 3]>,
    /// Arc, plane.
    pub normal: Option<[f64; 3]>,
    /// Arc: from the centre to the first end.
    pub start: Option<[f64; 3]>,
    /// Arc.
    pub angle_deg: Option<f64>,
    /// Triangle.
    pub vertices: Option<[[f64; 3]; 3]>,
    /// Plane: any point on it.
    pub point: Option<[f64; 3]>,
}

/// One `[[shell]]`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShellFile {
    /// Signed so that `-1` gets a range message.
    /// Indices of the primitives this shell bounds (their position in the file, from 0):
    /// non-empty, in range, each primitive in at most one shell.
    pub primitives: Vec<i64>,
    /// `base`: the base quadric of the free form (docs/algorithm.md §2).
    pub base: QuadricFile,
    /// `perturbations`: quadrics `Q_k` added as `Q_k²` where `Q_k > 0`; at most 64 (the
    /// perturbation max unit's live mask is one machine word).
    #[serde(default)]
    pub perturbations: Vec<QuadricFile>,
}

/// A shell's base or perturbation: `kind = "ellipsoid"` (center, radii, optional axes) or
/// `kind = "quadric"` (coefficients). Perturbations do not nest in the file.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuadricFile {
    /// `"ellipsoid"` or `"quadric"`.
    pub kind: String,
    /// Ellipsoid: its centre.
    pub center: Option<[f64; 3]>,
    /// Ellipsoid: the semi-axis lengths `r_k` along its axes, each `> 0`.
    pub radii: Option<[f64; 3]>,
    /// Ellipsoid: three perpendicular axis directions (normalised on load); default x, y, z.
    pub axes: Option<[[f64; 3]; 3]>,
    /// `[A11, A22, A33, A12, A13, A23, A14, A24, A34, A44]`, the paper's eq. (7).
    pub coefficients: Option<[f64; 10]>,
}
