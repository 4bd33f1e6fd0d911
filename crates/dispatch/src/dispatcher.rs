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
//! segments, and then all members start at the same clock instant.

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::fmt;
use std::ops::{Deref, DerefMut};
use std::sync::mpsc::{self, Receiver, Sender};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError, Weak};
use std::task::Waker;
use std::thread::JoinHandle;
use std::time::Duration;

use crate::clock::{Clock, Participant};
use crate::controller::{ControllerError, DeviceKinematics, MotionController};
use crate::error::{DispatchError, MoveError, UpdateError};
use crate::event::{DispatchEvent, MoveId};
use crate::plan::{expand, AxisPlan, DevicePlan, Expanded, Feed};
use crate::result::{MoveReport, MoveResult, MoveShared, MoveState, MoveStatus};

/// What a replanner is asked when a paused move resumes.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplanRequest {
    /// The paused move.
    pub id: MoveId,
    /// Its device.
    pub device: String,
    /// Where the device stopped, per axis.
    pub position: Vec<f64>,
    /// Clock time of the stop.
    pub paused_at: f64,
    /// Clock time now (the new route starts now).
    pub now: f64,
}

/// Plans the rest of a paused move (§3.1.14 Continue). The dispatcher plans nothing itself: the
/// engine, which knows the target and the scene, supplies one of these at submit.
///
/// The returned axis plans start at the resume instant and are relative to the stop position.
/// Closures `FnMut(&ReplanRequest) -> Result<Vec<AxisPlan>, String>` are replanners.
pub trait Replanner: Send {
    /// A route from `request.position` to the move's target, or why there is none.
    fn replan(&mut self, request: &ReplanRequest) -> Result<Vec<AxisPlan>, String>;
}

impl<F> Replanner for F
where
    F: FnMut(&ReplanRequest) -> Result<Vec<AxisPlan>, String> + Send,
{
    fn replan(&mut self, request: &ReplanRequest) -> Result<Vec<AxisPlan>, String> {
        self(request)
    }
}

/// One device's move as submitted: its plan and, optionally, how to replan it on resume.
pub struct MoveOrder {
    plan: DevicePlan,
    replanner: Option<Box<dyn Replanner>>,
}

impl fmt::Debug for MoveOrder {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("MoveOrder")
            .field("plan", &self.plan)
            .field("replanner", &self.replanner.is_some())
            .finish()
    }
}

impl MoveOrder {
    /// An order without replanner (it can be paused and aborted, not resumed).
    pub fn new(plan: DevicePlan) -> Self {
        Self {
            plan,
            replanner: None,
        }
    }

    /// Attaches the replanner used by [`MoveResult::resume`].
    pub fn with_replanner(mut self, replanner: impl Replanner + 'static) -> Self {
        self.replanner = Some(Box::new(replanner));
        self
    }

    /// The plan.
    pub fn plan(&self) -> &DevicePlan {
        &self.plan
    }
}

impl From<DevicePlan> for MoveOrder {
    fn from(plan: DevicePlan) -> Self {
        Self::new(plan)
    }
}

/// When a group starts.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Start {
    /// As soon as every member device is free and configured.
    #[default]
    Now,
    /// Not before this clock instant (e.g. the time the engine planned against), and otherwise
    /// as for [`Start::Now`].
    At(f64),
}

/// Settings of a [`Dispatcher`].
#[derive(Clone, Debug, PartialEq)]
pub struct DispatcherConfig {
    /// How often to look at a busy controller that cannot say when its status will next change
    /// ([`ControllerStatus::next_change`](crate::ControllerStatus::next_change) is `None`), in
    /// clock time. Simulated controllers always say, so this only matters for hardware drivers.
    /// At least 1 ms is used.
    pub poll_interval: Duration,
}

impl Default for DispatcherConfig {
    fn default() -> Self {
        Self {
            poll_interval: Duration::from_millis(10),
        }
    }
}

struct Device {
    controller: Box<dyn MotionController>,
    kinematics: DeviceKinematics,
    capacity: usize,
    /// The move that has the device (running or paused).
    owner: Option<MoveId>,
}

struct Member {
    shared: Arc<MoveShared>,
    expanded: Expanded,
    replanner: Option<Box<dyn Replanner>>,
}

struct WaitingGroup {
    start: Start,
    members: Vec<Member>,
}

#[derive(Default)]
struct AxisFeed {
    /// Controller segments not sent yet.
    to_send: VecDeque<Feed>,
    /// Plan index of every sent, unfinished segment, oldest first.
    sent: VecDeque<Option<usize>>,
}

enum Phase {
    Running,
    Paused { time: f64, position: Vec<f64> },
    Replanning,
}

struct Active {
    shared: Arc<MoveShared>,
    replanner: Option<Box<dyn Replanner>>,
    phase: Phase,
    feeds: Vec<AxisFeed>,
    first_start: f64,
    run_start: f64,
    /// Duration of the running plan; while paused, what was left of it.
    run_duration: f64,
    /// Motion seconds done before the running plan started.
    done_before: f64,
}

impl Active {
    fn time_done(&self, now: f64) -> f64 {
        match self.phase {
            Phase::Running => {
                self.done_before + (now - self.run_start).clamp(0.0, self.run_duration)
            }
            Phase::Paused { .. } | Phase::Replanning => self.done_before,
        }
    }

    fn total_time(&self) -> f64 {
        self.done_before + self.run_duration
    }
}

fn feeds_of(expanded: Expanded) -> Vec<AxisFeed> {
    expanded
        .feeds
        .into_iter()
        .map(|to_send| AxisFeed {
            to_send,
            sent: VecDeque::new(),
        })
        .collect()
}

/// Sends segments until every axis queue is full or has nothing left to send; whether any was sent.
fn fill(device: &mut Device, feeds: &mut [AxisFeed]) -> Result<bool, ControllerError> {
    let mut sent_any = false;
    for (axis, feed) in feeds.iter_mut().enumerate() {
        while feed.sent.len() < device.capacity {
            let Some(next) = feed.to_send.front().copied() else {
                break;
            };
            device.controller.queue(axis, next.segment)?;
            feed.to_send.pop_front();
            feed.sent.push_back(next.plan_index);
            sent_any = true;
        }
    }
    Ok(sent_any)
}

#[derive(Default)]
struct State {
    devices: BTreeMap<String, Device>,
    waiting: Vec<WaitingGroup>,
    active: BTreeMap<MoveId, Active>,
    subscribers: Vec<Sender<DispatchEvent>>,
    next_id: u64,
    shut_down: bool,
    /// Wakers of resolved futures, woken once the state lock is released.
    wakers: Vec<Waker>,
}

/// How a move is ended from outside.
enum Ending {
    Abort,
    Interrupt(String),
}

impl State {
    fn emit(&mut self, event: DispatchEvent) {
        self.subscribers.retain(|s| s.send(event.clone()).is_ok());
    }

    fn device_position(&mut self, device: &str) -> Vec<f64> {
        self.devices
            .get_mut(device)
            .map(|d| d.controller.status().position)
            .unwrap_or_default()
    }

    /// Brings everything up to `now`: starts due groups, feeds controllers, resolves ended moves.
    fn process(&mut self, now: f64) {
        if self.shut_down {
            return;
        }
        // A move that ends frees its device for a waiting group, which may end at once (a plan
        // of zero-length segments); a few rounds settle every chain of that kind.
        for _ in 0..1024 {
            let started = self.start_waiting(now);
            let ended = self.advance_active(now);
            if !started && !ended {
                break;
            }
        }
    }

    fn start_waiting(&mut self, now: f64) -> bool {
        let mut claimed: BTreeSet<String> = BTreeSet::new();
        let mut started = false;
        let mut i = 0;
        while i < self.waiting.len() {
            let group = &self.waiting[i];
            let due = match group.start {
                Start::Now => true,
                Start::At(t) => t <= now,
            };
            let free = group.members.iter().all(|m| {
                !claimed.contains(&m.shared.device)
                    && self
                        .devices
                        .get(&m.shared.device)
                        .is_some_and(|d| d.owner.is_none())
            });
            if due && free {
                let group = self.waiting.remove(i);
                self.launch(group, now);
                started = true;
            } else {
                claimed.extend(group.members.iter().map(|m| m.shared.device.clone()));
                i += 1;
            }
        }
        started
    }

    /// Configures every member (first segments queued), then starts all at the same instant.
    fn launch(&mut self, group: WaitingGroup, now: f64) {
        struct Configured {
            shared: Arc<MoveShared>,
            replanner: Option<Box<dyn Replanner>>,
            duration: f64,
            feeds: Vec<AxisFeed>,
        }
        let mut failure: Option<(String, ControllerError)> = None;
        let mut configured = Vec::with_capacity(group.members.len());
        for Member {
            shared,
            expanded,
            replanner,
        } in group.members
        {
            let duration = expanded.duration;
            let mut feeds = feeds_of(expanded);
            if failure.is_none() {
                if let Some(device) = self.devices.get_mut(&shared.device) {
                    if let Err(e) = fill(device, &mut feeds) {
                        failure = Some((shared.device.clone(), e));
                    }
                }
            }
            configured.push(Configured {
                shared,
                replanner,
                duration,
                feeds,
            });
        }
        if failure.is_none() {
            // Every controller has accepted its first segments: start them all at `now`.
            for member in &configured {
                if let Some(device) = self.devices.get_mut(&member.shared.device) {
                    if let Err(e) = device.controller.start(now) {
                        failure = Some((member.shared.device.clone(), e));
                        break;
                    }
                }
            }
        }
        if let Some((failed_device, source)) = failure {
            for member in configured {
                let device = member.shared.device.clone();
                let position = match self.devices.get_mut(&device) {
                    Some(d) => {
                        let _ = d.controller.stop();
                        d.controller.status().position
                    }
                    None => Vec::new(),
                };
                let error = if device == failed_device {
                    MoveError::ControllerRejected {
                        device,
                        source: source.clone(),
                    }
                } else {
                    MoveError::GroupMemberFailed {
                        device,
                        failed_device: failed_device.clone(),
                    }
                };
                let status = MoveStatus {
                    state: MoveState::Failed,
                    position,
                    time_done: 0.0,
                    total_time: member.duration,
                };
                self.resolve_failure(&member.shared, error, status, now);
            }
            return;
        }
        for member in configured {
            let id = member.shared.id;
            let device = member.shared.device.clone();
            if let Some(d) = self.devices.get_mut(&device) {
                d.owner = Some(id);
            }
            self.active.insert(
                id,
                Active {
                    shared: member.shared,
                    replanner: member.replanner,
                    phase: Phase::Running,
                    feeds: member.feeds,
                    first_start: now,
                    run_start: now,
                    run_duration: member.duration,
                    done_before: 0.0,
                },
            );
            self.emit(DispatchEvent::Started {
                id,
                device,
                time: now,
            });
        }
    }

    fn resolve_failure(
        &mut self,
        shared: &MoveShared,
        error: MoveError,
        status: MoveStatus,
        now: f64,
    ) {
        let event = match &error {
            MoveError::ControllerFault { fault, .. } => DispatchEvent::Faulted {
                id: shared.id,
                device: shared.device.clone(),
                fault: fault.clone(),
            },
            other => DispatchEvent::Failed {
                id: shared.id,
                device: shared.device.clone(),
                time: now,
                reason: other.to_string(),
            },
        };
        if let Some(waker) = shared.resolve(Err(error), status) {
            self.wakers.extend(waker);
            self.emit(event);
        }
    }

    /// Removes a running or paused move, stops its device and resolves it with `error`.
    fn fail_active(&mut self, id: MoveId, now: f64, error: impl FnOnce(Vec<f64>) -> MoveError) {
        let Some(active) = self.active.remove(&id) else {
            return;
        };
        let time_done = active.time_done(now);
        let total_time = active.total_time();
        let position = match self.devices.get_mut(&active.shared.device) {
            Some(d) => {
                d.owner = None;
                let _ = d.controller.stop();
                d.controller.status().position
            }
            None => Vec::new(),
        };
        let status = MoveStatus {
            state: MoveState::Failed,
            position: position.clone(),
            time_done,
            total_time,
        };
        self.resolve_failure(&active.shared, error(position), status, now);
    }

    /// A controller refused a move update: the move ends with the refusal.
    fn refused(
        &mut self,
        id: MoveId,
        now: f64,
        device: String,
        source: ControllerError,
    ) -> UpdateError {
        let (d, s) = (device.clone(), source.clone());
        self.fail_active(id, now, |_| MoveError::ControllerRejected {
            device: d,
            source: s,
        });
        UpdateError::Controller { device, source }
    }

    /// Feeds running moves and resolves those that ended; whether any ended.
    fn advance_active(&mut self, now: f64) -> bool {
        let ids: Vec<MoveId> = self
            .active
            .iter()
            .filter(|(_, a)| matches!(a.phase, Phase::Running))
            .map(|(id, _)| *id)
            .collect();
        let mut ended = false;
        for id in ids {
            ended |= self.advance_one(id, now);
        }
        ended
    }

    fn advance_one(&mut self, id: MoveId, now: f64) -> bool {
        let Some(active) = self.active.get_mut(&id) else {
            return false;
        };
        let device_name = active.shared.device.clone();
        let Some(device) = self.devices.get_mut(&device_name) else {
            return false;
        };
        let mut events = Vec::new();
        let mut fault = None;
        let mut rejected = None;
        // Zero-length segments finish the instant they are queued, so look again after feeding.
        for _ in 0..1024 {
            let status = device.controller.status();
            if let Some(f) = status.fault {
                fault = Some(f);
                break;
            }
            for (axis, feed) in active.feeds.iter_mut().enumerate() {
                let unfinished = status.unfinished.get(axis).copied().unwrap_or(0);
                let done = feed.sent.len().saturating_sub(unfinished);
                for index in feed.sent.drain(..done).flatten() {
                    events.push(DispatchEvent::SegmentDone {
                        id,
                        device: device_name.clone(),
                        axis,
                        index,
                        time: now,
                    });
                }
            }
            match fill(device, &mut active.feeds) {
                Ok(true) => continue,
                Ok(false) => break,
                Err(e) => {
                    rejected = Some(e);
                    break;
                }
            }
        }
        let finished = fault.is_none()
            && rejected.is_none()
            && active
                .feeds
                .iter()
                .all(|f| f.to_send.is_empty() && f.sent.is_empty());
        for e in events {
            self.emit(e);
        }
        if let Some(fault) = fault {
            let time = fault.time;
            let device = device_name.clone();
            self.fail_active(id, now, |position| MoveError::ControllerFault {
                device,
                time,
                position,
                fault,
            });
            return true;
        }
        if let Some(source) = rejected {
            let device = device_name.clone();
            self.fail_active(id, now, |_| MoveError::ControllerRejected {
                device,
                source,
            });
            return true;
        }
        if !finished {
            return false;
        }
        let Some(active) = self.active.remove(&id) else {
            return false;
        };
        let position = match self.devices.get_mut(&device_name) {
            Some(d) => {
                d.owner = None;
                // Back to the stopped state, so the next move's segments wait for its start.
                let _ = d.controller.stop();
                d.controller.status().position
            }
            None => Vec::new(),
        };
        let total = active.total_time();
        let report = MoveReport {
            id,
            device: device_name.clone(),
            started: active.first_start,
            finished: now,
            position: position.clone(),
        };
        let status = MoveStatus {
            state: MoveState::Finished,
            position: position.clone(),
            time_done: total,
            total_time: total,
        };
        if let Some(waker) = active.shared.resolve(Ok(report), status) {
            self.wakers.extend(waker);
            self.emit(DispatchEvent::Finished {
                id,
                device: device_name,
                time: now,
                position,
            });
        }
        true
    }

    /// The earliest instant after `now` at which something will change by itself.
    fn next_deadline(&mut self, now: f64, poll: f64) -> Option<f64> {
        if self.shut_down {
            return None;
        }
        let mut best: Option<f64> = None;
        let mut offer = |t: f64| {
            if t > now && best.is_none_or(|b| t < b) {
                best = Some(t);
            }
        };
        for active in self.active.values() {
            if !matches!(active.phase, Phase::Running) {
                continue;
            }
            if let Some(d) = self.devices.get_mut(&active.shared.device) {
                let status = d.controller.status();
                match status.next_change {
                    Some(t) if t > now => offer(t),
                    _ => offer(now + poll),
                }
            }
        }
        for group in &self.waiting {
            if let Start::At(t) = group.start {
                offer(t);
            }
        }
        best
    }

    fn status_of(&mut self, id: MoveId, now: f64) -> Option<MoveStatus> {
        if let Some(active) = self.active.get(&id) {
            let (state, position) = match &active.phase {
                Phase::Paused { position, .. } => (MoveState::Paused, position.clone()),
                Phase::Replanning => (MoveState::Paused, Vec::new()),
                Phase::Running => (MoveState::Running, Vec::new()),
            };
            let time_done = active.time_done(now);
            let total_time = active.total_time();
            let device = active.shared.device.clone();
            let position = if position.is_empty() {
                self.device_position(&device)
            } else {
                position
            };
            return Some(MoveStatus {
                state,
                position,
                time_done,
                total_time,
            });
        }
        let (device, total_time) = self.waiting.iter().flat_map(|g| &g.members).find_map(|m| {
            (m.shared.id == id).then(|| (m.shared.device.clone(), m.expanded.duration))
        })?;
        Some(MoveStatus {
            state: MoveState::Waiting,
            position: self.device_position(&device),
            time_done: 0.0,
            total_time,
        })
    }

    fn end_move(
        &mut self,
        id: MoveId,
        device: &str,
        ending: Ending,
        now: f64,
    ) -> Result<(), UpdateError> {
        let make = |position: Vec<f64>| match &ending {
            Ending::Abort => MoveError::Aborted {
                device: device.to_string(),
                time: now,
                position,
            },
            Ending::Interrupt(reason) => MoveError::PausedByEngine {
                device: device.to_string(),
                time: now,
                position,
                reason: reason.clone(),
            },
        };
        if self.active.contains_key(&id) {
            self.fail_active(id, now, make);
            return Ok(());
        }
        for gi in 0..self.waiting.len() {
            if let Some(mi) = self.waiting[gi]
                .members
                .iter()
                .position(|m| m.shared.id == id)
            {
                let member = self.waiting[gi].members.remove(mi);
                if self.waiting[gi].members.is_empty() {
                    self.waiting.remove(gi);
                }
                let position = self.device_position(device);
                let status = MoveStatus {
                    state: MoveState::Failed,
                    position: position.clone(),
                    time_done: 0.0,
                    total_time: member.expanded.duration,
                };
                self.resolve_failure(&member.shared, make(position), status, now);
                return Ok(());
            }
        }
        Err(UpdateError::Finished {
            device: device.to_string(),
        })
    }
}

/// The state lock; on release it wakes the futures resolved while it was held.
struct Locked<'a>(Option<MutexGuard<'a, State>>);

impl Deref for Locked<'_> {
    type Target = State;
    fn deref(&self) -> &State {
        self.0
            .as_deref()
            .unwrap_or_else(|| unreachable!("guard present until drop"))
    }
}

impl DerefMut for Locked<'_> {
    fn deref_mut(&mut self) -> &mut State {
        self.0
            .as_deref_mut()
            .unwrap_or_else(|| unreachable!("guard present until drop"))
    }
}

impl Drop for Locked<'_> {
    fn drop(&mut self) {
        if let Some(mut guard) = self.0.take() {
            let wakers = std::mem::take(&mut guard.wakers);
            drop(guard);
            wakers.into_iter().for_each(Waker::wake);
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
        Locked(Some(self.lock_raw()))
    }

    /// Locks the state brought up to the present instant.
    fn lock_now(&self) -> (Locked<'_>, f64) {
        let mut st = self.lock();
        let now = self.clock.now();
        st.process(now);
        (st, now)
    }

    pub(crate) fn status_of(&self, id: MoveId) -> Option<MoveStatus> {
        let (mut st, now) = self.lock_now();
        st.status_of(id, now)
    }

    fn not_active_error(st: &State, id: MoveId, device: &str) -> UpdateError {
        let waiting = st
            .waiting
            .iter()
            .flat_map(|g| &g.members)
            .any(|m| m.shared.id == id);
        if waiting {
            UpdateError::NotStarted {
                device: device.to_string(),
            }
        } else {
            UpdateError::Finished {
                device: device.to_string(),
            }
        }
    }

    fn device_of(st: &State, id: MoveId) -> Option<String> {
        st.active
            .get(&id)
            .map(|a| a.shared.device.clone())
            .or_else(|| {
                st.waiting
                    .iter()
                    .flat_map(|g| &g.members)
                    .find(|m| m.shared.id == id)
                    .map(|m| m.shared.device.clone())
            })
    }

    pub(crate) fn end_move(
        &self,
        id: MoveId,
        known_device: Option<&str>,
        reason: Option<String>,
    ) -> Result<(), UpdateError> {
        let (mut st, now) = self.lock_now();
        let Some(device) = Self::device_of(&st, id) else {
            return Err(UpdateError::Finished {
                device: known_device.map_or_else(|| id.to_string(), str::to_string),
            });
        };
        let ending = match reason {
            None => Ending::Abort,
            Some(r) => Ending::Interrupt(r),
        };
        let result = st.end_move(id, &device, ending, now);
        st.process(now);
        drop(st);
        self.wake.notify_all();
        result
    }

    pub(crate) fn pause(&self, id: MoveId) -> Result<(), UpdateError> {
        let (mut st, now) = self.lock_now();
        let st = &mut *st;
        let Some(active) = st.active.get_mut(&id) else {
            let device = Self::device_of(st, id).unwrap_or_default();
            return Err(Self::not_active_error(st, id, &device));
        };
        if !matches!(active.phase, Phase::Running) {
            return Ok(());
        }
        let device_name = active.shared.device.clone();
        let Some(device) = st.devices.get_mut(&device_name) else {
            return Err(UpdateError::Finished {
                device: device_name,
            });
        };
        if let Err(source) = device.controller.stop() {
            return Err(st.refused(id, now, device_name, source));
        }
        let position = device.controller.status().position;
        let elapsed = (now - active.run_start).clamp(0.0, active.run_duration);
        active.done_before += elapsed;
        active.run_duration -= elapsed;
        active.phase = Phase::Paused {
            time: now,
            position: position.clone(),
        };
        for feed in &mut active.feeds {
            feed.to_send.clear();
            feed.sent.clear();
        }
        st.emit(DispatchEvent::Paused {
            id,
            device: device_name,
            time: now,
            position,
        });
        self.wake.notify_all();
        Ok(())
    }

    pub(crate) fn resume(&self, id: MoveId) -> Result<(), UpdateError> {
        // Take the replanner out under the lock, run it without the lock (it may take a while and
        // may ask the dispatcher for positions), then apply its plan under the lock again.
        let (mut replanner, request) = {
            let (mut st, now) = self.lock_now();
            let st = &mut *st;
            let Some(active) = st.active.get_mut(&id) else {
                let device = Self::device_of(st, id).unwrap_or_default();
                return Err(Self::not_active_error(st, id, &device));
            };
            let device = active.shared.device.clone();
            let (paused_at, position) = match &active.phase {
                Phase::Paused { time, position } => (*time, position.clone()),
                Phase::Running => return Err(UpdateError::NotPaused { device }),
                Phase::Replanning => return Err(UpdateError::ReplanInProgress { device }),
            };
            let Some(replanner) = active.replanner.take() else {
                return Err(UpdateError::NoReplanner { device });
            };
            active.phase = Phase::Replanning;
            let request = ReplanRequest {
                id,
                device,
                position,
                paused_at,
                now,
            };
            (replanner, request)
        };
        let planned = replanner.replan(&request);

        let (mut st, now) = self.lock_now();
        let st = &mut *st;
        let device_name = request.device.clone();
        let Some(active) = st.active.get_mut(&id) else {
            // Aborted while replanning.
            return Err(UpdateError::Finished {
                device: device_name,
            });
        };
        active.replanner = Some(replanner);
        let fail = |st: &mut State, reason: String| {
            let device = device_name.clone();
            let r = reason.clone();
            st.fail_active(id, now, |_| MoveError::ReplanFailed { device, reason: r });
            Err(UpdateError::ReplanFailed {
                device: device_name.clone(),
                reason,
            })
        };
        let axes = match planned {
            Ok(axes) => axes,
            Err(reason) => return fail(st, reason),
        };
        if axes.iter().all(|a| a.segments.is_empty()) {
            // Nothing left to do: the device stopped at its target.
            active.phase = Phase::Running;
            active.run_duration = 0.0;
            active.run_start = now;
            st.process(now);
            self.wake.notify_all();
            return Ok(());
        }
        let Some(device) = st.devices.get_mut(&device_name) else {
            return Err(UpdateError::Finished {
                device: device_name,
            });
        };
        let plan = DevicePlan {
            device: device_name.clone(),
            axes,
        };
        let expanded = match expand(&plan, &device.kinematics) {
            Ok(e) => e,
            Err(e) => return fail(st, format!("the replanned route is invalid: {e}")),
        };
        let duration = expanded.duration;
        let mut feeds = feeds_of(expanded);
        let started = fill(device, &mut feeds).and_then(|_| device.controller.start(now));
        if let Err(source) = started {
            return Err(st.refused(id, now, device_name, source));
        }
        active.feeds = feeds;
        active.phase = Phase::Running;
        active.run_start = now;
        active.run_duration = duration;
        st.emit(DispatchEvent::Resumed {
            id,
            device: device_name,
            time: now,
        });
        st.process(now);
        self.wake.notify_all();
        Ok(())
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
        if st.shut_down {
            return;
        }
        let now = shared.clock.now();
        st.process(now);
        if !st.wakers.is_empty() {
            // Wake resolved futures without the lock, then look again: whatever changed
            // meanwhile is processed before the next sleep, so no notification is lost.
            let wakers = std::mem::take(&mut st.wakers);
            drop(st);
            wakers.into_iter().for_each(Waker::wake);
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
/// Dropping the dispatcher stops every device that is still moving and resolves the unfinished
/// moves with [`MoveError::DispatcherStopped`].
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
        let mut st = self.shared.lock();
        if st.devices.contains_key(&name) {
            return Err(DispatchError::DuplicateDevice { device: name });
        }
        let capacity = controller.queue_capacity().max(1);
        st.devices.insert(
            name,
            Device {
                controller: Box::new(controller),
                kinematics,
                capacity,
                owner: None,
            },
        );
        Ok(())
    }

    /// Names of all devices, sorted.
    pub fn devices(&self) -> Vec<String> {
        self.shared.lock().devices.keys().cloned().collect()
    }

    /// Kinematics of a device.
    pub fn kinematics(&self, device: &str) -> Result<DeviceKinematics, DispatchError> {
        self.shared
            .lock()
            .devices
            .get(device)
            .map(|d| d.kinematics.clone())
            .ok_or_else(|| DispatchError::UnknownDevice {
                device: device.to_string(),
            })
    }

    /// Current position of a device, per axis.
    pub fn position(&self, device: &str) -> Result<Vec<f64>, DispatchError> {
        let (mut st, _) = self.shared.lock_now();
        match st.devices.get_mut(device) {
            Some(d) => Ok(d.controller.status().position),
            None => Err(DispatchError::UnknownDevice {
                device: device.to_string(),
            }),
        }
    }

    /// Whether no move is running, paused or waiting.
    pub fn is_idle(&self) -> bool {
        let (st, _) = self.shared.lock_now();
        st.active.is_empty() && st.waiting.is_empty()
    }

    /// A live feed of [`DispatchEvent`]s from now on (one channel per subscriber; a dropped
    /// receiver unsubscribes).
    pub fn subscribe(&self) -> Receiver<DispatchEvent> {
        let (tx, rx) = mpsc::channel();
        self.shared.lock().subscribers.push(tx);
        rx
    }

    /// Submits one device's move; it starts as soon as its device is free.
    pub fn submit(&self, order: impl Into<MoveOrder>) -> Result<MoveResult, DispatchError> {
        let mut results = self.submit_group(vec![order.into()], Start::Now)?;
        results.pop().ok_or(DispatchError::EmptyGroup)
    }

    /// Submits the moves of one request together (§3.1.14 Synchronization): every plan is checked
    /// first (an error refuses the whole group), then the group waits until every device is free
    /// and `start` has come, every controller is given its first segments, and only when all have
    /// accepted them do all devices start, at the same clock instant. If a controller refuses, no
    /// device of the group moves and every member resolves with an error.
    pub fn submit_group(
        &self,
        orders: Vec<MoveOrder>,
        start: Start,
    ) -> Result<Vec<MoveResult>, DispatchError> {
        if orders.is_empty() {
            return Err(DispatchError::EmptyGroup);
        }
        if let Start::At(at) = start {
            if !at.is_finite() {
                return Err(DispatchError::InvalidStartInstant { at });
            }
        }
        let (mut st, now) = self.shared.lock_now();
        let mut seen = BTreeSet::new();
        let mut checked = Vec::with_capacity(orders.len());
        for order in orders {
            let name = order.plan.device.clone();
            let device = st
                .devices
                .get(&name)
                .ok_or_else(|| DispatchError::UnknownDevice {
                    device: name.clone(),
                })?;
            if !seen.insert(name.clone()) {
                return Err(DispatchError::DeviceTwiceInGroup { device: name });
            }
            let expanded = expand(&order.plan, &device.kinematics)?;
            checked.push((order, expanded));
        }
        let mut members = Vec::with_capacity(checked.len());
        let mut results = Vec::with_capacity(checked.len());
        for (order, expanded) in checked {
            let id = MoveId(st.next_id);
            st.next_id += 1;
            let shared = Arc::new(MoveShared::new(id, order.plan.device));
            results.push(MoveResult {
                shared: Arc::clone(&shared),
                dispatcher: Arc::clone(&self.shared),
            });
            members.push(Member {
                shared,
                expanded,
                replanner: order.replanner,
            });
        }
        st.waiting.push(WaitingGroup { start, members });
        st.process(now);
        drop(st);
        self.shared.wake.notify_all();
        Ok(results)
    }

    /// Stops a move on the engine's behalf (e.g. an object changed and the committed motion would
    /// now collide): the device stops where it is and the move resolves with
    /// [`MoveError::PausedByEngine`] carrying `reason`, so its caller learns why.
    pub fn interrupt(&self, id: MoveId, reason: impl Into<String>) -> Result<(), UpdateError> {
        self.shared.end_move(id, None, Some(reason.into()))
    }
}

impl Drop for Dispatcher {
    fn drop(&mut self) {
        {
            let mut st = self.shared.lock();
            let now = self.shared.clock.now();
            st.process(now);
            let ids: Vec<MoveId> = st.active.keys().copied().collect();
            for id in ids {
                if let Some(device) = st.active.get(&id).map(|a| a.shared.device.clone()) {
                    st.fail_active(id, now, |_| MoveError::DispatcherStopped { device });
                }
            }
            let waiting = std::mem::take(&mut st.waiting);
            for member in waiting.into_iter().flat_map(|g| g.members) {
                let device = member.shared.device.clone();
                let status = MoveStatus {
                    state: MoveState::Failed,
                    position: st.device_position(&device),
                    time_done: 0.0,
                    total_time: member.expanded.duration,
                };
                st.resolve_failure(
                    &member.shared,
                    MoveError::DispatcherStopped { device },
                    status,
                    now,
                );
            }
            st.shut_down = true;
        }
        self.shared.wake.notify_all();
        if let Some(handle) = self.worker.take() {
            let _ = handle.join();
        }
    }
}
