//! The 96-channel head entering a whole plate's grid at once (issue 17), on the default deck:
//! planned by the engine, judged by the independent checker as planned and (through the [`Twin`])
//! as executed.
//!
//! Hand arithmetic from the data file (../shared/data/evo150_scene_facts.json) and the deck's
//! comments: plate_1 (96 Well Microplate, ANSI/SLAS) stands at min [493.12, 259.21, 62.5], max
//! [620.88, 344.69, 76.85]; A1 14.38 from its left and 11.24 from its rear edge, so A1 is at
//! (507.5, 333.45); wells 5.76 × 5.76 at 9 mm, bottom 62.5 + 3.9 = 66.4. The MCA96's tips: 8 × 12
//! at 9 mm (the data file's `layout`), centred on the head, so A1's tip is 5.5 · 9 = 49.5 left and
//! 3.5 · 9 = 31.5 behind its origin; a head with its A1 tip over A1 has its origin at (507.5 +
//! 49.5, 333.45 − 31.5) = (557, 301.95). Its tips are 4 × 4 mm, 0.88 mm clear of each well's
//! walls when centred, and their ends are the head's origin (z).

use serde_json::Value;

use crate::checker::{assert_valid, position, track_extremes};
use crate::scenarios::report_json;
use crate::twin::Twin;

/// Plans `request`, checks the plan with the checker, commits it; returns the plan's report.
fn step(e: &Twin, request: &str) -> Value {
    let plan = e
        .plan(request)
        .unwrap_or_else(|err| panic!("{request}: {err}"));
    let report = report_json(&plan);
    assert_valid(&report);
    e.commit(&plan).unwrap();
    report
}

fn end_position(report: &Value, id: &str, axis: &str) -> f64 {
    let end = report["makespan"].as_f64().unwrap();
    position(report, id, axis, end).unwrap()
}

#[test]
fn the_head_enters_a_plate_with_all_96_tips_and_leaves_it_upwards() {
    let e = Twin::new(gantry_geometry::default_scene());
    // Over the plate first (x and y only: the head stays at its home z 250).
    let r = step(&e, "move mca96 to plate_1:A1");
    assert!((end_position(&r, "mca96", "x") - 557.0).abs() < 1e-6);
    assert!((end_position(&r, "mca96", "y") - 301.95).abs() < 1e-6);
    assert!((end_position(&r, "mca96/1", "z") - 250.0).abs() < 1e-6);
    // Down until the tips' ends are 2 above the wells' bottom: 66.4 + 2, all 96 in their wells.
    let r = step(&e, "move mca96/1 to plate_1:A1 z=bottom+2mm");
    assert!((end_position(&r, "mca96/1/tips", "z") - 68.4).abs() < 1e-6);
    // Its tip H12 is then at 557 − 49.5 + 11 · 9 = 606.5, 301.95 + 31.5 − 7 · 9 = 270.45: the
    // plate's H12 (507.5 + 99, 333.45 − 63).
    let x = end_position(&r, "mca96/1/tips", "x");
    let y = end_position(&r, "mca96/1/tips", "y");
    assert!((x - 49.5 + 99.0 - 606.5).abs() < 1e-6 && (y + 31.5 - 63.0 - 270.45).abs() < 1e-6);
    // Half a millimetre to the right: the tips would still be in their wells (0.88 clear), but
    // moving sideways inside collides, so the head goes up out of the plate (tips' ends above its
    // top, 76.85), across and down again.
    let r = step(&e, "move mca96/1 x+=0.5mm");
    assert!((end_position(&r, "mca96", "x") - 557.5).abs() < 1e-6);
    assert!((end_position(&r, "mca96/1/tips", "z") - 68.4).abs() < 1e-6);
    let end = r["makespan"].as_f64().unwrap();
    let (_, top) = track_extremes(&r, "mca96/1/tips", "z", 0.0, end).unwrap();
    assert!(
        top >= 76.85 - 1e-6,
        "the head stayed in the plate: highest tip end {top}"
    );
    // And out again, fully up.
    step(&e, "move mca96/1 z=250mm");
}

#[test]
fn off_the_grid_or_below_the_bottom_the_head_is_refused() {
    let e = Twin::new(gantry_geometry::default_scene());
    // Half a pitch right of the aligned origin (557 + 4.5): every tip on a rib between two wells.
    let err = e
        .plan("move mca96/1 x=561.5mm y=301.95mm z=68.4mm")
        .unwrap_err()
        .to_string();
    assert!(err.contains("plate_1"), "{err}");
    // Half a pitch to the front (301.95 − 4.5).
    let err = e
        .plan("move mca96/1 x=557mm y=297.45mm z=68.4mm")
        .unwrap_err()
        .to_string();
    assert!(err.contains("plate_1"), "{err}");
    // One column right (566): column 12 of tips stands off the plate (its x 566 + 49.5 + 2 =
    // 617.5 is still over the plate's box, which ends at 620.88, but outside every well).
    let err = e
        .plan("move mca96/1 x=566mm y=301.95mm z=68.4mm")
        .unwrap_err()
        .to_string();
    assert!(err.contains("plate_1"), "{err}");
    // Below the wells' bottom: caret errors, nothing planned.
    for (text, under) in [
        (
            "move mca96/1 to plate_1:A1 z=bottom-1mm",
            "                           ^^^^^^^^^^^^",
        ),
        (
            "move mca96/1 to plate_1:A1 z=60mm",
            "                           ^^^^^^",
        ),
    ] {
        let err = e.plan(text).unwrap_err().to_string();
        assert!(err.contains("below the bottom"), "{text}: {err}");
        assert!(err.ends_with(under), "{text}: {err}");
    }
    // The aligned target is planned (and so replayed live when the test ends).
    step(&e, "move mca96/1 to plate_1:A1 z=bottom");
}

// ---- random head requests over the default deck's plates ------------------------------------------

/// Labware the MCA96 reaches (x 394.2 … 1227 for the arm, so wells from x ≈ 345 on).
const LABWARE: [&str; 9] = [
    "plate_1",
    "plate_2",
    "plate_3",
    "plate_4",
    "plate_5",
    "deepwell_1",
    "pcr_1",
    "pcr_2",
    "plate384_1",
];

fn head_request() -> impl proptest::strategy::Strategy<Value = String> {
    use proptest::prelude::*;
    let well = prop_oneof![4 => Just("A1".to_owned()), 1 => (0u8..3, 1u32..4).prop_map(|(r, c)| format!("{}{c}", char::from(b'A' + r)))];
    let height = prop_oneof![
        (0u32..12).prop_map(|d| format!("z=bottom+{d}mm")),
        Just("z=top".to_owned()),
        Just("z=travel".to_owned()),
        Just("z=dispense".to_owned()),
        (0u32..30).prop_map(|d| format!("z=top+{d}mm")),
    ];
    prop_oneof![
        (0..LABWARE.len(), well.clone())
            .prop_map(|(o, w)| format!("move mca96 to {}:{w}", LABWARE[o])),
        (0..LABWARE.len(), well, height)
            .prop_map(|(o, w, h)| format!("move mca96/1 to {}:{w} {h}", LABWARE[o])),
        (40u32..=250).prop_map(|z| format!("move mca96/1 z={z}mm")),
        (-20i32..=20).prop_map(|d| format!("move mca96/1 x+={}mm", f64::from(d) / 10.0)),
        (-20i32..=20).prop_map(|d| format!("move mca96/1 y+={}mm", f64::from(d) / 10.0)),
    ]
}

proptest::proptest! {
    #![proptest_config(proptest::test_runner::Config {
        cases: 48,
        failure_persistence: None,
        ..proptest::test_runner::Config::default()
    })]

    /// Random sequences of head requests into and out of the default deck's plates: every plan
    /// passes the independent checker (which judges the 96 tips itself), a refused one leaves the
    /// timeline alone, and what ran live (with a pause) passes it too and is the plan.
    #[test]
    fn random_head_requests_pass_the_checker(
        requests in proptest::collection::vec(head_request(), 1..=6),
        pause_at in 0.0..1.0f64,
    ) {
        let engine = gantry_engine::Engine::new(
            gantry_geometry::default_scene(),
            gantry_engine::Config::default(),
        )
        .expect("engine");
        let mut transcript = String::new();
        let mut all = Vec::new();
        for request in requests {
            let before = engine.makespan();
            transcript.push_str(&format!("  {request:?} -> "));
            match engine.plan(&request) {
                Ok(plan) => {
                    transcript.push_str("ok\n");
                    let found = crate::checker::check(&report_json(&plan));
                    proptest::prop_assert!(found.is_empty(), "{transcript}the plan breaks: {found:#?}");
                    engine.commit(&plan).expect("commit of a fresh plan");
                }
                Err(e) => {
                    transcript.push_str(&format!("error: {e}\n"));
                    proptest::prop_assert_eq!(engine.makespan(), before, "{}", transcript);
                }
            }
            all.push((request, 1.0));
        }
        crate::random_scenes::run_live(
            gantry_geometry::default_scene(),
            gantry_engine::Config::default(),
            &all,
            (pause_at, 0.5),
        );
    }
}
