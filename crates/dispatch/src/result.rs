//! The synchronisation object of thesis §3.1.14 "Move Result": what `submit` hands back at once.
//!
//! A [`MoveResult`] resolves exactly once, with a [`MoveReport`] or a [`MoveError`]; the outcome can
//! be read any number of times, by blocking ([`wait`](MoveResult::wait),
//! [`wait_timeout`](MoveResult::wait_timeout)) or by awaiting it (it implements
//! [`Future`] with its own waker slot, so any executor works and none is required). The move
//! updates of §3.1.14 — abort, pause, continue — are methods here because the object identifies
//! the move they apply to, and so are the streaming updates `extend` and `truncate`.

use std::fmt;
use std::future::Future;
use std::pin::Pin;
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError};
use std::task::{Context, Poll, Waker};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use crate::dispatcher::Shared;
use crate::error::{MoveError, UpdateError};
use crate::event::MoveId;
use crate::plan::AxisPlan;

/// How a successful move went.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MoveReport {
    /// The move.
    pub id: MoveId,
    /// Its device.
    pub device: String,
    /// Clock time at which the device started.
    pub started: f64,
    /// Clock time at which the last axis finished.
    pub finished: f64,
    /// Final position per axis.
    pub position: Vec<f64>,
}

/// Where a move is in its life.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum DispatchState {
    /// Submitted; waiting for its device, its group or its start instant (also once launched
    /// ahead of an exact start that has not come yet).
    Waiting,
    /// Executing.
    Running,
    /// Stopped by [`MoveResult::pause`], keeping its target (also while `resume` replans).
    Paused,
    /// Reached its target.
    Finished,
    /// Ended with a [`MoveError`].
    Failed,
}

/// A progress snapshot, from [`MoveResult::status`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DispatchStatus {
    /// Where the move is in its life.
    pub state: DispatchState,
    /// Current position of the device per axis.
    pub position: Vec<f64>,
    /// Seconds of motion done (time spent paused does not count).
    pub time_done: f64,
    /// Expected seconds of motion in total (changes when a resume replans).
    pub total_time: f64,
}

impl DispatchStatus {
    /// Share of the motion done, in `[0, 1]`.
    pub fn fraction(&self) -> f64 {
        if self.state == DispatchState::Finished {
            1.0
        } else if self.total_time > 0.0 {
            (self.time_done / self.total_time).clamp(0.0, 1.0)
        } else {
            0.0
        }
    }
}

type Outcome = Result<MoveReport, MoveError>;

#[derive(Default)]
struct Resolution {
    outcome: Option<Outcome>,
    status: Option<DispatchStatus>,
    waker: Option<Waker>,
}

/// The per-move state shared by the dispatcher and every reader of the result.
pub(crate) struct MoveShared {
    pub(crate) id: MoveId,
    pub(crate) device: String,
    resolution: Mutex<Resolution>,
    resolved: Condvar,
}

impl MoveShared {
    pub(crate) fn new(id: MoveId, device: String) -> Self {
        Self {
            id,
            device,
            resolution: Mutex::new(Resolution::default()),
            resolved: Condvar::new(),
        }
    }

    fn lock(&self) -> MutexGuard<'_, Resolution> {
        self.resolution
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
    }

    /// Sets the outcome unless one is set already and wakes blocked waiters. Returns `None` if it
    /// was set before, else the future's waker, which the caller wakes once it holds no lock (a
    /// waker may poll inline and call back into the dispatcher).
    pub(crate) fn resolve(
        &self,
        outcome: Outcome,
        status: DispatchStatus,
    ) -> Option<Option<Waker>> {
        let waker = {
            let mut r = self.lock();
            if r.outcome.is_some() {
                return None;
            }
            r.outcome = Some(outcome);
            r.status = Some(status);
            r.waker.take()
        };
        self.resolved.notify_all();
        Some(waker)
    }

    pub(crate) fn outcome(&self) -> Option<Outcome> {
        self.lock().outcome.clone()
    }

    fn final_status(&self) -> Option<DispatchStatus> {
        self.lock().status.clone()
    }
}

/// Handle to a submitted move: read its progress and outcome, or update it (thesis §3.1.14).
///
/// Dropping a `MoveResult` does **not** cancel the move: the device keeps going and the outcome
/// is simply not observed. Call [`abort`](Self::abort) to stop it.
#[must_use = "dropping a MoveResult does not cancel the move; call abort() to stop it"]
pub struct MoveResult {
    pub(crate) shared: Arc<MoveShared>,
    pub(crate) dispatcher: Arc<Shared>,
}

impl fmt::Debug for MoveResult {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("MoveResult")
            .field("id", &self.shared.id)
            .field("device", &self.shared.device)
            .field("outcome", &self.shared.outcome())
            .finish()
    }
}

impl MoveResult {
    /// The move's identifier (as used in [`DispatchEvent`](crate::DispatchEvent)s).
    pub fn id(&self) -> MoveId {
        self.shared.id
    }

    /// The device that performs the move.
    pub fn device(&self) -> &str {
        &self.shared.device
    }

    /// The outcome, if the move has resolved.
    pub fn try_outcome(&self) -> Option<Result<MoveReport, MoveError>> {
        self.shared.outcome()
    }

    /// Blocks until the move resolves.
    ///
    /// On a [`VirtualClock`](crate::VirtualClock) this returns only once some thread advances
    /// the clock far enough (or the move is aborted).
    pub fn wait(&self) -> Result<MoveReport, MoveError> {
        let mut r = self.shared.lock();
        loop {
            if let Some(outcome) = &r.outcome {
                return outcome.clone();
            }
            r = self
                .shared
                .resolved
                .wait(r)
                .unwrap_or_else(PoisonError::into_inner);
        }
    }

    /// Blocks for at most `timeout` of wall time; `None` when the move is still going.
    pub fn wait_timeout(&self, timeout: Duration) -> Option<Result<MoveReport, MoveError>> {
        let deadline = Instant::now().checked_add(timeout);
        let mut r = self.shared.lock();
        loop {
            if let Some(outcome) = &r.outcome {
                return Some(outcome.clone());
            }
            let left = match deadline {
                Some(d) => d.checked_duration_since(Instant::now())?,
                None => Duration::from_secs(u64::from(u32::MAX)),
            };
            if left.is_zero() {
                return None;
            }
            r = self
                .shared
                .resolved
                .wait_timeout(r, left)
                .unwrap_or_else(PoisonError::into_inner)
                .0;
        }
    }

    /// Progress now: state, position, time done.
    pub fn status(&self) -> DispatchStatus {
        if let Some(status) = self.shared.final_status() {
            return status;
        }
        if let Some(status) = self.dispatcher.status_of(self.shared.id) {
            return status;
        }
        // Resolved while we looked.
        self.shared.final_status().unwrap_or(DispatchStatus {
            state: DispatchState::Failed,
            position: Vec::new(),
            time_done: 0.0,
            total_time: 0.0,
        })
    }

    /// Abort: the device brakes to a standstill and stays there; the move resolves with
    /// [`MoveError::Aborted`]. A move still waiting to start resolves without moving.
    pub fn abort(&self) -> Result<(), UpdateError> {
        self.dispatcher
            .end_move(self.shared.id, Some(&self.shared.device), None)
            .map(|_| ())
    }

    /// Pause: the device brakes to a standstill but the move keeps its target and stays
    /// unresolved until [`resume`](Self::resume) or [`abort`](Self::abort). Its device takes no
    /// other move meanwhile. Pausing a paused move does nothing; a move that has not started yet
    /// cannot be paused ([`UpdateError::NotStarted`]).
    pub fn pause(&self) -> Result<(), UpdateError> {
        self.dispatcher.pause(self.shared.id)
    }

    /// Continue (§3.1.14): asks the replanner given at submit for a route from where the device
    /// came to rest to the old target and runs it. While the device still brakes from the pause
    /// this is refused with [`UpdateError::Braking`] (resume once it is at rest). The replanner
    /// runs on the calling thread. If it fails the move resolves with
    /// [`MoveError::ReplanFailed`] (and this returns the reason); an empty replanned route means
    /// the device is at its target already and the move finishes.
    pub fn resume(&self) -> Result<(), UpdateError> {
        self.dispatcher.resume(self.shared.id)
    }

    /// Appends segments to this move while it waits or runs; see
    /// [`Dispatcher::extend`](crate::Dispatcher::extend).
    pub fn extend(&self, axes: Vec<AxisPlan>) -> Result<(), UpdateError> {
        self.dispatcher.extend(self.shared.id, &axes)
    }

    /// Cuts this move short so that it ends at clock instant `at`; see
    /// [`Dispatcher::truncate`](crate::Dispatcher::truncate).
    pub fn truncate(&self, at: f64) -> Result<(), UpdateError> {
        self.dispatcher.truncate(self.shared.id, at)
    }
}

impl Future for MoveResult {
    type Output = Result<MoveReport, MoveError>;

    fn poll(self: Pin<&mut Self>, cx: &mut Context<'_>) -> Poll<Self::Output> {
        let mut r = self.shared.lock();
        if let Some(outcome) = &r.outcome {
            return Poll::Ready(outcome.clone());
        }
        match &mut r.waker {
            Some(w) if w.will_wake(cx.waker()) => {}
            slot => *slot = Some(cx.waker().clone()),
        }
        Poll::Pending
    }
}
