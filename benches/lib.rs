//! Criterion benches live in the `*.rs` bench targets beside this file; this library is empty.
