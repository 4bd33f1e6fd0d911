//! Motion algebra: joining a new leg onto a committed motion, bridging into a leg from a motion
//! whose end is not known to the leg, holding until an instant, and cutting a motion off.
//!
//! A planner builds every committed motion out of these: a body's timeline is its committed
//! motion followed by each new leg, a stopped body is its motion cut at the stop. Each operation
//! keeps the [`AxisMotion`] invariants (contiguous, continuous segments) or says why it cannot.

use super::{AxisMotion, BodyMotion, MotionError, Segment};

/// How far (s) a leg may start before the motion it follows ends and still be joined, moved to
/// that end: routes are searched on integer nanoseconds, so a leg planned from an exact end can
/// start up to a nanosecond early; a microsecond covers that rounding with room to spare and is
/// far below any real overlap.
pub const JOIN_TOLERANCE: f64 = 1e-6;

impl Segment {
    /// Whether the segment moves: it lasts and its position is not constant (a hold has only a
    /// constant term).
    #[inline]
    pub fn moves(&self) -> bool {
        self.duration() > 0.0 && self.c[1..].iter().any(|&c| c != 0.0)
    }
}

/// Whether any segment of `m` has a non-constant term (even one of zero length).
fn has_terms(m: &AxisMotion) -> bool {
    m.segments()
        .iter()
        .any(|s| s.c[1] != 0.0 || s.c[2] != 0.0 || s.c[3] != 0.0)
}

/// The segments of `m` that carry information: none for a constant motion (its value is all it
/// says), all of them otherwise.
fn timed_segments(m: &AxisMotion) -> Vec<Segment> {
    if m.is_constant() {
        Vec::new()
    } else {
        m.segments().to_vec()
    }
}

impl AxisMotion {
    /// This motion followed by `leg`: its segments, a hold at its end position until the leg
    /// starts, then the leg's segments. A constant motion contributes only its value, which the
    /// leg must start from. A leg starting less than [`JOIN_TOLERANCE`] before this motion ends
    /// is moved to that end.
    ///
    /// ```
    /// use gantry_geometry::motion::{AxisMotion, Segment};
    /// // At 10 until 1 s, then 10 → 20 over [2, 3] s: the gap [1, 2] s becomes a hold at 10.
    /// let committed = AxisMotion::new(vec![Segment::new(0.0, 1.0, [0.0, 10.0, 0.0, 0.0])]).unwrap();
    /// let leg = AxisMotion::new(vec![Segment::new(2.0, 3.0, [10.0, 10.0, 0.0, 0.0])]).unwrap();
    /// let joined = committed.then(&leg).unwrap();
    /// assert_eq!(joined.segments().len(), 3);
    /// assert_eq!(joined.position(1.5), 10.0);
    /// assert_eq!(joined.position(2.5), 15.0);
    /// ```
    pub fn then(&self, leg: &AxisMotion) -> Result<AxisMotion, MotionError> {
        let mut segments = timed_segments(self);
        let end = if segments.is_empty() {
            leg.start_time()
        } else {
            self.end_time()
        };
        let early = end - leg.start_time();
        let leg = if early > 0.0 && early <= JOIN_TOLERANCE {
            leg.shifted(early)
        } else {
            leg.clone()
        };
        let start = leg.start_time();
        if end > start + 1e-12 {
            return Err(MotionError::StartsBeforeEnd { start, end });
        }
        if !segments.is_empty() && start > end {
            segments.push(Segment::constant(end, start, self.end_position()));
        }
        segments.extend(leg.segments().iter().copied());
        AxisMotion::new(segments)
    }

    /// This motion, then a hold at its end position until `t`, so that it ends at `t` (a constant
    /// motion is held from 0 s). `t` before the end gives a zero-length or reversed hold, which
    /// [`AxisMotion::new`] refuses.
    pub fn held_until(&self, t: f64) -> Result<AxisMotion, MotionError> {
        let mut segments = timed_segments(self);
        let end = segments.last().map_or(0.0, |s| s.t1);
        segments.push(Segment::constant(end, t, self.end_position()));
        AxisMotion::new(segments)
    }

    /// This motion running into `leg` from `start` on, for a leg planned without this motion's
    /// end in view: this motion as it is, then — when the leg starts elsewhere — a linear move
    /// from this motion's end position to where the leg is at `start`, beginning when this motion
    /// ends (no earlier than `not_before`), then the leg from `start` on.
    ///
    /// What the bridge does before `start` is not the leg's business (a caller checks only from
    /// `start`), but it keeps the result continuous and never moves before `not_before` — e.g. the
    /// last take or release of a carried object, which the bridge must not drag along.
    /// [`MotionError::NoRoomToBridge`] when the positions differ and there is no time left to
    /// move between them.
    ///
    /// ```
    /// use gantry_geometry::motion::{AxisMotion, Segment};
    /// // Parked at 0; a leg that holds 50 from 2 s on: bridged by a ramp 0 → 50 over [0, 2] s.
    /// let parked = AxisMotion::constant(0.0);
    /// let leg = AxisMotion::new(vec![Segment::constant(2.0, 3.0, 50.0)]).unwrap();
    /// let m = parked.bridged_into(2.0, &leg, 0.0).unwrap();
    /// assert_eq!(m.position(1.0), 25.0);
    /// assert_eq!(m.position(2.5), 50.0);
    /// ```
    pub fn bridged_into(
        &self,
        start: f64,
        leg: &AxisMotion,
        not_before: f64,
    ) -> Result<AxisMotion, MotionError> {
        let to = leg.position(start);
        let from = self.end_position();
        let mut segments = timed_segments(self);
        let end = segments.last().map_or(not_before.min(start), |s| s.t1);
        let begin = end.max(not_before).min(start);
        if (to - from).abs() > 1e-12 {
            if begin >= start - 1e-9 {
                return Err(MotionError::NoRoomToBridge {
                    start,
                    to,
                    end,
                    from,
                });
            }
            if begin > end && !segments.is_empty() {
                segments.push(Segment::constant(end, begin, from));
            }
            segments.push(Segment {
                t0: begin,
                t1: start,
                c: [from, (to - from) / (start - begin), 0.0, 0.0],
            });
        }
        let t = segments.last().map_or(start, |s| s.t1);
        let rest: Vec<Segment> = leg
            .segments()
            .iter()
            .filter(|s| s.t1 > t)
            .copied()
            .collect();
        match rest.first() {
            None => segments.push(Segment::constant(t, t, to)),
            Some(first) => {
                if first.t0 > t {
                    segments.push(Segment::constant(t, first.t0, first.start_position()));
                }
                segments.extend(
                    rest.iter()
                        .map(|s| if s.t0 < t { s.rebased(t, s.t1) } else { *s }),
                );
            }
        }
        AxisMotion::new(segments)
    }

    /// This motion up to `t`, then holding where it is until `t` when it ends earlier; `None` when
    /// it has no segment before `t` (it has not begun: the caller decides where it rests).
    pub fn cut_at(&self, t: f64) -> Option<AxisMotion> {
        let mut segments = self.segments_before(t);
        let end = segments.last()?.t1;
        if end < t {
            segments.push(Segment::constant(end, t, self.position(end)));
        }
        AxisMotion::new(segments).ok()
    }
}

impl BodyMotion {
    /// This motion followed by `leg` on every axis on which the leg moves ([`AxisMotion::then`]);
    /// the other axes keep this motion. The result has a fixed shape (a leg has no dimension
    /// motion).
    pub fn then(&self, leg: &BodyMotion) -> Result<BodyMotion, MotionError> {
        let mut axes = self.axes.clone();
        for (axis, l) in axes.iter_mut().zip(&leg.axes) {
            if has_terms(l) {
                *axis = axis.then(l)?;
            }
        }
        Ok(BodyMotion::from_axes(axes))
    }

    /// This motion with its first axis held until `t` ([`AxisMotion::held_until`]), so that it
    /// ends at `t`: a body that stays where it is until then.
    pub fn held_until(&self, t: f64) -> Result<BodyMotion, MotionError> {
        let mut m = self.clone();
        m.axes[0] = m.axes[0].held_until(t)?;
        Ok(m)
    }

    /// This motion up to `t`, then holding where it is: every axis [`cut_at`](AxisMotion::cut_at)
    /// `t`, an axis that has not begun by `t` taken from `rest` (where the body is to rest).
    pub fn cut_at(&self, t: f64, rest: &BodyMotion) -> BodyMotion {
        BodyMotion::from_axes(std::array::from_fn(|a| {
            self.axes[a]
                .cut_at(t)
                .unwrap_or_else(|| rest.axes[a].clone())
        }))
    }

    /// The first instant at or after `from` at which the body moves on any axis: the start of the
    /// first moving segment ([`Segment::moves`]) that ends more than `tolerance` after `from`.
    pub fn first_motion_after(&self, from: f64, tolerance: f64) -> Option<f64> {
        self.axes
            .iter()
            .flat_map(AxisMotion::segments)
            .filter(|s| s.t1 > from + tolerance && s.moves())
            .map(|s| s.t0.max(from))
            .reduce(f64::min)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// A piecewise-linear motion through `points` (time, position), each piece a straight line —
    /// an independent reference: its position at any instant is a linear interpolation.
    fn polyline(points: &[(f64, f64)]) -> AxisMotion {
        let segments = points
            .windows(2)
            .map(|w| {
                let ((t0, p0), (t1, p1)) = (w[0], w[1]);
                Segment::new(t0, t1, [p0, (p1 - p0) / (t1 - t0), 0.0, 0.0])
            })
            .collect();
        AxisMotion::new(segments).unwrap()
    }

    fn interpolate(points: &[(f64, f64)], t: f64) -> f64 {
        let (first, last) = (points[0], points[points.len() - 1]);
        if t <= first.0 {
            return first.1;
        }
        if t >= last.0 {
            return last.1;
        }
        let w = points.windows(2).find(|w| t <= w[1].0).unwrap();
        let ((t0, p0), (t1, p1)) = (w[0], w[1]);
        p0 + (p1 - p0) * (t - t0) / (t1 - t0)
    }

    /// Strictly increasing times from `t0` with positions, from the generator's steps.
    fn points(t0: f64, steps: &[(f64, f64)]) -> Vec<(f64, f64)> {
        let mut t = t0;
        let mut p = steps[0].1;
        let mut out = vec![(t, p)];
        for &(dt, dp) in &steps[1..] {
            t += dt;
            p += dp;
            out.push((t, p));
        }
        out
    }

    fn steps() -> impl Strategy<Value = Vec<(f64, f64)>> {
        prop::collection::vec((0.05f64..2.0, -100.0f64..100.0), 2..6)
    }

    /// Dense instants over `[a, b]`.
    fn instants(a: f64, b: f64) -> impl Iterator<Item = f64> {
        (0..=400).map(move |i| a + (b - a) * i as f64 / 400.0)
    }

    proptest! {
        /// `then` is the committed motion up to its end, a hold until the leg starts, then the leg.
        #[test]
        fn then_is_committed_hold_and_leg(a in steps(), b in steps(), gap in 0.0f64..1.0) {
            let first = points(0.0, &a);
            let end = first.last().unwrap();
            let mut second = points(end.0 + gap, &b);
            for p in &mut second {
                p.1 += end.1 - b[0].1;
            }
            let joined = polyline(&first).then(&polyline(&second)).unwrap();
            let leg_start = second[0].0;
            for t in instants(-1.0, second.last().unwrap().0 + 1.0) {
                let expected = if t <= end.0 {
                    interpolate(&first, t)
                } else if t <= leg_start {
                    end.1
                } else {
                    interpolate(&second, t)
                };
                prop_assert!((joined.position(t) - expected).abs() <= 1e-9 * (1.0 + expected.abs()));
            }
        }

        /// `bridged_into` equals the leg from `start` on and the committed motion up to its end,
        /// and it is continuous (it is a valid AxisMotion) with the bridge in between.
        #[test]
        fn bridged_into_keeps_both_ends(a in steps(), b in steps(), gap in 0.01f64..1.0) {
            let first = points(0.0, &a);
            let end = first.last().unwrap().0;
            let leg_points = points(end + gap, &b);
            let start = leg_points[0].0 + 0.5 * (leg_points[1].0 - leg_points[0].0);
            let leg = polyline(&leg_points);
            let m = polyline(&first).bridged_into(start, &leg, 0.0).unwrap();
            for t in instants(-1.0, end) {
                let expected = interpolate(&first, t);
                prop_assert!((m.position(t) - expected).abs() <= 1e-9 * (1.0 + expected.abs()));
            }
            for t in instants(start, leg_points.last().unwrap().0 + 1.0) {
                let expected = interpolate(&leg_points, t);
                prop_assert!((m.position(t) - expected).abs() <= 1e-9 * (1.0 + expected.abs()));
            }
        }

        /// `cut_at` follows the motion up to the cut and holds its position there afterwards.
        #[test]
        fn cut_at_holds_where_the_motion_was(a in steps(), at in 0.0f64..1.0) {
            let pts = points(0.0, &a);
            let t_cut = pts.last().unwrap().0 * at * 1.2 + 1e-3;
            let cut = polyline(&pts).cut_at(t_cut).unwrap();
            let held = interpolate(&pts, t_cut);
            prop_assert!((cut.end_time() - t_cut).abs() < 1e-12);
            for t in instants(0.0, t_cut + 1.0) {
                let expected = if t <= t_cut { interpolate(&pts, t) } else { held };
                prop_assert!((cut.position(t) - expected).abs() <= 1e-9 * (1.0 + expected.abs()));
            }
        }
    }

    #[test]
    fn then_refuses_a_leg_that_starts_before_the_end_and_snaps_rounding() {
        let committed = polyline(&[(0.0, 0.0), (1.0, 10.0)]);
        let early = polyline(&[(0.5, 10.0), (2.0, 20.0)]);
        assert_eq!(
            committed.then(&early),
            Err(MotionError::StartsBeforeEnd {
                start: 0.5,
                end: 1.0
            })
        );
        // A nanosecond early (integer-nanosecond route times) is joined at the end.
        let rounded = polyline(&[(1.0 - 1e-9, 10.0), (2.0, 20.0)]);
        let joined = committed.then(&rounded).unwrap();
        assert!((joined.segments()[1].t0 - 1.0).abs() < 1e-15);
    }

    #[test]
    fn a_constant_motion_contributes_only_its_value() {
        let leg = polyline(&[(2.0, 5.0), (3.0, 6.0)]);
        let joined = AxisMotion::constant(5.0).then(&leg).unwrap();
        assert_eq!(joined.segments(), leg.segments());
    }

    #[test]
    fn bridging_without_time_to_move_is_refused() {
        let committed = polyline(&[(0.0, 0.0), (2.0, 10.0)]);
        let leg = polyline(&[(1.0, 30.0), (3.0, 30.0)]);
        assert!(matches!(
            committed.bridged_into(1.5, &leg, 0.0),
            Err(MotionError::NoRoomToBridge { .. })
        ));
        // The bridge may not start before `not_before` either.
        let parked = AxisMotion::constant(0.0);
        assert!(matches!(
            parked.bridged_into(1.0, &leg, 1.0),
            Err(MotionError::NoRoomToBridge { .. })
        ));
        let m = parked.bridged_into(1.0, &leg, 0.5).unwrap();
        assert_eq!(m.position(0.5), 0.0);
        assert_eq!(m.position(0.75), 15.0);
    }

    #[test]
    fn held_until_ends_at_the_instant_in_place() {
        let m = BodyMotion::from_axes([
            polyline(&[(0.0, 0.0), (1.0, 10.0)]),
            AxisMotion::constant(3.0),
            AxisMotion::constant(4.0),
        ]);
        let held = m.held_until(2.5).unwrap();
        assert_eq!(held.end_time(), 2.5);
        assert_eq!(held.position(2.0), [10.0, 3.0, 4.0]);
        let parked = BodyMotion::stationary([1.0, 2.0, 3.0])
            .held_until(2.0)
            .unwrap();
        assert_eq!(
            parked.axes[0].segments(),
            &[Segment::constant(0.0, 2.0, 1.0)]
        );
    }

    #[test]
    fn first_motion_after_skips_holds_and_ended_segments() {
        let m = BodyMotion::from_axes([
            polyline(&[(0.0, 0.0), (1.0, 10.0), (2.0, 10.0), (3.0, 20.0)]),
            AxisMotion::constant(0.0),
            AxisMotion::constant(0.0),
        ]);
        assert_eq!(m.first_motion_after(0.5, 0.0), Some(0.5));
        assert_eq!(m.first_motion_after(1.0, 1e-9), Some(2.0));
        assert_eq!(m.first_motion_after(3.0, 1e-9), None);
    }

    #[test]
    fn cut_before_the_motion_begins_takes_the_rest_position() {
        let m = BodyMotion::from_axes([
            polyline(&[(1.0, 0.0), (2.0, 10.0)]),
            polyline(&[(0.0, 0.0), (2.0, 10.0)]),
            AxisMotion::constant(7.0),
        ]);
        let rest = BodyMotion::stationary([0.0, 2.5, 7.0]);
        let cut = m.cut_at(0.5, &rest);
        assert_eq!(cut.axes[0], rest.axes[0]);
        assert_eq!(cut.position(5.0), [0.0, 2.5, 7.0]);
    }
}
