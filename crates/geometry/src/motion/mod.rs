//! Motion model: a body's motion as per-axis piecewise polynomials of time (thesis §2.3.2 `fm_a`,
//! §3.1.8 Function Representation, Fig. A.6–A.8).
//!
//! The thesis represents moves by linear and quadratic functions and checks their values at the start
//! and end of a move. Here every axis of a body carries an [`AxisMotion`]: a contiguous list of
//! [`Segment`]s, each a polynomial of degree ≤ 3 in the local time `τ = t − t0`. Before the first and
//! after the last segment the value is constant, so a motion is defined for every instant and a parked
//! body is just a constant. Degree 3 leaves room for jerk-limited profiles; trapezoidal profiles
//! ([`crate::profile`]) use degree ≤ 2.
//!
//! Sub-devices (§2.4.3) compose by addition: a child's absolute motion is its parent's absolute motion
//! plus its mount plus its own axis motion ([`BodyMotion::compose`], [`absolute_motions`]).
//!
//! Dynamic dimensions (§3.2.4 left them out; Fig. A.6): a body's box may change while it moves, e.g. a
//! gripper opening. [`DimensionMotion`] gives time-dependent offsets of the box corners; detection
//! solves against them exactly like against positions.
//!
//! Every type is plain data with serde derives, so the engine can put motions into its trajectory
//! report as `{"segments": [{"t0": …, "t1": …, "c": [c0, c1, c2, c3]}]}`.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::{Aabb, Scene};

mod algebra;
pub use algebra::JOIN_TOLERANCE;

/// Relative tolerance for position continuity between consecutive segments: the jump allowed is
/// `CONTINUITY_TOLERANCE * (1 + |left| + |right|)` length units. Segment ends computed by different
/// formulas differ by rounding; real jumps (teleports) are far larger.
pub const CONTINUITY_TOLERANCE: f64 = 1e-9;

/// What is wrong with a list of segments given to [`AxisMotion::new`] or [`AxisMotion::push`].
#[derive(Clone, Debug, PartialEq, Error)]
#[non_exhaustive]
pub enum MotionError {
    /// No segment at all.
    #[error(
        "an axis motion needs at least one segment; use AxisMotion::constant for a parked axis"
    )]
    Empty,
    /// A time or coefficient is NaN or infinite.
    #[error("segment {index} has a non-finite time or coefficient; give finite numbers")]
    NotFinite {
        /// Index of the segment.
        index: usize,
    },
    /// A segment ends before it starts.
    #[error("segment {index} ends at {t1} before it starts at {t0}; swap or fix the times")]
    Reversed {
        /// Index of the segment.
        index: usize,
        /// Its start time.
        t0: f64,
        /// Its end time.
        t1: f64,
    },
    /// A segment does not start where the previous one ends.
    #[error("segment {index} starts at {t0} but the previous one ends at {previous_end}; segments must be contiguous")]
    Gap {
        /// Index of the segment.
        index: usize,
        /// Its start time.
        t0: f64,
        /// End time of the previous segment.
        previous_end: f64,
    },
    /// The position jumps between two segments.
    #[error("position jumps from {from} to {to} at t = {t} (segment {index}); motions must be continuous")]
    Jump {
        /// Index of the segment that starts with the jump.
        index: usize,
        /// Time of the jump.
        t: f64,
        /// Position at the end of the previous segment.
        from: f64,
        /// Position at the start of this segment.
        to: f64,
    },
    /// [`AxisMotion::then`]: the leg starts before the motion it follows has ended.
    #[error("the appended motion starts at {start} s, before the motion it follows ends at {end} s; start it at or after the end")]
    StartsBeforeEnd {
        /// Start of the appended leg.
        start: f64,
        /// End of the motion it follows.
        end: f64,
    },
    /// [`AxisMotion::bridged_into`]: the positions differ and there is no time to move between
    /// them.
    #[error("a leg starting at {start} s at {to} cannot follow a motion ending at {end} s at {from}: no time is left to move between them")]
    NoRoomToBridge {
        /// When the leg takes over.
        start: f64,
        /// Where the leg is then.
        to: f64,
        /// When the motion before it ends (or may first move).
        end: f64,
        /// Where that motion ends.
        from: f64,
    },
    /// [`absolute_motions`] got a different number of own motions than the scene has bodies.
    #[error("got {got} own motions for a scene with {bodies} bodies; give one per body (index = BodyId)")]
    BodyCount {
        /// Number of bodies in the scene.
        bodies: usize,
        /// Number of motions given.
        got: usize,
    },
}

/// Evaluates `c0 + c1 τ + c2 τ² + c3 τ³` (Horner).
#[inline]
pub fn poly_value(c: &[f64; 4], tau: f64) -> f64 {
    ((c[3] * tau + c[2]) * tau + c[1]) * tau + c[0]
}

/// First derivative of the cubic with coefficients `c` at `τ`.
#[inline]
pub fn poly_velocity(c: &[f64; 4], tau: f64) -> f64 {
    (3.0 * c[3] * tau + 2.0 * c[2]) * tau + c[1]
}

/// Second derivative of the cubic with coefficients `c` at `τ`.
#[inline]
pub fn poly_acceleration(c: &[f64; 4], tau: f64) -> f64 {
    6.0 * c[3] * tau + 2.0 * c[2]
}

/// Re-expresses a cubic given in `τ` around `τ = d` (Taylor shift): returns `c'` with
/// `p'(σ) = p(σ + d)`. Used to line up segments of different motions on a common local time.
#[inline]
pub fn poly_rebased(c: &[f64; 4], d: f64) -> [f64; 4] {
    if d == 0.0 {
        return *c;
    }
    [
        poly_value(c, d),
        poly_velocity(c, d),
        c[2] + 3.0 * c[3] * d,
        c[3],
    ]
}

/// One polynomial piece of an axis motion, valid for `t0 ≤ t ≤ t1`:
/// `p(τ) = c[0] + c[1] τ + c[2] τ² + c[3] τ³` with `τ = t − t0` (seconds, length units).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    /// Start time (s).
    pub t0: f64,
    /// End time (s), `≥ t0`.
    pub t1: f64,
    /// Coefficients `[c0, c1, c2, c3]` in the local time `τ = t − t0`.
    pub c: [f64; 4],
}

impl Segment {
    /// A segment with the given times and coefficients.
    pub fn new(t0: f64, t1: f64, c: [f64; 4]) -> Segment {
        Segment { t0, t1, c }
    }

    /// A segment that holds `value` from `t0` to `t1`.
    pub fn constant(t0: f64, t1: f64, value: f64) -> Segment {
        Segment::new(t0, t1, [value, 0.0, 0.0, 0.0])
    }

    /// `t1 − t0`.
    #[inline]
    pub fn duration(&self) -> f64 {
        self.t1 - self.t0
    }

    /// Highest power with a non-zero coefficient (0 for a constant).
    pub fn degree(&self) -> usize {
        (1..4).rev().find(|&k| self.c[k] != 0.0).unwrap_or(0)
    }

    /// Position at absolute time `t` (the polynomial is evaluated even outside `[t0, t1]`).
    #[inline]
    pub fn position(&self, t: f64) -> f64 {
        poly_value(&self.c, t - self.t0)
    }

    /// Velocity at absolute time `t`.
    #[inline]
    pub fn velocity(&self, t: f64) -> f64 {
        poly_velocity(&self.c, t - self.t0)
    }

    /// Acceleration at absolute time `t`.
    #[inline]
    pub fn acceleration(&self, t: f64) -> f64 {
        poly_acceleration(&self.c, t - self.t0)
    }

    /// Position at the start.
    #[inline]
    pub fn start_position(&self) -> f64 {
        self.c[0]
    }

    /// Position at the end.
    #[inline]
    pub fn end_position(&self) -> f64 {
        poly_value(&self.c, self.duration())
    }

    /// The same polynomial with its local time origin moved to `t0` (the validity interval is set to
    /// `[t0, t1]`): lines segments of different motions up on common breakpoints.
    pub fn rebased(&self, t0: f64, t1: f64) -> Segment {
        Segment::new(t0, t1, poly_rebased(&self.c, t0 - self.t0))
    }

    /// Exact minimum and maximum of the position over `[a, b]` (absolute times, clamped to the
    /// segment), from the end values and the derivative's roots (closed-form quadratic).
    pub fn range_on(&self, a: f64, b: f64) -> [f64; 2] {
        let ta = (a.max(self.t0) - self.t0).max(0.0);
        let tb = (b.min(self.t1) - self.t0).max(ta);
        let (va, vb) = (poly_value(&self.c, ta), poly_value(&self.c, tb));
        let (mut lo, mut hi) = (va.min(vb), va.max(vb));
        if self.c[2] == 0.0 && self.c[3] == 0.0 {
            return [lo, hi];
        }
        let [r0, r1] = derivative_roots(&self.c);
        for r in [r0, r1].into_iter().flatten() {
            if r > ta && r < tb {
                let v = poly_value(&self.c, r);
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
        [lo, hi]
    }

    fn is_finite(&self) -> bool {
        self.t0.is_finite() && self.t1.is_finite() && self.c.iter().all(|c| c.is_finite())
    }
}

pub use gantry_units::poly::{derivative_roots, quadratic_roots};

/// Where an instant falls relative to an axis motion's segments.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Locus {
    Before,
    In(usize),
    After,
}

/// One axis of a motion: a contiguous, continuous piecewise polynomial of time (degree ≤ 3).
///
/// Invariants (checked by [`AxisMotion::new`] and on deserialisation): at least one segment, finite
/// numbers, `t0 ≤ t1`, each segment starts exactly where the previous ends, and the position does not
/// jump (within [`CONTINUITY_TOLERANCE`]). Before the first segment the value is the first segment's
/// start value; after the last, its end value; velocity and acceleration are 0 there.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "AxisMotionData")]
pub struct AxisMotion {
    segments: Vec<Segment>,
}

/// Unchecked serde mirror of [`AxisMotion`].
#[derive(Deserialize)]
struct AxisMotionData {
    segments: Vec<Segment>,
}

impl TryFrom<AxisMotionData> for AxisMotion {
    type Error = MotionError;
    fn try_from(d: AxisMotionData) -> Result<Self, MotionError> {
        AxisMotion::new(d.segments)
    }
}

impl AxisMotion {
    /// An axis motion from contiguous, continuous segments (see the type's invariants).
    pub fn new(segments: Vec<Segment>) -> Result<AxisMotion, MotionError> {
        if segments.is_empty() {
            return Err(MotionError::Empty);
        }
        for (index, s) in segments.iter().enumerate() {
            check_segment(index, s, index.checked_sub(1).map(|p| &segments[p]))?;
        }
        Ok(AxisMotion { segments })
    }

    /// An axis that holds `value` forever.
    pub fn constant(value: f64) -> AxisMotion {
        AxisMotion {
            segments: vec![Segment::constant(0.0, 0.0, value)],
        }
    }

    /// Appends a segment at the end (it must start where the motion ends, at the same position).
    pub fn push(&mut self, segment: Segment) -> Result<(), MotionError> {
        let index = self.segments.len();
        check_segment(index, &segment, self.segments.last())?;
        self.segments.push(segment);
        Ok(())
    }

    /// The segments, in time order.
    #[inline]
    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }

    /// Start of the first segment.
    #[inline]
    pub fn start_time(&self) -> f64 {
        self.first().t0
    }

    /// End of the last segment; the value is constant afterwards.
    #[inline]
    pub fn end_time(&self) -> f64 {
        self.last().t1
    }

    /// Value before the motion starts.
    pub fn start_position(&self) -> f64 {
        self.first().start_position()
    }

    /// Value after the motion ends.
    pub fn end_position(&self) -> f64 {
        self.last().end_position()
    }

    /// True when every time and coefficient is finite (always, except for a motion made by
    /// [`AxisMotion::constant`] from a NaN or infinite value).
    pub fn is_finite(&self) -> bool {
        self.segments.iter().all(Segment::is_finite)
    }

    /// True when the value never changes (every coefficient but `c0` is zero, or no segment has
    /// positive length).
    #[inline]
    pub fn is_constant(&self) -> bool {
        self.segments
            .iter()
            .all(|s| s.duration() == 0.0 || s.c[1..].iter().all(|&c| c == 0.0))
    }

    #[inline]
    fn first(&self) -> &Segment {
        // Non-empty by construction.
        &self.segments[0]
    }

    #[inline]
    fn last(&self) -> &Segment {
        &self.segments[self.segments.len() - 1]
    }

    #[inline]
    fn locate(&self, t: f64) -> Locus {
        let i = self.segments.partition_point(|s| s.t1 <= t);
        if i == self.segments.len() {
            Locus::After
        } else if t < self.segments[i].t0 {
            Locus::Before
        } else {
            Locus::In(i)
        }
    }

    /// Position at time `t`.
    #[inline]
    pub fn position(&self, t: f64) -> f64 {
        match self.locate(t) {
            Locus::Before => self.start_position(),
            Locus::In(i) => self.segments[i].position(t),
            Locus::After => self.end_position(),
        }
    }

    /// Velocity at time `t` (right-sided at segment boundaries; 0 outside the segments).
    #[inline]
    pub fn velocity(&self, t: f64) -> f64 {
        match self.locate(t) {
            Locus::In(i) => self.segments[i].velocity(t),
            _ => 0.0,
        }
    }

    /// Acceleration at time `t` (right-sided at segment boundaries; 0 outside the segments).
    #[inline]
    pub fn acceleration(&self, t: f64) -> f64 {
        match self.locate(t) {
            Locus::In(i) => self.segments[i].acceleration(t),
            _ => 0.0,
        }
    }

    /// Position, velocity and acceleration at `t` from one segment lookup.
    #[inline]
    pub fn state(&self, t: f64) -> [f64; 3] {
        match self.locate(t) {
            Locus::Before => [self.start_position(), 0.0, 0.0],
            Locus::In(i) => {
                let s = &self.segments[i];
                [s.position(t), s.velocity(t), s.acceleration(t)]
            }
            Locus::After => [self.end_position(), 0.0, 0.0],
        }
    }

    /// The polynomial in force at `t` and the instant it stops being in force: `(segment, until)`.
    /// Outside the segments the segment is a constant over the open-ended part (`until` is the first
    /// segment's start, or `+∞` after the last). Detection walks motions with this.
    #[inline]
    pub fn piece_at(&self, t: f64) -> (Segment, f64) {
        self.piece_of(t, self.locate(t))
    }

    /// [`AxisMotion::piece_at`] for increasing `t`: `hint` remembers the segment index between
    /// calls, so walking a motion from start to end costs O(1) per piece instead of a binary
    /// search (start with `hint = 0`; any value is safe).
    #[inline]
    pub fn piece_at_hinted(&self, t: f64, hint: &mut usize) -> (Segment, f64) {
        self.piece_of(t, self.locate_hinted(t, hint))
    }

    /// The piece in force at `t`, found at `locus`, with the instant it stops being in force.
    #[inline]
    fn piece_of(&self, t: f64, locus: Locus) -> (Segment, f64) {
        match locus {
            Locus::Before => {
                let t0 = self.start_time();
                (Segment::constant(t, t0, self.start_position()), t0)
            }
            Locus::In(i) => (self.segments[i], self.segments[i].t1),
            Locus::After => (
                Segment::constant(t, f64::INFINITY, self.end_position()),
                f64::INFINITY,
            ),
        }
    }

    /// The coefficients in force at `t`, re-expressed in `τ = t' − t` (Taylor shift), and the instant
    /// they stop being in force; `hint` as in [`AxisMotion::piece_at_hinted`]. The inner loop of
    /// detection.
    #[inline]
    pub fn coefficients_at(&self, t: f64, hint: &mut usize) -> ([f64; 4], f64) {
        match self.locate_hinted(t, hint) {
            Locus::Before => ([self.start_position(), 0.0, 0.0, 0.0], self.start_time()),
            Locus::In(i) => {
                let s = &self.segments[i];
                (poly_rebased(&s.c, t - s.t0), s.t1)
            }
            Locus::After => ([self.end_position(), 0.0, 0.0, 0.0], f64::INFINITY),
        }
    }

    #[inline]
    fn locate_hinted(&self, t: f64, hint: &mut usize) -> Locus {
        let segs = &self.segments;
        let mut i = (*hint).min(segs.len());
        if i > 0 && segs[i - 1].t1 > t {
            i = segs.partition_point(|s| s.t1 <= t);
        } else {
            let mut steps = 0;
            while i < segs.len() && segs[i].t1 <= t {
                i += 1;
                steps += 1;
                if steps == 8 {
                    i = segs.partition_point(|s| s.t1 <= t);
                    break;
                }
            }
        }
        *hint = i;
        if i == segs.len() {
            Locus::After
        } else if t < segs[i].t0 {
            Locus::Before
        } else {
            Locus::In(i)
        }
    }

    /// Exact minimum and maximum position over `[a, b]` (`a` may be `−∞`, `b` `+∞`).
    pub fn range_on(&self, a: f64, b: f64) -> [f64; 2] {
        let (first, last) = (self.first(), self.last());
        let mut r = [f64::INFINITY, f64::NEG_INFINITY];
        let mut add = |lo: f64, hi: f64| {
            r[0] = r[0].min(lo);
            r[1] = r[1].max(hi);
        };
        if a < first.t0 {
            let v = self.start_position();
            add(v, v);
        }
        if b > last.t1 {
            let v = self.end_position();
            add(v, v);
        }
        let i0 = if a <= first.t0 {
            0
        } else {
            self.segments.partition_point(|s| s.t1 < a)
        };
        for s in &self.segments[i0..] {
            if s.t0 > b {
                break;
            }
            let [lo, hi] = s.range_on(a, b);
            add(lo, hi);
        }
        if r[0] > r[1] {
            let v = self.position(a);
            r = [v, v];
        }
        r
    }

    /// Exact minimum and maximum position over all time.
    pub fn range(&self) -> [f64; 2] {
        self.range_on(self.start_time(), self.end_time())
    }

    /// The motion up to `t` and nothing after: segments that begin after `t` are dropped and the
    /// one in force at `t` ends there (the value then holds, as after every motion). This is what
    /// is left of a committed motion when its axis is stopped at `t`; the braking that follows is
    /// appended with [`AxisMotion::push`]. A motion that has not begun at `t` keeps its start value.
    ///
    /// ```
    /// use gantry_geometry::motion::{AxisMotion, Segment};
    /// // 0 → 100 mm at 100 mm/s over [1, 2] s, cut at 1.5 s: it ends at 50 mm at 1.5 s.
    /// let m = AxisMotion::new(vec![
    ///     Segment::constant(0.0, 1.0, 0.0),
    ///     Segment::new(1.0, 2.0, [0.0, 100.0, 0.0, 0.0]),
    /// ])
    /// .unwrap();
    /// let cut = m.until(1.5);
    /// assert_eq!(cut.end_time(), 1.5);
    /// assert!((cut.end_position() - 50.0).abs() < 1e-12);
    /// assert_eq!(m.until(0.5).end_position(), 0.0);
    /// ```
    pub fn until(&self, t: f64) -> AxisMotion {
        let segments = self.segments_before(t);
        if segments.is_empty() {
            return AxisMotion {
                segments: vec![Segment::constant(t, t, self.start_position())],
            };
        }
        AxisMotion { segments }
    }

    /// The same motion from the piece running at `t` on: the pieces that end before `t` are left
    /// out, the others kept unchanged, so position, velocity and acceleration at every instant
    /// `≥ t` are exactly those of `self` (before the first kept piece it holds that piece's start,
    /// as any motion does before its start). For looking at a window of a long history without
    /// copying all of it (the planner's brake-safe following checks, issue 14).
    ///
    /// ```
    /// use gantry_geometry::motion::{AxisMotion, Segment};
    /// let m = AxisMotion::new(vec![
    ///     Segment::new(0.0, 1.0, [0.0, 0.0, 0.0, 0.0]),
    ///     Segment::new(1.0, 2.0, [0.0, 100.0, 0.0, 0.0]),
    ///     Segment::new(2.0, 3.0, [100.0, 0.0, 0.0, 0.0]),
    /// ])
    /// .unwrap();
    /// let tail = m.since(1.5);
    /// assert_eq!(tail.segments().len(), 2);
    /// for t in [1.5, 1.75, 2.0, 2.5, 3.0, 4.0] {
    ///     assert_eq!(tail.position(t), m.position(t));
    ///     assert_eq!(tail.velocity(t), m.velocity(t));
    /// }
    /// assert_eq!(m.since(9.0).segments().len(), 1);
    /// ```
    pub fn since(&self, t: f64) -> AxisMotion {
        let k = self
            .segments
            .partition_point(|s| s.t1 < t)
            .min(self.segments.len().saturating_sub(1));
        AxisMotion {
            segments: self.segments[k..].to_vec(),
        }
    }

    /// The pieces of the motion that run at some instant of `[t0, t1]`, unchanged: on that window
    /// position, velocity and acceleration are exactly those of `self` (outside it, anything), and
    /// sums built from windows ([`plus`](Self::plus), [`minus`](Self::minus)) have there exactly
    /// the pieces the whole motions' sums have — the same breakpoints, the same polynomials. For
    /// detection queries on a window of a long history (a tipped channel's box, issue 14).
    ///
    /// ```
    /// use gantry_geometry::motion::{AxisMotion, Segment};
    /// let m = AxisMotion::new(vec![
    ///     Segment::new(0.0, 1.0, [0.0, 0.0, 0.0, 0.0]),
    ///     Segment::new(1.0, 2.0, [0.0, 100.0, 0.0, 0.0]),
    ///     Segment::new(2.0, 3.0, [100.0, 0.0, 0.0, 0.0]),
    /// ])
    /// .unwrap();
    /// let w = m.window(1.2, 1.8);
    /// assert_eq!(w.segments().len(), 1);
    /// assert_eq!(w.position(1.5), m.position(1.5));
    /// ```
    pub fn window(&self, t0: f64, t1: f64) -> AxisMotion {
        let n = self.segments.len();
        let first = self.segments.partition_point(|s| s.t1 < t0).min(n - 1);
        let last = self
            .segments
            .partition_point(|s| s.t0 <= t1)
            .clamp(first + 1, n);
        AxisMotion {
            segments: self.segments[first..last].to_vec(),
        }
    }

    /// The segments that begin before `t`, the one running at `t` ended there (shared by
    /// [`until`](Self::until) and [`cut_at`](Self::cut_at), which differ in what follows).
    pub(crate) fn segments_before(&self, t: f64) -> Vec<Segment> {
        self.segments
            .iter()
            .filter(|s| s.t0 < t)
            .map(|s| {
                if s.t1 > t {
                    Segment::new(s.t0, t, s.c)
                } else {
                    *s
                }
            })
            .collect()
    }

    /// The same motion `dt` seconds later.
    pub fn shifted(&self, dt: f64) -> AxisMotion {
        AxisMotion {
            segments: self
                .segments
                .iter()
                .map(|s| Segment::new(s.t0 + dt, s.t1 + dt, s.c))
                .collect(),
        }
    }

    /// The motion with `offset` added to every position (e.g. a mount).
    pub fn offset(&self, offset: f64) -> AxisMotion {
        AxisMotion {
            segments: self
                .segments
                .iter()
                .map(|s| {
                    let mut c = s.c;
                    c[0] += offset;
                    Segment::new(s.t0, s.t1, c)
                })
                .collect(),
        }
    }

    /// The motion with every position multiplied by `factor` (`-1` mirrors it).
    pub fn scaled(&self, factor: f64) -> AxisMotion {
        AxisMotion {
            segments: self
                .segments
                .iter()
                .map(|s| Segment::new(s.t0, s.t1, s.c.map(|c| c * factor)))
                .collect(),
        }
    }

    /// Pointwise sum `self(t) + other(t)`, with the union of both breakpoints. Composes a child's own
    /// motion with its parent's (§2.4.3: "all gradients and offsets of the parent's formula can be
    /// added up").
    pub fn plus(&self, other: &AxisMotion) -> AxisMotion {
        self.combine(other, 1.0)
    }

    /// Pointwise difference `self(t) − other(t)`: the relative motion of two bodies on one axis.
    pub fn minus(&self, other: &AxisMotion) -> AxisMotion {
        self.combine(other, -1.0)
    }

    /// The segments of `self + sign·other` that begin at or after `t`, as [`AxisMotion::plus`] /
    /// [`AxisMotion::minus`] build them — the same pieces, computed from the same polynomials —
    /// when `t` is one of its breakpoints; `None` when it is not (or nothing begins there).
    fn combine_from(&self, other: &AxisMotion, sign: f64, t: f64) -> Option<Vec<Segment>> {
        let tail = |m: &AxisMotion| {
            let i = m.segments.partition_point(|s| s.t1 < t);
            m.segments[i..].to_vec()
        };
        let mut cuts: Vec<f64> = tail(self)
            .iter()
            .chain(tail(other).iter())
            .filter(|s| s.t1 > s.t0)
            .flat_map(|s| [s.t0, s.t1])
            .filter(|c| *c >= t)
            .collect();
        cuts.sort_by(f64::total_cmp);
        cuts.dedup();
        if cuts.first() != Some(&t) || cuts.len() < 2 {
            return None;
        }
        Some(
            cuts.windows(2)
                .map(|w| {
                    let (t0, t1) = (w[0], w[1]);
                    let a = self.piece_at(t0).0.rebased(t0, t1);
                    let b = other.piece_at(t0).0.rebased(t0, t1);
                    Segment::new(t0, t1, std::array::from_fn(|k| a.c[k] + sign * b.c[k]))
                })
                .collect(),
        )
    }

    /// When `other` first differs from `self`: the start of the first segment in which they differ
    /// (`None` when they are equal).
    pub fn first_difference(&self, other: &AxisMotion) -> Option<f64> {
        let (a, b) = (&self.segments, &other.segments);
        let k = a.iter().zip(b).position(|(x, y)| x != y);
        match k {
            Some(k) => Some(a[k].t0.min(b[k].t0)),
            None if a.len() == b.len() => None,
            None => {
                let k = a.len().min(b.len());
                Some(a.get(k).or(b.get(k)).map_or(f64::NEG_INFINITY, |s| s.t0))
            }
        }
    }

    fn combine(&self, other: &AxisMotion, sign: f64) -> AxisMotion {
        let mut cuts: Vec<f64> = self
            .segments
            .iter()
            .chain(other.segments.iter())
            .filter(|s| s.t1 > s.t0)
            .flat_map(|s| [s.t0, s.t1])
            .collect();
        let at = |t: f64| self.position(t) + sign * other.position(t);
        if cuts.is_empty() {
            return AxisMotion::constant(at(self.start_time()));
        }
        cuts.sort_by(f64::total_cmp);
        cuts.dedup();
        let mut segments = Vec::with_capacity(cuts.len().saturating_sub(1).max(1));
        for w in cuts.windows(2) {
            let (t0, t1) = (w[0], w[1]);
            let a = self.piece_at(t0).0.rebased(t0, t1);
            let b = other.piece_at(t0).0.rebased(t0, t1);
            let c = std::array::from_fn(|k| a.c[k] + sign * b.c[k]);
            segments.push(Segment::new(t0, t1, c));
        }
        if segments.is_empty() {
            // A single cut: every segment of positive length collapsed onto one instant cannot happen,
            // but keep the invariant without panicking.
            return AxisMotion::constant(at(cuts[0]));
        }
        AxisMotion { segments }
    }
}

fn check_segment(index: usize, s: &Segment, previous: Option<&Segment>) -> Result<(), MotionError> {
    if !s.is_finite() {
        return Err(MotionError::NotFinite { index });
    }
    if s.t1 < s.t0 {
        return Err(MotionError::Reversed {
            index,
            t0: s.t0,
            t1: s.t1,
        });
    }
    if let Some(p) = previous {
        if s.t0 != p.t1 {
            return Err(MotionError::Gap {
                index,
                t0: s.t0,
                previous_end: p.t1,
            });
        }
        let (from, to) = (p.end_position(), s.start_position());
        if (from - to).abs() > CONTINUITY_TOLERANCE * (1.0 + from.abs() + to.abs()) {
            return Err(MotionError::Jump {
                index,
                t: s.t0,
                from,
                to,
            });
        }
    }
    Ok(())
}

/// How a body's box changes over time (dynamic dimension, Fig. A.6): offsets added to the minimum
/// and maximum corner of its shape, per axis (index = [`crate::Axis::index`]). Constant zero offsets
/// mean the static shape.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DimensionMotion {
    /// Offset of the box's minimum corner, per axis.
    pub min: [AxisMotion; 3],
    /// Offset of the box's maximum corner, per axis.
    pub max: [AxisMotion; 3],
}

impl DimensionMotion {
    /// No change: all offsets zero.
    pub fn none() -> DimensionMotion {
        DimensionMotion {
            min: std::array::from_fn(|_| AxisMotion::constant(0.0)),
            max: std::array::from_fn(|_| AxisMotion::constant(0.0)),
        }
    }

    /// The same change `dt` seconds later.
    pub fn shifted(&self, dt: f64) -> DimensionMotion {
        DimensionMotion {
            min: std::array::from_fn(|i| self.min[i].shifted(dt)),
            max: std::array::from_fn(|i| self.max[i].shifted(dt)),
        }
    }

    /// `b` with its corners offset as this change has them at `t`.
    pub fn resized(&self, mut b: Aabb, t: f64) -> Aabb {
        for i in 0..3 {
            b.min[i] += self.min[i].position(t);
            b.max[i] += self.max[i].position(t);
        }
        b
    }

    /// When the box stops changing size (`−∞` if it never does): the offsets are constant
    /// afterwards.
    pub fn change_end(&self) -> f64 {
        self.min
            .iter()
            .chain(self.max.iter())
            .filter(|m| !m.is_constant())
            .map(AxisMotion::end_time)
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

/// A body's motion: per axis (index = [`crate::Axis::index`]) the position of its origin, and
/// optionally how its box changes.
///
/// Used both for a body's *own* axis values (relative to its mount on the parent) and for its
/// *absolute* origin; [`BodyMotion::compose`] turns the first into the second.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BodyMotion {
    /// Position per axis.
    pub axes: [AxisMotion; 3],
    /// Time-dependent box corners; `None` keeps the shape fixed (the common case, and faster).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dimension: Option<DimensionMotion>,
}

impl BodyMotion {
    /// True when every axis (and dimension) motion is finite; see [`AxisMotion::is_finite`].
    pub fn is_finite(&self) -> bool {
        self.all_axes().all(AxisMotion::is_finite)
    }

    /// A body resting at `position` forever.
    pub fn stationary(position: [f64; 3]) -> BodyMotion {
        BodyMotion {
            axes: position.map(AxisMotion::constant),
            dimension: None,
        }
    }

    /// A motion from three axis motions with a fixed shape.
    pub fn from_axes(axes: [AxisMotion; 3]) -> BodyMotion {
        BodyMotion {
            axes,
            dimension: None,
        }
    }

    /// The same motion with a time-dependent box.
    pub fn with_dimension(mut self, dimension: DimensionMotion) -> BodyMotion {
        self.dimension = Some(dimension);
        self
    }

    /// Position at `t`.
    pub fn position(&self, t: f64) -> [f64; 3] {
        std::array::from_fn(|i| self.axes[i].position(t))
    }

    /// Velocity at `t`.
    pub fn velocity(&self, t: f64) -> [f64; 3] {
        std::array::from_fn(|i| self.axes[i].velocity(t))
    }

    /// Acceleration at `t`.
    pub fn acceleration(&self, t: f64) -> [f64; 3] {
        std::array::from_fn(|i| self.axes[i].acceleration(t))
    }

    /// Earliest segment start over the axes (and dimensions).
    pub fn start_time(&self) -> f64 {
        self.all_axes()
            .map(AxisMotion::start_time)
            .fold(f64::INFINITY, f64::min)
    }

    /// Latest segment end over the axes (and dimensions); everything is constant afterwards.
    pub fn end_time(&self) -> f64 {
        self.all_axes()
            .map(AxisMotion::end_time)
            .fold(f64::NEG_INFINITY, f64::max)
    }

    fn all_axes(&self) -> impl Iterator<Item = &AxisMotion> {
        self.axes.iter().chain(
            self.dimension
                .iter()
                .flat_map(|d| d.min.iter().chain(d.max.iter())),
        )
    }

    /// The box of a body with this (absolute) motion at `t`: `shape` moved to the origin, corners
    /// offset by the dimension motion, grown by `clearance` (§2.4.6).
    pub fn volume_at(&self, shape: &Aabb, clearance: f64, t: f64) -> Aabb {
        let b = shape.translated(self.position(t));
        let b = self.dimension.as_ref().map_or(b, |d| d.resized(b, t));
        b.inflated(clearance)
    }

    /// The same motion `dt` seconds later (e.g. waiting for another arm).
    pub fn shifted(&self, dt: f64) -> BodyMotion {
        BodyMotion {
            axes: std::array::from_fn(|i| self.axes[i].shifted(dt)),
            dimension: self.dimension.as_ref().map(|d| d.shifted(dt)),
        }
    }

    /// The motion moved by a constant `offset`.
    pub fn offset(&self, offset: [f64; 3]) -> BodyMotion {
        BodyMotion {
            axes: std::array::from_fn(|i| self.axes[i].offset(offset[i])),
            dimension: self.dimension.clone(),
        }
    }

    /// Per axis, when `other` first differs from `self` (`+∞`: not at all; every axis `−∞` when
    /// their box changes differ, which callers treat as a change from the start).
    pub fn first_difference(&self, other: &BodyMotion) -> [f64; 3] {
        if self.dimension != other.dimension {
            return [f64::NEG_INFINITY; 3];
        }
        std::array::from_fn(|i| {
            self.axes[i]
                .first_difference(&other.axes[i])
                .unwrap_or(f64::INFINITY)
        })
    }

    /// [`BodyMotion::compose`] of a child whose own and parent motions changed, on axis `i`, only
    /// from `since[i]` on (`+∞`: not at all): `before` is the child's absolute motion composed
    /// from the earlier ones; on each axis its segments up to `since[i]` are kept and only the rest
    /// is composed — segment for segment what `compose` gives (same pieces from the same
    /// polynomials) when the motions agree before `since[i]` and it is a breakpoint of both
    /// `before` and the new composition. `None` when that cannot be seen to hold (then compose in
    /// full). A commit that replaces the end of a motion is this case: the history before it is
    /// not composed again.
    pub fn compose_from(
        before: &BodyMotion,
        parent: &BodyMotion,
        mount: [f64; 3],
        own: &BodyMotion,
        since: [f64; 3],
    ) -> Option<BodyMotion> {
        let mut axes: [Option<AxisMotion>; 3] = [None, None, None];
        for i in 0..3 {
            let t = since[i];
            // Nothing on this axis changed: it is what it was (an axis that never moves, the
            // common case for most of a body's axes).
            if t == f64::INFINITY {
                axes[i] = Some(before.axes[i].clone());
                continue;
            }
            if !t.is_finite() {
                return None;
            }
            // Nothing of positive length before `t` now: the composition begins at `t`, all of it
            // composed anew (a first move from rest).
            let starts_by =
                |m: &AxisMotion| m.segments.iter().filter(|s| s.t1 > s.t0).all(|s| s.t0 >= t);
            let kept: Vec<Segment> = if starts_by(&parent.axes[i]) && starts_by(&own.axes[i]) {
                Vec::new()
            } else {
                let kept: Vec<Segment> = before.axes[i]
                    .segments
                    .iter()
                    .take_while(|s| s.t1 <= t)
                    .copied()
                    .collect();
                if kept.last().is_none_or(|s| s.t1 != t) || kept.iter().any(|s| s.t1 <= s.t0) {
                    return None;
                }
                kept
            };
            let rest = parent.axes[i].combine_from(&own.axes[i], 1.0, t)?;
            let mut segments = kept;
            segments.extend(rest.into_iter().map(|s| {
                let mut c = s.c;
                c[0] += mount[i];
                Segment::new(s.t0, s.t1, c)
            }));
            axes[i] = Some(AxisMotion { segments });
        }
        let [Some(x), Some(y), Some(z)] = axes else {
            return None;
        };
        Some(BodyMotion {
            axes: [x, y, z],
            dimension: own.dimension.clone(),
        })
    }

    /// A child's absolute motion from its parent's absolute motion (`None` = the deck frame), its
    /// mount and its own axis motion (§2.4.3). The box changes are the child's own.
    pub fn compose(parent: Option<&BodyMotion>, mount: [f64; 3], own: &BodyMotion) -> BodyMotion {
        BodyMotion {
            axes: std::array::from_fn(|i| match parent {
                Some(p) => p.axes[i].plus(&own.axes[i]).offset(mount[i]),
                None => own.axes[i].offset(mount[i]),
            }),
            dimension: own.dimension.clone(),
        }
    }
}

/// Absolute motions of every body of `scene` from their own axis motions (index = [`crate::BodyId`]),
/// in one forward pass (bodies are stored parents-first). The own motions may be held by value or
/// shared (`&[Arc<BodyMotion>]`, as a planner's timeline keeps them).
pub fn absolute_motions<M: std::borrow::Borrow<BodyMotion>>(
    scene: &Scene,
    own: &[M],
) -> Result<Vec<BodyMotion>, MotionError> {
    if own.len() != scene.bodies.len() {
        return Err(MotionError::BodyCount {
            bodies: scene.bodies.len(),
            got: own.len(),
        });
    }
    let mut out: Vec<BodyMotion> = Vec::with_capacity(own.len());
    for (i, body) in scene.bodies.iter().enumerate() {
        let parent = body.parent.map(|p| p.index()).filter(|&p| p < i);
        let m = BodyMotion::compose(parent.map(|p| &out[p]), body.mount, own[i].borrow());
        out.push(m);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp() -> AxisMotion {
        // 0 → 1 accelerating at 2 on [0, 1], cruise at 2 on [1, 2], rest at 3 afterwards.
        AxisMotion::new(vec![
            Segment::new(0.0, 1.0, [0.0, 0.0, 1.0, 0.0]),
            Segment::new(1.0, 2.0, [1.0, 2.0, 0.0, 0.0]),
        ])
        .unwrap()
    }

    #[test]
    fn evaluation_is_constant_outside_and_right_sided_at_breaks() {
        let m = ramp();
        assert_eq!(m.position(-5.0), 0.0);
        assert_eq!(m.velocity(-5.0), 0.0);
        assert_eq!(m.position(0.5), 0.25);
        assert_eq!(m.velocity(0.5), 1.0);
        assert_eq!(m.acceleration(0.5), 2.0);
        assert_eq!(m.velocity(1.0), 2.0);
        assert_eq!(m.acceleration(1.0), 0.0);
        assert_eq!(m.position(1.5), 2.0);
        assert_eq!(m.position(2.0), 3.0);
        assert_eq!(m.position(10.0), 3.0);
        assert_eq!(m.velocity(10.0), 0.0);
    }

    #[test]
    fn invalid_segments_are_rejected_with_what_is_wrong() {
        assert_eq!(AxisMotion::new(vec![]), Err(MotionError::Empty));
        let e = AxisMotion::new(vec![
            Segment::new(0.0, 1.0, [0.0; 4]),
            Segment::new(1.5, 2.0, [0.0; 4]),
        ]);
        assert!(matches!(e, Err(MotionError::Gap { index: 1, .. })));
        let e = AxisMotion::new(vec![
            Segment::new(0.0, 1.0, [0.0, 1.0, 0.0, 0.0]),
            Segment::new(1.0, 2.0, [0.0; 4]),
        ]);
        assert!(matches!(e, Err(MotionError::Jump { index: 1, .. })));
        let e = AxisMotion::new(vec![Segment::new(1.0, 0.0, [0.0; 4])]);
        assert!(matches!(e, Err(MotionError::Reversed { .. })));
        let e = AxisMotion::new(vec![Segment::new(0.0, 1.0, [f64::NAN, 0.0, 0.0, 0.0])]);
        assert!(matches!(e, Err(MotionError::NotFinite { index: 0 })));
        let text = "segments = [{ t0 = 0.0, t1 = 1.0, c = [0.0, 1.0, 0.0, 0.0] }, { t0 = 2.0, t1 = 3.0, c = [1.0, 0.0, 0.0, 0.0] }]";
        assert!(toml::from_str::<AxisMotion>(text).is_err());
    }

    #[test]
    fn serde_round_trip_keeps_the_report_shape() {
        let m = ramp();
        let text = toml::to_string(&m).unwrap();
        let value: toml::Value = toml::from_str(&text).unwrap();
        let first = &value["segments"][0];
        assert_eq!(first["t0"].as_float(), Some(0.0));
        assert_eq!(first["t1"].as_float(), Some(1.0));
        assert_eq!(first["c"][2].as_float(), Some(1.0));
        assert_eq!(toml::from_str::<AxisMotion>(&text).unwrap(), m);
    }

    #[test]
    fn sum_and_difference_agree_with_pointwise_evaluation() {
        let a = ramp();
        let b = AxisMotion::new(vec![
            Segment::new(0.5, 1.7, [4.0, -1.0, 0.3, 0.2]),
            Segment::new(
                1.7,
                3.0,
                [4.0 - 1.2 + 0.3 * 1.44 + 0.2 * 1.728, 0.0, 0.0, 0.0],
            ),
        ])
        .unwrap();
        let s = a.plus(&b);
        let d = a.minus(&b);
        for k in -10..=40 {
            let t = k as f64 * 0.1;
            assert!(
                (s.position(t) - (a.position(t) + b.position(t))).abs() < 1e-12,
                "t={t}"
            );
            assert!(
                (d.position(t) - (a.position(t) - b.position(t))).abs() < 1e-12,
                "t={t}"
            );
            assert!(
                (s.velocity(t) - (a.velocity(t) + b.velocity(t))).abs() < 1e-12,
                "t={t}"
            );
        }
        assert_eq!(s.start_time(), 0.0);
        assert_eq!(s.end_time(), 3.0);
    }

    #[test]
    fn hinted_lookup_matches_binary_search() {
        let m = AxisMotion::new(
            (0..30)
                .map(|k| {
                    Segment::new(
                        k as f64 * 0.5,
                        (k + 1) as f64 * 0.5,
                        [k as f64, 2.0, 0.0, 0.0],
                    )
                })
                .collect(),
        )
        .unwrap();
        let mut hint = 0;
        for k in -10..200 {
            let t = k as f64 * 0.09;
            assert_eq!(m.piece_at_hinted(t, &mut hint), m.piece_at(t), "t = {t}");
        }
        // Going backwards or starting from a stale hint is still right.
        for t in [14.0, 3.2, -1.0, 20.0, 0.0] {
            assert_eq!(m.piece_at_hinted(t, &mut hint), m.piece_at(t), "t = {t}");
            let (c, until) = m.coefficients_at(t, &mut hint);
            let (seg, u) = m.piece_at(t);
            assert_eq!(until, u);
            for tau in [0.0, 0.1, 0.3] {
                assert!((poly_value(&c, tau) - seg.position(t + tau)).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn shift_offset_scale() {
        let m = ramp();
        let s = m.shifted(2.0).offset(10.0).scaled(-1.0);
        for k in 0..50 {
            let t = k as f64 * 0.1;
            assert!((s.position(t + 2.0) + (m.position(t) + 10.0)).abs() < 1e-12);
        }
    }

    #[test]
    fn range_matches_dense_sampling() {
        let m = AxisMotion::new(vec![Segment::new(0.0, 2.0, [0.0, 3.0, -4.0, 1.0])]).unwrap();
        let [lo, hi] = m.range_on(0.0, 2.0);
        let (mut slo, mut shi) = (f64::INFINITY, f64::NEG_INFINITY);
        for k in 0..=200_000 {
            let v = m.position(k as f64 * 1e-5);
            slo = slo.min(v);
            shi = shi.max(v);
        }
        assert!(lo <= slo + 1e-12 && (lo - slo).abs() < 1e-8);
        assert!(hi >= shi - 1e-12 && (hi - shi).abs() < 1e-8);
        // Several segments, windows cutting them and reaching into the constant tails.
        let m = AxisMotion::new(vec![
            Segment::new(0.0, 1.0, [0.0, 2.0, -3.0, 0.0]),
            Segment::new(1.0, 2.5, [-1.0, -4.0, 0.0, 2.0]),
        ])
        .unwrap();
        for (a, b) in [
            (0.5, 1.5),
            (-1.0, 0.3),
            (1.7, f64::INFINITY),
            (0.2, 0.2),
            (-5.0, 9.0),
        ] {
            let [lo, hi] = m.range_on(a, b);
            let (from, to) = (a.max(-1.0), b.min(3.0));
            let (mut slo, mut shi) = (f64::INFINITY, f64::NEG_INFINITY);
            for k in 0..=100_000 {
                let v = m.position(from + (to - from) * k as f64 / 100_000.0);
                slo = slo.min(v);
                shi = shi.max(v);
            }
            assert!(
                (lo - slo).abs() < 1e-6 && lo <= slo + 1e-12,
                "[{a}, {b}]: {lo} vs {slo}"
            );
            assert!(
                (hi - shi).abs() < 1e-6 && hi >= shi - 1e-12,
                "[{a}, {b}]: {hi} vs {shi}"
            );
        }
    }

    #[test]
    fn composition_along_a_chain() {
        use crate::{AxisLimits, Body, BodyId, Scene};
        let lim = AxisLimits {
            range: [0.0, 100.0],
            v_max: 10.0,
            a_max: 10.0,
        };
        let body = |id: &str, parent: Option<BodyId>, mount: [f64; 3]| Body {
            id: id.into(),
            parent,
            mount,
            shape: Aabb::from_corners([0.0; 3], [1.0; 3]),
            clearance: 0.0,
            axes: [Some(lim), Some(lim), Some(lim)],
            home: [0.0; 3],
            gripper: false,
            channel: false,
            tip_grid: None,
            max_spacing: None,
            merged_range: [[0.0; 2]; 3],
        };
        let scene = Scene {
            name: "chain".into(),
            deck: Aabb::from_corners([0.0; 3], [1000.0; 3]),
            objects: vec![],
            bodies: vec![
                body("arm", None, [10.0, 0.0, 0.0]),
                body("channel", Some(BodyId(0)), [0.0, 5.0, 50.0]),
            ],
        };
        let arm =
            BodyMotion::from_axes([ramp(), AxisMotion::constant(1.0), AxisMotion::constant(0.0)]);
        let channel = BodyMotion::from_axes([
            AxisMotion::constant(0.0),
            AxisMotion::constant(2.0),
            ramp().shifted(0.5).scaled(-1.0),
        ]);
        let abs = absolute_motions(&scene, &[arm.clone(), channel.clone()]).unwrap();
        for k in 0..40 {
            let t = k as f64 * 0.1;
            let p = abs[1].position(t);
            assert!((p[0] - (10.0 + arm.axes[0].position(t))).abs() < 1e-12);
            assert!((p[1] - 8.0).abs() < 1e-12);
            assert!((p[2] - (50.0 - ramp().position(t - 0.5))).abs() < 1e-12);
        }
        assert!(matches!(
            absolute_motions(&scene, &[arm]),
            Err(MotionError::BodyCount { bodies: 2, got: 1 })
        ));
    }
}
