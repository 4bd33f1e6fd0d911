//! `truncate`: a move cut short at an instant ends there exactly as if it had been submitted that
//! short — segments past the cut never run, whether they waited in the dispatcher or on the
//! controller, the move finishes at the cut and its device is free for the next move from there.
//!
//! Every device starts at x = 100, y = 50, z = 20 (see `common::rig`); the expected positions,
//! instants and segment lists below are worked out by hand from the plans.

use std::time::Duration;

use gantry_dispatch::{
    AxisPlan, Clock, ControllerError, ControllerStatus, DeviceKinematics, DevicePlan,
    DispatchError, DispatchEvent, DispatchState, Dispatcher, DryQueue, ExecutedSegment,
    InterpolationSegment, MotionController, SimConfig, SimulatedController, Start, TimedSegment,
    UpdateError, VirtualClock,
};

use crate::common::{close, is_hold, rig, seg_t, xyz};

/// Moves at constant speed `v` for `seconds`.
fn cruise(v: f64, seconds: f64) -> InterpolationSegment {
    seg_t(v, 0.0, 0.0, seconds, 1.0)
}

/// Stays put for `seconds` (an explicit hold, as the engine sends them to mark boundaries).
fn hold(seconds: f64) -> InterpolationSegment {
    seg_t(0.0, 0.0, 0.0, seconds, 1.0)
}

fn timed(axis: usize, segments: &[(f64, InterpolationSegment)]) -> AxisPlan {
    AxisPlan {
        axis,
        segments: segments
            .iter()
            .map(|&(start, segment)| TimedSegment { start, segment })
            .collect(),
    }
}

/// A simulated controller whose driver cannot clear pending segments (the trait's default).
struct NoClear(SimulatedController);

impl MotionController for NoClear {
    fn kinematics(&self) -> DeviceKinematics {
        self.0.kinematics()
    }
    fn queue_capacity(&self) -> usize {
        self.0.queue_capacity()
    }
    fn status(&mut self) -> ControllerStatus {
        self.0.status()
    }
    fn queue(&mut self, axis: usize, segment: InterpolationSegment) -> Result<(), ControllerError> {
        self.0.queue(axis, segment)
    }
    fn start(&mut self, at: f64) -> Result<(), ControllerError> {
        self.0.start(at)
    }
    fn stop(&mut self) -> Result<f64, ControllerError> {
        self.0.stop()
    }
}

/// One device "arm" on a virtual clock, optionally without `clear_pending`.
fn arm(capacity: usize, clearable: bool) -> (VirtualClock, Dispatcher, SimulatedController) {
    let time = VirtualClock::new();
    let dispatcher = Dispatcher::new(time.clock()).expect("dispatcher");
    let sim = SimulatedController::new(
        xyz(),
        time.clock(),
        SimConfig {
            queue_capacity: capacity,
            initial_position: Some(vec![100.0, 50.0, 20.0]),
            fault: None,
        },
    )
    .expect("sim");
    if clearable {
        dispatcher.add_device("arm", sim.clone()).expect("add");
    } else {
        dispatcher
            .add_device("arm", NoClear(sim.clone()))
            .expect("add");
    }
    (time, dispatcher, sim)
}

/// Boundaries at 1 and 2 s on every axis:
/// x: +50 mm/s 0..1, +20 mm/s 1..2, −30 mm/s 2..3;
/// y: +10 mm/s 0..2, −10 mm/s 2..2.5 (padded 2.5..3);
/// z: +5 mm/s 0..1, a gap (hold) 1..2, −5 mm/s 2..3.
fn three_phases() -> DevicePlan {
    DevicePlan::new("arm")
        .with_contiguous_axis(
            0,
            &[cruise(50.0, 1.0), cruise(20.0, 1.0), cruise(-30.0, 1.0)],
        )
        .with_contiguous_axis(1, &[cruise(10.0, 2.0), cruise(-10.0, 0.5)])
        .with_axis(
            2,
            vec![
                TimedSegment {
                    start: 0.0,
                    segment: cruise(5.0, 1.0),
                },
                TimedSegment {
                    start: 2.0,
                    segment: cruise(-5.0, 1.0),
                },
            ],
        )
}

/// `(axis, start, end, is hold)` of every logged segment, in log order.
fn spans(log: &[ExecutedSegment]) -> Vec<(usize, f64, f64, bool)> {
    log.iter()
        .map(|e| (e.axis, e.start_time, e.end_time, is_hold(&e.segment)))
        .collect()
}

fn assert_spans(log: &[ExecutedSegment], want: &[(usize, f64, f64, bool)]) {
    let got = spans(log);
    assert_eq!(got.len(), want.len(), "{got:?}");
    for (g, w) in got.iter().zip(want) {
        assert!(
            g.0 == w.0 && close(g.1, w.1, 1e-9) && close(g.2, w.2, 1e-9) && g.3 == w.3,
            "{got:?}"
        );
    }
}

/// Cuts `three_phases` at 2 s while it runs (at 1.5 s) and checks that it ends exactly there
/// and that the next move starts exactly there.
fn cut_a_running_move_at_a_boundary(capacity: usize, clearable: bool) {
    let (time, dispatcher, sim) = arm(capacity, clearable);
    let events = dispatcher.subscribe();
    let result = dispatcher.submit(three_phases()).expect("submit");
    time.advance_to(1.5);
    result.truncate(2.0).expect("truncate");
    let status = result.status();
    assert_eq!(status.state, DispatchState::Running);
    assert!(close(status.total_time, 2.0, 1e-12));
    // Submitted now, for the instant the cut move ends: it waits for the device.
    let next = dispatcher
        .submit_group(
            vec![DevicePlan::new("arm")
                .with_contiguous_axis(0, &[cruise(-10.0, 0.5)])
                .into()],
            Start::Exactly(2.0),
        )
        .expect("next")
        .remove(0);
    time.run_until_idle();
    let report = result.wait().expect("cut move finishes");
    assert!(close(report.finished, 2.0, 1e-9));
    // x: 100 + 50 + 20; y: 50 + 10·2; z: 20 + 5.
    assert!(close(report.position[0], 170.0, 1e-9), "{report:?}");
    assert!(close(report.position[1], 70.0, 1e-9), "{report:?}");
    assert!(close(report.position[2], 25.0, 1e-9), "{report:?}");
    let second = next.wait().expect("next move");
    assert_eq!(second.started, 2.0);
    assert!(close(second.finished, 2.5, 1e-9));
    assert!(close(second.position[0], 165.0, 1e-9));
    // The cut move ran exactly its segments before 2 s; from 2 s on only the next move runs
    // (x −10 mm/s for 0.5 s, y and z padded).
    let log = sim.log();
    assert_spans(
        &log,
        &[
            (0, 0.0, 1.0, false),
            (1, 0.0, 2.0, false),
            (2, 0.0, 1.0, false),
            (0, 1.0, 2.0, false),
            (2, 1.0, 2.0, true),
            (0, 2.0, 2.5, false),
            (1, 2.0, 2.5, true),
            (2, 2.0, 2.5, true),
        ],
    );
    assert!(close(log[5].segment.b, -10.0, 1e-12));
    // Plan segments reported done: x 0 and 1, y 0, z 0 — never the dropped x 2, y 1, z 1.
    let mut done: Vec<(usize, usize, f64)> = events
        .try_iter()
        .filter_map(|e| match e {
            DispatchEvent::SegmentDone {
                id,
                axis,
                index,
                time,
                ..
            } if id == result.id() => Some((axis, index, time)),
            _ => None,
        })
        .collect();
    done.sort_by_key(|a| (a.0, a.1));
    let want = [(0, 0, 1.0), (0, 1, 2.0), (1, 0, 2.0), (2, 0, 1.0)];
    assert_eq!(done.len(), want.len(), "{done:?}");
    for (g, w) in done.iter().zip(want) {
        assert!(
            g.0 == w.0 && g.1 == w.1 && close(g.2, w.2, 1e-9),
            "{done:?}"
        );
    }
}

#[test]
fn cut_before_anything_past_it_was_sent_needs_no_clear() {
    // Capacity 1: at 1.5 s each axis holds only its executing segment, so the cut changes only
    // what waits in the dispatcher — it works on a controller that cannot clear.
    cut_a_running_move_at_a_boundary(1, false);
}

#[test]
fn cut_segments_already_queued_on_the_controller_are_cleared() {
    // Capacity 16: everything was on the controller from the start; clear_pending drops it and
    // nothing past the cut is executed.
    cut_a_running_move_at_a_boundary(16, true);
}

#[test]
fn a_cut_that_needs_a_clear_is_refused_by_a_controller_without_one() {
    let (time, dispatcher, sim) = arm(16, false);
    let result = dispatcher.submit(three_phases()).expect("submit");
    time.advance_to(1.5);
    match result.truncate(2.0) {
        Err(UpdateError::Unsupported { device, operation }) => {
            assert_eq!(device, "arm");
            assert_eq!(operation, "clear_pending");
        }
        other => panic!("{other:?}"),
    }
    // Unchanged: the whole plan runs to 3 s.
    assert!(close(result.status().total_time, 3.0, 1e-12));
    time.run_until_idle();
    let report = result.wait().expect("ok");
    assert!(close(report.finished, 3.0, 1e-9));
    // x: 100 + 50 + 20 − 30; y: 50 + 20 − 5; z: 20 + 5 − 5.
    assert!(close(report.position[0], 140.0, 1e-9));
    assert!(close(report.position[1], 65.0, 1e-9));
    assert!(close(report.position[2], 20.0, 1e-9));
    assert_eq!(sim.log().len(), 9);
}

#[test]
fn a_cut_move_is_extended_from_its_new_end() {
    // x: +40 mm/s 0..1, 1..2, 2..3; y: hold 0..1, +10 mm/s 1..2; z: hold 0..1 (padded 1..3).
    let r = rig(&[("arm", 2)]);
    let events = r.dispatcher.subscribe();
    let plan = DevicePlan::new("arm")
        .with_contiguous_axis(
            0,
            &[cruise(40.0, 1.0), cruise(40.0, 1.0), cruise(40.0, 1.0)],
        )
        .with_contiguous_axis(1, &[hold(1.0), cruise(10.0, 1.0)])
        .with_contiguous_axis(2, &[hold(1.0)]);
    let result = r.dispatcher.submit(plan).expect("submit");
    r.time.advance_to(0.5);
    result.truncate(1.0).expect("truncate");
    assert!(close(result.status().total_time, 1.0, 1e-12));
    // x now ends at 1 s: a segment from 0.9 s overlaps it by 0.1 s; one from 1 s joins it
    // (before the cut, it would have overlapped x's end at 3 s).
    match result.extend(vec![timed(0, &[(0.9, cruise(-20.0, 0.5))])]) {
        Err(UpdateError::InvalidPlan {
            source:
                DispatchError::OverlappingSegments {
                    axis: 0, overlap, ..
                },
            ..
        }) => assert!(close(overlap, 0.1, 1e-12)),
        other => panic!("{other:?}"),
    }
    result
        .extend(vec![
            timed(0, &[(1.0, cruise(-20.0, 0.5))]),
            timed(1, &[(1.0, cruise(10.0, 0.25))]),
        ])
        .expect("extend from the new end");
    assert!(close(result.status().total_time, 1.5, 1e-12));
    r.time.run_until_idle();
    let report = result.wait().expect("ok");
    assert!(close(report.finished, 1.5, 1e-9));
    // x: 100 + 40 − 10; y: 50 + 2.5; z: 20.
    assert!(close(report.position[0], 130.0, 1e-9));
    assert!(close(report.position[1], 52.5, 1e-9));
    assert!(close(report.position[2], 20.0, 1e-9));
    assert_spans(
        &r.devices[0].log(),
        &[
            (0, 0.0, 1.0, false),
            (1, 0.0, 1.0, true),
            (2, 0.0, 1.0, true),
            (0, 1.0, 1.5, false),
            (1, 1.0, 1.25, false),
            (2, 1.0, 1.5, true),
            (1, 1.25, 1.5, true),
        ],
    );
    // Indices are never reused: x's appended segment is 3 (0, 1, 2 were given), y's is 2.
    let mut done: Vec<(usize, usize)> = events
        .try_iter()
        .filter_map(|e| match e {
            DispatchEvent::SegmentDone { axis, index, .. } => Some((axis, index)),
            _ => None,
        })
        .collect();
    done.sort_unstable();
    assert_eq!(done, vec![(0, 0), (0, 3), (1, 0), (1, 2), (2, 0)]);
}

#[test]
fn a_hold_that_crosses_the_cut_and_has_not_begun_is_shortened() {
    for capacity in [1, 16] {
        // x: +50 mm/s 0..1, hold 1..3, −50 mm/s 3..4; y: +10 mm/s 0..1; z: +5 mm/s 0..1
        // (y and z padded 1..4). Cut at 2 s while at 0.5 s: every axis holds across 2 s.
        let r = rig(&[("arm", capacity)]);
        let plan = DevicePlan::new("arm")
            .with_contiguous_axis(0, &[cruise(50.0, 1.0), hold(2.0), cruise(-50.0, 1.0)])
            .with_contiguous_axis(1, &[cruise(10.0, 1.0)])
            .with_contiguous_axis(2, &[cruise(5.0, 1.0)]);
        let result = r.dispatcher.submit(plan).expect("submit");
        r.time.advance_to(0.5);
        result.truncate(2.0).expect("truncate");
        assert!(close(result.status().total_time, 2.0, 1e-12));
        r.time.run_until_idle();
        let report = result.wait().expect("ok");
        assert!(close(report.finished, 2.0, 1e-9), "capacity {capacity}");
        assert!(close(report.position[0], 150.0, 1e-9));
        assert!(close(report.position[1], 60.0, 1e-9));
        assert!(close(report.position[2], 25.0, 1e-9));
        let log = r.devices[0].log();
        assert_spans(
            &log,
            &[
                (0, 0.0, 1.0, false),
                (1, 0.0, 1.0, false),
                (2, 0.0, 1.0, false),
                (0, 1.0, 2.0, true),
                (1, 1.0, 2.0, true),
                (2, 1.0, 2.0, true),
            ],
        );
        // The holds themselves were shortened to 1 s; none was cut by a stop.
        assert!(log.iter().all(|e| e.completed && !e.braking));
        for e in &log[3..] {
            assert!(close(e.segment.duration(), 1.0, 1e-12), "{e:?}");
        }
    }
}

#[test]
fn a_segment_that_crosses_the_cut_and_cannot_be_shortened_refuses_it() {
    let r = rig(&[("arm", 16)]);
    let check_unchanged = |result: &gantry_dispatch::MoveResult, total: f64| {
        let s = result.status();
        assert_eq!(s.state, DispatchState::Running);
        assert!(close(s.total_time, total, 1e-12));
    };
    // A motion segment that has begun: x +50 mm/s 0..2 (y, z hold to 1 s, then on to 2 s).
    let plan = DevicePlan::new("arm")
        .with_contiguous_axis(0, &[cruise(50.0, 2.0)])
        .with_contiguous_axis(1, &[hold(1.0), cruise(10.0, 1.0)])
        .with_contiguous_axis(2, &[hold(1.0), hold(1.0)]);
    let result = r.dispatcher.submit(plan).expect("submit");
    r.time.advance_to(0.5);
    match result.truncate(1.0) {
        Err(UpdateError::CutInside {
            device,
            at,
            segment_end,
        }) => {
            assert_eq!(device, "arm");
            assert_eq!(at, 1.0);
            assert!(close(segment_end, 2.0, 1e-12));
        }
        other => panic!("{other:?}"),
    }
    let message = result.truncate(1.0).expect_err("inside").to_string();
    assert!(
        message.starts_with("move of `arm` cannot end at t = 1 s"),
        "{message}"
    );
    check_unchanged(&result, 2.0);
    r.time.run_until_idle();
    let report = result.wait().expect("ok");
    assert!(close(report.finished, 2.0, 1e-9));
    assert!(close(report.position[0], 200.0, 1e-9));
    assert!(close(report.position[1], 60.0, 1e-9));

    // A motion segment that has not begun: x +20 mm/s from 1 to 3 s crosses a cut at 2 s.
    let t0 = r.time.now();
    let plan = DevicePlan::new("arm")
        .with_contiguous_axis(0, &[cruise(50.0, 1.0), cruise(20.0, 2.0)])
        .with_contiguous_axis(1, &[hold(2.0), cruise(10.0, 1.0)])
        .with_contiguous_axis(2, &[hold(2.0), hold(1.0)]);
    let result = r.dispatcher.submit(plan).expect("submit");
    r.time.advance_to(t0 + 0.5);
    match result.truncate(t0 + 2.0) {
        Err(UpdateError::CutInside { segment_end, .. }) => {
            assert!(close(segment_end, t0 + 3.0, 1e-12));
        }
        other => panic!("{other:?}"),
    }
    check_unchanged(&result, 3.0);
    r.time.run_until_idle();
    let report = result.wait().expect("ok");
    assert!(close(report.finished, t0 + 3.0, 1e-9));
    // x: 200 + 50 + 40.
    assert!(close(report.position[0], 290.0, 1e-9));

    // A hold that has begun: z's padding runs from 0 to 2 s and crosses a cut at 1 s.
    let t0 = r.time.now();
    let plan = DevicePlan::new("arm")
        .with_contiguous_axis(0, &[cruise(10.0, 1.0), cruise(10.0, 1.0)])
        .with_contiguous_axis(1, &[cruise(10.0, 1.0), cruise(-10.0, 1.0)]);
    let result = r.dispatcher.submit(plan).expect("submit");
    r.time.advance_to(t0 + 0.5);
    match result.truncate(t0 + 1.0) {
        Err(UpdateError::CutInside { segment_end, .. }) => {
            assert!(close(segment_end, t0 + 2.0, 1e-12));
        }
        other => panic!("{other:?}"),
    }
    check_unchanged(&result, 2.0);
    r.time.run_until_idle();
    let report = result.wait().expect("ok");
    assert!(close(report.finished, t0 + 2.0, 1e-9));
    assert!(close(report.position[0], 310.0, 1e-9));
}

#[test]
fn truncate_refusals_are_typed() {
    let r = rig(&[("arm", 2)]);
    let plan =
        || DevicePlan::new("arm").with_contiguous_axis(0, &[cruise(10.0, 1.0), cruise(10.0, 1.0)]);
    let result = r.dispatcher.submit(plan()).expect("submit");
    // Waiting behind `result` without an exact start: no instant can be placed on its route.
    let queued = r.dispatcher.submit(plan()).expect("queued");
    assert!(matches!(
        queued.truncate(3.0),
        Err(UpdateError::NoStartInstant { .. })
    ));
    r.time.advance_to(1.5);
    match result.truncate(0.5) {
        Err(UpdateError::Late { device, start, now }) => {
            assert_eq!(device, "arm");
            assert_eq!(start, 0.5);
            assert_eq!(now, 1.5);
        }
        other => panic!("{other:?}"),
    }
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert!(matches!(
            result.truncate(bad),
            Err(UpdateError::InvalidInstant { .. })
        ));
    }
    // At or after the end: nothing changes.
    result.truncate(2.0).expect("at the end");
    result.truncate(7.0).expect("after the end");
    assert!(close(result.status().total_time, 2.0, 1e-12));
    result.pause().expect("pause");
    assert!(matches!(
        result.truncate(1.75),
        Err(UpdateError::Paused { .. })
    ));
    result.abort().expect("abort");
    assert!(matches!(
        result.truncate(1.75),
        Err(UpdateError::Finished { .. })
    ));
    r.time.run_until_idle();
    let report = queued.wait().expect("queued move ran whole");
    assert!(close(report.finished - report.started, 2.0, 1e-9));
    assert!(matches!(
        queued.truncate(report.finished + 1.0),
        Err(UpdateError::Finished { .. })
    ));
}

#[test]
fn a_cut_at_the_present_stops_a_device_at_rest_and_refuses_a_moving_one() {
    // At rest at 1 s: x +50 mm/s 0..1 then holds; y +10 mm/s 0..1 then holds; z holds.
    let r = rig(&[("arm", 16)]);
    let plan = DevicePlan::new("arm")
        .with_contiguous_axis(0, &[cruise(50.0, 1.0), hold(1.0), cruise(-50.0, 1.0)])
        .with_contiguous_axis(1, &[cruise(10.0, 1.0), hold(1.0)])
        .with_contiguous_axis(2, &[hold(1.0), hold(2.0)]);
    let result = r.dispatcher.submit(plan).expect("submit");
    r.time.advance_to(1.0);
    result.truncate(1.0).expect("cut at the present");
    let report = result.try_outcome().expect("finished at once").expect("ok");
    assert_eq!(report.finished, 1.0);
    assert!(close(report.position[0], 150.0, 1e-9));
    assert!(close(report.position[1], 60.0, 1e-9));
    assert!(close(report.position[2], 20.0, 1e-9));
    let log = r.devices[0].log();
    // The holds that began at 1 s were stopped after 0 s; nothing brakes and nothing moves on.
    assert!(log.iter().all(|e| !e.braking));
    for e in log.iter().filter(|e| e.start_time >= 1.0) {
        assert!(
            is_hold(&e.segment) && e.end_time == 1.0 && !e.completed,
            "{e:?}"
        );
    }
    assert_eq!(log.iter().filter(|e| e.start_time < 1.0).count(), 3);
    assert_eq!(r.devices[0].clone().status().braking_until, None);

    // Moving at the present: x +50 mm/s on both sides of 2 s (y and z hold, with boundaries).
    let plan = DevicePlan::new("arm")
        .with_contiguous_axis(0, &[cruise(50.0, 1.0), cruise(50.0, 1.0)])
        .with_contiguous_axis(1, &[hold(1.0), hold(1.0)])
        .with_contiguous_axis(2, &[hold(1.0), hold(1.0)]);
    let result = r.dispatcher.submit(plan).expect("submit");
    r.time.advance_to(2.0);
    match result.truncate(2.0) {
        Err(UpdateError::Late { start, now, .. }) => {
            assert_eq!(start, 2.0);
            assert_eq!(now, 2.0);
        }
        other => panic!("{other:?}"),
    }
    r.time.run_until_idle();
    let report = result.wait().expect("ok");
    assert!(close(report.finished, 3.0, 1e-9));
    assert!(close(report.position[0], 250.0, 1e-9));
}

#[test]
fn a_waiting_exact_start_move_is_cut_on_its_route() {
    // Launched ahead of its start at 1 s (all of it on the controller, capacity 16):
    // x +20 mm/s 1..2, −20 mm/s 2..3; y hold 1..2, +10 mm/s 2..3; z hold 1..2 (padded 2..3).
    let r = rig(&[("arm", 16)]);
    let plan = || {
        DevicePlan::new("arm")
            .with_contiguous_axis(0, &[cruise(20.0, 1.0), cruise(-20.0, 1.0)])
            .with_contiguous_axis(1, &[hold(1.0), cruise(10.0, 1.0)])
            .with_contiguous_axis(2, &[hold(1.0)])
    };
    let events = r.dispatcher.subscribe();
    let group = r
        .dispatcher
        .submit_group(vec![plan().into()], Start::Exactly(1.0))
        .expect("group");
    let m = &group[0];
    r.time.advance_to(0.5);
    assert_eq!(m.status().state, DispatchState::Waiting);
    assert!(matches!(m.truncate(0.25), Err(UpdateError::Late { .. })));
    m.truncate(2.0).expect("truncate");
    let s = m.status();
    assert_eq!(s.state, DispatchState::Waiting);
    assert!(close(s.total_time, 1.0, 1e-12));
    r.time.run_until_idle();
    let report = m.wait().expect("ok");
    assert_eq!(report.started, 1.0);
    assert!(close(report.finished, 2.0, 1e-9));
    assert!(close(report.position[0], 120.0, 1e-9));
    assert!(close(report.position[1], 50.0, 1e-9));
    // It still moved off exactly at 1 s, not when it was cut.
    assert_spans(
        &r.devices[0].log(),
        &[
            (0, 1.0, 2.0, false),
            (1, 1.0, 2.0, true),
            (2, 1.0, 2.0, true),
        ],
    );

    // Cut at its start (and before it): nothing is left; it finishes at its start, unmoved.
    for (start, cut) in [(4.0, 4.0), (6.0, 5.5)] {
        let before = r.devices[0].log().len();
        let group = r
            .dispatcher
            .submit_group(vec![plan().into()], Start::Exactly(start))
            .expect("group");
        r.time.advance_to(start - 1.0);
        group[0].truncate(cut).expect("cut at the start");
        assert!(close(group[0].status().total_time, 0.0, 1e-12));
        r.time.run_until_idle();
        let report = group[0].wait().expect("ok");
        assert_eq!(report.started, start);
        assert_eq!(report.finished, start);
        assert!(close(report.position[0], 120.0, 1e-9));
        assert_eq!(r.devices[0].log().len(), before, "nothing executed");
    }
    let got: Vec<(&str, f64)> = events
        .try_iter()
        .filter_map(|e| match e {
            DispatchEvent::Started { time, .. } => Some(("started", time)),
            DispatchEvent::Finished { time, .. } => Some(("finished", time)),
            _ => None,
        })
        .collect();
    let want = [
        ("started", 1.0),
        ("finished", 2.0),
        ("started", 4.0),
        ("finished", 4.0),
        ("started", 6.0),
        ("finished", 6.0),
    ];
    assert_eq!(got.len(), want.len(), "{got:?}");
    for (g, w) in got.iter().zip(want) {
        assert!(g.0 == w.0 && close(g.1, w.1, 1e-9), "{got:?}");
    }

    // Not launched yet (its device is busy from 6 to 7 s): cut in its expanded plan.
    let busy = r
        .dispatcher
        .submit(DevicePlan::new("arm").with_contiguous_axis(0, &[cruise(10.0, 1.0)]))
        .expect("busy");
    let group = r
        .dispatcher
        .submit_group(vec![plan().into()], Start::Exactly(7.0))
        .expect("group");
    r.time.advance_to(6.5);
    assert!(busy.try_outcome().is_none());
    assert_eq!(group[0].status().state, DispatchState::Waiting);
    // 7.5 s would cut x's first segment (7..8 s) inside.
    assert!(matches!(
        group[0].truncate(7.5),
        Err(UpdateError::CutInside { .. })
    ));
    group[0].truncate(8.0).expect("truncate waiting");
    assert!(close(group[0].status().total_time, 1.0, 1e-12));
    r.time.run_until_idle();
    assert!(busy.wait().is_ok());
    let report = group[0].wait().expect("ok");
    assert_eq!(report.started, 7.0);
    assert!(close(report.finished, 8.0, 1e-9));
    // x: 120 + 10 (busy) + 20; y held.
    assert!(close(report.position[0], 150.0, 1e-9));
    assert!(close(report.position[1], 50.0, 1e-9));
}

#[test]
fn a_cut_keeps_the_instants_on_a_real_time_clock() {
    // 2x real time, capacity 2. The move starts 1 s of wall time ahead; it is cut at 1 s into its
    // route while 0.05 s into it, 0.45 s (225 ms of wall time) before the next boundary, so no
    // segment ends while the dispatcher clears and queues again.
    // x: +40 mm/s 0..0.5, −40 mm/s 0.5..1, +20 mm/s 1..1.5; y: hold 0..0.5, +10 mm/s 0.5..1;
    // z: hold 0..0.5 (padded 0.5..1.5, crossing the cut: shortened on the controller).
    let clock = Clock::scaled(2.0).expect("clock");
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
    let plan = DevicePlan::new("arm")
        .with_contiguous_axis(
            0,
            &[cruise(40.0, 0.5), cruise(-40.0, 0.5), cruise(20.0, 0.5)],
        )
        .with_contiguous_axis(1, &[hold(0.5), cruise(10.0, 0.5)])
        .with_contiguous_axis(2, &[hold(0.5)]);
    let t0 = clock.now() + 2.0;
    let group = dispatcher
        .submit_group(vec![plan.into()], Start::Exactly(t0))
        .expect("group");
    while clock.now() < t0 + 0.05 {
        std::thread::sleep(Duration::from_millis(2));
    }
    group[0].truncate(t0 + 1.0).expect("truncate");
    let report = group[0]
        .wait_timeout(Duration::from_secs(10))
        .expect("resolved")
        .expect("ok");
    assert!(
        close(report.finished - t0, 1.0, 0.5),
        "{}",
        report.finished - t0
    );
    // x: 100 + 20 − 20; y: 50 + 5; z: 20.
    assert!(close(report.position[0], 100.0, 1e-9));
    assert!(close(report.position[1], 55.0, 1e-9));
    assert!(close(report.position[2], 20.0, 1e-9));
    let log = sim.log();
    let got: Vec<(usize, f64, f64, bool)> = spans(&log)
        .into_iter()
        .map(|(axis, start, end, hold)| (axis, start - t0, end - t0, hold))
        .collect();
    let want = [
        (0, 0.0, 0.5, false),
        (1, 0.0, 0.5, true),
        (2, 0.0, 0.5, true),
        (0, 0.5, 1.0, false),
        (1, 0.5, 1.0, false),
        (2, 0.5, 1.0, true),
    ];
    assert_eq!(got.len(), want.len(), "{got:?}");
    for (g, w) in got.iter().zip(want) {
        assert!(
            g.0 == w.0 && close(g.1, w.1, 1e-9) && close(g.2, w.2, 1e-9) && g.3 == w.3,
            "{got:?}"
        );
    }
}
