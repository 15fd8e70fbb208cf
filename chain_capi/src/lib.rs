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
use chain_core::moordyn::{Plane, PointKind};
use chain_core::scene::Scene;
use chain_core::stepper::StepError;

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
/// MoorDyn file, each with one coupled point (points may be shared).
pub struct ChainSystem {
    members: Vec<Member>,
    /// The number of coupled points (3 degrees of freedom each).
    points: usize,
    /// The lines as the caller numbers them (from 1): the scene's one line, or the MoorDyn
    /// file's lines, each a part of a member.
    lines: Vec<LineRef>,
}

/// One chain: its line, its plane and the coupled point it follows.
struct Member {
    line: Line,
    plane: Plane,
    /// Index of its coupled point among the system's.
    point: usize,
    /// The line's horizontal span at the start (m), for the out-of-plane warning.
    span: f64,
    /// Largest out-of-plane distance of the coupled point so far (m), and whether the
    /// warning was given.
    out_of_plane: f64,
    warned: bool,
    nodes: Vec<[f64; 2]>,
    /// The line's force on its coupled point after the last step (N, in its plane).
    force: [f64; 2],
}

/// A caller's line: the member it belongs to and its nodes there.
#[derive(Clone, Copy)]
struct LineRef {
    member: usize,
    first_node: usize,
    links: usize,
    reversed: bool,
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
/// (tolerance-driven or fixed subintervals), or a MoorDyn v2 input file (its lines, each chain of them with
/// one coupled point; see `docs/coupling.md`). Returns NULL on error ([`chain_last_error`]
/// says why). A MoorDyn file's warnings (settings ignored) go to stderr.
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
        let built = if chain_core::moordyn::is_moordyn(&text) {
            moordyn_system(&path, &text)
        } else {
            match chain_core::scene::parse_scene(&text) {
                Ok(scene) => scene_system(&scene).map_err(|e| (code_of(&e), e.to_string())),
                Err(e) => Err((CHAIN_ERR_FILE, e.to_string())),
            }
        };
        match built {
            Ok(s) => {
                out = Box::into_raw(Box::new(s));
                CHAIN_OK
            }
            Err((code, e)) => fail(code, format!("{path}: {e}")),
        }
    });
    out
}

/// The line of `scene` on the kernel it needs.
fn coupled_line(scene: &Scene) -> Result<Line, CouplingError> {
    let model = &scene.model;
    let m = scene.solver.terms;
    Ok(if model.has_extra_effects() {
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
    })
}

fn member(scene: &Scene, plane: Plane, point: usize) -> Result<Member, CouplingError> {
    Ok(Member {
        line: coupled_line(scene)?,
        plane,
        point,
        span: 0.0,
        out_of_plane: 0.0,
        warned: false,
        nodes: vec![[0.0; 2]; scene.model.chain.links + 1],
        force: [0.0; 2],
    })
}

/// A TOML scene's system: one line, in the x-z plane.
fn scene_system(scene: &Scene) -> Result<ChainSystem, CouplingError> {
    let plane = Plane {
        direction: [1.0, 0.0],
        offset: 0.0,
    };
    let links = scene.model.chain.links;
    Ok(ChainSystem {
        members: vec![member(scene, plane, 0)?],
        points: 1,
        lines: vec![LineRef {
            member: 0,
            first_node: 0,
            links,
            reversed: false,
        }],
    })
}

/// A MoorDyn file's system: each chain of its lines, coupled at one of its points.
fn moordyn_system(path: &str, text: &str) -> Result<ChainSystem, (c_int, String)> {
    let file =
        chain_core::moordyn::read_moordyn(text).map_err(|e| (CHAIN_ERR_FILE, e.to_string()))?;
    for w in &file.warnings {
        eprintln!("warning: {path}: {w}");
    }
    let mut members = Vec::new();
    let mut lines = Vec::new();
    for chain in &file.chains {
        let first = chain.parts[0].id;
        let coupled = (0..2).find(|&e| chain.end_kinds[e] == PointKind::Coupled);
        let Some(end) = coupled else {
            return Err((
                CHAIN_ERR_FILE,
                format!(
                    "line {first}: its chain of lines has no coupled point (a host can only drive coupled points)"
                ),
            ));
        };
        let point = file
            .coupled_points
            .iter()
            .position(|&p| p == chain.ends[end])
            .expect("a coupled end is a coupled point");
        let scene = chain_core::scene::parse_scene(&chain.toml(path))
            .map_err(|e| (CHAIN_ERR_FILE, format!("line {first}: {e}")))?;
        let m = members.len();
        members.push(member(&scene, chain.plane, point).map_err(|e| (code_of(&e), e.to_string()))?);
        for part in &chain.parts {
            if lines.len() < part.id {
                lines.resize(
                    part.id,
                    LineRef {
                        member: usize::MAX,
                        first_node: 0,
                        links: 0,
                        reversed: false,
                    },
                );
            }
            lines[part.id - 1] = LineRef {
                member: m,
                first_node: part.first_node,
                links: part.links,
                reversed: part.reversed,
            };
        }
    }
    Ok(ChainSystem {
        members,
        points: file.coupled_points.len(),
        lines,
    })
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
        unsafe { *n = (3 * sys.points) as c_uint };
        CHAIN_OK
    })
}

impl Member {
    /// The plane coordinates of the coupled point `p` (x, y, z); tracks its distance from
    /// the plane.
    fn in_plane(&mut self, p: [f64; 3]) -> [f64; 2] {
        let (q, across) = self.plane.to_scene(p);
        if across.is_finite() && across.abs() > self.out_of_plane {
            self.out_of_plane = across.abs();
            if !self.warned && self.span > 0.0 && self.out_of_plane > 0.01 * self.span {
                self.warned = true;
                eprintln!(
                    "warning: the coupled point is {} m out of the line's plane, more than 1 % of its horizontal span {} m: the line is planar and does not follow it",
                    self.out_of_plane, self.span
                );
            }
        }
        q
    }
}

/// The 3 doubles of coupled point `i` in `values`.
fn point3(values: &[f64], i: usize) -> [f64; 3] {
    [values[3 * i], values[3 * i + 1], values[3 * i + 2]]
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
        let n = 3 * sys.points;
        // SAFETY: as the caller promises.
        let (x, xd) = match unsafe { (slice(x, n, "x"), slice(xd, n, "xd")) } {
            (Ok(x), Ok(xd)) => (x, xd),
            (Err(c), _) | (_, Err(c)) => return c,
        };
        // Each line is initialised on a copy; the copies replace the lines only when all
        // succeed.
        let mut fresh = Vec::with_capacity(sys.members.len());
        for (k, m) in sys.members.iter().enumerate() {
            let mut line = match &m.line {
                Line::Seed(l) => Line::Seed(l.clone()),
                Line::Effects(l) => Line::Effects(l.clone()),
            };
            let (q, _) = m.plane.to_scene(point3(x, m.point));
            let (v, _) = m.plane.vector_to_scene(point3(xd, m.point));
            if let Err(e) = on_line!(&mut line, l => l.init(q, v).map(|_| ())) {
                return fail(code_of(&e), with_line(sys, k, e.to_string()));
            }
            fresh.push(line);
        }
        for (m, line) in sys.members.iter_mut().zip(fresh) {
            m.line = line;
            m.out_of_plane = 0.0;
            m.warned = false;
            let _ = on_line!(&m.line, l => l.positions(&mut m.nodes));
            let n = m.nodes.len() - 1;
            // The span: the coupled point's horizontal distance from the other end.
            m.span = (m.nodes[n][0] - m.nodes[0][0]).abs();
            let p = m.point;
            m.in_plane(point3(x, p));
        }
        CHAIN_OK
    })
}

/// `message`, naming member `k`'s first line when the system has several members.
fn with_line(sys: &ChainSystem, k: usize, message: String) -> String {
    if sys.members.len() == 1 {
        return message;
    }
    match sys.lines.iter().position(|l| l.member == k) {
        Some(i) => format!("line {}: {message}", i + 1),
        None => message,
    }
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
        let n = 3 * sys.points;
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
        let mut failure = None;
        for k in 0..sys.members.len() {
            let m = &mut sys.members[k];
            let (warned, out_of_plane) = (m.warned, m.out_of_plane);
            let q = m.in_plane(point3(x, m.point));
            let (v, _) = m.plane.vector_to_scene(point3(xd, m.point));
            let acc = a.map(|a| m.plane.vector_to_scene(point3(a, m.point)).0);
            match on_line!(&mut m.line, l => l.step(t0, h, q, v, acc)) {
                Ok(out) => m.force = out.force,
                Err(e) => {
                    // The state as before the call: the out-of-plane record too.
                    m.warned = warned;
                    m.out_of_plane = out_of_plane;
                    failure = Some((k, e));
                    break;
                }
            }
        }
        if let Some((k, e)) = failure {
            // The lines that stepped go back to where they were.
            for m in &mut sys.members[..k] {
                on_line!(&mut m.line, l => l.undo_step());
            }
            return fail(code_of(&e), with_line(sys, k, e.to_string()));
        }
        // SAFETY: 3 writable doubles per point at f, a writable double at t.
        unsafe {
            std::ptr::write_bytes(f, 0, n);
            for m in &sys.members {
                let g = m.plane.vector_to_global(m.force);
                for (i, c) in g.iter().enumerate() {
                    *f.add(3 * m.point + i) += c;
                }
            }
            *t = t0 + h;
        }
        CHAIN_OK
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
        if count < 1 || count as usize > sys.lines.len() {
            return fail(
                CHAIN_ERR_ARGUMENT,
                format!(
                    "n_lines must be in 1..={} (the system's lines), got {count}",
                    sys.lines.len()
                ),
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
        let mut forces: Vec<Vec<[f64; 2]>> = Vec::with_capacity(sys.members.len());
        for m in &sys.members {
            let mut f = vec![[0.0; 2]; m.nodes.len()];
            if let Err(e) = on_line!(&m.line, l => l.pin_forces(&mut f)) {
                return fail(code_of(&e), e.to_string());
            }
            forces.push(f);
        }
        for (i, r) in sys.lines.iter().take(count as usize).enumerate() {
            let f = &forces[r.member];
            let (first, last) = (r.first_node, r.first_node + r.links);
            let (a, b) = if sys.members.len() == 1 && sys.lines.len() == 1 {
                // A scene's line: the fairlead is the coupled end.
                match on_line!(&sys.members[0].line, l => l.side()) {
                    chain_core::model::Side::Right => (first, last),
                    chain_core::model::Side::Left => (last, first),
                }
            } else if r.reversed {
                (last, first)
            } else {
                (first, last)
            };
            // SAFETY: each array has *n_lines writable doubles.
            unsafe {
                *fair_h.add(i) = f[b][0].abs();
                *fair_v.add(i) = f[b][1].abs();
                *anch_h.add(i) = f[a][0].abs();
                *anch_v.add(i) = f[a][1].abs();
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
        if line < 1 || line as usize > sys.lines.len() {
            return fail(
                CHAIN_ERR_ARGUMENT,
                format!("line {line}: the system has lines 1 to {}", sys.lines.len()),
            );
        }
        let r = sys.lines[line as usize - 1];
        if node as usize > r.links {
            return fail(
                CHAIN_ERR_ARGUMENT,
                format!("node {node}: line {line} has nodes 0 to {}", r.links),
            );
        }
        let m = &sys.members[r.member];
        let mut nodes = m.nodes.clone();
        if let Err(e) = on_line!(&m.line, l => l.positions(&mut nodes)) {
            return fail(code_of(&e), e.to_string());
        }
        let k = if r.reversed {
            r.first_node + r.links - node as usize
        } else {
            r.first_node + node as usize
        };
        let p = m.plane.to_global(nodes[k]);
        // SAFETY: 3 writable doubles.
        unsafe { std::ptr::copy_nonoverlapping(p.as_ptr(), pos, 3) };
        CHAIN_OK
    })
}

/// The first bytes of a saved system of several lines (a system of one line saves that
/// line's state alone).
const SYSTEM_MAGIC: [u8; 8] = *b"chainsy\0";

/// The system's state: its one line's, or [`SYSTEM_MAGIC`], the number of lines (u32,
/// little-endian) and each line's state after its length (u64, little-endian).
fn system_bytes(sys: &ChainSystem) -> Result<Vec<u8>, CouplingError> {
    if let [m] = sys.members.as_slice() {
        return on_line!(&m.line, l => l.to_bytes());
    }
    let mut out = SYSTEM_MAGIC.to_vec();
    out.extend_from_slice(&(sys.members.len() as u32).to_le_bytes());
    for m in &sys.members {
        let b = on_line!(&m.line, l => l.to_bytes())?;
        out.extend_from_slice(&(b.len() as u64).to_le_bytes());
        out.extend_from_slice(&b);
    }
    Ok(out)
}

/// The lines' states in `bytes` (from [`system_bytes`] of a system of `count` lines).
fn split_states(bytes: &[u8], count: usize) -> Result<Vec<&[u8]>, CouplingError> {
    if count == 1 {
        return Ok(vec![bytes]);
    }
    let bad = |why: &str| CouplingError::BadState(format!("{why} ({} bytes)", bytes.len()));
    let rest = bytes
        .strip_prefix(&SYSTEM_MAGIC[..])
        .ok_or_else(|| bad("not the state of a system of several lines"))?;
    let (n, mut rest) = rest.split_at_checked(4).ok_or_else(|| bad("truncated"))?;
    if u32::from_le_bytes(n.try_into().expect("4 bytes")) as usize != count {
        return Err(CouplingError::OtherLine);
    }
    let mut parts = Vec::with_capacity(count);
    for _ in 0..count {
        let (len, r) = rest.split_at_checked(8).ok_or_else(|| bad("truncated"))?;
        let len = u64::from_le_bytes(len.try_into().expect("8 bytes"));
        let len = usize::try_from(len).map_err(|_| bad("corrupt"))?;
        let (part, r) = r.split_at_checked(len).ok_or_else(|| bad("truncated"))?;
        parts.push(part);
        rest = r;
    }
    if !rest.is_empty() {
        return Err(bad("trailing bytes"));
    }
    Ok(parts)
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
        let bytes = match system_bytes(sys) {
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
        let parts = match split_states(bytes, sys.members.len()) {
            Ok(p) => p,
            Err(e) => return fail(code_of(&e), e.to_string()),
        };
        if let [m] = sys.members.as_mut_slice() {
            return match on_line!(&mut m.line, l => l.from_bytes(parts[0])) {
                Ok(()) => CHAIN_OK,
                Err(e) => fail(code_of(&e), e.to_string()),
            };
        }
        // Several lines: each takes its state on a copy; the copies replace the lines only
        // when all succeed.
        let mut fresh = Vec::with_capacity(sys.members.len());
        for (k, (m, part)) in sys.members.iter().zip(&parts).enumerate() {
            let mut line = match &m.line {
                Line::Seed(l) => Line::Seed(l.clone()),
                Line::Effects(l) => Line::Effects(l.clone()),
            };
            if let Err(e) = on_line!(&mut line, l => l.from_bytes(part)) {
                return fail(code_of(&e), with_line(sys, k, e.to_string()));
            }
            fresh.push(line);
        }
        for (m, line) in sys.members.iter_mut().zip(fresh) {
            m.line = line;
        }
        CHAIN_OK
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
