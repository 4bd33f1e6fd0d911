//! Request errors: what is wrong, where (a byte span), and how to fix it.

use std::fmt;

use gantry_units::Dimension;

use crate::ast::Span;

/// What is wrong with a request. Messages say how to fix it.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ErrorKind {
    /// Nothing but whitespace.
    #[error("empty request; write e.g. `move liha/1 x=100mm`")]
    Empty,
    /// A request text longer than [`crate::ast::MAX_REQUEST_BYTES`].
    #[error("the request is {bytes} bytes long; at most 4 GiB − 1 are taken: split it into several requests")]
    TooLong {
        /// Its length.
        bytes: usize,
    },
    /// A statement between two `;` is empty.
    #[error("empty statement between `;`; remove the extra `;`")]
    EmptyStatement,
    /// The first word is not a command.
    #[error("unknown command `{found}`{}; commands are move, take and free", hint(.suggestion))]
    UnknownCommand {
        /// The word found.
        found: String,
        /// The closest command, if any.
        suggestion: Option<String>,
    },
    /// A command without the device (or object) it applies to.
    #[error("`{command}` needs a device; write e.g. `{command} liha/1 x=100mm`")]
    MissingTarget {
        /// The command word.
        command: String,
    },
    /// An identifier that is not `name`, `name/index` or `name_index`.
    #[error("`{found}` is not a valid identifier: {reason}")]
    MalformedIdentifier {
        /// The text found.
        found: String,
        /// Why not.
        reason: &'static str,
    },
    /// No body with that identifier.
    #[error("unknown device `{name}`{}", hint(.suggestion))]
    UnknownBody {
        /// The identifier.
        name: String,
        /// The closest known device, if any.
        suggestion: Option<String>,
    },
    /// No object with that identifier.
    #[error("unknown object `{name}`{}", hint(.suggestion))]
    UnknownObject {
        /// The identifier.
        name: String,
        /// The closest known object, if any.
        suggestion: Option<String>,
    },
    /// A `move` without any axis parameter.
    #[error("no move parameters for `{body}`; add a target such as `x=100mm` or `z+=2cm`")]
    NoParameters {
        /// The device.
        body: String,
    },
    /// An axis the body cannot move (neither itself nor an ancestor owns it).
    #[error("`{body}` cannot move on `{axis}`; it can move on {movable}")]
    UnknownAxis {
        /// The parameter name.
        axis: String,
        /// The device.
        body: String,
        /// The axes it can move, e.g. `x, y, z`.
        movable: String,
    },
    /// The same parameter twice in one statement.
    #[error("`{name}` is given twice in one statement; keep one")]
    Duplicate {
        /// The parameter name.
        name: String,
    },
    /// A unit of the wrong dimension, e.g. `x=5ml`.
    #[error("`{param}` needs a {expected}{}, but `{unit}` is a {found}", example(*.expected))]
    WrongDimension {
        /// The parameter name.
        param: String,
        /// The dimension it needs.
        expected: Dimension,
        /// The dimension written.
        found: Dimension,
        /// The unit written.
        unit: String,
    },
    /// A word after a number that is no unit.
    #[error("unknown unit `{found}`; lengths use km, m, dm, cm, mm, um; speeds mm/s; accelerations mm/s^2 (or mm^2)")]
    UnknownUnit {
        /// The word found.
        found: String,
    },
    /// A number that does not fit in an `f64` (e.g. `1e999`).
    #[error("number `{text}` is out of range")]
    NumberOutOfRange {
        /// The number as written.
        text: String,
    },
    /// A target the body cannot reach.
    #[error("`{body}` can reach {axis} = {min}..{max} only, not {value}")]
    OutOfReach {
        /// The device.
        body: String,
        /// The axis.
        axis: String,
        /// The requested absolute value (internal unit).
        value: f64,
        /// Reach minimum.
        min: f64,
        /// Reach maximum.
        max: f64,
    },
    /// A keyword that only takes `=`.
    #[error("`{name}` takes `=` only, not a relative change")]
    RelativeKeyword {
        /// The keyword.
        name: String,
    },
    /// `priority=` with a non-integer.
    #[error("priority must be a whole number (bigger = higher), not `{text}`")]
    BadPriority {
        /// The value written.
        text: String,
    },
    /// A speed or acceleration below the least one planned with (1 µm/s, 1 µm/s²): zero or
    /// negative, or so small that a move would take longer than anything can be timed.
    #[error("`{name}` must be at least {least} (internal units: mm/s, mm/s²)")]
    TooSmall {
        /// The keyword.
        name: String,
        /// The least value accepted, in internal units.
        least: f64,
    },
    /// `take` by a body that cannot grip.
    #[error("`{body}` is not a gripper; use a device with a gripper (e.g. roma/1)")]
    NotAGripper {
        /// The device.
        body: String,
    },
    /// `take` of an object that cannot be moved.
    #[error("`{object}` cannot be taken: it is not movable")]
    NotMovable {
        /// The object.
        object: String,
    },
    /// A word where a number or a well height belongs (`z=tpo`).
    #[error("`{found}` is neither a number nor a well height{}; heights are top, bottom, start, dispense and travel, as in `z=bottom+2mm`", hint(.suggestion))]
    UnknownHeight {
        /// The word found.
        found: String,
        /// The closest height, if any.
        suggestion: Option<String>,
    },
    /// A well named that the labware does not have.
    #[error("`{object}` has no well `{well}`; its wells are A1 … {last}")]
    UnknownWell {
        /// The labware.
        object: String,
        /// The well as written.
        well: String,
        /// Its last well (e.g. `H12`).
        last: String,
    },
    /// A well of an object that has none.
    #[error("`{object}` has no wells; address labware with openings, e.g. `to plate_1:A1`")]
    NoWells {
        /// The object.
        object: String,
    },
    /// Labware with several wells addressed without naming one.
    #[error("`{object}` has {count} wells; name one, as in `{object}:A1`")]
    WellNeeded {
        /// The labware.
        object: String,
        /// How many wells it has.
        count: u64,
    },
    /// A well height without a well to take it from.
    #[error(
        "`{name}={height}` needs a well: write e.g. `move liha/1 to plate_1:A1 {name}={height}`"
    )]
    HeightWithoutWell {
        /// The parameter.
        name: String,
        /// The height.
        height: &'static str,
    },
    /// A height on an axis other than z, or with `+=`/`-=`.
    #[error("a well height sets `z=` only; write e.g. `z={height}`")]
    HeightNotZ {
        /// The height.
        height: &'static str,
    },
    /// A named height the labware does not declare.
    #[error("`{object}` declares no `{height}` height; use top, bottom or a number")]
    NoSuchHeight {
        /// The labware.
        object: String,
        /// The height.
        height: &'static str,
    },
    /// An x or y target together with a well, which sets both.
    #[error("`{axis}` comes from the well; drop `{axis}=` or the well")]
    AxisFromWell {
        /// The axis.
        axis: String,
    },
    /// A target below the bottom of the well addressed.
    #[error("this puts the lowest point of `{body}` at z = {value}, below the bottom of `{object}`'s wells at z = {bottom}")]
    BelowBottom {
        /// The device.
        body: String,
        /// The labware.
        object: String,
        /// Where the device's lowest point would be (internal unit).
        value: f64,
        /// The wells' bottom (internal unit).
        bottom: f64,
    },
    /// A range of devices without a well to spread them over.
    #[error("a range of devices (`{range}`) needs a well to spread over, as in `move liha/1-8 to plate_1:A1`")]
    RangeWithoutWell {
        /// The range as written.
        range: String,
    },
    /// A range whose first device has no index to count from, or that counts down.
    #[error(
        "`{range}` is no range of devices: write the first and the last index, as in `liha/1-8`"
    )]
    BadRange {
        /// The range as written.
        range: String,
    },
    /// A spread of channels that runs off the labware's rows.
    #[error("{count} channels from row {first} run off `{object}`, whose rows are A … {last}")]
    SpreadOffGrid {
        /// The labware.
        object: String,
        /// The first row addressed.
        first: char,
        /// How many channels.
        count: u32,
        /// Its last row.
        last: char,
    },
    /// A spread at a pitch the channels cannot keep.
    #[error("`{rear}` and `{front}` cannot stand {pitch} apart (the labware's row pitch): they need at least {min}")]
    SpreadSpacing {
        /// The rear channel.
        rear: String,
        /// The channel in front of it.
        front: String,
        /// The row pitch (internal unit).
        pitch: f64,
        /// Their least spacing (internal unit).
        min: f64,
    },
    /// A spread at a row pitch wider than the channels can stand apart.
    #[error("`{rear}` and `{front}` cannot stand {pitch} apart (the labware's row pitch): they stand at most {max} apart")]
    SpreadTooWide {
        /// The rear channel.
        rear: String,
        /// The channel in front of it.
        front: String,
        /// The row pitch (internal unit).
        pitch: f64,
        /// Their largest spacing (internal unit).
        max: f64,
    },
    /// A spread along one opening (a trough) too short for the channels at their least spacing.
    #[error("{count} channels at least {min} apart do not fit along `{object}`'s opening, {length} long on y")]
    SpreadTooShort {
        /// The labware.
        object: String,
        /// How many channels.
        count: u32,
        /// The opening's length on y (internal unit).
        length: f64,
        /// The channels' least spacing (internal unit).
        min: f64,
    },
    /// `take`/`free` of a tip by a body without a channel.
    #[error("`{body}` has no pipetting channel to take tips; use a channel such as `liha/1`")]
    NotAChannel {
        /// The device.
        body: String,
    },
    /// A tip taken from labware that holds none.
    #[error("`{object}` holds no tips; take them from a tip rack, e.g. `tips200_1:A1`")]
    NoTips {
        /// The labware.
        object: String,
    },
    /// A tip taken from a spot whose tip is gone.
    #[error("spot {well} of `{object}` is empty: its tip was taken; take one from another spot")]
    SpotEmpty {
        /// The rack.
        object: String,
        /// The spot.
        well: String,
    },
    /// A tip put back into a spot that holds one.
    #[error("spot {well} of `{object}` holds a tip; put the tip into an empty spot or a waste")]
    SpotTaken {
        /// The rack.
        object: String,
        /// The spot.
        well: String,
    },
    /// A second tip on a channel that has one.
    #[error("`{body}` has a tip on already; drop it first, e.g. `free {body} diti_waste_1`")]
    AlreadyTipped {
        /// The channel.
        body: String,
    },
    /// A tip dropped by a channel without one.
    #[error("`{body}` has no tip to drop")]
    NoTip {
        /// The channel.
        body: String,
    },
    /// A multi-channel head's tips that do not line up with the labware's openings: another
    /// grid (rows, columns, pitch), or a spot other than A1.
    #[error("the tips of `{body}` do not line up with `{object}` ({grids}); a head takes and drops a whole rack of its own grid, A1 over A1")]
    HeadNotAligned {
        /// The head (as addressed).
        body: String,
        /// The labware.
        object: String,
        /// Both grids, e.g. `8 × 12 tips at 9 mm, 16 × 24 openings at 4.5 mm`.
        grids: String,
    },
    /// A head's take from a rack that is not full.
    #[error("`{object}` is not full: {empty} of its spots are empty; a head takes a whole rack at once, take from a full one")]
    RackNotFull {
        /// The rack.
        object: String,
        /// How many of its spots are empty.
        empty: u64,
    },
    /// A head's drop into a rack that is not empty.
    #[error("`{object}` still holds {full} tips; a head drops its tips into a waste or into a rack whose spots are all empty")]
    RackNotEmpty {
        /// The rack.
        object: String,
        /// How many of its spots hold a tip.
        full: u64,
    },
    /// Something else than the grammar allows here.
    #[error("expected {expected}, found {found}")]
    Expected {
        /// What the grammar allows here.
        expected: &'static str,
        /// What was found (quoted text or "end of input").
        found: String,
    },
}

fn hint(s: &Option<String>) -> String {
    s.as_ref()
        .map(|s| format!("; did you mean `{s}`?"))
        .unwrap_or_default()
}

fn example(d: Dimension) -> &'static str {
    match d {
        Dimension::Length => " such as `mm` or `cm`",
        Dimension::Speed => " such as `mm/s`",
        Dimension::Acceleration => " such as `mm/s^2`",
        Dimension::Volume => " such as `ul` or `ml`",
    }
}

/// A request error: its kind, the span of the offending token and the request text (for the caret).
#[derive(Clone, Debug, PartialEq)]
pub struct RequestError {
    /// What is wrong.
    pub kind: ErrorKind,
    /// Byte range of the offending token in the request text.
    pub span: Span,
    text: String,
}

impl RequestError {
    pub(crate) fn new(kind: ErrorKind, span: Span, text: &str) -> Self {
        RequestError {
            kind,
            span,
            text: text.to_owned(),
        }
    }

    /// The request text the span refers to.
    pub fn text(&self) -> &str {
        &self.text
    }
}

impl std::error::Error for RequestError {}

impl fmt::Display for RequestError {
    /// The message, then the offending line with a caret under the token:
    ///
    /// ```text
    /// `liha/1` cannot move on `r`; it can move on x, y, z
    ///   move liha/1 r=5mm
    ///               ^
    /// ```
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "{}", self.kind)?;
        let start = floor_boundary(&self.text, self.span.start());
        let end = floor_boundary(&self.text, self.span.end().max(start));
        let line_start = self.text[..start].rfind('\n').map_or(0, |i| i + 1);
        let line_end = self.text[start..]
            .find('\n')
            .map_or(self.text.len(), |i| start + i);
        let line = &self.text[line_start..line_end];
        let col = self.text[line_start..start].chars().count();
        let width = self.text[start..end.min(line_end)].chars().count().max(1);
        writeln!(f, "  {line}")?;
        write!(f, "  {}{}", " ".repeat(col), "^".repeat(width))
    }
}

fn floor_boundary(s: &str, i: usize) -> usize {
    let mut i = i.min(s.len());
    while !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}
