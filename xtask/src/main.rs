//! Project tasks that need more than one cargo command. `cargo xtask test-plan` runs the thesis test
//! plan (chapter 9) together with every other test and writes a report shaped like the thesis'
//! chapter 10 to `target/test-plan/report.md`. `cargo xtask package [--verify]` checks that every
//! library crate is ready for `cargo add` (README with a doc-tested example, manifest metadata,
//! `cargo package`). `cargo xtask soak [--cases N] [--seed S]` runs the long soak (random decks,
//! streams and faults through the live path, every plan and execution checked). `cargo xtask
//! throughput` prints the throughput table of docs/throughput.md. `cargo xtask tidy`
//! checks the crate dependency rules of docs/ARCHITECTURE.md and that no name is defined publicly
//! in two library crates.

mod package;
mod plan;
mod soak;
mod throughput;
mod tidy;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The workspace root (xtask lives one level below it).
pub(crate) fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask lives one level below the workspace root")
        .to_path_buf()
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("test-plan") => plan::run(&args[1..]),
        Some("package") => package::run_task(&args[1..]),
        Some("soak") => soak::run(&args[1..]),
        Some("throughput") => throughput::run(&args[1..]),
        Some("tidy") => tidy::run(&args[1..]),
        Some("help") | Some("--help") | Some("-h") | None => {
            println!(
                "usage: cargo xtask test-plan [--skip-benches] | package [--verify] | soak [--cases N] [--seed S] | throughput [--short] [--baseline FILE] [--docs] | tidy\n\n  \
                 test-plan   run the thesis test plan and all tests, write target/test-plan/report.md\n  \
                 package     check that every library crate is ready for `cargo add` (README, \
                 metadata, `cargo package --no-verify`; --verify also builds each package)\n  \
                 soak        random decks and request streams with faults, every plan and execution \
                 checked (release build; --only K reruns one case)\n  \
                 throughput  every protocol of protocols/ against one-at-a-time, a zone lock and the \
                 lower bound, plan times (release build; docs/throughput.md)\n  \
                 tidy        check the crate dependency rules (docs/ARCHITECTURE.md) and that \
                 no name is public in two library crates"
            );
            return ExitCode::SUCCESS;
        }
        Some(other) => Err(anyhow::anyhow!(
            "unknown task `{other}`; try `cargo xtask help`"
        )),
    };
    match result {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("xtask: {e:#}");
            ExitCode::from(2)
        }
    }
}
