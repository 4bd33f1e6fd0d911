//! Taking, freeing and carrying plates on the default deck (issue 7: `take`, `free`, the
//! action-oriented `move plate_1, site_g23_2` of thesis §3.1.16), judged by the independent checker.
//!
//! Expected places are computed here from the scene's numbers (the plate's box, the site's box, the
//! gripper's reach), not read from the engine's output.

use gantry_engine::{Config, EngineError};
use gantry_geometry::default_scene;
use serde_json::Value;

use crate::checker::{assert_valid, check, Kind};
use crate::scenarios::report_json;
use crate::twin::Twin;

/// The planning engine of a test; what it commits is also run live when the test ends ([`Twin`]).
fn engine() -> Twin {
    Twin::new(default_scene())
}

fn object<'a>(report: &'a Value, id: &str) -> &'a Value {
    report["objects"]
        .as_array()
        .unwrap()
        .iter()
        .find(|o| o["id"] == id)
        .unwrap_or_else(|| panic!("no object `{id}` in the report"))
}

fn scene_box(id: &str) -> ([f64; 3], [f64; 3]) {
    let s = default_scene();
    let o = &s.objects[s.object_id(id).unwrap().index()];
    (o.aabb.min, o.aabb.max)
}

/// The min corner of a carried object at `t`, from its `origin` segments in the report.
fn corner_at(report: &Value, id: &str, t: f64) -> [f64; 3] {
    let o = object(report, id);
    std::array::from_fn(|a| {
        let segs = o["origin"][["x", "y", "z"][a]].as_array().unwrap();
        let s = segs
            .iter()
            .find(|s| s["t0"].as_f64().unwrap() <= t && t <= s["t1"].as_f64().unwrap())
            .unwrap();
        let tau = t - s["t0"].as_f64().unwrap();
        let c: Vec<f64> = s["c"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        c.iter().rev().fold(0.0, |acc, ci| acc * tau + ci)
    })
}

fn makespan(report: &Value) -> f64 {
    report["makespan"].as_f64().unwrap()
}

#[track_caller]
fn refused(result: Result<gantry_engine::Plan, EngineError>, words: &[&str]) {
    match result {
        Ok(_) => panic!("expected a refusal mentioning {words:?}"),
        Err(e) => {
            let text = e.to_string();
            for w in words {
                assert!(text.contains(w), "`{text}` should mention `{w}`");
            }
        }
    }
}

#[test]
fn transfer_plate_to_an_empty_site() {
    let e = engine();
    let plan = e.plan("move plate_1, site_g23_2").unwrap();
    let report = report_json(&plan);
    assert_valid(&report);
    let (pmin, pmax) = scene_box("plate_1");
    let (smin, smax) = scene_box("site_g23_2");
    // Set down centred on the site's footprint, bottom on the site's top (within the 1 nm gap).
    let end = corner_at(&report, "plate_1", makespan(&report));
    for a in 0..2 {
        let centre = 0.5 * (smin[a] + smax[a]);
        let want = centre - 0.5 * (pmax[a] - pmin[a]);
        assert!(
            (end[a] - want).abs() < 1e-9,
            "axis {a}: {} vs {want}",
            end[a]
        );
    }
    assert!(
        (end[2] - smax[2]).abs() < 1e-5,
        "bottom {} on top {}",
        end[2],
        smax[2]
    );
    // Carried at the gripper's travel height: its top reach is z = 250 (scene), gripped at the
    // plate's mid-height, so the plate's bottom is 250 − (mid − bottom) while it crosses.
    let moves = report["moves"].as_array().unwrap();
    let carry = moves
        .iter()
        .find(|m| m["step"] == "carry")
        .expect("a carry step");
    let t = 0.5 * (carry["start"].as_f64().unwrap() + carry["end"].as_f64().unwrap());
    let mid = 0.5 * (pmin[2] + pmax[2]);
    assert!((corner_at(&report, "plate_1", t)[2] - (250.0 - (mid - pmin[2]))).abs() < 1e-9);
    // The steps in order, one grip and one release.
    let steps: Vec<&str> = moves.iter().map(|m| m["step"].as_str().unwrap()).collect();
    assert_eq!(
        steps,
        ["approach", "approach", "grip", "lift", "carry", "lower", "release", "retreat"]
    );
    let carried = object(&report, "plate_1")["carried"].as_array().unwrap();
    assert_eq!(carried.len(), 1);
    assert_eq!(carried[0]["by"], "roma/1");
}

#[test]
fn take_and_free_in_place_leaves_the_plate_where_it_was() {
    let e = engine();
    let plan = e.plan("take roma/1 plate_2").unwrap();
    e.commit(&plan).unwrap();
    let plan = e.plan("free roma/1").unwrap();
    let report = report_json(&plan);
    assert_valid(&report);
    let (pmin, _) = scene_box("plate_2");
    let end = corner_at(&report, "plate_2", makespan(&report));
    for a in 0..3 {
        assert!((end[a] - pmin[a]).abs() < 1e-9, "axis {a}");
    }
}

#[test]
fn a_plate_moves_with_the_gripper_that_holds_it() {
    let e = engine();
    e.commit(&e.plan("take roma/1 plate_2").unwrap()).unwrap();
    let t0 = e.makespan();
    let plan = e.plan("move roma/1 z=200").unwrap();
    let report = report_json(&plan);
    assert_valid(&report);
    let (pmin, pmax) = scene_box("plate_2");
    let grip = 0.5 * (pmin[2] + pmax[2]);
    let before = corner_at(&report, "plate_2", t0);
    let after = corner_at(&report, "plate_2", makespan(&report));
    assert!((before[2] - pmin[2]).abs() < 1e-9);
    assert!((after[2] - (pmin[2] + 200.0 - grip)).abs() < 1e-9);
    assert!((after[0] - before[0]).abs() < 1e-9 && (after[1] - before[1]).abs() < 1e-9);
}

#[test]
fn freeing_a_plate_in_the_air_is_refused() {
    let e = engine();
    e.commit(&e.plan("take roma/1 plate_2").unwrap()).unwrap();
    e.commit(&e.plan("move roma/1 z=200").unwrap()).unwrap();
    refused(
        e.plan("free roma/1"),
        &["plate_2", "left in the air", "mp3pos_g17"],
    );
}

#[test]
fn take_and_free_mistakes_are_refused_with_reasons() {
    let e = engine();
    refused(e.plan("free roma/1"), &["holds nothing"]);
    e.commit(&e.plan("take roma/1 plate_2").unwrap()).unwrap();
    refused(e.plan("take roma/1 plate_1"), &["already holds", "plate_2"]);
    refused(
        e.plan("free roma/1 plate_1"),
        &["holds `plate_2`", "not `plate_1`"],
    );
    refused(e.plan("move plate_2, plate_2"), &["itself"]);
    // A channel is not a gripper (the request language says so before planning).
    refused(e.plan("take liha/1 plate_1"), &["liha/1"]);
}

/// A plate moved onto the site it stands on, by a gripper whose carry needs no lift: it is set down
/// 1 nm above where it was gripped, a move shorter than the route map's µm grid that must still be
/// made (soak finding, seed 1 case 14: the plan ended 1 nm short of its reported target and the
/// checker saw the target missed).
#[test]
fn transfer_onto_the_site_it_stands_on_reaches_its_pose() {
    let scene = gantry_geometry::load_scene_str(SET_DOWN_DECK, "set-down.toml").unwrap();
    let e = Twin::new(scene);
    let plan = e.plan("move plate, site").unwrap();
    // Committed, so the twin also runs it on simulated controllers when the test ends and judges
    // what they executed.
    e.commit(&plan).unwrap();
    let report = report_json(&plan);
    // The checker holds every move's end to its reported target (1e-6 mm).
    assert_valid(&report);
    let lower = report["moves"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["step"] == "lower")
        .expect("a lower step");
    // Gripped at mid-height 7.5 of the 15 mm plate on the site's top z = 0; set down 1e-6 above.
    assert!((lower["target"]["z"].as_f64().unwrap() - 7.500001).abs() < 1e-12);
    let end = corner_at(&report, "plate", makespan(&report));
    assert!((end[2] - 1e-6).abs() < 1e-9, "bottom {}", end[2]);
}

/// One arm with a gripper, a plate on its site; the gripper's travel needs no lift to reach it.
const SET_DOWN_DECK: &str = r#"
name = "set-down"
deck = { min = [0.0, 0.0, 0.0], max = [2080.0, 600.0, 500.0] }

[[device]]
id = "arm"
mount = [0.0, 0.0, 420.0]
box = { min = [-39.0, 0.0, 0.0], max = [39.0, 600.0, 40.0] }
axes.x = { range = [854.0, 1466.0], v_max = 952.0, a_max = 2426.0 }
home = { x = 1160.0 }

[[device]]
id = "arm/g"
parent = "arm"
mount = [0.0, 0.0, -40.0]
box = { min = [-30.0, -30.0, 0.0], max = [30.0, 30.0, 40.0] }
axes.y = { range = [60.0, 540.0], v_max = 258.0, a_max = 1363.0 }
home = { y = 300.0 }

[[device]]
id = "arm/g/1"
parent = "arm/g"
mount = [0.0, 0.0, -380.0]
box = { min = [-15.0, -45.0, 0.0], max = [15.0, 45.0, 180.0] }
clearance = 0.5
gripper = true
axes.z = { range = [0.0, 200.0], v_max = 258.0, a_max = 1363.0 }
home = { z = 200.0 }

[[object]]
id = "site"
min = [1204.2, 398.0, 0.0]
max = [1294.2, 488.0, 0.0]

[[object]]
id = "plate"
min = [1209.2, 403.0, 0.0]
max = [1289.2, 483.0, 15.0]
movable = true
"#;

#[test]
fn transfer_onto_an_occupied_place_is_refused() {
    // The MP 4Pos carrier's centre falls between its sites 2 and 3, where plate_5 stands.
    refused(
        engine().plan("move plate_1, mp4pos_g29"),
        &["taken by `plate_5`"],
    );
}

#[test]
fn a_placed_plate_is_an_obstacle_for_other_arms() {
    let e = engine();
    // Before the transfer a channel may go down to z = 70 over the empty site (its box starts at the
    // fixed-tip end, above the flat site at z = 62.5) ...
    let (smin, smax) = scene_box("site_g23_2");
    let (cx, cy) = (0.5 * (smin[0] + smax[0]), 0.5 * (smin[1] + smax[1]));
    let down = format!("move liha/1 x={cx} y={cy} z=70");
    assert!(e.plan(&down).is_ok());
    // ... after it the plate stands there (62.5 .. 76.85) and the same target is inside it.
    e.commit(&e.plan("move plate_1, site_g23_2").unwrap())
        .unwrap();
    refused(e.plan(&down), &["plate_1"]);
}

#[test]
fn equal_transfers_give_equal_reports() {
    let a = report_json(&engine().plan("move plate_4, site_g35_3").unwrap());
    let b = report_json(&engine().plan("move plate_4, site_g35_3").unwrap());
    assert_valid(&a);
    assert_eq!(
        serde_json::to_string(&a).unwrap(),
        serde_json::to_string(&b).unwrap()
    );
}

#[test]
fn checker_catches_a_gripper_in_a_plate_outside_its_hold() {
    // The checker is the judge of the exemption: shrink it to nothing and the way down into the
    // plate and the hold itself must show up as overlaps of the gripper with the plate.
    let mut report = report_json(&engine().plan("move plate_1, site_g23_2").unwrap());
    report["objects"]
        .as_array_mut()
        .unwrap()
        .iter_mut()
        .find(|o| o["id"] == "plate_1")
        .unwrap()["carried"][0]["exempt"] = serde_json::json!([0.0, 0.0]);
    let v = check(&report);
    assert!(
        v.iter().any(|v| v.kind == Kind::ObjectOverlap
            && v.ids.contains(&"roma/1".to_owned())
            && v.ids.contains(&"plate_1".to_owned())),
        "{v:?}"
    );
}

#[test]
fn checker_catches_a_plate_that_moves_on_its_own() {
    // Without its holds the plate moves while nobody holds it.
    let mut report = report_json(&engine().plan("move plate_1, site_g23_2").unwrap());
    let o = report["objects"]
        .as_array_mut()
        .unwrap()
        .iter_mut()
        .find(|o| o["id"] == "plate_1")
        .unwrap();
    o.as_object_mut().unwrap().remove("carried");
    let v = check(&report);
    assert!(v.iter().any(|v| v.kind == Kind::CarryDrift), "{v:?}");
}

#[test]
fn arms_keep_working_while_a_plate_is_carried() {
    // roma carries plate_1 from grid 17 to grid 35; meanwhile liha goes to the left part of the
    // deck and mca96 is sent to x = 1150, into the way of roma over grid 35 (roma's box reaches
    // 65 + 2 mm right of its origin, mca96's 85 + 2 mm left of its own): it has to wait or give way.
    let e = engine();
    for (request, now) in [
        ("move plate_1, site_g35_3", 0.0),
        ("move liha/1 x=450 y=200", 0.5),
        ("move mca96 x=1150", 1.0),
    ] {
        let plan = e
            .plan_at(request, now)
            .unwrap_or_else(|err| panic!("`{request}` at {now} s: {err}"));
        assert_valid(&report_json(&plan));
        e.commit(&plan).unwrap();
    }
}

#[test]
fn a_plate_with_another_on_top_cannot_be_lifted_from_under_it() {
    // Stacks are not modelled as one load: plate_1 set down on plate_2 stays an obstacle, so
    // lifting plate_2 would push it through plate_1.
    let e = engine();
    e.commit(&e.plan("move plate_1, plate_2").unwrap()).unwrap();
    let report = report_json(&e.plan("move plate_4, site_g23_2").unwrap());
    assert_valid(&report);
    refused(e.plan("move plate_2, site_g23_2"), &["plate_1"]);
}

#[test]
fn the_demo_protocol_is_sound_and_brings_the_plate_back() {
    let script: Vec<&str> = include_str!("../../crates/cli/src/demo.gantry")
        .lines()
        .collect();
    let report = gantry_engine::plan_script(default_scene(), Config::default(), &script)
        .expect("the demo protocol plans");
    let report = serde_json::to_value(report).unwrap();
    assert_valid(&report);
    // Centred on site 1 of grid 17 again, which is where the deck file puts plate_1.
    let (pmin, _) = scene_box("plate_1");
    let end = corner_at(&report, "plate_1", makespan(&report));
    for a in 0..3 {
        assert!(
            (end[a] - pmin[a]).abs() < 1e-5,
            "axis {a}: {} vs {}",
            end[a],
            pmin[a]
        );
    }
    assert_eq!(
        object(&report, "plate_1")["carried"]
            .as_array()
            .unwrap()
            .len(),
        2
    );
}

#[test]
fn an_arm_pushed_aside_takes_its_plate_along_in_the_checks() {
    // Regression of a case the property test found (256 cases): roma holds deepwell_1 low, at its
    // grip height, when liha's move pushes roma along the rail. The push was verified with the
    // gripper's box instead of the carried plate's, so the plate was dragged through plate_4 and
    // the MP 4Pos carrier. Now the push sees the plate: the plan is refused or sound.
    let e = engine();
    e.commit(&e.plan("move roma y=100mm").unwrap()).unwrap();
    match e.plan_at(
        "take roma/1 deepwell_1; move liha/1 x=838mm y=63mm",
        0.5163977794943222,
    ) {
        Ok(plan) => assert_valid(&report_json(&plan)),
        Err(err) => {
            let text = err.to_string();
            assert!(
                text.contains("`deepwell_1` (held by `roma/1`)") && text.contains("plate_4"),
                "{text}"
            );
        }
    }
}

#[test]
fn a_held_plate_may_not_be_moved_into_another() {
    // roma holds plate_3 at its grip height (bottom z = 62.5, on the carrier's top); sending roma
    // 54.151 mm to the left would put plate_3's box (x 643.12 − 54.151 = 588.969 .. 716.729) into
    // plate_1 (x 493.12 .. 620.88, same y and z): refused at once, naming the held plate.
    let e = engine();
    e.commit(&e.plan("take roma/1 plate_3").unwrap()).unwrap();
    refused(
        e.plan("move roma x=652.849"),
        &["`plate_3` (held by `roma/1`)", "inside object `plate_1`"],
    );
    // Found by the property test (seed 4): the held plate was dragged through plate_1 on the
    // middle legs of an evading route, whose checks started the carried plate from the wrong place.
    e.commit(&e.plan("free roma/1").unwrap()).unwrap();
    let e = engine();
    e.commit(&e.plan("move roma y=100mm").unwrap()).unwrap();
    e.commit(
        &e.plan_at("move liha x=100mm; take roma/1 plate_3", 0.5163977794943222)
            .unwrap(),
    )
    .unwrap();
    match e.plan_at(
        "move liha x=100mm; move roma x=599mm y=490mm",
        2.8893753025408913,
    ) {
        Ok(plan) => assert_valid(&report_json(&plan)),
        Err(err) => assert!(err.to_string().contains("plate_3"), "{err}"),
    }
}

#[test]
fn a_plate_a_gripper_moved_is_not_changed_from_outside() {
    let e = engine();
    e.commit(&e.plan("take roma/1 plate_2").unwrap()).unwrap();
    let b = gantry_geometry::Aabb::from_corners([0.0; 3], [1.0; 3]);
    let err = e.update_object("plate_2", b, 0.0).unwrap_err().to_string();
    assert!(err.contains("held by `roma/1`"), "{err}");
    e.commit(&e.plan("free roma/1").unwrap()).unwrap();
    let err = e.update_object("plate_2", b, 0.0).unwrap_err().to_string();
    assert!(err.contains("moved by a gripper"), "{err}");
    // Any other object still can be.
    assert!(e.update_object("plate_1", b, 0.0).is_ok());
}
