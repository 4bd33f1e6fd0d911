//! gantry-engine: the facade that wires the subsystem crates together (thesis §3.1.2 Move Engine
//! Procedure): parse → find the route (pathfind with detect and resolve plugged in through its
//! oracle) → smooth (spline) → re-check the smoothed motion, falling back corner by corner → commit
//! into the timeline of reserved motions → dispatch.
//!
//! The engine owns no algorithm of its own: it adapts the scene model to the seams the other crates
//! define ([`SceneCatalogue`] implements the request language's [`gantry_dsl::Catalogue`]; the planner
//! implements pathfind's `MapOracle`) and keeps the timeline every new request is planned against.
//!
//! ```
//! use gantry_engine::{Config, Engine};
//! use gantry_geometry::default_scene;
//!
//! let engine = Engine::new(default_scene(), Config::default()).unwrap();
//! // liha/3 goes to x = 300 mm and 2 cm down; roma's y travels at the same time.
//! let plan = engine.plan("move liha/3 x=300mm z+=-2cm; move roma y=120mm").unwrap();
//! assert_eq!(plan.moves().len(), 2);
//! assert!(plan.makespan() > 0.0);
//! let report = plan.report();
//! assert_eq!(report.schema, "gantry.trajectory/1");
//! engine.commit(&plan).unwrap();
//! ```

mod catalogue;
mod config;
mod error;
mod execute;
mod handling;
mod live;
mod order;
mod planner;
mod report;
mod strategies;
mod timeline;
mod tips;

use std::sync::Mutex;

use gantry_detect::CollisionDetector;
use gantry_dsl::{parse, resolve, Action, RequestConfig};
use gantry_geometry::{Axis, BodyId, ObjectId, Scene};
use gantry_resolve::Rows;

pub use catalogue::{parse_request, SceneCatalogue};
pub use config::{Config, GroupOrder, Screens, TimeScaling};
pub use error::{
    Blockage, Blocker, BrakingFailure, Collision, ControlHint, ControllerMismatch, EngineError,
    GripperUnfit, InternalError, LeftInTheAir, Reach, Rejection, TipRefusal, Touched,
};
pub use live::script;
pub use live::{
    ActiveEvading, LiveConfig, LiveEngine, MoveDone, MoveFailure, MoveHandle, MoveReason,
    MoveState, MoveStatus, StatementId, StopCause,
};
pub use planner::ScreenCounts;
pub use report::{
    AxisJson, BodyJson, BoxJson, CarryJson, FingersJson, MoveJson, ObjectJson, Outcome,
    SegmentJson, TipJson, TrajectoryReport, SCHEMA,
};
pub use strategies::{DetectorFactory, MapPosition, Strategies};

use handling::Leg;
use planner::{plan_move, MovePlanner};
use timeline::Timeline;

/// A statement's planning summary.
#[derive(Clone, Debug, PartialEq)]
pub struct MoveSummary {
    /// The statement's record in the report.
    pub record: MoveJson,
    /// Whether its route was smoothed.
    pub smoothed: bool,
    /// Waits in its route.
    pub waits: usize,
    /// Evading points in its route.
    pub evasions: usize,
    /// Bodies pushed or moved aside for it.
    pub pushed: Vec<String>,
    /// How often the planner's screens decided without a detection query.
    pub screens: ScreenCounts,
    /// The queued statements (`#id` and text) it was planned ahead of by active evading, live
    /// (`LiveConfig::active_evading`); empty when it kept submission order.
    pub ahead_of: Vec<String>,
}

/// A statement's own limits on its device's motion (`speed=`, `accel=`), in internal units; each
/// caps every axis that drives the statement's device, below the axis' own limit.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct MoveLimits {
    pub speed: Option<f64>,
    pub accel: Option<f64>,
}

/// How one leg of a statement moves: the statement's priority (§2.4.4) and its limits.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Conduct {
    pub priority: i32,
    pub limits: MoveLimits,
}

impl Conduct {
    /// At `priority`, at the axes' own limits.
    pub fn priority(priority: i32) -> Self {
        Self {
            priority,
            limits: MoveLimits::default(),
        }
    }
}

/// One resolved statement of a request. Its targets are absolute, so it means the same when it is
/// planned again later from another state (a resume, or a replan after another arm stopped).
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct Statement {
    /// The statement's own text (for records and messages).
    pub text: String,
    /// What to do.
    pub action: Action,
    /// Its priority (§2.4.4).
    pub priority: i32,
    /// Its `speed=` and `accel=`.
    pub limits: MoveLimits,
}

impl Statement {
    /// Its priority and limits, for each of its legs.
    pub fn conduct(&self) -> Conduct {
        Conduct {
            priority: self.priority,
            limits: self.limits,
        }
    }

    /// The device the statement addresses: the body of a move, take or free; none for a transfer
    /// (the engine picks the gripper).
    pub fn addressed(&self) -> Option<BodyId> {
        match &self.action {
            Action::Move { body, .. }
            | Action::Take { body, .. }
            | Action::Free { body, .. }
            | Action::TakeTip { body, .. }
            | Action::DropTip { body, .. } => Some(BodyId(body.0)),
            Action::Transfer { .. } => None,
        }
    }
}

/// A planned request: the timeline as it would be after it, not yet committed.
#[derive(Clone, Debug)]
pub struct Plan {
    scene_report: ReportBase,
    /// The timeline with everything the plan commits but its last statement's motions.
    timeline: Timeline,
    /// The last statement's motions and priority, committed by [`Engine::commit`] (or for the
    /// report): a plan that is never committed then never copies the detector's state.
    pending: Vec<gantry_detect::OwnMotion>,
    pending_priority: i32,
    version: u64,
    summaries: Vec<MoveSummary>,
}

#[derive(Clone, Debug)]
struct ReportBase {
    scene: std::sync::Arc<Scene>,
}

impl Plan {
    /// The statements planned, in order.
    pub fn moves(&self) -> &[MoveSummary] {
        &self.summaries
    }

    /// End of the last motion of the whole timeline (s).
    pub fn makespan(&self) -> f64 {
        self.pending
            .iter()
            .map(|m| timeline::motion_end(&m.motion))
            .fold(self.timeline.makespan(), f64::max)
    }

    /// The trajectory report of the whole timeline including this plan.
    pub fn report(&self) -> TrajectoryReport {
        match self.settled() {
            Ok(tl) => report_of(&self.scene_report.scene, &tl),
            // The planner made these motions from the detector's own; refusing them is a defect
            // the commit reports. The report then shows the plan without its last statement.
            Err(_) => report_of(&self.scene_report.scene, &self.timeline),
        }
    }

    /// The statements planned, as one request text (for messages).
    fn request_text(&self) -> String {
        self.summaries
            .iter()
            .map(|s| s.record.request.as_str())
            .collect::<Vec<_>>()
            .join("; ")
    }

    /// The timeline with the pending motions committed.
    fn settled(&self) -> Result<std::borrow::Cow<'_, Timeline>, gantry_detect::DetectError> {
        if self.pending.is_empty() {
            return Ok(std::borrow::Cow::Borrowed(&self.timeline));
        }
        let mut tl = self.timeline.clone();
        tl.commit_all(self.pending.clone(), self.pending_priority)?;
        Ok(std::borrow::Cow::Owned(tl))
    }
}

fn report_of(scene: &Scene, tl: &Timeline) -> TrajectoryReport {
    report_with_moves(scene, tl, tl.moves.iter().map(|m| (**m).clone()).collect())
}

/// The report of `tl` with `moves` as its statements.
/// The opening a tip statement names, as the request resolver gives it (`[row, column]`).
fn opening_index(spot: [u32; 2]) -> gantry_geometry::OpeningIndex {
    gantry_geometry::OpeningIndex {
        row: spot[0],
        column: spot[1],
    }
}

pub(crate) fn report_with_moves(
    scene: &Scene,
    tl: &Timeline,
    moves: Vec<MoveJson>,
) -> TrajectoryReport {
    // A statement that moves nothing still has its instant in the report.
    let makespan = moves.iter().map(|m| m.end).fold(tl.makespan(), f64::max);
    // Composed from the timeline's own record (the detector is only a checker).
    let absolute = gantry_geometry::motion::absolute_motions(scene, tl.owns()).unwrap_or_default();
    TrajectoryReport {
        schema: SCHEMA.to_owned(),
        makespan,
        deck: BoxJson {
            min: scene.deck.min,
            max: scene.deck.max,
        },
        // Objects as the timeline knows them now (outside actors may have moved some, grippers
        // carry some).
        objects: scene
            .objects
            .iter()
            .enumerate()
            .map(|(i, o)| {
                let id = ObjectId(i as u32);
                let aabb = tl.detector.object_box_at(id, 0.0).unwrap_or(o.aabb);
                let carried: Vec<CarryJson> = tl
                    .carries
                    .iter()
                    .filter(|c| c.object == id)
                    .map(|c| CarryJson {
                        by: scene.body(c.gripper).id.clone(),
                        from: c.from,
                        until: c.until,
                        exempt: [c.exempt[0], c.exempt[1].min(makespan)],
                    })
                    .collect();
                let fingers: Vec<FingersJson> = tl
                    .fingers
                    .iter()
                    .filter(|f| f.object == id)
                    .map(|f| FingersJson {
                        by: scene.body(f.gripper).id.clone(),
                        exempt: [f.exempt[0], f.exempt[1].min(makespan)],
                    })
                    .collect();
                let origin = tl.detector.object_motion(id).map(|m| {
                    Axis::ALL
                        .into_iter()
                        .map(|a| {
                            (
                                a.name().to_owned(),
                                report::cover(&m.axes[a.index()], makespan),
                            )
                        })
                        .collect()
                });
                ObjectJson {
                    id: o.id.clone(),
                    min: aabb.min,
                    max: aabb.max,
                    origin,
                    carried,
                    fingers,
                    openings: o.openings,
                }
            })
            .collect(),
        bodies: {
            let mut bodies = report::body_jsons(scene, &absolute, makespan);
            for h in &tl.tips {
                if let Some(b) = bodies.get_mut(h.channel.index()) {
                    b.tips.push(report::TipJson {
                        from: h.from,
                        until: h.until,
                        extension: h.tip.extension(),
                        fit: tips::FIT_SECONDS,
                    });
                }
            }
            bodies
        },
        moves,
    }
}

/// The engine: a scene, its configuration and the timeline of committed motions. `Sync`: plan from
/// many threads; commits are serialised and refuse plans made against an outdated timeline.
#[derive(Debug)]
pub struct Engine {
    scene: std::sync::Arc<Scene>,
    config: Config,
    strategies: Strategies,
    rows: Rows,
    inner: Mutex<(Timeline, u64)>,
}

/// A committed motion that an outside change of an object would make collide (§2.1).
#[derive(Clone, Debug, PartialEq)]
pub struct Conflict {
    /// The body that would hit the changed object.
    pub body: String,
    /// The changed object.
    pub object: String,
    /// When it would first touch it, or when it stopped (s; see `kind`).
    pub at: f64,
    /// What became of the motion.
    pub kind: ConflictKind,
}

/// What became of a motion that an outside change of an object made collide.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ConflictKind {
    /// It would hit the object at `at`; it holds still where it is from the change on.
    WouldHit,
    /// It was braked on the controllers and came to rest at `at`.
    Stopped,
}

impl std::fmt::Display for Conflict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (object, body, at) = (&self.object, &self.body, self.at);
        match self.kind {
            ConflictKind::WouldHit => write!(
                f,
                "object `{object}` was changed by an outside actor; `{body}` would hit it at t = {at:.3} s"
            ),
            ConflictKind::Stopped => write!(
                f,
                "object `{object}` was changed by an outside actor; `{body}` stopped at t = {at:.3} s"
            ),
        }
    }
}

impl Engine {
    /// An engine for `scene` with every body at home at t = 0, planning with the strategies
    /// `config` names ([`Strategies::from_config`]).
    pub fn new(scene: Scene, config: Config) -> Result<Engine, EngineError> {
        let strategies = Strategies::from_config(&config);
        Self::with_strategies(scene, config, strategies)
    }

    /// An engine for `scene` planning with `strategies` (a resolver, smoother or traversal of
    /// your own; see [`Strategies`]).
    pub fn with_strategies(
        scene: Scene,
        config: Config,
        strategies: Strategies,
    ) -> Result<Engine, EngineError> {
        let timeline = Timeline::new(&scene, &strategies.detector)
            .map_err(|e| InternalError::from(e).for_request(""))?;
        let mut rows = Rows::derive(&scene);
        if let Some(axis) = config.rail_axis {
            rows = rows.with_rail(&scene, axis);
        }
        Ok(Engine {
            scene: std::sync::Arc::new(scene),
            config,
            strategies,
            rows,
            inner: Mutex::new((timeline, 0)),
        })
    }

    /// The scene (thesis §3.1.1 `Devices` and `Objects`).
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Device identifiers (§3.1.1 Devices property).
    pub fn devices(&self) -> Vec<&str> {
        self.scene.bodies.iter().map(|b| b.id.as_str()).collect()
    }

    /// Passive object identifiers (§3.1.1 Objects property).
    pub fn objects(&self) -> Vec<&str> {
        self.scene.objects.iter().map(|o| o.id.as_str()).collect()
    }

    /// End of everything committed so far.
    pub fn makespan(&self) -> f64 {
        self.lock().0.makespan()
    }

    /// The trajectory report of everything committed so far.
    pub fn report(&self) -> TrajectoryReport {
        report_of(&self.scene, &self.lock().0)
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, (Timeline, u64)> {
        self.inner.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Plans a request (one `;` group) starting no earlier than `now` seconds, against the
    /// committed timeline, without committing it.
    pub fn plan_at(&self, request: &str, now: f64) -> Result<Plan, EngineError> {
        let (mut tl, version) = {
            let g = self.lock();
            (g.0.clone(), g.1)
        };
        let mut pending = Vec::new();
        let mut pending_priority = 0;
        let summaries = self.plan_into(
            &mut tl,
            request,
            now,
            Some((&mut pending, &mut pending_priority)),
        )?;
        Ok(Plan {
            scene_report: ReportBase {
                scene: std::sync::Arc::clone(&self.scene),
            },
            timeline: tl,
            pending,
            pending_priority,
            version,
            summaries,
        })
    }

    /// Plans a request from the time everything committed so far has ended (for an idle engine: its
    /// home state at t = 0).
    pub fn plan(&self, request: &str) -> Result<Plan, EngineError> {
        self.plan_at(request, 0.0)
    }

    /// Makes a plan part of the timeline. Refused when another plan was committed after this one was
    /// made (plan again: the deck has changed).
    pub fn commit(&self, plan: &Plan) -> Result<(), EngineError> {
        let mut g = self.lock();
        if g.1 != plan.version {
            return Err(EngineError::StalePlan {
                request: plan.request_text(),
            });
        }
        let tl = plan
            .settled()
            .map_err(|e| InternalError::from(e).for_request(plan.request_text()))?
            .into_owned();
        g.0 = tl;
        g.1 += 1;
        Ok(())
    }

    /// Parses `text` and resolves it against the state in which its group starts: once every body
    /// it addresses (and everything related to them) is free, no earlier than `now`. Relative
    /// targets become absolute here, so a [`Statement`] means the same when it is planned again
    /// later from another state.
    pub(crate) fn resolve_at(
        &self,
        tl: &Timeline,
        text: &str,
        now: f64,
    ) -> Result<(Vec<Statement>, f64), EngineError> {
        let scene = &self.scene;
        let group = parse(text)?;
        let addressed = group
            .statements
            .iter()
            .filter_map(|s| scene.body_id(s.target.name));
        let t0 = self.group_start(tl, addressed, now);
        let state = tl.state_at(t0);
        // Wells are addressed where their labware is when the group starts.
        let boxes: Vec<Option<gantry_geometry::Aabb>> = if group
            .statements
            .iter()
            .any(|s| s.second.is_some() && !s.transfer)
        {
            (0..scene.objects.len())
                .map(|i| tl.detector.object_box_at(ObjectId(i as u32), t0))
                .collect()
        } else {
            Vec::new()
        };
        let extensions = tl.tip_extensions(scene.bodies.len());
        let spots = tl.spot_states();
        let catalogue = SceneCatalogue::new(scene, &state)
            .with_object_boxes(&boxes)
            .with_tips(&extensions, &spots);
        let cfg = RequestConfig {
            units: self.config.units,
            ..RequestConfig::default()
        };
        let statements = resolve(&group, text, &catalogue, &cfg)?
            .into_iter()
            .map(|r| Statement {
                text: text[r.span].to_owned(),
                action: r.action,
                priority: r.priority,
                limits: MoveLimits {
                    speed: r.speed,
                    accel: r.accel,
                },
            })
            .collect();
        Ok((statements, t0))
    }

    /// When the statements of one group start (§3.1.14): once every body involved — the addressed
    /// ones and everything related to them — is free, and no earlier than `now`.
    pub(crate) fn group_start(
        &self,
        tl: &Timeline,
        addressed: impl IntoIterator<Item = BodyId>,
        now: f64,
    ) -> f64 {
        let scene = &self.scene;
        let mut t0 = now.max(0.0);
        for b in addressed {
            for c in scene.body_ids().filter(|c| scene.related(*c, b)) {
                t0 = t0.max(tl.end_time(c));
            }
        }
        t0
    }

    /// When statement `k` of a group may start (§3.1.14: the statements of a group start together,
    /// at `t0`): no earlier than the end of every earlier statement of the group whose target its
    /// motion would undo — one addressed to a related body (the same, an ancestor or a descendant)
    /// that targets an axis it targets too, or any related statement when one is a take or a free
    /// (they move the whole gripper chain). `ends[j]` is statement `j`'s end once it is planned.
    /// So `move g y=300mm x=52.5mm; move g y=540mm` moves y to 300 and then to 540, and each
    /// target holds at its statement's end (soak seed 1, case 1067).
    pub(crate) fn statement_start(
        &self,
        statements: &[Statement],
        k: usize,
        ends: &[Option<f64>],
        t0: f64,
    ) -> f64 {
        let Some(me) = statements.get(k) else {
            return t0;
        };
        statements
            .iter()
            .zip(ends)
            .take(k)
            .filter(|(other, _)| self.undoes(me, other))
            .filter_map(|(_, end)| *end)
            .fold(t0, f64::max)
    }

    /// Whether `later`'s motion would move what `earlier` targets (see
    /// [`Engine::statement_start`]).
    pub(crate) fn undoes(&self, later: &Statement, earlier: &Statement) -> bool {
        let (Some(a), Some(b)) = (later.addressed(), earlier.addressed()) else {
            return false;
        };
        if !self.scene.related(a, b) {
            return false;
        }
        match (&later.action, &earlier.action) {
            (Action::Move { targets: ta, .. }, Action::Move { targets: tb, .. }) => {
                (0..3).any(|i| ta[i].is_some() && tb[i].is_some())
            }
            _ => true,
        }
    }

    /// Plans `text` into `tl`, its statements in the order [`Engine::group_order`] picks. With
    /// `defer`, the statement planned last, if it is a plain move, leaves its motions uncommitted
    /// in `defer` (for [`Plan`]); everything else is committed into `tl`. The summaries come in
    /// the written order.
    fn plan_into(
        &self,
        tl: &mut Timeline,
        text: &str,
        now: f64,
        mut defer: Option<(&mut Vec<gantry_detect::OwnMotion>, &mut i32)>,
    ) -> Result<Vec<MoveSummary>, EngineError> {
        let (statements, t0) = self.resolve_at(tl, text, now)?;
        let order = self.group_order(tl, &statements, t0);
        // Summaries per statement, reported in the written order whatever order planned them.
        let mut by_statement: Vec<Vec<MoveSummary>> = vec![Vec::new(); statements.len()];
        let mut ends: Vec<Option<f64>> = vec![None; statements.len()];
        for (n, &k) in order.iter().enumerate() {
            let st = &statements[k];
            let t0 = self.statement_start(&statements, k, &ends, t0);
            let out = &mut by_statement[k];
            let last = n + 1 == order.len();
            match (&st.action, defer.as_mut().filter(|_| last)) {
                (Action::Move { body, targets }, Some((motions, priority))) => {
                    let leg = Leg {
                        statement: &st.text,
                        body: BodyId(body.0),
                        targets: *targets,
                        conduct: st.conduct(),
                        t0,
                        exempt: None,
                        step: None,
                    };
                    let (summary, planned) = self.plan_leg_uncommitted(tl, leg)?;
                    **motions = planned;
                    **priority = st.priority;
                    out.push(summary);
                }
                _ => out.extend(self.plan_statement(tl, st, t0)?),
            }
            ends[k] = out.iter().map(|s| s.record.end).reduce(f64::max);
        }
        Ok(by_statement.into_iter().flatten().collect())
    }

    /// Plans and commits one statement into `tl`, starting no earlier than `t0`: its summaries (one
    /// per step for take, free and transfers).
    pub(crate) fn plan_statement(
        &self,
        tl: &mut Timeline,
        st: &Statement,
        t0: f64,
    ) -> Result<Vec<MoveSummary>, EngineError> {
        let stmt = st.text.as_str();
        match &st.action {
            Action::Move { body, targets } => Ok(vec![self.plan_leg(
                tl,
                Leg {
                    statement: stmt,
                    body: BodyId(body.0),
                    targets: *targets,
                    conduct: st.conduct(),
                    t0,
                    exempt: None,
                    step: None,
                },
            )?]),
            Action::Take { body, object } => self.plan_take(
                tl,
                stmt,
                BodyId(body.0),
                ObjectId(object.0),
                st.conduct(),
                t0,
            ),
            Action::Free { body, object } => self.plan_free(
                tl,
                stmt,
                BodyId(body.0),
                object.map(|o| ObjectId(o.0)),
                st.conduct(),
                t0,
            ),
            Action::TakeTip { body, object, spot } => self.plan_take_tip(
                tl,
                stmt,
                BodyId(body.0),
                ObjectId(object.0),
                opening_index(*spot),
                st.conduct(),
                t0,
            ),
            Action::DropTip { body, object, spot } => self.plan_drop_tip(
                tl,
                stmt,
                BodyId(body.0),
                ObjectId(object.0),
                opening_index(*spot),
                st.conduct(),
                t0,
            ),
            Action::Transfer {
                object,
                destination,
            } => self.plan_transfer(
                tl,
                stmt,
                ObjectId(object.0),
                ObjectId(destination.0),
                st.conduct(),
                t0,
            ),
        }
    }

    /// Plans one motion of one body (a `move` statement, or a step of take/free/transfer) into `tl`.
    fn plan_leg(&self, tl: &mut Timeline, leg: Leg<'_>) -> Result<MoveSummary, EngineError> {
        let priority = leg.conduct.priority;
        let request = leg.statement.to_owned();
        let (summary, motions) = self.plan_leg_uncommitted(tl, leg)?;
        tl.commit_all(motions, priority)
            .map_err(|e| InternalError::from(e).for_request(request))?;
        Ok(summary)
    }

    /// [`Engine::plan_leg`] without committing the mover's final motions (pushes and blocker
    /// moves it needed are committed); returns them instead.
    fn plan_leg_uncommitted(
        &self,
        tl: &mut Timeline,
        leg: Leg<'_>,
    ) -> Result<(MoveSummary, Vec<gantry_detect::OwnMotion>), EngineError> {
        let scene = &self.scene;
        let stmt = leg.statement.to_owned();
        let b = leg.body;
        let (mut planner, t_start) = MovePlanner::new(
            scene,
            &self.config,
            &self.strategies,
            &self.rows,
            b,
            leg.conduct.priority,
            tl,
            leg.t0,
            leg.targets,
        )
        .map_err(|reason| EngineError::refused(stmt.clone(), reason))?;
        planner.exempt = leg.exempt;
        planner.limit(leg.conduct.limits);
        let planned = plan_move(&planner, tl, t_start).map_err(|f| f.for_request(stmt.clone()))?;
        let motions = planned.motions;
        let record = MoveJson {
            request: stmt,
            device: scene.body(b).id.clone(),
            target: Axis::ALL
                .into_iter()
                .filter_map(|a| leg.targets[a.index()].map(|v| (a.name().to_owned(), v)))
                .collect(),
            start: planned.start,
            end: planned.end,
            step: leg.step.map(str::to_owned),
            outcome: None,
            reason: None,
            position: None,
            tolerance: None,
        };
        tl.moves.push(std::sync::Arc::new(record.clone()));
        let mut pushed: Vec<String> = planned
            .pushed
            .iter()
            .map(|p| scene.body(*p).id.clone())
            .collect();
        pushed.dedup();
        Ok((
            MoveSummary {
                record,
                smoothed: planned.smoothed,
                waits: planned.waits,
                evasions: planned.evasions,
                pushed,
                screens: planned.screens,
                ahead_of: Vec::new(),
            },
            motions,
        ))
    }

    /// Plans and commits a request at `now` in one step.
    pub fn plan_and_commit(
        &self,
        request: &str,
        now: f64,
    ) -> Result<Vec<MoveSummary>, EngineError> {
        let mut g = self.lock();
        let mut tl = g.0.clone();
        let summaries = self.plan_into(&mut tl, request, now, None)?;
        g.0 = tl;
        g.1 += 1;
        Ok(summaries)
    }
}

impl Engine {
    /// An outside actor moved or resized a passive object (§2.1): every later plan sees the new box,
    /// and the committed motions that would now run into it from `now` on are returned, earliest
    /// first. Their bodies are stopped where they are at the contact's start in the timeline (they
    /// hold there from `now`), so that later plans start from where they really stand. Nothing is
    /// planned around the object: resuming is the caller's decision (`MoveResult::resume` replans).
    pub fn update_object(
        &self,
        name: &str,
        aabb: gantry_geometry::Aabb,
        now: f64,
    ) -> Result<Vec<Conflict>, EngineError> {
        let mut g = self.lock();
        let mut tl = g.0.clone();
        let object = change_object(&self.scene, &mut tl, name, aabb)?;
        let internal = |e: gantry_detect::DetectError| {
            InternalError::from(e).for_request(format!("update {name}"))
        };
        let mut conflicts = Vec::new();
        for b in self.scene.body_ids() {
            let own = tl.own(b).clone();
            let moments = tl
                .detector
                .sorted_collision_moments(
                    b,
                    &[gantry_detect::OwnMotion::new(b, own)],
                    gantry_detect::Window::from(now),
                )
                .map_err(internal)?;
            if let Some(m) = moments
                .iter()
                .find(|m| m.obstacle == gantry_detect::Obstacle::Object(object))
            {
                let who = &self.scene.body(m.body).id;
                if conflicts.iter().any(|c: &Conflict| &c.body == who) {
                    continue;
                }
                conflicts.push(Conflict {
                    body: who.clone(),
                    object: name.to_owned(),
                    at: m.contact,
                    kind: ConflictKind::WouldHit,
                });
            }
        }
        // Every moving body whose chain hits the object holds still from `now` on.
        for c in &conflicts {
            let Some(b) = self.scene.body_id(&c.body) else {
                continue;
            };
            for a in self.scene.chain(b).collect::<Vec<_>>() {
                if tl.end_time(a) > now {
                    let stop =
                        gantry_geometry::motion::BodyMotion::stationary(tl.own(a).position(now));
                    tl.commit(a, tl.own(a).cut_at(now, &stop), tl.priority[a.index()])
                        .map_err(internal)?;
                }
            }
        }
        conflicts.sort_by(|a, b| a.at.total_cmp(&b.at));
        g.0 = tl;
        g.1 += 1;
        Ok(conflicts)
    }
}

/// Applies an outside change of object `name` to `aabb` in `tl` (§2.1), after checking that the
/// change is one the engine can follow: a known object, a valid box, not held and never carried
/// in this timeline (its track — where grippers took it — would be lost with a new static box,
/// and the motions planned around that track with it).
pub(crate) fn change_object(
    scene: &Scene,
    tl: &mut Timeline,
    name: &str,
    aabb: gantry_geometry::Aabb,
) -> Result<gantry_geometry::ObjectId, EngineError> {
    let refuse = |reason: Rejection| EngineError::refused(format!("update {name}"), reason);
    let Some(object) = scene.object_id(name) else {
        let names = scene.objects.iter().map(|o| o.id.as_str());
        return Err(refuse(Rejection::UnknownObject {
            name: name.to_owned(),
            suggestion: gantry_units::suggest::did_you_mean(name, names).map(str::to_owned),
        }));
    };
    if !aabb.is_valid() {
        return Err(refuse(Rejection::InvalidBox));
    }
    if let Some(c) = tl.held(object) {
        return Err(refuse(Rejection::ChangeWhileHeld {
            object: name.to_owned(),
            gripper: scene.body(c.gripper).id.clone(),
        }));
    }
    if tl.carries.iter().any(|c| c.object == object) {
        return Err(refuse(Rejection::MovedByGripper {
            object: name.to_owned(),
        }));
    }
    tl.detector_mut()
        .update_object(object, aabb)
        .map_err(|e| InternalError::from(e).for_request(format!("update {name}")))?;
    Ok(object)
}

/// One line of a script (see [`plan_script`]).
#[derive(Clone, Debug, PartialEq)]
pub enum ScriptLine<'a> {
    /// A request group.
    Request(&'a str),
    /// Waits for everything before it.
    Wait,
}

/// Splits a script into lines: one request per line, `#` comments and blank lines skipped, `wait`
/// waits for everything before it.
pub fn script_lines(script: &str) -> Vec<(usize, ScriptLine<'_>)> {
    script
        .lines()
        .enumerate()
        .filter_map(|(i, l)| {
            let l = l.split('#').next().unwrap_or("").trim();
            match l {
                "" => None,
                "wait" => Some((i + 1, ScriptLine::Wait)),
                r => Some((i + 1, ScriptLine::Request(r))),
            }
        })
        .collect()
}

/// Plans every line of a script in virtual time and returns the trajectory report of the whole run.
/// Requests start as soon as their devices are free; a `wait` line waits for everything before it.
pub fn plan_script(
    scene: Scene,
    config: Config,
    lines: &[&str],
) -> Result<TrajectoryReport, EngineError> {
    let engine = Engine::new(scene, config)?;
    let mut now = 0.0;
    for line in lines {
        let l = line.split('#').next().unwrap_or("").trim();
        if l.is_empty() {
            continue;
        }
        if l == "wait" {
            now = engine.makespan();
            continue;
        }
        engine.plan_and_commit(l, now)?;
    }
    Ok(engine.report())
}

// The README (what crates.io shows) is compiled and run as doc tests, so its examples cannot rot;
// this item exists only under `cargo test --doc` and does not change the rendered crate docs.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
