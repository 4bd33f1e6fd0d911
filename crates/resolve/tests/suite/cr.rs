//! CR-T01..CR-T31 (thesis §9.1.2): a big obstacle and a device whose balance point is centred,
//! inside, intersecting or bordering it, in eight directions. The device must evade toward the
//! nearest border; in the diagonal cases both listed directions are valid and cost the same.
//!
//! Scenario (numbers chosen here, the thesis gives none): obstacle x, y ∈ [300, 700], z ∈ [0, 50],
//! centre (500, 500). Device: a 40 × 40 box (half size 20) with clearance 2, so its volume has half
//! size 22; axes x and y only (the thesis scenario is planar), both v = 100 mm/s, a = 1000 mm/s²,
//! range [30, 970]. Its volume clears the obstacle when its balance point is at x or y ≤ 300 − 22 =
//! 278 or ≥ 700 + 22 = 722: these are the four evading points in every case, and the cost of going
//! there is the time-optimal trapezoid over the distance from the balance point (v²/a = 10 mm: longer
//! distances cruise, shorter ones are triangles).
//!
//! Groups (balance point offset from the obstacle centre):
//! * centred (CR-T01..T07, two of them numbered T05 in the thesis): 30 mm off centre;
//! * inside (CR-T08..T15): 160 mm off centre, the volume 18 mm inside the border;
//! * intersection (CR-T16..T23): 190 mm off centre, the volume crossing the border by 12 mm;
//! * bordering (CR-T24..T31): 220 mm off centre, the device's shape touching the border from outside;
//!   only its clearance overlaps (2 mm), so the evading distance is exactly the clearance (§2.4.6).

use gantry_geometry::{load_scene_str, Axis, BodyId, ObjectId, Scene};
use gantry_resolve::{
    BodyStatus, Candidate, CollisionCase, Deck, Direction, FunctionResolver, Obstacle, Request,
    Resolver, Rows,
};

use crate::{close, trapezoid_time};

const V: f64 = 100.0;
const A: f64 = 1000.0;
const WEST: f64 = 278.0;
const EAST: f64 = 722.0;
const SOUTH: f64 = 278.0;
const NORTH: f64 = 722.0;

const N: (Axis, Direction) = (Axis::Y, Direction::Positive);
const S: (Axis, Direction) = (Axis::Y, Direction::Negative);
const E: (Axis, Direction) = (Axis::X, Direction::Positive);
const W: (Axis, Direction) = (Axis::X, Direction::Negative);

pub fn scene() -> Scene {
    load_scene_str(
        r#"
name = "CR scenario"
deck = { min = [0.0, 0.0, 0.0], max = [1000.0, 1000.0, 100.0] }
[[object]]
id = "big_obstacle"
min = [300.0, 300.0, 0.0]
max = [700.0, 700.0, 50.0]
[[device]]
id = "device"
box = { min = [-20.0, -20.0, 0.0], max = [20.0, 20.0, 20.0] }
clearance = 2.0
axes.x = { range = [30.0, 970.0], v_max = 100.0, a_max = 1000.0 }
axes.y = { range = [30.0, 970.0], v_max = 100.0, a_max = 1000.0 }
"#,
        "cr.toml",
    )
    .unwrap()
}

/// Resolves the device at balance point (x, y) against the big obstacle and checks: the volumes
/// really overlap; there are exactly the four evading candidates with the hand-computed points and
/// costs; the cheapest is one of `expected`, and every expected direction costs the same.
fn check(x: f64, y: f64, expected: &[(Axis, Direction)]) {
    let scene = scene();
    let device = BodyId(0);
    let mut state = scene.home_state();
    state.axis_values[0] = [x, y, 0.0];
    assert!(
        scene
            .volume(device, &state)
            .overlaps(&scene.objects[0].aabb),
        "precondition: the device collides at ({x}, {y})"
    );
    let rows = Rows::derive(&scene);
    let status = vec![BodyStatus::idle(); 1];
    let deck = Deck::new(&scene, &rows, &status);
    let moment = CollisionCase {
        body: device,
        obstacle: Obstacle::Object(ObjectId(0)),
        contact: 0.0,
        separation: None,
        obstacle_rests_from: None,
        carriers_rest_from: None,
        state,
        volumes: None,
    };
    let found = FunctionResolver::default()
        .resolve(&deck, &Request::default(), &moment)
        .unwrap();
    assert_eq!(found.candidates.len(), 4, "{found:?}");
    // Every evading point and its cost, from the geometry above.
    let expect_point = |ad: (Axis, Direction)| -> ([f64; 3], f64) {
        match ad {
            N => ([x, NORTH, 0.0], NORTH - y),
            S => ([x, SOUTH, 0.0], y - SOUTH),
            E => ([EAST, y, 0.0], EAST - x),
            _ => ([WEST, y, 0.0], x - WEST),
        }
    };
    for c in &found.candidates {
        let Candidate::Evade {
            axis,
            direction,
            waypoint,
            cost,
            moves,
        } = c
        else {
            panic!("only evading points are possible against a static object, got {c:?}");
        };
        let (point, distance) = expect_point((*axis, *direction));
        for i in 0..3 {
            close(waypoint[i], point[i]);
        }
        close(*cost, trapezoid_time(distance, V, A));
        assert_eq!(moves.len(), 1);
        close(moves[0].to - moves[0].from, direction.sign() * distance);
    }
    let best = found.best().unwrap().axis_direction().unwrap();
    assert!(
        expected.contains(&best),
        "best {best:?} not among {expected:?}"
    );
    let cost_of = |ad| {
        found
            .candidates
            .iter()
            .find(|c| c.axis_direction() == Some(ad))
            .unwrap()
            .cost()
    };
    for &ad in expected {
        close(cost_of(ad), found.best().unwrap().cost());
    }
    // The other directions are strictly more expensive.
    for ad in [N, S, E, W] {
        if !expected.contains(&ad) {
            assert!(cost_of(ad) > found.best().unwrap().cost() + 1e-6, "{ad:?}");
        }
    }
}

// Centred: 30 mm off centre. North of (500, 530): 722 − 530 = 192 mm vs south 252, east/west 222.
#[test]
fn cr_t01_above_center() {
    check(500.0, 530.0, &[N]);
}

#[test]
fn cr_t02_north_west_of_center() {
    // (470, 530): north 192 = west 192; south and east 252.
    check(470.0, 530.0, &[N, W]);
}

#[test]
fn cr_t03_right_of_center() {
    // (530, 500): east 192, west 252. The thesis says "west" (erratum): the nearest border is east.
    check(530.0, 500.0, &[E]);
}

#[test]
fn cr_t04_south_east_of_center() {
    // (530, 470): south 192 = east 192.
    check(530.0, 470.0, &[S, E]);
}

#[test]
fn cr_t05_below_center() {
    // (500, 470): south 192.
    check(500.0, 470.0, &[S]);
}

#[test]
fn cr_t05_south_west_of_center() {
    // The thesis numbers this one CR-T05 as well. (470, 470): south 192 = west 192.
    check(470.0, 470.0, &[S, W]);
}

#[test]
fn cr_t06_left_of_center() {
    // (470, 500): west 192, east 252. The thesis says "east" (erratum): the nearest border is west.
    check(470.0, 500.0, &[W]);
}

#[test]
fn cr_t07_north_east_of_center() {
    // (530, 530): north 192 = east 192 (thesis: "north and east", either is valid).
    check(530.0, 530.0, &[N, E]);
}

// Inside: 160 mm off centre, volume 18 mm inside the border. North of (500, 660): 62 mm (cruise:
// 62/100 + 0.1 = 0.72 s) vs south 382, east/west 222.
#[test]
fn cr_t08_inside_north() {
    check(500.0, 660.0, &[N]);
}

#[test]
fn cr_t09_inside_north_east() {
    check(660.0, 660.0, &[N, E]);
}

#[test]
fn cr_t10_inside_east() {
    check(660.0, 500.0, &[E]);
}

#[test]
fn cr_t11_inside_south_east() {
    // (660, 340): south 62 = east 62, north 382. The thesis says "north or east" (erratum): south.
    check(660.0, 340.0, &[S, E]);
}

#[test]
fn cr_t12_inside_south() {
    check(500.0, 340.0, &[S]);
}

#[test]
fn cr_t13_inside_south_west() {
    check(340.0, 340.0, &[S, W]);
}

#[test]
fn cr_t14_inside_west() {
    check(340.0, 500.0, &[W]);
}

#[test]
fn cr_t15_inside_north_west() {
    check(340.0, 660.0, &[N, W]);
}

// Intersection: 190 mm off centre, the volume [668, 712] crosses the border 700. North of (500, 690):
// 32 mm (0.42 s) vs south 412, east/west 222.
#[test]
fn cr_t16_intersection_north() {
    check(500.0, 690.0, &[N]);
}

#[test]
fn cr_t17_intersection_north_east() {
    check(690.0, 690.0, &[N, E]);
}

#[test]
fn cr_t18_intersection_east() {
    check(690.0, 500.0, &[E]);
}

#[test]
fn cr_t19_intersection_south_east() {
    check(690.0, 310.0, &[S, E]);
}

#[test]
fn cr_t20_intersection_south() {
    check(500.0, 310.0, &[S]);
}

#[test]
fn cr_t21_intersection_south_west() {
    // (310, 310): south 32 = west 32, east 412. The thesis says "south and east" (erratum): west.
    check(310.0, 310.0, &[S, W]);
}

#[test]
fn cr_t22_intersection_west() {
    // (310, 500): west 32. The thesis says "right of the center … east" (erratum): left, west.
    check(310.0, 500.0, &[W]);
}

#[test]
fn cr_t23_intersection_north_west() {
    check(310.0, 690.0, &[N, W]);
}

// Bordering: the shape touches the border from outside; only the 2 mm clearance overlaps. North of
// (500, 720): 2 mm (triangle, 2·√(2/1000) = 0.0894 s) vs south 442, east/west 222. Without the
// clearance in the volume this would not even be a collision (§2.4.6).
#[test]
fn cr_t24_bordering_north() {
    check(500.0, 720.0, &[N]);
}

#[test]
fn cr_t25_bordering_north_east() {
    // Corner to corner: the volumes overlap in a 2 × 2 mm square; north 2 = east 2.
    check(720.0, 720.0, &[N, E]);
}

#[test]
fn cr_t26_bordering_east() {
    check(720.0, 500.0, &[E]);
}

#[test]
fn cr_t27_bordering_south_east() {
    check(720.0, 280.0, &[S, E]);
}

#[test]
fn cr_t28_bordering_south() {
    check(500.0, 280.0, &[S]);
}

#[test]
fn cr_t29_bordering_south_west() {
    check(280.0, 280.0, &[S, W]);
}

#[test]
fn cr_t30_bordering_west() {
    check(280.0, 500.0, &[W]);
}

#[test]
fn cr_t31_bordering_north_west() {
    check(280.0, 720.0, &[N, W]);
}

#[test]
fn hand_values_of_the_scenario() {
    // Guards the numbers the comments above rely on.
    close(trapezoid_time(192.0, V, A), 2.02);
    close(trapezoid_time(62.0, V, A), 0.72);
    close(trapezoid_time(32.0, V, A), 0.42);
    close(trapezoid_time(2.0, V, A), 2.0 * 0.002f64.sqrt());
}
