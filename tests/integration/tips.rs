//! Tips on channels (issue 17) on the default deck, planned, judged by the independent checker as
//! planned and (through the [`Twin`]) as executed.
//!
//! Facts used (../shared/data/evo150_scene_facts.json, and the default deck built from it):
//! `tips200_1` stands on the DiTi carrier at z = 4.5 with its box 100 mm high; its spots (DiTi 200ul
//! LiHa) start 12.2 mm from its left edge (x 201.3) and 13.2 mm from its rear edge (y 354.2); a
//! 200 µl tip is 58.5 mm long and fits 11.0 mm over the cone, so it reaches 47.5 mm below the cone.
//! Its collar sits at the rack's top (104.5), its end — the spots' bottom — at 104.5 − 58.5 = 46.
//! `diti_waste_1`: base 4.5, tips dropped with their end at EVOware's Z-dispense 125.5 above it.

use gantry_geometry::{default_scene, Scene};
use serde_json::Value;

use crate::checker::{assert_valid, position};
use crate::scenarios::report_json;
use crate::twin::Twin;

/// The report's entry of body `id`.
pub(crate) fn body<'a>(report: &'a Value, id: &str) -> &'a Value {
    report["bodies"]
        .as_array()
        .unwrap()
        .iter()
        .find(|b| b["id"] == id)
        .unwrap_or_else(|| panic!("no body {id}"))
}

/// When the last step named `step` ("attach", "eject", …) of a report ends.
pub(crate) fn step_end(report: &Value, step: &str) -> f64 {
    report["moves"]
        .as_array()
        .unwrap()
        .iter()
        .rfind(|m| m["step"] == step)
        .unwrap_or_else(|| panic!("no {step} step"))["end"]
        .as_f64()
        .unwrap()
}

#[test]
fn a_channel_takes_a_tip_and_drops_it_into_the_waste() {
    let e = Twin::new(default_scene());
    let (plan, report) = e.plan_checked("take liha/1 tips200_1:A1");
    let attach = step_end(&report, "attach");
    // At the attach instant the cone's end is one extension (47.5) above the spot's bottom (46),
    // over A1's centre (201.3 + 12.2, 354.2 − 13.2).
    for (axis, want) in [("x", 213.5), ("y", 341.0), ("z", 93.5)] {
        let got = position(&report, "liha/1/cone", axis, attach).unwrap();
        assert!((got - want).abs() < 1e-6, "{axis}: {got}");
    }
    let tips = body(&report, "liha/1/cone")["tips"].as_array().unwrap();
    assert_eq!(tips.len(), 1);
    assert!((tips[0]["extension"].as_f64().unwrap() - 47.5).abs() < 1e-12);
    assert_eq!(tips[0]["from"].as_f64().unwrap(), attach);
    assert!(tips[0]["until"].is_null());
    // Afterwards the channel is fully raised: 223.5 (the cone's end; the tip ends 47.5 lower).
    let end = report["makespan"].as_f64().unwrap();
    let z = position(&report, "liha/1", "z", end).unwrap();
    assert!((z - 223.5).abs() < 1e-6, "z {z}");
    e.commit(&plan).unwrap();

    let (plan, report) = e.plan_checked("free liha/1 diti_waste_1");
    let eject = step_end(&report, "eject");
    // The tip's end at 4.5 + 125.5 = 130: the cone's end 47.5 higher.
    let z = position(&report, "liha/1/cone", "z", eject).unwrap();
    assert!((z - 177.5).abs() < 1e-6, "z {z}");
    let tips = body(&report, "liha/1/cone")["tips"].as_array().unwrap();
    assert_eq!(tips[0]["until"].as_f64().unwrap(), eject);
    e.commit(&plan).unwrap();
}

#[test]
fn an_empty_spot_a_second_tip_and_no_tip_are_errors_with_a_caret() {
    let e = Twin::new(default_scene());
    let plan = e.plan("take liha/1 tips200_1:A1").unwrap();
    e.commit(&plan).unwrap();
    for (text, message, under) in [
        (
            "take liha/2 tips200_1:A1",
            "spot A1 of `tips200_1` is empty",
            "            ^^^^^^^^^^^^",
        ),
        (
            "take liha/1 tips200_1:B1",
            "`liha/1` has a tip on already",
            "     ^^^^^^",
        ),
        (
            "free liha/2 diti_waste_1",
            "`liha/2` has no tip to drop",
            "     ^^^^^^",
        ),
        (
            "take liha/2 plate_1:A1",
            "`plate_1` holds no tips",
            "            ^^^^^^^^^^",
        ),
        (
            "take roma/1 tips200_1:B1",
            "`roma/1` has no pipetting channel",
            "     ^^^^^^",
        ),
        (
            "take liha/2 tips200_1:M1",
            "`tips200_1` has no well `M1`",
            "                      ^^",
        ),
        (
            "free liha/1 tips200_1:B1",
            "spot B1 of `tips200_1` holds a tip",
            "            ^^^^^^^^^^^^",
        ),
    ] {
        let err = e.plan(text).unwrap_err().to_string();
        assert!(err.contains(message), "{text}: {err}");
        assert!(err.ends_with(under), "{text}: {err}");
    }
    // Back into its own, now empty, spot: allowed, and the spot holds a tip again.
    let (plan, report) = e.plan_checked("free liha/1 tips200_1:A1");
    // Its end back on the spot's bottom (46): the cone at 93.5.
    let eject = step_end(&report, "eject");
    let z = position(&report, "liha/1/cone", "z", eject).unwrap();
    assert!((z - 93.5).abs() < 1e-6, "z {z}");
    e.commit(&plan).unwrap();
    let plan = e.plan("take liha/1 tips200_1:A1");
    assert!(plan.is_ok(), "{:?}", plan.err().map(|e| e.to_string()));
}

#[test]
fn a_tipped_channel_cannot_pass_where_its_bare_cone_could() {
    // Over the 1000 µl rack (top 104.5) with the cone's end at 120: 15.5 mm above it bare, but a
    // 200 µl tip reaches 47.5 below the cone, to 72.5 — inside the rack.
    let target = "move liha/1 x=415mm y=300mm z=120mm";
    let bare = Twin::new(default_scene());
    let plan = bare.plan(target).unwrap_or_else(|err| panic!("{err}"));
    assert_valid(&report_json(&plan));
    bare.commit(&plan).unwrap();

    let tipped = Twin::new(default_scene());
    let plan = tipped.plan("take liha/1 tips200_1:A1").unwrap();
    tipped.commit(&plan).unwrap();
    let err = tipped.plan(target).unwrap_err().to_string();
    assert!(err.contains("tips1000_1"), "{err}");
    // Refused at once as a target inside the rack (the tip counts), not after a search.
    assert!(
        err.contains("the target puts `liha/1/cone` inside object `tips1000_1`"),
        "{err}"
    );
    // A named height places the tip's end: `z=top` over the plate puts the cone 47.5 higher
    // (plate_1's top 76.85 + 47.5).
    let (plan, report) = tipped.plan_checked("move liha/1 to plate_1:A1 z=top");
    let end = report["makespan"].as_f64().unwrap();
    let z = position(&report, "liha/1", "z", end).unwrap();
    assert!((z - 124.35).abs() < 1e-6, "z {z}");
    tipped.commit(&plan).unwrap();
    // Down into A1 with the tip's end 2 mm above the wells' bottom (62.5 + 3.9 + 2), and out.
    let (plan, report) = tipped.plan_checked("move liha/1 to plate_1:A1 z=bottom+2mm");
    let end = report["makespan"].as_f64().unwrap();
    let z = position(&report, "liha/1", "z", end).unwrap();
    assert!((z - (68.4 + 47.5)).abs() < 1e-6, "z {z}");
    tipped.commit(&plan).unwrap();
    // With the tip, `z=bottom-1mm` is below the bottom: refused before planning.
    let err = tipped
        .plan("move liha/1 to plate_1:B1 z=bottom-1mm")
        .unwrap_err()
        .to_string();
    assert!(err.contains("below the bottom"), "{err}");
}

#[test]
fn the_engine_refuses_tip_statements_a_group_makes_impossible() {
    // Within one group the resolver sees the deck as the group starts; the engine refuses what an
    // earlier statement of the group made impossible.
    let e = Twin::new(default_scene());
    for (text, message) in [
        (
            "take liha/2 tips200_1:B1; take liha/3 tips200_1:B1",
            "spot B1 of `tips200_1` is empty",
        ),
        (
            "take liha/1 tips200_1:A1; take liha/1 tips200_1:B1",
            "`liha/1/cone` has a tip on already",
        ),
    ] {
        let err = e.plan(text).unwrap_err().to_string();
        assert!(err.contains(message), "{text}: {err}");
    }
    let plan = e.plan("take liha/1 tips200_1:A1").unwrap();
    e.commit(&plan).unwrap();
    let err = e
        .plan("free liha/1 diti_waste_1; free liha/1 diti_waste_1")
        .unwrap_err()
        .to_string();
    assert!(err.contains("`liha/1/cone` has no tip to drop"), "{err}");
}

// ---- live stops that lose a tip statement ---------------------------------------------------------

/// A live engine on simulated controllers on `scene`, in virtual time.
pub(crate) fn live_on(scene: Scene) -> (gantry_dispatch::VirtualClock, gantry_engine::LiveEngine) {
    let time = gantry_dispatch::VirtualClock::new();
    let engine =
        gantry_engine::Engine::new(scene, gantry_engine::Config::default()).expect("engine");
    let live = gantry_engine::LiveEngine::simulated(engine, time.clock()).expect("deck");
    (time, live)
}

fn live_deck() -> (gantry_dispatch::VirtualClock, gantry_engine::LiveEngine) {
    live_on(default_scene())
}

/// The instant of `step` ("attach" or "eject") in the live engine's plan.
pub(crate) fn live_step(live: &gantry_engine::LiveEngine, step: &str) -> f64 {
    step_end(&serde_json::to_value(live.report()).unwrap(), step)
}

/// `free` (of a tipped device) submitted now and aborted half-way to its eject: it fails, the
/// tips stay on (`second_take` is refused: a tip on already), the spots it was to fill stay empty
/// (the same free is accepted again and runs). Returns what ran (checked) and the abort instant.
pub(crate) fn abort_a_free_half_way(
    time: &gantry_dispatch::VirtualClock,
    live: &gantry_engine::LiveEngine,
    free: &str,
    second_take: &str,
) -> (Value, f64) {
    let t = time.now();
    let first = live.submit(free).unwrap();
    let eject = live_step(live, "eject");
    let abort_at = t + (eject - t) / 2.0;
    time.advance_to(abort_at);
    first[0].abort().expect("abort");
    assert!(first[0].wait().is_err());
    let err = live.submit(second_take).unwrap_err().to_string();
    assert!(err.contains("has a tip on already"), "{err}");
    let again = live
        .submit(free)
        .unwrap_or_else(|e| panic!("after the abort: {e}"));
    time.run_until_idle();
    again[0].wait().unwrap_or_else(|e| panic!("{e:?}"));
    (crate::live::finish_and_check(time, live), abort_at)
}

fn tips_of_cone(report: &Value) -> Vec<Value> {
    body(report, "liha/1/cone")["tips"]
        .as_array()
        .cloned()
        .unwrap_or_default()
}

#[test]
fn a_take_aborted_before_its_tip_goes_on_leaves_no_tip_and_the_spot_full() {
    let (time, live) = live_deck();
    let take = live.submit("take liha/1 tips200_1:A1").unwrap();
    let attach = live_step(&live, "attach");
    // Half-way to the spot: the tip is not on yet.
    time.advance_to(attach / 2.0);
    take[0].abort().expect("abort");
    assert!(take[0].wait().is_err());
    // The channel has no tip and A1 still holds one: the same take is accepted and runs.
    let again = live
        .submit("take liha/1 tips200_1:A1")
        .unwrap_or_else(|e| panic!("after the abort: {e}"));
    time.run_until_idle();
    again[0].wait().unwrap_or_else(|e| panic!("{e:?}"));
    let ran = crate::live::finish_and_check(&time, &live);
    // One tip only, the second take's: it went on after the abort.
    let tips = tips_of_cone(&ran);
    assert_eq!(tips.len(), 1, "{tips:?}");
    assert!(tips[0]["from"].as_f64().unwrap() > attach / 2.0);
    assert!(tips[0]["until"].is_null());
    // And a second tip is refused: the engine knows this one is on.
    let err = live
        .submit("take liha/1 tips200_1:A2")
        .unwrap_err()
        .to_string();
    assert!(err.contains("has a tip on already"), "{err}");
}

#[test]
fn a_free_aborted_before_its_tip_comes_off_leaves_the_tip_on() {
    let (time, live) = live_deck();
    let take = live.submit("take liha/1 tips200_1:A1").unwrap();
    time.run_until_idle();
    take[0].wait().unwrap_or_else(|e| panic!("{e:?}"));
    // Still tipped: a second take is refused; A1 still empty: the free back into it is accepted
    // (into a full spot it would be refused).
    let (ran, abort_at) = abort_a_free_half_way(
        &time,
        &live,
        "free liha/1 tips200_1:A1",
        "take liha/1 tips200_1:A2",
    );
    let tips = tips_of_cone(&ran);
    assert_eq!(tips.len(), 1, "{tips:?}");
    assert!(tips[0]["until"].as_f64().unwrap() > abort_at);
}

#[test]
fn a_take_paused_before_its_tip_goes_on_takes_it_when_resumed() {
    let (time, live) = live_deck();
    let take = live.submit("take liha/1 tips200_1:A1").unwrap();
    let attach = live_step(&live, "attach");
    time.advance_to(attach / 2.0);
    take[0].pause().expect("pause");
    // Let it come to rest (braking), then resume: planned again, it takes the tip.
    time.advance_to(attach / 2.0 + 1.0);
    take[0].resume().unwrap_or_else(|e| panic!("resume: {e}"));
    time.run_until_idle();
    take[0].wait().unwrap_or_else(|e| panic!("{e:?}"));
    let ran = crate::live::finish_and_check(&time, &live);
    let tips = tips_of_cone(&ran);
    assert_eq!(tips.len(), 1, "{tips:?}");
    assert!(tips[0]["from"].as_f64().unwrap() > attach / 2.0 + 1.0);
}

#[test]
fn a_take_that_fails_with_a_fault_before_its_tip_goes_on_leaves_no_tip() {
    let (time, live) = live_deck();
    let take = live.submit("take liha/1 tips200_1:A1").unwrap();
    let attach = live_step(&live, "attach");
    // The LiHa's x drive faults half-way to the spot (the arm is still on its way: x 104.5 → 213.5).
    let sim = live.simulated_controller("liha").expect("a simulated arm");
    sim.inject_fault(gantry_dispatch::InjectedFault {
        time: attach / 4.0,
        axis: Some(0),
        kind: gantry_dispatch::InjectedKind::Drive,
        reason: "issue 17 fault mid-take".into(),
    });
    time.run_until_idle();
    assert!(
        take[0].wait().is_err(),
        "the take should fail with the fault"
    );
    // The engine knows the tip never went on and A1 still holds it: a take from A1 resolves (the
    // faulted arm may then refuse to run it; that is the controller's answer, not a tip error).
    if let Err(e) = live.submit("take liha/1 tips200_1:A1") {
        let e = e.to_string();
        assert!(
            !e.contains("tip on already") && !e.contains("is empty"),
            "{e}"
        );
    }
    time.run_until_idle();
    let planned = serde_json::to_value(live.report()).unwrap();
    for t in tips_of_cone(&planned) {
        assert!(t["from"].as_f64().unwrap() > attach / 4.0, "{t}");
    }
    crate::live::finish_and_check(&time, &live);
}
