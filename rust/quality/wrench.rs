//! Contact wrenches: point contacts with a linearised Coulomb cone (GraspIt!'s 8 edges by
//! default), optionally soft-finger torsion, torques about the centre over the max radius.

use nalgebra::{SVector, Vector3};

pub(crate) type Wrench = SVector<f64, 6>;

/// A tangent basis (t1, t2) of the plane normal to `n`, phased so that it moves rigidly with
/// the grasp: t1 follows the first of `references` (lever arm, then the direction to the
/// farthest other contact) that is not along the normal, projected on the tangent plane, and a
/// fixed axis only when none is. Rotating contacts and centre together rotates the cone edges
/// with them, so ε does not depend on the frame.
pub(crate) fn tangent_basis(
    n: &Vector3<f64>,
    references: &[Vector3<f64>],
) -> (Vector3<f64>, Vector3<f64>) {
    let along = |r: &Vector3<f64>| r - n * n.dot(r);
    let t1 = references
        .iter()
        .map(|r| (along(r), r.norm()))
        .find(|(t, len)| t.norm() > 1e-9 * len.max(1e-300))
        .map(|(t, _)| t)
        .unwrap_or_else(|| {
            let axis = if n.x.abs() < 0.9 {
                Vector3::x()
            } else {
                Vector3::y()
            };
            along(&axis)
        });
    let t1 = t1.normalize();
    (t1, n.cross(&t1))
}

/// The edge wrenches of one contact: force = n + μ(cos θk t1 + sin θk t2) for θk = 2πk/m
/// (unit normal force), torque = (p − c) × force / max_radius; with torsion γ each edge is
/// paired with ±γμ·n of torque about the normal (a linearised soft-finger limit surface).
#[allow(clippy::too_many_arguments)]
pub(crate) fn contact_wrenches(
    point: &Vector3<f64>,
    normal: &Vector3<f64>,
    centre: &Vector3<f64>,
    farthest_other: Option<&Vector3<f64>>,
    max_radius: f64,
    friction: f64,
    edges: usize,
    torsion: f64,
    gravity: &Vector3<f64>,
    out: &mut Vec<Wrench>,
) {
    let n = normal.normalize();
    let arm = point - centre;
    let mut references = vec![arm];
    if let Some(q) = farthest_other {
        references.push(q - point);
    }
    let (t1, t2) = tangent_basis(&n, &references);
    for k in 0..edges {
        let theta = 2.0 * std::f64::consts::PI * k as f64 / edges as f64;
        let force = n + (t1 * theta.cos() + t2 * theta.sin()) * friction + gravity;
        let torque = arm.cross(&force) / max_radius;
        if torsion > 0.0 {
            for s in [-1.0, 1.0] {
                let twist = torque + n * (s * torsion * friction / max_radius);
                out.push(Wrench::from_iterator(
                    force.iter().chain(twist.iter()).copied(),
                ));
            }
        } else {
            out.push(Wrench::from_iterator(
                force.iter().chain(torque.iter()).copied(),
            ));
        }
    }
}
