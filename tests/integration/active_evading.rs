//! Active evading live (thesis §2.4.4, issue 14 item 4): a new request goes ahead of another
//! device's queued statement when that gets both done sooner, and only then; the queued statement
//! is cut off before it begins and planned again after the request, on the controllers too.
//!
//! The scene: the default deck. `move roma/1 z=120mm` keeps the RoMa busy for 1.130 s (its hand
//! lowers 130 mm at 130 mm/s, a_max 1000: 130/130 + 130/1000 = 1.13 s), `move roma y=600mm` is
//! queued behind it (400 mm at 500 mm/s, a_max 1500: 400/500 + 500/1500 = 1.1333 s), and then
//! `move liha x=900mm` needs the RoMa (at x = 1000) moved aside. In submission order the LiHa
//! waits for the RoMa's y move; going ahead, the RoMa is pushed aside while its hand still
//! lowers and makes its y move afterwards, from where it was pushed.
//!
//! Expected values come from the same engine with active evading off, fed the requests in the
//! order evading picks (the reference) and in submission order: evading must reproduce the first
//! and beat the second. Every run is checked as planned and as executed.

use std::time::Duration;

use gantry_dispatch::VirtualClock;
use gantry_engine::{ActiveEvading, Config, Engine, LiveConfig, LiveEngine, MoveDone};
use gantry_geometry::default_scene;

use crate::live::finish_and_check;

fn live(evading: Option<ActiveEvading>) -> (VirtualClock, LiveEngine) {
    let time = VirtualClock::new();
    let engine =
        Engine::new(default_scene(), Config::default()).expect("engine for the default deck");
    let config = LiveConfig {
        active_evading: evading,
        ..LiveConfig::default()
    };
    let live = LiveEngine::simulated_with(engine, time.clock(), config).expect("simulated deck");
    (time, live)
}

/// Submits `requests` one after the other at t = 0, runs them to the end (checked as planned and
/// as executed) and returns each one's outcome by request text, with the engine.
fn run(evading: Option<ActiveEvading>, requests: &[&str]) -> (Vec<(String, MoveDone)>, LiveEngine) {
    let (time, live) = live(evading);
    let handles: Vec<_> = requests
        .iter()
        .flat_map(|r| {
            live.submit(r)
                .unwrap_or_else(|e| panic!("`{r}` is refused: {e}"))
        })
        .collect();
    finish_and_check(&time, &live);
    let done = handles
        .iter()
        .map(|h| {
            let d = h
                .wait()
                .unwrap_or_else(|e| panic!("`{}` did not finish: {e}", h.request()));
            (d.request.clone(), d)
        })
        .collect();
    (done, live)
}

fn of<'a>(done: &'a [(String, MoveDone)], request: &str) -> &'a MoveDone {
    &done
        .iter()
        .find(|(r, _)| r == request)
        .unwrap_or_else(|| panic!("no `{request}`"))
        .1
}

fn makespan(done: &[(String, MoveDone)]) -> f64 {
    done.iter().map(|(_, d)| d.finished).fold(0.0, f64::max)
}

const HAND: &str = "move roma/1 z=120mm";
const QUEUED: &str = "move roma y=600mm";
const LIHA: &str = "move liha x=900mm";

#[test]
fn live_request_goes_ahead_of_a_queued_move_when_both_end_sooner() {
    let (waiting, _) = run(None, &[HAND, QUEUED, LIHA]);
    let (reference, _) = run(None, &[HAND, LIHA, QUEUED]);
    let (ahead, live) = run(Some(ActiveEvading::default()), &[HAND, QUEUED, LIHA]);
    // The RoMa's y move takes its closed-form time in every order (1.1333 s).
    for done in [&waiting, &reference, &ahead] {
        let y = of(done, QUEUED);
        assert!(
            (y.finished - y.started - (0.8 + 1.0 / 3.0)).abs() < 1e-6,
            "{y:?}"
        );
    }
    // Submission order: the y move begins when the hand is down (1.13 s), before the LiHa.
    assert!((of(&waiting, QUEUED).started - 1.13).abs() < 1e-6);
    assert!(of(&waiting, LIHA).started > of(&waiting, QUEUED).started);
    // Going ahead is exactly the reference order, on the controllers too.
    for request in [HAND, QUEUED, LIHA] {
        let (a, r) = (of(&ahead, request), of(&reference, request));
        assert!(
            (a.started - r.started).abs() < 1e-9,
            "{request}: {a:?} vs {r:?}"
        );
        assert!(
            (a.finished - r.finished).abs() < 1e-9,
            "{request}: {a:?} vs {r:?}"
        );
        for axis in 0..3 {
            assert!(
                (a.position[axis] - r.position[axis]).abs() < 1e-9,
                "{request}: {a:?} vs {r:?}"
            );
        }
    }
    assert!(of(&ahead, LIHA).started < of(&ahead, QUEUED).started);
    assert!(
        makespan(&ahead) + 0.1 < makespan(&waiting),
        "going ahead ends at {} s, waiting at {} s",
        makespan(&ahead),
        makespan(&waiting)
    );
    // The LiHa's statement says what it went ahead of.
    let liha = of(&ahead, LIHA).id;
    let notes: Vec<String> = live
        .summaries(liha)
        .into_iter()
        .flat_map(|s| s.ahead_of)
        .collect();
    assert!(notes.iter().any(|n| n.contains(QUEUED)), "{notes:?}");
}

/// The queued y move has priority 5 (§2.4.5): the LiHa (priority 0) may neither go ahead of it
/// nor push the RoMa, which keeps priority 5 in the timeline once that move is committed — cut
/// off in a trial too. The request is refused with and without active evading, and the RoMa's
/// moves run as they were.
#[test]
fn live_request_does_not_go_ahead_of_a_queued_move_of_higher_priority() {
    let queued = "move roma y=600mm priority=5";
    let mut runs = Vec::new();
    for evading in [None, Some(ActiveEvading::default())] {
        let (time, live) = live(evading);
        let handles: Vec<_> = [HAND, queued]
            .iter()
            .flat_map(|r| live.submit(r).expect("the RoMa's moves plan"))
            .collect();
        let refused = live
            .submit(LIHA)
            .expect_err("the LiHa may not move the RoMa");
        assert!(refused.to_string().contains("priority 5"), "{refused}");
        finish_and_check(&time, &live);
        let done: Vec<MoveDone> = handles.iter().map(|h| h.wait().expect("done")).collect();
        runs.push(done);
    }
    for (a, w) in runs[1].iter().zip(&runs[0]) {
        assert!((a.finished - w.finished).abs() < 1e-9, "{a:?} vs {w:?}");
    }
    assert!((runs[1][1].started - 1.13).abs() < 1e-6, "{:?}", runs[1][1]);
}

/// A queued move whose target the request's would undo: the RoMa is to come to x = 600, where
/// the LiHa at 900 would be in its way. Going ahead, the RoMa would have to push the LiHa off its
/// target afterwards, so submission order is kept.
#[test]
fn live_request_does_not_go_ahead_of_a_queued_move_that_would_push_it_off_its_target() {
    let queued = "move roma x=600mm";
    let (waiting, _) = run(None, &[HAND, queued, LIHA]);
    let (evading, live) = run(Some(ActiveEvading::default()), &[HAND, queued, LIHA]);
    for request in [HAND, queued, LIHA] {
        let (a, w) = (of(&evading, request), of(&waiting, request));
        assert!(
            (a.finished - w.finished).abs() < 1e-9,
            "{request}: {a:?} vs {w:?}"
        );
    }
    let liha = of(&evading, LIHA);
    assert!((liha.position[0] - 900.0).abs() < 1e-6, "{liha:?}");
    assert!(live
        .summaries(liha.id)
        .iter()
        .all(|s| s.ahead_of.is_empty()));
}

#[test]
fn live_request_keeps_submission_order_when_going_ahead_gains_less_than_min_gain() {
    let (waiting, _) = run(None, &[HAND, QUEUED, LIHA]);
    let (gain, _) = run(
        Some(ActiveEvading {
            // More than going ahead gains (3.063 − 2.614 s): waiting is kept.
            min_gain: Duration::from_secs(1),
            ..ActiveEvading::default()
        }),
        &[HAND, QUEUED, LIHA],
    );
    for request in [HAND, QUEUED, LIHA] {
        let (a, w) = (of(&gain, request), of(&waiting, request));
        assert!(
            (a.finished - w.finished).abs() < 1e-9,
            "{request}: {a:?} vs {w:?}"
        );
    }
}

/// The README's example script runs as it says: the LiHa goes ahead, and the three lines end as
/// in the reference order (the same times as [`live_request_goes_ahead_of_a_queued_move_when_both_end_sooner`]).
#[test]
fn the_readme_active_evading_script_goes_ahead() {
    const README: &str = include_str!("../../README.md");
    let from = README
        .find("Active evading (thesis")
        .expect("README has the active evading paragraph");
    let block = &README[from..];
    let start = block.find("```text\n").expect("a script block") + "```text\n".len();
    let script = &block[start..start + block[start..].find("```").expect("closed")];
    let requests: Vec<&str> = script
        .lines()
        .map(|l| l.split('#').next().unwrap_or("").trim())
        .filter(|l| !l.is_empty())
        .collect();
    assert_eq!(requests, [HAND, QUEUED, LIHA]);
    let (ahead, _) = run(Some(ActiveEvading::default()), &requests);
    let (reference, _) = run(None, &[HAND, LIHA, QUEUED]);
    for request in requests {
        let (a, r) = (of(&ahead, request), of(&reference, request));
        assert!(
            (a.finished - r.finished).abs() < 1e-9,
            "{request}: {a:?} vs {r:?}"
        );
    }
    // The output block's figures are those of the run.
    let out = &block[block
        .find("$ gantry run evading.gantry")
        .expect("output block")..];
    let liha = of(&ahead, LIHA);
    assert!(
        out.contains(&format!(
            "move liha x=900mm: done {:.3} s .. {:.3} s",
            liha.started, liha.finished
        )),
        "{liha:?}"
    );
    assert!(out.contains("went ahead of: #1 `move roma y=600mm`"));
}

/// The same case on a real-time clock (sped up 5×, 40 ms lead): the queued move is cut off
/// through the dispatcher before it begins, the LiHa goes ahead, and what the controllers ran is
/// the engine's timeline, both passing the checker.
#[test]
fn live_request_goes_ahead_on_a_real_time_clock() {
    let clock = gantry_dispatch::Clock::scaled(5.0).expect("a valid speed-up");
    let engine = Engine::new(default_scene(), Config::default()).expect("engine");
    let config = LiveConfig {
        lead: Duration::from_millis(40),
        ..LiveConfig::default()
    };
    let live = LiveEngine::simulated_with(engine, clock.clone(), config).expect("simulated deck");
    let handles: Vec<_> = [HAND, QUEUED, LIHA]
        .iter()
        .flat_map(|r| {
            live.submit(r)
                .unwrap_or_else(|e| panic!("`{r}` is refused: {e}"))
        })
        .collect();
    let done: Vec<MoveDone> = handles
        .iter()
        .map(|h| {
            h.wait_timeout(Duration::from_secs(60))
                .unwrap_or_else(|| panic!("`{}` did not end within 60 s", h.request()))
                .unwrap_or_else(|e| panic!("`{}` failed: {e}", h.request()))
        })
        .collect();
    // Everything has run out once the clock is past the timeline's end.
    let deadline = std::time::Instant::now() + Duration::from_secs(30);
    while live.report().makespan > clock.now() && std::time::Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(20));
    }
    let planned = serde_json::to_value(live.report()).expect("report");
    let ran = serde_json::to_value(live.executed_report().expect("executed")).expect("report");
    crate::checker::assert_valid(&planned);
    crate::checker::assert_valid(&ran);
    crate::checker::assert_same_motion(&planned, &ran);
    let (liha, queued) = (&done[2], &done[1]);
    assert!(liha.started < queued.started, "{liha:?} vs {queued:?}");
    let notes: Vec<String> = live
        .summaries(liha.id)
        .into_iter()
        .flat_map(|s| s.ahead_of)
        .collect();
    assert!(notes.iter().any(|n| n.contains(QUEUED)), "{notes:?}");
    // Its y move still takes its closed-form 1.1333 s.
    assert!(
        (queued.finished - queued.started - (0.8 + 1.0 / 3.0)).abs() < 1e-6,
        "{queued:?}"
    );
}
