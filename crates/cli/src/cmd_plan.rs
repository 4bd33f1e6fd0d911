//! `gantry plan` and `gantry run`: plan requests on the engine and print waypoints, times and the
//! makespan, or the trajectory report (`--json`).

use gantry_engine::{
    script_lines, Config, Engine, EngineError, MoveSummary, ScriptLine, TrajectoryReport,
};
use gantry_geometry::Scene;

use crate::{bad, Failure};

fn engine_error(e: EngineError) -> Failure {
    // Every planning refusal is about the input (request, target, deck): exit code 2.
    bad(e)
}

/// A number for people: at most 3 decimals, no trailing zeros, no `-0`.
pub(crate) fn n(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

fn json(report: &TrajectoryReport) -> Result<String, Failure> {
    serde_json::to_string_pretty(report)
        .map(|s| s + "\n")
        .map_err(|e| Failure::Other(e.into()))
}

/// Per device: its waypoints (absolute origin where its motion changes) with times.
/// A track's position at `t` per axis x, y, z, formatted (held after its last segment).
fn point_at(
    origin: &std::collections::BTreeMap<String, Vec<gantry_engine::SegmentJson>>,
    t: f64,
) -> Vec<String> {
    ["x", "y", "z"]
        .iter()
        .map(|k| {
            let Some(segs) = origin.get(*k).filter(|s| !s.is_empty()) else {
                return "-".to_owned();
            };
            let s = segs
                .iter()
                .find(|s| s.t0 <= t && t <= s.t1)
                .unwrap_or(&segs[segs.len() - 1]);
            let tau = t - s.t0;
            n(s.c[0] + tau * (s.c[1] + tau * (s.c[2] + tau * s.c[3])))
        })
        .collect()
}

fn waypoints(report: &TrajectoryReport) -> String {
    let mut out = String::new();
    for b in &report.bodies {
        // Breakpoints of every axis where the body is moving.
        let mut times: Vec<f64> = Vec::new();
        let mut moving = false;
        for segs in b.origin.values() {
            for s in segs {
                if s.c[1] != 0.0 || s.c[2] != 0.0 || s.c[3] != 0.0 {
                    moving = true;
                    times.push(s.t0);
                    times.push(s.t1);
                }
            }
        }
        if !moving {
            continue;
        }
        times.sort_by(f64::total_cmp);
        times.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        let at = |t: f64| point_at(&b.origin, t);
        out.push_str(&format!("{}:\n", b.id));
        // Print at most 12 points: the first, the last and evenly spread ones between.
        let step = (times.len() / 12).max(1);
        for (i, t) in times.iter().enumerate() {
            if i % step == 0 || i + 1 == times.len() {
                let p = at(*t);
                out.push_str(&format!(
                    "  t = {:>7} s  ({}, {}, {})\n",
                    n(*t),
                    p[0],
                    p[1],
                    p[2]
                ));
            }
        }
    }
    out
}

fn summary_line(s: &MoveSummary) -> String {
    let mut notes = Vec::new();
    if s.smoothed {
        notes.push("smoothed".to_string());
    }
    if s.evasions > 0 {
        notes.push(format!("{} evading point(s)", s.evasions));
    }
    if s.waits > 0 {
        notes.push(format!("{} wait(s)", s.waits));
    }
    if !s.pushed.is_empty() {
        notes.push(format!("moved aside: {}", s.pushed.join(", ")));
    }
    let step = s
        .record
        .step
        .as_ref()
        .map(|st| format!(" [{st}]"))
        .unwrap_or_default();
    format!(
        "{}{step}: {} s .. {} s{}{}\n",
        s.record.request,
        n(s.record.start),
        n(s.record.end),
        if notes.is_empty() { "" } else { "  — " },
        notes.join(", ")
    )
}

/// `gantry plan`.
pub fn plan(scene: Scene, request: &str, as_json: bool) -> Result<String, Failure> {
    let engine = Engine::new(scene, Config::default()).map_err(engine_error)?;
    let plan = engine.plan(request).map_err(engine_error)?;
    let report = plan.report();
    if as_json {
        return json(&report);
    }
    let mut out = String::new();
    for s in plan.moves() {
        out.push_str(&summary_line(s));
    }
    out.push('\n');
    out.push_str(&waypoints(&report));
    out.push_str(&carried(&report));
    out.push_str(&format!("\nmakespan: {} s\n", n(report.makespan)));
    Ok(out)
}

/// One line per object a gripper holds in the plan: who holds it when, and where it ends up.
fn carried(report: &TrajectoryReport) -> String {
    let mut out = String::new();
    for o in report.objects.iter().filter(|o| !o.carried.is_empty()) {
        let at = |t: f64| -> String {
            let Some(origin) = &o.origin else {
                return String::new();
            };
            format!("({})", point_at(origin, t).join(", "))
        };
        for c in &o.carried {
            let until = c.until.unwrap_or(report.makespan);
            out.push_str(&format!(
                "{}: held by {} {} s .. {}, min corner {} -> {}\n",
                o.id,
                c.by,
                n(c.from),
                c.until
                    .map_or("the end".to_owned(), |u| format!("{} s", n(u))),
                at(c.from),
                at(until)
            ));
        }
    }
    if !out.is_empty() {
        out.insert(0, '\n');
    }
    out
}

/// `gantry run`: plans every line in virtual time on the engine's timeline and prints a summary.
pub fn run(scene: Scene, file: &str, script: &str, as_json: bool) -> Result<String, Failure> {
    let engine = Engine::new(scene, Config::default()).map_err(engine_error)?;
    let lines = script_lines(script);
    let requests = lines
        .iter()
        .filter(|l| matches!(l.1, ScriptLine::Request(_)))
        .count();
    let mut now = 0.0;
    let mut summaries = Vec::new();
    // On a terminal only (indicatif draws nothing when stderr is a pipe or a file).
    let bar = if as_json {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(requests as u64)
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("planning {bar:30} {pos}/{len} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    for (line, l) in &lines {
        match l {
            ScriptLine::Wait => now = engine.makespan(),
            ScriptLine::Request(r) => {
                bar.set_message(format!("line {line}"));
                let s = engine.plan_and_commit(r, now).map_err(|e| {
                    bar.abandon();
                    bad(format!("{file}:{line}: {e}"))
                })?;
                summaries.extend(s);
                bar.inc(1);
            }
        }
    }
    bar.finish_and_clear();
    let report = engine.report();
    // Execute the whole run on simulated controllers in virtual time (Algorithm 1 evaluators that
    // fault on any limit violation) and check that every device ends where the plan says.
    let time = gantry_dispatch::VirtualClock::new();
    let dispatcher = engine
        .simulated_dispatcher(time.clock())
        .map_err(engine_error)?;
    let results = engine.dispatch_all(&dispatcher).map_err(engine_error)?;
    time.run_until_idle();
    let mut executed = 0;
    for r in results {
        match r.wait() {
            Ok(_) => executed += 1,
            Err(e) => return Err(Failure::Other(anyhow::anyhow!("execution failed: {e}"))),
        }
    }
    if as_json {
        return json(&report);
    }
    let mut out = String::new();
    for s in &summaries {
        out.push_str(&summary_line(s));
    }
    out.push_str(&format!("\nmakespan: {} s\n", n(report.makespan)));
    // Busy time per arm (rail bodies and their children count for the arm at the root).
    for b in report.bodies.iter().filter(|b| b.parent.is_none()) {
        let ids: Vec<&str> = report
            .bodies
            .iter()
            .filter(|c| c.id == b.id || c.id.starts_with(&format!("{}/", b.id)))
            .map(|c| c.id.as_str())
            .collect();
        let mut intervals: Vec<(f64, f64)> = report
            .bodies
            .iter()
            .filter(|c| ids.contains(&c.id.as_str()))
            .flat_map(|c| c.origin.values().flatten())
            .filter(|s| s.c[1] != 0.0 || s.c[2] != 0.0 || s.c[3] != 0.0)
            .map(|s| (s.t0, s.t1))
            .collect();
        intervals.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut busy = 0.0;
        let mut cur: Option<(f64, f64)> = None;
        for (a, e) in intervals {
            cur = match cur {
                Some((s, f)) if a <= f => Some((s, f.max(e))),
                Some((s, f)) => {
                    busy += f - s;
                    Some((a, e))
                }
                None => Some((a, e)),
            };
        }
        if let Some((s, f)) = cur {
            busy += f - s;
        }
        out.push_str(&format!(
            "{:<8} busy {} s, idle {} s\n",
            b.id,
            n(busy),
            n(report.makespan - busy)
        ));
    }
    let evasions: usize = summaries.iter().map(|s| s.evasions).sum();
    let waits: usize = summaries.iter().map(|s| s.waits).sum();
    let pushes: usize = summaries.iter().map(|s| s.pushed.len()).sum();
    out.push_str(&format!(
        "evading points: {evasions}, waits: {waits}, bodies moved aside: {pushes}\n"
    ));
    out.push_str(&format!(
        "executed on {executed} simulated controllers in virtual time: no faults\n"
    ));
    Ok(out)
}

/// The built-in protocol of `gantry demo`: tips, pipetting, and the gripper carrying the plate to the
/// cooled carrier and back while the pipetting arm gets out of its way.
pub const DEMO: &str = include_str!("demo.gantry");

/// `gantry demo`: runs [`DEMO`] on the default deck in real time and shows the devices live.
pub fn demo(scene: Scene, speed: f64) -> Result<String, Failure> {
    use std::io::Write;
    let engine = Engine::new(scene, Config::default()).map_err(engine_error)?;
    let mut now = 0.0;
    for (line, l) in script_lines(DEMO) {
        match l {
            ScriptLine::Wait => now = engine.makespan(),
            ScriptLine::Request(r) => {
                engine
                    .plan_and_commit(r, now)
                    .map_err(|e| Failure::Other(anyhow::anyhow!("demo line {line}: {e}")))?;
            }
        }
    }
    let makespan = engine.makespan();
    let clock =
        gantry_dispatch::Clock::scaled(speed).map_err(|e| bad(format!("--speed {speed}: {e}")))?;
    let dispatcher = engine
        .simulated_dispatcher(clock.clone())
        .map_err(engine_error)?;
    let results = engine.dispatch_all(&dispatcher).map_err(engine_error)?;
    println!(
        "demo: {} s of motion at {speed}x on the default deck (Ctrl-C stops)",
        n(makespan)
    );
    let watch = ["liha", "liha/1", "roma", "roma/1", "mca96"];
    loop {
        let t = clock.now();
        let mut line = format!("\rt = {:>6} s ", n(t.min(makespan)));
        for d in watch {
            if let Ok(p) = dispatcher.position(d) {
                let p: Vec<String> = p.iter().map(|v| format!("{v:7.1}")).collect();
                line.push_str(&format!(" | {d} {}", p.join(" ")));
            }
        }
        print!("{line}");
        let _ = std::io::stdout().flush();
        if t >= makespan + 0.05
            || dispatcher.is_idle() && t > 0.0 && results.iter().all(|r| r.try_outcome().is_some())
        {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
    }
    for r in results {
        r.wait()
            .map_err(|e| Failure::Other(anyhow::anyhow!("execution failed: {e}")))?;
    }
    Ok(format!(
        "\ndone: every device finished where the plan says, makespan {} s\n",
        n(makespan)
    ))
}
