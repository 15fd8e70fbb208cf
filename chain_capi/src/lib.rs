//! The C ABI: the lines of a scene or MoorDyn file coupled to a host, with names shaped
//! like MoorDyn's C API (`MoorDyn_Create`, `MoorDyn_Init`, `MoorDyn_Step`, ...) so hosts
//! port easily. A thin layer over `chain_core::system::CoupledSystem`, which holds the
//! system's logic (planes, points shared by lines, atomic steps); the header
//! `include/chain.h` is generated from this file by cbindgen.
//!
//! Coordinates are three-dimensional with z up, as MoorDyn's: a scene's plane is its x-z
//! plane (the scene's y is the height z); a MoorDyn file's lines each live in the vertical
//! plane through their ends. Lines are planar: a coupled point's motion out of a line's
//! plane is not simulated; its largest size is tracked, and a warning goes to stderr once it
//! passes 1 % of the line's horizontal span. Forces come back in three dimensions.
//!
//! Every function returns [`CHAIN_OK`] or a negative code, and [`chain_last_error`] gives
//! the last error's one-line message (per thread). After an error the system is as it was
//! before the call. No panic crosses the boundary; every pointer is checked.

use std::cell::RefCell;
use std::ffi::{CStr, CString, c_char, c_int, c_uint};
use std::panic::{AssertUnwindSafe, catch_unwind};

use chain_core::coupling::CouplingError;
use chain_core::stepper::StepError;
use chain_core::system::{CoupledSystem, SystemError};

/// Success.
pub const CHAIN_OK: c_int = 0;
/// The input file is missing, unreadable or invalid (the message names the key).
pub const CHAIN_ERR_FILE: c_int = -1;
/// A bad argument: a null pointer, a non-finite value, `*dt <= 0`, a step from another
/// time or (fixed subintervals) not ending on one, a line or node out of range, a buffer
/// too small.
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

/// A system of coupled lines (opaque): one line of a TOML scene, or the lines of a
/// MoorDyn file, each chain of them with one coupled point (points may be shared).
pub struct ChainSystem {
    /// Each line on a generated kernel where one fits its size and effects.
    system: CoupledSystem<generated::AnyKernel>,
}

impl ChainSystem {
    /// Repeats the system's new warnings on stderr.
    fn warn(&mut self) {
        for w in self.system.take_warnings() {
            eprintln!("warning: {w}");
        }
    }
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

/// The code of a system error.
fn system_code(e: &SystemError) -> c_int {
    match e {
        SystemError::File(_) => CHAIN_ERR_FILE,
        SystemError::Argument(_) => CHAIN_ERR_ARGUMENT,
        SystemError::Coupling { source, .. } => code_of(source),
    }
}

/// Records a system error (its code and message) and returns its code.
fn system_fail(e: &SystemError) -> c_int {
    fail(system_code(e), e.to_string())
}

/// The code of a coupling error.
fn code_of(e: &CouplingError) -> c_int {
    match e {
        CouplingError::NotCoupled | CouplingError::Initial(_) => CHAIN_ERR_FILE,
        CouplingError::NotInitialised => CHAIN_ERR_NOT_INITIALISED,
        CouplingError::NonFinite { .. }
        | CouplingError::BadStep { .. }
        | CouplingError::NotOnStep { .. }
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

/// Creates the system of the file at `path`: a TOML scene with one end `coupled = true`
/// (tolerance-driven or fixed subintervals), or a MoorDyn v2 input file (its lines, each
/// chain of them with one coupled point; see `docs/coupling.md`). Returns NULL on error
/// ([`chain_last_error`] says why). A MoorDyn file's warnings (settings ignored) go to
/// stderr.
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
        match CoupledSystem::from_text_in(&path, &text, &generated::Catalogue) {
            Ok(mut system) => {
                for w in system.take_warnings() {
                    eprintln!("warning: {path}: {w}");
                }
                out = Box::into_raw(Box::new(ChainSystem { system }));
                CHAIN_OK
            }
            Err(e) => fail(system_code(&e), format!("{path}: {e}")),
        }
    });
    out
}

/// The number of coupled degrees of freedom into `*n`: 3 per coupled point.
///
/// # Safety
/// `sys` is null or from [`chain_create`]; `n` is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn chain_ncoupled_dof(sys: *const ChainSystem, n: *mut c_uint) -> c_int {
    guard(|| {
        // SAFETY: as the caller promises.
        let sys = match unsafe { system_ref(sys) } {
            Ok(s) => s,
            Err(code) => return code,
        };
        if n.is_null() {
            return fail(CHAIN_ERR_ARGUMENT, "n is a null pointer");
        }
        // SAFETY: checked non-null; writable as the caller promises.
        unsafe { *n = (3 * sys.system.coupled_points()) as c_uint };
        CHAIN_OK
    })
}

/// `n` doubles at `p` (null: an argument error naming `what`).
///
/// # Safety
/// `p` is null or points to `n` readable doubles that outlive the slice.
unsafe fn slice<'a>(p: *const f64, n: usize, what: &str) -> Result<&'a [f64], c_int> {
    if p.is_null() {
        return Err(fail(
            CHAIN_ERR_ARGUMENT,
            format!("{what} is a null pointer"),
        ));
    }
    // SAFETY: the caller gives n readable doubles at p.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// Initialises the system at t = 0 with the coupled points at `x` and velocities `xd` (3
/// doubles per coupled point each): the static shape of each line with its point there,
/// velocities consistent with `xd`. On error no line changes.
///
/// # Safety
/// `sys` from [`chain_create`]; `x`, `xd` null or 3 readable doubles per coupled point.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn chain_init(sys: *mut ChainSystem, x: *const f64, xd: *const f64) -> c_int {
    guard(|| {
        // SAFETY: as the caller promises.
        let sys = match unsafe { system(sys) } {
            Ok(s) => s,
            Err(c) => return c,
        };
        let n = 3 * sys.system.coupled_points();
        // SAFETY: as the caller promises.
        let (x, xd) = match unsafe { (slice(x, n, "x"), slice(xd, n, "xd")) } {
            (Ok(x), Ok(xd)) => (x, xd),
            (Err(c), _) | (_, Err(c)) => return c,
        };
        let result = sys.system.init(x, xd);
        sys.warn();
        match result {
            Ok(()) => CHAIN_OK,
            Err(e) => system_fail(&e),
        }
    })
}

/// Advances the system from `*t` to `*t + *dt`, the coupled points reaching `x`, `xd` (3
/// doubles per coupled point each) there; writes the force of the lines on each point
/// into `f` (3 doubles per point, N) and advances `*t` by `*dt`. Calling it again with the
/// same `*t` as the last call's start repeats that step (a corrector).
///
/// # Safety
/// `sys` from [`chain_create`]; `x`, `xd` null or 3 readable doubles per coupled point;
/// `f` null or 3 writable doubles per point; `t`, `dt` null or a readable (and, for `t`,
/// writable) double.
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

/// [`chain_step`] with the coupled points' accelerations `xdd` (3 doubles per point) at
/// the step's end: each point's path over the step is then the quintic Hermite
/// interpolant.
///
/// # Safety
/// As [`chain_step`]; `xdd` null or 3 readable doubles per coupled point.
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
        let sys = match unsafe { system(sys) } {
            Ok(s) => s,
            Err(c) => return c,
        };
        let n = 3 * sys.system.coupled_points();
        // SAFETY: as the caller promises.
        let (x, xd, t0, h) = match unsafe {
            (
                slice(x, n, "x"),
                slice(xd, n, "xd"),
                read::<1>(t, "t"),
                read::<1>(dt, "dt"),
            )
        } {
            (Ok(x), Ok(xd), Ok(t0), Ok(h)) => (x, xd, t0[0], h[0]),
            (Err(c), ..) | (_, Err(c), ..) | (_, _, Err(c), _) | (.., Err(c)) => return c,
        };
        let a = if xdd.is_null() {
            None
        } else {
            // SAFETY: 3 readable doubles per point, as the caller promises.
            match unsafe { slice(xdd, n, "xdd") } {
                Ok(a) => Some(a),
                Err(c) => return c,
            }
        };
        if f.is_null() {
            return fail(CHAIN_ERR_ARGUMENT, "f is a null pointer");
        }
        // SAFETY: 3 writable doubles per point at f, as the caller promises.
        let forces = unsafe { std::slice::from_raw_parts_mut(f, n) };
        let result = sys.system.step(t0, h, x, xd, a, forces);
        sys.warn();
        match result {
            Ok(()) => {
                // SAFETY: a writable double at t.
                unsafe { *t = t0 + h };
                CHAIN_OK
            }
            Err(e) => system_fail(&e),
        }
    })
}

/// The tensions at the ends of each line, in MoorDyn's `GetFASTtens` layout: for line i
/// (`*n_lines` of them, at most the system's), the horizontal and vertical magnitudes of
/// the line's force at its end B (the fairlead end) and at its end A (the anchor end), N.
/// For a TOML scene's line, the fairlead is the coupled end. At a joint carrying a point
/// body, a line's force is that on the first link beyond the joint (the pin force the
/// outputs report there): it differs from the force on the line's own last link by the
/// body's load.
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
        let count = unsafe { *n_lines };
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
        let lines = sys.system.lines();
        if count < 1 || count as usize > lines {
            return fail(
                CHAIN_ERR_ARGUMENT,
                format!("n_lines must be in 1..={lines} (the system's lines), got {count}"),
            );
        }
        let mut out = vec![[0.0; 4]; count as usize];
        if let Err(e) = sys.system.fast_tensions(&mut out) {
            return system_fail(&e);
        }
        for (i, o) in out.iter().enumerate() {
            // SAFETY: each array has *n_lines writable doubles.
            unsafe {
                *fair_h.add(i) = o[0];
                *fair_v.add(i) = o[1];
                *anch_h.add(i) = o[2];
                *anch_v.add(i) = o[3];
            }
        }
        CHAIN_OK
    })
}

/// The position of node `node` of line `line` at the system's time into `pos` (3 doubles,
/// m, z up). For a TOML scene: line 1, nodes 0 (the scene's left end) to N. For a MoorDyn
/// file: its line IDs, nodes 0 (end A) to NumSegs (end B), as MoorDyn numbers them.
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
        match sys.system.node_position(line as usize, node as usize) {
            Ok(p) => {
                // SAFETY: 3 writable doubles.
                unsafe { std::ptr::copy_nonoverlapping(p.as_ptr(), pos, 3) };
                CHAIN_OK
            }
            Err(e) => system_fail(&e),
        }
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
        let bytes = match sys.system.to_bytes() {
            Ok(b) => b,
            Err(e) => return system_fail(&e),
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

/// Takes back a state from [`chain_serialize`] of a system of the same file. On error no
/// line changes.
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
        match sys.system.from_bytes(bytes) {
            Ok(()) => CHAIN_OK,
            Err(e) => system_fail(&e),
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
