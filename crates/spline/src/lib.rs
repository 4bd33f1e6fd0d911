//! gantry-spline: route smoothing strategies, axis time scaling and controller formats (filled by its issue).

pub mod controller;
