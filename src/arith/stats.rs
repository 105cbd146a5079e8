//! Per-datapath statistics, named: operations, wraps, saturations, invalid inputs, and the
//! range of the values each datapath had to hold, read from this thread's raw
//! counters (`arith::counters`).
//!
//! A render reads the counters with [`take_all`] (this thread and every rayon worker) or,
//! per task, with [`take`] and [`DatapathStats::merge`]. Merging is sums and min/max, so
//! the totals do not depend on how the work was split over threads.

use super::counters::{Counter, this_thread};
use super::datapath::Datapath;
use super::format::{Format, pow2};
use serde::Serialize;
use std::collections::BTreeMap;

pub use super::counters::{
    FU_ATAN2, FU_RECIP, FU_SQRT, Tally, absorb, function_unit_calls, take_tally,
};

/// What one datapath did.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Counts {
    /// Its format (of the first datapath of that name when several were merged).
    pub format: Format,
    /// Results formed in this datapath (arithmetic, shifts, conversions, constants,
    /// function-unit outputs).
    pub ops: u64,
    /// Results that overflowed and wrapped.
    pub wraps: u64,
    /// Results that overflowed and were clamped (also ±∞ inputs and `1/0`).
    pub saturations: u64,
    /// NaN inputs (converted to 0).
    pub invalid: u64,
    /// The smallest result before overflow handling (after rounding), as the nearest f64.
    pub min: f64,
    /// The largest result before overflow handling (after rounding), as the nearest f64.
    pub max: f64,
}

impl Counts {
    /// Wraps plus saturations.
    pub fn overflows(&self) -> u64 {
        self.wraps + self.saturations
    }

    /// The fewest integer bits (`bits − frac`, sign included when `signed`) that hold
    /// every observed value without overflow, as MATLAB's Fixed-Point Tool proposes them;
    /// `None` for an unsigned proposal when negative values occurred.
    pub fn proposed_int_bits(&self, signed: bool) -> Option<i32> {
        if !signed && self.min < 0.0 {
            return None;
        }
        let lsb = self.format.lsb();
        (-300..=300).find(|&i| {
            let top = if signed { pow2(i - 1) } else { pow2(i) };
            let bottom = if signed { -top } else { 0.0 };
            self.min >= bottom && self.max <= top - lsb
        })
    }

    fn merge(&mut self, o: &Counts) {
        self.ops += o.ops;
        self.wraps += o.wraps;
        self.saturations += o.saturations;
        self.invalid += o.invalid;
        self.min = self.min.min(o.min);
        self.max = self.max.max(o.max);
    }
}

/// Counters of every datapath that formed a result, keyed by datapath name.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct DatapathStats {
    /// Per datapath name.
    pub datapaths: BTreeMap<String, Counts>,
}

impl DatapathStats {
    /// Adds `o` in (sums and min/max: the order of merging does not matter).
    pub fn merge(&mut self, o: &DatapathStats) {
        for (name, c) in &o.datapaths {
            match self.datapaths.get_mut(name) {
                Some(s) => s.merge(c),
                None => {
                    self.datapaths.insert(name.clone(), *c);
                }
            }
        }
    }

    /// The counters of datapath `name`.
    pub fn get(&self, name: &str) -> Option<&Counts> {
        self.datapaths.get(name)
    }

    /// Overflows over all datapaths.
    pub fn overflows(&self) -> u64 {
        self.datapaths.values().map(Counts::overflows).sum()
    }
}

fn collect(table: &[Counter]) -> DatapathStats {
    let mut s = DatapathStats::default();
    for (id, c) in table.iter().enumerate() {
        let ops = c.total_ops();
        if ops == 0 {
            continue;
        }
        let Some(dp) = Datapath::by_id(id as u32) else {
            continue;
        };
        let lsb = dp.format().lsb();
        let (min, max) = c.range();
        let counts = Counts {
            format: dp.format(),
            ops,
            wraps: c.wraps,
            saturations: c.sats,
            invalid: c.invalid,
            min: min as f64 * lsb,
            max: max as f64 * lsb,
        };
        s.merge(&DatapathStats {
            datapaths: BTreeMap::from([(dp.name().to_string(), counts)]),
        });
    }
    s
}

/// This thread's counters, which are then reset.
pub fn take() -> DatapathStats {
    collect(&this_thread(true))
}

/// Resets this thread's counters.
pub fn reset() {
    this_thread(true);
}

/// Takes the counters of this thread and of every thread of the current rayon pool.
pub fn take_all() -> DatapathStats {
    let mut s = take();
    for w in rayon::broadcast(|_| take()) {
        s.merge(&w);
    }
    s
}

/// Resets the counters of this thread and of every thread of the current rayon pool.
pub fn reset_all() {
    reset();
    rayon::broadcast(|_| reset());
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::arith::counters::{FAST, record_fits};
    use crate::arith::fixed::Fx;
    use rayon::prelude::*;

    fn work(dp: Datapath, i: u32) {
        let x = dp.lit(i as f64 * 0.37 - 150.0);
        let _ = x * x + dp.lit(1.0);
    }

    #[test]
    fn totals_do_not_depend_on_the_thread_split() {
        let dp = Datapath::with_format("stats_test_split", Format::signed(16, 4)).unwrap();
        reset();
        (0..1000).for_each(|i| work(dp, i));
        let serial = take();
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let par = pool.install(|| {
                reset_all();
                (0..1000).into_par_iter().for_each(|i| work(dp, i));
                take_all()
            });
            let (a, b) = (
                serial.get("stats_test_split").unwrap(),
                par.get("stats_test_split").unwrap(),
            );
            assert_eq!(a, b, "{threads} threads");
        }
        let c = serial.get("stats_test_split").unwrap();
        assert_eq!(c.ops, 4000);
        assert!(c.wraps > 0 && c.max > 2047.0, "{c:?}");
    }

    /// The `seen` range only skips work: ops, extremes and overflows are those of a
    /// plain fold over the raw results, in and out of the word, in any order.
    #[test]
    fn counts_match_a_plain_fold() {
        let dp = Datapath::with_format("stats_test_fold", Format::signed(8, 2)).unwrap();
        let mut state = 0x2545_f491_4f6c_dd1du64;
        for round in 0..20 {
            reset();
            let n = 50 + round * 37;
            let qs: Vec<i128> = (0..n)
                .map(|_| {
                    state ^= state << 13;
                    state ^= state >> 7;
                    state ^= state << 17;
                    // Mostly inside the word, now and then well outside it.
                    let span = if state.is_multiple_of(9) {
                        600
                    } else {
                        40 + round as i128 * 5
                    };
                    (state >> 20) as i128 % span - span / 3
                })
                .collect();
            for &q in &qs {
                let _ = Fx::from_raw(q, dp);
            }
            let c = *take().get("stats_test_fold").unwrap();
            let lsb = 0.25;
            let outside = qs.iter().filter(|q| !(-128..=127).contains(*q)).count();
            assert_eq!(c.ops, n as u64, "round {round}");
            assert_eq!(c.wraps, outside as u64, "round {round}");
            assert_eq!(
                c.min,
                *qs.iter().min().unwrap() as f64 * lsb,
                "round {round}"
            );
            assert_eq!(
                c.max,
                *qs.iter().max().unwrap() as f64 * lsb,
                "round {round}"
            );
        }
    }

    /// A batch leaves the counters as its results recorded one by one do, on top of
    /// earlier results (inside and outside the range seen so far).
    #[test]
    fn a_batch_is_its_results_one_by_one() {
        let dp = Datapath::with_format("stats_test_batch", Format::signed(16, 4)).unwrap();
        for (earlier, qs) in [(5, vec![-3i64, 7, 2]), (-40, vec![9, 100]), (0, vec![-9])] {
            reset();
            let _ = Fx::from_raw(earlier.into(), dp);
            for &q in &qs {
                let _ = Fx::from_raw(q.into(), dp);
                let _ = dp.lit(q as f64 * 0.0625) + dp.zero();
            }
            let want = take();
            reset();
            let _ = Fx::from_raw(earlier.into(), dp);
            let n = qs.len() as u64;
            let (min, max) = (*qs.iter().min().unwrap(), *qs.iter().max().unwrap());
            record_fits(dp.info().id, [n, 0, n, 2 * n], min.min(0), max.max(0));
            assert_eq!(take(), want, "{qs:?}");
        }
    }

    #[test]
    fn large_ids_are_counted_too() {
        reset();
        // More datapaths than the fast table holds.
        let dps: Vec<_> = (0..FAST + 5)
            .map(|i| {
                Datapath::with_format(&format!("stats_test_many_{i}"), Format::signed(8, 0))
                    .unwrap()
            })
            .collect();
        for d in &dps {
            let _ = Fx::from_raw(3, *d);
        }
        let s = take();
        for i in 0..FAST + 5 {
            assert_eq!(
                s.get(&format!("stats_test_many_{i}")).map(|c| c.ops),
                Some(1)
            );
        }
    }
}
