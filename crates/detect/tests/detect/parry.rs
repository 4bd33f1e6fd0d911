//! Agreement with parry3d (f64) `query::cast_shapes` for linear motions of cuboids: the same time of
//! first impact, or no impact for both, on random pairs.

use gantry_detect::{CollisionDetector, OwnMotion, SweepPrune, Window};
use gantry_geometry::motion::BodyMotion;
use gantry_geometry::BodyId;
use parry3d_f64::na::{Isometry3, Vector3};
use parry3d_f64::query::{cast_shapes, ShapeCastOptions};
use parry3d_f64::shape::Cuboid;
use proptest::prelude::*;

use crate::common::*;

const T: f64 = 2.0;

/// A box (min corner, size) moving linearly from `p` with velocity `v` over [0, T].
type Mover = ([f64; 3], [f64; 3], [f64; 3]);

fn mover() -> impl Strategy<Value = Mover> {
    (
        prop::array::uniform3(-150.0f64..150.0),
        prop::array::uniform3(30.0f64..200.0),
        prop::array::uniform3(-150.0f64..150.0),
    )
}

/// Two movers, the second starting apart from the first on x and near it on y and z, so that many
/// pairs impact mid-window (on any axis) and the rest miss.
fn pair() -> impl Strategy<Value = (Mover, Mover)> {
    (mover(), mover(), 0.0f64..300.0).prop_map(|(a, mut b, gap)| {
        b.0[0] = a.0[0] + a.1[0] + gap;
        for i in 1..3 {
            b.0[i] = a.0[i] + 0.3 * (b.0[i] - a.0[i]);
            b.2[i] = a.2[i] + 0.3 * (b.2[i] - a.2[i]);
        }
        (a, b)
    })
}

fn linear_motion(p: [f64; 3], v: [f64; 3]) -> BodyMotion {
    let ax = |i: usize| linear(p[i], p[i] + v[i] * T, 0.0, T);
    motion(ax(0), ax(1), ax(2))
}

/// Our first contact (None if none in [0, T]) and whether it starts overlapped.
fn ours(a: &Mover, b: &Mover) -> Option<(f64, bool)> {
    let s = scene(
        vec![],
        vec![
            body("a", None, [0.0; 3], [0.0; 3], a.1),
            body("b", None, [0.0; 3], [0.0; 3], b.1),
        ],
    );
    let mut d = SweepPrune::new(&s, &s.home_state()).unwrap();
    d.commit(BodyId(1), linear_motion(b.0, b.2)).unwrap();
    let m = d
        .first_collision(
            BodyId(0),
            &[OwnMotion::new(BodyId(0), linear_motion(a.0, a.2))],
            Window::new(0.0, T),
        )
        .unwrap();
    m.map(|m| (m.contact, m.overlapping_at_start))
}

fn parry(a: &Mover, b: &Mover) -> Option<f64> {
    let shape = |m: &Mover| Cuboid::new(Vector3::new(m.1[0] / 2.0, m.1[1] / 2.0, m.1[2] / 2.0));
    let centre = |m: &Mover| {
        Isometry3::translation(
            m.0[0] + m.1[0] / 2.0,
            m.0[1] + m.1[1] / 2.0,
            m.0[2] + m.1[2] / 2.0,
        )
    };
    let vel = |m: &Mover| Vector3::new(m.2[0], m.2[1], m.2[2]);
    let options = ShapeCastOptions {
        max_time_of_impact: T,
        target_distance: 0.0,
        stop_at_penetration: true,
        compute_impact_geometry_on_penetration: false,
    };
    cast_shapes(
        &centre(a),
        &vel(a),
        &shape(a),
        &centre(b),
        &vel(b),
        &shape(b),
        options,
    )
    .unwrap()
    .map(|h| h.time_of_impact)
}

/// Smallest closest-approach gap of the two boxes over [0, T] along the way, measured by the slab
/// method per axis at the reference time: used to tell a genuine disagreement from a graze.
fn graze_depth(a: &Mover, b: &Mover, t: f64) -> f64 {
    let at = |m: &Mover, t: f64| {
        let min = [
            m.0[0] + m.2[0] * t,
            m.0[1] + m.2[1] * t,
            m.0[2] + m.2[2] * t,
        ];
        gantry_geometry::Aabb::from_corners(
            min,
            [min[0] + m.1[0], min[1] + m.1[1], min[2] + m.1[2]],
        )
    };
    depth(&at(a, t), &at(b, t))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn linear_cuboids_agree_with_parry_time_of_impact((a, b) in pair()) {
        match (ours(&a, &b), parry(&a, &b)) {
            (None, None) => {}
            (Some((t, start)), Some(p)) => {
                if start {
                    prop_assert!(p == 0.0, "parry {} for boxes overlapping at start", p);
                } else {
                    prop_assert!((t - p).abs() < 1e-6, "ours {} parry {}", t, p);
                }
            }
            (Some((t, _)), None) => {
                // Only acceptable for a vanishing graze that parry's tolerance rounds away.
                let d = (0..=100).map(|k| graze_depth(&a, &b, t + (T - t) * k as f64 / 100.0)).fold(f64::NEG_INFINITY, f64::max);
                prop_assert!(d < 1e-6, "ours {} parry none, depth {}", t, d);
            }
            (None, Some(p)) => {
                // parry counts touching within its tolerance as impact; the boxes must not overlap.
                prop_assert!(graze_depth(&a, &b, p) <= 1e-6, "parry {} ours none", p);
            }
        }
    }
}

/// The hand-checked head-on case: gap 100 closing at 300/s ⇒ impact at 1/3 s in both.
#[test]
fn head_on_matches_parry() {
    let a: Mover = ([0.0; 3], [100.0; 3], [200.0, 0.0, 0.0]);
    let b: Mover = ([200.0, 0.0, 0.0], [100.0; 3], [-100.0, 0.0, 0.0]);
    let (t, _) = ours(&a, &b).unwrap();
    let p = parry(&a, &b).unwrap();
    assert!((t - 1.0 / 3.0).abs() < 1e-12);
    assert!((p - 1.0 / 3.0).abs() < 1e-6);
}

/// Guards the parry comparison against passing vacuously: a fair share of random pairs do impact.
#[test]
fn random_pairs_do_impact() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let s = pair();
    let hits = (0..256)
        .filter(|_| {
            let (a, b) = s.new_tree(&mut runner).unwrap().current();
            matches!(ours(&a, &b), Some((_, false)))
        })
        .count();
    assert!(hits > 50, "only {hits} of 256 pairs impact mid-window");
}
