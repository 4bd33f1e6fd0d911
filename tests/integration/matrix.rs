//! Every search strategy × every smoothing strategy (issue 13): the scenario set planned and run
//! with each combination, each plan and each execution passing the independent checker, and the
//! targets reached. The strategies differ in how they search and how they round corners, so the
//! routes differ; what must not differ is that they are collision free, within every axis' limits
//! and end where asked.

use gantry_dispatch::VirtualClock;
use gantry_engine::{Config, Engine, LiveEngine};
use gantry_geometry::{default_scene, load_scene_str, Scene};
use gantry_pathfind::SearchStrategy as Search;
use gantry_spline::{SmoothingConfig, SmoothingStrategy as Smoothing};

use crate::checker::assert_valid;
use crate::live::finish_and_check;

/// The smoothing choices: each smoother, and none (every corner a stop).
fn smoothings() -> Vec<(&'static str, Option<SmoothingConfig>)> {
    let with = |strategy| {
        Some(SmoothingConfig {
            strategy,
            ..SmoothingConfig::default()
        })
    };
    vec![
        ("spline", with(Smoothing::NaturalSpline)),
        ("sinus", with(Smoothing::SinusEdges)),
        ("sharp", with(Smoothing::SharpCorners)),
        ("none", None),
    ]
}

/// Requests planned one after another on the default deck (each at the end of what is committed):
/// an evasion over the 1000 µl tip rack, a push along the rail, a channel pushing its neighbours,
/// a group of three arms, a plate transfer.
const DECK_SCRIPT: &[&str] = &[
    "move liha x=340mm",
    "move liha/1 z=20mm",
    "move liha/1 x=500mm z=80mm",
    "move liha/1 z=171mm",
    "move liha x=900mm",
    "move liha/1 y=200mm",
    "move liha x=300mm; move roma y=500mm; move mca96 y=100mm",
    "move plate_1, site_g23_2",
];

const TWO_ARMS: &str = include_str!("fixtures/two_arms.toml");
const RAIL_SCRIPT: &[&str] = &[
    "move left x=700mm",
    "move right x=300mm",
    "move left/1 y=100mm z=20mm",
];

/// Plans and runs `script`; returns each statement's planned end.
fn run(
    scene: &Scene,
    script: &[&str],
    search: Search,
    smoothing: Option<SmoothingConfig>,
) -> Vec<f64> {
    let config = Config {
        traversal: search,
        smoothing,
        ..Config::default()
    };
    // As planned: each request at the end of what is committed, the whole timeline checked.
    let engine = Engine::new(scene.clone(), config.clone()).unwrap();
    for request in script {
        let plan = engine
            .plan_at(request, engine.makespan())
            .unwrap_or_else(|e| panic!("{search:?} / {smoothing:?}: `{request}`: {e}"));
        engine.commit(&plan).unwrap();
    }
    let report = engine.report();
    assert_valid(&serde_json::to_value(&report).unwrap());
    let ends: Vec<f64> = report.moves.iter().map(|m| m.end).collect();
    // As executed: the same requests submitted live, each once the previous ones have run.
    let time = VirtualClock::new();
    let live =
        LiveEngine::simulated(Engine::new(scene.clone(), config).unwrap(), time.clock()).unwrap();
    for request in script {
        let handles = live
            .submit(request)
            .unwrap_or_else(|e| panic!("{search:?} / {smoothing:?} live: `{request}`: {e}"));
        time.run_until_idle();
        for h in handles {
            h.wait()
                .unwrap_or_else(|e| panic!("{search:?} / {smoothing:?} live: {e}"));
        }
    }
    finish_and_check(&time, &live);
    ends
}

/// All four searches are exact (Dijkstra; A*, IDA* and fringe search with an admissible
/// heuristic), so without smoothing every statement must end at the same instant whichever
/// searched: the plain route's duration is the search's optimal cost.
#[test]
fn every_search_with_every_smoothing_passes_the_checker() {
    let deck = default_scene();
    let rail = load_scene_str(TWO_ARMS, "two_arms.toml").unwrap();
    for (name, smoothing) in smoothings() {
        let mut reference: Option<(Vec<f64>, Vec<f64>)> = None;
        for search in Search::ALL {
            let ends = (
                run(&deck, DECK_SCRIPT, search, smoothing),
                run(&rail, RAIL_SCRIPT, search, smoothing),
            );
            if smoothing.is_none() {
                if let Some(r) = &reference {
                    for (a, b) in r.0.iter().chain(&r.1).zip(ends.0.iter().chain(&ends.1)) {
                        assert!(
                            (a - b).abs() < 1e-6,
                            "{search:?} without smoothing ({name}): ends {ends:?}, Dijkstra {r:?}"
                        );
                    }
                }
                reference.get_or_insert(ends);
            }
        }
    }
}
