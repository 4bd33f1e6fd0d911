//! The fuzz targets (`fuzz/`, issue 16 "Bad input") on stable, inside the test command: each target
//! runs its whole committed corpus (seeds, edge numbers, and every finding kept as a `regression-*`
//! input), then a bounded number of inputs generated from it with a fixed seed. A panic — of the
//! library, or of a target's assertion that a refusal is clean and an accepted input is sound — fails
//! the test and prints the input. `cargo fuzz run <target>` (nightly) explores further.

use gantry_fuzz::drive::{corpus, drive};
use gantry_fuzz::Target;

/// Seed of the generated inputs (other seeds: `cargo run -p gantry-fuzz --bin <target> --
/// --generate N --seed S`).
const SEED: u64 = 16;

fn run(target: Target, generated: usize) {
    // The corpus is committed: a target without seeds would pass by testing nothing.
    assert!(
        corpus(target).len() >= 10,
        "corpus of `{}` is missing or thin",
        target.name()
    );
    let d = drive(target, generated, SEED);
    assert_eq!(d.generated, generated);
}

#[test]
fn fuzz_request_corpus_and_generated_inputs() {
    run(Target::Request, 1500);
}

#[test]
fn fuzz_scene_corpus_and_generated_inputs() {
    run(Target::Scene, 1500);
}

#[test]
fn fuzz_script_corpus_and_generated_inputs() {
    run(Target::Script, 300);
}

#[test]
fn fuzz_api_corpus_and_generated_inputs() {
    run(Target::Api, 300);
}
