//! The motion-controller seam of thesis §3.1.9: what the dispatcher needs from a device driver.
//!
//! A driver reports its kinematics (per axis: range, maximal speed and acceleration) and its
//! position, accepts per-axis polynomial segments ([`InterpolationSegment`], thesis §2.4.7
//! "Interpolation Formula") into a queue of limited size, starts them at an instant, can drop
//! pending segments or stop, and reports faults. It does no planning (§16.2.5 "Generic
//! Algorithms": no additional logic in device drivers); the dispatcher turns a plan's start times
//! into hold segments and feeds small queues as they drain.
//!
//! A stop is not instantaneous: a device brakes every axis to a standstill within its `a_max`
//! (the simulated controller by the coordinated stop of [`coordinated_stop`](crate::coordinated_stop)),
//! and reports in [`ControllerStatus::braking_until`] when it will be at rest, so the dispatcher
//! and the engine can plan around the braking instead of pretending it does not happen.

use std::fmt;
use std::str::FromStr;

use gantry_spline::controller::InterpolationSegment;
use gantry_units::{Kinematics, LimitProblem};
use serde::{Deserialize, Serialize};

/// One axis of a controller: its name, its range and its speed and acceleration limits, in the
/// engine's internal units (lengths, seconds).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerAxis {
    /// Axis name as the engine and the request language use it (`x`, `y`, `z`, …).
    pub name: String,
    /// Reachable positions `[min, max]`.
    pub range: [f64; 2],
    /// Its speed and acceleration limits (the workspace's one limits type).
    pub limits: Kinematics,
}

impl ControllerAxis {
    /// An axis named `name` with the given range and limits.
    pub fn new(name: impl Into<String>, range: [f64; 2], v_max: f64, a_max: f64) -> Self {
        Self {
            name: name.into(),
            range,
            limits: Kinematics { v_max, a_max },
        }
    }

    /// Why this axis cannot be a real one, if it cannot.
    pub fn problem(&self) -> Option<AxisProblem> {
        let [lo, hi] = self.range;
        if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
            return Some(AxisProblem::Range(self.range));
        }
        self.limits.problem().map(AxisProblem::Limit)
    }
}

/// Why a [`ControllerAxis`] cannot describe a real axis.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, thiserror::Error)]
pub enum AxisProblem {
    /// The range is not finite with min <= max.
    #[error("range [{}, {}] must be finite with min <= max", .0[0], .0[1])]
    Range([f64; 2]),
    /// A speed or acceleration limit is unusable.
    #[error("{0}")]
    Limit(LimitProblem),
}

/// The axes of one device, in the order the controller numbers them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DeviceKinematics {
    /// One entry per axis; the index is the axis number used in plans and controller calls.
    pub axes: Vec<ControllerAxis>,
}

impl DeviceKinematics {
    /// Kinematics from a list of axes.
    pub fn new(axes: Vec<ControllerAxis>) -> Self {
        Self { axes }
    }

    /// Index of the axis called `name`.
    pub fn axis_index(&self, name: &str) -> Option<usize> {
        self.axes.iter().position(|a| a.name == name)
    }

    /// The first axis whose limits are unusable, with the reason.
    pub fn problem(&self) -> Option<(usize, AxisProblem)> {
        self.axes
            .iter()
            .enumerate()
            .find_map(|(i, a)| a.problem().map(|p| (i, p)))
    }
}

/// What went wrong inside a controller while it executed segments.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, thiserror::Error)]
#[non_exhaustive]
pub enum FaultKind {
    /// The commanded speed exceeded the axis' `v_max`.
    #[error("speed {peak} exceeds v_max {limit}")]
    VelocityLimit {
        /// Largest absolute speed of the offending segment.
        peak: f64,
        /// The axis limit.
        limit: f64,
    },
    /// The commanded acceleration exceeded the axis' `a_max` (Algorithm 1: "|accel| is too high").
    #[error("acceleration {peak} exceeds a_max {limit}")]
    AccelerationLimit {
        /// Largest absolute acceleration of the offending segment.
        peak: f64,
        /// The axis limit.
        limit: f64,
    },
    /// The commanded position left the axis range.
    #[error("position {position} leaves the axis range [{}, {}]", range[0], range[1])]
    OutOfRange {
        /// The extreme position the segment would reach.
        position: f64,
        /// The axis range.
        range: [f64; 2],
    },
    /// A fault injected into a simulated controller (a test or demo plays a hardware failure).
    #[error("injected {kind} fault: {reason}")]
    Injected {
        /// Which hardware failure is played.
        kind: InjectedKind,
        /// Why the test or demo injected it.
        reason: String,
    },
    /// The axis ran off its commanded position by more than the controller's following-error
    /// limit (a slow drift the controller tolerated until then, see
    /// [`InjectedDrift`](crate::InjectedDrift)).
    #[error("following error {error} mm reached the limit {limit} mm")]
    FollowingError {
        /// Real minus commanded position when the limit was crossed (mm).
        error: f64,
        /// The controller's following-error limit (mm).
        limit: f64,
        /// The axis' real velocity then (mm/s): with the error it says how the axis really
        /// moves, so whoever models the braking that follows starts it from the real state (a
        /// drift's error alone fits drifts that began at different standstills, each with a
        /// different velocity now).
        #[serde(default)]
        velocity: f64,
    },
    /// The axis' queue ran dry before its route ended: its last queued segment had ended and the
    /// next was not there (whoever feeds the controller fell behind). Moving then, the axis
    /// cannot follow a command it does not have and the device brakes from that instant; at rest
    /// it would start the next segment late, off the timing every other device was planned
    /// against, so the device stops when that segment comes.
    #[error("the axis queue ran dry at {velocity} mm/s: the next segment was not queued in time")]
    QueueUnderrun {
        /// The axis' velocity when its last segment ended (mm/s; 0 at rest).
        velocity: f64,
    },
    /// A fault reported by device hardware.
    #[error("device fault: {message}")]
    Device {
        /// The driver's description.
        message: String,
    },
}

/// Which hardware failure an injected fault plays, so tests and demos can exercise the engine's
/// reaction to each (every kind makes the simulated device brake to a standstill within `a_max`,
/// as a real drive that detects a fault does a controlled stop).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[non_exhaustive]
pub enum InjectedKind {
    /// An axis detected a stall or a following error (it cannot keep up with the command).
    Stall,
    /// Position feedback was lost (encoder signal missing or implausible).
    Encoder,
    /// The drive or its amplifier reported an error (over-current, over-temperature, …).
    #[default]
    Drive,
}

impl InjectedKind {
    /// Every kind, in the order of [`word`](Self::word)s that help texts list.
    pub const ALL: [InjectedKind; 3] = [Self::Stall, Self::Encoder, Self::Drive];

    /// The word the CLI and the fault report use (`fault roma stall`).
    pub fn word(self) -> &'static str {
        match self {
            Self::Stall => "stall",
            Self::Encoder => "encoder",
            Self::Drive => "drive",
        }
    }
}

impl fmt::Display for InjectedKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.word())
    }
}

/// A word that names no [`InjectedKind`], with the words that do, so a CLI user can fix it.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown fault kind `{word}`; expected one of: {}", InjectedKind::ALL.map(InjectedKind::word).join(", "))]
pub struct ParseInjectedKindError {
    /// The word given.
    pub word: String,
}

impl FromStr for InjectedKind {
    type Err = ParseInjectedKindError;

    /// Parses a [`word`](InjectedKind::word), ignoring case and surrounding blanks.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let word = s.trim();
        Self::ALL
            .into_iter()
            .find(|k| k.word().eq_ignore_ascii_case(word))
            .ok_or_else(|| ParseInjectedKindError {
                word: word.to_string(),
            })
    }
}

/// A latched controller fault: the device brakes to a standstill and accepts nothing until
/// [`MotionController::stop`] acknowledges it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, thiserror::Error)]
#[error("{kind} at t = {time} s{}", axis.map(|a| format!(" on axis {a}")).unwrap_or_default())]
pub struct ControllerFault {
    /// Clock time at which the fault happened.
    pub time: f64,
    /// The axis that faulted, when the fault belongs to one axis.
    pub axis: Option<usize>,
    /// What happened.
    pub kind: FaultKind,
}

/// Errors of controller calls (the call was refused; nothing changed on the device).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ControllerError {
    /// The axis number does not exist on this device.
    #[error("axis {axis} does not exist; the device has {axes} axes")]
    UnknownAxis {
        /// The requested axis number.
        axis: usize,
        /// Number of axes of the device.
        axes: usize,
    },
    /// The axis queue holds `capacity` unfinished segments already; wait until one finishes.
    #[error("queue of axis {axis} is full ({capacity} unfinished segments); queue again after one finishes")]
    QueueFull {
        /// The axis.
        axis: usize,
        /// The queue capacity.
        capacity: usize,
    },
    /// A segment no controller could execute (non-finite coefficient, non-positive step width, …).
    #[error("segment for axis {axis} rejected: {reason}")]
    InvalidSegment {
        /// The axis.
        axis: usize,
        /// What is wrong with the segment.
        reason: SegmentProblem,
    },
    /// An invalid argument other than a segment (a non-finite start instant, …).
    #[error("invalid controller argument: {reason}")]
    InvalidArgument {
        /// What is wrong.
        reason: String,
    },
    /// The controller has a latched fault; call [`MotionController::stop`] to acknowledge it.
    #[error("controller is faulted ({fault}); stop it to acknowledge the fault")]
    Faulted {
        /// The latched fault.
        fault: ControllerFault,
    },
    /// The device cannot do this at all.
    #[error("the controller does not support {operation}")]
    Unsupported {
        /// The refused operation.
        operation: &'static str,
    },
    /// A driver-specific failure.
    #[error("device error: {message}")]
    Device {
        /// The driver's description.
        message: String,
    },
}

/// A snapshot of a controller, taken by [`MotionController::status`].
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerStatus {
    /// The clock instant this snapshot was taken at. Positions and velocities are of this instant,
    /// which on a real-time clock is later than any instant the caller read before asking.
    pub time: f64,
    /// Position per axis.
    pub position: Vec<f64>,
    /// Velocity per axis at the same instant (mm/s), as the axis really moves: a drive reports
    /// its actual velocity with its actual position, so an axis found off its command mid-motion
    /// can be modelled from how it really moves (a drift scales both).
    pub velocity: Vec<f64>,
    /// Unfinished segments per axis (the executing one and those waiting behind it).
    pub unfinished: Vec<usize>,
    /// The latched fault, if the controller has stopped (is braking or at rest) because of one.
    pub fault: Option<ControllerFault>,
    /// The next clock instant at which this status changes by itself (a segment ends, a fault
    /// happens, the braking ends), so the dispatcher can sleep until then instead of polling.
    /// `None` when idle.
    pub next_change: Option<f64>,
    /// While the device brakes (after a stop or a fault), the clock instant at which it will be at
    /// rest; `None` when it does not brake. A device that brakes counts as stopped: it accepts
    /// segments, which wait for [`start`](MotionController::start) and begin no earlier than this.
    pub braking_until: Option<f64>,
}

/// A device driver as the dispatcher sees it (thesis §3.1.9).
///
/// Times are seconds on the dispatcher's [`Clock`](crate::Clock). Segments queued on an axis run
/// back to back, each starting where the previous one ended; segments queued while the controller
/// is stopped (or braking) wait for [`start`](Self::start), segments queued while it runs start as
/// soon as their axis is free, but never before the instant given to the last `start` (a device
/// started for an instant still ahead keeps everything queued meanwhile for that instant). A driver for real hardware implements these calls with its own
/// protocol.
///
/// The dispatcher calls a controller while holding its own lock, so an implementation must not
/// call back into the dispatcher.
pub trait MotionController: Send {
    /// Limits of every axis. Read once, when the device is added to a dispatcher.
    fn kinematics(&self) -> DeviceKinematics;

    /// How many unfinished segments one axis can hold at a time; the dispatcher never queues
    /// more and refills the queue as segments finish. Unlimited unless overridden.
    fn queue_capacity(&self) -> usize {
        usize::MAX
    }

    /// Current position, queue fill and fault.
    fn status(&mut self) -> ControllerStatus;

    /// Appends `segment` to the queue of `axis`.
    fn queue(&mut self, axis: usize, segment: InterpolationSegment) -> Result<(), ControllerError>;

    /// Starts executing the queued segments of all axes at clock instant `at`, so that several
    /// devices given the same instant move off together (thesis §3.1.14 Synchronization).
    fn start(&mut self, at: f64) -> Result<(), ControllerError>;

    /// Brakes every axis to a standstill within its `a_max` (no device halts instantly), drops
    /// all queued segments that have not begun, acknowledges a latched fault and returns to the
    /// stopped state (segments queued next wait for [`start`](Self::start) and begin no earlier
    /// than the end of the braking, [`ControllerStatus::braking_until`]).
    ///
    /// Returns the clock instant from which the device brakes, so callers can model the braking
    /// exactly: the present for a moving device or one at rest, the start of the braking for a
    /// device that still brakes from an earlier stop, and the fault's braking instant for a
    /// faulted device (it began to brake when it faulted).
    fn stop(&mut self) -> Result<f64, ControllerError>;

    /// [`stop`](Self::stop), braking over at least `at_least` seconds where the device brakes
    /// from the present (moving or at rest, no fault latched, no braking under way): every axis
    /// decelerates along the same line as in its own coordinated stop, only more gently
    /// ([`coordinated_stop_over`](crate::coordinated_stop_over)), so that several devices that run
    /// one path together can all come to rest on its tangent. Returns the instant from which the
    /// device brakes and the least duration it honoured: `at_least` when it did, 0 when it braked
    /// by its own stop (a fault's braking, one under way, or a driver that cannot; the default).
    fn stop_over(&mut self, at_least: f64) -> Result<(f64, f64), ControllerError> {
        let _ = at_least;
        self.stop().map(|t| (t, 0.0))
    }

    /// Drops the segments that have not begun yet; the executing ones finish (thesis §2.4.7: "an
    /// option to clear already pending polynomials would allow a delayed updating"). Returns, per
    /// axis, how many segments it dropped: the dispatcher calls it to cut a running move short
    /// ([`Dispatcher::truncate`](crate::Dispatcher::truncate)) and queues the segments that stay
    /// again, and on a real clock a segment may finish between the dispatcher's last look and the
    /// clear — the count (with [`ControllerStatus::unfinished`] read right after, which must count
    /// only the executing segments then) tells exactly which ones are still to run. Drivers whose
    /// device cannot do this keep the default, which refuses: such a device can still be cut where
    /// nothing past the cut has been queued.
    fn clear_pending(&mut self) -> Result<Vec<usize>, ControllerError> {
        Err(ControllerError::Unsupported {
            operation: "clear_pending",
        })
    }
}

impl<C: MotionController + ?Sized> MotionController for Box<C> {
    fn kinematics(&self) -> DeviceKinematics {
        (**self).kinematics()
    }
    fn queue_capacity(&self) -> usize {
        (**self).queue_capacity()
    }
    fn status(&mut self) -> ControllerStatus {
        (**self).status()
    }
    fn queue(&mut self, axis: usize, segment: InterpolationSegment) -> Result<(), ControllerError> {
        (**self).queue(axis, segment)
    }
    fn start(&mut self, at: f64) -> Result<(), ControllerError> {
        (**self).start(at)
    }
    fn stop(&mut self) -> Result<f64, ControllerError> {
        (**self).stop()
    }
    fn stop_over(&mut self, at_least: f64) -> Result<(f64, f64), ControllerError> {
        (**self).stop_over(at_least)
    }
    fn clear_pending(&mut self) -> Result<Vec<usize>, ControllerError> {
        (**self).clear_pending()
    }
}

/// Why a segment cannot be executed by any controller, if it cannot (Algorithm 1 requires
/// `x_inc > 0`; NaN or infinite coefficients would move the axis nowhere sensible).
pub fn segment_problem(segment: &InterpolationSegment) -> Option<SegmentProblem> {
    let InterpolationSegment {
        b,
        c,
        d,
        domain_end,
        step_width,
    } = *segment;
    if !(b.is_finite() && c.is_finite() && d.is_finite()) {
        return Some(SegmentProblem::Coefficients { b, c, d });
    }
    if !(domain_end.is_finite() && domain_end >= 0.0) {
        return Some(SegmentProblem::DomainEnd(domain_end));
    }
    if !(step_width.is_finite() && step_width > 0.0) {
        return Some(SegmentProblem::StepWidth(step_width));
    }
    let duration = segment.duration();
    if !duration.is_finite() {
        return Some(SegmentProblem::Duration(duration));
    }
    if !segment.offset_at(domain_end).is_finite() {
        return Some(SegmentProblem::EndOverflows);
    }
    None
}

/// What makes a segment unexecutable ([`segment_problem`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, thiserror::Error)]
#[non_exhaustive]
pub enum SegmentProblem {
    /// A coefficient is NaN or infinite.
    #[error("coefficients b = {b}, c = {c}, d = {d} must be finite")]
    Coefficients {
        /// Linear coefficient.
        b: f64,
        /// Quadratic coefficient.
        c: f64,
        /// Cubic coefficient.
        d: f64,
    },
    /// The domain end is negative or not finite.
    #[error("domain end {0} must be finite and >= 0")]
    DomainEnd(f64),
    /// The step width is not positive or not finite.
    #[error("step width {0} must be finite and > 0")]
    StepWidth(f64),
    /// `domain_end / step_width` overflows.
    #[error("duration domain_end / step_width = {0} s must be finite")]
    Duration(f64),
    /// The position at the domain end overflows.
    #[error("end offset overflows")]
    EndOverflows,
}
