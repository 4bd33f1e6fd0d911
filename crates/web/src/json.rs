//! The API's JSON shapes that are not the engine's own (`docs/api.md` documents each): the scene as
//! a client needs it to draw the deck and to complete requests, one move with its status and
//! outcome, and a spline with its polynomials in the thesis' notation.

use gantry_engine::{LiveEngine, MoveFailure, MoveStatus, StatementId};
use gantry_geometry::{Axis, Scene};
use gantry_spline::CubicSpline;
use serde::Serialize;
use serde_json::{json, Value};

/// The request language's words, for completion (§6.2.2): commands and keywords.
pub(crate) const COMMANDS: [&str; 3] = ["move", "take", "free"];
/// Keywords every move takes besides its axes.
pub(crate) const KEYWORDS: [&str; 3] = ["speed", "accel", "priority"];

/// The scene: deck, bodies (with the axes each can be moved on, its own or its ancestors'),
/// objects, and the language's words.
pub(crate) fn scene(scene: &Scene) -> Value {
    let home = scene.home_state();
    let bodies: Vec<Value> = scene
        .body_ids()
        .map(|b| {
            let body = scene.body(b);
            let root = scene.chain(b).last().unwrap_or(b);
            let movable: Vec<&str> = Axis::ALL
                .into_iter()
                .filter(|a| scene.chain(b).any(|c| scene.body(c).axis(*a).is_some()))
                .map(Axis::name)
                .collect();
            let axes: serde_json::Map<String, Value> = Axis::ALL
                .into_iter()
                .filter_map(|a| {
                    body.axis(a).map(|l| {
                        (
                            a.name().to_owned(),
                            json!({"range": l.range, "v_max": l.v_max, "a_max": l.a_max}),
                        )
                    })
                })
                .collect();
            json!({
                "id": body.id,
                "parent": body.parent.map(|p| scene.body(p).id.clone()),
                "root": scene.body(root).id,
                "box": {"min": body.shape.min, "max": body.shape.max},
                "clearance": body.clearance,
                "axes": axes,
                "movable": movable,
                "reach": {
                    "x": body.merged_range[0], "y": body.merged_range[1], "z": body.merged_range[2]
                },
                "gripper": body.gripper,
                "home": scene.absolute_origin(b, &home),
            })
        })
        .collect();
    let objects: Vec<Value> = scene
        .objects
        .iter()
        .map(|o| json!({"id": o.id, "min": o.aabb.min, "max": o.aabb.max, "movable": o.movable}))
        .collect();
    json!({
        "name": scene.name,
        "unit": "mm",
        "deck": {"min": scene.deck.min, "max": scene.deck.max},
        "bodies": bodies,
        "objects": objects,
        "language": {"commands": COMMANDS, "keywords": KEYWORDS},
    })
}

/// One move as the API shows it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub(crate) struct Move {
    /// The statement's number.
    pub id: u64,
    /// Its text.
    pub request: String,
    /// `waiting`, `running`, `paused`, `held`, `done`, `aborted` or `failed`.
    pub state: gantry_engine::MoveState,
    /// Planned start and end of its motion (clock s), while it has motion.
    pub window: Option<[f64; 2]>,
    /// Why it is held, or why it did not reach its target.
    pub reason: Option<String>,
    /// Once it has ended: the device it moved, when it ended and where the device came to rest.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub result: Option<Ended>,
}

/// How a move ended.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub(crate) struct Ended {
    /// The device (for a transfer: the gripper the engine chose).
    pub device: String,
    /// Clock time its motion began (done moves only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub started: Option<f64>,
    /// Clock time it ended.
    pub time: f64,
    /// The device's absolute origin where it came to rest (mm); `None` when no device stood
    /// anywhere for it (a transfer aborted before a gripper was chosen).
    pub position: Option<[f64; 3]>,
}

impl Move {
    /// The move `id` of `live` with `status`, and its outcome once it has one.
    pub fn of(live: &LiveEngine, id: StatementId, request: String, status: MoveStatus) -> Move {
        let result = live
            .handle(id)
            .and_then(|h| h.try_outcome())
            .and_then(|o| match o {
                Ok(d) => Some(Ended {
                    device: d.device,
                    started: Some(d.started),
                    time: d.finished,
                    position: finite(d.position),
                }),
                Err(MoveFailure::Aborted {
                    device,
                    time,
                    position,
                    ..
                })
                | Err(MoveFailure::Failed {
                    device,
                    time,
                    position,
                    ..
                }) => Some(Ended {
                    device,
                    started: None,
                    time,
                    position: finite(position),
                }),
                Err(_) => None,
            });
        Move {
            id: id.0,
            request,
            state: status.state,
            window: status.window,
            reason: status.reason.map(|r| r.to_string()),
            result,
        }
    }
}

/// A position JSON can carry: the engine reports NaN coordinates for a device that never stood
/// anywhere.
fn finite(p: [f64; 3]) -> Option<[f64; 3]> {
    p.iter().all(|v| v.is_finite()).then_some(p)
}

/// Every move of `live`, in submission order.
pub(crate) fn moves(live: &LiveEngine) -> Vec<Move> {
    live.moves()
        .into_iter()
        .map(|(id, text, status)| Move::of(live, id, text, status))
        .collect()
}

/// At most this many samples of the curve are sent for a plot (spread over the pieces).
const CURVE_SAMPLES: usize = 2000;

/// A spline for the Spline Tool: the points sorted by x, each polynomial `S_i` with its
/// coefficients and its line in the thesis' notation, and the curve sampled for plotting.
pub(crate) fn spline(points: &[(f64, f64)], spline: &CubicSpline) -> Value {
    let mut sorted = points.to_vec();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let was_sorted = points.windows(2).all(|w| w[0].0 <= w[1].0);
    let text = spline.to_string();
    let lines: Vec<&str> = text.lines().collect();
    let segments = spline.segments();
    let per = (CURVE_SAMPLES / segments.len().max(1)).clamp(2, 64);
    let mut curve: Vec<[f64; 2]> = Vec::with_capacity(segments.len() * per + 1);
    for s in segments {
        for k in 0..per {
            let x = s.x0 + s.width() * k as f64 / per as f64;
            curve.push([x, s.value(x)]);
        }
    }
    if let Some(last) = segments.last() {
        curve.push([last.x1, last.value(last.x1)]);
    }
    let polynomials: Vec<Value> = segments
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let line = lines.get(i).copied().unwrap_or_default();
            json!({
                "name": format!("S_{i}"),
                "x0": s.x0, "x1": s.x1, "a": s.a, "b": s.b, "c": s.c, "d": s.d,
                "text": line,
            })
        })
        .collect();
    json!({
        "count": points.len(),
        "points": sorted.iter().map(|p| [p.0, p.1]).collect::<Vec<_>>(),
        "sorted": !was_sorted,
        "polynomials": polynomials,
        "curve": curve,
    })
}
