//! Faults: the simulated controller signals Algorithm 1's error condition at the instant a limit
//! breaks (checked here against a literal stepping loop of Algorithm 1), brakes to rest from that
//! instant within `a_max`, the move resolves with a typed error naming device and time, and the
//! device is usable again once it is at rest.

use gantry_dispatch::{
    ControllerAxis, DeviceKinematics, DevicePlan, DispatchEvent, Dispatcher, FaultKind,
    InjectedFault, InjectedKind, InjectedRejection, InterpolationSegment, MotionController,
    MoveError, SimConfig, SimulatedController, VirtualClock,
};

use crate::common::{close, offset_after, rig, seg_t, Opaque};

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

/// A move of x from rest at 100 to rest at 200 in 2 s: accelerating at 100 mm/s² for 1 s
/// (p = 100 + 50·t², to 150 at 100 mm/s), then decelerating for 1 s (150 + 100·τ − 50·τ²).
fn accel_decel(distance_scale: f64) -> DevicePlan {
    let k = distance_scale;
    DevicePlan::new("arm").with_contiguous_axis(
        0,
        &[
            seg_t(0.0, 50.0 * k, 0.0, 1.0, 1.0),
            seg_t(100.0 * k, -50.0 * k, 0.0, 1.0, 1.0),
        ],
    )
}

/// Every logged piece of axis 0 meets the next in position and velocity, and none exceeds
/// `v_max` or `a_max` (what a checker of the executed motion asks of it).
fn assert_log_is_a_possible_motion(log: &[gantry_dispatch::ExecutedSegment]) {
    let x: Vec<_> = log.iter().filter(|e| e.axis == 0).collect();
    let at = |c: &[f64; 4], tau: f64| {
        [
            c[0] + c[1] * tau + c[2] * tau * tau + c[3] * tau.powi(3),
            c[1] + 2.0 * c[2] * tau + 3.0 * c[3] * tau * tau,
        ]
    };
    for w in x.windows(2) {
        let (c0, c1) = (w[0].time_polynomial(), w[1].time_polynomial());
        let end = at(&c0, w[0].end_time - w[0].start_time);
        let start = at(&c1, 0.0);
        assert!(close(end[0], start[0], 1e-9), "position jumps: {w:?}");
        assert!(close(end[1], start[1], 1e-9), "velocity jumps: {w:?}");
    }
    let limits = crate::common::xyz().axes[0].limits;
    for e in &x {
        let c = e.time_polynomial();
        let tau = e.end_time - e.start_time;
        for k in 0..=20 {
            let t = tau * f64::from(k) / 20.0;
            let v = c[1] + 2.0 * c[2] * t + 3.0 * c[3] * t * t;
            let a = 2.0 * c[2] + 6.0 * c[3] * t;
            assert!(v.abs() <= limits.v_max * (1.0 + 1e-9), "{e:?}");
            assert!(a.abs() <= limits.a_max * (1.0 + 1e-9), "{e:?}");
        }
    }
}

/// A drift that stays below the following-error limit (issue 16, "drift"): injected while the axis
/// rests at 100, it falls short of its command by 0.2 % of the commanded travel from there. The
/// move to 200 ends at 100 + 0.998·100 = 199.8: the controller, the move's report and the log say
/// so; at 0.5 s (commanded 112.5) it is at 100 + 0.998·12.5 = 112.475. The drift ends with the
/// move, so the next move of +10 mm ends at 209.8. What the log says ran is continuous in position
/// and velocity and within the limits.
#[test]
fn a_drift_below_the_following_error_limit_ends_with_the_move_and_is_reported() {
    let r = rig(&[("arm", 4)]);
    r.devices[0].inject_drift(gantry_dispatch::InjectedDrift {
        time: 0.0,
        axis: 0,
        fraction: 0.002,
    });
    let first = r.dispatcher.submit(accel_decel(1.0)).expect("submit");
    r.time.advance_to(0.5);
    assert!(close(r.devices[0].position()[0], 112.475, 1e-9));
    r.time.run_until_idle();
    let report = first
        .wait()
        .expect("below the limit the move ends normally");
    assert!(close(report.position[0], 199.8, 1e-9), "{report:?}");
    let log = r.devices[0].log();
    let last = log.iter().rfind(|e| e.axis == 0).expect("x ran");
    assert!(close(last.end_position, 199.8, 1e-9), "{last:?}");
    let at_half = log
        .iter()
        .find(|e| e.axis == 0 && e.start_time <= 0.5 && e.end_time >= 0.5)
        .expect("a piece over 0.5 s");
    let c = at_half.time_polynomial();
    let tau = 0.5 - at_half.start_time;
    assert!(close(
        c[0] + c[1] * tau + c[2] * tau * tau + c[3] * tau.powi(3),
        112.475,
        1e-9
    ));
    let second = r.dispatcher.submit(accel_decel(0.1)).expect("submit");
    r.time.run_until_idle();
    assert!(close(second.wait().expect("runs").position[0], 209.8, 1e-9));
    assert_log_is_a_possible_motion(&r.devices[0].log());
}

/// A drift injected while the axis moves begins where it next starts from rest: during the first
/// leg of two (100 → 200, then 200 → 210) it waits, and from 200 the axis falls short by 1 % of the
/// second leg's 10 mm: at rest at 209.9.
#[test]
fn a_drift_injected_while_the_axis_moves_begins_at_its_next_standstill() {
    let r = rig(&[("arm", 8)]);
    let plan = DevicePlan::new("arm").with_contiguous_axis(
        0,
        &[
            seg_t(0.0, 50.0, 0.0, 1.0, 1.0),
            seg_t(100.0, -50.0, 0.0, 1.0, 1.0),
            seg_t(0.0, 5.0, 0.0, 1.0, 1.0),
            seg_t(10.0, -5.0, 0.0, 1.0, 1.0),
        ],
    );
    let result = r.dispatcher.submit(plan).expect("submit");
    r.time.advance_to(0.5);
    r.devices[0].inject_drift(gantry_dispatch::InjectedDrift {
        time: 0.5,
        axis: 0,
        fraction: 0.01,
    });
    r.time.advance_to(1.9);
    // Still the first leg: no drift yet (commanded 150 + 90 − 40.5 = 199.5).
    assert!(close(r.devices[0].position()[0], 199.5, 1e-9));
    r.time.run_until_idle();
    assert!(close(result.wait().expect("runs").position[0], 209.9, 1e-9));
    assert_log_is_a_possible_motion(&r.devices[0].log());
}

/// A drift that reaches the following-error limit: 0.8 % of the travel from 100 reaches the default
/// limit of 0.5 mm after 62.5 mm of command, at 162.5 on the decelerating segment: 150 + 100·τ −
/// 50·τ² = 162.5 at τ = 1 − √0.75, where the command runs at 100·√0.75 mm/s. The controller
/// latches `FollowingError` there (error −0.5, x really at 162, the real speed it reports) and
/// brakes from there at its real speed, 0.992·100·√0.75 mm/s, at a_max 2000 mm/s²: (0.992²·7500)/4000 mm further.
#[test]
fn a_drift_past_the_following_error_limit_latches_a_fault_and_brakes_from_the_real_position() {
    let r = rig(&[("arm", 4)]);
    assert_eq!(gantry_dispatch::DEFAULT_FOLLOWING_ERROR_LIMIT, 0.5);
    r.devices[0].inject_drift(gantry_dispatch::InjectedDrift {
        time: 0.0,
        axis: 0,
        fraction: 0.008,
    });
    let result = r.dispatcher.submit(accel_decel(1.0)).expect("submit");
    r.time.run_until_idle();
    let latch = 2.0 - 0.75f64.sqrt();
    match result.wait() {
        Err(MoveError::ControllerFault {
            time,
            position,
            fault,
            ..
        }) => {
            assert!(close(time, latch, 1e-9), "{time}");
            assert!(close(position[0], 162.0, 1e-9), "{position:?}");
            match fault.kind {
                FaultKind::FollowingError {
                    error,
                    limit,
                    velocity,
                    ..
                } => {
                    assert!(close(error, -0.5, 1e-9) && limit == 0.5, "{error}");
                    // The real speed the braking starts from, as the doc comment derives it.
                    let real = 0.992 * 100.0 * 0.75f64.sqrt();
                    assert!(close(velocity, real, 1e-9), "{velocity} != {real}");
                }
                other => panic!("{other:?}"),
            }
        }
        other => panic!("{other:?}"),
    }
    let rest = 162.0 + 0.992 * 0.992 * 7500.0 / 4000.0;
    assert!(close(r.devices[0].position()[0], rest, 1e-9));
    let log = r.devices[0].log();
    let braking = log
        .iter()
        .find(|e| e.axis == 0 && e.braking)
        .expect("braked");
    assert!(close(braking.start_position, 162.0, 1e-9), "{braking:?}");
    assert!(close(braking.end_position, rest, 1e-9), "{braking:?}");
    assert_log_is_a_possible_motion(&log);
}

/// A simulated x axis alone at rest at 100 (range [0, 1000], `v_max` 400, `a_max` 2000), its
/// queue holding 4 segments.
fn lone_axis() -> (VirtualClock, SimulatedController) {
    let time = VirtualClock::new();
    let sim = SimulatedController::new(
        DeviceKinematics::new(vec![ControllerAxis::new("x", [0.0, 1000.0], 400.0, 2000.0)]),
        time.clock(),
        SimConfig {
            queue_capacity: 4,
            initial_position: Some(vec![100.0]),
            fault: None,
        },
    )
    .expect("sim");
    (time, sim)
}

/// [`lone_axis`] started at 0 on one queued segment: 0.2 s at 1000 mm/s² from rest, to 200 mm/s at
/// 120 mm.
fn accelerating_for_a_fifth_of_a_second() -> (VirtualClock, SimulatedController) {
    let (time, mut sim) = lone_axis();
    sim.queue(0, seg_t(0.0, 500.0, 0.0, 0.2, 100.0))
        .expect("queue");
    sim.start(0.0).expect("start");
    (time, sim)
}

/// A queue that runs dry while the axis moves (the dispatcher fell behind its refills: on a
/// starved real-time machine in the 16-client server test the simulated controller jumped from
/// 350 mm/s to rest and started the next segment 2.8 ms late, a motion no drive can make). The
/// axis accelerates at 1000 mm/s² for 0.2 s, to 200 mm/s at 120 mm, and nothing follows: it faults
/// at 0.2 s and brakes at its `a_max` of 2000 mm/s², 0.1 s and 200²/(2·2000) = 10 mm, to rest at
/// 130 mm; the accelerating segment ran whole.
#[test]
fn a_queue_that_runs_dry_while_moving_faults_and_brakes_from_where_it_ran_dry() {
    let (time, mut sim) = accelerating_for_a_fifth_of_a_second();
    time.advance_to(0.25);
    let status = sim.status();
    let fault = status.fault.clone().expect("a fault");
    assert!(
        matches!(fault.kind, FaultKind::QueueUnderrun { velocity } if close(velocity, 200.0, 1e-9)),
        "{fault:?}"
    );
    assert_eq!((fault.time, fault.axis), (0.2, Some(0)));
    assert!(close(status.position[0], 127.5, 1e-9), "{status:?}"); // 120 + 200·0.05 − 1000·0.05²
    time.advance_to(0.5);
    assert!(close(sim.status().position[0], 130.0, 1e-9));
    let log = sim.log();
    assert_eq!(log.len(), 2, "{log:?}");
    assert!(log[0].completed && !log[0].braking);
    assert_eq!((log[0].start_time, log[0].end_time), (0.0, 0.2));
    assert!(close(log[0].end_position, 120.0, 1e-9));
    assert!(log[1].braking);
    assert!(close(log[1].start_time, 0.2, 1e-12) && close(log[1].end_time, 0.3, 1e-12));
    assert!(close(log[1].start_position, 120.0, 1e-9) && close(log[1].end_position, 130.0, 1e-9));
    // Faulted: what comes now is refused.
    assert!(sim.queue(0, seg_t(0.0, 0.0, 0.0, 0.1, 100.0)).is_err());
}

/// The same segment followed in time — queued at the very instant the first ends, as a
/// dispatcher on a virtual clock does — runs on without a fault: 0.2 s more braking at
/// 1000 mm/s² ends at rest at 120 + 200·0.2 − 500·0.2² = 140 mm.
#[test]
fn a_segment_queued_as_the_last_one_ends_runs_on_without_a_fault() {
    let (time, mut sim) = accelerating_for_a_fifth_of_a_second();
    time.advance_to(0.2);
    sim.queue(0, seg_t(200.0, -500.0, 0.0, 0.2, 100.0))
        .expect("queue in time");
    time.advance_to(1.0);
    let status = sim.status();
    assert!(status.fault.is_none(), "{status:?}");
    assert!(close(status.position[0], 140.0, 1e-9));
    assert!(sim.log().iter().all(|e| e.completed && !e.braking));
}

/// A queue that ran dry at rest before its route ended: the next segment, queued 0.1 s after the
/// last ended, would begin late, off the timing the rest of the deck was planned against. The
/// device faults when it comes (velocity 0) and runs nothing of it: it stays at 120 + 20 = 140.
#[test]
fn a_segment_queued_after_its_queue_ran_dry_at_rest_is_refused_with_a_fault() {
    let (time, mut sim) = lone_axis();
    sim.queue(0, seg_t(0.0, 500.0, 0.0, 0.2, 100.0))
        .expect("queue");
    sim.queue(0, seg_t(200.0, -500.0, 0.0, 0.2, 100.0))
        .expect("queue");
    sim.start(0.0).expect("start");
    time.advance_to(0.5);
    assert!(
        sim.status().fault.is_none(),
        "at rest, nothing is wrong yet"
    );
    let refused = sim.queue(0, seg_t(0.0, 500.0, 0.0, 0.2, 100.0));
    let Err(gantry_dispatch::ControllerError::Faulted { fault }) = refused else {
        panic!("{refused:?}");
    };
    assert!(matches!(fault.kind, FaultKind::QueueUnderrun { velocity } if velocity == 0.0));
    assert_eq!((fault.time, fault.axis), (0.5, Some(0)));
    time.advance_to(1.0);
    assert!(close(sim.status().position[0], 140.0, 1e-9));
    // A new route (stop, then start) is no late segment.
    let _ = sim.stop();
}

/// End to end: a dispatcher that polls a controller without event times every 100 ms, one
/// segment per axis, falls behind a move that needs a refill at 0.25 s (the kind of a starved
/// worker on a real-time clock). x accelerates at 400 mm/s² from 0 for 0.25 s, to 100 mm/s at
/// 12.5 mm, then should brake over 0.25 s; the queue runs dry at 0.25 s, so the device faults
/// there and brakes at its `a_max` of 2000 mm/s²: 0.05 s and 100²/(2·2000) = 2.5 mm, to rest at
/// 15 mm. The move fails with the fault, and what ran is a possible motion.
#[test]
fn a_move_whose_queue_runs_dry_fails_with_the_underrun_and_what_ran_is_possible() {
    let time = VirtualClock::new();
    let dispatcher = Dispatcher::with_config(
        time.clock(),
        gantry_dispatch::DispatcherConfig {
            poll_interval: std::time::Duration::from_millis(100),
        },
    )
    .expect("dispatcher");
    let sim = SimulatedController::new(crate::common::xyz(), time.clock(), SimConfig::default())
        .expect("sim");
    dispatcher
        .add_device("arm", Opaque(sim.clone()))
        .expect("add");
    let segments = [
        seg_t(0.0, 200.0, 0.0, 0.25, 1.0),
        seg_t(100.0, -200.0, 0.0, 0.25, 1.0),
    ];
    let result = dispatcher
        .submit(DevicePlan::new("arm").with_contiguous_axis(0, &segments))
        .expect("submit");
    time.run_until_idle();
    let Err(MoveError::ControllerFault { time: t, fault, .. }) = result.wait() else {
        panic!("the move should fail with the underrun");
    };
    assert_eq!((t, fault.axis), (0.25, Some(0)));
    assert!(
        matches!(fault.kind, FaultKind::QueueUnderrun { velocity } if close(velocity, 100.0, 1e-9)),
        "{fault:?}"
    );
    assert!(close(sim.position()[0], 15.0, 1e-9), "{:?}", sim.position());
    let log = sim.log();
    assert_log_is_a_possible_motion(&log);
    let last = log.iter().rfind(|e| e.axis == 0).expect("logged");
    assert!(last.braking && close(last.end_time, 0.3, 1e-12), "{last:?}");
}
