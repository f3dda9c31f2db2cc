//! The FIFO of queued events: a ring of slots that an event is written into in place.
//!
//! A `VecDeque<(u32, Value)>` builds each event on the stack and copies it into the ring,
//! reading back in wide loads what was just written in narrow stores (the signal id, the tag
//! byte, the payload); a processor cannot forward such stores to the load, which then waits
//! for them to reach the cache. Most events carry a number and are delivered a few dozen
//! instructions after they were queued, so a slot keeps a [`Scalar`] in fields of its own,
//! written from registers and read back the same way; other values go in the slot's `value`.

use skyrs_api::{Scalar, Value};

/// One queued event: the signal's global port id and its payload, a number in `scalar` or
/// (when `scalar` is `None`) any value in `value`.
struct Event {
    signal: u32,
    scalar: Option<Scalar>,
    value: Value,
}

/// A FIFO of events. A slot's `value` is `Value::Unit` unless it holds a queued non-number, so
/// writing one needs no drop.
pub(super) struct EventQueue {
    slots: Vec<Event>,
    /// The slot of the oldest event.
    head: usize,
    len: usize,
}

impl EventQueue {
    /// A queue with room for `capacity` events (rounded up to a power of two) before it grows.
    pub(super) fn with_capacity(capacity: usize) -> Self {
        Self {
            slots: empty_slots(capacity.max(1).next_power_of_two()),
            head: 0,
            len: 0,
        }
    }

    pub(super) fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Queues `value` on `signal`.
    #[inline]
    pub(super) fn push(&mut self, signal: u32, value: Value) {
        let slot = self.free_slot();
        slot.signal = signal;
        slot.scalar = None;
        // A free slot holds a unit: nothing to drop.
        std::mem::forget(std::mem::replace(&mut slot.value, value));
        self.queued();
    }

    /// Queues the number `value` on `signal`, written straight into its slot.
    #[inline]
    pub(super) fn push_scalar(&mut self, signal: u32, value: Scalar) {
        let slot = self.free_slot();
        slot.signal = signal;
        slot.scalar = Some(value);
        self.queued();
    }

    /// The oldest event, taken out of the queue.
    #[inline]
    pub(super) fn pop(&mut self) -> Option<(u32, Value)> {
        if self.len == 0 {
            return None;
        }
        let mask = self.slots.len() - 1;
        let slot = &mut self.slots[self.head & mask];
        self.head = (self.head + 1) & mask;
        self.len -= 1;
        let value = match slot.scalar {
            Some(scalar) => scalar.value(),
            None => std::mem::take(&mut slot.value),
        };
        Some((slot.signal, value))
    }

    /// Drops every queued event.
    pub(super) fn clear(&mut self) {
        while self.pop().is_some() {}
        self.head = 0;
    }

    /// The slot the next event goes into. There always is one: the ring grows when a push
    /// fills it, so that a push writes before any call (nothing it holds must outlive one).
    #[inline]
    fn free_slot(&mut self) -> &mut Event {
        let mask = self.slots.len() - 1;
        &mut self.slots[(self.head + self.len) & mask]
    }

    /// Counts the event just written into [`free_slot`](Self::free_slot).
    #[inline]
    fn queued(&mut self) {
        self.len += 1;
        if self.len == self.slots.len() {
            self.grow();
        }
    }

    /// Doubles the ring, which is full, keeping the events in order from slot 0.
    #[cold]
    #[inline(never)]
    fn grow(&mut self) {
        let n = self.slots.len();
        self.slots.rotate_left(self.head);
        self.slots.extend(empty_slots(n));
        self.head = 0;
    }
}

fn empty_slots(n: usize) -> Vec<Event> {
    (0..n)
        .map(|_| Event {
            signal: 0,
            scalar: None,
            value: Value::Unit,
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn popped(q: &mut EventQueue) -> Vec<(u32, String)> {
        std::iter::from_fn(|| q.pop())
            .map(|(s, v)| (s, format!("{v:?}")))
            .collect()
    }

    #[test]
    fn first_in_first_out_across_growth_and_wrap_around() {
        let mut q = EventQueue::with_capacity(2);
        q.push_scalar(1, Scalar::from(0.5));
        q.push(2, Value::Vector(vec![1.0, 2.0]));
        assert_eq!(q.pop().map(|(s, _)| s), Some(1));
        // Wraps around the end of the ring, then grows with the head in the middle.
        q.push_scalar(3, Scalar::from(7_i64));
        q.push_scalar(4, Scalar::from(true));
        q.push(5, Value::Text("x".into()));
        assert!(!q.is_empty());
        assert_eq!(
            popped(&mut q),
            vec![
                (2, "[1.0, 2.0]".to_string()),
                (3, "7".to_string()),
                (4, "true".to_string()),
                (5, "\"x\"".to_string()),
            ]
        );
        assert!(q.is_empty());
        assert_eq!(q.pop().map(|(s, _)| s), None);
    }

    #[test]
    fn clear_drops_what_is_queued_and_the_queue_is_usable_after() {
        let mut q = EventQueue::with_capacity(4);
        q.push(1, Value::Vector(vec![1.0]));
        q.push_scalar(2, Scalar::from(()));
        q.clear();
        assert!(q.is_empty());
        q.push_scalar(3, Scalar::from(-1.0));
        assert_eq!(popped(&mut q), vec![(3, "-1".to_string())]);
    }
}
