//! Exact per-axis interval solving: the open set of times at which a piecewise cubic of time lies
//! strictly inside a band `lo < f(t) < hi` (thesis §2.3.2: evaluate the move functions `fm_a` of both
//! bodies "to determine whether they have an intersecting solution space, and if so, at which tΔ").
//!
//! Two boxes overlap on an axis exactly when the relative motion of their origins lies strictly inside
//! a band given by their extents. Each polynomial piece is split at the roots of its derivative (a
//! closed-form quadratic) into monotone parts; on a monotone part the band is entered and left at most
//! once, and whether it is entered at all follows from the values at the part's two ends — the sign
//! test of Algorithm 2, which is exact on a monotone part. Crossing times come in closed form for
//! degree ≤ 2 and from safeguarded Newton iteration to machine precision for degree 3. No sampling.
//!
//! The common case — a straight move or a body at rest on an axis ([`Linear`]) — skips the piece
//! walk: the relative motion of two such sides is linear between at most four breakpoints, so the
//! band is entered and left at closed-form times ([`band_linear`], and [`slab_linear`] when no
//! breakpoint lies inside: one slab test). Same arithmetic, a fraction of the instructions.

use gantry_geometry::motion::{
    derivative_roots, poly_value, poly_velocity, quadratic_roots, AxisMotion,
};

/// An open time interval `(start, end)`; `end` may be `+∞`.
pub(crate) type Interval = (f64, f64);

/// Motions per side whose segment cursor is kept while walking pieces.
const HINTS: usize = 6;

/// Intervals kept inline up to this many before spilling to the heap.
const INLINE: usize = 8;

/// A list of intervals that stays on the stack in the common case (a query allocates nothing for
/// its interval sets), spilling to a `Vec` when a motion oscillates through many bands.
#[derive(Clone)]
pub(crate) struct Intervals {
    inline: [Interval; INLINE],
    len: usize,
    spill: Vec<Interval>,
}

impl Default for Intervals {
    fn default() -> Intervals {
        Intervals {
            inline: [(0.0, 0.0); INLINE],
            len: 0,
            spill: Vec::new(),
        }
    }
}

impl Intervals {
    pub fn clear(&mut self) {
        self.len = 0;
        self.spill.clear();
    }

    pub fn as_slice(&self) -> &[Interval] {
        if self.spill.is_empty() {
            &self.inline[..self.len]
        } else {
            &self.spill
        }
    }

    pub fn is_empty(&self) -> bool {
        self.len == 0 && self.spill.is_empty()
    }

    fn last_mut(&mut self) -> Option<&mut Interval> {
        if !self.spill.is_empty() {
            self.spill.last_mut()
        } else if self.len > 0 {
            Some(&mut self.inline[self.len - 1])
        } else {
            None
        }
    }

    pub fn push(&mut self, iv: Interval) {
        if !self.spill.is_empty() {
            self.spill.push(iv);
        } else if self.len < INLINE {
            self.inline[self.len] = iv;
            self.len += 1;
        } else {
            self.spill.extend_from_slice(&self.inline[..self.len]);
            self.spill.push(iv);
        }
    }
}

/// Ranges of axis motions over one window, by motion. The riders of a moved body (the channels of
/// an arm) all carry the arm's motion as a term: its range is computed once per query, not once per
/// rider. Keys are addresses of motions that live for the whole query; they are compared, never
/// dereferenced.
#[derive(Default)]
pub(crate) struct RangeMemo {
    window: (f64, f64),
    entries: Vec<(*const AxisMotion, [f64; 2])>,
}

impl RangeMemo {
    /// The range of `m` over `[a, b]`.
    pub fn range(&mut self, m: &AxisMotion, a: f64, b: f64) -> [f64; 2] {
        if self.window != (a, b) {
            self.window = (a, b);
            self.entries.clear();
        }
        let key = m as *const AxisMotion;
        if let Some((_, r)) = self.entries.iter().find(|(k, _)| *k == key) {
            return *r;
        }
        let r = m.range_on(a, b);
        self.entries.push((key, r));
        r
    }
}

/// One side's position on one axis: `base(t) + own(t) + Σ terms(t) + offset`. A body's absolute
/// motion is the committed absolute motion of its nearest unmoved ancestor (`base`) plus the own
/// motions of the moved chain members — its own (`own`) and its moved ancestors' (`terms`) — and
/// their mounts (§2.4.3), summed piece by piece instead of being built.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct AxisSum<'a> {
    pub base: Option<&'a AxisMotion>,
    pub own: Option<&'a AxisMotion>,
    pub terms: &'a [&'a AxisMotion],
    pub offset: f64,
}

impl<'a> AxisSum<'a> {
    fn motions(&self) -> impl Iterator<Item = &'a AxisMotion> + 'a {
        self.base
            .into_iter()
            .chain(self.own)
            .chain(self.terms.iter().copied())
    }

    /// Calls `f` for the base and every term (a plain loop: hot).
    #[inline]
    pub fn each(&self, mut f: impl FnMut(&'a AxisMotion)) {
        if let Some(b) = self.base {
            f(b);
        }
        if let Some(o) = self.own {
            f(o);
        }
        for m in self.terms {
            f(m);
        }
    }

    /// Position, velocity and acceleration at `t`.
    pub fn state(&self, t: f64) -> [f64; 3] {
        let mut r = [self.offset, 0.0, 0.0];
        self.each(|m| {
            let s = m.state(t);
            r[0] += s[0];
            r[1] += s[1];
            r[2] += s[2];
        });
        r
    }

    /// When the last of the terms stops moving (`−∞` for a constant).
    pub fn end_time(&self) -> f64 {
        let mut end = f64::NEG_INFINITY;
        self.each(|m| {
            if !m.is_constant() {
                end = end.max(m.end_time());
            }
        });
        end
    }

    /// A conservative range over `[a, b]`: the sum of the terms' exact ranges.
    pub fn range_on(&self, a: f64, b: f64) -> [f64; 2] {
        let mut r = [self.offset, self.offset];
        self.each(|m| {
            let [lo, hi] = m.range_on(a, b);
            r[0] += lo;
            r[1] += hi;
        });
        r
    }

    /// [`AxisSum::range_on`] with the terms' ranges looked up in `memo` (one query window).
    pub fn range_on_memo(&self, a: f64, b: f64, memo: &mut RangeMemo) -> [f64; 2] {
        let mut r = [self.offset, self.offset];
        self.each(|m| {
            let [lo, hi] = memo.range(m, a, b);
            r[0] += lo;
            r[1] += hi;
        });
        r
    }

    /// The sum as one explicit axis motion (used on the slower dynamic-dimension path).
    pub fn build(&self) -> AxisMotion {
        self.motions()
            .fold(AxisMotion::constant(self.offset), |acc, m| acc.plus(m))
    }

    /// [`build`](Self::build) exact on `[t0, t1]` only ([`AxisMotion::window`]): what a query on
    /// that window needs, at the cost of the pieces there instead of the whole history.
    pub fn build_window(&self, t0: f64, t1: f64) -> AxisMotion {
        self.motions()
            .fold(AxisMotion::constant(self.offset), |acc, m| {
                acc.plus(&m.window(t0, t1))
            })
    }

    /// Adds the polynomial in force at `t` (rebased to `t`, times `sign`) into `c`; returns where the
    /// earliest of the pieces ends. `hints` carry segment cursors between calls with increasing `t`
    /// (the first [`HINTS`] motions; any further ones are looked up by binary search).
    #[inline]
    fn add_piece(&self, t: f64, sign: f64, c: &mut [f64; 4], hints: &mut [usize; HINTS]) -> f64 {
        c[0] += sign * self.offset;
        let mut until = f64::INFINITY;
        let mut k = 0;
        self.each(|m| {
            let mut spare = 0;
            let h = hints.get_mut(k).unwrap_or(&mut spare);
            let (p, u) = m.coefficients_at(t, h);
            k += 1;
            for j in 0..4 {
                c[j] += sign * p[j];
            }
            until = until.min(u);
        });
        until
    }
}

/// An axis position that moves at constant velocity on one interval and rests outside it: `p0`
/// until `t0`, `p0 + v (t − t0)` on `[t0, t1]`, `p0 + v (t1 − t0)` after — the common case (a
/// straight move, a parked body, a static object), for which the band solve, the swept range and the
/// state come in closed form without walking pieces. Exactly the function the [`AxisSum`] it comes
/// from evaluates to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Linear {
    pub t0: f64,
    pub t1: f64,
    pub p0: f64,
    pub v: f64,
}

impl Linear {
    pub fn constant(p: f64) -> Linear {
        Linear {
            t0: 0.0,
            t1: 0.0,
            p0: p,
            v: 0.0,
        }
    }

    /// The sum as one linear piece, when every term is a single segment and at most one of them
    /// moves, linearly (`None` otherwise: the general piece walk handles it).
    #[inline]
    pub fn of(sum: &AxisSum<'_>) -> Option<Linear> {
        let mut lin = Linear::constant(sum.offset);
        let mut moving = false;
        if let Some(m) = sum.base {
            lin.add(m, &mut moving)?;
        }
        if let Some(m) = sum.own {
            lin.add(m, &mut moving)?;
        }
        for m in sum.terms {
            lin.add(m, &mut moving)?;
        }
        Some(lin)
    }

    /// The sum of two linear forms (as [`Linear::of`] would make it of their terms together):
    /// `None` when both move.
    #[inline]
    pub fn plus(&self, other: &Linear) -> Option<Linear> {
        let moves = |l: &Linear| l.v != 0.0 && l.t1 > l.t0;
        match (moves(self), moves(other)) {
            (true, true) => None,
            (false, true) => Some(Linear {
                p0: self.p0 + other.p0,
                ..*other
            }),
            _ => Some(Linear {
                p0: self.p0 + other.p0,
                ..*self
            }),
        }
    }

    /// Adds one term; `None` when the sum stops being one linear piece.
    #[inline]
    fn add(&mut self, m: &AxisMotion, moving: &mut bool) -> Option<()> {
        let [s] = m.segments() else {
            return None;
        };
        if s.t1 == s.t0 || (s.c[1] == 0.0 && s.c[2] == 0.0 && s.c[3] == 0.0) {
            // At rest at c0 forever (a zero-length segment holds its start value on both sides).
            self.p0 += s.c[0];
        } else if !*moving && s.c[2] == 0.0 && s.c[3] == 0.0 {
            *moving = true;
            self.t0 = s.t0;
            self.t1 = s.t1;
            self.p0 += s.c[0];
            self.v = s.c[1];
        } else {
            return None;
        }
        Some(())
    }

    #[inline(always)]
    pub fn position(&self, t: f64) -> f64 {
        // Two plain selects, not `f64::max`/`min` (their NaN handling costs in this inner loop):
        // each compiles to one `maxsd`/`minsd`, no branch (`t0 ≤ t1`, so this clamps to `[t0, t1]`).
        let c = if self.t0 > t { self.t0 } else { t };
        let c = if c > self.t1 { self.t1 } else { c };
        self.p0 + self.v * (c - self.t0)
    }

    /// Position, velocity (right-sided at `t0`, `t1`) and acceleration (0) at `t`.
    #[inline]
    pub fn state(&self, t: f64) -> [f64; 3] {
        [self.position(t), self.velocity_after(t), 0.0]
    }

    /// Velocity just after `t` (right-sided: `v` on `[t0, t1)`, 0 elsewhere).
    #[inline(always)]
    pub fn velocity_after(&self, t: f64) -> f64 {
        // `&`, not `&&`: two compares and a mask instead of branches.
        if (self.t0 <= t) & (t < self.t1) {
            self.v
        } else {
            0.0
        }
    }

    /// Exact range over `[a, b]`.
    #[inline]
    pub fn range_on(&self, a: f64, b: f64) -> [f64; 2] {
        let (x, y) = (self.position(a), self.position(b));
        if x <= y {
            [x, y]
        } else {
            [y, x]
        }
    }

    /// Whether one of its breakpoints (start or end of the move) lies strictly inside `(s, e)`:
    /// if not, it is one linear function of time on the whole interval.
    #[inline(always)]
    pub fn breaks_inside(&self, s: f64, e: f64) -> bool {
        // Non-short-circuit operators: compares and masks, no branches.
        (self.v != 0.0)
            & (self.t1 > self.t0)
            & (((self.t0 > s) & (self.t0 < e)) | ((self.t1 > s) & (self.t1 < e)))
    }

    /// When it stops moving (`−∞` if it never moves).
    #[inline]
    pub fn end_time(&self) -> f64 {
        if self.v != 0.0 && self.t1 > self.t0 {
            self.t1
        } else {
            f64::NEG_INFINITY
        }
    }
}

/// Appends to `out` the open sub-intervals of `within` on which `lo < a(t) − b(t) < hi` for two
/// [`Linear`] positions (finite `lo`, `hi`): the difference is linear between the (at most four)
/// breakpoints, so each piece is entered and left at closed-form times — the same arithmetic as
/// [`band`] on these pieces, without the piece walk.
pub(crate) fn band_linear(
    a: &Linear,
    b: &Linear,
    lo: f64,
    hi: f64,
    within: Interval,
    out: &mut Intervals,
) {
    let (s, e) = within;
    // Breakpoints inside (s, e), sorted.
    let mut cuts = [0.0; 4];
    let mut n = 0;
    for side in [a, b] {
        if side.v != 0.0 && side.t1 > side.t0 {
            for t in [side.t0, side.t1] {
                if t > s && t < e {
                    let mut k = n;
                    while k > 0 && cuts[k - 1] > t {
                        cuts[k] = cuts[k - 1];
                        k -= 1;
                    }
                    cuts[k] = t;
                    n += 1;
                }
            }
        }
    }
    let mut p = s;
    for k in 0..=n {
        let q = if k < n { cuts[k] } else { e };
        if q > p {
            if let Some((enter, exit)) = linear_piece(a, b, lo, hi, (p, q)) {
                push(out, enter, exit);
            }
            p = q;
        }
    }
}

/// The one open sub-interval of `within` on which `lo < a(t) − b(t) < hi`, when no breakpoint of
/// `a` or `b` lies inside `within` (the difference is linear there): `Ok(None)` when there is none,
/// `Err(())` when a breakpoint lies inside (use [`band_linear`]).
#[inline(always)]
pub(crate) fn slab_linear(
    a: &Linear,
    b: &Linear,
    lo: f64,
    hi: f64,
    (s, e): Interval,
) -> Result<Option<Interval>, ()> {
    if a.breaks_inside(s, e) || b.breaks_inside(s, e) {
        return Err(());
    }
    Ok(linear_piece(a, b, lo, hi, (s, e)))
}

/// Band entry and exit of `a − b` on `[p, q]`, on which it is linear (its slope taken at `p`,
/// right-sided); the sign test at both ends first, then the crossings in closed form.
#[inline(always)]
fn linear_piece(a: &Linear, b: &Linear, lo: f64, hi: f64, (p, q): Interval) -> Option<Interval> {
    let fp = a.position(p) - b.position(p);
    let slope = a.velocity_after(p) - b.velocity_after(p);
    if slope == 0.0 || !(q - p).is_finite() {
        return (lo < fp && fp < hi && p < q).then_some((p, q));
    }
    let fq = fp + slope * (q - p);
    let (fmin, fmax) = if fp <= fq { (fp, fq) } else { (fq, fp) };
    if fmax <= lo || fmin >= hi {
        return None;
    }
    let (t_lo, t_hi) = ((lo - fp) / slope, (hi - fp) / slope);
    let (enter, exit) = if slope > 0.0 {
        (t_lo, t_hi)
    } else {
        (t_hi, t_lo)
    };
    let enter = if enter <= 0.0 { p } else { (p + enter).min(q) };
    let exit = if p + exit >= q { q } else { (p + exit).max(p) };
    (enter < exit).then_some((enter, exit))
}

/// A relative axis function `a(t) − b(t)`, evaluated piece by piece without building it.
#[derive(Clone, Copy)]
pub(crate) struct Relative<'a> {
    pub a: AxisSum<'a>,
    pub b: AxisSum<'a>,
}

impl Relative<'_> {
    /// Coefficients of `a − b` in `τ = t' − t` for the piece starting at `t`, and where it ends.
    #[inline]
    fn piece(&self, t: f64, hints: &mut [[usize; HINTS]; 2]) -> ([f64; 4], f64) {
        let mut c = [0.0; 4];
        let ua = self.a.add_piece(t, 1.0, &mut c, &mut hints[0]);
        let ub = self.b.add_piece(t, -1.0, &mut c, &mut hints[1]);
        (c, ua.min(ub))
    }
}

/// Appends to `out` the open sub-intervals of `within` on which `lo < f(t) < hi`, in time order,
/// merging intervals that touch. `lo` may be `−∞`, `hi` `+∞`.
pub(crate) fn band(f: Relative<'_>, lo: f64, hi: f64, within: Interval, out: &mut Intervals) {
    let (s, e) = within;
    let mut t = s;
    let mut hints = [[0; HINTS]; 2];
    while t < e {
        let (c, until) = f.piece(t, &mut hints);
        let u = until.min(e);
        band_piece(&c, lo, hi, t, u, out);
        if u <= t {
            break;
        }
        t = u;
    }
}

#[inline]
fn push(out: &mut Intervals, a: f64, b: f64) {
    if a >= b {
        return;
    }
    if let Some(last) = out.last_mut() {
        if last.1 >= a {
            last.1 = last.1.max(b);
            return;
        }
    }
    out.push((a, b));
}

/// One polynomial piece on `[t, u]` (local time `τ ∈ [0, u − t]`).
#[inline]
fn band_piece(c: &[f64; 4], lo: f64, hi: f64, t: f64, u: f64, out: &mut Intervals) {
    let len = u - t;
    let constant = c[1] == 0.0 && c[2] == 0.0 && c[3] == 0.0;
    if constant || !len.is_finite() {
        // Beyond every breakpoint both motions are constant, so an infinite piece is constant.
        if lo < c[0] && c[0] < hi {
            push(out, t, u);
        }
        return;
    }
    // Split at the derivative's roots inside (0, len): at most three monotone parts.
    let mut cuts = [0.0, len, len, len];
    let mut n = 1;
    if c[2] != 0.0 || c[3] != 0.0 {
        for r in derivative_roots(c).into_iter().flatten() {
            if r > cuts[n - 1] && r < len {
                cuts[n] = r;
                n += 1;
            }
        }
    }
    cuts[n] = len;
    let mut q0 = c[0];
    for k in 0..n {
        let (u0, u1) = (cuts[k], cuts[k + 1]);
        let q1 = poly_value(c, u1);
        monotone_part(c, lo, hi, (u0, u1), (q0, q1), (t, u), out);
        q0 = q1;
    }
}

/// Band entry and exit on a monotone part `[u0, u1]` (local time) with end values `q0`, `q1`, of the
/// piece `[t, u]` (absolute time; its end is passed so that adjacent pieces meet exactly).
#[inline]
fn monotone_part(
    c: &[f64; 4],
    lo: f64,
    hi: f64,
    (u0, u1): (f64, f64),
    (q0, q1): (f64, f64),
    (t, u): (f64, f64),
    out: &mut Intervals,
) {
    // Sign test (Algorithm 2), exact because the part is monotone.
    let (qmin, qmax) = if q0 <= q1 { (q0, q1) } else { (q1, q0) };
    if qmax <= lo || qmin >= hi {
        return;
    }
    let (enter, exit) = if q0 <= q1 {
        let enter = if q0 > lo {
            u0
        } else {
            root(c, lo, u0, u1, q0, q1)
        };
        let exit = if q1 < hi {
            u1
        } else {
            root(c, hi, u0, u1, q0, q1)
        };
        (enter, exit)
    } else {
        let enter = if q0 < hi {
            u0
        } else {
            root(c, hi, u0, u1, q0, q1)
        };
        let exit = if q1 > lo {
            u1
        } else {
            root(c, lo, u0, u1, q0, q1)
        };
        (enter, exit)
    };
    let len = u - t;
    let at = |tau: f64| if tau >= len { u } else { t + tau };
    push(out, at(enter), at(exit));
}

/// The `τ ∈ [u0, u1]` where the monotone polynomial crosses `level` (`q0`, `q1` are its end values,
/// bracketing `level`).
fn root(c: &[f64; 4], level: f64, u0: f64, u1: f64, q0: f64, q1: f64) -> f64 {
    if q0 == level {
        return u0;
    }
    if q1 == level {
        return u1;
    }
    let clamp = |x: f64| x.clamp(u0, u1);
    if c[3] == 0.0 {
        if c[2] == 0.0 {
            return clamp((level - c[0]) / c[1]);
        }
        // Closed form; pick the root inside the bracket (the other lies outside a monotone part).
        let mid = 0.5 * (u0 + u1);
        let best = quadratic_roots(c[2], c[1], c[0] - level)
            .into_iter()
            .flatten()
            .min_by(|a, b| (a - mid).abs().total_cmp(&(b - mid).abs()));
        if let Some(r) = best {
            if r >= u0 - 1e-9 * (1.0 + u1) && r <= u1 + 1e-9 * (1.0 + u1) {
                return clamp(r);
            }
        }
    }
    newton_bisect(c, level, u0, u1, q0 - level)
}

/// Safeguarded Newton iteration on a bracket `[a, b]` where `p − level` changes sign; falls back to
/// bisection whenever a step leaves the bracket. Converges to machine precision.
fn newton_bisect(c: &[f64; 4], level: f64, mut a: f64, mut b: f64, fa: f64) -> f64 {
    let rising = fa < 0.0;
    let mut x = 0.5 * (a + b);
    for _ in 0..200 {
        let fx = poly_value(c, x) - level;
        if fx == 0.0 {
            return x;
        }
        if (fx < 0.0) == rising {
            a = x;
        } else {
            b = x;
        }
        if b - a <= f64::EPSILON * b.abs().max(a.abs()).max(f64::MIN_POSITIVE) {
            break;
        }
        let d = poly_velocity(c, x);
        let next = x - fx / d;
        x = if d != 0.0 && next > a && next < b {
            next
        } else {
            0.5 * (a + b)
        };
        if x == a || x == b {
            break;
        }
    }
    x.clamp(a, b)
}

#[cfg(test)]
mod tests {
    use super::*;
    use gantry_geometry::motion::Segment;

    fn motion(segs: &[(f64, f64, [f64; 4])]) -> AxisMotion {
        AxisMotion::new(
            segs.iter()
                .map(|&(a, b, c)| Segment::new(a, b, c))
                .collect(),
        )
        .unwrap()
    }

    fn sum(m: &AxisMotion) -> AxisSum<'_> {
        AxisSum {
            base: Some(m),
            ..AxisSum::default()
        }
    }

    fn solve(
        a: &AxisMotion,
        b: Option<&AxisMotion>,
        lo: f64,
        hi: f64,
        w: Interval,
    ) -> Vec<Interval> {
        let mut out = Intervals::default();
        let f = Relative {
            a: sum(a),
            b: b.map(sum).unwrap_or_default(),
        };
        band(f, lo, hi, w, &mut out);
        out.as_slice().to_vec()
    }

    #[test]
    fn linear_crossing_in_closed_form() {
        // x(t) = t on [0, 10]: inside (2, 3) for t ∈ (2, 3).
        let m = motion(&[(0.0, 10.0, [0.0, 1.0, 0.0, 0.0])]);
        assert_eq!(solve(&m, None, 2.0, 3.0, (0.0, 20.0)), vec![(2.0, 3.0)]);
    }

    #[test]
    fn cubic_with_three_crossings_matches_its_roots() {
        // p(t) = (t−1)(t−2)(t−3) = t³ − 6t² + 11t − 6 > 0 on (1, 2) ∪ (3, 4].
        let m = motion(&[(0.0, 4.0, [-6.0, 11.0, -6.0, 1.0])]);
        let out = solve(&m, None, 0.0, f64::INFINITY, (0.0, 4.0));
        assert_eq!(out.len(), 2);
        assert!(
            (out[0].0 - 1.0).abs() < 1e-14 && (out[0].1 - 2.0).abs() < 1e-14,
            "{out:?}"
        );
        assert!((out[1].0 - 3.0).abs() < 1e-14 && out[1].1 == 4.0, "{out:?}");
    }

    #[test]
    fn tangent_touch_is_not_inside() {
        // p(t) = −(t−1)² touches 0 at t = 1 only.
        let m = motion(&[(0.0, 2.0, [-1.0, 2.0, -1.0, 0.0])]);
        assert!(solve(&m, None, 0.0, 1.0, (0.0, 2.0)).is_empty());
    }

    #[test]
    fn relative_motion_across_misaligned_breakpoints() {
        let a = motion(&[
            (0.0, 1.0, [0.0, 0.0, 1.0, 0.0]),
            (1.0, 3.0, [1.0, 2.0, 0.0, 0.0]),
        ]);
        let b = motion(&[(0.5, 2.5, [2.0, 1.0, 0.0, 0.0])]);
        // a − b inside (−0.5, 0.5): compare with the explicit difference.
        let d = a.minus(&b);
        let x = solve(&a, Some(&b), -0.5, 0.5, (0.0, 10.0));
        let y = solve(&d, None, -0.5, 0.5, (0.0, 10.0));
        assert_eq!(x.len(), y.len());
        for (p, q) in x.iter().zip(&y) {
            assert!((p.0 - q.0).abs() < 1e-12 && (p.1 - q.1).abs() < 1e-12);
        }
        for &(s, e) in &x {
            let m = 0.5 * (s + e);
            let v = a.position(m) - b.position(m);
            assert!(v > -0.5 && v < 0.5);
        }
    }

    #[test]
    fn many_intervals_spill_to_the_heap_in_order() {
        // A saw tooth crossing the band 20 times.
        let segs: Vec<(f64, f64, [f64; 4])> = (0..20)
            .map(|k| {
                let t = k as f64;
                if k % 2 == 0 {
                    (t, t + 1.0, [0.0, 10.0, 0.0, 0.0])
                } else {
                    (t, t + 1.0, [10.0, -10.0, 0.0, 0.0])
                }
            })
            .collect();
        let m = motion(&segs);
        let out = solve(&m, None, 4.0, 6.0, (0.0, 20.0));
        assert_eq!(out.len(), 20);
        assert!(out.windows(2).all(|w| w[0].1 < w[1].0));
        assert!((out[0].0 - 0.4).abs() < 1e-12 && (out[0].1 - 0.6).abs() < 1e-12);
    }
    /// A linear piece as the general machinery sees it: one segment (or a constant).
    fn as_motion(l: &Linear) -> AxisMotion {
        if l.v == 0.0 || l.t1 <= l.t0 {
            AxisMotion::constant(l.p0)
        } else {
            motion(&[(l.t0, l.t1, [l.p0, l.v, 0.0, 0.0])])
        }
    }

    fn linear() -> impl proptest::strategy::Strategy<Value = Linear> {
        use proptest::prelude::*;
        (
            -100.0f64..100.0,
            -300.0f64..300.0,
            -1.0f64..2.0,
            0.0f64..2.0,
            0u8..4,
        )
            .prop_map(|(p0, v, t0, len, kind)| Linear {
                t0,
                // Some zero-length and some resting pieces.
                t1: if kind == 0 { t0 } else { t0 + len },
                p0,
                v: if kind == 1 { 0.0 } else { v },
            })
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig { cases: 512, failure_persistence: None, ..Default::default() })]

        /// The closed-form linear band and slab agree with the general piece walk on the same
        /// motions, and `Linear::of` evaluates like the sum it comes from.
        #[test]
        fn linear_fast_paths_agree_with_the_piece_walk(
            a in linear(), b in linear(), lo in -150.0f64..50.0, width in 0.0f64..150.0,
            s in -1.5f64..2.5, len in 0.0f64..3.0, open in proptest::bool::ANY,
        ) {
            let hi = lo + width;
            let within = (s, if open { f64::INFINITY } else { s + len.max(1e-3) });
            let (ma, mb) = (as_motion(&a), as_motion(&b));
            let general = solve(&ma, Some(&mb), lo, hi, within);
            let mut fast = Intervals::default();
            band_linear(&a, &b, lo, hi, within, &mut fast);
            let fast = fast.as_slice().to_vec();
            let close = |x: f64, y: f64| x == y || (x - y).abs() <= 1e-9 * (1.0 + x.abs());
            proptest::prop_assert_eq!(general.len(), fast.len(), "{:?} vs {:?}", general, fast);
            for (g, f) in general.iter().zip(&fast) {
                proptest::prop_assert!(close(g.0, f.0) && close(g.1, f.1), "{:?} vs {:?}", general, fast);
            }
            if let Ok(slab) = slab_linear(&a, &b, lo, hi, within) {
                proptest::prop_assert!(general.len() <= 1);
                proptest::prop_assert_eq!(slab.is_some(), general.len() == 1);
                if let (Some(x), Some(g)) = (slab, general.first()) {
                    proptest::prop_assert!(close(x.0, g.0) && close(x.1, g.1));
                }
            }
            let sa = sum(&ma);
            let la = Linear::of(&sa).unwrap();
            for t in [-2.0, a.t0, 0.3, a.t1, 5.0] {
                proptest::prop_assert!(close(la.position(t), ma.position(t)));
                proptest::prop_assert_eq!(la.state(t)[1], ma.velocity(t));
            }
        }
    }
}
