//! Dynamic validation: a rapier shake test for a planned grasp.
//!
//! A static ε says the contacts could resist wrenches; this checks that the fingers keep an
//! object that has mass while the hand moves. The palm is a kinematic body at the grasp pose,
//! the fingers dynamic links of the hand's multibody with force-limited position motors that
//! squeeze a little past the grasp's joint angles, the object a dynamic body with a convex
//! decomposition of the mesh and the mass properties of the mesh. Phases:
//!
//! 1. **squeeze** ([`ShakeOptions::squeeze_time`], no gravity): the motors settle the contacts;
//! 2. **gravity** ([`ShakeOptions::gravity_time`]): gravity on, palm still;
//! 3. **shake**: the palm moves ±[`ShakeOptions::shake_amplitude`] along the object-frame x,
//!    y and z axes in turn, one sine cycle each at [`ShakeOptions::shake_frequency`], then turns
//!    ±[`ShakeOptions::shake_rotation`] about a seeded random axis through the palm origin, one
//!    cycle.
//!
//! The object is **held** when its centre of mass stays within
//! [`ShakeOptions::slip_tolerance`] of where it started in the palm frame and its orientation
//! relative to the palm within [`ShakeOptions::rotation_tolerance`], throughout.

mod object;

use nalgebra::{Isometry3, Point3, Translation3, Unit, UnitQuaternion, Vector3};
use rapier3d_f64::dynamics::{
    FixedJointBuilder, JointAxis, MassProperties, MotorModel, RigidBodyBuilder,
};
use rapier3d_f64::geometry::{
    ColliderBuilder, Group, InteractionGroups, InteractionTestMode, SharedShape,
};
use rapier3d_f64::parry::math::Vector;
use rapier3d_f64::pipeline::PhysicsWorld;

use crate::error::{input_err, Result};
use crate::geometry::glam::{from_pose, to_glam, to_pose};
use crate::grasp::{ConvexPiece, HandGeometry};
use crate::hand::{insert_hand, HandModel, JointKind};
pub use object::{DynamicObject, DECOMPOSITION_RESOLUTION, MAX_CONVEX_PIECES};

/// Density of the finger links (kg/m³): solid plastic. The Barrett's hull pieces then weigh
/// about 0.05 kg per finger link, the order of the real hand (1.18 kg with its palm).
pub const LINK_DENSITY: f64 = 1000.0;
/// Motor damping as a time constant (s): damping = this × stiffness. The torque limit, not the
/// gain, sets how hard a finger presses.
pub const MOTOR_DAMPING_TIME: f64 = 0.02;
/// Joints that hold a preshape (the Barrett spread is a non-backdrivable worm drive) get this
/// many times the closing torque.
pub const HOLD_TORQUE_FACTOR: f64 = 10.0;

/// rapier's length unit for a hand-sized scene (10 cm): the allowed penetration and the contact
/// prediction distance shrink with it from their metre-scale defaults.
pub const LENGTH_UNIT: f64 = 0.1;
/// Solver iterations per step (rapier's default is 4): stiff finger motors against a light
/// object need a few more to converge.
pub const SOLVER_ITERATIONS: usize = 4;

const HAND_GROUP: Group = Group::GROUP_1;
const OBJECT_GROUP: Group = Group::GROUP_2;

/// Knobs of the shake test; the defaults are the documented test.
#[derive(Debug, Clone)]
pub struct ShakeOptions {
    /// Object mass (kg), spread uniformly over its volume.
    pub mass: f64,
    /// Coulomb friction between fingers and object.
    pub friction: f64,
    /// Integration step (s); 1/240 s or finer.
    pub timestep: f64,
    pub squeeze_time: f64,
    pub gravity_time: f64,
    /// Gravity in the object frame (m/s²).
    pub gravity: Vector3<f64>,
    /// How far past its grasp angle each closing joint's motor aims (rad).
    pub squeeze_overshoot: f64,
    pub shake_amplitude: f64,
    pub shake_frequency: f64,
    /// Amplitude of the rotational shake (rad).
    pub shake_rotation: f64,
    pub slip_tolerance: f64,
    pub rotation_tolerance: f64,
    /// Seeds the axis of the rotational shake.
    pub seed: u64,
}

impl Default for ShakeOptions {
    fn default() -> Self {
        ShakeOptions {
            mass: 0.2,
            friction: 1.0,
            timestep: 1.0 / 240.0,
            squeeze_time: 0.25,
            gravity_time: 0.5,
            gravity: Vector3::new(0.0, 0.0, -9.81),
            squeeze_overshoot: 0.1,
            shake_amplitude: 0.02,
            shake_frequency: 2.0,
            shake_rotation: 0.25,
            slip_tolerance: 0.02,
            rotation_tolerance: 0.35,
            seed: 0,
        }
    }
}

impl ShakeOptions {
    fn check(&self) -> Result<()> {
        let positive = [
            ("mass", self.mass),
            ("timestep", self.timestep),
            ("shake frequency", self.shake_frequency),
            ("slip tolerance", self.slip_tolerance),
            ("rotation tolerance", self.rotation_tolerance),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(input_err!("{name} must be positive and finite, got {v}"));
            }
        }
        let non_negative = [
            ("friction", self.friction),
            ("squeeze time", self.squeeze_time),
            ("gravity time", self.gravity_time),
            ("squeeze overshoot", self.squeeze_overshoot),
            ("shake amplitude", self.shake_amplitude),
            ("shake rotation", self.shake_rotation),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(input_err!(
                    "{name} must be non-negative and finite, got {v}"
                ));
            }
        }
        if self.timestep > 1.0 / 240.0 + 1e-12 {
            return Err(input_err!(
                "timestep must be 1/240 s or finer, got {}",
                self.timestep
            ));
        }
        if !self.gravity.iter().all(|g| g.is_finite()) {
            return Err(input_err!("gravity must be finite"));
        }
        Ok(())
    }

    /// Duration of the shake phase: three translation cycles and one rotation cycle.
    fn shake_time(&self) -> f64 {
        4.0 / self.shake_frequency
    }
}

/// Phase of the shake test.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    Squeeze,
    Gravity,
    Shake,
}

impl Phase {
    pub fn as_str(&self) -> &'static str {
        match self {
            Phase::Squeeze => "squeeze",
            Phase::Gravity => "gravity",
            Phase::Shake => "shake",
        }
    }
}

/// Outcome of a shake test.
#[derive(Debug, Clone, PartialEq)]
pub struct ShakeResult {
    pub held: bool,
    /// Largest displacement of the object's centre of mass in the palm frame (m).
    pub slip: f64,
    /// Largest rotation of the object relative to the palm (rad).
    pub rotation: f64,
    /// Simulated time until the object left the tolerance (the whole test when held), s.
    pub time_held: f64,
    /// Phase in which the object was lost, if it was.
    pub lost_in: Option<Phase>,
    /// Length of the whole test (s).
    pub duration: f64,
}

/// SplitMix64: the seeded axis of the rotational shake.
fn splitmix(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

fn random_axis(seed: u64) -> Unit<Vector3<f64>> {
    let mut state = seed;
    loop {
        let v = Vector3::from_fn(|_, _| 2.0 * splitmix(&mut state) - 1.0);
        let n = v.norm();
        if n > 1e-3 && n <= 1.0 {
            return Unit::new_unchecked(v / n);
        }
    }
}

fn piece_shape(piece: &ConvexPiece) -> SharedShape {
    match piece {
        ConvexPiece::Polyhedron(p) => SharedShape::new(p.clone()),
        ConvexPiece::Cuboid(c) => SharedShape::new(*c),
        ConvexPiece::Ball(b) => SharedShape::ball(b.radius),
    }
}

/// Palm pose `t` seconds into the shake phase, for the grasp pose `palm`.
fn shaken_palm(
    palm: &Isometry3<f64>,
    t: f64,
    axis: &Unit<Vector3<f64>>,
    o: &ShakeOptions,
) -> Isometry3<f64> {
    let period = 1.0 / o.shake_frequency;
    let cycle = ((t / period).floor() as usize).min(3);
    let s = (2.0 * std::f64::consts::PI * (t - cycle as f64 * period) / period).sin();
    if cycle < 3 {
        let mut d = Vector3::zeros();
        d[cycle] = o.shake_amplitude * s;
        Translation3::from(d) * palm
    } else {
        let turn = UnitQuaternion::from_axis_angle(axis, o.shake_rotation * s);
        let origin = palm.translation.vector;
        Translation3::from(origin) * turn * Translation3::from(-origin) * palm
    }
}

/// Torque limit of each joint: its DOF's fingertip force times the reach of the links the
/// joint moves, measured from the joint axis at the grasp pose.
fn torque_limits(hand: &HandModel, geometry: &HandGeometry, poses: &[Isometry3<f64>]) -> Vec<f64> {
    (0..hand.joints().len())
        .map(|j| {
            let Some((d, _)) = hand.driver(j) else {
                return 0.0;
            };
            let dof = &hand.dofs()[d];
            let joint = &hand.joints()[j];
            let axis_point = poses[joint.child].translation.vector;
            let axis = poses[joint.child].rotation * joint.axis.into_inner();
            let mut reach = 1e-3_f64;
            for l in hand.descendants(joint.child) {
                for (local, piece) in &geometry.pieces[l] {
                    let pose = poses[l] * local;
                    for p in piece.probe_points() {
                        let r = (pose * Point3::new(p.x, p.y, p.z)).coords - axis_point;
                        reach = reach.max((r - axis * axis.dot(&r)).norm());
                    }
                }
            }
            let factor = if dof.closes { 1.0 } else { HOLD_TORQUE_FACTOR };
            factor * dof.force * reach
        })
        .collect()
}

/// Runs the shake test for a grasp: palm at `palm`, hand joints at `joints` (the simulated
/// grasp's joint values), object in its own frame.
pub fn validate_grasp(
    hand: &HandModel,
    geometry: &HandGeometry,
    object: &DynamicObject,
    palm: &Isometry3<f64>,
    joints: &[f64],
    opts: &ShakeOptions,
) -> Result<ShakeResult> {
    opts.check()?;
    if joints.len() != hand.joints().len() || joints.iter().any(|q| !q.is_finite()) {
        return Err(input_err!(
            "{} finite joint values needed, got {}",
            hand.joints().len(),
            joints.len()
        ));
    }
    if geometry.pieces.len() != hand.links().len() {
        return Err(input_err!(
            "hand geometry has {} links, the hand {}",
            geometry.pieces.len(),
            hand.links().len()
        ));
    }
    let link_poses = hand.link_poses_from_joints(palm, joints);
    let torque = torque_limits(hand, geometry, &link_poses);

    let mut world = PhysicsWorld::new();
    world.gravity = to_glam(&Vector3::zeros());
    world.integration_parameters.dt = opts.timestep;
    // Hand-sized scene: rapier's error and prediction distances scale with the length unit.
    world.integration_parameters.length_unit = LENGTH_UNIT;
    world.integration_parameters.num_solver_iterations = SOLVER_ITERATIONS;
    // No CCD: the palm moves at most ~1 mm per step (±2 cm at 2 Hz), far below the size of
    // any piece, and rapier's automatic CCD of "fast" bodies costs more than the whole step.
    world.integration_parameters.max_ccd_substeps = 0;
    let hand_groups = InteractionGroups::new(HAND_GROUP, OBJECT_GROUP, InteractionTestMode::And);
    let object_groups = InteractionGroups::new(OBJECT_GROUP, HAND_GROUP, InteractionTestMode::And);
    let inserted = insert_hand(
        &hand.parts(),
        &mut world.bodies,
        &mut world.multibody_joints,
        RigidBodyBuilder::dynamic()
            .pose(to_pose(palm))
            .can_sleep(false)
            .build(),
        |l| {
            RigidBodyBuilder::dynamic()
                .pose(to_pose(&link_poses[l]))
                .can_sleep(false)
                .build()
        },
        |j, mut data| {
            if let Some((d, ratio)) = hand.driver(j) {
                let joint = &hand.joints()[j];
                let push = if hand.dofs()[d].closes {
                    opts.squeeze_overshoot * ratio.signum()
                } else {
                    0.0
                };
                let target = (joints[j] + push).clamp(joint.lower, joint.upper);
                // Force based: the spring saturates at the torque limit once the joint is
                // half the overshoot short of its target, so a blocked finger presses with
                // its full force.
                let stiffness = torque[j] / (0.5 * opts.squeeze_overshoot.max(1e-3));
                data.set_motor_model(JointAxis::AngX, MotorModel::ForceBased)
                    .set_motor_position(
                        JointAxis::AngX,
                        target,
                        stiffness,
                        MOTOR_DAMPING_TIME * stiffness,
                    )
                    .set_motor_max_force(JointAxis::AngX, torque[j]);
            }
            data
        },
        false,
        true,
    )?;
    for (l, pieces) in geometry.pieces.iter().enumerate() {
        for (local, piece) in pieces {
            let collider = ColliderBuilder::new(piece_shape(piece))
                .position(to_pose(&(inserted.offsets[l] * local)))
                .density(LINK_DENSITY)
                .friction(opts.friction)
                .collision_groups(hand_groups)
                .build();
            world
                .colliders
                .insert_with_parent(collider, inserted.bodies[l], &mut world.bodies);
        }
    }
    // Start the fingers at the grasp's joint angles.
    let slots: Vec<(usize, usize)> = (0..hand.links().len())
        .filter_map(|l| {
            let j = hand.links()[l].parent_joint?;
            let link = world.multibody_joints.rigid_body_link(inserted.bodies[l])?;
            (hand.joints()[j].kind == JointKind::Revolute).then_some((link.id, j))
        })
        .collect();
    if let Some(mb) = world.multibody_joints.get_multibody_mut(inserted.multibody) {
        let mut displacement = vec![0.0; mb.ndofs()];
        for (id, j) in slots {
            if let Some(slot) = mb.link(id).map(|link| link.assembly_id()) {
                if slot < displacement.len() {
                    displacement[slot] = joints[j];
                }
            }
        }
        mb.apply_displacements(&displacement);
        mb.forward_kinematics(&world.bodies, true);
        mb.update_rigid_bodies(&mut world.bodies, true);
    }
    let body = world.bodies.insert(
        RigidBodyBuilder::dynamic()
            .additional_mass_properties(object.mass_properties(opts.mass))
            .can_sleep(false)
            .build(),
    );
    for piece in object.pieces() {
        // Massless pieces (the body carries the mesh's mass properties); explicit, so rapier
        // does not integrate every piece's volume again for each test.
        let collider = ColliderBuilder::new(piece.clone())
            .mass_properties(MassProperties::new(Vector::ZERO, 0.0, Vector::ZERO))
            .friction(opts.friction)
            .collision_groups(object_groups)
            .build();
        world
            .colliders
            .insert_with_parent(collider, body, &mut world.bodies);
    }

    // The arm: a kinematic wrist that follows the shake, welded to the palm (the multibody's
    // root; rapier moves a multibody only through its dynamics).
    let palm_body = inserted.bodies[hand.palm()];
    let palm_of = |world: &PhysicsWorld| {
        world
            .bodies
            .get(palm_body)
            .map(|rb| from_pose(rb.position()))
            .unwrap_or(*palm)
    };
    let wrist = world.bodies.insert(
        RigidBodyBuilder::kinematic_position_based()
            .pose(to_pose(palm))
            .build(),
    );
    world.impulse_joints.insert(
        wrist,
        palm_body,
        FixedJointBuilder::new().contacts_enabled(false).build(),
        true,
    );
    let com = object.centre_of_mass();
    let in_palm =
        |palm: &Isometry3<f64>, obj: &Isometry3<f64>| -> (Point3<f64>, UnitQuaternion<f64>) {
            let rel = palm.inverse() * obj;
            (rel * com, rel.rotation)
        };
    let (com0, rot0) = in_palm(palm, &Isometry3::identity());
    let axis = random_axis(opts.seed);
    let (t_squeeze, t_gravity) = (opts.squeeze_time, opts.squeeze_time + opts.gravity_time);
    let duration = t_gravity + opts.shake_time();
    let steps = (duration / opts.timestep).ceil() as usize;
    let mut result = ShakeResult {
        held: true,
        slip: 0.0,
        rotation: 0.0,
        time_held: duration,
        lost_in: None,
        duration,
    };
    for step in 1..=steps {
        let t = step as f64 * opts.timestep;
        let phase = if t <= t_squeeze {
            Phase::Squeeze
        } else if t <= t_gravity {
            Phase::Gravity
        } else {
            Phase::Shake
        };
        if phase != Phase::Squeeze {
            world.gravity = to_glam(&opts.gravity);
        }
        let palm_now = if phase == Phase::Shake {
            shaken_palm(palm, t - t_gravity, &axis, opts)
        } else {
            *palm
        };
        if let Some(rb) = world.bodies.get_mut(wrist) {
            rb.set_next_kinematic_position(to_pose(&palm_now));
        }
        world.step();
        let Some(obj) = world.bodies.get(body).map(|rb| from_pose(rb.position())) else {
            break;
        };
        // Slip is measured against the palm itself (it lags the wrist a little).
        let (c, r) = in_palm(&palm_of(&world), &obj);
        let slip = (c - com0).norm();
        let rotation = (r * rot0.inverse()).angle();
        result.slip = result.slip.max(slip);
        result.rotation = result.rotation.max(rotation);
        if result.held && (slip > opts.slip_tolerance || rotation > opts.rotation_tolerance) {
            result.held = false;
            result.time_held = t - opts.timestep;
            result.lost_in = Some(phase);
        }
        // Far out of tolerance: the object is gone, nothing more to learn.
        if !result.held && slip > 5.0 * opts.slip_tolerance {
            break;
        }
    }
    Ok(result)
}

/// Shake tests of many grasps (palm pose, joint values) in parallel, one rapier world per
/// grasp; results in input order and independent of the thread count.
pub fn validate_grasps(
    hand: &HandModel,
    geometry: &HandGeometry,
    object: &DynamicObject,
    grasps: &[(Isometry3<f64>, Vec<f64>)],
    opts: &ShakeOptions,
) -> Vec<Result<ShakeResult>> {
    use rayon::prelude::*;
    grasps
        .par_iter()
        .map(|(palm, joints)| validate_grasp(hand, geometry, object, palm, joints, opts))
        .collect()
}
