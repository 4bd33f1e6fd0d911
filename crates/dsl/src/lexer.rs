//! Tokens of the request language. The lexer never fails: characters it does not know become
//! [`Tok::Other`] and the parser reports them with their span.
//!
//! [`Lexer`] is an iterator over the tokens; the parser pulls them one at a time as it parses. ASCII bytes are classified by one table look-up; the few non-ASCII
//! characters the language knows (`µ`, `μ`, `²`, and Unicode whitespace) are decoded only where
//! such a byte occurs.

use crate::ast::Span;

/// A token kind; text is recovered from the span.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Tok {
    /// Letters, digits, `_`, `/`, `^`, `²`, `µ` — identifiers, keywords and units.
    Word,
    /// Unsigned decimal number with optional fraction and exponent.
    Number,
    /// `=`
    Eq,
    /// `+=`
    PlusEq,
    /// `-=`
    MinusEq,
    /// `+` not followed by `=`
    Plus,
    /// `-` not followed by `=`
    Minus,
    /// `;`
    Semi,
    /// `,`
    Comma,
    /// `:` (between an object and one of its wells, `plate_1:A1`)
    Colon,
    /// Anything else (one character).
    Other,
}

/// A token with its span.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Token {
    pub tok: Tok,
    /// A [`Tok::Word`] that is a well-formed identifier as it stands: ASCII letters, digits and `_`
    /// from an ASCII letter or `_` on, in parts joined by single `/` (`liha/1`, `tube_1`). The
    /// parser checks other words in full; `false` for every other kind.
    pub simple: bool,
    pub start: usize,
    pub end: usize,
}

impl Token {
    pub fn span(&self) -> Span {
        Span::within_limit(self.start, self.end)
    }

    /// The byte range, for slicing.
    #[inline]
    pub fn range(&self) -> std::ops::Range<usize> {
        self.start..self.end
    }
}

/// What a byte can begin: one table look-up per token decides the token's kind.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Start {
    /// ASCII whitespace as `char::is_whitespace` sees it (note `\x0b`, which
    /// `u8::is_ascii_whitespace` leaves out).
    Space,
    /// ASCII letters and `_`.
    Word,
    /// `0`–`9`.
    Digit,
    /// `.`: a number when a digit follows.
    Dot,
    /// `=`
    Eq,
    /// `+`
    Plus,
    /// `-`
    Minus,
    /// `;`
    Semi,
    /// `,`
    Comma,
    /// `:`
    Colon,
    /// Any other ASCII byte.
    Other,
    /// The first byte of a multi-byte character.
    NonAscii,
}

/// [`Start`] of every byte.
const START: [Start; 256] = {
    let mut t = [Start::NonAscii; 256];
    let mut b = 0;
    while b < 128 {
        let c = b as u8;
        t[b] = match c {
            b' ' | b'\t'..=b'\r' => Start::Space,
            b'a'..=b'z' | b'A'..=b'Z' | b'_' => Start::Word,
            b'0'..=b'9' => Start::Digit,
            b'.' => Start::Dot,
            b'=' => Start::Eq,
            b'+' => Start::Plus,
            b'-' => Start::Minus,
            b';' => Start::Semi,
            b',' => Start::Comma,
            b':' => Start::Colon,
            _ => Start::Other,
        };
        b += 1;
    }
    t
};

/// ASCII bytes that continue a word: letters, digits, `_`, `/`, `^` (bytes >= 0x80 are not in it:
/// the lexer decodes those characters).
const WORD_BYTE: [bool; 256] = {
    let mut t = [false; 256];
    let mut b = 0;
    while b < 128 {
        let c = b as u8;
        t[b] = c.is_ascii_alphanumeric() || matches!(c, b'_' | b'/' | b'^');
        b += 1;
    }
    t
};

/// ASCII letters, digits and `_`: the bytes of an identifier's parts.
const PART_BYTE: [bool; 256] = {
    let mut t = [false; 256];
    let mut b = 0;
    while b < 128 {
        let c = b as u8;
        t[b] = c.is_ascii_alphanumeric() || c == b'_';
        b += 1;
    }
    t
};

/// Non-ASCII characters that start a word (`µ` micro sign, `μ` Greek mu).
fn is_word_start(c: char) -> bool {
    c == '\u{b5}' || c == '\u{3bc}'
}

/// Non-ASCII characters that continue a word (`µ`, `μ`, `²`).
fn is_word_char(c: char) -> bool {
    is_word_start(c) || c == '\u{b2}'
}

/// The (non-ASCII) character starting at byte `i`.
fn char_at(text: &str, i: usize) -> char {
    // `i` is always a character boundary: the lexer only stops after whole characters.
    text.get(i..)
        .and_then(|s| s.chars().next())
        .unwrap_or('\u{fffd}')
}

/// Index of the first byte from `i` on that is not an ASCII digit.
#[inline]
fn digits_end(b: &[u8], i: usize) -> usize {
    let rest = b.get(i..).unwrap_or_default();
    i + rest
        .iter()
        .position(|c| !c.is_ascii_digit())
        .unwrap_or(rest.len())
}

/// Index of the first byte from `i` on that is no ASCII letter, digit or `_`.
#[inline]
fn alnum_end(b: &[u8], i: usize) -> usize {
    let rest = b.get(i..).unwrap_or_default();
    i + rest
        .iter()
        .position(|&c| !PART_BYTE[usize::from(c)])
        .unwrap_or(rest.len())
}

/// The end of a word whose first character ends at `i`, and whether the word is
/// [`Token::simple`] when that first character is an ASCII letter or `_`.
#[inline(always)]
fn word_end(text: &str, i: usize) -> (usize, bool) {
    let b = text.as_bytes();
    let mut i = alnum_end(b, i);
    let mut simple = true;
    loop {
        match b.get(i) {
            // A `/` must be followed by a part.
            Some(b'/') => {
                simple &= b.get(i + 1).is_some_and(|&c| PART_BYTE[usize::from(c)]);
                i = alnum_end(b, i + 1);
            }
            Some(b'^') => {
                simple = false;
                i = alnum_end(b, i + 1);
            }
            Some(&c) if c >= 0x80 => return (word_end_non_ascii(text, i), false),
            _ => return (i, simple),
        }
    }
}

/// [`word_end`] from a byte >= 0x80 on: `µ`, `μ` and `²` continue the word.
#[cold]
fn word_end_non_ascii(text: &str, mut i: usize) -> usize {
    let b = text.as_bytes();
    while let Some(&c) = b.get(i) {
        if WORD_BYTE[usize::from(c)] {
            i += 1;
        } else if c >= 0x80 {
            let ch = char_at(text, i);
            if !is_word_char(ch) {
                break;
            }
            i += ch.len_utf8();
        } else {
            break;
        }
    }
    i
}

/// The end of a number starting at `i` (a digit, or a `.` before a digit).
#[inline]
fn number_end(b: &[u8], i: usize) -> usize {
    let mut i = digits_end(b, i);
    if b.get(i) == Some(&b'.') {
        i = digits_end(b, i + 1);
    }
    // An exponent only when digits follow, so `10em` stays number + word.
    if matches!(b.get(i), Some(b'e' | b'E')) {
        let mut j = i + 1;
        if matches!(b.get(j), Some(b'+' | b'-')) {
            j += 1;
        }
        if b.get(j).is_some_and(u8::is_ascii_digit) {
            i = digits_end(b, j);
        }
    }
    i
}

/// The token at a byte >= 0x80 (`None`: Unicode whitespace, skipped) and the end of what it
/// consumed.
#[cold]
fn non_ascii(text: &str, i: usize) -> (Option<Tok>, usize) {
    let ch = char_at(text, i);
    let end = i + ch.len_utf8();
    if ch.is_whitespace() {
        (None, end)
    } else if is_word_start(ch) {
        (Some(Tok::Word), word_end(text, end).0)
    } else {
        (Some(Tok::Other), end)
    }
}

/// The tokens of a text, skipping whitespace, one at a time.
#[derive(Clone, Debug)]
pub(crate) struct Lexer<'a> {
    text: &'a str,
    pos: usize,
}

impl<'a> Lexer<'a> {
    pub fn new(text: &'a str) -> Self {
        Lexer { text, pos: 0 }
    }
}

impl Lexer<'_> {
    /// Whether the next token is `=`, `+=` or `-=`, decided from the bytes where that is plain
    /// (ASCII whitespace, then an ASCII byte) and by lexing the token on a copy otherwise, so the
    /// answer is always the next token's: the parser asks this after every unit.
    #[inline]
    pub fn operator_follows(&self) -> bool {
        let b = self.text.as_bytes();
        let mut i = self.pos;
        while b
            .get(i)
            .is_some_and(|&c| START[usize::from(c)] == Start::Space)
        {
            i += 1;
        }
        match b.get(i) {
            Some(b'=') => true,
            Some(b'+' | b'-') => b.get(i + 1) == Some(&b'='),
            Some(&c) if c >= 0x80 => self
                .clone()
                .next()
                .is_some_and(|t| matches!(t.tok, Tok::Eq | Tok::PlusEq | Tok::MinusEq)),
            _ => false,
        }
    }
}

impl Iterator for Lexer<'_> {
    type Item = Token;

    // Inlined into the parser, so a token costs no call.
    #[inline(always)]
    fn next(&mut self) -> Option<Token> {
        let text = self.text;
        let b = text.as_bytes();
        let mut i = self.pos;
        loop {
            let c = *b.get(i)?;
            let start = i;
            let followed_by = |x: u8| b.get(i + 1) == Some(&x);
            let mut simple = false;
            let (tok, end) = match START[usize::from(c)] {
                Start::Space => {
                    i += 1;
                    continue;
                }
                Start::Word => {
                    let end;
                    (end, simple) = word_end(text, i + 1);
                    (Tok::Word, end)
                }
                Start::Digit => (Tok::Number, number_end(b, i)),
                Start::Dot if b.get(i + 1).is_some_and(u8::is_ascii_digit) => {
                    (Tok::Number, number_end(b, i))
                }
                Start::Eq => (Tok::Eq, i + 1),
                Start::Plus if followed_by(b'=') => (Tok::PlusEq, i + 2),
                Start::Plus => (Tok::Plus, i + 1),
                Start::Minus if followed_by(b'=') => (Tok::MinusEq, i + 2),
                Start::Minus => (Tok::Minus, i + 1),
                Start::Semi => (Tok::Semi, i + 1),
                Start::Comma => (Tok::Comma, i + 1),
                Start::Colon => (Tok::Colon, i + 1),
                Start::Dot | Start::Other => (Tok::Other, i + 1),
                Start::NonAscii => match non_ascii(text, i) {
                    (Some(tok), end) => (tok, end),
                    (None, end) => {
                        i = end;
                        continue;
                    }
                },
            };
            self.pos = end;
            return Some(Token {
                tok,
                simple,
                start,
                end,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// `operator_follows` is "the next token is `=`, `+=` or `-=`" at every step of a text.
        #[test]
        fn operator_follows_is_the_next_tokens_kind(s in "[a=+\\-;. \t\u{a0}\u{2003}µ²0-9]{0,16}") {
            let mut lexer = Lexer::new(&s);
            loop {
                let next = lexer.clone().next();
                let is_op = next.is_some_and(|t| matches!(t.tok, Tok::Eq | Tok::PlusEq | Tok::MinusEq));
                prop_assert_eq!(lexer.operator_follows(), is_op, "{:?} at {}", s, lexer.pos);
                if lexer.next().is_none() {
                    break;
                }
            }
        }
    }

    #[test]
    fn byte_tables_match_char_predicates() {
        for b in 0u8..=255 {
            let c = b as char;
            let start = START[usize::from(b)];
            if b >= 0x80 {
                assert_eq!(start, Start::NonAscii);
                assert!(!WORD_BYTE[usize::from(b)]);
                continue;
            }
            assert_eq!(start == Start::Space, c.is_whitespace(), "{b:#x}");
            assert_eq!(start == Start::Word, c.is_ascii_alphabetic() || c == '_');
            assert_eq!(start == Start::Digit, c.is_ascii_digit());
            assert_eq!(
                WORD_BYTE[usize::from(b)],
                c.is_ascii_alphanumeric() || matches!(c, '_' | '/' | '^')
            );
        }
    }

    #[test]
    fn tokens_of_a_request() {
        let text = "move µarm\u{a0}x+=-.5e3mm/s² y=10em;,?:";
        let toks: Vec<(Tok, &str)> = Lexer::new(text)
            .map(|t| (t.tok, &text[t.range()]))
            .collect();
        let simple: Vec<bool> = Lexer::new(text).map(|t| t.simple).collect();
        assert_eq!(
            toks,
            [
                (Tok::Word, "move"),
                (Tok::Word, "µarm"),
                (Tok::Word, "x"),
                (Tok::PlusEq, "+="),
                (Tok::Minus, "-"),
                (Tok::Number, ".5e3"),
                (Tok::Word, "mm/s²"),
                (Tok::Word, "y"),
                (Tok::Eq, "="),
                (Tok::Number, "10"),
                (Tok::Word, "em"),
                (Tok::Semi, ";"),
                (Tok::Comma, ","),
                (Tok::Other, "?"),
                (Tok::Colon, ":"),
            ]
        );
        assert_eq!(
            simple,
            [
                true, false, true, false, false, false, false, true, false, false, true, false,
                false, false, false
            ]
        );
    }
}
