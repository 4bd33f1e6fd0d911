//! gantry-spline (work in progress).

pub mod axes;
pub mod controller;
pub mod cubic;
mod error;
pub mod route;

pub use axes::{
    apply_to_axes, AxisKinematics, AxisMotion, AxisPolynomial, MotionSegment, TimeKnot,
    TimeScalingConfig,
};
pub use controller::{
    run_algorithm1, AccelerationChange, AccelerationTable, ControllerStep, InterpolationSegment,
};
pub use cubic::{parse_points, Boundary, CubicSegment, CubicSpline};
pub use error::SplineError;
pub use route::{
    MinimumDistance, NaturalSpline, PieceShape, RoutePiece, SharpAt, SharpCorners, SinusEdges,
    SmoothedRoute, Smoother, SmoothingConfig, Strategy, Waypoint3,
};
