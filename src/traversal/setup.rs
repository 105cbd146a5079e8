//! From world-space shells to the quadtree's root box: the view pyramid as a cube
//! (docs/algorithm.md §3.1), padded to a power-of-two square of pixels, each free form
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
    /// Where on the screen and in depth the shell can be, when it is bounded and in front
    /// of the eye: tiles and depth cells outside it are culled by integer compares before
    /// any coefficient is transformed.
    pub extent: Option<ShellExtent>,
}

/// A conservative screen rectangle and NDC depth range of a shell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShellExtent {
    /// Pixel columns `x0..=x1` of the padded root square.
    pub x: [u32; 2],
    /// Pixel rows `y0..=y1`, row 0 at the top.
    pub y: [u32; 2],
    /// NDC depth `[z0, z1]`.
    pub z: [f64; 2],
    /// The shell lies wholly outside the view.
    pub empty: bool,
}

/// Everything the traversal needs that does not depend on the arithmetic.
#[derive(Clone, Debug)]
pub struct Setup {
    /// The scene's camera for its image size.
    pub camera: Camera,
    /// Quadtree levels from the root to the pixel: the root covers `2^levels` pixels square.
    pub levels: u32,
    /// The shells given to [`Setup::new`] over the root box, in their order.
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
            let scale = if peak > 0.0 && peak.is_finite() {
                1.0 / peak
            } else {
                1.0
            };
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
                extent: extent(&s.form, &world_to_root, side as u32),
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

    /// The stretch `(ta, tb)` of `ray` over the leaf cells `first..=last` of a depth tree
    /// `levels` deep, clipped to the ray's near and far; `None` unless `tb > ta` (also for
    /// NaN): the span the root solver gets for each primitive of the shell.
    pub fn depth_span(
        &self,
        ray: &Ray,
        (first, last): (u64, u64),
        levels: u32,
    ) -> Option<(f64, f64)> {
        let cells = (1u64 << levels) as f64;
        let z0 = -1.0 + 2.0 * first as f64 / cells;
        let z1 = -1.0 + 2.0 * (last + 1) as f64 / cells;
        let ta = self.t_at_ndc(ray, z0).max(ray.t_near);
        let tb = self.t_at_ndc(ray, z1).min(ray.t_far);
        (tb.partial_cmp(&ta) == Some(std::cmp::Ordering::Greater)).then_some((ta, tb))
    }
}

/// The shell's world box projected into the root box, as pixel and depth ranges; `None`
/// when the shell is unbounded or reaches behind the eye (no culling by extent then).
fn extent(form: &FreeForm, world_to_root: &DMat4, side: u32) -> Option<ShellExtent> {
    use crate::shell::bounds::{Extent, free_form_extent};
    let (lo, hi) = match free_form_extent(form) {
        Extent::Bounded(lo, hi) => (lo, hi),
        Extent::Empty => {
            return Some(ShellExtent {
                x: [0, 0],
                y: [0, 0],
                z: [0.0, 0.0],
                empty: true,
            });
        }
        Extent::Unbounded => return None,
    };
    let (mut qlo, mut qhi) = (DVec4::splat(f64::INFINITY), DVec4::splat(f64::NEG_INFINITY));
    for c in 0..8 {
        let p = DVec4::new(
            if c & 1 == 0 { lo.x } else { hi.x },
            if c & 2 == 0 { lo.y } else { hi.y },
            if c & 4 == 0 { lo.z } else { hi.z },
            1.0,
        );
        let q = *world_to_root * p;
        #[allow(clippy::neg_cmp_op_on_partial_ord)] // NaN-safe: a NaN `w` is behind too
        if !(q.w > 0.0) {
            return None;
        }
        let r = q / q.w;
        qlo = qlo.min(r);
        qhi = qhi.max(r);
    }
    // Root-box X', Y' in [-1, 1] map to pixel columns left to right and rows top to bottom.
    let n = side as f64;
    let col = |x: f64| ((x + 1.0) * 0.5 * n).floor();
    let row = |y: f64| ((1.0 - y) * 0.5 * n).floor();
    let (cx0, cx1) = (col(qlo.x) - 1.0, col(qhi.x) + 1.0);
    let (ry0, ry1) = (row(qhi.y) - 1.0, row(qlo.y) + 1.0);
    let margin = 1e-9 * (1.0 + qhi.z.abs().max(qlo.z.abs()));
    let (z0, z1) = (qlo.z - margin, qhi.z + margin);
    let empty = cx1 < 0.0 || ry1 < 0.0 || cx0 >= n || ry0 >= n || z1 < -1.0 || z0 > 1.0;
    let clamp = |v: f64| v.clamp(0.0, n - 1.0) as u32;
    Some(ShellExtent {
        x: [clamp(cx0), clamp(cx1)],
        y: [clamp(ry0), clamp(ry1)],
        z: [z0, z1],
        empty,
    })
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
