//! Faults in the middle of things (issue 16, "Faults and concurrency"): every fault kind of the
//! simulated controller — the latched stall, encoder and drive faults, and a segment the controller
//! refuses — injected in the middle of a plain move, of a push and of a plate transfer. For each:
//!
//! * the statement whose motion the device was running resolves exactly once, failed, with the
//!   fault in its reason (and keeps that outcome while the clock runs on); a statement whose push
//!   of another body is cut by that body's fault is planned again from where it came to rest and
//!   resolves done or failed;
//! * the engine takes where the device really came to rest as truth: its timeline and what the
//!   controllers ran are one motion (`assert_same_motion`), braking included;
//! * nothing drives into the stopped body: requests submitted afterwards — one sent through where
//!   the faulted body stands — run or are refused cleanly, and what ran passes the checker;
//! * no deadlock and no lost result: the whole matrix runs under a timeout and every handle has
//!   resolved at the end.

use std::time::Duration;

use gantry_dispatch::{FailCause, InjectedFault, InjectedKind, InjectedRejection, VirtualClock};
use gantry_engine::{
    Config, Engine, LiveEngine, MoveFailure, MoveHandle, MoveReason, MoveState, StopCause,
};
use gantry_geometry::default_scene;

use crate::checker::position;
use crate::live::finish_and_check;

/// What is injected.
#[derive(Clone, Copy, Debug)]
enum Fault {
    Latched(InjectedKind),
    Rejected,
}

impl Fault {
    const ALL: [Fault; 4] = [
        Fault::Latched(InjectedKind::Stall),
        Fault::Latched(InjectedKind::Encoder),
        Fault::Latched(InjectedKind::Drive),
        Fault::Rejected,
    ];

    /// A word the failed statement's reason must contain.
    fn word(self) -> &'static str {
        match self {
            Fault::Latched(k) => k.word(),
            Fault::Rejected => "refused",
        }
    }
}

/// Where it is injected: the request, the device that faults, and when (a fraction of the span of
/// the step named, or of the whole statement).
struct Context {
    name: &'static str,
    request: &'static str,
    device: &'static str,
    step: Option<&'static str>,
    /// Whether `device` is the one the request addresses (its statement must then fail).
    device_addressed: bool,
    /// The instant, where the middle of the statement is not one at which the device moves.
    at: Option<f64>,
}

const CONTEXTS: [Context; 3] = [
    // liha from home to x = 600: a plain move of one arm.
    Context {
        name: "mid-move",
        request: "move liha x=600mm",
        device: "liha",
        step: None,
        device_addressed: true,
        at: None,
    },
    // liha to x = 900 pushes roma and mca96 along the rail first: roma faults while pushed (at
    // 0.1 s it is on its way, `live_abort_in_the_middle_of_a_push`).
    Context {
        name: "mid-push",
        request: "move liha x=900mm",
        device: "roma",
        step: None,
        device_addressed: false,
        at: Some(0.1),
    },
    // The plate transfer; roma faults half way through carrying the plate.
    Context {
        name: "mid-transfer",
        request: "move plate_1, site_g23_2",
        device: "roma",
        step: Some("carry"),
        device_addressed: true,
        at: None,
    },
];

fn live() -> (VirtualClock, LiveEngine) {
    let time = VirtualClock::new();
    let engine = Engine::new(default_scene(), Config::default()).expect("the default deck");
    let live = LiveEngine::simulated(engine, time.clock()).expect("simulated deck");
    (time, live)
}

/// The instant to inject at: the middle of the device's motion in the statement (or in its step).
fn middle(live: &LiveEngine, c: &Context) -> f64 {
    let report = live.report();
    let spans: Vec<(f64, f64)> = report
        .moves
        .iter()
        .filter(|m| c.step.is_none() || m.step.as_deref() == c.step)
        .map(|m| (m.start, m.end))
        .collect();
    assert!(
        !spans.is_empty(),
        "{}: no step {:?} in the plan",
        c.name,
        c.step
    );
    let start = spans.iter().map(|s| s.0).fold(f64::INFINITY, f64::min);
    let end = spans.iter().map(|s| s.1).fold(f64::NEG_INFINITY, f64::max);
    0.5 * (start + end)
}

fn one_case(fault: Fault, c: &Context) {
    let what = format!("{fault:?} {}", c.name);
    let (time, live) = live();
    let moves = live.submit(c.request).expect("the request plans");
    let at = c.at.unwrap_or_else(|| middle(&live, c));
    let sim = live
        .simulated_controller(c.device)
        .expect("a simulated device");
    match fault {
        Fault::Latched(kind) => sim.inject_fault(InjectedFault {
            time: at,
            axis: Some(0),
            kind,
            reason: format!("issue 16 {}", c.name),
        }),
        // A refusal comes on the next refill of the device's queue, which may be long after `at`
        // or never (the rest of the motion queued already): it is armed just after the start, so
        // the first refill while the device runs is refused.
        Fault::Rejected => sim.inject_rejection(InjectedRejection {
            time: live
                .report()
                .moves
                .iter()
                .map(|m| m.start)
                .fold(f64::INFINITY, f64::min)
                + 1e-3,
            axis: None,
            reason: format!("issue 16 {}", c.name),
        }),
    }
    // Just before the fault the device moves and the statement has not ended.
    let at = if matches!(fault, Fault::Rejected) {
        3e-3
    } else {
        at
    };
    time.advance_to(at - 2e-3);
    let before = sim.position();
    time.advance_to(at - 1e-3);
    assert_ne!(
        before,
        sim.position(),
        "{what}: {} does not move at the fault",
        c.device
    );
    assert!(
        moves.iter().all(|h| h.try_outcome().is_none()),
        "{what}: a statement ended before the fault"
    );
    time.run_until_idle();
    let failed: Vec<&MoveHandle> = moves
        .iter()
        .filter(|h| h.status().state == MoveState::Failed)
        .collect();
    let statuses: Vec<_> = moves.iter().map(|h| h.status()).collect();
    if c.device_addressed {
        assert!(
            !failed.is_empty(),
            "{what}: no statement failed: {statuses:?}"
        );
    } else {
        // The pushed body is not the one addressed: its stop takes the statement's motion away and
        // the engine plans it again from where roma came to rest — done, or failed with the fault.
        assert!(
            moves.iter().all(|h| h.try_outcome().is_some()),
            "{what}: unresolved after the fault: {statuses:?}"
        );
    }
    for h in &failed {
        match h.try_outcome() {
            Some(Err(MoveFailure::Failed { reason, .. })) => {
                let reason = reason.to_string();
                assert!(reason.contains(fault.word()), "{what}: {reason}");
            }
            other => panic!("{what}: a failed statement's outcome is {other:?}"),
        }
    }
    // Requests afterwards: the same device on, another arm through where it stands.
    let mut later = Vec::new();
    for r in [
        format!("move {} x=400mm", c.device),
        "move liha x=1000mm".to_owned(),
        "move roma x=300mm".to_owned(),
    ] {
        if let Ok(hs) = live.submit(&r) {
            later.extend(hs);
        }
    }
    let ran = finish_and_check(&time, &live);
    // Exactly once: the failed statements kept their outcome, and every handle has one.
    for h in &failed {
        assert!(
            matches!(h.try_outcome(), Some(Err(MoveFailure::Failed { .. }))),
            "{what}: the failure changed"
        );
    }
    for h in moves.iter().chain(&later) {
        assert!(
            h.try_outcome().is_some(),
            "{what}: {} never resolved",
            h.id()
        );
    }
    let failed_in_report = ran["moves"]
        .as_array()
        .expect("moves")
        .iter()
        .filter(|m| m["outcome"] == "failed")
        .count();
    let failed_handles = moves
        .iter()
        .chain(&later)
        .filter(|h| matches!(h.try_outcome(), Some(Err(MoveFailure::Failed { .. }))))
        .count();
    assert_eq!(
        failed_in_report, failed_handles,
        "{what}: the report of what ran and the handles disagree on failures"
    );
}

#[test]
fn every_fault_kind_mid_move_mid_push_and_mid_transfer_resolves_once_and_never_collides() {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let run = std::panic::catch_unwind(|| {
            for c in &CONTEXTS {
                for fault in Fault::ALL {
                    // A plain move's few segments fit the controller's queue of four at its start:
                    // nothing is queued while it runs, so a refusal cannot come mid-move (the
                    // dispatcher's test `a_segment_refused_in_the_middle_of_a_move…` feeds a longer
                    // one); pushes and transfers are fed while they run.
                    if matches!(fault, Fault::Rejected) && c.name == "mid-move" {
                        continue;
                    }
                    one_case(fault, c);
                }
            }
        });
        let _ = tx.send(run);
    });
    match rx.recv_timeout(Duration::from_secs(300)) {
        Ok(Ok(())) => {}
        Ok(Err(panic)) => std::panic::resume_unwind(panic),
        Err(_) => panic!("the fault matrix did not finish within 300 s: a deadlock"),
    }
}

/// A segment refused while the engine extends a running move (soak seed 1, cases 578, 848, 998,
/// 1594, 1793: `submit` returned an internal error although the request was in the timeline).
/// roma runs from x = 600 to 1000 with liha following it to 700 (liha may only pass 700 once roma
/// is at ≥ 848.2, 148.2 mm of clearance); mid-way a request appends `move roma x=1050mm` to roma's
/// running move, and roma's controller refuses the appended segment. Then:
///
/// * `submit` succeeds; the dispatcher stopped roma at the present, so both of roma's statements
///   lose their motion and fail, once, with the refusal as the typed reason (`Stopped` at that
///   instant, `ControllerRejected`), reporting where roma's controller says it came to rest;
/// * liha's statement, which depended on roma's move, is planned again (or held) and never comes
///   within 148.2 mm of roma on the controllers;
/// * the engine's timeline and what the controllers ran are one motion, braking included.
#[test]
fn a_refused_extension_in_the_middle_of_a_live_run_stops_the_device_and_fails_its_statements() {
    let (time, live) = live();
    let setup = live.submit("move roma x=600mm").expect("setup plans");
    time.run_until_idle();
    setup[0].wait().expect("setup runs");
    let t0 = time.now();
    let moves = live
        .submit("move roma x=1000mm; move liha x=700mm")
        .expect("the request plans");
    let t1 = t0 + 0.2;
    time.advance_to(t1);
    let sim = live
        .simulated_controller("roma")
        .expect("roma is simulated");
    // roma is under way (its queue has room: the refusal comes on the extension itself).
    let x1 = sim.position()[0];
    assert!(x1 > 600.0 + 1.0 && x1 < 1000.0 - 1.0, "roma at {x1}");
    sim.inject_rejection(InjectedRejection {
        time: t1,
        axis: None,
        reason: "issue 16 refused extension".into(),
    });
    let more = live
        .submit("move roma x=1050mm")
        .expect("a refused extension is a stop, not an error of the request");
    let handles: Vec<&MoveHandle> = moves.iter().chain(&more).collect();
    time.advance_to(t1 + 0.5);
    // roma's controller log: the braking it ran from the refusal (the simulator's own record).
    let log = sim.log();
    let braking = log
        .iter()
        .find(|e| e.axis == 0 && e.braking)
        .expect("roma braked");
    assert!((braking.start_time - t1).abs() < 1e-9, "{braking:?}");
    for h in [&moves[0], &more[0]] {
        match h.try_outcome() {
            Some(Err(MoveFailure::Failed {
                reason, position, ..
            })) => {
                match *reason {
                    MoveReason::Stopped {
                        ref body,
                        time,
                        cause:
                            StopCause::Failed {
                                cause: FailCause::ControllerRejected { ref message },
                                ..
                            },
                    } => {
                        assert_eq!(body, "roma");
                        assert!((time - t1).abs() < 1e-9, "stopped at {time}");
                        assert!(message.contains("issue 16 refused extension"), "{message}");
                    }
                    ref other => panic!("{}: failed for another reason: {other}", h.id()),
                }
                assert!(
                    (position[0] - braking.end_position).abs() < 1e-6,
                    "{} reports roma at {position:?}, its controller braked to {}",
                    h.id(),
                    braking.end_position
                );
            }
            other => panic!("{}: expected the refusal, got {other:?}", h.id()),
        }
    }
    let ran = finish_and_check(&time, &live);
    // Exactly once: the failures stand, and liha's statement has resolved too.
    for h in [&moves[0], &more[0]] {
        assert!(matches!(
            h.try_outcome(),
            Some(Err(MoveFailure::Failed { .. }))
        ));
    }
    for h in &handles {
        assert!(h.try_outcome().is_some(), "{} never resolved", h.id());
    }
    let end = ran["makespan"].as_f64().expect("makespan");
    let steps = 4000;
    for i in 0..=steps {
        let t = end * i as f64 / steps as f64;
        let gap = position(&ran, "roma", "x", t).expect("roma x")
            - position(&ran, "liha", "x", t).expect("liha x");
        assert!(
            gap >= 148.2 - 1e-6,
            "liha came within {gap} mm of roma at t = {t}"
        );
    }
}

/// A statement of a channel that counts on an earlier statement moving its arm (soak seed 1, cases
/// 1473, 1668: after a stop they ended "done" short of their target). `move liha x=600mm` runs;
/// `move liha/1 x=600mm z=150mm` is planned behind it and only lowers the channel, since liha will
/// already stand at x = 600 (liha/1 sits at liha's x). liha is stopped half way — by an abort, or
/// by a stall — so liha/1's statement no longer reaches x = 600 as planned: it is planned again (it
/// moves liha itself) and ends done, with liha/1 at x = 600, z = 150 on the controllers.
#[test]
fn a_channel_statement_whose_arm_move_is_stopped_is_planned_again_and_reaches_its_target() {
    for stop in ["abort", "stall"] {
        let (time, live) = live();
        let arm = live
            .submit("move liha x=600mm")
            .expect("the arm move plans");
        let channel = live
            .submit("move liha/1 x=600mm z=150mm")
            .expect("the channel move plans");
        let t = 0.2;
        match stop {
            "abort" => {
                time.advance_to(t);
                arm[0].abort().expect("abort the arm move");
            }
            _ => {
                live.simulated_controller("liha")
                    .expect("liha is simulated")
                    .inject_fault(InjectedFault {
                        time: t,
                        axis: Some(0),
                        kind: InjectedKind::Stall,
                        reason: "issue 16 channel".into(),
                    });
                time.advance_to(t + 0.01);
            }
        }
        // liha was stopped short of 600 (it runs at most 1000 mm/s from x = 104.5).
        let ran = finish_and_check(&time, &live);
        assert!(
            matches!(arm[0].try_outcome(), Some(Err(_))),
            "{stop}: the arm move did not end short: {:?}",
            arm[0].status()
        );
        match channel[0].try_outcome() {
            Some(Ok(done)) => {
                assert!((done.position[0] - 600.0).abs() < 1e-6, "{stop}: {done:?}");
                assert!((done.position[2] - 150.0).abs() < 1e-6, "{stop}: {done:?}");
            }
            other => panic!("{stop}: the channel move ended {other:?}"),
        }
        let end = ran["makespan"].as_f64().expect("makespan");
        let x = position(&ran, "liha/1", "x", end).expect("liha/1 x");
        let z = position(&ran, "liha/1", "z", end).expect("liha/1 z");
        assert!((x - 600.0).abs() < 1e-6, "{stop}: liha/1 ran to x = {x}");
        assert!((z - 150.0).abs() < 1e-6, "{stop}: liha/1 ran to z = {z}");
    }
}

/// A drift (issue 16, "drift"): where it is injected, which axis drifts, and the two runs of
/// statements it is injected between (the drift begins at the axis' next standstill, so it is
/// injected in the middle of the first and runs on the second).
struct DriftContext {
    name: &'static str,
    requests: [&'static str; 2],
    device: &'static str,
    /// The drifting axis: its name and its index on the device's controller.
    axis: (&'static str, usize),
    /// The step of the first request in whose middle the drift is injected (the whole request
    /// when `None`); the axis stands still at its end and moves from there to the end of the step
    /// `drifts_in` of the second request (the whole request when `None`).
    inject_in: Option<&'static str>,
    drifts_in: Option<&'static str>,
    /// Whether the drifting device is the one the second request addresses.
    device_addressed: bool,
}

const DRIFTS: [DriftContext; 3] = [
    // liha out to x = 600 and back to 300: injected on the way out, it drifts on the way back.
    DriftContext {
        name: "mid-move",
        requests: ["move liha x=600mm", "move liha x=300mm"],
        device: "liha",
        axis: ("x", 0),
        inject_in: None,
        drifts_in: None,
        device_addressed: true,
    },
    // liha pushes roma along the rail to make room for x = 880, then for 895 (roma alone: mca96 stays clear): injected while roma
    // is pushed the first time, it drifts on the second push.
    DriftContext {
        name: "mid-push",
        requests: ["move liha x=880mm", "move liha x=895mm"],
        device: "roma",
        axis: ("x", 0),
        inject_in: None,
        drifts_in: None,
        device_addressed: false,
    },
    // The plate transfer: injected on roma's x while the gripper lowers onto the plate (x stands
    // still), it drifts while roma carries the plate.
    DriftContext {
        name: "mid-transfer",
        requests: ["move plate_1, site_g23_2", ""],
        device: "roma",
        axis: ("x", 0),
        inject_in: Some("approach"),
        drifts_in: Some("carry"),
        device_addressed: true,
    },
];

/// The following-error limit the drift tests give the drifting controller (mm).
const DRIFT_LIMIT: f64 = 0.5;

/// `[start, end]` of the moves of `report` whose request is `request` (and whose step is `step`).
fn window(report: &serde_json::Value, request: &str, step: Option<&str>) -> [f64; 2] {
    let mut w = [f64::INFINITY, f64::NEG_INFINITY];
    for m in report["moves"].as_array().expect("moves") {
        if m["request"] == request && step.is_none_or(|s| m["step"] == s) {
            w = [
                w[0].min(m["start"].as_f64().expect("start")),
                w[1].max(m["end"].as_f64().expect("end")),
            ];
        }
    }
    assert!(w[0] <= w[1], "no move `{request}` {step:?} in the plan");
    w
}

/// The first instant in `[from, to]` at which the planned `body.axis` is `reach` away from where
/// it was at `from` (it moves monotonically there), by bisection on the plan.
fn reaches(
    plan: &serde_json::Value,
    body: &str,
    axis: &str,
    [from, to]: [f64; 2],
    reach: f64,
) -> Option<f64> {
    let at = |t: f64| position(plan, body, axis, t).expect("planned position");
    let c0 = at(from);
    if (at(to) - c0).abs() < reach {
        return None;
    }
    let (mut lo, mut hi) = (from, to);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if (at(mid) - c0).abs() >= reach {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(hi)
}

/// The boundaries of `body`'s planned pieces (any axis of its origin) in `(from, to]`, in order:
/// the instants at which its controller ends a segment and the engine reads it.
fn piece_ends(plan: &serde_json::Value, body: &str, [from, to]: [f64; 2]) -> Vec<f64> {
    let b = crate::tips::body(plan, body);
    let mut ends: Vec<f64> = ["x", "y", "z"]
        .iter()
        .flat_map(|a| b["origin"][a].as_array().cloned().unwrap_or_default())
        .map(|p| p["t1"].as_f64().expect("t1"))
        .filter(|&t| t > from + 1e-9 && t <= to + 1e-9)
        .collect();
    ends.sort_by(f64::total_cmp);
    ends.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    ends
}

/// The planned velocity of `body.axis` just before `t`, from backward differences of the plan
/// (Richardson: exact for the plan's pieces of degree ≤ 2, whatever piece follows `t`).
fn velocity_before(plan: &serde_json::Value, body: &str, axis: &str, t: f64) -> f64 {
    let p = |dt: f64| position(plan, body, axis, t - dt).expect("planned");
    let back = |h: f64| (p(0.0) - p(h)) / h;
    2.0 * back(5e-4) - back(1e-3)
}

/// Where `device` comes to rest when it brakes at `t` by the coordinated stop of its own axes
/// (each within its `a_max`, all at rest after the longest of `|v|/a_max`), its drifting `axis`
/// really at `real` and moving at `1 − fraction` times the plan's velocity, the others as planned.
fn braked_rest(
    plan: &serde_json::Value,
    device: &str,
    (axis, real, fraction): (&str, f64, f64),
    t: f64,
) -> (f64, f64) {
    let scene = default_scene();
    let body = scene
        .body(scene.body_id(device).expect("the device"))
        .clone();
    let v_axis = (1.0 - fraction) * velocity_before(plan, device, axis, t);
    let mut duration = 0.0f64;
    for (name, a) in [
        ("x", gantry_geometry::Axis::X),
        ("y", gantry_geometry::Axis::Y),
        ("z", gantry_geometry::Axis::Z),
    ] {
        if let Some(l) = body.axis(a) {
            let v = if name == axis {
                v_axis
            } else {
                velocity_before(plan, device, name, t)
            };
            duration = duration.max(v.abs() / l.a_max);
        }
    }
    (real + 0.5 * v_axis * duration, duration)
}

/// One drift case. Below the limit (`latched == false`: `fraction` of the stretch's travel), the
/// drift shows at the first end of a planned piece after it began at which the controller is
/// more than 1e-6 mm off the plan: there the engine takes the controller's position and velocity
/// as truth, brakes the device (the stop ends the drift) and plans the statement again from where
/// it comes to rest, so it ends done at its planned end. Past the limit (`fraction` such that the
/// error reaches the limit inside the stretch's first piece, before any reading), the controller
/// latches a following error and brakes, and the statement fails with it.
fn one_drift_case(c: &DriftContext, fraction: f64, latched: bool) {
    let what = format!("drift {fraction} {}", c.name);
    let (time, live) = live();
    let sim = live
        .simulated_controller(c.device)
        .expect("a simulated device");
    sim.set_following_error_limit(DRIFT_LIMIT);
    let mut handles = Vec::new();
    for r in c.requests.iter().filter(|r| !r.is_empty()) {
        handles.extend(live.submit(r).expect("the request plans"));
    }
    let plan = serde_json::to_value(live.report()).expect("json");
    let (first, second) = (c.requests[0], c.requests[1]);
    let second = if second.is_empty() { first } else { second };
    let inject = window(&plan, first, c.inject_in);
    let stretch = [inject[1], window(&plan, second, c.drifts_in)[1]];
    let (axis, index) = c.axis;
    let at = |t: f64| position(&plan, c.device, axis, t).expect("planned position");
    // Where the axis stands still when the drift begins, and where the plan ends the stretch.
    let (c0, planned_end) = (at(stretch[0]), at(stretch[1]));
    sim.inject_drift(gantry_dispatch::InjectedDrift {
        time: 0.5 * (inject[0] + inject[1]),
        axis: index,
        fraction,
    });
    let reach = DRIFT_LIMIT / fraction;
    let latch = reaches(&plan, c.device, axis, stretch, reach);
    // The first reading off the plan: the controller is c0 + (1 − fraction)·(p − c0) there.
    let read = piece_ends(&plan, c.device, stretch)
        .into_iter()
        .find(|&t| fraction * (at(t) - c0).abs() > 1e-6)
        .expect("the stretch moves the axis");
    assert_eq!(
        latch.is_some_and(|t| t < read),
        latched,
        "{what}: the case does not test what it says (latch {latch:?}, first reading {read})"
    );
    time.run_until_idle();
    let ran = finish_and_check_within(&time, &live, 1e-6);
    let real = sim.position()[index];
    let engine_end = position(
        &serde_json::to_value(live.report()).expect("json"),
        c.device,
        axis,
        ran["makespan"].as_f64().expect("makespan"),
    )
    .expect("the engine's position");
    assert!(
        (engine_end - real).abs() < 1e-6,
        "{what}: the engine has {} at {engine_end}, its controller at {real}",
        c.device
    );
    // Where the drift put it, from the drift's parameters and the plan alone: at the latch, the
    // axis falls short by the limit and brakes from its real velocity; at the first reading, it is
    // where the drift has it and the engine brakes it from its real velocity.
    let (stop, real_there) = match latch {
        Some(t) => (t, c0 + (at(t) - c0).signum() * (reach - DRIFT_LIMIT)),
        None => (read, c0 + (1.0 - fraction) * (at(read) - c0)),
    };
    let (rest, braking) = braked_rest(&plan, c.device, (axis, real_there, fraction), stop);
    let ran_at = |t: f64| position(&ran, c.device, axis, t).expect("what ran");
    if c.device_addressed {
        assert!(
            (ran_at(stop) - real_there).abs() < 1e-6 && (ran_at(stop + braking) - rest).abs() < 1e-6,
            "{what}: {} stopped at {} and came to rest at {}; the drift puts it at {real_there} at \
             {stop} and at rest at {rest} after {braking} s",
            c.device,
            ran_at(stop),
            ran_at(stop + braking),
        );
    }
    // Every statement resolved once; the addressed one as the drift says.
    for h in &handles {
        assert!(
            h.try_outcome().is_some(),
            "{what}: {} never resolved",
            h.id()
        );
    }
    let last = handles.last().expect("statements");
    let coordinate = match axis {
        "x" => 0,
        "y" => 1,
        _ => 2,
    };
    match (latch, last.try_outcome()) {
        (None, Some(Ok(done))) if c.device_addressed => {
            // Planned again from where it came to rest, it ends where it was planned to.
            let p = done.position[coordinate];
            assert!(
                (p - planned_end).abs() < 1e-6 && (real - planned_end).abs() < 1e-6,
                "{what}: done at {p}, really at {real}, planned to end at {planned_end}"
            );
        }
        (Some(_), Some(Err(MoveFailure::Failed { reason, .. }))) if c.device_addressed => {
            assert!(
                reason.to_string().contains("following error"),
                "{what}: {reason}"
            );
            assert!(
                (real - rest).abs() < 1e-6,
                "{what}: at rest at {real}, the drift puts it at {rest}"
            );
        }
        (_, outcome) if !c.device_addressed => assert!(outcome.is_some()),
        (_, outcome) => panic!("{what}: the last statement ended {outcome:?}"),
    }
}

/// Runs everything to its end, checks the plan and what ran with the checker, and that they are
/// one motion within `tol` (a drift: the engine reconciles at the instants its controllers report
/// and cannot know the shape of the drift before); returns what ran.
fn finish_and_check_within(time: &VirtualClock, live: &LiveEngine, tol: f64) -> serde_json::Value {
    time.run_until_idle();
    live.abort_all("the test ended while it was paused or held")
        .expect("abort at the end");
    time.run_until_idle();
    let planned = serde_json::to_value(live.report()).expect("json");
    let ran = serde_json::to_value(live.executed_report().expect("executed report")).expect("json");
    crate::checker::assert_valid(&planned);
    crate::checker::assert_valid(&ran);
    let differ = crate::checker::same_motion_within(&planned, &ran, tol);
    assert!(
        differ.is_empty(),
        "not one motion within {tol} mm: {differ:?}"
    );
    ran
}

/// Drift in the middle of a move, of a push and of a transfer, below the following-error limit
/// and past it: each statement resolves exactly once (the one on the drifting device done at its
/// planned end after the engine read the drift mid-way, braked the device and planned it again, or
/// failed with the following error the controller latched before any reading); the device stops
/// and comes to rest where the drift's parameters put it (computed here from the plan and the
/// fraction alone); the engine's timeline ends with the body where its controller really is; both
/// reports pass the checker and are one motion (within 1e-6 mm); no deadlock.
#[test]
fn a_drift_mid_move_mid_push_and_mid_transfer_is_taken_as_truth_and_resolves_once() {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let run = std::panic::catch_unwind(|| {
            for c in &DRIFTS {
                // Shares that stay below the limit over the stretch, and that pass it half way.
                let plan = {
                    let (_t, live) = live();
                    for r in c.requests.iter().filter(|r| !r.is_empty()) {
                        live.submit(r).expect("plans");
                    }
                    serde_json::to_value(live.report()).expect("json")
                };
                let second = if c.requests[1].is_empty() {
                    c.requests[0]
                } else {
                    c.requests[1]
                };
                let w = [
                    window(&plan, c.requests[0], c.inject_in)[1],
                    window(&plan, second, c.drifts_in)[1],
                ];
                let at = |t: f64| position(&plan, c.device, c.axis.0, t).expect("planned");
                let travel = (at(w[1]) - at(w[0])).abs();
                assert!(travel > 10.0, "{}: the stretch moves {travel} mm", c.name);
                // Past the limit before the end of the first piece that moves the axis.
                let first = piece_ends(&plan, c.device, w)
                    .into_iter()
                    .map(|t| (at(t) - at(w[0])).abs())
                    .find(|&d| d > 1e-3)
                    .expect("a piece that moves the axis");
                one_drift_case(c, 0.5 * DRIFT_LIMIT / travel, false);
                one_drift_case(c, 1.5 * DRIFT_LIMIT / first, true);
            }
        });
        let _ = tx.send(run);
    });
    match rx.recv_timeout(Duration::from_secs(300)) {
        Ok(Ok(())) => {}
        Ok(Err(panic)) => std::panic::resume_unwind(panic),
        Err(_) => panic!("the drift matrix did not finish within 300 s: a deadlock"),
    }
}

/// `fault DEVICE drift [AXIS] [SHARE%]` in a `gantry run` script: while roma runs from y = 200 to
/// 300 its y axis is told to fall short by 0.1 %; the drift begins where it next stands still (at
/// 300), so on the way back to 100 the controller runs short of its command by 0.1 % of the way
/// done. The engine reads that at the first end of a planned piece, brakes roma there (the stop
/// ends the drift) and plans the way back again from where it came to rest: it ends done at 100
/// exactly. roma's stated drift is how far it was off (more than nothing, at most 0.1 % of the
/// 200 mm), the timeline and what ran are one motion, and both pass the checker. A bad axis or
/// share is refused before anything moves.
#[test]
fn a_script_line_makes_an_axis_drift_from_its_next_standstill() {
    use gantry_engine::script::{Pace, Script};
    let engine = Engine::new(default_scene(), Config::default()).expect("the default deck");
    let units = Config::default().units;
    let text = "move roma y=300mm\n@0.1 fault roma drift y 0.1%\nmove roma y=100mm\nwait\n";
    let script = Script::parse(text, engine.scene(), units).expect("the script is valid");
    let time = VirtualClock::new();
    let live = LiveEngine::simulated(engine, time.clock()).expect("simulated deck");
    let run = live
        .run_script(&script, Pace::Virtual(&time), |_| {})
        .expect("the script runs");
    assert_eq!(run.refused().count(), 0);
    let ran = serde_json::to_value(&run.report).expect("json");
    let planned = serde_json::to_value(live.report()).expect("json");
    crate::checker::assert_valid(&ran);
    crate::checker::assert_valid(&planned);
    crate::checker::assert_same_motion(&planned, &ran);
    let end = ran["makespan"].as_f64().expect("makespan");
    let y = position(&ran, "roma", "y", end).expect("roma ran");
    assert!((y - 100.0).abs() < 1e-9, "roma ended at {y}");
    let back = &ran["moves"][1];
    assert_eq!(back["outcome"], "done", "{back}");
    let drift = crate::tips::body(&planned, "roma")["drift"]
        .as_f64()
        .expect("roma's stated drift");
    assert!(drift > 1e-6 && drift <= 0.2 + 1e-9, "{drift}");
    for (bad, needle) in [
        ("@0.2 fault liha drift q\n", "no own axis `q`"),
        ("@0.2 fault liha drift x 100%\n", "is not a share"),
        ("@0.2 fault liha drift x 1% extra\n", "unexpected `extra`"),
        ("@0.2 fault liha melt\n", "drift"),
    ] {
        let engine = Engine::new(default_scene(), Config::default()).expect("the default deck");
        let e = Script::parse(bad, engine.scene(), units).expect_err(bad);
        assert!(e.to_string().contains(needle), "{bad:?}: {e}");
    }
}

/// A drift that shows only at a standstill inside one dispatcher move: roma stands at y = 100 when
/// its y axis is told to fall short by a share so small that at the way out's interior piece end
/// it is 0.9e-6 mm off (below the 1e-6 mm at which a reading counts), while at 110 it is twice
/// that; `move roma y=110mm; move roma y=100mm` runs as one stream that stands still at 110
/// between its two statements. Without a reading there, the way back ends at 100, where no error
/// shows, and the engine never learns that roma stood off its plan at 110 (soak seed 2, cases
/// 7978, 8500, …: what ran and the timeline are not one motion). The engine reads the controller
/// at that standstill: the first statement is done at 100 + (1 − share)·10 with its target held
/// within share·10, the stop there ends the drift, the second is planned again from there and ends
/// at 100 exactly; roma's stated drift is share·10, and both reports are one motion.
#[test]
fn a_drift_that_shows_only_at_a_standstill_inside_a_stream_is_read_there() {
    let (time, live) = live();
    let home = live.submit("move roma y=100mm").expect("plans");
    time.run_until_idle();
    home[0].wait().expect("roma reaches y = 100");
    let kinematics = live.dispatcher().kinematics("roma").expect("roma");
    let y = kinematics
        .axes
        .iter()
        .position(|a| a.name == "y")
        .expect("roma owns y");
    let moves = live
        .submit("move roma y=110mm; move roma y=100mm")
        .expect("plans");
    let plan = serde_json::to_value(live.report()).expect("json");
    let way_out = window(&plan, "move roma y=110mm", None);
    let at = |t: f64| position(&plan, "roma", "y", t).expect("planned");
    let interior = piece_ends(&plan, "roma", way_out)
        .into_iter()
        .filter(|&t| t < way_out[1] - 1e-9)
        .map(|t| (at(t) - 100.0).abs())
        .fold(0.0, f64::max);
    assert!(interior > 0.0 && interior <= 5.0 + 1e-9, "{interior}");
    let fraction = 0.9e-6 / interior;
    let off = fraction * 10.0;
    let sim = live.simulated_controller("roma").expect("simulated");
    sim.inject_drift(gantry_dispatch::InjectedDrift {
        time: time.now(),
        axis: y,
        fraction,
    });
    time.run_until_idle();
    let first = moves[0].wait().expect("the way out is done");
    assert!(
        (first.position[1] - (110.0 - off)).abs() < 1e-9,
        "the way out ended at {:?}, the drift puts it at {}",
        first.position,
        110.0 - off
    );
    let back = moves[1].wait().expect("the way back is done");
    assert!(
        (back.position[1] - 100.0).abs() < 1e-9,
        "the way back ended at {:?}",
        back.position
    );
    let ran = finish_and_check_within(&time, &live, 1e-9);
    let planned = serde_json::to_value(live.report()).expect("json");
    for report in [&ran, &planned] {
        let at = |t: f64| position(report, "roma", "y", t).expect("roma");
        assert!(
            (at(first.finished) - (110.0 - off)).abs() < 1e-9,
            "{}",
            at(first.finished)
        );
        assert!(
            (at(back.finished) - 100.0).abs() < 1e-9,
            "{}",
            at(back.finished)
        );
    }
    let drift = crate::tips::body(&planned, "roma")["drift"]
        .as_f64()
        .expect("roma's stated drift");
    assert!((drift - off).abs() < 1e-12, "{drift} (share·10 = {off})");
    // moves[0] is the way to y = 100; the way out (to 110) holds its target within share·10.
    let out = &ran["moves"][1];
    assert_eq!(out["request"], "move roma y=110mm", "{out}");
    assert_eq!(out["outcome"], "done", "{out}");
    let tolerance = out["tolerance"].as_f64().expect("a tolerance");
    assert!((tolerance - off).abs() < 1e-12, "{out}");
}

/// Controllers that latch a fault while their devices stand idle (the faults above all come
/// mid-motion): liha's and roma's controllers fault at 0.1 s with nothing to do; at 0.2 s one
/// request moves both. Each controller refuses its move at once, so each statement fails with its
/// controller's fault and nothing of it runs: liha and roma stay where they stood. Asked again,
/// both run to their targets from there (the refusal acknowledged the faults), and the timeline and
/// what ran are one motion. (Soak seed 8's cases 14605 and 2479 add a second hand-over to such a
/// device in the same instant, before its refusal is handled; only they reproduce that, in
/// `soak_seed_8_findings_once_fixed_stay_fixed`.)
#[test]
fn statements_handed_to_controllers_that_faulted_while_idle_fail_and_nothing_of_them_runs() {
    let (time, live) = live();
    let home = |id: &str| live.simulated_controller(id).expect("simulated").position()[0];
    let (liha0, roma0) = (home("liha"), home("roma"));
    for id in ["liha", "roma"] {
        live.simulated_controller(id)
            .expect("simulated")
            .inject_fault(InjectedFault {
                time: 0.1,
                axis: Some(0),
                kind: InjectedKind::Drive,
                reason: format!("{id} faulted while idle"),
            });
    }
    time.advance_to(0.2);
    let (liha1, roma1) = (liha0 + 40.0, roma0 + 30.0);
    let request = format!("move liha x={liha1}mm; move roma x={roma1}mm");
    let moves = live.submit(&request).expect("the request plans");
    time.run_until_idle();
    for (h, id) in moves.iter().zip(["liha", "roma"]) {
        match h.try_outcome() {
            Some(Err(MoveFailure::Failed { reason, .. })) => match *reason {
                MoveReason::Stopped {
                    ref body,
                    cause:
                        StopCause::Failed {
                            cause: FailCause::ControllerRejected { ref message },
                            ..
                        },
                    ..
                } => {
                    assert_eq!(body, id);
                    assert!(
                        message.contains(&format!("{id} faulted while idle")),
                        "{message}"
                    );
                }
                ref other => panic!("{}: failed for another reason: {other}", h.id()),
            },
            other => panic!("{}: expected the refusal, got {other:?}", h.id()),
        }
    }
    assert_eq!((home("liha"), home("roma")), (liha0, roma0), "nothing ran");
    let again = live.submit(&request).expect("the request plans again");
    time.run_until_idle();
    for h in &again {
        h.wait().expect("runs once the faults are acknowledged");
    }
    assert!((home("liha") - liha1).abs() < 1e-9 && (home("roma") - roma1).abs() < 1e-9);
    finish_and_check(&time, &live);
}
