//! Moving other bodies out of the way of the mover (thesis §2.4.4 passive evading, and rows on a
//! rail or beam): neighbours pushed along front to back at brake-safe distances, idle blockers
//! moved aside on their own axis, each checked by detection before it is committed; the mover
//! follows them (`follow`).

use super::messages::collision;
use super::*;
use gantry_geometry::motion::AxisMotion;

/// Commits the rest-to-rest own-axis moves of a push that start no earlier than `start`: each
/// pushed body on its own time-optimal profile, the one furthest ahead first and each one behind
/// it as early as brake-safe following allows ([`staggered_starts`]). Returns when they end.
pub(super) fn apply_push(
    scene: &Scene,
    rows: &Rows,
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
        match try_push(scene, rows, &mut trial, moves, start, priority)? {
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

/// One attempt of [`apply_push`] at `start`: `Ok(Ok(end))`, or `Ok(Err((reason, retry)))`
/// with the time after which a retry could succeed when the obstacle is a body that moves away.
#[allow(clippy::type_complexity)]
pub(super) fn try_push(
    scene: &Scene,
    rows: &Rows,
    tl: &mut Timeline,
    moves: &[gantry_resolve::AxisMove],
    start: f64,
    priority: i32,
) -> Result<Result<f64, (Blockage, Option<f64>)>, InternalError> {
    let Some(new) = staggered_starts(scene, rows, tl, moves, start)? else {
        return Ok(Err((Blockage::PushesKeepColliding, None)));
    };
    if new.is_empty() {
        return Ok(Ok(start));
    }
    let end = new.iter().map(|(_, m)| m.end_time()).fold(start, f64::max);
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

/// The own motions of a push's moves, brake-safe (thesis §2.4.4 pushes, issue 16): a train whose
/// members move at different speeds and are planned to just touch collides when one of them stops,
/// because the one behind brakes from the higher speed (soak, seed 1 case 195). So each pushed body
/// runs its own time-optimal profile, and the bodies start front to back: the one furthest ahead in
/// the push's direction at `start`, each one behind at the earliest instant from which it can
/// follow every row neighbour ahead of it with a brake-safe gap
/// ([`gantry_resolve::earliest_brake_safe_start`]: if both start braking at the same instant —
/// the live engine stops the bodies a stop makes collide at the instant of the stop — they never
/// overlap). Bodies that travel the same distance on the same limits move in lockstep (no delay);
/// a faster one behind a slower one waits. The stop of a train need not be coordinated: each body
/// brakes within its own `a_max`, and the gaps are chosen so that any such braking is safe.
/// `None` when a body's target is itself too close to a neighbour (push_row rules that out).
#[allow(clippy::type_complexity)]
fn staggered_starts(
    scene: &Scene,
    rows: &Rows,
    tl: &Timeline,
    moves: &[gantry_resolve::AxisMove],
    start: f64,
) -> Result<Option<Vec<(BodyId, BodyMotion)>>, InternalError> {
    let mut order: Vec<&gantry_resolve::AxisMove> = moves
        .iter()
        .filter(|m| (m.to - m.from).abs() > 0.0)
        .collect();
    // Front to back: furthest along its direction of travel first.
    order.sort_by(|a, b| {
        let key = |m: &gantry_resolve::AxisMove| (m.to - m.from).signum() * m.from;
        key(b).total_cmp(&key(a))
    });
    let mut new: Vec<(BodyId, BodyMotion)> = Vec::new();
    for m in order {
        let body = scene.body(m.body);
        let Some(l) = body.axis(m.axis) else {
            return Err(InternalError::NoOwnAxis {
                body: body.id.clone(),
                axis: m.axis,
            });
        };
        let kin = Kinematics::from(l);
        let a = m.axis.index();
        let dir = (m.to - m.from).signum();
        let leg = |s: f64| -> Result<AxisMotion, InternalError> {
            let tr = Trapezoid::time_optimal(m.from, m.to, kin, s)?;
            Ok(ending_exactly(
                gantry_geometry::profile::AxisProfile::axis_motion(&tr),
                m.to,
                dir,
            ))
        };
        let mut at = start.max(held_until(scene, tl, m.body, m.axis, start));
        for &n in rows.neighbours(m.body, m.axis) {
            let Some(nl) = scene.body(n).axis(m.axis) else {
                continue;
            };
            let motion = match new.iter().find(|(b, _)| *b == n) {
                Some((_, mo)) => mo.axes[a].since(at),
                None => tl.own(n).axes[a].since(at),
            };
            // Only neighbours ahead in the direction of travel are followed.
            if (motion.position(at) - m.from) * dir <= 0.0 {
                continue;
            }
            let others: Vec<(AxisMotion, f64)> = match new.iter().find(|(b, _)| *b == n) {
                Some((_, mo)) => super::follow::track_parts(scene, n, mo, m.axis, at),
                None => super::follow::track_parts(scene, n, tl.own(n), m.axis, at),
            }
            .map(|p| p.2)
            .unwrap_or_default();
            let leader = gantry_resolve::RowTrack {
                motion: &motion,
                braking: nl.a_max,
                others: &others,
            };
            let follower_is_upper = dir < 0.0;
            let (upper, lower) = if follower_is_upper {
                (m.body, n)
            } else {
                (n, m.body)
            };
            let sep = super::follow::row_separation(scene, upper, lower, a);
            match gantry_resolve::earliest_brake_safe_start(
                &leader,
                super::follow::drift_budget(scene, n) + super::follow::drift_budget(scene, m.body),
                l.a_max,
                follower_is_upper,
                sep,
                super::follow::TOUCH,
                at,
                leg,
            )? {
                Some(s) => at = s,
                None => return Ok(None),
            }
        }
        let mut own = BodyMotion::stationary([0.0; 3]);
        own.axes[a] = leg(at)?;
        new.push((m.body, tl.own(m.body).then(&own)?));
    }
    Ok(Some(new))
}

/// From when `body` may be pushed or moved aside on `axis` (no earlier than `t`): once its
/// committed motion has ended, and once every planned statement ending after `t` whose target sets
/// that axis through `body` (addressed to `body` or to a device it carries) has ended — moving it
/// before would take that statement off its target. A channel already at its `y` target while its
/// arm's `x` brings it there was moved aside by a sibling's statement of the same request before
/// the arm arrived (soak seed 3 case 10783, seed 4 cases 7725 and 13760: `TargetMissed` in plans).
fn held_until(scene: &Scene, tl: &Timeline, body: BodyId, axis: Axis, t: f64) -> f64 {
    tl.moves
        .iter()
        .filter(|m| m.end > t && m.target.contains_key(axis.name()))
        .filter(|m| {
            scene
                .body_id(&m.device)
                .is_some_and(|d| scene.chain(d).any(|x| x == body))
        })
        .map(|m| m.end)
        .fold(tl.end_time(body), f64::max)
}

/// `motion` (a pushed body's leg toward `to`, moving in direction `dir`) with its last piece nudged
/// by a few ulps of its constant term so that it ends exactly 8 ulps of `to` beyond `to` (about
/// 1e-13 mm at deck coordinates): a pushed body's target can be exactly touching the mover's (at
/// a range end, where the nanometre of room does not fit), and the rounding of the last pieces of
/// the two profiles must not put them a few 1e-15 mm into each other (detection lets touching
/// boxes pass, not overlapping ones); the pushed body moves away from the mover, so beyond is
/// away from it.
fn ending_exactly(motion: AxisMotion, to: f64, dir: f64) -> AxisMotion {
    let mut goal = to;
    for _ in 0..8 {
        goal = if dir > 0.0 {
            goal.next_up()
        } else {
            goal.next_down()
        };
    }
    let mut segs = motion.segments().to_vec();
    let Some(last) = segs.last_mut() else {
        return motion;
    };
    for _ in 0..64 {
        let end = last.position(last.t1);
        if end == goal {
            break;
        }
        last.c[0] = if end < goal {
            last.c[0].next_up()
        } else {
            last.c[0].next_down()
        };
    }
    AxisMotion::new(segs).unwrap_or(motion)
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
/// (within `until`) and at `until`, whichever is deeper (mm): the least distance along an axis
/// that would separate them.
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
            // Per axis how far apart they would have to move to only touch (not how long their
            // common stretch is: against a box of zero height, such as a site on the deck
            // surface, that is 0 however deep a channel reaches into it — soak seed 2, cases
            // 1273, 8937, 14950, a pushed channel at z = 0 dragged across a site).
            Some(
                (0..3)
                    .map(|i| (a.max[i] - o.min[i]).min(o.max[i] - a.min[i]))
                    .fold(f64::INFINITY, f64::min),
            )
        })
        .fold(0.0, f64::max)
}

/// Commits a rest-to-rest move of one own axis of one body (a blocker moved aside) to `to`,
/// starting at `t` or once the body's committed motion has ended, from where it stands then. The
/// resolver proposes the move from where the blocker stands at the collision moment; when the
/// blocker has committed motion after that, it is moved aside after it, from where that motion
/// ends (starting from the moment's position instead was a jump in the motion, an internal
/// error: soak seed 2, case 334). The move is checked by detection like any other.
pub(super) fn apply_axis_move(
    scene: &Scene,
    tl: &mut Timeline,
    body: BodyId,
    axis: Axis,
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
    let start = t.max(held_until(scene, tl, body, axis, t));
    let from = tl.own(body).axes[axis.index()].position(start);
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

/// Rows first: a target past a neighbour on a rail or beam pushes the neighbours along, front to
/// back at brake-safe distances (§2.4.4). The row is looked at as it will be once every committed
/// motion has ended (a neighbour still moving is pushed from where it stops, after it has stopped).
/// Returns when the pushed bodies have arrived (the mover may start before, `follow`) and the deck
/// once everything committed (pushes included) has ended.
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
        // Later pushes of other axes start after this one's bodies have arrived.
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
    // A nanometre more than touching, because sums of mounts, widths and clearances round, and
    // twice the largest drift budget of the row's members (`follow::drift_budget`, their
    // following-error limits) on top: two neighbours that end that far apart keep both budgets
    // while they stop, so the one behind may brake into its target while the one ahead still
    // moves. Ending just touching, the mover could only begin its last braking once the body ahead
    // stood still: `move mca96 x=500mm` waited 0.405 s for roma (budgets 1 mm each) to stop.
    // Bodies without clearance (1e-6 mm each) end 3 nm apart, which is also the margin first
    // asked for (the wider one only when it pushes the same bodies: a neighbour standing a
    // millimetre off the target is not pushed for the budgets). Where 3 nm do not fit, at a range
    // end, exactly touching (the one behind then waits for the one ahead).
    let budget = planner
        .rows
        .component(d.body, axis)
        .into_iter()
        .map(|b| super::follow::drift_budget(scene, b))
        .fold(0.0, f64::max);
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
    let push = ask(planner.config.min_distance + 3e-6)
        .or_else(|_| ask(planner.config.min_distance))
        .map_err(Blockage::Push)?;
    let moved = |p: &gantry_resolve::Push| -> Vec<BodyId> {
        p.moves
            .iter()
            .filter(|m| m.body != d.body && (m.to - m.from).abs() > 1e-12)
            .map(|m| m.body)
            .collect()
    };
    let push = match ask(planner.config.min_distance + 1e-6 + (2.0 * budget).max(2e-6)) {
        Ok(wide) if !moved(&push).is_empty() && moved(&wide) == moved(&push) => wide,
        _ => push,
    };
    let moves: Vec<_> = push
        .moves
        .iter()
        .filter(|m| m.body != d.body && (m.to - m.from).abs() > 1e-12)
        .copied()
        .collect();
    if moves.is_empty() {
        return Ok(None);
    }
    // The pushed neighbours move front to back at brake-safe distances (`staggered_starts`). Not before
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
    let end = apply_push(scene, planner.rows, tl, &moves, start, planner.priority)?;
    pushed.extend(moves.iter().map(|m| m.body));
    Ok(Some(end))
}
