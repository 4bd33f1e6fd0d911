//! Named scenarios of issue 7: the engine plans, the independent checker judges the trajectory report.
//!
//! Each scenario also asserts the one geometric fact that makes it that scenario (the idle arm really was
//! pushed far enough, the channel really rose above the rack, every pushed channel really cleared the
//! one before it), computed here from the scene's numbers, not taken from the engine's output.
//! Scenes are the default EVO 150 deck (`crates/geometry/scenes/evo150.toml`) or small TOML scenes
//! written inline.

use gantry_engine::{plan_script, Config, EngineError, Plan};
use gantry_geometry::{default_scene, load_scene_str, Scene};
use serde_json::Value;

use crate::checker::{assert_valid, check, position, track_extremes};
use crate::twin::Twin;

/// The plan's report as JSON, the way another program would read it.
pub fn report_json(plan: &Plan) -> Value {
    serde_json::to_value(plan.report()).expect("a report serialises to JSON")
}

fn scene(toml: &str) -> Scene {
    load_scene_str(toml, "inline.toml").unwrap_or_else(|e| panic!("test scene is invalid: {e}"))
}

/// The planning engine of a scenario; what it commits is also run live when the test ends
/// ([`Twin`]).
fn engine(scene: Scene) -> Twin {
    Twin::new(scene)
}

/// Plans `request`, checks its report, commits it and returns the report.
#[track_caller]
fn plan_commit(engine: &Twin, request: &str) -> (Plan, Value) {
    let plan = engine
        .plan(request)
        .unwrap_or_else(|e| panic!("`{request}` should be planned: {e}"));
    let report = report_json(&plan);
    assert_valid(&report);
    engine.commit(&plan).expect("commit of a fresh plan");
    (plan, report)
}

/// Runs `(request, arrival)` pairs with `plan_at`, checking and committing each plan.
#[track_caller]
fn run_script(e: &Twin, script: &[(&str, f64)]) {
    for &(request, now) in script {
        let plan = e
            .plan_at(request, now)
            .unwrap_or_else(|err| panic!("`{request}` at {now} s should be planned: {err}"));
        assert_valid(&report_json(&plan));
        e.commit(&plan).unwrap();
    }
}

fn end_position(report: &Value, id: &str, axis: &str) -> f64 {
    let makespan = report["makespan"].as_f64().unwrap();
    position(report, id, axis, makespan).unwrap_or_else(|| panic!("no body `{id}` in the report"))
}

#[track_caller]
fn assert_unreachable(result: Result<Plan, EngineError>, blocker: &str) {
    match result {
        Ok(plan) => {
            let violations: Vec<String> = check(&report_json(&plan))
                .iter()
                .map(|v| format!("  {v}"))
                .collect();
            panic!(
                "expected an unreachable-target error naming `{blocker}`, got a plan of {} s \
                 that breaks {} rule(s):\n{}",
                plan.makespan(),
                violations.len(),
                violations.join("\n")
            )
        }
        Err(e) => {
            let text = e.to_string();
            assert!(
                text.contains(blocker),
                "the reason should name `{blocker}`: {text}"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------------
// An arm passing an idle arm on the same rail

/// liha to x = 900 on the default deck: roma (x 1000, left half width 72.1 + clearance 2) stands in its
/// way and must be pushed to x ≥ 900 + 72.1 + 2 + 2 + 72.1 = 1048.2, which in turn pushes mca96 (left
/// half width 85 + clearance 2, roma's right half width 65) to x ≥ 1048.2 + 65 + 2 + 2 + 85 = 1202.2.
#[test]
fn arm_passing_idle_arm_pushes_it_aside_default_deck() {
    let e = engine(default_scene());
    let (plan, report) = plan_commit(&e, "move liha x=900mm");
    assert!((end_position(&report, "liha", "x") - 900.0).abs() < 1e-6);
    let roma = end_position(&report, "roma", "x");
    let mca = end_position(&report, "mca96", "x");
    assert!(
        roma >= 1048.2 - 1e-6,
        "roma ends at x = {roma}, must clear liha at 900 (≥ 1048.2)"
    );
    assert!(
        mca >= 1202.2 - 1e-6,
        "mca96 ends at x = {mca}, must clear roma (≥ 1202.2)"
    );
    assert!(
        plan.moves()[0].pushed.iter().any(|p| p == "roma"),
        "roma should be listed as pushed: {:?}",
        plan.moves()[0].pushed
    );
}

const TWO_ARMS: &str = r#"
name = "two arms, one rail"
deck = { min = [0.0, 0.0, 0.0], max = [1000.0, 400.0, 400.0] }

[[device]]
id = "left"
mount = [0.0, 0.0, 300.0]
box = { min = [-50.0, 0.0, 0.0], max = [50.0, 400.0, 60.0] }
clearance = 1.0
axes.x = { range = [60.0, 800.0], v_max = 800.0, a_max = 2000.0 }
home = { x = 100.0 }

[[device]]
id = "left/1"
parent = "left"
mount = [0.0, 0.0, -300.0]
box = { min = [-5.0, -5.0, 0.0], max = [5.0, 5.0, 100.0] }
axes.y = { range = [20.0, 380.0], v_max = 300.0, a_max = 1500.0 }
axes.z = { range = [0.0, 190.0], v_max = 300.0, a_max = 1500.0 }
home = { y = 200.0, z = 190.0 }

[[device]]
id = "right"
mount = [0.0, 0.0, 300.0]
box = { min = [-40.0, 0.0, 0.0], max = [40.0, 400.0, 60.0] }
clearance = 1.0
axes.x = { range = [200.0, 950.0], v_max = 600.0, a_max = 1500.0 }
home = { x = 500.0 }

[[device]]
id = "right/1"
parent = "right"
mount = [0.0, 200.0, -300.0]
box = { min = [-5.0, -5.0, 0.0], max = [5.0, 5.0, 100.0] }
axes.z = { range = [0.0, 190.0], v_max = 200.0, a_max = 1000.0 }
home = { z = 190.0 }
"#;

/// `left` to x = 700: `right` (at 500) must move to x ≥ 700 + 50 + 1 + 1 + 40 = 792, its channel with it.
#[test]
fn arm_passing_idle_arm_pushes_it_aside_small_rail() {
    let e = engine(scene(TWO_ARMS));
    let (_, report) = plan_commit(&e, "move left x=700mm");
    let right = end_position(&report, "right", "x");
    assert!(
        right >= 792.0 - 1e-6,
        "right ends at x = {right}, must clear left at 700 (≥ 792)"
    );
    assert!((end_position(&report, "right/1", "x") - right).abs() < 1e-6);
}

/// The pushed arm then comes back past its home towards `left`: `left` is pushed back in turn.
#[test]
fn arm_pushed_back_after_being_pushed() {
    let e = engine(scene(TWO_ARMS));
    plan_commit(&e, "move left x=700mm");
    let (_, report) = plan_commit(&e, "move right x=300mm");
    let left = end_position(&report, "left", "x");
    assert!(
        left <= 300.0 - 92.0 + 1e-6,
        "left ends at x = {left}, must clear right at 300 (≤ 208)"
    );
}

/// One arm moved again and again along a free stretch of the rail (nothing in the way): every request is
/// planned after the previous one ends.
#[test]
fn sequential_moves_of_one_arm() {
    let e = engine(default_scene());
    for x in [300.0, 500.0, 200.0, 650.0] {
        let (_, report) = plan_commit(&e, &format!("move liha x={x}mm"));
        assert!((end_position(&report, "liha", "x") - x).abs() < 1e-6);
    }
}

/// A channel moved after its arm: the second request starts when the first ends.
#[test]
fn channel_moves_after_its_arm() {
    let e = engine(default_scene());
    plan_commit(&e, "move liha x=700mm");
    let (_, report) = plan_commit(&e, "move liha/3 y=200mm z=120mm");
    assert!((end_position(&report, "liha/3", "z") - 120.0).abs() < 1e-6);
    plan_commit(&e, "move liha x=600mm");
}

/// Three arms in one group start together and move at the same time (roma towards liha, mca96 on y).
#[test]
fn parallel_arms_move_at_the_same_time() {
    let e = engine(default_scene());
    let (plan, report) = plan_commit(
        &e,
        "move liha x=400mm; move roma x=700mm; move mca96 y=100mm",
    );
    let moves = plan.moves();
    assert_eq!(moves.len(), 3);
    for m in moves {
        assert_eq!(
            m.record.start, 0.0,
            "{} should start at once",
            m.record.request
        );
    }
    assert!((end_position(&report, "roma", "x") - 700.0).abs() < 1e-6);
}

/// A request arriving while another arm moves is planned against the present state: roma's y move at
/// t = 0.3 s while liha is still travelling to x = 600.
#[test]
fn request_planned_while_another_arm_moves() {
    let e = engine(default_scene());
    plan_commit(&e, "move liha x=600mm");
    let liha_end = e.makespan();
    assert!(liha_end > 0.3, "liha's move takes {liha_end} s");
    let plan = e
        .plan_at("move roma y=500mm", 0.3)
        .expect("roma's y is free");
    let report = report_json(&plan);
    assert_valid(&report);
    let start = plan.moves()[0].record.start;
    assert!(
        (0.3..liha_end).contains(&start),
        "roma starts at {start}, while liha still moves"
    );
}

/// Thesis §16.2.2 reliability: equal requests in an equal state give equal plans, bit for bit.
#[test]
fn equal_requests_give_equal_reports() {
    let requests = [
        "move liha x=600mm",
        "move roma y=300mm; move liha/2 z=120mm",
    ];
    let run = || {
        let e = engine(default_scene());
        requests
            .iter()
            .map(|r| serde_json::to_string(&plan_commit(&e, r).1).unwrap())
            .collect::<Vec<_>>()
    };
    assert_eq!(run(), run());
}

/// `left` is travelling to x = 400 when `right` (at 500) is sent to x = 420, into the space `left` is
/// moving into: `right` must not drive into it; once `left` has arrived it is pushed back to
/// x ≤ 420 − 40 − 1 − 1 − 50 = 328.
#[test]
fn arm_sent_into_the_path_of_a_moving_arm() {
    right_sent_into_left_travelling_to_400("move left x=400mm");
}

/// The same, but `left` travels because its channel was addressed (x and z together).
#[test]
fn arm_sent_into_the_path_of_an_arm_moved_by_its_channel() {
    right_sent_into_left_travelling_to_400("move left/1 x=400mm z=110mm");
}

/// `first` sends `left` to x = 400; `right` is sent to x = 420 at 0.1 s: the plan is sound and
/// `left` ends at x ≤ 328.
#[track_caller]
fn right_sent_into_left_travelling_to_400(first: &str) {
    let e = engine(scene(TWO_ARMS));
    plan_commit(&e, first);
    let plan = e
        .plan_at("move right x=420mm", 0.1)
        .unwrap_or_else(|err| panic!("`move right x=420mm` at 0.1 s should be planned: {err}"));
    let report = report_json(&plan);
    assert_valid(&report);
    let left = end_position(&report, "left", "x");
    assert!(
        left <= 328.0 + 1e-6,
        "left ends at x = {left}, must clear right at 420 (≤ 328)"
    );
}

/// Requests queued while earlier ones still run: `left` goes out and back, its channel is sent to
/// x = 480 while the first move still runs, and `right` is sent into the stretch the channel's arm will
/// occupy before that move has started. `right` must wait for or push `left`, never drive into it.
#[test]
fn arm_sent_where_a_queued_move_will_go() {
    let e = engine(scene(TWO_ARMS));
    run_script(
        &e,
        &[
            ("move left x=200mm", 0.0),
            ("move left x=100mm", 0.5),
            ("move left/1 x=480mm z=110mm", 0.07),
            ("move right x=500mm", 0.14),
        ],
    );
}

/// Found by the default-deck property test (seed 3): mca96 pushes roma far left, then heads back right
/// while roma is sent to x = 781 in a group with liha, arriving before mca96 has gone. roma must wait
/// for or follow mca96, never run into it.
#[test]
fn arm_planned_against_a_returning_neighbour_default_deck() {
    let e = engine(default_scene());
    run_script(
        &e,
        &[
            ("move roma y=236mm", 0.0),
            ("move mca96 x=581mm y=328mm", 0.30983866769659335),
            (
                "move mca96 x=1055mm y=40mm; move mca96/1 z=140mm",
                2.8137929224328992,
            ),
            ("move roma x=781mm y=169mm; move liha x=100mm", 0.0),
        ],
    );
    let report = serde_json::to_value(e.report()).unwrap();
    assert!((end_position(&report, "roma", "x") - 781.0).abs() < 1e-6);
    assert!((end_position(&report, "mca96", "x") - 1055.0).abs() < 1e-6);
}

/// A request whose target is where the device already is (roma's home y is 200): nothing moves, the
/// makespan is 0, and the report still has a segment on every axis of every body.
#[test]
fn request_that_moves_nothing() {
    let e = engine(default_scene());
    let (_, report) = plan_commit(&e, "move roma y=200mm");
    assert_eq!(report["makespan"].as_f64(), Some(0.0));
}

/// A channel lowered in the same group as its arm's long x move (found by the default-deck property
/// test, seed 18): liha crosses the deck to x = 895 while liha/1 goes down to z = 40 at y = 63. At
/// x = 895 that puts the channel inside the carrier `mp4pos_g29` (x 789..938, y 16..396, top 62.7), and
/// on the way it would cut through the DiTi waste (top 130) and the plate carriers: the engine must
/// refuse (or find a motion that stays clear, which here does not exist), never plan the collision.
#[test]
fn channel_lowered_while_its_arm_crosses_the_deck() {
    let e = engine(default_scene());
    run_script(
        &e,
        &[
            ("move roma y=100mm", 0.0),
            (
                "move mca96 x=739mm y=40mm; move liha x=100mm",
                0.5163977794943222,
            ),
            ("move liha/1 x=190mm y=63mm", 2.644558553428025),
        ],
    );
    let request = "move liha x=895mm; move liha/1 y=63mm z=40mm";
    assert_unreachable(e.plan_at(request, 4.4973109543804055), "mp4pos_g29");
}

/// Found by the default-deck property test (seed 24): liha and roma move left together, then mca96 is
/// sent to x = 633 from t = 0 while roma and its gripper are still on their way; mca96 must not clip
/// them (it did, by 0.5 mm).
#[test]
fn arm_sent_after_a_neighbour_that_is_still_moving_default_deck() {
    let e = engine(default_scene());
    run_script(
        &e,
        &[
            ("move roma y=433mm", 0.0),
            (
                "move liha x=305mm; move roma x=366mm y=380mm",
                0.7993333333333333,
            ),
            ("move mca96 x=633mm y=266mm", 0.0),
        ],
    );
}

/// Found by the default-deck property test (seed 25): one group moves liha/1 out to x = 756 and back
/// to x = 100; then mca96 is sent to x = 898. Two statements for the same device in one group run one
/// after the other, and nothing may drive into liha on its way out (mca96 and roma did, by 145 mm).
#[test]
fn same_device_twice_in_one_group_default_deck() {
    let e = engine(default_scene());
    run_script(
        &e,
        &[
            ("move roma y=100mm", 0.0),
            (
                "move liha/1 x=756mm y=63mm; move liha/1 x=100mm y=63mm",
                0.5163977794943222,
            ),
            ("move mca96 x=898mm y=40mm", 0.0),
        ],
    );
}

/// Soak seed 1, case 1067: a group of two statements for one gripper whose targets conflict on y,
/// the first also moving x (`move arm0/g/1 y=300mm x=52.5mm; move arm0/g/1 y=540mm`). y is owned
/// by the gripper's parent `arm0/g` and x by the arm, and y stood at 300 already: the second
/// statement waited only for its driver `arm0/g`, which the first did not move, so it moved y to
/// 540 while the first's x still ran, and the first ended with y at 540. Here (the case's deck, x
/// from 347.5) the second starts when the first has ended, and each target holds at its
/// statement's end (also the checker's target rule, in `plan_commit`).
#[test]
fn same_device_twice_in_one_group_with_conflicting_targets_runs_in_order() {
    let e = engine(scene(
        r#"
name = "soak case 1067"
deck = { min = [0.0, 0.0, 0.0], max = [400.0, 600.0, 500.0] }

[[device]]
id = "arm0"
mount = [0.0, 0.0, 420.0]
box = { min = [-51.0, 0.0, 0.0], max = [51.0, 600.0, 40.0] }
clearance = 0.5
axes.x = { range = [52.5, 347.5], v_max = 713.0, a_max = 1028.0 }
home = { x = 200.0 }

[[device]]
id = "arm0/g"
parent = "arm0"
mount = [0.0, 0.0, -40.0]
box = { min = [-30.0, -30.0, 0.0], max = [30.0, 30.0, 40.0] }
axes.y = { range = [60.0, 540.0], v_max = 580.0, a_max = 1377.0 }
home = { y = 300.0 }

[[device]]
id = "arm0/g/1"
parent = "arm0/g"
mount = [0.0, 0.0, -380.0]
box = { min = [-15.0, -45.0, 0.0], max = [15.0, 45.0, 180.0] }
clearance = 0.5
gripper = true
axes.z = { range = [0.0, 200.0], v_max = 580.0, a_max = 1377.0 }
home = { z = 200.0 }
"#,
    ));
    plan_commit(&e, "move arm0 x=347.5mm");
    let (plan, report) = plan_commit(&e, "move arm0/g/1 y=300mm x=52.5mm; move arm0/g/1 y=540mm");
    let records: Vec<_> = plan.moves().iter().map(|s| s.record.clone()).collect();
    assert_eq!(records.len(), 2, "{records:?}");
    assert!(
        records[1].start >= records[0].end - 1e-9,
        "the second starts at {} before the first ends at {}",
        records[1].start,
        records[0].end
    );
    let at = |axis: &str, t: f64| position(&report, "arm0/g/1", axis, t).expect("arm0/g/1");
    assert!((at("y", records[0].end) - 300.0).abs() < 1e-6);
    assert!((at("x", records[0].end) - 52.5).abs() < 1e-6);
    assert!((at("y", records[1].end) - 540.0).abs() < 1e-6);
}

/// Found by the default-deck property test (seed 67): a group lowers roma's gripper to z = 120 and then
/// sends roma to x = 854, y = 315, over the tall DiTi rack `tips200sbs_1` (top 136.7). The second
/// statement must be planned with the gripper where the first leaves it: the target puts the gripper
/// into that rack, so the group is unreachable (the engine planned it through the rack).
#[test]
fn gripper_lowered_then_its_arm_moved_in_one_group() {
    let e = engine(default_scene());
    run_script(&e, &[("move roma y=100mm", 0.0)]);
    let group = "move roma/1 z=120mm; move roma x=854mm y=315mm";
    assert_unreachable(e.plan_at(group, 0.5163977794943222), "tips200sbs_1");
}

/// Found by the default-deck property test (seed 25): a request that finds its device already at the
/// target arrives after the device stopped (at 0.8 s; mca96/1 stops at about 0.51 s while liha travels
/// on), then another request for the same device arrives "at 0 s". Requests for one device run in
/// order, so the last one starts no earlier than the do-nothing one, and each move's device is at its
/// target at the move's end.
#[test]
fn late_do_nothing_request_then_another_for_the_same_device() {
    let e = engine(default_scene());
    run_script(
        &e,
        &[
            ("move liha x=800mm; move mca96/1 z=209mm", 0.0),
            ("move mca96/1 z=209mm", 0.8),
            ("move mca96/1 z=140mm", 0.0),
        ],
    );
}

/// A do-nothing request arriving after everything has stopped: its move record may not end after the
/// report's makespan (the report would claim a statement ends where it describes no motion).
#[test]
fn do_nothing_request_after_everything_stopped() {
    let e = engine(default_scene());
    run_script(
        &e,
        &[("move mca96/1 z=209mm", 0.0), ("move mca96/1 z=209mm", 1.2)],
    );
}

/// Found by the default-deck property test (seed 97): one group whose statements both drive liha's x
/// (liha/8 to x = 526 and liha to x = 670). Refusing the group is fine; a plan must reach each target
/// at its statement's end (the engine's record of the first ended with liha at x = 567.6, on its way
/// to 670).
#[test]
fn group_of_statements_driving_the_same_axis() {
    let e = engine(default_scene());
    run_script(&e, &[("move liha/8 y=-0.9mm z=104mm", 0.0)]);
    if let Ok(plan) = e.plan("move liha/8 x=526mm y=-0.9mm; move liha x=670mm") {
        assert_valid(&report_json(&plan));
    }
}

// ---------------------------------------------------------------------------------------------------
// A channel rising over a tall tip rack

/// The default deck: liha/1 goes down to z = 50 in the gap at x = 175 (between the 100 ml troughs,
/// x ≤ 162, and the DiTi carrier, x ≥ 188), then to x = 334.6 in the gap between the 200 µl DiTi rack
/// `tips200_1` (x ≤ 328.3, top z = 104.5) and the 1000 µl racks (x ≥ 341), again at z = 50. On the way it
/// must lift its tip above 104.5.
#[test]
fn channel_rises_over_tall_tip_rack_default_deck() {
    let e = engine(default_scene());
    plan_commit(&e, "move liha/1 x=175mm z=50mm");
    let before = e.makespan();
    let (_, report) = plan_commit(&e, "move liha/1 x=334.6mm z=50mm");
    let (_, top) = track_extremes(
        &report,
        "liha/1",
        "z",
        before,
        report["makespan"].as_f64().unwrap(),
    )
    .expect("liha/1 in the report");
    assert!(
        top >= 104.5 - 1e-6,
        "liha/1 rose only to z = {top}, the rack top is 104.5"
    );
    assert!((end_position(&report, "liha/1", "z") - 50.0).abs() < 1e-6);
}

const TALL_RACK: &str = r#"
name = "one channel, one tall rack"
deck = { min = [0.0, 0.0, 0.0], max = [1000.0, 400.0, 400.0] }

[[object]]
id = "tall_rack"          # spans the whole depth: no way around it in y
min = [400.0, 0.0, 0.0]
max = [520.0, 400.0, 150.0]

[[device]]
id = "arm"
mount = [0.0, 0.0, 300.0]
box = { min = [-30.0, 0.0, 0.0], max = [30.0, 400.0, 60.0] }
clearance = 1.0
axes.x = { range = [40.0, 960.0], v_max = 800.0, a_max = 2000.0 }
home = { x = 100.0 }

[[device]]
id = "arm/1"
parent = "arm"
mount = [0.0, 0.0, -300.0]
box = { min = [-5.0, -5.0, 0.0], max = [5.0, 5.0, 100.0] }
clearance = 0.5
axes.y = { range = [20.0, 380.0], v_max = 300.0, a_max = 1500.0 }
axes.z = { range = [0.0, 190.0], v_max = 300.0, a_max = 1500.0 }
home = { y = 200.0, z = 20.0 }
"#;

/// The channel starts low (z = 20) left of a rack 150 mm tall spanning the whole depth and is sent to
/// x = 800 at the same height: its tip (with 0.5 mm clearance) must rise above 150.5 and come back.
#[test]
fn channel_rises_over_tall_tip_rack_small_scene() {
    let e = engine(scene(TALL_RACK));
    let (_, report) = plan_commit(&e, "move arm/1 x=800mm");
    let end = report["makespan"].as_f64().unwrap();
    let (_, top) = track_extremes(&report, "arm/1", "z", 0.0, end).unwrap();
    assert!(
        top >= 150.5 - 1e-6,
        "arm/1 rose only to z = {top}, rack top 150 + clearance 0.5"
    );
    assert!(
        (end_position(&report, "arm/1", "z") - 20.0).abs() < 1e-6,
        "back at z = 20"
    );
    assert!((end_position(&report, "arm/1", "x") - 800.0).abs() < 1e-6);
}

// ---------------------------------------------------------------------------------------------------
// A fast arm following a slow one

const SLOW_FAST: &str = r#"
name = "slow arm ahead of a fast one"
deck = { min = [0.0, 0.0, 0.0], max = [1000.0, 400.0, 400.0] }

[[device]]
id = "fast"
mount = [0.0, 0.0, 300.0]
box = { min = [-50.0, 0.0, 0.0], max = [50.0, 400.0, 60.0] }
clearance = 1.0
axes.x = { range = [60.0, 800.0], v_max = 1000.0, a_max = 3000.0 }
home = { x = 200.0 }

[[device]]
id = "slow"
mount = [0.0, 0.0, 300.0]
box = { min = [-50.0, 0.0, 0.0], max = [50.0, 400.0, 60.0] }
clearance = 1.0
axes.x = { range = [300.0, 940.0], v_max = 100.0, a_max = 500.0 }
home = { x = 400.0 }
"#;

/// `slow` moves 400 → 900 at 100 mm/s (committed first); `fast` is then sent to 750 and must stay behind
/// it all the way (its right face may reach 801 only once `slow`'s left face has passed it).
#[test]
fn fast_arm_follows_slow_arm() {
    let e = engine(scene(SLOW_FAST));
    plan_commit(&e, "move slow x=900mm");
    let slow_end = e.makespan();
    let (_, report) = plan_commit(&e, "move fast x=750mm");
    assert!((end_position(&report, "fast", "x") - 750.0).abs() < 1e-6);
    assert!(
        (end_position(&report, "slow", "x") - 900.0).abs() < 1e-6,
        "slow's committed move kept"
    );
    // slow needs at least 500 / 100 = 5 s; fast could do 550 mm in well under a second if it did not
    // have to follow.
    assert!(
        slow_end >= 5.0,
        "slow's move takes {slow_end} s, expected ≥ 5"
    );
}

/// The same two arms in one group: both statements start together and are planned one after another.
#[test]
fn fast_arm_follows_slow_arm_in_one_group() {
    let e = engine(scene(SLOW_FAST));
    let (_, report) = plan_commit(&e, "move slow x=900mm; move fast x=750mm");
    assert!((end_position(&report, "fast", "x") - 750.0).abs() < 1e-6);
    assert!((end_position(&report, "slow", "x") - 900.0).abs() < 1e-6);
}

/// The same through `plan_script`: the fast arm's request arrives while the slow arm is moving.
#[test]
fn fast_arm_follows_slow_arm_script() {
    let report = plan_script(
        scene(SLOW_FAST),
        Config::default(),
        &[
            "move slow x=900mm",
            "move fast x=750mm",
            "wait",
            "move fast x=100mm",
        ],
    )
    .expect("script plans");
    let report = serde_json::to_value(report).unwrap();
    assert_valid(&report);
    assert!((end_position(&report, "fast", "x") - 100.0).abs() < 1e-6);
}

// ---------------------------------------------------------------------------------------------------
// Channels pushed along a shared beam

/// liha/1 (rear-most, y = 336.19) to y = 150 on the default deck: every other channel (9 mm wide, no
/// clearance, at 9 mm spacing) is in the way and must end at y ≤ 150 − 9·(k − 1) for liha/k.
#[test]
fn channels_pushed_along_shared_beam() {
    let e = engine(default_scene());
    let (plan, report) = plan_commit(&e, "move liha/1 y=150mm");
    assert!((end_position(&report, "liha/1", "y") - 150.0).abs() < 1e-6);
    for k in 2..=8 {
        let id = format!("liha/{k}");
        let y = end_position(&report, &id, "y");
        let limit = 150.0 - 9.0 * (k - 1) as f64;
        assert!(y <= limit + 1e-6, "{id} ends at y = {y}, must be ≤ {limit}");
    }
    assert!(
        plan.moves()[0].pushed.iter().any(|p| p == "liha/2"),
        "{:?}",
        plan.moves()[0].pushed
    );
}

/// liha/4 to y = 319.5, the top of its range: liha/1..3 are pushed up to exactly the tops of theirs
/// (346.5, 337.5, 328.5), where they border at 9 mm spacing.
#[test]
fn channels_pushed_to_the_end_of_their_ranges() {
    let e = engine(default_scene());
    let (_, report) = plan_commit(&e, "move liha/4 y=319.5mm");
    for (id, top) in [("liha/1", 346.5), ("liha/2", 337.5), ("liha/3", 328.5)] {
        let y = end_position(&report, id, "y");
        assert!(
            (y - top).abs() < 1e-6,
            "{id} ends at y = {y}, expected {top}"
        );
    }
}

/// liha at x = 700, liha/8 lowered to z = 100 at y = 20 (nothing below it there), then liha/1 to the
/// bottom of its range, y = 62.1: every channel is pushed to the bottom of its own range, liha/8 (still
/// lowered) to y = −0.9.
#[test]
fn channels_pushed_to_the_bottom_of_their_ranges_with_one_lowered() {
    let e = engine(default_scene());
    plan_commit(&e, "move liha x=700mm");
    plan_commit(&e, "move liha/8 y=20mm z=100mm");
    let (_, report) = plan_commit(&e, "move liha/1 y=62.1mm");
    for k in 2..=8 {
        let id = format!("liha/{k}");
        let y = end_position(&report, &id, "y");
        let bottom = 62.1 - 9.0 * (k - 1) as f64;
        assert!(
            (y - bottom).abs() < 1e-6,
            "{id} ends at y = {y}, expected {bottom}"
        );
    }
    assert!(
        (end_position(&report, "liha/8", "z") - 100.0).abs() < 1e-6,
        "liha/8 stays lowered"
    );
}

// ---------------------------------------------------------------------------------------------------
// Unreachable targets

/// liha/1's tip at z = 50 inside the 200 µl DiTi rack `tips200_1` (x 201.3..328.3, y 265.7..354.2,
/// z 4.5..104.5): no plan, and the reason names the rack.
#[test]
fn unreachable_target_inside_a_rack() {
    let e = engine(default_scene());
    assert_unreachable(e.plan("move liha/1 x=265mm y=300mm z=50mm"), "tips200_1");
    // Nothing was committed: the engine is still at home with nothing to do.
    assert_eq!(e.makespan(), 0.0);
}

const BLOCKED_RAIL: &str = r#"
name = "a neighbour that cannot give way"
deck = { min = [0.0, 0.0, 0.0], max = [1000.0, 400.0, 400.0] }

[[device]]
id = "mover"
mount = [0.0, 0.0, 300.0]
box = { min = [-50.0, 0.0, 0.0], max = [50.0, 400.0, 60.0] }
axes.x = { range = [60.0, 500.0], v_max = 800.0, a_max = 2000.0 }
home = { x = 100.0 }

[[device]]
id = "stuck"
mount = [0.0, 0.0, 300.0]
box = { min = [-50.0, 0.0, 0.0], max = [50.0, 400.0, 60.0] }
axes.x = { range = [440.0, 480.0], v_max = 800.0, a_max = 2000.0 }
home = { x = 460.0 }
"#;

/// `mover` to x = 420 needs `stuck` at x ≥ 520, beyond its range end 480: unreachable, naming `stuck`.
#[test]
fn unreachable_target_behind_a_blocker_at_its_range_end() {
    let e = engine(scene(BLOCKED_RAIL));
    assert_unreachable(e.plan("move mover x=420mm"), "stuck");
    // Up to where `stuck` can give way (x = 480 → mover ≤ 380) it is reachable.
    plan_commit(&e, "move mover x=380mm");
}

/// A channel sent into the floor region of a rack that spans the whole depth, from above it.
#[test]
fn unreachable_target_under_a_rack_top() {
    let e = engine(scene(TALL_RACK));
    assert_unreachable(e.plan("move arm/1 x=460mm z=100mm"), "tall_rack");
}

/// Requests the language rejects (a target outside the reach, an unknown device) are errors too.
#[test]
fn invalid_requests_are_errors() {
    let e = engine(default_scene());
    assert!(
        e.plan("move roma x=100mm").is_err(),
        "roma cannot reach x = 100"
    );
    let err = e.plan("move lihaa x=300mm").unwrap_err().to_string();
    assert!(err.contains("lihaa"), "{err}");
}

/// Issue 14 item 5: a group's makespan does not depend on the order its statements were written in.
/// The issue's `move liha x=700mm; move roma x=1000mm` plans alike in both orders from the home
/// state by now; `move roma x=1050mm; move mca96 x=800mm` did not: planned as written, the statement
/// planned first is fitted first and the other waits or evades around it (2.50 s one way, 4.02 s the
/// other, found by scanning pairs of arm moves from home; 1.39 s and 2.07 s since pushes end twice
/// the row's largest drift budget apart, so that the mover brakes into its target while the pushed
/// arm still moves). Now both orders plan the faster one, which is the lower of the two
/// written-order plans (each computed with `GroupOrder::AsWritten`).
#[test]
fn group_makespan_does_not_depend_on_the_written_order() {
    use gantry_engine::{Engine, GroupOrder};
    let one = "move roma x=1050mm; move mca96 x=800mm";
    let other = "move mca96 x=800mm; move roma x=1050mm";
    let as_written = |request: &str| {
        let cfg = Config {
            group_order: GroupOrder::AsWritten,
            ..Config::default()
        };
        let e = Engine::new(default_scene(), cfg).unwrap();
        let plan = e.plan(request).unwrap();
        assert_valid(&report_json(&plan));
        plan.makespan()
    };
    let (written_one, written_other) = (as_written(one), as_written(other));
    // The premise: the written order matters, by far more than rounding, so that both orders
    // planning the faster one is the order search's doing. It was "by more than 1 s" while the
    // orders took 2.50 and 4.02 s; the faster pushes brought both down (1.39 and 2.07 s), and half
    // a second still leaves the orders apart by a third of the faster plan.
    assert!(
        (written_one - written_other).abs() > 0.5,
        "the written orders differ: {written_one} s vs {written_other} s"
    );
    let best = written_one.min(written_other);
    for request in [one, other] {
        let e = engine(default_scene());
        let (plan, _) = plan_commit(&e, request);
        assert!(
            (plan.makespan() - best).abs() < 1e-9,
            "`{request}`: {} s, the faster order takes {best} s",
            plan.makespan()
        );
        // The moves are reported in the written order, whatever order planned them.
        let devices: Vec<&str> = plan
            .moves()
            .iter()
            .map(|m| m.record.device.as_str())
            .collect();
        let written: Vec<&str> = request
            .split(';')
            .map(|s| s.split_whitespace().nth(1).unwrap())
            .collect();
        assert_eq!(devices, written, "`{request}`");
    }
}

/// Three statements: the order search tries all six orders; the plan is never slower than the
/// written order and does not depend on which of the six was written.
#[test]
fn three_statement_groups_plan_alike_in_every_written_order() {
    use gantry_engine::{Engine, GroupOrder};
    let parts = [
        "move liha x=600mm",
        "move roma x=1050mm",
        "move mca96 x=800mm",
    ];
    let orders = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];
    let text = |o: &[usize; 3]| o.map(|k| parts[k]).join("; ");
    let mut written = Vec::new();
    for o in &orders {
        let cfg = Config {
            group_order: GroupOrder::AsWritten,
            ..Config::default()
        };
        let e = Engine::new(default_scene(), cfg).unwrap();
        if let Ok(plan) = e.plan(&text(o)) {
            written.push(plan.makespan());
        }
    }
    let best = written.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(best.is_finite(), "some written order plans");
    for o in &orders {
        let e = engine(default_scene());
        let (plan, _) = plan_commit(&e, &text(o));
        assert!(
            (plan.makespan() - best).abs() < 1e-9,
            "`{}`: {} s, the fastest written order takes {best} s",
            text(o),
            plan.makespan()
        );
    }
}

/// Issue 14 item 2: a channel lowered while its arm still carries it past the tip racks waits for
/// the arm. `move liha x=530mm; move liha/1 z=90mm` was refused as unreachable (the channel would
/// come down onto `tips200_1` while the LiHa passes it); the same target in one statement
/// (`move liha/1 x=530mm z=90mm`) always planned. Now the group plans: the channel ends at z = 90
/// over x = 530 and the checker passes the report (no box inside a rack at any time).
#[test]
fn a_channel_waits_for_its_arm_to_pass_the_racks() {
    let e = engine(default_scene());
    let (plan, report) = plan_commit(&e, "move liha x=530mm; move liha/1 z=90mm");
    close_to(end_position(&report, "liha", "x"), 530.0);
    close_to(end_position(&report, "liha/1", "z"), 90.0);
    // Not slower than the one statement that asks for the same end by more than the settling of
    // one extra stop (the wait's slack and the corner before the last lowering).
    let single = engine(default_scene());
    let (one, _) = plan_commit(&single, "move liha/1 x=530mm z=90mm");
    assert!(
        plan.makespan() <= one.makespan() + 0.05,
        "{} s against {} s in one statement",
        plan.makespan(),
        one.makespan()
    );
}

#[track_caller]
fn close_to(a: f64, b: f64) {
    assert!((a - b).abs() < 1e-6, "{a} != {b}");
}

/// Issue 14 item 3: arms on one x axis whose boxes can never meet (one rides above z = 520, the other
/// below z = 252; see the extents by hand in gantry-resolve's `the_rail_orders_only_arms_whose_boxes_can_meet`)
/// are no rail row: `high` passes over `low` without pushing it. Before, every root owning x was one
/// row and the move was refused: `low` would have had to be pushed ahead to x = 900 + 84 (both half
/// widths 40 and clearances 2), beyond its range end 950.
#[test]
fn arms_that_cannot_meet_pass_each_other_on_the_rail() {
    let e = engine(scene(
        r#"
name = "two heights"
deck = { min = [0.0, 0.0, 0.0], max = [1000.0, 400.0, 800.0] }
[[device]]
id = "high"
mount = [0.0, 0.0, 600.0]
box = { min = [-40.0, 0.0, 0.0], max = [40.0, 400.0, 100.0] }
clearance = 2.0
axes.x = { range = [50.0, 950.0], v_max = 500.0, a_max = 1000.0 }
home = { x = 100.0 }
[[device]]
id = "high/1"
parent = "high"
mount = [0.0, 100.0, -80.0]
box = { min = [-5.0, -5.0, 0.0], max = [5.0, 5.0, 80.0] }
axes.z = { range = [0.0, 20.0], v_max = 100.0, a_max = 1000.0 }
[[device]]
id = "low"
mount = [0.0, 0.0, 100.0]
box = { min = [-40.0, 0.0, 0.0], max = [40.0, 400.0, 150.0] }
clearance = 2.0
axes.x = { range = [50.0, 950.0], v_max = 500.0, a_max = 1000.0 }
home = { x = 500.0 }
"#,
    ));
    let (plan, report) = plan_commit(&e, "move high x=900mm");
    close_to(end_position(&report, "high", "x"), 900.0);
    close_to(end_position(&report, "low", "x"), 500.0);
    assert!(
        plan.moves().iter().all(|m| m.pushed.is_empty()),
        "nothing pushed"
    );
    // 800 mm at v = 500, a = 1000: 800/500 + 500/1000 = 2.1 s, as if `low` were not there.
    assert!(
        (plan.makespan() - 2.1).abs() < 1e-9,
        "{} s",
        plan.makespan()
    );
}

/// `speed=` and `accel=` cap the axes that drive the statement's device (docs/request-language.md;
/// they were parsed and then dropped until 2026-12-17). Expected durations in closed form from the
/// default deck's limits (roma x: 1000 mm/s, 1600 mm/s², home x = 1000; liha x 1000/1600 from
/// 104.5, liha/1 y 350/2400 from 336.19), rest to rest: `d/v + v/a` once cruising, `2√(d/a)` when
/// the cap on acceleration leaves no cruise. Each plan passes the checker, and what is committed
/// runs live at the end as one motion (the twin).
#[test]
fn speed_and_accel_cap_the_statements_axes() {
    let e = engine(default_scene());
    let trapezoid = |d: f64, v: f64, a: f64| {
        if d >= v * v / a {
            d / v + v / a
        } else {
            2.0 * (d / a).sqrt()
        }
    };
    for (request, want) in [
        // 650 mm at 80 mm/s: 8.125 s cruising, 0.05 s more for the two ramps.
        (
            "move roma x=350mm speed=80mm/s",
            trapezoid(650.0, 80.0, 1600.0),
        ),
        // At 100 mm/s² roma never reaches 1000 mm/s over 650 mm: 2·√6.5.
        (
            "move roma x=350mm accel=100mm/s^2",
            trapezoid(650.0, 1000.0, 100.0),
        ),
        // Both axes capped; x (295.5 mm) is the longer leg at 50 mm/s.
        (
            "move liha/1 x=400mm y=200mm speed=50mm/s",
            trapezoid(295.5, 50.0, 1600.0).max(trapezoid(136.19, 50.0, 2400.0)),
        ),
        // A cap above the axis' own limit changes nothing: 650 mm at 1000 mm/s, 1600 mm/s².
        (
            "move roma x=350mm speed=5000mm/s",
            trapezoid(650.0, 1000.0, 1600.0),
        ),
    ] {
        let (_plan, report) = e.plan_checked(request);
        // The statement's own duration: it may start a little late to follow a body it moves
        // aside brake-safely, and that body may arrive later than it.
        let m = &report["moves"][0];
        let got = m["end"].as_f64().expect("its end") - m["start"].as_f64().expect("its start");
        assert!(
            (got - want).abs() < 1e-6,
            "`{request}`: {got} s, the closed form {want} s"
        );
    }
    // A take's steps keep the statement's speed: its approach at 40 mm/s is slower than at roma's own.
    let (slow, _) = e.plan_checked("take roma/1 plate_1 speed=40mm/s");
    let (fast, _) = e.plan_checked("take roma/1 plate_1");
    assert!(
        slow.makespan() > 2.0 * fast.makespan(),
        "take at 40 mm/s: {} s, at the axes' own limits: {} s",
        slow.makespan(),
        fast.makespan()
    );
}
