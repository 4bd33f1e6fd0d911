//! Controller formats: interpolation formula, compressed acceleration table, Algorithm 1.

use crate::axes::gantry_axes;
use crate::route::sample_routes;
use gantry_spline::{
    apply_to_axes, run_algorithm1, AccelerationTable, InterpolationSegment, NaturalSpline,
    Smoother, SplineError, TimeScalingConfig,
};

fn motion() -> gantry_spline::SplineMotion {
    let smoothed = NaturalSpline.smooth(&sample_routes()[0]).unwrap();
    apply_to_axes(&smoothed, &TimeScalingConfig::new(gantry_axes())).unwrap()
}

#[test]
fn interpolation_segments_reproduce_the_time_polynomials() {
    let motion = motion();
    for step_width in [1.0, 1000.0] {
        for a in 0..3 {
            for p in motion.axis(a) {
                let segment = p.to_interpolation_segment(step_width);
                assert!((segment.duration() - (p.t1 - p.t0)).abs() < 1e-12 * (1.0 + p.t1));
                for j in 0..=10 {
                    let tau = (p.t1 - p.t0) * j as f64 / 10.0;
                    let want = p.position(p.t0 + tau) - p.c[0];
                    let got = segment.offset_at(tau * step_width);
                    assert!(
                        (got - want).abs() < 1e-9 * (1.0 + want.abs()),
                        "{got} vs {want}"
                    );
                }
            }
        }
    }
}

/// A motion within v_max passes Algorithm 1 with the limit v_max / S_w, and each step ends at the
/// polynomial's value.
#[test]
fn algorithm1_accepts_motions_within_the_limits() {
    let motion = motion();
    let axes = gantry_axes();
    let step_width = 1000.0; // parameter units per second (1 ms ticks with x_inc = 1)
    for a in 0..3 {
        for p in motion.axis(a) {
            let segment = p.to_interpolation_segment(step_width);
            let steps = run_algorithm1(&segment, 1.0, axes[a].v_max / step_width).unwrap();
            let last = steps.last().unwrap();
            assert_eq!(last.x, segment.domain_end);
            assert!(
                (last.position - (p.position(p.t1) - p.c[0])).abs() < 1e-9 * (1.0 + p.c[0].abs())
            );
            let waited: f64 = steps.iter().map(|s| s.wait).sum();
            assert!((waited - (p.t1 - p.t0)).abs() < 1e-9);
        }
    }
}

#[test]
fn algorithm1_signals_too_high_accel() {
    // p(x) = x² on [0, 10]: step k has accel (k² − (k−1)²)/1 = 2k − 1, so step 4 (accel 7) is the
    // first above 6.5.
    let segment = InterpolationSegment {
        b: 0.0,
        c: 1.0,
        d: 0.0,
        domain_end: 10.0,
        step_width: 1.0,
    };
    let err = run_algorithm1(&segment, 1.0, 6.5).unwrap_err();
    assert_eq!(
        err,
        SplineError::AccelerationTooHigh {
            step: 4,
            x: 4.0,
            accel: 7.0,
            limit: 6.5
        }
    );
    assert!(matches!(
        run_algorithm1(&segment, 0.0, 1.0),
        Err(SplineError::InvalidConfig { field: "x_inc", .. })
    ));
    // A final partial step ends exactly at D_e.
    let steps = run_algorithm1(
        &InterpolationSegment {
            domain_end: 2.5,
            ..segment
        },
        1.0,
        100.0,
    )
    .unwrap();
    assert_eq!(
        steps.iter().map(|s| s.x).collect::<Vec<_>>(),
        vec![1.0, 2.0, 2.5]
    );
    assert_eq!(steps[2].accel, (6.25 - 4.0) / 0.5);
}

/// A trapezoidal move (accelerate, cruise, brake) needs exactly three rows (thesis Fig. 2.19), and
/// replaying them lands on the closed-form distance.
#[test]
fn acceleration_table_compresses_a_trapezoid() {
    let (accel, cruise_v) = (2000.0, 500.0);
    let ramp = cruise_v / accel; // 0.25 s
    let end = 2.0 * ramp + 1.0;
    let velocity = |t: f64| {
        if t <= ramp {
            accel * t
        } else if t <= end - ramp {
            cruise_v
        } else {
            accel * (end - t)
        }
    };
    let table = AccelerationTable::from_velocity(velocity, end, 0.001, 1e-6).unwrap();
    assert_eq!(table.changes.len(), 3, "{:?}", table.changes);
    let (v, x) = table.replay(end);
    assert!(v.abs() < 1e-6);
    let distance = cruise_v * ramp + cruise_v * 1.0;
    assert!((x - distance).abs() < 1e-6, "{x} vs {distance}");
}

/// A spline's acceleration changes on every tick (thesis Fig. 2.20): the table barely compresses,
/// but replaying it hits the velocity at every tick exactly.
#[test]
fn acceleration_table_of_a_spline_keeps_the_velocity() {
    let motion = motion();
    let polynomials = motion.axis(0);
    let velocity = |t: f64| {
        let index = polynomials
            .partition_point(|p| p.t1 < t)
            .min(polynomials.len() - 1);
        polynomials[index].velocity(t)
    };
    let tick = 0.01;
    let table = AccelerationTable::from_velocity(velocity, motion.duration(), tick, 1e-9).unwrap();
    let ticks = (motion.duration() / tick).ceil() as usize;
    assert!(
        table.changes.len() * 10 > ticks * 9,
        "{} rows for {ticks} ticks",
        table.changes.len()
    );
    for j in [1, ticks / 3, ticks / 2] {
        let t = j as f64 * tick;
        assert!((table.replay(t).0 - velocity(t)).abs() < 1e-6);
    }
    assert!(matches!(
        AccelerationTable::from_velocity(velocity, 1.0, 0.0, 0.0),
        Err(SplineError::InvalidConfig { field: "tick", .. })
    ));
}

#[test]
fn controller_inputs_are_validated() {
    let segment = InterpolationSegment {
        b: 1.0,
        c: 0.0,
        d: 0.0,
        domain_end: 1.0,
        step_width: 1.0,
    };
    assert!(matches!(
        run_algorithm1(&segment, 0.1, f64::NAN),
        Err(SplineError::InvalidConfig {
            field: "max_accel",
            ..
        })
    ));
    let endless = InterpolationSegment {
        domain_end: f64::INFINITY,
        ..segment
    };
    assert!(matches!(
        run_algorithm1(&endless, 0.1, 1.0),
        Err(SplineError::InvalidConfig {
            field: "domain_end",
            ..
        })
    ));
    assert!(matches!(
        AccelerationTable::from_velocity(|t| t, f64::INFINITY, 0.1, 0.0),
        Err(SplineError::InvalidConfig { field: "end", .. })
    ));
}

#[test]
fn spline_pieces_and_motions_convert_to_controller_records() {
    let spline =
        gantry_spline::CubicSpline::natural(&[(1.0, 5.0), (2.0, 3.0), (3.0, 3.0), (4.0, 6.0)])
            .unwrap();
    for piece in spline.segments() {
        let record = piece.to_interpolation_segment(10.0);
        assert_eq!(record.duration(), piece.width() / 10.0);
        let x = 0.4 * piece.width();
        assert!((record.offset_at(x) - (piece.value(piece.x0 + x) - piece.a)).abs() < 1e-12);
    }
    let motion = motion();
    let records = motion.interpolation_segments(1, 1000.0);
    assert_eq!(records.len(), motion.segments.len());
    let total: f64 = records.iter().map(InterpolationSegment::duration).sum();
    assert!((total - motion.duration()).abs() < 1e-9);
    let table = motion.acceleration_table(1, 0.01, 1e-9).unwrap();
    assert!((table.end - motion.duration()).abs() < 1e-15);
    let (v_end, x_end) = table.replay(motion.duration());
    assert!(v_end.abs() < 1e-6, "ends at rest");
    // Constant acceleration per tick integrates velocity with the trapezoid rule, whose error per
    // tick is at most tick³/12 · max|jerk| (jerk = 6·c3 on each segment).
    let axis = motion.axis(1);
    let travel = axis.last().unwrap().position(motion.duration()) - axis[0].c[0];
    let max_jerk = axis.iter().map(|p| 6.0 * p.c[3].abs()).fold(0.0, f64::max);
    let ticks = (motion.duration() / 0.01).ceil();
    let bound = ticks * 0.01f64.powi(3) / 12.0 * max_jerk;
    assert!(
        (x_end - travel).abs() <= bound + 1e-9,
        "replayed {x_end} vs {travel}, bound {bound}"
    );
}
