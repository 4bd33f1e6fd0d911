//! Shared fixtures: devices, segment builders and closed forms written out by hand.

#![allow(dead_code)]

use gantry_dispatch::{
    ControllerAxis, DeviceKinematics, Dispatcher, InterpolationSegment, SimConfig,
    SimulatedController, VirtualClock,
};

/// A gantry-like device: x on a long rail, y and z shorter.
pub fn xyz() -> DeviceKinematics {
    DeviceKinematics::new(vec![
        ControllerAxis::new("x", [0.0, 1000.0], 400.0, 2000.0),
        ControllerAxis::new("y", [0.0, 300.0], 200.0, 1000.0),
        ControllerAxis::new("z", [0.0, 200.0], 150.0, 1000.0),
    ])
}

/// A segment given in physical time: `p(t) = v·t + (a/2)·t² + j·t³` over `duration` seconds,
/// encoded with step width `sw` (so b = v/sw, c = (a/2)/sw², d = j/sw³, domain end = duration·sw).
pub fn seg_t(v: f64, half_a: f64, j: f64, duration: f64, sw: f64) -> InterpolationSegment {
    InterpolationSegment {
        b: v / sw,
        c: half_a / (sw * sw),
        d: j / (sw * sw * sw),
        domain_end: duration * sw,
        step_width: sw,
    }
}

/// Closed form of a segment's end offset: b·De + c·De² + d·De³.
pub fn end_offset(s: &InterpolationSegment) -> f64 {
    let x = s.domain_end;
    s.b * x + s.c * x * x + s.d * x * x * x
}

/// Offset `t` seconds into a segment.
pub fn offset_after(s: &InterpolationSegment, t: f64) -> f64 {
    let x = (t * s.step_width).min(s.domain_end);
    s.b * x + s.c * x * x + s.d * x * x * x
}

/// A rest-to-rest trapezoidal (or triangular) profile over `distance` (signed) with limits
/// `v` and `a`, as accelerate / cruise / brake segments encoded with step width `sw`.
pub fn trapezoid(distance: f64, v: f64, a: f64, sw: f64) -> Vec<InterpolationSegment> {
    let sign = distance.signum();
    let d = distance.abs();
    let t_acc_full = v / a;
    let d_acc_full = 0.5 * a * t_acc_full * t_acc_full;
    let (t_acc, v_peak, t_cruise) = if 2.0 * d_acc_full >= d {
        let t = (d / a).sqrt();
        (t, a * t, 0.0)
    } else {
        (t_acc_full, v, (d - 2.0 * d_acc_full) / v)
    };
    let mut out = vec![seg_t(0.0, sign * 0.5 * a, 0.0, t_acc, sw)];
    if t_cruise > 0.0 {
        out.push(seg_t(sign * v_peak, 0.0, 0.0, t_cruise, sw));
    }
    out.push(seg_t(sign * v_peak, -sign * 0.5 * a, 0.0, t_acc, sw));
    out
}

/// True for the hold segments the dispatcher inserts for gaps.
pub fn is_hold(s: &InterpolationSegment) -> bool {
    s.b == 0.0 && s.c == 0.0 && s.d == 0.0
}

/// A virtual clock, a dispatcher on it and simulated devices with the given queue capacities.
pub struct Rig {
    pub time: VirtualClock,
    pub dispatcher: Dispatcher,
    pub devices: Vec<SimulatedController>,
}

pub fn rig(names_and_capacities: &[(&str, usize)]) -> Rig {
    let time = VirtualClock::new();
    let dispatcher = Dispatcher::new(time.clock()).expect("dispatcher");
    let mut devices = Vec::new();
    for &(name, queue_capacity) in names_and_capacities {
        let sim = SimulatedController::new(
            xyz(),
            time.clock(),
            SimConfig {
                queue_capacity,
                initial_position: Some(vec![100.0, 50.0, 20.0]),
                fault: None,
            },
        )
        .expect("sim");
        dispatcher.add_device(name, sim.clone()).expect("add");
        devices.push(sim);
    }
    Rig {
        time,
        dispatcher,
        devices,
    }
}

pub fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// A controller that cannot predict when its status changes, like a driver without events.
/// It holds one segment per axis.
pub struct Opaque(pub SimulatedController);

impl gantry_dispatch::MotionController for Opaque {
    fn kinematics(&self) -> gantry_dispatch::DeviceKinematics {
        self.0.kinematics()
    }
    fn queue_capacity(&self) -> usize {
        1
    }
    fn status(&mut self) -> gantry_dispatch::ControllerStatus {
        gantry_dispatch::ControllerStatus {
            next_change: None,
            ..self.0.status()
        }
    }
    fn queue(
        &mut self,
        axis: usize,
        segment: gantry_dispatch::InterpolationSegment,
    ) -> Result<(), gantry_dispatch::ControllerError> {
        self.0.queue(axis, segment)
    }
    fn start(&mut self, at: f64) -> Result<(), gantry_dispatch::ControllerError> {
        self.0.start(at)
    }
    fn stop(&mut self) -> Result<f64, gantry_dispatch::ControllerError> {
        self.0.stop()
    }
}
