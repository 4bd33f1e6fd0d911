//! `cargo xtask soak [--cases N] [--seed S] [...]`: the long soak (issue 16). It builds and runs the
//! `gantry-soak` binary (`tests/soak/`) in a release build, passing the options through, so xtask
//! itself stays small (no engine in its dependencies, nothing extra to compile for `test-plan`) and
//! the soak runs at full speed; the binary draws the progress bar when its stderr is a terminal and
//! prints the tally. The bounded version of the same cases runs in the test command
//! (`tests/integration/soak.rs`).

use std::process::Command;

use anyhow::{Context, Result};

/// Runs the soak; `Ok(false)` when it found anything.
pub fn run(args: &[String]) -> Result<bool> {
    let root = crate::root();
    let status = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
        .current_dir(&root)
        .args([
            "run",
            "--quiet",
            "--release",
            "--package",
            "gantry-soak",
            "--bin",
            "gantry-soak",
            "--",
        ])
        .args(args)
        .status()
        .context("running cargo run -p gantry-soak")?;
    match status.code() {
        Some(0) => Ok(true),
        Some(1) => Ok(false),
        _ => anyhow::bail!("the soak did not run to its end ({status})"),
    }
}
