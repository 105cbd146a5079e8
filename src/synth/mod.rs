//! Synthesis of the reference RTL with Yosys: each unit at a configuration's formats,
//! rounding and overflow modes, pipeline registers, tree and table sizes, reported as
//! cells, area in NAND2-equivalent gates, flip-flop bits and logic depth, and cached on
//! disk so each distinct instance is synthesized once (docs/exploration.md, "Synthesis").
//!
//! [`Shape`] says what an instance is (the RTL parameters and the cost model's
//! variables), [`Synthesizer`] runs Yosys and keeps the results, [`cells`] weighs the
//! generic cells. The calibrated cost model and its fit are [`crate::cost`]'s.

pub mod cells;
pub mod rtl;
pub mod target;
pub mod yosys;

pub use target::{Shape, Target, tree_slots};
pub use yosys::{Netlist, Synthesized, Synthesizer, Yosys, default_cache_dir};

/// `f(0..n)` with up to `jobs` calls at once (each a Yosys process, so plain threads);
/// results in index order, `done` after each call; the first error (by index) is returned.
pub fn parallel<T: Send>(
    jobs: usize,
    n: usize,
    f: impl Fn(usize) -> Result<T, crate::Error> + Sync,
    done: impl Fn() + Sync,
) -> Result<Vec<T>, crate::Error> {
    use std::sync::Mutex;
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    let next = AtomicUsize::new(0);
    let failed = AtomicBool::new(false);
    let slots: Vec<Mutex<Option<Result<T, crate::Error>>>> =
        (0..n).map(|_| Mutex::new(None)).collect();
    std::thread::scope(|s| {
        for _ in 0..jobs.clamp(1, n.max(1)) {
            s.spawn(|| {
                while !failed.load(Ordering::Relaxed) {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= n {
                        break;
                    }
                    let r = f(i);
                    failed.fetch_or(r.is_err(), Ordering::Relaxed);
                    *slots[i].lock().unwrap_or_else(|e| e.into_inner()) = Some(r);
                    done();
                }
            });
        }
    });
    let mut out = Vec::with_capacity(n);
    for s in slots {
        match s.into_inner().unwrap_or_else(|e| e.into_inner()) {
            Some(Ok(v)) => out.push(v),
            Some(Err(e)) => return Err(e),
            None => {}
        }
    }
    Ok(out)
}
