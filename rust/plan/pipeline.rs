//! The planner in one call: candidates → (screening) → simulation on the mesh → (shake test).

use std::time::Instant;

use nalgebra::{Isometry3, Matrix4, Point3, Vector3};

use super::candidates::{superquadric_candidates, surface_candidates, thumb_axes, JawStroke};
use super::distinct::{distinct, DISTINCT_ANGLE, DISTINCT_POSITION};
use super::options::{PlanOptions, Strategy};
use super::refine::{refine, RefineContext, RefineSeed};
use super::stats::PlanStats;
use crate::decompose::DecompositionTree;
use crate::error::{input_err, Error, Result};
use crate::geometry::{isometry_from_matrix, principal_axes};
use crate::grasp::{GraspOutcome, GraspStatus, HandGeometry, Scene, GRASPABLE_EXTENT};
use crate::hand::HandModel;
use crate::validate::{validate_grasps, DynamicObject, ShakeResult};

/// Grasps shake-tested between two progress reports.
pub const VALIDATE_CHUNK: usize = 64;

/// Where a plan's candidates come from.
#[derive(Debug, Clone, Copy)]
pub enum PlanSource<'a> {
    /// The nodes of a decomposition tree (strategies tree, greedy and level).
    Tree(&'a DecompositionTree),
    /// Surface samples of the mesh with outward normals (the uniform baseline).
    Surface {
        /// Points on the mesh surface, object frame (m).
        points: &'a [Point3<f64>],
        /// Their outward unit normals.
        normals: &'a [Vector3<f64>],
    },
}

/// A stage of the planner, as reported to the progress callback.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Candidates simulated on the mesh (counted in tree nodes, or levels for greedy).
    Simulate,
    /// Best grasps refined (counted in rounds).
    Refine,
    /// Grasps shake-tested (counted in grasps).
    Validate,
}

impl Stage {
    /// The stage's name.
    pub fn as_str(&self) -> &'static str {
        match self {
            Stage::Simulate => "simulate",
            Stage::Refine => "refine",
            Stage::Validate => "validate",
        }
    }
}

/// Called as the work advances with (stage, done, total); an error stops the plan and is
/// returned by it (an interrupt, say).
pub type Progress<'p> = dyn FnMut(Stage, usize, usize) -> Result<()> + 'p;

/// A grasp that touched the object, with where its candidate came from.
#[derive(Debug, Clone)]
pub struct PlannedGrasp {
    /// The simulated grasp (its `start_pose` is the rigid transform of `start`).
    pub outcome: GraspOutcome,
    /// The candidate's start pose as a 4×4 matrix: re-simulating from it repeats the grasp bit
    /// for bit.
    pub start: Matrix4<f64>,
    /// The tree node the candidate was placed on (`None` for the uniform baseline).
    pub node: Option<usize>,
    /// That node's level (the smallest cut it belongs to).
    pub level: Option<usize>,
    /// The preshape the hand closed from (DOF values).
    pub preshape: Vec<f64>,
    /// Whether refinement found it: a local search's improvement on one of the best grasps,
    /// which keeps that grasp's node and level.
    pub refined: bool,
    /// The shake test, when the plan validates.
    pub validation: Option<ShakeResult>,
}

/// What [`plan`] found: the touched grasps in candidate order (ranking is the caller's), and
/// the counts.
#[derive(Debug, Clone)]
pub struct Plan {
    /// Grasps that touched the object, in the order their candidates were generated.
    pub grasps: Vec<PlannedGrasp>,
    /// Counts, timings and, without a stable grasp, the reason.
    pub stats: PlanStats,
}

/// One batch of candidates: start matrices, the node they came from, the preshape they close
/// from (an index into the plan's preshapes).
struct Batch {
    starts: Vec<Matrix4<f64>>,
    node: Option<usize>,
    level: Option<usize>,
    preshape: usize,
}

/// The planner's working state.
struct Planner<'a, 'p> {
    hand: &'a HandModel,
    geometry: &'a HandGeometry,
    scene: &'a Scene,
    opts: &'a PlanOptions,
    /// The preshapes every candidate closes from (the default first).
    preshapes: Vec<Vec<f64>>,
    /// The parallel jaw's stroke, for a gripper.
    jaw: Option<JawStroke>,
    progress: &'a mut Progress<'p>,
    stats: PlanStats,
    grasps: Vec<PlannedGrasp>,
}

/// Plans grasps of `hand` on the scene's object from `source` (see [`PlanOptions`]): candidates
/// on every tree node (or the surface samples), optionally screened on their superquadric,
/// simulated on the mesh in parallel, optionally shake-tested. Results do not depend on the
/// number of threads.
pub fn plan(
    hand: &HandModel,
    geometry: &HandGeometry,
    scene: &Scene,
    source: PlanSource<'_>,
    opts: &PlanOptions,
    progress: &mut Progress<'_>,
) -> Result<Plan> {
    opts.check()?;
    check_graspable(scene)?;
    let preshapes = preshapes(hand, opts)?;
    let jaw = JawStroke::of(hand, geometry, &preshapes[0])?;
    let mut planner = Planner {
        hand,
        geometry,
        scene,
        opts,
        preshapes,
        jaw,
        progress,
        stats: PlanStats::new(opts.strategy.name(), opts.threshold, opts.screen),
        grasps: Vec::new(),
    };
    match (opts.strategy, source) {
        (Strategy::Uniform, PlanSource::Surface { points, normals }) => {
            planner.plan_surface(points, normals)?
        }
        (Strategy::Uniform, PlanSource::Tree(_)) => {
            return Err(Error::Input(
                "the uniform strategy plans on surface samples, not on a tree".into(),
            ))
        }
        (_, PlanSource::Surface { .. }) => {
            return Err(Error::Input(format!(
                "strategy {:?} needs a decomposition tree",
                opts.strategy.name()
            )))
        }
        (Strategy::Greedy, PlanSource::Tree(tree)) => planner.plan_greedy(tree)?,
        (Strategy::Level(m), PlanSource::Tree(tree)) => {
            if m > tree.leaf_count() {
                return Err(input_err!(
                    "level={m} is beyond the tree's {} leaves (the cloud allowed no more of \
                     the n = {} asked for)",
                    tree.leaf_count(),
                    opts.leaves
                ));
            }
            let nodes: Vec<usize> = tree.cut(m)?.iter().map(|n| n.id).collect();
            planner.plan_nodes(tree, &nodes)?
        }
        (Strategy::Tree, PlanSource::Tree(tree)) => {
            let nodes: Vec<usize> = tree.nodes().iter().map(|n| n.id).collect();
            planner.plan_nodes(tree, &nodes)?
        }
    }
    if opts.refine.enabled() {
        planner.refine()?;
    }
    if opts.validate || opts.validate_best.is_some() {
        planner.validate()?;
    }
    let Planner {
        mut stats,
        grasps,
        jaw: planner_jaw,
        ..
    } = planner;
    stats.finish(hand, scene, planner_jaw.as_ref())?;
    Ok(Plan { grasps, stats })
}

/// A `MeshError` unless the scene's object is of graspable size ([`GRASPABLE_EXTENT`]): else its
/// units are wrong. [`plan`] checks it first; the Python layer also asks before it decomposes.
pub fn check_graspable(scene: &Scene) -> Result<()> {
    let aabb = scene.object.local_aabb();
    let extent = (aabb.maxs - aabb.mins).max_element();
    let (lo, hi) = GRASPABLE_EXTENT;
    if !(lo..=hi).contains(&extent) {
        let across = if (1e-3..1e4).contains(&extent) {
            format!("{extent:.4}")
        } else {
            format!("{extent:.2e}")
        };
        return Err(Error::Mesh(format!(
            "the object is {across} m across, outside the graspable range {lo}-{hi} m: check \
             its units (sg.load_mesh converts mm, cm and inches)"
        )));
    }
    Ok(())
}

/// The preshapes of a plan: the hand's default with the DOF named "spread" set to
/// `opts.spread` when given, else the hand's preshape list with `opts.preshapes`, else its
/// default.
fn preshapes(hand: &HandModel, opts: &PlanOptions) -> Result<Vec<Vec<f64>>> {
    if opts.spread.is_none() && opts.preshapes {
        return Ok(hand.preshapes());
    }
    let mut dofs = hand.default_dofs();
    if let Some(s) = opts.spread {
        let d = hand
            .dofs()
            .iter()
            .position(|d| d.name == "spread")
            .ok_or_else(|| Error::Input(format!("hand {:?} has no 'spread' dof", hand.name)))?;
        dofs[d] = s;
    }
    hand.check_dof_values(&dofs)?;
    Ok(vec![dofs])
}

impl Planner<'_, '_> {
    /// The uniform baseline: one batch from the surface samples.
    fn plan_surface(&mut self, points: &[Point3<f64>], normals: &[Vector3<f64>]) -> Result<()> {
        if points.len() != normals.len() {
            return Err(Error::Input(format!(
                "{} surface points but {} normals",
                points.len(),
                normals.len()
            )));
        }
        if points.len() < 3 {
            return Err(Error::Input(format!(
                "the uniform strategy needs at least 3 surface samples, got {}",
                points.len()
            )));
        }
        let t = Instant::now();
        // The reference axes of the thumb orientations, smallest spread first.
        let mut axes = principal_axes(points).axes.to_vec();
        axes.reverse();
        let frame = self.hand.grasp_frame();
        let poses = surface_candidates(
            points,
            normals,
            &thumb_axes(&axes, self.opts.thumbs),
            self.opts.standoff,
            &frame.approach,
            &frame.thumb,
        );
        self.stats.add_time("candidates", t);
        let starts: Vec<Matrix4<f64>> = poses.iter().map(|p| p.to_homogeneous()).collect();
        let total = self.preshapes.len();
        for preshape in 0..total {
            let batch = Batch {
                starts: starts.clone(),
                node: None,
                level: None,
                preshape,
            };
            self.simulate(batch, None)?;
            (self.progress)(Stage::Simulate, preshape + 1, total)?;
        }
        Ok(())
    }

    /// The candidates of tree nodes, one batch per node and preshape.
    fn batches(&mut self, tree: &DecompositionTree, nodes: &[usize]) -> Result<Vec<Batch>> {
        let t = Instant::now();
        let frame = self.hand.grasp_frame();
        let mut out = Vec::new();
        for &id in nodes {
            let node = &tree.nodes()[id];
            let poses = superquadric_candidates(
                &node.superquadric,
                self.opts.spacing,
                self.opts.standoff,
                &frame.approach,
                &frame.thumb,
                self.jaw.as_ref(),
                self.opts.thumbs,
            )?;
            let starts: Vec<Matrix4<f64>> = poses.iter().map(|p| p.to_homogeneous()).collect();
            for preshape in 0..self.preshapes.len() {
                out.push(Batch {
                    starts: starts.clone(),
                    node: Some(id),
                    level: Some(node.level),
                    preshape,
                });
            }
        }
        self.stats.add_time("candidates", t);
        Ok(out)
    }

    /// Strategies tree and level: every node in `nodes`.
    fn plan_nodes(&mut self, tree: &DecompositionTree, nodes: &[usize]) -> Result<()> {
        let batches = self.batches(tree, nodes)?;
        let total = batches.len();
        for (done, batch) in batches.into_iter().enumerate() {
            self.simulate(batch, Some(tree))?;
            (self.progress)(Stage::Simulate, done + 1, total)?;
        }
        Ok(())
    }

    /// Strategy greedy: level by level, stopping at the first that holds a stable grasp.
    fn plan_greedy(&mut self, tree: &DecompositionTree) -> Result<()> {
        let n = tree.leaf_count();
        let mut seen = vec![false; tree.nodes().len()];
        for m in 1..=n {
            let new: Vec<usize> = tree
                .cut(m)?
                .iter()
                .map(|node| node.id)
                .filter(|&id| !std::mem::replace(&mut seen[id], true))
                .collect();
            for batch in self.batches(tree, &new)? {
                self.simulate(batch, Some(tree))?;
            }
            (self.progress)(Stage::Simulate, m, n)?;
            self.stats.levels_planned = Some(m);
            let stable = self.opts.threshold;
            if self.grasps.iter().any(|g| epsilon(&g.outcome) >= stable) {
                break;
            }
        }
        Ok(())
    }

    /// Screens (when asked and the batch has a node) and simulates one batch.
    fn simulate(&mut self, mut batch: Batch, tree: Option<&DecompositionTree>) -> Result<()> {
        self.stats.candidates += batch.starts.len();
        let starts: Vec<Isometry3<f64>> = batch
            .starts
            .iter()
            .map(|m| {
                isometry_from_matrix(m)
                    .ok_or_else(|| Error::Plan("internal: a candidate pose is not rigid".into()))
            })
            .collect::<Result<_>>()?;
        let mut starts = starts;
        if let (true, Some(tree), Some(node)) = (self.opts.screen, tree, batch.node) {
            if !starts.is_empty() {
                let t = Instant::now();
                let keep = super::screen_candidates(
                    self.hand,
                    self.geometry,
                    &tree.nodes()[node].superquadric,
                    self.scene,
                    &starts,
                    &self.preshapes[batch.preshape],
                    &self.opts.simulate,
                    self.opts.screen_threshold,
                )?;
                self.stats.add_time("screen", t);
                let dropped = keep.iter().filter(|k| !**k).count();
                *self.stats.screened_out.get_or_insert(0) += dropped;
                let mut k = keep.iter();
                batch.starts.retain(|_| *k.next().unwrap_or(&false));
                let mut k = keep.iter();
                starts.retain(|_| *k.next().unwrap_or(&false));
            }
        }
        if starts.is_empty() {
            return Ok(());
        }
        let t = Instant::now();
        let outs = super::evaluate_candidates(
            self.hand,
            self.geometry,
            self.scene,
            &starts,
            &self.preshapes[batch.preshape],
            &self.opts.simulate,
        )
        .into_iter()
        .collect::<Result<Vec<_>>>()?;
        self.stats.add_time("simulate", t);
        self.stats.simulated += starts.len();
        for (outcome, start) in outs.into_iter().zip(batch.starts) {
            self.stats.count(&outcome, self.opts.threshold);
            if outcome.status == GraspStatus::Ok {
                self.grasps.push(PlannedGrasp {
                    outcome,
                    start,
                    node: batch.node,
                    level: batch.level,
                    preshape: self.preshapes[batch.preshape].clone(),
                    refined: false,
                    validation: None,
                });
            }
        }
        Ok(())
    }

    /// Refines the best distinct force-closed grasps (see [`super::refine`]) and adds each
    /// improved one as a new grasp from its seed's node.
    fn refine(&mut self) -> Result<()> {
        let t = Instant::now();
        let sources = self.best_distinct(self.opts.refine.seeds, true)?;
        let mut seeds: Vec<RefineSeed> = sources
            .iter()
            .map(|&i| {
                let g = &self.grasps[i];
                RefineSeed::new(g.start, g.preshape.clone(), g.outcome.clone())
            })
            .collect();
        let ctx = RefineContext {
            hand: self.hand,
            geometry: self.geometry,
            scene: self.scene,
            simulate: &self.opts.simulate,
        };
        let simulated = refine(&ctx, &mut seeds, &self.opts.refine, self.progress)?;
        let mut improved = 0;
        for (seed, &i) in seeds.into_iter().zip(&sources) {
            if !seed.improved {
                continue;
            }
            improved += 1;
            let (node, level) = (self.grasps[i].node, self.grasps[i].level);
            self.grasps.push(PlannedGrasp {
                start: seed.start,
                outcome: seed.outcome,
                node,
                level,
                preshape: seed.preshape,
                refined: true,
                validation: None,
            });
        }
        self.stats.refine_simulated = Some(simulated);
        self.stats.refined = Some(improved);
        self.stats.add_time("refine", t);
        Ok(())
    }

    /// Indices of the `k` best distinct grasps: best ε first, ties in candidate order (a
    /// stable sort, the order the caller ranks them in), distinct as `GraspPlan.distinct`
    /// picks them from the returned poses; with `force_closed`, among those with ε > 0 only.
    fn best_distinct(&self, k: usize, force_closed: bool) -> Result<Vec<usize>> {
        let mut order: Vec<usize> = (0..self.grasps.len())
            .filter(|&i| !force_closed || epsilon(&self.grasps[i].outcome) > 0.0)
            .collect();
        order.sort_by(|&a, &b| {
            epsilon(&self.grasps[b].outcome).total_cmp(&epsilon(&self.grasps[a].outcome))
        });
        let poses: Vec<Isometry3<f64>> = order
            .iter()
            .map(|&i| returned_pose(&self.grasps[i].outcome.pose))
            .collect();
        let approach = self.hand.grasp_frame().approach;
        let picked = distinct(&poses, &approach, k, DISTINCT_POSITION, DISTINCT_ANGLE)?;
        Ok(picked.iter().map(|&p| order[p]).collect())
    }

    /// Shake-tests the returned grasps (every one, or the `validate_best` best distinct), in
    /// chunks between progress reports.
    fn validate(&mut self) -> Result<()> {
        let chosen: Vec<usize> = match self.opts.validate_best {
            Some(k) => self.best_distinct(k, false)?,
            None => (0..self.grasps.len()).collect(),
        };
        if chosen.is_empty() {
            self.stats.validation_counts(&[], self.opts.threshold);
            return Ok(());
        }
        let t = Instant::now();
        let object = DynamicObject::from_trimesh(&self.scene.object, self.scene.closed)?;
        let shake = crate::validate::ShakeOptions {
            friction: self.opts.simulate.friction_for(self.hand),
            seed: self.opts.seed,
            ..self.opts.shake.clone()
        };
        let held: Vec<(Isometry3<f64>, Vec<f64>)> = chosen
            .iter()
            .map(|&i| {
                let g = &self.grasps[i].outcome;
                (returned_pose(&g.pose), g.joints.clone())
            })
            .collect();
        let mut done = 0;
        for chunk in held.chunks(VALIDATE_CHUNK) {
            let results = validate_grasps(self.hand, self.geometry, &object, chunk, &shake)
                .into_iter()
                .collect::<Result<Vec<_>>>()?;
            for (&i, r) in chosen[done..].iter().zip(results) {
                self.grasps[i].validation = Some(r);
            }
            done += chunk.len();
            (self.progress)(Stage::Validate, done, held.len())?;
        }
        self.stats.add_time("validate", t);
        let results: Vec<(f64, bool)> = chosen
            .iter()
            .map(|&i| {
                let g = &self.grasps[i];
                (
                    epsilon(&g.outcome),
                    g.validation.as_ref().is_some_and(|v| v.held),
                )
            })
            .collect();
        self.stats.validation_counts(&results, self.opts.threshold);
        Ok(())
    }
}

/// The palm pose as a caller holding the grasp's returned 4×4 matrix passes it back (the
/// matrix's round trip moves the rotation by about 1e-16, which can tip a comparison made
/// exactly at a threshold, such as the distinct rule's 20°).
fn returned_pose(pose: &Isometry3<f64>) -> Isometry3<f64> {
    isometry_from_matrix(&pose.to_homogeneous()).unwrap_or(*pose)
}

/// ε of a simulated grasp (0 without a quality).
pub(crate) fn epsilon(outcome: &GraspOutcome) -> f64 {
    outcome.quality.as_ref().map_or(0.0, |q| q.epsilon)
}
