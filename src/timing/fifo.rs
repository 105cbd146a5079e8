//! A bounded FIFO with can-push / push / peek / pop, and the occupancy statistics its
//! tracer gathers once per cycle.

use std::collections::VecDeque;

/// A bounded queue between two units.
#[derive(Clone, Debug)]
pub struct Fifo<T> {
    name: &'static str,
    depth: usize,
    items: VecDeque<T>,
    stats: FifoStats,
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

impl<T> Fifo<T> {
    /// An empty FIFO of `depth >= 1` slots.
    pub fn new(name: &'static str, depth: u32) -> Self {
        let depth = depth.max(1) as usize;
        Self {
            name,
            depth,
            items: VecDeque::with_capacity(depth),
            stats: FifoStats {
                depth: depth as u32,
                ..Default::default()
            },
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
    /// Append an item; the caller must have checked [`Fifo::can_push`].
    #[inline]
    pub fn push(&mut self, item: T) {
        debug_assert!(self.can_push(), "push into full FIFO {}", self.name);
        self.stats.pushes += 1;
        self.items.push_back(item);
    }
    /// The oldest item.
    #[inline]
    pub fn peek(&self) -> Option<&T> {
        self.items.front()
    }
    /// Remove the oldest item.
    #[inline]
    pub fn pop(&mut self) -> Option<T> {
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
    /// Sample the occupancy at a cycle's end, `cycles` times over (for skipped idle spans).
    #[inline]
    pub fn trace(&mut self, cycles: u64) {
        let n = self.items.len() as u32;
        self.stats.max_occupancy = self.stats.max_occupancy.max(n);
        self.stats.occupancy_sum += n as u64 * cycles;
        if n as usize >= self.depth {
            self.stats.full_cycles += cycles;
        }
    }
    /// The statistics so far.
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
        f.push(1);
        f.push(2);
        assert!(!f.can_push());
        f.trace(1);
        assert_eq!(f.peek(), Some(&1));
        assert_eq!(f.pop(), Some(1));
        f.trace(3);
        let s = f.stats();
        assert_eq!((s.max_occupancy, s.occupancy_sum, s.full_cycles), (2, 5, 1));
    }
}
