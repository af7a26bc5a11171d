//! Parallel-jaw grippers: a closing DOF that drives exactly two prismatic fingers with the same
//! ratio along antiparallel axes (the Franka Hand, the Robotiq 2F-85, a URDF `<mimic>` pair).
//!
//! The fingers close one by one until each touches the object or reaches its limit; then the hand
//! centres: the palm slides along the closing axis by half the fingers' difference and both
//! fingers take the mean value. The fingers stay exactly where they closed, now symmetric about
//! the palm — what the mechanically coupled jaws of a real gripper reach when the object (or a
//! compliant wrist) gives way. Where the slid palm would hit the object or an obstacle, the jaws
//! close coupled instead and stop at the first contact.

use nalgebra::{Isometry3, Translation3, Vector3};

use crate::hand::{HandModel, JointKind};

/// Relative difference of the two finger ratios, and of the axes from antiparallel, still taken
/// as a parallel jaw.
const JAW_TOLERANCE: f64 = 1e-9;

/// The two fingers of a parallel-jaw DOF.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParallelJaw {
    /// The DOF that closes the jaws.
    pub dof: usize,
    /// The fingers' prismatic joints.
    pub joints: [usize; 2],
}

impl ParallelJaw {
    /// The parallel jaw closed by DOF `d` of `hand`, if it is one; the axes are compared at
    /// the joint values `q`.
    pub fn of(hand: &HandModel, d: usize, q: &[f64]) -> Option<ParallelJaw> {
        let dof = hand.dofs().get(d)?;
        let [(j1, r1), (j2, r2)] = dof.joints[..] else {
            return None;
        };
        let (a, b) = (&hand.joints()[j1], &hand.joints()[j2]);
        if a.kind != JointKind::Prismatic || b.kind != JointKind::Prismatic {
            return None;
        }
        if (r1 - r2).abs() > JAW_TOLERANCE * r1.abs().max(r2.abs()) {
            return None;
        }
        // One finger must not carry the other.
        if hand.descendants(a.child).any(|l| l == b.child)
            || hand.descendants(b.child).any(|l| l == a.child)
        {
            return None;
        }
        let jaw = ParallelJaw {
            dof: d,
            joints: [j1, j2],
        };
        let poses = hand.link_poses_from_joints(&Isometry3::identity(), q);
        let (ua, ub) = (
            jaw.sliding_axis(hand, &poses, 0),
            jaw.sliding_axis(hand, &poses, 1),
        );
        (ua.dot(&ub) < -1.0 + JAW_TOLERANCE).then_some(jaw)
    }

    /// The direction finger `k` (0 or 1) slides in, in the frame of the link `poses`: the
    /// first finger's is the jaw's closing axis.
    pub fn sliding_axis(
        &self,
        hand: &HandModel,
        poses: &[Isometry3<f64>],
        k: usize,
    ) -> Vector3<f64> {
        let joint = &hand.joints()[self.joints[k]];
        poses[joint.child].rotation * joint.axis.into_inner()
    }

    /// The links the two fingers carry.
    pub fn finger_links(&self, hand: &HandModel) -> Vec<usize> {
        self.joints
            .iter()
            .flat_map(|&j| hand.descendants(hand.joints()[j].child))
            .collect()
    }

    /// The centred hand: the palm slid along the closing axis and both fingers at their mean
    /// DOF value, every finger link where it was at (`palm`, `q`).
    pub fn centre(
        &self,
        hand: &HandModel,
        palm: &Isometry3<f64>,
        q: &[f64],
    ) -> (Isometry3<f64>, Vec<f64>) {
        let dof = &hand.dofs()[self.dof];
        let value = |k: usize| (q[dof.joints[k].0] - dof.offsets[k]) / dof.joints[k].1;
        let mean = 0.5 * (value(0) + value(1));
        let mut centred = q.to_vec();
        for k in 0..2 {
            centred[dof.joints[k].0] = dof.joints[k].1 * mean + dof.offsets[k];
        }
        let poses = hand.link_poses_from_joints(palm, q);
        let axis = self.sliding_axis(hand, &poses, 0);
        let slide = axis * (q[self.joints[0]] - centred[self.joints[0]]);
        (Translation3::from(slide) * palm, centred)
    }
}
