//! The closed-form path for pairs of straight sides: a body moving on one straight segment (or
//! resting) on every axis with a fixed box, against another such body or a static object — the
//! common case of a query (straight moves, parked arms, labware).
//!
//! Over a query window `(s, e)` without a breakpoint of either motion inside, the relative motion of
//! two straight sides is linear on every axis, so the pair overlaps on one interval that a slab test
//! finds in closed form: per axis the sign test of Algorithm 2 at both window ends (exact on a linear
//! piece), then band entry and exit by one division each, intersected over the axes. The proposed
//! side's position at `s` and velocity inside the window are computed once per query
//! ([`Straight::over_axes`]), the obstacle's per pair, and no [`Side`](super::Side) of the obstacle is
//! built; a moment found this way is assembled straight from the linear forms ([`snapshot`],
//! [`moment`]). Pairs this path cannot decide (a breakpoint inside the window, a zero-length window,
//! an overlap that must be followed past the window end) go to the general solve.

use gantry_geometry::{Aabb, Axis, BodyId};

use crate::solve::{Interval, Linear};
use crate::{AxisSet, CollisionMoment, Obstacle, Snapshot, Window};

/// A straight side seen over one query window: its position at the window start and its velocity
/// inside the window. `clean` when no breakpoint of any axis lies strictly inside the window (then
/// `at + vel · (t − s)` is its exact position on the whole window).
#[derive(Clone, Copy, Debug)]
pub(super) struct Straight {
    pub(super) at: [f64; 3],
    pub(super) vel: [f64; 3],
    pub(super) clean: bool,
}

impl Straight {
    /// The side whose axis `i` is the linear form `lin(i)` over the window `(s, e)`, with the box of
    /// extent `extent` swept over the window (exact: the motion is monotone on every axis) and when
    /// the side stops moving (`−∞` if never): one pass over the axes, a resting axis taking a
    /// shortcut. `None` when an axis is not one linear piece (`lin(i)` is `None`). The linear forms
    /// are not kept.
    #[inline(always)]
    pub(super) fn over_axes(
        mut lin: impl FnMut(usize) -> Option<Linear>,
        extent: &Aabb,
        (s, e): Interval,
    ) -> Option<(Self, Aabb, f64)> {
        let mut st = Straight {
            at: [0.0; 3],
            vel: [0.0; 3],
            clean: true,
        };
        let mut swept = *extent;
        let mut end = f64::NEG_INFINITY;
        for i in 0..3 {
            let l = &lin(i)?;
            if l.v == 0.0 {
                st.at[i] = l.p0;
                swept.min[i] += l.p0;
                swept.max[i] += l.p0;
                continue;
            }
            let (x0, x1) = (l.position(s), l.position(e));
            st.at[i] = x0;
            // Right-sided at `s`, like the slope the general slab takes at an interval start.
            st.vel[i] = l.velocity_after(s);
            st.clean &= !l.breaks_inside(s, e);
            let (lo, hi) = if x0 <= x1 { (x0, x1) } else { (x1, x0) };
            swept.min[i] += lo;
            swept.max[i] += hi;
            let stop = l.end_time();
            if stop > end {
                end = stop;
            }
        }
        Some((st, swept, end))
    }
}

/// What the closed-form slab test says of a pair.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Slab {
    /// The boxes do not overlap within the window.
    Apart,
    /// They overlap (strictly) on this one open interval; the obstacle's position at the window
    /// start and velocity inside it come along for its state at contact.
    Overlap(Interval, [f64; 3], [f64; 3]),
    /// The obstacle has a breakpoint inside the window on an axis that did not decide: the general
    /// solve must.
    Undecided,
}

/// The pair test of a clean straight side `a` (extent `ea`) against an obstacle of extent `eb`
/// whose motion on axis `i` over the window `(s, e)` (`e > s`) `b(i)` gives as (position at `s`,
/// velocity inside, breakpoint inside?). Per axis: `lo < a(t) − b(t) < hi` with `lo`, `hi` from the
/// extents, the sign test at both window ends first (so a contact that only touches the band at an
/// end is not an overlap), then entry and exit in closed form, intersected over the axes. The
/// obstacle is evaluated axis by axis, so a pair apart on its first axis costs a third.
#[inline(always)]
pub(super) fn slab(
    a: &Straight,
    ea: &Aabb,
    b: impl Fn(usize) -> (f64, f64, bool),
    eb: &Aabb,
    (s, e): Interval,
) -> Slab {
    let len = e - s;
    let (mut enter, mut exit) = (0.0, len);
    let (mut b_at, mut b_vel) = ([0.0; 3], [0.0; 3]);
    // One axis; `Err` ends the test. Called with constant axes below, so that it unrolls.
    let mut axis = |i: usize| -> Result<(), Slab> {
        let (at, vel, inside) = b(i);
        if inside {
            return Err(Slab::Undecided);
        }
        b_at[i] = at;
        b_vel[i] = vel;
        let lo = eb.min[i] - ea.max[i];
        let hi = eb.max[i] - ea.min[i];
        let fp = a.at[i] - at;
        let slope = a.vel[i] - vel;
        if slope == 0.0 {
            return if lo < fp && fp < hi {
                Ok(())
            } else {
                Err(Slab::Apart)
            };
        }
        let fq = fp + slope * len;
        let (fmin, fmax) = if fp <= fq { (fp, fq) } else { (fq, fp) };
        if fmax <= lo || fmin >= hi {
            return Err(Slab::Apart);
        }
        let (t_lo, t_hi) = ((lo - fp) / slope, (hi - fp) / slope);
        let (en, ex) = if slope > 0.0 {
            (t_lo, t_hi)
        } else {
            (t_hi, t_lo)
        };
        if en > enter {
            enter = en;
        }
        if ex < exit {
            exit = ex;
        }
        Ok(())
    };
    if let Err(outcome) = axis(0).and_then(|()| axis(1)).and_then(|()| axis(2)) {
        return outcome;
    }
    let start = if enter <= 0.0 { s } else { (s + enter).min(e) };
    let end = if s + exit >= e { e } else { (s + exit).max(s) };
    if start < end {
        Slab::Overlap((start, end), b_at, b_vel)
    } else {
        Slab::Apart
    }
}

/// [`slab`]'s view of a committed straight motion: axis `i` over `(s, e)`.
#[inline(always)]
pub(super) fn axis_over(lin: &[Linear; 3], i: usize, (s, e): Interval) -> (f64, f64, bool) {
    let l = &lin[i];
    if l.v == 0.0 {
        // At rest (a parked axis, the common case): `p0` throughout.
        return (l.p0, 0.0, false);
    }
    (l.position(s), l.velocity_after(s), l.breaks_inside(s, e))
}

/// The separation of a pair whose one overlap within `window` ends at `end`, when it is known
/// without following the pair past the window: `end` itself when it lies inside (or the window is
/// open), `+∞` when both have stopped by the window end (`last_move`: when the later of the two
/// stops). `None` when the overlap must be followed past the window (the general `emit` does).
#[inline(always)]
pub(super) fn known_separation(end: f64, window: Window, last_move: f64) -> Option<f64> {
    if end < window.end || !window.end.is_finite() {
        Some(end)
    } else if last_move <= window.end {
        Some(f64::INFINITY)
    } else {
        None
    }
}

/// The state of a straight side with box `extent` at `t`, in closed form.
#[inline]
pub(super) fn snapshot(lin: &[Linear; 3], extent: &Aabb, t: f64) -> Snapshot {
    let [sx, sy, sz] = [lin[0].state(t), lin[1].state(t), lin[2].state(t)];
    state_of([sx[0], sy[0], sz[0]], [sx[1], sy[1], sz[1]], extent)
}

/// The state at `t` inside a window `(s, e)` on which the side moves linearly from `at` (its
/// position at `s`) with velocity `vel` (right-sided at `s`, so also just after `t`).
#[inline]
pub(super) fn snapshot_within(
    at: &[f64; 3],
    vel: &[f64; 3],
    extent: &Aabb,
    s: f64,
    t: f64,
) -> Snapshot {
    let dt = t - s;
    let origin = [
        at[0] + vel[0] * dt,
        at[1] + vel[1] * dt,
        at[2] + vel[2] * dt,
    ];
    state_of(origin, *vel, extent)
}

#[inline(always)]
fn state_of(origin: [f64; 3], velocity: [f64; 3], extent: &Aabb) -> Snapshot {
    Snapshot {
        origin,
        velocity,
        acceleration: [0.0; 3],
        volume: Aabb {
            min: [
                extent.min[0] + origin[0],
                extent.min[1] + origin[1],
                extent.min[2] + origin[2],
            ],
            max: [
                extent.max[0] + origin[0],
                extent.max[1] + origin[1],
                extent.max[2] + origin[2],
            ],
        },
    }
}

/// A static object's state: at rest, its box as origin (minimum corner) and volume.
#[inline]
pub(super) fn resting(aabb: &Aabb) -> Snapshot {
    Snapshot {
        origin: aabb.min,
        velocity: [0.0; 3],
        acceleration: [0.0; 3],
        volume: *aabb,
    }
}

/// The moment of a pair in contact from `start` on, from the states of both at `start`: the contact
/// axes are those on which the boxes only touch at `start` (the separation that closed last), at
/// least the tightest one; none when they already overlap at the window start.
#[inline]
pub(super) fn moment(
    body_state: Snapshot,
    obstacle_state: Snapshot,
    (body, obstacle): (BodyId, Obstacle),
    (start, separation): Interval,
    window: Window,
) -> CollisionMoment {
    let overlapping_at_start = start <= window.start;
    let mut axes = AxisSet::EMPTY;
    if !overlapping_at_start {
        let (va, vb) = (&body_state.volume, &obstacle_state.volume);
        let mut tightest = 0;
        let mut least = f64::INFINITY;
        for i in 0..3 {
            let (up, down) = (vb.max[i] - va.min[i], va.max[i] - vb.min[i]);
            let margin = if up < down { up } else { down };
            let scale = 1.0 + va.min[i].abs() + va.max[i].abs() + vb.min[i].abs() + vb.max[i].abs();
            if margin <= 1e-9 * scale {
                axes = axes.with(Axis::ALL[i]);
            }
            if margin < least {
                least = margin;
                tightest = i;
            }
        }
        axes = axes.with(Axis::ALL[tightest]);
    }
    CollisionMoment {
        contact: start,
        separation,
        body,
        obstacle,
        axes,
        overlapping_at_start,
        body_state,
        obstacle_state,
        carried: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::solve::AxisSum;
    use crate::sweep::{push_moment, solve_pair, Scratch, Side};
    use gantry_geometry::motion::{AxisMotion, Segment};
    use proptest::prelude::*;

    /// A linear piece as the general machinery sees it: one segment (or a constant).
    fn as_motion(l: &Linear) -> AxisMotion {
        if l.v == 0.0 || l.t1 <= l.t0 {
            AxisMotion::constant(l.p0)
        } else {
            AxisMotion::new(vec![Segment::new(l.t0, l.t1, [l.p0, l.v, 0.0, 0.0])]).unwrap()
        }
    }

    /// Straight moves and rests as `Linear::of` makes them (moving: `v ≠ 0`, `t1 > t0`).
    fn linear() -> impl Strategy<Value = Linear> {
        (
            -25.0f64..25.0,
            -80.0f64..80.0,
            -1.0f64..2.0,
            0.01f64..2.0,
            0u8..3,
        )
            .prop_map(|(p0, v, t0, len, kind)| match kind {
                0 => Linear::constant(p0),
                // Moves on the whole unit window, so that many pairs are decided in closed form.
                1 => Linear {
                    t0: 0.0,
                    t1: 1.0,
                    p0,
                    v,
                },
                _ => Linear {
                    t0,
                    t1: t0 + len,
                    p0,
                    v,
                },
            })
    }

    fn extent() -> impl Strategy<Value = Aabb> {
        (
            prop::array::uniform3(-10.0f64..10.0),
            prop::array::uniform3(5.0f64..60.0),
        )
            .prop_map(|(min, size)| {
                Aabb::from_corners(min, [min[0] + size[0], min[1] + size[1], min[2] + size[2]])
            })
    }

    /// The general side of the same motion: the piece walk, no linear forms.
    fn general<'a>(axes: &'a [AxisMotion; 3], extent: Aabb) -> Side<'a> {
        let mut side = Side {
            axes: std::array::from_fn(|i| AxisSum {
                base: Some(&axes[i]),
                ..AxisSum::default()
            }),
            dimension: None,
            extent,
            moving: true,
            end: f64::NEG_INFINITY,
            lin: [None; 3],
        };
        side.end = side.end_time();
        side
    }

    fn close(x: f64, y: f64) -> bool {
        x == y || (x - y).abs() <= 1e-9 * (1.0 + x.abs().max(y.abs()))
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 1024, failure_persistence: None, ..ProptestConfig::default() })]

        /// The closed-form pair test and the moment built from the linear forms agree with the
        /// general solve (piece walk over the same motions as explicit segments) and its moment.
        #[test]
        fn straight_pairs_agree_with_the_general_solve(
            la in prop::array::uniform3(linear()), lb in prop::array::uniform3(linear()),
            ea in extent(), eb in extent(),
            s in -1.5f64..1.0, len in 0.01f64..3.0, open in prop::bool::weighted(0.1),
        ) {
            let window = Window::new(s, if open { f64::INFINITY } else { s + len });
            let within = (window.start, window.end);
            // The proposed side must be clean over the window: a move with a breakpoint inside is
            // stretched over the whole window (or, for an open window, held at rest).
            let la = la.map(|l| match (l.breaks_inside(within.0, within.1), open) {
                (false, _) => l,
                (true, false) => Linear { t0: l.t0.min(within.0), t1: l.t1.max(within.1), ..l },
                (true, true) => Linear::constant(l.p0),
            });
            let (a, a_swept, a_stop) = Straight::over_axes(|i| Some(la[i]), &ea, within).unwrap();
            prop_assert!(a.clean);
            let fast = slab(&a, &ea, |i| axis_over(&lb, i, within), &eb, within);
            let (ma, mb) = (la.map(|l| as_motion(&l)), lb.map(|l| as_motion(&l)));
            let (ga, gb) = (general(&ma, ea), general(&mb, eb));
            // The swept box and the end of the move agree with the general side's.
            let g_swept = ga.swept(within.0, within.1);
            for i in 0..3 {
                prop_assert!(close(a_swept.min[i], g_swept.min[i]) && close(a_swept.max[i], g_swept.max[i]),
                    "{:?} vs {:?}", a_swept, g_swept);
            }
            prop_assert_eq!(a_stop, ga.end);
            let mut scratch = Scratch::default();
            let found = solve_pair(&ga, &gb, within, None, &mut scratch);
            // `cur` holds the result only when the solve finds an overlap.
            let intervals = if found { scratch.cur.as_slice().to_vec() } else { Vec::new() };
            match fast {
                Slab::Undecided => {
                    prop_assert!((0..3).any(|i| lb[i].breaks_inside(s, window.end)));
                }
                Slab::Apart => {
                    // Nothing the general solve finds, up to a graze of rounding size.
                    prop_assert!(intervals.iter().all(|iv| iv.1 - iv.0 < 1e-9), "{:?}", intervals);
                }
                Slab::Overlap(iv, at, vel) => {
                    prop_assert!(intervals.len() == 1, "{:?} vs {:?}", iv, intervals);
                    prop_assert!(close(iv.0, intervals[0].0) && close(iv.1, intervals[0].1),
                        "{:?} vs {:?}", iv, intervals);
                    let ids = (BodyId(0), Obstacle::Body(BodyId(1)));
                    let b_end = lb.iter().map(Linear::end_time).fold(f64::NEG_INFINITY, f64::max);
                    let a_end = la.iter().map(Linear::end_time).fold(f64::NEG_INFINITY, f64::max);
                    prop_assert!(close(gb.end, b_end) && close(ga.end, a_end));
                    let last = a_end.max(b_end);
                    if let Some(separation) = known_separation(iv.1, window, last) {
                        let ours = moment(
                            snapshot_within(&a.at, &a.vel, &ea, s, iv.0),
                            snapshot_within(&at, &vel, &eb, s, iv.0),
                            ids, (iv.0, separation), window,
                        );
                        let mut out = Vec::new();
                        push_moment(&ga, &gb, ids, (intervals[0].0, separation), window, &mut out);
                        let theirs = out[0];
                        prop_assert_eq!(ours.axes, theirs.axes);
                        prop_assert_eq!(ours.overlapping_at_start, theirs.overlapping_at_start);
                        prop_assert!(ours.separation == theirs.separation || close(ours.separation, theirs.separation));
                        for (x, y) in [(&ours.body_state, &theirs.body_state), (&ours.obstacle_state, &theirs.obstacle_state)] {
                            for i in 0..3 {
                                prop_assert!(close(x.origin[i], y.origin[i]), "{:?} vs {:?}", x, y);
                                prop_assert_eq!(x.velocity[i], y.velocity[i]);
                                prop_assert!(close(x.volume.min[i], y.volume.min[i]) && close(x.volume.max[i], y.volume.max[i]));
                            }
                        }
                    }
                }
            }
        }
    }

    /// Guards the property above against passing vacuously: random pairs reach every outcome.
    #[test]
    fn random_straight_pairs_reach_every_outcome() {
        use proptest::strategy::ValueTree;
        use proptest::test_runner::TestRunner;
        let mut runner = TestRunner::deterministic();
        let strategy = (
            prop::array::uniform3(linear()),
            prop::array::uniform3(linear()),
            extent(),
            extent(),
        );
        let (mut apart, mut overlap, mut undecided) = (0, 0, 0);
        for _ in 0..4000 {
            let (la, lb, ea, eb) = strategy.new_tree(&mut runner).unwrap().current();
            let within = (0.0, 1.0);
            let (a, _, _) = Straight::over_axes(|i| Some(la[i]), &ea, within).unwrap();
            if !a.clean {
                continue;
            }
            match slab(&a, &ea, |i| axis_over(&lb, i, within), &eb, within) {
                Slab::Apart => apart += 1,
                Slab::Overlap(..) => overlap += 1,
                Slab::Undecided => undecided += 1,
            }
        }
        assert!(
            apart > 100 && overlap > 50 && undecided > 100,
            "apart {apart}, overlap {overlap}, undecided {undecided}"
        );
    }
}
