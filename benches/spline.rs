//! Bench placeholder: filled by the spline issue.
fn main() {}
