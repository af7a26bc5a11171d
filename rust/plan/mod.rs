//! The planner (paper §III–IV): candidates on the decomposition tree's superquadrics (or the
//! mesh's surface samples), simulated on the mesh in parallel, with optional screening on the
//! superquadrics and an optional shake test — [`plan`] runs it all in one call.

mod candidates;
mod distinct;
mod options;
mod pipeline;
mod refine;
mod stats;

use nalgebra::Isometry3;
use rayon::prelude::*;

pub use candidates::{superquadric_candidates, surface_candidates, JawStroke};
pub use distinct::{distinct, DISTINCT_ANGLE, DISTINCT_POSITION};
pub use options::{
    PlanOptions, Strategy, DEFAULT_SPACING, DEFAULT_STANDOFF, PAPER_THUMBS, PLAN_TREE_TWO_SIDED,
    THUMB_CHOICES,
};
pub use pipeline::{
    check_graspable, plan, Plan, PlanSource, PlannedGrasp, Progress, Stage, VALIDATE_CHUNK,
};
pub use refine::{
    refine, RefineContext, RefineOptions, RefineSeed, DEFAULT_REFINE_ROTATION,
    DEFAULT_REFINE_ROUNDS, DEFAULT_REFINE_SEEDS, DEFAULT_REFINE_TRANSLATION,
};
pub use stats::PlanStats;

use crate::error::{input_err, Result};
use crate::grasp::{
    epsilon_reaches, simulate_grasp, trimesh, GraspOutcome, HandGeometry, Scene, SimulateOptions,
};
use crate::hand::HandModel;
use crate::superquadric::Superquadric;

/// Simulates every candidate (in parallel; results in candidate order, independent of the
/// number of threads).
pub fn evaluate_candidates(
    hand: &HandModel,
    geometry: &HandGeometry,
    scene: &Scene,
    poses: &[Isometry3<f64>],
    preshape: &[f64],
    opts: &SimulateOptions,
) -> Vec<Result<GraspOutcome>> {
    poses
        .par_iter()
        .map(|pose| {
            crate::interrupt::check()?;
            simulate_grasp(hand, geometry, scene, pose, preshape, opts)
        })
        .collect()
}

/// Segments around a superquadric's tessellation for screening: 2 208 triangles, within
/// 0.5 % of the surface on the decomposition's shapes and cheap to query.
pub const SCREEN_SEGMENTS: usize = 48;

/// Screens the candidates of one superquadric: simulates each on the superquadric itself (with
/// the scene's obstacles) and keeps those whose ε there reaches `stable`. What survives samples
/// the paper's grasp subspace G — the union of the nodes' stable grasps — instead of the
/// superset the approach heuristic produces (paper §III-A). Scored on ε only (no volume), with
/// the torque reference of `scene` — the whole object's centre and radius, as on the mesh: a
/// grasp of one part must resist torques about the object's centre of mass, and measured
/// about the part's own centre twice as many drill candidates passed the screen while fewer
/// of them were stable on the mesh. Returns one flag per candidate, in order, independent of
/// the number of threads.
#[allow(clippy::too_many_arguments)]
pub fn screen_candidates(
    hand: &HandModel,
    geometry: &HandGeometry,
    sq: &Superquadric,
    scene: &Scene,
    poses: &[Isometry3<f64>],
    preshape: &[f64],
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
        scene.obstacles.clone(),
        true,
    )
    .with_frame(scene.frame);
    // Contacts only; the threshold form of ε then decides, exactly and much faster than ε.
    let contacts_only = SimulateOptions {
        score: false,
        volume: false,
        ..opts.clone()
    };
    evaluate_candidates(hand, geometry, &scene, poses, preshape, &contacts_only)
        .into_par_iter()
        .map(|out| epsilon_reaches(hand, &scene, &out?, opts, stable))
        .collect()
}
