//! The braking law of a stop ("coordinated stop"), shared by the simulated controller and by
//! anyone who has to know where a stopped device comes to rest.
//!
//! A device that is stopped (by [`MotionController::stop`](crate::MotionController::stop), or by
//! a fault) cannot halt instantly; it brakes every axis within its `a_max`. The simulated
//! controller brakes along a straight line in axis space, in the current direction of travel: at
//! the braking instant `ts` each axis `i` has velocity `v_i`, the braking lasts
//! `T = max_i |v_i| / a_max_i`, and every axis decelerates at the constant rate `v_i / T`, so all
//! axes come to rest together at `ts + T`:
//!
//! ```text
//! p_i(ts + τ) = p_i(ts) + v_i·τ − v_i·τ² / (2T),   τ ∈ [0, T]
//! ```
//!
//! The axis with the largest `|v_i| / a_max_i` brakes at exactly its `a_max`; every other axis
//! brakes more gently, and the path does not bend, so a stop never sweeps anything the motion
//! would not have swept on its current heading. The engine models stops with
//! [`coordinated_stop`] — the very function the simulator runs — so its model and the simulated
//! device agree bit for bit.

use gantry_spline::controller::InterpolationSegment;
use serde::{Deserialize, Serialize};

/// Why [`coordinated_stop`] cannot compute a braking (its input describes no real device).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum BrakingError {
    /// The velocity and limit lists describe different numbers of axes.
    #[error("{velocities} velocities for {limits} acceleration limits; give one of each per axis")]
    LengthMismatch {
        /// Number of velocities.
        velocities: usize,
        /// Number of acceleration limits.
        limits: usize,
    },
    /// A velocity that is NaN or infinite.
    #[error("velocity {velocity} of axis {axis} must be finite")]
    InvalidVelocity {
        /// The axis.
        axis: usize,
        /// The rejected velocity.
        velocity: f64,
    },
    /// An acceleration limit that is not a finite positive number.
    #[error("a_max {a_max} of axis {axis} must be finite and > 0")]
    InvalidLimit {
        /// The axis.
        axis: usize,
        /// The rejected limit.
        a_max: f64,
    },
    /// The braking would take longer than any clock can count (a huge speed over a tiny limit).
    #[error("braking axis {axis} at {velocity} with a_max {a_max} takes too long to represent")]
    Overflow {
        /// The limiting axis.
        axis: usize,
        /// Its velocity.
        velocity: f64,
        /// Its acceleration limit.
        a_max: f64,
    },
}

/// A coordinated stop: how long it takes and what every axis does meanwhile.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CoordinatedStop {
    /// Seconds from the braking instant until every axis is at rest (`T`); 0 if all were at rest.
    pub duration: f64,
    /// Per axis (index = axis number), the braking as a controller segment relative to the axis
    /// position at the braking instant: `b = v_i`, `c = −v_i / (2T)`, `d = 0`, `domain_end = T`,
    /// `step_width = 1`. `None` for an axis at rest (and for every axis when `duration` is 0).
    pub segments: Vec<Option<InterpolationSegment>>,
}

impl CoordinatedStop {
    /// Offset of `axis` from its braking-instant position `tau` seconds into the braking (held
    /// at the rest offset afterwards; 0 for an axis at rest or one that does not exist).
    pub fn offset(&self, axis: usize, tau: f64) -> f64 {
        match self.segments.get(axis).copied().flatten() {
            Some(s) => s.offset_at(tau.clamp(0.0, s.domain_end)),
            None => 0.0,
        }
    }

    /// How far every axis travels while braking (`v_i·T/2`), in axis order: add it to the
    /// braking-instant position to get the rest position.
    pub fn rest_offsets(&self) -> Vec<f64> {
        self.segments
            .iter()
            .map(|s| s.map_or(0.0, |s| s.offset_at(s.domain_end)))
            .collect()
    }
}

/// The coordinated stop of a device whose axes move at `velocity` (per axis, at the braking
/// instant; 0 for a holding or idle axis) with acceleration limits `a_max`.
///
/// `T = max_i |v_i| / a_max_i`, raised by a few units in the last place where rounding would
/// otherwise let the limiting axis' deceleration `|2c| = |v_i| / T` exceed its `a_max`, so a
/// controller that checks its own braking against `a_max` never faults on it.
///
/// ```
/// use gantry_dispatch::coordinated_stop;
///
/// // x at 300 mm/s with a_max 1500 needs 0.2 s; y at 100 mm/s with a_max 1000 only 0.1 s,
/// // so y brakes more gently (500 mm/s²) and both rest at 0.2 s.
/// let stop = coordinated_stop(&[300.0, -100.0, 0.0], &[1500.0, 1000.0, 1000.0])?;
/// assert!((stop.duration - 0.2).abs() < 1e-15);
/// let rest = stop.rest_offsets();
/// assert!((rest[0] - 30.0).abs() < 1e-12 && (rest[1] + 10.0).abs() < 1e-12);
/// assert_eq!(stop.segments[2], None);
/// # Ok::<(), gantry_dispatch::BrakingError>(())
/// ```
pub fn coordinated_stop(velocity: &[f64], a_max: &[f64]) -> Result<CoordinatedStop, BrakingError> {
    coordinated_stop_over(velocity, a_max, 0.0)
}

/// [`coordinated_stop`] taking at least `at_least` seconds (when some axis moves): every axis
/// decelerates at `|v_i| / T` with `T = max(max_i |v_i| / a_max_i, at_least)`, so each stays
/// within its `a_max` and the device comes to rest on the same line as its own coordinated stop,
/// only later. Several devices that run one path together brake over their common longest `T`
/// this way, so the braked motion of all their axes stays on the path's tangent (the live
/// engine's path-coherent stop). A non-finite or negative `at_least` counts as 0.
///
/// ```
/// use gantry_dispatch::coordinated_stop_over;
///
/// // x at 300 mm/s with a_max 1500 needs 0.2 s alone; over 0.5 s it brakes at 600 mm/s² and
/// // travels 300 · 0.5 / 2 = 75 mm.
/// let stop = coordinated_stop_over(&[300.0], &[1500.0], 0.5)?;
/// assert_eq!(stop.duration, 0.5);
/// assert!((stop.rest_offsets()[0] - 75.0).abs() < 1e-12);
/// # Ok::<(), gantry_dispatch::BrakingError>(())
/// ```
pub fn coordinated_stop_over(
    velocity: &[f64],
    a_max: &[f64],
    at_least: f64,
) -> Result<CoordinatedStop, BrakingError> {
    if velocity.len() != a_max.len() {
        return Err(BrakingError::LengthMismatch {
            velocities: velocity.len(),
            limits: a_max.len(),
        });
    }
    let mut duration: f64 = 0.0;
    let mut limiting = 0;
    for (axis, (&v, &a)) in velocity.iter().zip(a_max).enumerate() {
        if !v.is_finite() {
            return Err(BrakingError::InvalidVelocity { axis, velocity: v });
        }
        if !(a.is_finite() && a > 0.0) {
            return Err(BrakingError::InvalidLimit { axis, a_max: a });
        }
        let t = v.abs() / a;
        if t > duration {
            duration = t;
            limiting = axis;
        }
    }
    let none = || vec![None; velocity.len()];
    if duration > 0.0 && at_least.is_finite() && at_least > duration {
        duration = at_least;
    }
    if duration == 0.0 {
        return Ok(CoordinatedStop {
            duration: 0.0,
            segments: none(),
        });
    }
    if !(2.0 * duration).is_finite() {
        return Err(BrakingError::Overflow {
            axis: limiting,
            velocity: velocity[limiting],
            a_max: a_max[limiting],
        });
    }
    // The deceleration as the segment encodes it is 2·c = 2·(v / (2T)); the quotient v / a was
    // rounded, so it may exceed a_max by an ulp or two. Lengthen T until it does not.
    let within = |t: f64| {
        velocity
            .iter()
            .zip(a_max)
            .all(|(&v, &a)| (2.0 * (v / (2.0 * t))).abs() <= a)
    };
    for _ in 0..64 {
        if within(duration) {
            break;
        }
        duration = duration.next_up();
    }
    let segments = velocity
        .iter()
        .map(|&v| {
            (v != 0.0).then(|| InterpolationSegment {
                b: v,
                c: -v / (2.0 * duration),
                d: 0.0,
                domain_end: duration,
                step_width: 1.0,
            })
        })
        .collect();
    Ok(CoordinatedStop { duration, segments })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_at_rest_is_no_braking() {
        let stop = coordinated_stop(&[0.0, -0.0], &[1.0, 2.0]).expect("valid");
        assert_eq!(stop.duration, 0.0);
        assert_eq!(stop.segments, vec![None, None]);
        assert_eq!(stop.rest_offsets(), vec![0.0, 0.0]);
        assert_eq!(
            coordinated_stop(&[], &[]).expect("no axes").segments,
            Vec::new()
        );
    }

    #[test]
    fn bad_input_is_an_error() {
        assert!(matches!(
            coordinated_stop(&[1.0], &[1.0, 2.0]),
            Err(BrakingError::LengthMismatch {
                velocities: 1,
                limits: 2
            })
        ));
        assert!(matches!(
            coordinated_stop(&[f64::NAN], &[1.0]),
            Err(BrakingError::InvalidVelocity { axis: 0, .. })
        ));
        for a in [0.0, -1.0, f64::INFINITY, f64::NAN] {
            assert!(matches!(
                coordinated_stop(&[1.0, 1.0], &[1.0, a]),
                Err(BrakingError::InvalidLimit { axis: 1, .. })
            ));
        }
        assert!(matches!(
            coordinated_stop(&[1e300], &[1e-300]),
            Err(BrakingError::Overflow { axis: 0, .. })
        ));
    }

    #[test]
    fn limiting_axis_never_exceeds_a_max_by_rounding() {
        // Velocities and limits whose quotients are not representable: the encoded deceleration
        // 2c must still stay within a_max, and T must stay within a few ulps of |v|/a.
        let mut seed: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..20_000 {
            let v = [
                (next() - 0.5) * 2000.0,
                (next() - 0.5) * 700.0,
                next() * 1e-3,
            ];
            let a = [next() * 5000.0 + 1e-3, next() * 3000.0 + 0.1, next() + 1e-6];
            let stop = coordinated_stop(&v, &a).expect("valid");
            let ideal = v
                .iter()
                .zip(&a)
                .map(|(v, a)| v.abs() / a)
                .fold(0.0, f64::max);
            assert!(stop.duration >= ideal);
            assert!(stop.duration - ideal <= 8.0 * f64::EPSILON * ideal);
            for (i, s) in stop.segments.iter().enumerate() {
                let s = s.expect("moving axis");
                assert!(
                    (2.0 * s.c).abs() <= a[i],
                    "axis {i}: {} > {}",
                    2.0 * s.c,
                    a[i]
                );
                assert_eq!(s.b, v[i]);
                assert_eq!(s.domain_end, stop.duration);
            }
        }
    }
}
