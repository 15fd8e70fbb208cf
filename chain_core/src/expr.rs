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

use std::f64::consts::PI;

/// Names of the known functions, in the order used in error messages.
const FUNCTIONS: [&str; 7] = ["sin", "cos", "tan", "exp", "ln", "sqrt", "tanh"];

/// Maximum nesting depth (parentheses, unary signs, exponents) accepted by the parser.
/// Guards against stack overflow on hostile input.
const MAX_DEPTH: usize = 256;

/// Constant exponents that are integers of at most this magnitude use binary powering.
const MAX_INT_EXPONENT: f64 = 9_007_199_254_740_992.0; // 2^53

// ---------------------------------------------------------------------------
// Errors
// ---------------------------------------------------------------------------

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

// ---------------------------------------------------------------------------
// Tape
// ---------------------------------------------------------------------------

/// One tape instruction. Instruction `i` writes slot `i`; operands are earlier slots.
/// `aux` indexes an auxiliary series buffer owned by the instruction.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Op {
    Const(f64),
    Var(usize),
    Neg(usize),
    Add(usize, usize),
    Sub(usize, usize),
    Mul(usize, usize),
    Div(usize, usize),
    /// `a + c`
    AddC(usize, f64),
    /// `c - a`
    RSubC(f64, usize),
    /// `a * c`
    MulC(usize, f64),
    /// `a / c`
    DivC(usize, f64),
    /// `c / a`
    CDiv(f64, usize),
    /// `a^n`, n a constant integer.
    PowI { base: usize, exp: i64, aux: usize },
    /// `a^p`, p a constant non-integer.
    PowR { base: usize, exp: f64 },
    /// `ln a` as the first step of `a^v = exp(v ln a)` (reports power errors).
    PowLn(usize),
    /// `exp a` as the last step of `a^v = exp(v ln a)`.
    PowExp(usize),
    Exp(usize),
    Ln(usize),
    Sqrt(usize),
    Sin { arg: usize, aux: usize },
    Cos { arg: usize, aux: usize },
    Tan { arg: usize, aux: usize },
    Tanh { arg: usize, aux: usize },
}

impl Op {
    /// Name of the function or operator, for error messages.
    fn name(&self) -> &'static str {
        match self {
            Op::Const(_) => "a constant",
            Op::Var(_) => "a variable",
            Op::Neg(_) => "unary '-'",
            Op::Add(..) | Op::AddC(..) => "'+'",
            Op::Sub(..) | Op::RSubC(..) => "'-'",
            Op::Mul(..) | Op::MulC(..) => "'*'",
            Op::Div(..) | Op::DivC(..) | Op::CDiv(..) => "'/'",
            Op::PowI { .. } | Op::PowR { .. } | Op::PowLn(_) | Op::PowExp(_) => "'^'",
            Op::Exp(_) => "exp",
            Op::Ln(_) => "ln",
            Op::Sqrt(_) => "sqrt",
            Op::Sin { .. } => "sin",
            Op::Cos { .. } => "cos",
            Op::Tan { .. } => "tan",
            Op::Tanh { .. } => "tanh",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Bin {
    Add,
    Sub,
    Mul,
    Div,
    Pow,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Func {
    Sin,
    Cos,
    Tan,
    Exp,
    Ln,
    Sqrt,
    Tanh,
}

impl Func {
    fn from_name(name: &str) -> Option<Func> {
        Some(match name {
            "sin" => Func::Sin,
            "cos" => Func::Cos,
            "tan" => Func::Tan,
            "exp" => Func::Exp,
            "ln" => Func::Ln,
            "sqrt" => Func::Sqrt,
            "tanh" => Func::Tanh,
            _ => return None,
        })
    }
}

/// A value during compilation: a folded constant or a tape slot.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Val {
    C(f64),
    N(usize),
}

/// Where variable series come from during execution.
#[derive(Clone, Copy)]
enum Input<'a> {
    /// Variable `i` is the series `vars[i]`.
    Series(&'a [&'a [f64]]),
    /// The single variable is `t0 + step·τ`.
    Time { t0: f64, step: f64 },
}

#[derive(Debug, Clone, Default, PartialEq)]
struct Tape {
    ops: Vec<Op>,
    n_aux: usize,
}

impl Tape {
    fn push(&mut self, op: Op) -> usize {
        self.ops.push(op);
        self.ops.len() - 1
    }

    fn new_aux(&mut self) -> usize {
        self.n_aux += 1;
        self.n_aux - 1
    }

    fn slot(&mut self, v: Val) -> usize {
        match v {
            Val::N(i) => i,
            Val::C(c) => self.push(Op::Const(c)),
        }
    }

    /// Emits `a op b`, using the constant-operand forms where one side is constant.
    fn emit_binary(&mut self, op: Bin, a: Val, b: Val) -> usize {
        use Val::{C, N};
        match (op, a, b) {
            (Bin::Add, N(x), C(c)) | (Bin::Add, C(c), N(x)) => self.push(Op::AddC(x, c)),
            // x - c == x + (-c) exactly in IEEE arithmetic.
            (Bin::Sub, N(x), C(c)) => self.push(Op::AddC(x, -c)),
            (Bin::Sub, C(c), N(x)) => self.push(Op::RSubC(c, x)),
            (Bin::Mul, N(x), C(c)) | (Bin::Mul, C(c), N(x)) => self.push(Op::MulC(x, c)),
            (Bin::Div, N(x), C(c)) => self.push(Op::DivC(x, c)),
            (Bin::Div, C(c), N(x)) => self.push(Op::CDiv(c, x)),
            (Bin::Pow, _, C(p)) => {
                let base = self.slot(a);
                if p.fract() == 0.0 && p.abs() <= MAX_INT_EXPONENT {
                    let aux = self.new_aux();
                    self.push(Op::PowI {
                        base,
                        exp: p as i64,
                        aux,
                    })
                } else {
                    self.push(Op::PowR { base, exp: p })
                }
            }
            (Bin::Pow, C(c), N(y)) if c > 0.0 => {
                // c^v = exp(v ln c)
                let m = self.push(Op::MulC(y, c.ln()));
                self.push(Op::PowExp(m))
            }
            (Bin::Pow, _, _) => {
                // u^v = exp(v ln u)
                let x = self.slot(a);
                let y = self.slot(b);
                let l = self.push(Op::PowLn(x));
                let m = self.push(Op::Mul(l, y));
                self.push(Op::PowExp(m))
            }
            (_, _, _) => {
                let x = self.slot(a);
                let y = self.slot(b);
                self.push(match op {
                    Bin::Add => Op::Add(x, y),
                    Bin::Sub => Op::Sub(x, y),
                    Bin::Mul => Op::Mul(x, y),
                    Bin::Div => Op::Div(x, y),
                    Bin::Pow => unreachable!("handled above"),
                })
            }
        }
    }

    /// Emits `f(a)`.
    fn emit_func(&mut self, f: Func, a: Val) -> usize {
        let arg = self.slot(a);
        let op = match f {
            Func::Exp => Op::Exp(arg),
            Func::Ln => Op::Ln(arg),
            Func::Sqrt => Op::Sqrt(arg),
            Func::Sin => Op::Sin {
                arg,
                aux: self.new_aux(),
            },
            Func::Cos => Op::Cos {
                arg,
                aux: self.new_aux(),
            },
            Func::Tan => Op::Tan {
                arg,
                aux: self.new_aux(),
            },
            Func::Tanh => Op::Tanh {
                arg,
                aux: self.new_aux(),
            },
        };
        self.push(op)
    }

    /// Value of the last instruction of a variable-free tape, evaluated exactly as
    /// the runtime does at order 0; `None` if it fails or is not finite.
    fn fold(&self) -> Option<f64> {
        let mut slots = vec![0.0; self.ops.len()];
        let mut aux = vec![0.0; self.n_aux];
        let input = Input::Time { t0: 0.0, step: 0.0 };
        execute(&self.ops, input, 1, 1, &mut slots, &mut aux).ok()?;
        slots.last().copied()
    }
}

/// Runs the tape for `n` coefficients. Slot `i` is `slots[i*cap .. i*cap+n]`,
/// auxiliary buffer `k` is `aux[k*cap .. k*cap+n]`. Requires `1 <= n <= cap`
/// and valid variable inputs. Does not allocate.
fn execute(
    ops: &[Op],
    input: Input<'_>,
    n: usize,
    cap: usize,
    slots: &mut [f64],
    aux: &mut [f64],
) -> Result<(), EvalError> {
    for (i, op) in ops.iter().enumerate() {
        let (done, rest) = slots.split_at_mut(i * cap);
        let w = &mut rest[..n];
        let s = |j: usize| &done[j * cap..j * cap + n];
        match *op {
            Op::Const(c) => {
                w.fill(0.0);
                w[0] = c;
            }
            Op::Var(index) => match input {
                Input::Series(vars) => w.copy_from_slice(&vars[index][..n]),
                Input::Time { t0, step } => {
                    w.fill(0.0);
                    w[0] = t0;
                    if n > 1 {
                        w[1] = step;
                    }
                }
            },
            Op::Neg(a) => {
                for (wk, ak) in w.iter_mut().zip(s(a)) {
                    *wk = -ak;
                }
            }
            Op::Add(a, b) => {
                for ((wk, ak), bk) in w.iter_mut().zip(s(a)).zip(s(b)) {
                    *wk = ak + bk;
                }
            }
            Op::Sub(a, b) => {
                for ((wk, ak), bk) in w.iter_mut().zip(s(a)).zip(s(b)) {
                    *wk = ak - bk;
                }
            }
            Op::Mul(a, b) => cauchy(s(a), s(b), w),
            Op::Div(a, b) => {
                if s(b)[0] == 0.0 {
                    return Err(EvalError::DivisionByZero);
                }
                div(s(a), s(b), w);
            }
            Op::AddC(a, c) => {
                w.copy_from_slice(s(a));
                w[0] += c;
            }
            Op::RSubC(c, a) => {
                for (wk, ak) in w.iter_mut().zip(s(a)) {
                    *wk = -ak;
                }
                w[0] = c - s(a)[0];
            }
            Op::MulC(a, c) => {
                for (wk, ak) in w.iter_mut().zip(s(a)) {
                    *wk = ak * c;
                }
            }
            Op::DivC(a, c) => {
                if c == 0.0 {
                    return Err(EvalError::DivisionByZero);
                }
                for (wk, ak) in w.iter_mut().zip(s(a)) {
                    *wk = ak / c;
                }
            }
            Op::CDiv(c, a) => {
                if s(a)[0] == 0.0 {
                    return Err(EvalError::DivisionByZero);
                }
                scaled_reciprocal(c, s(a), w);
            }
            Op::PowI { base, exp, aux: k } => {
                let u = s(base);
                let sq = &mut aux[k * cap..k * cap + n];
                if exp < 0 {
                    if u[0] == 0.0 {
                        return Err(EvalError::NegativePowerOfZero { exponent: exp });
                    }
                    scaled_reciprocal(1.0, u, sq);
                } else {
                    sq.copy_from_slice(u);
                }
                pow_int_in_place(sq, exp.unsigned_abs(), w);
            }
            Op::PowR { base, exp } => {
                let u = s(base);
                if u[0] < 0.0 || (u[0] == 0.0 && (n > 1 || exp < 0.0)) {
                    return Err(EvalError::PowNonPositiveBase {
                        base: u[0],
                        exponent: exp,
                    });
                }
                if u[0] == 0.0 {
                    w[0] = 0.0; // 0^p with p > 0, order 0 only
                } else {
                    pow_real(u, exp, w);
                }
            }
            Op::PowLn(a) => {
                let u = s(a);
                if u[0] <= 0.0 {
                    return Err(EvalError::PowVariableExponent { base: u[0] });
                }
                ln(u, w);
            }
            Op::Exp(a) | Op::PowExp(a) => exp(s(a), w),
            Op::Ln(a) => {
                let u = s(a);
                if u[0] <= 0.0 {
                    return Err(EvalError::LnNonPositive { value: u[0] });
                }
                ln(u, w);
            }
            Op::Sqrt(a) => {
                let u = s(a);
                if u[0] < 0.0 {
                    return Err(EvalError::SqrtNegative { value: u[0] });
                }
                if u[0] == 0.0 {
                    if n > 1 {
                        return Err(EvalError::SqrtOfZero);
                    }
                    w[0] = 0.0;
                } else {
                    sqrt(u, w);
                }
            }
            Op::Sin { arg, aux: k } => sin_cos(s(arg), w, &mut aux[k * cap..k * cap + n]),
            Op::Cos { arg, aux: k } => sin_cos(s(arg), &mut aux[k * cap..k * cap + n], w),
            Op::Tan { arg, aux: k } => tan(s(arg), w, &mut aux[k * cap..k * cap + n]),
            Op::Tanh { arg, aux: k } => tanh(s(arg), w, &mut aux[k * cap..k * cap + n]),
        }
        if w.iter().any(|x| !x.is_finite()) {
            return Err(EvalError::NonFinite { op: op.name() });
        }
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// Recurrences. All take input series of at least `w.len()` coefficients and
// write `w.len()` output coefficients. Domain checks are done by the caller.
// ---------------------------------------------------------------------------

/// `Σ_{j} a_j b_{m-1-j}` for slices of equal length `m` (a reversed dot product).
fn dot_rev(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b.iter().rev()).map(|(x, y)| x * y).sum()
}

/// `Σ_{j=1}^{k} j u_j v_{k-j}`, the weighted convolution of the derivative recurrences.
fn weighted(u: &[f64], v: &[f64], k: usize) -> f64 {
    (1..=k).map(|j| j as f64 * u[j] * v[k - j]).sum()
}

/// Cauchy product `w = u·v`: `w_k = Σ_{j=0}^{k} u_j v_{k-j}`.
fn cauchy(u: &[f64], v: &[f64], w: &mut [f64]) {
    for k in 0..w.len() {
        w[k] = dot_rev(&u[..=k], &v[..=k]);
    }
}

/// In-place Cauchy product `a ← a·b`: `a_k ← Σ_{j=0}^{k} a_j b_{k-j}`, for k descending
/// (so the a_j, j ≤ k, read are still the old ones).
fn cauchy_in_place(a: &mut [f64], b: &[f64]) {
    for k in (0..a.len()).rev() {
        a[k] = dot_rev(&a[..=k], &b[..=k]);
    }
}

/// In-place square `a ← a²`: `a_k ← Σ_{j=0}^{k} a_j a_{k-j}`, for k descending.
fn square_in_place(a: &mut [f64]) {
    for k in (0..a.len()).rev() {
        let (lo, _) = a.split_at(k + 1);
        a[k] = dot_rev(lo, lo);
    }
}

/// Quotient `w = u/v`: `w_k = (u_k − Σ_{j=1}^{k} v_j w_{k-j}) / v_0`. Requires `v_0 ≠ 0`.
fn div(u: &[f64], v: &[f64], w: &mut [f64]) {
    for k in 0..w.len() {
        w[k] = (u[k] - dot_rev(&v[1..=k], &w[..k])) / v[0];
    }
}

/// Scaled reciprocal `w = c/v`: `w_0 = c/v_0`, `w_k = −(Σ_{j=1}^{k} v_j w_{k-j}) / v_0`.
/// Requires `v_0 ≠ 0`.
fn scaled_reciprocal(c: f64, v: &[f64], w: &mut [f64]) {
    w[0] = c / v[0];
    for k in 1..w.len() {
        w[k] = -dot_rev(&v[1..=k], &w[..k]) / v[0];
    }
}

/// Integer power `w = b^m` by binary powering with truncated Cauchy products
/// (valid for any `b_0`, including 0). `b` is used as the running square and is
/// overwritten.
fn pow_int_in_place(b: &mut [f64], mut m: u64, w: &mut [f64]) {
    w.fill(0.0);
    w[0] = 1.0;
    loop {
        if m & 1 == 1 {
            cauchy_in_place(w, b);
        }
        m >>= 1;
        if m == 0 {
            break;
        }
        square_in_place(b);
    }
}

/// Real power `w = u^p` (from `u w' = p u' w`):
/// `w_0 = u_0^p`, `w_k = (1/(k u_0)) Σ_{j=0}^{k-1} (p(k−j) − j) u_{k-j} w_j`.
/// Requires `u_0 > 0`.
fn pow_real(u: &[f64], p: f64, w: &mut [f64]) {
    w[0] = u[0].powf(p);
    for k in 1..w.len() {
        let sum: f64 = (0..k)
            .map(|j| (p * (k - j) as f64 - j as f64) * u[k - j] * w[j])
            .sum();
        w[k] = sum / (k as f64 * u[0]);
    }
}

/// Exponential `w = e^u` (from `w' = u' w`):
/// `w_0 = e^{u_0}`, `w_k = (1/k) Σ_{j=1}^{k} j u_j w_{k-j}`.
fn exp(u: &[f64], w: &mut [f64]) {
    w[0] = u[0].exp();
    for k in 1..w.len() {
        w[k] = weighted(u, w, k) / k as f64;
    }
}

/// Logarithm `w = ln u` (from `u w' = u'`):
/// `w_0 = ln u_0`, `w_k = (u_k − (1/k) Σ_{j=1}^{k-1} j w_j u_{k-j}) / u_0`. Requires `u_0 > 0`.
fn ln(u: &[f64], w: &mut [f64]) {
    w[0] = u[0].ln();
    for k in 1..w.len() {
        let sum: f64 = (1..k).map(|j| j as f64 * w[j] * u[k - j]).sum();
        w[k] = (u[k] - sum / k as f64) / u[0];
    }
}

/// Square root `w = √u` (from `w² = u`):
/// `w_0 = √u_0`, `w_k = (u_k − Σ_{j=1}^{k-1} w_j w_{k-j}) / (2 w_0)`. Requires `u_0 > 0`.
fn sqrt(u: &[f64], w: &mut [f64]) {
    w[0] = u[0].sqrt();
    for k in 1..w.len() {
        w[k] = (u[k] - dot_rev(&w[1..k], &w[1..k])) / (2.0 * w[0]);
    }
}

/// Sine and cosine together (from `s' = u' c`, `c' = −u' s`):
/// `s_0 = sin u_0`, `c_0 = cos u_0`,
/// `s_k = (1/k) Σ_{j=1}^{k} j u_j c_{k-j}`, `c_k = −(1/k) Σ_{j=1}^{k} j u_j s_{k-j}`.
fn sin_cos(u: &[f64], s: &mut [f64], c: &mut [f64]) {
    (s[0], c[0]) = u[0].sin_cos();
    for k in 1..s.len() {
        s[k] = weighted(u, c, k) / k as f64;
        c[k] = -weighted(u, s, k) / k as f64;
    }
}

/// Tangent `t = tan u` with `v = 1 + t²` (from `t' = v u'`):
/// `t_0 = tan u_0`, `v_0 = 1 + t_0²`, `t_k = (1/k) Σ_{j=1}^{k} j u_j v_{k-j}`,
/// `v_k = Σ_{j=0}^{k} t_j t_{k-j}` (k ≥ 1).
fn tan(u: &[f64], t: &mut [f64], v: &mut [f64]) {
    t[0] = u[0].tan();
    v[0] = 1.0 + t[0] * t[0];
    for k in 1..t.len() {
        t[k] = weighted(u, v, k) / k as f64;
        v[k] = dot_rev(&t[..=k], &t[..=k]);
    }
}

/// Hyperbolic tangent `t = tanh u` with `v = 1 − t²` (from `t' = v u'`):
/// `t_0 = tanh u_0`, `v_0 = 1 − t_0²`, `t_k = (1/k) Σ_{j=1}^{k} j u_j v_{k-j}`,
/// `v_k = −Σ_{j=0}^{k} t_j t_{k-j}` (k ≥ 1).
fn tanh(u: &[f64], t: &mut [f64], v: &mut [f64]) {
    t[0] = u[0].tanh();
    v[0] = 1.0 - t[0] * t[0];
    for k in 1..t.len() {
        t[k] = weighted(u, v, k) / k as f64;
        v[k] = -dot_rev(&t[..=k], &t[..=k]);
    }
}

// ---------------------------------------------------------------------------
// Lexer
// ---------------------------------------------------------------------------

#[derive(Debug, Clone, PartialEq)]
enum TokKind {
    Num(f64),
    Ident(String),
    Plus,
    Minus,
    Star,
    Slash,
    Caret,
    LParen,
    RParen,
    End,
    /// A lexical error; always the last token.
    Bad(String),
}

#[derive(Debug, Clone, PartialEq)]
struct Tok {
    kind: TokKind,
    /// 1-based column in characters.
    col: usize,
    text: String,
}

impl Tok {
    fn describe(&self) -> String {
        match self.kind {
            TokKind::Num(_) => format!("number '{}'", self.text),
            TokKind::Ident(_) => format!("identifier '{}'", self.text),
            TokKind::End => "end of input".to_string(),
            _ => format!("'{}'", self.text),
        }
    }
}

/// Splits `src` into tokens; the list ends with `End` or with a `Bad` token at the
/// first lexical error.
fn lex(src: &str) -> Vec<Tok> {
    let chars: Vec<char> = src.chars().collect();
    let len = chars.len();
    let text = |a: usize, b: usize| chars[a..b].iter().collect::<String>();
    let mut toks = Vec::new();
    let mut i = 0;
    while i < len {
        let c = chars[i];
        let col = i + 1;
        if c.is_whitespace() {
            i += 1;
            continue;
        }
        let single = match c {
            '+' => Some(TokKind::Plus),
            '-' => Some(TokKind::Minus),
            '*' => Some(TokKind::Star),
            '/' => Some(TokKind::Slash),
            '^' => Some(TokKind::Caret),
            '(' => Some(TokKind::LParen),
            ')' => Some(TokKind::RParen),
            _ => None,
        };
        if let Some(kind) = single {
            toks.push(Tok {
                kind,
                col,
                text: c.to_string(),
            });
            i += 1;
            continue;
        }
        let bad = |msg: String| Tok {
            kind: TokKind::Bad(msg),
            col,
            text: String::new(),
        };
        if c.is_ascii_digit() || c == '.' {
            let start = i;
            while i < len && chars[i].is_ascii_digit() {
                i += 1;
            }
            let mut digits = i - start;
            if i < len && chars[i] == '.' {
                i += 1;
                let frac = i;
                while i < len && chars[i].is_ascii_digit() {
                    i += 1;
                }
                digits += i - frac;
            }
            if digits == 0 {
                toks.push(bad("malformed number '.'".to_string()));
                return toks;
            }
            if i < len && (chars[i] == 'e' || chars[i] == 'E') {
                let mut j = i + 1;
                if j < len && (chars[j] == '+' || chars[j] == '-') {
                    j += 1;
                }
                if j < len && chars[j].is_ascii_digit() {
                    while j < len && chars[j].is_ascii_digit() {
                        j += 1;
                    }
                    i = j;
                } else {
                    let t = text(start, j);
                    toks.push(bad(format!(
                        "malformed number '{t}': the exponent needs digits"
                    )));
                    return toks;
                }
            }
            let t = text(start, i);
            match t.parse::<f64>() {
                Ok(v) if v.is_finite() => toks.push(Tok {
                    kind: TokKind::Num(v),
                    col,
                    text: t,
                }),
                Ok(_) => {
                    toks.push(bad(format!("number '{t}' is out of range")));
                    return toks;
                }
                Err(_) => {
                    toks.push(bad(format!("malformed number '{t}'")));
                    return toks;
                }
            }
            continue;
        }
        if c.is_ascii_alphabetic() || c == '_' {
            let start = i;
            while i < len && (chars[i].is_ascii_alphanumeric() || chars[i] == '_') {
                i += 1;
            }
            let t = text(start, i);
            toks.push(Tok {
                kind: TokKind::Ident(t.clone()),
                col,
                text: t,
            });
            continue;
        }
        toks.push(bad(format!("unexpected character {c:?}")));
        return toks;
    }
    toks.push(Tok {
        kind: TokKind::End,
        col: len + 1,
        text: String::new(),
    });
    toks
}

// ---------------------------------------------------------------------------
// Parser (emits the tape directly, folding constants on the fly)
// ---------------------------------------------------------------------------

struct Parser {
    toks: Vec<Tok>,
    pos: usize,
    vars: Vec<String>,
    var_slots: Vec<Option<usize>>,
    tape: Tape,
    depth: usize,
    open_parens: usize,
}

fn perr(column: usize, message: impl Into<String>) -> ParseError {
    ParseError {
        column,
        message: message.into(),
    }
}

impl Parser {
    fn peek(&self) -> &Tok {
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

    fn parse_expr(&mut self) -> Result<Val, ParseError> {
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

    fn parse_unary(&mut self) -> Result<Val, ParseError> {
        if self.depth >= MAX_DEPTH {
            return Err(perr(
                self.peek().col,
                format!("expression nested too deeply (more than {MAX_DEPTH} levels)"),
            ));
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
        let tok = self.peek();
        match &tok.kind {
            TokKind::RParen => {}
            TokKind::End => {
                return Err(perr(
                    tok.col,
                    format!("missing ')' to match the '(' in column {open_col}"),
                ));
            }
            TokKind::Bad(msg) => return Err(perr(tok.col, msg.clone())),
            _ => {
                return Err(perr(
                    tok.col,
                    format!("expected ')' or an operator, found {}", tok.describe()),
                ));
            }
        }
        self.bump();
        self.open_parens -= 1;
        Ok(v)
    }

    fn parse_primary(&mut self) -> Result<Val, ParseError> {
        let tok = self.peek().clone();
        match tok.kind {
            TokKind::Num(v) => {
                self.bump();
                Ok(Val::C(v))
            }
            TokKind::Ident(name) => {
                self.bump();
                let next = self.peek().clone();
                let call = next.kind == TokKind::LParen;
                if let (true, Some(f)) = (call, Func::from_name(&name)) {
                    self.bump();
                    let arg = self.parse_parenthesized(next.col)?;
                    return Ok(self.func(f, arg));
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
                    return Ok(Val::N(slot));
                }
                if name == "pi" {
                    return Ok(Val::C(PI));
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
            TokKind::LParen => {
                self.bump();
                self.parse_parenthesized(tok.col)
            }
            TokKind::RParen if self.open_parens == 0 => Err(perr(tok.col, "unmatched ')'")),
            TokKind::RParen => Err(perr(tok.col, "expected an operand before ')'")),
            TokKind::End => Err(perr(tok.col, "expected an operand at end of input")),
            TokKind::Bad(msg) => Err(perr(tok.col, msg)),
            _ => Err(perr(
                tok.col,
                format!("expected an operand, found {}", tok.describe()),
            )),
        }
    }
}

// ---------------------------------------------------------------------------
// Public API
// ---------------------------------------------------------------------------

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

    fn run(&self, input: Input<'_>, out: &mut [f64], work: &mut TaylorWork) -> Result<(), EvalError> {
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
        execute(&self.tape.ops, input, n, cap, &mut work.slots, &mut work.aux)?;
        out.copy_from_slice(&work.slots[self.result * cap..self.result * cap + n]);
        Ok(())
    }
}
