//! Comparisons and reports: how far two renders are apart, in the numbers hardware users
//! read (coverage, depth in scene units and 16-bit LSBs, normal angle, PSNR), and which
//! model produced a frame.

pub mod compare;
pub mod model;

pub use compare::{Comparison, PSNR_CAP_DB, compare};
pub use model::{Model, ModelOptions};
