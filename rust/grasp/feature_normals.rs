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

use std::collections::HashMap;

use nalgebra::Vector3;
use rapier3d_f64::parry::shape::{TriMesh, TrianglePointLocation};

use crate::geometry::glam::from_vec;

/// The vertex pairs of a triangle's edges in parry's `OnEdge` order.
const EDGES: [(usize, usize); 3] = [(0, 1), (1, 2), (0, 2)];

/// A feature is smooth when every face there is within 30° of the mean of its faces (cos 30°):
/// a tessellated curve's neighbours are a few degrees apart, a box's faces 45° from their edge's
/// mean.
const SMOOTH_COS: f64 = 0.866_025_403_784_438_6;

/// Plane distances within this many metres count as equal when a sharp feature picks its face
/// (a point on the edge itself is as near to both), so rounding cannot decide between them.
const PLANE_TIE: f64 = 1e-12;

/// A face whose edge vectors' cross product is below this fraction of their lengths' product
/// (a sliver, its angle under about 2e-10 rad) has no normal and adds to no feature.
const SLIVER: f64 = 1e-12;

/// Lists of face ids, one per feature (compressed rows).
#[derive(Debug, Clone, Default)]
struct FaceLists {
    start: Vec<u32>,
    faces: Vec<u32>,
}

impl FaceLists {
    /// The lists of `count` features from (feature, face) pairs, each list in face order.
    fn of(count: usize, pairs: &[(u32, u32)]) -> Self {
        let mut start = vec![0u32; count + 1];
        for &(feature, _) in pairs {
            start[feature as usize + 1] += 1;
        }
        for i in 0..count {
            start[i + 1] += start[i];
        }
        let mut next = start.clone();
        let mut faces = vec![0u32; pairs.len()];
        for &(feature, face) in pairs {
            faces[next[feature as usize] as usize] = face;
            next[feature as usize] += 1;
        }
        FaceLists { start, faces }
    }

    fn of_feature(&self, feature: usize) -> &[u32] {
        &self.faces[self.start[feature] as usize..self.start[feature + 1] as usize]
    }
}

/// The normals of a mesh's vertices and edges (outward, as the faces wind), and the faces at
/// each.
#[derive(Debug, Clone)]
pub(crate) struct FeatureNormals {
    /// Each face's unit normal (`None` for a sliver).
    faces: Vec<Option<Vector3<f64>>>,
    /// Per vertex, the mean normal when it is smooth.
    vertex: Vec<Option<Vector3<f64>>>,
    /// Per edge, the mean normal when it is smooth.
    edge: Vec<Option<Vector3<f64>>>,
    /// Per triangle, its edges' ids in parry's `OnEdge` order: AB, BC, AC.
    edge_ids: Vec<[u32; 3]>,
    around_vertex: FaceLists,
    along_edge: FaceLists,
}

/// Each face's unit normal, `None` for a sliver.
fn face_normals(mesh: &TriMesh, vertices: &[Vector3<f64>]) -> Vec<Option<Vector3<f64>>> {
    mesh.indices()
        .iter()
        .map(|idx| {
            let p = idx.map(|i| vertices[i as usize]);
            let (u, w) = (p[1] - p[0], p[2] - p[0]);
            let n = u.cross(&w);
            (n.norm() > SLIVER * u.norm() * w.norm()).then(|| n.normalize())
        })
        .collect()
}

/// The mean of the face normals `faces` (weighted), if every one is within 30° of it.
fn smooth_mean(
    normals: &[Option<Vector3<f64>>],
    faces: &[u32],
    weight: impl Fn(u32) -> f64,
) -> Option<Vector3<f64>> {
    let sum: Vector3<f64> = faces
        .iter()
        .filter_map(|&f| normals[f as usize].map(|n| n * weight(f)))
        .sum();
    let mean = sum.try_normalize(0.0)?;
    faces
        .iter()
        .filter_map(|&f| normals[f as usize])
        .all(|n| n.dot(&mean) >= SMOOTH_COS)
        .then_some(mean)
}

impl FeatureNormals {
    /// The feature normals of `mesh`.
    pub(crate) fn of(mesh: &TriMesh) -> Self {
        let vertices: Vec<Vector3<f64>> = mesh.vertices().iter().map(|&v| from_vec(v)).collect();
        let faces = face_normals(mesh, &vertices);
        let mut ids: HashMap<(u32, u32), u32> = HashMap::new();
        let mut edge_pairs = Vec::new();
        let mut vertex_pairs = Vec::new();
        let edge_ids: Vec<[u32; 3]> = mesh
            .indices()
            .iter()
            .enumerate()
            .map(|(t, idx)| {
                vertex_pairs.extend(idx.iter().map(|&v| (v, t as u32)));
                EDGES.map(|(a, b)| {
                    let next = ids.len() as u32;
                    let id = *ids
                        .entry((idx[a].min(idx[b]), idx[a].max(idx[b])))
                        .or_insert(next);
                    edge_pairs.push((id, t as u32));
                    id
                })
            })
            .collect();
        let around_vertex = FaceLists::of(vertices.len(), &vertex_pairs);
        let along_edge = FaceLists::of(ids.len(), &edge_pairs);
        // A vertex weighs each face by its angle there (the pseudo-normal), an edge alike.
        let angle_at = |v: usize, f: u32| {
            let idx = mesh.indices()[f as usize];
            let k = idx.iter().position(|&i| i as usize == v).unwrap_or(0);
            let p = idx.map(|i| vertices[i as usize]);
            (p[(k + 1) % 3] - p[k]).angle(&(p[(k + 2) % 3] - p[k]))
        };
        let vertex = (0..vertices.len())
            .map(|v| smooth_mean(&faces, around_vertex.of_feature(v), |f| angle_at(v, f)))
            .collect();
        let edge = (0..ids.len())
            .map(|e| smooth_mean(&faces, along_edge.of_feature(e), |_| 1.0))
            .collect();
        FeatureNormals {
            faces,
            vertex,
            edge,
            edge_ids,
            around_vertex,
            along_edge,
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
        let (smooth, faces) = match *location {
            TrianglePointLocation::OnVertex(k) => {
                let id = mesh.indices().get(tri as usize)?[k as usize] as usize;
                (self.vertex[id], self.around_vertex.of_feature(id))
            }
            TrianglePointLocation::OnEdge(k, _) => {
                let id = self.edge_ids.get(tri as usize)?[k as usize] as usize;
                (self.edge[id], self.along_edge.of_feature(id))
            }
            TrianglePointLocation::OnFace(..) | TrianglePointLocation::OnSolid => return None,
        };
        smooth.or_else(|| self.least_behind(mesh, faces, x))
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
                let n = normals.edge[normals.edge_ids[t][k] as usize];
                if p.z != q.z && (p - q).xy().norm() < 1e-12 {
                    // A vertical side edge: between two side faces, radial.
                    let radial = Vector3::new(p.x, p.y, 0.0).normalize();
                    let n = n.expect("a smooth edge");
                    assert!((n - radial).norm() < 1e-12, "edge {t}/{k}: {n:?}");
                } else if p.z == q.z && p.xy().norm() > 0.5 && q.xy().norm() > 0.5 {
                    // A rim edge: a side face and a cap meet at 90°.
                    assert_eq!(n, None, "rim edge {t}/{k}");
                }
            }
        }
        // Every rim vertex touches a cap: sharp; the cap centres are smooth (flat).
        assert!(normals.vertex[..2 * sides as usize]
            .iter()
            .all(Option::is_none));
        let bottom = normals.vertex[2 * sides as usize].expect("a flat cap centre");
        assert!((bottom + Vector3::z()).norm() < 1e-12);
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
                    .position(|&(a, b)| idx[a].min(idx[b]) == 0 && idx[a].max(idx[b]) == sides)
                    .unwrap();
                let at = TrianglePointLocation::OnEdge(k as u32, [0.5, 0.5]);
                normals.at(&mesh, t as u32, &at, &x.coords)
            })
            .collect();
        assert_eq!(at_edge.len(), 2);
        assert!(at_edge
            .iter()
            .all(|m| (m.unwrap() - Vector3::x()).norm() < 1e-12));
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
