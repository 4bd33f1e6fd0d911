//! One-dimensional cubic splines (thesis §2.4.7 "Cubic Spline Interpolation", §3.1.15).
//!
//! The spline is found by one O(n) tridiagonal (Thomas) solve for the quadratic coefficients
//! `c_i = S''(x_i) / 2`; `b` and `d` follow in closed form. The natural boundary (`S'' = 0` at both
//! ends) is what the thesis and its test plan (§9.1.3) use; the clamped boundary (given end slopes)
//! exists because a time-parametrised axis must start and stop at rest (see [`crate::axes`]).
//!
//! Input that is not sorted by x is sorted first (CSI-T07); the fast path for sorted input does not
//! allocate anything but the output, whose segments double as the solver's scratch space.

use serde::{Deserialize, Serialize};

use crate::{PointProblem, SplineError};

/// One polynomial piece `S_i(x) = a + b(x − x0) + c(x − x0)² + d(x − x0)³` for `x ∈ [x0; x1]`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CubicSegment {
    /// Left end of the domain (the knot `x_i`).
    pub x0: f64,
    /// Right end of the domain (the knot `x_{i+1}`).
    pub x1: f64,
    /// Constant coefficient (equals `y_i`).
    pub a: f64,
    /// Linear coefficient (the slope at `x0`).
    pub b: f64,
    /// Quadratic coefficient (half the second derivative at `x0`).
    pub c: f64,
    /// Cubic coefficient.
    pub d: f64,
}

impl CubicSegment {
    /// Value at `x` (the polynomial is evaluated outside its domain too, which continuity checks use).
    pub fn value(&self, x: f64) -> f64 {
        let u = x - self.x0;
        ((self.d * u + self.c) * u + self.b) * u + self.a
    }

    /// First derivative at `x`.
    pub fn first_derivative(&self, x: f64) -> f64 {
        let u = x - self.x0;
        (3.0 * self.d * u + 2.0 * self.c) * u + self.b
    }

    /// Second derivative at `x`.
    pub fn second_derivative(&self, x: f64) -> f64 {
        6.0 * self.d * (x - self.x0) + 2.0 * self.c
    }

    /// Width of the domain, `x1 − x0`.
    pub fn width(&self) -> f64 {
        self.x1 - self.x0
    }

    /// The piece as a controller record (thesis "Interpolation Formula"): the same `b`, `c`, `d`,
    /// the offset `a` dropped (segments are relative), `D_e = x1 − x0`, and `step_width` units of
    /// x per second.
    pub fn to_interpolation_segment(&self, step_width: f64) -> crate::InterpolationSegment {
        crate::InterpolationSegment {
            b: self.b,
            c: self.c,
            d: self.d,
            domain_end: self.width(),
            step_width,
        }
    }
}

/// End conditions of a cubic spline.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum Boundary {
    /// `S'' = 0` at both ends: the thesis' natural cubic spline.
    Natural,
    /// Given slopes `S'` at the first and last knot (an axis at rest has slope 0).
    Clamped {
        /// `S'(x_0)`.
        start_slope: f64,
        /// `S'(x_n)`.
        end_slope: f64,
    },
}

/// A cubic spline through points sorted by x: one [`CubicSegment`] per pair of neighbouring points.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CubicSpline {
    segments: Vec<CubicSegment>,
}

impl CubicSpline {
    /// Natural cubic spline through `points` (x, y), in any order.
    ///
    /// # Errors
    /// [`SplineError::TooFewPoints`] for fewer than two points, [`SplineError::NonFinitePoint`] for NaN
    /// or infinite coordinates and [`SplineError::DuplicateX`] (naming both points) when two points
    /// share an x value.
    pub fn natural(points: &[(f64, f64)]) -> Result<Self, SplineError> {
        Self::with_boundary(points, Boundary::Natural)
    }

    /// Cubic spline through `points` with the given end slopes.
    ///
    /// # Errors
    /// As [`CubicSpline::natural`], plus [`SplineError::NonFiniteSlope`].
    pub fn clamped(
        points: &[(f64, f64)],
        start_slope: f64,
        end_slope: f64,
    ) -> Result<Self, SplineError> {
        Self::with_boundary(
            points,
            Boundary::Clamped {
                start_slope,
                end_slope,
            },
        )
    }

    /// Cubic spline through `points` with the given end conditions.
    ///
    /// # Errors
    /// See [`CubicSpline::natural`] and [`CubicSpline::clamped`].
    pub fn with_boundary(points: &[(f64, f64)], boundary: Boundary) -> Result<Self, SplineError> {
        if points.len() < 2 {
            return Err(SplineError::TooFewPoints {
                given: points.len(),
            });
        }
        if let Boundary::Clamped {
            start_slope,
            end_slope,
        } = boundary
        {
            if !start_slope.is_finite() || !end_slope.is_finite() {
                return Err(SplineError::NonFiniteSlope {
                    start: start_slope,
                    end: end_slope,
                });
            }
        }
        let mut sorted = true;
        for (index, &(x, y)) in points.iter().enumerate() {
            if !x.is_finite() || !y.is_finite() {
                return Err(SplineError::NonFinitePoint { index, x, y });
            }
            if index > 0 && x <= points[index - 1].0 {
                sorted = false;
            }
        }
        if sorted {
            return Ok(Self {
                segments: solve(points, boundary),
            });
        }
        let mut order: Vec<usize> = (0..points.len()).collect();
        order.sort_by(|&i, &j| points[i].0.total_cmp(&points[j].0));
        for pair in order.windows(2) {
            let (first, second) = (pair[0].min(pair[1]), pair[0].max(pair[1]));
            if points[first].0 == points[second].0 {
                return Err(SplineError::DuplicateX {
                    first,
                    second,
                    x: points[first].0,
                    y_first: points[first].1,
                    y_second: points[second].1,
                });
            }
        }
        let ordered: Vec<(f64, f64)> = order.iter().map(|&i| points[i]).collect();
        Ok(Self {
            segments: solve(&ordered, boundary),
        })
    }

    /// The polynomial pieces, ordered by x.
    pub fn segments(&self) -> &[CubicSegment] {
        &self.segments
    }

    /// Consumes the spline and returns its pieces.
    pub fn into_segments(self) -> Vec<CubicSegment> {
        self.segments
    }

    /// First and last knot.
    pub fn domain(&self) -> (f64, f64) {
        // `segments` is never empty: construction requires two points.
        let first = self.segments.first().map_or(f64::NAN, |s| s.x0);
        let last = self.segments.last().map_or(f64::NAN, |s| s.x1);
        (first, last)
    }

    /// The piece whose domain contains `x` (the left piece at an inner knot).
    ///
    /// # Errors
    /// [`SplineError::OutsideDomain`] when `x` is not inside the knot range (or is NaN).
    pub fn segment_at(&self, x: f64) -> Result<&CubicSegment, SplineError> {
        let (start, end) = self.domain();
        if !(x >= start && x <= end) {
            return Err(SplineError::OutsideDomain { x, start, end });
        }
        let index = self.segments.partition_point(|s| s.x1 < x);
        self.segments
            .get(index.min(self.segments.len() - 1))
            .ok_or(SplineError::OutsideDomain { x, start, end })
    }

    /// `S(x)`.
    ///
    /// # Errors
    /// [`SplineError::OutsideDomain`] outside the knot range.
    pub fn value(&self, x: f64) -> Result<f64, SplineError> {
        self.segment_at(x).map(|s| s.value(x))
    }

    /// `S'(x)`.
    ///
    /// # Errors
    /// [`SplineError::OutsideDomain`] outside the knot range.
    pub fn first_derivative(&self, x: f64) -> Result<f64, SplineError> {
        self.segment_at(x).map(|s| s.first_derivative(x))
    }

    /// `S''(x)`.
    ///
    /// # Errors
    /// [`SplineError::OutsideDomain`] outside the knot range.
    pub fn second_derivative(&self, x: f64) -> Result<f64, SplineError> {
        self.segment_at(x).map(|s| s.second_derivative(x))
    }
}

/// Solves the tridiagonal system for sorted, distinct, finite points (`len >= 2`).
///
/// Rows, for unknowns `c_0 … c_{n−1}` with `h_i = x_{i+1} − x_i` and `δ_i = (y_{i+1} − y_i)/h_i`:
/// inner rows `h_{i−1} c_{i−1} + 2(h_{i−1} + h_i) c_i + h_i c_{i+1} = 3(δ_i − δ_{i−1})`; natural ends
/// `c_0 = 0`, `c_{n−1} = 0`; clamped ends `2h_0 c_0 + h_0 c_1 = 3(δ_0 − s_0)` and
/// `h_{n−2} c_{n−2} + 2h_{n−2} c_{n−1} = 3(s_n − δ_{n−2})`. Every row is diagonally dominant, so
/// elimination without pivoting is stable.
///
/// Thomas' algorithm is a chain of dependent divisions, so its speed is the division latency. This
/// is the *twisted* variant: one elimination runs down from the first row and one up from the last,
/// interleaved in the same loop so the processor overlaps the two chains; they meet at a middle row,
/// which is solved directly, and back substitution runs outwards from there, again two chains at
/// once. Same arithmetic per row, half the chain length.
///
/// Scratch lives in the output: first `b = δ_i`, `d = 1/h_i`; the eliminations then keep their
/// multiplier in `b` and their modified right-hand side in `c`; back substitution writes the
/// coefficients. Two divisions per point, no other memory.
fn solve(points: &[(f64, f64)], boundary: Boundary) -> Vec<CubicSegment> {
    let last = points.len() - 1;
    let mut seg: Vec<CubicSegment> = points
        .windows(2)
        .map(|w| {
            let ((x0, y0), (x1, y1)) = (w[0], w[1]);
            let inv_h = 1.0 / (x1 - x0);
            CubicSegment {
                x0,
                x1,
                a: y0,
                b: (y1 - y0) * inv_h,
                c: 0.0,
                d: inv_h,
            }
        })
        .collect();
    let h = |s: &CubicSegment| s.x1 - s.x0;
    // First row as `c_0 = z − μ c_1`, last row as `c_n = w − ν c_{n−1}`.
    let ((mut mu, mut z), (nu_end, w_end)) = match boundary {
        Boundary::Clamped {
            start_slope,
            end_slope,
        } => (
            (0.5, 1.5 * (seg[0].b - start_slope) * seg[0].d),
            (0.5, 1.5 * (end_slope - seg[last - 1].b) * seg[last - 1].d),
        ),
        Boundary::Natural => ((0.0, 0.0), (0.0, 0.0)),
    };
    if last == 1 {
        // Two rows: c_0 = z − μ c_1 and c_1 = w − ν c_0.
        let c1 = (w_end - nu_end * z) / (1.0 - nu_end * mu);
        let c0 = z - mu * c1;
        finish(&mut seg[0], c0, c1, points[1].1);
        return seg;
    }
    let middle = last / 2;
    // Downward elimination over rows 1 … middle−1 (c_i = z_i − μ_i c_{i+1}) and upward elimination
    // over rows last−1 … middle+1 (c_j = w_j − ν_j c_{j−1}), interleaved. `delta_down` is δ_{i−1}
    // and `delta_up` is δ_j for the next row of each.
    let mut delta_down = seg[0].b;
    seg[0].b = mu;
    seg[0].c = z;
    let (mut nu, mut w) = (nu_end, w_end);
    let mut delta_up = seg[last - 1].b;
    let (mut i, mut j) = (1, last - 1);
    while i < middle || j > middle {
        if i < middle {
            let (hp, hi) = (h(&seg[i - 1]), h(&seg[i]));
            let delta = seg[i].b;
            let inv_pivot = 1.0 / (2.0 * (hp + hi) - hp * mu);
            mu = hi * inv_pivot;
            z = (3.0 * (delta - delta_down) - hp * z) * inv_pivot;
            seg[i].b = mu;
            seg[i].c = z;
            delta_down = delta;
            i += 1;
        }
        if j > middle {
            let (hp, hi) = (h(&seg[j - 1]), h(&seg[j]));
            let delta_prev = seg[j - 1].b;
            let inv_pivot = 1.0 / (2.0 * (hp + hi) - hi * nu);
            nu = hp * inv_pivot;
            w = (3.0 * (delta_up - delta_prev) - hi * w) * inv_pivot;
            seg[j].b = nu;
            seg[j].c = w;
            delta_up = delta_prev;
            j -= 1;
        }
    }
    // The middle row with both neighbours substituted.
    let (hp, hm) = (h(&seg[middle - 1]), h(&seg[middle]));
    let c_middle =
        (3.0 * (delta_up - delta_down) - hp * z - hm * w) / (2.0 * (hp + hm) - hp * mu - hm * nu);
    // Back substitution outwards, two chains at once; each finishes the segment it passes.
    let (mut c_up, mut c_down) = (c_middle, c_middle);
    let (mut i, mut j) = (middle, middle + 1);
    while i > 0 || j <= last {
        if i > 0 {
            let c = seg[i - 1].c - seg[i - 1].b * c_up;
            let a_next = seg[i].a;
            finish(&mut seg[i - 1], c, c_up, a_next);
            c_up = c;
            i -= 1;
        }
        if j <= last {
            let (c, a_next) = if j == last {
                (w_end - nu_end * c_down, points[last].1)
            } else {
                (seg[j].c - seg[j].b * c_down, seg[j].a)
            };
            finish(&mut seg[j - 1], c_down, c, a_next);
            c_down = c;
            j += 1;
        }
    }
    seg
}

/// Writes the final `b`, `c`, `d` of a segment from the second-derivative halves at its ends
/// (`d` still holds `1/h`).
#[inline]
fn finish(segment: &mut CubicSegment, c: f64, c_next: f64, a_next: f64) {
    const THIRD: f64 = 1.0 / 3.0;
    let inv_h = segment.d;
    let h = segment.x1 - segment.x0;
    segment.b = (a_next - segment.a) * inv_h - h * (2.0 * c + c_next) * THIRD;
    segment.c = c;
    segment.d = (c_next - c) * inv_h * THIRD;
}

/// Reads points written as `x,y` pairs separated by whitespace, e.g. `"1,5 2,3 3,3"`.
///
/// # Errors
/// [`SplineError::InvalidPoint`] naming the first pair that is not two comma-separated numbers.
pub fn parse_points(text: &str) -> Result<Vec<(f64, f64)>, SplineError> {
    text.split_whitespace()
        .enumerate()
        .map(|(index, pair)| {
            let invalid = |reason: PointProblem| SplineError::InvalidPoint {
                index,
                text: pair.to_owned(),
                reason,
            };
            let (x, y) = pair
                .split_once(',')
                .ok_or_else(|| invalid(PointProblem::NoComma))?;
            let x: f64 = x.trim().parse().map_err(|_| invalid(PointProblem::X))?;
            let y: f64 = y.trim().parse().map_err(|_| invalid(PointProblem::Y))?;
            Ok((x, y))
        })
        .collect()
}

impl std::fmt::Display for CubicSpline {
    /// The thesis' notation (§9.1.3): one line per piece, highest power first, coefficients rounded
    /// to 3 decimals and terms that round to zero left out, e.g.
    /// `S_0(x) = 0.349(x - 1)^3 - 2.349(x - 1) + 5  for x in [1; 2]`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (i, s) in self.segments.iter().enumerate() {
            let shift = if s.x0 == 0.0 {
                "x".to_owned()
            } else if s.x0 < 0.0 {
                format!("(x + {})", -s.x0)
            } else {
                format!("(x - {})", s.x0)
            };
            let mut text = String::new();
            for (coefficient, power) in [(s.d, "^3"), (s.c, "^2"), (s.b, ""), (s.a, "const")] {
                let rounded = round3(coefficient);
                if rounded == 0.0 {
                    continue;
                }
                let magnitude = rounded.abs();
                let sign = match (text.is_empty(), rounded < 0.0) {
                    (true, true) => "-",
                    (true, false) => "",
                    (false, true) => " - ",
                    (false, false) => " + ",
                };
                text.push_str(sign);
                if power == "const" {
                    text.push_str(&format!("{magnitude}"));
                } else {
                    if magnitude != 1.0 {
                        text.push_str(&format!("{magnitude}"));
                    }
                    text.push_str(&format!("{shift}{power}"));
                }
            }
            if text.is_empty() {
                text.push('0');
            }
            writeln!(f, "S_{i}(x) = {text}  for x in [{}; {}]", s.x0, s.x1)?;
        }
        Ok(())
    }
}

/// Rounds to 3 decimals, mapping `-0` to `0`.
fn round3(value: f64) -> f64 {
    let rounded = (value * 1000.0).round() / 1000.0;
    if rounded == 0.0 {
        0.0
    } else {
        rounded
    }
}
