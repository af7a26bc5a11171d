//! Grasp simulation on the original mesh, after GraspIt!'s autoGrasp
//! (reference/graspit-conventions.md): approach palm first until the first contact, close every
//! closing DOF with coupled joints and breakaway until its links touch, collect contacts with
//! normals from the mesh surface, and score them.
//!
//! Motion uses conservative advancement on exact parry distances instead of fixed steps: every
//! step moves no point of a moving link farther than the current gap, so nothing tunnels, and
//! the gap converges to half the contact threshold.

mod geometry;
mod simulate;

pub use geometry::{trimesh, ConvexPiece, HandGeometry, Obstacle, Scene};
pub use simulate::{simulate_grasp, Contact, GraspOutcome, GraspStatus, SimulateOptions};

/// GraspIt!'s contact threshold at the time of the paper: bodies closer than this touch.
pub const CONTACT_THRESHOLD: f64 = 1e-4;
/// GraspIt!'s maximum approach travel (1000 mm).
pub const MAX_APPROACH: f64 = 1.0;
/// GraspIt! merges contacts closer than 3 mm.
pub const CONTACT_MERGE_DISTANCE: f64 = 3e-3;
