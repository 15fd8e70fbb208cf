//! Scene files (TOML): parsing and validation into a [`Model`] and run settings.
//!
//! Every error names the key it is about and the reason, on one line.

use serde::{Deserialize, Serialize};

use crate::expr::Expr;
use crate::model::{
    AddedMass, Chain, Current, Drag, EndMotion, LinkLoad, Model, Physics, PointBody, Seabed,
    Segment, Side, Slack, Water,
};
pub use crate::model::{InitialSpec, SceneError};
pub use crate::settings::{SolverSettings, Stepping};

pub use crate::numerics::MAX_TERMS;

/// An expression given as a TOML string or number.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(untagged)]
pub enum ExprText {
    Number(f64),
    Text(String),
}

impl ExprText {
    fn source(&self) -> String {
        match self {
            ExprText::Number(v) => format!("{v}"),
            ExprText::Text(s) => s.clone(),
        }
    }
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ChainSection {
    /// Number of links N (>= 2); absent when `[[segments]]` are given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub links: Option<i64>,
    /// Total length L (m); absent when `[[segments]]` are given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length: Option<f64>,
    /// Displaced volume per unit length (m^3/m), for buoyancy and added mass (default 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub displacement: Option<f64>,
    /// Hydrodynamic diameter (m), for drag.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub diameter: Option<f64>,
    /// Weight per unit length (N/m) under `gravity`; give this or `mass`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weight: Option<f64>,
    /// Mass per unit length (kg/m); give this or `weight` (needed when gravity is 0).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass: Option<f64>,
    /// Gravity (m/s^2), default 9.81.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity: Option<f64>,
    /// Axial stiffness EA (N) of the line the links stand for: not in the equations (links
    /// are inextensible), it turns each impact's velocity jump into an elastic peak
    /// tension ([`crate::snap_load`]); with segments, theirs where they give none.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axial_stiffness: Option<f64>,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct EndSection {
    /// Prescribed motion x(t), y(t) (m); absent for a free end. In the plane y is up.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x: Option<ExprText>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub y: Option<ExprText>,
    /// z(t) (m), up: given on both ends, it makes the scene one in space (x and y
    /// horizontal, gravity along -z).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub z: Option<ExprText>,
    /// `true`: this end moves freely (at most one end).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub free: Option<bool>,
    /// `true`: a host drives this end through the coupling API ([`crate::coupling`]); its
    /// `x`, `y` are its motion for `chain run` and its position at the start (at most one
    /// end).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coupled: Option<bool>,
}

/// One run of identical links (`[[segments]]`, from node 1 on).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentSection {
    /// Links in the segment (>= 1).
    pub links: i64,
    /// Length of the segment (m).
    pub length: f64,
    /// Weight per unit length (N/m) under the chain's gravity; or `mass`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub weight: Option<f64>,
    /// Mass per unit length (kg/m); or `weight`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass: Option<f64>,
    /// Displaced volume per unit length (m^3/m), default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub displacement: Option<f64>,
    /// Hydrodynamic diameter (m), for drag.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub diameter: Option<f64>,
    /// This segment's normal drag coefficient, in place of `drag.normal` (needs `[drag]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drag_normal: Option<f64>,
    /// This segment's tangential drag coefficient, in place of `drag.tangential`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drag_tangential: Option<f64>,
    /// This segment's added mass coefficient, in place of `added_mass.coefficient` (needs
    /// `[added_mass]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub added_mass: Option<f64>,
    /// This segment's axial stiffness EA (N), in place of `chain.axial_stiffness`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axial_stiffness: Option<f64>,
}

/// Morison drag (`[drag]`), with `[water]` and a diameter.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DragSection {
    /// Normal coefficient C_n (on the diameter), default 1.2.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normal: Option<f64>,
    /// Tangential coefficient C_t (on the perimeter pi d), default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tangential: Option<f64>,
}

/// A horizontal current (`[current]`), with `[drag]`.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CurrentSection {
    /// U(y, t) (m/s, towards +X): a number or an expression in `y` (m) and `t` (s).
    pub x: ExprText,
}

/// Still water (`[water]`): buoyancy on the links below `level`.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct WaterSection {
    /// Surface height (m), default 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub level: Option<f64>,
    /// Density (kg/m^3), default 1025.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub density: Option<f64>,
}

/// A flat seabed (`[seabed]`): one-sided contact of the nodes with y = height.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SeabedSection {
    /// Height of the bottom (m).
    pub height: f64,
}

/// Slack links (`[slack]`): links carry no compression and snap taut.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SlackSection {
    /// Coefficient of restitution of a snap, in 0..=1 (default 0: plastic).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub restitution: Option<f64>,
}

/// Normal added mass (`[added_mass]`), with `[water]`.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AddedMassSection {
    /// Ca: added mass per unit length Ca rho_w times the displaced area (default 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coefficient: Option<f64>,
}

/// A point body at a node (`[[points]]`): clump weight, buoy, applied force.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PointSection {
    /// Node (1..=N+1; not a prescribed end).
    pub node: i64,
    /// Mass (kg), default 0; its weight acts with the chain's gravity.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mass: Option<f64>,
    /// Displaced volume (m^3), default 0: buoyancy while the node is under water.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub volume: Option<f64>,
    /// Applied force (N) towards +X and +Y, expressions in t.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fx: Option<ExprText>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fy: Option<ExprText>,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct InitialSection {
    /// "catenary" (default) or "explicit".
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shape: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub x: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub y: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vx: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vy: Option<Vec<f64>>,
    /// In space: the nodes' z (up) and their z velocities.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub z: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vz: Option<Vec<f64>>,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SolverSection {
    /// Series orders M: orders j = 0..=M are solved each subinterval. Required with
    /// `step`; with `tolerance` it defaults to ceil(-ln(tolerance)/2 + 1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub terms: Option<i64>,
    /// Fixed subinterval length T (s). Give this or `tolerance`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step: Option<f64>,
    /// Local error tolerance (relative to the link length for positions and to the
    /// chain's force scale for pin forces): T is chosen per subinterval. Give this or
    /// `step`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tolerance: Option<f64>,
    /// Largest T (s) the tolerance-driven stepping may take (default: no cap).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_step: Option<f64>,
    /// Project each subinterval's starting positions and velocities onto the constraints
    /// (drift control; default true). `false` runs the seed's method as published.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub projection: Option<bool>,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    /// Simulated time (s).
    pub duration: f64,
    /// Output interval (s): rows at t = k * interval.
    pub interval: f64,
    /// Node whose displacements are plotted (1..=N+1), default 4 (or N+1 when smaller).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub node: Option<i64>,
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LoadSection {
    /// Links (1..=N) the load acts on; all links when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub links: Option<Vec<i64>>,
    /// Horizontal load per unit length (N/m), positive towards +X.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub q: Option<ExprText>,
    /// Vertical load per unit length (N/m), positive downwards like the weight.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p: Option<ExprText>,
    /// In space: the load per unit length (N/m) towards +x, +y and +z (up).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fx: Option<ExprText>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fy: Option<ExprText>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fz: Option<ExprText>,
}

/// The scene file as written (after TOML parsing, before validation).
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    pub chain: ChainSection,
    pub left: EndSection,
    pub right: EndSection,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial: Option<InitialSection>,
    pub solver: SolverSection,
    pub output: OutputSection,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub loads: Vec<LoadSection>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub segments: Vec<SegmentSection>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub water: Option<WaterSection>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub added_mass: Option<AddedMassSection>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub points: Vec<PointSection>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drag: Option<DragSection>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub current: Option<CurrentSection>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seabed: Option<SeabedSection>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub slack: Option<SlackSection>,
}

/// Most output rows a run may write: beyond this an interval is surely a mistake (the
/// files alone would pass a petabyte).
pub const MAX_ROWS: f64 = 1e9;

/// Checks that `duration / interval` rows stay below [`MAX_ROWS`].
pub fn check_rows(duration: f64, interval: f64) -> Result<(), String> {
    let rows = duration / interval;
    if rows <= MAX_ROWS {
        Ok(())
    } else {
        Err(format!(
            "an interval of {interval:e} s over {duration} s gives {rows:e} rows, more than {MAX_ROWS:e}; choose a longer output.interval"
        ))
    }
}

/// Smallest tolerance accepted: below it the residual checks meet round-off.
pub const MIN_TOLERANCE: f64 = 1e-15;

/// Series orders M that the tolerance-driven stepping uses when `solver.terms` is absent:
/// ceil(-ln(tol)/2 + 1) (Jorba and Zou 2005, Eq. 3.9), at least 2.
pub fn terms_for_tolerance(tolerance: f64) -> usize {
    ((-tolerance.ln() / 2.0 + 1.0).ceil() as usize).clamp(2, MAX_TERMS)
}

/// Output settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct OutputSettings {
    pub duration: f64,
    pub interval: f64,
    /// Zero-based node for the displacement plot.
    pub node: usize,
}

/// A validated scene.
#[derive(Clone, Debug)]
pub struct Scene {
    pub model: Model,
    pub initial: InitialSpec,
    pub solver: SolverSettings,
    pub output: OutputSettings,
    /// The file as read, for echoing in outputs.
    pub file: SceneFile,
}

/// The scene `text` with the keys in `overrides` set, each a dotted path into the file's
/// tables ("chain.links", "right.y", "segments.1.length" for the second `[[segments]]`),
/// creating tables that are missing; the result is validated as a scene file is, and its
/// text returned. An error names the key (the path that cannot be set) or the scene's
/// first invalid key, on one line.
pub fn with_overrides(
    text: &str,
    overrides: &[(String, toml::Value)],
) -> Result<String, SceneError> {
    let mut table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        SceneError::new("scene", format!("invalid TOML: {}", e.message().trim()))
    })?;
    for (key, value) in overrides {
        let parts: Vec<&str> = key.split('.').collect();
        if parts.iter().any(|p| p.is_empty()) {
            return Err(SceneError::new(
                key,
                "is not a dotted key (like chain.links)",
            ));
        }
        set_path(&mut table, &parts, 0, key, value.clone())?;
    }
    let out = toml::to_string(&table).map_err(|e| SceneError::new("scene", e.to_string()))?;
    parse_scene(&out)?;
    Ok(out)
}

/// Sets `parts[at..]` of `key` in `here` to `value`.
fn set_path(
    here: &mut toml::Table,
    parts: &[&str],
    at: usize,
    key: &str,
    value: toml::Value,
) -> Result<(), SceneError> {
    let name = parts[at];
    if at + 1 == parts.len() {
        here.insert(name.to_string(), value);
        return Ok(());
    }
    let so_far = parts[..=at].join(".");
    match here
        .entry(name.to_string())
        .or_insert_with(|| toml::Value::Table(toml::Table::new()))
    {
        toml::Value::Table(t) => set_path(t, parts, at + 1, key, value),
        toml::Value::Array(items) => {
            let count = items.len();
            let index = parts[at + 1].parse::<usize>().map_err(|_| {
                SceneError::new(
                    key,
                    format!("{so_far} is an array: give an entry's index, such as {so_far}.0"),
                )
            })?;
            if at + 2 == parts.len() {
                return Err(SceneError::new(
                    key,
                    format!("give a key of {so_far}.{index}, such as {so_far}.{index}.links"),
                ));
            }
            match items.get_mut(index) {
                Some(toml::Value::Table(t)) => set_path(t, parts, at + 2, key, value),
                _ => Err(SceneError::new(
                    key,
                    format!("{so_far} has {count} entries, no entry {index} to set"),
                )),
            }
        }
        _ => Err(SceneError::new(
            key,
            format!("{so_far} is a value, not a table"),
        )),
    }
}

/// Parses and validates a scene from TOML text.
pub fn parse_scene(text: &str) -> Result<Scene, SceneError> {
    let line_col = |offset: usize| {
        let before = &text[..offset.min(text.len())];
        let line = before.matches('\n').count() + 1;
        let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        (line, col)
    };
    let de = toml::de::Deserializer::parse(text).map_err(|e| {
        let at = e.span().map(|s| line_col(s.start));
        let msg = e.message().trim().to_string();
        match at {
            Some((l, c)) => SceneError::new(
                format!("line {l}, column {c}"),
                format!("invalid TOML: {msg}"),
            ),
            None => SceneError::new("scene", format!("invalid TOML: {msg}")),
        }
    })?;
    let file: SceneFile = serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.inner();
        let at = inner.span().map(|s| line_col(s.start));
        let msg = inner.message().trim().replace('\n', " ");
        let key = if path == "." || path.is_empty() {
            "scene".to_string()
        } else {
            path
        };
        match at {
            Some((l, _)) => SceneError::new(key, format!("{msg} (line {l})")),
            None => SceneError::new(key, msg),
        }
    })?;
    validate(file)
}

fn finite(key: &str, v: f64) -> Result<f64, SceneError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(SceneError::new(
            key,
            format!("must be a finite number, got {v}"),
        ))
    }
}

fn positive(key: &str, v: f64) -> Result<f64, SceneError> {
    finite(key, v)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(SceneError::new(key, format!("must be positive, got {v}")))
    }
}

fn expression(key: &str, e: &ExprText) -> Result<Expr, SceneError> {
    if let ExprText::Number(v) = e {
        finite(key, *v)?;
    }
    Expr::parse(&e.source(), &["t"])
        .map_err(|err| SceneError::new(key, format!("{err} in \"{}\"", e.source())))
}

fn node_list(key: &str, values: &[f64], n: usize) -> Result<Vec<f64>, SceneError> {
    if values.len() != n {
        return Err(SceneError::new(
            key,
            format!("needs {n} values (one per node), got {}", values.len()),
        ));
    }
    for (i, v) in values.iter().enumerate() {
        finite(&format!("{key}[{i}]"), *v)?;
    }
    Ok(values.to_vec())
}

/// A finite number, not negative.
fn non_negative(key: &str, v: f64) -> Result<f64, SceneError> {
    finite(key, v)?;
    if v < 0.0 {
        return Err(SceneError::new(
            key,
            format!("must not be negative, got {v}"),
        ));
    }
    Ok(v)
}

/// `v` when given, a finite number not negative; `default` when absent.
fn non_negative_or(key: &str, v: Option<f64>, default: f64) -> Result<f64, SceneError> {
    match v {
        None => Ok(default),
        Some(v) => non_negative(key, v),
    }
}

/// Checks a parsed scene file and builds the model and settings.
pub fn validate(file: SceneFile) -> Result<Scene, SceneError> {
    let gravity = gravity_of(&file.chain)?;
    let (chain, segments) = if file.segments.is_empty() {
        (uniform_chain(&file.chain, gravity)?, Vec::new())
    } else {
        segmented_chain(&file, gravity)?
    };
    let links = chain.links;
    let in_space = in_space(&file)?;
    let mut ends = EndRoles::default();
    let left = ends.end_section("left", &file.left, Side::Left)?;
    let right = ends.end_section("right", &file.right, Side::Right)?;
    let (water, added_mass) = water_sections(&file)?;
    let displacement = non_negative_or("chain.displacement", file.chain.displacement, 0.0)?;
    let diameter = non_negative_or("chain.diameter", file.chain.diameter, 0.0)?;
    let drag = drag_section(&file, water.is_some(), &segments, diameter)?;
    let current = current_section(&file, drag.is_some())?;
    let points = points_section(&file, links, ends.free)?;
    let (seabed, slack) = contact_sections(&file)?;
    let physics = Physics {
        segments,
        displacement,
        diameter,
        points,
        free_end: ends.free,
        water,
        added_mass,
        drag,
        current,
        seabed,
        slack,
    };

    let loads = loads_section(&file, links, in_space)?;
    let axial_stiffness = axial_stiffness_section(&file, links)?;

    let solver = solver_section(&file)?;
    let output = output_section(&file, links)?;
    let initial = initial_section(&file, links, in_space)?;
    Ok(Scene {
        model: Model {
            chain,
            left,
            right,
            loads,
            physics,
            coupled: ends.coupled,
            axial_stiffness,
        },
        initial,
        solver,
        output,
        file,
    })
}

/// Whether the scene is in space: both ends give `z` (x and y horizontal, z up). One end
/// with `z` and the other without is an error naming the missing key. A scene in space
/// has the seed's physics (self-weight, distributed loads, both ends prescribed): the
/// effects beyond it are refused in space, naming their key.
fn in_space(file: &SceneFile) -> Result<bool, SceneError> {
    let (l, r) = (&file.left, &file.right);
    let space = match (l.z.is_some(), r.z.is_some()) {
        (false, false) => return Ok(false),
        (true, true) => true,
        (true, false) | (false, true) => {
            let (with, without, end) = if l.z.is_some() {
                ("left", "right", r)
            } else {
                ("right", "left", l)
            };
            let key = if end.free == Some(true) {
                format!("{without}.free")
            } else {
                format!("{without}.z")
            };
            let message = if end.free == Some(true) {
                format!(
                    "{with}.z makes the scene one in space, where a free end is not available yet: prescribe {without}.x, {without}.y and {without}.z"
                )
            } else {
                format!(
                    "missing: {with}.z makes the scene one in space (x, y horizontal, z up), so {without} needs z too; or remove {with}.z for a planar scene"
                )
            };
            return Err(SceneError::new(key, message));
        }
    };
    let c = &file.chain;
    let effects = [
        ("segments", !file.segments.is_empty()),
        ("water", file.water.is_some()),
        ("added_mass", file.added_mass.is_some()),
        ("points", !file.points.is_empty()),
        ("drag", file.drag.is_some()),
        ("current", file.current.is_some()),
        ("seabed", file.seabed.is_some()),
        ("slack", file.slack.is_some()),
        ("chain.displacement", c.displacement.is_some()),
        ("chain.diameter", c.diameter.is_some()),
        ("left.coupled", l.coupled == Some(true)),
        ("right.coupled", r.coupled == Some(true)),
    ];
    if let Some((key, _)) = effects.iter().find(|(_, on)| *on) {
        return Err(SceneError::new(
            *key,
            "not available in a scene in space yet (its ends have z): a scene in space has self-weight and [[loads]] with both ends prescribed; remove it, or write the scene in the plane (no z)",
        ));
    }
    Ok(space)
}

/// `chain.gravity` (m/s^2): finite and not negative (it acts towards -Y), 9.81 when absent.
fn gravity_of(c: &ChainSection) -> Result<f64, SceneError> {
    match c.gravity {
        Some(g) => {
            finite("chain.gravity", g)?;
            if g < 0.0 {
                return Err(SceneError::new(
                    "chain.gravity",
                    format!("must not be negative (it acts towards -Y), got {g}"),
                ));
            }
            Ok(g)
        }
        None => Ok(9.81),
    }
}

/// The mass per unit length (kg/m) of `[chain]` or of a segment (`key`): its `mass`, or its
/// `weight` over `gravity` (not 0); one of the two, positive.
fn mass_per_length(
    key: &str,
    weight: Option<f64>,
    mass: Option<f64>,
    gravity: f64,
) -> Result<f64, SceneError> {
    match (weight, mass) {
        (Some(_), Some(_)) => Err(SceneError::new(
            format!("{key}.mass"),
            format!("give either {key}.weight or {key}.mass, not both"),
        )),
        (Some(w), None) => {
            positive(&format!("{key}.weight"), w)?;
            if gravity == 0.0 {
                return Err(SceneError::new(
                    format!("{key}.weight"),
                    format!("with gravity = 0 the weight gives no mass: give {key}.mass (kg/m)"),
                ));
            }
            Ok(w / gravity)
        }
        (None, Some(m)) => positive(&format!("{key}.mass"), m),
        (None, None) => Err(SceneError::new(
            format!("{key}.weight"),
            format!("missing: give {key}.weight (N/m) or {key}.mass (kg/m)"),
        )),
    }
}

/// `[chain]` of a uniform chain (no `[[segments]]`): its links (2..=1000000), length and
/// mass per unit length.
fn uniform_chain(c: &ChainSection, gravity: f64) -> Result<Chain, SceneError> {
    let links = match c.links {
        None => {
            return Err(SceneError::new(
                "chain.links",
                "missing: give chain.links (or [[segments]])",
            ));
        }
        Some(l) if l < 2 => {
            return Err(SceneError::new(
                "chain.links",
                format!("must be at least 2, got {l}"),
            ));
        }
        Some(l) if l > 1_000_000 => {
            return Err(SceneError::new(
                "chain.links",
                format!("must be at most 1000000, got {l}"),
            ));
        }
        Some(l) => l as usize,
    };
    let length = match c.length {
        None => {
            return Err(SceneError::new(
                "chain.length",
                "missing: give chain.length (m) (or [[segments]])",
            ));
        }
        Some(v) => positive("chain.length", v)?,
    };
    Ok(Chain {
        links,
        length,
        mass_per_length: mass_per_length("chain", c.weight, c.mass, gravity)?,
        gravity,
    })
}

/// `[[segments]]`: each segment, and the chain they make (its links, 2..=1000000 in all,
/// its length and its mean mass per unit length). `[chain]` then gives none of what the
/// segments give.
fn segmented_chain(file: &SceneFile, gravity: f64) -> Result<(Chain, Vec<Segment>), SceneError> {
    let c = &file.chain;
    for (key, given) in [
        ("chain.links", c.links.is_some()),
        ("chain.length", c.length.is_some()),
        ("chain.weight", c.weight.is_some()),
        ("chain.mass", c.mass.is_some()),
        ("chain.displacement", c.displacement.is_some()),
        ("chain.diameter", c.diameter.is_some()),
    ] {
        if given {
            return Err(SceneError::new(
                key,
                "with [[segments]] each segment gives its links, length and weight: remove it from [chain]",
            ));
        }
    }
    let mut segments = Vec::new();
    let (mut links, mut length, mut mass) = (0usize, 0.0, 0.0);
    for (i, seg) in file.segments.iter().enumerate() {
        let segment = segment_section(file, i, seg, gravity)?;
        links += segment.links;
        length += segment.length;
        mass += segment.mass_per_length * segment.length;
        segments.push(segment);
    }
    if links < 2 {
        return Err(SceneError::new(
            "segments",
            format!("the segments have {links} link in all; at least 2 are needed"),
        ));
    }
    if links > 1_000_000 {
        return Err(SceneError::new(
            "segments",
            format!("the segments have {links} links in all, more than 1000000"),
        ));
    }
    let chain = Chain {
        links,
        length,
        mass_per_length: mass / length,
        gravity,
    };
    Ok((chain, segments))
}

/// The `i`th `[[segments]]` entry: its links (1..=1000000), length, mass per unit length,
/// displacement and diameter, and its own coefficients (each needing its section).
fn segment_section(
    file: &SceneFile,
    i: usize,
    seg: &SegmentSection,
    gravity: f64,
) -> Result<Segment, SceneError> {
    let key = format!("segments[{i}]");
    if seg.links < 1 || seg.links > 1_000_000 {
        return Err(SceneError::new(
            format!("{key}.links"),
            format!("must be in 1..=1000000, got {}", seg.links),
        ));
    }
    let length = positive(&format!("{key}.length"), seg.length)?;
    let mu = mass_per_length(&key, seg.weight, seg.mass, gravity)?;
    let displacement = non_negative_or(&format!("{key}.displacement"), seg.displacement, 0.0)?;
    let diameter = non_negative_or(&format!("{key}.diameter"), seg.diameter, 0.0)?;
    let coefficient = |name: &str, v: Option<f64>, section: &str, on: bool| {
        let key = format!("{key}.{name}");
        match v {
            None => Ok(None),
            Some(_) if !on => Err(SceneError::new(
                &key,
                format!("a segment's coefficient needs [{section}]"),
            )),
            Some(v) => non_negative(&key, v).map(Some),
        }
    };
    let drag_on = file.drag.is_some();
    let added_mass_on = file.added_mass.is_some();
    Ok(Segment {
        links: seg.links as usize,
        length,
        mass_per_length: mu,
        displacement,
        diameter,
        drag_normal: coefficient("drag_normal", seg.drag_normal, "drag", drag_on)?,
        drag_tangential: coefficient("drag_tangential", seg.drag_tangential, "drag", drag_on)?,
        added_mass: coefficient("added_mass", seg.added_mass, "added_mass", added_mass_on)?,
    })
}

/// The ends found free and coupled as `[left]` and `[right]` are read (at most one each).
#[derive(Default)]
struct EndRoles {
    free: Option<Side>,
    coupled: Option<Side>,
}

impl EndRoles {
    /// `[left]` or `[right]` (`key`), the end on `side`: a coupled end (not also free), a
    /// free end (no motion), or a prescribed motion x(t), y(t).
    fn end_section(
        &mut self,
        key: &str,
        e: &EndSection,
        side: Side,
    ) -> Result<EndMotion, SceneError> {
        if e.coupled == Some(true) {
            if e.free == Some(true) {
                return Err(SceneError::new(
                    format!("{key}.coupled"),
                    "a coupled end is driven by the host, not free: remove coupled or free",
                ));
            }
            if self.coupled.is_some() {
                return Err(SceneError::new(
                    format!("{key}.coupled"),
                    "only one end may be coupled",
                ));
            }
            self.coupled = Some(side);
        }
        if e.free == Some(true) {
            return self.free_end(key, e, side);
        }
        prescribed_motion(key, e)
    }

    /// A free end (`key`) on `side`: no x or y given, and the other end not free.
    fn free_end(&mut self, key: &str, e: &EndSection, side: Side) -> Result<EndMotion, SceneError> {
        for (k, v) in [("x", &e.x), ("y", &e.y)] {
            if v.is_some() {
                return Err(SceneError::new(
                    format!("{key}.{k}"),
                    format!("a free end has no prescribed motion: remove {key}.{k} or {key}.free"),
                ));
            }
        }
        if self.free.is_some() {
            return Err(SceneError::new(
                format!("{key}.free"),
                "only one end may be free",
            ));
        }
        self.free = Some(side);
        // Never evaluated: the stepper solves for a free end's motion.
        let zero = Expr::parse("0", &["t"]).expect("constant expression");
        Ok(EndMotion {
            x: zero.clone(),
            y: zero,
            z: None,
        })
    }
}

/// The motion x(t), y(t) of the end `key`, both given as expressions in t.
fn prescribed_motion(key: &str, e: &EndSection) -> Result<EndMotion, SceneError> {
    let get = |k: &str, v: &Option<ExprText>| {
        v.as_ref()
            .ok_or_else(|| {
                SceneError::new(
                    format!("{key}.{k}"),
                    format!(
                        "missing: give {key}.x and {key}.y (the end's motion), or {key}.free = true"
                    ),
                )
            })
            .and_then(|e| expression(&format!("{key}.{k}"), e))
    };
    let z =
        e.z.as_ref()
            .map(|z| expression(&format!("{key}.z"), z))
            .transpose()?;
    Ok(EndMotion {
        x: get("x", &e.x)?,
        y: get("y", &e.y)?,
        z,
    })
}

/// `[drag]`: not with `[slack]`, and with `[water]` (`water`) and a hydrodynamic diameter
/// (the chain's `diameter`, or a segment's); its coefficients not negative, C_n 1.2 and
/// C_t 0 by default.
fn drag_section(
    file: &SceneFile,
    water: bool,
    segments: &[Segment],
    diameter: f64,
) -> Result<Option<Drag>, SceneError> {
    if file.slack.is_some() && file.drag.is_some() {
        return Err(SceneError::new(
            "slack",
            "slack links are not combined with [drag] (the tangential drag's shares at a slack link's nodes are not modelled)",
        ));
    }
    let Some(d) = &file.drag else {
        return Ok(None);
    };
    if !water {
        return Err(SceneError::new("drag", "needs [water] (its density)"));
    }
    let no_diameter = if segments.is_empty() {
        diameter == 0.0
    } else {
        segments.iter().all(|s| s.diameter == 0.0)
    };
    if no_diameter {
        return Err(SceneError::new(
            "drag",
            "needs a hydrodynamic diameter: give chain.diameter (or each segment's diameter)",
        ));
    }
    Ok(Some(Drag {
        normal: non_negative_or("drag.normal", d.normal, 1.2)?,
        tangential: non_negative_or("drag.tangential", d.tangential, 0.0)?,
    }))
}

/// `[current]`: with `[drag]` (`drag`); U a number, or an expression in y and t (uniform
/// when it is a constant).
fn current_section(file: &SceneFile, drag: bool) -> Result<Option<Current>, SceneError> {
    let Some(c) = &file.current else {
        return Ok(None);
    };
    if !drag {
        return Err(SceneError::new(
            "current",
            "acts through drag: needs [drag]",
        ));
    }
    Ok(Some(match &c.x {
        ExprText::Number(v) => Current::Uniform(finite("current.x", *v)?),
        ExprText::Text(src) => {
            let e = Expr::parse(src, &["y", "t"])
                .map_err(|err| SceneError::new("current.x", format!("{err} in \"{src}\"")))?;
            match e.constant_value() {
                Some(v) => Current::Uniform(finite("current.x", v)?),
                None => Current::Profile(e),
            }
        }
    }))
}

/// `[[points]]`: the point bodies at the nodes of a chain of `links` whose free end, if
/// any, is `free_end`.
fn points_section(
    file: &SceneFile,
    links: usize,
    free_end: Option<Side>,
) -> Result<Vec<PointBody>, SceneError> {
    let mut points = Vec::new();
    for (i, b) in file.points.iter().enumerate() {
        points.push(point_section(i, b, links, free_end)?);
    }
    Ok(points)
}

/// The `i`th `[[points]]` entry: at a node that is not a prescribed end, with a mass, a
/// volume (not negative) or a force.
fn point_section(
    i: usize,
    b: &PointSection,
    links: usize,
    free_end: Option<Side>,
) -> Result<PointBody, SceneError> {
    let key = format!("points[{i}]");
    if b.node < 1 || b.node > links as i64 + 1 {
        return Err(SceneError::new(
            format!("{key}.node"),
            format!("node {} is not in 1..={}", b.node, links + 1),
        ));
    }
    let node = (b.node - 1) as usize;
    let prescribed = (node == 0 && free_end != Some(Side::Left))
        || (node == links && free_end != Some(Side::Right));
    if prescribed {
        return Err(SceneError::new(
            format!("{key}.node"),
            format!(
                "node {} is a prescribed end: a body there moves with the end (include it in what drives the end)",
                b.node
            ),
        ));
    }
    let mass = non_negative_or(&format!("{key}.mass"), b.mass, 0.0)?;
    let volume = non_negative_or(&format!("{key}.volume"), b.volume, 0.0)?;
    let force = |k: &str, e: &Option<ExprText>| {
        e.as_ref()
            .map(|e| expression(&format!("{key}.{k}"), e))
            .transpose()
    };
    let fx = force("fx", &b.fx)?;
    let fy = force("fy", &b.fy)?;
    if mass == 0.0 && volume == 0.0 && fx.is_none() && fy.is_none() {
        return Err(SceneError::new(
            key,
            "a point body needs a mass, a volume or a force (fx, fy)",
        ));
    }
    Ok(PointBody {
        node,
        mass,
        volume,
        fx,
        fy,
    })
}

/// `chain.axial_stiffness` and the segments' own: EA of each link (N), or none when no
/// section gives one; with segments, each needs its own or the chain's.
fn axial_stiffness_section(file: &SceneFile, links: usize) -> Result<Option<Vec<f64>>, SceneError> {
    let chain = match file.chain.axial_stiffness {
        Some(v) => Some(positive("chain.axial_stiffness", v)?),
        None => None,
    };
    if file.segments.is_empty() {
        return Ok(chain.map(|ea| vec![ea; links]));
    }
    if chain.is_none() && file.segments.iter().all(|s| s.axial_stiffness.is_none()) {
        return Ok(None);
    }
    let mut per_link = Vec::with_capacity(links);
    for (i, seg) in file.segments.iter().enumerate() {
        let key = format!("segments[{i}].axial_stiffness");
        let ea = match (seg.axial_stiffness, chain) {
            (Some(v), _) => positive(&key, v)?,
            (None, Some(v)) => v,
            (None, None) => {
                return Err(SceneError::new(
                    key,
                    "missing: another segment gives an axial stiffness, so give this one's too (or chain.axial_stiffness for all)",
                ));
            }
        };
        per_link.extend(std::iter::repeat_n(ea, seg.links as usize));
    }
    Ok(Some(per_link))
}

/// `[water]` and `[added_mass]` (which needs water).
fn water_sections(file: &SceneFile) -> Result<(Option<Water>, Option<AddedMass>), SceneError> {
    let water = match &file.water {
        None => None,
        Some(w) => {
            let level = match w.level {
                Some(v) => finite("water.level", v)?,
                None => 0.0,
            };
            let density = match w.density {
                Some(v) => positive("water.density", v)?,
                None => 1025.0,
            };
            Some(Water { level, density })
        }
    };
    let added_mass = match &file.added_mass {
        None => None,
        Some(a) => {
            if water.is_none() {
                return Err(SceneError::new(
                    "added_mass",
                    "needs [water] (the added mass is that of the displaced water)",
                ));
            }
            let coefficient = non_negative_or("added_mass.coefficient", a.coefficient, 1.0)?;
            Some(AddedMass { coefficient })
        }
    };
    Ok((water, added_mass))
}

/// `[seabed]` and `[slack]`: the one-sided constraints.
fn contact_sections(file: &SceneFile) -> Result<(Option<Seabed>, Option<Slack>), SceneError> {
    let seabed = match &file.seabed {
        None => None,
        Some(b) => Some(Seabed {
            height: finite("seabed.height", b.height)?,
        }),
    };
    let slack = match &file.slack {
        None => None,
        Some(sl) => {
            let restitution = match sl.restitution {
                None => 0.0,
                Some(v) => {
                    finite("slack.restitution", v)?;
                    if !(0.0..=1.0).contains(&v) {
                        return Err(SceneError::new(
                            "slack.restitution",
                            format!("must be in 0..=1, got {v}"),
                        ));
                    }
                    v
                }
            };
            Some(Slack { restitution })
        }
    };
    Ok((seabed, slack))
}

/// `[[loads]]`: distributed loads on the links of a chain of `links`.
fn loads_section(
    file: &SceneFile,
    links: usize,
    in_space: bool,
) -> Result<Vec<LinkLoad>, SceneError> {
    let mut loads = Vec::new();
    for (i, l) in file.loads.iter().enumerate() {
        let key = format!("loads[{i}]");
        let ids = match &l.links {
            None => (0..links).collect::<Vec<_>>(),
            Some(list) => {
                if list.is_empty() {
                    return Err(SceneError::new(
                        format!("{key}.links"),
                        "must list at least one link",
                    ));
                }
                let mut ids = Vec::with_capacity(list.len());
                for &k in list {
                    if k < 1 || k > links as i64 {
                        return Err(SceneError::new(
                            format!("{key}.links"),
                            format!("link {k} is not in 1..={links}"),
                        ));
                    }
                    ids.push((k - 1) as usize);
                }
                ids.sort_unstable();
                if ids.windows(2).any(|w| w[0] == w[1]) {
                    return Err(SceneError::new(
                        format!("{key}.links"),
                        "lists a link more than once",
                    ));
                }
                ids
            }
        };
        let load = if in_space {
            space_load(&key, l, ids)?
        } else {
            plane_load(&key, l, ids)?
        };
        loads.push(load);
    }
    Ok(loads)
}

/// A planar scene's load `key` on the links `ids`: `q` and `p`, at least one.
fn plane_load(key: &str, l: &LoadSection, ids: Vec<usize>) -> Result<LinkLoad, SceneError> {
    for (k, v) in [("fx", &l.fx), ("fy", &l.fy), ("fz", &l.fz)] {
        if v.is_some() {
            return Err(SceneError::new(
                format!("{key}.{k}"),
                "fx, fy, fz are for scenes in space (ends with z); in the plane give q (towards +x) and p (downwards)",
            ));
        }
    }
    let get = |k: &str, v: &Option<ExprText>| {
        v.as_ref()
            .map(|e| expression(&format!("{key}.{k}"), e))
            .transpose()
    };
    let (q, p) = (get("q", &l.q)?, get("p", &l.p)?);
    if q.is_none() && p.is_none() {
        return Err(SceneError::new(key, "a load needs q or p"));
    }
    Ok(LinkLoad {
        links: ids,
        q,
        p,
        lateral: None,
        in_space: false,
    })
}

/// A scene in space's load `key` on the links `ids`: `fx`, `fy`, `fz` (towards +x, +y,
/// +z), at least one; `fz` is held negated, as the model's `p` (downwards).
fn space_load(key: &str, l: &LoadSection, ids: Vec<usize>) -> Result<LinkLoad, SceneError> {
    for (k, v) in [("q", &l.q), ("p", &l.p)] {
        if v.is_some() {
            return Err(SceneError::new(
                format!("{key}.{k}"),
                "in a scene in space give fx, fy and fz (N/m, towards +x, +y, +z); q and p are the plane's",
            ));
        }
    }
    let get = |k: &str, v: &Option<ExprText>| {
        v.as_ref()
            .map(|e| expression(&format!("{key}.{k}"), e))
            .transpose()
    };
    let (fx, fy, fz) = (get("fx", &l.fx)?, get("fy", &l.fy)?, get("fz", &l.fz)?);
    if fx.is_none() && fy.is_none() && fz.is_none() {
        return Err(SceneError::new(key, "a load needs fx, fy or fz"));
    }
    // Negation is exact: the series of -(fz) are those of fz negated, bit for bit.
    let p = fz
        .map(|e| {
            Expr::parse(&format!("-({})", e.source()), &["t"])
                .map_err(|err| SceneError::new(format!("{key}.fz"), err.to_string()))
        })
        .transpose()?;
    Ok(LinkLoad {
        links: ids,
        q: fx,
        p,
        lateral: fy,
        in_space: true,
    })
}

/// `[solver]`: the stepping (a fixed step or a tolerance, and what each needs), the number
/// of orders M and the drift control.
fn solver_section(file: &SceneFile) -> Result<SolverSettings, SceneError> {
    let solver = &file.solver;
    let stepping = match (solver.step, solver.tolerance) {
        (Some(_), Some(_)) => {
            return Err(SceneError::new(
                "solver.tolerance",
                "give solver.step (fixed subintervals) or solver.tolerance (chosen per subinterval), not both",
            ));
        }
        (None, None) => {
            return Err(SceneError::new(
                "solver.step",
                "missing: give solver.step (fixed subintervals, s) or solver.tolerance (chosen per subinterval)",
            ));
        }
        (Some(step), None) => fixed_stepping(file, step)?,
        (None, Some(tolerance)) => adaptive_stepping(solver, tolerance)?,
    };
    Ok(SolverSettings {
        terms: series_terms(solver, stepping)?,
        stepping,
        projection: solver.projection.unwrap_or(true),
    })
}

/// `solver.step`: fixed subintervals of `step` (s), positive; no `solver.max_step`, and
/// no `[seabed]` or `[slack]` (their events need the tolerance-driven stepping).
fn fixed_stepping(file: &SceneFile, step: f64) -> Result<Stepping, SceneError> {
    if file.solver.max_step.is_some() {
        return Err(SceneError::new(
            "solver.max_step",
            "only with solver.tolerance (a fixed solver.step is already the step)",
        ));
    }
    if file.seabed.is_some() || file.slack.is_some() {
        let key = if file.seabed.is_some() {
            "seabed"
        } else {
            "slack"
        };
        return Err(SceneError::new(
            key,
            "needs solver.tolerance: a fixed solver.step cannot end its subintervals at the contact and slack events",
        ));
    }
    Ok(Stepping::Fixed {
        step: positive("solver.step", step)?,
    })
}

/// `solver.tolerance` in [`MIN_TOLERANCE`]..1, and `solver.max_step` (positive, no cap
/// when absent).
fn adaptive_stepping(solver: &SolverSection, tolerance: f64) -> Result<Stepping, SceneError> {
    let tolerance = positive("solver.tolerance", tolerance)?;
    if !(MIN_TOLERANCE..1.0).contains(&tolerance) {
        return Err(SceneError::new(
            "solver.tolerance",
            format!(
                "must be in {MIN_TOLERANCE:e}..1 (below that the checks meet round-off), got {tolerance:e}"
            ),
        ));
    }
    let max_step = match solver.max_step {
        Some(v) => positive("solver.max_step", v)?,
        None => f64::INFINITY,
    };
    Ok(Stepping::Adaptive {
        tolerance,
        max_step,
    })
}

/// `solver.terms` (1..=[`MAX_TERMS`]): required with a fixed step; with a tolerance it
/// defaults to [`terms_for_tolerance`].
fn series_terms(solver: &SolverSection, stepping: Stepping) -> Result<usize, SceneError> {
    match (solver.terms, stepping) {
        (Some(terms), _) => {
            if terms < 1 || terms > MAX_TERMS as i64 {
                return Err(SceneError::new(
                    "solver.terms",
                    format!("must be in 1..={MAX_TERMS}, got {terms}"),
                ));
            }
            Ok(terms as usize)
        }
        (None, Stepping::Adaptive { tolerance, .. }) => Ok(terms_for_tolerance(tolerance)),
        (None, Stepping::Fixed { .. }) => Err(SceneError::new(
            "solver.terms",
            "missing: a fixed solver.step needs solver.terms (or give solver.tolerance instead of step)",
        )),
    }
}

/// `[output]`: the duration, the rows' interval and the plotted node of a chain of `links`.
fn output_section(file: &SceneFile, links: usize) -> Result<OutputSettings, SceneError> {
    let duration = positive("output.duration", file.output.duration)?;
    let interval = positive("output.interval", file.output.interval)?;
    check_rows(duration, interval).map_err(|m| SceneError::new("output.interval", m))?;
    let node = match file.output.node {
        None => 4.min(links + 1) - 1,
        Some(k) if k >= 1 && k <= links as i64 + 1 => (k - 1) as usize,
        Some(k) => {
            return Err(SceneError::new(
                "output.node",
                format!("node {k} is not in 1..={}", links + 1),
            ));
        }
    };
    Ok(OutputSettings {
        duration,
        interval,
        node,
    })
}

/// `[initial]`: the static shape, or explicit positions (and velocities) of the `links + 1`
/// nodes: x, y in the plane; x, y, z in a scene in space (`in_space`).
fn initial_section(
    file: &SceneFile,
    links: usize,
    in_space: bool,
) -> Result<InitialSpec, SceneError> {
    let Some(init) = &file.initial else {
        return Ok(InitialSpec::Catenary);
    };
    let given = [
        ("x", &init.x),
        ("y", &init.y),
        ("z", &init.z),
        ("vx", &init.vx),
        ("vy", &init.vy),
        ("vz", &init.vz),
    ];
    if !in_space && let Some((k, _)) = given.iter().find(|(k, v)| k.ends_with('z') && v.is_some()) {
        return Err(SceneError::new(
            format!("initial.{k}"),
            "only in a scene in space (ends with z)",
        ));
    }
    let shape = init.shape.as_deref().unwrap_or(if init.x.is_some() {
        "explicit"
    } else {
        "catenary"
    });
    match shape {
        "catenary" => {
            if let Some((k, _)) = given.iter().find(|(_, v)| v.is_some()) {
                return Err(SceneError::new(
                    format!("initial.{k}"),
                    "only with shape = \"explicit\"",
                ));
            }
            Ok(InitialSpec::Catenary)
        }
        "explicit" if in_space => {
            let (nodes, velocities) = explicit_lists::<3>(&given, links + 1)?;
            Ok(InitialSpec::ExplicitInSpace { nodes, velocities })
        }
        "explicit" => {
            let (nodes, velocities) = explicit_lists::<2>(&given, links + 1)?;
            Ok(InitialSpec::Explicit { nodes, velocities })
        }
        other => Err(SceneError::new(
            "initial.shape",
            format!("unknown shape \"{other}\": expected \"catenary\" or \"explicit\""),
        )),
    }
}

/// The positions of `nn` nodes from the first D lists of `given` (x, y and in space z),
/// and their velocities from the lists v* (all D of them or none).
fn explicit_lists<const D: usize>(
    given: &[(&str, &Option<Vec<f64>>); 6],
    nn: usize,
) -> Result<ExplicitLists<D>, SceneError> {
    let names: Vec<&str> = given[..D].iter().map(|(k, _)| *k).collect();
    let all = names.join(", ");
    let mut coords = Vec::with_capacity(D);
    for (k, v) in &given[..D] {
        let v = v.as_ref().ok_or_else(|| {
            SceneError::new(
                format!("initial.{k}"),
                format!("missing: explicit shape needs {all}"),
            )
        })?;
        coords.push(node_list(&format!("initial.{k}"), v, nn)?);
    }
    let nodes = (0..nn)
        .map(|i| core::array::from_fn(|c| coords[c][i]))
        .collect();
    let rates = &given[3..3 + D];
    let velocities = match rates.iter().find(|(_, v)| v.is_none()) {
        Some(_) if rates.iter().all(|(_, v)| v.is_none()) => None,
        Some((missing, _)) => {
            let vs: Vec<&str> = rates.iter().map(|(k, _)| *k).collect();
            return Err(SceneError::new(
                format!("initial.{missing}"),
                format!("missing: give all of {}, or none", vs.join(", ")),
            ));
        }
        None => {
            let mut vs = Vec::with_capacity(D);
            for (k, v) in rates {
                let v = v.as_ref().expect("checked above");
                vs.push(node_list(&format!("initial.{k}"), v, nn)?);
            }
            Some(
                (0..nn)
                    .map(|i| core::array::from_fn(|c| vs[c][i]))
                    .collect(),
            )
        }
    };
    Ok((nodes, velocities))
}

/// Explicit node positions and, if given, velocities.
type ExplicitLists<const D: usize> = (Vec<[f64; D]>, Option<Vec<[f64; D]>>);
