//! The crate's layers, checked: each module may import only from its own layer or the ones
//! below it, and the modules' imports have no cycle (docs/architecture.md draws them).
//!
//! The test reads every source file of the crate, drops comments, string literals and
//! `#[cfg(test)]` modules (tests may use what they like), and collects the crate paths the
//! code names (`use crate::a::...`, `crate::{a, b::c}`, `crate::a::f(...)` inline). A
//! module is a top-level file or folder (`effects/*` counts as `effects`). Written by hand:
//! the check needs only the paths, not a Rust parser such as syn, and it keeps this crate's
//! dev-dependencies small.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The layers from the bottom up, and the modules of each.
pub const LAYERS: &[(&str, &[&str])] = &[
    ("leaf numerics", &["numerics", "block", "events", "expr"]),
    ("kernels", &["kernel", "effect_terms", "fixed", "jump"]),
    ("model", &["model"]),
    ("effects and statics", &["effects", "statics"]),
    ("problem", &["unilateral", "problem"]),
    ("snap loads", &["snap_load"]),
    ("initial state", &["initial"]),
    ("stepper", &["stepper"]),
    ("run", &["run", "coupling"]),
    ("scene", &["scene", "moordyn", "batch"]),
    ("system", &["system"]),
];

/// The layer of `module`, if it has one.
fn layer_of(module: &str) -> Option<usize> {
    LAYERS.iter().position(|(_, ms)| ms.contains(&module))
}

/// `text` without comments and string or character literals (each replaced by a space).
fn code_only(text: &str) -> String {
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
                i += 2;
                while i + 1 < b.len() && !(b[i] == b'*' && b[i + 1] == b'/') {
                    i += 1;
                }
                i += 2;
                out.push(' ');
            }
            b'r' if matches!(b.get(i + 1), Some(b'#') | Some(b'"'))
                && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_')) =>
            {
                // A raw string r#"..."#: skip to the closing quote and as many hashes.
                let mut j = i + 1;
                let mut hashes = 0;
                while b.get(j) == Some(&b'#') {
                    hashes += 1;
                    j += 1;
                }
                if b.get(j) != Some(&b'"') {
                    out.push('r');
                    i += 1;
                    continue;
                }
                j += 1;
                loop {
                    if j >= b.len() {
                        break;
                    }
                    if b[j] == b'"' && b[j + 1..].iter().take(hashes).all(|&c| c == b'#') {
                        j += 1 + hashes;
                        break;
                    }
                    j += 1;
                }
                i = j;
                out.push(' ');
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

/// `code` without its `#[cfg(test)]` modules.
fn without_tests(code: &str) -> String {
    let mut out = String::new();
    let mut rest = code;
    while let Some(at) = rest.find("#[cfg(test)]") {
        out.push_str(&rest[..at]);
        let after = &rest[at..];
        let Some(open) = after.find('{') else {
            return out;
        };
        // Skip the item (a module or a function): to its matching brace.
        let mut depth = 0;
        let mut end = after.len();
        for (k, c) in after[open..].char_indices() {
            match c {
                '{' => depth += 1,
                '}' => {
                    depth -= 1;
                    if depth == 0 {
                        end = open + k + 1;
                        break;
                    }
                }
                _ => {}
            }
        }
        rest = &after[end..];
    }
    out.push_str(rest);
    out
}

/// The top-level modules that `code` names through `crate::`.
fn crate_paths(code: &str) -> BTreeSet<String> {
    let mut found = BTreeSet::new();
    let mut rest = code;
    while let Some(at) = rest.find("crate::") {
        let preceded = rest[..at]
            .chars()
            .next_back()
            .is_some_and(|c| c.is_alphanumeric() || c == '_');
        rest = &rest[at + "crate::".len()..];
        if preceded {
            continue;
        }
        if let Some(group) = rest.strip_prefix('{') {
            // crate::{a::b, c, d::{e, f}}: the names at depth one.
            let mut depth = 1;
            let mut name = String::new();
            let mut expect_name = true;
            for c in group.chars() {
                match c {
                    '{' => depth += 1,
                    '}' => {
                        depth -= 1;
                        if depth == 0 {
                            break;
                        }
                    }
                    ',' if depth == 1 => expect_name = true,
                    c if depth == 1 && expect_name && (c.is_alphanumeric() || c == '_') => {
                        name.push(c)
                    }
                    _ if depth == 1 && expect_name && !name.is_empty() => {
                        found.insert(std::mem::take(&mut name));
                        expect_name = false;
                    }
                    _ => {}
                }
            }
            if !name.is_empty() {
                found.insert(name);
            }
        } else {
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            if !name.is_empty() {
                found.insert(name);
            }
        }
    }
    found
}

/// Every module's imports: module -> (imported module -> a file that imports it).
fn imports(src: &Path) -> BTreeMap<String, BTreeMap<String, String>> {
    let mut graph: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    let mut files = vec![src.to_path_buf()];
    while let Some(path) = files.pop() {
        if path.is_dir() {
            for entry in std::fs::read_dir(&path).expect("source folder") {
                files.push(entry.expect("source entry").path());
            }
            continue;
        }
        if path.extension().is_none_or(|e| e != "rs") {
            continue;
        }
        let rel = path.strip_prefix(src).expect("under src");
        let first = rel.components().next().expect("a component");
        let module = first
            .as_os_str()
            .to_string_lossy()
            .trim_end_matches(".rs")
            .to_string();
        if module == "lib" || module == "layers" {
            continue;
        }
        let text = std::fs::read_to_string(&path).expect("source file");
        let code = without_tests(&code_only(&text));
        let entry = graph.entry(module.clone()).or_default();
        for used in crate_paths(&code) {
            if used != module {
                entry
                    .entry(used)
                    .or_insert_with(|| rel.display().to_string());
            }
        }
    }
    graph
}

/// What is wrong with `graph`: imports from a layer above, modules in no layer, cycles.
fn violations(graph: &BTreeMap<String, BTreeMap<String, String>>) -> Vec<String> {
    let mut wrong = Vec::new();
    for (module, used) in graph {
        let Some(own) = layer_of(module) else {
            wrong.push(format!("module `{module}` is in no layer of LAYERS"));
            continue;
        };
        for (target, file) in used {
            match layer_of(target) {
                None => wrong.push(format!(
                    "{file} imports `crate::{target}`, which is in no layer of LAYERS"
                )),
                Some(l) if l > own => wrong.push(format!(
                    "{file} imports `crate::{target}` ({}) from the layer above its own ({})",
                    LAYERS[l].0, LAYERS[own].0
                )),
                _ => {}
            }
        }
    }
    // Cycles, within a layer too: a depth-first search that reports each back edge's loop.
    fn visit(
        m: &str,
        graph: &BTreeMap<String, BTreeMap<String, String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
        wrong: &mut Vec<String>,
    ) {
        if let Some(at) = path.iter().position(|p| p == m) {
            let mut cycle = path[at..].to_vec();
            cycle.push(m.to_string());
            wrong.push(format!("import cycle: {}", cycle.join(" -> ")));
            return;
        }
        if !done.insert(m.to_string()) {
            return;
        }
        path.push(m.to_string());
        if let Some(used) = graph.get(m) {
            for target in used.keys() {
                visit(target, graph, path, done, wrong);
            }
        }
        path.pop();
    }
    let mut done = BTreeSet::new();
    for module in graph.keys() {
        visit(module, graph, &mut Vec::new(), &mut done, &mut wrong);
    }
    wrong
}

#[test]
fn imports_go_down_the_layers_without_cycles() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let graph = imports(&src);
    assert!(
        graph.len() >= 10,
        "read only {} modules from {}",
        graph.len(),
        src.display()
    );
    let wrong = violations(&graph);
    assert!(wrong.is_empty(), "layering broken:\n{}", wrong.join("\n"));
}

/// The checker itself: it must see each form of path, and report an upward import and a
/// cycle by name (a checker that finds nothing would pass any crate).
#[test]
fn the_check_sees_paths_upward_imports_and_cycles() {
    let code = code_only(
        "use crate::kernel::Series; // crate::scene in a comment\n\
         use crate::{block::X, model::{A, B}, numerics};\n\
         let s = \"crate::run\"; let c = '{'; let f = crate::stepper::f(x);\n\
         #[cfg(test)]\nmod tests { use crate::run::Run; }\n",
    );
    let paths = crate_paths(&without_tests(&code));
    let names: Vec<&str> = paths.iter().map(String::as_str).collect();
    assert_eq!(names, ["block", "kernel", "model", "numerics", "stepper"]);

    let mut graph: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
    let edge = |g: &mut BTreeMap<String, BTreeMap<String, String>>, a: &str, b: &str| {
        g.entry(a.into())
            .or_default()
            .insert(b.into(), format!("{a}.rs"));
    };
    edge(&mut graph, "kernel", "stepper");
    edge(&mut graph, "stepper", "kernel");
    let wrong = violations(&graph);
    assert!(
        wrong
            .iter()
            .any(|w| w.contains("kernel.rs imports `crate::stepper`")),
        "{wrong:?}"
    );
    assert!(
        wrong
            .iter()
            .any(|w| w.contains("import cycle: kernel -> stepper -> kernel")),
        "{wrong:?}"
    );
}
