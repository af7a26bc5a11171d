//! Candidate grasps on superquadrics (paper §III) and their parallel evaluation on the mesh.
//!
//! Approach points lie on the superquadric surface about `spacing` apart; the hand starts a
//! standoff off the surface and approaches palm first along the inward normal; its thumb is
//! aligned with the cross product of the approach vector and each principal axis of the
//! superquadric (3 orientations per point).

use nalgebra::{Isometry3, Matrix3, Point3, Rotation3, Translation3, UnitQuaternion, Vector3};
use rayon::prelude::*;

use crate::error::{input_err, Result};
use crate::grasp::{
    simulate_grasp, trimesh, GraspOutcome, GraspStatus, HandGeometry, Obstacle, Scene,
    SimulateOptions,
};
use crate::hand::HandModel;
use crate::superquadric::Superquadric;

/// GraspIt!'s primitive planner starts candidates 80 mm off the primitive surface.
pub const DEFAULT_STANDOFF: f64 = 0.08;
/// The paper's approach-point spacing: about one inch.
pub const DEFAULT_SPACING: f64 = 0.0254;

/// The palm rotation that maps the palm-frame `approach` and `thumb` axes onto the world
/// directions `a` and `t` (both unit, `t` ⟂ `a`).
fn palm_rotation(
    approach: &Vector3<f64>,
    thumb: &Vector3<f64>,
    a: &Vector3<f64>,
    t: &Vector3<f64>,
) -> UnitQuaternion<f64> {
    let zp = approach.normalize();
    let yp = (thumb - zp * zp.dot(thumb)).normalize();
    let xp = yp.cross(&zp);
    let xw = t.cross(a);
    let palm = Matrix3::from_columns(&[xp, yp, zp]);
    let world = Matrix3::from_columns(&[xw, *t, *a]);
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(
        world * palm.transpose(),
    ))
}

/// Palm poses of the candidates on one superquadric, with the index of the approach point each
/// came from.
pub fn superquadric_candidates(
    sq: &Superquadric,
    spacing: f64,
    standoff: f64,
    approach: &Vector3<f64>,
    thumb: &Vector3<f64>,
) -> Result<Vec<Isometry3<f64>>> {
    if !(standoff.is_finite() && standoff >= 0.0) {
        return Err(input_err!("standoff must be non-negative, got {standoff}"));
    }
    let (points, normals) = sq.sample_surface(spacing)?;
    let axes: Vec<Vector3<f64>> = (0..3)
        .map(|k| sq.pose().rotation * Vector3::ith(k, 1.0))
        .collect();
    Ok(surface_candidates(
        &points, &normals, &axes, standoff, approach, thumb,
    ))
}

/// Candidates from surface points and outward normals: start `standoff` outside, approach along
/// −normal, thumb along approach × each of `axes`.
pub fn surface_candidates(
    points: &[Point3<f64>],
    normals: &[Vector3<f64>],
    axes: &[Vector3<f64>],
    standoff: f64,
    approach: &Vector3<f64>,
    thumb: &Vector3<f64>,
) -> Vec<Isometry3<f64>> {
    let mut out = Vec::with_capacity(points.len() * axes.len());
    for (p, n) in points.iter().zip(normals) {
        let a = -n.normalize();
        for e in axes {
            let t = a.cross(e);
            if t.norm() < 1e-6 {
                continue;
            }
            let rot = palm_rotation(approach, thumb, &a, &t.normalize());
            out.push(Isometry3::from_parts(
                Translation3::from(p.coords - a * standoff),
                rot,
            ));
        }
    }
    out
}

/// Simulates every candidate (in parallel; results in candidate order, independent of the
/// number of threads).
pub fn evaluate_candidates(
    hand: &HandModel,
    geometry: &HandGeometry,
    scene: &Scene,
    poses: &[Isometry3<f64>],
    preshape: &[f64],
    approach: &Vector3<f64>,
    opts: &SimulateOptions,
) -> Vec<Result<GraspOutcome>> {
    poses
        .par_iter()
        .map(|pose| simulate_grasp(hand, geometry, scene, pose, preshape, approach, opts))
        .collect()
}

/// Segments around a superquadric's tessellation for screening: about 2 300 triangles, within
/// 0.5 % of the surface on the decomposition's shapes and cheap to query.
pub const SCREEN_SEGMENTS: usize = 48;

/// Screens the candidates of one superquadric: simulates each on the superquadric itself (with
/// the scene's obstacles) and keeps those whose ε there reaches `stable`. What survives samples
/// the paper's grasp subspace G — the union of the nodes' stable grasps — instead of the
/// superset the approach heuristic produces (paper §III-A). Scored on ε only (no volume), with
/// the torque reference of `opts` — the whole object's centre and radius, as on the mesh: a
/// grasp of one part must resist torques about the object's centre of mass, and measured
/// about the part's own centre twice as many drill candidates passed the screen while fewer
/// of them were stable on the mesh. Returns one flag per candidate, in order, independent of
/// the number of threads.
#[allow(clippy::too_many_arguments)]
pub fn screen_candidates(
    hand: &HandModel,
    geometry: &HandGeometry,
    sq: &Superquadric,
    obstacles: &[Obstacle],
    poses: &[Isometry3<f64>],
    preshape: &[f64],
    approach: &Vector3<f64>,
    opts: &SimulateOptions,
    stable: f64,
) -> Result<Vec<bool>> {
    if !stable.is_finite() {
        return Err(input_err!(
            "the screening threshold must be finite, got {stable}"
        ));
    }
    let shape = sq.tessellate(SCREEN_SEGMENTS)?;
    let scene = Scene::new(
        trimesh(&shape.vertices, &shape.faces, true)?,
        obstacles.to_vec(),
        true,
    );
    let opts = SimulateOptions {
        score: true,
        volume: false,
        ..opts.clone()
    };
    evaluate_candidates(hand, geometry, &scene, poses, preshape, approach, &opts)
        .into_iter()
        .map(|out| {
            let out = out?;
            Ok(out.status == GraspStatus::Ok && out.quality.is_some_and(|q| q.epsilon >= stable))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn palm_axes_land_on_the_requested_directions() {
        let approach = Vector3::z();
        let thumb = Vector3::y();
        let a = Vector3::new(1.0, 2.0, -0.5).normalize();
        let t = a.cross(&Vector3::x()).normalize();
        let r = palm_rotation(&approach, &thumb, &a, &t);
        assert!((r * approach - a).norm() < 1e-12);
        assert!((r * thumb - t).norm() < 1e-12);
    }

    #[test]
    fn three_orientations_per_point_facing_the_surface() {
        let sq = Superquadric::new([0.05, 0.04, 0.06], [1.0, 1.0], Isometry3::identity()).unwrap();
        let poses = superquadric_candidates(&sq, 0.03, 0.08, &Vector3::z(), &Vector3::y()).unwrap();
        assert!(poses.len() > 10);
        for pose in &poses {
            // 8 cm out, looking at the centre-ish: the approach axis points inwards.
            let a = pose.rotation * Vector3::z();
            let p = pose.translation.vector;
            assert!(a.dot(&-p) > 0.0);
        }
    }
}
