//! The syntax tree of one request text: a group of statements joined by `;` that start together
//! (thesis §3.1.14 Synchronization). Every node keeps its byte span into the text and borrows its
//! names from it, so parsing allocates only the statement list: a statement's parameters are kept
//! inline ([`Params`]) up to [`INLINE_PARAMS`] of them.

use std::ops::Range;

use gantry_units::UnitSpec;

/// The small-vector type of [`Params`], re-exported so that users can build and name one without
/// depending on `smallvec` themselves (`Params::new()`, `Params::from_vec(v)`, `.push(p)`; it
/// dereferences to a slice).
pub use smallvec::SmallVec;

/// Byte range into the request text: `start..end` as two `u32` offsets. A request is at most
/// [`MAX_REQUEST_BYTES`] long; half-size offsets keep a statement small, and parsing writes every
/// span once (a parameter has four). `&text[span]` slices the text; [`Span::range`] gives the
/// `Range<usize>`. Serialized as `{"start": …, "end": …}`, as a `Range` is.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize,
)]
pub struct Span {
    start: u32,
    end: u32,
}

/// The longest request text [`crate::parse`] takes (bytes): 4 GiB − 1, so that every offset fits
/// a [`Span`].
pub const MAX_REQUEST_BYTES: usize = u32::MAX as usize;

impl Span {
    /// `start..end`. Offsets above [`MAX_REQUEST_BYTES`] saturate there (the parser refuses longer
    /// texts before it builds a span).
    #[inline]
    pub fn new(start: usize, end: usize) -> Span {
        let clamp = |i: usize| u32::try_from(i).unwrap_or(u32::MAX);
        Span {
            start: clamp(start),
            end: clamp(end),
        }
    }

    /// `start..end` from offsets the caller knows to be at most [`MAX_REQUEST_BYTES`] (the parser,
    /// after checking the text's length): no clamping on the hot path.
    #[inline]
    pub(crate) fn within_limit(start: usize, end: usize) -> Span {
        debug_assert!(start <= MAX_REQUEST_BYTES && end <= MAX_REQUEST_BYTES);
        Span {
            start: start as u32,
            end: end as u32,
        }
    }

    /// The empty span at `at` (e.g. the end of the text).
    #[inline]
    pub fn at(at: usize) -> Span {
        Span::new(at, at)
    }

    /// First byte.
    #[inline]
    pub fn start(self) -> usize {
        self.start as usize
    }

    /// One past the last byte.
    #[inline]
    pub fn end(self) -> usize {
        self.end as usize
    }

    /// `start..end`.
    #[inline]
    pub fn range(self) -> Range<usize> {
        self.start()..self.end()
    }

    /// From this span's start to `other`'s end.
    #[inline]
    pub fn to(self, other: Span) -> Span {
        Span {
            start: self.start,
            end: other.end,
        }
    }

    /// Length in bytes.
    #[inline]
    pub fn len(self) -> usize {
        self.end.saturating_sub(self.start) as usize
    }

    /// True for an empty span.
    #[inline]
    pub fn is_empty(self) -> bool {
        self.end <= self.start
    }
}

impl From<Range<usize>> for Span {
    fn from(r: Range<usize>) -> Span {
        Span::new(r.start, r.end)
    }
}

impl From<Span> for Range<usize> {
    fn from(s: Span) -> Range<usize> {
        s.range()
    }
}

/// `&text[span]`, as for a `Range<usize>` (panics like it on a span outside the text or not on
/// character boundaries; spans from the parser of that text never are).
impl std::ops::Index<Span> for str {
    type Output = str;
    #[inline]
    fn index(&self, span: Span) -> &str {
        &self[span.range()]
    }
}

/// How many statements a group keeps inline, without an allocation: one, the common request.
pub const INLINE_STATEMENTS: usize = 1;

/// The statements of a group, in text order: a vector that keeps [`INLINE_STATEMENTS`] inline and
/// dereferences to `[Statement]` (`Statements::from_vec(v)` builds one from a `Vec`).
pub type Statements<'a> = SmallVec<[Statement<'a>; INLINE_STATEMENTS]>;

/// A whole request: statements separated by `;`.
#[derive(Clone, Debug, PartialEq)]
pub struct Group<'a> {
    /// The statements, in text order ([`INLINE_STATEMENTS`] of them inline, more on the heap).
    pub statements: Statements<'a>,
}

/// The command word of a statement (grammar `C → move | take | free`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Command {
    /// Move a body, or (action-oriented form) transfer an object.
    Move,
    /// Attach an object to a gripper.
    Take,
    /// Release what a gripper holds.
    Free,
}

/// An object or body identifier as written (`liha/3`, `tube_1`, `ID=abc`).
#[derive(Clone, Debug, PartialEq)]
pub struct Ident<'a> {
    /// The identifier text without any `ID=` prefix.
    pub name: &'a str,
    /// Span of the whole identifier (including an `ID=` prefix).
    pub span: Span,
}

/// How a parameter's value applies (grammar `A → S=DU | S+=DU | S-=DU`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Op {
    /// `=`: absolute value.
    Set,
    /// `+=`: relative to the current value.
    Add,
    /// `-=`: relative to the current value.
    Sub,
}

/// A named height of a well (`z=top`, `z=bottom+2mm`, `z=dispense`): the opening's top (the
/// object's top), its bottom, or one of the labware's heights from the scene (EVOware's Z-start,
/// Z-dispense, Z-travel).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
pub enum Height {
    /// The top of the object (the rim of its openings).
    Top,
    /// The bottom of the openings: the lowest a channel may go.
    Bottom,
    /// The labware's `start` height (EVOware Z-start).
    Start,
    /// The labware's `dispense` height (EVOware Z-dispense).
    Dispense,
    /// The labware's `travel` height (EVOware Z-travel).
    Travel,
}

impl Height {
    /// Every height, in the order [`Height::name`] lists them.
    pub const ALL: [Height; 5] = [
        Height::Top,
        Height::Bottom,
        Height::Start,
        Height::Dispense,
        Height::Travel,
    ];

    /// The word that names it in a request.
    pub fn name(self) -> &'static str {
        match self {
            Height::Top => "top",
            Height::Bottom => "bottom",
            Height::Start => "start",
            Height::Dispense => "dispense",
            Height::Travel => "travel",
        }
    }

    /// The height a word names (lowercase, as written in requests), if it names one.
    pub fn parse(word: &str) -> Option<Height> {
        Height::ALL.into_iter().find(|h| h.name() == word)
    }
}

/// One `name op number [unit]` parameter, or `name = height [(+|-) number [unit]]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Param<'a> {
    /// Parameter name: an axis (`x`) or a keyword (`speed`, `accel`, `priority`).
    pub name: &'a str,
    /// Span of the name.
    pub name_span: Span,
    /// The operator.
    pub op: Op,
    /// The number as written (with a [`Param::base`], the signed offset from it; 0 when none is
    /// written).
    pub value: f64,
    /// Span of the number (with a base, of the base and its offset: `bottom+2` in `z=bottom+2mm`;
    /// the base's word is its first [`Height::name`]`.len()` bytes).
    pub value_span: Span,
    /// The named height the value is relative to (`z=bottom+2mm`), if one is written.
    pub base: Option<Height>,
    /// The unit, if one was written.
    pub unit: Option<(UnitSpec, Span)>,
    /// Span of the whole parameter.
    pub span: Span,
}

/// How many parameters a statement keeps inline, without an allocation: three axes and a keyword
/// (more spill to the heap).
pub const INLINE_PARAMS: usize = 4;

/// The parameters of a statement, in text order: a vector that holds up to [`INLINE_PARAMS`] of
/// them inline. It dereferences to `[Param]`, so `params.iter()`, `params.len()`, `params[0]` and
/// `for p in &params` read it like a `Vec`.
pub type Params<'a> = SmallVec<[Param<'a>; INLINE_PARAMS]>;

/// One statement: a command applied to an identifier.
#[derive(Clone, Debug, PartialEq)]
pub struct Statement<'a> {
    /// The command word.
    pub command: Command,
    /// Span of the command word.
    pub command_span: Span,
    /// The body (or, for a transfer, the object) the command applies to.
    pub target: Ident<'a>,
    /// The span of the last index of a range of bodies (`-8` in `liha/1-8`, digits checked to fit
    /// a `u32`): the statement applies to `target` and the bodies of the same name up to it.
    pub through: Option<Span>,
    /// Second identifier: the object for `take`/`free`, the destination for `move a, b`, the
    /// labware for `move liha/1 to plate_1:A1`.
    pub second: Option<Ident<'a>>,
    /// The span of the opening of `second` named after a `:` (`A1` in `plate_1:A1`).
    pub well: Option<Span>,
    /// True for the action-oriented form `move object, destination` (§3.1.16).
    pub transfer: bool,
    /// Parameters in text order.
    pub params: Params<'a>,
    /// Span of the whole statement.
    pub span: Span,
}

#[cfg(test)]
mod tests {
    use super::{Span, MAX_REQUEST_BYTES};

    #[test]
    fn span_reads_as_the_range_it_was_built_from() {
        let text = "move liha/1 x=30cm";
        for (a, b) in [(0, 4), (5, 11), (12, 18), (18, 18), (0, 0)] {
            let s = Span::new(a, b);
            assert_eq!((s.start(), s.end(), s.range()), (a, b, a..b));
            assert_eq!(&text[s], &text[a..b]);
            assert_eq!((s.len(), s.is_empty()), (b - a, a == b));
            assert_eq!(Span::from(a..b), s);
            assert_eq!(std::ops::Range::from(s), a..b);
        }
        assert_eq!(Span::new(5, 11).to(Span::new(14, 18)).range(), 5..18);
        assert_eq!(Span::at(7).range(), 7..7);
    }

    #[test]
    #[cfg(target_pointer_width = "64")]
    fn offsets_beyond_the_limit_saturate() {
        let s = Span::new(MAX_REQUEST_BYTES + 10, usize::MAX);
        assert_eq!(s.range(), MAX_REQUEST_BYTES..MAX_REQUEST_BYTES);
    }

    #[test]
    fn span_serializes_as_a_range_does() {
        let span = serde_json::to_value(Span::new(3, 7)).unwrap();
        assert_eq!(span, serde_json::to_value(3usize..7).unwrap());
        let back: Span = serde_json::from_value(serde_json::to_value(3usize..7).unwrap()).unwrap();
        assert_eq!(back, Span::new(3, 7));
    }
}
