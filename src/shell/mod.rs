//! Shells: quadrics and free forms (ALGORITHM.md §2), automatic conservative shells per
//! primitive kind, explicit shells from the scene file, and their projection to NDC.

pub mod auto;
pub mod bounds;
pub mod certify;
pub mod core_grid;
pub mod mvee;
pub mod overlap;
pub mod quadric;
pub mod sample;
pub mod support;

pub use quadric::{FreeForm, Quadric};

use crate::scene::Scene;
use rayon::prelude::*;

/// Where a shell came from, which decides what it promises.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ShellOrigin {
    /// Built for one primitive: contains `{ f_i >= ε k_i }` with `ε = shell_cutoff · T`
    /// and `k_i <= 1` its cut factor, so the field it cuts off is at most `ε k_i <= ε`.
    Auto,
    /// `[[shell]]` number `k` of the scene file: contains the surface `{ f >= T }` of its
    /// primitives; what it cuts off is the user's choice.
    Explicit(usize),
}

/// A free form bounding a set of primitives: outside it they contribute nothing.
#[derive(Clone, Debug)]
pub struct Shell {
    /// The bounding free form, world space, inside where `>= 0`.
    pub form: FreeForm,
    /// Indices into `Scene::primitives` of the primitives it bounds.
    pub primitives: Vec<usize>,
    /// Automatic or explicit.
    pub origin: ShellOrigin,
    /// The level the shell promises to contain: `ε k_i` (its primitive's `{ f_i >= ε k_i }`)
    /// for an automatic shell, `T` (the surface of its primitives) for an explicit one.
    pub level: f64,
}

/// All shells of a scene: the explicit ones, then one automatic shell for each primitive
/// no explicit shell lists. Primitive `i`'s shell cuts at `ε · k_i`, `k_i <= 1` from the
/// number of cores its support reaches ([`overlap::cut_factors`]), so the truncations of
/// all the shells that overlap where the surface lies stay near ε rather than `n ε`, and
/// soft blends cut deeper ([`overlap::softness`]). Primitives whose ε-support is empty get no shell at all (they
/// can never reach the threshold alone and contribute less than ε everywhere).
pub fn scene_shells(scene: &Scene) -> Vec<Shell> {
    let mut covered = vec![false; scene.primitives.len()];
    let mut shells = Vec::new();
    for (k, e) in scene.shells.iter().enumerate() {
        for &i in &e.primitives {
            covered[i] = true;
        }
        shells.push(Shell {
            form: e.form.clone(),
            primitives: e.primitives.clone(),
            origin: ShellOrigin::Explicit(k),
            level: scene.threshold,
        });
    }
    let eps = scene.shell_cutoff * scene.threshold;
    let auto: Vec<usize> = (0..scene.primitives.len())
        .filter(|&i| !covered[i])
        .collect();
    let factors = overlap::cut_factors(
        &scene.primitives,
        &auto,
        eps,
        scene.blend_loss * scene.threshold,
    );
    // Each shell is its own primitive's (a certified one costs 25–50 ms): built in
    // parallel, kept in primitive order.
    let forms: Vec<Option<FreeForm>> = auto
        .par_iter()
        .zip(&factors)
        .map(|(&i, &k)| auto::shell_for(&scene.primitives[i], eps * k))
        .collect();
    for ((&i, &k), form) in auto.iter().zip(&factors).zip(forms) {
        if let Some(form) = form {
            shells.push(Shell {
                form,
                primitives: vec![i],
                origin: ShellOrigin::Auto,
                level: eps * k,
            });
        }
    }
    shells
}
