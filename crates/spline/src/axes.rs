//! "Apply Curve to Axes" (thesis §2.4.7, Fig. 2.22–2.26): from a smoothed route to synchronised,
//! limit-respecting position-over-time polynomials per axis.
//!
//! The thesis' procedure, made exact:
//! 1. The route is cut into *chunks* at its stops (start, goal, sharp corners); inside a chunk the
//!    route is sampled into knots (piece ends plus [`TimeScalingConfig::knots_per_piece`] points
//!    inside every piece, which lets the axes cruise on long legs).
//! 2. Normalisation (Fig. 2.24–2.25): the time between two knots is never below the largest
//!    `|Δx_a| / v_max_a` over the axes, i.e. the axis that would need a slope above 1 sets the pace
//!    and the others are slowed down with it, so all axes stay synchronised through the same knot
//!    times. The first guess adds the time to accelerate and to turn: a forward/backward speed
//!    pass along the knot polyline with each step's projected limits.
//! 3. Every axis is splined over time through its knots, with zero velocity at the chunk's ends (the
//!    arm starts and stops at rest; a natural end would start with a velocity jump).
//! 4. Check again (Fig. 2.26): per segment, velocity is a quadratic and acceleration a line, so
//!    their peaks are closed form (ends, plus the vertex of the velocity parabola), giving the
//!    ratio `f = max(|v|/v_max, sqrt(|a|/a_max))`. A few balancing rounds move every segment's
//!    ratio towards 1 (shrinking slack segments too) and keep the shortest feasible timing seen;
//!    then segments with `f > 1` are stretched by `sqrt(f)` and the chunk is re-splined; after
//!    [`TimeScalingConfig::max_iterations`] rounds the whole chunk is stretched uniformly by the
//!    largest remaining `f`. A spline through the same values at knot times scaled by λ is exactly
//!    `x(t/λ)` (the clamped system is homogeneous in time), so velocities shrink by λ and
//!    accelerations by λ²: afterwards every ratio is at most 1. The final check is analytic, never
//!    sampled, and [`SplineMotion::limit_ratio`] exposes it.
//!
//! The driven curve is the time spline through the knots, not the [`SmoothedRoute`] itself: it
//! passes every knot exactly and follows the smoothed shape between them (for sinus edges it
//! approximates the sine blends, which a cubic-only controller cannot run); on the test routes it
//! stays within 0.6 mm of the smoothed route for legs of 100 mm and more. Collision re-checks
//! therefore belong on the [`SplineMotion`] ([`MotionSegment::bounding_box`] is exact); a segment's
//! `piece` names the route piece, whose `corners` are what to make sharp.
//!
//! How far from time-optimal: [`duration_lower_bound`] is a bound no motion through the same knots
//! can beat — per chunk, each axis must cover its total travel from rest to rest (a trapezoidal
//! profile is the fastest way), and each knot-to-knot step takes at least `|Δx_a| / v_max_a`. The
//! ratio duration / bound is an upper bound on the sub-optimality; the bench reports it per route
//! (docs/performance.md): 1.13–1.23 on curved test routes, and on straight stop-and-go legs the
//! cubic time law is 1.5–9 % slower than the exactly time-optimal trapezoid (cubic pieces cannot
//! hold a constant speed). The default of 6 knots per piece was the best of 1, 3, 6, 12 and 24 on
//! the first bench route (time-scaling its stop-and-go polyline); more knots were not better there,
//! as the stretching is a local heuristic.

use serde::{Deserialize, Serialize};

use gantry_units::poly::derivative_roots;

use crate::route::{norm, sub};
use crate::{AccelerationTable, InterpolationSegment, SmoothedRoute, SplineError};

/// Limits of one axis, in internal length units per second (squared): gantry-units' one limits
/// type, re-exported so this crate can be used alone.
pub use gantry_units::Kinematics;

/// Settings of [`apply_to_axes`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TimeScalingConfig {
    /// Limits of the x, y and z axis.
    pub axes: [Kinematics; 3],
    /// Extra knots sampled inside every route piece (more knots follow the smoothed shape more
    /// closely and let the axes hold speed on long legs).
    pub knots_per_piece: usize,
    /// Rounds of balancing before the stretching: every segment's time is multiplied by
    /// `sqrt(f)` (f clamped to [0.5, 2]), which also shrinks segments with slack; the shortest
    /// feasible timing seen is kept if the stretching does not beat it.
    pub balance_rounds: usize,
    /// Rounds of local stretching (each stretches an offending segment by `sqrt(f)`, which overshoots
    /// less than `f`) before the uniform stretch.
    pub max_iterations: usize,
}

impl TimeScalingConfig {
    /// Defaults for the given axes: 6 knots per piece, 64 rounds.
    pub fn new(axes: [Kinematics; 3]) -> Self {
        Self {
            axes,
            knots_per_piece: 6,
            balance_rounds: 32,
            max_iterations: 64,
        }
    }

    fn validate(&self) -> Result<(), SplineError> {
        for (axis, k) in self.axes.iter().enumerate() {
            let ok = |v: f64| v.is_finite() && v > 0.0;
            if !ok(k.v_max) || !ok(k.a_max) {
                return Err(SplineError::InvalidKinematics {
                    axis,
                    v_max: k.v_max,
                    a_max: k.a_max,
                });
            }
        }
        Ok(())
    }
}

/// A point the driven motion passes through.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TimeKnot {
    /// Position.
    pub position: [f64; 3],
    /// The axes are at rest here.
    pub stop: bool,
    /// The route piece this knot lies on (the piece that starts here at piece ends).
    pub piece: usize,
}

/// The knots [`apply_to_axes`] splines through: every piece's start, `knots_per_piece` points inside
/// it, and the route's end; a piece start after a piece with `stop_after` is a stop.
pub fn time_knots(route: &SmoothedRoute, knots_per_piece: usize) -> Vec<TimeKnot> {
    let mut knots: Vec<TimeKnot> = Vec::new();
    let push = |knot: TimeKnot, knots: &mut Vec<TimeKnot>| match knots.last_mut() {
        // Drop repeated positions (zero-length steps), keeping the stronger stop flag.
        Some(prev) if prev.position == knot.position => prev.stop |= knot.stop,
        _ => knots.push(knot),
    };
    let mut stop = true;
    for (index, piece) in route.pieces.iter().enumerate() {
        let length = piece.length();
        for j in 0..=knots_per_piece {
            let sigma = length * j as f64 / (knots_per_piece + 1) as f64;
            let knot = TimeKnot {
                position: piece.position(sigma),
                stop: j == 0 && stop,
                piece: index,
            };
            push(knot, &mut knots);
        }
        stop = piece.stop_after;
    }
    if let Some(last) = route.pieces.last() {
        let knot = TimeKnot {
            position: last.position(last.length()),
            stop: true,
            piece: route.pieces.len() - 1,
        };
        push(knot, &mut knots);
    }
    knots
}

/// One axis' motion on one segment: `p(τ) = c0 + c1·τ + c2·τ² + c3·τ³`, `τ = t − t0`, `t ∈ [t0, t1]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AxisPolynomial {
    /// Start time.
    pub t0: f64,
    /// End time.
    pub t1: f64,
    /// `c0 … c3`.
    pub c: [f64; 4],
}

impl AxisPolynomial {
    /// Position at time `t`.
    pub fn position(&self, t: f64) -> f64 {
        let u = t - self.t0;
        ((self.c[3] * u + self.c[2]) * u + self.c[1]) * u + self.c[0]
    }

    /// Velocity at time `t`.
    pub fn velocity(&self, t: f64) -> f64 {
        let u = t - self.t0;
        (3.0 * self.c[3] * u + 2.0 * self.c[2]) * u + self.c[1]
    }

    /// Acceleration at time `t`.
    pub fn acceleration(&self, t: f64) -> f64 {
        6.0 * self.c[3] * (t - self.t0) + 2.0 * self.c[2]
    }

    /// Largest |velocity| on the segment, exactly: the ends and the vertex of the parabola.
    pub fn peak_velocity(&self) -> f64 {
        let h = self.t1 - self.t0;
        let mut peak = self.c[1].abs().max(self.velocity(self.t1).abs());
        if self.c[3] != 0.0 {
            let vertex = -self.c[2] / (3.0 * self.c[3]);
            if vertex > 0.0 && vertex < h {
                peak = peak.max(self.velocity(self.t0 + vertex).abs());
            }
        }
        peak
    }

    /// Largest |acceleration| on the segment, exactly: acceleration is linear, so an end.
    pub fn peak_acceleration(&self) -> f64 {
        (2.0 * self.c[2])
            .abs()
            .max(self.acceleration(self.t1).abs())
    }

    /// The controller record (thesis "Interpolation Formula") with parameter `x = step_width · τ`:
    /// `b = c1/S_w`, `c = c2/S_w²`, `d = c3/S_w³`, `D_e = (t1 − t0)·S_w`; the offset `c0` is dropped
    /// because segments are relative.
    pub fn to_interpolation_segment(&self, step_width: f64) -> InterpolationSegment {
        InterpolationSegment {
            b: self.c[1] / step_width,
            c: self.c[2] / (step_width * step_width),
            d: self.c[3] / (step_width * step_width * step_width),
            domain_end: (self.t1 - self.t0) * step_width,
            step_width,
        }
    }
}

/// One time segment of all three axes between two consecutive knots.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct MotionSegment {
    /// Start time.
    pub t0: f64,
    /// End time.
    pub t1: f64,
    /// `c0 … c3` per axis.
    pub coefficients: [[f64; 4]; 3],
    /// The route piece the segment starts on; its `corners` are what to make sharp if this segment
    /// collides.
    pub piece: usize,
}

impl MotionSegment {
    /// The segment of one axis.
    pub fn axis(&self, axis: usize) -> AxisPolynomial {
        AxisPolynomial {
            t0: self.t0,
            t1: self.t1,
            c: self.coefficients[axis % 3],
        }
    }

    /// Position at time `t`.
    pub fn position(&self, t: f64) -> [f64; 3] {
        std::array::from_fn(|a| self.axis(a).position(t))
    }

    /// The exact axis-aligned box swept on this segment (closed-form extrema), as (min, max).
    pub fn bounding_box(&self) -> ([f64; 3], [f64; 3]) {
        let h = self.t1 - self.t0;
        let mut low = [0.0; 3];
        let mut high = [0.0; 3];
        for a in 0..3 {
            let p = self.axis(a);
            let c = p.c;
            let mut values = vec![p.position(self.t0), p.position(self.t1)];
            for root in derivative_roots(&c).into_iter().flatten() {
                if root > 0.0 && root < h {
                    values.push(p.position(self.t0 + root));
                }
            }
            low[a] = values.iter().copied().fold(f64::INFINITY, f64::min);
            high[a] = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        }
        (low, high)
    }
}

/// The driven motion: synchronised per-axis time polynomials.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SplineMotion {
    /// Segments in time order, contiguous from `t = 0`.
    pub segments: Vec<MotionSegment>,
    /// The knots the motion passes through, in order (segment `i` runs from knot `i` to a later one).
    pub knots: Vec<TimeKnot>,
    /// Chunks that needed the final uniform stretch.
    pub uniformly_stretched_chunks: usize,
}

impl SplineMotion {
    /// Total duration.
    pub fn duration(&self) -> f64 {
        self.segments.last().map_or(0.0, |s| s.t1)
    }

    /// One axis' polynomials, e.g. for [`AxisPolynomial::to_interpolation_segment`].
    pub fn axis(&self, axis: usize) -> Vec<AxisPolynomial> {
        self.segments.iter().map(|s| s.axis(axis)).collect()
    }

    /// One axis' controller records (thesis "Interpolation Formula"), queued in order.
    pub fn interpolation_segments(
        &self,
        axis: usize,
        step_width: f64,
    ) -> Vec<InterpolationSegment> {
        self.segments
            .iter()
            .map(|s| s.axis(axis).to_interpolation_segment(step_width))
            .collect()
    }

    /// One axis' compressed acceleration table (thesis Fig. 2.19) with ticks of `tick` seconds.
    ///
    /// # Errors
    /// See [`AccelerationTable::from_velocity`].
    pub fn acceleration_table(
        &self,
        axis: usize,
        tick: f64,
        tolerance: f64,
    ) -> Result<AccelerationTable, SplineError> {
        let polynomials = self.axis(axis);
        let velocity = |t: f64| {
            let index = polynomials
                .partition_point(|p| p.t1 < t)
                .min(polynomials.len().saturating_sub(1));
            polynomials.get(index).map_or(0.0, |p| p.velocity(t))
        };
        AccelerationTable::from_velocity(velocity, self.duration(), tick, tolerance)
    }

    /// Position at time `t` (clamped to the motion).
    pub fn position(&self, t: f64) -> [f64; 3] {
        let index = self
            .segments
            .partition_point(|s| s.t1 < t)
            .min(self.segments.len().saturating_sub(1));
        match self.segments.get(index) {
            Some(s) => s.position(t.clamp(s.t0, s.t1)),
            None => self.knots.first().map_or([0.0; 3], |k| k.position),
        }
    }

    /// The largest `max(|v|/v_max, sqrt(|a|/a_max))` over all segments and axes, computed exactly;
    /// at most 1 means every limit is obeyed.
    pub fn limit_ratio(&self, axes: &[Kinematics; 3]) -> f64 {
        self.segments
            .iter()
            .map(|s| segment_ratio(s, axes))
            .fold(0.0, f64::max)
    }
}

fn segment_ratio(segment: &MotionSegment, axes: &[Kinematics; 3]) -> f64 {
    // max_a sqrt(x_a) = sqrt(max_a x_a): one square root per segment.
    let (mut speed, mut accel) = (0.0_f64, 0.0_f64);
    for (a, limits) in axes.iter().enumerate() {
        let p = segment.axis(a);
        speed = speed.max(p.peak_velocity() / limits.v_max);
        accel = accel.max(p.peak_acceleration() / limits.a_max);
    }
    speed.max(accel.sqrt())
}

/// Time-scales `route` under the axes' limits (see the module documentation for the method).
///
/// # Errors
/// [`SplineError::InvalidKinematics`] for non-positive or non-finite limits; spline errors cannot
/// occur for routes built by this crate's smoothers.
pub fn apply_to_axes(
    route: &SmoothedRoute,
    config: &TimeScalingConfig,
) -> Result<SplineMotion, SplineError> {
    config.validate()?;
    let knots = time_knots(route, config.knots_per_piece);
    let mut segments = Vec::with_capacity(knots.len());
    let mut uniformly_stretched_chunks = 0;
    let mut scratch = (Scratch::default(), Vec::new());
    for chunk in chunks(&knots) {
        let offset = segments.last().map_or(0.0, |s: &MotionSegment| s.t1);
        let (chunk_segments, uniform) = scale_chunk(chunk, config, &mut scratch)?;
        uniformly_stretched_chunks += usize::from(uniform);
        segments.extend(chunk_segments.iter().map(|s| MotionSegment {
            t0: s.t0 + offset,
            t1: s.t1 + offset,
            ..*s
        }));
    }
    Ok(SplineMotion {
        segments,
        knots,
        uniformly_stretched_chunks,
    })
}

/// Splines one rest-to-rest chunk; returns its segments (times from 0, in one of `scratch`'s
/// buffers) and whether the uniform stretch was needed.
fn scale_chunk<'s>(
    chunk: &[TimeKnot],
    config: &TimeScalingConfig,
    scratch: &'s mut (Scratch, Vec<MotionSegment>),
) -> Result<(&'s [MotionSegment], bool), SplineError> {
    let axes = &config.axes;
    let (work, best) = scratch;
    let mut h = initial_times(chunk, axes);
    let floor = normalised_times(chunk, axes);
    // Balancing: move every segment's ratio towards 1, shrinking slack segments too, and keep the
    // shortest feasible timing seen (its segments in `best`).
    let mut best_duration: Option<f64> = None;
    for _ in 0..config.balance_rounds {
        spline_chunk(chunk, &h, work)?;
        if fill_ratios(work, axes)? <= SAFE_RATIO {
            let duration: f64 = h.iter().sum();
            if best_duration.is_none_or(|d| duration < d) {
                best_duration = Some(duration);
                best.clear();
                best.extend_from_slice(&work.segments);
            }
        }
        for ((hk, f), lower) in h.iter_mut().zip(&work.ratios).zip(&floor) {
            *hk = (*hk * f.clamp(0.5, 2.0).sqrt()).max(*lower);
        }
    }
    let uniform = stretch_until_feasible(chunk, config, h, work)?;
    let duration = work.segments.last().map_or(0.0, |s| s.t1);
    match best_duration {
        Some(best_duration) if best_duration < duration => Ok((best, false)),
        _ => Ok((&work.segments, uniform)),
    }
}

/// The largest limit ratio the scaling accepts: a hair below 1, so that the rounding in shifting
/// the chunk to its start time (and in a caller's own re-check) cannot push a ratio above 1.
const SAFE_RATIO: f64 = 1.0 - 1e-9;

/// Limit ratios of `scratch.segments` into `scratch.ratios`; returns the largest, or an error for
/// any non-finite one (which `max` would hide).
fn fill_ratios(scratch: &mut Scratch, axes: &[Kinematics; 3]) -> Result<f64, SplineError> {
    scratch.ratios.clear();
    let mut worst: f64 = 0.0;
    for s in &scratch.segments {
        let ratio = segment_ratio(s, axes);
        if !ratio.is_finite() {
            return Err(SplineError::TimeScalingFailed { ratio });
        }
        worst = worst.max(ratio);
        scratch.ratios.push(ratio);
    }
    Ok(worst)
}

/// The normalised step times `max_a |Δx_a| / v_max_a`: no step can be faster.
fn normalised_times(chunk: &[TimeKnot], axes: &[Kinematics; 3]) -> Vec<f64> {
    chunk
        .windows(2)
        .map(|w| {
            (0..3)
                .map(|a| (w[1].position[a] - w[0].position[a]).abs() / axes[a].v_max)
                .fold(0.0, f64::max)
        })
        .collect()
}

/// Stretches offending segments by `sqrt(f)` for `max_iterations` rounds, then the whole chunk
/// uniformly, until `scratch.segments` are feasible; returns whether the uniform stretch was used.
fn stretch_until_feasible(
    chunk: &[TimeKnot],
    config: &TimeScalingConfig,
    mut h: Vec<f64>,
    scratch: &mut Scratch,
) -> Result<bool, SplineError> {
    let axes = &config.axes;
    let mut uniform = false;
    let mut rounds = 0;
    loop {
        spline_chunk(chunk, &h, scratch)?;
        let worst = fill_ratios(scratch, axes)?;
        if worst <= SAFE_RATIO {
            return Ok(uniform);
        }
        if rounds > config.max_iterations + 16 {
            // The uniform stretch is exact up to rounding, so this means degenerate input.
            return Err(SplineError::TimeScalingFailed { ratio: worst });
        }
        if rounds < config.max_iterations {
            for (hk, f) in h.iter_mut().zip(&scratch.ratios) {
                if *f > 1.0 {
                    *hk *= f.sqrt();
                }
            }
        } else {
            // Exact in real arithmetic; the tiny margin absorbs rounding, and the loop re-checks.
            uniform = true;
            let factor = worst / SAFE_RATIO * (1.0 + 1e-12);
            h.iter_mut().for_each(|hk| *hk *= factor);
        }
        rounds += 1;
    }
}

/// First guess of the knot-to-knot times of a rest-to-rest chunk: a speed profile along the knot
/// polyline. Each step gets the limits of its direction (`min_a v_max_a/|u_a|`, `min_a a_max_a/|u_a|`,
/// which is the thesis' normalisation: the slowest axis sets the pace, the others are slowed with it);
/// each inner knot gets the speed at which turning from one step's direction to the next within
/// the two half steps keeps every axis' acceleration within its limit; forward and backward passes make
/// the knot speeds reachable; each step then takes its trapezoidal time between its end speeds.
/// Never shorter than `max_a |Δx_a| / v_max_a`, the normalised step time.
fn initial_times(chunk: &[TimeKnot], axes: &[Kinematics; 3]) -> Vec<f64> {
    let steps: Vec<([f64; 3], f64)> = chunk
        .windows(2)
        .map(|w| {
            let d = sub(w[1].position, w[0].position);
            let length = norm(d);
            (d.map(|x| x / length), length)
        })
        .collect();
    let limits: Vec<(f64, f64)> = steps
        .iter()
        .map(|(u, _)| {
            (0..3).fold((f64::INFINITY, f64::INFINITY), |(v, a), axis| {
                let share = u[axis].abs();
                if share > 0.0 {
                    (
                        v.min(axes[axis].v_max / share),
                        a.min(axes[axis].a_max / share),
                    )
                } else {
                    (v, a)
                }
            })
        })
        .collect();
    let floor = normalised_times(chunk, axes);
    let n = steps.len();
    let mut speed = vec![0.0; n + 1];
    for j in 1..n {
        let (u0, d0) = steps[j - 1];
        let (u1, d1) = steps[j];
        let mut cap = limits[j - 1].0.min(limits[j].0);
        for axis in 0..3 {
            let turn = (u1[axis] - u0[axis]).abs();
            if turn > 0.0 {
                cap = cap.min((axes[axis].a_max * 0.5 * (d0 + d1) / turn).sqrt());
            }
        }
        speed[j] = cap;
    }
    for j in 1..=n {
        speed[j] =
            speed[j].min((speed[j - 1].powi(2) + 2.0 * limits[j - 1].1 * steps[j - 1].1).sqrt());
    }
    for j in (0..n).rev() {
        speed[j] = speed[j].min((speed[j + 1].powi(2) + 2.0 * limits[j].1 * steps[j].1).sqrt());
    }
    (0..n)
        .map(|k| {
            let ((_, d), (cap, accel)) = (steps[k], limits[k]);
            let (v0, v1) = (speed[k], speed[k + 1]);
            let peak = cap.min(((2.0 * accel * d + v0 * v0 + v1 * v1) / 2.0).sqrt());
            let ramps = (2.0 * peak - v0 - v1) / accel;
            let cruise =
                (d - (2.0 * peak * peak - v0 * v0 - v1 * v1) / (2.0 * accel)).max(0.0) / peak;
            (ramps + cruise).max(floor[k])
        })
        .collect()
}

/// Buffers of the time scaling, reused across a route's chunks and balancing rounds so that one
/// round allocates nothing.
#[derive(Default)]
struct Scratch {
    /// Knot times of the chunk.
    t: Vec<f64>,
    /// Per segment, the slopes `δ_i = (y_{i+1} − y_i) / h_i` of the three axes.
    slope: Vec<[f64; 3]>,
    /// Thomas elimination: the reduced super-diagonal `c'_i` (the same for all three axes, whose
    /// systems share the matrix) and the reduced right-hand sides `d'_i` per axis.
    reduced: Vec<f64>,
    rhs: Vec<[f64; 3]>,
    /// The chunk's segments and their limit ratios.
    segments: Vec<MotionSegment>,
    ratios: Vec<f64>,
}

/// Splines the three axes of a chunk over the knot times given by the steps `h`, at rest at both
/// ends (clamped, slope 0), into `scratch.segments`.
///
/// The three clamped systems for `c_i = S''(t_i)/2`,
/// `h_{i−1} c_{i−1} + 2(h_{i−1} + h_i) c_i + h_i c_{i+1} = 3(δ_i − δ_{i−1})` with the end rows
/// `2h_0 c_0 + h_0 c_1 = 3δ_0` and `h_{n−1} c_{n−1} + 2h_{n−1} c_n = −3δ_{n−1}`, share their matrix
/// (it depends on the times only), so one Thomas elimination serves all three right-hand sides. The
/// matrix is strictly diagonally dominant, so the elimination needs no pivoting. The result equals
/// [`CubicSpline::clamped`](crate::CubicSpline::clamped) per axis (tested against it).
fn spline_chunk(chunk: &[TimeKnot], h: &[f64], scratch: &mut Scratch) -> Result<(), SplineError> {
    let n = h.len();
    let Scratch {
        t,
        slope,
        reduced,
        rhs,
        segments,
        ..
    } = scratch;
    if n == 0 || chunk.len() != n + 1 {
        return Err(SplineError::TooFewPoints { given: chunk.len() });
    }
    t.clear();
    t.push(0.0);
    let mut now = 0.0;
    for hk in h {
        now += hk;
        t.push(now);
    }
    for (index, knot) in chunk.iter().enumerate() {
        for y in knot.position {
            if !y.is_finite() || !t[index].is_finite() {
                return Err(SplineError::NonFinitePoint {
                    index,
                    x: t[index],
                    y,
                });
            }
        }
        if index > 0 && t[index] <= t[index - 1] {
            let y_first = chunk[index - 1].position[0];
            return Err(SplineError::DuplicateX {
                first: index - 1,
                second: index,
                x: t[index],
                y_first,
                y_second: knot.position[0],
            });
        }
    }
    slope.clear();
    slope.extend((0..n).map(|i| {
        let (p0, p1) = (chunk[i].position, chunk[i + 1].position);
        std::array::from_fn(|a| (p1[a] - p0[a]) / h[i])
    }));
    // Forward elimination.
    reduced.clear();
    rhs.clear();
    let inv = 1.0 / (2.0 * h[0]);
    reduced.push(h[0] * inv);
    rhs.push(slope[0].map(|d| 3.0 * d * inv));
    for i in 1..=n {
        let (below, upper) = (h[i - 1], if i < n { h[i] } else { 0.0 });
        let inv = 1.0 / (2.0 * (below + upper) - below * reduced[i - 1]);
        let prev = rhs[i - 1];
        let right: [f64; 3] = std::array::from_fn(|a| {
            let next = if i < n { slope[i][a] } else { 0.0 };
            (3.0 * (next - slope[i - 1][a]) - below * prev[a]) * inv
        });
        reduced.push(upper * inv);
        rhs.push(right);
    }
    // Back substitution: `rhs[i]` becomes `c_i`.
    for i in (0..n).rev() {
        let next = rhs[i + 1];
        for (a, c) in rhs[i].iter_mut().enumerate() {
            *c -= reduced[i] * next[a];
        }
    }
    segments.clear();
    segments.extend((0..n).map(|i| {
        let (c0, c1) = (rhs[i], rhs[i + 1]);
        let coefficients = std::array::from_fn(|a| {
            [
                chunk[i].position[a],
                slope[i][a] - h[i] * (2.0 * c0[a] + c1[a]) / 3.0,
                c0[a],
                (c1[a] - c0[a]) / (3.0 * h[i]),
            ]
        });
        MotionSegment {
            t0: t[i],
            t1: t[i + 1],
            coefficients,
            piece: chunk[i].piece,
        }
    }));
    Ok(())
}

/// Fastest rest-to-rest time over `distance` with speed limit `v_max` and acceleration limit
/// `a_max`: the trapezoidal (or, when `v_max` is not reached, triangular) profile.
pub fn trapezoid_time(distance: f64, v_max: f64, a_max: f64) -> f64 {
    let distance = distance.abs();
    if distance * a_max >= v_max * v_max {
        distance / v_max + v_max / a_max
    } else {
        2.0 * (distance / a_max).sqrt()
    }
}

/// A duration no motion through the same knots (with the same stops) can undercut under `axes`;
/// see the module documentation.
pub fn duration_lower_bound(knots: &[TimeKnot], axes: &[Kinematics; 3]) -> f64 {
    let mut total = 0.0;
    for chunk in chunks(knots) {
        let steps: f64 = normalised_times(chunk, axes).iter().sum();
        let mut travel = [0.0; 3];
        for w in chunk.windows(2) {
            let d = sub(w[1].position, w[0].position);
            for a in 0..3 {
                travel[a] += d[a].abs();
            }
        }
        let axis_bound = (0..3)
            .map(|a| trapezoid_time(travel[a], axes[a].v_max, axes[a].a_max))
            .fold(0.0, f64::max);
        total += steps.max(axis_bound);
    }
    total
}

/// The rest-to-rest chunks of a knot chain: from one stop to the next (sharing the stop knot).
fn chunks(knots: &[TimeKnot]) -> impl Iterator<Item = &[TimeKnot]> {
    let mut start = 0;
    (1..knots.len()).filter_map(move |end| {
        if knots[end].stop || end + 1 == knots.len() {
            let chunk = &knots[start..=end];
            start = end;
            Some(chunk)
        } else {
            None
        }
    })
}

/// Time to drive `waypoints` corner to corner on straight legs, stopping at every corner, with the
/// fastest synchronised trapezoidal profile per leg (all axes follow the leg's line, so the leg's
/// limits are `min_a v_max_a / |u_a|` and `min_a a_max_a / |u_a|` for its unit direction `u`).
pub fn stop_and_go_time(waypoints: &[[f64; 3]], axes: &[Kinematics; 3]) -> f64 {
    waypoints
        .windows(2)
        .map(|w| {
            let d = sub(w[1], w[0]);
            let length = norm(d);
            if length == 0.0 {
                return 0.0;
            }
            let (mut v, mut a) = (f64::INFINITY, f64::INFINITY);
            for axis in 0..3 {
                let share = d[axis].abs() / length;
                if share > 0.0 {
                    v = v.min(axes[axis].v_max / share);
                    a = a.min(axes[axis].a_max / share);
                }
            }
            trapezoid_time(length, v, a)
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::CubicSpline;
    use proptest::prelude::*;

    fn chunk_and_steps() -> impl Strategy<Value = (Vec<TimeKnot>, Vec<f64>)> {
        (2usize..24).prop_flat_map(|knots| {
            (
                prop::collection::vec(prop::array::uniform3(-500.0..500.0f64), knots),
                prop::collection::vec(1e-3..2.0f64, knots - 1),
            )
                .prop_map(|(positions, h)| {
                    let chunk = positions
                        .into_iter()
                        .enumerate()
                        .map(|(i, position)| TimeKnot {
                            position,
                            stop: false,
                            piece: i / 3,
                        })
                        .collect();
                    (chunk, h)
                })
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// The shared-matrix solve of all three axes against the one-dimensional clamped spline
        /// (a separate two-way elimination), axis by axis.
        #[test]
        fn three_axis_solve_equals_the_clamped_spline_per_axis((chunk, h) in chunk_and_steps()) {
            let mut scratch = Scratch::default();
            spline_chunk(&chunk, &h, &mut scratch).unwrap();
            prop_assert_eq!(scratch.segments.len(), h.len());
            let mut t = vec![0.0];
            for hk in &h {
                t.push(t.last().unwrap() + hk);
            }
            for a in 0..3 {
                let points: Vec<(f64, f64)> =
                    t.iter().zip(&chunk).map(|(&t, k)| (t, k.position[a])).collect();
                let reference = CubicSpline::clamped(&points, 0.0, 0.0).unwrap();
                for (ours, theirs) in scratch.segments.iter().zip(reference.segments()) {
                    prop_assert_eq!(ours.t0, theirs.x0);
                    prop_assert_eq!(ours.t1, theirs.x1);
                    let want = [theirs.a, theirs.b, theirs.c, theirs.d];
                    for k in 0..4 {
                        // Relative to the coefficient, or to its natural scale (position / h^k)
                        // where it is near zero.
                        let scale =
                            want[k].abs().max(500.0 / (ours.t1 - ours.t0).powi(k as i32) + 1.0);
                        prop_assert!(
                            (ours.coefficients[a][k] - want[k]).abs() <= 1e-9 * scale,
                            "axis {} coefficient {}: {} vs {}", a, k, ours.coefficients[a][k], want[k]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn degenerate_steps_are_errors_not_panics() {
        let knot = |x: f64| TimeKnot {
            position: [x, 0.0, 0.0],
            stop: false,
            piece: 0,
        };
        let chunk = [knot(0.0), knot(1.0), knot(2.0)];
        let mut scratch = Scratch::default();
        assert!(matches!(
            spline_chunk(&chunk, &[1.0, 0.0], &mut scratch),
            Err(SplineError::DuplicateX {
                first: 1,
                second: 2,
                ..
            })
        ));
        assert!(matches!(
            spline_chunk(&chunk, &[1.0, f64::NAN], &mut scratch),
            Err(SplineError::NonFinitePoint { index: 2, .. })
        ));
        assert!(spline_chunk(&chunk[..1], &[], &mut scratch).is_err());
    }
}
