//! Small geometric building blocks shared by the pipeline stages: point-cloud validation,
//! principal axes, a k-d tree, farthest-point subsampling, and the
//! nalgebra/glam conversions at the parry and rapier boundary.

mod cloud;
mod farthest_split;
mod farthest_tree;
mod free_space;
pub mod glam;
mod kdtree;
mod sampling;
mod surface_draws;

pub use cloud::{
    is_flat, principal_axes, validate_cloud, CloudStats, PrincipalAxes, Spread, DEGENERATE_RATIO,
};
pub use free_space::FreeSpace;
pub use kdtree::KdTree;
pub use sampling::{
    check_sample_budget, farthest_point_sampling, StopRule, DEFAULT_SURFACE_SAMPLES,
    DRAWS_PER_SAMPLE, MAX_SURFACE_SAMPLES,
};
pub use surface_draws::{even_surface_samples, SurfaceDraws};

use nalgebra::{Isometry3, Matrix3, Matrix4, Rotation3, Translation3, UnitQuaternion};

/// Largest deviation from orthonormality accepted in a pose's rotation block.
pub const ROTATION_TOLERANCE: f64 = 1e-6;

/// A rigid transform from a 4×4 homogeneous matrix, or `None` if it is not one (non-finite,
/// rotation block not orthonormal within [`ROTATION_TOLERANCE`] or a reflection, last row not
/// `[0, 0, 0, 1]`).
pub fn isometry_from_matrix(m: &Matrix4<f64>) -> Option<Isometry3<f64>> {
    let r: Matrix3<f64> = m.fixed_view::<3, 3>(0, 0).into_owned();
    let ok = m.iter().all(|v| v.is_finite())
        && (r.transpose() * r - Matrix3::identity()).abs().max() <= ROTATION_TOLERANCE
        && r.determinant() > 0.0
        && (m[(3, 0)].abs() + m[(3, 1)].abs() + m[(3, 2)].abs()) < ROTATION_TOLERANCE
        && (m[(3, 3)] - 1.0).abs() < ROTATION_TOLERANCE;
    ok.then(|| {
        let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
        Isometry3::from_parts(Translation3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]), rotation)
    })
}
