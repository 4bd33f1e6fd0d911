//! Random plans (bounded, within the limits): whatever the segments, gaps, step widths and queue
//! capacity, the controller executes exactly the plan, and an abort at any instant stops every
//! axis at the closed-form position of that instant and brakes it, by the coordinated stop, to the
//! rest position worked out here from the plan's velocities.

use gantry_dispatch::{
    ControllerAxis, DeviceKinematics, DevicePlan, Dispatcher, MoveError, SimConfig,
    SimulatedController, TimedSegment, VirtualClock,
};
use proptest::prelude::*;

use crate::common::{close, end_offset, is_hold, offset_after, seg_t};

const START: [f64; 3] = [10.0, -20.0, 30.0];

fn kinematics() -> DeviceKinematics {
    let axis = |n: &str| ControllerAxis::new(n, [-1e6, 1e6], 1000.0, 10_000.0);
    DeviceKinematics::new(vec![axis("x"), axis("y"), axis("z")])
}

/// One axis: segments with |v| ≤ 100, |a/2| ≤ 100, |j| ≤ 100 over ≤ 1 s (so |speed| ≤ 600 and
/// |accel| ≤ 800, inside the limits), each after a gap of 0 or up to 0.5 s.
fn axis_segments() -> impl Strategy<Value = Vec<TimedSegment>> {
    let piece = (
        -100.0..100.0f64,
        -100.0..100.0f64,
        -100.0..100.0f64,
        prop_oneof![Just(0.0), 0.001..1.0f64],
        prop_oneof![Just(0.5), Just(1.0), Just(4.0)],
        prop_oneof![Just(0.0), 0.0..0.5f64],
    );
    prop::collection::vec(piece, 1..6).prop_map(|pieces| {
        let mut t = 0.0;
        pieces
            .into_iter()
            .map(|(v, half_a, j, duration, sw, gap)| {
                t += gap;
                let segment = seg_t(v, half_a, j, duration, sw);
                let timed = TimedSegment { start: t, segment };
                t += segment.duration();
                timed
            })
            .collect()
    })
}

fn plan() -> impl Strategy<Value = DevicePlan> {
    prop::collection::vec(prop::option::of(axis_segments()), 3).prop_filter_map(
        "at least one axis moves",
        |axes| {
            let mut plan = DevicePlan::new("arm");
            for (axis, segments) in axes.into_iter().enumerate() {
                if let Some(segments) = segments {
                    plan = plan.with_axis(axis, segments);
                }
            }
            (!plan.axes.is_empty()).then_some(plan)
        },
    )
}

fn setup(capacity: usize) -> (VirtualClock, Dispatcher, SimulatedController) {
    let time = VirtualClock::new();
    let dispatcher = Dispatcher::new(time.clock()).expect("dispatcher");
    let sim = SimulatedController::new(
        kinematics(),
        time.clock(),
        SimConfig {
            queue_capacity: capacity,
            initial_position: Some(START.to_vec()),
            fault: None,
        },
    )
    .expect("sim");
    dispatcher.add_device("arm", sim.clone()).expect("add");
    (time, dispatcher, sim)
}

/// Closed-form velocity of `axis` at time `t` after the start, from the plan alone: the segment
/// that executes at `t` (a segment ending at `t` has handed over to the next), 0 in a gap.
fn planned_velocity(plan: &DevicePlan, axis: usize, t: f64) -> f64 {
    let Some(a) = plan.axes.iter().find(|a| a.axis == axis) else {
        return 0.0;
    };
    for s in &a.segments {
        let g = s.segment;
        let end = s.start + g.domain_end / g.step_width;
        if s.start <= t && t < end {
            let x = (t - s.start) * g.step_width;
            return g.step_width * (g.b + 2.0 * g.c * x + 3.0 * g.d * x * x);
        }
    }
    0.0
}

/// Closed-form position of `axis` at time `t` after the start, from the plan alone.
fn planned_position(plan: &DevicePlan, axis: usize, t: f64) -> f64 {
    let mut p = START[axis];
    if let Some(a) = plan.axes.iter().find(|a| a.axis == axis) {
        for s in &a.segments {
            if t >= s.start {
                p += offset_after(&s.segment, t - s.start);
            }
        }
    }
    p
}

fn plan_end(plan: &DevicePlan) -> f64 {
    plan.axes
        .iter()
        .filter_map(|a| a.segments.last().map(|s| s.start + s.segment.duration()))
        .fold(0.0, f64::max)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn any_plan_executes_exactly(plan in plan(), capacity in 1usize..5) {
        let (time, dispatcher, sim) = setup(capacity);
        let result = dispatcher.submit(plan.clone()).expect("valid plan");
        time.run_until_idle();
        let report = result.wait().expect("within limits");
        let log = sim.log();
        for a in &plan.axes {
            let executed: Vec<_> = log
                .iter()
                .filter(|e| e.axis == a.axis && !is_hold(&e.segment))
                .collect();
            prop_assert_eq!(executed.len(), a.segments.len());
            let mut p = START[a.axis];
            for (e, s) in executed.iter().zip(&a.segments) {
                prop_assert_eq!(e.segment, s.segment);
                prop_assert!(close(e.start_time, s.start, 1e-9), "{} vs {}", e.start_time, s.start);
                prop_assert!(close(e.start_position, p, 1e-9));
                p += end_offset(&s.segment);
                prop_assert!(close(e.end_position, p, 1e-9));
            }
            prop_assert!(close(report.position[a.axis], p, 1e-9));
        }
        for axis in 0..3 {
            if plan.axes.iter().all(|a| a.axis != axis) {
                prop_assert_eq!(report.position[axis], START[axis]);
            }
        }
        prop_assert!(close(report.finished, plan_end(&plan), 1e-9));
    }

    #[test]
    fn abort_at_any_instant_stops_at_the_closed_form_position(
        plan in plan(),
        capacity in 1usize..5,
        share in 0.0..1.0f64,
    ) {
        let (time, dispatcher, sim) = setup(capacity);
        let result = dispatcher.submit(plan.clone()).expect("valid plan");
        let t = share * plan_end(&plan);
        time.advance_to(t);
        match result.abort() {
            Ok(()) => {
                let Some(Err(MoveError::Aborted { time: at, position, .. })) = result.try_outcome() else {
                    return Err(TestCaseError::fail("abort must resolve at once"));
                };
                prop_assert_eq!(at, t);
                for (axis, &got) in position.iter().enumerate() {
                    let want = planned_position(&plan, axis, t);
                    prop_assert!(close(got, want, 1e-9), "axis {}: {} vs {}", axis, got, want);
                }
                // Coordinated stop: T = max |v_i| / a_max (a_max = 10 000 on every axis), each
                // axis travels v_i·T/2 and all rest at t + T.
                let v: Vec<f64> = (0..3).map(|axis| planned_velocity(&plan, axis, t)).collect();
                let big_t = v.iter().map(|v| v.abs() / 10_000.0).fold(0.0, f64::max);
                let status = gantry_dispatch::MotionController::status(&mut sim.clone());
                if big_t > 0.0 {
                    prop_assert!(status.braking_until.is_some_and(|u| close(u, t + big_t, 1e-12)));
                } else {
                    prop_assert_eq!(status.braking_until, None);
                }
                time.advance_to(t + 10.0);
                let rest = sim.position();
                for axis in 0..3 {
                    let want = position[axis] + v[axis] * big_t / 2.0;
                    prop_assert!(close(rest[axis], want, 1e-9), "axis {}: {} vs {}", axis, rest[axis], want);
                }
            }
            // t = 0 of an all-zero-length plan, or t at the very end: already finished.
            Err(_) => prop_assert!(result.try_outcome().is_some_and(|o| o.is_ok())),
        }
        prop_assert!(result.abort().is_err(), "resolves once");
    }
}

/// Any floats at all, on purpose: NaN, infinities, subnormals, huge values.
fn wild() -> impl Strategy<Value = f64> {
    prop_oneof![
        12 => 0.0..10.0f64,
        4 => -10.0..0.0f64,
        1 => any::<f64>(),
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(0.0),
        1 => Just(1e-320),
        1 => Just(1e300),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn arbitrary_numbers_are_refused_or_resolve_never_panic(
        fields in prop::collection::vec((wild(), wild(), wild(), wild(), wild(), wild()), 1..4),
        capacity in 1usize..3,
    ) {
        let (time, dispatcher, _sim) = setup(capacity);
        // The last number is the gap before the segment (negative: an overlap).
        let mut t = 0.0;
        let segments = fields
            .into_iter()
            .map(|(b, c, d, domain_end, step_width, gap)| {
                let segment = gantry_dispatch::InterpolationSegment { b, c, d, domain_end, step_width };
                let start = t + gap;
                t = start + segment.duration();
                TimedSegment { start, segment }
            })
            .collect();
        if let Ok(result) = dispatcher.submit(DevicePlan::new("arm").with_axis(0, segments)) {
            time.run_until_idle();
            prop_assert!(result.try_outcome().is_some(), "a dispatched move always resolves");
        }
    }
}
