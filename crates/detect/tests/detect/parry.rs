//! Agreement with parry3d (f64) `query::cast_shapes` for linear motions of cuboids: the same time of
//! first impact, or no impact for both, on random pairs. Every case is also judged by an independent
//! closed form (per-axis slab intervals of two linearly moving boxes, intersected), so where parry
//! reports no impact for a pair the closed form shows deeply overlapping — parry's shape cast misses
//! some of those (see `parry_misses_an_overlap_the_closed_form_confirms`) — ours is held to the
//! closed form instead.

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

/// First time in [0, T] at which the two boxes overlap with positive depth, by the slab method: per
/// axis the open interval of t where the projections overlap (a linear inequality on each side),
/// intersected over the axes and with [0, T]. Independent of the detector and of parry.
fn slab_time(a: &Mover, b: &Mover) -> Option<f64> {
    let (mut lo, mut hi) = (0.0_f64, T);
    for i in 0..3 {
        // Overlap on axis i: a.min + va t < b.max + vb t and b.min + vb t < a.max + va t, i.e.
        // r·t < u and r·t > l with r = va − vb, u = b.max − a.min, l = b.min − a.max.
        let r = a.2[i] - b.2[i];
        let u = (b.0[i] + b.1[i]) - a.0[i];
        let l = b.0[i] - (a.0[i] + a.1[i]);
        if r == 0.0 {
            if !(l < 0.0 && 0.0 < u) {
                return None;
            }
        } else if r > 0.0 {
            lo = lo.max(l / r);
            hi = hi.min(u / r);
        } else {
            lo = lo.max(u / r);
            hi = hi.min(l / r);
        }
    }
    (lo < hi).then_some(lo)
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
    #![proptest_config(ProptestConfig {
        cases: 256,
        failure_persistence: None,
        rng_seed: proptest::test_runner::RngSeed::Fixed(17),
        ..ProptestConfig::default()
    })]

    #[test]
    fn linear_cuboids_agree_with_parry_time_of_impact((a, b) in pair()) {
        // Ours against the closed form, always (contacts that start overlapped report 0).
        let mine = ours(&a, &b);
        match (mine, slab_time(&a, &b)) {
            (Some((t, _)), Some(s)) => prop_assert!((t - s).abs() < 1e-6, "ours {} slab {}", t, s),
            (None, None) => {}
            // A graze: the slab interval is empty or vanishingly short.
            (Some((t, _)), None) => {
                let d = (0..=100).map(|k| graze_depth(&a, &b, t + (T - t) * k as f64 / 100.0)).fold(f64::NEG_INFINITY, f64::max);
                prop_assert!(d < 1e-6, "ours {} slab none, depth {}", t, d);
            }
            (None, Some(s)) => prop_assert!(graze_depth(&a, &b, s + 1e-9) <= 1e-6, "slab {} ours none", s),
        }
        match (mine, parry(&a, &b)) {
            (None, None) => {}
            (Some((t, start)), Some(p)) => {
                if start {
                    prop_assert!(p == 0.0, "parry {} for boxes overlapping at start", p);
                } else {
                    prop_assert!((t - p).abs() < 1e-6, "ours {} parry {}", t, p);
                }
            }
            // Parry reports nothing: acceptable for a vanishing graze its tolerance rounds away, or
            // where parry misses a real overlap — ours then agrees with the closed form (above).
            (Some((t, _)), None) => {
                let d = (0..=100).map(|k| graze_depth(&a, &b, t + (T - t) * k as f64 / 100.0)).fold(f64::NEG_INFINITY, f64::max);
                prop_assert!(
                    d < 1e-6 || slab_time(&a, &b).is_some_and(|s| (s - t).abs() < 1e-6),
                    "ours {} parry none, depth {}", t, d
                );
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

/// A pair found by the property test with a random seed: the boxes overlap from t = 1.1206 on
/// (x: 114.0597 + 12.0525 t = 223.1280 − 85.2765 t; y and z overlap throughout) and are 70 deep at
/// t = 1.85, yet parry's `cast_shapes` reports no impact. Ours gives the closed form's time.
#[test]
fn parry_misses_an_overlap_the_closed_form_confirms() {
    let a: Mover = (
        [0.0, 108.52771838085802, -32.82978968212201],
        [114.05972453004418, 190.42108133172445, 166.71305662111055],
        [12.052512779610192, 17.693644369729764, -27.50570526175677],
    );
    let b: Mover = (
        [223.1279633417281, 47.71623059402595, 18.753130405185516],
        [30.0, 102.30541423834363, 129.85029514244687],
        [-85.2764820897503, 46.79430297913056, -53.1454891492272],
    );
    let by_hand =
        (223.1279633417281 - 114.05972453004418) / (12.052512779610192 + 85.2764820897503);
    let slab = slab_time(&a, &b).expect("the closed form finds the overlap");
    assert!((slab - by_hand).abs() < 1e-12, "{slab} vs {by_hand}");
    assert!(graze_depth(&a, &b, 1.85) > 50.0);
    let (t, start) = ours(&a, &b).expect("ours finds it");
    assert!(!start && (t - by_hand).abs() < 1e-9, "{t}");
}
