//! Execution: a plan's new motion handed to motion controllers through the dispatcher (thesis
//! §3.1.7). Each body with own axes is one device; its own-axis segments become controller segments
//! (§2.4.7 Interpolation Formula, step width 1: the parameter is time) with start times relative to
//! the group's start, and all devices of one plan start together (§3.1.14 Synchronization).

use gantry_dispatch::{
    AxisKinematics, DeviceKinematics, DevicePlan, Dispatcher, InterpolationSegment, MoveOrder,
    MoveResult, SimConfig, SimulatedController, Start, TimedSegment,
};
use gantry_geometry::motion::BodyMotion;
use gantry_geometry::{Axis, Scene};

use crate::timeline::Timeline;

/// The own axes of a body, in the order its controller lists them.
pub(crate) fn own_axes(scene: &Scene, body: usize) -> Vec<Axis> {
    Axis::ALL
        .into_iter()
        .filter(|a| scene.bodies[body].axes[a.index()].is_some())
        .collect()
}

/// A simulated controller for every body with own axes, registered with `dispatcher` under the
/// body's id, starting at the scene's home.
pub(crate) fn add_simulated_devices(scene: &Scene, dispatcher: &Dispatcher) -> Result<(), String> {
    for (i, b) in scene.bodies.iter().enumerate() {
        let axes = own_axes(scene, i);
        if axes.is_empty() {
            continue;
        }
        let kin = DeviceKinematics::new(
            axes.iter()
                .map(|a| {
                    let l = b.axes[a.index()].expect("own axis");
                    AxisKinematics::new(a.name(), l.range, l.v_max, l.a_max)
                })
                .collect(),
        );
        let controller = SimulatedController::new(
            kin,
            dispatcher.clock().clone(),
            SimConfig {
                queue_capacity: 4,
                initial_position: Some(axes.iter().map(|a| b.home[a.index()]).collect()),
                fault: None,
            },
        )
        .map_err(|e| e.to_string())?;
        dispatcher
            .add_device(b.id.clone(), controller)
            .map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// The segments of `motion` after `from` as controller segments, start times relative to `from`.
fn axis_segments(motion: &BodyMotion, axis: Axis, from: f64) -> Vec<TimedSegment> {
    motion.axes[axis.index()]
        .segments()
        .iter()
        .filter(|s| s.t0 >= from - 1e-12 && s.duration() > 0.0)
        .map(|s| TimedSegment {
            start: (s.t0 - from).max(0.0),
            segment: InterpolationSegment {
                b: s.c[1],
                c: s.c[2],
                d: s.c[3],
                domain_end: s.duration(),
                step_width: 1.0,
            },
        })
        .collect()
}

/// Submits everything `after` adds to `before` (the motions of one plan) as one group starting at
/// clock time `at`. Returns one result per device that moves.
pub(crate) fn dispatch_difference(
    scene: &Scene,
    before: &Timeline,
    after: &Timeline,
    dispatcher: &Dispatcher,
    at: f64,
) -> Result<Vec<MoveResult>, String> {
    let mut orders = Vec::new();
    for (i, b) in scene.bodies.iter().enumerate() {
        let id = gantry_geometry::BodyId(i as u32);
        if before.own(id) == after.own(id) {
            continue;
        }
        let from = at;
        let mut plan = DevicePlan::new(b.id.clone());
        for (k, axis) in own_axes(scene, i).into_iter().enumerate() {
            let segs = axis_segments(after.own(id), axis, from);
            if !segs.is_empty() {
                plan = plan.with_axis(k, segs);
            }
        }
        if !plan.axes.is_empty() {
            orders.push(MoveOrder::new(plan));
        }
    }
    if orders.is_empty() {
        return Ok(Vec::new());
    }
    dispatcher
        .submit_group(orders, Start::At(at))
        .map_err(|e| e.to_string())
}
