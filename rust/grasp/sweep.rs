//! Sweeping a convex piece through a triangle mesh: the time at which a piece moving in a
//! straight line first comes within a target distance of the mesh.
//!
//! parry's composite shape cast prunes the mesh's BVH with the piece's axis-aligned box swept
//! along the motion. For a tilted palm or finger link that box is much wider than the piece,
//! so a sweep onto a 15k-triangle mesh ran a GJK cast on thousands of triangles, about half
//! of a plan's time. Here nodes and triangles are pruned by separating axes of the piece's own
//! box, among them the axes across the motion (which rule a triangle out for the whole sweep),
//! and only the survivors get parry's exact cast, the very call its composite cast makes for
//! each triangle. A triangle whose bound comes within [`TIE`] of the best time so far is not
//! cast: a flat face square to the motion puts hundreds of triangles at the same time, which
//! parry's traversal skips by ties of its own bounds. The time found is parry's to within
//! [`TIE`] (on random sweeps, to the last bit), at a fraction of the cost.

use parry::math::{Pose, Vector};
use parry::partitioning::BvhNode;
use parry::query::{DefaultQueryDispatcher, QueryDispatcher, ShapeCastOptions};
use parry::shape::{TriMesh, Triangle};
use rapier3d_f64::parry;

use super::geometry::{ConvexPiece, PosedBox};

/// Added to the target distance in the pruning bounds (m): far above their rounding, so
/// the bounds stay below every time the exact cast can report.
const BOUND_SLACK: f64 = 1e-9;

/// Travel (m) within which a triangle cannot improve the best time enough to be cast: ten
/// times the slack, a ten-thousandth of the contact threshold.
pub(crate) const TIE: f64 = 1e-8;

/// A posed piece's box moving at a constant velocity.
struct SweptBox {
    posed: PosedBox,
    vel: Vector,
    /// The target distance plus [`BOUND_SLACK`].
    reach: f64,
    /// The box's own axes, then those crossed with the velocity (axes across the motion),
    /// with the box's projections on them.
    fixed: [Axis; 6],
}

/// An axis with the moving box's projection on it.
struct Axis {
    u: Vector,
    /// |u| componentwise, to project axis-aligned boxes.
    u_abs: Vector,
    /// Centre and radius of the box's projection, its speed along u, and the reach scaled
    /// by |u|.
    c: f64,
    r: f64,
    s: f64,
    reach: f64,
}

/// The times at which a moving interval is within reach of a fixed one along one axis.
struct Window {
    enter: f64,
    exit: f64,
}

impl Window {
    fn always() -> Self {
        Window {
            enter: 0.0,
            exit: f64::INFINITY,
        }
    }

    /// Narrows the window to the times when the box's projection on `u` (centre `c`,
    /// radius `r`, moving at `s` per unit time) is within `reach` of `[lo, hi]`. Returns
    /// false when no time is left.
    fn narrow(&mut self, c: f64, r: f64, s: f64, lo: f64, hi: f64, reach: f64) -> bool {
        // Within reach when lo - reach - r <= c + s t <= hi + reach + r.
        let (a, b) = (lo - reach - r - c, hi + reach + r - c);
        if s > 0.0 {
            self.enter = self.enter.max(a / s);
            self.exit = self.exit.min(b / s);
        } else if s < 0.0 {
            self.enter = self.enter.max(b / s);
            self.exit = self.exit.min(a / s);
        } else if a > 0.0 || b < 0.0 {
            return false;
        }
        self.enter <= self.exit
    }
}

impl SweptBox {
    fn new(pose: &Pose, vel: Vector, piece: &ConvexPiece, target: f64) -> Self {
        let posed = PosedBox::new(pose, piece);
        let reach = target + BOUND_SLACK;
        let axes = posed.axes;
        let fixed = std::array::from_fn(|k| {
            let u = if k < 3 {
                axes[k]
            } else {
                axes[k - 3].cross(vel)
            };
            let (c, r) = projection(&posed, u);
            Axis {
                u,
                u_abs: u.abs(),
                c,
                r,
                s: vel.dot(u),
                reach: reach * u.length(),
            }
        });
        SweptBox {
            posed,
            vel,
            reach,
            fixed,
        }
    }

    /// Narrows `w` along `u` against a fixed interval `[lo, hi]` on it.
    fn narrow(&self, w: &mut Window, u: Vector, lo: f64, hi: f64) -> bool {
        let (c, r) = projection(&self.posed, u);
        w.narrow(c, r, self.vel.dot(u), lo, hi, self.reach * u.length())
    }

    /// A lower bound of the time the box comes within the target of an axis-aligned box
    /// (`f64::MAX` if it never does or, by the world axes alone, not before `best`).
    fn time_to_aabb(&self, mins: Vector, maxs: Vector, best: f64) -> f64 {
        let mut w = Window::always();
        for k in 0..3 {
            let c = self.posed.centre[k];
            let r = self.posed.aligned_half[k];
            if !w.narrow(c, r, self.vel[k], mins[k], maxs[k], self.reach) {
                return f64::MAX;
            }
        }
        if w.enter >= best {
            return f64::MAX;
        }
        let (mid, ext) = (0.5 * (mins + maxs), 0.5 * (maxs - mins));
        for a in &self.fixed {
            let (m, e) = (mid.dot(a.u), ext.dot(a.u_abs));
            if !w.narrow(a.c, a.r, a.s, m - e, m + e, a.reach) {
                return f64::MAX;
            }
        }
        w.enter
    }

    /// A lower bound of the time the box comes within the target of a triangle (`f64::MAX`
    /// if it never does): the box axes, the triangle's normal, and the axes across the motion
    /// from the box and from the triangle's edges.
    fn time_to_triangle(&self, tri: &Triangle) -> f64 {
        let span = |u: Vector| {
            let (pa, pb, pc) = (tri.a.dot(u), tri.b.dot(u), tri.c.dot(u));
            (pa.min(pb).min(pc), pa.max(pb).max(pc))
        };
        let mut w = Window::always();
        for a in &self.fixed {
            let (lo, hi) = span(a.u);
            if !w.narrow(a.c, a.r, a.s, lo, hi, a.reach) {
                return f64::MAX;
            }
        }
        // Any axis bounds the distance from below, so a short or rounded one is still sound.
        let normal = (tri.b - tri.a).cross(tri.c - tri.a);
        let edges = [tri.b - tri.a, tri.c - tri.b, tri.a - tri.c].map(|e| e.cross(self.vel));
        for u in std::iter::once(normal).chain(edges) {
            let (lo, hi) = span(u);
            if !self.narrow(&mut w, u, lo, hi) {
                return f64::MAX;
            }
        }
        w.enter
    }
}

/// The projection of a posed box on `u`: centre and radius.
fn projection(posed: &PosedBox, u: Vector) -> (f64, f64) {
    let r = posed
        .axes
        .iter()
        .zip(posed.half)
        .map(|(a, h)| h * a.dot(u).abs())
        .sum();
    (posed.centre.dot(u), r)
}

/// The time (at most `options.max_time_of_impact`) at which `piece`, posed at `pose` in the
/// mesh's frame and moving at `vel`, first comes within `options.target_distance` of `mesh`;
/// `None` if it does not. The same time as parry's `cast_shapes` of the piece against the mesh.
pub(crate) fn mesh_cast(
    mesh: &TriMesh,
    pose: &Pose,
    vel: Vector,
    piece: &ConvexPiece,
    options: ShapeCastOptions,
) -> Option<f64> {
    let swept = SweptBox::new(pose, vel, piece, options.target_distance);
    let shape = piece.shape();
    // The pose and velocity of the piece relative to the mesh exactly as parry's cast of the
    // piece against the mesh derives them (to the last bit), so each triangle's time is its.
    let pos12 = pose.inv_mul(&Pose::IDENTITY);
    let vel12 = pose.rotation.inverse() * (Vector::ZERO - vel);
    let (pose, vel) = (pos12.inverse(), -(pos12.rotation.inverse() * vel12));
    // In time: a node or triangle is skipped once its bound is within this of the best.
    let speed = vel.length();
    let tie = if speed > 0.0 { TIE / speed } else { 0.0 };
    let best = mesh.bvh().find_best(
        options.max_time_of_impact,
        |node: &BvhNode, best| swept.time_to_aabb(node.mins(), node.maxs(), best - tie) + tie,
        |id, best| {
            let tri = mesh.triangle(id);
            if swept.time_to_triangle(&tri) + tie >= best {
                return None;
            }
            // As parry's composite cast: the triangle first, the piece moving relative to it.
            DefaultQueryDispatcher
                .cast_shapes(&pose, vel, &tri, shape, options)
                .ok()?
                .map(|hit| hit.time_of_impact)
        },
    );
    best.map(|(_, t)| t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grasp::geometry::tests::{
        curved_and_boxy, parrys_cast, pieces_of_every_kind, random_pose,
    };
    use crate::grasp::geometry::trimesh;
    use nalgebra::{Isometry3, UnitQuaternion, Vector3};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The pruned sweep gives parry's own composite cast's time (to within [`TIE`], on nearly
    /// every sweep to the last bit), or misses where it misses, for pieces of every kind
    /// started at random around a curved and a boxy mesh, moving in random directions with
    /// random target distances and ranges; starts that already overlap give 0 as parry does.
    /// A box descending square onto the boxy mesh's flat top (hundreds of triangles at the
    /// same time) meets it where parry does.
    #[test]
    fn mesh_cast_is_parrys_cast() {
        let pieces = pieces_of_every_kind();
        let shapes = curved_and_boxy();
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let (mut hits, mut misses, mut starts_touching, mut same_bits) = (0, 0, 0, 0);
        for sq in &shapes {
            let m = sq.tessellate(40).unwrap();
            let mesh = trimesh(&m.vertices, &m.faces, true).unwrap();
            for piece in &pieces {
                for _ in 0..400 {
                    let (centre, pose) = random_pose(&mut rng, [0.12, 0.12, 0.14]);
                    // Mostly towards the mesh, sometimes anywhere.
                    let aim = Vector3::new(
                        rng.random_range(-0.05..0.05),
                        rng.random_range(-0.05..0.05),
                        rng.random_range(-0.05..0.05),
                    ) - if rng.random_bool(0.8) {
                        centre
                    } else {
                        -centre
                    };
                    let dir = aim.normalize();
                    let vel = Vector::new(dir.x, dir.y, dir.z) * rng.random_range(0.5..2.0);
                    let options = ShapeCastOptions {
                        max_time_of_impact: rng.random_range(0.01..0.3),
                        target_distance: rng.random_range(0.0..0.01),
                        stop_at_penetration: true,
                        compute_impact_geometry_on_penetration: false,
                    };
                    let ours = mesh_cast(&mesh, &pose, vel, piece, options);
                    let theirs = parrys_cast(&pose, vel, piece, &mesh, options);
                    match (ours, theirs) {
                        (Some(a), Some(b)) => {
                            assert!((a - b).abs() * vel.length() <= TIE, "{a} vs {b}");
                            same_bits += usize::from(a.to_bits() == b.to_bits());
                        }
                        (None, None) => same_bits += 1,
                        _ => panic!("{ours:?} vs {theirs:?}"),
                    }
                    match ours {
                        Some(0.0) => starts_touching += 1,
                        Some(_) => hits += 1,
                        None => misses += 1,
                    }
                }
            }
        }
        // Every kind of answer was exercised.
        assert!(
            hits > 300 && misses > 300 && starts_touching > 50,
            "{hits} hits, {misses} misses, {starts_touching} starting in touch"
        );
        assert!(same_bits * 100 >= 99 * (hits + misses + starts_touching));
        // Square onto a flat face, at several turns about the motion.
        let m = shapes[1].tessellate(80).unwrap();
        let mesh = trimesh(&m.vertices, &m.faces, true).unwrap();
        let options = ShapeCastOptions {
            max_time_of_impact: 1.0,
            target_distance: 5e-5,
            stop_at_penetration: true,
            compute_impact_geometry_on_penetration: false,
        };
        for yaw in [0.0, 0.4, 0.8] {
            let turn = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw);
            let pose = Isometry3::from_parts(Vector3::new(0.0, 0.0, 0.2).into(), turn);
            let pose = crate::geometry::glam::to_pose(&pose);
            let vel = Vector::new(0.0, 0.0, -1.0);
            let ours = mesh_cast(&mesh, &pose, vel, &pieces[0], options).unwrap();
            let theirs = parry::query::cast_shapes(
                &pose,
                vel,
                pieces[0].shape(),
                &Pose::IDENTITY,
                Vector::ZERO,
                &mesh,
                options,
            )
            .unwrap()
            .unwrap()
            .time_of_impact;
            assert!((ours - theirs).abs() <= TIE, "{ours} vs {theirs}");
        }
    }
}
