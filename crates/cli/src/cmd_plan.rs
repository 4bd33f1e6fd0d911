//! `gantry plan` and `gantry run`: plan requests on the engine and print waypoints, times and the
//! makespan, or the trajectory report (`--json`).

use gantry_engine::script::{LineResult, LineRun, Pace};
use gantry_engine::{Config, Engine, EngineError, LiveEngine, MoveSummary, TrajectoryReport};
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
pub fn plan(scene: Scene, config: Config, request: &str, as_json: bool) -> Result<String, Failure> {
    let engine = Engine::new(scene, config).map_err(engine_error)?;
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

/// Busy and idle time per root arm (its children count for it) in a report.
fn busy_lines(report: &TrajectoryReport) -> String {
    let mut out = String::new();
    for b in report.bodies.iter().filter(|b| b.parent.is_none()) {
        let prefix = format!("{}/", b.id);
        let mut intervals: Vec<(f64, f64)> = report
            .bodies
            .iter()
            .filter(|c| c.id == b.id || c.id.starts_with(&prefix))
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
    out
}

/// Smoothing, evasions, waits and pushes of a statement's steps, in words.
fn notes(summaries: &[MoveSummary]) -> String {
    let mut notes = Vec::new();
    if summaries.iter().any(|s| s.smoothed) {
        notes.push("smoothed".to_string());
    }
    let evasions: usize = summaries.iter().map(|s| s.evasions).sum();
    if evasions > 0 {
        notes.push(format!("{evasions} evading point(s)"));
    }
    let waits: usize = summaries.iter().map(|s| s.waits).sum();
    if waits > 0 {
        notes.push(format!("{waits} wait(s)"));
    }
    // Names the steps list (bodies moved aside, statements gone ahead of), once each in a row.
    let mut names = |what: &str, of: fn(&MoveSummary) -> &[String]| {
        let mut all: Vec<&str> = summaries
            .iter()
            .flat_map(|s| of(s).iter().map(String::as_str))
            .collect();
        all.dedup();
        if !all.is_empty() {
            notes.push(format!("{what}: {}", all.join(", ")));
        }
    };
    names("moved aside", |s| &s.pushed);
    names("went ahead of", |s| &s.ahead_of);
    notes.join(", ")
}

/// One line of the summary per statement of what ran: outcome, times, where it ended.
fn outcome_line(m: &gantry_engine::MoveJson, notes: &str) -> String {
    let outcome = m.outcome.map_or("running", |o| o.word());
    let mut line = format!(
        "{}: {outcome} {} s .. {} s",
        m.request,
        n(m.start),
        n(m.end)
    );
    if let Some(p) = m.position {
        line.push_str(&format!(" at ({}, {}, {})", n(p[0]), n(p[1]), n(p[2])));
    }
    if let Some(r) = &m.reason {
        line.push_str(&format!(" — {r}"));
    }
    if !notes.is_empty() {
        line.push_str(&format!("  — {notes}"));
    }
    line.push('\n');
    line
}

/// `gantry run`: checks the whole script, then executes it through the live path (virtual time
/// unless `speed` is given) and prints what ran; exit code 3 when a line was refused.
pub fn run(
    scene: Scene,
    config: Config,
    file: &str,
    script: &str,
    as_json: bool,
    speed: Option<f64>,
) -> Result<String, Failure> {
    let parsed = gantry_engine::script::Script::parse(script, &scene, config.units)
        .map_err(|e| bad(format!("{file}:{e}")))?;
    let engine = Engine::new(scene, config).map_err(engine_error)?;
    let virtual_time = gantry_dispatch::VirtualClock::new();
    let clock = match speed {
        None => virtual_time.clock(),
        Some(s) => {
            gantry_dispatch::Clock::scaled(s).map_err(|e| bad(format!("--speed {s}: {e}")))?
        }
    };
    let live = LiveEngine::simulated(engine, clock).map_err(engine_error)?;
    let pace = match speed {
        None => Pace::Virtual(&virtual_time),
        Some(_) => Pace::RealTime,
    };
    // On a terminal only (indicatif draws nothing when stderr is a pipe or a file).
    let bar = if as_json {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(parsed.lines.len() as u64)
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template("running {bar:30} {pos}/{len} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let run = live
        .run_script(&parsed, pace, |l| {
            bar.set_message(format!("line {}", l.line.number));
            bar.inc(1);
        })
        .map_err(|e| {
            bar.abandon();
            Failure::Other(anyhow::anyhow!("{file}: {e}"))
        })?;
    bar.finish_and_clear();
    let refused: Vec<&LineRun> = run.refused().collect();
    let out = if as_json {
        json(&run.report)?
    } else {
        let mut out = String::new();
        let statements = live.moves();
        for (k, m) in run.report.moves.iter().enumerate() {
            // Statements come first, in submission order; refused lines after them.
            let notes = statements
                .get(k)
                .map(|(id, _, _)| notes(&live.summaries(*id)))
                .unwrap_or_default();
            out.push_str(&outcome_line(m, &notes));
        }
        out.push_str(&format!("\nmakespan: {} s\n", n(run.report.makespan)));
        out.push_str(&busy_lines(&run.report));
        let (mut evasions, mut waits, mut pushes) = (0, 0, 0);
        for (id, _, _) in live.moves() {
            for s in live.summaries(id) {
                evasions += s.evasions;
                waits += s.waits;
                pushes += s.pushed.len();
            }
        }
        out.push_str(&format!(
            "evading points: {evasions}, waits: {waits}, bodies moved aside: {pushes}\n"
        ));
        for l in &refused {
            if let LineResult::Refused(reason) = &l.result {
                out.push_str(&format!(
                    "{file}:{}: refused at t = {} s: {reason}\n",
                    l.line.number,
                    n(l.time)
                ));
            }
        }
        out.push_str(&format!(
            "executed through the live path on {} simulated controllers ({}); the report above is what they ran\n",
            live.dispatcher().devices().len(),
            if speed.is_some() { "real time" } else { "virtual time" }
        ));
        out
    };
    if refused.is_empty() {
        Ok(out)
    } else {
        Err(Failure::Partial(out))
    }
}

/// The built-in protocol of `gantry demo`: tips, pipetting, and the gripper carrying the plate to the
/// cooled carrier and back while the pipetting arm gets out of its way.
pub const DEMO: &str = include_str!("demo.gantry");

/// `gantry demo`: runs [`DEMO`] through the live path on the default deck in (scaled) real time and
/// shows the devices live.
pub fn demo(scene: Scene, speed: f64) -> Result<String, Failure> {
    use std::io::Write;
    let config = Config::default();
    let parsed = gantry_engine::script::Script::parse(DEMO, &scene, config.units)
        .map_err(|e| Failure::Other(anyhow::anyhow!("demo script: {e}")))?;
    let engine = Engine::new(scene, config).map_err(engine_error)?;
    let clock =
        gantry_dispatch::Clock::scaled(speed).map_err(|e| bad(format!("--speed {speed}: {e}")))?;
    let live = LiveEngine::simulated(engine, clock.clone()).map_err(engine_error)?;
    println!("demo: the built-in protocol at {speed}x on the default deck (Ctrl-C stops)");
    let watch = ["liha", "liha/1", "roma", "roma/1", "mca96"];
    let done = std::sync::atomic::AtomicBool::new(false);
    let run = std::thread::scope(|scope| {
        let view = scope.spawn(|| {
            while !done.load(std::sync::atomic::Ordering::Relaxed) {
                let t = clock.now();
                let mut line = format!("\rt = {:>6} s ", n(t));
                for d in watch {
                    if let Ok(p) = live.dispatcher().position(d) {
                        let p: Vec<String> = p.iter().map(|v| format!("{v:7.1}")).collect();
                        line.push_str(&format!(" | {d} {}", p.join(" ")));
                    }
                }
                print!("{line}");
                let _ = std::io::stdout().flush();
                std::thread::sleep(std::time::Duration::from_millis(100));
            }
        });
        let run = live.run_script(&parsed, Pace::RealTime, |_| {});
        done.store(true, std::sync::atomic::Ordering::Relaxed);
        let _ = view.join();
        run
    })
    .map_err(|e| Failure::Other(anyhow::anyhow!("demo: {e}")))?;
    let failed: Vec<&gantry_engine::MoveJson> = run
        .report
        .moves
        .iter()
        .filter(|m| m.outcome != Some(gantry_engine::Outcome::Done))
        .collect();
    if !failed.is_empty() {
        let list: Vec<String> = failed.iter().map(|m| outcome_line(m, "")).collect();
        return Err(Failure::Other(anyhow::anyhow!(
            "demo: not every move was done:\n{}",
            list.join("")
        )));
    }
    Ok(format!(
        "\ndone: every move of the protocol reached its target, makespan {} s\n",
        n(run.report.makespan)
    ))
}
