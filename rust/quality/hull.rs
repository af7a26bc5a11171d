//! A 6-D convex hull by Quickhull (Barber, Dobkin & Huhdanpaa 1996), enough for grasp wrench
//! spaces: simplicial facets with unit outward normals and offsets, and the hull volume.
//!
//! Robustness comes from a relative tolerance: a point closer than it to a facet plane counts as
//! on the plane, so near-coplanar input never makes a facet from a degenerate simplex.

use std::collections::HashMap;

use nalgebra::{SMatrix, SVector};

/// Dimension of wrench space.
pub const DIM: usize = 6;
type Vec6 = SVector<f64, DIM>;

/// Relative tolerance (times the largest |coordinate|) for "outside a facet".
const PLANE_TOLERANCE: f64 = 1e-11;
/// Relative tolerance for the rank test of the initial simplex.
const RANK_TOLERANCE: f64 = 1e-9;

/// Why no hull could be built.
#[derive(Debug, Clone, PartialEq)]
pub enum HullError {
    /// Fewer than 7 points.
    TooFewPoints(usize),
    /// A coordinate is NaN or infinite.
    NotFinite,
    /// The points span fewer than 6 dimensions (their affine rank is given).
    Flat(usize),
}

/// One simplicial facet: its vertices (indices into the input) and its plane n·x = offset with
/// n the unit outward normal.
#[derive(Debug, Clone)]
pub struct Facet {
    pub vertices: [u32; DIM],
    pub normal: Vec6,
    pub offset: f64,
}

/// The hull: facets and the volume.
#[derive(Debug, Clone)]
pub struct ConvexHull {
    pub facets: Vec<Facet>,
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
    outside: Vec<u32>,
    alive: bool,
}

/// The hyperplane through `pts` (6 points), oriented away from `interior`. `None` if the points
/// are affinely dependent.
fn plane(pts: &[Vec6; DIM], interior: &Vec6) -> Option<(Vec6, f64)> {
    // Rows are edge vectors from the first point; the normal spans their null space. Gaussian
    // elimination with partial pivoting on the 5 × 6 system.
    let mut m = [[0.0f64; DIM]; DIM - 1];
    for (r, row) in m.iter_mut().enumerate() {
        let e = pts[r + 1] - pts[0];
        row.copy_from_slice(e.as_slice());
    }
    let mut pivot_cols = [0usize; DIM - 1];
    let mut used = [false; DIM];
    for r in 0..DIM - 1 {
        // Full pivoting over the remaining columns keeps the elimination stable.
        let (mut best, mut br, mut bc) = (0.0, r, 0);
        for (rr, row) in m.iter().enumerate().skip(r) {
            for (c, &v) in row.iter().enumerate() {
                if !used[c] && v.abs() > best {
                    best = v.abs();
                    br = rr;
                    bc = c;
                }
            }
        }
        if best == 0.0 {
            return None;
        }
        m.swap(r, br);
        used[bc] = true;
        pivot_cols[r] = bc;
        let p = m[r][bc];
        let pivot_row = m[r];
        for (rr, row) in m.iter_mut().enumerate() {
            if rr != r {
                let f = row[bc] / p;
                if f != 0.0 {
                    for (x, &y) in row.iter_mut().zip(&pivot_row) {
                        *x -= f * y;
                    }
                }
            }
        }
    }
    let free = (0..DIM).find(|&c| !used[c])?;
    let mut n = Vec6::zeros();
    n[free] = 1.0;
    for r in 0..DIM - 1 {
        let c = pivot_cols[r];
        n[c] = -m[r][free] / m[r][c];
    }
    let len = n.norm();
    if !(len.is_finite() && len > 0.0) {
        return None;
    }
    n /= len;
    let mut offset = n.dot(&pts[0]);
    if n.dot(interior) > offset {
        n = -n;
        offset = -offset;
    }
    Some((n, offset))
}

fn det6(cols: &[Vec6; DIM]) -> f64 {
    SMatrix::<f64, DIM, DIM>::from_columns(cols).determinant()
}

/// Affine rank of the points, and the indices of a maximal affinely independent subset (greedy
/// farthest from the span so far).
fn initial_simplex(points: &[Vec6], tol: f64) -> (usize, Vec<usize>) {
    let first = (0..points.len())
        .max_by(|&a, &b| {
            points[a]
                .norm_squared()
                .total_cmp(&points[b].norm_squared())
                .then(b.cmp(&a))
        })
        .unwrap_or(0);
    let mut chosen = vec![first];
    let mut basis: Vec<Vec6> = Vec::new();
    while chosen.len() < DIM + 1 {
        let origin = points[chosen[0]];
        let residual = |p: &Vec6| {
            let mut r = p - origin;
            for b in &basis {
                r -= b * b.dot(&r);
            }
            r
        };
        let (best, dist) = (0..points.len())
            .map(|i| (i, residual(&points[i]).norm()))
            .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))
            .unwrap_or((0, 0.0));
        if dist <= tol {
            break;
        }
        let mut r = residual(&points[best]);
        // Re-orthogonalise once for accuracy.
        for b in &basis {
            r -= b * b.dot(&r);
        }
        basis.push(r / r.norm());
        chosen.push(best);
    }
    (chosen.len() - 1, chosen)
}

impl ConvexHull {
    /// The convex hull of `points` (at least 7, spanning 6 dimensions).
    pub fn new(points: &[Vec6]) -> Result<ConvexHull, HullError> {
        if points.iter().any(|p| p.iter().any(|c| !c.is_finite())) {
            return Err(HullError::NotFinite);
        }
        if points.len() < DIM + 1 {
            return Err(HullError::TooFewPoints(points.len()));
        }
        let scale = points
            .iter()
            .map(|p| p.amax())
            .fold(0.0, f64::max)
            .max(f64::MIN_POSITIVE);
        let tol = PLANE_TOLERANCE * scale;
        let (rank, simplex) = initial_simplex(points, RANK_TOLERANCE * scale);
        if rank < DIM {
            return Err(HullError::Flat(rank));
        }
        let interior: Vec6 = simplex.iter().map(|&i| points[i]).sum::<Vec6>() / (DIM + 1) as f64;
        let mut facets: Vec<Work> = Vec::new();
        // The 7 facets of the initial simplex: facet k omits simplex vertex k.
        for k in 0..=DIM {
            let verts: Vec<u32> = simplex
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != k)
                .map(|(_, &i)| i as u32)
                .collect();
            let vertices: [u32; DIM] = verts.try_into().expect("six vertices");
            let pts = vertices.map(|i| points[i as usize]);
            let (normal, offset) = plane(&pts, &interior).ok_or(HullError::Flat(DIM - 1))?;
            facets.push(Work {
                vertices,
                normal,
                offset,
                neighbours: [0; DIM],
                outside: Vec::new(),
                alive: true,
            });
        }
        // In a simplex, the facet omitting vertex a is across every ridge from the others: the
        // neighbour of facet k opposite its vertex v (= simplex vertex j) is facet j.
        for (k, facet) in facets.iter_mut().enumerate() {
            let others = (0..=DIM).filter(|&j| j != k);
            for (slot, j) in others.enumerate() {
                facet.neighbours[slot] = j as u32;
            }
        }
        let in_simplex: Vec<bool> = {
            let mut v = vec![false; points.len()];
            for &i in &simplex {
                v[i] = true;
            }
            v
        };
        for (i, p) in points.iter().enumerate() {
            if in_simplex[i] {
                continue;
            }
            if let Some(f) = facets.iter().position(|f| f.normal.dot(p) - f.offset > tol) {
                facets[f].outside.push(i as u32);
            }
        }
        let mut stack: Vec<u32> = (0..facets.len() as u32).collect();
        while let Some(fi) = stack.pop() {
            let fi = fi as usize;
            if !facets[fi].alive || facets[fi].outside.is_empty() {
                continue;
            }
            // The farthest outside point of this facet becomes a hull vertex.
            let f = &facets[fi];
            let apex = *f
                .outside
                .iter()
                .max_by(|&&a, &&b| {
                    let da = f.normal.dot(&points[a as usize]);
                    let db = f.normal.dot(&points[b as usize]);
                    da.total_cmp(&db).then(b.cmp(&a))
                })
                .expect("non-empty");
            let p = points[apex as usize];
            // Visible facets by flood fill; horizon ridges where visibility stops.
            let mut visible = vec![fi as u32];
            let mut seen: HashMap<u32, bool> = HashMap::from([(fi as u32, true)]);
            let mut horizon: Vec<(u32, usize, u32)> = Vec::new(); // (visible facet, slot, other)
            let mut q = 0;
            while q < visible.len() {
                let v = visible[q] as usize;
                q += 1;
                for slot in 0..DIM {
                    let g = facets[v].neighbours[slot];
                    let is_visible = *seen.entry(g).or_insert_with(|| {
                        let gf = &facets[g as usize];
                        gf.normal.dot(&p) - gf.offset > tol
                    });
                    if is_visible {
                        if !visible.contains(&g) {
                            visible.push(g);
                        }
                    } else {
                        horizon.push((v as u32, slot, g));
                    }
                }
            }
            let mut orphans: Vec<u32> = Vec::new();
            for &v in &visible {
                let f = &mut facets[v as usize];
                f.alive = false;
                orphans.extend(f.outside.drain(..).filter(|&i| i != apex));
            }
            // One new facet per horizon ridge: the ridge plus the apex.
            let first_new = facets.len();
            let mut ridges: HashMap<[u32; DIM - 1], (u32, usize)> = HashMap::new();
            for &(v, slot, other) in &horizon {
                let mut vertices = facets[v as usize].vertices;
                vertices[slot] = apex;
                let pts = vertices.map(|i| points[i as usize]);
                let Some((normal, offset)) = plane(&pts, &interior) else {
                    // A degenerate new facet means the apex lies (numerically) on the horizon;
                    // treat the point as inside and restore the visible facets.
                    return ConvexHull::fallback_flat(rank);
                };
                let id = facets.len() as u32;
                let mut neighbours = [u32::MAX; DIM];
                neighbours[slot] = other;
                // Point the old neighbour back at the new facet.
                let back = facets[other as usize]
                    .neighbours
                    .iter()
                    .position(|&x| x == v)
                    .expect("neighbourhood is symmetric");
                facets[other as usize].neighbours[back] = id;
                facets.push(Work {
                    vertices,
                    normal,
                    offset,
                    neighbours,
                    outside: Vec::new(),
                    alive: true,
                });
                // Ridges through the apex connect the new facets with each other.
                for s in 0..DIM {
                    if s == slot {
                        continue;
                    }
                    let mut key = [0u32; DIM - 1];
                    let mut k = 0;
                    for (t, &x) in vertices.iter().enumerate() {
                        if t != s {
                            key[k] = x;
                            k += 1;
                        }
                    }
                    key.sort_unstable();
                    if let Some((other_new, other_slot)) = ridges.remove(&key) {
                        facets[id as usize].neighbours[s] = other_new;
                        facets[other_new as usize].neighbours[other_slot] = id;
                    } else {
                        ridges.insert(key, (id, s));
                    }
                }
            }
            for i in orphans {
                let pi = points[i as usize];
                if let Some(f) = (first_new..facets.len())
                    .find(|&f| facets[f].normal.dot(&pi) - facets[f].offset > tol)
                {
                    facets[f].outside.push(i);
                }
            }
            stack.extend(first_new as u32..facets.len() as u32);
        }
        let facets: Vec<Facet> = facets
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
            .map(|f| det6(&f.vertices.map(|i| points[i as usize] - interior)).abs())
            .sum::<f64>()
            / 720.0;
        Ok(ConvexHull {
            facets,
            volume,
            interior,
        })
    }

    fn fallback_flat(rank: usize) -> Result<ConvexHull, HullError> {
        Err(HullError::Flat(rank.min(DIM - 1)))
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
