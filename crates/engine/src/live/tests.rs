//! Guards of the live engine that only a controller which disagrees with the engine's model
//! reaches (the simulated controllers agree with it, so the integration tests never do).

use std::sync::mpsc;
use std::time::Duration;

use gantry_dispatch::{
    ControllerError, ControllerStatus, DeviceKinematics, Dispatcher, InterpolationSegment,
    MotionController, SimConfig, SimulatedController, VirtualClock,
};
use gantry_geometry::default_scene;

use super::handle::{MoveFailure, MoveReason};
use super::{LiveConfig, LiveEngine};
use crate::error::InternalError;
use crate::execute::{kinematics, own_axes};
use crate::{Config, Engine, EngineError};

/// A simulated controller that says its braking lasts 1 ms longer than it does: every exact start
/// the engine plans at the braking end it modelled is refused (`MissedStart`), however often the
/// engine plans it again.
struct LateBrakes(SimulatedController);

impl MotionController for LateBrakes {
    fn kinematics(&self) -> DeviceKinematics {
        self.0.kinematics()
    }
    fn queue_capacity(&self) -> usize {
        self.0.queue_capacity()
    }
    fn status(&mut self) -> ControllerStatus {
        let mut s = self.0.status();
        s.braking_until = s.braking_until.map(|t| t + 1e-3);
        s
    }
    fn queue(&mut self, axis: usize, segment: InterpolationSegment) -> Result<(), ControllerError> {
        self.0.queue(axis, segment)
    }
    fn start(&mut self, at: f64) -> Result<(), ControllerError> {
        self.0.start(at)
    }
    fn stop(&mut self) -> Result<f64, ControllerError> {
        self.0.stop()
    }
    fn clear_pending(&mut self) -> Result<Vec<usize>, ControllerError> {
        self.0.clear_pending()
    }
}

/// The default deck on simulated controllers, the RoMa's lying about its braking.
fn engine_with_late_roma_brakes(time: &VirtualClock) -> LiveEngine {
    let scene = default_scene();
    let clock = time.clock();
    let dispatcher = Dispatcher::new(clock.clone()).expect("dispatcher");
    for b in scene.body_ids() {
        let axes = own_axes(&scene, b.index());
        if axes.is_empty() {
            continue;
        }
        let body = scene.body(b);
        let sim = SimulatedController::new(
            kinematics(&scene, b.index()),
            clock.clone(),
            SimConfig {
                queue_capacity: 4,
                initial_position: Some(axes.iter().map(|a| body.home[a.index()]).collect()),
                fault: None,
            },
        )
        .expect("controller");
        let added = if body.id == "roma" {
            dispatcher.add_device(body.id.clone(), LateBrakes(sim))
        } else {
            dispatcher.add_device(body.id.clone(), sim)
        };
        added.expect("device");
    }
    let engine = Engine::new(scene, Config::default()).expect("engine");
    LiveEngine::new(engine, dispatcher, LiveConfig::default()).expect("live engine")
}

#[test]
fn a_start_the_controllers_refuse_twice_at_the_same_instant_fails_the_statement_instead_of_looping()
{
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let time = VirtualClock::new();
        let live = engine_with_late_roma_brakes(&time);
        let first = live.submit("move roma y=650mm").expect("first move");
        time.advance_to(0.5);
        first[0].abort().expect("abort mid-move");
        // Planned to start where the engine models the braking to end; the controller says it
        // brakes 1 ms longer, so the start is refused, and refused again when planned again.
        let second = live.submit("move roma y=300mm").expect("second move");
        time.run_until_idle();
        let _ = tx.send(second[0].try_outcome());
    });
    let outcome = rx
        .recv_timeout(Duration::from_secs(120))
        .expect("the engine came to an end (it looped on the refused start before the guard)");
    let Some(Err(MoveFailure::Failed { reason, .. })) = outcome else {
        panic!("the second move should fail, got {outcome:?}");
    };
    let MoveReason::Reaction(e) = *reason else {
        panic!("the reason should be the refused start, got {reason:?}");
    };
    assert!(
        matches!(&*e, EngineError::Internal { detail, .. }
            if matches!(**detail, InternalError::StartRefusedAgain { ref body, .. } if body == "roma")),
        "{e:?}"
    );
}
