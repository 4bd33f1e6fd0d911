//! `gantry-soak [--cases N] [--seed S] [--only K] [--max-arms A] [--max-boxes B] [--max-requests R]`
//! — the long soak behind `cargo xtask soak` (which runs this binary in a release build): prints a
//! progress bar on a terminal, then the tally, and exits 1 when anything was found.

use std::io::IsTerminal;
use std::process::ExitCode;

use gantry_soak::{run, Settings};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

const USAGE: &str = "usage: gantry-soak [--cases N] [--seed S] [--only K] [--max-arms A] \
                     [--max-boxes B] [--max-requests R] [--max-expansions E] [--no-drifts] [--trace] [--dump DIR]";

fn parse(args: &[String]) -> Result<Settings, String> {
    let mut s = Settings::default();
    let mut it = args.iter();
    while let Some(flag) = it.next() {
        if flag == "--help" || flag == "-h" {
            return Err(USAGE.into());
        }
        // The flags without a value.
        if flag == "--trace" {
            s.trace = true;
            continue;
        }
        if flag == "--no-drifts" {
            s.drifts = false;
            continue;
        }
        let value = it
            .next()
            .ok_or_else(|| format!("{flag} needs a value\n{USAGE}"))?;
        let number = || {
            value
                .parse::<u64>()
                .map_err(|_| format!("{flag}: `{value}` is not a whole number\n{USAGE}"))
        };
        match flag.as_str() {
            "--cases" => s.cases = number()?,
            "--seed" => s.seed = number()?,
            "--only" => s.only = Some(number()?),
            "--max-arms" => s.max_arms = number()?.clamp(1, 10) as usize,
            "--max-boxes" => s.max_boxes = number()?.min(500) as usize,
            "--max-requests" => s.max_requests = number()?.max(1) as usize,
            "--max-expansions" => s.max_expansions = number()?.max(1) as usize,
            "--dump" => s.dump = Some(std::path::PathBuf::from(value)),
            _ => return Err(format!("unknown option `{flag}`\n{USAGE}")),
        }
    }
    Ok(s)
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let settings = match parse(&args) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    let total = settings.only.map_or(settings.cases, |_| 1);
    let bar = if std::io::stderr().is_terminal() {
        ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr())
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] {pos}/{len} cases, {msg} (eta {eta})",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    eprintln!(
        "soak: {} case(s), seed {}, up to {} arms, {} boxes, {} requests per case",
        total, settings.seed, settings.max_arms, settings.max_boxes, settings.max_requests
    );
    // Without a terminal (CI logs, `> file`) a plain line now and then instead of the bar, so a long
    // run is never silent: every tenth of the cases, and at least every 30 s.
    let plain = bar.is_hidden();
    let started = std::time::Instant::now();
    let mut last_line = started;
    let mut done = 0u64;
    let tally = run(&settings, |_, t| {
        done += 1;
        let status = format!(
            "{} plans, {} executions, {} faults, {} collisions, {} findings",
            t.plans,
            t.executions,
            t.faults_injected(),
            t.collisions,
            t.findings.len()
        );
        if plain
            && (done.is_multiple_of((total / 10).max(1)) || last_line.elapsed().as_secs() >= 30)
            && done < total
        {
            last_line = std::time::Instant::now();
            eprintln!(
                "soak: {done}/{total} cases after {:.0} s, {status}",
                started.elapsed().as_secs_f64()
            );
        }
        bar.set_message(status);
        bar.inc(1);
    });
    bar.finish_and_clear();
    for f in &tally.findings {
        println!("FINDING {f}\n");
    }
    println!("{tally}");
    if tally.findings.is_empty() && tally.collisions == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
