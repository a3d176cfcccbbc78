//! A bounding-volume hierarchy over the obstacles' bounding boxes.
//!
//! Built top down: each node splits its obstacles at the median of their box centres
//! along the longer side of the centres' extent (so the depth is `log2(n / LEAF)` whatever
//! the layout, duplicates included), down to leaves of at most [`LEAF`] obstacles. The
//! obstacles are reordered so that every leaf's are consecutive, which also keeps
//! neighbours in space together in memory. Nodes are stored depth first (a node's left
//! child follows it); about 20 bytes per obstacle; the build costs `O(n log n)`, about
//! 50 ms for 180,000 obstacles.
//!
//! The search is a plain loop with a fixed stack and no panic path (every access is a
//! `get`), since it runs inside the distance query's slow path (see `index.rs`).
//! parry2d's `Bvh` was measured for this role and is not used: it builds in about 0.15 s
//! for 180,000 boxes and its best-first search goes through closures behind a call
//! (`docs/geometry.md`).

use super::shapes::Rect;

/// Obstacles per leaf, at most.
pub(crate) const LEAF: usize = 4;

/// `b == 0`: an inner node, right child at `a` (the left one follows this node);
/// `b > 0`: a leaf with the obstacles `a .. a + b` (in tree order).
#[derive(Debug, Clone, Copy)]
struct Node {
    r: Rect,
    a: u32,
    b: u32,
}

/// See the module documentation.
#[derive(Debug, Clone, Default)]
pub(crate) struct Tree {
    nodes: Vec<Node>,
}

impl Tree {
    /// The tree over obstacles with bounding boxes `boxes`, and the tree order: position
    /// `k` of the tree holds obstacle `order[k]` of `boxes`.
    pub fn new(boxes: &[Rect]) -> (Tree, Vec<u32>) {
        // Centres (doubled) beside the obstacle numbers: the splits move these values, not
        // indices into `boxes`.
        let mut items: Vec<([f64; 2], u32)> = boxes
            .iter()
            .enumerate()
            .map(|(i, b)| ([b.x0 + b.x1, b.y0 + b.y1], i as u32))
            .collect();
        let mut tree = Tree {
            nodes: Vec::with_capacity(2 * boxes.len() / LEAF + 1),
        };
        if !boxes.is_empty() {
            tree.split(boxes, &mut items, 0);
        }
        (tree, items.into_iter().map(|(_, i)| i).collect())
    }

    /// Builds the subtree of `items`, which sit at `offset` in the tree order; returns its
    /// box.
    fn split(&mut self, boxes: &[Rect], items: &mut [([f64; 2], u32)], offset: usize) -> Rect {
        let me = self.nodes.len();
        if items.len() <= LEAF {
            let r = items[1..]
                .iter()
                .fold(boxes[items[0].1 as usize], |r, it| r.union(&boxes[it.1 as usize]));
            self.nodes.push(Node {
                r,
                a: offset as u32,
                b: items.len() as u32,
            });
            return r;
        }
        self.nodes.push(Node {
            r: boxes[items[0].1 as usize],
            a: 0,
            b: 0,
        });
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for (c, _) in items.iter() {
            for k in 0..2 {
                lo[k] = lo[k].min(c[k]);
                hi[k] = hi[k].max(c[k]);
            }
        }
        let axis = usize::from(hi[0] - lo[0] < hi[1] - lo[1]);
        let mid = items.len() / 2;
        items.select_nth_unstable_by(mid, |a, b| a.0[axis].total_cmp(&b.0[axis]));
        let (left, right) = items.split_at_mut(mid);
        let rl = self.split(boxes, left, offset);
        self.nodes[me].a = self.nodes.len() as u32;
        let rr = self.split(boxes, right, offset + mid);
        let r = rl.union(&rr);
        self.nodes[me].r = r;
        r
    }

    /// Bytes held.
    pub fn memory(&self) -> usize {
        self.nodes.capacity() * std::mem::size_of::<Node>()
    }

    /// Depth-first branch and bound, nearer child first. Visits the nodes whose
    /// `bound(box)` is below `best` (or equal to it, with `TIES`), calling
    /// `leaf(obstacle, best)` for each obstacle (its tree position) of the leaves reached;
    /// `leaf` returns the new `best` (never larger). Returns the final `best`. A `leaf`
    /// that returns minus infinity ends the search.
    #[inline(always)]
    pub fn search<const TIES: bool>(
        &self,
        mut best: f64,
        bound: impl Fn(&Rect) -> f64,
        mut leaf: impl FnMut(usize, f64) -> f64,
    ) -> f64 {
        let visit = |lb: f64, best: f64| if TIES { lb <= best } else { lb < best };
        let Some(root) = self.nodes.first() else {
            return best;
        };
        if !visit(bound(&root.r), best) {
            return best;
        }
        // At most one sibling waits per level (fewer than 31 levels for 2^30 obstacles).
        let mut stack = [(0.0f64, 0u32); 64];
        let mut sp = 0usize;
        let mut cur = 0usize;
        loop {
            let mut next = None;
            if let Some(node) = self.nodes.get(cur) {
                if node.b > 0 {
                    for e in node.a..node.a + node.b {
                        best = leaf(e as usize, best);
                    }
                } else if let (Some(l), Some(r)) = (self.nodes.get(cur + 1), self.nodes.get(node.a as usize))
                {
                    let (ll, lr) = (bound(&l.r), bound(&r.r));
                    let (near, ln, far, lf) = if lr < ll {
                        (node.a as usize, lr, cur + 1, ll)
                    } else {
                        (cur + 1, ll, node.a as usize, lr)
                    };
                    if visit(lf, best) {
                        if let Some(slot) = stack.get_mut(sp) {
                            *slot = (lf, far as u32);
                            sp += 1;
                        }
                    }
                    if visit(ln, best) {
                        next = Some(near);
                    }
                }
            }
            cur = match next {
                Some(n) => n,
                None => loop {
                    let Some(&(lb, n)) = sp.checked_sub(1).and_then(|t| stack.get(t)) else {
                        return best;
                    };
                    sp -= 1;
                    if visit(lb, best) {
                        break n as usize;
                    }
                },
            };
        }
    }
}

impl Tree {
    /// Near-first traversal in [`RINGS`] distance rings: the nodes whose `bound(box)` (a
    /// distance, finite; below 0 counts as 0) is below `reach`, in non-decreasing order of
    /// their ring `floor(bound * RINGS / reach)`, in any order within a ring (the ring
    /// lists are linked stacks, no heap and no allocation beyond one list of the nodes
    /// met). So once a node with bound `b` comes, every node still to come has a bound of
    /// at least `b - reach / RINGS`. Each node is handed to `visit(box, bound)`:
    /// [`Visit::Open`] goes on into it (a leaf calls `leaf(obstacle)` for each of its
    /// obstacles, by tree position), [`Visit::Skip`] leaves its subtree out, [`Visit::Stop`]
    /// ends the traversal.
    ///
    /// For the lidar's sweep an approximate order serves as well as the exact one (it only
    /// decides how much is pruned, never what a beam reads), and a push and a pop are a few
    /// instructions, not a binary heap's unpredictable comparisons: measured, the scan
    /// among 400 circles took 9 % less than with a heap (`docs/lidar-speed.md`).
    #[inline(always)]
    pub fn near_first(
        &self,
        reach: f64,
        bound: impl Fn(&Rect) -> f64,
        mut visit: impl FnMut(&Rect, f64) -> Visit,
        mut leaf: impl FnMut(usize),
    ) {
        const NONE: u32 = u32::MAX;
        if reach.is_nan() || reach <= 0.0 {
            return;
        }
        let scale = RINGS as f64 / reach;
        // Ring `k`'s stack: `head[k]` the latest entry of `met`, each entry the node, its
        // bound and the entry below it.
        let mut head = [NONE; RINGS];
        let mut met: Vec<(u32, f64, u32)> = Vec::with_capacity(128);
        let push = |head: &mut [u32; RINGS], met: &mut Vec<(u32, f64, u32)>, n: u32, lb: f64| {
            let lb = lb.max(0.0);
            if lb < reach {
                // In 0..RINGS: lb * scale < RINGS, and the cast saturates.
                let k = ((lb * scale) as usize).min(RINGS - 1);
                met.push((n, lb, head[k]));
                head[k] = (met.len() - 1) as u32;
            }
        };
        if let Some(root) = self.nodes.first() {
            push(&mut head, &mut met, 0, bound(&root.r));
        }
        let mut ring = 0;
        while ring < RINGS {
            let Some(&(n, lb, below)) = met.get(head[ring] as usize) else {
                ring += 1;
                continue;
            };
            head[ring] = below;
            let Some(node) = self.nodes.get(n as usize) else {
                continue;
            };
            match visit(&node.r, lb) {
                Visit::Stop => return,
                Visit::Skip => continue,
                Visit::Open => {}
            }
            if node.b > 0 {
                for e in node.a..node.a + node.b {
                    leaf(e as usize);
                }
            } else {
                for c in [n + 1, node.a] {
                    if let Some(child) = self.nodes.get(c as usize) {
                        push(&mut head, &mut met, c, bound(&child.r));
                    }
                }
            }
        }
    }
}

/// Rings of [`Tree::near_first`].
pub(crate) const RINGS: usize = 64;

/// What [`Tree::near_first`] does with a node.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Visit {
    /// Go into it.
    Open,
    /// Leave its subtree out.
    Skip,
    /// End the traversal.
    Stop,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_rng::Lcg;

    #[test]
    fn search_finds_every_box_within_the_bound() {
        let mut rng = Lcg::new(2);
        for n in [1, 3, 4, 5, 17, 64, 1000] {
            let mut boxes: Vec<Rect> = (0..n)
                .map(|_| {
                    let (x, y) = (rng.unit() * 100.0, rng.unit() * 100.0);
                    Rect {
                        x0: x,
                        x1: x + rng.unit() * 5.0,
                        y0: y,
                        y1: y + rng.unit() * 5.0,
                    }
                })
                .collect();
            if n > 10 {
                boxes[3] = boxes[5]; // duplicates are fine
            }
            let (tree, order) = Tree::new(&boxes);
            let mut sorted = order.clone();
            sorted.sort();
            assert_eq!(sorted, (0..n as u32).collect::<Vec<_>>());
            for _ in 0..50 {
                let (x, y) = (rng.unit() * 100.0, rng.unit() * 100.0);
                let p = Rect {
                    x0: x,
                    x1: x,
                    y0: y,
                    y1: y,
                };
                let d = |r: &Rect| r.lowest_over(&p);
                let want = boxes.iter().map(d).fold(f64::INFINITY, f64::min);
                let got =
                    tree.search::<false>(f64::INFINITY, d, |e, best| best.min(d(&boxes[order[e] as usize])));
                assert_eq!(got, want);
                // Every box within 10 m is reached.
                let mut seen = vec![];
                tree.search::<true>(10.0, d, |e, best| {
                    seen.push(order[e] as usize);
                    best
                });
                let all: Vec<usize> = (0..n).filter(|&e| d(&boxes[e]) <= 10.0).collect();
                assert!(all.iter().all(|e| seen.contains(e)));
            }
        }
    }

    #[test]
    fn near_first_visits_by_ring_and_skips_exactly() {
        let mut rng = Lcg::new(4);
        for n in [1, 5, 300] {
            let boxes: Vec<Rect> = (0..n)
                .map(|_| {
                    let (x, y) = (rng.unit() * 50.0, rng.unit() * 50.0);
                    Rect {
                        x0: x,
                        x1: x + rng.unit() * 3.0,
                        y0: y,
                        y1: y + rng.unit() * 3.0,
                    }
                })
                .collect();
            let (tree, order) = Tree::new(&boxes);
            let (x, y) = (rng.unit() * 50.0, rng.unit() * 50.0);
            let p = Rect {
                x0: x,
                x1: x,
                y0: y,
                y1: y,
            };
            let d = |r: &Rect| r.lowest_over(&p).sqrt();
            let reach = 20.0;
            // Every box within reach is reached, once; the rings never go back (every node
            // after one with bound b has a bound of at least b - reach / RINGS).
            let mut seen_bounds: Vec<f64> = vec![];
            let mut seen = vec![];
            tree.near_first(
                reach,
                d,
                |_, lb| {
                    assert!(lb < reach);
                    seen_bounds.push(lb);
                    Visit::Open
                },
                |e| seen.push(order[e] as usize),
            );
            let ring = reach / RINGS as f64;
            let ring_of = |b: f64| (b / ring) as usize;
            assert!(seen_bounds.windows(2).all(|w| ring_of(w[0]) <= ring_of(w[1])));
            let mut sorted = seen.clone();
            sorted.sort();
            sorted.dedup();
            assert_eq!(sorted.len(), seen.len(), "an obstacle came twice");
            let want: Vec<usize> = (0..n).filter(|&e| d(&boxes[e]) < reach).collect();
            assert!(want.iter().all(|e| seen.contains(e)));
            // Skipping every node 10 m or more away still brings every box within 10 m.
            let mut near = vec![];
            tree.near_first(
                reach,
                d,
                |_, lb| if lb >= 10.0 { Visit::Skip } else { Visit::Open },
                |e| near.push(order[e] as usize),
            );
            assert!((0..n).filter(|&e| d(&boxes[e]) < 10.0).all(|e| near.contains(&e)));
            assert!(near.len() <= seen.len());
            // Stop ends it: after two nodes, none is visited (a lone leaf is one node).
            let mut visits = 0;
            tree.near_first(
                1e9,
                d,
                |_, _| {
                    visits += 1;
                    if visits < 2 {
                        Visit::Open
                    } else {
                        Visit::Stop
                    }
                },
                |_| {},
            );
            assert_eq!(visits, if n == 1 { 1 } else { 2 });
            // A reach of 0 (or nan) visits nothing.
            tree.near_first(0.0, d, |_, _| panic!("visited"), |_| panic!("visited"));
            tree.near_first(f64::NAN, d, |_, _| panic!("visited"), |_| panic!("visited"));
        }
    }
}
