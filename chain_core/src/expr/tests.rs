//! The expressions' tests: parsing and its errors, values and Taylor coefficients against
//! closed forms and finite checks, and evaluation without allocation.

use super::parse::MAX_DEPTH;
use super::*;
use proptest::prelude::*;
use proptest::strategy::Union;
use std::f64::consts::PI;

#[global_allocator]
static GLOBAL: counting_alloc::Counting = counting_alloc::Counting;

/// Number of coefficients in the analytic tests.
const N: usize = 12;
/// Relative tolerance of the analytic tests: the recurrences build coefficient k
/// from O(k) products, so the rounding error is a modest multiple of k·eps
/// (≈ 2.7e-15 for k = 12) relative to the magnitude scale of that coefficient.
const TOL: f64 = 1e-13;

fn parse_t(src: &str) -> Expr {
    Expr::parse(src, &["t"]).unwrap_or_else(|e| panic!("{src:?}: {e}"))
}

fn value(src: &str, t: f64) -> f64 {
    parse_t(src)
        .eval(&[t])
        .unwrap_or_else(|e| panic!("{src:?}: {e}"))
}

fn series(src: &str, t0: f64, step: f64, n: usize) -> Vec<f64> {
    let e = parse_t(src);
    let mut work = e.work(n);
    let mut out = vec![0.0; n];
    e.taylor_in_time(t0, step, &mut out, &mut work)
        .unwrap_or_else(|err| panic!("{src:?} at t0={t0}: {err}"));
    out
}

fn factorial(j: usize) -> f64 {
    (1..=j).map(|i| i as f64).product()
}

/// Generalised binomial coefficient C(p, j) = p(p−1)…(p−j+1)/j!.
fn binom(p: f64, j: usize) -> f64 {
    (0..j).fold(1.0, |acc, i| acc * (p - i as f64) / (i + 1) as f64)
}

/// [sin, cos, −sin, −cos][j mod 4] at x: the j-th derivative of sin at x.
fn sin_deriv(x: f64, j: usize) -> f64 {
    match j % 4 {
        0 => x.sin(),
        1 => x.cos(),
        2 => -x.sin(),
        _ => -x.cos(),
    }
}

fn poly_eval(p: &[f64], x: f64) -> f64 {
    p.iter().rev().fold(0.0, |acc, c| acc * x + c)
}

fn poly_abs_eval(p: &[f64], x: f64) -> f64 {
    p.iter().rev().fold(0.0, |acc, c| acc * x.abs() + c.abs())
}

fn poly_deriv(p: &[f64]) -> Vec<f64> {
    p.iter()
        .enumerate()
        .skip(1)
        .map(|(i, c)| i as f64 * c)
        .collect()
}

fn poly_mul(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut r = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            r[i + j] += x * y;
        }
    }
    r
}

fn poly_add(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut r = vec![0.0; a.len().max(b.len())];
    for (i, x) in a.iter().enumerate() {
        r[i] += x;
    }
    for (i, y) in b.iter().enumerate() {
        r[i] += y;
    }
    r
}

/// Stirling numbers of the second kind S(j, k), j, k < n: (x d/dx)^j = Σ_k S(j,k) x^k (d/dx)^k.
fn stirling2(n: usize) -> Vec<Vec<f64>> {
    let mut s = vec![vec![0.0; n]; n];
    s[0][0] = 1.0;
    for j in 1..n {
        for k in 1..=j {
            s[j][k] = k as f64 * s[j - 1][k] + s[j - 1][k - 1];
        }
    }
    s
}

/// Asserts `|got_j − want_j| ≤ tol · max(|want_j|, scale_j)` for every j.
fn assert_close(label: &str, got: &[f64], want: &[f64], scale: &[f64], tol: f64) {
    assert_eq!(got.len(), want.len(), "{label}");
    for j in 0..got.len() {
        let bound = tol * want[j].abs().max(scale[j]);
        let err = (got[j] - want[j]).abs();
        assert!(
            err <= bound,
            "{label}: coefficient {j}: got {}, want {}, error {err:e} > bound {bound:e}",
            got[j],
            want[j]
        );
    }
}

fn assert_rel(label: &str, got: &[f64], want: &[f64], tol: f64) {
    let scale: Vec<f64> = want.iter().map(|w| w.abs()).collect();
    assert_close(label, got, want, &scale, tol);
}

// ----------------------------------------------------------------- parsing

/// Small-integer arithmetic and the literals are exact, so equality is exact.
#[test]
fn precedence_associativity_and_literals() {
    let cases: &[(&str, f64)] = &[
        ("1+2*3", 7.0),
        ("(1+2)*3", 9.0),
        ("-2^2", -4.0),
        ("2^3^2", 512.0),
        ("(2^3)^2", 64.0),
        ("2^-1", 0.5),
        ("2^-2^2", 0.0625),
        ("- 2 ^ 2 * 3", -12.0),
        ("8/4/2", 1.0),
        ("1-2-3", -4.0),
        ("+3", 3.0),
        ("--3", 3.0),
        ("-+-3", 3.0),
        ("2*-3", -6.0),
        ("-3*-2", 6.0),
        (" 1 +\t2\n*  3 ", 7.0),
        ("3", 3.0),
        ("3.5", 3.5),
        (".5", 0.5),
        ("3.", 3.0),
        ("1e-3", 1e-3),
        ("2.5E+4", 2.5e4),
        ("1E2", 100.0),
        ("pi", PI),
        ("2*pi", 2.0 * PI),
        ("sin(0)", 0.0),
        ("cos(0)", 1.0),
        ("tan(0)", 0.0),
        ("exp(0)", 1.0),
        ("ln(1)", 0.0),
        ("sqrt(16)", 4.0),
        ("tanh(0)", 0.0),
        ("0", 0.0),
    ];
    for &(src, want) in cases {
        assert_eq!(value(src, 0.0), want, "{src:?}");
    }
    let with_t: &[(&str, f64)] = &[
        ("-t^2", -9.0),
        ("2*t-1", 5.0),
        ("t/2/3", 0.5),
        ("(t-1)^3", 8.0),
        ("t^2^0", 3.0),
        ("2^t", 8.0),
        ("t^t", 27.0),
    ];
    for &(src, want) in with_t {
        assert!(
            (value(src, 3.0) - want).abs() <= 1e-14 * want.abs(),
            "{src:?}"
        );
    }
    let e = Expr::parse("x*y + z/x", &["x", "y", "z"]).unwrap();
    assert_eq!(e.eval(&[2.0, 3.0, 4.0]).unwrap(), 8.0);
    assert_eq!(e.variables(), ["x", "y", "z"]);
}

/// Folding leaves a single constant for variable-free input; `is_constant`
/// is about variables, not about foldability.
#[test]
fn constant_folding() {
    let e = parse_t("2*pi + sin(1)^2 + cos(1)^2");
    assert!(e.is_constant());
    assert_eq!(e.tape.ops.len(), 1);
    assert!((e.constant_value().unwrap() - (2.0 * PI + 1.0)).abs() < 1e-15 * 8.0);
    let z = parse_t("0");
    assert!(z.is_constant());
    assert_eq!(z.constant_value(), Some(0.0));
    assert_eq!(series("0", 1.0, 0.5, 5), vec![0.0; 5]);
    assert_eq!(series("3", 1.0, 0.5, 3), vec![3.0, 0.0, 0.0]);
    assert!(!parse_t("t*0").is_constant());
    assert!(!parse_t("30 + 5*cos(0.5*t)").is_constant());
    assert_eq!(parse_t("30 + 5*cos(0.5*t)").source(), "30 + 5*cos(0.5*t)");
    // A constant that cannot be evaluated is kept and fails at evaluation.
    let bad = parse_t("1 + ln(0)");
    assert!(bad.is_constant());
    assert_eq!(bad.constant_value(), None);
    assert_eq!(bad.eval(&[]), Err(EvalError::LnNonPositive { value: 0.0 }));
    // A variable-free expression needs no variable series.
    let c = parse_t("exp(1)");
    let mut w = c.work(3);
    let mut out = [0.0; 3];
    c.taylor(&[], &mut out, &mut w).unwrap();
    assert_eq!(out, [1f64.exp(), 0.0, 0.0]);
}

fn perr_of(src: &str, vars: &[&str]) -> ParseError {
    match Expr::parse(src, vars) {
        Ok(_) => panic!("{src:?} parsed"),
        Err(e) => e,
    }
}

/// Every error case: the column (1-based, in characters) and a message naming the cause.
#[test]
fn parse_errors_and_columns() {
    let cases: &[(&str, usize, &str)] = &[
        ("", 1, "empty expression"),
        ("   ", 1, "empty expression"),
        ("foo(t)", 1, "unknown function 'foo'"),
        ("2*x + 1", 3, "unknown identifier 'x'"),
        ("(1+2", 5, "missing ')' to match the '(' in column 1"),
        ("sin(t", 6, "missing ')' to match the '(' in column 4"),
        ("((t)", 5, "missing ')' to match the '(' in column 1"),
        ("(1 2)", 4, "expected ')' or an operator, found number '2'"),
        ("1+2)", 4, "unmatched ')'"),
        (")", 1, "unmatched ')'"),
        ("t)+(", 2, "unmatched ')'"),
        ("()", 2, "expected an operand before ')'"),
        ("sin()", 5, "expected an operand before ')'"),
        (
            "1 2",
            3,
            "expected an operator or end of input, found number '2'",
        ),
        ("t t", 3, "found identifier 't'"),
        ("t(2)", 2, "found '('"),
        ("1+", 3, "expected an operand at end of input"),
        ("1+*2", 3, "expected an operand, found '*'"),
        ("*2", 1, "expected an operand, found '*'"),
        ("2^", 3, "expected an operand at end of input"),
        ("-", 2, "expected an operand at end of input"),
        ("(1+2)*", 7, "expected an operand at end of input"),
        (
            "sin t",
            5,
            "expected '(' after function 'sin', found identifier 't'",
        ),
        (
            "sqrt",
            5,
            "expected '(' after function 'sqrt', found end of input",
        ),
        ("2 $ 3", 3, "unexpected character '$'"),
        ("t + é", 5, "unexpected character 'é'"),
        ("1 2 é", 3, "found number '2'"),
        // Non-breaking spaces are whitespace; the column counts characters (6), not bytes (8).
        ("\u{a0}\u{a0}1 +", 6, "expected an operand at end of input"),
        ("1e", 1, "malformed number '1e'"),
        ("2.5e+", 1, "malformed number '2.5e+'"),
        ("3*.", 3, "malformed number '.'"),
        ("1e999", 1, "number '1e999' is out of range"),
        ("1.5.3", 4, "found number '.3'"),
    ];
    for &(src, column, msg) in cases {
        let e = perr_of(src, &["t"]);
        assert_eq!(e.column, column, "{src:?}: {e}");
        assert!(e.message.contains(msg), "{src:?}: {e}");
        assert!(!e.to_string().contains('\n'), "{src:?}: {e}");
    }
    let f = perr_of("foo(t)", &["t"]);
    assert!(
        f.message
            .contains("known functions: sin, cos, tan, exp, ln, sqrt, tanh"),
        "{f}"
    );
    let u = perr_of("2*x + 1", &["t", "s"]);
    assert!(u.message.contains("allowed variables: t, s"), "{u}");
    let none = perr_of("t", &[]);
    assert!(none.message.contains("allowed variables: none"), "{none}");
    assert_eq!(
        perr_of("1+2)", &["t"]).to_string(),
        "unmatched ')' at column 4"
    );
}

/// Nesting is limited (no stack overflow on hostile input); long flat chains are
/// parsed iteratively and work at any length.
#[test]
fn deep_nesting_is_rejected_and_long_chains_work() {
    let deep = format!("{}t{}", "(".repeat(100_000), ")".repeat(100_000));
    assert!(perr_of(&deep, &["t"]).message.contains("nested too deeply"));
    let signs = format!("{}t", "-".repeat(100_000));
    assert!(
        perr_of(&signs, &["t"])
            .message
            .contains("nested too deeply")
    );
    let towers = format!("{}t", "2^".repeat(100_000));
    assert!(
        perr_of(&towers, &["t"])
            .message
            .contains("nested too deeply")
    );
    let ok = format!("{}t{}", "(".repeat(100), ")".repeat(100));
    assert_eq!(value(&ok, 2.0), 2.0);
    // The deepest accepted nesting (each `sin(` and the `-` is one level, plus the
    // top level) fits comfortably in a 512 KiB stack (debug build); one more fails.
    let nest = |k: usize| format!("{}-t{}", "sin(".repeat(k), ")".repeat(k));
    let src = nest(MAX_DEPTH - 2);
    let parsed = std::thread::Builder::new()
        .stack_size(512 * 1024)
        .spawn(move || Expr::parse(&src, &["t"]).map(|e| e.eval(&[0.1])))
        .unwrap()
        .join()
        .unwrap();
    assert!(parsed.unwrap().is_ok());
    let too_deep = perr_of(&nest(MAX_DEPTH - 1), &["t"]);
    assert!(too_deep.message.contains("nested too deeply"), "{too_deep}");
    let chain = format!("{}t", "t+".repeat(20_000));
    assert_eq!(value(&chain, 0.5), 10_000.5);
}

// --------------------------------------------------------- evaluation errors

fn eval_err(src: &str, t: f64, n: usize) -> EvalError {
    let e = parse_t(src);
    let mut w = e.work(n);
    let mut out = vec![0.0; n];
    match e.taylor_in_time(t, 1.0, &mut out, &mut w) {
        Ok(()) => panic!("{src:?} at {t} succeeded: {out:?}"),
        Err(err) => err,
    }
}

/// Each domain error is reported with its variant and a one-line message naming
/// the function or operator.
#[test]
fn domain_errors() {
    use EvalError as E;
    let cases: Vec<(&str, f64, usize, EvalError, &str)> = vec![
        ("ln(t)", 0.0, 1, E::LnNonPositive { value: 0.0 }, "ln"),
        ("ln(t)", -1.0, 1, E::LnNonPositive { value: -1.0 }, "ln"),
        ("sqrt(t)", -1.0, 1, E::SqrtNegative { value: -1.0 }, "sqrt"),
        ("sqrt(t)", 0.0, 3, E::SqrtOfZero, "sqrt"),
        ("1/t", 0.0, 1, E::DivisionByZero, "'/'"),
        ("t/(t-t)", 2.0, 1, E::DivisionByZero, "'/'"),
        ("t/0", 2.0, 1, E::DivisionByZero, "'/'"),
        ("1/0", 2.0, 1, E::DivisionByZero, "'/'"),
        (
            "t^0.5",
            -1.0,
            1,
            E::PowNonPositiveBase {
                base: -1.0,
                exponent: 0.5,
            },
            "non-integer exponent",
        ),
        (
            "t^1.5",
            0.0,
            2,
            E::PowNonPositiveBase {
                base: 0.0,
                exponent: 1.5,
            },
            "'^'",
        ),
        (
            "t^-1",
            0.0,
            1,
            E::NegativePowerOfZero { exponent: -1 },
            "'^'",
        ),
        ("t^t", -1.0, 1, E::PowVariableExponent { base: -1.0 }, "'^'"),
        (
            "(-2)^t",
            1.0,
            1,
            E::PowVariableExponent { base: -2.0 },
            "'^'",
        ),
        ("exp(t)", 1000.0, 1, E::NonFinite { op: "exp" }, "exp"),
        ("t*t", 1e200, 1, E::NonFinite { op: "'*'" }, "'*'"),
        ("tan(t)^400", 1.5, 1, E::NonFinite { op: "'^'" }, "'^'"),
    ];
    for (src, t, n, want, name) in cases {
        let got = eval_err(src, t, n);
        assert_eq!(got, want, "{src:?} at {t}");
        let msg = got.to_string();
        assert!(msg.contains(name) && !msg.contains('\n'), "{src:?}: {msg}");
    }
    // At order 0 only, sqrt(0) and 0^p (p > 0) have values.
    assert_eq!(value("sqrt(t)", 0.0), 0.0);
    assert_eq!(value("t^1.5", 0.0), 0.0);
    assert_eq!(
        parse_t("t").eval(&[f64::NAN]),
        Err(E::NonFinite { op: "a variable" })
    );
    assert_eq!(
        E::LnNonPositive { value: 0.0 }.to_string(),
        "ln of a non-positive value (0)"
    );
}

/// Misused buffers and inputs are errors, not panics.
#[test]
fn buffer_and_input_errors() {
    use EvalError as E;
    let e = parse_t("sin(t)");
    let other = parse_t("t^2 + 1");
    let mut out = [0.0; 5];
    let mut small = e.work(4);
    assert_eq!(
        e.taylor_in_time(0.0, 1.0, &mut out, &mut small),
        Err(E::WorkTooSmall {
            capacity: 4,
            needed: 5
        })
    );
    let mut foreign = other.work(8);
    assert_eq!(
        e.taylor_in_time(0.0, 1.0, &mut out, &mut foreign),
        Err(E::WorkMismatch)
    );
    let mut w = e.work(8);
    assert_eq!(
        e.taylor(&[&[0.0, 1.0]], &mut out, &mut w),
        Err(E::SeriesTooShort {
            index: 0,
            len: 2,
            needed: 5
        })
    );
    assert_eq!(
        e.taylor(&[], &mut out, &mut w),
        Err(E::MissingVariable { index: 0, given: 0 })
    );
    assert_eq!(e.taylor(&[&[]], &mut [], &mut w), Ok(()));
    let two = Expr::parse("x + y", &["x", "y"]).unwrap();
    let mut w2 = two.work(3);
    assert_eq!(
        two.taylor_in_time(0.0, 1.0, &mut [0.0; 3], &mut w2),
        Err(E::MissingVariable { index: 1, given: 1 })
    );
    let only_y = Expr::parse("2*y", &["x", "y"]).unwrap();
    let mut w3 = only_y.work(2);
    let mut o = [0.0; 2];
    only_y.taylor(&[&[], &[1.0, 3.0]], &mut o, &mut w3).unwrap();
    assert_eq!(o, [2.0, 6.0]);
}

/// `taylor` and `taylor_in_time` make no heap allocation, on success or error.
#[test]
fn taylor_does_not_allocate() {
    let e = parse_t(
        "sin(exp(0.3*t))^2 + (1+t)^1.5 - t^-3 + tanh(t)/tan(0.2*t+1) + t^t \
         + ln(2+t) + sqrt(4+t) + cos(t)*t/(3-t) + 2^t",
    );
    let mut w = e.work(16);
    let mut out = [0.0; 16];
    let mut x = [0.0; 16];
    x[0] = 1.3;
    x[1] = 0.2;
    let before = counting_alloc::allocations();
    e.taylor_in_time(1.3, 0.2, &mut out, &mut w).unwrap();
    e.taylor(&[&x], &mut out, &mut w).unwrap();
    assert!(e.taylor_in_time(-1.0, 0.2, &mut out, &mut w).is_err());
    assert!(e.taylor(&[], &mut out, &mut w).is_err());
    assert_eq!(counting_alloc::allocations(), before);
}

// ---------------------------------------------- analytic Taylor coefficients

/// exp(c t): coefficient j = (c·step)^j e^{c t0} / j!. Relative tolerance TOL.
#[test]
fn exp_coefficients() {
    for c in [0.7f64, -1.3, 2.0] {
        for t0 in [-1.0, 0.0, 0.5, 2.0] {
            for h in [0.1, 0.5, 1.0] {
                let src = format!("exp({c}*t)");
                let want: Vec<f64> = (0..N)
                    .map(|j| (c * h).powi(j as i32) * (c * t0).exp() / factorial(j))
                    .collect();
                assert_rel(&src, &series(&src, t0, h, N), &want, TOL);
            }
        }
    }
}

/// sin/cos(c t + d): coefficient j = (c·step)^j sin^{(j)}(c t0 + d) / j!. The bound is
/// TOL relative to the amplitude |c·step|^j / j!, since a coefficient near a zero of
/// sin^{(j)} is only determined up to rounding of that amplitude.
#[test]
fn sin_cos_coefficients() {
    for c in [1.0f64, -0.6, 2.5] {
        for d in [0.0, 0.3] {
            for t0 in [-1.2, 0.0, 0.7, 3.0] {
                for h in [0.1, 0.5, 1.0] {
                    let x = c * t0 + d;
                    let amp: Vec<f64> = (0..N)
                        .map(|j| (c * h).abs().powi(j as i32) / factorial(j))
                        .collect();
                    let sin_want: Vec<f64> = (0..N)
                        .map(|j| sin_deriv(x, j) * (c * h).powi(j as i32) / factorial(j))
                        .collect();
                    let cos_want: Vec<f64> = (0..N)
                        .map(|j| sin_deriv(x, j + 1) * (c * h).powi(j as i32) / factorial(j))
                        .collect();
                    let s = format!("sin({c}*t + {d})");
                    assert_close(&s, &series(&s, t0, h, N), &sin_want, &amp, TOL);
                    let s = format!("cos({c}*t + {d})");
                    assert_close(&s, &series(&s, t0, h, N), &cos_want, &amp, TOL);
                }
            }
        }
    }
}

/// ln(a + b t): coefficient 0 = ln x0, j ≥ 1: (−1)^{j−1} r^j / j with x0 = a + b t0,
/// r = b·step/x0. Relative tolerance TOL.
#[test]
fn ln_coefficients() {
    for (a, b) in [(2.0, 0.5), (2.0, -0.7), (0.5, 1.5)] {
        for t0 in [0.0, 0.3, 1.5] {
            for h in [0.1, 0.4] {
                let x0: f64 = a + b * t0;
                if x0 <= 0.2 {
                    continue;
                }
                let r = b * h / x0;
                let want: Vec<f64> = (0..N)
                    .map(|j| match j {
                        0 => x0.ln(),
                        _ => -(-r).powi(j as i32) / j as f64,
                    })
                    .collect();
                let src = format!("ln({a} + {b}*t)");
                assert_rel(&src, &series(&src, t0, h, N), &want, TOL);
            }
        }
    }
}

/// (a + b t)^p for fractional p, and sqrt: coefficient j = C(p, j) x0^{p−j} (b·step)^j
/// (generalised binomial series). Relative tolerance TOL.
#[test]
fn fractional_power_and_sqrt_coefficients() {
    for (a, b) in [(2.0, 0.5), (1.0, -0.3), (0.7, 1.0)] {
        for t0 in [0.0, 0.5, 1.2] {
            for h in [0.1, 0.5] {
                let x0: f64 = a + b * t0;
                let r = b * h / x0;
                for p in [0.5, 1.5, -0.5, 0.3, 2.7, -1.25] {
                    let want: Vec<f64> = (0..N)
                        .map(|j| x0.powf(p) * binom(p, j) * r.powi(j as i32))
                        .collect();
                    let src = format!("({a} + {b}*t)^{p}");
                    assert_rel(&src, &series(&src, t0, h, N), &want, TOL);
                    if p == 0.5 {
                        let src = format!("sqrt({a} + {b}*t)");
                        assert_rel(&src, &series(&src, t0, h, N), &want, TOL);
                    }
                }
            }
        }
    }
}

/// (a + b t)^n for integer n ≥ 0: coefficient j = C(n, j) x0^{n−j} (b·step)^j, zero for
/// j > n. Includes bases whose series starts at 0 (t^2 at 0, (t−1)^3 at 1), where the
/// result must be exact: only one non-zero coefficient, (b·step)^n.
#[test]
fn integer_power_coefficients() {
    for (a, b, t0) in [
        (-1.0, 1.0, 1.0),
        (0.0, 1.0, 0.0),
        (0.5, -2.0, 1.5),
        (2.0, 0.3, -1.0),
    ] {
        for n in [0, 1, 2, 3, 5, 7, 12] {
            for h in [0.25, 1.0] {
                let x0: f64 = a + b * t0;
                let want: Vec<f64> = (0..N)
                    .map(|j| match j <= n {
                        true => {
                            binom(n as f64, j) * x0.powi((n - j) as i32) * (b * h).powi(j as i32)
                        }
                        false => 0.0,
                    })
                    .collect();
                let src = format!("({a} + {b}*t)^{n}");
                assert_rel(&src, &series(&src, t0, h, N), &want, TOL);
            }
        }
    }
    let mut want = vec![0.0; 6];
    want[2] = 0.25;
    assert_eq!(series("t^2", 0.0, 0.5, 6), want);
    let mut want = vec![0.0; 6];
    want[3] = 0.125;
    assert_eq!(series("(t-1)^3", 1.0, 0.5, 6), want);
}

/// x^n for negative integer n (reciprocal, then binary powering): coefficient
/// j = C(n, j) x0^{n−j} step^j. Relative tolerance TOL.
#[test]
fn negative_integer_power_coefficients() {
    for x0 in [0.5, -1.5, 2.0] {
        for h in [0.1, 0.3] {
            for n in [-1, -2, -3, -6] {
                let src = format!("x^{n}");
                let e = Expr::parse(&src, &["x"]).unwrap();
                let mut w = e.work(N);
                let mut out = vec![0.0; N];
                e.taylor_in_time(x0, h, &mut out, &mut w).unwrap();
                let want: Vec<f64> = (0..N)
                    .map(|j| binom(n as f64, j) * x0.powi(n - j as i32) * h.powi(j as i32))
                    .collect();
                assert_rel(&src, &out, &want, TOL);
            }
        }
    }
    let t0: f64 = 0.4;
    let h: f64 = 0.5;
    let x0 = 1.0 + 0.5 * t0;
    let want: Vec<f64> = (0..N)
        .map(|j| binom(-3.0, j) * x0.powi(-3 - j as i32) * (0.5 * h).powi(j as i32))
        .collect();
    assert_rel(
        "(1+0.5*t)^-3",
        &series("(1+0.5*t)^-3", t0, h, N),
        &want,
        TOL,
    );
}

/// Derivative polynomials: with T = f(x), f' = 1 + s T^2 (s = +1 for tan, −1 for tanh),
/// d^j f/dx^j = P_j(T) with P_0 = T, P_{j+1} = P_j'(T)(1 + s T^2).
fn derivative_polys(n: usize, s: f64) -> Vec<Vec<f64>> {
    let mut p = vec![vec![0.0, 1.0]];
    for j in 1..n {
        let next = poly_mul(&poly_deriv(&p[j - 1]), &[1.0, 0.0, s]);
        p.push(next);
    }
    p
}

/// tan(c t) and tanh(c t): coefficient j = P_j(T)(c·step)^j / j! with the derivative
/// polynomials above. The bound is TOL relative to Σ|p_i||T|^i (c·step)^j / j!,
/// which equals |want| for tan with T ≥ 0 and covers the cancellation otherwise.
#[test]
fn tan_tanh_coefficients() {
    for (name, s, cs) in [("tan", 1.0, [1.0, -0.8]), ("tanh", -1.0, [1.0, 2.0])] {
        let polys = derivative_polys(N, s);
        for c in cs {
            for t0 in [-0.9, 0.0, 0.4, 1.1] {
                for h in [0.1, 0.3] {
                    let x = c * t0;
                    let big_t = if s > 0.0 { f64::tan(x) } else { f64::tanh(x) };
                    let f = |j: usize| (c * h).powi(j as i32) / factorial(j);
                    let want: Vec<f64> =
                        (0..N).map(|j| poly_eval(&polys[j], big_t) * f(j)).collect();
                    let scale: Vec<f64> = (0..N)
                        .map(|j| poly_abs_eval(&polys[j], big_t) * f(j).abs())
                        .collect();
                    let src = format!("{name}({c}*t)");
                    assert_close(&src, &series(&src, t0, h, N), &want, &scale, TOL);
                }
            }
        }
    }
}

/// Division. 1/(a + b t): coefficient j = (−r)^j / x0 with r = b·step/x0.
/// t/(3 − t) = −1 + 3/(3 − t): coefficient 0 = t0/(3 − t0), j ≥ 1: 3 step^j/(3 − t0)^{j+1}.
/// sin(t)/(2 + t): Cauchy product of the analytic series of sin(t) and 1/(2 + t); its
/// bound is relative to the product of the amplitudes (sin coefficients can vanish).
#[test]
fn division_coefficients() {
    for (a, b) in [(2.0, 0.5), (1.0, -0.4)] {
        for t0 in [-1.0, 0.0, 1.0] {
            for h in [0.1, 0.5] {
                let x0: f64 = a + b * t0;
                let r = b * h / x0;
                let want: Vec<f64> = (0..N).map(|j| (-r).powi(j as i32) / x0).collect();
                let src = format!("1/({a} + {b}*t)");
                assert_rel(&src, &series(&src, t0, h, N), &want, TOL);
            }
        }
    }
    for t0 in [-1.0, 0.5, 2.0] {
        for h in [0.1f64, 0.5] {
            let d: f64 = 3.0 - t0;
            let want: Vec<f64> = (0..N)
                .map(|j| match j {
                    0 => t0 / d,
                    _ => 3.0 * h.powi(j as i32) / d.powi(j as i32 + 1),
                })
                .collect();
            assert_rel("t/(3-t)", &series("t/(3-t)", t0, h, N), &want, TOL);

            let sin_c: Vec<f64> = (0..N)
                .map(|j| sin_deriv(t0, j) * h.powi(j as i32) / factorial(j))
                .collect();
            let amp: Vec<f64> = (0..N).map(|j| h.powi(j as i32) / factorial(j)).collect();
            let e: f64 = 2.0 + t0;
            let rec: Vec<f64> = (0..N).map(|j| (-h / e).powi(j as i32) / e).collect();
            let want: Vec<f64> = (0..N)
                .map(|j| (0..=j).map(|i| sin_c[i] * rec[j - i]).sum())
                .collect();
            let scale: Vec<f64> = (0..N)
                .map(|j| (0..=j).map(|i| amp[i] * rec[j - i].abs()).sum())
                .collect();
            let got = series("sin(t)/(2+t)", t0, h, N);
            assert_close("sin(t)/(2+t)", &got, &want, &scale, TOL);
        }
    }
}

/// Variable exponent, u^v = exp(v ln u): exp(0.5t)^(1 + 0.3t) = exp(q), q = 0.5t + 0.15t²,
/// whose j-th derivative is P_j(t) e^q with P_0 = 1, P_{j+1} = P_j' + q' P_j. Bound TOL
/// relative to |P_j|(|t0|) e^q step^j/j!. Also a constant base: 2^t has coefficients
/// (step ln 2)^j 2^{t0}/j! (relative TOL).
#[test]
fn variable_exponent_coefficients() {
    let dq = [0.5, 0.3];
    let mut polys = vec![vec![1.0]];
    for j in 1..N {
        let next = poly_add(&poly_deriv(&polys[j - 1]), &poly_mul(&dq, &polys[j - 1]));
        polys.push(next);
    }
    for t0 in [-1.0f64, 0.0, 0.8, 2.0] {
        for h in [0.1f64, 0.5] {
            let eq = (0.5 * t0 + 0.15 * t0 * t0).exp();
            let f = |j: usize| eq * h.powi(j as i32) / factorial(j);
            let want: Vec<f64> = (0..N).map(|j| poly_eval(&polys[j], t0) * f(j)).collect();
            let scale: Vec<f64> = (0..N)
                .map(|j| poly_abs_eval(&polys[j], t0) * f(j))
                .collect();
            let src = "exp(0.5*t)^(1+0.3*t)";
            assert_close(src, &series(src, t0, h, N), &want, &scale, TOL);

            let l2 = 2f64.ln();
            let want: Vec<f64> = (0..N)
                .map(|j| (h * l2).powi(j as i32) * 2f64.powf(t0) / factorial(j))
                .collect();
            assert_rel("2^t", &series("2^t", t0, h, N), &want, TOL);
        }
    }
}

/// Nested compositions g(exp(c t)) by the Stirling-number form of the chain rule:
/// with x = e^{ct}, d/dt = c x d/dx and (x d/dx)^j = Σ_k S(j,k) x^k (d/dx)^k, so
/// f^{(j)}(t0) = c^j Σ_k S(j,k) x^k g^{(k)}(x). For g = sin (amplitude 1) the bound is
/// TOL relative to c^j Σ_k S(j,k) x^k step^j/j!; for g(y) = sqrt(1+y),
/// g^{(k)}(y) = C(1/2,k) k! (1+y)^{1/2−k}, TOL relative to the sum of absolute terms.
#[test]
fn nested_composition_coefficients() {
    let st = stirling2(N);
    let c: f64 = 0.3;
    for t0 in [-1.0, 0.0, 1.5, 4.0] {
        for h in [0.5, 1.0, 2.0] {
            let x = (c * t0).exp();
            let f = |j: usize| (c * h).powi(j as i32) / factorial(j);
            let sum = |j: usize, g: &dyn Fn(usize) -> f64| -> f64 {
                (0..=j)
                    .map(|k| st[j][k] * x.powi(k as i32) * g(k))
                    .sum::<f64>()
                    * f(j)
            };
            let want: Vec<f64> = (0..N).map(|j| sum(j, &|k| sin_deriv(x, k))).collect();
            let scale: Vec<f64> = (0..N).map(|j| sum(j, &|_| 1.0)).collect();
            let src = "sin(exp(0.3*t))";
            assert_close(src, &series(src, t0, h, N), &want, &scale, TOL);

            let g = |k: usize| binom(0.5, k) * factorial(k) * (1.0 + x).powf(0.5 - k as f64);
            let want: Vec<f64> = (0..N).map(|j| sum(j, &g)).collect();
            let scale: Vec<f64> = (0..N).map(|j| sum(j, &|k| g(k).abs())).collect();
            let src = "sqrt(1+exp(0.3*t))";
            assert_close(src, &series(src, t0, h, N), &want, &scale, TOL);
        }
    }
}

/// The documented examples: a + b cos(ω t) has coefficient j ≥ 1 equal to
/// b ω^j cos^{(j)}(ω t0) step^j / j! (bound TOL relative to the amplitude b (ω step)^j/j!),
/// and −0.25 t² + sqrt(1+t) combines a polynomial with a binomial series (relative TOL).
#[test]
fn documented_examples() {
    for (src, a, b, om) in [
        ("30 + 5*cos(0.5*t)", 30.0, 5.0, 0.5),
        ("20 + 3*cos(1.25*t)", 20.0, 3.0, 1.25f64),
    ] {
        for t0 in [0.0, 2.0, 10.0] {
            for h in [0.1, 1.0] {
                let f = |j: usize| b * (om * h).powi(j as i32) / factorial(j);
                let want: Vec<f64> = (0..N)
                    .map(|j| f(j) * sin_deriv(om * t0, j + 1) + if j == 0 { a } else { 0.0 })
                    .collect();
                let scale: Vec<f64> = (0..N)
                    .map(|j| f(j) + if j == 0 { a } else { 0.0 })
                    .collect();
                assert_close(src, &series(src, t0, h, N), &want, &scale, TOL);
            }
        }
    }
    let src = "-2.5e-1*t^2 + sqrt(1+t)";
    assert_eq!(value(src, 3.0), -0.25);
    let (t0, h) = (3.0f64, 0.5f64);
    let want: Vec<f64> = (0..N)
        .map(|j| {
            let poly = match j {
                0 => -0.25 * t0 * t0,
                1 => -0.5 * t0 * h,
                2 => -0.25 * h * h,
                _ => 0.0,
            };
            poly + binom(0.5, j) * 2.0 * (h / 4.0).powi(j as i32)
        })
        .collect();
    assert_rel(src, &series(src, t0, h, N), &want, TOL);
}

// ---------------------------------------------------------------- proptests

/// Random compositions built from templates that are defined for every real argument.
fn arb_expr() -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        Just("t".to_string()),
        (-1.0f64..1.0).prop_map(|c| format!("({c:.3})")),
    ];
    leaf.prop_recursive(3, 16, 2, |inner| {
        let unary = [
            "sin(U)",
            "cos(U)",
            "exp(0.5*(U))",
            "tanh(U)",
            "sqrt(1+(U)^2)",
            "ln(1.5+cos(U))",
            "tan(0.5*sin(U))",
            "-(U)",
            "(U)^3",
            "(1+(U)^2)^0.7",
        ];
        let binary = [
            "(U)+(V)",
            "(U)-(V)",
            "(U)*(V)",
            "(U)/(2+sin(V))",
            "(2+cos(U))^(V)",
        ];
        let mut arms: Vec<BoxedStrategy<String>> = Vec::new();
        for tpl in unary {
            arms.push(
                inner
                    .clone()
                    .prop_map(move |u| tpl.replace('U', &u))
                    .boxed(),
            );
        }
        for tpl in binary {
            arms.push(
                (inner.clone(), inner.clone())
                    .prop_map(move |(u, v)| tpl.replace('U', &u).replace('V', &v))
                    .boxed(),
            );
        }
        Union::new(arms)
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// The parser never panics; errors have a column within 1..=len+1 and a
    /// one-line message; whatever parses can be evaluated without panicking.
    #[test]
    fn parser_never_panics(
        src in prop_oneof![
            any::<String>(),
            "[ 0-9a-z+*/^().eE\\-é€\u{a0}\t]{0,40}",
            "[0-9t+*/^()\\-. ]{0,30}",
        ]
    ) {
        match Expr::parse(&src, &["t"]) {
            Ok(e) => {
                let _ = e.eval(&[0.3]);
                let mut w = e.work(6);
                let _ = e.taylor_in_time(0.3, 0.1, &mut [0.0; 6], &mut w);
            }
            Err(err) => {
                prop_assert!(err.column >= 1 && err.column <= src.chars().count() + 1);
                prop_assert!(!err.message.is_empty());
                prop_assert!(!err.to_string().contains('\n') || src.contains('\n'));
            }
        }
    }

    /// For random compositions, the 12-term series summed at τ matches `eval` at
    /// t0 + step·τ. Bound: the truncation error, estimated by 10× the absolute sum of
    /// terms 12..23, plus rounding 1e-11·(1 + Σ|a_j|τ^j + |a_1|/step) (the last term
    /// covers rounding of the argument t0 + step·τ). Also checks that `taylor` with
    /// the series [t0, step, 0, …] gives the same coefficients as `taylor_in_time`.
    #[test]
    fn series_sum_matches_eval(
        src in arb_expr(),
        t0 in -1.0f64..1.0,
        step in 0.05f64..0.5,
        tau in 0.0f64..0.5,
    ) {
        let e = Expr::parse(&src, &["t"]).unwrap();
        let n = 24;
        let mut w = e.work(n);
        let mut a = vec![0.0; n];
        prop_assume!(e.taylor_in_time(t0, step, &mut a, &mut w).is_ok());
        let mut ts = vec![0.0; n];
        ts[0] = t0;
        ts[1] = step;
        let mut b = vec![0.0; n];
        e.taylor(&[&ts], &mut b, &mut w).unwrap();
        prop_assert_eq!(&a, &b);
        let f = e.eval(&[t0 + step * tau]);
        prop_assume!(f.is_ok());
        let f = f.unwrap();
        let sum = a[..12].iter().rev().fold(0.0, |acc, c| acc * tau + c);
        let tail: f64 = (12..n).map(|j| a[j].abs() * tau.powi(j as i32)).sum();
        let mag: f64 = (0..n).map(|j| a[j].abs() * tau.powi(j as i32)).sum();
        let bound = 10.0 * tail + 1e-11 * (1.0 + mag + a[1].abs() / step);
        prop_assert!((sum - f).abs() <= bound,
            "{}: sum {} eval {} err {:e} bound {:e}", src, sum, f, (sum - f).abs(), bound);
    }

    /// sin(x)^2 + cos(x)^2 = 1 at the series level for a random series x.
    /// Bound on coefficient k: 12·1e-13·M_k with M = exp(2|x − x0|) (coefficients of
    /// |x_j|): |sin x|, |cos x| are majorised by exp(|x − x0|), so the products are
    /// majorised by M and the rounding error by a multiple of k·eps·M_k.
    #[test]
    fn sin_squared_plus_cos_squared(
        x0 in -3.0f64..3.0,
        rest in prop::collection::vec(-1.0f64..1.0, 11),
    ) {
        let n = 12;
        let mut x = vec![x0];
        x.extend(rest);
        let e = Expr::parse("sin(x)^2 + cos(x)^2", &["x"]).unwrap();
        let mut w = e.work(n);
        let mut out = vec![0.0; n];
        e.taylor(&[&x], &mut out, &mut w).unwrap();
        let mut y: Vec<f64> = x.iter().map(|v| v.abs()).collect();
        y[0] = 0.0;
        let m_e = Expr::parse("exp(2*y)", &["y"]).unwrap();
        let mut m = vec![0.0; n];
        m_e.taylor(&[&y], &mut m, &mut m_e.work(n)).unwrap();
        for k in 0..n {
            let want = if k == 0 { 1.0 } else { 0.0 };
            let bound = 1e-13 * n as f64 * m[k];
            prop_assert!((out[k] - want).abs() <= bound,
                "k={}: {} vs {} (bound {:e})", k, out[k], want, bound);
        }
    }

    /// exp(ln(x)) = x at the series level for a random series x with x0 > 0.
    /// Bound on coefficient k: 12·1e-13·x0·M_k with M = 1/(1 − |x − x0|/x0): ln(x/x0) is
    /// majorised by −ln(1 − |x − x0|/x0), whose exponential is M.
    #[test]
    fn exp_of_ln_is_identity(
        x0 in 1.0f64..3.0,
        rest in prop::collection::vec(-0.5f64..0.5, 11),
    ) {
        let n = 12;
        let mut x = vec![x0];
        x.extend(rest);
        let e = Expr::parse("exp(ln(x))", &["x"]).unwrap();
        let mut w = e.work(n);
        let mut out = vec![0.0; n];
        e.taylor(&[&x], &mut out, &mut w).unwrap();
        let mut y: Vec<f64> = x.iter().map(|v| v.abs() / x0).collect();
        y[0] = 0.0;
        let m_e = Expr::parse("1/(1-y)", &["y"]).unwrap();
        let mut m = vec![0.0; n];
        m_e.taylor(&[&y], &mut m, &mut m_e.work(n)).unwrap();
        for k in 0..n {
            let bound = 1e-13 * n as f64 * x0 * m[k];
            prop_assert!((out[k] - x[k]).abs() <= bound,
                "k={}: {} vs {} (bound {:e})", k, out[k], x[k], bound);
        }
    }
}
