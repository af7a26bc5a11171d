//! Refinement (beyond the paper): a local search around the best distinct grasps of the
//! candidates' pass, simulated on the mesh, keeping only improvements.
//!
//! GraspIt!'s simulated-annealing planner is the reference idea; this is its deterministic
//! cousin, a compass (pattern) search. Each round tries, for every seed, the palm moved a step
//! across the approach (±2 directions), rolled about the approach, tilted about the grasp's palm
//! position (±2 axes) and each preshape DOF turned (the spread), all from the seed's start pose;
//! the first round also closes each seed from the hand's other preshapes (its spec's list).
//! The best move that raises ε replaces the seed; a seed no move improves halves its steps.
//! Every move of a round is simulated in one parallel batch and chosen in a fixed order, so the
//! result is the same with any number of threads.

use nalgebra::{Isometry3, Matrix4, Point3, Translation3, Unit, UnitQuaternion};
use rayon::prelude::*;

use super::pipeline::{epsilon, Progress, Stage};
use crate::error::{input_err, Error, Result};
use crate::geometry::isometry_from_matrix;
use crate::grasp::{simulate_grasp, GraspOutcome, HandGeometry, Scene, SimulateOptions};
use crate::hand::{HandModel, JointKind};

/// Distinct best grasps refined by default.
pub const DEFAULT_REFINE_SEEDS: usize = 10;
/// Rounds of the search by default.
pub const DEFAULT_REFINE_ROUNDS: usize = 3;
/// First palm step across the approach (m): 10 mm, under half the paper's inch spacing.
pub const DEFAULT_REFINE_TRANSLATION: f64 = 0.01;
/// First roll, tilt and spread step (rad): 10°.
pub const DEFAULT_REFINE_ROTATION: f64 = 0.174_532_925_199_432_95;

/// How the best grasps are refined; [`RefineOptions::off`] refines none (the paper's planner).
#[derive(Debug, Clone, PartialEq)]
pub struct RefineOptions {
    /// Distinct best grasps (ε > 0) refined; 0 turns refinement off.
    pub seeds: usize,
    /// Rounds of the search (each simulates every move of every seed once).
    pub rounds: usize,
    /// First step of the palm across the approach (m).
    pub translation: f64,
    /// First step of the roll, the tilts and the preshape DOFs (rad, or m for a prismatic
    /// preshape DOF).
    pub rotation: f64,
}

impl Default for RefineOptions {
    fn default() -> Self {
        RefineOptions {
            seeds: DEFAULT_REFINE_SEEDS,
            rounds: DEFAULT_REFINE_ROUNDS,
            translation: DEFAULT_REFINE_TRANSLATION,
            rotation: DEFAULT_REFINE_ROTATION,
        }
    }
}

impl RefineOptions {
    /// No refinement.
    pub fn off() -> Self {
        RefineOptions {
            seeds: 0,
            ..RefineOptions::default()
        }
    }

    /// Whether any grasp is refined.
    pub fn enabled(&self) -> bool {
        self.seeds > 0 && self.rounds > 0
    }

    /// Checks every option (the one place they are checked).
    pub fn check(&self) -> Result<()> {
        for (name, v) in [
            ("refine_translation", self.translation),
            ("refine_rotation", self.rotation),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(input_err!("{name} must be positive and finite, got {v}"));
            }
        }
        Ok(())
    }
}

/// A grasp being refined: where it starts, its preshape and what it gave.
#[derive(Debug, Clone)]
pub struct RefineSeed {
    /// The palm start pose as a 4×4 matrix, as a caller holding it passes it: the grasp is
    /// simulated from its rigid transform, so re-simulating from the matrix repeats the grasp
    /// bit for bit (a matrix made from an isometry does not give that isometry back exactly).
    pub start: Matrix4<f64>,
    /// The preshape it closed from.
    pub preshape: Vec<f64>,
    /// Its simulated grasp (status ok, ε > 0).
    pub outcome: GraspOutcome,
    /// Step scale (1 at first, halved on every round without improvement).
    scale: f64,
    /// Whether a move improved it.
    pub improved: bool,
}

impl RefineSeed {
    /// A seed from a grasp simulated from the rigid transform of `start`.
    pub fn new(start: Matrix4<f64>, preshape: Vec<f64>, outcome: GraspOutcome) -> Self {
        RefineSeed {
            start,
            preshape,
            outcome,
            scale: 1.0,
            improved: false,
        }
    }
}

/// What the search needs of the plan.
pub struct RefineContext<'a> {
    /// The hand.
    pub hand: &'a HandModel,
    /// Its collision pieces.
    pub geometry: &'a HandGeometry,
    /// The object and obstacles.
    pub scene: &'a Scene,
    /// How each move is simulated.
    pub simulate: &'a SimulateOptions,
}

/// Refines every seed for `opts.rounds` rounds, reporting (refine, round, rounds) to
/// `progress`; returns the simulations run. A seed is only ever replaced by a grasp with a
/// strictly higher ε.
pub fn refine(
    ctx: &RefineContext<'_>,
    seeds: &mut [RefineSeed],
    opts: &RefineOptions,
    progress: &mut Progress<'_>,
) -> Result<usize> {
    opts.check()?;
    let mut simulated = 0;
    let preshapes = ctx.hand.preshapes();
    for round in 0..opts.rounds {
        let moves: Vec<(usize, Matrix4<f64>, Vec<f64>)> = seeds
            .iter()
            .enumerate()
            .flat_map(|(i, s)| {
                let mut m = moves(ctx.hand, s, opts);
                if round == 0 {
                    m.extend(other_preshapes(ctx.hand, s, &preshapes));
                }
                m.into_iter().map(move |(p, q)| (i, p, q))
            })
            .collect();
        let outs = moves
            .par_iter()
            .map(|(_, start, preshape)| {
                crate::interrupt::check()?;
                let start = isometry_from_matrix(start)
                    .ok_or_else(|| Error::Plan("internal: a refined pose is not rigid".into()))?;
                simulate_grasp(
                    ctx.hand,
                    ctx.geometry,
                    ctx.scene,
                    &start,
                    preshape,
                    ctx.simulate,
                )
            })
            .collect::<Result<Vec<_>>>()?;
        simulated += outs.len();
        let mut best: Vec<Option<usize>> = vec![None; seeds.len()];
        for (m, ((i, _, _), out)) in moves.iter().zip(&outs).enumerate() {
            // ε is 0 for a grasp that did not touch or is not force-closed, and never beats.
            let e = epsilon(out);
            let to_beat = best[*i].map_or(epsilon(&seeds[*i].outcome), |b| epsilon(&outs[b]));
            if e > to_beat {
                best[*i] = Some(m);
            }
        }
        for (i, seed) in seeds.iter_mut().enumerate() {
            match best[i] {
                Some(m) => {
                    seed.start = moves[m].1;
                    seed.preshape = moves[m].2.clone();
                    seed.outcome = outs[m].clone();
                    seed.improved = true;
                }
                None => seed.scale *= 0.5,
            }
        }
        progress(Stage::Refine, round + 1, opts.rounds)?;
    }
    Ok(simulated)
}

/// The moves of one round from `seed`: start poses and preshapes.
fn moves(
    hand: &HandModel,
    seed: &RefineSeed,
    opts: &RefineOptions,
) -> Vec<(Matrix4<f64>, Vec<f64>)> {
    let frame = hand.grasp_frame();
    // Renormalised: a quaternion read from a 4×4 matrix is unit only to rounding, and over
    // hundreds of rounds of turns the drift made a pose fail the rigidity check.
    let start = seed.outcome.start_pose;
    let start = Isometry3::from_parts(
        start.translation,
        UnitQuaternion::new_normalize(start.rotation.into_inner()),
    );
    let rot = start.rotation;
    let a = rot * frame.approach.normalize();
    let t = rot * (frame.thumb - frame.approach * frame.approach.dot(&frame.thumb)).normalize();
    let b = a.cross(&t);
    let (step, angle) = (opts.translation * seed.scale, opts.rotation * seed.scale);
    let pivot = Point3::from(seed.outcome.pose.translation.vector);
    let mut out = Vec::new();
    for dir in [t, -t, b, -b] {
        let moved = Translation3::from(dir * step) * start;
        out.push((moved.to_homogeneous(), seed.preshape.clone()));
    }
    for axis in [a, t, b] {
        for sign in [1.0, -1.0] {
            let turn = UnitQuaternion::from_axis_angle(&Unit::new_unchecked(axis), sign * angle);
            let moved = turned(&start, &pivot, &turn);
            out.push((moved.to_homogeneous(), seed.preshape.clone()));
        }
    }
    for (d, dof) in hand.dofs().iter().enumerate() {
        if dof.closes {
            continue;
        }
        let sliding = dof
            .joints
            .first()
            .is_some_and(|&(j, _)| hand.joints()[j].kind == JointKind::Prismatic);
        let delta = if sliding { step } else { angle };
        for sign in [1.0, -1.0] {
            let v = (seed.preshape[d] + sign * delta).clamp(dof.lower, dof.upper);
            if v != seed.preshape[d] {
                let mut q = seed.preshape.clone();
                q[d] = v;
                out.push((seed.start, q));
            }
        }
    }
    out
}

/// The seed's start closed from each of the hand's other preshapes (its non-closing DOFs'
/// values; the closing DOFs keep the seed's).
fn other_preshapes(
    hand: &HandModel,
    seed: &RefineSeed,
    preshapes: &[Vec<f64>],
) -> Vec<(Matrix4<f64>, Vec<f64>)> {
    let mut out: Vec<(Matrix4<f64>, Vec<f64>)> = Vec::new();
    for p in preshapes {
        let mut q = seed.preshape.clone();
        for (d, dof) in hand.dofs().iter().enumerate() {
            if !dof.closes {
                q[d] = p[d];
            }
        }
        if q != seed.preshape && !out.iter().any(|(_, o)| *o == q) {
            out.push((seed.start, q));
        }
    }
    out
}

/// `pose` turned by `turn` about the point `pivot`.
fn turned(
    pose: &Isometry3<f64>,
    pivot: &Point3<f64>,
    turn: &UnitQuaternion<f64>,
) -> Isometry3<f64> {
    let p = pivot.coords + turn * (pose.translation.vector - pivot.coords);
    Isometry3::from_parts(Translation3::from(p), turn * pose.rotation)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    #[test]
    fn a_turn_about_a_pivot_keeps_the_pivot_fixed() {
        let pose = Isometry3::translation(0.0, 0.0, -0.1);
        let pivot = Point3::new(0.0, 0.0, -0.02);
        let turn = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.3);
        let moved = turned(&pose, &pivot, &turn);
        // The point of the pose's frame that sat on the pivot still does.
        let local = pose.inverse() * pivot;
        assert!((moved * local - pivot).norm() < 1e-12);
        assert!((moved.rotation.angle() - 0.3).abs() < 1e-12);
    }

    #[test]
    fn options_are_checked() {
        assert!(RefineOptions::default().check().is_ok());
        assert!(!RefineOptions::off().enabled());
        let bad = RefineOptions {
            translation: 0.0,
            ..RefineOptions::default()
        };
        assert!(bad.check().is_err());
    }
}
