//! Device collaboration, priorities and rows on the default EVO 150 deck (thesis §2.4.4).
//!
//! Numbers used below, from `crates/geometry/scenes/evo150.toml`:
//! * liha: x box −72.1..72.1, clearance 2 → volume half width 74.1; x range 100..932.8,
//!   v 1000, a 1600. Its box spans the deck depth (y −20..760).
//! * roma: x box −72.1..65, clearance 2 → volume x − 74.1 .. x + 67; x range 244.2..1077, v 1000,
//!   a 1600; y box ±60 → ±62, y range −20..700, v 500, a 1500.
//! * mca96: box ±85 (x), ±60 (y), clearance 2 → ±87, ±62; x range 394.2..1227, v 800, a 1500;
//!   y range 40..340, v 300, a 1500.
//! * channels liha/1..8: 9 × 9 mm, no clearance, so neighbours 9 mm apart border; channel 1 is the
//!   rear-most; y ranges 62.1..346.5 for channel 1, each next one 9 mm lower (liha/2 53.1..337.5, …,
//!   liha/8 −0.9..283.5); home y 336.19, 327.19, …, 273.19; v 350, a 2400.

use gantry_geometry::{default_scene, Axis, BodyId, ObjectId, Scene, State};
use gantry_resolve::{
    push_row, Activity, BodyStatus, Candidate, CollisionCase, Deck, Direction, FunctionResolver,
    Obstacle, Priority, PushError, Refusal, Request, Resolution, ResolveError, Resolver, RowMove,
    Rows,
};

use crate::{close, trapezoid_time};

struct Evo {
    scene: Scene,
    liha: BodyId,
    roma: BodyId,
    mca96: BodyId,
}

fn evo() -> Evo {
    let scene = default_scene();
    let id = |n: &str| scene.body_id(n).unwrap();
    Evo {
        liha: id("liha"),
        roma: id("roma"),
        mca96: id("mca96"),
        scene,
    }
}

fn resolve(
    scene: &Scene,
    rows: &Rows,
    status: &[BodyStatus],
    request: Request,
    moment: &CollisionCase,
) -> Resolution {
    let deck = Deck::new(scene, rows, status);
    FunctionResolver::default()
        .resolve(&deck, &request, moment)
        .unwrap()
}

/// Home state with the three arms at the given x positions.
fn arms_at(e: &Evo, liha: f64, roma: f64, mca96: f64) -> State {
    let mut s = e.scene.home_state();
    s.axis_values[e.liha.index()][0] = liha;
    s.axis_values[e.roma.index()][0] = roma;
    s.axis_values[e.mca96.index()][0] = mca96;
    s
}

/// The rail as one physical row: geometry alone orders only LiHa–RoMa and LiHa–MCA96.
fn rail(e: &Evo) -> Rows {
    Rows::derive(&e.scene)
        .with_row(&e.scene, Axis::X, &[e.liha, e.roma, e.mca96])
        .unwrap()
}

fn moves_body(c: &Candidate, scene: &Scene, b: BodyId) -> bool {
    c.moves()
        .iter()
        .any(|m| scene.chain(m.body).any(|x| x == b))
}

#[test]
fn rows_derived_from_geometry() {
    let e = evo();
    let rows = Rows::derive(&e.scene);
    // The eight channels on the LiHa's y beam: every pair.
    let channels: Vec<BodyId> = (1..=8)
        .map(|i| e.scene.body_id(&format!("liha/{i}")).unwrap())
        .collect();
    for &p in &channels {
        assert_eq!(rows.neighbours(p, Axis::Y).len(), 7);
        assert!(rows.neighbours(p, Axis::Z).is_empty(), "channels pass in z");
    }
    // The x rail: LiHa spans the depth, so it keeps its order with both others; RoMa and MCA96 can
    // stand at different depths in the scene model (roma y 700 → 638..762, mca96 y 40 → −22..102).
    assert!(rows.ordered(e.liha, e.roma, Axis::X));
    assert!(rows.ordered(e.liha, e.mca96, Axis::X));
    assert!(!rows.ordered(e.roma, e.mca96, Axis::X));
    assert!(!rows.ordered(e.roma, e.mca96, Axis::Y));
    assert!(rail(&e).ordered(e.roma, e.mca96, Axis::X));
    assert!(Rows::derive(&e.scene)
        .with_row(&e.scene, Axis::Y, &[e.liha, e.roma])
        .is_err());
}

#[test]
fn row_components_reach_every_connected_body_once() {
    let e = evo();
    let rows = Rows::derive(&e.scene);
    let ch = |i: usize| e.scene.body_id(&format!("liha/{i}")).unwrap();
    // One channel's component on the beam is all eight channels, itself first.
    let one = rows.component(ch(3), Axis::Y);
    assert_eq!(one[0], ch(3));
    let mut sorted = one.clone();
    sorted.sort();
    assert_eq!(sorted, (1..=8).map(ch).collect::<Vec<_>>());
    // From two seeds on the same beam: the seeds first, every channel once.
    let two = rows.components_of([ch(5), ch(1)], Axis::Y);
    assert_eq!(&two[..2], &[ch(5), ch(1)]);
    assert_eq!(two.len(), 8);
    // Channels pass each other in z: alone there. On the rail, LiHa reaches both other arms, and
    // RoMa (ordered only with LiHa by geometry) reaches MCA96 through it.
    assert_eq!(rows.component(ch(2), Axis::Z), vec![ch(2)]);
    let mut rail = rows.component(e.roma, Axis::X);
    rail.sort();
    let mut arms = vec![e.liha, e.roma, e.mca96];
    arms.sort();
    assert_eq!(rail, arms);
}

/// LiHa heading from its contact position (touching RoMa) to x = `goal`; RoMa idle at 600.
/// Contact: liha's volume reaches roma's at 600 − 74.1 − 74.1 = 451.8.
fn liha_meets_roma(e: &Evo, goal: f64, mca96_x: f64) -> (CollisionCase, Request) {
    let moment = CollisionCase {
        body: e.liha,
        obstacle: Obstacle::Body(e.roma),
        contact: 0.5,
        separation: None,
        obstacle_rests_from: None,
        carriers_rest_from: None,
        state: arms_at(e, 451.8, 600.0, mca96_x),
        volumes: None,
    };
    let request = Request {
        goal: Some([goal, 0.0, 400.0]),
        ..Request::default()
    };
    (moment, request)
}

#[test]
fn idle_arm_pushed_aside_so_another_can_pass() {
    // LiHa goes to 700: its swept volume ends at 700 + 74.1 = 774.1, so RoMa must stand at
    // ≥ 774.1 + 74.1 = 848.2: 248.2 mm, a triangle (v²/a = 625): 2·√(248.2/1600) = 0.7877 s.
    let e = evo();
    let (moment, request) = liha_meets_roma(&e, 700.0, 1200.0);
    let status = vec![BodyStatus::idle(); e.scene.bodies.len()];
    let found = resolve(&e.scene, &Rows::derive(&e.scene), &status, request, &moment);
    let Candidate::MoveBlocker {
        blocker,
        axis,
        direction,
        moves,
        cost,
    } = found.best().unwrap()
    else {
        panic!("{found:?}")
    };
    assert_eq!(
        (*blocker, *axis, *direction),
        (e.roma, Axis::X, Direction::Positive)
    );
    assert_eq!(moves.len(), 1);
    assert_eq!(moves[0].body, e.roma);
    close(moves[0].from, 600.0);
    close(moves[0].to, 848.2);
    close(*cost, trapezoid_time(248.2, 1000.0, 1600.0));
    // LiHa cannot pass RoMa itself, and RoMa cannot make room by pushing LiHa back.
    assert!(found.refusals.iter().any(|r| matches!(
        r,
        Refusal::RowOrder { body, neighbour, .. } if *body == e.liha && *neighbour == e.roma
    )));
    assert!(found
        .refusals
        .iter()
        .any(|r| matches!(r, Refusal::PushesRequester { body, .. } if *body == e.roma)));
    // RoMa's y cannot clear a LiHa that spans the deck depth: needs y ≤ −22 − 62 or ≥ 762 + 62.
    assert!(found.refusals.iter().any(|r| matches!(
        r,
        Refusal::RangeEnd { body, axis: Axis::Y, needed, .. } if *body == e.roma && (*needed - 824.0).abs() < 1e-9
    )));
}

#[test]
fn idle_arm_pushes_its_rail_neighbour_along() {
    // Rail declared as one row, MCA96 idle at 950: RoMa at 848.2 reaches 848.2 + 67 = 915.2, so
    // MCA96 must go to ≥ 915.2 + 87 = 1002.2: 52.2 mm, 2·√(52.2/1500) = 0.3731 s; RoMa's 0.7877 s
    // dominates.
    let e = evo();
    let (moment, request) = liha_meets_roma(&e, 700.0, 950.0);
    let status = vec![BodyStatus::idle(); e.scene.bodies.len()];
    let found = resolve(&e.scene, &rail(&e), &status, request, &moment);
    let Candidate::MoveBlocker { moves, cost, .. } = found.best().unwrap() else {
        panic!("{found:?}")
    };
    assert_eq!(moves.len(), 2);
    assert_eq!((moves[0].body, moves[1].body), (e.roma, e.mca96));
    close(moves[0].to, 848.2);
    close(moves[1].from, 950.0);
    close(moves[1].to, 1002.2);
    close(moves[1].duration, trapezoid_time(52.2, 800.0, 1500.0));
    close(*cost, trapezoid_time(248.2, 1000.0, 1600.0));
}

#[test]
fn unreachable_when_the_blocker_hits_its_range_end() {
    // LiHa to 1000: RoMa would need x ≥ 1000 + 74.1 + 74.1 = 1148.2, beyond its range end 1077.
    let e = evo();
    let (moment, request) = liha_meets_roma(&e, 1000.0, 1200.0);
    let status = vec![BodyStatus::idle(); e.scene.bodies.len()];
    let found = resolve(&e.scene, &rail(&e), &status, request, &moment);
    assert!(found.is_unreachable(), "{found:?}");
    let reason = found
        .refusals
        .iter()
        .find(|r| matches!(r, Refusal::RangeEnd { axis: Axis::X, .. }))
        .unwrap();
    let Refusal::RangeEnd {
        body,
        needed,
        limit,
        ..
    } = reason
    else {
        unreachable!()
    };
    assert_eq!(*body, e.roma);
    close(*needed, 1148.2);
    close(*limit, 1077.0);
    assert!(reason
        .to_string()
        .starts_with("roma would have to reach x = 1148.2"));
    assert!(reason.to_string().ends_with("beyond its range end 1077"));
}

#[test]
fn unreachable_when_the_blocker_outranks_the_request() {
    let e = evo();
    let (moment, request) = liha_meets_roma(&e, 700.0, 1200.0);
    let mut status = vec![BodyStatus::idle(); e.scene.bodies.len()];
    status[e.roma.index()].priority = Priority(5);
    let found = resolve(&e.scene, &Rows::derive(&e.scene), &status, request, &moment);
    assert!(found.is_unreachable(), "{found:?}");
    let reason = found
        .refusals
        .iter()
        .find(|r| matches!(r, Refusal::Priority { .. }))
        .unwrap();
    assert_eq!(
        reason.to_string(),
        "roma has move priority 5 above the requester's 0; it may not be moved"
    );
    // With priority 5 the same request may move it (equal priorities).
    let request = Request {
        priority: Priority(5),
        ..request
    };
    let found = resolve(&e.scene, &Rows::derive(&e.scene), &status, request, &moment);
    assert!(matches!(found.best(), Some(Candidate::MoveBlocker { .. })));
}

#[test]
fn push_row_arm_targeted_past_an_idle_arm() {
    let e = evo();
    let state = arms_at(&e, 300.0, 600.0, 1200.0);
    let rows = Rows::derive(&e.scene);
    let status = vec![BodyStatus::idle(); e.scene.bodies.len()];
    let deck = Deck::new(&e.scene, &rows, &status);
    let send = |target: f64| RowMove {
        body: e.liha,
        axis: Axis::X,
        target,
        priority: Priority(0),
        margin: 0.0,
    };
    // To 700: RoMa pushed to 700 + 74.1 + 74.1 = 848.2.
    let push = push_row(&deck, &state, &send(700.0)).unwrap();
    assert_eq!(push.moves.len(), 2);
    close(push.moves[1].to, 848.2);
    close(
        push.cost,
        trapezoid_time(400.0, 1000.0, 1600.0).max(trapezoid_time(248.2, 1000.0, 1600.0)),
    );
    // To 900: RoMa would need 1048.2 ≤ 1077, fine; to 1000 it would need 1148.2 > 1077.
    assert!(push_row(&deck, &state, &send(900.0)).is_ok());
    let err = push_row(&deck, &state, &send(932.8)).unwrap_err();
    let err = err.refusal().unwrap();
    assert!(matches!(err, Refusal::RangeEnd { body, .. } if *body == e.roma));
    // Past its own range end.
    assert!(matches!(
        push_row(&deck, &state, &send(1000.0)),
        Err(PushError::Refused(Refusal::RangeEnd { body, .. })) if body == e.liha
    ));
    // Away from RoMa nothing is pushed.
    assert_eq!(
        push_row(&deck, &state, &send(200.0)).unwrap().moves.len(),
        1
    );
    // A busy or higher-priority RoMa stops the push with that reason.
    let mut busy = status.clone();
    busy[e.roma.index()].activity = Activity::Moving;
    let deck_busy = Deck::new(&e.scene, &rows, &busy);
    assert!(matches!(
        push_row(&deck_busy, &state, &send(700.0)),
        Err(PushError::Refused(Refusal::Moving { .. }))
    ));
    let mut high = status.clone();
    high[e.roma.index()].priority = Priority(1);
    let deck_high = Deck::new(&e.scene, &rows, &high);
    assert!(matches!(
        push_row(&deck_high, &state, &send(700.0)),
        Err(PushError::Refused(Refusal::Priority { .. }))
    ));
}

#[test]
fn channel_push_on_a_shared_beam() {
    let e = evo();
    let ch: Vec<BodyId> = (1..=8)
        .map(|i| e.scene.body_id(&format!("liha/{i}")).unwrap())
        .collect();
    let state = e.scene.home_state();
    let rows = Rows::derive(&e.scene);
    let status = vec![BodyStatus::idle(); e.scene.bodies.len()];
    let deck = Deck::new(&e.scene, &rows, &status);
    let send = |target: f64, margin: f64| RowMove {
        body: ch[7],
        axis: Axis::Y,
        target,
        priority: Priority(0),
        margin,
    };
    // Channel 8 (home 273.19) to 280: every neighbour behind it must stay 9 mm further:
    // 289, 298, 307, 316, 325, 334, 343 for channels 7..1 (all within their ranges).
    let push = push_row(&deck, &state, &send(280.0, 0.0)).unwrap();
    let expected = [289.0, 298.0, 307.0, 316.0, 325.0, 334.0, 343.0];
    assert_eq!(push.moves.len(), 8);
    for (k, want) in expected.iter().enumerate() {
        let m = push.moves[k + 1];
        assert_eq!(m.body, ch[6 - k], "pushed in order");
        close(m.to, *want);
        close(m.from, 336.19 - 9.0 * (6 - k) as f64);
    }
    // All move 6.81 mm (channel 8 too): 2·√(6.81/2400).
    close(push.cost, trapezoid_time(6.81, 350.0, 2400.0));
    // The ranges are offset by exactly 9 mm, so without a margin every own target leaves room for
    // the neighbours; channel 8 to its range end 283.5 puts channel 7 at 292.5, its own range end.
    let push = push_row(&deck, &state, &send(283.5, 0.0)).unwrap();
    close(push.moves[1].to, 292.5);
    // With 1 mm kept between channels, channel 7 would have to reach 283.5 + 10 = 293.5 > 292.5:
    // the target is unreachable, and the reason names channel 7.
    let err = push_row(&deck, &state, &send(283.5, 1.0)).unwrap_err();
    let err = err.refusal().unwrap().clone();
    let Refusal::RangeEnd {
        body,
        needed,
        limit,
        ..
    } = &err
    else {
        panic!("{err:?}")
    };
    assert_eq!(*body, ch[6]);
    // Invalid input is an error, not a refusal.
    let bad = RowMove {
        body: BodyId(99),
        ..send(280.0, 0.0)
    };
    assert!(push_row(&deck, &state, &bad)
        .unwrap_err()
        .refusal()
        .is_none());
    close(*needed, 293.5);
    close(*limit, 292.5);
    assert_eq!(
        err.to_string(),
        "liha/7 would have to reach y = 293.5 beyond its range end 292.5"
    );
    // Past its own range end.
    assert!(matches!(
        push_row(&deck, &state, &send(300.0, 0.0)),
        Err(PushError::Refused(Refusal::RangeEnd { body, .. })) if body == ch[7]
    ));
}

#[test]
fn channel_evading_pushes_its_neighbours() {
    // A tall object x 100..110, y 260..276, z 0..200 hits channel 8 only (its y 268.69..277.69; channel
    // 7 starts at 277.69). Evading north: channel 8 to 276 + 4.5 = 280.5 (7.31 mm) pushing channels
    // 7..1 to 289.5 … 343.5; 2·√(7.31/2400) = 0.1104 s beats south (to 255.5, 17.69 mm, 0.1717 s) and
    // moving the whole LiHa east (to 110 + 4.5 = 114.5, 10 mm, 2·√(10/1600) = 0.1581 s).
    let mut e = evo();
    let mut post = e.scene.objects[0].clone();
    post.id = "post".into();
    post.aabb.min = [100.0, 260.0, 0.0];
    post.aabb.max = [110.0, 276.0, 200.0];
    e.scene.objects.push(post);
    let post = ObjectId(e.scene.objects.len() as u32 - 1);
    let ch8 = e.scene.body_id("liha/8").unwrap();
    let moment = CollisionCase {
        body: ch8,
        obstacle: Obstacle::Object(post),
        contact: 0.2,
        separation: None,
        obstacle_rests_from: None,
        carriers_rest_from: None,
        state: e.scene.home_state(),
        volumes: None,
    };
    let status = vec![BodyStatus::idle(); e.scene.bodies.len()];
    let found = resolve(
        &e.scene,
        &Rows::derive(&e.scene),
        &status,
        Request::default(),
        &moment,
    );
    let Candidate::Evade {
        axis,
        direction,
        waypoint,
        moves,
        cost,
    } = found.best().unwrap()
    else {
        panic!("{found:?}")
    };
    assert_eq!((*axis, *direction), (Axis::Y, Direction::Positive));
    close(waypoint[1], 280.5);
    assert_eq!(moves.len(), 8);
    for (k, m) in moves.iter().enumerate().skip(1) {
        close(m.to, 280.5 + 9.0 * k as f64);
    }
    close(*cost, trapezoid_time(7.31, 350.0, 2400.0));
    let cost_of = |ad| {
        found
            .candidates
            .iter()
            .find(|c| c.axis_direction() == Some(ad))
            .map(|c| c.cost())
    };
    close(
        cost_of((Axis::Y, Direction::Negative)).unwrap(),
        trapezoid_time(17.69, 350.0, 2400.0),
    );
    close(
        cost_of((Axis::X, Direction::Positive)).unwrap(),
        trapezoid_time(10.0, 1000.0, 1600.0),
    );
}

/// RoMa at 800 and MCA96 at 900, both moving, overlapping on x by 67 + 87 − 100 = 54 mm
/// (roma 725.9..867, mca96 813..987), both at y = 200. Contact at 1.0 s, separation at `sep`.
fn arms_crossing(e: &Evo, body: BodyId, obstacle: BodyId, sep: f64) -> CollisionCase {
    CollisionCase {
        body,
        obstacle: Obstacle::Body(obstacle),
        contact: 1.0,
        separation: Some(sep),
        obstacle_rests_from: None,
        carriers_rest_from: None,
        state: arms_at(e, 104.5, 800.0, 900.0),
        volumes: None,
    }
}

#[test]
fn lower_priority_moving_arm_waits_for_a_higher_one() {
    let e = evo();
    let mut status = vec![BodyStatus::idle(); e.scene.bodies.len()];
    status[e.roma.index()] = BodyStatus::moving(Priority(5));
    status[e.mca96.index()] = BodyStatus::moving(Priority(0));
    let rows = Rows::derive(&e.scene);
    // MCA96 (priority 0) runs into RoMa (priority 5): it may wait 0.8 s; RoMa is never moved.
    let found = resolve(
        &e.scene,
        &rows,
        &status,
        Request::default(),
        &arms_crossing(&e, e.mca96, e.roma, 1.8),
    );
    assert!(found
        .candidates
        .iter()
        .any(|c| matches!(c, Candidate::Wait { duration } if (duration - 0.8).abs() < 1e-12)));
    assert!(found
        .candidates
        .iter()
        .all(|c| !moves_body(c, &e.scene, e.roma)));
    assert!(found.candidates.iter().all(|c| !matches!(
        c,
        Candidate::Collaborate { .. } | Candidate::MoveBlocker { .. }
    )));
    assert!(found
        .refusals
        .iter()
        .any(|r| matches!(r, Refusal::Priority { body, .. } if *body == e.roma)));

    // The reverse: RoMa (5) runs into MCA96 (0). RoMa never waits; MCA96 takes the whole correction.
    let found = resolve(
        &e.scene,
        &rows,
        &status,
        Request {
            priority: Priority(5),
            ..Request::default()
        },
        &arms_crossing(&e, e.roma, e.mca96, 1.8),
    );
    assert!(found
        .candidates
        .iter()
        .all(|c| !matches!(c, Candidate::Wait { .. })));
    assert!(found
        .refusals
        .iter()
        .any(|r| matches!(r, Refusal::Outranks { body, .. } if *body == e.mca96)));
    let collaborations: Vec<&Candidate> = found
        .candidates
        .iter()
        .filter(|c| matches!(c, Candidate::Collaborate { .. }))
        .collect();
    assert!(!collaborations.is_empty());
    for c in &collaborations {
        assert!(c.moves().iter().all(|m| m.body == e.mca96), "{c:?}");
    }
    // Cheapest: RoMa keeps going, MCA96 backs off 54 mm east: 2·√(54/1500) = 0.3795 s.
    let Candidate::Collaborate {
        axis,
        direction,
        moves,
        cost,
        waypoint,
        ..
    } = collaborations[0]
    else {
        unreachable!()
    };
    assert_eq!((*axis, *direction), (Axis::X, Direction::Negative));
    close(moves[0].to, 954.0);
    close(*cost, trapezoid_time(54.0, 800.0, 1500.0));
    close(waypoint[0], 800.0);
}

#[test]
fn active_evading_chooses_between_waiting_and_collaborating_by_cost() {
    // Equal priorities: both correct along x, RoMa west, MCA96 east, 54 mm divided by acceleration
    // 1600 : 1500 (no share reaches its top speed): 27.871 and 26.129 mm, 2·√(54/3100) = 0.2640 s.
    let e = evo();
    let mut status = vec![BodyStatus::idle(); e.scene.bodies.len()];
    status[e.roma.index()] = BodyStatus::moving(Priority(0));
    status[e.mca96.index()] = BodyStatus::moving(Priority(0));
    let rows = Rows::derive(&e.scene);
    let found = resolve(
        &e.scene,
        &rows,
        &status,
        Request::default(),
        &arms_crossing(&e, e.roma, e.mca96, 1.8),
    );
    let Candidate::Collaborate {
        axis,
        direction,
        moves,
        cost,
        waypoint,
        ..
    } = found.best().unwrap()
    else {
        panic!("{found:?}")
    };
    assert_eq!((*axis, *direction), (Axis::X, Direction::Negative));
    let roma = moves.iter().find(|m| m.body == e.roma).unwrap();
    let mca = moves.iter().find(|m| m.body == e.mca96).unwrap();
    close(roma.to - roma.from, -54.0 * 1600.0 / 3100.0);
    close(mca.to - mca.from, 54.0 * 1500.0 / 3100.0);
    close(*cost, 2.0 * (54.0f64 / 3100.0).sqrt());
    close(waypoint[0], 800.0 - 54.0 * 1600.0 / 3100.0);
    // The wait (0.8 s) is offered too, but costs more.
    assert!(found
        .candidates
        .iter()
        .any(|c| matches!(c, Candidate::Wait { duration } if (duration - 0.8).abs() < 1e-12)));
    // When the blocker is gone in 0.1 s, waiting is the cheapest.
    let found = resolve(
        &e.scene,
        &rows,
        &status,
        Request::default(),
        &arms_crossing(&e, e.roma, e.mca96, 1.1),
    );
    assert!(
        matches!(found.best(), Some(Candidate::Wait { duration }) if (duration - 0.1).abs() < 1e-12)
    );
}

#[test]
fn waits_follow_when_the_blocker_comes_to_rest() {
    // MCA96 (priority 0) runs into the moving RoMa (priority 5) at 1.0 s; they separate at 1.8 s.
    let e = evo();
    let mut status = vec![BodyStatus::idle(); e.scene.bodies.len()];
    status[e.roma.index()] = BodyStatus::moving(Priority(5));
    status[e.mca96.index()] = BodyStatus::moving(Priority(0));
    let rows = Rows::derive(&e.scene);
    let waits = |case: &CollisionCase, request: Request| {
        let found = resolve(&e.scene, &rows, &status, request, case);
        let plain: Vec<f64> = found
            .candidates
            .iter()
            .filter_map(|c| match c {
                Candidate::Wait { duration } => Some(*duration),
                _ => None,
            })
            .collect();
        let until_rest: Vec<(f64, f64)> = found
            .candidates
            .iter()
            .filter_map(|c| match c {
                Candidate::WaitUntilRest { until, cost } => Some((*until, *cost)),
                _ => None,
            })
            .collect();
        (plain, until_rest)
    };
    let crossing = arms_crossing(&e, e.mca96, e.roma, 1.8);

    // RoMa's committed motion ends at 3.5 s: both waits, the one until rest 3.5 − 1.0 = 2.5 s.
    let (plain, until_rest) = waits(
        &crossing.clone().with_obstacle_rest(3.5),
        Request::default(),
    );
    assert_eq!(plain.len(), 1);
    close(plain[0], 0.8);
    assert_eq!(until_rest.len(), 1);
    close(until_rest[0].0, 3.5);
    close(until_rest[0].1, 2.5);

    // RoMa at rest from 0.6 s, before the contact: it stays where it is, so waiting for the
    // separation cannot help (no `Wait`). The wait until rest is still named, at no cost: a planner
    // standing before 0.6 s may use it.
    let (plain, until_rest) = waits(
        &crossing.clone().with_obstacle_rest(0.6),
        Request::default(),
    );
    assert!(plain.is_empty(), "{plain:?}");
    assert_eq!(until_rest, vec![(0.6, 0.0)]);

    // Not known: the separation alone decides, as before.
    let (plain, until_rest) = waits(&crossing, Request::default());
    assert_eq!(plain.len(), 1);
    assert!(until_rest.is_empty());

    // The requester outranks the blocker: it is not asked to wait for the separation, but the wait
    // until rest is offered all the same (it only delays the requester).
    let reverse = arms_crossing(&e, e.roma, e.mca96, 1.8).with_obstacle_rest(2.0);
    let (plain, until_rest) = waits(
        &reverse,
        Request {
            priority: Priority(5),
            ..Request::default()
        },
    );
    assert!(plain.is_empty());
    assert_eq!(until_rest.len(), 1);
    close(until_rest[0].1, 1.0);
}

#[test]
fn a_body_carried_past_an_obstacle_may_wait_for_its_carrier() {
    // A channel meets a plate (a parked object, never waited for) at 1.0 s while its arm, which
    // carries it there, moves on until 2.5 s: waiting for the arm (1.5 s) is offered; once the arm
    // rests before the contact, or when nothing is known of it, it is not.
    let e = evo();
    let status = vec![BodyStatus::idle(); e.scene.bodies.len()];
    let rows = Rows::derive(&e.scene);
    let mut case = arms_crossing(&e, e.mca96, e.roma, 1.8);
    case.obstacle = Obstacle::Object(ObjectId(0));
    let carrier_waits = |case: &CollisionCase| -> Vec<(f64, f64)> {
        resolve(&e.scene, &rows, &status, Request::default(), case)
            .candidates
            .iter()
            .filter_map(|c| match c {
                Candidate::WaitForCarrier { until, cost } => Some((*until, *cost)),
                _ => None,
            })
            .collect()
    };
    let waits = carrier_waits(&case.clone().with_carrier_rest(2.5));
    assert_eq!(waits.len(), 1);
    close(waits[0].0, 2.5);
    close(waits[0].1, 1.5);
    assert!(carrier_waits(&case.clone().with_carrier_rest(0.7)).is_empty());
    assert!(carrier_waits(&case.clone().with_carrier_rest(1.0)).is_empty());
    assert!(carrier_waits(&case).is_empty());
    // A moving body as the obstacle gets it alike.
    let moving = arms_crossing(&e, e.mca96, e.roma, 1.8).with_carrier_rest(3.0);
    assert_eq!(carrier_waits(&moving).len(), 1);
    // Not a time: refused.
    let deck = Deck::new(&e.scene, &rows, &status);
    let err = FunctionResolver::default()
        .resolve(
            &deck,
            &Request::default(),
            &case.clone().with_carrier_rest(f64::NAN),
        )
        .unwrap_err();
    assert!(matches!(err, ResolveError::NotFinite { .. }), "{err:?}");
}

#[test]
fn an_object_is_never_waited_for() {
    // A body passing through a plate separates from it on paper; waiting never moves the plate.
    let e = evo();
    let status = vec![BodyStatus::idle(); e.scene.bodies.len()];
    let rows = Rows::derive(&e.scene);
    let mut case = arms_crossing(&e, e.mca96, e.roma, 1.8);
    case.obstacle = Obstacle::Object(ObjectId(0));
    case.obstacle_rests_from = Some(3.0);
    let found = resolve(&e.scene, &rows, &status, Request::default(), &case);
    assert!(found
        .candidates
        .iter()
        .all(|c| !matches!(c, Candidate::Wait { .. } | Candidate::WaitUntilRest { .. })));
    assert!(found
        .refusals
        .iter()
        .any(|r| matches!(r, Refusal::NeverSeparates { .. })));
}

#[test]
fn a_rest_time_that_is_not_a_time_is_refused() {
    let e = evo();
    let status = vec![BodyStatus::idle(); e.scene.bodies.len()];
    let rows = Rows::derive(&e.scene);
    let deck = Deck::new(&e.scene, &rows, &status);
    for bad in [f64::NAN, f64::INFINITY] {
        let case = arms_crossing(&e, e.mca96, e.roma, 1.8).with_obstacle_rest(bad);
        let err = FunctionResolver::default()
            .resolve(&deck, &Request::default(), &case)
            .unwrap_err();
        assert!(matches!(err, ResolveError::NotFinite { .. }), "{err:?}");
    }
    // A body that never moved rests from −∞: accepted.
    let case = arms_crossing(&e, e.mca96, e.roma, 1.8).with_obstacle_rest(f64::NEG_INFINITY);
    assert!(FunctionResolver::default()
        .resolve(&deck, &Request::default(), &case)
        .is_ok());
}

#[test]
fn detected_moment_maps_onto_the_resolver_input() {
    // Detection finds LiHa (300 → 700) touching the idle RoMa (600); resolution moves RoMa aside to
    // the same 848.2 as computed by hand in idle_arm_pushed_aside_so_another_can_pass.
    use gantry_detect::{CollisionDetector, OwnMotion, SweepPrune, Window};
    use gantry_geometry::profile::{Coordination, Kinematics, MultiAxisMove};
    let e = evo();
    let start = arms_at(&e, 300.0, 600.0, 1200.0);
    let detector = SweepPrune::new(&e.scene, &start).unwrap();
    let limits = e.scene.body(e.liha).axes.map(|a| a.map(Kinematics::from));
    let plan = MultiAxisMove::plan(
        [300.0, 0.0, 0.0],
        [700.0, 0.0, 0.0],
        limits,
        Coordination::StraightLine,
        0.0,
    )
    .unwrap();
    let motion = plan.body_motion();
    let first = detector
        .first_collision(
            e.liha,
            &[OwnMotion::new(e.liha, motion.clone())],
            Window::from(0.0),
        )
        .unwrap()
        .unwrap();
    assert_eq!(first.obstacle, Obstacle::Body(e.roma));
    let mut state = start.clone();
    state.axis_values[e.liha.index()] = motion.position(first.contact);
    close(state.axis_values[e.liha.index()][0], 451.8);
    let moment = CollisionCase::from_detected(&first, state);
    assert_eq!(
        moment.separation, None,
        "RoMa is parked: they never separate"
    );
    let request = Request {
        goal: Some([700.0, 0.0, 400.0]),
        ..Request::default()
    };
    let status = vec![BodyStatus::idle(); e.scene.bodies.len()];
    let found = resolve(&e.scene, &Rows::derive(&e.scene), &status, request, &moment);
    let Candidate::MoveBlocker { moves, .. } = found.best().unwrap() else {
        panic!("{found:?}")
    };
    close(moves[0].to, 848.2);
}

#[test]
fn a_carried_blocker_moves_only_if_its_carrier_may() {
    // The RoMa gripper (roma/1, idle, priority 0; x 579..621 at RoMa x = 600, z 249..631 with its
    // clearance) hangs in LiHa's way, but RoMa, which carries it on x and y, has priority 5: only the
    // gripper's own z is left, and that cannot clear LiHa's height (z 398..552) within 60..250
    // (down needs z ≤ 398 − 381 = 17, up z ≥ 553).
    let e = evo();
    let gripper = e.scene.body_id("roma/1").unwrap();
    let (mut moment, request) = liha_meets_roma(&e, 700.0, 1200.0);
    moment.obstacle = Obstacle::Body(gripper);
    let mut status = vec![BodyStatus::idle(); e.scene.bodies.len()];
    status[e.roma.index()].priority = Priority(5);
    let found = resolve(&e.scene, &Rows::derive(&e.scene), &status, request, &moment);
    assert!(found
        .candidates
        .iter()
        .all(|c| !moves_body(c, &e.scene, e.roma) || c.moves().iter().all(|m| m.body == gripper)));
    assert!(found
        .refusals
        .iter()
        .any(|r| matches!(r, Refusal::Priority { body, .. } if *body == e.roma)));
    assert!(found.is_unreachable(), "{found:?}");
    assert!(found.refusals.iter().any(|r| matches!(
        r,
        Refusal::RangeEnd { body, axis: Axis::Z, .. } if *body == gripper
    )));
}

#[test]
fn arms_on_one_rail_correct_only_away_from_each_other() {
    // LiHa at 500 and RoMa at 600, both moving with priority 0: volumes overlap by
    // 500 + 74.1 − (600 − 74.1) = 48.2 mm. They may only part (LiHa west, RoMa east), 24.1 mm each
    // with equal x kinematics: 2·√(24.1/1600) s; passing each other is refused.
    let e = evo();
    let mut status = vec![BodyStatus::idle(); e.scene.bodies.len()];
    status[e.liha.index()] = BodyStatus::moving(Priority(0));
    status[e.roma.index()] = BodyStatus::moving(Priority(0));
    let moment = CollisionCase {
        body: e.liha,
        obstacle: Obstacle::Body(e.roma),
        contact: 0.0,
        separation: Some(5.0),
        obstacle_rests_from: None,
        carriers_rest_from: None,
        state: arms_at(&e, 500.0, 600.0, 1200.0),
        volumes: None,
    };
    let found = resolve(
        &e.scene,
        &Rows::derive(&e.scene),
        &status,
        Request::default(),
        &moment,
    );
    let parts: Vec<&Candidate> = found
        .candidates
        .iter()
        .filter(|c| matches!(c, Candidate::Collaborate { .. }))
        .collect();
    assert_eq!(parts.len(), 1, "{found:?}");
    let Candidate::Collaborate {
        axis,
        direction,
        moves,
        cost,
        ..
    } = parts[0]
    else {
        unreachable!()
    };
    assert_eq!((*axis, *direction), (Axis::X, Direction::Negative));
    close(moves[0].to, 500.0 - 24.1);
    close(moves[1].to, 600.0 + 24.1);
    close(*cost, 2.0 * (24.1f64 / 1600.0).sqrt());
    // LiHa's own evading point east of RoMa is refused as well (same row): two RowOrder refusals.
    assert_eq!(
        found
            .refusals
            .iter()
            .filter(|r| matches!(r, Refusal::RowOrder { .. }))
            .count(),
        2
    );
}

/// Two arms on one x axis whose boxes can never meet: `high` and what hangs from it stay above
/// z = 500 and `low` below z = 300 (extents by hand from the mounts, ranges and boxes below).
const TWO_HEIGHTS: &str = r#"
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
"#;

#[test]
fn the_rail_orders_only_arms_whose_boxes_can_meet() {
    // high/1 reaches down to 600 − 80 + 0 = 520 (minus nothing: no clearance); low reaches up to
    // 100 + 150 + 2 = 252. They never meet: no rail row between high and low.
    let scene = gantry_geometry::load_scene_str(TWO_HEIGHTS, "two-heights.toml").unwrap();
    let (high, low) = (
        scene.body_id("high").unwrap(),
        scene.body_id("low").unwrap(),
    );
    let rows = Rows::none(&scene).with_rail(&scene, Axis::X);
    assert!(rows.neighbours(high, Axis::X).is_empty());
    assert!(rows.neighbours(low, Axis::X).is_empty());

    // Raise `low` by 300 mm (its top from 252 to 552): now it reaches above 520 and the two can meet.
    let overlapping = TWO_HEIGHTS.replace("mount = [0.0, 0.0, 100.0]", "mount = [0.0, 0.0, 400.0]");
    let scene = gantry_geometry::load_scene_str(&overlapping, "two-heights.toml").unwrap();
    let rows = Rows::none(&scene).with_rail(&scene, Axis::X);
    assert_eq!(rows.neighbours(high, Axis::X), &[low]);

    // The default EVO 150 deck: every arm can reach every other's depth and height, so the rail is
    // all three, as an explicit row of them says.
    let e = evo();
    let rail = Rows::none(&e.scene).with_rail(&e.scene, Axis::X);
    let explicit = Rows::none(&e.scene)
        .with_row(&e.scene, Axis::X, &[e.liha, e.roma, e.mca96])
        .unwrap();
    for b in [e.liha, e.roma, e.mca96] {
        let mut got = rail.neighbours(b, Axis::X).to_vec();
        let mut want = explicit.neighbours(b, Axis::X).to_vec();
        got.sort();
        want.sort();
        assert_eq!(got, want, "{}", e.scene.body(b).id);
    }
}

/// A pushed arm whose gripper is wider than the arm may not be pushed as far as its range allows:
/// at the end of the rail the gripper would stick out of the deck (soak seed 2, case 2866, where the
/// planner pushed an arm to x = 850.5 and its ±30 mm gripper left an 880 mm deck by 0.5 mm).
#[test]
fn push_row_stops_where_a_rider_would_leave_the_deck() {
    let scene = gantry_geometry::load_scene_str(
        r#"
name = "rail end"
deck = { min = [0.0, 0.0, 0.0], max = [880.0, 600.0, 500.0] }

[[device]]
id = "left"
mount = [0.0, 0.0, 420.0]
box = { min = [-60.0, 0.0, 0.0], max = [60.0, 600.0, 40.0] }
axes.x = { range = [100.0, 800.0], v_max = 1000.0, a_max = 1600.0 }
home = { x = 300.0 }

[[device]]
id = "right"
mount = [0.0, 0.0, 420.0]
box = { min = [-26.0, 0.0, 0.0], max = [26.0, 600.0, 40.0] }
axes.x = { range = [400.0, 860.0], v_max = 1000.0, a_max = 1600.0 }
home = { x = 600.0 }

[[device]]
id = "right/g"
parent = "right"
mount = [0.0, 0.0, -40.0]
box = { min = [-30.0, -30.0, 0.0], max = [30.0, 30.0, 40.0] }
axes.y = { range = [60.0, 540.0], v_max = 400.0, a_max = 800.0 }
home = { y = 300.0 }
"#,
        "rail-end.toml",
    )
    .unwrap();
    let id = |n: &str| scene.body_id(n).unwrap();
    let (left, right) = (id("left"), id("right"));
    let rows = Rows::derive(&scene);
    let status = vec![BodyStatus::idle(); scene.bodies.len()];
    let deck = Deck::new(&scene, &rows, &status);
    let state = scene.home_state();
    let send = |target: f64| RowMove {
        body: left,
        axis: Axis::X,
        target,
        priority: Priority(0),
        margin: 0.0,
    };
    // `left` to 740 pushes `right` until its gripper (±30, wider than the arm's ±26) clears
    // `left`'s box (right edge 740 + 60 = 800): `right` to 800 + 30 = 830 (`row_extent`).
    let push = push_row(&deck, &state, &send(740.0)).unwrap();
    close(push.moves[1].to, 830.0);
    assert_eq!(
        gantry_resolve::row_extent(&scene, right, Axis::X),
        [-30.0, 30.0]
    );
    assert_eq!(
        gantry_resolve::row_extent(&scene, left, Axis::X),
        [-60.0, 60.0]
    );
    // To 760: `right` to 850, the gripper's edge exactly on the deck's (880 − 30 = 850): allowed.
    let push = push_row(&deck, &state, &send(760.0)).unwrap();
    close(push.moves[1].to, 850.0);
    // To 770: `right` would need 860, inside its range (860), but its gripper would reach 890.
    let err = push_row(&deck, &state, &send(770.0)).unwrap_err();
    let Some(Refusal::DeckEdge {
        body,
        needed,
        limit,
        rider,
        ..
    }) = err.refusal()
    else {
        panic!("{err:?}")
    };
    assert_eq!(*body, right);
    assert_eq!(rider, "right/g");
    close(*needed, 860.0);
    close(*limit, 850.0);
    assert_eq!(
        err.to_string(),
        "target unreachable: right would have to reach x = 860 beyond 850, where `right/g` would leave the deck"
    );
    // To 780: `right` would need 870, past its range end: that reason first.
    assert!(matches!(
        push_row(&deck, &state, &send(780.0)),
        Err(PushError::Refused(Refusal::RangeEnd { .. }))
    ));
}
