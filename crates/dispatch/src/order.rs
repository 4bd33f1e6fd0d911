//! What callers hand the dispatcher besides a plan: how to replan on resume ([`Replanner`]), when
//! a group starts ([`Start`]), and the dispatcher's own settings.
//!
//! The replanner is behaviour supplied by the engine (the dispatcher plans nothing, §3.1.7), so
//! it travels next to the plain-data [`DevicePlan`] in a [`MoveOrder`] rather than inside it.

use std::fmt;
use std::time::Duration;

use crate::event::MoveId;
use crate::plan::{AxisPlan, DevicePlan};

/// What a replanner is asked when a paused move resumes.
#[derive(Clone, Debug, PartialEq)]
pub struct ReplanRequest {
    /// The paused move.
    pub id: MoveId,
    /// Its device.
    pub device: String,
    /// Where the device rests after braking from the pause, per axis.
    pub position: Vec<f64>,
    /// Clock time from which the device braked for the pause.
    pub paused_at: f64,
    /// Clock time now (the new route starts now).
    pub now: f64,
}

/// Plans the rest of a paused move (§3.1.14 Continue). The dispatcher plans nothing itself: the
/// engine, which knows the target and the scene, supplies one of these at submit.
///
/// The returned axis plans start at the resume instant and are relative to the rest position the
/// device braked to.
/// Closures `FnMut(&ReplanRequest) -> Result<Vec<AxisPlan>, String>` are replanners.
pub trait Replanner: Send {
    /// A route from `request.position` to the move's target, or why there is none.
    fn replan(&mut self, request: &ReplanRequest) -> Result<Vec<AxisPlan>, String>;
}

impl<F> Replanner for F
where
    F: FnMut(&ReplanRequest) -> Result<Vec<AxisPlan>, String> + Send,
{
    fn replan(&mut self, request: &ReplanRequest) -> Result<Vec<AxisPlan>, String> {
        self(request)
    }
}

/// One device's move as submitted: its plan and, optionally, how to replan it on resume.
pub struct MoveOrder {
    pub(crate) plan: DevicePlan,
    pub(crate) replanner: Option<Box<dyn Replanner>>,
}

impl fmt::Debug for MoveOrder {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("MoveOrder")
            .field("plan", &self.plan)
            .field("replanner", &self.replanner.is_some())
            .finish()
    }
}

impl MoveOrder {
    /// An order without replanner (it can be paused and aborted, not resumed).
    pub fn new(plan: DevicePlan) -> Self {
        Self {
            plan,
            replanner: None,
        }
    }

    /// Attaches the replanner used by [`MoveResult::resume`](crate::MoveResult::resume).
    pub fn with_replanner(mut self, replanner: impl Replanner + 'static) -> Self {
        self.replanner = Some(Box::new(replanner));
        self
    }

    /// The plan.
    pub fn plan(&self) -> &DevicePlan {
        &self.plan
    }
}

impl From<DevicePlan> for MoveOrder {
    fn from(plan: DevicePlan) -> Self {
        Self::new(plan)
    }
}

/// When a group starts.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Start {
    /// As soon as every member device is free (not owned by a move, and at rest after any
    /// braking) and configured.
    #[default]
    Now,
    /// Not before this clock instant (e.g. the time the engine planned against), and otherwise
    /// as for [`Start::Now`].
    At(f64),
    /// Exactly at this clock instant, for motion the engine planned with absolute times: the
    /// group is launched as soon as every member device is free (possibly well before the
    /// instant; a device may still brake, if it is at rest by then), its first segments are
    /// queued and every controller is started with this instant, so the devices move off
    /// exactly then even on a real-time clock. If at launch the present is already past the
    /// instant (by more than 1 ns), or a member device brakes past it, the whole group fails
    /// with [`MoveError::MissedStart`](crate::MoveError::MissedStart): it never starts late.
    /// The moves report [`DispatchState::Waiting`](crate::DispatchState::Waiting) and `Started` only
    /// when the instant comes.
    Exactly(f64),
}

/// Settings of a [`Dispatcher`](crate::Dispatcher).
#[derive(Clone, Debug, PartialEq)]
pub struct DispatcherConfig {
    /// How often to look at a busy controller that cannot say when its status will next change
    /// ([`ControllerStatus::next_change`](crate::ControllerStatus::next_change) is `None`), in
    /// clock time. Simulated controllers always say, so this only matters for hardware drivers.
    /// At least 1 ms is used.
    pub poll_interval: Duration,
}

impl Default for DispatcherConfig {
    fn default() -> Self {
        Self {
            poll_interval: Duration::from_millis(10),
        }
    }
}
