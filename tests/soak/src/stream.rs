//! Random request streams for a [`Deck`]: moves of arms, channels, carriages and hands (one or several
//! axes, absolute or relative, in every length unit, sometimes exactly on a range end or where the
//! device already is), groups of statements that start together, takes, frees and transfers of
//! plates, and a few requests that must be refused (unknown device, out of reach, wrong unit). Each
//! comes with the clock time at which it arrives and the events that follow it.

use crate::deck::{AxisRange, Deck};
use crate::rng::Rng;

/// One step of a stream: a request arriving at `at` (s), then `events`.
#[derive(Clone, Debug)]
pub struct Step {
    /// Clock time of its arrival, as a fraction of what is committed by then (1 = when all ends).
    pub when: f64,
    /// The request text.
    pub request: String,
    /// What happens right after it is submitted.
    pub events: Vec<Event>,
}

/// Something done to the live engine between two requests.
#[derive(Clone, Debug)]
pub enum Event {
    /// Let the clock run this long (s).
    Advance(f64),
    /// Pause the `k mod n`-th statement submitted so far.
    Pause(usize),
    /// Resume the `k mod n`-th statement paused so far.
    Resume(usize),
    /// Abort the `k mod n`-th statement submitted so far.
    Abort(usize),
    /// Fault the controller of the `k mod n`-th device this long (s) from now.
    Fault {
        /// Which device (modulo the deck's devices).
        device: usize,
        /// Delay (s).
        after: f64,
        /// 0 = stall, 1 = encoder, 2 = drive (latched faults), 3 = a refused segment, 4 = a drift
        /// (its share of the travel follows from `after`, so that no extra draw shifts the rest
        /// of the stream).
        kind: usize,
        /// Axis reported, if any (modulo the device's axes).
        axis: Option<usize>,
    },
}

/// A length in a random unit that parses back to `mm` (exactly where the unit is a power of ten
/// that the decimal text carries).
fn length(rng: &mut Rng, mm: f64) -> String {
    match rng.int(0, 9) {
        0 => format!("{}cm", mm / 10.0),
        1 => format!("{}m", mm / 1000.0),
        2 => format!("{}um", (mm * 1000.0).round()),
        3 => format!("{}dm", mm / 100.0),
        _ => format!("{mm}mm"),
    }
}

/// A target inside `axis`' range: often a range end or home, else anywhere (0.1 mm grid).
fn target(rng: &mut Rng, axis: &AxisRange) -> f64 {
    let [lo, hi] = axis.range;
    match rng.int(0, 9) {
        0 => lo,
        1 => hi,
        2 => axis.home,
        _ => {
            ((lo + rng.unit() * (hi - lo)) * 10.0)
                .round()
                .clamp(lo * 10.0, hi * 10.0)
                / 10.0
        }
    }
}

fn statement(rng: &mut Rng, deck: &Deck) -> String {
    let r = rng.unit();
    if !deck.plates.is_empty() && r < 0.15 {
        let plate = rng.pick(&deck.plates).clone();
        let hands: Vec<&str> = deck
            .devices
            .iter()
            .filter(|d| d.gripper)
            .map(|d| d.id.as_str())
            .collect();
        return match rng.int(0, 3) {
            0 | 1 => {
                let to = if rng.chance(0.2) {
                    rng.pick(&deck.plates).clone()
                } else {
                    rng.pick(&deck.sites).clone()
                };
                format!("move {plate}, {to}")
            }
            2 => format!("take {} {plate}", rng.pick(&hands)),
            _ => format!("free {}", rng.pick(&hands)),
        };
    }
    if r < 0.2 {
        // Requests that must be refused with a typed reason.
        let d = rng.pick(&deck.devices);
        return match rng.int(0, 3) {
            0 => "move nobody x=100mm".to_owned(),
            1 => format!("move {} x=99999mm", d.id),
            2 => format!("move {} x=5ml", d.id),
            _ => format!("move {}", d.id),
        };
    }
    let d = rng.pick(&deck.devices);
    let mut parts = vec![format!("move {}", d.id)];
    let mut used = Vec::new();
    for _ in 0..rng.int(1, d.axes.len()) {
        let axis = rng.pick(&d.axes);
        if used.contains(&axis.name) {
            continue;
        }
        used.push(axis.name);
        let v = target(rng, axis);
        if rng.chance(0.1) {
            // Relative: a small step that may or may not stay in reach.
            let step = (rng.range(-30.0, 30.0) * 10.0).round() / 10.0;
            let (op, mag) = if step < 0.0 {
                ("-=", -step)
            } else {
                ("+=", step)
            };
            parts.push(format!("{}{op}{}", axis.name, length(rng, mag)));
        } else {
            parts.push(format!("{}={}", axis.name, length(rng, v)));
        }
    }
    if rng.chance(0.1) {
        parts.push(format!("speed={}mm/s", rng.int(20, 2000)));
    }
    parts.join(" ")
}

/// A stream of `n` steps.
pub fn stream(rng: &mut Rng, deck: &Deck, n: usize, drifts: bool) -> Vec<Step> {
    let mut steps = Vec::with_capacity(n);
    for _ in 0..n {
        let request = if rng.chance(0.25) {
            format!("{}; {}", statement(rng, deck), statement(rng, deck))
        } else {
            statement(rng, deck)
        };
        let when = if rng.chance(0.4) { 1.0 } else { rng.unit() };
        let mut events = Vec::new();
        for _ in 0..rng.int(0, 3) {
            let e = match rng.int(0, 9) {
                0 | 1 => Event::Pause(rng.int(0, 64)),
                2 | 3 => Event::Resume(rng.int(0, 64)),
                4 => Event::Abort(rng.int(0, 64)),
                5 | 6 => Event::Fault {
                    device: rng.int(0, 64),
                    after: rng.range(0.0, 0.6),
                    kind: rng.int(0, if drifts { 4 } else { 3 }),
                    axis: rng.chance(0.5).then(|| rng.int(0, 2)),
                },
                _ => Event::Advance(rng.range(0.0, 0.8)),
            };
            events.push(e);
        }
        steps.push(Step {
            when,
            request,
            events,
        });
    }
    steps
}
