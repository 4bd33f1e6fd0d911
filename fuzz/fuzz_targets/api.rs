//! Fuzz target `api`: [`gantry_fuzz::api`]. Under `cargo fuzz run api` (nightly) libFuzzer drives
//! it; built on stable it is a plain program that runs the committed corpus (`fuzz/corpus/api/`),
//! the files given as arguments, and `--generate N [--seed S]` generated inputs.
#![cfg_attr(fuzzing, no_main)]

#[cfg(fuzzing)]
libfuzzer_sys::fuzz_target!(|data: &[u8]| gantry_fuzz::api(data));

#[cfg(not(fuzzing))]
fn main() -> std::process::ExitCode {
    gantry_fuzz::drive::main(gantry_fuzz::Target::Api)
}
