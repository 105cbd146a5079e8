//! The cycle-approximate timing model (HARDWARE.md, Timing model): bounded FIFOs, units
//! with latency, initiation interval and lanes, traversal contexts, one clock; counters
//! gathered by tracers, waveforms as VCD. It schedules the work the functional model
//! recorded and never alters a result.

pub mod config;
pub mod fifo;
pub mod report;
pub mod sim;
pub mod vcd;

pub use config::{FifoDepths, TimingConfig, UnitTiming, UnitsTiming};
pub use report::TimingReport;
pub use sim::{Machine, Run, SimError};
