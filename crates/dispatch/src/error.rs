//! Error types of the dispatcher: refused calls ([`DispatchError`]), how a move ended when it did
//! not succeed ([`MoveError`]), and refused move updates ([`UpdateError`]).
//!
//! They are separate because they reach the caller at different moments: a `DispatchError` at once
//! from `submit` (nothing was sent to a device), a `MoveError` when the move resolves, an
//! `UpdateError` from `pause`/`resume`/`abort`/`extend`/`truncate` (the move carries on as
//! before).

use crate::controller::{AxisProblem, ControllerError, ControllerFault, SegmentProblem};

/// A dispatcher call was refused; nothing was sent to any device.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum DispatchError {
    /// No device of that name was added.
    #[error("unknown device `{device}`; add it with Dispatcher::add_device first")]
    UnknownDevice {
        /// The name asked for.
        device: String,
    },
    /// A device of that name exists already.
    #[error("device `{device}` was added already; device names must be unique")]
    DuplicateDevice {
        /// The name.
        device: String,
    },
    /// The controller reported kinematics no axis can have.
    #[error("device `{device}` axis {axis}: {reason}")]
    InvalidKinematics {
        /// The device.
        device: String,
        /// The axis number.
        axis: usize,
        /// What is wrong.
        reason: AxisProblem,
    },
    /// A plan without any segment (nothing to dispatch).
    #[error("plan for `{device}` has no segments; a move needs at least one")]
    EmptyPlan {
        /// The device.
        device: String,
    },
    /// A group without members.
    #[error("a group needs at least one move")]
    EmptyGroup,
    /// One device appears twice in a group.
    #[error("device `{device}` appears twice in one group; merge its segments into one plan")]
    DeviceTwiceInGroup {
        /// The device.
        device: String,
    },
    /// The plan names an axis the device does not have.
    #[error("device `{device}` has {axes} axes; the plan uses axis {axis}")]
    UnknownAxis {
        /// The device.
        device: String,
        /// The axis number used by the plan.
        axis: usize,
        /// Number of axes of the device.
        axes: usize,
    },
    /// The plan lists one axis twice.
    #[error("plan for `{device}` lists axis {axis} twice; put all its segments in one list")]
    DuplicateAxis {
        /// The device.
        device: String,
        /// The axis.
        axis: usize,
    },
    /// A segment no controller could execute.
    #[error("plan for `{device}` axis {axis} segment {index}: {reason}")]
    InvalidSegment {
        /// The device.
        device: String,
        /// The axis.
        axis: usize,
        /// Index of the segment in the axis list.
        index: usize,
        /// What is wrong.
        reason: SegmentProblem,
    },
    /// A segment start time that is negative or not finite.
    #[error(
        "plan for `{device}` axis {axis} segment {index}: start {start} must be finite and >= 0"
    )]
    InvalidStart {
        /// The device.
        device: String,
        /// The axis.
        axis: usize,
        /// Index of the segment.
        index: usize,
        /// The rejected start time.
        start: f64,
    },
    /// A segment starts before the previous one on the same axis has ended.
    #[error("plan for `{device}` axis {axis} segment {index} starts {overlap} s before the previous one ends; sort segments by start and remove overlaps")]
    OverlappingSegments {
        /// The device.
        device: String,
        /// The axis.
        axis: usize,
        /// Index of the late segment.
        index: usize,
        /// How much they overlap, in seconds.
        overlap: f64,
    },
    /// A group start instant that is not finite.
    #[error("group start instant {at} must be finite")]
    InvalidStartInstant {
        /// The rejected instant.
        at: f64,
    },
    /// The dispatcher's worker thread could not be started.
    #[error("cannot start the dispatcher thread: {message}")]
    WorkerSpawn {
        /// The operating system's message.
        message: String,
    },
}

/// Why a move ended without reaching its target. Every [`MoveResult`](crate::MoveResult)
/// resolves exactly once, with a report or one of these.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MoveError {
    /// [`MoveResult::abort`](crate::MoveResult::abort) stopped the device; it brakes to rest.
    #[error("move of `{device}` aborted at t = {time} s")]
    Aborted {
        /// The device.
        device: String,
        /// Clock time from which the device brakes (what the controller's stop returned; for a
        /// move that had not started, the instant of the abort).
        time: f64,
        /// Where the device was when the dispatcher stopped it (it then brakes to rest, see
        /// [`coordinated_stop`](crate::coordinated_stop)).
        position: Vec<f64>,
    },
    /// The controller faulted; it brakes to rest from the fault instant.
    #[error("controller of `{device}` faulted at t = {time} s")]
    ControllerFault {
        /// The device.
        device: String,
        /// Clock time of the fault.
        time: f64,
        /// Where the device was when the dispatcher saw the fault (on a virtual clock: at the
        /// fault instant, where its braking begins).
        position: Vec<f64>,
        /// The controller's report.
        #[source]
        fault: ControllerFault,
    },
    /// The controller refused a segment or the start.
    #[error("controller of `{device}` refused the move")]
    ControllerRejected {
        /// The device.
        device: String,
        /// The controller's answer.
        #[source]
        source: ControllerError,
    },
    /// [`MoveResult::resume`](crate::MoveResult::resume) could not plan a route on.
    #[error("move of `{device}` could not be resumed: replanning failed: {reason}")]
    ReplanFailed {
        /// The device.
        device: String,
        /// The replanner's reason (or what was wrong with its plan).
        reason: String,
    },
    /// The engine stopped the move, e.g. because an object changed and the motion would collide.
    #[error("move of `{device}` paused by the engine at t = {time} s: {reason}")]
    PausedByEngine {
        /// The device.
        device: String,
        /// Clock time from which the device brakes (what the controller's stop returned).
        time: f64,
        /// Where the device was when it was stopped (it then brakes to rest).
        position: Vec<f64>,
        /// Why the engine stopped it.
        reason: String,
    },
    /// Another device of the same group could not be configured, so the group never started.
    #[error("move of `{device}` not started: `{failed_device}` in the same group could not be configured")]
    GroupMemberFailed {
        /// The device of this move.
        device: String,
        /// The device whose configuration failed.
        failed_device: String,
    },
    /// A group started with [`Start::Exactly`](crate::Start::Exactly) could not start at its
    /// instant: when its devices became free the present was already past it, or a member
    /// device still braked past it. The group never started (it does not start late).
    #[error("move of `{device}` missed its exact start at t = {start} s (it could be launched at t = {now} s, too late or while a device of its group still brakes past the start)")]
    MissedStart {
        /// The device of this move.
        device: String,
        /// The instant the group had to start at.
        start: f64,
        /// The present when the group could be launched.
        now: f64,
    },
    /// The dispatcher was dropped before the move ended; its device was stopped.
    #[error("dispatcher shut down before the move of `{device}` ended")]
    DispatcherStopped {
        /// The device.
        device: String,
    },
}

/// A move update (`pause`, `resume`, `abort`, `interrupt`, `extend`, `truncate`) was refused; the
/// move is unchanged (except where a variant says it resolved).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum UpdateError {
    /// The move has resolved already.
    #[error("move of `{device}` has already ended")]
    Finished {
        /// The device.
        device: String,
    },
    /// The move is still waiting for its device or group and cannot be paused yet.
    #[error("move of `{device}` has not started yet; abort it instead of pausing")]
    NotStarted {
        /// The device.
        device: String,
    },
    /// `resume` on a move that is not paused.
    #[error("move of `{device}` is not paused")]
    NotPaused {
        /// The device.
        device: String,
    },
    /// `resume` without a replanner given at submit.
    #[error("move of `{device}` has no replanner; submit it with MoveOrder::with_replanner to resume it")]
    NoReplanner {
        /// The device.
        device: String,
    },
    /// Another `resume` of this move is still replanning.
    #[error("move of `{device}` is being resumed already")]
    ReplanInProgress {
        /// The device.
        device: String,
    },
    /// The replanner failed; the move resolved with [`MoveError::ReplanFailed`].
    #[error("replanning the move of `{device}` failed: {reason}")]
    ReplanFailed {
        /// The device.
        device: String,
        /// The reason.
        reason: String,
    },
    /// `resume` while the device still brakes from the pause; resume once it is at rest.
    #[error("device `{device}` still brakes until t = {until} s; resume the move after that")]
    Braking {
        /// The device.
        device: String,
        /// The instant at which it will be at rest.
        until: f64,
    },
    /// `extend` or `truncate` of a paused move: its route ends where the pause stopped it.
    #[error("move of `{device}` is paused; resume it or abort it and submit a new move instead of changing its route")]
    Paused {
        /// The device.
        device: String,
    },
    /// `extend` with segments that a submitted plan could not have either.
    #[error("segments appended to the move of `{device}` are invalid: {source}")]
    InvalidPlan {
        /// The device.
        device: String,
        /// What is wrong, as `submit` would have said it.
        #[source]
        source: DispatchError,
    },
    /// Too late to change the route there: `extend` of a running move with a segment that would
    /// begin before the present, or `truncate` at an instant before the present (or at the
    /// present, when the segments that begin there execute already and the device moves, so it
    /// could not end the move there without braking past it).
    #[error("change to the move of `{device}` at t = {start} s comes too late: the present is t = {now} s")]
    Late {
        /// The device.
        device: String,
        /// Clock instant of the change: where the earliest appended segment would begin, or the
        /// instant of the cut.
        start: f64,
        /// The present.
        now: f64,
    },
    /// `truncate` inside a segment that cannot be shortened: it begins before the cut and ends
    /// after it, and it has begun already or moves the axis (only holds that have not begun are
    /// shortened). The engine cuts where every axis has a segment boundary.
    #[error("move of `{device}` cannot end at t = {at} s: a segment that has begun or moves the axis runs until t = {segment_end} s")]
    CutInside {
        /// The device.
        device: String,
        /// The instant of the cut.
        at: f64,
        /// Clock instant at which the segment that crosses the cut ends.
        segment_end: f64,
    },
    /// The update needs a controller operation the device does not support (a `truncate` that
    /// must drop segments already queued needs
    /// [`clear_pending`](crate::MotionController::clear_pending)).
    #[error("controller of `{device}` does not support {operation}, which this update needs")]
    Unsupported {
        /// The device.
        device: String,
        /// The operation the controller refused.
        operation: &'static str,
    },
    /// `truncate` of a move that waits for its device without an exact start: it has no start
    /// instant yet, so no clock instant can be placed on its route.
    #[error("move of `{device}` waits for its device and has no start instant yet; truncate it once it runs, or submit it shorter")]
    NoStartInstant {
        /// The device.
        device: String,
    },
    /// `truncate` at an instant that is not finite.
    #[error("cut instant {at} of the move of `{device}` must be finite")]
    InvalidInstant {
        /// The device.
        device: String,
        /// The rejected instant.
        at: f64,
    },
    /// The controller refused a call of the update (stop, start, queue, or a clear other than
    /// [`Unsupported`](Self::Unsupported)); the move resolved with a [`MoveError`] and its
    /// device was stopped: it brakes to rest from `time` by the coordinated stop, as for an
    /// interrupt, so the caller can model what the device does without waiting for the move's
    /// [`DispatchEvent::Failed`](crate::DispatchEvent::Failed).
    #[error("controller of `{device}` refused the update")]
    Controller {
        /// The device.
        device: String,
        /// The controller's answer.
        #[source]
        source: ControllerError,
        /// Clock time from which the device brakes (what its controller's stop returned; the
        /// present if it could not be stopped) — the `time` of the move's `Failed` event.
        time: f64,
    },
}
