//! Bench placeholder: filled by the detect issue.
fn main() {}
