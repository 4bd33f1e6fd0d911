//! `gantry-throughput [--short] [--only NAME] [--out FILE] [--baseline FILE] [--docs]` — the
//! throughput table behind `cargo xtask throughput` (which runs this binary in a release build):
//! a progress bar on a terminal, then the table; the figures go to `target/throughput.json` (or
//! `--out`), `--baseline` adds the figures of an earlier run as a "before" row under each protocol,
//! `--docs` also writes docs/throughput.md's table and docs/throughput.svg; `--no-active-evading`
//! runs gantry in submission order (the "before" of issue 14 item 4).

use std::io::IsTerminal;
use std::process::ExitCode;

use gantry_throughput::{default_deck_plan_time, measure_with, root, svg, table, Saved, PROTOCOLS};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

const USAGE: &str =
    "usage: gantry-throughput [--short] [--only NAME] [--out FILE] [--baseline FILE] [--docs] [--no-active-evading]";

struct Args {
    short: bool,
    only: Option<String>,
    out: std::path::PathBuf,
    baseline: Option<std::path::PathBuf>,
    docs: bool,
    no_active_evading: bool,
}

fn parse(args: &[String]) -> Result<Args, String> {
    let mut a = Args {
        short: false,
        only: None,
        out: root().join("target/throughput.json"),
        baseline: None,
        docs: false,
        no_active_evading: false,
    };
    let mut it = args.iter();
    while let Some(flag) = it.next() {
        let mut value = || {
            it.next()
                .cloned()
                .ok_or_else(|| format!("{flag} needs a value\n{USAGE}"))
        };
        match flag.as_str() {
            "--short" => a.short = true,
            "--docs" => a.docs = true,
            "--no-active-evading" => a.no_active_evading = true,
            "--only" => a.only = Some(value()?),
            "--out" => a.out = value()?.into(),
            "--baseline" => a.baseline = Some(value()?.into()),
            "--help" | "-h" => return Err(USAGE.into()),
            _ => return Err(format!("unknown option `{flag}`\n{USAGE}")),
        }
    }
    Ok(a)
}

fn revision() -> String {
    std::process::Command::new("git")
        .args(["describe", "--always", "--dirty"])
        .current_dir(root())
        .output()
        .ok()
        .filter(|o| o.status.success())
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_owned())
        .unwrap_or_else(|| "unknown".into())
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let args = match parse(&args) {
        Ok(a) => a,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(2);
        }
    };
    let baseline: Option<Saved> = match &args.baseline {
        None => None,
        Some(p) => match std::fs::read_to_string(p)
            .map_err(|e| e.to_string())
            .and_then(|t| serde_json::from_str(&t).map_err(|e| e.to_string()))
        {
            Ok(s) => Some(s),
            Err(e) => {
                eprintln!("--baseline {}: {e}", p.display());
                return ExitCode::from(2);
            }
        },
    };
    let chosen: Vec<_> = PROTOCOLS
        .iter()
        .filter(|p| args.only.as_deref().is_none_or(|o| p.name == o))
        .collect();
    if chosen.is_empty() {
        eprintln!("no protocol named {:?}", args.only);
        return ExitCode::from(2);
    }
    const STEPS: u64 = 4;
    let bar = if std::io::stderr().is_terminal() {
        ProgressBar::with_draw_target(
            Some(chosen.len() as u64 * STEPS),
            ProgressDrawTarget::stderr(),
        )
    } else {
        ProgressBar::hidden()
    };
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} runs, {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    eprintln!(
        "throughput: {} protocol(s){}, each run as gantry, with sharp corners, one at a time and per arm alone",
        chosen.len(),
        if args.short { " (shortened)" } else { "" }
    );
    let live = gantry_engine::LiveConfig {
        active_evading: if args.no_active_evading {
            None
        } else {
            Some(Default::default())
        },
        ..Default::default()
    };
    let mut figures = Vec::new();
    let mut failed = false;
    for p in chosen {
        let mut first = true;
        let result = measure_with(p, args.short, &live, |what| {
            if !first {
                bar.inc(1);
            }
            first = false;
            bar.set_message(format!("{}: {what}", p.name));
        });
        bar.inc(1);
        match result {
            Ok(f) => figures.push(f),
            Err(e) => {
                bar.suspend(|| eprintln!("FAILED {e}"));
                failed = true;
            }
        }
    }
    bar.finish_and_clear();
    let saved = Saved {
        revision: revision(),
        short: args.short,
        figures,
    };
    let text = table(&saved.figures, baseline.as_ref());
    let (median, p95) = default_deck_plan_time(&saved.figures);
    println!("{text}");
    println!(
        "plan time per statement over the protocols on the default deck: median {median:.0} µs, 95th percentile {p95:.0} µs"
    );
    if let Some(dir) = args.out.parent() {
        let _ = std::fs::create_dir_all(dir);
    }
    match serde_json::to_string_pretty(&saved) {
        Ok(j) => {
            if let Err(e) = std::fs::write(&args.out, j + "\n") {
                eprintln!("cannot write {}: {e}", args.out.display());
                failed = true;
            } else {
                eprintln!("figures written to {}", args.out.display());
            }
        }
        Err(e) => {
            eprintln!("figures do not serialise: {e}");
            failed = true;
        }
    }
    if args.docs {
        let svg_path = root().join("docs/throughput.svg");
        let table_path = root().join("target/throughput-table.md");
        let note = format!(
            "{text}\nPlan time per statement over the protocols on the default deck: median {median:.0} µs, \
             95th percentile {p95:.0} µs (revision {}).\n",
            saved.revision
        );
        for (path, body) in [(&svg_path, svg(&saved.figures)), (&table_path, note)] {
            // `target/` is absent when builds go to another CARGO_TARGET_DIR.
            let written = path
                .parent()
                .map_or(Ok(()), std::fs::create_dir_all)
                .and_then(|()| std::fs::write(path, body));
            if let Err(e) = written {
                eprintln!("cannot write {}: {e}", path.display());
                failed = true;
            }
        }
        eprintln!(
            "chart written to {}, table to {} (paste it into docs/throughput.md)",
            svg_path.display(),
            table_path.display()
        );
    }
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}
