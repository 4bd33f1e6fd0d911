//! Issue 17's done-when scenario: a serial dilution across plate_1 on the default deck — fresh tip
//! from tips200_1 for every step, diluent from trough100_1, column c into column c + 1, the tip
//! into the DiTi waste — while the RoMa moves plate_5 away and back. Planned and (through the
//! [`Twin`]) executed on the simulated controllers; both reports pass the independent checker and
//! are the same motion.
//!
//! Heights from the data file (../shared/data/evo150_scene_facts.json) on the default deck: plate_1
//! stands at z 62.5, its wells' bottom 3.9 above (66.4), Z-dispense 13.2 (75.7), Z-travel 23.2
//! (85.7); trough100_1's top is at 101; a 200 µl tip reaches 58.5 − 11.0 = 47.5 below the cone's end.

use gantry_geometry::default_scene;
use serde_json::Value;

use crate::checker::{assert_valid, position};
use crate::scenarios::report_json;
use crate::twin::Twin;

/// Plans `request` at t = 0 (each request starts once the devices it addresses are free), checks
/// the plan and commits it; returns the plan's report.
fn step(e: &Twin, request: &str) -> Value {
    let plan = e
        .plan_at(request, 0.0)
        .unwrap_or_else(|err| panic!("{request}: {err}"));
    let report = report_json(&plan);
    assert_valid(&report);
    e.commit(&plan).unwrap();
    report
}

/// The window `[start, end]` of every move of `device` in `report`.
fn window(report: &Value, device: &str) -> (f64, f64) {
    report["moves"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|m| m["device"] == device)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), m| {
            (
                a.min(m["start"].as_f64().unwrap()),
                b.max(m["end"].as_f64().unwrap()),
            )
        })
}

#[test]
fn serial_dilution_with_tip_changes_while_the_gripper_moves_plates() {
    let e = Twin::new(default_scene());
    // The RoMa takes plate_5 from grid 29 site 2 to the empty site 4 and back, from t = 0.
    step(&e, "move plate_5, site_g29_4");
    for c in 1..=3 {
        step(&e, &format!("take liha/1 tips200_1:A{c}"));
        // Diluent: the tip's end 40 mm below the trough's top (61; the channel's wide box stays
        // above the trough), then into A(c+1) at the plate's dispense height.
        step(&e, "move liha/1 to trough100_1 z=top-40mm");
        step(&e, &format!("move liha/1 to plate_1:A{} z=dispense", c + 1));
        // Up to the plate's travel height, then from A(c) 1 mm above the wells' bottom into A(c+1).
        step(&e, &format!("move liha/1 to plate_1:A{} z=travel", c + 1));
        step(&e, &format!("move liha/1 to plate_1:A{c} z=bottom+1mm"));
        let r = step(&e, &format!("move liha/1 to plate_1:A{} z=dispense", c + 1));
        // The tip's end at 75.7 over A(c+1)'s centre: x 493.12 + 14.38 + 9c, y 344.69 − 11.24.
        let end = r["makespan"].as_f64().unwrap();
        let at = |axis| position(&r, "liha/1", axis, end).unwrap();
        assert!((at("x") - (507.5 + 9.0 * c as f64)).abs() < 1e-6);
        assert!((at("y") - 333.45).abs() < 1e-6);
        assert!((at("z") - (75.7 + 47.5)).abs() < 1e-6);
        step(&e, "move liha/1 to plate_1:A1 z=travel");
        step(&e, "free liha/1 diti_waste_1");
    }
    let r = step(&e, "move plate_5, site_g29_2");
    // Three tips, each dropped.
    let cone = r["bodies"]
        .as_array()
        .unwrap()
        .iter()
        .find(|b| b["id"] == "liha/1/cone")
        .unwrap();
    let tips = cone["tips"].as_array().unwrap();
    assert_eq!(tips.len(), 3);
    assert!(tips.iter().all(|t| t["until"].is_number()));
    // The gripper worked while the LiHa pipetted: their windows overlap.
    let full = serde_json::to_value(e.report()).unwrap();
    assert_valid(&full);
    let (r0, r1) = window(&full, "roma/1");
    let (l0, l1) = window(&full, "liha/1");
    assert!(r0 < l1 && l0 < r1, "roma/1 {r0}..{r1}, liha/1 {l0}..{l1}");
    // plate_5 is back on site 2 (x 799..926): its box centred there, on the carrier (62.7).
    let plate = full["objects"]
        .as_array()
        .unwrap()
        .iter()
        .find(|o| o["id"] == "plate_5")
        .unwrap();
    let last = plate["origin"]["x"]
        .as_array()
        .unwrap()
        .last()
        .unwrap()
        .clone();
    let (c, tau) = (
        &last["c"],
        last["t1"].as_f64().unwrap() - last["t0"].as_f64().unwrap(),
    );
    let x: f64 = (0..4)
        .map(|k| c[k].as_f64().unwrap() * tau.powi(k as i32))
        .sum();
    // Site 2 spans x 799..926; the 127.76 mm plate centred on it starts at 862.5 − 63.88.
    assert!((x - 798.62).abs() < 1e-6, "plate_5 min x {x}");
}
