//! Exact starts (`Start::Exactly`): a group is handed to its controllers as soon as its devices
//! are free and moves off exactly at its instant — or fails as a whole with `MissedStart`, never
//! starting late.

use std::time::Duration;

use gantry_dispatch::{
    Clock, DevicePlan, DispatchEvent, DispatchState, Dispatcher, DryQueue, FailCause,
    InterpolationSegment, MotionController, MoveError, MoveOrder, SimConfig, SimulatedController,
    Start, UpdateError, VirtualClock,
};

use crate::common::{close, is_hold, rig, seg_t, xyz};

fn cruise(device: &str, v: f64, seconds: f64) -> MoveOrder {
    DevicePlan::new(device)
        .with_contiguous_axis(0, &[seg_t(v, 0.0, 0.0, seconds, 1.0)])
        .into()
}

#[test]
fn exact_start_is_launched_ahead_and_moves_off_at_the_instant() {
    let r = rig(&[("arm", 2)]);
    let events = r.dispatcher.subscribe();
    let group = r
        .dispatcher
        .submit_group(vec![cruise("arm", 50.0, 1.0)], Start::Exactly(2.0))
        .expect("group");
    let m = &group[0];
    // Launched at once: the controller holds its first segments, nothing moves yet.
    let mut probe = r.devices[0].clone();
    assert_eq!(probe.status().unfinished[0], 1);
    assert_eq!(m.status().state, DispatchState::Waiting);
    assert!(matches!(m.pause(), Err(UpdateError::NotStarted { .. })));
    r.time.advance_to(1.0);
    assert_eq!(m.status().state, DispatchState::Waiting);
    assert_eq!(r.devices[0].position(), vec![100.0, 50.0, 20.0]);
    r.time.advance_to(2.5);
    assert_eq!(m.status().state, DispatchState::Running);
    assert!(close(m.status().time_done, 0.5, 1e-12));
    r.time.run_until_idle();
    let report = m.wait().expect("ok");
    assert_eq!(report.started, 2.0);
    assert!(close(report.finished, 3.0, 1e-12));
    assert!(close(report.position[0], 150.0, 1e-9));
    let first = r.devices[0]
        .log()
        .into_iter()
        .find(|e| !is_hold(&e.segment))
        .expect("moved");
    assert_eq!(first.start_time, 2.0);
    // Events stay in time order: Started is sent when the clock reaches the start.
    let got: Vec<DispatchEvent> = events.try_iter().collect();
    let times: Vec<(&str, f64)> = got
        .iter()
        .map(|e| match e {
            DispatchEvent::Submitted { time, .. } => ("submitted", *time),
            DispatchEvent::Started { time, .. } => ("started", *time),
            DispatchEvent::SegmentDone { time, .. } => ("segment", *time),
            DispatchEvent::Finished { time, .. } => ("finished", *time),
            _ => ("other", f64::NAN),
        })
        .collect();
    assert_eq!(
        times,
        [
            ("submitted", 0.0),
            ("started", 2.0),
            ("segment", 3.0),
            ("finished", 3.0)
        ]
    );
}

#[test]
fn exact_start_when_the_previous_move_ends_at_that_instant() {
    let r = rig(&[("a", 2), ("b", 2)]);
    let busy = r.dispatcher.submit(cruise("a", 10.0, 1.5)).expect("busy");
    let group = r
        .dispatcher
        .submit_group(
            vec![cruise("a", -20.0, 1.0), cruise("b", 20.0, 1.0)],
            Start::Exactly(1.5),
        )
        .expect("group");
    // b is free and launched at once; a only when its move ends at 1.5, still in time.
    r.time.run_until_idle();
    assert_eq!(busy.wait().expect("busy").finished, 1.5);
    for m in &group {
        let report = m.wait().expect("member");
        assert_eq!(report.started, 1.5, "{}", report.device);
        assert!(close(report.finished, 2.5, 1e-12));
    }
    assert!(close(
        group[0].wait().expect("a").position[0],
        100.0 + 15.0 - 20.0,
        1e-9
    ));
}

#[test]
fn exact_start_missed_when_a_device_is_freed_too_late() {
    let r = rig(&[("a", 2), ("b", 2)]);
    let events = r.dispatcher.subscribe();
    let busy = r.dispatcher.submit(cruise("a", 10.0, 2.0)).expect("busy");
    let group = r
        .dispatcher
        .submit_group(
            vec![cruise("a", -20.0, 1.0), cruise("b", 20.0, 1.0)],
            Start::Exactly(1.5),
        )
        .expect("group");
    r.time.run_until_idle();
    assert!(busy.wait().is_ok());
    for (m, device) in group.iter().zip(["a", "b"]) {
        match m.wait() {
            Err(MoveError::MissedStart {
                device: d,
                start,
                now,
            }) => {
                assert_eq!(d, device);
                assert_eq!(start, 1.5);
                assert_eq!(now, 2.0);
            }
            other => panic!("{device}: {other:?}"),
        }
    }
    // No device of the group moved.
    assert!(r.devices[1].log().is_empty());
    assert!(close(r.devices[0].position()[0], 120.0, 1e-9));
    let missed = events
        .try_iter()
        .filter(|e| {
            matches!(e, DispatchEvent::Failed { time, cause: FailCause::MissedStart { start, now }, .. }
                if *time == 2.0 && *start == 1.5 && *now == 2.0)
        })
        .count();
    assert_eq!(missed, 2);
}

#[test]
fn exact_start_missed_when_a_device_brakes_past_it() {
    let r = rig(&[("arm", 2)]);
    let first = r
        .dispatcher
        .submit(cruise("arm", 100.0, 3.0))
        .expect("first");
    r.time.advance_to(1.0);
    first.abort().expect("abort");
    // 100 mm/s at 2000 mm/s²: at rest at 1.05 s, 2.5 mm on.
    let rest_at = 1.0 + 100.0 / 2000.0;
    let early = r
        .dispatcher
        .submit_group(vec![cruise("arm", -10.0, 1.0)], Start::Exactly(1.04))
        .expect("early");
    assert!(matches!(
        early[0].try_outcome(),
        Some(Err(MoveError::MissedStart { start, now, .. })) if start == 1.04 && now == 1.0
    ));
    let on_time = r
        .dispatcher
        .submit_group(vec![cruise("arm", -10.0, 1.0)], Start::Exactly(rest_at))
        .expect("on time");
    r.time.run_until_idle();
    let report = on_time[0].wait().expect("starts as the braking ends");
    assert_eq!(report.started, rest_at);
    assert!(close(report.position[0], 202.5 - 10.0, 1e-9));
    let moved = r.devices[0]
        .log()
        .into_iter()
        .filter(|e| e.axis == 0 && !e.braking)
        .nth(1)
        .expect("second move");
    assert_eq!(moved.start_time, rest_at);
    assert!(close(moved.start_position, 202.5, 1e-9));
}

#[test]
fn exact_start_a_few_ulps_before_the_braking_end_is_on_time_a_microsecond_is_not() {
    // A planner models the same braking as the controller along another path of floating-point
    // arithmetic (soak seed 2, case 658: 8.9e-14 s apart); an exact start at its end is on time.
    let brake = |start: f64| {
        let r = rig(&[("arm", 2)]);
        let first = r
            .dispatcher
            .submit(cruise("arm", 100.0, 3.0))
            .expect("first");
        r.time.advance_to(1.0);
        first.abort().expect("abort");
        // 100 mm/s at 2000 mm/s²: at rest at 1.05 s.
        let group = r
            .dispatcher
            .submit_group(vec![cruise("arm", -10.0, 1.0)], Start::Exactly(start))
            .expect("group");
        r.time.run_until_idle();
        group[0].wait()
    };
    let rest_at = 1.0 + 100.0 / 2000.0;
    let ulps_before = rest_at - 4.0 * f64::EPSILON * rest_at;
    assert!(ulps_before < rest_at);
    let report = brake(ulps_before).expect("a few ulps before the braking end is on time");
    assert_eq!(report.started, ulps_before);
    assert!(matches!(
        brake(rest_at - 1e-6),
        Err(MoveError::MissedStart { .. })
    ));
}

#[test]
fn exact_start_in_the_past_is_missed_within_a_nanosecond_it_is_not() {
    let r = rig(&[("arm", 2)]);
    r.time.advance_to(1.0);
    let late = r
        .dispatcher
        .submit_group(vec![cruise("arm", 10.0, 1.0)], Start::Exactly(0.5))
        .expect("late");
    assert!(matches!(
        late[0].try_outcome(),
        Some(Err(MoveError::MissedStart { start, now, .. })) if start == 0.5 && now == 1.0
    ));
    assert!(r.devices[0].log().is_empty());
    let t = 1.0 - 5e-10;
    let just = r
        .dispatcher
        .submit_group(vec![cruise("arm", 10.0, 1.0)], Start::Exactly(t))
        .expect("just");
    r.time.run_until_idle();
    assert_eq!(just[0].wait().expect("ok").started, t);
}

#[test]
fn abort_before_an_exact_start_leaves_the_device_untouched() {
    let r = rig(&[("arm", 2)]);
    let events = r.dispatcher.subscribe();
    let group = r
        .dispatcher
        .submit_group(vec![cruise("arm", 10.0, 1.0)], Start::Exactly(2.0))
        .expect("group");
    r.time.advance_to(1.0);
    group[0].abort().expect("abort");
    assert!(matches!(
        group[0].try_outcome(),
        Some(Err(MoveError::Aborted { time, .. })) if time == 1.0
    ));
    r.time.advance_to(3.0);
    assert!(r.devices[0].log().is_empty());
    assert_eq!(r.devices[0].position(), vec![100.0, 50.0, 20.0]);
    let got: Vec<_> = events.try_iter().collect();
    assert!(!got
        .iter()
        .any(|e| matches!(e, DispatchEvent::Started { .. })));
    assert!(got.iter().any(|e| matches!(
        e,
        DispatchEvent::Failed {
            cause: FailCause::Aborted,
            ..
        }
    )));
    // The device is free again at once.
    let next = r.dispatcher.submit(cruise("arm", 10.0, 1.0)).expect("next");
    r.time.run_until_idle();
    assert_eq!(next.wait().expect("ok").started, 3.0);
}

#[test]
fn exact_start_on_a_real_time_clock_is_kept() {
    // 10x real time: the start lies 200 ms of wall time ahead (room for a busy machine); the
    // dispatcher's wake-up latency does not matter because the controller was started with the
    // instant itself.
    let clock = Clock::scaled(10.0).expect("clock");
    let dispatcher = Dispatcher::new(clock.clone()).expect("dispatcher");
    let sim = SimulatedController::new(
        xyz(),
        clock.clone(),
        SimConfig {
            queue_capacity: 2,
            initial_position: Some(vec![100.0, 50.0, 20.0]),
            fault: None,
        },
    )
    .expect("sim");
    sim.set_dry_queue(DryQueue::Wait); // idealized: its segments end at speed
    dispatcher.add_device("arm", sim.clone()).expect("add");
    let t = clock.now() + 2.0;
    let group = dispatcher
        .submit_group(vec![cruise("arm", 40.0, 0.25)], Start::Exactly(t))
        .expect("group");
    let report = group[0]
        .wait_timeout(Duration::from_secs(10))
        .expect("resolved")
        .expect("ok");
    assert_eq!(report.started, t);
    let first = sim.log().into_iter().find(|e| e.axis == 0).expect("moved");
    assert_eq!(first.start_time, t);
    assert!(close(report.position[0], 110.0, 1e-9));
}

/// A move launched ahead of its exact start, cut back to nothing at that start and extended before
/// it: the appended segments run from the start instant on, as planned — not from the moment they
/// were queued (the simulator scheduled segments queued into an empty queue of a started device
/// from the present, even while its start instant was still ahead).
#[test]
fn a_move_launched_ahead_cut_and_extended_keeps_its_start_instant() {
    use gantry_dispatch::{AxisPlan, TimedSegment};
    let time = VirtualClock::new();
    let dispatcher = Dispatcher::new(time.clock()).unwrap();
    let sim = SimulatedController::new(
        gantry_dispatch::DeviceKinematics::new(vec![gantry_dispatch::ControllerAxis::new(
            "x",
            [0.0, 1000.0],
            500.0,
            2000.0,
        )]),
        time.clock(),
        SimConfig {
            queue_capacity: 16,
            initial_position: Some(vec![100.0]),
            fault: None,
        },
    )
    .unwrap();
    dispatcher.add_device("arm", sim.clone()).unwrap();
    let cruise = |v: f64| InterpolationSegment {
        b: v,
        c: 0.0,
        d: 0.0,
        domain_end: 0.5,
        step_width: 1.0,
    };
    // Exactly at t = 1: 0.5 s at 100 mm/s. At t = 0.2 it is cut back to nothing at its start, then
    // extended with 0.5 s at −100 mm/s beginning 0.5 s into the route: 100 → 50 over 1.5 .. 2.0.
    let plan = DevicePlan::new("arm").with_contiguous_axis(0, &[cruise(100.0)]);
    let m = dispatcher
        .submit_group(vec![plan.into()], Start::Exactly(1.0))
        .unwrap()
        .remove(0);
    time.advance_to(0.2);
    m.truncate(1.0).unwrap();
    m.extend(vec![AxisPlan {
        axis: 0,
        segments: vec![TimedSegment {
            start: 0.5,
            segment: cruise(-100.0),
        }],
    }])
    .unwrap();
    time.run_until_idle();
    m.wait().unwrap();
    let moving: Vec<_> = sim
        .log()
        .into_iter()
        .filter(|e| e.segment.b != 0.0)
        .collect();
    assert_eq!(moving.len(), 1, "{moving:?}");
    assert!((moving[0].start_time - 1.5).abs() < 1e-9, "{:?}", moving[0]);
    assert!(
        (moving[0].end_position - 50.0).abs() < 1e-9,
        "{:?}",
        moving[0]
    );
}
