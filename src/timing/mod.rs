//! The cycle-approximate timing model (docs/hardware.md §Timing model): bounded FIFOs, units
//! with latency, initiation interval and lanes, traversal contexts, one clock; counters
//! gathered by tracers, waveforms as VCD. It schedules the work the functional model
//! recorded and never alters a result.

pub mod bounds;
pub mod charge;
pub mod config;
pub mod fifo;
pub mod report;
pub mod sim;
pub mod trace;
pub mod vcd;

pub use bounds::Bounds;
pub use config::{Discipline, FifoDepths, MemoryConfig, TimingConfig, UnitTiming, UnitsTiming};
pub use report::TimingReport;
pub use sim::{Machine, Run, SimError};

/// CPU time the calling thread has run so far (`CLOCK_THREAD_CPUTIME_ID`; `None` where
/// the platform has no such clock). The timing model runs on one thread, and on a shared
/// virtual machine its wall time also counts the time the host ran someone else
/// (steal): its CPU time is the host time the simulation itself took. (Linux's
/// `/proc/thread-self/schedstat` lags a running thread by up to a scheduler tick, 4 ms
/// here: too coarse for a 10 ms replay.)
#[cfg(unix)]
pub fn thread_cpu() -> Option<std::time::Duration> {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid timespec that the call only writes.
    let ok = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) } == 0;
    ok.then(|| std::time::Duration::new(ts.tv_sec as u64, ts.tv_nsec as u32))
}

/// See the Unix version: no thread CPU clock here.
#[cfg(not(unix))]
pub fn thread_cpu() -> Option<std::time::Duration> {
    None
}
