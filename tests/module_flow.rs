//! The library's modules depend on each other one way, in the order data flows
//! through them (README, "Design"):
//!
//! mesh → generate → voxelize → octree → store → bake → traverse → render → accuracy → scene → bench → viewer → cli
//!
//! with `util` and `geom` below them all. A module may use `util`, `geom`, itself
//! and the modules to its left, never one to its right; the binary (`main.rs`,
//! `cli/`) may use anything. Within a module, sibling files must not use each
//! other in a circle. This reads `src/**/*.rs` as text: `crate::` paths in the
//! library, `svocast::` paths in the binary, `super::` paths between siblings.
//! Unit tests (a file's closing `#[cfg(test)] mod … { … }`, and the `testing.rs`
//! helpers) may reach across the flow to check a module against its consumers,
//! so they are left out.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const BASE: &[&str] = &["util", "geom"];
const FLOW: &[&str] = &[
    "mesh", "generate", "voxelize", "octree", "store", "bake", "traverse", "render", "accuracy", "scene",
    "bench", "viewer", "cli",
];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The file's code without comments and without its closing unit-test module.
fn code(text: &str) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = String::new();
    let mut i = 0;
    while i < lines.len() {
        let line = lines[i];
        if line.starts_with("#[cfg(test)]") {
            let next = lines.get(i + 1).map_or("", |l| l.trim());
            if next.contains("mod ") && next.ends_with('{') {
                break; // the test module runs to the end of the file
            }
            i += 2; // a test-only declaration such as `mod testing;`
            continue;
        }
        let code = line.split("//").next().unwrap_or("");
        out.push_str(code);
        out.push('\n');
        i += 1;
    }
    out
}

/// The first path segment after each `prefix` (both `prefix::a::…` and
/// `prefix::{a::…, b, …}`), with the segment after it.
fn uses(code: &str, prefix: &str) -> Vec<(String, Option<String>)> {
    let ident = |s: &str| -> String { s.chars().take_while(|c| c.is_alphanumeric() || *c == '_').collect() };
    let mut out = Vec::new();
    let mut rest = code;
    while let Some(i) = rest.find(prefix) {
        let before = rest[..i].chars().last();
        rest = &rest[i + prefix.len()..];
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
            continue; // part of a longer path, e.g. super::super::
        }
        let mut paths = Vec::new();
        if let Some(group) = rest.strip_prefix('{') {
            let (mut depth, mut end) = (1, 0);
            for (k, c) in group.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' => depth -= 1,
                    _ => {}
                }
                if depth == 0 {
                    end = k;
                    break;
                }
            }
            let inner = &group[..end];
            let mut depth = 0;
            let mut start = 0;
            for (k, c) in inner.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        paths.push(inner[start..k].trim().to_string());
                        start = k + 1;
                    }
                    _ => {}
                }
            }
            paths.push(inner[start..].trim().to_string());
        } else {
            paths.push(rest.chars().take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':').collect());
        }
        for p in paths.iter().filter(|p| !p.is_empty()) {
            let first = ident(p);
            let second = p.strip_prefix(&first).and_then(|r| r.strip_prefix("::")).map(ident);
            out.push((first, second.filter(|s| !s.is_empty())));
        }
    }
    out
}

fn rank(module: &str) -> Option<usize> {
    FLOW.iter().position(|&m| m == module)
}

struct File {
    /// Top-level module ("cli" for the binary), and the file's module path under it.
    top: String,
    sub: Option<String>,
    binary: bool,
    code: String,
}

fn files() -> Vec<(PathBuf, File)> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut paths = Vec::new();
    rust_files(&src, &mut paths);
    paths.sort();
    let mut out = Vec::new();
    for p in paths {
        let rel: Vec<String> =
            p.strip_prefix(&src).unwrap().iter().map(|c| c.to_string_lossy().into_owned()).collect();
        let stem = |s: &str| s.trim_end_matches(".rs").to_string();
        if rel.last().is_some_and(|f| f == "testing.rs") || rel == ["lib.rs"] {
            continue;
        }
        let (top, sub) = match rel.as_slice() {
            [f] if f == "main.rs" => ("cli".to_string(), None),
            [f] => (stem(f), None),
            [d, f] if f == "mod.rs" => (d.clone(), None),
            [d, f] => (d.clone(), Some(stem(f))),
            _ => panic!("{}: modules nest two deep at most; extend this test", p.display()),
        };
        let binary = rel[0] == "main.rs" || rel[0] == "cli";
        let code = code(&std::fs::read_to_string(&p).unwrap());
        out.push((p, File { top, sub, binary, code }));
    }
    out
}

#[test]
fn no_module_uses_one_to_its_right() {
    let files = files();
    let mut bad = Vec::new();
    let mut seen = BTreeSet::new();
    for (path, f) in &files {
        seen.insert(f.top.clone());
        let prefix = if f.binary { "svocast::" } else { "crate::" };
        for (used, _) in uses(&f.code, prefix) {
            if used == f.top {
                continue;
            }
            let ok = if f.binary {
                BASE.contains(&used.as_str()) || rank(&used).is_some()
            } else if BASE.contains(&f.top.as_str()) {
                BASE.contains(&used.as_str()) && (f.top == "geom" || used == "util")
            } else {
                match (rank(&f.top), rank(&used)) {
                    _ if BASE.contains(&used.as_str()) => true,
                    (Some(a), Some(b)) => b < a,
                    _ => false,
                }
            };
            if !ok {
                bad.push(format!("{}: {} uses {used}", path.display(), f.top));
            }
        }
    }
    assert!(bad.is_empty(), "imports against the flow {FLOW:?} (base {BASE:?}):\n{}", bad.join("\n"));
    // Every module is placed in the flow, so a new one cannot slip past it.
    for m in &seen {
        assert!(BASE.contains(&m.as_str()) || rank(m).is_some(), "module {m} is not in the flow; place it");
    }
}

#[test]
fn sibling_files_do_not_use_each_other_in_a_circle() {
    let files = files();
    // Items a parent module re-exports from a sibling (`pub use sibling::{A, B}`).
    let mut reexport: BTreeMap<(String, String), String> = BTreeMap::new();
    let mut siblings: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for (_, f) in &files {
        if let Some(s) = &f.sub {
            siblings.entry(f.top.clone()).or_default().insert(s.clone());
        }
    }
    for (_, f) in files.iter().filter(|(_, f)| f.sub.is_none()) {
        for line in f.code.lines().map(str::trim).filter(|l| l.starts_with("pub use ")) {
            let body = line.trim_start_matches("pub use ").trim_end_matches(';');
            let Some((module, items)) = body.split_once("::") else { continue };
            let items = items.trim_start_matches('{').trim_end_matches('}');
            for item in items.split(',').map(|i| i.trim().rsplit("::").next().unwrap_or("").to_string()) {
                reexport.insert((f.top.clone(), item), module.to_string());
            }
        }
    }
    let mut edges: BTreeMap<(String, String), BTreeSet<String>> = BTreeMap::new();
    for (_, f) in &files {
        let Some(me) = &f.sub else { continue };
        let sibs = &siblings[&f.top];
        let own = if f.binary && f.top == "cli" {
            "crate::cli::".to_string()
        } else {
            format!("crate::{}::", f.top)
        };
        let mut targets: Vec<String> = uses(&f.code, "super::").into_iter().map(|(a, _)| a).collect();
        if !f.binary || f.top == "cli" {
            targets.extend(uses(&f.code, &own).into_iter().map(|(a, _)| a));
        }
        for t in targets {
            let to = if sibs.contains(&t) { Some(t) } else { reexport.get(&(f.top.clone(), t)).cloned() };
            if let Some(to) = to.filter(|to| to != me) {
                edges.entry((f.top.clone(), me.clone())).or_default().insert(to);
            }
        }
    }
    // Depth-first search for a cycle among each module's files.
    fn visit(
        top: &str,
        n: &str,
        edges: &BTreeMap<(String, String), BTreeSet<String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(i) = path.iter().position(|p| p == n) {
            let mut cycle = path[i..].to_vec();
            cycle.push(n.to_string());
            return Some(cycle);
        }
        if done.contains(n) {
            return None;
        }
        path.push(n.to_string());
        for next in edges.get(&(top.to_string(), n.to_string())).into_iter().flatten() {
            if let Some(c) = visit(top, next, edges, path, done) {
                return Some(c);
            }
        }
        path.pop();
        done.insert(n.to_string());
        None
    }
    for (top, subs) in &siblings {
        let mut done = BTreeSet::new();
        for s in subs {
            if let Some(c) = visit(top, s, &edges, &mut Vec::new(), &mut done) {
                panic!("files of module {top} use each other in a circle: {}", c.join(" → "));
            }
        }
    }
    // The check sees the edges it should: a known one-way use.
    assert!(edges.get(&("store".into(), "loader".into())).is_some_and(|e| e.contains("file")), "{edges:?}");
}

/// The checker itself finds imports in the forms the code uses.
#[test]
fn the_checker_reads_use_forms() {
    let c = code("use crate::octree::{NodeStore, NIL};\nuse crate::{geom::RootCube, util};\n// crate::viewer in a comment\nlet x = crate::render::shade(1);\n#[cfg(test)]\nmod tests {\n    use crate::bench::X;\n}\n");
    let got: Vec<String> = uses(&c, "crate::").into_iter().map(|(a, _)| a).collect();
    assert_eq!(got, ["octree", "geom", "util", "render"]);
}
