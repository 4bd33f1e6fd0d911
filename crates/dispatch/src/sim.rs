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
//! A drift ([`InjectedDrift`]) makes an axis run slowly off its command while a move runs, until
//! the error reaches the following-error limit (a latched [`FaultKind::FollowingError`]) or the
//! move ends; positions, status and log then say where the axis really is. The drift is linear in
//! time, so its onset and its end are steps in velocity of the drift rate.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};

use gantry_spline::controller::InterpolationSegment;
use serde::{Deserialize, Serialize};

use crate::braking::coordinated_stop;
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

/// A slow drift of one axis off its commanded position (issue 16, "drift"), below the controller's
/// following-error limit at first: from `time`, while the device executes a move (its segments and
/// the holds between them), the axis runs off its command at `rate` mm/s. Either the error reaches
/// the limit ([`SimulatedController::set_following_error_limit`], default
/// [`DEFAULT_FOLLOWING_ERROR_LIMIT`]) — the controller then latches
/// [`FaultKind::FollowingError`] and brakes from where the axis really is, as for a stall — or the
/// move ends first (the dispatcher stops the device at the end of every move): the drift stops
/// growing and the axis stays off by what it drifted. Either way the controller's position and its
/// log say where the axis really is; nothing else tells the caller.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InjectedDrift {
    /// Clock time from which the axis drifts.
    pub time: f64,
    /// The axis that drifts.
    pub axis: usize,
    /// Drift speed, signed (mm/s); 0 drifts nothing.
    pub rate: f64,
}

/// The following-error limit of a simulated controller unless set otherwise (mm). A device's
/// limit must not exceed its body's clearance for a drift below it never to bring two bodies'
/// boxes together (docs/reliability.md, "Faults").
pub const DEFAULT_FOLLOWING_ERROR_LIMIT: f64 = 0.5;

/// A drift in progress.
#[derive(Clone, Debug)]
struct Drift {
    axis: usize,
    from: f64,
    rate: f64,
    /// Drift accumulated over the segments retired since `from` (mm).
    acc: f64,
}

impl Drift {
    /// Drift the axis accumulates while it executes a segment over `[start, end]`.
    fn over(&self, start: f64, end: f64) -> f64 {
        self.rate * (end - start.max(self.from)).max(0.0)
    }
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

    /// Velocity at `t` of the executing segment (0 on a hold, before a start or when idle).
    fn velocity_at(&self, t: f64) -> f64 {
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

    /// Schedules a drift (replacing one in progress, whose error so far stays); one from an
    /// instant that has passed starts now. A non-finite time or rate, or an unknown axis,
    /// schedules nothing.
    pub fn inject_drift(&self, drift: InjectedDrift) {
        let mut st = self.lock();
        if !(drift.time.is_finite() && drift.rate.is_finite()) || drift.axis >= st.axes.len() {
            return;
        }
        let now = st.clock.now();
        st.update(now);
        st.start_drift(drift, now);
    }

    /// Sets the following-error limit (mm, finite and positive; anything else is ignored): a drift
    /// that reaches it latches [`FaultKind::FollowingError`].
    pub fn set_following_error_limit(&self, limit: f64) {
        if limit.is_finite() && limit > 0.0 {
            self.lock().following_limit = limit;
        }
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
    fn start_drift(&mut self, drift: InjectedDrift, now: f64) {
        self.fold_drift(now);
        self.drift = Some(Drift {
            axis: drift.axis,
            from: drift.time.max(now),
            rate: drift.rate,
            acc: 0.0,
        });
    }

    /// Drift of axis `i` at `t` beyond its offset: what the executing segment has drifted so far.
    fn drift_part(&self, i: usize, t: f64) -> f64 {
        let Some(d) = self.drift.as_ref().filter(|d| d.axis == i) else {
            return 0.0;
        };
        match self.axes[i].queue.front() {
            Some(Queued {
                timing: Some(timing),
                ..
            }) if timing.start <= t && self.braking.is_none() => d.over(timing.start, t),
            _ => 0.0,
        }
    }

    /// Where every axis really is at `t`.
    fn real_positions(&self, t: f64) -> Vec<f64> {
        let braking = self.braking;
        self.axes
            .iter()
            .enumerate()
            .map(|(i, a)| a.position_at(t, braking) + a.offset + self.drift_part(i, t))
            .collect()
    }

    /// Ends a drift in progress at `t`: what it drifted stays as the axis' offset.
    fn fold_drift(&mut self, t: f64) {
        if let Some(d) = self.drift.take() {
            let part = self.drift_part_of(&d, t);
            self.axes[d.axis].offset += part;
        }
    }

    fn drift_part_of(&self, d: &Drift, t: f64) -> f64 {
        match self.axes[d.axis].queue.front() {
            Some(Queued {
                timing: Some(timing),
                ..
            }) if timing.start <= t => d.over(timing.start, t),
            _ => 0.0,
        }
    }

    /// When the drift's error reaches the following-error limit on the executing segment, if it
    /// does, with the error then.
    fn following_error(&self) -> Option<(f64, usize, FaultKind)> {
        let d = self.drift.as_ref().filter(|d| d.rate != 0.0)?;
        let Some(Queued {
            timing: Some(timing),
            ..
        }) = self.axes[d.axis].queue.front()
        else {
            return None;
        };
        let left = (self.following_limit - d.acc.abs()).max(0.0);
        let t = timing.start.max(d.from) + left / d.rate.abs();
        (t <= timing.end).then(|| {
            (
                t,
                d.axis,
                FaultKind::FollowingError {
                    error: d.acc + d.rate.signum() * left,
                    limit: self.following_limit,
                },
            )
        })
    }

    /// Brings the closed-form state to `now`: retires finished segments, raises due faults (and
    /// brakes for them), retires a finished braking.
    fn update(&mut self, now: f64) {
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
            // A drift's error grows segment by segment: retire the drifting axis' segments that
            // end before any other fault until one crosses the limit (or none is left by now).
            let mut following = None;
            loop {
                let next_end = self.drift.as_ref().and_then(|d| {
                    self.axes[d.axis]
                        .queue
                        .front()
                        .and_then(|q| q.timing.as_ref())
                        .map(|t| t.end)
                });
                match (self.following_error(), next_end) {
                    (Some(f), _) => {
                        following = Some(f);
                        break;
                    }
                    (None, Some(end)) if end <= now && first.as_ref().is_none_or(|x| end < x.0) => {
                        self.retire_braking(end);
                        self.retire_segments(end);
                    }
                    _ => break,
                }
            }
            if let Some((t, axis, kind)) = following {
                if t <= now && first.as_ref().is_none_or(|x| t < x.0) {
                    first = Some((t, Some(axis), kind));
                }
            }
            let horizon = first.as_ref().map_or(now, |(t, _, _)| *t);
            self.retire_braking(horizon);
            self.retire_segments(horizon);
            if let Some((time, axis, kind)) = first {
                if matches!(kind, FaultKind::Injected { .. }) {
                    self.injected = None;
                }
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
        }
        self.retire_braking(now);
    }

    /// Logs and removes the segments that ended by `horizon`.
    fn retire_segments(&mut self, horizon: f64) {
        for (i, axis) in self.axes.iter_mut().enumerate() {
            while let Some(Queued {
                motion,
                timing: Some(timing),
            }) = axis.queue.front()
            {
                if timing.end > horizon {
                    break;
                }
                let drift = self.drift.as_mut().filter(|d| d.axis == i);
                log_executed(
                    &mut self.log,
                    drift.as_deref(),
                    i,
                    motion,
                    [timing.start, timing.end],
                    axis.offset,
                    true,
                );
                if let Some(d) = drift {
                    let part = d.over(timing.start, timing.end);
                    d.acc += part;
                    axis.offset += part;
                }
                axis.rest = motion.end_position();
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
                self.log.push(ExecutedSegment {
                    axis: i,
                    segment: m.segment,
                    start_time: b.start,
                    end_time: b.end,
                    start_position: m.start_position + axis.offset,
                    end_position: m.end_position() + axis.offset,
                    completed: true,
                    braking: true,
                });
            }
        }
        self.braking = None;
    }

    /// Cuts the executing segments at `t` (logging them as not completed), drops every queued
    /// one and brakes from `t` by the coordinated stop. Requires no braking in progress and every
    /// segment that ended by `t` retired.
    fn brake(&mut self, t: f64) {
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
                        false,
                    );
                }
            }
        }
        self.fold_drift(t);
        let braking = self.braking;
        let velocity: Vec<f64> = self.axes.iter().map(|a| a.velocity_at(t)).collect();
        let a_max: Vec<f64> = self
            .kinematics
            .axes
            .iter()
            .map(|a| a.limits.a_max)
            .collect();
        // Velocities come from checked segments and limits from checked kinematics, so this
        // cannot fail; if it did, an instant halt is the only stop left.
        let stop = coordinated_stop(&velocity, &a_max).ok();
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
            position: st.real_positions(now),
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
        let earliest = st.earliest(at);
        for axis in 0..st.axes.len() {
            st.schedule(axis, earliest);
        }
        Ok(())
    }

    fn stop(&mut self) -> Result<f64, ControllerError> {
        let mut st = self.lock();
        let now = st.clock.now();
        st.update(now);
        let from = if st.fault.take().is_some() {
            st.fault_braking_from
        } else if let Some(b) = st.braking {
            // Still braking from an earlier stop: that braking goes on unchanged.
            b.start
        } else {
            // Ends a drift in progress too: the axis stays off by what it drifted.
            st.brake(now);
            now
        };
        for axis in &mut st.axes {
            axis.queue.clear();
        }
        st.running = false;
        Ok(from)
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
/// command, plus `drift` from the drift's instant on (two entries when the drift begins inside).
fn log_executed(
    log: &mut Vec<ExecutedSegment>,
    drift: Option<&Drift>,
    axis: usize,
    motion: &SegmentMotion,
    [start, end]: [f64; 2],
    offset: f64,
    completed: bool,
) {
    let from = drift.map_or(f64::INFINITY, |d| d.from.max(start));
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
            braking: false,
        });
    }
    if let Some(d) = drift.filter(|_| from < end) {
        let s = motion.segment;
        let w = s.step_width;
        let x0 = (from - start) * w;
        let segment = InterpolationSegment {
            b: s.b + 2.0 * s.c * x0 + 3.0 * s.d * x0 * x0 + d.rate / w,
            c: s.c + 3.0 * s.d * x0,
            d: s.d,
            domain_end: (s.domain_end - x0).max(0.0),
            step_width: w,
        };
        log.push(ExecutedSegment {
            axis,
            segment,
            start_time: from,
            end_time: end,
            start_position: motion.position_after(from - start) + offset,
            end_position: motion.position_after(end - start) + offset + d.over(from, end),
            completed,
            braking: false,
        });
    }
}
