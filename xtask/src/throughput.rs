//! `cargo xtask throughput [--short] [--only NAME] [--baseline FILE] [--docs]`: the throughput table
//! of issue 14 (docs/throughput.md). Like `soak`, it builds and runs a binary of its own
//! (`gantry-throughput`, `tests/throughput/`) in a release build — plan times are only meaningful
//! there, and xtask keeps the engine out of its dependencies. The binary draws the progress bar on a
//! terminal, prints the table and writes the figures to `target/throughput.json`, the file a later
//! `--baseline` compares against.

use std::process::Command;

use anyhow::{Context, Result};

/// Runs the throughput comparison; `Ok(false)` when a protocol failed.
pub fn run(args: &[String]) -> Result<bool> {
    let root = crate::root();
    let status = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
        .current_dir(&root)
        .args([
            "run",
            "--quiet",
            "--release",
            "--package",
            "gantry-throughput",
            "--bin",
            "gantry-throughput",
            "--",
        ])
        .args(args)
        .status()
        .context("running cargo run -p gantry-throughput")?;
    match status.code() {
        Some(0) => Ok(true),
        Some(1) => Ok(false),
        _ => anyhow::bail!("the throughput run did not run to its end ({status})"),
    }
}
