//! What [`LiveEngine::submit`](super::LiveEngine::submit) hands back per statement: the engine's
//! Move Result (thesis §3.1.14) — wait for it, poll it, await it, pause, resume or abort it.
//!
//! A statement may run on several controllers (an arm and its channel, a pushed neighbour) and
//! may be stopped and replanned while it runs, so its outcome is the engine's to decide, not one
//! dispatcher move's. The handle therefore resolves from the engine's bookkeeping, exactly once.

use std::fmt;
use std::future::Future;
use std::pin::Pin;
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError};
use std::task::{Context, Poll, Waker};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use super::Shared;
use crate::report::Outcome;
use crate::EngineError;

/// Identifies one statement submitted to a [`LiveEngine`](super::LiveEngine), for its life.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct StatementId(pub u64);

impl fmt::Display for StatementId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "move #{}", self.0)
    }
}

/// A statement that reached its target.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MoveDone {
    /// The statement.
    pub id: StatementId,
    /// Its text.
    pub request: String,
    /// The device it addressed (for a transfer: the gripper the engine chose).
    pub device: String,
    /// Clock time its motion began (the first time, if it was paused and resumed).
    pub started: f64,
    /// Clock time it ended.
    pub finished: f64,
    /// The device's absolute origin at the end (mm).
    pub position: [f64; 3],
}

/// Why a statement is held, failed, or was aborted by someone other than its caller: as data
/// (the bodies, statements and engine errors involved), with a text for people.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MoveReason {
    /// A body moving for it stopped on its controllers.
    #[error("`{body}` stopped at t = {time:.3} s: {cause}")]
    Stopped {
        /// The body.
        body: String,
        /// Clock time from which it brakes (s).
        time: f64,
        /// What stopped it.
        cause: StopCause,
    },
    /// A device it addresses (or would move) is blocked by another statement that is paused or
    /// held; it goes on by itself when that one does.
    #[error("{}`{device}` waits for {blocker} `{request}`, which is {}", if *.moved { "it would move " } else { "" }, if *.paused { "paused" } else { "held" })]
    WaitsFor {
        /// The blocked device.
        device: String,
        /// The statement it waits for.
        blocker: StatementId,
        /// That statement's text.
        request: String,
        /// Whether that statement is paused (or else held).
        paused: bool,
        /// Whether the device is one this statement would move rather than the one it addresses.
        moved: bool,
    },
    /// It cannot be planned (now, for a held statement; at all, for a failed one): the engine's
    /// error, without the statement's text.
    #[error("{}", .0.reason_text())]
    Planning(Box<EngineError>),
    /// The engine could not react to a stop elsewhere, so it gave up on every open statement
    /// rather than lose one silently (a defect; please report it).
    #[error("the engine could not react to a stop: {0}")]
    Reaction(Box<EngineError>),
    /// [`LiveEngine::abort_all`](super::LiveEngine::abort_all) with its caller's words, and why
    /// the statement was held when it was.
    #[error("{why}{}", .held.as_ref().map(|h| format!("; it was held: {h}")).unwrap_or_default())]
    AbortedAll {
        /// The caller's reason.
        why: String,
        /// Why it was held, when it was.
        held: Option<Box<MoveReason>>,
    },
    /// The id names no statement of this engine.
    #[error("{0} is unknown to this engine")]
    UnknownId(StatementId),
}

/// What stopped a body on its controllers.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum StopCause {
    /// Its controller faulted.
    #[error("{0}")]
    Fault(gantry_dispatch::FaultKind),
    /// The dispatcher failed its move: the structured cause and the dispatcher's message.
    #[error("{message}")]
    Failed {
        /// Why, as the dispatcher reports it.
        cause: gantry_dispatch::FailCause,
        /// The dispatcher's message.
        message: String,
    },
    /// Its controller move was paused by someone other than the engine.
    #[error("its controller move was paused outside the engine")]
    PausedOutside,
}

/// How a statement ended when it did not reach its target.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MoveFailure {
    /// Aborted (by its caller, or at the end of a script while paused or held: the reason says
    /// which): the device braked and stays where it came to rest.
    #[error("{id} `{request}` was aborted at t = {time:.3} s; `{device}` came to rest at {position:?}{}", reason.as_ref().map(|r| format!(" ({r})")).unwrap_or_default())]
    Aborted {
        /// The statement.
        id: StatementId,
        /// Its text.
        request: String,
        /// The device.
        device: String,
        /// When the abort stopped it (s).
        time: f64,
        /// Where the device came to rest.
        position: [f64; 3],
        /// Why, when not by its caller's abort (boxed: a result stays small).
        reason: Option<Box<MoveReason>>,
    },
    /// Failed on the controllers (a fault) or ended for a reason the engine gives.
    #[error("{id} `{request}` failed at t = {time:.3} s: {reason}")]
    Failed {
        /// The statement.
        id: StatementId,
        /// Its text.
        request: String,
        /// The device.
        device: String,
        /// When (s).
        time: f64,
        /// Where the device came to rest.
        position: [f64; 3],
        /// Why (boxed: a result stays small).
        reason: Box<MoveReason>,
    },
}

impl MoveFailure {
    /// The outcome as the trajectory report names it.
    pub fn outcome(&self) -> Outcome {
        match self {
            MoveFailure::Aborted { .. } => Outcome::Aborted,
            MoveFailure::Failed { .. } => Outcome::Failed,
        }
    }
}

/// Where a statement is in its life.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MoveState {
    /// Planned; its motion has not begun.
    Waiting,
    /// Its motion is running.
    Running,
    /// Paused by its caller; the device braked and keeps its target until resume or abort.
    Paused,
    /// Held by the engine: it cannot be planned now (another move is paused in its way, or it
    /// waits behind one); the reason says which. It goes on by itself when that changes.
    Held,
    /// Reached its target.
    Done,
    /// Aborted.
    Aborted,
    /// Failed.
    Failed,
}

/// A progress snapshot of a statement, from [`MoveHandle::status`].
#[derive(Clone, Debug, PartialEq)]
pub struct MoveStatus {
    /// Where it is in its life.
    pub state: MoveState,
    /// Planned start and end of its motion as the engine knows it now (s); both `None` while
    /// paused or held.
    pub window: Option<[f64; 2]>,
    /// Why it is held, or why it failed or was aborted by someone other than its caller.
    pub reason: Option<MoveReason>,
}

type Resolved = Result<MoveDone, MoveFailure>;

#[derive(Default)]
struct Slot {
    outcome: Option<Resolved>,
    waker: Option<Waker>,
}

/// The one-shot outcome shared by the engine and every reader of a handle.
#[derive(Default)]
pub(crate) struct Cell {
    slot: Mutex<Slot>,
    resolved: Condvar,
}

impl fmt::Debug for Cell {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Cell")
            .field("outcome", &self.outcome())
            .finish()
    }
}

impl Cell {
    fn lock(&self) -> MutexGuard<'_, Slot> {
        self.slot.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// Sets the outcome unless it is set already (a statement resolves exactly once); returns
    /// whether it was set now.
    pub(crate) fn resolve(&self, outcome: Resolved) -> bool {
        let waker = {
            let mut s = self.lock();
            if s.outcome.is_some() {
                // The engine ends a statement once; a second ending is a defect in its bookkeeping.
                debug_assert!(
                    false,
                    "a statement resolved twice: {:?} then {outcome:?}",
                    s.outcome
                );
                return false;
            }
            s.outcome = Some(outcome);
            s.waker.take()
        };
        self.resolved.notify_all();
        if let Some(w) = waker {
            w.wake();
        }
        true
    }

    pub(crate) fn outcome(&self) -> Option<Resolved> {
        self.lock().outcome.clone()
    }
}

/// Handle to one submitted statement (thesis §3.1.14 Move Result).
///
/// Dropping it does **not** cancel the statement; call [`abort`](Self::abort) to stop it.
#[must_use = "dropping a MoveHandle does not cancel the move; call abort() to stop it"]
#[derive(Clone)]
pub struct MoveHandle {
    pub(crate) id: StatementId,
    pub(crate) request: String,
    pub(crate) cell: Arc<Cell>,
    pub(crate) shared: Arc<Shared>,
}

impl fmt::Debug for MoveHandle {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("MoveHandle")
            .field("id", &self.id)
            .field("request", &self.request)
            .field("outcome", &self.cell.outcome())
            .finish()
    }
}

impl MoveHandle {
    /// The statement's identifier.
    pub fn id(&self) -> StatementId {
        self.id
    }

    /// The statement's text.
    pub fn request(&self) -> &str {
        &self.request
    }

    /// The outcome, if the statement has ended.
    pub fn try_outcome(&self) -> Option<Result<MoveDone, MoveFailure>> {
        self.cell.outcome()
    }

    /// Blocks until the statement ends. On a virtual clock this returns only once some thread
    /// advances the clock far enough (or the statement is aborted).
    pub fn wait(&self) -> Result<MoveDone, MoveFailure> {
        let mut s = self.cell.lock();
        loop {
            if let Some(o) = &s.outcome {
                return o.clone();
            }
            s = self
                .cell
                .resolved
                .wait(s)
                .unwrap_or_else(PoisonError::into_inner);
        }
    }

    /// Blocks for at most `timeout` of wall time; `None` while the statement is still going.
    pub fn wait_timeout(&self, timeout: Duration) -> Option<Result<MoveDone, MoveFailure>> {
        let deadline = Instant::now().checked_add(timeout);
        let mut s = self.cell.lock();
        loop {
            if let Some(o) = &s.outcome {
                return Some(o.clone());
            }
            let left = match deadline {
                Some(d) => d.checked_duration_since(Instant::now())?,
                None => Duration::from_secs(u64::from(u32::MAX)),
            };
            if left.is_zero() {
                return None;
            }
            s = self
                .cell
                .resolved
                .wait_timeout(s, left)
                .unwrap_or_else(PoisonError::into_inner)
                .0;
        }
    }

    /// Where the statement is now.
    pub fn status(&self) -> MoveStatus {
        self.shared.status(self.id)
    }

    /// Pause (§3.1.14): every body moving for the statement brakes within its `a_max`; the
    /// statement keeps its target. Motions of other arms that would now run into a braked body,
    /// or that relied on it getting out of the way, are replanned (or held until it goes on).
    pub fn pause(&self) -> Result<(), crate::EngineError> {
        self.shared.pause(self.id)
    }

    /// Continue (§3.1.14): replans the statement from where its bodies came to rest to its
    /// target against the present, and lets the statements held because of it go on.
    pub fn resume(&self) -> Result<(), crate::EngineError> {
        self.shared.resume(self.id)
    }

    /// Abort (§3.1.14): its bodies brake and stay where they come to rest; the statement
    /// resolves with [`MoveFailure::Aborted`].
    pub fn abort(&self) -> Result<(), crate::EngineError> {
        self.shared.abort(self.id)
    }
}

impl Future for MoveHandle {
    type Output = Result<MoveDone, MoveFailure>;

    fn poll(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<Self::Output> {
        let mut s = self.cell.lock();
        if let Some(o) = &s.outcome {
            return Poll::Ready(o.clone());
        }
        match &mut s.waker {
            Some(w) if w.will_wake(cx.waker()) => {}
            slot => *slot = Some(cx.waker().clone()),
        }
        Poll::Pending
    }
}
