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

/// CPU time the calling thread has run so far (Linux `/proc/thread-self/schedstat`;
/// `None` elsewhere). The timing model runs on one thread, and on a shared virtual
/// machine its wall time also counts the time the host ran someone else (steal): its
/// CPU time is the host time the simulation itself took.
pub fn thread_cpu() -> Option<std::time::Duration> {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse().ok())
        .map(std::time::Duration::from_nanos)
}
