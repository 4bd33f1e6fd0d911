//! The dispatcher's state machine: devices, waiting groups, running and paused moves, and the
//! one function (`State::process`) that brings them up to an instant.
//!
//! Nothing here locks, sleeps or spawns: the caller (`dispatcher.rs`) holds the lock and says what
//! time it is. That keeps every transition — start a group, feed a queue, retire segments, pause,
//! resume, fail — testable on a virtual clock and identical on a real one.

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::sync::mpsc::Sender;
use std::sync::Arc;
use std::task::Waker;

use crate::controller::{ControllerError, DeviceKinematics, MotionController};
use crate::error::{DispatchError, MoveError, UpdateError};
use crate::event::{DispatchEvent, MoveId};
use crate::order::{MoveOrder, ReplanRequest, Replanner, Start};
use crate::plan::{expand, AxisPlan, DevicePlan, Expanded, Feed};
use crate::result::{MoveReport, MoveShared, MoveState, MoveStatus};

pub(crate) struct Device {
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
pub(crate) struct State {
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
    pub(crate) fn process(&mut self, now: f64) {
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
    pub(crate) fn next_deadline(&mut self, now: f64, poll: f64) -> Option<f64> {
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

    pub(crate) fn status_of(&mut self, id: MoveId, now: f64) -> Option<MoveStatus> {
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

impl State {
    fn not_active_error(&self, id: MoveId) -> UpdateError {
        let device = self.device_of(id).unwrap_or_else(|| id.to_string());
        let waiting = self
            .waiting
            .iter()
            .flat_map(|g| &g.members)
            .any(|m| m.shared.id == id);
        if waiting {
            UpdateError::NotStarted { device }
        } else {
            UpdateError::Finished { device }
        }
    }

    fn device_of(&self, id: MoveId) -> Option<String> {
        self.active
            .get(&id)
            .map(|a| a.shared.device.clone())
            .or_else(|| {
                self.waiting
                    .iter()
                    .flat_map(|g| &g.members)
                    .find(|m| m.shared.id == id)
                    .map(|m| m.shared.device.clone())
            })
    }

    /// Abort (`reason` `None`) or engine interrupt of a move, waiting, running or paused.
    pub(crate) fn end(
        &mut self,
        id: MoveId,
        known_device: Option<&str>,
        reason: Option<String>,
        now: f64,
    ) -> Result<(), UpdateError> {
        let Some(device) = self.device_of(id) else {
            return Err(UpdateError::Finished {
                device: known_device.map_or_else(|| id.to_string(), str::to_string),
            });
        };
        let ending = match reason {
            None => Ending::Abort,
            Some(r) => Ending::Interrupt(r),
        };
        let result = self.end_move(id, &device, ending, now);
        self.process(now);
        result
    }

    /// Stops a running move and keeps it, with its target, until resumed or aborted.
    pub(crate) fn pause(&mut self, id: MoveId, now: f64) -> Result<(), UpdateError> {
        let Some(active) = self.active.get_mut(&id) else {
            return Err(self.not_active_error(id));
        };
        if !matches!(active.phase, Phase::Running) {
            return Ok(());
        }
        let device_name = active.shared.device.clone();
        let Some(device) = self.devices.get_mut(&device_name) else {
            return Err(UpdateError::Finished {
                device: device_name,
            });
        };
        if let Err(source) = device.controller.stop() {
            return Err(self.refused(id, now, device_name, source));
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
        self.emit(DispatchEvent::Paused {
            id,
            device: device_name,
            time: now,
            position,
        });
        Ok(())
    }

    /// First half of a resume: takes the replanner out and marks the move as replanning.
    pub(crate) fn begin_resume(
        &mut self,
        id: MoveId,
        now: f64,
    ) -> Result<(Box<dyn Replanner>, ReplanRequest), UpdateError> {
        let Some(active) = self.active.get_mut(&id) else {
            return Err(self.not_active_error(id));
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
        Ok((replanner, request))
    }

    /// Second half of a resume: runs the replanned route from `now` (or ends the move).
    pub(crate) fn finish_resume(
        &mut self,
        request: &ReplanRequest,
        replanner: Box<dyn Replanner>,
        planned: Result<Vec<AxisPlan>, String>,
        now: f64,
    ) -> Result<(), UpdateError> {
        let id = request.id;
        let device_name = request.device.clone();
        let Some(active) = self.active.get_mut(&id) else {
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
            Err(reason) => return fail(self, reason),
        };
        if axes.iter().all(|a| a.segments.is_empty()) {
            // Nothing left to do: the device stopped at its target.
            active.phase = Phase::Running;
            active.run_duration = 0.0;
            active.run_start = now;
            self.process(now);
            return Ok(());
        }
        let Some(device) = self.devices.get_mut(&device_name) else {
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
            Err(e) => return fail(self, format!("the replanned route is invalid: {e}")),
        };
        let duration = expanded.duration;
        let mut feeds = feeds_of(expanded);
        let started = fill(device, &mut feeds).and_then(|_| device.controller.start(now));
        if let Err(source) = started {
            return Err(self.refused(id, now, device_name, source));
        }
        active.feeds = feeds;
        active.phase = Phase::Running;
        active.run_start = now;
        active.run_duration = duration;
        self.emit(DispatchEvent::Resumed {
            id,
            device: device_name,
            time: now,
        });
        self.process(now);
        Ok(())
    }

    pub(crate) fn add_device(
        &mut self,
        name: String,
        controller: Box<dyn MotionController>,
        kinematics: DeviceKinematics,
    ) -> Result<(), DispatchError> {
        if self.devices.contains_key(&name) {
            return Err(DispatchError::DuplicateDevice { device: name });
        }
        let capacity = controller.queue_capacity().max(1);
        self.devices.insert(
            name,
            Device {
                controller,
                kinematics,
                capacity,
                owner: None,
            },
        );
        Ok(())
    }

    pub(crate) fn device_names(&self) -> Vec<String> {
        self.devices.keys().cloned().collect()
    }

    pub(crate) fn kinematics(&self, device: &str) -> Result<DeviceKinematics, DispatchError> {
        self.devices
            .get(device)
            .map(|d| d.kinematics.clone())
            .ok_or_else(|| DispatchError::UnknownDevice {
                device: device.to_string(),
            })
    }

    pub(crate) fn position(&mut self, device: &str) -> Result<Vec<f64>, DispatchError> {
        match self.devices.get_mut(device) {
            Some(d) => Ok(d.controller.status().position),
            None => Err(DispatchError::UnknownDevice {
                device: device.to_string(),
            }),
        }
    }

    pub(crate) fn is_idle(&self) -> bool {
        self.active.is_empty() && self.waiting.is_empty()
    }

    pub(crate) fn subscribe(&mut self, subscriber: Sender<DispatchEvent>) {
        self.subscribers.push(subscriber);
    }

    pub(crate) fn is_shut_down(&self) -> bool {
        self.shut_down
    }

    /// Wakers of futures resolved since the last call, to wake once the lock is released.
    pub(crate) fn take_wakers(&mut self) -> Vec<Waker> {
        std::mem::take(&mut self.wakers)
    }

    /// Checks every order of a group (an error refuses all of them) and queues the group.
    pub(crate) fn enqueue(
        &mut self,
        orders: Vec<MoveOrder>,
        start: Start,
        now: f64,
    ) -> Result<Vec<Arc<MoveShared>>, DispatchError> {
        let mut seen = BTreeSet::new();
        let mut checked = Vec::with_capacity(orders.len());
        for order in orders {
            let name = order.plan.device.clone();
            let device = self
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
        for (order, expanded) in checked {
            let id = MoveId(self.next_id);
            self.next_id += 1;
            members.push(Member {
                shared: Arc::new(MoveShared::new(id, order.plan.device)),
                expanded,
                replanner: order.replanner,
            });
        }
        let moves = members.iter().map(|m| Arc::clone(&m.shared)).collect();
        for m in &members {
            self.emit(DispatchEvent::Submitted {
                id: m.shared.id,
                device: m.shared.device.clone(),
                time: now,
            });
        }
        self.waiting.push(WaitingGroup { start, members });
        self.process(now);
        Ok(moves)
    }

    /// Stops every device that is still moving and resolves every unfinished move.
    pub(crate) fn shut_down(&mut self, now: f64) {
        self.process(now);
        let ids: Vec<MoveId> = self.active.keys().copied().collect();
        for id in ids {
            if let Some(device) = self.active.get(&id).map(|a| a.shared.device.clone()) {
                self.fail_active(id, now, |_| MoveError::DispatcherStopped { device });
            }
        }
        let waiting = std::mem::take(&mut self.waiting);
        for member in waiting.into_iter().flat_map(|g| g.members) {
            let device = member.shared.device.clone();
            let status = MoveStatus {
                state: MoveState::Failed,
                position: self.device_position(&device),
                time_done: 0.0,
                total_time: member.expanded.duration,
            };
            self.resolve_failure(
                &member.shared,
                MoveError::DispatcherStopped { device },
                status,
                now,
            );
        }
        self.shut_down = true;
    }
}
