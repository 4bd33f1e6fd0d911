//! Faults: the simulated controller signals Algorithm 1's error condition at the instant a limit
//! breaks (checked here against a literal stepping loop of Algorithm 1), brakes to rest from that
//! instant within `a_max`, the move resolves with a typed error naming device and time, and the
//! device is usable again once it is at rest.

use gantry_dispatch::{
    ControllerAxis, DeviceKinematics, DevicePlan, DispatchEvent, Dispatcher, FaultKind,
    InjectedFault, InjectedKind, InjectedRejection, InterpolationSegment, MoveError, SimConfig,
    SimulatedController, VirtualClock,
};

use crate::common::{close, offset_after, rig, seg_t};

/// Algorithm 1 as printed (§2.4.7), stepping the parameter by `x_inc`, with the speed applied per
/// step `(pos − oldpos)/Δt` and the acceleration as its change per step. Returns the first time
/// (seconds into the segment) at which |speed| > v_max or |accel| > a_max.
fn algorithm1_first_error(
    s: &InterpolationSegment,
    x_inc: f64,
    v_max: f64,
    a_max: f64,
) -> Option<f64> {
    let dt = x_inc / s.step_width;
    let mut x = 0.0;
    let mut old_pos = 0.0;
    let mut old_speed: Option<f64> = None;
    while x < s.domain_end {
        x += x_inc;
        let pos = s.d * x * x * x + s.c * x * x + s.b * x;
        let speed = (pos - old_pos) / dt;
        if speed.abs() > v_max {
            return Some(x / s.step_width);
        }
        if let Some(old) = old_speed {
            if ((speed - old) / dt).abs() > a_max {
                return Some(x / s.step_width);
            }
        }
        old_pos = pos;
        old_speed = Some(speed);
    }
    None
}

fn fast_rail() -> (VirtualClock, Dispatcher, SimulatedController) {
    let time = VirtualClock::new();
    let dispatcher = Dispatcher::new(time.clock()).expect("dispatcher");
    let sim = SimulatedController::new(
        DeviceKinematics::new(vec![ControllerAxis::new(
            "x",
            [0.0, 10_000.0],
            10_000.0,
            2000.0,
        )]),
        time.clock(),
        SimConfig {
            queue_capacity: 2,
            initial_position: Some(vec![500.0]),
            fault: None,
        },
    )
    .expect("sim");
    dispatcher.add_device("rail", sim.clone()).expect("add");
    (time, dispatcher, sim)
}

#[test]
fn acceleration_fault_at_the_instant_algorithm1_signals_it() {
    let (time, dispatcher, sim) = fast_rail();
    let events = dispatcher.subscribe();
    // p(t) = 100 t² + 400 t³: a(t) = 200 + 2400 t reaches a_max = 2000 at t = 0.75 (step width 3).
    let s = seg_t(0.0, 100.0, 400.0, 1.0, 3.0);
    let stepped = algorithm1_first_error(&s, 3e-5, 10_000.0, 2000.0).expect("algorithm 1 errs");
    let result = dispatcher
        .submit(
            DevicePlan::new("rail").with_contiguous_axis(0, &[seg_t(50.0, 0.0, 0.0, 0.5, 1.0), s]),
        )
        .expect("submit");
    time.run_until_idle();
    match result.wait() {
        Err(MoveError::ControllerFault {
            device,
            time: t,
            position,
            fault,
        }) => {
            assert_eq!(device, "rail");
            // Fault 0.75 s into the second segment, which starts at 0.5 s.
            assert!(close(t, 1.25, 1e-9), "{t}");
            assert!(
                close(t - 0.5, stepped, 2e-5),
                "closed form {} vs stepped {stepped}",
                t - 0.5
            );
            assert_eq!(fault.time, t);
            assert_eq!(fault.axis, Some(0));
            assert!(
                matches!(fault.kind, FaultKind::AccelerationLimit { limit, .. } if limit == 2000.0)
            );
            let expected = 500.0 + 25.0 + offset_after(&s, 0.75);
            assert!(
                close(position[0], expected, 1e-6),
                "{} vs {expected}",
                position[0]
            );
        }
        other => panic!("expected a controller fault, got {other:?}"),
    }
    assert!(events
        .try_iter()
        .any(|e| matches!(e, DispatchEvent::Faulted { .. })));
    // The segment was cut at the fault and the device braked from there: at the fault instant
    // v = 200·0.75 + 1200·0.75² = 825 mm/s, so it brakes for 825 / 2000 = 0.4125 s over
    // 825 · 0.4125 / 2 = 170.15625 mm, to 525 + 56.25 + 168.75 + 170.15625 = 920.15625.
    time.advance_to(3.0);
    let log = sim.log();
    let cut = log[log.len() - 2];
    assert!(!cut.completed && !cut.braking);
    assert!(close(cut.end_time, 1.25, 1e-9));
    let brake = log[log.len() - 1];
    assert!(brake.braking && brake.completed);
    assert_eq!(brake.start_time, cut.end_time);
    assert!(close(brake.segment.b, 825.0, 1e-5), "{}", brake.segment.b);
    assert!(close(brake.end_time - brake.start_time, 0.4125, 1e-8));
    assert!(close(brake.end_position, 920.15625, 1e-5));
    assert!(close(sim.position()[0], 920.15625, 1e-5));
    // The fault was acknowledged; the device takes the next move.
    let next = dispatcher
        .submit(
            DevicePlan::new("rail").with_contiguous_axis(0, &[seg_t(-10.0, 0.0, 0.0, 1.0, 1.0)]),
        )
        .expect("submit");
    time.run_until_idle();
    assert!(close(next.wait().expect("ok").position[0], 910.15625, 1e-5));
}

#[test]
fn velocity_fault_matches_algorithm1() {
    let time = VirtualClock::new();
    let dispatcher = Dispatcher::new(time.clock()).expect("dispatcher");
    let sim = SimulatedController::new(
        DeviceKinematics::new(vec![ControllerAxis::new(
            "x",
            [0.0, 10_000.0],
            300.0,
            5000.0,
        )]),
        time.clock(),
        SimConfig::default(),
    )
    .expect("sim");
    dispatcher.add_device("rail", sim).expect("add");
    // p(t) = 100 t + 500 t²: v = 100 + 1000 t reaches 300 at t = 0.2.
    let s = seg_t(100.0, 500.0, 0.0, 0.5, 0.25);
    let stepped = algorithm1_first_error(&s, 0.25e-5, 300.0, 5000.0).expect("errs");
    let result = dispatcher
        .submit(DevicePlan::new("rail").with_contiguous_axis(0, &[s]))
        .expect("submit");
    time.run_until_idle();
    match result.wait() {
        Err(MoveError::ControllerFault { time: t, fault, .. }) => {
            assert!(close(t, 0.2, 1e-9), "{t}");
            assert!(close(t, stepped, 2e-5), "{t} vs {stepped}");
            assert!(
                matches!(fault.kind, FaultKind::VelocityLimit { peak, limit }
                if limit == 300.0 && close(peak, 600.0, 1e-9))
            );
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn leaving_the_axis_range_faults_at_the_crossing() {
    let r = rig(&[("arm", 2)]);
    // y starts at 50 and runs at 100 mm/s: it reaches the end of its 300 mm range at 2.5 s.
    let result = r
        .dispatcher
        .submit(DevicePlan::new("arm").with_contiguous_axis(1, &[seg_t(100.0, 0.0, 0.0, 3.0, 1.0)]))
        .expect("submit");
    r.time.run_until_idle();
    match result.wait() {
        Err(MoveError::ControllerFault {
            time,
            position,
            fault,
            ..
        }) => {
            assert!(close(time, 2.5, 1e-6), "{time}");
            assert!(close(position[1], 300.0, 1e-4));
            assert!(
                matches!(fault.kind, FaultKind::OutOfRange { position, .. } if close(position, 350.0, 1e-9))
            );
        }
        other => panic!("{other:?}"),
    }
    // Braking at y's a_max of 1000 mm/s² from 100 mm/s takes 0.1 s and 5 mm: the device comes
    // to rest 5 mm past the range end, as a real drive would.
    r.time.advance_to(3.0);
    assert!(close(r.devices[0].position()[1], 305.0, 1e-4));
    // From there it may move back into the range, but not further out (creeping out at 0.1 mm/s
    // faults at once and brakes over 0.1² / (2·1000) = 5e-6 mm).
    let out = r
        .dispatcher
        .submit(DevicePlan::new("arm").with_contiguous_axis(1, &[seg_t(0.1, 0.0, 0.0, 1.0, 1.0)]))
        .expect("submit");
    r.time.run_until_idle();
    assert!(matches!(
        out.wait(),
        Err(MoveError::ControllerFault { fault, .. }) if matches!(fault.kind, FaultKind::OutOfRange { .. })
    ));
    let back = r
        .dispatcher
        .submit(DevicePlan::new("arm").with_contiguous_axis(1, &[seg_t(-50.0, 0.0, 0.0, 1.0, 1.0)]))
        .expect("submit");
    r.time.run_until_idle();
    assert!(close(
        back.wait().expect("back in").position[1],
        255.000005,
        1e-5
    ));
}

#[test]
fn injected_fault_resolves_with_device_and_time() {
    let r = rig(&[("left", 2), ("right", 2)]);
    r.devices[0].inject_fault(InjectedFault {
        time: 0.7,
        axis: None,
        kind: InjectedKind::Drive,
        reason: "emergency stop pressed".into(),
    });
    let plan =
        |d: &str| DevicePlan::new(d).with_contiguous_axis(0, &[seg_t(100.0, 0.0, 0.0, 2.0, 1.0)]);
    let left = r.dispatcher.submit(plan("left")).expect("left");
    let right = r.dispatcher.submit(plan("right")).expect("right");
    r.time.run_until_idle();
    match left.wait() {
        Err(e @ MoveError::ControllerFault { .. }) => {
            let MoveError::ControllerFault {
                ref device,
                time,
                ref position,
                ref fault,
            } = e
            else {
                unreachable!()
            };
            assert_eq!(device, "left");
            assert_eq!(time, 0.7);
            assert!(close(position[0], 170.0, 1e-9));
            assert!(
                matches!(&fault.kind, FaultKind::Injected { kind: InjectedKind::Drive, reason } if reason == "emergency stop pressed")
            );
            let message = format!("{e}: {fault}");
            assert!(
                message.contains("left") && message.contains("0.7") && message.contains("drive"),
                "{message}"
            );
        }
        other => panic!("{other:?}"),
    }
    // x brakes from 100 mm/s at 2000 mm/s²: 0.05 s over 2.5 mm.
    r.time.advance_to(1.0);
    assert!(close(r.devices[0].position()[0], 172.5, 1e-9));
    // The other device is not affected.
    assert!(close(
        right.wait().expect("right ok").position[0],
        300.0,
        1e-9
    ));
}

/// A controller that refuses a segment in the middle of a move (issue 16, "rejected segment"): the
/// dispatcher feeds a queue of two, so the refusal comes on a refill while the device runs; the move
/// resolves once with the refusal, the device brakes from the instant the dispatcher saw it, and the
/// refusal is spent (the next move runs).
#[test]
fn a_segment_refused_in_the_middle_of_a_move_fails_the_move_and_brakes() {
    let r = rig(&[("arm", 2)]);
    r.devices[0].inject_rejection(InjectedRejection {
        time: 1.2,
        axis: Some(0),
        reason: "queue checksum".into(),
    });
    // Six segments of 0.5 s at 10 mm/s on x from 100: refills at 0.5, 1.0, 1.5 (refused), ….
    let segments = vec![seg_t(10.0, 0.0, 0.0, 0.5, 1.0); 6];
    let result = r
        .dispatcher
        .submit(DevicePlan::new("arm").with_contiguous_axis(0, &segments))
        .expect("submit");
    r.time.run_until_idle();
    match result.wait() {
        Err(MoveError::ControllerRejected { device, source }) => {
            assert_eq!(device, "arm");
            let text = source.to_string();
            assert!(
                text.contains("axis 0") && text.contains("queue checksum"),
                "{text}"
            );
        }
        other => panic!("{other:?}"),
    }
    // Resolved once: waiting again gives the same refusal.
    assert!(matches!(
        result.wait(),
        Err(MoveError::ControllerRejected { .. })
    ));
    // Refused at the refill of t = 1.5, at x = 100 + 10·1.5 = 115 and 10 mm/s; braking at x's
    // a_max 2000 mm/s² takes 10²/(2·2000) = 0.025 mm: at rest at 115.025.
    let log = r.devices[0].log();
    let cut = log
        .iter()
        .find(|e| e.axis == 0 && !e.completed && !e.braking)
        .expect("a segment cut at the refusal");
    assert!(close(cut.end_time, 1.5, 1e-9), "{cut:?}");
    assert!(close(r.devices[0].position()[0], 115.025, 1e-9));
    // The refusal is spent: the next move runs to its end.
    let back = r
        .dispatcher
        .submit(DevicePlan::new("arm").with_contiguous_axis(0, &[seg_t(-10.0, 0.0, 0.0, 1.0, 1.0)]))
        .expect("submit");
    r.time.run_until_idle();
    assert!(close(back.wait().expect("runs").position[0], 105.025, 1e-9));
}

/// A controller that refuses a segment appended by `extend` (the engine streams a device's motion
/// this way): `extend` returns `UpdateError::Controller` with the instant from which the device
/// brakes — the instant of the call, the `time` of the move's `Failed` event — so the caller can
/// model the braking at once instead of waiting for the event.
#[test]
fn a_refused_extension_reports_the_instant_the_device_brakes_from() {
    let r = rig(&[("arm", 4)]);
    let events = r.dispatcher.subscribe();
    r.devices[0].inject_rejection(InjectedRejection {
        time: 0.3,
        axis: Some(0),
        reason: "queue checksum".into(),
    });
    // One segment of 1 s at 100 mm/s on x from 100, then an extension at t = 0.5.
    let result = r
        .dispatcher
        .submit(DevicePlan::new("arm").with_contiguous_axis(0, &[seg_t(100.0, 0.0, 0.0, 1.0, 1.0)]))
        .expect("submit");
    r.time.advance_to(0.5);
    let more = gantry_dispatch::AxisPlan {
        axis: 0,
        segments: vec![gantry_dispatch::TimedSegment {
            start: 1.0,
            segment: seg_t(-10.0, 0.0, 0.0, 1.0, 1.0),
        }],
    };
    match r.dispatcher.extend(result.id(), vec![more]) {
        Err(gantry_dispatch::UpdateError::Controller {
            device,
            source,
            time,
        }) => {
            assert_eq!(device, "arm");
            assert!(source.to_string().contains("queue checksum"), "{source}");
            assert!(close(time, 0.5, 1e-12), "{time}");
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        result.wait(),
        Err(MoveError::ControllerRejected { .. })
    ));
    let failed: Vec<f64> = events
        .try_iter()
        .filter_map(|e| match e {
            DispatchEvent::Failed { time, .. } => Some(time),
            _ => None,
        })
        .collect();
    assert_eq!(failed.len(), 1, "{failed:?}");
    assert!(close(failed[0], 0.5, 1e-12));
    // At 0.5 s x is at 100 + 100·0.5 = 150 mm and 100 mm/s; braking at a_max 2000 mm/s² takes
    // 100²/(2·2000) = 2.5 mm: at rest at 152.5.
    r.time.run_until_idle();
    assert!(close(r.devices[0].position()[0], 152.5, 1e-9));
}

/// A slow drift that stays below the following-error limit (issue 16, "drift"): from t = 0.25 the x
/// axis runs off its command at 0.2 mm/s while the move runs. The move of 1 s at 100 mm/s from 100
/// ends at the commanded 200 plus 0.2 · 0.75 = 0.15 mm: the controller, the move's report and the
/// log say 200.15; the drift stops with the move, and the next move of +10 mm ends at 210.15.
#[test]
fn a_drift_below_the_following_error_limit_ends_with_the_move_and_is_reported() {
    let r = rig(&[("arm", 4)]);
    r.devices[0].inject_drift(gantry_dispatch::InjectedDrift {
        time: 0.25,
        axis: 0,
        rate: 0.2,
    });
    let plan = |v: f64, s: f64| {
        DevicePlan::new("arm").with_contiguous_axis(0, &[seg_t(v, 0.0, 0.0, s, 1.0)])
    };
    let first = r.dispatcher.submit(plan(100.0, 1.0)).expect("submit");
    r.time.advance_to(0.5);
    // 100 + 100·0.5 commanded, 0.2·0.25 drifted.
    assert!(close(r.devices[0].position()[0], 150.05, 1e-9));
    r.time.run_until_idle();
    let report = first
        .wait()
        .expect("below the limit the move ends normally");
    assert!(close(report.position[0], 200.15, 1e-9), "{report:?}");
    let log = r.devices[0].log();
    let last = log.iter().rfind(|e| e.axis == 0).expect("x ran");
    assert!(close(last.end_position, 200.15, 1e-9), "{last:?}");
    // The log's polynomials are what ran: at 0.5 s, 150.05.
    let at_half = log
        .iter()
        .find(|e| e.axis == 0 && e.start_time <= 0.5 && e.end_time >= 0.5)
        .expect("a piece over 0.5 s");
    let c = at_half.time_polynomial();
    let tau = 0.5 - at_half.start_time;
    assert!(close(
        c[0] + c[1] * tau + c[2] * tau * tau + c[3] * tau.powi(3),
        150.05,
        1e-9
    ));
    let second = r.dispatcher.submit(plan(10.0, 1.0)).expect("submit");
    r.time.run_until_idle();
    assert!(close(
        second.wait().expect("runs").position[0],
        210.15,
        1e-9
    ));
}

/// A drift that reaches the following-error limit: 1 mm/s from t = 0.25 against the default limit
/// of 0.5 mm crosses it at 0.75 s; the controller latches `FollowingError` there and brakes from
/// where x really is: 100 + 100·0.75 + 0.5 = 175.5 at 100 mm/s, 100²/(2·2000) = 2.5 mm of braking,
/// at rest at 178.
#[test]
fn a_drift_past_the_following_error_limit_latches_a_fault_and_brakes_from_the_real_position() {
    let r = rig(&[("arm", 4)]);
    assert_eq!(gantry_dispatch::DEFAULT_FOLLOWING_ERROR_LIMIT, 0.5);
    r.devices[0].inject_drift(gantry_dispatch::InjectedDrift {
        time: 0.25,
        axis: 0,
        rate: 1.0,
    });
    let result = r
        .dispatcher
        .submit(DevicePlan::new("arm").with_contiguous_axis(0, &[seg_t(100.0, 0.0, 0.0, 1.0, 1.0)]))
        .expect("submit");
    r.time.run_until_idle();
    match result.wait() {
        Err(MoveError::ControllerFault {
            time,
            position,
            fault,
            ..
        }) => {
            assert!(close(time, 0.75, 1e-9), "{time}");
            assert!(close(position[0], 175.5, 1e-9), "{position:?}");
            match fault.kind {
                FaultKind::FollowingError { error, limit, .. } => {
                    assert!(close(error, 0.5, 1e-12) && limit == 0.5);
                }
                other => panic!("{other:?}"),
            }
        }
        other => panic!("{other:?}"),
    }
    assert!(close(r.devices[0].position()[0], 178.0, 1e-9));
    // The log is continuous: from 100 at 0 s, 125 at 0.25 s (the drift begins), the segment cut at
    // 0.75 s at 175.5, the braking from there.
    let log = r.devices[0].log();
    let x: Vec<_> = log.iter().filter(|e| e.axis == 0).collect();
    assert_eq!(x.len(), 3, "{x:?}");
    assert!(close(x[0].start_position, 100.0, 1e-9) && close(x[0].end_position, 125.0, 1e-9));
    assert!(close(x[1].start_position, 125.0, 1e-9) && close(x[1].end_position, 175.5, 1e-9));
    assert!(close(x[1].end_time, 0.75, 1e-9) && !x[1].completed);
    let braking = r.devices[0]
        .log()
        .into_iter()
        .find(|e| e.axis == 0 && e.braking)
        .expect("braked");
    assert!(close(braking.start_position, 175.5, 1e-9) && close(braking.end_position, 178.0, 1e-9));
}
