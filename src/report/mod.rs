//! Comparisons and reports: how far two renders are apart, in the numbers hardware users
//! read (coverage, depth in scene units and 16-bit LSBs, normal angle, PSNR), and which
//! model produced a frame, and the error budget that splits a hardware image's error into
//! its sources.

pub mod budget;
pub mod compare;
pub mod model;

pub use budget::ErrorBudget;
pub use compare::{Comparison, PSNR_CAP_DB, compare, lsb16};
pub use model::{Model, ModelOptions};
