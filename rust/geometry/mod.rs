//! Small geometric building blocks shared by the pipeline stages: point-cloud validation,
//! principal axes, a uniform spatial grid and farthest-point subsampling.

mod cloud;
mod grid;
mod sampling;

pub use cloud::{principal_axes, validate_cloud, CloudStats, PrincipalAxes};
pub use grid::SpatialGrid;
pub use sampling::{farthest_point_sampling, StopRule};
