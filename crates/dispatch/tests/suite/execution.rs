//! A plan runs as planned: the simulated controller's log, its positions between segment ends,
//! queue feeding and progress all agree with closed forms computed in this file.

use std::time::Duration;

use gantry_dispatch::{
    DevicePlan, DispatchEvent, DispatchState, DryQueue, MotionController, TimedSegment,
};

use crate::common::{close, end_offset, is_hold, offset_after, rig, seg_t, trapezoid};

/// x: trapezoid over 300 mm encoded with step width 4; y: a cubic (jerk) segment that starts
/// after a 0.5 s wait, then a second one.
fn two_axis_plan() -> DevicePlan {
    let x = trapezoid(300.0, 400.0, 2000.0, 4.0);
    let y = vec![
        TimedSegment {
            start: 0.5,
            segment: seg_t(10.0, 30.0, 5.0, 0.6, 1.0),
        },
        TimedSegment {
            start: 1.1,
            segment: seg_t(10.0 + 60.0 * 0.6 + 15.0 * 0.36, -40.0, 0.0, 0.3, 0.5),
        },
    ];
    DevicePlan::new("arm")
        .with_contiguous_axis(0, &x)
        .with_axis(1, y)
}

#[test]
fn plan_log_matches_closed_form_end_positions() {
    let r = rig(&[("arm", 16)]);
    let plan = two_axis_plan();
    let result = r.dispatcher.submit(plan.clone()).expect("submit");
    r.time.run_until_idle();
    let report = result.wait().expect("move succeeds");

    let start = [100.0, 50.0, 20.0];
    let log = r.devices[0].log();
    for axis_plan in &plan.axes {
        let axis = axis_plan.axis;
        let executed: Vec<_> = log
            .iter()
            .filter(|e| e.axis == axis && !is_hold(&e.segment))
            .collect();
        assert_eq!(executed.len(), axis_plan.segments.len(), "axis {axis}");
        let mut position = start[axis];
        for (e, planned) in executed.iter().zip(&axis_plan.segments) {
            assert_eq!(e.segment, planned.segment);
            assert!(e.completed);
            assert!(
                close(e.start_time, planned.start, 1e-12),
                "{} vs {}",
                e.start_time,
                planned.start
            );
            let end_time = planned.start + planned.segment.domain_end / planned.segment.step_width;
            assert!(close(e.end_time, end_time, 1e-12));
            assert!(close(e.start_position, position, 1e-9));
            position += end_offset(&planned.segment);
            assert!(
                close(e.end_position, position, 1e-9),
                "{} vs {position}",
                e.end_position
            );
        }
        assert!(close(report.position[axis], position, 1e-9));
    }
    // x travels exactly 300 mm; z never moves.
    assert!(close(report.position[0], 400.0, 1e-9));
    assert_eq!(report.position[2], 20.0);
    // The move ends with its last axis: y at 1.1 + 0.3 s; x's trapezoid takes
    // 0.2 + 0.55 + 0.2 = 0.95 s (200 mm/s² … 400 mm/s over 300 mm).
    let x_end: f64 = trapezoid(300.0, 400.0, 2000.0, 4.0)
        .iter()
        .map(|s| s.domain_end / s.step_width)
        .sum();
    assert!(close(x_end, 0.95, 1e-12));
    let end = 1.4;
    assert!(close(report.finished, end, 1e-12));
    // Holds: the y wait from 0 to 0.5 s, and the padding that makes every axis end with the
    // move: x from 0.95 s, z (not in the plan) for all of it.
    let holds: Vec<_> = log.iter().filter(|e| is_hold(&e.segment)).collect();
    assert_eq!(holds.len(), 3, "{holds:?}");
    let y_wait = holds.iter().find(|e| e.axis == 1).expect("y wait");
    assert!(close(y_wait.start_time, 0.0, 1e-12) && close(y_wait.end_time, 0.5, 1e-12));
    let x_pad = holds.iter().find(|e| e.axis == 0).expect("x padding");
    assert!(close(x_pad.start_time, 0.95, 1e-12) && close(x_pad.end_time, end, 1e-12));
    let z_pad = holds.iter().find(|e| e.axis == 2).expect("z padding");
    assert!(close(z_pad.start_time, 0.0, 1e-12) && close(z_pad.end_time, end, 1e-12));
    for axis in 0..3 {
        let last = log.iter().rfind(|e| e.axis == axis).expect("axis");
        assert!(close(last.end_time, end, 1e-12), "axis {axis}");
    }
}

#[test]
fn positions_between_segment_ends_match_closed_form() {
    let r = rig(&[("arm", 2)]);
    let plan = two_axis_plan();
    let _result = r.dispatcher.submit(plan.clone()).expect("submit");
    // Closed-form position of an axis at time t from the plan alone.
    let expect = |axis: usize, t: f64, start: f64| -> f64 {
        let mut p = start;
        for s in &plan
            .axes
            .iter()
            .find(|a| a.axis == axis)
            .expect("axis")
            .segments
        {
            if t > s.start {
                p += offset_after(&s.segment, t - s.start);
            }
        }
        p
    };
    for k in 1..=40 {
        let t = 0.05 * f64::from(k);
        r.time.advance_to(t);
        let p = r.dispatcher.position("arm").expect("position");
        assert!(
            close(p[0], expect(0, t, 100.0), 1e-9),
            "x at {t}: {} vs {}",
            p[0],
            expect(0, t, 100.0)
        );
        assert!(close(p[1], expect(1, t, 50.0), 1e-9), "y at {t}");
        assert_eq!(p[2], 20.0);
    }
}

#[test]
fn small_queue_is_fed_as_it_drains() {
    for capacity in [1, 2, 3] {
        let r = rig(&[("arm", capacity)]);
        // Ten 0.1 s segments alternating direction (b = ±50 mm/s).
        let segments: Vec<_> = (0..10)
            .map(|i| seg_t(if i % 2 == 0 { 50.0 } else { -30.0 }, 0.0, 0.0, 0.1, 1.0))
            .collect();
        let result = r
            .dispatcher
            .submit(DevicePlan::new("arm").with_contiguous_axis(0, &segments))
            .expect("submit");
        let mut probe = r.devices[0].clone();
        let mut max_fill = 0;
        for k in 0..=25 {
            r.time.advance_to(0.05 * f64::from(k));
            max_fill = max_fill.max(probe.status().unfinished[0]);
        }
        r.time.run_until_idle();
        assert!(result.wait().is_ok());
        assert!(
            max_fill <= capacity,
            "capacity {capacity}: {max_fill} queued"
        );
        assert!(max_fill >= 1);
        let log: Vec<_> = r.devices[0]
            .log()
            .into_iter()
            .filter(|e| e.axis == 0)
            .collect();
        assert_eq!(log.len(), 10, "capacity {capacity}");
        // Back to back: each segment starts the instant the previous ended (no stall).
        for w in log.windows(2) {
            assert_eq!(w[1].start_time, w[0].end_time, "capacity {capacity}");
        }
        assert!(close(log[9].end_time, 1.0, 1e-12));
        let expected = 100.0 + 5.0 * (50.0 - 30.0) * 0.1;
        assert!(close(log[9].end_position, expected, 1e-9));
    }
}

#[test]
fn events_report_start_segments_and_finish_in_order() {
    let r = rig(&[("arm", 2)]);
    let events = r.dispatcher.subscribe();
    r.time.advance_to(1.0);
    let segments = trapezoid(-50.0, 100.0, 500.0, 1.0);
    let result = r
        .dispatcher
        .submit(DevicePlan::new("arm").with_contiguous_axis(0, &segments))
        .expect("submit");
    r.time.run_until_idle();
    let report = result.wait().expect("ok");
    let got: Vec<DispatchEvent> = events.try_iter().collect();
    assert_eq!(got.len(), 2 + segments.len() + 1, "{got:?}");
    assert!(matches!(&got[0], DispatchEvent::Submitted { time, .. } if *time == 1.0));
    let got = &got[1..];
    assert!(matches!(&got[0], DispatchEvent::Started { time, .. } if *time == 1.0));
    let mut t = 1.0;
    for (i, s) in segments.iter().enumerate() {
        t += s.domain_end / s.step_width;
        match &got[1 + i] {
            DispatchEvent::SegmentDone {
                axis: 0,
                index,
                time,
                ..
            } => {
                assert_eq!(*index, i);
                assert!(close(*time, t, 1e-12));
            }
            other => panic!("expected segment {i} done, got {other:?}"),
        }
    }
    assert!(matches!(got.last(), Some(DispatchEvent::Finished { id, .. }) if *id == result.id()));
    assert!(close(report.position[0], 50.0, 1e-9));
}

#[test]
fn moves_for_a_busy_device_wait_in_submit_order() {
    let r = rig(&[("arm", 4)]);
    let first = r
        .dispatcher
        .submit(DevicePlan::new("arm").with_contiguous_axis(0, &[seg_t(100.0, 0.0, 0.0, 1.5, 1.0)]))
        .expect("first");
    let second = r
        .dispatcher
        .submit(
            DevicePlan::new("arm").with_contiguous_axis(0, &[seg_t(-100.0, 0.0, 0.0, 0.5, 1.0)]),
        )
        .expect("second");
    r.time.advance_to(1.0);
    assert_eq!(second.status().state, DispatchState::Waiting);
    r.time.run_until_idle();
    let a = first.wait().expect("first ok");
    let b = second.wait().expect("second ok");
    assert_eq!(b.started, a.finished);
    assert!(close(b.finished, 2.0, 1e-12));
    assert!(close(b.position[0], 100.0 + 150.0 - 50.0, 1e-9));
}

#[test]
fn status_reports_progress_and_position() {
    let r = rig(&[("arm", 4)]);
    let result = r
        .dispatcher
        .submit(DevicePlan::new("arm").with_contiguous_axis(0, &[seg_t(80.0, 0.0, 0.0, 2.0, 1.0)]))
        .expect("submit");
    r.time.advance(Duration::from_millis(500));
    let s = result.status();
    assert_eq!(s.state, DispatchState::Running);
    assert!(close(s.time_done, 0.5, 1e-12));
    assert!(close(s.total_time, 2.0, 1e-12));
    assert!(close(s.fraction(), 0.25, 1e-12));
    assert!(close(s.position[0], 140.0, 1e-9));
    r.time.run_until_idle();
    let s = result.status();
    assert_eq!(s.state, DispatchState::Finished);
    assert_eq!(s.fraction(), 1.0);
    assert!(close(s.position[0], 260.0, 1e-9));
}

#[test]
fn executed_segments_as_time_polynomials_match_the_motion() {
    let r = rig(&[("arm", 2)]);
    let plan = two_axis_plan();
    let result = r.dispatcher.submit(plan).expect("submit");
    r.time.run_until_idle();
    result.wait().expect("ok");
    for e in r.devices[0].log() {
        let c = e.time_polynomial();
        let span = e.end_time - e.start_time;
        for k in 0..=10 {
            let tau = span * f64::from(k) / 10.0;
            let poly = c[0] + c[1] * tau + c[2] * tau * tau + c[3] * tau * tau * tau;
            let direct = e.start_position + offset_after(&e.segment, tau);
            assert!(close(poly, direct, 1e-9), "{poly} vs {direct}");
        }
        let end = c[0] + c[1] * span + c[2] * span * span + c[3] * span * span * span;
        assert!(close(end, e.end_position, 1e-9));
    }
}

#[test]
fn clear_pending_keeps_the_executing_segment_only() {
    let r = rig(&[("arm", 4)]);
    let mut sim = r.devices[0].clone();
    sim.set_dry_queue(DryQueue::Wait); // idealized: its segments end at speed
    for _ in 0..3 {
        sim.queue(0, seg_t(10.0, 0.0, 0.0, 1.0, 1.0))
            .expect("queue");
    }
    assert_eq!(sim.status().unfinished[0], 3);
    sim.start(0.0).expect("start");
    r.time.advance_to(0.5);
    sim.clear_pending().expect("clear");
    assert_eq!(sim.status().unfinished[0], 1);
    r.time.advance_to(5.0);
    let log = sim.log();
    assert_eq!(log.len(), 1);
    assert!(log[0].completed);
    assert!(close(sim.position()[0], 110.0, 1e-9));
    // Segments queued while stopped wait for start; the clock alone does not move them. A
    // device at rest brakes for no time: the stop instant is the present.
    assert_eq!(sim.stop().expect("stop"), 5.0);
    assert_eq!(sim.status().braking_until, None);
    sim.queue(0, seg_t(10.0, 0.0, 0.0, 1.0, 1.0))
        .expect("queue");
    r.time.advance_to(7.0);
    assert!(close(sim.position()[0], 110.0, 1e-9));
    assert_eq!(sim.status().next_change, None);
    sim.start(7.0).expect("start");
    assert_eq!(sim.status().next_change, Some(8.0));
}
