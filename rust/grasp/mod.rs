//! Grasp simulation on the original mesh, after GraspIt!'s autoGrasp
//! (reference/graspit-conventions.md): approach palm first until the first contact, close every
//! closing DOF with coupled joints and breakaway until its links touch, collect contacts with
//! normals from the mesh surface, and score them.
//!
//! Closing steps each DOF by exact parry distances instead of fixed increments. The safe step
//! moves no point of a moving piece farther than its gap (conservative advancement, bounded by
//! the distance of the piece's vertices from the joint axis lines). The step actually taken is a
//! Newton step on the gap at the closest point, aimed into the contact band (half to three
//! quarters of the threshold), but never moving a point farther than half the piece's thickness
//! — so a piece cannot jump across a surface, and an overshoot shows as an overlap, which sends
//! the step back to half its size (never below the safe step). Far from the object a coarse
//! outer hull gives cheap lower bounds, and a piece whose bound from the last step cannot limit
//! the next one skips its exact query.

mod approach;
mod climbing;
mod closing;
mod contacts;
mod feature_normals;
mod geometry;
mod parallel_jaw;
mod simulate;
mod sweep;

pub use contacts::Contact;
pub use geometry::{trimesh, ConvexPiece, HandGeometry, ObjectFrame, Obstacle, Scene};
pub use parallel_jaw::ParallelJaw;
pub use simulate::{
    epsilon_reaches, simulate_grasp, ContactScoring, GraspOutcome, GraspStatus, SimulateOptions,
};

/// GraspIt!'s contact threshold at the time of the paper: bodies closer than this touch.
pub const CONTACT_THRESHOLD: f64 = 1e-4;
/// GraspIt!'s maximum approach travel (1000 mm).
pub const MAX_APPROACH: f64 = 1.0;
/// Objects a hand can grasp are this many metres across, smallest to largest extent: outside
/// this the mesh is almost certainly in the wrong units (mm, cm, inches).
pub const GRASPABLE_EXTENT: (f64, f64) = (0.005, 2.5);
/// GraspIt! merges contacts closer than 3 mm.
pub const CONTACT_MERGE_DISTANCE: f64 = 3e-3;
