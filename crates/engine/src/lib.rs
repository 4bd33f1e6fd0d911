//! gantry-engine: the facade that wires the subsystem crates together.
