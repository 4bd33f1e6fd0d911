//! Channels in wells (issue 17), planned by the engine, judged by the independent checker as planned
//! and (through the [`Twin`]) as executed.
//!
//! The deck: a 96-well plate (ANSI/SLAS 127.76 × 85.48 × 14.35 mm; A1 14.38 mm from the left and
//! 11.24 mm from the rear edge, pitch 9 mm — the data file's facts; wells taken as 6 × 6 mm squares,
//! bottom 3.9 mm above the plate's base, EVOware's z_max of the 96-well microplate) at x 400, y 100;
//! so A1's centre is (414.38, 174.24) and H12's (513.38, 111.24). An arm on x carries one channel
//! with a 2 × 2 mm tip box (own y and z).

use gantry_geometry::{load_scene_str, Scene};

use crate::checker::position;
use crate::twin::Twin;

fn deck(channel: bool) -> Scene {
    let text = format!(
        r#"
name = "one plate, one channel"
deck = {{ min = [0.0, 0.0, 0.0], max = [1000.0, 500.0, 400.0] }}
[[object]]
id = "plate"
min = [400.0, 100.0, 0.0]
max = [527.76, 185.48, 14.35]
openings = {{ rows = 8, columns = 12, pitch = [9.0, 9.0], first = [14.38, 11.24], footprint = [6.0, 6.0], bottom = 3.9 }}
[[device]]
id = "arm"
box = {{ min = [-20.0, 0.0, 300.0], max = [20.0, 500.0, 350.0] }}
axes.x = {{ range = [0.0, 900.0], v_max = 800.0, a_max = 2000.0 }}
home = {{ x = 100.0 }}
[[device]]
id = "arm/1"
parent = "arm"
box = {{ min = [-1.0, -1.0, 0.0], max = [1.0, 1.0, 100.0] }}
channel = {channel}
axes.y = {{ range = [20.0, 480.0], v_max = 300.0, a_max = 1500.0 }}
axes.z = {{ range = [0.0, 200.0], v_max = 300.0, a_max = 1500.0 }}
home = {{ y = 300.0, z = 150.0 }}
"#
    );
    load_scene_str(&text, "openings.toml").unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn a_channel_goes_down_into_a1_and_then_into_h12() {
    let e = Twin::new(deck(true));
    let (plan, report) = e.plan_checked("move arm/1 x=414.38mm y=174.24mm z=10mm");
    let end = report["makespan"].as_f64().unwrap();
    for (axis, want) in [("x", 414.38), ("y", 174.24), ("z", 10.0)] {
        let got = position(&report, "arm/1", axis, end).unwrap();
        assert!((got - want).abs() < 1e-6, "{axis}: {got}");
    }
    e.commit(&plan).unwrap();
    // From A1 to H12: up out of A1, across, down into H12 (a straight line would cut the walls).
    let (plan, report) = e.plan_checked("move arm/1 x=513.38mm y=111.24mm z=5mm");
    let end = report["makespan"].as_f64().unwrap();
    let got = position(&report, "arm/1", "z", end).unwrap();
    assert!((got - 5.0).abs() < 1e-6, "z: {got}");
    e.commit(&plan).unwrap();
}

#[test]
fn targets_a_plain_body_a_wall_or_below_the_bottom_cannot_take_are_refused() {
    let plain = Twin::new(deck(false));
    let err = plain
        .plan("move arm/1 x=414.38mm y=174.24mm z=10mm")
        .unwrap_err()
        .to_string();
    assert!(err.contains("plate"), "{err}");
    let e = Twin::new(deck(true));
    // Between A1 and A2 (x 418.88): on the rib.
    let err = e
        .plan("move arm/1 x=418.88mm y=174.24mm z=10mm")
        .unwrap_err()
        .to_string();
    assert!(err.contains("plate"), "{err}");
    // Below the bottom (3.9): the tip would stand in the plate's floor.
    let err = e
        .plan("move arm/1 x=414.38mm y=174.24mm z=2mm")
        .unwrap_err()
        .to_string();
    assert!(err.contains("plate"), "{err}");
}

#[test]
fn wells_addressed_by_name_plan_into_their_centres() {
    let e = Twin::new(deck(true));
    // A1's centre (414.38, 174.24); the channel's box starts at its origin, so `bottom+1mm` puts
    // the origin 1 mm above the bottom: 3.9 + 1.
    let (plan, report) = e.plan_checked("move arm/1 to plate:A1 z=bottom+1mm");
    let end = report["makespan"].as_f64().unwrap();
    for (axis, want) in [("x", 414.38), ("y", 174.24), ("z", 4.9)] {
        let got = position(&report, "arm/1", axis, end).unwrap();
        assert!((got - want).abs() < 1e-6, "{axis}: {got}");
    }
    e.commit(&plan).unwrap();
    // H12, resting on its bottom: 11 columns right, 7 rows to the front.
    let (plan, report) = e.plan_checked("move arm/1 to plate:H12 z=bottom");
    let end = report["makespan"].as_f64().unwrap();
    for (axis, want) in [("x", 513.38), ("y", 111.24), ("z", 3.9)] {
        let got = position(&report, "arm/1", axis, end).unwrap();
        assert!((got - want).abs() < 1e-6, "{axis}: {got}");
    }
    e.commit(&plan).unwrap();
    // Below the bottom, an unknown well, unknown labware: errors with a caret, nothing planned.
    for (text, under) in [
        (
            "move arm/1 to plate:A1 z=bottom-1mm",
            "                       ^^^^^^^^^^^^",
        ),
        ("move arm/1 to plate:J1", "                    ^^"),
        ("move arm/1 to plates:A1", "              ^^^^^^"),
    ] {
        let err = e.plan(text).unwrap_err().to_string();
        assert!(err.ends_with(under), "{text}: {err}");
    }
}

#[test]
fn eight_channels_spread_down_a_column_of_the_default_deck() {
    let e = Twin::new(gantry_geometry::default_scene());
    let (plan, report) = e.plan_checked("move liha/1-8 to plate_1:A1");
    let end = report["makespan"].as_f64().unwrap();
    // plate_1: min x 493.12, max y 344.69; A1 14.38 from the left, 11.24 from the rear, 9 mm rows
    // (the data file's 96 Well Microplate): x 507.5, row k at 333.45 − 9k.
    for k in 0..8 {
        let id = format!("liha/{}", k + 1);
        let x = position(&report, &id, "x", end).unwrap();
        let y = position(&report, &id, "y", end).unwrap();
        assert!((x - 507.5).abs() < 1e-6, "{id} x {x}");
        // Channels at exactly their 9 mm spacing touch; each later channel's move pushes the ones
        // behind it the push margin (3 nm, planner/push.rs: brake-safe following of bodies
        // without clearance) further back.
        let slack = (7 - k) as f64 * 3e-6 + 1e-9;
        assert!((y - (333.45 - 9.0 * k as f64)).abs() <= slack, "{id} y {y}");
    }
    e.commit(&plan).unwrap();
    // 384 wells at 4.5 mm: the 9 mm channels cannot keep that pitch; from B1 eight rows run off.
    let err = e
        .plan("move liha/1-2 to plate384_1:A1")
        .unwrap_err()
        .to_string();
    assert!(err.contains("cannot stand 4.5 apart"), "{err}");
    let err = e
        .plan("move liha/1-8 to plate_1:B1")
        .unwrap_err()
        .to_string();
    assert!(err.contains("run off `plate_1`"), "{err}");
}

#[test]
fn z_bottom_rests_a_cone_on_a_default_deck_well_s_bottom() {
    // plate_1's wells' bottom: 62.5 + 3.9 = 66.4 (data file: 96 Well Microplate on its carrier).
    // The cone's end lands there up to the rounding of the mounts (+400 − 400), 1.4e-14 below:
    // that only touches the bottom, it is not inside the plate's floor.
    let e = Twin::new(gantry_geometry::default_scene());
    let (plan, report) = e.plan_checked("move liha/1 to plate_1:A1 z=bottom");
    let end = report["makespan"].as_f64().unwrap();
    let z = position(&report, "liha/1/cone", "z", end).unwrap();
    assert!((z - 66.4).abs() < 1e-9, "z {z}");
    e.commit(&plan).unwrap();
}

#[test]
fn eight_channels_spread_along_a_trough_of_the_default_deck() {
    let e = Twin::new(gantry_geometry::default_scene());
    let (plan, report) = e.plan_checked("move liha/1-8 to trough100_1 z=dispense");
    let end = report["makespan"].as_f64().unwrap();
    // trough100_1 (Trough 100ml, the data file's EVOware first well): min x 138, max y 343.2, its
    // one well centred 11.7 from the left and 40.9 from the rear, 81.8 long on y: centre (149.7,
    // 302.3); eight channels get 81.8 / 8 = 10.225 each (between the LiHa's 9 and 38): channel
    // k + 1 at 302.3 + (3.5 − k) · 10.225. Z-dispense 87.4 above the trough's base at 10.
    for k in 0..8 {
        let id = format!("liha/{}/cone", k + 1);
        let want = 302.3 + (3.5 - k as f64) * 10.225;
        let x = position(&report, &id, "x", end).unwrap();
        let y = position(&report, &id, "y", end).unwrap();
        let z = position(&report, &id, "z", end).unwrap();
        assert!((x - 149.7).abs() < 1e-6, "{id} x {x}");
        assert!((y - want).abs() < 1e-5, "{id} y {y}, want {want}");
        assert!((z - 97.4).abs() < 1e-6, "{id} z {z}");
    }
    e.commit(&plan).unwrap();
}

#[test]
fn a_spread_wider_than_the_arm_s_largest_spacing_is_refused_with_a_caret() {
    // Two channels on an arm that keeps them at most 38 apart (the LiHa's limit, data file), over
    // a rack whose two rows are 40 apart.
    let text = r#"
name = "wide rows"
deck = { min = [0.0, 0.0, 0.0], max = [1000.0, 500.0, 400.0] }
[[object]]
id = "rack"
min = [400.0, 100.0, 0.0]
max = [440.0, 180.0, 20.0]
openings = { rows = 2, columns = 1, pitch = [40.0, 40.0], first = [20.0, 20.0], footprint = [10.0, 10.0], bottom = 5.0 }
[[device]]
id = "arm"
box = { min = [-20.0, 0.0, 300.0], max = [20.0, 500.0, 350.0] }
axes.x = { range = [0.0, 900.0], v_max = 800.0, a_max = 2000.0 }
home = { x = 100.0 }
max_spacing = 38.0
[[device]]
id = "arm/1"
parent = "arm"
box = { min = [-1.0, -1.0, 0.0], max = [1.0, 1.0, 100.0] }
channel = true
axes.y = { range = [20.0, 480.0], v_max = 300.0, a_max = 1500.0 }
axes.z = { range = [0.0, 200.0], v_max = 300.0, a_max = 1500.0 }
home = { y = 300.0, z = 150.0 }
[[device]]
id = "arm/2"
parent = "arm"
box = { min = [-1.0, -1.0, 0.0], max = [1.0, 1.0, 100.0] }
channel = true
axes.y = { range = [20.0, 480.0], v_max = 300.0, a_max = 1500.0 }
axes.z = { range = [0.0, 200.0], v_max = 300.0, a_max = 1500.0 }
home = { y = 250.0, z = 150.0 }
"#;
    let e = Twin::new(load_scene_str(text, "wide.toml").unwrap_or_else(|e| panic!("{e}")));
    let err = e.plan("move arm/1-2 to rack:A1").unwrap_err().to_string();
    assert!(err.contains("cannot stand 40 apart"), "{err}");
    assert!(err.contains("at most 38 apart"), "{err}");
    assert!(err.ends_with("                ^^^^^^^"), "{err}");
}
