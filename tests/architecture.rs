//! The library's modules depend on each other without cycles: every path a source file names
//! (`use crate::…`, `crate::a::b::Item`, `super::…`) is an edge from its module to the module that
//! defines the item (re-exports followed), and the graph of those edges must be acyclic. A parent
//! declaring and re-exporting its children is not a dependency; its children using it is.
//!
//! The check reads `src/` itself, so it runs in every `cargo test`: a new back edge fails here with
//! the cycle it closes.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// A module: its path from the crate root (`["device", "grbl", "sim"]`).
type Module = Vec<String>;

struct Source {
    module: Module,
    /// The code with comments, strings and test modules removed.
    code: String,
}

fn sources() -> Vec<Source> {
    let src = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    collect(&src, &mut files);
    files
        .into_iter()
        // The binary (`main.rs` and its `cli/`) is another crate.
        .filter(|f| f.file_name().is_some_and(|n| n != "main.rs") && !f.starts_with(src.join("cli")))
        .map(|f| {
            let rel = f.strip_prefix(&src).unwrap();
            let mut module: Module =
                rel.iter().map(|c| c.to_string_lossy().trim_end_matches(".rs").to_string()).collect();
            if matches!(module.last().map(String::as_str), Some("mod" | "lib")) {
                module.pop();
            }
            let text = std::fs::read_to_string(&f).unwrap();
            Source { module, code: strip(&text) }
        })
        .collect()
}

fn collect(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            collect(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// Removes comments, string and char literals, and `#[cfg(test)]` modules (their `super::*`
/// is the file's own module).
fn strip(text: &str) -> String {
    let text = match text.find("#[cfg(test)]\nmod ") {
        Some(at) => &text[..at],
        None => text,
    };
    let b = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < b.len() {
        if b[i..].starts_with(b"//") {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if b[i..].starts_with(b"/*") {
            i += 2;
            while i + 1 < b.len() && !b[i..].starts_with(b"*/") {
                i += 1;
            }
            i += 2;
        } else if b[i] == b'"' || (b[i] == b'r' && b.get(i + 1).is_some_and(|&c| c == b'"' || c == b'#')) {
            // A string, raw or not: skipped to its end.
            let mut hashes = 0;
            if b[i] == b'r' {
                i += 1;
                while b.get(i) == Some(&b'#') {
                    hashes += 1;
                    i += 1;
                }
            }
            i += 1;
            let raw = hashes > 0 || (i >= 2 && b[i - 2] == b'r');
            while i < b.len() {
                if !raw && b[i] == b'\\' {
                    i += 2;
                    continue;
                }
                if b[i] == b'"' && b[i + 1..].iter().take(hashes).filter(|&&c| c == b'#').count() == hashes {
                    i += 1 + hashes;
                    break;
                }
                i += 1;
            }
            out.push_str("\"\"");
        } else if b[i] == b'\'' && b.get(i + 2) == Some(&b'\'') {
            i += 3;
        } else if b[i] == b'\'' && b.get(i + 1) == Some(&b'\\') {
            i += 2;
            while i < b.len() && b[i] != b'\'' {
                i += 1;
            }
            i += 1;
        } else {
            // Copy one whole character.
            let c = text[i..].chars().next().unwrap();
            out.push(c);
            i += c.len_utf8();
        }
    }
    out
}

/// The paths of a `use` tree (`a::{b, c::{d, e}}` → `a::b`, `a::c::d`, `a::c::e`), each as its
/// segments; `self` in a group names the group's own path.
fn expand(tree: &str) -> Vec<Vec<String>> {
    // ` as name` renames drop out; then the spaces.
    let words: Vec<&str> = tree.split_whitespace().collect();
    let mut kept = Vec::new();
    let mut k = 0;
    while k < words.len() {
        if words[k] == "as" {
            // The new name, and any `,`/`}` stuck to it, stay as punctuation.
            let after = words
                .get(k + 1)
                .map_or("", |w| w.trim_start_matches(|c: char| c.is_alphanumeric() || c == '_'));
            kept.push(after);
            k += 2;
        } else {
            kept.push(words[k]);
            k += 1;
        }
    }
    let tree: String = kept.concat();
    let Some(open) = tree.find('{') else {
        return vec![tree.split("::").filter(|s| !s.is_empty()).map(str::to_string).collect()];
    };
    let prefix: Vec<String> =
        tree[..open].split("::").filter(|s| !s.is_empty()).map(str::to_string).collect();
    let inner = &tree[open + 1..tree.rfind('}').unwrap_or(tree.len())];
    // Split the group at its top-level commas.
    let (mut depth, mut start, mut parts) = (0, 0, Vec::new());
    for (k, c) in inner.char_indices() {
        match c {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                parts.push(&inner[start..k]);
                start = k + 1;
            }
            _ => {}
        }
    }
    parts.push(&inner[start..]);
    let mut out = Vec::new();
    for p in parts.into_iter().filter(|p| !p.is_empty()) {
        for rest in expand(p) {
            let mut full = prefix.clone();
            full.extend(rest.into_iter().filter(|s| s != "self"));
            out.push(full);
        }
    }
    out
}

/// Makes `path` (as written in `module`) absolute from the crate root; `None` for another crate.
fn absolute(module: &Module, path: &[String]) -> Option<Module> {
    let mut base: Module = match path.first().map(String::as_str) {
        Some("crate") => Vec::new(),
        Some("super") | Some("self") => module.clone(),
        _ => return None,
    };
    let mut rest = if path[0] == "crate" { &path[1..] } else { path };
    while let Some(first) = rest.first() {
        match first.as_str() {
            "super" => {
                base.pop()?;
            }
            "self" => {}
            _ => break,
        }
        rest = &rest[1..];
    }
    base.extend(rest.iter().cloned());
    Some(base)
}

struct Crate {
    modules: BTreeSet<Module>,
    /// Per module, what its `pub use` re-exports: name → absolute path.
    exports: BTreeMap<Module, BTreeMap<String, Module>>,
}

impl Crate {
    /// The module that defines the item `path` names (re-exports followed).
    fn resolve(&self, path: &Module, depth: usize) -> Module {
        let mut m = path.clone();
        while !m.is_empty() && !self.modules.contains(&m) {
            m.pop();
        }
        if depth < 16 {
            if let Some(name) = path.get(m.len()) {
                if let Some(target) = self.exports.get(&m).and_then(|e| e.get(name)) {
                    let mut t = target.clone();
                    t.extend(path[m.len() + 1..].iter().cloned());
                    return self.resolve(&t, depth + 1);
                }
            }
        }
        m
    }
}

fn graph() -> BTreeMap<Module, BTreeSet<Module>> {
    let sources = sources();
    let modules: BTreeSet<Module> = sources.iter().map(|s| s.module.clone()).collect();
    let use_re = |code: &str| -> Vec<(bool, String)> {
        // Every `use` statement: whether it is `pub`, and its tree.
        let mut out = Vec::new();
        let mut rest = code;
        while let Some(at) = rest.find("use ") {
            let before = &rest[..at];
            let boundary = before.chars().last().is_none_or(|c| !c.is_alphanumeric() && c != '_');
            let Some(end) = rest[at..].find(';') else { break };
            if boundary {
                let public = before.trim_end().ends_with("pub") || before.trim_end().ends_with(')');
                out.push((public, rest[at + 4..at + end].to_string()));
            }
            rest = &rest[at + end.max(4)..];
        }
        out
    };
    let mut exports: BTreeMap<Module, BTreeMap<String, Module>> = BTreeMap::new();
    for s in &sources {
        for (public, tree) in use_re(&s.code) {
            if !public {
                continue;
            }
            for path in expand(&tree) {
                // Relative to the module itself (`pub use control::Monitor`): a child.
                let abs = absolute(&s.module, &path).or_else(|| {
                    let mut child = s.module.clone();
                    child.push(path.first()?.clone());
                    modules.contains(&child).then(|| {
                        let mut full = s.module.clone();
                        full.extend(path.iter().cloned());
                        full
                    })
                });
                if let (Some(abs), Some(name)) = (abs, path.last()) {
                    exports.entry(s.module.clone()).or_default().insert(name.clone(), abs);
                }
            }
        }
    }
    let krate = Crate { modules: modules.clone(), exports };
    let mut edges: BTreeMap<Module, BTreeSet<Module>> = BTreeMap::new();
    for s in &sources {
        let mut paths: Vec<Vec<String>> = use_re(&s.code).into_iter().flat_map(|(_, t)| expand(&t)).collect();
        // Paths written inline: `crate::a::b` and `super::x`.
        let code = s.code.as_bytes();
        for key in ["crate::", "super::"] {
            let mut from = 0;
            while let Some(k) = s.code[from..].find(key) {
                let at = from + k;
                from = at + key.len();
                if at > 0
                    && (code[at - 1].is_ascii_alphanumeric() || code[at - 1] == b'_' || code[at - 1] == b':')
                {
                    continue;
                }
                let len = s.code[at..]
                    .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_' || c == ':'))
                    .unwrap_or(s.code.len() - at);
                paths.push(
                    s.code[at..at + len].split("::").filter(|x| !x.is_empty()).map(str::to_string).collect(),
                );
            }
        }
        for path in paths {
            let Some(abs) = absolute(&s.module, &path) else { continue };
            let to = krate.resolve(&abs, 0);
            // Itself, the crate root, and a parent's own children are not dependencies.
            if to == s.module || to.is_empty() || to.starts_with(&s.module) {
                continue;
            }
            edges.entry(s.module.clone()).or_default().insert(to);
        }
    }
    edges
}

/// A cycle through the graph, if there is one.
fn find_cycle(edges: &BTreeMap<Module, BTreeSet<Module>>) -> Option<Vec<Module>> {
    fn visit(
        m: &Module,
        edges: &BTreeMap<Module, BTreeSet<Module>>,
        state: &mut BTreeMap<Module, u8>,
        stack: &mut Vec<Module>,
    ) -> Option<Vec<Module>> {
        state.insert(m.clone(), 1);
        stack.push(m.clone());
        for n in edges.get(m).into_iter().flatten() {
            match state.get(n) {
                Some(1) => {
                    let at = stack.iter().position(|x| x == n).unwrap();
                    let mut cycle = stack[at..].to_vec();
                    cycle.push(n.clone());
                    return Some(cycle);
                }
                Some(_) => {}
                None => {
                    if let Some(c) = visit(n, edges, state, stack) {
                        return Some(c);
                    }
                }
            }
        }
        stack.pop();
        state.insert(m.clone(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for m in edges.keys() {
        if !state.contains_key(m) {
            if let Some(c) = visit(m, edges, &mut state, &mut Vec::new()) {
                return Some(c);
            }
        }
    }
    None
}

fn name(m: &Module) -> String {
    if m.is_empty() {
        "crate".into()
    } else {
        m.join("::")
    }
}

#[test]
fn the_library_has_no_import_cycles() {
    let edges = graph();
    // The check sees the dependencies that are there (it would pass an empty graph).
    let device_grbl = vec!["device".to_string(), "grbl".to_string()];
    assert!(
        edges.get(&device_grbl).is_some_and(|e| e.contains(&vec!["lang".to_string(), "grbl".to_string()])),
        "device::grbl should depend on lang::grbl: {:?}",
        edges.get(&device_grbl)
    );
    assert!(edges.len() > 60, "{} modules with dependencies", edges.len());
    // Every cycle, each broken at its closing edge to find the next.
    let mut edges = edges;
    let mut cycles = Vec::new();
    while let Some(cycle) = find_cycle(&edges) {
        cycles.push(cycle.iter().map(name).collect::<Vec<_>>().join(" → "));
        let (a, b) = (&cycle[cycle.len() - 2], &cycle[cycle.len() - 1]);
        edges.get_mut(a).map(|e| e.remove(b));
    }
    assert!(cycles.is_empty(), "import cycles:\n{}", cycles.join("\n"));
}

/// The pipeline's layers, lowest first: a module may use its own layer and those below, never one
/// above (the language readers know no scene, the devices no command line).
/// An entry names a top module or a module within one (`input::file`): a module is in the layer
/// of the longest entry that contains it.
const LAYERS: &[&[&str]] = &[
    &["error", "rng", "geom", "input::file"],
    &["curve", "ops", "profile"],
    &["lang", "motion", "text", "fractal", "wire"],
    &["input", "output", "ops::stats"],
    &["scene", "device"],
    &["job", "convert", "session", "view"],
];

#[test]
fn no_module_uses_a_layer_above_its_own() {
    let layer = |m: &Module| {
        let mut best: Option<(usize, usize)> = None;
        for (k, l) in LAYERS.iter().enumerate() {
            for entry in l.iter() {
                let e: Vec<&str> = entry.split("::").collect();
                let inside = e.len() <= m.len() && e.iter().zip(m).all(|(a, b)| *a == b.as_str());
                if inside && best.is_none_or(|(len, _)| e.len() > len) {
                    best = Some((e.len(), k));
                }
            }
        }
        best.map(|(_, k)| k)
    };
    let mut upward = Vec::new();
    for (from, tos) in graph() {
        let Some(lf) = layer(&from) else { panic!("{} is in no layer: add it to LAYERS", name(&from)) };
        for to in tos {
            if layer(&to).is_some_and(|lt| lt > lf) {
                upward.push(format!("{} → {}", name(&from), name(&to)));
            }
        }
    }
    assert!(upward.is_empty(), "modules that use a layer above their own:\n{}", upward.join("\n"));
}

#[test]
fn the_cycle_check_finds_a_cycle() {
    let m = |s: &str| s.split("::").map(str::to_string).collect::<Module>();
    let mut edges = BTreeMap::new();
    edges.insert(m("a"), BTreeSet::from([m("b")]));
    edges.insert(m("b"), BTreeSet::from([m("c")]));
    edges.insert(m("c"), BTreeSet::from([m("a")]));
    let c = find_cycle(&edges).expect("a → b → c → a");
    assert_eq!(c.len(), 4);
    edges.get_mut(&m("c")).unwrap().clear();
    assert!(find_cycle(&edges).is_none());
    assert_eq!(expand("a::{b, c::{d, self}}"), vec![m("a::b"), m("a::c::d"), m("a::c")]);
}
