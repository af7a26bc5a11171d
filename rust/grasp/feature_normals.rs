//! The normals of an object mesh's edges and vertices: at a smooth one the mean of the faces
//! there (angle-weighted at a vertex: the pseudo-normals of Bærentzen and Aanæs, "Signed
//! distance computation using the angle weighted pseudonormal", 2005), at a sharp one the normal
//! of the face there whose plane the query point is least behind.
//!
//! A point projected onto an edge or a vertex lies on every face there, and which of them the
//! search reports rests on rounding. Taking that face's normal (before 2026-12-24) gave a moved
//! mesh other contact normals and so another ε for the same contacts: on the sample mug moved by
//! a turn and a shift, 276 of 477 grasps from the same start changed ε by over 1e-6, by up to
//! 0.32. Both rules here read the mesh and the point only. At a sharp feature (a box's edge) the
//! mean is no face's normal and not the push of whatever touches it; the face whose plane the
//! point is nearest to crossing is the one it touches (a pad on a box's side, its corner at the
//! box's edge, gets the side's normal), ties going to the lower face index.

use std::collections::{HashMap, HashSet};

use nalgebra::Vector3;
use rapier3d_f64::parry::shape::{TriMesh, TrianglePointLocation};

use crate::geometry::glam::from_vec;

/// The unit normals of a mesh's smooth vertices and edges (outward, as the faces wind; zero at
/// a sharp one), and the faces around each feature.
#[derive(Debug, Clone)]
pub(crate) struct FeatureNormals {
    vertex: Vec<Vector3<f64>>,
    /// Per triangle, its edges in parry's order of `TrianglePointLocation::OnEdge`: AB, BC, AC.
    edge: Vec<[Vector3<f64>; 3]>,
    /// Each face's unit normal (`None` when degenerate).
    faces: Vec<Option<Vector3<f64>>>,
    /// Per triangle, the faces across its edges (in `edge`'s order; `NO_FACE` at a border).
    across: Vec<[u32; 3]>,
    /// The faces around vertex v: `around[around_start[v]..around_start[v + 1]]`.
    around_start: Vec<u32>,
    around: Vec<u32>,
}

/// No face across a border edge.
const NO_FACE: u32 = u32::MAX;

/// Plane distances within this many metres count as equal when a sharp feature picks its face
/// (a point on the edge itself is as near to both), so rounding cannot decide between them.
const PLANE_TIE: f64 = 1e-12;

/// The vertex pairs of a triangle's edges in parry's `OnEdge` order.
const EDGES: [(usize, usize); 3] = [(0, 1), (1, 2), (0, 2)];

/// A feature is smooth when every face there is within 30° of the mean of its faces (cos 30°):
/// a tessellated curve's neighbours are a few degrees apart, a box's faces 45° from their edge's
/// mean.
const SMOOTH_COS: f64 = 0.866_025_403_784_438_6;

/// An edge by its vertex ids, smaller first.
fn edge_key(idx: &[u32; 3], (a, b): (usize, usize)) -> (u32, u32) {
    (idx[a].min(idx[b]), idx[a].max(idx[b]))
}

fn unit(v: Vector3<f64>) -> Vector3<f64> {
    v.try_normalize(0.0).unwrap_or_else(Vector3::zeros)
}

/// Each face's unit normal (`None` for a degenerate face, which adds to no feature).
fn face_normals(mesh: &TriMesh, vertices: &[Vector3<f64>]) -> Vec<Option<Vector3<f64>>> {
    mesh.indices()
        .iter()
        .map(|idx| {
            let p = idx.map(|i| vertices[i as usize]);
            (p[1] - p[0]).cross(&(p[2] - p[0])).try_normalize(0.0)
        })
        .collect()
}

/// The faces across each triangle's edges, and the faces around each vertex (CSR).
fn adjacency(mesh: &TriMesh, vertices: usize) -> (Vec<[u32; 3]>, Vec<u32>, Vec<u32>) {
    let mut by_edge: HashMap<(u32, u32), Vec<u32>> = HashMap::new();
    let mut count = vec![0u32; vertices + 1];
    for (t, idx) in mesh.indices().iter().enumerate() {
        for pair in EDGES {
            by_edge
                .entry(edge_key(idx, pair))
                .or_default()
                .push(t as u32);
        }
        for &i in idx {
            count[i as usize + 1] += 1;
        }
    }
    let across = mesh
        .indices()
        .iter()
        .enumerate()
        .map(|(t, idx)| {
            EDGES.map(|pair| {
                let shared = &by_edge[&edge_key(idx, pair)];
                // A non-manifold edge (three faces or more) names the first other one.
                shared
                    .iter()
                    .copied()
                    .find(|&f| f != t as u32)
                    .unwrap_or(NO_FACE)
            })
        })
        .collect();
    for v in 0..vertices {
        count[v + 1] += count[v];
    }
    let around_start = count.clone();
    let mut around = vec![0u32; *count.last().unwrap_or(&0) as usize];
    let mut next = count;
    for (t, idx) in mesh.indices().iter().enumerate() {
        for &i in idx {
            around[next[i as usize] as usize] = t as u32;
            next[i as usize] += 1;
        }
    }
    (across, around_start, around)
}

impl FeatureNormals {
    /// The feature normals of `mesh`.
    pub(crate) fn of(mesh: &TriMesh) -> Self {
        let vertices: Vec<Vector3<f64>> = mesh.vertices().iter().map(|&v| from_vec(v)).collect();
        let faces = face_normals(mesh, &vertices);
        let mut vertex = vec![Vector3::zeros(); vertices.len()];
        let mut edge_sums: HashMap<(u32, u32), Vector3<f64>> = HashMap::new();
        for (idx, n) in mesh.indices().iter().zip(&faces) {
            let Some(n) = n else { continue };
            let p = idx.map(|i| vertices[i as usize]);
            for k in 0..3 {
                let (u, w) = (p[(k + 1) % 3] - p[k], p[(k + 2) % 3] - p[k]);
                vertex[idx[k] as usize] += n * u.angle(&w);
            }
            for pair in EDGES {
                *edge_sums.entry(edge_key(idx, pair)).or_default() += n;
            }
        }
        let (across, around_start, around) = adjacency(mesh, vertices.len());
        let mut normals = FeatureNormals {
            faces: faces.clone(),
            across,
            around_start,
            around,
            vertex: vertex.into_iter().map(unit).collect(),
            edge: mesh
                .indices()
                .iter()
                .map(|idx| {
                    EDGES.map(|pair| {
                        unit(
                            edge_sums
                                .get(&edge_key(idx, pair))
                                .copied()
                                .unwrap_or_default(),
                        )
                    })
                })
                .collect(),
        };
        normals.drop_sharp(mesh, &faces);
        normals
    }

    /// Zeroes the normal of every feature with a face more than 30° from it.
    fn drop_sharp(&mut self, mesh: &TriMesh, faces: &[Option<Vector3<f64>>]) {
        let mut sharp_vertex = vec![false; self.vertex.len()];
        let mut sharp_edges = HashSet::new();
        for (t, (idx, n)) in mesh.indices().iter().zip(faces).enumerate() {
            let Some(n) = n else { continue };
            for &i in idx {
                sharp_vertex[i as usize] |= n.dot(&self.vertex[i as usize]) < SMOOTH_COS;
            }
            for (k, pair) in EDGES.into_iter().enumerate() {
                if n.dot(&self.edge[t][k]) < SMOOTH_COS {
                    sharp_edges.insert(edge_key(idx, pair));
                }
            }
        }
        for (v, sharp) in self.vertex.iter_mut().zip(sharp_vertex) {
            if sharp {
                *v = Vector3::zeros();
            }
        }
        for (idx, normals) in mesh.indices().iter().zip(self.edge.iter_mut()) {
            for (k, pair) in EDGES.into_iter().enumerate() {
                if sharp_edges.contains(&edge_key(idx, pair)) {
                    normals[k] = Vector3::zeros();
                }
            }
        }
    }

    /// The normal at the edge or vertex of triangle `tri` at `location`, for the point `x`
    /// projected there; `None` on the face itself (its own normal is the feature's).
    pub(crate) fn at(
        &self,
        mesh: &TriMesh,
        tri: u32,
        location: &TrianglePointLocation,
        x: &Vector3<f64>,
    ) -> Option<Vector3<f64>> {
        let (smooth, faces): (Vector3<f64>, Vec<u32>) = match *location {
            TrianglePointLocation::OnVertex(k) => {
                let id = mesh.indices().get(tri as usize)?[k as usize] as usize;
                let (a, b) = (self.around_start[id], self.around_start[id + 1]);
                (
                    self.vertex[id],
                    self.around[a as usize..b as usize].to_vec(),
                )
            }
            TrianglePointLocation::OnEdge(k, _) => {
                let other = self.across.get(tri as usize)?[k as usize];
                let faces = [tri, other].into_iter().filter(|&f| f != NO_FACE);
                (self.edge[tri as usize][k as usize], faces.collect())
            }
            TrianglePointLocation::OnFace(..) | TrianglePointLocation::OnSolid => return None,
        };
        if smooth != Vector3::zeros() {
            return Some(smooth);
        }
        self.least_behind(mesh, &faces, x)
    }

    /// The normal of the face among `faces` whose plane `x` is least behind (ties within
    /// [`PLANE_TIE`] to the lower index).
    fn least_behind(
        &self,
        mesh: &TriMesh,
        faces: &[u32],
        x: &Vector3<f64>,
    ) -> Option<Vector3<f64>> {
        let mut best: Option<(f64, u32, Vector3<f64>)> = None;
        for &f in faces {
            let Some(n) = self.faces[f as usize] else {
                continue;
            };
            let corner = from_vec(mesh.vertices()[mesh.indices()[f as usize][0] as usize]);
            let d = n.dot(&(x - corner));
            let better = match best {
                None => true,
                Some((bd, bf, _)) => d > bd + PLANE_TIE || (d >= bd - PLANE_TIE && f < bf),
            };
            if better {
                best = Some((d, f, n));
            }
        }
        best.map(|(_, _, n)| n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::glam::to_vec;
    use nalgebra::Point3;
    use rapier3d_f64::parry::query::PointQueryWithLocation;
    use rapier3d_f64::parry::shape::TriMeshFlags;

    /// A closed cylinder of radius 1 and height 2 about z, `sides` around: its side edges and
    /// vertices are smooth (the faces 360°/`sides` apart), its rims sharp.
    fn cylinder(sides: u32) -> TriMesh {
        let mut v = Vec::new();
        for z in [-1.0, 1.0] {
            for k in 0..sides {
                let a = 2.0 * std::f64::consts::PI * k as f64 / sides as f64;
                v.push(to_vec(&Point3::new(a.cos(), a.sin(), z)));
            }
        }
        v.push(to_vec(&Point3::new(0.0, 0.0, -1.0)));
        v.push(to_vec(&Point3::new(0.0, 0.0, 1.0)));
        let (bottom, top) = (2 * sides, 2 * sides + 1);
        let mut faces = Vec::new();
        for k in 0..sides {
            let (a, b) = (k, (k + 1) % sides);
            faces.push([a, b, b + sides]);
            faces.push([a, b + sides, a + sides]);
            faces.push([bottom, b, a]);
            faces.push([top, a + sides, b + sides]);
        }
        TriMesh::with_flags(v, faces, TriMeshFlags::ORIENTED).unwrap()
    }

    #[test]
    fn a_smooth_side_has_radial_normals_and_a_sharp_rim_none() {
        let sides = 24;
        let mesh = cylinder(sides);
        let normals = FeatureNormals::of(&mesh);
        let vertices: Vec<Vector3<f64>> = mesh.vertices().iter().map(|&v| from_vec(v)).collect();
        for (t, idx) in mesh.indices().iter().enumerate() {
            for (k, pair) in EDGES.into_iter().enumerate() {
                let (p, q) = (
                    vertices[idx[pair.0] as usize],
                    vertices[idx[pair.1] as usize],
                );
                let n = normals.edge[t][k];
                if p.z != q.z && (p - q).xy().norm() < 1e-12 {
                    // A vertical side edge: between two side faces, radial.
                    let radial = Vector3::new(p.x, p.y, 0.0).normalize();
                    assert!((n - radial).norm() < 1e-12, "edge {t}/{k}: {n:?}");
                } else if p.z == q.z && p.xy().norm() > 0.5 && q.xy().norm() > 0.5 {
                    // A rim edge: a side face and a cap meet at 90°.
                    assert_eq!(n, Vector3::zeros(), "rim edge {t}/{k}");
                }
            }
        }
        // Every rim vertex touches a cap: sharp; the cap centres are smooth (flat).
        assert!(normals.vertex[..2 * sides as usize]
            .iter()
            .all(|n| *n == Vector3::zeros()));
        assert!((normals.vertex[2 * sides as usize] + Vector3::z()).norm() < 1e-12);
    }

    #[test]
    fn the_normal_found_at_a_smooth_edge_is_the_same_from_every_face() {
        let sides = 24;
        let mesh = cylinder(sides);
        let normals = FeatureNormals::of(&mesh);
        // Just outside the middle of a vertical side edge, at angle 0 (vertices 0 and 24).
        let x = Point3::new(1.0 + 1e-3, 0.0, 0.3);
        let (_, (tri, location)) = mesh.project_local_point_and_get_location(to_vec(&x), false);
        assert!(
            matches!(location, TrianglePointLocation::OnEdge(..)),
            "{location:?}"
        );
        let n = normals
            .at(&mesh, tri, &location, &x.coords)
            .expect("a smooth edge");
        assert!((n - Vector3::x()).norm() < 1e-12, "{n:?}");
        // Both faces at that edge give it.
        let at_edge: Vec<_> = mesh
            .indices()
            .iter()
            .enumerate()
            .filter(|(_, idx)| idx.contains(&0) && idx.contains(&sides))
            .map(|(t, idx)| {
                let k = EDGES
                    .iter()
                    .position(|&pair| edge_key(idx, pair) == (0, sides))
                    .unwrap();
                normals.edge[t][k]
            })
            .collect();
        assert_eq!(at_edge.len(), 2);
        assert!(at_edge.iter().all(|m| (m - Vector3::x()).norm() < 1e-12));
        // On a face: its own normal, not the feature's.
        let inside_face = Point3::new(1.1 * (0.1f64).cos(), 1.1 * (0.1f64).sin(), 0.3);
        let (_, (tri, location)) =
            mesh.project_local_point_and_get_location(to_vec(&inside_face), false);
        let n = normals.at(&mesh, tri, &location, &inside_face.coords);
        assert_eq!(n, None, "{location:?}");
    }

    #[test]
    fn at_a_sharp_rim_the_face_least_behind_gives_the_normal() {
        let mesh = cylinder(24);
        let normals = FeatureNormals::of(&mesh);
        // Just outside the top rim at angle 0: farther out than up, then farther up than out.
        for (x, side) in [
            (Point3::new(1.0 + 2e-3, 0.0, 1.0 + 1e-3), true),
            (Point3::new(1.0 + 1e-3, 0.0, 1.0 + 2e-3), false),
        ] {
            let (_, (tri, location)) = mesh.project_local_point_and_get_location(to_vec(&x), false);
            assert!(!location.is_on_face(), "{location:?}");
            let n = normals.at(&mesh, tri, &location, &x.coords).expect("a rim");
            if side {
                assert!(n.z.abs() < 1e-12 && n.x > 0.99, "{n:?}");
            } else {
                assert!((n - Vector3::z()).norm() < 1e-12, "{n:?}");
            }
            // The same from any face at that rim vertex: the choice reads the point only.
            let vertex = 24;
            for (t, idx) in mesh.indices().iter().enumerate() {
                if let Some(k) = idx.iter().position(|&i| i == vertex) {
                    let at = TrianglePointLocation::OnVertex(k as u32);
                    assert_eq!(normals.at(&mesh, t as u32, &at, &x.coords), Some(n));
                }
            }
        }
    }
}
