//! A simulated motion controller ("a simple simulator", thesis §3.2), for tests, the CLI and demos.
//!
//! It implements [`MotionController`] exactly as the trait describes a device: per-axis queues of
//! limited size, segments run back to back from [`start`](MotionController::start), a fault brakes
//! every axis to a standstill. Motion is evaluated in closed form on the [`Clock`] (Algorithm 1 of §2.4.7 with an
//! infinitely fine step, see the private `evaluator` module), so on a
//! [`VirtualClock`](crate::VirtualClock) it is exact and instant, and on a real-time clock it moves
//! as fast as the clock runs. It keeps a log of what it actually executed, which is what tests
//! check a dispatcher against.
//!
//! Like Algorithm 1 it checks each segment on its own; a speed jump at the joint of two segments
//! is not a fault here (an independent trajectory check covers continuity).
//!
//! A stop is not immediate: on [`stop`](MotionController::stop), and when the device faults (an
//! injected fault of any [`InjectedKind`], or a segment breaking `v_max`, `a_max` or the range), it
//! cuts the executing segments at that instant and brakes by the coordinated stop of
//! [`coordinated_stop`](crate::coordinated_stop): every axis decelerates at a constant rate along
//! its current direction of travel, the limiting one at exactly its `a_max`, and all come to rest
//! together. The braking segments are logged ([`ExecutedSegment::braking`]); they are the
//! device's own controlled stop and are not checked against the limits (a device that faults at
//! the edge of its range overshoots it by the braking distance, and a segment may then start
//! outside the range as long as it does not go further out). While it brakes the device counts as
//! stopped: it accepts segments, which wait for `start` and begin no earlier than the braking end.
//!
//! A queue that runs dry before the route ends — the last queued segment has ended and the next
//! is not there, because whoever feeds the controller fell behind — is a fault
//! ([`FaultKind::QueueUnderrun`], [`DryQueue::Fault`]): moving, the device brakes from the instant
//! the queue ran dry, from the velocity it had there; at rest it faults when the late segment
//! comes and runs none of it. Tests whose segments end at speed set [`DryQueue::Wait`] (the axis
//! rests and begins what comes next when it comes).
//!
//! A drift ([`InjectedDrift`]) makes an axis fall short of its command by a fraction of the distance
//! it is commanded to travel, from an instant at which it stands still until the device is stopped
//! (at the end of its move, or braking from its real position and velocity), or until the error
//! reaches the following-error limit (a latched [`FaultKind::FollowingError`]); positions, status
//! and log then say where the axis really is. The real motion is the command scaled about where the
//! drift began, so it is continuous in position and velocity and stays within `v_max` and `a_max`:
//! what the log says ran is a possible motion.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};

use gantry_spline::controller::InterpolationSegment;
use serde::{Deserialize, Serialize};

use crate::braking::coordinated_stop_over;
use crate::clock::Clock;
use crate::controller::{
    segment_problem, ControllerError, ControllerFault, ControllerStatus, DeviceKinematics,
    FaultKind, InjectedKind, MotionController,
};
use crate::evaluator::SegmentMotion;

/// A fault a simulated controller raises at a given clock time, to test fault handling.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InjectedFault {
    /// Clock time at which the controller faults.
    pub time: f64,
    /// The axis reported as faulted, if any.
    pub axis: Option<usize>,
    /// Which hardware failure the fault plays (a drive error unless given).
    #[serde(default)]
    pub kind: InjectedKind,
    /// Free text carried into [`FaultKind::Injected`].
    pub reason: String,
}

/// A segment the simulated controller refuses, to test how a refusal in the middle of a move is
/// handled: the first segment queued at or after `time` (on `axis`, or on any axis) is refused
/// with [`ControllerError::Device`]; the device keeps running what it had queued.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InjectedRejection {
    /// Clock time from which the next segment is refused.
    pub time: f64,
    /// The axis whose next segment is refused (any axis when `None`).
    pub axis: Option<usize>,
    /// Free text carried into the refusal.
    pub reason: String,
}

/// A drift of one axis off its commanded position (issue 16, "drift"): the axis falls short of its
/// command by `fraction` of the distance it is commanded to travel. It begins at the first instant
/// at or after `time` at which the axis is commanded to stand still — `time` itself when the axis
/// rests then (idle, or on a hold), else the start of its next queued segment that begins at rest
/// (a move's start, the end of a leg) — at the commanded position `c₀` there; from then the axis
/// really is at `c₀ + (1 − fraction)·(c − c₀)` while commanded to `c`, braking included. So its
/// velocity and acceleration are the command's scaled by `1 − fraction` (continuous, within the
/// limits), and the error `fraction·(c − c₀)` grows only while the axis moves.
///
/// Either the error reaches the following-error limit
/// ([`SimulatedController::set_following_error_limit`], default [`DEFAULT_FOLLOWING_ERROR_LIMIT`]) —
/// the controller then latches [`FaultKind::FollowingError`] — or the device is stopped (the
/// dispatcher stops it at the end of every move, at rest; a fault or an interrupt stops it on the
/// way). The drift ends at the stop and the axis stays off by the error then: a braking runs by the
/// coordinated stop from the axis' real position and velocity (the command's scaled by
/// `1 − fraction`), at the full `a_max`. Either way the
/// controller's position and its log say where the axis really is; nothing else tells the caller.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InjectedDrift {
    /// Clock time from which the axis may begin to drift (at its next standstill).
    pub time: f64,
    /// The axis that drifts.
    pub axis: usize,
    /// How much of the commanded travel the axis falls short by, in `[0, 1)`; 0 drifts nothing.
    pub fraction: f64,
}

/// Slower than this (mm/s) an axis counts as at rest where its queue runs dry: it would brake in
/// under a nanosecond.
const REST_SPEED: f64 = 1e-6;

/// A segment queued more than this after its axis' queue ran dry (s) comes late.
const LATE: f64 = 1e-9;

/// The following-error limit of a simulated controller unless set otherwise (mm). A device's
/// limit must not exceed its body's clearance for a drift below it never to bring two bodies'
/// boxes together (docs/reliability.md, "Faults").
pub const DEFAULT_FOLLOWING_ERROR_LIMIT: f64 = 0.5;

/// A drift waiting for its standstill or in progress.
#[derive(Clone, Debug)]
struct Drift {
    axis: usize,
    from: f64,
    fraction: f64,
    /// Where it began: the instant and the commanded position then (`None` while it waits).
    onset: Option<(f64, f64)>,
    /// The axis was moving at `from`: it begins at the start of a segment that begins at rest.
    waits_for_rest: bool,
}

impl Drift {
    /// The error (real minus commanded) at an instant the axis is commanded to `command`, once
    /// the drift has begun.
    fn error(&self, command: f64) -> f64 {
        self.onset
            .map_or(0.0, |(_, c0)| -self.fraction * (command - c0))
    }

    /// Whether the drift has begun by `t`.
    fn active_at(&self, t: f64) -> bool {
        self.onset.is_some_and(|(t0, _)| t0 <= t)
    }
}

/// A commanded velocity below this (mm/s) counts as standing still for a drift's onset.
const STANDSTILL: f64 = 1e-9;

/// What a simulated device does when an axis' queue runs dry before its route ends — the last
/// queued segment has ended and the next is not there, because whoever feeds the controller fell
/// behind (a starved dispatcher on a real-time clock, or one that polls too seldom).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DryQueue {
    /// As a drive does: it faults with [`FaultKind::QueueUnderrun`]. Moving, it brakes from the
    /// instant its queue ran dry, from the velocity it had there (it cannot follow a command it
    /// does not have); at rest it faults when the late segment comes, and runs none of it (it
    /// would begin late, off the timing every other device was planned against).
    #[default]
    Fault,
    /// Idealized, for tests whose segments end at speed (the controller does not check speed
    /// jumps between segments): an axis that runs dry rests where its last segment ended and
    /// begins the next segment when it is queued. A dry queue while moving is then a jump to
    /// rest, which no drive can make: the log shows it, and a trajectory check finds it.
    Wait,
}

/// Settings of a [`SimulatedController`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimConfig {
    /// Unfinished segments one axis can hold (≥ 1). Real controllers often hold only a few; the
    /// dispatcher refills as they finish.
    pub queue_capacity: usize,
    /// Position of every axis at creation; `None` puts each axis at the minimum of its range.
    pub initial_position: Option<Vec<f64>>,
    /// A fault to raise at a given time.
    pub fault: Option<InjectedFault>,
}

impl Default for SimConfig {
    fn default() -> Self {
        Self {
            queue_capacity: 16,
            initial_position: None,
            fault: None,
        }
    }
}

/// One segment as the simulated controller executed it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ExecutedSegment {
    /// Axis number.
    pub axis: usize,
    /// The segment as queued (hold segments inserted by the dispatcher included), or the braking
    /// segment of a stop or fault.
    pub segment: InterpolationSegment,
    /// Clock time at which the segment began.
    pub start_time: f64,
    /// Clock time at which it ended: its natural end, or the instant of a stop or fault.
    pub end_time: f64,
    /// Axis position at `start_time`.
    pub start_position: f64,
    /// Axis position at `end_time`.
    pub end_position: f64,
    /// `false` when a stop or fault cut the segment short.
    pub completed: bool,
    /// `true` for the braking of a stop or fault (the controller's own segment, not a queued one).
    #[serde(default)]
    pub braking: bool,
}

impl ExecutedSegment {
    /// The executed motion as a polynomial in time: position at `t ∈ [start_time, end_time]` is
    /// `c[0] + c[1]·τ + c[2]·τ² + c[3]·τ³` with `τ = t − start_time` (the form of a trajectory
    /// report's per-axis segments).
    pub fn time_polynomial(&self) -> [f64; 4] {
        let w = self.segment.step_width;
        [
            self.start_position,
            self.segment.b * w,
            self.segment.c * w * w,
            self.segment.d * w * w * w,
        ]
    }
}

#[derive(Clone, Debug)]
struct Timing {
    start: f64,
    end: f64,
    /// Absolute time and kind of the first limit the segment breaks.
    violation: Option<(f64, FaultKind)>,
}

#[derive(Clone, Debug)]
struct Queued {
    motion: SegmentMotion,
    timing: Option<Timing>,
}

/// The braking of the whole device: every axis' braking segment runs over `[start, end]`.
#[derive(Clone, Copy, Debug)]
struct Braking {
    start: f64,
    end: f64,
}

#[derive(Clone, Debug)]
struct SimAxis {
    /// Position while no segment executes: the end of the last retired one (while braking: the
    /// rest position the braking ends at). Positions here are commanded ones: the axis really is
    /// `offset` (plus a drift in progress) beyond them.
    rest: f64,
    /// Real minus commanded position, from drifts that have ended or been retired (mm).
    offset: f64,
    queue: VecDeque<Queued>,
    /// This axis' braking segment while the device brakes (`None` for an axis at rest).
    brake: Option<SegmentMotion>,
    /// When the last segment retired since the last `start` ended (`None`: none yet), so a
    /// segment queued after that instant is known to come late.
    ran_until: Option<f64>,
}

impl SimAxis {
    fn position_at(&self, t: f64, braking: Option<Braking>) -> f64 {
        if let (Some(b), Some(m)) = (braking, &self.brake) {
            if t < b.end {
                return m.position_after(t - b.start);
            }
        }
        match self.queue.front() {
            Some(Queued {
                motion,
                timing: Some(timing),
            }) if timing.start <= t => motion.position_after(t - timing.start),
            _ => self.rest,
        }
    }

    /// Velocity at `t` of the braking or the executing segment (0 on a hold, before a start or
    /// when idle).
    fn velocity_at(&self, t: f64, braking: Option<Braking>) -> f64 {
        if let (Some(b), Some(m)) = (braking, &self.brake) {
            if t < b.end {
                return m.velocity_after(t - b.start);
            }
        }
        match self.queue.front() {
            Some(Queued {
                motion,
                timing: Some(timing),
            }) if timing.start <= t => motion.velocity_after(t - timing.start),
            _ => 0.0,
        }
    }

    fn tail_position(&self) -> f64 {
        self.queue
            .back()
            .map_or(self.rest, |q| q.motion.end_position())
    }
}

#[derive(Debug)]
struct SimState {
    clock: Clock,
    kinematics: DeviceKinematics,
    capacity: usize,
    running: bool,
    /// The instant given to the last `start`: segments queued while running begin no earlier.
    start_at: f64,
    axes: Vec<SimAxis>,
    braking: Option<Braking>,
    fault: Option<ControllerFault>,
    /// The instant from which the device brakes because of the latched fault.
    fault_braking_from: f64,
    injected: Option<InjectedFault>,
    rejection: Option<InjectedRejection>,
    /// A drift waiting for its instant or in progress.
    drift: Option<Drift>,
    following_limit: f64,
    dry_queue: DryQueue,
    log: Vec<ExecutedSegment>,
}

/// A simulated controller; clones share one device, so a test can keep a handle for
/// [`log`](Self::log) while the dispatcher owns another.
#[derive(Clone, Debug)]
pub struct SimulatedController {
    state: Arc<Mutex<SimState>>,
}

impl SimulatedController {
    /// A controller for a device with the given axes, running on `clock`.
    pub fn new(
        kinematics: DeviceKinematics,
        clock: Clock,
        config: SimConfig,
    ) -> Result<Self, ControllerError> {
        if let Some((axis, reason)) = kinematics.problem() {
            return Err(ControllerError::InvalidArgument {
                reason: format!("axis {axis}: {reason}"),
            });
        }
        if config.queue_capacity == 0 {
            return Err(ControllerError::InvalidArgument {
                reason: "queue capacity must be at least 1".into(),
            });
        }
        let positions = match config.initial_position {
            Some(p) => {
                if p.len() != kinematics.axes.len() {
                    return Err(ControllerError::InvalidArgument {
                        reason: format!(
                            "initial position has {} values for {} axes",
                            p.len(),
                            kinematics.axes.len()
                        ),
                    });
                }
                for (i, (&v, axis)) in p.iter().zip(&kinematics.axes).enumerate() {
                    if !(v.is_finite() && v >= axis.range[0] && v <= axis.range[1]) {
                        return Err(ControllerError::InvalidArgument {
                            reason: format!(
                                "initial position {v} of axis {i} is outside [{}, {}]",
                                axis.range[0], axis.range[1]
                            ),
                        });
                    }
                }
                p
            }
            None => kinematics.axes.iter().map(|a| a.range[0]).collect(),
        };
        if let Some(f) = &config.fault {
            if f.time.is_nan() {
                return Err(ControllerError::InvalidArgument {
                    reason: "injected fault time is NaN".into(),
                });
            }
        }
        let axes = positions
            .into_iter()
            .map(|rest| SimAxis {
                rest,
                offset: 0.0,
                queue: VecDeque::new(),
                brake: None,
                ran_until: None,
            })
            .collect();
        Ok(Self {
            state: Arc::new(Mutex::new(SimState {
                clock,
                kinematics,
                capacity: config.queue_capacity,
                running: false,
                start_at: f64::NEG_INFINITY,
                axes,
                braking: None,
                fault: None,
                fault_braking_from: 0.0,
                injected: config.fault,
                rejection: None,
                drift: None,
                following_limit: DEFAULT_FOLLOWING_ERROR_LIMIT,
                dry_queue: DryQueue::default(),
                log: Vec::new(),
            })),
        })
    }

    fn lock(&self) -> MutexGuard<'_, SimState> {
        self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Every segment executed so far (including ones cut short and braking segments), ordered by
    /// start time, then axis. A braking in progress appears once it has ended.
    pub fn log(&self) -> Vec<ExecutedSegment> {
        let mut st = self.lock();
        let now = st.clock.now();
        st.update(now);
        let mut log = st.log.clone();
        log.sort_by(|a, b| {
            a.start_time
                .total_cmp(&b.start_time)
                .then(a.axis.cmp(&b.axis))
        });
        log
    }

    /// Position of every axis now (where it really is, drift included).
    pub fn position(&self) -> Vec<f64> {
        let mut st = self.lock();
        let now = st.clock.now();
        st.update(now);
        st.real_positions(now)
    }

    /// The latched fault, if any.
    pub fn fault(&self) -> Option<ControllerFault> {
        let mut st = self.lock();
        let now = st.clock.now();
        st.update(now);
        st.fault.clone()
    }

    /// Schedules a fault (replacing an earlier scheduled one that has not happened yet). A fault
    /// scheduled for an instant that has passed happens now: the simulator does not rewrite
    /// motion it has already reported.
    pub fn inject_fault(&self, mut fault: InjectedFault) {
        let mut st = self.lock();
        if fault.time.is_nan() {
            return;
        }
        let now = st.clock.now();
        st.update(now);
        fault.time = fault.time.max(now);
        st.injected = Some(fault);
    }

    /// Schedules a drift (replacing one that has not begun; one in progress goes on unchanged);
    /// one from an instant that has passed waits from now. A non-finite time, a fraction outside
    /// `[0, 1)`, or an unknown axis schedules nothing.
    pub fn inject_drift(&self, drift: InjectedDrift) {
        let mut st = self.lock();
        let valid = drift.time.is_finite() && (0.0..1.0).contains(&drift.fraction);
        if !valid || drift.axis >= st.axes.len() {
            return;
        }
        let now = st.clock.now();
        st.update(now);
        if st.drift.as_ref().is_some_and(|d| d.onset.is_some()) {
            return;
        }
        st.drift = Some(Drift {
            axis: drift.axis,
            from: drift.time.max(now),
            fraction: drift.fraction,
            onset: None,
            waits_for_rest: false,
        });
    }

    /// Sets the following-error limit (mm, finite and positive; anything else is ignored): a drift
    /// that reaches it latches [`FaultKind::FollowingError`].
    pub fn set_following_error_limit(&self, limit: f64) {
        if limit.is_finite() && limit > 0.0 {
            self.lock().following_limit = limit;
        }
    }

    /// Sets what the device does when an axis' queue runs dry before its route ends.
    pub fn set_dry_queue(&self, dry_queue: DryQueue) {
        self.lock().dry_queue = dry_queue;
    }

    /// Schedules a refusal of the next segment queued at or after `rejection.time` (replacing an
    /// earlier scheduled one that has not happened yet); a NaN time schedules nothing.
    pub fn inject_rejection(&self, rejection: InjectedRejection) {
        if rejection.time.is_nan() {
            return;
        }
        self.lock().rejection = Some(rejection);
    }
}

impl SimState {
    /// Fixes where a waiting drift begins once its instant has come (called before anything
    /// that ran after that instant is retired, so the queue still shows the axis then).
    fn fix_onset(&mut self, now: f64) {
        let Some(d) = self
            .drift
            .as_ref()
            .filter(|d| d.onset.is_none() && d.from <= now)
        else {
            return;
        };
        let (i, from) = (d.axis, d.from);
        let axis = &self.axes[i];
        let moving_then = d.waits_for_rest
            || match (self.braking, axis.queue.front()) {
                (Some(b), _) if b.start <= from && from < b.end && axis.brake.is_some() => true,
                (
                    _,
                    Some(Queued {
                        motion,
                        timing: Some(t),
                    }),
                ) if t.start <= from && from < t.end => {
                    motion.velocity_after(from - t.start).abs() > STANDSTILL
                }
                _ => false,
            };
        let onset = if moving_then {
            // The next queued segment that begins at rest.
            axis.queue.iter().find_map(|q| {
                let t = q.timing.as_ref()?;
                (t.start >= from && q.motion.velocity_after(0.0).abs() <= STANDSTILL)
                    .then_some((t.start, q.motion.start_position))
            })
        } else {
            Some((from, axis.position_at(from, self.braking)))
        };
        if let Some(d) = self.drift.as_mut() {
            d.onset = onset;
            d.waits_for_rest = moving_then;
        }
    }

    /// The drift's error on axis `i` at `t`, commanded to `command` then.
    fn drift_error(&self, i: usize, t: f64, command: f64) -> f64 {
        self.drift
            .as_ref()
            .filter(|d| d.axis == i && d.active_at(t))
            .map_or(0.0, |d| d.error(command))
    }

    /// Where every axis really is at `t`.
    fn real_positions(&self, t: f64) -> Vec<f64> {
        let braking = self.braking;
        self.axes
            .iter()
            .enumerate()
            .map(|(i, a)| {
                let c = a.position_at(t, braking);
                c + a.offset + self.drift_error(i, t, c)
            })
            .collect()
    }

    /// How fast every axis really moves at `t`: a drift in progress scales its axis' command
    /// about where it began, so its velocity too.
    fn real_velocities(&self, t: f64) -> Vec<f64> {
        let braking = self.braking;
        self.axes
            .iter()
            .enumerate()
            .map(|(i, a)| {
                let k = self
                    .drift
                    .as_ref()
                    .filter(|d| d.axis == i && d.active_at(t))
                    .map_or(1.0, |d| 1.0 - d.fraction);
                k * a.velocity_at(t, braking)
            })
            .collect()
    }

    /// Ends a drift at a stop at `t`: the error then stays as the axis' offset (a drift still
    /// waiting for a standstill waits on).
    fn fold_drift(&mut self, t: f64) {
        let braking = self.braking;
        if let Some(d) = self.drift.take() {
            if d.active_at(t) {
                let a = &mut self.axes[d.axis];
                a.offset += d.error(a.position_at(t, braking));
            } else if d.onset.is_none() {
                // Still waiting for a standstill: it waits on.
                self.drift = Some(d);
            }
        }
    }

    /// When the drift's error first reaches the following-error limit on the queued segments, if
    /// it does, with the error then.
    fn following_error(&self) -> Option<(f64, usize, FaultKind)> {
        let d = self.drift.as_ref().filter(|d| d.fraction > 0.0)?;
        let (t0, c0) = d.onset?;
        let reach = self.following_limit / d.fraction;
        for q in &self.axes[d.axis].queue {
            let Some(timing) = &q.timing else { break };
            if timing.end < t0 {
                continue;
            }
            let from = timing.start.max(t0);
            if let Some(t) = first_reach(&q.motion, timing.start, [from, timing.end], c0, reach) {
                let error = d.error(q.motion.position_after(t - timing.start));
                // The drift scales the command about where it began, so its velocity too.
                let velocity = (1.0 - d.fraction) * q.motion.velocity_after(t - timing.start);
                return Some((
                    t,
                    d.axis,
                    FaultKind::FollowingError {
                        error,
                        limit: self.following_limit,
                        velocity,
                    },
                ));
            }
        }
        None
    }

    /// Brings the closed-form state to `now`: retires finished segments, raises due faults (and
    /// brakes for them), retires a finished braking.
    fn update(&mut self, now: f64) {
        self.fix_onset(now);
        if self.fault.is_none() {
            let mut first: Option<(f64, Option<usize>, FaultKind)> = None;
            let mut offer = |t: f64, axis: Option<usize>, kind: &FaultKind| {
                if t <= now && first.as_ref().is_none_or(|(ft, _, _)| t < *ft) {
                    first = Some((t, axis, kind.clone()));
                }
            };
            if let Some(f) = &self.injected {
                offer(
                    f.time,
                    f.axis,
                    &FaultKind::Injected {
                        kind: f.kind,
                        reason: f.reason.clone(),
                    },
                );
            }
            for (i, axis) in self.axes.iter().enumerate() {
                for q in &axis.queue {
                    if let Some((t, kind)) = q.timing.as_ref().and_then(|t| t.violation.as_ref()) {
                        offer(*t, Some(i), kind);
                    }
                }
            }
            if let Some((t, axis, kind)) = self.following_error() {
                if t <= now && first.as_ref().is_none_or(|x| t < x.0) {
                    first = Some((t, Some(axis), kind));
                }
            }
            if let Some((t, axis, velocity)) = self.running_dry(now) {
                if first.as_ref().is_none_or(|x| t < x.0) {
                    first = Some((t, Some(axis), FaultKind::QueueUnderrun { velocity }));
                }
            }
            let horizon = first.as_ref().map_or(now, |(t, _, _)| *t);
            self.retire_braking(horizon);
            // A queue that ran dry while moving brakes from the end of its last segment: that
            // segment stays, so the braking starts from its end velocity.
            let dry = matches!(first, Some((_, _, FaultKind::QueueUnderrun { .. })));
            self.retire_segments(horizon, !dry);
            if let Some((time, axis, kind)) = first {
                if matches!(kind, FaultKind::Injected { .. }) {
                    self.injected = None;
                }
                self.raise(time, axis, kind);
            }
        }
        self.retire_braking(now);
    }

    /// Latches a fault at `time` (no later than the closed-form state) and brakes for it.
    fn raise(&mut self, time: f64, axis: Option<usize>, kind: FaultKind) {
        // A fault during a braking keeps that braking (it is stopping already).
        self.fault_braking_from = match self.braking {
            Some(b) if b.start <= time => b.start,
            _ => {
                self.brake(time);
                time
            }
        };
        self.running = false;
        for axis in &mut self.axes {
            axis.queue.clear();
        }
        self.fault = Some(ControllerFault { time, axis, kind });
    }

    /// When an axis of a running device first ran dry while moving, before `now` (its last queued
    /// segment ended at a speed above [`REST_SPEED`] and nothing followed): the instant, the axis
    /// and its velocity then.
    fn running_dry(&self, now: f64) -> Option<(f64, usize, f64)> {
        if !self.running || self.dry_queue == DryQueue::Wait {
            return None;
        }
        let mut first: Option<(f64, usize, f64)> = None;
        for (i, axis) in self.axes.iter().enumerate() {
            let Some(Queued {
                motion,
                timing: Some(timing),
            }) = axis.queue.back()
            else {
                continue;
            };
            let velocity = motion.velocity_after(timing.end - timing.start);
            let dry = timing.end + LATE < now && velocity.abs() > REST_SPEED;
            if dry && first.is_none_or(|f| timing.end < f.0) {
                first = Some((timing.end, i, velocity));
            }
        }
        first
    }

    /// Logs and removes the segments that ended by `horizon` (`inclusive`), or before it.
    fn retire_segments(&mut self, horizon: f64, inclusive: bool) {
        for (i, axis) in self.axes.iter_mut().enumerate() {
            while let Some(Queued {
                motion,
                timing: Some(timing),
            }) = axis.queue.front()
            {
                if timing.end > horizon || (!inclusive && timing.end >= horizon) {
                    break;
                }
                let drift = self.drift.as_ref().filter(|d| d.axis == i);
                log_executed(
                    &mut self.log,
                    drift,
                    i,
                    motion,
                    [timing.start, timing.end],
                    axis.offset,
                    [true, false],
                );
                axis.rest = motion.end_position();
                axis.ran_until = Some(timing.end);
                axis.queue.pop_front();
            }
        }
    }

    /// Logs and ends the braking if it has ended by `horizon`.
    fn retire_braking(&mut self, horizon: f64) {
        let Some(b) = self.braking else {
            return;
        };
        if b.end > horizon {
            return;
        }
        for (i, axis) in self.axes.iter_mut().enumerate() {
            if let Some(m) = axis.brake.take() {
                let drift = self.drift.as_ref().filter(|d| d.axis == i);
                log_executed(
                    &mut self.log,
                    drift,
                    i,
                    &m,
                    [b.start, b.end],
                    axis.offset,
                    [true, true],
                );
            }
        }
        self.braking = None;
    }

    /// Cuts the executing segments at `t` (logging them as not completed), drops every queued
    /// one and brakes from `t` by the coordinated stop. Requires no braking in progress and every
    /// segment that ended by `t` retired.
    fn brake(&mut self, t: f64) {
        self.brake_over(t, 0.0);
    }

    /// [`brake`](Self::brake) over at least `at_least` seconds ([`coordinated_stop_over`]).
    fn brake_over(&mut self, t: f64, at_least: f64) {
        // The executing segments are logged as they ran (drift included), then the drift ends.
        for i in 0..self.axes.len() {
            if let Some(Queued {
                motion,
                timing: Some(timing),
            }) = self.axes[i].queue.front()
            {
                if timing.start <= t {
                    let drift = self.drift.as_ref().filter(|d| d.axis == i);
                    let offset = self.axes[i].offset;
                    log_executed(
                        &mut self.log,
                        drift,
                        i,
                        motion,
                        [timing.start, t],
                        offset,
                        [timing.end <= t, false],
                    );
                }
            }
        }
        let braking = self.braking;
        // The drive brakes from where and how fast the axis really moves: a drift in progress ends
        // at the cut (its error stays as the offset) and scales the drifting axis' velocity.
        let velocity = self.real_velocities(t);
        self.fold_drift(t);
        let a_max: Vec<f64> = self
            .kinematics
            .axes
            .iter()
            .map(|a| a.limits.a_max)
            .collect();
        // Velocities come from checked segments and limits from checked kinematics, so this
        // cannot fail; if it did, an instant halt is the only stop left.
        let stop = coordinated_stop_over(&velocity, &a_max, at_least).ok();
        for (i, axis) in self.axes.iter_mut().enumerate() {
            let position = axis.position_at(t, braking);
            axis.queue.clear();
            axis.brake = stop
                .as_ref()
                .and_then(|s| s.segments.get(i).copied().flatten())
                .map(|segment| SegmentMotion {
                    segment,
                    start_position: position,
                });
            axis.rest = axis.brake.map_or(position, |m| m.end_position());
        }
        self.braking = match stop {
            Some(s) if s.duration > 0.0 => Some(Braking {
                start: t,
                end: t + s.duration,
            }),
            _ => None,
        };
        self.running = false;
    }

    /// The earliest instant queued segments may begin when started at `at`: not during a braking.
    fn earliest(&self, at: f64) -> f64 {
        self.braking.map_or(at, |b| at.max(b.end))
    }

    /// Gives times to the segments of `axis` that have none, the first no earlier than `earliest`.
    fn schedule(&mut self, axis: usize, earliest: f64) {
        let kin = &self.kinematics.axes[axis];
        let ax = &mut self.axes[axis];
        let mut previous_end: Option<f64> = None;
        for q in ax.queue.iter_mut() {
            if let Some(t) = &q.timing {
                previous_end = Some(t.end);
                continue;
            }
            let start = previous_end.map_or(earliest, |e| e.max(earliest));
            let end = start + q.motion.segment.duration();
            let violation = q
                .motion
                .first_violation(kin)
                .map(|(dt, kind)| (start + dt, kind));
            q.timing = Some(Timing {
                start,
                end,
                violation,
            });
            previous_end = Some(end);
        }
    }

    fn check_fault(&self) -> Result<(), ControllerError> {
        match &self.fault {
            Some(fault) => Err(ControllerError::Faulted {
                fault: fault.clone(),
            }),
            None => Ok(()),
        }
    }
}

impl MotionController for SimulatedController {
    fn kinematics(&self) -> DeviceKinematics {
        self.lock().kinematics.clone()
    }

    fn queue_capacity(&self) -> usize {
        self.lock().capacity
    }

    fn status(&mut self) -> ControllerStatus {
        let mut st = self.lock();
        let now = st.clock.now();
        st.update(now);
        let mut next: Option<f64> = None;
        let mut offer = |t: f64| {
            if t > now && next.is_none_or(|n| t < n) {
                next = Some(t);
            }
        };
        if let Some(b) = st.braking {
            offer(b.end);
        }
        if st.fault.is_none() {
            if let Some(f) = &st.injected {
                offer(f.time);
            }
            // Later segments start when the front one ends, so the front decides.
            for axis in &st.axes {
                if let Some(Queued {
                    timing: Some(t), ..
                }) = axis.queue.front()
                {
                    offer(t.end);
                    if let Some((vt, _)) = &t.violation {
                        offer(*vt);
                    }
                }
            }
        }
        if let Some((t, _, _)) = st.following_error() {
            offer(t);
        }
        let braking = st.braking;
        ControllerStatus {
            time: now,
            position: st.real_positions(now),
            velocity: st.real_velocities(now),
            unfinished: st.axes.iter().map(|a| a.queue.len()).collect(),
            fault: st.fault.clone(),
            next_change: next,
            braking_until: braking.map(|b| b.end),
        }
    }

    fn queue(&mut self, axis: usize, segment: InterpolationSegment) -> Result<(), ControllerError> {
        let mut st = self.lock();
        let now = st.clock.now();
        st.update(now);
        st.check_fault()?;
        let axes = st.axes.len();
        let capacity = st.capacity;
        let ax = st
            .axes
            .get_mut(axis)
            .ok_or(ControllerError::UnknownAxis { axis, axes })?;
        if let Some(reason) = segment_problem(&segment) {
            return Err(ControllerError::InvalidSegment { axis, reason });
        }
        if ax.queue.len() >= capacity {
            return Err(ControllerError::QueueFull { axis, capacity });
        }
        let refuse = st
            .rejection
            .as_ref()
            .is_some_and(|r| r.time <= now && r.axis.is_none_or(|a| a == axis));
        if refuse {
            let reason = st.rejection.take().map(|r| r.reason).unwrap_or_default();
            return Err(ControllerError::Device {
                message: format!("axis {axis} refused the segment: {reason}"),
            });
        }
        // Running, with this axis' queue dry since its last segment ended at rest: the segment
        // would begin late (a queue that ran dry while moving has faulted in `update` already).
        let dry_since = st.axes[axis]
            .ran_until
            .filter(|_| st.axes[axis].queue.is_empty());
        let faults = st.dry_queue == DryQueue::Fault;
        if faults && st.running && dry_since.is_some_and(|end| end + LATE < now) {
            st.raise(now, Some(axis), FaultKind::QueueUnderrun { velocity: 0.0 });
            return st.check_fault();
        }
        let ax = &mut st.axes[axis];
        let start_position = ax.tail_position();
        ax.queue.push_back(Queued {
            motion: SegmentMotion {
                segment,
                start_position,
            },
            timing: None,
        });
        if st.running {
            // Started for an instant still ahead: what is queued now waits for it too.
            let earliest = st.earliest(now.max(st.start_at));
            st.schedule(axis, earliest);
        }
        Ok(())
    }

    fn start(&mut self, at: f64) -> Result<(), ControllerError> {
        let mut st = self.lock();
        let now = st.clock.now();
        st.update(now);
        st.check_fault()?;
        if !at.is_finite() {
            return Err(ControllerError::InvalidArgument {
                reason: format!("start instant {at} must be finite"),
            });
        }
        st.running = true;
        st.start_at = at;
        for axis in &mut st.axes {
            axis.ran_until = None;
        }
        let earliest = st.earliest(at);
        for axis in 0..st.axes.len() {
            st.schedule(axis, earliest);
        }
        Ok(())
    }

    fn stop(&mut self) -> Result<f64, ControllerError> {
        self.stop_over(0.0).map(|(from, _)| from)
    }

    fn stop_over(&mut self, at_least: f64) -> Result<(f64, f64), ControllerError> {
        let mut st = self.lock();
        let now = st.clock.now();
        st.update(now);
        let (from, honoured) = if st.fault.take().is_some() {
            (st.fault_braking_from, 0.0)
        } else if let Some(b) = st.braking {
            // Still braking from an earlier stop: that braking goes on unchanged.
            (b.start, 0.0)
        } else {
            // Ends a drift in progress too once at rest: the axis stays off by the error then.
            let at_least = if at_least.is_finite() && at_least > 0.0 {
                at_least
            } else {
                0.0
            };
            st.brake_over(now, at_least);
            (now, at_least)
        };
        for axis in &mut st.axes {
            axis.queue.clear();
        }
        st.running = false;
        Ok((from, honoured))
    }

    fn clear_pending(&mut self) -> Result<Vec<usize>, ControllerError> {
        let mut st = self.lock();
        let now = st.clock.now();
        st.update(now);
        st.check_fault()?;
        let mut dropped = Vec::with_capacity(st.axes.len());
        for axis in &mut st.axes {
            let begun = matches!(
                axis.queue.front(),
                Some(Queued { timing: Some(t), .. }) if t.start <= now
            );
            let keep = usize::from(begun);
            dropped.push(axis.queue.len().saturating_sub(keep));
            axis.queue.truncate(keep);
        }
        Ok(dropped)
    }
}

/// Logs the piece `[start, end]` of `motion` as axis `axis` really ran it: `offset` beyond its
/// command and, from the drift's onset on, scaled about where the drift began (two entries when the
/// drift begins inside). `[completed, braking]` as [`ExecutedSegment`] has them.
fn log_executed(
    log: &mut Vec<ExecutedSegment>,
    drift: Option<&Drift>,
    axis: usize,
    motion: &SegmentMotion,
    [start, end]: [f64; 2],
    offset: f64,
    [completed, braking]: [bool; 2],
) {
    let onset = drift.and_then(|d| d.onset).map(|(t0, _)| t0);
    let from = onset.map_or(f64::INFINITY, |t0| t0.max(start));
    let plain_end = from.min(end);
    if plain_end > start || from >= end {
        log.push(ExecutedSegment {
            axis,
            segment: motion.segment,
            start_time: start,
            end_time: plain_end.max(start),
            start_position: motion.start_position + offset,
            end_position: motion.position_after(plain_end.max(start) - start) + offset,
            completed: completed && from >= end,
            braking,
        });
    }
    if let Some(d) = drift.filter(|_| from < end) {
        let s = motion.segment;
        let w = s.step_width;
        let x0 = (from - start) * w;
        let k = 1.0 - d.fraction;
        let segment = InterpolationSegment {
            b: k * (s.b + 2.0 * s.c * x0 + 3.0 * s.d * x0 * x0),
            c: k * (s.c + 3.0 * s.d * x0),
            d: k * s.d,
            domain_end: (s.domain_end - x0).max(0.0),
            step_width: w,
        };
        let real = |t: f64| {
            let c = motion.position_after(t - start);
            c + offset + d.error(c)
        };
        log.push(ExecutedSegment {
            axis,
            segment,
            start_time: from,
            end_time: end,
            start_position: real(from),
            end_position: real(end),
            completed,
            braking,
        });
    }
}

/// The first instant in `[from, to]` at which `motion` (begun at `start`) is `reach` or more away
/// from `c0`, if it is: the cubic is monotone between its turning points, so each such piece holds
/// at most one crossing of each bound, found by bisection.
fn first_reach(
    motion: &SegmentMotion,
    start: f64,
    [from, to]: [f64; 2],
    c0: f64,
    reach: f64,
) -> Option<f64> {
    let u = |t: f64| (motion.position_after(t - start) - c0).abs();
    if to < from {
        return None;
    }
    if u(from) >= reach {
        return Some(from);
    }
    let s = motion.segment;
    let w = s.step_width;
    let poly = [0.0, s.b * w, s.c * w * w, s.d * w * w * w];
    let mut cuts: Vec<f64> = gantry_units::poly::derivative_roots(&poly)
        .into_iter()
        .flatten()
        .map(|tau| start + tau)
        .filter(|&t| t > from && t < to)
        .collect();
    cuts.push(to);
    let mut a = from;
    for b in cuts {
        if u(b) >= reach {
            // |u| is below `reach` at `a` and at least `reach` at `b`, monotone in between.
            let (mut lo, mut hi) = (a, b);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if mid <= lo || mid >= hi {
                    break;
                }
                if u(mid) >= reach {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            return Some(hi);
        }
        a = b;
    }
    None
}
