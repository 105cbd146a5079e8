//! Wavefront OBJ geometry as skeletons (`[[import]]`, `docs/scene-format.md`): faces
//! (`f`) become triangles (a polygon fanned from its first vertex), polylines (`l`)
//! segments between consecutive vertices, points (`p`) points, in the file's order.
//! Texture coordinates, normals, groups, smoothing and materials are read past; free-form
//! geometry (`curv`, `surf`, ...) is refused rather than dropped.

use crate::Error;
use glam::DVec3;
use std::path::Path;

/// One skeleton an OBJ element gives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ObjSkeleton {
    /// From `p`.
    Point(DVec3),
    /// From consecutive vertices of `l`.
    Segment(DVec3, DVec3),
    /// From `f`, fanned.
    Triangle([DVec3; 3]),
}

/// A skeleton and the line of the file it came from (for messages).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObjElement {
    /// The skeleton, in the file's coordinates.
    pub skeleton: ObjSkeleton,
    /// 1-based line of its statement.
    pub line: usize,
}

/// Statements of free-form geometry, which have no skeleton here.
const FREE_FORM: &[&str] = &[
    "cstype", "deg", "bmat", "step", "curv", "curv2", "surf", "parm", "trim", "hole", "scrv", "sp",
    "end", "con",
];

/// Parse OBJ text; `source` names it in errors (`x.obj: line 12: ...`).
pub fn parse(text: &str, source: &Path) -> Result<Vec<ObjElement>, Error> {
    let mut vertices: Vec<DVec3> = Vec::new();
    let mut out = Vec::new();
    let mut pending = String::new();
    let mut start_line = 0;
    for (n, raw) in text.lines().enumerate() {
        let raw = raw.split('#').next().unwrap_or("");
        if pending.is_empty() {
            start_line = n + 1;
        }
        // A backslash at the end of a line continues the statement on the next.
        if let Some(head) = raw.trim_end().strip_suffix('\\') {
            pending.push_str(head);
            pending.push(' ');
            continue;
        }
        pending.push_str(raw);
        let stmt = std::mem::take(&mut pending);
        let line = start_line;
        let err = |m: String| Error::input(source, format!("line {line}"), m);
        let mut words = stmt.split_whitespace();
        let Some(key) = words.next() else { continue };
        let args: Vec<&str> = words.collect();
        match key {
            "v" => {
                if args.len() < 3 {
                    return Err(err(format!(
                        "a vertex needs x y z, got {} numbers",
                        args.len()
                    )));
                }
                let mut c = [0.0; 3];
                for (k, a) in args[..3].iter().enumerate() {
                    c[k] = a
                        .parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| {
                            err(format!("vertex coordinate `{a}` is not a finite number"))
                        })?;
                }
                vertices.push(DVec3::from_array(c));
            }
            "f" | "fo" | "l" | "p" => {
                let idx = args
                    .iter()
                    .map(|a| vertex(a, vertices.len()).map_err(&err))
                    .collect::<Result<Vec<usize>, _>>()?;
                let v: Vec<DVec3> = idx.iter().map(|&i| vertices[i]).collect();
                match key {
                    "f" | "fo" => {
                        if v.len() < 3 {
                            return Err(err(format!(
                                "a face needs at least 3 vertices, got {}",
                                v.len()
                            )));
                        }
                        for k in 1..v.len() - 1 {
                            out.push(ObjElement {
                                skeleton: ObjSkeleton::Triangle([v[0], v[k], v[k + 1]]),
                                line,
                            });
                        }
                    }
                    "l" => {
                        if v.len() < 2 {
                            return Err(err(format!(
                                "a polyline needs at least 2 vertices, got {}",
                                v.len()
                            )));
                        }
                        for w in v.windows(2) {
                            out.push(ObjElement {
                                skeleton: ObjSkeleton::Segment(w[0], w[1]),
                                line,
                            });
                        }
                    }
                    _ => {
                        if v.is_empty() {
                            return Err(err("a point statement needs a vertex".into()));
                        }
                        out.extend(v.into_iter().map(|p| ObjElement {
                            skeleton: ObjSkeleton::Point(p),
                            line,
                        }));
                    }
                }
            }
            k if FREE_FORM.contains(&k) => {
                return Err(err(format!(
                    "free-form geometry (`{k}`) is not imported; export the model as polygons, lines or points"
                )));
            }
            // vt, vn, vp, g, o, s, mg, usemtl, mtllib, and the rest: nothing to draw.
            _ => {}
        }
    }
    if out.is_empty() {
        return Err(Error::input(
            source,
            "",
            format!(
                "no faces, lines or points ({} vertices); an import needs f, l or p statements",
                vertices.len()
            ),
        ));
    }
    Ok(out)
}

/// The 0-based vertex of a reference `v`, `v/vt`, `v//vn` or `v/vt/vn` (1-based, or
/// negative: counted back from the last vertex defined so far).
fn vertex(word: &str, defined: usize) -> Result<usize, String> {
    let v = word.split('/').next().unwrap_or("");
    let i: i64 = v
        .parse()
        .map_err(|_| format!("vertex reference `{word}` is not a whole number"))?;
    let k = if i > 0 {
        i - 1
    } else if i < 0 {
        defined as i64 + i
    } else {
        return Err("vertex index 0; OBJ counts vertices from 1".into());
    };
    if k < 0 || k >= defined as i64 {
        return Err(format!(
            "vertex reference {i} is outside the {defined} vertices defined so far"
        ));
    }
    Ok(k as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(text: &str) -> Result<Vec<ObjElement>, String> {
        parse(text, Path::new("m.obj")).map_err(|e| e.to_string())
    }

    #[test]
    fn faces_fan_lines_chain_points_stay_in_order() {
        let e = p("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1 -1/1\nl 1 2 3\np 4\n")
            .unwrap();
        let v = |x: f64, y: f64| DVec3::new(x, y, 0.0);
        let sk: Vec<ObjSkeleton> = e.iter().map(|e| e.skeleton).collect();
        assert_eq!(
            sk,
            [
                ObjSkeleton::Triangle([v(0., 0.), v(1., 0.), v(1., 1.)]),
                ObjSkeleton::Triangle([v(0., 0.), v(1., 1.), v(0., 1.)]),
                ObjSkeleton::Segment(v(0., 0.), v(1., 0.)),
                ObjSkeleton::Segment(v(1., 0.), v(1., 1.)),
                ObjSkeleton::Point(v(0., 1.)),
            ]
        );
        assert_eq!(
            e.iter().map(|e| e.line).collect::<Vec<_>>(),
            [6, 6, 7, 7, 8]
        );
    }

    #[test]
    fn bad_references_name_the_line() {
        assert_eq!(
            p("v 0 0 0\nf 1 2 3\n").unwrap_err(),
            "m.obj: line 2: vertex reference 2 is outside the 1 vertices defined so far"
        );
        assert!(
            p("v 0 0\n")
                .unwrap_err()
                .starts_with("m.obj: line 1: a vertex needs")
        );
        assert!(
            p("v 0 0 0\n")
                .unwrap_err()
                .contains("no faces, lines or points")
        );
        assert!(p("curv 0 1 1 2\n").unwrap_err().contains("free-form"));
        assert!(
            p("v 0 0 0\nv 1 0 0\nf 1 \\\n 2\n")
                .unwrap_err()
                .starts_with("m.obj: line 3: a face needs")
        );
    }
}
