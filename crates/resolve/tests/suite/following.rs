//! Brake-safe following (`gantry_resolve::{braking_gap, min_braking_gap,
//! earliest_brake_safe_start}`) against an independent computation: both bodies braking simulated
//! step by step (constant deceleration per step, stopped at rest), the gap sampled at every step,
//! from braking instants on a dense grid.

use gantry_geometry::motion::{AxisMotion, Segment};
use gantry_resolve::{
    braking_gap, earliest_brake_safe_start, min_braking_gap, BrakeState, RowTrack,
};

/// A rest-to-rest trapezoid (or triangle) from `from` to `to` with `v`, `a`, starting at `t0`,
/// written out here (not the library's profile generator).
fn trapezoid(from: f64, to: f64, v: f64, a: f64, t0: f64) -> AxisMotion {
    let d = (to - from).abs();
    let s = if to >= from { 1.0 } else { -1.0 };
    let (ramp, cruise, peak) = if d * a >= v * v {
        (v / a, d / v - v / a, v)
    } else {
        let r = (d / a).sqrt();
        (r, 0.0, a * r)
    };
    let x1 = from + s * 0.5 * a * ramp * ramp;
    let x2 = x1 + s * peak * cruise;
    let mut segs = vec![Segment::new(t0, t0 + ramp, [from, 0.0, s * 0.5 * a, 0.0])];
    if cruise > 0.0 {
        segs.push(Segment::new(
            t0 + ramp,
            t0 + ramp + cruise,
            [x1, s * peak, 0.0, 0.0],
        ));
    }
    segs.push(Segment::new(
        t0 + ramp + cruise,
        t0 + 2.0 * ramp + cruise,
        [x2, s * peak, -s * 0.5 * a, 0.0],
    ));
    AxisMotion::new(segs).unwrap()
}

/// Both bodies brake from their states at `t`, simulated in steps of `dt` (each step exact for a
/// constant deceleration, the velocity clamped at rest); the smallest `upper − lower − sep` seen.
fn simulated_gap(u: &AxisMotion, bu: f64, l: &AxisMotion, bl: f64, sep: f64, t: f64) -> f64 {
    let dt = 2e-5;
    let (mut xu, mut vu) = (u.position(t), u.velocity(t));
    let (mut xl, mut vl) = (l.position(t), l.velocity(t));
    let mut min = xu - xl - sep;
    let step = |x: &mut f64, v: &mut f64, b: f64| {
        if *v == 0.0 {
            return;
        }
        let s = v.signum();
        let dv = b * dt;
        if v.abs() <= dv {
            let tau = v.abs() / b;
            *x += *v * tau - 0.5 * s * b * tau * tau;
            *v = 0.0;
        } else {
            *x += *v * dt - 0.5 * s * b * dt * dt;
            *v -= s * dv;
        }
    };
    while vu != 0.0 || vl != 0.0 {
        step(&mut xu, &mut vu, bu);
        step(&mut xl, &mut vl, bl);
        min = min.min(xu - xl - sep);
    }
    min
}

/// The smallest simulated gap over braking instants every `h` in `[from, to]`.
#[allow(clippy::too_many_arguments)]
fn simulated_min(
    u: &AxisMotion,
    bu: f64,
    l: &AxisMotion,
    bl: f64,
    sep: f64,
    from: f64,
    to: f64,
    h: f64,
) -> f64 {
    let n = ((to - from) / h).ceil() as usize;
    (0..=n)
        .map(|i| (from + h * i as f64).min(to))
        .map(|t| simulated_gap(u, bu, l, bl, sep, t))
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn one_instant_matches_the_stopping_distances() {
    // Lower at 100 mm/s toward a resting upper 100 mm ahead, braking 1000 mm/s²: it stops
    // v²/2a = 5 mm later, so the smallest gap is 100 − 5 − sep.
    let upper = BrakeState {
        position: 100.0,
        velocity: 0.0,
        braking: 1000.0,
    };
    let lower = BrakeState {
        position: 0.0,
        velocity: 100.0,
        braking: 1000.0,
    };
    assert!((braking_gap(&upper, &lower, 10.0) - 85.0).abs() < 1e-12);
    // Both at 200 mm/s, the upper braking at 2000, the lower at 1000: stopping distances 10 and
    // 20 mm, the gap ends 10 mm smaller (and is smallest at the end).
    let upper = BrakeState {
        position: 50.0,
        velocity: 200.0,
        braking: 2000.0,
    };
    let lower = BrakeState {
        position: 0.0,
        velocity: 200.0,
        braking: 1000.0,
    };
    assert!((braking_gap(&upper, &lower, 0.0) - 40.0).abs() < 1e-12);
    // The lower faster (300) but braking harder (3000) than the upper (100 at 500): the
    // velocities meet at τ = 200/2500 = 0.08 s, when the gap is 10 − 200²/(2·2500) = 2 mm; after
    // that the lower is slower and the gap grows (at the end: 10 + 10 − 15 = 5 mm).
    let upper = BrakeState {
        position: 10.0,
        velocity: 100.0,
        braking: 500.0,
    };
    let lower = BrakeState {
        position: 0.0,
        velocity: 300.0,
        braking: 3000.0,
    };
    assert!((braking_gap(&upper, &lower, 0.0) - 2.0).abs() < 1e-12);
}

#[test]
fn a_train_planned_to_touch_at_different_speeds_is_not_brake_safe_and_lockstep_is() {
    // Two channels pushed on one normalised profile (the way pushes were planned): the lower one
    // travels 100 mm, the upper 60, both in the same time, ending touching (sep = 9 mm). Braking
    // at the same a_max from its higher speed the lower one runs into the upper.
    let (v, a) = (250.0, 2000.0);
    let upper = trapezoid(49.0, 109.0, v * 0.6, a * 0.6, 0.0);
    let lower = trapezoid(0.0, 100.0, v, a, 0.0);
    let sep = 9.0;
    let g = min_braking_gap(
        &RowTrack::alone(&upper, a),
        &RowTrack::alone(&lower, a),
        sep,
        0.0,
        1.0,
    );
    assert!(g.gap < -0.1, "{g:?}");
    let sim = simulated_gap(&upper, a, &lower, a, sep, g.at);
    assert!((sim - g.gap).abs() < 1e-3, "{sim} vs {g:?}");
    // The same 100 mm for both, in lockstep, 9 mm apart: the gap stays 0 whenever they brake.
    let upper = trapezoid(9.0, 109.0, v, a, 0.0);
    let g = min_braking_gap(
        &RowTrack::alone(&upper, a),
        &RowTrack::alone(&lower, a),
        sep,
        0.0,
        1.0,
    );
    assert!(g.gap.abs() < 1e-9, "{g:?}");
}

#[test]
fn the_earliest_safe_start_is_safe_and_a_millisecond_earlier_is_not() {
    // An upper arm (300 mm/s, braking 1500) leads 300 mm; the lower one (900 mm/s, braking 1000)
    // follows 360 mm to end 2 mm behind where the upper ends (sep 60): it must start later.
    let (au, al) = (1500.0, 1000.0);
    let upper = trapezoid(100.0, 400.0, 300.0, au, 0.0);
    let sep = 60.0;
    let leg = |s: f64| -> Result<AxisMotion, ()> { Ok(trapezoid(-22.0, 338.0, 900.0, al, s)) };
    let leader = RowTrack::alone(&upper, au);
    let s = earliest_brake_safe_start(&leader, 0.0, al, false, sep, 0.0, 0.0, leg)
        .unwrap()
        .unwrap();
    assert!(s > 0.0 && s < upper.end_time(), "{s}");
    let at = |s: f64| {
        let l = leg(s).unwrap();
        simulated_min(&upper, au, &l, al, sep, s, l.end_time(), 2e-4)
    };
    assert!(at(s) > -1e-3, "safe start {s}: {}", at(s));
    assert!(at(s - 1e-3) < 0.0, "{}", at(s - 1e-3));
    // A leader that may fall 0.5 mm short of its motion until it ends (a drift the engine learns
    // at its end): the follower starts later, and from every braking instant before the leader's
    // end it keeps 0.5 mm more; after it, the plain condition.
    let s2 = earliest_brake_safe_start(&leader, 0.5, al, false, sep, 0.0, 0.0, leg)
        .unwrap()
        .unwrap();
    assert!(s2 > s, "{s2} vs {s}");
    let l = leg(s2).unwrap();
    let before_end = simulated_min(&upper, au, &l, al, sep + 0.5, s2, upper.end_time(), 2e-4);
    assert!(before_end > -1e-3, "{before_end}");
    let l = leg(s2 - 1e-3).unwrap();
    let early = simulated_min(
        &upper,
        au,
        &l,
        al,
        sep + 0.5,
        s2 - 1e-3,
        upper.end_time(),
        2e-4,
    );
    assert!(early < 0.0, "{early}");
    // A target closer than the separation is never safe.
    let too_close =
        |s: f64| -> Result<AxisMotion, ()> { Ok(trapezoid(-22.0, 345.0, 900.0, al, s)) };
    assert_eq!(
        earliest_brake_safe_start(&leader, 0.0, al, false, sep, 0.0, 0.0, too_close).unwrap(),
        None
    );
}

mod property {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

        /// Over random pairs of trapezoids (either direction, any speeds and brakings), the exact
        /// smallest braking gap is what a dense simulation finds at the instant it names, and no
        /// braking instant of a dense grid gives less.
        #[test]
        fn min_braking_gap_matches_a_dense_simulation(
            u0 in 0.0f64..200.0, du in -150.0f64..150.0, vu in 50.0f64..600.0, au in 300.0f64..3000.0,
            su in 0.0f64..0.3,
            l0 in -200.0f64..0.0, dl in -150.0f64..150.0, vl in 50.0f64..600.0, al in 300.0f64..3000.0,
            sl in 0.0f64..0.3,
            bu in 300.0f64..3000.0, bl in 300.0f64..3000.0,
        ) {
            let upper = trapezoid(u0, u0 + du, vu, au, su);
            let lower = trapezoid(l0, l0 + dl, vl, al, sl);
            let sep = 20.0;
            let to = upper.end_time().max(lower.end_time());
            let g = min_braking_gap(
                &RowTrack::alone(&upper, bu),
                &RowTrack::alone(&lower, bl),
                sep, 0.0, to,
            );
            let at = simulated_gap(&upper, bu, &lower, bl, sep, g.at);
            // The simulation samples the braking every 20 µs: it may miss up to |Δv|·20 µs.
            prop_assert!((at - g.gap).abs() < 0.03, "at {}: {} vs {}", g.at, at, g.gap);
            let grid = simulated_min(&upper, bu, &lower, bl, sep, 0.0, to, 2e-3);
            prop_assert!(grid >= g.gap - 1e-6, "grid {} below {}", grid, g.gap);
        }
    }
}

/// A lower body that moves y and z on one straight line (both on a common normalised profile)
/// brakes y at `|v_y| / T` with `T = max(|v_y|/a_y, |v_z|/a_z)`, the coordinated stop; the
/// smallest gap behind a resting upper body is then the one a simulation with that deceleration
/// gives, and smaller than with y braking at its own `a_max`.
#[test]
fn another_moving_axis_lengthens_the_stop() {
    let (ay, az) = (2000.0, 500.0);
    // 100 mm on y and 100 mm on z together: the normalised profile is limited by z (a = 500,
    // v = 300), so y moves exactly like z.
    let y = trapezoid(0.0, 100.0, 300.0, az, 0.0);
    let z = trapezoid(50.0, 150.0, 300.0, az, 0.0);
    let upper = AxisMotion::constant(130.0);
    let sep = 20.0;
    let others = [(z.clone(), az)];
    let lower = RowTrack {
        motion: &y,
        braking: ay,
        others: &others,
    };
    let g = min_braking_gap(&RowTrack::alone(&upper, ay), &lower, sep, 0.0, y.end_time());
    // Independent: with vy = vz the stop takes |v|/az and y brakes at az: the gap at an instant
    // is 130 − (y + v²/(2·az)) − 20; along the profile y + v²/(2 az) grows to its end value 100
    // during cruise and stays 100 while decelerating at az, so the smallest gap is 10.
    assert!((g.gap - 10.0).abs() < 1e-6, "{g:?}");
    let sim = simulated_gap(&upper, ay, &y, az, sep, g.at);
    assert!((sim - g.gap).abs() < 1e-3, "{sim} vs {g:?}");
    // At the peak of the triangle (t = √(100/500), y = 50, v = √(100·500)) the coordinated stop
    // ends at 50 + v²/(2·500) = 100 (gap 10); braking y at its own 2000 would end at
    // 50 + v²/4000 = 62.5 (gap 47.5), promising room there is not.
    let tp = (100.0f64 / 500.0).sqrt();
    let at_peak = min_braking_gap(&RowTrack::alone(&upper, ay), &lower, sep, tp, tp);
    assert!((at_peak.gap - 10.0).abs() < 1e-9, "{at_peak:?}");
    let alone = min_braking_gap(
        &RowTrack::alone(&upper, ay),
        &RowTrack::alone(&y, ay),
        sep,
        tp,
        tp,
    );
    assert!((alone.gap - 47.5).abs() < 1e-9, "{alone:?}");
}
