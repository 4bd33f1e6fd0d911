//! Rows of bodies that must keep their order: arms on one x rail, pipetting channels on one y beam.
//! Moving one of them toward its neighbours pushes them along, in order, within their ranges — or the
//! target is unreachable, and the [`Refusal`] says which body stops it and why (range end, priority,
//! or a neighbour that is moving itself).
//!
//! Rows come from geometry by default ([`Rows::derive`]): two bodies form a row on axis `a` when both
//! own `a`, ride the same frame (both roots, or siblings under one parent) and their volumes overlap
//! on the other two axes in *every* reachable state. Such bodies can never be separated sideways, so
//! they can never pass each other along `a`. The test is closed-form: on each other axis the worst case
//! is one body at its lowest and the other at its highest own value. On the default EVO 150 deck this
//! finds the eight channels on the LiHa's y beam and LiHa–RoMa, LiHa–MCA96 on the x rail; RoMa and
//! MCA96 can stand at different depths in the scene model, so geometry alone does not order them.
//! Where the hardware does (one physical rail), [`Rows::with_rail`] orders the arms on it whose boxes
//! can meet (the engine's `Config::rail_axis`), and [`Rows::with_row`] declares any row explicitly.

use gantry_geometry::{Axis, BodyId, Scene, State};

use crate::candidate::{AxisMove, Refusal};
use crate::{Activity, Deck, Priority, ResolveError};
use gantry_geometry::profile::{minimum_duration, Kinematics};

/// What is wrong with an explicit row.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum RowError {
    /// A body index is outside the scene.
    #[error("body #{index} does not exist; the scene has {bodies} bodies")]
    UnknownBody {
        /// The index given.
        index: u32,
        /// Number of bodies in the scene.
        bodies: usize,
    },
    /// A member has no motor on the row's axis.
    #[error("{name} has no {axis} axis; only bodies that own the row's axis can form a row on it")]
    NotOwner {
        /// The body's identifier.
        name: String,
        /// The row's axis.
        axis: Axis,
    },
    /// Members ride different frames, so their own-axis values cannot be compared.
    #[error("{first} and {second} have different parents; a row's members must share one frame")]
    DifferentParents {
        /// One member.
        first: String,
        /// Another member.
        second: String,
    },
}

/// Which bodies cannot pass each other on which axis (a symmetric relation per axis).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Rows {
    /// Per axis, per body, its row neighbours.
    neighbours: [Vec<Vec<BodyId>>; 3],
}

/// Extent of a body's volume on `axis` in its parent's frame for an own value `own`.
fn extent(scene: &Scene, b: BodyId, axis: usize, own: f64) -> [f64; 2] {
    let body = scene.body(b);
    let o = body.mount[axis] + own;
    [
        o + body.shape.min[axis] - body.clearance,
        o + body.shape.max[axis] + body.clearance,
    ]
}

/// The extent on `axis` of `b` and everything riding on it, clearances included, relative to `b`'s
/// frame origin (its mount plus its own value): `[lowest, highest]`. A rider wider than its arm (a
/// gripper on a narrow rail body) reaches past the arm's own box, and a row neighbour must keep
/// clear of it too (soak seed 2, cases 6213 and 6704: an arm braked into the gripper of the arm it
/// had pushed, 1.3 mm deep). A rider with an own axis along `axis` counts at both ends of its
/// range. Pure geometry: the same for every state.
pub fn row_extent(scene: &Scene, b: BodyId, axis: Axis) -> [f64; 2] {
    let a = axis.index();
    let mut out = [f64::INFINITY, f64::NEG_INFINITY];
    for x in scene.body_ids() {
        // The offset of x's origin from b's frame origin: the mounts (and own ranges) below b.
        let mut lo = 0.0;
        let mut hi = 0.0;
        let mut c = x;
        let mut rides = false;
        loop {
            if c == b {
                rides = true;
                break;
            }
            let body = scene.body(c);
            let r = own_range(scene, c, a);
            lo += body.mount[a] + r[0];
            hi += body.mount[a] + r[1];
            match body.parent {
                Some(p) => c = p,
                None => break,
            }
        }
        if !rides {
            continue;
        }
        let body = scene.body(x);
        out[0] = out[0].min(lo + body.shape.min[a] - body.clearance);
        out[1] = out[1].max(hi + body.shape.max[a] + body.clearance);
    }
    out
}

/// Own-axis range on `axis` (`[0, 0]` without a motor there).
fn own_range(scene: &Scene, b: BodyId, axis: usize) -> [f64; 2] {
    scene.body(b).axes[axis]
        .map(|l| l.range)
        .unwrap_or([0.0, 0.0])
}

/// The own values on `axis` that `b` may take with itself and every body riding on it (where they
/// stand in `state`) inside the deck box, boxes without clearance as the scene loader has them:
/// its own range, narrowed at either end where a body would stick out (a gripper wider than its
/// arm at the end of the rail; soak seed 2, case 2866). Per end, the body that sets the limit
/// when it is not the range. A body standing outside already keeps its value in the interval.
pub(crate) fn deck_reach(
    scene: &Scene,
    state: &State,
    b: BodyId,
    axis: usize,
) -> ([f64; 2], [Option<BodyId>; 2]) {
    let range = own_range(scene, b, axis);
    let own = state.axis_values.get(b.index()).map_or(0.0, |v| v[axis]);
    let (mut lo, mut hi) = (range[0], range[1]);
    let mut by = [None, None];
    for x in scene.body_ids().filter(|&x| scene.chain(x).any(|c| c == b)) {
        let body = scene.body(x);
        let o = scene.absolute_origin(x, state)[axis];
        // Moving b's own value by d moves x by d.
        let low = own + scene.deck.min[axis] - (o + body.shape.min[axis]);
        let high = own + scene.deck.max[axis] - (o + body.shape.max[axis]);
        if low > lo {
            (lo, by[0]) = (low, Some(x));
        }
        if high < hi {
            (hi, by[1]) = (high, Some(x));
        }
    }
    ([lo.min(own), hi.max(own)], by)
}

fn always_overlap(scene: &Scene, p: BodyId, q: BodyId, axis: usize) -> bool {
    (0..3).filter(|&b| b != axis).all(|b| {
        let (rp, rq) = (own_range(scene, p, b), own_range(scene, q, b));
        // p lowest vs q highest, and q lowest vs p highest: strict overlap both ways.
        extent(scene, p, b, rp[0])[1] > extent(scene, q, b, rq[1])[0]
            && extent(scene, q, b, rq[0])[1] > extent(scene, p, b, rp[1])[0]
    })
}

/// Whether `u` and `w` can overlap on both axes other than `axis` in some reachable states: their
/// reachable extents there (absolute origin range plus shape and clearance) overlap strictly.
fn can_meet_across(scene: &Scene, u: BodyId, w: BodyId, axis: usize) -> bool {
    let reach = |b: BodyId, k: usize| {
        let body = scene.body(b);
        let m = body.merged_range[k];
        [
            m[0] + body.shape.min[k] - body.clearance,
            m[1] + body.shape.max[k] + body.clearance,
        ]
    };
    (0..3).filter(|&k| k != axis).all(|k| {
        let (ru, rw) = (reach(u, k), reach(w, k));
        ru[0] < rw[1] && rw[0] < ru[1]
    })
}

impl Rows {
    /// No rows at all (every body may pass every other one).
    pub fn none(scene: &Scene) -> Rows {
        let n = scene.bodies.len();
        Rows {
            neighbours: std::array::from_fn(|_| vec![Vec::new(); n]),
        }
    }

    /// Rows derived from geometry (see the module doc).
    pub fn derive(scene: &Scene) -> Rows {
        let mut rows = Rows::none(scene);
        for axis in Axis::ALL {
            let a = axis.index();
            let owners: Vec<BodyId> = scene
                .body_ids()
                .filter(|b| scene.body(*b).axis(axis).is_some())
                .collect();
            for (i, &p) in owners.iter().enumerate() {
                for &q in &owners[i + 1..] {
                    if scene.body(p).parent == scene.body(q).parent
                        && always_overlap(scene, p, q, a)
                    {
                        rows.link(axis, p, q);
                    }
                }
            }
        }
        rows
    }

    /// These rows plus an explicit one: every pair of `members` keeps its order on `axis`.
    pub fn with_row(
        mut self,
        scene: &Scene,
        axis: Axis,
        members: &[BodyId],
    ) -> Result<Rows, RowError> {
        let n = scene.bodies.len();
        if self.neighbours[0].len() != n {
            for list in &mut self.neighbours {
                list.resize(n, Vec::new());
            }
        }
        for &m in members {
            let body = scene.bodies.get(m.index()).ok_or(RowError::UnknownBody {
                index: m.0,
                bodies: n,
            })?;
            if body.axis(axis).is_none() {
                return Err(RowError::NotOwner {
                    name: body.id.clone(),
                    axis,
                });
            }
        }
        for (i, &p) in members.iter().enumerate() {
            for &q in &members[i + 1..] {
                if scene.body(p).parent != scene.body(q).parent {
                    return Err(RowError::DifferentParents {
                        first: scene.body(p).id.clone(),
                        second: scene.body(q).id.clone(),
                    });
                }
                if p != q {
                    self.link(axis, p, q);
                }
            }
        }
        Ok(self)
    }

    /// These rows plus a rail on `axis`: the root bodies that own `axis` ride one rail (thesis §2.1
    /// "objects do collide when mounted on the same track") and keep their order against each
    /// other root on it whose boxes can meet — when some body riding on the one and some body
    /// riding on the other (the roots included) can overlap on both other axes in reachable states
    /// (their [`gantry_geometry::Body::merged_range`]s widened by shape and clearance overlap
    /// strictly). Roots that can never meet, at other depths or heights, pass each other freely.
    /// On EVO-style decks every arm can reach every other's depth and height, so the rail is all of
    /// them.
    pub fn with_rail(mut self, scene: &Scene, axis: Axis) -> Rows {
        let n = scene.bodies.len();
        if self.neighbours[0].len() != n {
            for list in &mut self.neighbours {
                list.resize(n, Vec::new());
            }
        }
        let roots: Vec<BodyId> = scene
            .body_ids()
            .filter(|b| scene.body(*b).parent.is_none() && scene.body(*b).axis(axis).is_some())
            .collect();
        // Every body by the root it rides on.
        let root_of = |b: BodyId| scene.chain(b).last().unwrap_or(b);
        let riders = |r: BodyId| scene.body_ids().filter(move |b| root_of(*b) == r);
        for (i, &p) in roots.iter().enumerate() {
            for &q in &roots[i + 1..] {
                let meet = riders(p)
                    .any(|u| riders(q).any(|w| can_meet_across(scene, u, w, axis.index())));
                if meet {
                    self.link(axis, p, q);
                }
            }
        }
        self
    }

    fn link(&mut self, axis: Axis, p: BodyId, q: BodyId) {
        let list = &mut self.neighbours[axis.index()];
        for (x, y) in [(p, q), (q, p)] {
            if let Some(l) = list.get_mut(x.index()) {
                if !l.contains(&y) {
                    l.push(y);
                }
            }
        }
    }

    /// Number of bodies the rows were built for.
    pub fn body_count(&self) -> usize {
        self.neighbours[0].len()
    }

    /// True when a neighbour index is outside a scene of `n` bodies.
    fn refers_beyond(&self, n: usize) -> bool {
        self.neighbours
            .iter()
            .flatten()
            .flatten()
            .any(|b| b.index() >= n)
    }

    /// The bodies that `body` cannot pass on `axis`.
    pub fn neighbours(&self, body: BodyId, axis: Axis) -> &[BodyId] {
        self.neighbours[axis.index()]
            .get(body.index())
            .map(Vec::as_slice)
            .unwrap_or(&[])
    }

    /// True when `p` and `q` keep their order on `axis`.
    pub fn ordered(&self, p: BodyId, q: BodyId, axis: Axis) -> bool {
        self.neighbours(p, axis).contains(&q)
    }

    /// Every body connected to `body` through rows on `axis`, `body` included.
    pub fn component(&self, body: BodyId, axis: Axis) -> Vec<BodyId> {
        self.components_of([body], axis)
    }

    /// Every body connected to any of `bodies` through rows on `axis`, those included, each once
    /// (in the order a breadth-first walk from them meets them).
    pub fn components_of(
        &self,
        bodies: impl IntoIterator<Item = BodyId>,
        axis: Axis,
    ) -> Vec<BodyId> {
        let mut out: Vec<BodyId> = Vec::new();
        let mut seen = vec![false; self.body_count()];
        let mut mark = |b: BodyId, out: &mut Vec<BodyId>| {
            if b.index() >= seen.len() {
                seen.resize(b.index() + 1, false);
            }
            if !std::mem::replace(&mut seen[b.index()], true) {
                out.push(b);
            }
        };
        for b in bodies {
            mark(b, &mut out);
        }
        let mut i = 0;
        while i < out.len() {
            for &q in self.neighbours(out[i], axis) {
                mark(q, &mut out);
            }
            i += 1;
        }
        out
    }
}

/// Why [`push_row`] gives no moves.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PushError {
    /// The target cannot be reached; the refusal says which body stops it and why.
    #[error("target unreachable: {0}")]
    Refused(Refusal),
    /// The input does not fit the deck.
    #[error(transparent)]
    Invalid(#[from] ResolveError),
}

impl PushError {
    /// The refusal, when the target is unreachable (rather than the input invalid).
    pub fn refusal(&self) -> Option<&Refusal> {
        match self {
            PushError::Refused(r) => Some(r),
            PushError::Invalid(_) => None,
        }
    }
}

impl From<Refusal> for PushError {
    fn from(r: Refusal) -> PushError {
        PushError::Refused(r)
    }
}

/// Checks that the deck's statuses, rows and `state` fit its scene.
pub(crate) fn check_deck(deck: &Deck<'_>, state: &State) -> Result<(), ResolveError> {
    let n = deck.scene.bodies.len();
    if state.axis_values.len() != n {
        return Err(ResolveError::StateSize {
            expected: n,
            got: state.axis_values.len(),
        });
    }
    if deck.status.len() != n {
        return Err(ResolveError::StatusSize {
            expected: n,
            got: deck.status.len(),
        });
    }
    let rows = deck.rows.body_count();
    if rows != n || deck.rows.refers_beyond(n) {
        return Err(ResolveError::RowsSize {
            expected: n,
            got: rows,
        });
    }
    for v in state.axis_values.iter().flatten() {
        if !v.is_finite() {
            return Err(ResolveError::NotFinite {
                what: "an own-axis value of the state",
                value: *v,
            });
        }
    }
    Ok(())
}

/// A move of one row member to an own-axis value, for [`push_row`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RowMove {
    /// The body that is sent.
    pub body: BodyId,
    /// Along which of its own axes.
    pub axis: Axis,
    /// Its own-axis target value.
    pub target: f64,
    /// The priority of the move (pushed neighbours must not be above it).
    pub priority: Priority,
    /// Extra distance kept between neighbours beyond their clearances, ≥ 0.
    pub margin: f64,
}

/// The moves that realise a [`RowMove`]: the body's own move first, then each pushed neighbour.
#[derive(Clone, Debug, PartialEq)]
pub struct Push {
    /// Own-axis moves; the first is the requested body's.
    pub moves: Vec<AxisMove>,
    /// Time until all have arrived (s), moving together.
    pub cost: f64,
}

fn kinematics(deck: &Deck<'_>, b: BodyId, axis: Axis) -> Option<Kinematics> {
    deck.scene.body(b).axis(axis).map(Kinematics::from)
}

/// Sends a row member to an own-axis target, pushing its neighbours along in order, or says why it
/// cannot (a real case: a channel targeted past its neighbours, an arm targeted past an idle arm on
/// the same rail). `state` holds every body's own-axis values now.
pub fn push_row(deck: &Deck<'_>, state: &State, request: &RowMove) -> Result<Push, PushError> {
    let scene = deck.scene;
    let b = request.body;
    check_deck(deck, state)?;
    if b.index() >= scene.bodies.len() {
        return Err(ResolveError::UnknownBody {
            index: b.0,
            bodies: scene.bodies.len(),
        }
        .into());
    }
    for (what, value) in [
        ("the target", request.target),
        ("the margin", request.margin),
    ] {
        if !value.is_finite() || (what == "the margin" && value < 0.0) {
            return Err(ResolveError::NotFinite { what, value }.into());
        }
    }
    let a = request.axis.index();
    let name = || deck.name(b);
    let from = state
        .axis_values
        .get(b.index())
        .map(|v| v[a])
        .unwrap_or(0.0);
    let range = own_range(scene, b, a);
    if request.target > range[1] || request.target < range[0] {
        let limit = if request.target > range[1] {
            range[1]
        } else {
            range[0]
        };
        return Err(Refusal::RangeEnd {
            body: b,
            name: name(),
            axis: request.axis,
            needed: request.target,
            limit,
        }
        .into());
    }
    let duration = kinematics(deck, b, request.axis)
        .map(|k| minimum_duration(request.target - from, k))
        .unwrap_or(0.0);
    let mut moves = vec![AxisMove {
        body: b,
        axis: request.axis,
        from,
        to: request.target,
        duration,
    }];
    push_ahead(
        deck,
        state,
        Pusher {
            body: b,
            axis: request.axis,
            to: request.target,
            requester: None,
            priority: request.priority,
            margin: request.margin,
        },
        &mut moves,
    )?;
    let cost = moves.iter().map(|m| m.duration).fold(0.0, f64::max);
    Ok(Push { moves, cost })
}

/// A body moving along a row axis, for [`push_ahead`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct Pusher {
    pub body: BodyId,
    pub axis: Axis,
    /// Its own-axis target.
    pub to: f64,
    /// The body whose move is being planned: it must never be pushed by others.
    pub requester: Option<BodyId>,
    pub priority: Priority,
    pub margin: f64,
}

/// Appends to `out` the moves of the row neighbours that `p` pushes (transitively), or refuses.
/// Bodies already in `out` are taking part with their own moves and are not pushed again; if one of
/// them is in the way, that is a [`Refusal::RowOrder`].
pub(crate) fn push_ahead(
    deck: &Deck<'_>,
    state: &State,
    p: Pusher,
    out: &mut Vec<AxisMove>,
) -> Result<(), Refusal> {
    let scene = deck.scene;
    let axis = p.axis;
    let a = axis.index();
    let own = |b: BodyId| {
        state
            .axis_values
            .get(b.index())
            .map(|v| v[a])
            .unwrap_or(0.0)
    };
    let from = own(p.body);
    let s = if p.to > from {
        1.0
    } else if p.to < from {
        -1.0
    } else {
        return Ok(());
    };
    let frame = |b: BodyId| scene.body(b).mount[a] + own(b);
    let mut ahead: Vec<BodyId> = deck
        .rows
        .component(p.body, axis)
        .into_iter()
        .filter(|&q| q != p.body && s * (frame(q) - frame(p.body)) > 0.0)
        .collect();
    ahead.sort_by(|x, y| (s * frame(*x)).total_cmp(&(s * frame(*y))));
    let mut moved: Vec<(BodyId, f64)> = vec![(p.body, p.to)];
    for q in ahead {
        let bq = scene.body(q);
        let mut need: Option<f64> = None;
        for &(m, m_to) in &moved {
            if !deck.rows.ordered(m, q, axis) {
                continue;
            }
            let bm = scene.body(m);
            // The two bodies' extents with everything riding on them (`row_extent`).
            let (em, eq) = (row_extent(scene, m, axis), row_extent(scene, q, axis));
            let bound = if s > 0.0 {
                m_to + bm.mount[a] + em[1] + p.margin - bq.mount[a] - eq[0]
            } else {
                m_to + bm.mount[a] + em[0] - p.margin - bq.mount[a] - eq[1]
            };
            need = Some(match need {
                Some(n) if s > 0.0 => n.max(bound),
                Some(n) => n.min(bound),
                None => bound,
            });
        }
        let Some(need) = need else { continue };
        let q_from = own(q);
        if s * (need - q_from) <= 0.0 {
            continue;
        }
        if let Some(r) = p.requester {
            if scene.chain(r).any(|c| c == q) {
                return Err(Refusal::PushesRequester {
                    body: p.body,
                    name: deck.name(p.body),
                    requester_name: deck.name(r),
                    axis,
                });
            }
        }
        if out.iter().any(|m| m.body == q) {
            return Err(Refusal::RowOrder {
                body: p.body,
                name: deck.name(p.body),
                neighbour: q,
                neighbour_name: deck.name(q),
                axis,
            });
        }
        let status = deck.status(q);
        if status.priority > p.priority {
            return Err(Refusal::Priority {
                body: q,
                name: deck.name(q),
                priority: status.priority,
                requester: p.priority,
            });
        }
        if status.activity == Activity::Moving {
            return Err(Refusal::Moving {
                body: q,
                name: deck.name(q),
                axis,
            });
        }
        let range = own_range(scene, q, a);
        if need > range[1] || need < range[0] {
            return Err(Refusal::RangeEnd {
                body: q,
                name: deck.name(q),
                axis,
                needed: need,
                limit: if need > range[1] { range[1] } else { range[0] },
            });
        }
        let (reach, by) = deck_reach(scene, state, q, a);
        let side = usize::from(need > reach[1]);
        if let (true, Some(rider)) = (need > reach[1] || need < reach[0], by[side]) {
            return Err(Refusal::DeckEdge {
                body: q,
                name: deck.name(q),
                axis,
                needed: need,
                limit: reach[side],
                rider: deck.name(rider),
            });
        }
        let duration = kinematics(deck, q, axis)
            .map(|k| minimum_duration(need - q_from, k))
            .unwrap_or(0.0);
        out.push(AxisMove {
            body: q,
            axis,
            from: q_from,
            to: need,
            duration,
        });
        moved.push((q, need));
    }
    Ok(())
}
