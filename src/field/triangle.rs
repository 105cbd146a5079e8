//! Triangle primitive (placeholder until the closed form lands).

use crate::arith::{Real, V3};

/// A triangle skeleton's precomputed frame.
#[derive(Clone, Debug)]
pub struct Triangle {}

impl Triangle {
    /// Unit-density field at `p` for kernel width `s`.
    pub fn field<R: Real>(&self, _p: V3<R>, _s: R) -> R {
        todo!()
    }
}
