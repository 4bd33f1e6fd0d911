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
    /// A speed or acceleration that is not positive.
    #[error("`{name}` must be greater than 0")]
    NotPositive {
        /// The keyword.
        name: String,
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
