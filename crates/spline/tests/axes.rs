//! "Apply curve to axes": limits checked by dense sampling (independent of the closed-form peaks the
//! code uses), continuity, synchronisation, and durations against closed-form bounds.

use crate::route::{route, sample_routes};
use gantry_spline::axes::{duration_lower_bound, stop_and_go_time, trapezoid_time};
use gantry_spline::{
    apply_to_axes, CubicSpline, Kinematics, NaturalSpline, SinusEdges, Smoother, SplineError,
    SplineMotion, TimeScalingConfig, Waypoint3,
};
use proptest::prelude::*;

pub fn gantry_axes() -> [Kinematics; 3] {
    [
        Kinematics {
            v_max: 500.0,
            a_max: 2000.0,
        },
        Kinematics {
            v_max: 400.0,
            a_max: 1500.0,
        },
        Kinematics {
            v_max: 200.0,
            a_max: 1000.0,
        },
    ]
}

/// Samples every segment densely and checks |v| ≤ v_max and |a| ≤ a_max per axis.
fn assert_limits_by_sampling(motion: &SplineMotion, axes: &[Kinematics; 3]) {
    for segment in &motion.segments {
        for a in 0..3 {
            let p = segment.axis(a);
            for j in 0..=200 {
                let t = segment.t0 + (segment.t1 - segment.t0) * j as f64 / 200.0;
                assert!(
                    p.velocity(t).abs() <= axes[a].v_max * (1.0 + 1e-9),
                    "axis {a} too fast at t = {t}"
                );
                assert!(
                    p.acceleration(t).abs() <= axes[a].a_max * (1.0 + 1e-9),
                    "axis {a} accelerates too hard at t = {t}"
                );
            }
        }
    }
}

fn assert_continuous_through_knots(motion: &SplineMotion) {
    let segments = &motion.segments;
    assert_eq!(segments[0].t0, 0.0);
    for (i, s) in segments.iter().enumerate() {
        let (from, to) = (motion.knots[i].position, motion.knots[i + 1].position);
        for a in 0..3 {
            let p = s.axis(a);
            let scale = 1.0 + from[a].abs() + to[a].abs();
            assert!((p.position(s.t0) - from[a]).abs() < 1e-9 * scale);
            assert!((p.position(s.t1) - to[a]).abs() < 1e-9 * scale);
            if motion.knots[i].stop {
                assert!(
                    p.velocity(s.t0).abs() < 1e-9,
                    "axis {a} must start segment {i} at rest"
                );
            }
            if motion.knots[i + 1].stop {
                assert!(
                    p.velocity(s.t1).abs() < 1e-9,
                    "axis {a} must end segment {i} at rest"
                );
            }
        }
    }
    for (i, pair) in segments.windows(2).enumerate() {
        assert_eq!(pair[0].t1, pair[1].t0);
        for a in 0..3 {
            let (p, q) = (pair[0].axis(a), pair[1].axis(a));
            let t = pair[0].t1;
            let v_scale = 1.0 + p.velocity(t).abs();
            assert!(
                (p.velocity(t) - q.velocity(t)).abs() < 1e-6 * v_scale,
                "velocity jumps at knot {}",
                i + 1
            );
            if !motion.knots[i + 1].stop {
                let a_scale = 1.0 + p.acceleration(t).abs();
                assert!(
                    (p.acceleration(t) - q.acceleration(t)).abs() < 1e-6 * a_scale,
                    "acceleration jumps at knot {}",
                    i + 1
                );
            }
        }
    }
}

#[test]
fn motion_obeys_every_axis_limit_and_passes_every_knot() {
    let axes = gantry_axes();
    let config = TimeScalingConfig::new(axes);
    for waypoints in sample_routes() {
        for smoother in [&NaturalSpline as &dyn Smoother, &SinusEdges::default()] {
            let motion = apply_to_axes(&smoother.smooth(&waypoints).unwrap(), &config).unwrap();
            assert!(motion.limit_ratio(&axes) <= 1.0);
            assert_limits_by_sampling(&motion, &axes);
            assert_continuous_through_knots(&motion);
            // No motion through the same knots can beat the bound; ours must not either.
            let bound = duration_lower_bound(&motion.knots, &axes);
            assert!(
                motion.duration() >= bound * (1.0 - 1e-12),
                "{} < bound {bound}",
                motion.duration()
            );
            // Ends where the route ends.
            let end = motion.position(motion.duration());
            let goal = waypoints.last().unwrap().to_array();
            assert!((0..3).all(|a| (end[a] - goal[a]).abs() < 1e-9));
        }
    }
}

/// The fix-up's guarantee rests on this: splining the same values at knot times scaled by λ gives
/// exactly x(t/λ) for a spline clamped at rest.
#[test]
fn stretching_time_scales_velocity_and_acceleration_exactly() {
    let points = [(0.0, 0.0), (0.4, 3.0), (1.1, -2.0), (1.5, 4.0), (2.0, 1.0)];
    let lambda = 2.5;
    let stretched: Vec<(f64, f64)> = points.iter().map(|&(t, x)| (t * lambda, x)).collect();
    let (base, slow) = (
        CubicSpline::clamped(&points, 0.0, 0.0).unwrap(),
        CubicSpline::clamped(&stretched, 0.0, 0.0).unwrap(),
    );
    for j in 0..=100 {
        let t = 2.0 * j as f64 / 100.0;
        let (v, v_slow) = (
            base.first_derivative(t).unwrap(),
            slow.first_derivative(t * lambda).unwrap(),
        );
        let (a, a_slow) = (
            base.second_derivative(t).unwrap(),
            slow.second_derivative(t * lambda).unwrap(),
        );
        assert!((v / lambda - v_slow).abs() < 1e-12 * (1.0 + v.abs()));
        assert!((a / (lambda * lambda) - a_slow).abs() < 1e-12 * (1.0 + a.abs()));
    }
}

/// Synchronised: when one axis is slow, the whole move waits for it (thesis Fig. 2.22).
#[test]
fn slow_axis_slows_the_others() {
    let waypoints = route(&[[0., 0., 0.], [300., 0., 0.], [300., 300., 300.]]);
    let smoothed = NaturalSpline.smooth(&waypoints).unwrap();
    let mut axes = gantry_axes();
    let fast = apply_to_axes(&smoothed, &TimeScalingConfig::new(axes)).unwrap();
    axes[2].v_max = 20.0;
    let slow = apply_to_axes(&smoothed, &TimeScalingConfig::new(axes)).unwrap();
    assert!(slow.duration() > fast.duration());
    // z needs at least 300 / 20 = 15 s to travel, whatever the others do.
    assert!(slow.duration() >= 15.0);
    assert_limits_by_sampling(&slow, &axes);
}

#[test]
fn trapezoid_closed_form() {
    // Cruise reached: 100 / 50 + 50 / 100.
    assert!((trapezoid_time(100.0, 50.0, 100.0) - 2.5).abs() < 1e-12);
    // Triangle: 2·sqrt(10 / 100).
    assert!((trapezoid_time(10.0, 50.0, 100.0) - 2.0 * 0.1f64.sqrt()).abs() < 1e-12);
    // Stop-and-go along x only: one leg per axis direction.
    let axes = gantry_axes();
    let t = stop_and_go_time(&[[0., 0., 0.], [1000., 0., 0.], [1000., 0., 200.]], &axes);
    let expected = (1000.0 / 500.0 + 500.0 / 2000.0) + (200.0 / 200.0 + 200.0 / 1000.0);
    assert!((t - expected).abs() < 1e-12);
}

#[test]
fn smoothing_saves_time_around_an_obstacle() {
    let axes = gantry_axes();
    let waypoints = sample_routes().remove(0);
    let motion = apply_to_axes(
        &NaturalSpline.smooth(&waypoints).unwrap(),
        &TimeScalingConfig::new(axes),
    )
    .unwrap();
    let corners: Vec<[f64; 3]> = waypoints.iter().map(|w| w.to_array()).collect();
    assert!(motion.duration() < stop_and_go_time(&corners, &axes));
}

#[test]
fn invalid_limits_are_rejected() {
    let smoothed = NaturalSpline.smooth(&sample_routes()[0]).unwrap();
    let mut axes = gantry_axes();
    axes[1].a_max = 0.0;
    let err = apply_to_axes(&smoothed, &TimeScalingConfig::new(axes)).unwrap_err();
    assert!(
        matches!(err, SplineError::InvalidKinematics { axis: 1, .. }),
        "{err:?}"
    );
}

fn random_route() -> impl Strategy<Value = Vec<Waypoint3>> {
    prop::collection::vec((-500.0f64..500.0, -500.0f64..500.0, 0.0f64..200.0), 2..7)
        .prop_filter("consecutive waypoints must differ", |p| {
            p.windows(2).all(|w| w[0] != w[1])
        })
        .prop_map(|p| {
            p.into_iter()
                .map(|(x, y, z)| Waypoint3::new(x, y, z))
                .collect()
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn random_routes_obey_the_limits(waypoints in random_route(), sinus in any::<bool>()) {
        let axes = gantry_axes();
        let smoothed = if sinus { SinusEdges::default().smooth(&waypoints) } else { NaturalSpline.smooth(&waypoints) }.unwrap();
        let motion = apply_to_axes(&smoothed, &TimeScalingConfig::new(axes)).unwrap();
        assert_limits_by_sampling(&motion, &axes);
        assert_continuous_through_knots(&motion);
    }
}

/// Degenerate input ends in an error, never in a hang or a panic.
#[test]
fn extreme_input_is_an_error() {
    let huge = route(&[[0., 0., 0.], [1e308, 1e308, 0.], [0., 1e308, 0.]]);
    assert!(NaturalSpline.smooth(&huge).is_err());
    let mut smoothed = NaturalSpline.smooth(&sample_routes()[0]).unwrap();
    if let gantry_spline::PieceShape::Cubic { coefficients } = &mut smoothed.pieces[1].shape {
        coefficients[0][3] = f64::NAN;
    }
    assert!(apply_to_axes(&smoothed, &TimeScalingConfig::new(gantry_axes())).is_err());
}

/// The driven motion follows the smoothed route: every densely sampled motion position is close
/// to the route (measured against a dense sampling of the route).
#[test]
fn motion_follows_the_smoothed_route() {
    let config = TimeScalingConfig::new(gantry_axes());
    for waypoints in sample_routes() {
        for smoother in [&NaturalSpline as &dyn Smoother, &SinusEdges::default()] {
            let smoothed = smoother.smooth(&waypoints).unwrap();
            let motion = apply_to_axes(&smoothed, &config).unwrap();
            let route_samples: Vec<[f64; 3]> = (0..=5_000)
                .map(|j| smoothed.position(smoothed.length() * j as f64 / 5_000.0))
                .collect();
            let shortest_leg = waypoints
                .windows(2)
                .map(|w| w[0].distance(w[1]))
                .fold(f64::INFINITY, f64::min);
            let mut worst: f64 = 0.0;
            for j in 0..=500 {
                let p = motion.position(motion.duration() * j as f64 / 500.0);
                let nearest = route_samples
                    .iter()
                    .map(|q| {
                        ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2))
                            .sqrt()
                    })
                    .fold(f64::INFINITY, f64::min);
                worst = worst.max(nearest);
            }
            assert!(
                worst < 0.01 * shortest_leg,
                "motion strays {worst} from the route"
            );
        }
    }
}
