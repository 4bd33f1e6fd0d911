//! The controller-facing segment format of thesis §2.4.7 "Interpolation Formula".
//!
//! Motion controllers do not get sampled positions; they get one small record per polynomial piece
//! and evaluate it themselves (thesis Algorithm 1). This type is the plain-data contract between
//! the smoothing crate (which produces it) and the dispatch crate (which queues it on controllers).
//!
//! Beside it live the two other controller-side pieces of §2.4.7: the compressed acceleration table
//! (Fig. 2.19) and a reference evaluator of Algorithm 1 that simulated controllers and tests run.

use serde::{Deserialize, Serialize};

use crate::SplineError;

/// One queued motion-controller segment on one axis.
///
/// The axis position relative to where the segment starts is
/// `p(x) = b·x + c·x² + d·x³` for `x ∈ [0, domain_end]` (the thesis' offset `a` is omitted because
/// segments are relative), and `x` advances by `step_width` per second, so the segment lasts
/// `domain_end / step_width` seconds.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct InterpolationSegment {
    /// Linear coefficient.
    pub b: f64,
    /// Quadratic coefficient.
    pub c: f64,
    /// Cubic coefficient.
    pub d: f64,
    /// Largest parameter value the controller evaluates (`D_e`); the domain starts at 0.
    pub domain_end: f64,
    /// Parameter advance per second (`S_w`).
    pub step_width: f64,
}

impl InterpolationSegment {
    /// Duration of the segment in seconds: `domain_end / step_width`.
    pub fn duration(&self) -> f64 {
        self.domain_end / self.step_width
    }

    /// Position offset from the segment start at parameter `x`.
    pub fn offset_at(&self, x: f64) -> f64 {
        ((self.d * x + self.c) * x + self.b) * x
    }
}

/// One row of the compressed acceleration table (thesis Fig. 2.19): from `t` on, the axis
/// accelerates with `acceleration` until the next row.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AccelerationChange {
    /// Time the value takes effect.
    pub t: f64,
    /// Acceleration applied from `t` on.
    pub acceleration: f64,
}

/// The compressed acceleration table of thesis Fig. 2.19 for one axis: the motion is cut into
/// ticks of `tick` seconds, each tick gets the constant acceleration that carries the velocity
/// exactly from its value at the tick's start to its value at the tick's end, and a row is only
/// written where that acceleration changes by more than `tolerance`.
///
/// Piecewise-constant accelerations (trapezoidal moves) compress to a few rows; a cubic spline's
/// acceleration changes every tick (thesis Fig. 2.20), so it barely compresses — which is why the
/// thesis prefers the interpolation formula ([`InterpolationSegment`]) for splines.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AccelerationTable {
    /// Tick length in seconds.
    pub tick: f64,
    /// Velocity at the start.
    pub start_velocity: f64,
    /// Rows in time order.
    pub changes: Vec<AccelerationChange>,
    /// End of the motion.
    pub end: f64,
}

impl AccelerationTable {
    /// Builds the table from a velocity function on `[0, end]`.
    ///
    /// # Errors
    /// [`SplineError::InvalidConfig`] for a non-positive tick, a negative or non-finite end, or a
    /// negative tolerance.
    pub fn from_velocity(
        velocity: impl Fn(f64) -> f64,
        end: f64,
        tick: f64,
        tolerance: f64,
    ) -> Result<Self, SplineError> {
        if !(tick.is_finite() && tick > 0.0) {
            return Err(SplineError::InvalidConfig {
                field: "tick",
                value: tick,
                reason: "must be a positive number of seconds",
            });
        }
        if !(end.is_finite() && end >= 0.0) {
            return Err(SplineError::InvalidConfig {
                field: "end",
                value: end,
                reason: "must be a finite duration >= 0",
            });
        }
        if tolerance.is_nan() || tolerance < 0.0 {
            return Err(SplineError::InvalidConfig {
                field: "tolerance",
                value: tolerance,
                reason: "must be >= 0",
            });
        }
        let mut changes: Vec<AccelerationChange> = Vec::new();
        let mut t = 0.0;
        let mut step = 0u64;
        while t < end {
            step += 1;
            let next = (step as f64 * tick).min(end);
            let acceleration = (velocity(next) - velocity(t)) / (next - t);
            match changes.last() {
                Some(last) if (last.acceleration - acceleration).abs() <= tolerance => {}
                _ => changes.push(AccelerationChange { t, acceleration }),
            }
            t = next;
        }
        Ok(Self {
            tick,
            start_velocity: velocity(0.0),
            changes,
            end,
        })
    }

    /// Replays the table like a controller would: velocity and position offset at time `t`.
    pub fn replay(&self, t: f64) -> (f64, f64) {
        let (mut v, mut x) = (self.start_velocity, 0.0);
        for (i, row) in self.changes.iter().enumerate() {
            if row.t >= t {
                break;
            }
            let until = self.changes.get(i + 1).map_or(self.end, |n| n.t).min(t);
            let dt = until - row.t;
            x += v * dt + 0.5 * row.acceleration * dt * dt;
            v += row.acceleration * dt;
        }
        (v, x)
    }
}

/// One executed step of [`run_algorithm1`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerStep {
    /// Parameter value at the end of the step.
    pub x: f64,
    /// Position offset reached (`d·x³ + c·x² + b·x`).
    pub position: f64,
    /// The thesis' "accel": `(pos − oldpos) / x_inc`, the ratio applied to the axis for this step.
    pub accel: f64,
    /// Seconds the controller waits for this step (`x_inc / S_w`; shorter for a final partial step).
    pub wait: f64,
}

/// The reference evaluator of thesis Algorithm 1, for simulated controllers: steps the parameter
/// from 0 to `D_e` by `x_inc`, computes `pos = d·x³ + c·x² + b·x` and
/// `accel = (pos − oldpos) / x_inc`, and signals [`SplineError::AccelerationTooHigh`] as soon as
/// `|accel| > max_accel`.
///
/// The thesis' loop does not say what happens when `D_e` is not a multiple of `x_inc`; here the last
/// step is shortened so the segment ends exactly at `D_e` (its ratio uses its real length).
/// Because `accel` is the mean slope `dp/dx` over the step, a segment whose velocity never exceeds
/// `v_max` passes with `max_accel = v_max / S_w`.
///
/// # Errors
/// [`SplineError::InvalidConfig`] when `x_inc` is not positive (the thesis' `Ensure: x_inc > 0`),
/// `max_accel` is negative or NaN, or the segment's domain end is negative or not finite; [`SplineError::AccelerationTooHigh`] as above.
pub fn run_algorithm1(
    segment: &InterpolationSegment,
    x_inc: f64,
    max_accel: f64,
) -> Result<Vec<ControllerStep>, SplineError> {
    if !(x_inc.is_finite() && x_inc > 0.0) {
        return Err(SplineError::InvalidConfig {
            field: "x_inc",
            value: x_inc,
            reason: "must be positive (Algorithm 1: ensure x_inc > 0)",
        });
    }
    if max_accel.is_nan() || max_accel < 0.0 {
        return Err(SplineError::InvalidConfig {
            field: "max_accel",
            value: max_accel,
            reason: "must be a limit >= 0",
        });
    }
    if !(segment.domain_end.is_finite() && segment.domain_end >= 0.0) {
        return Err(SplineError::InvalidConfig {
            field: "domain_end",
            value: segment.domain_end,
            reason: "must be a finite parameter >= 0",
        });
    }
    let mut steps = Vec::new();
    let (mut x, mut old_position) = (0.0, 0.0);
    let mut step = 0u64;
    while x < segment.domain_end {
        step += 1;
        let next = (step as f64 * x_inc).min(segment.domain_end);
        let position = segment.offset_at(next);
        let accel = (position - old_position) / (next - x);
        if accel.is_nan() || accel.abs() > max_accel {
            return Err(SplineError::AccelerationTooHigh {
                step: steps.len() + 1,
                x: next,
                accel,
                limit: max_accel,
            });
        }
        steps.push(ControllerStep {
            x: next,
            position,
            accel,
            wait: (next - x) / segment.step_width,
        });
        old_position = position;
        x = next;
    }
    Ok(steps)
}
