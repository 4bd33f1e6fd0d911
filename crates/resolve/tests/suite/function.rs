//! Function resolution beyond the CR cases: evading axis alternation (§2.4.5), surrounding obstacles
//! that narrow the solution space (§2.4.3), clipping to the reachable range, sub-devices sharing an
//! evasion (Fig. A.10, §2.4.4 Division of Cost), and the error paths.

use gantry_geometry::{load_scene_str, Axis, BodyId, ObjectId, State};
use gantry_resolve::{
    AxisSet, BodyStatus, Candidate, CollisionCase, Deck, Direction, Division, FunctionResolver,
    Obstacle, Refusal, Request, ResolveConfig, ResolveError, Resolver, Rows,
};

use crate::{close, cr, trapezoid_time};

fn moment_at(x: f64, y: f64) -> CollisionCase {
    let scene = cr::scene();
    let mut state = scene.home_state();
    state.axis_values[0] = [x, y, 0.0];
    CollisionCase {
        body: BodyId(0),
        obstacle: Obstacle::Object(ObjectId(0)),
        contact: 0.0,
        separation: None,
        obstacle_rests_from: None,
        carriers_rest_from: None,
        state,
        volumes: None,
    }
}

#[test]
fn evaded_axis_is_not_resolved_again() {
    // CR-T01's position: north would be best (192 mm), but y was evaded on already: only x remains,
    // east and west 222 mm each.
    let scene = cr::scene();
    let rows = Rows::derive(&scene);
    let status = [BodyStatus::idle()];
    let deck = Deck::new(&scene, &rows, &status);
    let request = Request {
        evaded: AxisSet::EMPTY.with(Axis::Y),
        ..Request::default()
    };
    let found = FunctionResolver::default()
        .resolve(&deck, &request, &moment_at(500.0, 530.0))
        .unwrap();
    assert_eq!(found.candidates.len(), 2);
    assert!(found
        .candidates
        .iter()
        .all(|c| c.evaded_axis() == Some(Axis::X)));
    close(
        found.best().unwrap().cost(),
        trapezoid_time(222.0, 100.0, 1000.0),
    );
    assert!(found
        .refusals
        .contains(&Refusal::AlreadyEvaded { axis: Axis::Y }));
    // Waiting for a static object never helps, and is said so.
    assert!(found
        .refusals
        .iter()
        .any(|r| matches!(r, Refusal::NeverSeparates { .. })));
}

#[test]
fn surrounding_obstacles_narrow_the_solution_space() {
    // A second object touching the big one on the north side (y 700..800, x 450..550) overlaps the
    // device (x 478..522) on x: the north evading point moves from 722 to 800 + 22 = 822, so from
    // (500, 530) north costs 292 mm and west/east (222 mm) win. An object far off in x (900..950)
    // does not matter.
    let mut scene = cr::scene();
    let mut wall = scene.objects[0].clone();
    wall.id = "north wall".into();
    wall.aabb.min = [450.0, 700.0, 0.0];
    wall.aabb.max = [550.0, 800.0, 50.0];
    scene.objects.push(wall);
    let mut far = scene.objects[0].clone();
    far.id = "far".into();
    far.aabb.min = [900.0, 850.0, 0.0];
    far.aabb.max = [950.0, 900.0, 50.0];
    scene.objects.push(far);
    let rows = Rows::derive(&scene);
    let status = [BodyStatus::idle()];
    let deck = Deck::new(&scene, &rows, &status);
    let found = FunctionResolver::default()
        .resolve(&deck, &Request::default(), &moment_at(500.0, 530.0))
        .unwrap();
    let north = found
        .candidates
        .iter()
        .find(|c| c.axis_direction() == Some((Axis::Y, Direction::Positive)))
        .unwrap();
    let Candidate::Evade { waypoint, cost, .. } = north else {
        panic!("{north:?}")
    };
    close(waypoint[1], 822.0);
    close(*cost, trapezoid_time(292.0, 100.0, 1000.0));
    assert_ne!(
        found.best().unwrap().axis_direction().unwrap().0,
        Axis::Y,
        "north is no longer the nearest free position"
    );
}

#[test]
fn unreachable_sides_are_refused_with_the_range_end() {
    // Device range [30, 970]; a device at (500, 60) inside an obstacle reaching down to y = 0 cannot
    // evade south: it would need y ≤ 0 − 22 = −22 < 30.
    let mut scene = cr::scene();
    scene.objects[0].aabb.min[1] = 0.0;
    let rows = Rows::derive(&scene);
    let status = [BodyStatus::idle()];
    let deck = Deck::new(&scene, &rows, &status);
    let found = FunctionResolver::default()
        .resolve(&deck, &Request::default(), &moment_at(500.0, 60.0))
        .unwrap();
    assert_eq!(found.candidates.len(), 3);
    let refusal = found
        .refusals
        .iter()
        .find(|r| matches!(r, Refusal::RangeEnd { .. }))
        .unwrap();
    assert_eq!(
        refusal.to_string(),
        "device would have to reach y = -22 beyond its range end 30"
    );
}

#[test]
fn margin_is_added_beyond_the_clearance() {
    let scene = cr::scene();
    let rows = Rows::derive(&scene);
    let status = [BodyStatus::idle()];
    let deck = Deck::new(&scene, &rows, &status);
    let resolver = FunctionResolver::new(ResolveConfig {
        margin: 3.0,
        ..ResolveConfig::default()
    });
    let found = resolver
        .resolve(&deck, &Request::default(), &moment_at(500.0, 530.0))
        .unwrap();
    let Candidate::Evade { waypoint, .. } = found.best().unwrap() else {
        panic!()
    };
    // 700 + 20 (half size) + 2 (clearance) + 3 (margin).
    close(waypoint[1], 725.0);
}

/// Fig. A.10: a main arm on x, a green sub-arm on x riding on it, a red head riding on the sub-arm
/// (z only). The head collides; evading on x moves main and sub-arm together.
fn composed_scene(main_a: f64) -> gantry_geometry::Scene {
    load_scene_str(
        &format!(
            r#"
name = "Fig. A.10"
deck = {{ min = [0.0, 0.0, 0.0], max = [2000.0, 500.0, 500.0] }}
[[object]]
id = "post"
min = [480.0, 0.0, 0.0]
max = [520.0, 500.0, 100.0]
[[device]]
id = "main"
mount = [0.0, 0.0, 300.0]
box = {{ min = [-50.0, 0.0, 0.0], max = [50.0, 500.0, 50.0] }}
axes.x = {{ range = [300.0, 1500.0], v_max = 1000.0, a_max = {main_a} }}
home = {{ x = 300.0 }}
[[device]]
id = "main/green"
parent = "main"
mount = [0.0, 0.0, 0.0]
box = {{ min = [-20.0, 0.0, 0.0], max = [20.0, 500.0, 40.0] }}
axes.x = {{ range = [-200.0, 200.0], v_max = 1000.0, a_max = 1600.0 }}
[[device]]
id = "main/green/red"
parent = "main/green"
mount = [0.0, 100.0, -300.0]
box = {{ min = [-5.0, -5.0, 0.0], max = [5.0, 5.0, 200.0] }}
axes.z = {{ range = [50.0, 60.0], v_max = 100.0, a_max = 1000.0 }}
"#
        ),
        "a10.toml",
    )
    .unwrap()
}

fn composed_moment(scene: &gantry_geometry::Scene) -> CollisionCase {
    let red = scene.body_id("main/green/red").unwrap();
    let mut state = scene.home_state();
    // main at 505, green at 0: the red head (x 500..510, z 50..250) is inside the post (x 480..520,
    // z 0..100).
    state.axis_values[0][0] = 505.0;
    state.axis_values[1][0] = 0.0;
    state.axis_values[red.index()][2] = 50.0;
    CollisionCase {
        body: red,
        obstacle: Obstacle::Object(ObjectId(0)),
        contact: 0.0,
        separation: None,
        obstacle_rests_from: None,
        carriers_rest_from: None,
        state,
        volumes: None,
    }
}

#[test]
fn sub_devices_share_the_evasion_half_each_with_equal_factors() {
    // Head at x = 505, half width 5: clears the post at x ≤ 475 (30 mm west) or ≥ 525 (20 mm east).
    // Main and green both a = 1600, v = 1000: east 10 mm each, 2·√(10/1600) = 0.158 s instead of
    // 2·√(20/1600) = 0.224 s for one of them alone (Fig. A.10 "doubling the speed").
    let scene = composed_scene(1600.0);
    let rows = Rows::derive(&scene);
    let status = vec![BodyStatus::idle(); scene.bodies.len()];
    let deck = Deck::new(&scene, &rows, &status);
    for division in [Division::TimeOptimal, Division::Acceleration] {
        let resolver = FunctionResolver::new(ResolveConfig {
            division,
            ..ResolveConfig::default()
        });
        let found = resolver
            .resolve(&deck, &Request::default(), &composed_moment(&scene))
            .unwrap();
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
        assert_eq!((*axis, *direction), (Axis::X, Direction::Positive));
        close(waypoint[0], 525.0);
        assert_eq!(moves.len(), 2, "{moves:?}");
        for m in moves {
            close(m.to - m.from, 10.0);
        }
        close(*cost, 2.0 * (10.0f64 / 1600.0).sqrt());
        // The z axis of the head cannot clear the 100 mm post from z = 50 within [50, 60].
        assert!(found
            .refusals
            .iter()
            .any(|r| matches!(r, Refusal::RangeEnd { axis: Axis::Z, .. })));
    }
}

#[test]
fn sub_devices_share_by_acceleration_factor() {
    // Main a = 3200, green a = 1600: 20 mm east split 2:1, 13.33 and 6.67 mm, both 2·√(20/4800) s.
    let scene = composed_scene(3200.0);
    let rows = Rows::derive(&scene);
    let status = vec![BodyStatus::idle(); scene.bodies.len()];
    let deck = Deck::new(&scene, &rows, &status);
    let found = FunctionResolver::default()
        .resolve(&deck, &Request::default(), &composed_moment(&scene))
        .unwrap();
    let Candidate::Evade { moves, cost, .. } = found.best().unwrap() else {
        panic!()
    };
    let main = moves.iter().find(|m| m.body == BodyId(0)).unwrap();
    let green = moves.iter().find(|m| m.body == BodyId(1)).unwrap();
    close(main.to - main.from, 40.0 / 3.0);
    close(green.to - green.from, 20.0 / 3.0);
    close(*cost, 2.0 * (20.0f64 / 4800.0).sqrt());
}

#[test]
fn invalid_input_is_an_error_not_a_panic() {
    let scene = cr::scene();
    let rows = Rows::derive(&scene);
    let status = [BodyStatus::idle()];
    let deck = Deck::new(&scene, &rows, &status);
    let r = FunctionResolver::default();
    let mut m = moment_at(500.0, 530.0);
    m.body = BodyId(7);
    assert_eq!(
        r.resolve(&deck, &Request::default(), &m),
        Err(ResolveError::UnknownBody {
            index: 7,
            bodies: 1
        })
    );
    let mut m = moment_at(500.0, 530.0);
    m.obstacle = Obstacle::Object(ObjectId(3));
    assert!(matches!(
        r.resolve(&deck, &Request::default(), &m),
        Err(ResolveError::UnknownObject { index: 3, .. })
    ));
    let mut m = moment_at(500.0, 530.0);
    m.obstacle = Obstacle::Body(BodyId(0));
    let e = r.resolve(&deck, &Request::default(), &m).unwrap_err();
    assert_eq!(
        e.to_string(),
        "device cannot be blocked by device: they ride on each other and never collide"
    );
    let mut m = moment_at(500.0, 530.0);
    m.state = State {
        axis_values: vec![],
    };
    assert!(matches!(
        r.resolve(&deck, &Request::default(), &m),
        Err(ResolveError::StateSize { .. })
    ));
    let mut m = moment_at(f64::NAN, 530.0);
    m.contact = 0.0;
    assert!(matches!(
        r.resolve(&deck, &Request::default(), &m),
        Err(ResolveError::NotFinite { .. })
    ));
    let bad = FunctionResolver::new(ResolveConfig {
        margin: -1.0,
        ..ResolveConfig::default()
    });
    assert!(bad
        .resolve(&deck, &Request::default(), &moment_at(500.0, 530.0))
        .is_err());
    // The no-op strategy proposes nothing.
    assert!(
        ().resolve(&deck, &Request::default(), &moment_at(500.0, 530.0))
            .unwrap()
            .is_unreachable()
    );
}

mod clears {
    use super::*;
    use gantry_geometry::Object;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig { cases: 64, failure_persistence: None, ..ProptestConfig::default() })]

        /// Every evading point really clears (§2.4.6): the device's volume there, checked with
        /// `Aabb::overlaps` against every object of the scene, collides with nothing; and its cost is
        /// the trapezoid time over the distance.
        #[test]
        fn every_evading_point_really_clears(
            x in 310.0f64..690.0,
            y in 310.0f64..690.0,
            extra in prop::collection::vec((0.0f64..900.0, 0.0f64..900.0, 10.0f64..150.0, 10.0f64..150.0), 0..6),
        ) {
            let mut scene = cr::scene();
            for (i, (ox, oy, w, h)) in extra.into_iter().enumerate() {
                scene.objects.push(Object {
                    id: format!("extra_{i}"),
                    aabb: gantry_geometry::Aabb::from_corners([ox, oy, 0.0], [ox + w, oy + h, 30.0]),
                    movable: false,
                    openings: None,
                });
            }
            let rows = Rows::derive(&scene);
            let status = [BodyStatus::idle()];
            let deck = Deck::new(&scene, &rows, &status);
            let found = FunctionResolver::default()
                .resolve(&deck, &Request::default(), &moment_at(x, y))
                .unwrap();
            for c in &found.candidates {
                let Candidate::Evade { waypoint, cost, moves, .. } = c else { continue };
                let mut state = scene.home_state();
                state.axis_values[0] = *waypoint;
                // Shrunk by 1e-9 against rounding on the border.
                let v = scene.volume(BodyId(0), &state).inflated(-1e-9);
                for o in &scene.objects {
                    prop_assert!(!v.overlaps(&o.aabb), "{:?} hits {}", waypoint, o.id);
                }
                let d = (moves[0].to - moves[0].from).abs();
                prop_assert!((cost - trapezoid_time(d, 100.0, 1000.0)).abs() < 1e-9);
            }
        }
    }
}
