//! What ran, as a trajectory report: the simulated controllers' logs turned back into each body's
//! own motion, composed into absolute motion and carried objects exactly as a plan is, so the same
//! independent checker judges what the controllers did.
//!
//! A plan that is right but is not what the controllers do is a crash; so this report is made from
//! the logs alone (the segments each axis executed, cut short where a stop cut them, and the
//! braking that followed), never from the engine's timeline. Only the holds (which gripper had
//! which object when) and the statements' outcomes come from the engine's bookkeeping.

use std::collections::BTreeMap;

use gantry_dispatch::ExecutedSegment;
use gantry_geometry::motion::{AxisMotion, BodyMotion, Segment};
use gantry_geometry::Axis;

use super::{LiveState, Phase, Shared};
use crate::error::InternalError;
use crate::execute::own_axes;
use crate::report::{MoveJson, Outcome, TrajectoryReport};
use crate::{Action, EngineError};

fn internal(detail: impl Into<InternalError>) -> EngineError {
    detail.into().for_request("")
}

/// One own axis as it ran, from its log entries (time order), starting at `home` at t = 0.
fn axis_as_run(entries: &[&ExecutedSegment], home: f64) -> Result<AxisMotion, EngineError> {
    let mut segments: Vec<Segment> = Vec::with_capacity(entries.len() + 1);
    let mut t = 0.0;
    let mut p = home;
    for e in entries {
        if e.end_time <= e.start_time {
            continue;
        }
        if e.start_time < t - 1e-9 {
            return Err(internal(InternalError::LogOverlap {
                axis: e.axis,
                start: e.start_time,
                previous_end: t,
            }));
        }
        if e.start_time > t {
            segments.push(Segment::constant(t, e.start_time, p));
            t = e.start_time;
        }
        // Continue exactly where the previous piece ended (sums of durations differ by ulps).
        let mut c = e.time_polynomial();
        let shift = t - e.start_time;
        if shift != 0.0 {
            c = gantry_geometry::motion::poly_rebased(&c, shift);
        }
        segments.push(Segment::new(t, e.end_time, c));
        t = e.end_time;
        p = e.end_position;
    }
    if segments.is_empty() {
        return Ok(AxisMotion::constant(home));
    }
    AxisMotion::new(segments).map_err(internal)
}

pub(super) fn report(shared: &Shared, st: &LiveState) -> Result<TrajectoryReport, EngineError> {
    let scene = &shared.engine.scene;
    let home = scene.home_state();
    let mut owns: Vec<BodyMotion> = home
        .axis_values
        .iter()
        .map(|v| BodyMotion::stationary(*v))
        .collect();
    for (b, sim) in &shared.sims {
        let axes = own_axes(scene, b.index());
        let log = sim.log();
        for (k, a) in axes.iter().enumerate() {
            let mut entries: Vec<&ExecutedSegment> = log.iter().filter(|e| e.axis == k).collect();
            entries.sort_by(|x, y| x.start_time.total_cmp(&y.start_time));
            owns[b.index()].axes[a.index()] =
                axis_as_run(&entries, home.axis_values[b.index()][a.index()])?;
        }
    }
    let tl = st.tl.with_motions(scene, owns).map_err(internal)?;
    let moves = st.stmts.iter().map(|s| entry(shared, s)).collect();
    Ok(crate::report_with_moves(scene, &tl, moves))
}

/// One `moves[]` entry per statement: what it asked for, how it ended and where its device was.
pub(super) fn entry(shared: &Shared, s: &super::Stmt) -> MoveJson {
    let scene = &shared.engine.scene;
    let device = s
        .device
        .map_or_else(String::new, |d| scene.body(d).id.clone());
    let target: BTreeMap<String, f64> = match &s.statement.action {
        Action::Move { targets, .. } => Axis::ALL
            .into_iter()
            .filter_map(|a| targets[a.index()].map(|v| (a.name().to_owned(), v)))
            .collect(),
        // A take, free or transfer ends with its last step's target.
        _ => s
            .records
            .last()
            .map(|r| r.target.clone())
            .unwrap_or_default(),
    };
    let (outcome, end, position, reason) = match (&s.phase, &s.end) {
        (Phase::Ended(o), Some((t, p, r))) => {
            (Some(*o), *t, Some(*p), r.as_ref().map(|r| r.to_string()))
        }
        _ => (None, s.window[1], None, None),
    };
    let start = s.started.unwrap_or(s.window[0]).min(end);
    MoveJson {
        request: s.statement.text.clone(),
        device,
        target,
        start,
        end,
        step: None,
        outcome,
        reason,
        position: position.filter(|p| p.iter().all(|v| v.is_finite())),
        tolerance: (s.tolerance > 0.0).then_some(s.tolerance),
    }
}

/// A refused script line as a `moves[]` entry of a report of what ran.
pub(crate) fn refused_entry(request: &str, device: &str, at: f64, reason: &str) -> MoveJson {
    MoveJson {
        request: request.to_owned(),
        device: device.to_owned(),
        target: BTreeMap::new(),
        start: at,
        end: at,
        step: None,
        outcome: Some(Outcome::Refused),
        reason: Some(reason.to_owned()),
        position: None,
        tolerance: None,
    }
}
