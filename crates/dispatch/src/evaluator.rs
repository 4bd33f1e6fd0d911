//! Algorithm 1 of thesis §2.4.7 ("Enables Cubic Spline support for motion controllers"), solved
//! in closed form for the simulated controller.
//!
//! Algorithm 1 steps the parameter by `x_inc`, derives the rate `(pos − oldpos)/x_inc` applied to
//! the axis and "signals an error condition" when it is too high. A simulator can do better than
//! stepping: within one segment speed is a quadratic and acceleration a linear function of the
//! parameter, so the first instant at which either leaves its limit (or the position leaves the
//! axis range) is a root of a polynomial of degree ≤ 3. Those roots are found exactly (closed form
//! for the turning points, bisection on the monotone pieces between them), so a simulated fault
//! happens at the instant a stepping controller with an infinitely fine step would report it.
//!
//! This is private to dispatch on purpose: it is the controller's side of the segment contract
//! (`gantry_spline::controller`), not a planning tool.

use gantry_units::poly::derivative_roots;

use crate::controller::{ControllerAxis, FaultKind};
use gantry_spline::controller::InterpolationSegment;

/// Relative slack on `v_max`/`a_max` and the range, so that a profile planned exactly at a limit
/// (a trapezoid cruising at `v_max`) does not fault on rounding.
const LIMIT_SLACK: f64 = 1e-9;

/// `p[0] + p[1]·x + p[2]·x² + p[3]·x³`.
fn eval(p: &[f64; 4], x: f64) -> f64 {
    ((p[3] * x + p[2]) * x + p[1]) * x + p[0]
}

/// Real roots of the cubic `p` in `[lo, hi]`, ascending. The turning points come in closed form;
/// between them `p` is monotone, so a sign change brackets exactly one root, found by bisection
/// down to adjacent floating-point numbers.
fn roots_in(p: &[f64; 4], lo: f64, hi: f64) -> Vec<f64> {
    let mut cuts: Vec<f64> = derivative_roots(p)
        .into_iter()
        .flatten()
        .filter(|&x| x > lo && x < hi)
        .collect();
    cuts.push(lo);
    cuts.push(hi);
    cuts.sort_by(f64::total_cmp);
    let mut roots = Vec::new();
    for w in cuts.windows(2) {
        let (mut u, mut v) = (w[0], w[1]);
        let (fu, fv) = (eval(p, u), eval(p, v));
        if fu == 0.0 {
            roots.push(u);
            continue;
        }
        if fv == 0.0 {
            roots.push(v);
            continue;
        }
        if fu.signum() == fv.signum() {
            continue;
        }
        let rising = fv > fu;
        for _ in 0..200 {
            let m = 0.5 * (u + v);
            if m <= u || m >= v {
                break;
            }
            if (eval(p, m) > 0.0) == rising {
                v = m;
            } else {
                u = m;
            }
        }
        roots.push(u);
    }
    roots.sort_by(f64::total_cmp);
    roots.dedup();
    roots
}

/// The smallest `x ∈ [0, end]` after which `p` leaves `[lo, hi]`, if it does.
fn first_exit(p: &[f64; 4], lo: f64, hi: f64, end: f64) -> Option<f64> {
    let outside = |x: f64| {
        let y = eval(p, x);
        y < lo || y > hi
    };
    if outside(0.0) {
        return Some(0.0);
    }
    let mut points = vec![0.0, end];
    for bound in [lo, hi] {
        let shifted = [p[0] - bound, p[1], p[2], p[3]];
        points.extend(roots_in(&shifted, 0.0, end));
    }
    points.sort_by(f64::total_cmp);
    points.dedup();
    for w in points.windows(2) {
        if w[1] > w[0] && outside(0.5 * (w[0] + w[1])) {
            return Some(w[0]);
        }
    }
    outside(end).then_some(end)
}

/// Largest `|p|` over `[0, end]` for a polynomial of degree ≤ 2 (endpoints and vertex).
fn peak_abs(p: &[f64; 4], end: f64) -> f64 {
    let mut xs = vec![0.0, end];
    if p[2] != 0.0 {
        let vertex = -p[1] / (2.0 * p[2]);
        if vertex > 0.0 && vertex < end {
            xs.push(vertex);
        }
    }
    xs.into_iter().map(|x| eval(p, x).abs()).fold(0.0, f64::max)
}

/// Closed-form kinematics of one segment executed from `start_position`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct SegmentMotion {
    pub(crate) segment: InterpolationSegment,
    pub(crate) start_position: f64,
}

impl SegmentMotion {
    /// Position `dt` seconds after the segment began (held at the end value afterwards).
    pub(crate) fn position_after(&self, dt: f64) -> f64 {
        let s = self.segment;
        let x = (dt * s.step_width).clamp(0.0, s.domain_end);
        self.start_position + s.offset_at(x)
    }

    /// Velocity `dt` seconds after the segment began (`S_w · dp/dx`; the end value afterwards).
    pub(crate) fn velocity_after(&self, dt: f64) -> f64 {
        let s = self.segment;
        let x = (dt * s.step_width).clamp(0.0, s.domain_end);
        s.step_width * ((3.0 * s.d * x + 2.0 * s.c) * x + s.b)
    }

    /// Position at the end of the segment.
    pub(crate) fn end_position(&self) -> f64 {
        self.start_position + self.segment.offset_at(self.segment.domain_end)
    }

    /// The first limit the segment breaks on `axis`: seconds after its start, and what.
    ///
    /// A segment that starts outside the range (where a braking after a fault at the range edge
    /// left the axis) may move back in, but not further out: the range is widened to its start.
    pub(crate) fn first_violation(&self, axis: &ControllerAxis) -> Option<(f64, FaultKind)> {
        let s = self.segment;
        let end = s.domain_end;
        let w = s.step_width;
        let [lo, hi] = axis.range;
        let (lo, hi) = (lo.min(self.start_position), hi.max(self.start_position));
        let slack = LIMIT_SLACK * (1.0 + lo.abs().max(hi.abs()));
        let position = [self.start_position, s.b, s.c, s.d];
        // d/dt = S_w · d/dx.
        let velocity = [w * s.b, w * 2.0 * s.c, w * 3.0 * s.d, 0.0];
        let acceleration = [w * w * 2.0 * s.c, w * w * 6.0 * s.d, 0.0, 0.0];

        let mut found: Option<(f64, FaultKind)> = None;
        let mut consider = |x: Option<f64>, kind: &dyn Fn() -> FaultKind| {
            if let Some(x) = x {
                if found.as_ref().is_none_or(|(fx, _)| x < *fx) {
                    found = Some((x, kind()));
                }
            }
        };
        consider(first_exit(&position, lo - slack, hi + slack, end), &|| {
            let mut xs: Vec<f64> = derivative_roots(&[0.0, s.b, s.c, s.d])
                .into_iter()
                .flatten()
                .filter(|&x| x > 0.0 && x < end)
                .collect();
            xs.extend([0.0, end]);
            let extreme = xs
                .into_iter()
                .map(|x| eval(&position, x))
                .max_by(|a, b| {
                    let out = |p: f64| (lo - p).max(p - hi);
                    out(*a).total_cmp(&out(*b))
                })
                .unwrap_or(self.start_position);
            FaultKind::OutOfRange {
                position: extreme,
                range: axis.range,
            }
        });
        if end > 0.0 {
            let v_lim = axis.limits.v_max * (1.0 + LIMIT_SLACK);
            consider(first_exit(&velocity, -v_lim, v_lim, end), &|| {
                FaultKind::VelocityLimit {
                    peak: peak_abs(&velocity, end),
                    limit: axis.limits.v_max,
                }
            });
            let a_lim = axis.limits.a_max * (1.0 + LIMIT_SLACK);
            consider(first_exit(&acceleration, -a_lim, a_lim, end), &|| {
                FaultKind::AccelerationLimit {
                    peak: peak_abs(&acceleration, end),
                    limit: axis.limits.a_max,
                }
            });
        }
        found.map(|(x, kind)| (x / w, kind))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn axis() -> ControllerAxis {
        ControllerAxis::new("x", [0.0, 100.0], 10.0, 5.0)
    }

    #[test]
    fn cubic_roots_match_factored_form() {
        // (x − 1)(x − 2)(x − 4) = x³ − 7x² + 14x − 8
        let r = roots_in(&[-8.0, 14.0, -7.0, 1.0], 0.0, 5.0);
        assert_eq!(r.len(), 3);
        for (got, want) in r.iter().zip([1.0, 2.0, 4.0]) {
            assert!((got - want).abs() < 1e-12, "{got} vs {want}");
        }
    }

    #[test]
    fn acceleration_limit_found_where_linear_acceleration_crosses() {
        // a(t) = 2c + 6d·t with c = 1, d = 0.5 (S_w = 1): a = 2 + 3t reaches 5 at t = 1.
        let m = SegmentMotion {
            segment: InterpolationSegment {
                b: 0.0,
                c: 1.0,
                d: 0.5,
                domain_end: 2.0,
                step_width: 1.0,
            },
            start_position: 10.0,
        };
        let (t, kind) = m.first_violation(&axis()).expect("violates a_max");
        assert!((t - 1.0).abs() < 1e-8, "{t}");
        assert!(
            matches!(kind, FaultKind::AccelerationLimit { peak, .. } if (peak - 8.0).abs() < 1e-12)
        );
    }

    #[test]
    fn segment_at_the_limits_does_not_fault() {
        // Cruise at exactly v_max.
        let m = SegmentMotion {
            segment: InterpolationSegment {
                b: 10.0,
                c: 0.0,
                d: 0.0,
                domain_end: 1.0,
                step_width: 1.0,
            },
            start_position: 0.0,
        };
        assert!(m.first_violation(&axis()).is_none());
    }

    #[test]
    fn a_segment_starting_outside_the_range_may_only_move_back() {
        // Where a braking after a range fault left the axis: 103 on a [0, 100] axis.
        let from = |b: f64| SegmentMotion {
            segment: InterpolationSegment {
                b,
                c: 0.0,
                d: 0.0,
                domain_end: 1.0,
                step_width: 1.0,
            },
            start_position: 103.0,
        };
        assert!(from(-5.0).first_violation(&axis()).is_none());
        assert!(from(0.0).first_violation(&axis()).is_none());
        let (t, kind) = from(1.0).first_violation(&axis()).expect("further out");
        assert!(t < 1e-6, "{t}");
        assert!(matches!(kind, FaultKind::OutOfRange { position, .. } if position == 104.0));
    }

    #[test]
    fn leaving_the_range_found_at_the_crossing() {
        // p(t) = 95 + 2t leaves [0, 100] at t = 2.5.
        let m = SegmentMotion {
            segment: InterpolationSegment {
                b: 2.0,
                c: 0.0,
                d: 0.0,
                domain_end: 4.0,
                step_width: 1.0,
            },
            start_position: 95.0,
        };
        let (t, kind) = m.first_violation(&axis()).expect("leaves range");
        assert!((t - 2.5).abs() < 1e-6, "{t}");
        assert!(matches!(kind, FaultKind::OutOfRange { position, .. } if position == 103.0));
    }
}
