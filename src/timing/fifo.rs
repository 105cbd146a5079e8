//! A bounded FIFO with can-push / push / peek / pop, and the occupancy statistics its
//! tracer gathers per cycle. The occupancy at a cycle's end only changes when an item
//! enters or leaves, so the statistics are accounted at those changes for the cycles
//! since the last one: a cycle in which nothing touches the FIFO costs nothing.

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

/// A bounded queue between two units.
#[derive(Clone, Debug)]
pub struct Fifo<T> {
    name: &'static str,
    depth: usize,
    items: Ring<T>,
    stats: FifoStats,
    /// First cycle whose end-of-cycle occupancy is not yet in `stats`.
    since: u64,
}

/// Occupancy statistics of one FIFO over a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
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
}

impl<T: Copy + Default> Fifo<T> {
    /// An empty FIFO of `depth >= 1` slots.
    pub fn new(name: &'static str, depth: u32) -> Self {
        let depth = depth.max(1) as usize;
        Self {
            name,
            depth,
            items: Ring::new(depth),
            stats: FifoStats {
                depth: depth as u32,
                ..Default::default()
            },
            since: 0,
        }
    }
    /// The link's name in reports.
    pub fn name(&self) -> &'static str {
        self.name
    }
    /// Is there a free slot?
    #[inline]
    pub fn can_push(&self) -> bool {
        self.items.len() < self.depth
    }
    /// Append an item at cycle `now`; the caller must have checked [`Fifo::can_push`].
    #[inline]
    pub fn push(&mut self, item: T, now: u64) {
        debug_assert!(self.can_push(), "push into full FIFO {}", self.name);
        self.settle(now);
        self.stats.pushes += 1;
        self.items.push_back(item);
    }
    /// The oldest item.
    #[inline]
    pub fn peek(&self) -> Option<&T> {
        self.items.front()
    }
    /// Remove the oldest item at cycle `now`.
    #[inline]
    pub fn pop(&mut self, now: u64) -> Option<T> {
        if self.items.is_empty() {
            return None;
        }
        self.settle(now);
        self.items.pop_front()
    }
    /// Items held.
    #[inline]
    pub fn len(&self) -> usize {
        self.items.len()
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
            let n = self.items.len() as u32;
            self.stats.max_occupancy = self.stats.max_occupancy.max(n);
            self.stats.occupancy_sum += n as u64 * cycles;
            if n as usize >= self.depth {
                self.stats.full_cycles += cycles;
            }
        }
    }
    /// The statistics of the cycles before the last [`Fifo::settle`].
    pub fn stats(&self) -> FifoStats {
        self.stats
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounded_and_in_order() {
        let mut f = Fifo::new("t", 2);
        assert!(f.can_push());
        f.push(1, 0);
        f.push(2, 0);
        assert!(!f.can_push());
        assert_eq!(f.peek(), Some(&1));
        assert_eq!(f.pop(1), Some(1));
        f.settle(4);
        // Ends of cycle 0: 2 (full); cycles 1, 2, 3: 1.
        let s = f.stats();
        assert_eq!((s.max_occupancy, s.occupancy_sum, s.full_cycles), (2, 5, 1));
        assert_eq!(s.pushes, 2);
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
        f.push(7, 3);
        assert_eq!(f.pop(3), Some(7));
        f.push(8, 3);
        assert_eq!(f.pop(5), Some(8));
        assert_eq!(f.pop(5), None);
        f.settle(6);
        // Cycles 0-2 empty, 3-4 one item (full), 5 empty.
        let s = f.stats();
        assert_eq!((s.max_occupancy, s.occupancy_sum, s.full_cycles), (1, 2, 2));
    }
}
