//! Rules of the house that the compiler does not check, read from the sources of every
//! workspace crate (`crates/*/src`, `plugins/*/src`, the root `src/`):
//!
//! - no function in library code is longer than 100 lines, and no file longer than 800 (a test
//!   module at the end of a file is not library code);
//! - no file-level import cycle inside a crate: the graph "file A names an item of file B"
//!   (`use crate::b::..`, `use super::..`, inline `crate::b::..` paths) has no cycle. A parent
//!   module re-exporting or declaring its own children is not an edge, so `mod.rs` may
//!   `pub use child::Item` while the child uses `super::Shared`. An item named through a
//!   re-export counts as an item of the file that defines it, so `use crate::scenario::Thing`
//!   (re-exported from `scenario/b.rs`) is an edge to `b`; the cycles that seeing through
//!   re-exports found and that are not untangled yet are listed in [`KNOWN_CYCLES`].
//!
//! The checks are lexical (comments and strings are blanked first), which is enough for this
//! code base's style; a failure names the function or the files of the cycle.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const MAX_FUNCTION_LINES: usize = 100;
const MAX_FILE_LINES: usize = 800;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Every `src/` folder of the workspace.
fn source_dirs() -> Vec<PathBuf> {
    let mut dirs = vec![root().join("src")];
    for group in ["crates", "plugins"] {
        let mut members: Vec<PathBuf> = std::fs::read_dir(root().join(group))
            .unwrap()
            .map(|e| e.unwrap().path().join("src"))
            .filter(|p| p.is_dir())
            .collect();
        members.sort();
        dirs.extend(members);
    }
    dirs
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// The text with comments, string and char literals blanked (newlines kept), and a trailing
/// `#[cfg(test)] mod tests { .. }` removed.
fn code_only(text: &str) -> String {
    let b: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        let next = b.get(i + 1).copied();
        if c == '/' && next == Some('/') {
            while i < b.len() && b[i] != '\n' {
                i += 1;
            }
        } else if c == '/' && next == Some('*') {
            i += 2;
            while i + 1 < b.len() && !(b[i] == '*' && b[i + 1] == '/') {
                if b[i] == '\n' {
                    out.push('\n');
                }
                i += 1;
            }
            i += 2;
        } else if c == 'r' && (next == Some('#') || next == Some('"')) && is_raw_start(&b, i) {
            let mut hashes = 0;
            let mut j = i + 1;
            while b.get(j) == Some(&'#') {
                hashes += 1;
                j += 1;
            }
            j += 1;
            loop {
                if j >= b.len() {
                    break;
                }
                if b[j] == '"' && (0..hashes).all(|k| b.get(j + 1 + k) == Some(&'#')) {
                    j += 1 + hashes;
                    break;
                }
                if b[j] == '\n' {
                    out.push('\n');
                }
                j += 1;
            }
            out.push_str("\"\"");
            i = j;
        } else if c == '"' {
            i += 1;
            while i < b.len() && b[i] != '"' {
                if b[i] == '\\' {
                    i += 1;
                }
                if i < b.len() && b[i] == '\n' {
                    out.push('\n');
                }
                i += 1;
            }
            out.push_str("\"\"");
            i += 1;
        } else if c == '\'' && is_char_literal(&b, i) {
            let mut j = i + 1;
            if b[j] == '\\' {
                j += 1;
            }
            j += 1;
            while j < b.len() && b[j] != '\'' {
                j += 1;
            }
            out.push_str("' '");
            i = j + 1;
        } else {
            out.push(c);
            i += 1;
        }
    }
    // The last `#[cfg(test)] mod name { .. }` block and what follows it are tests; a
    // `#[cfg(test)] mod name;` declaration (a test-only file) is left out alone, so the
    // re-exports after it still count.
    let Some(at) = out.rfind("#[cfg(test)]") else {
        return out;
    };
    let rest = out[at..].trim_start_matches("#[cfg(test)]").trim_start();
    let Some(item) = rest.strip_prefix("mod ") else {
        return out;
    };
    let name_end = item
        .find(|c: char| !(c.is_alphanumeric() || c == '_'))
        .unwrap_or(item.len());
    if item[name_end..].trim_start().starts_with(';') {
        let end = at + out[at..].find(';').map_or(out.len() - at, |k| k + 1);
        return format!("{}{}", &out[..at], &out[end..]);
    }
    out[..at].to_string()
}

fn is_raw_start(b: &[char], i: usize) -> bool {
    let before_ok = i == 0 || !(b[i - 1].is_alphanumeric() || b[i - 1] == '_');
    let mut j = i + 1;
    while b.get(j) == Some(&'#') {
        j += 1;
    }
    before_ok && b.get(j) == Some(&'"')
}

fn is_char_literal(b: &[char], i: usize) -> bool {
    // 'x' or '\n' (a lifetime like 'a has no closing quote right after).
    matches!(
        (b.get(i + 1), b.get(i + 2)),
        (Some('\\'), _) | (Some(_), Some('\''))
    )
}

/// `(name, first line, line count)` of every function with a body.
fn functions(code: &str) -> Vec<(String, usize, usize)> {
    let lines: Vec<&str> = code.lines().collect();
    let mut out = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let Some(name) = fn_name(line) else { continue };
        let mut depth = 0i64;
        let mut started = false;
        for (j, l) in lines.iter().enumerate().skip(i) {
            for ch in l.chars() {
                match ch {
                    '{' => {
                        depth += 1;
                        started = true;
                    }
                    '}' => depth -= 1,
                    _ => {}
                }
            }
            if !started && l.trim_end().ends_with(';') {
                break;
            }
            if started && depth <= 0 {
                out.push((name.clone(), i + 1, j - i + 1));
                break;
            }
        }
    }
    out
}

fn fn_name(line: &str) -> Option<String> {
    let words: Vec<&str> = line.split_whitespace().collect();
    let at = words.iter().position(|w| *w == "fn")?;
    let qualifiers_ok = words[..at].iter().all(|w| {
        matches!(
            *w,
            "pub" | "const" | "async" | "unsafe" | "extern" | "default"
        ) || w.starts_with("pub(")
            || w.starts_with('"')
    });
    let name: String = words
        .get(at + 1)?
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .collect();
    (qualifiers_ok && !name.is_empty()).then_some(name)
}

#[test]
fn no_library_function_is_longer_than_100_lines() {
    let mut long = Vec::new();
    for dir in source_dirs() {
        let mut files = Vec::new();
        rust_files(&dir, &mut files);
        for f in files {
            let code = code_only(&std::fs::read_to_string(&f).unwrap());
            for (name, line, n) in functions(&code) {
                if n > MAX_FUNCTION_LINES {
                    let shown = f.strip_prefix(root()).unwrap_or(&f).display().to_string();
                    long.push(format!("{shown}:{line} `{name}`: {n} lines"));
                }
            }
        }
    }
    assert!(
        long.is_empty(),
        "functions over {MAX_FUNCTION_LINES} lines (split them into steps with one job each):\n  {}",
        long.join("\n  ")
    );
}

#[test]
fn no_library_file_is_longer_than_800_lines() {
    let mut long = Vec::new();
    for dir in source_dirs() {
        let mut files = Vec::new();
        rust_files(&dir, &mut files);
        for f in files {
            let n = code_only(&std::fs::read_to_string(&f).unwrap())
                .lines()
                .count();
            if n > MAX_FILE_LINES {
                let shown = f.strip_prefix(root()).unwrap_or(&f).display().to_string();
                long.push(format!("{shown}: {n} lines"));
            }
        }
    }
    assert!(
        long.is_empty(),
        "files over {MAX_FILE_LINES} lines of library code (split them into modules with one \
         job each):\n  {}",
        long.join("\n  ")
    );
}

type Module = Vec<String>;

/// The module path of a file below `src` (`scenario/mod.rs` -> `scenario`).
fn module_of(src: &Path, file: &Path) -> Module {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let mut parts: Module = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().to_string())
        .collect();
    if matches!(
        parts.last().map(String::as_str),
        Some("mod" | "lib" | "main")
    ) {
        parts.pop();
    }
    parts
}

/// Expands `a::{b, c::{d, e}}` into `a::b`, `a::c::d`, `a::c::e`.
fn expand_use(tree: &str) -> Vec<String> {
    let tree = tree.trim();
    let Some(open) = tree.find('{') else {
        return vec![tree.to_string()];
    };
    let prefix = tree[..open].trim_end_matches("::").trim();
    let inner = tree[open + 1..].trim_end().trim_end_matches('}');
    let mut parts = Vec::new();
    let mut depth = 0;
    let mut cur = String::new();
    for ch in inner.chars() {
        match ch {
            '{' => depth += 1,
            '}' => depth -= 1,
            _ => {}
        }
        if ch == ',' && depth == 0 {
            parts.push(std::mem::take(&mut cur));
        } else {
            cur.push(ch);
        }
    }
    parts.push(cur);
    parts
        .iter()
        .filter(|p| !p.trim().is_empty())
        .flat_map(|p| expand_use(p))
        .map(|p| format!("{prefix}::{p}"))
        .collect()
}

/// The modules a file names items of, as absolute module paths (unresolved).
fn named_paths(module: &Module, code: &str, files: &BTreeSet<Module>) -> Vec<Module> {
    let mut out = Vec::new();
    let flat = code.replace('\n', " ");
    for stmt in flat.split(';') {
        let Some(at) = stmt.find("use ") else {
            continue;
        };
        let head = stmt[..at].trim();
        if !(head.is_empty() || head.ends_with("pub") || head.ends_with(')') || head.ends_with(']'))
        {
            continue;
        }
        for u in expand_use(&stmt[at + 4..]) {
            let u = u.split(" as ").next().unwrap_or("").trim().to_string();
            let segs: Vec<&str> = u.split("::").map(str::trim).collect();
            let target: Module = match segs[0] {
                "crate" => segs[1..].iter().map(|s| s.to_string()).collect(),
                "self" => module
                    .iter()
                    .cloned()
                    .chain(segs[1..].iter().map(|s| s.to_string()))
                    .collect(),
                "super" => {
                    let ups = segs.iter().take_while(|s| **s == "super").count();
                    let keep = module.len().saturating_sub(ups);
                    module[..keep]
                        .iter()
                        .cloned()
                        .chain(segs[ups..].iter().map(|s| s.to_string()))
                        .collect()
                }
                first => {
                    let mut child = module.clone();
                    child.push(first.to_string());
                    if !files.contains(&child) {
                        continue;
                    }
                    module
                        .iter()
                        .cloned()
                        .chain(segs.iter().map(|s| s.to_string()))
                        .collect()
                }
            };
            out.push(target);
        }
    }
    let mut rest = code;
    while let Some(at) = rest.find("crate::") {
        let before = rest[..at].chars().last();
        let tail = &rest[at + 7..];
        if !before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == '$') {
            let path: Module = tail
                .split(|c: char| !(c.is_alphanumeric() || c == '_' || c == ':'))
                .next()
                .unwrap_or("")
                .split("::")
                .filter(|s| !s.is_empty())
                .map(str::to_string)
                .collect();
            out.push(path);
        }
        rest = tail;
    }
    out
}

/// The file module that holds a path: its longest prefix that is a file.
fn resolve(path: &Module, files: &BTreeSet<Module>) -> Module {
    (0..=path.len())
        .rev()
        .map(|n| path[..n].to_vec())
        .find(|p| files.contains(p))
        .unwrap_or_default()
}

/// The items files re-export (`pub use path::item;`, `pub use path::{a, b as c};`): `(file,
/// name) -> the file that defines it`, so an import through a re-export counts as an import
/// of the defining file.
fn reexports(
    codes: &BTreeMap<Module, String>,
    files: &BTreeSet<Module>,
) -> BTreeMap<(Module, String), Module> {
    let mut out = BTreeMap::new();
    for (m, code) in codes {
        let flat = code.replace('\n', " ");
        for stmt in flat.split(';') {
            let Some(at) = stmt.find("use ") else {
                continue;
            };
            if !stmt[..at].trim().starts_with("pub") {
                continue;
            }
            for u in expand_use(&stmt[at + 4..]) {
                let mut parts = u.split(" as ");
                let path = parts.next().unwrap_or("").trim().to_string();
                let name = match parts.next() {
                    Some(alias) => alias.trim().to_string(),
                    None => path.rsplit("::").next().unwrap_or("").trim().to_string(),
                };
                if name.is_empty() || name == "*" || name == "self" {
                    continue;
                }
                for target in named_paths(m, &format!("use {path};"), files) {
                    let t = resolve(&target, files);
                    if t != *m {
                        out.insert((m.clone(), name.clone()), t);
                    }
                }
            }
        }
    }
    out
}

/// The file that defines what `path` names: the file module holding it, followed through
/// re-exports of the item after it.
fn defining_file(
    path: &Module,
    files: &BTreeSet<Module>,
    reexported: &BTreeMap<(Module, String), Module>,
) -> Module {
    let mut t = resolve(path, files);
    for _ in 0..8 {
        let Some(item) = path.get(t.len()) else {
            break;
        };
        match reexported.get(&(t.clone(), item.clone())) {
            Some(next) if *next != t => t = next.clone(),
            _ => break,
        }
    }
    t
}

fn import_graph(src: &Path) -> BTreeMap<Module, BTreeSet<Module>> {
    let mut paths = Vec::new();
    rust_files(src, &mut paths);
    let codes: BTreeMap<Module, String> = paths
        .iter()
        .map(|p| {
            (
                module_of(src, p),
                code_only(&std::fs::read_to_string(p).unwrap()),
            )
        })
        .collect();
    let files: BTreeSet<Module> = codes.keys().cloned().collect();
    let reexported = reexports(&codes, &files);
    let mut graph = BTreeMap::new();
    for (m, code) in &codes {
        let mut edges = BTreeSet::new();
        for target in named_paths(m, code, &files) {
            let t = defining_file(&target, &files, &reexported);
            let own_descendant = t.len() > m.len() && t[..m.len()] == m[..];
            if t != *m && !own_descendant {
                edges.insert(t);
            }
        }
        graph.insert(m.clone(), edges);
    }
    graph
}

/// Strongly connected components with more than one file (Tarjan).
fn cycles(graph: &BTreeMap<Module, BTreeSet<Module>>) -> Vec<Vec<Module>> {
    struct State<'a> {
        graph: &'a BTreeMap<Module, BTreeSet<Module>>,
        index: BTreeMap<&'a Module, usize>,
        low: BTreeMap<&'a Module, usize>,
        stack: Vec<&'a Module>,
        on_stack: BTreeSet<&'a Module>,
        next: usize,
        out: Vec<Vec<Module>>,
    }
    fn visit<'a>(s: &mut State<'a>, v: &'a Module) {
        s.index.insert(v, s.next);
        s.low.insert(v, s.next);
        s.next += 1;
        s.stack.push(v);
        s.on_stack.insert(v);
        for w in &s.graph[v] {
            let Some((w, _)) = s.graph.get_key_value(w) else {
                continue;
            };
            if !s.index.contains_key(w) {
                visit(s, w);
                let lw = s.low[w];
                let lv = s.low.get_mut(v).unwrap();
                *lv = (*lv).min(lw);
            } else if s.on_stack.contains(w) {
                let iw = s.index[w];
                let lv = s.low.get_mut(v).unwrap();
                *lv = (*lv).min(iw);
            }
        }
        if s.low[v] == s.index[v] {
            let mut comp = Vec::new();
            loop {
                let w = s.stack.pop().unwrap();
                s.on_stack.remove(w);
                comp.push(w.clone());
                if w == v {
                    break;
                }
            }
            if comp.len() > 1 {
                comp.sort();
                s.out.push(comp);
            }
        }
    }
    let mut s = State {
        graph,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on_stack: BTreeSet::new(),
        next: 0,
        out: Vec::new(),
    };
    for v in graph.keys() {
        if !s.index.contains_key(v) {
            visit(&mut s, v);
        }
    }
    s.out
}

/// Cycles that seeing through re-exports found and that are not untangled yet, each with what
/// untangling it takes (issue "The open house", item 3). The test fails when one of them is
/// gone (take it off this list) as well as when a new one appears.
const KNOWN_CYCLES: &[(&str, &str)] = &[
    (
        "crates/shopfloor_core: core_plugin <-> env <-> nav_metrics::episode <-> \
         nav_metrics::proxemics <-> nav_metrics::systems <-> navigation::fields <-> \
         navigation::plugin <-> observation::builtin <-> observation::field <-> \
         observation::layout <-> people <-> schedule <-> social",
        "every builder adds `CorePlugin` (schedule names core_plugin), which builds the core's \
         plugins, each naming the builder; and the observation layout types and the builder \
         that registers fields name each other. Found on 2026-12-25, when a test-only \
         `mod` declaration in lib.rs stopped hiding the crate root's re-exports from this test \
         (it had hidden all but the observation part): the builder's constructor wants to live \
         with the core plugin, and the layout in a module below both",
    ),
    (
        "crates/shopfloor_core: scenario::distribution <-> scenario::map <-> scenario::schema \
         <-> scenario::validate",
        "the schema's types (Scenario, Variation, MapConfig, Rgb) live beside the functions \
         that draw and check them; the pure-data scenario crate separates them",
    ),
];

#[test]
fn no_file_level_import_cycles_inside_a_crate() {
    let mut found = Vec::new();
    for src in source_dirs() {
        for comp in cycles(&import_graph(&src)) {
            let names: Vec<String> = comp
                .iter()
                .map(|m| {
                    if m.is_empty() {
                        "lib".into()
                    } else {
                        m.join("::")
                    }
                })
                .collect();
            let crate_dir = src.parent().unwrap();
            let shown = crate_dir.strip_prefix(root()).unwrap_or(crate_dir);
            found.push(format!("{}: {}", shown.display(), names.join(" <-> ")));
        }
    }
    let known: Vec<&str> = KNOWN_CYCLES.iter().map(|(c, _)| *c).collect();
    let new: Vec<&String> = found
        .iter()
        .filter(|c| !known.contains(&c.as_str()))
        .collect();
    let gone: Vec<&&str> = known
        .iter()
        .filter(|c| !found.iter().any(|f| f == **c))
        .collect();
    assert!(
        new.is_empty(),
        "file-level import cycles, re-exports seen through (move what both sides need into a \
         module of its own, or let one side stop naming the other):\n  {}",
        new.iter()
            .map(|c| c.as_str())
            .collect::<Vec<_>>()
            .join("\n  ")
    );
    assert!(
        gone.is_empty(),
        "these cycles are gone: take them off KNOWN_CYCLES:\n  {}",
        gone.iter().map(|c| **c).collect::<Vec<_>>().join("\n  ")
    );
}

#[test]
fn the_checks_see_what_they_should() {
    let code = code_only(
        "fn a() {\n    let s = \"}\";\n}\n// fn b() {\n#[cfg(test)]\nmod tests {\n fn c() {}\n}\n",
    );
    assert_eq!(functions(&code), vec![("a".to_string(), 1, 3)]);
    // A test-only file declared before the crate root's re-exports hides none of them.
    let root = code_only("mod a;\n#[cfg(test)]\nmod support;\npub use a::Thing;\n");
    assert!(
        root.contains("pub use a::Thing;") && !root.contains("support"),
        "{root}"
    );
    let mut g = BTreeMap::new();
    let (a, b): (Module, Module) = (vec!["a".into()], vec!["b".into()]);
    g.insert(a.clone(), BTreeSet::from([b.clone()]));
    g.insert(b.clone(), BTreeSet::from([a.clone()]));
    assert_eq!(cycles(&g), vec![vec![a, b]]);
    assert_eq!(
        expand_use("crate::x::{y, z::{p, q}}"),
        vec!["crate::x::y", "crate::x::z::p", "crate::x::z::q"]
    );
    // `a` uses an item that the crate root re-exports from `b`, and `b` uses `a`: a cycle the
    // re-export hid.
    let mut codes = BTreeMap::new();
    codes.insert(Vec::new(), "mod a; mod b; pub use b::Thing;".to_string());
    codes.insert(vec!["a".to_string()], "use crate::Thing;".to_string());
    codes.insert(vec!["b".to_string()], "use crate::a::other;".to_string());
    let files: BTreeSet<Module> = codes.keys().cloned().collect();
    let reexported = reexports(&codes, &files);
    assert_eq!(
        defining_file(&vec!["Thing".to_string()], &files, &reexported),
        vec!["b".to_string()]
    );
}
