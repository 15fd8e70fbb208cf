//! The C ABI: a line of a scene file coupled to a host, with names shaped like MoorDyn's
//! C API (`MoorDyn_Create`, `MoorDyn_Init`, `MoorDyn_Step`, ...) so hosts port easily.
//! The header `include/chain.h` is generated from this file by cbindgen.
//!
//! Coordinates are three-dimensional with z up, as MoorDyn's: a scene's plane is its x-z
//! plane (the scene's y is the height z). The line is planar: a coupled point's
//! out-of-plane coordinate y is not simulated; its largest size is tracked, and a warning
//! goes to stderr once it passes 1 % of the line's horizontal span. Forces come back in
//! three dimensions (their y component zero).
//!
//! Every function returns [`CHAIN_OK`] or a negative code, and [`chain_last_error`] gives
//! the last error's one-line message (per thread). After an error the system is as it was
//! before the call. No panic crosses the boundary; every pointer is checked.

use std::cell::RefCell;
use std::ffi::{CStr, CString, c_char, c_int, c_uint};
use std::panic::{AssertUnwindSafe, catch_unwind};

use chain_core::coupling::{CoupledLine, CouplingError};
use chain_core::effects::EffectKernel;
use chain_core::kernel::GenericKernel;
use chain_core::scene::Scene;
use chain_core::stepper::StepError;

/// Success.
pub const CHAIN_OK: c_int = 0;
/// The input file is missing, unreadable or invalid (the message names the key).
pub const CHAIN_ERR_FILE: c_int = -1;
/// A bad argument: a null pointer, a non-finite value, `*dt <= 0`, a line or node out of
/// range, a buffer too small.
pub const CHAIN_ERR_ARGUMENT: c_int = -2;
/// A step or a query before `chain_init`.
pub const CHAIN_ERR_NOT_INITIALISED: c_int = -3;
/// The coupled point is farther from the other end than the chain is long.
pub const CHAIN_ERR_BEYOND_REACH: c_int = -4;
/// The system of a subinterval is singular (a chain taut or folded straight).
pub const CHAIN_ERR_SINGULAR: c_int = -5;
/// The solution is no longer finite, or the step control cannot meet the tolerance (also
/// within the limit on subintervals per host step).
pub const CHAIN_ERR_NON_FINITE: c_int = -6;
/// A state buffer that is truncated, corrupt, of another version or of another line.
pub const CHAIN_ERR_STATE: c_int = -7;
/// An internal error (a bug): the message says where.
pub const CHAIN_ERR_INTERNAL: c_int = -99;

/// A coupled line (opaque).
pub struct ChainSystem {
    line: Line,
    /// The line's horizontal span at the start (m), for the out-of-plane warning.
    span: f64,
    /// Largest out-of-plane coordinate of the coupled point so far (m), and whether the
    /// warning was given.
    out_of_plane: f64,
    warned: bool,
    nodes: Vec<[f64; 2]>,
}

/// The line on the kernel its scene needs.
// The system is one allocation (chain_create's Box): boxing a variant would add an
// indirection to every call for nothing.
#[allow(clippy::large_enum_variant)]
enum Line {
    Seed(CoupledLine<GenericKernel>),
    Effects(CoupledLine<EffectKernel>),
}

/// Calls `$body` on the line whatever its kernel.
macro_rules! on_line {
    ($line:expr, $l:ident => $body:expr) => {
        match $line {
            Line::Seed($l) => $body,
            Line::Effects($l) => $body,
        }
    };
}

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

/// Records `message` as the thread's last error and returns `code`.
fn fail(code: c_int, message: impl Into<String>) -> c_int {
    let text = message.into().replace('\0', " ");
    LAST_ERROR.with(|e| *e.borrow_mut() = CString::new(text).unwrap_or_default());
    code
}

/// The code of a coupling error.
fn code_of(e: &CouplingError) -> c_int {
    match e {
        CouplingError::NotCoupled | CouplingError::FixedSteps | CouplingError::Initial(_) => {
            CHAIN_ERR_FILE
        }
        CouplingError::NotInitialised => CHAIN_ERR_NOT_INITIALISED,
        CouplingError::NonFinite { .. }
        | CouplingError::BadStep { .. }
        | CouplingError::WrongTime { .. } => CHAIN_ERR_ARGUMENT,
        CouplingError::BeyondReach { .. } => CHAIN_ERR_BEYOND_REACH,
        CouplingError::Step(StepError::Kernel { .. }) => CHAIN_ERR_SINGULAR,
        CouplingError::Step(_) | CouplingError::TooManySubintervals { .. } => CHAIN_ERR_NON_FINITE,
        CouplingError::BadState(_)
        | CouplingError::StateVersion { .. }
        | CouplingError::OtherLine => CHAIN_ERR_STATE,
    }
}

/// Runs `f`, turning a panic into [`CHAIN_ERR_INTERNAL`] with its message.
fn guard(f: impl FnOnce() -> c_int) -> c_int {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(code) => code,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic".into());
            fail(CHAIN_ERR_INTERNAL, format!("internal error: {what}"))
        }
    }
}

/// Reads `n` doubles at `p` (null: an argument error naming `what`).
///
/// # Safety
/// `p` is null or points to `n` readable doubles.
unsafe fn read<const N: usize>(p: *const f64, what: &str) -> Result<[f64; N], c_int> {
    if p.is_null() {
        return Err(fail(
            CHAIN_ERR_ARGUMENT,
            format!("{what} is a null pointer"),
        ));
    }
    let mut out = [0.0; N];
    // SAFETY: the caller gives N readable doubles at p.
    unsafe { std::ptr::copy_nonoverlapping(p, out.as_mut_ptr(), N) };
    Ok(out)
}

/// The system at `sys` for a query, or an argument error.
///
/// # Safety
/// `sys` is null or a pointer from [`chain_create`] not yet closed.
unsafe fn system_ref<'a>(sys: *const ChainSystem) -> Result<&'a ChainSystem, c_int> {
    // SAFETY: the caller's pointer is from chain_create and not closed.
    unsafe { sys.as_ref() }.ok_or_else(|| fail(CHAIN_ERR_ARGUMENT, "the system is a null pointer"))
}

/// The system at `sys`, or an argument error.
///
/// # Safety
/// `sys` is null or a pointer from [`chain_create`] not yet closed.
unsafe fn system<'a>(sys: *mut ChainSystem) -> Result<&'a mut ChainSystem, c_int> {
    // SAFETY: the caller's pointer is from chain_create and not closed.
    unsafe { sys.as_mut() }.ok_or_else(|| fail(CHAIN_ERR_ARGUMENT, "the system is a null pointer"))
}

/// Creates the system of the scene file at `path` (a TOML scene with one end
/// `coupled = true` and `solver.tolerance`). Returns NULL on error
/// ([`chain_last_error`] says why). MoorDyn input files are not read yet.
///
/// # Safety
/// `path` is null or a NUL-terminated string.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn chain_create(path: *const c_char) -> *mut ChainSystem {
    let mut out = std::ptr::null_mut();
    guard(|| {
        if path.is_null() {
            return fail(CHAIN_ERR_ARGUMENT, "the path is a null pointer");
        }
        // SAFETY: a NUL-terminated string, as the caller promises.
        let path = unsafe { CStr::from_ptr(path) }
            .to_string_lossy()
            .into_owned();
        let text = match std::fs::read_to_string(&path) {
            Ok(t) => t,
            Err(e) => return fail(CHAIN_ERR_FILE, format!("{path}: {e}")),
        };
        let scene = match chain_core::scene::parse_scene(&text) {
            Ok(s) => s,
            Err(e) => return fail(CHAIN_ERR_FILE, format!("{path}: {e}")),
        };
        match new_system(&scene) {
            Ok(s) => {
                out = Box::into_raw(Box::new(s));
                CHAIN_OK
            }
            Err(e) => fail(code_of(&e), format!("{path}: {e}")),
        }
    });
    out
}

fn new_system(scene: &Scene) -> Result<ChainSystem, CouplingError> {
    let model = &scene.model;
    let m = scene.solver.terms;
    let line = if model.has_extra_effects() {
        Line::Effects(CoupledLine::new(
            model,
            &scene.solver,
            EffectKernel::for_model(model, m),
        )?)
    } else {
        Line::Seed(CoupledLine::new(
            model,
            &scene.solver,
            GenericKernel::new(model.chain.links, m),
        )?)
    };
    let n = model.chain.links;
    Ok(ChainSystem {
        line,
        span: 0.0,
        out_of_plane: 0.0,
        warned: false,
        nodes: vec![[0.0; 2]; n + 1],
    })
}

/// The number of coupled degrees of freedom into `*n`: 3 per coupled point (one here).
///
/// # Safety
/// `sys` is null or from [`chain_create`]; `n` is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn chain_ncoupled_dof(sys: *const ChainSystem, n: *mut c_uint) -> c_int {
    guard(|| {
        // SAFETY: as the caller promises.
        if let Err(code) = unsafe { system_ref(sys) } {
            return code;
        }
        if n.is_null() {
            return fail(CHAIN_ERR_ARGUMENT, "n is a null pointer");
        }
        // SAFETY: checked non-null; writable as the caller promises.
        unsafe { *n = 3 };
        CHAIN_OK
    })
}

impl ChainSystem {
    /// The scene's plane coordinates of a point (x, y, z): (x, z); tracks the y.
    fn in_plane(&mut self, p: [f64; 3]) -> [f64; 2] {
        if p[1].is_finite() && p[1].abs() > self.out_of_plane {
            self.out_of_plane = p[1].abs();
            if !self.warned && self.span > 0.0 && self.out_of_plane > 0.01 * self.span {
                self.warned = true;
                eprintln!(
                    "warning: the coupled point is {} m out of the line's plane, more than 1 % of its horizontal span {} m: the line is planar and does not follow it",
                    self.out_of_plane, self.span
                );
            }
        }
        [p[0], p[2]]
    }

    /// The coupled end's force in three dimensions.
    fn spatial(f: [f64; 2]) -> [f64; 3] {
        [f[0], 0.0, f[1]]
    }
}

/// Initialises the system at t = 0 with the coupled point at `x` and velocity `xd` (3
/// doubles each): the static shape with the point there, velocities consistent with `xd`.
///
/// # Safety
/// `sys` from [`chain_create`]; `x`, `xd` null or 3 readable doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn chain_init(sys: *mut ChainSystem, x: *const f64, xd: *const f64) -> c_int {
    guard(|| {
        // SAFETY: as the caller promises.
        let (sys, x, xd) = match unsafe { (system(sys), read::<3>(x, "x"), read::<3>(xd, "xd")) } {
            (Ok(s), Ok(x), Ok(xd)) => (s, x, xd),
            (Err(c), _, _) | (_, Err(c), _) | (_, _, Err(c)) => return c,
        };
        let (px, pv) = (sys.in_plane(x), [xd[0], xd[2]]);
        let result = on_line!(&mut sys.line, l => l.init(px, pv).map(|_| ()));
        match result {
            Ok(()) => {
                // The span: the coupled point's horizontal distance from the other end.
                let _ = on_line!(&sys.line, l => l.positions(&mut sys.nodes));
                let n = sys.nodes.len() - 1;
                sys.span = (sys.nodes[n][0] - sys.nodes[0][0]).abs();
                CHAIN_OK
            }
            Err(e) => fail(code_of(&e), e.to_string()),
        }
    })
}

/// Advances the system from `*t` to `*t + *dt`, the coupled point reaching `x`, `xd` (3
/// doubles each) there; writes the force of the line on the point into `f` (3 doubles, N)
/// and advances `*t` by `*dt`. Calling it again with the same `*t` as the last call's start
/// repeats that step (a corrector).
///
/// # Safety
/// `sys` from [`chain_create`]; `x`, `xd` null or 3 readable doubles; `f` null or 3
/// writable doubles; `t`, `dt` null or a readable (and, for `t`, writable) double.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn chain_step(
    sys: *mut ChainSystem,
    x: *const f64,
    xd: *const f64,
    f: *mut f64,
    t: *mut f64,
    dt: *mut f64,
) -> c_int {
    // SAFETY: as the caller promises; no acceleration.
    unsafe { step(sys, x, xd, std::ptr::null(), f, t, dt) }
}

/// [`chain_step`] with the coupled point's acceleration `xdd` (3 doubles) at the step's
/// end: the point's path over the step is then the quintic Hermite interpolant.
///
/// # Safety
/// As [`chain_step`]; `xdd` null or 3 readable doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn chain_step_acc(
    sys: *mut ChainSystem,
    x: *const f64,
    xd: *const f64,
    xdd: *const f64,
    f: *mut f64,
    t: *mut f64,
    dt: *mut f64,
) -> c_int {
    if xdd.is_null() {
        return fail(CHAIN_ERR_ARGUMENT, "xdd is a null pointer");
    }
    // SAFETY: as the caller promises.
    unsafe { step(sys, x, xd, xdd, f, t, dt) }
}

/// # Safety
/// As [`chain_step_acc`], `xdd` null for no acceleration.
unsafe fn step(
    sys: *mut ChainSystem,
    x: *const f64,
    xd: *const f64,
    xdd: *const f64,
    f: *mut f64,
    t: *mut f64,
    dt: *mut f64,
) -> c_int {
    guard(|| {
        // SAFETY: as the caller promises.
        let (sys, x, xd, t0, h) = match unsafe {
            (
                system(sys),
                read::<3>(x, "x"),
                read::<3>(xd, "xd"),
                read::<1>(t, "t"),
                read::<1>(dt, "dt"),
            )
        } {
            (Ok(s), Ok(x), Ok(xd), Ok(t0), Ok(h)) => (s, x, xd, t0[0], h[0]),
            (Err(c), ..) | (_, Err(c), ..) | (_, _, Err(c), ..) => return c,
            (.., Err(c), _) | (.., Err(c)) => return c,
        };
        let a = if xdd.is_null() {
            None
        } else {
            // SAFETY: 3 readable doubles, as the caller promises.
            match unsafe { read::<3>(xdd, "xdd") } {
                Ok(a) => Some([a[0], a[2]]),
                Err(c) => return c,
            }
        };
        if f.is_null() {
            return fail(CHAIN_ERR_ARGUMENT, "f is a null pointer");
        }
        let (warned, out_of_plane) = (sys.warned, sys.out_of_plane);
        let px = sys.in_plane(x);
        let result = on_line!(&mut sys.line, l => l.step(t0, h, px, [xd[0], xd[2]], a));
        match result {
            Ok(out) => {
                let force = ChainSystem::spatial(out.force);
                // SAFETY: 3 writable doubles at f, a writable double at t.
                unsafe {
                    std::ptr::copy_nonoverlapping(force.as_ptr(), f, 3);
                    *t = t0 + h;
                }
                CHAIN_OK
            }
            Err(e) => {
                // The state as before the call: the out-of-plane record too.
                sys.warned = warned;
                sys.out_of_plane = out_of_plane;
                fail(code_of(&e), e.to_string())
            }
        }
    })
}

/// The tensions at the ends of each line, in MoorDyn's `GetFASTtens` layout: for line i
/// (`*n_lines` of them, 1 here), the horizontal and vertical magnitudes of the line's force
/// at the fairlead (the coupled point) and at the anchor (the other end), N.
///
/// # Safety
/// `sys` from [`chain_create`]; `n_lines` readable; each array null or `*n_lines` writable
/// doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn chain_get_fast_tens(
    sys: *const ChainSystem,
    n_lines: *const c_int,
    fair_h: *mut f64,
    fair_v: *mut f64,
    anch_h: *mut f64,
    anch_v: *mut f64,
) -> c_int {
    guard(|| {
        // SAFETY: as the caller promises.
        let sys = match unsafe { system_ref(sys) } {
            Ok(s) => s,
            Err(code) => return code,
        };
        if n_lines.is_null() {
            return fail(CHAIN_ERR_ARGUMENT, "n_lines is a null pointer");
        }
        // SAFETY: checked non-null.
        if unsafe { *n_lines } < 1 {
            return fail(
                CHAIN_ERR_ARGUMENT,
                "n_lines must be at least 1 (the system has 1 line)",
            );
        }
        for (p, what) in [
            (fair_h, "fair_h"),
            (fair_v, "fair_v"),
            (anch_h, "anch_h"),
            (anch_v, "anch_v"),
        ] {
            if p.is_null() {
                return fail(CHAIN_ERR_ARGUMENT, format!("{what} is a null pointer"));
            }
        }
        let mut forces = vec![[0.0; 2]; sys.nodes.len()];
        let (side, result) = on_line!(&sys.line, l => (l.side(), l.pin_forces(&mut forces)));
        if let Err(e) = result {
            return fail(code_of(&e), e.to_string());
        }
        let n = forces.len() - 1;
        let (fair, anch) = match side {
            chain_core::model::Side::Right => (forces[n], forces[0]),
            chain_core::model::Side::Left => (forces[0], forces[n]),
        };
        // SAFETY: each array has at least one writable double.
        unsafe {
            *fair_h = fair[0].abs();
            *fair_v = fair[1].abs();
            *anch_h = anch[0].abs();
            *anch_v = anch[1].abs();
        }
        CHAIN_OK
    })
}

/// The position of node `node` (0 at the scene's left end to N at its right) of line
/// `line` (1, the only one) at the system's time into `pos` (3 doubles, m, z up).
///
/// # Safety
/// `sys` from [`chain_create`]; `pos` null or 3 writable doubles.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn chain_get_line_node_pos(
    sys: *const ChainSystem,
    line: c_uint,
    node: c_uint,
    pos: *mut f64,
) -> c_int {
    guard(|| {
        // SAFETY: as the caller promises.
        let sys = match unsafe { system_ref(sys) } {
            Ok(s) => s,
            Err(code) => return code,
        };
        if pos.is_null() {
            return fail(CHAIN_ERR_ARGUMENT, "pos is a null pointer");
        }
        if line != 1 {
            return fail(
                CHAIN_ERR_ARGUMENT,
                format!("line {line}: the system has line 1 only"),
            );
        }
        let mut nodes = sys.nodes.clone();
        if node as usize >= nodes.len() {
            return fail(
                CHAIN_ERR_ARGUMENT,
                format!("node {node}: the line has nodes 0 to {}", nodes.len() - 1),
            );
        }
        if let Err(e) = on_line!(&sys.line, l => l.positions(&mut nodes)) {
            return fail(code_of(&e), e.to_string());
        }
        let p = nodes[node as usize];
        // SAFETY: 3 writable doubles.
        unsafe { std::ptr::copy_nonoverlapping([p[0], 0.0, p[1]].as_ptr(), pos, 3) };
        CHAIN_OK
    })
}

/// The system's state as bytes: with `data` NULL, its size into `*size`; else writes it
/// to `data`, whose size `*size` must be at least that (then set to the size written).
///
/// # Safety
/// `sys` from [`chain_create`]; `size` readable and writable; `data` null or `*size`
/// writable bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn chain_serialize(
    sys: *const ChainSystem,
    size: *mut usize,
    data: *mut u8,
) -> c_int {
    guard(|| {
        // SAFETY: as the caller promises.
        let sys = match unsafe { system_ref(sys) } {
            Ok(s) => s,
            Err(code) => return code,
        };
        if size.is_null() {
            return fail(CHAIN_ERR_ARGUMENT, "size is a null pointer");
        }
        let bytes = match on_line!(&sys.line, l => l.to_bytes()) {
            Ok(b) => b,
            Err(e) => return fail(code_of(&e), e.to_string()),
        };
        // SAFETY: size is readable and writable; data has *size writable bytes.
        unsafe {
            if !data.is_null() {
                if *size < bytes.len() {
                    return fail(
                        CHAIN_ERR_ARGUMENT,
                        format!("the buffer has {} bytes, the state {}", *size, bytes.len()),
                    );
                }
                std::ptr::copy_nonoverlapping(bytes.as_ptr(), data, bytes.len());
            }
            *size = bytes.len();
        }
        CHAIN_OK
    })
}

/// Takes back a state from [`chain_serialize`] of a system of the same scene file.
///
/// # Safety
/// `sys` from [`chain_create`]; `data` null or `size` readable bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn chain_deserialize(
    sys: *mut ChainSystem,
    data: *const u8,
    size: usize,
) -> c_int {
    guard(|| {
        // SAFETY: as the caller promises.
        let sys = match unsafe { system(sys) } {
            Ok(s) => s,
            Err(c) => return c,
        };
        if data.is_null() {
            return fail(CHAIN_ERR_ARGUMENT, "data is a null pointer");
        }
        // SAFETY: size readable bytes at data.
        let bytes = unsafe { std::slice::from_raw_parts(data, size) };
        match on_line!(&mut sys.line, l => l.from_bytes(bytes)) {
            Ok(()) => CHAIN_OK,
            Err(e) => fail(code_of(&e), e.to_string()),
        }
    })
}

/// Frees the system (NULL: nothing to do).
///
/// # Safety
/// `sys` null or from [`chain_create`], not used afterwards.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn chain_close(sys: *mut ChainSystem) -> c_int {
    guard(|| {
        if !sys.is_null() {
            // SAFETY: from chain_create (Box::into_raw), closed once.
            drop(unsafe { Box::from_raw(sys) });
        }
        CHAIN_OK
    })
}

/// The last error's one-line message on this thread ("" if none); valid until the next
/// call on this thread.
#[unsafe(no_mangle)]
pub extern "C" fn chain_last_error() -> *const c_char {
    LAST_ERROR.with(|e| e.borrow().as_ptr())
}
