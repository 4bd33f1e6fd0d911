//! Tests of the checker itself on hand-built reports: a checker that cannot fail proves nothing.
//!
//! Every report here is written by hand from a small deck (two arms `a` and `b` on one x rail, a channel
//! `a/1` hanging from `a`, one rack on the floor); the motions are trapezoids whose switching times and
//! positions are worked out in the comments. The clean report must pass; each defect planted into it
//! (a colliding pair, an over-speed or over-acceleration segment, a missed target, a child drifting on an
//! axis it does not own, a body leaving the deck or its range, a gap in the segments, a channel driven
//! through the rack) must be reported with its kind, the ids involved and the time it happens.

use serde_json::{json, Value};

use crate::checker::{check, Kind, Violation};

/// Trapezoid of arm `a` on x from 100 to 600 mm with v = 500 mm/s, a = 1000 mm/s²: ramps of 0.5 s and
/// 125 mm each, 250 mm cruise in 0.5 s; makespan 1.5 s.
fn a_x() -> Value {
    json!([
        {"t0": 0.0, "t1": 0.5, "c": [100.0, 0.0, 500.0, 0.0]},
        {"t0": 0.5, "t1": 1.0, "c": [225.0, 500.0, 0.0, 0.0]},
        {"t0": 1.0, "t1": 1.5, "c": [475.0, 500.0, -500.0, 0.0]}
    ])
}

fn hold(value: f64, end: f64) -> Value {
    json!([{"t0": 0.0, "t1": end, "c": [value, 0.0, 0.0, 0.0]}])
}

/// Deck 1000 × 400 × 400. `a` (x 50..950) carries `a/1` (own y 10..390, own z 0..250) at own y = 200,
/// own z = 200 (its box spans z 200..300); `b` (x 200..950) idles at x = 900; the rack spans
/// x 300..400, y 100..300, z 0..120, so `a/1` passes 80 mm above it.
fn clean() -> Value {
    json!({
        "schema": "gantry.trajectory/1",
        "makespan": 1.5,
        "deck": {"min": [0.0, 0.0, 0.0], "max": [1000.0, 400.0, 400.0]},
        "objects": [ {"id": "rack", "min": [300.0, 100.0, 0.0], "max": [400.0, 300.0, 120.0]} ],
        "bodies": [
            {"id": "a", "parent": null, "mount": [0.0, 0.0, 300.0],
             "box": {"min": [-50.0, 0.0, 0.0], "max": [50.0, 400.0, 50.0]}, "clearance": 0.0,
             "axes": {"x": {"range": [50.0, 950.0], "v_max": 500.0, "a_max": 1000.0}},
             "origin": {"x": a_x(), "y": hold(0.0, 1.5), "z": hold(300.0, 1.5)}},
            {"id": "a/1", "parent": "a", "mount": [0.0, 0.0, -300.0],
             "box": {"min": [-5.0, -5.0, 0.0], "max": [5.0, 5.0, 100.0]}, "clearance": 0.0,
             "axes": {"y": {"range": [10.0, 390.0], "v_max": 300.0, "a_max": 1000.0},
                      "z": {"range": [0.0, 250.0], "v_max": 200.0, "a_max": 1000.0}},
             "origin": {"x": a_x(), "y": hold(200.0, 1.5), "z": hold(200.0, 1.5)}},
            {"id": "b", "parent": null, "mount": [0.0, 0.0, 300.0],
             "box": {"min": [-50.0, 0.0, 0.0], "max": [50.0, 400.0, 50.0]}, "clearance": 0.0,
             "axes": {"x": {"range": [200.0, 950.0], "v_max": 500.0, "a_max": 1000.0}},
             "origin": {"x": hold(900.0, 1.5), "y": hold(0.0, 1.5), "z": hold(300.0, 1.5)}}
        ],
        "moves": [ {"request": "move a x=600mm", "device": "a", "target": {"x": 600.0},
                    "start": 0.0, "end": 1.5} ]
    })
}

fn body<'a>(report: &'a mut Value, id: &str) -> &'a mut Value {
    report["bodies"]
        .as_array_mut()
        .unwrap()
        .iter_mut()
        .find(|b| b["id"] == id)
        .unwrap()
}

/// Sets the makespan and stretches every constant track of the clean report to it.
fn retime(report: &mut Value, makespan: f64) {
    report["makespan"] = json!(makespan);
    for id in ["a", "a/1", "b"] {
        let b = body(report, id);
        for axis in ["x", "y", "z"] {
            let track = b["origin"][axis].as_array().unwrap();
            if track.len() == 1 {
                let v = track[0]["c"][0].as_f64().unwrap();
                b["origin"][axis] = hold(v, makespan);
            }
        }
    }
}

/// The violations, asserting there is exactly one and that it has the expected kind and ids.
#[track_caller]
fn single(report: &Value, kind: Kind, ids: &[&str]) -> Violation {
    let found = check(report);
    let list: Vec<String> = found.iter().map(ToString::to_string).collect();
    assert_eq!(
        found.len(),
        1,
        "expected one {kind:?} violation, got {list:#?}"
    );
    let v = found.into_iter().next().unwrap();
    assert_eq!(v.kind, kind, "{v}");
    assert_eq!(v.ids, ids, "{v}");
    v
}

#[test]
fn clean_report_passes() {
    let found = check(&clean());
    assert!(found.is_empty(), "{found:#?}");
}

#[test]
fn touching_boxes_pass() {
    // `a` ends with its right face at x = 650; `b` parked at 700 has its left face at 650: touching only.
    let mut r = clean();
    body(&mut r, "b")["origin"]["x"] = hold(700.0, 1.5);
    let found = check(&r);
    assert!(found.is_empty(), "{found:#?}");
}

#[test]
fn colliding_pair_is_caught_when_it_starts() {
    // `b` parked at 680: faces meet when a.x + 50 = 630, i.e. a.x = 580 on the braking ramp
    // 475 + 500τ − 500τ² = 580 → τ = 0.3, t = 1.3 s.
    let mut r = clean();
    body(&mut r, "b")["origin"]["x"] = hold(680.0, 1.5);
    let v = single(&r, Kind::BodyOverlap, &["a", "b"]);
    let t = v.time.unwrap();
    assert!((t - 1.3).abs() < 1e-6, "first overlap at {t}, expected 1.3");
}

#[test]
fn clearance_makes_a_touching_pair_collide() {
    // Touching faces at the end (b at 700), but 1 mm clearance on each: grown faces meet when
    // a.x + 51 = 649 → a.x = 598: 500τ² − 500τ + 123 = 0 → τ = (500 − √(250000 − 246000))/1000 = 0.43683….
    let mut r = clean();
    body(&mut r, "b")["origin"]["x"] = hold(700.0, 1.5);
    body(&mut r, "a")["clearance"] = json!(1.0);
    body(&mut r, "b")["clearance"] = json!(1.0);
    let v = single(&r, Kind::BodyOverlap, &["a", "b"]);
    let expected = 1.0 + (500.0 - 4000f64.sqrt()) / 1000.0;
    let t = v.time.unwrap();
    assert!(
        (t - expected).abs() < 1e-6,
        "first overlap at {t}, expected {expected}"
    );
}

#[test]
fn related_bodies_never_collide() {
    // The channel's box (z 200..300) touches its arm's (z 300..350); lift it 20 mm into the arm: they are
    // parent and child, so that is no collision.
    let mut r = clean();
    body(&mut r, "a/1")["origin"]["z"] = hold(220.0, 1.5);
    let found = check(&r);
    assert!(found.is_empty(), "{found:#?}");
}

#[test]
fn channel_through_a_rack_is_caught() {
    // Channel at own z = 50 (box z 50..150) crosses the rack (z up to 120) when its right face passes
    // x = 300: a.x = 295 on the cruise 225 + 500τ → τ = 0.14, t = 0.64 s.
    let mut r = clean();
    body(&mut r, "a/1")["origin"]["z"] = hold(50.0, 1.5);
    let v = single(&r, Kind::ObjectOverlap, &["a/1", "rack"]);
    let t = v.time.unwrap();
    assert!(
        (t - 0.64).abs() < 1e-6,
        "first overlap at {t}, expected 0.64"
    );
}

#[test]
fn over_speed_segment_is_caught() {
    // 100 → 700 at 600 mm/s (a = 1000): ramps 0.6 s / 180 mm, cruise 240 mm in 0.4 s. v_max is 500.
    let mut r = clean();
    let x = json!([
        {"t0": 0.0, "t1": 0.6, "c": [100.0, 0.0, 500.0, 0.0]},
        {"t0": 0.6, "t1": 1.0, "c": [280.0, 600.0, 0.0, 0.0]},
        {"t0": 1.0, "t1": 1.6, "c": [520.0, 600.0, -500.0, 0.0]}
    ]);
    retime(&mut r, 1.6);
    body(&mut r, "a")["origin"]["x"] = x.clone();
    body(&mut r, "a/1")["origin"]["x"] = x;
    r["moves"][0] = json!({"request": "move a x=700mm", "device": "a", "target": {"x": 700.0},
                           "start": 0.0, "end": 1.6});
    let v = single(&r, Kind::OverSpeed, &["a"]);
    let t = v.time.unwrap();
    assert!(
        (0.6 - 1e-9..=1.0 + 1e-9).contains(&t),
        "over-speed at {t}, expected in the cruise"
    );
    assert!(v.detail.contains("600"), "{v}");
}

#[test]
fn over_acceleration_segment_is_caught() {
    // Ramps at 1250 mm/s² instead of 1000: 100 → 600 with v = 500: ramps 0.4 s / 100 mm, cruise
    // 300 mm in 0.6 s, makespan 1.4 s.
    let mut r = clean();
    let x = json!([
        {"t0": 0.0, "t1": 0.4, "c": [100.0, 0.0, 625.0, 0.0]},
        {"t0": 0.4, "t1": 1.0, "c": [200.0, 500.0, 0.0, 0.0]},
        {"t0": 1.0, "t1": 1.4, "c": [500.0, 500.0, -625.0, 0.0]}
    ]);
    retime(&mut r, 1.4);
    body(&mut r, "a")["origin"]["x"] = x.clone();
    body(&mut r, "a/1")["origin"]["x"] = x;
    r["moves"][0]["end"] = json!(1.4);
    let v = single(&r, Kind::OverAcceleration, &["a"]);
    assert!(v.detail.contains("1250"), "{v}");
}

#[test]
fn velocity_jump_is_caught() {
    // `b` holds until 1.0 s, then starts at 10 mm/s: p = 900 + 10τ − 40τ² + 40τ³ returns to 900 at rest
    // at τ = 0.5 (p(0.5) = 900, p'(0.5) = 0, |p''| ≤ 80), so only the start is a jump: an infinite
    // acceleration at t = 1.0.
    let mut r = clean();
    body(&mut r, "b")["origin"]["x"] = json!([
        {"t0": 0.0, "t1": 1.0, "c": [900.0, 0.0, 0.0, 0.0]},
        {"t0": 1.0, "t1": 1.5, "c": [900.0, 10.0, -40.0, 40.0]}
    ]);
    let v = single(&r, Kind::OverAcceleration, &["b"]);
    assert_eq!(v.time, Some(1.0), "{v}");
    assert!(v.detail.contains("jumps"), "{v}");
}

#[test]
fn target_not_reached_is_caught() {
    let mut r = clean();
    r["moves"][0]["target"]["x"] = json!(600.01);
    let v = single(&r, Kind::TargetMissed, &["a", "move a x=600mm"]);
    assert_eq!(v.time, Some(1.5));
}

#[test]
fn target_checked_at_the_moves_end() {
    // Claiming the move ended at 1.2 s: `a` is at 475 + 100 − 20 = 555 then, not at 600.
    let mut r = clean();
    r["moves"][0]["end"] = json!(1.2);
    let v = single(&r, Kind::TargetMissed, &["a", "move a x=600mm"]);
    assert!(v.detail.contains("555"), "{v}");
}

#[test]
fn child_drifting_on_an_axis_it_does_not_own_is_caught() {
    // `a/1` does not own x, but its x gains 20τ³ on the last ramp: 2.5 mm off its arm at t = 1.5.
    // (Its own x velocity 60τ² starts at 0, so the positions and velocities still join.)
    let mut r = clean();
    body(&mut r, "a/1")["origin"]["x"][2]["c"] = json!([475.0, 500.0, -500.0, 20.0]);
    let v = single(&r, Kind::Drift, &["a/1"]);
    assert_eq!(v.time, Some(1.5), "{v}");
    assert!(v.detail.contains("2.5"), "{v}");
}

#[test]
fn child_out_of_its_own_range_is_caught() {
    // Own z 260 > range max 250 (the box top at 360 is still inside the deck).
    let mut r = clean();
    body(&mut r, "a/1")["origin"]["z"] = hold(260.0, 1.5);
    let v = single(&r, Kind::OutOfRange, &["a/1"]);
    assert!(v.detail.contains("above"), "{v}");
}

#[test]
fn own_value_is_relative_to_the_mount() {
    // Arm `b` with mount x = 100 parked at absolute 900 has own x = 800, inside [200, 950]; with mount
    // x = 800 its own x would be 100, below the range.
    let mut r = clean();
    body(&mut r, "b")["mount"] = json!([100.0, 0.0, 300.0]);
    assert!(check(&r).is_empty());
    body(&mut r, "b")["mount"] = json!([800.0, 0.0, 300.0]);
    let v = single(&r, Kind::OutOfRange, &["b"]);
    assert!(v.detail.contains("below"), "{v}");
}

#[test]
fn body_outside_the_deck_is_caught() {
    // `b`'s box spans x 850..950; a deck ending at 920 leaves 30 mm outside.
    let mut r = clean();
    r["deck"]["max"] = json!([920.0, 400.0, 400.0]);
    let v = single(&r, Kind::OutsideDeck, &["b"]);
    assert!(v.detail.contains("30"), "{v}");
}

#[test]
fn gap_between_segments_is_caught() {
    let mut r = clean();
    body(&mut r, "a")["origin"]["x"][2]["t0"] = json!(1.1);
    let found = check(&r);
    assert!(
        found
            .iter()
            .any(|v| v.kind == Kind::Coverage && v.ids == ["a"]),
        "{found:#?}"
    );
}

#[test]
fn short_coverage_is_caught() {
    let mut r = clean();
    body(&mut r, "b")["origin"]["y"] = hold(0.0, 1.0);
    let v = single(&r, Kind::Coverage, &["b"]);
    assert!(v.detail.contains("makespan"), "{v}");
}

#[test]
fn position_jump_is_caught() {
    let mut r = clean();
    body(&mut r, "b")["origin"]["x"] = json!([
        {"t0": 0.0, "t1": 1.0, "c": [900.0, 0.0, 0.0, 0.0]},
        {"t0": 1.0, "t1": 1.5, "c": [905.0, 0.0, 0.0, 0.0]}
    ]);
    let v = single(&r, Kind::Coverage, &["b"]);
    assert_eq!(v.time, Some(1.0));
}

#[test]
fn moving_at_the_end_is_caught() {
    // `b` creeps at 1 mm/s for the whole plan: not at rest at t = 0 or at the makespan.
    let mut r = clean();
    body(&mut r, "b")["origin"]["x"] = json!([{"t0": 0.0, "t1": 1.5, "c": [900.0, 1.0, 0.0, 0.0]}]);
    let found = check(&r);
    let rest: Vec<_> = found.iter().filter(|v| v.kind == Kind::NotAtRest).collect();
    assert_eq!(rest.len(), 2, "{found:#?}");
}

#[test]
fn malformed_reports_are_reported_not_panicked() {
    let mut r = clean();
    r["bodies"][1]["parent"] = json!("arm");
    let v = single(&r, Kind::Malformed, &[]);
    assert!(v.detail.contains("unknown body `arm`"), "{v}");

    let mut r = clean();
    r["schema"] = json!("gantry.trajectory/2");
    single(&r, Kind::Malformed, &[]);

    let mut r = clean();
    r["bodies"][0]["origin"]["x"][0]["c"] = json!([1.0, "fast"]);
    single(&r, Kind::Malformed, &[]);

    single(&json!(null), Kind::Malformed, &[]);
}

#[test]
fn zero_makespan_report_is_checked() {
    // Nothing moves: every list is one instant long; the target is where `a` already is.
    let mut r = clean();
    r["makespan"] = json!(0.0);
    for id in ["a", "a/1", "b"] {
        let b = body(&mut r, id);
        for axis in ["x", "y", "z"] {
            let v = b["origin"][axis][0]["c"][0].as_f64().unwrap();
            b["origin"][axis] = hold(v, 0.0);
        }
    }
    r["moves"][0] = json!({"request": "move a x=100mm", "device": "a", "target": {"x": 100.0},
                           "start": 0.0, "end": 0.0});
    assert!(check(&r).is_empty(), "{:#?}", check(&r));
    // `b` (range widened to allow it) parked at 140 overlaps `a` at 100 by 60 mm on x and by their full
    // 50 mm height on z: the depth is the smaller, 50.
    body(&mut r, "b")["axes"]["x"]["range"] = json!([100.0, 950.0]);
    body(&mut r, "b")["origin"]["x"] = hold(140.0, 0.0);
    let v = single(&r, Kind::BodyOverlap, &["a", "b"]);
    assert_eq!(v.time, Some(0.0));
    assert!(v.detail.contains("deepest overlap 5.000000e1"), "{v}");
}

/// Reports an early engine really produced, kept as fixtures: liha to x = 900 pushed roma 2.2 mm into
/// mca96 (mca96 was not pushed along); a smoothed rise over a rack took a channel 24.5 mm above its z
/// range. The checker must catch both with the right ids and numbers.
#[test]
fn defective_engine_reports_are_caught() {
    let load = |text: &str| -> Value { serde_json::from_str(text).expect("fixture is JSON") };
    let push = load(include_str!("fixtures/chain_push_collision.json"));
    let v = single(&push, Kind::BodyOverlap, &["roma", "mca96"]);
    // roma held at 1048.2: right face 1048.2 + 65 + 2 = 1115.2 against mca96's 1200 − 85 − 2 = 1113.
    assert!(v.detail.contains("deepest overlap 2.200000e0"), "{v}");

    let rise = load(include_str!("fixtures/rise_above_range.json"));
    let v = single(&rise, Kind::OutOfRange, &["arm/1"]);
    assert!(v.detail.contains("above its range [0.0, 190.0]"), "{v}");
}

/// A tool rather than a test: checks the report in the file named by `GANTRY_REPORT`, e.g.
/// `gantry plan --json "move liha x=900mm" > r.json` then
/// `GANTRY_REPORT=r.json cargo test -p gantry-tests check_report_file -- --ignored`.
#[test]
#[ignore = "tool: set GANTRY_REPORT to a trajectory report file"]
fn check_report_file() {
    let path = std::env::var("GANTRY_REPORT").expect("set GANTRY_REPORT to a report file");
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("cannot read {path}: {e}"));
    let report: Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path}: {e}"));
    crate::checker::assert_valid(&report);
}

/// The clean report with openings in the rack (2 × 2 at pitch 50 × 100, A1's centre 25 from the
/// left, 50 from the rear edge: centres x 325, 375 and y 250, 150; 20 × 20 each; bottom 30 above
/// the rack's base) and `a/1` parked in A1: arm at x = 325, channel at y = 250, z = 40 (box
/// x 320..330, y 245..255, z 40..140, inside A1's prism x 315..335, y 240..260, z 30..120).
fn in_a1(channel: bool) -> Value {
    let mut r = clean();
    r["objects"][0]["openings"] = json!({"rows": 2, "columns": 2, "pitch": [50.0, 100.0],
        "first": [25.0, 50.0], "footprint": [20.0, 20.0], "bottom": 30.0});
    r["moves"] = json!([]);
    body(&mut r, "a")["origin"]["x"] = hold(325.0, 1.5);
    let ch = body(&mut r, "a/1");
    ch["origin"]["x"] = hold(325.0, 1.5);
    ch["origin"]["y"] = hold(250.0, 1.5);
    ch["origin"]["z"] = hold(40.0, 1.5);
    if channel {
        ch["channel"] = json!(true);
    }
    r
}

#[test]
fn a_channel_resting_in_an_opening_passes_and_a_plain_body_does_not() {
    let found = check(&in_a1(true));
    assert!(found.is_empty(), "{found:#?}");
    let v = single(&in_a1(false), Kind::ObjectOverlap, &["a/1", "rack"]);
    assert_eq!(v.time, Some(0.0));
}

#[test]
fn a_channel_below_the_bottom_or_on_a_wall_is_caught() {
    // Box bottom at 20 < 30.
    let mut r = in_a1(true);
    body(&mut r, "a/1")["origin"]["z"] = hold(20.0, 1.5);
    single(&r, Kind::ObjectOverlap, &["a/1", "rack"]);
    // Resting on the bottom (box bottom 30) only touches it.
    let mut r = in_a1(true);
    body(&mut r, "a/1")["origin"]["z"] = hold(30.0, 1.5);
    assert!(check(&r).is_empty());
    // y = 245: box y 240..250 shares A1's front wall at 240.
    let mut r = in_a1(true);
    body(&mut r, "a/1")["origin"]["y"] = hold(245.0, 1.5);
    single(&r, Kind::ObjectOverlap, &["a/1", "rack"]);
}

#[test]
fn a_channel_moving_sideways_in_an_opening_is_caught() {
    // y 250 → 251 during [0, 1] (p = 250 + 3τ² − 2τ³, at rest at both ends), inside A1 throughout.
    let mut r = in_a1(true);
    body(&mut r, "a/1")["origin"]["y"] = json!([
        {"t0": 0.0, "t1": 1.0, "c": [250.0, 0.0, 3.0, -2.0]},
        {"t0": 1.0, "t1": 1.5, "c": [251.0, 0.0, 0.0, 0.0]}
    ]);
    let v = single(&r, Kind::ObjectOverlap, &["a/1", "rack"]);
    assert!(v.time.unwrap() < 1e-6, "{v}");
    // The same motion on z (250 → 251 is 40 → 41 here) is allowed.
    let mut r = in_a1(true);
    body(&mut r, "a/1")["origin"]["z"] = json!([
        {"t0": 0.0, "t1": 1.0, "c": [40.0, 0.0, 3.0, -2.0]},
        {"t0": 1.0, "t1": 1.5, "c": [41.0, 0.0, 0.0, 0.0]}
    ]);
    let found = check(&r);
    assert!(found.is_empty(), "{found:#?}");
}

#[test]
fn a_tip_lengthens_the_channel_from_when_the_report_says() {
    // `a/1` in A1 with its box bottom at 40, 10 above the bottom (30). A tip reaching 10 below it
    // rests on the bottom: still clean.
    let mut r = in_a1(true);
    body(&mut r, "a/1")["tips"] =
        json!([{"from": 0.5, "until": null, "extension": 10.0, "fit": 0.1}]);
    let found = check(&r);
    assert!(found.is_empty(), "{found:#?}");
    // 15 below: the tip's end at 25 is in the rack's floor from the instant the ramp reaches
    // 10 (0.5 + 0.1 · 10/15), and not before.
    let mut r = in_a1(true);
    body(&mut r, "a/1")["tips"] =
        json!([{"from": 0.5, "until": null, "extension": 15.0, "fit": 0.1}]);
    let v = single(&r, Kind::ObjectOverlap, &["a/1", "rack"]);
    let t = v.time.unwrap();
    assert!(t > 0.5 - 1e-9 && t < 0.6 + 1e-9, "{v}");
    // Taken off again at 1.0 (gone by 1.1): still caught while it is on.
    let mut r = in_a1(true);
    body(&mut r, "a/1")["tips"] =
        json!([{"from": 0.5, "until": 1.0, "extension": 15.0, "fit": 0.1}]);
    single(&r, Kind::ObjectOverlap, &["a/1", "rack"]);
    // Without the tips entry the same motion is clean: the checker takes the length from the
    // report, not from the motion.
    let found = check(&in_a1(true));
    assert!(found.is_empty(), "{found:#?}");
}

#[test]
fn a_tip_that_reaches_another_body_is_caught() {
    // The clean report: `a/1`'s box spans z 200..300 over the rack (top 120) while `a` travels. A
    // tip reaching 90 below puts its end at 110, into the rack's box (x 300..400) as `a` passes.
    let mut r = clean();
    body(&mut r, "a/1")["tips"] =
        json!([{"from": 0.0, "until": null, "extension": 90.0, "fit": 0.1}]);
    single(&r, Kind::ObjectOverlap, &["a/1", "rack"]);
    // 70 below ends at 130: 10 above the rack.
    let mut r = clean();
    body(&mut r, "a/1")["tips"] =
        json!([{"from": 0.0, "until": null, "extension": 70.0, "fit": 0.1}]);
    let found = check(&r);
    assert!(found.is_empty(), "{found:#?}");
    // A malformed entry is reported, not panicked on.
    let mut r = clean();
    body(&mut r, "a/1")["tips"] = json!([{"from": 0.0, "extension": -1.0, "fit": 0.1}]);
    assert!(!check(&r).is_empty());
}

#[test]
fn openings_of_an_object_a_gripper_takes_hold_until_its_first_grip() {
    // `a/1` rests in A1 of the rack all along; `b` (idle at x 900) takes the rack at t = 1.0 and
    // holds it without moving. Until the grip the rack's openings apply; from it on the rack is a
    // solid box for the channel too.
    let carried = |from: f64| {
        let mut r = in_a1(true);
        r["objects"][0]["origin"] = json!({"x": hold(300.0, 1.5), "y": hold(100.0, 1.5),
            "z": hold(0.0, 1.5)});
        r["objects"][0]["carried"] =
            json!([{"by": "b", "from": from, "until": null, "exempt": [from, from]}]);
        r
    };
    let v = single(&carried(1.0), Kind::ObjectOverlap, &["a/1", "rack"]);
    assert!((v.time.unwrap() - 1.0).abs() < 1e-6, "{v}");
    // Taken only after the report ends: clean.
    let found = check(&carried(2.0));
    assert!(found.is_empty(), "{found:#?}");
}

/// `in_a1`'s rack with `a/1` turned into a head of 2 × 2 tips at the rack's pitch (50 on x, 100
/// on y), each 10 × 10, A1's tip at (−25, +50) from its origin: its box is the tips' block x
/// −30..30, y −55..55 (wider than any opening, so only the tips can let it in). Its origin at
/// (350, 200, 40) puts the tips at x 325, 375 and y 250, 150: the centres of A1, A2, B1, B2
/// (each tip x c ± 5 inside the opening's c ± 10).
fn head_in_rack(tips: bool, dx: f64, clearance: f64) -> Value {
    let mut r = in_a1(false);
    body(&mut r, "a")["origin"]["x"] = hold(350.0 + dx, 1.5);
    let h = body(&mut r, "a/1");
    h["box"] = json!({"min": [-30.0, -55.0, 0.0], "max": [30.0, 55.0, 100.0]});
    h["clearance"] = json!(clearance);
    h["origin"]["x"] = hold(350.0 + dx, 1.5);
    h["origin"]["y"] = hold(200.0, 1.5);
    if tips {
        h["tip_grid"] = json!({"rows": 2, "columns": 2, "pitch": [50.0, 100.0],
            "first": [-25.0, 50.0], "footprint": [10.0, 10.0]});
    }
    r
}

#[test]
fn a_head_resting_with_every_tip_in_an_opening_passes_and_off_the_grid_it_does_not() {
    let found = check(&head_in_rack(true, 0.0, 0.0));
    assert!(found.is_empty(), "{found:#?}");
    // Without its tip grid the same box is a body in the rack.
    single(
        &head_in_rack(false, 0.0, 0.0),
        Kind::ObjectOverlap,
        &["a/1", "rack"],
    );
    // 4 right: tips x 324..334 inside 315..335; 6 right: 326..336 through the wall at 335; half a
    // pitch (25) right: tips at 350 and 400, on the rib and the rack's edge.
    assert!(check(&head_in_rack(true, 4.0, 0.0)).is_empty());
    for dx in [6.0, 25.0] {
        let v = single(
            &head_in_rack(true, dx, 0.0),
            Kind::ObjectOverlap,
            &["a/1", "rack"],
        );
        assert_eq!(v.time, Some(0.0), "{dx}: {v}");
    }
    // Clearance 4: tips 18 wide in openings 20 wide (box bottom 36, above the bottom 30); 5: 20,
    // touching both walls.
    assert!(check(&head_in_rack(true, 0.0, 4.0)).is_empty());
    single(
        &head_in_rack(true, 0.0, 5.0),
        Kind::ObjectOverlap,
        &["a/1", "rack"],
    );
}

#[test]
fn tips_a_head_took_lengthen_it_from_when_the_report_says() {
    // The head of `head_in_rack` with its box bottom (its cones' ends) at 40, 10 above the
    // openings' bottom (30), every tip in an opening. Tips taken at 0.5 reaching 10 below: their
    // ends rest on the bottom, clean; 15 below: their ends at 25 are in the rack's floor from the
    // instant the ramp reaches 10 (0.5 + 0.1 · 10/15), and not before.
    let mut r = head_in_rack(true, 0.0, 0.0);
    body(&mut r, "a/1")["tips"] =
        json!([{"from": 0.5, "until": null, "extension": 10.0, "fit": 0.1}]);
    let found = check(&r);
    assert!(found.is_empty(), "{found:#?}");
    let mut r = head_in_rack(true, 0.0, 0.0);
    body(&mut r, "a/1")["tips"] =
        json!([{"from": 0.5, "until": null, "extension": 15.0, "fit": 0.1}]);
    let v = single(&r, Kind::ObjectOverlap, &["a/1", "rack"]);
    let t = v.time.unwrap();
    assert!(t > 0.5 - 1e-9 && t < 0.6 + 1e-9, "{v}");
    // Dropped again at 1.0 (the box back by 1.1): clean after, so the finding starts before 1.1.
    let mut r = head_in_rack(true, 0.0, 0.0);
    body(&mut r, "a/1")["tips"] =
        json!([{"from": 0.5, "until": 1.0, "extension": 15.0, "fit": 0.1}]);
    let v = single(&r, Kind::ObjectOverlap, &["a/1", "rack"]);
    assert!(v.time.unwrap() < 1.1, "{v}");
}

#[test]
fn a_head_below_the_bottom_or_moving_sideways_is_caught() {
    // Tips' ends at 20, below the bottom at 30.
    let mut r = head_in_rack(true, 0.0, 0.0);
    body(&mut r, "a/1")["origin"]["z"] = hold(20.0, 1.5);
    single(&r, Kind::ObjectOverlap, &["a/1", "rack"]);
    // y 200 → 201 during [0, 1] (200 + 3τ² − 2τ³), every tip inside throughout, but moving.
    let mut r = head_in_rack(true, 0.0, 0.0);
    body(&mut r, "a/1")["origin"]["y"] = json!([
        {"t0": 0.0, "t1": 1.0, "c": [200.0, 0.0, 3.0, -2.0]},
        {"t0": 1.0, "t1": 1.5, "c": [201.0, 0.0, 0.0, 0.0]}
    ]);
    let v = single(&r, Kind::ObjectOverlap, &["a/1", "rack"]);
    assert!(v.time.unwrap() < 1e-6, "{v}");
    // A malformed grid is reported, not trusted; so is one with more rows than a scene may have
    // (26), which is not tried tip by tip.
    let mut r = head_in_rack(true, 0.0, 0.0);
    body(&mut r, "a/1")["tip_grid"]["rows"] = json!(0);
    assert!(check(&r).iter().any(|v| v.kind == Kind::Malformed));
    body(&mut r, "a/1")["tip_grid"]["rows"] = json!(27);
    assert!(
        check(&r).iter().any(|v| v.kind == Kind::Malformed),
        "{:#?}",
        check(&r)
    );
}

/// An exemption without a hold (`objects[].fingers`, a gripper a stop left inside a plate) excuses
/// only its interval, and only a gripper whose x and y rest: `a/1` (a plain body) rests inside the
/// rack (box z 40..140 against the rack's top at 120, x 320..330, y 245..255) all along.
#[test]
fn a_gripper_inside_a_box_outside_its_exemption_without_a_hold_is_caught() {
    let with = |exempt: [f64; 2]| {
        let mut r = in_a1(false);
        r["objects"][0]["fingers"] = json!([{"by": "a/1", "exempt": exempt}]);
        r
    };
    let found = check(&with([0.0, 1.5]));
    assert!(found.is_empty(), "{found:#?}");
    // Exempt only until 1.0: inside from then on.
    let v = single(&with([0.0, 1.0]), Kind::ObjectOverlap, &["a/1", "rack"]);
    assert!((v.time.unwrap() - 1.0).abs() < 1e-6, "{v}");
    // Exempt from 0.5: inside before.
    let v = single(&with([0.5, 1.5]), Kind::ObjectOverlap, &["a/1", "rack"]);
    assert_eq!(v.time, Some(0.0), "{v}");
    // Another body is never excused by it: `a`'s own exemption does not cover `b`.
    let mut r = with([0.0, 1.5]);
    r["objects"][0]["fingers"] = json!([{"by": "b", "exempt": [0.0, 1.5]}]);
    single(&r, Kind::ObjectOverlap, &["a/1", "rack"]);
    // Sideways inside the box: own y 250 → 260 as a triangle of 0.2 s at 1000 mm/s² (255 at 0.1 s,
    // 100 mm/s there), still inside the rack (y 100..300) — only straight down or up is excused.
    let mut r = with([0.0, 1.5]);
    body(&mut r, "a/1")["origin"]["y"] = json!([
        {"t0": 0.0, "t1": 0.1, "c": [250.0, 0.0, 500.0, 0.0]},
        {"t0": 0.1, "t1": 0.2, "c": [255.0, 100.0, -500.0, 0.0]},
        {"t0": 0.2, "t1": 1.5, "c": [260.0, 0.0, 0.0, 0.0]}
    ]);
    let v = single(&r, Kind::ObjectOverlap, &["a/1", "rack"]);
    assert!(v.detail.contains("on y"), "{v}");
    // While someone holds the object an exemption without a hold excuses nothing.
    let mut r = with([0.0, 1.5]);
    r["objects"][0]["origin"] = json!({"x": hold(300.0, 1.5), "y": hold(100.0, 1.5),
        "z": hold(0.0, 1.5)});
    r["objects"][0]["carried"] =
        json!([{"by": "b", "from": 1.0, "until": null, "exempt": [1.0, 1.0]}]);
    let found = check(&r);
    assert!(
        found
            .iter()
            .any(|v| v.kind == Kind::ObjectOverlap && v.detail.contains("holds the object")),
        "{found:#?}"
    );
}
