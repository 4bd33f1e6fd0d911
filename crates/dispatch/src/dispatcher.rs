//! The move dispatcher of thesis §3.1.7: the asynchronous subsystem between the engine's plans
//! and the motion controllers.
//!
//! `submit` checks a plan, queues it and returns a [`MoveResult`] at once. From then on the
//! dispatcher feeds each controller as its queue drains, reports progress, and resolves the
//! result. All state sits behind one mutex and is advanced by one function (`State::process`)
//! that every entry point calls for the present instant; what drives it between calls depends on
//! the clock:
//!
//! * real time: a worker thread sleeps on a condition variable until the earliest instant at
//!   which a controller's status changes by itself (a segment ends), or until a call wakes it —
//!   no busy waiting;
//! * a [`VirtualClock`](crate::VirtualClock): the clock calls the dispatcher at each of those
//!   instants while a test advances it, so everything is deterministic and takes no wall time.
//!
//! Several devices run at once; each device runs one move at a time, and moves for a busy device
//! wait in submit order. A group (the `;`-joined statements of one request, §3.1.14
//! Synchronization) starts only when every member device is free and has accepted its first
//! segments, and then all members start at the same clock instant — the present, or with
//! [`Start::Exactly`] an absolute instant the engine planned for, handed to the controllers ahead
//! of time. A running move can be extended with more segments ([`Dispatcher::extend`]) and cut
//! short at a segment boundary ([`Dispatcher::truncate`]).
//!
//! A stop is not immediate: abort, pause, interrupt and faults make the device brake to a
//! standstill within its `a_max` ([`MotionController::stop`] returns the instant the braking
//! begins, and that instant is what events and errors report). A device counts as free for the
//! next group only once it is at rest (an exact start may be launched while it brakes, if it is
//! at rest by the start instant).
//!
//! Events go to channel subscribers at once and into an outbox for [`DispatchObserver`]s, which
//! is delivered after the lock is released by whichever thread finds no delivery in progress, one
//! event at a time and strictly in order; an observer may call the dispatcher again, and the
//! events of those calls follow in the same delivery loop. On a virtual clock that happens inside
//! the clock's tick of the instant.

use std::fmt;
use std::ops::{Deref, DerefMut};
use std::sync::mpsc::{self, Receiver};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError, Weak};
use std::task::Waker;
use std::thread::JoinHandle;
use std::time::Duration;

use crate::clock::{Clock, Participant};
use crate::controller::{ControllerStatus, DeviceKinematics, MotionController};
use crate::error::{DispatchError, UpdateError};
use crate::event::{DispatchEvent, DispatchObserver, MoveId};
use crate::order::{DispatcherConfig, MoveOrder, Start};
use crate::plan::AxisPlan;
use crate::result::{DispatchStatus, MoveResult};
use crate::state::State;

/// The state lock; on release it wakes the futures resolved while it was held and delivers the
/// events produced meanwhile to the observers.
struct Locked<'a> {
    guard: Option<MutexGuard<'a, State>>,
    shared: &'a Shared,
}

impl Deref for Locked<'_> {
    type Target = State;
    fn deref(&self) -> &State {
        self.guard
            .as_deref()
            .unwrap_or_else(|| unreachable!("guard present until drop"))
    }
}

impl DerefMut for Locked<'_> {
    fn deref_mut(&mut self) -> &mut State {
        self.guard
            .as_deref_mut()
            .unwrap_or_else(|| unreachable!("guard present until drop"))
    }
}

impl Drop for Locked<'_> {
    fn drop(&mut self) {
        if let Some(mut guard) = self.guard.take() {
            let wakers = guard.take_wakers();
            let deliver = guard.begin_delivery();
            drop(guard);
            wakers.into_iter().for_each(Waker::wake);
            if deliver {
                self.shared.deliver();
            }
        }
    }
}

/// Resets the delivery flag if an observer panics, so later events are still delivered.
struct DeliveryGuard<'a> {
    shared: &'a Shared,
    done: bool,
}

impl Drop for DeliveryGuard<'_> {
    fn drop(&mut self) {
        if !self.done {
            self.shared.lock_raw().abandon_delivery();
        }
    }
}

/// Dispatcher state shared with its worker, its clock and every [`MoveResult`].
pub(crate) struct Shared {
    state: Mutex<State>,
    wake: Condvar,
    clock: Clock,
    poll: f64,
}

impl Shared {
    fn lock_raw(&self) -> MutexGuard<'_, State> {
        self.state.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn lock(&self) -> Locked<'_> {
        Locked {
            guard: Some(self.lock_raw()),
            shared: self,
        }
    }

    /// Delivers the outbox to the observers; the caller has claimed the delivery
    /// (`State::begin_delivery`). Events that observers cause meanwhile are appended to the
    /// outbox and delivered by this same loop, after the current batch.
    fn deliver(&self) {
        let mut guard = DeliveryGuard {
            shared: self,
            done: false,
        };
        loop {
            let mut st = self.lock_raw();
            let Some((events, observers)) = st.next_delivery() else {
                guard.done = true;
                return;
            };
            let wakers = st.take_wakers();
            drop(st);
            wakers.into_iter().for_each(Waker::wake);
            for event in &events {
                for observer in &observers {
                    observer.on_event(event);
                }
            }
        }
    }

    /// Locks the state brought up to the present instant.
    fn lock_now(&self) -> (Locked<'_>, f64) {
        let mut st = self.lock();
        let now = self.clock.now();
        st.process(now);
        (st, now)
    }

    pub(crate) fn status_of(&self, id: MoveId) -> Option<DispatchStatus> {
        let (mut st, now) = self.lock_now();
        st.status_of(id, now)
    }

    /// Aborts (`reason` `None`) or interrupts moves at one instant; per move, the instant its
    /// device began to brake.
    pub(crate) fn end_moves(
        &self,
        ids: &[MoveId],
        known_device: Option<&str>,
        reason: Option<&str>,
    ) -> Vec<Result<f64, UpdateError>> {
        self.end_moves_over(ids, known_device, reason, &[])
            .into_iter()
            .map(|r| r.map(|(t, _)| t))
            .collect()
    }

    pub(crate) fn end_moves_over(
        &self,
        ids: &[MoveId],
        known_device: Option<&str>,
        reason: Option<&str>,
        at_least: &[f64],
    ) -> Vec<Result<(f64, f64), UpdateError>> {
        let (mut st, now) = self.lock_now();
        let results = st.end(ids, known_device, reason, now, at_least);
        drop(st);
        self.wake.notify_all();
        results
    }

    pub(crate) fn end_move(
        &self,
        id: MoveId,
        known_device: Option<&str>,
        reason: Option<&str>,
    ) -> Result<f64, UpdateError> {
        self.end_moves(&[id], known_device, reason)
            .pop()
            .unwrap_or_else(|| {
                Err(UpdateError::Finished {
                    device: known_device.map_or_else(|| id.to_string(), str::to_string),
                })
            })
    }

    pub(crate) fn extend(&self, id: MoveId, axes: &[AxisPlan]) -> Result<(), UpdateError> {
        let (mut st, now) = self.lock_now();
        let result = st.extend(id, axes, now);
        drop(st);
        self.wake.notify_all();
        result
    }

    pub(crate) fn truncate(&self, id: MoveId, at: f64) -> Result<(), UpdateError> {
        let (mut st, now) = self.lock_now();
        let result = st.truncate(id, at, now);
        drop(st);
        self.wake.notify_all();
        result
    }

    pub(crate) fn pause(&self, id: MoveId) -> Result<(), UpdateError> {
        let (mut st, now) = self.lock_now();
        let result = st.pause(id, now);
        drop(st);
        self.wake.notify_all();
        result
    }

    pub(crate) fn resume(&self, id: MoveId) -> Result<(), UpdateError> {
        // Take the replanner out under the lock, run it without the lock (it may take a while and
        // may ask the dispatcher for positions), then apply its plan under the lock again.
        let (mut replanner, request) = {
            let (mut st, now) = self.lock_now();
            st.begin_resume(id, now)?
        };
        let planned = replanner.replan(&request);
        let (mut st, now) = self.lock_now();
        let result = st.finish_resume(&request, replanner, planned, now);
        drop(st);
        self.wake.notify_all();
        result
    }
}

impl Participant for Shared {
    fn next_deadline(&self, now: f64) -> Option<f64> {
        self.lock().next_deadline(now, self.poll)
    }

    fn tick(&self, now: f64) {
        self.lock().process(now);
    }
}

fn worker(shared: Arc<Shared>) {
    let mut st = shared.lock_raw();
    loop {
        if st.is_shut_down() {
            return;
        }
        let now = shared.clock.now();
        st.process(now);
        let wakers = st.take_wakers();
        if !wakers.is_empty() || st.has_undelivered() {
            // Wake resolved futures and deliver events without the lock, then look again:
            // whatever changed meanwhile is processed before the next sleep, so no notification
            // is lost.
            let deliver = st.begin_delivery();
            drop(st);
            wakers.into_iter().for_each(Waker::wake);
            if deliver {
                shared.deliver();
            }
            st = shared.lock_raw();
            continue;
        }
        st = match st.next_deadline(now, shared.poll) {
            Some(deadline) => {
                // A little past the deadline, so the segment has surely ended when we look.
                let wait = shared.clock.wall_duration(deadline - now) + Duration::from_micros(20);
                shared
                    .wake
                    .wait_timeout(st, wait)
                    .unwrap_or_else(PoisonError::into_inner)
                    .0
            }
            None => shared.wake.wait(st).unwrap_or_else(PoisonError::into_inner),
        };
    }
}

/// The move dispatcher (thesis §3.1.7). See the [crate documentation](crate) for an example.
///
/// Dropping the dispatcher stops (brakes) every device that is still moving and resolves the
/// unfinished moves with [`MoveError::DispatcherStopped`](crate::MoveError::DispatcherStopped).
pub struct Dispatcher {
    shared: Arc<Shared>,
    worker: Option<JoinHandle<()>>,
}

impl fmt::Debug for Dispatcher {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Dispatcher")
            .field("clock", &self.shared.clock)
            .field("devices", &self.devices())
            .finish()
    }
}

impl Dispatcher {
    /// A dispatcher on `clock` with default settings.
    pub fn new(clock: Clock) -> Result<Self, DispatchError> {
        Self::with_config(clock, DispatcherConfig::default())
    }

    /// A dispatcher on `clock`. On a real-time clock this starts the worker thread; on a virtual
    /// clock the clock drives the dispatcher.
    pub fn with_config(clock: Clock, config: DispatcherConfig) -> Result<Self, DispatchError> {
        let shared = Arc::new(Shared {
            state: Mutex::new(State::default()),
            wake: Condvar::new(),
            poll: config.poll_interval.as_secs_f64().max(1e-3),
            clock: clock.clone(),
        });
        let worker = match clock.virtual_inner() {
            Some(inner) => {
                let weak: Weak<Shared> = Arc::downgrade(&shared);
                inner.register(weak);
                None
            }
            None => {
                let for_worker = Arc::clone(&shared);
                let handle = std::thread::Builder::new()
                    .name("gantry-dispatch".into())
                    .spawn(move || worker(for_worker))
                    .map_err(|e| DispatchError::WorkerSpawn {
                        message: e.to_string(),
                    })?;
                Some(handle)
            }
        };
        Ok(Self { shared, worker })
    }

    /// The clock the dispatcher runs on.
    pub fn clock(&self) -> &Clock {
        &self.shared.clock
    }

    /// Adds a device under `name`. Its kinematics and queue capacity are read now.
    pub fn add_device(
        &self,
        name: impl Into<String>,
        controller: impl MotionController + 'static,
    ) -> Result<(), DispatchError> {
        let name = name.into();
        let kinematics = controller.kinematics();
        if let Some((axis, reason)) = kinematics.problem() {
            return Err(DispatchError::InvalidKinematics {
                device: name,
                axis,
                reason,
            });
        }
        self.shared
            .lock()
            .add_device(name, Box::new(controller), kinematics)
    }

    /// Names of all devices, sorted.
    pub fn devices(&self) -> Vec<String> {
        self.shared.lock().device_names()
    }

    /// Kinematics of a device.
    pub fn kinematics(&self, device: &str) -> Result<DeviceKinematics, DispatchError> {
        self.shared.lock().kinematics(device)
    }

    /// Current position of a device, per axis.
    pub fn position(&self, device: &str) -> Result<Vec<f64>, DispatchError> {
        self.shared.lock_now().0.status(device).map(|s| s.position)
    }

    /// What a device's controller reports now: position and velocity per axis at one instant,
    /// queue fill, fault.
    pub fn status(&self, device: &str) -> Result<ControllerStatus, DispatchError> {
        self.shared.lock_now().0.status(device)
    }

    /// Whether no move is running, paused or waiting.
    pub fn is_idle(&self) -> bool {
        self.shared.lock_now().0.is_idle()
    }

    /// A live feed of [`DispatchEvent`]s from now on (one channel per subscriber; a dropped
    /// receiver unsubscribes).
    pub fn subscribe(&self) -> Receiver<DispatchEvent> {
        let (tx, rx) = mpsc::channel();
        self.shared.lock().subscribe(tx);
        rx
    }

    /// Calls `observer` with every [`DispatchEvent`] from now on, so the engine can react at the
    /// instant of the event (on a virtual clock, before the clock moves on) — see
    /// [`DispatchObserver`] for the delivery guarantees. The dispatcher holds it weakly: it stops
    /// observing once the last `Arc` is dropped, and an observer may own the dispatcher.
    pub fn observe(&self, observer: Weak<dyn DispatchObserver>) {
        self.shared.lock().observe(observer);
    }

    /// Submits one device's move; it starts as soon as its device is free.
    pub fn submit(&self, order: impl Into<MoveOrder>) -> Result<MoveResult, DispatchError> {
        let mut results = self.submit_group(vec![order.into()], Start::Now)?;
        results.pop().ok_or(DispatchError::EmptyGroup)
    }

    /// Submits the moves of one request together (§3.1.14 Synchronization): every plan is checked
    /// first (an error refuses the whole group), then the group waits until every device is free
    /// and `start` has come, every controller is given its first segments, and only when all have
    /// accepted them do all devices start, at the same clock instant (for [`Start::Exactly`]: the
    /// group is launched as soon as the devices are free, and starts exactly at its instant or
    /// not at all). If a controller refuses, no device of the group moves and every member
    /// resolves with an error.
    ///
    /// Every axis of each device is padded with a hold up to that move's end, so all its axes end
    /// together and none runs dry while the move runs (see [`extend`](Self::extend)).
    pub fn submit_group(
        &self,
        orders: Vec<MoveOrder>,
        start: Start,
    ) -> Result<Vec<MoveResult>, DispatchError> {
        if orders.is_empty() {
            return Err(DispatchError::EmptyGroup);
        }
        if let Start::At(at) | Start::Exactly(at) = start {
            if !at.is_finite() {
                return Err(DispatchError::InvalidStartInstant { at });
            }
        }
        let (mut st, now) = self.shared.lock_now();
        let moves = st.enqueue(orders, start, now)?;
        drop(st);
        self.shared.wake.notify_all();
        Ok(moves
            .into_iter()
            .map(|shared| MoveResult {
                shared,
                dispatcher: Arc::clone(&self.shared),
            })
            .collect())
    }

    /// Stops a move on the engine's behalf (e.g. an object changed and the committed motion would
    /// now collide): the device brakes to a standstill and the move resolves with
    /// [`MoveError::PausedByEngine`](crate::MoveError::PausedByEngine) carrying `reason`, so its
    /// caller learns why. Returns the instant from which the device brakes (what its controller's
    /// [`stop`](MotionController::stop) returned; the present for a move that had not been
    /// launched), so the engine can model the braking exactly and replan the others.
    pub fn interrupt(&self, id: MoveId, reason: impl Into<String>) -> Result<f64, UpdateError> {
        let reason = reason.into();
        self.shared.end_move(id, None, Some(&reason))
    }

    /// Interrupts several moves under one lock acquisition, so all are stopped at the same
    /// present instant (a fault of one device that endangers several others). One result per
    /// id, in order, as [`interrupt`](Self::interrupt) would return it.
    pub fn interrupt_all(&self, ids: &[MoveId], reason: &str) -> Vec<Result<f64, UpdateError>> {
        self.shared.end_moves(ids, None, Some(reason))
    }

    /// [`interrupt_all`](Self::interrupt_all), each device braking over at least its entry of
    /// `at_least` (seconds, per id; missing: its own coordinated stop) where it brakes from the
    /// present (`MotionController::stop_over`): devices that run one path together then come to
    /// rest on its tangent. One result per id: the instant its device began to brake and the
    /// least duration its braking honoured (0: its own stop — a faulted device's braking, one
    /// under way, or a controller that cannot brake over a duration).
    pub fn interrupt_all_over(
        &self,
        ids: &[MoveId],
        reason: &str,
        at_least: &[f64],
    ) -> Vec<Result<(f64, f64), UpdateError>> {
        self.shared
            .end_moves_over(ids, None, Some(reason), at_least)
    }

    /// Appends segments to a waiting or running move, so the engine can stream a device's motion
    /// as new requests arrive instead of waiting for the move to end.
    ///
    /// Start times are seconds after the start instant of the move (for [`Start::Exactly`] its
    /// instant, otherwise the instant it started or will start; after a resume, the resume
    /// instant, like the replanned route). On each axis the new segments must begin at or after
    /// the axis' current end: the end of its last plan segment (the hold that pads it to the
    /// move's end is withdrawn while it has not been handed to the controller; once it has, the
    /// axis ends with the move). A gap becomes a hold; an overlap, or anything
    /// [`submit`](Self::submit) would refuse, is refused with [`UpdateError::InvalidPlan`]. For a
    /// running move, a segment that would begin before the present is refused with
    /// [`UpdateError::Late`]. The move's duration grows, and every other axis is padded to its
    /// new end. A paused move is refused ([`UpdateError::Paused`]), and one that has ended with
    /// [`UpdateError::Finished`]: submit a new move then. Plan indices of appended segments (in
    /// [`DispatchEvent::SegmentDone`]) continue the axis list.
    pub fn extend(&self, id: MoveId, axes: Vec<AxisPlan>) -> Result<(), UpdateError> {
        self.shared.extend(id, &axes)
    }

    /// Cuts a waiting or running move short: it now ends at clock instant `at`, so the engine can
    /// take back streamed motion it no longer wants (a request changed what comes next) and hand
    /// the device to another move from `at`.
    ///
    /// Every controller segment of the move that begins at or after `at` (within the dispatcher's
    /// nanosecond tolerance for joints) is dropped — plan segments and holds, the padding
    /// included, whether still waiting in the dispatcher or queued on the controller already;
    /// dropped segments are never reported in [`DispatchEvent::SegmentDone`], and those that stay
    /// keep their plan indices (appended segments continue after the highest index ever given,
    /// so an index names one segment for the life of the move). Segments that begin before `at`
    /// stay. The engine cuts where every axis has a segment boundary; otherwise a hold that
    /// crosses `at` and has not begun is shortened to end there, and any other segment that
    /// crosses it (one that has begun, or one that moves the axis) refuses the cut with
    /// [`UpdateError::CutInside`]. Then the move is exactly as if it had been submitted that short:
    /// its duration is `at` minus its route's start, [`DispatchStatus::total_time`] follows, it
    /// finishes when the clock reaches `at` (the device is then free for a move
    /// [`Start::Exactly`]`(at)`), and [`extend`](Self::extend) appends from the new end.
    ///
    /// Segments on the controller that have not begun are removed with
    /// [`MotionController::clear_pending`] (the executing one runs on) and those that stay are
    /// queued again in order; the dispatcher calls it only when a cut needs it, so controllers
    /// without it (which refuse it with [`ControllerError::Unsupported`]) can still be cut where
    /// nothing past `at` has been sent — otherwise the cut is refused with
    /// [`UpdateError::Unsupported`] and the move carries on unchanged. A move launched ahead of
    /// its exact start has nothing executing: its controller is stopped (which drops every queued
    /// segment and needs no clear) and given the kept segments again for the same start instant.
    /// On a real-time clock the executing segment is the one the dispatcher saw last; cut at
    /// instants well ahead of the present (as the engine does) so none ends in between.
    ///
    /// Edge cases: `at` at or after the move's current end changes nothing. `at` before the
    /// present is refused with [`UpdateError::Late`], and so is `at` at the present when the
    /// segments that begin there execute already and the device moves (it could not stop there
    /// without braking past it); when it is at rest there, the device is stopped and the move
    /// finishes at once. A waiting move with an exact start is cut on its route from that
    /// instant; cut at or before the start, nothing is left and the move finishes at its start
    /// instant (as a zero-length move would, `Started` and `Finished` at that instant). A waiting
    /// move without an exact start has no start instant yet and is refused with
    /// [`UpdateError::NoStartInstant`]. A paused move is refused with [`UpdateError::Paused`], one
    /// that has ended with [`UpdateError::Finished`], a non-finite `at` with
    /// [`UpdateError::InvalidInstant`]. Every refusal leaves the move unchanged; only a
    /// controller that fails during the cut ends the move ([`UpdateError::Controller`]).
    ///
    /// [`DispatchStatus::total_time`]: crate::DispatchStatus::total_time
    /// [`ControllerError::Unsupported`]: crate::ControllerError::Unsupported
    pub fn truncate(&self, id: MoveId, at: f64) -> Result<(), UpdateError> {
        self.shared.truncate(id, at)
    }
}

impl Drop for Dispatcher {
    fn drop(&mut self) {
        {
            let now = self.shared.clock.now();
            self.shared.lock().shut_down(now);
        }
        self.shared.wake.notify_all();
        if let Some(handle) = self.worker.take() {
            let _ = handle.join();
        }
    }
}
