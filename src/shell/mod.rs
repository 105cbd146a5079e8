//! Shells: quadrics and free forms (docs/algorithm.md §2), automatic conservative shells per
//! primitive kind, explicit shells from the scene file, and their projection to NDC.

pub mod auto;
pub mod bounds;
pub mod certify;
pub mod core_grid;
pub mod mvee;
pub mod overlap;
pub mod quadric;
pub mod rng;
pub mod support;

pub use quadric::{FreeForm, Quadric};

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
