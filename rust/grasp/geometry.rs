//! Collision geometry in parry terms: convex link pieces, the object mesh, obstacles.

use nalgebra::{Isometry3, Point3, Vector3};
use parry::math::{Pose, Vector};
use parry::query::{ClosestPoints, PointQuery, PointQueryWithLocation};
use parry::shape::{
    Ball, ConvexPolyhedron, Cuboid, Cylinder, Shape, SupportMap, TriMesh, TriMeshFlags,
    TrianglePointLocation,
};
use rapier3d_f64::parry;

use super::climbing::ClimbingHull;
use super::feature_normals::FeatureNormals;
use crate::error::{Error, Result};
use crate::geometry::glam::{from_vec, to_glam, to_vec};
use crate::geometry::{farthest_point_sampling, StopRule};
use rayon::prelude::*;

/// A convex collision piece of a link.
#[derive(Clone)]
pub enum ConvexPiece {
    /// The convex hull of a mesh piece's vertices.
    Polyhedron(ConvexPolyhedron),
    /// Boxes and cylinders keep parry's closed-form support maps (most finger links and
    /// palms are one of them).
    Cuboid(Cuboid),
    /// Along its local y axis (parry's convention).
    Cylinder(Cylinder),
    /// A sphere about the piece's origin.
    Ball(Ball),
}

impl ConvexPiece {
    /// The convex hull of `points` (link frame), kept to at most [`MAX_HULL_VERTICES`]
    /// vertices: a larger hull (a scanned fingertip) is replaced by the hull of a
    /// farthest-point subset of its vertices, which lies inside it, within a fraction of a
    /// millimetre of it for finger-sized pieces (0.33 mm for the Allegro's fingertip).
    pub fn hull(points: &[Point3<f64>]) -> Result<Self> {
        let flat = || {
            Error::Hand(format!(
                "a collision piece of {} points is flat",
                points.len()
            ))
        };
        let pts: Vec<Vector> = points.iter().map(to_vec).collect();
        let full = ConvexPolyhedron::from_convex_hull(&pts).ok_or_else(flat)?;
        if full.points().len() <= MAX_HULL_VERTICES {
            return Ok(ConvexPiece::Polyhedron(full));
        }
        let vertices: Vec<Point3<f64>> = full
            .points()
            .iter()
            .map(|&v| Point3::from(from_vec(v)))
            .collect();
        let keep = farthest_point_sampling(&vertices, StopRule::Count(MAX_HULL_VERTICES), 0)?;
        let subset: Vec<Vector> = keep.iter().map(|&i| full.points()[i]).collect();
        ConvexPolyhedron::from_convex_hull(&subset)
            .map(ConvexPiece::Polyhedron)
            .ok_or_else(flat)
    }

    /// A box of the given full size, centred on the origin.
    pub fn cuboid(size: [f64; 3]) -> Result<Self> {
        if !size.iter().all(|s| s.is_finite() && *s > 0.0) {
            return Err(Error::Hand(format!(
                "a box needs three positive sizes, got {size:?}"
            )));
        }
        let h = size.map(|s| 0.5 * s);
        Ok(ConvexPiece::Cuboid(Cuboid::new(Vector::new(
            h[0], h[1], h[2],
        ))))
    }

    /// A cylinder along z (URDF convention), centred on the origin. parry's cylinder runs
    /// along y, so it comes with the rotation that lays it along z: compose that after the
    /// piece's own origin.
    pub fn cylinder(radius: f64, length: f64) -> Result<(Isometry3<f64>, Self)> {
        if !(radius.is_finite() && radius > 0.0 && length.is_finite() && length > 0.0) {
            return Err(Error::Hand(format!(
                "a cylinder needs a positive radius and length, got {radius} and {length}"
            )));
        }
        let y_to_z = Isometry3::rotation(Vector3::x() * std::f64::consts::FRAC_PI_2);
        Ok((
            y_to_z,
            ConvexPiece::Cylinder(Cylinder::new(0.5 * length, radius)),
        ))
    }

    /// A sphere of `radius` (m) about the piece's origin.
    pub fn ball(radius: f64) -> Self {
        ConvexPiece::Ball(Ball::new(radius))
    }

    /// Corners (lowest, highest) of the axis-aligned box around the piece posed at `pose`.
    pub fn bounds(&self, pose: &Isometry3<f64>) -> (Point3<f64>, Point3<f64>) {
        let aabb = self
            .shape()
            .compute_aabb(&crate::geometry::glam::to_pose(pose));
        let p = |v: Vector| Point3::new(v.x, v.y, v.z);
        (p(aabb.mins), p(aabb.maxs))
    }

    pub(crate) fn shape(&self) -> &dyn Shape {
        match self {
            ConvexPiece::Polyhedron(p) => p,
            ConvexPiece::Cuboid(c) => c,
            ConvexPiece::Cylinder(c) => c,
            ConvexPiece::Ball(b) => b,
        }
    }

    /// The piece as a support map, for GJK against shapes parry does not know.
    pub(crate) fn support_map(&self) -> &dyn SupportMap {
        match self {
            ConvexPiece::Polyhedron(p) => p,
            ConvexPiece::Cuboid(c) => c,
            ConvexPiece::Cylinder(c) => c,
            ConvexPiece::Ball(b) => b,
        }
    }

    fn support(&self, pose: &Pose, dir: Vector) -> Vector {
        self.support_map().support_point(pose, dir)
    }

    /// Points of the piece used as contact candidates (vertices; a ball's 6 poles), link frame.
    pub(crate) fn probe_points(&self) -> Vec<Vector> {
        match self {
            ConvexPiece::Polyhedron(p) => p.points().to_vec(),
            ConvexPiece::Cuboid(c) => {
                let h = c.half_extents;
                let mut corners = Vec::with_capacity(8);
                for sx in [-1.0, 1.0] {
                    for sy in [-1.0, 1.0] {
                        for sz in [-1.0, 1.0] {
                            corners.push(Vector::new(sx * h.x, sy * h.y, sz * h.z));
                        }
                    }
                }
                corners
            }
            ConvexPiece::Cylinder(c) => {
                // The two rims, 16 points each: enough contact candidates for a flat end or a
                // side line; the exact closest point is added separately.
                let mut rims = Vec::with_capacity(32);
                for k in 0..16 {
                    let a = std::f64::consts::TAU * k as f64 / 16.0;
                    for y in [-c.half_height, c.half_height] {
                        rims.push(Vector::new(c.radius * a.cos(), y, c.radius * a.sin()));
                    }
                }
                rims
            }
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

    /// Half the piece's smallest thickness: a motion of no point farther than this cannot carry
    /// the piece across a surface without overlapping it at the end.
    pub(crate) fn half_thickness(&self) -> f64 {
        match self {
            ConvexPiece::Ball(b) => b.radius,
            ConvexPiece::Cuboid(c) => c.half_extents.min_element(),
            ConvexPiece::Cylinder(c) => c.radius.min(c.half_height),
            // The ball about the centroid that touches the nearest face plane is inside the
            // piece: its radius is a lower bound of the half thickness.
            ConvexPiece::Polyhedron(p) => {
                let pts = p.points();
                let centroid = pts.iter().fold(Vector::ZERO, |a, &v| a + v) / pts.len() as f64;
                p.faces()
                    .iter()
                    .map(|f| {
                        let reach = pts.iter().map(|v| v.dot(f.normal)).fold(f64::MIN, f64::max);
                        reach - centroid.dot(f.normal)
                    })
                    .fold(f64::INFINITY, f64::min)
                    .max(0.0)
            }
        }
    }

    /// The piece's bounding box in its own frame: centre and half extents.
    fn local_box(&self) -> (Vector, Vector) {
        match self {
            ConvexPiece::Cuboid(c) => (Vector::ZERO, c.half_extents),
            ConvexPiece::Cylinder(c) => {
                (Vector::ZERO, Vector::new(c.radius, c.half_height, c.radius))
            }
            ConvexPiece::Ball(b) => (Vector::ZERO, Vector::splat(b.radius)),
            ConvexPiece::Polyhedron(p) => {
                let aabb = p.local_aabb();
                (aabb.center(), aabb.half_extents())
            }
        }
    }

    /// Largest distance of a point of the piece, posed at `pose`, from the line through
    /// `origin` along the unit vector `axis` (a convex function: its maximum is at a vertex).
    pub(crate) fn reach_from_line(
        &self,
        pose: &Isometry3<f64>,
        origin: &Vector3<f64>,
        axis: &Vector3<f64>,
    ) -> f64 {
        let off_line = |x: Vector3<f64>| {
            let r = x - origin;
            (r - axis * axis.dot(&r)).norm()
        };
        match self {
            ConvexPiece::Ball(b) => off_line(pose.translation.vector) + b.radius,
            // Each end disc lies within its centre's distance plus the radius.
            ConvexPiece::Cylinder(c) => [-c.half_height, c.half_height]
                .iter()
                .map(|&y| off_line((pose * Point3::new(0.0, y, 0.0)).coords) + c.radius)
                .fold(0.0, f64::max),
            _ => self
                .probe_points()
                .into_iter()
                .map(|v| off_line((pose * Point3::new(v.x, v.y, v.z)).coords))
                .fold(0.0, f64::max),
        }
    }
}

/// Per link: its convex pieces with their poses in the link frame.
#[derive(Clone, Default)]
pub struct HandGeometry {
    /// For each link, its convex pieces with their poses in the link frame.
    pub pieces: Vec<Vec<(Isometry3<f64>, ConvexPiece)>>,
}

impl HandGeometry {
    /// Checks that the geometry has one entry per link of `hand`.
    pub fn check_for(&self, hand: &crate::hand::HandModel) -> Result<()> {
        if self.pieces.len() != hand.links().len() {
            return Err(crate::error::input_err!(
                "hand geometry has {} links, the hand {}",
                self.pieces.len(),
                hand.links().len()
            ));
        }
        Ok(())
    }
}

/// How near a posed piece is to something: the gap (0 when overlapping) and, when computed
/// exactly, the piece's closest point with the unit direction towards the other shape.
pub(crate) struct Near {
    pub gap: f64,
    pub witness: Option<(Vector3<f64>, Vector3<f64>)>,
}

/// Something the hand must not pass through.
#[derive(Clone)]
pub enum Obstacle {
    /// A plane through `point` whose `normal` side is free (a table).
    Plane {
        /// A point of the plane, object frame.
        point: Point3<f64>,
        /// The plane's normal, pointing into the free side.
        normal: Vector3<f64>,
    },
    /// A triangle mesh. A `closed` one (watertight and consistently wound, built with inside
    /// tests) is solid on the side its faces point away from: wound outward, a block a hand
    /// may not start in; wound inward, an enclosure (a bin, a room) free inside and solid
    /// outside. An open one is a sheet.
    Mesh {
        /// The mesh, object frame.
        mesh: Box<TriMesh>,
        /// Whether it encloses a solid.
        closed: bool,
    },
}

/// A cheap outer bound of the object: the convex hull of a few farthest-point-sampled hull
/// vertices, inflated by `margin`, the farthest any vertex lies outside it. Every point of
/// the object is within `margin` of `coarse`, so `distance(piece, coarse) − margin` is a lower
/// bound of the distance to the mesh — at the cost of a few dozen support points instead of the
/// thousands of a full hull (a convex 15k-triangle mesh is its own hull). Queries take its
/// support points by climbing (`climbing`, the same vertices), not by a scan of all 128.
struct OuterBound {
    coarse: ConvexPolyhedron,
    climbing: ClimbingHull,
    margin: f64,
}

/// Vertices of the coarse outer hull.
const OUTER_BOUND_POINTS: usize = 128;

/// Most vertices a hand piece's convex hull keeps: its distance queries and contact probes
/// cost in proportion to them (a 700-vertex Allegro fingertip made a grasp 6× slower than with 64).
pub const MAX_HULL_VERTICES: usize = 128;

/// A point this far (m) or farther outside an edge or vertex of the object may take its contact
/// normal from its offset; nearer, the offset's direction is rounding noise and the feature's
/// normal is used.
const FEATURE_NORMAL_MIN_OFFSET: f64 = 1e-7;
/// At an edge or vertex, the feature's normal (the mean of its faces at a smooth one, the face
/// the point is least behind at a sharp one) is kept unless it is more than 60° from the offset
/// (cos 60°): then the feature is a crease touched from the other side (a box edge touched from
/// the side), and the offset is the normal.
const CREASE_COS: f64 = 0.5;

/// Most vertices the full convex hull is computed over. parry's hull grows faster than linearly
/// when most vertices are on it (a fine sphere: 41k vertices 1 s, 164k 8 s, 655k 110 s), so a
/// larger mesh is first thinned to this many by farthest-point sampling; the vertices left out
/// still count in the margin, so the bound stays an outer bound.
const HULL_INPUT_VERTICES: usize = 20_000;

impl OuterBound {
    fn of(vertices: &[Vector]) -> Option<Self> {
        let (hull_input, left_out) = Self::thinned(vertices)?;
        let hull = ConvexPolyhedron::from_convex_hull(&hull_input)?;
        let points: Vec<Point3<f64>> = hull
            .points()
            .iter()
            .map(|v| Point3::from(from_vec(*v)))
            .collect();
        let picked =
            farthest_point_sampling(&points, StopRule::Count(OUTER_BOUND_POINTS), 0).ok()?;
        let chosen: Vec<Vector> = picked.iter().map(|&i| hull.points()[i]).collect();
        let coarse = ConvexPolyhedron::from_convex_hull(&chosen)?;
        let outside = |v: &Vector| {
            let proj = coarse.project_point(&Pose::IDENTITY, *v, true);
            if proj.is_inside {
                0.0
            } else {
                (proj.point - *v).length()
            }
        };
        let margin = hull.points().iter().map(outside).fold(0.0, f64::max);
        let margin = left_out.par_iter().map(outside).reduce(|| margin, f64::max);
        Some(OuterBound {
            climbing: ClimbingHull::new(&chosen)?,
            coarse,
            margin,
        })
    }

    /// The vertices the full hull is built on (all of them for a small mesh) and the rest.
    fn thinned(vertices: &[Vector]) -> Option<(Vec<Vector>, Vec<Vector>)> {
        if vertices.len() <= HULL_INPUT_VERTICES {
            return Some((vertices.to_vec(), Vec::new()));
        }
        let points: Vec<Point3<f64>> = vertices
            .iter()
            .map(|v| Point3::from(from_vec(*v)))
            .collect();
        let picked =
            farthest_point_sampling(&points, StopRule::Count(HULL_INPUT_VERTICES), 0).ok()?;
        let mut kept = vec![false; vertices.len()];
        picked.iter().for_each(|&i| kept[i] = true);
        let (mut input, mut rest) = (Vec::new(), Vec::new());
        for (v, keep) in vertices.iter().zip(kept) {
            if keep {
                input.push(*v)
            } else {
                rest.push(*v)
            }
        }
        Some((input, rest))
    }
}

/// The object (a triangle mesh in its own frame) and the obstacles around it.
pub struct Scene {
    /// The object's triangle mesh, object frame (m).
    pub object: TriMesh,
    /// A cheap outer bound of the object: its distance is a lower bound on the mesh distance.
    hull: Option<OuterBound>,
    /// What the hand must not pass through besides the object.
    pub obstacles: Vec<Obstacle>,
    /// Whether inside tests on the object are meaningful (a closed, oriented mesh).
    pub closed: bool,
    /// The torque reference of grasp quality on this object.
    pub frame: ObjectFrame,
    /// The normals of the object's edges and vertices, for contacts found on them.
    features: FeatureNormals,
}

/// The torque reference of an object's grasp quality: its centre of mass and the largest
/// distance from it to a vertex (GraspIt!'s `maxRadius`). Torques are taken about `centre` and
/// divided by `max_radius`, so ε is independent of the object's size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectFrame {
    /// Centre of mass, object frame (m).
    pub centre: Point3<f64>,
    /// Largest centre-to-vertex distance (m).
    pub max_radius: f64,
}

impl ObjectFrame {
    /// Checks a centre and a max radius.
    pub fn new(centre: Point3<f64>, max_radius: f64) -> Result<Self> {
        if !centre.iter().all(|x| x.is_finite()) {
            return Err(crate::error::input_err!("the object centre must be finite"));
        }
        if !(max_radius.is_finite() && max_radius > 0.0) {
            return Err(crate::error::input_err!(
                "max_radius must be positive and finite, got {max_radius}"
            ));
        }
        Ok(ObjectFrame { centre, max_radius })
    }

    /// The vertex centroid and the largest distance from it to a vertex: the frame of a mesh
    /// whose mass properties are not known (the Python layer passes the true centre of mass).
    pub fn of_vertices(vertices: &[Vector]) -> Self {
        let n = vertices.len().max(1) as f64;
        let c = vertices.iter().fold(Vector::ZERO, |a, v| a + *v) / n;
        let r = vertices
            .iter()
            .map(|v| (*v - c).length())
            .fold(0.0, f64::max);
        ObjectFrame {
            centre: Point3::new(c.x, c.y, c.z),
            max_radius: if r > 0.0 { r } else { 1.0 },
        }
    }
}

/// Beyond this distance from the object's convex hull a piece uses the hull distance (a lower
/// bound of the mesh distance, enough for a safe step) instead of an exact mesh query, whose
/// cost grows with the number of triangles at similar distances.
const HULL_GATE: f64 = 2e-3;

/// A piece's bounding box posed in the mesh frame: the cheap stand-in that prunes mesh
/// triangles before an exact query.
pub(super) struct PosedBox {
    pub(super) centre: Vector,
    pub(super) axes: [Vector; 3],
    pub(super) half: [f64; 3],
    /// Half extents of the axis-aligned box around it.
    pub(super) aligned_half: Vector,
}

impl PosedBox {
    pub(super) fn new(pose: &Pose, piece: &ConvexPiece) -> Self {
        let (centre, half) = piece.local_box();
        let axes = [
            pose.rotation * Vector::X,
            pose.rotation * Vector::Y,
            pose.rotation * Vector::Z,
        ];
        let aligned_half = axes[0].abs() * half.x + axes[1].abs() * half.y + axes[2].abs() * half.z;
        PosedBox {
            centre: pose * centre,
            axes,
            half: half.to_array(),
            aligned_half,
        }
    }

    /// A lower bound of the distance from the box to an axis-aligned box (a BVH node): the
    /// larger of the aligned boxes' distance and the separation along each box axis (any
    /// separating axis bounds the distance from below).
    fn gap_to_aabb(&self, mins: Vector, maxs: Vector) -> f64 {
        let mid = 0.5 * (mins + maxs);
        let ext = 0.5 * (maxs - mins);
        let d = mid - self.centre;
        let mut bound = (d.abs() - ext - self.aligned_half)
            .max(Vector::ZERO)
            .length();
        for (u, h) in self.axes.iter().zip(self.half) {
            let r = ext.dot(u.abs());
            bound = bound.max(d.dot(*u).abs() - h - r);
        }
        bound
    }

    /// A lower bound of the distance from the box to a triangle: the separation along the box
    /// axes and the triangle normal.
    fn gap_to_triangle(&self, tri: &parry::shape::Triangle) -> f64 {
        let (a, b, c) = (
            tri.a - self.centre,
            tri.b - self.centre,
            tri.c - self.centre,
        );
        let mut bound = f64::MIN;
        for (u, h) in self.axes.iter().zip(self.half) {
            let (pa, pb, pc) = (a.dot(*u), b.dot(*u), c.dot(*u));
            let low = pa.min(pb).min(pc);
            let high = pa.max(pb).max(pc);
            bound = bound.max(low.max(-high) - h);
        }
        let n = (b - a).cross(c - a);
        let len = n.length();
        if len > 0.0 {
            let n = n / len;
            let r: f64 = self
                .axes
                .iter()
                .zip(self.half)
                .map(|(u, h)| h * u.dot(n).abs())
                .sum();
            bound = bound.max(a.dot(n).abs() - r);
        }
        bound
    }
}

/// Closest points between a posed convex piece and a mesh, when within `margin`.
///
/// parry's composite query prunes the mesh's BVH with the piece's axis-aligned box, which for
/// a tilted finger link near a surface keeps hundreds of triangles; here nodes and triangles
/// are pruned by separating-axis bounds of the piece's own box against the best distance found
/// so far, and only the survivors get an exact convex query.
fn mesh_closest_points(
    mesh: &TriMesh,
    pose: &Pose,
    piece: &ConvexPiece,
    margin: f64,
) -> ClosestPoints {
    let posed = PosedBox::new(pose, piece);
    let best = mesh.bvh().find_best(
        margin,
        |node: &parry::partitioning::BvhNode, _| posed.gap_to_aabb(node.mins(), node.maxs()),
        |id, best| {
            let tri = mesh.triangle(id);
            if posed.gap_to_triangle(&tri) >= best {
                return None;
            }
            match parry::query::closest_points(pose, piece.shape(), &Pose::IDENTITY, &tri, best) {
                Ok(ClosestPoints::WithinMargin(a, b)) => {
                    Some(((b - a).length(), ClosestPoints::WithinMargin(a, b)))
                }
                Ok(ClosestPoints::Intersecting) => Some((-f64::MAX, ClosestPoints::Intersecting)),
                _ => None,
            }
        },
    );
    best.map_or(ClosestPoints::Disjoint, |(_, (_, points))| points)
}

/// Whether a closed mesh holds a piece that does not cross its surface: then the whole piece
/// is inside or outside, so one point decides. The piece's closest point is the cheapest to
/// test (the search stops at the gap); without one, the piece's origin.
fn swallows(mesh: &TriMesh, pose: &Pose, near: &Near) -> bool {
    let nearest = near.witness.and_then(|(a, _)| {
        mesh.project_local_point_and_get_location_with_max_dist(
            to_glam(&a),
            true,
            near.gap * (1.0 + 1e-9) + 1e-12,
        )
    });
    match nearest {
        Some((proj, _)) => proj.is_inside,
        None => {
            mesh.project_point(&Pose::IDENTITY, pose.translation, true)
                .is_inside
        }
    }
}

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
    /// A scene of `object` (with inside tests when `closed`) and `obstacles`; its frame is
    /// the vertex centroid until [`Scene::with_frame`] gives the true one.
    pub fn new(object: TriMesh, obstacles: Vec<Obstacle>, closed: bool) -> Self {
        let hull = OuterBound::of(object.vertices());
        let frame = ObjectFrame::of_vertices(object.vertices());
        let features = FeatureNormals::of(&object);
        Scene {
            features,
            object,
            hull,
            obstacles,
            closed,
            frame,
        }
    }

    /// An input error when a closed obstacle holds the object (its vertex centroid lies in the
    /// obstacle's solid): every start would collide, and the usual cause is a winding the wrong
    /// way round (an enclosure meant to be free inside must wind inward).
    pub fn check_obstacles(&self) -> Result<()> {
        let centroid = ObjectFrame::of_vertices(self.object.vertices()).centre;
        let meshes = self.obstacles.iter().filter_map(|o| match o {
            Obstacle::Mesh { mesh, closed } => Some((mesh, *closed)),
            Obstacle::Plane { .. } => None,
        });
        for (k, (mesh, closed)) in meshes.enumerate() {
            if closed
                && mesh
                    .project_point(&Pose::IDENTITY, to_glam(&centroid.coords), true)
                    .is_inside
            {
                return Err(Error::Input(format!(
                    "obstacle mesh {k} holds the object: a closed obstacle is solid on the side \
                     its faces point away from, so a block winds outward and an enclosure (a \
                     bin, a room) inward; mesh.invert() turns one into the other"
                )));
            }
        }
        Ok(())
    }

    /// The scene with another torque reference (the object's true centre of mass).
    pub fn with_frame(mut self, frame: ObjectFrame) -> Self {
        self.frame = frame;
        self
    }

    /// Time at which a piece moving at `vel` comes within the target distance of the object's
    /// outer bound (a lower bound of the time it does so with the mesh); `None` if it never
    /// does (so it misses the mesh too).
    pub(crate) fn hull_cast(
        &self,
        pose: &Pose,
        vel: Vector,
        piece: &ConvexPiece,
        options: parry::query::ShapeCastOptions,
    ) -> Option<f64> {
        match &self.hull {
            None => Some(0.0),
            Some(h) => {
                // parry's cast in the piece's frame (pos12, vel12), with the bound's support
                // points by climbing.
                let pos12 = pose.inverse();
                let vel12 = pose.rotation.inverse() * -vel;
                let options = parry::query::ShapeCastOptions {
                    target_distance: options.target_distance + h.margin,
                    ..options
                };
                let hit = parry::query::details::cast_shapes_support_map_support_map(
                    &pos12,
                    vel12,
                    piece.support_map(),
                    &h.climbing,
                    options,
                );
                hit.map(|hit| hit.time_of_impact)
            }
        }
    }

    /// A lower bound of the distance from a posed piece to the object: the distance to its
    /// outer bound (0 if unknown).
    pub(crate) fn hull_gap(&self, pose: &Pose, piece: &ConvexPiece) -> f64 {
        self.hull.as_ref().map_or(0.0, |h| {
            let distance = match piece {
                // parry's closed form for a ball (a point's distance, less the radius).
                ConvexPiece::Ball(_) => {
                    parry::query::distance(pose, piece.shape(), &Pose::IDENTITY, &h.coarse)
                        .map_or(0.0, |d| d.distance)
                }
                _ => parry::query::details::distance_support_map_support_map(
                    &pose.inverse(),
                    piece.support_map(),
                    &h.climbing,
                ),
            };
            (distance - h.margin).max(0.0)
        })
    }

    /// Gap between a posed piece and the object (0 when touching or overlapping; a piece
    /// swallowed by a closed object also counts as overlapping). Far from the object this is
    /// the outer-bound distance, a lower bound: motions stay conservative and only get slower.
    pub(crate) fn object_gap(&self, pose: &Pose, piece: &ConvexPiece) -> f64 {
        self.object_near(pose, piece).gap
    }

    /// [`Self::object_gap`] with, when computed exactly, the closest point of the piece and
    /// the unit direction from it towards the object.
    pub(crate) fn object_near(&self, pose: &Pose, piece: &ConvexPiece) -> Near {
        let bound = self.hull_gap(pose, piece);
        if bound > HULL_GATE {
            return Near {
                gap: bound,
                witness: None,
            };
        }
        let overlap = Near {
            gap: 0.0,
            witness: None,
        };
        // Exact within a margin that covers the gate (the search skips triangles beyond it);
        // past the margin the gap is at least the margin.
        let margin = bound + HULL_GATE;
        let near = match mesh_closest_points(&self.object, pose, piece, margin) {
            ClosestPoints::WithinMargin(a, b) => {
                let d = from_vec(b) - from_vec(a);
                let gap = d.norm();
                if gap <= 0.0 {
                    return overlap;
                }
                Near {
                    gap,
                    witness: Some((from_vec(a), d / gap)),
                }
            }
            ClosestPoints::Disjoint => Near {
                gap: margin,
                witness: None,
            },
            ClosestPoints::Intersecting => return overlap,
        };
        if self.closed && swallows(&self.object, pose, &near) {
            return overlap;
        }
        near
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
            Obstacle::Mesh { mesh, closed } => {
                match mesh_closest_points(mesh, pose, piece, f64::MAX) {
                    ClosestPoints::WithinMargin(a, b) => {
                        let gap = (b - a).length();
                        let d = from_vec(b) - from_vec(a);
                        let near = Near {
                            gap,
                            witness: (gap > 0.0).then(|| (from_vec(a), d / gap)),
                        };
                        if *closed && swallows(mesh, pose, &near) {
                            0.0 // a piece inside a closed obstacle (a table's slab)
                        } else {
                            gap
                        }
                    }
                    ClosestPoints::Intersecting => 0.0,
                    // Only an empty mesh leaves nothing within an unbounded margin.
                    ClosestPoints::Disjoint => f64::INFINITY,
                }
            }
        }
    }

    /// The projection of `x` on the object surface and the outward surface normal there: the
    /// normal of the face, edge or vertex the projection lands on (a surface normal, not the
    /// noisy vector between closest points; at a smooth edge or vertex the mean of the faces
    /// there, at a sharp one the face `x` is least behind, see [`FeatureNormals`]), except where
    /// that normal is more than 60° from the offset to an outside `x` (a crease touched from
    /// the other side): there the offset's direction (normal to the surface there, and the
    /// direction a touching piece pushes in). `None` when the surface is farther than
    /// `max_dist` from `x` (the search stops there).
    pub(crate) fn surface_point(
        &self,
        x: Vector,
        max_dist: f64,
    ) -> Option<(Vector3<f64>, Vector3<f64>)> {
        let (proj, (_, location)) = self
            .object
            .project_local_point_and_get_location_with_max_dist(x, false, max_dist)?;
        let y = from_vec(proj.point);
        let offset = from_vec(x) - y;
        let tri = proj.subshape;
        let surface = (tri < self.object.num_triangles() as u32)
            .then(|| {
                let feature = self.features.at(&self.object, tri, &location, &from_vec(x));
                feature.or_else(|| self.object.triangle(tri).normal().map(from_vec))
            })
            .flatten();
        let on_feature = matches!(
            location,
            TrianglePointLocation::OnEdge(..) | TrianglePointLocation::OnVertex(_)
        );
        if on_feature && !proj.is_inside && offset.norm() > FEATURE_NORMAL_MIN_OFFSET {
            // At a crease touched from the other side the feature's normal is far from the
            // push: keep it only if it agrees with the offset, else the offset is the normal.
            let along = offset.normalize();
            if surface.is_none_or(|n| n.dot(&along) < CREASE_COS) {
                return Some((y, along));
            }
        }
        let normal =
            surface.unwrap_or_else(|| if proj.is_inside { -offset } else { offset }.normalize());
        Some((y, normal))
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::superquadric::Superquadric;
    use nalgebra::UnitQuaternion;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A fingertip of several hundred vertices (an ellipsoid 24 × 24 × 40 mm, the Allegro
    /// tip's width) keeps 128 hull vertices, all its own, and its dropped vertices lie within
    /// 0.8 mm outside the smaller hull (the Allegro's own `link_tip.obj` hull: 0.33 mm).
    #[test]
    fn large_hulls_keep_a_farthest_point_subset_close_to_the_full_hull() {
        let tip = Superquadric::new([0.012, 0.012, 0.02], [1.0, 1.0], Isometry3::identity())
            .unwrap()
            .tessellate(40)
            .unwrap();
        let points = tip.vertices;
        assert!(points.len() > 600, "{}", points.len());
        let ConvexPiece::Polyhedron(reduced) = ConvexPiece::hull(&points).unwrap() else {
            panic!("a hull is a polyhedron");
        };
        assert_eq!(reduced.points().len(), MAX_HULL_VERTICES);
        for v in reduced.points() {
            assert!(points.iter().any(|p| (to_vec(p) - *v).length() < 1e-15));
        }
        let worst = points
            .iter()
            .map(|p| reduced.distance_to_local_point(to_vec(p), true))
            .fold(0.0, f64::max);
        assert!(worst < 8e-4 && worst > 0.0, "{worst}");
    }

    /// The pruned mesh query agrees with parry's own composite query (which tests every
    /// triangle the piece's aligned box reaches) on pieces of every kind, posed at random near a
    /// curved and a boxy mesh: the same distance, overlap and disjointness.
    /// A piece of every kind, finger-sized: a box, a cylinder, a ball and a 12-point hull.
    pub(in crate::grasp) fn pieces_of_every_kind() -> [ConvexPiece; 4] {
        let hull_points: Vec<Point3<f64>> = (0..12)
            .map(|k| {
                let a = k as f64 * 0.9;
                Point3::new(0.01 * a.cos(), 0.015 * a.sin(), 0.004 * (k % 3) as f64)
            })
            .collect();
        [
            ConvexPiece::cuboid([0.05, 0.02, 0.01]).unwrap(),
            ConvexPiece::cylinder(0.01, 0.04).unwrap().1,
            ConvexPiece::ball(0.008),
            ConvexPiece::hull(&hull_points).unwrap(),
        ]
    }

    /// A curved (can-like) and a boxy object shape to mesh.
    pub(in crate::grasp) fn curved_and_boxy() -> [Superquadric; 2] {
        [
            Superquadric::new([0.035, 0.035, 0.06], [0.3, 1.0], Isometry3::identity()).unwrap(),
            Superquadric::new([0.05, 0.03, 0.02], [0.1, 0.1], Isometry3::identity()).unwrap(),
        ]
    }

    /// A random pose: the centre uniform in the box of these half extents, any orientation
    /// (Euler angles uniform). Returns the centre too.
    pub(in crate::grasp) fn random_pose(
        rng: &mut ChaCha8Rng,
        half: [f64; 3],
    ) -> (Vector3<f64>, Pose) {
        let centre = Vector3::from_fn(|k, _| rng.random_range(-half[k]..half[k]));
        let turn = UnitQuaternion::from_euler_angles(
            rng.random_range(-3.2..3.2),
            rng.random_range(-1.6..1.6),
            rng.random_range(-3.2..3.2),
        );
        let pose = crate::geometry::glam::to_pose(&Isometry3::from_parts(centre.into(), turn));
        (centre, pose)
    }

    /// parry's own cast of a posed piece moving at `vel` against a shape at rest at the
    /// origin: the time it comes within the target distance, if it does.
    pub(in crate::grasp) fn parrys_cast(
        pose: &Pose,
        vel: Vector,
        piece: &ConvexPiece,
        target: &dyn Shape,
        options: parry::query::ShapeCastOptions,
    ) -> Option<f64> {
        parry::query::cast_shapes(
            pose,
            vel,
            piece.shape(),
            &Pose::IDENTITY,
            Vector::ZERO,
            target,
            options,
        )
        .unwrap()
        .map(|hit| hit.time_of_impact)
    }

    #[test]
    fn mesh_closest_points_match_parry() {
        let pieces = pieces_of_every_kind();
        let shapes = curved_and_boxy();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut compared = [0usize; 3];
        for sq in &shapes {
            let m = sq.tessellate(40).unwrap();
            let mesh = trimesh(&m.vertices, &m.faces, true).unwrap();
            for piece in &pieces {
                for _ in 0..400 {
                    let (_, pose) = random_pose(&mut rng, [0.08, 0.08, 0.09]);
                    let margin = rng.random_range(0.0..0.02);
                    let ours = mesh_closest_points(&mesh, &pose, piece, margin);
                    let theirs = parry::query::closest_points(
                        &pose,
                        piece.shape(),
                        &Pose::IDENTITY,
                        &mesh,
                        margin,
                    )
                    .unwrap();
                    match (ours, theirs) {
                        (ClosestPoints::WithinMargin(a, b), ClosestPoints::WithinMargin(c, d)) => {
                            let (mine, parrys) = ((b - a).length(), (d - c).length());
                            assert!((mine - parrys).abs() < 1e-9, "{mine} vs {parrys}");
                            compared[0] += 1;
                        }
                        (ClosestPoints::Intersecting, ClosestPoints::Intersecting) => {
                            compared[1] += 1
                        }
                        (ClosestPoints::Disjoint, ClosestPoints::Disjoint) => compared[2] += 1,
                        (ours, theirs) => panic!("{ours:?} vs {theirs:?} at margin {margin}"),
                    }
                    // Unbounded, as for obstacle meshes: the plain distance.
                    let far = match mesh_closest_points(&mesh, &pose, piece, f64::MAX) {
                        ClosestPoints::WithinMargin(a, b) => (b - a).length(),
                        _ => 0.0,
                    };
                    let distance =
                        parry::query::distance(&pose, piece.shape(), &Pose::IDENTITY, &mesh)
                            .unwrap()
                            .distance;
                    assert!((far - distance).abs() < 1e-9, "{far} vs {distance}");
                }
            }
        }
        // Every kind of answer was exercised.
        assert!(compared.iter().all(|&n| n > 50), "{compared:?}");
    }
    /// The outer bound, queried by climbing its hull, gives what parry's queries on the same
    /// hull give, to 10 nm in distance and 1 µm in the cast's first-contact time (GJK stops
    /// within its tolerance, on iterates that a different support point among equals changes;
    /// the approach keeps 100 µm of slack), and it bounds the
    /// mesh from below: its gap is at most the mesh distance and its cast meets the target
    /// distance no later than the cast against the mesh does.
    #[test]
    fn the_outer_bound_climbs_to_parrys_answers_and_bounds_the_mesh() {
        let pieces = pieces_of_every_kind();
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut hits = 0;
        for sq in &curved_and_boxy() {
            let m = sq.tessellate(40).unwrap();
            let scene = Scene::new(trimesh(&m.vertices, &m.faces, true).unwrap(), vec![], true);
            let bound = scene
                .hull
                .as_ref()
                .expect("a solid mesh has an outer bound");
            for piece in &pieces {
                for _ in 0..300 {
                    let (centre, pose) = random_pose(&mut rng, [0.12, 0.12, 0.13]);
                    let gap = scene.hull_gap(&pose, piece);
                    let parrys = parry::query::distance(
                        &pose,
                        piece.shape(),
                        &Pose::IDENTITY,
                        &bound.coarse,
                    )
                    .unwrap()
                    .distance;
                    let d = (gap - (parrys - bound.margin).max(0.0)).abs();
                    assert!(d < 1e-8, "{gap} vs {parrys} - {}", bound.margin);
                    let mesh = parry::query::distance(
                        &pose,
                        piece.shape(),
                        &Pose::IDENTITY,
                        &scene.object,
                    )
                    .unwrap()
                    .distance;
                    assert!(gap <= mesh + 1e-12, "{gap} > {mesh}");
                    // Towards the object's middle, as an approach goes.
                    let v = -centre.normalize();
                    let vel = Vector::new(v.x, v.y, v.z);
                    let options = parry::query::ShapeCastOptions {
                        max_time_of_impact: 1.0,
                        target_distance: 5e-5,
                        stop_at_penetration: true,
                        compute_impact_geometry_on_penetration: false,
                    };
                    let time = scene.hull_cast(&pose, vel, piece, options);
                    let theirs = parrys_cast(
                        &pose,
                        vel,
                        piece,
                        &bound.coarse,
                        parry::query::ShapeCastOptions {
                            target_distance: options.target_distance + bound.margin,
                            ..options
                        },
                    );
                    match (time, theirs) {
                        (Some(a), Some(b)) => assert!((a - b).abs() <= 1e-6, "{a} vs {b}"),
                        (None, None) => {}
                        other => panic!("{other:?}"),
                    }
                    let on_mesh = parrys_cast(&pose, vel, piece, &scene.object, options);
                    if let Some(hit) = on_mesh {
                        hits += 1;
                        let t = time.expect("what meets the mesh meets its outer bound");
                        assert!(t <= hit + 1e-9, "{t} > {hit}");
                    }
                }
            }
        }
        assert!(hits > 500, "{hits}");
    }
}
