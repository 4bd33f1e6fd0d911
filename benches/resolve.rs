//! Bench placeholder: filled by the resolve issue.
fn main() {}
