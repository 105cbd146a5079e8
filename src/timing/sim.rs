//! The clocked machine: five units linked by bounded FIFOs, traversal contexts with
//! depth-first stacks feeding the CT → PMU → ET loop, one clock.
//!
//! It replays the work the functional model recorded ([`WorkTree`]): the functional
//! results are computed once, by the same units, so timing decides only *when* — no
//! latency, depth, lane or context count can change a pixel.
//!
//! The clock is event driven. Each part of the machine (the framebuffer, each unit, the
//! contexts' dispatch) keeps the next cycle at which it can act: its issue port frees,
//! its oldest result becomes ready, or a neighbour pushed into its input or made room in
//! its output. A cycle is simulated only if some part can act in it, and only those parts
//! act; every other cycle repeats the one before it, and the counters that see it (unit
//! busy / stalled / starved, FIFO occupancy) are accounted when the part next acts. The
//! parts act in the same order as when every cycle ticks every part (the sink, then the
//! units from the back of the pipeline to the front, so that a slot freed this cycle is
//! filled this cycle, then dispatch), and a part that acts without cause changes
//! nothing, so [`Machine::cycle_by_cycle`], which makes every part act every cycle, gives
//! the same [`Run`]: it is the reference the event-driven clock is tested against.

use super::config::{TimingConfig, UnitTiming};
use super::fifo::{Fifo, FifoStats, Ring};
use super::vcd::{Probe, VcdRecorder};
use crate::pipeline::{CHILDREN, LinkId, UnitId, WorkTree, child_position};

/// Most rows of the FIFO occupancy history before its stride doubles.
const HISTORY_ROWS: usize = 4096;

/// The parts of the machine by index: the units by their place in pipeline order
/// ([`UnitId::index`]), then the framebuffer and the contexts' dispatch.
const CT: usize = UnitId::CoefficientTransformer.index();
const PMU: usize = UnitId::PerturbationMax.index();
const ET: usize = UnitId::EnvelopeTester.index();
const BDU: usize = UnitId::BinaryDepth.index();
const RS: usize = UnitId::RootSolver.index();
/// The two parts that are not units, after the units in the wake table.
const FB: usize = 5;
const DISPATCH: usize = 6;

/// The links by their place in pipeline order ([`LinkId::index`]), each as `(producer,
/// consumer)`; the link after the coefficient transformer feeds the envelope tester when
/// there is no perturbation max unit.
const LINKS: [(usize, usize); 6] = [
    (DISPATCH, CT),
    (CT, PMU),
    (PMU, ET),
    (ET, BDU),
    (BDU, RS),
    (RS, FB),
];
const CTX_TO_CT: usize = LinkId::CtxToCt.index();
const CT_TO_PMU: usize = LinkId::CtToPmu.index();
const PMU_TO_ET: usize = LinkId::PmuToEt.index();
const ET_TO_BDU: usize = LinkId::EtToBdu.index();
const BDU_TO_RS: usize = LinkId::BduToRs.index();
const RS_TO_FB: usize = LinkId::RsToFb.index();

/// The link unit `k` reads (`p`: the perturbation max unit exists).
const fn input_of(k: usize, p: bool) -> usize {
    match k {
        CT => CTX_TO_CT,
        PMU => CT_TO_PMU,
        ET if p => PMU_TO_ET,
        ET => CT_TO_PMU,
        BDU => ET_TO_BDU,
        _ => BDU_TO_RS,
    }
}

/// The link unit `k` writes.
const fn output_of(k: usize) -> usize {
    match k {
        CT => CT_TO_PMU,
        PMU => PMU_TO_ET,
        ET => ET_TO_BDU,
        BDU => BDU_TO_RS,
        _ => RS_TO_FB,
    }
}

/// The part reading link `l` (the coefficient transformer's output feeds the envelope
/// tester when there is no perturbation max unit).
const fn consumer_of(l: usize, p: bool) -> usize {
    if l == CT_TO_PMU && !p { ET } else { LINKS[l].1 }
}

/// Work in flight: a tile (its context, level and position; through the PMU and ET it
/// stands for its four children, `next` the next child the envelope tester has to
/// deliver) or a pixel leaf (`x`, `y`). The first unit to take it reads its record from
/// the work tree once and carries what the later units need (`ops`: their operation
/// counts; the survivors for the envelope tester).
#[derive(Clone, Copy, Debug, Default)]
struct Item {
    ctx: u16,
    level: u8,
    next: u8,
    survivors: u8,
    x: u32,
    y: u32,
    /// PMU and ET operations of a tile; root-solver operations of a pixel (index 0).
    ops: [u32; 2],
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

/// How a unit spent a cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Class {
    Busy,
    Stalled,
    Starved,
}

/// One pipelined unit: an issue port busy for `occupancy` cycles per item, and a
/// pipeline of issued items that leave `latency` cycles after their last operation.
#[derive(Debug)]
struct Stage {
    timing: UnitTiming,
    /// The link it reads (for the waveform's valid bit).
    input: usize,
    busy_until: u64,
    pipe: Ring<(u64, Item)>,
    /// The cycle the oldest result in `pipe` is ready (`u64::MAX`: none), kept so that
    /// the checks for a result due read no ring slot.
    head_ready: u64,
    capacity: usize,
    /// `log2(lanes)` when the lane count is a power of two (no division per issue).
    lane_shift: Option<u32>,
    c: UnitCounters,
    /// How the cycles from `class_since` on are counted (until the unit next acts).
    class: Class,
    class_since: u64,
    /// At the unit's last cycle: issuing, blocked at the output.
    busy_now: bool,
    stall_now: bool,
}

impl Stage {
    fn new(timing: UnitTiming, input: usize) -> Self {
        let capacity = (timing.latency.div_ceil(timing.interval.max(1)) as usize).max(1) + 1;
        Self {
            timing,
            input,
            busy_until: 0,
            pipe: Ring::new(capacity),
            head_ready: u64::MAX,
            capacity,
            lane_shift: timing
                .lanes
                .max(1)
                .is_power_of_two()
                .then(|| timing.lanes.max(1).trailing_zeros()),
            c: UnitCounters::default(),
            class: Class::Starved,
            class_since: 0,
            busy_now: false,
            stall_now: false,
        }
    }

    /// [`UnitTiming::occupancy`], without a division for power-of-two lane counts.
    #[inline]
    fn occupancy(&self, ops: u32) -> u64 {
        match self.lane_shift {
            Some(s) => {
                let n = ops.max(1) as u64;
                ((n + (1 << s) - 1) >> s) * self.timing.interval.max(1) as u64
            }
            None => self.timing.occupancy(ops),
        }
    }

    /// Count the cycles before `now` since the unit last acted; they repeat its class.
    #[inline]
    fn settle(&mut self, now: u64) {
        let n = now - self.class_since;
        self.class_since = now;
        match self.class {
            // Past the port's free cycle only when it was not woken there (its input was
            // empty and nothing else was due): starved from then on.
            Class::Busy if now > self.busy_until => {
                self.c.starved += now - self.busy_until;
                self.c.busy += n - (now - self.busy_until);
            }
            Class::Busy => self.c.busy += n,
            Class::Stalled => self.c.stalled += n,
            Class::Starved => self.c.starved += n,
        }
    }

    /// Classify cycle `now` after the unit acted in it, and the next cycle at which it
    /// can act by time alone (its port frees or its oldest result becomes ready). A port
    /// that frees while the input is empty and nothing else is due wakes nothing: the
    /// unit only turns starved there ([`Stage::settle`]), and a producer pushing into the
    /// input wakes it ([`Stage::wake_for_input`]).
    #[inline]
    fn classify(&mut self, now: u64, input_empty: bool) -> u64 {
        self.busy_now = now < self.busy_until;
        self.class = if self.busy_now {
            Class::Busy
        } else if self.stall_now || self.pipe.len() >= self.capacity {
            Class::Stalled
        } else {
            Class::Starved
        };
        let lazy = input_empty && !self.stall_now && self.pipe.len() < self.capacity;
        let mut wake = if self.busy_now && !lazy {
            self.busy_until
        } else {
            u64::MAX
        };
        if self.head_ready != u64::MAX {
            if self.head_ready > now {
                wake = wake.min(self.head_ready);
            } else if !self.stall_now {
                // Issued this cycle with no latency: it leaves next cycle.
                wake = wake.min(now + 1);
            }
            // A blocked result waits for its consumer to make room (a wake from outside).
        }
        wake
    }

    /// Issue `item` into the pipeline, its result ready at cycle `ready`.
    #[inline(always)]
    fn pipe_push(&mut self, ready: u64, item: Item) {
        if self.pipe.is_empty() {
            self.head_ready = ready;
        }
        self.pipe.push_back((ready, item));
    }

    /// The oldest result, leaving the pipeline.
    #[inline(always)]
    fn pipe_pop(&mut self) -> Option<Item> {
        let (_, item) = self.pipe.pop_front()?;
        self.head_ready = self.pipe.front().map_or(u64::MAX, |e| e.0);
        Some(item)
    }

    /// The cycle at which an item pushed into the input at cycle `c` can be taken, if the
    /// unit has room for it (a full pipeline wakes the unit by itself).
    #[inline]
    fn wake_for_input(&self, c: u64) -> Option<u64> {
        (self.pipe.len() < self.capacity).then(|| self.busy_until.max(c + 1))
    }
}

/// A traversal context: one tile in flight at most, and its depth-first stack.
#[derive(Clone, Debug, Default)]
struct Context {
    stack: Vec<Item>,
    in_flight: bool,
}

/// What a run measured.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Run {
    /// Cycles for the frame.
    pub cycles: u64,
    /// Counters per unit that exists, in pipeline order.
    pub units: Vec<(UnitId, UnitTiming, UnitCounters)>,
    /// Statistics per FIFO that exists, by name.
    pub fifos: Vec<(&'static str, FifoStats)>,
    /// FIFO occupancies sampled every `history_stride` cycles.
    pub history: Vec<Vec<u32>>,
    pub history_stride: u64,
    /// Pixels written to the framebuffer.
    pub pixels_written: u64,
}

/// Why a run could not finish.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SimError {
    #[error("the pipeline can make no further progress (deadlock) at cycle {0}")]
    Deadlock(u64),
}

/// The machine for one frame's work.
pub struct Machine<'w> {
    tree: &'w WorkTree,
    /// The first cycle not simulated yet.
    now: u64,
    contexts: Vec<Context>,
    /// Contexts without a tile in flight (dispatch has nothing to do when there is none).
    idle: usize,
    rr: usize,
    /// Links by index ([`LINKS`]).
    fifos: [Fifo<Item>; 6],
    /// Units by index ([`UnitId::index`]).
    stages: [Stage; 5],
    /// The units that exist, in pipeline order, and the links that exist.
    units: Vec<usize>,
    links: Vec<usize>,
    /// The perturbation max unit exists.
    has_pmu: bool,
    /// Per part (units, then [`FB`] and [`DISPATCH`]): the next cycle at which it can
    /// act (`u64::MAX`: not until a neighbour wakes it).
    wake: [u64; 7],
    pixels_written: u64,
    /// Tiles not yet through the envelope tester plus pixels not yet written.
    work_left: u64,
    /// Simulate only the cycles and parts that can act (exact; off only to check that it
    /// is exact).
    event_driven: bool,
    /// History rows, the occupancies of all six links (those that exist are picked at the
    /// end), at most [`HISTORY_ROWS`].
    history: Vec<[u32; 6]>,
    /// History stride minus one (the stride is a power of two).
    stride_mask: u64,
    /// The first multiple of the stride not sampled yet.
    next_sample: u64,
    vcd: Option<VcdRecorder>,
}

impl<'w> Machine<'w> {
    /// A machine ready to run `tree` with `cfg`; `has_pmu` when some shell has
    /// perturbations (otherwise the unit and its FIFO do not exist).
    pub fn new(tree: &'w WorkTree, cfg: &TimingConfig, has_pmu: bool) -> Self {
        let fifos = LinkId::ALL.map(|l| Fifo::new(l.name_in(has_pmu), cfg.fifos.get(l)));
        let mut m = Self {
            tree,
            now: 0,
            contexts: vec![Context::default(); cfg.contexts.max(1) as usize],
            idle: cfg.contexts.max(1) as usize,
            rr: 0,
            fifos,
            stages: UnitId::ALL.map(|u| Stage::new(cfg.units.get(u), input_of(u.index(), has_pmu))),
            units: (0..5).filter(|&k| has_pmu || k != PMU).collect(),
            links: (0..6).filter(|&k| has_pmu || k != PMU_TO_ET).collect(),
            has_pmu,
            wake: [u64::MAX; 7],
            pixels_written: 0,
            work_left: 0,
            event_driven: true,
            history: Vec::with_capacity(HISTORY_ROWS),
            stride_mask: 0,
            next_sample: 0,
            vcd: None,
        };
        if tree.levels == 0 {
            // A 1×1 image: the root is the pixel.
            if tree.pixels.first().is_some_and(|p| p.reached) {
                m.fifos[ET_TO_BDU].push(Item::default(), 0);
                m.work_left = 1;
                m.wake[BDU] = 0;
            }
        } else {
            m.contexts[0].stack.push(Item::default());
            m.work_left = 1;
            m.wake[DISPATCH] = 0;
        }
        m
    }

    /// Let every part act in every cycle instead of only those that can: the same
    /// [`Run`], slower (the reference the event-driven clock is checked against).
    pub fn cycle_by_cycle(mut self) -> Self {
        self.event_driven = false;
        self
    }

    /// Record waveforms for cycles in `window`.
    pub fn record_vcd(&mut self, window: std::ops::Range<u64>) {
        self.vcd = Some(VcdRecorder::new(window, self.probe_names()));
    }

    fn probe_names(&self) -> Vec<(String, Probe)> {
        let mut v = Vec::new();
        for &k in &self.units {
            for (sig, p) in [
                ("valid", Probe::Bit),
                ("busy", Probe::Bit),
                ("stall", Probe::Bit),
            ] {
                v.push((format!("{}.{sig}", UnitId::ALL[k].name()), p));
            }
        }
        for &l in &self.links {
            v.push((
                format!("{}.occupancy", self.fifos[l].name()),
                Probe::Count(8),
            ));
        }
        v
    }

    /// Run to the end of the frame.
    pub fn run(self) -> Result<(Run, Option<VcdRecorder>), SimError> {
        // The links and neighbours of each unit are constants of the monomorphised steps.
        if self.has_pmu {
            self.run_with::<true>()
        } else {
            self.run_with::<false>()
        }
    }

    fn run_with<const P: bool>(mut self) -> Result<(Run, Option<VcdRecorder>), SimError> {
        if self.event_driven && self.vcd.is_none() {
            // The common case without the reference's ticking or a waveform window.
            while self.work_left > 0 {
                let next = self.next_wake()?;
                self.advance::<P>(next, false);
            }
        }
        while self.work_left > 0 {
            let mut next = self.next_wake()?;
            let mut every = !self.event_driven;
            if every {
                next = self.now;
            }
            if let Some(v) = &self.vcd
                && v.window.end > self.now
            {
                next = next.min(v.window.start.max(self.now));
                every |= v.window.contains(&next);
            }
            self.advance::<P>(next, every);
            if every
                && let Some(v) = &self.vcd
                && v.window.contains(&next)
            {
                self.sample_vcd(next);
            }
        }
        let end = self.now;
        let mut units = Vec::new();
        for &k in &self.units {
            let s = &mut self.stages[k];
            s.settle(end);
            units.push((UnitId::ALL[k], s.timing, s.c));
        }
        let mut fifos = Vec::new();
        for &l in &self.links {
            let f = &mut self.fifos[l];
            f.settle(end);
            fifos.push((f.name(), f.stats()));
        }
        let vcd = self.vcd.take();
        Ok((
            Run {
                cycles: end,
                units,
                fifos,
                history: self
                    .history
                    .iter()
                    .map(|row| self.links.iter().map(|&l| row[l]).collect())
                    .collect(),
                history_stride: self.stride_mask + 1,
                pixels_written: self.pixels_written,
            },
            vcd,
        ))
    }

    /// The earliest cycle at which some part can act; no part able to act while work is
    /// left is a deadlock.
    #[inline(always)]
    fn next_wake(&self) -> Result<u64, SimError> {
        match self.wake.iter().copied().min().unwrap_or(u64::MAX) {
            u64::MAX => Err(SimError::Deadlock(self.now)),
            next => Ok(next),
        }
    }

    /// Cycles `now .. next` repeat the last one; then cycle `next` (`every`: all parts
    /// act), with the occupancy history sampled on both sides of it.
    #[inline(always)]
    fn advance<const P: bool>(&mut self, next: u64, every: bool) {
        debug_assert!(next >= self.now, "a part woke in the past");
        self.sample_history(next);
        self.cycle::<P>(next, every);
        self.sample_history(next + 1);
        self.now = next + 1;
    }

    /// Simulate cycle `c`: the parts that can act in it (`every`: all of them), the sink
    /// first, then the units from the back of the pipeline to the front, then dispatch.
    #[inline(always)]
    fn cycle<const P: bool>(&mut self, c: u64, every: bool) {
        if every || self.wake[FB] <= c {
            self.framebuffer(c);
        }
        if every || self.wake[RS] <= c {
            self.step::<RS, P>(c);
        }
        if every || self.wake[BDU] <= c {
            self.step::<BDU, P>(c);
        }
        if every || self.wake[ET] <= c {
            self.step::<ET, P>(c);
        }
        if P && (every || self.wake[PMU] <= c) {
            self.step::<PMU, P>(c);
        }
        if every || self.wake[CT] <= c {
            self.step::<CT, P>(c);
        }
        if every || self.wake[DISPATCH] <= c {
            self.dispatch(c);
        }
    }

    /// Part `part` can act at cycle `c` (or earlier if it already could).
    #[inline]
    fn wake_at(wake: &mut [u64; 7], part: usize, c: u64) {
        wake[part] = wake[part].min(c);
    }

    /// The framebuffer writes one pixel per cycle.
    fn framebuffer(&mut self, c: u64) {
        let f = &mut self.fifos[RS_TO_FB];
        if f.pop(c).is_some() {
            self.pixels_written += 1;
            self.work_left -= 1;
            if self.stages[RS].stall_now {
                Self::wake_at(&mut self.wake, RS, c);
            }
        }
        self.wake[FB] = if f.is_empty() { u64::MAX } else { c + 1 };
    }

    /// Unit `k` at cycle `c`: deliver the results that are ready while the output takes
    /// them, then issue the next item if the issue port is free and the pipeline has room.
    #[inline(always)]
    fn step<const K: usize, const P: bool>(&mut self, c: u64) {
        let k = K;
        let tree = self.tree;
        let Self {
            stages,
            fifos,
            wake,
            contexts,
            idle,
            work_left,
            ..
        } = self;
        let (input, out) = (input_of(K, P), output_of(K));
        // Neighbours are woken only when they can use what this unit does: the consumer
        // when it could issue next cycle (otherwise its own wake comes first), the producer
        // when a result of its waits for room (dispatch always looks).
        let cons = consumer_of(out, P);
        let cons_wake = if cons == FB {
            Some(c + 1)
        } else {
            stages[cons].wake_for_input(c)
        };
        let producer = LINKS[input].0;
        let producer_waits = producer == DISPATCH || stages[producer].stall_now;
        let st = &mut stages[k];
        st.settle(c);
        st.stall_now = false;
        if k == ET {
            while st.head_ready <= c
                && let Some((_, set)) = st.pipe.front_mut()
            {
                let f = &mut fifos[out];
                if !deliver_set(
                    tree.levels,
                    set,
                    f,
                    contexts,
                    idle,
                    c,
                    work_left,
                    wake,
                    cons_wake,
                ) {
                    st.stall_now = true;
                    break;
                }
                st.pipe_pop();
            }
        } else {
            while st.head_ready <= c {
                let f = &mut fifos[out];
                if !f.can_push() {
                    st.stall_now = true;
                    break;
                }
                if let Some(item) = st.pipe_pop() {
                    f.push(item, c);
                }
                if let Some(w) = cons_wake {
                    Self::wake_at(wake, cons, w);
                }
            }
        }
        if c >= st.busy_until
            && st.pipe.len() < st.capacity
            && let Some(item) = fifos[input].pop(c)
        {
            let mut item = item;
            if producer_waits {
                Self::wake_at(wake, producer, c);
            }
            let n = match K {
                CT => {
                    let w = tree.tile(item.level as u32, item.x, item.y);
                    item.survivors = w.survivors;
                    item.ops = [w.pmu_ops, w.et_ops];
                    w.ct_ops
                }
                PMU => item.ops[0],
                ET => item.ops[1],
                BDU => {
                    let w = tree.pixel(item.x, item.y);
                    item.ops = [w.rs_ops, 0];
                    w.bdu_ops
                }
                _ => item.ops[0],
            };
            let occ = st.occupancy(n);
            st.busy_until = c + occ;
            st.c.items += 1;
            st.c.ops += n as u64;
            st.pipe_push(c + occ - 1 + st.timing.latency as u64, item);
        }
        wake[k] = st.classify(c, fifos[input].is_empty());
    }

    /// One context issues its next tile; an idle context first steals the oldest tile of
    /// another context's stack.
    #[inline(always)]
    fn dispatch(&mut self, c: u64) {
        let n = self.contexts.len();
        let rr = self.rr;
        let mut acted = false;
        // Round-robin indices without a division per step.
        let wrap = |i: usize| if i >= n { i - n } else { i };
        // One pass in round-robin order from `rr`: the first idle context with an empty
        // stack (it steals) and the first idle context with a tile (it issues).
        let (mut thief, mut ready) = (None, None);
        let mut seen = 0;
        for k in 0..n {
            if seen == self.idle {
                break;
            }
            let i = wrap(rr + k);
            let ctx = &self.contexts[i];
            if ctx.in_flight {
                continue;
            }
            seen += 1;
            if ctx.stack.is_empty() {
                thief.get_or_insert(k);
            } else {
                ready.get_or_insert(k);
            }
            if thief.is_some() && ready.is_some() {
                break;
            }
        }
        if let Some(k) = thief {
            let i = wrap(rr + k);
            for d in 1..n {
                let j = wrap(i + d);
                let need = if self.contexts[j].in_flight { 1 } else { 2 };
                if self.contexts[j].stack.len() >= need {
                    let mut t = self.contexts[j].stack.remove(0);
                    acted = true;
                    t.ctx = i as u16;
                    self.contexts[i].stack.push(t);
                    // The thief now holds a tile: it issues if it comes first.
                    ready = Some(ready.map_or(k, |r| r.min(k)));
                    break;
                }
            }
        }
        if self.fifos[CTX_TO_CT].can_push()
            && let Some(k) = ready
        {
            let i = wrap(rr + k);
            let ctx = &mut self.contexts[i];
            if let Some(mut t) = ctx.stack.pop() {
                t.ctx = i as u16;
                ctx.in_flight = true;
                self.idle -= 1;
                self.fifos[CTX_TO_CT].push(t, c);
                Self::wake_at(&mut self.wake, CT, c + 1);
                self.rr = wrap(i + 1);
                acted = true;
            }
        }
        // Nothing changes for dispatch until it acts again or a neighbour wakes it (a
        // tile back from the envelope tester, room in `ctx_to_ct`).
        self.wake[DISPATCH] = if acted { c + 1 } else { u64::MAX };
    }

    /// History rows of FIFO occupancies for the multiples of the stride from the first not
    /// sampled to `to` (exclusive; the occupancies are the current ones, those at the end
    /// of every cycle since the last that acted; the stride doubles when the history is
    /// full).
    #[inline(always)]
    fn sample_history(&mut self, to: u64) {
        // Most simulated cycles are no multiple of the stride: no call for them.
        if self.next_sample < to {
            self.history_rows(to);
        }
    }

    #[inline(never)]
    fn history_rows(&mut self, to: u64) {
        let row = std::array::from_fn(|l| self.fifos[l].len() as u32);
        while self.next_sample < to {
            self.history.push(row);
            if self.history.len() >= HISTORY_ROWS {
                // Keep every other row.
                let rows = self.history.len().div_ceil(2);
                for r in 1..rows {
                    self.history[r] = self.history[2 * r];
                }
                self.history.truncate(rows);
                self.stride_mask = 2 * self.stride_mask + 1;
            }
            self.next_sample = (self.next_sample | self.stride_mask) + 1;
        }
    }

    /// The waveform values at the end of cycle `c`, in which every part acted.
    fn sample_vcd(&mut self, c: u64) {
        let mut vals = Vec::with_capacity(24);
        for &k in &self.units {
            let s = &self.stages[k];
            vals.extend([
                !self.fifos[s.input].is_empty() as u64,
                s.busy_now as u64,
                s.stall_now as u64,
            ]);
        }
        for &l in &self.links {
            vals.push(self.fifos[l].len() as u64);
        }
        if let Some(v) = self.vcd.as_mut() {
            v.sample(c, &vals);
        }
    }
}

/// The envelope tester delivers tile `set`'s children at cycle `c`: surviving pixel
/// children into `out` (false, with `set.next` at the first one not delivered, when `out`
/// is full), surviving tile children onto their context's stack.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn deliver_set(
    levels: u32,
    set: &mut Item,
    out: &mut Fifo<Item>,
    contexts: &mut [Context],
    idle: &mut usize,
    c: u64,
    work_left: &mut u64,
    wake: &mut [u64; 7],
    bdu_wake: Option<u64>,
) -> bool {
    let child_level = set.level as u32 + 1;
    if child_level == levels {
        while set.next < 4 {
            let k = set.next as usize;
            if set.survivors & (1 << k) != 0 {
                if !out.can_push() {
                    return false;
                }
                let (x, y) = child_position(set.x, set.y, CHILDREN[k]);
                out.push(
                    Item {
                        x,
                        y,
                        ..Item::default()
                    },
                    c,
                );
                *work_left += 1;
                if let Some(w) = bdu_wake {
                    Machine::wake_at(wake, BDU, w);
                }
            }
            set.next += 1;
        }
    } else {
        let ctx = &mut contexts[set.ctx as usize];
        for k in (0..4).rev() {
            if set.survivors & (1 << k) != 0 {
                let (x, y) = child_position(set.x, set.y, CHILDREN[k]);
                ctx.stack.push(Item {
                    ctx: set.ctx,
                    level: child_level as u8,
                    x,
                    y,
                    ..Item::default()
                });
                *work_left += 1;
            }
        }
    }
    contexts[set.ctx as usize].in_flight = false;
    *idle += 1;
    *work_left -= 1;
    Machine::wake_at(wake, DISPATCH, c);
    true
}
