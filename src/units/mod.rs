//! The five pipeline units (docs/hardware.md §Units). Each is a pure function of its input item,
//! generic over [`crate::arith::Real`]: the golden model runs them in `f64`, the hardware
//! model in fixed point, and the timing model only decides when they run.

pub mod binary_depth;
pub mod coefficient_transformer;
pub mod envelope_tester;
pub mod field_bound;
pub mod perturbation_max;
pub mod root_solver;

pub use coefficient_transformer::Coefs;
