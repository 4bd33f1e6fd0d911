//! 3D route smoothing (thesis §2.4.7): the [`Smoother`] trait, its strategies and their wrappers.
//!
//! The thesis' stakeholders required the smoothing algorithm to be exchangeable, so every strategy
//! turns a waypoint chain into the same plain [`SmoothedRoute`]: a chain of [`RoutePiece`]s over a
//! path parameter `s`, each knowing which original waypoints and corners shaped it.
//!
//! * [`NaturalSpline`] — one natural cubic spline per axis over the **cumulative chord length**
//!   (split at reversals, where the arm must stop anyway)
//!   `s_k = Σ |P_{j+1} − P_j|`. Chord length, not time, because time is not known yet when the route
//!   is smoothed (it depends on the curve and on the axes' limits, see [`crate::axes`]); because it
//!   depends on geometry only, the curve is the same for any arm speed; and because spacing the
//!   parameter like the waypoints avoids the loops and overshoots a uniform parameter gives on
//!   unevenly spaced waypoints.
//! * [`SinusEdges`] — straight legs joined by `sin[0; π]` blends (thesis Fig. 2.16).
//! * [`SharpCorners`] — the unsmoothed polyline that stops at every corner (the fallback of last
//!   resort, and the stop-and-go baseline).
//!
//! Rules compose by wrapping, not by flags: [`MinimumDistance`] hands short legs to a fallback
//! smoother (thesis Fig. 2.21), [`SharpAt`] forces a stop at chosen corners. Smoothing is blind to
//! obstacles (§2.4.7, last paragraph): a caller re-checks [`RoutePiece::bounding_box`] (exact) or
//! [`SmoothedRoute::position`] against its scene and, for a piece that collides, wraps the smoother in
//! `SharpAt` with [`RoutePiece::corners`] — corner by corner until the route is clear; with every
//! corner sharp the route is the original, collision-free polyline.

use gantry_units::poly::derivative_roots;
use serde::{Deserialize, Serialize};

use crate::{CubicSpline, SplineError};

/// A waypoint of a route in the engine's internal length unit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Waypoint3 {
    /// x coordinate.
    pub x: f64,
    /// y coordinate.
    pub y: f64,
    /// z coordinate.
    pub z: f64,
}

impl Waypoint3 {
    /// A waypoint at (x, y, z).
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Self { x, y, z }
    }

    /// The coordinates as an array indexed by axis (0 = x, 1 = y, 2 = z).
    pub const fn to_array(self) -> [f64; 3] {
        [self.x, self.y, self.z]
    }

    /// Euclidean distance to `other`.
    pub fn distance(self, other: Self) -> f64 {
        norm(sub(other.to_array(), self.to_array()))
    }
}

impl From<[f64; 3]> for Waypoint3 {
    fn from([x, y, z]: [f64; 3]) -> Self {
        Self { x, y, z }
    }
}

/// The geometry of one piece, over its local parameter `σ ∈ [0, s1 − s0]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum PieceShape {
    /// Per axis `p_a(σ) = c[a][0] + c[a][1]·σ + c[a][2]·σ² + c[a][3]·σ³` (straight legs are cubics
    /// with `c2 = c3 = 0`).
    Cubic {
        /// Coefficients `c0 … c3` per axis.
        coefficients: [[f64; 4]; 3],
    },
    /// `p(u) = start + u·chord + height·sin(π u)·normal` with `u = σ / |chord|` (thesis Fig. 2.16).
    SineBlend {
        /// Where the blend leaves the incoming line.
        start: [f64; 3],
        /// From `start` to where the blend joins the outgoing line.
        chord: [f64; 3],
        /// Unit vector perpendicular to the chord, towards the moved corner point.
        normal: [f64; 3],
        /// Height of the sine bump over the chord.
        height: f64,
    },
}

/// One piece of a smoothed route.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RoutePiece {
    /// Path parameter where the piece starts.
    pub s0: f64,
    /// Path parameter where the piece ends.
    pub s1: f64,
    /// The curve.
    pub shape: PieceShape,
    /// The original waypoints (indices into the smoothed route) whose leg this piece covers; a sine
    /// blend covers its corner `(k, k)`.
    pub waypoints: (usize, usize),
    /// Smoothed original corners that shaped this piece. Forcing these corners sharp (see
    /// [`SharpAt`]) replaces the piece by straight legs.
    pub corners: Vec<usize>,
    /// Whether the axes must be at rest at the end of this piece (route end or sharp corner).
    pub stop_after: bool,
}

impl RoutePiece {
    /// Parameter length `s1 − s0`.
    pub fn length(&self) -> f64 {
        self.s1 - self.s0
    }

    /// Position at local parameter `sigma ∈ [0, length]`.
    pub fn position(&self, sigma: f64) -> [f64; 3] {
        match self.shape {
            PieceShape::Cubic { coefficients } => {
                coefficients.map(|c| ((c[3] * sigma + c[2]) * sigma + c[1]) * sigma + c[0])
            }
            PieceShape::SineBlend {
                start,
                chord,
                normal,
                height,
            } => {
                let u = sigma / self.length();
                let bump = height * (std::f64::consts::PI * u).sin();
                std::array::from_fn(|a| start[a] + u * chord[a] + bump * normal[a])
            }
        }
    }

    /// Derivative of the position with respect to the path parameter.
    pub fn tangent(&self, sigma: f64) -> [f64; 3] {
        match self.shape {
            PieceShape::Cubic { coefficients } => {
                coefficients.map(|c| (3.0 * c[3] * sigma + 2.0 * c[2]) * sigma + c[1])
            }
            PieceShape::SineBlend {
                chord,
                normal,
                height,
                ..
            } => {
                let length = self.length();
                let pi = std::f64::consts::PI;
                let slope = height * pi * (pi * sigma / length).cos();
                std::array::from_fn(|a| (chord[a] + slope * normal[a]) / length)
            }
        }
    }

    /// Second derivative of the position with respect to the path parameter.
    pub fn curvature_vector(&self, sigma: f64) -> [f64; 3] {
        match self.shape {
            PieceShape::Cubic { coefficients } => {
                coefficients.map(|c| 6.0 * c[3] * sigma + 2.0 * c[2])
            }
            PieceShape::SineBlend { normal, height, .. } => {
                let length = self.length();
                let pi = std::f64::consts::PI;
                let bend = -height * pi * pi * (pi * sigma / length).sin() / (length * length);
                normal.map(|n| bend * n)
            }
        }
    }

    /// The exact axis-aligned box around the piece (closed-form extrema per axis), as (min, max):
    /// the cheap first test of a collision re-check.
    pub fn bounding_box(&self) -> ([f64; 3], [f64; 3]) {
        let length = self.length();
        let start = self.position(0.0);
        let end = self.position(length);
        let mut low: [f64; 3] = std::array::from_fn(|a| start[a].min(end[a]));
        let mut high: [f64; 3] = std::array::from_fn(|a| start[a].max(end[a]));
        for (axis, sigma) in self.interior_extrema() {
            let p = self.position(sigma)[axis];
            low[axis] = low[axis].min(p);
            high[axis] = high[axis].max(p);
        }
        (low, high)
    }

    /// Parameters inside the piece where one axis' coordinate has a zero derivative.
    fn interior_extrema(&self) -> Vec<(usize, f64)> {
        let length = self.length();
        let mut found = Vec::new();
        match self.shape {
            PieceShape::Cubic { coefficients } => {
                for (axis, c) in coefficients.iter().enumerate() {
                    for root in derivative_roots(c).into_iter().flatten() {
                        if root > 0.0 && root < length {
                            found.push((axis, root));
                        }
                    }
                }
            }
            PieceShape::SineBlend {
                chord,
                normal,
                height,
                ..
            } => {
                // d/du: chord_a + height·π·cos(πu)·normal_a = 0.
                for axis in 0..3 {
                    let k = height * std::f64::consts::PI * normal[axis];
                    if k != 0.0 {
                        let cos = -chord[axis] / k;
                        if (-1.0..=1.0).contains(&cos) {
                            found.push((axis, cos.acos() / std::f64::consts::PI * length));
                        }
                    }
                }
            }
        }
        found
    }
}

/// A smoothed route: pieces in order, with the waypoints it was made from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SmoothedRoute {
    /// The pieces, contiguous in `s` and in space.
    pub pieces: Vec<RoutePiece>,
    /// The original waypoints.
    pub waypoints: Vec<Waypoint3>,
}

impl SmoothedRoute {
    /// Total parameter length.
    pub fn length(&self) -> f64 {
        self.pieces.last().map_or(0.0, |p| p.s1)
    }

    /// Position at path parameter `s` (clamped to the route).
    pub fn position(&self, s: f64) -> [f64; 3] {
        let index = self
            .pieces
            .partition_point(|p| p.s1 < s)
            .min(self.pieces.len().saturating_sub(1));
        match self.pieces.get(index) {
            Some(piece) => piece.position((s - piece.s0).clamp(0.0, piece.length())),
            None => self.waypoints.first().map_or([0.0; 3], |w| w.to_array()),
        }
    }

    /// Indices of the pieces that `corner` shaped: what changes when that corner is made sharp.
    pub fn pieces_of_corner(&self, corner: usize) -> Vec<usize> {
        (0..self.pieces.len())
            .filter(|&i| self.pieces[i].corners.contains(&corner))
            .collect()
    }

    /// Appends `other` (smoothed from waypoints `offset …` of the full route), shifting its indices
    /// and parameters; the junction becomes a stop.
    fn append(&mut self, mut other: SmoothedRoute, offset: usize) {
        let shift = self.length();
        if let Some(last) = self.pieces.last_mut() {
            last.stop_after = true;
        }
        for mut piece in other.pieces.drain(..) {
            piece.s0 += shift;
            piece.s1 += shift;
            piece.waypoints = (piece.waypoints.0 + offset, piece.waypoints.1 + offset);
            for corner in &mut piece.corners {
                *corner += offset;
            }
            self.pieces.push(piece);
        }
    }
}

/// A route smoothing strategy (thesis §2.4.7; exchangeable by requirement).
pub trait Smoother {
    /// Smooths the waypoint chain `route` (start, corners …, goal).
    ///
    /// # Errors
    /// Fewer than two waypoints, non-finite coordinates or two consecutive equal waypoints.
    fn smooth(&self, route: &[Waypoint3]) -> Result<SmoothedRoute, SplineError>;
}

impl<S: Smoother + ?Sized> Smoother for &S {
    fn smooth(&self, route: &[Waypoint3]) -> Result<SmoothedRoute, SplineError> {
        (**self).smooth(route)
    }
}

impl<S: Smoother + ?Sized> Smoother for Box<S> {
    fn smooth(&self, route: &[Waypoint3]) -> Result<SmoothedRoute, SplineError> {
        (**self).smooth(route)
    }
}

impl<S: Smoother + ?Sized> Smoother for std::sync::Arc<S> {
    fn smooth(&self, route: &[Waypoint3]) -> Result<SmoothedRoute, SplineError> {
        (**self).smooth(route)
    }
}

/// Checks the preconditions every smoother shares.
fn validate(route: &[Waypoint3]) -> Result<(), SplineError> {
    if route.len() < 2 {
        return Err(SplineError::TooFewWaypoints { given: route.len() });
    }
    for (index, w) in route.iter().enumerate() {
        if !(w.x.is_finite() && w.y.is_finite() && w.z.is_finite()) {
            return Err(SplineError::NonFiniteWaypoint {
                index,
                x: w.x,
                y: w.y,
                z: w.z,
            });
        }
        if index > 0 && route[index - 1] == *w {
            return Err(SplineError::RepeatedWaypoint {
                first: index - 1,
                second: index,
                x: w.x,
                y: w.y,
                z: w.z,
            });
        }
    }
    Ok(())
}

/// A straight piece from `from` to `to` starting at parameter `s0`.
fn line(from: [f64; 3], to: [f64; 3], s0: f64, waypoints: (usize, usize)) -> RoutePiece {
    let d = sub(to, from);
    let length = norm(d);
    RoutePiece {
        s0,
        s1: s0 + length,
        shape: PieceShape::Cubic {
            coefficients: std::array::from_fn(|a| [from[a], d[a] / length, 0.0, 0.0]),
        },
        waypoints,
        corners: Vec::new(),
        stop_after: false,
    }
}

/// Natural cubic spline per axis over cumulative chord length (thesis "Cubic Spline Interpolation").
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NaturalSpline;

impl Smoother for NaturalSpline {
    fn smooth(&self, route: &[Waypoint3]) -> Result<SmoothedRoute, SplineError> {
        validate(route)?;
        // A spline through a reversal (U-turn) has a cusp there; the arm stops anyway, so reversals
        // split the route into runs that are splined separately.
        let last = route.len() - 1;
        let reversals: Vec<usize> = (1..last).filter(|&k| is_reversal(route, k)).collect();
        if !reversals.is_empty() {
            let boundaries: Vec<usize> = std::iter::once(0)
                .chain(reversals)
                .chain(std::iter::once(last))
                .collect();
            return smooth_runs(route, &boundaries, |_| self as &dyn Smoother);
        }
        let mut s = Vec::with_capacity(route.len());
        let mut total = 0.0;
        for (i, w) in route.iter().enumerate() {
            if i > 0 {
                total += route[i - 1].distance(*w);
            }
            s.push(total);
        }
        let mut axes = Vec::with_capacity(3);
        for axis in 0..3 {
            let points: Vec<(f64, f64)> = route
                .iter()
                .zip(&s)
                .map(|(w, &s)| (s, w.to_array()[axis]))
                .collect();
            axes.push(CubicSpline::natural(&points)?);
        }
        let last = route.len() - 1;
        let pieces = (0..last)
            .map(|i| {
                let coefficients = std::array::from_fn(|a| {
                    let seg = axes[a].segments()[i];
                    [seg.a, seg.b, seg.c, seg.d]
                });
                RoutePiece {
                    s0: s[i],
                    s1: s[i + 1],
                    shape: PieceShape::Cubic { coefficients },
                    waypoints: (i, i + 1),
                    // Every inner waypoint shapes the whole spline, but its own two legs by far the
                    // most; making both ends sharp turns this leg straight.
                    corners: [i, i + 1]
                        .into_iter()
                        .filter(|&k| k > 0 && k < last)
                        .collect(),
                    stop_after: i + 1 == last,
                }
            })
            .collect();
        Ok(SmoothedRoute {
            pieces,
            waypoints: route.to_vec(),
        })
    }
}

/// Whether the route turns back on itself at inner waypoint `k`.
fn is_reversal(route: &[Waypoint3], k: usize) -> bool {
    let p = |i: usize| route[i].to_array();
    let (a1, a2) = (unit(sub(p(k - 1), p(k))), unit(sub(p(k + 1), p(k))));
    norm(sub(a1, a2)) < REVERSAL
}

/// Straight legs with a stop at every corner: no smoothing at all (the no-op strategy, for callers
/// that must run unsmoothed and as the fallback of last resort).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SharpCorners;

impl Smoother for SharpCorners {
    fn smooth(&self, route: &[Waypoint3]) -> Result<SmoothedRoute, SplineError> {
        validate(route)?;
        let mut pieces: Vec<RoutePiece> = Vec::with_capacity(route.len() - 1);
        for i in 0..route.len() - 1 {
            let s0 = pieces.last().map_or(0.0, |p| p.s1);
            let mut piece = line(route[i].to_array(), route[i + 1].to_array(), s0, (i, i + 1));
            piece.stop_after = true;
            pieces.push(piece);
        }
        Ok(SmoothedRoute {
            pieces,
            waypoints: route.to_vec(),
        })
    }
}

/// Sinus edges (thesis §2.4.7 "Sinus Edges", Fig. 2.16).
///
/// For every inner waypoint `M` with neighbours `P_S`, `P_E`: the radius is
/// `r = min(|P_M − P_S|, |P_E − P_M|) / 2`; `M` is moved by `move_fraction · r` (the thesis' `r/2`)
/// along the outer bisector of its corner, which keeps its directions to both neighbours symmetric;
/// the moved points are joined by straight lines, and each corner is replaced by
/// `p(u) = E1 + u·(E2 − E1) + h·sin(π u)·n`, `u ∈ [0, 1]`, between the points `E1`, `E2` where the
/// lines meet the circle of radius `r` around `M`.
///
/// Interpretation (the thesis leaves it open): a `sin[0; π]` bump over a chord can only match both
/// incoming angles when the chord ends are equally far from the moved point, so both are placed at
/// the nearer of the two circle intersections (and at most half of a line shared with the next
/// blend, so blends never overlap). With `h = ℓ·|u1 + u2| / π` (`ℓ` the distance of both ends from
/// the moved point, `u1`, `u2` the unit directions of the lines) the bump's end tangents are exactly
/// the lines', and its second derivative vanishes at both ends, so the route is
/// curvature-continuous. The blend stays inside the triangle `E1 M' E2` (because `sin x ≤ x`),
/// hence inside the circle of radius `r` around the original waypoint. A straight-through corner
/// keeps its point (and is blended only if a moved neighbour made it turn); a reversal (U-turn)
/// cannot be blended and becomes a stop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SinusEdges {
    /// How far the middle point moves, as a fraction of `r` (thesis: 0.5).
    pub move_fraction: f64,
}

impl Default for SinusEdges {
    fn default() -> Self {
        Self { move_fraction: 0.5 }
    }
}

/// Corners whose direction change is below this (|u1 + u2| close to 0) are straight.
const STRAIGHT: f64 = 1e-9;
/// Corners whose legs are this close to parallel (|u1 − u2| close to 0) are reversals.
const REVERSAL: f64 = 1e-6;

impl Smoother for SinusEdges {
    fn smooth(&self, route: &[Waypoint3]) -> Result<SmoothedRoute, SplineError> {
        validate(route)?;
        if !(self.move_fraction.is_finite() && (0.0..1.0).contains(&self.move_fraction)) {
            return Err(SplineError::InvalidConfig {
                field: "move_fraction",
                value: self.move_fraction,
                reason: "must be in [0, 1) so the moved point stays inside the circle of radius r; the thesis uses 0.5",
            });
        }
        let p: Vec<[f64; 3]> = route.iter().map(|w| w.to_array()).collect();
        let last = p.len() - 1;
        // Classify corners and move the blended ones.
        #[derive(Clone, Copy, PartialEq)]
        enum Corner {
            End,
            Straight,
            Reversal,
            Blend { radius: f64 },
        }
        let mut kind = vec![Corner::End; p.len()];
        let mut moved = p.clone();
        for k in 1..last {
            let (to_prev, to_next) = (sub(p[k - 1], p[k]), sub(p[k + 1], p[k]));
            let (a1, a2) = (unit(to_prev), unit(to_next));
            let bisector = add(a1, a2);
            kind[k] = if is_reversal(route, k) {
                Corner::Reversal
            } else if norm(bisector) < STRAIGHT {
                Corner::Straight
            } else {
                let radius = 0.5 * norm(to_prev).min(norm(to_next));
                let outward = scale(unit(bisector), -1.0);
                moved[k] = add(p[k], scale(outward, self.move_fraction * radius));
                Corner::Blend { radius }
            };
        }
        // Per corner: blend start E1, blend end E2 and the bump vector h·n.
        type Blend = ([f64; 3], [f64; 3], [f64; 3]);
        let mut blends: Vec<Option<Blend>> = vec![None; p.len()];
        for k in 1..last {
            // A straight corner stays unmoved but may have turned because a neighbour moved; it
            // is blended too so the route stays tangent-continuous.
            let radius = match kind[k] {
                Corner::Blend { radius } => radius,
                Corner::Straight => 0.5 * norm(sub(p[k - 1], p[k])).min(norm(sub(p[k + 1], p[k]))),
                Corner::End | Corner::Reversal => continue,
            };
            let m = moved[k];
            let (leg_in, leg_out) = (sub(moved[k - 1], m), sub(moved[k + 1], m));
            let (u1, u2) = (unit(leg_in), unit(leg_out));
            let w = sub(m, p[k]);
            let exit = |u: [f64; 3]| {
                let wu = dot(w, u);
                -wu + (wu * wu - dot(w, w) + radius * radius).max(0.0).sqrt()
            };
            // A leg shared with another inner corner is split between the two blends; a leg to the
            // route's start or goal belongs to this blend alone.
            let share = |neighbour: usize| {
                if neighbour == 0 || neighbour == last {
                    1.0
                } else {
                    0.5
                }
            };
            let reach = exit(u1)
                .min(exit(u2))
                .min(share(k - 1) * norm(leg_in))
                .min(share(k + 1) * norm(leg_out));
            let sum = add(u1, u2);
            if norm(sum) < STRAIGHT || reach <= 0.0 {
                continue;
            }
            let e1 = add(m, scale(u1, reach));
            let e2 = add(m, scale(u2, reach));
            let height = reach * norm(sum) / std::f64::consts::PI;
            let normal = scale(unit(sum), -1.0);
            blends[k] = Some((
                e1,
                e2,
                [normal[0] * height, normal[1] * height, normal[2] * height],
            ));
        }
        // Assemble lines and blends.
        let mut pieces: Vec<RoutePiece> = Vec::new();
        let mut cursor = moved[0];
        let mut cursor_waypoint = 0;
        let s_end = |pieces: &Vec<RoutePiece>| pieces.last().map_or(0.0, |q: &RoutePiece| q.s1);
        for k in 1..=last {
            let target = blends[k].map_or(moved[k], |(e1, _, _)| e1);
            if norm(sub(target, cursor)) > 0.0 {
                pieces.push(line(cursor, target, s_end(&pieces), (cursor_waypoint, k)));
            }
            if let Some((e1, e2, bump)) = blends[k] {
                let chord = sub(e2, e1);
                let s0 = s_end(&pieces);
                let height = norm(bump);
                pieces.push(RoutePiece {
                    s0,
                    s1: s0 + norm(chord),
                    shape: PieceShape::SineBlend {
                        start: e1,
                        chord,
                        normal: unit(bump),
                        height,
                    },
                    waypoints: (k, k),
                    corners: vec![k],
                    stop_after: false,
                });
                cursor = e2;
            } else {
                cursor = moved[k];
                if let Some(piece) = pieces.last_mut() {
                    piece.stop_after = kind[k] != Corner::Straight;
                }
            }
            cursor_waypoint = k;
        }
        Ok(SmoothedRoute {
            pieces,
            waypoints: route.to_vec(),
        })
    }
}

/// Thesis Fig. 2.21 as a wrapper: legs shorter than `min_distance` are not given to `inner` (a cubic
/// spline over them overshoots) but to `fallback`; consecutive short legs form one run, and the
/// waypoints where a run of short legs meets a run of long ones become stops.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MinimumDistance<S, F> {
    /// Smoother for runs of legs at least `min_distance` long.
    pub inner: S,
    /// Smoother for runs of shorter legs (e.g. [`SinusEdges`] or [`SharpCorners`]).
    pub fallback: F,
    /// Minimum waypoint distance for `inner`.
    pub min_distance: f64,
}

impl<S: Smoother, F: Smoother> Smoother for MinimumDistance<S, F> {
    fn smooth(&self, route: &[Waypoint3]) -> Result<SmoothedRoute, SplineError> {
        validate(route)?;
        if !(self.min_distance.is_finite() && self.min_distance >= 0.0) {
            return Err(SplineError::InvalidConfig {
                field: "min_distance",
                value: self.min_distance,
                reason: "must be a finite length >= 0",
            });
        }
        let short: Vec<bool> = route
            .windows(2)
            .map(|w| w[0].distance(w[1]) < self.min_distance)
            .collect();
        let mut boundaries = vec![0];
        for k in 1..short.len() {
            if short[k] != short[k - 1] {
                boundaries.push(k);
            }
        }
        boundaries.push(route.len() - 1);
        smooth_runs(route, &boundaries, |first_leg| {
            if short[first_leg] {
                &self.fallback as &dyn Smoother
            } else {
                &self.inner as &dyn Smoother
            }
        })
    }
}

/// A wrapper that stops (a sharp corner) at the given corners and smooths the runs between them
/// with `inner`: the corner-by-corner fallback after a collision re-check.
#[derive(Clone, Debug, PartialEq)]
pub struct SharpAt<S> {
    /// Smoother for the runs between the sharp corners.
    pub inner: S,
    /// Waypoint indices that must stay sharp corners.
    pub corners: Vec<usize>,
}

impl<S: Smoother> Smoother for SharpAt<S> {
    fn smooth(&self, route: &[Waypoint3]) -> Result<SmoothedRoute, SplineError> {
        validate(route)?;
        let last = route.len() - 1;
        let mut boundaries: Vec<usize> = std::iter::once(0)
            .chain(self.corners.iter().copied().filter(|&k| k > 0 && k < last))
            .chain(std::iter::once(last))
            .collect();
        boundaries.sort_unstable();
        boundaries.dedup();
        smooth_runs(route, &boundaries, |_| &self.inner as &dyn Smoother)
    }
}

/// Smooths `route[b_j ..= b_{j+1}]` for consecutive `boundaries` with the smoother `pick` chooses
/// (given the run's first leg) and chains the results, stopping at every boundary.
fn smooth_runs<'a>(
    route: &[Waypoint3],
    boundaries: &[usize],
    pick: impl Fn(usize) -> &'a dyn Smoother,
) -> Result<SmoothedRoute, SplineError> {
    let mut result = SmoothedRoute {
        pieces: Vec::new(),
        waypoints: route.to_vec(),
    };
    for pair in boundaries.windows(2) {
        let (from, to) = (pair[0], pair[1]);
        let part = pick(from).smooth(&route[from..=to])?;
        result.append(part, from);
    }
    if let Some(last) = result.pieces.last_mut() {
        last.stop_after = true;
    }
    Ok(result)
}

/// Which strategy [`SmoothingConfig`] builds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum SmoothingStrategy {
    /// [`NaturalSpline`].
    #[default]
    NaturalSpline,
    /// [`SinusEdges`].
    SinusEdges,
    /// [`SharpCorners`].
    SharpCorners,
}

/// Selects and configures a smoother; [`SmoothingConfig::smoother`] builds it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SmoothingConfig {
    /// The main strategy.
    pub strategy: SmoothingStrategy,
    /// Legs shorter than this go to `fallback` (thesis Fig. 2.21); `None` applies no rule.
    pub min_distance: Option<f64>,
    /// SmoothingStrategy for legs shorter than `min_distance`.
    pub fallback: SmoothingStrategy,
    /// [`SinusEdges::move_fraction`] for whichever strategy uses sinus edges.
    pub move_fraction: f64,
}

impl Default for SmoothingConfig {
    fn default() -> Self {
        Self {
            strategy: SmoothingStrategy::NaturalSpline,
            min_distance: None,
            fallback: SmoothingStrategy::SinusEdges,
            move_fraction: 0.5,
        }
    }
}

impl SmoothingConfig {
    /// The configured smoother.
    pub fn smoother(&self) -> Box<dyn Smoother + Send + Sync> {
        let build = |strategy| -> Box<dyn Smoother + Send + Sync> {
            match strategy {
                SmoothingStrategy::NaturalSpline => Box::new(NaturalSpline),
                SmoothingStrategy::SinusEdges => Box::new(SinusEdges {
                    move_fraction: self.move_fraction,
                }),
                SmoothingStrategy::SharpCorners => Box::new(SharpCorners),
            }
        };
        match self.min_distance {
            Some(min_distance) => Box::new(MinimumDistance {
                inner: build(self.strategy),
                fallback: build(self.fallback),
                min_distance,
            }),
            None => build(self.strategy),
        }
    }
}

pub(crate) fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
fn scale(a: [f64; 3], k: f64) -> [f64; 3] {
    [a[0] * k, a[1] * k, a[2] * k]
}
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
pub(crate) fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}
fn unit(a: [f64; 3]) -> [f64; 3] {
    scale(a, 1.0 / norm(a))
}
