//! The dispatcher's state machine: devices, waiting groups, running and paused moves, and the
//! one function (`State::process`) that brings them up to an instant.
//!
//! Nothing here locks, sleeps or spawns: the caller (`dispatcher.rs`) holds the lock and says what
//! time it is. That keeps every transition — start a group, feed a queue, retire segments, pause,
//! resume, extend, truncate, fail — testable on a virtual clock and identical on a real one.
//! Events are sent to channel subscribers at once and collected in an outbox for the observers,
//! which `dispatcher.rs` delivers once the lock is released.

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::sync::mpsc::Sender;
use std::sync::{Arc, Weak};
use std::task::Waker;

use crate::controller::{ControllerError, ControllerStatus, DeviceKinematics, MotionController};
use crate::error::{DispatchError, MoveError, UpdateError};
use crate::event::{DispatchEvent, DispatchObserver, FailCause, MoveId};
use crate::order::{MoveOrder, ReplanRequest, Replanner, Start};
use crate::plan::{
    expand, extend_tracks, joint_tolerance, plan_cut, AppendError, AxisPlan, CutInside, CutNeed,
    DevicePlan, Expanded, Track, START_TOLERANCE,
};
use crate::result::{DispatchState, DispatchStatus, MoveReport, MoveShared};

pub(crate) struct Device {
    controller: Box<dyn MotionController>,
    kinematics: DeviceKinematics,
    capacity: usize,
    /// The move that has the device (running, paused, or launched ahead of its exact start).
    owner: Option<MoveId>,
}

impl Device {
    /// The instant the device will be at rest, if it still brakes after `now`.
    fn braking_until(&mut self, now: f64) -> Option<f64> {
        self.controller
            .status()
            .braking_until
            .filter(|&until| until > now)
    }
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

enum Phase {
    Running,
    /// Stopped by a pause; `time` is the instant the device began to brake.
    Paused {
        time: f64,
    },
    Replanning,
}

struct Active {
    shared: Arc<MoveShared>,
    replanner: Option<Box<dyn Replanner>>,
    phase: Phase,
    tracks: Vec<Track>,
    first_start: f64,
    /// Start of the running route (the move's start, or its last resume).
    run_start: f64,
    /// Duration of the running route; while paused, what was left of it.
    run_duration: f64,
    /// Motion seconds done before the running route started.
    done_before: f64,
    /// Whether `Started` has been sent (it waits for the start instant of an exact start).
    announced: bool,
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

/// Sends segments until every axis queue is full or has nothing left to send; whether any was sent.
fn fill(device: &mut Device, tracks: &mut [Track]) -> Result<bool, ControllerError> {
    let mut sent_any = false;
    for (axis, track) in tracks.iter_mut().enumerate() {
        while track.sent.len() < device.capacity {
            let Some(next) = track.to_send.front().copied() else {
                break;
            };
            device.controller.queue(axis, next.segment)?;
            track.to_send.pop_front();
            track.sent.push_back(next);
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
    observers: Vec<Weak<dyn DispatchObserver>>,
    /// Events for the observers, in production order, not delivered yet.
    outbox: VecDeque<DispatchEvent>,
    /// Whether some thread is delivering the outbox right now.
    delivering: bool,
    next_id: u64,
    shut_down: bool,
    /// Wakers of resolved futures, woken once the state lock is released.
    wakers: Vec<Waker>,
}

/// Events to deliver and the observers to deliver them to.
pub(crate) type Delivery = (VecDeque<DispatchEvent>, Vec<Arc<dyn DispatchObserver>>);

/// How a move is ended from outside.
enum Ending {
    Abort,
    Interrupt(String),
}

impl State {
    fn emit(&mut self, event: DispatchEvent) {
        self.subscribers.retain(|s| s.send(event.clone()).is_ok());
        self.observers.retain(|o| o.strong_count() > 0);
        if !self.observers.is_empty() {
            self.outbox.push_back(event);
        }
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

    /// Whether every member device of `group` is free for it now (and none is `claimed` by an
    /// earlier waiting group). A device that still brakes is free only for an exact start (the
    /// launch checks that it is at rest by then); other starts wait until it is at rest.
    fn group_free(&mut self, group: usize, claimed: &BTreeSet<String>, now: f64) -> bool {
        let exact = matches!(self.waiting[group].start, Start::Exactly(_));
        let names: Vec<String> = self.waiting[group]
            .members
            .iter()
            .map(|m| m.shared.device.clone())
            .collect();
        for name in names {
            if claimed.contains(&name) {
                return false;
            }
            let Some(device) = self.devices.get_mut(&name) else {
                return false;
            };
            if device.owner.is_some() || (!exact && device.braking_until(now).is_some()) {
                return false;
            }
        }
        true
    }

    fn start_waiting(&mut self, now: f64) -> bool {
        let mut claimed: BTreeSet<String> = BTreeSet::new();
        let mut started = false;
        let mut i = 0;
        while i < self.waiting.len() {
            let due = match self.waiting[i].start {
                Start::Now | Start::Exactly(_) => true,
                Start::At(t) => t <= now,
            };
            if due && self.group_free(i, &claimed, now) {
                let group = self.waiting.remove(i);
                self.launch(group, now);
                started = true;
            } else {
                claimed.extend(
                    self.waiting[i]
                        .members
                        .iter()
                        .map(|m| m.shared.device.clone()),
                );
                i += 1;
            }
        }
        started
    }

    /// Configures every member (first segments queued), then starts all at the same instant:
    /// now, or the exact start instant.
    fn launch(&mut self, group: WaitingGroup, now: f64) {
        struct Configured {
            shared: Arc<MoveShared>,
            replanner: Option<Box<dyn Replanner>>,
            duration: f64,
            tracks: Vec<Track>,
        }
        let start_at = match group.start {
            Start::Exactly(t) => t,
            Start::Now | Start::At(_) => now,
        };
        if let Start::Exactly(t) = group.start {
            let mut missed = now > t + START_TOLERANCE;
            for m in &group.members {
                if let Some(d) = self.devices.get_mut(&m.shared.device) {
                    // The braking end comes from the controller and the start from a planner
                    // that modelled the same braking along another path of floating-point
                    // arithmetic: a nanosecond-scale difference is a joint, not a missed start
                    // (treated as missed, the planner's identical retry missed again forever).
                    missed |= d
                        .braking_until(now)
                        .is_some_and(|until| until > t + joint_tolerance(t));
                }
            }
            if missed {
                for member in group.members {
                    let device = member.shared.device.clone();
                    let status = DispatchStatus {
                        state: DispatchState::Failed,
                        position: self.device_position(&device),
                        time_done: 0.0,
                        total_time: member.expanded.duration,
                    };
                    let error = MoveError::MissedStart {
                        device,
                        start: t,
                        now,
                    };
                    self.resolve_failure(&member.shared, error, status, now);
                }
                return;
            }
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
            let mut tracks = expanded.tracks;
            if failure.is_none() {
                if let Some(device) = self.devices.get_mut(&shared.device) {
                    if let Err(e) = fill(device, &mut tracks) {
                        failure = Some((shared.device.clone(), e));
                    }
                }
            }
            configured.push(Configured {
                shared,
                replanner,
                duration,
                tracks,
            });
        }
        if failure.is_none() {
            // Every controller has accepted its first segments: start them all at one instant.
            for member in &configured {
                if let Some(device) = self.devices.get_mut(&member.shared.device) {
                    if let Err(e) = device.controller.start(start_at) {
                        failure = Some((member.shared.device.clone(), e));
                        break;
                    }
                }
            }
        }
        if let Some((failed_device, source)) = failure {
            for member in configured {
                let device = member.shared.device.clone();
                let (position, time) = match self.devices.get_mut(&device) {
                    Some(d) => {
                        let time = d.controller.stop().unwrap_or(now);
                        (d.controller.status().position, time)
                    }
                    None => (Vec::new(), now),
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
                let status = DispatchStatus {
                    state: DispatchState::Failed,
                    position,
                    time_done: 0.0,
                    total_time: member.duration,
                };
                self.resolve_failure(&member.shared, error, status, time);
            }
            return;
        }
        for member in configured {
            let id = member.shared.id;
            if let Some(d) = self.devices.get_mut(&member.shared.device) {
                d.owner = Some(id);
            }
            // `Started` is sent by `advance_one` once the clock reaches the start instant.
            self.active.insert(
                id,
                Active {
                    shared: member.shared,
                    replanner: member.replanner,
                    phase: Phase::Running,
                    tracks: member.tracks,
                    first_start: start_at,
                    run_start: start_at,
                    run_duration: member.duration,
                    done_before: 0.0,
                    announced: false,
                },
            );
        }
    }

    /// Resolves a move with `error` and reports it; `time` is the instant the device began to
    /// brake (or the move failed, if it never moved).
    fn resolve_failure(
        &mut self,
        shared: &MoveShared,
        error: MoveError,
        status: DispatchStatus,
        time: f64,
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
                time,
                reason: other.to_string(),
                cause: FailCause::from(other),
            },
        };
        if let Some(waker) = shared.resolve(Err(error), status) {
            self.wakers.extend(waker);
            self.emit(event);
        }
    }

    /// Removes a running or paused move, stops its device and resolves it with the error made
    /// from the device's position and the instant it began to brake; returns that instant.
    fn fail_active(
        &mut self,
        id: MoveId,
        now: f64,
        error: impl FnOnce(Vec<f64>, f64) -> MoveError,
    ) -> Option<f64> {
        self.fail_active_over(id, now, 0.0, error).map(|(t, _)| t)
    }

    /// [`fail_active`](Self::fail_active), its device braking over at least `at_least` seconds
    /// where it can (`MotionController::stop_over`); returns also the least duration honoured.
    fn fail_active_over(
        &mut self,
        id: MoveId,
        now: f64,
        at_least: f64,
        error: impl FnOnce(Vec<f64>, f64) -> MoveError,
    ) -> Option<(f64, f64)> {
        let active = self.active.remove(&id)?;
        let time_done = active.time_done(now);
        let total_time = active.total_time();
        let (position, time, honoured) = match self.devices.get_mut(&active.shared.device) {
            Some(d) => {
                d.owner = None;
                let (time, honoured) = if at_least > 0.0 {
                    d.controller.stop_over(at_least).unwrap_or((now, 0.0))
                } else {
                    (d.controller.stop().unwrap_or(now), 0.0)
                };
                (d.controller.status().position, time, honoured)
            }
            None => (Vec::new(), now, 0.0),
        };
        let status = DispatchStatus {
            state: DispatchState::Failed,
            position: position.clone(),
            time_done,
            total_time,
        };
        self.resolve_failure(&active.shared, error(position, time), status, time);
        Some((time, honoured))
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
        let time = self
            .fail_active(id, now, |_, _| MoveError::ControllerRejected {
                device: d,
                source: s,
            })
            .unwrap_or(now);
        UpdateError::Controller {
            device,
            source,
            time,
        }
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
        if !active.announced && now >= active.run_start {
            active.announced = true;
            events.push(DispatchEvent::Started {
                id,
                device: device_name.clone(),
                time: active.run_start,
            });
        }
        let mut fault = None;
        let mut rejected = None;
        // When the controller was last read: on a real-time clock later than `now`, so a move it
        // reports done has ended by then, not necessarily by `now`.
        let mut seen = now;
        // Zero-length segments finish the instant they are queued, so look again after feeding.
        for _ in 0..1024 {
            let status = device.controller.status();
            seen = seen.max(status.time);
            if let Some(f) = status.fault {
                fault = Some(f);
                break;
            }
            for (axis, track) in active.tracks.iter_mut().enumerate() {
                let unfinished = status.unfinished.get(axis).copied().unwrap_or(0);
                let done = track.sent.len().saturating_sub(unfinished);
                for index in track.sent.drain(..done).filter_map(|f| f.plan_index) {
                    events.push(DispatchEvent::SegmentDone {
                        id,
                        device: device_name.clone(),
                        axis,
                        index,
                        time: now,
                    });
                }
            }
            match fill(device, &mut active.tracks) {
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
            && active.announced
            && active.tracks.iter().all(Track::is_done);
        for e in events {
            self.emit(e);
        }
        if let Some(fault) = fault {
            let time = fault.time;
            let device = device_name.clone();
            self.fail_active(id, now, |position, _| MoveError::ControllerFault {
                device,
                time,
                position,
                fault,
            });
            return true;
        }
        if let Some(source) = rejected {
            let device = device_name.clone();
            self.fail_active(id, now, |_, _| MoveError::ControllerRejected {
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
                // Back to the stopped state (the device is at rest: nothing brakes), so the next
                // move's segments wait for its start.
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
            finished: seen,
            position: position.clone(),
        };
        let status = DispatchStatus {
            state: DispatchState::Finished,
            position: position.clone(),
            time_done: total,
            total_time: total,
        };
        if let Some(waker) = active.shared.resolve(Ok(report), status) {
            self.wakers.extend(waker);
            self.emit(DispatchEvent::Finished {
                id,
                device: device_name,
                time: seen,
                position,
            });
        }
        true
    }

    /// The earliest instant after `now` at which something will change by itself: a running
    /// controller's next change, an exact start to announce, a delayed group start, or the end
    /// of any device's braking (a group waiting for it starts then, a paused move can be
    /// resumed, and a virtual clock's `run_until_idle` runs until every device is at rest).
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
            if !active.announced {
                offer(active.run_start);
            }
            if let Some(d) = self.devices.get_mut(&active.shared.device) {
                match d.controller.status().next_change {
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
        for device in self.devices.values_mut() {
            if let Some(until) = device.braking_until(now) {
                offer(until);
            }
        }
        best
    }

    pub(crate) fn status_of(&mut self, id: MoveId, now: f64) -> Option<DispatchStatus> {
        if let Some(active) = self.active.get(&id) {
            let state = match active.phase {
                Phase::Running if now < active.run_start => DispatchState::Waiting,
                Phase::Running => DispatchState::Running,
                Phase::Paused { .. } | Phase::Replanning => DispatchState::Paused,
            };
            let time_done = active.time_done(now);
            let total_time = active.total_time();
            let device = active.shared.device.clone();
            return Some(DispatchStatus {
                state,
                position: self.device_position(&device),
                time_done,
                total_time,
            });
        }
        let (device, total_time) = self.waiting.iter().flat_map(|g| &g.members).find_map(|m| {
            (m.shared.id == id).then(|| (m.shared.device.clone(), m.expanded.duration))
        })?;
        Some(DispatchStatus {
            state: DispatchState::Waiting,
            position: self.device_position(&device),
            time_done: 0.0,
            total_time,
        })
    }

    /// Ends a move from outside; returns the instant its device began to brake (`now` for a move
    /// that had not been launched).
    fn end_move(
        &mut self,
        id: MoveId,
        device: &str,
        ending: &Ending,
        now: f64,
        at_least: f64,
    ) -> Result<(f64, f64), UpdateError> {
        let make = |position: Vec<f64>, time: f64| match ending {
            Ending::Abort => MoveError::Aborted {
                device: device.to_string(),
                time,
                position,
            },
            Ending::Interrupt(reason) => MoveError::PausedByEngine {
                device: device.to_string(),
                time,
                position,
                reason: reason.clone(),
            },
        };
        if self.active.contains_key(&id) {
            return Ok(self
                .fail_active_over(id, now, at_least, make)
                .unwrap_or((now, 0.0)));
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
                let status = DispatchStatus {
                    state: DispatchState::Failed,
                    position: position.clone(),
                    time_done: 0.0,
                    total_time: member.expanded.duration,
                };
                self.resolve_failure(&member.shared, make(position, now), status, now);
                return Ok((now, 0.0));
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

    /// Ends several moves at one instant: abort (`reason` `None`) or engine interrupt, of moves
    /// waiting, running or paused, each device braking over at least its `at_least` (seconds,
    /// per move; missing: its own stop). Returns per move the instant its device began to brake
    /// and the least braking duration it honoured (0: its own stop).
    pub(crate) fn end(
        &mut self,
        ids: &[MoveId],
        known_device: Option<&str>,
        reason: Option<&str>,
        now: f64,
        at_least: &[f64],
    ) -> Vec<Result<(f64, f64), UpdateError>> {
        let ending = match reason {
            None => Ending::Abort,
            Some(r) => Ending::Interrupt(r.to_string()),
        };
        let results = ids
            .iter()
            .enumerate()
            .map(|(k, &id)| match self.device_of(id) {
                Some(device) => {
                    let over = at_least.get(k).copied().unwrap_or(0.0);
                    self.end_move(id, &device, &ending, now, over)
                }
                None => Err(UpdateError::Finished {
                    device: known_device.map_or_else(|| id.to_string(), str::to_string),
                }),
            })
            .collect();
        self.process(now);
        results
    }

    /// Stops a running move (its device brakes) and keeps it, with its target, until resumed or
    /// aborted.
    pub(crate) fn pause(&mut self, id: MoveId, now: f64) -> Result<(), UpdateError> {
        let Some(active) = self.active.get_mut(&id) else {
            return Err(self.not_active_error(id));
        };
        if !matches!(active.phase, Phase::Running) {
            return Ok(());
        }
        let device_name = active.shared.device.clone();
        if now < active.run_start {
            // Launched ahead of an exact start that has not come: nothing moves yet.
            return Err(UpdateError::NotStarted {
                device: device_name,
            });
        }
        let Some(device) = self.devices.get_mut(&device_name) else {
            return Err(UpdateError::Finished {
                device: device_name,
            });
        };
        let time = match device.controller.stop() {
            Ok(time) => time,
            Err(source) => return Err(self.refused(id, now, device_name, source)),
        };
        let position = device.controller.status().position;
        let elapsed = (time.min(now) - active.run_start).clamp(0.0, active.run_duration);
        active.done_before += elapsed;
        active.run_duration -= elapsed;
        active.phase = Phase::Paused { time };
        for track in &mut active.tracks {
            track.to_send.clear();
            track.sent.clear();
        }
        self.emit(DispatchEvent::Paused {
            id,
            device: device_name,
            time,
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
        let Some(active) = self.active.get(&id) else {
            return Err(self.not_active_error(id));
        };
        let device = active.shared.device.clone();
        let paused_at = match &active.phase {
            Phase::Paused { time } => *time,
            Phase::Running => return Err(UpdateError::NotPaused { device }),
            Phase::Replanning => return Err(UpdateError::ReplanInProgress { device }),
        };
        if active.replanner.is_none() {
            return Err(UpdateError::NoReplanner { device });
        }
        let Some(d) = self.devices.get_mut(&device) else {
            return Err(UpdateError::Finished { device });
        };
        let status = d.controller.status();
        if let Some(until) = status.braking_until.filter(|&u| u > now) {
            return Err(UpdateError::Braking { device, until });
        }
        let Some(active) = self.active.get_mut(&id) else {
            return Err(UpdateError::Finished { device });
        };
        let Some(replanner) = active.replanner.take() else {
            return Err(UpdateError::NoReplanner { device });
        };
        active.phase = Phase::Replanning;
        let request = ReplanRequest {
            id,
            device,
            position: status.position,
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
            st.fail_active(id, now, |_, _| MoveError::ReplanFailed {
                device,
                reason: r,
            });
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
        let mut tracks = expanded.tracks;
        let started = fill(device, &mut tracks).and_then(|_| device.controller.start(now));
        if let Err(source) = started {
            return Err(self.refused(id, now, device_name, source));
        }
        active.tracks = tracks;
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

    /// Appends segments to a waiting or running move (starts relative to its route's start).
    pub(crate) fn extend(
        &mut self,
        id: MoveId,
        axes: &[AxisPlan],
        now: f64,
    ) -> Result<(), UpdateError> {
        if let Some(active) = self.active.get_mut(&id) {
            let device_name = active.shared.device.clone();
            if !matches!(active.phase, Phase::Running) {
                return Err(UpdateError::Paused {
                    device: device_name,
                });
            }
            let Some(device) = self.devices.get_mut(&device_name) else {
                return Err(UpdateError::Finished {
                    device: device_name,
                });
            };
            // Seconds into the route before which a segment would begin in the past.
            let late_before = now - START_TOLERANCE - active.run_start;
            match extend_tracks(&device_name, axes, &mut active.tracks, Some(late_before)) {
                Ok(duration) => active.run_duration = duration,
                Err(AppendError::Plan(source)) => {
                    return Err(UpdateError::InvalidPlan {
                        device: device_name,
                        source,
                    })
                }
                Err(AppendError::Late { start }) => {
                    return Err(UpdateError::Late {
                        device: device_name,
                        start: active.run_start + start,
                        now,
                    })
                }
            }
            if let Err(source) = fill(device, &mut active.tracks) {
                return Err(self.refused(id, now, device_name, source));
            }
            self.process(now);
            return Ok(());
        }
        let Some(member) = self
            .waiting
            .iter_mut()
            .flat_map(|g| g.members.iter_mut())
            .find(|m| m.shared.id == id)
        else {
            return Err(UpdateError::Finished {
                device: id.to_string(),
            });
        };
        let device_name = member.shared.device.clone();
        match extend_tracks(&device_name, axes, &mut member.expanded.tracks, None) {
            Ok(duration) => {
                member.expanded.duration = duration;
                Ok(())
            }
            Err(AppendError::Plan(source)) => Err(UpdateError::InvalidPlan {
                device: device_name,
                source,
            }),
            // Not checked for a move that has not been launched.
            Err(AppendError::Late { start }) => Err(UpdateError::Late {
                device: device_name,
                start,
                now,
            }),
        }
    }

    /// Cuts a waiting or running move short: it ends at clock instant `at` (see
    /// `Dispatcher::truncate` for the rules). Every check comes before the first change, so a
    /// refusal leaves the move as it was; only a controller that fails while the cut is under way
    /// ends the move (as for `extend`).
    pub(crate) fn truncate(&mut self, id: MoveId, at: f64, now: f64) -> Result<(), UpdateError> {
        if self.active.contains_key(&id) {
            return self.truncate_active(id, at, now);
        }
        let Some((start, member)) = self.waiting.iter_mut().find_map(|g| {
            let start = g.start;
            g.members
                .iter_mut()
                .find(|m| m.shared.id == id)
                .map(|m| (start, m))
        }) else {
            return Err(UpdateError::Finished {
                device: id.to_string(),
            });
        };
        let device = member.shared.device.clone();
        if !at.is_finite() {
            return Err(UpdateError::InvalidInstant { device, at });
        }
        // Only an exact start places a clock instant on the route of a move not launched yet.
        let Start::Exactly(route_start) = start else {
            return Err(UpdateError::NoStartInstant { device });
        };
        if at < now - START_TOLERANCE {
            return Err(UpdateError::Late {
                device,
                start: at,
                now,
            });
        }
        let cut = at - route_start;
        let expanded = &mut member.expanded;
        if cut >= expanded.duration - joint_tolerance(cut) {
            return Ok(());
        }
        // Nothing is on a controller yet: only the expanded tracks change.
        if let Err(CutInside { segment_end }) = plan_cut(&expanded.tracks, cut, false) {
            return Err(UpdateError::CutInside {
                device,
                at,
                segment_end: route_start + segment_end,
            });
        }
        for track in &mut expanded.tracks {
            track.cut(cut, 0);
        }
        expanded.duration = cut.max(0.0);
        Ok(())
    }

    fn truncate_active(&mut self, id: MoveId, at: f64, now: f64) -> Result<(), UpdateError> {
        let Some(active) = self.active.get_mut(&id) else {
            return Err(UpdateError::Finished {
                device: id.to_string(),
            });
        };
        let device_name = active.shared.device.clone();
        if !at.is_finite() {
            return Err(UpdateError::InvalidInstant {
                device: device_name,
                at,
            });
        }
        if !matches!(active.phase, Phase::Running) {
            return Err(UpdateError::Paused {
                device: device_name,
            });
        }
        if at < now - START_TOLERANCE {
            return Err(UpdateError::Late {
                device: device_name,
                start: at,
                now,
            });
        }
        let route_start = active.run_start;
        let cut = at - route_start;
        if cut >= active.run_duration - joint_tolerance(cut) {
            return Ok(());
        }
        // Once the route has begun, the oldest sent feed of every axis executes; before (a move
        // launched ahead of its exact start), nothing does.
        let executing = now >= route_start;
        let need = match plan_cut(&active.tracks, cut, executing) {
            Ok(need) => need,
            Err(CutInside { segment_end }) => {
                return Err(UpdateError::CutInside {
                    device: device_name,
                    at,
                    segment_end: route_start + segment_end,
                })
            }
        };
        let Some(device) = self.devices.get_mut(&device_name) else {
            return Err(UpdateError::Finished {
                device: device_name,
            });
        };
        let tracks = &mut active.tracks;
        // Plan segments found finished while cutting (axis, plan index), reported below.
        let mut finished_segments: Vec<(usize, usize)> = Vec::new();
        let done: Result<(), ControllerError> = match need {
            CutNeed::Unsent => {
                for track in tracks.iter_mut() {
                    let on_controller = track.sent.len();
                    track.cut(cut, on_controller);
                }
                Ok(())
            }
            // The segments that begin at the cut execute already and the device moves there: it
            // cannot end the move at `at` any more without braking past it.
            CutNeed::Executing { at_rest: false } => {
                return Err(UpdateError::Late {
                    device: device_name,
                    start: at,
                    now,
                })
            }
            // The cut is the present and the device is at rest there: stopping brakes nothing.
            CutNeed::Executing { at_rest: true } => device.controller.stop().map(|_| {
                for track in tracks.iter_mut() {
                    track.stop_at(cut);
                }
            }),
            // Launched ahead of its exact start, nothing executes: a stop drops every queued
            // segment on any controller, and the kept ones are queued and started again for the
            // same instant (a clear would let a running controller begin them at once).
            CutNeed::Pending if !executing => device.controller.stop().and_then(|_| {
                for track in tracks.iter_mut() {
                    track.cut(cut, 0);
                }
                fill(device, tracks)?;
                device.controller.start(route_start)
            }),
            CutNeed::Pending => match device.controller.clear_pending() {
                Err(ControllerError::Unsupported { operation }) => {
                    return Err(UpdateError::Unsupported {
                        device: device_name,
                        operation,
                    })
                }
                Err(e) => Err(e),
                Ok(dropped) => {
                    // What survived the clear on each axis: the executing segment. On a real
                    // clock segments may have finished since the dispatcher last looked; the
                    // controller's counts say how many: the sent ones that were neither dropped
                    // nor survive. They are retired (reported done) first; the rest that stays
                    // is queued again behind the survivor.
                    let unfinished = device.controller.status().unfinished;
                    let mut consistent = true;
                    for (axis, track) in tracks.iter_mut().enumerate() {
                        let survived = unfinished.get(axis).copied().unwrap_or(0);
                        let gone = dropped.get(axis).copied().unwrap_or(0);
                        let finished = track.sent.len().saturating_sub(gone + survived);
                        for feed in track.sent.drain(..finished) {
                            if let Some(index) = feed.plan_index {
                                finished_segments.push((axis, index));
                            }
                        }
                        consistent &= track.cut(cut, survived);
                    }
                    if consistent {
                        fill(device, tracks).map(|_| ())
                    } else {
                        Err(ControllerError::Device {
                            message: "clear_pending kept segments that had not begun".into(),
                        })
                    }
                }
            },
        };
        for (axis, index) in finished_segments {
            self.emit(DispatchEvent::SegmentDone {
                id,
                device: device_name.clone(),
                axis,
                index,
                time: now,
            });
        }
        if let Err(source) = done {
            return Err(self.refused(id, now, device_name, source));
        }
        if let Some(active) = self.active.get_mut(&id) {
            active.run_duration = cut.clamp(0.0, active.run_duration);
        }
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

    pub(crate) fn status(&mut self, device: &str) -> Result<ControllerStatus, DispatchError> {
        match self.devices.get_mut(device) {
            Some(d) => Ok(d.controller.status()),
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

    pub(crate) fn observe(&mut self, observer: Weak<dyn DispatchObserver>) {
        self.observers.retain(|o| o.strong_count() > 0);
        self.observers.push(observer);
    }

    /// Claims the delivery of the outbox for the calling thread: `false` if another thread
    /// delivers (it will deliver what this one produced, too) or there is nothing to deliver.
    pub(crate) fn begin_delivery(&mut self) -> bool {
        if self.delivering || self.outbox.is_empty() {
            return false;
        }
        self.delivering = true;
        true
    }

    /// The next events to deliver with the live observers, or `None` (ending the delivery) when
    /// the outbox is empty.
    pub(crate) fn next_delivery(&mut self) -> Option<Delivery> {
        if self.outbox.is_empty() {
            self.delivering = false;
            return None;
        }
        self.observers.retain(|o| o.strong_count() > 0);
        let observers = self.observers.iter().filter_map(Weak::upgrade).collect();
        Some((std::mem::take(&mut self.outbox), observers))
    }

    /// Ends a delivery that was cut short (an observer panicked), so that others can deliver.
    pub(crate) fn abandon_delivery(&mut self) {
        self.delivering = false;
    }

    pub(crate) fn has_undelivered(&self) -> bool {
        !self.outbox.is_empty() && !self.delivering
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
                self.fail_active(id, now, |_, _| MoveError::DispatcherStopped { device });
            }
        }
        let waiting = std::mem::take(&mut self.waiting);
        for member in waiting.into_iter().flat_map(|g| g.members) {
            let device = member.shared.device.clone();
            let status = DispatchStatus {
                state: DispatchState::Failed,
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
