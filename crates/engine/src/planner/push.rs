//! Moving other bodies out of the way before the mover goes (thesis §2.4.4 passive evading, and
//! rows on a rail or beam): neighbours pushed along on one synchronised profile, idle blockers
//! moved aside on their own axis, each checked by detection before it is committed.

use super::messages::collision;
use super::*;

/// Commits several rest-to-rest own-axis moves that start at `start` and share one normalised
/// profile (every move is `from + (to - from)·s(t)`, `s` time-optimal under every move's limits).
/// Returns when they end.
pub(super) fn apply_synchronised(
    scene: &Scene,
    tl: &mut Timeline,
    moves: &[gantry_resolve::AxisMove],
    start: f64,
    priority: i32,
) -> Result<f64, Failure> {
    // A push that would run into a body still on its way (its committed motion) waits until that
    // body has passed, a few times at most.
    let mut start = start;
    for _ in 0..8 {
        let mut trial = tl.clone();
        match try_synchronised(scene, &mut trial, moves, start, priority)? {
            Ok(end) => {
                *tl = trial;
                return Ok(end);
            }
            Err((_, Some(later))) if later.is_finite() && later > start => start = later,
            Err((reason, _)) => return Err(reason.into()),
        }
    }
    Err(Blockage::PushesKeepColliding.into())
}

/// One attempt of [`apply_synchronised`] at `start`: `Ok(Ok(end))`, or `Ok(Err((reason, retry)))`
/// with the time after which a retry could succeed when the obstacle is a body that moves away.
#[allow(clippy::type_complexity)]
pub(super) fn try_synchronised(
    scene: &Scene,
    tl: &mut Timeline,
    moves: &[gantry_resolve::AxisMove],
    start: f64,
    priority: i32,
) -> Result<Result<f64, (Blockage, Option<f64>)>, InternalError> {
    let Some(s) = common_profile(scene, moves, start)? else {
        return Ok(Ok(start));
    };
    let end = gantry_geometry::profile::AxisProfile::end_time(&s);
    let mut new = Vec::new();
    for m in moves {
        let d = m.to - m.from;
        let tr = Trapezoid {
            start_time: start,
            from: m.from,
            to: m.to,
            acceleration: s.acceleration * d.abs(),
            cruise_speed: s.cruise_speed * d.abs(),
            ramp_time: s.ramp_time,
            cruise_time: s.cruise_time,
        };
        let mut leg = BodyMotion::stationary([0.0; 3]);
        leg.axes[m.axis.index()] = gantry_geometry::profile::AxisProfile::axis_motion(&tr);
        let motion = tl.own(m.body).then(&leg)?;
        new.push((m.body, motion));
    }
    tl.commit_all(
        new.iter()
            .map(|(b, m)| OwnMotion::new(*b, m.clone()))
            .collect(),
        priority,
    )?;
    match first_push_hit(scene, tl, &new, start, end)? {
        None => Ok(Ok(end)),
        Some(refusal) => Ok(Err(refusal)),
    }
}

/// The normalised profile `s(t)` from 0 to 1 that every move of a push follows: time-optimal
/// under every move's limits (`from + (to - from)·s(t)`); `None` when nothing moves.
fn common_profile(
    scene: &Scene,
    moves: &[gantry_resolve::AxisMove],
    start: f64,
) -> Result<Option<Trapezoid>, InternalError> {
    let mut v = f64::INFINITY;
    let mut acc = f64::INFINITY;
    for m in moves {
        let d = (m.to - m.from).abs();
        let Some(l) = scene.body(m.body).axis(m.axis) else {
            return Err(InternalError::NoOwnAxis {
                body: scene.body(m.body).id.clone(),
                axis: m.axis,
            });
        };
        if d > 0.0 {
            v = v.min(l.v_max / d);
            acc = acc.min(l.a_max / d);
        }
    }
    if v.is_infinite() {
        return Ok(None);
    }
    Trapezoid::time_optimal(
        0.0,
        1.0,
        Kinematics {
            v_max: v,
            a_max: acc,
        },
        start,
    )
    .map(Some)
    .map_err(Into::into)
}

/// The first collision of the pushed bodies' new motions (committed in `tl`), checked together:
/// each pushed body against everything, the others already moving, with the rest that follows
/// (other bodies may come by the new place later). Contacts whose overlap stays below a nanometre
/// are the rounding of exactly touching neighbours. Returns why, and when a retry could succeed.
fn first_push_hit(
    scene: &Scene,
    tl: &Timeline,
    new: &[(BodyId, BodyMotion)],
    start: f64,
    end: f64,
) -> Result<Option<(Blockage, Option<f64>)>, InternalError> {
    for (b, motion) in new {
        let hits = tl.detector.sorted_collision_moments(
            *b,
            &[OwnMotion::new(*b, motion.clone())],
            Window::from(start),
        )?;
        if let Some(hit) = hits.into_iter().find(|m| {
            overlap_depth(scene, tl, m, m.separation.min(m.contact.max(end) + 1.0)) > 1e-6
        }) {
            let retry = match hit.obstacle {
                Obstacle::Object(_) => None,
                // Starting later by the overlap's length lets a passing body clear first.
                Obstacle::Body(_) => Some(start + (hit.separation - hit.contact).max(0.0) + 1e-3),
            };
            return Ok(Some((
                Blockage::PushAsideBlocked {
                    body: scene.body(*b).id.clone(),
                    collision: Box::new(collision(scene, &hit)),
                },
                retry,
            )));
        }
    }
    Ok(None)
}

/// How deep the two parties of a committed collision moment overlap, at the middle of their overlap
/// (within `until`) and at `until`, whichever is deeper (mm).
pub(super) fn overlap_depth(scene: &Scene, tl: &Timeline, m: &CollisionMoment, until: f64) -> f64 {
    let volume = |b: BodyId, t: f64| {
        let body = scene.body(b);
        tl.detector
            .absolute_motion(b)
            .map(|am| am.volume_at(&body.shape, body.clearance, t))
    };
    let end = m.separation.min(until).max(m.contact);
    [0.5 * (m.contact + end), end]
        .into_iter()
        .filter_map(|t| {
            // A carried object that touches counts with its own box, not its carrier's.
            let a = match m.carried {
                Some(o) => tl.detector.object_box_at(o, t)?,
                None => volume(m.body, t)?,
            };
            let o = match m.obstacle {
                Obstacle::Body(b) => volume(b, t)?,
                Obstacle::Object(o) => tl.detector.object_box_at(o, t)?,
            };
            Some(
                (0..3)
                    .map(|i| a.max[i].min(o.max[i]) - a.min[i].max(o.min[i]))
                    .fold(f64::INFINITY, f64::min),
            )
        })
        .fold(0.0, f64::max)
}

/// Commits a rest-to-rest move of one own axis of one body (a pushed neighbour or a blocker moved
/// aside) starting at `t`.
#[allow(clippy::too_many_arguments)]
pub(super) fn apply_axis_move(
    scene: &Scene,
    tl: &mut Timeline,
    body: BodyId,
    axis: Axis,
    from: f64,
    to: f64,
    t: f64,
    priority: i32,
) -> Result<(), Failure> {
    let Some(l) = scene.body(body).axis(axis) else {
        return Err(InternalError::NoOwnAxis {
            body: scene.body(body).id.clone(),
            axis,
        }
        .into());
    };
    let start = t.max(tl.end_time(body));
    let tr = Trapezoid::time_optimal(from, to, Kinematics::from(l), start)?;
    let mut leg = BodyMotion::stationary([0.0; 3]);
    leg.axes[axis.index()] = gantry_geometry::profile::AxisProfile::axis_motion(&tr);
    let m = tl.own(body).then(&leg)?;
    // A pushed or moved-aside body must not run into anything itself.
    let window = Window::new(start, gantry_geometry::profile::AxisProfile::end_time(&tr));
    if let Some(hit) =
        tl.detector
            .first_collision(body, &[OwnMotion::new(body, m.clone())], window)?
    {
        return Err(Blockage::MoveAsideBlocked {
            body: scene.body(body).id.clone(),
            axis,
            to,
            collision: Box::new(collision(scene, &hit)),
        }
        .into());
    }
    Ok(tl.commit(body, m, priority)?)
}

/// Rows first: a target past a neighbour on a rail or beam pushes the neighbours along, on one
/// synchronised prefix move before the mover starts (§2.4.4). The row is looked at as it will be
/// once every committed motion has ended (a neighbour still moving is pushed from where it stops,
/// after it has stopped). Returns when the mover can start and the deck once everything committed
/// (pushes included) has ended.
pub(crate) fn push_rows(
    planner: &MovePlanner<'_>,
    tl: &mut Timeline,
    t0: f64,
    pushed: &mut Vec<BodyId>,
) -> Result<(f64, State), Failure> {
    let mut t0 = t0;
    // The deck once every committed motion has ended, kept while nothing new is committed.
    let mut settled_state: Option<(f64, State)> = None;
    for axis in Axis::ALL {
        let Some(d) = planner.drivers[axis.index()] else {
            continue;
        };
        if planner.rows.neighbours(d.body, axis).is_empty() {
            continue;
        }
        let settled = tl.makespan().max(t0);
        let base = match &settled_state {
            Some((t, s)) if *t == settled => s.clone(),
            _ => {
                let s = tl.state_at(settled);
                settled_state = Some((settled, s.clone()));
                s
            }
        };
        let Some(end) = push_row_of(planner, tl, d, axis, t0, base, settled, pushed)? else {
            continue;
        };
        settled_state = None;
        // The mover goes once the way is clear (a prefixed move of the blockers, §2.4.4).
        t0 = t0.max(end);
    }
    let t_settled = tl.makespan().max(t0);
    let settled = match settled_state {
        Some((t, s)) if t == t_settled => s,
        _ => tl.state_at(t_settled),
    };
    Ok((t0, settled))
}

/// The push of one row on `axis` for driver `d`: `None` when nothing has to move, else when the
/// pushed neighbours arrive.
#[allow(clippy::too_many_arguments)]
pub(super) fn push_row_of(
    planner: &MovePlanner<'_>,
    tl: &mut Timeline,
    d: Driver,
    axis: Axis,
    t0: f64,
    mut state: State,
    settled: f64,
    pushed: &mut Vec<BodyId>,
) -> Result<Option<f64>, Failure> {
    let scene = planner.scene;
    // The driver itself is idle from t0 on: its value then is its value for good.
    state.axis_values[d.body.index()] = tl.own(d.body).position(t0);
    let status = tl.status_at(settled);
    let deck = Deck::new(scene, planner.rows, &status);
    let target = planner.goal[axis.index()] - d.offset;
    // A nanometre more than touching, because sums of mounts, widths and clearances round; at a
    // range end, where that nanometre does not fit, exactly touching.
    let ask = |margin: f64| {
        push_row(
            &deck,
            &state,
            &RowMove {
                body: d.body,
                axis,
                target,
                priority: Priority(planner.priority),
                margin,
            },
        )
    };
    let push = ask(planner.config.min_distance + 1e-6)
        .or_else(|_| ask(planner.config.min_distance))
        .map_err(Blockage::Push)?;
    let moves: Vec<_> = push
        .moves
        .iter()
        .filter(|m| m.body != d.body && (m.to - m.from).abs() > 1e-12)
        .copied()
        .collect();
    if moves.is_empty() {
        return Ok(None);
    }
    // All pushed neighbours move on one common normalised profile, so the gap between any two
    // changes linearly from its start to its end value and never closes in between. Not before
    // every statement riding on a pushed body has ended: a channel still on its way down must
    // reach its target before its arm is pushed along.
    let start = moves
        .iter()
        .flat_map(|m| {
            scene
                .body_ids()
                .filter(move |b| scene.chain(*b).any(|c| c == m.body))
        })
        .map(|b| tl.end_time(b))
        .fold(t0, f64::max);
    let end = apply_synchronised(scene, tl, &moves, start, planner.priority)?;
    pushed.extend(moves.iter().map(|m| m.body));
    Ok(Some(end))
}
