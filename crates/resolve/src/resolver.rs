//! The [`Resolver`] seam and its default strategy, [`FunctionResolver`] (thesis §2.4, §3.1.6).
//!
//! Given a collision moment, the function resolver proposes:
//!
//! 1. evading points for the moving body on every axis it can move (not yet evaded on, §2.4.5), both
//!    sides, from function resolution ([`crate::evade_axis`]) with the surrounding obstacles narrowing
//!    the solution space; the offset is divided between the owners of the axis in its chain
//!    (sub-devices, Fig. A.10) and row neighbours ahead are pushed;
//! 2. against a body: a wait until it has passed (Change Speed), unless the requester outranks it;
//! 3. against an idle body: moving it aside first (passive evading) so that it clears the box the
//!    moving body sweeps to its goal, if its priority allows;
//! 4. against a moving body: both correcting, the offset divided by capability (active evading,
//!    Collaborate — the thesis' prototype did not implement this), if its priority allows; when the
//!    requester outranks the blocker, the blocker takes the whole correction.
//!
//! Candidates come back sorted by cost, so "by least overall cost" is the first one; the path finder
//! may still combine them. Everything rejected on the way is reported as a [`Refusal`].

use gantry_geometry::profile::Kinematics;
use gantry_geometry::{Aabb, Axis, BodyId, Scene, State};

use crate::candidate::{AxisMove, Candidate, Direction, Refusal};
use crate::evade::{evade_axis, AxisEvasion, Probe};
use crate::rows::{push_ahead, Pusher};
use crate::split::{divide, Capability, Division};
use crate::{Activity, AxisSet, CollisionCase, Deck, Obstacle, Request, ResolveError};

/// Distances up to this (length units) are no evasion: the body already stands on that side, as it
/// does at the instant of first contact.
const ZERO_DISTANCE: f64 = 1e-9;

/// What a resolver found for one collision moment.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Resolution {
    /// Ways around, cheapest first.
    pub candidates: Vec<Candidate>,
    /// Ways considered and rejected, with the reason.
    pub refusals: Vec<Refusal>,
}

impl Resolution {
    /// The cheapest candidate.
    pub fn best(&self) -> Option<&Candidate> {
        self.candidates.first()
    }

    /// True when nothing avoids the collision: the target is unreachable from here (the refusals say
    /// why).
    pub fn is_unreachable(&self) -> bool {
        self.candidates.is_empty()
    }
}

/// A collision resolution strategy: from a collision moment to the ways around it.
pub trait Resolver {
    /// Candidates (cheapest first) and refusals for `moment` of the move described by `request`.
    fn resolve(
        &self,
        deck: &Deck<'_>,
        request: &Request,
        moment: &CollisionCase,
    ) -> Result<Resolution, ResolveError>;
}

impl<R: Resolver + ?Sized> Resolver for &R {
    fn resolve(
        &self,
        deck: &Deck<'_>,
        request: &Request,
        moment: &CollisionCase,
    ) -> Result<Resolution, ResolveError> {
        (**self).resolve(deck, request, moment)
    }
}

impl<R: Resolver + ?Sized> Resolver for Box<R> {
    fn resolve(
        &self,
        deck: &Deck<'_>,
        request: &Request,
        moment: &CollisionCase,
    ) -> Result<Resolution, ResolveError> {
        (**self).resolve(deck, request, moment)
    }
}

/// The no-op strategy: never proposes anything (every collision is a dead end). For tests and for
/// planners that only want straight moves.
impl Resolver for () {
    fn resolve(
        &self,
        _deck: &Deck<'_>,
        _request: &Request,
        _moment: &CollisionCase,
    ) -> Result<Resolution, ResolveError> {
        Ok(Resolution::default())
    }
}

/// Settings of the [`FunctionResolver`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ResolveConfig {
    /// Extra distance kept from every obstacle beyond the clearances (§16.2.5 "minimal distance
    /// between objects"), ≥ 0. Clearances themselves live in the volumes (§2.4.6).
    pub margin: f64,
    /// Added to every wait (s), ≥ 0: a little slack so the blocker is really gone.
    pub wait_slack: f64,
    /// How an offset is split between bodies that can all move along the axis.
    pub division: Division,
}

/// The default strategy: function resolution, waits, passive and active evading (module doc).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FunctionResolver {
    /// Its settings.
    pub config: ResolveConfig,
}

impl FunctionResolver {
    /// A resolver with the given settings.
    pub fn new(config: ResolveConfig) -> FunctionResolver {
        FunctionResolver { config }
    }
}

/// One owner of an axis in a chain: its own value and what it can do either way.
#[derive(Clone, Copy, Debug)]
struct Owner {
    body: BodyId,
    own: f64,
    kinematics: Kinematics,
    /// Distance to the range end toward negative / positive.
    room: [f64; 2],
}

fn owners_of(
    scene: &Scene,
    state: &State,
    chain_of: BodyId,
    axis: Axis,
    not_in: Option<BodyId>,
) -> Vec<Owner> {
    let a = axis.index();
    scene
        .owners(chain_of, axis)
        .into_iter()
        .filter(|o| not_in.is_none_or(|n| !scene.chain(n).any(|c| c == *o)))
        .filter_map(|o| {
            let limits = scene.body(o).axis(axis)?;
            let own = state.axis_values[o.index()][a];
            // Its range, narrowed where it or a body riding on it would leave the deck.
            let (reach, _) = crate::rows::deck_reach(scene, state, o, a);
            Some(Owner {
                body: o,
                own,
                kinematics: Kinematics::from(limits),
                room: [(own - reach[0]).max(0.0), (reach[1] - own).max(0.0)],
            })
        })
        .collect()
}

fn side_index(d: Direction) -> usize {
    match d {
        Direction::Negative => 0,
        Direction::Positive => 1,
    }
}

/// True when `b` is `root` or rides on it.
fn in_subtree(scene: &Scene, b: BodyId, root: BodyId) -> bool {
    scene.chain(b).any(|c| c == root)
}

/// A body with its volume and absolute origin at the collision moment.
#[derive(Clone, Copy)]
struct Placed {
    body: BodyId,
    volume: Aabb,
    origin: [f64; 3],
}

struct Ctx<'a, 'd> {
    deck: &'a Deck<'d>,
    request: &'a Request,
    moment: &'a CollisionCase,
    config: &'a ResolveConfig,
    /// Every body's volume at the moment (see [`Ctx::volumes`]).
    volumes: std::cell::OnceCell<Vec<Aabb>>,
    /// Reused between the axes' evasions.
    surroundings_buffer: std::cell::Cell<Vec<Aabb>>,
}

impl Ctx<'_, '_> {
    fn scene(&self) -> &Scene {
        self.deck.scene
    }

    fn state(&self) -> &State {
        &self.moment.state
    }

    /// Obstacle volumes around `around` that `relevant` keeps, except the bodies `skip` rejects,
    /// into `out` (cleared first).
    fn surroundings(
        &self,
        around: BodyId,
        relevant: impl Fn(&Aabb) -> bool,
        skip: impl Fn(BodyId) -> bool,
        out: &mut Vec<Aabb>,
    ) {
        let scene = self.scene();
        out.clear();
        out.extend(
            scene
                .objects
                .iter()
                .enumerate()
                .filter(|(i, o)| {
                    relevant(&o.aabb)
                        && self.moment.obstacle
                            != Obstacle::Object(gantry_geometry::ObjectId(*i as u32))
                })
                .map(|(_, o)| o.aabb),
        );
        // `around`'s chain once, so that "related" is one walk up each body's chain.
        let mut chain_of_around = vec![false; scene.bodies.len()];
        for c in scene.chain(around) {
            chain_of_around[c.index()] = true;
        }
        for (b, volume) in scene.body_ids().zip(self.volumes()) {
            if !relevant(volume) {
                continue;
            }
            let related = chain_of_around[b.index()] || scene.chain(b).any(|c| c == around);
            if related || self.moment.obstacle == Obstacle::Body(b) || skip(b) {
                continue;
            }
            out.push(*volume);
        }
    }

    /// Every body's volume at the moment, computed once per resolution.
    fn volumes(&self) -> &[Aabb] {
        self.volumes
            .get_or_init(|| {
                let scene = self.scene();
                scene
                    .body_ids()
                    .map(|b| scene.volume(b, self.state()))
                    .collect()
            })
            .as_slice()
    }

    /// Splits `distance` between `owners` moving `dir` and appends their moves.
    fn owner_moves(
        &self,
        owners: &[Owner],
        axis: Axis,
        dir: Direction,
        distance: f64,
        moves: &mut Vec<AxisMove>,
    ) -> Result<(), Refusal> {
        let caps: Vec<Capability> = owners
            .iter()
            .map(|o| Capability {
                kinematics: o.kinematics,
                capacity: o.room[side_index(dir)],
            })
            .collect();
        let split =
            divide(distance, &caps, self.config.division).ok_or_else(|| Refusal::OutOfRange {
                axis,
                direction: dir,
                distance,
                capacity: caps.iter().map(|c| c.capacity).sum(),
            })?;
        for (o, share) in owners.iter().zip(&split.shares) {
            if *share > 0.0 {
                moves.push(AxisMove {
                    body: o.body,
                    axis,
                    from: o.own,
                    to: o.own + dir.sign() * share,
                    duration: gantry_geometry::profile::minimum_duration(*share, o.kinematics),
                });
            }
        }
        Ok(())
    }

    /// The blocker-side owners the request may move: a parent carrying the blocker has its own
    /// priority (a RoMa carrying an idle gripper may be busy with a more urgent move).
    fn movable(&self, out: &mut Resolution, owners: Vec<Owner>) -> Vec<Owner> {
        owners
            .into_iter()
            .filter(|o| {
                let st = self.deck.status(o.body);
                let ok = st.priority <= self.request.priority;
                if !ok {
                    let refusal = Refusal::Priority {
                        body: o.body,
                        name: self.deck.name(o.body),
                        priority: st.priority,
                        requester: self.request.priority,
                    };
                    if !out.refusals.contains(&refusal) {
                        out.refusals.push(refusal);
                    }
                }
                ok
            })
            .collect()
    }

    /// Pushes row neighbours ahead of every move in `moves` (appending theirs); the cost is the slowest.
    fn push_and_cost(&self, axis: Axis, moves: &mut Vec<AxisMove>) -> Result<f64, Refusal> {
        let own_moves = moves.len();
        for i in 0..own_moves {
            let m = moves[i];
            push_ahead(
                self.deck,
                self.state(),
                Pusher {
                    body: m.body,
                    axis,
                    to: m.to,
                    requester: Some(self.moment.body),
                    priority: self.request.priority,
                    margin: self.config.margin,
                },
                moves,
            )?;
        }
        Ok(moves.iter().map(|m| m.duration).fold(0.0, f64::max))
    }

    /// Whether moving `dir` would pass the row neighbour `row` (from [`Ctx::row_blocker`]); if so
    /// the refusal is recorded in `out`.
    fn refuse_row_order(
        &self,
        row: Option<(BodyId, BodyId, Direction)>,
        dir: Direction,
        axis: Axis,
        out: &mut Resolution,
    ) -> bool {
        match row {
            Some((o, r, toward)) if toward == dir => {
                out.refusals.push(Refusal::RowOrder {
                    body: o,
                    name: self.deck.name(o),
                    neighbour: r,
                    neighbour_name: self.deck.name(r),
                    axis,
                });
                true
            }
            _ => false,
        }
    }

    /// The row neighbour of one of `owners` on `axis` that `obstacle` rides on (or is), with the
    /// direction it lies in.
    fn row_blocker(
        &self,
        owners: &[Owner],
        axis: Axis,
        obstacle: BodyId,
    ) -> Option<(BodyId, BodyId, Direction)> {
        let scene = self.scene();
        let a = axis.index();
        for o in owners {
            for &r in self.deck.rows.neighbours(o.body, axis) {
                if in_subtree(scene, obstacle, r) {
                    let pos =
                        |b: BodyId| scene.body(b).mount[a] + self.state().axis_values[b.index()][a];
                    let dir = if pos(r) > pos(o.body) {
                        Direction::Positive
                    } else {
                        Direction::Negative
                    };
                    return Some((o.body, r, dir));
                }
            }
        }
        None
    }

    /// Bodies pushed instead of avoided when `owners` move along `axis`: their row components.
    fn row_members(&self, owners: &[Owner], axis: Axis) -> Vec<BodyId> {
        self.deck
            .rows
            .components_of(owners.iter().map(|o| o.body), axis)
    }

    /// Function resolution for `body` (volume and origin at the moment) on one axis: reach from its
    /// owners' ranges, surroundings without the bodies that move along (the owners' subtrees), the
    /// row members that get pushed instead, and whatever `skip` rejects.
    fn axis_evasion(
        &self,
        who: Placed,
        owners: &[Owner],
        axis: Axis,
        obstacle: &Aabb,
        skip: impl Fn(BodyId) -> bool,
    ) -> AxisEvasion {
        let Placed {
            body,
            volume,
            origin,
        } = who;
        let scene = self.scene();
        let a = axis.index();
        let mut reach = [[0.0; 2]; 3];
        reach[a] = [
            origin[a] - owners.iter().map(|o| o.room[0]).sum::<f64>(),
            origin[a] + owners.iter().map(|o| o.room[1]).sum::<f64>(),
        ];
        let members = self.row_members(owners, axis);
        // Bodies that move along (the owners' and row members' subtrees): one walk up each chain.
        let mut roots = vec![false; scene.bodies.len()];
        for b in owners.iter().map(|o| o.body).chain(members.iter().copied()) {
            roots[b.index()] = true;
        }
        let probe = Probe {
            volume,
            origin,
            reach,
            axes: AxisSet::EMPTY.with(axis),
            margin: self.config.margin,
        };
        let mut surroundings = self.surroundings_buffer.take();
        // Only boxes that meet the probe across the axis can forbid anything on it (the test
        // `evade_axis` makes first), so the others are not collected.
        self.surroundings(
            body,
            |q| crate::evade::overlaps_across(&probe, a, q),
            |b| skip(b) || scene.chain(b).any(|c| roots[c.index()]),
            &mut surroundings,
        );
        let evasion = evade_axis(&probe, axis, obstacle, &surroundings);
        self.surroundings_buffer.replace(surroundings);
        evasion
    }

    /// The moves that bring `body` (at `origin`) to the evading point on side `dir`, split between
    /// its owners, with the pushes they cause, and their cost. `None` when it already clears that
    /// side (at first contact the body touches the obstacle: staying put is no evasion).
    fn side_moves(
        &self,
        body: BodyId,
        ev: &AxisEvasion,
        owners: &[Owner],
        dir: Direction,
        origin: [f64; 3],
    ) -> Result<Option<(f64, Vec<AxisMove>, f64)>, Refusal> {
        let side = match dir {
            Direction::Negative => ev.below,
            Direction::Positive => ev.above,
        };
        let distance = dir.sign() * (side.point - origin[ev.axis.index()]);
        if distance <= ZERO_DISTANCE {
            return Ok(None);
        }
        if !side.reachable {
            return Err(Refusal::RangeEnd {
                body,
                name: self.deck.name(body),
                axis: ev.axis,
                needed: side.point,
                limit: ev.reach[side_index(dir)],
            });
        }
        let mut moves = Vec::new();
        self.owner_moves(owners, ev.axis, dir, distance, &mut moves)?;
        let cost = self.push_and_cost(ev.axis, &mut moves)?;
        Ok(Some((side.point, moves, cost)))
    }

    fn evade(&self, out: &mut Resolution, volume: &Aabb, origin: [f64; 3], obstacle: &Aabb) {
        let scene = self.scene();
        let body = self.moment.body;
        for axis in Axis::ALL {
            if self.request.evaded.contains(axis) {
                out.refusals.push(Refusal::AlreadyEvaded { axis });
                continue;
            }
            let owners = owners_of(scene, self.state(), body, axis, None);
            if owners.is_empty() {
                continue;
            }
            let who = Placed {
                body,
                volume: *volume,
                origin,
            };
            let ev = self.axis_evasion(who, &owners, axis, obstacle, |_| false);
            let row = match self.moment.obstacle {
                Obstacle::Body(ob) => self.row_blocker(&owners, axis, ob),
                Obstacle::Object(_) => None,
            };
            for dir in Direction::BOTH {
                if self.refuse_row_order(row, dir, axis, out) {
                    continue;
                }
                match self.side_moves(body, &ev, &owners, dir, origin) {
                    Ok(Some((point, moves, cost))) => {
                        let mut waypoint = origin;
                        waypoint[axis.index()] = point;
                        out.candidates.push(Candidate::Evade {
                            axis,
                            direction: dir,
                            waypoint,
                            moves,
                            cost,
                        });
                    }
                    Ok(None) => {}
                    Err(r) => out.refusals.push(r),
                }
            }
        }
    }

    fn wait(&self, out: &mut Resolution) {
        let what = match self.moment.obstacle {
            Obstacle::Object(o) => self
                .scene()
                .objects
                .get(o.index())
                .map(|x| x.id.clone())
                .unwrap_or_default(),
            Obstacle::Body(b) => {
                let st = self.deck.status(b);
                if st.priority < self.request.priority {
                    out.refusals.push(Refusal::Outranks {
                        body: b,
                        name: self.deck.name(b),
                        priority: st.priority,
                        requester: self.request.priority,
                    });
                    return;
                }
                self.deck.name(b)
            }
        };
        let contact = self.moment.contact;
        // A blocker known to be at rest from before the contact stays where it is: waiting for
        // the separation only meets it again later (the body would pass through it).
        // An object never moves by itself.
        let moves_after_contact = matches!(self.moment.obstacle, Obstacle::Body(_))
            && self.moment.obstacle_rests_from.is_none_or(|t| t > contact);
        match self.moment.separation {
            Some(t) if t > contact && moves_after_contact => out.candidates.push(Candidate::Wait {
                duration: t - contact + self.config.wait_slack,
            }),
            _ => out.refusals.push(Refusal::NeverSeparates { what }),
        }
    }

    /// One wait until the bodies carrying the moving one have ended their committed motion, when
    /// they still move after the contact: whatever the obstacle, the carriers may be what brings
    /// the body to it.
    fn wait_for_carrier(&self, out: &mut Resolution) {
        if let Some(until) = self.moment.carriers_rest_from {
            if until > self.moment.contact {
                out.candidates.push(Candidate::WaitForCarrier {
                    until,
                    cost: until - self.moment.contact,
                });
            }
        }
    }

    /// One wait until the blocking body's committed motion has ended, whatever the priorities (it
    /// only delays the requester): after it the blocker stays put, so the search need not creep
    /// forward behind it in small waits. Only for a body whose rest time is known.
    fn wait_until_rest(&self, out: &mut Resolution) {
        if let (Obstacle::Body(_), Some(until)) =
            (self.moment.obstacle, self.moment.obstacle_rests_from)
        {
            out.candidates.push(Candidate::WaitUntilRest {
                until,
                cost: (until - self.moment.contact).max(0.0),
            });
        }
    }

    /// Passive evading: the idle blocker leaves the box the moving body sweeps to its goal.
    fn move_blocker(
        &self,
        out: &mut Resolution,
        blocker: BodyId,
        volume: &Aabb,
        origin: [f64; 3],
        blocker_volume: &Aabb,
    ) {
        let scene = self.scene();
        let body = self.moment.body;
        let mut clear = *volume;
        if let Some(goal) = self.request.goal {
            for i in 0..3 {
                let d = goal[i] - origin[i];
                clear.min[i] = clear.min[i].min(volume.min[i] + d);
                clear.max[i] = clear.max[i].max(volume.max[i] + d);
            }
        }
        let b_origin = scene.absolute_origin(blocker, self.state());
        for axis in Axis::ALL {
            let owners = self.movable(
                out,
                owners_of(scene, self.state(), blocker, axis, Some(body)),
            );
            if owners.is_empty() {
                continue;
            }
            let who = Placed {
                body: blocker,
                volume: *blocker_volume,
                origin: b_origin,
            };
            let ev = self.axis_evasion(who, &owners, axis, &clear, |b| scene.related(b, body));
            for dir in Direction::BOTH {
                match self.side_moves(blocker, &ev, &owners, dir, b_origin) {
                    Ok(Some((_, moves, cost))) => out.candidates.push(Candidate::MoveBlocker {
                        blocker,
                        axis,
                        direction: dir,
                        moves,
                        cost,
                    }),
                    Ok(None) => {}
                    Err(r) => out.refusals.push(r),
                }
            }
        }
    }

    /// Active evading: both correct along one axis, in opposite directions.
    fn collaborate(
        &self,
        out: &mut Resolution,
        blocker: BodyId,
        volume: &Aabb,
        origin: [f64; 3],
        blocker_volume: &Aabb,
    ) {
        let scene = self.scene();
        let body = self.moment.body;
        let outranks = self.deck.status(blocker).priority < self.request.priority;
        for axis in Axis::ALL {
            if self.request.evaded.contains(axis) {
                continue;
            }
            let a = axis.index();
            let mine = if outranks {
                Vec::new()
            } else {
                owners_of(scene, self.state(), body, axis, Some(blocker))
            };
            let theirs = self.movable(
                out,
                owners_of(scene, self.state(), blocker, axis, Some(body)),
            );
            if theirs.is_empty() {
                continue;
            }
            // On a shared row (rail, beam) they can only correct away from each other.
            let all_mine = owners_of(scene, self.state(), body, axis, None);
            let row = self.row_blocker(&all_mine, axis, blocker);
            for dir in Direction::BOTH {
                if self.refuse_row_order(row, dir, axis, out) {
                    continue;
                }
                let distance = match dir {
                    Direction::Positive => blocker_volume.max[a] - volume.min[a],
                    Direction::Negative => volume.max[a] - blocker_volume.min[a],
                } + self.config.margin;
                if distance <= ZERO_DISTANCE {
                    // Not overlapping this way along the axis: nothing to correct.
                    continue;
                }
                // Both sides share one split: the requester's owners go `dir`, the blocker's the other way.
                let caps: Vec<Capability> = mine
                    .iter()
                    .map(|o| (o, dir))
                    .chain(theirs.iter().map(|o| (o, dir.opposite())))
                    .map(|(o, d)| Capability {
                        kinematics: o.kinematics,
                        capacity: o.room[side_index(d)],
                    })
                    .collect();
                let Some(split) = divide(distance, &caps, self.config.division) else {
                    out.refusals.push(Refusal::OutOfRange {
                        axis,
                        direction: dir,
                        distance,
                        capacity: caps.iter().map(|c| c.capacity).sum(),
                    });
                    continue;
                };
                let mut moves = Vec::new();
                let mut shift = 0.0;
                for (i, share) in split.shares.iter().enumerate() {
                    if *share <= 0.0 {
                        continue;
                    }
                    let (o, d) = if i < mine.len() {
                        shift += dir.sign() * share;
                        (&mine[i], dir)
                    } else {
                        (&theirs[i - mine.len()], dir.opposite())
                    };
                    moves.push(AxisMove {
                        body: o.body,
                        axis,
                        from: o.own,
                        to: o.own + d.sign() * share,
                        duration: gantry_geometry::profile::minimum_duration(*share, o.kinematics),
                    });
                }
                match self.push_and_cost(axis, &mut moves) {
                    Ok(cost) => {
                        let mut waypoint = origin;
                        waypoint[a] += shift;
                        out.candidates.push(Candidate::Collaborate {
                            blocker,
                            axis,
                            direction: dir,
                            waypoint,
                            moves,
                            cost,
                        });
                    }
                    Err(r) => out.refusals.push(r),
                }
            }
        }
    }
}

fn finite(what: &'static str, value: f64) -> Result<(), ResolveError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ResolveError::NotFinite { what, value })
    }
}

fn validate(
    deck: &Deck<'_>,
    request: &Request,
    moment: &CollisionCase,
    config: &ResolveConfig,
) -> Result<(), ResolveError> {
    let scene = deck.scene;
    let n = scene.bodies.len();
    let check_body = |b: BodyId| {
        if b.index() < n {
            Ok(())
        } else {
            Err(ResolveError::UnknownBody {
                index: b.0,
                bodies: n,
            })
        }
    };
    check_body(moment.body)?;
    crate::rows::check_deck(deck, &moment.state)?;
    finite("the contact time", moment.contact)?;
    if let Some(t) = moment.separation {
        if !(t.is_finite() || t == f64::INFINITY) {
            return Err(ResolveError::NotFinite {
                what: "the separation time",
                value: t,
            });
        }
    }
    if let Some(t) = moment.obstacle_rests_from {
        if t.is_nan() || t == f64::INFINITY {
            return Err(ResolveError::NotFinite {
                what: "the obstacle's rest time (finite, or -inf for a body that never moved)",
                value: t,
            });
        }
    }
    if let Some(t) = moment.carriers_rest_from {
        if t.is_nan() || t == f64::INFINITY {
            return Err(ResolveError::NotFinite {
                what: "the carriers' rest time (finite, or -inf when they never moved)",
                value: t,
            });
        }
    }
    if let Some((a, b)) = moment.volumes {
        if !(a.is_valid() && b.is_valid()) {
            return Err(ResolveError::NotFinite {
                what: "a detected volume (finite, min <= max)",
                value: f64::NAN,
            });
        }
    }
    if let Some(g) = request.goal {
        for v in g {
            finite("the goal", v)?;
        }
    }
    if !(config.margin.is_finite() && config.margin >= 0.0) {
        return Err(ResolveError::NotFinite {
            what: "the margin (finite, >= 0)",
            value: config.margin,
        });
    }
    if !(config.wait_slack.is_finite() && config.wait_slack >= 0.0) {
        return Err(ResolveError::NotFinite {
            what: "the wait slack (finite, >= 0)",
            value: config.wait_slack,
        });
    }
    match moment.obstacle {
        Obstacle::Object(o) => {
            if o.index() >= scene.objects.len() {
                return Err(ResolveError::UnknownObject {
                    index: o.0,
                    objects: scene.objects.len(),
                });
            }
        }
        Obstacle::Body(b) => {
            check_body(b)?;
            if scene.related(b, moment.body) {
                return Err(ResolveError::RelatedObstacle {
                    body: deck.name(moment.body),
                    obstacle: deck.name(b),
                });
            }
        }
    }
    Ok(())
}

impl Resolver for FunctionResolver {
    fn resolve(
        &self,
        deck: &Deck<'_>,
        request: &Request,
        moment: &CollisionCase,
    ) -> Result<Resolution, ResolveError> {
        validate(deck, request, moment, &self.config)?;
        let ctx = Ctx {
            deck,
            request,
            moment,
            config: &self.config,
            volumes: Default::default(),
            surroundings_buffer: Default::default(),
        };
        let scene = deck.scene;
        let origin = scene.absolute_origin(moment.body, &moment.state);
        let (volume, obstacle) = moment.volumes.unwrap_or_else(|| {
            (
                scene.volume(moment.body, &moment.state),
                match moment.obstacle {
                    Obstacle::Object(o) => scene.objects[o.index()].aabb,
                    Obstacle::Body(b) => scene.volume(b, &moment.state),
                },
            )
        });
        let mut out = Resolution::default();
        ctx.evade(&mut out, &volume, origin, &obstacle);
        ctx.wait_until_rest(&mut out);
        ctx.wait_for_carrier(&mut out);
        ctx.wait(&mut out);
        if let Obstacle::Body(b) = moment.obstacle {
            let st = deck.status(b);
            if st.priority > request.priority {
                out.refusals.push(Refusal::Priority {
                    body: b,
                    name: deck.name(b),
                    priority: st.priority,
                    requester: request.priority,
                });
            } else {
                match st.activity {
                    Activity::Idle => ctx.move_blocker(&mut out, b, &volume, origin, &obstacle),
                    Activity::Moving => ctx.collaborate(&mut out, b, &volume, origin, &obstacle),
                }
            }
        }
        out.candidates.sort_by(|x, y| x.cost().total_cmp(&y.cost()));
        Ok(out)
    }
}
