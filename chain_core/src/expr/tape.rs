//! The tape: the instructions an expression compiles to, one series per slot, and their
//! execution in Taylor-mode arithmetic ([`super::taylor`]'s recurrences).

use super::EvalError;
use super::taylor::{
    cauchy, div, exp, ln, pow_int_in_place, pow_real, scaled_reciprocal, sin_cos, sqrt, tan, tanh,
};

/// Constant exponents that are integers of at most this magnitude use binary powering.
const MAX_INT_EXPONENT: f64 = 9_007_199_254_740_992.0; // 2^53

/// One tape instruction. Instruction `i` writes slot `i`; operands are earlier slots.
/// `aux` indexes an auxiliary series buffer owned by the instruction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Op {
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
    PowI {
        base: usize,
        exp: i64,
        aux: usize,
    },
    /// `a^p`, p a constant non-integer.
    PowR {
        base: usize,
        exp: f64,
    },
    /// `ln a` as the first step of `a^v = exp(v ln a)` (reports power errors).
    PowLn(usize),
    /// `exp a` as the last step of `a^v = exp(v ln a)`.
    PowExp(usize),
    Exp(usize),
    Ln(usize),
    Sqrt(usize),
    Sin {
        arg: usize,
        aux: usize,
    },
    Cos {
        arg: usize,
        aux: usize,
    },
    Tan {
        arg: usize,
        aux: usize,
    },
    Tanh {
        arg: usize,
        aux: usize,
    },
}

impl Op {
    /// Name of the function or operator, for error messages.
    pub(super) fn name(&self) -> &'static str {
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
pub(super) enum Bin {
    Add,
    Sub,
    Mul,
    Div,
    Pow,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Func {
    Sin,
    Cos,
    Tan,
    Exp,
    Ln,
    Sqrt,
    Tanh,
}

impl Func {
    pub(super) fn from_name(name: &str) -> Option<Func> {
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
pub(super) enum Val {
    C(f64),
    N(usize),
}

/// Where variable series come from during execution.
#[derive(Clone, Copy)]
pub(super) enum Input<'a> {
    /// Variable `i` is the series `vars[i]`.
    Series(&'a [&'a [f64]]),
    /// The single variable is `t0 + step·τ`.
    Time { t0: f64, step: f64 },
}

#[derive(Debug, Clone, Default, PartialEq)]
pub(super) struct Tape {
    pub(super) ops: Vec<Op>,
    pub(super) n_aux: usize,
}

impl Tape {
    pub(super) fn push(&mut self, op: Op) -> usize {
        self.ops.push(op);
        self.ops.len() - 1
    }

    pub(super) fn new_aux(&mut self) -> usize {
        self.n_aux += 1;
        self.n_aux - 1
    }

    pub(super) fn slot(&mut self, v: Val) -> usize {
        match v {
            Val::N(i) => i,
            Val::C(c) => self.push(Op::Const(c)),
        }
    }

    /// Emits `a op b`, using the constant-operand forms where one side is constant.
    pub(super) fn emit_binary(&mut self, op: Bin, a: Val, b: Val) -> usize {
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
    pub(super) fn emit_func(&mut self, f: Func, a: Val) -> usize {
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
    pub(super) fn fold(&self) -> Option<f64> {
        let mut slots = vec![0.0; self.ops.len()];
        let mut aux = vec![0.0; self.n_aux];
        let input = Input::Time { t0: 0.0, step: 0.0 };
        execute(&self.ops, input, 1, 1, &mut slots, &mut aux).ok()?;
        slots.last().copied()
    }
}

/// Runs the tape for `n` coefficients. Slot `i` is `slots[i*cap .. i*cap+n]`,
/// auxiliary buffer `k` is `aux[k*cap .. k*cap+n]`. Requires `1 <= n <= cap`
/// and valid variable inputs. Does not allocate. One match over the instructions, each
/// arm the instruction's recurrence ([`super::taylor`]) or its named step below.
pub(super) fn execute(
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
            Op::Const(c) => constant(c, w),
            Op::Var(index) => variable(index, input, w),
            Op::Neg(x) => map(s(x), w, |u| -u),
            Op::Add(x, y) => zip(s(x), s(y), w, |u, v| u + v),
            Op::Sub(x, y) => zip(s(x), s(y), w, |u, v| u - v),
            Op::Mul(x, y) => cauchy(s(x), s(y), w),
            Op::Div(x, y) => nonzero(s(y)[0]).map(|_| div(s(x), s(y), w))?,
            Op::AddC(x, c) => {
                w.copy_from_slice(s(x));
                w[0] += c;
            }
            Op::RSubC(c, x) => {
                map(s(x), w, |u| -u);
                w[0] = c - s(x)[0];
            }
            Op::MulC(x, c) => map(s(x), w, |u| u * c),
            Op::DivC(x, c) => nonzero(c).map(|_| map(s(x), w, |u| u / c))?,
            Op::CDiv(c, x) => nonzero(s(x)[0]).map(|_| scaled_reciprocal(c, s(x), w))?,
            Op::PowI { base, exp, aux: k } => {
                pow_int(s(base), exp, &mut aux[k * cap..k * cap + n], w)?
            }
            Op::PowR { base, exp } => pow_constant(s(base), exp, w)?,
            Op::PowLn(x) => pow_ln(s(x), w)?,
            Op::Exp(x) | Op::PowExp(x) => exp(s(x), w),
            Op::Ln(x) => natural_log(s(x), w)?,
            Op::Sqrt(x) => square_root(s(x), w)?,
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

/// A constant's series: `c`, then zeros.
#[inline]
fn constant(c: f64, w: &mut [f64]) {
    w.fill(0.0);
    w[0] = c;
}

/// A variable's series: its input series, or `t0 + step tau`.
#[inline]
fn variable(index: usize, input: Input<'_>, w: &mut [f64]) {
    match input {
        Input::Series(vars) => w.copy_from_slice(&vars[index][..w.len()]),
        Input::Time { t0, step } => {
            w.fill(0.0);
            w[0] = t0;
            if w.len() > 1 {
                w[1] = step;
            }
        }
    }
}

/// `w_k = f(u_k)`, coefficient by coefficient.
#[inline]
fn map(u: &[f64], w: &mut [f64], f: impl Fn(f64) -> f64) {
    for (wk, uk) in w.iter_mut().zip(u) {
        *wk = f(*uk);
    }
}

/// `w_k = f(u_k, v_k)`, coefficient by coefficient.
#[inline]
fn zip(u: &[f64], v: &[f64], w: &mut [f64], f: impl Fn(f64, f64) -> f64) {
    for ((wk, uk), vk) in w.iter_mut().zip(u).zip(v) {
        *wk = f(*uk, *vk);
    }
}

/// A divisor's leading coefficient, refused when zero.
#[inline]
fn nonzero(d: f64) -> Result<(), EvalError> {
    if d == 0.0 {
        Err(EvalError::DivisionByZero)
    } else {
        Ok(())
    }
}

/// `u^exp` for a constant integer `exp`, by binary powering of `u` (or of `1/u` for a
/// negative one) in the auxiliary buffer `sq`.
#[inline]
fn pow_int(u: &[f64], exp: i64, sq: &mut [f64], w: &mut [f64]) -> Result<(), EvalError> {
    if exp < 0 {
        if u[0] == 0.0 {
            return Err(EvalError::NegativePowerOfZero { exponent: exp });
        }
        scaled_reciprocal(1.0, u, sq);
    } else {
        sq.copy_from_slice(u);
    }
    pow_int_in_place(sq, exp.unsigned_abs(), w);
    Ok(())
}

/// `u^exp` for a constant non-integer `exp`: a positive base's recurrence, or zero at
/// order 0 only for a zero base and a positive exponent.
#[inline]
fn pow_constant(u: &[f64], exp: f64, w: &mut [f64]) -> Result<(), EvalError> {
    if u[0] < 0.0 || (u[0] == 0.0 && (w.len() > 1 || exp < 0.0)) {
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
    Ok(())
}

/// `ln u` as the first step of `u^v = exp(v ln u)`: a positive base only.
#[inline]
fn pow_ln(u: &[f64], w: &mut [f64]) -> Result<(), EvalError> {
    if u[0] <= 0.0 {
        return Err(EvalError::PowVariableExponent { base: u[0] });
    }
    ln(u, w);
    Ok(())
}

/// `ln u` of a positive `u`.
#[inline]
fn natural_log(u: &[f64], w: &mut [f64]) -> Result<(), EvalError> {
    if u[0] <= 0.0 {
        return Err(EvalError::LnNonPositive { value: u[0] });
    }
    ln(u, w);
    Ok(())
}

/// `sqrt u` of a non-negative `u`: zero at order 0 only for a zero `u` (its derivative
/// is infinite).
#[inline]
fn square_root(u: &[f64], w: &mut [f64]) -> Result<(), EvalError> {
    if u[0] < 0.0 {
        return Err(EvalError::SqrtNegative { value: u[0] });
    }
    if u[0] == 0.0 {
        if w.len() > 1 {
            return Err(EvalError::SqrtOfZero);
        }
        w[0] = 0.0;
    } else {
        sqrt(u, w);
    }
    Ok(())
}
