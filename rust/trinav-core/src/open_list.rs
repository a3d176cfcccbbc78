//! The open list of [`crate::astar`] and [`crate::jps`].
//!
//! Order: lowest `f` first; among equal `f`, the entry pushed last (last in, first out,
//! which favours depth like the usual larger-`g` rule). An entry is never ranked below the
//! `f` of the entry popped before it was pushed (`f = max(f, f_current)`): a consistent
//! heuristic guarantees that up to rounding, and the clamp keeps the order monotone. The
//! Python twins order a `heapq` by the same keys, so both backends pop the same sequence.
//!
//! The cost of a textbook binary heap is avoided twice over. Entries with `f` equal to the
//! current `f` (most successors on open ground, where moving toward the goal keeps `f`) go
//! on a stack: O(1) in, O(1) out, and exactly the LIFO order. The rest go to a monotone
//! bucket queue.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// The open list: push `(f, cell)`, pop cells in the order described in the module docs.
pub(crate) struct OpenList {
    current: f64,
    seq: u32,
    plateau: Vec<u32>,
    later: BucketQueue,
}

impl OpenList {
    /// An open list holding `first` with estimate `f` (m), on a grid of `resolution` (m).
    pub(crate) fn new(resolution: f64, f: f64, first: u32) -> Self {
        let mut open = Self {
            current: f,
            seq: 0,
            plateau: Vec::with_capacity(256),
            later: BucketQueue::new(resolution),
        };
        open.later.base = (f * open.later.inv_width) as u64;
        open.push(f, first);
        open
    }

    /// Adds `cell` with estimate `f` (m).
    #[inline]
    pub(crate) fn push(&mut self, f: f64, cell: u32) {
        self.seq += 1;
        let f = f.max(self.current);
        if f == self.current {
            self.plateau.push(cell);
        } else {
            self.later.push(Key::new(f, self.seq, cell));
        }
    }

    /// Removes and returns the next cell, or `None` when empty.
    #[inline]
    pub(crate) fn pop(&mut self) -> Option<u32> {
        if let Some(cell) = self.plateau.pop() {
            return Some(cell);
        }
        let key = self.later.pop()?;
        self.current = key.f();
        Some(key.idx())
    }
}

/// A heap entry packed into one integer: `f` bits, then `u32::MAX - seq` (newest first),
/// then the cell index. `f >= 0`, so its IEEE bits order like its value and one `u128`
/// comparison orders entries.
#[derive(Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
struct Key(u128);

impl Key {
    #[inline]
    fn new(f: f64, seq: u32, idx: u32) -> Self {
        debug_assert!(f >= 0.0);
        Self(((f.to_bits() as u128) << 64) | (((u32::MAX - seq) as u128) << 32) | idx as u128)
    }

    #[inline]
    fn f(self) -> f64 {
        f64::from_bits((self.0 >> 64) as u64)
    }

    #[inline]
    fn idx(self) -> u32 {
        self.0 as u32
    }
}

/// A monotone bucket queue with exactly the pop order of a binary heap on [`Key`].
///
/// A* pops entries in non-decreasing `f` (the heuristic is consistent), so the queue keeps
/// a ring of buckets of width `resolution / BUCKETS_PER_CELL` ahead of the current minimum:
/// entries for future buckets are appended in O(1) and only the current bucket is a (small)
/// binary heap. Entries beyond the ring (long jump-point edges) wait in an overflow heap and
/// move into the ring as it advances. Pop order is the exact order of [`Key`].
struct BucketQueue {
    inv_width: f64,
    base: u64,
    current: BinaryHeap<Reverse<Key>>,
    ring: Vec<Vec<Reverse<Key>>>,
    overflow: BinaryHeap<Reverse<Key>>,
    len: usize,
}

const RING: u64 = 256;
const BUCKETS_PER_CELL: f64 = 64.0;

impl BucketQueue {
    fn new(resolution: f64) -> Self {
        let inv_width = BUCKETS_PER_CELL / resolution;
        Self {
            inv_width,
            base: 0,
            current: BinaryHeap::with_capacity(256),
            ring: (0..RING).map(|_| Vec::new()).collect(),
            overflow: BinaryHeap::new(),
            len: 0,
        }
    }

    #[inline]
    fn bucket(&self, e: Key) -> u64 {
        (e.f() * self.inv_width) as u64
    }

    #[inline]
    fn push(&mut self, e: Key) {
        self.len += 1;
        let b = self.bucket(e);
        // `b < base` only through rounding of f by an ulp: it still belongs to the minimum.
        if b <= self.base {
            self.current.push(Reverse(e));
        } else if b - self.base < RING {
            self.ring[(b % RING) as usize].push(Reverse(e));
        } else {
            self.overflow.push(Reverse(e));
        }
    }

    #[inline]
    fn pop(&mut self) -> Option<Key> {
        loop {
            if let Some(Reverse(e)) = self.current.pop() {
                self.len -= 1;
                return Some(e);
            }
            if self.len == 0 {
                return None;
            }
            self.base += 1;
            if self.len == self.overflow.len() {
                // Only far entries are left: jump straight to the first of them.
                let first = self.overflow.peek().map(|e| self.bucket(e.0)).expect("non-empty");
                self.base = self.base.max(first);
            }
            // The ring's far end moved: admit overflow entries that now fall inside it.
            while let Some(&Reverse(e)) = self.overflow.peek() {
                let b = self.bucket(e);
                if b >= self.base + RING {
                    break;
                }
                self.overflow.pop();
                if b <= self.base {
                    self.current.push(Reverse(e));
                } else {
                    self.ring[(b % RING) as usize].push(Reverse(e));
                }
            }
            let slot = (self.base % RING) as usize;
            if !self.ring[slot].is_empty() {
                let mut next = std::mem::take(&mut self.ring[slot]);
                next.extend(self.current.drain());
                let spent = std::mem::replace(&mut self.current, BinaryHeap::from(next));
                // Recycle the emptied heap's allocation for a later bucket.
                self.ring[slot] = spent.into_vec();
            }
        }
    }
}
