//! A lean 6-D hull engine on plain arrays: Quickhull with complete conflict lists for the whole
//! hull (and the volume), and the expanding-polytope search for ε alone (Zheng 2013, the EPA of
//! collision detection): grow a polytope inside the hull, always refining its facet nearest the
//! query point with the support point in that facet's normal, until that facet is a facet of the
//! hull. The inner polytope's nearest facet bounds ε from below and each support value bounds it
//! from above, so a threshold question usually stops long before the answer is exact.
//!
//! Facets are stored in one array with their neighbours; new facets are linked to each other
//! directly where their horizon ridges lie on the same seen facet, else through a table of the
//! horizon's 4-faces (`ridges.rs`); conflict lists share one pool, and all buffers live in a
//! per-thread workspace, so the loop does not allocate once the workspace has grown to the
//! problem size.

use std::cell::RefCell;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

use super::hull::{HullError, Ordered, DIM, PLANE_TOLERANCE, RANK_TOLERANCE};
use super::ridges::{face_keys, RidgeTable};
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
    /// Pairs the new facets of an expansion across their shared ridges.
    ridges: RidgeTable,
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
            let at = verts.map(|i| self.pts[i as usize]);
            let (n_v, n_o) = (&self.faces[v].n, &self.faces[other as usize].n);
            let (n, d) = plane_from_ridge(&at, slot, n_v, n_o, &self.interior, self.tol)
                .ok_or(broken.clone())?;
            let id = self.faces.len() as u32;
            let o = &mut self.faces[other as usize];
            let back =
                o.nb.iter()
                    .position(|&x| x == v as u32)
                    .ok_or(broken.clone())?;
            o.nb[back] = id;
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
    /// (the apex sits in each one's horizon slot, the one slot already linked). The horizon lists
    /// each seen facet's ridges together, so two horizon ridges of the same seen facet are found
    /// in its run; the rest (the ridges whose 4-face is shared with another seen facet) are
    /// paired by the table.
    fn link_new(&mut self, first: usize, broken: &HullError) -> Result<(), HullError> {
        self.ridges.reset(self.faces.len() - first);
        let mut start = 0;
        while start < self.horizon.len() {
            let v = self.horizon[start].0;
            let end = start
                + self.horizon[start..]
                    .iter()
                    .take_while(|&&(w, _, _)| w == v)
                    .count();
            let mut on_slot = [NONE; DIM];
            for h in start..end {
                on_slot[self.horizon[h].1 as usize] = (first + h) as u32;
            }
            for h in start..end {
                let (slot, nf) = (self.horizon[h].1 as usize, first + h);
                let mut keys = None;
                for s in (0..DIM).filter(|&s| s != slot) {
                    if on_slot[s] != NONE {
                        // The new facet on the seen facet's ridge `s`: its vertex `slot` is the
                        // one off the shared ridge, and it links back when its turn comes.
                        self.faces[nf].nb[s] = on_slot[s];
                        continue;
                    }
                    let keys = keys.get_or_insert_with(|| face_keys(&self.faces[nf].v, slot));
                    if let Some((pf, ps)) = self.ridges.pair(keys[s], nf as u32, s as u8) {
                        self.faces[nf].nb[s] = pf;
                        self.faces[pf as usize].nb[ps as usize] = nf as u32;
                    }
                }
            }
            start = end;
        }
        let linked = self.faces[first..]
            .iter()
            .all(|f| f.nb.iter().all(|&g| g != NONE));
        if linked {
            Ok(())
        } else {
            Err(broken.clone())
        }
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
