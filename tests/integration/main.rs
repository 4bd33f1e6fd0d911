//! Workspace-level integration tests: one binary (link time on 2 cores), one module per concern.
//!
//! * `checker` — the independent trajectory-report checker (issue 7, Verification).
//! * `checker_self` — hand-built reports proving the checker catches each kind of defect.

mod checker;
mod checker_self;
