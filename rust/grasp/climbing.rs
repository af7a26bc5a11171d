//! A convex polyhedron whose support point is found by climbing its vertex graph.
//!
//! parry's `ConvexPolyhedron` scans every vertex for each support point, and GJK asks for one
//! at every iteration: with the object's 128-vertex outer bound that scan was about 40 % of the
//! time of a piece-to-bound distance. On a convex polytope a linear function has no local maximum
//! on the vertex graph that is not global, so walking from a good start vertex to the best of
//! its neighbours, while one is better, ends on the support point after a few vertices.
//!
//! Degenerate vertices (points inside a face or on an edge, which the hull keeps when they lie
//! within its tolerance of the plane) can make a plateau: a vertex whose neighbours are all
//! level with it, when the direction is normal to that face. The walk then searches the
//! plateau, within a rounding tolerance, for a vertex with a better neighbour, so it never
//! stops on a level face that is not the maximum.

use parry::math::Vector;
use parry::shape::SupportMap;
use parry::utils::point_cloud_support_point_id;
use rapier3d_f64::parry;

/// Dots within this fraction of the hull's radius (times the direction's length) are level:
/// a plateau, searched as one.
const LEVEL_TOLERANCE: f64 = 1e-12;

/// A convex polyhedron's vertices and their graph, for support points by climbing.
#[derive(Debug, Clone)]
pub struct ClimbingHull {
    points: Vec<Vector>,
    /// Neighbours of vertex `v`: `neighbours[first[v]..first[v + 1]]`.
    first: Vec<u32>,
    neighbours: Vec<u32>,
    /// The walk's start for a direction in each octant (by the signs of x, y, z): the support
    /// vertex of that octant's diagonal.
    starts: [u32; 8],
    /// Largest distance of a vertex from the origin.
    radius: f64,
}

impl ClimbingHull {
    /// The convex hull of `points` (parry's Quickhull, its triangles unmerged: merging nearly
    /// coplanar faces into polygons drops edges and vertices a climb needs) with its vertex
    /// graph. `None` when the points span no volume.
    pub fn new(points: &[Vector]) -> Option<Self> {
        let (vertices, triangles) = parry::transformation::try_convex_hull(points).ok()?;
        Self::from_triangles(&vertices, &triangles)
    }

    /// The vertex graph of a closed convex triangle mesh: its vertices on a triangle, each
    /// linked to those it shares a triangle with (the polytope's edges, and diagonals of flat
    /// faces, which do no harm: a local maximum of a graph holding every edge is a global
    /// one). `None` without triangles.
    pub fn from_triangles(vertices: &[Vector], triangles: &[[u32; 3]]) -> Option<Self> {
        if triangles.is_empty() {
            return None;
        }
        let mut on_face = vec![u32::MAX; vertices.len()];
        let mut points = Vec::new();
        for t in triangles {
            for &v in t {
                if on_face[v as usize] == u32::MAX {
                    on_face[v as usize] = points.len() as u32;
                    points.push(vertices[v as usize]);
                }
            }
        }
        let mut lists: Vec<Vec<u32>> = vec![Vec::new(); points.len()];
        for t in triangles {
            let ids = t.map(|v| on_face[v as usize]);
            for k in 0..3 {
                let (a, b) = (ids[k], ids[(k + 1) % 3]);
                if !lists[a as usize].contains(&b) {
                    lists[a as usize].push(b);
                    lists[b as usize].push(a);
                }
            }
        }
        let mut first = Vec::with_capacity(points.len() + 1);
        let mut neighbours = Vec::new();
        for list in &lists {
            first.push(neighbours.len() as u32);
            neighbours.extend_from_slice(list);
        }
        first.push(neighbours.len() as u32);
        let starts = std::array::from_fn(|octant| {
            let diagonal = octant_diagonal(octant);
            point_cloud_support_point_id(diagonal, &points) as u32
        });
        let radius = points.iter().map(|p| p.length()).fold(0.0, f64::max);
        Some(ClimbingHull {
            points,
            first,
            neighbours,
            starts,
            radius,
        })
    }

    fn neighbours_of(&self, v: usize) -> &[u32] {
        &self.neighbours[self.first[v] as usize..self.first[v + 1] as usize]
    }

    /// The index of a vertex of greatest `dir · p`.
    pub fn support_id(&self, dir: Vector) -> usize {
        let octant = usize::from(dir.x < 0.0)
            | usize::from(dir.y < 0.0) << 1
            | usize::from(dir.z < 0.0) << 2;
        self.climb(self.starts[octant] as usize, dir)
    }

    /// Walks from vertex `v` to a vertex of greatest `dir · p`.
    fn climb(&self, mut v: usize, dir: Vector) -> usize {
        let level = LEVEL_TOLERANCE * self.radius * dir.length();
        let mut here = self.points[v].dot(dir);
        loop {
            let (best, best_dot) = self.best_neighbour(v, dir);
            if best_dot > here + level {
                (v, here) = (best, best_dot);
                continue;
            }
            if best_dot < here - level {
                return v;
            }
            match self.plateau_exit(v, here, level, dir) {
                Some((u, d)) => (v, here) = (u, d),
                None => return v,
            }
        }
    }

    /// The neighbour of `v` of greatest dot (the first of equals) and its dot.
    fn best_neighbour(&self, v: usize, dir: Vector) -> (usize, f64) {
        let mut best = (v, f64::NEG_INFINITY);
        for &u in self.neighbours_of(v) {
            let d = self.points[u as usize].dot(dir);
            if d > best.1 {
                best = (u as usize, d);
            }
        }
        best
    }

    /// A vertex higher than `here + level` next to the plateau of `v` (the vertices reached
    /// from `v` through vertices within `level` of `here`), if there is one.
    fn plateau_exit(&self, v: usize, here: f64, level: f64, dir: Vector) -> Option<(usize, f64)> {
        let mut plateau = vec![v];
        let mut k = 0;
        while k < plateau.len() {
            let w = plateau[k];
            k += 1;
            for &u in self.neighbours_of(w) {
                let u = u as usize;
                let d = self.points[u].dot(dir);
                if d > here + level {
                    return Some((u, d));
                }
                if d >= here - level && !plateau.contains(&u) {
                    plateau.push(u);
                }
            }
        }
        None
    }
}

impl SupportMap for ClimbingHull {
    fn local_support_point(&self, dir: Vector) -> Vector {
        self.points[self.support_id(dir)]
    }
}

/// The diagonal (±1, ±1, ±1) of an octant numbered by the signs of x, y and z (bit set =
/// negative).
fn octant_diagonal(octant: usize) -> Vector {
    let sign = |bit: usize| if octant & bit != 0 { -1.0 } else { 1.0 };
    Vector::new(sign(1), sign(2), sign(4))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_direction(rng: &mut ChaCha8Rng) -> Vector {
        Vector::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        )
    }

    /// The directions a hand meets most: the axes and the diagonals, exactly, and random ones.
    fn directions(rng: &mut ChaCha8Rng) -> Vec<Vector> {
        let mut out = Vec::new();
        for x in [-1.0, 0.0, 1.0] {
            for y in [-1.0, 0.0, 1.0] {
                for z in [-1.0, 0.0, 1.0] {
                    if x != 0.0 || y != 0.0 || z != 0.0 {
                        out.push(Vector::new(x, y, z));
                    }
                }
            }
        }
        out.extend((0..2000).map(|_| random_direction(rng)));
        out
    }

    /// The climb's support point, from the octant's start and from every vertex, is as high
    /// as the best of all the points (a scan).
    fn assert_supports(points: &[Vector], climbing: &ClimbingHull, rng: &mut ChaCha8Rng) {
        let tolerance = 1e-11 * climbing.radius;
        for dir in directions(rng) {
            let best = points[point_cloud_support_point_id(dir, points)].dot(dir);
            let got = climbing.local_support_point(dir).dot(dir);
            assert!(
                got >= best - tolerance * dir.length(),
                "direction {dir:?}: climbed to {got}, best {best}"
            );
            for start in 0..climbing.points.len() {
                let got = climbing.points[climbing.climb(start, dir)].dot(dir);
                assert!(got >= best - tolerance * dir.length());
            }
        }
    }

    #[test]
    fn climbing_finds_the_support_point_of_round_hulls() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for count in [4, 20, 128, 400] {
            let points: Vec<Vector> = (0..count)
                .map(|_| random_direction(&mut rng).normalize() * 0.1 + Vector::new(0.3, -0.2, 0.1))
                .collect();
            let climbing = ClimbingHull::new(&points).unwrap();
            assert_supports(&points, &climbing, &mut rng);
        }
    }

    /// A box whose faces are 4 × 4 grids of triangle pairs (vertices and triangles): it has
    /// vertices on its edges and inside its faces, so directions along the axes meet level
    /// faces and edges.
    fn gridded_box(half: Vector) -> (Vec<Vector>, Vec<[u32; 3]>) {
        const N: i64 = 4;
        let mut ids = std::collections::BTreeMap::new();
        let mut vertices = Vec::new();
        let mut id_of = |c: [i64; 3]| -> u32 {
            *ids.entry(c).or_insert_with(|| {
                let v = Vector::new(c[0] as f64, c[1] as f64, c[2] as f64) * (2.0 / N as f64)
                    - Vector::ONE;
                vertices.push(v * half);
                (vertices.len() - 1) as u32
            })
        };
        let mut triangles = Vec::new();
        for axis in 0..3 {
            for side in [0, N] {
                let (u, w) = ((axis + 1) % 3, (axis + 2) % 3);
                for i in 0..N {
                    for j in 0..N {
                        let corner = |di: i64, dj: i64| {
                            let mut c = [0; 3];
                            c[axis] = side;
                            c[u] = i + di;
                            c[w] = j + dj;
                            c
                        };
                        let q = [corner(0, 0), corner(1, 0), corner(1, 1), corner(0, 1)]
                            .map(&mut id_of);
                        // Counter-clockwise seen from outside.
                        if side == N {
                            triangles.push([q[0], q[1], q[2]]);
                            triangles.push([q[0], q[2], q[3]]);
                        } else {
                            triangles.push([q[0], q[2], q[1]]);
                            triangles.push([q[0], q[3], q[2]]);
                        }
                    }
                }
            }
        }
        (vertices, triangles)
    }

    #[test]
    fn climbing_crosses_level_faces_and_edges_of_boxes() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for _ in 0..10 {
            let half = Vector::new(
                rng.random_range(0.01..0.2),
                rng.random_range(0.01..0.2),
                rng.random_range(0.01..0.2),
            );
            let (vertices, triangles) = gridded_box(half);
            let climbing = ClimbingHull::from_triangles(&vertices, &triangles).unwrap();
            assert_eq!(climbing.points.len(), 6 * 16 + 2);
            assert_supports(&vertices, &climbing, &mut rng);
        }
    }
}
