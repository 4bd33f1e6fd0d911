//! The engine running what it plans (thesis §3.1.1 Move Method, §3.1.7 Move Dispatcher, §3.1.14
//! Move Result): [`LiveEngine`] owns the timeline of committed motions *and* the control of the
//! moves it hands to the controllers, so that what the engine believes and what the controllers
//! do never part.
//!
//! * **Everything committed runs.** Each body with own axes is one device; its committed motion is
//!   streamed to the dispatcher as one move at a time, extended as later requests append to it,
//!   with exact start instants (`Start::Exactly`): requested moves, pushes, moves aside and waits
//!   alike. Nothing is ever handed over to start in the past: requests are planned a little ahead
//!   of the clock ([`LiveConfig::lead`]) and planned again if they were not ready in time.
//! * **Stops are physics.** A pause, an abort or a controller fault makes a device brake within
//!   its `a_max` (the controllers' coordinated stop, `gantry_dispatch::coordinated_stop`); the
//!   engine writes the same braking into its timeline from the instant the controller reports.
//! * **Every event re-checks every committed motion** (as MoveIt re-checks the remaining path):
//!   a motion that would now run into a braked body, or whose statement lost part of its motion,
//!   stops too; then every statement that lost its motion is planned again from the present, in
//!   submission order. One that cannot be planned now is *held* with the reason and tried again
//!   on every later change (a resume, an abort, a finished move).
//! * **Statements resolve from this bookkeeping**: a [`MoveHandle`] resolves once its motion has
//!   run to its end (done), or when it is aborted or fails.
//!
//! Control flows one way: dispatcher events arrive through `DispatchObserver` into an inbox; the
//! inbox is drained under the engine's one lock, by whichever thread holds it, so the engine is
//! never entered twice and never blocks the dispatcher.

mod evading;
mod executed;
mod fingers;
mod handle;
mod react;
pub mod script;
#[cfg(test)]
mod tests;
mod tip_stops;
mod view;

use std::collections::VecDeque;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError, TryLockError, Weak};
use std::time::Duration;

use gantry_dispatch::{
    Clock, DispatchEvent, DispatchObserver, Dispatcher, FaultKind, MoveId, SimConfig,
    SimulatedController,
};
use gantry_geometry::{Aabb, BodyId, ObjectId};

use crate::error::{ControlHint, ControllerMismatch, InternalError};
use crate::execute::own_axes;
use crate::report::{MoveJson, Outcome, TrajectoryReport};
use crate::timeline::Timeline;
use crate::{Conflict, Engine, EngineError, Statement};

pub use handle::{
    MoveDone, MoveFailure, MoveHandle, MoveReason, MoveState, MoveStatus, StatementId, StopCause,
};

/// How often a request or a replan is planned again with a doubled lead before it is refused.
const ATTEMPTS: u32 = 8;

/// Times closer than this (s) are the same instant (segment ends computed by different sums).
const SAME_TIME: f64 = 1e-7;

/// Settings of a [`LiveEngine`].
#[derive(Clone, Debug, PartialEq)]
pub struct LiveConfig {
    /// How far ahead of the clock requests are planned on a real-time clock, in wall time, so
    /// that their motion is with the controllers before it starts (planning takes well under a
    /// millisecond in a release build; the rest is margin for a busy machine). On a sped-up clock
    /// it covers correspondingly more clock time. Unused on a virtual clock, which stands still
    /// while the engine plans.
    pub lead: Duration,
    /// Active evading (thesis §2.4.4): a new request may go ahead of other requests' statements
    /// whose motion has not begun, when that ends everything they and it do sooner; `None` keeps
    /// submission order (a new request always waits for what was submitted before).
    pub active_evading: Option<ActiveEvading>,
}

impl Default for LiveConfig {
    fn default() -> Self {
        LiveConfig {
            lead: Duration::from_millis(10),
            active_evading: Some(ActiveEvading::default()),
        }
    }
}

/// When a new request goes ahead of statements that have not begun ([`LiveConfig::active_evading`]).
#[derive(Clone, Debug, PartialEq)]
pub struct ActiveEvading {
    /// How much sooner (clock time) the request and the statements it would go ahead of must all
    /// be done for the engine to replan them: below this, waiting (submission order) is kept.
    pub min_gain: Duration,
    /// The most statements a request may go ahead of at once (those it goes ahead of and those
    /// queued behind them that lose their motion too): each is planned again in the trial, so this
    /// bounds what a trial costs (about one statement's plan time each). Above it, waiting is kept.
    pub max_replanned: usize,
}

impl Default for ActiveEvading {
    fn default() -> Self {
        ActiveEvading {
            min_gain: Duration::from_millis(1),
            max_replanned: 8,
        }
    }
}

/// An [`Engine`] bound to a [`Dispatcher`]: it plans requests against the present and runs them,
/// and it owns pause, resume and abort of every statement and the reaction to controller faults.
///
/// ```
/// use gantry_dispatch::VirtualClock;
/// use gantry_engine::{Config, Engine, LiveEngine, MoveState};
/// use gantry_geometry::default_scene;
///
/// let time = VirtualClock::new();
/// let live = LiveEngine::simulated(Engine::new(default_scene(), Config::default())?, time.clock())?;
/// live.submit("move roma x=600mm")?;
/// time.run_until_idle();
/// // roma leads to the right, liha follows it along the rail.
/// let moves = live.submit("move roma x=1000mm; move liha x=700mm")?;
/// time.advance_to(time.now() + 0.2);
/// moves[0].pause()?; // roma brakes; liha, which needs it out of its way, stops or is held
/// time.advance_to(time.now() + 1.0);
/// assert_eq!(moves[0].status().state, MoveState::Paused);
/// moves[0].resume()?;
/// time.run_until_idle();
/// for m in &moves {
///     m.wait()?;
/// }
/// // What ran, from the controllers' logs, in the trajectory report format.
/// let executed = live.executed_report()?;
/// assert!(executed.moves.iter().all(|m| m.outcome == Some(gantry_engine::Outcome::Done)));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone)]
pub struct LiveEngine {
    shared: Arc<Shared>,
}

impl std::fmt::Debug for LiveEngine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveEngine")
            .field("dispatcher", &self.shared.dispatcher)
            .finish()
    }
}

pub(crate) struct Shared {
    engine: Engine,
    dispatcher: Dispatcher,
    /// The simulated controllers by body, when the engine made them (their logs are what ran).
    sims: Vec<(BodyId, SimulatedController)>,
    lead: f64,
    /// [`LiveConfig::active_evading`], in clock time.
    evading: evading::Settings,
    state: Mutex<LiveState>,
    inbox: Mutex<VecDeque<DispatchEvent>>,
}

/// One body's motion as the dispatcher runs it: one move at a time, extended as requests append.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Stream {
    id: MoveId,
    /// Absolute clock instant the move's plan times are relative to.
    start: f64,
    /// Absolute clock instant at which the motion handed to the move ends (or where it was cut).
    end: f64,
    /// The engine has asked the dispatcher to stop it (its end is expected, not an event to react to).
    stopping: bool,
}

/// The interval in which a statement moves one body.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Span {
    body: BodyId,
    from: f64,
    to: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Phase {
    /// Its motion is in the timeline (waiting to begin, or running).
    Planned,
    /// It lost its motion in this reaction and is to be planned again.
    Lost,
    /// It cannot be planned now; tried again on every change.
    Held { reason: MoveReason },
    /// Paused by its caller at `at`; its bodies come to rest by `rest`.
    Paused { at: f64, rest: f64 },
    /// Resolved.
    Ended(Outcome),
}

/// How a statement ends, with the reason where there is one.
#[derive(Clone, Debug)]
pub(crate) enum Ending {
    /// It reached its target.
    Done,
    /// Aborted: by its caller (`None`) or for the reason given.
    Aborted(Option<MoveReason>),
    /// Failed, for the reason given.
    Failed(MoveReason),
}

impl Ending {
    fn outcome(&self) -> Outcome {
        match self {
            Ending::Done => Outcome::Done,
            Ending::Aborted(_) => Outcome::Aborted,
            Ending::Failed(_) => Outcome::Failed,
        }
    }

    fn reason(&self) -> Option<MoveReason> {
        match self {
            Ending::Done | Ending::Aborted(None) => None,
            Ending::Aborted(Some(r)) | Ending::Failed(r) => Some(r.clone()),
        }
    }
}

/// A submitted statement and what the engine knows of it.
#[derive(Clone, Debug)]
pub(crate) struct Stmt {
    id: StatementId,
    /// The submit it came with (statements of one request start together).
    request: u64,
    statement: Statement,
    /// The device it addresses (for a transfer: the gripper chosen when it was planned).
    device: Option<BodyId>,
    phase: Phase,
    spans: Vec<Span>,
    /// Planned start and end of its motion.
    window: [f64; 2],
    /// Its step records as planned now.
    records: Vec<MoveJson>,
    /// Its planning summaries (smoothing, evasions, waits, pushes) as planned now.
    summaries: Vec<crate::MoveSummary>,
    /// The grip and the release it planned, while they are part of the timeline: (object, instant).
    grip: Option<(ObjectId, f64)>,
    release: Option<(ObjectId, f64)>,
    /// When its motion first began.
    started: Option<f64>,
    /// How it ended: time, device position, reason.
    end: Option<(f64, [f64; 3], Option<MoveReason>)>,
    /// How far its device's end moved when the engine took a drifted position as truth (mm):
    /// its target holds within this.
    tolerance: f64,
    cell: Arc<handle::Cell>,
}

#[derive(Clone)]
pub(crate) struct LiveState {
    tl: Timeline,
    stmts: Vec<Stmt>,
    /// Per body index: the dispatcher move that runs its motion now, if one is live.
    streams: Vec<Option<Stream>>,
    /// Per body index: its committed motion up to this instant is with the dispatcher (or has run).
    handed: Vec<f64>,
    /// Per body index: the last instant from which it stood still after a move or a stop (where
    /// a drift the controller reports can have begun at the earliest).
    rested: Vec<f64>,
    /// Per body index: the largest difference between its controller's position and the plan
    /// that the engine took as truth (mm).
    drifts: Vec<f64>,
    /// Per body index: the exact start its last move missed, and when (the clock then). A second
    /// miss of the same start at the same instant means planning again would hand over the same
    /// motion again, and the event loop would never advance.
    missed: Vec<Option<(f64, f64)>>,
    /// Per body index: the least braking duration its controller honoured for its last stop, and
    /// the instant it brakes from (a path-coherent stop, `react::stop_bodies_along`), until the
    /// stop is modelled.
    brake_over: Vec<Option<(f64, f64)>>,
    next_request: u64,
}

impl LiveState {
    /// Puts the records of the statements still planned that end after `now` into `tl.moves`,
    /// which the planner reads to keep their targets (a push or a move aside of a body one of them
    /// reaches its target through waits for it). The live engine keeps its records in its
    /// statements and clears `tl.moves` once a plan is committed, so they are put back for every
    /// plan.
    pub(crate) fn running_records_into(&self, tl: &mut Timeline, now: f64) {
        tl.moves.extend(
            self.stmts
                .iter()
                .filter(|s| s.phase == Phase::Planned)
                .flat_map(|s| s.records.iter())
                .filter(|r| r.end > now)
                .map(|r| Arc::new(r.clone())),
        );
    }
}

/// The following-error limit of `b`'s simulated controller (docs/reliability.md, "Faults"): the
/// planner keeps clearance-inflated boxes apart, so a body's box may be off its plan by its own
/// clearance without meeting anything. A body is off by the errors of every driven body on its
/// chain together, so each of them gets at most the smallest clearance below it (itself
/// included) shared by the number of driven bodies on that chain. A body without clearance
/// (below it) has no budget: its controller faults on the least following error
/// ([`NO_DRIFT_BUDGET`]).
pub(crate) fn following_error_limit(scene: &gantry_geometry::Scene, b: BodyId) -> f64 {
    let driven = |x: BodyId| {
        scene
            .chain(x)
            .filter(|c| !own_axes(scene, c.index()).is_empty())
            .count()
            .max(1)
    };
    scene
        .body_ids()
        .filter(|&x| scene.chain(x).any(|c| c == b))
        .map(|x| scene.body(x).clearance / driven(x) as f64)
        .fold(f64::INFINITY, f64::min)
        .max(NO_DRIFT_BUDGET)
}

/// The following-error limit of a controller whose body has no clearance to absorb a drift (mm):
/// 1e-6 mm, what a checker calls the same position.
const NO_DRIFT_BUDGET: f64 = 1e-6;

impl LiveEngine {
    /// An engine running on `dispatcher`, which must have one device per body with own axes, named
    /// by the body's id, with those axes in x, y, z order, standing at the scene's home.
    pub fn new(
        engine: Engine,
        dispatcher: Dispatcher,
        config: LiveConfig,
    ) -> Result<LiveEngine, EngineError> {
        Self::build(engine, dispatcher, Vec::new(), config)
    }

    /// An engine on simulated controllers (one per body with own axes, at home) on `clock`: a
    /// virtual clock for tests and scripts, a (scaled) real-time clock for demos and services.
    pub fn simulated(engine: Engine, clock: Clock) -> Result<LiveEngine, EngineError> {
        Self::simulated_with(engine, clock, LiveConfig::default())
    }

    /// [`LiveEngine::simulated`] with settings.
    pub fn simulated_with(
        engine: Engine,
        clock: Clock,
        config: LiveConfig,
    ) -> Result<LiveEngine, EngineError> {
        let dispatcher = Dispatcher::new(clock.clone()).map_err(|source| dispatch(None, source))?;
        let mut sims = Vec::new();
        for b in engine.scene.body_ids() {
            let axes = own_axes(&engine.scene, b.index());
            if axes.is_empty() {
                continue;
            }
            let body = engine.scene.body(b);
            let kinematics = crate::execute::kinematics(&engine.scene, b.index());
            let sim = SimulatedController::new(
                kinematics,
                clock.clone(),
                SimConfig {
                    queue_capacity: 4,
                    initial_position: Some(axes.iter().map(|a| body.home[a.index()]).collect()),
                    fault: None,
                },
            )
            .map_err(|e| InternalError::from(e).for_request(""))?;
            sim.set_following_error_limit(following_error_limit(&engine.scene, b));
            dispatcher
                .add_device(body.id.clone(), sim.clone())
                .map_err(|source| dispatch(Some(&body.id), source))?;
            sims.push((b, sim));
        }
        Self::build(engine, dispatcher, sims, config)
    }

    fn build(
        engine: Engine,
        dispatcher: Dispatcher,
        sims: Vec<(BodyId, SimulatedController)>,
        config: LiveConfig,
    ) -> Result<LiveEngine, EngineError> {
        let scene = &engine.scene;
        for b in scene.body_ids() {
            let axes = own_axes(scene, b.index());
            if axes.is_empty() {
                continue;
            }
            let body = scene.body(b);
            let no_device = |source| ControllerMismatch::NoDevice {
                device: body.id.clone(),
                source,
            };
            let kinematics = dispatcher.kinematics(&body.id).map_err(no_device)?;
            let names: Vec<&str> = kinematics.axes.iter().map(|a| a.name.as_str()).collect();
            let want: Vec<&str> = axes.iter().map(|a| a.name()).collect();
            if names != want {
                return Err(ControllerMismatch::Axes {
                    device: body.id.clone(),
                    device_axes: names.iter().map(|n| n.to_string()).collect(),
                    scene_axes: want.iter().map(|n| n.to_string()).collect(),
                }
                .into());
            }
            let at = dispatcher.position(&body.id).map_err(no_device)?;
            for (k, a) in axes.iter().enumerate() {
                let home = body.home[a.index()];
                if at.get(k).is_none_or(|p| (p - home).abs() > 1e-6) {
                    return Err(ControllerMismatch::NotHome {
                        device: body.id.clone(),
                        position: at,
                        axis: *a,
                        home,
                    }
                    .into());
                }
            }
        }
        let n = scene.bodies.len();
        let tl = Timeline::new(scene, &engine.strategies.detector)
            .map_err(|e| InternalError::from(e).for_request(""))?;
        // The lead is wall time (how long planning may take); a sped-up clock covers more.
        let lead = dispatcher
            .clock()
            .scale()
            .map_or(0.0, |scale| config.lead.as_secs_f64() * scale);
        let shared = Arc::new(Shared {
            engine,
            dispatcher,
            sims,
            lead,
            evading: evading::Settings::of(config.active_evading.as_ref()),
            state: Mutex::new(LiveState {
                tl,
                stmts: Vec::new(),
                streams: vec![None; n],
                handed: vec![0.0; n],
                rested: vec![0.0; n],
                drifts: vec![0.0; n],
                missed: vec![None; n],
                brake_over: vec![None; n],
                next_request: 0,
            }),
            inbox: Mutex::new(VecDeque::new()),
        });
        let observer: Weak<dyn DispatchObserver> = Arc::downgrade(&shared) as Weak<Shared>;
        shared.dispatcher.observe(observer);
        Ok(LiveEngine { shared })
    }

    /// The planning engine (scene, configuration).
    pub fn engine(&self) -> &Engine {
        &self.shared.engine
    }

    /// The dispatcher the engine runs on (positions, events for a live view). Moves must go
    /// through the engine, which owns them; and an observer or subscriber must not call back into
    /// the engine from its event callback (events are delivered while the engine may hold its lock
    /// on that thread).
    pub fn dispatcher(&self) -> &Dispatcher {
        &self.shared.dispatcher
    }

    /// The simulated controller of a device, when the engine runs on simulated ones (to inject a
    /// fault, read its log).
    pub fn simulated_controller(&self, device: &str) -> Option<&SimulatedController> {
        let b = self.shared.engine.scene.body_id(device)?;
        self.shared
            .sims
            .iter()
            .find(|(s, _)| *s == b)
            .map(|(_, c)| c)
    }

    /// Plans `request` (one `;` group) against the present and hands its motion to the controllers
    /// (thesis §3.1.1 Move Method): returns at once with one [`MoveHandle`] per statement. A
    /// request that cannot be planned is refused whole (nothing moves); a statement that would
    /// move a body whose move is paused, or that queues behind a held one, is accepted and held.
    pub fn submit(&self, request: &str) -> Result<Vec<MoveHandle>, EngineError> {
        let shared = &self.shared;
        let handles = shared.with_state(|st| shared.submit_locked(st, request))?;
        Ok(handles
            .into_iter()
            .map(|(id, request, cell)| MoveHandle {
                id,
                request,
                cell,
                shared: Arc::clone(shared),
            })
            .collect())
    }

    /// The handle of a statement submitted earlier.
    pub fn handle(&self, id: StatementId) -> Option<MoveHandle> {
        let shared = &self.shared;
        shared.with_state(|st| {
            st.stmts.get(id.0 as usize).map(|s| MoveHandle {
                id,
                request: s.statement.text.clone(),
                cell: Arc::clone(&s.cell),
                shared: Arc::clone(shared),
            })
        })
    }

    /// Every statement submitted so far with its state, in submission order.
    pub fn moves(&self) -> Vec<(StatementId, String, MoveStatus)> {
        let shared = &self.shared;
        shared.with_state(|st| {
            let now = shared.now();
            st.stmts
                .iter()
                .map(|s| (s.id, s.statement.text.clone(), status_of(s, now)))
                .collect()
        })
    }

    /// How a statement was planned (per step: smoothing, evasions, waits, pushes), as it is
    /// planned now.
    pub fn summaries(&self, id: StatementId) -> Vec<crate::MoveSummary> {
        self.shared.with_state(|st| {
            st.stmts
                .get(id.0 as usize)
                .map(|s| s.summaries.clone())
                .unwrap_or_default()
        })
    }

    /// The statement addressed to `device` that runs now or comes next (not ended), if any: what a
    /// `pause roma` line of a script acts on. Paused and held statements count.
    pub fn current_move(&self, device: &str) -> Option<StatementId> {
        let b = self.shared.engine.scene.body_id(device)?;
        self.shared.with_state(|st| {
            st.stmts
                .iter()
                .find(|s| s.device == Some(b) && !matches!(s.phase, Phase::Ended(_)))
                .map(|s| s.id)
        })
    }

    /// The statement addressed to `device` that is paused, if any.
    pub fn paused_move(&self, device: &str) -> Option<StatementId> {
        let b = self.shared.engine.scene.body_id(device)?;
        self.shared.with_state(|st| {
            st.stmts
                .iter()
                .find(|s| s.device == Some(b) && matches!(s.phase, Phase::Paused { .. }))
                .map(|s| s.id)
        })
    }

    /// Pauses a statement (see [`MoveHandle::pause`]).
    pub fn pause(&self, id: StatementId) -> Result<(), EngineError> {
        self.shared.pause(id)
    }

    /// Resumes a paused statement (see [`MoveHandle::resume`]).
    pub fn resume(&self, id: StatementId) -> Result<(), EngineError> {
        self.shared.resume(id)
    }

    /// Aborts a statement (see [`MoveHandle::abort`]).
    pub fn abort(&self, id: StatementId) -> Result<(), EngineError> {
        self.shared.abort(id)
    }

    /// An outside actor moved or resized a passive object (§2.1). Every committed motion that would
    /// now run into it (or into a body that has to stop because of it) stops, braking, and is
    /// planned again around the new box; one that cannot be is held with the reason. Returns the
    /// bodies that had to stop, earliest first.
    pub fn update_object(&self, name: &str, aabb: Aabb) -> Result<Vec<Conflict>, EngineError> {
        let shared = &self.shared;
        shared.with_state(|st| shared.update_object_locked(st, name, aabb))
    }

    /// The trajectory report of the timeline as the engine knows it now: what has run and what is
    /// planned. Statements planned or done appear with their step records (their targets hold);
    /// aborted and failed ones with one entry and their outcome; paused and held ones, which have
    /// no motion in the timeline, not at all (see [`LiveEngine::moves`]).
    pub fn report(&self) -> TrajectoryReport {
        let shared = &self.shared;
        shared.with_state(|st| {
            let mut moves = Vec::new();
            for s in &st.stmts {
                match s.phase {
                    Phase::Planned | Phase::Ended(Outcome::Done) => {
                        let tolerance = (s.tolerance > 0.0).then_some(s.tolerance);
                        moves.extend(s.records.iter().map(|r| MoveJson {
                            tolerance,
                            ..r.clone()
                        }))
                    }
                    Phase::Ended(_) => moves.push(executed::entry(shared, s)),
                    Phase::Lost | Phase::Held { .. } | Phase::Paused { .. } => {}
                }
            }
            let mut report = crate::report_with_moves(&shared.engine.scene, &st.tl, moves);
            shared.note_drifts(st, &mut report);
            report
        })
    }

    /// What ran: the simulated controllers' logs as a trajectory report, carried objects and holds
    /// included, one `moves[]` entry per statement with its `outcome`, `reason` and the `position`
    /// where it ended. Statements still running appear with their planned end and no outcome.
    pub fn executed_report(&self) -> Result<TrajectoryReport, EngineError> {
        let shared = &self.shared;
        if shared.sims.is_empty() {
            return Err(EngineError::NotSimulated);
        }
        shared.with_state(|st| {
            let mut report = executed::report(shared, st)?;
            shared.note_drifts(st, &mut report);
            Ok(report)
        })
    }

    /// Ends every statement that has not ended (paused, held, or still to run) with
    /// [`MoveFailure::Aborted`] and `reason`, stopping what still moves: for the end of a script.
    pub fn abort_all(&self, reason: &str) -> Result<(), EngineError> {
        let shared = &self.shared;
        shared.with_state(|st| shared.abort_all_locked(st, reason))
    }
}

fn dispatch(device: Option<&str>, source: gantry_dispatch::DispatchError) -> EngineError {
    InternalError::Dispatch {
        device: device.map(str::to_owned),
        source,
    }
    .for_request("")
}

fn status_of(s: &Stmt, now: f64) -> MoveStatus {
    let (state, window) = match &s.phase {
        Phase::Planned | Phase::Lost => (
            if now + SAME_TIME < s.window[0] {
                MoveState::Waiting
            } else {
                MoveState::Running
            },
            Some(s.window),
        ),
        Phase::Held { .. } => (MoveState::Held, None),
        Phase::Paused { .. } => (MoveState::Paused, None),
        Phase::Ended(Outcome::Done) => (MoveState::Done, Some(s.window)),
        Phase::Ended(Outcome::Aborted) => (MoveState::Aborted, None),
        Phase::Ended(Outcome::Failed | Outcome::Refused) => (MoveState::Failed, None),
    };
    let reason = match &s.phase {
        Phase::Held { reason } => Some(reason.clone()),
        _ => s.end.as_ref().and_then(|e| e.2.clone()),
    };
    MoveStatus {
        state,
        window,
        reason,
    }
}

/// When `s`'s device reached its target: the end of its last step (`records`), which is the end
/// of its own motion. Its window can end later: a body it pushed may still be on its way then
/// (pushes end apart, and the mover may brake into its target while the body ahead still moves),
/// and the device may already run its next statement from its arrival on. A statement that ran to
/// its end is resolved once all its motion has run, but it ended, and its device is read, there
/// (soak seed 1, case 1834: read 12 ms late, where the next statement had moved it 0.08 mm back).
/// The window's end when it has no steps.
fn arrival(s: &Stmt) -> f64 {
    s.records
        .iter()
        .map(|r| r.end)
        .reduce(f64::max)
        .map_or(s.window[1], |e| e.min(s.window[1]))
}

impl DispatchObserver for Shared {
    fn on_event(&self, event: &DispatchEvent) {
        self.inbox_lock().push_back(event.clone());
        self.pump();
    }
}

impl Shared {
    fn inbox_lock(&self) -> MutexGuard<'_, VecDeque<DispatchEvent>> {
        self.inbox.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn now(&self) -> f64 {
        self.dispatcher.clock().now()
    }

    /// The instant new motion is planned from on attempt `attempt` (0, 1, …): the present plus the
    /// lead on real clocks, doubled on every attempt after one that was too slow for it.
    fn planning_now(&self, attempt: u32) -> f64 {
        self.now() + self.lead_of(attempt)
    }

    fn lead_of(&self, attempt: u32) -> f64 {
        self.lead * f64::from(1u32 << attempt.min(16))
    }

    /// Whether motion planned on `attempt` and starting at `start` can no longer be handed over in
    /// time: on a real clock it must start at least half that attempt's lead after the present
    /// (the other half is margin for handing it over).
    fn late(&self, attempt: u32, start: f64) -> bool {
        self.lead > 0.0 && start < self.now() + 0.5 * self.lead_of(attempt)
    }

    /// Handles the inbox if no other thread is inside the engine (that thread handles it before it
    /// leaves).
    fn pump(&self) {
        loop {
            let mut st = match self.state.try_lock() {
                Ok(g) => g,
                Err(TryLockError::Poisoned(p)) => p.into_inner(),
                Err(TryLockError::WouldBlock) => return,
            };
            self.drain(&mut st);
            drop(st);
            if self.inbox_lock().is_empty() {
                return;
            }
        }
    }

    fn drain(&self, st: &mut LiveState) {
        loop {
            let next = self.inbox_lock().pop_front();
            let Some(event) = next else { return };
            self.handle_event(st, &event);
        }
    }

    /// Runs `f` under the engine's lock; events that arrive meanwhile are handled before the lock
    /// is released.
    fn with_state<R>(&self, f: impl FnOnce(&mut LiveState) -> R) -> R {
        let mut st = self.state.lock().unwrap_or_else(PoisonError::into_inner);
        self.drain(&mut st);
        let r = f(&mut st);
        self.drain(&mut st);
        drop(st);
        if !self.inbox_lock().is_empty() {
            self.pump();
        }
        r
    }

    fn body_of_stream(st: &LiveState, id: MoveId) -> Option<BodyId> {
        st.streams
            .iter()
            .position(|s| s.is_some_and(|s| s.id == id))
            .map(|i| BodyId(i as u32))
    }

    fn handle_event(&self, st: &mut LiveState, event: &DispatchEvent) {
        let scene = &self.engine.scene;
        let (id, te, why) = match event {
            DispatchEvent::SegmentDone { id, time, .. } => {
                if let Some(b) = Self::body_of_stream(st, *id) {
                    if self.read_at_segment_end(st, b, *time) {
                        return;
                    }
                }
                return self.settle(st, *time);
            }
            DispatchEvent::Finished {
                id, time, position, ..
            } => {
                if let Some(b) = Self::body_of_stream(st, *id) {
                    // Read at rest where its motion ended: on a real-time clock the dispatcher
                    // looks later, when the timeline may have the body moving on already (the
                    // 16-client server test on a 20× clock: a rest position compared with the
                    // start of the next move was taken for a drift, and the stretch scaled).
                    let end = st.streams[b.index()].map_or(*time, |s| s.end.min(*time));
                    st.streams[b.index()] = None;
                    return self.on_finished(st, b, end, position, *time);
                }
                return self.settle(st, *time);
            }
            DispatchEvent::Faulted { id, fault, .. } => {
                if let (
                    FaultKind::FollowingError {
                        error, velocity, ..
                    },
                    Some(k),
                    Some(b),
                ) = (&fault.kind, fault.axis, Self::body_of_stream(st, *id))
                {
                    // The controller says where the axis really is (the timeline's position plus
                    // the error) and how fast it moves. The braking the stop path writes then
                    // starts from there.
                    let mut real = self.planned_position(st, b, fault.time);
                    if let Some(p) = real.get_mut(k) {
                        *p += error;
                    }
                    let moving = Some((k, *velocity));
                    if let Err(e) = self.reconcile_moving(st, b, fault.time, &real, 0.0, moving) {
                        self.note_internal(st, &e);
                    }
                }
                (*id, fault.time, StopCause::Fault(fault.kind.clone()))
            }
            DispatchEvent::Failed {
                id,
                time,
                reason,
                cause,
                ..
            } => (
                *id,
                *time,
                StopCause::Failed {
                    cause: cause.clone(),
                    message: reason.clone(),
                },
            ),
            DispatchEvent::Paused { id, time, .. } => (*id, *time, StopCause::PausedOutside),
            _ => return,
        };
        let Some(b) = Self::body_of_stream(st, id) else {
            return;
        };
        let stream = st.streams[b.index()].take();
        if stream.is_some_and(|s| s.stopping) {
            // The engine stopped it and has modelled the braking already.
            return;
        }
        if let DispatchEvent::Failed {
            cause: gantry_dispatch::FailCause::MissedStart { start, .. },
            ..
        } = event
        {
            // Handed over too late (the machine was slower than the lead): nothing of it ran, so
            // its motion is cut where it would have begun and planned again from the present.
            let now = self.now();
            let again = st.missed[b.index()]
                .is_some_and(|(s, n)| (s - start).abs() <= SAME_TIME && n == now);
            st.missed[b.index()] = Some((*start, now));
            if again {
                // The controllers refuse the very start the planner gives again: fail what is
                // planned (each statement learns why) rather than loop without end.
                let e = InternalError::StartRefusedAgain {
                    body: scene.body(b).id.clone(),
                    start: *start,
                }
                .for_request("");
                self.note_internal(st, &e);
                return;
            }
            let reason = format!(
                "the motion of `{}` reached its controller too late and was planned again",
                scene.body(b).id
            );
            let replanned = self
                .react(st, vec![(b, *start)], &reason)
                .and_then(|_| self.replay_and_hand_over(st));
            if let Err(e) = replanned {
                self.note_internal(st, &e);
            }
            return;
        }
        let reason = MoveReason::Stopped {
            body: scene.body(b).id.clone(),
            time: te,
            cause: why,
        };
        self.settle(st, te);
        if let Err(e) = self.on_stopped(st, b, te, &reason) {
            self.note_internal(st, &e);
        }
    }

    /// Writes into `report` how far each body may stand off its plan after the drifts the engine
    /// took as truth (its own and its carriers').
    fn note_drifts(&self, st: &LiveState, report: &mut TrajectoryReport) {
        let scene = &self.engine.scene;
        for (b, body) in scene.body_ids().zip(report.bodies.iter_mut()) {
            let d: f64 = scene.chain(b).map(|c| st.drifts[c.index()]).sum();
            if d > 0.0 {
                body.drift = Some(d);
            }
        }
    }

    /// `b`'s own axes in the timeline at `t`, in its controller's order.
    fn planned_position(&self, st: &LiveState, b: BodyId, t: f64) -> Vec<f64> {
        let own = st.tl.own(b);
        own_axes(&self.engine.scene, b.index())
            .iter()
            .map(|a| own.axes[a.index()].position(t))
            .collect()
    }

    /// `b`'s move ended at `t` with its controller at `position` (reported at `seen`, which on a
    /// real-time clock is later): where that is not where the timeline has it (a drift), the
    /// engine takes the controller's word (`reconcile`), resolves what ended and cuts `b` there
    /// through the stop path, so what counted on the planned position is planned again from the
    /// real one.
    fn on_finished(&self, st: &mut LiveState, b: BodyId, t: f64, position: &[f64], seen: f64) {
        match self.reconcile(st, b, t, position, react::SAME_POSITION) {
            Ok(true) => {
                self.settle(st, seen);
                self.lose_riders(st, b, t);
                let reason = format!(
                    "`{}` ended its move off its planned position",
                    self.engine.scene.body(b).id
                );
                let replanned = self
                    .react(st, vec![(b, t)], &reason)
                    .and_then(|_| self.replay_and_hand_over(st));
                if let Err(e) = replanned {
                    self.note_internal(st, &e);
                }
            }
            Ok(false) => self.settle(st, seen),
            Err(e) => {
                self.settle(st, seen);
                self.note_internal(st, &e);
            }
        }
        st.rested[b.index()] = st.rested[b.index()].max(t);
    }

    /// A segment of `b`'s running move ended at `t`: the engine reads the controller there, as it
    /// does at a move's end, and takes what it reports as truth when it is off the timeline.
    ///
    /// * Where the timeline has `b` standing still (between two steps or statements that one
    ///   dispatcher move runs), a drift that began at an earlier standstill of the stream shows
    ///   there, and may show nowhere else — an arm that goes on and comes back to where its drift
    ///   began reads no error at its move's end (soak seed 2, cases 7978, 8101, 8500, …). The
    ///   position is taken as truth (`reconcile`), what ended there resolves with it, and `b` is
    ///   stopped there (at rest: it brakes over nothing, and the stop ends the drift) through the
    ///   stop path, so its later statements and everything planned around them are planned again
    ///   from where it really stands.
    /// * Mid-motion, a drift below the following-error limit shows only here: a gripper that lifts
    ///   over a box and lowers back to where its drift began reads no error at its end, yet ran
    ///   below its plan over the box, into its clearance (soak seed 2, case 934). The controller
    ///   reports how fast the axis really moves too, which picks the drift that explains both
    ///   (`reconcile_moving`, as for a following error). The statements moving `b` then lose their
    ///   motion: their bodies brake together along their path from how they really move (the stop
    ///   ends the drift; new commands would drift as well, which no plan could count on), and
    ///   they are planned again from where the bodies come to rest, so they end at their targets.
    ///
    /// Returns whether it reacted (then what ended is settled already).
    ///
    /// Read only when the event comes at its instant (a virtual clock, or a real one that kept
    /// up): later, the body may have moved on, and the timeline's position to compare with would
    /// be of another instant than the controller's reading.
    fn read_at_segment_end(&self, st: &mut LiveState, b: BodyId, t: f64) -> bool {
        let scene = &self.engine.scene;
        let now = self.now();
        if st.streams[b.index()].is_none_or(|s| s.stopping) || (now - t).abs() > SAME_TIME {
            return false;
        }
        let own = st.tl.own(b);
        let axes = own_axes(scene, b.index());
        if axes.is_empty() {
            return false;
        }
        let still = axes.iter().all(|a| {
            let m = &own.axes[a.index()];
            m.velocity(now).abs() < 1e-9 && m.velocity(now - 1e-9).abs() < 1e-3
        });
        let Ok(reading) = self.dispatcher.status(&scene.body(b).id) else {
            return false;
        };
        if (reading.time - t).abs() > SAME_TIME {
            return false;
        }
        let real = reading.position;
        let planned = self.planned_position(st, b, now);
        let Some(off) = real
            .iter()
            .zip(&planned)
            .position(|(r, p)| (r - p).abs() > react::SAME_POSITION)
        else {
            return false;
        };
        // Mid-motion, how fast the axis really moves picks the drift that explains both.
        let velocity = if still {
            None
        } else {
            reading.velocity.get(off).map(|&v| (off, v))
        };
        let threshold = react::SAME_POSITION;
        match self.reconcile_moving(st, b, now, &real, threshold, velocity) {
            Ok(true) => {}
            Ok(false) => return false,
            Err(e) => {
                self.settle(st, now);
                self.note_internal(st, &e);
                return true;
            }
        }
        self.settle(st, now);
        self.lose_riders(st, b, now);
        let id = &scene.body(b).id;
        let reacted = if still {
            let reason = format!("`{id}` stood off its planned position between two moves");
            let stops = self.stop_bodies(st, &[b], &reason);
            self.react(st, stops, &reason)
        } else {
            // The statements moving `b` now lose their motion: all their bodies brake together
            // along their path (the stop ends the drift), and they are planned again from where
            // the bodies really come to rest.
            for s in &mut st.stmts {
                let moves_b = s.spans.iter().any(|sp| {
                    sp.body == b && sp.from <= now + SAME_TIME && sp.to > now + SAME_TIME
                });
                if s.phase == Phase::Planned && moves_b {
                    s.phase = Phase::Lost;
                }
            }
            let reason = format!("`{id}` ran off its planned motion");
            self.react(st, Vec::new(), &reason)
        };
        if let Err(e) = reacted.and_then(|_| self.replay_and_hand_over(st)) {
            self.note_internal(st, &e);
        }
        if still {
            st.rested[b.index()] = st.rested[b.index()].max(now);
        }
        true
    }

    /// A failure inside a reaction cannot be returned to anyone: every statement still planned
    /// learns it, so nothing is lost silently.
    fn note_internal(&self, st: &mut LiveState, e: &EngineError) {
        let reason = MoveReason::Reaction(Box::new(e.clone()));
        let now = self.now();
        let ids: Vec<usize> = (0..st.stmts.len())
            .filter(|&k| !matches!(st.stmts[k].phase, Phase::Ended(_)))
            .collect();
        for k in ids {
            self.end_stmt(st, k, Ending::Failed(reason.clone()), now, now);
        }
    }

    /// Resolves every planned statement whose motion has run to its end by `t`. One that ends
    /// where a live dispatcher move of one of its bodies ends waits for that move's `Finished`
    /// (which says where the controller really is, `on_finished`).
    fn settle(&self, st: &mut LiveState, t: f64) {
        for k in 0..st.stmts.len() {
            let s = &st.stmts[k];
            // Most statements of a long run have ended: the phase first, the spans only then.
            if s.phase != Phase::Planned || s.window[1] > t + SAME_TIME {
                continue;
            }
            let awaits_finish = s.spans.iter().any(|sp| {
                st.streams[sp.body.index()].is_some_and(|x| !x.stopping)
                    && st.handed[sp.body.index()] <= s.window[1] + SAME_TIME
            });
            if s.phase == Phase::Planned && s.window[1] <= t + SAME_TIME && !awaits_finish {
                let end = arrival(s);
                self.end_stmt(st, k, Ending::Done, end, end);
            }
        }
    }

    /// Ends statement `k` with `outcome` at `time`; the position reported is its device's absolute
    /// origin at `at` (where it came to rest after braking, for a stopped statement).
    pub(crate) fn end_stmt(
        &self,
        st: &mut LiveState,
        k: usize,
        ending: Ending,
        time: f64,
        at: f64,
    ) {
        let outcome = ending.outcome();
        let scene = &self.engine.scene;
        let position = st.stmts[k].device.map_or([f64::NAN; 3], |d| {
            scene.absolute_origin(d, &st.tl.state_at(at))
        });
        let s = &mut st.stmts[k];
        s.phase = Phase::Ended(outcome);
        let reason = ending.reason();
        s.end = Some((time, position, reason.clone()));
        let device = s
            .device
            .map_or_else(|| "-".to_owned(), |d| scene.body(d).id.clone());
        let resolved = match ending {
            Ending::Done => Ok(MoveDone {
                id: s.id,
                request: s.statement.text.clone(),
                device,
                started: s.started.unwrap_or(s.window[0]),
                finished: time,
                position,
            }),
            Ending::Aborted(reason) => Err(MoveFailure::Aborted {
                id: s.id,
                request: s.statement.text.clone(),
                device,
                time,
                position,
                reason: reason.map(Box::new),
            }),
            Ending::Failed(reason) => Err(MoveFailure::Failed {
                id: s.id,
                request: s.statement.text.clone(),
                device,
                time,
                position,
                reason: Box::new(reason),
            }),
        };
        s.cell.resolve(resolved);
    }

    pub(crate) fn status(&self, id: StatementId) -> MoveStatus {
        self.with_state(|st| {
            let now = self.now();
            st.stmts.get(id.0 as usize).map_or(
                MoveStatus {
                    state: MoveState::Failed,
                    window: None,
                    reason: Some(MoveReason::UnknownId(id)),
                },
                |s| status_of(s, now),
            )
        })
    }

    fn control_error(&self, st: &LiveState, id: StatementId, hint: ControlHint) -> EngineError {
        match st.stmts.get(id.0 as usize) {
            Some(s) => EngineError::Control {
                id,
                request: s.statement.text.clone(),
                state: status_of(s, self.now()).state,
                hint,
            },
            None => EngineError::Control {
                id,
                request: String::new(),
                state: MoveState::Failed,
                hint: ControlHint::UnknownId,
            },
        }
    }

    pub(crate) fn pause(&self, id: StatementId) -> Result<(), EngineError> {
        self.with_state(|st| {
            let k = id.0 as usize;
            let Some(s) = st.stmts.get(k) else {
                return Err(self.control_error(st, id, ControlHint::UnknownId));
            };
            match s.phase {
                Phase::Paused { .. } => Ok(()),
                Phase::Ended(_) => Err(self.control_error(st, id, ControlHint::PauseEnded)),
                Phase::Held { .. } | Phase::Lost => {
                    let now = self.now();
                    st.stmts[k].phase = Phase::Paused { at: now, rest: now };
                    Ok(())
                }
                Phase::Planned => {
                    let now = self.now();
                    st.stmts[k].phase = Phase::Paused { at: now, rest: now };
                    let reason = format!("{id} `{}` was paused", st.stmts[k].statement.text);
                    let rest = self.stop_statement(st, k, &reason)?;
                    st.stmts[k].phase = Phase::Paused { at: now, rest };
                    self.replay_and_hand_over(st)
                }
            }
        })
    }

    pub(crate) fn resume(&self, id: StatementId) -> Result<(), EngineError> {
        self.with_state(|st| {
            let k = id.0 as usize;
            let Some(s) = st.stmts.get(k) else {
                return Err(self.control_error(st, id, ControlHint::UnknownId));
            };
            let Phase::Paused { rest, .. } = s.phase else {
                return Err(self.control_error(st, id, ControlHint::NotPaused));
            };
            let now = self.now();
            if now + SAME_TIME < rest {
                return Err(self.control_error(st, id, ControlHint::StillBraking { rest }));
            }
            st.stmts[k].phase = Phase::Lost;
            self.replay_and_hand_over(st)
        })
    }

    pub(crate) fn abort(&self, id: StatementId) -> Result<(), EngineError> {
        self.with_state(|st| {
            let k = id.0 as usize;
            let Some(s) = st.stmts.get(k) else {
                return Err(self.control_error(st, id, ControlHint::UnknownId));
            };
            let now = self.now();
            match s.phase {
                Phase::Ended(_) => Err(self.control_error(st, id, ControlHint::AbortEnded)),
                Phase::Planned => {
                    let reason = format!("{id} `{}` was aborted", st.stmts[k].statement.text);
                    st.stmts[k].phase = Phase::Paused { at: now, rest: now };
                    let rest = self.stop_statement(st, k, &reason)?;
                    self.end_stmt(st, k, Ending::Aborted(None), now, rest);
                    self.replay_and_hand_over(st)
                }
                Phase::Paused { rest, .. } => {
                    self.end_stmt(st, k, Ending::Aborted(None), now, rest);
                    self.replay_and_hand_over(st)
                }
                Phase::Held { .. } | Phase::Lost => {
                    self.end_stmt(st, k, Ending::Aborted(None), now, now);
                    self.replay_and_hand_over(st)
                }
            }
        })
    }

    fn abort_all_locked(&self, st: &mut LiveState, reason: &str) -> Result<(), EngineError> {
        let now = self.now();
        let open: Vec<usize> = (0..st.stmts.len())
            .filter(|&k| !matches!(st.stmts[k].phase, Phase::Ended(_)))
            .collect();
        let mut rest = vec![now; st.stmts.len()];
        for &k in &open {
            match st.stmts[k].phase {
                Phase::Planned => {
                    st.stmts[k].phase = Phase::Paused { at: now, rest: now };
                    rest[k] = self.stop_statement(st, k, reason)?;
                }
                Phase::Paused { rest: r, .. } => rest[k] = r,
                _ => {}
            }
        }
        for k in open {
            let why = match &st.stmts[k].phase {
                Phase::Ended(_) => continue,
                Phase::Held { reason: held } => MoveReason::AbortedAll {
                    why: reason.to_owned(),
                    held: Some(Box::new(held.clone())),
                },
                _ => MoveReason::AbortedAll {
                    why: reason.to_owned(),
                    held: None,
                },
            };
            self.end_stmt(st, k, Ending::Aborted(Some(why)), now, rest[k]);
        }
        Ok(())
    }

    fn submit_locked(
        &self,
        st: &mut LiveState,
        text: &str,
    ) -> Result<Vec<(StatementId, String, Arc<handle::Cell>)>, EngineError> {
        for attempt in 0..ATTEMPTS {
            let now = self.planning_now(attempt);
            // Unreachable behind what is queued: perhaps not ahead of it.
            let planned = match self.plan_request(st, text, now) {
                Ok(request) => Ok(request),
                Err(e @ EngineError::Unreachable { .. }) => Err(e),
                Err(e) => return Err(e),
            };
            if let Ok(request) = &planned {
                if self.late(attempt, react::earliest_new_start(st, &request.0)) {
                    continue;
                }
            }
            match self.go_ahead(st, text, now, attempt, planned.as_ref().ok())? {
                // On a real clock the trial took time: too late to hand over what it planned, the
                // request is planned again with a doubled lead.
                Some(ahead) if self.late(attempt, ahead.first_start) => continue,
                Some(ahead) => return self.submit_ahead(st, text, now, &ahead),
                None => {}
            }
            let out = self.commit_request(st, planned?, now);
            self.hand_over(st)?;
            self.settle(st, self.now());
            return Ok(out);
        }
        Err(EngineError::TooSlow {
            request: text.to_owned(),
            attempts: ATTEMPTS,
            last_lead_ms: self.lead_of(ATTEMPTS - 1) * 1e3,
        })
    }

    /// Plans request `text` from `now` on a copy of `st`'s timeline, after everything committed;
    /// a statement whose device is paused or held behind one is held with the reason.
    fn plan_request(
        &self,
        st: &LiveState,
        text: &str,
        now: f64,
    ) -> Result<evading::PlannedRequest, EngineError> {
        let mut tl = st.tl.clone();
        st.running_records_into(&mut tl, now);
        let (statements, t0) = self.engine.resolve_at(&tl, text, now)?;
        let order = self.engine.group_order(&tl, &statements, t0);
        let mut blocked = self.blocked(st);
        // Planned in `order`; kept by written position, which gives each its StatementId.
        let mut planned = Vec::with_capacity(statements.len());
        let all = statements.clone();
        let mut ends: Vec<Option<f64>> = vec![None; all.len()];
        let mut statements: Vec<Option<Statement>> = statements.into_iter().map(Some).collect();
        for k in order {
            let Some(statement) = statements.get_mut(k).and_then(Option::take) else {
                continue; // not reached: `order` names each statement once
            };
            let id = StatementId((st.stmts.len() + k) as u64);
            let device = statement.addressed();
            if let Some(reason) = self.blocking_reason(&blocked, device) {
                if let Some(d) = device {
                    blocked.push((d, react::Blocking::held(id, &statement.text)));
                }
                planned.push((k, statement, Err(reason)));
                continue;
            }
            let mut next = tl.clone();
            let before = react::Marks::of(&next);
            let start = self.engine.statement_start(&all, k, &ends, t0);
            let summaries = self.engine.plan_statement(&mut next, &statement, start)?;
            let done = react::Planned::since(&self.engine.scene, &next, &before, summaries, start);
            if let Some(reason) = self.moves_blocked(&blocked, &done) {
                if let Some(d) = device {
                    blocked.push((d, react::Blocking::held(id, &statement.text)));
                }
                planned.push((k, statement, Err(reason)));
                continue;
            }
            tl = next;
            ends[k] = Some(done.window()[1]);
            planned.push((k, statement, Ok(done)));
        }
        planned.sort_by_key(|(k, ..)| *k);
        Ok((tl, planned, t0))
    }

    /// Makes a planned request part of `st`: its timeline, and its statements (with their
    /// handles' cells) after the ones submitted before.
    fn commit_request(
        &self,
        st: &mut LiveState,
        (mut tl, planned, t0): evading::PlannedRequest,
        now: f64,
    ) -> Vec<(StatementId, String, Arc<handle::Cell>)> {
        tl.moves.clear();
        st.tl = tl;
        let request = st.next_request;
        st.next_request += 1;
        let mut out = Vec::with_capacity(planned.len());
        for (_, statement, result) in planned {
            let id = StatementId(st.stmts.len() as u64);
            let cell = Arc::new(handle::Cell::default());
            out.push((id, statement.text.clone(), Arc::clone(&cell)));
            let mut s = Stmt {
                id,
                request,
                device: statement.addressed(),
                statement,
                phase: Phase::Planned,
                spans: Vec::new(),
                window: [t0, t0],
                records: Vec::new(),
                summaries: Vec::new(),
                grip: None,
                release: None,
                started: None,
                end: None,
                tolerance: 0.0,
                cell,
            };
            match result {
                Ok(done) => done.apply(&mut s, now),
                Err(reason) => s.phase = Phase::Held { reason },
            }
            st.stmts.push(s);
        }
        out
    }

    /// Active evading for real ([`Shared::go_ahead`] decided it): the statements it goes ahead of
    /// are cut off where they would begin, the request is planned, and everything that lost its
    /// motion is planned again after it and handed over.
    fn submit_ahead(
        &self,
        st: &mut LiveState,
        text: &str,
        now: f64,
        ahead: &evading::GoAhead,
    ) -> Result<Vec<(StatementId, String, Arc<handle::Cell>)>, EngineError> {
        for &k in &ahead.yielded {
            st.stmts[k].phase = Phase::Lost;
        }
        self.react(
            st,
            Vec::new(),
            &format!("`{text}` goes ahead (active evading)"),
        )?;
        let names: Vec<String> = ahead
            .replanned
            .iter()
            .map(|&k| format!("#{} `{}`", st.stmts[k].id.0, st.stmts[k].statement.text))
            .collect();
        let (tl, mut planned, t0) = self.plan_request(st, text, now)?;
        for (_, _, result) in &mut planned {
            if let Ok(done) = result {
                done.note_ahead_of(&names);
            }
        }
        let out = self.commit_request(st, (tl, planned, t0), now);
        self.replay_and_hand_over(st)?;
        Ok(out)
    }

    fn update_object_locked(
        &self,
        st: &mut LiveState,
        name: &str,
        aabb: Aabb,
    ) -> Result<Vec<Conflict>, EngineError> {
        let scene = &self.engine.scene;
        crate::change_object(scene, &mut st.tl, name, aabb)?;
        let reason = format!("object `{name}` was changed by an outside actor");
        let stopped = self.react(st, Vec::new(), &reason)?;
        self.replay_and_hand_over(st)?;
        let mut conflicts: Vec<Conflict> = stopped
            .into_iter()
            .map(|(b, te)| Conflict {
                body: scene.body(b).id.clone(),
                object: name.to_owned(),
                at: te,
                kind: crate::ConflictKind::Stopped,
            })
            .collect();
        conflicts.sort_by(|a, b| a.at.total_cmp(&b.at));
        Ok(conflicts)
    }

    /// Statement `k` (already marked paused or aborted) stops: every body moving for it brakes (a
    /// statement that has not begun is cut off where it would begin), and everything that depended
    /// on it reacts. Returns when its bodies are at rest.
    fn stop_statement(
        &self,
        st: &mut LiveState,
        k: usize,
        reason: &str,
    ) -> Result<f64, EngineError> {
        let now = self.now();
        let stopped = self.react(st, Vec::new(), reason)?;
        let mine: Vec<BodyId> = st.stmts[k].spans.iter().map(|s| s.body).collect();
        Ok(stopped
            .iter()
            .filter(|(b, _)| mine.contains(b))
            .map(|(b, _)| crate::timeline::motion_end(st.tl.own(*b)))
            .fold(now, f64::max))
    }

    /// A body stopped by the dispatcher at `te` (a controller fault, or a failure the engine did
    /// not ask for): the statements running on its chain fail with `reason`, everything else
    /// reacts as to any stop.
    fn on_stopped(
        &self,
        st: &mut LiveState,
        b: BodyId,
        te: f64,
        reason: &MoveReason,
    ) -> Result<(), EngineError> {
        let scene = &self.engine.scene;
        let failing: Vec<usize> = (0..st.stmts.len())
            .filter(|&k| {
                let s = &st.stmts[k];
                s.phase == Phase::Planned
                    && s.spans
                        .iter()
                        .any(|sp| sp.body == b && sp.to > te + SAME_TIME)
                    && s.device.is_some_and(|d| d == b || scene.related(d, b))
            })
            .collect();
        for &k in &failing {
            // Out of the replanning; resolved once the braking is in the timeline.
            st.stmts[k].phase = Phase::Paused { at: te, rest: te };
        }
        self.react(st, vec![(b, te)], &reason.to_string())?;
        let rest = crate::timeline::motion_end(st.tl.own(b)).max(te);
        for k in failing {
            self.end_stmt(st, k, Ending::Failed(reason.clone()), te, rest);
        }
        self.replay_and_hand_over(st)
    }
}
