//! `[[import]]`: an OBJ file's skeletons ([`super::obj`]) as the `[[primitive]]` tables
//! they stand for, placed by the import's transform, so that an import validates and
//! renders exactly like the same primitives written out.

use super::file::{ImportFile, PrimitiveFile};
use super::obj::{self, ObjSkeleton};
use crate::Error;
use glam::{DMat3, DVec3};
use std::path::{Path, PathBuf};

/// Most bytes of an imported file (as for scene files).
const MAX_OBJ_BYTES: u64 = super::file::MAX_FILE_BYTES;

/// The file import `k` of the scene at `source` names (resolved against the scene's
/// directory) and its elements as primitive tables, each with the line it came from.
pub(super) fn read(
    source: &Path,
    k: usize,
    imp: &ImportFile,
) -> Result<(PathBuf, Vec<(usize, PrimitiveFile)>), Error> {
    let at = |f: &str| format!("import[{k}].{f}");
    let file = source.parent().unwrap_or(Path::new("")).join(&imp.file);
    let cannot = |why: String| {
        Error::input(
            source,
            at("file"),
            format!(
                "cannot read '{}' ({why}); the path is relative to the scene file",
                file.display()
            ),
        )
    };
    let meta = std::fs::metadata(&file).map_err(|e| cannot(reason(&e)))?;
    if meta.is_dir() {
        return Err(cannot("it is a directory".into()));
    }
    if meta.len() > MAX_OBJ_BYTES {
        return Err(cannot(format!(
            "{} bytes; imported files are limited to {MAX_OBJ_BYTES}",
            meta.len()
        )));
    }
    let bytes = std::fs::read(&file).map_err(|e| cannot(reason(&e)))?;
    let text = String::from_utf8_lossy(&bytes);
    let elements = obj::parse(&text, &file)?;
    let finite = |f: &str, v: f64| {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(Error::input(source, at(f), "must be a finite number"))
        }
    };
    let scale = finite("scale", imp.scale)?;
    if scale <= 0.0 {
        return Err(Error::input(
            source,
            at("scale"),
            format!("must be > 0, got {scale}"),
        ));
    }
    let mut rot = [0.0; 3];
    for (j, r) in imp.rotate_deg.iter().enumerate() {
        rot[j] = finite(&format!("rotate_deg[{j}]"), *r)?.to_radians();
    }
    let mut shift = [0.0; 3];
    for (j, t) in imp.translate.iter().enumerate() {
        shift[j] = finite(&format!("translate[{j}]"), *t)?;
    }
    let r = DMat3::from_rotation_z(rot[2])
        * DMat3::from_rotation_y(rot[1])
        * DMat3::from_rotation_x(rot[0]);
    let (shift, no_turn) = (DVec3::from_array(shift), imp.rotate_deg == [0.0; 3]);
    let place = |p: DVec3| {
        let q = if no_turn { p * scale } else { r * (p * scale) };
        (q + shift).to_array()
    };
    let table = |kind: &str| PrimitiveFile {
        kind: kind.into(),
        radius: imp.radius,
        roundness: imp.roundness,
        color: imp.color,
        center: None,
        a: None,
        b: None,
        normal: None,
        start: None,
        angle_deg: None,
        vertices: None,
        point: None,
    };
    let out = elements
        .into_iter()
        .map(|e| {
            let pf = match e.skeleton {
                ObjSkeleton::Point(p) => PrimitiveFile {
                    center: Some(place(p)),
                    ..table("point")
                },
                ObjSkeleton::Segment(a, b) => PrimitiveFile {
                    a: Some(place(a)),
                    b: Some(place(b)),
                    ..table("segment")
                },
                ObjSkeleton::Triangle(v) => PrimitiveFile {
                    vertices: Some(v.map(place)),
                    ..table("triangle")
                },
            };
            (e.line, pf)
        })
        .collect();
    Ok((file, out))
}

/// An I/O error in words (no `os error N`).
fn reason(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::NotFound => "no such file".into(),
        std::io::ErrorKind::PermissionDenied => "permission denied".into(),
        _ => e.to_string(),
    }
}

/// An error validating primitive `i`, the element on `line` of import `k`'s `file`,
/// said of the import: a material key as `import[k].radius`, the geometry with the OBJ
/// line it came from.
pub(super) fn rename(
    e: Error,
    source: &Path,
    k: usize,
    i: usize,
    file: &Path,
    line: usize,
) -> Error {
    let Error::Input { field, message, .. } = e else {
        return e;
    };
    let own = format!("primitive[{i}]");
    let rest = field
        .strip_prefix(&own)
        .map(|r| r.trim_start_matches('.').to_string());
    match rest.as_deref() {
        Some(key @ ("radius" | "roundness")) => {
            Error::input(source, format!("import[{k}].{key}"), message)
        }
        Some(key) if key.starts_with("color") => {
            Error::input(source, format!("import[{k}].{key}"), message)
        }
        Some(key) => Error::input(
            source,
            format!("import[{k}]"),
            format!(
                "the element on line {line} of {}{}: {}",
                file.display(),
                if key.is_empty() {
                    String::new()
                } else {
                    format!(" ({key})")
                },
                message.replace(&own, "it")
            ),
        ),
        None => Error::input(
            source,
            field,
            message.replace(&own, &format!("import[{k}]")),
        ),
    }
}
