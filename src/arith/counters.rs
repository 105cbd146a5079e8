//! The raw per-datapath counters, by datapath id: operations by class, wraps,
//! saturations, invalid inputs, and the range of the values each datapath had to hold.
//!
//! Counting happens in a thread-local table (no atomics in inner loops); every
//! operation of [`super::fixed`] and every batch of [`super::batch`] records here.
//! [`super::stats`] turns the table into named reports.

use std::cell::{RefCell, UnsafeCell};
use std::sync::atomic::{AtomicUsize, Ordering};

/// One datapath's raw counters; `min`/`max` are at the datapath's own LSB.
///
/// The hot part comes first, in one cache line: results that fitted a word held in an
/// `i64` (every format but unsigned 64-bit) count in `ops` by operation class and in
/// `fit_min`/`fit_max`; the rest (overflows, invalid inputs, unsigned 64-bit words) in
/// the `i128` fields. Classes split the count over independent memory words, so
/// back-to-back operations of one datapath do not wait on each other's increment; the
/// totals are their sum.
///
/// `seen_lo`/`seen_len` are `fit_min..=fit_max` as one unsigned range check (empty while
/// `seen_len` is 0): a result inside it fits the word (both ends did) and changes no
/// extreme, so [`count_seen`] only counts it; the format's range check and the min/max
/// update run only for a result outside it, which is rare.
#[derive(Clone, Copy)]
#[repr(C, align(64))]
pub(crate) struct Counter {
    ops: [u64; CLASSES],
    seen_lo: i64,
    seen_len: u64,
    fit_min: i64,
    fit_max: i64,
    pub(crate) wraps: u64,
    pub(crate) sats: u64,
    pub(crate) invalid: u64,
    min: i128,
    max: i128,
}

/// Operation classes for [`record_fit`]: additions and subtractions.
pub(crate) const ADD: usize = 0;
/// Products.
pub(crate) const MUL: usize = 1;
/// Constants and zeros.
pub(crate) const CONST: usize = 2;
/// Everything else (shifts, conversions, function units, negations).
pub(crate) const OTHER: usize = 3;
pub(crate) const CLASSES: usize = 4;

const EMPTY: Counter = Counter {
    ops: [0; CLASSES],
    seen_lo: 0,
    seen_len: 0,
    fit_min: i64::MAX,
    fit_max: i64::MIN,
    wraps: 0,
    sats: 0,
    invalid: 0,
    min: i128::MAX,
    max: i128::MIN,
};

/// `min..=max` as one unsigned range check `lo + [0, len)`: `x` lies inside exactly when
/// `x.wrapping_sub(lo) as u64 < len`. Empty (`len` 0) when `min > max` (nothing seen),
/// and also when the range is all 2^64 words, which only costs speed.
#[inline]
pub(super) fn seen_range(min: i64, max: i64) -> (i64, u64) {
    if min <= max {
        (min, (max.wrapping_sub(min) as u64).wrapping_add(1))
    } else {
        (min, 0)
    }
}

impl Counter {
    pub(crate) fn total_ops(&self) -> u64 {
        self.ops.iter().sum()
    }

    /// `seen_lo`/`seen_len` from `fit_min`/`fit_max` (see [`seen_range`]).
    #[inline]
    fn reseen(&mut self) {
        (self.seen_lo, self.seen_len) = seen_range(self.fit_min, self.fit_max);
    }

    /// The smallest and largest result over both kinds of record.
    pub(crate) fn range(&self) -> (i128, i128) {
        if self.fit_min <= self.fit_max {
            (
                self.min.min(self.fit_min as i128),
                self.max.max(self.fit_max as i128),
            )
        } else {
            (self.min, self.max)
        }
    }
}

/// How many datapath ids have been handed out ([`register`]): every id a thread has
/// counted lies below it.
static REGISTERED: AtomicUsize = AtomicUsize::new(0);

/// Notes that ids `0..n` exist (the datapath registry calls it as it grows).
pub(crate) fn register(n: usize) {
    REGISTERED.store(n, Ordering::Release);
}

/// The number of datapath ids handed out so far.
#[inline]
pub(crate) fn registered() -> usize {
    REGISTERED.load(Ordering::Acquire)
}

/// Datapaths with ids below this count in a fixed array (no destructor, so the
/// thread-local costs one offset); the rest in a growable table.
pub(crate) const FAST: usize = 128;

thread_local! {
    // Not a `RefCell`: every access is one of the short, non-reentrant closures below,
    // and the borrow flag's check and update cost as much as the count itself. The last
    // entry is a sentinel the ids from `FAST` on share in [`count_seen`]: its `seen`
    // range stays empty (they are recorded in `MORE`), so they always take the slow path.
    static TABLE: UnsafeCell<[Counter; FAST + 1]> = const { UnsafeCell::new([EMPTY; FAST + 1]) };
    static MORE: RefCell<Vec<Counter>> = const { RefCell::new(Vec::new()) };
}

#[inline]
fn with(id: u32, f: impl FnOnce(&mut Counter)) {
    let i = id as usize;
    if i < FAST {
        // SAFETY: the table is this thread's; `f` only updates one counter and calls
        // nothing that touches the table, so no other reference to it exists meanwhile.
        TABLE.with(|t| f(unsafe { &mut (*t.get())[i] }));
    } else {
        with_more(i - FAST, f);
    }
}

#[cold]
fn with_more(i: usize, f: impl FnOnce(&mut Counter)) {
    MORE.with(|t| {
        let mut t = t.borrow_mut();
        if i >= t.len() {
            t.resize(i + 1, EMPTY);
        }
        f(&mut t[i]);
    });
}

/// This thread's counters, in id order (ids up to the last one made, at least).
pub(crate) fn this_thread(reset: bool) -> Vec<Counter> {
    let more = MORE.with(|t| !t.borrow().is_empty());
    // Only ids already made can have counted: the rest of the table is untouched.
    let n = if more { FAST } else { registered().min(FAST) };
    let mut v: Vec<Counter> = TABLE.with(|t| {
        // SAFETY: as in `with`: no other reference to this thread's table is live.
        let t = unsafe { &mut *t.get() };
        let v = t[..n].to_vec();
        if reset {
            t[..n].fill(EMPTY);
        }
        v
    });
    if more {
        MORE.with(|t| {
            let mut t = t.borrow_mut();
            v.extend_from_slice(&t);
            if reset {
                t.clear();
            }
        });
    }
    v
}

/// Counts a result `q` of class `class` if it lies within the range of results that
/// already fitted (so it fits too and changes no extreme); `false` (nothing counted)
/// otherwise, when the caller checks the format's range and calls [`record_fit`] or
/// records the overflow.
/// `slot` is the datapath's [`Slot`].
#[inline(always)]
pub(crate) fn count_seen(slot: Slot, q: i64, class: usize) -> bool {
    // SAFETY: as in `with`; `slot` is a byte offset of an entry of the table (`Slot` is
    // only made by `Slot::of`).
    let c = unsafe { &mut *(table_base().add(slot.0) as *mut Counter) };
    let inside = (q.wrapping_sub(c.seen_lo) as u64) < c.seen_len;
    if inside {
        c.ops[class] += 1;
    }
    inside
}

/// This thread's fixed table. A closure that returns only the address keeps
/// `LocalKey::with` small enough to be inlined at every count: one that did the count
/// itself was left out of line in large units (a call and an indirect call per result).
#[inline(always)]
fn table_base() -> *mut u8 {
    TABLE.with(|t| t.get() as *mut u8)
}

/// Where [`count_seen`] finds a datapath's counter: the byte offset of its entry in the
/// fixed table, or of the sentinel for ids from `FAST` on (precomputed per datapath, so
/// the count needs no bounds check and no multiply).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Slot(usize);

impl Slot {
    /// The slot of datapath `id`.
    pub(crate) fn of(id: u32) -> Self {
        Slot((id as usize).min(FAST) * std::mem::size_of::<Counter>())
    }
}

/// A result `q` (raw, before overflow handling) that fitted a word held in an `i64`,
/// formed by an operation of class `class`, outside the range [`count_seen`] takes.
#[cold]
#[inline(never)]
pub(crate) fn record_fit(id: u32, q: i64, class: usize) {
    let i = id as usize;
    if i < FAST {
        // SAFETY: as in `with`.
        TABLE.with(|t| fit_into(unsafe { &mut (*t.get())[i] }, q, class));
    } else {
        record_fit_more(i - FAST, q, class);
    }
}

fn record_fit_more(i: usize, q: i64, class: usize) {
    with_more(i, move |c| fit_into(c, q, class));
}

#[inline(always)]
fn fit_into(c: &mut Counter, q: i64, class: usize) {
    c.ops[class] += 1;
    c.fit_min = c.fit_min.min(q);
    c.fit_max = c.fit_max.max(q);
    c.reseen();
}

/// Results that all fitted a word held in an `i64`: `ops[c]` of class `c`, the least
/// `min` and the greatest `max`. Leaves the counter as recording each one by
/// [`count_seen`] and [`record_fit`] would (counts added, extremes and the seen range
/// widened), for a kernel that ran a datapath's operations on its raw words.
pub(crate) fn record_fits(id: u32, ops: [u64; CLASSES], min: i64, max: i64) {
    with(id, |c| {
        for (d, n) in c.ops.iter_mut().zip(ops) {
            *d += n;
        }
        c.fit_min = c.fit_min.min(min);
        c.fit_max = c.fit_max.max(max);
        c.reseen();
    });
}

/// The smallest and largest result that fitted datapath `id` on this thread so far
/// (`(i64::MAX, i64::MIN)` before the first): where a batch starts its extremes, so that
/// its results within them need no update.
pub(crate) fn fit_range(id: u32) -> (i64, i64) {
    let mut r = (i64::MAX, i64::MIN);
    with(id, |c| r = (c.fit_min, c.fit_max));
    r
}

/// A result `q` (raw, before overflow handling) that fitted an unsigned 64-bit word.
#[cold]
pub(crate) fn record(id: u32, q: i128) {
    with(id, |c| {
        c.ops[OTHER] += 1;
        c.min = c.min.min(q);
        c.max = c.max.max(q);
    });
}

/// A result `q` (raw, before overflow handling) that did not fit; `sat` when clamped.
#[cold]
pub(crate) fn record_overflow(id: u32, q: i128, sat: bool) {
    with(id, |c| {
        c.ops[OTHER] += 1;
        if sat {
            c.sats += 1;
        } else {
            c.wraps += 1;
        }
        c.min = c.min.min(q);
        c.max = c.max.max(q);
    });
}

/// A NaN converted into the datapath (it becomes 0).
#[cold]
pub(crate) fn record_invalid(id: u32) {
    with(id, |c| {
        c.ops[OTHER] += 1;
        c.invalid += 1;
        c.min = c.min.min(0);
        c.max = c.max.max(0);
    });
}

/// Function units by their index in [`function_unit_calls`]: the reciprocal (also
/// division), the (reciprocal) square root, and CORDIC `atan2`.
pub const FU_RECIP: usize = 0;
/// See [`FU_RECIP`].
pub const FU_SQRT: usize = 1;
/// See [`FU_RECIP`].
pub const FU_ATAN2: usize = 2;

thread_local! {
    /// Calls of each function unit on this thread (fixed point only), for the timing
    /// model's work record: a count beside the datapath counters, never reset, read as
    /// differences around a unit call ([`function_unit_calls`]).
    static FU_CALLS: std::cell::Cell<[u64; 3]> = const { std::cell::Cell::new([0; 3]) };
}

/// Counts one call of function unit `k` ([`FU_RECIP`], [`FU_SQRT`], [`FU_ATAN2`]).
#[inline(always)]
pub(crate) fn count_function_unit(k: usize) {
    FU_CALLS.with(|c| {
        let mut v = c.get();
        v[k] += 1;
        c.set(v);
    });
}

/// Counts `n[k]` calls of each function unit `k` at once (a committed batch's).
#[inline]
pub(crate) fn count_function_units(n: [u64; 3]) {
    FU_CALLS.with(|c| {
        let v = c.get();
        c.set(std::array::from_fn(|k| v[k] + n[k]));
    });
}

/// The function-unit calls this thread has made so far, by [`FU_RECIP`] … index: a
/// caller takes the difference around the work it wants counted (the root solver around
/// one ray). Changes no result.
pub fn function_unit_calls() -> [u64; 3] {
    FU_CALLS.with(|c| c.get())
}

/// One task's raw counters, carried from the worker thread that ran the task to the
/// thread that collects the render: a render that brackets its tasks with [`take_tally`]
/// and [`absorb`] counts its own work only, whatever else shares the rayon pool (other
/// renders in the same process, tests running side by side).
pub struct Tally(Vec<Counter>);

/// Takes (and resets) this thread's raw counters.
pub fn take_tally() -> Tally {
    Tally(this_thread(true))
}

/// Adds a [`Tally`] into this thread's counters (sums and min/max).
pub fn absorb(t: &Tally) {
    for (id, c) in t.0.iter().enumerate() {
        if c.total_ops() == 0 {
            continue;
        }
        with(id as u32, |d| {
            for (d, c) in d.ops.iter_mut().zip(c.ops) {
                *d += c;
            }
            d.fit_min = d.fit_min.min(c.fit_min);
            d.fit_max = d.fit_max.max(c.fit_max);
            d.reseen();
            d.wraps += c.wraps;
            d.sats += c.sats;
            d.invalid += c.invalid;
            d.min = d.min.min(c.min);
            d.max = d.max.max(c.max);
        });
    }
}
