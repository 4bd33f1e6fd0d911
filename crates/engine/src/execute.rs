//! How the scene's bodies map onto motion controllers (thesis §3.1.9): each body with own axes is
//! one device named by the body's id, its own axes in x, y, z order are the controller's axes, and
//! own-axis segments become controller segments with the parameter as time (§2.4.7 Interpolation
//! Formula, step width 1). The live engine (`crate::live`) streams them.

use gantry_dispatch::{ControllerAxis, DeviceKinematics};
use gantry_geometry::{Axis, Scene};

/// The own axes of a body, in the order its controller lists them.
pub(crate) fn own_axes(scene: &Scene, body: usize) -> Vec<Axis> {
    Axis::ALL
        .into_iter()
        .filter(|a| scene.bodies[body].axes[a.index()].is_some())
        .collect()
}

/// The controller kinematics of a body's own axes.
pub(crate) fn kinematics(scene: &Scene, body: usize) -> DeviceKinematics {
    let b = &scene.bodies[body];
    DeviceKinematics::new(
        own_axes(scene, body)
            .into_iter()
            .filter_map(|a| {
                b.axes[a.index()].map(|l| ControllerAxis::new(a.name(), l.range, l.v_max, l.a_max))
            })
            .collect(),
    )
}
