//! The pipeline's vocabulary, shared by every model (golden, bit-accurate, timing) and
//! every application: the algorithm's parameters ([`params`]), the units and links by
//! their contract names ([`unit`](mod@unit)), the quadtree's geometry ([`quadtree`]) and the work
//! record the timing model replays ([`work`]).
//!
//! It sits between the scene and the units: the units, the traversal and the models all
//! speak of the pipeline in these terms, and none of them owns them.

pub mod params;
pub mod quadtree;
pub mod unit;
pub mod work;

pub use params::{EnvelopeTest, Options, RootOptions};
pub use quadtree::{CHILDREN, child_position, coherence_level, tile_rect};
pub use unit::{FunctionUnit, Instance, LinkId, Stage, UnitId};
pub use work::{PixelWork, RayWork, TileWork, WorkTree};

/// One value per datapath of the pipeline, in one arithmetic: for the models, prototype
/// values that carry each datapath's format (zeros, used as zeros too).
#[derive(Clone, Copy, Debug)]
pub struct Datapaths<R> {
    /// Shell coefficients (coefficient transformer, envelope tester, binary-depth unit).
    pub coef: R,
    /// Perturbation bounds `R` (perturbation max unit): squares of coefficient bounds.
    pub pert: R,
    /// Distances along the ray and field values (root solver).
    pub field: R,
}
