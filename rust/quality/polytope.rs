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

pub(crate) type V6 = [f64; DIM];
const NONE: u32 = u32::MAX;

#[inline(always)]
pub(crate) fn dot(a: &V6, b: &V6) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]
}

#[inline(always)]
fn sub(a: &V6, b: &V6) -> V6 {
    std::array::from_fn(|k| a[k] - b[k])
}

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

/// Unit normal `n` oriented away from `interior`, with the offset of the plane through `on`.
fn orient(mut n: V6, on: &V6, interior: &V6) -> Option<(V6, f64)> {
    let len = dot(&n, &n).sqrt();
    if !(len.is_finite() && len > 0.0) {
        return None;
    }
    n.iter_mut().for_each(|x| *x /= len);
    let mut offset = dot(&n, on);
    if dot(&n, interior) > offset {
        n.iter_mut().for_each(|x| *x = -*x);
        offset = -offset;
    }
    Some((n, offset))
}

/// The hyperplane through 6 points by elimination with full pivoting on the 5 × 6 edge system,
/// oriented away from `interior`; `None` if the points are affinely dependent.
fn plane(pts: &[V6; DIM], interior: &V6) -> Option<(V6, f64)> {
    let mut m: [V6; DIM - 1] = std::array::from_fn(|r| sub(&pts[r + 1], &pts[0]));
    let mut pivot_cols = [0usize; DIM - 1];
    let mut used = [false; DIM];
    for r in 0..DIM - 1 {
        let (mut best, mut br, mut bc) = (0.0, r, 0);
        for (rr, row) in m.iter().enumerate().skip(r) {
            for (c, &v) in row.iter().enumerate() {
                if !used[c] && v.abs() > best {
                    (best, br, bc) = (v.abs(), rr, c);
                }
            }
        }
        if best == 0.0 {
            return None;
        }
        m.swap(r, br);
        used[bc] = true;
        pivot_cols[r] = bc;
        let pivot_row = m[r];
        for (rr, row) in m.iter_mut().enumerate() {
            if rr != r {
                let f = row[bc] / pivot_row[bc];
                row.iter_mut()
                    .zip(&pivot_row)
                    .for_each(|(x, &y)| *x -= f * y);
            }
        }
    }
    let free = (0..DIM).find(|&c| !used[c])?;
    let mut n = [0.0; DIM];
    n[free] = 1.0;
    for (r, &c) in pivot_cols.iter().enumerate() {
        n[c] = -m[r][free] / m[r][c];
    }
    orient(n, &pts[0], interior)
}

/// The plane of a new facet (a horizon ridge plus the apex at `apex_slot`): the ridge's
/// orthogonal complement is spanned by the normals of the two facets that met there, so the new
/// normal is their combination orthogonal to (apex − ridge point). Falls back to [`plane`] when
/// that is ill-conditioned or misses a vertex by more than `tol`.
fn plane_from_ridge(
    pts: &[V6; DIM],
    apex_slot: usize,
    n_visible: &V6,
    n_hidden: &V6,
    interior: &V6,
    tol: f64,
) -> Option<(V6, f64)> {
    let r0 = pts[(apex_slot + 1) % DIM];
    let e = sub(&pts[apex_slot], &r0);
    let (a, b) = (dot(n_hidden, &e), dot(n_visible, &e));
    let n: V6 = std::array::from_fn(|k| n_visible[k] * a - n_hidden[k] * b);
    if dot(&n, &n) > 1e-12 * dot(&e, &e) {
        if let Some((n, offset)) = orient(n, &r0, interior) {
            if pts.iter().all(|x| (dot(&n, x) - offset).abs() <= tol) {
                return Some((n, offset));
            }
        }
    }
    plane(pts, interior)
}

/// Determinant of the 6 × 6 matrix with these rows (elimination with partial pivoting).
fn det6(rows: &[V6; DIM]) -> f64 {
    let mut m = *rows;
    let mut det = 1.0;
    for k in 0..DIM {
        let mut p = k;
        for r in k + 1..DIM {
            if m[r][k].abs() > m[p][k].abs() {
                p = r;
            }
        }
        if m[p][k] == 0.0 {
            return 0.0;
        }
        if p != k {
            m.swap(p, k);
            det = -det;
        }
        let pivot = m[k];
        det *= pivot[k];
        for row in m.iter_mut().skip(k + 1) {
            let f = row[k] / pivot[k];
            for c in k + 1..DIM {
                row[c] -= f * pivot[c];
            }
        }
    }
    det
}

/// Affine rank of the points and a maximal affinely independent subset (greedy: farthest from
/// the span so far, starting from the point farthest from the origin).
pub(crate) fn initial_simplex(points: &[V6], tol: f64) -> (usize, [usize; DIM + 1]) {
    let mut chosen = [0usize; DIM + 1];
    let mut best = (0, f64::NEG_INFINITY);
    for (i, p) in points.iter().enumerate() {
        if dot(p, p) > best.1 {
            best = (i, dot(p, p));
        }
    }
    chosen[0] = best.0;
    let origin = points[chosen[0]];
    let mut basis = [[0.0; DIM]; DIM];
    let residual = |p: &V6, basis: &[V6]| {
        let mut r = sub(p, &origin);
        for b in basis {
            let t = dot(b, &r);
            r.iter_mut().zip(b).for_each(|(x, &y)| *x -= y * t);
        }
        r
    };
    let mut count = 1;
    while count <= DIM {
        let mut best = (0, 0.0);
        for (i, p) in points.iter().enumerate() {
            let r = residual(p, &basis[..count - 1]);
            if dot(&r, &r) > best.1 {
                best = (i, dot(&r, &r));
            }
        }
        if best.1.sqrt() <= tol {
            break;
        }
        // Re-orthogonalised once for accuracy.
        let mut r = residual(&points[best.0], &basis[..count - 1]);
        for b in &basis[..count - 1] {
            let t = dot(b, &r);
            r.iter_mut().zip(b).for_each(|(x, &y)| *x -= y * t);
        }
        let len = dot(&r, &r).sqrt();
        basis[count - 1] = r.map(|x| x / len);
        chosen[count] = best.0;
        count += 1;
    }
    (count - 1, chosen)
}

/// The largest coordinate magnitude of `points` (the scale of the tolerances), once they are
/// known to be finite and between DIM + 1 and the hull's maximum in number.
fn checked_scale(points: &[V6]) -> Result<f64, HullError> {
    if points.iter().any(|p| p.iter().any(|c| !c.is_finite())) {
        return Err(HullError::NotFinite);
    }
    if points.len() <= DIM {
        return Err(HullError::TooFewPoints(points.len()));
    }
    if points.len() > super::hull::MAX_POINTS {
        return Err(HullError::TooManyPoints(points.len()));
    }
    Ok(points
        .iter()
        .flatten()
        .fold(0.0f64, |m, c| m.max(c.abs()))
        .max(f64::MIN_POSITIVE))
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
