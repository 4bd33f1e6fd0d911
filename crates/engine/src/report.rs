//! The trajectory report (`gantry.trajectory/1`, `docs/trajectory-format.md`): everything a plan makes
//! the deck do, as plain data another program can verify independently.

use std::collections::BTreeMap;

use gantry_geometry::motion::{AxisMotion, BodyMotion, Segment};
use gantry_geometry::{Axis, Scene};
use serde::{Deserialize, Serialize};

/// Schema identifier written into every report.
pub const SCHEMA: &str = "gantry.trajectory/1";

/// A box as `{min, max}`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoxJson {
    /// Minimum corner.
    pub min: [f64; 3],
    /// Maximum corner.
    pub max: [f64; 3],
}

/// A passive object.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectJson {
    /// Identifier.
    pub id: String,
    /// Minimum corner (of a carried object: where it is at t = 0).
    pub min: [f64; 3],
    /// Maximum corner (of a carried object: where it is at t = 0).
    pub max: [f64; 3],
    /// For an object a gripper takes: its minimum corner per axis over `[0, makespan]`, segments
    /// like a body's `origin` (its size stays `max − min`). Absent for an object that never moves.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub origin: Option<BTreeMap<String, Vec<SegmentJson>>>,
    /// Every time a gripper holds it, in time order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub carried: Vec<CarryJson>,
    /// Exemptions without a hold, in time order: a gripper's chain inside the object's box after a
    /// stop took its grip back or cut its way up, until the engine's retreat straight up has taken
    /// it out. Absent when there are none (every report before them stays valid).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub fingers: Vec<FingersJson>,
    /// Its opening grid (wells, tip spots), relative to its box as in the scene file; a channel may
    /// enter it from above while the object is static (never carried). Absent for a solid box.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub openings: Option<gantry_geometry::OpeningGrid>,
}

/// An exemption without a hold (`objects[].fingers`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FingersJson {
    /// The gripper body.
    pub by: String,
    /// `[t0, t1]`: the gripper's chain may overlap the object's box then, while the object rests
    /// and the gripper's absolute x and y stay where they are (it only goes down, brakes, waits or
    /// backs out straight up).
    pub exempt: [f64; 2],
}

/// One hold of an object by a gripper (`take` … `free`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CarryJson {
    /// The gripper body.
    pub by: String,
    /// When the gripper closes on the object; from then on it moves rigidly with the gripper (s).
    pub from: f64,
    /// When the gripper lets go; `None` if it still holds the object at the end of the report.
    pub until: Option<f64>,
    /// The interval in which the gripper's chain may overlap the object's box: the way down to
    /// grip it, the hold, and the way up after letting go (boxes cannot model fingers around a
    /// plate). Outside it, and for every other body at all times, the object is an obstacle.
    pub exempt: [f64; 2],
}

/// An own axis of a body.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AxisJson {
    /// Own-axis range.
    pub range: [f64; 2],
    /// Maximum speed.
    pub v_max: f64,
    /// Maximum acceleration.
    pub a_max: f64,
}

/// One polynomial piece `p(t) = c0 + c1 τ + c2 τ² + c3 τ³`, `τ = t − t0`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SegmentJson {
    /// Start time (s).
    pub t0: f64,
    /// End time (s).
    pub t1: f64,
    /// Coefficients.
    pub c: [f64; 4],
}

/// A body with its absolute origin over time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BodyJson {
    /// Identifier.
    pub id: String,
    /// Parent identifier.
    pub parent: Option<String>,
    /// Mount offset.
    pub mount: [f64; 3],
    /// Box relative to its origin.
    #[serde(rename = "box")]
    pub shape: BoxJson,
    /// Safety clearance.
    pub clearance: f64,
    /// Own axes by name.
    pub axes: BTreeMap<String, AxisJson>,
    /// Absolute origin per axis name, contiguous segments over `[0, makespan]`.
    pub origin: BTreeMap<String, Vec<SegmentJson>>,
    /// In a live engine's reports, when a controller on the body's chain drifted and the engine
    /// took the real position as truth: how far (mm) the body may stand off where the plan put
    /// it, which its clearance absorbs (a checker grows its box by `clearance − drift`, at least 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drift: Option<f64>,
    /// A pipetting channel (it may enter objects' openings); absent when false.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub channel: bool,
    /// A multi-channel head's tips (the MCA96): it may enter objects' openings with all of them at
    /// once (`docs/trajectory-format.md`); absent for every other body.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tip_grid: Option<gantry_geometry::TipGrid>,
    /// Every tip the channel has had on, in time order (issue 17); absent when none.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub tips: Vec<TipJson>,
}

/// One tip on a channel: from `from` its box's bottom goes down linearly by `extension` over `fit`
/// seconds (the tip going on) and stays there; from `until` (`null`: still on at the end) it comes
/// back up linearly over `fit` seconds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TipJson {
    /// When the tip starts to go on (s).
    pub from: f64,
    /// When it starts to come off (s), `None` while it is still on.
    pub until: Option<f64>,
    /// How far it reaches below the channel's box (mm): tip length minus fitting depth.
    pub extension: f64,
    /// How long going on and coming off take (s).
    pub fit: f64,
}

/// One resolved statement.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MoveJson {
    /// The statement's text.
    pub request: String,
    /// The addressed device.
    pub device: String,
    /// Absolute targets per axis name.
    pub target: BTreeMap<String, f64>,
    /// Start of its motion (s).
    pub start: f64,
    /// End of its motion (s).
    pub end: f64,
    /// For a step of `take`, `free` or a transfer (`move plate_1, site_2`): which step, e.g.
    /// `approach`, `grip`, `lift`, `carry`, `lower`, `release`, `retreat`. Absent for a plain move.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step: Option<String>,
    /// In a report of what ran: how the statement ended. Absent in a plan (every planned move is
    /// to reach its target).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub outcome: Option<Outcome>,
    /// In a report of what ran: why a statement did not reach its target.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// In a report of what ran: the device's absolute origin where the statement ended.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position: Option<[f64; 3]>,
    /// In a report of what ran: how far (mm) the device's end is off its target because its
    /// controller reported a drift the engine took as truth; the target holds within this.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tolerance: Option<f64>,
}

/// How a statement ended, in a report of what ran (`moves[].outcome`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Outcome {
    /// It reached its target.
    Done,
    /// Its caller aborted it; its device braked and stayed where it came to rest.
    Aborted,
    /// It failed on the controllers (a fault), or could not be carried on (the reason says why).
    Failed,
    /// It was never run: refused when its time came (the reason says why).
    Refused,
}

impl Outcome {
    /// The word the report uses.
    pub fn word(self) -> &'static str {
        match self {
            Outcome::Done => "done",
            Outcome::Aborted => "aborted",
            Outcome::Failed => "failed",
            Outcome::Refused => "refused",
        }
    }
}

/// The whole report.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryReport {
    /// Always [`SCHEMA`].
    pub schema: String,
    /// End of the last motion (s).
    pub makespan: f64,
    /// The deck box.
    pub deck: BoxJson,
    /// Passive objects.
    pub objects: Vec<ObjectJson>,
    /// Every body.
    pub bodies: Vec<BodyJson>,
    /// Every statement planned.
    pub moves: Vec<MoveJson>,
}

/// An axis motion as contiguous segments covering exactly `[0, makespan]`.
pub(crate) fn cover(m: &AxisMotion, makespan: f64) -> Vec<SegmentJson> {
    let seg = |s: &Segment| SegmentJson {
        t0: s.t0,
        t1: s.t1,
        c: s.c,
    };
    let hold = |t0: f64, t1: f64, v: f64| SegmentJson {
        t0,
        t1,
        c: [v, 0.0, 0.0, 0.0],
    };
    let segments = m.segments();
    if segments.is_empty() {
        return vec![hold(0.0, makespan, m.position(0.0))];
    }
    let mut out = Vec::with_capacity(segments.len() + 2);
    let first = segments[0];
    if first.t0 > 0.0 {
        out.push(hold(0.0, first.t0, first.start_position()));
    }
    for s in segments {
        if s.t1 <= 0.0 || s.t0 >= makespan {
            continue;
        }
        let mut j = seg(s);
        if j.t0 < 0.0 {
            // Re-express from t = 0 (never happens for engine plans, which start at t >= 0).
            j = seg(&s.rebased(0.0, s.t1));
        }
        j.t1 = j.t1.min(makespan);
        out.push(j);
    }
    let end = out.last().map_or(0.0, |s| s.t1);
    if end < makespan || out.is_empty() {
        out.push(hold(end, makespan, m.position(makespan)));
    }
    out
}

pub(crate) fn body_jsons(scene: &Scene, absolute: &[BodyMotion], makespan: f64) -> Vec<BodyJson> {
    scene
        .bodies
        .iter()
        .zip(absolute)
        .map(|(b, m)| BodyJson {
            id: b.id.clone(),
            parent: b.parent.map(|p| scene.body(p).id.clone()),
            mount: b.mount,
            shape: BoxJson {
                min: b.shape.min,
                max: b.shape.max,
            },
            clearance: b.clearance,
            drift: None,
            channel: b.channel,
            tip_grid: b.tip_grid,
            tips: Vec::new(),
            axes: Axis::ALL
                .into_iter()
                .filter_map(|a| {
                    b.axis(a).map(|l| {
                        (
                            a.name().to_owned(),
                            AxisJson {
                                range: l.range,
                                v_max: l.v_max,
                                a_max: l.a_max,
                            },
                        )
                    })
                })
                .collect(),
            origin: Axis::ALL
                .into_iter()
                .map(|a| (a.name().to_owned(), cover(&m.axes[a.index()], makespan)))
                .collect(),
        })
        .collect()
}
