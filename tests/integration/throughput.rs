//! The throughput protocols (issue 14 items 6 and 7): every deck of `scenes/` loads and plans, and a
//! shortened version of every protocol of `protocols/` plans and executes collision-free on its deck
//! through the live path (`gantry run`'s path), both motions judged by the independent checker
//! (`gantry_throughput::run_gantry` refuses a refused line, a checker finding, a plan that is not
//! what ran, and a statement that did not end done). The full protocols run in
//! `cargo xtask throughput`.

use gantry_engine::{Config, Engine};
use gantry_geometry::{load_scene_str, Scene};
use gantry_throughput::{alone, load, root, run_gantry, shorten, LineInfo, PROTOCOLS};

use crate::checker::assert_valid;

fn deck(rel: &str) -> (String, Scene) {
    let text = std::fs::read_to_string(root().join(rel)).expect("deck file");
    let scene = load_scene_str(&text, rel).unwrap_or_else(|e| panic!("{rel}: {e}"));
    (text, scene)
}

/// `move liha x=600mm` from the LiHa's park at x = 104.5 (S2): 495.5 mm at v_max 1000 mm/s,
/// a_max 1600 mm/s² never reaches v_max (v²/a = 625 mm > 495.5 mm), so it takes
/// 2·√(495.5 / 1600) = 1.1130 s.
const LIHA_TO_600: f64 = 1.113_0;

#[test]
fn throughput_decks_load_and_plan_a_liha_move_in_the_hand_computed_time() {
    for rel in [
        "scenes/evo150-mca96.toml",
        "scenes/evo100.toml",
        "scenes/evo200-2roma.toml",
    ] {
        let (_, scene) = deck(rel);
        let engine = Engine::new(scene, Config::default()).expect("engine");
        let plan = engine
            .plan("move liha x=600mm")
            .unwrap_or_else(|e| panic!("{rel}: {e}"));
        let report = serde_json::to_value(plan.report()).expect("report");
        assert_valid(&report);
        assert!(
            (plan.makespan() - LIHA_TO_600).abs() < 1e-3,
            "{rel}: {} s",
            plan.makespan()
        );
    }
}

#[test]
fn throughput_decks_have_the_worktable_sizes_and_rail_ranges_of_the_data() {
    // Worktable widths (S1: EVO 100 940 mm, EVO 200 1915 mm) and the EVO 200-class range reports of
    // S6 (LiHa 1452.7, RoMa1 1596.5, RoMa2 1727.2 mm from x = 100).
    let (_, evo100) = deck("scenes/evo100.toml");
    let (_, evo200) = deck("scenes/evo200-2roma.toml");
    assert_eq!(evo100.deck.max[0], 940.0);
    assert_eq!(evo200.deck.max[0], 1915.0);
    let x_max = |s: &Scene, id: &str| {
        let b = s.body(s.body_id(id).expect("arm"));
        b.axes[0].expect("x axis").range[1]
    };
    assert!((x_max(&evo200, "liha") - 1552.7).abs() < 1e-9);
    assert!((x_max(&evo200, "roma") - 1696.5).abs() < 1e-9);
    assert!((x_max(&evo200, "roma2") - 1827.2).abs() < 1e-9);
    // Every arm's rail body stays inside its worktable at the end of its range.
    for (s, arms) in [
        (&evo100, &["liha", "roma"][..]),
        (&evo200, &["liha", "roma", "roma2"][..]),
    ] {
        for id in arms {
            let b = s.body(s.body_id(id).expect("arm"));
            assert!(
                x_max(s, id) + b.shape.max[0] + b.clearance <= s.deck.max[0],
                "{id}"
            );
        }
    }
}

#[test]
fn throughput_lower_bound_of_one_move_is_its_hand_computed_time() {
    let (text, _) = deck("crates/geometry/scenes/evo150.toml");
    let lines = [LineInfo {
        index: 0,
        arm: "liha".into(),
    }];
    let (lock, needs) =
        alone(&text, &Config::default(), "move liha x=600mm\n", &lines).expect("alone");
    assert_eq!(needs.len(), 1);
    assert!((needs[0].1 - LIHA_TO_600).abs() < 1e-3, "{needs:?}");
    // Its x span: the LiHa's rail body (±72.1 mm, S6) plus its 2 mm clearance from 104.5 to 600.
    let span = lock[0].span;
    assert!((span[0] - (104.5 - 74.1)).abs() < 1e-6, "{span:?}");
    assert!((span[1] - (600.0 + 74.1)).abs() < 1e-6, "{span:?}");
}

#[test]
fn throughput_protocols_shortened_plan_and_execute_collision_free() {
    for p in PROTOCOLS {
        let (deck_text, script) = load(p).expect("protocol files");
        let scene = load_scene_str(&deck_text, p.scene).expect("deck");
        let short = shorten(&script);
        let run = run_gantry(&scene, Config::default(), &short)
            .unwrap_or_else(|e| panic!("{}: {e}", p.name));
        assert!(run.statements > 0, "{}: nothing ran", p.name);
    }
}
