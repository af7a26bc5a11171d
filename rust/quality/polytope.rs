//! A lean 6-D hull engine on plain arrays: Quickhull with complete conflict lists for the whole
//! hull (and the volume), and the expanding-polytope search for ε alone (Zheng 2013, the EPA of
//! collision detection): grow a polytope inside the hull, always refining its facet nearest the
//! query point with the support point in that facet's normal, until that facet is a facet of the
//! hull. The inner polytope's nearest facet bounds ε from below and each support value bounds it
//! from above, so a threshold question usually stops long before the answer is exact.
//!
//! Facets are stored in one array with their neighbours; new facets are linked to each other by
//! walking the seen facets around each 4-face of the horizon (no table, no sorting); conflict
//! lists share one pool, and all buffers live in a per-thread workspace, so the loop does not
//! allocate once the workspace has grown to the problem size.

use std::cell::RefCell;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

use super::hull::{HullError, Ordered, DIM, PLANE_TOLERANCE, RANK_TOLERANCE};
use super::simplex::{checked_scale, det6, dot, initial_simplex, plane, plane_from_ridge, sub, V6};

const NONE: u32 = u32::MAX;

/// A facet: plane n·x = d (n unit, outward), vertices, and neighbours (`nb[k]` is across the
/// ridge that omits `v[k]`); `out` is the facet's slice of the conflict pool.
#[derive(Clone, Copy)]
struct Face {
    n: V6,
    d: f64,
    v: [u32; DIM],
    nb: [u32; DIM],
    out_start: u32,
    out_len: u32,
    far: u32,
    alive: bool,
}

/// Which question a nearest-facet search answers.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Stop {
    /// The exact smallest slack.
    Exact,
    /// Whether the smallest slack is at least this (decided early when the bounds allow; ties
    /// within `margin` are settled by the exact value).
    AtLeast { threshold: f64, margin: f64 },
}

/// What a nearest-facet search found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Nearest {
    /// The smallest slack of the query point below the hull's facet planes.
    Exact(f64),
    /// The bounds decided the threshold question before the exact value was known.
    Decided(bool),
}

/// The reusable workspace.
#[derive(Default)]
pub(crate) struct Polytope {
    pts: Vec<V6>,
    tol: f64,
    interior: V6,
    faces: Vec<Face>,
    stamp: Vec<u32>,
    generation: u32,
    pool: Vec<u32>,
    point_stamp: Vec<u32>,
    point_generation: u32,
    visible: Vec<u32>,
    horizon: Vec<(u32, u8, u32)>,
    heap: BinaryHeap<Reverse<(Ordered, u32)>>,
    stack: Vec<u32>,
}

/// Facet expansions between two looks for a cancellation.
const INTERRUPT_POLL: usize = 256;

thread_local! {
    static WORKSPACE: RefCell<Polytope> = RefCell::new(Polytope::default());
}

/// Runs `f` with this thread's workspace.
pub(crate) fn with_workspace<R>(f: impl FnOnce(&mut Polytope) -> R) -> R {
    WORKSPACE.with(|w| match w.try_borrow_mut() {
        Ok(mut w) => f(&mut w),
        // Re-entered (not done by this module): a fresh workspace keeps it correct.
        Err(_) => f(&mut Polytope::default()),
    })
}

impl Polytope {
    /// Starts from the initial simplex of `points`; with `lists`, every other point is put on
    /// the conflict list of each simplex facet it lies outside.
    pub(crate) fn start(&mut self, points: &[V6], lists: bool) -> Result<(), HullError> {
        let scale = checked_scale(points)?;
        self.tol = PLANE_TOLERANCE * scale;
        let (rank, simplex) = initial_simplex(points, RANK_TOLERANCE * scale);
        if rank < DIM {
            return Err(HullError::Flat(rank));
        }
        self.pts.clear();
        self.pts.extend_from_slice(points);
        let mut centre = [0.0; DIM];
        for &i in &simplex {
            centre
                .iter_mut()
                .zip(&points[i])
                .for_each(|(c, &x)| *c += x);
        }
        self.interior = centre.map(|c| c / (DIM + 1) as f64);
        self.faces.clear();
        self.pool.clear();
        // Facet k omits simplex vertex k; its neighbour opposite simplex vertex j is facet j.
        for k in 0..=DIM {
            let mut v = [0u32; DIM];
            let mut nb = [0u32; DIM];
            for (slot, j) in (0..=DIM).filter(|&j| j != k).enumerate() {
                v[slot] = simplex[j] as u32;
                nb[slot] = j as u32;
            }
            let at = v.map(|i| points[i as usize]);
            let (n, d) = plane(&at, &self.interior).ok_or(HullError::Flat(DIM - 1))?;
            self.faces.push(Face {
                n,
                d,
                v,
                nb,
                out_start: 0,
                out_len: 0,
                far: NONE,
                alive: true,
            });
        }
        self.stamp.clear();
        self.stamp.resize(self.faces.len(), 0);
        self.generation = 0;
        self.point_stamp.clear();
        self.point_stamp.resize(points.len(), 0);
        self.point_generation = 0;
        if lists {
            self.assign_outside(&simplex);
        }
        Ok(())
    }

    /// Puts every point but the simplex's on the conflict list of each starting facet it lies
    /// outside, and notes each facet's farthest.
    fn assign_outside(&mut self, simplex: &[usize]) {
        for f in 0..self.faces.len() {
            let face = self.faces[f];
            let start = self.pool.len();
            let mut far = (NONE, f64::NEG_INFINITY);
            for (i, p) in self.pts.iter().enumerate() {
                let h = dot(&face.n, p) - face.d;
                if h > self.tol && !simplex.contains(&i) {
                    self.pool.push(i as u32);
                    if h > far.1 {
                        far = (i as u32, h);
                    }
                }
            }
            let face = &mut self.faces[f];
            face.out_start = start as u32;
            face.out_len = (self.pool.len() - start) as u32;
            face.far = far.0;
        }
    }

    /// The facets seen from `p` (flood fill from `seed`, which must see it) and the horizon
    /// ridges (seen facet, slot, hidden neighbour).
    fn flood(&mut self, seed: u32, p: &V6) {
        self.generation += 2;
        let (seen, hidden) = (self.generation, self.generation + 1);
        self.stamp.resize(self.faces.len(), 0);
        self.visible.clear();
        self.horizon.clear();
        self.visible.push(seed);
        self.stamp[seed as usize] = seen;
        let mut q = 0;
        while q < self.visible.len() {
            let v = self.visible[q];
            q += 1;
            for slot in 0..DIM {
                let g = self.faces[v as usize].nb[slot];
                let s = self.stamp[g as usize];
                if s == seen {
                    continue;
                }
                if s != hidden {
                    let gf = &self.faces[g as usize];
                    if dot(&gf.n, p) - gf.d > self.tol {
                        self.stamp[g as usize] = seen;
                        self.visible.push(g);
                        continue;
                    }
                    self.stamp[g as usize] = hidden;
                }
                self.horizon.push((v, slot as u8, g));
            }
        }
    }

    /// The conflict list of a new facet (n, d): the points outside it among those outside
    /// either facet at its ridge, appended to the pool. Returns (start, len, farthest).
    fn conflicts(&mut self, n: &V6, d: f64, sources: [usize; 2], apex: u32) -> (u32, u32, u32) {
        self.point_generation += 1;
        let mark = self.point_generation;
        let start = self.pool.len();
        let mut far = (NONE, f64::NEG_INFINITY);
        for src in sources {
            let (a, len) = (
                self.faces[src].out_start as usize,
                self.faces[src].out_len as usize,
            );
            for k in a..a + len {
                let i = self.pool[k];
                if i != apex && self.point_stamp[i as usize] != mark {
                    self.point_stamp[i as usize] = mark;
                    let h = dot(n, &self.pts[i as usize]) - d;
                    if h > self.tol {
                        self.pool.push(i);
                        if h > far.1 {
                            far = (i, h);
                        }
                    }
                }
            }
        }
        (start as u32, (self.pool.len() - start) as u32, far.0)
    }

    /// Adds point `apex`, outside facet `seed`, to the polytope. Returns the new facets.
    fn expand(
        &mut self,
        seed: u32,
        apex: u32,
        lists: bool,
    ) -> Result<std::ops::Range<usize>, HullError> {
        let broken = HullError::Flat(DIM - 1);
        let p = self.pts[apex as usize];
        self.flood(seed, &p);
        let first = self.faces.len();
        for h in 0..self.horizon.len() {
            let (v, slot, other) = self.horizon[h];
            let (v, slot) = (v as usize, slot as usize);
            let mut verts = self.faces[v].v;
            verts[slot] = apex;
            let (n_v, n_o) = (&self.faces[v].n, &self.faces[other as usize].n);
            let (n, d) =
                plane_from_ridge(&self.pts, &verts, slot, n_v, n_o, &self.interior, self.tol)
                    .ok_or(broken.clone())?;
            let id = self.faces.len() as u32;
            let o = &mut self.faces[other as usize];
            let back =
                o.nb.iter()
                    .position(|&x| x == v as u32)
                    .ok_or(broken.clone())?;
            o.nb[back] = id;
            // The seen facet's horizon slot names its new facet, for `link_new`'s walks.
            self.faces[v].nb[slot] = id;
            let (out_start, out_len, far) = if lists {
                self.conflicts(&n, d, [v, other as usize], apex)
            } else {
                (0, 0, NONE)
            };
            let mut nb = [NONE; DIM];
            nb[slot] = other;
            self.faces.push(Face {
                n,
                d,
                v: verts,
                nb,
                out_start,
                out_len,
                far,
                alive: true,
            });
        }
        self.link_new(first, &broken)?;
        for &v in &self.visible {
            self.faces[v as usize].alive = false;
        }
        Ok(first..self.faces.len())
    }

    /// Links the new facets from `first` on to each other across their ridges through the apex
    /// (the apex sits in each one's horizon slot, the one slot already linked). Each such ridge
    /// is the apex joined to a 4-face of the horizon; its other new facet is found by walking the
    /// seen facets around that 4-face ([`Polytope::across_apex`]).
    fn link_new(&mut self, first: usize, broken: &HullError) -> Result<(), HullError> {
        for nf in first..self.faces.len() {
            let (seen, slot, _) = self.horizon[nf - first];
            let slot = slot as usize;
            for s in (0..DIM).filter(|&s| s != slot) {
                if self.faces[nf].nb[s] != NONE {
                    continue;
                }
                let (other, t) = self
                    .across_apex(seen as usize, slot, s, first)
                    .ok_or(broken.clone())?;
                self.faces[nf].nb[s] = other;
                self.faces[other as usize].nb[t] = nf as u32;
            }
        }
        Ok(())
    }

    /// The new facet across ridge `s` of the new facet on ridge `slot` of seen facet `seen`, and
    /// the slot of that ridge in it. The ridge is the apex joined to the 4-face F of `seen`'s
    /// vertices but those at `slot` and `s`. The facets around F form a cycle, and the seen ones
    /// an arc of it: the walk leaves `seen` across its ridge omitting the vertex at `s`, and goes
    /// on through seen facets, each time across the ridge omitting the vertex it kept from the
    /// facet before, until it crosses a horizon ridge, whose new facet is the answer (every
    /// horizon slot of a seen facet names its new facet by then). `None` if the links are
    /// inconsistent (a broken polytope).
    fn across_apex(
        &self,
        seen: usize,
        slot: usize,
        s: usize,
        first: usize,
    ) -> Option<(u32, usize)> {
        let faces = &self.faces;
        let (mut at, mut omit, mut keep) = (seen, faces[seen].v[s], faces[seen].v[slot]);
        for _ in 0..self.visible.len() {
            let k = faces[at].v.iter().position(|&x| x == omit)?;
            let next = faces[at].nb[k];
            if next as usize >= first {
                let t = faces[next as usize].v.iter().position(|&x| x == keep)?;
                return Some((next, t));
            }
            if self.stamp[next as usize] != self.generation {
                return None; // a hidden facet across a ridge that is not on the horizon
            }
            // A seen facet: its vertices are F, `keep` and the one across from `at`.
            let back = faces[next as usize]
                .nb
                .iter()
                .position(|&x| x == at as u32)?;
            (omit, keep, at) = (keep, faces[next as usize].v[back], next as usize);
        }
        None
    }

    /// Builds the whole hull of `points`.
    pub(crate) fn build(&mut self, points: &[V6]) -> Result<(), HullError> {
        self.start(points, true)?;
        self.stack.clear();
        self.stack.extend(0..self.faces.len() as u32);
        let mut steps = 0usize;
        while let Some(f) = self.stack.pop() {
            steps += 1;
            if steps % INTERRUPT_POLL == 0 {
                crate::interrupt::check().map_err(|_| HullError::Interrupted)?;
            }
            let face = &self.faces[f as usize];
            if face.alive && face.out_len > 0 {
                let new = self.expand(f, face.far, true)?;
                self.stack.extend(new.map(|x| x as u32));
            }
        }
        Ok(())
    }

    /// The facets of the hull built by [`Polytope::build`]: (vertices, unit normal, offset).
    pub(crate) fn facets(&self) -> impl Iterator<Item = ([u32; DIM], &V6, f64)> + '_ {
        self.faces
            .iter()
            .filter(|f| f.alive)
            .map(|f| (f.v, &f.n, f.d))
    }

    /// A point strictly inside the hull.
    pub(crate) fn interior(&self) -> V6 {
        self.interior
    }

    /// Volume of the hull built by [`Polytope::build`]: the simplices from the interior point
    /// to every facet.
    pub(crate) fn volume(&self) -> f64 {
        let c = self.interior;
        let sum: f64 = self
            .facets()
            .map(|(v, _, _)| det6(&v.map(|i| sub(&self.pts[i as usize], &c))).abs())
            .sum();
        sum / 720.0
    }

    /// The smallest slack of `x` below the facet planes of the hull of `points` (positive
    /// exactly when `x` is strictly inside), by expanding only the nearest facets; or, for
    /// [`Stop::AtLeast`], whether it is at least the threshold.
    pub(crate) fn nearest(
        &mut self,
        points: &[V6],
        x: &V6,
        stop: Stop,
    ) -> Result<Nearest, HullError> {
        self.start(points, false)?;
        self.heap.clear();
        for (i, f) in self.faces.iter().enumerate() {
            self.heap
                .push(Reverse((Ordered(f.d - dot(&f.n, x)), i as u32)));
        }
        let mut upper = f64::INFINITY;
        let mut steps = 0usize;
        while let Some(Reverse((Ordered(slack), f))) = self.heap.pop() {
            steps += 1;
            if steps % INTERRUPT_POLL == 0 {
                crate::interrupt::check().map_err(|_| HullError::Interrupted)?;
            }
            let face = self.faces[f as usize];
            if !face.alive {
                continue;
            }
            if let Stop::AtLeast { threshold, margin } = stop {
                if slack >= threshold + margin {
                    return Ok(Nearest::Decided(true));
                }
            }
            // The support point of the points in the facet's normal.
            let mut best = (0u32, f64::NEG_INFINITY);
            for (i, p) in self.pts.iter().enumerate() {
                let h = dot(&face.n, p);
                if h > best.1 {
                    best = (i as u32, h);
                }
            }
            if best.1 - face.d <= self.tol {
                return Ok(Nearest::Exact(slack));
            }
            if let Stop::AtLeast { threshold, margin } = stop {
                upper = upper.min(best.1 - dot(&face.n, x));
                if upper < threshold - margin {
                    return Ok(Nearest::Decided(false));
                }
            }
            for nf in self.expand(f, best.0, false)? {
                let g = &self.faces[nf];
                self.heap
                    .push(Reverse((Ordered(g.d - dot(&g.n, x)), nf as u32)));
            }
        }
        Err(HullError::Flat(DIM - 1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Every live facet's neighbour across slot k is live, links back, and shares exactly the
    /// five vertices other than v[k]: the links the walks around the horizon made are the
    /// polytope's adjacency.
    fn assert_linked(poly: &Polytope) {
        for (id, f) in poly.faces.iter().enumerate().filter(|(_, f)| f.alive) {
            for k in 0..DIM {
                let g = &poly.faces[f.nb[k] as usize];
                assert!(g.alive, "facet {id} links a dead facet across slot {k}");
                assert!(
                    g.nb.contains(&(id as u32)),
                    "facet {id}'s neighbour does not link back"
                );
                let ridge = (0..DIM).filter(|&j| j != k).map(|j| f.v[j]);
                assert!(
                    ridge.clone().all(|x| g.v.contains(&x)),
                    "facet {id}: ridge not shared"
                );
                assert!(
                    !g.v.contains(&f.v[k]),
                    "facet {id}: neighbour shares the whole facet"
                );
            }
        }
    }

    #[test]
    fn the_whole_hull_and_the_nearest_search_keep_their_facets_linked() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for count in [7usize, 20, 60, 150] {
            let points: Vec<V6> = (0..count)
                .map(|_| std::array::from_fn(|_| rng.random_range(-1.0..1.0)))
                .collect();
            let mut poly = Polytope::default();
            poly.build(&points).unwrap();
            assert_linked(&poly);
            let live = poly.faces.iter().filter(|f| f.alive).count();
            assert!(live > DIM, "{count} points: {live} facets");
            poly.nearest(&points, &[0.0; DIM], Stop::Exact).unwrap();
            assert_linked(&poly);
        }
    }
}
