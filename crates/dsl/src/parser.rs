//! Text → [`Group`]: the grammar of thesis §3.1.3 extended with keyword parameters, the `ID=name`
//! form (§3.2.6), `take`/`free` objects and the action-oriented `move object, destination` (§3.1.16).
//!
//! ```text
//! group     := statement (';' statement)* ';'?
//! statement := 'move' target (',' ident | param+)
//!            | 'take' target ident param*
//!            | 'free' target ident? param*
//! target    := ident | 'ID' '=' ident
//! ident     := name ('/' index)*            e.g. liha, liha/3, tube_1
//! param     := word ('=' | '+=' | '-=') ('+' | '-')? number unit?
//! ```

use gantry_units::suggest::did_you_mean;
use gantry_units::UnitSpec;

use crate::ast::{Command, Group, Ident, Op, Param, Span, Statement};
use crate::error::{ErrorKind, RequestError};
use crate::lexer::{tokens, Tok, Token};

/// Parses a request text into its statements. Does not look at any device.
pub fn parse(text: &str) -> Result<Group<'_>, RequestError> {
    let toks = tokens(text);
    if toks.is_empty() {
        return Err(RequestError::new(ErrorKind::Empty, 0..text.len(), text));
    }
    let mut p = Parser { text, toks, pos: 0 };
    let mut statements = Vec::with_capacity(2);
    loop {
        statements.push(p.statement()?);
        match p.peek() {
            None => break,
            Some(t) if t.tok == Tok::Semi => {
                p.pos += 1;
                if p.peek().is_none() {
                    break; // a trailing `;` is fine
                }
            }
            Some(t) => {
                return Err(p.err(
                    ErrorKind::Expected {
                        expected: "`;` or a parameter such as `x=100mm`",
                        found: format!("`{}`", &text[t.span()]),
                    },
                    t.span(),
                ))
            }
        }
    }
    Ok(Group { statements })
}

struct Parser<'a> {
    text: &'a str,
    toks: Vec<Token>,
    pos: usize,
}

impl<'a> Parser<'a> {
    fn peek(&self) -> Option<Token> {
        self.toks.get(self.pos).copied()
    }

    fn peek_at(&self, k: usize) -> Option<Token> {
        self.toks.get(self.pos + k).copied()
    }

    fn s(&self, t: Token) -> &'a str {
        &self.text[t.span()]
    }

    fn err(&self, kind: ErrorKind, span: Span) -> RequestError {
        RequestError::new(kind, span, self.text)
    }

    fn eof_span(&self) -> Span {
        self.text.len()..self.text.len()
    }

    fn found(&self, t: Option<Token>) -> (String, Span) {
        match t {
            Some(t) => (format!("`{}`", self.s(t)), t.span()),
            None => ("end of input".into(), self.eof_span()),
        }
    }

    fn statement(&mut self) -> Result<Statement<'a>, RequestError> {
        let Some(first) = self.peek() else {
            return Err(self.err(ErrorKind::EmptyStatement, self.eof_span()));
        };
        if first.tok == Tok::Semi {
            return Err(self.err(ErrorKind::EmptyStatement, first.span()));
        }
        let word = self.s(first);
        let is = |k: &str| first.tok == Tok::Word && word.eq_ignore_ascii_case(k);
        let command = if is("move") {
            Command::Move
        } else if is("take") {
            Command::Take
        } else if is("free") {
            Command::Free
        } else {
            {
                return Err(self.err(
                    ErrorKind::UnknownCommand {
                        found: word.to_owned(),
                        suggestion: did_you_mean(
                            &word.to_ascii_lowercase(),
                            ["move", "take", "free"],
                        )
                        .map(str::to_owned),
                    },
                    first.span(),
                ));
            }
        };
        self.pos += 1;
        let target = match self.peek() {
            Some(t) if t.tok == Tok::Word => self.target()?,
            Some(t) if t.tok != Tok::Semi => {
                let (found, span) = self.found(Some(t));
                return Err(self.err(
                    ErrorKind::Expected {
                        expected: "a device identifier such as `liha/1`",
                        found,
                    },
                    span,
                ));
            }
            _ => {
                return Err(self.err(
                    ErrorKind::MissingTarget {
                        command: word.to_ascii_lowercase(),
                    },
                    first.span(),
                ))
            }
        };
        let mut second = None;
        let mut transfer = false;
        match command {
            Command::Move => {
                if self.peek().is_some_and(|t| t.tok == Tok::Comma) {
                    self.pos += 1;
                    match self.peek() {
                        Some(t) if t.tok == Tok::Word => second = Some(self.ident()?),
                        t => {
                            let (found, span) = self.found(t);
                            return Err(self.err(
                                ErrorKind::Expected {
                                    expected: "a destination object after `,`",
                                    found,
                                },
                                span,
                            ));
                        }
                    }
                    transfer = true;
                }
            }
            Command::Take | Command::Free => {
                let is_ident = self.peek().is_some_and(|t| t.tok == Tok::Word)
                    && !self.peek_at(1).is_some_and(|t| is_op(t.tok));
                if is_ident {
                    second = Some(self.ident()?);
                } else if command == Command::Take {
                    let (found, span) = self.found(self.peek());
                    return Err(self.err(
                        ErrorKind::Expected {
                            expected: "the object to take, e.g. `take roma/1 plate_1`",
                            found,
                        },
                        span,
                    ));
                }
            }
        }
        let mut params = Vec::with_capacity(3);
        while let Some(t) = self.peek() {
            if t.tok != Tok::Word {
                break;
            }
            params.push(self.param()?);
        }
        let end = self.toks[self.pos.saturating_sub(1)].end;
        Ok(Statement {
            command,
            command_span: first.span(),
            target,
            second,
            transfer,
            params,
            span: first.start..end,
        })
    }

    fn target(&mut self) -> Result<Ident<'a>, RequestError> {
        let t = self.toks[self.pos];
        let id_form = matches!(self.s(t), "ID" | "id")
            && self.peek_at(1).is_some_and(|n| n.tok == Tok::Eq)
            && self.peek_at(2).is_some_and(|n| n.tok == Tok::Word);
        if id_form {
            self.pos += 2;
            let mut ident = self.ident()?;
            ident.span.start = t.start;
            return Ok(ident);
        }
        self.ident()
    }

    fn ident(&mut self) -> Result<Ident<'a>, RequestError> {
        let t = self.toks[self.pos];
        let s = self.s(t);
        let bad = |reason| {
            Err(self.err(
                ErrorKind::MalformedIdentifier {
                    found: s.to_owned(),
                    reason,
                },
                t.span(),
            ))
        };
        if s.contains(['^', '\u{b2}', '\u{b5}', '\u{3bc}']) {
            return bad("use letters, digits, `_` and `/` only");
        }
        if s.split('/').any(str::is_empty) {
            return bad("a `/` must stand between a name and an index, as in `liha/1`");
        }
        if !s.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_') {
            return bad("it must start with a letter");
        }
        // Glued junk such as `liha/1x` followed by `=`: the caller sees an operator next.
        self.pos += 1;
        Ok(Ident {
            name: s,
            span: t.span(),
        })
    }

    fn param(&mut self) -> Result<Param<'a>, RequestError> {
        let name_tok = self.toks[self.pos];
        self.pos += 1;
        let op = match self.peek() {
            Some(t) if t.tok == Tok::Eq => Op::Set,
            Some(t) if t.tok == Tok::PlusEq => Op::Add,
            Some(t) if t.tok == Tok::MinusEq => Op::Sub,
            t => {
                let (found, span) = self.found(t);
                return Err(self.err(
                    ErrorKind::Expected {
                        expected: "`=`, `+=` or `-=` after a parameter name",
                        found,
                    },
                    span,
                ));
            }
        };
        self.pos += 1;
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
            self.pos += 1;
        }
        let num = match self.peek() {
            Some(t) if t.tok == Tok::Number => t,
            t => {
                let (found, span) = self.found(t);
                return Err(self.err(
                    ErrorKind::Expected {
                        expected: "a number such as `100` or `-2.5`",
                        found,
                    },
                    span,
                ));
            }
        };
        self.pos += 1;
        let value_span = value_start.unwrap_or(num.start)..num.end;
        let text = self.s(num);
        let value = match text.parse::<f64>() {
            Ok(v) if v.is_finite() => sign * v,
            _ => {
                return Err(self.err(
                    ErrorKind::NumberOutOfRange {
                        text: self.text[value_span.clone()].to_owned(),
                    },
                    value_span,
                ))
            }
        };
        // A following word is a unit unless it is the next parameter's name (followed by an operator).
        let mut unit = None;
        if let Some(u) = self.peek().filter(|t| t.tok == Tok::Word) {
            if !self.peek_at(1).is_some_and(|t| is_op(t.tok)) {
                let us = self.s(u);
                match UnitSpec::parse(us) {
                    Some(spec) => unit = Some((spec, u.span())),
                    None => {
                        return Err(self.err(
                            ErrorKind::UnknownUnit {
                                found: us.to_owned(),
                            },
                            u.span(),
                        ))
                    }
                }
                self.pos += 1;
            }
        }
        let end = self.toks[self.pos - 1].end;
        Ok(Param {
            name: self.s(name_tok),
            name_span: name_tok.span(),
            op,
            value,
            value_span,
            unit,
            span: name_tok.start..end,
        })
    }
}

fn is_op(t: Tok) -> bool {
    matches!(t, Tok::Eq | Tok::PlusEq | Tok::MinusEq)
}
