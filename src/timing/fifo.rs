//! A bounded FIFO of beats with can-push / push / peek / pop, and the occupancy
//! statistics (and histogram) its tracer gathers per cycle. The occupancy at a cycle's
//! end only changes when an item enters or leaves, so the statistics are accounted at
//! those changes for the cycles since the last one: a cycle in which nothing touches
//! the FIFO costs nothing.

/// A queue of at most a fixed number of `Copy` items in a power-of-two ring: the timing
/// model's FIFOs and unit pipelines are bounded, so a push never grows storage and the
/// wrap is a mask (no capacity check or branchy wrap as in a growable `VecDeque`).
#[derive(Clone, Debug)]
pub struct Ring<T> {
    slots: Box<[T]>,
    head: usize,
    len: usize,
}

impl<T: Copy + Default> Ring<T> {
    /// An empty ring holding up to `capacity` items (at least one).
    pub fn new(capacity: usize) -> Self {
        Self {
            slots: vec![T::default(); capacity.max(1).next_power_of_two()].into_boxed_slice(),
            head: 0,
            len: 0,
        }
    }
    #[inline(always)]
    fn mask(&self) -> usize {
        self.slots.len() - 1
    }
    /// Items held.
    #[inline(always)]
    pub fn len(&self) -> usize {
        self.len
    }
    /// Holds nothing?
    #[inline(always)]
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Items it can hold.
    #[inline(always)]
    pub fn capacity(&self) -> usize {
        self.slots.len()
    }
    /// Twice the capacity, the items kept in order (a FIFO holding items larger than a
    /// beat holds fewer items than its depth, so this is rare: only oversized items).
    pub fn grow(&mut self) {
        let mut slots = vec![T::default(); 2 * self.slots.len()].into_boxed_slice();
        for (k, s) in slots.iter_mut().enumerate().take(self.len) {
            *s = self.slots[(self.head + k) & self.mask()];
        }
        self.slots = slots;
        self.head = 0;
    }
    /// The oldest item.
    #[inline(always)]
    pub fn front(&self) -> Option<&T> {
        (self.len > 0).then(|| &self.slots[self.head])
    }
    /// The oldest item, to update in place.
    #[inline(always)]
    pub fn front_mut(&mut self) -> Option<&mut T> {
        (self.len > 0).then(|| &mut self.slots[self.head])
    }
    /// Append an item; the caller keeps within the capacity given to [`Ring::new`].
    #[inline(always)]
    pub fn push_back(&mut self, item: T) {
        debug_assert!(self.len < self.slots.len(), "ring overflow");
        let i = (self.head + self.len) & self.mask();
        self.slots[i] = item;
        self.len += 1;
    }
    /// Remove the oldest item.
    #[inline(always)]
    pub fn pop_front(&mut self) -> Option<T> {
        if self.len == 0 {
            return None;
        }
        let item = self.slots[self.head];
        self.head = (self.head + 1) & self.mask();
        self.len -= 1;
        Some(item)
    }
}

/// Most occupancy-histogram buckets a FIFO keeps; a deeper FIFO's occupancies from
/// `HISTOGRAM_CAP - 1` on share the last bucket.
pub const HISTOGRAM_CAP: usize = 1 << 16;

/// A bounded queue between two units, counted in beats of the link's width: an item of
/// `k` beats takes `k` entries, and the link moves one beat per cycle, so an item pushed
/// at cycle `c` is ready for its consumer `k` cycles after the link finished the one
/// before it (or after `c`).
#[derive(Clone, Debug)]
pub struct Fifo<T> {
    name: &'static str,
    depth: usize,
    items: Ring<(u64, u32, T)>,
    /// Beats held.
    beats: usize,
    /// The cycle the last item pushed is ready (the link is busy until then).
    tail_ready: u64,
    stats: FifoStats,
    /// First cycle whose end-of-cycle occupancy is not yet in `stats`.
    since: u64,
    /// The smallest depth that answers every [`Fifo::can_push`] so far as this one did
    /// (see [`Fifo::depth_needed`]).
    needed: u32,
}

/// Occupancy statistics of one FIFO over a run (occupancies in beats).
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct FifoStats {
    /// Configured depth.
    pub depth: u32,
    /// Largest occupancy seen at a cycle's end.
    pub max_occupancy: u32,
    /// Sum of occupancies at cycle ends (mean = sum / cycles).
    pub occupancy_sum: u64,
    /// Cycles that ended with the FIFO full.
    pub full_cycles: u64,
    /// Items that passed through.
    pub pushes: u64,
    /// Beats that passed through.
    pub beats: u64,
    /// Cycles that ended with each occupancy (index: beats held).
    pub histogram: Vec<u64>,
}

impl<T: Copy + Default> Fifo<T> {
    /// An empty FIFO of `depth >= 1` beats.
    pub fn new(name: &'static str, depth: u32) -> Self {
        let depth = depth.max(1) as usize;
        Self {
            name,
            depth,
            items: Ring::new(depth),
            beats: 0,
            tail_ready: 0,
            stats: FifoStats {
                depth: depth as u32,
                histogram: vec![0; (depth + 1).min(HISTOGRAM_CAP)],
                ..Default::default()
            },
            since: 0,
            needed: 1,
        }
    }
    /// The link's name in reports.
    pub fn name(&self) -> &'static str {
        self.name
    }
    /// Is there room for an item of `beats` beats? An item larger than the whole FIFO
    /// enters it when it is empty (it streams through), so no item waits for ever.
    #[inline]
    pub fn can_push(&self, beats: u32) -> bool {
        self.beats + beats as usize <= self.depth || self.beats == 0
    }
    /// The smallest depth at which every [`Fifo::can_push`] so far gets the answer it got
    /// at this FIFO's depth: a refusal stays one at a smaller depth, an item into an empty
    /// FIFO always enters, and an item that entered beside others needs the beats they
    /// fill together (every `can_push` that says yes is followed by that push, so the
    /// pushes see them all). Nothing else of the machine reads a FIFO's depth, so a run
    /// with any depth from this one up to the configured one is the same run, cycle for
    /// cycle (what the FIFO-depth search uses).
    pub fn depth_needed(&self) -> u32 {
        self.needed
    }
    /// Append an item of `beats` beats at cycle `now`; the caller must have checked
    /// [`Fifo::can_push`]. Returns the cycle it is ready for the consumer.
    #[inline(always)]
    pub fn push(&mut self, item: T, beats: u32, now: u64) -> u64 {
        debug_assert!(self.can_push(beats), "push into full FIFO {}", self.name);
        self.settle(now);
        if self.beats > 0 {
            self.needed = self.needed.max((self.beats + beats as usize) as u32);
        }
        self.stats.pushes += 1;
        self.stats.beats += beats as u64;
        let ready = self.tail_ready.max(now) + beats.max(1) as u64;
        self.tail_ready = ready;
        if self.items.len() == self.items.capacity() {
            self.items.grow();
        }
        self.items.push_back((ready, beats, item));
        self.beats += beats as usize;
        ready
    }
    /// The oldest item.
    #[inline]
    pub fn peek(&self) -> Option<&T> {
        self.items.front().map(|e| &e.2)
    }
    /// The cycle the oldest item is ready for the consumer (`u64::MAX`: empty).
    #[inline]
    pub fn head_ready(&self) -> u64 {
        self.items.front().map_or(u64::MAX, |e| e.0)
    }
    /// Remove the oldest item at cycle `now` if it is ready.
    #[inline(always)]
    pub fn pop(&mut self, now: u64) -> Option<T> {
        if self.head_ready() > now {
            return None;
        }
        self.settle(now);
        let (_, beats, item) = self.items.pop_front()?;
        self.beats -= beats as usize;
        Some(item)
    }
    /// Items held.
    #[inline]
    pub fn len(&self) -> usize {
        self.items.len()
    }
    /// Beats held.
    #[inline]
    pub fn occupancy(&self) -> usize {
        self.beats
    }
    /// Holds nothing?
    #[inline]
    pub fn is_empty(&self) -> bool {
        self.items.is_empty()
    }
    /// Account the cycles before `now` (whose end-of-cycle occupancy is the current one)
    /// in the statistics.
    #[inline]
    pub fn settle(&mut self, now: u64) {
        if now > self.since {
            let cycles = now - self.since;
            self.since = now;
            let n = self.beats as u32;
            self.stats.max_occupancy = self.stats.max_occupancy.max(n);
            self.stats.occupancy_sum += n as u64 * cycles;
            if self.beats >= self.depth {
                self.stats.full_cycles += cycles;
            }
            let h = &mut self.stats.histogram;
            let last = h.len() - 1;
            h[self.beats.min(last)] += cycles;
        }
    }
    /// The statistics of the cycles before the last [`Fifo::settle`].
    pub fn stats(&self) -> &FifoStats {
        &self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounded_and_in_order() {
        let mut f = Fifo::new("t", 2);
        assert!(f.can_push(1));
        assert_eq!(f.push(1, 1, 0), 1);
        // The link is busy with the first beat: the second is ready a cycle later.
        assert_eq!(f.push(2, 1, 0), 2);
        assert!(!f.can_push(1));
        assert_eq!(f.peek(), Some(&1));
        assert_eq!(f.pop(0), None, "not ready before its beat crossed");
        assert_eq!(f.pop(1), Some(1));
        f.settle(4);
        // Ends of cycle 0: 2 (full); cycles 1, 2, 3: 1.
        let s = f.stats();
        assert_eq!((s.max_occupancy, s.occupancy_sum, s.full_cycles), (2, 5, 1));
        assert_eq!(s.pushes, 2);
        assert_eq!(s.histogram, vec![0, 3, 1]);
    }

    #[test]
    fn ring_keeps_order_across_the_wrap() {
        let mut r = Ring::new(3);
        let mut model = std::collections::VecDeque::new();
        for i in 0..40u32 {
            // Fill to three, drain to one, over and over: the head wraps many times.
            if model.len() < 3 && i % 5 != 4 {
                r.push_back(i);
                model.push_back(i);
            } else {
                assert_eq!(r.pop_front(), model.pop_front());
            }
            assert_eq!(r.len(), model.len());
            assert_eq!(r.front(), model.front());
        }
        while let Some(x) = model.pop_front() {
            assert_eq!(r.pop_front(), Some(x));
        }
        assert!(r.is_empty() && r.pop_front().is_none());
    }

    #[test]
    fn changes_within_a_cycle_count_once() {
        let mut f = Fifo::new("t", 1);
        f.push(7, 1, 3);
        assert_eq!(f.pop(4), Some(7));
        f.push(8, 1, 4);
        assert_eq!(f.pop(5), Some(8));
        assert_eq!(f.pop(5), None);
        f.settle(6);
        // Cycles 0-2 empty, 3 one item, 4 one item (popped and pushed), 5 empty.
        let s = f.stats();
        assert_eq!((s.max_occupancy, s.occupancy_sum, s.full_cycles), (1, 2, 2));
    }

    #[test]
    fn items_take_their_beats() {
        let mut f = Fifo::new("t", 4);
        assert_eq!(f.push(1, 3, 0), 3);
        assert!(!f.can_push(2) && f.can_push(1));
        assert_eq!(f.pop(2), None);
        assert_eq!(f.pop(3), Some(1));
        // An item larger than the FIFO passes when it is empty.
        assert!(f.can_push(9));
        assert_eq!(f.push(2, 9, 3), 12);
        assert!(!f.can_push(1));
        assert_eq!(f.occupancy(), 9);
    }
}
