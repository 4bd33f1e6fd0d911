//! Bench placeholder: filled by the engine issue.
fn main() {}
