//! Approach, closing and contacts for one candidate grasp.

use nalgebra::{Isometry3, Point3, Translation3, Vector3};

use super::approach::approach_travel;
use super::closing::Closing;
use super::contacts::{collect_contacts, Contact};
use super::geometry::{HandGeometry, Scene};
use super::parallel_jaw::ParallelJaw;
use super::{CONTACT_THRESHOLD, MAX_APPROACH};
use crate::error::{input_err, non_negative, Error, Result};
use crate::geometry::glam::to_pose;
use crate::hand::{Dof, HandModel};
use crate::quality::{
    epsilon_at_least, friction_problem, grasp_quality, GraspQuality, QualityOptions,
};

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
    /// The status's name, as Python sees it.
    pub fn as_str(&self) -> &'static str {
        match self {
            GraspStatus::Ok => "ok",
            GraspStatus::StartCollision => "start_collision",
            GraspStatus::NoContact => "no_contact",
        }
    }

    /// The status of a name ([`GraspStatus::as_str`]), or an input error naming the three.
    pub fn from_name(name: &str) -> Result<Self> {
        [
            GraspStatus::Ok,
            GraspStatus::StartCollision,
            GraspStatus::NoContact,
        ]
        .into_iter()
        .find(|s| s.as_str() == name)
        .ok_or_else(|| {
            Error::Input(format!(
                "unknown grasp status {name:?} (ok, start_collision or no_contact)"
            ))
        })
    }
}

/// Knobs of [`simulate_grasp`]; the defaults are GraspIt!'s autoGrasp.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulateOptions {
    /// Bodies closer than this touch (m; GraspIt!'s 0.1 mm).
    pub contact_threshold: f64,
    /// Longest approach along the palm's approach axis (m; GraspIt!'s 1 m).
    pub max_approach: f64,
    /// Coulomb friction of the contacts for ε; `None`: the hand's (its grasp spec).
    pub friction: Option<f64>,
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
            contact_threshold: CONTACT_THRESHOLD,
            max_approach: MAX_APPROACH,
            friction: None,
            volume: true,
            score: true,
            self_collision: false,
        }
    }
}

impl SimulateOptions {
    /// Checks every option (the one place they are checked).
    pub fn check(&self) -> Result<()> {
        if !(self.contact_threshold.is_finite() && self.contact_threshold > 0.0) {
            return Err(input_err!(
                "contact threshold must be positive, got {}",
                self.contact_threshold
            ));
        }
        non_negative("max approach", self.max_approach)?;
        if let Some(problem) = self.friction.and_then(friction_problem) {
            return Err(Error::Input(problem));
        }
        Ok(())
    }

    /// These options with the volume deferred: the same options without the eager volume, and,
    /// when these asked for it, the scoring that computes it later (for callers that may never
    /// read it).
    pub fn defer_volume(
        &self,
        hand: &HandModel,
        scene: &Scene,
    ) -> (SimulateOptions, Option<ContactScoring>) {
        let deferred = self.volume.then(|| ContactScoring::new(hand, scene, self));
        let eager = SimulateOptions {
            volume: false,
            ..self.clone()
        };
        (eager, deferred)
    }

    /// The friction used with `hand`: the option's, or else the hand's.
    pub fn friction_for(&self, hand: &HandModel) -> f64 {
        self.friction.unwrap_or(hand.grasp_frame().friction)
    }
}

/// The simulated grasp.
#[derive(Debug, Clone)]
pub struct GraspOutcome {
    /// What happened to the candidate.
    pub status: GraspStatus,
    /// The candidate's palm pose.
    pub start_pose: Isometry3<f64>,
    /// Palm pose after the approach (and a parallel jaw's centring, see [`super::ParallelJaw`]).
    pub pose: Isometry3<f64>,
    /// DOF values after closing (a breakaway finger reports its first joint's value).
    pub dofs: Vec<f64>,
    /// Joint values after closing, in the hand's joint order.
    pub joints: Vec<f64>,
    /// Contacts with the object, normals into it.
    pub contacts: Vec<Contact>,
    /// ε, volume and closure (`None` when not scored or without contacts).
    pub quality: Option<GraspQuality>,
}

/// Simulates one grasp from the palm pose `start` with the DOFs at `preshape`: see the module
/// documentation and [`GraspOutcome`]. The hand approaches along its grasp frame's approach
/// axis; ε is taken about the scene's object frame.
pub fn simulate_grasp(
    hand: &HandModel,
    geometry: &HandGeometry,
    scene: &Scene,
    start: &Isometry3<f64>,
    preshape: &[f64],
    opts: &SimulateOptions,
) -> Result<GraspOutcome> {
    geometry.check_for(hand)?;
    opts.check()?;
    hand.check_dof_values(preshape)?;
    let target = 0.5 * opts.contact_threshold;
    let q = hand.joint_values(preshape)?;
    let mut dofs = preshape.to_vec();
    let poses = hand.link_poses_from_joints(start, &q);
    let (obj, obs) = hand_gap(geometry, scene, &poses);
    if obj <= 0.0 || obs <= 0.0 {
        return Ok(GraspOutcome {
            status: GraspStatus::StartCollision,
            start_pose: *start,
            pose: *start,
            dofs,
            joints: q,
            contacts: Vec::new(),
            quality: None,
        });
    }
    // Approach: one exact linear sweep per piece (parry shape casts against the object and the
    // mesh obstacles, closed form against planes), stopping at half the contact threshold.
    let dir = start.rotation * hand.grasp_frame().approach.normalize();
    let travel = approach_travel(geometry, scene, &poses, &dir, target, opts.max_approach);
    let palm = Translation3::from(dir * travel) * start;
    // Closing, one DOF at a time (fingers do not touch each other's paths).
    let (palm, q) = close_fingers(hand, geometry, scene, palm, q, &mut dofs, opts);
    let poses = hand.link_poses_from_joints(&palm, &q);
    let contacts = collect_contacts(geometry, scene, &poses, opts.contact_threshold);
    let status = if contacts.is_empty() {
        GraspStatus::NoContact
    } else {
        GraspStatus::Ok
    };
    let quality = if contacts.is_empty() || !opts.score {
        None
    } else {
        Some(ContactScoring::new(hand, scene, opts).quality(&contacts)?)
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

/// Closes every closing DOF in turn from the joint values `q` with the palm at `palm`; a
/// parallel jaw may slide the palm to centre itself. Returns the palm pose and the joint
/// values, and writes each closed DOF's value into `dofs`.
fn close_fingers(
    hand: &HandModel,
    geometry: &HandGeometry,
    scene: &Scene,
    mut palm: Isometry3<f64>,
    mut q: Vec<f64>,
    dofs: &mut [f64],
    opts: &SimulateOptions,
) -> (Isometry3<f64>, Vec<f64>) {
    let close = |dof: &Dof, palm: Isometry3<f64>, q: Vec<f64>| {
        Closing::new(
            hand,
            geometry,
            scene,
            palm,
            dof,
            q,
            opts.contact_threshold,
            opts.self_collision,
        )
        .run()
    };
    for (d, dof) in hand.dofs().iter().enumerate() {
        if !dof.closes {
            continue;
        }
        q = match ParallelJaw::of(hand, d, &q) {
            Some(jaw) => {
                // Each finger on its own until it touches, then centred (see parallel_jaw).
                let apart = Dof {
                    breakaway: true,
                    ..dof.clone()
                };
                let closed = close(&apart, palm, q.clone());
                let (slid, centred) = jaw.centre(hand, &palm, &closed);
                let poses = hand.link_poses_from_joints(&slid, &centred);
                // The fingers stay where they closed: only the rest of the hand moved.
                let fingers = jaw.finger_links(hand);
                let (obj, obs) = gap_of(geometry, scene, &poses, |l| !fingers.contains(&l));
                if obj > 0.0 && obs > 0.0 {
                    palm = slid;
                    centred
                } else {
                    close(dof, palm, q)
                }
            }
            None => close(dof, palm, q),
        };
        dofs[d] = hand.dof_value(d, &q);
    }
    (palm, q)
}

/// How [`simulate_grasp`] scores contacts on a scene's object: the torque reference (the
/// scene's object frame) and the quality options (friction, the hand's torsion, whether the
/// volume is computed). ε and the volume of a grasp can be taken from it at any time, exactly as
/// [`simulate_grasp`] would have taken them; that is how a caller defers the volume, the
/// costliest part of scoring (the whole 6-D hull, where ε needs only its facets nearest the
/// origin).
#[derive(Debug, Clone)]
pub struct ContactScoring {
    centre: Point3<f64>,
    max_radius: f64,
    options: QualityOptions,
}

impl ContactScoring {
    /// The scoring of `hand`'s contacts on the scene's object under `opts`.
    pub fn new(hand: &HandModel, scene: &Scene, opts: &SimulateOptions) -> Self {
        ContactScoring {
            centre: scene.frame.centre,
            max_radius: scene.frame.max_radius,
            options: QualityOptions {
                friction: opts.friction_for(hand),
                torsion: hand.grasp_frame().torsion,
                volume: opts.volume,
                ..QualityOptions::default()
            },
        }
    }

    /// ε (and the volume when the options ask for it) of the contacts.
    pub fn quality(&self, contacts: &[Contact]) -> Result<GraspQuality> {
        let (pts, nrm) = contact_arrays(contacts);
        self.score(&pts, &nrm, &self.options)
    }

    /// The GWS volume of contacts at `points` with `normals` (0 for a degenerate set), equal to
    /// the one [`ContactScoring::quality`] gives when the options ask for the volume.
    pub fn volume(&self, points: &[Point3<f64>], normals: &[Vector3<f64>]) -> Result<f64> {
        let with_volume = QualityOptions {
            volume: true,
            ..self.options.clone()
        };
        Ok(self
            .score(points, normals, &with_volume)?
            .volume
            .unwrap_or(0.0))
    }

    /// Whether ε of the contacts is at least `threshold`: the exact threshold form of ε, much
    /// faster when the answer is clear (see [`crate::quality::epsilon_at_least`]).
    pub fn epsilon_at_least(&self, contacts: &[Contact], threshold: f64) -> Result<bool> {
        let (pts, nrm) = contact_arrays(contacts);
        let opts = QualityOptions {
            volume: false,
            ..self.options.clone()
        };
        epsilon_at_least(&pts, &nrm, &self.centre, self.max_radius, &opts, threshold)
    }

    fn score(
        &self,
        points: &[Point3<f64>],
        normals: &[Vector3<f64>],
        opts: &QualityOptions,
    ) -> Result<GraspQuality> {
        grasp_quality(points, normals, &self.centre, self.max_radius, opts)
    }
}

/// The contacts' points and normals.
fn contact_arrays(contacts: &[Contact]) -> (Vec<Point3<f64>>, Vec<Vector3<f64>>) {
    (
        contacts.iter().map(|c| c.point).collect(),
        contacts.iter().map(|c| c.normal).collect(),
    )
}

/// Whether a simulated grasp (simulated without scoring, or with) has ε ≥ `threshold` as
/// [`simulate_grasp`] would score it. A grasp that did not touch has not.
pub fn epsilon_reaches(
    hand: &HandModel,
    scene: &Scene,
    outcome: &GraspOutcome,
    opts: &SimulateOptions,
    threshold: f64,
) -> Result<bool> {
    if outcome.status != GraspStatus::Ok || outcome.contacts.is_empty() {
        return Ok(false);
    }
    ContactScoring::new(hand, scene, opts).epsilon_at_least(&outcome.contacts, threshold)
}

/// Smallest gap of the posed hand to the object, and to the obstacles.
fn hand_gap(geometry: &HandGeometry, scene: &Scene, poses: &[Isometry3<f64>]) -> (f64, f64) {
    gap_of(geometry, scene, poses, |_| true)
}

/// Smallest gap of the posed links `keep` picks to the object, and to the obstacles.
fn gap_of(
    geometry: &HandGeometry,
    scene: &Scene,
    poses: &[Isometry3<f64>],
    keep: impl Fn(usize) -> bool,
) -> (f64, f64) {
    let mut obj = f64::INFINITY;
    let mut obs = f64::INFINITY;
    for (l, pose) in poses.iter().enumerate().filter(|(l, _)| keep(*l)) {
        for (local, piece) in &geometry.pieces[l] {
            let p = to_pose(&(pose * local));
            obj = obj.min(scene.object_gap(&p, piece));
            obs = obs.min(scene.obstacle_gap(&p, piece));
        }
    }
    (obj, obs)
}
