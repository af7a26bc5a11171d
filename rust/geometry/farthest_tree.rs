//! Farthest-point sampling on a k-d tree whose nodes keep the farthest point below them.
//!
//! Each step updates the distances of the points within the current covering radius of the new
//! pick (the only ones whose distance can drop) and re-derives, on the way back up, each visited
//! node's farthest untaken point. The next pick is then the root's. Work per step is the
//! tree walk over that ball, so a whole run is near-linear in the points (the covering radius
//! shrinks as picks accumulate) and memory is linear: no heap of stale entries.

use nalgebra::Point3;

use crate::error::{input_err, Result};

/// Points per leaf (8, 16 and 32 measured within 15 % of each other; larger leaves mean fewer
/// nodes to walk through cold memory).
const LEAF_SIZE: usize = 32;

/// Subtrees at least this large look for a cancellation before they are built.
const INTERRUPT_POLL_POINTS: usize = 1 << 16;

/// Relative slack in the ball-box test, so that rounding in the box distance never prunes a
/// point whose own (rounded) distance is inside the ball.
const PRUNE_SLACK: f64 = 1e-9;

/// A node: its points are `start..end` in tree order, `lo..hi` their bounding box, and
/// `best` the farthest untaken point below it.
#[derive(Clone, Copy)]
struct Node {
    lo: [f64; 3],
    hi: [f64; 3],
    start: u32,
    end: u32,
    /// Right child (the left one is the next node); `u32::MAX` for a leaf.
    right: u32,
    best: Best,
}

/// A candidate pick: its distance to the nearest pick, its input index (for tie-breaks) and its
/// position in tree order.
#[derive(Clone, Copy)]
struct Best {
    dist: f64,
    index: u32,
    pos: u32,
}

impl Best {
    const NONE: Best = Best {
        dist: f64::NEG_INFINITY,
        index: u32::MAX,
        pos: u32::MAX,
    };

    /// Farthest first; equal distances resolve to the lower input index (the order of the
    /// heap-free scan in `sampling.rs`), so the picks are a function of the input alone.
    fn better(self, other: Best) -> Best {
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
struct Item {
    point: [f64; 3],
    /// Distance to the nearest pick; `-inf` once taken.
    dist: f64,
    index: u32,
}

/// The tree and the running distances, all in tree order for locality.
pub(super) struct FarthestTree {
    items: Vec<Item>,
    nodes: Vec<Node>,
}

fn reserve<T>(v: &mut Vec<T>, n: usize, what: &str) -> Result<()> {
    v.try_reserve_exact(n).map_err(|_| {
        input_err!("not enough memory for farthest-point sampling of {n} points ({what})")
    })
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
        // Partitioning moves the points themselves, so the build reads memory in order.
        let mut items: Vec<Item> = Vec::new();
        reserve(&mut items, n, "points")?;
        items.extend(points.iter().enumerate().map(|(i, p)| Item {
            point: [p.x, p.y, p.z],
            dist: f64::INFINITY,
            index: i as u32,
        }));
        let mut nodes = Vec::new();
        let count = node_count(n);
        reserve(&mut nodes, count, "tree")?;
        nodes.resize(count, UNBUILT);
        build(&mut items, 0, &mut nodes, 0)?;
        Ok(FarthestTree { items, nodes })
    }

    /// Tree position of input index `i` (a linear search: called once, for the first pick).
    pub(super) fn position(&self, i: usize) -> usize {
        self.items
            .iter()
            .position(|it| it.index as usize == i)
            .unwrap_or(0)
    }

    /// Takes the point at tree position `pos`, updates every distance within `reach` of it and
    /// returns the next candidate `(distance, tree position)`, if any point is left.
    pub(super) fn take(&mut self, pos: usize, reach: f64) -> Option<(f64, usize)> {
        self.items[pos].dist = f64::NEG_INFINITY;
        let centre = self.items[pos].point;
        let reach2 = if reach.is_finite() {
            reach * reach * (1.0 + PRUNE_SLACK)
        } else {
            f64::INFINITY
        };
        self.update(0, &centre, reach2);
        let best = self.nodes[0].best;
        (best.dist > f64::NEG_INFINITY).then_some((best.dist, best.pos as usize))
    }

    /// The input index of the point at tree position `pos`.
    pub(super) fn input_index(&self, pos: usize) -> usize {
        self.items[pos].index as usize
    }

    fn update(&mut self, node: usize, centre: &[f64; 3], reach2: f64) {
        let n = self.nodes[node];
        // A distance only drops where the new pick is nearer than it: nowhere in a node whose
        // box is farther from the pick than its own farthest point is from its picks.
        let own = n.best.dist;
        if own == f64::NEG_INFINITY {
            return;
        }
        let limit2 = if own.is_finite() {
            (own * own * (1.0 + PRUNE_SLACK)).min(reach2)
        } else {
            reach2
        };
        if box_distance2(&n.lo, &n.hi, centre) > limit2 {
            return;
        }
        let best = if n.right == u32::MAX {
            self.update_leaf(n.start as usize, n.end as usize, centre)
        } else {
            self.update(node + 1, centre, reach2);
            self.update(n.right as usize, centre, reach2);
            self.nodes[node + 1]
                .best
                .better(self.nodes[n.right as usize].best)
        };
        self.nodes[node].best = best;
    }

    /// Lowers the leaf's distances and returns its farthest untaken point.
    fn update_leaf(&mut self, start: usize, end: usize, c: &[f64; 3]) -> Best {
        let mut best = Best::NONE;
        for (k, item) in self.items[start..end].iter_mut().enumerate() {
            let p = item.point;
            let d = ((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2) + (p[2] - c[2]).powi(2)).sqrt();
            if d < item.dist {
                item.dist = d;
            }
            if item.dist > f64::NEG_INFINITY {
                best = best.better(Best {
                    dist: item.dist,
                    index: item.index,
                    pos: (start + k) as u32,
                });
            }
        }
        best
    }
}

fn box_distance2(lo: &[f64; 3], hi: &[f64; 3], c: &[f64; 3]) -> f64 {
    let mut s = 0.0;
    for k in 0..3 {
        let g = if c[k] < lo[k] {
            lo[k] - c[k]
        } else if c[k] > hi[k] {
            c[k] - hi[k]
        } else {
            0.0
        };
        s += g * g;
    }
    s
}

/// Nodes of the tree over `n` points: one, or one plus both halves' (a deterministic shape, so
/// the halves can be built in parallel into their own ranges).
fn node_count(n: usize) -> usize {
    if n <= LEAF_SIZE {
        1
    } else {
        1 + node_count(n / 2) + node_count(n - n / 2)
    }
}

/// A node slot before the build writes it.
const UNBUILT: Node = Node {
    lo: [0.0; 3],
    hi: [0.0; 3],
    start: 0,
    end: 0,
    right: u32::MAX,
    best: Best::NONE,
};

/// Subtrees at least this large build their halves in parallel.
const PARALLEL_BUILD_POINTS: usize = 1 << 16;

/// Builds the subtree over `items` (whose first element is at tree position `start`) into
/// `nodes`, its own pre-order range whose first slot is node `id`: the left child next to its
/// parent, the right child's index in `right`.
fn build(items: &mut [Item], start: usize, nodes: &mut [Node], id: usize) -> Result<()> {
    if items.len() >= INTERRUPT_POLL_POINTS {
        crate::interrupt::check()?;
    }
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for it in items.iter() {
        for k in 0..3 {
            lo[k] = lo[k].min(it.point[k]);
            hi[k] = hi[k].max(it.point[k]);
        }
    }
    nodes[0] = Node {
        lo,
        hi,
        start: start as u32,
        end: (start + items.len()) as u32,
        right: u32::MAX,
        // Every distance starts infinite, so the first pick visits every node.
        best: Best {
            dist: f64::INFINITY,
            ..Best::NONE
        },
    };
    if items.len() <= LEAF_SIZE {
        return Ok(());
    }
    let axis = (0..3)
        .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])))
        .unwrap_or(0);
    let mid = items.len() / 2;
    items.select_nth_unstable_by(mid, |a, b| {
        a.point[axis]
            .total_cmp(&b.point[axis])
            .then(a.index.cmp(&b.index))
    });
    let left_nodes = node_count(mid);
    nodes[0].right = (id + 1 + left_nodes) as u32;
    let (left, right) = items.split_at_mut(mid);
    let (left_slots, right_slots) = nodes[1..].split_at_mut(left_nodes);
    let (right_start, right_id) = (start + mid, id + 1 + left_nodes);
    if mid >= PARALLEL_BUILD_POINTS / 2 {
        let (a, b) = rayon::join(
            || build(left, start, left_slots, id + 1),
            || build(right, right_start, right_slots, right_id),
        );
        a.and(b)
    } else {
        build(left, start, left_slots, id + 1)?;
        build(right, right_start, right_slots, right_id)
    }
}
