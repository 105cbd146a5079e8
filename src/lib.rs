//! # convpipe
//!
//! A cycle-approximate, bit-accurate simulator of a renderer chip that draws convolution
//! surfaces by recursive subdivision of object space (Vyatkin & Dolgovesov, 2002).
//!
//! A short tour, in the order data flows:
//!
//! - [`scene`] reads a TOML scene: primitives with radius `R` and roundness `B`, optional
//!   explicit free-form shells, camera, image and light.
//! - [`field`] gives each primitive's exact field (the Cauchy kernel convolved with a point,
//!   segment, arc, triangle or plane) and its gradient.
//! - [`shell`] bounds the primitives by quadric free forms and projects them to NDC.
//! - [`units`] are the five pipeline units — coefficient transformer, perturbation max
//!   unit, envelope tester, binary-depth unit, root solver — each generic over
//!   [`arith::Real`], so the float golden model and the fixed-point hardware model are the
//!   same code.
//! - [`golden`] drives the units over the quadtree and depth trees into a [`frame::Frame`];
//!   [`reference`](mod@reference) is the independent brute-force judge.
//! - [`report`] compares frames and writes the numbers users read.

#![warn(missing_docs)]

pub mod arith;
pub mod bench;
pub mod camera;
pub mod check;
pub mod correlate;
pub mod cost;
pub mod error;
pub mod explore;
pub mod field;
pub mod frame;
pub mod golden;
pub mod hw;
pub mod io;
pub mod pipeline;
pub mod progress;
pub mod reference;
pub mod report;
pub mod scene;
pub mod shell;
pub mod simulate;
pub mod stability;
pub mod synth;
pub mod timing;
pub mod traversal;
pub mod units;
pub mod vectors;

pub use error::Error;
