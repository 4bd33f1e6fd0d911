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

use gantry_dispatch::{InjectedFault, InjectedKind, InjectedRejection, VirtualClock};
use gantry_engine::{Config, Engine, LiveEngine, MoveFailure, MoveHandle, MoveState};
use gantry_geometry::default_scene;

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
