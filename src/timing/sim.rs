//! The clocked machine: five units linked by bounded FIFOs, traversal contexts with
//! depth-first stacks feeding the CT → PMU → ET loop, one clock that ticks every unit.
//!
//! It replays the work the functional model recorded ([`WorkTree`]): the functional
//! results are computed once, by the same units, so timing decides only *when* — no
//! latency, depth, lane or context count can change a pixel.

use super::config::{TimingConfig, UnitTiming};
use super::fifo::Fifo;
use super::vcd::{Probe, VcdRecorder};
use crate::traversal::{CHILDREN, WorkTree};
use std::collections::VecDeque;

/// The units a scene instantiates, in pipeline order (the perturbation max unit only when
/// some shell has perturbations).
pub const UNIT_NAMES: [&str; 5] = [
    "coefficient_transformer",
    "perturbation_max",
    "envelope_tester",
    "binary_depth",
    "root_solver",
];

/// A tile waiting for the coefficient transformer.
#[derive(Clone, Copy, Debug)]
struct TileRef {
    ctx: u16,
    level: u8,
    tx: u32,
    ty: u32,
}

/// A tile's four children on their way through the PMU and ET.
#[derive(Clone, Copy, Debug)]
struct SetRef {
    tile: TileRef,
    /// Next child the envelope tester has to deliver.
    next: u8,
}

/// A pixel leaf (binary-depth unit, root solver, framebuffer).
#[derive(Clone, Copy, Debug)]
struct PixRef {
    x: u32,
    y: u32,
}

/// Per-unit cycle counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct UnitCounters {
    /// Items accepted.
    pub items: u64,
    /// Operations (the unit's own work measure: quadric transforms, bounds, tests, depth
    /// cells, field evaluations).
    pub ops: u64,
    /// Cycles issuing operations.
    pub busy: u64,
    /// Cycles not issuing because a finished item could not leave (output FIFO full).
    pub stalled: u64,
    /// Cycles not issuing for want of input.
    pub starved: u64,
}

/// One pipelined unit: an issue port busy for `occupancy` cycles per item, and a
/// pipeline of issued items that leave `latency` cycles after their last operation.
#[derive(Debug)]
struct Stage<T> {
    timing: UnitTiming,
    busy_until: u64,
    pipe: VecDeque<(u64, T)>,
    capacity: usize,
    c: UnitCounters,
    /// Items that left the pipeline (for the fast-forward's quiescence check).
    delivered: u64,
    /// How the last cycle was counted: 0 busy, 1 stalled, 2 starved.
    class: u8,
    /// This cycle: issuing, blocked at the output.
    busy_now: bool,
    stall_now: bool,
}

impl<T> Stage<T> {
    fn new(timing: UnitTiming) -> Self {
        let capacity = (timing.latency.div_ceil(timing.interval.max(1)) as usize).max(1) + 1;
        Self {
            timing,
            busy_until: 0,
            pipe: VecDeque::new(),
            capacity,
            c: UnitCounters::default(),
            delivered: 0,
            class: 2,
            busy_now: false,
            stall_now: false,
        }
    }

    /// Deliver finished items while `deliver` accepts them (it returns true when the
    /// head item has fully left).
    #[inline]
    fn drain(&mut self, now: u64, mut deliver: impl FnMut(&mut T) -> bool) {
        self.stall_now = false;
        while let Some((ready, item)) = self.pipe.front_mut() {
            if *ready > now {
                break;
            }
            if deliver(item) {
                self.pipe.pop_front();
                self.delivered += 1;
            } else {
                self.stall_now = true;
                break;
            }
        }
    }

    /// Accept one item from `input` if the issue port is free and the pipeline has room.
    #[inline]
    fn issue<I: Copy>(
        &mut self,
        now: u64,
        input: &mut Fifo<I>,
        ops: impl Fn(&I) -> u32,
        make: impl Fn(I) -> T,
    ) {
        if now >= self.busy_until
            && self.pipe.len() < self.capacity
            && let Some(&item) = input.peek()
        {
            input.pop();
            let n = ops(&item);
            let occ = self.timing.occupancy(n);
            self.busy_until = now + occ;
            self.c.items += 1;
            self.c.ops += n as u64;
            self.pipe
                .push_back((now + occ - 1 + self.timing.latency as u64, make(item)));
        }
        self.busy_now = now < self.busy_until;
        if self.busy_now {
            self.c.busy += 1;
            self.class = 0;
        } else if self.stall_now || self.pipe.len() >= self.capacity {
            self.c.stalled += 1;
            self.class = 1;
        } else {
            self.c.starved += 1;
            self.class = 2;
        }
    }

    fn idle(&self) -> bool {
        self.pipe.is_empty()
    }

    /// The first cycle after `now` at which this unit's behaviour can change by time
    /// alone: its issue port frees, or its oldest pipeline item becomes ready.
    fn next_event(&self, now: u64) -> u64 {
        let mut t = u64::MAX;
        if self.busy_until > now {
            t = self.busy_until;
        }
        if let Some(&(ready, _)) = self.pipe.front()
            && ready > now
        {
            t = t.min(ready);
        }
        t
    }

    /// Count the last cycle's classification `n` more times.
    fn repeat_cycle(&mut self, n: u64) {
        match self.class {
            0 => self.c.busy += n,
            1 => self.c.stalled += n,
            _ => self.c.starved += n,
        }
    }
}

/// A traversal context: one tile in flight at most, and its depth-first stack.
#[derive(Clone, Debug, Default)]
struct Context {
    stack: Vec<TileRef>,
    in_flight: bool,
}

/// What a run measured.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Run {
    /// Cycles for the frame.
    pub cycles: u64,
    /// Counters per unit that exists, by name.
    pub units: Vec<(&'static str, UnitTiming, UnitCounters)>,
    /// Statistics per FIFO that exists, by name.
    pub fifos: Vec<(&'static str, super::fifo::FifoStats)>,
    /// FIFO occupancies sampled every `history_stride` cycles.
    pub history: Vec<Vec<u32>>,
    pub history_stride: u64,
    /// Pixels written to the framebuffer.
    pub pixels_written: u64,
}

/// Why a run could not finish.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SimError {
    #[error("the pipeline made no progress for {0} cycles (deadlock) at cycle {1}")]
    Deadlock(u64, u64),
}

/// The machine for one frame's work.
pub struct Machine<'w> {
    tree: &'w WorkTree,
    has_pmu: bool,
    now: u64,
    contexts: Vec<Context>,
    rr: usize,
    ctx_to_ct: Fifo<TileRef>,
    ct_to_pmu: Fifo<SetRef>,
    pmu_to_et: Fifo<SetRef>,
    et_to_bdu: Fifo<PixRef>,
    bdu_to_rs: Fifo<PixRef>,
    rs_to_fb: Fifo<PixRef>,
    ct: Stage<SetRef>,
    pmu: Stage<SetRef>,
    et: Stage<SetRef>,
    bdu: Stage<PixRef>,
    rs: Stage<PixRef>,
    pixels_written: u64,
    last_progress: u64,
    /// Stack steals between contexts (for the fast-forward's quiescence check).
    steals: u64,
    /// Skip runs of cycles in which nothing but time can change (exact; off only to
    /// check that it is exact).
    fast_forward: bool,
    history: Vec<Vec<u32>>,
    stride: u64,
    vcd: Option<VcdRecorder>,
}

impl<'w> Machine<'w> {
    /// A machine ready to run `tree` with `cfg`; `has_pmu` when some shell has
    /// perturbations (otherwise the unit and its FIFO do not exist).
    pub fn new(tree: &'w WorkTree, cfg: &TimingConfig, has_pmu: bool) -> Self {
        let n = cfg.contexts.max(1) as usize;
        let mut contexts = vec![Context::default(); n];
        let u = &cfg.units;
        let f = &cfg.fifos;
        let mut m = Self {
            tree,
            has_pmu,
            now: 0,
            contexts: Vec::new(),
            rr: 0,
            ctx_to_ct: Fifo::new("ctx_to_ct", f.ctx_to_ct),
            ct_to_pmu: Fifo::new(if has_pmu { "ct_to_pmu" } else { "ct_to_et" }, f.ct_to_pmu),
            pmu_to_et: Fifo::new("pmu_to_et", f.pmu_to_et),
            et_to_bdu: Fifo::new("et_to_bdu", f.et_to_bdu),
            bdu_to_rs: Fifo::new("bdu_to_rs", f.bdu_to_rs),
            rs_to_fb: Fifo::new("rs_to_fb", f.rs_to_fb),
            ct: Stage::new(u.coefficient_transformer),
            pmu: Stage::new(u.perturbation_max),
            et: Stage::new(u.envelope_tester),
            bdu: Stage::new(u.binary_depth),
            rs: Stage::new(u.root_solver),
            pixels_written: 0,
            last_progress: 0,
            steals: 0,
            fast_forward: true,
            history: Vec::new(),
            stride: 1,
            vcd: None,
        };
        if tree.levels == 0 {
            // A 1×1 image: the root is the pixel.
            if tree.pixels.first().is_some_and(|p| p.reached) {
                m.et_to_bdu.push(PixRef { x: 0, y: 0 });
            }
        } else {
            contexts[0].stack.push(TileRef {
                ctx: 0,
                level: 0,
                tx: 0,
                ty: 0,
            });
        }
        m.contexts = contexts;
        m
    }

    /// Tick every cycle instead of skipping quiescent runs: the same [`Run`], slower
    /// (the reference the fast-forward is checked against).
    pub fn cycle_by_cycle(mut self) -> Self {
        self.fast_forward = false;
        self
    }

    /// Record waveforms for cycles in `window`.
    pub fn record_vcd(&mut self, window: std::ops::Range<u64>) {
        self.vcd = Some(VcdRecorder::new(window, self.probe_names()));
    }

    /// The waveform recorder, after a run.
    pub fn take_vcd(&mut self) -> Option<VcdRecorder> {
        self.vcd.take()
    }

    fn probe_names(&self) -> Vec<(String, Probe)> {
        let mut v = Vec::new();
        for name in self.unit_names() {
            for (sig, p) in [
                ("valid", Probe::Bit),
                ("busy", Probe::Bit),
                ("stall", Probe::Bit),
            ] {
                v.push((format!("{name}.{sig}"), p));
            }
        }
        for f in self.fifo_names() {
            v.push((format!("{f}.occupancy"), Probe::Count(8)));
        }
        v
    }

    fn unit_names(&self) -> Vec<&'static str> {
        UNIT_NAMES
            .iter()
            .copied()
            .filter(|n| self.has_pmu || *n != "perturbation_max")
            .collect()
    }

    fn fifo_names(&self) -> Vec<&'static str> {
        let mut v = vec![self.ctx_to_ct.name(), self.ct_to_pmu.name()];
        if self.has_pmu {
            v.push(self.pmu_to_et.name());
        }
        v.extend([
            self.et_to_bdu.name(),
            self.bdu_to_rs.name(),
            self.rs_to_fb.name(),
        ]);
        v
    }

    fn done(&self) -> bool {
        self.contexts
            .iter()
            .all(|c| !c.in_flight && c.stack.is_empty())
            && self.ctx_to_ct.is_empty()
            && self.ct_to_pmu.is_empty()
            && self.pmu_to_et.is_empty()
            && self.et_to_bdu.is_empty()
            && self.bdu_to_rs.is_empty()
            && self.rs_to_fb.is_empty()
            && self.ct.idle()
            && self.pmu.idle()
            && self.et.idle()
            && self.bdu.idle()
            && self.rs.idle()
    }

    /// Run to the end of the frame.
    pub fn run(mut self) -> Result<(Run, Option<VcdRecorder>), SimError> {
        let limit = 10_000_000u64;
        while !self.done() {
            let before = (
                self.ct.c.items + self.pmu.c.items + self.et.c.items + self.bdu.c.items,
                self.rs.c.items,
                self.pixels_written,
                self.et_to_bdu.stats().pushes,
            );
            let events = self.events();
            self.tick();
            let after = (
                self.ct.c.items + self.pmu.c.items + self.et.c.items + self.bdu.c.items,
                self.rs.c.items,
                self.pixels_written,
                self.et_to_bdu.stats().pushes,
            );
            let busy = self.ct.busy_now
                || self.pmu.busy_now
                || self.et.busy_now
                || self.bdu.busy_now
                || self.rs.busy_now;
            let pending = !self.ct.idle()
                || !self.pmu.idle()
                || !self.et.idle()
                || !self.bdu.idle()
                || !self.rs.idle();
            if before != after || busy || pending && !self.any_stalled() {
                self.last_progress = self.now;
                if self.fast_forward && self.events() == events {
                    self.skip_quiescent();
                }
            } else if self.now - self.last_progress > limit {
                return Err(SimError::Deadlock(limit, self.now));
            }
        }
        let mut units = vec![(UNIT_NAMES[0], self.ct.timing, self.ct.c)];
        if self.has_pmu {
            units.push((UNIT_NAMES[1], self.pmu.timing, self.pmu.c));
        }
        units.push((UNIT_NAMES[2], self.et.timing, self.et.c));
        units.push((UNIT_NAMES[3], self.bdu.timing, self.bdu.c));
        units.push((UNIT_NAMES[4], self.rs.timing, self.rs.c));
        let mut fifos = vec![
            (self.ctx_to_ct.name(), self.ctx_to_ct.stats()),
            (self.ct_to_pmu.name(), self.ct_to_pmu.stats()),
        ];
        if self.has_pmu {
            fifos.push((self.pmu_to_et.name(), self.pmu_to_et.stats()));
        }
        fifos.push((self.et_to_bdu.name(), self.et_to_bdu.stats()));
        fifos.push((self.bdu_to_rs.name(), self.bdu_to_rs.stats()));
        fifos.push((self.rs_to_fb.name(), self.rs_to_fb.stats()));
        let vcd = self.vcd.take();
        Ok((
            Run {
                cycles: self.now,
                units,
                fifos,
                history: std::mem::take(&mut self.history),
                history_stride: self.stride,
                pixels_written: self.pixels_written,
            },
            vcd,
        ))
    }

    /// Everything that changes the machine's state (not its statistics) bumps one of
    /// these: pushes, issues, deliveries, steals, framebuffer writes.
    fn events(&self) -> u64 {
        [
            self.ctx_to_ct.stats().pushes,
            self.ct_to_pmu.stats().pushes,
            self.pmu_to_et.stats().pushes,
            self.et_to_bdu.stats().pushes,
            self.bdu_to_rs.stats().pushes,
            self.rs_to_fb.stats().pushes,
            self.ct.c.items + self.ct.delivered,
            self.pmu.c.items + self.pmu.delivered,
            self.et.c.items + self.et.delivered,
            self.bdu.c.items + self.bdu.delivered,
            self.rs.c.items + self.rs.delivered,
            self.steals,
            self.pixels_written,
        ]
        .iter()
        .sum()
    }

    /// The cycle just ticked (`self.now - 1`) changed no state: every following cycle
    /// repeats it exactly (same classifications, same FIFO occupancies, no event) until
    /// time alone frees an issue port or readies a pipeline item. Account those cycles
    /// in one step.
    fn skip_quiescent(&mut self) {
        let t = self.now - 1;
        let mut end = [
            self.ct.next_event(t),
            self.pmu.next_event(t),
            self.et.next_event(t),
            self.bdu.next_event(t),
            self.rs.next_event(t),
        ]
        .into_iter()
        .min()
        .unwrap_or(u64::MAX);
        if end == u64::MAX {
            return;
        }
        if let Some(v) = &self.vcd
            && v.window.start < end
            && v.window.end > self.now
        {
            end = end.min(v.window.start.max(self.now));
        }
        // Cycles `self.now .. end` are skipped.
        if end <= self.now {
            return;
        }
        let n = end - self.now;
        self.ct.repeat_cycle(n);
        if self.has_pmu {
            self.pmu.repeat_cycle(n);
        }
        self.et.repeat_cycle(n);
        self.bdu.repeat_cycle(n);
        self.rs.repeat_cycle(n);
        self.ctx_to_ct.trace(n);
        self.ct_to_pmu.trace(n);
        if self.has_pmu {
            self.pmu_to_et.trace(n);
        }
        self.et_to_bdu.trace(n);
        self.bdu_to_rs.trace(n);
        self.rs_to_fb.trace(n);
        let mut c = self.now.div_ceil(self.stride) * self.stride;
        while c < end {
            self.sample_history();
            c = (c / self.stride + 1) * self.stride;
        }
        self.now = end;
        self.last_progress = end;
    }

    /// One history row of FIFO occupancies (every `stride` cycles; the stride doubles
    /// when the history is full).
    fn sample_history(&mut self) {
        let occ = [
            self.ctx_to_ct.len() as u32,
            self.ct_to_pmu.len() as u32,
            self.pmu_to_et.len() as u32,
            self.et_to_bdu.len() as u32,
            self.bdu_to_rs.len() as u32,
            self.rs_to_fb.len() as u32,
        ];
        let has_pmu = self.has_pmu;
        let row: Vec<u32> = occ
            .iter()
            .enumerate()
            .filter(|&(k, _)| has_pmu || k != 2)
            .map(|(_, &v)| v)
            .collect();
        self.history.push(row);
        if self.history.len() >= 4096 {
            let kept: Vec<Vec<u32>> = self.history.iter().step_by(2).cloned().collect();
            self.history = kept;
            self.stride *= 2;
        }
    }

    fn any_stalled(&self) -> bool {
        self.ct.stall_now
            || self.pmu.stall_now
            || self.et.stall_now
            || self.bdu.stall_now
            || self.rs.stall_now
    }

    /// One clock cycle: the sink, then each unit from the back of the pipeline to the
    /// front (so a slot freed this cycle can be filled this cycle), then dispatch.
    fn tick(&mut self) {
        let now = self.now;
        // Framebuffer: one pixel per cycle.
        if self.rs_to_fb.pop().is_some() {
            self.pixels_written += 1;
        }
        // Root solver.
        {
            let out = &mut self.rs_to_fb;
            self.rs.drain(now, |p| {
                if out.can_push() {
                    out.push(*p);
                    true
                } else {
                    false
                }
            });
        }
        let tree = self.tree;
        let side = 1usize << tree.levels;
        let pix_ops = |p: &PixRef, f: fn(&crate::traversal::PixelWork) -> u32| {
            f(&tree.pixels[p.y as usize * side + p.x as usize])
        };
        self.rs.issue(
            now,
            &mut self.bdu_to_rs,
            |p| pix_ops(p, |w| w.rs_ops),
            |p| p,
        );
        // Binary-depth unit.
        {
            let out = &mut self.bdu_to_rs;
            self.bdu.drain(now, |p| {
                if out.can_push() {
                    out.push(*p);
                    true
                } else {
                    false
                }
            });
        }
        self.bdu.issue(
            now,
            &mut self.et_to_bdu,
            |p| pix_ops(p, |w| w.bdu_ops),
            |p| p,
        );
        // Envelope tester: pixel children to the binary-depth unit, tile children back to
        // their context's stack.
        {
            let levels = tree.levels;
            let out = &mut self.et_to_bdu;
            let contexts = &mut self.contexts;
            self.et.drain(now, |s| {
                let t = s.tile;
                let l = t.level as usize;
                let w = tree.tiles[l][(t.ty as usize) * (1usize << l) + t.tx as usize];
                let child_level = t.level as u32 + 1;
                while s.next < 4 {
                    let k = s.next as usize;
                    if w.survivors & (1 << k) != 0 && child_level == levels {
                        if !out.can_push() {
                            return false;
                        }
                        let (i, j) = CHILDREN[k];
                        out.push(PixRef {
                            x: 2 * t.tx + (i > 0) as u32,
                            y: 2 * t.ty + (j < 0) as u32,
                        });
                    }
                    s.next += 1;
                }
                let ctx = &mut contexts[t.ctx as usize];
                if child_level < levels {
                    for k in (0..4).rev() {
                        if w.survivors & (1 << k) != 0 {
                            let (i, j) = CHILDREN[k];
                            ctx.stack.push(TileRef {
                                ctx: t.ctx,
                                level: child_level as u8,
                                tx: 2 * t.tx + (i > 0) as u32,
                                ty: 2 * t.ty + (j < 0) as u32,
                            });
                        }
                    }
                }
                ctx.in_flight = false;
                true
            });
        }
        let tile_ops = |s: &SetRef, f: fn(&crate::traversal::TileWork) -> u32| {
            let l = s.tile.level as usize;
            f(&tree.tiles[l][(s.tile.ty as usize) * (1usize << l) + s.tile.tx as usize])
        };
        if self.has_pmu {
            self.et.issue(
                now,
                &mut self.pmu_to_et,
                |s| tile_ops(s, |w| w.et_ops),
                |s| s,
            );
            let out = &mut self.pmu_to_et;
            self.pmu.drain(now, |s| {
                if out.can_push() {
                    out.push(*s);
                    true
                } else {
                    false
                }
            });
            self.pmu.issue(
                now,
                &mut self.ct_to_pmu,
                |s| tile_ops(s, |w| w.pmu_ops),
                |s| s,
            );
        } else {
            self.et.issue(
                now,
                &mut self.ct_to_pmu,
                |s| tile_ops(s, |w| w.et_ops),
                |s| s,
            );
        }
        // Coefficient transformer.
        {
            let out = &mut self.ct_to_pmu;
            self.ct.drain(now, |s| {
                if out.can_push() {
                    out.push(*s);
                    true
                } else {
                    false
                }
            });
        }
        self.ct.issue(
            now,
            &mut self.ctx_to_ct,
            |t| {
                let l = t.level as usize;
                tree.tiles[l][(t.ty as usize) * (1usize << l) + t.tx as usize].ct_ops
            },
            |t| SetRef { tile: t, next: 0 },
        );
        self.dispatch();
        self.trace();
        self.now += 1;
    }

    /// One context issues its next tile; an idle context first steals the oldest tile of
    /// another context's stack.
    fn dispatch(&mut self) {
        let n = self.contexts.len();
        // Round-robin indices without a division per step.
        let wrap = |i: usize| if i >= n { i - n } else { i };
        for k in 0..n {
            let i = wrap(self.rr + k);
            if self.contexts[i].in_flight || !self.contexts[i].stack.is_empty() {
                continue;
            }
            for d in 1..n {
                let j = wrap(i + d);
                let need = if self.contexts[j].in_flight { 1 } else { 2 };
                if self.contexts[j].stack.len() >= need {
                    let mut t = self.contexts[j].stack.remove(0);
                    self.steals += 1;
                    t.ctx = i as u16;
                    self.contexts[i].stack.push(t);
                    break;
                }
            }
            break;
        }
        if !self.ctx_to_ct.can_push() {
            return;
        }
        for k in 0..n {
            let i = wrap(self.rr + k);
            let c = &mut self.contexts[i];
            if !c.in_flight
                && let Some(mut t) = c.stack.pop()
            {
                t.ctx = i as u16;
                c.in_flight = true;
                self.ctx_to_ct.push(t);
                self.rr = wrap(i + 1);
                return;
            }
        }
    }

    fn trace(&mut self) {
        let has_pmu = self.has_pmu;
        let occ = [
            self.ctx_to_ct.len() as u32,
            self.ct_to_pmu.len() as u32,
            self.pmu_to_et.len() as u32,
            self.et_to_bdu.len() as u32,
            self.bdu_to_rs.len() as u32,
            self.rs_to_fb.len() as u32,
        ];
        self.ctx_to_ct.trace(1);
        self.ct_to_pmu.trace(1);
        if has_pmu {
            self.pmu_to_et.trace(1);
        }
        self.et_to_bdu.trace(1);
        self.bdu_to_rs.trace(1);
        self.rs_to_fb.trace(1);
        // The stride is a power of two.
        if self.now & (self.stride - 1) == 0 {
            self.sample_history();
        }
        if let Some(v) = self.vcd.as_mut()
            && v.window.contains(&self.now)
        {
            let mut vals = Vec::with_capacity(24);
            let stages: [(&Stage<SetRef>, bool); 3] = [
                (&self.ct, !self.ctx_to_ct.is_empty()),
                (&self.pmu, !self.ct_to_pmu.is_empty()),
                (
                    &self.et,
                    if has_pmu {
                        !self.pmu_to_et.is_empty()
                    } else {
                        !self.ct_to_pmu.is_empty()
                    },
                ),
            ];
            for (k, (s, valid)) in stages.iter().enumerate() {
                if k == 1 && !has_pmu {
                    continue;
                }
                vals.extend([*valid as u64, s.busy_now as u64, s.stall_now as u64]);
            }
            for (s, valid) in [
                (&self.bdu, !self.et_to_bdu.is_empty()),
                (&self.rs, !self.bdu_to_rs.is_empty()),
            ] {
                vals.extend([valid as u64, s.busy_now as u64, s.stall_now as u64]);
            }
            for (k, &o) in occ.iter().enumerate() {
                if k == 2 && !has_pmu {
                    continue;
                }
                vals.push(o as u64);
            }
            v.sample(self.now, &vals);
        }
    }
}
