//! Gap-free axis queues and `extend`: every axis is padded with holds to the move's end, and
//! segments appended to a waiting or running move run at their exact instants.

use std::time::Duration;

use gantry_dispatch::{
    AxisPlan, Clock, DevicePlan, DispatchError, DispatchEvent, DispatchState, Dispatcher, DryQueue,
    InterpolationSegment, SimConfig, SimulatedController, Start, TimedSegment, UpdateError,
};

use crate::common::{close, is_hold, rig, seg_t, xyz};

fn at(axis: usize, start: f64, segment: InterpolationSegment) -> AxisPlan {
    AxisPlan {
        axis,
        segments: vec![TimedSegment { start, segment }],
    }
}

fn cruise(v: f64, seconds: f64) -> DevicePlan {
    DevicePlan::new("arm").with_contiguous_axis(0, &[seg_t(v, 0.0, 0.0, seconds, 1.0)])
}

#[test]
fn extend_a_running_move_appends_at_the_exact_instants() {
    let r = rig(&[("arm", 2)]);
    let events = r.dispatcher.subscribe();
    let result = r.dispatcher.submit(cruise(100.0, 1.0)).expect("submit");
    r.time.advance_to(0.5);
    // A gap from 1.0 to 1.5 s becomes a hold; the appended segment runs 1.5 .. 2.5 s.
    r.dispatcher
        .extend(
            result.id(),
            vec![at(0, 1.5, seg_t(-50.0, 0.0, 0.0, 1.0, 1.0))],
        )
        .expect("extend");
    let s = result.status();
    assert_eq!(s.state, DispatchState::Running);
    assert!(close(s.total_time, 2.5, 1e-12));
    r.time.run_until_idle();
    let report = result.wait().expect("ok");
    assert!(close(report.finished, 2.5, 1e-12));
    assert!(close(report.position[0], 150.0, 1e-9));
    let log = r.devices[0].log();
    let x: Vec<_> = log.iter().filter(|e| e.axis == 0).collect();
    assert_eq!(x.len(), 3, "{x:?}");
    assert!(is_hold(&x[1].segment));
    assert!(close(x[1].start_time, 1.0, 1e-12) && close(x[1].end_time, 1.5, 1e-12));
    assert!(close(x[2].start_time, 1.5, 1e-12));
    assert!(close(x[2].start_position, 200.0, 1e-9));
    // y and z were re-padded to the new end.
    for axis in [1, 2] {
        let holds: Vec<_> = log.iter().filter(|e| e.axis == axis).collect();
        assert!(holds.iter().all(|e| is_hold(&e.segment)));
        assert!(close(holds[holds.len() - 1].end_time, 2.5, 1e-12));
    }
    // The appended segment continues the axis list: index 1.
    let done: Vec<(usize, f64)> = events
        .try_iter()
        .filter_map(|e| match e {
            DispatchEvent::SegmentDone { index, time, .. } => Some((index, time)),
            _ => None,
        })
        .collect();
    assert_eq!(done.len(), 2);
    assert_eq!(done[0].0, 0);
    assert!(close(done[0].1, 1.0, 1e-12));
    assert_eq!(done[1].0, 1);
    assert!(close(done[1].1, 2.5, 1e-12));
}

#[test]
fn extend_refusals_are_typed_and_leave_the_move_unchanged() {
    let r = rig(&[("arm", 2)]);
    let result = r.dispatcher.submit(cruise(100.0, 1.0)).expect("submit");
    r.time.advance_to(0.5);
    let ok = seg_t(10.0, 0.0, 0.0, 1.0, 1.0);
    let extend = |axes: Vec<AxisPlan>| r.dispatcher.extend(result.id(), axes);
    // Overlaps x's end at 1.0 by 0.2 s.
    match extend(vec![at(0, 0.8, ok)]) {
        Err(UpdateError::InvalidPlan {
            device,
            source:
                DispatchError::OverlappingSegments {
                    axis: 0,
                    index: 0,
                    overlap,
                    ..
                },
        }) => {
            assert_eq!(device, "arm");
            assert!(close(overlap, 0.2, 1e-12));
        }
        other => panic!("{other:?}"),
    }
    // Before the present.
    match extend(vec![at(1, 0.25, ok)]) {
        Err(UpdateError::Late { start, now, .. }) => {
            assert_eq!(start, 0.25);
            assert_eq!(now, 0.5);
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        extend(vec![at(0, 1.0, InterpolationSegment { b: f64::NAN, ..ok })]),
        Err(UpdateError::InvalidPlan {
            source: DispatchError::InvalidSegment { .. },
            ..
        })
    ));
    assert!(matches!(
        extend(vec![at(5, 1.0, ok)]),
        Err(UpdateError::InvalidPlan {
            source: DispatchError::UnknownAxis { axis: 5, .. },
            ..
        })
    ));
    assert!(matches!(
        extend(vec![at(0, f64::INFINITY, ok)]),
        Err(UpdateError::InvalidPlan {
            source: DispatchError::InvalidStart { .. },
            ..
        })
    ));
    assert!(matches!(
        extend(Vec::new()),
        Err(UpdateError::InvalidPlan {
            source: DispatchError::EmptyPlan { .. },
            ..
        })
    ));
    let message = extend(vec![at(0, 0.8, ok)])
        .expect_err("overlap")
        .to_string();
    assert!(message.starts_with("segments appended to the move of `arm`"));
    assert!(close(result.status().total_time, 1.0, 1e-12));
    // Paused moves are not extended.
    result.pause().expect("pause");
    assert!(matches!(
        extend(vec![at(0, 2.0, ok)]),
        Err(UpdateError::Paused { .. })
    ));
    result.abort().expect("abort");
    assert!(matches!(
        extend(vec![at(0, 2.0, ok)]),
        Err(UpdateError::Finished { .. })
    ));
    // A finished move is not extended either: submit a new one.
    let done = r.dispatcher.submit(cruise(10.0, 0.5)).expect("submit");
    r.time.run_until_idle();
    assert!(done.wait().is_ok());
    assert!(matches!(
        done.extend(vec![at(0, 0.5, ok)]),
        Err(UpdateError::Finished { .. })
    ));
}

#[test]
fn extend_a_waiting_move() {
    let r = rig(&[("arm", 2)]);
    let busy = r.dispatcher.submit(cruise(10.0, 1.0)).expect("busy");
    let next = r.dispatcher.submit(cruise(20.0, 0.5)).expect("next");
    next.extend(vec![
        at(0, 0.75, seg_t(-40.0, 0.0, 0.0, 0.25, 1.0)),
        at(2, 0.0, seg_t(30.0, 0.0, 0.0, 1.0, 1.0)),
    ])
    .expect("extend waiting");
    assert_eq!(next.status().state, DispatchState::Waiting);
    assert!(close(next.status().total_time, 1.0, 1e-12));
    r.time.run_until_idle();
    assert!(busy.wait().is_ok());
    let report = next.wait().expect("ok");
    assert_eq!(report.started, 1.0);
    assert!(close(report.finished, 2.0, 1e-12));
    // x: 110 + 10 − 10; z: 20 + 30.
    assert!(close(report.position[0], 110.0, 1e-9));
    assert!(close(report.position[2], 50.0, 1e-9));
}

#[test]
fn an_axis_is_extended_inside_the_move_while_its_padding_is_not_sent() {
    // Queue capacity 1: y's padding waits in the dispatcher while y's own segment runs.
    let r = rig(&[("arm", 1)]);
    let plan = DevicePlan::new("arm")
        .with_contiguous_axis(
            0,
            &[
                seg_t(50.0, 0.0, 0.0, 1.0, 1.0),
                seg_t(50.0, 0.0, 0.0, 1.0, 1.0),
            ],
        )
        .with_contiguous_axis(1, &[seg_t(20.0, 0.0, 0.0, 0.5, 1.0)]);
    let result = r.dispatcher.submit(plan).expect("submit");
    r.time.advance_to(0.25);
    result
        .extend(vec![at(1, 0.75, seg_t(-20.0, 0.0, 0.0, 0.5, 1.0))])
        .expect("inside the move");
    assert!(close(result.status().total_time, 2.0, 1e-12));
    // Once y's padding (1.25 .. 2 s) has reached the controller, y ends with the move.
    r.time.advance_to(1.5);
    match result.extend(vec![at(1, 1.6, seg_t(5.0, 0.0, 0.0, 0.1, 1.0))]) {
        Err(UpdateError::InvalidPlan {
            source:
                DispatchError::OverlappingSegments {
                    axis: 1, overlap, ..
                },
            ..
        }) => assert!(close(overlap, 0.4, 1e-12)),
        other => panic!("{other:?}"),
    }
    r.time.run_until_idle();
    let report = result.wait().expect("ok");
    assert!(close(report.finished, 2.0, 1e-12));
    assert!(close(report.position[1], 50.0, 1e-9));
    let y: Vec<_> = r.devices[0]
        .log()
        .into_iter()
        .filter(|e| e.axis == 1)
        .collect();
    let spans: Vec<(f64, f64, bool)> = y
        .iter()
        .map(|e| (e.start_time, e.end_time, is_hold(&e.segment)))
        .collect();
    let want = [
        (0.0, 0.5, false),
        (0.5, 0.75, true),
        (0.75, 1.25, false),
        (1.25, 2.0, true),
    ];
    assert_eq!(spans.len(), want.len(), "{spans:?}");
    for (got, want) in spans.iter().zip(want) {
        assert!(
            close(got.0, want.0, 1e-12) && close(got.1, want.1, 1e-12) && got.2 == want.2,
            "{spans:?}"
        );
    }
}

#[test]
fn extension_times_are_relative_to_the_exact_start() {
    let r = rig(&[("arm", 2)]);
    let group = r
        .dispatcher
        .submit_group(vec![cruise(30.0, 1.0).into()], Start::Exactly(1.0))
        .expect("group");
    // Launched but not started: still extendable, relative to t = 1.
    group[0]
        .extend(vec![at(0, 1.0, seg_t(-30.0, 0.0, 0.0, 0.5, 1.0))])
        .expect("extend");
    r.time.run_until_idle();
    let report = group[0].wait().expect("ok");
    assert!(close(report.finished, 2.5, 1e-12));
    assert!(close(report.position[0], 115.0, 1e-9));
    let second = r.devices[0]
        .log()
        .into_iter()
        .filter(|e| e.axis == 0)
        .nth(1)
        .expect("appended");
    assert!(close(second.start_time, 2.0, 1e-12));
}

#[test]
fn appended_segments_keep_their_instants_on_a_real_time_clock() {
    // 10x real time, queue capacity 2: the padding keeps every queue busy, so appended segments
    // begin at their planned instants whatever the dispatcher's latency. The start lies 200 ms
    // of wall time ahead, room to extend before anything moves even on a busy machine.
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
    let t0 = clock.now() + 2.0;
    let group = dispatcher
        .submit_group(vec![cruise(40.0, 0.5).into()], Start::Exactly(t0))
        .expect("group");
    group[0]
        .extend(vec![
            AxisPlan {
                axis: 0,
                segments: vec![
                    TimedSegment {
                        start: 0.5,
                        segment: seg_t(-40.0, 0.0, 0.0, 0.25, 1.0),
                    },
                    TimedSegment {
                        start: 1.0,
                        segment: seg_t(20.0, 0.0, 0.0, 0.25, 1.0),
                    },
                ],
            },
            at(1, 0.9, seg_t(10.0, 0.0, 0.0, 0.5, 1.0)),
        ])
        .expect("extend");
    let report = group[0]
        .wait_timeout(Duration::from_secs(10))
        .expect("resolved")
        .expect("ok");
    assert!(
        close(report.finished - t0, 1.4, 0.5),
        "{}",
        report.finished - t0
    );
    let log = sim.log();
    let moving: Vec<_> = log.iter().filter(|e| !is_hold(&e.segment)).collect();
    let starts: Vec<(usize, f64)> = moving.iter().map(|e| (e.axis, e.start_time - t0)).collect();
    let want = [(0, 0.0), (0, 0.5), (1, 0.9), (0, 1.0)];
    assert_eq!(starts.len(), want.len(), "{starts:?}");
    for (got, want) in starts.iter().zip(want) {
        assert_eq!(got.0, want.0, "{starts:?}");
        assert!(close(got.1, want.1, 1e-9), "{starts:?}");
    }
    assert!(close(report.position[0], 100.0 + 20.0 - 10.0 + 5.0, 1e-9));
    assert!(close(report.position[1], 55.0, 1e-9));
}
