//! The parser: tokens into the tape, by recursive descent on the grammar of
//! [`super`], emitting instructions directly and folding constants on the fly.

use std::f64::consts::PI;

use super::ParseError;
use super::lex::{Tok, TokKind};
use super::tape::{Bin, Func, Op, Tape, Val};

/// Names of the known functions, in the order used in error messages.
const FUNCTIONS: [&str; 7] = ["sin", "cos", "tan", "exp", "ln", "sqrt", "tanh"];

/// Maximum nesting depth (parentheses, unary signs, exponents) accepted by the parser.
/// Guards against stack overflow on hostile input.
pub(super) const MAX_DEPTH: usize = 128;

pub(super) struct Parser {
    pub(super) toks: Vec<Tok>,
    pub(super) pos: usize,
    pub(super) vars: Vec<String>,
    pub(super) var_slots: Vec<Option<usize>>,
    pub(super) tape: Tape,
    pub(super) depth: usize,
    pub(super) open_parens: usize,
}

pub(super) fn perr(column: usize, message: impl Into<String>) -> ParseError {
    ParseError {
        column,
        message: message.into(),
    }
}

impl Parser {
    pub(super) fn peek(&self) -> &Tok {
        &self.toks[self.pos]
    }

    fn bump(&mut self) {
        if !matches!(self.peek().kind, TokKind::End | TokKind::Bad(_)) {
            self.pos += 1;
        }
    }

    fn binary(&mut self, op: Bin, a: Val, b: Val) -> Val {
        if let (Val::C(_), Val::C(_)) = (a, b) {
            let mut t = Tape::default();
            t.emit_binary(op, a, b);
            if let Some(v) = t.fold() {
                return Val::C(v);
            }
        }
        Val::N(self.tape.emit_binary(op, a, b))
    }

    fn func(&mut self, f: Func, a: Val) -> Val {
        if let Val::C(_) = a {
            let mut t = Tape::default();
            t.emit_func(f, a);
            if let Some(v) = t.fold() {
                return Val::C(v);
            }
        }
        Val::N(self.tape.emit_func(f, a))
    }

    pub(super) fn parse_expr(&mut self) -> Result<Val, ParseError> {
        let mut lhs = self.parse_term()?;
        loop {
            let op = match self.peek().kind {
                TokKind::Plus => Bin::Add,
                TokKind::Minus => Bin::Sub,
                _ => return Ok(lhs),
            };
            self.bump();
            let rhs = self.parse_term()?;
            lhs = self.binary(op, lhs, rhs);
        }
    }

    fn parse_term(&mut self) -> Result<Val, ParseError> {
        let mut lhs = self.parse_unary()?;
        loop {
            let op = match self.peek().kind {
                TokKind::Star => Bin::Mul,
                TokKind::Slash => Bin::Div,
                _ => return Ok(lhs),
            };
            self.bump();
            let rhs = self.parse_unary()?;
            lhs = self.binary(op, lhs, rhs);
        }
    }

    // The recursive functions below keep their frames small (errors are built in
    // separate non-inlined functions), so the nesting limit costs little stack.

    fn parse_unary(&mut self) -> Result<Val, ParseError> {
        if self.depth >= MAX_DEPTH {
            return Err(self.too_deep_error());
        }
        self.depth += 1;
        let r = self.parse_unary_inner();
        self.depth -= 1;
        r
    }

    fn parse_unary_inner(&mut self) -> Result<Val, ParseError> {
        match self.peek().kind {
            TokKind::Minus => {
                self.bump();
                Ok(match self.parse_unary()? {
                    Val::C(c) => Val::C(-c),
                    Val::N(i) => Val::N(self.tape.push(Op::Neg(i))),
                })
            }
            TokKind::Plus => {
                self.bump();
                self.parse_unary()
            }
            _ => {
                let base = self.parse_primary()?;
                if self.peek().kind == TokKind::Caret {
                    self.bump();
                    let exponent = self.parse_unary()?;
                    Ok(self.binary(Bin::Pow, base, exponent))
                } else {
                    Ok(base)
                }
            }
        }
    }

    /// Parses `expr ')'` after an opening parenthesis at column `open_col`.
    fn parse_parenthesized(&mut self, open_col: usize) -> Result<Val, ParseError> {
        self.open_parens += 1;
        let v = self.parse_expr()?;
        if self.peek().kind != TokKind::RParen {
            return Err(self.close_error(open_col));
        }
        self.bump();
        self.open_parens -= 1;
        Ok(v)
    }

    fn parse_primary(&mut self) -> Result<Val, ParseError> {
        let col = self.peek().col;
        match self.peek().kind {
            TokKind::Num(v) => {
                self.bump();
                Ok(Val::C(v))
            }
            TokKind::Ident(_) => match self.parse_identifier()? {
                Ident::Value(v) => Ok(v),
                Ident::Call(f, paren_col) => {
                    let arg = self.parse_parenthesized(paren_col)?;
                    Ok(self.func(f, arg))
                }
            },
            TokKind::LParen => {
                self.bump();
                self.parse_parenthesized(col)
            }
            _ => Err(self.operand_error()),
        }
    }

    /// Consumes an identifier (and the `(` of a call): a variable, `pi`, or the start
    /// of a function call.
    #[inline(never)]
    fn parse_identifier(&mut self) -> Result<Ident, ParseError> {
        let tok = self.peek().clone();
        let TokKind::Ident(name) = tok.kind else {
            unreachable!("called on an identifier")
        };
        self.bump();
        let next = self.peek().clone();
        let call = next.kind == TokKind::LParen;
        if let (true, Some(f)) = (call, Func::from_name(&name)) {
            self.bump();
            return Ok(Ident::Call(f, next.col));
        }
        if let Some(index) = self.vars.iter().position(|v| *v == name) {
            let slot = match self.var_slots[index] {
                Some(slot) => slot,
                None => {
                    let slot = self.tape.push(Op::Var(index));
                    self.var_slots[index] = Some(slot);
                    slot
                }
            };
            return Ok(Ident::Value(Val::N(slot)));
        }
        if name == "pi" {
            return Ok(Ident::Value(Val::C(PI)));
        }
        if Func::from_name(&name).is_some() {
            return Err(perr(
                next.col,
                format!(
                    "expected '(' after function '{name}', found {}",
                    next.describe()
                ),
            ));
        }
        if call {
            return Err(perr(
                tok.col,
                format!(
                    "unknown function '{name}'; known functions: {}",
                    FUNCTIONS.join(", ")
                ),
            ));
        }
        let allowed = if self.vars.is_empty() {
            "none".to_string()
        } else {
            self.vars.join(", ")
        };
        Err(perr(
            tok.col,
            format!(
                "unknown identifier '{name}'; allowed variables: {allowed} (and the constant pi)"
            ),
        ))
    }

    /// Error for a token that cannot start an operand.
    #[cold]
    #[inline(never)]
    fn operand_error(&self) -> ParseError {
        let tok = self.peek();
        match &tok.kind {
            TokKind::RParen if self.open_parens == 0 => perr(tok.col, "unmatched ')'"),
            TokKind::RParen => perr(tok.col, "expected an operand before ')'"),
            TokKind::End => perr(tok.col, "expected an operand at end of input"),
            TokKind::Bad(msg) => perr(tok.col, msg.clone()),
            _ => perr(
                tok.col,
                format!("expected an operand, found {}", tok.describe()),
            ),
        }
    }

    /// Error for a missing `)` of the `(` at column `open_col`.
    #[cold]
    #[inline(never)]
    fn close_error(&self, open_col: usize) -> ParseError {
        let tok = self.peek();
        match &tok.kind {
            TokKind::End => perr(
                tok.col,
                format!("missing ')' to match the '(' in column {open_col}"),
            ),
            TokKind::Bad(msg) => perr(tok.col, msg.clone()),
            _ => perr(
                tok.col,
                format!("expected ')' or an operator, found {}", tok.describe()),
            ),
        }
    }

    #[cold]
    #[inline(never)]
    fn too_deep_error(&self) -> ParseError {
        perr(
            self.peek().col,
            format!("expression nested too deeply (more than {MAX_DEPTH} levels)"),
        )
    }
}

/// Result of reading an identifier.
pub(super) enum Ident {
    Value(Val),
    /// A call of the function; the `(` at the given column has been consumed.
    Call(Func, usize),
}
