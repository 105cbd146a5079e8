//! From world-space shells to the quadtree's root box: the view pyramid as a cube
//! (ALGORITHM.md §3.1), padded to a power-of-two square of pixels, each free form
//! flattened into a perturbation tree and normalised.

use crate::camera::{Camera, Ray};
use crate::scene::{Projection, Scene};
use crate::shell::{FreeForm, Shell};
use crate::units::perturbation_max::{MAX_NODES, Tree};
use glam::{DMat4, DVec4};

/// One shell over the root box: inside where `base + Σ ζ² max(Q_k, 0)² >= 0` with
/// `ζ = z_eye / far ∈ (0, 1]` (1 for orthographic), which the units bound by `ζ = 1`.
#[derive(Clone, Debug)]
pub struct BoxShell {
    /// Index into the scene's shell list.
    pub shell: usize,
    /// The flattened free-form tree.
    pub tree: Tree,
    /// Coefficients of each tree node over the root box.
    pub coefs: Vec<[f64; 10]>,
    /// The primitives the shell bounds.
    pub primitives: Vec<u32>,
}

/// Everything the traversal needs that does not depend on the arithmetic.
#[derive(Clone, Debug)]
pub struct Setup {
    pub camera: Camera,
    /// Quadtree levels from the root to the pixel: the root covers `2^levels` pixels square.
    pub levels: u32,
    pub shells: Vec<BoxShell>,
}

impl Setup {
    /// Project `shells` of `scene` into the root box of its camera.
    pub fn new(scene: &Scene, shells: &[Shell]) -> Result<Setup, crate::Error> {
        let (w, h) = (scene.image.width, scene.image.height);
        let camera = Camera::new(&scene.camera, w, h);
        let levels = w.max(h).next_power_of_two().trailing_zeros();
        let side = (1u64 << levels) as f64;
        // Root box → NDC: X = (N/W) X' + (N/W − 1), Y = (N/H) Y' + (1 − N/H).
        let (sx, sy) = (side / w as f64, side / h as f64);
        let root_to_ndc = DMat4::from_cols(
            DVec4::new(sx, 0.0, 0.0, 0.0),
            DVec4::new(0.0, sy, 0.0, 0.0),
            DVec4::new(0.0, 0.0, 1.0, 0.0),
            DVec4::new(sx - 1.0, 1.0 - sy, 0.0, 1.0),
        );
        let world_to_root = root_to_ndc.inverse() * camera.eye_to_ndc() * camera.world_to_eye();
        let root_to_world = world_to_root.inverse();
        let fold = match scene.camera.projection {
            Projection::Perspective => scene.camera.far,
            Projection::Orthographic => 1.0,
        };
        let mut out = Vec::with_capacity(shells.len());
        for (k, s) in shells.iter().enumerate() {
            let boxed = s.form.transformed(root_to_world);
            let peak = boxed.base.a.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            let scale = if peak > 0.0 && peak.is_finite() { 1.0 / peak } else { 1.0 };
            let mut tree = Tree { parent: Vec::new() };
            let mut coefs = Vec::new();
            flatten(&boxed, scale, fold, 0, &mut tree, &mut coefs);
            if tree.len() > MAX_NODES {
                return Err(crate::Error::input(
                    &scene.source,
                    format!("shell[{k}].perturbations"),
                    format!(
                        "a shell may have at most {} perturbations in all, this one has {}",
                        MAX_NODES - 1,
                        tree.len() - 1
                    ),
                ));
            }
            out.push(BoxShell {
                shell: k,
                tree,
                coefs,
                primitives: s.primitives.iter().map(|&i| i as u32).collect(),
            });
        }
        Ok(Setup {
            camera,
            levels,
            shells: out,
        })
    }

    /// Pixels per side of the padded root square.
    pub fn side(&self) -> u32 {
        1 << self.levels
    }

    /// The ray of pixel `(i, j)`.
    pub fn ray(&self, i: u32, j: u32) -> Ray {
        self.camera.ray(i, j)
    }

    /// Distance along `ray` of NDC depth `zn`.
    pub fn t_at_ndc(&self, ray: &Ray, zn: f64) -> f64 {
        self.camera.t_at_eye_z(ray, self.camera.ndc_to_eye_z(zn))
    }
}

/// Pre-order flattening: node coefficients scaled by `k`; a perturbation of a node scaled
/// by `k` is scaled by `sqrt(k) · fold`, which keeps `k · F = base' + Σ ζ² Q'²`.
fn flatten(
    f: &FreeForm,
    k: f64,
    fold: f64,
    parent: u8,
    tree: &mut Tree,
    coefs: &mut Vec<[f64; 10]>,
) {
    let me = tree.parent.len();
    tree.parent.push(parent);
    coefs.push(f.base.a.map(|x| x * k));
    for q in &f.perturbations {
        flatten(q, k.sqrt() * fold, fold, me.min(255) as u8, tree, coefs);
    }
}
