//! Engine behaviour on the default EVO 150 deck: straight moves, rail pushes, evading over a tip
//! rack, groups, determinism (§16.2.2), stale commits and unreachable targets with reasons.

use gantry_engine::{plan_script, Config, Engine, EngineError, LiveEngine, TrajectoryReport};
use gantry_geometry::default_scene;

fn engine() -> Engine {
    Engine::new(default_scene(), Config::default()).expect("default deck")
}

/// Absolute origin of `id` at time `t` from the report's segments.
fn origin(r: &TrajectoryReport, id: &str, t: f64) -> [f64; 3] {
    let b = r
        .bodies
        .iter()
        .find(|b| b.id == id)
        .expect("body in report");
    ["x", "y", "z"].map(|k| {
        let segs = &b.origin[k];
        let s = segs
            .iter()
            .find(|s| s.t0 <= t && t <= s.t1)
            .unwrap_or(&segs[segs.len() - 1]);
        let tau = t.min(s.t1) - s.t0;
        s.c[0] + tau * (s.c[1] + tau * (s.c[2] + tau * s.c[3]))
    })
}

#[test]
fn straight_move_is_time_optimal() {
    let plan = engine().plan("move liha x=600mm").unwrap();
    let r = plan.report();
    // Trapezoid by hand: d = 495.5 mm, v = 1000, a = 1600: ramps reach v at 0.625 s over 312.5 mm
    // each, 625 > 495.5, so triangular: t = 2 sqrt(d / a).
    let expected = 2.0 * (495.5f64 / 1600.0).sqrt();
    assert!(
        (r.makespan - expected).abs() < 1e-9,
        "{} vs {expected}",
        r.makespan
    );
    assert!((origin(&r, "liha", r.makespan)[0] - 600.0).abs() < 1e-9);
    // The channels ride along.
    assert!((origin(&r, "liha/3", r.makespan)[0] - 600.0).abs() < 1e-9);
}

#[test]
fn an_idle_arm_on_the_rail_is_pushed_aside() {
    let plan = engine().plan("move liha x=900mm").unwrap();
    let r = plan.report();
    assert!(
        plan.moves()[0].pushed.contains(&"roma".to_string()),
        "{:?}",
        plan.moves()
    );
    let liha = origin(&r, "liha", r.makespan)[0];
    let roma = origin(&r, "roma", r.makespan)[0];
    assert!((liha - 900.0).abs() < 1e-9);
    // liha's right half width 72.1 + clearance 2, roma's left 72.1 + clearance 2.
    assert!(roma - liha >= 148.2 - 1e-9, "roma at {roma}");
}

#[test]
fn a_channel_rises_over_a_tip_rack() {
    // Lower channel 1 between the two DiTi carriers, then send it across the 1000 µl rack
    // (top at z = 104.5) to above the plate at x = 500.
    let r = plan_script(
        default_scene(),
        Config::default(),
        &[
            "move liha x=340mm",
            "wait",
            "move liha/1 z=20mm",
            "wait",
            "move liha/1 x=500mm z=80mm",
        ],
    )
    .unwrap();
    let end = r.makespan;
    let p = origin(&r, "liha/1", end);
    assert!(
        (p[0] - 500.0).abs() < 1e-9 && (p[2] - 80.0).abs() < 1e-9,
        "{p:?}"
    );
    // Over the rack the channel stays above its top: its 4 mm cone (z from the origin up 11 mm)
    // wherever the cone's x span [x - 2, x + 2] meets the rack's [351.3, 478.3], its 9 mm box
    // (from 11 mm above the origin) wherever [x - 4.5, x + 4.5] does.
    let start = r.moves[2].start;
    for i in 0..=2000 {
        let t = start + (end - start) * i as f64 / 2000.0;
        let q = origin(&r, "liha/1", t);
        if q[0] > 349.3 + 1e-6 && q[0] < 480.3 - 1e-6 {
            assert!(q[2] >= 104.5 - 1e-6, "cone at t = {t}: {q:?}");
        }
        if q[0] > 346.8 + 1e-6 && q[0] < 482.8 - 1e-6 {
            assert!(q[2] + 11.0 >= 104.5 - 1e-6, "channel at t = {t}: {q:?}");
        }
    }
}

#[test]
fn statements_of_a_group_start_together() {
    let plan = engine()
        .plan("move liha/3 x=300mm z+=-2cm; move roma y=120mm")
        .unwrap();
    let m = plan.moves();
    assert_eq!(m.len(), 2);
    assert_eq!(m[0].record.start, m[1].record.start);
}

#[test]
fn equal_requests_in_equal_states_give_equal_plans() {
    let a = engine()
        .plan("move liha x=900mm; move liha/2 y=200mm")
        .unwrap()
        .report();
    let b = engine()
        .plan("move liha x=900mm; move liha/2 y=200mm")
        .unwrap()
        .report();
    assert_eq!(
        serde_json::to_string(&a).unwrap(),
        serde_json::to_string(&b).unwrap()
    );
}

#[test]
fn later_requests_are_planned_against_committed_motion() {
    let e = engine();
    let first = e.plan("move liha x=700mm").unwrap();
    e.commit(&first).unwrap();
    // A plan made before the commit is stale now.
    let stale = e.plan("move roma y=100mm").unwrap();
    let second = e.plan("move roma y=300mm").unwrap();
    e.commit(&second).unwrap();
    assert!(matches!(
        e.commit(&stale),
        Err(EngineError::StalePlan { .. })
    ));
    // liha's own move was queued at t = 0 and roma (moved aside) is still where the plan put it.
    assert!(e.makespan() >= first.makespan());
}

#[test]
fn targets_inside_objects_are_refused_with_the_object() {
    let err = engine().plan("move liha/1 x=400mm z=50mm").unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("tips1000_1"), "{msg}");
}

#[test]
fn a_higher_priority_idle_arm_is_not_pushed() {
    let e = engine();
    let p = e.plan("move roma y=300mm priority=5").unwrap();
    e.commit(&p).unwrap();
    // roma's last move had priority 5; liha's request with priority 0 may not push it.
    let err = e.plan("move liha x=900mm").unwrap_err().to_string();
    assert!(err.contains("roma") && err.contains("priority"), "{err}");
}

/// Requests submitted through the live path at t = 0 run on the simulated controllers exactly as the
/// same requests planned offline: the report of what ran (from the controllers' logs) and the plan
/// agree on every body's absolute origin at every statement's end.
#[test]
fn submitted_requests_run_as_planned() {
    use gantry_dispatch::VirtualClock;
    let lines = [
        "move liha x=340mm",
        "move liha/1 z=20mm",
        "move liha/1 x=500mm z=80mm",
        "move roma y=300mm",
    ];
    let offline = engine();
    for line in lines {
        offline.plan_and_commit(line, 0.0).unwrap();
    }
    let plan = offline.report();
    let time = VirtualClock::new();
    let live = LiveEngine::simulated(engine(), time.clock()).unwrap();
    let handles: Vec<_> = lines.iter().flat_map(|l| live.submit(l).unwrap()).collect();
    time.run_until_idle();
    for h in &handles {
        h.wait().expect("every move is done");
    }
    let ran = live.executed_report().unwrap();
    assert!((ran.makespan - plan.makespan).abs() < 1e-9);
    let mut instants: Vec<f64> = plan.moves.iter().map(|m| m.end).collect();
    instants.push(0.5 * plan.makespan);
    for t in instants {
        for b in &plan.bodies {
            let (p, r) = (origin(&plan, &b.id, t), origin(&ran, &b.id, t));
            for a in 0..3 {
                assert!(
                    (p[a] - r[a]).abs() < 1e-9,
                    "{} at {t}: plan {p:?}, ran {r:?}",
                    b.id
                );
            }
        }
    }
}

#[test]
fn submit_runs_against_the_present_state() {
    use gantry_dispatch::VirtualClock;
    let time = VirtualClock::new();
    let live = LiveEngine::simulated(engine(), time.clock()).unwrap();
    let first = live.submit("move liha x=600mm").unwrap();
    time.run_until_idle();
    first[0].wait().unwrap();
    // The second request starts from where the first left liha.
    let second = live.submit("move liha x-=100mm").unwrap();
    time.run_until_idle();
    let done = second[0].wait().unwrap();
    assert_eq!(done.device, "liha");
    assert!(
        (done.position[0] - 500.0).abs() < 1e-6,
        "{:?}",
        done.position
    );
}

#[test]
fn an_object_moved_into_a_committed_path_is_reported_and_the_arm_stops() {
    let e = engine();
    e.plan_and_commit("move liha x=600mm", 0.0).unwrap();
    // An outside actor puts a tall box across the channels' path (channels fully raised: tips at
    // z = 171, so a box up to z = 300 at x 400..420 is in the way of every channel).
    let tall = gantry_geometry::Aabb::from_corners([400.0, 0.0, 0.0], [420.0, 400.0, 300.0]);
    let conflicts = e.update_object("plate_1", tall, 0.1).unwrap();
    assert!(!conflicts.is_empty());
    assert!(
        conflicts.iter().all(|c| c.body.starts_with("liha")),
        "{conflicts:?}"
    );
    assert_eq!(conflicts[0].object, "plate_1");
    assert!(conflicts[0]
        .to_string()
        .contains("`plate_1` was changed by an outside actor"));
    // liha holds where it was at t = 0.1: a triangular profile over 495.5 mm at 1600 mm/s²,
    // x(0.1) = 104.5 + 1600 · 0.1² / 2 = 112.5.
    let r = e.report();
    let x = origin(&r, "liha", r.makespan + 1.0)[0];
    assert!((x - 112.5).abs() < 1e-9, "liha stopped at {x}");
    // Later plans see the object: going to x = 600 now needs a way around it or fails with it named.
    match e.plan_at("move liha x=600mm", 0.1) {
        Ok(p) => assert!(p.moves()[0].evasions > 0 || p.moves()[0].waits > 0),
        Err(err) => assert!(err.to_string().contains("plate_1"), "{err}"),
    }
    assert!(e
        .update_object("plat_1", tall, 0.1)
        .unwrap_err()
        .to_string()
        .contains("plate_1"));
}

/// An object put across a running arm's path: the arm brakes and its move is planned again around
/// the new box (or held with the object named) — it never drives into it.
#[test]
fn a_live_object_change_stops_the_arm_and_replans_its_move() {
    use gantry_dispatch::VirtualClock;
    let time = VirtualClock::new();
    let live = LiveEngine::simulated(engine(), time.clock()).unwrap();
    let moves = live.submit("move liha x=600mm").unwrap();
    time.advance_to(0.1);
    let tall = gantry_geometry::Aabb::from_corners([400.0, 0.0, 0.0], [420.0, 400.0, 300.0]);
    let conflicts = live.update_object("plate_1", tall).unwrap();
    assert!(
        conflicts
            .iter()
            .any(|c| c.body == "liha" && c.object == "plate_1"),
        "{conflicts:?}"
    );
    time.run_until_idle();
    live.abort_all("end of test").unwrap();
    let ran = live.executed_report().unwrap();
    // Raised channels have their tips at z = 171 and their boxes reach far above 300, and their y
    // lies inside the box's 0..400: so no channel box (grown by its clearance) may overlap x
    // 400..420 at any sampled instant of what ran while its bottom is below the box's top.
    let steps = 2000;
    for i in 0..=steps {
        let t = ran.makespan * i as f64 / steps as f64;
        for b in ran.bodies.iter().filter(|b| b.id.starts_with("liha/")) {
            let o = origin(&ran, &b.id, t);
            let (lo, hi) = (
                o[0] + b.shape.min[0] - b.clearance,
                o[0] + b.shape.max[0] + b.clearance,
            );
            let bottom = o[2] + b.shape.min[2] - b.clearance;
            if bottom < 300.0 {
                assert!(
                    hi <= 400.0 + 1e-9 || lo >= 420.0 - 1e-9,
                    "{} at t = {t}: x {lo}..{hi}",
                    b.id
                );
            }
        }
    }
    match moves[0].wait() {
        Ok(done) => assert!((done.position[0] - 600.0).abs() < 1e-6),
        Err(e) => assert!(
            e.to_string().contains("plate_1") || e.to_string().contains("end of test"),
            "{e}"
        ),
    }
}

#[test]
fn a_submitted_transfer_runs_on_the_controllers_and_ends_over_the_site() {
    use gantry_dispatch::VirtualClock;
    let time = VirtualClock::new();
    let live = LiveEngine::simulated(engine(), time.clock()).unwrap();
    let moves = live.submit("move plate_1, site_g23_2").unwrap();
    time.run_until_idle();
    let done = moves[0].wait().unwrap();
    // The engine chose the gripper hand; it ends back up at its travel height (the top of its z
    // range, 250) over the site's footprint centre, from the deck file: x (643.5 + 770.5) / 2,
    // y (163.2 + 248.7) / 2 (roma/1 hangs from roma with a zero x, y mount).
    assert_eq!(done.device, "roma/1");
    let want = [707.0, 205.95, 250.0];
    for a in 0..3 {
        assert!(
            (done.position[a] - want[a]).abs() < 1e-6,
            "{:?}",
            done.position
        );
    }
}

/// A cube sent past a block that it can evade equally well over (z) or beside (y): every axis has
/// the same limits and the block is symmetric in y and z, so the two routes take the same time.
/// `Config::default_evading_axis` decides which one the plan takes (thesis §16.2.5).
#[test]
fn the_default_evading_axis_decides_between_equally_good_routes() {
    const SYMMETRIC: &str = r#"
name = "symmetric block"
deck = { min = [-200.0, -200.0, -200.0], max = [400.0, 200.0, 200.0] }

[[object]]
id = "block"
min = [100.0, -20.0, -20.0]
max = [110.0, 20.0, 20.0]

[[device]]
id = "probe"
box = { min = [-5.0, -5.0, -5.0], max = [5.0, 5.0, 5.0] }
axes.x = { range = [-100.0, 300.0], v_max = 100.0, a_max = 1000.0 }
axes.y = { range = [-100.0, 100.0], v_max = 100.0, a_max = 1000.0 }
axes.z = { range = [-100.0, 100.0], v_max = 100.0, a_max = 1000.0 }
home = { x = 0.0, y = 0.0, z = 0.0 }
"#;
    let scene = gantry_geometry::load_scene_str(SYMMETRIC, "symmetric.toml").unwrap();
    let travel = |first: gantry_geometry::Axis| {
        let config = Config {
            default_evading_axis: Some(first),
            ..Config::default()
        };
        let r = Engine::new(scene.clone(), config)
            .unwrap()
            .plan("move probe x=200mm")
            .unwrap()
            .report();
        let steps = 2000;
        let mut most = [0.0f64; 3];
        for i in 0..=steps {
            let p = origin(&r, "probe", r.makespan * i as f64 / steps as f64);
            for a in 0..3 {
                most[a] = most[a].max(p[a].abs());
            }
        }
        (most, r.makespan)
    };
    let (y, t_y) = travel(gantry_geometry::Axis::Y);
    let (z, t_z) = travel(gantry_geometry::Axis::Z);
    // Clear of the block's ±20 by the probe's half width 5: beyond 25 on the evading axis only.
    assert!(y[1] >= 25.0 - 1e-6 && y[2] < 1e-9, "evading on y: {y:?}");
    assert!(z[2] >= 25.0 - 1e-6 && z[1] < 1e-9, "evading on z: {z:?}");
    assert!((t_y - t_z).abs() < 1e-9, "equally good: {t_y} vs {t_z}");
}
