//! Property tests: random small scenes and random requests, and random requests on the default deck,
//! judged by the independent checker — as planned, and as executed through the live path.
//!
//! Each case builds a scene file (one or two arms on an x rail, each maybe with a channel that moves on
//! y and z, up to three racks on the floor), loads it, and plans a few random requests one after another
//! (each arriving at the end of everything committed or at a random instant while it still runs),
//! committing every plan that succeeds. Every successful plan's report must pass the checker; every
//! failure must be a clean error with a message that leaves the timeline as it was (a panic fails the
//! case). The first two requests of every case move arm 0 a little along a free stretch of rail and back
//! home, with its channel raised above every rack, so they must succeed: no case passes by failing
//! everything, and a second request on a device that has just moved is always exercised.
//!
//! Every case then runs the same requests through the live path on a virtual clock (each submitted
//! at the same fraction of what is submitted so far, the first statement paused at a random instant
//! and resumed later): the engine's final timeline and the report of what the controllers ran must
//! both pass the checker and be the same motion.

use std::fmt::Write as _;

use gantry_dispatch::VirtualClock;
use gantry_engine::{Config, Engine, LiveEngine};
use gantry_geometry::{load_scene_str, Scene};
use proptest::prelude::*;

use crate::checker::check;
use crate::live::finish_and_check;
use crate::scenarios::report_json;

/// The requests of a case through the live path: request `k` is submitted at clock time
/// `when × (end of what is submitted so far)`; statement 0 is paused at `pause.0 ×` that end
/// (if it still runs then) and resumed `pause.1` s later. What ran and what the engine planned pass
/// the checker and are one motion (a panic of [`finish_and_check`] fails the case with its reason).
pub(crate) fn run_live(
    scene: Scene,
    config: Config,
    requests: &[(String, f64)],
    pause: (f64, f64),
) {
    let time = VirtualClock::new();
    let live = LiveEngine::simulated(Engine::new(scene, config).expect("engine"), time.clock())
        .expect("simulated deck");
    let mut first = None;
    let mut paused = false;
    for (k, (request, when)) in requests.iter().enumerate() {
        let end = live.report().makespan;
        time.advance_to(when * end);
        if let Ok(handles) = live.submit(request) {
            if first.is_none() {
                first = handles.into_iter().next();
            }
        }
        if k == 1 {
            if let Some(h) = &first {
                time.advance_to(pause.0 * live.report().makespan);
                paused = h.pause().is_ok();
            }
        }
    }
    if paused {
        if let Some(h) = &first {
            // Braking takes at most v_max / a_max ≤ 2 s for these arms.
            time.advance_to(time.now() + 2.0 + pause.1);
            let _ = h.resume();
        }
    }
    finish_and_check(&time, &live);
}

#[derive(Clone, Debug)]
struct Arm {
    half_width: f64,
    clearance: f64,
    v_max: f64,
    a_max: f64,
    /// Channel: home y, clearance, (v_max, a_max) of y and z.
    channel: Option<(f64, f64, f64, f64)>,
}

#[derive(Clone, Debug)]
enum Req {
    /// `move armK x=X` with X as a fraction of the arm's range.
    ArmX(usize, f64),
    /// `move armK/1 y=Y z=Z` (fractions of the channel's ranges).
    ChannelYz(usize, f64, f64),
    /// `move armK/1 x=X z=Z`.
    ChannelXz(usize, f64, f64),
    /// `move arm0 x=X0; move arm1 x=X1`: a group of both arms (just arm 0 when it is alone).
    Both(f64, f64),
}

const DECK_X: f64 = 1000.0;

/// Fixed seed, so every run checks the same 128 cases (other seeds are worth a try after engine changes).
const SEED: u64 = 1;

fn arm() -> impl Strategy<Value = Arm> {
    (
        30.0..60.0f64,
        prop_oneof![Just(0.0), Just(0.5), Just(2.0)],
        200.0..1000.0f64,
        500.0..3000.0f64,
        proptest::option::weighted(
            0.8,
            (
                20.0..380.0f64,
                prop_oneof![Just(0.0), Just(0.5)],
                100.0..400.0f64,
                500.0..2000.0f64,
            ),
        ),
    )
        .prop_map(|(half_width, clearance, v_max, a_max, channel)| Arm {
            half_width: half_width.round(),
            clearance,
            v_max: v_max.round(),
            a_max: a_max.round(),
            channel: channel.map(|(y, c, v, a)| (y.round(), c, v.round(), a.round())),
        })
}

/// A rack on the floor: x0, width, y0, depth, height (all below the raised channels' tips at 190).
fn rack() -> impl Strategy<Value = [f64; 5]> {
    (
        150.0..850.0f64,
        20.0..150.0f64,
        0.0..300.0f64,
        20.0..400.0f64,
        20.0..150.0f64,
    )
        .prop_map(|(x, w, y, d, h)| {
            [
                x.round(),
                w.round(),
                y.round(),
                d.round().min(400.0 - y.round()),
                h.round(),
            ]
        })
}

fn req(arms: usize) -> impl Strategy<Value = Req> {
    let k = 0..arms;
    prop_oneof![
        (k.clone(), 0.0..1.0f64).prop_map(|(k, x)| Req::ArmX(k, x)),
        (k.clone(), 0.0..1.0f64, 0.0..1.0f64).prop_map(|(k, y, z)| Req::ChannelYz(k, y, z)),
        (k, 0.0..1.0f64, 0.0..1.0f64).prop_map(|(k, x, z)| Req::ChannelXz(k, x, z)),
        (0.0..1.0f64, 0.0..1.0f64).prop_map(|(a, b)| Req::Both(a, b)),
    ]
}

/// Arm ranges on the rail: one arm has the whole rail; with two, each starts at its end and may travel
/// past the middle (pushing the other).
fn x_range(arms: &[Arm], k: usize) -> [f64; 2] {
    let hw = arms[k].half_width;
    match (arms.len(), k) {
        (1, _) => [hw + 10.0, DECK_X - hw - 10.0],
        (_, 0) => [hw + 10.0, 700.0],
        _ => [300.0, DECK_X - hw - 10.0],
    }
}

fn home_x(arms: &[Arm], k: usize) -> f64 {
    let [lo, hi] = x_range(arms, k);
    if k == 0 {
        lo + 10.0
    } else {
        hi - 10.0
    }
}

fn scene_toml(arms: &[Arm], racks: &[[f64; 5]]) -> String {
    let mut s = String::from(
        "name = \"random\"\ndeck = { min = [0.0, 0.0, 0.0], max = [1000.0, 400.0, 400.0] }\n",
    );
    for (i, [x, w, y, d, h]) in racks.iter().enumerate() {
        let _ = writeln!(
            s,
            "[[object]]\nid = \"rack{i}\"\nmin = [{x:.1}, {y:.1}, 0.0]\nmax = [{:.1}, {:.1}, {h:.1}]",
            x + w,
            y + d
        );
    }
    for (k, a) in arms.iter().enumerate() {
        let [lo, hi] = x_range(arms, k);
        let _ = writeln!(
            s,
            "[[device]]\nid = \"arm{k}\"\nmount = [0.0, 0.0, 300.0]\n\
             box = {{ min = [-{hw:.1}, 0.0, 0.0], max = [{hw:.1}, 400.0, 50.0] }}\nclearance = {c:.1}\n\
             axes.x = {{ range = [{lo:.1}, {hi:.1}], v_max = {v:.1}, a_max = {acc:.1} }}\nhome = {{ x = {home:.1} }}",
            hw = a.half_width,
            c = a.clearance,
            v = a.v_max,
            acc = a.a_max,
            home = home_x(arms, k),
        );
        if let Some((y, c, v, acc)) = a.channel {
            let _ = writeln!(
                s,
                "[[device]]\nid = \"arm{k}/1\"\nparent = \"arm{k}\"\nmount = [0.0, 0.0, -300.0]\n\
                 box = {{ min = [-5.0, -5.0, 0.0], max = [5.0, 5.0, 100.0] }}\nclearance = {c:.1}\n\
                 axes.y = {{ range = [20.0, 380.0], v_max = {v:.1}, a_max = {acc:.1} }}\n\
                 axes.z = {{ range = [0.0, 190.0], v_max = {v:.1}, a_max = {acc:.1} }}\n\
                 home = {{ y = {y:.1}, z = 190.0 }}"
            );
        }
    }
    s
}

/// A value at fraction `f` of `[lo, hi]`, in whole millimetres inside the range.
fn at(f: f64, [lo, hi]: [f64; 2]) -> f64 {
    (lo + f * (hi - lo)).round().clamp(lo.ceil(), hi.floor())
}

/// The request text; statements for a channel an arm does not have move the arm instead, so every
/// request addresses a device of the scene (unknown devices are tested in `scenarios`).
fn request_text(arms: &[Arm], r: &Req) -> String {
    let arm_x = |k: usize, f: f64| format!("move arm{k} x={}mm", at(f, x_range(arms, k)));
    match *r {
        Req::ArmX(k, x) => arm_x(k, x),
        Req::ChannelYz(k, y, _) | Req::ChannelXz(k, y, _) if arms[k].channel.is_none() => {
            arm_x(k, y)
        }
        Req::ChannelYz(k, y, z) => format!(
            "move arm{k}/1 y={}mm z={}mm",
            at(y, [20.0, 380.0]),
            at(z, [0.0, 190.0])
        ),
        Req::ChannelXz(k, x, z) => format!(
            "move arm{k}/1 x={}mm z={}mm",
            at(x, x_range(arms, k)),
            at(z, [0.0, 190.0])
        ),
        Req::Both(a, b) if arms.len() == 2 => format!("{}; {}", arm_x(0, a), arm_x(1, b)),
        Req::Both(a, _) => arm_x(0, a),
    }
}

/// Arms, racks, random requests each with the fraction of the committed makespan at which it arrives,
/// and the length of the first free move.
/// Arms, racks, requests with their arrival fractions, arm 0's free step, and when (fraction of
/// what is submitted) the live run pauses statement 0.
type Case = (Vec<Arm>, Vec<[f64; 5]>, Vec<(Req, f64)>, f64, f64);

fn case() -> impl Strategy<Value = Case> {
    (
        proptest::collection::vec(arm(), 1..=2),
        proptest::collection::vec(rack(), 0..=3),
    )
        .prop_flat_map(|(arms, racks)| {
            let n = arms.len();
            let when = prop_oneof![Just(1.0), 0.0..1.0f64];
            (
                Just(arms),
                Just(racks),
                proptest::collection::vec((req(n), when), 1..=3),
                10.0..150.0f64,
                0.0..1.0f64,
            )
        })
}

/// Plans one case's requests; `Err` holds the scene, the transcript of requests (with the instant each
/// arrived and its outcome) and what went wrong.
fn run_case((arms, racks, reqs, first_step, pause_at): &Case) -> Result<(), String> {
    let text = scene_toml(arms, racks);
    let scene = load_scene_str(&text, "random.toml")
        .unwrap_or_else(|e| panic!("generated scene is invalid: {e}\n{text}"));
    // A small search budget: an exhausted search must come back as a clean error, and quickly.
    let mut config = Config::default();
    config.budget.max_expansions = 20_000;
    let engine = Engine::new(scene, config).expect("engine");

    let first = format!("move arm0 x={}mm", (home_x(arms, 0) + first_step).round());
    let back = format!("move arm0 x={}mm", home_x(arms, 0));
    let free = [first, back];
    let mut requests: Vec<(String, f64)> = free.iter().map(|r| (r.clone(), 1.0)).collect();
    requests.extend(reqs.iter().map(|(r, when)| (request_text(arms, r), *when)));
    let mut transcript = String::new();
    let live_scene = scene_of(&text);
    for (i, (request, when)) in requests.iter().enumerate() {
        let before = engine.makespan();
        // Arriving at the end of everything committed (1.0) or while it still runs.
        let now = when * before;
        let _ = write!(transcript, "  plan_at({request:?}, {now:?}) -> ");
        let fail = |transcript: &str, what: String| Err(format!("{text}\n{transcript}{what}"));
        match engine.plan_at(request, now) {
            Ok(plan) => {
                transcript.push_str("ok\n");
                let violations = check(&report_json(&plan));
                if !violations.is_empty() {
                    let list: Vec<String> = violations.iter().map(|v| format!("  {v}")).collect();
                    return fail(
                        &transcript,
                        format!("the plan breaks:\n{}", list.join("\n")),
                    );
                }
                engine.commit(&plan).expect("commit of a fresh plan");
            }
            Err(e) => {
                let _ = writeln!(transcript, "error: {e}");
                // The same text later in the case is not free: the deck has changed by then.
                if i < free.len() {
                    return fail(&transcript, format!("the free move `{request}` failed"));
                }
                if e.to_string().is_empty() {
                    return fail(&transcript, "an error without a message".into());
                }
                if engine.makespan() != before {
                    return fail(&transcript, "a failed plan changed the timeline".into());
                }
            }
        }
    }
    let live = std::panic::catch_unwind(|| {
        run_live(live_scene, Config::default(), &requests, (*pause_at, 0.5))
    });
    if let Err(p) = live {
        let why = p
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| (*s).to_owned()))
            .unwrap_or_default();
        return Err(format!("{text}\n{transcript}live path: {why}"));
    }
    Ok(())
}

fn scene_of(text: &str) -> Scene {
    load_scene_str(text, "random.toml").expect("generated scene is valid")
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 128,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(SEED),
        ..ProptestConfig::default()
    })]

    #[test]
    fn random_scenes_and_requests_pass_the_checker(case in case()) {
        if let Err(why) = run_case(&case) {
            prop_assert!(false, "{}", why);
        }
    }
}

/// Regression of a case the property test found (seed 5): arm0's channel is sent to x = 503 while arm0's
/// earlier moves still run, then arm1 is sent to x = 521, into the stretch arm0 will occupy.
#[test]
fn random_case_arm_sent_into_a_queued_move() {
    let arm = |half_width, clearance, v_max, a_max, channel| Arm {
        half_width,
        clearance,
        v_max,
        a_max,
        channel: Some(channel),
    };
    let case: Case = (
        vec![
            arm(46.0, 0.5, 774.0, 1192.0, (300.0, 0.5, 359.0, 913.0)),
            arm(55.0, 0.0, 624.0, 1644.0, (289.0, 0.0, 199.0, 1759.0)),
        ],
        vec![],
        vec![
            (
                Req::ChannelXz(0, 0.693513540974658, 0.5789236524319532),
                0.05813034669399471,
            ),
            (Req::ArmX(1, 0.3487786664456693), 0.05918405587272567),
            (Req::Both(0.10755568137074448, 0.8665709239544576), 1.0),
        ],
        95.24108103648727,
        0.5,
    );
    if let Err(why) = run_case(&case) {
        panic!("{why}");
    }
}

/// One random statement on the default deck: (device, axis targets as fractions of the reach).
fn deck_statement() -> impl Strategy<Value = String> {
    let f = || 0.0..1.0f64;
    let pick = |f: f64, lo: f64, hi: f64| (lo + f * (hi - lo)).round().clamp(lo.ceil(), hi.floor());
    prop_oneof![
        f().prop_map(move |x| format!("move liha x={}mm", pick(x, 100.0, 932.0))),
        (1..=8usize, f(), f()).prop_map(move |(k, y, z)| {
            // liha/k reaches y 62.1 − 9(k − 1) .. 346.5 − 9(k − 1); z mostly above the racks.
            let off = 9.0 * (k - 1) as f64;
            format!(
                "move liha/{k} y={}mm z={}mm",
                pick(y, 62.1 - off, 346.5 - off),
                pick(z, 40.0, 171.0)
            )
        }),
        (1..=8usize, f(), f()).prop_map(move |(k, x, y)| {
            let off = 9.0 * (k - 1) as f64;
            format!(
                "move liha/{k} x={}mm y={}mm",
                pick(x, 100.0, 932.0),
                pick(y, 62.1 - off, 346.5 - off)
            )
        }),
        (f(), f()).prop_map(move |(x, y)| format!(
            "move roma x={}mm y={}mm",
            pick(x, 245.0, 1077.0),
            pick(y, 30.0, 700.0)
        )),
        f().prop_map(move |z| format!("move roma/1 z={}mm", pick(z, 120.0, 250.0))),
        (f(), f()).prop_map(move |(x, y)| format!(
            "move mca96 x={}mm y={}mm",
            pick(x, 395.0, 1227.0),
            pick(y, 40.0, 340.0)
        )),
        f().prop_map(move |z| format!("move mca96/1 z={}mm", pick(z, 140.0, 250.0))),
        // The gripper's work: transfers to sites or onto another plate, takes and frees (many of them
        // refused — occupied places, a hand already full, nothing to free — which must be clean errors).
        (0..PLATES.len(), 0..PLACES.len())
            .prop_map(|(o, d)| format!("move {}, {}", PLATES[o], PLACES[d])),
        (0..PLATES.len()).prop_map(|o| format!("take roma/1 {}", PLATES[o])),
        Just("free roma/1".to_owned()),
    ]
}

/// The default deck's plates (everything `movable`).
const PLATES: [&str; 9] = [
    "plate_1",
    "plate_2",
    "deepwell_1",
    "plate_3",
    "plate_4",
    "plate_5",
    "plate384_1",
    "pcr_1",
    "pcr_2",
];

/// Places to put a plate: the MP carriers' sites (empty or not) and two plates to stack on.
const PLACES: [&str; 15] = [
    "site_g17_1",
    "site_g17_2",
    "site_g17_3",
    "site_g23_1",
    "site_g23_2",
    "site_g23_3",
    "site_g29_1",
    "site_g29_2",
    "site_g29_3",
    "site_g29_4",
    "site_g35_1",
    "site_g35_2",
    "site_g35_3",
    "plate_2",
    "plate_4",
];

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 256,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(SEED),
        ..ProptestConfig::default()
    })]

    /// Random requests (single statements and two-statement groups, arriving at the end of what is
    /// committed or while it still runs) on the default EVO 150 deck. The first, roma along y with its
    /// gripper raised above everything, is free and must succeed.
    #[test]
    fn random_requests_on_the_default_deck_pass_the_checker(
        roma_y in 100.0..500.0f64,
        pause_at in 0.0..1.0f64,
        requests in proptest::collection::vec(
            (
                prop_oneof![
                    deck_statement(),
                    (deck_statement(), deck_statement()).prop_map(|(a, b)| format!("{a}; {b}")),
                ],
                prop_oneof![Just(1.0), 0.0..1.0f64],
            ),
            1..=4,
        ),
    ) {
        let mut config = Config::default();
        config.budget.max_expansions = 20_000;
        let engine = Engine::new(gantry_geometry::default_scene(), config).expect("engine");
        let first = format!("move roma y={}mm", roma_y.round());
        let mut transcript = String::new();
        let all: Vec<(String, f64)> = std::iter::once((first, 1.0)).chain(requests).collect();
        for (i, (request, when)) in all.iter().cloned().enumerate() {
            let before = engine.makespan();
            let now = when * before;
            let _ = write!(transcript, "  plan_at({request:?}, {now:?}) -> ");
            match engine.plan_at(&request, now) {
                Ok(plan) => {
                    transcript.push_str("ok\n");
                    let violations = check(&report_json(&plan));
                    let list: Vec<String> = violations.iter().map(|v| format!("  {v}")).collect();
                    prop_assert!(violations.is_empty(), "{transcript}the plan breaks:\n{}", list.join("\n"));
                    engine.commit(&plan).expect("commit of a fresh plan");
                }
                Err(e) => {
                    let _ = writeln!(transcript, "error: {e}");
                    prop_assert!(i > 0, "{transcript}the free first move failed");
                    prop_assert!(!e.to_string().is_empty());
                    prop_assert_eq!(engine.makespan(), before, "{}a failed plan changed the timeline", transcript);
                }
            }
        }
        let mut live_config = Config::default();
        live_config.budget.max_expansions = 20_000;
        run_live(gantry_geometry::default_scene(), live_config, &all, (pause_at, 0.5));
    }
}

/// Regression of a case the property test found (seed 61): arm1's channel goes to x = 300 and down to
/// z = 0; arm0 is then sent to x = 268 "at 0 s", which pushes arm1 to x ≥ 372. The push may only start
/// once arm1/1's statement has ended (its x must still be 300 then).
#[test]
fn random_case_push_waits_for_the_whole_statement() {
    let arm = |half_width, clearance, v_max, a_max, channel| Arm {
        half_width,
        clearance,
        v_max,
        a_max,
        channel,
    };
    let case: Case = (
        vec![
            arm(50.0, 0.5, 638.0, 2315.0, None),
            arm(53.0, 0.5, 631.0, 731.0, Some((97.0, 0.0, 316.0, 1748.0))),
        ],
        vec![
            [461.0, 117.0, 99.0, 301.0, 82.0],
            [336.0, 108.0, 123.0, 277.0, 86.0],
        ],
        vec![
            (Req::ChannelXz(1, 0.0, 0.0), 1.0),
            (Req::ChannelYz(0, 0.3247519918845205, 0.0), 0.0),
        ],
        10.0,
        0.5,
    );
    if let Err(why) = run_case(&case) {
        panic!("{why}");
    }
}
