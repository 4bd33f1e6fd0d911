//! The numerical policy of detection, tested (issue 16). Detection decides overlap in plain `f64`
//! with strict inequalities and no tolerance band (`docs/reliability.md`, "Numerical policy of detection"):
//!
//! * **touching is not colliding** — boxes whose faces coincide exactly (the numbers involved are
//!   represented exactly) never give a moment, at rest, at the end of a move, or sliding along a face;
//! * **every overlap deeper than [`DEEP`] is found** — `DEEP` = 1e-9 mm is thousands of ulps of deck
//!   coordinates (ulp(1000 mm) ≈ 1.1e-13 mm) and a thousand times below the 1e-6 mm from which the
//!   independent checker calls an overlap an overlap, so no overlap the checker would see can be
//!   accepted; that holds for contacts a few ulps past the face, for the grazing dip of a parabola
//!   whose vertex (a double root of the relative motion's distance to the face) lies `DEEP` inside, and
//!   for a cubic whose derivative has a double root (a saddle) at the face;
//! * **nothing is reported more than [`DEEP`] outside** — the policy is not bought with false alarms:
//!   a move that stops or turns `DEEP` short of the face gives no moment.
//!
//! Between −`DEEP` and +`DEEP` the answer is rounding's to decide; both are below anything the checker
//! or a controller can see. Expected contact times come from closed forms computed here.

use gantry_detect::{CollisionDetector, CollisionMoment, Obstacle, OwnMotion, SweepPrune, Window};
use gantry_geometry::motion::{AxisMotion, BodyMotion, Segment};
use gantry_geometry::{BodyId, ObjectId};
use proptest::prelude::*;

use crate::common::*;

/// Depth (mm) beyond which detection must decide like exact arithmetic.
const DEEP: f64 = 1e-9;

const ARM: BodyId = BodyId(0);

/// A 100 mm cube arm (clearance `c`) and a rack occupying x ∈ [500, 600], y, z ∈ [0, 100].
fn arm_and_rack(c: f64) -> SweepPrune {
    let mut arm = body("arm", None, [0.0; 3], [0.0; 3], [100.0; 3]);
    arm.clearance = c;
    let s = scene(
        vec![object("rack", [500.0, 0.0, 0.0], [600.0, 100.0, 100.0])],
        vec![arm],
    );
    SweepPrune::new(&s, &s.home_state()).unwrap()
}

fn moments(d: &SweepPrune, m: BodyMotion) -> Vec<CollisionMoment> {
    d.sorted_collision_moments(ARM, &[OwnMotion::new(ARM, m)], Window::from(0.0))
        .unwrap()
}

fn at_rest(p: [f64; 3]) -> BodyMotion {
    motion(constant(p[0]), constant(p[1]), constant(p[2]))
}

/// The arm's origins that put each of its six faces exactly on the rack's opposite face (grown
/// boxes: the clearance `c` included), with the outward direction of the arm from the rack.
fn touching_origins(c: f64) -> Vec<([f64; 3], [f64; 3])> {
    vec![
        ([400.0 - c, 0.0, 0.0], [-1.0, 0.0, 0.0]),
        ([600.0 + c, 0.0, 0.0], [1.0, 0.0, 0.0]),
        ([500.0, -100.0 - c, 0.0], [0.0, -1.0, 0.0]),
        ([500.0, 100.0 + c, 0.0], [0.0, 1.0, 0.0]),
        ([500.0, 0.0, -100.0 - c], [0.0, 0.0, -1.0]),
        ([500.0, 0.0, 100.0 + c], [0.0, 0.0, 1.0]),
    ]
}

#[test]
fn touching_on_every_face_is_not_a_collision_and_deep_contact_is() {
    for c in [0.0, 0.5, 2.0] {
        let d = arm_and_rack(c);
        for (p, out) in touching_origins(c) {
            assert!(
                moments(&d, at_rest(p)).is_empty(),
                "touching at {p:?}, clearance {c}"
            );
            // DEEP (and a few ulps past DEEP) into the rack: a collision, from the start.
            for depth in [DEEP, 2.0 * DEEP, 1e-6, 1.0] {
                let q: [f64; 3] = std::array::from_fn(|a| p[a] - out[a] * depth);
                let got = moments(&d, at_rest(q));
                assert_eq!(got.len(), 1, "{depth} mm deep at {q:?}, clearance {c}");
                assert!(got[0].overlapping_at_start);
                assert_eq!(got[0].obstacle, Obstacle::Object(ObjectId(0)));
            }
            // DEEP outside: not a collision.
            let q: [f64; 3] = std::array::from_fn(|a| p[a] + out[a] * DEEP);
            assert!(
                moments(&d, at_rest(q)).is_empty(),
                "{DEEP} mm outside at {q:?}"
            );
        }
    }
}

#[test]
fn contact_a_few_ulps_past_the_face_is_found_when_it_is_deeper_than_deep() {
    // The arm stops with its right face k ulps of 500 past the rack's left face (x = 500): below
    // DEEP rounding decides, from DEEP on (≈ 8800 ulps of 500 mm) it must be a collision.
    let d = arm_and_rack(0.0);
    let ulp = 500f64.next_up() - 500.0;
    for k in [1u32, 4, 64, 1024, 8800, 20_000, 1 << 20] {
        let end = 400.0 + k as f64 * ulp;
        let got = moments(
            &d,
            motion(linear(0.0, end, 0.0, 2.0), constant(0.0), constant(0.0)),
        );
        if k as f64 * ulp >= DEEP {
            assert_eq!(got.len(), 1, "{k} ulps ({} mm) deep", k as f64 * ulp);
            // At 200 mm/s (400 mm in 2 s, closed form) the face is reached at t = 400 / (end / 2).
            let expected = 400.0 / (end / 2.0);
            assert!(
                (got[0].contact - expected).abs() < 1e-9,
                "{} vs {expected}",
                got[0].contact
            );
        } else {
            assert!(got.len() <= 1);
        }
    }
}

#[test]
fn stopping_exactly_on_the_face_or_sliding_along_it_is_not_a_collision() {
    let d = arm_and_rack(0.0);
    // 400 mm in 2 s: v = 200 exactly, the end 400 exactly.
    let m = motion(linear(0.0, 400.0, 0.0, 2.0), constant(0.0), constant(0.0));
    assert!(moments(&d, m).is_empty());
    // Sliding on the rack's top face (z = 100) across its whole x range, and along its side (y).
    let m = motion(linear(0.0, 800.0, 0.0, 4.0), constant(0.0), constant(100.0));
    assert!(moments(&d, m).is_empty());
    let m = motion(
        linear(0.0, 800.0, 0.0, 4.0),
        constant(-100.0),
        constant(0.0),
    );
    assert!(moments(&d, m).is_empty());
    // A parabola whose vertex is exactly on the face: x(t) = 300 + 200 t − 100 t², vertex at t = 1,
    // x = 400 (all exact in binary): a tangent touch, not a collision.
    let m = motion(
        AxisMotion::new(vec![Segment::new(0.0, 2.0, [300.0, 200.0, -100.0, 0.0])]).unwrap(),
        constant(0.0),
        constant(0.0),
    );
    assert!(moments(&d, m).is_empty());
}

/// Log-uniform depths from DEEP to 1 mm.
fn depth() -> impl Strategy<Value = f64> {
    (-9.0f64..0.0).prop_map(|e| 10f64.powf(e))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, failure_persistence: None, ..ProptestConfig::default() })]

    /// A straight move on a random axis that stops `depth` inside (or outside) a random obstacle
    /// face: found exactly when inside, contact time as the closed form says.
    #[test]
    fn straight_moves_stopping_near_a_face(
        axis in 0usize..3,
        from_face in 50.0f64..2000.0,
        offset in prop::array::uniform3(-5000.0f64..5000.0),
        size in prop::array::uniform3(1.0f64..300.0),
        duration in 0.05f64..10.0,
        depth in depth(),
        inside in any::<bool>(),
    ) {
        // The rack at `offset` with the given size; the arm (a 100 cube) starts `from_face` left of
        // the rack's lower face on `axis` and centred on it on the other axes.
        let rack_min = offset;
        let rack_max: [f64; 3] = std::array::from_fn(|a| offset[a] + size[a]);
        let s = scene(
            vec![object("rack", rack_min, rack_max)],
            vec![body("arm", None, [0.0; 3], [0.0; 3], [100.0; 3])],
        );
        let d = SweepPrune::new(&s, &s.home_state()).unwrap();
        let touch = rack_min[axis] - 100.0;
        let end = if inside { touch + depth } else { touch - depth };
        let start = touch - from_face;
        let centre: [f64; 3] = std::array::from_fn(|a| rack_min[a] + 0.5 * size[a] - 50.0);
        let axes: [AxisMotion; 3] = std::array::from_fn(|a| {
            if a == axis { linear(start, end, 0.0, duration) } else { constant(centre[a]) }
        });
        let got = moments(&d, BodyMotion::from_axes(axes));
        if inside {
            prop_assert_eq!(got.len(), 1, "{} mm inside", depth);
            // Constant speed (end − start) / duration reaches the face after from_face of it.
            let expected = duration * from_face / (end - start);
            let tol = 1e-10 * (1.0 + expected);
            prop_assert!((got[0].contact - expected).abs() <= tol, "{} vs {}", got[0].contact, expected);
        } else {
            prop_assert!(got.is_empty(), "{} mm short: {:?}", depth, got);
        }
    }

    /// The grazing dip: `x(t) = x0 + v t − a t²/2` turns at its vertex `depth` inside the face (a
    /// double root of x − face ± depth): found, entering at the closed-form root; turning `depth`
    /// short of the face: nothing.
    #[test]
    fn a_parabola_grazing_the_face(
        v in 10.0f64..1500.0,
        accel in 100.0f64..8000.0,
        depth in depth(),
        inside in any::<bool>(),
    ) {
        // A dip, not a start inside: the motion begins (x0 = peak − v²/2a) at least as far outside
        // the face as its vertex is inside (v² > 2·a·depth), so entry and exit lie in the segment.
        prop_assume!(v * v > 2.0 * accel * depth);
        let d = arm_and_rack(0.0);
        // The arm's right face is x + 100; the rack's left face 500. Vertex at t* = v / a.
        let t_star = v / accel;
        let peak = if inside { 400.0 + depth } else { 400.0 - depth };
        let x0 = peak - v * v / (2.0 * accel);
        let m = motion(
            AxisMotion::new(vec![Segment::new(0.0, 2.0 * t_star, [x0, v, -0.5 * accel, 0.0])]).unwrap(),
            constant(0.0),
            constant(0.0),
        );
        let got = moments(&d, m);
        if inside {
            prop_assert_eq!(got.len(), 1, "vertex {} mm inside", depth);
            // x(t) = 400 at t = (v − √(2 a depth)) / a; the overlap lasts 2 √(2 a depth) / a.
            let enter = (v - (2.0 * accel * depth).sqrt()) / accel;
            let leave = (v + (2.0 * accel * depth).sqrt()) / accel;
            // A position error of 1e-12 mm near the vertex moves these roots by up to
            // 1e-12 / √(2 a depth) s: the tolerance follows the conditioning of the double root.
            let tol = 1e-12 / (2.0 * accel * depth).sqrt() + 1e-12;
            prop_assert!((got[0].contact - enter).abs() <= tol, "entered at {}, closed form {}", got[0].contact, enter);
            prop_assert!((got[0].separation - leave).abs() <= tol, "left at {}, closed form {}", got[0].separation, leave);
        } else {
            prop_assert!(got.is_empty(), "vertex {} mm short: {:?}", depth, got);
        }
    }

    /// A saddle at the face: `x(t) = face + depth + k (t − t*)³` on `[0, t*]` (its velocity has a
    /// double root at t*): it crosses the face at t* − ∛(depth / k), where detection must enter;
    /// with the saddle `depth` outside (`face − depth + k (t − t*)³`: it creeps up to the face and
    /// stops short) nothing.
    #[test]
    fn a_saddle_at_the_face(
        k in 1.0f64..5000.0,
        t_star in 0.2f64..2.0,
        depth in depth(),
        inside in any::<bool>(),
    ) {
        // Starting outside the rack: the crossing lies inside the segment.
        prop_assume!((depth / k).cbrt() < 0.9 * t_star);
        let d = arm_and_rack(0.0);
        let level = if inside { 400.0 + depth } else { 400.0 - depth };
        // Expanded around τ = 0 (the segment starts at t = 0): level + k (τ − t*)³.
        let c = [
            level - k * t_star.powi(3),
            3.0 * k * t_star * t_star,
            -3.0 * k * t_star,
            k,
        ];
        let m = motion(
            AxisMotion::new(vec![Segment::new(0.0, t_star, c)]).unwrap(),
            constant(0.0),
            constant(0.0),
        );
        let got = moments(&d, m);
        if inside {
            prop_assert_eq!(got.len(), 1, "saddle {} mm inside", depth);
            let enter = t_star - (depth / k).cbrt();
            // Where detection says it enters, the closed form puts the face within 1e-9 mm.
            let x = |t: f64| level + k * (t - t_star).powi(3);
            prop_assert!((x(got[0].contact) - 400.0).abs() <= DEEP, "x({}) = {}, enter {}", got[0].contact, x(got[0].contact), enter);
            prop_assert!(got[0].contact <= t_star);
        } else {
            prop_assert!(got.is_empty(), "saddle {} mm short: {:?}", depth, got);
        }
    }
}
