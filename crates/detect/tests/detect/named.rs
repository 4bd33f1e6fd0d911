//! Named scenarios from the issue, each with its contact time worked out by hand.

use gantry_detect::{CollisionDetector, DetectError, Obstacle, OwnMotion, SweepPrune, Window};
use gantry_geometry::motion::{AxisMotion, BodyMotion, DimensionMotion, Segment};
use gantry_geometry::profile::{AxisProfile, Kinematics, Trapezoid};
use gantry_geometry::{Aabb, Axis, BodyId, ObjectId};

use crate::common::*;

const ARM: BodyId = BodyId(0);

fn moments(
    d: &SweepPrune,
    body: BodyId,
    m: BodyMotion,
    w: Window,
) -> Vec<gantry_detect::CollisionMoment> {
    d.sorted_collision_moments(body, &[OwnMotion::new(body, m)], w)
        .unwrap()
}

/// One 100-cube arm at the origin, and a rack at x ∈ [500, 600] of the same y/z extent.
fn arm_and_rack() -> SweepPrune {
    let s = scene(
        vec![object("rack", [500.0, 0.0, 0.0], [600.0, 100.0, 100.0])],
        vec![body("arm", None, [0.0; 3], [0.0; 3], [100.0; 3])],
    );
    SweepPrune::new(&s, &s.home_state()).unwrap()
}

#[test]
fn touching_but_not_overlapping_does_not_collide() {
    let d = arm_and_rack();
    // Drive up to x = 400: the arm's face ends exactly on the rack's face.
    let m = motion(linear(0.0, 400.0, 0.0, 1.0), constant(0.0), constant(0.0));
    assert!(moments(&d, ARM, m, Window::from(0.0)).is_empty());
    // Slide along the rack's top face (z = 100) through its whole x range.
    let m = motion(linear(0.0, 800.0, 0.0, 1.0), constant(0.0), constant(100.0));
    assert!(moments(&d, ARM, m, Window::from(0.0)).is_empty());
    // Parked exactly bordering, forever.
    let m = motion(constant(400.0), constant(0.0), constant(0.0));
    assert!(moments(&d, ARM, m, Window::from(0.0)).is_empty());
    // One unit further does collide, from t = 0.
    let m = motion(constant(401.0), constant(0.0), constant(0.0));
    let got = moments(&d, ARM, m, Window::new(0.0, 1.0));
    assert_eq!(got.len(), 1);
    assert!(got[0].overlapping_at_start && got[0].axes.is_empty());
    assert_eq!(got[0].separation, f64::INFINITY);
    // A zero-length window asks about one instant.
    let m = motion(linear(401.0, 0.0, 0.0, 1.0), constant(0.0), constant(0.0));
    let got = moments(&d, ARM, m.clone(), Window::new(0.0, 0.0));
    assert_eq!(got.len(), 1);
    assert!(got[0].overlapping_at_start && got[0].contact == 0.0);
    // It leaves the overlap when 401 − 401 t = 400, at t = 1/401.
    assert!((got[0].separation - 1.0 / 401.0).abs() < 1e-12);
    assert!(moments(&d, ARM, m, Window::new(0.5, 0.5)).is_empty());
}

#[test]
fn passes_through_an_obstacle_between_two_samples() {
    // A thin wall (0.5 wide) crossed at 100 000 units/s: it is inside the wall for 6 µs only, far
    // less than any practical sampling step.
    let s = scene(
        vec![object("wall", [500.0, 0.0, 0.0], [500.5, 100.0, 100.0])],
        vec![body("arm", None, [0.0; 3], [0.0; 3], [0.1, 100.0, 100.0])],
    );
    let d = SweepPrune::new(&s, &s.home_state()).unwrap();
    let m = motion(linear(0.0, 1000.0, 0.0, 0.01), constant(0.0), constant(0.0));
    let got = moments(&d, ARM, m, Window::from(0.0));
    assert_eq!(got.len(), 1);
    // Face at 0.1 + v t reaches 500 at t = 499.9 / 1e5; the back face leaves 500.5 at 500.5 / 1e5.
    assert!(
        (got[0].contact - 499.9e-5).abs() < 1e-12,
        "{}",
        got[0].contact
    );
    assert!((got[0].separation - 500.5e-5).abs() < 1e-12);
    assert_eq!(got[0].axes.iter().collect::<Vec<_>>(), vec![Axis::X]);

    // A dip: z goes 300 → 50 → 300 (a parabola), ending where it started. Algorithm 2's sign test at
    // the start and end sees the same side on every axis; the exact solve finds the contact with a
    // box whose top is at z = 100.
    let s = scene(
        vec![object("plate", [0.0, 0.0, 0.0], [100.0, 100.0, 100.0])],
        vec![body(
            "tip",
            None,
            [0.0; 3],
            [40.0, 40.0, 0.0],
            [60.0, 60.0, 200.0],
        )],
    );
    let d = SweepPrune::new(&s, &s.home_state()).unwrap();
    // z(t) = 300 − 1000 t + 1000 t² on [0, 1]: minimum 50 at t = 0.5.
    let z = AxisMotion::new(vec![Segment::new(0.0, 1.0, [300.0, -1000.0, 1000.0, 0.0])]).unwrap();
    let got = moments(
        &d,
        ARM,
        motion(constant(0.0), constant(0.0), z),
        Window::new(0.0, 1.0),
    );
    assert_eq!(got.len(), 1);
    // 300 − 1000 t + 1000 t² = 100  ⇒  t = (1 ± √0.2) / 2.
    let (t_in, t_out) = ((1.0 - 0.2f64.sqrt()) / 2.0, (1.0 + 0.2f64.sqrt()) / 2.0);
    assert!((got[0].contact - t_in).abs() < 1e-12);
    assert!((got[0].separation - t_out).abs() < 1e-12);
    assert!(got[0].axes.contains(Axis::Z) && got[0].axes.len() == 1);
    assert!(got[0].body_state.velocity[2] < 0.0);
}

#[test]
fn same_direction_catch_up() {
    // Two arms on one rail; the front one (x from 300) moves at 100/s, the rear (x from 0, 100 wide)
    // at 300/s: the gap of 200 closes at 200/s, contact at t = 1.
    let s = scene(
        vec![],
        vec![
            body("rear", None, [0.0; 3], [0.0; 3], [100.0; 3]),
            body("front", None, [0.0; 3], [0.0; 3], [100.0; 3]),
        ],
    );
    let mut d = SweepPrune::new(&s, &s.home_state()).unwrap();
    d.commit(
        BodyId(1),
        motion(linear(300.0, 800.0, 0.0, 5.0), constant(0.0), constant(0.0)),
    )
    .unwrap();
    let rear = motion(linear(0.0, 1500.0, 0.0, 5.0), constant(0.0), constant(0.0));
    let got = moments(&d, BodyId(0), rear, Window::from(0.0));
    assert_eq!(got.len(), 1);
    let m = &got[0];
    assert_eq!(m.obstacle, Obstacle::Body(BodyId(1)));
    assert!((m.contact - 1.0).abs() < 1e-12, "{}", m.contact);
    assert_eq!(m.axes.iter().collect::<Vec<_>>(), vec![Axis::X]);
    assert!((m.body_state.velocity[0] - 300.0).abs() < 1e-9);
    assert!((m.obstacle_state.velocity[0] - 100.0).abs() < 1e-9);
    assert!((m.body_state.origin[0] - 300.0).abs() < 1e-9);
    assert!((m.obstacle_state.origin[0] - 400.0).abs() < 1e-9);
    // They overlap until the rear one has passed: 300 t − (300 + 100 t) = 100 ⇒ t = 2.
    assert!((m.separation - 2.0).abs() < 1e-12);

    // The same, committed the other way round: the front one is queried, the rear one committed.
    let mut d = SweepPrune::new(&s, &s.home_state()).unwrap();
    d.commit(
        BodyId(0),
        motion(linear(0.0, 1500.0, 0.0, 5.0), constant(0.0), constant(0.0)),
    )
    .unwrap();
    let front = motion(linear(300.0, 800.0, 0.0, 5.0), constant(0.0), constant(0.0));
    let got = moments(&d, BodyId(1), front, Window::from(0.0));
    assert_eq!(got.len(), 1);
    assert!((got[0].contact - 1.0).abs() < 1e-12);
}

#[test]
fn stops_just_before_an_obstacle() {
    let d = arm_and_rack();
    let k = Kinematics {
        v_max: 800.0,
        a_max: 2000.0,
    };
    // Time-optimal trapezoid to 400 − 1e-6: the face stops 1 µm (1e-6 mm) short.
    let p = Trapezoid::time_optimal(0.0, 400.0 - 1e-6, k, 0.0).unwrap();
    let m = motion(p.axis_motion(), constant(0.0), constant(0.0));
    assert!(moments(&d, ARM, m, Window::from(0.0)).is_empty());
    // Overshooting the touching point by 1e-3: contact during the deceleration ramp, when the
    // position reaches 400 (solve the ramp's quadratic by hand).
    let p = Trapezoid::time_optimal(0.0, 400.001, k, 0.0).unwrap();
    let m = motion(p.axis_motion(), constant(0.0), constant(0.0));
    let got = moments(&d, ARM, m, Window::from(0.0));
    assert_eq!(got.len(), 1);
    // Deceleration ramp: x(t) = 400.001 − a/2 (T − t)² ⇒ x = 400 at t = T − √(2·0.001/a).
    let expected = p.duration() - (2.0 * 0.001 / k.a_max).sqrt();
    assert!(
        (got[0].contact - expected).abs() < 1e-9,
        "{} vs {expected}",
        got[0].contact
    );
    assert_eq!(got[0].separation, f64::INFINITY);
    assert!(got[0].body_state.velocity[0] > 0.0);
}

/// An arm (x) at z = 300 carrying a channel (z) hanging below it; a tall tower at x ∈ [500, 600] reaches
/// the channel's height but not the arm's.
fn arm_with_channel() -> gantry_geometry::Scene {
    scene(
        vec![object("tower", [500.0, 0.0, 0.0], [600.0, 100.0, 250.0])],
        vec![
            body(
                "arm",
                None,
                [0.0, 0.0, 300.0],
                [0.0; 3],
                [100.0, 100.0, 100.0],
            ),
            body(
                "channel",
                Some(0),
                [40.0, 40.0, -200.0],
                [0.0; 3],
                [20.0, 20.0, 200.0],
            ),
        ],
    )
}

#[test]
fn contact_caused_by_the_parents_motion() {
    let s = arm_with_channel();
    let d = SweepPrune::new(&s, &s.home_state()).unwrap();
    let channel = BodyId(1);
    // The channel is addressed but moves in x through its parent (the arm owns x).
    let arm_x = OwnMotion::new(
        ARM,
        motion(linear(0.0, 1000.0, 0.0, 1.0), constant(0.0), constant(0.0)),
    );
    let got = d
        .sorted_collision_moments(channel, std::slice::from_ref(&arm_x), Window::from(0.0))
        .unwrap();
    assert_eq!(got.len(), 1, "{got:?}");
    assert_eq!(got[0].body, channel);
    assert_eq!(got[0].obstacle, Obstacle::Object(ObjectId(0)));
    // Channel's right face: 40 + 20 + 1000 t = 500 ⇒ t = 0.44.
    assert!((got[0].contact - 0.44).abs() < 1e-12);
    // Its state is the merged (absolute) one.
    assert!((got[0].body_state.origin[0] - 480.0).abs() < 1e-9);
    assert!((got[0].body_state.velocity[0] - 1000.0).abs() < 1e-9);

    // A committed parent motion moves its parked child into another body's way.
    let s = scene(
        vec![],
        vec![
            body(
                "arm",
                None,
                [0.0, 0.0, 300.0],
                [0.0; 3],
                [100.0, 100.0, 100.0],
            ),
            body(
                "channel",
                Some(0),
                [40.0, 40.0, -200.0],
                [0.0; 3],
                [20.0, 20.0, 200.0],
            ),
            body("robot", None, [0.0; 3], [0.0; 3], [100.0, 100.0, 150.0]),
        ],
    );
    let mut d = SweepPrune::new(&s, &s.home_state()).unwrap();
    d.commit(ARM, arm_x.motion.clone()).unwrap();
    // The robot parks at x = 800 from t = 0; the channel (x 40..60 + 1000 t) reaches 800 at t = 0.74.
    let robot = motion(constant(800.0), constant(0.0), constant(0.0));
    let got = moments(&d, BodyId(2), robot, Window::new(0.0, 2.0));
    assert_eq!(got.len(), 1, "{got:?}");
    assert_eq!(got[0].obstacle, Obstacle::Body(BodyId(1)));
    assert!((got[0].contact - 0.74).abs() < 1e-12);
}

#[test]
fn ancestors_are_checked_separately_and_never_against_their_descendants() {
    let s = arm_with_channel();
    let d = SweepPrune::new(&s, &s.home_state()).unwrap();
    // Lower the whole arm by 100 (z owned by the arm here): now the arm itself also hits the tower.
    let arm = OwnMotion::new(
        ARM,
        motion(
            linear(0.0, 1000.0, 0.0, 1.0),
            constant(0.0),
            constant(-100.0),
        ),
    );
    let got = d
        .sorted_collision_moments(BodyId(1), &[arm], Window::from(0.0))
        .unwrap();
    let bodies: Vec<BodyId> = got.iter().map(|m| m.body).collect();
    // Arm's right face 100 + 1000 t = 500 at t = 0.4, the channel's 60 + 1000 t at 0.44.
    assert_eq!(bodies, vec![ARM, BodyId(1)], "{got:?}");
    assert!((got[0].contact - 0.4).abs() < 1e-12);
    assert!((got[1].contact - 0.44).abs() < 1e-12);
    // The channel overlaps its own arm's box? It hangs below, but shift it up into the arm: still no
    // moment between the two.
    let up = OwnMotion::new(
        BodyId(1),
        motion(constant(0.0), constant(0.0), constant(150.0)),
    );
    let got = d
        .sorted_collision_moments(BodyId(1), &[up], Window::new(0.0, 1.0))
        .unwrap();
    assert!(
        got.iter().all(|m| m.obstacle != Obstacle::Body(ARM)),
        "{got:?}"
    );
}

#[test]
fn passive_objects_update_without_rebuilding() {
    let mut d = arm_and_rack();
    let m = || motion(linear(0.0, 300.0, 0.0, 1.0), constant(0.0), constant(0.0));
    assert!(moments(&d, ARM, m(), Window::from(0.0)).is_empty());
    // Move the rack into the path: face at 350, contact when 100 + 300 t = 350.
    d.update_object(
        ObjectId(0),
        Aabb::from_corners([350.0, 0.0, 0.0], [450.0, 100.0, 100.0]),
    )
    .unwrap();
    let got = moments(&d, ARM, m(), Window::from(0.0));
    assert_eq!(got.len(), 1);
    assert!((got[0].contact - 250.0 / 300.0).abs() < 1e-12);
    d.remove_object(ObjectId(0)).unwrap();
    assert!(moments(&d, ARM, m(), Window::from(0.0)).is_empty());
    let added = d
        .add_object(Aabb::from_corners([200.0, 50.0, 50.0], [210.0, 60.0, 60.0]))
        .unwrap();
    let got = moments(&d, ARM, m(), Window::from(0.0));
    assert_eq!(got.len(), 1);
    assert_eq!(got[0].obstacle, Obstacle::Object(added));
    assert!(matches!(
        d.update_object(ObjectId(7), Aabb::from_corners([0.0; 3], [1.0; 3])),
        Err(DetectError::UnknownObject { .. })
    ));
}

#[test]
fn gripper_opening_is_a_dynamic_dimension() {
    // A gripper (y 0..100) parked next to a tube at y ∈ [130, 140]; it opens by 50 on its max-y side
    // over [0, 1] at constant speed: contact when 100 + 50 t = 130 ⇒ t = 0.6.
    let s = scene(
        vec![object("tube", [0.0, 130.0, 0.0], [100.0, 140.0, 100.0])],
        vec![body("gripper", None, [0.0; 3], [0.0; 3], [100.0; 3])],
    );
    let d = SweepPrune::new(&s, &s.home_state()).unwrap();
    let mut dims = DimensionMotion::none();
    dims.max[Axis::Y.index()] = linear(0.0, 50.0, 0.0, 1.0);
    let m = BodyMotion::stationary([0.0; 3]).with_dimension(dims);
    let got = moments(&d, ARM, m, Window::from(0.0));
    assert_eq!(got.len(), 1);
    assert!((got[0].contact - 0.6).abs() < 1e-12, "{}", got[0].contact);
    assert!(got[0].axes.contains(Axis::Y));
    assert!((got[0].body_state.volume.max[1] - 130.0).abs() < 1e-9);
}

#[test]
fn moments_are_sorted_and_followed_past_the_window() {
    let s = scene(
        vec![
            object("far", [700.0, 0.0, 0.0], [800.0, 100.0, 100.0]),
            object("near", [300.0, 0.0, 0.0], [400.0, 100.0, 100.0]),
        ],
        vec![body("arm", None, [0.0; 3], [0.0; 3], [100.0; 3])],
    );
    let d = SweepPrune::new(&s, &s.home_state()).unwrap();
    let m = motion(linear(0.0, 1000.0, 0.0, 1.0), constant(0.0), constant(0.0));
    let got = moments(&d, ARM, m.clone(), Window::from(0.0));
    let contacts: Vec<f64> = got.iter().map(|m| m.contact).collect();
    assert_eq!(got.len(), 2);
    assert!((contacts[0] - 0.2).abs() < 1e-12 && (contacts[1] - 0.6).abs() < 1e-12);
    assert_eq!(got[0].obstacle, Obstacle::Object(ObjectId(1)));
    // A window ending inside the first overlap still reports its true separation (0.4).
    let got = moments(&d, ARM, m, Window::new(0.0, 0.3));
    assert_eq!(got.len(), 1);
    assert!((got[0].separation - 0.4).abs() < 1e-12);
}

#[test]
fn bad_requests_are_errors() {
    let s = arm_with_channel();
    let d = SweepPrune::new(&s, &s.home_state()).unwrap();
    let m = BodyMotion::stationary([0.0; 3]);
    let r = d.sorted_collision_moments(
        ARM,
        &[OwnMotion::new(BodyId(1), m.clone())],
        Window::from(0.0),
    );
    assert!(matches!(r, Err(DetectError::NotInChain { .. })));
    let r = d.sorted_collision_moments(BodyId(9), &[], Window::from(0.0));
    assert!(matches!(r, Err(DetectError::UnknownBody { .. })));
    let r = d.sorted_collision_moments(ARM, &[], Window::new(1.0, 0.0));
    assert!(matches!(r, Err(DetectError::InvalidWindow { .. })));
    let r = d.sorted_collision_moments(ARM, &[], Window::new(f64::NAN, 1.0));
    assert!(matches!(r, Err(DetectError::InvalidWindow { .. })));
    let twice = [OwnMotion::new(ARM, m.clone()), OwnMotion::new(ARM, m)];
    let r = d.sorted_collision_moments(ARM, &twice, Window::from(0.0));
    assert!(matches!(r, Err(DetectError::DuplicateMotion { .. })));
    let nan = OwnMotion::new(ARM, BodyMotion::stationary([f64::NAN, 0.0, 0.0]));
    let r = d.sorted_collision_moments(ARM, &[nan], Window::from(0.0));
    assert!(matches!(r, Err(DetectError::NotFinite { body: ARM })));
    let mut bad = s.home_state();
    bad.axis_values[1][2] = f64::INFINITY;
    assert!(matches!(
        SweepPrune::new(&s, &bad),
        Err(DetectError::NotFinite { body: BodyId(1) })
    ));
    // The no-op detector never reports anything.
    assert!(
        ().sorted_collision_moments(ARM, &[], Window::from(0.0))
            .unwrap()
            .is_empty()
    );
}

#[test]
fn bodies_riding_on_a_moved_ancestor_are_checked_too() {
    // An arm with two side-by-side channels (y 0..20 and 30..50 relative to the arm). The request
    // addresses channel 1: the arm moves in x and channel 1 moves in y toward channel 2, which only
    // rides along — into a post, too.
    let s = scene(
        vec![object("post", [500.0, 30.0, 0.0], [510.0, 50.0, 150.0])],
        vec![
            body(
                "arm",
                None,
                [0.0, 0.0, 300.0],
                [0.0; 3],
                [100.0, 100.0, 100.0],
            ),
            body(
                "ch1",
                Some(0),
                [40.0, 0.0, -200.0],
                [0.0; 3],
                [20.0, 20.0, 200.0],
            ),
            body(
                "ch2",
                Some(0),
                [40.0, 30.0, -200.0],
                [0.0; 3],
                [20.0, 20.0, 200.0],
            ),
        ],
    );
    let d = SweepPrune::new(&s, &s.home_state()).unwrap();
    let arm = OwnMotion::new(
        ARM,
        motion(linear(0.0, 1000.0, 0.0, 1.0), constant(0.0), constant(0.0)),
    );
    // ch1's max-y face 20 + 40 t reaches ch2's min-y face 30 at t = 0.25.
    let ch1 = OwnMotion::new(
        BodyId(1),
        motion(constant(0.0), linear(0.0, 40.0, 0.0, 1.0), constant(0.0)),
    );
    let got = d
        .sorted_collision_moments(BodyId(1), &[arm, ch1], Window::new(0.0, 1.0))
        .unwrap();
    let pair: Vec<_> = got
        .iter()
        .filter(|m| m.obstacle == Obstacle::Body(BodyId(2)))
        .collect();
    assert_eq!(pair.len(), 1, "{got:?}");
    assert_eq!(pair[0].body, BodyId(1));
    assert!((pair[0].contact - 0.25).abs() < 1e-12);
    assert_eq!(pair[0].axes.iter().collect::<Vec<_>>(), vec![Axis::Y]);
    // Both channels (x 40..60 + 1000 t) reach the post's face x = 500 at t = 0.44: ch2 is in its y range
    // all along, ch1 (y 17.6..37.6 by then) too. The arm passes above it (z 300..400 against 0..150).
    let post: Vec<_> = got
        .iter()
        .filter(|m| m.obstacle == Obstacle::Object(ObjectId(0)))
        .collect();
    let bodies: Vec<BodyId> = post.iter().map(|m| m.body).collect();
    assert_eq!(bodies, vec![BodyId(1), BodyId(2)], "{post:?}");
    for m in &post {
        assert!((m.contact - 0.44).abs() < 1e-12, "{m:?}");
    }
}

#[test]
fn long_chains_compose_every_own_motion() {
    // Eight bodies stacked on each other, each moving its own x by 10 over [0, 1]: the leaf moves 80.
    // The leaf (x 0..10 at rest) meets a wall at x = 50 when 10 + 80 t = 50, t = 0.5. The arm at the
    // root is far from the wall in z, so only bodies low enough (the leaf) touch it.
    let mut bodies = vec![body("b0", None, [0.0, 0.0, 1000.0], [0.0; 3], [10.0; 3])];
    for i in 1..8 {
        let z = if i == 7 { -1000.0 } else { 0.0 };
        bodies.push(body(
            &format!("b{i}"),
            Some(i - 1),
            [0.0, 0.0, z],
            [0.0; 3],
            [10.0; 3],
        ));
    }
    let s = scene(
        vec![object("wall", [50.0, 0.0, 0.0], [60.0, 10.0, 10.0])],
        bodies,
    );
    let d = SweepPrune::new(&s, &s.home_state()).unwrap();
    let step = || motion(linear(0.0, 10.0, 0.0, 1.0), constant(0.0), constant(0.0));
    let proposal: Vec<OwnMotion> = (0..8).map(|i| OwnMotion::new(BodyId(i), step())).collect();
    let got = d
        .sorted_collision_moments(BodyId(7), &proposal, Window::from(0.0))
        .unwrap();
    assert_eq!(got.len(), 1, "{got:?}");
    assert_eq!(got[0].body, BodyId(7));
    assert!((got[0].contact - 0.5).abs() < 1e-12, "{}", got[0].contact);
    assert!((got[0].body_state.velocity[0] - 80.0).abs() < 1e-9);
}

#[test]
fn commits_and_state_resets_are_seen_by_later_queries() {
    let s = scene(
        vec![],
        vec![
            body("a", None, [0.0; 3], [0.0; 3], [100.0; 3]),
            body("b", None, [0.0; 3], [0.0; 3], [100.0; 3]),
        ],
    );
    let mut d = SweepPrune::new(&s, &s.home_state()).unwrap();
    let park_b =
        |x: f64| OwnMotion::new(BodyId(1), motion(constant(x), constant(0.0), constant(0.0)));
    d.commit_all(&[park_b(300.0)]).unwrap();
    assert_eq!(
        d.absolute_motion(BodyId(1)).unwrap().position(5.0),
        [300.0, 0.0, 0.0]
    );
    let go = || motion(linear(0.0, 400.0, 0.0, 1.0), constant(0.0), constant(0.0));
    let got = d
        .sorted_collision_moments(
            BodyId(0),
            &[OwnMotion::new(BodyId(0), go())],
            Window::from(0.0),
        )
        .unwrap();
    assert_eq!(got.len(), 1);
    assert!((got[0].contact - 0.5).abs() < 1e-12);
    // Back to home: b sits on a (both at 0) — a query of a resting a reports the overlap from the start.
    d.set_state(&s.home_state()).unwrap();
    let rest = OwnMotion::new(BodyId(0), BodyMotion::stationary([0.0; 3]));
    let got = d
        .sorted_collision_moments(BodyId(0), &[rest], Window::new(0.0, 1.0))
        .unwrap();
    assert_eq!(got.len(), 1);
    assert!(got[0].overlapping_at_start);
}

/// An arm with three 10-wide channels on its beam: `c1` at y = 0, `c2` bordering it at y = 10,
/// `c3` at y = 15 (inside `c2`'s box). Channels are siblings, not ancestors of each other, so they
/// are checked against each other when the arm carries them.
fn arm_with_channels() -> SweepPrune {
    let s = scene(
        vec![],
        vec![
            body("arm", None, [0.0; 3], [0.0; 3], [1.0; 3]),
            body("c1", Some(0), [0.0, 0.0, -100.0], [0.0; 3], [10.0; 3]),
            body("c2", Some(0), [0.0, 10.0, -100.0], [0.0; 3], [10.0; 3]),
            body("c3", Some(0), [0.0, 15.0, -100.0], [0.0; 3], [10.0; 3]),
        ],
    );
    SweepPrune::new(&s, &s.home_state()).unwrap()
}

/// The arm's x motion in the channel tests: 0 → 500 on a trapezoidal profile (v 1000, a 1000), so
/// the general (not the straight-line) path is taken.
fn arm_crossing() -> Trapezoid {
    Trapezoid::time_optimal(
        0.0,
        500.0,
        Kinematics {
            v_max: 1000.0,
            a_max: 1000.0,
        },
        0.0,
    )
    .unwrap()
}

#[test]
fn channels_carried_together_keep_their_distance() {
    let d = arm_with_channels();
    // The arm crosses 500 in x over 2 s with a trapezoidal profile (not one straight piece, so the
    // general path); its channels keep their own values. c1 and c2 only border, at every instant:
    // no moment between them. c2 and c3 overlap by 5 in y the whole time: one moment from t = 0,
    // never separating — the pair is not skipped just because the two ride rigidly together.
    let tr = arm_crossing();
    let m = motion(tr.axis_motion(), constant(0.0), constant(0.0));
    let got = moments(&d, ARM, m, Window::new(0.0, 2.0));
    let pairs: Vec<(u32, Obstacle)> = got.iter().map(|g| (g.body.0, g.obstacle)).collect();
    assert_eq!(pairs, vec![(2, Obstacle::Body(BodyId(3)))], "{got:?}");
    assert_eq!(got[0].contact, 0.0);
    assert!(got[0].overlapping_at_start);
    assert_eq!(got[0].separation, f64::INFINITY);
}

#[test]
fn a_channel_moving_on_its_own_is_checked_against_its_neighbours() {
    let d = arm_with_channels();
    // The arm moves in x while c1 moves in y from 0 to +20 (into c2 at y 10..20 and c3 at 15..25):
    // c1's face at 10 + y(t) passes c2's face at 10 at once — contact when y leaves 0, at t = 0.
    let tr = arm_crossing();
    let arm = OwnMotion::new(ARM, motion(tr.axis_motion(), constant(0.0), constant(0.0)));
    let c1 = OwnMotion::new(
        BodyId(1),
        motion(constant(0.0), linear(0.0, 20.0, 0.0, 1.0), constant(0.0)),
    );
    let got = d
        .sorted_collision_moments(BodyId(1), &[arm, c1], Window::new(0.0, 2.0))
        .unwrap();
    let with_c1: Vec<Obstacle> = got
        .iter()
        .filter(|g| g.body == BodyId(1))
        .map(|g| g.obstacle)
        .collect();
    assert!(with_c1.contains(&Obstacle::Body(BodyId(2))), "{got:?}");
    // c1's face (10 + 20 t) reaches c3's face at 15 at t = 0.25.
    let c3 = got
        .iter()
        .find(|g| g.body == BodyId(1) && g.obstacle == Obstacle::Body(BodyId(3)))
        .expect("c1 runs into c3");
    assert!((c3.contact - 0.25).abs() < 1e-9, "{}", c3.contact);
}

#[test]
fn a_channel_moving_down_beside_its_neighbours_does_not_touch_them() {
    let d = arm_with_channels();
    // The arm moves in x while c1 goes down 50 in z: c1 only borders c2 in y (10 | 10) at every
    // instant, so no moment with c2; c2 and c3 still overlap throughout (moment from t = 0).
    let tr = arm_crossing();
    let arm = OwnMotion::new(ARM, motion(tr.axis_motion(), constant(0.0), constant(0.0)));
    let c1 = OwnMotion::new(
        BodyId(1),
        motion(constant(0.0), constant(0.0), linear(0.0, -50.0, 0.0, 1.0)),
    );
    let got = d
        .sorted_collision_moments(BodyId(1), &[arm, c1], Window::new(0.0, 2.0))
        .unwrap();
    let pairs: Vec<(u32, Obstacle)> = got.iter().map(|g| (g.body.0, g.obstacle)).collect();
    assert_eq!(pairs, vec![(2, Obstacle::Body(BodyId(3)))], "{got:?}");
}
