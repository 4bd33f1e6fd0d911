//! Tokens of the request language. The lexer never fails: characters it does not know become
//! [`Tok::Other`] and the parser reports them with their span.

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
    /// Anything else (one character).
    Other,
}

/// A token with its span.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Token {
    pub tok: Tok,
    pub start: usize,
    pub end: usize,
}

impl Token {
    pub fn span(&self) -> Span {
        self.start..self.end
    }
}

fn is_word_start(c: char) -> bool {
    c.is_ascii_alphabetic() || c == '_' || c == '\u{b5}' || c == '\u{3bc}'
}

fn is_word_char(c: char) -> bool {
    is_word_start(c) || c.is_ascii_digit() || matches!(c, '/' | '^' | '\u{b2}')
}

/// The character at byte `i` and its length, with a fast path for ASCII (requests are mostly ASCII;
/// `µ` and `²` are the exceptions).
#[inline]
fn char_at(text: &str, i: usize) -> Option<(char, usize)> {
    let b = *text.as_bytes().get(i)?;
    if b < 0x80 {
        Some((b as char, 1))
    } else {
        text.get(i..)?.chars().next().map(|c| (c, c.len_utf8()))
    }
}

/// Splits the text into tokens, skipping whitespace.
pub(crate) fn tokens(text: &str) -> Vec<Token> {
    let b = text.as_bytes();
    let mut out = Vec::with_capacity(12);
    let mut i = 0;
    while let Some((c, len)) = char_at(text, i) {
        let start = i;
        if c.is_whitespace() {
            i += len;
            continue;
        }
        let tok = if is_word_start(c) {
            i += len;
            while let Some((_, len)) = char_at(text, i).filter(|(c, _)| is_word_char(*c)) {
                i += len;
            }
            Tok::Word
        } else if c.is_ascii_digit() || (c == '.' && b.get(i + 1).is_some_and(u8::is_ascii_digit)) {
            while b.get(i).is_some_and(u8::is_ascii_digit) {
                i += 1;
            }
            if b.get(i) == Some(&b'.') {
                i += 1;
                while b.get(i).is_some_and(u8::is_ascii_digit) {
                    i += 1;
                }
            }
            // An exponent only when digits follow, so `10em` stays number + word.
            if matches!(b.get(i), Some(b'e' | b'E')) {
                let mut j = i + 1;
                if matches!(b.get(j), Some(b'+' | b'-')) {
                    j += 1;
                }
                if b.get(j).is_some_and(u8::is_ascii_digit) {
                    i = j;
                    while b.get(i).is_some_and(u8::is_ascii_digit) {
                        i += 1;
                    }
                }
            }
            Tok::Number
        } else {
            i += len;
            match c {
                '=' => Tok::Eq,
                '+' | '-' if b.get(i) == Some(&b'=') => {
                    i += 1;
                    if c == '+' {
                        Tok::PlusEq
                    } else {
                        Tok::MinusEq
                    }
                }
                '+' => Tok::Plus,
                '-' => Tok::Minus,
                ';' => Tok::Semi,
                ',' => Tok::Comma,
                _ => Tok::Other,
            }
        };
        out.push(Token { tok, start, end: i });
    }
    out
}
