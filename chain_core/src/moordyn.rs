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

impl Line {
    /// The point the line starts from along a chain: its end A, or end B when `reversed`.
    fn first_point(&self, reversed: bool) -> usize {
        self.ends[if reversed { 1 } else { 0 }]
    }

    /// The point the line ends at along a chain: its end B, or end A when `reversed`.
    fn last_point(&self, reversed: bool) -> usize {
        self.ends[if reversed { 0 } else { 1 }]
    }
}

/// A row of a section's body: its line number and its words.
type Row<'a> = (usize, Vec<&'a str>);

/// One section of the file: what its header names, the header's line number and the rows
/// of its body (blank lines left out).
struct SectionText<'a> {
    section: Section,
    header_row: usize,
    body: Vec<Row<'a>>,
}

/// The file's lines without their comments, numbered from 1.
fn comment_free_rows(text: &str) -> Vec<(usize, &str)> {
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.split('#').next().unwrap_or("").trim_end()))
        .collect()
}

/// The section whose header is `rows[i]`, and the index of the row after its body (the
/// next header, or the end). Table sections have a names line and a units line after the
/// header.
fn section_at<'a>(
    rows: &[(usize, &'a str)],
    i: usize,
) -> Result<(SectionText<'a>, usize), MoorDynError> {
    let (header_row, l) = rows[i];
    let section = section_of(&l.to_uppercase());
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
    let body = rows[body_start..j]
        .iter()
        .map(|(r, l)| (*r, l.split_whitespace().collect::<Vec<_>>()))
        .filter(|(_, w)| !w.is_empty())
        .collect();
    let text = SectionText {
        section,
        header_row,
        body,
    };
    Ok((text, j))
}

/// Row `r`'s words `w` refused unless there are as many as the section's `fields` (their
/// names, as the error lists them) for a `what` (a line type, a point, a line).
fn need_fields(r: usize, w: &[&str], what: &str, fields: &str) -> Result<(), MoorDynError> {
    let count = fields.split_whitespace().count();
    if w.len() < count {
        return refuse(
            r,
            format!("a {what} needs {count} fields ({fields}), got {}", w.len()),
        );
    }
    Ok(())
}

/// The ID in row `r`'s first word, which must be `id_expected` (a section's IDs are
/// sequential from 1).
fn sequential_id(
    r: usize,
    w: &[&str],
    what: &str,
    id_expected: usize,
) -> Result<f64, MoorDynError> {
    let id = number(r, &format!("the {what} ID"), w[0])?;
    if id != id_expected as f64 {
        return refuse(r, format!("{what} IDs must be sequential, starting from 1"));
    }
    Ok(id)
}

/// A refusal of the whole file (no one line is to blame).
fn refuse_file<T>(message: impl Into<String>) -> Result<T, MoorDynError> {
    Err(MoorDynError {
        line: None,
        message: message.into(),
    })
}

/// What the file's sections give, as read so far, and what they leave to say.
#[derive(Default)]
struct Tables {
    types: BTreeMap<String, LineType>,
    points: Vec<Point>,
    lines: Vec<Line>,
    /// Each option line: its line number, its name in lower case and its value.
    options: Vec<(usize, String, String)>,
    /// What the file sets that is not used here, for the closing warning.
    ignored: Vec<String>,
    warnings: Vec<String>,
    /// Whether a LINE TYPES section has been read.
    seen_types: bool,
}

/// Reads a MoorDyn v2 input file.
pub fn read_moordyn(text: &str) -> Result<MoorDynSystem, MoorDynError> {
    let rows = comment_free_rows(text);
    let mut tables = Tables::default();
    let mut i = 0;
    while i < rows.len() {
        if !rows[i].1.contains("---") {
            i += 1;
            continue;
        }
        let (section, next) = section_at(&rows, i)?;
        tables.read_section(&section)?;
        i = next;
    }
    tables.check_complete()?;
    let options = read_options(&tables.options, &mut tables.ignored, &mut tables.warnings)?;
    let bed = seabed_height(&tables.points, options.depth, &mut tables.warnings);
    check_joints(&tables.points, &mut tables.warnings)?;
    let chains = tables.chains(&options, bed)?;
    Ok(tables.into_system(chains))
}

impl Tables {
    /// Reads one section into the tables (rod types and unknown sections are skipped).
    fn read_section(&mut self, text: &SectionText) -> Result<(), MoorDynError> {
        match text.section {
            Section::LineTypes => self.read_line_types(&text.body),
            Section::RodTypes | Section::Other => Ok(()),
            Section::Bodies | Section::Rods => refuse_bodies_and_rods(&text.body),
            Section::Points => self.read_points(&text.body),
            Section::Lines => self.read_lines(text.header_row, &text.body),
            Section::Options => {
                self.read_option_lines(&text.body);
                Ok(())
            }
            Section::Outputs => {
                self.read_outputs(&text.body);
                Ok(())
            }
        }
    }

    /// LINE TYPES (LINE DICTIONARY): one line type a row, each name once.
    fn read_line_types(&mut self, body: &[Row]) -> Result<(), MoorDynError> {
        self.seen_types = true;
        for (r, w) in body {
            let (name, line_type) = line_type(*r, w, &mut self.warnings)?;
            if self.types.insert(name.clone(), line_type).is_some() {
                return refuse(*r, format!("line type {name} is defined twice"));
            }
        }
        if !body.is_empty() {
            self.ignored.push(
                "BA, and EA in the equations (links are inextensible; EA gives the elastic snap peaks)"
                    .into(),
            );
        }
        Ok(())
    }

    /// POINTS (CONNECTION PROPERTIES, NODE PROPERTIES): one point a row, IDs from 1.
    fn read_points(&mut self, body: &[Row]) -> Result<(), MoorDynError> {
        for (r, w) in body {
            let p = point(*r, w, self.points.len() + 1, &mut self.warnings)?;
            self.points.push(p);
        }
        Ok(())
    }

    /// LINES (LINE PROPERTIES): one line a row, IDs from 1, between points read before;
    /// each line is noted at the points of its two ends. The header's line is `header_row`.
    fn read_lines(&mut self, header_row: usize, body: &[Row]) -> Result<(), MoorDynError> {
        if !self.seen_types {
            return refuse(
                header_row,
                "the lines come before any line type (LINE TYPES must come first)",
            );
        }
        for (r, w) in body {
            let l = line(*r, w, self.lines.len() + 1, &self.types, self.points.len())?;
            let line_id = self.lines.len() + 1;
            self.points[l.ends[0] - 1].attached.push((line_id, 0));
            self.points[l.ends[1] - 1].attached.push((line_id, 1));
            self.lines.push(l);
        }
        Ok(())
    }

    /// OPTIONS: `value name` rows, kept to be read once the whole file is.
    fn read_option_lines(&mut self, body: &[Row]) {
        for (r, w) in body {
            if w.len() < 2 {
                self.warnings.push(format!(
                    "line {r}: option line without a value and a name ignored"
                ));
                continue;
            }
            self.options
                .push((*r, w[1].to_lowercase(), w[0].to_string()));
        }
    }

    /// OUTPUTS: channels other than END are ignored (chain run writes its own files).
    fn read_outputs(&mut self, body: &[Row]) {
        if body.iter().any(|(_, w)| !w[0].eq_ignore_ascii_case("END")) {
            self.ignored
                .push("the OUTPUTS channels (chain run writes its own files)".into());
        }
    }

    /// Refuses a file without a LINE TYPES section or without lines.
    fn check_complete(&self) -> Result<(), MoorDynError> {
        if !self.seen_types {
            return refuse_file("no LINE TYPES section: not a MoorDyn v2 input file");
        }
        if self.lines.is_empty() {
            return refuse_file("no lines (a LINES section with at least one line is needed)");
        }
        Ok(())
    }

    /// Whether point `p` (1-based) joins two lines of one chain: a free point with two lines.
    fn is_joint(&self, p: usize) -> bool {
        self.points[p - 1].kind == PointKind::Free && self.points[p - 1].attached.len() == 2
    }

    /// The (line, end) attached at the joint `p` other than line `l`.
    fn other_line(&self, p: usize, l: usize) -> (usize, usize) {
        self.points[p - 1]
            .attached
            .iter()
            .find(|(ol, _)| *ol != l)
            .copied()
            .expect("a joint has two lines")
    }

    /// The line type of a chain's part.
    fn type_of(&self, part: &LinePart) -> &LineType {
        &self.types[&self.lines[part.id - 1].type_name]
    }

    /// The chains: lines joined end to end through free points with two lines, one chain
    /// from each line that no chain before took, in the file's order.
    fn chains(&self, options: &Options, bed: f64) -> Result<Vec<ImportedChain>, MoorDynError> {
        let mut used = vec![false; self.lines.len() + 1];
        let mut chains = Vec::new();
        for start in 1..=self.lines.len() {
            if used[start] {
                continue;
            }
            let first = self.first_line_of_chain(start)?;
            let parts = self.chain_parts(first, &mut used);
            let left = self.lines[parts[0].id - 1].first_point(parts[0].reversed);
            let last = parts.last().expect("a chain has a line");
            let right = self.lines[last.id - 1].last_point(last.reversed);
            chains.push(chain_scene(self, parts, [left, right], options, bed)?);
        }
        Ok(chains)
    }

    /// The first line (and whether it runs reversed) of the chain through line `start`:
    /// the walk back from its end A through the joints; a walk that comes back to `start`
    /// is a closed loop, refused.
    fn first_line_of_chain(&self, start: usize) -> Result<(usize, bool), MoorDynError> {
        let mut first = (start, false);
        let mut guard = 0;
        loop {
            let (l, rev) = first;
            let back_point = self.lines[l - 1].first_point(rev);
            if !self.is_joint(back_point) {
                return Ok(first);
            }
            let other = self.other_line(back_point, l);
            // The previous line ends at the joint: it is reversed if its end A is there.
            first = (other.0, other.1 == 0);
            guard += 1;
            if other.0 == start || guard > self.lines.len() {
                return refuse(
                    self.lines[start - 1].row,
                    format!("line {start} is part of a closed loop of lines"),
                );
            }
        }
    }

    /// The parts of the chain that starts with `first`, walking forward through the
    /// joints; each line taken is marked in `used`.
    fn chain_parts(&self, first: (usize, bool), used: &mut [bool]) -> Vec<LinePart> {
        let mut parts = Vec::new();
        let mut current = first;
        let mut node = 0;
        loop {
            let (l, rev) = current;
            used[l] = true;
            let line = &self.lines[l - 1];
            parts.push(LinePart {
                id: l,
                first_node: node,
                links: line.segments,
                reversed: rev,
            });
            node += line.segments;
            let forward_point = line.last_point(rev);
            if !self.is_joint(forward_point) {
                return parts;
            }
            let next = self.other_line(forward_point, l);
            current = (next.0, next.1 == 1);
        }
    }

    /// The system read: its chains, the coupled points that hold a line, and the warnings
    /// (the list of what was ignored last).
    fn into_system(mut self, chains: Vec<ImportedChain>) -> MoorDynSystem {
        if !self.ignored.is_empty() {
            self.warnings
                .push(format!("ignored: {}", self.ignored.join("; ")));
        }
        let points = &self.points;
        let coupled_points: Vec<usize> = (1..=points.len())
            .filter(|&p| {
                points[p - 1].kind == PointKind::Coupled && !points[p - 1].attached.is_empty()
            })
            .collect();
        let coupled_positions = coupled_points
            .iter()
            .map(|&p| points[p - 1].position)
            .collect();
        MoorDynSystem {
            chains,
            coupled_points,
            coupled_positions,
            warnings: self.warnings,
        }
    }
}

/// BODIES and RODS: any row is refused (bodies and rods are not simulated here).
fn refuse_bodies_and_rods(body: &[Row]) -> Result<(), MoorDynError> {
    if let Some((r, _)) = body.first() {
        return refuse(
            *r,
            "bodies and rods are not simulated here: couple the line's point to the host instead (attachment Coupled)",
        );
    }
    Ok(())
}

/// A line type's row `TypeName Diam Mass/m EA BA/-zeta EI Cd Ca CdAx CaAx [Cl]` at line
/// `r`: its name and what a scene uses of it. EI and Cl must be 0; an EA that is not a
/// positive number (a stiffness curve's file) and a CaAx > 0 are warned of.
fn line_type(
    r: usize,
    w: &[&str],
    warnings: &mut Vec<String>,
) -> Result<(String, LineType), MoorDynError> {
    need_fields(
        r,
        w,
        "line type",
        "TypeName Diam Mass/m EA BA/-zeta EI Cd Ca CdAx CaAx",
    )?;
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
    let [cd, ca, cd_axial] = hydrodynamic_coefficients(r, &name, w, warnings)?;
    let line_type = LineType {
        diameter,
        mass,
        cd,
        ca,
        cd_axial,
        ea,
    };
    Ok((name, line_type))
}

/// The Cd, Ca and CdAx of the line type `name` in its row `w` at line `r`, each a number
/// not negative; its CaAx too (warned of as ignored when positive), and its Cl must be 0.
fn hydrodynamic_coefficients(
    r: usize,
    name: &str,
    w: &[&str],
    warnings: &mut Vec<String>,
) -> Result<[f64; 3], MoorDynError> {
    let cd = coefficient(r, name, "Cd", w[6])?;
    let ca = coefficient(r, name, "Ca", w[7])?;
    let cd_axial = coefficient(r, name, "CdAx", w[8])?;
    let ca_axial = coefficient(r, name, "CaAx", w[9])?;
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
    Ok([cd, ca, cd_axial])
}

/// A hydrodynamic coefficient `what` of the line type `name` at line `r`: a number, not
/// negative.
fn coefficient(r: usize, name: &str, what: &str, word: &str) -> Result<f64, MoorDynError> {
    let v = number(r, what, word)?;
    if v < 0.0 {
        return refuse(
            r,
            format!("line type {name}: {what} must not be negative, got {v}"),
        );
    }
    Ok(v)
}

/// A point's row `ID Attachment X Y Z Mass Volume [FX FY FZ] CdA Ca` at line `r`, whose ID
/// must be `id_expected`. A free point's CdA and Ca, and a fixed or coupled point's mass,
/// volume and force, are warned of as ignored.
fn point(
    r: usize,
    w: &[&str],
    id_expected: usize,
    warnings: &mut Vec<String>,
) -> Result<Point, MoorDynError> {
    need_fields(r, w, "point", "ID Attachment X Y Z Mass Volume CdA Ca")?;
    let id = sequential_id(r, w, "point", id_expected)?;
    let kind = point_kind(r, id, w[1])?;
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
    let (force, cda, ca) = point_force_and_coefficients(r, w)?;
    if kind == PointKind::Free && (cda != 0.0 || ca != 0.0) {
        warnings.push(format!(
            "line {r}: point {id}: CdA and Ca ignored (point bodies here have no drag or added mass)"
        ));
    }
    if kind != PointKind::Free && (mass != 0.0 || volume != 0.0 || force != [0.0; 3]) {
        warnings.push(format!(
            "line {r}: point {id}: the mass, volume and force of a fixed or coupled point do not act on the line"
        ));
    }
    Ok(Point {
        kind,
        position,
        mass,
        volume,
        force,
        row: r,
        attached: Vec::new(),
    })
}

/// The kind of point `id` by its attachment word at line `r`, by MoorDyn's names; a body
/// or turbine attachment is refused.
fn point_kind(r: usize, id: f64, word: &str) -> Result<PointKind, MoorDynError> {
    let (letters, num) = letters_number(word);
    match letters.as_str() {
        "ANCHOR" | "FIXED" | "FIX" => Ok(PointKind::Fixed),
        "FAIRLEAD" | "VESSEL" | "VES" | "COUPLED" | "CPLD" => Ok(PointKind::Coupled),
        "POINT" | "CONNECT" | "CON" | "FREE" => Ok(PointKind::Free),
        "BODY" | "TURBINE" => refuse(
            r,
            format!(
                "point {id} is attached to {word}{num}: bodies are not simulated here; make it Coupled and let the host move it"
            ),
        ),
        _ => refuse(
            r,
            format!(
                "point {id}: unrecognised attachment '{word}' (Fixed, Anchor, Coupled, Vessel, Fairlead, Free, Point, Connect)"
            ),
        ),
    }
}

/// A point row's steady force (FX FY FZ) and its CdA and Ca: with 12 fields, MoorDyn reads
/// the force before CdA, Ca; with fewer there is none.
fn point_force_and_coefficients(
    r: usize,
    w: &[&str],
) -> Result<([f64; 3], f64, f64), MoorDynError> {
    if w.len() >= 12 {
        Ok((
            [
                number(r, "FX", w[7])?,
                number(r, "FY", w[8])?,
                number(r, "FZ", w[9])?,
            ],
            number(r, "CdA", w[10])?,
            number(r, "Ca", w[11])?,
        ))
    } else {
        Ok(([0.0; 3], number(r, "CdA", w[7])?, number(r, "Ca", w[8])?))
    }
}

/// A line's row `ID LineType AttachA AttachB UnstrLen NumSegs LineOutputs` at line `r`,
/// whose ID must be `id_expected`, of a type in `types`, between two of the `points`
/// points read.
fn line(
    r: usize,
    w: &[&str],
    id_expected: usize,
    types: &BTreeMap<String, LineType>,
    points: usize,
) -> Result<Line, MoorDynError> {
    need_fields(
        r,
        w,
        "line",
        "ID LineType AttachA AttachB UnstrLen NumSegs LineOutputs",
    )?;
    let id = sequential_id(r, w, "line", id_expected)?;
    if !types.contains_key(w[1]) {
        return refuse(r, format!("line {id}: unrecognised line type '{}'", w[1]));
    }
    let ends = [
        line_end(r, id, w[2], points)?,
        line_end(r, id, w[3], points)?,
    ];
    if ends[0] == ends[1] {
        return refuse(r, format!("line {id} starts and ends at point {}", ends[0]));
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
                format!("line {id}: NumSegs must be in 1..=1000000, got '{}'", w[5]),
            );
        }
    };
    Ok(Line {
        type_name: w[1].to_string(),
        ends,
        length,
        segments,
        row: r,
    })
}

/// The point (1-based) an end's attachment word of line `id` names at line `r`: a point
/// of the file's `points` (a rod end is refused).
fn line_end(r: usize, id: f64, word: &str, points: usize) -> Result<usize, MoorDynError> {
    let (letters, num) = letters_number(word);
    match letters.as_str() {
        "" | "C" | "CON" | "P" | "POINT" => {}
        "R" | "ROD" => {
            return refuse(
                r,
                format!("line {id} is attached to rod end {word}: rods are not simulated here"),
            );
        }
        _ => {
            return refuse(r, format!("line {id}: unrecognised attachment '{word}'"));
        }
    }
    match num.parse::<usize>() {
        Ok(p) if p >= 1 && p <= points => Ok(p),
        _ => refuse(
            r,
            format!("line {id}: attachment '{word}' is not a point of the file (1..={points})"),
        ),
    }
}

/// The file's options as its scenes use them.
struct Options {
    gravity: f64,
    density: f64,
    /// WtrDpth (m), when given.
    depth: Option<f64>,
    tolerance: f64,
}

/// The option lines read in the file's order: g, rho, WtrDpth and the tolerance set;
/// settings without meaning here are noted in `ignored`; water kinematics, bed friction
/// and a bathymetry file are refused; unknown options are warned of.
fn read_options(
    option_lines: &[(usize, String, String)],
    ignored: &mut Vec<String>,
    warnings: &mut Vec<String>,
) -> Result<Options, MoorDynError> {
    let mut options = Options {
        gravity: 9.81,
        density: 1025.0,
        depth: None,
        tolerance: DEFAULT_TOLERANCE,
    };
    let mut ignored_options: Vec<String> = Vec::new();
    for (r, name, value) in option_lines {
        options.apply(*r, name, value, &mut ignored_options, warnings)?;
    }
    if options.gravity < 0.0 {
        return refuse_file(format!("g must not be negative, got {}", options.gravity));
    }
    if options.density < 0.0 {
        return refuse_file(format!("rho must not be negative, got {}", options.density));
    }
    if !ignored_options.is_empty() {
        ignored.push(format!(
            "the options {} (steps here are chosen by the tolerance, {:e}; the bed is rigid and one-sided; the start is the static solution)",
            ignored_options.join(", "),
            options.tolerance
        ));
    }
    Ok(options)
}

/// Option names whose settings have no meaning here (time steps, the bed's stiffness and
/// damping, the initial condition's relaxation, MoorDyn's own outputs, wave grids).
const IGNORED_OPTIONS: &[&str] = &[
    "dtm",
    "dt",
    "cfl",
    "tscheme",
    "kbot",
    "kb",
    "cbot",
    "cb",
    "dtic",
    "icdt",
    "tmaxic",
    "ictmax",
    "cdscaleic",
    "icdfac",
    "threshic",
    "icthresh",
    "icgendynamic",
    "gendynamicic",
    "fileic",
    "icfile",
    "writelog",
    "dtout",
    "writeunits",
    "disableoutput",
    "disableouttime",
    "fricdamp",
    "statdynfricscale",
    "dtwave",
    "unifycurrentgrid",
];

impl Options {
    /// Applies the option `name` (in lower case) = `value` of line `r`.
    fn apply(
        &mut self,
        r: usize,
        name: &str,
        value: &str,
        ignored_options: &mut Vec<String>,
        warnings: &mut Vec<String>,
    ) -> Result<(), MoorDynError> {
        let v = || number(r, name, value);
        match name {
            "g" | "gravity" => self.gravity = v()?,
            "rho" | "wtrdnsty" | "rhow" => self.density = v()?,
            "wtrdpth" => self.depth = Some(value.parse::<f64>().map_err(|_| MoorDynError {
                line: Some(r),
                message: format!(
                    "WtrDpth must be a number (a bathymetry file is not read here), got '{value}'"
                ),
            })?),
            "tolerance" => {
                self.tolerance = v()?;
                if !(self.tolerance > 0.0 && self.tolerance < 1.0) {
                    return refuse(r, format!("tolerance must be in (0, 1), got {value}"));
                }
            }
            _ if IGNORED_OPTIONS.contains(&name) => ignored_options.push(name.to_string()),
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
        Ok(())
    }
}

/// The seabed's height: -WtrDpth (0 when not given), deepened to the lowest point as
/// MoorDyn does; each point below a given depth is warned of.
fn seabed_height(points: &[Point], depth: Option<f64>, warnings: &mut Vec<String>) -> f64 {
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
    bed
}

/// Refuses a free point that joins more than two lines (a chain cannot branch); a point
/// without a line is warned of.
fn check_joints(points: &[Point], warnings: &mut Vec<String>) -> Result<(), MoorDynError> {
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
    Ok(())
}

/// The scene of one chain: its `parts` from the point `ends[0]` to the point `ends[1]`,
/// under the file's `options` and with the seabed at `bed`.
fn chain_scene(
    file: &Tables,
    parts: Vec<LinePart>,
    ends: [usize; 2],
    options: &Options,
    bed: f64,
) -> Result<ImportedChain, MoorDynError> {
    let (points, lines) = (&file.points, &file.lines);
    let first_row = lines[parts[0].id - 1].row;
    let total: f64 = parts.iter().map(|p| lines[p.id - 1].length).sum();
    let links: usize = parts.iter().map(|p| p.links).sum();
    let kinds = [points[ends[0] - 1].kind, points[ends[1] - 1].kind];
    check_supports(kinds, links, first_row)?;
    let plane = chain_plane(
        points[ends[0] - 1].position,
        points[ends[1] - 1].position,
        total,
    );
    let body_points = joint_bodies(file, &parts, ends, kinds, &plane, options.density)?;
    let wet = Wetted::of(file, &parts, options.density);
    let t0 = file.type_of(&parts[0]);
    let scene = SceneFile {
        chain: chain_section(file, &parts, links, total, options.gravity),
        left: end_section(&points[ends[0] - 1], kinds[0], &plane),
        right: end_section(&points[ends[1] - 1], kinds[1], &plane),
        initial: None,
        solver: SolverSection {
            terms: None,
            step: None,
            tolerance: Some(options.tolerance),
            max_step: None,
            projection: None,
        },
        output: OutputSection {
            duration: IMPORT_DURATION,
            interval: IMPORT_INTERVAL,
            node: None,
        },
        loads: Vec::new(),
        segments: segment_sections(file, &parts, &wet),
        water: wet.water.then_some(WaterSection {
            level: Some(0.0),
            density: Some(options.density),
        }),
        added_mass: wet.added_mass.then_some(AddedMassSection {
            coefficient: Some(t0.ca),
        }),
        points: body_points,
        drag: wet.drag.then_some(DragSection {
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

/// Refuses a chain that a scene cannot hold: two free ends, two coupled ends, fewer than
/// 2 links. `first_row` is the line of its first MoorDyn line.
fn check_supports(
    kinds: [PointKind; 2],
    links: usize,
    first_row: usize,
) -> Result<(), MoorDynError> {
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
    Ok(())
}

/// The chain's plane: the vertical plane through its ends `a` and `b` (the X direction
/// when they are one above the other, relative to the chain's length `total`).
fn chain_plane(a: [f64; 3], b: [f64; 3], total: f64) -> Plane {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let span = dx.hypot(dy);
    let direction = if span > 1e-9 * total {
        [dx / span, dy / span]
    } else {
        [1.0, 0.0]
    };
    let offset = -direction[1] * a[0] + direction[0] * a[1];
    Plane { direction, offset }
}

/// The point bodies of a chain: at a free end and at each joint between two of its lines,
/// the point's mass, volume (in water of `density` > 0) and force in the plane.
fn joint_bodies(
    file: &Tables,
    parts: &[LinePart],
    ends: [usize; 2],
    kinds: [PointKind; 2],
    plane: &Plane,
    density: f64,
) -> Result<Vec<PointSection>, MoorDynError> {
    let links: usize = parts.iter().map(|p| p.links).sum();
    let mut at = Vec::new();
    if kinds[0] == PointKind::Free {
        at.push((0, ends[0]));
    }
    for w in parts.windows(2) {
        let p = file.lines[w[0].id - 1].last_point(w[0].reversed);
        at.push((w[1].first_node, p));
    }
    if kinds[1] == PointKind::Free {
        at.push((links, ends[1]));
    }
    let mut bodies = Vec::new();
    for (node, p) in at {
        if let Some(body) = point_body(&file.points[p - 1], p, node, plane, density)? {
            bodies.push(body);
        }
    }
    Ok(bodies)
}

/// The point body of point `p` at the chain's `node` (0-based), when it has a mass, a
/// volume or a force; a force out of the chain's plane is refused.
fn point_body(
    pt: &Point,
    p: usize,
    node: usize,
    plane: &Plane,
    density: f64,
) -> Result<Option<PointSection>, MoorDynError> {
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
    if pt.mass == 0.0 && pt.volume == 0.0 && f == [0.0; 2] {
        return Ok(None);
    }
    Ok(Some(PointSection {
        node: node as i64 + 1,
        mass: (pt.mass != 0.0).then_some(pt.mass),
        volume: (pt.volume != 0.0 && density > 0.0).then_some(pt.volume),
        fx: (f[0] != 0.0).then_some(ExprText::Number(f[0])),
        fy: (f[1] != 0.0).then_some(ExprText::Number(f[1])),
    }))
}

/// Which water sections an imported chain's scene has: water when the density is
/// positive, drag when a line type of the chain has a Cd or CdAx, added mass when one
/// has a Ca.
struct Wetted {
    water: bool,
    drag: bool,
    added_mass: bool,
}

impl Wetted {
    /// The water sections of the chain of `parts`, in water of `density`.
    fn of(file: &Tables, parts: &[LinePart], density: f64) -> Self {
        let water = density > 0.0;
        let drag = water
            && parts
                .iter()
                .any(|p| file.type_of(p).cd > 0.0 || file.type_of(p).cd_axial > 0.0);
        let added_mass = water && parts.iter().any(|p| file.type_of(p).ca > 0.0);
        Wetted {
            water,
            drag,
            added_mass,
        }
    }
}

/// The area of a circle of diameter `d`: a line's displaced volume per unit length.
fn area(d: f64) -> f64 {
    std::f64::consts::PI * d * d / 4.0
}

/// The scene's `[chain]`: a chain of one line gives its links, length and line type
/// here; a chain of several gives them per segment, and only the gravity here.
fn chain_section(
    file: &Tables,
    parts: &[LinePart],
    links: usize,
    total: f64,
    gravity: f64,
) -> ChainSection {
    let uniform = parts.len() == 1;
    let t0 = file.type_of(&parts[0]);
    ChainSection {
        links: uniform.then_some(links as i64),
        length: uniform.then_some(total),
        displacement: uniform.then_some(area(t0.diameter)),
        diameter: uniform.then_some(t0.diameter),
        weight: None,
        mass: uniform.then_some(t0.mass),
        gravity: Some(gravity),
        axial_stiffness: uniform.then_some(t0.ea).flatten(),
    }
}

/// The scene's `[[segments]]`: one per line of a chain of several (none for one line),
/// with the drag and added mass coefficients the scene's sections need, and every line's
/// EA or none (a scene needs every segment's EA or none).
fn segment_sections(file: &Tables, parts: &[LinePart], wet: &Wetted) -> Vec<SegmentSection> {
    if parts.len() == 1 {
        return Vec::new();
    }
    let every_ea = parts.iter().all(|p| file.type_of(p).ea.is_some());
    parts
        .iter()
        .map(|p| {
            let t = file.type_of(p);
            SegmentSection {
                links: p.links as i64,
                length: file.lines[p.id - 1].length,
                weight: None,
                mass: Some(t.mass),
                displacement: Some(area(t.diameter)),
                diameter: Some(t.diameter),
                drag_normal: wet.drag.then_some(t.cd),
                drag_tangential: wet.drag.then_some(t.cd_axial),
                added_mass: wet.added_mass.then_some(t.ca),
                axial_stiffness: every_ea.then_some(t.ea).flatten(),
            }
        })
        .collect()
}

/// A chain's end at point `pt` of `kind`: a fixed or coupled end is held at the point's
/// place in the plane (a coupled one marked so); a free end is free.
fn end_section(pt: &Point, kind: PointKind, plane: &Plane) -> EndSection {
    let (q, _) = plane.to_scene(pt.position);
    match kind {
        PointKind::Free => EndSection {
            x: None,
            y: None,
            z: None,
            free: Some(true),
            coupled: None,
        },
        _ => EndSection {
            x: Some(ExprText::Number(q[0])),
            y: Some(ExprText::Number(q[1])),
            z: None,
            free: None,
            coupled: (kind == PointKind::Coupled).then_some(true),
        },
    }
}
