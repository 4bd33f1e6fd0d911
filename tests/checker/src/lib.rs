//! An independent checker for trajectory reports (`gantry.trajectory/1`, `docs/trajectory-format.md`).
//!
//! The engine's verdict that a plan is collision free comes from `gantry-detect`; this checker judges the
//! plan a second time from the report alone, with its own parsing and plain `f64` arithmetic and no code
//! shared with the planner, so that a defect in detection, resolution or smoothing cannot hide itself.
//!
//! What it asserts (issue 7, Verification; thesis §2.1, §2.4.3, §2.4.6):
//!
//! * **overlap** — no two unrelated bodies (neither is an ancestor of the other through `parent`) have
//!   overlapping boxes grown by their clearances, and no grown body box overlaps an object. An object a
//!   gripper carries (`objects[].origin`) must also not overlap other objects; the gripper's chain may
//!   overlap it only inside the hold's `exempt` interval (fingers around a plate), or inside an
//!   exemption without a hold (`objects[].fingers`: a take or free a stop cut, until the gripper
//!   has backed out), the latter only while the gripper's x and y rest and no one holds the
//!   object. Overlap is
//!   strict: boxes that only touch are fine. Time is cut at every segment boundary of every body (so each
//!   body moves along one cubic per axis in between) and sampled every [`SAMPLE_STEP`] within. A pair's
//!   relative position is then a cubic too: where its exact range (extremes at the roots of the
//!   derivative) keeps the pair apart on some axis over a whole piece, that piece is ruled out at once;
//!   otherwise every sample interval is tested the same way and bisected down to [`MIN_STEP`], so even a
//!   grazing contact between two samples is found, with the first instant to within [`MIN_STEP`].
//!   A body with `channel: true` and a static object with `openings` (issue 17): on a piece where the
//!   channel's x and y rest and its grown footprint lies inside one opening's footprint (every opening
//!   tried, none looked up), the pair only has to keep apart from the object's floor (below the
//!   openings' bottom); on every other piece the object is its whole box. A body with a
//!   `tip_grid` (a multi-channel head) is judged the same way with every one of its tips (each
//!   grown by the body's clearance) in place of the footprint: all inside openings, or the box. An object a gripper takes
//!   keeps its openings until its first grip (it stands at its box of t = 0 until then). A body's `tips` lower
//!   its box's bottom by the tip's extension (ramped over `fit` at `from` and back at `until`):
//!   their instants split the pieces, and on each piece the box is taken at its longest.
//! * **axes** — every own-axis value (absolute origin − parent's absolute origin − mount) stays inside its
//!   range, and its speed and acceleration (from the polynomial derivatives, exact extremes per piece)
//!   stay within `v_max` and `a_max`; the own velocity does not jump where pieces meet (a jump would be an
//!   infinite acceleration).
//! * **rigid attachment** — on an axis a body does not own, its own-axis value stays 0.
//! * **carry** — an object moves only while a gripper holds it (`objects[].carried`), and then rigidly
//!   with that gripper's origin.
//! * **deck** — every body's box (without clearance, as in the scene loader) stays inside the deck box.
//! * **targets** — at each move's `end` the addressed device's absolute origin equals its `target`
//!   (in a report of what ran: only for moves whose `outcome` is `done`; the rest hold everywhere).
//! * **coverage** — every origin list is contiguous, continuous in position, and covers `[0, makespan]`.
//! * **rest** — every own axis is at rest at `t = 0` (plans start from a standing deck) and at the
//!   makespan (the end of the last motion).
//!
//! [`check`] returns every [`Violation`] with the time and the ids involved, so a failing test explains
//! itself; [`assert_valid`] panics with that list. [`same_motion`] compares two reports of one deck
//! (the engine's plan and what the controllers ran): a plan that is right but is not what runs is a
//! crash all the same.
//!
//! It lives in its own unpublished crate that depends on nothing of gantry (only `serde_json`), so
//! the workspace integration tests and the soak (`cargo xtask soak`) judge with the very same code.

use std::fmt;

use serde_json::Value;

/// Grid spacing of the time samples (s).
pub const SAMPLE_STEP: f64 = 1e-3;
/// Bisection stops on intervals shorter than this (s); at 1 m/s a body moves 1 nm in that time.
pub const MIN_STEP: f64 = 1e-9;
/// Lengths closer than this (mm) count as equal: touching boxes, reached targets, range limits, drift.
pub const LENGTH_TOL: f64 = 1e-6;
/// Times closer than this (s) count as equal (segment boundaries, move windows).
pub const TIME_TOL: f64 = 1e-9;
/// Relative tolerance on `v_max` and `a_max`.
pub const LIMIT_TOL: f64 = 1e-6;
/// Positions of one body in two reports closer than this (mm) are the same ([`same_motion`]).
pub const SAME_MOTION_TOL: f64 = 1e-6;

const AXES: [&str; 3] = ["x", "y", "z"];

/// What kind of rule a [`Violation`] breaks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// The report does not have the documented shape (missing key, wrong type, unknown parent, …).
    Malformed,
    /// An origin list does not cover `[0, makespan]` contiguously or jumps in position.
    Coverage,
    /// Two unrelated bodies overlap (clearances included).
    BodyOverlap,
    /// A body (with its clearance) overlaps an object.
    ObjectOverlap,
    /// An own-axis value leaves its range.
    OutOfRange,
    /// An own-axis speed exceeds `v_max`.
    OverSpeed,
    /// An own-axis acceleration exceeds `a_max` (or the own velocity jumps).
    OverAcceleration,
    /// A body moves relative to its parent on an axis it does not own.
    Drift,
    /// A body's box leaves the deck box.
    OutsideDeck,
    /// A move's device is not at its target at the move's end.
    TargetMissed,
    /// A move's window is not inside `[0, makespan]` or ends before it starts.
    MoveWindow,
    /// An own axis is moving at `t = 0` (the plan starts from rest) or at the makespan (the end of the
    /// last motion).
    NotAtRest,
    /// An object moves while no gripper holds it, or moves relative to the gripper holding it.
    CarryDrift,
    /// Two reports of one deck (a plan and what ran) disagree on where a body is ([`same_motion`]).
    NotSameMotion,
}

/// One broken rule: when, who, and by how much.
#[derive(Clone, Debug, PartialEq)]
pub struct Violation {
    /// The rule.
    pub kind: Kind,
    /// The time (s) where it is broken (the worst or first instant), if it is about a time.
    pub time: Option<f64>,
    /// Bodies, objects or moves involved.
    pub ids: Vec<String>,
    /// Human-readable details with the numbers.
    pub detail: String,
}

impl fmt::Display for Violation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?} [{}]", self.kind, self.ids.join(", "))?;
        if let Some(t) = self.time {
            write!(f, " at t={t:.6}s")?;
        }
        write!(f, ": {}", self.detail)
    }
}

/// Checks a report and returns every violation found (empty = the plan is sound).
pub fn check(report: &Value) -> Vec<Violation> {
    let report = match Report::parse(report) {
        Ok(r) => r,
        Err(detail) => {
            return vec![Violation {
                kind: Kind::Malformed,
                time: None,
                ids: vec![],
                detail,
            }]
        }
    };
    let mut out = Vec::new();
    report.check_coverage(&mut out);
    report.check_axes(&mut out);
    report.check_deck(&mut out);
    report.check_moves(&mut out);
    report.check_carry(&mut out);
    report.check_fingers(&mut out);
    report.check_overlaps(&mut out);
    out
}

/// Panics with the list of violations unless the report passes [`check`].
#[track_caller]
pub fn assert_valid(report: &Value) {
    let violations = check(report);
    if !violations.is_empty() {
        let list: Vec<String> = violations.iter().map(|v| format!("  {v}")).collect();
        panic!(
            "the trajectory report breaks {} rule(s):\n{}",
            violations.len(),
            list.join("\n")
        );
    }
}

/// Whether two reports of one deck describe the same motion: every body's absolute origin agrees to
/// within [`SAME_MOTION_TOL`] at every segment boundary of either report and halfway between (up to
/// the makespan of `b`). Returns the first disagreement per body and axis; a malformed report or a
/// different set of bodies is one [`Kind::Malformed`] / [`Kind::NotSameMotion`] violation.
pub fn same_motion(a: &Value, b: &Value) -> Vec<Violation> {
    same_motion_within(a, b, SAME_MOTION_TOL)
}

/// [`same_motion`] with the origins allowed to differ by less than `tol` (mm): for a report of what
/// ran and the engine's timeline when a controller drifted, which agree at the instants the engine
/// read the controller and differ by less than the drift (plus the following-error limit) between.
pub fn same_motion_within(a: &Value, b: &Value, tol: f64) -> Vec<Violation> {
    let (ra, rb) = match (Report::parse(a), Report::parse(b)) {
        (Ok(ra), Ok(rb)) => (ra, rb),
        (Err(detail), _) | (_, Err(detail)) => {
            return vec![Violation {
                kind: Kind::Malformed,
                time: None,
                ids: vec![],
                detail,
            }]
        }
    };
    let ids = |r: &Report| r.bodies.iter().map(|b| b.id.clone()).collect::<Vec<_>>();
    if ids(&ra) != ids(&rb) {
        return vec![Violation {
            kind: Kind::NotSameMotion,
            time: None,
            ids: vec![],
            detail: format!(
                "the reports list different bodies: {:?} and {:?}",
                ids(&ra),
                ids(&rb)
            ),
        }];
    }
    let end = rb.makespan;
    let mut out = Vec::new();
    for (ba, bb) in ra.bodies.iter().zip(&rb.bodies) {
        for a in 0..3 {
            let mut ts = boundaries([ba.origin[a].as_slice(), bb.origin[a].as_slice()], end);
            let mids: Vec<f64> = ts.windows(2).map(|w| 0.5 * (w[0] + w[1])).collect();
            ts.extend(mids);
            ts.sort_by(f64::total_cmp);
            for t in ts {
                let (p, q) = (position_at(&ba.origin[a], t), position_at(&bb.origin[a], t));
                if (p - q).abs() >= tol || p.is_nan() != q.is_nan() {
                    out.push(Violation {
                        kind: Kind::NotSameMotion,
                        time: Some(t),
                        ids: vec![ba.id.clone()],
                        detail: format!("{}: the first report says {p}, the second {q}", AXES[a]),
                    });
                    break;
                }
            }
        }
    }
    out
}

/// Panics with the list of disagreements unless [`same_motion`] finds none.
#[track_caller]
pub fn assert_same_motion(a: &Value, b: &Value) {
    let violations = same_motion(a, b);
    if !violations.is_empty() {
        let list: Vec<String> = violations.iter().map(|v| format!("  {v}")).collect();
        panic!(
            "the engine's timeline and what the controllers ran are not one motion:\n{}",
            list.join("\n")
        );
    }
}

/// A body's absolute origin on `axis` (`"x"`, `"y"`, `"z"`) at time `t`, read from the report
/// (`None` if the report is malformed or has no such body).
pub fn position(report: &Value, id: &str, axis: &str, t: f64) -> Option<f64> {
    let report = Report::parse(report).ok()?;
    let a = AXES.iter().position(|x| *x == axis)?;
    let b = report.bodies.iter().find(|b| b.id == id)?;
    Some(position_at(&b.origin[a], t))
}

/// Exact `(min, max)` of a body's absolute origin on `axis` over `[t0, t1]`.
pub fn track_extremes(
    report: &Value,
    id: &str,
    axis: &str,
    t0: f64,
    t1: f64,
) -> Option<(f64, f64)> {
    let report = Report::parse(report).ok()?;
    let a = AXES.iter().position(|x| *x == axis)?;
    let b = report.bodies.iter().find(|b| b.id == id)?;
    let mut range = (f64::INFINITY, f64::NEG_INFINITY);
    for p in &b.origin[a] {
        let (s0, s1) = (p.t0.max(t0), p.t1.min(t1));
        if s1 < s0 {
            continue;
        }
        let (lo, _, hi, _) = extremes(&rebase(&p.c, s0 - p.t0), s1 - s0);
        range = (range.0.min(lo), range.1.max(hi));
    }
    (range.0 <= range.1).then_some(range)
}

// ---------------------------------------------------------------------------------------------------
// Cubic pieces

/// `p(t) = c0 + c1 τ + c2 τ² + c3 τ³`, `τ = t − t0`, on `[t0, t1]`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Piece {
    t0: f64,
    t1: f64,
    c: [f64; 4],
}

fn value(c: &[f64; 4], tau: f64) -> f64 {
    ((c[3] * tau + c[2]) * tau + c[1]) * tau + c[0]
}

fn speed(c: &[f64; 4], tau: f64) -> f64 {
    (3.0 * c[3] * tau + 2.0 * c[2]) * tau + c[1]
}

fn accel(c: &[f64; 4], tau: f64) -> f64 {
    6.0 * c[3] * tau + 2.0 * c[2]
}

/// The same polynomial expressed around `τ = d` (Taylor expansion at `d`).
fn rebase(c: &[f64; 4], d: f64) -> [f64; 4] {
    [value(c, d), speed(c, d), c[2] + 3.0 * c[3] * d, c[3]]
}

fn sub(a: &[f64; 4], b: &[f64; 4]) -> [f64; 4] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2], a[3] - b[3]]
}

/// Real roots of `a τ² + b τ + c` (none when all coefficients vanish).
fn quadratic_roots(a: f64, b: f64, c: f64) -> Vec<f64> {
    let scale = a.abs().max(b.abs()).max(c.abs());
    if scale == 0.0 {
        return vec![];
    }
    if a.abs() <= 1e-14 * scale {
        return if b != 0.0 { vec![-c / b] } else { vec![] };
    }
    let disc = b * b - 4.0 * a * c;
    if disc < 0.0 {
        return vec![];
    }
    let q = -0.5 * (b + b.signum() * disc.sqrt());
    if q == 0.0 {
        return vec![0.0];
    }
    vec![q / a, c / q]
}

/// Instants (relative τ in `[0, h]`) where `p` can take its extremes: the ends and the stationary points.
fn extreme_taus(c: &[f64; 4], h: f64) -> Vec<f64> {
    let mut taus = vec![0.0, h];
    for r in quadratic_roots(3.0 * c[3], 2.0 * c[2], c[1]) {
        if r > 0.0 && r < h {
            taus.push(r);
        }
    }
    taus
}

/// `(min, τ_min, max, τ_max)` of `p` on `[0, h]`, exactly.
fn extremes(c: &[f64; 4], h: f64) -> (f64, f64, f64, f64) {
    let mut lo = (f64::INFINITY, 0.0);
    let mut hi = (f64::NEG_INFINITY, 0.0);
    for tau in extreme_taus(c, h) {
        let v = value(c, tau);
        if v < lo.0 {
            lo = (v, tau);
        }
        if v > hi.0 {
            hi = (v, tau);
        }
    }
    (lo.0, lo.1, hi.0, hi.1)
}

/// `(max |p'|, τ)` on `[0, h]`: `p'` is a quadratic, extremes at the ends and where `p'' = 0`.
fn max_abs_speed(c: &[f64; 4], h: f64) -> (f64, f64) {
    let mut taus = vec![0.0, h];
    if c[3] != 0.0 {
        let r = -c[2] / (3.0 * c[3]);
        if r > 0.0 && r < h {
            taus.push(r);
        }
    }
    taus.into_iter()
        .map(|tau| (speed(c, tau).abs(), tau))
        .fold((0.0, 0.0), |a, b| if b.0 > a.0 { b } else { a })
}

/// `(max |p''|, τ)` on `[0, h]`: `p''` is linear, extremes at the ends.
fn max_abs_accel(c: &[f64; 4], h: f64) -> (f64, f64) {
    let (a0, a1) = (accel(c, 0.0).abs(), accel(c, h).abs());
    if a1 > a0 {
        (a1, h)
    } else {
        (a0, 0.0)
    }
}

/// The piece whose interval holds `t` (the later one at a shared boundary; clamped at the ends).
fn piece_at(track: &[Piece], t: f64) -> &Piece {
    let i = track.partition_point(|p| p.t0 <= t);
    &track[i.saturating_sub(1)]
}

/// Position at `t`, held at the track's ends outside it (a polynomial is not extrapolated).
fn position_at(track: &[Piece], t: f64) -> f64 {
    let p = piece_at(track, t);
    value(&p.c, t.clamp(p.t0, p.t1.max(p.t0)) - p.t0)
}

/// Sorted, deduplicated boundaries of all tracks, clamped to `[0, end]`.
fn boundaries<'a>(tracks: impl IntoIterator<Item = &'a [Piece]>, end: f64) -> Vec<f64> {
    let mut ts = vec![0.0, end];
    for track in tracks {
        for p in track {
            ts.push(p.t0.clamp(0.0, end));
            ts.push(p.t1.clamp(0.0, end));
        }
    }
    ts.sort_by(f64::total_cmp);
    ts.dedup();
    ts
}

/// Elementary intervals between consecutive boundaries; a single `[0, 0]` for a zero makespan.
fn intervals(ts: &[f64]) -> Vec<(f64, f64)> {
    if ts.len() < 2 {
        return vec![(ts[0], ts[0])];
    }
    ts.windows(2).map(|w| (w[0], w[1])).collect()
}

/// `a − b − offset` as pieces over the union of both tracks' boundaries (`b` absent = 0).
fn difference(a: &[Piece], b: Option<&[Piece]>, offset: f64, end: f64) -> Vec<Piece> {
    let mut tracks = vec![a];
    tracks.extend(b);
    intervals(&boundaries(tracks, end))
        .into_iter()
        .map(|(u0, u1)| {
            let mid = 0.5 * (u0 + u1);
            let pa = piece_at(a, mid);
            let mut c = rebase(&pa.c, u0 - pa.t0);
            if let Some(b) = b {
                let pb = piece_at(b, mid);
                c = sub(&c, &rebase(&pb.c, u0 - pb.t0));
            }
            c[0] -= offset;
            Piece { t0: u0, t1: u1, c }
        })
        .collect()
}

// ---------------------------------------------------------------------------------------------------
// The report, parsed by hand

#[derive(Clone, Copy, Debug)]
struct AxisLimits {
    range: [f64; 2],
    v_max: f64,
    a_max: f64,
}

#[derive(Debug)]
struct Body {
    id: String,
    parent: Option<usize>,
    mount: [f64; 3],
    min: [f64; 3],
    max: [f64; 3],
    clearance: f64,
    axes: [Option<AxisLimits>; 3],
    origin: [Vec<Piece>; 3],
    /// A pipetting channel (`channel: true`): it may enter objects' openings.
    channel: bool,
    /// A multi-channel head's tips (`tip_grid`): it may enter objects' openings with every tip.
    tip_grid: Option<TipGrid>,
    /// Its tips (`tips`): while one is on, the box's bottom is lower by its extension.
    tips: Vec<Tip>,
}

/// One tip on a channel as the report gives it.
#[derive(Debug, Clone, Copy)]
struct Tip {
    from: f64,
    until: Option<f64>,
    extension: f64,
    fit: f64,
}

impl Tip {
    /// How far the box's bottom is lowered at `t`: linear up to `extension` over `[from, from +
    /// fit]`, held, linear back to 0 over `[until, until + fit]`.
    fn at(&self, t: f64) -> f64 {
        let ramp = |x: f64| (x / self.fit).clamp(0.0, 1.0);
        let on = ramp(t - self.from);
        let off = self.until.map_or(0.0, |u| ramp(t - u));
        self.extension * (on - off).max(0.0)
    }

    /// The instants where the extension changes slope.
    fn breakpoints(&self) -> Vec<f64> {
        let mut v = vec![self.from, self.from + self.fit];
        if let Some(u) = self.until {
            v.extend([u, u + self.fit]);
        }
        v
    }
}

fn tips(b: &Value, at: &str) -> Result<Vec<Tip>, String> {
    let Some(list) = b.get("tips") else {
        return Ok(Vec::new());
    };
    array(list, &format!("{at}.tips"))?
        .iter()
        .enumerate()
        .map(|(k, t)| {
            let at = format!("{at}.tips[{k}]");
            let until = match t.get("until") {
                None | Some(Value::Null) => None,
                Some(v) => Some(num(v, &at)?),
            };
            let tip = Tip {
                from: num_at(t, "from", &at)?,
                until,
                extension: num_at(t, "extension", &at)?,
                fit: num_at(t, "fit", &at)?,
            };
            if tip.extension < 0.0 || tip.fit <= 0.0 {
                return Err(format!("{at}: extension must be >= 0 and fit > 0"));
            }
            Ok(tip)
        })
        .collect()
}

/// A head's tips as the report gives them (`bodies[].tip_grid`, relative to the body's origin):
/// tip (row r, column c) is centred at origin + `first` + (c · pitch x, −r · pitch y).
#[derive(Debug, Clone, Copy)]
struct TipGrid {
    rows: u32,
    columns: u32,
    pitch: [f64; 2],
    first: [f64; 2],
    footprint: [f64; 2],
}

fn tip_grid(g: &Value, at: &str) -> Result<TipGrid, String> {
    // The scene format's bounds (26 rows, 1000 columns): a report cannot make the checker try
    // more tips than a loadable scene has.
    let count = |key: &str, max: f64| -> Result<u32, String> {
        let n = num_at(g, key, at)?;
        if n >= 1.0 && n.fract() == 0.0 && n <= max {
            Ok(n as u32)
        } else {
            Err(format!("{at}.{key}: {n} is not a count in [1, {max}]"))
        }
    };
    let t = TipGrid {
        rows: count("rows", 26.0)?,
        columns: count("columns", 1000.0)?,
        pitch: pair2(g, "pitch", at)?,
        first: pair2(g, "first", at)?,
        footprint: pair2(g, "footprint", at)?,
    };
    if t.footprint.iter().any(|f| *f <= 0.0) {
        return Err(format!("{at}.footprint: both sizes must be > 0"));
    }
    Ok(t)
}

/// Whether every tip of `t` on a body whose origin is at `origin` (x, y), each grown by
/// `clearance`, lies inside one opening of `g` in the object `min`..`max` (by [`in_some_opening`],
/// so clear of the walls by more than [`LENGTH_TOL`]).
fn tips_in_openings(
    t: &TipGrid,
    origin: [f64; 2],
    clearance: f64,
    g: &Openings,
    min: &[f64; 3],
    max: &[f64; 3],
) -> bool {
    let (hx, hy) = (
        t.footprint[0] / 2.0 + clearance,
        t.footprint[1] / 2.0 + clearance,
    );
    (0..t.rows).all(|r| {
        (0..t.columns).all(|c| {
            let cx = origin[0] + t.first[0] + f64::from(c) * t.pitch[0];
            let cy = origin[1] + t.first[1] - f64::from(r) * t.pitch[1];
            in_some_opening(g, min, max, [cx - hx, cy - hy], [cx + hx, cy + hy])
        })
    })
}

/// An object's opening grid as the report gives it (relative to the object's box).
#[derive(Debug, Clone, Copy)]
struct Openings {
    rows: u32,
    columns: u32,
    pitch: [f64; 2],
    /// A1's centre from the box's left and rear edges.
    first: [f64; 2],
    footprint: [f64; 2],
    /// Height of the bottom above the box's min z.
    bottom: f64,
}

#[derive(Debug)]
struct Object {
    id: String,
    min: [f64; 3],
    max: [f64; 3],
    /// Min corner over time, for an object a gripper takes.
    track: Option<[Vec<Piece>; 3]>,
    holds: Vec<Hold>,
    /// Exemptions without a hold (`objects[].fingers`): body, interval.
    fingers: Vec<(usize, (f64, f64))>,
    openings: Option<Openings>,
}

/// One hold of an object by a gripper.
#[derive(Debug)]
struct Hold {
    by: usize,
    from: f64,
    until: f64,
    exempt: (f64, f64),
}

#[derive(Debug)]
struct Move {
    request: String,
    /// The addressed body; `None` only for a refused line of a report of what ran.
    device: Option<usize>,
    target: [Option<f64>; 3],
    start: f64,
    end: f64,
    /// In a report of what ran: `done`, `aborted`, `failed` or `refused`; `None` in a plan.
    outcome: Option<String>,
    /// In a report of what ran: how far the end may be off the target (a drift the controller
    /// reported; 0 when absent).
    tolerance: f64,
}

#[derive(Debug)]
struct Report {
    makespan: f64,
    deck_min: [f64; 3],
    deck_max: [f64; 3],
    objects: Vec<Object>,
    bodies: Vec<Body>,
    moves: Vec<Move>,
}

fn get<'a>(v: &'a Value, key: &str, at: &str) -> Result<&'a Value, String> {
    v.get(key)
        .ok_or_else(|| format!("{at}: missing key `{key}`"))
}

fn num(v: &Value, at: &str) -> Result<f64, String> {
    match v.as_f64() {
        Some(x) if x.is_finite() => Ok(x),
        _ => Err(format!("{at}: expected a finite number, found {v}")),
    }
}

fn num_at(v: &Value, key: &str, at: &str) -> Result<f64, String> {
    num(get(v, key, at)?, &format!("{at}.{key}"))
}

fn array<'a>(v: &'a Value, at: &str) -> Result<&'a Vec<Value>, String> {
    v.as_array()
        .ok_or_else(|| format!("{at}: expected an array, found {v}"))
}

fn vec3(v: &Value, at: &str) -> Result<[f64; 3], String> {
    let a = array(v, at)?;
    if a.len() != 3 {
        return Err(format!("{at}: expected 3 numbers, found {}", a.len()));
    }
    Ok([
        num(&a[0], &format!("{at}[0]"))?,
        num(&a[1], &format!("{at}[1]"))?,
        num(&a[2], &format!("{at}[2]"))?,
    ])
}

fn string(v: &Value, key: &str, at: &str) -> Result<String, String> {
    get(v, key, at)?
        .as_str()
        .map(str::to_owned)
        .ok_or_else(|| format!("{at}.{key}: expected a string"))
}

/// Per-axis segment lists `{x, y, z}` of an `origin` value.
fn track(origin_v: &Value, at: &str) -> Result<[Vec<Piece>; 3], String> {
    let mut origin: [Vec<Piece>; 3] = Default::default();
    for a in 0..3 {
        let oat = format!("{at}.{}", AXES[a]);
        let segs = array(get(origin_v, AXES[a], at)?, &oat)?;
        if segs.is_empty() {
            return Err(format!("{oat}: no segments"));
        }
        for (k, s) in segs.iter().enumerate() {
            let sat = format!("{oat}[{k}]");
            let c = array(get(s, "c", &sat)?, &sat)?;
            if c.is_empty() || c.len() > 4 {
                return Err(format!(
                    "{sat}.c: expected 1 to 4 coefficients, found {}",
                    c.len()
                ));
            }
            let mut coeffs = [0.0; 4];
            for (j, x) in c.iter().enumerate() {
                coeffs[j] = num(x, &format!("{sat}.c[{j}]"))?;
            }
            origin[a].push(Piece {
                t0: num_at(s, "t0", &sat)?,
                t1: num_at(s, "t1", &sat)?,
                c: coeffs,
            });
        }
    }
    Ok(origin)
}

fn pair2(v: &Value, key: &str, at: &str) -> Result<[f64; 2], String> {
    let a = array(get(v, key, at)?, &format!("{at}.{key}"))?;
    if a.len() != 2 {
        return Err(format!("{at}.{key}: expected 2 numbers"));
    }
    Ok([num(&a[0], at)?, num(&a[1], at)?])
}

fn openings(g: &Value, at: &str) -> Result<Openings, String> {
    let count = |key: &str| -> Result<u32, String> {
        let n = num_at(g, key, at)?;
        if n >= 1.0 && n.fract() == 0.0 && n <= 1e6 {
            Ok(n as u32)
        } else {
            Err(format!("{at}.{key}: {n} is not a count >= 1"))
        }
    };
    Ok(Openings {
        rows: count("rows")?,
        columns: count("columns")?,
        pitch: pair2(g, "pitch", at)?,
        first: pair2(g, "first", at)?,
        footprint: pair2(g, "footprint", at)?,
        bottom: num_at(g, "bottom", at)?,
    })
}

/// Whether the footprint `[lo, hi]` (x, y) lies inside one opening of `g` in the object `min`..`max`
/// clear of its walls by more than [`LENGTH_TOL`] (touching a wall collides, so near-touching is not
/// given the benefit of the doubt): every opening is tried.
fn in_some_opening(
    g: &Openings,
    min: &[f64; 3],
    max: &[f64; 3],
    lo: [f64; 2],
    hi: [f64; 2],
) -> bool {
    (0..g.rows).any(|r| {
        (0..g.columns).any(|c| {
            let cx = min[0] + g.first[0] + f64::from(c) * g.pitch[0];
            let cy = max[1] - g.first[1] - f64::from(r) * g.pitch[1];
            let (hx, hy) = (g.footprint[0] / 2.0, g.footprint[1] / 2.0);
            lo[0] > cx - hx + LENGTH_TOL
                && hi[0] < cx + hx - LENGTH_TOL
                && lo[1] > cy - hy + LENGTH_TOL
                && hi[1] < cy + hy - LENGTH_TOL
        })
    })
}

fn axis_index(name: &str, at: &str) -> Result<usize, String> {
    AXES.iter()
        .position(|a| *a == name)
        .ok_or_else(|| format!("{at}: unknown axis `{name}` (expected x, y or z)"))
}

fn boxed(v: &Value, at: &str) -> Result<([f64; 3], [f64; 3]), String> {
    let min = vec3(get(v, "min", at)?, &format!("{at}.min"))?;
    let max = vec3(get(v, "max", at)?, &format!("{at}.max"))?;
    if (0..3).any(|a| min[a] > max[a]) {
        return Err(format!("{at}: min {min:?} exceeds max {max:?}"));
    }
    Ok((min, max))
}

impl Report {
    fn parse(v: &Value) -> Result<Report, String> {
        let schema = get(v, "schema", "report")?;
        if schema.as_str() != Some("gantry.trajectory/1") {
            return Err(format!(
                "report.schema: expected \"gantry.trajectory/1\", found {schema}"
            ));
        }
        let makespan = num_at(v, "makespan", "report")?;
        if makespan < 0.0 {
            return Err(format!("report.makespan: {makespan} is negative"));
        }
        let (deck_min, deck_max) = boxed(get(v, "deck", "report")?, "report.deck")?;

        let raw_bodies = array(get(v, "bodies", "report")?, "report.bodies")?;
        let ids: Vec<String> = raw_bodies
            .iter()
            .enumerate()
            .map(|(i, b)| string(b, "id", &format!("bodies[{i}]")))
            .collect::<Result<_, _>>()?;
        let index = |id: &str, at: &str| {
            ids.iter()
                .position(|x| x == id)
                .ok_or_else(|| format!("{at}: unknown body `{id}`"))
        };
        let mut bodies = Vec::new();
        for (i, b) in raw_bodies.iter().enumerate() {
            let at = format!("bodies[{i}] `{}`", ids[i]);
            let parent = match get(b, "parent", &at)? {
                Value::Null => None,
                Value::String(p) => Some(index(p, &format!("{at}.parent"))?),
                other => {
                    return Err(format!(
                        "{at}.parent: expected a string or null, found {other}"
                    ))
                }
            };
            let (min, max) = boxed(get(b, "box", &at)?, &format!("{at}.box"))?;
            let clearance = num_at(b, "clearance", &at)?;
            if clearance < 0.0 {
                return Err(format!("{at}.clearance: {clearance} is negative"));
            }
            // A drift the engine took as truth uses up that much of the clearance.
            let drift = match b.get("drift") {
                None | Some(Value::Null) => 0.0,
                Some(x) => {
                    let d = num(x, &format!("{at}.drift"))?;
                    if d.is_nan() || d < 0.0 {
                        return Err(format!("{at}.drift: expected a length ≥ 0, found {d}"));
                    }
                    d
                }
            };
            let clearance = (clearance - drift).max(0.0);
            let mut axes = [None; 3];
            let raw_axes = get(b, "axes", &at)?
                .as_object()
                .ok_or_else(|| format!("{at}.axes: expected an object"))?;
            for (name, lim) in raw_axes {
                let aat = format!("{at}.axes.{name}");
                let a = axis_index(name, &aat)?;
                let range = array(get(lim, "range", &aat)?, &aat)?;
                if range.len() != 2 {
                    return Err(format!("{aat}.range: expected 2 numbers"));
                }
                axes[a] = Some(AxisLimits {
                    range: [num(&range[0], &aat)?, num(&range[1], &aat)?],
                    v_max: num_at(lim, "v_max", &aat)?,
                    a_max: num_at(lim, "a_max", &aat)?,
                });
            }
            let origin = track(get(b, "origin", &at)?, &format!("{at}.origin"))?;
            bodies.push(Body {
                id: ids[i].clone(),
                parent,
                mount: vec3(get(b, "mount", &at)?, &format!("{at}.mount"))?,
                min,
                max,
                clearance,
                axes,
                origin,
                tips: tips(b, &at)?,
                tip_grid: match b.get("tip_grid") {
                    None | Some(Value::Null) => None,
                    Some(g) => Some(tip_grid(g, &format!("{at}.tip_grid"))?),
                },
                channel: match b.get("channel") {
                    None | Some(Value::Null) => false,
                    Some(Value::Bool(c)) => *c,
                    Some(other) => {
                        return Err(format!("{at}.channel: expected a boolean, found {other}"))
                    }
                },
            });
        }
        // Parent chains must end (no cycles), or "related" has no meaning.
        for (i, b) in bodies.iter().enumerate() {
            let mut p = b.parent;
            let mut steps = 0;
            while let Some(q) = p {
                steps += 1;
                if steps > bodies.len() {
                    return Err(format!("bodies[{i}] `{}`: parent chain has a cycle", b.id));
                }
                p = bodies[q].parent;
            }
        }

        let mut objects = Vec::new();
        for (i, o) in array(get(v, "objects", "report")?, "report.objects")?
            .iter()
            .enumerate()
        {
            let at = format!("objects[{i}]");
            let (min, max) = boxed(o, &at)?;
            let track = match o.get("origin") {
                None | Some(Value::Null) => None,
                Some(t) => Some(track(t, &format!("{at}.origin"))?),
            };
            let mut holds = Vec::new();
            if let Some(c) = o.get("carried") {
                for (k, h) in array(c, &format!("{at}.carried"))?.iter().enumerate() {
                    let hat = format!("{at}.carried[{k}]");
                    let by = string(h, "by", &hat)?;
                    let until = match get(h, "until", &hat)? {
                        Value::Null => makespan,
                        u => num(u, &format!("{hat}.until"))?,
                    };
                    let ex = array(get(h, "exempt", &hat)?, &format!("{hat}.exempt"))?;
                    if ex.len() != 2 {
                        return Err(format!("{hat}.exempt: expected 2 numbers"));
                    }
                    holds.push(Hold {
                        by: index(&by, &format!("{hat}.by"))?,
                        from: num_at(h, "from", &hat)?,
                        until,
                        exempt: (num(&ex[0], &hat)?, num(&ex[1], &hat)?),
                    });
                }
            }
            let mut fingers = Vec::new();
            if let Some(f) = o.get("fingers") {
                for (k, e) in array(f, &format!("{at}.fingers"))?.iter().enumerate() {
                    let fat = format!("{at}.fingers[{k}]");
                    let by = string(e, "by", &fat)?;
                    let ex = array(get(e, "exempt", &fat)?, &format!("{fat}.exempt"))?;
                    if ex.len() != 2 {
                        return Err(format!("{fat}.exempt: expected 2 numbers"));
                    }
                    fingers.push((
                        index(&by, &format!("{fat}.by"))?,
                        (num(&ex[0], &fat)?, num(&ex[1], &fat)?),
                    ));
                }
            }
            if !holds.is_empty() && track.is_none() {
                return Err(format!("{at}: carried but has no origin"));
            }
            let openings = match o.get("openings") {
                None | Some(Value::Null) => None,
                Some(g) => Some(openings(g, &format!("{at}.openings"))?),
            };
            objects.push(Object {
                id: string(o, "id", &at)?,
                min,
                max,
                track,
                holds,
                fingers,
                openings,
            });
        }

        let mut moves = Vec::new();
        for (i, m) in array(get(v, "moves", "report")?, "report.moves")?
            .iter()
            .enumerate()
        {
            let at = format!("moves[{i}]");
            let device = string(m, "device", &at)?;
            let mut target = [None; 3];
            let raw_target = get(m, "target", &at)?
                .as_object()
                .ok_or_else(|| format!("{at}.target: expected an object"))?;
            for (name, x) in raw_target {
                let tat = format!("{at}.target.{name}");
                target[axis_index(name, &tat)?] = Some(num(x, &tat)?);
            }
            let outcome = match m.get("outcome") {
                None | Some(Value::Null) => None,
                Some(Value::String(o))
                    if ["done", "aborted", "failed", "refused"].contains(&o.as_str()) =>
                {
                    Some(o.clone())
                }
                Some(other) => {
                    return Err(format!(
                        "{at}.outcome: expected done, aborted, failed or refused, found {other}"
                    ))
                }
            };
            // A move that did not run to its end may name no device: a refused line (a misspelt
            // name, an object) or a transfer aborted before the engine chose its gripper.
            let device = match index(&device, &format!("{at}.device")) {
                Ok(d) => Some(d),
                Err(_) if outcome.as_deref().is_some_and(|o| o != "done") => None,
                Err(e) => return Err(e),
            };
            let tolerance = match m.get("tolerance") {
                None | Some(Value::Null) => 0.0,
                Some(x) => {
                    let tol = num(x, &format!("{at}.tolerance"))?;
                    if tol.is_nan() || tol < 0.0 {
                        return Err(format!(
                            "{at}.tolerance: expected a length ≥ 0, found {tol}"
                        ));
                    }
                    tol
                }
            };
            moves.push(Move {
                request: string(m, "request", &at)?,
                device,
                target,
                start: num_at(m, "start", &at)?,
                end: num_at(m, "end", &at)?,
                outcome,
                tolerance,
            });
        }
        Ok(Report {
            makespan,
            deck_min,
            deck_max,
            objects,
            bodies,
            moves,
        })
    }

    /// Whether one body is an ancestor of the other (they never collide with each other).
    fn related(&self, i: usize, j: usize) -> bool {
        let is_ancestor = |a: usize, mut b: usize| {
            while let Some(p) = self.bodies[b].parent {
                if p == a {
                    return true;
                }
                b = p;
            }
            false
        };
        is_ancestor(i, j) || is_ancestor(j, i)
    }

    fn check_coverage(&self, out: &mut Vec<Violation>) {
        let tracks = self.bodies.iter().map(|b| (&b.id, &b.origin)).chain(
            self.objects
                .iter()
                .filter_map(|o| o.track.as_ref().map(|t| (&o.id, t))),
        );
        for (id, origin) in tracks {
            for a in 0..3 {
                let track = &origin[a];
                let ids = vec![id.clone()];
                let mut fail = |time: f64, detail: String| {
                    out.push(Violation {
                        kind: Kind::Coverage,
                        time: Some(time),
                        ids: ids.clone(),
                        detail: format!("origin.{}: {detail}", AXES[a]),
                    })
                };
                if track[0].t0.abs() > TIME_TOL {
                    fail(
                        track[0].t0,
                        format!("first segment starts at {} instead of 0", track[0].t0),
                    );
                }
                let last = track[track.len() - 1].t1;
                if (last - self.makespan).abs() > TIME_TOL {
                    fail(
                        last,
                        format!(
                            "last segment ends at {last} instead of the makespan {}",
                            self.makespan
                        ),
                    );
                }
                for (k, p) in track.iter().enumerate() {
                    if p.t1 < p.t0 {
                        fail(
                            p.t0,
                            format!("segment {k} ends at {} before it starts", p.t1),
                        );
                    }
                }
                for (k, w) in track.windows(2).enumerate() {
                    let (p, q) = (&w[0], &w[1]);
                    if (q.t0 - p.t1).abs() > TIME_TOL {
                        fail(
                            p.t1,
                            format!(
                                "segment {} starts at {} but segment {k} ends at {}",
                                k + 1,
                                q.t0,
                                p.t1
                            ),
                        );
                        continue;
                    }
                    let (end, start) = (value(&p.c, p.t1 - p.t0), q.c[0]);
                    if (end - start).abs() > LENGTH_TOL {
                        fail(
                            q.t0,
                            format!(
                                "position jumps from {end} to {start} between segments {k} and {}",
                                k + 1
                            ),
                        );
                    }
                }
            }
        }
    }

    /// Own-axis value pieces of body `i` on axis `a`: absolute − parent's absolute − mount.
    fn own(&self, i: usize, a: usize) -> Vec<Piece> {
        let b = &self.bodies[i];
        let parent = b.parent.map(|p| self.bodies[p].origin[a].as_slice());
        difference(&b.origin[a], parent, b.mount[a], self.makespan)
    }

    fn check_axes(&self, out: &mut Vec<Violation>) {
        for (i, b) in self.bodies.iter().enumerate() {
            for a in 0..3 {
                let own = self.own(i, a);
                let name = AXES[a];
                let ids = vec![b.id.clone()];
                let Some(lim) = b.axes[a] else {
                    // Rigidly attached: the own value is 0 throughout.
                    let worst = own
                        .iter()
                        .map(|p| {
                            let (lo, tlo, hi, thi) = extremes(&p.c, p.t1 - p.t0);
                            if hi.abs() > lo.abs() {
                                (hi, p.t0 + thi)
                            } else {
                                (lo, p.t0 + tlo)
                            }
                        })
                        .fold(
                            (0.0f64, 0.0),
                            |w, x| if x.0.abs() > w.0.abs() { x } else { w },
                        );
                    if worst.0.abs() > LENGTH_TOL {
                        out.push(Violation {
                            kind: Kind::Drift,
                            time: Some(worst.1),
                            ids,
                            detail: format!("does not own {name} but moves {} mm relative to its parent and mount", worst.0),
                        });
                    }
                    continue;
                };
                let mut below: Option<(f64, f64)> = None;
                let mut above: Option<(f64, f64)> = None;
                let mut fast: Option<(f64, f64)> = None;
                let mut hard: Option<(f64, f64)> = None;
                let worse = |slot: &mut Option<(f64, f64)>, excess: f64, t: f64| {
                    if slot.is_none_or(|s| excess > s.0) {
                        *slot = Some((excess, t));
                    }
                };
                let v_lim = lim.v_max * (1.0 + LIMIT_TOL);
                let a_lim = lim.a_max * (1.0 + LIMIT_TOL);
                for p in &own {
                    let h = p.t1 - p.t0;
                    let (lo, tlo, hi, thi) = extremes(&p.c, h);
                    if lo < lim.range[0] - LENGTH_TOL {
                        worse(&mut below, lim.range[0] - lo, p.t0 + tlo);
                    }
                    if hi > lim.range[1] + LENGTH_TOL {
                        worse(&mut above, hi - lim.range[1], p.t0 + thi);
                    }
                    let (v, tv) = max_abs_speed(&p.c, h);
                    if v > v_lim {
                        worse(&mut fast, v, p.t0 + tv);
                    }
                    let (acc, ta) = max_abs_accel(&p.c, h);
                    if acc > a_lim {
                        worse(&mut hard, acc, p.t0 + ta);
                    }
                }
                if let Some((ex, t)) = below {
                    out.push(Violation {
                        kind: Kind::OutOfRange,
                        time: Some(t),
                        ids: ids.clone(),
                        detail: format!("own {name} goes {ex} mm below its range {:?}", lim.range),
                    });
                }
                if let Some((ex, t)) = above {
                    out.push(Violation {
                        kind: Kind::OutOfRange,
                        time: Some(t),
                        ids: ids.clone(),
                        detail: format!("own {name} goes {ex} mm above its range {:?}", lim.range),
                    });
                }
                if let Some((v, t)) = fast {
                    out.push(Violation {
                        kind: Kind::OverSpeed,
                        time: Some(t),
                        ids: ids.clone(),
                        detail: format!("own {name} speed {v} mm/s exceeds v_max {}", lim.v_max),
                    });
                }
                if let Some((acc, t)) = hard {
                    out.push(Violation {
                        kind: Kind::OverAcceleration,
                        time: Some(t),
                        ids: ids.clone(),
                        detail: format!(
                            "own {name} acceleration {acc} mm/s² exceeds a_max {}",
                            lim.a_max
                        ),
                    });
                }
                // At rest where the plan starts and where the last motion ends.
                let rest = [(0.0, own[0].c[1]), {
                    let p = &own[own.len() - 1];
                    (self.makespan, speed(&p.c, p.t1 - p.t0))
                }];
                for (t, v) in rest {
                    if v.abs() > LIMIT_TOL * lim.v_max.max(1.0) {
                        out.push(Violation {
                            kind: Kind::NotAtRest,
                            time: Some(t),
                            ids: ids.clone(),
                            detail: format!("own {name} velocity is {v} mm/s"),
                        });
                    }
                }
                // The velocity is continuous where pieces meet.
                let jump_tol = LIMIT_TOL * lim.v_max.max(1.0);
                for w in own.windows(2) {
                    let (p, q) = (&w[0], &w[1]);
                    let (v0, v1) = (speed(&p.c, p.t1 - p.t0), q.c[1]);
                    if (v1 - v0).abs() > jump_tol {
                        out.push(Violation {
                            kind: Kind::OverAcceleration,
                            time: Some(q.t0),
                            ids: ids.clone(),
                            detail: format!("own {name} velocity jumps from {v0} to {v1} mm/s (infinite acceleration)"),
                        });
                        break;
                    }
                }
            }
        }
    }

    fn check_deck(&self, out: &mut Vec<Violation>) {
        for b in &self.bodies {
            for a in 0..3 {
                let mut low: Option<(f64, f64)> = None;
                let mut high: Option<(f64, f64)> = None;
                for p in &b.origin[a] {
                    let (lo, tlo, hi, thi) = extremes(&p.c, (p.t1 - p.t0).max(0.0));
                    let under = self.deck_min[a] - (b.min[a] + lo);
                    if under > LENGTH_TOL && low.is_none_or(|l| under > l.0) {
                        low = Some((under, p.t0 + tlo));
                    }
                    let over = b.max[a] + hi - self.deck_max[a];
                    if over > LENGTH_TOL && high.is_none_or(|h| over > h.0) {
                        high = Some((over, p.t0 + thi));
                    }
                }
                for (ex, t, side) in low
                    .map(|(e, t)| (e, t, "below"))
                    .into_iter()
                    .chain(high.map(|(e, t)| (e, t, "above")))
                {
                    out.push(Violation {
                        kind: Kind::OutsideDeck,
                        time: Some(t),
                        ids: vec![b.id.clone()],
                        detail: format!("box sticks out {ex} mm {side} the deck on {}", AXES[a]),
                    });
                }
            }
        }
    }

    fn check_moves(&self, out: &mut Vec<Violation>) {
        for m in &self.moves {
            let ids = vec![
                m.device
                    .map_or_else(|| "-".to_owned(), |d| self.bodies[d].id.clone()),
                m.request.clone(),
            ];
            if m.end < m.start - TIME_TOL || m.start < -TIME_TOL || m.end > self.makespan + TIME_TOL
            {
                out.push(Violation {
                    kind: Kind::MoveWindow,
                    time: Some(m.start),
                    ids: ids.clone(),
                    detail: format!(
                        "window [{}, {}] is not inside [0, {}]",
                        m.start, m.end, self.makespan
                    ),
                });
            }
            // Targets hold for planned moves and for moves that ran to their end; an aborted,
            // failed or refused one ends wherever it stopped.
            let Some(body) = m.device.map(|d| &self.bodies[d]) else {
                continue;
            };
            if m.outcome.as_deref().is_some_and(|o| o != "done") {
                continue;
            }
            for a in 0..3 {
                let Some(target) = m.target[a] else { continue };
                let at = position_at(&body.origin[a], m.end);
                if (at - target).abs() > LENGTH_TOL + m.tolerance {
                    out.push(Violation {
                        kind: Kind::TargetMissed,
                        time: Some(m.end),
                        ids: ids.clone(),
                        detail: format!(
                            "absolute {} is {at} at the move's end, target {target}",
                            AXES[a]
                        ),
                    });
                }
            }
        }
    }

    /// An exemption without a hold (`objects[].fingers`) excuses only a gripper that goes straight
    /// down or up into a resting object: during it the gripper's absolute x and y stay where they
    /// are and no gripper holds the object. Otherwise its overlaps are reported as such.
    fn check_fingers(&self, out: &mut Vec<Violation>) {
        for o in &self.objects {
            for &(by, (e0, e1)) in &o.fingers {
                let b = &self.bodies[by];
                let ids = vec![b.id.clone(), o.id.clone()];
                if let Some(h) = o.holds.iter().find(|h| h.from < e1 && e0 < h.until) {
                    out.push(Violation {
                        kind: Kind::ObjectOverlap,
                        time: Some(h.from.max(e0)),
                        ids: ids.clone(),
                        detail: format!(
                            "exemption [{e0:.6}, {e1:.6}] of `{}` while `{}` holds the object",
                            b.id, self.bodies[h.by].id
                        ),
                    });
                }
                for a in 0..2 {
                    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
                    for p in b.origin[a].iter().filter(|p| p.t1 >= e0 && p.t0 <= e1) {
                        let u0 = p.t0.max(e0);
                        let u1 = p.t1.min(e1).max(u0);
                        let (min, _, max, _) = extremes(&rebase(&p.c, u0 - p.t0), u1 - u0);
                        lo = lo.min(min);
                        hi = hi.max(max);
                    }
                    if hi - lo > LENGTH_TOL {
                        out.push(Violation {
                            kind: Kind::ObjectOverlap,
                            time: Some(e0),
                            ids: ids.clone(),
                            detail: format!(
                                "moves {:.6e} mm on {} during its exemption [{e0:.6}, {e1:.6}] \
                                 without a hold: only straight down or up is excused",
                                hi - lo,
                                AXES[a]
                            ),
                        });
                        break;
                    }
                }
            }
        }
    }

    fn check_carry(&self, out: &mut Vec<Violation>) {
        for o in &self.objects {
            let Some(track) = &o.track else { continue };
            let mut ts: Vec<f64> = vec![0.0, self.makespan];
            for h in &o.holds {
                ts.push(h.from.clamp(0.0, self.makespan));
                ts.push(h.until.clamp(0.0, self.makespan));
            }
            let mut tracks: Vec<&[Piece]> = track.iter().map(Vec::as_slice).collect();
            for h in &o.holds {
                tracks.extend(self.bodies[h.by].origin.iter().map(Vec::as_slice));
            }
            ts.extend(boundaries(tracks, self.makespan));
            ts.sort_by(f64::total_cmp);
            ts.dedup();
            for (u0, u1) in intervals(&ts) {
                let mid = 0.5 * (u0 + u1);
                let holder = o.holds.iter().find(|h| h.from <= mid && mid < h.until);
                for a in 0..3 {
                    let p = piece_at(&track[a], mid);
                    let mut c = rebase(&p.c, u0 - p.t0);
                    let mut reference = None;
                    if let Some(h) = holder {
                        let g = &self.bodies[h.by].origin[a];
                        let pg = piece_at(g, mid);
                        c = sub(&c, &rebase(&pg.c, u0 - pg.t0));
                        reference = Some(position_at(&track[a], h.from) - position_at(g, h.from));
                    }
                    let h = u1 - u0;
                    let (min, _, max, _) = extremes(&c, h);
                    let drift = match reference {
                        Some(r) => (max - r).abs().max((min - r).abs()),
                        None => max - min,
                    };
                    if drift > LENGTH_TOL {
                        let mut ids = vec![o.id.clone()];
                        let detail = match holder {
                            Some(hh) => {
                                ids.push(self.bodies[hh.by].id.clone());
                                format!(
                                    "moves by {drift:.6e} on {} relative to the gripper holding it",
                                    AXES[a]
                                )
                            }
                            None => {
                                format!(
                                    "moves by {drift:.6e} on {} while no gripper holds it",
                                    AXES[a]
                                )
                            }
                        };
                        out.push(Violation {
                            kind: Kind::CarryDrift,
                            time: Some(u0),
                            ids,
                            detail,
                        });
                        break;
                    }
                }
            }
        }
    }

    fn check_overlaps(&self, out: &mut Vec<Violation>) {
        // Every pair that must never overlap, with the open interval (L, U) of the relative position
        // D = x_first − x_other per axis (a static object's x is 0) in which the grown boxes overlap
        // on that axis. A body's x is its origin, a carried object's its min corner.
        #[derive(Clone, Copy)]
        enum Party {
            Body(usize),
            Static(usize),
            Moving(usize),
        }
        struct Pair {
            first: Party,
            other: Party,
            lo: [f64; 3],
            hi: [f64; 3],
            /// Intervals in which the pair may overlap (a gripper around the object it holds).
            exempt: Vec<(f64, f64)>,
            /// A channel and an object with openings: the grid, `hi[2]` for the floor, and until
            /// when the openings apply (a static object: always; one a gripper takes: until the
            /// first grip, while it stands where the scene put it).
            openings: Option<(Openings, f64, f64)>,
        }
        let size = |o: &Object| -> [f64; 3] { std::array::from_fn(|a| o.max[a] - o.min[a]) };
        let mut pairs = Vec::new();
        for (i, bi) in self.bodies.iter().enumerate() {
            for (j, bj) in self.bodies.iter().enumerate().skip(i + 1) {
                if self.related(i, j) {
                    continue;
                }
                let c = bi.clearance + bj.clearance;
                pairs.push(Pair {
                    first: Party::Body(i),
                    other: Party::Body(j),
                    lo: std::array::from_fn(|a| bj.min[a] - bi.max[a] - c),
                    hi: std::array::from_fn(|a| bj.max[a] - bi.min[a] + c),
                    exempt: Vec::new(),
                    openings: None,
                });
            }
            for (k, o) in self.objects.iter().enumerate() {
                let c = bi.clearance;
                if o.track.is_none() {
                    pairs.push(Pair {
                        first: Party::Body(i),
                        other: Party::Static(k),
                        lo: std::array::from_fn(|a| o.min[a] - bi.max[a] - c),
                        hi: std::array::from_fn(|a| o.max[a] - bi.min[a] + c),
                        exempt: o
                            .fingers
                            .iter()
                            .filter(|(by, _)| *by == i || self.related(i, *by))
                            .map(|(_, e)| *e)
                            .collect(),
                        openings: o
                            .openings
                            .filter(|_| bi.channel || bi.tip_grid.is_some())
                            .map(|g| (g, o.min[2] + g.bottom - bi.min[2] + c, f64::INFINITY)),
                    });
                    continue;
                }
                let s = size(o);
                pairs.push(Pair {
                    first: Party::Body(i),
                    other: Party::Moving(k),
                    lo: std::array::from_fn(|a| -bi.max[a] - c),
                    hi: std::array::from_fn(|a| s[a] - bi.min[a] + c),
                    exempt: o
                        .holds
                        .iter()
                        .filter(|h| h.by == i || self.related(i, h.by))
                        .map(|h| h.exempt)
                        .chain(
                            o.fingers
                                .iter()
                                .filter(|(by, _)| *by == i || self.related(i, *by))
                                .map(|(_, e)| *e),
                        )
                        .collect(),
                    // Before its first grip the object stands at its box of t = 0: its openings
                    // apply as for a static object (in the frame of its min corner).
                    openings: o
                        .openings
                        .filter(|_| bi.channel || bi.tip_grid.is_some())
                        .map(|g| {
                            let first_grip =
                                o.holds.iter().map(|h| h.from).fold(f64::INFINITY, f64::min);
                            (g, g.bottom - bi.min[2] + c, first_grip)
                        }),
                });
            }
        }
        for (k, ok) in self.objects.iter().enumerate() {
            if ok.track.is_none() {
                continue;
            }
            let sk = size(ok);
            for (j, oj) in self.objects.iter().enumerate() {
                if j == k || (oj.track.is_some() && j < k) {
                    continue;
                }
                let (other, lo, hi) = if oj.track.is_none() {
                    (
                        Party::Static(j),
                        std::array::from_fn(|a| oj.min[a] - sk[a]),
                        oj.max,
                    )
                } else {
                    let sj = size(oj);
                    (Party::Moving(j), std::array::from_fn(|a| -sk[a]), sj)
                };
                pairs.push(Pair {
                    first: Party::Moving(k),
                    other,
                    lo,
                    hi,
                    exempt: Vec::new(),
                    openings: None,
                });
            }
        }
        // Per pair: the first overlap (time) and the deepest one seen at the samples (depth, time).
        let mut found: Vec<Option<(f64, f64, f64)>> = vec![None; pairs.len()];

        // Elementary pieces between the segment boundaries of all bodies and carried objects (and the
        // ends of exempt intervals); within a piece everything moves along one cubic per axis. Each
        // piece is cut into sample intervals of at most SAMPLE_STEP.
        let tracks = self
            .bodies
            .iter()
            .flat_map(|b| b.origin.iter().map(Vec::as_slice))
            .chain(
                self.objects
                    .iter()
                    .filter_map(|o| o.track.as_ref())
                    .flat_map(|t| t.iter().map(Vec::as_slice)),
            );
        let mut ts = boundaries(tracks, self.makespan);
        for h in self.objects.iter().flat_map(|o| o.holds.iter()) {
            if h.from > 0.0 && h.from < self.makespan {
                ts.push(h.from);
            }
        }
        for t in self.bodies.iter().flat_map(|b| b.tips.iter()) {
            ts.extend(
                t.breakpoints()
                    .into_iter()
                    .filter(|x| *x > 0.0 && *x < self.makespan),
            );
        }
        for p in &pairs {
            for (e0, e1) in &p.exempt {
                ts.push(e0.clamp(0.0, self.makespan));
                ts.push(e1.clamp(0.0, self.makespan));
            }
        }
        ts.sort_by(f64::total_cmp);
        ts.dedup();
        let mut local = vec![[[0.0; 4]; 3]; self.bodies.len()];
        let mut local_obj = vec![[[0.0; 4]; 3]; self.objects.len()];
        for (u0, u1) in intervals(&ts) {
            let mid = 0.5 * (u0 + u1);
            for (k, b) in self.bodies.iter().enumerate() {
                for a in 0..3 {
                    let p = piece_at(&b.origin[a], mid);
                    local[k][a] = rebase(&p.c, u0 - p.t0);
                }
            }
            for (k, o) in self.objects.iter().enumerate() {
                if let Some(t) = &o.track {
                    for a in 0..3 {
                        let p = piece_at(&t[a], mid);
                        local_obj[k][a] = rebase(&p.c, u0 - p.t0);
                    }
                }
            }
            // Each body's tip extension on this piece: it is linear between breakpoints, so its
            // largest value is at an end (the box taken at its longest: never less than it is).
            let ext: Vec<f64> = self
                .bodies
                .iter()
                .map(|b| {
                    b.tips
                        .iter()
                        .map(|t| t.at(u0).max(t.at(u1)))
                        .fold(0.0, f64::max)
                })
                .collect();
            let h = u1 - u0;
            let steps = ((h / SAMPLE_STEP).ceil() as usize).max(1);
            let sample = |k: usize| {
                if k == steps {
                    h
                } else {
                    k as f64 * SAMPLE_STEP
                }
            };
            let at = |p: Party, a: usize| -> [f64; 4] {
                match p {
                    Party::Body(i) => local[i][a],
                    Party::Moving(k) => local_obj[k][a],
                    Party::Static(_) => [0.0; 4],
                }
            };
            for (n, pair) in pairs.iter().enumerate() {
                if pair.exempt.iter().any(|(e0, e1)| *e0 <= mid && mid <= *e1) {
                    continue;
                }
                let d: [[f64; 4]; 3] =
                    std::array::from_fn(|a| sub(&at(pair.first, a), &at(pair.other, a)));
                // A channel resting on x and y with its footprint inside an opening only has to
                // keep off the floor on this piece.
                let mut hi = pair.hi;
                let mut lo = pair.lo;
                // A tip lowers its channel's bottom: the pair's z range grows on that side.
                if let Party::Body(i) = pair.first {
                    hi[2] += ext[i];
                }
                if let Party::Body(j) = pair.other {
                    lo[2] -= ext[j];
                }
                if let (Some((g, floor, _)), Party::Body(i), Party::Static(k) | Party::Moving(k)) = (
                    pair.openings.as_ref().filter(|(_, _, until)| mid < *until),
                    pair.first,
                    pair.other,
                ) {
                    let rests = (0..2).all(|a| max_abs_speed(&local[i][a], h).0 <= 1e-9);
                    if rests {
                        let (b, o) = (&self.bodies[i], &self.objects[k]);
                        let x = [value(&local[i][0], 0.0), value(&local[i][1], 0.0)];
                        let lo2 = [0, 1].map(|a| x[a] + b.min[a] - b.clearance);
                        let hi2 = [0, 1].map(|a| x[a] + b.max[a] + b.clearance);
                        let inside = match &b.tip_grid {
                            Some(t) => tips_in_openings(t, x, b.clearance, g, &o.min, &o.max),
                            None => in_some_opening(g, &o.min, &o.max, lo2, hi2),
                        };
                        if inside {
                            hi[2] = *floor + ext[i];
                        }
                    }
                }
                let (lo, hi) = (&lo, &hi);
                if found[n].is_none() && apart(&d, lo, hi, 0.0, h) {
                    continue; // the exact ranges over the whole piece keep the pair apart
                }
                for k in 0..steps {
                    let (s0, s1) = (sample(k), sample(k + 1));
                    match &mut found[n] {
                        Some((_, worst, at)) => {
                            let depth = depth_at(&d, lo, hi, s1);
                            if depth > *worst {
                                (*worst, *at) = (depth, u0 + s1);
                            }
                        }
                        None => {
                            if let Some((tau, depth)) = first_overlap(&d, lo, hi, s0, s1) {
                                found[n] = Some((u0 + tau, depth, u0 + tau));
                            }
                        }
                    }
                }
            }
        }
        let name = |p: Party| match p {
            Party::Body(i) => self.bodies[i].id.clone(),
            Party::Static(k) | Party::Moving(k) => self.objects[k].id.clone(),
        };
        for (pair, hit) in pairs.iter().zip(found) {
            let Some((t, depth, worst_t)) = hit else {
                continue;
            };
            let kind = match (pair.first, pair.other) {
                (Party::Body(_), Party::Body(_)) => Kind::BodyOverlap,
                _ => Kind::ObjectOverlap,
            };
            let place: Vec<String> = (0..3)
                .map(|a| match pair.first {
                    Party::Body(i) => format!("{:.6}", position_at(&self.bodies[i].origin[a], t)),
                    Party::Moving(k) => format!(
                        "{:.6}",
                        self.objects[k]
                            .track
                            .as_ref()
                            .map_or(0.0, |tr| position_at(&tr[a], t))
                    ),
                    Party::Static(k) => format!("{:.6}", self.objects[k].min[a]),
                })
                .collect();
            out.push(Violation {
                kind,
                time: Some(t),
                ids: vec![name(pair.first), name(pair.other)],
                detail: format!(
                    "boxes (clearances included) start to overlap here, first party's origin (an object's: min corner) at [{}]; deepest overlap {depth:.6e} mm at t={worst_t:.6}s",
                    place.join(", ")
                ),
            });
        }
    }
}

/// Overlap depth of the pair at relative position `d` (≤ 0 = apart or touching).
fn depth_at(d: &[[f64; 4]; 3], lo: &[f64; 3], hi: &[f64; 3], tau: f64) -> f64 {
    (0..3)
        .map(|a| {
            let x = value(&d[a], tau);
            (x - lo[a]).min(hi[a] - x)
        })
        .fold(f64::INFINITY, f64::min)
}

/// Whether on some axis the exact range of `D` over `[s0, s1]` stays outside the open overlap interval
/// `(L, U)` (shrunk by [`LENGTH_TOL`]): then the pair cannot overlap anywhere in it.
fn apart(d: &[[f64; 4]; 3], lo: &[f64; 3], hi: &[f64; 3], s0: f64, s1: f64) -> bool {
    (0..3).any(|a| {
        let (min, _, max, _) = extremes(&rebase(&d[a], s0), s1 - s0);
        max <= lo[a] + LENGTH_TOL || min >= hi[a] - LENGTH_TOL
    })
}

/// The first `τ` in `[s0, s1]` where the pair overlaps by more than [`LENGTH_TOL`], with the depth.
///
/// An interval is ruled out when, on some axis, the exact range of `D` over it stays outside the open
/// overlap interval `(L, U)`; otherwise its start is tested and it is bisected (left half first), so the
/// time found is the first overlap to within [`MIN_STEP`].
fn first_overlap(
    d: &[[f64; 4]; 3],
    lo: &[f64; 3],
    hi: &[f64; 3],
    s0: f64,
    s1: f64,
) -> Option<(f64, f64)> {
    if apart(d, lo, hi, s0, s1) {
        return None;
    }
    let depth = depth_at(d, lo, hi, s0);
    if depth > LENGTH_TOL {
        return Some((s0, depth));
    }
    if s1 - s0 < MIN_STEP {
        let depth = depth_at(d, lo, hi, s1);
        return (depth > LENGTH_TOL).then_some((s1, depth));
    }
    let mid = 0.5 * (s0 + s1);
    first_overlap(d, lo, hi, s0, mid).or_else(|| first_overlap(d, lo, hi, mid, s1))
}

#[cfg(test)]
mod tests {
    //! The checker's arithmetic against direct evaluation and brute-force sampling.

    use proptest::prelude::*;

    use super::*;

    #[test]
    fn rebase_is_the_same_polynomial() {
        let c = [3.0, -2.0, 0.5, 1.25];
        let d = 0.7;
        let r = rebase(&c, d);
        for tau in [0.0, 0.1, 0.33, 1.0] {
            assert!((value(&r, tau) - value(&c, tau + d)).abs() < 1e-12);
        }
    }

    #[test]
    fn extremes_of_a_cubic_with_interior_stationary_points() {
        // p = τ³ − 1.5τ² on [0, 2]: p' = 3τ(τ − 1), minimum −0.5 at τ = 1, maximum 2 at τ = 2.
        let (lo, tlo, hi, thi) = extremes(&[0.0, 0.0, -1.5, 1.0], 2.0);
        assert_eq!((lo, tlo, hi, thi), (-0.5, 1.0, 2.0, 2.0));
    }

    #[test]
    fn overlap_shorter_than_the_sample_step_is_found() {
        // x crosses the 0.5 mm window (−0.25, 0.25) at 20 m/s: 25 µs of overlap inside a 1 ms interval
        // whose ends are both 10 mm away; y and z overlap throughout.
        let d = [[-10.0, 20_000.0, 0.0, 0.0], [0.0; 4], [0.0; 4]];
        let (lo, hi) = ([-0.25, -10.0, -10.0], [0.25, 10.0, 10.0]);
        let (tau, depth) = first_overlap(&d, &lo, &hi, 0.0, 1e-3).expect("the crossing is found");
        let start = (10.0 - 0.25) / 20_000.0;
        assert!(
            (tau - start).abs() < 1e-8,
            "found at {tau}, starts at {start}"
        );
        assert!(depth > LENGTH_TOL);
        // 11 mm to the side on y it never overlaps.
        let d = [d[0], [11.0, 0.0, 0.0, 0.0], [0.0; 4]];
        assert_eq!(first_overlap(&d, &lo, &hi, 0.0, 1e-3), None);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// Bisection with exact interval ranges agrees with brute-force sampling every 0.1 µs.
        #[test]
        fn first_overlap_agrees_with_dense_sampling(
            c in proptest::array::uniform3(proptest::array::uniform4(-2000.0..2000.0f64)),
            half in proptest::array::uniform3(0.1..5.0f64),
        ) {
            // Scale the coefficients so that D stays within a few mm over the 1 ms interval.
            let d: [[f64; 4]; 3] = c.map(|c| [c[0] / 1000.0, c[1] / 100.0, c[2] * 10.0, c[3] * 1e4]);
            let lo = half.map(|h| -h);
            let found = first_overlap(&d, &lo, &half, 0.0, 1e-3);
            let n = 10_000;
            let dense = (0..=n)
                .map(|k| k as f64 * 1e-3 / n as f64)
                .find(|&tau| depth_at(&d, &lo, &half, tau) > 2.0 * LENGTH_TOL);
            match (found, dense) {
                (Some((tau, depth)), Some(t_dense)) => {
                    prop_assert!(depth > LENGTH_TOL);
                    prop_assert!(tau <= t_dense + 1e-9, "bisection {tau} later than sampling {t_dense}");
                    prop_assert!(depth_at(&d, &lo, &half, tau) > LENGTH_TOL);
                }
                (None, Some(t_dense)) => prop_assert!(false, "missed the overlap at {t_dense}"),
                (Some((tau, depth)), None) => {
                    // Only a sliver the grid stepped over may be found by bisection alone.
                    prop_assert!(depth_at(&d, &lo, &half, tau) > LENGTH_TOL, "{tau} {depth}");
                }
                (None, None) => {}
            }
        }
    }
}
