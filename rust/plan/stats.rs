//! [`PlanStats`]: what a plan did, and why it holds no stable grasp when it holds none.

use std::time::Instant;

use nalgebra::Isometry3;

use super::candidates::JawStroke;
use super::pipeline::epsilon;
use crate::error::Result;
use crate::grasp::{GraspOutcome, GraspStatus, Scene};
use crate::hand::HandModel;

/// Counts and timings of a plan.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlanStats {
    /// The strategy's name.
    pub strategy: &'static str,
    /// The stable ε the plan counted against.
    pub threshold: f64,
    /// Candidates generated.
    pub candidates: usize,
    /// Candidates simulated on the mesh (all of them unless screened).
    pub simulated: usize,
    /// Simulated grasps that touched the object (status ok).
    pub touched: usize,
    /// Candidates whose hand overlapped the object or an obstacle at the start pose.
    pub start_collision: usize,
    /// Candidates that closed on nothing.
    pub no_contact: usize,
    /// Touched grasps that are force-closed.
    pub force_closed: usize,
    /// Touched grasps with ε at or above the threshold.
    pub stable: usize,
    /// Candidates dropped by screening (when the plan screens).
    pub screened_out: Option<usize>,
    /// Simulations run by refinement (when the plan refines; not in `simulated`).
    pub refine_simulated: Option<usize>,
    /// Seeds refinement improved (each adds one grasp to the plan).
    pub refined: Option<usize>,
    /// Levels the greedy strategy planned.
    pub levels_planned: Option<usize>,
    /// Grasps shake-tested (when the plan validates).
    pub validated: Option<usize>,
    /// Shake-tested grasps held.
    pub held: Option<usize>,
    /// Shake-tested grasps with ε at or above the threshold that were held.
    pub stable_held: Option<usize>,
    /// Seconds spent in each stage of the core, in the order the stages first ran.
    pub stage_seconds: Vec<(&'static str, f64)>,
    /// Why the plan holds no stable grasp, in words a user can act on.
    pub reason: Option<String>,
}

impl PlanStats {
    pub(super) fn new(strategy: &'static str, threshold: f64, screen: bool) -> Self {
        PlanStats {
            strategy,
            threshold,
            screened_out: screen.then_some(0),
            ..PlanStats::default()
        }
    }

    /// Adds the time since `start` to `stage`.
    pub(super) fn add_time(&mut self, stage: &'static str, start: Instant) {
        let dt = start.elapsed().as_secs_f64();
        match self.stage_seconds.iter_mut().find(|(s, _)| *s == stage) {
            Some((_, t)) => *t += dt,
            None => self.stage_seconds.push((stage, dt)),
        }
    }

    /// Counts one simulated candidate.
    pub(super) fn count(&mut self, outcome: &GraspOutcome, threshold: f64) {
        match outcome.status {
            GraspStatus::Ok => {
                self.touched += 1;
                let q = outcome.quality.as_ref();
                self.force_closed += usize::from(q.is_some_and(|q| q.force_closure()));
                self.stable += usize::from(epsilon(outcome) >= threshold);
            }
            GraspStatus::StartCollision => self.start_collision += 1,
            GraspStatus::NoContact => self.no_contact += 1,
        }
    }

    /// Counts the shake tests: (ε, held) of every validated grasp.
    pub(super) fn validation_counts(&mut self, results: &[(f64, bool)], threshold: f64) {
        self.validated = Some(results.len());
        self.held = Some(results.iter().filter(|r| r.1).count());
        self.stable_held = Some(results.iter().filter(|r| r.1 && r.0 >= threshold).count());
    }

    /// Fills in the reason when nothing is stable.
    pub(super) fn finish(
        &mut self,
        hand: &HandModel,
        scene: &Scene,
        jaw: Option<&JawStroke>,
    ) -> Result<()> {
        if self.stable == 0 {
            self.reason = Some(self.no_grasp_reason(hand, scene, jaw)?);
        }
        Ok(())
    }

    /// Why a plan holds no stable grasp.
    fn no_grasp_reason(
        &self,
        hand: &HandModel,
        scene: &Scene,
        jaw: Option<&JawStroke>,
    ) -> Result<String> {
        if let (0, Some(jaw)) = (self.candidates, jaw) {
            return Ok(format!(
                "no candidate fits the gripper: every superquadric is wider than its {:.1} mm \
                 opening along each closing direction, and none has an antipodal pair inside it",
                1e3 * jaw.opening
            ));
        }
        if self.candidates == 0 {
            return Ok(
                "no candidate could be generated (spacing larger than the superquadrics?)".into(),
            );
        }
        if self.touched == 0 {
            return Ok(format!(
                "every candidate collided at its start pose or closed on nothing \
                 ({{'start_collision': {}, 'no_contact': {}}})",
                self.start_collision, self.no_contact
            ));
        }
        let zeros = vec![0.0; hand.dofs().len()];
        let span = hand
            .link_poses(&Isometry3::identity(), &zeros)?
            .iter()
            .map(|p| p.translation.vector.norm())
            .fold(0.0, f64::max);
        let aabb = scene.object.local_aabb();
        let size = (aabb.maxs - aabb.mins).max_element();
        if size > 2.0 * span {
            return Ok(format!(
                "the object ({size:.2} m) is much larger than the open hand ({:.2} m): the \
                 fingers cannot reach around it",
                2.0 * span
            ));
        }
        Ok(format!(
            "no grasp reached eps >= {} (best touched grasps are kept)",
            self.threshold
        ))
    }
}
