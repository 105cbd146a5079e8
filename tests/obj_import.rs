//! `[[import]]` of a Wavefront OBJ file: an import renders exactly like the same
//! primitives written out (faces fanned into triangles, polylines into segments, points,
//! in the file's order, placed by the transform), and a bad file or key is one line
//! naming it.

use std::path::{Path, PathBuf};
use std::process::Command;

const BIN: &str = env!("CARGO_BIN_EXE_convpipe");

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("convpipe-obj-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

const HEADER: &str = r#"threshold = 0.5
shell_cutoff = 0.01
[camera]
eye = [0.0, 0.5, -6.0]
target = [0.0, 0.0, 0.0]
fov_y_deg = 40.0
near = 1.0
far = 20.0
[image]
width = 40
height = 40
"#;

/// A quad (two triangles by the fan), a pentagon, a polyline of three segments and two
/// points, with texture coordinates, normals, groups and negative references.
const MODEL: &str = "# a test model\nmtllib none.mtl\no thing\n\
v -1 -1 0\nv 1 -1 0\nv 1 1 0.5\nv -1 1 0\n\
vt 0 0\nvt 1 0\nvn 0 0 -1\n\
g front\ns 1\nusemtl red\nf 1/1/1 2/2/1 3/1/1 4/2/1\n\
v 0 0 1\nv 0.5 0 1.5\nv 0.25 0.5 1.25\nv -0.25 0.5 1\nv -0.5 0 1\n\
f -5 -4 -3 -2 \\\n -1\n\
l 1 3 5 7\np 2 6\n";

/// What the import stands for with `scale = 0.5`, `translate = [0.25, 0, 1]` (exact in
/// binary), written out as `[[primitive]]` tables in the file's order.
fn written_out() -> String {
    let v: [[f64; 3]; 9] = [
        [-1., -1., 0.],
        [1., -1., 0.],
        [1., 1., 0.5],
        [-1., 1., 0.],
        [0., 0., 1.],
        [0.5, 0., 1.5],
        [0.25, 0.5, 1.25],
        [-0.25, 0.5, 1.],
        [-0.5, 0., 1.],
    ];
    let p = |i: usize| {
        let q = v[i - 1];
        format!(
            "[{:?}, {:?}, {:?}]",
            q[0] * 0.5 + 0.25,
            q[1] * 0.5,
            q[2] * 0.5 + 1.0
        )
    };
    let mat = "radius = 0.3\nroundness = 1.5\ncolor = [0.8, 0.3, 0.2]\n";
    let mut s = String::new();
    for [a, b, c] in [[1, 2, 3], [1, 3, 4], [5, 6, 7], [5, 7, 8], [5, 8, 9]] {
        s += &format!(
            "[[primitive]]\nkind = \"triangle\"\nvertices = [{}, {}, {}]\n{mat}",
            p(a),
            p(b),
            p(c)
        );
    }
    for [a, b] in [[1, 3], [3, 5], [5, 7]] {
        s += &format!(
            "[[primitive]]\nkind = \"segment\"\na = {}\nb = {}\n{mat}",
            p(a),
            p(b)
        );
    }
    for a in [2, 6] {
        s += &format!("[[primitive]]\nkind = \"point\"\ncenter = {}\n{mat}", p(a));
    }
    s
}

const IMPORT: &str = "[[import]]\nfile = \"models/thing.obj\"\nradius = 0.3\nroundness = 1.5\n\
color = [0.8, 0.3, 0.2]\nscale = 0.5\ntranslate = [0.25, 0.0, 1.0]\n";

fn render(scene: &Path, model: &str, out: &Path) -> Vec<u8> {
    let png = out.with_extension("png");
    let depth = out.with_extension("pfm");
    let o = Command::new(BIN)
        .arg("render")
        .arg(scene)
        .args(["--model", model, "-o"])
        .arg(&png)
        .arg("--depth")
        .arg(&depth)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut bytes = std::fs::read(&png).unwrap();
    bytes.extend(std::fs::read(&depth).unwrap());
    bytes
}

#[test]
fn an_import_renders_like_the_primitives_written_out() {
    let dir = temp_dir("same");
    std::fs::create_dir_all(dir.join("scenes/models")).unwrap();
    std::fs::write(dir.join("scenes/models/thing.obj"), MODEL).unwrap();
    let imported = dir.join("scenes/imported.toml");
    std::fs::write(&imported, format!("{HEADER}{IMPORT}")).unwrap();
    let written = dir.join("written.toml");
    std::fs::write(&written, format!("{HEADER}{}", written_out())).unwrap();
    // Run from elsewhere: the OBJ path is relative to the scene file, not the directory.
    for model in ["golden", "hw"] {
        let a = render(&imported, model, &dir.join(format!("imported-{model}")));
        let b = render(&written, model, &dir.join(format!("written-{model}")));
        assert!(
            a == b,
            "{model}: the import renders differently from its primitives"
        );
    }
    // Something is drawn: the check command sees ten primitives.
    let o = Command::new(BIN)
        .args(["check"])
        .arg(&imported)
        .args(["--samples", "200"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

fn refused(dir: &Path, name: &str, scene_extra: &str, obj: Option<&str>) -> String {
    let sub = dir.join(name);
    std::fs::create_dir_all(&sub).unwrap();
    if let Some(obj) = obj {
        std::fs::write(sub.join("m.obj"), obj).unwrap();
    }
    let scene = sub.join("s.toml");
    std::fs::write(&scene, format!("{HEADER}{scene_extra}")).unwrap();
    let o = Command::new(BIN).arg("check").arg(&scene).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{name}");
    let msg = String::from_utf8(o.stderr).unwrap();
    assert_eq!(msg.lines().count(), 1, "{name}: {msg}");
    assert!(o.stdout.is_empty(), "{name}: work was done");
    msg
}

#[test]
fn bad_imports_are_one_line_naming_the_file_and_key() {
    let dir = temp_dir("bad");
    let imp = "[[import]]\nfile = \"m.obj\"\nradius = 0.3\n";
    let m = refused(
        &dir,
        "missing",
        "[[import]]\nfile = \"nope.obj\"\nradius = 0.3\n",
        None,
    );
    assert!(
        m.contains("s.toml: import[0].file: cannot read '") && m.contains("no such file"),
        "{m}"
    );
    let m = refused(&dir, "range", imp, Some("v 0 0 0\nv 1 0 0\nf 1 2 3\n"));
    assert!(
        m.contains("m.obj: line 3: vertex reference 3 is outside the 2 vertices"),
        "{m}"
    );
    let m = refused(
        &dir,
        "radius",
        "[[import]]\nfile = \"m.obj\"\nradius = -1\n",
        Some("v 0 0 0\np 1\n"),
    );
    assert!(m.contains("s.toml: import[0].radius: must be > 0"), "{m}");
    let m = refused(
        &dir,
        "scale",
        &format!("{imp}scale = 0\n"),
        Some("v 0 0 0\np 1\n"),
    );
    assert!(m.contains("import[0].scale: must be > 0"), "{m}");
    let m = refused(&dir, "empty", imp, Some("v 0 0 0\n"));
    assert!(m.contains("no faces, lines or points"), "{m}");
    let m = refused(&dir, "far", imp, Some("v 1e300 0 0\np 1\n"));
    assert!(
        m.contains("import[0]: the element on line 2 of ") && m.contains("too large"),
        "{m}"
    );
    let m = refused(
        &dir,
        "key",
        &format!("{imp}scal = 2\n"),
        Some("v 0 0 0\np 1\n"),
    );
    assert!(m.contains("scal"), "{m}");
}
