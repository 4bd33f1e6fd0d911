//! Dispatch events: a live feed of what every move is doing, for the engine (to react to faults)
//! and for UIs (to draw progress) without polling each [`MoveResult`](crate::MoveResult).
//!
//! Events are sent in the order the dispatcher processes them, which on a
//! [`VirtualClock`](crate::VirtualClock) makes the whole sequence deterministic.

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::controller::ControllerFault;

/// Identifies one move (one device's statement of a request) for the life of a dispatcher.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct MoveId(pub u64);

impl fmt::Display for MoveId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "move #{}", self.0)
    }
}

/// Something that happened to a move, with the clock time it happened at.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[non_exhaustive]
pub enum DispatchEvent {
    /// The move was accepted and waits for its device, its group or its start instant.
    Submitted {
        /// The move.
        id: MoveId,
        /// Its device.
        device: String,
        /// Clock time of the submit.
        time: f64,
    },
    /// The device's controller was configured and started.
    Started {
        /// The move.
        id: MoveId,
        /// Its device.
        device: String,
        /// Start instant (shared by every member of a group).
        time: f64,
    },
    /// A plan segment finished on its axis (holds inserted for gaps are not reported).
    SegmentDone {
        /// The move.
        id: MoveId,
        /// Its device.
        device: String,
        /// Axis number.
        axis: usize,
        /// Index of the segment in the axis list of the plan that was running.
        index: usize,
        /// Clock time at which the dispatcher saw it finish.
        time: f64,
    },
    /// The move was paused; the device stands at `position`.
    Paused {
        /// The move.
        id: MoveId,
        /// Its device.
        device: String,
        /// Clock time of the stop.
        time: f64,
        /// Where the device stopped.
        position: Vec<f64>,
    },
    /// A paused move was replanned and runs again; segment indices now refer to the new plan.
    Resumed {
        /// The move.
        id: MoveId,
        /// Its device.
        device: String,
        /// Clock time of the new start.
        time: f64,
    },
    /// The move reached its target.
    Finished {
        /// The move.
        id: MoveId,
        /// Its device.
        device: String,
        /// Clock time at which it ended.
        time: f64,
        /// Final position.
        position: Vec<f64>,
    },
    /// The controller faulted during the move.
    Faulted {
        /// The move.
        id: MoveId,
        /// Its device.
        device: String,
        /// The controller's report.
        fault: ControllerFault,
    },
    /// The move ended without reaching its target for another reason (abort, engine pause,
    /// refused segment, failed replanning, group failure, shutdown).
    Failed {
        /// The move.
        id: MoveId,
        /// Its device.
        device: String,
        /// Clock time.
        time: f64,
        /// The error's message.
        reason: String,
    },
}
