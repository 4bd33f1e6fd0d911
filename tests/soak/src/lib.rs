//! The soak: random decks and random request streams, planned and executed through the live path
//! with random pauses, resumes, aborts and injected controller faults, and every plan and every
//! execution judged by the independent checker (`gantry-checker`, the same code as the workspace
//! integration tests) — issue 16, "never a colliding plan, never a colliding execution".
//!
//! A case is a pure function of `(seed, case)` ([`rng::Rng::for_case`]): a deck ([`deck::Deck`]),
//! a stream of requests and events ([`stream::stream`]), then
//!
//! 1. **planned**: each request planned on a planning engine at its arrival time (`Engine::plan_at`),
//!    its report checked, the plan committed — or refused, and then the refusal must be a typed
//!    [`EngineError`] that is not `Internal` and the timeline must be unchanged;
//! 2. **executed**: the same requests submitted to a [`LiveEngine`] on simulated controllers and a
//!    virtual clock, with the stream's events in between (pause, resume, abort, controller faults of
//!    every kind). At the end everything runs out, what is paused or held is aborted, and then every
//!    handle must have resolved, the engine's timeline and the controllers' logs must both pass the
//!    checker and be one motion, and the outcomes in the report of what ran must match the handles.
//!
//! [`run`] adds the cases up into a [`Tally`]; any broken rule, unresolved handle, internal error
//! or panic is a [`Finding`] with the command that reproduces it. `cargo xtask soak` runs the long
//! version, `tests/integration/soak.rs` a bounded one inside the test command.

pub mod deck;
pub mod rng;
pub mod stream;

use std::collections::BTreeMap;
use std::fmt;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::Instant;

use gantry_checker::{check, same_motion_within, Kind, Violation, SAME_MOTION_TOL};
use gantry_dispatch::{
    InjectedDrift, InjectedFault, InjectedKind, InjectedRejection, VirtualClock,
};
use gantry_engine::{
    Config, Engine, EngineError, LiveEngine, MoveFailure, MoveHandle, MoveReason, MoveState,
    Outcome,
};
use gantry_geometry::load_scene_str;
use serde_json::Value;

use crate::deck::Deck;
use crate::rng::Rng;
use crate::stream::{stream, Event, Step};

/// How much to run.
#[derive(Clone, Debug)]
pub struct Settings {
    /// Number of cases.
    pub cases: u64,
    /// Seed of the run; case `k` of seed `s` is the same everywhere.
    pub seed: u64,
    /// Run only this case (to reproduce a finding).
    pub only: Option<u64>,
    /// Most root arms per deck (1..=10).
    pub max_arms: usize,
    /// Most static boxes per deck (0..=500).
    pub max_boxes: usize,
    /// Most requests per case.
    pub max_requests: usize,
    /// Search budget per statement (expansions): an exhausted search is a clean refusal.
    pub max_expansions: usize,
    /// Whether each case's transcript is also written to stderr as it happens (`--trace`): for a
    /// case that does not end, whose transcript a finding would otherwise never show.
    pub trace: bool,
    /// Whether drifts are among the random faults. Streams without them are those of the runs
    /// before drift was added (the same draws, four kinds), so that findings of those runs rerun
    /// as they were found.
    pub drifts: bool,
    /// Where to write the last case's deck and both trajectory reports (`--dump DIR`: `deck.toml`,
    /// `planned.json`, `ran.json`), to look at a finding's motion with other tools.
    pub dump: Option<std::path::PathBuf>,
}

impl Default for Settings {
    fn default() -> Settings {
        Settings {
            cases: 200,
            seed: 1,
            only: None,
            max_arms: 10,
            max_boxes: 500,
            max_requests: 10,
            max_expansions: 20_000,
            drifts: true,
            trace: false,
            dump: None,
        }
    }
}

/// One thing the soak found wrong: a broken rule, an internal error, a lost handle or a panic.
#[derive(Clone, Debug)]
pub struct Finding {
    /// The case (with the run's seed it reproduces the finding).
    pub case: u64,
    /// The seed of the run.
    pub seed: u64,
    /// What went wrong, with the deck and the transcript.
    pub what: String,
}

impl fmt::Display for Finding {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "case {} (reproduce: cargo xtask soak --seed {} --only {}): {}",
            self.case, self.seed, self.case, self.what
        )
    }
}

/// Counts of a run.
#[derive(Clone, Debug, Default)]
pub struct Tally {
    /// Cases run.
    pub cases: u64,
    /// Root arms, bodies and static boxes over all decks, and the largest deck.
    pub arms: u64,
    /// Bodies over all decks.
    pub bodies: u64,
    /// Static boxes over all decks.
    pub boxes: u64,
    /// Most bodies in one deck.
    pub max_bodies: u64,
    /// Most static boxes in one deck.
    pub max_boxes: u64,
    /// Plans checked (each accepted request of the planning phase, and each live engine's final
    /// timeline).
    pub plans: u64,
    /// Reports of what the controllers ran checked (and compared with the engine's timeline).
    pub executions: u64,
    /// Statements accepted by the live engine.
    pub statements: u64,
    /// Of those, the ones planned ahead of queued statements (active evading, thesis §2.4.4).
    pub went_ahead: u64,
    /// Their outcomes: done, aborted, failed.
    pub outcomes: BTreeMap<String, u64>,
    /// Refused requests and control calls by typed reason (`EngineError` variant, for a bad request
    /// its `ErrorKind`).
    pub refusals: BTreeMap<String, u64>,
    /// Pause, resume and abort calls the engine accepted.
    pub controls: BTreeMap<String, u64>,
    /// Faults injected, by kind, and how many of them landed while the device was moving.
    pub faults: BTreeMap<String, u64>,
    /// Faults injected in cases that then passed every check.
    pub faults_survived: u64,
    /// Overlaps the checker found (bodies or objects): must be 0.
    pub collisions: u64,
    /// Every other broken rule the checker found: must be 0.
    pub violations: u64,
    /// Findings (must be none).
    pub findings: Vec<Finding>,
    /// The slowest case (s of wall time) and its number.
    pub slowest: (f64, u64),
    /// Wall time of the whole run (s).
    pub seconds: f64,
}

impl Tally {
    fn add(&mut self, other: Tally) {
        self.cases += other.cases;
        self.arms += other.arms;
        self.bodies += other.bodies;
        self.boxes += other.boxes;
        self.max_bodies = self.max_bodies.max(other.max_bodies);
        self.max_boxes = self.max_boxes.max(other.max_boxes);
        self.plans += other.plans;
        self.executions += other.executions;
        self.statements += other.statements;
        self.went_ahead += other.went_ahead;
        for (mine, theirs) in [
            (&mut self.outcomes, other.outcomes),
            (&mut self.refusals, other.refusals),
            (&mut self.controls, other.controls),
            (&mut self.faults, other.faults),
        ] {
            for (k, v) in theirs {
                *mine.entry(k).or_default() += v;
            }
        }
        self.faults_survived += other.faults_survived;
        self.collisions += other.collisions;
        self.violations += other.violations;
        self.findings.extend(other.findings);
        if other.slowest.0 > self.slowest.0 {
            self.slowest = other.slowest;
        }
    }

    /// Faults injected in all.
    pub fn faults_injected(&self) -> u64 {
        self.faults
            .iter()
            .filter(|(k, _)| !k.ends_with("while moving"))
            .map(|(_, v)| v)
            .sum()
    }
}

impl fmt::Display for Tally {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let map = |m: &BTreeMap<String, u64>| {
            m.iter()
                .map(|(k, v)| format!("{k} {v}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        writeln!(
            f,
            "cases {} ({} arms, {} bodies, {} static boxes; largest deck {} bodies, {} boxes)",
            self.cases, self.arms, self.bodies, self.boxes, self.max_bodies, self.max_boxes
        )?;
        writeln!(f, "plans checked {}", self.plans)?;
        writeln!(f, "executions checked {}", self.executions)?;
        writeln!(
            f,
            "statements run {} ({})",
            self.statements,
            map(&self.outcomes)
        )?;
        writeln!(
            f,
            "went ahead of queued statements (active evading) {}",
            self.went_ahead
        )?;
        writeln!(f, "refusals by reason: {}", map(&self.refusals))?;
        writeln!(f, "controls accepted: {}", map(&self.controls))?;
        writeln!(
            f,
            "faults injected {} ({}), survived {}",
            self.faults_injected(),
            map(&self.faults),
            self.faults_survived
        )?;
        writeln!(f, "collisions {}", self.collisions)?;
        writeln!(f, "other violations {}", self.violations)?;
        writeln!(f, "findings {}", self.findings.len())?;
        write!(
            f,
            "wall time {:.1} s, slowest case {} ({:.2} s)",
            self.seconds, self.slowest.1, self.slowest.0
        )
    }
}

/// Runs the cases of `settings`, calling `progress` after each with the tally so far.
pub fn run(settings: &Settings, mut progress: impl FnMut(u64, &Tally)) -> Tally {
    let start = Instant::now();
    let mut total = Tally::default();
    let cases: Vec<u64> = match settings.only {
        Some(k) => vec![k],
        None => (0..settings.cases).collect(),
    };
    for case in cases {
        total.add(run_case(settings, case));
        total.seconds = start.elapsed().as_secs_f64();
        progress(case, &total);
    }
    total
}

/// The leading identifier of a value's `Debug` form: the variant name of a typed reason.
fn variant(debug: String) -> String {
    debug
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .collect()
}

/// The typed reason of a refusal: the error's variant and, where it carries one, the kind of its
/// reason (`request/UnknownDevice`, `unreachable/NoRoute`, `refused/AlreadyHolds`,
/// `control/PauseEnded`, …).
pub fn reason(e: &EngineError) -> String {
    match e {
        EngineError::Request(r) => format!("request/{}", variant(format!("{:?}", r.kind))),
        EngineError::Unreachable { reason, .. } => {
            format!("unreachable/{}", variant(format!("{reason:?}")))
        }
        EngineError::Refused { reason, .. } => {
            format!("refused/{}", variant(format!("{reason:?}")))
        }
        EngineError::StalePlan { .. } => "stale-plan".into(),
        EngineError::TooSlow { .. } => "too-slow".into(),
        EngineError::Control { hint, .. } => format!("control/{}", variant(format!("{hint:?}"))),
        EngineError::Controllers(_) => "controllers".into(),
        EngineError::NotSimulated => "not-simulated".into(),
        EngineError::Internal { .. } => "internal".into(),
        _ => format!("other/{}", variant(format!("{e:?}"))),
    }
}

/// What a case did, line by line, for its finding; echoed to stderr as it is written when `echo`.
pub struct Transcript {
    text: String,
    echo: bool,
}

impl std::fmt::Write for Transcript {
    fn write_str(&mut self, s: &str) -> std::fmt::Result {
        if self.echo {
            eprint!("{s}");
        }
        self.text.push_str(s);
        Ok(())
    }
}

/// Runs one case; a panic anywhere in it is a finding of that case.
pub fn run_case(settings: &Settings, case: u64) -> Tally {
    let started = Instant::now();
    let mut tally = Tally {
        cases: 1,
        ..Tally::default()
    };
    let mut transcript = Transcript {
        text: String::new(),
        echo: settings.trace,
    };
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        case_body(settings, case, &mut tally, &mut transcript)
    }));
    let problem = match outcome {
        Ok(Ok(())) => None,
        Ok(Err(what)) => Some(what),
        Err(p) => Some(format!(
            "panic: {}",
            p.downcast_ref::<String>()
                .cloned()
                .or_else(|| p.downcast_ref::<&str>().map(|s| (*s).to_owned()))
                .unwrap_or_default()
        )),
    };
    if let Some(what) = problem {
        tally.findings.push(Finding {
            case,
            seed: settings.seed,
            what: format!("{what}\n{}", transcript.text),
        });
    } else {
        tally.faults_survived = tally.faults_injected();
    }
    tally.slowest = (started.elapsed().as_secs_f64(), case);
    tally
}

fn config(settings: &Settings) -> Config {
    let mut config = Config::default();
    config.budget.max_expansions = settings.max_expansions;
    config
}

/// Counts what the checker found in `report`; `Err` with the list when it found anything.
fn judge(tally: &mut Tally, what: &str, violations: Vec<Violation>) -> Result<(), String> {
    if violations.is_empty() {
        return Ok(());
    }
    for v in &violations {
        if matches!(v.kind, Kind::BodyOverlap | Kind::ObjectOverlap) {
            tally.collisions += 1;
        } else {
            tally.violations += 1;
        }
    }
    let list: Vec<String> = violations.iter().map(|v| format!("  {v}")).collect();
    Err(format!("{what} breaks:\n{}", list.join("\n")))
}

fn json<T: serde::Serialize>(value: &T) -> Result<Value, String> {
    serde_json::to_value(value).map_err(|e| format!("a report does not serialise: {e}"))
}

fn case_body(
    settings: &Settings,
    case: u64,
    tally: &mut Tally,
    transcript: &mut Transcript,
) -> Result<(), String> {
    use std::fmt::Write as _;
    let mut rng = Rng::for_case(settings.seed, case);
    let deck = Deck::random(&mut rng, settings.max_arms, settings.max_boxes);
    let requests = rng.int(1, settings.max_requests.max(1));
    let steps = stream(&mut rng, &deck, requests, settings.drifts);
    let scene = load_scene_str(&deck.toml, "soak.toml")
        .map_err(|e| format!("the generated deck is invalid: {e}\n{}", deck.toml))?;
    tally.arms = deck.arms.len() as u64;
    tally.bodies = scene.bodies.len() as u64;
    tally.boxes = deck.boxes as u64;
    tally.max_bodies = tally.bodies;
    tally.max_boxes = tally.boxes;
    let _ = writeln!(
        transcript,
        "deck: {} arms, {} bodies, {} static boxes, {} plates",
        deck.arms.len(),
        scene.bodies.len(),
        deck.boxes,
        deck.plates.len()
    );

    // 1. Planned: each request at its arrival on a planning engine.
    let engine = Engine::new(scene.clone(), config(settings))
        .map_err(|e| format!("engine for a valid deck: {e}\n{}", deck.toml))?;
    for step in &steps {
        let before = engine.makespan();
        let now = step.when * before;
        let _ = write!(transcript, "plan_at({:?}, {now}) -> ", step.request);
        match engine.plan_at(&step.request, now) {
            Ok(plan) => {
                let _ = transcript.write_str("ok\n");
                tally.plans += 1;
                let report = json(&plan.report())?;
                judge(tally, "a plan", check(&report)).map_err(|e| with_deck(e, &deck))?;
                engine
                    .commit(&plan)
                    .map_err(|e| format!("commit of a fresh plan refused: {e}"))?;
            }
            Err(e) => {
                let _ = writeln!(transcript, "{}: {e}", reason(&e));
                *tally.refusals.entry(reason(&e)).or_default() += 1;
                if matches!(e, EngineError::Internal { .. }) {
                    return Err(with_deck(format!("internal error: {e}"), &deck));
                }
                if e.to_string().is_empty() {
                    return Err("a refusal without a message".into());
                }
                if engine.makespan() != before {
                    return Err("a refused plan changed the timeline".into());
                }
            }
        }
    }

    // 2. Executed: the same requests through the live path, with the events.
    live_phase(settings, &deck, scene, &steps, tally, transcript).map_err(|e| with_deck(e, &deck))
}

fn with_deck(what: String, deck: &Deck) -> String {
    format!("{what}\n--- deck ---\n{}", deck.toml)
}

fn live_phase(
    settings: &Settings,
    deck: &Deck,
    scene: gantry_geometry::Scene,
    steps: &[Step],
    tally: &mut Tally,
    transcript: &mut Transcript,
) -> Result<(), String> {
    use std::fmt::Write as _;
    let time = VirtualClock::new();
    let engine = Engine::new(scene, config(settings)).map_err(|e| format!("engine: {e}"))?;
    let live = LiveEngine::simulated(engine, time.clock())
        .map_err(|e| format!("live engine on a valid deck: {e}"))?;
    let mut handles: Vec<MoveHandle> = Vec::new();
    let mut paused: Vec<MoveHandle> = Vec::new();
    // Every body with own axes has a controller.
    let controllers: Vec<String> = live
        .engine()
        .scene()
        .bodies
        .iter()
        .filter(|b| b.axes.iter().any(Option::is_some))
        .map(|b| b.id.clone())
        .collect();
    let kinds = [
        InjectedKind::Stall,
        InjectedKind::Encoder,
        InjectedKind::Drive,
    ];
    for step in steps {
        let end = live.report().makespan;
        let at = (step.when * end).max(time.now());
        time.advance_to(at);
        let _ = write!(
            transcript,
            "t={:.4} submit({:?}) -> ",
            time.now(),
            step.request
        );
        match live.submit(&step.request) {
            Ok(hs) => {
                let _ = writeln!(transcript, "{} statement(s)", hs.len());
                tally.statements += hs.len() as u64;
                handles.extend(hs);
            }
            Err(e) => {
                let _ = writeln!(transcript, "{}: {e}", reason(&e));
                *tally.refusals.entry(reason(&e)).or_default() += 1;
                if matches!(e, EngineError::Internal { .. }) {
                    return Err(format!("internal error from submit: {e}"));
                }
            }
        }
        for event in &step.events {
            let _ = write!(transcript, "  t={:.4} {event:?} -> ", time.now());
            let result = match *event {
                Event::Advance(dt) => {
                    time.advance_to(time.now() + dt);
                    Ok("advanced")
                }
                Event::Pause(k) if !handles.is_empty() => {
                    let h = &handles[k % handles.len()];
                    let r = h.pause().map(|()| "pause");
                    if r.is_ok() {
                        paused.push(h.clone());
                    }
                    r
                }
                Event::Resume(k) if !paused.is_empty() => {
                    paused[k % paused.len()].resume().map(|()| "resume")
                }
                Event::Abort(k) if !handles.is_empty() => {
                    handles[k % handles.len()].abort().map(|()| "abort")
                }
                Event::Fault {
                    device,
                    after,
                    kind,
                    axis,
                } if !controllers.is_empty() => {
                    let id = &controllers[device % controllers.len()];
                    if let Some(sim) = live.simulated_controller(id) {
                        let axes = sim.position().len().max(1);
                        let moving = live.current_move(id).is_some();
                        let axis = axis.map(|a| a % axes);
                        let time = time.now() + after;
                        let reason = format!("soak fault on {id}");
                        let word = match kinds.get(kind) {
                            None if kind == 4 => {
                                // 0.01 % to 3 % of the travel: below the limit and past it.
                                let fraction = 1e-4 * 300f64.powf(after / 0.6);
                                sim.inject_drift(InjectedDrift {
                                    time,
                                    axis: axis.unwrap_or(0),
                                    fraction,
                                });
                                "drift"
                            }
                            Some(&kind) => {
                                sim.inject_fault(InjectedFault {
                                    time,
                                    axis,
                                    kind,
                                    reason,
                                });
                                kind.word()
                            }
                            None => {
                                sim.inject_rejection(InjectedRejection { time, axis, reason });
                                "rejected segment"
                            }
                        };
                        *tally.faults.entry(word.to_owned()).or_default() += 1;
                        if moving {
                            *tally
                                .faults
                                .entry(format!("{word} while moving"))
                                .or_default() += 1;
                        }
                    }
                    Ok("fault")
                }
                _ => Ok("nothing to act on"),
            };
            match result {
                Ok(what) => {
                    let _ = writeln!(transcript, "{what}");
                    if matches!(what, "pause" | "resume" | "abort") {
                        *tally.controls.entry(what.to_owned()).or_default() += 1;
                    }
                }
                Err(e) => {
                    let _ = writeln!(transcript, "{}: {e}", reason(&e));
                    *tally.refusals.entry(reason(&e)).or_default() += 1;
                    if matches!(e, EngineError::Internal { .. }) {
                        return Err(format!("internal error from a control call: {e}"));
                    }
                }
            }
        }
    }
    // Run out; what is paused or held at the end is aborted.
    time.run_until_idle();
    live.abort_all("the soak case ended while it was paused or held")
        .map_err(|e| format!("abort_all: {e}"))?;
    time.run_until_idle();

    let planned = json(&live.report())?;
    let ran = live
        .executed_report()
        .map_err(|e| format!("executed report: {e}"))
        .and_then(|r| json(&r));
    // Written before any check, so a failing case can be read whatever failed (the report of
    // what ran too, when it could be made).
    if let Some(dir) = &settings.dump {
        let write = |name: &str, text: String| {
            std::fs::create_dir_all(dir)
                .and_then(|()| std::fs::write(dir.join(name), text))
                .map_err(|e| format!("--dump {}: {e}", dir.display()))
        };
        write("deck.toml", deck.toml.clone())?;
        write("planned.json", planned.to_string())?;
        if let Ok(ran) = &ran {
            write("ran.json", ran.to_string())?;
        }
    }
    let ran = ran?;
    // Every handle resolved, exactly as the report of what ran says.
    let mut by_outcome: BTreeMap<String, u64> = BTreeMap::new();
    for h in &handles {
        let outcome = h.try_outcome();
        // An internal error while reacting to an event reaches no caller: the engine fails every
        // open statement with it, and that is a finding as much as one a call returns.
        if let Some(Err(
            MoveFailure::Failed { reason, .. }
            | MoveFailure::Aborted {
                reason: Some(reason),
                ..
            },
        )) = &outcome
        {
            if let MoveReason::Reaction(e) = &**reason {
                return Err(format!(
                    "internal error in a reaction, {} `{}` failed with it: {e}",
                    h.id(),
                    h.request()
                ));
            }
        }
        let word = match outcome {
            Some(Ok(_)) => "done",
            Some(Err(f)) => f.outcome().word(),
            None => {
                return Err(format!(
                    "{} `{}` never resolved: {:?}",
                    h.id(),
                    h.request(),
                    h.status()
                ))
            }
        };
        let state = h.status().state;
        let agrees = matches!(
            (word, state),
            ("done", MoveState::Done)
                | ("aborted", MoveState::Aborted)
                | ("failed", MoveState::Failed)
        );
        if !agrees {
            return Err(format!(
                "{} `{}` resolved {word} but its status says {state:?}",
                h.id(),
                h.request()
            ));
        }
        *by_outcome.entry(word.to_owned()).or_default() += 1;
    }
    tally.went_ahead += handles
        .iter()
        .filter(|h| {
            live.summaries(h.id())
                .iter()
                .any(|m| !m.ahead_of.is_empty())
        })
        .count() as u64;
    tally.plans += 1;
    tally.executions += 1;
    judge(tally, "the engine's timeline", check(&planned))?;
    judge(tally, "what the controllers ran", check(&ran))?;
    // One motion, drifts included: the engine reads its controllers at every segment end and takes
    // what they report as truth there (a drift's shape since the body last stood still included),
    // so no allowance for a drift it stated is made (it was twice the largest stated drift until
    // the readings mid-motion, and hid a timeline 3.3 mm off what ran in seed 3's case 13318).
    let diverged = same_motion_within(&planned, &ran, SAME_MOTION_TOL);
    if !diverged.is_empty() {
        tally.violations += diverged.len() as u64;
        let list: Vec<String> = diverged.iter().map(|v| format!("  {v}")).collect();
        return Err(format!(
            "the timeline and what ran are not one motion:\n{}",
            list.join("\n")
        ));
    }
    let mut in_report: BTreeMap<String, u64> = BTreeMap::new();
    let report = live
        .executed_report()
        .map_err(|e| format!("executed report: {e}"))?;
    for m in &report.moves {
        match m.outcome {
            Some(Outcome::Refused) => {}
            Some(o) => *in_report.entry(o.word().to_owned()).or_default() += 1,
            None => return Err(format!("`{}` has no outcome after the end", m.request)),
        }
    }
    if in_report != by_outcome {
        return Err(format!(
            "the handles resolved {by_outcome:?}, the report of what ran says {in_report:?}"
        ));
    }
    for (k, v) in by_outcome {
        *tally.outcomes.entry(k).or_default() += v;
    }
    let _ = deck;
    Ok(())
}
