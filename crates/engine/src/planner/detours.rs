//! The detours the map is offered where a straight leg is blocked (thesis §2.4.3–§2.4.4): evading
//! corners from the two colliding volumes and from the resolver, waits for a moving blocker, and
//! the resolver's suggestion to move an idle blocker aside (kept for passive evading). Detours that
//! certainly collide are never offered (the screens); the others are checked lazily, when the
//! search expands them.

use super::screens::{LiftSets, ParkedBody};
use super::*;

impl<'a> Oracle<'_, 'a> {
    /// Every detour from `at` around the collision that blocked its straight leg.
    pub(super) fn detours_of(
        &self,
        at: &Waypoint<Pos>,
        blocked: &Blocked<Blocker<'a>>,
    ) -> Vec<Detour<Pos>> {
        let p = self.planner;
        let Some(m) = blocked.blocker.moment() else {
            return Vec::new();
        };
        let here = p.exact(&at.position);
        let t = at_time(self.t0, at.time);
        // Where the addressed body is at the contact, on this leg.
        let at_contact = p
            .leg(here, p.goal, t)
            .ok()
            .map(|leg| leg.body_motion().position(m.contact));
        let b_contact = at_contact.unwrap_or(here);
        let resolution = self.resolve_moment(m, at_contact);
        let state_here = self.tl.state_at(t);
        let mut offers = Offers {
            oracle: self,
            at,
            here,
            t,
            fit: p.fit_check(&state_here),
            same_blocker: self.same_blocker(m, here, b_contact, t),
            state_here: &state_here,
            parked: Default::default(),
            at_rest: std::cell::OnceCell::new(),
            seen: Vec::new(),
            out: Vec::new(),
        };
        offers.volume_evasions(m, b_contact);
        // The wait until the blocker is at rest first (the resolver sorts by cost; the map is
        // offered it before the other detours), then the rest in the resolver's order.
        for c in &resolution.candidates {
            if let Candidate::WaitUntilRest { until, .. } = *c {
                if until > t {
                    offers.wait(until - t + p.config.wait_slack);
                }
            }
        }
        for c in &resolution.candidates {
            match c {
                // The resolver's evading points as corners of the map: the evaded coordinate taken
                // from here ("lift") and the goal with the evaded coordinate ("hop": up, over,
                // down). Both depend only on this waypoint, the goal and the obstacle, not on where
                // along the leg the contact happened, so the map stays small.
                Candidate::Evade { axis, waypoint, .. } => {
                    offers.lift_and_hop(axis.index(), waypoint[axis.index()])
                }
                Candidate::Wait { duration } => offers.wait(duration + p.config.wait_slack),
                Candidate::MoveBlocker { .. } => p.suggestions.borrow_mut().push(c.clone()),
                _ => {}
            }
        }
        // The wait for the carriers last: the other detours keep their order, so plans that do
        // not need it are the plans they were.
        for c in &resolution.candidates {
            if let Candidate::WaitForCarrier { until, .. } = *c {
                if until > t {
                    offers.wait(until - t + p.config.wait_slack);
                }
            }
        }
        offers.out
    }

    /// The resolver's answer to the collision, with the deck at the collision moment and the
    /// drivers where this leg puts them (`at_contact`). A resolver that cannot handle the moment
    /// still leaves the evading values of the two volumes.
    pub(super) fn resolve_moment(
        &self,
        m: &CollisionMoment,
        at_contact: Option<[f64; 3]>,
    ) -> gantry_resolve::Resolution {
        let p = self.planner;
        let mut state = self.tl.state_at(m.contact);
        if let Some(pos) = at_contact {
            for axis in Axis::ALL {
                if let Some(d) = p.drivers[axis.index()] {
                    state.axis_values[d.body.index()][axis.index()] = pos[axis.index()] - d.offset;
                }
            }
        }
        let status = self.tl.status_at(m.contact);
        let deck = Deck::new(p.scene, p.rows, &status);
        let request = Request {
            priority: Priority(p.priority),
            goal: Some(p.goal),
            evaded: Default::default(),
        };
        let mut moment = gantry_resolve::CollisionCase::from_detected(m, state);
        if let Obstacle::Body(b) = m.obstacle {
            moment = moment.with_obstacle_rest(self.tl.end_time(b));
        }
        // The bodies carrying the addressed one (its arm, for a channel) and when their committed
        // motion ends: a collision met while they carry it past may be waited out.
        let carriers_end = p
            .scene
            .chain(p.body)
            .skip(1)
            .map(|a| self.tl.end_time(a))
            .fold(f64::NEG_INFINITY, f64::max);
        if carriers_end > f64::NEG_INFINITY {
            moment = moment.with_carrier_rest(carriers_end);
        }
        self.resolver
            .resolve(&deck, &request, &moment)
            .unwrap_or_default()
    }
}

/// The detours of one round being collected: each corner screened, checked or queued for a lazy
/// check, at most once.
pub(super) struct Offers<'o, 'p, 'a, 's, F> {
    oracle: &'o Oracle<'p, 'a>,
    at: &'o Waypoint<Pos>,
    here: [f64; 3],
    t: f64,
    fit: FitCheck<'s, 'a>,
    same_blocker: Option<F>,
    state_here: &'s State,
    parked: [std::cell::OnceCell<LiftSets>; 3],
    at_rest: std::cell::OnceCell<Vec<ParkedBody>>,
    seen: Vec<Pos>,
    out: Vec<Detour<Pos>>,
}

impl<F: Fn([f64; 3]) -> bool> Offers<'_, '_, '_, '_, F> {
    /// Offers the corner `to`: unless it is (nearly) one offered already, does not fit, or
    /// certainly collides (the screens). A detour to the goal is taken as the goal without being
    /// expanded, so it is checked now; the others when the search expands them (`arrival_valid`).
    pub(super) fn offer(&mut self, to: [f64; 3], axis: usize) {
        let o = self.oracle;
        let p = o.planner;
        // Evading on an axis other than the default one costs a nanosecond more: among routes of
        // equal travel time the search then keeps one that evades on the default axis (§16.2.5).
        let bias = Nanos::from(
            p.config
                .default_evading_axis
                .is_some_and(|f| f.index() != axis),
        );
        let pos = to_pos(to);
        // The volumes' evading values and the resolver's describe the same corners up to the 1 µm
        // outward rounding: corners within SAME_CORNER of one already offered add nothing but
        // another detection query.
        let near = |q: &Pos| (0..3).all(|a| (q[a] - pos[a]).abs() <= SAME_CORNER);
        if pos == self.at.position || self.seen.iter().any(near) {
            return;
        }
        self.seen.push(pos);
        let to = p.exact(&pos);
        if self.fit.misfit(to).is_some()
            || self.same_blocker.as_ref().is_some_and(|hits| hits(to))
            || o.lift_hits_parked_body(
                self.state_here,
                self.here,
                to,
                self.t,
                &self.parked,
                &self.at_rest,
            )
        {
            return;
        }
        if pos == p.goal_pos {
            if let Ok((d, None)) = o.leg_check(self.here, to, self.t) {
                self.out.push(Detour::Move {
                    to: pos,
                    travel: ns(d) + bias,
                });
            }
            return;
        }
        let Ok(leg) = p.leg(self.here, to, self.t) else {
            return;
        };
        let travel = ns(leg.duration()) + bias;
        let key = (pos, self.at.time.saturating_add(travel));
        let mut pending = o.pending.borrow_mut();
        match pending.get(&key).copied() {
            None => {
                pending.insert(
                    key,
                    Pending {
                        from: self.here,
                        to,
                        t: self.t,
                        checked: None,
                    },
                );
            }
            // The same detour offered again from the same waypoint (a traversal that expands a
            // waypoint more than once, as IDA* does in every deepening round): offered again,
            // unless its check has failed.
            Some(p) if p.from == self.here && p.t == self.t => {
                if p.checked == Some(false) {
                    return;
                }
            }
            // The same arrival from another waypoint: the search keeps the first parent, so the
            // arrival stands or falls with that parent's move, checked now.
            Some(p) if p.checked.is_none() => {
                drop(pending);
                let ok = matches!(o.leg_check(p.from, p.to, p.t), Ok((_, None)));
                o.pending.borrow_mut().insert(
                    key,
                    Pending {
                        checked: Some(ok),
                        ..p
                    },
                );
                return;
            }
            Some(_) => return,
        }
        self.out.push(Detour::Move { to: pos, travel });
    }

    /// The corner that takes coordinate `a` to `value` from here ("lift"), and the goal with it
    /// ("hop"). Corners closer than MIN_STEP to where the arm is (or to the goal) change nothing
    /// but the time: against a moving obstacle they would let the map creep forward in micrometre
    /// steps instead of waiting.
    pub(super) fn lift_and_hop(&mut self, a: usize, value: f64) {
        let goal = self.oracle.planner.goal;
        if (value - self.here[a]).abs() >= MIN_STEP {
            let mut lift = self.here;
            lift[a] = value;
            self.offer(lift, a);
        }
        if (value - goal[a]).abs() >= MIN_STEP {
            let mut hop = goal;
            hop[a] = value;
            self.offer(hop, a);
        }
    }

    /// A wait of `d` seconds, if holding still that long collides with nothing.
    pub(super) fn wait(&mut self, d: f64) {
        if self
            .oracle
            .wait_check(self.here, self.t, self.t + d)
            .unwrap_or(false)
        {
            self.out.push(Detour::Wait {
                duration: ns(d).max(1),
            });
        }
    }

    /// Evading values straight from the two volumes at the contact (§2.4.3 function resolution on
    /// the colliding pair): on every driven axis, the addressed body's coordinate at which the
    /// colliding volume is just clear of the obstacle on either side.
    pub(super) fn volume_evasions(&mut self, m: &CollisionMoment, b_contact: [f64; 3]) {
        let p = self.oracle.planner;
        let (v, o) = (
            rigid_volume(p.scene, self.oracle.tl, m),
            m.obstacle_state.volume,
        );
        let margin = p.config.min_distance;
        for axis in Axis::ALL {
            let a = axis.index();
            let Some(d) = p.drivers[a] else { continue };
            let range = p.scene.body(d.body).axes[a]
                .map(|l| l.range)
                .unwrap_or([0.0, 0.0]);
            // The colliding body rides rigidly with the addressed one during the leg, so its
            // clearing values shift with the addressed body's coordinate at the contact.
            let rel = b_contact[a] - m.body_state.origin[a];
            let [below, above] =
                gantry_resolve::clearing_interval(&v, m.body_state.origin[a], &o, axis, margin)
                    .map(|x| x + rel);
            // 1 µm outward, rounded outward to the map's µm grid, so the point really clears.
            for value in [
                ((below - 1e-3) * 1000.0).floor() / 1000.0,
                ((above + 1e-3) * 1000.0).ceil() / 1000.0,
            ] {
                let own = value - d.offset;
                if own < range[0] - 1e-9 || own > range[1] + 1e-9 {
                    continue;
                }
                self.lift_and_hop(a, value);
            }
        }
    }
}

/// The box, at the contact, of the colliding body together with the bodies rigidly joined to it:
/// the nearest body of its chain with own axes (itself, or the channel above a cone) and every body
/// riding on that one without own axes on the way (a channel's cone, issue 17). They move as one,
/// so an evading value must clear all of them; for a body alone it is its own volume.
fn rigid_volume(scene: &Scene, tl: &Timeline, m: &CollisionMoment) -> gantry_geometry::Aabb {
    let b = m.body;
    let owns = |x: BodyId| scene.body(x).axes.iter().any(Option::is_some);
    let top = scene.chain(b).find(|c| owns(*c)).unwrap_or(b);
    // Riders of `top` whose path up to it crosses no own axis.
    let rigid = |d: BodyId| {
        d == top
            || scene.chain(d).take_while(|c| *c != top).all(|c| !owns(c))
                && scene.chain(d).any(|c| c == top)
    };
    let home = scene.home_state();
    let base = scene.absolute_origin(b, &home);
    let mut v = m.body_state.volume;
    for d in scene.body_ids().filter(|d| *d != b && rigid(*d)) {
        let at = scene.absolute_origin(d, &home);
        let origin: [f64; 3] = std::array::from_fn(|a| m.body_state.origin[a] + at[a] - base[a]);
        let own = tl.own(d);
        let body = scene.body(d);
        let mut w = body.shape.translated(origin);
        if let Some(dim) = &own.dimension {
            for a in 0..3 {
                w.min[a] += dim.min[a].position(m.contact);
                w.max[a] += dim.max[a].position(m.contact);
            }
        }
        let w = w.inflated(body.clearance);
        for a in 0..3 {
            v.min[a] = v.min[a].min(w.min[a]);
            v.max[a] = v.max[a].max(w.max[a]);
        }
    }
    v
}
