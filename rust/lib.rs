//! sqgrasp_rs core: superquadric fitting, decomposition trees, hand closing, grasp quality and
//! dynamic validation.
//!
//! Everything here is plain Rust over nalgebra types and slices; the PyO3 bindings live in the
//! `python` module behind the `python` cargo feature, so `cargo test` and `cargo bench` need no
//! Python. Units are SI (metres, radians); poses are rigid transforms in the object frame.

#![warn(missing_docs)]

pub mod decompose;
pub mod error;
pub mod geometry;
pub mod grasp;
pub mod hand;
pub mod interrupt;
pub mod plan;
pub mod quality;
pub mod superquadric;
pub mod validate;

#[cfg(feature = "python")]
mod python;

pub use error::{Error, Result};
pub use superquadric::Superquadric;
