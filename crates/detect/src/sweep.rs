//! The sweep-and-prune detector (thesis §2.3.1 Sweep Prune, §2.3.2 Parallel Pruning).
//!
//! * Static objects sit in three lists sorted by their lower bound, one per axis (§2.3.1 List
//!   Creation). A query takes the box swept by the moving body over the window and finds the
//!   candidates on each axis with two binary searches; the axis with the fewest candidates is scanned.
//!   Cost: `O(log n + k)`.
//! * Other bodies are compared through their committed motions (§2.3.2): a swept-box test first, then
//!   the exact per-axis interval solve of [`crate::solve`], narrowed axis by axis. Pairs of sides that
//!   are linear on every axis (straight moves, parked bodies, static objects) are decided by a slab
//!   test in closed form before the obstacle's side is even built.
//! * Sub-devices (§2.4.3): a proposal moves the addressed body and possibly its ancestors; every body
//!   whose absolute motion changes (the addressed body, the moved ancestors and everything riding on
//!   them) is checked on its own, never against its own ancestors or descendants.
//! * Openings (module `openings`): a channel body, or a head with a tip grid, meets an object with
//!   an opening grid by the rule of `docs/scene-format.md` (inside an opening — every tip inside
//!   one —, resting on x/y, above its bottom); every other pair sees the solid box.
//! * Carried objects ([`SweepPrune::attach_object`], module `carry`): a passive object taken by a
//!   gripper leaves the static lists and is seen, like a committed body, through its time function
//!   derived from its carriers' committed motions.

mod carry;
mod openings;
mod straight;

use gantry_geometry::motion::{AxisMotion, BodyMotion, DimensionMotion, Segment};
use gantry_geometry::{Aabb, BodyId, ObjectId, OpeningGrid, Scene, State};
use serde::{Deserialize, Serialize};
use std::cell::OnceCell;
use std::sync::Arc;

use self::carry::Carried;
use self::straight::{axis_over, known_separation, resting, slab, Slab, Straight};
use crate::solve::{
    band, band_linear, slab_linear, AxisSum, Interval, Intervals, Linear, RangeMemo, Relative,
};
use crate::{CollisionDetector, CollisionMoment, DetectError, Obstacle, Snapshot, Window};

/// A proposed own-axis motion of one body (relative to its mount, like [`State::axis_values`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct OwnMotion {
    /// The body.
    pub body: BodyId,
    /// Its own axis values over time.
    pub motion: BodyMotion,
}

impl OwnMotion {
    /// A proposed motion of `body`.
    pub fn new(body: BodyId, motion: BodyMotion) -> OwnMotion {
        OwnMotion { body, motion }
    }
}

/// What the detector keeps of a body from the scene.
#[derive(Clone, Debug)]
struct BodyInfo {
    parent: Option<BodyId>,
    mount: [f64; 3],
    /// Shape grown by clearance, relative to the body's origin.
    extent: Aabb,
    /// Whether other bodies ride on it (a proposal moving it moves them too).
    riders: bool,
    /// The first body of its chain (itself if it has no parent): bodies of different chains are
    /// never ancestor and descendant, so most pairs are told unrelated by one comparison.
    root: usize,
    /// A pipetting channel: it may enter objects' openings (module `openings`).
    channel: bool,
    /// A head's tips: it enters objects' openings with all of them at once (module `openings`).
    tip_grid: Option<gantry_geometry::TipGrid>,
    /// Its clearance (its tips are grown by it).
    clearance: f64,
}

/// A committed absolute motion with its all-time swept box (cached for the prefilter).
#[derive(Clone, Debug)]
struct Tracked {
    motion: BodyMotion,
    swept: Aabb,
    /// When it stops moving (`−∞` if it never moves).
    end: f64,
    /// Per axis, the motion as one linear piece where it is one (closed-form fast path).
    lin: [Option<Linear>; 3],
    /// All three axes linear and a fixed box: pairs are decided by [`straight::slab`] without a
    /// [`Side`].
    lin3: Option<[Linear; 3]>,
}

/// An object in one axis list, with its whole box (the scan tests the other axes without looking the
/// box up elsewhere).
#[derive(Clone, Copy, Debug)]
struct Entry {
    aabb: Aabb,
    id: u32,
}

/// Strict overlap of two boxes ([`Aabb::overlaps`], inlined here: it is the innermost test of every
/// scan).
#[inline]
fn overlap(a: &Aabb, b: &Aabb) -> bool {
    a.min[0] < b.max[0]
        && b.min[0] < a.max[0]
        && a.min[1] < b.max[1]
        && b.min[1] < a.max[1]
        && a.min[2] < b.max[2]
        && b.min[2] < a.max[2]
}

/// Static objects in per-axis lists sorted by lower bound (§2.3.1).
#[derive(Clone, Debug, Default)]
struct StaticIndex {
    boxes: Vec<Option<Aabb>>,
    /// Per object, its opening grid (relative to its box, so it follows [`SweepPrune::update_object`]).
    grids: Vec<Option<OpeningGrid>>,
    sorted: [Vec<Entry>; 3],
    max_len: [f64; 3],
}

impl StaticIndex {
    fn insert_entries(&mut self, id: u32, b: &Aabb) {
        for a in 0..3 {
            let list = &mut self.sorted[a];
            let at = list.partition_point(|e| e.aabb.min[a] < b.min[a]);
            list.insert(at, Entry { aabb: *b, id });
            self.max_len[a] = self.max_len[a].max(b.max[a] - b.min[a]);
        }
    }

    fn remove_entries(&mut self, id: u32, b: &Aabb) {
        for a in 0..3 {
            let list = &mut self.sorted[a];
            let from = list.partition_point(|e| e.aabb.min[a] < b.min[a]);
            if let Some(k) = list[from..].iter().position(|e| e.id == id) {
                list.remove(from + k);
            }
            self.max_len[a] = list
                .iter()
                .map(|e| e.aabb.max[a] - e.aabb.min[a])
                .fold(0.0, f64::max);
        }
    }

    /// Calls `f` for every object whose box overlaps `swept` (strictly), found by binary search.
    fn for_candidates(&self, swept: &Aabb, mut f: impl FnMut(ObjectId, &Aabb)) {
        if self.sorted[0].is_empty() {
            return;
        }
        let mut best = (usize::MAX, 0, 0, 0);
        for a in 0..3 {
            let list = &self.sorted[a];
            // Every candidate has max > swept.min, hence min > swept.min − max_len (with slack for
            // rounding), and min < swept.max.
            let reach = self.max_len[a] * (1.0 + 1e-12) + 1e-12 * (1.0 + swept.min[a].abs());
            let lo = list.partition_point(|e| e.aabb.min[a] <= swept.min[a] - reach);
            let hi = list.partition_point(|e| e.aabb.min[a] < swept.max[a]);
            let n = hi.saturating_sub(lo);
            if n < best.0 {
                best = (n, a, lo, hi);
            }
            if n == 0 {
                return;
            }
        }
        let (_, a, lo, hi) = best;
        let Some(list) = self.sorted[a].get(lo..hi) else {
            return;
        };
        for e in list {
            if overlap(&e.aabb, swept) {
                f(ObjectId(e.id), &e.aabb);
            }
        }
    }
}

/// One side of a pair: per axis its position as a sum of motions, its box relative to the origin
/// and its box changes; a static object has no terms and its absolute box as extent.
#[derive(Clone, Copy)]
struct Side<'a> {
    axes: [AxisSum<'a>; 3],
    dimension: Option<&'a DimensionMotion>,
    extent: Aabb,
    moving: bool,
    /// When it stops moving (`−∞` if never; computed once per side).
    end: f64,
    /// Per axis, `axes[i]` as one linear piece where it is one (closed-form fast path).
    lin: [Option<Linear>; 3],
}

impl<'a> Side<'a> {
    fn fixed(aabb: Aabb) -> Side<'a> {
        Side {
            axes: [AxisSum::default(); 3],
            dimension: None,
            extent: aabb,
            moving: false,
            end: f64::NEG_INFINITY,
            lin: [Some(Linear::constant(0.0)); 3],
        }
    }

    fn committed(t: &'a Tracked, extent: Aabb) -> Side<'a> {
        Side {
            axes: std::array::from_fn(|i| AxisSum {
                base: Some(&t.motion.axes[i]),
                ..AxisSum::default()
            }),
            dimension: t.motion.dimension.as_ref(),
            extent,
            moving: true,
            end: t.end,
            lin: t.lin,
        }
    }

    /// All three axes as linear pieces, when they are and the box is fixed.
    fn lin3(&self) -> Option<[Linear; 3]> {
        match (&self.lin, self.dimension) {
            ([Some(x), Some(y), Some(z)], None) => Some([*x, *y, *z]),
            _ => None,
        }
    }

    /// Box swept over `[a, b]` (conservative: per-term ranges added up).
    fn swept(&self, a: f64, b: f64) -> Aabb {
        let mut v = self.extent;
        if let ([Some(x), Some(y), Some(z)], None) = (&self.lin, self.dimension) {
            for (i, l) in [x, y, z].into_iter().enumerate() {
                let [lo, hi] = l.range_on(a, b);
                v.min[i] += lo;
                v.max[i] += hi;
            }
            return v;
        }
        for i in 0..3 {
            let [lo, hi] = match &self.lin[i] {
                Some(l) => l.range_on(a, b),
                None => self.axes[i].range_on(a, b),
            };
            v.min[i] += lo;
            v.max[i] += hi;
            if let Some(d) = self.dimension {
                v.min[i] += d.min[i].range_on(a, b)[0];
                v.max[i] += d.max[i].range_on(a, b)[1];
            }
        }
        v
    }

    /// [`Side::swept`] with the ranges of its terms shared through `memo` (one query window).
    fn swept_memo(&self, a: f64, b: f64, memo: &mut RangeMemo) -> Aabb {
        if self.dimension.is_some() || self.lin.iter().all(Option::is_some) {
            return self.swept(a, b);
        }
        let mut v = self.extent;
        for i in 0..3 {
            let [lo, hi] = match &self.lin[i] {
                Some(l) => l.range_on(a, b),
                None => self.axes[i].range_on_memo(a, b, memo),
            };
            v.min[i] += lo;
            v.max[i] += hi;
        }
        v
    }

    fn snapshot(&self, t: f64) -> Snapshot {
        if !self.moving {
            return Snapshot {
                origin: self.extent.min,
                velocity: [0.0; 3],
                acceleration: [0.0; 3],
                volume: self.extent,
            };
        }
        if let Some(lin) = self.lin3() {
            // All linear, fixed box: closed form, the common case.
            return straight::snapshot(&lin, &self.extent, t);
        }
        let (mut origin, mut velocity, mut acceleration) = ([0.0; 3], [0.0; 3], [0.0; 3]);
        let mut volume = self.extent;
        for i in 0..3 {
            let [x, v, acc] = match &self.lin[i] {
                Some(l) => l.state(t),
                None => self.axes[i].state(t),
            };
            origin[i] = x;
            velocity[i] = v;
            acceleration[i] = acc;
            volume.min[i] += x;
            volume.max[i] += x;
            if let Some(d) = self.dimension {
                volume.min[i] += d.min[i].position(t);
                volume.max[i] += d.max[i].position(t);
            }
        }
        Snapshot {
            origin,
            velocity,
            acceleration,
            volume,
        }
    }

    /// When this side stops moving (position and box).
    fn end_time(&self) -> f64 {
        if let Some(lin) = self.lin3() {
            return lin_end(&lin);
        }
        let dims = self
            .dimension
            .map_or(f64::NEG_INFINITY, DimensionMotion::change_end);
        (0..3)
            .map(|i| match &self.lin[i] {
                Some(l) => l.end_time(),
                None => self.axes[i].end_time(),
            })
            .fold(dims, f64::max)
    }
}

/// When a straight side stops moving (`−∞` if it never moves).
#[inline]
fn lin_end(lin: &[Linear; 3]) -> f64 {
    let (ex, ey, ez) = (lin[0].end_time(), lin[1].end_time(), lin[2].end_time());
    let exy = if ex > ey { ex } else { ey };
    if exy > ez {
        exy
    } else {
        ez
    }
}

/// Reusable interval buffers for one query (inline, so a query normally allocates nothing here).
#[derive(Default)]
struct Scratch {
    cur: Intervals,
    next: Intervals,
    tmp: Intervals,
}

/// How a moved body's absolute motion is assembled: the committed absolute motion of its nearest
/// unmoved ancestor (`base`), plus its own motion (`own_term`, where not constant), plus the own
/// motions of its moved ancestors (`terms` ranges into the query's arena, per axis), plus mounts and
/// constant own values (`offset`).
#[derive(Clone, Copy)]
pub(crate) struct Moved<'a> {
    base: Option<usize>,
    own_term: [Option<&'a AxisMotion>; 3],
    terms: [(usize, usize); 3],
    offset: [f64; 3],
    own: &'a BodyMotion,
}

/// Bodies up to which a query's plan stays on the stack.
const PLAN_INLINE: usize = 8;

/// The per-body plan of a query ([`SweepPrune::plan`]), inline for small scenes so that a query
/// allocates nothing (it lives on the stack of one query; `heap` is used beyond [`PLAN_INLINE`]
/// bodies).
struct PlanBuf<'a> {
    inline: [Option<Moved<'a>>; PLAN_INLINE],
    heap: Vec<Option<Moved<'a>>>,
    len: usize,
}

impl<'a> PlanBuf<'a> {
    /// `n` bodies, all unchanged.
    #[inline(always)]
    fn with_bodies(n: usize) -> PlanBuf<'a> {
        PlanBuf {
            inline: [None; PLAN_INLINE],
            heap: if n <= PLAN_INLINE {
                Vec::new()
            } else {
                vec![None; n]
            },
            len: n,
        }
    }

    #[inline]
    fn as_mut_slice(&mut self) -> &mut [Option<Moved<'a>>] {
        if self.len <= PLAN_INLINE {
            &mut self.inline[..self.len]
        } else {
            &mut self.heap
        }
    }

    #[inline]
    fn as_slice(&self) -> &[Option<Moved<'a>>] {
        if self.len <= PLAN_INLINE {
            &self.inline[..self.len]
        } else {
            &self.heap
        }
    }
}

/// The sweep-and-prune [`CollisionDetector`]: static objects in sorted axis lists, committed motions
/// of bodies compared exactly through their time functions.
///
/// Build it from a scene and a state with [`SweepPrune::new`]; [`SweepPrune::commit`] records a body's
/// planned motion so later queries of other bodies take it into account; passive objects can be
/// changed one at a time with [`SweepPrune::update_object`] without rebuilding.
#[derive(Clone, Debug)]
pub struct SweepPrune {
    bodies: Vec<BodyInfo>,
    /// Committed own motions, each shared with the copies of this detector that plans make (a
    /// copy is a list of pointers; a commit replaces the motions it changes, not the others').
    own: Vec<Arc<BodyMotion>>,
    /// Committed absolute motions with their tracks, shared the same way.
    absolute: Vec<Arc<Tracked>>,
    objects: StaticIndex,
    /// Objects that are or were carried (not in `objects`' lists), in the order they were taken.
    carried: Vec<Carried>,
}

fn check_state(state: &State) -> Result<(), DetectError> {
    match state
        .axis_values
        .iter()
        .position(|v| !v.iter().all(|x| x.is_finite()))
    {
        Some(i) => Err(DetectError::NotFinite {
            body: BodyId(i as u32),
        }),
        None => Ok(()),
    }
}

/// True when every time and coefficient of `m` is finite. A sum of finite numbers is finite unless
/// it overflows, and a NaN or infinity anywhere makes the sum NaN or infinite: so one plain sum over
/// all values decides in the normal case without a branch per value (a query validates its proposal
/// every time); only a sum that is not finite is checked again value by value (`x · 0` is `±0`
/// exactly for finite `x`, NaN otherwise), which tells an overflow from a bad value.
#[inline(never)]
fn finite_motion(m: &BodyMotion) -> bool {
    value_sum(m, 1.0).is_finite() || value_sum(m, 0.0) == 0.0
}

/// The sum of every time and coefficient of `m`, each times `scale` (for [`finite_motion`]).
#[inline(always)]
fn value_sum(m: &BodyMotion, scale: f64) -> f64 {
    #[inline(always)]
    fn axis(a: &AxisMotion, scale: f64) -> f64 {
        let values = |s: &Segment| {
            (s.t0 * scale + s.t1 * scale)
                + (s.c[0] * scale + s.c[1] * scale)
                + (s.c[2] * scale + s.c[3] * scale)
        };
        match a.segments() {
            // One segment (a straight move, a rest): no loop.
            [s] => values(s),
            segments => segments.iter().map(values).fold(0.0, |acc, v| acc + v),
        }
    }
    let mut acc = axis(&m.axes[0], scale) + axis(&m.axes[1], scale) + axis(&m.axes[2], scale);
    if let Some(d) = &m.dimension {
        for a in d.min.iter().chain(d.max.iter()) {
            acc += axis(a, scale);
        }
    }
    acc
}

/// [`AxisMotion::is_constant`] with plain comparisons (every query asks it of every proposed axis).
#[inline]
fn still(m: &AxisMotion) -> bool {
    let rests = |s: &Segment| s.t1 == s.t0 || (s.c[1] == 0.0 && s.c[2] == 0.0 && s.c[3] == 0.0);
    match m.segments() {
        [s] => rests(s),
        segments => segments.iter().all(rests),
    }
}

fn check_motion(body: BodyId, m: &BodyMotion) -> Result<(), DetectError> {
    if finite_motion(m) {
        Ok(())
    } else {
        Err(DetectError::NotFinite { body })
    }
}

fn check_box(b: &Aabb, what: impl FnOnce() -> String) -> Result<(), DetectError> {
    if b.is_valid() {
        Ok(())
    } else {
        Err(DetectError::InvalidBox { what: what() })
    }
}

fn tracked(motion: BodyMotion, extent: &Aabb) -> Tracked {
    tracked_since(motion, extent, None)
}

/// [`tracked`] for a motion that equals `old`'s before `since`: its swept box is `old`'s joined
/// with the box swept from `since` on, so a commit costs the pieces after the change instead of
/// the whole history. The same box when `old` held still from `since` on (an appended motion
/// starts where it stood), a larger one otherwise (a cut: the old motion after it still counts) —
/// never a smaller one, so the prefilter never drops a pair the full box would keep. Boxes that
/// change size are swept in full (a change of size may begin before `since`).
fn tracked_since(motion: BodyMotion, extent: &Aabb, old: Option<(&Tracked, f64)>) -> Tracked {
    let mut t = Tracked {
        motion,
        swept: *extent,
        end: f64::NEG_INFINITY,
        lin: [None; 3],
        lin3: None,
    };
    let mut side = Side::committed(&t, *extent);
    side.lin = std::array::from_fn(|i| Linear::of(&side.axes[i]));
    let swept = match old {
        Some((old, since)) if old.motion.dimension.is_none() && side.dimension.is_none() => {
            old.swept.union(&side.swept(since, f64::INFINITY))
        }
        _ => side.swept(f64::NEG_INFINITY, f64::INFINITY),
    };
    debug_assert!(swept.contains(&side.swept(f64::NEG_INFINITY, f64::INFINITY)));
    let end = side.end_time();
    let (lin, lin3) = (side.lin, side.lin3());
    t.swept = swept;
    t.end = end;
    t.lin = lin;
    t.lin3 = lin3;
    t
}

impl SweepPrune {
    /// A detector for `scene` with every body resting at its own-axis values in `state`.
    pub fn new(scene: &Scene, state: &State) -> Result<SweepPrune, DetectError> {
        if state.axis_values.len() != scene.bodies.len() {
            return Err(DetectError::StateSize {
                bodies: scene.bodies.len(),
                got: state.axis_values.len(),
            });
        }
        let mut bodies: Vec<BodyInfo> = Vec::with_capacity(scene.bodies.len());
        for (i, b) in scene.bodies.iter().enumerate() {
            if let Some(p) = b.parent {
                if p.index() >= i {
                    return Err(DetectError::BodyOrder {
                        body: BodyId(i as u32),
                        parent: p,
                    });
                }
            }
            let extent = b.shape.inflated(b.clearance);
            check_box(&extent, || b.id.clone())?;
            if !b.mount.iter().all(|m| m.is_finite()) {
                return Err(DetectError::InvalidBox { what: b.id.clone() });
            }
            bodies.push(BodyInfo {
                parent: b.parent,
                mount: b.mount,
                extent,
                riders: false,
                root: b.parent.map_or(i, |p| bodies[p.index()].root),
                channel: b.channel,
                tip_grid: b.tip_grid,
                clearance: b.clearance,
            });
            if let Some(p) = b.parent {
                bodies[p.index()].riders = true;
            }
        }
        let mut objects = StaticIndex::default();
        for o in &scene.objects {
            check_box(&o.aabb, || o.id.clone())?;
            objects.boxes.push(Some(o.aabb));
            objects.grids.push(o.openings);
        }
        for a in 0..3 {
            let mut list: Vec<Entry> = objects
                .boxes
                .iter()
                .enumerate()
                .filter_map(|(i, b)| b.map(|aabb| Entry { aabb, id: i as u32 }))
                .collect();
            list.sort_by(|x, y| x.aabb.min[a].total_cmp(&y.aabb.min[a]));
            objects.max_len[a] = list
                .iter()
                .map(|e| e.aabb.max[a] - e.aabb.min[a])
                .fold(0.0, f64::max);
            objects.sorted[a] = list;
        }
        check_state(state)?;
        let own = state
            .axis_values
            .iter()
            .map(|v| Arc::new(BodyMotion::stationary(*v)))
            .collect();
        let mut d = SweepPrune {
            bodies,
            own,
            absolute: Vec::new(),
            objects,
            carried: Vec::new(),
        };
        d.recompute_from(0)?;
        Ok(d)
    }

    /// Recomputes committed absolute motions of bodies `from..` (parents-first, so one pass) and the
    /// tracks of the objects they carry, in place (a commit, the common case, pays nothing for the
    /// rare refusal). When a carried object's track cannot be built the error says which, and the
    /// caller puts its old own motions back with [`SweepPrune::restore_from`].
    fn recompute_from(&mut self, from: usize) -> Result<(), DetectError> {
        self.absolute.truncate(from);
        for i in from..self.bodies.len() {
            let info = &self.bodies[i];
            let parent = info.parent.map(|p| &self.absolute[p.index()].motion);
            let m = BodyMotion::compose(parent, info.mount, &self.own[i]);
            let t = tracked(m, &info.extent);
            self.absolute.push(Arc::new(t));
        }
        self.recompute_carried(from)
    }

    /// Recomputes the committed absolute motions of the bodies in `changed` (index and when its
    /// own motion first changed, [`BodyMotion::first_difference`]) and of every body riding on one
    /// of them (their absolute motion is the only one that depends on a changed own motion; the
    /// others keep theirs), and the tracks of the objects they carry. A rider's motion before the
    /// change is kept and only the rest composed ([`BodyMotion::compose_from`]), so a commit costs
    /// the new motion, not the whole history; the result is what [`SweepPrune::recompute_from`]
    /// gives, segment for segment.
    fn recompute_changed(&mut self, changed: &[(usize, [f64; 3])]) -> Result<(), DetectError> {
        let n = self.bodies.len();
        if self.absolute.len() != n {
            return self.recompute_from(0);
        }
        // Per body and axis, from when its absolute motion changes (+∞: not at all).
        let mut since = vec![[f64::INFINITY; 3]; n];
        for &(i, t) in changed {
            if let Some(s) = since.get_mut(i) {
                *s = std::array::from_fn(|a| s[a].min(t[a]));
            }
        }
        // Parents come first, so one pass carries a change down to every rider.
        for i in 0..n {
            if let Some(p) = self.bodies[i].parent {
                let from_parent = since[p.index()];
                since[i] = std::array::from_fn(|a| since[i][a].min(from_parent[a]));
            }
        }
        for i in 0..n {
            let t = since[i];
            if t == [f64::INFINITY; 3] {
                continue;
            }
            let info = &self.bodies[i];
            let parent = info.parent.map(|p| &self.absolute[p.index()].motion);
            let incremental = parent.and_then(|p| {
                BodyMotion::compose_from(&self.absolute[i].motion, p, info.mount, &self.own[i], t)
            });
            // Debug builds (every test) check the shortcut against the full composition.
            debug_assert!(incremental
                .as_ref()
                .is_none_or(|m| *m == BodyMotion::compose(parent, info.mount, &self.own[i])));
            let since = t.into_iter().fold(f64::INFINITY, f64::min);
            // Before `since` its absolute motion is the one tracked now, however it is composed.
            let old = Some((&*self.absolute[i], since));
            let m = match incremental {
                Some(m) => m,
                None => BodyMotion::compose(parent, info.mount, &self.own[i]),
            };
            self.absolute[i] = Arc::new(tracked_since(m, &info.extent, old));
        }
        let dirty: Vec<bool> = since.iter().map(|t| *t != [f64::INFINITY; 3]).collect();
        self.recompute_carried_of(&dirty)
    }

    /// After a refused [`SweepPrune::recompute_from`] and with the old own motions put back:
    /// derives the absolute motions and tracks from them again, so that the detector is exactly as
    /// it was before the refused update.
    fn restore_from(&mut self, from: usize) {
        // These are the motions every track was built from before, so every track builds again;
        // and even a track it stopped at would keep the one built from these same motions.
        let _ = self.recompute_from(from);
    }

    fn check_body(&self, body: BodyId) -> Result<(), DetectError> {
        if body.index() < self.bodies.len() {
            Ok(())
        } else {
            Err(DetectError::UnknownBody {
                body,
                bodies: self.bodies.len(),
            })
        }
    }

    fn check_object(&self, object: ObjectId) -> Result<(), DetectError> {
        if object.index() < self.objects.boxes.len() {
            Ok(())
        } else {
            Err(DetectError::UnknownObject {
                object,
                objects: self.objects.boxes.len(),
            })
        }
    }

    /// Records `own` as the committed own-axis motion of `body`; it and every body riding on it are
    /// then seen by later queries through their new absolute motions. Refused with
    /// [`DetectError::CarriedTrack`], changing nothing, when an object one of them carries would get
    /// no valid track from the new motion.
    pub fn commit(&mut self, body: BodyId, own: BodyMotion) -> Result<(), DetectError> {
        self.check_body(body)?;
        check_motion(body, &own)?;
        let old = std::mem::replace(&mut self.own[body.index()], Arc::new(own));
        let since = old.first_difference(&self.own[body.index()]);
        if let Err(e) = self.recompute_changed(&[(body.index(), since)]) {
            // Refused (a carried object's track): the detector stays as it was.
            self.own[body.index()] = old;
            self.restore_from(body.index());
            return Err(e);
        }
        Ok(())
    }

    /// Commits several own motions at once (e.g. a whole chain's move); all or nothing, like
    /// [`SweepPrune::commit`].
    pub fn commit_all(&mut self, motions: &[OwnMotion]) -> Result<(), DetectError> {
        for m in motions {
            self.check_body(m.body)?;
            check_motion(m.body, &m.motion)?;
        }
        let mut first = self.bodies.len();
        let mut old = Vec::with_capacity(motions.len());
        let mut changed = Vec::with_capacity(motions.len());
        for m in motions {
            let i = m.body.index();
            let before = std::mem::replace(&mut self.own[i], Arc::new(m.motion.clone()));
            let since = before.first_difference(&m.motion);
            old.push((i, before));
            first = first.min(i);
            changed.push((i, since));
        }
        if let Err(e) = self.recompute_changed(&changed) {
            // Refused (a carried object's track): the detector stays as it was; in reverse, so a
            // body named twice gets its first motion back.
            for (i, m) in old.into_iter().rev() {
                self.own[i] = m;
            }
            self.restore_from(first);
            return Err(e);
        }
        Ok(())
    }

    /// Parks every body at its own-axis values in `state`, dropping committed motions (all or
    /// nothing, like [`SweepPrune::commit`]).
    pub fn set_state(&mut self, state: &State) -> Result<(), DetectError> {
        if state.axis_values.len() != self.bodies.len() {
            return Err(DetectError::StateSize {
                bodies: self.bodies.len(),
                got: state.axis_values.len(),
            });
        }
        check_state(state)?;
        let parked = state
            .axis_values
            .iter()
            .map(|v| Arc::new(BodyMotion::stationary(*v)))
            .collect();
        let old = std::mem::replace(&mut self.own, parked);
        if let Err(e) = self.recompute_from(0) {
            // Refused (a carried object's track): the detector stays as it was.
            self.own = old;
            self.restore_from(0);
            return Err(e);
        }
        Ok(())
    }

    /// The committed absolute motion of `body`'s origin.
    pub fn absolute_motion(&self, body: BodyId) -> Option<&BodyMotion> {
        self.absolute.get(body.index()).map(|t| &t.motion)
    }

    /// The committed own-axis motion of `body`.
    pub fn own_motion(&self, body: BodyId) -> Option<&BodyMotion> {
        self.own.get(body.index()).map(|m| &**m)
    }

    /// Moves or resizes passive object `object` (§2.1: outside actors may change passive objects),
    /// re-sorting only its entries. A carried object loses its carries and rests at `aabb`.
    pub fn update_object(&mut self, object: ObjectId, aabb: Aabb) -> Result<(), DetectError> {
        self.check_object(object)?;
        check_box(&aabb, || format!("object {}", object.0))?;
        self.carried.retain(|c| c.object != object);
        if let Some(old) = self.objects.boxes[object.index()] {
            self.objects.remove_entries(object.0, &old);
        }
        self.objects.insert_entries(object.0, &aabb);
        self.objects.boxes[object.index()] = Some(aabb);
        Ok(())
    }

    /// Takes passive object `object` out of detection (e.g. picked up by a gripper); its id stays
    /// reserved and [`SweepPrune::update_object`] puts it back. A carried object loses its carries
    /// (for a gripper taking an object, [`SweepPrune::attach_object`] keeps it in detection).
    pub fn remove_object(&mut self, object: ObjectId) -> Result<(), DetectError> {
        self.check_object(object)?;
        self.carried.retain(|c| c.object != object);
        if let Some(old) = self.objects.boxes[object.index()].take() {
            self.objects.remove_entries(object.0, &old);
        }
        Ok(())
    }

    /// Adds a passive object and returns its id (the next index after the scene's objects).
    pub fn add_object(&mut self, aabb: Aabb) -> Result<ObjectId, DetectError> {
        check_box(&aabb, || "new object".to_string())?;
        let id = self.objects.boxes.len() as u32;
        self.objects.boxes.push(Some(aabb));
        self.objects.grids.push(None);
        self.objects.insert_entries(id, &aabb);
        Ok(ObjectId(id))
    }

    /// The current box of passive object `object` (`None` if removed or unknown). For an object
    /// that is or was carried: where the committed motions leave it in the end (after every committed
    /// motion has ended); [`SweepPrune::object_box_at`] tells where it is at a given time.
    pub fn object_box(&self, object: ObjectId) -> Option<Aabb> {
        match self.carried_index(object) {
            Some(k) => Some(self.carried[k].box_at(f64::INFINITY)),
            None => self.objects.boxes.get(object.index()).copied().flatten(),
        }
    }

    #[inline]
    fn related(&self, a: usize, b: usize) -> bool {
        if self.bodies[a].root != self.bodies[b].root {
            return false;
        }
        let up = |mut x: usize, target: usize| loop {
            if x == target {
                return true;
            }
            match self.bodies[x].parent {
                Some(p) if p.index() < x => x = p.index(),
                _ => return false,
            }
        };
        up(a, b) || up(b, a)
    }

    /// Which bodies the proposal moves and how their absolute motions are assembled (`None` =
    /// unchanged); the own-motion terms go into `arena`. Returns the range of body indices the
    /// moved bodies lie in.
    fn plan<'a>(
        &'a self,
        body: BodyId,
        motion: &'a [OwnMotion],
        arena: &mut Vec<&'a AxisMotion>,
        out: &mut PlanBuf<'a>,
    ) -> Result<std::ops::Range<usize>, DetectError> {
        self.check_body(body)?;
        for (k, m) in motion.iter().enumerate() {
            self.check_body(m.body)?;
            check_motion(m.body, &m.motion)?;
            if m.body != body
                && (!self.related(body.index(), m.body.index())
                    || self.is_descendant(m.body.index(), body.index()))
            {
                return Err(DetectError::NotInChain {
                    body,
                    moving: m.body,
                });
            }
            if motion[..k].iter().any(|o| o.body == m.body) {
                return Err(DetectError::DuplicateMotion { body: m.body });
            }
        }
        let slots = out.as_mut_slice();
        if motion.iter().all(|m| !self.bodies[m.body.index()].riders) {
            // Nothing rides on the proposed bodies, so none of them is another's parent: each one
            // moves by its own motion on its unmoved parent's, and nothing else moves.
            let (mut first, mut last) = (slots.len(), 0);
            for m in motion {
                let i = m.body.index();
                if let Some(slot) = slots.get_mut(i) {
                    *slot = Some(self.moved_on_committed(i, &m.motion));
                    first = first.min(i);
                    last = last.max(i + 1);
                }
            }
            return Ok(first..last.max(first));
        }
        // Bodies are stored parents first: one pass from the first proposed body on.
        let first = motion.iter().map(|m| m.body.index()).min().unwrap_or(0);
        for i in first..slots.len() {
            let proposed = motion.iter().find(|m| m.body.index() == i);
            let moved_parent = self.bodies[i].parent.and_then(|p| slots[p.index()]);
            if proposed.is_none() && moved_parent.is_none() {
                continue;
            }
            let own = proposed.map_or(&*self.own[i], |m| &m.motion);
            slots[i] = Some(self.moved(i, own, moved_parent, arena));
        }
        Ok(first..slots.len())
    }

    /// [`SweepPrune::moved`] for a body whose parent keeps its committed motion: no ancestor terms.
    #[inline]
    fn moved_on_committed<'a>(&'a self, i: usize, own: &'a BodyMotion) -> Moved<'a> {
        let info = &self.bodies[i];
        let mut own_term = [None; 3];
        let mut offset = info.mount;
        for a in 0..3 {
            let m = &own.axes[a];
            if still(m) {
                offset[a] += m.start_position();
            } else {
                own_term[a] = Some(m);
            }
        }
        Moved {
            base: info.parent.map(|p| p.index()),
            own_term,
            terms: [(0, 0); 3],
            offset,
            own,
        }
    }

    /// How body `i` moves with own motion `own` on its parent, moved as `moved_parent` (`None`: the
    /// parent keeps its committed motion); the moved ancestors' terms go into `arena`.
    #[inline]
    fn moved<'a>(
        &'a self,
        i: usize,
        own: &'a BodyMotion,
        moved_parent: Option<Moved<'a>>,
        arena: &mut Vec<&'a AxisMotion>,
    ) -> Moved<'a> {
        let info = &self.bodies[i];
        let mut terms = [(0, 0); 3];
        let mut own_term = [None; 3];
        let mut offset = info.mount;
        for a in 0..3 {
            let start = arena.len();
            if let Some(mp) = &moved_parent {
                offset[a] += mp.offset[a];
                let (from, len) = mp.terms[a];
                for k in from..from + len {
                    let t = arena[k];
                    arena.push(t);
                }
                if let Some(t) = mp.own_term[a] {
                    arena.push(t);
                }
            }
            let m = &own.axes[a];
            if still(m) {
                offset[a] += m.start_position();
            } else {
                own_term[a] = Some(m);
            }
            terms[a] = (start, arena.len() - start);
        }
        let base = match moved_parent {
            Some(mp) => mp.base,
            None => info.parent.map(|p| p.index()),
        };
        Moved {
            base,
            own_term,
            terms,
            offset,
            own,
        }
    }

    #[inline(always)]
    fn moved_side<'a>(&'a self, i: usize, m: &Moved<'a>, arena: &'a [&'a AxisMotion]) -> Side<'a> {
        let mut side = Side {
            axes: std::array::from_fn(|a| {
                let (from, len) = m.terms[a];
                AxisSum {
                    base: m.base.map(|b| &self.absolute[b].motion.axes[a]),
                    own: m.own_term[a],
                    terms: &arena[from..from + len],
                    offset: m.offset[a],
                }
            }),
            dimension: m.own.dimension.as_ref(),
            extent: self.bodies[i].extent,
            moving: true,
            end: f64::NEG_INFINITY,
            lin: [None; 3],
        };
        side.lin = std::array::from_fn(|a| Linear::of(&side.axes[a]));
        side.end = side.end_time();
        side
    }

    /// [`SweepPrune::moved_side`]'s linear forms alone, axis by axis (`None` from an axis that is
    /// not one linear piece; `None` at all when the box changes): the closed-form path needs
    /// nothing else of the proposed side.
    #[inline(always)]
    fn moved_lin<'s>(
        &'s self,
        m: &'s Moved<'_>,
        arena: &'s [&AxisMotion],
    ) -> Option<impl FnMut(usize) -> Option<Linear> + 's> {
        if m.own.dimension.is_some() {
            return None;
        }
        // The base's linear forms are kept with its committed motion; the own and ancestor terms
        // are added to them one by one.
        let base = m.base.and_then(|b| self.absolute.get(b));
        let lin = move |a: usize| {
            let (from, len) = m.terms[a];
            let l = if len == 0 {
                // The common case, no moved ancestor: the own move alone (constant own values are
                // in the offset; an own term is never at rest).
                match m.own_term[a] {
                    None => Linear::constant(m.offset[a]),
                    Some(own) => match own.segments() {
                        [s] if s.c[2] == 0.0 && s.c[3] == 0.0 => Linear {
                            t0: s.t0,
                            t1: s.t1,
                            p0: m.offset[a] + s.c[0],
                            v: s.c[1],
                        },
                        _ => return None,
                    },
                }
            } else {
                Linear::of(&AxisSum {
                    base: None,
                    own: m.own_term[a],
                    terms: arena.get(from..from + len).unwrap_or_default(),
                    offset: m.offset[a],
                })?
            };
            match base {
                Some(t) => t.lin[a]?.plus(&l),
                None => Some(l),
            }
        };
        Some(lin)
    }

    /// Whether two moved bodies are apart for good: on some axis they move by exactly the same terms
    /// (same unmoved base, same own and ancestor motions; no box changes), so their relative
    /// position on it is the constant difference of their offsets, and on that axis their boxes
    /// (clearances included) are apart. An arm's channels carried together, or one channel moving
    /// up and down next to the others on the beam, are such pairs.
    fn rigidly_apart(
        &self,
        i: usize,
        a: &Moved<'_>,
        j: usize,
        b: &Moved<'_>,
        arena: &[&AxisMotion],
    ) -> bool {
        if a.own.dimension.is_some() || b.own.dimension.is_some() {
            return false;
        }
        let same = |x: &AxisMotion, y: &AxisMotion| std::ptr::eq(x, y);
        let (ea, eb) = (&self.bodies[i].extent, &self.bodies[j].extent);
        (0..3).any(|k| {
            let base = match (a.base, b.base) {
                (None, None) => true,
                (Some(x), Some(y)) => x == y,
                _ => false,
            };
            let own = match (a.own_term[k], b.own_term[k]) {
                (None, None) => true,
                (Some(x), Some(y)) => same(x, y),
                _ => false,
            };
            let (fa, la) = a.terms[k];
            let (fb, lb) = b.terms[k];
            base && own
                && la == lb
                && (0..la).all(|n| same(arena[fa + n], arena[fb + n]))
                && (ea.max[k] + a.offset[k] <= eb.min[k] + b.offset[k]
                    || eb.max[k] + b.offset[k] <= ea.min[k] + a.offset[k])
        })
    }

    /// True when `a` is a strict descendant of `b`.
    fn is_descendant(&self, a: usize, b: usize) -> bool {
        a != b && {
            let mut x = a;
            loop {
                match self.bodies[x].parent {
                    Some(p) if p.index() < x => {
                        if p.index() == b {
                            break true;
                        }
                        x = p.index();
                    }
                    _ => break false,
                }
            }
        }
    }
}

/// The axes to solve, in order: the one whose swept ranges overlap least first (most likely to
/// separate, so the narrowing stops early). Axes on which the boxes overlap throughout are left out
/// — a provably sufficient shortcut in the spirit of Algorithm 2's sign test: with fixed extents,
/// if even the highest lower face of each box stays below the lowest upper face of the other, the
/// axis never separates (`sa`, `sb` are swept boxes, `ea`, `eb` extents; not for dynamic boxes).
#[derive(Clone, Copy)]
struct AxisPlan {
    order: [usize; 3],
    len: usize,
}

impl AxisPlan {
    /// Axes `first..3` in order.
    fn from(first: usize) -> AxisPlan {
        let first = first.min(3);
        AxisPlan {
            order: [first, first + 1, first + 2].map(|i| i.min(2)),
            len: 3 - first,
        }
    }

    fn new(a: &Side<'_>, sa: &Aabb, b: &Side<'_>, sb: &Aabb) -> AxisPlan {
        let fixed = a.dimension.is_none() && b.dimension.is_none();
        let mut depth = [0.0; 3];
        let mut plan = AxisPlan {
            order: [0; 3],
            len: 0,
        };
        for i in 0..3 {
            let (size_a, size_b) = (
                a.extent.max[i] - a.extent.min[i],
                b.extent.max[i] - b.extent.min[i],
            );
            if fixed
                && sa.max[i] - size_a < sb.min[i] + size_b
                && sb.max[i] - size_b < sa.min[i] + size_a
            {
                continue;
            }
            depth[i] = (sa.max[i] - sb.min[i]).min(sb.max[i] - sa.min[i]);
            plan.order[plan.len] = i;
            plan.len += 1;
        }
        // Insertion sort of at most three axes by depth.
        for k in 1..plan.len {
            let mut j = k;
            while j > 0 && depth[plan.order[j]] < depth[plan.order[j - 1]] {
                plan.order.swap(j, j - 1);
                j -= 1;
            }
        }
        plan
    }

    fn axes(&self) -> &[usize] {
        &self.order[..self.len]
    }
}

/// The open time intervals within `within` where the boxes of `a` and `b` overlap; result in
/// `scratch.cur`. False when empty.
fn solve_pair(
    a: &Side<'_>,
    b: &Side<'_>,
    within: Interval,
    swept: Option<(&Aabb, &Aabb)>,
    s: &mut Scratch,
) -> bool {
    s.cur.clear();
    if within.1 <= within.0 {
        // A zero-length window: do the boxes overlap at that instant?
        let t = within.0;
        if overlap(&a.snapshot(t).volume, &b.snapshot(t).volume) {
            s.cur.push((t, t));
            return true;
        }
        return false;
    }
    let dynamic = a.dimension.is_some() || b.dimension.is_some();
    // Fast path: while both sides are linear without a breakpoint inside the interval left, the
    // overlap on each axis is one interval in closed form (a slab test); narrow it axis by axis.
    let mut single = within;
    let mut done = 0;
    if !dynamic {
        for i in 0..3 {
            let (Some(la), Some(lb)) = (&a.lin[i], &b.lin[i]) else {
                break;
            };
            let lo = b.extent.min[i] - a.extent.max[i];
            let hi = b.extent.max[i] - a.extent.min[i];
            match slab_linear(la, lb, lo, hi, single) {
                Ok(Some(iv)) => single = iv,
                Ok(None) => return false,
                Err(()) => break,
            }
            done += 1;
        }
    }
    if done == 3 {
        s.cur.push(single);
        return true;
    }
    // The rest by the general solve: all axes ordered by the plan of the swept boxes, or the axes
    // the fast path has not done.
    let plan = match (done, swept) {
        (0, Some((sa, sb))) => AxisPlan::new(a, sa, b, sb),
        _ => AxisPlan::from(done),
    };
    s.cur.push(single);
    // Narrow axis by axis, alternating between the two buffers (no copies of whole buffers).
    let mut in_next = false;
    for &i in plan.axes() {
        let (src, dst) = if in_next {
            (&s.next, &mut s.cur)
        } else {
            (&s.cur, &mut s.next)
        };
        dst.clear();
        solve_axis(a, b, i, dynamic, src, dst, &mut s.tmp);
        in_next = !in_next;
        if dst.is_empty() {
            return false;
        }
    }
    if in_next {
        s.cur.clear();
        for &iv in s.next.as_slice() {
            s.cur.push(iv);
        }
    }
    true
}

/// Appends to `dst` the parts of the intervals in `src` where the boxes of `a` and `b` overlap on
/// axis `i`.
fn solve_axis(
    a: &Side<'_>,
    b: &Side<'_>,
    i: usize,
    dynamic: bool,
    src: &Intervals,
    dst: &mut Intervals,
    tmp: &mut Intervals,
) {
    let lo = b.extent.min[i] - a.extent.max[i];
    let hi = b.extent.max[i] - a.extent.min[i];
    if let (false, Some(la), Some(lb)) = (dynamic, &a.lin[i], &b.lin[i]) {
        for &iv in src.as_slice() {
            band_linear(la, lb, lo, hi, iv, dst);
        }
    } else if !dynamic {
        let f = Relative {
            a: a.axes[i],
            b: b.axes[i],
        };
        for &iv in src.as_slice() {
            band(f, lo, hi, iv, dst);
        }
    } else {
        // Box corners move too: A.lo < B.hi ⟺ g1 < hi, B.lo < A.hi ⟺ g2 > lo, with
        // g1 = oA + dA.min − oB − dB.max and g2 = oA + dA.max − oB − dB.min.
        // Built on the window of the intervals only: exact there, and the cost of the pieces
        // there instead of the whole history.
        let Some(&(first, _)) = src.as_slice().first() else {
            return;
        };
        let t0 = src.as_slice().iter().map(|iv| iv.0).fold(first, f64::min);
        let t1 = src.as_slice().iter().map(|iv| iv.1).fold(t0, f64::max);
        let zero = AxisMotion::constant(0.0);
        let window = |d: Option<&AxisMotion>| d.map_or_else(|| zero.clone(), |m| m.window(t0, t1));
        let (da_min, da_max) = (
            window(a.dimension.map(|d| &d.min[i])),
            window(a.dimension.map(|d| &d.max[i])),
        );
        let (db_min, db_max) = (
            window(b.dimension.map(|d| &d.min[i])),
            window(b.dimension.map(|d| &d.max[i])),
        );
        let (oa, ob) = (
            a.axes[i].build_window(t0, t1),
            b.axes[i].build_window(t0, t1),
        );
        let g1 = oa.plus(&da_min).minus(&ob).minus(&db_max);
        let g2 = oa.plus(&da_max).minus(&ob).minus(&db_min);
        let sum = |m| AxisSum {
            base: Some(m),
            ..AxisSum::default()
        };
        tmp.clear();
        for &iv in src.as_slice() {
            let f = Relative {
                a: sum(&g2),
                b: AxisSum::default(),
            };
            band(f, lo, f64::INFINITY, iv, tmp);
        }
        for &iv in tmp.as_slice() {
            let f = Relative {
                a: sum(&g1),
                b: AxisSum::default(),
            };
            band(f, f64::NEG_INFINITY, hi, iv, dst);
        }
    }
}

/// Turns the overlap intervals of one pair (in `s.cur`) into moments.
fn emit(
    a: &Side<'_>,
    b: &Side<'_>,
    (body, obstacle): (BodyId, Obstacle),
    window: Window,
    s: &mut Scratch,
    out: &mut Vec<CollisionMoment>,
) {
    // Only the last interval can be cut by the window end: follow that overlap past the window to
    // its real end — forever if both have stopped moving by then.
    if let [(start, end)] = *s.cur.as_slice() {
        // One overlap (the common case), ending inside the window or after both have stopped.
        let stopped = end >= window.end && window.end.is_finite() && a.end.max(b.end) <= window.end;
        if end < window.end || stopped {
            let separation = if stopped { f64::INFINITY } else { end };
            push_moment(a, b, (body, obstacle), (start, separation), window, out);
            return;
        }
    }
    let mut last_separation = None;
    let last_end = s.cur.as_slice().last().map_or(f64::NEG_INFINITY, |iv| iv.1);
    let mut saved = None;
    if last_end >= window.end && window.end.is_finite() {
        if a.end.max(b.end) <= window.end {
            last_separation = Some(f64::INFINITY);
        } else {
            saved = Some(s.cur.clone());
            if solve_pair(a, b, (window.end, f64::INFINITY), None, s) {
                if let Some(&(s0, e0)) = s.cur.as_slice().first() {
                    if s0 <= window.end {
                        last_separation = Some(e0);
                    }
                }
            }
        }
    }
    let intervals = saved.as_ref().unwrap_or(&s.cur).as_slice();
    let n = intervals.len();
    for (k, &(start, end)) in intervals.iter().enumerate() {
        let separation = match last_separation {
            Some(e) if k + 1 == n => e,
            _ => end,
        };
        push_moment(a, b, (body, obstacle), (start, separation), window, out);
    }
}

/// Emits `part` of an overlap of one pair found over all time (an open interval, possibly reaching
/// outside `window`), clipped to `window`: contact at its start or the window's start, whichever is
/// later; nothing when it misses the window.
fn emit_part(
    a: &Side<'_>,
    b: &Side<'_>,
    ids: (BodyId, Obstacle),
    window: Window,
    (start, end): Interval,
    out: &mut Vec<CollisionMoment>,
) {
    let inside = if window.end <= window.start {
        start < window.start && window.start < end
    } else {
        end > window.start && start < window.end
    };
    if inside {
        let contact = start.max(window.start);
        push_moment(a, b, ids, (contact, end), window, out);
    }
}

/// One moment of pair `a`–`b` starting at `start` (snapshots of both, contact axes).
#[inline]
fn push_moment(
    a: &Side<'_>,
    b: &Side<'_>,
    ids: (BodyId, Obstacle),
    iv: Interval,
    window: Window,
    out: &mut Vec<CollisionMoment>,
) {
    out.push(straight::moment(
        a.snapshot(iv.0),
        b.snapshot(iv.0),
        ids,
        iv,
        window,
    ));
}

/// Reports the one overlap `iv` of a pair within `window` that the closed-form slab test found (`a`
/// straight with box `ea`, stopping at `a_end`; the obstacle's state at contact from `b_state`, it
/// stops at `b_end`). False when the overlap must be followed past the window: then the general
/// [`emit`] decides, from `iv` in `s.cur`.
#[allow(clippy::too_many_arguments)]
#[inline]
fn emit_straight(
    (a, ea, a_end, s_start): (&Straight, &Aabb, f64, f64),
    (b_state, b_end): (impl FnOnce(f64) -> Snapshot, f64),
    ids: (BodyId, Obstacle),
    iv: Interval,
    window: Window,
    scratch: &mut Option<Scratch>,
    out: &mut Vec<CollisionMoment>,
) -> bool {
    let last_move = if a_end > b_end { a_end } else { b_end };
    match known_separation(iv.1, window, last_move) {
        Some(separation) => {
            let a_state = straight::snapshot_within(&a.at, &a.vel, ea, s_start, iv.0);
            out.push(straight::moment(
                a_state,
                b_state(iv.0),
                ids,
                (iv.0, separation),
                window,
            ));
            true
        }
        None => {
            let s = scratch.get_or_insert_with(Scratch::default);
            s.cur.clear();
            s.cur.push(iv);
            false
        }
    }
}

impl CollisionDetector for SweepPrune {
    fn collision_moments_into(
        &self,
        body: BodyId,
        motion: &[OwnMotion],
        window: Window,
        out: &mut Vec<CollisionMoment>,
    ) -> Result<(), DetectError> {
        if !window.is_valid() {
            return Err(DetectError::InvalidWindow {
                start: window.start,
                end: window.end,
            });
        }
        let mut arena = Vec::new();
        let mut plan = PlanBuf::with_bodies(self.bodies.len());
        let moved_range = self.plan(body, motion, &mut arena, &mut plan)?;
        let plan = plan.as_slice();
        let arena = arena;
        let within = (window.start, window.end);
        // Interval buffers only for pairs that need the general solve.
        let mut scratch: Option<Scratch> = None;
        let mut memo = RangeMemo::default();
        // Carried objects follow a carrier the proposal moves, as if the proposal were committed.
        let proposed: Vec<Option<Tracked>> = if self.carried.is_empty() {
            Vec::new()
        } else {
            self.carried
                .iter()
                .map(|c| self.proposed_carried(c, plan, &arena))
                .collect::<Result<_, _>>()?
        };
        for m in moved_range {
            let Some(Some(moved)) = plan.get(m) else {
                continue;
            };
            let extent = &self.bodies[m].extent;
            // The proposed side in general form is built only when a pair needs the general solve:
            // a straight side is decided in closed form from its linear forms.
            let a_cell = OnceCell::new();
            let side = || a_cell.get_or_init(|| self.moved_side(m, moved, &arena));
            let a_lin = self
                .moved_lin(moved, &arena)
                .and_then(|lin| Straight::over_axes(lin, extent, within));
            let (a_straight, swept, a_end) = match a_lin {
                Some((st, swept, end)) => (Some(st), swept, end),
                None => {
                    let a = side();
                    (
                        None,
                        a.swept_memo(window.start, window.end, &mut memo),
                        a.end,
                    )
                }
            };
            // The closed-form pair test applies while the proposed side has no breakpoint inside.
            let a_fast = match &a_straight {
                Some(st) if st.clean && within.1 > within.0 => Some(st),
                _ => None,
            };
            let id = BodyId(m as u32);
            // Static objects: sorted lists, binary search (§2.3.1).
            let enters = match (&self.bodies[m].tip_grid, self.bodies[m].channel) {
                (Some(tips), _) => Some(openings::Enters::Tips {
                    tips,
                    extent,
                    clearance: self.bodies[m].clearance,
                }),
                (None, true) => Some(openings::Enters::Footprint),
                (None, false) => None,
            };
            self.objects.for_candidates(&swept, |oid, aabb| {
                let ids = (id, Obstacle::Object(oid));
                if let Some(enters) = &enters {
                    if let Some(Some(grid)) = self.objects.grids.get(oid.index()) {
                        let s = scratch.get_or_insert_with(Scratch::default);
                        openings::opening_pair(side(), enters, grid, aabb, ids, window, s, out);
                        return;
                    }
                }
                if let Some(sa) = a_fast {
                    let Slab::Overlap(iv, ..) =
                        slab(sa, extent, |_| (0.0, 0.0, false), aabb, within)
                    else {
                        return;
                    };
                    let b_state = (|_| resting(aabb), f64::NEG_INFINITY);
                    let a_info = (sa, extent, a_end, window.start);
                    if !emit_straight(a_info, b_state, ids, iv, window, &mut scratch, out) {
                        let s = scratch.get_or_insert_with(Scratch::default);
                        emit(side(), &Side::fixed(*aabb), ids, window, s, out);
                    }
                    return;
                }
                let b = Side::fixed(*aabb);
                let swept_pair = Some((&swept, aabb));
                let s = scratch.get_or_insert_with(Scratch::default);
                if solve_pair(side(), &b, within, swept_pair, s) {
                    emit(side(), &b, ids, window, s, out);
                }
            });
            // Other bodies through their time functions (§2.3.2).
            for (j, info_j) in self.bodies.iter().enumerate() {
                if j == m {
                    continue;
                }
                let ids = (id, Obstacle::Body(BodyId(j as u32)));
                // Bodies never collide with their own ancestors or descendants (§2.4.3); asked
                // after the cheaper tests that rule most pairs out.
                let (b, swept_j, found) = match &plan[j] {
                    // A pair that both move is reported once, from the earlier body.
                    Some(_) if j < m || self.related(m, j) => continue,
                    // Riders of one moved body that do not move themselves (an arm's channels)
                    // keep their distance: apart now means apart for the whole window.
                    Some(mj) if self.rigidly_apart(m, moved, j, mj, &arena) => continue,
                    Some(mj) => {
                        let b = self.moved_side(j, mj, &arena);
                        let swept_j = b.swept(window.start, window.end);
                        if !overlap(&swept, &swept_j) {
                            continue;
                        }
                        (b, swept_j, false)
                    }
                    None => {
                        let t = &self.absolute[j];
                        if !overlap(&swept, &t.swept) || self.related(m, j) {
                            continue;
                        }
                        let mut found = false;
                        if let (Some(sa), Some(lb)) = (a_fast, &t.lin3) {
                            let eb = &info_j.extent;
                            match slab(sa, extent, |i| axis_over(lb, i, within), eb, within) {
                                Slab::Apart => continue,
                                Slab::Overlap(iv, at, vel) => {
                                    let s0 = window.start;
                                    let b_state =
                                        |t| straight::snapshot_within(&at, &vel, eb, s0, t);
                                    let a_info = (sa, extent, a_end, s0);
                                    let b_info = (b_state, t.end);
                                    let sc = &mut scratch;
                                    if emit_straight(a_info, b_info, ids, iv, window, sc, out) {
                                        continue;
                                    }
                                    found = true;
                                }
                                Slab::Undecided => {}
                            }
                        }
                        (Side::committed(t, info_j.extent), t.swept, found)
                    }
                };
                let swept_pair = Some((&swept, &swept_j));
                let s = scratch.get_or_insert_with(Scratch::default);
                if found || solve_pair(side(), &b, within, swept_pair, s) {
                    emit(side(), &b, ids, window, s, out);
                }
            }
            // Carried objects through their time functions, like committed bodies.
            for (k, c) in self.carried.iter().enumerate() {
                let (b, swept_c) = match &proposed[k] {
                    Some(t) => {
                        let b = Side::committed(t, c.extent);
                        (b, b.swept(window.start, window.end))
                    }
                    None => (Side::committed(&c.tracked, c.extent), c.tracked.swept),
                };
                if overlap(&swept, &swept_c) {
                    let ids = (id, Obstacle::Object(c.object));
                    self.carried_pair(
                        c,
                        m,
                        (side(), &swept),
                        (&b, &swept_c),
                        ids,
                        window,
                        scratch.get_or_insert_with(Scratch::default),
                        out,
                    );
                }
            }
        }
        // Carried objects whose carriers the proposal moves: against static objects, bodies the
        // proposal leaves alone and other carried objects (pairs with moved bodies are done above).
        for (k, c) in self.carried.iter().enumerate() {
            let Some(t) = &proposed[k] else { continue };
            let scratch = scratch.get_or_insert_with(Scratch::default);
            let a = Side::committed(t, c.extent);
            let swept = a.swept(window.start, window.end);
            let first = out.len();
            let placeholder = c.carries[0].carrier;
            self.objects.for_candidates(&swept, |oid, aabb| {
                let b = Side::fixed(*aabb);
                let swept_pair = Some((&swept, aabb));
                if solve_pair(&a, &b, within, swept_pair, scratch) {
                    let ids = (placeholder, Obstacle::Object(oid));
                    emit(&a, &b, ids, window, scratch, out);
                }
            });
            for (j, info_j) in self.bodies.iter().enumerate() {
                if plan[j].is_some() {
                    continue;
                }
                let tj = &self.absolute[j];
                if !overlap(&swept, &tj.swept) {
                    continue;
                }
                let b = Side::committed(tj, info_j.extent);
                let ids = (placeholder, Obstacle::Body(BodyId(j as u32)));
                self.carried_pair(
                    c,
                    j,
                    (&a, &swept),
                    (&b, &tj.swept),
                    ids,
                    window,
                    scratch,
                    out,
                );
            }
            for (k2, c2) in self.carried.iter().enumerate() {
                if k2 == k {
                    continue;
                }
                let (b, swept_b) = match &proposed[k2] {
                    // A pair of moved carried objects is reported once, from the earlier one.
                    Some(_) if k2 < k => continue,
                    Some(t2) => {
                        let b = Side::committed(t2, c2.extent);
                        (b, b.swept(window.start, window.end))
                    }
                    None => (Side::committed(&c2.tracked, c2.extent), c2.tracked.swept),
                };
                if !overlap(&swept, &swept_b) {
                    continue;
                }
                let swept_pair = Some((&swept, &swept_b));
                if solve_pair(&a, &b, within, swept_pair, scratch) {
                    let ids = (placeholder, Obstacle::Object(c2.object));
                    emit(&a, &b, ids, window, scratch, out);
                }
            }
            for moment in &mut out[first..] {
                moment.body = c.carrier_near(moment.contact);
                moment.carried = Some(c.object);
            }
        }
        Ok(())
    }
}
