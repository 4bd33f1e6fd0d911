//! The throughput comparison behind `cargo xtask throughput` (issue 14 item 7): every protocol of
//! `protocols/` on its deck, run through the live path exactly as `gantry run` runs it, planned and
//! executed motion both judged by the independent checker, and set against the schedules a simpler
//! controller would reach with the same engine:
//!
//! * **gantry** — the script through [`LiveEngine::run_script`] on simulated controllers in virtual
//!   time; the makespan of what the controllers ran.
//! * **one at a time** — each script line (one arm's request) submitted only after everything before
//!   it has ended, through the same live path.
//! * **zone lock** — a schedule computed from each line's duration planned with its arm alone on the
//!   deck: a line starts when its arm is free, after the last `wait`, and after every earlier line of
//!   another arm whose x span (the arm's rail body over the line's motion, clearances included)
//!   overlaps its own has ended ([`zone_lock`]).
//! * **lower bound** — per arm, the time its lines take with that arm alone on the deck (the other
//!   arms removed), the largest over the arms.
//! * **sharp** — gantry with sharp corners (`--smoothing sharp`): no smoothing.
//! * **plan time** — the wall time of each request's `submit` (planning and hand-over), divided among
//!   its statements; median and 95th percentile.
//!
//! The figures go to a JSON file ([`Figures`]) that a later run compares against (`--baseline`), so
//! a planner change shows as a before/after row.

use std::path::{Path, PathBuf};
use std::time::Instant;

use gantry_checker::{check, same_motion};
use gantry_dispatch::VirtualClock;
use gantry_engine::script::{LineAction, LineResult, Pace, Script};
use gantry_engine::{Config, Engine, LiveConfig, LiveEngine, Outcome, TrajectoryReport};
use gantry_geometry::{load_scene_str, Scene};
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// One protocol on one deck.
#[derive(Clone, Copy, Debug)]
pub struct Protocol {
    /// Short name (`replication-evo150`).
    pub name: &'static str,
    /// The deck file, relative to the workspace root.
    pub scene: &'static str,
    /// The script, relative to the workspace root.
    pub script: &'static str,
    /// Whether its arms work in separate regions of the rail (the 15 % target applies).
    pub separate: bool,
}

/// The embedded default deck's file.
pub const DEFAULT_DECK: &str = "crates/geometry/scenes/evo150.toml";

/// Every protocol, in table order.
pub const PROTOCOLS: &[Protocol] = &[
    Protocol {
        name: "replication-evo150",
        scene: DEFAULT_DECK,
        script: "protocols/replication-evo150.gantry",
        separate: false,
    },
    Protocol {
        name: "dilution-evo150",
        scene: DEFAULT_DECK,
        script: "protocols/dilution-evo150.gantry",
        separate: true,
    },
    Protocol {
        name: "replication-evo150-tips",
        scene: DEFAULT_DECK,
        script: "protocols/replication-evo150-tips.gantry",
        separate: false,
    },
    Protocol {
        name: "dilution-evo150-tips",
        scene: DEFAULT_DECK,
        script: "protocols/dilution-evo150-tips.gantry",
        separate: true,
    },
    Protocol {
        name: "worst-evo150",
        scene: DEFAULT_DECK,
        script: "protocols/worst-evo150.gantry",
        separate: false,
    },
    Protocol {
        name: "stamping-evo150-mca96",
        scene: "scenes/evo150-mca96.toml",
        script: "protocols/stamping-evo150-mca96.gantry",
        separate: true,
    },
    Protocol {
        name: "dilution-evo100",
        scene: "scenes/evo100.toml",
        script: "protocols/dilution-evo100.gantry",
        separate: false,
    },
    Protocol {
        name: "worst-evo200",
        scene: "scenes/evo200-2roma.toml",
        script: "protocols/worst-evo200.gantry",
        separate: false,
    },
];

/// The workspace root (this crate lives two levels below it).
pub fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .nth(2)
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

/// A protocol's deck text and script text.
pub fn load(p: &Protocol) -> Result<(String, String), String> {
    let read = |rel: &str| {
        std::fs::read_to_string(root().join(rel)).map_err(|e| format!("cannot read {rel}: {e}"))
    };
    Ok((read(p.scene)?, read(p.script)?))
}

/// The shortened protocol: the lines outside `# [block …]` sections and those of blocks marked
/// `short` (see protocols/generate.py).
pub fn shorten(script: &str) -> String {
    let mut keep = true;
    let mut out = String::new();
    for line in script.lines() {
        if let Some(rest) = line.trim_start().strip_prefix("# [block ") {
            let head = rest.split(']').next().unwrap_or("");
            keep = head.contains("short");
        }
        if keep {
            out.push_str(line);
        }
        out.push('\n');
    }
    out
}

/// The root arm of a body: the end of its parent chain.
pub fn root_of(scene: &Scene, id: &str) -> Option<String> {
    let mut b = scene.body_id(id)?;
    while let Some(p) = scene.body(b).parent {
        b = p;
    }
    Some(scene.body(b).id.clone())
}

/// What a live run produced.
#[derive(Clone, Debug)]
pub struct LiveRun {
    /// Makespan of what the controllers ran (s).
    pub makespan: f64,
    /// Per script line with a request: the arm it addresses and its statement count.
    pub lines: Vec<LineInfo>,
    /// Wall time of planning per statement (µs), one sample per statement.
    pub plan_us: Vec<f64>,
    /// Statements run.
    pub statements: usize,
}

/// A request line of a script as run.
#[derive(Clone, Debug, PartialEq)]
pub struct LineInfo {
    /// Index of the line among the script's lines with a command.
    pub index: usize,
    /// The root arm its statements address.
    pub arm: String,
}

fn json(r: &TrajectoryReport) -> Result<Value, String> {
    serde_json::to_value(r).map_err(|e| format!("a report does not serialise: {e}"))
}

/// Checks the engine's timeline and what ran with the checker, that they are one motion and that
/// every statement reached its target.
pub fn check_live(live: &LiveEngine, what: &str) -> Result<TrajectoryReport, String> {
    let planned = json(&live.report())?;
    let executed = live
        .executed_report()
        .map_err(|e| format!("{what}: executed report: {e}"))?;
    let ran = json(&executed)?;
    for (name, r) in [("planned", &planned), ("executed", &ran)] {
        let v = check(r);
        if !v.is_empty() {
            let list: Vec<String> = v.iter().take(5).map(|v| format!("  {v}")).collect();
            return Err(format!(
                "{what}: the {name} motion breaks:\n{}",
                list.join("\n")
            ));
        }
    }
    let diverged = same_motion(&planned, &ran);
    if !diverged.is_empty() {
        return Err(format!(
            "{what}: plan and execution differ: {}",
            diverged[0]
        ));
    }
    if let Some(m) = executed
        .moves
        .iter()
        .find(|m| m.outcome != Some(Outcome::Done))
    {
        return Err(format!(
            "{what}: `{}` ended {:?}: {}",
            m.request,
            m.outcome,
            m.reason.clone().unwrap_or_default()
        ));
    }
    Ok(executed)
}

/// Runs `script` on `scene` through the live path as `gantry run` does, checks it
/// ([`check_live`]) and times every request's planning.
pub fn run_gantry(scene: &Scene, config: Config, script: &str) -> Result<LiveRun, String> {
    run_gantry_with(scene, config, LiveConfig::default(), script)
}

/// [`run_gantry`] with the live engine's settings (active evading on or off).
pub fn run_gantry_with(
    scene: &Scene,
    config: Config,
    live: LiveConfig,
    script: &str,
) -> Result<LiveRun, String> {
    let parsed = Script::parse(script, scene, config.units).map_err(|e| e.to_string())?;
    let time = VirtualClock::new();
    let engine = Engine::new(scene.clone(), config).map_err(|e| e.to_string())?;
    let live = LiveEngine::simulated_with(engine, time.clock(), live).map_err(|e| e.to_string())?;
    let mut last = Instant::now();
    let mut deltas: Vec<(usize, f64, bool)> = Vec::new();
    let run = live
        .run_script(&parsed, Pace::Virtual(&time), |l| {
            let now = Instant::now();
            // Between two callbacks a request line without `@` does nothing but its submit.
            let timed = l.line.at.is_none();
            deltas.push((l.line.number, (now - last).as_secs_f64() * 1e6, timed));
            last = Instant::now();
        })
        .map_err(|e| e.to_string())?;
    if let Some(r) = run.refused().next() {
        if let LineResult::Refused(reason) = &r.result {
            return Err(format!(
                "line {} `{}` refused: {reason}",
                r.line.number, r.line.text
            ));
        }
    }
    let executed = check_live(&live, "gantry")?;
    let mut lines = Vec::new();
    let mut plan_us = Vec::new();
    let mut statements = 0;
    for (k, (l, (_, us, timed))) in run.lines.iter().zip(&deltas).enumerate() {
        let LineResult::Submitted(ids) = &l.result else {
            continue;
        };
        statements += ids.len();
        if *timed && !ids.is_empty() {
            plan_us.extend(std::iter::repeat_n(us / ids.len() as f64, ids.len()));
        }
        let mut arms: Vec<String> = ids
            .iter()
            .flat_map(|id| live.summaries(*id))
            .filter_map(|s| root_of(scene, &s.record.device))
            .collect();
        arms.sort();
        arms.dedup();
        match arms.as_slice() {
            [arm] => lines.push(LineInfo {
                index: k,
                arm: arm.clone(),
            }),
            _ => {
                return Err(format!(
                    "line {} `{}` addresses {} arms ({}); write one arm per line",
                    l.line.number,
                    l.line.text,
                    arms.len(),
                    arms.join(", ")
                ))
            }
        }
    }
    Ok(LiveRun {
        makespan: executed.makespan,
        lines,
        plan_us,
        statements,
    })
}

/// Each line submitted only after everything before it has ended (one arm at a time), through the
/// live path; checked. Returns the makespan.
pub fn one_at_a_time(scene: &Scene, config: Config, script: &str) -> Result<f64, String> {
    let parsed = Script::parse(script, scene, config.units).map_err(|e| e.to_string())?;
    let time = VirtualClock::new();
    let engine = Engine::new(scene.clone(), config).map_err(|e| e.to_string())?;
    let live = LiveEngine::simulated(engine, time.clock()).map_err(|e| e.to_string())?;
    for line in &parsed.lines {
        match &line.action {
            LineAction::Request { text, .. } => {
                live.submit(text)
                    .map_err(|e| format!("line {} `{text}`: {e}", line.number))?;
                time.run_until_idle();
            }
            LineAction::Wait => {}
            _ => {
                return Err(format!(
                    "line {}: only requests and `wait` are timed",
                    line.number
                ))
            }
        }
    }
    time.run_until_idle();
    Ok(check_live(&live, "one at a time")?.makespan)
}

/// The deck with only `arm` and the bodies riding on it (the other arms removed).
pub fn alone_scene(scene_toml: &str, arm: &str) -> Result<Scene, String> {
    let mut table: toml::Table = scene_toml.parse().map_err(|e| format!("deck: {e}"))?;
    let devices = table
        .get("device")
        .and_then(|d| d.as_array())
        .cloned()
        .unwrap_or_default();
    let parent = |id: &str| -> Option<String> {
        devices
            .iter()
            .find(|d| d.get("id").and_then(|v| v.as_str()) == Some(id))
            .and_then(|d| d.get("parent"))
            .and_then(|p| p.as_str())
            .map(str::to_owned)
    };
    let root = |id: &str| {
        let mut cur = id.to_owned();
        let mut steps = 0;
        while let Some(p) = parent(&cur) {
            cur = p;
            steps += 1;
            if steps > devices.len() {
                break;
            }
        }
        cur
    };
    let kept: Vec<toml::Value> = devices
        .iter()
        .filter(|d| d.get("id").and_then(|v| v.as_str()).map(&root).as_deref() == Some(arm))
        .cloned()
        .collect();
    table.insert("device".into(), toml::Value::Array(kept));
    let text = toml::to_string(&table).map_err(|e| format!("deck: {e}"))?;
    load_scene_str(&text, &format!("<deck with {arm} alone>")).map_err(|e| e.to_string())
}

/// One line as planned with its arm alone.
#[derive(Clone, Debug, PartialEq)]
pub struct LockLine {
    /// The arm.
    pub arm: String,
    /// Its duration alone (s).
    pub duration: f64,
    /// The x span its arm's rail body covers during it, clearances included.
    pub span: [f64; 2],
    /// Whether a `wait` comes before it (after the previous line).
    pub after_wait: bool,
}

/// The static zone lock schedule of `lines` (in script order): line i starts when its arm has ended
/// its previous line, after every line before a `wait` that precedes it, and after every earlier
/// line of another arm whose x span overlaps its own has ended (the lock is granted in order).
/// Returns the makespan.
pub fn zone_lock(lines: &[LockLine]) -> f64 {
    let mut ends: Vec<f64> = Vec::with_capacity(lines.len());
    let mut barrier = 0.0_f64;
    let mut makespan = 0.0_f64;
    for (i, l) in lines.iter().enumerate() {
        if l.after_wait {
            barrier = makespan;
        }
        let mut start = barrier;
        for (j, e) in lines[..i].iter().enumerate() {
            let overlaps = e.span[0] < l.span[1] && l.span[0] < e.span[1];
            if e.arm == l.arm || overlaps {
                start = start.max(ends[j]);
            }
        }
        let end = start + l.duration;
        ends.push(end);
        makespan = makespan.max(end);
    }
    makespan
}

/// Per line its [`LockLine`], and per arm the time it needs alone (s).
pub type Alone = (Vec<LockLine>, Vec<(String, f64)>);

/// Per line, its duration and x span with its arm alone; and per arm the time it needs alone (the
/// lower bound is the largest). `lines` says which arm each request line addresses.
pub fn alone(
    scene_toml: &str,
    config: &Config,
    script: &str,
    lines: &[LineInfo],
) -> Result<Alone, String> {
    let full = load_scene_str(scene_toml, "deck").map_err(|e| e.to_string())?;
    let parsed = Script::parse(script, &full, config.units).map_err(|e| e.to_string())?;
    let mut arms: Vec<String> = lines.iter().map(|l| l.arm.clone()).collect();
    arms.sort();
    arms.dedup();
    let mut per_line: Vec<Option<(f64, [f64; 2])>> = vec![None; parsed.lines.len()];
    let mut needs = Vec::new();
    for arm in &arms {
        let scene = alone_scene(scene_toml, arm)?;
        let engine = Engine::new(scene.clone(), config.clone()).map_err(|e| e.to_string())?;
        let mut windows = Vec::new();
        for l in lines.iter().filter(|l| &l.arm == arm) {
            let LineAction::Request { text, .. } = &parsed.lines[l.index].action else {
                continue;
            };
            let plan = engine
                .plan_at(text, 0.0)
                .map_err(|e| format!("{arm} alone: `{text}`: {e}"))?;
            let start = plan
                .moves()
                .iter()
                .map(|m| m.record.start)
                .fold(f64::INFINITY, f64::min);
            let end = plan
                .moves()
                .iter()
                .map(|m| m.record.end)
                .fold(0.0, f64::max);
            engine.commit(&plan).map_err(|e| e.to_string())?;
            windows.push((l.index, start, end));
        }
        let report = engine.report();
        let v = check(&json(&report)?);
        if !v.is_empty() {
            return Err(format!("{arm} alone: the plan breaks: {}", v[0]));
        }
        let body = scene
            .body_id(arm)
            .map(|b| scene.body(b).clone())
            .ok_or_else(|| format!("no arm `{arm}`"))?;
        let track = report
            .bodies
            .iter()
            .find(|b| &b.id == arm)
            .and_then(|b| b.origin.get("x"))
            .cloned()
            .unwrap_or_default();
        for (index, start, end) in windows {
            let (lo, hi) = x_extremes(&track, start, end);
            let span = [
                lo + body.shape.min[0] - body.clearance,
                hi + body.shape.max[0] + body.clearance,
            ];
            per_line[index] = Some((end - start, span));
        }
        needs.push((arm.clone(), report.makespan));
    }
    let mut out = Vec::new();
    let mut after_wait = false;
    for (k, line) in parsed.lines.iter().enumerate() {
        if matches!(line.action, LineAction::Wait) {
            after_wait = true;
            continue;
        }
        let Some((duration, span)) = per_line[k] else {
            continue;
        };
        let arm = lines
            .iter()
            .find(|l| l.index == k)
            .map(|l| l.arm.clone())
            .unwrap_or_default();
        out.push(LockLine {
            arm,
            duration,
            span,
            after_wait,
        });
        after_wait = false;
    }
    Ok((out, needs))
}

/// Smallest and largest value of a piecewise cubic track over `[t0, t1]` (segment ends and
/// 32 samples per segment; the rail moves are monotone between waypoints).
fn x_extremes(track: &[gantry_engine::SegmentJson], t0: f64, t1: f64) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for s in track {
        if s.t1 < t0 || s.t0 > t1 {
            continue;
        }
        let (a, b) = (s.t0.max(t0), s.t1.min(t1));
        for k in 0..=32 {
            let t = a + (b - a) * f64::from(k) / 32.0 - s.t0;
            let x = ((s.c[3] * t + s.c[2]) * t + s.c[1]) * t + s.c[0];
            lo = lo.min(x);
            hi = hi.max(x);
        }
    }
    if lo > hi {
        // No segment in the window: the last position held.
        let x = track.last().map_or(0.0, |s| {
            let t = s.t1 - s.t0;
            ((s.c[3] * t + s.c[2]) * t + s.c[1]) * t + s.c[0]
        });
        return (x, x);
    }
    (lo, hi)
}

/// The figures of one protocol.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Figures {
    /// Protocol name.
    pub protocol: String,
    /// Deck file.
    pub deck: String,
    /// Whether its arms work in separate regions.
    pub separate: bool,
    /// Request lines and statements.
    pub lines: usize,
    /// Statements.
    pub statements: usize,
    /// gantry's makespan (s).
    pub gantry: f64,
    /// One arm at a time (s).
    pub one_at_a_time: f64,
    /// Static zone lock (s).
    pub zone_lock: f64,
    /// Lower bound (s) and the arm that sets it.
    pub lower_bound: f64,
    /// The arm needing the most time alone.
    pub busiest_arm: String,
    /// gantry with sharp corners (s).
    pub sharp: f64,
    /// Plan time per statement, median and 95th percentile (µs).
    pub plan_median_us: f64,
    /// 95th percentile (µs).
    pub plan_p95_us: f64,
    /// The raw samples (µs), for percentiles over several protocols.
    #[serde(default)]
    pub plan_us: Vec<f64>,
}

/// A saved run: the figures of every protocol and where they come from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Saved {
    /// `git describe` (or "unknown") of the run.
    pub revision: String,
    /// Whether the shortened protocols were run.
    pub short: bool,
    /// The figures.
    pub figures: Vec<Figures>,
}

/// The `q`-quantile (0..1) of `samples` by the nearest-rank rule.
pub fn quantile(samples: &[f64], q: f64) -> f64 {
    if samples.is_empty() {
        return f64::NAN;
    }
    let mut v = samples.to_vec();
    v.sort_by(f64::total_cmp);
    let rank = (q * v.len() as f64).ceil() as usize;
    v[rank.clamp(1, v.len()) - 1]
}

/// The sharp-corner configuration (`gantry run --smoothing sharp`).
pub fn sharp_config() -> Config {
    Config {
        smoothing: Some(gantry_spline::SmoothingConfig {
            strategy: gantry_spline::SmoothingStrategy::SharpCorners,
            ..gantry_spline::SmoothingConfig::default()
        }),
        ..Config::default()
    }
}

/// Measures one protocol. `step` is told what is being done.
pub fn measure(p: &Protocol, short: bool, step: impl FnMut(&str)) -> Result<Figures, String> {
    measure_with(p, short, &LiveConfig::default(), step)
}

/// [`measure`] with gantry's live engine set up by `live` (the other columns keep the defaults:
/// one at a time has nothing queued to go ahead of).
pub fn measure_with(
    p: &Protocol,
    short: bool,
    live: &LiveConfig,
    mut step: impl FnMut(&str),
) -> Result<Figures, String> {
    let (deck, text) = load(p)?;
    let script = if short { shorten(&text) } else { text };
    let scene = load_scene_str(&deck, p.scene).map_err(|e| e.to_string())?;
    let with = |e: String| format!("{}: {e}", p.name);
    step("gantry");
    let run = run_gantry_with(&scene, Config::default(), live.clone(), &script).map_err(with)?;
    step("sharp corners");
    let sharp = run_gantry_with(&scene, sharp_config(), live.clone(), &script).map_err(with)?;
    step("one at a time");
    let serial = one_at_a_time(&scene, Config::default(), &script).map_err(with)?;
    step("arms alone");
    let (lock_lines, needs) =
        alone(&deck, &Config::default(), &script, &run.lines).map_err(with)?;
    let (busiest, bound) =
        needs
            .iter()
            .cloned()
            .fold((String::new(), 0.0), |a, b| if b.1 > a.1 { b } else { a });
    Ok(Figures {
        protocol: p.name.into(),
        deck: p.scene.into(),
        separate: p.separate,
        lines: run.lines.len(),
        statements: run.statements,
        gantry: run.makespan,
        one_at_a_time: serial,
        zone_lock: zone_lock(&lock_lines),
        lower_bound: bound,
        busiest_arm: busiest,
        sharp: sharp.makespan,
        plan_median_us: quantile(&run.plan_us, 0.5),
        plan_p95_us: quantile(&run.plan_us, 0.95),
        plan_us: run.plan_us,
    })
}

fn s(v: f64) -> String {
    format!("{v:.1}")
}

/// The table (Markdown), with a before row under each protocol found in `baseline`.
pub fn table(figs: &[Figures], baseline: Option<&Saved>) -> String {
    let mut out = String::from(
        "| protocol | deck | arms apart | statements | gantry s | one at a time s | zone lock s | lower bound s (arm) | sharp s | gantry / bound | speed-up vs one at a time (at best) | plan µs median / p95 |\n\
         |---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    let row = |f: &Figures, label: &str| {
        format!(
            "| {}{label} | {} | {} | {} | {} | {} | {} | {} ({}) | {} | {:.2} | {:.2}× ({:.2}×) | {:.0} / {:.0} |\n",
            f.protocol,
            f.deck.rsplit('/').next().unwrap_or(&f.deck),
            if f.separate { "yes" } else { "no" },
            f.statements,
            s(f.gantry),
            s(f.one_at_a_time),
            s(f.zone_lock),
            s(f.lower_bound),
            f.busiest_arm,
            s(f.sharp),
            f.gantry / f.lower_bound,
            f.one_at_a_time / f.gantry,
            f.one_at_a_time / f.lower_bound,
            f.plan_median_us,
            f.plan_p95_us
        )
    };
    for f in figs {
        if let Some(b) = baseline.and_then(|b| b.figures.iter().find(|g| g.protocol == f.protocol))
        {
            let tag = baseline.map_or(String::new(), |b| format!(" (before, {})", b.revision));
            out.push_str(&row(b, &tag));
            out.push_str(&row(f, " (after)"));
        } else {
            out.push_str(&row(f, ""));
        }
    }
    out
}

/// The plan-time percentiles over the protocols on the default deck (µs): median, p95.
pub fn default_deck_plan_time(figs: &[Figures]) -> (f64, f64) {
    let all: Vec<f64> = figs
        .iter()
        .filter(|f| f.deck == DEFAULT_DECK)
        .flat_map(|f| f.plan_us.iter().copied())
        .collect();
    (quantile(&all, 0.5), quantile(&all, 0.95))
}

/// A bar chart of the makespans per protocol (hand-written SVG, no plotting dependency).
pub fn svg(figs: &[Figures]) -> String {
    type Series<'a> = (&'a str, &'a str, fn(&Figures) -> f64);
    let series: [Series<'_>; 5] = [
        ("gantry", "#1f77b4", |f| f.gantry),
        ("sharp corners", "#aec7e8", |f| f.sharp),
        ("zone lock", "#ff7f0e", |f| f.zone_lock),
        ("one at a time", "#d62728", |f| f.one_at_a_time),
        ("lower bound", "#2ca02c", |f| f.lower_bound),
    ];
    let max = figs
        .iter()
        .flat_map(|f| series.iter().map(move |(_, _, g)| g(f)))
        .fold(1.0, f64::max);
    let (left, bar, gap, group_gap, width) = (190.0, 12.0, 2.0, 18.0, 560.0);
    let group = series.len() as f64 * (bar + gap) + group_gap;
    let height = 40.0 + figs.len() as f64 * group + 40.0;
    let mut out = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{}\" height=\"{height}\" font-family=\"sans-serif\" font-size=\"11\">\n\
         <rect width=\"100%\" height=\"100%\" fill=\"white\"/>\n\
         <text x=\"10\" y=\"18\" font-size=\"13\">Makespan per protocol (s, shorter is better)</text>\n",
        left + width + 80.0
    );
    for (k, f) in figs.iter().enumerate() {
        let y0 = 36.0 + k as f64 * group;
        out.push_str(&format!(
            "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{}</text>\n",
            left - 8.0,
            y0 + 2.5 * (bar + gap) + 4.0,
            f.protocol
        ));
        for (i, (_, colour, g)) in series.iter().enumerate() {
            let v = g(f);
            let y = y0 + i as f64 * (bar + gap);
            let w = v / max * width;
            out.push_str(&format!(
                "<rect x=\"{left}\" y=\"{y}\" width=\"{w:.1}\" height=\"{bar}\" fill=\"{colour}\"/>\
                 <text x=\"{:.1}\" y=\"{:.1}\">{v:.1}</text>\n",
                left + w + 4.0,
                y + bar - 2.0
            ));
        }
    }
    let ly = height - 20.0;
    for (i, (name, colour, _)) in series.iter().enumerate() {
        let x = left + i as f64 * 110.0;
        out.push_str(&format!(
            "<rect x=\"{x}\" y=\"{}\" width=\"10\" height=\"10\" fill=\"{colour}\"/><text x=\"{}\" y=\"{ly}\">{name}</text>\n",
            ly - 9.0,
            x + 14.0
        ));
    }
    out.push_str("</svg>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(arm: &str, duration: f64, span: [f64; 2], after_wait: bool) -> LockLine {
        LockLine {
            arm: arm.into(),
            duration,
            span,
            after_wait,
        }
    }

    #[test]
    fn zone_lock_runs_apart_arms_together_and_overlapping_ones_in_turn() {
        // a: 0..2; b apart from a: 0..3; c (arm a again) after a: 2..3; d overlaps b: after b, 3..4.
        let lines = [
            line("a", 2.0, [0.0, 100.0], false),
            line("b", 3.0, [200.0, 300.0], false),
            line("a", 1.0, [0.0, 100.0], false),
            line("c", 1.0, [250.0, 400.0], false),
        ];
        assert_eq!(zone_lock(&lines), 4.0);
    }

    #[test]
    fn zone_lock_waits_for_everything_before_a_wait() {
        // a 0..2, b 0..1; wait; b 2..3.
        let lines = [
            line("a", 2.0, [0.0, 100.0], false),
            line("b", 1.0, [200.0, 300.0], false),
            line("b", 1.0, [200.0, 300.0], true),
        ];
        assert_eq!(zone_lock(&lines), 3.0);
    }

    #[test]
    fn zone_lock_spans_that_only_touch_do_not_block() {
        let lines = [
            line("a", 2.0, [0.0, 100.0], false),
            line("b", 2.0, [100.0, 200.0], false),
        ];
        assert_eq!(zone_lock(&lines), 2.0);
    }

    #[test]
    fn quantile_is_nearest_rank() {
        let v: Vec<f64> = (1..=20).map(f64::from).collect();
        assert_eq!(quantile(&v, 0.5), 10.0);
        assert_eq!(quantile(&v, 0.95), 19.0);
        assert_eq!(quantile(&[7.0], 0.95), 7.0);
    }

    #[test]
    fn shorten_keeps_lines_outside_blocks_and_short_blocks() {
        let text = "a\n# [block 1, short] x\nb\n# [block 2] y\nc\n# [block 3, short] z\nd\n";
        let short = shorten(text);
        let kept: Vec<&str> = short.lines().filter(|l| !l.is_empty()).collect();
        assert_eq!(
            kept,
            [
                "a",
                "# [block 1, short] x",
                "b",
                "# [block 3, short] z",
                "d"
            ]
        );
    }
}
