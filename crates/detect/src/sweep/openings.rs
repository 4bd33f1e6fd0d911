//! Channels in openings (issue 17): the exact collision set of a channel body with an object that
//! has an [`OpeningGrid`] (wells, tip spots, a trough).
//!
//! The object's box splits at the openings' bottom into the *floor* (below it) and the *upper part*
//! (from the bottom to the top). The channel collides with the floor wherever their boxes overlap,
//! as with any box. It collides with the upper part while they overlap unless, at that instant, it
//! rests on x and y and its x/y footprint lies strictly inside one opening's footprint. So the
//! collision set is `F ∪ (U ∩ (M ∪ S_out))`, with `F`, `U` the open overlap intervals with the floor
//! and the upper part (the ordinary exact solve), `M` the open spans of the channel's moving x/y
//! segments (every term of its absolute x and y, and box changes on x and y: a sum of moving terms
//! that happens to cancel counts as moving, the one conservative case) and `S_out` the resting
//! spans between them whose footprint is outside every opening. Between two moving spans the
//! footprint is constant, so one look at it decides the whole span: no sampling anywhere.
//!
//! A head with a [`TipGrid`] (the MCA96) obeys the same rule with "its footprint lies inside one
//! opening" read as "every one of its tips' footprints (clearance included) lies strictly inside
//! an opening"; its box is the block of its tips, whose bottom is the tips' ends.
//!
//! Moments name the object and carry its whole box as the obstacle's state, so a resolver evades
//! the object (over its top), which is the way out of an opening.

use gantry_geometry::motion::{AxisMotion, Segment};
use gantry_geometry::{Aabb, OpeningGrid, TipGrid};

use super::{emit_part, solve_pair, Scratch, Side};
use crate::solve::Interval;
use crate::{CollisionMoment, Obstacle, Window};
use gantry_geometry::BodyId;

/// Whether a segment moves (a rest has no velocity or acceleration terms).
fn moves(s: &Segment) -> bool {
    s.t1 > s.t0 && (s.c[1] != 0.0 || s.c[2] != 0.0 || s.c[3] != 0.0)
}

/// The channel's moving spans on x and y, sorted and merged (closed spans that touch are one).
fn moving_spans(a: &Side<'_>) -> Vec<Interval> {
    let mut spans = Vec::new();
    let mut add = |m: &AxisMotion| {
        spans.extend(
            m.segments()
                .iter()
                .filter(|s| moves(s))
                .map(|s| (s.t0, s.t1)),
        );
    };
    for i in 0..2 {
        a.axes[i].each(&mut add);
        if let Some(d) = a.dimension {
            add(&d.min[i]);
            add(&d.max[i]);
        }
    }
    merge(spans)
}

/// Sorts intervals and merges those that overlap or touch.
fn merge(mut v: Vec<Interval>) -> Vec<Interval> {
    v.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut out: Vec<Interval> = Vec::with_capacity(v.len());
    for iv in v {
        match out.last_mut() {
            Some(last) if iv.0 <= last.1 => last.1 = last.1.max(iv.1),
            _ => out.push(iv),
        }
    }
    out
}

/// A finite instant inside the span `(s, e)` (`s < e`, either may be infinite).
fn inside(s: f64, e: f64) -> f64 {
    match (s.is_finite(), e.is_finite()) {
        (true, true) => s + (e - s) / 2.0,
        (true, false) => s + 1.0,
        (false, true) => e - 1.0,
        (false, false) => 0.0,
    }
}

/// What of a body has to lie inside openings for it to stand in an object.
pub(super) enum Enters<'a> {
    /// A channel: its whole x/y footprint, inside one opening.
    Footprint,
    /// A head: every tip of its grid (grown by the body's `clearance`), each inside an opening;
    /// `extent` is its box grown by that clearance relative to its origin (so the origin is the
    /// volume's min corner minus it).
    Tips {
        tips: &'a TipGrid,
        extent: &'a Aabb,
        clearance: f64,
    },
}

impl Enters<'_> {
    /// Whether a body of this kind whose volume is `volume` stands inside `grid`'s openings on x/y.
    fn fits(&self, grid: &OpeningGrid, object: &Aabb, volume: &Aabb) -> bool {
        match self {
            Enters::Footprint => grid.containing(object, volume).is_some(),
            Enters::Tips {
                tips,
                extent,
                clearance,
            } => {
                let origin = [volume.min[0] - extent.min[0], volume.min[1] - extent.min[1]];
                grid.holds_tips(object, tips, origin, *clearance)
            }
        }
    }
}

/// Appends the moments of channel `a` with object `aabb` whose openings are `grid` (the whole
/// collision set over all time, clipped to `window`).
#[allow(clippy::too_many_arguments)]
pub(super) fn opening_pair(
    a: &Side<'_>,
    enters: &Enters<'_>,
    grid: &OpeningGrid,
    aabb: &Aabb,
    ids: (BodyId, Obstacle),
    window: Window,
    s: &mut Scratch,
    out: &mut Vec<CollisionMoment>,
) {
    let all_time = (f64::NEG_INFINITY, f64::INFINITY);
    // Resting on the bottom only touches, within the rounding of the sums that place a body.
    let bottom = grid.bottom_z(aabb) - gantry_geometry::BOTTOM_SLACK;
    let mut hits: Vec<Interval> = Vec::new();
    if bottom > aabb.min[2] {
        let mut floor = *aabb;
        floor.max[2] = bottom;
        if solve_pair(a, &Side::fixed(floor), all_time, None, s) {
            hits.extend_from_slice(s.cur.as_slice());
        }
    }
    let mut upper = *aabb;
    upper.min[2] = bottom;
    if solve_pair(a, &Side::fixed(upper), all_time, None, s) {
        let moving = moving_spans(a);
        let fits = |t: f64| enters.fits(grid, aabb, &a.snapshot(t).volume);
        for &(u0, u1) in s.cur.as_slice() {
            let mut pos = u0;
            for &(m0, m1) in &moving {
                if m1 <= pos || m0 >= u1 {
                    continue;
                }
                if pos < m0 && !fits(inside(pos, m0)) {
                    hits.push((pos, m0));
                }
                hits.push((pos.max(m0), m1.min(u1)));
                pos = m1;
            }
            if pos < u1 && !fits(inside(pos, u1)) {
                hits.push((pos, u1));
            }
        }
    }
    if hits.is_empty() {
        return;
    }
    let whole = Side::fixed(*aabb);
    for iv in merge(hits) {
        emit_part(a, &whole, ids, window, iv, out);
    }
}
