//! The MCA96 head taking and dropping a whole rack of tips (issue 17), on
//! `scenes/evo150-mca96.toml` (a bare head: cones with a `tip_grid` that `takes_tips`): planned,
//! judged by the independent checker as planned and (through the [`Twin`]) as executed, and live
//! stops during a take or a free, whose executed trajectories the checker judges too. The deck's
//! LiHa is the default deck's (DiTi cones, its region's labware with openings and tips): it takes a
//! tip, pipettes inside the troughs and drops the tip, as the stamping protocol's LiHa does.
//!
//! Hand arithmetic from the deck file (its values sourced there from
//! ../shared/data/evo150_scene_facts.json):
//! * The head's cones: 8 × 12 at 9 mm centred on its origin, so cone A1 is 5.5 · 9 = 49.5 left of
//!   and 3.5 · 9 = 31.5 behind the origin; the origin is the cones' end; the cones are 11 long and
//!   the housing starts above them. A tip is 58.5 long and fits 11.0 over a cone: 47.5 longer.
//! * `mca_tips_1` stands at min [798.12, 265.01, 6], max [925.88, 350.49, 62]; spot A1 14.6 from
//!   its left and 12.3 from its rear edge: (812.72, 338.19). With cone A1 over it the origin is at
//!   (812.72 + 49.5, 338.19 − 31.5) = (862.22, 306.69). The spots' bottom is the rack's floor (6),
//!   so the cones' end stops 47.5 above it: z 53.5.
//! * `mca_waste_1` stands at min [954.62, 57.21, 54], max [1082.38, 142.69, 110], one opening
//!   centred: (1018.5, 99.95); the tip block is centred on the origin (−49.5 + 5.5 · 9 = 0,
//!   31.5 − 3.5 · 9 = 0), so the origin goes to (1018.5, 99.95); tips drop with their ends at its
//!   dispense height 54 + 56 = 110, the cones' end 47.5 higher: 157.5.
//! * `plate_5`: min [798.12, 73.01, 6], max [925.88, 158.49, 20.35]; A1 at (798.12 + 14.38,
//!   158.49 − 11.24) = (812.5, 147.25), the head's origin over it at (862, 115.75); the wells'
//!   bottom 6 + 3.9 = 9.9.

use gantry_engine::{EngineError, Rejection, TipRefusal};
use gantry_geometry::{load_scene_str, Scene};
use serde_json::Value;

use crate::checker::position;
use crate::tips::{body, step_end};
use crate::twin::Twin;

fn mca_deck() -> Scene {
    let rel = "scenes/evo150-mca96.toml";
    let text = std::fs::read_to_string(gantry_throughput::root().join(rel)).expect("deck file");
    load_scene_str(&text, rel).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

fn head_tips(report: &Value) -> Vec<Value> {
    body(report, "mca96/1/tips")["tips"]
        .as_array()
        .cloned()
        .unwrap_or_default()
}

fn near(got: f64, want: f64, what: &str) {
    assert!((got - want).abs() < 1e-6, "{what}: {got}, want {want}");
}

#[test]
fn the_head_takes_a_whole_rack_pipettes_into_wells_and_drops_the_tips_into_the_waste() {
    let e = Twin::new(mca_deck());
    let (plan, report) = e.plan_checked("take mca96/1 mca_tips_1");
    let attach = step_end(&report, "attach");
    for (axis, want) in [("x", 862.22), ("y", 306.69), ("z", 53.5)] {
        let got = position(&report, "mca96/1/tips", axis, attach).unwrap();
        near(got, want, axis);
    }
    // The tip: the head's cones' box is 47.5 longer from the attach on (the report says so, and
    // the checker lengthened the box by it).
    let tips = head_tips(&report);
    assert_eq!(tips.len(), 1, "{tips:?}");
    near(tips[0]["extension"].as_f64().unwrap(), 47.5, "extension");
    assert_eq!(tips[0]["from"].as_f64().unwrap(), attach);
    assert!(tips[0]["until"].is_null());
    // Then fully up: z 250, the top of its range.
    let end = report["makespan"].as_f64().unwrap();
    near(position(&report, "mca96/1", "z", end).unwrap(), 250.0, "z");
    e.commit(&plan).unwrap();

    // Over plate_5 and down: the tips' ends 1 mm above the wells' bottom (9.9 + 1), the cones
    // 47.5 higher.
    let (plan, _) = e.plan_checked("move mca96 to plate_5:A1");
    e.commit(&plan).unwrap();
    let (plan, report) = e.plan_checked("move mca96/1 to plate_5:A1 z=bottom+1mm");
    let end = report["makespan"].as_f64().unwrap();
    near(position(&report, "mca96/1", "x", end).unwrap(), 862.0, "x");
    near(position(&report, "mca96/1", "y", end).unwrap(), 115.75, "y");
    near(
        position(&report, "mca96/1", "z", end).unwrap(),
        10.9 + 47.5,
        "z",
    );
    e.commit(&plan).unwrap();
    let (plan, _) = e.plan_checked("move mca96/1 z=160mm");
    e.commit(&plan).unwrap();

    let (plan, report) = e.plan_checked("free mca96/1 mca_waste_1");
    let eject = step_end(&report, "eject");
    for (axis, want) in [("x", 1018.5), ("y", 99.95), ("z", 157.5)] {
        let got = position(&report, "mca96/1/tips", axis, eject).unwrap();
        near(got, want, axis);
    }
    let tips = head_tips(&report);
    assert_eq!(tips[0]["until"].as_f64().unwrap(), eject);
    e.commit(&plan).unwrap();

    // All 96 spots of mca_tips_1 are empty now: the head can take it neither again nor partly.
    let err = e.plan("take mca96/1 mca_tips_1").unwrap_err().to_string();
    assert!(
        err.contains("`mca_tips_1` is not full: 96 of its spots are empty"),
        "{err}"
    );
    assert!(err.ends_with("             ^^^^^^^^^^"), "{err}");
    // But it is an empty rack the head may drop tips into: take the second rack, put its tips
    // back into the first (the same pose as the take from it: the floor, 53.5), which is then
    // full again.
    let (plan, _) = e.plan_checked("take mca96/1 mca_tips_2");
    e.commit(&plan).unwrap();
    let (plan, report) = e.plan_checked("free mca96/1 mca_tips_1");
    let eject = step_end(&report, "eject");
    for (axis, want) in [("x", 862.22), ("y", 306.69), ("z", 53.5)] {
        let got = position(&report, "mca96/1/tips", axis, eject).unwrap();
        near(got, want, axis);
    }
    e.commit(&plan).unwrap();
    let (plan, _) = e.plan_checked("take mca96/1 mca_tips_1");
    e.commit(&plan).unwrap();
}

#[test]
fn head_tip_refusals_point_at_the_bad_token() {
    let e = Twin::new(mca_deck());
    for (text, message, under) in [
        (
            "free mca96/1 mca_waste_1",
            "`mca96/1` has no tip to drop",
            "     ^^^^^^^",
        ),
        // A spot other than A1: the head's grid would stand one row off the rack.
        (
            "take mca96/1 mca_tips_1:B1",
            "do not line up with `mca_tips_1`",
            "             ^^^^^^^^^^^^^",
        ),
        (
            "take mca96/1 plate_5",
            "`plate_5` holds no tips",
            "             ^^^^^^^",
        ),
    ] {
        let err = e.plan(text).unwrap_err().to_string();
        assert!(err.contains(message), "{text}: {err}");
        assert!(err.ends_with(under), "{text}: {err}");
    }
    let (plan, _) = e.plan_checked("take mca96/1 mca_tips_1");
    e.commit(&plan).unwrap();
    for (text, message, under) in [
        (
            "take mca96/1 mca_tips_2",
            "`mca96/1` has a tip on already",
            "     ^^^^^^^",
        ),
        // Into a plate from B1: the head's grid would stand one row off it.
        (
            "free mca96/1 plate_5:B1",
            "do not line up with `plate_5` (8 × 12 tips at 9 mm, 8 × 12 openings at 9 mm, from B1)",
            "             ^^^^^^^^^^",
        ),
        // mca_tips_2 is full: not a place to drop tips.
        (
            "free mca96/1 mca_tips_2",
            "`mca_tips_2` still holds 96 tips",
            "             ^^^^^^^^^^",
        ),
    ] {
        let err = e.plan(text).unwrap_err().to_string();
        assert!(err.contains(message), "{text}: {err}");
        assert!(err.ends_with(under), "{text}: {err}");
    }
    // Within one group the resolver sees the deck as the group starts; the engine refuses, typed,
    // what an earlier statement of the group made impossible.
    let err = e
        .plan("free mca96/1 mca_waste_1; free mca96/1 mca_waste_1")
        .unwrap_err();
    assert!(
        matches!(&err, EngineError::Refused { reason, .. }
            if matches!(**reason, Rejection::Tip(TipRefusal::NoTip { .. }))),
        "{err}"
    );
    let err = e
        .plan("free mca96/1 mca_tips_1; free mca96/1 mca_tips_1")
        .unwrap_err();
    assert!(
        matches!(&err, EngineError::Refused { reason, .. }
            if matches!(**reason, Rejection::Tip(TipRefusal::NoTip { .. }))),
        "{err}"
    );
}

#[test]
fn a_grid_of_another_pitch_does_not_line_up_with_the_head() {
    // The deck with plate_5 as a 384-well plate (16 × 24 at 4.5 mm, the default deck's
    // plate384_1 grid): more than one opening, and not the head's 8 × 12 at 9 mm.
    let rel = "scenes/evo150-mca96.toml";
    let text = std::fs::read_to_string(gantry_throughput::root().join(rel)).expect("deck file");
    let plate_96 = "openings = { rows = 8, columns = 12, pitch = [9.0, 9.0], first = [14.38, 11.24], footprint = [5.76, 5.76], bottom = 3.9, start = 13.2, dispense = 13.2, travel = 23.2 }";
    let plate_384 = "openings = { rows = 16, columns = 24, pitch = [4.5, 4.5], first = [12.1, 9.0], footprint = [3.7, 3.7], bottom = 3.9, start = 16.0, dispense = 14.0, travel = 20.0 }";
    assert_eq!(text.matches(plate_96).count(), 1, "plate_5's grid");
    let scene = load_scene_str(&text.replace(plate_96, plate_384), rel).expect("deck");
    let e = Twin::new(scene);
    let (plan, _) = e.plan_checked("take mca96/1 mca_tips_1");
    e.commit(&plan).unwrap();
    let err = e.plan("free mca96/1 plate_5").unwrap_err().to_string();
    assert!(
        err.contains("the tips of `mca96/1` do not line up with `plate_5` (8 × 12 tips at 9 mm, 16 × 24 openings at 4.5 mm)"),
        "{err}"
    );
    assert!(err.ends_with("             ^^^^^^^"), "{err}");
}

#[test]
fn a_tipped_head_cannot_stand_where_its_bare_cones_could() {
    // Half a pitch right of plate_5's A1 alignment (862 + 4.5) at z 60: the bare cones end at 60,
    // 39.65 above the plate's top (20.35), and the housing (from 60 + 11 − 1 = 70) clears the
    // grid-23 carrier (62.5) and mca_tips_2 (62). With tips their ends are at 60 − 47.5 = 12.5:
    // inside plate_5 and, half a pitch off, on the ribs between its wells.
    let target = "move mca96/1 x=866.5mm y=115.75mm z=60mm";
    let bare = Twin::new(mca_deck());
    let (plan, _) = bare.plan_checked(target);
    bare.commit(&plan).unwrap();

    let tipped = Twin::new(mca_deck());
    let (plan, _) = tipped.plan_checked("take mca96/1 mca_tips_1");
    tipped.commit(&plan).unwrap();
    let err = tipped.plan(target).unwrap_err().to_string();
    assert!(err.contains("plate_5"), "{err}");
}

/// The default deck with a bare MCA96 head like that of `scenes/evo150-mca96.toml` (cones 11
/// long, the housing above them, `takes_tips`).
fn default_with_bare_head() -> Scene {
    let text = gantry_geometry::DEFAULT_SCENE_TOML
        .replace(
            "box = { min = [-75.0, -55.0, 47.5], max = [75.0, 55.0, 330.0] }",
            "box = { min = [-75.0, -55.0, 11.0], max = [75.0, 55.0, 330.0] }",
        )
        .replace(
            "box = { min = [-51.5, -33.5, 0.0], max = [51.5, 33.5, 47.5] }",
            "box = { min = [-51.5, -33.5, 0.0], max = [51.5, 33.5, 11.0] }",
        )
        .replace(
            "footprint = [4.0, 4.0] }",
            "footprint = [4.0, 4.0], takes_tips = true }",
        );
    assert_ne!(text, gantry_geometry::DEFAULT_SCENE_TOML);
    load_scene_str(&text, "evo150 with a bare head").expect("deck")
}

#[test]
fn a_rack_a_channel_took_one_tip_from_is_refused_to_the_head() {
    // tips200sbs_1 (8 × 12 at 9 mm, its grid lines up with the head's) on the default deck:
    // A1 at (798.62 + 14.6, 392.99 − 11.9) = (813.22, 381.09); row E is 4 · 9 lower, at y
    // 345.09, within channel 1's reach (… 346.5).
    let e = Twin::new(default_with_bare_head());
    let (plan, _) = e.plan_checked("take liha/1 tips200sbs_1:E1");
    e.commit(&plan).unwrap();
    let err = e.plan("take mca96/1 tips200sbs_1").unwrap_err().to_string();
    assert!(
        err.contains("`tips200sbs_1` is not full: 1 of its spots are empty"),
        "{err}"
    );
    assert!(err.ends_with("             ^^^^^^^^^^^^"), "{err}");
    // The engine's own check (a group whose first statement empties the spot): typed.
    let e = Twin::new(default_with_bare_head());
    let err = e
        .plan("take liha/1 tips200sbs_1:E1; take mca96/1 tips200sbs_1")
        .unwrap_err();
    assert!(
        matches!(&err, EngineError::Refused { reason, .. }
            if matches!(**reason, Rejection::Tip(TipRefusal::RackNotFull { empty: 1, .. }))),
        "{err}"
    );
}

#[test]
fn a_head_with_fixed_tips_takes_none() {
    // The default deck's MCA96 keeps its tips fixed (its tip grid does not take tips): `take` is
    // for heads that take them, and its moves into wells work as before (tests/integration/mca.rs).
    let e = Twin::new(gantry_geometry::default_scene());
    let err = e.plan("take mca96/1 tips200sbs_1").unwrap_err().to_string();
    assert!(
        err.contains("`mca96/1` has no pipetting channel to take tips"),
        "{err}"
    );
    assert!(err.ends_with("     ^^^^^^^"), "{err}");
    // A plate is still a gripper's business: not a tip rack, so the old message.
    let err = e.plan("take mca96/1 plate_1").unwrap_err().to_string();
    assert!(err.contains("`mca96/1` is not a gripper"), "{err}");
}

// ---- the LiHa of the MCA96 deck: the default deck's DiTi cones --------------------------------------

/// The bodies of the MCA96 deck's LiHa (the arm, its channels, their cones) and the labware of its
/// region (grids 1-11) are the default deck's: same boxes, axes, homes, cones and openings.
#[test]
fn the_mca96_decks_liha_and_its_labware_are_the_default_decks() {
    let mca = mca_deck();
    let default = gantry_geometry::default_scene();
    let parent = |s: &Scene, b: &gantry_geometry::Body| b.parent.map(|p| s.body(p).id.clone());
    let mut n = 0;
    for b in default.bodies.iter().filter(|b| b.id.starts_with("liha")) {
        let m = mca.body(mca.body_id(&b.id).unwrap_or_else(|| panic!("no {}", b.id)));
        assert_eq!(parent(&mca, m), parent(&default, b), "{}", b.id);
        let unparented = |b: &gantry_geometry::Body| gantry_geometry::Body {
            parent: None,
            ..b.clone()
        };
        assert_eq!(unparented(m), unparented(b), "{}", b.id);
        n += 1;
    }
    // The arm, 8 channels, 8 cones.
    assert_eq!(n, 17);
    assert_eq!(
        mca.bodies
            .iter()
            .filter(|b| b.id.starts_with("liha"))
            .count(),
        17
    );
    for id in [
        "trough100_1",
        "trough100_2",
        "trough100_3",
        "tips200_1",
        "tips200_2",
        "tips200_3",
        "tips1000_1",
        "tips1000_2",
        "diti_waste_1",
    ] {
        let o = |s: &Scene| s.objects[s.object_id(id).expect("object").index()].clone();
        assert_eq!(o(&mca), o(&default), "{id}");
        assert!(o(&mca).openings.is_some(), "{id}");
    }
}

/// On the MCA96 deck the LiHa takes a tip, pipettes inside the troughs and drops the tip into the
/// DiTi waste, as `protocols/stamping-evo150-mca96.gantry` does. Hand arithmetic from the deck file:
/// * `tips200_1`: min [201.3, 265.7, 4.5], max [328.3, 354.2, 104.5]; spot A1 12.2 from its left and
///   13.2 from its rear edge: (213.5, 341.0); the spots' bottom 4.5 + 41.5 = 46, so the cone's end
///   (`liha/1`'s origin) stops one extension, 58.5 − 11.0 = 47.5, above it: 93.5.
/// * `trough100_3`: min [138, 67.2, 10], max [162, 151.2, 101]; its one opening's centre 11.7 from
///   the left and 40.9 from the rear edge: (149.7, 110.3). `z=top-40mm` puts the tip's end at 61,
///   the cone's end at 108.5.
/// * `trough100_1`: max y 343.2, so its centre is at (149.7, 302.3); `z=dispense` puts the tip's
///   end at 10 + 87.4 = 97.4, the cone's end at 144.9.
/// * `diti_waste_1`: min [341, −4.3, 4.5], max [484, 150.7, 130]; its opening centred
///   (341 + 71.5, −4.3 + 77.5) = (412.5, 73.2); the tip drops with its end at the dispense height
///   4.5 + 125.5 = 130, the cone's end at 177.5.
#[test]
fn the_mca96_decks_liha_takes_a_tip_pipettes_in_the_troughs_and_drops_it_into_the_waste() {
    let e = Twin::new(mca_deck());
    let (plan, report) = e.plan_checked("take liha/1 tips200_1:A1");
    let attach = step_end(&report, "attach");
    for (axis, want) in [("x", 213.5), ("y", 341.0), ("z", 93.5)] {
        near(
            position(&report, "liha/1", axis, attach).unwrap(),
            want,
            axis,
        );
    }
    let tips = body(&report, "liha/1/cone")["tips"].as_array().unwrap();
    assert_eq!(tips.len(), 1, "{tips:?}");
    near(tips[0]["extension"].as_f64().unwrap(), 47.5, "extension");
    e.commit(&plan).unwrap();

    for (request, want) in [
        (
            "move liha/1 to trough100_3 z=top-40mm",
            [149.7, 110.3, 108.5],
        ),
        (
            "move liha/1 to trough100_3 z=travel",
            [149.7, 110.3, 10.0 + 114.2 + 47.5],
        ),
        (
            "move liha/1 to trough100_1 z=dispense",
            [149.7, 302.3, 144.9],
        ),
        ("move liha/1 z=223.5mm", [149.7, 302.3, 223.5]),
    ] {
        let (plan, report) = e.plan_checked(request);
        let end = report["makespan"].as_f64().unwrap();
        for (a, axis) in ["x", "y", "z"].into_iter().enumerate() {
            let got = position(&report, "liha/1", axis, end).unwrap();
            near(got, want[a], &format!("{request}: {axis}"));
        }
        e.commit(&plan).unwrap();
    }

    let (plan, report) = e.plan_checked("free liha/1 diti_waste_1");
    let eject = step_end(&report, "eject");
    for (axis, want) in [("x", 412.5), ("y", 73.2), ("z", 177.5)] {
        near(
            position(&report, "liha/1", axis, eject).unwrap(),
            want,
            axis,
        );
    }
    let tips = body(&report, "liha/1/cone")["tips"].as_array().unwrap();
    assert_eq!(tips[0]["until"].as_f64().unwrap(), eject);
    e.commit(&plan).unwrap();
    let err = e.plan("free liha/1 diti_waste_1").unwrap_err().to_string();
    assert!(err.contains("`liha/1` has no tip to drop"), "{err}");
}

// ---- live stops during a head's take or free -------------------------------------------------------

fn live_deck() -> (gantry_dispatch::VirtualClock, gantry_engine::LiveEngine) {
    crate::tips::live_on(mca_deck())
}

#[test]
fn a_head_take_aborted_before_its_tips_go_on_leaves_the_head_bare_and_the_rack_full() {
    let (time, live) = live_deck();
    let take = live.submit("take mca96/1 mca_tips_1").unwrap();
    let attach = crate::tips::live_step(&live, "attach");
    time.advance_to(attach / 2.0);
    take[0].abort().expect("abort");
    assert!(take[0].wait().is_err());
    bare_head_and_full_rack_after(&time, &live, attach / 2.0);
}

/// After a take of `mca_tips_1` that ended at `stopped` before its tips went on: no tips on the
/// head (a free is refused) and all 96 spots still full (the same take is accepted and takes them,
/// later than `stopped`); both reports pass the checker as one motion.
fn bare_head_and_full_rack_after(
    time: &gantry_dispatch::VirtualClock,
    live: &gantry_engine::LiveEngine,
    stopped: f64,
) {
    let err = live
        .submit("free mca96/1 mca_waste_1")
        .unwrap_err()
        .to_string();
    assert!(err.contains("has no tip to drop"), "{err}");
    let again = live
        .submit("take mca96/1 mca_tips_1")
        .unwrap_or_else(|e| panic!("after the stop: {e}"));
    time.run_until_idle();
    again[0].wait().unwrap_or_else(|e| panic!("{e:?}"));
    let ran = crate::live::finish_and_check(time, live);
    let tips = head_tips(&ran);
    assert_eq!(tips.len(), 1, "{tips:?}");
    assert!(tips[0]["from"].as_f64().unwrap() > stopped);
    assert!(tips[0]["until"].is_null());
}

#[test]
fn a_head_free_aborted_before_its_tips_come_off_keeps_them_and_the_rack_empty() {
    let (time, live) = live_deck();
    for request in ["take mca96/1 mca_tips_1", "take mca96/1 mca_tips_2"] {
        let h = live.submit(request).unwrap();
        time.run_until_idle();
        h[0].wait().unwrap_or_else(|e| panic!("{request}: {e:?}"));
        if request.ends_with("_1") {
            let h = live.submit("free mca96/1 mca_waste_1").unwrap();
            time.run_until_idle();
            h[0].wait().unwrap_or_else(|e| panic!("{e:?}"));
        }
    }
    // Tips of mca_tips_2 on; mca_tips_1 empty. Back into mca_tips_1, aborted half-way: still
    // tipped, and mca_tips_1 still empty everywhere, so the same free is accepted again.
    let (ran, abort_at) = crate::tips::abort_a_free_half_way(
        &time,
        &live,
        "free mca96/1 mca_tips_1",
        "take mca96/1 mca_tips_3",
    );
    let tips = head_tips(&ran);
    assert_eq!(tips.len(), 2, "{tips:?}");
    assert!(tips[1]["until"].as_f64().unwrap() > abort_at);
    // mca_tips_1 holds tips again: a take from it is accepted once the head is bare … which it
    // is now; the rack is full.
    let h = live
        .submit("take mca96/1 mca_tips_1")
        .unwrap_or_else(|e| panic!("mca_tips_1 should be full: {e}"));
    time.run_until_idle();
    h[0].wait().unwrap_or_else(|e| panic!("{e:?}"));
}

#[test]
fn a_head_take_paused_before_its_tips_go_on_takes_them_when_resumed() {
    let (time, live) = live_deck();
    let take = live.submit("take mca96/1 mca_tips_1").unwrap();
    let attach = crate::tips::live_step(&live, "attach");
    time.advance_to(attach / 2.0);
    take[0].pause().expect("pause");
    // At rest (braking), then resumed: planned again from where it stopped, it takes the tips.
    time.advance_to(attach / 2.0 + 1.0);
    take[0].resume().unwrap_or_else(|e| panic!("resume: {e}"));
    time.run_until_idle();
    take[0].wait().unwrap_or_else(|e| panic!("{e:?}"));
    let ran = crate::live::finish_and_check(&time, &live);
    let tips = head_tips(&ran);
    assert_eq!(tips.len(), 1, "{tips:?}");
    assert!(tips[0]["from"].as_f64().unwrap() > attach / 2.0 + 1.0);
    // The cones' end at the attach: 53.5 over the rack's floor, A1 over A1, as planned.
    let from = tips[0]["from"].as_f64().unwrap();
    for (axis, want) in [("x", 862.22), ("y", 306.69), ("z", 53.5)] {
        near(
            position(&ran, "mca96/1/tips", axis, from).unwrap(),
            want,
            axis,
        );
    }
}

/// A stall of the head's controller half-way to its attach (issue 16, a fault mid-take): the take
/// resolves once, failed with the fault; the head stays bare (a free is refused) and all 96 spots
/// stay full (the same take is accepted again and takes them); the engine's timeline and what ran
/// pass the checker and are one motion.
#[test]
fn a_head_take_whose_controller_stalls_before_its_tips_go_on_fails_and_leaves_the_rack_full() {
    let (time, live) = live_deck();
    let take = live.submit("take mca96/1 mca_tips_1").unwrap();
    let attach = crate::tips::live_step(&live, "attach");
    live.simulated_controller("mca96/1")
        .expect("the head is simulated")
        .inject_fault(gantry_dispatch::InjectedFault {
            time: attach / 2.0,
            axis: None,
            kind: gantry_dispatch::InjectedKind::Stall,
            reason: "issue 16 head take".into(),
        });
    time.run_until_idle();
    let failed = take[0].wait().expect_err("the stall fails the take");
    assert!(
        failed.to_string().contains("issue 16 head take"),
        "{failed}"
    );
    assert!(take[0].try_outcome().is_some_and(|o| o.is_err()));
    bare_head_and_full_rack_after(&time, &live, attach / 2.0);
}
