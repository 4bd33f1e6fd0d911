//! Workspace-level integration tests live under `integration/`; this library is empty.
