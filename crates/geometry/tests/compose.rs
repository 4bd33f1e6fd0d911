//! `BodyMotion::compose_from` (a commit that replaced the end of a motion recomposes only the end)
//! against the full `BodyMotion::compose`, segment for segment, on random continuous motions.

use gantry_geometry::motion::{AxisMotion, BodyMotion, Segment};
use proptest::prelude::*;

/// Linear pieces `(duration, velocity)` from `p0` at `t0`, continuous; at least one piece.
fn pieces(t0: f64, p0: f64, parts: &[(f64, f64)]) -> Vec<Segment> {
    let (mut t, mut p) = (t0, p0);
    parts
        .iter()
        .map(|&(d, v)| {
            let s = Segment::new(t, t + d, [p, v, 0.0, 0.0]);
            t += d;
            p += v * d;
            s
        })
        .collect()
}

fn end(segs: &[Segment]) -> (f64, f64) {
    let s = segs.last().unwrap();
    (s.t1, s.end_position())
}

/// A motion of `old` pieces and, appended after an optional hold, `new` pieces (the committed
/// motion before and after a commit). A first part of length 0 gives a body at rest until then.
fn before_after(old: &[(f64, f64)], hold: f64, new: &[(f64, f64)]) -> (AxisMotion, AxisMotion) {
    let first = pieces(0.0, 10.0, old);
    let (t, p) = end(&first);
    let mut more = first.clone();
    if hold > 0.0 {
        more.push(Segment::constant(t, t + hold, p));
    }
    let (t, p) = end(&more);
    more.extend(pieces(t, p, new));
    (
        AxisMotion::new(first).unwrap(),
        AxisMotion::new(more).unwrap(),
    )
}

fn parts() -> impl Strategy<Value = Vec<(f64, f64)>> {
    prop::collection::vec((0.01f64..2.0, -300.0f64..300.0), 1..6)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]
    #[test]
    fn compose_from_is_compose(
        p_old in parts(), p_hold in 0.0f64..1.0, p_new in parts(), parent_moves in any::<bool>(),
        c_old in parts(), c_hold in 0.0f64..1.0, c_new in parts(), child_moves in any::<bool>(),
        mount in (-50.0f64..50.0, -50.0f64..50.0, -50.0f64..50.0),
        parked_elsewhere in any::<bool>(),
    ) {
        let mount = [mount.0, mount.1, mount.2];
        // The parent moves on x, the child on x and z; y never moves.
        let (px_old, px_new) = before_after(&p_old, p_hold, &p_new);
        let (cx_old, cx_new) = before_after(&c_old, c_hold, &c_new);
        let (cz_old, cz_new) = before_after(&c_new, c_hold, &c_old);
        let still = || AxisMotion::constant(0.0);
        let parent_old = BodyMotion::from_axes([px_old.clone(), still(), still()]);
        // Parked elsewhere: the parent's y stands at another value from the start (a constant
        // motion that changed its value, as after setting a body's state).
        let py_new = if parked_elsewhere { AxisMotion::constant(5.0) } else { still() };
        let parent_new = if parent_moves {
            BodyMotion::from_axes([px_new, py_new, still()])
        } else {
            BodyMotion::from_axes([px_old.clone(), py_new, still()])
        };
        let own_old = BodyMotion::from_axes([cx_old.clone(), still(), cz_old.clone()]);
        let own_new = if child_moves {
            BodyMotion::from_axes([cx_new, still(), cz_new])
        } else {
            own_old.clone()
        };
        let (dp, dc) = (
            parent_old.first_difference(&parent_new),
            own_old.first_difference(&own_new),
        );
        let since: [f64; 3] = std::array::from_fn(|a| dp[a].min(dc[a]));
        if since == [f64::INFINITY; 3] {
            prop_assert_eq!(&parent_old, &parent_new);
            prop_assert_eq!(&own_old, &own_new);
            return Ok(());
        }
        let t = since;
        let before = BodyMotion::compose(Some(&parent_old), mount, &own_old);
        let full = BodyMotion::compose(Some(&parent_new), mount, &own_new);
        let fast = BodyMotion::compose_from(&before, &parent_new, mount, &own_new, t);
        // Appending after the end of both motions is the case a commit makes: the fast path must
        // take it. A changed constant it may leave to the full composition, but what it gives is
        // the full composition.
        if !parked_elsewhere {
            prop_assert!(fast.is_some(), "since = {t:?}");
        }
        if let Some(fast) = fast {
            prop_assert_eq!(fast, full);
        }
    }
}

#[test]
fn a_change_in_the_middle_falls_back_or_agrees() {
    // The parent's second piece is replaced (not appended): the composition from the first
    // difference on still equals the full one.
    let parent_old = AxisMotion::new(pieces(0.0, 0.0, &[(1.0, 100.0), (1.0, 50.0)])).unwrap();
    let parent_new =
        AxisMotion::new(pieces(0.0, 0.0, &[(1.0, 100.0), (0.5, -20.0), (2.0, 30.0)])).unwrap();
    let own = AxisMotion::new(pieces(0.0, 5.0, &[(0.3, 10.0), (2.5, -1.0)])).unwrap();
    let still = || AxisMotion::constant(0.0);
    let p_old = BodyMotion::from_axes([parent_old.clone(), still(), still()]);
    let p_new = BodyMotion::from_axes([parent_new.clone(), still(), still()]);
    let o = BodyMotion::from_axes([own, still(), still()]);
    let t = p_old.first_difference(&p_new);
    assert_eq!(
        t,
        [1.0, f64::INFINITY, f64::INFINITY],
        "the second piece begins at 1 s"
    );
    let before = BodyMotion::compose(Some(&p_old), [1.0, 2.0, 3.0], &o);
    let full = BodyMotion::compose(Some(&p_new), [1.0, 2.0, 3.0], &o);
    let fast = BodyMotion::compose_from(&before, &p_new, [1.0, 2.0, 3.0], &o, t).unwrap();
    assert_eq!(fast, full);
    assert_eq!(p_old.first_difference(&p_old), [f64::INFINITY; 3]);
}
