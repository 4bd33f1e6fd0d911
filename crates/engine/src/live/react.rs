//! How the live engine reacts when a body stops, and how it keeps the controllers' queues equal
//! to its timeline.
//!
//! A reaction is a cascade that ends when nothing more has to stop:
//!
//! 1. every stopped body's committed motion is cut at its braking instant and the controllers'
//!    coordinated stop is appended (`gantry_dispatch::coordinated_stop`, the arithmetic the
//!    simulated controller uses); every statement that had motion on it after that instant has
//!    lost its motion;
//! 2. grips and releases those statements planned after their cut will not happen: the carries
//!    are taken back and the detector is built again from the kept facts;
//! 3. every other body that still has motion after now is checked again with the detector: if it
//!    would now collide, or if it carries motion of a statement that lost its motion, it loses
//!    its motion from the start of that statement — cut off there (`Dispatcher::truncate`) when
//!    that start is still ahead, so the statement running before it is untouched; braking at once
//!    when the statement is already under way (a statement is planned again whole).
//!
//! Then [`Shared::replay_and_hand_over`] plans every statement that lost its motion (and every
//! held one) again from the present, in submission order, and hands the new motion over.

use gantry_detect::{CollisionDetector, CollisionMoment, Obstacle, OwnMotion, Window};
use gantry_dispatch::{
    coordinated_stop, coordinated_stop_over, AxisPlan, DevicePlan, InterpolationSegment, MoveOrder,
    Start, TimedSegment, UpdateError,
};
use gantry_geometry::motion::{AxisMotion, BodyMotion, Segment};
use gantry_geometry::{BodyId, ObjectId, Scene};

use super::{
    Ending, LiveState, MoveReason, Phase, Shared, Span, StatementId, Stmt, StopCause, Stream,
    SAME_TIME,
};
use crate::error::{BrakingFailure, InternalError};
use crate::execute::own_axes;
use crate::timeline::{motion_end, Timeline};
use crate::{Action, EngineError, MoveSummary, Outcome};

/// The first instant at or after `from` at which `motion` moves on any axis.
fn first_motion_after(motion: &BodyMotion, from: f64) -> Option<f64> {
    motion.first_motion_after(from, SAME_TIME * 1e-3)
}

/// Whether `motion` moves after `t`.
fn moves_after(motion: &BodyMotion, t: f64) -> bool {
    first_motion_after(motion, t).is_some()
}

/// Below this (mm) a controller's position and the timeline's count as the same (the checker's
/// `SAME_MOTION_TOL`).
pub(crate) const SAME_POSITION: f64 = 1e-6;

/// Below this (mm) the position a controller reports at a stop and the timeline's count as the
/// same: rounding, not a drift. (A difference the checker would not see still matters at a stop:
/// the braking starts from the real velocity.)
pub(crate) const STOP_NOISE: f64 = 1e-9;

/// `motion` rewritten so that it ends at `real` at `t` instead of where it was planned, as the
/// controllers' drift model has it: from an instant `ta ≥ from` at which the axis stood still (at
/// `cₐ`), `cₐ + λ·(p − cₐ)` instead of `p`, with `λ = (real − cₐ)/(planned − cₐ)` positive and
/// the stretch's velocities and accelerations, scaled by `λ`, within `limits` (`[v_max, a_max]`;
/// always so when the axis fell short, `λ ≤ 1`). Returns it with how far it runs off the plan
/// before `t` at most, `|λ − 1|` times the stretch's reach from `cₐ`.
///
/// Which standstill: when the controller says how fast the axis really moves at `t` (`velocity`:
/// at a following error), the one whose scaled velocity at `t` comes closest to
/// that — a drift that began at an earlier standstill gives the same position with another
/// velocity, and the braking that follows starts from it (soak seed 2, case 10002: modelled from
/// the wrong one, the braking ended 0.26 mm off the controller's). Otherwise, and among equals,
/// the latest whose stretch never goes further from `cₐ` than it ends (so the rewritten motion is
/// nowhere further than `|real − planned|` from the plan), else the latest of the others (case
/// 18495: the drift began before a stretch that went past its end, 59 → 81.3 → 78.3 mm; the
/// rewrite then runs up to `|λ − 1|·reach` off the plan, which the returned bound states).
/// `None` if there is none (a drift the model does not explain).
fn drifted(
    motion: &AxisMotion,
    from: f64,
    t: f64,
    real: f64,
    limits: [f64; 2],
    velocity: Option<f64>,
) -> Option<(AxisMotion, f64)> {
    let planned = motion.position(t);
    let mut candidates = vec![from];
    candidates.extend(
        motion
            .segments()
            .iter()
            .map(|s| s.t0)
            .filter(|&t0| t0 > from && t0 < t),
    );
    // (ta, cₐ, λ, how far the rewrite runs off the plan, whether that is within |real − planned|),
    // the latest first.
    let explaining: Vec<(f64, f64, f64, f64, bool)> = candidates
        .into_iter()
        .rev()
        .filter_map(|ta| {
            if motion.velocity(ta).abs() > 1e-6 {
                return None;
            }
            let ca = motion.position(ta);
            let span = planned - ca;
            if span.abs() < SAME_POSITION {
                return None;
            }
            let lambda = (real - ca) / span;
            let [lo, hi] = motion.range_on(ta, t);
            let reach = (lo - ca).abs().max((hi - ca).abs());
            let within = lambda <= 1.0 || {
                let [v, a] = peaks(motion, ta, t);
                lambda * v <= limits[0] && lambda * a <= limits[1]
            };
            let tight = reach <= span.abs() * (1.0 + 1e-9) + 1e-9;
            (lambda > 0.0 && within).then_some((
                ta,
                ca,
                lambda,
                (lambda - 1.0).abs() * reach,
                tight,
            ))
        })
        .collect();
    // `min_by` keeps the first of equals: the latest.
    let chosen = match velocity {
        Some(v) => {
            let v_planned = motion.velocity(t);
            let off = |l: f64| (l * v_planned - v).abs();
            explaining
                .iter()
                .min_by(|x, y| off(x.2).total_cmp(&off(y.2)).then_with(|| y.4.cmp(&x.4)))
        }
        None => explaining
            .iter()
            .find(|e| e.4)
            .or_else(|| explaining.first()),
    };
    let &(ta, ca, lambda, off_plan, _) = chosen?;
    let mut out: Vec<Segment> = Vec::new();
    for seg in motion.segments() {
        if seg.t1 <= ta {
            out.push(*seg);
            continue;
        }
        let (head, tail) = if seg.t0 < ta {
            (Some(seg.rebased(seg.t0, ta)), seg.rebased(ta, seg.t1))
        } else {
            (None, *seg)
        };
        out.extend(head);
        let c = tail.c;
        out.push(Segment::new(
            tail.t0,
            tail.t1,
            [
                ca + lambda * (c[0] - ca),
                lambda * c[1],
                lambda * c[2],
                lambda * c[3],
            ],
        ));
    }
    Some((
        AxisMotion::new(out).ok()?,
        off_plan.max((real - planned).abs()),
    ))
}

/// The largest speed and acceleration of `motion` over `[from, to]` (exact for its cubic pieces:
/// the speed peaks at a piece's ends or where its acceleration vanishes, the acceleration at its
/// ends).
fn peaks(motion: &AxisMotion, from: f64, to: f64) -> [f64; 2] {
    let mut out = [0.0f64; 2];
    for s in motion.segments() {
        let (a, b) = (s.t0.max(from), s.t1.min(to));
        if b < a {
            continue;
        }
        let mut ts = vec![a, b];
        if s.c[3] != 0.0 {
            let tv = s.t0 - s.c[2] / (3.0 * s.c[3]);
            if tv > a && tv < b {
                ts.push(tv);
            }
        }
        for t in ts {
            out[0] = out[0].max(s.velocity(t).abs());
            out[1] = out[1].max(s.acceleration(t).abs());
        }
    }
    out
}

/// The timeline before a statement is planned, to see afterwards what planning it did.
pub(crate) struct Marks {
    ends: Vec<f64>,
    carries: usize,
    open: Vec<bool>,
}

impl Marks {
    pub(crate) fn of(tl: &Timeline) -> Marks {
        Marks {
            ends: (0..tl.priority.len())
                .map(|i| tl.end_time(BodyId(i as u32)))
                .collect(),
            carries: tl.carries.len(),
            open: tl.carries.iter().map(|c| c.until.is_none()).collect(),
        }
    }
}

/// What planning one statement added to the timeline.
#[derive(Clone, Debug)]
pub(crate) struct Planned {
    spans: Vec<Span>,
    window: [f64; 2],
    summaries: Vec<MoveSummary>,
    device: Option<BodyId>,
    grip: Option<(ObjectId, f64)>,
    release: Option<(ObjectId, f64)>,
}

impl Planned {
    /// What was planned into `tl` since `before` (statement summaries `summaries`, from `t0`).
    pub(crate) fn since(
        scene: &Scene,
        tl: &Timeline,
        before: &Marks,
        summaries: Vec<MoveSummary>,
        t0: f64,
    ) -> Planned {
        let mut spans = Vec::new();
        for b in scene.body_ids() {
            let end = tl.end_time(b);
            let was = before.ends[b.index()];
            if end > was {
                let from = first_motion_after(tl.own(b), was).unwrap_or(was);
                spans.push(Span {
                    body: b,
                    from,
                    to: end,
                });
            }
        }
        let mut window = [f64::INFINITY, f64::NEG_INFINITY];
        for r in summaries.iter().map(|s| &s.record) {
            window = [window[0].min(r.start), window[1].max(r.end)];
        }
        for s in &spans {
            window = [window[0].min(s.from), window[1].max(s.to)];
        }
        if window[0] > window[1] {
            window = [t0, t0];
        }
        let device = summaries
            .last()
            .and_then(|s| scene.body_id(&s.record.device));
        let grip = tl
            .carries
            .get(before.carries..)
            .and_then(|new| new.first())
            .map(|c| (c.object, c.from));
        let release = tl.carries.iter().enumerate().find_map(|(i, c)| {
            let was_open = before.open.get(i).copied().unwrap_or(true);
            match c.until {
                Some(u) if was_open => Some((c.object, u)),
                _ => None,
            }
        });
        Planned {
            spans,
            window,
            summaries,
            device,
            grip,
            release,
        }
    }

    /// Its planned start and end.
    pub(crate) fn window(&self) -> [f64; 2] {
        self.window
    }

    /// The waits in its route.
    pub(crate) fn waits(&self) -> usize {
        self.summaries.iter().map(|m| m.waits).sum()
    }

    /// Notes on every step that it was planned ahead of `statements` (active evading).
    pub(crate) fn note_ahead_of(&mut self, statements: &[String]) {
        for m in &mut self.summaries {
            m.ahead_of = statements.to_vec();
        }
    }

    /// The statement as planned now; `now` decides whether its first start is kept.
    pub(crate) fn apply(self, s: &mut Stmt, now: f64) {
        s.phase = Phase::Planned;
        s.spans = self.spans;
        s.window = self.window;
        s.records = self.summaries.iter().map(|m| m.record.clone()).collect();
        s.summaries = self.summaries;
        s.device = self.device.or(s.device);
        if self.grip.is_some() {
            s.grip = self.grip;
        }
        if self.release.is_some() {
            s.release = self.release;
        }
        if s.started.is_none_or(|t| t > now) {
            s.started = Some(s.window[0]);
        }
    }
}

/// The earliest start of motion in `tl` that the controllers do not have yet.
pub(crate) fn earliest_new_start(st: &LiveState, tl: &Timeline) -> f64 {
    (0..tl.priority.len())
        .filter_map(|i| first_motion_after(tl.own(BodyId(i as u32)), st.handed[i]))
        .fold(f64::INFINITY, f64::min)
}

/// Where a reaction's cut-offs go.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Cuts {
    /// To the dispatcher (truncating or stopping moves), and into the timeline.
    Dispatch,
    /// Only into the timeline: a trial on a copy of the live state (live/evading.rs), which
    /// never touches the controllers.
    Trial,
    /// Only into the timeline, a body that would brake braking from the present with the others:
    /// which bodies a stop makes brake, on a copy, so that they all brake at one instant
    /// ([`Shared::with_followers`]).
    Predict,
}

fn internal(detail: impl Into<InternalError>) -> EngineError {
    detail.into().for_request("")
}

impl Shared {
    pub(super) fn scene(&self) -> &Scene {
        &self.engine.scene
    }

    /// Asks the dispatcher to stop the streams of `bodies` (one present instant for all); returns
    /// each body with the instant it brakes from (the present for a body with nothing running).
    pub(crate) fn stop_bodies(
        &self,
        st: &mut LiveState,
        bodies: &[BodyId],
        reason: &str,
    ) -> Vec<(BodyId, f64)> {
        self.stop_bodies_along(st, bodies, &[], reason)
    }

    /// [`Shared::stop_bodies`], path-coherent: bodies that run one statement's path together at
    /// the present — an arm and its channel, the x of a path and its y and z — brake over their
    /// longest coordinated stop, each within its `a_max`, so the braked motion of all their axes
    /// stays on the path's tangent instead of leaving the collision-checked path (soak seed 2,
    /// cases 14123 and 8234: the arm at rest after 52 ms, its channel after 128 ms, the channel
    /// 0.05 mm into a box beside the path). `braked` are bodies this reaction braked already from
    /// the present (a faulted device): their braking is what it is, and its duration joins their
    /// partners'. The common duration is kept only if its braking meets nothing the devices' own
    /// stops would not (`coherent_durations`).
    fn stop_bodies_along(
        &self,
        st: &mut LiveState,
        bodies: &[BodyId],
        braked: &[(BodyId, f64)],
        reason: &str,
    ) -> Vec<(BodyId, f64)> {
        let mut ids = Vec::new();
        let mut idle = Vec::new();
        for &b in bodies {
            match st.streams[b.index()].as_mut() {
                Some(s) => {
                    s.stopping = true;
                    ids.push((b, s.id));
                }
                None => idle.push(b),
            }
        }
        let now = self.now();
        // Trailing first: the controllers are told one after the other, on a real-time clock a
        // little later each, so in a row moving one way the body behind must not brake after the
        // one ahead of it (brake-safe following assumes they brake together; the 16-client server
        // test on a 20× clock: a train of channels pushed up the beam, stopped front first, ran
        // 0.18 mm into itself).
        ids.sort_by(|(a, _), (b, _)| {
            let key = |b: BodyId| trailing_key(st.tl.own(b), now);
            key(*a).total_cmp(&key(*b))
        });
        let moving: Vec<BodyId> = ids.iter().map(|(b, _)| *b).collect();
        let over = self.coherent_durations(st, &moving, braked, now);
        let list: Vec<_> = ids.iter().map(|(_, id)| *id).collect();
        let instants = if list.is_empty() {
            Vec::new()
        } else {
            self.dispatcher.interrupt_all_over(&list, reason, &over)
        };
        let mut out: Vec<(BodyId, f64)> = ids
            .iter()
            .zip(instants)
            .map(|((b, _), r)| {
                let (t, honoured) = r.unwrap_or((now, 0.0));
                // A controller still braking from an earlier stop brakes on as it did (and says
                // from when): a common duration it honoured then still holds.
                if honoured > 0.0 {
                    st.brake_over[b.index()] = Some((t, honoured));
                } else if Self::remaining_over(st, *b, t) == 0.0 {
                    st.brake_over[b.index()] = None;
                }
                (*b, t)
            })
            .collect();
        // Their moves have ended: what is planned next starts a new one.
        for (b, _) in &ids {
            st.streams[b.index()] = None;
        }
        out.extend(idle.into_iter().map(|b| (b, now)));
        out
    }

    /// The cascade of a reaction (see the module documentation), starting from `stops` (bodies
    /// already stopped on the controllers, with their braking instants). Returns every body whose
    /// motion was cut, with the instant: braked from it, or cut off where a statement would have
    /// begun.
    pub(crate) fn react(
        &self,
        st: &mut LiveState,
        stops: Vec<(BodyId, f64)>,
        reason: &str,
    ) -> Result<Vec<(BodyId, f64)>, EngineError> {
        Ok(self
            .react_in(st, stops, reason, Cuts::Dispatch)?
            .unwrap_or_default())
    }

    /// [`Shared::react`], its cut-offs handed to the dispatcher or only written into `st`
    /// ([`Cuts`]). `None` from a trial that would have to brake a body.
    pub(crate) fn react_in(
        &self,
        st: &mut LiveState,
        stops: Vec<(BodyId, f64)>,
        reason: &str,
        cuts: Cuts,
    ) -> Result<Option<Vec<(BodyId, f64)>>, EngineError> {
        let n = self.scene().bodies.len();
        self.cascade(st, vec![None; n], stops, reason, cuts)
    }

    /// Adds to `brake` (bodies about to brake from the present) every body their braking would
    /// make brake too, found by the same cascade on a copy ([`Cuts::Predict`]), so that followers
    /// behind a stopped leader brake at the instant it does, as brake-safe following counts on,
    /// instead of after a detection pass — which on a real-time clock is later motion (the
    /// 16-client server test on a 20× clock: row neighbours and arms on the rail overlapping by
    /// up to 3.3 mm in the engine's own timeline).
    fn with_followers(
        &self,
        st: &LiveState,
        cut: &[Option<f64>],
        brake: &mut Vec<BodyId>,
        reason: &str,
    ) -> Result<(), EngineError> {
        let now = self.now();
        let mut copy = st.clone();
        let stops = brake.iter().map(|&b| (b, now)).collect();
        let predicted = self.cascade(&mut copy, cut.to_vec(), stops, reason, Cuts::Predict)?;
        for (b, _) in predicted.unwrap_or_default() {
            if !brake.contains(&b) {
                brake.push(b);
            }
        }
        Ok(())
    }

    /// [`Shared::react_in`] from `cut` (per body: from when its committed motion is gone, braked
    /// or cut off). In [`Cuts::Predict`] it returns the bodies it braked from the present.
    fn cascade(
        &self,
        st: &mut LiveState,
        mut cut: Vec<Option<f64>>,
        stops: Vec<(BodyId, f64)>,
        reason: &str,
        cuts: Cuts,
    ) -> Result<Option<Vec<(BodyId, f64)>>, EngineError> {
        let n = self.scene().bodies.len();
        let mut all = Vec::new();
        let mut braked_now = Vec::new();
        let mut pending = stops;
        for _round in 0..=2 * n + 1 {
            for (b, te) in pending.drain(..) {
                if cut[b.index()].is_some_and(|c| c <= te) {
                    continue;
                }
                cut[b.index()] = Some(te);
                all.push((b, te));
                self.model_stop(st, b, te, cuts)?;
            }
            let taken_back = self.take_back_carries(st, &cut)?;
            self.open_fingers(st, &cut, taken_back); // a gripper left inside (live/fingers.rs)
            self.take_back_tips(st, &cut)?; // tip changes likewise (live/tip_stops.rs)
            let now = self.now();
            let lose = self.what_to_lose(st, &cut, now)?;
            if lose.is_empty() {
                return Ok(Some(if cuts == Cuts::Predict {
                    braked_now
                } else {
                    all
                }));
            }
            // Cut off exactly where the lost motion begins when that is still ahead and the body
            // stands still there (the controllers then never see it); brake now otherwise.
            let margin = 0.5 * self.lead;
            let mut brake = Vec::new();
            for (b, t) in lose {
                let at_rest = self.at_rest(st, b, t);
                let stream = st.streams[b.index()];
                if cuts != Cuts::Dispatch {
                    // What the dispatcher would be asked, assumed granted: a cut-off still ahead
                    // (an empty move is forgotten, as below); a body that would brake ends a
                    // trial, and brakes from the present in a prediction.
                    if !(t > now + margin && at_rest) {
                        if cuts == Cuts::Trial {
                            return Ok(None);
                        }
                        braked_now.push((b, now));
                        pending.push((b, now));
                        continue;
                    }
                    if stream.is_some_and(|s| t <= s.start + SAME_TIME) {
                        st.streams[b.index()] = None;
                    }
                    pending.push((b, t));
                    continue;
                }
                match stream {
                    Some(s) if t > now + margin && at_rest => {
                        match self.dispatcher.truncate(s.id, t) {
                            // Cut at or before the start of a move that has not begun: nothing of
                            // it is left (the dispatcher accepted the cut, so by its own clock the
                            // move had not begun), yet it would hold the device until that start,
                            // and what is planned next may begin earlier — appended to it, it
                            // would begin before the move does (soak seed 2, case 4374). The empty
                            // move is ended now and forgotten, so the next hand-over starts a new
                            // one. Ending it stops nothing that moves, whenever the dispatcher
                            // gets to it: interrupting the move before it is emptied (79a880a)
                            // raced its start on a real clock and stopped a device that had begun
                            // while the timeline kept it at rest.
                            Ok(()) if t <= s.start + SAME_TIME => {
                                match self.dispatcher.interrupt(s.id, reason) {
                                    // Its `Failed` event finds no stream and is ignored.
                                    Ok(_) | Err(UpdateError::Finished { .. }) => {
                                        st.streams[b.index()] = None
                                    }
                                    Err(source) => {
                                        return Err(internal(InternalError::Refused {
                                            device: self.scene().body(b).id.clone(),
                                            source,
                                        }))
                                    }
                                }
                                pending.push((b, t));
                            }
                            Ok(()) => {
                                if let Some(s) = st.streams[b.index()].as_mut() {
                                    s.end = t;
                                }
                                pending.push((b, t));
                            }
                            // The controller failed during the cut: the dispatcher stopped the
                            // device, which brakes from `time`.
                            Err(UpdateError::Controller { time, .. }) => {
                                st.streams[b.index()] = None;
                                pending.push((b, time));
                            }
                            Err(_) => brake.push(b),
                        }
                    }
                    None if t > now + margin && at_rest => pending.push((b, t)),
                    _ => brake.push(b),
                }
            }
            if !brake.is_empty() {
                self.with_followers(st, &cut, &mut brake, reason)?;
            }
            let now = self.now();
            let from_now: Vec<(BodyId, f64)> = all
                .iter()
                .copied()
                .filter(|(_, te)| (te - now).abs() <= SAME_TIME)
                .collect();
            let braked = self.stop_bodies_along(st, &brake, &from_now, reason);
            pending.extend(braked);
        }
        Err(internal(InternalError::Unsettled))
    }

    /// The least braking duration of each of `bodies` (moving, to be stopped from `now`) for a
    /// path-coherent stop, in their order; 0 where its own coordinated stop is kept. The bodies
    /// of a statement's device chain (the device and those carrying it) with motion of that
    /// statement at `now` (planned, lost or paused: not ended) form a path; each
    /// brakes over the longest coordinated stop of its path, `braked` bodies (stopped from `now`
    /// already, their braking in the timeline) counting with theirs. Kept only when the braking
    /// of all `bodies` over those durations stays within the axes' ranges and meets nothing
    /// within its time, whether the other bodies run on or brake by their own stops; if it meets
    /// something, tried once more with the bodies the statements push or move aside braking as
    /// long as their pushers; else every body brakes by its own stop.
    fn coherent_durations(
        &self,
        st: &LiveState,
        bodies: &[BodyId],
        braked: &[(BodyId, f64)],
        now: f64,
    ) -> Vec<f64> {
        let none = vec![0.0; bodies.len()];
        if bodies.is_empty() || bodies.len() + braked.len() < 2 {
            return none;
        }
        let scene = self.scene();
        let n = scene.bodies.len();
        // Per body: its own coordinated stop's duration from `now`, or its modelled braking's.
        let mut own = vec![None; n];
        for &b in bodies {
            own[b.index()] = Some(self.own_stop_duration(st, b, now));
        }
        for &(b, te) in braked {
            if own[b.index()].is_none() {
                own[b.index()] = Some((motion_end(st.tl.own(b)) - te).max(0.0));
            }
        }
        // Braking longer goes further along the tangent: kept only if it stays within the axes'
        // ranges and meets nothing, whether every other body runs on or brakes from now by its
        // own stop too (a later round of the cascade may stop it: a channel pushed ahead on the
        // beam brakes by its own stop, and brake-safe following counted on its pusher's own stop
        // as well; soak seed 2, case 2289). Otherwise each device brakes by its own stop.
        let clear = |over: &Vec<f64>| {
            [false, true].into_iter().all(|others_brake| {
                self.braking_meets(st, bodies, over, now, others_brake)
                    .is_ok_and(|m| m == Some(false))
            })
        };
        let Some(over) = self.common_over(st, bodies, &own, now, false) else {
            return none;
        };
        if clear(&over) {
            return over;
        }
        // It meets something: once more with the bodies the statements push or move aside
        // braking as long as their pushers (soak seed 9, case 1641: an arm faulted on its way over
        // a box; its channel, braked by its own stop, stayed 0.9 mm inside the box, and braked
        // along its path's tangent over the arm's braking, it ran into the channels it pushed
        // ahead on the beam, which braked by their own stops; braked as long as it, they keep
        // ahead of it).
        match self.common_over(st, bodies, &own, now, true) {
            Some(wider) if clear(&wider) => wider,
            _ => none,
        }
    }

    /// The braking duration of each of `bodies` over the longest coordinated stop of every
    /// statement path it runs on at `now` (`own`: per body, its own stop's duration, or its
    /// modelled braking's), 0 where its own stop is kept; `None` when none brakes longer. A path is
    /// the statement's device and the bodies carrying it, and with `with_pushed` also the bodies
    /// the statement pushes or moves aside then.
    fn common_over(
        &self,
        st: &LiveState,
        bodies: &[BodyId],
        own: &[Option<f64>],
        now: f64,
        with_pushed: bool,
    ) -> Option<Vec<f64>> {
        let scene = self.scene();
        let n = scene.bodies.len();
        let mut common = own.to_vec();
        let paths: Vec<Vec<BodyId>> = st
            .stmts
            .iter()
            .filter(|s| matches!(s.phase, Phase::Planned | Phase::Lost | Phase::Paused { .. }))
            .map(|s| {
                // The addressed device and the bodies carrying it run its path; bodies it pushes
                // or moves aside run their own, brake-safe each on its own stop, unless they are
                // asked to brake with it (`with_pushed`).
                let on_path = |b: BodyId| {
                    with_pushed || s.device.is_some_and(|d| scene.chain(d).any(|c| c == b))
                };
                let mut members: Vec<BodyId> = s
                    .spans
                    .iter()
                    .filter(|sp| sp.from <= now + SAME_TIME && sp.to > now + SAME_TIME)
                    .map(|sp| sp.body)
                    .filter(|&b| own[b.index()].is_some() && on_path(b))
                    .collect();
                members.sort();
                members.dedup();
                members
            })
            .filter(|m| m.len() >= 2)
            .collect();
        if paths.is_empty() {
            return None;
        }
        for _ in 0..=n {
            let mut changed = false;
            for members in &paths {
                let m = members
                    .iter()
                    .filter_map(|b| common[b.index()])
                    .fold(0.0f64, f64::max);
                for b in members {
                    if common[b.index()].is_some_and(|d| d < m) {
                        common[b.index()] = Some(m);
                        changed = true;
                    }
                }
            }
            if !changed {
                break;
            }
        }
        let over: Vec<f64> = bodies
            .iter()
            .map(|b| {
                let (o, c) = (
                    own[b.index()].unwrap_or(0.0),
                    common[b.index()].unwrap_or(0.0),
                );
                if c > o * (1.0 + 1e-12) + 1e-12 {
                    c
                } else {
                    0.0
                }
            })
            .collect();
        (!over.iter().all(|&d| d == 0.0)).then_some(over)
    }

    /// How long what is left of `b`'s braking over a common duration lasts from `te`, if `b`
    /// brakes so then (0 otherwise): a stop modelled again from inside such a braking goes on
    /// with it, as its controller's does.
    fn remaining_over(st: &LiveState, b: BodyId, te: f64) -> f64 {
        st.brake_over[b.index()]
            .filter(|&(t0, d)| te >= t0 - SAME_TIME && te < t0 + d - SAME_TIME)
            .map_or(0.0, |(t0, d)| t0 + d - te.max(t0))
    }

    /// The duration of `b`'s own coordinated stop from `t` on its timeline velocity.
    fn own_stop_duration(&self, st: &LiveState, b: BodyId, t: f64) -> f64 {
        let (velocity, a_max) = self.stop_inputs(st.tl.own(b), b, t);
        coordinated_stop(&velocity, &a_max).map_or(0.0, |s| s.duration)
    }

    /// What the coordinated stop of `b` from `t` brakes from: its own axes' velocities in `own`
    /// and their `a_max`, in its controller's order.
    fn stop_inputs(&self, own: &BodyMotion, b: BodyId, t: f64) -> (Vec<f64>, Vec<f64>) {
        let scene = self.scene();
        let body = scene.body(b);
        let axes = own_axes(scene, b.index());
        let velocity = axes
            .iter()
            .map(|a| own.axes[a.index()].velocity(t))
            .collect();
        let a_max = axes
            .iter()
            .map(|a| body.axes[a.index()].map_or(f64::INFINITY, |l| l.a_max))
            .collect();
        (velocity, a_max)
    }

    /// Whether `bodies`, braking from `now` each over at least its entry of `over` (0: its own
    /// stop), would meet anything (outside the carries' exemptions) before they are all at rest
    /// — with every other body that moves after `now` braking from `now` by its own stop too
    /// when `others_brake`; `None` if one would come to rest outside an own axis' range.
    fn braking_meets(
        &self,
        st: &LiveState,
        bodies: &[BodyId],
        over: &[f64],
        now: f64,
        others_brake: bool,
    ) -> Result<Option<bool>, EngineError> {
        let scene = self.scene();
        let mut tl = st.tl.clone();
        let mut rest = now;
        if others_brake {
            for c in scene.body_ids() {
                if bodies.contains(&c)
                    || own_axes(scene, c.index()).is_empty()
                    || !moves_after(tl.own(c), now)
                {
                    continue;
                }
                let over = Self::remaining_over(st, c, now);
                let motion = self.braked_motion(tl.own(c), c, now, over)?;
                let priority = tl.priority[c.index()];
                tl.commit(c, motion, priority).map_err(internal)?;
            }
        }
        for (&b, &d) in bodies.iter().zip(over) {
            let motion = self.braked_motion(tl.own(b), b, now, d)?;
            let end = motion_end(&motion);
            let body = scene.body(b);
            for a in own_axes(scene, b.index()) {
                let Some(limits) = body.axis(a) else { continue };
                let p = motion.axes[a.index()].position(end);
                if p < limits.range[0] - SAME_POSITION || p > limits.range[1] + SAME_POSITION {
                    return Ok(None);
                }
            }
            rest = rest.max(end);
            let priority = tl.priority[b.index()];
            tl.commit(b, motion, priority).map_err(internal)?;
        }
        for &b in bodies {
            let moments = tl
                .detector
                .sorted_collision_moments(
                    b,
                    &[OwnMotion::new(b, tl.own(b).clone())],
                    Window::from(now),
                )
                .map_err(internal)?;
            if moments
                .iter()
                .any(|m| m.contact <= rest + SAME_TIME && !self.exempted(&tl, m))
            {
                return Ok(Some(true));
            }
        }
        Ok(Some(false))
    }

    /// `own` cut at `te` and braked from there by the coordinated stop of `b`'s own axes over at
    /// least `over` seconds (the arithmetic of the simulated controller).
    fn braked_motion(
        &self,
        own: &BodyMotion,
        b: BodyId,
        te: f64,
        over: f64,
    ) -> Result<BodyMotion, EngineError> {
        let scene = self.scene();
        let axes = own_axes(scene, b.index());
        let body = scene.body(b);
        let (velocity, a_max) = self.stop_inputs(own, b, te);
        let braking = |source: BrakingFailure| {
            internal(InternalError::Braking {
                body: body.id.clone(),
                source,
            })
        };
        let stop = coordinated_stop_over(&velocity, &a_max, over).map_err(|e| braking(e.into()))?;
        let mut new = own.axes.clone();
        for (k, a) in axes.iter().enumerate() {
            let i = a.index();
            let mut m: AxisMotion = own.axes[i].until(te);
            if let Some(seg) = stop.segments.get(k).copied().flatten() {
                let p = m.position(te);
                let s = Segment::new(te, te + seg.duration(), [p, seg.b, seg.c, seg.d]);
                m.push(s).map_err(|e| braking(e.into()))?;
            }
            new[i] = m;
        }
        Ok(BodyMotion::from_axes(new))
    }

    /// Every body that still has committed motion it must lose, with the instant from which: the
    /// start of a statement's motion that was lost (its statement is no longer planned), or of the
    /// statement whose motion would now collide.
    fn what_to_lose(
        &self,
        st: &LiveState,
        cut: &[Option<f64>],
        now: f64,
    ) -> Result<std::collections::BTreeMap<BodyId, f64>, EngineError> {
        let mut lose = std::collections::BTreeMap::new();
        let mut offer = |b: BodyId, t: f64| {
            lose.entry(b)
                .and_modify(|x: &mut f64| *x = x.min(t))
                .or_insert(t);
        };
        let gone = |b: BodyId, t: f64| cut[b.index()].is_some_and(|c| c <= t + SAME_TIME);
        for s in &st.stmts {
            if matches!(s.phase, Phase::Planned | Phase::Ended(Outcome::Done)) {
                continue;
            }
            for sp in &s.spans {
                let start = sp.from.max(now);
                if sp.to > now && !gone(sp.body, start) && moves_after(st.tl.own(sp.body), start) {
                    offer(sp.body, start);
                }
            }
        }
        for c in self.scene().body_ids() {
            if gone(c, now) || !moves_after(st.tl.own(c), now) {
                continue;
            }
            if let Some(contact) = self.first_contact(st, c, now)? {
                // From the start of the statement that would collide (it is at rest there).
                let start = st
                    .stmts
                    .iter()
                    .filter(|s| s.phase == Phase::Planned)
                    .flat_map(|s| s.spans.iter())
                    .filter(|sp| sp.body == c && sp.from <= contact + SAME_TIME && contact <= sp.to)
                    .map(|sp| sp.from)
                    .reduce(f64::min)
                    .unwrap_or(now)
                    .max(now);
                offer(c, start);
            }
        }
        Ok(lose)
    }

    /// Whether `b` stands still at `t` (a statement boundary): it can be cut off there without
    /// braking.
    fn at_rest(&self, st: &LiveState, b: BodyId, t: f64) -> bool {
        let own = st.tl.own(b);
        own.axes
            .iter()
            .all(|a| a.velocity(t).abs() < 1e-6 && a.velocity(t - 1e-9).abs() < 1e-3)
    }

    /// Writes the controllers' coordinated stop of `b` from `te` into the timeline; every planned
    /// statement with motion on `b` after `te` has lost it. Only `cuts` to the dispatcher read the
    /// controller (a trial or a prediction on a copy has nothing to reconcile).
    fn model_stop(
        &self,
        st: &mut LiveState,
        b: BodyId,
        te: f64,
        cuts: Cuts,
    ) -> Result<(), EngineError> {
        let scene = self.scene();
        // A stop from the present: where the controller really is then is the truth the braking
        // starts from (a drift in progress ends at the cut, see `reconcile`). Only a reading of
        // that instant: on a real-time clock the controller is read later, already braking, and
        // its position then is no drift (the 16-client server test on a 20× clock: such readings,
        // taken for drifts, scaled a pushed roma's and mca96's motion by up to 3.5e-5).
        let from_now = (te - self.now()).abs() <= SAME_TIME;
        if cuts == Cuts::Dispatch && from_now && !own_axes(scene, b.index()).is_empty() {
            if let Ok(reading) = self.dispatcher.status(&scene.body(b).id) {
                if (reading.time - te).abs() <= SAME_TIME {
                    self.reconcile(st, b, te, &reading.position, STOP_NOISE)?;
                }
            }
        }
        let own = st.tl.own(b).clone();
        // Braked over a common duration with the other devices of its path (`stop_bodies_along`)
        // when its controller honoured one for this stop; modelled again from later inside that
        // braking (a later reaction finds the body still moving), the braking goes on as it was
        // over what is left of it, as the controller's does — its own stop from there would
        // brake harder than the controller.
        let over = Self::remaining_over(st, b, te);
        let braked = self.braked_motion(&own, b, te, over)?;
        // The record of a common braking stays as the controller's braking is: from its start,
        // over its whole duration. Modelled again from inside it, or cut at or after its end (the
        // start of what was planned after it), a later reaction may still model the stop from
        // any instant of it — a controller still braking reports the braking's start (soak seed
        // 2, case 12904: a device that refused its next move at once had its partner braked again
        // from the same instant by its own, shorter stop, 9.8 mm short of where its controller
        // came to rest; seed 3, case 13318: re-modelled from inside, the record started there,
        // and the controller's report of the original start found none, 3.3 mm off). Only a cut
        // before the braking began takes it away.
        st.brake_over[b.index()] = st.brake_over[b.index()].filter(|&(t0, _)| te >= t0 - SAME_TIME);
        let priority = st.tl.priority[b.index()];
        st.tl.commit(b, braked, priority).map_err(internal)?;
        // The stream stays as it is: one the dispatcher stopped is forgotten by `stop_bodies` (or
        // the event that reported the stop); one cut off in the future runs on to the cut, and
        // what is planned next extends it from there.
        st.handed[b.index()] = motion_end(st.tl.own(b));
        // Braked from the present: it stands still from the end of its braking on (a cut still
        // ahead leaves what runs before it as it was, drift included).
        if te <= self.now() + SAME_TIME {
            st.rested[b.index()] = st.rested[b.index()].max(motion_end(st.tl.own(b)));
        }
        let after = st.tl.own(b);
        for s in &mut st.stmts {
            if s.phase != Phase::Planned {
                continue;
            }
            let moves_b = s
                .spans
                .iter()
                .any(|sp| sp.body == b && sp.to > te + SAME_TIME);
            // A statement of a device riding on `b` (an arm's channel) counts on where `b` stands
            // at its end — an earlier statement's motion of `b` put it there, and that is what the
            // cut may have taken away: then its target no longer holds, and it is planned again.
            let rides_on_b = s.window[1] > te + SAME_TIME
                && s.device.is_some_and(|d| scene.chain(d).any(|x| x == b))
                && moved_elsewhere(&own, after, s.window[1]);
            if moves_b || rides_on_b {
                s.phase = Phase::Lost;
            }
        }
        Ok(())
    }

    /// The controllers report `b`'s own axes at `real` at `t` — at rest at the end of its move, or
    /// where a following error latched, or a stop from the present — and the engine takes that as
    /// truth: every axis that is off the timeline by more than `threshold` gets its motion since `b` last stood still
    /// rewritten to end there ([`drifted`]); carried objects follow (their tracks derive from the
    /// carrier). Statements that ended on that stretch record how far their end moved, or for an
    /// end before `t` at least the controller's following-error limit (the tolerance of their
    /// target in the report). The caller then cuts `b` at `t` through the stop
    /// path (`react`, after `lose_riders` for a body at rest, or braking for a following error or
    /// a reading mid-motion),
    /// which takes the motion of `b`'s later statements away, re-checks every other body against
    /// where `b` really is and plans the lost statements again. Returns whether anything was off.
    pub(crate) fn reconcile(
        &self,
        st: &mut LiveState,
        b: BodyId,
        t: f64,
        real: &[f64],
        threshold: f64,
    ) -> Result<bool, EngineError> {
        self.reconcile_moving(st, b, t, real, threshold, None)
    }

    /// [`Shared::reconcile`], told also the real velocity of own axis `k` at `t` (`velocity`:
    /// `(k, v)`, from a following error or a reading mid-motion), which decides between drifts
    /// that explain the position alike ([`drifted`]).
    pub(crate) fn reconcile_moving(
        &self,
        st: &mut LiveState,
        b: BodyId,
        t: f64,
        real: &[f64],
        threshold: f64,
        velocity: Option<(usize, f64)>,
    ) -> Result<bool, EngineError> {
        let scene = self.scene();
        let own = st.tl.own(b).clone();
        let from = st.rested[b.index()].min(t);
        let mut axes = own.axes.clone();
        let mut changed = false;
        for (k, a) in own_axes(scene, b.index()).iter().enumerate() {
            let Some(&r) = real.get(k) else { continue };
            let m = &own.axes[a.index()];
            let planned = m.position(t);
            if (r - planned).abs() <= threshold {
                continue;
            }
            let limits = scene
                .body(b)
                .axis(*a)
                .map_or([f64::INFINITY; 2], |l| [l.v_max, l.a_max]);
            let hint = velocity.filter(|(j, _)| *j == k).map(|(_, v)| v);
            let explained = drifted(m, from, t, r, limits, hint);
            if explained.is_none() && (r - planned).abs() <= SAME_POSITION {
                // Below what any check can see and explained by no drift: the dispatcher's joint
                // tolerance (nanoseconds where it joins segments), not a drift. The timeline
                // stands (soak seed 3, case 13528: an encoder fault read 2.2e-7 mm off, which
                // was an internal error that failed every open statement).
                continue;
            }
            let (rewritten, off_plan) = explained.ok_or_else(|| {
                internal(InternalError::Drift {
                    body: scene.body(b).id.clone(),
                    axis: *a,
                    planned,
                    real: r,
                    time: t,
                })
            })?;
            axes[a.index()] = rewritten;
            st.drifts[b.index()] = st.drifts[b.index()].max(off_plan);
            changed = true;
        }
        if !changed {
            return Ok(false);
        }
        let rides = |d: Option<BodyId>| d.is_some_and(|d| scene.chain(d).any(|x| x == b));
        // The instants at which statements riding on `b` end (a step, or the whole statement) on
        // the rewritten stretch, with where their device stood there as planned.
        let ends_on_it: Vec<(usize, f64, [f64; 3])> = (0..st.stmts.len())
            .filter(|&k| rides(st.stmts[k].device))
            .flat_map(|k| {
                let s = &st.stmts[k];
                let ends = s.records.iter().map(|r| r.end).chain([s.window[1]]);
                ends.filter(|&e| e > from - SAME_TIME && e <= t + SAME_TIME)
                    .map(move |e| (k, e))
                    .collect::<Vec<_>>()
            })
            .filter_map(|(k, e)| {
                let d = st.stmts[k].device?;
                Some((k, e, scene.absolute_origin(d, &st.tl.state_at(e))))
            })
            .collect();
        let priority = st.tl.priority[b.index()];
        st.tl
            .commit(b, BodyMotion::from_axes(axes), priority)
            .map_err(internal)?;
        // An end before `t` moved by what the rewrite says, but the drift may have begun before the
        // stretch the rewrite puts it on: there the controller's following-error limit bounds it.
        let limit = super::following_error_limit(scene, b);
        for (k, e, before) in ends_on_it {
            let Some(d) = st.stmts[k].device else {
                continue;
            };
            let after = scene.absolute_origin(d, &st.tl.state_at(e));
            let mut moved = (0..3)
                .map(|i| (after[i] - before[i]).abs())
                .fold(0.0, f64::max);
            if e < t - SAME_TIME {
                moved = moved.max(limit);
            }
            let s = &mut st.stmts[k];
            s.tolerance = s.tolerance.max(moved);
        }
        Ok(true)
    }

    /// After `b` was found off its plan at `t` at rest: planned statements of devices riding on
    /// `b` that end later counted on where `b` was to stand, and lose their motion.
    pub(crate) fn lose_riders(&self, st: &mut LiveState, b: BodyId, t: f64) {
        let scene = self.scene();
        for s in &mut st.stmts {
            if s.phase == Phase::Planned
                && s.device != Some(b)
                && s.device.is_some_and(|d| scene.chain(d).any(|x| x == b))
                && s.window[1] > t + SAME_TIME
            {
                s.phase = Phase::Lost;
            }
        }
    }

    /// Grips and releases planned after a statement's cut will not happen: takes them back (the
    /// carry goes, or stays open) and builds the detector again when any did.
    fn take_back_carries(
        &self,
        st: &mut LiveState,
        stopped: &[Option<f64>],
    ) -> Result<Vec<crate::timeline::Carry>, EngineError> {
        let mut changed = false;
        let mut removed = Vec::new();
        let mut kept_held = Vec::new();
        let LiveState { stmts, tl, .. } = st;
        for s in stmts.iter_mut() {
            if matches!(s.phase, Phase::Planned | Phase::Ended(_)) {
                continue;
            }
            let Some(cut) = s
                .spans
                .iter()
                .filter_map(|sp| stopped[sp.body.index()])
                .reduce(f64::min)
            else {
                continue;
            };
            if s.grip.is_some_and(|g| g.1 > cut + SAME_TIME) {
                removed.extend(take_back_grip(&mut tl.carries, s));
                changed = true;
            } else if let Some((o, until)) = s.release.filter(|r| r.1 > cut + SAME_TIME) {
                if let Some(c) = tl
                    .carries
                    .iter_mut()
                    .find(|c| c.object == o && c.until == Some(until))
                {
                    c.until = None;
                    c.exempt[1] = f64::INFINITY;
                }
                kept_held.push((o, until));
                s.release = None;
                changed = true;
            }
        }
        // A grip of the object planned after a release taken back would take what is still held
        // (soak seed 10, cases 10050 and 15134: `move plate0, site0` was stopped before letting
        // go, while `take arm0/g/1 plate0` was planned to take the plate again where it was put:
        // two holds of one plate, an internal error of the reaction). Taken back too, whatever
        // the statement's state; one still planned is planned again.
        for s in stmts.iter_mut() {
            let Some((o, from)) = s.grip else { continue };
            let after = kept_held
                .iter()
                .any(|&(k, until)| k == o && from > until - SAME_TIME);
            if !after || s.phase == Phase::Ended(Outcome::Done) {
                continue;
            }
            removed.extend(take_back_grip(&mut tl.carries, s));
            if s.phase == Phase::Planned {
                s.phase = Phase::Lost;
            }
        }
        if changed {
            st.tl = st.tl.rebuilt(self.scene()).map_err(internal)?;
        }
        Ok(removed)
    }

    /// When `c`'s committed motion from `now` on would first collide with anything (outside the
    /// carries' exempt intervals), if it would.
    fn first_contact(
        &self,
        st: &LiveState,
        c: BodyId,
        now: f64,
    ) -> Result<Option<f64>, EngineError> {
        let moments = st
            .tl
            .detector
            .sorted_collision_moments(
                c,
                &[OwnMotion::new(c, st.tl.own(c).clone())],
                Window::from(now),
            )
            .map_err(internal)?;
        Ok(moments
            .iter()
            .find(|m| !self.exempted(&st.tl, m))
            .map(|m| m.contact))
    }

    /// A gripper chain touching the object it grips, inside that hold's exempt interval.
    fn exempted(&self, tl: &Timeline, m: &CollisionMoment) -> bool {
        let scene = self.scene();
        let Obstacle::Object(o) = m.obstacle else {
            return false;
        };
        let chain = |g: BodyId| m.body == g || scene.related(m.body, g);
        // An overlap that begins where an exemption ends is not inside it (soak seed 2 case 6946:
        // a free whose way up was refused at its start kept a later move sideways of the gripper
        // still inside the plate, its contact at the release excused by the hold's exemption).
        let inside = |e: [f64; 2]| {
            m.contact >= e[0] - SAME_TIME
                && (m.contact < e[1] - SAME_TIME
                    || (e[1] - e[0] <= SAME_TIME && m.contact <= e[1] + SAME_TIME))
        };
        tl.carries
            .iter()
            .any(|c| c.object == o && chain(c.gripper) && inside(c.exempt))
            // An open exemption (the gripper still inside, not backed out yet) excuses nothing:
            // no motion of its chain may be kept through the object (live/fingers.rs).
            || tl.fingers.iter().any(|f| {
                f.object == o && f.exempt[1].is_finite() && chain(f.gripper) && inside(f.exempt)
            })
    }

    /// The devices statements must not move now, with why: those of paused statements.
    pub(crate) fn blocked(&self, st: &LiveState) -> Vec<(BodyId, Blocking)> {
        st.stmts
            .iter()
            .filter(|s| matches!(s.phase, Phase::Paused { .. }))
            .filter_map(|s| {
                s.device.map(|d| {
                    (
                        d,
                        Blocking {
                            blocker: s.id,
                            request: s.statement.text.clone(),
                            paused: true,
                        },
                    )
                })
            })
            .collect()
    }

    /// Why a statement addressed to `device` must wait, if it must.
    pub(crate) fn blocking_reason(
        &self,
        blocked: &[(BodyId, Blocking)],
        device: Option<BodyId>,
    ) -> Option<MoveReason> {
        let scene = self.scene();
        let d = device?;
        blocked
            .iter()
            .find(|(b, _)| *b == d || scene.related(*b, d))
            .map(|(b, why)| MoveReason::WaitsFor {
                device: scene.body(*b).id.clone(),
                blocker: why.blocker,
                request: why.request.clone(),
                paused: why.paused,
                moved: false,
            })
    }

    /// Why a planned statement may not run now: it would move a blocked device.
    pub(crate) fn moves_blocked(
        &self,
        blocked: &[(BodyId, Blocking)],
        planned: &Planned,
    ) -> Option<MoveReason> {
        let mut reason = planned
            .spans
            .iter()
            .find_map(|sp| self.blocking_reason(blocked, Some(sp.body)))?;
        if let MoveReason::WaitsFor { moved, .. } = &mut reason {
            *moved = true;
        }
        Some(reason)
    }

    /// Plans every lost and held statement again (in submission order) and hands the new motion
    /// over; planned again from a later present if planning took longer than the lead.
    pub(crate) fn replay_and_hand_over(&self, st: &mut LiveState) -> Result<(), EngineError> {
        for attempt in 0..super::ATTEMPTS {
            let saved = (st.tl.clone(), st.stmts.clone());
            self.replay(st, attempt);
            if self.late(attempt, earliest_new_start(st, &st.tl)) {
                (st.tl, st.stmts) = saved;
                continue;
            }
            self.hand_over(st)?;
            self.settle(st, self.now());
            return Ok(());
        }
        Err(internal(InternalError::Late {
            attempts: super::ATTEMPTS,
            last_lead_ms: self.lead_of(super::ATTEMPTS - 1) * 1e3,
        }))
    }

    /// Plans the lost and held statements again from the present, in submission order; one that
    /// cannot be planned, or queues behind one that cannot, is held with the reason.
    pub(super) fn replay(&self, st: &mut LiveState, attempt: u32) {
        let now = self.planning_now(attempt);
        let order: Vec<usize> = (0..st.stmts.len())
            .filter(|&k| matches!(st.stmts[k].phase, Phase::Lost | Phase::Held { .. }))
            .collect();
        let mut blocked = self.blocked(st);
        // Grippers a stop left inside an object back out first (live/fingers.rs).
        self.fingers_out(st, now, &blocked);
        if order.is_empty() {
            return;
        }
        let mut i = 0;
        while i < order.len() {
            let request = st.stmts[order[i]].request;
            let mut j = i;
            while j < order.len() && st.stmts[order[j]].request == request {
                j += 1;
            }
            let group = &order[i..j];
            let addressed: Vec<BodyId> = group.iter().filter_map(|&k| st.stmts[k].device).collect();
            let t0 = self.engine.group_start(&st.tl, addressed, now);
            for &k in group {
                let device = st.stmts[k].device;
                if let Some(reason) = self.blocking_reason(&blocked, device) {
                    self.hold(st, k, reason, &mut blocked);
                    continue;
                }
                // After every earlier statement of its request whose target it would undo.
                let me = &st.stmts[k];
                let t0 = st
                    .stmts
                    .iter()
                    .filter(|s| s.request == me.request && s.id < me.id)
                    .filter(|s| matches!(s.phase, Phase::Planned | Phase::Ended(Outcome::Done)))
                    .filter(|s| self.engine.undoes(&me.statement, &s.statement))
                    .map(|s| s.window[1])
                    .fold(t0, f64::max);
                let mut tl = st.tl.clone();
                st.running_records_into(&mut tl, now);
                let before = Marks::of(&tl);
                match self.plan_remaining(&mut tl, &st.stmts[k], t0) {
                    Ok(summaries) => {
                        let planned = Planned::since(self.scene(), &tl, &before, summaries, t0);
                        if let Some(reason) = self.moves_blocked(&blocked, &planned) {
                            self.hold(st, k, reason, &mut blocked);
                            continue;
                        }
                        tl.moves.clear();
                        st.tl = tl;
                        planned.apply(&mut st.stmts[k], self.now());
                    }
                    // Blocked by something that may move away: hold and try again later.
                    Err(e @ EngineError::Unreachable { .. }) => {
                        self.hold(st, k, MoveReason::Planning(Box::new(e)), &mut blocked)
                    }
                    // Impossible whatever moves (nothing to free, a gripper already holding): it
                    // fails now rather than waiting forever; what queued behind it goes on.
                    Err(e) => {
                        let now = self.now();
                        self.end_stmt(
                            st,
                            k,
                            Ending::Failed(MoveReason::Planning(Box::new(e))),
                            now,
                            now,
                        );
                    }
                }
            }
            i = j;
        }
    }

    fn hold(
        &self,
        st: &mut LiveState,
        k: usize,
        reason: MoveReason,
        blocked: &mut Vec<(BodyId, Blocking)>,
    ) {
        let s = &mut st.stmts[k];
        if let Some(d) = s.device {
            blocked.push((d, Blocking::held(s.id, &s.statement.text)));
        }
        s.phase = Phase::Held { reason };
        s.spans.clear();
    }

    /// What is left of a statement, planned into `tl` from `t0`: all of it, except the steps of a
    /// take or free that have happened (a kept grip leaves nothing; a kept release leaves the way
    /// back up).
    fn plan_remaining(
        &self,
        tl: &mut Timeline,
        s: &Stmt,
        t0: f64,
    ) -> Result<Vec<MoveSummary>, EngineError> {
        match (&s.statement.action, s.grip, s.release, s.device) {
            (Action::Take { .. }, Some(_), _, _) => Ok(Vec::new()),
            (Action::Free { .. } | Action::Transfer { .. }, _, Some((o, _)), Some(g)) => {
                self.engine.plan_retreat(tl, &s.statement, g, o, t0)
            }
            _ => self.engine.plan_statement(tl, &s.statement, t0),
        }
    }

    /// Hands every body's committed motion that the controllers do not have yet to the dispatcher:
    /// appended to the body's running move, or as a new move starting exactly when it begins.
    /// Every axis is handed over gap-free (holds where it stands still), cut at the body's
    /// statement boundaries, so that a later statement can be cut off exactly where it begins
    /// (`Dispatcher::truncate`) without touching the one before it.
    ///
    /// A controller may refuse an extension ([`UpdateError::Controller`]): the dispatcher has then
    /// ended that body's move and its device brakes from the instant it reports. That is a stop
    /// like a fault: once every other body is handed over, [`Shared::on_stopped`] writes the
    /// braking into the timeline, fails the statements addressed to the body that lose motion
    /// (with the refusal as their reason) and plans the others again.
    pub(crate) fn hand_over(&self, st: &mut LiveState) -> Result<(), EngineError> {
        let refused = self.hand_over_streams(st)?;
        for (b, te, reason) in refused {
            self.on_stopped(st, b, te, &reason)?;
        }
        Ok(())
    }

    /// [`Shared::hand_over`] without the reaction to refusals: returns each body whose extension
    /// its controller refused, with the instant its device brakes from and the reason.
    fn hand_over_streams(
        &self,
        st: &mut LiveState,
    ) -> Result<Vec<(BodyId, f64, MoveReason)>, EngineError> {
        let scene = self.scene();
        let now = self.now();
        let mut refused = Vec::new();
        for b in scene.body_ids() {
            let i = b.index();
            let axes = own_axes(scene, i);
            if axes.is_empty() {
                continue;
            }
            let own = st.tl.own(b);
            let end = motion_end(own);
            let from = st.handed[i];
            let Some(first) = first_motion_after(own, from) else {
                st.handed[i] = from.max(end);
                continue;
            };
            let cuts: Vec<f64> = st
                .stmts
                .iter()
                .filter(|s| s.phase == Phase::Planned)
                .flat_map(|s| s.spans.iter())
                .filter(|sp| sp.body == b)
                .flat_map(|sp| [sp.from, sp.to])
                .collect();
            let plan = |start: f64, origin: f64| -> Vec<AxisPlan> {
                axes.iter()
                    .enumerate()
                    .map(|(k, a)| AxisPlan {
                        axis: k,
                        segments: axis_pieces(&own.axes[a.index()], start, end, &cuts, origin),
                    })
                    .filter(|p| !p.segments.is_empty())
                    .collect()
            };
            let device = &scene.body(b).id;
            let mut handed = false;
            // Appending continues the running move from its end; a move that has ended (or is
            // about to, before the dispatcher could take more) is followed by a new one.
            if let Some(stream) = st.streams[i].filter(|_| from >= now) {
                match self.dispatcher.extend(stream.id, plan(from, stream.start)) {
                    Ok(()) => handed = true,
                    // Ended before the motion handed to it (by the clock now, read after the
                    // refusal: on a real one a move that just ended on time is no such case): it
                    // failed — a controller faulted while idle refuses a move at once — and its
                    // `Failed` event, still to come, finds the stream and makes the engine react
                    // from where the body really is. Handed over now, a new move would begin
                    // where the failed one was to end (soak seed 8, case 14605: `arm1/2` ran its
                    // next statement from 12.5 mm off, which the engine took for a drift).
                    Err(UpdateError::Finished { .. }) if stream.end > self.now() + SAME_TIME => {
                        continue
                    }
                    Err(UpdateError::Finished { .. } | UpdateError::Late { .. }) => {
                        st.streams[i] = None
                    }
                    Err(UpdateError::Controller { source, time, .. }) => {
                        // The move has ended (its `Failed` event finds no stream and is
                        // ignored); its braking is modelled by the caller.
                        st.streams[i] = None;
                        let error = gantry_dispatch::MoveError::ControllerRejected {
                            device: device.clone(),
                            source,
                        };
                        let cause = StopCause::Failed {
                            cause: gantry_dispatch::FailCause::from(&error),
                            message: error.to_string(),
                        };
                        let reason = MoveReason::Stopped {
                            body: device.clone(),
                            time,
                            cause,
                        };
                        refused.push((b, time, reason));
                        continue;
                    }
                    Err(source) => {
                        return Err(internal(InternalError::Refused {
                            device: device.clone(),
                            source,
                        }))
                    }
                }
            }
            if !handed {
                let plan = DevicePlan {
                    device: device.clone(),
                    axes: plan(first, first),
                };
                let result = self
                    .dispatcher
                    .submit_group(vec![MoveOrder::new(plan)], Start::Exactly(first))
                    .map_err(|source| {
                        internal(InternalError::Dispatch {
                            device: Some(device.clone()),
                            source,
                        })
                    })?;
                let id = result
                    .first()
                    .map(|r| r.id())
                    .ok_or_else(|| internal(InternalError::NoMove))?;
                st.streams[i] = Some(Stream {
                    id,
                    start: first,
                    end,
                    stopping: false,
                });
            }
            if let Some(s) = st.streams[i].as_mut() {
                s.end = end;
            }
            st.handed[i] = end;
        }
        Ok(refused)
    }
}

/// Takes back `s`'s grip (and with it its release): the statement grips nothing, and the hold
/// it would have made leaves the carries (returned, if it was there).
fn take_back_grip(
    carries: &mut Vec<crate::timeline::Carry>,
    s: &mut Stmt,
) -> Option<crate::timeline::Carry> {
    let (o, from) = s.grip.take()?;
    s.release = None;
    let i = carries
        .iter()
        .position(|c| c.object == o && c.from == from)?;
    Some(carries.remove(i))
}

/// Where a body is along its fastest own axis' direction of travel at `t` (position times the sign
/// of its velocity): in a row moving one way, the body behind has the smaller key.
fn trailing_key(own: &BodyMotion, t: f64) -> f64 {
    own.axes
        .iter()
        .map(|a| (a.velocity(t), a.position(t)))
        .max_by(|x, y| x.0.abs().total_cmp(&y.0.abs()))
        .map_or(0.0, |(v, p)| v.signum() * p)
}

/// Whether `after` puts a body somewhere else at `t` than `before` did (beyond rounding).
fn moved_elsewhere(before: &BodyMotion, after: &BodyMotion, t: f64) -> bool {
    let (p, q) = (before.position(t), after.position(t));
    p.iter().zip(&q).any(|(a, b)| (a - b).abs() > 1e-9)
}

/// One axis of a body's own motion over `[from, end]` as contiguous controller segments (holds
/// where it stands still), cut at `cuts` and at the motion's own segment boundaries, with start
/// times relative to `origin`.
fn axis_pieces(
    m: &AxisMotion,
    from: f64,
    end: f64,
    cuts: &[f64],
    origin: f64,
) -> Vec<TimedSegment> {
    // Every boundary of the motion's own pieces is kept, however close to another, so that each
    // controller segment lies inside one piece and is that piece exactly: merging two boundaries
    // would run a piece on past its end (or from before its start) by extrapolation, and a few
    // nanoseconds of that before a braking piece were a speed 5e-9 above `v_max`, which a
    // controller refuses with a fault (the random deck test's `move mca96 x=529mm y=40mm`, a push
    // whose time-optimal leg cruises for 3 ns). Cuts (statement boundaries) add points only where
    // no boundary is near, as they only mark where a later stop may cut.
    let mut points: Vec<f64> = m
        .segments()
        .iter()
        .flat_map(|s| [s.t0, s.t1])
        .filter(|&t| t > from && t < end)
        .collect();
    points.sort_by(f64::total_cmp);
    points.dedup();
    let near = |t: f64, points: &[f64]| {
        (t - from).abs() <= SAME_TIME
            || (t - end).abs() <= SAME_TIME
            || points.iter().any(|p| (t - p).abs() <= SAME_TIME)
    };
    let mut extra: Vec<f64> = Vec::new();
    for &t in cuts {
        if t > from && t < end && !near(t, &points) && !near(t, &extra) {
            extra.push(t);
        }
    }
    points.extend(extra);
    points.push(end);
    points.sort_by(f64::total_cmp);
    let segments = m.segments();
    let mut out = Vec::with_capacity(points.len());
    let mut t = from;
    for p in points {
        if p <= t {
            continue;
        }
        let mid = 0.5 * (t + p);
        let k = segments.partition_point(|s| s.t1 <= mid);
        let piece = segments
            .get(k)
            .filter(|s| s.t0 <= mid && s.moves())
            .map(|s| gantry_geometry::motion::poly_rebased(&s.c, t - s.t0));
        let segment = match piece {
            Some(c) => InterpolationSegment {
                b: c[1],
                c: c[2],
                d: c[3],
                domain_end: p - t,
                step_width: 1.0,
            },
            None => InterpolationSegment {
                b: 0.0,
                c: 0.0,
                d: 0.0,
                domain_end: p - t,
                step_width: 1.0,
            },
        };
        out.push(TimedSegment {
            start: t - origin,
            segment,
        });
        t = p;
    }
    out
}

/// A statement that blocks a device: while it is paused or held, nothing else may move the device
/// (or a related one).
#[derive(Clone, Debug)]
pub(crate) struct Blocking {
    blocker: StatementId,
    request: String,
    paused: bool,
}

impl Blocking {
    /// Statement `blocker` (text `request`), held.
    pub(crate) fn held(blocker: StatementId, request: &str) -> Blocking {
        Blocking {
            blocker,
            request: request.to_owned(),
            paused: false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Accelerate at 1600 mm/s² to 1000 mm/s (0.625 s), cruise for 3 ns, brake at 1600 mm/s²: the
    /// time-optimal leg of a push whose distance is 3e-6 mm longer than that of a triangle.
    fn cruising_for_nanoseconds() -> AxisMotion {
        let (t0, t1, t2, t3) = (0.0, 0.625, 0.625 + 3e-9, 1.25 + 3e-9);
        // Positions from hand arithmetic: 800 t² over the ramp (312.5 at 0.625), then 1000 mm/s.
        let p1 = 312.5;
        let p2 = p1 + 1000.0 * 3e-9;
        AxisMotion::new(vec![
            Segment::new(t0, t1, [0.0, 0.0, 800.0, 0.0]),
            Segment::new(t1, t2, [p1, 1000.0, 0.0, 0.0]),
            Segment::new(t2, t3, [p2, 1000.0, -800.0, 0.0]),
        ])
        .unwrap()
    }

    /// The controller segments' speeds at their starts and ends, from their coefficients.
    fn speeds(segments: &[TimedSegment]) -> Vec<f64> {
        segments
            .iter()
            .flat_map(|s| {
                let g = s.segment;
                let x = g.domain_end;
                [g.b, g.b + 2.0 * g.c * x + 3.0 * g.d * x * x]
            })
            .collect()
    }

    #[test]
    fn a_cut_next_to_a_nanosecond_piece_does_not_run_a_piece_past_its_ends() {
        let m = cruising_for_nanoseconds();
        let end = m.end_time();
        // A statement boundary 1 ns before the cruise begins, and one inside it.
        for cuts in [vec![0.625 - 1e-9], vec![0.625 + 1e-9], vec![]] {
            let out = axis_pieces(&m, 0.0, end, &cuts, 0.0);
            // Each of the three pieces handed exactly: its own boundaries, its own speeds.
            let starts: Vec<f64> = out.iter().map(|s| s.start).collect();
            assert_eq!(starts, vec![0.0, 0.625, 0.625 + 3e-9], "cuts {cuts:?}");
            for v in speeds(&out) {
                assert!(
                    v.abs() <= 1000.0 * (1.0 + 1e-12),
                    "speed {v} with cuts {cuts:?}"
                );
            }
        }
    }

    #[test]
    fn a_cut_away_from_boundaries_splits_a_piece_and_keeps_it_continuous() {
        let m = cruising_for_nanoseconds();
        let out = axis_pieces(&m, 0.0, m.end_time(), &[0.3], 0.0);
        let starts: Vec<f64> = out.iter().map(|s| s.start).collect();
        assert_eq!(starts, vec![0.0, 0.3, 0.625, 0.625 + 3e-9]);
        // At 0.3 s the ramp's speed is 1600 · 0.3 = 480 mm/s on both sides of the cut.
        let v = speeds(&out);
        assert!(
            (v[1] - 480.0).abs() < 1e-9 && (v[2] - 480.0).abs() < 1e-9,
            "{v:?}"
        );
    }
}
