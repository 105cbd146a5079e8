//! From the raw file structs to a [`Scene`]: every number checked, every vector
//! normalised where the model wants a direction, and every error one line with the field's
//! TOML path (`primitive[3].radius`, `shell[0].base.radii[2]`).
//!
//! The limits below keep a scene inside what the simulator (and a chip's counters) can
//! hold; `docs/scene-format.md` lists them for users.

use super::file::{
    CameraFile, ImageFile, LightFile, PrimitiveFile, ProjectionFile, QuadricFile, SceneFile,
    ShellFile,
};
use super::{CameraSpec, ExplicitShell, ImageSpec, Light, Projection, Scene};
use crate::Error;
use crate::field::{Kind, Material, Primitive, PrimitiveError, Skeleton};
use crate::shell::{FreeForm, Quadric};
use glam::DVec3;
use std::path::Path;

/// Largest image side, in pixels: 16 bits of pixel address per axis.
pub const MAX_IMAGE_SIDE: u32 = 65536;
/// Largest image, in pixels (2^28): a frame of depth, normal, colour and counters per pixel
/// is then already several GB.
pub const MAX_IMAGE_PIXELS: u64 = 1 << 28;
/// Most primitives in one scene: a million is far beyond the paper's scenes and keeps
/// per-primitive indices and the shell lists within 20 bits.
pub const MAX_PRIMITIVES: usize = 1_000_000;
/// Most perturbations of one explicit shell: the perturbation max unit carries a mask of
/// live perturbations per tile, which must stay a machine word.
pub const MAX_PERTURBATIONS: usize = 64;
/// How far from perpendicular an arc's `start` may be from its `normal` (cosine of the
/// angle between them) before it is an error rather than rounding in the file's digits.
pub const PERPENDICULAR_TOLERANCE: f64 = 1e-6;
/// How far from orthogonal (cosine) an ellipsoid's normalised axes may be.
pub const ORTHOGONAL_TOLERANCE: f64 = 1e-6;
/// Smallest sine of the angle between `up` and the view direction.
pub const MIN_UP_SINE: f64 = 1e-6;
/// Largest magnitude of a coordinate or a radius: the closed forms square and multiply
/// distances, and 1e15 keeps their fourth powers far from overflow.
pub const MAX_COORDINATE: f64 = 1e15;
/// Narrowest and widest kernel, `radius × roundness = 1/s`: the closed forms raise
/// `s·distance` to the fourth power, which for distances up to `2·MAX_COORDINATE` stays
/// below 1e302, and `1/s` to the fourth power, which stays a normal float.
pub const KERNEL_WIDTH_RANGE: [f64; 2] = [1e-60, 1e60];
/// Most kernel widths across a primitive's size plus its largest coordinate (for a
/// plane, its distance from the origin): a closed form's rounding, and that of the points
/// it is evaluated at, moves the field by about `ε·s·(size + |coordinate|)` of itself:
/// at most 2e-6 here, 500 times below the root solver's default tolerance (1e-3 of `T`).
pub const MAX_KERNEL_SPAN: f64 = 1e10;
/// Largest a primitive's field may reach (on its skeleton), and its rate of change
/// (`2 s` times that): sums over a million primitives and the root solver's cubics stay
/// finite.
pub const MAX_FIELD: f64 = 1e300;

/// A number as a message shows it: plain when short, in exponent form when very large or
/// very small (so `1e300` is not printed with 300 digits).
struct Num(f64);

impl std::fmt::Display for Num {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let a = self.0.abs();
        if a.is_finite() && a != 0.0 && !(1e-4..1e6).contains(&a) {
            write!(f, "{:e}", self.0)
        } else {
            write!(f, "{}", self.0)
        }
    }
}

/// Error builder that knows the file.
struct Ctx<'a> {
    source: &'a Path,
}

type R<T> = Result<T, Error>;

impl Ctx<'_> {
    fn err(&self, field: impl Into<String>, message: impl Into<String>) -> Error {
        Error::input(self.source, field, message)
    }

    fn finite(&self, path: &str, v: f64) -> R<f64> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.err(path, format!("must be a finite number, got {}", Num(v))))
        }
    }

    fn positive(&self, path: &str, v: f64) -> R<f64> {
        let v = self.finite(path, v)?;
        if v > 0.0 {
            Ok(v)
        } else {
            Err(self.err(path, format!("must be > 0, got {}", Num(v))))
        }
    }

    fn vec3(&self, path: &str, v: [f64; 3]) -> R<DVec3> {
        for (k, c) in v.iter().enumerate() {
            self.bounded(&format!("{path}[{k}]"), *c)?;
        }
        Ok(DVec3::from_array(v))
    }

    /// A coordinate or length: finite and within [`MAX_COORDINATE`].
    fn bounded(&self, path: &str, v: f64) -> R<f64> {
        let v = self.finite(path, v)?;
        if v.abs() <= MAX_COORDINATE {
            Ok(v)
        } else {
            Err(self.err(
                path,
                format!(
                    "{} is too large; coordinates and radii are limited to ±{MAX_COORDINATE:e}",
                    Num(v)
                ),
            ))
        }
    }

    /// A direction: finite, not zero, returned with unit length.
    fn direction(&self, path: &str, v: [f64; 3]) -> R<DVec3> {
        let v = self.vec3(path, v)?;
        let m = v.abs().max_element();
        if m == 0.0 {
            return Err(self.err(path, "must not be the zero vector"));
        }
        Ok((v / m).normalize())
    }

    fn unit_interval(&self, path: &str, v: f64) -> R<f64> {
        let v = self.finite(path, v)?;
        if (0.0..=1.0).contains(&v) {
            Ok(v)
        } else {
            Err(self.err(path, format!("must be in [0, 1], got {}", Num(v))))
        }
    }

    fn rgb(&self, path: &str, v: [f64; 3]) -> R<[f64; 3]> {
        for (k, c) in v.iter().enumerate() {
            self.unit_interval(&format!("{path}[{k}]"), *c)?;
        }
        Ok(v)
    }

    fn required<T>(&self, path: &str, v: Option<T>, why: &str) -> R<T> {
        v.ok_or_else(|| self.err(path, format!("missing; {why}")))
    }
}

/// Validate a parsed file into a scene.
pub fn validate(raw: SceneFile, source: &Path) -> R<Scene> {
    let cx = Ctx { source };
    let threshold = cx.positive("threshold", raw.threshold)?;
    let shell_cutoff = cx.finite("shell_cutoff", raw.shell_cutoff)?;
    if !(shell_cutoff > 0.0 && shell_cutoff < 1.0) {
        return Err(cx.err(
            "shell_cutoff",
            format!(
                "must be in (0, 1) (a fraction of threshold), got {}",
                Num(shell_cutoff)
            ),
        ));
    }
    let blend_loss = cx.finite("blend_loss", raw.blend_loss)?;
    if !(blend_loss > 0.0 && blend_loss <= 1.0) {
        return Err(cx.err(
            "blend_loss",
            format!(
                "must be in (0, 1] (a fraction of threshold), got {}",
                Num(blend_loss)
            ),
        ));
    }
    let camera = camera(&cx, &raw.camera)?;
    let image = image(&cx, &raw.image)?;
    let light = light(&cx, &raw.light)?;
    if raw.primitive.len() > MAX_PRIMITIVES {
        return Err(cx.err(
            "primitive",
            format!(
                "{} primitives; a scene holds at most {MAX_PRIMITIVES}",
                raw.primitive.len()
            ),
        ));
    }
    let mut primitives = raw
        .primitive
        .iter()
        .enumerate()
        .map(|(i, p)| primitive(&cx, i, p, threshold))
        .collect::<R<Vec<_>>>()?;
    let mut imports = Vec::with_capacity(raw.import.len());
    for (k, imp) in raw.import.iter().enumerate() {
        let (file, elements) = super::import::read(source, k, imp)?;
        if primitives.len() + elements.len() > MAX_PRIMITIVES {
            return Err(cx.err(
                format!("import[{k}]"),
                format!(
                    "{} brings the scene to {} primitives; a scene holds at most {MAX_PRIMITIVES}",
                    file.display(),
                    primitives.len() + elements.len()
                ),
            ));
        }
        for (line, pf) in elements {
            let i = primitives.len();
            let prim = primitive(&cx, i, &pf, threshold)
                .map_err(|e| super::import::rename(e, source, k, i, &file, line))?;
            primitives.push(prim);
        }
        imports.push(file);
    }
    let shells = shells(&cx, &raw.shell, primitives.len())?;
    let name = match raw.name {
        Some(n) => n,
        None => source
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "scene".into()),
    };
    Ok(Scene {
        name,
        source: source.to_path_buf(),
        threshold,
        shell_cutoff,
        blend_loss,
        camera,
        image,
        light,
        primitives,
        shells,
        imports,
    })
}

fn camera(cx: &Ctx, c: &CameraFile) -> R<CameraSpec> {
    let eye = cx.vec3("camera.eye", c.eye)?;
    let target = cx.vec3("camera.target", c.target)?;
    let up = cx.direction("camera.up", c.up)?;
    let view = target - eye;
    let dist = view.length();
    if dist == 0.0 || !dist.is_finite() {
        return Err(cx.err(
            "camera.target",
            "must differ from camera.eye (the view direction is target - eye)",
        ));
    }
    let forward = view / dist;
    if forward.cross(up).length() < MIN_UP_SINE {
        return Err(cx.err(
            "camera.up",
            "is parallel to the view direction (target - eye); it must point across it",
        ));
    }
    let near = cx.positive("camera.near", c.near)?;
    let far = cx.finite("camera.far", c.far)?;
    if far <= near {
        return Err(cx.err(
            "camera.far",
            format!(
                "must be greater than camera.near = {}, got {}",
                Num(near),
                Num(far)
            ),
        ));
    }
    let fov = |v: f64| -> R<f64> {
        let v = cx.finite("camera.fov_y_deg", v)?;
        if v > 0.0 && v < 180.0 {
            Ok(v)
        } else {
            Err(cx.err(
                "camera.fov_y_deg",
                format!("must be in (0, 180) degrees, got {}", Num(v)),
            ))
        }
    };
    let half = |v: f64| cx.positive("camera.half_height", v);
    let (projection, fov_y_deg, half_height) = match c.projection {
        ProjectionFile::Perspective => {
            let f = fov(cx.required(
                "camera.fov_y_deg",
                c.fov_y_deg,
                "a perspective camera needs its vertical field of view",
            )?)?;
            let h = match c.half_height {
                Some(h) => half(h)?,
                None => (f.to_radians() * 0.5).tan() * dist,
            };
            (Projection::Perspective, f, h)
        }
        ProjectionFile::Orthographic => {
            let h = half(cx.required(
                "camera.half_height",
                c.half_height,
                "an orthographic camera needs half the view's height",
            )?)?;
            let f = match c.fov_y_deg {
                Some(f) => fov(f)?,
                None => 2.0 * (h / dist).atan().to_degrees(),
            };
            (Projection::Orthographic, f, h)
        }
    };
    Ok(CameraSpec {
        projection,
        eye,
        target,
        up,
        fov_y_deg,
        half_height,
        near,
        far,
    })
}

/// The image size limits of `[image]`, for size overrides too: each side in
/// `1..=MAX_IMAGE_SIDE`, at most `MAX_IMAGE_PIXELS` in all. The message names the sizes.
pub fn check_image_size(width: u32, height: u32) -> Result<(), String> {
    for (name, v) in [("width", width), ("height", height)] {
        if !(1..=MAX_IMAGE_SIDE).contains(&v) {
            return Err(format!(
                "{name} must be in 1..={MAX_IMAGE_SIDE} pixels, got {v}"
            ));
        }
    }
    let pixels = width as u64 * height as u64;
    if pixels > MAX_IMAGE_PIXELS {
        return Err(format!(
            "{width} x {height} = {pixels} pixels; at most {MAX_IMAGE_PIXELS} (2^28) fit in memory with the per-pixel buffers"
        ));
    }
    Ok(())
}

fn image(cx: &Ctx, i: &ImageFile) -> R<ImageSpec> {
    let side = |path: &str, v: i64| -> R<u32> {
        if v < 1 {
            Err(cx.err(path, format!("must be >= 1 pixel, got {v}")))
        } else if v > MAX_IMAGE_SIDE as i64 {
            Err(cx.err(
                path,
                format!("must be at most {MAX_IMAGE_SIDE} pixels, got {v}"),
            ))
        } else {
            Ok(v as u32)
        }
    };
    let width = side("image.width", i.width)?;
    let height = side("image.height", i.height)?;
    check_image_size(width, height).map_err(|m| cx.err("image", m))?;
    let background = cx.rgb("image.background", i.background)?;
    Ok(ImageSpec {
        width,
        height,
        background,
    })
}

fn light(cx: &Ctx, l: &LightFile) -> R<Light> {
    Ok(Light {
        direction: cx.direction("light.direction", l.direction)?,
        ambient: cx.unit_interval("light.ambient", l.ambient)?,
    })
}

/// The keys each kind takes besides `kind`, `radius`, `roundness` and `color`.
fn own_keys(kind: Kind) -> &'static [&'static str] {
    match kind {
        Kind::Point => &["center"],
        Kind::Segment => &["a", "b"],
        Kind::Arc => &["center", "normal", "start", "angle_deg"],
        Kind::Triangle => &["vertices"],
        Kind::Plane => &["point", "normal"],
    }
}

fn parse_kind(name: &str) -> Option<Kind> {
    Kind::ALL.into_iter().find(|k| k.name() == name)
}

fn primitive(cx: &Ctx, i: usize, p: &PrimitiveFile, threshold: f64) -> R<Primitive> {
    let at = |f: &str| format!("primitive[{i}].{f}");
    let kind = parse_kind(&p.kind).ok_or_else(|| {
        cx.err(
            at("kind"),
            format!(
                "unknown kind `{}`; expected point, segment, arc, triangle or plane",
                p.kind
            ),
        )
    })?;
    let own = own_keys(kind);
    let given = [
        ("center", p.center.is_some()),
        ("a", p.a.is_some()),
        ("b", p.b.is_some()),
        ("normal", p.normal.is_some()),
        ("start", p.start.is_some()),
        ("angle_deg", p.angle_deg.is_some()),
        ("vertices", p.vertices.is_some()),
        ("point", p.point.is_some()),
    ];
    for (key, present) in given {
        if present && !own.contains(&key) {
            return Err(cx.err(
                at(key),
                format!(
                    "a {} takes no `{key}` (its own keys: {})",
                    kind.name(),
                    own.join(", ")
                ),
            ));
        }
    }
    let need = format!("a {} needs {}", kind.name(), own.join(", "));
    let radius = cx.positive(&at("radius"), cx.bounded(&at("radius"), p.radius)?)?;
    let roundness = cx.positive(&at("roundness"), p.roundness)?;
    let s = 1.0 / (radius * roundness);
    if !(s.is_finite() && s > 0.0) {
        return Err(cx.err(
            at("roundness"),
            format!(
                "radius × roundness = {} leaves no finite kernel width s = 1/(B·R)",
                Num(radius * roundness)
            ),
        ));
    }
    let color = cx.rgb(&at("color"), p.color)?;
    let skeleton = match kind {
        Kind::Point => Skeleton::Point {
            center: cx.vec3(&at("center"), cx.required(&at("center"), p.center, &need)?)?,
        },
        Kind::Segment => Skeleton::Segment {
            a: cx.vec3(&at("a"), cx.required(&at("a"), p.a, &need)?)?,
            b: cx.vec3(&at("b"), cx.required(&at("b"), p.b, &need)?)?,
        },
        Kind::Arc => {
            let center = cx.vec3(&at("center"), cx.required(&at("center"), p.center, &need)?)?;
            let normal =
                cx.direction(&at("normal"), cx.required(&at("normal"), p.normal, &need)?)?;
            let start = cx.vec3(&at("start"), cx.required(&at("start"), p.start, &need)?)?;
            let angle = cx.finite(
                &at("angle_deg"),
                cx.required(&at("angle_deg"), p.angle_deg, &need)?,
            )?;
            if !(0.0..=360.0).contains(&angle) {
                return Err(cx.err(
                    at("angle_deg"),
                    format!(
                        "must be in [0, 360] degrees (0 makes a point), got {}",
                        Num(angle)
                    ),
                ));
            }
            let len = start.length();
            let start = if len > 0.0 {
                let cos = normal.dot(start) / len;
                if cos.abs() > PERPENDICULAR_TOLERANCE {
                    return Err(cx.err(
                        at("start"),
                        format!(
                            "must be perpendicular to normal (the angle between them is {:.6}°)",
                            cos.clamp(-1.0, 1.0).acos().to_degrees()
                        ),
                    ));
                }
                // Remove what rounding in the file's digits left along the normal.
                start - normal * normal.dot(start)
            } else {
                start
            };
            Skeleton::Arc {
                center,
                normal,
                start,
                angle: angle.to_radians(),
            }
        }
        Kind::Triangle => {
            let v = cx.required(&at("vertices"), p.vertices, &need)?;
            let mut vertices = [DVec3::ZERO; 3];
            for (j, vj) in v.iter().enumerate() {
                vertices[j] = cx.vec3(&at(&format!("vertices[{j}]")), *vj)?;
            }
            Skeleton::Triangle { vertices }
        }
        Kind::Plane => Skeleton::Plane {
            point: cx.vec3(&at("point"), cx.required(&at("point"), p.point, &need)?)?,
            normal: cx.direction(&at("normal"), cx.required(&at("normal"), p.normal, &need)?)?,
        },
    };
    let material = Material {
        radius,
        roundness,
        color,
    };
    let prim = Primitive::new(kind, skeleton, material, threshold).map_err(|e| match e {
        PrimitiveError::Invalid { field, message } => {
            let path = if field.is_empty() {
                format!("primitive[{i}]")
            } else {
                at(field)
            };
            cx.err(path, message)
        }
    })?;
    if !(prim.w.is_finite() && prim.w > 0.0) {
        return Err(cx.err(
            at("radius"),
            format!(
                "gives a weight w = {} that is not a finite positive number (R, B or T too extreme)",
                Num(prim.w)
            ),
        ));
    }
    computable(cx, i, &prim, threshold)?;
    Ok(prim)
}

/// The limits on a primitive's kernel and field that keep its closed form finite and
/// accurate: [`KERNEL_WIDTH_RANGE`], [`MAX_KERNEL_SPAN`], [`MAX_FIELD`].
fn computable(cx: &Ctx, i: usize, prim: &Primitive, threshold: f64) -> R<()> {
    let at = |f: &str| format!("primitive[{i}].{f}");
    let width = prim.material.radius * prim.material.roundness;
    let [lo, hi] = KERNEL_WIDTH_RANGE;
    if !(lo..=hi).contains(&width) {
        return Err(cx.err(
            at("radius"),
            format!(
                "radius × roundness = {} is a kernel width outside [{lo:e}, {hi:e}]",
                Num(width)
            ),
        ));
    }
    let span = skeleton_span(&prim.skeleton);
    if prim.s * span > MAX_KERNEL_SPAN {
        return Err(cx.err(
            at("radius"),
            format!(
                "the kernel width radius × roundness = {} is {:.3e} times below the primitive's size plus its largest coordinate ({}); at most {MAX_KERNEL_SPAN:e} keeps the field above rounding",
                Num(width),
                prim.s * span,
                Num(span)
            ),
        ));
    }
    let peak = prim.skeleton_field();
    let slope = 2.0 * prim.s * peak;
    if !peak.is_finite() {
        return Err(cx.err(
            "threshold",
            format!(
                "{} overflows primitive[{i}]'s closed form on its skeleton; fields are limited to {MAX_FIELD:e}",
                Num(threshold),
            ),
        ));
    }
    if peak.max(slope) > MAX_FIELD {
        return Err(cx.err(
            "threshold",
            format!(
                "{} makes primitive[{i}]'s field reach {peak:.3e} (changing by {slope:.3e} per unit length); at most {MAX_FIELD:e}",
                Num(threshold),
            ),
        ));
    }
    Ok(())
}

/// A primitive's size plus its largest coordinate: for a plane, its distance from the
/// origin.
fn skeleton_span(sk: &Skeleton) -> f64 {
    let big = |v: &[DVec3]| v.iter().map(|p| p.abs().max_element()).fold(0.0, f64::max);
    match sk {
        Skeleton::Point { center } => big(&[*center]),
        Skeleton::Segment { a, b } => big(&[*a, *b]) + a.distance(*b),
        Skeleton::Arc { center, start, .. } => big(&[*center]) + 3.0 * start.length(),
        Skeleton::Triangle { vertices } => {
            let [a, b, c] = *vertices;
            big(vertices) + a.distance(b).max(b.distance(c)).max(c.distance(a))
        }
        Skeleton::Plane { point, normal } => point.dot(*normal).abs(),
    }
}

fn shells(cx: &Ctx, raw: &[ShellFile], n_primitives: usize) -> R<Vec<ExplicitShell>> {
    let mut owner: Vec<Option<usize>> = vec![None; n_primitives];
    let mut out = Vec::with_capacity(raw.len());
    for (k, s) in raw.iter().enumerate() {
        let at = |f: &str| format!("shell[{k}].{f}");
        if s.primitives.is_empty() {
            return Err(cx.err(at("primitives"), "must list at least one primitive index"));
        }
        let mut primitives = Vec::with_capacity(s.primitives.len());
        for (j, &idx) in s.primitives.iter().enumerate() {
            let path = at(&format!("primitives[{j}]"));
            if idx < 0 || idx as u64 >= n_primitives as u64 {
                return Err(cx.err(
                    path,
                    format!(
                        "index {idx} out of range; the scene has {n_primitives} primitives (0 to {})",
                        n_primitives as i64 - 1
                    ),
                ));
            }
            let idx = idx as usize;
            match owner[idx] {
                Some(o) if o == k => {
                    return Err(cx.err(path, format!("primitive {idx} is listed twice")));
                }
                Some(o) => {
                    return Err(cx.err(
                        path,
                        format!(
                            "primitive {idx} is already in shell[{o}]; a primitive belongs to at most one explicit shell"
                        ),
                    ));
                }
                None => owner[idx] = Some(k),
            }
            primitives.push(idx);
        }
        if s.perturbations.len() > MAX_PERTURBATIONS {
            return Err(cx.err(
                at("perturbations"),
                format!(
                    "{} perturbations; a shell has at most {MAX_PERTURBATIONS}",
                    s.perturbations.len()
                ),
            ));
        }
        let base = quadric(cx, &at("base"), &s.base)?;
        let perturbations = s
            .perturbations
            .iter()
            .enumerate()
            .map(|(j, q)| quadric(cx, &at(&format!("perturbations[{j}]")), q).map(FreeForm::plain))
            .collect::<R<Vec<_>>>()?;
        out.push(ExplicitShell {
            primitives,
            form: FreeForm {
                base,
                perturbations,
            },
        });
    }
    Ok(out)
}

fn quadric(cx: &Ctx, path: &str, q: &QuadricFile) -> R<Quadric> {
    let at = |f: &str| format!("{path}.{f}");
    let (own, name): (&[&str], &str) = match q.kind.as_str() {
        "ellipsoid" => (&["center", "radii", "axes"], "an ellipsoid"),
        "quadric" => (&["coefficients"], "a quadric"),
        other => {
            return Err(cx.err(
                at("kind"),
                format!("unknown kind `{other}`; expected ellipsoid or quadric"),
            ));
        }
    };
    let given = [
        ("center", q.center.is_some()),
        ("radii", q.radii.is_some()),
        ("axes", q.axes.is_some()),
        ("coefficients", q.coefficients.is_some()),
    ];
    for (key, present) in given {
        if present && !own.contains(&key) {
            return Err(cx.err(
                at(key),
                format!("{name} takes no `{key}` (its own keys: {})", own.join(", ")),
            ));
        }
    }
    if q.kind == "quadric" {
        let a = cx.required(
            &at("coefficients"),
            q.coefficients,
            "a quadric needs its 10 coefficients [A11, A22, A33, A12, A13, A23, A14, A24, A34, A44]",
        )?;
        for (k, c) in a.iter().enumerate() {
            cx.finite(&at(&format!("coefficients[{k}]")), *c)?;
        }
        if a.iter().all(|c| *c == 0.0) {
            return Err(cx.err(
                at("coefficients"),
                "are all zero; such a quadric is inside everywhere and bounds nothing",
            ));
        }
        return Ok(Quadric::new(a));
    }
    let center = cx.vec3(
        &at("center"),
        cx.required(
            &at("center"),
            q.center,
            "an ellipsoid needs center and radii",
        )?,
    )?;
    let r = cx.required(&at("radii"), q.radii, "an ellipsoid needs center and radii")?;
    let mut radii = [0.0; 3];
    for k in 0..3 {
        let path = at(&format!("radii[{k}]"));
        radii[k] = cx.positive(&path, cx.bounded(&path, r[k])?)?;
        if !(1.0 / (radii[k] * radii[k])).is_finite() {
            return Err(cx.err(
                path,
                format!("{} is too small to square and invert", Num(radii[k])),
            ));
        }
    }
    let axes = match q.axes {
        None => [DVec3::X, DVec3::Y, DVec3::Z],
        Some(ax) => {
            let mut axes = [DVec3::ZERO; 3];
            for k in 0..3 {
                axes[k] = cx.direction(&at(&format!("axes[{k}]")), ax[k])?;
            }
            for (i, j) in [(0, 1), (0, 2), (1, 2)] {
                let cos = axes[i].dot(axes[j]);
                if cos.abs() > ORTHOGONAL_TOLERANCE {
                    return Err(cx.err(
                        at(&format!("axes[{j}]")),
                        format!(
                            "must be perpendicular to axes[{i}] (the angle between them is {:.6}°)",
                            cos.clamp(-1.0, 1.0).acos().to_degrees()
                        ),
                    ));
                }
            }
            axes
        }
    };
    Ok(Quadric::ellipsoid(center, axes, radii))
}
