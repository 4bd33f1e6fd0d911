//! Kinematic profiles: how an axis gets from one position to another under its speed and acceleration
//! limits (thesis §2.4.1 `kinematic_a`), turned into [`AxisMotion`]s for detection and dispatch.
//!
//! * [`Trapezoid`] — the time-optimal rest-to-rest profile under `v_max` and `a_max` in closed form:
//!   accelerate at `a_max`, cruise at `v_max`, decelerate at `a_max` (a triangle when the distance is too
//!   short to reach `v_max`). It can be stretched to a longer duration (closed form: same acceleration,
//!   lower cruise speed) and delayed, which is how an arm waits for another one.
//! * [`MultiAxisMove`] — three axes moved together, by [`Coordination`]: along a straight line with
//!   every axis starting and ending together (the default), ending together but each axis with its own
//!   shape, or each axis as fast as it can.
//! * [`AxisProfile`] — the small trait behind which a jerk-limited S-curve (degree-3 segments, which
//!   [`Segment`] already allows) can sit later.
//!
//! Positions are in the engine's length unit, times in seconds.

use gantry_units::Axis;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::motion::{AxisMotion, BodyMotion, MotionError, Segment};
use crate::AxisLimits;

/// Relative slack accepted when a requested duration is a rounding error shorter than the minimum.
const DURATION_SLACK: f64 = 1e-12;

/// What is wrong with a profile request.
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum ProfileError {
    /// Speed or acceleration limit is not a finite positive number.
    #[error("kinematic limits must be finite and > 0, got v_max = {v_max}, a_max = {a_max}")]
    InvalidLimits {
        /// The speed limit given.
        v_max: f64,
        /// The acceleration limit given.
        a_max: f64,
    },
    /// A position, time or duration is NaN or infinite.
    #[error("{what} must be finite, got {value}")]
    NotFinite {
        /// Which input.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// A stretch asked for less time than the profile needs.
    #[error("requested duration {requested} s is shorter than the minimum {minimum} s; ask for at least the minimum")]
    TooShort {
        /// Requested duration (s).
        requested: f64,
        /// Shortest possible duration (s).
        minimum: f64,
    },
    /// A body was asked to move along an axis it has no motor for.
    #[error("axis {axis} has no motor but must travel {distance}; move it through a parent that owns the axis")]
    NoMotor {
        /// The axis.
        axis: Axis,
        /// The distance requested.
        distance: f64,
    },
    /// The generated segments broke a motion invariant (cannot happen for finite inputs).
    #[error("profile produced an invalid motion: {0}")]
    Motion(#[from] MotionError),
}

/// Speed and acceleration limits of one axis (the workspace's one limits type, from gantry-units).
pub use gantry_units::Kinematics;

/// The limits, unless they cannot describe a real axis.
fn check(k: &Kinematics) -> Result<(), ProfileError> {
    match k.problem() {
        None => Ok(()),
        Some(_) => Err(ProfileError::InvalidLimits {
            v_max: k.v_max,
            a_max: k.a_max,
        }),
    }
}

impl From<&AxisLimits> for Kinematics {
    fn from(l: &AxisLimits) -> Kinematics {
        Kinematics {
            v_max: l.v_max,
            a_max: l.a_max,
        }
    }
}

impl From<AxisLimits> for Kinematics {
    fn from(l: AxisLimits) -> Kinematics {
        Kinematics::from(&l)
    }
}

fn finite(what: &'static str, value: f64) -> Result<f64, ProfileError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ProfileError::NotFinite { what, value })
    }
}

/// Shortest rest-to-rest time over `distance` (sign ignored) under `kin`: `D/v + v/a` when the cruise
/// speed is reached (`D ≥ v²/a`), else `2 √(D/a)`.
pub fn minimum_duration(distance: f64, kin: Kinematics) -> f64 {
    let d = distance.abs();
    if d * kin.a_max >= kin.v_max * kin.v_max {
        d / kin.v_max + kin.v_max / kin.a_max
    } else {
        2.0 * (d / kin.a_max).sqrt()
    }
}

/// A one-dimensional motion profile from rest to rest. Implemented by [`Trapezoid`]; a jerk-limited
/// S-curve can implement it later with degree-3 segments.
pub trait AxisProfile {
    /// When the profile starts (s).
    fn start_time(&self) -> f64;
    /// How long it takes (s).
    fn duration(&self) -> f64;
    /// The profile as an axis motion (constant before its start and after its end).
    fn axis_motion(&self) -> AxisMotion;
    /// The same move taking exactly `duration` seconds (not less than [`AxisProfile::duration`]).
    fn stretched(&self, duration: f64) -> Result<Self, ProfileError>
    where
        Self: Sized;
    /// The same move started `dt` seconds later.
    fn delayed(&self, dt: f64) -> Self
    where
        Self: Sized;
    /// When the profile ends (s).
    fn end_time(&self) -> f64 {
        self.start_time() + self.duration()
    }
}

/// A symmetric trapezoidal (or triangular, `cruise_time = 0`) rest-to-rest profile: accelerate for
/// `ramp_time`, cruise for `cruise_time`, decelerate for `ramp_time`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Trapezoid {
    /// When it starts (s).
    pub start_time: f64,
    /// Start position.
    pub from: f64,
    /// End position.
    pub to: f64,
    /// Acceleration used, magnitude (≤ the axis' `a_max`).
    pub acceleration: f64,
    /// Speed reached, magnitude (`acceleration · ramp_time`, ≤ the axis' `v_max`).
    pub cruise_speed: f64,
    /// Duration of each ramp (s).
    pub ramp_time: f64,
    /// Duration at cruise speed (s); for a zero distance this is the time spent holding.
    pub cruise_time: f64,
}

impl Trapezoid {
    /// The time-optimal profile from `from` to `to` under `kin`, starting at `start_time`.
    pub fn time_optimal(
        from: f64,
        to: f64,
        kin: Kinematics,
        start_time: f64,
    ) -> Result<Trapezoid, ProfileError> {
        check(&kin)?;
        let (from, to) = (finite("start position", from)?, finite("end position", to)?);
        let start_time = finite("start time", start_time)?;
        let d = (to - from).abs();
        let (a, v) = (kin.a_max, kin.v_max);
        let (ramp, cruise) = if d * a >= v * v {
            (v / a, d / v - v / a)
        } else {
            ((d / a).sqrt(), 0.0)
        };
        Ok(Trapezoid {
            start_time,
            from,
            to,
            acceleration: a,
            cruise_speed: a * ramp,
            ramp_time: ramp,
            cruise_time: cruise.max(0.0),
        })
    }

    /// A profile that holds `at` for `duration` seconds.
    pub fn hold(at: f64, start_time: f64, duration: f64) -> Trapezoid {
        Trapezoid {
            start_time,
            from: at,
            to: at,
            acceleration: 0.0,
            cruise_speed: 0.0,
            ramp_time: 0.0,
            cruise_time: duration.max(0.0),
        }
    }

    /// Signed distance `to − from`.
    pub fn distance(&self) -> f64 {
        self.to - self.from
    }

    /// The segments: up to three (ramp up, cruise, ramp down); at least one.
    pub fn segments(&self) -> Vec<Segment> {
        let s = if self.to >= self.from { 1.0 } else { -1.0 };
        let (a, v, r, c) = (
            self.acceleration,
            self.cruise_speed,
            self.ramp_time,
            self.cruise_time,
        );
        let t0 = self.start_time;
        let (t1, t2) = (t0 + r, t0 + r + c);
        let t3 = t2 + r;
        let ramp_distance = 0.5 * a * r * r;
        let mut out = Vec::with_capacity(3);
        if r > 0.0 {
            out.push(Segment::new(t0, t1, [self.from, 0.0, 0.5 * s * a, 0.0]));
        }
        if c > 0.0 {
            out.push(Segment::new(
                t1,
                t2,
                [self.from + s * ramp_distance, s * v, 0.0, 0.0],
            ));
        }
        if r > 0.0 {
            out.push(Segment::new(
                t2,
                t3,
                [self.to - s * ramp_distance, s * v, -0.5 * s * a, 0.0],
            ));
        }
        if out.is_empty() {
            out.push(Segment::constant(t0, t0, self.from));
        }
        out
    }

    /// Position at `t`.
    pub fn position(&self, t: f64) -> f64 {
        self.axis_motion().position(t)
    }
}

impl AxisProfile for Trapezoid {
    fn start_time(&self) -> f64 {
        self.start_time
    }

    fn duration(&self) -> f64 {
        2.0 * self.ramp_time + self.cruise_time
    }

    fn axis_motion(&self) -> AxisMotion {
        // Segments are built contiguous and continuous; a failure would be a bug, so fall back to the
        // constant end position rather than panic.
        AxisMotion::new(self.segments()).unwrap_or_else(|_| AxisMotion::constant(self.to))
    }

    /// Closed form: keep the acceleration, lower the cruise speed to
    /// `v = 2aD / (aT + √(a²T² − 4aD))` (the smaller root of `T = D/v + v/a`).
    fn stretched(&self, duration: f64) -> Result<Trapezoid, ProfileError> {
        let duration = finite("duration", duration)?;
        let minimum = AxisProfile::duration(self);
        if duration < minimum * (1.0 - DURATION_SLACK) {
            return Err(ProfileError::TooShort {
                requested: duration,
                minimum,
            });
        }
        let duration = duration.max(minimum);
        let d = self.distance().abs();
        if d == 0.0 || self.acceleration <= 0.0 {
            return Ok(Trapezoid::hold(self.from, self.start_time, duration));
        }
        let a = self.acceleration;
        let disc = (a * a * duration * duration - 4.0 * a * d).max(0.0);
        let v = 2.0 * a * d / (a * duration + disc.sqrt());
        let mut ramp = v / a;
        let mut cruise = duration - 2.0 * ramp;
        let mut acc = a;
        if cruise < 0.0 {
            // Rounding at the triangular limit: make it an exact triangle of the requested length.
            ramp = 0.5 * duration;
            cruise = 0.0;
            acc = d / (ramp * ramp);
        }
        Ok(Trapezoid {
            acceleration: acc,
            cruise_speed: acc * ramp,
            ramp_time: ramp,
            cruise_time: cruise,
            ..*self
        })
    }

    fn delayed(&self, dt: f64) -> Trapezoid {
        Trapezoid {
            start_time: self.start_time + dt,
            ..*self
        }
    }
}

/// How the axes of a [`MultiAxisMove`] are coordinated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Coordination {
    /// All axes start and end together and the origin moves along the straight line between start and
    /// end (every axis follows the same normalised profile). The default: the swept volume is the
    /// smallest and easiest to reason about.
    #[default]
    StraightLine,
    /// All axes start and end together, but each keeps its own full acceleration (stretched per axis):
    /// never slower than the straight line, the path may bend.
    EndTogether,
    /// Each axis as fast as it can; axes finish at different times.
    Independent,
}

/// A move of up to three axes from `from` to `to` (one [`Trapezoid`] per axis, index =
/// [`Axis::index`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MultiAxisMove {
    /// Profile per axis.
    pub axes: [Trapezoid; 3],
    /// How they were coordinated.
    pub coordination: Coordination,
}

impl MultiAxisMove {
    /// The fastest move from `from` to `to` under the per-axis limits (`None` = no motor on that axis;
    /// such an axis must not travel), coordinated as asked, starting at `start_time`.
    pub fn plan(
        from: [f64; 3],
        to: [f64; 3],
        limits: [Option<Kinematics>; 3],
        coordination: Coordination,
        start_time: f64,
    ) -> Result<MultiAxisMove, ProfileError> {
        let start_time = finite("start time", start_time)?;
        let mut dist = [0.0; 3];
        for axis in Axis::ALL {
            let i = axis.index();
            finite("start position", from[i])?;
            finite("end position", to[i])?;
            dist[i] = (to[i] - from[i]).abs();
            match limits[i] {
                Some(k) => check(&k)?,
                None if dist[i] != 0.0 => {
                    return Err(ProfileError::NoMotor {
                        axis,
                        distance: to[i] - from[i],
                    })
                }
                None => {}
            }
        }
        let optimal = |i: usize| match limits[i] {
            Some(k) => Trapezoid::time_optimal(from[i], to[i], k, start_time),
            None => Ok(Trapezoid::hold(from[i], start_time, 0.0)),
        };
        let axes = match coordination {
            Coordination::Independent => [optimal(0)?, optimal(1)?, optimal(2)?],
            Coordination::EndTogether => {
                let axes = [optimal(0)?, optimal(1)?, optimal(2)?];
                let t = axes.iter().map(AxisProfile::duration).fold(0.0, f64::max);
                [
                    axes[0].stretched(t)?,
                    axes[1].stretched(t)?,
                    axes[2].stretched(t)?,
                ]
            }
            Coordination::StraightLine => {
                // Normalised path parameter s: 0 → 1 with limits min_i(v_i / D_i), min_i(a_i / D_i).
                let mut vs = f64::INFINITY;
                let mut as_ = f64::INFINITY;
                for i in 0..3 {
                    if let (Some(k), true) = (limits[i], dist[i] > 0.0) {
                        vs = vs.min(k.v_max / dist[i]);
                        as_ = as_.min(k.a_max / dist[i]);
                    }
                }
                if vs.is_infinite() {
                    std::array::from_fn(|i| Trapezoid::hold(from[i], start_time, 0.0))
                } else {
                    let s = Trapezoid::time_optimal(
                        0.0,
                        1.0,
                        Kinematics {
                            v_max: vs,
                            a_max: as_,
                        },
                        start_time,
                    )?;
                    std::array::from_fn(|i| {
                        if dist[i] > 0.0 {
                            Trapezoid {
                                start_time,
                                from: from[i],
                                to: to[i],
                                acceleration: s.acceleration * dist[i],
                                cruise_speed: s.cruise_speed * dist[i],
                                ramp_time: s.ramp_time,
                                cruise_time: s.cruise_time,
                            }
                        } else {
                            Trapezoid::hold(from[i], start_time, AxisProfile::duration(&s))
                        }
                    })
                }
            }
        };
        Ok(MultiAxisMove { axes, coordination })
    }

    /// When the move starts.
    pub fn start_time(&self) -> f64 {
        self.axes[0].start_time
    }

    /// Until the last axis arrives (s).
    pub fn duration(&self) -> f64 {
        self.axes
            .iter()
            .map(AxisProfile::duration)
            .fold(0.0, f64::max)
    }

    /// The same move taking exactly `duration` seconds on every axis. A straight-line move stays
    /// straight: every axis keeps its acceleration and all share the new ramp and cruise times.
    pub fn stretched(&self, duration: f64) -> Result<MultiAxisMove, ProfileError> {
        let minimum = self.duration();
        let d = finite("duration", duration)?;
        if d < minimum * (1.0 - DURATION_SLACK) {
            return Err(ProfileError::TooShort {
                requested: d,
                minimum,
            });
        }
        let d = d.max(minimum);
        Ok(MultiAxisMove {
            axes: [
                self.axes[0].stretched(d)?,
                self.axes[1].stretched(d)?,
                self.axes[2].stretched(d)?,
            ],
            coordination: self.coordination,
        })
    }

    /// The same move started `dt` seconds later.
    pub fn delayed(&self, dt: f64) -> MultiAxisMove {
        MultiAxisMove {
            axes: self.axes.map(|a| a.delayed(dt)),
            coordination: self.coordination,
        }
    }

    /// The move as a body motion (own axis values of the moved body).
    pub fn body_motion(&self) -> BodyMotion {
        BodyMotion::from_axes(self.axes.map(|a| a.axis_motion()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Farthest rest-to-rest distance in time `t` (independent closed form: bang-bang until v_max).
    fn reach(t: f64, k: Kinematics) -> f64 {
        if t <= 2.0 * k.v_max / k.a_max {
            k.a_max * t * t / 4.0
        } else {
            k.v_max * t - k.v_max * k.v_max / k.a_max
        }
    }

    /// Minimal time by bisection on `reach(t) = d`.
    fn brute_minimum(d: f64, k: Kinematics) -> f64 {
        let (mut lo, mut hi) = (0.0, 1.0);
        while reach(hi, k) < d {
            hi *= 2.0;
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if reach(mid, k) < d {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        hi
    }

    /// Samples densely and checks limits, start and end.
    fn check_limits(m: &AxisMotion, from: f64, to: f64, t0: f64, t1: f64, k: Kinematics) {
        let n = 2000;
        for i in 0..=n {
            let t = t0 + (t1 - t0) * i as f64 / n as f64;
            assert!(
                m.velocity(t).abs() <= k.v_max * (1.0 + 1e-9),
                "v at {t}: {}",
                m.velocity(t)
            );
            assert!(
                m.acceleration(t).abs() <= k.a_max * (1.0 + 1e-9),
                "a at {t}"
            );
            let p = m.position(t);
            assert!(
                p >= from.min(to) - 1e-9 && p <= from.max(to) + 1e-9,
                "overshoot at {t}"
            );
        }
        assert!((m.position(t0) - from).abs() <= 1e-9 * (1.0 + from.abs()));
        assert!((m.position(t1) - to).abs() <= 1e-9 * (1.0 + to.abs()));
        // At rest at the end, to the resolution of time: `t1` may fall a few ulps before the end of
        // the braking segment, where the velocity is a_max times that gap (with a_max 1e4 times
        // v_max and t1 ≈ 1200 s, 3e-9 — found by proptest: from 296.8 to −476.6 at v_max 1.6,
        // a_max 17 141, stretched 2.48×).
        let ulps = 4.0 * f64::EPSILON * t1.abs();
        assert!(
            m.velocity(t1).abs() <= 1e-9 * k.v_max + k.a_max * ulps,
            "still moving at the end: v({t1}) = {}",
            m.velocity(t1)
        );
    }

    #[test]
    fn a_stretched_line_with_a_steep_profile_ends_at_rest() {
        // The case proptest found (see `check_limits`): the braking of a 773 mm move at 1.6 mm/s
        // and 17 141 mm/s² ends within a few ulps of the stretched duration.
        let ks = [
            Kinematics {
                v_max: 1.0,
                a_max: 1.0,
            },
            Kinematics {
                v_max: 1.5971510830689402,
                a_max: 17140.653306864362,
            },
            Kinematics {
                v_max: 1.0,
                a_max: 1.0,
            },
        ];
        let (from, to) = (
            [0.0, 296.82289379712415, 0.0],
            [0.0, -476.62694331410574, 0.0],
        );
        let m =
            MultiAxisMove::plan(from, to, ks.map(Some), Coordination::StraightLine, 0.0).unwrap();
        let m = m
            .stretched(m.duration() * (1.0 + 1.4771858024332976))
            .unwrap();
        let y = &m.body_motion().axes[1];
        let t1 = m.duration();
        check_limits(y, from[1], to[1], 0.0, t1, ks[1]);
        // Just past the end it stands still exactly.
        assert_eq!(y.velocity(t1 * (1.0 + 1e-12)), 0.0);
    }

    #[test]
    fn trapezoid_and_triangle_match_hand_values() {
        let k = Kinematics {
            v_max: 100.0,
            a_max: 1000.0,
        };
        // 200 long: ramps 0.1 s (5 each), cruise 1.9 s.
        let p = Trapezoid::time_optimal(0.0, 200.0, k, 0.0).unwrap();
        assert!((p.duration() - 2.1).abs() < 1e-12);
        // 4 long: triangle, 2·√(4/1000) s.
        let p = Trapezoid::time_optimal(10.0, 6.0, k, 1.0).unwrap();
        assert!((p.duration() - 2.0 * (0.004f64).sqrt()).abs() < 1e-12);
        assert_eq!(p.cruise_time, 0.0);
        assert!((p.position(1.0 + p.duration()) - 6.0).abs() < 1e-12);
    }

    #[test]
    fn bad_inputs_are_errors() {
        let bad = Kinematics {
            v_max: 0.0,
            a_max: 1.0,
        };
        assert!(matches!(
            Trapezoid::time_optimal(0.0, 1.0, bad, 0.0),
            Err(ProfileError::InvalidLimits { .. })
        ));
        let k = Kinematics {
            v_max: 1.0,
            a_max: 1.0,
        };
        assert!(matches!(
            Trapezoid::time_optimal(f64::NAN, 1.0, k, 0.0),
            Err(ProfileError::NotFinite { .. })
        ));
        let p = Trapezoid::time_optimal(0.0, 1.0, k, 0.0).unwrap();
        assert!(matches!(
            p.stretched(1.0),
            Err(ProfileError::TooShort { .. })
        ));
        assert!(matches!(
            MultiAxisMove::plan(
                [0.0; 3],
                [0.0, 1.0, 0.0],
                [Some(k), None, Some(k)],
                Coordination::StraightLine,
                0.0
            ),
            Err(ProfileError::NoMotor { axis: Axis::Y, .. })
        ));
    }

    #[test]
    fn zero_distance_is_a_hold() {
        let k = Kinematics {
            v_max: 1.0,
            a_max: 1.0,
        };
        let p = Trapezoid::time_optimal(3.0, 3.0, k, 2.0).unwrap();
        assert_eq!(p.duration(), 0.0);
        let s = p.stretched(5.0).unwrap();
        assert_eq!(s.duration(), 5.0);
        assert_eq!(s.axis_motion().position(4.0), 3.0);
    }

    fn kin() -> impl Strategy<Value = Kinematics> {
        (1.0f64..2000.0, 1.0f64..20_000.0).prop_map(|(v_max, a_max)| Kinematics { v_max, a_max })
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 128, failure_persistence: None, ..ProptestConfig::default() })]

        #[test]
        fn time_optimal_is_minimal_and_within_limits(from in -500.0f64..500.0, to in -500.0f64..500.0, k in kin(), t0 in 0.0f64..10.0) {
            let p = Trapezoid::time_optimal(from, to, k, t0).unwrap();
            let brute = brute_minimum((to - from).abs(), k);
            prop_assert!((p.duration() - brute).abs() <= 1e-9 * (1.0 + brute), "{} vs {}", p.duration(), brute);
            prop_assert!((p.duration() - minimum_duration(to - from, k)).abs() <= 1e-12 * (1.0 + brute));
            check_limits(&p.axis_motion(), from, to, t0, t0 + p.duration(), k);
        }

        #[test]
        fn stretch_hits_the_duration_within_limits(from in -500.0f64..500.0, to in -500.0f64..500.0, k in kin(), extra in 0.0f64..3.0) {
            let p = Trapezoid::time_optimal(from, to, k, 1.0).unwrap();
            let t = p.duration() * (1.0 + extra) + extra;
            let s = p.stretched(t).unwrap();
            prop_assert!((s.duration() - t).abs() <= 1e-9 * (1.0 + t));
            check_limits(&s.axis_motion(), from, to, 1.0, 1.0 + t, k);
            let d = s.delayed(2.5);
            prop_assert!((d.axis_motion().position(3.5 + t) - to).abs() < 1e-9 * (1.0 + to.abs()));
            prop_assert!((d.axis_motion().position(3.4) - from).abs() < 1e-12 * (1.0 + from.abs()));
        }

        #[test]
        fn straight_line_moves_stay_on_the_line(from in prop::array::uniform3(-500.0f64..500.0), to in prop::array::uniform3(-500.0f64..500.0), ks in prop::array::uniform3(kin()), extra in 0.0f64..2.0) {
            let limits = ks.map(Some);
            let m = MultiAxisMove::plan(from, to, limits, Coordination::StraightLine, 0.0).unwrap();
            let slowest = (0..3).map(|i| minimum_duration(to[i] - from[i], ks[i])).fold(0.0, f64::max);
            prop_assert!(m.duration() >= slowest * (1.0 - 1e-12));
            // Minimal for the straight line: the normalised profile under the tightest ratios.
            let mut vs = f64::INFINITY;
            let mut as_ = f64::INFINITY;
            for i in 0..3 {
                let d = (to[i] - from[i]).abs();
                if d > 0.0 { vs = vs.min(ks[i].v_max / d); as_ = as_.min(ks[i].a_max / d); }
            }
            let line = brute_minimum(1.0, Kinematics { v_max: vs, a_max: as_ });
            prop_assert!((m.duration() - line).abs() <= 1e-9 * (1.0 + line));
            for mv in [m, m.stretched(m.duration() * (1.0 + extra)).unwrap()] {
                let body = mv.body_motion();
                let t1 = mv.duration();
                for i in 0..3 {
                    check_limits(&body.axes[i], from[i], to[i], 0.0, t1, ks[i]);
                }
                for j in 0..=200 {
                    let t = t1 * j as f64 / 200.0;
                    let p = body.position(t);
                    // Same path parameter on every moving axis.
                    let params: Vec<f64> = (0..3).filter(|&i| (to[i] - from[i]).abs() > 1e-6)
                        .map(|i| (p[i] - from[i]) / (to[i] - from[i])).collect();
                    for w in params.windows(2) {
                        prop_assert!((w[0] - w[1]).abs() < 1e-6, "off the line at {}", t);
                    }
                }
            }
        }

        #[test]
        fn independent_and_end_together(from in prop::array::uniform3(-500.0f64..500.0), to in prop::array::uniform3(-500.0f64..500.0), ks in prop::array::uniform3(kin())) {
            let limits = ks.map(Some);
            let ind = MultiAxisMove::plan(from, to, limits, Coordination::Independent, 0.0).unwrap();
            let end = MultiAxisMove::plan(from, to, limits, Coordination::EndTogether, 0.0).unwrap();
            let line = MultiAxisMove::plan(from, to, limits, Coordination::StraightLine, 0.0).unwrap();
            for i in 0..3 {
                prop_assert!((ind.axes[i].duration() - brute_minimum((to[i] - from[i]).abs(), ks[i])).abs() < 1e-9 * (1.0 + ind.duration()));
                prop_assert!((end.axes[i].duration() - ind.duration()).abs() < 1e-9 * (1.0 + ind.duration()));
                check_limits(&end.axes[i].axis_motion(), from[i], to[i], 0.0, end.duration(), ks[i]);
            }
            prop_assert!(end.duration() <= line.duration() * (1.0 + 1e-12));
        }
    }
}
