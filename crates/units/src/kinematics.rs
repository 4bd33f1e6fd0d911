//! The speed and acceleration limits of one axis: the one type geometry's profiles, spline's time
//! scaling and dispatch's controllers share, so the limits a plan was made under are the limits it
//! is checked against.

use std::fmt;

use serde::{Deserialize, Serialize};

/// Limits of one axis, in the internal length unit per second (squared); both absolute values.
///
/// ```
/// use gantry_units::Kinematics;
///
/// let x = Kinematics { v_max: 500.0, a_max: 2000.0 };
/// // From rest to full speed takes v/a seconds over v²/2a of travel.
/// assert_eq!(x.v_max / x.a_max, 0.25);
/// assert!(x.problem().is_none());
/// assert!(Kinematics { v_max: 0.0, a_max: 1.0 }.problem().is_some());
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Kinematics {
    /// Maximal speed.
    pub v_max: f64,
    /// Maximal acceleration (and deceleration).
    pub a_max: f64,
}

impl Kinematics {
    /// Why these limits cannot describe a real axis, if they cannot: both must be finite and > 0.
    pub fn problem(&self) -> Option<LimitProblem> {
        if !(self.v_max.is_finite() && self.v_max > 0.0) {
            return Some(LimitProblem::Speed(self.v_max));
        }
        if !(self.a_max.is_finite() && self.a_max > 0.0) {
            return Some(LimitProblem::Acceleration(self.a_max));
        }
        None
    }
}

/// Which limit of a [`Kinematics`] is unusable, with its value.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum LimitProblem {
    /// `v_max` is not finite and > 0.
    Speed(f64),
    /// `a_max` is not finite and > 0.
    Acceleration(f64),
}

impl fmt::Display for LimitProblem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            LimitProblem::Speed(v) => write!(f, "v_max {v} must be finite and > 0"),
            LimitProblem::Acceleration(a) => write!(f, "a_max {a} must be finite and > 0"),
        }
    }
}

impl std::error::Error for LimitProblem {}
