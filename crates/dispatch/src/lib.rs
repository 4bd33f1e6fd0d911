//! gantry-dispatch: filled by its own issue (see docs/ARCHITECTURE.md for the role of this crate).
