//! The screens: cheap, certain tests that decide what the exact detection query would decide the
//! same way, so the query is not paid for — a detour into the same parked obstacle (slab test), a
//! one-axis detour into a parked body, a leg whose boxes meet nothing (broad phase), a smoothing
//! attempt whose knot puts a moving body into a fixed object. A unit test plans a seeded sample
//! with and without them and compares the reports bit for bit.

use super::*;
use gantry_detect::screen::swept_box;

/// Per body, when the committed motions of its whole chain have ended and no box of the chain
/// changes size any more (a tip taken or dropped, a gripper opening): from then on each box is
/// its box at that instant moved with the drivers ([`box_at`]).
pub(super) fn rest_from(scene: &Scene, tl: &Timeline) -> Vec<f64> {
    let own: Vec<f64> = scene
        .body_ids()
        .map(|b| tl.end_time(b).max(resize_end(tl, b)))
        .collect();
    scene
        .body_ids()
        .map(|b| {
            scene
                .chain(b)
                .map(|c| own[c.index()])
                .fold(f64::NEG_INFINITY, f64::max)
        })
        .collect()
}

/// When `b`'s box stops changing size (`−∞` for one that never does).
fn resize_end(tl: &Timeline, b: BodyId) -> f64 {
    tl.own(b)
        .dimension
        .as_ref()
        .map_or(f64::NEG_INFINITY, |d| d.change_end())
}

/// `b`'s box (clearance included) with its own values from `state` and its size at `t`: the
/// scene's box with the corners offset by its dimension motion, as detection has it.
pub(super) fn box_at(
    scene: &Scene,
    tl: &Timeline,
    b: BodyId,
    state: &State,
    t: f64,
) -> gantry_geometry::Aabb {
    let v = scene.volume(b, state);
    tl.own(b).dimension.as_ref().map_or(v, |d| d.resized(v, t))
}

impl Oracle<'_, '_> {
    /// For a collision with something that stays put from `t` on (a static object, or a body with
    /// no committed motion left), a test that a straight detour from `here` certainly runs into
    /// that same obstacle with the same colliding volume: on a straight-line leg the volume slides
    /// along `to − here` (on the axes whose drivers it rides), so meeting a fixed box is a slab test
    /// on the path parameter — exact, no time profile needed. Only clear overlaps count (the
    /// obstacle shrunk by 1 µm), so the leg check never disagrees; such a detour would only be
    /// offered to fail its check. `None` when nothing can be said (other coordinations, moving
    /// obstacles).
    pub(super) fn same_blocker(
        &self,
        m: &CollisionMoment,
        here: [f64; 3],
        b_contact: [f64; 3],
        t: f64,
    ) -> Option<impl Fn([f64; 3]) -> bool> {
        let p = self.planner;
        if p.config.coordination != gantry_geometry::profile::Coordination::StraightLine {
            return None;
        }
        let fixed = match m.obstacle {
            Obstacle::Object(o) => self.tl.detector.object_motion(o).is_none(),
            Obstacle::Body(b) => self.tl.end_time(b) <= t && !p.moving_bodies().any(|x| x == b),
        };
        // A channel and an object with openings: whether a leg enters an opening or a wall is
        // detection's question (issue 17).
        if let Obstacle::Object(o) = m.obstacle {
            let openings = p
                .scene
                .objects
                .get(o.index())
                .is_some_and(|x| x.openings.is_some());
            if openings && p.scene.body(m.body).enters_openings() {
                return None;
            }
        }
        // Boxes that change size over time (a gripper opening) are left to detection.
        let resizes = |b: BodyId| self.tl.own(b).dimension.is_some();
        if !fixed || resizes(m.body) || matches!(m.obstacle, Obstacle::Body(b) if resizes(b)) {
            return None;
        }
        let rides: [bool; 3] = std::array::from_fn(|a| {
            p.drivers[a].is_some_and(|d| p.scene.chain(m.body).any(|c| c == d.body))
        });
        let mut v = m.body_state.volume;
        for a in 0..3 {
            if rides[a] {
                let back = here[a] - b_contact[a];
                v.min[a] += back;
                v.max[a] += back;
            }
        }
        let o = m.obstacle_state.volume.inflated(-1e-3);
        Some(move |to: [f64; 3]| {
            let d = std::array::from_fn(|a| if rides[a] { to[a] - here[a] } else { 0.0 });
            gantry_detect::screen::translation_meets(&v, d, &o)
        })
    }
}

impl Oracle<'_, '_> {
    /// Whether a detour from `here` to `to` that moves one axis only certainly runs a body riding
    /// that axis' driver into a body at rest: a box translated along one axis sweeps exactly the
    /// box stretched along it, so a clear overlap (1 µm) of that stretched box with a parked body's
    /// box is a collision the detour's check would find. Catches, above all, a channel sent past
    /// its neighbour on the beam (the evading values of the two colliding volumes ignore rows),
    /// which would otherwise cost a detection query per offer. Bodies whose chain is not at rest
    /// from `t` on, or whose box changes size, are left to detection. `parked` caches, per axis,
    /// the riders of its driver and the other bodies, with the addressed body at `here`.
    pub(super) fn lift_hits_parked_body(
        &self,
        state_here: &State,
        here: [f64; 3],
        to: [f64; 3],
        t: f64,
        parked: &[std::cell::OnceCell<LiftSets>; 3],
        at_rest: &std::cell::OnceCell<Vec<ParkedBody>>,
    ) -> bool {
        let p = self.planner;
        if p.config.screens == Screens::Off {
            return false;
        }
        let mut changed = (0..3).filter(|&a| to[a] != here[a]);
        let (Some(a), None) = (changed.next(), changed.next()) else {
            return false;
        };
        if p.drivers[a].is_none() {
            return false;
        }
        let sets = parked[a].get_or_init(|| {
            let bodies = self.parked_bodies(state_here, here, t, at_rest);
            let mut sets = LiftSets {
                movers: Vec::with_capacity(bodies.len()),
                union: None,
                fixed: Vec::with_capacity(bodies.len()),
            };
            for &(b, v, rides) in bodies {
                if rides[a] {
                    sets.union = Some(sets.union.map_or(v, |u| u.union(&v)));
                    sets.movers.push((b, v));
                } else {
                    sets.fixed.push((b, v.inflated(-1e-3)));
                }
            }
            sets
        });
        let Some(union) = sets.union else {
            return false;
        };
        let delta = to[a] - here[a];
        let along: [bool; 3] = std::array::from_fn(|k| k == a);
        let (lo, hi) = ([delta.min(0.0); 3], [delta.max(0.0); 3]);
        let stretch = |v: gantry_geometry::Aabb| swept_box(v, along, lo, hi);
        let all = stretch(union);
        let hit = sets.fixed.iter().any(|&(f, fv)| {
            fv.is_valid()
                && all.overlaps(&fv)
                && sets
                    .movers
                    .iter()
                    .any(|&(m, mv)| stretch(mv).overlaps(&fv) && !p.scene.related(m, f))
        });
        if hit {
            p.count(|c| c.detours_dropped += 1);
        }
        hit
    }
}

/// A body at rest from a detour's start: its box with the addressed body at the detour's start,
/// and the driven axes it rides.
pub(super) type ParkedBody = (BodyId, gantry_geometry::Aabb, [bool; 3]);

impl Oracle<'_, '_> {
    /// The bodies whose chain is at rest from `t` on and whose box keeps its size, placed with the
    /// addressed body at `here` (computed once per detour round, in `cache`).
    pub(super) fn parked_bodies<'c>(
        &self,
        state_here: &State,
        here: [f64; 3],
        t: f64,
        cache: &'c std::cell::OnceCell<Vec<ParkedBody>>,
    ) -> &'c [ParkedBody] {
        let p = self.planner;
        cache.get_or_init(|| {
            // Where the drivers put everything riding them with the addressed body at `here`.
            let shift = p.driver_shift(state_here, here);
            p.scene
                .body_ids()
                .filter(|&b| {
                    self.rest_from.get_or_init(|| rest_from(p.scene, self.tl))[b.index()] <= t
                })
                .map(|b| {
                    let rides = p.rides[b.index()];
                    let v = box_at(p.scene, self.tl, b, state_here, t);
                    (b, swept_box(v, rides, shift, shift), rides)
                })
                .collect()
        })
    }
}

/// What [`Oracle::certainly_free`] needs of the deck, once per search.
pub(super) struct BroadPhase {
    /// Every body's own values once all committed motion has ended.
    settled: State,
    /// Every body's volume in `settled`, with its size once it no longer changes.
    volumes: Vec<gantry_geometry::Aabb>,
    /// Every object's box, grown by `SLACK` (copied at the search's second leg check).
    objects: std::cell::OnceCell<Vec<gantry_geometry::Aabb>>,
    /// Leg checks so far.
    checks: std::cell::Cell<u32>,
}

impl Oracle<'_, '_> {
    /// Whether a leg from `from` to `to` starting at `t`, checked up to `end`, certainly touches
    /// nothing — a broad phase in front of the exact query. Every rest-to-rest axis of a leg moves
    /// monotonically, so each moving body stays inside the box spanned by its boxes at the two
    /// ends; another body stays inside the range of its committed motion over the window; objects
    /// stay put. When none of these boxes overlap (with `SLACK` against objects and other bodies)
    /// and no two moving bodies whose relative position the leg changes overlap (strictly, as
    /// detection counts contact: neighbours on a beam touch), detection cannot find a collision,
    /// and the query is skipped. Only for moving chains at rest apart from the leg, and
    /// never while an object is carried or a box changes size (the exact query covers those).
    pub(super) fn certainly_free(&self, from: [f64; 3], to: [f64; 3], t: f64, end: f64) -> bool {
        let p = self.planner;
        // An object carried (or to be carried) from `t` on moves with its gripper: left to the
        // exact query. Carries that ended before are history; their objects stay put.
        let carried = self
            .tl
            .carries
            .iter()
            .any(|c| c.until.is_none_or(|u| u > t));
        if p.config.screens == Screens::Off || carried {
            return false;
        }
        let bp = self.broad_phase.get_or_init(|| self.new_broad_phase());
        let rest = self.rest_from.get_or_init(|| rest_from(p.scene, self.tl));
        if p.moving.iter().any(|m| rest[m.index()] > t) {
            return false;
        }
        let (s0, s1) = (
            p.driver_shift(&bp.settled, from),
            p.driver_shift(&bp.settled, to),
        );
        let movers = self.leg_hulls(bp, s0, s1);
        let Some(all) = movers.iter().map(|(_, h)| *h).reduce(|a, b| a.union(&b)) else {
            return true;
        };
        let free = !self.meets_an_object(bp, &movers, &all, t)
            && movers_apart(p, &movers, s0, s1)
            && self.others_clear(bp, rest, &movers, &all, t, end);
        if free {
            p.count(|c| c.legs_free += 1);
        }
        free
    }

    /// What the broad phase needs of the deck, once per search: every body's volume once all
    /// committed motion has ended (the deck the caller has, or computed).
    fn new_broad_phase(&self) -> BroadPhase {
        let scene = self.planner.scene;
        let settled = match self.settled {
            Some(s) => s.clone(),
            None => self.tl.state_at(self.tl.makespan()),
        };
        // Used only for bodies at rest (sizes included) before the leg: their final size.
        let volumes = scene
            .body_ids()
            .map(|b| box_at(scene, self.tl, b, &settled, f64::INFINITY))
            .collect();
        BroadPhase {
            settled,
            volumes,
            objects: std::cell::OnceCell::new(),
            checks: std::cell::Cell::new(0),
        }
    }

    /// Each moving body's box over the leg: its settled box moved to the leg's two ends (the
    /// drivers shifted by `s0` and `s1`).
    fn leg_hulls(
        &self,
        bp: &BroadPhase,
        s0: [f64; 3],
        s1: [f64; 3],
    ) -> Vec<(BodyId, gantry_geometry::Aabb)> {
        let p = self.planner;
        let (lo, hi): ([f64; 3], [f64; 3]) = (
            std::array::from_fn(|k| s0[k].min(s1[k])),
            std::array::from_fn(|k| s0[k].max(s1[k])),
        );
        p.moving
            .iter()
            .map(|&m| {
                (
                    m,
                    swept_box(bp.volumes[m.index()], p.rides[m.index()], lo, hi),
                )
            })
            .collect()
    }

    /// Whether a moving body's leg box meets an object (grown by `SLACK`, so that rounding —
    /// these boxes are sums in another order than detection's — can only send a touching leg to
    /// the exact query). Objects are not carried here, so each stays where the detector keeps it
    /// (outside updates included): read in place by a search's first leg check (most searches
    /// check one), copied once for the others.
    fn meets_an_object(
        &self,
        bp: &BroadPhase,
        movers: &[(BodyId, gantry_geometry::Aabb)],
        all: &gantry_geometry::Aabb,
        t: f64,
    ) -> bool {
        let scene = self.planner.scene;
        let grown = |i: usize| {
            self.tl
                .detector
                .object_box_at(ObjectId(i as u32), t)
                .map(|o| o.inflated(SLACK))
        };
        let hits_grown = |o: &gantry_geometry::Aabb| {
            all.overlaps(o) && movers.iter().any(|(_, h)| h.overlaps(o))
        };
        let first = bp.checks.replace(bp.checks.get() + 1) == 0;
        if first {
            (0..scene.objects.len()).any(|i| grown(i).is_some_and(|o| hits_grown(&o)))
        } else {
            bp.objects
                .get_or_init(|| (0..scene.objects.len()).filter_map(grown).collect())
                .iter()
                .any(hits_grown)
        }
    }

    /// Whether every body that does not ride a driver — its box at rest, or the range its
    /// committed motion covers over the window — stays clear of the moving bodies' leg boxes
    /// (with `SLACK`).
    #[allow(clippy::too_many_arguments)]
    fn others_clear(
        &self,
        bp: &BroadPhase,
        rest: &[f64],
        movers: &[(BodyId, gantry_geometry::Aabb)],
        all: &gantry_geometry::Aabb,
        t: f64,
        end: f64,
    ) -> bool {
        let p = self.planner;
        let scene = p.scene;
        for b in scene.body_ids() {
            // A body that rides a driver is one of the movers.
            if p.rides[b.index()] != [false; 3] {
                continue;
            }
            let swept = if rest[b.index()] <= t {
                bp.volumes[b.index()]
            } else {
                self.committed_range(b, t, end)
            };
            let o = swept.inflated(SLACK);
            if all.overlaps(&o)
                && movers
                    .iter()
                    .any(|(m, h)| h.overlaps(&o) && !scene.related(*m, b))
            {
                return false;
            }
        }
        true
    }

    /// The box `b` covers over `[t, end]` by its chain's committed motion and its own changes of
    /// size (clearance included).
    fn committed_range(&self, b: BodyId, t: f64, end: f64) -> gantry_geometry::Aabb {
        let scene = self.planner.scene;
        let body = scene.body(b);
        let (mut lo, mut hi) = ([0.0; 3], [0.0; 3]);
        for c in scene.chain(b) {
            let cb = scene.body(c);
            let own = self.tl.own(c);
            for k in 0..3 {
                let r = own.axes[k].range_on(t, end);
                lo[k] += cb.mount[k] + r[0];
                hi[k] += cb.mount[k] + r[1];
            }
        }
        if let Some(d) = &self.tl.own(b).dimension {
            for k in 0..3 {
                lo[k] += d.min[k].range_on(t, end)[0];
                hi[k] += d.max[k].range_on(t, end)[1];
            }
        }
        gantry_geometry::Aabb {
            min: std::array::from_fn(|k| lo[k] + body.shape.min[k] - body.clearance),
            max: std::array::from_fn(|k| hi[k] + body.shape.max[k] + body.clearance),
        }
    }
}

/// Moving bodies among themselves: only pairs whose relative position changes during the leg
/// (they ride different drivers, and one of those moves) can meet. A pair that keeps it does not
/// overlap during the leg, as it did not at its start (reached by a checked leg). Strict, as
/// detection counts contact: neighbours on a beam touch.
fn movers_apart(
    p: &MovePlanner<'_>,
    movers: &[(BodyId, gantry_geometry::Aabb)],
    s0: [f64; 3],
    s1: [f64; 3],
) -> bool {
    for (i, (a, ha)) in movers.iter().enumerate() {
        for (b, hb) in &movers[i + 1..] {
            let (ra, rb) = (p.rides[a.index()], p.rides[b.index()]);
            let relative = (0..3).any(|k| ra[k] != rb[k] && s0[k] != s1[k]);
            if relative && ha.overlaps(hb) && !p.scene.related(*a, *b) {
                return false;
            }
        }
    }
    true
}

/// [`Oracle::lift_hits_parked_body`]'s bodies for one axis: the riders of its driver (and the box
/// around them) and the other bodies (shrunk by 1 µm), all at rest from the detour's start.
#[derive(Default)]
pub(super) struct LiftSets {
    movers: Vec<(BodyId, gantry_geometry::Aabb)>,
    union: Option<gantry_geometry::Aabb>,
    fixed: Vec<(BodyId, gantry_geometry::Aabb)>,
}

/// A cheap, certain test of a smoothing attempt: the moving bodies (those whose box does not change
/// size and whose chain has no committed motion left) at their place at the move's start, and the
/// objects that stay where they are, shrunk by 1 µm so that only clear overlaps count. Moving the
/// addressed body to a knot moves each of these bodies by the same amount on the axes it rides; a
/// clear overlap there is a collision the exact check would find too, so the attempt can be given
/// up at once (like `same_blocker` for detours).
pub(super) struct KnotScreen {
    /// Where the addressed body starts (knots are absolute positions of it).
    start: [f64; 3],
    /// Moving bodies' volumes at the start, with the axes on which they ride a driver.
    bodies: Vec<(gantry_geometry::Aabb, [bool; 3])>,
    /// Fixed objects (shrunk by 1 µm).
    objects: Vec<gantry_geometry::Aabb>,
}

impl KnotScreen {
    pub(super) fn new(
        planner: &MovePlanner<'_>,
        tl: &Timeline,
        state0: &State,
        t0: f64,
    ) -> KnotScreen {
        let scene = planner.scene;
        let rest = rest_from(scene, tl);
        let bodies = planner
            .moving
            .iter()
            .map(|b| (b, &planner.rides[b.index()]))
            // Only bodies whose whole chain is at rest from `t0` on apart from the drivers' new
            // motion: their volume then follows the knots exactly.
            .filter(|(b, _)| rest[b.index()] <= t0)
            .map(|(&b, rides)| (box_at(scene, tl, b, state0, t0), *rides))
            .collect();
        // A channel (or a head's tips) may stand in an object's openings, which only the exact
        // query decides.
        let channels = planner
            .moving
            .iter()
            .any(|b| crate::tips::opening_body_of(scene, *b).is_some());
        let objects = (0..scene.objects.len())
            .filter_map(|i| {
                let id = ObjectId(i as u32);
                if planner.exempt == Some(id)
                    || tl.detector.object_motion(id).is_some()
                    || (channels && scene.objects[i].openings.is_some())
                {
                    return None;
                }
                Some(tl.detector.object_box_at(id, t0)?.inflated(-1e-3))
            })
            .filter(|o| o.is_valid())
            .collect();
        KnotScreen {
            start: planner.start,
            bodies,
            objects,
        }
    }

    /// The route piece of the first knot at which a moving body clearly overlaps a fixed object.
    pub(super) fn first_certain_hit(
        &self,
        planner: &MovePlanner<'_>,
        knots: &[TimeKnot],
    ) -> Option<usize> {
        if planner.config.screens == Screens::Off {
            return None;
        }
        let hit = self.certain_hit(knots);
        if hit.is_some() {
            planner.count(|c| c.smoothings_condemned += 1);
        }
        hit
    }

    pub(super) fn certain_hit(&self, knots: &[TimeKnot]) -> Option<usize> {
        let shift =
            |k: &TimeKnot| -> [f64; 3] { std::array::from_fn(|a| k.position[a] - self.start[a]) };
        let moved = |v: &gantry_geometry::Aabb, rides: &[bool; 3], lo: [f64; 3], hi: [f64; 3]| {
            swept_box(*v, *rides, lo, hi)
        };
        // Per body, the objects its box meets anywhere between the knots' extremes: the only ones
        // worth testing knot by knot.
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for k in knots {
            let d = shift(k);
            for a in 0..3 {
                lo[a] = lo[a].min(d[a]);
                hi[a] = hi[a].max(d[a]);
            }
        }
        // Objects met by the box around all bodies' sweeps first (one test per object), then the
        // pairs per body among those.
        let sweeps: Vec<gantry_geometry::Aabb> = self
            .bodies
            .iter()
            .map(|(v, rides)| moved(v, rides, lo, hi))
            .collect();
        let all = sweeps.iter().copied().reduce(|a, b| a.union(&b))?;
        let mut near: Vec<(usize, usize)> = Vec::new();
        for (j, o) in self.objects.iter().enumerate() {
            if all.overlaps(o) {
                near.extend(
                    sweeps
                        .iter()
                        .enumerate()
                        .filter(|(_, swept)| swept.overlaps(o))
                        .map(|(i, _)| (i, j)),
                );
            }
        }
        if near.is_empty() {
            return None;
        }
        knots.iter().find_map(|k| {
            let d = shift(k);
            near.iter()
                .any(|&(i, j)| {
                    let (v, rides) = &self.bodies[i];
                    moved(v, rides, d, d).overlaps(&self.objects[j])
                })
                .then_some(k.piece)
        })
    }
}
