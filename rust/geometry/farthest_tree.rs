//! Farthest-point sampling on a k-d tree whose nodes keep the farthest point below them.
//!
//! Each step updates the distances of the points within the current covering radius of the new
//! pick (the only ones whose distance can drop) and re-derives, on the way back up, each visited
//! node's farthest untaken point. The next pick is then the root's. Work per step is the
//! tree walk over that ball, so a whole run is near-linear in the points (the covering radius
//! shrinks as picks accumulate) and memory is linear: no heap of stale entries.
//!
//! Updates work on a [`View`] of a subtree, so that the two halves below the root can be
//! sampled on two threads (`farthest_split.rs`).

use nalgebra::Point3;
use rayon::prelude::*;

use crate::error::{input_err, Result};

/// Points per leaf (8, 16 and 32 measured within 15 % of each other; larger leaves mean fewer
/// nodes to walk through cold memory).
const LEAF_SIZE: usize = 32;

/// Subtrees at least this large look for a cancellation before they are built.
const INTERRUPT_POLL_POINTS: usize = 1 << 16;

/// Relative slack in the ball-box test, so that rounding in the box distance never prunes a
/// point whose own (rounded) distance is inside the ball.
const PRUNE_SLACK: f64 = 1e-9;

/// A candidate pick: its distance to the nearest pick, its input index (for
/// tie-breaks) and its position in tree order.
#[derive(Clone, Copy)]
pub(super) struct Best {
    pub(super) dist: f64,
    pub(super) index: u32,
    pub(super) pos: u32,
}

impl Best {
    pub(super) const NONE: Best = Best {
        dist: f64::NEG_INFINITY,
        index: u32::MAX,
        pos: u32::MAX,
    };

    /// Before any pick every distance is infinite, so the first pick visits every node.
    const UNVISITED: Best = Best {
        dist: f64::INFINITY,
        ..Best::NONE
    };

    /// Whether `self` comes strictly before `other`: farther, or as far with a lower index.
    pub(super) fn outranks(self, other: Best) -> bool {
        self.dist > other.dist || (self.dist == other.dist && self.index < other.index)
    }

    /// Whether a point is left (not every point below is taken).
    pub(super) fn is_some(self) -> bool {
        self.dist > f64::NEG_INFINITY
    }

    /// Farthest first; equal distances resolve to the lower input index (the order of the
    /// plain scan in `sampling.rs`), so the picks are a function of the input alone.
    pub(super) fn better(self, other: Best) -> Best {
        match self.dist.total_cmp(&other.dist) {
            std::cmp::Ordering::Greater => self,
            std::cmp::Ordering::Less => other,
            std::cmp::Ordering::Equal if self.index <= other.index => self,
            std::cmp::Ordering::Equal => other,
        }
    }
}

/// A point and its input index, stored in tree order.
#[derive(Clone, Copy)]
pub(super) struct Item {
    pub(super) point: [f64; 3],
    /// Distance to the nearest pick; `-inf` once taken. Ranks compare these rounded
    /// distances, not their squares, as the sampler always has: a tie after the square root
    /// goes to the lower index, so every earlier release's picks stay the same.
    pub(super) dist: f64,
    pub(super) index: u32,
}

/// A subtree as its parent sees it: its bounding box (rounded outwards to `f32`, so that a box
/// test never prunes a point it holds), its farthest untaken point, and where it lies. Keeping
/// the children's boxes in the parent means a pruned child is never read.
#[derive(Clone, Copy)]
pub(super) struct Side {
    pub(super) lo: [f32; 3],
    pub(super) hi: [f32; 3],
    pub(super) best: Best,
    /// The inner node's index, or for a leaf the tree position of its first point.
    pub(super) child: u32,
    /// One past a leaf's last tree position; `u32::MAX` for an inner node.
    pub(super) end: u32,
}

impl Side {
    pub(super) fn is_leaf(&self) -> bool {
        self.end != u32::MAX
    }
}

/// The tree and the running distances, all in tree order for locality.
pub(super) struct FarthestTree {
    items: Vec<Item>,
    /// The inner nodes, each as its two children, in pre-order (the left child's subtree next).
    nodes: Vec<[Side; 2]>,
    root: Side,
    /// Inner nodes below the root's left child (its subtree's slots follow the root's).
    left_inner: usize,
}

/// One subtree's points and inner nodes, with the whole tree's positions of the first of each:
/// updates through a view touch nothing outside its subtree.
pub(super) struct View<'a> {
    pub(super) items: &'a mut [Item],
    pub(super) item_base: usize,
    pub(super) nodes: &'a mut [[Side; 2]],
    pub(super) node_base: usize,
}

/// Reserves room for `n` more elements, backed by huge pages where the system offers them.
fn reserve<T>(v: &mut Vec<T>, n: usize, what: &str) -> Result<()> {
    v.try_reserve_exact(n).map_err(|_| {
        input_err!("not enough memory for farthest-point sampling of {n} points ({what})")
    })?;
    advise_huge_pages(v);
    Ok(())
}

/// Asks the kernel to back `v`'s buffer with 2 MiB pages (Linux's transparent huge pages, which
/// many systems grant only on request). The walks touch a few cache lines at random across
/// hundreds of megabytes, and with 4 KiB pages nearly every leaf costs a TLB miss as well. A
/// hint: the kernel may ignore it, and nothing else changes.
fn advise_huge_pages<T>(v: &Vec<T>) {
    #[cfg(target_os = "linux")]
    {
        const HUGE_PAGE: usize = 2 << 20;
        let start = v.as_ptr() as usize;
        let end = start + v.capacity() * std::mem::size_of::<T>();
        let (lo, hi) = (
            start.next_multiple_of(HUGE_PAGE),
            end / HUGE_PAGE * HUGE_PAGE,
        );
        if hi > lo {
            // SAFETY: the range lies inside `v`'s own allocation, and MADV_HUGEPAGE only
            // changes how its pages are backed, never their contents.
            unsafe {
                libc::madvise(lo as *mut libc::c_void, hi - lo, libc::MADV_HUGEPAGE);
            }
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = v;
}

impl FarthestTree {
    /// Builds the tree over `points` (at most `u32::MAX` of them).
    pub(super) fn new(points: &[Point3<f64>]) -> Result<Self> {
        let n = points.len();
        if n >= u32::MAX as usize {
            return Err(input_err!(
                "farthest-point sampling takes fewer than 2^32 points"
            ));
        }
        // The shape is found on compact drafts; the points then move into tree order once.
        let mut drafts: Vec<Draft> = Vec::new();
        reserve(&mut drafts, n, "tree build")?;
        drafts.par_extend(points.par_iter().enumerate().map(|(i, p)| Draft {
            key: [p.x as f32, p.y as f32, p.z as f32],
            index: i as u32,
        }));
        let mut nodes = Vec::new();
        let count = inner_count(n);
        reserve(&mut nodes, count, "tree")?;
        nodes.resize(count, [UNBUILT; 2]);
        let mut root = shape(&mut drafts, 0, &mut nodes, 0)?;
        let mut items: Vec<Item> = Vec::new();
        reserve(&mut items, n, "points")?;
        items.par_extend(drafts.par_iter().map(|d| {
            let p = points[d.index as usize];
            Item {
                point: [p.x, p.y, p.z],
                dist: f64::INFINITY,
                index: d.index,
            }
        }));
        drop(drafts);
        bound(&items, &mut nodes, &mut root);
        Ok(FarthestTree {
            items,
            nodes,
            root,
            left_inner: inner_count(n / 2),
        })
    }

    /// Tree position of input index `i` (a linear search: called once, for the first pick).
    pub(super) fn position(&self, i: usize) -> usize {
        self.items
            .iter()
            .position(|it| it.index as usize == i)
            .unwrap_or(0)
    }

    /// Takes the point at tree position `pos` and updates every distance within `reach` of it
    /// (`reach` at least the farthest distance left; infinite for the first pick).
    pub(super) fn take(&mut self, pos: usize, reach: f64) {
        let mut root = self.root;
        self.whole().take(&mut root, pos, reach);
        self.root = root;
    }

    /// The input index of the point at tree position `pos`.
    pub(super) fn input_index(&self, pos: usize) -> usize {
        self.items[pos].index as usize
    }

    /// The farthest untaken point.
    pub(super) fn best(&self) -> Best {
        self.root.best
    }

    fn whole(&mut self) -> View<'_> {
        View {
            items: &mut self.items,
            item_base: 0,
            nodes: &mut self.nodes,
            node_base: 0,
        }
    }

    /// The two subtrees below the root as disjoint views with their sides, or `None` when the
    /// root is a leaf.
    pub(super) fn halves(&mut self) -> Option<([Side; 2], View<'_>, View<'_>)> {
        if self.root.is_leaf() {
            return None;
        }
        let pair = self.nodes[0];
        // The build splits at half the points, and the left subtree's nodes follow the root.
        let mid = self.items.len() / 2;
        let left_inner = self.left_inner;
        let (_, rest) = self.nodes.split_at_mut(1);
        let (left_nodes, right_nodes) = rest.split_at_mut(left_inner);
        let (left_items, right_items) = self.items.split_at_mut(mid);
        let left = View {
            items: left_items,
            item_base: 0,
            nodes: left_nodes,
            node_base: 1,
        };
        let right = View {
            items: right_items,
            item_base: mid,
            nodes: right_nodes,
            node_base: 1 + left_inner,
        };
        Some((pair, left, right))
    }

    /// Stores the halves' sides after a parallel phase, and the root's farthest point.
    pub(super) fn set_halves(&mut self, sides: [Side; 2]) {
        self.root.best = sides[0].best.better(sides[1].best);
        self.nodes[0] = sides;
    }
}

impl View<'_> {
    /// Takes the point at tree position `pos` (in this view) and updates the subtree `side` for
    /// it: every distance within `reach` of it.
    pub(super) fn take(&mut self, side: &mut Side, pos: usize, reach: f64) {
        let item = &mut self.items[pos - self.item_base];
        item.dist = f64::NEG_INFINITY;
        let centre = item.point;
        if let Some(best) = self.visit(side, &centre, squared_reach(reach)) {
            side.best = best;
        }
    }

    /// Updates the subtree `side` for a pick at `centre` and returns its new farthest point, or
    /// `None` where no distance in it can drop.
    fn visit(&mut self, side: &Side, centre: &[f64; 3], reach2: f64) -> Option<Best> {
        reaches(side, centre, reach2).then(|| self.descend(side, centre, reach2))
    }

    fn descend(&mut self, side: &Side, centre: &[f64; 3], reach2: f64) -> Best {
        if side.is_leaf() {
            self.update_leaf(side.child as usize, side.end as usize, centre)
        } else {
            self.update_inner(side.child as usize, centre, reach2)
        }
    }

    /// Starts loading what descending into `side` reads first, so that the two children's
    /// memory is fetched at once.
    fn prefetch(&self, side: &Side) {
        #[cfg(target_arch = "x86_64")]
        {
            use std::arch::x86_64::{_mm_prefetch, _MM_HINT_T0};
            let at: *const i8 = if side.is_leaf() {
                self.items[side.child as usize - self.item_base..]
                    .as_ptr()
                    .cast()
            } else {
                self.nodes[side.child as usize - self.node_base..]
                    .as_ptr()
                    .cast()
            };
            // SAFETY: prefetching is a hint; it never faults, whatever the address.
            unsafe {
                _mm_prefetch(at, _MM_HINT_T0);
                _mm_prefetch(at.wrapping_add(64), _MM_HINT_T0);
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        let _ = side;
    }

    fn update_inner(&mut self, node: usize, centre: &[f64; 3], reach2: f64) -> Best {
        let local = node - self.node_base;
        let sides = self.nodes[local];
        let go = sides.map(|side| reaches(&side, centre, reach2));
        for k in 0..2 {
            if go[k] {
                self.prefetch(&sides[k]);
            }
        }
        for k in 0..2 {
            if go[k] {
                self.nodes[local][k].best = self.descend(&sides[k], centre, reach2);
            }
        }
        let [left, right] = &self.nodes[local];
        left.best.better(right.best)
    }

    /// Lowers the leaf's distances and returns its farthest untaken point. The first pass is
    /// branch-free (it vectorises); the second finds the lowest input index at the farthest
    /// distance.
    fn update_leaf(&mut self, start: usize, end: usize, c: &[f64; 3]) -> Best {
        let leaf = &mut self.items[start - self.item_base..end - self.item_base];
        let mut most = f64::NEG_INFINITY;
        for item in leaf.iter_mut() {
            let p = item.point;
            let d = ((p[0] - c[0]) * (p[0] - c[0])
                + (p[1] - c[1]) * (p[1] - c[1])
                + (p[2] - c[2]) * (p[2] - c[2]))
                .sqrt();
            let lowered = if d < item.dist { d } else { item.dist };
            item.dist = lowered;
            most = if lowered > most { lowered } else { most };
        }
        if most == f64::NEG_INFINITY {
            return Best::NONE;
        }
        let mut best = Best::NONE;
        for (k, item) in leaf.iter().enumerate() {
            if item.dist == most && item.index < best.index {
                best = Best {
                    dist: most,
                    index: item.index,
                    pos: (start + k) as u32,
                };
            }
        }
        best
    }

    /// The farthest untaken point below `side` that outranks `found` and whose pick could
    /// change a distance inside the box `lo..hi` (its box distance within its own distance),
    /// into `found`. Prunes subtrees by rank and by box-to-box distance.
    pub(super) fn reaching_best(
        &self,
        side: &Side,
        lo: &[f32; 3],
        hi: &[f32; 3],
        found: &mut Best,
    ) {
        if !side.best.is_some() || !side.best.outranks(*found) {
            return;
        }
        let slack = 1.0 + PRUNE_SLACK;
        if box_box_distance2(&side.lo, &side.hi, lo, hi) > side.best.dist * side.best.dist * slack {
            return;
        }
        if side.is_leaf() {
            let (start, end) = (side.child as usize, side.end as usize);
            let leaf = &self.items[start - self.item_base..end - self.item_base];
            for (k, item) in leaf.iter().enumerate() {
                let b = Best {
                    dist: item.dist,
                    index: item.index,
                    pos: (start + k) as u32,
                };
                if b.is_some()
                    && b.outranks(*found)
                    && box_distance2(lo, hi, &item.point) <= item.dist * item.dist * slack
                {
                    *found = b;
                }
            }
        } else {
            let [a, b] = self.nodes[side.child as usize - self.node_base];
            let (first, second) = if a.best.outranks(b.best) {
                (a, b)
            } else {
                (b, a)
            };
            self.reaching_best(&first, lo, hi, found);
            self.reaching_best(&second, lo, hi, found);
        }
    }
}

/// The squared reach of a pick, widened so that rounding never prunes a point in reach.
fn squared_reach(reach: f64) -> f64 {
    if reach.is_finite() {
        reach * reach * (1.0 + PRUNE_SLACK)
    } else {
        f64::INFINITY
    }
}

/// Whether a pick at `centre` can lower a distance below `side`: a distance only drops where
/// the new pick is nearer than it, so nowhere in a subtree whose box is farther from the pick
/// than its own farthest point is from its picks (nor than `reach`, the farthest of all).
fn reaches(side: &Side, centre: &[f64; 3], reach2: f64) -> bool {
    let own = side.best.dist;
    if own == f64::NEG_INFINITY {
        return false;
    }
    let limit2 = (own * own * (1.0 + PRUNE_SLACK)).min(reach2);
    box_distance2(&side.lo, &side.hi, centre) <= limit2
}

/// Squared distance from `c` to the box `lo..hi` (zero inside).
fn box_distance2(lo: &[f32; 3], hi: &[f32; 3], c: &[f64; 3]) -> f64 {
    let mut s = 0.0;
    for k in 0..3 {
        let gap = (f64::from(lo[k]) - c[k]).max(0.0) + (c[k] - f64::from(hi[k])).max(0.0);
        s += gap * gap;
    }
    s
}

/// Squared distance between the boxes `alo..ahi` and `blo..bhi` (zero where they meet).
fn box_box_distance2(alo: &[f32; 3], ahi: &[f32; 3], blo: &[f32; 3], bhi: &[f32; 3]) -> f64 {
    let mut s = 0.0;
    for k in 0..3 {
        let gap = (f64::from(blo[k]) - f64::from(ahi[k])).max(0.0)
            + (f64::from(alo[k]) - f64::from(bhi[k])).max(0.0);
        s += gap * gap;
    }
    s
}

/// The largest `f32` at most `v` (finite `v`).
fn f32_down(v: f64) -> f32 {
    let x = v as f32;
    if f64::from(x) > v {
        f32_step(x, -1)
    } else {
        x
    }
}

/// The smallest `f32` at least `v` (finite `v`).
fn f32_up(v: f64) -> f32 {
    let x = v as f32;
    if f64::from(x) < v {
        f32_step(x, 1)
    } else {
        x
    }
}

/// The neighbouring `f32` of a finite `x` towards `+inf` (`dir` = 1) or `-inf` (`dir` = -1)
/// (`f32::next_up` and `next_down`, which need Rust 1.86).
fn f32_step(x: f32, dir: i32) -> f32 {
    if x == 0.0 {
        return f32::from_bits(1) * dir as f32;
    }
    let bits = x.to_bits();
    // Away from zero is one more in the magnitude bits, towards zero one less.
    if (x > 0.0) == (dir > 0) {
        f32::from_bits(bits + 1)
    } else {
        f32::from_bits(bits - 1)
    }
}

/// Inner nodes of the tree over `n` points: none for a leaf, else one plus both halves' (a
/// deterministic shape, so the halves can be built in parallel into their own ranges).
fn inner_count(n: usize) -> usize {
    if n <= LEAF_SIZE {
        0
    } else {
        1 + inner_count(n / 2) + inner_count(n - n / 2)
    }
}

/// A node slot before the build writes it.
const UNBUILT: Side = Side {
    lo: [0.0; 3],
    hi: [0.0; 3],
    best: Best::NONE,
    child: 0,
    end: 0,
};

/// Subtrees at least this large build their halves in parallel.
const PARALLEL_BUILD_POINTS: usize = 1 << 16;

/// A point while the tree takes shape: its coordinates rounded to `f32` and its input index,
/// 16 bytes against an [`Item`]'s 40, so the partitions move less memory. The shape only
/// steers the walks; each box is then bounded on the exact points ([`bound`]).
#[derive(Clone, Copy)]
struct Draft {
    key: [f32; 3],
    index: u32,
}

/// The axis along which the drafts spread the most.
fn longest_axis(drafts: &[Draft]) -> usize {
    let mut lo = [f32::INFINITY; 3];
    let mut hi = [f32::NEG_INFINITY; 3];
    for d in drafts {
        for k in 0..3 {
            lo[k] = if d.key[k] < lo[k] { d.key[k] } else { lo[k] };
            hi[k] = if d.key[k] > hi[k] { d.key[k] } else { hi[k] };
        }
    }
    (0..3)
        .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])))
        .unwrap_or(0)
}

/// Shapes the subtree over `drafts` (whose first element is at tree position `start`) into
/// `nodes`, its own pre-order range whose first slot is inner node `id`, and returns the
/// subtree as its parent sees it, boxes not yet bounded. Halves split at the median of the
/// longest axis (a cheaper choice of axis, from the ancestors' split planes, measured 10 %
/// slower to sample).
fn shape(drafts: &mut [Draft], start: usize, nodes: &mut [[Side; 2]], id: usize) -> Result<Side> {
    if drafts.len() >= INTERRUPT_POLL_POINTS {
        crate::interrupt::check()?;
    }
    let mut side = Side {
        best: Best::UNVISITED,
        child: start as u32,
        end: (start + drafts.len()) as u32,
        ..UNBUILT
    };
    if drafts.len() <= LEAF_SIZE {
        return Ok(side);
    }
    let mid = drafts.len() / 2;
    let axis = longest_axis(drafts);
    // Any deterministic arrangement will do: the picks do not depend on the tree's shape.
    drafts.select_nth_unstable_by(mid, |a, b| a.key[axis].total_cmp(&b.key[axis]));
    let left_inner = inner_count(mid);
    let (this, rest) = nodes.split_at_mut(1);
    let (left_slots, right_slots) = rest.split_at_mut(left_inner);
    let (left, right) = drafts.split_at_mut(mid);
    let (right_start, right_id) = (start + mid, id + 1 + left_inner);
    let (a, b) = if mid >= PARALLEL_BUILD_POINTS / 2 {
        rayon::join(
            || shape(left, start, left_slots, id + 1),
            || shape(right, right_start, right_slots, right_id),
        )
    } else {
        (
            shape(left, start, left_slots, id + 1),
            shape(right, right_start, right_slots, right_id),
        )
    };
    this[0] = [a?, b?];
    side.child = id as u32;
    side.end = u32::MAX;
    Ok(side)
}

/// Sets the boxes of `side`, the subtree over `items` whose inner nodes are `nodes` (its own
/// pre-order range), and of every subtree below it: a leaf's box is its points' exact box
/// rounded outwards to `f32`, a parent's the union of its children's (the same box, since
/// rounding outwards is monotone).
fn bound(items: &[Item], nodes: &mut [[Side; 2]], side: &mut Side) {
    if side.is_leaf() {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for it in items {
            for k in 0..3 {
                lo[k] = lo[k].min(it.point[k]);
                hi[k] = hi[k].max(it.point[k]);
            }
        }
        (side.lo, side.hi) = (lo.map(f32_down), hi.map(f32_up));
        return;
    }
    let mid = items.len() / 2;
    let (this, rest) = nodes.split_at_mut(1);
    let (left_slots, right_slots) = rest.split_at_mut(inner_count(mid));
    let (left, right) = items.split_at(mid);
    let [mut a, mut b] = this[0];
    if mid >= PARALLEL_BUILD_POINTS / 2 {
        rayon::join(
            || bound(left, left_slots, &mut a),
            || bound(right, right_slots, &mut b),
        );
    } else {
        bound(left, left_slots, &mut a);
        bound(right, right_slots, &mut b);
    }
    this[0] = [a, b];
    for k in 0..3 {
        side.lo[k] = a.lo[k].min(b.lo[k]);
        side.hi[k] = a.hi[k].max(b.hi[k]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Checks that `side`'s box is its points' exact box rounded outwards (and its children's
    /// too), and returns how many points lie below it.
    fn check_boxes(tree: &FarthestTree, side: &Side, start: usize, len: usize) -> usize {
        let coords = |k: usize| {
            tree.items[start..start + len]
                .iter()
                .map(move |it| it.point[k])
        };
        let lo = [0, 1, 2].map(|k| coords(k).fold(f64::INFINITY, f64::min));
        let hi = [0, 1, 2].map(|k| coords(k).fold(f64::NEG_INFINITY, f64::max));
        assert_eq!((side.lo, side.hi), (lo.map(f32_down), hi.map(f32_up)));
        if side.is_leaf() {
            assert_eq!(
                (side.child as usize, side.end as usize),
                (start, start + len)
            );
            return len;
        }
        let [a, b] = tree.nodes[side.child as usize];
        let mid = len / 2;
        check_boxes(tree, &a, start, mid) + check_boxes(tree, &b, start + mid, len - mid)
    }

    #[test]
    fn every_box_is_its_points_box_rounded_outwards() {
        // Coordinates that f32 cannot hold exactly, some nearly equal, some repeated.
        let points: Vec<Point3<f64>> = (0..70_000)
            .map(|i| {
                let t = i as f64 * 0.618_033_988_749_894_9;
                let jitter = if i % 7 == 0 {
                    0.0
                } else {
                    1e-12 * (i % 5) as f64
                };
                Point3::new(
                    t.sin() + 0.1,
                    (3.0 * t).cos() * 1e-3 + jitter,
                    (i % 97) as f64 / 3.0,
                )
            })
            .collect();
        let tree = FarthestTree::new(&points).unwrap();
        assert_eq!(
            check_boxes(&tree, &tree.root, 0, points.len()),
            points.len()
        );
        let mut seen: Vec<u32> = tree.items.iter().map(|it| it.index).collect();
        seen.sort_unstable();
        assert!(seen.iter().enumerate().all(|(i, &k)| k as usize == i));
        for it in &tree.items {
            let p = points[it.index as usize];
            assert_eq!(it.point, [p.x, p.y, p.z]);
        }
    }

    #[test]
    fn f32_bounds_enclose_their_f64_tightly() {
        for v in [0.1, -0.1, 1e-40, -1e-40, 0.0, 3.0, -7.25, 1.0e30, -1.0e30] {
            let (lo, hi) = (f32_down(v), f32_up(v));
            assert!(f64::from(lo) <= v && v <= f64::from(hi), "{v}");
            // At most one f32 step apart.
            let step = (v.abs() * 1.2e-7).max(1.5e-45);
            assert!(f64::from(hi) - f64::from(lo) <= step, "{v}");
        }
    }
}
