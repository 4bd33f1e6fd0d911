//! The search for the route (pathfind over the lazy waypoint map, through the [`Oracle`]), with
//! passive evading when the map cannot get past an idle blocker: the resolver's suggestion to move
//! it aside is committed and the map searched again. Then the plain route: straight legs between
//! the stops, waits as holds.

use super::messages::no_route;
use super::push::apply_axis_move;
use super::*;

/// The fastest route the search finds from the planner's start at `t0`; moving idle blockers aside
/// (committed into `tl`, listed in `pushed`) while it cannot get past them. Returns the route and
/// when it starts: after a blocker moved aside on the mover's row, as soon as the mover can follow
/// it brake-safely (the moved-aside body leads, issue 14 item 1).
pub(crate) fn find_route(
    planner: &MovePlanner<'_>,
    tl: &mut Timeline,
    t0: f64,
    settled: &State,
    pushed: &mut Vec<BodyId>,
) -> Result<(Route<Pos>, f64), Failure> {
    let scene = planner.scene;
    let mut blocker_moves = 0;
    let first = t0;
    let mut t0 = t0;
    loop {
        let oracle = Oracle {
            planner,
            tl,
            resolver: &*planner.strategies.resolver,
            t0,
            pending: RefCell::new(BTreeMap::new()),
            rest_from: std::cell::OnceCell::new(),
            broad_phase: std::cell::OnceCell::new(),
            // The deck at rest, already known unless a blocker was moved aside since.
            settled: (blocker_moves == 0).then_some(settled),
        };
        planner.suggestions.borrow_mut().clear();
        let start = Waypoint {
            position: planner.start_pos,
            time: ns(t0),
        };
        let traversal = &*planner.strategies.traversal;
        match plan_dyn(
            traversal,
            &oracle,
            start,
            planner.goal_pos,
            &planner.config.budget,
        ) {
            Ok(route) => return Ok((route, t0)),
            Err(PlanError::Unreachable(why)) => {
                // Passive evading: move an idle blocker aside, then search again.
                let suggestion = planner.suggestions.borrow().first().cloned();
                match suggestion {
                    Some(Candidate::MoveBlocker { moves, .. })
                        if blocker_moves < planner.config.max_blocker_moves =>
                    {
                        blocker_moves += 1;
                        // Only the blocker's side moves ahead of time; the mover's own chain is
                        // what the search plans.
                        let own_chain = |b: BodyId| scene.chain(planner.body).any(|c| c == b);
                        for mv in moves.iter().filter(|m| !own_chain(m.body)) {
                            apply_axis_move(
                                scene,
                                tl,
                                mv.body,
                                mv.axis,
                                mv.to,
                                first.max(tl.end_time(mv.body)),
                                planner.priority,
                            )?;
                            pushed.push(mv.body);
                        }
                        let aside = moves
                            .iter()
                            .map(|m| tl.end_time(m.body))
                            .fold(first, f64::max);
                        t0 = super::follow::follow_start(planner, tl, first, aside)?;
                    }
                    _ => return Err(no_route(&why).into()),
                }
            }
            Err(PlanError::Search(e)) => return Err(Blockage::SearchStopped(e).into()),
            // (PlanError is non-exhaustive; a future kind of failure is at least a failed search.)
            Err(_) => {
                return Err(Blockage::NoRoute {
                    blocker: None,
                    evasions: 0,
                    blocked_moves: 0,
                    expanded: 0,
                }
                .into())
            }
        }
    }
}

/// The unsmoothed route: straight legs between stops, waits as holds, as the drivers' motions.
pub(crate) struct PlainRoute {
    pub motions: Vec<OwnMotion>,
    pub end: f64,
    pub waits: usize,
    pub evasions: usize,
}

/// The route's stops turned into the drivers' own motions (appended to what they have committed).
pub(crate) fn plain_route(
    planner: &MovePlanner<'_>,
    tl: &Timeline,
    t0: f64,
    route: &Route<Pos>,
) -> Result<PlainRoute, InternalError> {
    let stops = &route.stops;
    let mut abs = BodyMotion::stationary(planner.start);
    let mut waits = 0;
    let mut evasions = 0;
    let mut legs: Vec<BodyMotion> = Vec::new();
    for w in stops.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        match b.leg {
            Leg::Wait => waits += 1,
            Leg::Evade => evasions += 1,
            _ => {}
        }
        if b.leg == Leg::Wait {
            continue;
        }
        let leg = planner.leg(
            planner.exact(&a.waypoint.position),
            planner.exact(&b.waypoint.position),
            at_time(t0, a.waypoint.time),
        )?;
        legs.push(leg.body_motion());
    }
    for l in &legs {
        abs = abs.then(l)?;
    }
    let end = at_time(t0, stops.last().map_or(ns(t0), |s| s.waypoint.time));
    let mut motions = planner.own_motions(&abs, tl, true)?;
    if motions.is_empty() {
        // Nothing to move (the target is where the body is): the drivers still belong to this
        // statement until its time, so a later request for them starts after it, in order.
        let mut seen: Vec<BodyId> = Vec::new();
        for d in planner.drivers.iter().flatten() {
            if seen.contains(&d.body) {
                continue;
            }
            seen.push(d.body);
            if tl.end_time(d.body) < t0 {
                motions.push(OwnMotion::new(d.body, tl.own(d.body).held_until(t0)?));
            }
        }
    }
    Ok(PlainRoute {
        motions,
        end,
        waits,
        evasions,
    })
}
