//! The event calendar: what can happen, in which order, and the one pending
//! prediction per robot (plus one per global clock).
//!
//! Each slot (a robot, or a global clock) holds at most one scheduled event,
//! its earliest prediction. Simultaneous events are processed in the total
//! order `(time, kind rank, actor, partner, slot id)`: physical contacts first, so that every
//! robot sees a consistent geometry, then sensing, then timers, then
//! decisions, then global clocks, and the end of the mission last. A
//! prediction about another robot or a food item carries that partner's
//! epoch (or item id); when popped stale it is re-predicted, never applied.

use crate::indexed_heap::IndexedHeap;
use std::cmp::Ordering;

/// What a scheduled event is. The declaration order is the tie rank.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Event {
    /// A robot's centre crosses into grid cell `to` (bookkeeping: the
    /// robot is moved in the spatial index and re-predicted; nothing
    /// happens to it). First among simultaneous events so that every
    /// reaction at that instant sees the robot in its new cell.
    CellCross { to: u32 },
    /// Sensing "contact": two robots come within sensing reach while approaching.
    RobotContact { other: usize, other_epoch: u64 },
    /// Sensing "ir": two bodies touch while approaching (a fallback: the
    /// rays normally see the other body first).
    BodyContact { other: usize, other_epoch: u64 },
    /// Sensing "ir": a front ray of the slot's robot (or, `reverse`, of
    /// `other`) meets the other's body, while the seer drives or sweeps.
    RaySees {
        other: usize,
        other_epoch: u64,
        reverse: bool,
    },
    /// A robot touches a wall while moving into it.
    WallContact { wall: usize },
    /// Sensing "ir": a front ray meets a wall.
    RayWall { wall: usize },
    /// A capturing robot touches its target item.
    FoodTouched { slot: usize, item: u64 },
    /// A searching robot has an item within camera range.
    FoodSeen { slot: usize, item: u64 },
    /// A capturing robot's item leaves camera range (`capture_gives_up`).
    FoodOutOfRange { slot: usize, item: u64 },
    /// A delivering or returning robot's centre reaches `arrival_depth`
    /// inside the nest.
    NestEntered,
    /// An in-place turn reaches its heading.
    TurnEnd,
    /// A side-step after an avoidance is over.
    SideStepEnd,
    /// A sampled controller's check at a tick of a condition no span
    /// describes (a capturing robot side-stepping: can it touch its item
    /// before anything it sees?).
    Poll,
    /// A deadlocked robot tries to move again.
    Retry,
    /// T2 elapsed since the trip started.
    SearchTimeout,
    /// Unloading is done.
    DepositDone,
    /// A candidate per-tick foraging decision at `tick` (a tick drawn from
    /// the bound `p_bar`; accepted with probability P_f / p_bar when popped).
    Decision { tick: u64 },
    /// Start of T3 window `index` (global).
    Window { index: u64 },
    /// F(t) reaches F_d or the buffer from above (global).
    FoodLevel,
    /// The mission is over (global).
    MissionEnd,
}

impl Event {
    /// Tie rank among simultaneous events (lower first).
    pub fn rank(&self) -> u8 {
        // The reference controller's order of checks within a step: for a
        // returning robot, arrival before anything it sees; for a capturing
        // one, the grab, then T2, then losing the item; for a searching one,
        // T2, then the camera, then the IR ring; turns and timers after.
        match self {
            Event::CellCross { .. } => 0,
            Event::RobotContact { .. } => 1,
            Event::BodyContact { .. } => 2,
            Event::WallContact { .. } => 3,
            Event::FoodTouched { .. } => 4,
            Event::NestEntered => 5,
            Event::SearchTimeout => 6,
            Event::FoodSeen { .. } => 7,
            Event::FoodOutOfRange { .. } => 8,
            Event::RaySees { .. } => 9,
            Event::RayWall { .. } => 10,
            Event::TurnEnd => 11,
            Event::SideStepEnd => 12,
            Event::Poll => 13,
            Event::Retry => 14,
            Event::DepositDone => 15,
            Event::Decision { .. } => 16,
            Event::Window { .. } => 17,
            Event::FoodLevel => 18,
            Event::MissionEnd => 19,
        }
    }

    /// The robot that acts on this event when `slot` holds it, and what
    /// the event is about: a ray contact held in reverse is the other
    /// robot's sight of `slot`'s. Every other event acts on its slot.
    pub fn actor_partner(&self, slot: usize) -> (usize, usize) {
        match *self {
            Event::RaySees {
                other,
                reverse: true,
                ..
            } => (other, slot),
            Event::RaySees { other, .. } => (slot, other),
            _ => (slot, 0),
        }
    }

    /// Rank of [`Event::Decision`], the instant within a tick at which decisions are drawn.
    pub const DECISION_RANK: u8 = 16;
    /// Rank of [`Event::Poll`].
    pub const POLL_RANK: u8 = 13;
}

/// Position of an event in the total order.
///
/// The robot an event acts on (`actor`) and what it is about (`partner`)
/// come before the slot that holds it: a ray contact between two robots
/// can sit in either robot's slot (whichever was predicted last, which
/// depends on how often each was re-predicted, e.g. by the grid's cell
/// crossings), and its place in the order must not depend on which.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EventKey {
    pub t: f64,
    pub rank: u8,
    pub actor: usize,
    pub partner: usize,
    pub slot: usize,
}

impl EventKey {
    /// The key of `event` held by `slot` at `t`.
    pub fn of(t: f64, event: &Event, slot: usize) -> Self {
        let (actor, partner) = event.actor_partner(slot);
        EventKey {
            t,
            rank: event.rank(),
            actor,
            partner,
            slot,
        }
    }

    /// Where an event of `rank` that `slot`'s own robot acts on would sit
    /// at `t` (a probe of the order, and the key of a loop's start).
    pub fn at(t: f64, rank: u8, slot: usize) -> Self {
        EventKey {
            t,
            rank,
            actor: slot,
            partner: 0,
            slot,
        }
    }
}

impl Eq for EventKey {}

impl Ord for EventKey {
    fn cmp(&self, other: &Self) -> Ordering {
        self.t
            .total_cmp(&other.t)
            .then(self.rank.cmp(&other.rank))
            .then(self.actor.cmp(&other.actor))
            .then(self.partner.cmp(&other.partner))
            .then(self.slot.cmp(&other.slot))
    }
}

impl PartialOrd for EventKey {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl EventKey {
    /// The key but its slot as integers that compare as the key does: the
    /// time's bits in `f64::total_cmp` order, then rank, actor and partner
    /// packed below one another (`ID_BITS` each). The calendar's heap
    /// compares these, then the slot it stores beside them (two or three
    /// integer comparisons instead of a float and four fields).
    fn packed(&self) -> Packed {
        let b = self.t.to_bits();
        let time = if b >> 63 == 1 { !b } else { b | 1 << 63 };
        debug_assert!(self.rank < 1 << (64 - 2 * ID_BITS));
        debug_assert!(self.actor < 1 << ID_BITS && self.partner < 1 << ID_BITS);
        let id = |x: usize| x as u64 & ((1 << ID_BITS) - 1);
        let tail =
            (self.rank as u64) << (2 * ID_BITS) | id(self.actor) << ID_BITS | id(self.partner);
        Packed { time, tail }
    }
}

/// A key but its slot as two integers ([`EventKey::packed`]), ordered as
/// the one 128-bit integer they make (time above tail): a comparison is a
/// subtract-with-borrow, not two comparisons and their branches. (Stored
/// as two `u64`s, so a heap node stays 24 bytes; a `u128` would align it
/// to 32.)
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Packed {
    time: u64,
    tail: u64,
}

impl Packed {
    #[inline]
    fn wide(self) -> u128 {
        (self.time as u128) << 64 | self.tail as u128
    }
}

impl Ord for Packed {
    #[inline]
    fn cmp(&self, other: &Self) -> Ordering {
        self.wide().cmp(&other.wide())
    }
}

impl PartialOrd for Packed {
    #[inline]
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }

    #[inline]
    fn lt(&self, other: &Self) -> bool {
        self.wide() < other.wide()
    }
}

/// Bits of an actor or partner id in a packed key: a robot, a wall, an
/// item slot. Config validation keeps robots and items far below 2^29
/// (10^6 and 10^7), and 29 + 29 leave 6 bits for the rank.
const ID_BITS: u32 = 29;

/// One pending event per slot, ordered by [`EventKey`].
pub struct Calendar {
    queue: IndexedHeap<Packed>,
    /// Each slot's event and its time (its key follows from them and the
    /// slot: half the bytes of keeping the key too).
    pending: Vec<Option<(f64, Event)>>,
}

impl Calendar {
    pub fn new(slots: usize) -> Self {
        // Slot ids (robots, then the global clocks) must fit the bits
        // `EventKey::packed` gives an actor.
        assert!(slots < 1 << ID_BITS, "too many calendar slots");
        Self {
            queue: IndexedHeap::new(slots),
            pending: vec![None; slots],
        }
    }

    /// Replaces whatever `slot` had pending with `event` at time `t`.
    pub fn schedule(&mut self, slot: usize, t: f64, event: Event) {
        debug_assert!(t.is_finite(), "event time must be finite");
        // A re-prediction that finds what is pending already (its partner
        // moved, its own motion did not) leaves the heap as it is: the same
        // key at the same place. (Bits, not `==`: -0 and +0 order apart.)
        if let Some((pt, pe)) = self.pending[slot] {
            if pt.to_bits() == t.to_bits() && pe == event {
                return;
            }
        }
        let key = EventKey::of(t, &event, slot);
        self.pending[slot] = Some((t, event));
        self.queue.set(slot, key.packed());
    }

    /// Removes `slot`'s pending event, if any.
    pub fn cancel(&mut self, slot: usize) {
        self.pending[slot] = None;
        self.queue.remove(slot);
    }

    /// The earliest event, removed from the calendar.
    pub fn pop(&mut self) -> Option<(EventKey, Event)> {
        let (slot, _) = self.queue.pop()?;
        let (t, event) = self.pending[slot].take().expect("queued slot has an event");
        Some((EventKey::of(t, &event, slot), event))
    }

    /// What `slot` has pending.
    pub fn pending(&self, slot: usize) -> Option<(f64, Event)> {
        self.pending[slot]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ties_break_by_rank_then_slot() {
        let mut c = Calendar::new(4);
        c.schedule(3, 1.0, Event::MissionEnd);
        c.schedule(2, 1.0, Event::NestEntered);
        c.schedule(1, 1.0, Event::NestEntered);
        c.schedule(
            0,
            2.0,
            Event::RobotContact {
                other: 1,
                other_epoch: 0,
            },
        );
        let order: Vec<usize> = std::iter::from_fn(|| c.pop().map(|(k, _)| k.slot)).collect();
        assert_eq!(order, vec![1, 2, 3, 0]);
    }

    /// The packed key the heap compares orders exactly as `EventKey`'s
    /// `Ord` does, negative and zero times included.
    #[test]
    fn packed_keys_order_as_keys() {
        let times = [-2.5, -0.0, 0.0, 1e-300, 0.1, 0.1 + 1e-17, 3.0, 1e9];
        let mut keys = Vec::new();
        for &t in &times {
            for (rank, actor, partner, slot) in
                [(0, 0, 0, 0), (9, 3, 7, 7), (9, 7, 3, 3), (16, 2, 0, 2)]
            {
                keys.push(EventKey {
                    t,
                    rank,
                    actor,
                    partner,
                    slot,
                });
            }
        }
        for a in &keys {
            for b in &keys {
                let packed = |k: &EventKey| (k.packed(), k.slot as u32);
                assert_eq!(a.cmp(b), packed(a).cmp(&packed(b)), "{a:?} {b:?}");
            }
        }
    }

    #[test]
    fn rescheduling_replaces() {
        let mut c = Calendar::new(2);
        c.schedule(0, 5.0, Event::Retry);
        c.schedule(0, 1.0, Event::SideStepEnd);
        c.schedule(1, 3.0, Event::Retry);
        let (k, e) = c.pop().unwrap();
        assert_eq!((k.slot, k.t, e), (0, 1.0, Event::SideStepEnd));
        c.cancel(1);
        assert!(c.pop().is_none());
    }
}
