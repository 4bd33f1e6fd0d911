//! Scripts for `gantry run`: requests and events at clock times, executed through the live path.
//!
//! ```text
//! # comment                       blank lines and everything after `#` are ignored
//! move liha x=300mm               submitted when the line is reached (after the previous line)
//! @1.5 move roma x=900mm          submitted at clock time 1.5 s (`@1500ms` works too)
//! @0.8 pause roma                 pause, resume or abort the device's current move
//! @2.0 resume roma
//! @1.0 abort liha
//! @1.2 fault roma stall           a fault on the device's simulated controller (stall, encoder, drive)
//! @1.2 fault roma drift x 0.5%    its x axis falls short of its command by 0.5 % of the travel from
//!                                 its next standstill on (axis: the device's first one, share: 0.2 %
//!                                 unless given; see `gantry_dispatch::InjectedDrift`)
//! wait                            waits until everything before it has ended (or is paused or held)
//! ```
//!
//! [`parse`] reads and checks the whole script first — syntax, device and object names, axes,
//! units, reach of absolute targets, times that never go back — so a mistake stops the run before
//! anything moves. [`LiveEngine::run_script`] then executes it; a line that cannot be carried out
//! when its time comes (a refused request, an event for a device without a current move) is
//! reported with its reason and the run goes on.

use std::fmt;
use std::ops::Range;
use std::str::FromStr;
use std::time::Duration;

use gantry_dispatch::{InjectedDrift, InjectedFault, InjectedKind, VirtualClock};
use gantry_dsl::{ast, parse as parse_request, resolve, Catalogue, RequestConfig, RequestError};
use gantry_geometry::{Axis, Scene};
use gantry_units::InternalUnits;

use super::{executed, LiveEngine, StatementId};
use crate::report::{MoveJson, SegmentJson, TrajectoryReport};
use crate::{EngineError, SceneCatalogue};

/// What a script line does.
#[derive(Clone, Debug, PartialEq)]
pub enum LineAction {
    /// A request (one `;` group) in the request language.
    Request {
        /// Its text.
        text: String,
        /// The device its first statement addresses, read when the script was checked (it names
        /// the line in a report when the request is refused at run time).
        device: String,
    },
    /// Wait until everything before has ended, is paused or held.
    Wait,
    /// Pause the device's current move.
    Pause(String),
    /// Resume the device's paused move.
    Resume(String),
    /// Abort the device's current move.
    Abort(String),
    /// Make the device's simulated controller fault.
    Fault {
        /// The device.
        device: String,
        /// Which fault.
        kind: InjectedKind,
    },
    /// Make an axis of the device's simulated controller drift (`fault roma drift x 0.5%`).
    Drift {
        /// The device.
        device: String,
        /// Its own axis that drifts.
        axis: Axis,
        /// How much of the commanded travel it falls short by, in `[0, 1)`.
        fraction: f64,
    },
}

/// The share of the commanded travel a `fault <device> drift` line drifts by unless given.
pub const DEFAULT_DRIFT_FRACTION: f64 = 0.002;

/// One line of a script.
#[derive(Clone, Debug, PartialEq)]
pub struct Line {
    /// 1-based line number in the file.
    pub number: usize,
    /// Clock time (s) from `@`, if given.
    pub at: Option<f64>,
    /// The command's text (without the `@` time and the comment).
    pub text: String,
    /// What it does.
    pub action: LineAction,
}

/// A checked script.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Script {
    /// Its lines with a command, in file order.
    pub lines: Vec<Line>,
}

/// Why a line could not be carried out when its time came (the run goes on).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LineRefusal {
    /// The engine refused the request or the event.
    #[error("{0}")]
    Engine(Box<EngineError>),
    /// A `resume` for a device with no paused move.
    #[error("`{0}` has no paused move to resume")]
    NoPausedMove(String),
    /// A `pause`, `abort` or `fault` for a device with no current move.
    #[error("`{0}` has no current move")]
    NoCurrentMove(String),
    /// A `fault` for a device not on a simulated controller.
    #[error("`{0}` has no simulated controller to fault")]
    NotSimulated(String),
}

impl From<EngineError> for LineRefusal {
    fn from(e: EngineError) -> LineRefusal {
        LineRefusal::Engine(Box::new(e))
    }
}

/// A mistake in a script, found before anything moves.
#[derive(Clone, Debug, PartialEq)]
pub struct ScriptError {
    /// 1-based line number.
    pub line: usize,
    /// What is wrong.
    pub kind: ScriptErrorKind,
}

/// What is wrong with a script line.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ScriptErrorKind {
    /// The request on the line is invalid (the request language's message and caret).
    #[error("{0}")]
    Request(Box<RequestError>),
    /// Something else on the line, with the line's text and the span of the bad token.
    #[error("{message}")]
    Line {
        /// What is wrong and how to fix it.
        message: String,
        /// The line's text.
        text: String,
        /// Byte range of the offending token in `text`.
        span: Range<usize>,
    },
}

impl std::error::Error for ScriptError {}

impl fmt::Display for ScriptError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {}: ", self.line)?;
        match &self.kind {
            ScriptErrorKind::Request(e) => write!(f, "{e}"),
            ScriptErrorKind::Line {
                message,
                text,
                span,
            } => {
                writeln!(f, "{message}")?;
                let start = span.start.min(text.len());
                let col = text.get(..start).map_or(0, |s| s.chars().count());
                let width = text
                    .get(start..span.end.min(text.len()))
                    .map_or(1, |s| s.chars().count().max(1));
                writeln!(f, "  {text}")?;
                write!(f, "  {}{}", " ".repeat(col), "^".repeat(width))
            }
        }
    }
}

fn line_error(number: usize, text: &str, span: Range<usize>, message: String) -> ScriptError {
    ScriptError {
        line: number,
        kind: ScriptErrorKind::Line {
            message,
            text: text.to_owned(),
            span,
        },
    }
}

/// A scene catalogue that accepts any position: checks names, axes and units of requests whose
/// relative targets depend on a state the script has not reached yet.
struct AnyReach<'a>(SceneCatalogue<'a>);

impl Catalogue for AnyReach<'_> {
    fn body(&self, name: &str) -> Option<gantry_dsl::BodyHandle> {
        self.0.body(name)
    }
    fn body_names(&self) -> Vec<String> {
        self.0.body_names()
    }
    fn object(&self, name: &str) -> Option<gantry_dsl::ObjectHandle> {
        self.0.object(name)
    }
    fn object_names(&self) -> Vec<String> {
        self.0.object_names()
    }
    fn movable_axes(&self, body: gantry_dsl::BodyHandle) -> [bool; 3] {
        self.0.movable_axes(body)
    }
    fn position(&self, body: gantry_dsl::BodyHandle) -> [f64; 3] {
        self.0.position(body)
    }
    fn reach(&self, _body: gantry_dsl::BodyHandle, _axis: Axis) -> [f64; 2] {
        [f64::NEG_INFINITY, f64::INFINITY]
    }
    fn is_gripper(&self, body: gantry_dsl::BodyHandle) -> bool {
        self.0.is_gripper(body)
    }
    fn is_movable(&self, object: gantry_dsl::ObjectHandle) -> bool {
        self.0.is_movable(object)
    }
    fn wells(&self, object: gantry_dsl::ObjectHandle) -> Option<gantry_dsl::WellGrid> {
        self.0.wells(object)
    }
    fn depth_below_origin(&self, body: gantry_dsl::BodyHandle) -> f64 {
        self.0.depth_below_origin(body)
    }
    fn min_spacing(&self, rear: gantry_dsl::BodyHandle, front: gantry_dsl::BodyHandle) -> f64 {
        self.0.min_spacing(rear, front)
    }
    fn well_offset(&self, body: gantry_dsl::BodyHandle) -> [f64; 2] {
        self.0.well_offset(body)
    }
    fn max_spacing(&self, rear: gantry_dsl::BodyHandle, front: gantry_dsl::BodyHandle) -> f64 {
        self.0.max_spacing(rear, front)
    }
    fn takes_tips(&self, body: gantry_dsl::BodyHandle) -> bool {
        self.0.takes_tips(body)
    }
    fn tip_spot(&self, object: gantry_dsl::ObjectHandle, row: u32, column: u32) -> Option<bool> {
        self.0.tip_spot(object, row, column)
    }
    fn head_tips(&self, body: gantry_dsl::BodyHandle) -> Option<([u32; 2], [f64; 2])> {
        self.0.head_tips(body)
    }
    // Which channels have tips and which spots are empty depends on the lines before.
    fn tip_state_known(&self) -> bool {
        false
    }
}

/// Checks a request as far as it can be checked before the run: everything but the reach of
/// relative targets (which depends on where the device will be). Returns the device its first
/// statement addresses.
fn check_request(scene: &Scene, units: InternalUnits, text: &str) -> Result<String, RequestError> {
    let group = parse_request(text)?;
    let home = scene.home_state();
    let catalogue = SceneCatalogue::new(scene, &home);
    let cfg = RequestConfig {
        units,
        ..RequestConfig::default()
    };
    resolve(&group, text, &AnyReach(catalogue), &cfg)?;
    // Statements with absolute targets only do not depend on the state: check their reach too.
    // A well's height does (it places the lowest point, a tip taken before included).
    let absolute: ast::Statements<'_> = group
        .statements
        .iter()
        .filter(|s| {
            s.command == ast::Command::Move
                && s.second.is_none()
                && s.params.iter().all(|p| p.op == ast::Op::Set)
        })
        .cloned()
        .collect();
    if !absolute.is_empty() {
        let sub = ast::Group {
            statements: absolute,
        };
        resolve(&sub, text, &catalogue, &cfg)?;
    }
    Ok(group
        .statements
        .first()
        .map(|s| s.target.name.to_owned())
        .unwrap_or_default())
}

/// The latest clock time a script may name (1e6 s, 11.6 days): beyond it `f64` seconds no longer
/// resolve the nanoseconds the planner counts in, and a move planned there would shrink to nothing.
pub const MAX_SCRIPT_TIME: f64 = 1e6;

/// Parses a clock time: seconds (`1.5`, `1.5s`) or milliseconds (`1500ms`), at most
/// [`MAX_SCRIPT_TIME`].
fn parse_time(word: &str) -> Option<f64> {
    let (number, scale) = if let Some(n) = word.strip_suffix("ms") {
        (n, 1e-3)
    } else if let Some(n) = word.strip_suffix('s') {
        (n, 1.0)
    } else {
        (word, 1.0)
    };
    let v: f64 = number.parse().ok()?;
    let t = v * scale;
    (t.is_finite() && (0.0..=MAX_SCRIPT_TIME).contains(&t)).then_some(t)
}

impl Script {
    /// Reads and checks a whole script against `scene` (see the module documentation).
    pub fn parse(text: &str, scene: &Scene, units: InternalUnits) -> Result<Script, ScriptError> {
        read_lines(text, scene, units)
    }
}

fn read_lines(text: &str, scene: &Scene, units: InternalUnits) -> Result<Script, ScriptError> {
    let mut lines = Vec::new();
    let mut last_at: Option<(f64, usize)> = None;
    for (i, raw) in text.lines().enumerate() {
        let number = i + 1;
        let content = raw.split('#').next().unwrap_or("");
        let trimmed = content.trim();
        if trimmed.is_empty() {
            continue;
        }
        let lead = content.len() - content.trim_start().len();
        let (at, rest, rest_offset) = match trimmed.strip_prefix('@') {
            Some(after) => {
                let word_end = after.find(char::is_whitespace).unwrap_or(after.len());
                let word = &after[..word_end];
                let span = lead..lead + 1 + word.len();
                let Some(t) = parse_time(word) else {
                    return Err(line_error(
                        number,
                        raw,
                        span,
                        format!("`@{word}` is not a clock time; write seconds from 0 to {MAX_SCRIPT_TIME:e} such as `@1.5` or `@1500ms`"),
                    ));
                };
                if let Some((prev, prev_line)) = last_at {
                    if t < prev {
                        return Err(line_error(
                            number,
                            raw,
                            span,
                            format!("`@{word}` goes back in time: line {prev_line} is at {prev} s; order the lines by time"),
                        ));
                    }
                }
                last_at = Some((t, number));
                let rest = after[word_end..].trim_start();
                let offset = raw.len() - raw.trim_start().len()
                    + 1
                    + word_end
                    + (after[word_end..].len() - after[word_end..].trim_start().len());
                if rest.is_empty() {
                    return Err(line_error(
                        number,
                        raw,
                        span,
                        "a time needs a command after it, e.g. `@1.5 move roma x=900mm`".into(),
                    ));
                }
                (Some(t), rest, offset)
            }
            None => (None, trimmed, lead),
        };
        let action = action(scene, units, number, raw, rest, rest_offset)?;
        lines.push(Line {
            number,
            at,
            text: rest.to_owned(),
            action,
        });
    }
    Ok(Script { lines })
}

fn action(
    scene: &Scene,
    units: InternalUnits,
    number: usize,
    raw: &str,
    rest: &str,
    offset: usize,
) -> Result<LineAction, ScriptError> {
    let words: Vec<&str> = rest.split_whitespace().collect();
    let first = words.first().copied().unwrap_or("");
    let word_span = |k: usize| -> Range<usize> {
        // Byte range of the k-th word of `rest` in `raw`.
        let mut pos = 0;
        for (j, w) in rest.split_whitespace().enumerate() {
            let at = rest[pos..].find(w).map_or(pos, |p| pos + p);
            if j == k {
                return offset + at..offset + at + w.len();
            }
            pos = at + w.len();
        }
        offset + rest.len()..offset + rest.len() + 1
    };
    let device = |k: usize| -> Result<String, ScriptError> {
        let Some(name) = words.get(k) else {
            return Err(line_error(
                number,
                raw,
                word_span(k),
                format!("`{first}` needs a device, e.g. `{first} roma`"),
            ));
        };
        if scene.body_id(name).is_none() {
            let names = scene.bodies.iter().map(|b| b.id.as_str());
            let hint = gantry_units::suggest::did_you_mean(name, names)
                .map(|s| format!("; did you mean `{s}`?"))
                .unwrap_or_default();
            return Err(line_error(
                number,
                raw,
                word_span(k),
                format!("unknown device `{name}`{hint}"),
            ));
        }
        Ok((*name).to_owned())
    };
    let extra = |k: usize| -> Result<(), ScriptError> {
        if words.len() > k {
            return Err(line_error(
                number,
                raw,
                word_span(k),
                format!("unexpected `{}` after `{first}`", words[k]),
            ));
        }
        Ok(())
    };
    match first {
        "wait" => {
            extra(1)?;
            Ok(LineAction::Wait)
        }
        "pause" | "resume" | "abort" => {
            let d = device(1)?;
            extra(2)?;
            Ok(match first {
                "pause" => LineAction::Pause(d),
                "resume" => LineAction::Resume(d),
                _ => LineAction::Abort(d),
            })
        }
        "fault" => {
            let d = device(1)?;
            let Some(word) = words.get(2) else {
                let kinds: Vec<&str> = InjectedKind::ALL.iter().map(|k| k.word()).collect();
                return Err(line_error(
                    number,
                    raw,
                    word_span(2),
                    format!(
                        "`fault {d}` needs a fault kind: {}, drift",
                        kinds.join(", ")
                    ),
                ));
            };
            if word.eq_ignore_ascii_case("drift") {
                return drift_line(scene, number, raw, &words, &word_span, d);
            }
            let kind = InjectedKind::from_str(word)
                .map_err(|e| line_error(number, raw, word_span(2), format!("{e}, drift")))?;
            extra(3)?;
            Ok(LineAction::Fault { device: d, kind })
        }
        _ => {
            let device = check_request(scene, units, rest).map_err(|e| ScriptError {
                line: number,
                kind: ScriptErrorKind::Request(Box::new(e)),
            })?;
            Ok(LineAction::Request {
                text: rest.to_owned(),
                device,
            })
        }
    }
}

/// The rest of `fault <device> drift [<axis>] [<share>%]`.
fn drift_line(
    scene: &Scene,
    number: usize,
    raw: &str,
    words: &[&str],
    word_span: &dyn Fn(usize) -> Range<usize>,
    device: String,
) -> Result<LineAction, ScriptError> {
    let own = scene
        .body_id(&device)
        .map(|b| crate::execute::own_axes(scene, b.index()))
        .unwrap_or_default();
    let Some(&first_axis) = own.first() else {
        return Err(line_error(
            number,
            raw,
            word_span(1),
            format!("`{device}` has no own axis to drift"),
        ));
    };
    let mut axis = first_axis;
    let mut fraction = DEFAULT_DRIFT_FRACTION;
    let mut k = 3;
    if let Some(w) = words.get(k).filter(|w| !w.ends_with('%')) {
        axis = match own.iter().find(|a| a.name().eq_ignore_ascii_case(w)) {
            Some(a) => *a,
            None => {
                let names: Vec<&str> = own.iter().map(|a| a.name()).collect();
                return Err(line_error(
                    number,
                    raw,
                    word_span(k),
                    format!(
                        "`{device}` has no own axis `{w}` to drift; its axes: {}",
                        names.join(", ")
                    ),
                ));
            }
        };
        k += 1;
    }
    if let Some(w) = words.get(k) {
        let share = w
            .strip_suffix('%')
            .and_then(|n| n.parse::<f64>().ok())
            .filter(|p| p.is_finite() && (0.0..100.0).contains(p));
        let Some(share) = share else {
            return Err(line_error(
                number,
                raw,
                word_span(k),
                format!("`{w}` is not a share of the travel: give one from 0% up to below 100%, e.g. `0.5%`"),
            ));
        };
        fraction = share / 100.0;
        k += 1;
    }
    if let Some(w) = words.get(k) {
        return Err(line_error(
            number,
            raw,
            word_span(k),
            format!("unexpected `{w}` after `fault {device} drift`"),
        ));
    }
    Ok(LineAction::Drift {
        device,
        axis,
        fraction,
    })
}

/// How one line went when its time came.
#[derive(Clone, Debug, PartialEq)]
pub enum LineResult {
    /// The request was accepted: its statements.
    Submitted(Vec<StatementId>),
    /// The event acted on this statement (or, for a fault, the device's controller).
    Acted(Option<StatementId>),
    /// A `wait` line.
    Waited,
    /// It could not be carried out; the run went on.
    Refused(LineRefusal),
}

/// One line as executed.
#[derive(Clone, Debug, PartialEq)]
pub struct LineRun {
    /// The line.
    pub line: Line,
    /// Clock time it was carried out at (s).
    pub time: f64,
    /// What happened.
    pub result: LineResult,
}

/// A finished run: every line's result and the report of what ran.
#[derive(Clone, Debug, PartialEq)]
pub struct ScriptRun {
    /// Every line with a command, in order.
    pub lines: Vec<LineRun>,
    /// What ran, from the controllers' logs (`moves[]`: one entry per statement and per refused
    /// line, with outcomes).
    pub report: TrajectoryReport,
}

impl ScriptRun {
    /// The lines that could not be carried out.
    pub fn refused(&self) -> impl Iterator<Item = &LineRun> {
        self.lines
            .iter()
            .filter(|l| matches!(l.result, LineResult::Refused(_)))
    }
}

/// The clock a script runs on.
#[derive(Clone, Copy, Debug)]
pub enum Pace<'a> {
    /// Virtual time: as fast as the machine computes (the default of `gantry run`).
    Virtual(&'a VirtualClock),
    /// The engine's own (real-time, possibly scaled) clock: lines wait for their time.
    RealTime,
}

impl Pace<'_> {
    fn advance_to(&self, live: &LiveEngine, t: f64) {
        match self {
            Pace::Virtual(c) => {
                c.advance_to(t);
            }
            Pace::RealTime => loop {
                let now = live.dispatcher().clock().now();
                if now >= t {
                    return;
                }
                let scale_free = (t - now).min(0.05);
                std::thread::sleep(Duration::from_secs_f64(scale_free.max(1e-4) / 10.0));
            },
        }
    }

    /// Until no statement is waiting or running.
    fn wait(&self, live: &LiveEngine) {
        match self {
            Pace::Virtual(c) => {
                c.run_until_idle();
            }
            Pace::RealTime => {
                while live.moves().iter().any(|(_, _, s)| {
                    matches!(
                        s.state,
                        super::MoveState::Waiting | super::MoveState::Running
                    )
                }) {
                    std::thread::sleep(Duration::from_millis(5));
                }
            }
        }
    }
}

impl LiveEngine {
    /// Executes a checked script through the live path: requests are submitted and events act at
    /// their clock times; at the end everything runs to its end, statements still paused or held
    /// are aborted with that reason, and the report of what ran is made. `on_line` sees every line
    /// as it is carried out (for progress).
    pub fn run_script(
        &self,
        script: &Script,
        pace: Pace<'_>,
        mut on_line: impl FnMut(&LineRun),
    ) -> Result<ScriptRun, EngineError> {
        let mut lines = Vec::with_capacity(script.lines.len());
        let mut refused: Vec<MoveJson> = Vec::new();
        for line in &script.lines {
            if let Some(t) = line.at {
                pace.advance_to(self, t);
            }
            let time = self.dispatcher().clock().now();
            let result = match &line.action {
                LineAction::Wait => {
                    pace.wait(self);
                    LineResult::Waited
                }
                LineAction::Request { text, .. } => match self.submit(text) {
                    Ok(handles) => LineResult::Submitted(handles.iter().map(|h| h.id()).collect()),
                    Err(e) => LineResult::Refused(e.into()),
                },
                LineAction::Pause(d) => self.event(d, |id| self.pause(id), false),
                LineAction::Resume(d) => match self.paused_move(d) {
                    Some(id) => match self.resume(id) {
                        Ok(()) => LineResult::Acted(Some(id)),
                        Err(e) => LineResult::Refused(e.into()),
                    },
                    None => LineResult::Refused(LineRefusal::NoPausedMove(d.clone())),
                },
                LineAction::Abort(d) => self.event(d, |id| self.abort(id), true),
                LineAction::Fault { device, kind } => self.fault(device, *kind, line, time),
                LineAction::Drift {
                    device,
                    axis,
                    fraction,
                } => self.drift(device, *axis, *fraction, time),
            };
            if let LineResult::Refused(reason) = &result {
                let device = match &line.action {
                    LineAction::Pause(d)
                    | LineAction::Resume(d)
                    | LineAction::Abort(d)
                    | LineAction::Fault { device: d, .. }
                    | LineAction::Drift { device: d, .. }
                    | LineAction::Request { device: d, .. } => d.clone(),
                    LineAction::Wait => String::new(),
                };
                let reason = reason.to_string();
                refused.push(executed::refused_entry(&line.text, &device, time, &reason));
            }
            let run = LineRun {
                line: line.clone(),
                time,
                result,
            };
            on_line(&run);
            lines.push(run);
        }
        pace.wait(self);
        self.abort_all("the script ended while it was paused or held")?;
        pace.wait(self);
        let mut report = self.executed_report()?;
        report.moves.extend(refused);
        let makespan = report
            .moves
            .iter()
            .map(|m| m.end)
            .fold(report.makespan, f64::max);
        extend_to(&mut report, makespan);
        Ok(ScriptRun { lines, report })
    }

    /// A pause or abort line: acts on the device's current move.
    fn event(
        &self,
        device: &str,
        act: impl FnOnce(StatementId) -> Result<(), EngineError>,
        any: bool,
    ) -> LineResult {
        let current = self.current_move(device).filter(|id| {
            any || self
                .handle(*id)
                .is_some_and(|h| !matches!(h.status().state, super::MoveState::Paused))
        });
        match current {
            Some(id) => match act(id) {
                Ok(()) => LineResult::Acted(Some(id)),
                Err(e) => LineResult::Refused(e.into()),
            },
            None => LineResult::Refused(LineRefusal::NoCurrentMove(device.to_owned())),
        }
    }

    fn fault(&self, device: &str, kind: InjectedKind, line: &Line, now: f64) -> LineResult {
        if self.current_move(device).is_none() {
            return LineResult::Refused(LineRefusal::NoCurrentMove(device.to_owned()));
        }
        let Some(sim) = self.simulated_controller(device) else {
            return LineResult::Refused(LineRefusal::NotSimulated(device.to_owned()));
        };
        sim.inject_fault(InjectedFault {
            time: now,
            axis: None,
            kind,
            reason: format!("script line {}", line.number),
        });
        // The dispatcher sees the fault the next time it looks at the controller: now.
        let _ = self.dispatcher().position(device);
        self.shared.with_state(|_| ());
        LineResult::Acted(self.current_move(device))
    }
}

impl LiveEngine {
    /// A `fault <device> drift` line: the drift waits for the axis' next standstill (it may be
    /// idle now: then its next move drifts).
    fn drift(&self, device: &str, axis: Axis, fraction: f64, now: f64) -> LineResult {
        let Some(sim) = self.simulated_controller(device) else {
            return LineResult::Refused(LineRefusal::NotSimulated(device.to_owned()));
        };
        let scene = &self.engine().scene;
        let index = scene
            .body_id(device)
            .and_then(|b| {
                crate::execute::own_axes(scene, b.index())
                    .iter()
                    .position(|a| *a == axis)
            })
            .unwrap_or(0);
        sim.inject_drift(InjectedDrift {
            time: now,
            axis: index,
            fraction,
        });
        LineResult::Acted(self.current_move(device))
    }
}

/// Raises `report`'s makespan to `makespan` (a refused line later than everything that ran), holding
/// every body and object at its last position until then, so each track still covers
/// `[0, makespan]` (fuzz finding `script/regression-late-refusal`).
fn extend_to(report: &mut TrajectoryReport, makespan: f64) {
    if makespan <= report.makespan {
        return;
    }
    report.makespan = makespan;
    let extend = |track: &mut Vec<SegmentJson>| {
        if let Some(last) = track.last() {
            if last.t1 < makespan {
                let (tau, c) = (last.t1 - last.t0, last.c);
                let p = ((c[3] * tau + c[2]) * tau + c[1]) * tau + c[0];
                let t0 = last.t1;
                track.push(SegmentJson {
                    t0,
                    t1: makespan,
                    c: [p, 0.0, 0.0, 0.0],
                });
            }
        }
    };
    for body in &mut report.bodies {
        body.origin.values_mut().for_each(extend);
    }
    for object in &mut report.objects {
        if let Some(origin) = &mut object.origin {
            origin.values_mut().for_each(extend);
        }
    }
}
