//! Every bundled scene loads through the library and shows what its header says.

use convpipe::camera::Camera;
use convpipe::field::{Kind, Skeleton};
use convpipe::scene::Scene;
use glam::DVec3;
use std::path::{Path, PathBuf};

const SCENES: [&str; 7] = ["fig1", "fig2", "fig3", "fig4", "fig5", "fig8", "uniform"];

fn path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(format!("{name}.toml"))
}

fn load(name: &str) -> Scene {
    Scene::load(&path(name)).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn kinds(s: &Scene) -> Vec<Kind> {
    s.primitives.iter().map(|p| p.declared).collect()
}

/// The skeleton's defining points (a plane has none that bound it).
fn key_points(sk: &Skeleton) -> Vec<DVec3> {
    match sk {
        Skeleton::Point { center } => vec![*center],
        Skeleton::Segment { a, b } => vec![*a, *b],
        Skeleton::Arc {
            center,
            normal,
            start,
            angle,
        } => (0..=16)
            .map(|k| {
                let phi = angle * k as f64 / 16.0;
                *center + *start * phi.cos() + normal.cross(*start) * phi.sin()
            })
            .collect(),
        Skeleton::Triangle { vertices } => vertices.to_vec(),
        Skeleton::Plane { .. } => vec![],
    }
}

/// Is the ball of radius `r` about `p` wholly inside the view pyramid between near and far?
fn in_view(cam: &Camera, p: DVec3, r: f64) -> bool {
    let d = p - cam.eye;
    let z = d.dot(cam.forward);
    let (x, y) = (d.dot(cam.right), d.dot(cam.up));
    let slack = |t: f64| r * (1.0 + t * t).sqrt();
    z - r > cam.near
        && z + r < cam.far
        && x.abs() + slack(cam.tx) <= z * cam.tx
        && y.abs() + slack(cam.ty) <= z * cam.ty
}

#[test]
fn every_bundled_scene_loads_at_512_with_a_sensible_camera() {
    for name in SCENES {
        let s = load(name);
        assert!(!s.name.is_empty(), "{name}");
        assert!(!s.primitives.is_empty(), "{name}");
        assert_eq!((s.image.width, s.image.height), (512, 512), "{name}");
        assert_eq!((s.camera.near, s.camera.far), (1.0, 20.0), "{name}");
        let text = std::fs::read_to_string(path(name)).unwrap();
        assert!(
            text.starts_with("# "),
            "{name}: a comment header says what it shows"
        );
        // Every skeleton point is in view, so the picture shows the whole object.
        let cam = Camera::new(&s.camera, s.image.width, s.image.height);
        for (i, p) in s.primitives.iter().enumerate() {
            for q in key_points(&p.skeleton) {
                assert!(
                    in_view(&cam, q, 0.0),
                    "{name}: primitive {i} at {q} out of view"
                );
            }
        }
    }
}

#[test]
fn fig1_is_a_blobby_model_of_points() {
    let s = load("fig1");
    assert!((10..=20).contains(&s.primitives.len()));
    assert!(kinds(&s).iter().all(|k| *k == Kind::Point));
}

#[test]
fn fig2_is_two_segments_that_meet() {
    let s = load("fig2");
    assert_eq!(kinds(&s), vec![Kind::Segment, Kind::Segment]);
    let (Skeleton::Segment { b, .. }, Skeleton::Segment { a, .. }) =
        (&s.primitives[0].skeleton, &s.primitives[1].skeleton)
    else {
        panic!("fig2: not two segments");
    };
    assert_eq!(a, b, "the second segment starts where the first ends");
}

#[test]
fn fig3_and_fig4_share_the_skeleton_and_fig4_has_larger_r_and_b() {
    let (s3, s4) = (load("fig3"), load("fig4"));
    assert_eq!(s3.primitives.len(), s4.primitives.len());
    for (p3, p4) in s3.primitives.iter().zip(&s4.primitives) {
        assert_eq!(p3.skeleton, p4.skeleton);
        assert!(p4.material.radius > p3.material.radius);
        assert!(p4.material.roundness > p3.material.roundness);
    }
}

#[test]
fn fig8_has_all_five_kinds_on_a_floor() {
    let s = load("fig8");
    let ks = kinds(&s);
    for k in Kind::ALL {
        assert!(ks.contains(&k), "fig8 lacks a {}", k.name());
    }
    let (floor_point, n) = s
        .primitives
        .iter()
        .find_map(|p| match p.skeleton {
            Skeleton::Plane { point, normal } => Some((point, normal)),
            _ => None,
        })
        .unwrap();
    let floor_r = s
        .primitives
        .iter()
        .find(|p| p.declared == Kind::Plane)
        .unwrap()
        .material
        .radius;
    let up = s.camera.up.normalize();
    assert!(n.dot(up) > 0.9, "the floor faces up");
    for p in s.primitives.iter().filter(|p| p.declared != Kind::Plane) {
        for q in key_points(&p.skeleton) {
            let height = n.dot(q - floor_point);
            assert!(
                height > floor_r + 2.0 * p.material.radius,
                "{q} is not clear above the floor"
            );
        }
    }
}

#[test]
fn uniform_is_1000_small_points_evenly_through_the_view() {
    let s = load("uniform");
    assert_eq!(s.primitives.len(), 1000);
    assert!(kinds(&s).iter().all(|k| *k == Kind::Point));
    let cam = Camera::new(&s.camera, s.image.width, s.image.height);
    let mut depths = Vec::new();
    for p in &s.primitives {
        let Skeleton::Point { center } = p.skeleton else {
            unreachable!()
        };
        assert!(p.material.radius <= 0.2, "small points");
        assert!(
            in_view(&cam, center, p.material.radius),
            "{center} out of view"
        );
        depths.push((center - cam.eye).dot(cam.forward));
    }
    // Even per unit volume: the depth that halves the pyramid's volume between the
    // nearest and farthest point splits them about in half.
    let (z0, z1) = depths
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &z| (a.min(z), b.max(z)));
    let zh = ((z0.powi(3) + z1.powi(3)) / 2.0).cbrt();
    let near_half = depths.iter().filter(|&&z| z < zh).count();
    assert!(
        (450..=550).contains(&near_half),
        "{near_half} of 1000 in the near half"
    );
}

/// A small deterministic generator for sample points (splitmix64).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[test]
fn fig5_is_a_femur_in_one_shell_that_contains_its_surface_generously() {
    let s = load("fig5");
    assert_eq!(s.shells.len(), 1);
    let shell = &s.shells[0];
    let all: Vec<usize> = (0..s.primitives.len()).collect();
    assert_eq!(shell.primitives, all, "one shell around the whole bone");
    assert!(shell.form.perturbations.len() >= 2, "knobby ends");
    assert!(
        kinds(&s)
            .iter()
            .all(|k| matches!(k, Kind::Segment | Kind::Point))
    );
    // Sample a box that holds the shell (every skeleton point ± 1.5) and the surface.
    let (mut lo, mut hi) = (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN));
    for p in &s.primitives {
        for q in key_points(&p.skeleton) {
            lo = lo.min(q - 1.5);
            hi = hi.max(q + 1.5);
        }
    }
    let mut rng = Rng(5);
    let (mut surface, mut surface_in_shell, mut in_shell) = (0u32, 0u32, 0u32);
    let mut max_out = 0.0f64;
    for _ in 0..200_000 {
        let p = lo + (hi - lo) * DVec3::new(rng.next(), rng.next(), rng.next());
        let f = s.field_grad(p).0 / s.threshold;
        let inside = shell.form.contains(p);
        in_shell += inside as u32;
        if f >= 1.0 {
            surface += 1;
            surface_in_shell += inside as u32;
        }
        if !inside {
            max_out = max_out.max(f);
        }
    }
    assert!(surface > 1000, "the sampled box holds the bone");
    assert_eq!(surface_in_shell, surface, "the shell contains {{ f >= T }}");
    assert!(
        max_out < 0.5,
        "generously: the field outside stays below T/2, got {max_out} T"
    );
    // ... and is still a bound worth having: under 10 times the bone's volume.
    let ratio = in_shell as f64 / surface as f64;
    assert!(ratio < 10.0, "shell / surface volume {ratio}");
    eprintln!("fig5: max field outside {max_out:.3} T, shell/surface volume {ratio:.2}");
}

/// The ```toml blocks of a Markdown file.
fn toml_blocks(md: &str) -> Vec<String> {
    md.split("```toml\n")
        .skip(1)
        .map(|b| b.split("```").next().unwrap().to_string())
        .collect()
}

#[test]
fn the_documented_examples_are_valid_scenes() {
    for doc in ["README.md", "docs/scene-format.md"] {
        let p = Path::new(env!("CARGO_MANIFEST_DIR")).join(doc);
        let blocks = toml_blocks(&std::fs::read_to_string(&p).unwrap());
        assert!(!blocks.is_empty(), "{doc} has an example");
        for b in blocks {
            let s = Scene::parse(&b, &p).unwrap_or_else(|e| panic!("{doc}: {e}"));
            assert!(!s.primitives.is_empty(), "{doc}");
        }
    }
}

#[test]
fn every_bundled_scene_passes_the_shell_check() {
    use convpipe::check::check_shell;
    for name in SCENES {
        let s = load(name);
        let shells = s.shells();
        // Fewer samples per shell where there are many shells: the property is per shell.
        let samples = if shells.len() > 100 { 400 } else { 4000 };
        for (i, sh) in shells.iter().enumerate() {
            let c = check_shell(&s, sh, samples, 7 + i as u64);
            assert_eq!(c.samples, samples, "{name} shell {i}");
            assert_eq!(c.violations, 0, "{name} shell {i} ({}): {c:?}", c.kind);
        }
    }
}
