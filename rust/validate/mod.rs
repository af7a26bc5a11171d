//! Dynamic validation: a rapier shake test for a planned grasp.
//!
//! A static ε says the contacts could resist wrenches; this checks that the fingers keep an
//! object that has mass while the hand moves. The palm is fixed at the grasp pose, each finger
//! a multibody of its own rooted there, its links dynamic with force-limited position motors
//! that squeeze a little past the grasp's joint angles, the object a dynamic body with a convex
//! decomposition of the mesh and the mass properties of the mesh.
//!
//! The simulation runs in the palm's frame: the shake enters as the inertial forces of that
//! moving frame (gravity turned with the palm, the frame's acceleration on every body, and for
//! the turn the Euler and centrifugal forces, the Coriolis force and the Euler torque on the
//! object; the gyroscopic coupling of the object's own spin with the frame's is left out, below
//! 1e-3 N·m here). This keeps the palm a fixed root, which halves the multibody's degrees of
//! freedom and the solver's work compared with a free palm welded to a moving wrist; with the
//! palm fixed the fingers do not act on each other through the joints, so each is its own
//! multibody of a few DOFs (the same dynamics, 22 % less time than one multibody of the whole
//! hand). Phases:
//!
//! 1. **squeeze** ([`ShakeOptions::squeeze_time`], no gravity): the motors settle the contacts;
//! 2. **gravity** ([`ShakeOptions::gravity_time`]): gravity on, palm still;
//! 3. **shake**: the palm oscillates ±[`ShakeOptions::shake_amplitude`] about the middle of a
//!    stroke along the object-frame x, y and z axes in turn, one cycle each at
//!    [`ShakeOptions::shake_frequency`] starting and ending at rest (see [`shake_offset`]),
//!    then turns ±[`ShakeOptions::shake_rotation`] about the middle of a turn about a seeded
//!    random axis through the palm origin, one cycle.
//!
//! The object is **held** when its centre of mass stays within
//! [`ShakeOptions::slip_tolerance`] of where it started in the palm frame and its orientation
//! relative to the palm within [`ShakeOptions::rotation_tolerance`], throughout.

mod object;
mod result;
mod scene;

use std::f64::consts::PI;

use nalgebra::{Isometry3, Matrix3, Point3, Unit, UnitQuaternion, Vector3};
use rapier3d_f64::dynamics::RigidBody;

use crate::error::{input_err, shown, Result};
use crate::geometry::glam::{from_pose, from_vec, to_glam};
use crate::grasp::HandGeometry;
use crate::hand::HandModel;
pub use object::{DynamicObject, DECOMPOSITION_RESOLUTION, MAX_CONVEX_PIECES};
pub use result::{NoLoadControl, Phase, ShakeResult};
use scene::ShakeScene;

/// Density of the finger links (kg/m³): aluminium, the Barrett's finger material. The hull
/// pieces are solid where the real links are shells, so a link weighs about 0.13 kg, more than
/// the real hand's (1.18 kg with its palm). The mass sets how far the solver's residual moves a
/// link: at 1000 kg/m³ with [`CONTACT_FREQUENCY`] 30 Hz, 59 of the validation report's 390
/// ε ≥ 0.1 grasps changed their slip by over 1 mm at half the step; with these two, 18, and
/// 12 since each finger is a multibody and the object one compound collider
/// (docs/experiments/shake_diagnostics.md).
pub const LINK_DENSITY: f64 = 2700.0;
/// Natural frequency of the contact constraints (Hz; rapier's default is 30). Stiffer contacts
/// settle the object in the fingers the same way at either step (with [`LINK_DENSITY`]).
pub const CONTACT_FREQUENCY: f64 = 60.0;
/// Motor damping as a time constant (s): damping = this × stiffness. The torque limit, not the
/// gain, sets how hard a finger presses.
pub const MOTOR_DAMPING_TIME: f64 = 0.02;

/// rapier's length unit for a hand-sized scene (10 cm): the contact prediction and recycling
/// distances shrink with it from their metre-scale defaults.
pub const LENGTH_UNIT: f64 = 0.1;
/// rapier substeps per step (its `num_solver_iterations`, default 4).
pub const SOLVER_ITERATIONS: usize = 4;
/// Gauss–Seidel sweeps per substep (rapier's default is 1). With one sweep the contact and
/// friction impulses of three fingers squeezing a light object through force-limited motors
/// do not converge within a substep, and the unresolved part pushes the object out a little
/// every step: 25 % of planned ε ≥ 0.1 grasps crept out under the squeeze alone, more at half
/// the time step (benches/shake_diagnostics.py). Four sweeps: 1.6 % of the 4 451 of the
/// validation report's plans (2026-12-24); more substeps barely help.
pub const PGS_ITERATIONS: usize = 4;

/// Most steps one shake test may take: about a minute of work at the default step's cost
/// (the default test takes 660).
pub const MAX_STEPS: usize = 1_000_000;

/// The lower end of an option's range.
#[derive(Debug, Clone, Copy)]
enum Bound {
    /// Greater than zero.
    Positive,
    /// At least this.
    AtLeast(f64),
}

/// The values an option may take: from its lower bound to `upper`, finite.
#[derive(Debug, Clone, Copy)]
struct Range {
    lower: Bound,
    upper: f64,
    /// How the message shows `upper` when its decimal says little (`"1/240 s"`).
    upper_shown: Option<&'static str>,
}

impl Range {
    const fn positive(upper: f64) -> Self {
        Range {
            lower: Bound::Positive,
            upper,
            upper_shown: None,
        }
    }
    const fn between(lower: f64, upper: f64) -> Self {
        Range {
            lower: Bound::AtLeast(lower),
            upper,
            upper_shown: None,
        }
    }
}

/// The coarsest shake-test step (s), the documented test's: the convergence test compares it
/// with half of it (docs/experiments/shake_diagnostics.md).
pub const MAX_TIMESTEP: f64 = 1.0 / 240.0;

/// 0.1 g to a tonne (kg): rapier's motor constraints turn NaN near 1e200 kg or 1e-200 kg.
const MASS_RANGE: Range = Range::between(1e-4, 1e3);
/// From 10 µs to [`MAX_TIMESTEP`] (s).
const TIMESTEP_RANGE: Range = Range {
    lower: Bound::AtLeast(1e-5),
    upper: MAX_TIMESTEP + 1e-12,
    upper_shown: Some("1/240"),
};
/// The length of the squeeze and of the gravity phase (s).
const PHASE_RANGE: Range = Range::between(0.0, 60.0);
/// Gravity's magnitude, about 100 g (m/s²).
const GRAVITY_RANGE: Range = Range::between(0.0, 1e3);
/// A shake stroke's amplitude (m), or an overshoot past the grasp angle (rad).
const UNIT_RANGE: Range = Range::between(0.0, 1.0);
/// An angle of the shake or of the rotation tolerance (rad).
const ANGLE_RANGE: Range = Range::between(0.0, PI);
/// The shake frequency (Hz): its 4 cycles last 40 s to 40 ms.
const FREQUENCY_RANGE: Range = Range::between(0.1, 100.0);

/// Checks that each named value is finite and in its range.
fn check_ranges(values: &[(&str, f64, Range)]) -> Result<()> {
    for &(name, v, range) in values {
        let (low_ok, low) = match range.lower {
            Bound::Positive => (v > 0.0, "greater than 0".to_string()),
            Bound::AtLeast(lo) => (v >= lo, format!("at least {}", shown(lo))),
        };
        if !(v.is_finite() && low_ok && v <= range.upper) {
            let high = range
                .upper_shown
                .map_or_else(|| shown(range.upper), str::to_string);
            return Err(input_err!(
                "{name} must be {low} and at most {high}, got {}",
                shown(v)
            ));
        }
    }
    Ok(())
}

/// Knobs of the shake test; the defaults are the documented test.
#[derive(Debug, Clone, PartialEq)]
pub struct ShakeOptions {
    /// Object mass (kg), spread uniformly over its volume.
    pub mass: f64,
    /// Coulomb friction between fingers and object.
    pub friction: f64,
    /// Integration step (s); [`MAX_TIMESTEP`] (1/240 s) or finer.
    pub timestep: f64,
    /// Length of the squeeze phase, without gravity (s).
    pub squeeze_time: f64,
    /// Length of the gravity phase, palm still (s).
    pub gravity_time: f64,
    /// Gravity in the object frame (m/s²).
    pub gravity: Vector3<f64>,
    /// How far past its grasp angle each closing joint's motor aims (rad; a prismatic joint's
    /// motor aims this times [`PRISMATIC_LEVER`] metres past its grasp position).
    pub squeeze_overshoot: f64,
    /// Amplitude of the translational shake strokes (m).
    pub shake_amplitude: f64,
    /// Frequency of the shake strokes (Hz).
    pub shake_frequency: f64,
    /// Amplitude of the rotational shake (rad).
    pub shake_rotation: f64,
    /// Held means the centre of mass moved less than this in the palm frame (m) ...
    pub slip_tolerance: f64,
    /// ... and the object turned less than this relative to the palm (rad).
    pub rotation_tolerance: f64,
    /// Seeds the axis of the rotational shake ([`shake_axis`]).
    pub seed: u64,
    /// The rapier solver and motor settings.
    pub solver: SolverSettings,
}

/// rapier solver, contact and motor settings of the shake test (the defaults are the
/// documented test; the other values are there to measure their effect).
#[derive(Debug, Clone, PartialEq)]
pub struct SolverSettings {
    /// rapier substeps per step (its `num_solver_iterations`).
    pub iterations: usize,
    /// Projected Gauss–Seidel sweeps per substep.
    pub pgs_iterations: usize,
    /// Stabilisation (unbiased) sweeps per substep.
    pub stabilization_iterations: usize,
    /// Natural frequency (Hz) and damping ratio of the contact constraints.
    pub contact_frequency: f64,
    /// Damping ratio of the contact constraints.
    pub contact_damping_ratio: f64,
    /// Scale on the previous step's impulses that start the solve (0 = no warm start).
    pub warmstart: f64,
    /// Contact prediction distance, in units of [`LENGTH_UNIT`].
    pub prediction_distance: f64,
    /// Reuse a pair's contacts while it moved less than this (in [`LENGTH_UNIT`]s); 0 = never.
    pub contact_recycle_distance: f64,
    /// Merge contact manifolds of one pair with nearly the same normal (rapier's default).
    /// Off by default: the object is one compound collider, and merging its pieces' manifolds
    /// (at most 4 points a plane) made the result less converged in the step (18 of 390
    /// planned grasps changed their slip by over 1 mm at half the step, 12 without), for a
    /// test 18 % faster.
    pub contact_clustering: bool,
    /// Solve friction in the position-correcting pass too.
    pub friction_in_bias_pass: bool,
    /// Motor damping as a time constant (s): damping = this × stiffness.
    pub motor_damping_time: f64,
    /// Density of the finger links (kg/m³).
    pub link_density: f64,
    /// The motor spring saturates at the torque limit this fraction of the overshoot short of
    /// its target.
    pub motor_saturation: f64,
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            iterations: SOLVER_ITERATIONS,
            pgs_iterations: PGS_ITERATIONS,
            stabilization_iterations: 1,
            contact_frequency: CONTACT_FREQUENCY,
            contact_damping_ratio: 10.0,
            warmstart: 1.0,
            prediction_distance: 0.02,
            contact_recycle_distance: 0.05,
            contact_clustering: false,
            friction_in_bias_pass: false,
            motor_damping_time: MOTOR_DAMPING_TIME,
            link_density: LINK_DENSITY,
            motor_saturation: 0.5,
        }
    }
}

impl SolverSettings {
    fn check(&self) -> Result<()> {
        if !(1..=64).contains(&self.iterations)
            || !(1..=64).contains(&self.pgs_iterations)
            || self.stabilization_iterations > 64
        {
            return Err(input_err!(
                "solver iterations must be 1 to 64 (stabilisation 0 to 64), got {}, {}, {}",
                self.iterations,
                self.pgs_iterations,
                self.stabilization_iterations
            ));
        }
        check_ranges(&[
            (
                "contact frequency",
                self.contact_frequency,
                Range::positive(1e4),
            ),
            (
                "contact damping ratio",
                self.contact_damping_ratio,
                Range::positive(1e3),
            ),
            ("link density", self.link_density, Range::between(1.0, 1e5)),
            (
                "motor saturation",
                self.motor_saturation,
                Range::positive(1.0),
            ),
            ("warm start", self.warmstart, UNIT_RANGE),
            ("prediction distance", self.prediction_distance, UNIT_RANGE),
            (
                "contact recycle distance",
                self.contact_recycle_distance,
                UNIT_RANGE,
            ),
            ("motor damping time", self.motor_damping_time, UNIT_RANGE),
        ])
    }

    fn apply(&self, p: &mut rapier3d_f64::dynamics::IntegrationParameters) {
        p.num_solver_iterations = self.iterations;
        p.num_internal_pgs_iterations = self.pgs_iterations;
        p.num_internal_stabilization_iterations = self.stabilization_iterations;
        p.contact_softness.natural_frequency = self.contact_frequency;
        p.contact_softness.damping_ratio = self.contact_damping_ratio;
        p.warmstart_coefficient = self.warmstart;
        p.normalized_prediction_distance = self.prediction_distance;
        p.contact_recycling = self.contact_recycle_distance > 0.0;
        p.normalized_contact_recycle_distance = self.contact_recycle_distance;
        p.contact_clustering = self.contact_clustering;
        p.friction_in_bias_pass = self.friction_in_bias_pass;
    }
}

impl Default for ShakeOptions {
    fn default() -> Self {
        ShakeOptions {
            mass: 0.2,
            friction: crate::quality::DEFAULT_FRICTION,
            timestep: MAX_TIMESTEP,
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
            solver: SolverSettings::default(),
        }
    }
}

impl ShakeOptions {
    /// Checks every option (the one place they are checked). The bounds keep rapier's
    /// arithmetic finite (a 1e200 kg object made its motor constraints NaN) and a test's
    /// length bounded ([`MAX_STEPS`]); each is far outside any grasp a hand can hold.
    pub fn check(&self) -> Result<()> {
        if let Some(problem) = crate::quality::friction_problem(self.friction) {
            return Err(crate::error::Error::Input(problem));
        }
        check_ranges(&[
            ("mass (kg)", self.mass, MASS_RANGE),
            ("timestep (s)", self.timestep, TIMESTEP_RANGE),
            ("squeeze time (s)", self.squeeze_time, PHASE_RANGE),
            ("gravity time (s)", self.gravity_time, PHASE_RANGE),
            (
                "gravity's magnitude (m/s²)",
                self.gravity.norm(),
                GRAVITY_RANGE,
            ),
            (
                "squeeze overshoot (rad)",
                self.squeeze_overshoot,
                UNIT_RANGE,
            ),
            ("shake amplitude (m)", self.shake_amplitude, UNIT_RANGE),
            (
                "shake frequency (Hz)",
                self.shake_frequency,
                FREQUENCY_RANGE,
            ),
            ("shake rotation (rad)", self.shake_rotation, ANGLE_RANGE),
            (
                "slip tolerance (m)",
                self.slip_tolerance,
                Range::positive(1.0),
            ),
            (
                "rotation tolerance (rad)",
                self.rotation_tolerance,
                Range::positive(PI),
            ),
        ])?;
        let steps = self.steps();
        if steps > MAX_STEPS {
            return Err(input_err!(
                "the test would take {steps} steps (its {:.3} s at a step of {} s); at most \
                 {MAX_STEPS}: shorten the phases or lengthen the step",
                self.duration(),
                shown(self.timestep)
            ));
        }
        self.solver.check()
    }

    /// Length of the whole test: squeeze, gravity and shake (s).
    fn duration(&self) -> f64 {
        self.squeeze_time + self.gravity_time + self.shake_time()
    }

    /// Steps of the whole test.
    fn steps(&self) -> usize {
        (self.duration() / self.timestep).ceil() as usize
    }

    /// The no-load control of these options: the same test with gravity off and no shake,
    /// the squeeze alone for the whole duration. A grasp lost here is lost to the simulation,
    /// not to a load.
    pub fn no_load(&self) -> ShakeOptions {
        ShakeOptions {
            gravity: Vector3::zeros(),
            shake_amplitude: 0.0,
            shake_rotation: 0.0,
            ..self.clone()
        }
    }

    /// Duration of the shake phase: three translation cycles and one rotation cycle.
    fn shake_time(&self) -> f64 {
        4.0 / self.shake_frequency
    }
}

/// SplitMix64 (a uniform number in [0, 1) per call): the seeded axis of the rotational shake.
fn splitmix(state: &mut u64) -> f64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

/// The axis of the rotational shake for a seed (a uniformly random direction).
pub fn shake_axis(seed: u64) -> Unit<Vector3<f64>> {
    let mut state = seed;
    loop {
        let v = Vector3::from_fn(|_, _| 2.0 * splitmix(&mut state) - 1.0);
        let n = v.norm();
        if n > 1e-3 && n <= 1.0 {
            return Unit::new_unchecked(v / n);
        }
    }
}

/// The palm frame's motion `t` seconds into the shake, for a palm whose origin is `centre`:
/// its rotation about the origin, its uniform acceleration, angular velocity and angular
/// acceleration, all in the simulation (palm-fixed) coordinates.
struct FrameMotion {
    turn: UnitQuaternion<f64>,
    acceleration: Vector3<f64>,
    omega: Vector3<f64>,
    alpha: Vector3<f64>,
}

impl FrameMotion {
    fn still() -> Self {
        FrameMotion {
            turn: UnitQuaternion::identity(),
            acceleration: Vector3::zeros(),
            omega: Vector3::zeros(),
            alpha: Vector3::zeros(),
        }
    }
}

/// Each shake cycle starts and ends at rest: the palm moves `A (1 − cos ωt)` along one axis
/// (a 2A stroke out and back, ±A about its middle), then turns `Θ (1 − cos ωt)` about the
/// seeded axis, with A the shake amplitude, Θ the shake rotation, ω = 2π × frequency.
pub fn shake_offset(
    t: f64,
    axis: &Unit<Vector3<f64>>,
    o: &ShakeOptions,
) -> (Vector3<f64>, UnitQuaternion<f64>) {
    let (cycle, phase) = shake_phase(t, o);
    let stroke = 1.0 - phase.cos();
    if cycle < 3 {
        let mut d = Vector3::zeros();
        d[cycle] = o.shake_amplitude * stroke;
        (d, UnitQuaternion::identity())
    } else {
        let turn = UnitQuaternion::from_axis_angle(axis, o.shake_rotation * stroke);
        (Vector3::zeros(), turn)
    }
}

/// Which cycle (0-2 translations along x, y, z; 3 the turn) and the phase ωt within it.
fn shake_phase(t: f64, o: &ShakeOptions) -> (usize, f64) {
    let period = 1.0 / o.shake_frequency;
    let cycle = ((t / period).floor() as usize).min(3);
    let w = 2.0 * std::f64::consts::PI * o.shake_frequency;
    (cycle, w * (t - cycle as f64 * period))
}

/// The derivatives of [`shake_offset`] the palm-frame simulation needs.
fn shake_motion(t: f64, axis: &Unit<Vector3<f64>>, o: &ShakeOptions) -> FrameMotion {
    let (cycle, phase) = shake_phase(t, o);
    let w = 2.0 * std::f64::consts::PI * o.shake_frequency;
    let (s, c) = phase.sin_cos();
    if cycle < 3 {
        let mut a = Vector3::zeros();
        a[cycle] = o.shake_amplitude * w * w * c;
        FrameMotion {
            acceleration: a,
            ..FrameMotion::still()
        }
    } else {
        let u = axis.into_inner();
        FrameMotion {
            turn: shake_offset(t, axis, o).1,
            omega: u * (o.shake_rotation * w * s),
            alpha: u * (o.shake_rotation * w * w * c),
            ..FrameMotion::still()
        }
    }
}

/// How far a prismatic joint's motor aims past its grasp position per radian of
/// [`ShakeOptions::squeeze_overshoot`] (m): the motion of a 5 cm finger's tip turned by that
/// angle, so a revolute and a prismatic finger overshoot about alike.
pub const PRISMATIC_LEVER: f64 = 0.05;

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
    hand.check_joint_values(joints)?;
    geometry.check_for(hand)?;
    let scene = ShakeScene::new(hand, geometry, object, palm, joints, opts)?;
    run_protocol(scene, object, palm, opts)
}

/// The object's inertia tensor about its centre of mass, in its own frame, for a total mass.
fn inertia_in_object_frame(object: &DynamicObject, mass: f64) -> Matrix3<f64> {
    let m = object.mass_properties(mass);
    let frame = m.principal_inertia_local_frame;
    let frame = UnitQuaternion::new_normalize(nalgebra::Quaternion::new(
        frame.w, frame.x, frame.y, frame.z,
    ))
    .to_rotation_matrix();
    let i = m.principal_inertia();
    frame.matrix()
        * Matrix3::from_diagonal(&Vector3::new(i.x, i.y, i.z))
        * frame.matrix().transpose()
}

/// Steps between two polls of [`crate::interrupt::check`] in a test (a few milliseconds).
const INTERRUPT_POLL_STEPS: usize = 64;

/// Steps the scene through the squeeze, gravity and shake phases, tracking the object's slip
/// and rotation relative to the palm; fails only when interrupted.
fn run_protocol(
    mut scene: ShakeScene,
    object: &DynamicObject,
    palm: &Isometry3<f64>,
    opts: &ShakeOptions,
) -> Result<ShakeResult> {
    let com = object.centre_of_mass();
    let in_palm = |obj: &Isometry3<f64>| -> (Point3<f64>, UnitQuaternion<f64>) {
        let rel = palm.inverse() * obj;
        (rel * com, rel.rotation)
    };
    let (com0, rot0) = in_palm(&Isometry3::identity());
    let axis = shake_axis(opts.seed);
    let inertia_local = inertia_in_object_frame(object, opts.mass);
    let (t_squeeze, t_gravity) = (opts.squeeze_time, opts.squeeze_time + opts.gravity_time);
    let (duration, steps) = (opts.duration(), opts.steps());
    let mut result = ShakeResult {
        held: true,
        slip: 0.0,
        rotation: 0.0,
        time_held: duration,
        lost_in: None,
        duration,
    };
    let world = &mut scene.world;
    for step in 1..=steps {
        if step % INTERRUPT_POLL_STEPS == 0 {
            crate::interrupt::check()?;
        }
        let t = step as f64 * opts.timestep;
        let phase = if t <= t_squeeze {
            Phase::Squeeze
        } else if t <= t_gravity {
            Phase::Gravity
        } else {
            Phase::Shake
        };
        // The frame's motion at the middle of the step: a symplectic Euler step then carries
        // no drift from the sampling (a full cycle of mid-step samples sums to rest).
        let motion = if phase == Phase::Shake {
            shake_motion(t - 0.5 * opts.timestep - t_gravity, &axis, opts)
        } else {
            FrameMotion::still()
        };
        // Uniform part (every body): gravity as the turned palm sees it, minus the frame's
        // acceleration.
        world.gravity = if phase == Phase::Squeeze {
            to_glam(&Vector3::zeros())
        } else {
            to_glam(&(motion.turn.inverse() * opts.gravity - motion.acceleration))
        };
        if let Some(rb) = world.bodies.get_mut(scene.object) {
            apply_turning_forces(rb, &motion, com, palm, &inertia_local, opts.mass);
        }
        world.step();
        let Some(obj) = world
            .bodies
            .get(scene.object)
            .map(|rb| from_pose(rb.position()))
        else {
            break;
        };
        let (c, r) = in_palm(&obj);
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

/// The turning part of the palm frame's inertial forces, on the object: Euler, centrifugal and
/// Coriolis forces at its centre of mass `com` (relative to the palm origin), and the Euler
/// torque; none while the frame does not turn.
fn apply_turning_forces(
    rb: &mut RigidBody,
    motion: &FrameMotion,
    com: Point3<f64>,
    palm: &Isometry3<f64>,
    inertia_local: &Matrix3<f64>,
    mass: f64,
) {
    rb.reset_forces(false);
    rb.reset_torques(false);
    if motion.omega != Vector3::zeros() || motion.alpha != Vector3::zeros() {
        let pose = from_pose(rb.position());
        let r = (pose * com).coords - palm.translation.vector;
        let v = from_vec(rb.linvel());
        let (w, a) = (motion.omega, motion.alpha);
        let force = -mass * (a.cross(&r) + w.cross(&w.cross(&r)) + 2.0 * w.cross(&v));
        let rot = pose.rotation.to_rotation_matrix();
        let inertia = rot.matrix() * inertia_local * rot.matrix().transpose();
        let torque = -(inertia * a) - w.cross(&(inertia * w));
        rb.add_force(to_glam(&force), true);
        rb.add_torque(to_glam(&torque), true);
    }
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
        .map(|(palm, joints)| {
            crate::interrupt::check()?;
            validate_grasp(hand, geometry, object, palm, joints, opts)
        })
        .collect()
}

/// [`validate_grasps`], and with `control` each grasp's no-load control beside its test: the
/// same grasps squeezed for as long with `opts.no_load()`. Fails on the first grasp that does.
pub fn validate_grasps_with_control(
    hand: &HandModel,
    geometry: &HandGeometry,
    object: &DynamicObject,
    grasps: &[(Isometry3<f64>, Vec<f64>)],
    opts: &ShakeOptions,
    control: bool,
) -> Result<Vec<(ShakeResult, Option<NoLoadControl>)>> {
    let run = |opts: &ShakeOptions| {
        validate_grasps(hand, geometry, object, grasps, opts)
            .into_iter()
            .collect::<Result<Vec<_>>>()
    };
    let results = run(opts)?;
    let controls = if control {
        run(&opts.no_load())?
            .iter()
            .map(|c| Some(NoLoadControl::from(c)))
            .collect()
    } else {
        vec![None; results.len()]
    };
    Ok(results.into_iter().zip(controls).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The frame's acceleration, angular velocity and angular acceleration are the derivatives
    /// of its offset (central differences).
    #[test]
    fn shake_motion_is_the_derivative_of_the_offset() {
        let o = ShakeOptions::default();
        let axis = shake_axis(7);
        let h = 1e-4;
        for k in 0..40 {
            let t = 0.013 + 0.05 * k as f64;
            let m = shake_motion(t, &axis, &o);
            let (d0, r0) = shake_offset(t - h, &axis, &o);
            let (d1, r1) = shake_offset(t, &axis, &o);
            let (d2, r2) = shake_offset(t + h, &axis, &o);
            if (t / 0.5).fract() < 0.01 || (t / 0.5).fract() > 0.99 {
                continue; // a cycle boundary between the samples
            }
            let acc = (d2 - 2.0 * d1 + d0) / (h * h);
            assert!(
                (acc - m.acceleration).norm() < 1e-4 * (1.0 + acc.norm()),
                "t {t}"
            );
            let omega = (r2 * r0.inverse()).scaled_axis() / (2.0 * h);
            assert!((omega - m.omega).norm() < 1e-6, "t {t}");
            let w_next = (shake_offset(t + 2.0 * h, &axis, &o).1 * r1.inverse()).scaled_axis();
            let w_prev = (r1 * shake_offset(t - 2.0 * h, &axis, &o).1.inverse()).scaled_axis();
            let alpha = (w_next - w_prev) / (4.0 * h * h);
            assert!(
                (alpha - m.alpha).norm() < 1e-3 * (1.0 + alpha.norm()),
                "t {t}"
            );
            assert!(((r1 * m.turn.inverse()).angle()) < 1e-12);
        }
        // Every cycle starts and ends at rest, at the start pose.
        for t in [0.0, 0.5, 1.0, 1.5, 2.0 - 1e-12] {
            let (d, r) = shake_offset(t, &axis, &o);
            assert!(d.norm() < 1e-9 && r.angle() < 1e-9);
        }
    }

    #[test]
    fn the_shake_axis_is_a_seeded_unit_vector() {
        assert_eq!(shake_axis(3), shake_axis(3));
        assert!((shake_axis(3).into_inner() - shake_axis(4).into_inner()).norm() > 1e-3);
        assert!((shake_axis(5).norm() - 1.0).abs() < 1e-12);
    }
}
