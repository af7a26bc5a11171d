//! The approach: the open hand moves palm first along its approach axis until the first
//! contact, by exact sweeps.

use nalgebra::{Isometry3, Vector3};
use parry::math::Pose;
use parry::query::ShapeCastOptions;
use rapier3d_f64::parry;

use super::geometry::{ConvexPiece, HandGeometry, Obstacle, Scene};
use super::sweep::mesh_cast;
use crate::geometry::glam::to_pose;

/// How far the hand at `poses` can move along `dir` before some piece comes within `target`
/// of the object or an obstacle (at most `max_travel`).
pub(super) fn approach_travel(
    geometry: &HandGeometry,
    scene: &Scene,
    poses: &[Isometry3<f64>],
    dir: &Vector3<f64>,
    target: f64,
    max_travel: f64,
) -> f64 {
    let vel = parry::math::Vector::new(dir.x, dir.y, dir.z);
    let options = ShapeCastOptions {
        max_time_of_impact: max_travel,
        target_distance: target,
        stop_at_penetration: true,
        compute_impact_geometry_on_penetration: false,
    };
    let mut travel = max_travel;
    // Obstacles first (planes in closed form), then the object: every piece swept against
    // the object's outer bound (cheap), and the exact mesh sweeps in order of those lower
    // bounds, each starting just short of where its bound is hit and stopping at the best hit
    // so far, so most pieces need no exact sweep at all.
    let mut pieces: Vec<(f64, Pose, &ConvexPiece)> = Vec::new();
    for (l, pose) in poses.iter().enumerate() {
        for (local, piece) in &geometry.pieces[l] {
            let p = to_pose(&(pose * local));
            for ob in &scene.obstacles {
                match ob {
                    Obstacle::Mesh { mesh, .. } => {
                        if let Some(t) = mesh_cast(mesh, &p, vel, piece, options) {
                            travel = travel.min(t);
                        }
                    }
                    Obstacle::Plane { normal, .. } => {
                        let n = normal.normalize();
                        let closing = -n.dot(dir);
                        if closing > 0.0 {
                            let gap = Scene::gap_to(ob, &p, piece);
                            travel = travel.min(((gap - target) / closing).max(0.0));
                        }
                    }
                }
            }
            if let Some(t) = scene.hull_cast(&p, vel, piece, options) {
                pieces.push(((t - 2.0 * target).max(0.0), p, piece));
            }
        }
    }
    pieces.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (skip, p, piece) in pieces {
        if skip >= travel {
            break;
        }
        let ahead = Pose::from_parts(p.translation + vel * skip, p.rotation);
        let hit = mesh_cast(
            &scene.object,
            &ahead,
            vel,
            piece,
            ShapeCastOptions {
                max_time_of_impact: travel - skip,
                ..options
            },
        );
        if let Some(t) = hit {
            travel = travel.min(skip + t);
        }
    }
    travel.max(0.0)
}
