//! Route smoothing for gantry arms (thesis §2.4.7, §3.1.15): waypoints in, controller-ready motion
//! out that obeys every axis' speed and acceleration limit.
//!
//! Arms slow down at every sharp corner of a waypoint chain; smoothing lets them keep speed. The
//! crate has three layers, each usable alone:
//!
//! * [`cubic`] — the 1D natural (and clamped) cubic spline: one O(n) tridiagonal solve, segments
//!   `S_i(x) = a + b(x − x_i) + c(x − x_i)² + d(x − x_i)³` with their domains, evaluation of value
//!   and first and second derivative, and the thesis' printed notation (`Display`).
//! * [`route`] — 3D smoothing behind the [`Smoother`] trait ("Smooth Algorithm must be
//!   exchangeable"): [`NaturalSpline`] (per axis over cumulative chord length), [`SinusEdges`],
//!   [`SharpCorners`], and the wrappers [`MinimumDistance`] (thesis Fig. 2.21) and [`SharpAt`]
//!   (corner-by-corner fallback after a failed collision re-check); [`SmoothingConfig`] selects them.
//! * [`axes`] — "apply curve to axes": synchronised per-axis time polynomials `p(τ) = c0 + c1·τ +
//!   c2·τ² + c3·τ³` whose limits are checked in closed form, and [`controller`] — the controller
//!   formats: [`InterpolationSegment`] (b, c, d, D_e, S_w), the compressed [`AccelerationTable`]
//!   and the Algorithm 1 reference evaluator [`run_algorithm1`].
//!
//! Architecture invariant: the crate knows nothing about scenes or obstacles (smoothing is blind,
//! §2.4.7); it hands out exact bounding boxes and the corners each piece depends on, and the
//! engine decides what collides.
//!
//! ```
//! use gantry_spline::{
//!     apply_to_axes, Kinematics, CubicSpline, NaturalSpline, Smoother, TimeScalingConfig,
//!     Waypoint3,
//! };
//!
//! // Thesis CSI-T04.
//! let spline = CubicSpline::natural(&[(1., 5.), (2., 3.), (3., 3.), (4., 6.), (5., 9.), (6., 6.)])?;
//! assert_eq!(
//!     spline.to_string().lines().next(),
//!     Some("S_0(x) = 0.349(x - 1)^3 - 2.349(x - 1) + 5  for x in [1; 2]")
//! );
//! // S_1(2.5) from the printed coefficients: 0.254/8 + 1.048/4 - 1.301/2 + 3 = 2.643.
//! assert!((spline.value(2.5)? - 2.643).abs() < 1e-3);
//!
//! // A 3D route around an obstacle, smoothed and time-scaled for three axes.
//! let route = [
//!     Waypoint3::new(0., 0., 0.),
//!     Waypoint3::new(300., 0., 50.),
//!     Waypoint3::new(300., 200., 50.),
//!     Waypoint3::new(600., 250., 0.),
//! ];
//! let smoothed = NaturalSpline.smooth(&route)?;
//! let axes = [
//!     Kinematics { v_max: 500., a_max: 2000. },
//!     Kinematics { v_max: 400., a_max: 1500. },
//!     Kinematics { v_max: 200., a_max: 1000. },
//! ];
//! let motion = apply_to_axes(&smoothed, &TimeScalingConfig::new(axes))?;
//! assert!(motion.limit_ratio(&axes) <= 1.0); // every |v| ≤ v_max and |a| ≤ a_max, exactly
//! let x_axis = motion.axis(0)[0].to_interpolation_segment(1000.0); // for the x controller
//! assert!(x_axis.duration() > 0.0);
//! # Ok::<(), gantry_spline::SplineError>(())
//! ```

pub mod axes;
pub mod controller;
pub mod cubic;
mod error;
pub mod route;

pub use axes::{
    apply_to_axes, time_knots, AxisPolynomial, Kinematics, MotionSegment, SplineMotion, TimeKnot,
    TimeScalingConfig,
};
pub use controller::{
    run_algorithm1, AccelerationChange, AccelerationTable, ControllerStep, InterpolationSegment,
};
pub use cubic::{parse_points, Boundary, CubicSegment, CubicSpline};
pub use error::{PointProblem, SplineError};
pub use route::{
    MinimumDistance, NaturalSpline, PieceShape, RoutePiece, SharpAt, SharpCorners, SinusEdges,
    SmoothedRoute, Smoother, SmoothingConfig, SmoothingStrategy, Waypoint3,
};

// The README (what crates.io shows) is compiled and run as doc tests, so its examples cannot rot;
// this item exists only under `cargo test --doc` and does not change the rendered crate docs.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
