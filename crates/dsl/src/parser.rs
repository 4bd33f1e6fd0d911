//! Text → [`Group`]: the grammar of thesis §3.1.3 extended with keyword parameters, the `ID=name`
//! form (§3.2.6), `take`/`free` objects and the action-oriented `move object, destination` (§3.1.16).
//!
//! ```text
//! group     := statement (';' statement)* ';'?
//! statement := 'move' target (',' ident | address param* | param+)
//!            | 'take' target place param*
//!            | 'free' target place? param*
//! target    := ident range? | 'ID' '=' ident
//! range     := '-' index                    no spaces: liha/1-8 (liha/1 … liha/8)
//! address   := 'to' place
//! place     := ident (':' well)?            plate_1:A1, tips200_1:H12, trough100_1
//! ident     := name ('/' index)*            e.g. liha, liha/3, tube_1
//! well      := letter digits                A1 … P24 (row letter, column number)
//! param     := word ('=' | '+=' | '-=') ('+' | '-')? number unit?
//!            | word '=' height (('+' | '-') number unit?)?
//! height    := 'top' | 'bottom' | 'start' | 'dispense' | 'travel'
//! ```
//!
//! The parser pulls its tokens from the [`Lexer`] as it goes and holds only the current one: no
//! token buffer is filled and read back (holding a window of the next tokens too was slower — each
//! step shifted it through memory). Where the grammar looks further ahead, it asks the lexer:
//! whether an operator follows (is the word after a number a unit or the next parameter's name,
//! [`Lexer::operator_follows`]), or, for `ID=name` only, lexes ahead on a copy of the lexer.

use gantry_units::suggest::did_you_mean;
use gantry_units::UnitSpec;

use std::ops::Range;

use crate::ast::{
    Command, Group, Height, Ident, Op, Param, Params, Span, Statement, Statements,
    MAX_REQUEST_BYTES,
};
use crate::error::{ErrorKind, RequestError};
use crate::lexer::{Lexer, Tok, Token};

/// Parses a request text into its statements. Does not look at any device.
pub fn parse(text: &str) -> Result<Group<'_>, RequestError> {
    if text.len() > MAX_REQUEST_BYTES {
        return Err(too_long(text));
    }
    let mut p = Parser::new(text);
    if p.peek().is_none() {
        return Err(RequestError::new(
            ErrorKind::Empty,
            Span::new(0, text.len()),
            text,
        ));
    }
    let mut statements = Statements::new();
    loop {
        p.statement(&mut statements)?;
        match p.peek() {
            None => break,
            Some(t) if t.tok == Tok::Semi => {
                p.bump();
                if p.peek().is_none() {
                    break; // a trailing `;` is fine
                }
            }
            Some(t) => {
                return Err(p.fail(t.span(), || ErrorKind::Expected {
                    expected: "`;` or a parameter such as `x=100mm`",
                    found: format!("`{}`", &text[t.range()]),
                }))
            }
        }
    }
    Ok(Group { statements })
}

/// The error for a text longer than [`MAX_REQUEST_BYTES`], built out of line.
#[cold]
#[inline(never)]
fn too_long(text: &str) -> RequestError {
    RequestError::new(
        ErrorKind::TooLong { bytes: text.len() },
        Span::new(MAX_REQUEST_BYTES, MAX_REQUEST_BYTES),
        text,
    )
}

struct Parser<'a> {
    text: &'a str,
    /// The tokens after [`Parser::cur`].
    lexer: Lexer<'a>,
    /// The current token (`None`: end of text).
    cur: Option<Token>,
    /// End of the last token consumed (0 before the first).
    prev_end: usize,
}

impl<'a> Parser<'a> {
    fn new(text: &'a str) -> Self {
        let mut lexer = Lexer::new(text);
        let cur = lexer.next();
        Parser {
            text,
            lexer,
            cur,
            prev_end: 0,
        }
    }

    #[inline]
    fn peek(&self) -> Option<Token> {
        self.cur
    }

    /// The token after the current one, lexed ahead on a copy of the lexer.
    #[inline]
    fn peek_next(&self) -> Option<Token> {
        self.lexer.clone().next()
    }

    /// The second token after the current one (only the `ID=name` form asks for it).
    fn peek_after_next(&self) -> Option<Token> {
        let mut ahead = self.lexer.clone();
        ahead.next();
        ahead.next()
    }

    /// Consumes the current token.
    #[inline]
    fn bump(&mut self) {
        if let Some(t) = self.cur {
            self.prev_end = t.end;
        }
        self.cur = self.lexer.next();
    }

    /// End of the last token consumed.
    #[inline]
    fn prev_end(&self) -> usize {
        self.prev_end
    }

    #[inline]
    fn s(&self, t: Token) -> &'a str {
        &self.text[t.range()]
    }

    // Errors are built out of line, so that the parsing code stays small.
    #[cold]
    #[inline(never)]
    fn err(&self, kind: ErrorKind, span: Span) -> RequestError {
        RequestError::new(kind, span, self.text)
    }

    /// The error `kind()` at `span`, built out of line.
    #[cold]
    #[inline(never)]
    fn fail(&self, span: Span, kind: impl FnOnce() -> ErrorKind) -> RequestError {
        self.err(kind(), span)
    }

    /// "expected …, found …" at `t` (or at the end of the text).
    #[cold]
    #[inline(never)]
    fn expected(&self, expected: &'static str, t: Option<Token>) -> RequestError {
        let (found, span) = self.found(t);
        self.err(ErrorKind::Expected { expected, found }, span)
    }

    fn eof_span(&self) -> Span {
        Span::at(self.text.len())
    }

    fn found(&self, t: Option<Token>) -> (String, Span) {
        match t {
            Some(t) => (format!("`{}`", self.s(t)), t.span()),
            None => ("end of input".into(), self.eof_span()),
        }
    }

    /// Parses one statement and appends it to `out`. The statement goes into `out` before its
    /// parameters are parsed, and each parameter goes straight into its list, so neither is moved
    /// again after it is built.
    fn statement(&mut self, out: &mut Statements<'a>) -> Result<(), RequestError> {
        let Some(first) = self.peek() else {
            return Err(self.err(ErrorKind::EmptyStatement, self.eof_span()));
        };
        if first.tok == Tok::Semi {
            return Err(self.err(ErrorKind::EmptyStatement, first.span()));
        }
        let word = self.s(first);
        let command = match command_word(first.tok, word) {
            Some(c) => c,
            None => {
                return Err(self.fail(first.span(), || ErrorKind::UnknownCommand {
                    found: word.to_owned(),
                    suggestion: did_you_mean(&word.to_ascii_lowercase(), ["move", "take", "free"])
                        .map(str::to_owned),
                }));
            }
        };
        self.bump();
        let target = match self.peek() {
            Some(t) if t.tok == Tok::Word => self.target(t)?,
            Some(t) if t.tok != Tok::Semi => {
                return Err(self.expected("a device identifier such as `liha/1`", Some(t)));
            }
            _ => {
                return Err(self.fail(first.span(), || ErrorKind::MissingTarget {
                    command: word.to_ascii_lowercase(),
                }))
            }
        };
        let through = match self.peek() {
            Some(t) if t.tok == Tok::Minus && t.start == self.prev_end() => Some(self.range(t)?),
            _ => None,
        };
        let mut second = None;
        let mut well = None;
        let mut transfer = false;
        match command {
            Command::Move => match self.peek() {
                Some(t) if t.tok == Tok::Comma => {
                    self.bump();
                    match self.peek() {
                        Some(t) if t.tok == Tok::Word => second = Some(self.ident(t)?),
                        t => {
                            return Err(self.expected("a destination object after `,`", t));
                        }
                    }
                    transfer = true;
                }
                Some(t)
                    if t.tok == Tok::Word
                        && self.s(t) == "to"
                        && !self.lexer.operator_follows() =>
                {
                    self.bump();
                    match self.peek() {
                        Some(t) if t.tok == Tok::Word => {
                            second = Some(self.ident(t)?);
                            well = self.well()?;
                        }
                        t => {
                            return Err(
                                self.expected("labware after `to`, e.g. `to plate_1:A1`", t)
                            );
                        }
                    }
                }
                _ => {}
            },
            Command::Take | Command::Free => {
                let word = self.peek().filter(|t| t.tok == Tok::Word);
                let is_ident = word.is_some() && !self.lexer.operator_follows();
                if let Some(t) = word.filter(|_| is_ident) {
                    second = Some(self.ident(t)?);
                    well = self.well()?;
                } else if command == Command::Take {
                    return Err(self.expected(
                        "the object to take, e.g. `take roma/1 plate_1`",
                        self.peek(),
                    ));
                }
            }
        }
        out.push(Statement {
            command,
            command_span: first.span(),
            target,
            through,
            second,
            well,
            transfer,
            params: Params::new(),
            span: Span::within_limit(first.start, self.prev_end()),
        });
        let Some(statement) = out.last_mut() else {
            return Ok(()); // not reached: it was just pushed
        };
        while let Some(t) = self.peek() {
            if t.tok != Tok::Word {
                break;
            }
            self.param(t, &mut statement.params)?;
        }
        statement.span = Span::within_limit(first.start, self.prev_end());
        Ok(())
    }

    /// The target identifier starting at the current token `t` (a word).
    fn target(&mut self, t: Token) -> Result<Ident<'a>, RequestError> {
        let id_form =
            matches!(self.s(t), "ID" | "id") && self.peek_next().is_some_and(|n| n.tok == Tok::Eq);
        let name = id_form
            .then(|| self.peek_after_next())
            .flatten()
            .filter(|n| n.tok == Tok::Word);
        if let Some(name) = name {
            self.bump();
            self.bump();
            let mut ident = self.ident(name)?;
            ident.span = Span::within_limit(t.start, ident.span.end());
            return Ok(ident);
        }
        self.ident(t)
    }

    /// The `-index` of a range of bodies (`liha/1-8`) at the current token `t`, a `-` glued to the
    /// target: the last index and the span of `-index`.
    #[cold]
    #[inline(never)]
    fn range(&mut self, t: Token) -> Result<Span, RequestError> {
        let n = self
            .peek_next()
            .filter(|n| n.tok == Tok::Number && n.start == t.end);
        let Some(n) = n else {
            return Err(self.expected(
                "the last index of a range after `-`, as in `liha/1-8`",
                self.peek_next(),
            ));
        };
        let span = Span::within_limit(t.start, n.end);
        let digits = self.s(n);
        let index = digits
            .bytes()
            .all(|b| b.is_ascii_digit())
            .then(|| digits.parse::<u32>().ok())
            .flatten();
        if index.is_none() {
            return Err(self.fail(span, || ErrorKind::MalformedIdentifier {
                found: self.text[span].to_owned(),
                reason: "a range ends in a whole number, as in `liha/1-8`",
            }));
        }
        self.bump();
        self.bump();
        Ok(span)
    }

    /// The well after a `:` at the current token, if there is a `:` (`A1` in `plate_1:A1`).
    fn well(&mut self) -> Result<Option<Span>, RequestError> {
        match self.peek() {
            Some(c) if c.tok == Tok::Colon => {
                self.bump();
                match self.peek() {
                    Some(w) if w.tok == Tok::Word => {
                        self.bump();
                        Ok(Some(w.span()))
                    }
                    t => Err(self.expected("a well such as `A1` after `:`", t)),
                }
            }
            _ => Ok(None),
        }
    }

    /// The identifier at the current token `t` (a word).
    fn ident(&mut self, t: Token) -> Result<Ident<'a>, RequestError> {
        let s = self.s(t);
        if !t.simple {
            if let Some(reason) = ident_problem(s) {
                return Err(self.fail(t.span(), || ErrorKind::MalformedIdentifier {
                    found: s.to_owned(),
                    reason,
                }));
            }
        }
        // Glued junk such as `liha/1x` followed by `=`: the caller sees an operator next.
        self.bump();
        Ok(Ident {
            name: s,
            span: t.span(),
        })
    }

    /// Parses one parameter, whose name is the current token, and appends it to `out`.
    fn param(&mut self, name_tok: Token, out: &mut Params<'a>) -> Result<(), RequestError> {
        self.bump();
        let op = match self.peek() {
            Some(t) if t.tok == Tok::Eq => Op::Set,
            Some(t) if t.tok == Tok::PlusEq => Op::Add,
            Some(t) if t.tok == Tok::MinusEq => Op::Sub,
            t => {
                return Err(self.expected("`=`, `+=` or `-=` after a parameter name", t));
            }
        };
        self.bump();
        // A named height (`z=bottom+2mm`): off the plain path.
        if let Some(w) = self.peek().filter(|t| t.tok == Tok::Word) {
            return self.height_param(name_tok, op, w, out);
        }
        let mut sign = 1.0;
        let mut value_start = None;
        if let Some(t) = self
            .peek()
            .filter(|t| matches!(t.tok, Tok::Plus | Tok::Minus))
        {
            if t.tok == Tok::Minus {
                sign = -1.0;
            }
            value_start = Some(t.start);
            self.bump();
        }
        let num = match self.peek() {
            Some(t) if t.tok == Tok::Number => t,
            t => {
                return Err(self.expected("a number such as `100` or `-2.5`", t));
            }
        };
        self.bump();
        let value_span = Span::within_limit(value_start.unwrap_or(num.start), num.end);
        let value = match number(self.text, num.range()) {
            Some(v) => sign * v,
            None => {
                return Err(self.fail(value_span, || ErrorKind::NumberOutOfRange {
                    text: self.text[value_span].to_owned(),
                }))
            }
        };
        // A following word is a unit unless it is the next parameter's name (followed by an operator).
        let mut unit = None;
        if let Some(u) = self.peek().filter(|t| t.tok == Tok::Word) {
            if !self.lexer.operator_follows() {
                let us = self.s(u);
                match UnitSpec::parse(us) {
                    Some(spec) => unit = Some((spec, u.span())),
                    None => {
                        return Err(self.fail(u.span(), || ErrorKind::UnknownUnit {
                            found: us.to_owned(),
                        }))
                    }
                }
                self.bump();
            }
        }
        let end = self.prev_end();
        out.push(Param {
            name: self.s(name_tok),
            name_span: name_tok.span(),
            op,
            value,
            value_span,
            base: None,
            unit,
            span: Span::within_limit(name_tok.start, end),
        });
        Ok(())
    }

    /// The unit word at the current token, if one follows (a word not followed by an operator).
    fn unit(&mut self) -> Result<Option<(UnitSpec, Span)>, RequestError> {
        let Some(u) = self.peek().filter(|t| t.tok == Tok::Word) else {
            return Ok(None);
        };
        if self.lexer.operator_follows() {
            return Ok(None);
        }
        let us = self.s(u);
        match UnitSpec::parse(us) {
            Some(spec) => {
                self.bump();
                Ok(Some((spec, u.span())))
            }
            None => Err(self.fail(u.span(), || ErrorKind::UnknownUnit {
                found: us.to_owned(),
            })),
        }
    }

    /// `name = height [(+|-) number [unit]]`, the operator consumed and the height word `w` current.
    #[cold]
    #[inline(never)]
    fn height_param(
        &mut self,
        name_tok: Token,
        op: Op,
        w: Token,
        out: &mut Params<'a>,
    ) -> Result<(), RequestError> {
        let word = self.s(w);
        let Some(height) = Height::parse(word) else {
            return Err(self.fail(w.span(), || ErrorKind::UnknownHeight {
                found: word.to_owned(),
                suggestion: did_you_mean(
                    &word.to_ascii_lowercase(),
                    Height::ALL.into_iter().map(Height::name),
                )
                .map(str::to_owned),
            }));
        };
        self.bump();
        let mut value = 0.0;
        let mut number_end = w.end;
        let mut unit = None;
        if let Some(t) = self
            .peek()
            .filter(|t| matches!(t.tok, Tok::Plus | Tok::Minus))
        {
            let sign = if t.tok == Tok::Minus { -1.0 } else { 1.0 };
            self.bump();
            let num = match self.peek() {
                Some(n) if n.tok == Tok::Number => n,
                n => return Err(self.expected("a number such as `2mm` after the height", n)),
            };
            self.bump();
            let offset = Span::within_limit(t.start, num.end);
            value = match number(self.text, num.range()) {
                Some(v) => sign * v,
                None => {
                    return Err(self.fail(offset, || ErrorKind::NumberOutOfRange {
                        text: self.text[offset].to_owned(),
                    }))
                }
            };
            number_end = num.end;
            unit = self.unit()?;
        }
        out.push(Param {
            name: self.s(name_tok),
            name_span: name_tok.span(),
            op,
            value,
            value_span: Span::within_limit(w.start, number_end),
            base: Some(height),
            unit,
            span: Span::within_limit(name_tok.start, self.prev_end()),
        });
        Ok(())
    }
}

/// The command a word names (`move`, `take`, `free`, in any case), if it names one.
///
/// All three are four ASCII letters, so the word is compared as one `u32` with the case bit of
/// every byte set: `c | 0x20` equals a lowercase letter exactly when `c` is that letter in either
/// case (the only two bytes that map onto `0x61..=0x7a` are the letter's two cases), so the compare
/// is `eq_ignore_ascii_case` without the byte loop.
#[inline]
fn command_word(tok: Tok, word: &str) -> Option<Command> {
    let b: [u8; 4] = word
        .as_bytes()
        .try_into()
        .ok()
        .filter(|_| tok == Tok::Word)?;
    const fn key(k: &[u8; 4]) -> u32 {
        u32::from_le_bytes(*k)
    }
    match u32::from_le_bytes(b) | 0x2020_2020 {
        k if k == key(b"move") => Some(Command::Move),
        k if k == key(b"take") => Some(Command::Take),
        k if k == key(b"free") => Some(Command::Free),
        _ => None,
    }
}

/// Why a word is no identifier, if it is none. Words the lexer marked [`Token::simple`] are
/// identifiers without this check.
fn ident_problem(s: &str) -> Option<&'static str> {
    // A word holds letters, digits, `_`, `/`, `^` and the non-ASCII `²`, `µ`, `μ` only (see the
    // lexer), so any byte >= 0x80 is one of those three.
    if s.bytes().any(|c| c == b'^' || c >= 0x80) {
        return Some("use letters, digits, `_` and `/` only");
    }
    if s.split('/').any(str::is_empty) {
        return Some("a `/` must stand between a name and an index, as in `liha/1`");
    }
    if !s.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_') {
        return Some("it must start with a letter");
    }
    None
}

/// Exact powers of ten up to 10^22, the largest that an `f64` holds exactly.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// The value of the number token at `text[span]` if it is finite; `None` when it overflows.
///
/// Plain decimals of at most 15 bytes without an exponent (nearly every number in a request) take
/// Clinger's fast path: the digits as an integer below 2^53 and the power of ten are both exact
/// `f64`s, so their one correctly rounded division is the correctly rounded value of the decimal —
/// the same `f64` that `str::parse` returns. Everything else goes to `str::parse`.
fn number(text: &str, span: Range<usize>) -> Option<f64> {
    let b = text.as_bytes().get(span.clone()).unwrap_or_default();
    // At most 15 bytes: at most 15 digits, so the integer stays below 10^15 < 2^53.
    if b.len() > 15 {
        return parse_std(text, span);
    }
    let mut mantissa = 0i64;
    let mut scale = 0;
    let mut fraction = false;
    for &c in b {
        if c.is_ascii_digit() {
            mantissa = mantissa * 10 + i64::from(c - b'0');
            scale += usize::from(fraction);
        } else if c == b'.' {
            fraction = true;
        } else {
            return parse_std(text, span); // an exponent
        }
    }
    Some(mantissa as f64 / POW10[scale])
}

/// `str::parse` of `text[span]`, finite values only.
#[cold]
fn parse_std(text: &str, span: Range<usize>) -> Option<f64> {
    text.get(span)?
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
}

#[cfg(test)]
mod tests {
    use super::{command_word, ident_problem, number};
    use crate::ast::Command;
    use crate::lexer::{Lexer, Tok};
    use proptest::prelude::*;

    fn std_value(s: &str) -> Option<u64> {
        s.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .map(f64::to_bits)
    }

    #[test]
    fn number_fast_path_by_hand() {
        for s in [
            "0",
            "30",
            "0.03",
            ".5",
            "5.",
            "0.1",
            "0.3",
            "2.675",
            "999999999999999",
            "0.000000000000001",
            "123456789012345",
            "1234567890123456",
            "9007199254740993",
            "00000000000000000001",
            "1e3",
            "1E-3",
            "1e+2",
            "1e999",
            "1e306",
            "4.9e-324",
        ] {
            assert_eq!(number(s, 0..s.len()).map(f64::to_bits), std_value(s), "{s}");
        }
    }

    /// The reference: what the parser did before the packed compare.
    fn command_by_loop(word: &str) -> Option<Command> {
        [
            ("move", Command::Move),
            ("take", Command::Take),
            ("free", Command::Free),
        ]
        .into_iter()
        .find(|(k, _)| word.eq_ignore_ascii_case(k))
        .map(|(_, c)| c)
    }

    #[test]
    fn command_word_every_case_and_near_miss() {
        // Every case mix of the three commands, and each byte replaced by its neighbours in the
        // ASCII table and by the byte that differs only in bit 5 (`M`/`m`, `@`/`` ` ``, `-`/`\r`…).
        for k in ["move", "take", "free"] {
            for mask in 0u8..16 {
                let w: String = k
                    .bytes()
                    .enumerate()
                    .map(|(i, c)| if mask >> i & 1 == 1 { c.to_ascii_uppercase() } else { c } as char)
                    .collect();
                assert_eq!(command_word(Tok::Word, &w), command_by_loop(&w), "{w}");
                assert!(command_word(Tok::Word, &w).is_some());
            }
            for i in 0..4 {
                for c in 0u8..128 {
                    let mut b = k.as_bytes().to_vec();
                    b[i] = c;
                    let w = String::from_utf8(b).unwrap();
                    assert_eq!(command_word(Tok::Word, &w), command_by_loop(&w), "{w:?}");
                }
            }
        }
        assert_eq!(command_word(Tok::Other, "move"), None);
        assert_eq!(command_word(Tok::Word, "moves"), None);
        assert_eq!(command_word(Tok::Word, "mov"), None);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(4096))]
        #[test]
        fn command_word_is_eq_ignore_ascii_case(w in "[a-zA-Z@`\\[\\]{}^_~ -]{3,5}|[mMtTfF][oOaArR][vVkKeE][eE]") {
            prop_assert_eq!(command_word(Tok::Word, &w), command_by_loop(&w));
        }

        /// Every number token the lexer can produce parses to the same `f64` as `str::parse`.
        /// The lexer marks a word simple exactly when the full identifier check accepts it.
        #[test]
        fn simple_words_are_the_identifiers(s in "[a-c_0-9/^²µμ ]{1,12}") {
            for t in Lexer::new(&s).filter(|t| t.tok == Tok::Word) {
                let word = &s[t.range()];
                prop_assert_eq!(t.simple, ident_problem(word).is_none(), "{:?}", word);
            }
        }

        #[test]
        fn number_is_str_parse(s in "[0-9]{1,18}(\\.[0-9]{0,18})?([eE][+-]?[0-9]{1,3})?|\\.[0-9]{1,18}") {
            prop_assert_eq!(number(&s, 0..s.len()).map(f64::to_bits), std_value(&s));
        }
    }
}
