//! Collision geometry in parry terms: convex link pieces, the object mesh, obstacles.

use nalgebra::{Isometry3, Point3, Vector3};
use parry::math::{Pose, Vector};
use parry::query::PointQuery;
use parry::shape::{Ball, ConvexPolyhedron, Shape, SupportMap, TriMesh, TriMeshFlags};
use rapier3d_f64::parry;

use crate::error::{Error, Result};
use crate::geometry::glam::{from_vec, to_vec};

/// A convex collision piece of a link.
#[derive(Clone)]
pub enum ConvexPiece {
    Polyhedron(ConvexPolyhedron),
    Ball(Ball),
}

impl ConvexPiece {
    /// The convex hull of `points` (link frame).
    pub fn hull(points: &[Point3<f64>]) -> Result<Self> {
        let pts: Vec<Vector> = points.iter().map(to_vec).collect();
        ConvexPolyhedron::from_convex_hull(&pts)
            .map(ConvexPiece::Polyhedron)
            .ok_or_else(|| {
                Error::Hand(format!(
                    "a collision piece of {} points is flat",
                    points.len()
                ))
            })
    }

    /// A box of the given full size, centred on the origin.
    pub fn cuboid(size: [f64; 3]) -> Result<Self> {
        let h = size.map(|s| 0.5 * s);
        let mut corners = Vec::with_capacity(8);
        for sx in [-1.0, 1.0] {
            for sy in [-1.0, 1.0] {
                for sz in [-1.0, 1.0] {
                    corners.push(Point3::new(sx * h[0], sy * h[1], sz * h[2]));
                }
            }
        }
        Self::hull(&corners)
    }

    /// A cylinder along z (URDF convention) as a 24-sided prism.
    pub fn cylinder(radius: f64, length: f64) -> Result<Self> {
        let mut pts = Vec::with_capacity(48);
        for k in 0..24 {
            let a = 2.0 * std::f64::consts::PI * k as f64 / 24.0;
            for z in [-0.5 * length, 0.5 * length] {
                pts.push(Point3::new(radius * a.cos(), radius * a.sin(), z));
            }
        }
        Self::hull(&pts)
    }

    pub fn ball(radius: f64) -> Self {
        ConvexPiece::Ball(Ball::new(radius))
    }

    pub(crate) fn shape(&self) -> &dyn Shape {
        match self {
            ConvexPiece::Polyhedron(p) => p,
            ConvexPiece::Ball(b) => b,
        }
    }

    fn support(&self, pose: &Pose, dir: Vector) -> Vector {
        match self {
            ConvexPiece::Polyhedron(p) => p.support_point(pose, dir),
            ConvexPiece::Ball(b) => b.support_point(pose, dir),
        }
    }

    /// Points of the piece used as contact candidates (vertices; a ball's 6 poles), link frame.
    pub(crate) fn probe_points(&self) -> Vec<Vector> {
        match self {
            ConvexPiece::Polyhedron(p) => p.points().to_vec(),
            ConvexPiece::Ball(b) => {
                let r = b.radius;
                vec![
                    Vector::new(r, 0.0, 0.0),
                    Vector::new(-r, 0.0, 0.0),
                    Vector::new(0.0, r, 0.0),
                    Vector::new(0.0, -r, 0.0),
                    Vector::new(0.0, 0.0, r),
                    Vector::new(0.0, 0.0, -r),
                ]
            }
        }
    }

    /// Radius of a ball about the piece origin that contains it.
    pub(crate) fn radius(&self) -> f64 {
        self.probe_points()
            .iter()
            .map(|p| p.length())
            .fold(0.0, f64::max)
    }
}

/// Per link: its convex pieces with their poses in the link frame.
#[derive(Clone, Default)]
pub struct HandGeometry {
    pub pieces: Vec<Vec<(Isometry3<f64>, ConvexPiece)>>,
}

/// Something the hand must not pass through.
#[derive(Clone)]
pub enum Obstacle {
    /// A plane through `point` whose `normal` side is free (a table).
    Plane {
        point: Point3<f64>,
        normal: Vector3<f64>,
    },
    /// A closed or open triangle mesh.
    Mesh(Box<TriMesh>),
}

/// The object (a triangle mesh in its own frame) and the obstacles around it.
pub struct Scene {
    pub object: TriMesh,
    /// Convex hull of the object: its distance is a cheap lower bound on the mesh distance.
    hull: Option<ConvexPolyhedron>,
    pub obstacles: Vec<Obstacle>,
    /// Whether inside tests on the object are meaningful (a closed, oriented mesh).
    pub closed: bool,
}

/// Beyond this distance from the object's convex hull a piece uses the hull distance (a lower
/// bound of the mesh distance, enough for a safe step) instead of an exact mesh query, whose
/// cost grows with the number of triangles at similar distances.
const HULL_GATE: f64 = 2e-3;

/// Builds a parry mesh, cleaning what real files need cleaned.
pub fn trimesh(vertices: &[Point3<f64>], faces: &[[u32; 3]], closed: bool) -> Result<TriMesh> {
    let verts: Vec<Vector> = vertices.iter().map(to_vec).collect();
    let mut flags =
        TriMeshFlags::MERGE_DUPLICATE_VERTICES | TriMeshFlags::DELETE_DEGENERATE_TRIANGLES;
    if closed {
        flags |= TriMeshFlags::ORIENTED | TriMeshFlags::FIX_INTERNAL_EDGES;
    }
    TriMesh::with_flags(verts, faces.to_vec(), flags).map_err(|e| {
        Error::Mesh(format!(
            "the mesh cannot be used for collision queries: {e:?}"
        ))
    })
}

impl Scene {
    pub fn new(object: TriMesh, obstacles: Vec<Obstacle>, closed: bool) -> Self {
        let hull = ConvexPolyhedron::from_convex_hull(object.vertices());
        Scene {
            object,
            hull,
            obstacles,
            closed,
        }
    }

    /// Time of impact of a piece moving at `vel` with the object's convex hull (a lower bound of
    /// the impact with the mesh); `None` if it misses (so it misses the mesh too).
    pub(crate) fn hull_cast(
        &self,
        pose: &Pose,
        vel: Vector,
        piece: &ConvexPiece,
        options: parry::query::ShapeCastOptions,
    ) -> Option<f64> {
        match &self.hull {
            None => Some(0.0),
            Some(h) => parry::query::cast_shapes(
                pose,
                vel,
                piece.shape(),
                &Pose::IDENTITY,
                Vector::ZERO,
                h,
                options,
            )
            .ok()
            .flatten()
            .map(|hit| hit.time_of_impact),
        }
    }

    /// A lower bound of the distance from a posed piece to the object: the distance to its
    /// convex hull (0 if unknown).
    pub(crate) fn hull_gap(&self, pose: &Pose, piece: &ConvexPiece) -> f64 {
        self.hull.as_ref().map_or(0.0, |h| {
            parry::query::distance(pose, piece.shape(), &Pose::IDENTITY, h)
                .map(|d| d.distance)
                .unwrap_or(0.0)
        })
    }

    /// Gap between a posed piece and the object (0 when touching or overlapping; a piece
    /// swallowed by a closed object also counts as overlapping). Far from the object this is
    /// the hull distance, a lower bound: motions stay conservative and only get slower.
    pub(crate) fn object_gap(&self, pose: &Pose, piece: &ConvexPiece) -> f64 {
        let bound = self.hull_gap(pose, piece);
        if bound > HULL_GATE {
            return bound;
        }
        let d = parry::query::distance(pose, piece.shape(), &Pose::IDENTITY, &self.object)
            .map(|d| d.distance)
            .unwrap_or(0.0);
        if d > 0.0
            && self.closed
            && self
                .object
                .project_point(&Pose::IDENTITY, pose.translation, true)
                .is_inside
        {
            return 0.0;
        }
        d
    }

    /// Gap between a posed piece and the nearest obstacle (∞ without obstacles); negative when
    /// it crosses a plane.
    pub(crate) fn obstacle_gap(&self, pose: &Pose, piece: &ConvexPiece) -> f64 {
        self.obstacles
            .iter()
            .map(|o| Self::gap_to(o, pose, piece))
            .fold(f64::INFINITY, f64::min)
    }

    /// Gap between a posed piece and one obstacle (negative across a plane).
    pub(crate) fn gap_to(obstacle: &Obstacle, pose: &Pose, piece: &ConvexPiece) -> f64 {
        match obstacle {
            Obstacle::Plane { point, normal } => {
                let n = normal.normalize();
                let lowest = from_vec(piece.support(pose, Vector::new(-n.x, -n.y, -n.z)));
                n.dot(&(lowest - point.coords))
            }
            Obstacle::Mesh(mesh) => {
                parry::query::distance(pose, piece.shape(), &Pose::IDENTITY, mesh.as_ref())
                    .map(|d| d.distance)
                    .unwrap_or(0.0)
            }
        }
    }

    /// The projection of `x` on the object surface and the outward surface normal there: the
    /// normal of the triangle the projection lands on (a surface normal, not the noisy vector
    /// between closest points), and whether `x` is inside the object.
    pub(crate) fn surface_point(&self, x: Vector) -> (Vector3<f64>, Vector3<f64>, bool) {
        let (proj, _feature) = self
            .object
            .project_point_and_get_feature(&Pose::IDENTITY, x);
        let y = from_vec(proj.point);
        let tri = proj.subshape;
        let normal = (tri < self.object.num_triangles() as u32)
            .then(|| self.object.triangle(tri).normal())
            .flatten()
            .map(from_vec)
            .unwrap_or_else(|| {
                let d = from_vec(x) - y;
                if proj.is_inside { -d } else { d }.normalize()
            });
        (y, normal, proj.is_inside)
    }
}
