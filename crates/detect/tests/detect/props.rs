//! Property tests on random scenes and random piecewise-cubic motions, checked against dense sampling
//! of the boxes (pure evaluation, no solver) and against bisection for the contact time.

use gantry_detect::{CollisionDetector, CollisionMoment, Obstacle, OwnMotion, SweepPrune, Window};
use gantry_geometry::motion::{absolute_motions, BodyMotion};
use gantry_geometry::{Aabb, BodyId, ObjectId, Scene};
use proptest::prelude::*;

use crate::common::*;

/// Random scene: an arm with a channel (the moving chain), 0–3 other bodies and 0–12 static boxes.
#[derive(Debug, Clone)]
struct Case {
    scene: Scene,
    own: Vec<BodyMotion>,
    proposal: Vec<OwnMotion>,
}

fn case() -> impl Strategy<Value = Case> {
    (
        prop::collection::vec(cuboid(), 0..12),
        prop::collection::vec((cuboid(), body_motion()), 0..4),
        (cuboid(), cuboid()),
        (body_motion(), body_motion()),
    )
        .prop_map(|(objects, others, (arm_box, ch_box), (arm_m, ch_m))| {
            let mut bodies = vec![
                body("arm", None, [0.0; 3], arm_box.min, arm_box.max),
                body(
                    "channel",
                    Some(0),
                    [10.0, 0.0, -50.0],
                    ch_box.min,
                    ch_box.max,
                ),
            ];
            let mut own = vec![
                BodyMotion::stationary([0.0; 3]),
                BodyMotion::stationary([0.0; 3]),
            ];
            for (i, (b, m)) in others.into_iter().enumerate() {
                bodies.push(body(&format!("other{i}"), None, [0.0; 3], b.min, b.max));
                own.push(m);
            }
            let objects = objects
                .into_iter()
                .enumerate()
                .map(|(i, b)| object(&format!("o{i}"), b.min, b.max))
                .collect();
            let scene = scene(objects, bodies);
            let proposal = vec![
                OwnMotion::new(BodyId(0), arm_m),
                OwnMotion::new(BodyId(1), ch_m),
            ];
            Case {
                scene,
                own,
                proposal,
            }
        })
}

/// Straight motions: per axis one straight segment or at rest (the closed-form path's case), at
/// rest on an axis with odds `rest` : 2. Half of the moves span the whole test window, so that the
/// pairs are decided in closed form (no breakpoint inside).
fn straight_motion(rest: u32) -> impl Strategy<Value = BodyMotion> {
    use gantry_geometry::motion::{AxisMotion, Segment};
    let span = prop_oneof![
        Just((0.0, 3.5)),
        (0.0f64..1.0, 0.2f64..1.5).prop_map(|(t0, len)| (t0, t0 + len)),
    ];
    let axis = prop_oneof![
        2 => (-150.0f64..150.0, -100.0f64..100.0, span).prop_map(|(p, v, (t0, t1))| {
            AxisMotion::new(vec![Segment::new(t0, t1, [p, v, 0.0, 0.0])]).unwrap()
        }),
        rest => (-150.0f64..150.0).prop_map(AxisMotion::constant),
    ];
    prop::array::uniform3(axis).prop_map(BodyMotion::from_axes)
}

/// Random scene as in [`case`] with straight motions; the arm's motion is committed and only the
/// channel's is proposed (so the channel moves on a committed, moving parent).
fn straight_case() -> impl Strategy<Value = Case> {
    (
        prop::collection::vec(cuboid(), 0..12),
        prop::collection::vec((cuboid(), straight_motion(1)), 0..4),
        (cuboid(), cuboid()),
        // The arm mostly at rest on an axis, so that the channel's sum stays one straight piece.
        (straight_motion(4), straight_motion(1)),
    )
        .prop_map(|(objects, others, (arm_box, ch_box), (arm_m, ch_m))| {
            let mut bodies = vec![
                body("arm", None, [0.0; 3], arm_box.min, arm_box.max),
                body(
                    "channel",
                    Some(0),
                    [10.0, 0.0, -50.0],
                    ch_box.min,
                    ch_box.max,
                ),
            ];
            let mut own = vec![arm_m, BodyMotion::stationary([0.0; 3])];
            for (i, (b, m)) in others.into_iter().enumerate() {
                bodies.push(body(&format!("other{i}"), None, [0.0; 3], b.min, b.max));
                own.push(m);
            }
            let objects = objects
                .into_iter()
                .enumerate()
                .map(|(i, b)| object(&format!("o{i}"), b.min, b.max))
                .collect();
            Case {
                scene: scene(objects, bodies),
                own,
                proposal: vec![OwnMotion::new(BodyId(1), ch_m)],
            }
        })
}

/// Sets up the detector with the committed motions (every body the proposal does not name) and
/// runs the query for the channel.
fn run(c: &Case, window: Window) -> Vec<CollisionMoment> {
    let mut d = SweepPrune::new(&c.scene, &c.scene.home_state()).unwrap();
    for (i, m) in c.own.iter().enumerate() {
        if c.proposal.iter().all(|p| p.body.index() != i) {
            d.commit(BodyId(i as u32), m.clone()).unwrap();
        }
    }
    d.sorted_collision_moments(BodyId(1), &c.proposal, window)
        .unwrap()
}

/// Absolute motions with the proposal applied (independent composition through geometry).
fn absolute(c: &Case) -> Vec<BodyMotion> {
    let mut own = c.own.clone();
    for p in &c.proposal {
        own[p.body.index()] = p.motion.clone();
    }
    absolute_motions(&c.scene, &own).unwrap()
}

/// Every (moved body, obstacle) pair and the boxes of both at time t.
fn pairs(c: &Case, abs: &[BodyMotion], t: f64) -> Vec<(BodyId, Obstacle, Aabb, Aabb)> {
    let vol = |i: usize| abs[i].volume_at(&c.scene.bodies[i].shape, 0.0, t);
    let mut out = vec![];
    // The bodies the proposal moves (here: those it names; nothing else rides on them).
    for m in c.proposal.iter().map(|p| p.body.index()) {
        for (k, o) in c.scene.objects.iter().enumerate() {
            out.push((
                BodyId(m as u32),
                Obstacle::Object(ObjectId(k as u32)),
                vol(m),
                o.aabb,
            ));
        }
        for j in 2..c.scene.bodies.len() {
            out.push((
                BodyId(m as u32),
                Obstacle::Body(BodyId(j as u32)),
                vol(m),
                vol(j),
            ));
        }
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, failure_persistence: None, ..ProptestConfig::default() })]

    /// (1) No collision found by dense sampling is missed, and (1b) every reported interval really
    /// overlaps at its midpoint.
    #[test]
    fn dense_sampling_finds_nothing_the_solver_missed(c in case()) {
        check_against_dense_sampling(&c)?;
    }

    /// (1) and (1b) for straight moves of the channel alone on its committed, moving arm: the
    /// closed-form path (linear forms of a moving parent plus the own move) against dense sampling.
    #[test]
    fn straight_moves_agree_with_dense_sampling(c in straight_case()) {
        check_against_dense_sampling(&c)?;
    }

    /// (2) The reported first contact agrees to 1e-6 s with the contact found by bisection on the box
    /// overlap (no solver involved): no overlap just before it, overlap just after it.
    #[test]
    fn contact_times_agree_with_bisection(c in case()) {
        let window = Window::new(0.0, 3.5);
        let got = run(&c, window);
        let abs = absolute(&c);
        let overlap = |b: BodyId, o: Obstacle, t: f64| {
            pairs(&c, &abs, t).into_iter().any(|(bb, oo, va, vb)| bb == b && oo == o && depth(&va, &vb) > 0.0)
        };
        for m in got.iter().filter(|m| !m.overlapping_at_start) {
            let end = m.separation.min(window.end);
            if end - m.contact < 1e-5 {
                continue; // a graze too short to bracket by bisection at this resolution
            }
            // Bracket: overlapping at a point inside the interval, not at the contact minus 1e-6
            // (unless an earlier interval of the same pair ends right there).
            let inside = m.contact + 0.5 * (end - m.contact).min(1e-4);
            prop_assert!(overlap(m.body, m.obstacle, inside));
            let before = m.contact - 1e-6;
            let earlier = got.iter().any(|p| p.body == m.body && p.obstacle == m.obstacle && p.separation >= before && p.contact < m.contact);
            if before >= window.start && !earlier {
                prop_assert!(!overlap(m.body, m.obstacle, before), "overlap before contact {:?}", m);
                // Bisection between `before` (free) and `inside` (overlapping).
                let (mut lo, mut hi) = (before, inside);
                for _ in 0..60 {
                    let mid = 0.5 * (lo + hi);
                    if overlap(m.body, m.obstacle, mid) { hi = mid } else { lo = mid }
                }
                prop_assert!((hi - m.contact).abs() < 1e-6, "bisection {} vs reported {}", hi, m.contact);
            }
        }
    }
}

/// (1) No collision found by dense sampling is missed, and (1b) every reported interval really
/// overlaps at its midpoint.
fn check_against_dense_sampling(c: &Case) -> Result<(), TestCaseError> {
    let window = Window::new(0.0, 3.5);
    let got = run(c, window);
    let abs = absolute(c);
    let n = 3000;
    for k in 0..=n {
        let t = window.end * k as f64 / n as f64;
        for (b, o, va, vb) in pairs(c, &abs, t) {
            if depth(&va, &vb) > 1e-7 {
                prop_assert!(
                    covering(&got, b, o, t, 1e-9),
                    "missed {:?} vs {:?} at t = {}",
                    b,
                    o,
                    t
                );
            }
        }
    }
    for m in &got {
        let end = m.separation.min(window.end);
        let mid = 0.5 * (m.contact + end);
        let overlapping = pairs(c, &abs, mid)
            .into_iter()
            .any(|(b, o, va, vb)| b == m.body && o == m.obstacle && depth(&va, &vb) > 0.0);
        prop_assert!(
            overlapping || end - m.contact < 1e-9,
            "false moment {:?}",
            m
        );
        prop_assert!(m.contact >= window.start && m.contact <= m.separation);
    }
    prop_assert!(got.windows(2).all(|w| w[0].contact <= w[1].contact));
    Ok(())
}

/// Guards the properties above against passing vacuously: the random cases do collide, with static
/// objects and with bodies, and some contacts start mid-window.
#[test]
fn random_cases_do_collide() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let (mut objects, mut bodies, mut mid) = (0, 0, 0);
    for _ in 0..64 {
        let c = case().new_tree(&mut runner).unwrap().current();
        for m in run(&c, Window::new(0.0, 3.5)) {
            match m.obstacle {
                Obstacle::Object(_) => objects += 1,
                Obstacle::Body(_) => bodies += 1,
            }
            mid += usize::from(!m.overlapping_at_start);
        }
    }
    assert!(
        objects > 20 && bodies > 20 && mid > 20,
        "objects {objects}, bodies {bodies}, mid-window {mid}"
    );
}
