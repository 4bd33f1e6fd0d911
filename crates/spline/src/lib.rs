//! gantry-spline (work in progress).

pub mod controller;
pub mod cubic;
mod error;

pub use cubic::{parse_points, Boundary, CubicSegment, CubicSpline};
pub use error::SplineError;
