//! The live path (issue 12): requests submitted while the arms run, pauses, resumes, aborts and
//! controller faults — every scenario checked twice, as planned and as executed.
//!
//! "As planned" is the engine's timeline at the end ([`LiveEngine::report`]); "as executed" is the
//! simulated controllers' logs turned into a report ([`LiveEngine::executed_report`]). Both must pass
//! the independent checker, and they must be the same motion: a plan that is right but is not what
//! the controllers do is a crash. Each scenario also asserts the fact that makes it that scenario
//! (the idle arm really moved aside on the controllers, the follower really stayed behind the
//! paused leader, …), computed from the scene's numbers.

use gantry_dispatch::{FaultKind, InjectedFault, InjectedKind, VirtualClock};
use gantry_engine::{
    Config, Engine, LiveEngine, MoveFailure, MoveHandle, MoveReason, MoveState, Outcome, StopCause,
    TrajectoryReport,
};
use gantry_geometry::{default_scene, load_scene_str, Scene};
use serde_json::Value;

pub use crate::checker::assert_same_motion;
use crate::checker::{assert_valid, position};

fn live(scene: Scene) -> (VirtualClock, LiveEngine) {
    let time = VirtualClock::new();
    let engine = Engine::new(scene, Config::default()).expect("engine for a valid scene");
    let live = LiveEngine::simulated(engine, time.clock()).expect("simulated deck");
    (time, live)
}

fn json(report: &TrajectoryReport) -> Value {
    serde_json::to_value(report).expect("a report serialises to JSON")
}

/// Runs everything to its end, then checks the plan and what ran with the checker and that they are
/// one motion; returns what ran.
#[track_caller]
pub fn finish_and_check(time: &VirtualClock, live: &LiveEngine) -> Value {
    time.run_until_idle();
    live.abort_all("the test ended while it was paused or held")
        .expect("abort at the end");
    time.run_until_idle();
    let planned = json(&live.report());
    let ran = json(&live.executed_report().expect("executed report"));
    assert_valid(&planned);
    assert_valid(&ran);
    assert_same_motion(&planned, &ran);
    ran
}

fn outcome(ran: &Value, k: usize) -> &str {
    ran["moves"][k]["outcome"].as_str().unwrap_or("none")
}

fn scene(toml: &str) -> Scene {
    load_scene_str(toml, "inline.toml").unwrap_or_else(|e| panic!("test scene is invalid: {e}"))
}

const TWO_ARMS: &str = include_str!("fixtures/two_arms.toml");

/// `left` to x = 700 while `right` stands idle at 500 in its way: on the controllers, `right` moves
/// to x ≥ 700 + 50 + 1 + 1 + 40 = 792 before `left` gets there (the old `submit` dispatched only
/// `left`, which drove through `right`).
#[test]
fn live_arm_passing_an_idle_arm_moves_it_aside_on_the_controllers() {
    let (time, live) = live(scene(TWO_ARMS));
    let moves = live.submit("move left x=700mm").unwrap();
    let ran = finish_and_check(&time, &live);
    moves[0].wait().expect("done");
    let end = ran["makespan"].as_f64().unwrap();
    let right = position(&ran, "right", "x", end).unwrap();
    assert!(right >= 792.0 - 1e-6, "right ran to x = {right}");
    assert_eq!(outcome(&ran, 0), "done");
}

/// `move liha/1 y=200mm` on the default deck: channels 2–8 stand between liha/1 (y 336.19 at home)
/// and y = 200 on the beam, 9 mm apart at the minimum; on the controllers each is pushed to at most
/// 200 − 9·(k − 1) before liha/1 arrives.
#[test]
fn live_channel_pushes_its_neighbours_on_the_beam() {
    let (time, live) = live(default_scene());
    let moves = live.submit("move liha/1 y=200mm").unwrap();
    let ran = finish_and_check(&time, &live);
    moves[0].wait().expect("done");
    let end = ran["makespan"].as_f64().unwrap();
    let y1 = position(&ran, "liha/1", "y", end).unwrap();
    assert!((y1 - 200.0).abs() < 1e-6);
    for k in 2..=8 {
        let y = position(&ran, &format!("liha/{k}"), "y", end).unwrap();
        let limit = 200.0 - 9.0 * (k - 1) as f64;
        assert!(
            y <= limit + 1e-6,
            "liha/{k} ran to y = {y}, must be ≤ {limit}"
        );
    }
}

/// roma at x = 600 leads, liha follows it to x = 700 (it may only pass x = 700 once roma's left side
/// is 148.2 mm beyond: roma ≥ 848.2). roma is paused half way: it brakes, and liha must stop behind
/// it (it is held or braked); resumed, both reach their targets, and liha never came within 148.2 mm
/// of roma on the controllers.
#[test]
fn live_follower_behind_a_paused_and_resumed_leader() {
    let (time, live) = live(default_scene());
    let setup = live.submit("move roma x=600mm").unwrap();
    time.run_until_idle();
    setup[0].wait().unwrap();
    let t0 = time.now();
    let moves = live
        .submit("move roma x=1000mm; move liha x=700mm")
        .unwrap();
    time.advance_to(t0 + 0.2);
    moves[0].pause().expect("pause the leader");
    time.advance_to(t0 + 1.5);
    assert_eq!(moves[0].status().state, MoveState::Paused);
    assert!(
        matches!(
            moves[1].status().state,
            MoveState::Held | MoveState::Running | MoveState::Waiting
        ),
        "{:?}",
        moves[1].status()
    );
    moves[0].resume().expect("resume the leader");
    let ran = finish_and_check(&time, &live);
    for m in &moves {
        m.wait().expect("both done");
    }
    let end = ran["makespan"].as_f64().unwrap();
    assert!((position(&ran, "roma", "x", end).unwrap() - 1000.0).abs() < 1e-6);
    assert!((position(&ran, "liha", "x", end).unwrap() - 700.0).abs() < 1e-6);
    let steps = 4000;
    for i in 0..=steps {
        let t = end * i as f64 / steps as f64;
        let gap = position(&ran, "roma", "x", t).unwrap() - position(&ran, "liha", "x", t).unwrap();
        assert!(
            gap >= 148.2 - 1e-6,
            "liha came within {gap} mm of roma at t = {t}"
        );
    }
}

/// `move liha x=900mm` pushes roma (to ≥ 1048.2) and mca96; aborted while roma is being pushed, the
/// statement is aborted and every body stops braking — what ran passes the checker, nothing moves
/// after the braking.
#[test]
fn live_abort_in_the_middle_of_a_push() {
    let (time, live) = live(default_scene());
    let moves = live.submit("move liha x=900mm").unwrap();
    time.advance_to(0.1);
    let x_roma = live.dispatcher().position("roma").unwrap()[0];
    assert!(
        x_roma > 1000.0,
        "roma should be on its way aside at 0.1 s, is at {x_roma}"
    );
    moves[0].abort().expect("abort");
    let ran = finish_and_check(&time, &live);
    match moves[0].wait() {
        Err(MoveFailure::Aborted { .. }) => {}
        other => panic!("expected an abort, got {other:?}"),
    }
    assert_eq!(outcome(&ran, 0), "aborted");
    // roma came to rest within its braking distance: at 1600 mm/s² from at most its v_max 1000 mm/s,
    // 1000² / (2 · 1600) = 312.5 mm beyond where it was at the abort.
    let end = ran["makespan"].as_f64().unwrap();
    let rest = position(&ran, "roma", "x", end).unwrap();
    assert!(
        rest >= x_roma && rest <= x_roma + 312.5,
        "roma came to rest at {rest}"
    );
}

/// The plate transfer `move plate_1, site_g23_2`; roma stalls while it carries the plate: the
/// transfer fails with the fault, roma brakes with the plate still held, and what ran (plate
/// included) passes the checker. A request submitted afterwards still runs.
#[test]
fn live_stall_fault_during_a_plate_transfer() {
    let (time, live) = live(default_scene());
    let moves = live.submit("move plate_1, site_g23_2").unwrap();
    // Find the carry step of the plan: the fault comes half way through it.
    let report = live.report();
    let carry = report
        .moves
        .iter()
        .find(|m| m.step.as_deref() == Some("carry"))
        .expect("a carry step");
    let at = 0.5 * (carry.start + carry.end);
    live.simulated_controller("roma")
        .unwrap()
        .inject_fault(InjectedFault {
            time: at,
            axis: Some(0),
            kind: InjectedKind::Stall,
            reason: "test".into(),
        });
    time.advance_to(at + 2.0);
    match moves[0].wait() {
        Err(MoveFailure::Failed { reason, .. }) => match *reason {
            MoveReason::Stopped {
                body,
                cause:
                    StopCause::Fault(FaultKind::Injected {
                        kind: InjectedKind::Stall,
                        ..
                    }),
                ..
            } => assert_eq!(body, "roma"),
            other => panic!("failed for another reason: {other}"),
        },
        other => panic!("expected the transfer to fail with the stall, got {other:?}"),
    }
    let after = live.submit("move liha x=300mm").unwrap();
    let ran = finish_and_check(&time, &live);
    after[0].wait().expect("a later request still runs");
    assert_eq!(outcome(&ran, 0), "failed");
    // The plate is still held by roma/1 at the end of what ran.
    let plate = ran["objects"]
        .as_array()
        .unwrap()
        .iter()
        .find(|o| o["id"] == "plate_1")
        .unwrap();
    assert!(plate["carried"][0]["until"].is_null(), "{plate}");
}

/// A request arrives while another runs: liha goes to x = 600 at t = 0; at t = 0.3 roma (at 1000)
/// is sent to x = 700, into the stretch liha is heading for: it must wait or be refused cleanly,
/// never collide, and both end where they were sent.
#[test]
fn live_request_arriving_while_others_run() {
    let (time, live) = live(default_scene());
    let first = live.submit("move liha x=600mm").unwrap();
    time.advance_to(0.3);
    let second = live.submit("move roma x=800mm").unwrap();
    let ran = finish_and_check(&time, &live);
    first[0].wait().unwrap();
    second[0].wait().unwrap();
    let end = ran["makespan"].as_f64().unwrap();
    assert!((position(&ran, "liha", "x", end).unwrap() - 600.0).abs() < 1e-6);
    assert!((position(&ran, "roma", "x", end).unwrap() - 800.0).abs() < 1e-6);
    // roma's request was planned at 0.3 s, when liha was mid-move: it starts no earlier.
    assert!(ran["moves"][1]["start"].as_f64().unwrap() >= 0.3 - 1e-9);
}

/// Pausing a statement lets its own later statements wait; resuming continues it from where it
/// came to rest; a handle resolves exactly once and keeps its outcome.
#[test]
fn live_pause_resume_of_one_arm_with_a_queued_second_move() {
    let (time, live) = live(default_scene());
    let a = live.submit("move liha x=600mm").unwrap();
    let b = live.submit("move liha x=300mm").unwrap();
    time.advance_to(0.2);
    a[0].pause().unwrap();
    assert_eq!(a[0].status().state, MoveState::Paused);
    time.advance_to(1.0);
    let held = b[0].status();
    assert_eq!(held.state, MoveState::Held, "{held:?}");
    // Held because liha's paused statement blocks it, named by id and text.
    match held.reason {
        Some(MoveReason::WaitsFor {
            device,
            blocker,
            request,
            paused: true,
            moved: false,
        }) => {
            assert_eq!(
                (device.as_str(), request.as_str()),
                ("liha", "move liha x=600mm")
            );
            assert_eq!(blocker, a[0].id());
        }
        other => panic!("held for another reason: {other:?}"),
    }
    assert!(a[0].resume().is_ok());
    let ran = finish_and_check(&time, &live);
    let (da, db) = (a[0].wait().unwrap(), b[0].wait().unwrap());
    assert!((da.position[0] - 600.0).abs() < 1e-6);
    assert!((db.position[0] - 300.0).abs() < 1e-6);
    assert_eq!(a[0].wait().unwrap(), da);
    assert_eq!(outcome(&ran, 1), "done");
    // Resuming a finished move is refused with its state.
    let err = a[0].resume().unwrap_err().to_string();
    assert!(err.contains("Done"), "{err}");
}

/// The engine's handle for a statement waiting behind a paused one can be aborted; the queue goes on.
#[test]
fn live_abort_of_a_held_statement() {
    let (time, live) = live(default_scene());
    let a = live.submit("move liha x=600mm").unwrap();
    let b = live.submit("move liha x=300mm").unwrap();
    time.advance_to(0.2);
    a[0].pause().unwrap();
    b[0].abort().unwrap();
    // liha brakes from about 160 mm/s at 1600 mm/s² (0.1 s); resume once it stands.
    time.advance_to(1.0);
    a[0].resume().unwrap();
    let ran = finish_and_check(&time, &live);
    assert!(a[0].wait().is_ok());
    assert!(matches!(b[0].wait(), Err(MoveFailure::Aborted { .. })));
    assert_eq!(outcome(&ran, 1), "aborted");
}

/// Every handle of a group resolves; `status` follows the clock.
#[test]
fn live_status_follows_the_clock() {
    let (time, live) = live(default_scene());
    let m: Vec<MoveHandle> = live.submit("move liha x=600mm; move roma y=300mm").unwrap();
    assert_eq!(m[0].status().state, MoveState::Running);
    time.run_until_idle();
    for h in &m {
        assert_eq!(h.status().state, MoveState::Done);
    }
    let ran = live.executed_report().unwrap();
    assert!(ran.moves.iter().all(|x| x.outcome == Some(Outcome::Done)));
}

/// Several threads submit, pause, resume and abort against one engine on a real-time clock sped up
/// ten times: nothing deadlocks (the test runs under a timeout), every handle resolves (the engine
/// debug-asserts that none resolves twice) and keeps its outcome, and what ran passes the checker
/// and is the motion the engine believes.
#[test]
fn live_concurrent_callers_on_a_real_time_clock() {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(std::panic::catch_unwind(concurrent_run));
    });
    match rx.recv_timeout(std::time::Duration::from_secs(180)) {
        Ok(Ok(())) => {}
        Ok(Err(panic)) => std::panic::resume_unwind(panic),
        Err(_) => panic!("the concurrent run did not finish within 180 s: a deadlock"),
    }
}

fn concurrent_run() {
    use std::sync::{Arc, Mutex};
    use std::time::Duration;
    let clock = gantry_dispatch::Clock::scaled(10.0).unwrap();
    let engine = Engine::new(default_scene(), Config::default()).unwrap();
    let live = LiveEngine::simulated_with(
        engine,
        clock.clone(),
        gantry_engine::LiveConfig {
            lead: Duration::from_millis(40),
            ..Default::default()
        },
    )
    .unwrap();
    let handles: Arc<Mutex<Vec<MoveHandle>>> = Arc::default();
    let submitter = |requests: Vec<String>, pause_ms: u64| {
        let live = live.clone();
        let handles = Arc::clone(&handles);
        std::thread::spawn(move || {
            for r in requests {
                if let Ok(h) = live.submit(&r) {
                    handles.lock().unwrap().extend(h);
                }
                std::thread::sleep(Duration::from_millis(pause_ms));
            }
        })
    };
    let liha: Vec<String> = [300.0, 500.0, 250.0, 420.0, 150.0, 380.0]
        .iter()
        .map(|x| format!("move liha x={x}mm"))
        .collect();
    let roma: Vec<String> = [150.0, 450.0, 250.0, 600.0, 300.0]
        .iter()
        .map(|y| format!("move roma y={y}mm"))
        .collect();
    let channels: Vec<String> = [(3, 150.0), (5, 120.0), (3, 171.0), (5, 171.0)]
        .iter()
        .map(|(k, z)| format!("move liha/{k} z={z}mm"))
        .collect();
    let workers = vec![
        submitter(liha, 25),
        submitter(roma, 35),
        submitter(channels, 30),
    ];
    // The controller: pauses, resumes and aborts handles picked by a fixed sequence.
    let control = {
        let handles = Arc::clone(&handles);
        std::thread::spawn(move || {
            let mut k: u64 = 7;
            for i in 0..40 {
                std::thread::sleep(Duration::from_millis(7));
                k = k
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let list = handles.lock().unwrap().clone();
                if list.is_empty() {
                    continue;
                }
                let h = &list[(k >> 33) as usize % list.len()];
                let _ = match i % 4 {
                    0 | 1 => h.pause(),
                    2 => h.resume(),
                    _ => h.abort(),
                };
            }
        })
    };
    for w in workers {
        w.join().unwrap();
    }
    control.join().unwrap();
    let list = handles.lock().unwrap().clone();
    assert!(
        list.len() >= 10,
        "only {} requests were accepted",
        list.len()
    );
    // Let paused moves go on, wait for the rest, and end what is still held.
    std::thread::sleep(Duration::from_millis(100));
    for h in &list {
        let _ = h.resume();
    }
    let deadline = std::time::Instant::now() + Duration::from_secs(60);
    while list.iter().any(|h| {
        matches!(
            h.status().state,
            MoveState::Waiting | MoveState::Running | MoveState::Paused
        )
    }) {
        assert!(
            std::time::Instant::now() < deadline,
            "moves still running after 60 s"
        );
        for h in &list {
            let _ = h.resume();
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    live.abort_all("the test ended while it was held").unwrap();
    let outcomes: Vec<_> = list
        .iter()
        .map(|h| {
            h.wait_timeout(Duration::from_secs(10))
                .unwrap_or_else(|| panic!("{:?} never resolved", h.id()))
        })
        .collect();
    for (h, o) in list.iter().zip(&outcomes) {
        assert_eq!(&h.wait(), o, "an outcome changed after it was read");
    }
    // Everything at rest (braking included), then judge what ran.
    while !live.dispatcher().is_idle() {
        std::thread::sleep(Duration::from_millis(10));
    }
    std::thread::sleep(Duration::from_millis(300));
    let planned = json(&live.report());
    let ran = json(&live.executed_report().unwrap());
    assert_valid(&planned);
    assert_valid(&ran);
    assert_same_motion(&planned, &ran);
    let done = outcomes.iter().filter(|o| o.is_ok()).count();
    assert!(done > 0, "no move was done: {outcomes:?}");
}

/// Aborting or pausing a statement that has not begun leaves the one running before it on the same
/// arm untouched: liha's first move runs exactly as planned (no braking, no delay), the second never
/// starts.
#[test]
fn live_abort_of_a_queued_statement_leaves_the_running_one_alone() {
    let offline = Engine::new(default_scene(), Config::default()).unwrap();
    offline.plan_and_commit("move liha x=600mm", 0.0).unwrap();
    let plan = json(&offline.report());
    let plan_end = plan["makespan"].as_f64().unwrap();
    for act in ["abort", "pause"] {
        let (time, live) = live(default_scene());
        let a = live.submit("move liha x=600mm").unwrap();
        let b = live.submit("move liha x=300mm").unwrap();
        time.advance_to(0.2);
        match act {
            "abort" => b[0].abort().unwrap(),
            _ => b[0].pause().unwrap(),
        }
        let ran = finish_and_check(&time, &live);
        let done = a[0].wait().expect("the running move is done");
        assert!(
            (done.finished - plan_end).abs() < 1e-9,
            "{act}: it ended at {} instead of {plan_end}",
            done.finished
        );
        let steps = 1000;
        for i in 0..=steps {
            let t = plan_end * i as f64 / steps as f64;
            let (p, q) = (
                position(&plan, "liha", "x", t).unwrap(),
                position(&ran, "liha", "x", t).unwrap(),
            );
            assert!(
                (p - q).abs() < 1e-9,
                "{act}: liha at t = {t} ran {q}, planned {p}"
            );
        }
        assert!(b[0].wait().is_err(), "{act}: the queued move never ran");
    }
}

/// A queued statement is cut off, then the running one before it is paused and resumed: the cut
/// stream is still the one on the controllers, so the pause brakes the arm (the engine once lost
/// track of a cut stream and braked nothing), and both run to their targets as the engine planned.
#[test]
fn live_pause_of_a_running_move_after_its_follower_was_cut_off() {
    let (time, live) = live(default_scene());
    let a = live.submit("move liha x=600mm").unwrap();
    let b = live.submit("move liha x=300mm").unwrap();
    time.advance_to(0.1);
    b[0].pause().unwrap();
    time.advance_to(0.3);
    a[0].pause().unwrap();
    time.advance_to(1.0);
    a[0].resume().unwrap();
    time.advance_to(1.2);
    b[0].resume().unwrap();
    let ran = finish_and_check(&time, &live);
    assert!((a[0].wait().unwrap().position[0] - 600.0).abs() < 1e-6);
    assert!((b[0].wait().unwrap().position[0] - 300.0).abs() < 1e-6);
    assert_eq!(outcome(&ran, 1), "done");
}

/// `move roma y=100mm`, then `move mca96 x=529mm y=40mm`, which pushes roma along the rail: roma's
/// time-optimal leg reaches v_max (1000 mm/s) and cruises for 3 ns before it brakes. The hand-over
/// once merged the 3 ns piece's boundaries with a statement's boundary and ran the braking piece
/// from 3 ns early, at 1000.0000048 mm/s, above v_max: the controller faulted, the engine replanned
/// from the stop, and what ran was not the plan (the random deck test with the test plan's seed).
/// Now every move ends done, with no stop, and what ran is what was planned.
#[test]
fn live_push_whose_leg_cruises_for_nanoseconds_runs_without_a_fault() {
    let (time, live) = live(default_scene());
    let first = live.submit("move roma y=100mm").unwrap();
    time.advance_to(live.report().makespan);
    let second = live.submit("move mca96 x=529mm y=40mm").unwrap();
    let ran = finish_and_check(&time, &live);
    for h in first.iter().chain(&second) {
        h.wait().expect("done without a stop");
    }
    for k in 0..ran["moves"].as_array().unwrap().len() {
        assert_eq!(outcome(&ran, k), "done", "move {k}");
    }
}

/// A fast arm pushing a slow one, with pushes ending 5 mm apart (`Config::min_distance`): `left`
/// (800 mm/s, 2000 mm/s²) to x = 600 pushes `right` (300 mm/s, 600 mm/s²) from 300 to at least
/// 600 + 50 + 1 + 1 + 40 + 5 = 697. The 5 mm exceed both drift budgets (1 mm each, the
/// clearances), so `left` may brake into its target while `right` still moves, and a second
/// request moves `left` back to x = 400 from its arrival on. The first move ends, and its device
/// is read, when `left` arrives, not when the push it made ends: read there, `left` had already
/// left x = 600, and what ran missed its target (soak seed 1, case 1834, once pushes ended apart).
#[test]
fn live_move_whose_push_outlasts_it_ends_where_its_device_arrives() {
    let fast_and_slow = r#"
name = "fast arm, slow arm, one rail"
deck = { min = [0.0, 0.0, 0.0], max = [1200.0, 400.0, 400.0] }

[[device]]
id = "left"
mount = [0.0, 0.0, 300.0]
box = { min = [-50.0, 0.0, 0.0], max = [50.0, 400.0, 60.0] }
clearance = 1.0
axes.x = { range = [60.0, 1100.0], v_max = 800.0, a_max = 2000.0 }
home = { x = 100.0 }

[[device]]
id = "right"
mount = [0.0, 0.0, 300.0]
box = { min = [-40.0, 0.0, 0.0], max = [40.0, 400.0, 60.0] }
clearance = 1.0
axes.x = { range = [200.0, 1150.0], v_max = 300.0, a_max = 600.0 }
home = { x = 300.0 }
"#;
    let time = VirtualClock::new();
    let config = Config {
        min_distance: 5.0,
        ..Config::default()
    };
    let engine = Engine::new(scene(fast_and_slow), config).expect("engine");
    let live = LiveEngine::simulated(engine, time.clock()).expect("simulated deck");
    let first = live.submit("move left x=600mm").unwrap();
    let back = live.submit("move left x=400mm").unwrap();
    let ran = finish_and_check(&time, &live);
    let done = first[0].wait().expect("done");
    let done_back = back[0].wait().expect("done");
    let end = ran["makespan"].as_f64().unwrap();
    // The case: `right` is pushed to at least 697 and is still on its way when `left` arrives.
    let right_end = position(&ran, "right", "x", end).unwrap();
    assert!(right_end >= 697.0 - 1e-6, "right ran to x = {right_end}");
    let right_then = position(&ran, "right", "x", done.finished).unwrap();
    assert!(
        right_then < right_end - 1e-3,
        "right at x = {right_then} when left arrived, {right_end} at its end: the push did not \
         outlast the move"
    );
    // `left` on its own needs 500 / 800 + 800 / 2000 = 1.025 s; it arrives no earlier.
    assert!(
        done.finished >= 1.025 - 1e-9,
        "finished at {}",
        done.finished
    );
    assert!(
        (done.position[0] - 600.0).abs() < 1e-6,
        "{:?}",
        done.position
    );
    let left_then = position(&ran, "left", "x", done.finished).unwrap();
    assert!(
        (left_then - 600.0).abs() < 1e-6,
        "left ran at x = {left_then}"
    );
    // The second move starts from the first's end, not before it.
    assert!(done_back.started >= done.finished - 1e-9);
    assert!((done_back.position[0] - 400.0).abs() < 1e-6);
}

/// `take roma/1 plate_1` on the default deck, aborted on its way down once the gripper's box is
/// inside the plate's (issue 16, soak finding "a gripper inside a plate after a stopped take").
///
/// Hand arithmetic on the scene: plate_1 spans x 493.12..620.88, y 259.21..344.69, z 62.5..76.85,
/// so the grip pose is its centre (557, 301.95) at mid-height z 69.675 (roma/1 reaches down to
/// 60). roma/1 starts at travel height 250 (its home), box z 0..380 above its origin, clearance 1:
/// its box meets the plate's once z < 76.85 + 1 = 77.85. Its z axis: v_max 130, a_max 1000, so
/// the way down 250 → 69.675 (180.325 mm) ramps 0.13 s / 8.45 mm at each end and cruises
/// 163.425 mm in 1.25711538 s; it decelerates from z 78.125 on. Aborted 4 mm earlier in the
/// cruise, at z 82.125 (1.35634615 s after the way down began), it brakes at a_max over 8.45 mm
/// to z 73.675, 4.175 mm inside the plate's box (clearance included), in 0.13 s. The grip never
/// happens, so no hold; the exemption must then follow the gripper: from the start of the way
/// down until the engine has backed it out straight up to 76.85 + 1 (+ 1 µm) = 77.851, a
/// triangle of 4.176 mm in 2·√(4.176/1000) s, with x and y untouched.
#[test]
fn live_take_aborted_inside_the_plate_backs_the_gripper_out_straight_up() {
    let (time, live) = live(default_scene());
    let moves = live.submit("take roma/1 plate_1").unwrap();
    let plan = live.report();
    let down = plan
        .moves
        .iter()
        .find(|m| m.step.as_deref() == Some("approach") && m.target.contains_key("z"))
        .expect("a way down")
        .clone();
    assert!((down.target["z"] - 69.675).abs() < 1e-9, "{down:?}");
    assert!(
        (down.end - down.start - (0.26 + 163.425 / 130.0)).abs() < 1e-6,
        "{down:?}"
    );
    let t_abort = down.start + 0.13 + 159.425 / 130.0;
    time.advance_to(t_abort);
    let z_abort = live.dispatcher().position("roma/1").unwrap()[0];
    assert!((z_abort - 82.125).abs() < 1e-6, "roma/1 at z {z_abort}");
    moves[0].abort().expect("abort");
    let ran = finish_and_check(&time, &live);
    assert!(matches!(moves[0].wait(), Err(MoveFailure::Aborted { .. })));
    assert_eq!(outcome(&ran, 0), "aborted");
    let rest = ran["moves"][0]["position"].as_array().unwrap().clone();
    let rest: Vec<f64> = rest.iter().map(|v| v.as_f64().unwrap()).collect();
    assert!(
        (rest[0] - 557.0).abs() < 1e-6
            && (rest[1] - 301.95).abs() < 1e-6
            && (rest[2] - 73.675).abs() < 1e-6,
        "came to rest at {rest:?}"
    );
    let planned = json(&live.report());
    for report in [&planned, &ran] {
        let end = report["makespan"].as_f64().unwrap();
        let at = |axis: &str, t: f64| position(report, "roma/1", axis, t).unwrap();
        assert!((at("z", end) - 77.851).abs() < 1e-6, "z {}", at("z", end));
        assert!((at("x", end) - 557.0).abs() < 1e-6 && (at("y", end) - 301.95).abs() < 1e-6);
        let plate = report["objects"]
            .as_array()
            .unwrap()
            .iter()
            .find(|o| o["id"] == "plate_1")
            .unwrap();
        assert!(plate.get("carried").is_none(), "{plate}");
        let fingers = plate["fingers"]
            .as_array()
            .expect("an exemption without a hold");
        assert_eq!(fingers.len(), 1, "{plate}");
        assert_eq!(fingers[0]["by"], "roma/1");
        let e0 = fingers[0]["exempt"][0].as_f64().unwrap();
        let e1 = fingers[0]["exempt"][1].as_f64().unwrap();
        assert!((e0 - down.start).abs() < 1e-9, "{e0} vs {}", down.start);
        // The way out: at rest inside until it starts, out at the exemption's end, 2·√(d/a) later.
        let out = 2.0 * (4.176f64 / 1000.0).sqrt();
        assert!(e1 >= t_abort + 0.13 + out - 1e-9, "{e1}");
        assert!(
            (at("z", e1) - 77.851).abs() < 1e-6,
            "z {} at {e1}",
            at("z", e1)
        );
        assert!((at("z", e1 - out) - 73.675).abs() < 1e-6);
        assert!(at("z", e1 - 0.5 * out) > 73.675 + 1.0);
        // Without the exemption the checker sees the gripper inside the plate.
        let mut without = report.clone();
        for o in without["objects"].as_array_mut().unwrap() {
            if o["id"] == "plate_1" {
                o.as_object_mut().unwrap().remove("fingers");
            }
        }
        let found = crate::checker::check(&without);
        assert!(
            found
                .iter()
                .any(|v| v.kind == crate::checker::Kind::ObjectOverlap
                    && v.ids == ["roma/1", "plate_1"]),
            "{found:?}"
        );
    }
}

/// The same take as above, paused instead of aborted at z 82.125: the gripper brakes to z 73.675,
/// 4.175 mm inside the plate's box, and does not move while paused (its exemption stays open to
/// the report's end). Resumed, it backs out straight up to 77.851 (the triangle of 4.176 mm in
/// 2·√(4.176/1000) s), then the take is planned again from there: over the grip pose already, so
/// straight down 8.176 mm to 69.675 (a triangle too: 8.176 < 130²/1000 = 16.9) and the grip. The
/// exemption without a hold ends where the take's own (the hold's) begins.
#[test]
fn live_take_paused_inside_the_plate_stays_until_resumed_then_backs_out_and_grips() {
    let (time, live) = live(default_scene());
    let moves = live.submit("take roma/1 plate_1").unwrap();
    let down = live
        .report()
        .moves
        .iter()
        .find(|m| m.step.as_deref() == Some("approach") && m.target.contains_key("z"))
        .expect("a way down")
        .clone();
    let t_pause = down.start + 0.13 + 159.425 / 130.0;
    time.advance_to(t_pause);
    moves[0].pause().expect("pause");
    time.advance_to(t_pause + 1.0);
    assert_eq!(moves[0].status().state, MoveState::Paused);
    let z = live.dispatcher().position("roma/1").unwrap()[0];
    assert!((z - 73.675).abs() < 1e-6, "paused at z {z}");
    let paused = json(&live.report());
    assert_valid(&paused);
    let plate = |r: &Value| -> Value {
        r["objects"]
            .as_array()
            .unwrap()
            .iter()
            .find(|o| o["id"] == "plate_1")
            .unwrap()
            .clone()
    };
    let open = plate(&paused)["fingers"][0]["exempt"].clone();
    assert_eq!(open[1], paused["makespan"], "{open}");
    let t_resume = time.now();
    moves[0].resume().expect("resume");
    let ran = finish_and_check(&time, &live);
    moves[0].wait().expect("the take is done after the resume");
    let planned = json(&live.report());
    for report in [&planned, &ran] {
        let at = |axis: &str, t: f64| position(report, "roma/1", axis, t).unwrap();
        // Still where it stopped until the resume.
        assert!((at("z", t_resume) - 73.675).abs() < 1e-6);
        let p = plate(report);
        let f = &p["fingers"][0]["exempt"];
        let (e0, e1) = (f[0].as_f64().unwrap(), f[1].as_f64().unwrap());
        assert!((e0 - down.start).abs() < 1e-9, "{e0}");
        assert!(e1 >= t_resume, "{e1} < {t_resume}");
        assert!(
            (at("z", e1) - 77.851).abs() < 1e-6,
            "z {} at {e1}",
            at("z", e1)
        );
        let out = 2.0 * (4.176f64 / 1000.0).sqrt();
        assert!((at("z", e1 - out) - 73.675).abs() < 1e-6);
        let hold = &p["carried"][0];
        assert_eq!(hold["by"], "roma/1");
        assert!(hold["until"].is_null(), "{hold}");
        let from = hold["from"].as_f64().unwrap();
        let x0 = hold["exempt"][0].as_f64().unwrap();
        assert!(
            (x0 - e1).abs() < 1e-9,
            "the take's way down starts at {x0}, not at {e1}"
        );
        let down_again = 2.0 * (8.176f64 / 1000.0).sqrt();
        assert!((from - x0 - down_again).abs() < 1e-6, "grip at {from}");
        assert!((at("z", from) - 69.675).abs() < 1e-6);
        assert!((at("x", from) - 557.0).abs() < 1e-6 && (at("y", from) - 301.95).abs() < 1e-6);
    }
}

/// One arm on x (a_max 1000 mm/s²) with a channel on y (a_max 4000 mm/s²), no obstacles:
/// `move a/1 x=600mm y=400mm` runs the channel from (100, 100) on the straight line to (600,
/// 400), the arm's x and the channel's y together. A pause half way stops both devices; each
/// alone would brake by its own coordinated stop, y four times harder than x, so y would come to
/// rest first and the two together would leave the line (soak seed 2, case 14123: a channel 0.05
/// mm into a box beside its path). Both brake over the longer of the two stops, `T = max(|vx| /
/// 1000, |vy| / 4000)`, from the velocities of the plan at the pause (backward differences of the
/// planned report), each to `p + v·T/2`, at rest together at the same instant, and the rest point
/// lies on the line: (y − 100) / (x − 100) = 300 / 500.
#[test]
fn live_pause_of_an_arm_and_its_channel_on_one_path_brakes_them_along_it() {
    let (time, live) = live(scene(
        r#"
name = "path"
deck = { min = [0.0, 0.0, 0.0], max = [1000.0, 600.0, 500.0] }

[[device]]
id = "a"
mount = [0.0, 0.0, 400.0]
box = { min = [-20.0, 0.0, 0.0], max = [20.0, 600.0, 40.0] }
axes.x = { range = [50.0, 950.0], v_max = 500.0, a_max = 1000.0 }
home = { x = 100.0 }

[[device]]
id = "a/1"
parent = "a"
mount = [0.0, 0.0, -400.0]
box = { min = [-4.5, -4.5, 0.0], max = [4.5, 4.5, 300.0] }
axes.y = { range = [10.0, 590.0], v_max = 500.0, a_max = 4000.0 }
home = { y = 100.0 }
"#,
    ));
    let planned = {
        let (_t, twin) = self::live(live.engine().scene().clone());
        twin.submit("move a/1 x=600mm y=400mm").expect("plans");
        json(&twin.report())
    };
    let moves = live.submit("move a/1 x=600mm y=400mm").expect("plans");
    let end = planned["makespan"].as_f64().expect("makespan");
    let tp = 0.5 * end;
    let at = |axis: &str, t: f64| position(&planned, "a/1", axis, t).expect("planned");
    // The velocity just before the pause (Richardson on backward differences: exact for pieces
    // of degree ≤ 2).
    let v = |axis: &str| {
        let back = |h: f64| (at(axis, tp) - at(axis, tp - h)) / h;
        2.0 * back(5e-4) - back(1e-3)
    };
    let (vx, vy) = (v("x"), v("y"));
    assert!(vx > 10.0 && vy > 10.0, "moving at the pause: {vx}, {vy}");
    let t = (vx / 1000.0).max(vy / 4000.0);
    let rest = [at("x", tp) + 0.5 * vx * t, at("y", tp) + 0.5 * vy * t];
    time.advance_to(tp);
    moves[0].pause().expect("pauses");
    time.advance_to(tp + t + 0.01);
    let ran = json(&live.executed_report().expect("executed report"));
    let was = |axis: &str, t: f64| position(&ran, "a/1", axis, t).expect("ran");
    for (k, axis) in ["x", "y"].into_iter().enumerate() {
        let r = was(axis, tp + t);
        assert!(
            (r - rest[k]).abs() < 1e-6,
            "{axis} at rest at {r}, expected {}",
            rest[k]
        );
        // Still moving a millisecond before the common rest: neither stopped on its own.
        let before = was(axis, tp + t - 1e-3);
        assert!(
            (r - before).abs() > 1e-9,
            "{axis} stood still before the common rest"
        );
    }
    let (x, y) = (was("x", tp + t), was("y", tp + t));
    assert!(
        ((y - 100.0) * 500.0 - (x - 100.0) * 300.0).abs() < 1e-6 * 500.0,
        "rest ({x}, {y}) is off the line"
    );
    moves[0].resume().expect("resumes");
    let ran = finish_and_check(&time, &live);
    assert_eq!(outcome(&ran, 0), "done");
}

/// Where an object's box has its min corner at `t` in a report: its track, or its box when it
/// has none.
fn object_min_at(report: &Value, id: &str, t: f64) -> [f64; 3] {
    let o = report["objects"]
        .as_array()
        .expect("objects")
        .iter()
        .find(|o| o["id"] == id)
        .unwrap_or_else(|| panic!("no object {id}"));
    let mut out = [0.0; 3];
    for (k, axis) in ["x", "y", "z"].into_iter().enumerate() {
        out[k] = match o["origin"][axis].as_array() {
            Some(track) => {
                let piece = track
                    .iter()
                    .find(|p| p["t0"].as_f64() <= Some(t) && Some(t) <= p["t1"].as_f64())
                    .or(track.last())
                    .expect("a piece");
                let d = t.min(piece["t1"].as_f64().unwrap()) - piece["t0"].as_f64().unwrap();
                let c: Vec<f64> = piece["c"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_f64().unwrap())
                    .collect();
                c[0] + d * (c[1] + d * (c[2] + d * c[3]))
            }
            None => o["min"][k].as_f64().expect("a box"),
        };
    }
    out
}

/// `move plate_1, site_g23_2` aborted on roma's way down to the plate, before the grip: the hold
/// is taken back and the detector built again without it. The plate never left its place — the
/// scene's box, min corner (493.12, 259.21, 62.5) — so both reports keep it there from start to
/// end, and the same transfer submitted again takes the plate from there. (Soak seed 2, case
/// 8608, took a hold back while the carrier's motion still ran the transfer, which this abort does
/// not: the rebuilt detector read where the hold would have set the plate down for an outside
/// actor's change. `timeline::tests` reproduces that; this test passes before that fix too.)
#[test]
fn live_transfer_aborted_before_its_grip_leaves_the_plate_where_it_stands() {
    let (time, live) = live(default_scene());
    let moves = live.submit("move plate_1, site_g23_2").unwrap();
    let plan = json(&live.report());
    let grip = plan["objects"]
        .as_array()
        .unwrap()
        .iter()
        .find(|o| o["id"] == "plate_1")
        .and_then(|o| o["carried"][0]["from"].as_f64())
        .expect("a hold of plate_1");
    time.advance_to(0.5 * grip);
    moves[0].abort().expect("abort");
    time.run_until_idle();
    assert!(matches!(moves[0].wait(), Err(MoveFailure::Aborted { .. })));
    let home = [493.12, 259.21, 62.5];
    let planned = json(&live.report());
    let end = planned["makespan"].as_f64().unwrap();
    for t in [0.0, 0.5 * grip, end] {
        let at = object_min_at(&planned, "plate_1", t);
        for k in 0..3 {
            assert!((at[k] - home[k]).abs() < 1e-6, "plate_1 at {at:?} at {t}");
        }
    }
    let again = live.submit("move plate_1, site_g23_2").unwrap();
    let ran = finish_and_check(&time, &live);
    again[0]
        .wait()
        .expect("the transfer runs from the plate's real place");
    assert_eq!(outcome(&ran, 1), "done");
    let before = object_min_at(&ran, "plate_1", end);
    for k in 0..3 {
        assert!(
            (before[k] - home[k]).abs() < 1e-6,
            "plate_1 ran at {before:?}"
        );
    }
}
