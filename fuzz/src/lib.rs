//! gantry's fuzz targets (issue 16, "Bad input"): one plain function per input gantry accepts from
//! outside — request text, scene files, `gantry run` scripts, sessions of the server's JSON API — that
//! feeds arbitrary bytes through the public API and asserts what must hold for *every* input:
//!
//! * nothing panics (a panic is a defect in the library, found here, fixed there);
//! * a refusal is a concrete error whose message renders (caret lines, spans inside the text) and is
//!   never `EngineError::Internal` (the engine's word for "this is a defect");
//! * what is accepted is sound: every plan and every execution's report passes the independent
//!   checker (`gantry-checker`), so a number at an edge (NaN, infinity, 1e308, −0, a target exactly
//!   on a range end, a zero-length move, a zero-size or touching box) can neither crash gantry nor
//!   slip a collision or a limit violation past it.
//!
//! The same functions are driven by libFuzzer under `cargo fuzz` (nightly, `fuzz_targets/`) and on
//! stable by [`drive`]: the committed corpus plus seeded generated inputs, inside the test command.

mod api;
pub mod drive;

pub use api::api;

use std::sync::OnceLock;

use gantry_checker::check;
use gantry_dispatch::VirtualClock;
use gantry_engine::script::{self, Pace};
use gantry_engine::{Config, Engine, EngineError, LiveEngine, SceneCatalogue};
use gantry_geometry::{default_scene, load_scene_str, Scene};

/// The fuzz targets, by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// [`request`].
    Request,
    /// [`scene`].
    Scene,
    /// [`script`].
    Script,
    /// [`api`].
    Api,
}

impl Target {
    /// Every target.
    pub const ALL: [Target; 4] = [Target::Request, Target::Scene, Target::Script, Target::Api];

    /// Its name: the cargo-fuzz target and the corpus directory.
    pub fn name(self) -> &'static str {
        match self {
            Target::Request => "request",
            Target::Scene => "scene",
            Target::Script => "script",
            Target::Api => "api",
        }
    }

    /// Runs the target on one input.
    pub fn run(self, data: &[u8]) {
        match self {
            Target::Request => request(data),
            Target::Scene => scene(data),
            Target::Script => script(data),
            Target::Api => api(data),
        }
    }
}

/// Inputs longer than this are cut: a fuzzer's time is better spent on many short inputs, and the
/// limits that matter (64 KiB bodies of the server) are tested on purpose elsewhere.
const MAX_INPUT: usize = 8 * 1024;

/// Search budget of the planning the targets do: an exhausted search is a clean refusal, quickly.
const EXPANSIONS: usize = 4_000;

fn text(data: &[u8]) -> String {
    String::from_utf8_lossy(&data[..data.len().min(MAX_INPUT)]).into_owned()
}

fn config() -> Config {
    let mut config = Config::default();
    config.budget.max_expansions = EXPANSIONS;
    config
}

/// The default EVO 150 deck's planning engine, built once (plans leave it unchanged).
fn deck_engine() -> &'static Engine {
    static ENGINE: OnceLock<Engine> = OnceLock::new();
    ENGINE.get_or_init(|| match Engine::new(default_scene(), config()) {
        Ok(e) => e,
        Err(e) => panic!("the default deck has no engine: {e}"),
    })
}

/// The assertion every target makes of a report: the checker finds nothing.
fn assert_sound(what: &str, input: &str, report: &gantry_engine::TrajectoryReport) {
    let value = match serde_json::to_value(report) {
        Ok(v) => v,
        Err(e) => panic!("the report of {what} does not serialise: {e}\ninput: {input:?}"),
    };
    assert_checked(what, input, &value);
}

/// The checker finds nothing in a report's JSON.
fn assert_checked(what: &str, input: &str, value: &serde_json::Value) {
    let violations = check(value);
    if !violations.is_empty() {
        let list: Vec<String> = violations.iter().map(|v| format!("  {v}")).collect();
        panic!(
            "{what} breaks the checker's rules:\n{}\ninput: {input:?}",
            list.join("\n")
        );
    }
}

/// An engine refusal must render and must not be an internal error.
fn assert_clean(what: &str, input: &str, e: &EngineError) {
    let message = e.to_string();
    if message.is_empty() {
        panic!("{what}: a refusal without a message\ninput: {input:?}");
    }
    if let EngineError::Internal { .. } = e {
        panic!("{what}: internal error (a defect): {message}\ninput: {input:?}");
    }
}

/// A request error's span lies inside the text on character boundaries and its caret renders.
fn assert_request_error(input: &str, e: &gantry_dsl::RequestError) {
    let (s, t) = (e.span.start(), e.span.end());
    if s > t || t > input.len() || !input.is_char_boundary(s) || !input.is_char_boundary(t) {
        panic!("request error span {s}..{t} is not inside the text ({} bytes) on character boundaries: {e:?}\ninput: {input:?}", input.len());
    }
    if e.to_string().is_empty() {
        panic!("a request error without a message\ninput: {input:?}");
    }
}

/// Request text (`gantry plan "…"`, `POST /api/requests`): parsed, resolved against the default deck
/// at home, and planned from the home state; every plan passes the checker.
pub fn request(data: &[u8]) {
    let input = text(data);
    if let Err(e) = gantry_dsl::parse(&input) {
        assert_request_error(&input, &e);
    }
    let engine = deck_engine();
    let state = engine.scene().home_state();
    let catalogue = SceneCatalogue::new(engine.scene(), &state);
    let resolve = gantry_dsl::RequestConfig {
        units: config().units,
        default_priority: 0,
    };
    match gantry_engine::parse_request(&input, &catalogue, &resolve) {
        Ok(requests) => {
            for r in &requests {
                if let gantry_dsl::Action::Move { targets, .. } = &r.action {
                    if targets.iter().flatten().any(|t| !t.is_finite()) {
                        panic!("a resolved target is not finite: {targets:?}\ninput: {input:?}");
                    }
                }
            }
        }
        Err(e) => assert_request_error(&input, &e),
    }
    match engine.plan(&input) {
        Ok(plan) => assert_sound("a plan", &input, &plan.report()),
        Err(e) => assert_clean("planning", &input, &e),
    }
}

/// Decks small enough to plan on per input (a fuzzer makes many).
const MAX_BODIES: usize = 16;

/// A scene file (`--scene FILE`, `gantry serve --scene`): loaded; a deck that loads gets an engine,
/// its home report passes the checker, and each device is sent to both ends and the middle of each
/// own axis (plans that must pass the checker, or clean refusals).
pub fn scene(data: &[u8]) {
    let input = text(data);
    let scene = match load_scene_str(&input, "fuzz.toml") {
        Ok(s) => s,
        Err(e) => {
            if e.to_string().is_empty() {
                panic!("a scene error without a message\ninput: {input:?}");
            }
            return;
        }
    };
    if scene.bodies.len() > MAX_BODIES {
        return;
    }
    plan_on(&scene, &input);
}

fn plan_on(scene: &Scene, input: &str) {
    let engine = match Engine::new(scene.clone(), config()) {
        Ok(e) => e,
        Err(e) => return assert_clean("engine for a loaded deck", input, &e),
    };
    assert_sound("the deck at home", input, &engine.report());
    for body in &scene.bodies {
        for (a, axis) in body.axes.iter().enumerate() {
            let Some(limits) = axis else { continue };
            let name = ["x", "y", "z"][a];
            let [lo, hi] = limits.range;
            // Own-axis values; the request sets the absolute origin = parent + mount + own value.
            let base = scene_origin_offset(scene, body, a);
            for own in [lo, hi, 0.5 * (lo + hi)] {
                let request = format!("move {} {name}={}mm", body.id, base + own);
                match engine.plan(&request) {
                    Ok(plan) => {
                        assert_sound(&format!("the plan of `{request}`"), input, &plan.report())
                    }
                    Err(EngineError::Request(_)) => {}
                    Err(e) => assert_clean(&request, input, &e),
                }
            }
        }
    }
}

/// The absolute origin of `body` on axis `a` minus its own-axis value, at home.
fn scene_origin_offset(scene: &Scene, body: &gantry_geometry::Body, a: usize) -> f64 {
    let mut offset = body.mount[a];
    let mut parent = body.parent;
    while let Some(p) = parent {
        let b = scene.body(p);
        offset += b.mount[a] + if b.axes[a].is_some() { b.home[a] } else { 0.0 };
        parent = b.parent;
    }
    offset
}

/// Lines of a script run per input at most.
const MAX_LINES: usize = 12;

/// A `gantry run` script on the default deck: checked first; a script that is accepted runs on
/// simulated controllers on a virtual clock, and what ran passes the checker.
pub fn script(data: &[u8]) {
    let input = text(data);
    let engine = deck_engine();
    let parsed = match script::Script::parse(&input, engine.scene(), config().units) {
        Ok(s) => s,
        Err(e) => {
            if e.to_string().is_empty() {
                panic!("a script error without a message\ninput: {input:?}");
            }
            return;
        }
    };
    if parsed.lines.len() > MAX_LINES {
        return;
    }
    let clock = VirtualClock::new();
    let fresh = match Engine::new(engine.scene().clone(), config()) {
        Ok(e) => e,
        Err(e) => panic!("the default deck has no engine: {e}"),
    };
    let live = match LiveEngine::simulated(fresh, clock.clock()) {
        Ok(l) => l,
        Err(e) => panic!("the default deck has no live engine: {e}"),
    };
    match live.run_script(&parsed, Pace::Virtual(&clock), |_| {}) {
        Ok(run) => {
            assert_sound("what the script ran", &input, &run.report);
            assert_sound(
                "the engine's timeline after the script",
                &input,
                &live.report(),
            );
        }
        Err(e) => assert_clean("running a checked script", &input, &e),
    }
}
