//! Small geometric building blocks shared by the pipeline stages: point-cloud validation,
//! principal axes, a uniform spatial grid, a k-d tree and farthest-point subsampling.

mod cloud;
mod grid;
mod kdtree;
mod sampling;

pub use cloud::{principal_axes, validate_cloud, CloudStats, PrincipalAxes, Spread};
pub use grid::SpatialGrid;
pub use kdtree::KdTree;
pub use sampling::{farthest_point_sampling, StopRule};
