//! Expressions in time (end motions and loads), compiled to a constant-folded
//! tape and evaluated in Taylor-mode arithmetic.
//!
//! A series is stored as its normalised Taylor coefficients: `u(τ) = Σ_k u_k τ^k`.
//! Every operation of the tape maps input series to an output series with the
//! recurrences used by Taylor integrators (Cauchy products, and the standard
//! recurrences for division, exp, ln, sqrt, sin/cos, tan, tanh and powers).
//! Nothing is computed by finite differences.
//!
//! Grammar (whitespace allowed between tokens):
//!
//! ```text
//! expr    := term (('+' | '-') term)*
//! term    := unary (('*' | '/') unary)*
//! unary   := ('-' | '+') unary | power
//! power   := primary ('^' unary)?          // right-associative, binds tighter than unary minus
//! primary := number | variable | 'pi' | func '(' expr ')' | '(' expr ')'
//! func    := sin | cos | tan | exp | ln | sqrt | tanh
//! number  := digits ['.' digits] [exponent] | '.' digits [exponent]
//! ```
//!
//! # Files
//! `lex.rs` splits the text into tokens, `parse.rs` parses them into the tape (folding
//! constants), `tape.rs` holds the instructions and runs them, `taylor.rs` the
//! recurrences each instruction runs. This file is the public face: [`Expr`],
//! [`TaylorWork`] and the errors.
//!
//! Written by hand because no crate does what the stepper needs of an expression: Taylor
//! coefficients of arbitrary order in one pass over a compiled tape, without allocating
//! (the buffers are the caller's [`TaylorWork`]), with parse errors that name their column
//! in a scene file. Expression crates evaluate values only, and automatic-differentiation
//! crates give first derivatives or allocate per evaluation.

mod lex;
mod parse;
mod tape;
mod taylor;
#[cfg(test)]
mod tests;

use lex::{TokKind, lex};
use parse::{Parser, perr};
use tape::{Input, Op, Tape, execute};

/// A syntax error; `column` is 1-based and counted in characters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{message} at column {column}")]
pub struct ParseError {
    pub column: usize,
    pub message: String,
}

/// An error while evaluating an expression (domain errors, overflow, bad buffers).
/// Holds no heap data, so returning it never allocates.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EvalError {
    #[error("ln of a non-positive value ({value})")]
    LnNonPositive { value: f64 },
    #[error("sqrt of a negative value ({value})")]
    SqrtNegative { value: f64 },
    #[error("sqrt of zero has no Taylor expansion beyond order 0 (infinite derivative)")]
    SqrtOfZero,
    #[error("division by zero in '/'")]
    DivisionByZero,
    #[error(
        "power of a non-positive base ({base}) with a non-integer exponent ({exponent}) in '^'"
    )]
    PowNonPositiveBase { base: f64, exponent: f64 },
    #[error("power with a non-constant exponent needs a positive base, got {base} in '^'")]
    PowVariableExponent { base: f64 },
    #[error("zero raised to a negative integer power ({exponent}) in '^'")]
    NegativePowerOfZero { exponent: i64 },
    #[error("non-finite value produced by {op}")]
    NonFinite { op: &'static str },
    #[error("the expression uses variable #{index} but only {given} variable series were given")]
    MissingVariable { index: usize, given: usize },
    #[error("the series of variable #{index} has {len} coefficients but {needed} are needed")]
    SeriesTooShort {
        index: usize,
        len: usize,
        needed: usize,
    },
    #[error("TaylorWork holds {capacity} terms but {needed} were requested")]
    WorkTooSmall { capacity: usize, needed: usize },
    #[error("TaylorWork was created for a different expression")]
    WorkMismatch,
}

/// A parsed expression, compiled to a constant-folded tape of series operations.
#[derive(Debug, Clone, PartialEq)]
pub struct Expr {
    source: String,
    vars: Vec<String>,
    tape: Tape,
    result: usize,
    /// Indices of the variables the tape reads, ascending.
    used_vars: Vec<usize>,
}

/// Preallocated buffers for [`Expr::taylor`]: one series per tape slot and per
/// auxiliary series (cosine of a sine, `1 ± t²` of tan/tanh, running squares of powers).
#[derive(Debug, Clone)]
pub struct TaylorWork {
    cap: usize,
    n_ops: usize,
    n_aux: usize,
    slots: Vec<f64>,
    aux: Vec<f64>,
}

impl TaylorWork {
    /// Maximum number of coefficients these buffers can compute.
    pub fn capacity(&self) -> usize {
        self.cap
    }
}

impl Expr {
    /// Parses `src`; `vars` lists the allowed variable names (e.g. `&["t"]`); variable
    /// `i` of [`Expr::taylor`] and [`Expr::eval`] is `vars[i]`. A variable named like
    /// a function or `pi` shadows it except in call position `name(`.
    /// Constant subexpressions are folded (evaluated exactly as at run time);
    /// a constant subexpression that fails (e.g. `ln(0)`) is kept, so the error is
    /// reported by evaluation.
    pub fn parse(src: &str, vars: &[&str]) -> Result<Expr, ParseError> {
        if src.trim().is_empty() {
            return Err(perr(1, "empty expression"));
        }
        let mut p = Parser {
            toks: lex(src),
            pos: 0,
            vars: vars.iter().map(|v| v.to_string()).collect(),
            var_slots: vec![None; vars.len()],
            tape: Tape::default(),
            depth: 0,
            open_parens: 0,
        };
        let v = p.parse_expr()?;
        let tok = p.peek();
        match &tok.kind {
            TokKind::End => {}
            TokKind::RParen => return Err(perr(tok.col, "unmatched ')'")),
            TokKind::Bad(msg) => return Err(perr(tok.col, msg.clone())),
            _ => {
                return Err(perr(
                    tok.col,
                    format!(
                        "expected an operator or end of input, found {}",
                        tok.describe()
                    ),
                ));
            }
        }
        let result = p.tape.slot(v);
        let mut used_vars: Vec<usize> = p
            .var_slots
            .iter()
            .enumerate()
            .filter_map(|(i, s)| s.map(|_| i))
            .collect();
        used_vars.sort_unstable();
        Ok(Expr {
            source: src.to_string(),
            vars: p.vars,
            tape: p.tape,
            result,
            used_vars,
        })
    }

    /// The source string the expression was parsed from.
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The allowed variable names given to [`Expr::parse`].
    pub fn variables(&self) -> &[String] {
        &self.vars
    }

    /// True when the expression does not depend on any variable (after folding).
    pub fn is_constant(&self) -> bool {
        self.used_vars.is_empty()
    }

    /// The folded value when the expression is a constant that evaluates without error.
    pub fn constant_value(&self) -> Option<f64> {
        match self.tape.ops.as_slice() {
            [Op::Const(c)] => Some(*c),
            _ => None,
        }
    }

    /// Buffers for Taylor evaluation with up to `max_terms` coefficients.
    pub fn work(&self, max_terms: usize) -> TaylorWork {
        TaylorWork {
            cap: max_terms,
            n_ops: self.tape.ops.len(),
            n_aux: self.tape.n_aux,
            slots: vec![0.0; self.tape.ops.len() * max_terms],
            aux: vec![0.0; self.tape.n_aux * max_terms],
        }
    }

    /// Taylor coefficients of the expression when variable `i` is the series `vars[i]`
    /// (coefficient `j` of variable `i` is `vars[i][j]`; each slice used must have at
    /// least `out.len()` entries). Writes `out.len()` coefficients. Does not allocate;
    /// bad inputs (missing or short series, too small or foreign `work`) are errors.
    pub fn taylor(
        &self,
        vars: &[&[f64]],
        out: &mut [f64],
        work: &mut TaylorWork,
    ) -> Result<(), EvalError> {
        let n = out.len();
        for &index in &self.used_vars {
            let Some(series) = vars.get(index) else {
                return Err(EvalError::MissingVariable {
                    index,
                    given: vars.len(),
                });
            };
            if series.len() < n {
                return Err(EvalError::SeriesTooShort {
                    index,
                    len: series.len(),
                    needed: n,
                });
            }
        }
        self.run(Input::Series(vars), out, work)
    }

    /// Convenience for a single time variable (variable 0): coefficients of
    /// `f(t0 + step·τ)` in τ, i.e. `out[j] = f^(j)(t0) step^j / j!`. Does not allocate.
    pub fn taylor_in_time(
        &self,
        t0: f64,
        step: f64,
        out: &mut [f64],
        work: &mut TaylorWork,
    ) -> Result<(), EvalError> {
        if let Some(&index) = self.used_vars.iter().find(|&&i| i > 0) {
            return Err(EvalError::MissingVariable { index, given: 1 });
        }
        self.run(Input::Time { t0, step }, out, work)
    }

    /// Plain value with variable `i` equal to `vars[i]` (allocates a small work area).
    pub fn eval(&self, vars: &[f64]) -> Result<f64, EvalError> {
        let series: Vec<&[f64]> = vars.iter().map(std::slice::from_ref).collect();
        let mut work = self.work(1);
        let mut out = [0.0];
        self.taylor(&series, &mut out, &mut work)?;
        Ok(out[0])
    }

    fn run(
        &self,
        input: Input<'_>,
        out: &mut [f64],
        work: &mut TaylorWork,
    ) -> Result<(), EvalError> {
        let n = out.len();
        if work.n_ops != self.tape.ops.len() || work.n_aux != self.tape.n_aux {
            return Err(EvalError::WorkMismatch);
        }
        if n > work.cap {
            return Err(EvalError::WorkTooSmall {
                capacity: work.cap,
                needed: n,
            });
        }
        if n == 0 {
            return Ok(());
        }
        let cap = work.cap;
        execute(
            &self.tape.ops,
            input,
            n,
            cap,
            &mut work.slots,
            &mut work.aux,
        )?;
        out.copy_from_slice(&work.slots[self.result * cap..self.result * cap + n]);
        Ok(())
    }
}
