//! Move updates of §3.1.14: abort (brake to rest), pause (brake, keep the target), continue
//! (replan from the rest position once the device is at rest), and the engine's interrupt.
//! Each move resolves once. Braking distances are worked out by hand in each test: a single
//! moving axis at speed v with limit a brakes for v/a seconds over v²/(2a).

use std::sync::{Arc, Mutex};

use gantry_dispatch::{
    AxisPlan, DevicePlan, DispatchEvent, DispatchState, FailCause, MoveError, MoveOrder,
    ReplanRequest, UpdateError,
};

use crate::common::{close, end_offset, is_hold, offset_after, rig, seg_t, trapezoid};

fn cruise(v: f64, seconds: f64) -> DevicePlan {
    DevicePlan::new("arm").with_contiguous_axis(0, &[seg_t(v, 0.0, 0.0, seconds, 1.0)])
}

fn terminal_events(events: &[DispatchEvent]) -> usize {
    events
        .iter()
        .filter(|e| {
            matches!(
                e,
                DispatchEvent::Finished { .. }
                    | DispatchEvent::Failed { .. }
                    | DispatchEvent::Faulted { .. }
            )
        })
        .count()
}

#[test]
fn abort_brakes_to_rest_and_resolves_once() {
    let r = rig(&[("arm", 2)]);
    let events = r.dispatcher.subscribe();
    let result = r.dispatcher.submit(cruise(100.0, 3.0)).expect("submit");
    r.time.advance_to(1.25);
    result.abort().expect("abort");
    // x at 100 mm/s with a_max 2000 mm/s²: 0.05 s of braking over 2.5 mm.
    let stop = 100.0 + 100.0 * 1.25;
    let rest = stop + 2.5;
    match result.try_outcome() {
        Some(Err(MoveError::Aborted {
            device,
            time,
            position,
        })) => {
            assert_eq!(device, "arm");
            assert_eq!(time, 1.25);
            assert!(close(position[0], stop, 1e-9));
        }
        other => panic!("expected aborted, got {other:?}"),
    }
    // Half-way through the braking: 100·0.025 − 1000·0.025² = 1.875 mm on.
    r.time.advance_to(1.275);
    assert!(close(r.devices[0].position()[0], stop + 1.875, 1e-9));
    r.time.advance_to(5.0);
    assert!(
        close(r.devices[0].position()[0], rest, 1e-9),
        "device stays where it came to rest"
    );
    assert!(matches!(result.abort(), Err(UpdateError::Finished { .. })));
    assert!(matches!(result.pause(), Err(UpdateError::Finished { .. })));
    assert!(matches!(result.wait(), Err(MoveError::Aborted { .. })));
    let log = r.devices[0].log();
    let cut = log
        .iter()
        .find(|e| e.axis == 0 && !e.braking)
        .expect("cruise");
    assert!(!cut.completed);
    assert_eq!(cut.end_time, 1.25);
    let brake = log.last().expect("log");
    assert!(brake.braking && brake.completed && brake.axis == 0);
    assert_eq!(brake.start_time, 1.25);
    assert!(close(brake.end_time, 1.3, 1e-12));
    assert!(close(brake.end_position, rest, 1e-9));
    // y and z only held: they were cut, and do not brake.
    assert_eq!(log.iter().filter(|e| e.braking).count(), 1);
    let got: Vec<_> = events.try_iter().collect();
    assert_eq!(terminal_events(&got), 1, "{got:?}");
    assert!(got.iter().any(|e| matches!(
        e,
        DispatchEvent::Failed { time, cause: FailCause::Aborted, .. } if *time == 1.25
    )));
    // The device is free again.
    let next = r.dispatcher.submit(cruise(-10.0, 1.0)).expect("next");
    r.time.run_until_idle();
    assert!(close(
        next.wait().expect("ok").position[0],
        rest - 10.0,
        1e-9
    ));
}

#[test]
fn a_move_for_a_braking_device_starts_once_it_is_at_rest() {
    let r = rig(&[("arm", 2)]);
    let first = r.dispatcher.submit(cruise(100.0, 3.0)).expect("first");
    r.time.advance_to(1.0);
    let next = r.dispatcher.submit(cruise(-20.0, 1.0)).expect("next");
    first.abort().expect("abort");
    // Braking from 100 mm/s lasts 0.05 s; the next move waits for it, then starts.
    r.time.advance_to(1.04);
    assert_eq!(next.status().state, DispatchState::Waiting);
    r.time.run_until_idle();
    let report = next.wait().expect("ok");
    assert!(close(report.started, 1.05, 1e-12), "{}", report.started);
    assert!(close(report.finished, 2.05, 1e-12));
    assert!(close(report.position[0], 200.0 + 2.5 - 20.0, 1e-9));
}

#[test]
fn abort_of_a_waiting_move_resolves_without_moving() {
    let r = rig(&[("arm", 2)]);
    let first = r.dispatcher.submit(cruise(100.0, 1.0)).expect("first");
    let second = r.dispatcher.submit(cruise(-100.0, 1.0)).expect("second");
    second.abort().expect("abort waiting");
    assert!(matches!(
        second.try_outcome(),
        Some(Err(MoveError::Aborted { .. }))
    ));
    r.time.run_until_idle();
    assert!(close(first.wait().expect("ok").position[0], 200.0, 1e-9));
    let log = r.devices[0].log();
    assert_eq!(log.iter().filter(|e| e.axis == 0).count(), 1);
    assert!(log
        .iter()
        .filter(|e| e.axis != 0)
        .all(|e| is_hold(&e.segment)));
}

/// A replanner that plans a rest-to-rest trapezoid on x from wherever it is asked to `target`,
/// and records the requests.
fn to_target(target: f64, seen: Arc<Mutex<Vec<ReplanRequest>>>) -> MoveOrder {
    let initial = trapezoid(target - 100.0, 100.0, 400.0, 1.0);
    MoveOrder::new(DevicePlan::new("arm").with_contiguous_axis(0, &initial)).with_replanner(
        move |req: &ReplanRequest| {
            seen.lock().map_err(|e| e.to_string())?.push(req.clone());
            let rest = trapezoid(target - req.position[0], 100.0, 400.0, 1.0);
            Ok(DevicePlan::new("arm").with_contiguous_axis(0, &rest).axes)
        },
    )
}

#[test]
fn pause_brakes_then_resume_replans_from_the_rest_position() {
    let r = rig(&[("arm", 2)]);
    let events = r.dispatcher.subscribe();
    let seen = Arc::new(Mutex::new(Vec::new()));
    let result = r
        .dispatcher
        .submit(to_target(400.0, Arc::clone(&seen)))
        .expect("submit");
    let plan = trapezoid(300.0, 100.0, 400.0, 1.0);
    // Closed-form position at 1.0 s: 0.25 s of acceleration (12.5 mm), then 0.75 s at 100 mm/s.
    let stop = 100.0 + 0.5 * 400.0 * 0.25 * 0.25 + 100.0 * 0.75;
    // Braking from 100 mm/s at x's 2000 mm/s²: 0.05 s over 2.5 mm.
    let rest = stop + 2.5;
    assert!(close(plan[0].domain_end, 0.25, 1e-12));
    r.time.advance_to(1.0);
    result.pause().expect("pause");
    result.pause().expect("pausing twice is harmless");
    let s = result.status();
    assert_eq!(s.state, DispatchState::Paused);
    assert!(close(s.position[0], stop, 1e-9));
    assert!(close(s.time_done, 1.0, 1e-12));
    // Resuming while the device still brakes is refused with the instant it will be at rest.
    r.time.advance_to(1.02);
    match result.resume() {
        Err(UpdateError::Braking { device, until }) => {
            assert_eq!(device, "arm");
            assert!(close(until, 1.05, 1e-12), "{until}");
        }
        other => panic!("expected braking, got {other:?}"),
    }
    assert!(
        seen.lock().expect("seen").is_empty(),
        "no replan while braking"
    );
    // The device holds at its rest position while paused, however long.
    r.time.advance_to(3.0);
    assert!(close(
        r.dispatcher.position("arm").expect("pos")[0],
        rest,
        1e-9
    ));
    assert!(
        result.try_outcome().is_none(),
        "a paused move is not resolved"
    );
    assert!(matches!(result.resume(), Ok(())));
    {
        let seen = seen.lock().expect("seen");
        assert_eq!(seen.len(), 1);
        assert!(close(seen[0].position[0], rest, 1e-9));
        assert_eq!(seen[0].paused_at, 1.0);
        assert_eq!(seen[0].now, 3.0);
    }
    assert!(matches!(
        result.resume(),
        Err(UpdateError::NotPaused { .. })
    ));
    r.time.run_until_idle();
    let report = result.wait().expect("reaches the old target");
    assert!(close(report.position[0], 400.0, 1e-9));
    assert_eq!(report.started, 0.0);
    // The new route started at the resume instant from the rest position.
    let log = r.devices[0].log();
    let after: Vec<_> = log.iter().filter(|e| e.start_time >= 3.0).collect();
    assert_eq!(after[0].start_time, 3.0);
    assert!(close(after[0].start_position, rest, 1e-9));
    let route = trapezoid(400.0 - rest, 100.0, 400.0, 1.0);
    let route_time: f64 = route.iter().map(|s| s.domain_end / s.step_width).sum();
    assert!(close(report.finished, 3.0 + route_time, 1e-9));
    let travelled: f64 = route.iter().map(end_offset).sum();
    assert!(close(rest + travelled, 400.0, 1e-9));
    let kinds: Vec<&str> = events
        .try_iter()
        .filter_map(|e| match e {
            DispatchEvent::Submitted { .. } => Some("submitted"),
            DispatchEvent::Started { .. } => Some("started"),
            DispatchEvent::Paused { time: 1.0, .. } => Some("paused"),
            DispatchEvent::Resumed { time: 3.0, .. } => Some("resumed"),
            DispatchEvent::Finished { .. } => Some("finished"),
            DispatchEvent::SegmentDone { .. } => None,
            _ => Some("other"),
        })
        .collect();
    assert_eq!(
        kinds,
        ["submitted", "started", "paused", "resumed", "finished"]
    );
}

#[test]
fn resume_errors_are_typed() {
    let r = rig(&[("arm", 2)]);
    // No replanner.
    let plain = r.dispatcher.submit(cruise(50.0, 2.0)).expect("submit");
    assert!(matches!(plain.resume(), Err(UpdateError::NotPaused { .. })));
    r.time.advance_to(0.5);
    plain.pause().expect("pause");
    assert!(matches!(
        plain.resume(),
        Err(UpdateError::NoReplanner { .. })
    ));
    assert!(
        plain.try_outcome().is_none(),
        "still paused and resumable by abort"
    );
    plain.abort().expect("abort");

    // A replanner that finds no route.
    let failing = MoveOrder::new(cruise(50.0, 2.0))
        .with_replanner(|_: &ReplanRequest| Err("target now inside an obstacle".to_string()));
    let result = r.dispatcher.submit(failing).expect("submit");
    r.time.advance(std::time::Duration::from_millis(500));
    result.pause().expect("pause");
    // 50 mm/s brakes in 0.025 s.
    r.time.advance(std::time::Duration::from_millis(100));
    match result.resume() {
        Err(UpdateError::ReplanFailed { reason, .. }) => {
            assert_eq!(reason, "target now inside an obstacle")
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        result.try_outcome(),
        Some(Err(MoveError::ReplanFailed { reason, .. })) if reason == "target now inside an obstacle"
    ));

    // A replanner that returns garbage (NaN) is a failed replan, not a panic.
    let garbage = MoveOrder::new(cruise(50.0, 2.0)).with_replanner(|_: &ReplanRequest| {
        Ok(vec![AxisPlan {
            axis: 0,
            segments: vec![gantry_dispatch::TimedSegment {
                start: 0.0,
                segment: seg_t(f64::NAN, 0.0, 0.0, 1.0, 1.0),
            }],
        }])
    });
    let result = r.dispatcher.submit(garbage).expect("submit");
    r.time.advance(std::time::Duration::from_millis(500));
    result.pause().expect("pause");
    r.time.advance(std::time::Duration::from_millis(100));
    assert!(matches!(
        result.resume(),
        Err(UpdateError::ReplanFailed { .. })
    ));
    assert!(matches!(result.wait(), Err(MoveError::ReplanFailed { .. })));

    // Pausing a move that waits for its device is refused; aborting it is not.
    let running = r.dispatcher.submit(cruise(10.0, 1.0)).expect("running");
    let waiting = r.dispatcher.submit(cruise(10.0, 1.0)).expect("waiting");
    assert!(matches!(
        waiting.pause(),
        Err(UpdateError::NotStarted { .. })
    ));
    r.time.run_until_idle();
    assert!(running.wait().is_ok() && waiting.wait().is_ok());
}

#[test]
fn empty_replan_means_already_at_target() {
    let r = rig(&[("arm", 2)]);
    let order =
        MoveOrder::new(cruise(50.0, 2.0)).with_replanner(|_: &ReplanRequest| Ok(Vec::new()));
    let result = r.dispatcher.submit(order).expect("submit");
    r.time.advance_to(1.0);
    result.pause().expect("pause");
    // From 50 mm/s: 0.025 s of braking over 50² / 4000 = 0.625 mm.
    r.time.advance_to(1.1);
    result.resume().expect("resume");
    let report = result
        .wait_timeout(std::time::Duration::ZERO)
        .expect("resolved")
        .expect("ok");
    assert!(close(report.position[0], 150.625, 1e-9));
}

#[test]
fn engine_interrupt_resolves_with_its_reason() {
    let r = rig(&[("arm", 2)]);
    let events = r.dispatcher.subscribe();
    let result = r.dispatcher.submit(cruise(100.0, 2.0)).expect("submit");
    r.time.advance_to(0.4);
    let braking_from = r
        .dispatcher
        .interrupt(result.id(), "tip rack moved into the path")
        .expect("interrupt");
    assert_eq!(braking_from, 0.4);
    assert!(events.try_iter().any(|e| matches!(
        e,
        DispatchEvent::Failed { time, cause: FailCause::Interrupted { ref reason }, .. }
            if time == 0.4 && reason == "tip rack moved into the path"
    )));
    match result.wait() {
        Err(MoveError::PausedByEngine {
            reason,
            time,
            position,
            ..
        }) => {
            assert_eq!(reason, "tip rack moved into the path");
            assert_eq!(time, 0.4);
            assert!(close(
                position[0],
                100.0 + offset_after(&seg_t(100.0, 0.0, 0.0, 2.0, 1.0), 0.4),
                1e-9
            ));
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        r.dispatcher.interrupt(result.id(), "again"),
        Err(UpdateError::Finished { .. })
    ));
}

#[test]
fn dropping_the_dispatcher_stops_devices_and_resolves_moves() {
    let r = rig(&[("arm", 2)]);
    let result = r.dispatcher.submit(cruise(100.0, 2.0)).expect("submit");
    r.time.advance_to(0.5);
    let crate::common::Rig {
        time,
        dispatcher,
        devices,
    } = r;
    drop(dispatcher);
    assert!(matches!(
        result.wait(),
        Err(MoveError::DispatcherStopped { .. })
    ));
    // Stopped at 150 mm moving at 100 mm/s: it brakes over 2.5 mm.
    time.advance_to(2.0);
    assert!(close(devices[0].position()[0], 152.5, 1e-9));
    // Dropping a result does not cancel its move.
    let r = rig(&[("arm", 2)]);
    drop(r.dispatcher.submit(cruise(100.0, 1.0)).expect("submit"));
    r.time.run_until_idle();
    assert!(close(r.devices[0].position()[0], 200.0, 1e-9));
}

#[test]
fn interrupt_all_stops_several_moves_at_one_instant() {
    let r = rig(&[("a", 2), ("b", 2), ("c", 2)]);
    let events = r.dispatcher.subscribe();
    let plan = |d: &str, v: f64| {
        DevicePlan::new(d).with_contiguous_axis(0, &[seg_t(v, 0.0, 0.0, 2.0, 1.0)])
    };
    let done = r.dispatcher.submit(plan("c", 10.0)).expect("done");
    let a = r.dispatcher.submit(plan("a", 100.0)).expect("a");
    let b = r.dispatcher.submit(plan("b", -30.0)).expect("b");
    r.time.advance_to(2.0);
    assert!(done.wait().is_ok());
    // c is busy again, so this one waits: interrupting it resolves it without moving.
    let busy = r.dispatcher.submit(plan("c", 10.0)).expect("busy");
    let waiting = r.dispatcher.submit(plan("c", 10.0)).expect("waiting");
    r.time.advance_to(2.5);
    let a2 = r.dispatcher.submit(plan("a", 1.0)).expect("a2");
    let results = r.dispatcher.interrupt_all(
        &[busy.id(), waiting.id(), done.id(), a2.id()],
        "deck door opened",
    );
    assert_eq!(results.len(), 4);
    assert_eq!(results[0], Ok(2.5));
    assert_eq!(results[1], Ok(2.5));
    assert!(matches!(results[2], Err(UpdateError::Finished { .. })));
    assert_eq!(results[3], Ok(2.5));
    // a and b had finished at 2.0 and are untouched.
    assert!(a.wait().is_ok() && b.wait().is_ok());
    for m in [&busy, &waiting, &a2] {
        assert!(matches!(
            m.wait(),
            Err(MoveError::PausedByEngine { time, ref reason, .. }) if time == 2.5 && reason == "deck door opened"
        ));
    }
    // busy was moving at 10 mm/s: 0.005 s of braking over 0.025 mm.
    r.time.advance_to(3.0);
    assert!(close(
        r.devices[2].position()[0],
        100.0 + 20.0 + 5.0 + 0.025,
        1e-9
    ));
    let stamps: Vec<f64> = events
        .try_iter()
        .filter_map(|e| match e {
            DispatchEvent::Failed {
                time,
                cause: FailCause::Interrupted { .. },
                ..
            } => Some(time),
            _ => None,
        })
        .collect();
    assert_eq!(stamps, vec![2.5, 2.5, 2.5]);
}

#[test]
fn run_until_idle_runs_until_every_device_is_at_rest() {
    let r = rig(&[("arm", 2)]);
    let result = r.dispatcher.submit(cruise(100.0, 3.0)).expect("submit");
    r.time.advance_to(1.0);
    result.abort().expect("abort");
    // Nothing waits for the device, yet the clock visits the end of its braking (0.05 s).
    let end = r.time.run_until_idle();
    assert!(close(end, 1.05, 1e-12), "{end}");
    assert!(close(r.devices[0].position()[0], 202.5, 1e-9));
}
