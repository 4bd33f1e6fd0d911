//! What the engine hands the dispatcher: per device, per axis, polynomial segments with start
//! times (thesis §3.1.7: "set of waypoints which must be followed", here already in the
//! controller format of §2.4.7).
//!
//! Controllers do not know start times: they run queued segments back to back. So a plan is
//! checked once, up front (finite numbers, known axes, no overlaps — bad input never reaches a
//! device), and turned into a gap-free per-axis queue in which every wait becomes a hold segment
//! (`b = c = d = 0`), which any controller executes as "stay where you are for this long".

use std::collections::VecDeque;

use gantry_spline::controller::InterpolationSegment;
use serde::{Deserialize, Serialize};

use crate::controller::{segment_problem, DeviceKinematics};
use crate::error::DispatchError;

/// One segment and the time it should begin, in seconds after the move starts.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TimedSegment {
    /// Seconds after the move's start instant.
    pub start: f64,
    /// The polynomial, relative to the axis position at `start`.
    pub segment: InterpolationSegment,
}

/// The segments of one axis, in time order and not overlapping; gaps are holds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AxisPlan {
    /// Axis number in the device's [`DeviceKinematics`].
    pub axis: usize,
    /// Segments in time order.
    pub segments: Vec<TimedSegment>,
}

/// Everything one device does in one move. Axes that are not listed keep still.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DevicePlan {
    /// Device name as registered with [`Dispatcher::add_device`](crate::Dispatcher::add_device).
    pub device: String,
    /// Per-axis segment lists.
    pub axes: Vec<AxisPlan>,
}

impl DevicePlan {
    /// A plan for `device` with no axes yet.
    pub fn new(device: impl Into<String>) -> Self {
        Self {
            device: device.into(),
            axes: Vec::new(),
        }
    }

    /// Adds the segments of one axis.
    pub fn with_axis(mut self, axis: usize, segments: Vec<TimedSegment>) -> Self {
        self.axes.push(AxisPlan { axis, segments });
        self
    }

    /// Adds segments that follow each other without gaps, starting at 0.
    pub fn with_contiguous_axis(self, axis: usize, segments: &[InterpolationSegment]) -> Self {
        let mut start = 0.0;
        let timed = segments
            .iter()
            .map(|&segment| {
                let t = TimedSegment { start, segment };
                start += segment.duration();
                t
            })
            .collect();
        self.with_axis(axis, timed)
    }
}

/// A hold: stay put for `duration` seconds.
pub(crate) fn hold(duration: f64) -> InterpolationSegment {
    InterpolationSegment {
        b: 0.0,
        c: 0.0,
        d: 0.0,
        domain_end: duration,
        step_width: 1.0,
    }
}

/// A controller segment with the index of the plan segment it came from (`None` for holds).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Feed {
    pub(crate) segment: InterpolationSegment,
    pub(crate) plan_index: Option<usize>,
}

/// A checked plan, as gap-free controller queues per device axis.
#[derive(Clone, Debug)]
pub(crate) struct Expanded {
    pub(crate) feeds: Vec<VecDeque<Feed>>,
    /// Seconds from start until the last axis finishes.
    pub(crate) duration: f64,
}

/// Checks `plan` against the device's axes and expands it (holds inserted for gaps).
pub(crate) fn expand(
    plan: &DevicePlan,
    kinematics: &DeviceKinematics,
) -> Result<Expanded, DispatchError> {
    let device = || plan.device.clone();
    let axes = kinematics.axes.len();
    let mut feeds: Vec<VecDeque<Feed>> = vec![VecDeque::new(); axes];
    let mut seen = vec![false; axes];
    let mut duration: f64 = 0.0;
    let mut any = false;
    for axis_plan in &plan.axes {
        let axis = axis_plan.axis;
        if axis >= axes {
            return Err(DispatchError::UnknownAxis {
                device: device(),
                axis,
                axes,
            });
        }
        if std::mem::replace(&mut seen[axis], true) {
            return Err(DispatchError::DuplicateAxis {
                device: device(),
                axis,
            });
        }
        let queue = &mut feeds[axis];
        let mut end = 0.0;
        for (index, timed) in axis_plan.segments.iter().enumerate() {
            if let Some(reason) = segment_problem(&timed.segment) {
                return Err(DispatchError::InvalidSegment {
                    device: device(),
                    axis,
                    index,
                    reason,
                });
            }
            if !(timed.start.is_finite() && timed.start >= 0.0) {
                return Err(DispatchError::InvalidStart {
                    device: device(),
                    axis,
                    index,
                    start: timed.start,
                });
            }
            // Planners add durations in floating point; a nanosecond-scale mismatch is a joint,
            // not an overlap or a gap.
            let tolerance = 1e-9 * (1.0 + end);
            let gap = timed.start - end;
            if gap < -tolerance {
                return Err(DispatchError::OverlappingSegments {
                    device: device(),
                    axis,
                    index,
                    overlap: -gap,
                });
            }
            if gap > tolerance {
                queue.push_back(Feed {
                    segment: hold(gap),
                    plan_index: None,
                });
                end = timed.start;
            }
            queue.push_back(Feed {
                segment: timed.segment,
                plan_index: Some(index),
            });
            end += timed.segment.duration();
            any = true;
        }
        duration = duration.max(end);
    }
    if !any {
        return Err(DispatchError::EmptyPlan { device: device() });
    }
    Ok(Expanded { feeds, duration })
}
