//! The one error type of this crate.
//!
//! Every message says what is wrong and how to fix it, because these errors reach users unchanged
//! (the `gantry spline` command prints them and exits 2). Fields are structured so callers can react
//! to them (for example, drop the duplicated waypoint) instead of parsing text.

/// Why a spline, a smoothed route, a time scaling or a controller run could not be produced.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SplineError {
    /// Fewer than two points were given (thesis CSI-T01, CSI-T02).
    #[error("a cubic spline needs at least 2 points, got {given}; pass two or more points with distinct x values")]
    TooFewPoints {
        /// How many points were given.
        given: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("point {index} has a non-finite coordinate ({x}, {y}); replace NaN or infinite values with finite numbers")]
    NonFinitePoint {
        /// Position of the point in the input.
        index: usize,
        /// Its x value.
        x: f64,
        /// Its y value.
        y: f64,
    },
    /// Two points share one x value, so no function can pass through both.
    #[error("points {first} ({x}, {y_first}) and {second} ({x}, {y_second}) share x = {x}; a spline is a function of x, so remove one of them or give them distinct x values")]
    DuplicateX {
        /// Input position of the first of the two points.
        first: usize,
        /// Input position of the second of the two points.
        second: usize,
        /// The shared x value.
        x: f64,
        /// y of the first point.
        y_first: f64,
        /// y of the second point.
        y_second: f64,
    },
    /// An end slope for a clamped spline is NaN or infinite.
    #[error("the end slopes of a clamped spline must be finite, got {start} and {end}; pass finite slopes")]
    NonFiniteSlope {
        /// Slope at the first point.
        start: f64,
        /// Slope at the last point.
        end: f64,
    },
    /// A spline was evaluated outside the x range it was built on.
    #[error("x = {x} lies outside the spline's domain [{start}; {end}]; evaluate only inside the domain")]
    OutsideDomain {
        /// The requested parameter.
        x: f64,
        /// First knot.
        start: f64,
        /// Last knot.
        end: f64,
    },
    /// Text could not be read as a list of `x,y` points.
    #[error("cannot read point {index} `{text}`: {reason}; write points as x,y pairs separated by spaces, e.g. \"1,5 2,3 3,3\"")]
    InvalidPoint {
        /// Position of the point in the text (0-based).
        index: usize,
        /// The offending text.
        text: String,
        /// What is wrong with it.
        reason: PointProblem,
    },
    /// A route needs at least two waypoints.
    #[error("a route needs at least 2 waypoints, got {given}; add a start and a goal")]
    TooFewWaypoints {
        /// How many waypoints were given.
        given: usize,
    },
    /// A waypoint coordinate is NaN or infinite.
    #[error("waypoint {index} has a non-finite coordinate ({x}, {y}, {z}); replace NaN or infinite values with finite numbers")]
    NonFiniteWaypoint {
        /// Position of the waypoint in the route.
        index: usize,
        /// x coordinate.
        x: f64,
        /// y coordinate.
        y: f64,
        /// z coordinate.
        z: f64,
    },
    /// Two consecutive waypoints coincide, so the route has a leg of zero length.
    #[error(
        "waypoints {first} and {second} are both at ({x}, {y}, {z}); remove the repeated waypoint"
    )]
    RepeatedWaypoint {
        /// Index of the first waypoint.
        first: usize,
        /// Index of the second waypoint.
        second: usize,
        /// x coordinate.
        x: f64,
        /// y coordinate.
        y: f64,
        /// z coordinate.
        z: f64,
    },
    /// An axis limit is not a positive finite number.
    #[error("axis {axis} needs positive finite limits, got v_max = {v_max} and a_max = {a_max}; give the axis' real maximum speed and acceleration")]
    InvalidKinematics {
        /// Axis index (0 = x, 1 = y, 2 = z).
        axis: usize,
        /// The given maximum speed.
        v_max: f64,
        /// The given maximum acceleration.
        a_max: f64,
    },
    /// A configuration value is out of range.
    #[error("configuration `{field}` = {value} is invalid: {reason}")]
    InvalidConfig {
        /// Name of the field.
        field: &'static str,
        /// The given value.
        value: f64,
        /// What the value must be instead.
        reason: &'static str,
    },
    /// The time scaling produced non-finite values (limits or coordinates so extreme that the
    /// arithmetic overflowed).
    #[error("time scaling failed: a segment's limit ratio became {ratio}; use coordinates and axis limits of realistic magnitude")]
    TimeScalingFailed {
        /// The offending ratio.
        ratio: f64,
    },
    /// A simulated motion controller (thesis Algorithm 1) saw a step that needs a higher ratio than allowed.
    #[error("controller step {step} at x = {x} needs |accel| = {accel}, above the limit {limit}; slow the segment down (larger domain or smaller step width) or raise the limit")]
    AccelerationTooHigh {
        /// Step number (1-based, as in the loop of Algorithm 1).
        step: usize,
        /// Parameter value at the end of the step.
        x: f64,
        /// The ratio the step needs.
        accel: f64,
        /// The configured limit.
        limit: f64,
    },
}

/// What is wrong with one `x,y` point of a text ([`SplineError::InvalidPoint`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum PointProblem {
    /// Not exactly one comma separates x and y.
    #[error("expected one comma between x and y")]
    NoComma,
    /// The part before the comma is not a number.
    #[error("x is not a number")]
    X,
    /// The part after the comma is not a number.
    #[error("y is not a number")]
    Y,
}
