//! The open list of the searches (modules `astar` and `jps`).
//!
//! Order: lowest `f` first; among equal `f`, the entry pushed last (last in, first out,
//! which favours depth like the usual larger-`g` rule). An entry is never ranked below the
//! `f` of the entry popped before it was pushed (`f = max(f, f_current)`): a consistent
//! heuristic guarantees that up to rounding, and the clamp keeps the order monotone. The
//! Python twins order a `heapq` by the same keys, so both backends pop the same sequence.
//!
//! A* pops `f` in non-decreasing order and every entry it pushes lies within two steps of
//! the current `f`, so a binary heap's `log n` per operation is avoidable. Entries go to a
//! ring of narrow buckets (a fraction of a cell wide, see [`OpenList::new`]), each a stack.
//! Path costs are exact step counts (module `steps`), so on an 8-connected grid with the
//! octile heuristic a bucket holds a single `f`: it is then exactly a last-in-first-out
//! stack, and pushes and pops are O(1). A bucket holding several `f` values (the Euclidean
//! heuristic makes most `f` distinct) is sorted when its turn comes; buckets are narrow, so
//! it holds a handful of entries. Entries beyond the ring (long jump-point edges) wait in an
//! overflow heap. Whatever the path, the pop order is exactly the order above.

use std::cmp::{Ordering, Reverse};
use std::collections::BinaryHeap;

/// The ring spans this many cells of `f`, more than the `2 sqrt 2` a single A* step adds.
const SPAN_CELLS: usize = 4;

/// An open-list entry: estimate `f` (cells, `>= 0`), the cell, a payload the search carries
/// along (its cost so far), and the push sequence number that breaks ties.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Entry {
    pub(crate) f: f64,
    pub(crate) payload: u64,
    pub(crate) cell: u32,
    seq: u32,
}

impl PartialEq for Entry {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for Entry {}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Entry {
    /// Lower `f` first, then the newer entry (larger `seq`). `f >= 0`, so its bits order
    /// like its value.
    #[inline]
    fn cmp(&self, other: &Self) -> Ordering {
        (self.f.to_bits(), other.seq).cmp(&(other.f.to_bits(), self.seq))
    }
}

/// The open list: push `(f, cell, payload)`, pop entries in the order of the module docs.
pub(crate) struct OpenList {
    /// `f` (cells) of the last pop; pushes are clamped to it.
    current: f64,
    seq: u32,
    /// Bucket number of the current minimum.
    base: u64,
    /// Whether the current bucket holds several `f` values and lives in `sorted`.
    mixed: bool,
    /// The current bucket when mixed, sorted so that the next entry is the last.
    sorted: Vec<Entry>,
    /// The stack of every ring slot.
    stacks: Vec<Vec<Entry>>,
    /// Bit `s` set when ring slot `s` is non-empty (the current slot excepted).
    occupied: Vec<u64>,
    /// Buckets per cell of `f`, and ring size minus one (the ring size is a power of two).
    per_cell: f64,
    mask: usize,
    overflow: BinaryHeap<Reverse<Entry>>,
    /// Scratch list of entries moving from `overflow` into the ring.
    admitted: Vec<Entry>,
    len: usize,
}

impl OpenList {
    /// An open list holding `cell` with estimate `f` (cells) and `payload`, for a search on
    /// a grid whose longer side is `extent` cells.
    ///
    /// Buckets are `1 / extent` cell wide (a power of two between 1/64 and 1/1024): distinct
    /// octile `f` values `a + b sqrt 2` crowd closer as paths get longer, and a narrow
    /// bucket keeps them apart. A small grid gets a small ring, cheap to set up.
    pub(crate) fn new(f: f64, cell: u32, payload: u64, extent: usize) -> Self {
        let per_cell = extent.clamp(64, 1024).next_power_of_two();
        let ring = per_cell * SPAN_CELLS;
        let mut open = Self {
            current: f,
            seq: 0,
            base: (f * per_cell as f64) as i64 as u64,
            mixed: false,
            sorted: Vec::new(),
            stacks: (0..ring).map(|_| Vec::new()).collect(),
            occupied: vec![0; ring / 64],
            per_cell: per_cell as f64,
            mask: ring - 1,
            overflow: BinaryHeap::new(),
            admitted: Vec::new(),
            len: 0,
        };
        open.push(f, cell, payload);
        open
    }

    /// As [`OpenList::new`], reusing the buffers of `old` (a finished search's list) when
    /// its ring has the size this search needs: a search touches thousands of buckets, and
    /// allocating their stacks afresh each time was a visible share of a search.
    pub(crate) fn restart(old: Option<Self>, f: f64, cell: u32, payload: u64, extent: usize) -> Self {
        let per_cell = extent.clamp(64, 1024).next_power_of_two();
        let Some(mut open) = old.filter(|o| o.mask + 1 == per_cell * SPAN_CELLS) else {
            return Self::new(f, cell, payload, extent);
        };
        open.current = f;
        open.seq = 0;
        open.base = (f * open.per_cell) as i64 as u64;
        open.mixed = false;
        open.sorted.clear();
        open.stacks.iter_mut().for_each(Vec::clear);
        open.occupied.fill(0);
        open.overflow.clear();
        open.admitted.clear();
        open.len = 0;
        open.push(f, cell, payload);
        open
    }

    /// Adds `cell` with estimate `f` (cells) and `payload`.
    #[inline(always)]
    pub(crate) fn push(&mut self, f: f64, cell: u32, payload: u64) {
        self.seq += 1;
        self.len += 1;
        let f = f.max(self.current);
        let entry = Entry {
            f,
            payload,
            cell,
            seq: self.seq,
        };
        let b = self.bucket(f);
        let slot = (b as usize) & self.mask;
        if b == self.base {
            if f == self.current && !self.mixed {
                // The common case on open ground: the `f` of the (single-valued) current
                // bucket, which is a stack.
                self.stacks[slot].push(entry);
            } else {
                self.push_current(slot, entry);
            }
        } else if b - self.base <= self.mask as u64 {
            // Whether the bucket holds a single `f` is checked when its turn comes.
            self.occupied[slot / 64] |= 1 << (slot % 64);
            self.stacks[slot].push(entry);
        } else {
            self.overflow.push(Reverse(entry));
        }
    }

    /// Pushes into the current bucket an entry whose `f` is not the current one.
    #[cold]
    fn push_current(&mut self, slot: usize, entry: Entry) {
        if !self.mixed {
            // The current bucket is a stack of the current `f` (or empty): from now on it
            // holds two values and is kept sorted.
            self.sort_slot(slot);
        }
        let at = self.sorted.partition_point(|e| *e > entry);
        self.sorted.insert(at, entry);
    }

    /// Removes and returns the next entry, or `None` when empty.
    #[inline(always)]
    pub(crate) fn pop(&mut self) -> Option<Entry> {
        loop {
            let entry = if self.mixed {
                self.sorted.pop()
            } else {
                self.stacks[(self.base as usize) & self.mask].pop()
            };
            if let Some(entry) = entry {
                self.len -= 1;
                self.current = entry.f;
                return Some(entry);
            }
            if self.len == 0 {
                return None;
            }
            self.advance();
        }
    }

    /// Bucket number of estimate `f` (cells, `>= 0`).
    #[inline]
    fn bucket(&self, f: f64) -> u64 {
        // Through i64: `f * per_cell` is far below 2^63, and that conversion is cheaper.
        (f * self.per_cell) as i64 as u64
    }

    /// Moves the stack of ring slot `slot` (the current one) into `sorted`.
    fn sort_slot(&mut self, slot: usize) {
        // Swap buffers rather than copy: the emptied `sorted` becomes the slot's stack.
        std::mem::swap(&mut self.sorted, &mut self.stacks[slot]);
        self.sorted.sort_unstable_by(|a, b| b.cmp(a));
        self.mixed = true;
    }

    /// Moves `base` to the next non-empty bucket, admitting overflow entries into the ring.
    #[cold]
    fn advance(&mut self) {
        let next_ring = self.next_occupied();
        let next_over = self.overflow.peek().map(|e| self.bucket(e.0.f));
        self.base = match (next_ring, next_over) {
            (Some(a), Some(b)) => a.min(b),
            (Some(a), None) | (None, Some(a)) => a,
            (None, None) => unreachable!("advance on an empty open list"),
        };
        // Admitted entries leave the heap in pop order; pushing them in reverse puts the
        // first on top of its stack, so a single-valued bucket stays a valid stack (nothing
        // was pushed to these slots directly: they were beyond the ring until now).
        let mut admitted = std::mem::take(&mut self.admitted);
        while let Some(&Reverse(entry)) = self.overflow.peek() {
            if self.bucket(entry.f) - self.base > self.mask as u64 {
                break;
            }
            self.overflow.pop();
            admitted.push(entry);
        }
        for &entry in admitted.iter().rev() {
            let slot = (self.bucket(entry.f) as usize) & self.mask;
            self.occupied[slot / 64] |= 1 << (slot % 64);
            self.stacks[slot].push(entry);
        }
        admitted.clear();
        self.admitted = admitted;
        let slot = (self.base as usize) & self.mask;
        self.occupied[slot / 64] &= !(1 << (slot % 64));
        self.mixed = false;
        let stack = &self.stacks[slot];
        if stack.iter().any(|e| e.f != stack[0].f) {
            self.sort_slot(slot);
        }
    }

    /// Bucket number of the first non-empty ring slot after `base`, if any.
    fn next_occupied(&self) -> Option<u64> {
        let here = (self.base as usize) & self.mask;
        let start = (here + 1) & self.mask;
        let words = self.occupied.len();
        let mut word = start / 64;
        let mut bits = self.occupied[word] & (u64::MAX << (start % 64));
        for _ in 0..=words {
            if bits != 0 {
                let slot = word * 64 + bits.trailing_zeros() as usize;
                return Some(self.base + ((slot + self.mask + 1 - here) & self.mask) as u64);
            }
            word = (word + 1) % words;
            bits = self.occupied[word];
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_rng::Lcg;

    /// The open list pops exactly what a binary heap ordered by `(f, newest first)` pops,
    /// with the clamp of the module docs, on random streams of pushes and pops, also when
    /// restarted from a list left with entries in it.
    #[test]
    fn pops_in_heap_order() {
        let mut rng = Lcg::new(3);
        let mut next = || rng.unit();
        let mut previous: Option<OpenList> = None;
        for round in 0..200 {
            // Coarse values make exact ties common; long jumps exercise the overflow heap.
            let spread = [0.01, 3.0, 40.0][round % 3];
            // Consecutive rounds often share a ring size, so lists are reused as well.
            let extent = [10, 100, 5000][(round / 2) % 3];
            let mut open = OpenList::restart(previous.take(), 1.0, 0, 0, extent);
            let mut model: BinaryHeap<Reverse<(u64, Reverse<u32>, u32)>> = BinaryHeap::new();
            let (mut seq, mut current) = (1u32, 1.0f64);
            model.push(Reverse((1.0f64.to_bits(), Reverse(1), 0)));
            for step in 1..400u32 {
                if next() < 0.6 {
                    let f = (current + (next() * spread * 8.0).floor() / 8.0).max(current);
                    seq += 1;
                    open.push(f, step, step as u64);
                    model.push(Reverse((f.to_bits(), Reverse(seq), step)));
                } else {
                    let want = model.pop().map(|Reverse((f, _, cell))| (f64::from_bits(f), cell));
                    let got = open.pop().map(|e| (e.f, e.cell));
                    assert_eq!(got, want);
                    if let Some((f, _)) = want {
                        current = f;
                    }
                }
            }
            previous = Some(open);
        }
    }
}
