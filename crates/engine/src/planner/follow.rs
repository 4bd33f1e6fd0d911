//! The mover behind the bodies it pushes or moves aside (issue 14 item 1, issue 16): it starts as
//! soon as it can follow every row neighbour ahead of it at a brake-safe distance
//! (`gantry_resolve::earliest_brake_safe_start`) instead of after they have arrived, and every
//! planned statement is checked for brake-safe following against its row neighbours
//! ([`brake_safe`]) before it is kept — the same condition as for pushed trains
//! (`gantry_resolve::following`: if any two row members start braking at the same instant they
//! never overlap; the live engine stops the bodies a stop makes collide at that very instant).

use super::*;
use gantry_geometry::motion::AxisMotion;

/// A row member's axis motion with its `a_max`, and its other own axes with theirs.
pub(super) type TrackParts = (AxisMotion, f64, Vec<(AxisMotion, f64)>);

/// A row member's track on `axis` in `motion` from `since` on: that axis and the body's other own
/// axes with their `a_max` (the coordinated stop brakes them together). Only the pieces from the
/// one running at `since` are copied: a body's history grows with every statement, and the checks
/// only look ahead of `since` (copying all of it made plan time grow with the protocol).
pub(super) fn track_parts(
    scene: &Scene,
    body: BodyId,
    motion: &BodyMotion,
    axis: Axis,
    since: f64,
) -> Option<TrackParts> {
    let b = scene.body(body);
    let own = b.axis(axis)?;
    let others = Axis::ALL
        .into_iter()
        .filter(|x| *x != axis)
        .filter_map(|x| {
            b.axis(x)
                .map(|l| (motion.axes[x.index()].since(since), l.a_max))
        })
        .collect();
    Some((motion.axes[axis.index()].since(since), own.a_max, others))
}

/// The least difference of own values `upper − lower` on `axis` at which the volumes of two row
/// members (which share a frame), and of everything riding on them, clearances included, do not
/// overlap (`gantry_resolve::row_extent`: a gripper wider than its arm counts).
pub(super) fn row_separation(scene: &Scene, upper: BodyId, lower: BodyId, axis: usize) -> f64 {
    let (u, l) = (scene.body(upper), scene.body(lower));
    let Some(ax) = Axis::ALL.get(axis).copied() else {
        return 0.0;
    };
    let (eu, el) = (
        gantry_resolve::row_extent(scene, upper, ax),
        gantry_resolve::row_extent(scene, lower, ax),
    );
    (l.mount[axis] + el[1]) - (u.mount[axis] + eu[0])
}

/// How far `b`'s controller may let it fall short of its motion before the engine learns it: its
/// following-error limit (1e-6 mm, the checker's same position, for a body without clearance).
pub(super) fn drift_budget(scene: &Scene, b: BodyId) -> f64 {
    crate::live::following_error_limit(scene, b)
}

/// Below this (mm) a braking gap counts as touching: the rounding of sums of mounts, widths and
/// clearances (detection's numerical policy lets boxes touch).
pub(super) const TOUCH: f64 = -1e-9;

/// The smallest braking gap between `b` moving with `motion` and its row neighbour `n` moving with
/// `other`, on `axis`, over `[from, to]`.
#[allow(clippy::too_many_arguments)]
pub(super) fn pair_gap(
    scene: &Scene,
    axis: Axis,
    b: BodyId,
    motion: &BodyMotion,
    n: BodyId,
    other: &BodyMotion,
    from: f64,
    to: f64,
) -> Option<f64> {
    let (mb, ab, ob) = track_parts(scene, b, motion, axis, from)?;
    let (mn, an, on) = track_parts(scene, n, other, axis, from)?;
    let a = axis.index();
    let tb = gantry_resolve::RowTrack {
        motion: &mb,
        braking: ab,
        others: &ob,
    };
    let tn = gantry_resolve::RowTrack {
        motion: &mn,
        braking: an,
        others: &on,
    };
    // Rows keep their order: who is above is who is above at the start.
    let (pb, pn) = (mb.position(from), mn.position(from));
    let b_upper = pb > pn || (pb == pn && b > n);
    // A body that may drift short of its motion (drift scales a motion from a standstill, so a
    // resting body does not drift) matters to a neighbour that moves toward it, a follower: its
    // budget counts until its motion ends. The follower's own limit is kept on top: without it the
    // soak found two channels without clearance 2e-6 mm into each other after a drift of the
    // leader (seed 1, case 1778); both controllers are read only when they stop or finish.
    let moving = |m: &AxisMotion| m.segments().iter().any(|s| s.t1 > from && s.moves());
    let budget = |x: BodyId, m: &AxisMotion, other: &AxisMotion, here: f64, there: f64| {
        let follows = (other.position(to) - other.position(from)) * (here - there) > 0.0;
        gantry_resolve::DriftBudget {
            extra: if follows && moving(m) {
                drift_budget(scene, x) + drift_budget(scene, if x == b { n } else { b })
            } else {
                0.0
            },
            until: m.end_time(),
        }
    };
    let (db, dn) = (budget(b, &mb, &mn, pb, pn), budget(n, &mn, &mb, pn, pb));
    let g = if b_upper {
        gantry_resolve::min_braking_gap_within(
            &tb,
            &tn,
            row_separation(scene, b, n, a),
            from,
            to,
            [db, dn],
        )
    } else {
        gantry_resolve::min_braking_gap_within(
            &tn,
            &tb,
            row_separation(scene, n, b, a),
            from,
            to,
            [dn, db],
        )
    };
    Some(g.gap)
}

/// The first row neighbour the planned `motions` follow too closely (a braking gap below
/// touching), if any: each moving body of the plan against every row neighbour on every row axis
/// it moves, from `from` on.
pub(super) fn unsafe_neighbour(
    planner: &MovePlanner<'_>,
    tl: &Timeline,
    motions: &[OwnMotion],
    from: f64,
) -> Option<(BodyId, BodyId)> {
    let scene = planner.scene;
    for m in motions {
        let end = m.motion.end_time();
        for axis in Axis::ALL {
            let moves = m.motion.axes[axis.index()]
                .segments()
                .iter()
                .any(|s| s.t1 > from && s.moves());
            if !moves {
                continue;
            }
            for &n in planner.rows.neighbours(m.body, axis) {
                let other: &BodyMotion = match motions.iter().find(|o| o.body == n) {
                    Some(o) => &o.motion,
                    None => tl.own(n),
                };
                let to = end.max(other.end_time()).max(from);
                if let Some(g) = pair_gap(scene, axis, m.body, &m.motion, n, other, from, to) {
                    if g < TOUCH {
                        return Some((m.body, n));
                    }
                }
            }
        }
    }
    None
}

/// The earliest instant `≥ t0` from which the mover's straight move (start to goal, the leg the
/// search tries first) follows every row neighbour ahead of each of its drivers at a brake-safe
/// distance, given what is committed in `tl` (pushed and moved-aside bodies included); `later`
/// (when they have all arrived) where that cannot be computed: a driver with another own axis
/// moving along on a leg that is not one straight line, or a neighbour it could never follow.
pub(super) fn follow_start(
    planner: &MovePlanner<'_>,
    tl: &Timeline,
    t0: f64,
    later: f64,
) -> Result<f64, InternalError> {
    if later <= t0 {
        return Ok(later);
    }
    let scene = planner.scene;
    let mut at = t0;
    for axis in Axis::ALL {
        let a = axis.index();
        let Some(d) = planner.drivers[a] else {
            continue;
        };
        let dist = planner.goal[a] - planner.start[a];
        if dist == 0.0 || planner.rows.neighbours(d.body, axis).is_empty() {
            continue;
        }
        let Some(l) = scene.body(d.body).axis(axis) else {
            continue;
        };
        // The deceleration the coordinated stop gives this axis on a straight leg: its own a_max,
        // or less while another own axis of the same body moves along (the stop lasts as long
        // as the slowest axis needs; on one straight line the ratio of the velocities is fixed).
        let mut braking = l.a_max;
        for other in Axis::ALL.into_iter().filter(|x| *x != axis) {
            let o = other.index();
            let moves = (planner.goal[o] - planner.start[o]).abs() > 0.0;
            let same_body = planner.drivers[o].is_some_and(|x| x.body == d.body);
            if moves && same_body {
                if planner.config.coordination
                    != gantry_geometry::profile::Coordination::StraightLine
                {
                    return Ok(later);
                }
                if let Some(lo) = scene.body(d.body).axis(other) {
                    let ratio = dist.abs() / (planner.goal[o] - planner.start[o]).abs();
                    braking = braking.min(lo.a_max * ratio);
                }
            }
        }
        let dir = dist.signum();
        let from = planner.start[a] - d.offset;
        let leg = |s: f64| -> Result<AxisMotion, InternalError> {
            let abs = planner.leg(planner.start, planner.goal, s)?.body_motion();
            Ok(abs.axes[a].offset(-d.offset))
        };
        for &n in planner.rows.neighbours(d.body, axis) {
            let Some(nl) = scene.body(n).axis(axis) else {
                continue;
            };
            let (mn, _, on) = match track_parts(scene, n, tl.own(n), axis, at) {
                Some(p) => p,
                None => continue,
            };
            if (mn.position(at) - from) * dir <= 0.0 || mn.end_time() <= at {
                continue;
            }
            let leader = gantry_resolve::RowTrack {
                motion: &mn,
                braking: nl.a_max,
                others: &on,
            };
            let upper = dir < 0.0;
            let sep = if upper {
                row_separation(scene, d.body, n, a)
            } else {
                row_separation(scene, n, d.body, a)
            };
            match gantry_resolve::earliest_brake_safe_start(
                &leader,
                drift_budget(scene, n) + drift_budget(scene, d.body),
                braking,
                upper,
                sep,
                TOUCH,
                at,
                leg,
            )? {
                Some(s) => at = s,
                None => return Ok(later),
            }
        }
    }
    Ok(at.min(later))
}
