//! Brake-safe following in rows: two members of a row (channels on a beam, arms on a rail) that
//! move one behind the other must keep, at every instant, a distance from which both can brake
//! without meeting.
//!
//! Why this is needed, and why this is the condition: when the live engine stops a body (a fault,
//! a refused segment, a pause, an abort), its controller brakes it within `a_max`; every other body
//! whose committed motion would now run into it is stopped too, and on the engine's clock that
//! happens *at the same instant* — the dispatcher delivers a controller's fault at the instant it
//! happens (a simulated controller names it as its next change, so a virtual clock stops there),
//! the engine handles the event synchronously, and `Dispatcher::interrupt_all` brakes the other
//! devices from that same clock instant; a pause or an abort stops all of them in one call. So the
//! reaction lag the engine has is zero, and the condition is: **if both bodies start braking at
//! the same instant, each from its planned state then, they never overlap.** (A controller that
//! reports a fault late would add its lag; the live engine's simulated controllers have none on a
//! virtual clock. On a real-time clock the reaction comes once the dispatcher's worker has woken
//! and the engine's lock is free, and one interrupt tells the controllers in turn — trailing first
//! along their travel, so a row stopped together never closes up — a lag this condition does not
//! cover: docs/reliability.md, "The 16-client server test".)
//! Planned contact is no protection: a pushed train planned to just touch while its members move
//! at different speeds collides when one brakes, because the one behind brakes from the higher
//! speed. A train moving in lockstep (same velocity profile) with the same braking keeps its gap,
//! and this condition accepts it; a stop of a train need not be coordinated beyond that.
//!
//! Braking on the row axis: the controllers' coordinated stop (`gantry_dispatch::coordinated_stop`)
//! of a body whose only moving own axis is the row's decelerates it at exactly that axis' `a_max`
//! until it stands. With other own axes moving too, the stop lasts `T = max |vᵢ| / aᵢ` and the row
//! axis decelerates at `|v| / T` ≤ `a_max`, i.e. it stops *later*; [`RowTrack::braking`] is then
//! the caller's bound for that axis (a lower deceleration is the safe side of the condition only
//! if it is the true one, so pass the deceleration of the stop, not a guess).
//!
//! The computation is closed-form: for one instant the smallest gap while both brake is the least
//! of the gap at four moments (now, when either stops, and when their velocities are equal while
//! both still move), [`braking_gap`]; over a stretch of time where both motions are pieces of
//! constant acceleration (trapezoid and triangle profiles, holds) each of those four is a
//! quadratic in the instant between the roots of a few linear functions (the velocities, their
//! difference, the stopping times' difference), so the smallest value over the stretch is found
//! exactly at its ends and at the vertices, [`min_braking_gap`]. Cubic pieces (smoothed routes)
//! are scanned densely instead, at most 0.5 ms apart, and refined around their smallest sample.

use gantry_geometry::motion::{AxisMotion, Segment};

/// One row member's motion along the row's axis, as brake-safety sees it.
#[derive(Clone, Copy, Debug)]
pub struct RowTrack<'a> {
    /// Its own value on the row's axis over time (the frame the row's members share).
    pub motion: &'a AxisMotion,
    /// The row axis' `a_max` (> 0): its controller brakes it at exactly that when nothing else of
    /// the body moves.
    pub braking: f64,
    /// The body's other own axes with their `a_max` (empty for a body with one axis). While one
    /// of them moves, the coordinated stop lasts `T = max |vᵢ| / aᵢ` and the row axis decelerates
    /// at `|v| / T` only.
    pub others: &'a [(AxisMotion, f64)],
}

impl<'a> RowTrack<'a> {
    /// A track of a body whose only own axis moving is the row's.
    pub fn alone(motion: &'a AxisMotion, braking: f64) -> RowTrack<'a> {
        RowTrack {
            motion,
            braking,
            others: &[],
        }
    }
}

/// The smallest gap found over a stretch of time, and when.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GapMin {
    /// `upper − lower − separation` at the worst instant while both brake from `at` (mm); negative
    /// means that a stop at `at` makes them overlap.
    pub gap: f64,
    /// The instant from which braking gives that gap.
    pub at: f64,
}

/// A body's state on the row's axis at the braking instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BrakeState {
    /// Position (own value).
    pub position: f64,
    /// Velocity.
    pub velocity: f64,
    /// The deceleration of its stop (> 0).
    pub braking: f64,
}

impl BrakeState {
    fn sign(&self) -> f64 {
        if self.velocity > 0.0 {
            1.0
        } else if self.velocity < 0.0 {
            -1.0
        } else {
            0.0
        }
    }

    /// How long the stop takes.
    pub fn stop_time(&self) -> f64 {
        self.velocity.abs() / self.braking
    }

    /// Where it is `tau` after the braking instant.
    pub fn position_after(&self, tau: f64) -> f64 {
        let t = tau.clamp(0.0, self.stop_time());
        self.position + self.velocity * t - 0.5 * self.sign() * self.braking * t * t
    }
}

/// The shape of a braking pair at one instant: which of the candidate moments of [`braking_gap`]
/// exist. Constant between the roots of [`structure_roots`]'s linear functions, so each candidate
/// is one quadratic in the instant there.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Shape {
    sign_upper: f64,
    sign_lower: f64,
    /// The velocities meet while both still move.
    meet: bool,
}

fn shape(u: &BrakeState, l: &BrakeState) -> Shape {
    let (su, sl) = (u.sign(), l.sign());
    let du = su * u.braking;
    let dl = sl * l.braking;
    let dd = du - dl;
    let meet = dd != 0.0 && {
        let tau = (u.velocity - l.velocity) / dd;
        tau > 0.0 && tau < u.stop_time().min(l.stop_time())
    };
    Shape {
        sign_upper: su,
        sign_lower: sl,
        meet,
    }
}

/// The four candidate gaps (`upper − lower − separation`) of a braking pair under `shape`: at the
/// braking instant, when the upper stops, when the lower stops, and where their velocities meet
/// (`+∞` where the shape has no such moment). Each is evaluated by the formula of `shape` even at
/// states of another shape, so that, between structure roots, each is one polynomial of the
/// instant.
fn candidates(u: &BrakeState, l: &BrakeState, sep: f64, s: Shape) -> [f64; 4] {
    let du = s.sign_upper * u.braking;
    let dl = s.sign_lower * l.braking;
    let tu = s.sign_upper * u.velocity / u.braking;
    let tl = s.sign_lower * l.velocity / l.braking;
    let pos = |x: f64, v: f64, d: f64, stop: f64, tau: f64| {
        let t = tau.min(stop);
        x + v * t - 0.5 * d * t * t
    };
    let gap_at = |tau: f64| {
        pos(u.position, u.velocity, du, tu, tau) - pos(l.position, l.velocity, dl, tl, tau) - sep
    };
    let meet = if s.meet {
        let dv = u.velocity - l.velocity;
        let dd = du - dl;
        u.position - l.position - sep - dv * dv / (2.0 * dd) + dv * dv / dd
    } else {
        f64::INFINITY
    };
    [gap_at(0.0), gap_at(tu), gap_at(tl), meet]
}

/// The smallest gap `upper − lower − separation` while both bodies brake from these states,
/// exactly (closed form: the gap is piecewise quadratic in the time since the braking instant,
/// with its smallest value at the start, at a stop, or where the velocities meet).
pub fn braking_gap(upper: &BrakeState, lower: &BrakeState, separation: f64) -> f64 {
    let s = shape(upper, lower);
    candidates(upper, lower, separation, s)
        .into_iter()
        .fold(f64::INFINITY, f64::min)
}

/// The track's state at `t`, braking as the coordinated stop from there brakes the row axis.
fn state(track: &RowTrack<'_>, t: f64) -> BrakeState {
    let [position, velocity, _] = track.motion.state(t);
    let others = track.others.iter().map(|(m, a)| (m.velocity(t), *a));
    brake_state(track, position, velocity, others)
}

/// The pieces of a track in force on an open interval with no breakpoint of its motions inside:
/// [`state`] there without looking them up, the same arithmetic on the same polynomials (so the
/// same values, to the bit).
struct Frozen {
    own: Segment,
    others: Vec<Segment>,
}

impl Frozen {
    fn of(track: &RowTrack<'_>, t: f64) -> Frozen {
        Frozen {
            own: track.motion.piece_at(t).0,
            others: track.others.iter().map(|(m, _)| m.piece_at(t).0).collect(),
        }
    }

    fn state(&self, track: &RowTrack<'_>, t: f64) -> BrakeState {
        let others = self
            .others
            .iter()
            .zip(track.others)
            .map(|(s, (_, a))| (s.velocity(t), *a));
        brake_state(track, self.own.position(t), self.own.velocity(t), others)
    }
}

/// The braking state of a track at `position`, `velocity`, its other own axes at their
/// `(velocity, a_max)`: the coordinated stop's deceleration of the row axis.
fn brake_state(
    track: &RowTrack<'_>,
    position: f64,
    velocity: f64,
    others: impl Iterator<Item = (f64, f64)>,
) -> BrakeState {
    let own = velocity.abs() / track.braking;
    let stop = others.map(|(v, a)| v.abs() / a).fold(own, f64::max);
    let braking = if stop > own && velocity != 0.0 {
        velocity.abs() / stop
    } else {
        track.braking
    };
    BrakeState {
        position,
        velocity,
        braking,
    }
}

/// Whether the track's other own axes stand still on `(a, b)` (then it brakes at its `a_max`).
fn others_rest_on(track: &RowTrack<'_>, a: f64, b: f64) -> bool {
    let mid = 0.5 * (a + b);
    track.others.iter().all(|(m, _)| {
        let (seg, _) = m.piece_at(mid);
        seg.c[1] == 0.0 && seg.c[2] == 0.0 && seg.c[3] == 0.0
    })
}

/// Every segment boundary of `m` inside `(a, b)`.
fn boundaries(m: &AxisMotion, a: f64, b: f64, out: &mut Vec<f64>) {
    for s in m.segments() {
        for t in [s.t0, s.t1] {
            if t > a && t < b {
                out.push(t);
            }
        }
    }
}

/// Whether `m` is a polynomial of degree ≤ 2 on `(a, b)` (constant acceleration).
fn quadratic_on(m: &AxisMotion, a: f64, b: f64) -> bool {
    let mid = 0.5 * (a + b);
    let (seg, _) = m.piece_at(mid);
    seg.c[3] == 0.0
}

/// The roots inside `(a, b)` of the functions whose signs fix the [`Shape`] of the pair, for
/// constant-acceleration pieces (all of them are linear in the instant there): the two velocities,
/// their difference, and the two stopping times' difference and sum (`|vᵤ|/bᵤ = |vₗ|/bₗ`).
fn structure_roots(upper: &RowTrack<'_>, lower: &RowTrack<'_>, a: f64, b: f64, out: &mut Vec<f64>) {
    let (ua, ub) = (state(upper, a), state(upper, b));
    let (la, lb) = (state(lower, a), state(lower, b));
    // Velocities at the ends from inside the stretch (the motion may jump in acceleration at a,
    // not in velocity: velocities are continuous).
    let funcs: [(f64, f64); 5] = [
        (ua.velocity, ub.velocity),
        (la.velocity, lb.velocity),
        (ua.velocity - la.velocity, ub.velocity - lb.velocity),
        (
            ua.velocity / upper.braking - la.velocity / lower.braking,
            ub.velocity / upper.braking - lb.velocity / lower.braking,
        ),
        (
            ua.velocity / upper.braking + la.velocity / lower.braking,
            ub.velocity / upper.braking + lb.velocity / lower.braking,
        ),
    ];
    for (fa, fb) in funcs {
        if (fa < 0.0 && fb > 0.0) || (fa > 0.0 && fb < 0.0) {
            let t = a + (b - a) * fa / (fa - fb);
            if t > a && t < b {
                out.push(t);
            }
        }
    }
}

/// The vertex of the parabola through `(a, fa)`, `(m, fm)`, `(b, fb)` (`m` the midpoint), if it
/// is a minimum inside `(a, b)`.
fn vertex(a: f64, b: f64, [fa, fm, fb]: [f64; 3]) -> Option<f64> {
    if !(fa.is_finite() && fm.is_finite() && fb.is_finite()) {
        return None;
    }
    let h = 0.5 * (b - a);
    // f(m + x) = fm + p x + q x².
    let q = (fa + fb - 2.0 * fm) / (2.0 * h * h);
    let p = (fb - fa) / (2.0 * h);
    if q <= 0.0 {
        return None;
    }
    let x = -p / (2.0 * q);
    (x > -h && x < h).then_some(a + h + x)
}

/// The smallest braking gap of `upper` and `lower` over braking instants in `[from, to]`: at each
/// instant both brake from their planned states ([`braking_gap`]), and the worst instant is taken.
/// `separation` is the least `upper − lower` of their own values at which their volumes
/// (clearances included) do not overlap. Exact for constant-acceleration pieces (see the module
/// documentation); cubic pieces are scanned at most 0.5 ms apart.
pub fn min_braking_gap(
    upper: &RowTrack<'_>,
    lower: &RowTrack<'_>,
    separation: f64,
    from: f64,
    to: f64,
) -> GapMin {
    gap_scan(upper, lower, separation, from, to, f64::NEG_INFINITY)
}

/// [`min_braking_gap`], given up as soon as a gap below `stop_below` is found (then the result is
/// that gap, not necessarily the smallest): the same instants are looked at in the same order, so
/// whether the smallest gap is below `stop_below` comes out the same — for decisions, which need
/// no more (the bisection of [`earliest_brake_safe_start`] asks it some twenty times a start).
fn gap_scan(
    upper: &RowTrack<'_>,
    lower: &RowTrack<'_>,
    separation: f64,
    from: f64,
    to: f64,
    stop_below: f64,
) -> GapMin {
    let at = |t: f64| braking_gap(&state(upper, t), &state(lower, t), separation);
    let mut best = GapMin {
        gap: at(from),
        at: from,
    };
    if to.partial_cmp(&from) != Some(std::cmp::Ordering::Greater) || best.gap < stop_below {
        return best;
    }
    let offer = |t: f64, g: f64, best: &mut GapMin| {
        if g < best.gap {
            *best = GapMin { gap: g, at: t };
        }
        best.gap < stop_below
    };
    let mut cuts = vec![from, to];
    boundaries(upper.motion, from, to, &mut cuts);
    boundaries(lower.motion, from, to, &mut cuts);
    for (m, _) in upper.others.iter().chain(lower.others) {
        boundaries(m, from, to, &mut cuts);
    }
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    for w in cuts.windows(2) {
        let (a, b) = (w[0], w[1]);
        if b - a < 1e-12 {
            if offer(b, at(b), &mut best) {
                return best;
            }
            continue;
        }
        let exact = quadratic_on(upper.motion, a, b)
            && quadratic_on(lower.motion, a, b)
            && others_rest_on(upper, a, b)
            && others_rest_on(lower, a, b);
        if exact {
            let mut sub = vec![a, b];
            structure_roots(upper, lower, a, b, &mut sub);
            sub.sort_by(f64::total_cmp);
            sub.dedup();
            for s in sub.windows(2) {
                let (p, q) = (s[0], s[1]);
                if offer(q, at(q), &mut best) {
                    return best;
                }
                if q - p < 1e-12 {
                    continue;
                }
                let m = 0.5 * (p + q);
                let sh = shape(&state(upper, m), &state(lower, m));
                let c = |t: f64| candidates(&state(upper, t), &state(lower, t), separation, sh);
                let (cp, cm, cq) = (c(p), c(m), c(q));
                if offer(m, at(m), &mut best) {
                    return best;
                }
                for k in 0..4 {
                    if let Some(v) = vertex(p, q, [cp[k], cm[k], cq[k]]) {
                        if offer(v, at(v), &mut best) {
                            return best;
                        }
                    }
                }
            }
        } else {
            let n = ((b - a) / 5e-4).ceil().clamp(1.0, 1e6) as usize;
            let step = (b - a) / n as f64;
            // Inside (a, b) every motion runs one piece (a and b are all their breakpoints).
            let mid = 0.5 * (a + b);
            let (fu, fl) = (Frozen::of(upper, mid), Frozen::of(lower, mid));
            let at = |t: f64| {
                if t > a && t < b {
                    braking_gap(&fu.state(upper, t), &fl.state(lower, t), separation)
                } else {
                    at(t)
                }
            };
            let mut low = (a, at(a));
            for i in 1..=n {
                let t = a + step * i as f64;
                let g = at(t);
                if g < low.1 {
                    low = (t, g);
                }
                if offer(t, g, &mut best) {
                    return best;
                }
            }
            // Golden-section refinement around the smallest sample.
            let (mut lo, mut hi) = ((low.0 - step).max(a), (low.0 + step).min(b));
            for _ in 0..40 {
                let m1 = hi - 0.618_033_988_75 * (hi - lo);
                let m2 = lo + 0.618_033_988_75 * (hi - lo);
                if at(m1) < at(m2) {
                    hi = m2;
                } else {
                    lo = m1;
                }
            }
            let m = 0.5 * (lo + hi);
            if offer(m, at(m), &mut best) {
                return best;
            }
        }
    }
    best
}

/// How far a body may stand off its plan, unknown to the planner, until when: a controller's drift
/// below its following-error limit makes the body fall short of its commanded motion, and the
/// engine learns the real position when the body's move ends (or the error reaches the limit and
/// the controller stops). A follower must keep that much more room behind it until then.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DriftBudget {
    /// The most it may be off (mm, ≥ 0).
    pub extra: f64,
    /// Until when (the end of its committed motion).
    pub until: f64,
}

/// [`min_braking_gap`] with each body's drift budget: for braking instants before a body's
/// `until` the gap must also cover its `extra` (the returned gap is the smallest of the braking
/// gap minus the budgets in force at its instant).
pub fn min_braking_gap_within(
    upper: &RowTrack<'_>,
    lower: &RowTrack<'_>,
    separation: f64,
    from: f64,
    to: f64,
    budgets: [DriftBudget; 2],
) -> GapMin {
    gap_scan_within(
        upper,
        lower,
        separation,
        from,
        to,
        budgets,
        f64::NEG_INFINITY,
    )
}

/// [`min_braking_gap_within`] given up at the first gap below `stop_below` ([`gap_scan`]).
fn gap_scan_within(
    upper: &RowTrack<'_>,
    lower: &RowTrack<'_>,
    separation: f64,
    from: f64,
    to: f64,
    budgets: [DriftBudget; 2],
    stop_below: f64,
) -> GapMin {
    let mut cuts = vec![from, to];
    cuts.extend(
        budgets
            .iter()
            .map(|b| b.until)
            .filter(|&u| u > from && u < to),
    );
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    let mut best = GapMin {
        gap: f64::INFINITY,
        at: from,
    };
    if cuts.len() == 1 {
        cuts.push(to);
    }
    for w in cuts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let extra: f64 = budgets
            .iter()
            .filter(|d| d.until > a || (a == b && d.until >= a))
            .map(|d| d.extra)
            .sum();
        let g = gap_scan(upper, lower, separation + extra, a, b, stop_below);
        if g.gap < best.gap {
            best = g;
        }
        if best.gap < stop_below {
            return best;
        }
    }
    best
}

/// The earliest start `s ≥ not_before` at which the lower or upper body (`follower`, whose leg is
/// `leg(s)`, a rest-to-rest motion starting at `s` and held before and after, braking at
/// `follower_braking` — for a body whose other own axes move along, the least deceleration its
/// stops give the row axis on the leg, the safe side) can move behind `leader` (which may fall
/// short of its motion by up to `leader_drift` until that motion ends, [`DriftBudget`])
/// `leader` with a brake-safe gap (≥ `slack`) at every instant from `s` on, or `None` if even a
/// start after the leader has come to rest for good is not safe (its target is too close).
///
/// Starting later is never less safe for a follower whose leg never decelerates harder than it
/// brakes (the position it would stop at grows along its leg), so the earliest safe start is found
/// by bisection between `not_before` and the instant the leader is at rest for good, to 1 µs.
#[allow(clippy::too_many_arguments)]
pub fn earliest_brake_safe_start<E>(
    leader: &RowTrack<'_>,
    leader_drift: f64,
    follower_braking: f64,
    follower_is_upper: bool,
    separation: f64,
    slack: f64,
    not_before: f64,
    mut leg: impl FnMut(f64) -> Result<AxisMotion, E>,
) -> Result<Option<f64>, E> {
    let drift = DriftBudget {
        extra: leader_drift,
        until: leader.motion.end_time(),
    };
    let mut safe = |s: f64| -> Result<bool, E> {
        let m = leg(s)?;
        let f = RowTrack::alone(&m, follower_braking);
        let end = m.end_time().max(leader.motion.end_time()).max(s);
        let none = DriftBudget::default();
        let g = if follower_is_upper {
            gap_scan_within(&f, leader, separation, s, end, [none, drift], slack)
        } else {
            gap_scan_within(leader, &f, separation, s, end, [drift, none], slack)
        };
        Ok(g.gap >= slack)
    };
    if safe(not_before)? {
        return Ok(Some(not_before));
    }
    let hi0 = leader.motion.end_time().max(not_before);
    if !safe(hi0)? {
        return Ok(None);
    }
    let (mut lo, mut hi) = (not_before, hi0);
    while hi - lo > 1e-6 {
        let m = 0.5 * (lo + hi);
        if safe(m)? {
            hi = m;
        } else {
            lo = m;
        }
    }
    Ok(Some(hi))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A rest-to-rest move from `x0` by `d` (> 0) at `v`, `a`, starting at `t0`, held 1 s after.
    fn trapezoid(x0: f64, d: f64, v: f64, a: f64, t0: f64) -> AxisMotion {
        let ta = v / a;
        let da = 0.5 * a * ta * ta;
        let tc = (d - 2.0 * da) / v;
        let t1 = t0 + ta;
        let t2 = t1 + tc;
        let t3 = t2 + ta;
        AxisMotion::new(vec![
            Segment::new(t0, t1, [x0, 0.0, 0.5 * a, 0.0]),
            Segment::new(t1, t2, [x0 + da, v, 0.0, 0.0]),
            Segment::new(t2, t3, [x0 + da + v * tc, v, -0.5 * a, 0.0]),
            Segment::new(t3, t3 + 1.0, [x0 + d, 0.0, 0.0, 0.0]),
        ])
        .expect("a valid trapezoid")
    }

    /// Stopping at the first gap below a threshold decides `min < threshold` exactly as the full
    /// scan does, on the exact pieces and on the sampled ones (an other own axis moving along).
    #[test]
    fn a_scan_given_up_below_a_threshold_decides_as_the_full_scan() {
        let lower = trapezoid(0.0, 100.0, 250.0, 2000.0, 0.0);
        let upper = trapezoid(60.0, 80.0, 200.0, 1500.0, 0.05);
        let other = trapezoid(0.0, 40.0, 100.0, 1000.0, 0.02);
        let others = [(other, 1000.0)];
        let with_other = RowTrack {
            motion: &upper,
            braking: 1500.0,
            others: &others,
        };
        for up in [RowTrack::alone(&upper, 1500.0), with_other] {
            let low = RowTrack::alone(&lower, 2000.0);
            let full = min_braking_gap(&up, &low, 9.0, 0.0, 1.5);
            for k in -40..=40 {
                let threshold = full.gap + 0.25 * f64::from(k);
                let scan = gap_scan(&up, &low, 9.0, 0.0, 1.5, threshold);
                assert_eq!(
                    scan.gap < threshold,
                    full.gap < threshold,
                    "threshold {threshold}: {scan:?} vs {full:?}"
                );
                assert!(scan.gap >= full.gap, "{scan:?} below the minimum {full:?}");
            }
        }
    }
}
