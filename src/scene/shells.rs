//! A scene's shells: its explicit `[[shell]]`s and an automatic shell for every other
//! primitive (docs/algorithm.md §2).

use super::Scene;
use crate::shell::{FreeForm, Shell, ShellOrigin, auto, overlap};
use rayon::prelude::*;

impl Scene {
    /// [`shells`] of this scene.
    pub fn shells(&self) -> Vec<Shell> {
        shells(self)
    }
}

/// All shells of a scene: the explicit ones, then one automatic shell for each primitive
/// no explicit shell lists. Primitive `i`'s shell cuts at `ε · k_i`, `k_i <= 1` from the
/// number of cores its support reaches ([`overlap::cut_factors`]), so the truncations of
/// all the shells that overlap where the surface lies stay near ε rather than `n ε`, and
/// soft blends cut deeper ([`overlap::softness`]). Primitives whose ε-support is empty get no shell at all (they
/// can never reach the threshold alone and contribute less than ε everywhere).
pub fn shells(scene: &Scene) -> Vec<Shell> {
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
