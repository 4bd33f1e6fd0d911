//! Bench placeholder: filled by the pathfind issue.
fn main() {}
