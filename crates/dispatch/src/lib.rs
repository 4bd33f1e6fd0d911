//! gantry-dispatch: runs planned moves on motion controllers, asynchronously (thesis §3.1.7 Move
//! Dispatcher, §3.1.9 Motion Controller, §3.1.14 Move Result).
//!
//! The engine plans; this crate executes. A plan ([`DevicePlan`]) is, per device axis, a list of
//! polynomial segments in the controller format of §2.4.7 ([`InterpolationSegment`]) with start
//! times. [`Dispatcher::submit`] checks it and returns a [`MoveResult`] at once; the dispatcher
//! then feeds each [`MotionController`] as its queue drains (without busy waiting), and the result
//! resolves exactly once — with a [`MoveReport`] or a typed [`MoveError`]. Callers wait, poll
//! [`status`](MoveResult::status), `.await` it, or update the move (abort, pause, resume with a
//! [`Replanner`] from the engine). [`Dispatcher::submit_group`] starts the statements of one
//! request together once every device is configured (§3.1.14 Synchronization) — now, not before
//! an instant, or, for motion the engine planned with absolute times, exactly at an instant
//! ([`Start::Exactly`]: handed to the controllers ahead of time, never started late).
//! [`Dispatcher::extend`] appends segments to a running move, so the engine can stream a
//! device's motion as requests arrive; every axis is padded with holds to the move's end, so no
//! axis queue runs dry and appended segments begin at their exact instants.
//! [`Dispatcher::truncate`] takes streamed motion back: the move ends at an instant where every
//! axis has a segment boundary, the segments past it are dropped whether they wait in the
//! dispatcher or on the controller ([`MotionController::clear_pending`], only when needed), and the
//! move finishes there as if it had been submitted that short.
//! [`Dispatcher::subscribe`] streams [`DispatchEvent`]s for live views, and
//! [`Dispatcher::observe`] calls a [`DispatchObserver`] with each, in order and without the lock
//! held, so the engine can react (replan, interrupt others) at the instant of the event.
//!
//! A stop is not immediate. Abort, pause, [`Dispatcher::interrupt`] and controller faults make the
//! device brake every axis to a standstill within its `a_max`;
//! [`MotionController::stop`] returns the instant the braking begins, events and errors report
//! that instant, and [`ControllerStatus::braking_until`] says when the device is at rest. The
//! braking law of the simulator, the coordinated stop, is the public [`coordinated_stop`], so the
//! engine models stops with the same arithmetic.
//!
//! [`SimulatedController`] stands in for hardware: it executes segments in closed form
//! (Algorithm 1 of §2.4.7 with an infinitely fine step), faults when a segment breaks `v_max`,
//! `a_max` or the axis range or when an [`InjectedFault`] (stall, encoder, drive) is due, brakes
//! by the coordinated stop, and logs what it did. On a [`VirtualClock`] everything is
//! deterministic and instant; on [`Clock::real_time`] or [`Clock::scaled`] it moves in (sped-up)
//! real time.
//!
//! Device drivers stay free of planning logic (§16.2.5 Generic Algorithms): a controller only
//! queues, starts, stops and reports; start times become hold segments in the dispatcher.
//!
//! # Example
//!
//! ```
//! use gantry_dispatch::{
//!     ControllerAxis, DeviceKinematics, DevicePlan, Dispatcher, SimConfig, SimulatedController,
//!     VirtualClock,
//! };
//! use gantry_spline::controller::InterpolationSegment;
//!
//! let time = VirtualClock::new();
//! let dispatcher = Dispatcher::new(time.clock())?;
//! let arm = SimulatedController::new(
//!     DeviceKinematics::new(vec![ControllerAxis::new("x", [0.0, 1000.0], 400.0, 2000.0)]),
//!     time.clock(),
//!     SimConfig { queue_capacity: 2, ..SimConfig::default() },
//! )?;
//! dispatcher.add_device("liha/1", arm.clone())?;
//!
//! // Accelerate at 1000 mm/s² for 0.4 s (p = 500·t²), cruise at 400 mm/s (= v_max) for 1 s,
//! // brake symmetrically. Segments are relative to where each one starts.
//! let accelerate = InterpolationSegment { b: 0.0, c: 500.0, d: 0.0, domain_end: 0.4, step_width: 1.0 };
//! let cruise = InterpolationSegment { b: 400.0, c: 0.0, d: 0.0, domain_end: 1.0, step_width: 1.0 };
//! let brake = InterpolationSegment { b: 400.0, c: -500.0, d: 0.0, domain_end: 0.4, step_width: 1.0 };
//! let plan = DevicePlan::new("liha/1").with_contiguous_axis(0, &[accelerate, cruise, brake]);
//!
//! let result = dispatcher.submit(plan)?;
//! time.run_until_idle();
//! let report = result.wait()?;
//! // 80 mm + 400 mm + 80 mm, 1.8 s after the start.
//! assert!((report.position[0] - 560.0).abs() < 1e-9);
//! assert!((report.finished - 1.8).abs() < 1e-9);
//! assert_eq!(arm.log().len(), 3);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod braking;
mod clock;
mod controller;
mod dispatcher;
mod error;
mod evaluator;
mod event;
mod order;
mod plan;
mod result;
mod sim;
mod state;

pub use braking::{coordinated_stop, coordinated_stop_over, BrakingError, CoordinatedStop};
pub use clock::{Clock, ClockError, VirtualClock};
pub use controller::{
    segment_problem, AxisProblem, ControllerAxis, ControllerError, ControllerFault,
    ControllerStatus, DeviceKinematics, FaultKind, InjectedKind, MotionController,
    ParseInjectedKindError, SegmentProblem,
};
pub use dispatcher::Dispatcher;
pub use error::{DispatchError, MoveError, UpdateError};
pub use event::{DispatchEvent, DispatchObserver, FailCause, MoveId};
pub use gantry_spline::controller::InterpolationSegment;
pub use order::{DispatcherConfig, MoveOrder, ReplanRequest, Replanner, Start};
pub use plan::{AxisPlan, DevicePlan, TimedSegment};
pub use result::{DispatchState, DispatchStatus, MoveReport, MoveResult};
pub use sim::{
    DryQueue, ExecutedSegment, InjectedDrift, InjectedFault, InjectedRejection, SimConfig,
    SimulatedController, DEFAULT_FOLLOWING_ERROR_LIMIT,
};

// The README (what crates.io shows) is compiled and run as doc tests, so its examples cannot rot;
// this item exists only under `cargo test --doc` and does not change the rendered crate docs.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
