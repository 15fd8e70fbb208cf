//! A system of coupled lines in three dimensions: the line of a TOML scene with a coupled
//! end, or the lines of a MoorDyn v2 input file ([`crate::moordyn`]), each chain of them
//! with one coupled point (points may be shared), driven together by a host. The C ABI
//! (`chain_capi`) is a thin layer over it.
//!
//! Coordinates are MoorDyn's: three-dimensional, z up. Each line lives in its vertical plane
//! ([`Plane`]; a TOML scene's plane is its x-z plane, the scene's y the height z): a coupled
//! point's motion out of the plane is not simulated, its largest distance from the plane is
//! tracked and a warning is given once it passes 1 % of the line's horizontal span. Forces
//! come back in three dimensions, summed over the lines that share a point.
//!
//! Every call that fails leaves the system as it was: a step that fails on one line takes
//! back the lines that had stepped ([`CoupledLine::undo_step`]); `init` and `from_bytes`
//! work on copies that replace the lines only when all succeed.

use crate::coupling::{CoupledLine, CouplingError};
use crate::effect_terms::{HandWritten, KernelCatalogue};
use crate::effects::EffectKernel;
use crate::kernel::{GenericKernel, Kernel};
use crate::model::Side;
use crate::moordyn::{Plane, PointKind, read_moordyn};
use crate::scene::{Scene, parse_scene};

/// Why a system call failed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SystemError {
    /// The file is not a valid scene or MoorDyn file, or has a line no host can drive.
    #[error("{0}")]
    File(String),
    /// A bad argument: a wrong number of values, a line or node out of range.
    #[error("{0}")]
    Argument(String),
    /// A line's coupling call failed (`line`: the caller's line number, when the system has
    /// several).
    #[error("{}{source}", line.map_or(String::new(), |l| format!("line {l}: ")))]
    Coupling {
        line: Option<usize>,
        source: CouplingError,
    },
}

/// A line on the kernel its scene needs: a kernel of the caller's catalogue
/// ([`KernelCatalogue`], such as the generated crate's) where one fits, else the
/// hand-written kernel of its equations.
// Boxing a variant would add an indirection to every call for nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Clone)]
pub enum SystemLine<G: Kernel + Clone = GenericKernel> {
    Seed(CoupledLine<GenericKernel>),
    Effects(CoupledLine<EffectKernel>),
    Catalogued(CoupledLine<G>),
}

/// Calls `$body` on the line whatever its kernel.
macro_rules! on_line {
    ($line:expr, $l:ident => $body:expr) => {
        match $line {
            SystemLine::Seed($l) => $body,
            SystemLine::Effects($l) => $body,
            SystemLine::Catalogued($l) => $body,
        }
    };
}

impl SystemLine {
    /// The coupled line of `scene`, on the hand-written kernels.
    pub fn of(scene: &Scene) -> Result<Self, CouplingError> {
        Self::of_in(scene, &HandWritten)
    }
}

impl<G: Kernel + Clone> SystemLine<G> {
    /// The coupled line of `scene`, on `catalogue`'s kernel for its links, terms and
    /// effects where there is one ([`crate::model::Model::kernel_from`]).
    pub fn of_in<C: KernelCatalogue<Kernel = G>>(
        scene: &Scene,
        catalogue: &C,
    ) -> Result<Self, CouplingError> {
        let model = &scene.model;
        let m = scene.solver.terms;
        Ok(if let Some(kernel) = model.kernel_from(catalogue, m) {
            SystemLine::Catalogued(CoupledLine::new(model, &scene.solver, kernel)?)
        } else if model.has_extra_effects() {
            SystemLine::Effects(CoupledLine::new(
                model,
                &scene.solver,
                EffectKernel::for_model(model, m),
            )?)
        } else {
            SystemLine::Seed(CoupledLine::new(
                model,
                &scene.solver,
                GenericKernel::new(model.chain.links, m),
            )?)
        })
    }
}

/// One chain: its line, its plane and the coupled point it follows.
#[derive(Clone)]
struct Member<G: Kernel + Clone> {
    line: SystemLine<G>,
    plane: Plane,
    /// Index of its coupled point among the system's.
    point: usize,
    /// The line's horizontal span at the start (m), for the out-of-plane warning.
    span: f64,
    /// Largest distance of the coupled point from the plane so far (m), and whether the
    /// warning was given.
    out_of_plane: f64,
    warned: bool,
    nodes: Vec<[f64; 2]>,
    /// The line's force on its coupled point after the last step (N, in its plane).
    force: [f64; 2],
}

impl<G: Kernel + Clone> Member<G> {
    fn new<C: KernelCatalogue<Kernel = G>>(
        scene: &Scene,
        plane: Plane,
        point: usize,
        catalogue: &C,
    ) -> Result<Self, CouplingError> {
        Ok(Self {
            line: SystemLine::of_in(scene, catalogue)?,
            plane,
            point,
            span: 0.0,
            out_of_plane: 0.0,
            warned: false,
            nodes: vec![[0.0; 2]; scene.model.chain.links + 1],
            force: [0.0; 2],
        })
    }

    /// The plane coordinates of the coupled point `p`; tracks its distance from the plane,
    /// returning the warning when it first passes 1 % of the span.
    fn in_plane(&mut self, p: [f64; 3]) -> ([f64; 2], Option<String>) {
        let (q, across) = self.plane.to_scene(p);
        let mut warning = None;
        if across.is_finite() && across.abs() > self.out_of_plane {
            self.out_of_plane = across.abs();
            if !self.warned && self.span > 0.0 && self.out_of_plane > 0.01 * self.span {
                self.warned = true;
                warning = Some(format!(
                    "the coupled point is {} m out of the line's plane, more than 1 % of its horizontal span {} m: the line is planar and does not follow it",
                    self.out_of_plane, self.span
                ));
            }
        }
        (q, warning)
    }
}

/// A caller's line: the member it belongs to and its nodes there.
#[derive(Clone, Copy, Debug)]
struct LineRef {
    member: usize,
    first_node: usize,
    links: usize,
    reversed: bool,
}

/// A system of coupled lines, each on the hand-written kernels or on a kernel of type `G`
/// from the catalogue it was built with ([`CoupledSystem::from_text_in`]).
#[derive(Clone)]
pub struct CoupledSystem<G: Kernel + Clone = GenericKernel> {
    members: Vec<Member<G>>,
    /// The number of coupled points (3 degrees of freedom each).
    points: usize,
    /// The lines as the caller numbers them (from 1): the scene's one line, or the MoorDyn
    /// file's lines, each a part of a member.
    lines: Vec<LineRef>,
    /// Warnings not yet taken ([`CoupledSystem::take_warnings`]).
    warnings: Vec<String>,
}

/// The 3 values of coupled point `i` in `values`.
fn point3(values: &[f64], i: usize) -> [f64; 3] {
    [values[3 * i], values[3 * i + 1], values[3 * i + 2]]
}

/// The first bytes of a saved system of several lines (a system of one line saves that
/// line's state alone).
const SYSTEM_MAGIC: [u8; 8] = *b"chainsy\0";

impl CoupledSystem {
    /// The system of a file's text: a MoorDyn v2 input file (one with a `LINE TYPES` or
    /// `LINE DICTIONARY` header) or a TOML scene with a coupled end. `name` is the file's
    /// name for the imported scenes' headers. Every line on the hand-written kernels.
    pub fn from_text(name: &str, text: &str) -> Result<Self, SystemError> {
        Self::from_text_in(name, text, &HandWritten)
    }

    /// The system of a TOML scene: its one line, in the x-z plane, on the hand-written
    /// kernels.
    pub fn from_scene(scene: &Scene) -> Result<Self, SystemError> {
        Self::from_scene_in(scene, &HandWritten)
    }

    /// The system of a MoorDyn file ([`CoupledSystem::from_moordyn_in`]), on the
    /// hand-written kernels.
    pub fn from_moordyn(name: &str, text: &str) -> Result<Self, SystemError> {
        Self::from_moordyn_in(name, text, &HandWritten)
    }
}

impl<G: Kernel + Clone> CoupledSystem<G> {
    /// [`CoupledSystem::from_text`] with each line on `catalogue`'s kernel where one fits
    /// its links, terms and effects ([`SystemLine::of_in`]).
    pub fn from_text_in<C: KernelCatalogue<Kernel = G>>(
        name: &str,
        text: &str,
        catalogue: &C,
    ) -> Result<Self, SystemError> {
        if crate::moordyn::is_moordyn(text) {
            Self::from_moordyn_in(name, text, catalogue)
        } else {
            let scene = parse_scene(text).map_err(|e| SystemError::File(e.to_string()))?;
            Self::from_scene_in(&scene, catalogue)
        }
    }

    /// [`CoupledSystem::from_scene`] with the line on `catalogue`'s kernel where one fits.
    pub fn from_scene_in<C: KernelCatalogue<Kernel = G>>(
        scene: &Scene,
        catalogue: &C,
    ) -> Result<Self, SystemError> {
        let plane = Plane {
            direction: [1.0, 0.0],
            offset: 0.0,
        };
        let member = Member::new(scene, plane, 0, catalogue).map_err(|e| coupling(None, e))?;
        Ok(Self {
            members: vec![member],
            points: 1,
            lines: vec![LineRef {
                member: 0,
                first_node: 0,
                links: scene.model.chain.links,
                reversed: false,
            }],
            warnings: Vec::new(),
        })
    }

    /// The system of a MoorDyn file: each chain of its lines, coupled at one of its points,
    /// on `catalogue`'s kernel where one fits; the file's warnings (settings ignored) wait
    /// in [`CoupledSystem::take_warnings`].
    pub fn from_moordyn_in<C: KernelCatalogue<Kernel = G>>(
        name: &str,
        text: &str,
        catalogue: &C,
    ) -> Result<Self, SystemError> {
        let file = read_moordyn(text).map_err(|e| SystemError::File(e.to_string()))?;
        let mut members = Vec::new();
        let mut lines: Vec<Option<LineRef>> = Vec::new();
        for chain in &file.chains {
            let first = chain.parts[0].id;
            let Some(end) = (0..2).find(|&e| chain.end_kinds[e] == PointKind::Coupled) else {
                return Err(SystemError::File(format!(
                    "line {first}: its chain of lines has no coupled point (a host can only drive coupled points)"
                )));
            };
            let point = file
                .coupled_points
                .iter()
                .position(|&p| p == chain.ends[end])
                .expect("a coupled end is a coupled point");
            let scene = parse_scene(&chain.toml(name))
                .map_err(|e| SystemError::File(format!("line {first}: {e}")))?;
            let m = members.len();
            members.push(
                Member::new(&scene, chain.plane, point, catalogue)
                    .map_err(|e| coupling(Some(first), e))?,
            );
            for part in &chain.parts {
                if lines.len() < part.id {
                    lines.resize(part.id, None);
                }
                lines[part.id - 1] = Some(LineRef {
                    member: m,
                    first_node: part.first_node,
                    links: part.links,
                    reversed: part.reversed,
                });
            }
        }
        Ok(Self {
            members,
            points: file.coupled_points.len(),
            lines: lines
                .into_iter()
                .map(|l| l.expect("every line is in a chain"))
                .collect(),
            warnings: file.warnings,
        })
    }

    /// The number of coupled points (3 coupled degrees of freedom each).
    pub fn coupled_points(&self) -> usize {
        self.points
    }

    /// The number of lines as the caller numbers them (1 for a scene; a MoorDyn file's).
    pub fn lines(&self) -> usize {
        self.lines.len()
    }

    /// The kernel line `line` (the caller's numbering, from 1) runs on: `generic` for the
    /// hand-written kernels, or a generated kernel's name.
    pub fn engine(&self, line: usize) -> Result<&str, SystemError> {
        let r = self.line_ref(line)?;
        Ok(on_line!(&self.members[r.member].line, l => l.engine()))
    }

    /// The caller's line `line` (from 1).
    fn line_ref(&self, line: usize) -> Result<LineRef, SystemError> {
        if line < 1 || line > self.lines.len() {
            return Err(SystemError::Argument(format!(
                "line {line}: the system has lines 1 to {}",
                self.lines.len()
            )));
        }
        Ok(self.lines[line - 1])
    }

    /// The warnings given since the last call: a MoorDyn file's ignored settings, a coupled
    /// point leaving its line's plane.
    pub fn take_warnings(&mut self) -> Vec<String> {
        std::mem::take(&mut self.warnings)
    }

    fn check_len(&self, what: &str, values: &[f64]) -> Result<(), SystemError> {
        if values.len() != 3 * self.points {
            return Err(SystemError::Argument(format!(
                "{what} has {} values, the system's {} coupled points need {}",
                values.len(),
                self.points,
                3 * self.points
            )));
        }
        Ok(())
    }

    /// The member `k`'s line number for messages, when the system has several members.
    fn line_of(&self, k: usize) -> Option<usize> {
        if self.members.len() == 1 {
            return None;
        }
        self.lines.iter().position(|l| l.member == k).map(|i| i + 1)
    }

    /// The static state at t = 0 with the coupled points at `x` and velocities `xd` (3
    /// values per point each): each line's static shape with its point there ([`CoupledLine::init`]).
    pub fn init(&mut self, x: &[f64], xd: &[f64]) -> Result<(), SystemError> {
        self.init_with_acceleration(x, xd, None)
    }

    /// [`CoupledSystem::init`] with the coupled points' accelerations at t = 0 (the first
    /// step's paths then quintic, [`CoupledLine::init_with_acceleration`]).
    pub fn init_with_acceleration(
        &mut self,
        x: &[f64],
        xd: &[f64],
        xdd: Option<&[f64]>,
    ) -> Result<(), SystemError> {
        self.check_len("x", x)?;
        self.check_len("xd", xd)?;
        if let Some(a) = xdd {
            self.check_len("xdd", a)?;
        }
        let mut fresh = Vec::with_capacity(self.members.len());
        for (k, m) in self.members.iter().enumerate() {
            let mut line = m.line.clone();
            let (q, _) = m.plane.to_scene(point3(x, m.point));
            let (v, _) = m.plane.vector_to_scene(point3(xd, m.point));
            let a = xdd.map(|a| m.plane.vector_to_scene(point3(a, m.point)).0);
            on_line!(&mut line, l => l.init_with_acceleration(q, v, a).map(|_| ()))
                .map_err(|e| coupling(self.line_of(k), e))?;
            fresh.push(line);
        }
        for (m, line) in self.members.iter_mut().zip(fresh) {
            m.line = line;
            m.out_of_plane = 0.0;
            m.warned = false;
            on_line!(&m.line, l => l.positions(&mut m.nodes)).expect("initialised");
            let n = m.nodes.len() - 1;
            // The span: the coupled point's horizontal distance from the other end.
            m.span = (m.nodes[n][0] - m.nodes[0][0]).abs();
            let (_, w) = m.in_plane(point3(x, m.point));
            self.warnings.extend(w);
        }
        Ok(())
    }

    /// Advances every line from `t` to `t + dt`, the coupled points reaching `x`, `xd` (and
    /// `xdd`) there (3 values per point each); writes the force of the lines on each point
    /// into `f` (3 values per point, N). A step again with the last step's start repeats it
    /// ([`CoupledLine::step`]). Allocation-free when no event or warning occurs.
    pub fn step(
        &mut self,
        t: f64,
        dt: f64,
        x: &[f64],
        xd: &[f64],
        xdd: Option<&[f64]>,
        f: &mut [f64],
    ) -> Result<(), SystemError> {
        self.check_len("x", x)?;
        self.check_len("xd", xd)?;
        if let Some(a) = xdd {
            self.check_len("xdd", a)?;
        }
        if f.len() != 3 * self.points {
            return Err(SystemError::Argument(format!(
                "f has room for {} values, the system's {} coupled points need {}",
                f.len(),
                self.points,
                3 * self.points
            )));
        }
        let mut failure = None;
        for k in 0..self.members.len() {
            let m = &mut self.members[k];
            let (warned, out_of_plane) = (m.warned, m.out_of_plane);
            let (q, warning) = m.in_plane(point3(x, m.point));
            let (v, _) = m.plane.vector_to_scene(point3(xd, m.point));
            let acc = xdd.map(|a| m.plane.vector_to_scene(point3(a, m.point)).0);
            match on_line!(&mut m.line, l => l.step(t, dt, q, v, acc)) {
                Ok(out) => {
                    m.force = out.force;
                    self.warnings.extend(warning);
                }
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
            // The lines that stepped go back to where they were (their warnings with them:
            // they are given again when the step is).
            for m in &mut self.members[..k] {
                on_line!(&mut m.line, l => l.undo_step());
            }
            return Err(coupling(self.line_of(k), e));
        }
        f.fill(0.0);
        for m in &self.members {
            let g = m.plane.vector_to_global(m.force);
            for (i, c) in g.iter().enumerate() {
                f[3 * m.point + i] += c;
            }
        }
        Ok(())
    }

    /// The tensions at the ends of lines 1..=`out.len()`, in MoorDyn's `GetFASTtens`
    /// layout: per line the horizontal and vertical magnitudes of its force at end B (the
    /// fairlead end; for a TOML scene's line, the coupled end) and at end A (N). At a
    /// joint carrying a point body, a line's force is that on the first link beyond the
    /// joint (the pin force `forces.csv` reports there): it differs from the force on the
    /// line's own last link by the body's load.
    pub fn fast_tensions(&self, out: &mut [[f64; 4]]) -> Result<(), SystemError> {
        if out.is_empty() || out.len() > self.lines.len() {
            return Err(SystemError::Argument(format!(
                "n_lines must be in 1..={} (the system's lines), got {}",
                self.lines.len(),
                out.len()
            )));
        }
        let mut forces: Vec<Vec<[f64; 2]>> = Vec::with_capacity(self.members.len());
        for (k, m) in self.members.iter().enumerate() {
            let mut f = vec![[0.0; 2]; m.nodes.len()];
            on_line!(&m.line, l => l.pin_forces(&mut f))
                .map_err(|e| coupling(self.line_of(k), e))?;
            forces.push(f);
        }
        for (o, r) in out.iter_mut().zip(&self.lines) {
            let f = &forces[r.member];
            let (first, last) = (r.first_node, r.first_node + r.links);
            let (a, b) = if self.members.len() == 1 && self.lines.len() == 1 {
                // A scene's line: the fairlead is the coupled end.
                match on_line!(&self.members[0].line, l => l.side()) {
                    Side::Right => (first, last),
                    Side::Left => (last, first),
                }
            } else if r.reversed {
                (last, first)
            } else {
                (first, last)
            };
            *o = [f[b][0].abs(), f[b][1].abs(), f[a][0].abs(), f[a][1].abs()];
        }
        Ok(())
    }

    /// The position of node `node` of line `line` at the system's time (m, z up). For a
    /// TOML scene: line 1, nodes 0 (the scene's left end) to N. For a MoorDyn file: its
    /// line IDs, nodes 0 (end A) to NumSegs (end B), as MoorDyn numbers them.
    pub fn node_position(&self, line: usize, node: usize) -> Result<[f64; 3], SystemError> {
        let r = self.line_ref(line)?;
        if node > r.links {
            return Err(SystemError::Argument(format!(
                "node {node}: line {line} has nodes 0 to {}",
                r.links
            )));
        }
        let m = &self.members[r.member];
        let mut nodes = m.nodes.clone();
        on_line!(&m.line, l => l.positions(&mut nodes))
            .map_err(|e| coupling(self.line_of(r.member), e))?;
        let k = if r.reversed {
            r.first_node + r.links - node
        } else {
            r.first_node + node
        };
        Ok(m.plane.to_global(nodes[k]))
    }

    /// The system's state: its one line's ([`CoupledLine::to_bytes`]), or a header, the
    /// number of lines (u32, little-endian) and each line's state after its length (u64,
    /// little-endian).
    pub fn to_bytes(&self) -> Result<Vec<u8>, SystemError> {
        if let [m] = self.members.as_slice() {
            return on_line!(&m.line, l => l.to_bytes()).map_err(|e| coupling(None, e));
        }
        let mut out = SYSTEM_MAGIC.to_vec();
        out.extend_from_slice(&(self.members.len() as u32).to_le_bytes());
        for (k, m) in self.members.iter().enumerate() {
            let b =
                on_line!(&m.line, l => l.to_bytes()).map_err(|e| coupling(self.line_of(k), e))?;
            out.extend_from_slice(&(b.len() as u64).to_le_bytes());
            out.extend_from_slice(&b);
        }
        Ok(out)
    }

    /// Takes back a state from [`CoupledSystem::to_bytes`] of a system of the same file;
    /// refused, with the system unchanged, as [`CoupledLine::from_bytes`] refuses.
    pub fn from_bytes(&mut self, bytes: &[u8]) -> Result<(), SystemError> {
        let parts = split_states(bytes, self.members.len()).map_err(|e| coupling(None, e))?;
        let mut fresh = Vec::with_capacity(self.members.len());
        for (k, (m, part)) in self.members.iter().zip(&parts).enumerate() {
            let mut line = m.line.clone();
            on_line!(&mut line, l => l.from_bytes(part))
                .map_err(|e| coupling(self.line_of(k), e))?;
            fresh.push(line);
        }
        for (m, line) in self.members.iter_mut().zip(fresh) {
            m.line = line;
        }
        Ok(())
    }
}

fn coupling(line: Option<usize>, source: CouplingError) -> SystemError {
    SystemError::Coupling { line, source }
}

/// The lines' states in `bytes` (from [`CoupledSystem::to_bytes`] of `count` lines).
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
