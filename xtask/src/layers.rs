//! The layers of `chain_core` and `chain_cli`, checked file by file: each file's module may
//! import only from its own layer or the ones below it, and the files' imports have no
//! cycle (docs/architecture.md draws the layers). `cargo xtask layers` prints what is wrong;
//! `cargo test -p xtask layers` fails on it.
//!
//! Each source file is a module (`effects/drag.rs` is `effects::drag`, `stepper/mod.rs` is
//! `stepper`). The check drops comments, string literals and every item under a
//! `#[cfg(test)]` (or `#[cfg(all(test, ...))]`) attribute, braced or not, with the files
//! of test-only modules it declares (`#[cfg(test)] mod tests;`). It collects the paths the
//! code names (`crate::`, `super::`, `self::`, and a child module's name: `use crate::a::X`,
//! `crate::{a, b::{c, d}}`, `super::f(...)` inline) and resolves each to the file that
//! defines what it names, following the `use` declarations of the module a path goes
//! through (so `crate::effects::EffectKernel`, re-exported by `effects/mod.rs`, is an
//! import of `effects::kernel`). A file's use of its own ancestors' items (`super::Stepper`
//! from `stepper/dense.rs`) is not an edge: a folder's `mod.rs` and its files are one
//! module written in several files. The crate root (`lib.rs`) declares modules and
//! re-exports only; an item it defined would be an import from the top of the table.
//!
//! Written by hand: the check needs only paths and `use` declarations, not a Rust parser
//! such as syn, and reading them is a few hundred lines.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// A crate's layers from the bottom up: each a name and the modules in it. A module
/// covers its files and folders below it unless one of them is listed itself.
pub type Layers = &'static [(&'static str, &'static [&'static str])];

/// The declared table: each checked crate's source folder and its layers.
pub const TABLE: &[(&str, Layers)] = &[
    (
        "chain_core/src",
        &[
            (
                "leaf numerics",
                &["numerics", "block", "events", "expr", "settings"],
            ),
            (
                "kernels",
                &[
                    "kernel",
                    "residual",
                    "space",
                    "effect_terms",
                    "jump",
                    "active_set",
                    "fixed",
                ],
            ),
            ("model", &["model"]),
            ("scene", &["scene", "moordyn", "batch"]),
            ("effects and statics", &["effects", "statics"]),
            ("equations", &["unilateral", "equations"]),
            ("snap loads", &["snap_load"]),
            ("initial state", &["initial"]),
            ("stepper", &["stepper"]),
            ("run", &["run", "coupling"]),
            ("system", &["system"]),
        ],
    ),
    (
        "chain_cli/src",
        &[
            (
                "data",
                &["error", "cases", "plots", "plots_space", "summary"],
            ),
            ("writers", &["output"]),
            ("report", &["report"]),
            ("run", &["run"]),
            ("batch", &["batch"]),
        ],
    ),
];

/// One crate's files read for the check: module path -> the file's code, without comments,
/// strings and test-only items.
pub struct Crate {
    /// Each file's module path (`""` for the root) and its code.
    pub files: BTreeMap<String, String>,
}

/// `text` without comments and string or character literals (each replaced by a space).
pub fn code_only(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'/' if b.get(i + 1) == Some(&b'/') => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
            }
            b'/' if b.get(i + 1) == Some(&b'*') => {
                i = skip_block_comment(b, i);
                out.push(' ');
            }
            b'r' if matches!(b.get(i + 1), Some(b'#') | Some(b'"'))
                && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_')) =>
            {
                match skip_raw_string(b, i) {
                    Some(j) => {
                        i = j;
                        out.push(' ');
                    }
                    None => {
                        out.push('r');
                        i += 1;
                    }
                }
            }
            b'"' => {
                i += 1;
                while i < b.len() && b[i] != b'"' {
                    i += if b[i] == b'\\' { 2 } else { 1 };
                }
                i += 1;
                out.push(' ');
            }
            b'\'' => {
                // A character literal ('x', '\n', '{') or a lifetime ('a): a literal closes
                // within four bytes.
                let close = (i + 2..(i + 5).min(b.len())).find(|&j| b[j] == b'\'');
                match close {
                    Some(j) if b[i + 1] == b'\\' || j == i + 2 => {
                        i = j + 1;
                        out.push(' ');
                    }
                    _ => {
                        out.push('\'');
                        i += 1;
                    }
                }
            }
            c => {
                out.push(c as char);
                i += 1;
            }
        }
    }
    out
}

/// The index just past the block comment that opens at `i` (nested comments included).
fn skip_block_comment(b: &[u8], mut i: usize) -> usize {
    let mut depth = 0;
    while i < b.len() {
        if b[i] == b'/' && b.get(i + 1) == Some(&b'*') {
            depth += 1;
            i += 2;
        } else if b[i] == b'*' && b.get(i + 1) == Some(&b'/') {
            depth -= 1;
            i += 2;
            if depth == 0 {
                return i;
            }
        } else {
            i += 1;
        }
    }
    i
}

/// The index just past the raw string `r#"..."#` that opens at `i`, or None if `i` starts
/// no raw string.
fn skip_raw_string(b: &[u8], i: usize) -> Option<usize> {
    let mut j = i + 1;
    let mut hashes = 0;
    while b.get(j) == Some(&b'#') {
        hashes += 1;
        j += 1;
    }
    if b.get(j) != Some(&b'"') {
        return None;
    }
    j += 1;
    while j < b.len() {
        if b[j] == b'"' && b[j + 1..].iter().take(hashes).all(|&c| c == b'#') {
            return Some(j + 1 + hashes);
        }
        j += 1;
    }
    Some(j)
}

/// Whether an attribute's text (`#[...]`, without the brackets) makes its item test-only.
fn is_test_cfg(attribute: &str) -> bool {
    let a: String = attribute.chars().filter(|c| !c.is_whitespace()).collect();
    a == "cfg(test)" || (a.starts_with("cfg(all(") && a.contains("(test,"))
}

/// The end of the item that starts at `from`: past its first `;` outside brackets, or past
/// the brace block that opens before one.
fn item_end(code: &str, from: usize) -> usize {
    let mut depth = 0i32;
    for (k, c) in code[from..].char_indices() {
        match c {
            '{' | '(' | '[' => depth += 1,
            ')' | ']' => depth -= 1,
            '}' => {
                depth -= 1;
                if depth == 0 {
                    return from + k + 1;
                }
            }
            ';' if depth == 0 => return from + k + 1,
            _ => {}
        }
    }
    code.len()
}

/// `code` without its test-only items, and the names of the test-only modules it declares
/// without a body (`#[cfg(test)] mod tests;`), whose files are test-only too.
pub fn without_tests(code: &str) -> (String, Vec<String>) {
    let mut out = String::with_capacity(code.len());
    let mut test_files = Vec::new();
    let mut rest = code;
    while let Some(at) = rest.find("#[") {
        let Some(close) = rest[at..].find(']').map(|c| at + c) else {
            break;
        };
        // An attribute's brackets may nest (#[cfg(all(test, feature = "std"))]).
        let close = bracket_end(rest, at + 1).unwrap_or(close);
        if !is_test_cfg(&rest[at + 2..close]) {
            out.push_str(&rest[..close + 1]);
            rest = &rest[close + 1..];
            continue;
        }
        out.push_str(&rest[..at]);
        let end = item_end(rest, close + 1);
        let item = rest[close + 1..end].trim();
        if let Some(name) = item
            .strip_prefix("pub ")
            .unwrap_or(item)
            .strip_prefix("mod ")
            .and_then(|m| m.strip_suffix(';'))
        {
            test_files.push(name.trim().to_string());
        }
        out.push(' ');
        rest = &rest[end..];
    }
    out.push_str(rest);
    (out, test_files)
}

/// The index of the `]` that closes the `[` at `open`.
fn bracket_end(code: &str, open: usize) -> Option<usize> {
    let mut depth = 0;
    for (k, c) in code[open..].char_indices() {
        match c {
            '[' => depth += 1,
            ']' => {
                depth -= 1;
                if depth == 0 {
                    return Some(open + k);
                }
            }
            _ => {}
        }
    }
    None
}

/// The module path of the file at `rel` (relative to the crate's source folder).
fn module_of(rel: &Path) -> String {
    let mut parts: Vec<String> = rel
        .iter()
        .map(|p| p.to_string_lossy().trim_end_matches(".rs").to_string())
        .collect();
    if matches!(parts.last().map(String::as_str), Some("mod" | "lib")) {
        parts.pop();
    }
    parts.join("::")
}

/// Every `.rs` file under `dir`.
fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut found = Vec::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(path) = todo.pop() {
        if path.is_dir() {
            for entry in std::fs::read_dir(&path).into_iter().flatten().flatten() {
                todo.push(entry.path());
            }
        } else if path.extension().is_some_and(|e| e == "rs") {
            found.push(path);
        }
    }
    found.sort();
    found
}

impl Crate {
    /// The files of the crate whose source folder is `src` (a binary's `main.rs` is a crate
    /// of its own and is left out).
    pub fn read(src: &Path) -> std::io::Result<Self> {
        let mut files = BTreeMap::new();
        let mut test_only = BTreeSet::new();
        for path in rust_files(src) {
            let rel = path.strip_prefix(src).unwrap_or(&path);
            if rel == Path::new("main.rs") || rel.starts_with("bin") {
                continue;
            }
            let module = module_of(rel);
            let (code, tests) = without_tests(&code_only(&std::fs::read_to_string(&path)?));
            for t in tests {
                test_only.insert(join(&module, &t));
            }
            files.insert(module, code);
        }
        files.retain(|m, _| !test_only.iter().any(|t| m == t || is_below(m, t)));
        Ok(Self { files })
    }
}

/// `parent::child`, or `child` at the root.
fn join(parent: &str, child: &str) -> String {
    if parent.is_empty() {
        child.to_string()
    } else {
        format!("{parent}::{child}")
    }
}

/// Whether module `m` is strictly below module `ancestor`.
fn is_below(m: &str, ancestor: &str) -> bool {
    ancestor.is_empty() && !m.is_empty()
        || m.strip_prefix(ancestor)
            .is_some_and(|r| r.starts_with("::"))
}

/// The paths a piece of code names from `start` on: `a::b::{c, d::e}` -> [a::b::c, a::b::d::e].
fn expand_path(code: &str) -> Vec<Vec<String>> {
    let b = code.as_bytes();
    let mut i = 0;
    parse_tree(b, &mut i)
}

/// One use tree at `i`: segments joined by `::`, ending in a name, `*`, `self` or a group.
fn parse_tree(b: &[u8], i: &mut usize) -> Vec<Vec<String>> {
    let mut prefix = Vec::new();
    loop {
        skip_space(b, i);
        if b.get(*i) == Some(&b'{') {
            *i += 1;
            let mut all = Vec::new();
            loop {
                skip_space(b, i);
                match b.get(*i) {
                    Some(b'}') => {
                        *i += 1;
                        break;
                    }
                    Some(b',') => *i += 1,
                    None => break,
                    _ => {
                        let before = *i;
                        for tail in parse_tree(b, i) {
                            let mut p = prefix.clone();
                            p.extend(tail);
                            all.push(p);
                        }
                        if *i == before {
                            *i += 1;
                        }
                    }
                }
            }
            return all;
        }
        let start = *i;
        while *i < b.len() && (b[*i].is_ascii_alphanumeric() || b[*i] == b'_' || b[*i] == b'*') {
            *i += 1;
        }
        if *i == start {
            return if prefix.is_empty() {
                vec![]
            } else {
                vec![prefix]
            };
        }
        prefix.push(String::from_utf8_lossy(&b[start..*i]).into_owned());
        skip_space(b, i);
        if b[*i..].starts_with(b"::") {
            *i += 2;
            continue;
        }
        // `name as alias`: the alias does not change what is imported.
        if b[*i..].starts_with(b"as ") {
            *i += 3;
            skip_space(b, i);
            while *i < b.len() && (b[*i].is_ascii_alphanumeric() || b[*i] == b'_') {
                *i += 1;
            }
        }
        return vec![prefix];
    }
}

fn skip_space(b: &[u8], i: &mut usize) {
    while *i < b.len() && b[*i].is_ascii_whitespace() {
        *i += 1;
    }
}

/// A `use` declaration of a module: the name it binds there and the path it names.
struct UseItem {
    name: String,
    path: Vec<String>,
}

/// The `use` declarations of `code` (public or not: a file's children see its private
/// imports too), each binding one name (a group binds several; `as` renames).
fn use_items(code: &str) -> Vec<UseItem> {
    let mut items = Vec::new();
    let b = code.as_bytes();
    let mut from = 0;
    while let Some(at) = code[from..].find("use ").map(|k| from + k) {
        from = at + 4;
        if at > 0 && (b[at - 1].is_ascii_alphanumeric() || b[at - 1] == b'_') {
            continue;
        }
        let end = code[from..].find(';').map_or(code.len(), |k| from + k);
        collect_uses(&code[from..end], &mut items);
    }
    items
}

/// The names one use tree binds, with their paths (`a::{b as c, d}` binds c -> a::b, d -> a::d).
fn collect_uses(tree: &str, items: &mut Vec<UseItem>) {
    for path in expand_path(tree) {
        let mut path = path;
        if path.last().is_some_and(|s| s == "self") {
            path.pop();
        }
        if let Some(name) = path.last().cloned() {
            items.push(UseItem { name, path });
        }
    }
    // Renames: find `x as y` and bind y too.
    let words: Vec<&str> = tree
        .split(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
        .filter(|w| !w.is_empty())
        .collect();
    for w in words.windows(3) {
        let renamed = items
            .iter()
            .rev()
            .find(|u| u.path.last().is_some_and(|s| w[0].ends_with(s.as_str())));
        if w[1] == "as"
            && let Some(item) = renamed
        {
            let path = item.path.clone();
            items.push(UseItem {
                name: w[2].to_string(),
                path,
            });
        }
    }
}

/// The modules a crate's files are and the names each binds by `use`.
struct Resolver<'a> {
    modules: BTreeSet<&'a str>,
    uses: BTreeMap<&'a str, Vec<UseItem>>,
}

impl<'a> Resolver<'a> {
    fn new(krate: &'a Crate) -> Self {
        Self {
            modules: krate.files.keys().map(String::as_str).collect(),
            uses: krate
                .files
                .iter()
                .map(|(m, code)| (m.as_str(), use_items(code)))
                .collect(),
        }
    }

    /// `path`, written in module `from`, as an absolute path (None for an external crate's).
    fn absolute(&self, from: &str, path: &[String]) -> Option<Vec<String>> {
        let mut base: Vec<String> = if from.is_empty() {
            vec![]
        } else {
            from.split("::").map(String::from).collect()
        };
        let mut rest = path;
        match rest.first().map(String::as_str) {
            Some("crate") => {
                base.clear();
                rest = &rest[1..];
            }
            Some("self") => rest = &rest[1..],
            Some("super") => {
                while rest.first().is_some_and(|s| s == "super") {
                    base.pop()?;
                    rest = &rest[1..];
                }
            }
            Some(first) if self.modules.contains(join(from, first).as_str()) => {}
            _ => return None,
        }
        base.extend(rest.iter().cloned());
        Some(base)
    }

    /// The file module that defines what the absolute `path` names, following `use`
    /// declarations through the modules it passes (at most `depth` of them).
    fn defining(&self, path: &[String], depth: usize) -> String {
        let mut module = String::new();
        let mut k = 0;
        while k < path.len() && self.modules.contains(join(&module, &path[k]).as_str()) {
            module = join(&module, &path[k]);
            k += 1;
        }
        let Some(next) = path.get(k) else {
            return module;
        };
        if depth == 0 {
            return module;
        }
        let bound = self
            .uses
            .get(module.as_str())
            .and_then(|u| u.iter().find(|u| &u.name == next));
        match bound.and_then(|u| self.absolute(&module, &u.path)) {
            Some(mut target) if target != path[..=k] => {
                target.extend(path[k + 1..].iter().cloned());
                self.defining(&target, depth - 1)
            }
            _ => module,
        }
    }
}

/// The starts of the paths in `code` that `resolver` may resolve: after `crate::`,
/// `super::`, `self::` and a child module's `name::`, each not part of a longer path.
fn path_starts(code: &str, children: &[&str]) -> Vec<usize> {
    let b = code.as_bytes();
    let mut starts = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let word_start = i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_');
        let after_colons = i >= 2 && &b[i - 2..i] == b"::";
        if word_start && !after_colons && (b[i].is_ascii_alphabetic() || b[i] == b'_') {
            let mut j = i;
            while j < b.len() && (b[j].is_ascii_alphanumeric() || b[j] == b'_') {
                j += 1;
            }
            let word = &code[i..j];
            if b[j..].starts_with(b"::")
                && (matches!(word, "crate" | "super" | "self") || children.contains(&word))
            {
                starts.push(i);
            }
            i = j;
        } else {
            i += 1;
        }
    }
    starts
}

/// Every file module's imports: module -> (imported module -> an example path).
pub fn imports(krate: &Crate) -> BTreeMap<String, BTreeMap<String, String>> {
    let resolver = Resolver::new(krate);
    let mut graph: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    for (module, code) in &krate.files {
        let children: Vec<&str> = resolver
            .modules
            .iter()
            .filter_map(|m| {
                let r = if module.is_empty() {
                    Some(*m)
                } else {
                    m.strip_prefix(module.as_str())
                        .and_then(|r| r.strip_prefix("::"))
                };
                r.filter(|r| !r.is_empty() && !r.contains("::"))
            })
            .collect();
        let entry = graph.entry(module.clone()).or_default();
        if module.is_empty() {
            continue;
        }
        for at in path_starts(code, &children) {
            for path in expand_path(&code[at..]) {
                let Some(abs) = resolver.absolute(module, &path) else {
                    continue;
                };
                let target = resolver.defining(&abs, 8);
                if target != *module && (target.is_empty() || !is_below(module, &target)) {
                    entry.entry(target).or_insert_with(|| path.join("::"));
                }
            }
        }
    }
    graph
}

/// The layer of `module` in `layers`: the entry that names it or its closest ancestor.
fn layer_of(layers: Layers, module: &str) -> Option<usize> {
    let mut m = module;
    loop {
        if let Some(l) = layers.iter().position(|(_, ms)| ms.contains(&m)) {
            return Some(l);
        }
        m = &m[..m.rfind("::")?];
    }
}

/// What is wrong with `graph` under `layers`: imports from a layer above, modules in no
/// layer, cycles. `file` names a module's file for the messages.
pub fn violations(
    graph: &BTreeMap<String, BTreeMap<String, String>>,
    layers: Layers,
) -> Vec<String> {
    let mut wrong = Vec::new();
    for (module, used) in graph {
        if module.is_empty() {
            continue;
        }
        let Some(own) = layer_of(layers, module) else {
            wrong.push(format!("module `{module}` is in no layer of the table"));
            continue;
        };
        for (target, path) in used {
            match layer_of(layers, target) {
                None if target.is_empty() => wrong.push(format!(
                    "`{module}` uses `{path}`, an item of the crate root (the root only declares modules and re-exports)"
                )),
                None => wrong.push(format!(
                    "`{module}` imports `{target}` (`{path}`), which is in no layer of the table"
                )),
                Some(l) if l > own => wrong.push(format!(
                    "`{module}` imports `{target}` (`{path}`, layer {}) from above its own layer ({})",
                    layers[l].0, layers[own].0
                )),
                _ => {}
            }
        }
    }
    wrong.extend(cycles(graph));
    wrong
}

/// Each import cycle of `graph` (within a layer too), once, by a depth-first search that
/// reports the loop of every back edge.
fn cycles(graph: &BTreeMap<String, BTreeMap<String, String>>) -> Vec<String> {
    fn visit(
        m: &str,
        graph: &BTreeMap<String, BTreeMap<String, String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
        found: &mut Vec<String>,
    ) {
        if let Some(at) = path.iter().position(|p| p == m) {
            let mut cycle = path[at..].to_vec();
            cycle.push(m.to_string());
            found.push(format!("import cycle: {}", cycle.join(" -> ")));
            return;
        }
        if !done.insert(m.to_string()) {
            return;
        }
        path.push(m.to_string());
        if let Some(used) = graph.get(m) {
            for target in used.keys() {
                visit(target, graph, path, done, found);
            }
        }
        path.pop();
    }
    let mut found = Vec::new();
    let mut done = BTreeSet::new();
    for module in graph.keys().filter(|m| !m.is_empty()) {
        visit(module, graph, &mut Vec::new(), &mut done, &mut found);
    }
    found
}

/// Every violation in the checked crates under `root` (the repository), by crate.
pub fn check(root: &Path) -> Result<Vec<String>, String> {
    let mut wrong = Vec::new();
    for (src, layers) in TABLE {
        let dir = root.join(src);
        let krate = Crate::read(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        if krate.files.len() < 5 {
            return Err(format!(
                "read only {} files from {}",
                krate.files.len(),
                dir.display()
            ));
        }
        for w in violations(&imports(&krate), layers) {
            wrong.push(format!("{src}: {w}"));
        }
    }
    Ok(wrong)
}

/// `cargo xtask layers`: the checked crates' violations, or a line saying there are none.
pub fn report(root: &Path) -> Result<(), String> {
    if std::env::var_os("LAYERS_VERBOSE").is_some() {
        for (src, _) in TABLE {
            let krate = Crate::read(&root.join(src)).map_err(|e| format!("{src}: {e}"))?;
            for (m, used) in &imports(&krate) {
                let names: Vec<&str> = used.keys().map(String::as_str).collect();
                println!("{src}: {m} -> {}", names.join(", "));
            }
        }
    }
    let wrong = check(root)?;
    if wrong.is_empty() {
        for (src, layers) in TABLE {
            let krate = Crate::read(&root.join(src)).map_err(|e| format!("{src}: {e}"))?;
            let graph = imports(&krate);
            let edges: usize = graph.values().map(BTreeMap::len).sum();
            println!(
                "{src}: {} files, {edges} imports between them, {} layers: no upward import, no cycle",
                krate.files.len(),
                layers.len()
            );
        }
        Ok(())
    } else {
        Err(format!("layering broken:\n{}", wrong.join("\n")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn krate(files: &[(&str, &str)]) -> Crate {
        Crate {
            files: files
                .iter()
                .map(|(m, code)| (m.to_string(), without_tests(&code_only(code)).0))
                .collect(),
        }
    }

    #[test]
    fn the_repository_keeps_its_layers() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let wrong = check(&root).expect("the crates' sources");
        assert!(wrong.is_empty(), "layering broken:\n{}", wrong.join("\n"));
    }

    /// Each form of path is seen and resolved to the file that defines what it names.
    #[test]
    fn paths_resolve_to_the_defining_file() {
        let k = krate(&[
            ("", "pub mod a; pub mod b; pub mod c; pub use c::Top;"),
            ("a", "mod inner; pub use inner::Deep; pub struct A;"),
            ("a::inner", "pub struct Deep; use super::A;"),
            (
                "b",
                "use crate::{a::{Deep, A as Renamed}, c}; // crate::z in a comment\n\
                 fn f() { let s = \"crate::q\"; let c = '{'; crate::Top::new(); }\n\
                 #[cfg(test)] use crate::z::Z;\n\
                 #[cfg(all(test, feature = \"std\"))]\nmod t { use crate::y::Y; }",
            ),
            ("c", "pub struct Top; fn g() { super::a::A; }"),
        ]);
        let g = imports(&k);
        let names = |m: &str| g[m].keys().cloned().collect::<Vec<_>>();
        assert_eq!(names("b"), ["a", "a::inner", "c"]);
        assert_eq!(names("c"), ["a"]);
        // A file's use of its parent's items is not an edge.
        assert!(names("a::inner").is_empty(), "{:?}", names("a::inner"));
        // `mod inner; pub use inner::Deep` is the parent's edge to its child.
        assert_eq!(names("a"), ["a::inner"]);
    }

    /// A braceless test-only item hides nothing after it, and a test-only module declared
    /// without a body drops its file.
    #[test]
    fn test_only_items_are_dropped_and_nothing_else() {
        let (code, files) = without_tests(
            "#[cfg(test)]\nuse crate::t::T;\nuse crate::kept::K;\n#[cfg(test)]\nmod tests;\n#[derive(Debug)] struct S;",
        );
        assert!(code.contains("crate::kept::K"), "{code}");
        assert!(!code.contains("crate::t"), "{code}");
        assert!(code.contains("#[derive(Debug)]"), "{code}");
        assert_eq!(files, ["tests"]);
    }

    /// The checker on a synthetic bad crate: an upward import, a cycle between sibling
    /// files, a module in no layer, an item defined at the root (a checker that finds
    /// nothing would pass any crate).
    #[test]
    fn a_bad_graph_is_reported_by_name() {
        const LAYERS: Layers = &[("low", &["low"]), ("high", &["high"])];
        let k = krate(&[
            (
                "",
                "pub mod low; pub mod high; pub mod stray; pub struct Root;",
            ),
            ("low", "pub mod x; pub mod y; use crate::high::H;"),
            ("low::x", "use super::y::Y; pub struct X;"),
            ("low::y", "use crate::low::x::X; pub struct Y;"),
            ("high", "pub struct H; use crate::Root;"),
            ("stray", "pub struct S;"),
        ]);
        let wrong = violations(&imports(&k), LAYERS);
        let has = |s: &str| wrong.iter().any(|w| w.contains(s));
        assert!(has("`low` imports `high`"), "{wrong:?}");
        assert!(has("import cycle: low::x -> low::y -> low::x"), "{wrong:?}");
        assert!(has("module `stray` is in no layer"), "{wrong:?}");
        assert!(
            has("`high` uses `crate::Root`, an item of the crate root"),
            "{wrong:?}"
        );
        assert_eq!(wrong.len(), 4, "{wrong:?}");
    }
}
