//! Braking: a stop is a coordinated stop, worked out by hand here. At the braking instant each
//! axis moves at v_i; the braking lasts T = max |v_i| / a_max_i; axis i decelerates at v_i / T,
//! travels v_i·T/2 and all axes rest together at ts + T. Faults of every kind brake the same way.

use gantry_dispatch::{
    coordinated_stop, ControllerAxis, ControllerError, DeviceKinematics, DryQueue, FaultKind,
    InjectedFault, InjectedKind, MotionController, SimConfig, SimulatedController, VirtualClock,
};

use crate::common::{close, is_hold, seg_t, xyz};

fn sim(time: &VirtualClock, kinematics: DeviceKinematics) -> SimulatedController {
    let initial = kinematics
        .axes
        .iter()
        .map(|a| match a.name.as_str() {
            "x" => 100.0,
            "y" => 50.0,
            _ => 20.0,
        })
        .collect();
    SimulatedController::new(
        kinematics,
        time.clock(),
        SimConfig {
            queue_capacity: 4,
            initial_position: Some(initial),
            fault: None,
        },
    )
    .expect("sim")
}

/// A device whose x runs at 400 mm/s and y at −100 mm/s from 0 s (each from its segment's start
/// position), z idle, with the clock at 0.25 s.
fn x_and_y_moving_at_a_quarter_second() -> (VirtualClock, SimulatedController) {
    let time = VirtualClock::new();
    let mut arm = sim(&time, xyz());
    arm.queue(0, seg_t(400.0, 0.0, 0.0, 2.0, 1.0))
        .expect("queue x");
    arm.queue(1, seg_t(-100.0, 0.0, 0.0, 2.0, 1.0))
        .expect("queue y");
    arm.start(0.0).expect("start");
    time.advance_to(0.25);
    (time, arm)
}

#[test]
fn stop_brakes_every_axis_together_along_the_direction_of_travel() {
    // x at 400 mm/s (a_max 2000: 0.2 s to rest), y at −100 mm/s (a_max 1000: 0.1 s), z idle.
    let (time, mut arm) = x_and_y_moving_at_a_quarter_second();
    arm.set_dry_queue(DryQueue::Wait); // idealized: its segments end at speed
    assert_eq!(arm.stop().expect("stop"), 0.25);
    // At 0.25 s: x = 200, y = 25. T = 0.2 s (x limits): x decelerates at 2000, y at 500.
    let status = arm.status();
    assert!(close(status.braking_until.expect("braking"), 0.45, 1e-12));
    assert_eq!(status.next_change, status.braking_until);
    assert_eq!(status.unfinished, vec![0, 0, 0]);
    assert!(status.fault.is_none());
    // Mid-way (τ = 0.1): x = 200 + 400·0.1 − 1000·0.01 = 230, y = 25 − 10 + 250·0.01 = 17.5.
    time.advance_to(0.35);
    let p = arm.position();
    assert!(close(p[0], 230.0, 1e-9) && close(p[1], 17.5, 1e-9), "{p:?}");
    assert_eq!(p[2], 20.0);
    // The line through axis space does not bend: both axes have covered 3/4 of their distance.
    assert!(close((p[0] - 200.0) / 40.0, (p[1] - 25.0) / -10.0, 1e-12));
    // A second stop while braking keeps the braking and reports its start.
    assert_eq!(arm.stop().expect("stop again"), 0.25);
    assert!(close(
        arm.status().braking_until.expect("still"),
        0.45,
        1e-12
    ));
    // Segments queued while braking wait for start, and start no earlier than the rest instant.
    arm.queue(0, seg_t(-50.0, 0.0, 0.0, 1.0, 1.0))
        .expect("queue while braking");
    arm.start(0.36).expect("start while braking");
    time.advance_to(3.0);
    let log = arm.log();
    let x: Vec<_> = log.iter().filter(|e| e.axis == 0).collect();
    assert_eq!(x.len(), 3, "{x:?}");
    assert!(!x[0].completed && !x[0].braking && x[0].end_time == 0.25);
    assert!(close(x[0].end_position, 200.0, 1e-9));
    assert!(x[1].braking && x[1].completed);
    assert_eq!(
        (x[1].segment.b, x[1].segment.d, x[1].segment.step_width),
        (400.0, 0.0, 1.0)
    );
    assert!(close(x[1].segment.c, -1000.0, 1e-9));
    assert!(close(x[1].segment.domain_end, 0.2, 1e-15));
    assert!(close(x[1].end_position, 240.0, 1e-9));
    assert!(!x[2].braking && x[2].completed);
    assert!(close(x[2].start_time, 0.45, 1e-12));
    assert!(close(x[2].start_position, 240.0, 1e-9));
    assert!(close(arm.position()[0], 190.0, 1e-9));
    let y_brake = log
        .iter()
        .find(|e| e.axis == 1 && e.braking)
        .expect("y brakes");
    assert!(close(y_brake.segment.c, 250.0, 1e-9));
    assert!(close(y_brake.end_position, 15.0, 1e-9));
    assert!(log.iter().all(|e| e.axis != 2), "z never moved");
    // Within the limits: |2c| is the deceleration.
    assert!((2.0 * x[1].segment.c).abs() <= 2000.0);
    assert!((2.0 * y_brake.segment.c).abs() <= 1000.0);
}

#[test]
fn stop_of_a_device_at_rest_or_holding_returns_the_present() {
    let time = VirtualClock::new();
    let mut arm = sim(&time, xyz());
    time.advance_to(1.5);
    assert_eq!(arm.stop().expect("stop"), 1.5);
    assert_eq!(arm.status().braking_until, None);
    // A hold has no speed: cut, no braking.
    arm.queue(0, seg_t(0.0, 0.0, 0.0, 1.0, 1.0))
        .expect("queue hold");
    arm.start(1.5).expect("start");
    time.advance_to(2.0);
    assert_eq!(arm.stop().expect("stop hold"), 2.0);
    assert_eq!(arm.status().braking_until, None);
    let log = arm.log();
    assert_eq!(log.len(), 1);
    assert!(is_hold(&log[0].segment) && !log[0].completed);
    // A start in the future has not moved anything yet either.
    arm.queue(0, seg_t(10.0, 0.0, 0.0, 1.0, 1.0))
        .expect("queue");
    arm.start(5.0).expect("start later");
    time.advance_to(3.0);
    assert_eq!(arm.stop().expect("stop before start"), 3.0);
    assert_eq!(arm.status().braking_until, None);
    assert_eq!(arm.position(), vec![100.0, 50.0, 20.0]);
}

#[test]
fn the_simulator_brakes_as_coordinated_stop_models_it() {
    // A cubic on x and a quadratic on y, stopped mid-segment: the engine's model of the stop
    // (velocities from the plan, then coordinated_stop) matches what the device did.
    let time = VirtualClock::new();
    let mut arm = sim(&time, xyz());
    let x = seg_t(50.0, 120.0, -30.0, 2.0, 2.0);
    let y = seg_t(-20.0, 80.0, 0.0, 2.0, 0.5);
    arm.queue(0, x).expect("x");
    arm.queue(1, y).expect("y");
    arm.start(0.0).expect("start");
    let ts = 0.8;
    time.advance_to(ts);
    assert_eq!(arm.stop().expect("stop"), ts);
    // By hand: v_x = 50 + 240 t − 90 t², v_y = −20 + 160 t.
    let v = [50.0 + 240.0 * ts - 90.0 * ts * ts, -20.0 + 160.0 * ts, 0.0];
    let p = [
        100.0 + 50.0 * ts + 120.0 * ts * ts - 30.0 * ts * ts * ts,
        50.0 - 20.0 * ts + 80.0 * ts * ts,
        20.0,
    ];
    let model = coordinated_stop(&v, &[2000.0, 1000.0, 1000.0]).expect("model");
    let by_hand = (v[0] / 2000.0_f64).max(v[1].abs() / 1000.0);
    assert!(close(model.duration, by_hand, 1e-15));
    time.advance_to(ts + 1.0);
    let log = arm.log();
    for axis in 0..2 {
        let brake = log
            .iter()
            .find(|e| e.axis == axis && e.braking)
            .expect("brakes");
        let s = model.segments[axis].expect("moving axis");
        assert!(close(brake.segment.b, s.b, 1e-9), "axis {axis}");
        assert!(close(brake.segment.c, s.c, 1e-9), "axis {axis}");
        assert!(close(brake.end_time, ts + model.duration, 1e-12));
        let rest = p[axis] + v[axis] * by_hand / 2.0;
        assert!(close(brake.end_position, rest, 1e-9), "axis {axis}");
        assert!(close(
            brake.end_position,
            p[axis] + model.rest_offsets()[axis],
            1e-9
        ));
    }
    assert_eq!(model.segments[2], None);
}

#[test]
fn every_fault_kind_brakes_within_a_max_and_latches_until_stopped() {
    for kind in InjectedKind::ALL {
        let time = VirtualClock::new();
        let mut arm = sim(&time, xyz());
        arm.inject_fault(InjectedFault {
            time: 0.7,
            axis: Some(0),
            kind,
            reason: format!("{kind} test"),
        });
        arm.queue(0, seg_t(100.0, 0.0, 0.0, 2.0, 1.0))
            .expect("queue");
        arm.start(0.0).expect("start");
        time.advance_to(0.71);
        let fault = arm.fault().expect("faulted");
        assert_eq!(fault.time, 0.7);
        assert_eq!(fault.axis, Some(0));
        assert!(
            matches!(&fault.kind, FaultKind::Injected { kind: k, reason } if *k == kind && reason.starts_with(kind.word())),
            "{kind}: {:?}",
            fault.kind
        );
        assert!(fault.to_string().contains(kind.word()), "{fault}");
        // 100 mm/s at 2000 mm/s²: at rest 0.05 s and 2.5 mm after the fault.
        let status = arm.status();
        assert!(close(status.braking_until.expect("brakes"), 0.75, 1e-12));
        assert!(status.fault.is_some());
        assert!(matches!(
            arm.queue(0, seg_t(1.0, 0.0, 0.0, 1.0, 1.0)),
            Err(ControllerError::Faulted { .. })
        ));
        assert!(matches!(
            arm.start(1.0),
            Err(ControllerError::Faulted { .. })
        ));
        time.advance_to(1.0);
        assert!(close(arm.position()[0], 172.5, 1e-9), "{kind}");
        // Acknowledging reports the fault's braking instant; then the device works again.
        assert_eq!(arm.stop().expect("acknowledge"), 0.7);
        assert!(arm.fault().is_none());
        arm.queue(0, seg_t(-10.0, 0.0, 0.0, 1.0, 1.0))
            .expect("queue after");
        arm.start(1.0).expect("start after");
        time.advance_to(2.0);
        assert!(close(arm.position()[0], 162.5, 1e-9));
        let braking: Vec<_> = arm.log().into_iter().filter(|e| e.braking).collect();
        assert_eq!(braking.len(), 1);
        assert!((2.0 * braking[0].segment.c).abs() <= 2000.0);
    }
}

#[test]
fn a_fault_during_a_braking_keeps_that_braking() {
    let time = VirtualClock::new();
    let mut arm = sim(&time, xyz());
    arm.queue(0, seg_t(100.0, 0.0, 0.0, 2.0, 1.0))
        .expect("queue");
    arm.start(0.0).expect("start");
    time.advance_to(0.5);
    assert_eq!(arm.stop().expect("stop"), 0.5);
    arm.inject_fault(InjectedFault {
        time: 0.52,
        axis: None,
        kind: InjectedKind::Encoder,
        reason: "encoder cable".into(),
    });
    time.advance_to(0.53);
    assert!(arm.fault().is_some());
    assert!(close(
        arm.status().braking_until.expect("brakes"),
        0.55,
        1e-12
    ));
    time.advance_to(1.0);
    assert!(close(arm.position()[0], 152.5, 1e-9));
    // The device began to brake at the stop, before the fault.
    assert_eq!(arm.stop().expect("acknowledge"), 0.5);
}

#[test]
fn a_fault_scheduled_in_the_past_happens_now() {
    let time = VirtualClock::new();
    let mut arm = sim(&time, xyz());
    arm.queue(0, seg_t(100.0, 0.0, 0.0, 2.0, 1.0))
        .expect("queue");
    arm.start(0.0).expect("start");
    time.advance_to(1.0);
    arm.inject_fault(InjectedFault {
        time: 0.2,
        axis: None,
        kind: InjectedKind::Stall,
        reason: "late".into(),
    });
    let fault = arm.fault().expect("faulted");
    assert_eq!(fault.time, 1.0);
    assert!(close(arm.status().position[0], 200.0, 1e-9));
}

#[test]
fn braking_at_the_limits_never_faults_on_rounding() {
    // Limits and speeds whose quotients are not representable; the limiting axis brakes at
    // a_max to the last bit, which the simulator's own check accepts.
    for (a_max, v) in [
        (3.0, 1.0),
        (7.0, 0.1),
        (2000.0, 399.999_999_7),
        (1e-3, 3e-5),
        (0.3, 0.7),
    ] {
        let time = VirtualClock::new();
        let kinematics = DeviceKinematics::new(vec![
            ControllerAxis::new("x", [-1e6, 1e6], 1e3, a_max),
            ControllerAxis::new("y", [-1e6, 1e6], 1e3, a_max / 3.0),
        ]);
        let mut arm = SimulatedController::new(
            kinematics,
            time.clock(),
            SimConfig {
                initial_position: Some(vec![0.0, 0.0]),
                ..SimConfig::default()
            },
        )
        .expect("sim");
        arm.queue(0, seg_t(v, 0.0, 0.0, 10.0, 1.0)).expect("x");
        arm.queue(1, seg_t(-v / 3.0, 0.0, 0.0, 10.0, 1.0))
            .expect("y");
        arm.start(0.0).expect("start");
        time.advance_to(1.0);
        arm.stop().expect("stop");
        time.advance_to(1.0 + 2.0 * v / a_max + 1.0);
        assert!(arm.fault().is_none(), "a_max {a_max}, v {v}");
        for e in arm.log().into_iter().filter(|e| e.braking) {
            let limit = if e.axis == 0 { a_max } else { a_max / 3.0 };
            assert!((2.0 * e.segment.c).abs() <= limit, "{e:?}");
        }
        // By hand: both axes need v / a_max seconds, so both brake at their limit.
        let want = [v * (v / a_max) / 2.0, -v / 3.0 * (v / a_max) / 2.0];
        let p = arm.position();
        for axis in 0..2 {
            let moved = if axis == 0 { v } else { -v / 3.0 };
            assert!(
                close(p[axis], moved + want[axis], 1e-9 * (1.0 + v)),
                "{p:?} vs {want:?}"
            );
        }
    }
}

#[test]
fn injected_kinds_have_words_for_the_cli() {
    let words: Vec<&str> = InjectedKind::ALL.iter().map(|k| k.word()).collect();
    assert_eq!(words, ["stall", "encoder", "drive"]);
    for kind in InjectedKind::ALL {
        assert_eq!(kind.word().parse::<InjectedKind>(), Ok(kind));
        assert_eq!(kind.to_string(), kind.word());
    }
    assert_eq!(" Stall ".parse::<InjectedKind>(), Ok(InjectedKind::Stall));
    let err = "brake".parse::<InjectedKind>().expect_err("unknown");
    assert_eq!(err.word, "brake");
    assert_eq!(
        err.to_string(),
        "unknown fault kind `brake`; expected one of: stall, encoder, drive"
    );
    assert_eq!(InjectedKind::default(), InjectedKind::Drive);
}

/// `stop_over`: a device braking from the present takes at least the duration asked for, along
/// the line of its own stop. x at 400 mm/s (a_max 2000: 0.2 s alone), y at −100 mm/s, asked for
/// 0.5 s: x decelerates at 400 / 0.5 = 800, y at 200; x travels 400·0.5/2 = 100, y −25, both at
/// rest at 0.25 + 0.5 = 0.75. Asked again while braking, the braking goes on unchanged and it
/// says so (0 honoured, the start of the braking); a shorter duration than the device's own is
/// its own stop.
#[test]
fn stop_over_brakes_over_at_least_the_duration_asked_along_the_same_line() {
    let (time, mut arm) = x_and_y_moving_at_a_quarter_second();
    // At 0.25 s: x = 100 + 400·0.25 = 200, y = 50 − 25 = 25.
    assert_eq!(arm.stop_over(0.5).expect("stop"), (0.25, 0.5));
    assert!(close(
        arm.status().braking_until.expect("braking"),
        0.75,
        1e-12
    ));
    assert_eq!(arm.stop_over(0.9).expect("again"), (0.25, 0.0));
    time.advance_to(1.0);
    let p = arm.position();
    assert!(close(p[0], 300.0, 1e-9) && close(p[1], 0.0, 1e-9), "{p:?}");
    let log = arm.log();
    let brake = |axis: usize| {
        log.iter()
            .find(|e| e.axis == axis && e.braking)
            .expect("brakes")
    };
    assert!(close(brake(0).segment.c, -400.0, 1e-9));
    assert!(close(brake(0).segment.domain_end, 0.5, 1e-15));
    assert!(close(brake(1).segment.c, 100.0, 1e-9));
    // Shorter than its own stop (x at 400 mm/s, a_max 2000: 0.2 s): its own stop, at rest at 0.45.
    let time = VirtualClock::new();
    let mut arm = sim(&time, xyz());
    arm.queue(0, seg_t(400.0, 0.0, 0.0, 2.0, 1.0))
        .expect("queue x");
    arm.start(0.0).expect("start");
    time.advance_to(0.25);
    assert_eq!(arm.stop_over(0.05).expect("stop"), (0.25, 0.05));
    assert!(close(
        arm.status().braking_until.expect("braking"),
        0.45,
        1e-12
    ));
}
