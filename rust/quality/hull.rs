//! A 6-D convex hull by Quickhull (Barber, Dobkin & Huhdanpaa 1996), enough for grasp wrench
//! spaces: simplicial facets with unit outward normals and offsets, and the hull volume.
//!
//! Robustness comes from a relative tolerance: a point closer than it to a facet plane counts as
//! on the plane, so near-coplanar input never makes a facet from a degenerate simplex.
//!
//! The work is done by the lean engine in `polytope.rs`; the builder in this file is the
//! reference it was checked against and the fallback when the engine cannot link a step
//! (near-degenerate input), so both give the same answers. The plane geometry both use (the
//! hyperplane through six points or across a horizon ridge, the initial simplex, the input
//! checks) is one copy, in `simplex.rs`.

use nalgebra::SVector;

use super::polytope::{with_workspace, Nearest, Stop};
use super::simplex::{self, checked_scale, initial_simplex, V6};

/// Dimension of wrench space.
pub const DIM: usize = 6;
type Vec6 = SVector<f64, DIM>;

/// Relative tolerance (times the largest |coordinate|) for "outside a facet".
pub(crate) const PLANE_TOLERANCE: f64 = 1e-11;
/// Relative tolerance for the rank test of the initial simplex.
pub(crate) const RANK_TOLERANCE: f64 = 1e-9;

/// Why no hull could be built.
#[derive(Debug, Clone, PartialEq)]
pub enum HullError {
    /// Fewer than 7 points.
    TooFewPoints(usize),
    /// A coordinate is NaN or infinite.
    NotFinite,
    /// The points span fewer than 6 dimensions (their affine rank is given).
    Flat(usize),
    /// More than [`MAX_POINTS`] points.
    TooManyPoints(usize),
    /// Cancelled by [`crate::interrupt::cancel_running`] (Ctrl-C).
    Interrupted,
}

/// One simplicial facet: its vertices (indices into the input) and its plane n·x = offset with
/// n the unit outward normal.
#[derive(Debug, Clone)]
pub struct Facet {
    /// Indices of the facet's vertices among the hull's points.
    pub vertices: [u32; DIM],
    /// Outward unit normal.
    pub normal: Vec6,
    /// Signed distance of the facet's hyperplane from the origin along the normal.
    pub offset: f64,
}

/// The hull: facets and the volume.
#[derive(Debug, Clone)]
pub struct ConvexHull {
    /// The hull's facets.
    pub facets: Vec<Facet>,
    /// 6-D volume of the hull.
    pub volume: f64,
    /// A point strictly inside the hull.
    pub interior: Vec6,
}

struct Work {
    vertices: [u32; DIM],
    normal: Vec6,
    offset: f64,
    /// neighbours[i] is the facet across the ridge that omits vertices[i].
    neighbours: [u32; DIM],
    /// Every input point strictly outside this facet (a complete conflict list, so a facet with
    /// an empty list is a facet of the final hull).
    outside: Vec<u32>,
    alive: bool,
}

/// Most points a hull may have (vertex indices are packed into 25 bits in ridge keys).
pub const MAX_POINTS: usize = 1 << 25;

/// [`simplex::plane`] on nalgebra vectors.
fn plane(pts: &[Vec6; DIM], interior: &Vec6) -> Option<(Vec6, f64)> {
    simplex::plane(&pts.map(Into::into), &(*interior).into()).map(|(n, d)| (Vec6::from(n), d))
}

/// [`simplex::plane_from_ridge`] on nalgebra vectors.
fn plane_from_ridge(
    pts: &[Vec6; DIM],
    apex_slot: usize,
    n_visible: &Vec6,
    n_hidden: &Vec6,
    interior: &Vec6,
    tol: f64,
) -> Option<(Vec6, f64)> {
    let pts: [simplex::V6; DIM] = pts.map(Into::into);
    let (visible, hidden, inside) = ((*n_visible).into(), (*n_hidden).into(), (*interior).into());
    let order = [0, 1, 2, 3, 4, 5];
    simplex::plane_from_ridge(&pts, &order, apex_slot, &visible, &hidden, &inside, tol)
        .map(|(n, d)| (Vec6::from(n), d))
}

/// What to build: the whole hull, or only enough of it to know the inscribed radius about a
/// point (expanding the facet nearest that point first and stopping when it is final).
#[derive(Clone, Copy)]
enum Goal {
    Full,
    Radius(Vec6),
}

struct Builder<'a> {
    points: &'a [Vec6],
    tol: f64,
    interior: Vec6,
    facets: Vec<Work>,
    /// Per-facet visit stamps for the visibility flood (no per-step allocation).
    stamp: Vec<u32>,
    generation: u32,
    /// Per-point stamps for merging two conflict lists without duplicates.
    point_stamp: Vec<u32>,
    point_generation: u32,
    /// The ridges through the current apex: (five sorted vertex indices packed into 25 bits
    /// each, new facet, slot opposite the ridge).
    ridges: Vec<(u128, u32, usize)>,
}

impl<'a> Builder<'a> {
    fn new(points: &'a [Vec6]) -> Result<Self, HullError> {
        let flat: Vec<V6> = points.iter().map(|p| (*p).into()).collect();
        let scale = checked_scale(&flat)?;
        let tol = PLANE_TOLERANCE * scale;
        let (rank, corners) = initial_simplex(&flat, RANK_TOLERANCE * scale);
        if rank < DIM {
            return Err(HullError::Flat(rank));
        }
        let interior: Vec6 = corners.iter().map(|&i| points[i]).sum::<Vec6>() / (DIM + 1) as f64;
        let mut facets: Vec<Work> = Vec::with_capacity(64);
        // The 7 facets of the initial simplex: facet k omits simplex vertex k, and its neighbour
        // opposite any of its vertices (simplex vertex j) is facet j.
        for k in 0..=DIM {
            let mut vertices = [0u32; DIM];
            let mut neighbours = [0u32; DIM];
            for (slot, j) in (0..=DIM).filter(|&j| j != k).enumerate() {
                vertices[slot] = corners[j] as u32;
                neighbours[slot] = j as u32;
            }
            let pts = vertices.map(|i| points[i as usize]);
            let (normal, offset) = plane(&pts, &interior).ok_or(HullError::Flat(DIM - 1))?;
            facets.push(Work {
                vertices,
                normal,
                offset,
                neighbours,
                outside: Vec::new(),
                alive: true,
            });
        }
        let mut is_vertex = vec![false; points.len()];
        for &i in &corners {
            is_vertex[i] = true;
        }
        for (i, p) in points.iter().enumerate() {
            if !is_vertex[i] {
                for f in facets.iter_mut() {
                    if f.normal.dot(p) - f.offset > tol {
                        f.outside.push(i as u32);
                    }
                }
            }
        }
        Ok(Builder {
            points,
            tol,
            interior,
            stamp: vec![0; facets.len()],
            facets,
            generation: 0,
            point_stamp: vec![0; points.len()],
            point_generation: 0,
            ridges: Vec::new(),
        })
    }

    fn height(&self, f: usize, i: u32) -> f64 {
        let w = &self.facets[f];
        w.normal.dot(&self.points[i as usize]) - w.offset
    }

    /// Adds the farthest outside point of facet `fi` to the hull. Returns the new facets.
    fn expand(&mut self, fi: usize) -> Result<std::ops::Range<usize>, HullError> {
        let apex = self.farthest_outside(fi);
        let p = self.points[apex as usize];
        let (visible, horizon) = self.visible_region(fi, &p);
        for &v in &visible {
            self.facets[v as usize].alive = false;
        }
        // One new facet per horizon ridge: the ridge plus the apex.
        let first_new = self.facets.len();
        self.ridges.clear();
        for &(v, slot, other) in &horizon {
            self.add_cone_facet(v, slot, other, apex)?;
        }
        self.link_cone();
        for &v in &visible {
            self.facets[v as usize].outside = Vec::new();
        }
        self.stamp.resize(self.facets.len(), 0);
        Ok(first_new..self.facets.len())
    }

    /// The outside point of facet `fi` farthest above it (ties to the lower index).
    fn farthest_outside(&self, fi: usize) -> u32 {
        *self.facets[fi]
            .outside
            .iter()
            .max_by(|&&a, &&b| {
                self.height(fi, a)
                    .total_cmp(&self.height(fi, b))
                    .then(b.cmp(&a))
            })
            .expect("expand needs outside points")
    }

    /// The facets that `p` sees, by flood fill from `fi`, and the horizon ridges where
    /// visibility stops, as (visible facet, slot, hidden neighbour).
    fn visible_region(&mut self, fi: usize, p: &Vec6) -> (Vec<u32>, Vec<(u32, usize, u32)>) {
        self.generation += 2;
        let (seen_visible, seen_hidden) = (self.generation, self.generation + 1);
        if self.stamp.len() < self.facets.len() {
            self.stamp.resize(self.facets.len(), 0);
        }
        let mut visible = vec![fi as u32];
        self.stamp[fi] = seen_visible;
        let mut horizon = Vec::new();
        let mut q = 0;
        while q < visible.len() {
            let v = visible[q] as usize;
            q += 1;
            for slot in 0..DIM {
                let g = self.facets[v].neighbours[slot] as usize;
                if self.stamp[g] != seen_visible && self.stamp[g] != seen_hidden {
                    let gf = &self.facets[g];
                    self.stamp[g] = if gf.normal.dot(p) - gf.offset > self.tol {
                        visible.push(g as u32);
                        seen_visible
                    } else {
                        seen_hidden
                    };
                }
                if self.stamp[g] == seen_hidden {
                    horizon.push((v as u32, slot, g as u32));
                }
            }
        }
        (visible, horizon)
    }

    /// Adds the facet of the horizon ridge (`v`, `slot`) and `apex`, linked across the ridge
    /// to `other`, with the outside points it inherits; lists its ridges through the apex in
    /// `self.ridges` for [`Self::link_cone`].
    fn add_cone_facet(
        &mut self,
        v: u32,
        slot: usize,
        other: u32,
        apex: u32,
    ) -> Result<(), HullError> {
        let mut vertices = self.facets[v as usize].vertices;
        vertices[slot] = apex;
        let pts = vertices.map(|i| self.points[i as usize]);
        let (normal, offset) = plane_from_ridge(
            &pts,
            slot,
            &self.facets[v as usize].normal,
            &self.facets[other as usize].normal,
            &self.interior,
            self.tol,
        )
        .ok_or(HullError::Flat(DIM - 1))?;
        let id = self.facets.len() as u32;
        let mut neighbours = [u32::MAX; DIM];
        neighbours[slot] = other;
        let back = self.facets[other as usize]
            .neighbours
            .iter()
            .position(|&x| x == v)
            .expect("neighbourhood is symmetric");
        self.facets[other as usize].neighbours[back] = id;
        // Points outside the new facet were outside one of the two facets at its ridge.
        self.point_generation += 1;
        let mark = self.point_generation;
        let mut outside = Vec::new();
        for src in [v as usize, other as usize] {
            for &i in &self.facets[src].outside {
                if i != apex && self.point_stamp[i as usize] != mark {
                    self.point_stamp[i as usize] = mark;
                    if normal.dot(&self.points[i as usize]) - offset > self.tol {
                        outside.push(i);
                    }
                }
            }
        }
        self.facets.push(Work {
            vertices,
            normal,
            offset,
            neighbours,
            outside,
            alive: true,
        });
        // Ridges through the apex connect the new facets with each other: listed here with
        // their sorted vertices (one sort of the facet's six), paired by `link_cone`.
        let mut order: [usize; DIM] = std::array::from_fn(|k| k);
        order.sort_unstable_by_key(|&k| vertices[k]);
        for s in (0..DIM).filter(|&s| s != slot) {
            let key = order
                .iter()
                .filter(|&&k| k != s)
                .fold(0u128, |key, &k| (key << 25) | u128::from(vertices[k]));
            self.ridges.push((key, id, s));
        }
        Ok(())
    }

    /// Links the new facets with each other: each ridge through the apex is shared by exactly
    /// two of them, adjacent once the listed ridges are sorted.
    fn link_cone(&mut self) {
        self.ridges.sort_unstable_by_key(|r| r.0);
        let mut k = 0;
        while k + 1 < self.ridges.len() {
            let ((a, fa, sa), (b, fb, sb)) = (self.ridges[k], self.ridges[k + 1]);
            if a == b {
                self.facets[fa as usize].neighbours[sa] = fb;
                self.facets[fb as usize].neighbours[sb] = fa;
                k += 2;
            } else {
                k += 1;
            }
        }
    }

    fn run(&mut self, goal: Goal) -> Result<Option<f64>, HullError> {
        match goal {
            Goal::Full => {
                let mut stack: Vec<usize> = (0..self.facets.len()).collect();
                while let Some(fi) = stack.pop() {
                    if self.facets[fi].alive && !self.facets[fi].outside.is_empty() {
                        let new = self.expand(fi)?;
                        stack.extend(new);
                    }
                }
                Ok(None)
            }
            Goal::Radius(x) => {
                // Min-heap on the slack of x below each facet plane.
                let slack = |f: &Work| f.offset - f.normal.dot(&x);
                let mut heap: std::collections::BinaryHeap<std::cmp::Reverse<(Ordered, usize)>> =
                    self.facets
                        .iter()
                        .enumerate()
                        .map(|(i, f)| std::cmp::Reverse((Ordered(slack(f)), i)))
                        .collect();
                while let Some(std::cmp::Reverse((Ordered(s), fi))) = heap.pop() {
                    if !self.facets[fi].alive {
                        continue;
                    }
                    if self.facets[fi].outside.is_empty() {
                        // The nearest facet is final: it bounds the inscribed ball.
                        return Ok(Some(s));
                    }
                    for f in self.expand(fi)? {
                        heap.push(std::cmp::Reverse((Ordered(slack(&self.facets[f])), f)));
                    }
                }
                Err(HullError::Flat(DIM - 1))
            }
        }
    }
}

/// A total order on f64 for the heaps here and in `polytope` (NaN never occurs: input is
/// checked finite).
#[derive(Clone, Copy, PartialEq)]
pub(super) struct Ordered(pub(super) f64);
impl Eq for Ordered {}
impl PartialOrd for Ordered {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Ordered {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

impl ConvexHull {
    /// The convex hull of `points` (at least 7, spanning 6 dimensions).
    pub fn new(points: &[Vec6]) -> Result<ConvexHull, HullError> {
        let pts: Vec<V6> = points.iter().map(|p| (*p).into()).collect();
        let lean = with_workspace(|w| {
            w.build(&pts)?;
            let facets: Vec<Facet> = w
                .facets()
                .map(|(vertices, n, offset)| Facet {
                    vertices,
                    normal: Vec6::from(*n),
                    offset,
                })
                .collect();
            Ok(ConvexHull {
                facets,
                volume: w.volume(),
                interior: Vec6::from(w.interior()),
            })
        });
        match lean {
            Err(HullError::Flat(r)) if r == DIM - 1 => ConvexHull::reference(points),
            other => other,
        }
    }

    /// The same hull by the reference builder (slower; kept to check the engine against and as
    /// its fallback).
    pub fn reference(points: &[Vec6]) -> Result<ConvexHull, HullError> {
        let mut b = Builder::new(points)?;
        b.run(Goal::Full)?;
        let interior = b.interior;
        let facets: Vec<Facet> = b
            .facets
            .into_iter()
            .filter(|f| f.alive)
            .map(|f| Facet {
                vertices: f.vertices,
                normal: f.normal,
                offset: f.offset,
            })
            .collect();
        let volume = facets
            .iter()
            .map(|f| {
                simplex::det6(&f.vertices.map(|i| (points[i as usize] - interior).into())).abs()
            })
            .sum::<f64>()
            / 720.0;
        Ok(ConvexHull {
            facets,
            volume,
            interior,
        })
    }

    /// Signed distance from `x` to the hull boundary: positive inside (the smallest facet slack),
    /// negative or zero outside or on it.
    pub fn depth(&self, x: &Vec6) -> f64 {
        self.facets
            .iter()
            .map(|f| f.offset - f.normal.dot(x))
            .fold(f64::INFINITY, f64::min)
    }
}

/// Runs the engine's nearest-facet search, falling back to the reference builder's.
fn nearest(points: &[Vec6], x: &Vec6, stop: Stop) -> Result<Nearest, HullError> {
    let pts: Vec<V6> = points.iter().map(|p| (*p).into()).collect();
    let target: V6 = (*x).into();
    match with_workspace(|w| w.nearest(&pts, &target, stop)) {
        Err(HullError::Flat(r)) if r == DIM - 1 => {
            Ok(Nearest::Exact(hull_depth_reference(points, x)?))
        }
        other => other,
    }
}

/// [`hull_depth`] by the reference builder (its nearest-first Quickhull with complete conflict
/// lists; slower, kept to check the engine against and as its fallback).
pub fn hull_depth_reference(points: &[Vec6], x: &Vec6) -> Result<f64, HullError> {
    let mut b = Builder::new(points)?;
    Ok(b.run(Goal::Radius(*x))?.unwrap_or(0.0))
}

/// The same value as `ConvexHull::new(points)?.depth(x)` — the smallest slack of `x` below the
/// hull's facet planes, positive exactly when `x` is strictly inside — computed by expanding only
/// the facets nearest `x` (an expanding inner polytope refined by support points, Zheng 2013).
pub fn hull_depth(points: &[Vec6], x: &Vec6) -> Result<f64, HullError> {
    match nearest(points, x, Stop::Exact)? {
        Nearest::Exact(d) => Ok(d),
        Nearest::Decided(_) => unreachable!("an exact search always ends exact"),
    }
}

/// Whether `hull_depth(points, x)? >= threshold`, exactly (the same answer on every input),
/// usually sooner: the search stops as soon as its lower bound (the inner polytope's nearest
/// facet) or its upper bound (the smallest support value seen) is clear of the threshold by
/// [`DECISION_MARGIN`] (relative); closer calls finish the exact search.
pub fn hull_depth_at_least(points: &[Vec6], x: &Vec6, threshold: f64) -> Result<bool, HullError> {
    if threshold.is_nan() {
        return Ok(false);
    }
    let scale = points
        .iter()
        .map(|p| p.amax())
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    let stop = Stop::AtLeast {
        threshold,
        margin: DECISION_MARGIN * scale,
    };
    Ok(match nearest(points, x, stop)? {
        Nearest::Exact(d) => d >= threshold,
        Nearest::Decided(answer) => answer,
    })
}

/// How far (relative to the largest |coordinate|) a bound must clear the threshold before
/// [`hull_depth_at_least`] trusts it: far above the engine's plane tolerance and rounding.
pub const DECISION_MARGIN: f64 = 1e-9;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hypercube_facets_volume_and_depth() {
        let mut pts = Vec::new();
        for mask in 0..64u32 {
            pts.push(Vec6::from_fn(
                |i, _| if mask & (1 << i) != 0 { 1.0 } else { -1.0 },
            ));
        }
        // Interior points must not change anything.
        pts.push(Vec6::zeros());
        pts.push(Vec6::repeat(0.5));
        let hull = ConvexHull::new(&pts).unwrap();
        assert!((hull.volume - 64.0).abs() < 1e-9, "volume {}", hull.volume);
        assert!((hull.depth(&Vec6::zeros()) - 1.0).abs() < 1e-12);
        assert!((hull.depth(&Vec6::repeat(0.25)) - 0.75).abs() < 1e-12);
        for f in &hull.facets {
            assert!((f.offset - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn cross_polytope_epsilon() {
        let mut pts = Vec::new();
        for i in 0..DIM {
            for s in [-1.0, 1.0] {
                let mut p = Vec6::zeros();
                p[i] = s;
                pts.push(p);
            }
        }
        let hull = ConvexHull::new(&pts).unwrap();
        assert_eq!(hull.facets.len(), 64);
        let fast = hull_depth(&pts, &Vec6::zeros()).unwrap();
        assert!((fast - 1.0 / 6f64.sqrt()).abs() < 1e-12);
        assert!((hull.depth(&Vec6::zeros()) - 1.0 / 6f64.sqrt()).abs() < 1e-12);
        assert!((hull.volume - 64.0 / 720.0).abs() < 1e-12);
    }

    #[test]
    fn degenerate_inputs() {
        assert_eq!(
            ConvexHull::new(&[Vec6::zeros(); 3]).unwrap_err(),
            HullError::TooFewPoints(3)
        );
        let flat: Vec<Vec6> = (0..20)
            .map(|i| Vec6::new(i as f64, (i * i) as f64, 1.0, 0.0, (i % 3) as f64, 0.0))
            .collect();
        assert!(matches!(ConvexHull::new(&flat), Err(HullError::Flat(_))));
        let mut nan = flat.clone();
        nan[2][1] = f64::NAN;
        assert_eq!(ConvexHull::new(&nan).unwrap_err(), HullError::NotFinite);
    }
}
