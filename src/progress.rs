//! Progress of a long job, reported through a callback: the library says which stage it
//! is in and how far through it; the command line decides how to show it (a bar on a
//! terminal, one plain line per stage in a log). Nothing here writes to a terminal.

/// One report of a job's progress.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Event<'a> {
    /// A stage begins: its name, its number (1-based) and how many stages the job has.
    Stage {
        /// What the stage does, e.g. `bit-accurate model`.
        name: &'a str,
        /// 1-based.
        index: usize,
        /// Stages in the job.
        count: usize,
    },
    /// Within the current stage, `done` of `total` units of work (blocks of the frame,
    /// rows, scenes) are finished. May arrive from several threads, not always in order.
    Advance {
        /// Units finished.
        done: u64,
        /// Units in the stage.
        total: u64,
    },
}

/// What receives a job's events: any `Fn(Event)` that may be called from several
/// threads, or a display type of the caller's.
pub trait Sink: Sync {
    /// Take one event.
    fn event(&self, e: Event<'_>);
}

impl<F: Fn(Event<'_>) + Sync> Sink for F {
    fn event(&self, e: Event<'_>) {
        self(e)
    }
}

/// Where a job sends its progress: a callback, or nowhere ([`Progress::NONE`]).
/// Cheap to copy, so every layer of a job can hold one.
#[derive(Clone, Copy, Default)]
pub struct Progress<'a> {
    sink: Option<&'a dyn Sink>,
}

impl std::fmt::Debug for Progress<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(if self.sink.is_some() {
            "Progress(callback)"
        } else {
            "Progress(none)"
        })
    }
}

impl<'a> Progress<'a> {
    /// Reports go nowhere.
    pub const NONE: Progress<'static> = Progress { sink: None };

    /// Reports go to `sink` (called from any thread of the job).
    pub fn new(sink: &'a dyn Sink) -> Self {
        Progress { sink: Some(sink) }
    }

    /// Whether anyone listens (so a job can skip counting work for nobody).
    pub fn is_some(&self) -> bool {
        self.sink.is_some()
    }

    /// Stage `index` of `count` (1-based) named `name` begins.
    pub fn stage(&self, name: &str, index: usize, count: usize) {
        if let Some(f) = self.sink {
            f.event(Event::Stage { name, index, count });
        }
    }

    /// `done` of `total` units of the current stage are finished.
    pub fn advance(&self, done: u64, total: u64) {
        if let Some(f) = self.sink {
            f.event(Event::Advance { done, total });
        }
    }
}

/// Counts finished units of a stage from any thread and reports each to a [`Progress`]
/// (rows of a frame rendered in parallel, blocks of the quadtree).
pub struct Counter<'a> {
    progress: Progress<'a>,
    done: std::sync::atomic::AtomicU64,
    total: u64,
}

impl<'a> Counter<'a> {
    /// A count of `total` units, none finished.
    pub fn new(progress: Progress<'a>, total: u64) -> Self {
        Counter {
            progress,
            done: std::sync::atomic::AtomicU64::new(0),
            total,
        }
    }

    /// One more unit is finished.
    pub fn tick(&self) {
        if self.progress.is_some() {
            let d = self.done.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            self.progress.advance(d + 1, self.total);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    #[test]
    fn events_reach_the_sink_in_order_and_none_drops_them() {
        let seen = Mutex::new(Vec::new());
        let sink = |e: Event<'_>| {
            seen.lock().unwrap().push(match e {
                Event::Stage { name, index, count } => format!("{index}/{count} {name}"),
                Event::Advance { done, total } => format!("{done}/{total}"),
            })
        };
        let p = Progress::new(&sink);
        assert!(p.is_some());
        p.stage("golden model", 1, 2);
        p.advance(3, 4);
        Progress::NONE.stage("lost", 1, 1);
        assert_eq!(*seen.lock().unwrap(), ["1/2 golden model", "3/4"]);
        assert!(!Progress::NONE.is_some());
        seen.lock().unwrap().clear();
        let c = Counter::new(p, 2);
        c.tick();
        c.tick();
        assert_eq!(*seen.lock().unwrap(), ["1/2", "2/2"]);
    }
}
