//! MoorDyn v2 input files, the planar subset, read into scenes.
//!
//! A MoorDyn file describes a mooring system: line types, points (fixed anchors, coupled
//! fairleads, free points that join lines or carry clump weights and buoys) and lines
//! between points, plus options. Each chain of MoorDyn lines joined end to end by free
//! points, from a fixed or coupled point to a fixed or coupled point (or to a free end),
//! becomes one scene ([`SceneFile`]) of this solver: its lines are the scene's segments in
//! order, its joints the segment boundaries (with their point bodies), its plane the
//! vertical plane through its two ends. The file's sections and synonyms are those
//! MoorDyn's own parser accepts (headers are lines holding `---` and a section name, in
//! any case; table sections have a names line and a units line; `#` starts a comment;
//! options are `value name` lines).
//!
//! What a planar chain of pinned inextensible links cannot do is refused with the file's
//! line number and the reason: bending stiffness (EI), vortex-induced vibration (Cl),
//! bodies and rods, a point joining more than two lines, a steady point force out of the
//! line's plane, water kinematics (waves, currents), a bathymetry file, bed friction.
//! A line type's EA becomes the scene's `axial_stiffness` (the elastic snap peaks; the
//! links stay inextensible). Settings that have no meaning here are ignored with a warning
//! that lists them: the axial damping BA, the tangential added
//! mass CaAx, the time step settings `dtM`, `CFL`, `tScheme` (steps here are chosen by a
//! tolerance: an option line `1e-9 tolerance` sets it, 1e-9 by default), the bed's
//! stiffness and damping `kBot`, `cBot` (contact here is one-sided and rigid) and the
//! initial-condition settings (the start here is the static solution, not a relaxation).
//!
//! Coordinates: MoorDyn's are three-dimensional with z up, the water surface at z = 0 and
//! the seabed at z = -WtrDpth. A scene's x runs along its plane's horizontal direction e
//! (from the first end towards the second, [`Plane`]) and its y is z.

use std::collections::BTreeMap;
use std::fmt;

use crate::scene::{
    AddedMassSection, ChainSection, DragSection, EndSection, ExprText, OutputSection, PointSection,
    SceneFile, SeabedSection, SegmentSection, SolverSection, WaterSection,
};

/// Default local error tolerance of a MoorDyn file's scenes.
pub const DEFAULT_TOLERANCE: f64 = 1e-9;

/// Duration and output interval written into an imported scene (s): a placeholder for the
/// user's own, since a MoorDyn file's duration is its host's.
pub const IMPORT_DURATION: f64 = 60.0;
pub const IMPORT_INTERVAL: f64 = 0.1;

/// Why a file was refused: its line number (1-based, when the reason is on one line) and
/// the reason.
#[derive(Clone, Debug, PartialEq)]
pub struct MoorDynError {
    pub line: Option<usize>,
    pub message: String,
}

impl fmt::Display for MoorDynError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(l) => write!(f, "line {l}: {}", self.message),
            None => write!(f, "{}", self.message),
        }
    }
}

impl std::error::Error for MoorDynError {}

fn refuse<T>(line: usize, message: impl Into<String>) -> Result<T, MoorDynError> {
    Err(MoorDynError {
        line: Some(line),
        message: message.into(),
    })
}

/// The vertical plane a chain lives in: scene x = e . (X, Y), and a point's distance from
/// the plane is n . (X, Y) - offset with n = (-e_y, e_x).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    /// Unit horizontal direction e of the scene's x axis.
    pub direction: [f64; 2],
    /// n . (X, Y) of the plane's points (m).
    pub offset: f64,
}

impl Plane {
    /// The scene's (x, y) of the 3-D point `p`, and its distance from the plane.
    pub fn to_scene(&self, p: [f64; 3]) -> ([f64; 2], f64) {
        let [ex, ey] = self.direction;
        let along = ex * p[0] + ey * p[1];
        let across = -ey * p[0] + ex * p[1] - self.offset;
        ([along, p[2]], across)
    }

    /// The 3-D point of the scene's (x, y), in the plane.
    pub fn to_global(&self, q: [f64; 2]) -> [f64; 3] {
        let [ex, ey] = self.direction;
        [
            ex * q[0] - ey * self.offset,
            ey * q[0] + ex * self.offset,
            q[1],
        ]
    }

    /// The 3-D vector of the scene's vector (x, y) (a force, a velocity).
    pub fn vector_to_global(&self, v: [f64; 2]) -> [f64; 3] {
        let [ex, ey] = self.direction;
        [ex * v[0], ey * v[0], v[1]]
    }

    /// The scene's components of a 3-D vector, and its out-of-plane component.
    pub fn vector_to_scene(&self, v: [f64; 3]) -> ([f64; 2], f64) {
        let [ex, ey] = self.direction;
        ([ex * v[0] + ey * v[1], v[2]], -ey * v[0] + ex * v[1])
    }
}

/// How a MoorDyn point takes part.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PointKind {
    Fixed,
    Coupled,
    Free,
}

/// One MoorDyn line within a chain.
#[derive(Clone, Debug, PartialEq)]
pub struct LinePart {
    /// The MoorDyn line's ID.
    pub id: usize,
    /// The chain's node (0-based) at the line's first node (its end A, or end B when
    /// `reversed`).
    pub first_node: usize,
    /// Its number of segments (links).
    pub links: usize,
    /// Whether the line runs from B to A along the chain.
    pub reversed: bool,
}

/// One chain of the file: a scene and how it maps onto the file's points and lines.
#[derive(Clone, Debug)]
pub struct ImportedChain {
    pub scene: SceneFile,
    pub plane: Plane,
    /// The MoorDyn lines of the chain, from its node 1 on.
    pub parts: Vec<LinePart>,
    /// The MoorDyn point IDs at the chain's left and right ends.
    pub ends: [usize; 2],
    /// The kinds of those points (a free end is a free point with one line).
    pub end_kinds: [PointKind; 2],
}

impl ImportedChain {
    /// The scene as TOML text, with a header saying where it came from.
    pub fn toml(&self, source: &str) -> String {
        let ids: Vec<String> = self.parts.iter().map(|p| p.id.to_string()).collect();
        let [ex, ey] = self.plane.direction;
        let body = toml::to_string(&self.scene).expect("a scene serialises to TOML");
        let lines = if ids.len() == 1 { "line" } else { "lines" };
        // The file's name in a comment line: no line break may end the comment early.
        let source = source.replace(['\n', '\r'], " ");
        format!(
            "# Imported from the MoorDyn file {source}: {lines} {}, from point {} to point {}.\n\
             # The scene's plane is the vertical plane through the two ends: x = ex X + ey Y with\n\
             # ex = {ex}, ey = {ey}; y is MoorDyn's z. The plane is -ey X + ex Y = {} (m).\n\
             # A coupled end is held where the file puts it: give it a motion (its x and y as\n\
             # expressions in t) to run the scene with `chain run`.\n\n{body}\n",
            ids.join(", "),
            self.ends[0],
            self.ends[1],
            self.plane.offset,
        )
    }
}

/// A file read: its chains, its coupled points (IDs, in the file's order) and warnings.
#[derive(Clone, Debug)]
pub struct MoorDynSystem {
    pub chains: Vec<ImportedChain>,
    pub coupled_points: Vec<usize>,
    /// Each coupled point's 3-D position in the file.
    pub coupled_positions: Vec<[f64; 3]>,
    pub warnings: Vec<String>,
}

/// Whether `text` looks like a MoorDyn input file (a section header naming line types)
/// rather than a TOML scene.
pub fn is_moordyn(text: &str) -> bool {
    text.lines().any(|l| {
        let u = l.to_uppercase();
        l.contains("---") && (u.contains("LINE TYPES") || u.contains("LINE DICTIONARY"))
    })
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Section {
    LineTypes,
    RodTypes,
    Bodies,
    Rods,
    Points,
    Lines,
    Options,
    Outputs,
    Other,
}

/// The section a header line names, by MoorDyn's names (types before lists: "LINE
/// TYPES" before "LINES").
fn section_of(upper: &str) -> Section {
    let has = |names: &[&str]| names.iter().any(|n| upper.contains(n));
    if has(&["LINE DICTIONARY", "LINE TYPES"]) {
        Section::LineTypes
    } else if has(&["ROD DICTIONARY", "ROD TYPES"]) {
        Section::RodTypes
    } else if has(&["BODIES", "BODY LIST", "BODY PROPERTIES"]) {
        Section::Bodies
    } else if has(&["RODS", "ROD LIST", "ROD PROPERTIES"]) {
        Section::Rods
    } else if has(&[
        "POINTS",
        "POINT LIST",
        "POINT PROPERTIES",
        "CONNECTION PROPERTIES",
        "NODE PROPERTIES",
    ]) {
        Section::Points
    } else if has(&["LINES", "LINE LIST", "LINE PROPERTIES"]) {
        Section::Lines
    } else if has(&["OPTIONS"]) {
        Section::Options
    } else if has(&["OUTPUT"]) {
        Section::Outputs
    } else {
        Section::Other
    }
}

struct LineType {
    diameter: f64,
    mass: f64,
    cd: f64,
    ca: f64,
    cd_axial: f64,
    /// EA (N), when a number: the scene's axial stiffness, for elastic snap peaks.
    ea: Option<f64>,
}

struct Point {
    kind: PointKind,
    position: [f64; 3],
    mass: f64,
    volume: f64,
    force: [f64; 3],
    row: usize,
    /// (line ID, end: 0 = A, 1 = B) attached here.
    attached: Vec<(usize, usize)>,
}

struct Line {
    type_name: String,
    ends: [usize; 2],
    length: f64,
    segments: usize,
    row: usize,
}

/// A number of a table row or option (MoorDyn reads them with atof; here a malformed one
/// is refused).
fn number(row: usize, what: &str, word: &str) -> Result<f64, MoorDynError> {
    match word.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        _ => refuse(row, format!("{what} must be a number, got '{word}'")),
    }
}

/// An attachment word split into its letters and its number ("Body2" -> ("BODY", "2")).
fn letters_number(word: &str) -> (String, String) {
    let letters: String = word
        .chars()
        .take_while(|c| c.is_ascii_alphabetic())
        .collect();
    let rest = &word[letters.len()..];
    (letters.to_uppercase(), rest.to_string())
}

/// Reads a MoorDyn v2 input file.
pub fn read_moordyn(text: &str) -> Result<MoorDynSystem, MoorDynError> {
    let rows: Vec<(usize, &str)> = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.split('#').next().unwrap_or("").trim_end()))
        .collect();
    let mut types: BTreeMap<String, LineType> = BTreeMap::new();
    let mut points: Vec<Point> = Vec::new();
    let mut lines: Vec<Line> = Vec::new();
    let mut options: Vec<(usize, String, String)> = Vec::new();
    let mut ignored: Vec<String> = Vec::new();
    let mut warnings: Vec<String> = Vec::new();
    let mut seen_types = false;
    let mut i = 0;
    while i < rows.len() {
        let (row, l) = rows[i];
        if !l.contains("---") {
            i += 1;
            continue;
        }
        let section = section_of(&l.to_uppercase());
        // Table sections have a names line and a units line after the header.
        let skip = match section {
            Section::Options | Section::Outputs | Section::Other => 1,
            _ => 3,
        };
        let mut j = i + skip.min(rows.len() - i);
        if skip == 3 {
            for k in i + 1..(i + 3).min(rows.len()) {
                if rows[k].1.contains("---") {
                    return refuse(
                        rows[k].0,
                        "a table section needs a names line and a units line after its header",
                    );
                }
            }
        }
        let body_start = j;
        while j < rows.len() && !rows[j].1.contains("---") {
            j += 1;
        }
        let body: Vec<(usize, Vec<&str>)> = rows[body_start..j]
            .iter()
            .map(|(r, l)| (*r, l.split_whitespace().collect::<Vec<_>>()))
            .filter(|(_, w)| !w.is_empty())
            .collect();
        match section {
            Section::LineTypes => {
                seen_types = true;
                for (r, w) in &body {
                    let r = *r;
                    if w.len() < 10 {
                        return refuse(
                            r,
                            format!(
                                "a line type needs 10 fields (TypeName Diam Mass/m EA BA/-zeta EI Cd Ca CdAx CaAx), got {}",
                                w.len()
                            ),
                        );
                    }
                    let name = w[0].to_string();
                    let diameter = number(r, "Diam", w[1])?;
                    let mass = number(r, "Mass/m", w[2])?;
                    if diameter <= 0.0 {
                        return refuse(
                            r,
                            format!("line type {name}: Diam must be positive, got {diameter}"),
                        );
                    }
                    if mass <= 0.0 {
                        return refuse(
                            r,
                            format!("line type {name}: Mass/m must be positive, got {mass}"),
                        );
                    }
                    match w[5].parse::<f64>() {
                        Ok(0.0) => {}
                        _ => {
                            return refuse(
                                r,
                                format!(
                                    "line type {name}: EI = {} (bending stiffness) is not modelled: links are pinned, give EI 0",
                                    w[5]
                                ),
                            );
                        }
                    }
                    let coefficient = |what: &str, word: &str| -> Result<f64, MoorDynError> {
                        let v = number(r, what, word)?;
                        if v < 0.0 {
                            return refuse(
                                r,
                                format!("line type {name}: {what} must not be negative, got {v}"),
                            );
                        }
                        Ok(v)
                    };
                    // EA may also name a file of a nonlinear stiffness curve: no single EA.
                    let ea = w[3]
                        .parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite() && *v > 0.0);
                    if ea.is_none() {
                        warnings.push(format!(
                            "line {r}: line type {name}: EA = {} is not a positive number: no elastic snap peaks",
                            w[3]
                        ));
                    }
                    let cd = coefficient("Cd", w[6])?;
                    let ca = coefficient("Ca", w[7])?;
                    let cd_axial = coefficient("CdAx", w[8])?;
                    let ca_axial = coefficient("CaAx", w[9])?;
                    if w.len() >= 11 && number(r, "Cl", w[10])? > 0.0 {
                        return refuse(
                            r,
                            format!(
                                "line type {name}: Cl > 0 (vortex-induced vibration) is not modelled; give Cl 0"
                            ),
                        );
                    }
                    if ca_axial > 0.0 {
                        warnings.push(format!(
                            "line {r}: line type {name}: CaAx = {ca_axial} ignored (no tangential added mass here)"
                        ));
                    }
                    if types
                        .insert(
                            name.clone(),
                            LineType {
                                diameter,
                                mass,
                                cd,
                                ca,
                                cd_axial,
                                ea,
                            },
                        )
                        .is_some()
                    {
                        return refuse(r, format!("line type {name} is defined twice"));
                    }
                }
                if !body.is_empty() {
                    ignored.push(
                        "BA, and EA in the equations (links are inextensible; EA gives the elastic snap peaks)"
                            .into(),
                    );
                }
            }
            Section::RodTypes => {}
            Section::Bodies | Section::Rods => {
                if let Some((r, _)) = body.first() {
                    return refuse(
                        *r,
                        "bodies and rods are not simulated here: couple the line's point to the host instead (attachment Coupled)",
                    );
                }
            }
            Section::Points => {
                for (r, w) in &body {
                    let r = *r;
                    if w.len() < 9 {
                        return refuse(
                            r,
                            format!(
                                "a point needs 9 fields (ID Attachment X Y Z Mass Volume CdA Ca), got {}",
                                w.len()
                            ),
                        );
                    }
                    let id = number(r, "the point ID", w[0])?;
                    if id != (points.len() + 1) as f64 {
                        return refuse(r, "point IDs must be sequential, starting from 1");
                    }
                    let (letters, num) = letters_number(w[1]);
                    let kind = match letters.as_str() {
                        "ANCHOR" | "FIXED" | "FIX" => PointKind::Fixed,
                        "FAIRLEAD" | "VESSEL" | "VES" | "COUPLED" | "CPLD" => PointKind::Coupled,
                        "POINT" | "CONNECT" | "CON" | "FREE" => PointKind::Free,
                        "BODY" | "TURBINE" => {
                            return refuse(
                                r,
                                format!(
                                    "point {id} is attached to {}{num}: bodies are not simulated here; make it Coupled and let the host move it",
                                    w[1]
                                ),
                            );
                        }
                        _ => {
                            return refuse(
                                r,
                                format!(
                                    "point {id}: unrecognised attachment '{}' (Fixed, Anchor, Coupled, Vessel, Fairlead, Free, Point, Connect)",
                                    w[1]
                                ),
                            );
                        }
                    };
                    let position = [
                        number(r, "X", w[2])?,
                        number(r, "Y", w[3])?,
                        number(r, "Z", w[4])?,
                    ];
                    let mass = number(r, "Mass", w[5])?;
                    let volume = number(r, "Volume", w[6])?;
                    if mass < 0.0 || volume < 0.0 {
                        return refuse(
                            r,
                            format!("point {id}: Mass and Volume must not be negative"),
                        );
                    }
                    // With 12 fields, MoorDyn reads a steady force FX FY FZ before CdA, Ca.
                    let (force, cda, ca) = if w.len() >= 12 {
                        (
                            [
                                number(r, "FX", w[7])?,
                                number(r, "FY", w[8])?,
                                number(r, "FZ", w[9])?,
                            ],
                            number(r, "CdA", w[10])?,
                            number(r, "Ca", w[11])?,
                        )
                    } else {
                        ([0.0; 3], number(r, "CdA", w[7])?, number(r, "Ca", w[8])?)
                    };
                    if kind == PointKind::Free && (cda != 0.0 || ca != 0.0) {
                        warnings.push(format!(
                            "line {r}: point {id}: CdA and Ca ignored (point bodies here have no drag or added mass)"
                        ));
                    }
                    if kind != PointKind::Free
                        && (mass != 0.0 || volume != 0.0 || force != [0.0; 3])
                    {
                        warnings.push(format!(
                            "line {r}: point {id}: the mass, volume and force of a fixed or coupled point do not act on the line"
                        ));
                    }
                    points.push(Point {
                        kind,
                        position,
                        mass,
                        volume,
                        force,
                        row: r,
                        attached: Vec::new(),
                    });
                }
            }
            Section::Lines => {
                if !seen_types {
                    return refuse(
                        row,
                        "the lines come before any line type (LINE TYPES must come first)",
                    );
                }
                for (r, w) in &body {
                    let r = *r;
                    if w.len() < 7 {
                        return refuse(
                            r,
                            format!(
                                "a line needs 7 fields (ID LineType AttachA AttachB UnstrLen NumSegs LineOutputs), got {}",
                                w.len()
                            ),
                        );
                    }
                    let id = number(r, "the line ID", w[0])?;
                    if id != (lines.len() + 1) as f64 {
                        return refuse(r, "line IDs must be sequential, starting from 1");
                    }
                    if !types.contains_key(w[1]) {
                        return refuse(r, format!("line {id}: unrecognised line type '{}'", w[1]));
                    }
                    let mut ends = [0usize; 2];
                    for (e, word) in [w[2], w[3]].iter().enumerate() {
                        let (letters, num) = letters_number(word);
                        match letters.as_str() {
                            "" | "C" | "CON" | "P" | "POINT" => {}
                            "R" | "ROD" => {
                                return refuse(
                                    r,
                                    format!(
                                        "line {id} is attached to rod end {word}: rods are not simulated here"
                                    ),
                                );
                            }
                            _ => {
                                return refuse(
                                    r,
                                    format!("line {id}: unrecognised attachment '{word}'"),
                                );
                            }
                        }
                        match num.parse::<usize>() {
                            Ok(p) if p >= 1 && p <= points.len() => ends[e] = p,
                            _ => {
                                return refuse(
                                    r,
                                    format!(
                                        "line {id}: attachment '{word}' is not a point of the file (1..={})",
                                        points.len()
                                    ),
                                );
                            }
                        }
                    }
                    if ends[0] == ends[1] {
                        return refuse(
                            r,
                            format!("line {id} starts and ends at point {}", ends[0]),
                        );
                    }
                    let length = number(r, "UnstrLen", w[4])?;
                    if length <= 0.0 {
                        return refuse(
                            r,
                            format!("line {id}: UnstrLen must be positive, got {length}"),
                        );
                    }
                    let segments = match w[5].parse::<usize>() {
                        Ok(n) if (1..=1_000_000).contains(&n) => n,
                        _ => {
                            return refuse(
                                r,
                                format!(
                                    "line {id}: NumSegs must be in 1..=1000000, got '{}'",
                                    w[5]
                                ),
                            );
                        }
                    };
                    let line_id = lines.len() + 1;
                    points[ends[0] - 1].attached.push((line_id, 0));
                    points[ends[1] - 1].attached.push((line_id, 1));
                    lines.push(Line {
                        type_name: w[1].to_string(),
                        ends,
                        length,
                        segments,
                        row: r,
                    });
                }
            }
            Section::Options => {
                for (r, w) in &body {
                    if w.len() < 2 {
                        warnings.push(format!(
                            "line {r}: option line without a value and a name ignored"
                        ));
                        continue;
                    }
                    options.push((*r, w[1].to_lowercase(), w[0].to_string()));
                }
            }
            Section::Outputs => {
                if body.iter().any(|(_, w)| !w[0].eq_ignore_ascii_case("END")) {
                    ignored.push("the OUTPUTS channels (chain run writes its own files)".into());
                }
            }
            Section::Other => {}
        }
        i = j;
    }
    if !seen_types {
        return Err(MoorDynError {
            line: None,
            message: "no LINE TYPES section: not a MoorDyn v2 input file".into(),
        });
    }
    if lines.is_empty() {
        return Err(MoorDynError {
            line: None,
            message: "no lines (a LINES section with at least one line is needed)".into(),
        });
    }

    // Options.
    let mut gravity = 9.81;
    let mut density = 1025.0;
    let mut depth: Option<f64> = None;
    let mut tolerance = DEFAULT_TOLERANCE;
    let mut ignored_options: Vec<String> = Vec::new();
    for (r, name, value) in &options {
        let r = *r;
        let v = || number(r, name, value);
        match name.as_str() {
            "g" | "gravity" => gravity = v()?,
            "rho" | "wtrdnsty" | "rhow" => density = v()?,
            "wtrdpth" => depth = Some(value.parse::<f64>().map_err(|_| MoorDynError {
                line: Some(r),
                message: format!(
                    "WtrDpth must be a number (a bathymetry file is not read here), got '{value}'"
                ),
            })?),
            "tolerance" => {
                tolerance = v()?;
                if !(tolerance > 0.0 && tolerance < 1.0) {
                    return refuse(r, format!("tolerance must be in (0, 1), got {value}"));
                }
            }
            "dtm" | "dt" | "cfl" | "tscheme" | "kbot" | "kb" | "cbot" | "cb" | "dtic" | "icdt"
            | "tmaxic" | "ictmax" | "cdscaleic" | "icdfac" | "threshic" | "icthresh"
            | "icgendynamic" | "gendynamicic" | "fileic" | "icfile" | "writelog" | "dtout"
            | "writeunits" | "disableoutput" | "disableouttime" | "fricdamp"
            | "statdynfricscale" | "dtwave" | "unifycurrentgrid" => {
                ignored_options.push(name.clone())
            }
            "wavekin" | "currents" | "waterkin" => {
                if value != "0" {
                    return refuse(
                        r,
                        format!(
                            "{name} = {value}: water kinematics are not read here (give {name} 0)"
                        ),
                    );
                }
            }
            "frictioncoefficient" | "mu_kt" | "mu_ka" => {
                if v()? != 0.0 {
                    return refuse(
                        r,
                        format!(
                            "{name} = {value}: bed friction is not modelled (the seabed here is frictionless)"
                        ),
                    );
                }
            }
            "seafloorfile" => {
                return refuse(
                    r,
                    "a bathymetry file is not read here: the seabed is flat at z = -WtrDpth",
                );
            }
            _ => warnings.push(format!("line {r}: unrecognised option '{name}' ignored")),
        }
    }
    if gravity < 0.0 {
        return Err(MoorDynError {
            line: None,
            message: format!("g must not be negative, got {gravity}"),
        });
    }
    if density < 0.0 {
        return Err(MoorDynError {
            line: None,
            message: format!("rho must not be negative, got {density}"),
        });
    }
    if !ignored_options.is_empty() {
        ignored.push(format!(
            "the options {} (steps here are chosen by the tolerance, {tolerance:e}; the bed is rigid and one-sided; the start is the static solution)",
            ignored_options.join(", ")
        ));
    }
    // MoorDyn deepens the water to its lowest point.
    let mut bed = -depth.unwrap_or(0.0);
    for (k, p) in points.iter().enumerate() {
        if p.position[2] < bed {
            if depth.is_some() {
                warnings.push(format!(
                    "line {}: point {} is below the seabed at z = {bed}: the water depth is set to its depth, as MoorDyn does",
                    p.row,
                    k + 1
                ));
            }
            bed = p.position[2];
        }
    }

    // Chains: lines joined end to end through free points with two lines.
    for (k, p) in points.iter().enumerate() {
        if p.attached.len() > 2 && p.kind == PointKind::Free {
            return refuse(
                p.row,
                format!(
                    "point {} joins {} lines: a planar chain cannot branch",
                    k + 1,
                    p.attached.len()
                ),
            );
        }
        if p.attached.is_empty() {
            warnings.push(format!(
                "line {}: point {} has no line and is ignored",
                p.row,
                k + 1
            ));
        }
    }
    let joint =
        |p: usize| points[p - 1].kind == PointKind::Free && points[p - 1].attached.len() == 2;
    let mut used = vec![false; lines.len() + 1];
    let mut chains = Vec::new();
    for start in 1..=lines.len() {
        if used[start] {
            continue;
        }
        // Walk back from end A of `start` to the chain's first line, then forward.
        let mut first = (start, false); // (line, reversed)
        let mut guard = 0;
        loop {
            let (l, rev) = first;
            let back_point = lines[l - 1].ends[if rev { 1 } else { 0 }];
            if !joint(back_point) {
                break;
            }
            let other = points[back_point - 1]
                .attached
                .iter()
                .find(|(ol, _)| *ol != l)
                .copied()
                .expect("a joint has two lines");
            // The previous line ends at the joint: it is reversed if its end A is there.
            first = (other.0, other.1 == 0);
            guard += 1;
            if other.0 == start || guard > lines.len() {
                return refuse(
                    lines[start - 1].row,
                    format!("line {start} is part of a closed loop of lines"),
                );
            }
        }
        let mut parts = Vec::new();
        let mut current = first;
        let mut node = 0;
        loop {
            let (l, rev) = current;
            used[l] = true;
            parts.push(LinePart {
                id: l,
                first_node: node,
                links: lines[l - 1].segments,
                reversed: rev,
            });
            node += lines[l - 1].segments;
            let forward_point = lines[l - 1].ends[if rev { 0 } else { 1 }];
            if !joint(forward_point) {
                break;
            }
            let next = points[forward_point - 1]
                .attached
                .iter()
                .find(|(ol, _)| *ol != l)
                .copied()
                .expect("a joint has two lines");
            current = (next.0, next.1 == 1);
        }
        let left = {
            let (l, rev) = (parts[0].id, parts[0].reversed);
            lines[l - 1].ends[if rev { 1 } else { 0 }]
        };
        let right = {
            let last = parts.last().expect("a chain has a line");
            lines[last.id - 1].ends[if last.reversed { 0 } else { 1 }]
        };
        chains.push(chain_scene(
            &points,
            &lines,
            &types,
            parts,
            [left, right],
            gravity,
            density,
            bed,
            tolerance,
        )?);
    }
    if !ignored.is_empty() {
        warnings.push(format!("ignored: {}", ignored.join("; ")));
    }
    let coupled_points: Vec<usize> = (1..=points.len())
        .filter(|&p| points[p - 1].kind == PointKind::Coupled && !points[p - 1].attached.is_empty())
        .collect();
    let coupled_positions = coupled_points
        .iter()
        .map(|&p| points[p - 1].position)
        .collect();
    Ok(MoorDynSystem {
        chains,
        coupled_points,
        coupled_positions,
        warnings,
    })
}

/// The scene of one chain.
#[allow(clippy::too_many_arguments)]
fn chain_scene(
    points: &[Point],
    lines: &[Line],
    types: &BTreeMap<String, LineType>,
    parts: Vec<LinePart>,
    ends: [usize; 2],
    gravity: f64,
    density: f64,
    bed: f64,
    tolerance: f64,
) -> Result<ImportedChain, MoorDynError> {
    let first_row = lines[parts[0].id - 1].row;
    let total: f64 = parts.iter().map(|p| lines[p.id - 1].length).sum();
    let links: usize = parts.iter().map(|p| p.links).sum();
    let kinds = [points[ends[0] - 1].kind, points[ends[1] - 1].kind];
    if kinds == [PointKind::Free; 2] {
        return refuse(
            first_row,
            "a chain of lines with two free ends has no support: fix or couple one end",
        );
    }
    if kinds == [PointKind::Coupled; 2] {
        return refuse(
            first_row,
            "a chain of lines coupled at both ends is not supported: one end may be coupled, the other fixed or free",
        );
    }
    if links < 2 {
        return refuse(
            first_row,
            "a chain needs at least 2 segments in all (NumSegs)",
        );
    }
    // The plane: through the two ends (or the supported end and the free end's point).
    let [a, b] = [points[ends[0] - 1].position, points[ends[1] - 1].position];
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let span = dx.hypot(dy);
    let direction = if span > 1e-9 * total {
        [dx / span, dy / span]
    } else {
        [1.0, 0.0]
    };
    let offset = -direction[1] * a[0] + direction[0] * a[1];
    let plane = Plane { direction, offset };
    // Joints: point bodies at the segment boundaries, their forces in the plane.
    let mut body_points = Vec::new();
    let mut node_point = |node: usize, p: usize| -> Result<(), MoorDynError> {
        let pt = &points[p - 1];
        let (f, across) = plane.vector_to_scene(pt.force);
        if across.abs()
            > 1e-12
                * pt.force
                    .iter()
                    .map(|v| v.abs())
                    .fold(0.0, f64::max)
                    .max(f64::MIN_POSITIVE)
        {
            return refuse(
                pt.row,
                format!(
                    "point {p}: its force has a component out of the line's vertical plane: the line would not stay planar"
                ),
            );
        }
        if pt.mass != 0.0 || pt.volume != 0.0 || f != [0.0; 2] {
            body_points.push(PointSection {
                node: node as i64 + 1,
                mass: (pt.mass != 0.0).then_some(pt.mass),
                volume: (pt.volume != 0.0 && density > 0.0).then_some(pt.volume),
                fx: (f[0] != 0.0).then_some(ExprText::Number(f[0])),
                fy: (f[1] != 0.0).then_some(ExprText::Number(f[1])),
            });
        }
        Ok(())
    };
    if kinds[0] == PointKind::Free {
        node_point(0, ends[0])?;
    }
    for w in parts.windows(2) {
        let l = &lines[w[0].id - 1];
        let p = l.ends[if w[0].reversed { 0 } else { 1 }];
        node_point(w[1].first_node, p)?;
    }
    if kinds[1] == PointKind::Free {
        node_point(links, ends[1])?;
    }
    let wet = density > 0.0;
    let type_of = |p: &LinePart| &types[&lines[p.id - 1].type_name];
    let drag_on = wet
        && parts
            .iter()
            .any(|p| type_of(p).cd > 0.0 || type_of(p).cd_axial > 0.0);
    let added_on = wet && parts.iter().any(|p| type_of(p).ca > 0.0);
    let end_section = |p: usize, kind: PointKind| {
        let (q, _) = plane.to_scene(points[p - 1].position);
        match kind {
            PointKind::Free => EndSection {
                x: None,
                y: None,
                free: Some(true),
                coupled: None,
            },
            _ => EndSection {
                x: Some(ExprText::Number(q[0])),
                y: Some(ExprText::Number(q[1])),
                free: None,
                coupled: (kind == PointKind::Coupled).then_some(true),
            },
        }
    };
    let area = |d: f64| std::f64::consts::PI * d * d / 4.0;
    let uniform = parts.len() == 1;
    let t0 = type_of(&parts[0]);
    // The scene needs every segment's EA or none.
    let every_ea = parts.iter().all(|p| type_of(p).ea.is_some());
    let segments: Vec<SegmentSection> = if uniform {
        Vec::new()
    } else {
        parts
            .iter()
            .map(|p| {
                let t = type_of(p);
                SegmentSection {
                    links: p.links as i64,
                    length: lines[p.id - 1].length,
                    weight: None,
                    mass: Some(t.mass),
                    displacement: Some(area(t.diameter)),
                    diameter: Some(t.diameter),
                    drag_normal: drag_on.then_some(t.cd),
                    drag_tangential: drag_on.then_some(t.cd_axial),
                    added_mass: added_on.then_some(t.ca),
                    axial_stiffness: every_ea.then_some(t.ea).flatten(),
                }
            })
            .collect()
    };
    let scene = SceneFile {
        chain: ChainSection {
            links: uniform.then_some(links as i64),
            length: uniform.then_some(total),
            displacement: uniform.then_some(area(t0.diameter)),
            diameter: uniform.then_some(t0.diameter),
            weight: None,
            mass: uniform.then_some(t0.mass),
            gravity: Some(gravity),
            axial_stiffness: uniform.then_some(t0.ea).flatten(),
        },
        left: end_section(ends[0], kinds[0]),
        right: end_section(ends[1], kinds[1]),
        initial: None,
        solver: SolverSection {
            terms: None,
            step: None,
            tolerance: Some(tolerance),
            max_step: None,
            projection: None,
        },
        output: OutputSection {
            duration: IMPORT_DURATION,
            interval: IMPORT_INTERVAL,
            node: None,
        },
        loads: Vec::new(),
        segments,
        water: wet.then_some(WaterSection {
            level: Some(0.0),
            density: Some(density),
        }),
        added_mass: added_on.then_some(AddedMassSection {
            coefficient: Some(t0.ca),
        }),
        points: body_points,
        drag: drag_on.then_some(DragSection {
            normal: Some(t0.cd),
            tangential: Some(t0.cd_axial),
        }),
        current: None,
        seabed: Some(SeabedSection { height: bed }),
        slack: None,
    };
    Ok(ImportedChain {
        scene,
        plane,
        parts,
        ends,
        end_kinds: kinds,
    })
}
