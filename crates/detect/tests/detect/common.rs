//! Scene builders, random motion and box strategies, and independent reference checks shared by the
//! detect tests.

use gantry_detect::{CollisionMoment, Obstacle};
use gantry_geometry::motion::{AxisMotion, BodyMotion, Segment};
use gantry_geometry::{Aabb, AxisLimits, Body, BodyId, Object, Scene};
use proptest::prelude::*;

pub const LIMITS: AxisLimits = AxisLimits {
    range: [-10_000.0, 10_000.0],
    v_max: 1000.0,
    a_max: 5000.0,
};

/// A body with motors on every axis.
pub fn body(id: &str, parent: Option<u32>, mount: [f64; 3], min: [f64; 3], max: [f64; 3]) -> Body {
    Body {
        id: id.into(),
        parent: parent.map(BodyId),
        mount,
        shape: Aabb::from_corners(min, max),
        clearance: 0.0,
        axes: [Some(LIMITS); 3],
        home: [0.0; 3],
        gripper: false,
        channel: false,
        tip_grid: None,
        max_spacing: None,
        merged_range: [[0.0; 2]; 3],
    }
}

pub fn object(id: &str, min: [f64; 3], max: [f64; 3]) -> Object {
    Object {
        id: id.into(),
        aabb: Aabb::from_corners(min, max),
        movable: false,
        openings: None,
    }
}

pub fn scene(objects: Vec<Object>, bodies: Vec<Body>) -> Scene {
    let mut s = Scene {
        name: "test".into(),
        deck: Aabb::from_corners([-10_000.0; 3], [10_000.0; 3]),
        objects,
        bodies,
    };
    s.compute_merged_ranges();
    s
}

/// Constant velocity from `from` at `t0` to `to` at `t1`, resting outside.
pub fn linear(from: f64, to: f64, t0: f64, t1: f64) -> AxisMotion {
    AxisMotion::new(vec![Segment::new(
        t0,
        t1,
        [from, (to - from) / (t1 - t0), 0.0, 0.0],
    )])
    .unwrap()
}

pub fn constant(v: f64) -> AxisMotion {
    AxisMotion::constant(v)
}

pub fn motion(x: AxisMotion, y: AxisMotion, z: AxisMotion) -> BodyMotion {
    BodyMotion::from_axes([x, y, z])
}

/// Depth of overlap of two boxes: > 0 when they overlap strictly (independent of the solver).
pub fn depth(a: &Aabb, b: &Aabb) -> f64 {
    (0..3)
        .map(|i| (b.max[i] - a.min[i]).min(a.max[i] - b.min[i]))
        .fold(f64::INFINITY, f64::min)
}

/// The moment covering time `t` for this pair, if any.
pub fn covering(
    moments: &[CollisionMoment],
    body: BodyId,
    obstacle: Obstacle,
    t: f64,
    slack: f64,
) -> bool {
    moments.iter().any(|m| {
        m.body == body
            && m.obstacle == obstacle
            && m.contact - slack <= t
            && t <= m.separation + slack
    })
}

/// A random axis motion: mostly a continuous piecewise cubic (1–3 segments over [0, 2]), sometimes
/// one straight segment or a constant (the detector's closed-form linear path).
pub fn axis_motion() -> impl Strategy<Value = AxisMotion> {
    prop_oneof![
        3 => cubic_motion(),
        1 => (-150.0f64..150.0, -200.0f64..200.0, 0.0f64..1.0, 0.2f64..1.5).prop_map(
            |(p, v, t0, len)| AxisMotion::new(vec![Segment::new(t0, t0 + len, [p, v, 0.0, 0.0])])
                .unwrap()
        ),
        1 => (-150.0f64..150.0).prop_map(AxisMotion::constant),
    ]
}

/// A continuous random piecewise cubic: 1–3 segments over [0, 2].
pub fn cubic_motion() -> impl Strategy<Value = AxisMotion> {
    (
        -150.0f64..150.0,
        prop::collection::vec(
            (
                0.2f64..1.0,
                -200.0f64..200.0,
                -150.0f64..150.0,
                -80.0f64..80.0,
            ),
            1..4,
        ),
    )
        .prop_map(|(start, segs)| {
            let mut t = 0.0;
            let mut p = start;
            let mut out = Vec::new();
            for (len, c1, c2, c3) in segs {
                let s = Segment::new(t, t + len, [p, c1, c2, c3]);
                p = s.end_position();
                t += len;
                out.push(s);
            }
            AxisMotion::new(out).unwrap()
        })
}

/// Three random axis motions.
pub fn body_motion() -> impl Strategy<Value = BodyMotion> {
    prop::array::uniform3(axis_motion()).prop_map(BodyMotion::from_axes)
}

/// A random box of size 10–200 per axis near the origin.
pub fn cuboid() -> impl Strategy<Value = Aabb> {
    (
        prop::array::uniform3(-200.0f64..200.0),
        prop::array::uniform3(10.0f64..200.0),
    )
        .prop_map(|(min, size)| {
            Aabb::from_corners(min, [min[0] + size[0], min[1] + size[1], min[2] + size[2]])
        })
}
