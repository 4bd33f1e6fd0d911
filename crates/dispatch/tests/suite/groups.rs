//! Groups (§3.1.14 Synchronization): the statements of one request start together, at one
//! instant, once every device is free and has accepted its first segments.

use gantry_dispatch::{
    ControllerError, ControllerStatus, DeviceKinematics, DevicePlan, DispatchEvent, DispatchState,
    InterpolationSegment, MotionController, MoveError, MoveOrder, SimConfig, SimulatedController,
    Start,
};

use crate::common::{close, is_hold, rig, seg_t, xyz};

fn plan(device: &str, v: f64, seconds: f64) -> MoveOrder {
    DevicePlan::new(device)
        .with_contiguous_axis(0, &[seg_t(v, 0.0, 0.0, seconds, 1.0)])
        .into()
}

#[test]
fn group_starts_all_devices_at_one_instant_once_every_device_is_free() {
    let r = rig(&[("a", 1), ("b", 2), ("c", 16)]);
    let events = r.dispatcher.subscribe();
    // b is busy until t = 2.
    let busy = r.dispatcher.submit(plan("b", 10.0, 2.0)).expect("busy");
    r.time.advance_to(0.5);
    let group = r
        .dispatcher
        .submit_group(
            vec![
                plan("a", 50.0, 1.0),
                plan("b", -50.0, 1.0),
                plan("c", 20.0, 3.0),
            ],
            Start::Now,
        )
        .expect("group");
    r.time.advance_to(1.5);
    for m in &group {
        assert_eq!(m.status().state, DispatchState::Waiting, "{}", m.device());
    }
    assert_eq!(
        r.devices[0].position()[0],
        100.0,
        "a must not move off before b is free"
    );
    assert!(r.devices[2].log().is_empty());
    r.time.run_until_idle();
    assert_eq!(busy.wait().expect("busy ok").finished, 2.0);
    let reports: Vec<_> = group.iter().map(|m| m.wait().expect("member ok")).collect();
    for report in &reports {
        assert_eq!(report.started, 2.0, "{}", report.device);
    }
    // Every controller's first group segment began at the same instant.
    for (i, sim) in r.devices.iter().enumerate() {
        let first = sim
            .log()
            .into_iter()
            .filter(|e| !is_hold(&e.segment) && e.start_time >= 2.0)
            .map(|e| e.start_time)
            .next();
        assert_eq!(first, Some(2.0), "device {i}");
    }
    let started: Vec<f64> = events
        .try_iter()
        .filter_map(|e| match e {
            DispatchEvent::Started { id, time, .. } if group.iter().any(|m| m.id() == id) => {
                Some(time)
            }
            _ => None,
        })
        .collect();
    assert_eq!(started, vec![2.0, 2.0, 2.0]);
    assert!(close(reports[0].position[0], 150.0, 1e-9));
    assert!(close(reports[1].position[0], 100.0 + 20.0 - 50.0, 1e-9));
    assert!(close(reports[2].position[0], 160.0, 1e-9));
    assert_eq!(reports[2].finished, 5.0);
}

#[test]
fn group_members_move_in_parallel() {
    let r = rig(&[("a", 2), ("b", 2)]);
    let group = r
        .dispatcher
        .submit_group(
            vec![plan("a", 50.0, 1.0), plan("b", -50.0, 1.0)],
            Start::Now,
        )
        .expect("group");
    r.time.advance_to(0.5);
    assert!(close(r.devices[0].position()[0], 125.0, 1e-9));
    assert!(close(r.devices[1].position()[0], 75.0, 1e-9));
    r.time.run_until_idle();
    for m in &group {
        assert_eq!(m.wait().expect("ok").finished, 1.0);
    }
}

#[test]
fn start_at_delays_the_group_to_that_instant() {
    let r = rig(&[("a", 2), ("b", 2)]);
    let group = r
        .dispatcher
        .submit_group(
            vec![plan("a", 50.0, 1.0), plan("b", 50.0, 0.5)],
            Start::At(1.25),
        )
        .expect("group");
    r.time.advance_to(1.0);
    assert!(group
        .iter()
        .all(|m| m.status().state == DispatchState::Waiting));
    r.time.run_until_idle();
    for m in &group {
        assert_eq!(m.wait().expect("ok").started, 1.25);
    }
}

/// A controller that accepts nothing: its configuration fails.
struct Refusing(SimulatedController);

impl MotionController for Refusing {
    fn kinematics(&self) -> DeviceKinematics {
        self.0.kinematics()
    }
    fn status(&mut self) -> ControllerStatus {
        self.0.status()
    }
    fn queue(
        &mut self,
        _axis: usize,
        _segment: InterpolationSegment,
    ) -> Result<(), ControllerError> {
        Err(ControllerError::Device {
            message: "drive not referenced".into(),
        })
    }
    fn start(&mut self, at: f64) -> Result<(), ControllerError> {
        self.0.start(at)
    }
    fn stop(&mut self) -> Result<f64, ControllerError> {
        self.0.stop()
    }
}

#[test]
fn group_with_a_refusing_controller_moves_no_device() {
    let r = rig(&[("a", 2), ("c", 2)]);
    let bad = SimulatedController::new(xyz(), r.time.clock(), SimConfig::default()).expect("sim");
    r.dispatcher.add_device("bad", Refusing(bad)).expect("add");
    let group = r
        .dispatcher
        .submit_group(
            vec![
                plan("a", 50.0, 1.0),
                plan("bad", 50.0, 1.0),
                plan("c", 50.0, 1.0),
            ],
            Start::Now,
        )
        .expect("group");
    r.time.run_until_idle();
    assert!(matches!(
        group[1].wait(),
        Err(MoveError::ControllerRejected { device, source: ControllerError::Device { .. } }) if device == "bad"
    ));
    for m in [&group[0], &group[2]] {
        assert!(matches!(
            m.wait(),
            Err(MoveError::GroupMemberFailed { failed_device, .. }) if failed_device == "bad"
        ));
    }
    for sim in &r.devices {
        assert!(sim.log().is_empty(), "no device of the group moved");
        assert_eq!(sim.position(), vec![100.0, 50.0, 20.0]);
    }
    // The devices are free for the next request.
    let next = r.dispatcher.submit(plan("a", 10.0, 1.0)).expect("next");
    r.time.run_until_idle();
    assert!(next.wait().is_ok());
}

/// One busy scenario: a group, a queued follow-up, a pause/resume, an abort.
fn scenario() -> (
    Vec<DispatchEvent>,
    Vec<Vec<gantry_dispatch::ExecutedSegment>>,
) {
    let r = rig(&[("a", 1), ("b", 2), ("c", 3)]);
    let events = r.dispatcher.subscribe();
    let group = r
        .dispatcher
        .submit_group(
            vec![
                plan("a", 30.0, 1.3),
                plan("b", -20.0, 0.7),
                plan("c", 10.0, 2.1),
            ],
            Start::Now,
        )
        .expect("group");
    let follow = r
        .dispatcher
        .submit(
            MoveOrder::new(
                DevicePlan::new("b").with_contiguous_axis(1, &[seg_t(5.0, 1.0, 0.5, 1.9, 2.0)]),
            )
            .with_replanner(|req: &gantry_dispatch::ReplanRequest| {
                Ok(DevicePlan::new("b")
                    .with_contiguous_axis(
                        1,
                        &[seg_t(-5.0, 0.0, 0.0, 0.4 + req.position[1] * 1e-3, 1.0)],
                    )
                    .axes)
            }),
        )
        .expect("follow");
    r.time.advance_to(1.1);
    follow.pause().expect("pause");
    r.time.advance_to(1.6);
    follow.resume().expect("resume");
    group[2].abort().expect("abort");
    r.time.run_until_idle();
    let logs = r.devices.iter().map(SimulatedController::log).collect();
    (events.try_iter().collect(), logs)
}

#[test]
fn equal_requests_in_an_equal_state_dispatch_identically() {
    let (events_1, logs_1) = scenario();
    let (events_2, logs_2) = scenario();
    assert!(events_1.len() > 10);
    assert_eq!(events_1, events_2);
    assert_eq!(logs_1, logs_2);
}
