//! Bad input is refused with a typed error before anything reaches a device; nothing panics.

use gantry_dispatch::{
    AxisPlan, Clock, ClockError, ControllerAxis, ControllerError, DeviceKinematics, DevicePlan,
    DispatchError, InterpolationSegment, MotionController, MoveOrder, SegmentProblem, SimConfig,
    SimulatedController, Start, TimedSegment,
};

use crate::common::{rig, seg_t, xyz};

fn at(start: f64, segment: InterpolationSegment) -> TimedSegment {
    TimedSegment { start, segment }
}

#[test]
fn invalid_plans_are_refused_with_the_reason() {
    let r = rig(&[("arm", 2)]);
    let ok = seg_t(10.0, 0.0, 0.0, 1.0, 1.0);
    let submit = |plan: DevicePlan| r.dispatcher.submit(plan).map(|_| ());
    assert!(matches!(
        submit(DevicePlan::new("arm")),
        Err(DispatchError::EmptyPlan { .. })
    ));
    assert!(matches!(
        submit(DevicePlan::new("arm").with_axis(0, Vec::new())),
        Err(DispatchError::EmptyPlan { .. })
    ));
    assert!(matches!(
        submit(DevicePlan::new("nobody").with_axis(0, vec![at(0.0, ok)])),
        Err(DispatchError::UnknownDevice { .. })
    ));
    assert!(matches!(
        submit(DevicePlan::new("arm").with_axis(3, vec![at(0.0, ok)])),
        Err(DispatchError::UnknownAxis {
            axis: 3,
            axes: 3,
            ..
        })
    ));
    assert!(matches!(
        submit(
            DevicePlan::new("arm")
                .with_axis(0, vec![at(0.0, ok)])
                .with_axis(0, vec![at(2.0, ok)])
        ),
        Err(DispatchError::DuplicateAxis { axis: 0, .. })
    ));
    for bad in [
        InterpolationSegment { b: f64::NAN, ..ok },
        InterpolationSegment {
            d: f64::INFINITY,
            ..ok
        },
        InterpolationSegment {
            step_width: 0.0,
            ..ok
        },
        InterpolationSegment {
            step_width: -1.0,
            ..ok
        },
        InterpolationSegment {
            domain_end: -1.0,
            ..ok
        },
        InterpolationSegment {
            domain_end: f64::NAN,
            ..ok
        },
        InterpolationSegment {
            step_width: 1e-320,
            ..ok
        },
    ] {
        let err = submit(DevicePlan::new("arm").with_axis(0, vec![at(0.0, ok), at(1.0, bad)]))
            .expect_err("refused");
        assert!(
            matches!(err, DispatchError::InvalidSegment { index: 1, .. }),
            "{bad:?}: {err}"
        );
        assert!(!err.to_string().ends_with('.'));
    }
    for start in [f64::NAN, -1.0, f64::INFINITY] {
        assert!(matches!(
            submit(DevicePlan::new("arm").with_axis(0, vec![at(start, ok)])),
            Err(DispatchError::InvalidStart { .. })
        ));
    }
    let err = submit(DevicePlan::new("arm").with_axis(0, vec![at(0.0, ok), at(0.5, ok)]))
        .expect_err("overlap");
    assert!(
        matches!(err, DispatchError::OverlappingSegments { index: 1, overlap, .. } if (overlap - 0.5).abs() < 1e-12)
    );

    let order = |d: &str| MoveOrder::from(DevicePlan::new(d).with_axis(0, vec![at(0.0, ok)]));
    assert!(matches!(
        r.dispatcher.submit_group(Vec::new(), Start::Now),
        Err(DispatchError::EmptyGroup)
    ));
    assert!(matches!(
        r.dispatcher
            .submit_group(vec![order("arm"), order("arm")], Start::Now),
        Err(DispatchError::DeviceTwiceInGroup { .. })
    ));
    assert!(matches!(
        r.dispatcher
            .submit_group(vec![order("arm")], Start::At(f64::NAN)),
        Err(DispatchError::InvalidStartInstant { .. })
    ));
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert!(matches!(
            r.dispatcher
                .submit_group(vec![order("arm")], Start::Exactly(bad)),
            Err(DispatchError::InvalidStartInstant { .. })
        ));
    }
    r.time.run_until_idle();
    assert!(r.devices[0].log().is_empty(), "nothing reached the device");
    assert!(r.dispatcher.is_idle());
}

#[test]
fn invalid_devices_and_clocks_are_refused() {
    let r = rig(&[("arm", 2)]);
    let clock = r.time.clock();
    let sim = |kin: DeviceKinematics, config: SimConfig| {
        SimulatedController::new(kin, clock.clone(), config)
    };
    for axis in [
        ControllerAxis::new("x", [10.0, 0.0], 1.0, 1.0),
        ControllerAxis::new("x", [0.0, f64::NAN], 1.0, 1.0),
        ControllerAxis::new("x", [0.0, 1.0], 0.0, 1.0),
        ControllerAxis::new("x", [0.0, 1.0], 1.0, f64::INFINITY),
    ] {
        assert!(matches!(
            sim(DeviceKinematics::new(vec![axis]), SimConfig::default()),
            Err(ControllerError::InvalidArgument { .. })
        ));
    }
    for config in [
        SimConfig {
            queue_capacity: 0,
            ..SimConfig::default()
        },
        SimConfig {
            initial_position: Some(vec![1.0]),
            ..SimConfig::default()
        },
        SimConfig {
            initial_position: Some(vec![-1.0, 0.0, 0.0]),
            ..SimConfig::default()
        },
    ] {
        assert!(matches!(
            sim(xyz(), config),
            Err(ControllerError::InvalidArgument { .. })
        ));
    }
    let extra = sim(xyz(), SimConfig::default()).expect("sim");
    assert!(matches!(
        r.dispatcher.add_device("arm", extra),
        Err(DispatchError::DuplicateDevice { .. })
    ));
    assert!(matches!(
        Clock::scaled(0.0),
        Err(ClockError::InvalidScale { .. })
    ));
    assert!(matches!(
        Clock::scaled(f64::NAN),
        Err(ClockError::InvalidScale { .. })
    ));
    // Time never runs backwards and NaN is ignored.
    r.time.advance_to(2.0);
    assert_eq!(r.time.advance_to(f64::NAN), 2.0);
    assert_eq!(r.time.advance_to(1.0), 2.0);
}

#[test]
fn controllers_refuse_bad_calls_without_panicking() {
    let r = rig(&[("arm", 1)]);
    let mut sim = r.devices[0].clone();
    let ok = seg_t(1.0, 0.0, 0.0, 1.0, 1.0);
    assert!(matches!(
        sim.queue(7, ok),
        Err(ControllerError::UnknownAxis { axis: 7, axes: 3 })
    ));
    assert!(matches!(
        sim.queue(0, InterpolationSegment { c: f64::NAN, ..ok }),
        Err(ControllerError::InvalidSegment {
            axis: 0,
            reason: SegmentProblem::Coefficients { .. }
        })
    ));
    assert!(matches!(
        sim.queue(0, InterpolationSegment { step_width: 0.0, ..ok }),
        Err(ControllerError::InvalidSegment {
            axis: 0,
            reason: SegmentProblem::StepWidth(w)
        }) if w == 0.0
    ));
    sim.queue(0, ok).expect("first");
    assert!(matches!(
        sim.queue(0, ok),
        Err(ControllerError::QueueFull { capacity: 1, .. })
    ));
    assert!(matches!(
        sim.start(f64::NAN),
        Err(ControllerError::InvalidArgument { .. })
    ));
    sim.clear_pending().expect("clear");
    assert_eq!(sim.status().unfinished, vec![0, 0, 0]);
    let _ = AxisPlan {
        axis: 0,
        segments: Vec::new(),
    };
}
