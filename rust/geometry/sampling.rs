use std::cmp::Ordering;
use std::collections::BinaryHeap;

use nalgebra::Point3;

use super::SpatialGrid;

/// When farthest-point sampling stops.
#[derive(Debug, Clone, Copy)]
pub enum StopRule {
    /// After this many points (or all of them, if fewer).
    Count(usize),
    /// When every input point lies within this distance of a chosen point. All chosen points are
    /// then at least this far apart, so the result is an even sampling at about this spacing.
    Radius(f64),
}

#[derive(PartialEq)]
struct Candidate {
    dist: f64,
    index: usize,
}
impl Eq for Candidate {}
impl PartialOrd for Candidate {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Candidate {
    // Farthest first; equal distances resolve to the lower index, so the order is total.
    fn cmp(&self, other: &Self) -> Ordering {
        self.dist
            .total_cmp(&other.dist)
            .then_with(|| other.index.cmp(&self.index))
    }
}

/// Farthest-point sampling: starting from `first`, repeatedly take the point farthest from all
/// points taken so far. Gives spatially even, deterministic subsets (a function of the points and
/// `first` only, so it moves with the cloud under rigid motions). Returns indices in the order
/// taken. Uses a lazy max-heap and a grid, so each step only revisits points near the new pick.
pub fn farthest_point_sampling(points: &[Point3<f64>], stop: StopRule, first: usize) -> Vec<usize> {
    let n = points.len();
    if n == 0 {
        return Vec::new();
    }
    let target = match stop {
        StopRule::Count(k) => k.min(n),
        StopRule::Radius(_) => n,
    };
    if target == 0 {
        return Vec::new();
    }
    let min_gap = match stop {
        StopRule::Radius(r) => r,
        StopRule::Count(_) => 0.0,
    };
    let mut lo = points[0];
    let mut hi = points[0];
    for p in points {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let diag = (hi - lo).norm().max(f64::MIN_POSITIVE);
    let cell = match stop {
        StopRule::Radius(r) if r > 0.0 => r,
        _ => diag / (target as f64).sqrt().max(1.0),
    };
    let grid = SpatialGrid::new(points, cell.max(diag * 1e-6));
    let mut dist = vec![f64::INFINITY; n];
    let mut taken = vec![false; n];
    let mut heap = BinaryHeap::new();
    let mut order = Vec::with_capacity(target.min(4096));
    let mut pick = first.min(n - 1);
    let mut reach = f64::INFINITY;
    loop {
        taken[pick] = true;
        dist[pick] = 0.0;
        order.push(pick);
        if order.len() >= target {
            break;
        }
        let centre = points[pick];
        grid.for_each_near(&centre, reach, |j| {
            if !taken[j] {
                let d = (points[j] - centre).norm();
                if d < dist[j] {
                    dist[j] = d;
                    heap.push(Candidate { dist: d, index: j });
                }
            }
        });
        let next = loop {
            match heap.pop() {
                Some(c) if !taken[c.index] && c.dist == dist[c.index] => break Some(c),
                Some(_) => continue,
                None => break None,
            }
        };
        match next {
            Some(c) if c.dist >= min_gap && c.dist > 0.0 => {
                reach = c.dist;
                pick = c.index;
            }
            _ => break,
        }
    }
    order
}
