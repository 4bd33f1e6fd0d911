//! Channels in openings (issue 17): hand-computed cases of every rule, and a property test against
//! dense sampling of the rule itself (pure evaluation of boxes and velocities, no solver).
//!
//! The plate: box [0, 36] × [0, 27] × [0, 20], 3 rows × 4 columns at pitch 9, A1's centre 4.5 from
//! the left and 4.5 from the rear edge, so the columns' centres are x = 4.5, 13.5, 22.5, 31.5 and
//! the rows' (A, B, C) y = 22.5, 13.5, 4.5; each opening is 6 × 6 (A1: x (1.5, 7.5), y (19.5,
//! 25.5)); the bottom is 5 above the box's bottom.

use gantry_detect::{CollisionDetector, CollisionMoment, Obstacle, OwnMotion, SweepPrune, Window};
use gantry_geometry::motion::{AxisMotion, BodyMotion, Segment};
use gantry_geometry::{BodyId, LabwareHeights, ObjectId, OpeningGrid, Scene, TipGrid};
use proptest::prelude::*;

use crate::common::*;

const PLATE: ObjectId = ObjectId(0);

fn grid() -> OpeningGrid {
    OpeningGrid {
        rows: 3,
        columns: 4,
        pitch: [9.0, 9.0],
        first: [4.5, 4.5],
        footprint: [6.0, 6.0],
        bottom: 5.0,
        heights: LabwareHeights::default(),
        tip: None,
    }
}

/// The plate and one body with a `half`-wide square box from its origin up 30 (`channel` or not).
fn deck(half: f64, channel: bool) -> Scene {
    let mut plate = object("plate", [0.0; 3], [36.0, 27.0, 20.0]);
    plate.openings = Some(grid());
    let mut b = body(
        "ch",
        None,
        [0.0; 3],
        [-half, -half, 0.0],
        [half, half, 30.0],
    );
    b.channel = channel;
    scene(vec![plate], vec![b])
}

fn moments(scene: &Scene, m: BodyMotion, window: Window) -> Vec<CollisionMoment> {
    let d = SweepPrune::new(scene, &scene.home_state()).unwrap();
    d.sorted_collision_moments(BodyId(0), &[OwnMotion::new(BodyId(0), m)], window)
        .unwrap()
}

/// Straight down on z from 30 to `z1` during [0, 1] at (x, y).
fn down(x: f64, y: f64, z1: f64) -> BodyMotion {
    motion(constant(x), constant(y), linear(30.0, z1, 0.0, 1.0))
}

fn near(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

#[test]
fn a_channel_goes_down_into_a1_and_a_gripper_does_not() {
    let free = moments(&deck(2.0, true), down(4.5, 22.5, 10.0), Window::from(0.0));
    assert!(free.is_empty(), "{free:?}");
    // Not a channel: the solid box, met when the bottom reaches the top (30 − 20t = 20).
    let solid = moments(&deck(2.0, false), down(4.5, 22.5, 10.0), Window::from(0.0));
    assert_eq!(solid.len(), 1);
    assert_eq!(solid[0].obstacle, Obstacle::Object(PLATE));
    assert!(near(solid[0].contact, 0.5), "{}", solid[0].contact);
}

#[test]
fn down_to_the_bottom_touches_and_below_it_collides() {
    let touch = moments(&deck(2.0, true), down(13.5, 13.5, 5.0), Window::from(0.0));
    assert!(touch.is_empty(), "{touch:?}");
    // 30 − 27t = 5 at t = 25/27; it stays below the bottom for good.
    let deep = moments(&deck(2.0, true), down(13.5, 13.5, 3.0), Window::from(0.0));
    assert_eq!(deep.len(), 1, "{deep:?}");
    assert!(near(deep[0].contact, 25.0 / 27.0), "{}", deep[0].contact);
    assert_eq!(deep[0].separation, f64::INFINITY);
}

#[test]
fn touching_a_wall_a_wider_box_or_a_rib_collides_at_the_top() {
    // On A1's wall, exactly A1's size, wider than A1, on the rib between A1 and A2, and over the
    // plate's right edge (x (35, 45), outside every opening).
    for (x, half) in [(3.5, 2.0), (4.5, 3.0), (4.5, 3.5), (9.0, 2.0), (40.0, 5.0)] {
        let m = moments(&deck(half, true), down(x, 22.5, 10.0), Window::from(0.0));
        assert_eq!(m.len(), 1, "x {x} half {half}: {m:?}");
        assert!(
            near(m[0].contact, 0.5),
            "x {x} half {half}: {}",
            m[0].contact
        );
    }
}

#[test]
fn lateral_motion_inside_an_opening_collides_while_it_lasts() {
    // Parked in A1 at z = 10, then x 4.5 → 5.0 during [1, 2]: inside throughout, but moving.
    let nudge = motion(linear(4.5, 5.0, 1.0, 2.0), constant(22.5), constant(10.0));
    let m = moments(&deck(2.0, true), nudge, Window::from(0.0));
    assert_eq!(m.len(), 1, "{m:?}");
    assert!(
        near(m[0].contact, 1.0) && near(m[0].separation, 2.0),
        "{m:?}"
    );
    // A1 → A2 below the top: moving during [1, 2], at rest inside A2 afterwards.
    let across = motion(linear(4.5, 13.5, 1.0, 2.0), constant(22.5), constant(10.0));
    let m = moments(&deck(2.0, true), across, Window::from(0.0));
    assert_eq!(m.len(), 1, "{m:?}");
    assert!(
        near(m[0].contact, 1.0) && near(m[0].separation, 2.0),
        "{m:?}"
    );
    // A1 → the rib between A1 and A2, and staying there: from 1 on, for good.
    let rib = motion(linear(4.5, 9.0, 1.0, 2.0), constant(22.5), constant(10.0));
    let m = moments(&deck(2.0, true), rib, Window::from(0.0));
    assert_eq!(m.len(), 1, "{m:?}");
    assert!(
        near(m[0].contact, 1.0) && m[0].separation == f64::INFINITY,
        "{m:?}"
    );
    // The window after the move: still on the rib.
    let rib = motion(linear(4.5, 9.0, 1.0, 2.0), constant(22.5), constant(10.0));
    let m = moments(&deck(2.0, true), rib, Window::from(3.0));
    assert!(m.len() == 1 && m[0].overlapping_at_start, "{m:?}");
}

#[test]
fn leaving_upwards_before_moving_sideways_is_free() {
    // z 10 → 25 during [0, 1]: the bottom leaves the top (20) at t = 2/3.
    let up = linear(10.0, 25.0, 0.0, 1.0);
    let after = motion(linear(4.5, 13.5, 1.0, 2.0), constant(22.5), up.clone());
    assert!(moments(&deck(2.0, true), after, Window::from(0.0)).is_empty());
    // Sideways from t = 0.5 on: collides from 0.5 until it is out at 2/3.
    let early = motion(linear(4.5, 13.5, 0.5, 1.5), constant(22.5), up);
    let m = moments(&deck(2.0, true), early, Window::from(0.0));
    assert_eq!(m.len(), 1, "{m:?}");
    assert!(near(m[0].contact, 0.5), "{m:?}");
    assert!(near(m[0].separation, 2.0 / 3.0), "{m:?}");
}

#[test]
fn a_moving_parent_moves_its_channel_sideways() {
    // An arm far above the plate carries the channel, parked in A1 (origin z 10).
    let arm = body("arm", None, [0.0, 0.0, 200.0], [-5.0; 3], [5.0; 3]);
    let mut ch = body(
        "ch",
        Some(0),
        [0.0, 0.0, -190.0],
        [-2.0, -2.0, 0.0],
        [2.0, 2.0, 30.0],
    );
    ch.channel = true;
    let mut plate = object("plate", [0.0; 3], [36.0, 27.0, 20.0]);
    plate.openings = Some(grid());
    let s = scene(vec![plate], vec![arm, ch]);
    let mut state = s.home_state();
    state.axis_values[1] = [4.5, 22.5, 0.0];
    let d = SweepPrune::new(&s, &state).unwrap();
    // At rest inside: nothing.
    let rest = d
        .sorted_collision_moments(BodyId(1), &[], Window::from(0.0))
        .unwrap();
    assert!(rest.is_empty(), "{rest:?}");
    // The arm moves x by 0.1 during [1, 2].
    let arm_m = motion(linear(0.0, 0.1, 1.0, 2.0), constant(0.0), constant(0.0));
    let m = d
        .sorted_collision_moments(
            BodyId(0),
            &[OwnMotion::new(BodyId(0), arm_m)],
            Window::from(0.0),
        )
        .unwrap();
    assert_eq!(m.len(), 1, "{m:?}");
    assert_eq!(
        (m[0].body, m[0].obstacle),
        (BodyId(1), Obstacle::Object(PLATE))
    );
    assert!(
        near(m[0].contact, 1.0) && near(m[0].separation, 2.0),
        "{m:?}"
    );
}

#[test]
fn an_instant_inside_is_free_and_on_a_wall_is_not() {
    let inside = motion(constant(22.5), constant(4.5), constant(8.0));
    assert!(moments(&deck(2.0, true), inside, Window::new(1.0, 1.0)).is_empty());
    let wall = motion(constant(20.0), constant(4.5), constant(8.0));
    let m = moments(&deck(2.0, true), wall, Window::new(1.0, 1.0));
    assert_eq!(m.len(), 1, "{m:?}");
}

// ---- a head with a tip grid (the MCA96's rule, on a 2 × 2 head) ---------------------------------

/// The plate and a head of 2 × 2 tips at pitch 9, each 2 × 2, A1 at (−4.5, +4.5) from its origin:
/// its box is the tips' block x, y ∈ [−5.5, 5.5], z from its origin up 30. With its origin at
/// (9, 18) the tips stand at x 4.5, 13.5 and y 22.5, 13.5: the centres of A1, A2, B1, B2.
fn head(clearance: f64) -> Scene {
    let mut plate = object("plate", [0.0; 3], [36.0, 27.0, 20.0]);
    plate.openings = Some(grid());
    let mut b = body("head", None, [0.0; 3], [-5.5, -5.5, 0.0], [5.5, 5.5, 30.0]);
    b.clearance = clearance;
    b.tip_grid = Some(TipGrid {
        rows: 2,
        columns: 2,
        pitch: [9.0, 9.0],
        first: [-4.5, 4.5],
        footprint: [2.0, 2.0],
        takes_tips: false,
    });
    scene(vec![plate], vec![b])
}

#[test]
fn a_head_goes_down_with_every_tip_in_a_well_and_offset_by_half_a_pitch_it_collides() {
    let aligned = moments(&head(0.0), down(9.0, 18.0, 10.0), Window::from(0.0));
    assert!(aligned.is_empty(), "{aligned:?}");
    // Resting on the bottom (z 5) only touches.
    let bottom = moments(&head(0.0), down(9.0, 18.0, 5.0), Window::from(0.0));
    assert!(bottom.is_empty(), "{bottom:?}");
    // Half a pitch right (origin x 13.5): the tips at x 9 and 18 stand on the ribs between the
    // columns; half a pitch to the front (origin y 13.5): the tips at y 18 and 9, on the ribs
    // between the rows. Met at the plate's top, 30 − 20t = 20.
    for (x, y) in [(13.5, 18.0), (9.0, 13.5)] {
        let m = moments(&head(0.0), down(x, y, 10.0), Window::from(0.0));
        assert_eq!(m.len(), 1, "({x}, {y}): {m:?}");
        assert_eq!(m[0].obstacle, Obstacle::Object(PLATE));
        assert!(near(m[0].contact, 0.5), "({x}, {y}): {}", m[0].contact);
    }
    // One column right (origin x 18): tips in columns 2 and 3, still every tip in a well.
    assert!(moments(&head(0.0), down(18.0, 18.0, 10.0), Window::from(0.0)).is_empty());
    // Three columns right (origin x 36): the right column of tips (x 40.5) is off the plate, the
    // left one (x 31.5) in A4/B4; one tip outside is enough to collide.
    let off = moments(&head(0.0), down(36.0, 18.0, 10.0), Window::from(0.0));
    assert_eq!(off.len(), 1, "{off:?}");
}

#[test]
fn a_head_s_clearance_grows_each_tip_and_touching_a_wall_collides() {
    // Clearance 1.9: each tip 2 + 3.8 = 5.8 < 6 fits; 2.0: 6 = the opening's size, touching.
    assert!(moments(&head(1.9), down(9.0, 18.0, 10.0), Window::from(0.0)).is_empty());
    let m = moments(&head(2.0), down(9.0, 18.0, 10.0), Window::from(0.0));
    assert_eq!(m.len(), 1, "{m:?}");
    // The box grown by 2 has its bottom at z − 2: 30 − 2 − 20t = 20 at t = 0.4.
    assert!(near(m[0].contact, 0.4), "{}", m[0].contact);
}

#[test]
fn a_head_moving_sideways_inside_or_below_the_bottom_collides() {
    // Parked in the wells at z 10, then x 9 → 9.5 during [1, 2]: every tip inside, but moving.
    let nudge = motion(linear(9.0, 9.5, 1.0, 2.0), constant(18.0), constant(10.0));
    let m = moments(&head(0.0), nudge, Window::from(0.0));
    assert_eq!(m.len(), 1, "{m:?}");
    assert!(
        near(m[0].contact, 1.0) && near(m[0].separation, 2.0),
        "{m:?}"
    );
    // Down to z 3, 2 below the bottom: 30 − 27t = 5 at t = 25/27, for good.
    let deep = moments(&head(0.0), down(9.0, 18.0, 3.0), Window::from(0.0));
    assert_eq!(deep.len(), 1, "{deep:?}");
    assert!(near(deep[0].contact, 25.0 / 27.0), "{}", deep[0].contact);
    // The same box without a tip grid sees the plate solid.
    let mut solid = head(0.0);
    solid.bodies[0].tip_grid = None;
    let m = moments(&solid, down(9.0, 18.0, 10.0), Window::from(0.0));
    assert!(m.len() == 1 && near(m[0].contact, 0.5), "{m:?}");
}

// ---- property test against dense sampling -------------------------------------------------------

/// x or y: at rest, or one straight move, or rest–move–rest over random times (mostly rests, so a
/// channel often sits in an opening).
fn lateral() -> impl Strategy<Value = AxisMotion> {
    lateral_from(4.5)
}

/// [`lateral`] with the aligned positions at `base + 9k` (4.5 for a channel over the openings'
/// centres, 9 for the 2 × 2 head of [`head`], whose tips then stand over them).
fn lateral_from(base: f64) -> impl Strategy<Value = AxisMotion> {
    prop_oneof![
        2 => (-4.0f64..40.0).prop_map(AxisMotion::constant),
        1 => (-4.0f64..40.0, -4.0f64..40.0, 0.0f64..1.5, 0.1f64..1.0)
            .prop_map(|(a, b, t0, len)| linear(a, b, t0, t0 + len)),
        1 => (0u32..4, -1.0f64..1.0, 0u32..4, 0.0f64..1.5, 0.1f64..1.0).prop_map(
            move |(k0, dk, k1, t0, len)| {
                // From one aligned position (± a little) to another.
                let a = base + 9.0 * f64::from(k0) + dk;
                let b = base + 9.0 * f64::from(k1);
                let v = (b - a) / len;
                AxisMotion::new(vec![Segment::new(t0, t0 + len, [a, v, 0.0, 0.0])]).unwrap()
            }
        ),
    ]
}

/// z: a random cubic path through the plate's height.
fn vertical() -> impl Strategy<Value = AxisMotion> {
    prop_oneof![
        (0.0f64..35.0).prop_map(AxisMotion::constant),
        (0.0f64..35.0, 0.0f64..35.0, 0.0f64..1.5, 0.1f64..1.5).prop_map(|(a, b, t0, len)| linear(
            a,
            b,
            t0,
            t0 + len
        )),
        (
            0.0f64..35.0,
            prop::collection::vec(
                (0.2f64..1.0, -30.0f64..30.0, -20.0f64..20.0, -10.0f64..10.0),
                1..4
            ),
        )
            .prop_map(|(start, segs)| {
                let (mut t, mut p, mut out) = (0.0, start, Vec::new());
                for (len, c1, c2, c3) in segs {
                    let s = Segment::new(t, t + len, [p, c1, c2, c3]);
                    p = s.end_position();
                    t += len;
                    out.push(s);
                }
                AxisMotion::new(out).unwrap()
            }),
    ]
}

/// At `t`: `Some(true)` the rule says collide, `Some(false)` free, `None` too close to a boundary
/// of the rule to tell by sampling.
fn reference(scene: &Scene, m: &BodyMotion, t: f64) -> Option<bool> {
    let eps = 1e-6;
    let obj = &scene.objects[0];
    let (o, g) = (&obj.aabb, grid());
    let b = scene.bodies[0].shape.translated(m.position(t));
    let depth_all = depth(&b, o);
    if depth_all.abs() < eps {
        return None;
    }
    if depth_all < 0.0 {
        return Some(false);
    }
    // Strictly inside an opening: brute force over every opening, with a margin.
    let mut inside = false;
    for r in 0..g.rows {
        for c in 0..g.columns {
            let cx = o.min[0] + 4.5 + 9.0 * f64::from(c);
            let cy = o.max[1] - 4.5 - 9.0 * f64::from(r);
            let margin = [
                b.min[0] - (cx - 3.0),
                (cx + 3.0) - b.max[0],
                b.min[1] - (cy - 3.0),
                (cy + 3.0) - b.max[1],
            ]
            .into_iter()
            .fold(f64::INFINITY, f64::min);
            if margin.abs() < eps {
                return None;
            }
            inside |= margin > 0.0;
        }
    }
    let above = b.min[2] - (o.min[2] + 5.0);
    if above.abs() < eps {
        return None;
    }
    let v = m.velocity(t);
    let moving = v[0] != 0.0 || v[1] != 0.0;
    // Segment ends: velocity there depends on the side.
    for a in 0..2 {
        for s in m.axes[a].segments() {
            if (t - s.t0).abs() < eps || (t - s.t1).abs() < eps {
                return None;
            }
        }
    }
    Some(!(inside && above >= 0.0 && !moving))
}

/// [`reference`] for the 2 × 2 head of [`head`] with clearance `c`: inside when every tip's
/// square (2 + 2c wide around origin + (−4.5 + 9j, 4.5 − 9i)) lies strictly inside some opening,
/// brute force over every opening.
fn reference_head(scene: &Scene, m: &BodyMotion, t: f64) -> Option<bool> {
    let eps = 1e-6;
    let body = &scene.bodies[0];
    let c = body.clearance;
    let o = &scene.objects[0].aabb;
    let p = m.position(t);
    let b = body.shape.translated(p).inflated(c);
    let depth_all = depth(&b, o);
    if depth_all.abs() < eps {
        return None;
    }
    if depth_all < 0.0 {
        return Some(false);
    }
    let g = grid();
    let mut all_inside = true;
    for (ti, tj) in [(0.0, 0.0), (0.0, 1.0), (1.0, 0.0), (1.0, 1.0)] {
        let (tx, ty) = (p[0] - 4.5 + 9.0 * tj, p[1] + 4.5 - 9.0 * ti);
        let h = 1.0 + c;
        let mut inside = false;
        for r in 0..g.rows {
            for col in 0..g.columns {
                let cx = o.min[0] + 4.5 + 9.0 * f64::from(col);
                let cy = o.max[1] - 4.5 - 9.0 * f64::from(r);
                let margin = [
                    (tx - h) - (cx - 3.0),
                    (cx + 3.0) - (tx + h),
                    (ty - h) - (cy - 3.0),
                    (cy + 3.0) - (ty + h),
                ]
                .into_iter()
                .fold(f64::INFINITY, f64::min);
                if margin.abs() < eps {
                    return None;
                }
                inside |= margin > 0.0;
            }
        }
        all_inside &= inside;
    }
    let above = b.min[2] - (o.min[2] + 5.0);
    if above.abs() < eps {
        return None;
    }
    let v = m.velocity(t);
    let moving = v[0] != 0.0 || v[1] != 0.0;
    for a in 0..2 {
        for s in m.axes[a].segments() {
            if (t - s.t0).abs() < eps || (t - s.t1).abs() < eps {
                return None;
            }
        }
    }
    Some(!(all_inside && above >= 0.0 && !moving))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]
    #[test]
    fn a_head_s_openings_agree_with_dense_sampling(
        x in lateral_from(9.0),
        y in lateral_from(9.0),
        z in vertical(),
        clearance in prop_oneof![Just(0.0), 0.0f64..2.5],
        start in -0.5f64..1.0,
    ) {
        let s = head(clearance);
        let m = motion(x, y, z);
        let found = moments(&s, m.clone(), Window::from(start));
        for k in 0..=600 {
            let t = start + 3.5 * f64::from(k) / 600.0;
            let Some(collide) = reference_head(&s, &m, t) else { continue };
            let covered = found.iter().any(|c| c.contact <= t && t <= c.separation);
            prop_assert_eq!(collide, covered, "t = {}, moments {:?}", t, found);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]
    #[test]
    fn openings_agree_with_dense_sampling(
        x in lateral(),
        y in lateral(),
        z in vertical(),
        half in prop_oneof![1.0f64..2.9, 2.9f64..4.0],
        start in -0.5f64..1.0,
    ) {
        let s = deck(half, true);
        let m = motion(x, y, z);
        let found = moments(&s, m.clone(), Window::from(start));
        for k in 0..=600 {
            let t = start + 3.5 * f64::from(k) / 600.0;
            let Some(collide) = reference(&s, &m, t) else { continue };
            let covered = found.iter().any(|c| c.contact <= t && t <= c.separation);
            prop_assert_eq!(collide, covered, "t = {}, moments {:?}", t, found);
        }
    }
}
