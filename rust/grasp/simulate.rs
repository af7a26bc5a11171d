//! Approach, closing and contacts for one candidate grasp.

use nalgebra::{Isometry3, Point3, Translation3, Vector3};
use parry::math::Pose;
use parry::query::ShapeCastOptions;
use rapier3d_f64::parry;

use super::geometry::{ConvexPiece, HandGeometry, Near, Obstacle, Scene};
use super::{CONTACT_MERGE_DISTANCE, CONTACT_THRESHOLD, MAX_APPROACH};
use crate::error::{input_err, Result};
use crate::geometry::glam::{to_glam, to_pose};
use crate::hand::HandModel;
use crate::quality::{grasp_quality, GraspQuality, QualityOptions};

/// Conservative-advancement steps before a motion is declared converged regardless.
const MAX_STEPS: usize = 400;

/// What happened to a candidate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GraspStatus {
    /// The hand closed on the object and touches it.
    Ok,
    /// The hand already overlaps the object or an obstacle at the start pose.
    StartCollision,
    /// The fingers closed without touching the object (empty space, or blocked elsewhere).
    NoContact,
}

impl GraspStatus {
    pub fn as_str(&self) -> &'static str {
        match self {
            GraspStatus::Ok => "ok",
            GraspStatus::StartCollision => "start_collision",
            GraspStatus::NoContact => "no_contact",
        }
    }
}

/// A contact on the object surface: normal **into** the object (the push direction).
#[derive(Debug, Clone, PartialEq)]
pub struct Contact {
    pub point: Point3<f64>,
    pub normal: Vector3<f64>,
    pub link: usize,
}

/// Knobs of [`simulate_grasp`].
#[derive(Debug, Clone)]
pub struct SimulateOptions {
    /// Bodies closer than this touch (GraspIt!'s 0.1 mm by default).
    pub threshold: f64,
    /// Longest approach along the palm's approach axis (GraspIt!'s 1 m).
    pub max_approach: f64,
    pub friction: f64,
    /// Object centre of mass and largest centre-to-vertex distance, for the quality.
    pub centre: Point3<f64>,
    pub max_radius: f64,
    /// Compute the GWS volume as well as ε.
    pub volume: bool,
    /// Score the contacts at all (false: contacts only, `quality` is `None`).
    pub score: bool,
    /// Closing fingers also stop on the rest of the hand (other fingers, the palm), except
    /// where pieces already touch at the start of the closing. Off by default: the shipped
    /// Barrett's box pieces are coarser than the real links, and with them the fingers meet
    /// when closing fully at the 60° preshape.
    pub self_collision: bool,
}

impl Default for SimulateOptions {
    fn default() -> Self {
        SimulateOptions {
            threshold: CONTACT_THRESHOLD,
            max_approach: MAX_APPROACH,
            friction: 1.0,
            centre: Point3::origin(),
            max_radius: 1.0,
            volume: true,
            score: true,
            self_collision: false,
        }
    }
}

/// The simulated grasp.
#[derive(Debug, Clone)]
pub struct GraspOutcome {
    pub status: GraspStatus,
    pub start_pose: Isometry3<f64>,
    /// Palm pose after the approach.
    pub pose: Isometry3<f64>,
    /// DOF values after closing (a breakaway finger reports its first joint's value).
    pub dofs: Vec<f64>,
    pub joints: Vec<f64>,
    pub contacts: Vec<Contact>,
    pub quality: Option<GraspQuality>,
}

struct Posed<'a> {
    geometry: &'a HandGeometry,
    scene: &'a Scene,
}

impl Posed<'_> {
    /// Smallest object gap and smallest obstacle gap of link `l` at link pose `pose`.
    fn link_gaps(&self, l: usize, pose: &Isometry3<f64>) -> (f64, f64) {
        let mut obj = f64::INFINITY;
        let mut obs = f64::INFINITY;
        for (local, piece) in &self.geometry.pieces[l] {
            let p = to_pose(&(pose * local));
            obj = obj.min(self.scene.object_gap(&p, piece));
            obs = obs.min(self.scene.obstacle_gap(&p, piece));
        }
        (obj, obs)
    }

    /// Gap of one posed piece to the object and the obstacles, with the closest point of the
    /// piece and the unit direction towards what it is closest to, when known exactly.
    fn piece_gap(&self, pose: &Isometry3<f64>, piece: &ConvexPiece) -> Near {
        let p = to_pose(pose);
        let object = self.scene.object_near(&p, piece);
        let obstacle = self.scene.obstacle_gap(&p, piece);
        if obstacle < object.gap {
            Near {
                gap: obstacle,
                witness: None,
            }
        } else {
            object
        }
    }

    fn hand_gap(&self, poses: &[Isometry3<f64>]) -> (f64, f64) {
        (0..poses.len()).fold((f64::INFINITY, f64::INFINITY), |(a, b), l| {
            let (x, y) = self.link_gaps(l, &poses[l]);
            (a.min(x), b.min(y))
        })
    }
}

/// Simulates one grasp: see the module documentation and [`GraspOutcome`].
pub fn simulate_grasp(
    hand: &HandModel,
    geometry: &HandGeometry,
    scene: &Scene,
    start: &Isometry3<f64>,
    preshape: &[f64],
    approach: &Vector3<f64>,
    opts: &SimulateOptions,
) -> Result<GraspOutcome> {
    if geometry.pieces.len() != hand.links().len() {
        return Err(input_err!(
            "hand geometry has {} links, the hand {}",
            geometry.pieces.len(),
            hand.links().len()
        ));
    }
    if !(opts.threshold.is_finite() && opts.threshold > 0.0) {
        return Err(input_err!(
            "contact threshold must be positive, got {}",
            opts.threshold
        ));
    }
    if !(opts.max_approach.is_finite() && opts.max_approach >= 0.0) {
        return Err(input_err!(
            "max approach must be non-negative, got {}",
            opts.max_approach
        ));
    }
    let world = Posed { geometry, scene };
    let target = 0.5 * opts.threshold;
    // Motions stop once the gap is within a quarter threshold above the target (half the
    // threshold): inside the contact band, and joint values stable to ~1e-4 rad.
    let converged = 0.25 * opts.threshold;
    let mut q = hand.joint_values(preshape)?;
    let mut dofs = preshape.to_vec();
    let outcome = |status, pose, dofs: Vec<f64>, q: Vec<f64>| GraspOutcome {
        status,
        start_pose: *start,
        pose,
        dofs,
        joints: q,
        contacts: Vec::new(),
        quality: None,
    };
    let poses = hand.link_poses_from_joints(start, &q);
    let (obj, obs) = world.hand_gap(&poses);
    if obj <= 0.0 || obs <= 0.0 {
        return Ok(outcome(GraspStatus::StartCollision, *start, dofs, q));
    }
    // Approach: one exact linear sweep per piece (parry shape casts against the object and the
    // mesh obstacles, closed form against planes), stopping at half the contact threshold.
    let dir = start.rotation * approach.normalize();
    let travel = approach_travel(&world, &poses, &dir, target, opts.max_approach);
    let palm = Translation3::from(dir * travel) * start;
    // Closing, one DOF at a time (fingers do not touch each other's paths).
    for (d, dof) in hand.dofs().iter().enumerate() {
        if !dof.closes {
            continue;
        }
        let driven: Vec<(usize, f64)> = dof.joints.clone();
        let mut frozen = vec![false; driven.len()];
        // For each link, which of this DOF's joints move it.
        let movers: Vec<Vec<usize>> = (0..hand.links().len())
            .map(|l| {
                let mut out = Vec::new();
                let mut cur = l;
                while let Some(j) = hand.links()[cur].parent_joint {
                    if let Some(k) = driven.iter().position(|&(dj, _)| dj == j) {
                        out.push(k);
                    }
                    cur = hand.joints()[j].parent;
                }
                out
            })
            .collect();
        // The rest of the hand, still while this DOF closes: the moving links must not pass
        // through it either. Pairs that already touch here (neighbours at a joint, pieces
        // modelled overlapping) are left out.
        let here = hand.link_poses_from_joints(&palm, &q);
        let still: Vec<(Isometry3<f64>, &ConvexPiece)> = (0..hand.links().len())
            .filter(|&l| opts.self_collision && movers[l].is_empty())
            .flat_map(|l| {
                let pose = here[l];
                geometry.pieces[l]
                    .iter()
                    .map(move |(local, piece)| (pose * local, piece))
            })
            .collect();
        let self_pairs: Vec<Vec<Vec<usize>>> = (0..hand.links().len())
            .map(|l| {
                if movers[l].is_empty() {
                    return Vec::new();
                }
                geometry.pieces[l]
                    .iter()
                    .map(|(local, piece)| {
                        let pose = to_pose(&(here[l] * local));
                        (0..still.len())
                            .filter(|&s| {
                                pieces_gap(&pose, piece, &still[s].0, still[s].1) > opts.threshold
                            })
                            .collect()
                    })
                    .collect()
            })
            .collect();
        // How near piece i of link l, posed at `pose`, is to the object, the obstacles and the
        // rest of the hand.
        let clearance = |l: usize, i: usize, pose: &Isometry3<f64>, piece: &ConvexPiece| {
            let mut near = world.piece_gap(pose, piece);
            let p = to_pose(pose);
            for &s in &self_pairs[l][i] {
                let gap = pieces_gap(&p, piece, &still[s].0, still[s].1);
                if gap < near.gap {
                    near = Near { gap, witness: None };
                }
            }
            near
        };
        // Largest step allowed after an overshoot (halved at each one).
        let mut max_step = f64::INFINITY;
        let mut last: Option<(Vec<f64>, f64)> = None;
        let mut lower: Vec<Vec<Option<f64>>> = geometry
            .pieces
            .iter()
            .map(|p| vec![None; p.len()])
            .collect();
        for _ in 0..MAX_STEPS {
            let at_limit = |k: usize, q: &[f64]| {
                let (j, r) = driven[k];
                let joint = &hand.joints()[j];
                if r > 0.0 {
                    q[j] >= joint.upper
                } else {
                    q[j] <= joint.lower
                }
            };
            // While the joints move together (nothing frozen yet) the DOF stops when any of
            // them reaches its limit, as a coupled motor does; after a breakaway the joints
            // beyond the contact run on to their own limits.
            let coupled = !frozen.iter().any(|&f| f);
            let active: Vec<usize> = (0..driven.len())
                .filter(|&k| !frozen[k] && !at_limit(k, &q))
                .collect();
            if (coupled && (0..driven.len()).any(|k| at_limit(k, &q))) || active.is_empty() {
                // Done at the limits, unless the bold step that got here overshot into
                // something: then back to half of it.
                if let Some((q_prev, step)) = last.take() {
                    let poses = hand.link_poses_from_joints(&palm, &q);
                    let overshot = (0..hand.links().len()).any(|l| {
                        !movers[l].is_empty()
                            && geometry.pieces[l]
                                .iter()
                                .enumerate()
                                .any(|(i, (local, piece))| {
                                    clearance(l, i, &(poses[l] * local), piece).gap <= 0.0
                                })
                    });
                    if overshot {
                        q = q_prev;
                        max_step = 0.5 * step;
                        lower.iter_mut().flatten().for_each(|b| *b = None);
                        continue;
                    }
                }
                break;
            }
            let poses = hand.link_poses_from_joints(&palm, &q);
            let mut safe = f64::INFINITY;
            let mut bold = f64::INFINITY;
            let mut touched = None;
            let mut overlap = false;
            // The moving pieces with their joint axes (signed ratio, a point on the axis,
            // direction) and their largest point speed per unit DOF, Σ |ratio| · distance from
            // the axis line.
            let mut candidates = Vec::new();
            for (l, m) in movers.iter().enumerate() {
                // Every piece the last step may have moved is checked; only the active joints
                // move it in the next one.
                if m.iter().all(|&k| frozen[k]) {
                    continue;
                }
                let moving: Vec<usize> = m.iter().copied().filter(|k| active.contains(k)).collect();
                let axes: Vec<(f64, Vector3<f64>, Vector3<f64>)> = moving
                    .iter()
                    .map(|&k| {
                        let (j, r) = driven[k];
                        let joint = &hand.joints()[j];
                        let frame = &poses[joint.child];
                        (
                            r,
                            frame.translation.vector,
                            frame.rotation * joint.axis.into_inner(),
                        )
                    })
                    .collect();
                for (i, (local, piece)) in geometry.pieces[l].iter().enumerate() {
                    let pose = poses[l] * local;
                    let speed: f64 = axes
                        .iter()
                        .map(|(r, origin, axis)| {
                            r.abs() * piece.reach_from_line(&pose, origin, axis)
                        })
                        .sum::<f64>()
                        .max(1e-12);
                    // A valid lower bound of the gap from the last step (the gap then, less the
                    // farthest any point moved) lets a piece that cannot limit the step skip
                    // its exact query.
                    let bound_step = lower[l][i].map_or(0.0, |lb: f64| (lb - target) / speed);
                    candidates.push((bound_step, l, i, pose, piece, axes.clone(), speed));
                }
            }
            candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
            let mut gaps: Vec<(usize, usize, f64, f64)> = Vec::with_capacity(candidates.len());
            for (bound_step, l, i, pose, piece, axes, speed) in candidates {
                if let Some(lb) = lower[l][i] {
                    if lb > target + converged && bound_step >= bold {
                        safe = safe.min(bound_step);
                        gaps.push((l, i, lb, speed));
                        continue;
                    }
                }
                let near = clearance(l, i, &pose, piece);
                if near.gap <= 0.0 {
                    overlap = true;
                    continue;
                }
                gaps.push((l, i, near.gap, speed));
                let gap = near.gap - target;
                if gap <= converged {
                    touched.get_or_insert(l);
                    continue;
                }
                // Conservative: no point of the piece moves farther than its gap.
                safe = safe.min(gap / speed);
                // Bold: a Newton step on the gap at the closest point (its closing rate along
                // the separation), aimed at the middle of the contact band, but no point moving
                // farther than half the piece's thickness: a piece cannot jump across a
                // surface, so an overshoot shows as an overlap.
                let newton = near.witness.map_or(f64::INFINITY, |(x, towards)| {
                    let rate: f64 = axes
                        .iter()
                        .map(|(r, origin, axis)| r * axis.cross(&(x - origin)).dot(&towards))
                        .sum();
                    if rate > 1e-12 {
                        (gap - 0.5 * converged) / rate
                    } else {
                        f64::INFINITY
                    }
                });
                let cap = gap.max(piece.half_thickness()) / speed;
                bold = bold.min(newton.min(cap).max(gap / speed));
            }
            if overlap {
                // The last bold step overshot: go back and try half of it.
                match last.take() {
                    Some((q_prev, step)) => {
                        q = q_prev;
                        max_step = 0.5 * step;
                        lower.iter_mut().flatten().for_each(|b| *b = None);
                        continue;
                    }
                    None => break,
                }
            }
            // The configuration is verified: nothing to go back to any more.
            last = None;
            if let Some(l) = touched {
                // Breakaway: a contact stops the joints that move the touching link; the
                // joints beyond it keep closing. Without breakaway the finger stops.
                if dof.breakaway {
                    for &k in &movers[l] {
                        frozen[k] = true;
                    }
                } else {
                    frozen.iter_mut().for_each(|f| *f = true);
                }
                last = None;
                max_step = f64::INFINITY;
                continue;
            }
            // The bold step, never below the always-safe one.
            let mut step = bold.min(max_step).max(safe);
            // Do not step past a joint limit.
            for &k in &active {
                let (j, r) = driven[k];
                let joint = &hand.joints()[j];
                let room = if r > 0.0 {
                    joint.upper - q[j]
                } else {
                    q[j] - joint.lower
                };
                step = step.min(room / r.abs());
            }
            if !step.is_finite() {
                break;
            }
            last = (step > safe).then(|| (q.clone(), step));
            for (l, i, gap, speed) in gaps {
                lower[l][i] = Some(gap - speed * step);
            }
            for &k in &active {
                let (j, r) = driven[k];
                let joint = &hand.joints()[j];
                q[j] = (q[j] + r * step).clamp(joint.lower, joint.upper);
            }
        }
        // Out of steps right after a bold one: fall back to where the last safe state was.
        if let Some((q_prev, _)) = last {
            q = q_prev;
        }
        let (j0, r0) = driven[0];
        dofs[d] = q[j0] / r0;
    }
    let poses = hand.link_poses_from_joints(&palm, &q);
    let contacts = collect_contacts(&world, &poses, opts.threshold);
    let status = if contacts.is_empty() {
        GraspStatus::NoContact
    } else {
        GraspStatus::Ok
    };
    let quality = if contacts.is_empty() || !opts.score {
        None
    } else {
        let pts: Vec<Point3<f64>> = contacts.iter().map(|c| c.point).collect();
        let nrm: Vec<Vector3<f64>> = contacts.iter().map(|c| c.normal).collect();
        let qopts = QualityOptions {
            friction: opts.friction,
            volume: opts.volume,
            ..QualityOptions::default()
        };
        Some(grasp_quality(
            &pts,
            &nrm,
            &opts.centre,
            opts.max_radius,
            &qopts,
        )?)
    };
    Ok(GraspOutcome {
        status,
        start_pose: *start,
        pose: palm,
        dofs,
        joints: q,
        contacts,
        quality,
    })
}

/// Distance between two posed convex pieces (0 when they overlap).
fn pieces_gap(a: &Pose, pa: &ConvexPiece, b: &Isometry3<f64>, pb: &ConvexPiece) -> f64 {
    parry::query::distance(a, pa.shape(), &to_pose(b), pb.shape())
        .map(|d| d.distance)
        .unwrap_or(0.0)
}

/// How far the hand at `poses` can move along `dir` before some piece comes within `target`
/// of the object or an obstacle (at most `max_travel`).
fn approach_travel(
    world: &Posed,
    poses: &[Isometry3<f64>],
    dir: &Vector3<f64>,
    target: f64,
    max_travel: f64,
) -> f64 {
    let vel = parry::math::Vector::new(dir.x, dir.y, dir.z);
    let zero = parry::math::Vector::ZERO;
    let options = ShapeCastOptions {
        max_time_of_impact: max_travel,
        target_distance: target,
        stop_at_penetration: true,
        compute_impact_geometry_on_penetration: false,
    };
    let mut travel = max_travel;
    // Obstacles first (planes in closed form), then the object: every piece swept against
    // the object's outer bound (cheap), and the exact mesh sweeps in order of those lower
    // bounds, each starting just short of where its bound is hit and stopping at the best hit
    // so far, so most pieces need no exact sweep at all.
    let mut pieces: Vec<(f64, Pose, &ConvexPiece)> = Vec::new();
    for (l, pose) in poses.iter().enumerate() {
        for (local, piece) in &world.geometry.pieces[l] {
            let p = to_pose(&(pose * local));
            for ob in &world.scene.obstacles {
                match ob {
                    Obstacle::Mesh(m) => {
                        let hit = parry::query::cast_shapes(
                            &p,
                            vel,
                            piece.shape(),
                            &Pose::IDENTITY,
                            zero,
                            m.as_ref(),
                            options,
                        );
                        if let Ok(Some(h)) = hit {
                            travel = travel.min(h.time_of_impact);
                        }
                    }
                    Obstacle::Plane { normal, .. } => {
                        let n = normal.normalize();
                        let closing = -n.dot(dir);
                        if closing > 0.0 {
                            let gap = Scene::gap_to(ob, &p, piece);
                            travel = travel.min(((gap - target) / closing).max(0.0));
                        }
                    }
                }
            }
            if let Some(t) = world.scene.hull_cast(&p, vel, piece, options) {
                pieces.push(((t - 2.0 * target).max(0.0), p, piece));
            }
        }
    }
    pieces.sort_by(|a, b| a.0.total_cmp(&b.0));
    for (skip, p, piece) in pieces {
        if skip >= travel {
            break;
        }
        let ahead = Pose::from_parts(p.translation + vel * skip, p.rotation);
        let hit = parry::query::cast_shapes(
            &ahead,
            vel,
            piece.shape(),
            &Pose::IDENTITY,
            zero,
            &world.scene.object,
            ShapeCastOptions {
                max_time_of_impact: travel - skip,
                ..options
            },
        );
        if let Ok(Some(h)) = hit {
            travel = travel.min(skip + h.time_of_impact);
        }
    }
    travel.max(0.0)
}

/// Contacts between the posed links and the object: the closest point of every touching piece
/// plus its vertices that lie on the surface (a flat pad gives several), merged within 3 mm.
fn collect_contacts(world: &Posed, poses: &[Isometry3<f64>], threshold: f64) -> Vec<Contact> {
    let reach = 2.0 * threshold;
    let mut out: Vec<Contact> = Vec::new();
    for (l, pose) in poses.iter().enumerate() {
        let mut mine: Vec<Contact> = Vec::new();
        for (local, piece) in &world.geometry.pieces[l] {
            let p: Pose = to_pose(&(pose * local));
            let near = world.scene.object_near(&p, piece);
            if near.gap > reach {
                continue;
            }
            let mut probes: Vec<parry::math::Vector> =
                near.witness.map(|(a, _)| to_glam(&a)).into_iter().collect();
            probes.extend(
                piece
                    .probe_points()
                    .into_iter()
                    .map(|v| p.transform_point(v)),
            );
            for x in probes {
                // A piece that does not cross the surface keeps its vertices outside, so
                // probes beyond the contact reach are no contacts.
                let Some((y, outward)) = world.scene.surface_point(x, reach) else {
                    continue;
                };
                let point = Point3::from(y);
                if mine
                    .iter()
                    .any(|c| (c.point - point).norm() < CONTACT_MERGE_DISTANCE)
                {
                    continue;
                }
                mine.push(Contact {
                    point,
                    normal: -outward,
                    link: l,
                });
            }
        }
        out.extend(mine);
    }
    out
}
