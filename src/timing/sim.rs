//! The clocked machine: five units linked by bounded FIFOs of beats, traversal contexts
//! with bounded depth-first stacks feeding the CT → PMU → ET loop, the root solver's
//! shared function units, one memory channel, the framebuffer, one clock.
//!
//! It replays the work the functional model recorded ([`WorkTree`]): the functional
//! results are computed once, by the same units, so timing decides only *when* — no
//! latency, depth, lane, context, stack, memory or discipline setting can change a pixel.
//!
//! What it charges (docs/hardware.md §Timing model, [`super::charge`]):
//!
//! - the coefficient transformer, perturbation max unit and envelope tester take an item
//!   of `n` independent operations in `ceil(n / lanes) · interval` issue cycles, its
//!   result `latency` cycles after the last, and hold at most `in_flight` items;
//! - the binary-depth unit and the root solver run each item as a chain of dependent
//!   steps in one of `in_flight` contexts, a lane serving its contexts in a fixed round
//!   robin; the root solver's rays also book the function units (shared by its lanes,
//!   oldest ray first) and the memory for primitive records;
//! - a link moves one beat of `fifos.width` bits per cycle and a FIFO holds `depth`
//!   beats; a stack push that does not fit the context's stack or the coefficient buffer
//!   spills the stack's oldest entries to memory, read back when the stack runs dry;
//! - the framebuffer writes every pixel (background included) over the memory channel;
//! - while a finished item cannot leave, a unit holds whole (`stall`) or keeps issuing
//!   (`elastic`).
//!
//! The clock is event driven. Each part of the machine (the framebuffer, each unit, the
//! contexts' dispatch) keeps the next cycle at which it can act: its issue port frees,
//! its oldest result becomes ready, an item on its input link arrives, the memory
//! channel frees, a stack refill arrives, or a neighbour made room in its output. A
//! cycle is simulated only if some part can act in it, and only those parts act; every
//! other cycle repeats the one before it, and the counters that see it (unit busy /
//! stalled / starved, FIFO, context and stack occupancy) are accounted when the part
//! next acts. The parts act in the same order as when every cycle ticks every part (the
//! sink, then the units from the back of the pipeline to the front, so that a slot freed
//! this cycle is filled this cycle, then dispatch), and a part that acts without cause
//! changes nothing, so [`Machine::cycle_by_cycle`], which makes every part act every
//! cycle, gives the same [`Run`]: it is the reference the event-driven clock is tested
//! against.

use super::charge::{self, Payload};
use super::config::{Discipline, SharedTiming, TimingConfig, UnitTiming};
use super::fifo::{Fifo, FifoStats, HISTOGRAM_CAP};
use super::vcd::{Probe, VcdRecorder};
use crate::field::Kind;
use crate::pipeline::{CHILDREN, FunctionUnit, LinkId, UnitId, WorkTree, child_position};
use std::collections::VecDeque;

/// Most rows of the FIFO occupancy history before its stride doubles.
const HISTORY_ROWS: usize = 4096;

/// Background pixels the framebuffer writes per memory request at most.
pub const FILL_BURST: u32 = 64;

/// The parts of the machine by index: the units by their place in pipeline order
/// ([`UnitId::index`]), then the framebuffer and the contexts' dispatch.
const CT: usize = UnitId::CoefficientTransformer.index();
const PMU: usize = UnitId::PerturbationMax.index();
const ET: usize = UnitId::EnvelopeTester.index();
const BDU: usize = UnitId::BinaryDepth.index();
const RS: usize = UnitId::RootSolver.index();
/// The framebuffer writer, a part of the machine after the units.
pub const FB: usize = 5;
/// The contexts' dispatch, the last part.
pub const DISPATCH: usize = 6;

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
/// deliver) or a pixel leaf. Whoever makes an item reads its record from the work tree
/// once and carries what the later parts need.
#[derive(Clone, Copy, Debug, Default)]
struct Item {
    x: u32,
    y: u32,
    /// A tile: coefficient transformer, perturbation max unit and envelope tester
    /// operations. A pixel: depth steps, spans, ray (`WorkTree::rays` index + 1).
    ops: [u32; 3],
    /// Coefficient sets carried.
    q: u32,
    ctx: u16,
    level: u8,
    next: u8,
    survivors: u8,
    computed: u8,
}

impl Item {
    /// Tile `(x, y)` of `level`, from its record.
    fn tile(tree: &WorkTree, level: u32, x: u32, y: u32, ctx: u16) -> Item {
        let w = tree.tile(level, x, y);
        Item {
            x,
            y,
            ops: [w.ct_ops, w.pmu_ops, w.et_ops],
            q: w.quadrics,
            ctx,
            level: level as u8,
            next: 0,
            survivors: w.survivors,
            computed: w.computed,
        }
    }

    /// Pixel `(x, y)` (the quadtree's last level), from its record.
    fn pixel(tree: &WorkTree, x: u32, y: u32) -> Item {
        let w = tree.pixel(x, y);
        Item {
            x,
            y,
            ops: [w.bdu_ops, w.spans, w.ray],
            q: w.quadrics,
            level: tree.levels as u8,
            ..Item::default()
        }
    }

    /// The item's id in the trace: `level << 40 | y << 20 | x` ([`TraceEvent::item`]).
    #[inline]
    fn id(&self) -> u64 {
        item_id(self.level as u32, self.x, self.y)
    }
}

/// The trace id of the tile or pixel `(x, y)` at quadtree `level` (pixels are at the
/// last level): `level << 40 | y << 20 | x`.
#[inline]
pub fn item_id(level: u32, x: u32, y: u32) -> u64 {
    (level as u64) << 40 | (y as u64) << 20 | x as u64
}

/// Per-unit cycle counters.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct UnitCounters {
    /// Items accepted.
    pub items: u64,
    /// Operations (the unit's own work measure: quadric transforms, bounds, tests, depth
    /// cells, field evaluations).
    pub ops: u64,
    /// Cycles issuing operations (a unit of dependent chains: some context working).
    pub busy: u64,
    /// Cycles not issuing because a finished item could not leave (output FIFO full).
    pub stalled: u64,
    /// Cycles not issuing for want of input.
    pub starved: u64,
    /// Most finished items waiting inside the unit for its output at once (the
    /// buffering an elastic unit needs).
    pub held_max: u64,
    /// Item-cycles the unit's items waited beyond their own work for a busy function
    /// unit (by [`FunctionUnit`] index) and for memory (index 3).
    pub waits: [u64; 4],
}

/// How a unit spent a cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Class {
    Busy,
    Stalled,
    Starved,
}

/// A unit's items in flight, oldest result first: sorted by the cycle their results are
/// ready (a pipelined unit's are in issue order anyway; a unit of contexts finishes out
/// of order), kept descending so the next result is the last element.
#[derive(Debug, Default)]
struct Pipe {
    v: Vec<(u64, Item)>,
}

impl Pipe {
    #[inline(always)]
    fn len(&self) -> usize {
        self.v.len()
    }
    /// The cycle the next result is ready (`u64::MAX`: none).
    #[inline(always)]
    fn head_ready(&self) -> u64 {
        self.v.last().map_or(u64::MAX, |e| e.0)
    }
    /// The cycle the last result is ready (0: none).
    #[inline(always)]
    fn last_ready(&self) -> u64 {
        self.v.first().map_or(0, |e| e.0)
    }
    /// Adds an item ready at `ready`, after the items ready at the same cycle.
    #[inline]
    fn push(&mut self, ready: u64, item: Item) {
        let pos = self.v.partition_point(|e| e.0 > ready);
        self.v.insert(pos, (ready, item));
    }
    #[inline(always)]
    fn head_mut(&mut self) -> Option<&mut Item> {
        self.v.last_mut().map(|e| &mut e.1)
    }
    #[inline(always)]
    fn pop(&mut self) -> Option<Item> {
        self.v.pop().map(|e| e.1)
    }
    /// Every result not ready by cycle `after` is `d` cycles later (the unit held).
    fn shift(&mut self, after: u64, d: u64) {
        for e in &mut self.v {
            if e.0 > after {
                e.0 += d;
            }
        }
    }
    /// Results ready by cycle `at`.
    fn finished(&self, at: u64) -> u64 {
        self.v.iter().rev().take_while(|e| e.0 <= at).count() as u64
    }
}

/// One unit: an issue (or accept) port, its items in flight, its counters.
#[derive(Debug)]
struct Stage {
    timing: UnitTiming,
    /// Items are chains of dependent steps in contexts (binary-depth unit, root solver)
    /// rather than independent operations through one pipeline.
    chained: bool,
    /// The `stall` discipline.
    stall_mode: bool,
    /// The link it reads (for the waveform's valid bit).
    input: usize,
    /// The issue port (pipelined) or the accept port (chained) frees at this cycle.
    busy_until: u64,
    pipe: Pipe,
    capacity: usize,
    /// `log2(lanes)` when the lane count is a power of two (no division per issue).
    lane_shift: Option<u32>,
    c: UnitCounters,
    /// How the cycles from `class_since` on are counted (until the unit next acts); a
    /// busy unit turns starved at `class_end` unless it acts there.
    class: Class,
    class_since: u64,
    class_end: u64,
    /// At the unit's last cycle: issuing, blocked at the output.
    busy_now: bool,
    stall_now: bool,
    /// The first cycle the oldest result has been blocked (`u64::MAX`: not blocked).
    blocked_since: u64,
}

impl Stage {
    fn new(timing: UnitTiming, chained: bool, stall_mode: bool, input: usize) -> Self {
        let capacity = timing.in_flight() as usize;
        Self {
            timing,
            chained,
            stall_mode,
            input,
            busy_until: 0,
            pipe: Pipe {
                v: Vec::with_capacity(capacity),
            },
            capacity,
            lane_shift: timing
                .lanes
                .max(1)
                .is_power_of_two()
                .then(|| timing.lanes.max(1).trailing_zeros()),
            c: UnitCounters::default(),
            class: Class::Starved,
            class_since: 0,
            class_end: 0,
            busy_now: false,
            stall_now: false,
            blocked_since: u64::MAX,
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

    /// Held whole: `stall` and a result blocked.
    #[inline(always)]
    fn frozen(&self) -> bool {
        self.stall_mode && self.stall_now
    }

    /// The last cycle of work under way: the issue port's (pipelined), the last context's
    /// (chained).
    #[inline(always)]
    fn busy_end(&self) -> u64 {
        if self.chained {
            self.pipe.last_ready()
        } else {
            self.busy_until
        }
    }

    /// Count the cycles before `now` since the unit last acted; they repeat its class.
    #[inline]
    fn settle(&mut self, now: u64) {
        let n = now - self.class_since;
        self.class_since = now;
        match self.class {
            // Past the work's end only when it was not woken there (its input was empty
            // and nothing else was due): starved from then on.
            Class::Busy if now > self.class_end => {
                self.c.starved += now - self.class_end;
                self.c.busy += n - (now - self.class_end);
            }
            Class::Busy => self.c.busy += n,
            Class::Stalled => self.c.stalled += n,
            Class::Starved => self.c.starved += n,
        }
    }

    /// Classify cycle `now` after the unit acted in it (`input_head`: when the item at
    /// the head of its input is ready, `u64::MAX` for none), and the next cycle at which
    /// it can act by time alone: its port frees with input there, its oldest result
    /// becomes ready, its input's head arrives. A unit whose work ends while its input is
    /// empty and nothing else is due wakes nothing: it only turns starved there
    /// ([`Stage::settle`]), and a producer pushing into the input wakes it
    /// ([`Stage::wake_for_input`]). A held unit waits for its consumer.
    #[inline]
    fn classify(&mut self, now: u64, input_head: u64) -> u64 {
        let room = self.pipe.len() < self.capacity;
        let frozen = self.frozen();
        self.class_end = self.busy_end();
        self.busy_now = !frozen && now < self.class_end;
        self.class = if self.busy_now {
            Class::Busy
        } else if self.stall_now || !room {
            Class::Stalled
        } else {
            Class::Starved
        };
        if frozen {
            return u64::MAX;
        }
        let lazy = input_head == u64::MAX && !self.stall_now && room;
        let mut wake = if self.busy_now && !lazy {
            self.class_end
        } else {
            u64::MAX
        };
        let head = self.pipe.head_ready();
        if head != u64::MAX && !self.stall_now {
            // Issued this cycle with no latency: it leaves next cycle.
            wake = wake.min(head.max(now + 1));
        }
        if room && input_head != u64::MAX {
            wake = wake.min(self.busy_until.max(input_head).max(now + 1));
        }
        wake
    }

    /// The cycle at which an item arriving on the input at cycle `ready` can be taken, if
    /// the unit has room for it (a full or held unit wakes by itself or by its consumer).
    #[inline]
    fn wake_for_input(&self, ready: u64) -> Option<u64> {
        (!self.frozen() && self.pipe.len() < self.capacity).then(|| self.busy_until.max(ready))
    }
}

/// When a push into a part's input at a given ready cycle can wake it: the consumer's
/// state, read before the producer acts.
#[derive(Clone, Copy, Debug)]
struct ConsumerWake {
    part: usize,
    /// `None`: it wakes by itself.
    busy_until: Option<u64>,
}

impl ConsumerWake {
    fn of(stages: &[Stage; 5], part: usize) -> Self {
        let busy_until = if part == FB {
            Some(0)
        } else {
            stages[part].wake_for_input(0)
        };
        Self { part, busy_until }
    }

    #[inline(always)]
    fn wake(&self, wake: &mut [u64; 7], ready: u64) {
        if let Some(b) = self.busy_until {
            let w = &mut wake[self.part];
            *w = (*w).min(b.max(ready));
        }
    }
}

/// Who moves bytes over the memory channel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Traffic {
    /// The framebuffer writing shaded pixels.
    Pixels,
    /// The framebuffer writing the background of culled tiles.
    Background,
    /// The root solver reading primitive records the primitive buffer does not hold.
    Records,
    /// Stack entries spilled to memory (writes).
    Spills,
    /// Spilled stack entries read back.
    Refills,
    /// The scene's data at the frame's start: the root's coefficient sets and the
    /// records the primitive buffer holds.
    Scene,
}

impl Traffic {
    /// Every kind of traffic.
    pub const ALL: [Traffic; 6] = [
        Traffic::Pixels,
        Traffic::Background,
        Traffic::Records,
        Traffic::Spills,
        Traffic::Refills,
        Traffic::Scene,
    ];

    /// The name in reports.
    pub const fn name(self) -> &'static str {
        match self {
            Traffic::Pixels => "pixels",
            Traffic::Background => "background",
            Traffic::Records => "primitive_records",
            Traffic::Spills => "stack_spills",
            Traffic::Refills => "stack_refills",
            Traffic::Scene => "scene",
        }
    }
}

/// Channel time is counted in ticks: a byte is this many ticks, a cycle
/// `bytes_per_cycle` bytes' worth, so fractional bandwidths stay exact integers.
const BYTE_TICKS: u128 = 1 << 16;

/// The memory channel: first come first served in the order of the requests (cycle by
/// cycle, the parts in their order), each request a burst from the cycle it is made or
/// the channel frees, whichever is later.
#[derive(Clone, Debug)]
struct Memory {
    /// Ticks per cycle.
    bw: u128,
    /// The tick the channel frees.
    free: u128,
    latency: u64,
    traffic: [u64; 6],
    requests: [u64; 6],
}

impl Memory {
    fn new(cfg: &TimingConfig) -> Self {
        let bw = ((cfg.memory.bytes_per_cycle * BYTE_TICKS as f64).round() as u128).max(1);
        Self {
            bw,
            free: 0,
            latency: cfg.memory.latency as u64,
            traffic: [0; 6],
            requests: [0; 6],
        }
    }

    /// Moves `bytes` for `who` from cycle `c` on; the cycle the last byte is over.
    #[inline]
    fn transfer(&mut self, c: u64, bytes: u64, who: Traffic) -> u64 {
        let start = (c as u128 * self.bw).max(self.free);
        self.free = start + bytes as u128 * BYTE_TICKS;
        self.traffic[who as usize] += bytes;
        self.requests[who as usize] += 1;
        self.free.div_ceil(self.bw) as u64
    }

    /// A read of `bytes` made at cycle `c`: the cycle its data is at the requester.
    #[inline]
    fn read(&mut self, c: u64, bytes: u64, who: Traffic) -> u64 {
        self.transfer(c, bytes, who) + self.latency
    }

    /// The first cycle at which the channel has nothing left to move.
    #[inline]
    fn free_cycle(&self) -> u64 {
        self.free.div_ceil(self.bw) as u64
    }
}

/// A function unit shared by the root solver's lanes: calls are granted oldest ray
/// first, each ray's calls as one burst from the cycle the ray starts or the unit frees.
#[derive(Clone, Copy, Debug)]
struct SharedUnit {
    t: SharedTiming,
    /// Lane-cycles: the cycle the unit frees, times its lanes.
    free: u64,
    calls: u64,
}

impl SharedUnit {
    /// Books `calls` calls from cycle `c`: the cycle the last result is back.
    #[inline]
    fn book(&mut self, c: u64, calls: u32) -> u64 {
        let lanes = self.t.lanes.max(1) as u64;
        let start = (c * lanes).max(self.free);
        self.free = start + calls as u64 * self.t.interval.max(1) as u64;
        self.calls += calls as u64;
        self.free.div_ceil(lanes) + self.t.latency as u64
    }
}

/// A traversal context: one tile in flight at most, its on-chip depth-first stack, the
/// entries spilled from its bottom to memory (oldest first), and a refill under way.
#[derive(Clone, Debug, Default)]
struct Context {
    stack: Vec<Item>,
    spilled: Vec<Item>,
    refill: Option<(u64, Item)>,
    in_flight: bool,
}

/// The traversal contexts, their stacks and the coefficient buffer, with the counters of
/// their occupancy.
#[derive(Debug)]
struct Contexts {
    ctx: Vec<Context>,
    idle: usize,
    rr: usize,
    /// Contexts with spilled entries or a refill under way (dispatch looks at every idle
    /// context only when some exist).
    offchip: usize,
    stack_depth: usize,
    /// Coefficient bytes of the on-chip stack entries, of all contexts; the buffer.
    pool: u64,
    pool_cap: u64,
    stats: LoopStats,
    entries: u64,
    entries_since: u64,
    busy_since: u64,
    /// Culled tiles' background pixels for the framebuffer: `(tile id, pixels left)`.
    fills: VecDeque<(u64, u32)>,
    dispatch_blocked_since: u64,
}

/// Occupancy and spills of the traversal contexts and their stacks.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct LoopStats {
    /// Cycles that ended with each number of contexts holding a tile in flight.
    pub busy_histogram: Vec<u64>,
    /// Cycles that ended with each number of on-chip stack entries (all contexts).
    pub entries_histogram: Vec<u64>,
    /// Most on-chip entries of one context's stack.
    pub max_stack: u32,
    /// Most entries of one context spilled to memory at once.
    pub max_spilled: u32,
    /// Most coefficient-buffer bytes in use.
    pub max_buffer_bytes: u64,
    /// Stack entries spilled to memory, and read back.
    pub spills: u64,
    /// Spilled entries read back.
    pub refills: u64,
    /// Cycles from refill requests to their data, summed.
    pub refill_wait: u64,
    /// Cycles a context had a tile to issue but `ctx_to_ct` had no room.
    pub dispatch_blocked: u64,
    /// Background pixels of culled tiles.
    pub background_pixels: u64,
}

impl Contexts {
    fn new(cfg: &TimingConfig) -> Self {
        let n = cfg.contexts.max(1) as usize;
        let depth = cfg.stack_depth.max(1) as usize;
        Self {
            ctx: vec![Context::default(); n],
            idle: n,
            rr: 0,
            offchip: 0,
            stack_depth: depth,
            pool: 0,
            pool_cap: cfg.memory.coefficient_buffer,
            stats: LoopStats {
                busy_histogram: vec![0; n + 1],
                entries_histogram: vec![0; (n * depth + 1).min(HISTOGRAM_CAP)],
                ..LoopStats::default()
            },
            entries: 0,
            entries_since: 0,
            busy_since: 0,
            fills: VecDeque::new(),
            dispatch_blocked_since: u64::MAX,
        }
    }

    /// Account the cycles before `c` at the current stack occupancy.
    #[inline]
    fn settle_entries(&mut self, c: u64) {
        if c > self.entries_since {
            let h = &mut self.stats.entries_histogram;
            let last = h.len() - 1;
            h[(self.entries as usize).min(last)] += c - self.entries_since;
            self.entries_since = c;
        }
    }

    /// Account the cycles before `c` at the current number of busy contexts.
    #[inline]
    fn settle_busy(&mut self, c: u64) {
        if c > self.busy_since {
            let busy = self.ctx.len() - self.idle;
            self.stats.busy_histogram[busy] += c - self.busy_since;
            self.busy_since = c;
        }
    }

    /// Context `i` takes a tile into the loop at cycle `c`.
    #[inline]
    fn acquire(&mut self, i: usize, c: u64) {
        self.settle_busy(c);
        self.ctx[i].in_flight = true;
        self.idle -= 1;
    }

    /// Context `i`'s tile is back from the envelope tester at cycle `c`.
    #[inline]
    fn release(&mut self, i: usize, c: u64) {
        self.settle_busy(c);
        self.ctx[i].in_flight = false;
        self.idle += 1;
    }

    /// Pushes tile `item` onto context `i`'s stack at cycle `c`: first spilling the
    /// stack's oldest entries to memory while the stack or the coefficient buffer has no
    /// room for it, and spilling the tile itself if it fits neither alone.
    fn push(
        &mut self,
        i: usize,
        item: Item,
        c: u64,
        pay: &Payload,
        mem: &mut Memory,
        trace: &mut Trace,
    ) {
        self.settle_entries(c);
        let size = |e: &Item| charge::bytes(pay.tile_bits(e.q));
        let bytes = size(&item);
        let was_offchip = !self.ctx[i].spilled.is_empty() || self.ctx[i].refill.is_some();
        let s = &mut self.ctx[i];
        while (s.stack.len() >= self.stack_depth || self.pool + bytes > self.pool_cap)
            && !s.stack.is_empty()
        {
            let e = s.stack.remove(0);
            let eb = size(&e);
            self.pool -= eb;
            self.entries -= 1;
            mem.transfer(c, eb, Traffic::Spills);
            self.stats.spills += 1;
            trace.ev(c, EventKind::Spill, i as u16, e.id(), eb as u32);
            s.spilled.push(e);
        }
        if s.stack.len() < self.stack_depth && self.pool + bytes <= self.pool_cap {
            s.stack.push(item);
            self.pool += bytes;
            self.entries += 1;
            trace.ev(c, EventKind::StackPush, i as u16, item.id(), 0);
        } else {
            mem.transfer(c, bytes, Traffic::Spills);
            self.stats.spills += 1;
            trace.ev(c, EventKind::Spill, i as u16, item.id(), bytes as u32);
            s.spilled.push(item);
        }
        let st = &mut self.stats;
        st.max_stack = st.max_stack.max(s.stack.len() as u32);
        st.max_spilled = st.max_spilled.max(s.spilled.len() as u32);
        st.max_buffer_bytes = st.max_buffer_bytes.max(self.pool);
        if !was_offchip && !s.spilled.is_empty() {
            self.offchip += 1;
        }
    }
}

/// What happened, for the trace ([`TraceEvent::kind`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize)]
#[serde(rename_all = "snake_case")]
#[repr(u8)]
pub enum EventKind {
    /// A unit took the item from its input and issued its first operation (`part`: the
    /// unit, `arg`: its operations).
    Issue = 1,
    /// The item left the unit (`part`: the unit; for the envelope tester, when the last
    /// of the tile's children was delivered).
    Retire = 2,
    /// The item entered a FIFO (`part`: the link, `arg`: its beats).
    Push = 3,
    /// The item left a FIFO (`part`: the link).
    Pop = 4,
    /// A tile went onto a context's on-chip stack (`part`: the context).
    StackPush = 5,
    /// Dispatch took the tile from its context's stack or refill into `ctx_to_ct`
    /// (`part`: the context).
    StackPop = 6,
    /// A context with nothing to do took the oldest tile of another's stack (`part`: the
    /// thief, `arg`: the context it took it from).
    Steal = 7,
    /// A stack entry went to memory (`part`: the context, `arg`: bytes).
    Spill = 8,
    /// A spilled entry was requested back (`part`: the context, `arg`: the cycle its
    /// data arrives minus the event's cycle).
    Refill = 9,
    /// The framebuffer wrote a shaded pixel (`part`: the framebuffer).
    Write = 10,
    /// The framebuffer wrote background pixels of a culled tile (`arg`: pixels).
    Fill = 11,
    /// The envelope tester culled a child tile or pixel (`part`: the envelope tester,
    /// `arg`: its pixels inside the image).
    Cull = 12,
}

/// One event of the per-item log (`simulate --trace`, docs/simulate.md §Trace).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct TraceEvent {
    /// The cycle it happened in.
    pub cycle: u64,
    /// What happened.
    pub kind: EventKind,
    /// The unit (`UnitId::index`, 5 the framebuffer, 6 dispatch), link
    /// (`LinkId::index`) or context, by `kind`.
    pub part: u16,
    /// The tile or pixel ([`item_id`]).
    pub item: u64,
    /// By `kind`: operations, beats, bytes, pixels, a context.
    pub arg: u32,
}

/// The event log, when one is kept.
#[derive(Debug, Default)]
struct Trace(Option<Vec<TraceEvent>>);

impl Trace {
    #[inline(always)]
    fn ev(&mut self, cycle: u64, kind: EventKind, part: u16, item: u64, arg: u32) {
        if let Some(v) = &mut self.0 {
            v.push(TraceEvent {
                cycle,
                kind,
                part,
                item,
                arg,
            });
        }
    }
}

/// What the memory channel did.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct MemoryStats {
    /// Bytes by [`Traffic`] (in `Traffic::ALL` order).
    pub bytes: [u64; 6],
    /// Requests by [`Traffic`].
    pub requests: [u64; 6],
    /// Cycles the framebuffer had a pixel to write but the channel was busy.
    pub framebuffer_wait: u64,
}

impl MemoryStats {
    /// All bytes moved.
    pub fn total(&self) -> u64 {
        self.bytes.iter().sum()
    }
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
    /// Cycles between history rows.
    pub history_stride: u64,
    /// Pixels written to the framebuffer: shaded ones, and background.
    pub pixels_written: u64,
    /// Background pixels of culled tiles written.
    pub background_written: u64,
    /// The root solver's function units: calls booked.
    pub function_units: Vec<(FunctionUnit, SharedTiming, u64)>,
    /// The memory channel.
    pub memory: MemoryStats,
    /// The contexts and their stacks.
    pub contexts: LoopStats,
    /// The per-item event log (empty unless [`Machine::record_trace`]).
    pub events: Vec<TraceEvent>,
    /// Per link ([`LinkId::index`]), the smallest depth that gives this same run with
    /// every other link as configured ([`Fifo::depth_needed`]; 1 for a link that does
    /// not exist). Not a report figure: what lets a search over depths skip runs.
    #[serde(skip)]
    pub depth_needed: [u32; 6],
}

/// Why a run could not finish.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SimError {
    /// Work was left but no part could act any more; the cycle it stopped at.
    #[error("the pipeline can make no further progress (deadlock) at cycle {0}")]
    Deadlock(u64),
    /// The frame would take more cycles than [`Machine::give_up_after`] allowed.
    #[error("the frame takes more than {0} cycles")]
    OverLimit(u64),
}

/// Which primitive records the primitive buffer holds: those of the scene's first
/// primitives whose records fit; per kind, the records not held and all records.
pub(super) fn record_residency(
    tree: &WorkTree,
    pay: &Payload,
    buffer: u64,
) -> ([u64; 5], [u64; 5], u64) {
    let (mut missing, mut count, mut used) = ([0u64; 5], [0u64; 5], 0u64);
    let mut full = false;
    for &k in &tree.primitives {
        let b = pay.record_bytes(k);
        count[k as usize] += 1;
        if !full && used + b <= buffer {
            used += b;
        } else {
            full = true;
            missing[k as usize] += 1;
        }
    }
    (missing, count, used)
}

/// The machine for one frame's work.
pub struct Machine<'w> {
    tree: &'w WorkTree,
    cfg: TimingConfig,
    pay: Payload,
    /// The first cycle not simulated yet.
    now: u64,
    cx: Contexts,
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
    background_written: u64,
    /// Tiles not yet through the envelope tester, pixels not yet written, background
    /// pixels not yet written.
    work_left: u64,
    mem: Memory,
    fus: [SharedUnit; 3],
    /// Per kind: primitive records the buffer does not hold, all records, and the
    /// remainder of the record bytes charged so far (see [`Machine::record_bytes`]).
    records: ([u64; 5], [u64; 5], [u64; 5]),
    /// The first cycle the framebuffer waited for the channel (`u64::MAX`: not waiting).
    fb_wait_since: u64,
    fb_wait: u64,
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
    trace: Trace,
    /// The most cycles the frame may take before the run gives up
    /// ([`Machine::give_up_after`]; `u64::MAX`: never).
    limit: u64,
}

impl<'w> Machine<'w> {
    /// A machine ready to run `tree` with `cfg`; `has_pmu` when some shell has
    /// perturbations (otherwise the unit and its FIFO do not exist).
    pub fn new(tree: &'w WorkTree, cfg: &TimingConfig, has_pmu: bool) -> Self {
        let fifos = LinkId::ALL.map(|l| Fifo::new(l.name_in(has_pmu), cfg.fifos.get(l)));
        let stall_mode = cfg.discipline == Discipline::Stall;
        let pay = Payload::new(cfg);
        let rs = cfg.units.root_solver;
        let mut m = Self {
            tree,
            cfg: *cfg,
            pay,
            now: 0,
            cx: Contexts::new(cfg),
            fifos,
            stages: UnitId::ALL.map(|u| {
                let k = u.index();
                Stage::new(
                    cfg.units.get(u),
                    k == BDU || k == RS,
                    stall_mode,
                    input_of(k, has_pmu),
                )
            }),
            units: (0..5).filter(|&k| has_pmu || k != PMU).collect(),
            links: (0..6).filter(|&k| has_pmu || k != PMU_TO_ET).collect(),
            has_pmu,
            wake: [u64::MAX; 7],
            pixels_written: 0,
            background_written: 0,
            work_left: 0,
            mem: Memory::new(cfg),
            fus: FunctionUnit::ALL.map(|f| SharedUnit {
                t: rs.function_unit(f),
                free: 0,
                calls: 0,
            }),
            records: ([0; 5], [0; 5], [0; 5]),
            fb_wait_since: u64::MAX,
            fb_wait: 0,
            event_driven: true,
            history: Vec::with_capacity(HISTORY_ROWS),
            stride_mask: 0,
            next_sample: 0,
            vcd: None,
            trace: Trace(None),
            limit: u64::MAX,
        };
        let (missing, count, held) = record_residency(tree, &pay, cfg.memory.primitive_buffer);
        m.records = (missing, count, [0; 5]);
        if tree.levels == 0 {
            // A 1×1 image: the root is the pixel.
            if tree.pixels.first().is_some_and(|p| p.reached) {
                let item = Item::pixel(tree, 0, 0);
                let beats = pay.beats(pay.leaf_bits(item.q));
                let ready = m.fifos[ET_TO_BDU].push(item, beats, 0);
                m.wake[BDU] = ready;
            } else {
                m.cx.fills.push_back((item_id(0, 0, 0), 1));
                m.cx.stats.background_pixels = 1;
                m.wake[FB] = 0;
            }
            m.work_left = 1;
        } else {
            // The root's coefficient sets come from memory, then the records the
            // primitive buffer holds.
            let root = Item::tile(tree, 0, 0, 0, 0);
            let bytes = charge::bytes(pay.tile_bits(root.q));
            let ready = m.mem.read(0, bytes, Traffic::Scene);
            m.cx.ctx[0].refill = Some((ready, root));
            m.cx.offchip = 1;
            m.work_left = 1;
            m.wake[DISPATCH] = 0;
        }
        if held > 0 {
            m.mem.transfer(0, held, Traffic::Scene);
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

    /// Keep the per-item event log ([`Run::events`]).
    pub fn record_trace(&mut self) {
        self.trace = Trace(Some(Vec::new()));
    }

    /// Stop with [`SimError::OverLimit`] as soon as the frame is sure to take more than
    /// `cycles` cycles (a part acts at cycle `cycles` or later): a search that only asks
    /// whether a configuration stays within a budget need not finish the runs that do
    /// not. A run that finishes is unchanged.
    pub fn give_up_after(&mut self, cycles: u64) {
        self.limit = cycles;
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
                Probe::Count(16),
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
                // The frame then ends after cycle `next`.
                if next >= self.limit {
                    return Err(SimError::OverLimit(self.limit));
                }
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
            if next >= self.limit {
                return Err(SimError::OverLimit(self.limit));
            }
            self.advance::<P>(next, every);
            if every
                && let Some(v) = &self.vcd
                && v.window.contains(&next)
            {
                self.sample_vcd(next);
            }
        }
        // The frame ends when the last write is over the channel.
        let end = self.now.max(self.mem.free_cycle());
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
            fifos.push((f.name(), f.stats().clone()));
        }
        self.cx.settle_busy(end);
        self.cx.settle_entries(end);
        let vcd = self.vcd.take();
        let mem = &self.mem;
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
                background_written: self.background_written,
                function_units: FunctionUnit::ALL
                    .iter()
                    .zip(&self.fus)
                    .map(|(&f, u)| (f, u.t, u.calls))
                    .collect(),
                memory: MemoryStats {
                    bytes: mem.traffic,
                    requests: mem.requests,
                    framebuffer_wait: self.fb_wait,
                },
                contexts: self.cx.stats.clone(),
                events: self.trace.0.take().unwrap_or_default(),
                depth_needed: std::array::from_fn(|l| {
                    if self.links.contains(&l) {
                        self.fifos[l].depth_needed()
                    } else {
                        1
                    }
                }),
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

    /// The framebuffer writes one shaded pixel per cycle, or else a burst of background
    /// pixels, each a request on the memory channel once the channel is free.
    fn framebuffer(&mut self, c: u64) {
        let f = &mut self.fifos[RS_TO_FB];
        let pixel = f.head_ready() <= c;
        let fill = !self.cx.fills.is_empty();
        let channel = self.mem.free_cycle();
        if (pixel || fill) && channel > c {
            if self.fb_wait_since == u64::MAX {
                self.fb_wait_since = c;
            }
            self.wake[FB] = channel;
            return;
        }
        let pixel_bytes = self.cfg.memory.pixel_bytes as u64;
        if pixel {
            if let Some(item) = f.pop(c) {
                self.trace
                    .ev(c, EventKind::Pop, RS_TO_FB as u16, item.id(), 0);
                self.trace.ev(c, EventKind::Write, FB as u16, item.id(), 0);
                self.mem.transfer(c, pixel_bytes, Traffic::Pixels);
                self.pixels_written += 1;
                self.work_left -= 1;
                if self.stages[RS].stall_now {
                    Self::wake_at(&mut self.wake, RS, c);
                }
            }
        } else if let Some((id, left)) = self.cx.fills.front_mut() {
            let n = (*left).min(FILL_BURST);
            *left -= n;
            let id = *id;
            if *left == 0 {
                self.cx.fills.pop_front();
            }
            self.trace.ev(c, EventKind::Fill, FB as u16, id, n);
            self.mem
                .transfer(c, n as u64 * pixel_bytes, Traffic::Background);
            self.background_written += n as u64;
            self.work_left -= n as u64;
        }
        if (pixel || fill) && self.fb_wait_since != u64::MAX {
            self.fb_wait += c - self.fb_wait_since;
            self.fb_wait_since = u64::MAX;
        }
        // The next write is due when its pixel is ready; the channel may make it wait
        // (counted from then, whether or not the framebuffer acts in between).
        let f = &self.fifos[RS_TO_FB];
        let due = if !self.cx.fills.is_empty() {
            c + 1
        } else if !f.is_empty() {
            (c + 1).max(f.head_ready())
        } else {
            u64::MAX
        };
        let channel = self.mem.free_cycle();
        if due != u64::MAX && channel > due && self.fb_wait_since == u64::MAX {
            self.fb_wait_since = due;
        }
        self.wake[FB] = due.max(channel);
    }

    /// The memory bytes a ray's field evaluations read for the records the primitive
    /// buffer does not hold: per kind, its evaluations times the share of that kind's
    /// records not held (the remainders carried from ray to ray, so the frame's total is
    /// exact).
    #[inline]
    fn record_bytes(
        records: &mut ([u64; 5], [u64; 5], [u64; 5]),
        pay: &Payload,
        evals: &[u32; 5],
    ) -> u64 {
        let (missing, count, carry) = records;
        let mut bytes = 0;
        for k in Kind::ALL {
            let i = k as usize;
            if missing[i] == 0 || evals[i] == 0 {
                continue;
            }
            let num = carry[i] + evals[i] as u64 * pay.record_bytes(k) * missing[i];
            bytes += num / count[i];
            carry[i] = num % count[i];
        }
        bytes
    }

    /// Unit `k` at cycle `c`: deliver the results that are ready while the output takes
    /// them, then issue the next item if the unit may issue and has room for it.
    #[inline(always)]
    fn step<const K: usize, const P: bool>(&mut self, c: u64) {
        let tree = self.tree;
        let pay = self.pay;
        let Self {
            stages,
            fifos,
            wake,
            cx,
            work_left,
            mem,
            fus,
            records,
            trace,
            cfg,
            ..
        } = self;
        let (input, out) = (input_of(K, P), output_of(K));
        // Neighbours are woken only when they can use what this unit does: the consumer
        // when it could take the item (otherwise its own wake comes first), the producer
        // when a result of its waits for room (dispatch always looks).
        let cons = ConsumerWake::of(stages, consumer_of(out, P));
        let producer = LINKS[input].0;
        let producer_waits = producer == DISPATCH || stages[producer].stall_now;
        let st = &mut stages[K];
        st.settle(c);
        st.stall_now = false;
        let mut unblock = st.blocked_since != u64::MAX;
        if unblock {
            // The finished items waiting inside the unit were most just before now.
            st.c.held_max = st.c.held_max.max(st.pipe.finished(c - 1));
        }
        while st.pipe.head_ready() <= c {
            let Some(item) = st.pipe.head_mut() else {
                break;
            };
            let f = &mut fifos[out];
            let ok = if K == ET {
                deliver_set(
                    tree, &pay, item, f, cx, mem, c, work_left, wake, &cons, trace,
                )
            } else {
                let beats = match K {
                    CT => pay.beats(pay.children_bits(item.ops[0])),
                    PMU => pay.beats(pay.bounded_bits(item.ops[0], item.ops[1])),
                    BDU => pay.beats(pay.spans_bits(item.ops[1])),
                    _ => pay.beats(pay.pixel_bits()),
                };
                if f.can_push(beats) {
                    let ready = f.push(*item, beats, c);
                    trace.ev(c, EventKind::Push, out as u16, item.id(), beats);
                    cons.wake(wake, ready);
                    true
                } else {
                    false
                }
            };
            if !ok {
                st.stall_now = true;
                break;
            }
            if unblock {
                // Held whole while blocked: everything not ready then is as much later.
                let s = st.blocked_since;
                if st.stall_mode {
                    st.pipe.shift(s, c - s);
                    if st.busy_until > s {
                        st.busy_until += c - s;
                    }
                }
                st.blocked_since = u64::MAX;
                unblock = false;
            }
            if let Some(item) = st.pipe.pop() {
                trace.ev(c, EventKind::Retire, K as u16, item.id(), 0);
            }
        }
        if st.stall_now && st.blocked_since == u64::MAX {
            st.blocked_since = c;
        }
        if !st.frozen()
            && c >= st.busy_until
            && st.pipe.len() < st.capacity
            && let Some(mut item) = fifos[input].pop(c)
        {
            trace.ev(c, EventKind::Pop, input as u16, item.id(), 0);
            if producer_waits {
                Self::wake_at(wake, producer, c);
            }
            let (n, ready) = match K {
                CT | PMU | ET => {
                    let n = item.ops[match K {
                        CT => 0,
                        PMU => 1,
                        _ => 2,
                    }];
                    let occ = st.occupancy(n);
                    st.busy_until = c + occ;
                    // The last operation issues an interval before the port frees.
                    let iv = st.timing.interval.max(1) as u64;
                    (n, c + occ - iv + st.timing.latency as u64)
                }
                BDU => {
                    st.busy_until = c + 1;
                    let n = item.ops[0];
                    (n, c + charge::depth_duration(&st.timing, n))
                }
                _ => {
                    st.busy_until = c + 1;
                    let rs = &cfg.units.root_solver;
                    let ray = item.ops[2].checked_sub(1).map(|i| &tree.rays[i as usize]);
                    let end = c + charge::ray_duration(ray, rs);
                    let mut ready = end;
                    let mut by = 0;
                    let n = ray.map_or(0, |r| r.evals_total());
                    if let Some(r) = ray {
                        for (f, u) in fus.iter_mut().enumerate() {
                            if r.fu[f] > 0 {
                                let done = u.book(c, r.fu[f]);
                                if done > ready {
                                    (ready, by) = (done, f);
                                }
                            }
                        }
                        let bytes = Self::record_bytes(records, &pay, &r.evals);
                        if bytes > 0 {
                            let done = mem.read(c, bytes, Traffic::Records);
                            if done > ready {
                                (ready, by) = (done, 3);
                            }
                        }
                    }
                    st.c.waits[by] += ready - end;
                    (n, ready)
                }
            };
            item.next = 0;
            st.c.items += 1;
            st.c.ops += n as u64;
            trace.ev(c, EventKind::Issue, K as u16, item.id(), n);
            st.pipe.push(ready, item);
        }
        wake[K] = st.classify(c, fifos[input].head_ready());
    }

    /// One context issues its next tile; an idle context first steals the oldest tile of
    /// another context's stack, and an idle context whose stack ran dry asks memory for
    /// its last spilled entry.
    #[inline(always)]
    fn dispatch(&mut self, c: u64) {
        let Self {
            cx,
            fifos,
            mem,
            wake,
            trace,
            pay,
            ..
        } = self;
        let n = cx.ctx.len();
        let rr = cx.rr;
        let mut acted = false;
        let mut next_refill = u64::MAX;
        // Round-robin indices without a division per step.
        let wrap = |i: usize| if i >= n { i - n } else { i };
        // One pass in round-robin order from `rr`: the first idle context with nothing
        // at all (it steals) and the first idle context with a tile (it issues); every
        // idle context whose stack ran dry starts its refill.
        let (mut thief, mut ready) = (None, None);
        let mut seen = 0;
        let all = cx.offchip > 0;
        for k in 0..n {
            if seen == cx.idle {
                break;
            }
            let i = wrap(rr + k);
            let ctx = &mut cx.ctx[i];
            if ctx.in_flight {
                continue;
            }
            seen += 1;
            if ctx.stack.is_empty() && ctx.refill.is_none() && !ctx.spilled.is_empty() {
                let e = ctx.spilled.pop().unwrap_or_default();
                let bytes = charge::bytes(pay.tile_bits(e.q));
                let at = mem.read(c, bytes, Traffic::Refills);
                cx.stats.refills += 1;
                cx.stats.refill_wait += at - c;
                trace.ev(c, EventKind::Refill, i as u16, e.id(), (at - c) as u32);
                ctx.refill = Some((at, e));
                acted = true;
            }
            let holds = !ctx.stack.is_empty() || ctx.refill.is_some_and(|r| r.0 <= c);
            if let Some((at, _)) = ctx.refill
                && at > c
            {
                next_refill = next_refill.min(at);
            }
            if ctx.stack.is_empty() && ctx.spilled.is_empty() && ctx.refill.is_none() {
                thief.get_or_insert(k);
            } else if holds {
                ready.get_or_insert(k);
            }
            if !all && thief.is_some() && ready.is_some() {
                break;
            }
        }
        if let Some(k) = thief {
            let i = wrap(rr + k);
            for d in 1..n {
                let j = wrap(i + d);
                let need = if cx.ctx[j].in_flight { 1 } else { 2 };
                if cx.ctx[j].stack.len() >= need {
                    let mut t = cx.ctx[j].stack.remove(0);
                    acted = true;
                    t.ctx = i as u16;
                    trace.ev(c, EventKind::Steal, i as u16, t.id(), j as u32);
                    cx.ctx[i].stack.push(t);
                    cx.stats.max_stack = cx.stats.max_stack.max(1);
                    // The thief now holds a tile: it issues if it comes first.
                    ready = Some(ready.map_or(k, |r| r.min(k)));
                    break;
                }
            }
        }
        if let Some(k) = ready {
            let i = wrap(rr + k);
            let ctx = &cx.ctx[i];
            let top = match ctx.stack.last() {
                Some(t) => *t,
                None => ctx.refill.map(|r| r.1).unwrap_or_default(),
            };
            let bytes = charge::bytes(pay.tile_bits(top.q));
            let beats = pay.beats(pay.tile_bits(top.q));
            if fifos[CTX_TO_CT].can_push(beats) {
                let from_stack = !cx.ctx[i].stack.is_empty();
                if from_stack {
                    cx.settle_entries(c);
                    cx.ctx[i].stack.pop();
                    cx.pool -= bytes;
                    cx.entries -= 1;
                } else {
                    cx.ctx[i].refill = None;
                    if cx.ctx[i].spilled.is_empty() {
                        cx.offchip -= 1;
                    }
                }
                let mut t = top;
                t.ctx = i as u16;
                cx.acquire(i, c);
                trace.ev(c, EventKind::StackPop, i as u16, t.id(), 0);
                let at = fifos[CTX_TO_CT].push(t, beats, c);
                trace.ev(c, EventKind::Push, CTX_TO_CT as u16, t.id(), beats);
                Self::wake_at(wake, CT, at);
                cx.rr = wrap(i + 1);
                acted = true;
                if cx.dispatch_blocked_since != u64::MAX {
                    cx.stats.dispatch_blocked += c - cx.dispatch_blocked_since;
                    cx.dispatch_blocked_since = u64::MAX;
                }
            } else if cx.dispatch_blocked_since == u64::MAX {
                cx.dispatch_blocked_since = c;
            }
        }
        // Nothing changes for dispatch until it acts again, a refill arrives or a
        // neighbour wakes it (a tile back from the envelope tester, room in `ctx_to_ct`).
        wake[DISPATCH] = if acted { c + 1 } else { next_refill };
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
        let row = std::array::from_fn(|l| self.fifos[l].occupancy() as u32);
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
                (self.fifos[s.input].head_ready() <= c) as u64,
                s.busy_now as u64,
                s.stall_now as u64,
            ]);
        }
        for &l in &self.links {
            vals.push(self.fifos[l].occupancy() as u64);
        }
        if let Some(v) = self.vcd.as_mut() {
            v.sample(c, &vals);
        }
    }
}

/// The pixels of child tile `(x, y)` at `level` inside the image.
fn pixels_inside(tree: &WorkTree, level: u32, x: u32, y: u32) -> u32 {
    let side = 1u32 << (tree.levels - level);
    let (x0, y0) = (x * side, y * side);
    side.min(tree.width.saturating_sub(x0)) * side.min(tree.height.saturating_sub(y0))
}

/// The envelope tester delivers tile `set`'s children at cycle `c`: surviving pixel
/// children into `out` (false, with `set.next` at the first one not delivered, when `out`
/// is full), surviving tile children onto their context's stack, culled children to the
/// framebuffer as background; then the context is free.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn deliver_set(
    tree: &WorkTree,
    pay: &Payload,
    set: &mut Item,
    out: &mut Fifo<Item>,
    cx: &mut Contexts,
    mem: &mut Memory,
    c: u64,
    work_left: &mut u64,
    wake: &mut [u64; 7],
    bdu: &ConsumerWake,
    trace: &mut Trace,
) -> bool {
    let levels = tree.levels;
    let child_level = set.level as u32 + 1;
    if child_level == levels {
        while set.next < 4 {
            let k = set.next as usize;
            if set.survivors & (1 << k) != 0 {
                let (x, y) = child_position(set.x, set.y, CHILDREN[k]);
                let item = Item::pixel(tree, x, y);
                let beats = pay.beats(pay.leaf_bits(item.q));
                if !out.can_push(beats) {
                    return false;
                }
                let ready = out.push(item, beats, c);
                trace.ev(c, EventKind::Push, ET_TO_BDU as u16, item.id(), beats);
                *work_left += 1;
                bdu.wake(wake, ready);
            }
            set.next += 1;
        }
    } else {
        for k in (0..4).rev() {
            if set.survivors & (1 << k) != 0 {
                let (x, y) = child_position(set.x, set.y, CHILDREN[k]);
                let item = Item::tile(tree, child_level, x, y, set.ctx);
                cx.push(set.ctx as usize, item, c, pay, mem, trace);
                *work_left += 1;
            }
        }
    }
    let culled = set.computed & !set.survivors;
    if culled != 0 {
        for (k, &child) in CHILDREN.iter().enumerate() {
            if culled & (1 << k) != 0 {
                let (x, y) = child_position(set.x, set.y, child);
                let n = pixels_inside(tree, child_level, x, y);
                let id = item_id(child_level, x, y);
                trace.ev(c, EventKind::Cull, ET as u16, id, n);
                cx.fills.push_back((id, n));
                cx.stats.background_pixels += n as u64;
                *work_left += n as u64;
            }
        }
        Machine::wake_at(wake, FB, c + 1);
    }
    cx.release(set.ctx as usize, c);
    *work_left -= 1;
    Machine::wake_at(wake, DISPATCH, c);
    true
}
