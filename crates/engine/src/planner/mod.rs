//! Planning one statement against the timeline (thesis §3.1.2), one module per job:
//!
//! * this module — the [`MovePlanner`] of one statement (which owner drives each targeted axis,
//!   the legs and own motions it makes) and [`plan_move`], which runs the steps in order;
//! * `push` — rows pushed, and idle blockers moved aside (passive evading, §2.4.4);
//! * `follow` — the mover behind what it pushed or moved aside at a brake-safe distance, and every
//!   plan checked for brake-safe following against its row neighbours (resolve's `following`);
//! * `target` — a target inside an object refused at once;
//! * `fit` — whether a position of the addressed body fits its drivers' ranges and the deck;
//! * `search` — the fastest route over the lazy waypoint map (pathfind), through the `oracle`;
//! * `oracle`, `detours` — what the map asks: straight legs checked by detection (detect),
//!   detours around a collision from the colliding volumes and the resolver (resolve);
//! * `screens` — cheap, certain tests in front of the exact queries (off with
//!   [`Screens::Off`], counted per statement in [`ScreenCounts`]);
//! * `smoothing` — the route's corners smoothed (spline), kept only if faster and collision free;
//! * `messages` — who would hit what, in words.

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::fmt;

use gantry_detect::{CollisionDetector, CollisionMoment, Obstacle, OwnMotion, Window};
use gantry_geometry::motion::BodyMotion;
use gantry_geometry::profile::{Kinematics, MultiAxisMove, Trapezoid};
use gantry_geometry::{Axis, BodyId, ObjectId, Scene, State};
use gantry_pathfind::{
    plan_dyn, Blocked, Detour, Leg, MapOracle, Nanos, PlanError, Route, Straight, Waypoint,
};
use gantry_resolve::{push_row, Candidate, Deck, Priority, Request, Resolver, RowMove, Rows};
use gantry_spline::{
    apply_to_axes, time_knots, SharpAt, Smoother, TimeKnot, TimeScalingConfig, Waypoint3,
};

use crate::config::{Config, Screens};
use crate::error::{Blockage, Failure, InternalError, Rejection};
use crate::strategies::Strategies;
use crate::timeline::Timeline;

/// Positions on the waypoint map: the addressed body's absolute origin in integer micrometres, so
/// equal places compare equal.
pub(crate) type Pos = [i64; 3];

/// Smallest evading step the map offers (mm).
const MIN_STEP: f64 = 0.1;

/// Detour corners closer than this on every axis (µm, the map's unit) are one corner.
const SAME_CORNER: i64 = 5;

/// Slack (mm) of the broad phase against objects and other bodies: far below the 1 µm by which
/// evading corners clear what they evade, far above the rounding of sums of mounts and offsets.
const SLACK: f64 = 1e-6;

fn to_pos(p: [f64; 3]) -> Pos {
    p.map(|v| (v * 1000.0).round() as i64)
}

/// The goal's key on the map's µm grid. A move shorter than the grid (a plate set down 1 nm above
/// the site it was taken from) would round onto the start's key, and the search would return the
/// start as the goal: the body would stay 1 nm from its target (soak finding, seed 1 case 14). Its
/// key is then one grid step from the start's toward the goal; [`MovePlanner::exact`] maps it back
/// to the exact goal, so the route is the straight sub-µm move, checked like any other leg.
fn grid_goal(start: [f64; 3], goal: [f64; 3]) -> Pos {
    let (from, mut to) = (to_pos(start), to_pos(goal));
    if to == from && goal != start {
        let d = |a: usize| (goal[a] - start[a]).abs();
        let a = (0..3).fold(0, |best, a| if d(a) > d(best) { a } else { best });
        to[a] += if goal[a] > start[a] { 1 } else { -1 };
    }
    to
}

fn ns(seconds: f64) -> Nanos {
    if seconds.is_finite() && seconds > 0.0 {
        (seconds * 1e9).round() as Nanos
    } else {
        0
    }
}

fn secs(n: Nanos) -> f64 {
    n as f64 * 1e-9
}

mod detours;
mod drivers;
mod fit;
mod follow;
mod messages;
mod oracle;
mod push;
mod screens;
mod search;
mod smoothing;
mod target;
#[cfg(test)]
mod tests;

use fit::FitCheck;
pub(crate) use messages::{BlockReason, Blocker};
use screens::BroadPhase;

/// Which own axis of which body drives each absolute axis of the addressed body in this plan.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Driver {
    pub body: BodyId,
    /// Absolute origin of the addressed body minus the driver's own value, constant during the plan.
    pub offset: f64,
    pub kinematics: Kinematics,
}

/// Everything one statement's planning needs.
pub(crate) struct MovePlanner<'a> {
    pub scene: &'a Scene,
    pub config: &'a Config,
    pub strategies: &'a Strategies,
    pub rows: &'a Rows,
    /// The addressed body.
    pub body: BodyId,
    pub priority: i32,
    pub drivers: [Option<Driver>; 3],
    pub goal: [f64; 3],
    pub start: [f64; 3],
    /// Blocker moves the resolver suggested while searching (passive evading), cheapest first.
    pub suggestions: RefCell<Vec<Candidate>>,
    /// A passive object the mover's chain may overlap during this move: the object a gripper goes
    /// down to take or comes up from after freeing it. Boxes cannot model fingers closing around a
    /// plate, so the hand's box overlaps the plate's while it grips; this move is planned as if
    /// that object were not there for the gripper's chain (other bodies still see it).
    pub exempt: Option<ObjectId>,
    /// The last take or free by the mover's chain (`−∞` if none): leg checks must not move the
    /// chain before it (see [`bridged`]).
    pub carry_settled: f64,
    /// The drivers and every body riding on them, in scene order.
    moving: Vec<BodyId>,
    /// `goal` and `start` on the map.
    goal_pos: Pos,
    start_pos: Pos,
    /// Per body (by index), the absolute axes on which it rides a driver (none for bodies that do
    /// not move).
    rides: Vec<[bool; 3]>,
    /// How often the screens decided for this statement.
    screens: std::cell::Cell<ScreenCounts>,
    /// A channel moves (issue 17): map positions keep the start's and goal's exact value on every
    /// axis where they agree with them, so a corner straight above the start moves nothing but z
    /// (a µm-grid remainder on x or y would be a lateral motion inside an opening).
    exact_axes: bool,
}

impl<'a> MovePlanner<'a> {
    /// Caps the drivers' speed and acceleration at the statement's `speed=` and `accel=`: the
    /// mover's legs, smoothing and evasions are planned within them; a stop still brakes at the
    /// axes' own `a_max`, as the controllers do.
    pub fn limit(&mut self, limits: crate::MoveLimits) {
        for d in self.drivers.iter_mut().flatten() {
            if let Some(v) = limits.speed {
                d.kinematics.v_max = d.kinematics.v_max.min(v);
            }
            if let Some(a) = limits.accel {
                d.kinematics.a_max = d.kinematics.a_max.min(a);
            }
        }
    }

    /// The planner for moving `body` to `targets` (absolute, per axis; `None` = stay) no earlier than
    /// `t0`, and the time its motion can start: when every body driving a targeted axis is free.
    /// An axis without a target is driven (available for evading) only if its owner is idle then;
    /// otherwise it follows the owner's committed motion.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        scene: &'a Scene,
        config: &'a Config,
        strategies: &'a Strategies,
        rows: &'a Rows,
        body: BodyId,
        priority: i32,
        tl: &Timeline,
        t0: f64,
        targets: [Option<f64>; 3],
    ) -> Result<(MovePlanner<'a>, f64), Rejection> {
        let (t_start, state) = drivers::start_when_free(scene, tl, body, targets, t0);
        let start = scene.absolute_origin(body, &state);
        let goal: [f64; 3] = std::array::from_fn(|i| targets[i].unwrap_or(start[i]));
        let drivers = drivers::choose_drivers(scene, tl, body, targets, &state, goal, t_start)?;
        let moving: Vec<BodyId> = scene
            .body_ids()
            .filter(|b| {
                drivers
                    .iter()
                    .flatten()
                    .any(|d: &Driver| scene.chain(*b).any(|c| c == d.body))
            })
            .collect();
        Ok((
            MovePlanner {
                scene,
                config,
                strategies,
                rows,
                body,
                priority,
                drivers,
                goal,
                start,
                suggestions: RefCell::new(Vec::new()),
                exempt: None,
                goal_pos: grid_goal(start, goal),
                start_pos: to_pos(start),
                rides: drivers::rides(scene, &drivers),
                exact_axes: moving
                    .iter()
                    .any(|b| crate::tips::channel_of(scene, *b).is_some()),
                moving,
                screens: std::cell::Cell::new(ScreenCounts::default()),
                carry_settled: tl
                    .carries
                    .iter()
                    .filter(|c| c.gripper == body || scene.related(c.gripper, body))
                    .flat_map(|c| [Some(c.from), c.until])
                    .flatten()
                    .fold(f64::NEG_INFINITY, f64::max),
            },
            t_start,
        ))
    }

    /// Whether a body of the mover's chain carries or has carried an object (it then has a take,
    /// which is finite). The detector derives a carried object's track from its carrier's whole
    /// motion, so proposals must then carry the committed history too, not just the leg checked.
    pub fn full_history(&self) -> bool {
        self.carry_settled > f64::NEG_INFINITY
    }

    /// The bodies that move when the drivers move: the drivers and everything riding on them.
    pub fn moving_bodies(&self) -> impl Iterator<Item = BodyId> + '_ {
        self.moving.iter().copied()
    }

    /// Exact position behind a map position (start and goal are kept exact).
    fn exact(&self, p: &Pos) -> [f64; 3] {
        if *p == self.goal_pos {
            self.goal
        } else if *p == self.start_pos {
            self.start
        } else if self.exact_axes {
            std::array::from_fn(|a| {
                if p[a] == self.start_pos[a] {
                    self.start[a]
                } else if p[a] == self.goal_pos[a] {
                    self.goal[a]
                } else {
                    p[a] as f64 / 1000.0
                }
            })
        } else {
            p.map(|v| v as f64 / 1000.0)
        }
    }

    fn limits(&self) -> [Option<Kinematics>; 3] {
        self.drivers.map(|d| d.map(|d| d.kinematics))
    }

    /// The straight leg between two absolute positions of the addressed body, starting at `t`.
    pub fn leg(
        &self,
        from: [f64; 3],
        to: [f64; 3],
        t: f64,
    ) -> Result<MultiAxisMove, gantry_geometry::profile::ProfileError> {
        MultiAxisMove::plan(from, to, self.limits(), self.config.coordination, t)
    }

    /// Own motions of the drivers for an absolute motion of the addressed body. With `history` the
    /// motion is appended to each driver's committed motion (what is committed in the end);
    /// without, the drivers hold their positions at the motion's start on the axes it does not
    /// drive — enough for checking a leg, whose window starts where the leg starts.
    pub fn own_motions(
        &self,
        abs: &BodyMotion,
        tl: &Timeline,
        history: bool,
    ) -> Result<Vec<OwnMotion>, InternalError> {
        let t_start = abs.start_time();
        let mut out: Vec<OwnMotion> = Vec::new();
        for axis in Axis::ALL {
            let a = axis.index();
            let Some(d) = self.drivers[a] else { continue };
            // A driver that does not move keeps its committed motion: leave it out, so that its
            // riders are not re-checked against each other for nothing.
            // Compared with where the committed motion leaves the driver (a constant motion has no
            // start of its own).
            let at = t_start.max(tl.end_time(d.body));
            let committed = tl.own(d.body).position(at)[a];
            if abs.axes[a].is_constant()
                && (abs.axes[a].position(at) - d.offset - committed).abs() < 1e-9
            {
                continue;
            }
            let own_axis = abs.axes[a].offset(-d.offset);
            let entry = match out.iter_mut().position(|m| m.body == d.body) {
                Some(i) => &mut out[i],
                None => {
                    let base = if history || self.full_history() {
                        tl.own(d.body).clone()
                    } else {
                        BodyMotion::stationary(tl.own(d.body).position(t_start))
                    };
                    out.push(OwnMotion::new(d.body, base));
                    out.last_mut().expect("just pushed")
                }
            };
            if history {
                let mut leg = BodyMotion::stationary([0.0; 3]);
                leg.axes[a] = own_axis;
                entry.motion = entry
                    .motion
                    .then(&leg)
                    .map_err(|source| InternalError::Append {
                        body: self.scene.body(d.body).id.clone(),
                        axis,
                        source,
                    })?;
            } else if self.full_history() {
                entry.motion.axes[a] =
                    tl.own(d.body).axes[a].bridged_into(t_start, &own_axis, self.carry_settled)?;
            } else {
                entry.motion.axes[a] = own_axis;
            }
        }
        Ok(out)
    }

    /// The earliest collision of any moving body if the drivers moved with `motions` during
    /// `window`.
    pub fn first_collision(
        &self,
        tl: &Timeline,
        motions: &[OwnMotion],
        window: Window,
    ) -> Result<Option<CollisionMoment>, gantry_detect::DetectError> {
        // One query covers every body that moves: detection moves the descendants of the drivers
        // (all on the addressed body's chain) with them and checks each of them (§2.4.3).
        let Some(exempt) = self.exempt else {
            return tl.detector.first_collision(self.body, motions, window);
        };
        Ok(tl
            .detector
            .sorted_collision_moments(self.body, motions, window)?
            .into_iter()
            .find(|m| m.obstacle != Obstacle::Object(exempt)))
    }
}

/// The oracle the lazy waypoint map asks: straight moves checked by detection, detours proposed by
/// the resolver and checked again before they are offered.
pub(crate) struct Oracle<'p, 'a> {
    pub planner: &'p MovePlanner<'a>,
    pub tl: &'p Timeline,
    pub resolver: &'p (dyn Resolver + Send + Sync),
    /// The exact start time; map times are integer nanoseconds after it (see [`at_time`]).
    pub t0: f64,
    /// Detours offered but not checked yet, by arrival (lazy edge evaluation): most detours the
    /// resolver offers are never expanded by the search, and each check is a detection query.
    /// Checked in [`MapOracle::arrival_valid`] when the search expands the arrival.
    pub pending: RefCell<BTreeMap<(Pos, Nanos), Pending>>,
    /// Per body, from when its whole chain is at rest for good (`+∞` when a box of the chain
    /// changes size): see [`rest_from`]. Filled when a detour round first needs it.
    pub rest_from: std::cell::OnceCell<Vec<f64>>,
    /// See [`Oracle::certainly_free`]; filled by the first leg check.
    broad_phase: std::cell::OnceCell<BroadPhase>,
    /// The deck once every committed motion has ended, when the caller has it.
    settled: Option<&'p State>,
}

/// A lazily checked detour: offered from `from` departing at `t` to `to`; `checked` once its leg
/// has been checked.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Pending {
    pub from: [f64; 3],
    pub to: [f64; 3],
    pub t: f64,
    pub checked: Option<bool>,
}

/// The exact time of a map time: the start time `t0` plus the nanoseconds travelled since, so the
/// first leg starts exactly where the committed motion ends.
pub(crate) fn at_time(t0: f64, n: Nanos) -> f64 {
    t0 + secs(n.saturating_sub(ns(t0)))
}

/// The outcome of planning one statement: the drivers' (and pushed bodies') new own motions.
pub(crate) struct Planned {
    /// When the mover's own motion starts (after any prefixed pushes).
    pub start: f64,
    pub motions: Vec<OwnMotion>,
    pub end: f64,
    pub smoothed: bool,
    pub waits: usize,
    pub evasions: usize,
    pub pushed: Vec<BodyId>,
    pub screens: ScreenCounts,
}

/// How often the planner's screens decided a question without an exact detection query, for one
/// statement (for profiling, and for the test that they never change a plan).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ScreenCounts {
    /// Leg checks the broad phase answered "free".
    pub legs_free: usize,
    /// One-axis detours not offered because they certainly run into a parked body.
    pub detours_dropped: usize,
    /// Smoothing attempts given up because a knot certainly puts a body into a fixed object.
    pub smoothings_condemned: usize,
}

impl ScreenCounts {
    /// Adds `other`'s counts to these.
    pub fn add(&mut self, other: &ScreenCounts) {
        self.legs_free += other.legs_free;
        self.detours_dropped += other.detours_dropped;
        self.smoothings_condemned += other.smoothings_condemned;
    }
}

impl MovePlanner<'_> {
    /// Counts a screen's decision.
    fn count(&self, f: impl FnOnce(&mut ScreenCounts)) {
        let mut c = self.screens.get();
        f(&mut c);
        self.screens.set(c);
    }
}

/// Plans a move of `planner.body` to `planner.goal` starting at `t0`, committing the pushes and
/// blocker moves it needs into `tl` as it goes; the final motions are committed by the caller.
/// The steps, each in the module named after its job: push the rows (`push`), refuse a target
/// inside an object (`target`), search the waypoint map moving idle blockers aside when it cannot
/// get past them (`search`), build the plain route, smooth it (`smoothing`).
pub(crate) fn plan_move(
    planner: &MovePlanner<'_>,
    tl: &mut Timeline,
    t0: f64,
) -> Result<Planned, Failure> {
    let mut pushed = Vec::new();
    let (t_push, settled) = push::push_rows(planner, tl, t0, &mut pushed)?;
    // The pushed bodies lead and the mover follows as soon as it can brake behind them (issue 14
    // item 1); every plan is kept only if it follows its row neighbours brake-safely, else it is
    // planned again from later: when its straight move would follow brake-safely, after the
    // pushes, then after the neighbour it follows has come to rest.
    let mut start = follow::follow_start(planner, tl, t0, t_push)?;
    let mut last = None;
    for _ in 0..4 {
        let mut trial = tl.clone();
        let mut trial_pushed = pushed.clone();
        let planned = plan_from(planner, &mut trial, start, &settled, &mut trial_pushed);
        let next = match planned {
            Ok(p) => match follow::unsafe_neighbour(planner, &trial, &p.motions, p.start) {
                None => {
                    *tl = trial;
                    return Ok(p);
                }
                Some((b, n)) => {
                    let rest = trial.end_time(n).max(trial.own(n).end_time());
                    last = Some(Failure::from(Blockage::FollowsTooClosely {
                        body: planner.scene.body(b).id.clone(),
                        neighbour: planner.scene.body(n).id.clone(),
                    }));
                    // The earliest start of the straight move that follows brake-safely, when
                    // that is later; else after the pushes; else once the neighbour rests.
                    let straight = follow::follow_start(planner, tl, start, rest.max(t_push))?;
                    if straight > start + 1e-9 {
                        straight
                    } else if start < t_push {
                        t_push
                    } else {
                        rest
                    }
                }
            },
            Err(e) if start < t_push => {
                last = Some(e);
                t_push
            }
            Err(e) => return Err(e),
        };
        if next <= start {
            break;
        }
        start = next;
    }
    Err(last.unwrap_or_else(|| Blockage::PushesKeepColliding.into()))
}

/// The steps of [`plan_move`] after the pushes, with the mover starting at `t0`.
fn plan_from(
    planner: &MovePlanner<'_>,
    tl: &mut Timeline,
    t0: f64,
    settled: &State,
    pushed: &mut Vec<BodyId>,
) -> Result<Planned, Failure> {
    target::check_target(planner, tl, t0, settled)?;
    let (route, t0) = search::find_route(planner, tl, t0, settled, pushed)?;
    let plain = search::plain_route(planner, tl, t0, &route)?;
    let (motions, end, smoothed) = match smoothing::smooth(planner, tl, t0, &route, &plain)? {
        Some((motions, end)) => (motions, end, true),
        None => (plain.motions, plain.end, false),
    };
    Ok(Planned {
        start: t0,
        motions,
        end,
        smoothed,
        waits: plain.waits,
        evasions: plain.evasions,
        pushed: pushed.clone(),
        screens: planner.screens.get(),
    })
}
