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
//! The order is the keys' `Ord`, which must be total (the calendar's keys
//! end with the slot, so no two are equal): the heap's shape then never
//! shows in what it pops.

/// Children per node.
const ARITY: usize = 4;
/// `pos` of a slot not in the heap.
const ABSENT: u32 = u32::MAX;

pub struct IndexedHeap<K> {
    /// The heap, in array order: each entry is a key and its slot.
    nodes: Vec<(K, u32)>,
    /// Where each slot's key sits in `nodes`, or `ABSENT`.
    pos: Vec<u32>,
}

impl<K: Ord + Copy> IndexedHeap<K> {
    pub fn new(slots: usize) -> Self {
        assert!(slots < ABSENT as usize, "too many slots");
        IndexedHeap {
            nodes: Vec::with_capacity(slots),
            pos: vec![ABSENT; slots],
        }
    }

    /// Sets `slot`'s key, inserting it or moving it.
    pub fn set(&mut self, slot: usize, key: K) {
        match self.pos[slot] {
            ABSENT => {
                let at = self.nodes.len();
                self.nodes.push((key, slot as u32));
                self.pos[slot] = at as u32;
                self.sift_up(at);
            }
            at => {
                let at = at as usize;
                let old = self.nodes[at].0;
                self.nodes[at].0 = key;
                if key < old {
                    self.sift_up(at);
                } else {
                    self.sift_down(at);
                }
            }
        }
    }

    /// Removes `slot`'s key, if it has one.
    pub fn remove(&mut self, slot: usize) -> Option<K> {
        let at = self.pos[slot];
        if at == ABSENT {
            return None;
        }
        Some(self.take(at as usize))
    }

    /// The least key and its slot, removed.
    pub fn pop(&mut self) -> Option<(usize, K)> {
        let slot = self.nodes.first()?.1 as usize;
        Some((slot, self.take(0)))
    }

    /// `slot`'s key.
    #[cfg(test)]
    fn get(&self, slot: usize) -> Option<K> {
        match self.pos[slot] {
            ABSENT => None,
            at => Some(self.nodes[at as usize].0),
        }
    }

    #[cfg(test)]
    fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Removes the node at `at`: the last node takes its place and moves
    /// whichever way restores the order.
    fn take(&mut self, at: usize) -> K {
        let (key, slot) = self.nodes.swap_remove(at);
        self.pos[slot as usize] = ABSENT;
        if at < self.nodes.len() {
            self.pos[self.nodes[at].1 as usize] = at as u32;
            if self.nodes[at].0 < key {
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
            if self.nodes[parent].0 <= node.0 {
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
            let last = (first + ARITY).min(n);
            let mut least = first;
            for c in first + 1..last {
                if self.nodes[c].0 < self.nodes[least].0 {
                    least = c;
                }
            }
            if node.0 <= self.nodes[least].0 {
                break;
            }
            self.place(at, self.nodes[least]);
            at = least;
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
                }
            }
            assert_eq!(heap.len(), model.len());
            assert_eq!(heap.get(slot), key_of[slot]);
        }
    }
}
