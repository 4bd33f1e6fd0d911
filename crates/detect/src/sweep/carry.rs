//! Carried objects: a gripper body takes a passive object (the engine's `take`), which from then on
//! moves rigidly with it and collides as part of it, until it is freed (`free`) and stays where it
//! was left.
//!
//! An object that is or was carried leaves the static lists for good and becomes a time function of
//! its minimum corner, like a committed body: resting at its old box before the first take, riding
//! on its carrier during each carry interval, resting where it was left between and after them. The
//! time function is *derived* — from the list of carry intervals (object, carrier, from, until) and
//! the carriers' committed absolute motions — and derived again whenever those change (a commit
//! replaces a body's motion over all time), never frozen at take time. A proposal moving a carrier
//! sees its objects follow the proposed motion in the same way, as if it were committed.
//!
//! The offset of a carry is the object's box relative to the carrier's committed absolute origin at
//! `from`, taken from the current commitments; so the object never jumps, even when a re-commit
//! moves the carrier's position at `from`.
//!
//! The fingers close around a carried object, so an overlap of the object with its carrier, the
//! carrier's ancestors or descendants is not a collision during a carry: the hold `[from, until]`
//! (closed) is that chain's exempt interval, and only the part of an overlap episode inside it is
//! left out. The rest of an episode that runs into or out of a hold — the hand already around the
//! object before the take, still around it after letting go, or sliding through it — is reported
//! like any overlap, from its first instant outside the hold; the caller that plans the way down to
//! grip and the way up after letting go decides itself to ignore the object there (the engine plans
//! those legs with the object exempt). Cut at the hold, no collision can hide behind a grip it
//! happens to be connected to (a hand that slides through the plate it has just let go of). The
//! object's extent is its own box without clearance: the bodies' clearances keep the distance, and
//! a plate lifted off the labware carrier it rests on only touches it.
//!
//! A track that cannot be built (a carrier's motion whose values overflow once rebased to a take)
//! is an error ([`DetectError::CarriedTrack`]) of the update or query that needed it, and such an
//! update changes nothing: a track quietly replaced by a constant would put the object where it
//! is not.

use gantry_geometry::motion::{AxisMotion, BodyMotion, MotionError, Segment};
use gantry_geometry::{Aabb, BodyId, ObjectId};

use super::{emit, emit_part, solve_pair, tracked, Moved, Scratch, Side, SweepPrune, Tracked};
use crate::solve::Interval;
use crate::{CollisionMoment, DetectError, Obstacle, Window};

/// One interval during which a body carries the object.
#[derive(Clone, Debug)]
pub(super) struct Carry {
    pub(super) carrier: BodyId,
    pub(super) from: f64,
    /// `+∞` while it is still carried.
    pub(super) until: f64,
    /// The object's minimum corner minus the carrier's absolute origin at `from` (derived from the
    /// current commitments).
    pub(super) offset: [f64; 3],
}

/// An object that is or was carried, with its derived time function.
#[derive(Clone, Debug)]
pub(super) struct Carried {
    pub(super) object: ObjectId,
    /// Its box before the first take.
    rest: Aabb,
    /// Its box relative to its minimum corner.
    pub(super) extent: Aabb,
    /// Chronological, not overlapping; only the last one may be open.
    pub(super) carries: Vec<Carry>,
    /// Absolute motion of the minimum corner under the committed motions.
    pub(super) tracked: Tracked,
}

impl Carried {
    pub(super) fn box_at(&self, t: f64) -> Aabb {
        self.extent.translated(self.tracked.motion.position(t))
    }

    /// The body carrying it at `t` (carried on `[from, until)`).
    fn carrier_at(&self, t: f64) -> Option<BodyId> {
        self.carries
            .iter()
            .find(|c| c.from <= t && t < c.until)
            .map(|c| c.carrier)
    }

    /// The carrier at `t`, else the one that left it last before `t`, else the first one: the body a
    /// moment of this object is reported for.
    pub(super) fn carrier_near(&self, t: f64) -> BodyId {
        self.carrier_at(t)
            .or_else(|| {
                self.carries
                    .iter()
                    .rev()
                    .find(|c| c.until <= t)
                    .map(|c| c.carrier)
            })
            .unwrap_or(self.carries[0].carrier)
    }
}

/// Appends segments covering `[a, b]` (to the motion's end and no further when `b = +∞`) with the
/// values of `m` there; at least one segment.
fn slice(m: &AxisMotion, a: f64, b: f64, out: &mut Vec<Segment>) {
    let before = out.len();
    let mut t = a;
    if m.start_time() > t {
        let t1 = m.start_time().min(b);
        out.push(Segment::constant(t, t1, m.start_position()));
        t = t1;
    }
    for s in m.segments() {
        if t >= b {
            break;
        }
        if s.t1 <= t {
            continue;
        }
        let t1 = s.t1.min(b);
        out.push(s.rebased(t, t1));
        t = t1;
    }
    if t < b && b.is_finite() {
        out.push(Segment::constant(t, b, m.end_position()));
    }
    if out.len() == before {
        out.push(Segment::constant(a, a, m.position(a)));
    }
}

/// The motion of the minimum corner of an object resting at `rest` before the first carry, riding
/// rigidly on the carrier's absolute motion `motions[k]` during carry `k`, resting between.
///
/// Contiguous and continuous by construction; it fails only when a value is not finite (a carrier
/// motion whose coefficients overflow when rebased to a take), and then the caller must refuse,
/// not guess.
fn carried_motion(
    rest: [f64; 3],
    carries: &[Carry],
    motions: &[&BodyMotion],
) -> Result<BodyMotion, MotionError> {
    let [x, y, z]: [Result<AxisMotion, MotionError>; 3] = std::array::from_fn(|a| {
        let mut segs: Vec<Segment> = Vec::new();
        let mut pos = rest[a];
        let mut left = f64::NEG_INFINITY;
        for (c, m) in carries.iter().zip(motions) {
            if left.is_finite() && c.from > left {
                segs.push(Segment::constant(left, c.from, pos));
            }
            let start = segs.len();
            slice(&m.axes[a], c.from, c.until, &mut segs);
            // Rigid: the slice shifted so that it starts where the object is; every further piece
            // starts exactly where the previous one ends (the carrier's motion is continuous, so
            // this is the same shift, without rounding that could break continuity).
            segs[start].c[0] = pos;
            for k in start + 1..segs.len() {
                segs[k].c[0] = segs[k - 1].end_position();
            }
            pos = segs.last().map_or(pos, Segment::end_position);
            left = c.until;
        }
        if segs.is_empty() {
            // No carry at all: the object rests.
            return Ok(AxisMotion::constant(pos));
        }
        AxisMotion::new(segs)
    });
    Ok(BodyMotion::from_axes([x?, y?, z?]))
}

/// A carried object's time function with the offsets of its carries under it (built aside by
/// [`track_of`], installed by [`Carried::set_track`]).
pub(super) type Track = (Tracked, Vec<[f64; 3]>);

/// The track of `object` (its box `rest` before the first take, `extent` relative to its minimum
/// corner) under `carries`, from its carriers' absolute motions (`motions[k]` for carry `k`), or
/// why it cannot be built.
pub(super) fn track_of(
    object: ObjectId,
    (rest, extent): (&Aabb, &Aabb),
    carries: &[Carry],
    motions: &[&BodyMotion],
) -> Result<Track, DetectError> {
    let motion = carried_motion(rest.min, carries, motions)
        .map_err(|source| DetectError::CarriedTrack { object, source })?;
    let offsets = carries
        .iter()
        .zip(motions)
        .map(|(carry, m)| {
            let (o, p) = (motion.position(carry.from), m.position(carry.from));
            std::array::from_fn(|i| o[i] - p[i])
        })
        .collect();
    Ok((tracked(motion, extent), offsets))
}

impl Carried {
    /// Installs a track from [`track_of`] for its current carries.
    pub(super) fn set_track(&mut self, (t, offsets): Track) {
        self.set_offsets(offsets);
        self.tracked = t;
    }

    fn set_offsets(&mut self, offsets: Vec<[f64; 3]>) {
        for (carry, o) in self.carries.iter_mut().zip(offsets) {
            carry.offset = o;
        }
    }
}

/// Calls `f` for every part of the overlap episode `(start, end)` (open) that lies outside the
/// closed intervals `exempt` (chronological, not overlapping): the parts that are collisions.
fn outside_exempt(
    (start, end): Interval,
    exempt: impl Iterator<Item = Interval>,
    mut f: impl FnMut(Interval),
) {
    let mut from = start;
    for (e0, e1) in exempt {
        if e1 <= from {
            continue;
        }
        if e0 >= end {
            break;
        }
        if e0 > from {
            f((from, e0));
        }
        from = e1;
        if from >= end {
            return;
        }
    }
    f((from, end));
}

impl SweepPrune {
    /// From time `from` on, passive object `object` rides rigidly on `carrier` at the offset it has
    /// at `from` (its box relative to the carrier's committed absolute origin at `from`); before
    /// `from` it stays where it is.
    ///
    /// The object leaves the static lists; other bodies' queries see it through its time function,
    /// proposals for the carrier (or its ancestors) check it with the proposed motion. The offset is
    /// derived again from the carrier's committed motion whenever that changes (see
    /// [`SweepPrune::commit`]). An object may be taken and freed several times, in time order.
    ///
    /// The carrier's chain may overlap the object only during the hold (from `from` to the free,
    /// both included); an overlap before the take or after the free is reported like any other
    /// (see the module documentation). Refused with [`DetectError::CarriedTrack`], changing
    /// nothing, when the carrier's motion gives no valid track.
    pub fn attach_object(
        &mut self,
        object: ObjectId,
        carrier: BodyId,
        from: f64,
    ) -> Result<(), DetectError> {
        self.check_object(object)?;
        self.check_body(carrier)?;
        if !from.is_finite() {
            return Err(DetectError::InvalidCarryTime {
                object,
                time: from,
                earliest: f64::NEG_INFINITY,
            });
        }
        let carry = Carry {
            carrier,
            from,
            until: f64::INFINITY,
            offset: [0.0; 3],
        };
        // The new carries and their track are built aside and installed only once the track is.
        match self.carried_index(object) {
            Some(k) => {
                let c = &self.carried[k];
                if let Some(c) = c.carries.iter().find(|c| from < c.until) {
                    return Err(DetectError::AlreadyCarried {
                        object,
                        carrier: c.carrier,
                    });
                }
                let mut carries = c.carries.clone();
                carries.push(carry);
                let motions = self.carrier_motions(&carries);
                let track = track_of(object, (&c.rest, &c.extent), &carries, &motions)?;
                let c = &mut self.carried[k];
                c.carries = carries;
                c.set_track(track);
            }
            None => {
                let rest = self.objects.boxes[object.index()]
                    .ok_or(DetectError::RemovedObject { object })?;
                let extent = rest.translated(rest.min.map(|v| -v));
                let carries = vec![carry];
                let motions = self.carrier_motions(&carries);
                let (tracked, offsets) = track_of(object, (&rest, &extent), &carries, &motions)?;
                self.objects.boxes[object.index()] = None;
                self.objects.remove_entries(object.0, &rest);
                let mut c = Carried {
                    object,
                    rest,
                    extent,
                    carries,
                    tracked,
                };
                c.set_offsets(offsets);
                self.carried.push(c);
            }
        }
        Ok(())
    }

    /// From time `at` on, the object stays where its carrier has it at `at`; returns that box. The
    /// hold ends at `at`: from then on the carrier's chain collides with the object again. Refused
    /// with [`DetectError::CarriedTrack`], changing nothing, when the track cannot be built.
    pub fn detach_object(&mut self, object: ObjectId, at: f64) -> Result<Aabb, DetectError> {
        self.check_object(object)?;
        let k = self
            .carried_index(object)
            .ok_or(DetectError::NotCarried { object })?;
        let c = &self.carried[k];
        let mut carries = c.carries.clone();
        let Some(last) = carries.last_mut().filter(|c| c.until == f64::INFINITY) else {
            return Err(DetectError::NotCarried { object });
        };
        if !at.is_finite() || at < last.from {
            return Err(DetectError::InvalidCarryTime {
                object,
                time: at,
                earliest: last.from,
            });
        }
        last.until = at;
        let motions = self.carrier_motions(&carries);
        let track = track_of(object, (&c.rest, &c.extent), &carries, &motions)?;
        let c = &mut self.carried[k];
        c.carries = carries;
        c.set_track(track);
        Ok(c.box_at(at))
    }

    /// Where the object is at time `t` (static or carried); `None` if removed or unknown (or `t` is
    /// NaN).
    pub fn object_box_at(&self, object: ObjectId, t: f64) -> Option<Aabb> {
        if t.is_nan() {
            return None;
        }
        match self.carried_index(object) {
            Some(k) => Some(self.carried[k].box_at(t)),
            None => self.objects.boxes.get(object.index()).copied().flatten(),
        }
    }

    /// The absolute motion of the object's minimum corner over all time if it is or was carried
    /// (`None` for a static object): what a trajectory report shows for it.
    pub fn object_motion(&self, object: ObjectId) -> Option<BodyMotion> {
        self.carried_index(object)
            .map(|k| self.carried[k].tracked.motion.clone())
    }

    /// Which body carries `object` at time `t`, if any (carried on `[from, until)`).
    pub fn carrier_at(&self, object: ObjectId, t: f64) -> Option<BodyId> {
        self.carried_index(object)
            .and_then(|k| self.carried[k].carrier_at(t))
    }

    pub(super) fn carried_index(&self, object: ObjectId) -> Option<usize> {
        self.carried.iter().position(|c| c.object == object)
    }

    /// The committed absolute motions of the carriers, carry by carry.
    fn carrier_motions(&self, carries: &[Carry]) -> Vec<&BodyMotion> {
        carries
            .iter()
            .map(|carry| &self.absolute[carry.carrier.index()].motion)
            .collect()
    }

    /// Derives the time functions of the carried objects again whose carriers' absolute motions were
    /// recomputed (bodies `from..`; the others are unchanged). Stops at the first track that cannot
    /// be built (see [`SweepPrune::recompute_from`] for how the caller undoes the update).
    /// [`SweepPrune::recompute_carried`] for the objects with a carrier marked in `dirty` (by body
    /// index).
    pub(super) fn recompute_carried_of(&mut self, dirty: &[bool]) -> Result<(), DetectError> {
        for k in 0..self.carried.len() {
            let c = &self.carried[k];
            let moved = |carry: &Carry| dirty.get(carry.carrier.index()).copied().unwrap_or(true);
            if !c.carries.iter().any(moved) {
                continue;
            }
            let motions = self.carrier_motions(&c.carries);
            let track = track_of(c.object, (&c.rest, &c.extent), &c.carries, &motions)?;
            self.carried[k].set_track(track);
        }
        Ok(())
    }

    pub(super) fn recompute_carried(&mut self, from: usize) -> Result<(), DetectError> {
        for k in 0..self.carried.len() {
            let c = &self.carried[k];
            if !c.carries.iter().any(|carry| carry.carrier.index() >= from) {
                continue;
            }
            let motions = self.carrier_motions(&c.carries);
            let track = track_of(c.object, (&c.rest, &c.extent), &c.carries, &motions)?;
            self.carried[k].set_track(track);
        }
        Ok(())
    }

    /// The time function of `c` if the proposal were committed (`None` when it moves none of the
    /// object's carriers).
    pub(super) fn proposed_carried<'a>(
        &'a self,
        c: &Carried,
        plan: &[Option<Moved<'a>>],
        arena: &'a [&'a AxisMotion],
    ) -> Result<Option<Tracked>, DetectError> {
        if !c.carries.iter().any(|k| plan[k.carrier.index()].is_some()) {
            return Ok(None);
        }
        // The proposed absolute motion of each moved carrier, built once; the others as committed.
        let mut built: Vec<(usize, BodyMotion)> = Vec::new();
        for k in &c.carries {
            let i = k.carrier.index();
            if let (Some(mv), false) = (&plan[i], built.iter().any(|(j, _)| *j == i)) {
                let side = self.moved_side(i, mv, arena);
                let m = BodyMotion::from_axes(std::array::from_fn(|a| side.axes[a].build()));
                built.push((i, m));
            }
        }
        let motions: Vec<&BodyMotion> = c
            .carries
            .iter()
            .map(|k| {
                let i = k.carrier.index();
                built
                    .iter()
                    .find(|(j, _)| *j == i)
                    .map_or(&self.absolute[i].motion, |(_, m)| m)
            })
            .collect();
        let motion = carried_motion(c.rest.min, &c.carries, &motions).map_err(|source| {
            DetectError::CarriedTrack {
                object: c.object,
                source,
            }
        })?;
        Ok(Some(tracked(motion, &c.extent)))
    }

    /// Moments of a pair of carried object `c` and body `j` (sides in moment order: the moving one
    /// first). While a body related to `j` holds `c` (its carries' closed intervals) the overlap
    /// is the grip, not a collision: such pairs are solved over all time, and of each overlap
    /// episode only the parts outside those holds are reported, each from its first instant
    /// outside (a hold that starts inside an episode ends that part: its separation is the take).
    /// Solving over all time finds the episodes whole, so a part outside the window is left out
    /// by the window, never by where the solve happened to start.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn carried_pair(
        &self,
        c: &Carried,
        j: usize,
        (a, sa): (&Side<'_>, &Aabb),
        (b, sb): (&Side<'_>, &Aabb),
        ids: (BodyId, Obstacle),
        window: Window,
        s: &mut Scratch,
        out: &mut Vec<CollisionMoment>,
    ) {
        let related = |k: &Carry| self.related(k.carrier.index(), j);
        if !c.carries.iter().any(related) {
            if solve_pair(a, b, (window.start, window.end), Some((sa, sb)), s) {
                emit(a, b, ids, window, s, out);
            }
            return;
        }
        let all_time = (f64::NEG_INFINITY, f64::INFINITY);
        if solve_pair(a, b, all_time, None, s) {
            let holds = c
                .carries
                .iter()
                .filter(|k| related(k))
                .map(|k| (k.from, k.until));
            for &episode in s.cur.as_slice() {
                outside_exempt(episode, holds.clone(), |part| {
                    emit_part(a, b, ids, window, part, out);
                });
            }
        }
    }
}
