//! gantry-geometry
