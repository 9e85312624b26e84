//! A 4-ary min-heap of at most one key per slot, addressed by slot index:
//! the calendar's storage.
//!
//! Why not a crate: `priority-queue` (used before) and `keyed_priority_queue`
//! find an item's place through a hash map, and that hashing, with their
//! heapify, was 10-20 % of the kernel's time (docs/perf.md). Slots here are
//! dense indices `0..n`, so a plain position array does the same job with
//! no hashing. Four children per node halve the tree's depth against a
//! binary heap; a sift-down compares four keys that share a cache line or
//! two, and a rescheduled robot's key mostly moves a few levels.
//!
//! A pop leaves its node in place until the next heap operation that is
//! not a `set` of that slot: the calendar's loop pops a robot's event and
//! then reschedules the same robot, and that `set` overwrites the node in
//! place with one sift, instead of moving the last leaf to the root,
//! sifting it down, and sifting the new key up again.
//!
//! The order is the keys' `Ord`, then the slot: every node differs in its
//! slot, so the order is total and the heap's shape never shows in what it
//! pops. (The calendar's key leaves the slot out for that reason: a node
//! of a 64-bit time, a 64-bit tail and the slot is 24 bytes, so a node's
//! four children take a cache line and a half.)

/// Children per node.
const ARITY: usize = 4;
/// `pos` of a slot not in the heap.
const ABSENT: u32 = u32::MAX;

pub struct IndexedHeap<K> {
    /// The heap, in array order: each entry is a key and its slot.
    nodes: Vec<(K, u32)>,
    /// Where each slot's key sits in `nodes`, or `ABSENT`.
    pos: Vec<u32>,
    /// The slot popped last, whose node is still in `nodes` (a valid heap
    /// entry that no query reports) until it is set again or settled.
    popped: Option<u32>,
}

impl<K: Ord + Copy> IndexedHeap<K> {
    pub fn new(slots: usize) -> Self {
        assert!(slots < ABSENT as usize, "too many slots");
        IndexedHeap {
            nodes: Vec::with_capacity(slots),
            pos: vec![ABSENT; slots],
            popped: None,
        }
    }

    /// Sets `slot`'s key, inserting it or moving it.
    pub fn set(&mut self, slot: usize, key: K) {
        if self.popped == Some(slot as u32) {
            // Its node is still in the heap: overwritten below.
            self.popped = None;
        }
        match self.pos[slot] {
            ABSENT => {
                let at = self.nodes.len();
                self.nodes.push((key, slot as u32));
                self.pos[slot] = at as u32;
                self.sift_up(at);
            }
            at => {
                let at = at as usize;
                let old = self.nodes[at];
                self.nodes[at].0 = key;
                if self.nodes[at] < old {
                    self.sift_up(at);
                } else {
                    self.sift_down(at);
                }
            }
        }
    }

    /// Removes `slot`'s key, if it has one.
    pub fn remove(&mut self, slot: usize) -> Option<K> {
        if self.popped == Some(slot as u32) {
            self.settle();
            return None;
        }
        let at = self.pos[slot];
        if at == ABSENT {
            return None;
        }
        Some(self.take(at as usize))
    }

    /// The least key and its slot, removed (for the heap's users; its node
    /// goes at the next operation other than a `set` of the slot).
    pub fn pop(&mut self) -> Option<(usize, K)> {
        self.settle();
        let &(key, slot) = self.nodes.first()?;
        self.popped = Some(slot);
        Some((slot as usize, key))
    }

    /// Removes the last popped node if its slot was not set since.
    fn settle(&mut self) {
        if let Some(slot) = self.popped.take() {
            self.take(self.pos[slot as usize] as usize);
        }
    }

    /// `slot`'s key.
    #[cfg(test)]
    fn get(&self, slot: usize) -> Option<K> {
        match self.pos[slot] {
            _ if self.popped == Some(slot as u32) => None,
            ABSENT => None,
            at => Some(self.nodes[at as usize].0),
        }
    }

    #[cfg(test)]
    fn len(&self) -> usize {
        self.nodes.len() - usize::from(self.popped.is_some())
    }

    /// Removes the node at `at`: the last node takes its place and moves
    /// whichever way restores the order.
    fn take(&mut self, at: usize) -> K {
        let (key, slot) = self.nodes.swap_remove(at);
        self.pos[slot as usize] = ABSENT;
        if at < self.nodes.len() {
            self.pos[self.nodes[at].1 as usize] = at as u32;
            if self.nodes[at] < (key, slot) {
                self.sift_up(at);
            } else {
                self.sift_down(at);
            }
        }
        key
    }

    fn sift_up(&mut self, mut at: usize) {
        let node = self.nodes[at];
        while at > 0 {
            let parent = (at - 1) / ARITY;
            if self.nodes[parent] <= node {
                break;
            }
            self.place(at, self.nodes[parent]);
            at = parent;
        }
        self.place(at, node);
    }

    fn sift_down(&mut self, mut at: usize) {
        let node = self.nodes[at];
        let n = self.nodes.len();
        loop {
            let first = at * ARITY + 1;
            if first >= n {
                break;
            }
            let kids = &self.nodes[first..(first + ARITY).min(n)];
            // The least child: a full node's four as two pairs and their
            // winners (independent comparisons), a short last one in turn.
            // Keys are distinct (slots differ), so either way finds the same.
            let least = if let [a, b, c, d] = kids {
                let ab = if b < a { 1 } else { 0 };
                let cd = if d < c { 3 } else { 2 };
                if kids[cd] < kids[ab] {
                    cd
                } else {
                    ab
                }
            } else {
                let mut least = 0;
                for c in 1..kids.len() {
                    if kids[c] < kids[least] {
                        least = c;
                    }
                }
                least
            };
            let (child, at_child) = (kids[least], first + least);
            if node <= child {
                break;
            }
            self.place(at, child);
            at = at_child;
        }
        self.place(at, node);
    }

    #[inline]
    fn place(&mut self, at: usize, node: (K, u32)) {
        self.pos[node.1 as usize] = at as u32;
        self.nodes[at] = node;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use std::collections::BTreeMap;

    /// Random sets, removals and pops against a `BTreeMap` model: the heap
    /// pops exactly the model's least key every time.
    #[test]
    fn agrees_with_an_ordered_map() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let slots = 37;
        let mut heap = IndexedHeap::new(slots);
        let mut model: BTreeMap<(u32, usize), ()> = BTreeMap::new();
        let mut key_of = vec![None; slots];
        for _ in 0..20_000 {
            let slot = rng.random_range(0..slots);
            match rng.random_range(0..4) {
                0 | 1 => {
                    let key = (rng.random_range(0..50u32), slot);
                    if let Some(old) = key_of[slot].replace(key) {
                        model.remove(&old);
                    }
                    model.insert(key, ());
                    heap.set(slot, key);
                }
                2 => {
                    let want = key_of[slot].take();
                    if let Some(k) = want {
                        model.remove(&k);
                    }
                    assert_eq!(heap.remove(slot), want);
                }
                _ => {
                    let want = model.pop_first().map(|(k, _)| (k.1, k));
                    if let Some((s, _)) = want {
                        key_of[s] = None;
                    }
                    assert_eq!(heap.pop(), want);
                    // The calendar's pattern: the popped slot rescheduled
                    // at once, while its node is still in the heap.
                    if let (Some((s, _)), true) = (want, rng.random_bool(0.5)) {
                        let key = (rng.random_range(0..50u32), s);
                        key_of[s] = Some(key);
                        model.insert(key, ());
                        heap.set(s, key);
                    }
                }
            }
            assert_eq!(heap.len(), model.len());
            assert_eq!(heap.get(slot), key_of[slot]);
        }
    }
}
