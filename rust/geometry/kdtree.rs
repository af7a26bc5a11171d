use std::borrow::Cow;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

use nalgebra::Point3;

/// A static 3-d tree over a point set for k-nearest-neighbour queries (the merge stage links
/// regions through the k nearest neighbours of their points).
pub struct KdTree<'a> {
    points: Cow<'a, [Point3<f64>]>,
    /// Point indices, permuted so that every node's points are a contiguous range.
    order: Vec<u32>,
    /// The points in `order`: a leaf's points lie side by side for the nearest-point scan.
    ordered: Vec<Point3<f64>>,
    nodes: Vec<KdNode>,
}

#[derive(Clone, Copy)]
struct KdNode {
    start: u32,
    end: u32,
    /// Children node indices (u32::MAX for a leaf); split axis and value.
    left: u32,
    right: u32,
    axis: u8,
    split: f64,
}

/// Points per leaf bucket.
const LEAF_SIZE: usize = 12;
/// A far cell is skipped only when its distance bound exceeds the best found by more than
/// this factor: the bound is updated incrementally, and its rounding (a few ulps) must not
/// skip a point tied with the best (ties go to the lower index).
const BOUND_SLACK: f64 = 1.0 + 1e-12;

/// An inner node as a query sees it: the child on its side, the other one, the split axis, the
/// query's signed distance to the split plane, and the far child's cell distance bound.
struct Split {
    near: u32,
    far: u32,
    axis: usize,
    diff: f64,
    far_distance: f64,
}

impl Split {
    /// `n` seen from `q`, whose cell offsets and bound (see [`KdTree::search_one`]) are those
    /// of `n`'s cell.
    fn of(n: &KdNode, q: &Point3<f64>, offsets: &[f64; 3], cell_distance: f64) -> Split {
        let axis = n.axis as usize;
        let diff = q[axis] - n.split;
        let (near, far) = if diff < 0.0 {
            (n.left, n.right)
        } else {
            (n.right, n.left)
        };
        let before = offsets[axis];
        Split {
            near,
            far,
            axis,
            diff,
            far_distance: cell_distance - before * before + diff * diff,
        }
    }
}

#[derive(PartialEq)]
struct Near(f64, u32);
impl Eq for Near {}
impl PartialOrd for Near {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Near {
    // Max-heap on distance, then index, so the k kept are a function of the input alone.
    fn cmp(&self, other: &Self) -> Ordering {
        self.0.total_cmp(&other.0).then(self.1.cmp(&other.1))
    }
}

impl<'a> KdTree<'a> {
    /// Builds the tree over `points` (borrowed, not copied).
    pub fn new(points: &'a [Point3<f64>]) -> Self {
        Self::from_cow(Cow::Borrowed(points))
    }

    /// A tree that owns its points (for structures that outlive the caller's slice).
    pub fn owning(points: Vec<Point3<f64>>) -> KdTree<'static> {
        KdTree::from_cow(Cow::Owned(points))
    }

    fn from_cow(points: Cow<'a, [Point3<f64>]>) -> Self {
        let len = points.len();
        let mut tree = KdTree {
            points,
            order: (0..len as u32).collect(),
            ordered: Vec::new(),
            nodes: Vec::new(),
        };
        if len > 0 {
            tree.build(0, len);
        }
        tree.ordered = tree
            .order
            .iter()
            .map(|&i| tree.points[i as usize])
            .collect();
        tree
    }

    /// The points the tree was built on.
    pub fn points(&self) -> &[Point3<f64>] {
        &self.points
    }

    /// The point nearest to `query` and its squared distance (`None` for an empty tree).
    /// Ties resolve to the lower index, as in [`KdTree::nearest`]; no allocation.
    pub fn nearest_one(&self, query: &Point3<f64>) -> Option<(usize, f64)> {
        self.nearest_beating(query, (f64::INFINITY, u32::MAX))
    }

    /// [`KdTree::nearest_one`] that starts from `hint`, a point index the caller expects to lie
    /// near `query` (for a query that moves little between calls): the search then begins with
    /// the hint's distance as the bound to beat, and its answer is the same as without it.
    pub fn nearest_one_from(&self, query: &Point3<f64>, hint: usize) -> Option<(usize, f64)> {
        let start = self
            .points
            .get(hint)
            .map_or((f64::INFINITY, u32::MAX), |p| {
                ((p - query).norm_squared(), hint as u32)
            });
        self.nearest_beating(query, start)
    }

    /// The nearest point, searched with `best` (squared distance, index) as the one to beat.
    fn nearest_beating(&self, query: &Point3<f64>, mut best: (f64, u32)) -> Option<(usize, f64)> {
        if self.nodes.is_empty() {
            return None;
        }
        self.search_one(0, query, &mut best, &mut [0.0; 3], 0.0);
        Some((best.1 as usize, best.0))
    }

    /// Nearest-point search below `node`. `offsets` are the query's distances to the node's
    /// cell along each axis (0 where it lies within the cell's extent) and `cell_distance` the
    /// sum of their squares, a lower bound on any of its points' squared distances (Arya and
    /// Mount's incremental distance): a far side is searched only when that bound can still
    /// match the best found, which skips more of the tree than the split distance alone.
    fn search_one(
        &self,
        node: u32,
        q: &Point3<f64>,
        best: &mut (f64, u32),
        offsets: &mut [f64; 3],
        cell_distance: f64,
    ) {
        let n = self.nodes[node as usize];
        if n.left == u32::MAX {
            let range = n.start as usize..n.end as usize;
            for (p, &i) in self.ordered[range.clone()].iter().zip(&self.order[range]) {
                let d = (p - q).norm_squared();
                if d < best.0 || (d == best.0 && i < best.1) {
                    *best = (d, i);
                }
            }
            return;
        }
        let split = Split::of(&n, q, offsets, cell_distance);
        self.search_one(split.near, q, best, offsets, cell_distance);
        if split.far_distance <= best.0 * BOUND_SLACK {
            let before = std::mem::replace(&mut offsets[split.axis], split.diff);
            self.search_one(split.far, q, best, offsets, split.far_distance);
            offsets[split.axis] = before;
        }
    }

    fn build(&mut self, start: usize, end: usize) -> u32 {
        let id = self.nodes.len() as u32;
        self.nodes.push(KdNode {
            start: start as u32,
            end: end as u32,
            left: u32::MAX,
            right: u32::MAX,
            axis: 0,
            split: 0.0,
        });
        if end - start <= LEAF_SIZE {
            return id;
        }
        let slice = &self.order[start..end];
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for &i in slice {
            let p = self.points[i as usize];
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let axis = (0..3)
            .max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b])))
            .unwrap_or(0);
        let mid = (end - start) / 2;
        let pts = &self.points;
        self.order[start..end].select_nth_unstable_by(mid, |&a, &b| {
            pts[a as usize][axis]
                .total_cmp(&pts[b as usize][axis])
                .then(a.cmp(&b))
        });
        let split = pts[self.order[start + mid] as usize][axis];
        let left = self.build(start, start + mid);
        let right = self.build(start + mid, end);
        let node = &mut self.nodes[id as usize];
        node.left = left;
        node.right = right;
        node.axis = axis as u8;
        node.split = split;
        id
    }

    /// Indices of the `k` points nearest to `query` (itself included if it is in the set),
    /// nearest first; ties resolve to the lower index.
    pub fn nearest(&self, query: &Point3<f64>, k: usize) -> Vec<usize> {
        let mut heap = BinaryHeap::with_capacity(k + 1);
        if k > 0 && !self.nodes.is_empty() {
            self.search(0, query, k, &mut heap, &mut [0.0; 3], 0.0);
        }
        let mut out: Vec<Near> = heap.into_vec();
        out.sort();
        out.into_iter().map(|n| n.1 as usize).collect()
    }

    /// k-nearest search below `node`, with the cell distances of [`KdTree::search_one`].
    fn search(
        &self,
        node: u32,
        q: &Point3<f64>,
        k: usize,
        heap: &mut BinaryHeap<Near>,
        offsets: &mut [f64; 3],
        cell_distance: f64,
    ) {
        let n = self.nodes[node as usize];
        if n.left == u32::MAX {
            let range = n.start as usize..n.end as usize;
            for (p, &i) in self.ordered[range.clone()].iter().zip(&self.order[range]) {
                let d = (p - q).norm_squared();
                if heap.len() < k {
                    heap.push(Near(d, i));
                } else if let Some(top) = heap.peek() {
                    if Near(d, i) < *top {
                        heap.pop();
                        heap.push(Near(d, i));
                    }
                }
            }
            return;
        }
        let split = Split::of(&n, q, offsets, cell_distance);
        self.search(split.near, q, k, heap, offsets, cell_distance);
        let worst = heap.peek().map(|t| t.0).unwrap_or(f64::INFINITY);
        if heap.len() < k || split.far_distance <= worst * BOUND_SLACK {
            let before = std::mem::replace(&mut offsets[split.axis], split.diff);
            self.search(split.far, q, k, heap, offsets, split.far_distance);
            offsets[split.axis] = before;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The k nearest of `pts` to `q` by brute force, ties to the lower index.
    fn brute_force(pts: &[Point3<f64>], q: &Point3<f64>, k: usize) -> Vec<usize> {
        let mut all: Vec<usize> = (0..pts.len()).collect();
        all.sort_by(|&a, &b| {
            (pts[a] - q)
                .norm_squared()
                .total_cmp(&(pts[b] - q).norm_squared())
                .then(a.cmp(&b))
        });
        all.truncate(k);
        all
    }

    #[test]
    fn matches_brute_force() {
        let pts: Vec<Point3<f64>> = (0..2000)
            .map(|i| {
                let t = i as f64;
                Point3::new(
                    (t * 0.731).sin(),
                    (t * 1.377).cos(),
                    (t * 0.113).sin() * 2.0,
                )
            })
            .collect();
        let tree = KdTree::new(&pts);
        for qi in (0..2000).step_by(37) {
            let q = pts[qi] + nalgebra::Vector3::new(0.01, -0.02, 0.005);
            let all = brute_force(&pts, &q, 7);
            assert_eq!(tree.nearest(&q, 7), all);
            assert_eq!(tree.nearest_one(&q).map(|n| n.0), Some(all[0]));
            // Any hint, near, far or no point at all, gives the same answer.
            for hint in [all[0], all[6], (qi * 31 + 500) % 2000, usize::MAX] {
                assert_eq!(tree.nearest_one_from(&q, hint), tree.nearest_one(&q));
            }
        }
    }

    /// On a shuffled grid of spacing 0.1, queries at nodes, edge midpoints, face and cell
    /// centres are equidistant from 2 to 8 points: the searches must still keep the lowest
    /// indices, however the cells' distance bounds round.
    #[test]
    fn ties_on_a_grid_go_to_the_lower_index() {
        let mut pts: Vec<Point3<f64>> = Vec::new();
        for i in 0..12 {
            for j in 0..11 {
                for k in 0..10 {
                    pts.push(Point3::new(i as f64, j as f64, k as f64) * 0.1);
                }
            }
        }
        // A fixed shuffle, so that the indices do not follow the coordinates.
        let n = pts.len();
        for a in 0..n {
            pts.swap(a, (a * 7919 + 13) % n);
        }
        let tree = KdTree::new(&pts);
        let halves = [0.0, 0.05];
        for (a, base) in pts.iter().enumerate().step_by(11) {
            for (dx, dy, dz) in halves
                .iter()
                .flat_map(|&x| halves.iter().flat_map(move |&y| halves.map(|z| (x, y, z))))
            {
                let q = base + nalgebra::Vector3::new(dx, dy, dz);
                let all = brute_force(&pts, &q, 9);
                assert_eq!(tree.nearest(&q, 9), all, "query {a} + ({dx}, {dy}, {dz})");
                assert_eq!(tree.nearest_one(&q).map(|n| n.0), Some(all[0]));
                // A hint tied with the nearest but of a higher index must not win the tie.
                for hint in [all[1], all[8], (a * 31 + 7) % n] {
                    let found = tree.nearest_one_from(&q, hint).map(|n| n.0);
                    assert_eq!(found, Some(all[0]), "query {a}, hint {hint}");
                }
            }
        }
    }
}
