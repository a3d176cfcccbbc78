//! The broad phase of [`super::World`]: exact nearest-obstacle queries in bounded memory.
//!
//! Two structures over the distinct obstacles (exact duplicates are stored once), kept in
//! the tree's order so that neighbours in space are neighbours in memory:
//!
//! * a bounding-volume hierarchy ([`super::tree`]) that answers any query exactly by
//!   depth-first branch and bound (the slow path), and builds the grid;
//! * a uniform grid of square cells over the bounds (the fast path). A cell lists the
//!   obstacles that can be nearest to some point of it: obstacle `j` is listed when its lowest
//!   signed distance over the cell does not exceed `U`, the smallest over all obstacles (and
//!   the bounds) of the highest signed distance over the cell, so no unlisted obstacle can be
//!   nearest anywhere in it. The list is sorted by that lowest distance, circles first (the
//!   common case, scanned with their data inline), then the other shapes; a query scans its
//!   cell's list and stops at the first entry whose lowest distance cannot beat the best
//!   found, usually after one to three entries.
//!
//! Each list is found by one tree search per cell (shrinking `U` as obstacles are met), so
//! the build costs about one nearest query per cell, not one distance per cell and obstacle.
//! A cell whose list would exceed [`CELL_CAP`] entries, or whose search meets too many
//! obstacles, or that comes after the lists have used up [`ITEM_BUDGET`] entries per cell
//! on average, is marked as overflowing and answered by the tree.
//!
//! Memory: the grid has at most [`max_cells`]`(n)` cells for `n` distinct obstacles
//! (`32 n` clamped to `4096 ..= 65536` up to [`EMBED_LIMIT`] = 32768 obstacles, `n` up to
//! `2^20` beyond), each a 16-byte header plus on average at most [`ITEM_BUDGET`] = 12
//! entries. Up to [`EMBED_LIMIT`] obstacles a circle's entry holds the circle (32 bytes) and
//! a box's the box (40 bytes), so that the common query reads no other memory; other entries
//! take 8 bytes; beyond, every entry takes 8. So the grid takes at most
//! `16 + 12 * 40 = 496` bytes per cell, 32.5 MB, up to 32768 obstacles, and at most
//! `16 + 12 * 8 = 112` bytes per obstacle beyond (117 MB at most). Each obstacle adds 48
//! bytes (its shape) and about 30 for the tree; each polygon edge 56 bytes. Measured: 180,000
//! random circles take 33 MB in all (`docs/geometry.md`).
//!
//! Exactness: every bound is computed on the cell grown by a tolerance `tol` (`1e-12` times
//! the largest magnitude in the world, far above the rounding of the formulas) and widened
//! by it, so a point that rounding places in a neighbouring cell, or a distance rounded
//! either way, still finds its nearest obstacle: the fast path returns bit for bit what a
//! scan over all obstacles returns.

use super::shapes::{box_sd, circle_sd, Prim, Rect, Shapes, P2};
use super::tree::Tree;
pub(crate) use super::tree::{Visit, RINGS};
use crate::cancel::{Cancel, Every};
use crate::error::Result;
use std::collections::HashSet;
use std::hash::BuildHasherDefault;

/// Most entries a cell lists before it is answered by the tree instead.
pub const CELL_CAP: usize = 32;
/// Average entries per cell the grid may hold in total.
pub const ITEM_BUDGET: usize = 12;
/// Largest number of distinct obstacles whose circles are listed with their data inline.
pub const EMBED_LIMIT: usize = 1 << 15;
/// Obstacles a cell's search may meet before the cell is answered by the tree.
const VISIT_LIMIT: usize = 32 * CELL_CAP;
/// Circle count of an overflowing cell.
const OVERFLOW: u32 = u32::MAX;

/// Most grid cells for `n` distinct obstacles.
pub fn max_cells(n: usize) -> usize {
    if n <= 1 << 15 {
        (32 * n).clamp(1 << 12, 1 << 16)
    } else {
        n.min(super::MAX_INDEX_CELLS)
    }
}

/// One distinct obstacle: its shape and its number (the smallest among its duplicates).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Entry {
    pub prim: Prim,
    pub id: u32,
}

/// A cell's candidate other than a circle: the entry and its lowest distance over the
/// cell, rounded down.
#[derive(Debug, Clone, Copy)]
struct Item {
    lowest: f32,
    entry: u32,
}

/// A cell's candidate circle, its data inline: `[x, y, r]`, the lowest distance over the
/// cell rounded down, and the entry.
#[derive(Debug, Clone, Copy)]
struct CircleItem {
    c: [f64; 3],
    lowest: f32,
    entry: u32,
}

/// A cell's candidate box, its data inline: `[xmin, xmax, ymin, ymax]`, the lowest distance
/// over the cell rounded down, and the entry.
#[derive(Debug, Clone, Copy)]
struct BoxItem {
    b: [f64; 4],
    lowest: f32,
    entry: u32,
}

/// Where a cell's candidates are: its circles, boxes and other shapes each start at
/// `first[k]` of their list; `counts` packs their numbers (at most [`CELL_CAP`], a byte
/// each) as `circles | boxes << 8 | others << 16`, or is [`OVERFLOW`].
#[derive(Debug, Clone, Copy)]
struct Header {
    first: [u32; 3],
    counts: u32,
}

impl Header {
    const OVER: Header = Header {
        first: [0; 3],
        counts: OVERFLOW,
    };
}

/// See the module documentation.
#[derive(Debug, Clone, Default)]
pub(crate) struct Index {
    origin: P2,
    inv_cell: f64,
    cell: f64,
    cols: usize,
    rows: usize,
    /// Per cell, row-major; an [`OVERFLOW`] count sends the query to the tree.
    cells: Vec<Header>,
    /// Circles and boxes with their data inline, in worlds of at most [`EMBED_LIMIT`]
    /// distinct obstacles; in larger ones they are listed like the other shapes (less
    /// memory).
    circle_items: Vec<CircleItem>,
    box_items: Vec<BoxItem>,
    items: Vec<Item>,
    entries: Vec<Entry>,
    tree: Tree,
    tol: f64,
}

/// Largest `f32` not above `x`.
fn f32_down(x: f64) -> f32 {
    let f = x as f32;
    if (f as f64) > x {
        f.next_down()
    } else {
        f
    }
}

/// A multiply-rotate hasher (the `FxHash` scheme) for the duplicate keys: the keys are
/// our own coordinates, not attacker-chosen, and SipHash made the check a tenth of the
/// build.
#[derive(Default)]
struct Fx(u64);

impl std::hash::Hasher for Fx {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for c in bytes.chunks(8) {
            let mut w = [0u8; 8];
            w[..c.len()].copy_from_slice(c);
            self.write_u64(u64::from_le_bytes(w));
        }
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = (self.0.rotate_left(5) ^ v).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }
    fn write_u8(&mut self, v: u8) {
        self.write_u64(v as u64);
    }
    fn write_usize(&mut self, v: usize) {
        self.write_u64(v as u64);
    }
}

/// Key under which exact duplicates collide.
#[derive(PartialEq, Eq, Hash)]
enum Key {
    Fixed(u8, [u64; 4]),
    Polygon(Vec<u64>),
}

fn key(shapes: &Shapes, prim: &Prim) -> Key {
    // `+ 0.0` turns -0.0 into 0.0: the same shape.
    let bits = |a: &[f64]| {
        let mut k = [0u64; 4];
        for (o, v) in k.iter_mut().zip(a) {
            *o = (v + 0.0).to_bits();
        }
        k
    };
    match prim {
        Prim::Circle(c) => Key::Fixed(0, bits(c)),
        Prim::Box(b) => Key::Fixed(1, bits(b)),
        Prim::Wall(w) => Key::Fixed(2, bits(w)),
        Prim::Polygon { start, len } => Key::Polygon(
            shapes.edges[*start as usize..(*start + *len) as usize]
                .iter()
                .flat_map(|e| [(e.v[0] + 0.0).to_bits(), (e.v[1] + 0.0).to_bits()])
                .collect(),
        ),
    }
}

#[inline(always)]
fn point_rect(p: P2) -> Rect {
    Rect {
        x0: p[0],
        x1: p[0],
        y0: p[1],
        y1: p[1],
    }
}

/// `best` lowered by the listed circles, scanned until none can beat it.
#[inline(always)]
fn scan_circles(items: &[CircleItem], p: P2, mut best: f64) -> f64 {
    for it in items {
        if it.lowest as f64 >= best {
            break;
        }
        let d = circle_sd(&it.c, p);
        // A plain comparison (one minsd); d is never NaN for a finite p.
        best = if d < best { d } else { best };
    }
    best
}

/// `best` lowered by the listed boxes.
#[inline(always)]
fn scan_boxes(items: &[BoxItem], p: P2, mut best: f64) -> f64 {
    for it in items {
        if it.lowest as f64 >= best {
            break;
        }
        let d = box_sd(&it.b, p);
        best = if d < best { d } else { best };
    }
    best
}

/// The slow path of [`Index::distance_below`], called from the caller's inner loop. On
/// x86-64 it uses the Windows calling convention, which keeps `xmm6`-`xmm15` across the
/// call: with the default one, which keeps no vector register, the mere presence of this
/// cold call in the DWA's lane loop made that loop about 10 % slower (its values went to
/// memory), with this one about 2 %. It has no panic path (a panic could not unwind
/// through it).
#[cfg(target_arch = "x86_64")]
#[cold]
#[inline(never)]
extern "win64" fn distance_slow(index: &Index, shapes: &Shapes, x: f64, y: f64, best: f64) -> f64 {
    index.distance_slow(shapes, [x, y], best)
}

#[cfg(not(target_arch = "x86_64"))]
#[cold]
#[inline(never)]
fn distance_slow(index: &Index, shapes: &Shapes, x: f64, y: f64, best: f64) -> f64 {
    index.distance_slow(shapes, [x, y], best)
}

impl Index {
    /// Builds the index of `shapes` inside `bounds` (`[xmin, xmax, ymin, ymax]`);
    /// `magnitude` is the largest absolute coordinate or radius of the world.
    ///
    /// # Errors
    /// [`crate::Error::Interrupted`] when `cancel` asks to stop.
    pub fn build(shapes: &Shapes, bounds: [f64; 4], magnitude: f64, cancel: &dyn Cancel) -> Result<Self> {
        let tol = 1e-12 * magnitude.max(1.0);
        let mut ticks = Every::new(cancel, 4096);
        let mut seen: HashSet<Key, BuildHasherDefault<Fx>> =
            HashSet::with_capacity_and_hasher(shapes.prims.len(), Default::default());
        let mut unique: Vec<(Rect, Entry)> = Vec::with_capacity(shapes.prims.len());
        for (id, prim) in shapes.prims.iter().enumerate() {
            ticks.tick()?;
            if seen.insert(key(shapes, prim)) {
                let entry = Entry {
                    prim: *prim,
                    id: id as u32,
                };
                unique.push((shapes.aabb(prim), entry));
            }
        }
        drop(seen);
        let mut index = Index {
            tol,
            ..Index::default()
        };
        if unique.is_empty() {
            return Ok(index);
        }
        ticks.tick()?;
        let boxes: Vec<Rect> = unique.iter().map(|u| u.0).collect();
        let (tree, order) = Tree::new(&boxes);
        drop(boxes);
        index.tree = tree;
        index.entries = order.iter().map(|&k| unique[k as usize].1).collect();
        drop(unique);
        ticks.tick()?;
        index.build_grid(shapes, bounds, cancel)?;
        Ok(index)
    }

    fn build_grid(&mut self, shapes: &Shapes, b: [f64; 4], cancel: &dyn Cancel) -> Result<()> {
        let [xmin, xmax, ymin, ymax] = b;
        let (w, h) = (xmax - xmin, ymax - ymin);
        let target = max_cells(self.entries.len());
        let mut cell = (w * h / target as f64).sqrt().max(w.max(h) / target as f64);
        if !(cell > 0.0 && (1.0 / cell).is_finite()) {
            return Ok(()); // bounds too thin for a grid: the tree answers everything
        }
        let cols = ((w / cell).ceil() as usize).clamp(1, target);
        let rows = ((h / cell).ceil() as usize).clamp(1, target);
        cell = (w / cols as f64).max(h / rows as f64);
        let ncells = cols * rows;
        let budget = ITEM_BUDGET * ncells;
        let embed = self.entries.len() <= EMBED_LIMIT;
        let tol = self.tol;
        let mut cells = Vec::with_capacity(ncells);
        let mut gather: Vec<(f64, u32)> = Vec::new();
        let mut seed: Option<usize> = None;
        let mut ticks = Every::new(cancel, 256);
        for row in 0..rows {
            for col in 0..cols {
                ticks.tick()?;
                let r = Rect {
                    x0: xmin + col as f64 * cell,
                    x1: xmin + (col + 1) as f64 * cell,
                    y0: ymin + row as f64 * cell,
                    y1: ymin + (row + 1) as f64 * cell,
                }
                .grown(tol);
                // The bounds' signed distance is at most this anywhere in the cell, and so is
                // that of the obstacle that bounded the previous cell (a good first guess).
                let mut start = (r.x1 - xmin).min(xmax - r.x0).min(r.y1 - ymin).min(ymax - r.y0) + tol;
                if let Some(e) = seed {
                    start = start.min(shapes.highest(&self.entries[e].prim, &r) + tol);
                }
                let mut visits = 0usize;
                let mut aborted = false;
                let mut bounded_by = seed;
                gather.clear();
                let bound = self.tree.search::<true>(
                    start,
                    |node| node.lowest_over(&r) - 2.0 * tol,
                    |e, best| {
                        visits += 1;
                        let prim = &self.entries[e].prim;
                        let lo = shapes.lowest(prim, &r) - tol;
                        if lo > best {
                            return best; // its highest distance cannot be lower either
                        }
                        gather.push((lo, e as u32));
                        if gather.len() > 4 * CELL_CAP || visits > VISIT_LIMIT {
                            aborted = true;
                            return f64::NEG_INFINITY; // ends the search
                        }
                        let hi = shapes.highest(prim, &r) + tol;
                        if hi < best {
                            bounded_by = Some(e);
                            hi
                        } else {
                            best
                        }
                    },
                );
                seed = bounded_by;
                gather.retain(|&(lo, _)| lo <= bound);
                let used = self.circle_items.len() + self.box_items.len() + self.items.len();
                if aborted || gather.len() > CELL_CAP || used + gather.len() > budget {
                    cells.push(Header::OVER);
                    continue;
                }
                gather.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                let first = [
                    self.circle_items.len() as u32,
                    self.box_items.len() as u32,
                    self.items.len() as u32,
                ];
                for &(lo, e) in &gather {
                    let lowest = f32_down(lo);
                    match self.entries[e as usize].prim {
                        Prim::Circle(c) if embed => {
                            self.circle_items.push(CircleItem { c, lowest, entry: e })
                        }
                        Prim::Box(b) if embed => self.box_items.push(BoxItem { b, lowest, entry: e }),
                        _ => self.items.push(Item { lowest, entry: e }),
                    }
                }
                let nc = self.circle_items.len() as u32 - first[0];
                let nb = self.box_items.len() as u32 - first[1];
                let no = self.items.len() as u32 - first[2];
                cells.push(Header {
                    first,
                    counts: nc | nb << 8 | no << 16,
                });
            }
        }
        self.circle_items.shrink_to_fit();
        self.box_items.shrink_to_fit();
        self.items.shrink_to_fit();
        self.origin = [xmin, ymin];
        self.cell = cell;
        self.inv_cell = 1.0 / cell;
        self.cols = cols;
        self.rows = rows;
        self.cells = cells;
        Ok(())
    }

    /// `(circle items, box items, other items)` of a cell that is not overflowing (empty
    /// for one that is). No panic path: see [`distance_slow`].
    #[inline(always)]
    fn parts(&self, h: Header) -> (&[CircleItem], &[BoxItem], &[Item]) {
        if h.counts == OVERFLOW {
            return (&[], &[], &[]);
        }
        let n = |k: u32| ((h.counts >> (8 * k)) & 0xff) as usize;
        let [c, b, o] = h.first.map(|f| f as usize);
        (
            self.circle_items.get(c..c + n(0)).unwrap_or(&[]),
            self.box_items.get(b..b + n(1)).unwrap_or(&[]),
            self.items.get(o..o + n(2)).unwrap_or(&[]),
        )
    }

    /// The distinct obstacles, in index order.
    pub fn entries(&self) -> &[Entry] {
        &self.entries
    }

    /// Grid statistics: `(cols, rows, cell edge (m), listed entries, overflowing cells)`.
    pub fn stats(&self) -> (usize, usize, f64, usize, usize) {
        let over = self.cells.iter().filter(|c| c.counts == OVERFLOW).count();
        (
            self.cols,
            self.rows,
            self.cell,
            self.circle_items.len() + self.box_items.len() + self.items.len(),
            over,
        )
    }

    /// Bytes held by the grid, the entries and the tree.
    /// The rounding tolerance of the bounds (m): `1e-12` times the world's magnitude.
    pub fn tol(&self) -> f64 {
        self.tol
    }

    pub fn memory(&self) -> usize {
        self.cells.capacity() * std::mem::size_of::<Header>()
            + self.circle_items.capacity() * std::mem::size_of::<CircleItem>()
            + self.box_items.capacity() * std::mem::size_of::<BoxItem>()
            + self.items.capacity() * std::mem::size_of::<Item>()
            + self.entries.capacity() * std::mem::size_of::<Entry>()
            + self.tree.memory()
    }

    /// The header of the grid cell holding `p`, or `None` outside the grid (or no grid, or
    /// NaN).
    #[inline(always)]
    fn cell_of(&self, p: P2) -> Option<Header> {
        let col = (p[0] - self.origin[0]) * self.inv_cell;
        let row = (p[1] - self.origin[1]) * self.inv_cell;
        // Written so that NaN fails; truncation is floor for these non-negatives.
        if !(col >= 0.0 && row >= 0.0 && col < self.cols as f64 && row < self.rows as f64) {
            return None;
        }
        self.cells.get(row as usize * self.cols + col as usize).copied()
    }

    /// `min(best, distance to the nearest obstacle)` at `p`, exactly. The common case, a
    /// cell that lists circles and boxes only, is inlined into the caller; the rest is one
    /// cold call ([`distance_slow`]).
    #[inline(always)]
    pub fn distance_below(&self, shapes: &Shapes, p: P2, best: f64) -> f64 {
        let col = (p[0] - self.origin[0]) * self.inv_cell;
        let row = (p[1] - self.origin[1]) * self.inv_cell;
        // Written so that NaN fails; truncation is floor for these non-negatives.
        if col >= 0.0 && row >= 0.0 && col < self.cols as f64 && row < self.rows as f64 {
            let h = &self.cells[row as usize * self.cols + col as usize];
            // No other shapes (and not overflowing): no call.
            if h.counts >> 16 == 0 {
                let (c, nc) = (h.first[0] as usize, (h.counts & 0xff) as usize);
                let best = scan_circles(&self.circle_items[c..c + nc], p, best);
                let nb = (h.counts >> 8) as usize;
                return if nb == 0 {
                    best
                } else {
                    let b = h.first[1] as usize;
                    scan_boxes(&self.box_items[b..b + nb], p, best)
                };
            }
        }
        distance_slow(self, shapes, p[0], p[1], best)
    }

    /// [`Index::distance_below`] for a cell with other shapes, an overflowing cell or a
    /// point outside the grid. Every access is a `get`: no panic path (see the free
    /// function [`distance_slow`]).
    #[inline(always)]
    fn distance_slow(&self, shapes: &Shapes, p: P2, mut best: f64) -> f64 {
        let least = |a: f64, b: f64| if b < a { b } else { a };
        let entry = |e: usize| {
            self.entries
                .get(e)
                .map_or(f64::INFINITY, |e| shapes.sd(&e.prim, p))
        };
        if let Some(h) = self.cell_of(p) {
            if h.counts != OVERFLOW {
                let (circles, boxes, others) = self.parts(h);
                best = scan_boxes(boxes, p, scan_circles(circles, p, best));
                for it in others {
                    if it.lowest as f64 >= best {
                        break;
                    }
                    best = least(best, entry(it.entry as usize));
                }
                return best;
            }
        }
        let pt = point_rect(p);
        let tol = self.tol;
        self.tree.search::<false>(
            best,
            |node| node.lowest_over(&pt) - tol,
            |e, best| least(best, entry(e)),
        )
    }

    /// The obstacle nearest to `p` with its distance and gradient, if any is nearer than
    /// `best.0` or as near with a smaller number than `best.2`: `(distance, gradient, id)`.
    /// Ties go to the smallest obstacle number.
    pub fn nearest(&self, shapes: &Shapes, p: P2, mut best: (f64, P2, u32)) -> (f64, P2, u32) {
        let offer = |entry: usize, best: &mut (f64, P2, u32)| {
            let e = &self.entries[entry];
            let (d, g) = shapes.gradient(&e.prim, p);
            if d < best.0 || (d == best.0 && e.id < best.2) {
                *best = (d, g, e.id);
            }
        };
        if let Some(h) = self.cell_of(p) {
            if h.counts != OVERFLOW {
                let (circles, boxes, others) = self.parts(h);
                for it in circles {
                    if it.lowest as f64 > best.0 {
                        break;
                    }
                    offer(it.entry as usize, &mut best);
                }
                for it in boxes {
                    if it.lowest as f64 > best.0 {
                        break;
                    }
                    offer(it.entry as usize, &mut best);
                }
                for it in others {
                    if it.lowest as f64 > best.0 {
                        break;
                    }
                    offer(it.entry as usize, &mut best);
                }
                return best;
            }
        }
        let pt = point_rect(p);
        let tol = self.tol;
        self.tree.search::<true>(
            best.0,
            |node| node.lowest_over(&pt) - tol,
            |e, _| {
                offer(e, &mut best);
                best.0
            },
        );
        best
    }

    /// [`Index::nearest`] among the obstacles for which `keep` holds, answered by the tree
    /// alone (a cell's list leaves out obstacles that another kind, or the bounds, hide
    /// everywhere in it): only the nodes within `best.0` of `p` are visited.
    pub fn nearest_where(
        &self,
        shapes: &Shapes,
        p: P2,
        mut best: (f64, P2, u32),
        keep: impl Fn(&Prim) -> bool,
    ) -> (f64, P2, u32) {
        let pt = point_rect(p);
        let tol = self.tol;
        self.tree.search::<true>(
            best.0,
            |node| node.lowest_over(&pt) - tol,
            |e, _| {
                if let Some(en) = self.entries.get(e) {
                    if keep(&en.prim) {
                        let (d, g) = shapes.gradient(&en.prim, p);
                        if d < best.0 || (d == best.0 && en.id < best.2) {
                            best = (d, g, en.id);
                        }
                    }
                }
                best.0
            },
        );
        best
    }

    /// The obstacles of the nodes whose `lower(box) - tol` (a distance) is below `reach`,
    /// near first in rings (see [`Tree::near_first`]): `visit(box, bound)` decides on each
    /// node, `leaf` is called with each obstacle of the leaves opened.
    pub(crate) fn near_first(
        &self,
        reach: f64,
        lower: impl Fn(&Rect) -> f64,
        visit: impl FnMut(&Rect, f64) -> Visit,
        mut leaf: impl FnMut(&Prim),
    ) {
        let tol = self.tol;
        self.tree.near_first(
            reach,
            |node| lower(node) - tol,
            visit,
            |e| {
                if let Some(en) = self.entries.get(e) {
                    leaf(&en.prim);
                }
            },
        );
    }

    /// `min(best, min over obstacles of cost(obstacle))` where `cost` is bounded below by
    /// `lower(obstacle's bounding box)` (both in metres): a branch and bound over the tree.
    pub fn min_cost(&self, best: f64, lower: impl Fn(&Rect) -> f64, cost: impl Fn(&Prim) -> f64) -> f64 {
        let tol = self.tol;
        self.tree.search::<false>(
            best,
            |node| lower(node) - tol,
            |e, best| best.min(cost(&self.entries[e].prim)),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_are_as_documented() {
        use std::mem::size_of;
        assert_eq!(size_of::<Header>(), 16);
        assert_eq!(size_of::<CircleItem>(), 32);
        assert_eq!(size_of::<BoxItem>(), 40);
        assert_eq!(size_of::<Item>(), 8);
        assert_eq!(size_of::<Entry>(), 48);
    }
}
