//! Batches of load cases: a manifest (TOML) names a base scene and either a list of cases,
//! each a set of overrides by dotted scene key, or a product of value lists (every
//! combination a case). This module resolves a manifest into its cases, each with its
//! scene's text ([`crate::scene::with_overrides`], validated as a scene file is) and an id
//! that is a hash of what it runs; running them is the command's (`chain batch`) or the
//! Python package's.
//!
//! ```toml
//! base = "mooring_seabed.toml"        # relative to the manifest
//! duration = 120.0                    # optional, overrides output.duration
//! [[cases]]
//! name = "heave 2 m"
//! "right.y" = "200 + 2*sin(0.6*t)"
//! # or, instead of [[cases]]:
//! # [product]
//! # "right.y" = ["200 + 2*sin(0.6*t)", "200 + 4*sin(0.6*t)"]
//! # "chain.links" = [50, 100]
//! ```

use std::path::{Path, PathBuf};

use crate::numerics::fnv1a;
use crate::scene::with_overrides;

/// Why a manifest was refused: one line naming the key.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct BatchError(pub String);

/// One case: its place in the manifest, its name, its overrides and the scene they give.
#[derive(Clone, Debug, PartialEq)]
pub struct Case {
    /// 0-based, in the manifest's order.
    pub index: usize,
    pub name: String,
    /// (dotted key, value), in the manifest's order.
    pub overrides: Vec<(String, toml::Value)>,
    /// The resolved scene's TOML text.
    pub scene: String,
    /// 16 hexadecimal digits: a hash of the resolved scene and the duration.
    pub id: String,
}

/// A manifest resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct Manifest {
    /// The base scene's path (as the manifest gives it, joined to the manifest's folder).
    pub base: PathBuf,
    /// The duration every case runs for, when the manifest sets one (s).
    pub duration: Option<f64>,
    /// Every overridden key, in the order they first appear.
    pub keys: Vec<String>,
    pub cases: Vec<Case>,
}

/// The text of an override's value as a case's name and `cases.csv` show it: a string as
/// it is, another value as TOML writes it.
pub fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// Reads the manifest at `path` and the base scene it names, and resolves its cases.
pub fn read_manifest(path: &Path) -> Result<Manifest, BatchError> {
    let shown_path = path.display();
    let text = std::fs::read_to_string(path)
        .map_err(|e| BatchError(format!("{shown_path}: cannot read the manifest: {e}")))?;
    let dir = path.parent().unwrap_or(Path::new("."));
    parse_manifest(&text, dir).map_err(|e| BatchError(format!("{shown_path}: {e}")))
}

/// A case's overrides: (dotted key, value), in the manifest's order.
type Overrides = Vec<(String, toml::Value)>;

/// Resolves the manifest `text`, whose base scene is relative to `dir`.
pub fn parse_manifest(text: &str, dir: &Path) -> Result<Manifest, BatchError> {
    let table = manifest_table(text)?;
    let base = base_path(&table, dir)?;
    let duration = duration_of(&table)?;
    let base_text = std::fs::read_to_string(&base).map_err(|e| {
        BatchError(format!(
            "base: {}: cannot read the scene: {e}",
            base.display()
        ))
    })?;
    let mut keys: Vec<String> = Vec::new();
    let listed = listed_cases(&table, &mut keys)?;
    let cases = resolve_cases(&base_text, listed, duration)?;
    Ok(Manifest {
        base,
        duration,
        keys,
        cases,
    })
}

/// The manifest's TOML table, whose keys are among base, duration, cases and product.
fn manifest_table(text: &str) -> Result<toml::Table, BatchError> {
    let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
        BatchError(format!("invalid TOML: {}", e.message().trim()))
    })?;
    for key in table.keys() {
        if !["base", "duration", "cases", "product"].contains(&key.as_str()) {
            return Err(BatchError(format!(
                "{key}: unknown key (base, duration, [[cases]] or [product])"
            )));
        }
    }
    Ok(table)
}

/// `base`: the base scene's path, a string, joined to the manifest's folder `dir`.
fn base_path(table: &toml::Table, dir: &Path) -> Result<PathBuf, BatchError> {
    match table.get("base") {
        Some(toml::Value::String(s)) => Ok(dir.join(s)),
        Some(_) => Err(BatchError(
            "base: must be the base scene's path, a string".into(),
        )),
        None => Err(BatchError("base: missing: the base scene's path".into())),
    }
}

/// `duration`: a positive number of seconds (an integer or a float), when given.
fn duration_of(table: &toml::Table) -> Result<Option<f64>, BatchError> {
    let Some(v) = table.get("duration") else {
        return Ok(None);
    };
    let d = v
        .as_float()
        .or_else(|| v.as_integer().map(|i| i as f64))
        .ok_or_else(|| BatchError("duration: must be a number of seconds".into()))?;
    if !(d.is_finite() && d > 0.0) {
        return Err(BatchError(format!("duration: must be positive, got {d}")));
    }
    Ok(Some(d))
}

/// The cases that `[[cases]]` or `[product]` (one of the two) lists, each its name and
/// overrides; each overridden key is noted in `keys` where it first appears.
fn listed_cases(
    table: &toml::Table,
    keys: &mut Vec<String>,
) -> Result<Vec<(String, Overrides)>, BatchError> {
    match (table.get("cases"), table.get("product")) {
        (Some(_), Some(_)) => Err(BatchError("give [[cases]] or [product], not both".into())),
        (None, None) => Err(BatchError("no cases: give [[cases]] or [product]".into())),
        (Some(toml::Value::Array(items)), None) => case_list(items, keys),
        (Some(_), None) => Err(BatchError(
            "cases: must be an array of tables ([[cases]])".into(),
        )),
        (None, Some(toml::Value::Table(p))) => product_cases(p, keys),
        (None, Some(_)) => Err(BatchError("product: must be a table ([product])".into())),
    }
}

/// Notes `k` in `keys` unless it is there already.
fn note_key(keys: &mut Vec<String>, k: &str) {
    if !keys.iter().any(|q| q == k) {
        keys.push(k.to_string());
    }
}

/// The name of a case without one: its overrides as `key=value, key=value`.
fn overrides_name(overrides: &[(String, toml::Value)]) -> String {
    overrides
        .iter()
        .map(|(k, v)| format!("{k}={}", value_text(v)))
        .collect::<Vec<_>>()
        .join(", ")
}

/// `[[cases]]`: each a table of overrides, named by its `name` or else by its overrides.
fn case_list(
    items: &[toml::Value],
    keys: &mut Vec<String>,
) -> Result<Vec<(String, Overrides)>, BatchError> {
    let mut out = Vec::new();
    for (i, item) in items.iter().enumerate() {
        let toml::Value::Table(t) = item else {
            return Err(BatchError(format!(
                "cases[{i}]: must be a table ([[cases]])"
            )));
        };
        let mut overrides = Vec::new();
        let mut name = None;
        for (k, v) in t {
            if k == "name" {
                name = Some(value_text(v));
            } else {
                note_key(keys, k);
                overrides.push((k.clone(), v.clone()));
            }
        }
        let name = name.unwrap_or_else(|| overrides_name(&overrides));
        out.push((name, overrides));
    }
    Ok(out)
}

/// `[product]`: each key a non-empty list of values; a case for every combination (at
/// most 1000000), the last key varying fastest, named by its overrides.
fn product_cases(
    p: &toml::Table,
    keys: &mut Vec<String>,
) -> Result<Vec<(String, Overrides)>, BatchError> {
    let mut axes: Vec<(String, Vec<toml::Value>)> = Vec::new();
    for (k, v) in p {
        match v {
            toml::Value::Array(values) if !values.is_empty() => {
                note_key(keys, k);
                axes.push((k.clone(), values.clone()));
            }
            _ => {
                return Err(BatchError(format!(
                    "product.{k}: must be a non-empty list of values"
                )));
            }
        }
    }
    if axes.is_empty() {
        return Err(BatchError("product: gives no key to vary".into()));
    }
    let total: usize = axes.iter().map(|(_, v)| v.len()).product();
    if total > 1_000_000 {
        return Err(BatchError(format!(
            "product: {total} cases, more than 1000000"
        )));
    }
    Ok((0..total)
        .map(|mut n| {
            let mut picks = vec![0; axes.len()];
            for (a, (_, values)) in axes.iter().enumerate().rev() {
                picks[a] = n % values.len();
                n /= values.len();
            }
            let overrides: Overrides = axes
                .iter()
                .zip(&picks)
                .map(|((k, values), &i)| (k.clone(), values[i].clone()))
                .collect();
            (overrides_name(&overrides), overrides)
        })
        .collect())
}

/// The `listed` cases resolved: each one's scene (the base scene `base_text` with its
/// overrides, validated) and id (a hash of the scene and the `duration`); two cases that
/// run the same scene are refused.
fn resolve_cases(
    base_text: &str,
    listed: Vec<(String, Overrides)>,
    duration: Option<f64>,
) -> Result<Vec<Case>, BatchError> {
    let mut cases: Vec<Case> = Vec::with_capacity(listed.len());
    for (index, (name, overrides)) in listed.into_iter().enumerate() {
        let scene = with_overrides(base_text, &overrides)
            .map_err(|e| BatchError(format!("case {} ({name}): {e}", index + 1)))?;
        let id = format!(
            "{:016x}",
            fnv1a(&format!("{scene}\nduration = {:?}", duration))
        );
        if let Some(other) = cases.iter().find(|c| c.id == id) {
            return Err(BatchError(format!(
                "case {} ({name}) runs the same scene as case {} ({}): give each case its own",
                index + 1,
                other.index + 1,
                other.name
            )));
        }
        cases.push(Case {
            index,
            name,
            overrides,
            scene,
            id,
        });
    }
    Ok(cases)
}
