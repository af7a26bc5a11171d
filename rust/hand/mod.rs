//! Hands: links, revolute and prismatic joints with limits, DOFs that drive several joints with
//! fixed ratios and offsets (the Barrett distal = proximal / 3, a URDF `<mimic>`), posed by a
//! rapier multibody ([`HandKinematics`]).
//!
//! The description comes from a URDF plus a grasp spec (parsed in Python); this module owns the
//! invariants: one tree rooted at the palm, every joint driven by at most one DOF, non-zero
//! finite ratios, limits that contain the DOF range.

mod kinematics;

use nalgebra::{Isometry3, Unit, Vector3};

use crate::error::{Error, Result};
use crate::geometry::unit_direction;
use crate::quality::{friction_problem, torsion_problem};
pub use kinematics::HandKinematics;
pub(crate) use kinematics::{free_axis, insert_hand, Assembly, HandParts, InsertedHand};

/// A link and its parent joint (`None` for the palm).
#[derive(Debug, Clone)]
pub struct Link {
    /// The URDF link name.
    pub name: String,
    /// The joint whose child this link is (`None` for the palm).
    pub parent_joint: Option<usize>,
}

/// Kind of joint: revolute about `axis`, prismatic along it, or fixed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointKind {
    /// Turns about its axis between its limits (rad).
    Revolute,
    /// Slides along its axis between its limits (m).
    Prismatic,
    /// Rigid.
    Fixed,
}

/// A joint between two links. The child frame is `origin · Rot(axis, q)` (revolute) or
/// `origin · Trans(q · axis)` (prismatic) in the parent frame.
#[derive(Debug, Clone)]
pub struct Joint {
    /// The URDF joint name.
    pub name: String,
    /// Revolute or fixed.
    pub kind: JointKind,
    /// Index of the parent link.
    pub parent: usize,
    /// Index of the child link.
    pub child: usize,
    /// Pose of the joint frame in the parent link's frame.
    pub origin: Isometry3<f64>,
    /// Rotation or translation axis in the joint frame.
    pub axis: Unit<Vector3<f64>>,
    /// Lower limit (rad, or m for a prismatic joint).
    pub lower: f64,
    /// Upper limit (rad, or m for a prismatic joint).
    pub upper: f64,
}

impl Joint {
    /// The value an undriven joint rests at: 0, or its nearer limit when 0 lies outside them.
    pub fn rest(&self) -> f64 {
        rest_within(self.lower, self.upper)
    }

    /// The motion of the child frame relative to the joint frame at joint value `q`.
    pub fn motion(&self, q: f64) -> Isometry3<f64> {
        match self.kind {
            JointKind::Revolute => Isometry3::from_parts(
                Default::default(),
                nalgebra::UnitQuaternion::from_axis_angle(&self.axis, q),
            ),
            JointKind::Prismatic => {
                Isometry3::translation(self.axis.x * q, self.axis.y * q, self.axis.z * q)
            }
            JointKind::Fixed => Isometry3::identity(),
        }
    }
}

/// A degree of freedom: the joints it drives, q_joint = ratio · value + offset.
#[derive(Debug, Clone)]
pub struct Dof {
    /// The DOF's name in the grasp spec.
    pub name: String,
    /// The joints the DOF drives, with their coupling ratios (joint = ratio × DOF + offset).
    pub joints: Vec<(usize, f64)>,
    /// The offset of each driven joint, in the order of `joints` (a URDF `<mimic>` offset).
    pub offsets: Vec<f64>,
    /// Closing DOFs advance during a grasp; the others hold their preshape (the spread).
    pub closes: bool,
    /// A contact on an earlier link stops only that joint; later joints keep closing.
    pub breakaway: bool,
    /// The preshape value (rad, or m for prismatic joints), within the DOF's range; `None`:
    /// the DOF's rest, 0 or the nearer end of its range. [`HandModel::new`] resolves it (then
    /// it is always `Some`).
    pub default: Option<f64>,
    /// Further preshape values the planner may try for a DOF that does not close (the
    /// Barrett's spread: 0°, 60°, 90°, 180°); empty: only `default`.
    pub preshapes: Vec<f64>,
    /// Largest force the DOF's finger exerts at its tip (N); the shake test's motor limit.
    pub force: f64,
    /// Range of the DOF value allowed by the limits of all its joints.
    pub lower: f64,
    /// Upper end of the DOF's range.
    pub upper: f64,
}

/// Fingertip force of a DOF when the description gives none (N): the Barrett's finger load
/// limit, about 2 kg (reference/barrett-bh8-280.md).
pub const DEFAULT_FINGER_FORCE: f64 = 20.0;

/// How far past the end of a DOF's range or a joint's limits a value may lie and still count
/// as inside (rad or m): the rounding of q = ratio · dof + offset and of a range derived from
/// the joint limits, never a real excursion.
pub const LIMIT_SLACK: f64 = 1e-9;

/// A DOF's preshape list: finite, inside its range, and only on a DOF that does not close.
fn check_preshapes(dof: &Dof) -> Result<()> {
    if dof.closes && !dof.preshapes.is_empty() {
        return Err(hand_err(format!(
            "dof {}: closes, so it has no preshapes to try (only a DOF that holds its value \
             while the fingers close, like the spread, has)",
            dof.name
        )));
    }
    for &v in &dof.preshapes {
        if !(v.is_finite() && (dof.lower - LIMIT_SLACK..=dof.upper + LIMIT_SLACK).contains(&v)) {
            return Err(hand_err(format!(
                "dof {}: preshape {v} is outside its range [{}, {}]",
                dof.name, dof.lower, dof.upper
            )));
        }
    }
    Ok(())
}

impl Dof {
    /// A closing DOF without breakaway, no default (its rest), the default fingertip force; set the other
    /// fields with struct update syntax. The range is filled in by [`HandModel::new`].
    pub fn new(name: impl Into<String>, joints: Vec<(usize, f64)>) -> Self {
        Dof {
            name: name.into(),
            offsets: vec![0.0; joints.len()],
            joints,
            closes: true,
            breakaway: false,
            default: None,
            preshapes: Vec::new(),
            force: DEFAULT_FINGER_FORCE,
            lower: 0.0,
            upper: 0.0,
        }
    }
}

/// A hand: links in topological order (parents first), joints, DOFs.
#[derive(Debug, Clone)]
pub struct HandModel {
    /// The hand's name.
    pub name: String,
    links: Vec<Link>,
    joints: Vec<Joint>,
    dofs: Vec<Dof>,
    /// For each joint, the DOF driving it, the ratio and the offset (None: fixed at 0).
    driver: Vec<Option<(usize, f64, f64)>>,
    /// Link indices in an order where every parent comes before its children.
    order: Vec<usize>,
    palm: usize,
    kinematics: HandKinematics,
    grasp_frame: GraspFrame,
}

/// How a hand meets an object: the palm-frame approach and thumb directions and the contact
/// friction of its fingers (what the grasp spec adds to the URDF). The directions are unit
/// vectors ([`GraspFrame::new`] normalises what it is given).
#[derive(Debug, Clone, PartialEq)]
pub struct GraspFrame {
    /// Palm-frame direction the palm moves in to approach the object.
    pub approach: Vector3<f64>,
    /// Palm-frame reference direction of the thumb, not parallel to the approach.
    pub thumb: Vector3<f64>,
    /// Coulomb friction coefficient between the fingers and objects.
    pub friction: f64,
    /// Soft-finger torsional friction radius of the contacts (m; 0: point contacts), used when
    /// grasps are scored: a pad pressed on a face also resists turning about its normal.
    pub torsion: f64,
}

impl Default for GraspFrame {
    /// Palm +z approach, +y thumb, the paper's rubber-on-plastic friction, point contacts.
    fn default() -> Self {
        GraspFrame {
            approach: Vector3::z(),
            thumb: Vector3::y(),
            friction: crate::quality::DEFAULT_FRICTION,
            torsion: 0.0,
        }
    }
}

impl GraspFrame {
    /// Checks an approach direction, a thumb direction, a friction coefficient and a torsion
    /// radius, and keeps the directions at unit length.
    pub fn new(
        approach: Vector3<f64>,
        thumb: Vector3<f64>,
        friction: f64,
        torsion: f64,
    ) -> Result<Self> {
        // A direction shorter than this is taken for a slip of the pen, not a direction.
        const SHORTEST: f64 = 1e-9;
        let Some(a) = unit_direction(&approach).filter(|_| approach.amax() > SHORTEST) else {
            return Err(hand_err(format!(
                "the approach direction {:?} is not a direction",
                approach.as_slice()
            )));
        };
        let t = unit_direction(&thumb)
            .filter(|t| thumb.amax() > SHORTEST && (t - a * a.dot(t)).norm() > SHORTEST);
        let Some(t) = t else {
            return Err(hand_err(format!(
                "the thumb direction {:?} must be a direction not parallel to the approach",
                thumb.as_slice()
            )));
        };
        if let Some(problem) = friction_problem(friction).or_else(|| torsion_problem(torsion)) {
            return Err(hand_err(problem));
        }
        Ok(GraspFrame {
            approach: a,
            thumb: t,
            friction,
            torsion,
        })
    }
}

fn hand_err(msg: String) -> Error {
    Error::Hand(msg)
}

/// The links with their parent joints, checking each joint's links and limits, that no link
/// has two parents and that the palm has none.
fn link_tree(link_names: Vec<String>, joints: &[Joint], palm: usize) -> Result<Vec<Link>> {
    let n = link_names.len();
    let mut links: Vec<Link> = link_names
        .into_iter()
        .map(|name| Link {
            name,
            parent_joint: None,
        })
        .collect();
    for (j, joint) in joints.iter().enumerate() {
        if joint.parent >= n || joint.child >= n {
            return Err(hand_err(format!("joint {}: unknown link", joint.name)));
        }
        if !(joint.lower.is_finite() && joint.upper.is_finite() && joint.lower <= joint.upper) {
            return Err(hand_err(format!(
                "joint {}: limits [{}, {}] are not a finite interval",
                joint.name, joint.lower, joint.upper
            )));
        }
        if links[joint.child].parent_joint.is_some() {
            return Err(hand_err(format!(
                "link {} has two parent joints (a kinematic loop or a duplicated joint)",
                links[joint.child].name
            )));
        }
        links[joint.child].parent_joint = Some(j);
    }
    if let Some(j) = links[palm].parent_joint {
        return Err(hand_err(format!(
            "the palm link {} has a parent joint {}; the palm must be the root",
            links[palm].name, joints[j].name
        )));
    }
    Ok(links)
}

/// The links ordered by depth below the palm (then index), checking that every link reaches
/// the palm through its parents without a loop.
fn root_first_order(links: &[Link], joints: &[Joint], palm: usize) -> Result<Vec<usize>> {
    let n = links.len();
    // Every link must reach the palm through its parents, without cycles.
    let mut order = Vec::with_capacity(n);
    let mut depth = vec![usize::MAX; n];
    depth[palm] = 0;
    for start in 0..n {
        let mut chain = vec![start];
        let mut cur = start;
        while depth[cur] == usize::MAX {
            let Some(j) = links[cur].parent_joint else {
                return Err(hand_err(format!(
                    "link {} is not connected to the palm {}",
                    links[cur].name, links[palm].name
                )));
            };
            cur = joints[j].parent;
            if chain.contains(&cur) {
                return Err(hand_err(format!(
                    "the joints form a loop through link {}",
                    links[cur].name
                )));
            }
            chain.push(cur);
        }
        for (k, &l) in chain.iter().rev().enumerate() {
            if depth[l] == usize::MAX {
                depth[l] = depth[cur] + k;
            }
        }
    }
    order.extend(0..n);
    order.sort_by_key(|&l| (depth[l], l));
    Ok(order)
}

/// Sizes a coupling ratio (joint = ratio × DOF + offset) may have, of either sign: a gear of a
/// million to one either way. Within it the closing reaches the joint limits (checked from 1e-10
/// to 1e9 on a one-joint hand); a ratio of 1e-300 left a DOF range of 1e300 that the closing
/// stopped far short of, with the finger still open.
pub const RATIO_RANGE: std::ops::RangeInclusive<f64> = 1e-6..=1e6;

/// Binds every DOF to its joints: checks ratios, offsets, force and preshapes, sets the DOF's
/// range from its joints' limits (and resolves its default: the given value, refused outside the
/// range, or the rest), and returns each joint's
/// driver (DOF, ratio, offset).
fn bind_dofs(dofs: &mut [Dof], joints: &[Joint]) -> Result<Vec<Option<(usize, f64, f64)>>> {
    let mut driver = vec![None; joints.len()];
    for (d, dof) in dofs.iter().enumerate() {
        if dof.name.trim().is_empty() || dofs[..d].iter().any(|o| o.name == dof.name) {
            return Err(hand_err(format!(
                "dof {d}: its name {:?} is empty or names an earlier dof too",
                dof.name
            )));
        }
    }
    for (d, dof) in dofs.iter_mut().enumerate() {
        if dof.joints.is_empty() {
            return Err(hand_err(format!("dof {}: drives no joint", dof.name)));
        }
        if dof.offsets.len() != dof.joints.len() || dof.offsets.iter().any(|o| !o.is_finite()) {
            return Err(hand_err(format!(
                "dof {}: {} offsets for {} joints; one finite offset per joint",
                dof.name,
                dof.offsets.len(),
                dof.joints.len()
            )));
        }
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for (&(j, ratio), &offset) in dof.joints.iter().zip(&dof.offsets) {
            let joint = joints
                .get(j)
                .ok_or_else(|| hand_err(format!("dof {}: unknown joint index {j}", dof.name)))?;
            if !RATIO_RANGE.contains(&ratio.abs()) {
                return Err(hand_err(format!(
                    "dof {}: joint {} has ratio {}; a ratio's size must be within {:e} to \
                     {:e} (of either sign)",
                    dof.name,
                    joint.name,
                    crate::error::shown(ratio),
                    RATIO_RANGE.start(),
                    RATIO_RANGE.end()
                )));
            }
            if joint.kind == JointKind::Fixed {
                return Err(hand_err(format!(
                    "dof {}: joint {} is fixed and cannot be driven",
                    dof.name, joint.name
                )));
            }
            if driver[j].is_some() {
                return Err(hand_err(format!(
                    "joint {} is driven by two dofs",
                    joint.name
                )));
            }
            driver[j] = Some((d, ratio, offset));
            let (a, b) = (
                (joint.lower - offset) / ratio,
                (joint.upper - offset) / ratio,
            );
            lo = lo.max(a.min(b));
            hi = hi.min(a.max(b));
        }
        if lo > hi + 1e-12 {
            return Err(hand_err(format!(
                "dof {}: the joint limits leave no common range",
                dof.name
            )));
        }
        // + 0.0 turns a −0 bound (a zero limit divided by a negative ratio) into 0, so that
        // messages and the Python side show [0, …], not [-0, …]; no value changes.
        dof.lower = lo + 0.0;
        dof.upper = hi.max(lo) + 0.0;
        if !(dof.force.is_finite() && dof.force > 0.0) {
            return Err(hand_err(format!(
                "dof {}: force {} must be positive and finite",
                dof.name, dof.force
            )));
        }
        dof.default = Some(resolved_default(dof)?);
        check_preshapes(dof)?;
    }
    Ok(driver)
}

/// Where a joint or DOF with no value given rests in its range `lower..=upper`: 0, or the
/// nearer end when 0 lies outside (the one rest rule, for joints and DOFs alike).
pub fn rest_within(lower: f64, upper: f64) -> f64 {
    0.0_f64.clamp(lower, upper)
}

/// A DOF's default once its range is known: the given value, refused outside the range (a
/// spec's `default = 10` on a spread of 0..π was silently π), or the rest (0, or the nearer end
/// of the range) where none is given.
fn resolved_default(dof: &Dof) -> Result<f64> {
    let Some(value) = dof.default else {
        return Ok(rest_within(dof.lower, dof.upper));
    };
    if !value.is_finite() {
        return Err(hand_err(format!("dof {}: default is not finite", dof.name)));
    }
    if value < dof.lower - LIMIT_SLACK || value > dof.upper + LIMIT_SLACK {
        return Err(hand_err(format!(
            "dof {}: default {} lies outside its range [{}, {}] (from its joints' limits)",
            dof.name,
            crate::error::shown(value),
            dof.lower,
            dof.upper
        )));
    }
    Ok(value.clamp(dof.lower, dof.upper))
}

impl HandModel {
    /// Builds and checks a hand. `joints` reference links by index; `dofs` reference joints.
    pub fn new(
        name: String,
        link_names: Vec<String>,
        joints: Vec<Joint>,
        mut dofs: Vec<Dof>,
        palm: usize,
    ) -> Result<Self> {
        let n = link_names.len();
        if n == 0 || palm >= n {
            return Err(hand_err(format!(
                "{name}: the palm link is not among the links"
            )));
        }
        let links = link_tree(link_names, &joints, palm)?;
        let order = root_first_order(&links, &joints, palm)?;
        let driver = bind_dofs(&mut dofs, &joints)?;
        let kinematics = HandKinematics::new(&HandParts {
            links: &links,
            joints: &joints,
            dofs: &dofs,
            order: &order,
            palm,
        })?;
        Ok(HandModel {
            name,
            links,
            joints,
            dofs,
            driver,
            order,
            palm,
            kinematics,
            grasp_frame: GraspFrame::default(),
        })
    }

    /// The hand with another approach, thumb and friction (see [`GraspFrame`]).
    pub fn with_grasp_frame(mut self, frame: GraspFrame) -> Self {
        self.grasp_frame = frame;
        self
    }

    /// Approach and thumb directions and finger friction.
    pub fn grasp_frame(&self) -> &GraspFrame {
        &self.grasp_frame
    }

    /// The links, parents first.
    pub fn links(&self) -> &[Link] {
        &self.links
    }
    /// The joints, in URDF order.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }
    /// The DOFs, in the grasp spec's order.
    pub fn dofs(&self) -> &[Dof] {
        &self.dofs
    }
    /// Index of the palm link (the root).
    pub fn palm(&self) -> usize {
        self.palm
    }
    /// The rapier multibody that poses the links.
    pub fn kinematics(&self) -> &HandKinematics {
        &self.kinematics
    }
    /// The DOF driving joint `j` and its ratio (`None` for an undriven joint).
    pub fn driver(&self, j: usize) -> Option<(usize, f64)> {
        self.driver
            .get(j)
            .copied()
            .flatten()
            .map(|(d, r, _)| (d, r))
    }

    /// The DOF value that joint values `q` give DOF `d` (read from its first joint).
    pub fn dof_value(&self, d: usize, q: &[f64]) -> f64 {
        let dof = &self.dofs[d];
        let (j, r) = dof.joints[0];
        (q[j] - dof.offsets[0]) / r
    }

    /// Link `l` and every link below it in the tree.
    pub fn descendants(&self, l: usize) -> impl Iterator<Item = usize> + '_ {
        self.order.iter().copied().filter(move |&k| {
            let mut cur = k;
            loop {
                if cur == l {
                    return true;
                }
                match self.links[cur].parent_joint {
                    Some(j) => cur = self.joints[j].parent,
                    None => return false,
                }
            }
        })
    }

    pub(crate) fn parts(&self) -> HandParts<'_> {
        HandParts {
            links: &self.links,
            joints: &self.joints,
            dofs: &self.dofs,
            order: &self.order,
            palm: self.palm,
        }
    }

    /// The DOF defaults (the preshape and open fingers).
    pub fn default_dofs(&self) -> Vec<f64> {
        // Given once the hand is built (`bind_dofs` resolves them); the rest rule otherwise.
        self.dofs
            .iter()
            .map(|d| d.default.unwrap_or_else(|| rest_within(d.lower, d.upper)))
            .collect()
    }

    /// The preshapes the planner tries: every combination of the non-closing DOFs' preshape
    /// lists (a DOF without a list keeps its default), in list order, the default first.
    pub fn preshapes(&self) -> Vec<Vec<f64>> {
        let default = self.default_dofs();
        let mut out = vec![default.clone()];
        for (d, dof) in self.dofs.iter().enumerate() {
            if dof.closes || dof.preshapes.is_empty() {
                continue;
            }
            out = out
                .iter()
                .flat_map(|base| {
                    dof.preshapes.iter().map(move |&v| {
                        let mut q = base.clone();
                        q[d] = v.clamp(dof.lower, dof.upper);
                        q
                    })
                })
                .collect();
        }
        // The default first, then the others once each, in order.
        let mut unique: Vec<Vec<f64>> = vec![default];
        for q in out {
            if !unique.contains(&q) {
                unique.push(q);
            }
        }
        unique
    }

    /// Refuses a joint vector of the wrong length, with a non-finite value, or with a value
    /// outside its joint's limits (by more than [`LIMIT_SLACK`]).
    pub fn check_joint_values(&self, q: &[f64]) -> Result<()> {
        if q.len() != self.joints.len() {
            return Err(Error::Input(format!(
                "{} joint values needed (one per joint), got {}",
                self.joints.len(),
                q.len()
            )));
        }
        if let Some(i) = q.iter().position(|v| !v.is_finite()) {
            return Err(Error::Input(format!(
                "joint values must be finite, got {} for joint {}",
                q[i], self.joints[i].name
            )));
        }
        for (joint, v) in self.joints.iter().zip(q) {
            if !(joint.lower - LIMIT_SLACK..=joint.upper + LIMIT_SLACK).contains(v) {
                return Err(Error::Input(format!(
                    "joint {} = {v} is outside its limits [{}, {}]",
                    joint.name, joint.lower, joint.upper
                )));
            }
        }
        Ok(())
    }

    /// Checks DOF values (a preshape, say): one finite value per DOF, each within the DOF's
    /// range (the joint limits it implies, with [`LIMIT_SLACK`]).
    pub fn check_dof_values(&self, dofs: &[f64]) -> Result<()> {
        self.joint_values(dofs)?;
        for (d, v) in self.dofs.iter().zip(dofs) {
            if !(d.lower - LIMIT_SLACK..=d.upper + LIMIT_SLACK).contains(v) {
                return Err(Error::Input(format!(
                    "dof {} = {v} is outside its range [{}, {}]",
                    d.name, d.lower, d.upper
                )));
            }
        }
        Ok(())
    }

    /// Joint values from DOF values (q = ratio · dof + offset; undriven joints at 0, clamped to
    /// limits).
    pub fn joint_values(&self, dofs: &[f64]) -> Result<Vec<f64>> {
        if dofs.len() != self.dofs.len() {
            return Err(Error::Input(format!(
                "{} dof values for a hand with {} dofs ({})",
                dofs.len(),
                self.dofs.len(),
                self.dofs
                    .iter()
                    .map(|d| d.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
        if let Some(i) = dofs.iter().position(|v| !v.is_finite()) {
            return Err(Error::Input(format!(
                "dof {} is not finite",
                self.dofs[i].name
            )));
        }
        Ok(self
            .joints
            .iter()
            .zip(&self.driver)
            .map(|(joint, drive)| match drive {
                Some((d, ratio, offset)) => {
                    (ratio * dofs[*d] + offset).clamp(joint.lower, joint.upper)
                }
                None => joint.rest(),
            })
            .collect())
    }

    /// Every joint's rest value ([`Joint::rest`]), in joint order: where a joint no DOF drives
    /// stays, and what a caller may take for a joint it does not name.
    pub fn rest_joint_values(&self) -> Vec<f64> {
        self.joints.iter().map(Joint::rest).collect()
    }

    /// Poses of every link in the object frame for the palm at `palm_pose`, from joint angles
    /// (forward kinematics of the rapier multibody).
    pub fn link_poses_from_joints(
        &self,
        palm_pose: &Isometry3<f64>,
        q: &[f64],
    ) -> Vec<Isometry3<f64>> {
        self.kinematics.link_poses(palm_pose, q)
    }

    /// Poses of every link in the object frame for the palm at `palm_pose` and DOF values.
    pub fn link_poses(
        &self,
        palm_pose: &Isometry3<f64>,
        dofs: &[f64],
    ) -> Result<Vec<Isometry3<f64>>> {
        let q = self.joint_values(dofs)?;
        Ok(self.link_poses_from_joints(palm_pose, &q))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn joint(name: &str, parent: usize, child: usize, x: f64) -> Joint {
        Joint {
            name: name.into(),
            kind: JointKind::Revolute,
            parent,
            child,
            origin: Isometry3::translation(x, 0.0, 0.0),
            axis: Vector3::z_axis(),
            lower: 0.0,
            upper: 2.0,
        }
    }

    fn dof(name: &str, joints: Vec<(usize, f64)>) -> Dof {
        Dof {
            breakaway: true,
            ..Dof::new(name, joints)
        }
    }

    fn names(n: usize) -> Vec<String> {
        (0..n).map(|i| format!("l{i}")).collect()
    }

    #[test]
    fn a_joint_rests_at_zero_or_its_nearer_limit() {
        let with = |lower: f64, upper: f64| Joint {
            lower,
            upper,
            ..joint("a", 0, 1, 1.0)
        };
        assert_eq!(with(-1.0, 1.0).rest(), 0.0);
        assert_eq!(with(0.5, 1.0).rest(), 0.5);
        assert_eq!(with(-1.0, -0.2).rest(), -0.2);
    }

    #[test]
    fn preshapes_combine_the_non_closing_lists_default_first() {
        let joints = vec![
            joint("a", 0, 1, 1.0),
            joint("b", 0, 2, 1.0),
            joint("c", 0, 3, 1.0),
        ];
        let spread = |name: &str, j: usize, default: f64, list: Vec<f64>| Dof {
            closes: false,
            default: Some(default),
            preshapes: list,
            ..Dof::new(name, vec![(j, 1.0)])
        };
        let make = |second: Vec<f64>| {
            HandModel::new(
                "toy".into(),
                names(4),
                joints.clone(),
                vec![
                    spread("s", 0, 0.5, vec![0.0, 0.5, 1.0]),
                    dof("close", vec![(1, 1.0)]),
                    spread("t", 2, 0.0, second),
                ],
                0,
            )
        };
        let hand = make(vec![0.0, 2.0]).unwrap();
        let got = hand.preshapes();
        // The default (0.5, 0, 0) first, then the other five of the 3 × 2 combinations once.
        assert_eq!(got[0], vec![0.5, 0.0, 0.0]);
        assert_eq!(got.len(), 6);
        for s in [0.0, 0.5, 1.0] {
            for t in [0.0, 2.0] {
                assert_eq!(got.iter().filter(|q| **q == vec![s, 0.0, t]).count(), 1);
            }
        }
        // Outside the joint's range [0, 2], or on a closing DOF: hand errors.
        assert!(matches!(make(vec![2.5]), Err(Error::Hand(_))));
        let closing = HandModel::new(
            "toy".into(),
            names(2),
            vec![joint("a", 0, 1, 1.0)],
            vec![Dof {
                preshapes: vec![1.0],
                ..dof("close", vec![(0, 1.0)])
            }],
            0,
        );
        assert!(matches!(closing, Err(Error::Hand(_))));
    }

    #[test]
    fn planar_two_link_chain() {
        let joints = vec![joint("a", 0, 1, 1.0), joint("b", 1, 2, 1.0)];
        let hand = HandModel::new(
            "toy".into(),
            names(3),
            joints,
            vec![dof("d", vec![(0, 1.0), (1, 0.5)])],
            0,
        )
        .unwrap();
        let poses = hand.link_poses(&Isometry3::identity(), &[1.0]).unwrap();
        // l2 sits at the end of a unit link turned by 1 rad, then a unit offset turned by 1.5.
        let p = poses[2].translation.vector;
        assert!((p - Vector3::new(1.0 + 1.0f64.cos(), 1.0f64.sin(), 0.0)).norm() < 1e-12);
        let angle = poses[2].rotation.angle();
        assert!((angle - 1.5).abs() < 1e-12);
        // The DOF range is what every joint allows: b's limit 2 / 0.5 = 4, a's 2 → [0, 2].
        assert_eq!((hand.dofs()[0].lower, hand.dofs()[0].upper), (0.0, 2.0));
        assert!(hand.link_poses(&Isometry3::identity(), &[]).is_err());
    }

    #[test]
    fn multibody_poses_match_urdf_composition_with_tilted_axes() {
        use nalgebra::UnitQuaternion;
        // Joints with arbitrary origins and axes: the rapier multibody must give the URDF
        // composition origin · Rot(axis, q), link by link.
        let tilted = |name: &str, parent, child, t: [f64; 3], r: [f64; 3], axis: [f64; 3]| Joint {
            name: name.into(),
            kind: JointKind::Revolute,
            parent,
            child,
            origin: Isometry3::new(Vector3::from(t), Vector3::from(r)),
            axis: Unit::new_normalize(Vector3::from(axis)),
            lower: -3.0,
            upper: 3.0,
        };
        let joints = vec![
            tilted(
                "a",
                0,
                1,
                [0.02, 0.0, 0.05],
                [0.3, -0.2, 0.1],
                [0.0, 1.0, 0.2],
            ),
            tilted(
                "b",
                1,
                2,
                [0.07, 0.01, 0.0],
                [0.0, 0.4, 0.0],
                [1.0, -1.0, 0.5],
            ),
            tilted(
                "c",
                0,
                3,
                [-0.03, 0.0, 0.0],
                [0.0, 0.0, 2.5],
                [0.0, 0.0, -1.0],
            ),
        ];
        let hand = HandModel::new(
            "tilted".into(),
            names(4),
            joints.clone(),
            vec![
                dof("d", vec![(0, 1.0), (1, 1.0 / 3.0)]),
                dof("e", vec![(2, -1.0)]),
            ],
            0,
        )
        .unwrap();
        let palm = Isometry3::new(Vector3::new(0.1, 0.2, -0.3), Vector3::new(-0.5, 0.7, 0.2));
        let q = [0.9, 0.3, -1.2];
        let poses = hand.link_poses_from_joints(&palm, &q);
        let turn = |j: &Joint, q: f64| {
            j.origin
                * Isometry3::from_parts(
                    Default::default(),
                    UnitQuaternion::from_axis_angle(&j.axis, q),
                )
        };
        let expected = [
            palm,
            palm * turn(&joints[0], q[0]),
            palm * turn(&joints[0], q[0]) * turn(&joints[1], q[1]),
            palm * turn(&joints[2], q[2]),
        ];
        for (got, want) in poses.iter().zip(&expected) {
            assert!((got.to_homogeneous() - want.to_homogeneous()).norm() < 1e-12);
        }
        // The DOF with two joints is a rapier coupling q_b = (1/3) q_a.
        let couplings = hand.kinematics().multibody().couplings();
        assert_eq!(couplings.len(), 1);
        assert!((couplings[0].coeff - 1.0 / 3.0).abs() < 1e-15);
    }

    #[test]
    fn invalid_structures_are_refused() {
        let loop_joints = vec![
            joint("a", 0, 1, 1.0),
            joint("b", 1, 2, 1.0),
            joint("c", 2, 1, 1.0),
        ];
        assert!(HandModel::new("t".into(), names(3), loop_joints, vec![], 0).is_err());
        let cycle = vec![joint("a", 1, 2, 1.0), joint("b", 2, 1, 1.0)];
        assert!(HandModel::new("t".into(), names(3), cycle, vec![], 0).is_err());
        let ok = vec![joint("a", 0, 1, 1.0)];
        assert!(HandModel::new(
            "t".into(),
            names(2),
            ok.clone(),
            vec![dof("d", vec![(0, 0.0)])],
            0
        )
        .is_err());
        assert!(HandModel::new(
            "t".into(),
            names(2),
            ok.clone(),
            vec![dof("d", vec![(5, 1.0)])],
            0
        )
        .is_err());
        let twice = vec![dof("d", vec![(0, 1.0)]), dof("e", vec![(0, 1.0)])];
        assert!(HandModel::new("t".into(), names(2), ok.clone(), twice, 0).is_err());
        assert!(HandModel::new("t".into(), names(2), ok, vec![], 1).is_err());
    }
}
