//! `moorchain._moorchain`: the Rust side of the Python package (PyO3). The Python package
//! `moorchain` (python/moorchain/__init__.py) wraps these in its public names.
//!
//! * `_Scene`: a scene's TOML text, validated as `chain` validates it (from a file, a
//!   string or a MoorDyn file's line; with dotted-key overrides); `run` runs it through
//!   `chain_cli::run_scene`, the command's own pipeline, into a folder and reads the files
//!   back, so the numbers are the command's to the last bit (written with Rust's shortest
//!   round-trip formatting, read back exactly).
//! * `_Line`: `chain_core::system::CoupledSystem`, the coupling API of the C ABI.
//! * `catenary`, `catenary_links`: the continuous and the discrete statics.
//!
//! The GIL is released while a run or a step computes (`Python::detach`).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict, PyList};

use chain_core::scene::{Scene, parse_scene, with_overrides};
use chain_core::system::{CoupledSystem, SystemError};

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A scene: its TOML text and the name of the file it came from.
#[pyclass(module = "moorchain._moorchain", frozen)]
struct _Scene {
    text: String,
    name: String,
}

impl _Scene {
    fn checked(text: String, name: String) -> PyResult<Self> {
        parse_scene(&text).map_err(|e| value_error(format!("{name}: {e}")))?;
        Ok(Self { text, name })
    }
}

fn read(path: &str) -> PyResult<String> {
    std::fs::read_to_string(path)
        .map_err(|e| value_error(format!("{path}: cannot read the scene: {e}")))
}

/// A Python value as a TOML value (bool, int, float, str, or a list of them).
fn toml_value(v: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
    if let Ok(b) = v.extract::<bool>() {
        return Ok(toml::Value::Boolean(b));
    }
    if let Ok(i) = v.extract::<i64>() {
        return Ok(toml::Value::Integer(i));
    }
    if let Ok(f) = v.extract::<f64>() {
        return Ok(toml::Value::Float(f));
    }
    if let Ok(s) = v.extract::<String>() {
        return Ok(toml::Value::String(s));
    }
    if let Ok(items) = v.cast::<PyList>() {
        return items
            .iter()
            .map(|item| toml_value(&item, key))
            .collect::<PyResult<Vec<_>>>()
            .map(toml::Value::Array);
    }
    Err(value_error(format!(
        "{key}: a scene value is a bool, a number, a string or a list of them, got {}",
        v.get_type().name()?
    )))
}

/// A unique folder for a run without `out`, removed after it is read.
fn scratch_dir() -> PathBuf {
    static COUNT: AtomicU64 = AtomicU64::new(0);
    std::env::temp_dir().join(format!(
        "moorchain-{}-{}",
        std::process::id(),
        COUNT.fetch_add(1, Ordering::Relaxed)
    ))
}

/// A CSV file `chain run` wrote, read back ([`chain_cli::read_output`]).
fn read_csv(path: &Path) -> PyResult<Option<chain_cli::Table>> {
    chain_cli::read_output(path)
        .map_err(|e| PyRuntimeError::new_err(format!("{}: {e}", path.display())))
}

fn numbers(rows: &[Vec<String>], skip: usize) -> PyResult<Vec<f64>> {
    let mut out = Vec::with_capacity(rows.len() * rows.first().map_or(0, |r| r.len()));
    for r in rows {
        for w in r.iter().skip(skip) {
            out.push(w.parse::<f64>().map_err(|e| {
                PyRuntimeError::new_err(format!("an output value '{w}' is not a number: {e}"))
            })?);
        }
    }
    Ok(out)
}

/// An array of `values` shaped `shape`.
fn array<'py>(py: Python<'py>, values: Vec<f64>, shape: &[usize]) -> PyResult<Bound<'py, PyAny>> {
    Ok(PyArray1::from_vec(py, values).reshape(shape)?.into_any())
}

#[pymethods]
impl _Scene {
    #[staticmethod]
    fn from_toml(path: &str) -> PyResult<Self> {
        Self::checked(read(path)?, path.to_string())
    }

    #[staticmethod]
    fn from_str(text: &str) -> PyResult<Self> {
        Self::checked(text.to_string(), "<string>".into())
    }

    #[staticmethod]
    fn from_moordyn(path: &str, line: usize) -> PyResult<Self> {
        let text = read(path)?;
        let system = chain_core::moordyn::read_moordyn(&text)
            .map_err(|e| value_error(format!("{path}: {e}")))?;
        let chain = system
            .chains
            .iter()
            .find(|c| c.parts.iter().any(|p| p.id == line))
            .ok_or_else(|| {
                value_error(format!(
                    "{path}: no line {line} (the file has lines 1 to {})",
                    system.chains.iter().map(|c| c.parts.len()).sum::<usize>()
                ))
            })?;
        Self::checked(chain.toml(path), path.to_string())
    }

    /// The scene with `overrides` ((dotted key, value) pairs) set.
    fn with_overrides(&self, overrides: Vec<(String, Bound<'_, PyAny>)>) -> PyResult<Self> {
        let values = overrides
            .iter()
            .map(|(k, v)| toml_value(v, k).map(|t| (k.clone(), t)))
            .collect::<PyResult<Vec<_>>>()?;
        let text = with_overrides(&self.text, &values)
            .map_err(|e| value_error(format!("{}: {e}", self.name)))?;
        Ok(Self {
            text,
            name: self.name.clone(),
        })
    }

    #[getter]
    fn text(&self) -> &str {
        &self.text
    }

    #[getter]
    fn name(&self) -> &str {
        &self.name
    }

    /// Runs the scene as `chain run` does, into `out` (or a folder removed afterwards),
    /// and returns what the files hold: a dict of numpy arrays, the events, the summary's
    /// JSON text, whether it completed and its error.
    #[pyo3(signature = (duration=None, out=None))]
    fn run<'py>(
        &self,
        py: Python<'py>,
        duration: Option<f64>,
        out: Option<PathBuf>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let scene: Scene =
            parse_scene(&self.text).map_err(|e| value_error(format!("{}: {e}", self.name)))?;
        let keep = out.is_some();
        let dir = out.unwrap_or_else(scratch_dir);
        let args = chain_cli::RunArgs {
            scene: PathBuf::from(&self.name),
            out: dir.clone(),
            duration,
            progress: false,
            engine: chain_cli::Engine::Auto,
            report: keep,
        };
        let name = self.name.clone();
        let outcome = py.detach(|| chain_cli::run_scene(&scene, &name, &args, Instant::now()));
        let outcome = match outcome {
            Ok(o) => o,
            Err(e) => {
                if !keep {
                    let _ = std::fs::remove_dir_all(&dir);
                }
                return Err(value_error(e));
            }
        };
        let result = PyDict::new(py);
        let n = scene.model.chain.links;
        // Coordinates per node: x, y in the plane; x, y, z in space.
        let d = scene.model.dimension();
        let read_all = || -> PyResult<()> {
            let (_, nodes) = read_csv(&dir.join("nodes.csv"))?.unwrap_or_default();
            let (_, forces) = read_csv(&dir.join("forces.csv"))?.unwrap_or_default();
            let rows = nodes.len().min(forces.len());
            let t: Vec<f64> = numbers(&nodes[..rows], 0)?
                .chunks(d * (n + 1) + 1)
                .map(|r| r[0])
                .collect();
            result.set_item("t", PyArray1::from_vec(py, t))?;
            result.set_item(
                "nodes",
                array(py, numbers(&nodes[..rows], 1)?, &[rows, n + 1, d])?,
            )?;
            result.set_item(
                "forces",
                array(py, numbers(&forces[..rows], 1)?, &[rows, n + 1, d])?,
            )?;
            for (file, key, skip, width) in [
                ("tensions.csv", "tensions", 1, n),
                ("reactions.csv", "reactions", 1, n + 1),
                ("slack.csv", "slack", 2, n),
            ] {
                if let Some((_, r)) = read_csv(&dir.join(file))? {
                    let m = r.len().min(rows);
                    result.set_item(key, array(py, numbers(&r[..m], skip)?, &[m, width])?)?;
                }
            }
            let events = PyList::empty(py);
            if let Some((header, rows)) = read_csv(&dir.join("events.csv"))? {
                for r in rows {
                    let e = PyDict::new(py);
                    for (k, w) in header.iter().zip(&r) {
                        match (k.as_str(), w.parse::<f64>()) {
                            // An empty field: no value (elastic_peak without EA).
                            (_, Err(_)) if w.is_empty() => e.set_item(k, py.None())?,
                            ("kind", _) | (_, Err(_)) => e.set_item(k, w)?,
                            ("index", Ok(v)) => e.set_item(k, v as i64)?,
                            (_, Ok(v)) => e.set_item(k, v)?,
                        }
                    }
                    events.append(e)?;
                }
            }
            result.set_item("events", events)?;
            Ok(())
        };
        let read = read_all();
        if !keep {
            let _ = std::fs::remove_dir_all(&dir);
        }
        read?;
        result.set_item("summary", outcome.summary.to_string())?;
        result.set_item("completed", outcome.completed)?;
        result.set_item("error", outcome.error)?;
        Ok(result)
    }
}

/// A bad file, scene or argument: `ValueError`; a refused or failed step: `RuntimeError`.
fn system_error(e: SystemError) -> PyErr {
    use chain_core::coupling::CouplingError;
    match &e {
        SystemError::File(_)
        | SystemError::Argument(_)
        | SystemError::Coupling {
            source: CouplingError::NotCoupled | CouplingError::Initial(_),
            ..
        } => value_error(e),
        SystemError::Coupling { .. } => PyRuntimeError::new_err(e.to_string()),
    }
}

/// The coupled lines of a scene or a MoorDyn file (`chain_core::system::CoupledSystem`).
#[pyclass(module = "moorchain._moorchain")]
struct _Line {
    /// Each line on a generated kernel where one fits its size and effects.
    system: CoupledSystem<generated::AnyKernel>,
}

fn values(a: &PyReadonlyArray1<'_, f64>) -> PyResult<Vec<f64>> {
    Ok(a.as_slice()
        .map_err(|_| value_error("a coordinate array must be contiguous"))?
        .to_vec())
}

#[pymethods]
impl _Line {
    #[new]
    fn new(text: &str, name: &str) -> PyResult<Self> {
        let mut system = CoupledSystem::from_text_in(name, text, &generated::Catalogue)
            .map_err(system_error)?;
        for w in system.take_warnings() {
            eprintln!("warning: {name}: {w}");
        }
        Ok(Self { system })
    }

    #[getter]
    fn coupled_points(&self) -> usize {
        self.system.coupled_points()
    }

    #[getter]
    fn lines(&self) -> usize {
        self.system.lines()
    }

    #[pyo3(signature = (line=1))]
    fn engine(&self, line: usize) -> PyResult<String> {
        self.system
            .engine(line)
            .map(str::to_string)
            .map_err(system_error)
    }

    #[pyo3(signature = (x, xd, xdd=None))]
    fn init(
        &mut self,
        x: PyReadonlyArray1<'_, f64>,
        xd: PyReadonlyArray1<'_, f64>,
        xdd: Option<PyReadonlyArray1<'_, f64>>,
    ) -> PyResult<()> {
        let (x, xd) = (values(&x)?, values(&xd)?);
        let xdd = xdd.map(|a| values(&a)).transpose()?;
        self.system
            .init_with_acceleration(&x, &xd, xdd.as_deref())
            .map_err(system_error)
    }

    #[pyo3(signature = (t, dt, x, xd, xdd=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        dt: f64,
        x: PyReadonlyArray1<'py, f64>,
        xd: PyReadonlyArray1<'py, f64>,
        xdd: Option<PyReadonlyArray1<'py, f64>>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let (x, xd) = (values(&x)?, values(&xd)?);
        let xdd = xdd.map(|a| values(&a)).transpose()?;
        let mut f = vec![0.0; 3 * self.system.coupled_points()];
        let system = &mut self.system;
        py.detach(|| system.step(t, dt, &x, &xd, xdd.as_deref(), &mut f))
            .map_err(system_error)?;
        for w in self.system.take_warnings() {
            eprintln!("warning: {w}");
        }
        Ok(PyArray1::from_vec(py, f))
    }

    fn checkpoint(&self) -> Self {
        Self {
            system: self.system.clone(),
        }
    }

    fn restore(&mut self, checkpoint: &Self) {
        self.system = checkpoint.system.clone();
    }

    fn to_bytes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        let b = self.system.to_bytes().map_err(system_error)?;
        Ok(PyBytes::new(py, &b))
    }

    #[allow(clippy::wrong_self_convention)] // the Python API's name, as the Rust API's
    fn from_bytes(&mut self, data: &[u8]) -> PyResult<()> {
        self.system.from_bytes(data).map_err(system_error)
    }

    /// Node positions of `line` (MoorDyn's numbering; 1 for a scene), (nodes, 3), z up.
    #[pyo3(signature = (line=1))]
    fn positions<'py>(&self, py: Python<'py>, line: usize) -> PyResult<Bound<'py, PyAny>> {
        let mut out = Vec::new();
        let mut node = 0;
        loop {
            match self.system.node_position(line, node) {
                Ok(p) => out.extend_from_slice(&p),
                Err(SystemError::Argument(_)) if node > 0 => break,
                Err(e) => return Err(system_error(e)),
            }
            node += 1;
        }
        let rows = out.len() / 3;
        array(py, out, &[rows, 3])
    }

    /// Per line the fairlead's and the anchor's horizontal and vertical tension
    /// magnitudes (lines, 4): MoorDyn's `GetFASTtens` layout.
    fn tensions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let mut out = vec![[0.0; 4]; self.system.lines()];
        self.system.fast_tensions(&mut out).map_err(system_error)?;
        let flat: Vec<f64> = out.iter().flatten().copied().collect();
        array(py, flat, &[out.len(), 4])
    }
}

/// The continuous inextensible catenary from end A to end B (`XF` across, `ZF` up), in
/// MoorPy's `catenary` order and signs: (HA, VA, HB, VB, info), the forces of the line on
/// its ends, positive up; info holds HF, VF (end B's tension components) and LBot (the
/// length lying on a seabed at end A's height, when `seabed`).
#[pyfunction]
#[pyo3(signature = (XF, ZF, L, W, seabed=false))]
#[allow(non_snake_case)]
fn catenary<'py>(
    py: Python<'py>,
    XF: f64,
    ZF: f64,
    L: f64,
    W: f64,
    seabed: bool,
) -> PyResult<(f64, f64, f64, f64, Bound<'py, PyDict>)> {
    use chain_core::statics::{continuous_catenary, seabed_catenary};
    let info = PyDict::new(py);
    let hanging = continuous_catenary(L, W, XF, ZF).map_err(value_error)?;
    // On a seabed at end A's height the cable lies on it when, hanging free, it would
    // leave A downwards.
    if seabed && hanging.vertical_a < 0.0 {
        let s = seabed_catenary(L, W, XF, ZF).map_err(value_error)?;
        info.set_item("HF", s.horizontal)?;
        info.set_item("VF", s.vertical)?;
        info.set_item("LBot", s.lying)?;
        return Ok((s.horizontal, 0.0, -s.horizontal, -s.vertical, info));
    }
    let h = hanging.horizontal;
    info.set_item("HF", h)?;
    info.set_item("VF", hanging.vertical_b)?;
    info.set_item("LBot", 0.0)?;
    Ok((h, hanging.vertical_a, -h, -hanging.vertical_b, info))
}

/// The discrete statics of `N` uniform links (weight `W` per unit length) from end A at
/// (0, 0) to end B at (`XF`, `ZF`), with the links near A lying on a seabed at A's height
/// when `seabed` and the hanging shape would reach below it: (HA, VA, HB, VB, info), the
/// forces of the chain on its ends as `catenary` gives them; info holds the nodes
/// ((N + 1, 2) array), the pin forces ((N + 1, 2), the seed's convention) and LBot.
#[pyfunction]
#[pyo3(signature = (XF, ZF, L, W, N, seabed=false))]
#[allow(non_snake_case)]
fn catenary_links<'py>(
    py: Python<'py>,
    XF: f64,
    ZF: f64,
    L: f64,
    W: f64,
    N: usize,
    seabed: bool,
) -> PyResult<(f64, f64, f64, f64, Bound<'py, PyDict>)> {
    use chain_core::model::Chain;
    use chain_core::statics::{catenary, seabed_statics};
    if N < 2 {
        return Err(value_error(format!("N must be at least 2, got {N}")));
    }
    let chain = Chain {
        links: N,
        length: L,
        mass_per_length: W / 9.81,
        gravity: 9.81,
    };
    let (left, right) = ([0.0, 0.0], [XF, ZF]);
    let hanging = catenary(&chain, left, right).map_err(value_error)?;
    let below = hanging.nodes.iter().any(|p| p[1] < -1e-9 * L);
    let (nodes, forces, lying) = if seabed && below {
        let s = seabed_statics(&chain, left, right).map_err(value_error)?;
        let mut nodes = s.nodes;
        for q in nodes.iter_mut().take(s.touchdown + 1) {
            q[1] = 0.0;
        }
        (nodes, s.pin_forces, s.touchdown as f64 * L / N as f64)
    } else {
        (hanging.nodes, hanging.pin_forces, 0.0)
    };
    let info = PyDict::new(py);
    let flat = |v: &[[f64; 2]]| v.iter().flatten().copied().collect::<Vec<f64>>();
    info.set_item("nodes", array(py, flat(&nodes), &[N + 1, 2])?)?;
    info.set_item("pin_forces", array(py, flat(&forces), &[N + 1, 2])?)?;
    info.set_item("LBot", lying)?;
    let [ha, va] = forces[0];
    let [hb, vb] = forces[N];
    Ok((ha, va, -hb, -vb, info))
}

fn manifest(path: &str) -> PyResult<chain_core::batch::Manifest> {
    chain_core::batch::read_manifest(Path::new(path)).map_err(value_error)
}

/// The cases of the manifest at `path`: (index, id, name) each, in its order.
#[pyfunction]
fn batch_cases(path: &str) -> PyResult<Vec<(usize, String, String)>> {
    Ok(manifest(path)?
        .cases
        .into_iter()
        .map(|c| (c.index, c.id, c.name))
        .collect())
}

/// Runs case `index` of the manifest at `path` into `out/<id>/` (or reads its row back
/// when it is finished there), the GIL released; its row as JSON text.
#[pyfunction]
fn run_case(py: Python<'_>, path: &str, index: usize, out: &str) -> PyResult<String> {
    let m = manifest(path)?;
    let case = m
        .cases
        .get(index)
        .ok_or_else(|| {
            value_error(format!(
                "{path}: no case {index} (it has {})",
                m.cases.len()
            ))
        })?
        .clone();
    let out = PathBuf::from(out);
    let row = py.detach(|| chain_cli::batch::run_case(&m, &case, &out));
    serde_json::to_string(&row).map_err(|e| PyRuntimeError::new_err(e.to_string()))
}

/// Runs every case of the manifest at `path` on `jobs` threads (None: the machine's cores),
/// as `chain batch` does, the GIL released; the rows as JSON texts.
#[pyfunction]
#[pyo3(signature = (path, out, jobs=None))]
fn run_batch(py: Python<'_>, path: &str, out: &str, jobs: Option<usize>) -> PyResult<Vec<String>> {
    let args = chain_cli::batch::BatchArgs {
        manifest: PathBuf::from(path),
        out: PathBuf::from(out),
        jobs,
        shard: None,
    };
    let done = py
        .detach(|| chain_cli::batch::run_batch(&args))
        .map_err(value_error)?;
    done.rows
        .iter()
        .map(|r| serde_json::to_string(r).map_err(|e| PyRuntimeError::new_err(e.to_string())))
        .collect()
}

/// `cases.csv`'s text for the manifest at `path` and rows (JSON texts from `run_case`).
#[pyfunction]
fn cases_csv(path: &str, rows: Vec<String>) -> PyResult<String> {
    let m = manifest(path)?;
    let rows = rows
        .iter()
        .map(|r| serde_json::from_str(r).map_err(value_error))
        .collect::<PyResult<Vec<chain_cli::batch::CaseRow>>>()?;
    Ok(chain_cli::batch::cases_csv(&m, &rows))
}

#[pymodule]
fn _moorchain(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<_Scene>()?;
    m.add_class::<_Line>()?;
    m.add_function(wrap_pyfunction!(catenary, m)?)?;
    m.add_function(wrap_pyfunction!(catenary_links, m)?)?;
    m.add_function(wrap_pyfunction!(batch_cases, m)?)?;
    m.add_function(wrap_pyfunction!(run_case, m)?)?;
    m.add_function(wrap_pyfunction!(run_batch, m)?)?;
    m.add_function(wrap_pyfunction!(cases_csv, m)?)?;
    m.add("RESULT_COLUMNS", chain_cli::batch::RESULT_COLUMNS.to_vec())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
