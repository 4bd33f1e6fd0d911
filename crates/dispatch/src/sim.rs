//! A simulated motion controller ("a simple simulator", thesis §3.2), for tests, the CLI and demos.
//!
//! It implements [`MotionController`] exactly as the trait describes a device: per-axis queues of
//! limited size, segments run back to back from [`start`](MotionController::start), a fault stops
//! every axis. Motion is evaluated in closed form on the [`Clock`] (Algorithm 1 of §2.4.7 with an
//! infinitely fine step, see the private `evaluator` module), so on a
//! [`VirtualClock`](crate::VirtualClock) it is exact and instant, and on a real-time clock it moves
//! as fast as the clock runs. It keeps a log of what it actually executed, which is what tests
//! check a dispatcher against.
//!
//! Like Algorithm 1 it checks each segment on its own; a speed jump at the joint of two segments
//! is not a fault here (an independent trajectory check covers continuity). A stop is immediate.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};

use gantry_spline::controller::InterpolationSegment;
use serde::{Deserialize, Serialize};

use crate::clock::Clock;
use crate::controller::{
    segment_problem, ControllerError, ControllerFault, ControllerStatus, DeviceKinematics,
    FaultKind, MotionController,
};
use crate::evaluator::SegmentMotion;

/// A fault a simulated controller raises at a given clock time, to test fault handling.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InjectedFault {
    /// Clock time at which the controller faults.
    pub time: f64,
    /// The axis reported as faulted, if any.
    pub axis: Option<usize>,
    /// Free text carried into [`FaultKind::Injected`].
    pub reason: String,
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
    /// The segment as queued (hold segments inserted by the dispatcher included).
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

#[derive(Clone, Debug)]
struct SimAxis {
    /// Position while no segment executes: the end of the last retired one.
    rest: f64,
    queue: VecDeque<Queued>,
}

impl SimAxis {
    fn position_at(&self, t: f64) -> f64 {
        match self.queue.front() {
            Some(Queued {
                motion,
                timing: Some(timing),
            }) if timing.start <= t => motion.position_after(t - timing.start),
            _ => self.rest,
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
    axes: Vec<SimAxis>,
    fault: Option<ControllerFault>,
    injected: Option<InjectedFault>,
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
                queue: VecDeque::new(),
            })
            .collect();
        Ok(Self {
            state: Arc::new(Mutex::new(SimState {
                clock,
                kinematics,
                capacity: config.queue_capacity,
                running: false,
                axes,
                fault: None,
                injected: config.fault,
                log: Vec::new(),
            })),
        })
    }

    fn lock(&self) -> MutexGuard<'_, SimState> {
        self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Every segment executed so far (including ones cut short), ordered by start time, then axis.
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

    /// Position of every axis now.
    pub fn position(&self) -> Vec<f64> {
        let mut st = self.lock();
        let now = st.clock.now();
        st.update(now);
        st.axes.iter().map(|a| a.position_at(now)).collect()
    }

    /// The latched fault, if any.
    pub fn fault(&self) -> Option<ControllerFault> {
        let mut st = self.lock();
        let now = st.clock.now();
        st.update(now);
        st.fault.clone()
    }

    /// Schedules a fault (replacing an earlier scheduled one that has not happened yet).
    pub fn inject_fault(&self, fault: InjectedFault) {
        let mut st = self.lock();
        if !fault.time.is_nan() {
            st.injected = Some(fault);
        }
    }
}

impl SimState {
    /// Brings the closed-form state to `now`: retires finished segments, raises due faults.
    fn update(&mut self, now: f64) {
        if self.fault.is_some() {
            return;
        }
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
        let horizon = first.as_ref().map_or(now, |(t, _, _)| *t);
        for (i, axis) in self.axes.iter_mut().enumerate() {
            while let Some(Queued {
                motion,
                timing: Some(timing),
            }) = axis.queue.front()
            {
                if timing.end > horizon {
                    break;
                }
                let end_position = motion.end_position();
                self.log.push(ExecutedSegment {
                    axis: i,
                    segment: motion.segment,
                    start_time: timing.start,
                    end_time: timing.end,
                    start_position: motion.start_position,
                    end_position,
                    completed: true,
                });
                axis.rest = end_position;
                axis.queue.pop_front();
            }
        }
        if let Some((time, axis, kind)) = first {
            if matches!(kind, FaultKind::Injected { .. }) {
                self.injected = None;
            }
            self.halt(time);
            self.fault = Some(ControllerFault { time, axis, kind });
        }
    }

    /// Stops every axis at `t` (≤ the next segment end), logging what was cut short.
    fn halt(&mut self, t: f64) {
        for (i, axis) in self.axes.iter_mut().enumerate() {
            let position = axis.position_at(t);
            if let Some(Queued {
                motion,
                timing: Some(timing),
            }) = axis.queue.front()
            {
                if timing.start <= t {
                    self.log.push(ExecutedSegment {
                        axis: i,
                        segment: motion.segment,
                        start_time: timing.start,
                        end_time: t,
                        start_position: motion.start_position,
                        end_position: position,
                        completed: false,
                    });
                }
            }
            axis.rest = position;
            axis.queue.clear();
        }
        self.running = false;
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
        ControllerStatus {
            position: st.axes.iter().map(|a| a.position_at(now)).collect(),
            unfinished: st.axes.iter().map(|a| a.queue.len()).collect(),
            fault: st.fault.clone(),
            next_change: next,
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
        let start_position = ax.tail_position();
        ax.queue.push_back(Queued {
            motion: SegmentMotion {
                segment,
                start_position,
            },
            timing: None,
        });
        if st.running {
            st.schedule(axis, now);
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
        for axis in 0..st.axes.len() {
            st.schedule(axis, at);
        }
        Ok(())
    }

    fn stop(&mut self) -> Result<(), ControllerError> {
        let mut st = self.lock();
        let now = st.clock.now();
        st.update(now);
        if st.fault.take().is_none() {
            st.halt(now);
        }
        st.running = false;
        Ok(())
    }

    fn clear_pending(&mut self) -> Result<(), ControllerError> {
        let mut st = self.lock();
        let now = st.clock.now();
        st.update(now);
        st.check_fault()?;
        for axis in &mut st.axes {
            let begun = matches!(
                axis.queue.front(),
                Some(Queued { timing: Some(t), .. }) if t.start <= now
            );
            axis.queue.truncate(usize::from(begun));
        }
        Ok(())
    }
}
