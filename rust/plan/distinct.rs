//! Distinct grasps: the best grasps that a person would tell apart, as the paper's figures show
//! them and as refinement picks its seeds.

use nalgebra::{Isometry3, Vector3};

use crate::error::{input_err, non_negative, Result};

/// Two grasps look alike when their palms are closer than this (m) ...
pub const DISTINCT_POSITION: f64 = 0.02;
/// ... and their approach directions differ by less than this (rad, 20°).
pub const DISTINCT_ANGLE: f64 = 0.349_065_850_398_865_9;

/// Indices of the first `k` poses (taken in the given order, best first) that are distinct: a
/// pose is skipped when an earlier chosen one has its palm within `position` (m) and its
/// posed `approach` axis (palm frame) within `angle` (rad).
pub fn distinct(
    poses: &[Isometry3<f64>],
    approach: &Vector3<f64>,
    k: usize,
    position: f64,
    angle: f64,
) -> Result<Vec<usize>> {
    non_negative("position", position)?;
    non_negative("angle", angle)?;
    let a = approach
        .try_normalize(1e-12)
        .ok_or_else(|| input_err!("the approach axis must not be zero"))?;
    let mut chosen: Vec<usize> = Vec::new();
    let axis = |p: &Isometry3<f64>| p.rotation * a;
    for (i, p) in poses.iter().enumerate() {
        if chosen.len() >= k {
            break;
        }
        let (t, u) = (p.translation.vector, axis(p));
        let alike = chosen.iter().any(|&c| {
            let q = &poses[c];
            (t - q.translation.vector).norm() <= position
                && u.dot(&axis(q)).clamp(-1.0, 1.0).acos() <= angle
        });
        if !alike {
            chosen.push(i);
        }
    }
    Ok(chosen)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    fn at(x: f64, turn: f64) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(x, 0.0, 0.0),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), turn),
        )
    }

    #[test]
    fn near_poses_with_near_approaches_are_one_grasp() {
        let poses = [
            at(0.0, 0.0),
            at(0.01, 0.1),  // close and nearly parallel: skipped
            at(0.01, 0.6),  // close but turned 34°: kept
            at(0.05, 0.0),  // far: kept
            at(0.051, 0.0), // close to the last one: skipped
        ];
        let z = Vector3::z();
        let all = distinct(&poses, &z, 10, DISTINCT_POSITION, DISTINCT_ANGLE).unwrap();
        assert_eq!(all, vec![0, 2, 3]);
        assert_eq!(
            distinct(&poses, &z, 2, DISTINCT_POSITION, DISTINCT_ANGLE).unwrap(),
            vec![0, 2]
        );
        assert!(distinct(&poses, &z, 0, 0.02, 0.3).unwrap().is_empty());
        assert!(distinct(&poses, &Vector3::zeros(), 1, 0.02, 0.3).is_err());
        assert!(distinct(&poses, &z, 1, f64::NAN, 0.3).is_err());
    }
}
