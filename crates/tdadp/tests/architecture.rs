//! The library's floors (docs/architecture in the crate docs): each module uses only modules
//! of its own floor or below, and no two modules use each other, directly or through others.
//! Read from the sources: every `crate::NAME` a file of module M mentions is an edge M → NAME.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Bottom to top. A module may use any module of its floor or a lower one.
const FLOORS: &[&[&str]] = &[
    &[
        "kernels", "seed", "error", "config", "metrics", "lq", "budget",
    ],
    &["approx", "delay", "reference", "plant", "learning"],
    &["control"],
    &["sim"],
    &["scenario"],
    &["experiment"],
];

fn floor_of(module: &str) -> usize {
    FLOORS
        .iter()
        .position(|f| f.contains(&module))
        .unwrap_or_else(|| panic!("module `{module}` is on no floor: add it to FLOORS"))
}

/// The top-level module of a source file (src/x.rs or src/x/...).
fn module_of(path: &Path, src: &Path) -> Option<String> {
    let rel = path.strip_prefix(src).ok()?;
    let first = rel
        .components()
        .next()?
        .as_os_str()
        .to_string_lossy()
        .into_owned();
    let name = first.trim_end_matches(".rs").to_string();
    (name != "lib").then_some(name)
}

fn sources(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            sources(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The edges module → modules it uses.
fn edges() -> BTreeMap<String, BTreeSet<String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    sources(&src, &mut files);
    let mut graph: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for file in files {
        let Some(module) = module_of(&file, &src) else {
            continue;
        };
        // Code only: a doc link to a module above is documentation, not a use.
        let text: String = std::fs::read_to_string(&file)
            .unwrap()
            .lines()
            .filter(|l| !l.trim_start().starts_with("//"))
            .collect::<Vec<_>>()
            .join("\n");
        let uses = graph.entry(module.clone()).or_default();
        for (i, _) in text.match_indices("crate::") {
            let name: String = text[i + 7..]
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            // `crate::Real` and other items of the crate root are not modules, nor are the
            // exported macros (`crate::settings!`), which live at the root too.
            let macro_call = text[i + 7 + name.len()..].starts_with('!');
            if !name.is_empty()
                && name.chars().next().unwrap().is_lowercase()
                && name != module
                && !macro_call
            {
                uses.insert(name);
            }
        }
    }
    graph
}

#[test]
fn every_module_uses_only_its_floor_and_below() {
    for (module, uses) in edges() {
        for used in uses {
            assert!(
                floor_of(&used) <= floor_of(&module),
                "`{module}` (floor {}) uses `{used}` (floor {}), a floor above it",
                floor_of(&module),
                floor_of(&used)
            );
        }
    }
}

#[test]
fn no_modules_use_each_other() {
    let graph = edges();
    // Depth-first search for a cycle.
    fn visit(
        m: &str,
        graph: &BTreeMap<String, BTreeSet<String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) {
        if let Some(at) = path.iter().position(|p| p == m) {
            panic!("import circle: {} → {m}", path[at..].join(" → "));
        }
        if done.contains(m) {
            return;
        }
        path.push(m.to_string());
        for next in graph.get(m).into_iter().flatten() {
            visit(next, graph, path, done);
        }
        path.pop();
        done.insert(m.to_string());
    }
    let mut done = BTreeSet::new();
    for m in graph.keys() {
        visit(m, &graph, &mut Vec::new(), &mut done);
    }
}

/// Equation references come in one greppable form, `eq. (N)` (a newcomer finds eq. (57) by
/// grepping `eq. (57)`): no `Eq. (N)`, `eq. N` or `equation N` in the library's sources.
#[test]
fn equation_references_have_one_form() {
    let src = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/src"));
    let mut files = Vec::new();
    sources(src, &mut files);
    let mut bad = Vec::new();
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        for (n, line) in text.lines().enumerate() {
            let lower = line.to_lowercase();
            let other_form = ["eq. ", "equation "].iter().any(|p| {
                lower.match_indices(p).any(|(i, _)| {
                    let next = lower[i + p.len()..].chars().next();
                    next.is_some_and(|c| c.is_ascii_digit())
                })
            });
            if line.contains("Eq. (") || other_form {
                bad.push(format!("{}:{}: {}", f.display(), n + 1, line.trim()));
            }
        }
    }
    assert!(bad.is_empty(), "write eq. (N):\n{}", bad.join("\n"));
}

/// The items `control/mod.rs` itself defines (not the ones it re-exports): the names after
/// `fn`, `struct`, `enum`, `trait`, `const`, `static` or `type` on its top-level lines.
fn items_defined_in_control_mod(src: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(src.join("control/mod.rs")).unwrap();
    let keywords = ["fn", "struct", "enum", "trait", "const", "static", "type"];
    let mut names = Vec::new();
    for line in text
        .lines()
        .filter(|l| !l.starts_with(' ') && !l.starts_with("//"))
    {
        let words: Vec<&str> = line
            .split(|c: char| !(c.is_alphanumeric() || c == '_'))
            .filter(|w| !w.is_empty())
            .collect();
        if let Some(i) = words.iter().position(|w| keywords.contains(w))
            && let Some(name) = words.get(i + 1)
        {
            names.push(name.to_string());
        }
    }
    names
}

/// The `use` statements of `text` (each up to its `;`) that start with `prefix`.
fn use_statements<'a>(text: &'a str, prefix: &str) -> Vec<&'a str> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find(prefix) {
        let stmt = &rest[i..];
        let end = stmt.find(';').unwrap_or(stmt.len());
        out.push(&stmt[..end]);
        rest = &stmt[end..];
    }
    out
}

/// The control registry has a file of its own: no kind (no file of `control/` but its
/// `mod.rs`) uses an item that `control/mod.rs` defines, by `super::` or `crate::control::`.
/// `mod.rs` declares the modules and re-exports; re-exported names are fine to use.
#[test]
fn no_kind_uses_an_item_of_control_mod() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let defined = items_defined_in_control_mod(&src);
    let mut files = Vec::new();
    sources(&src.join("control"), &mut files);
    let mut bad = Vec::new();
    for file in files.iter().filter(|f| !f.ends_with("control/mod.rs")) {
        let text = std::fs::read_to_string(file).unwrap();
        let code: String = text
            .lines()
            .filter(|l| !l.trim_start().starts_with("//"))
            .collect::<Vec<_>>()
            .join("\n");
        // The path that names control/mod.rs from this file: `super::` from control/x.rs
        // and control/x/mod.rs, `super::super::` one level further down.
        let depth = file
            .strip_prefix(src.join("control"))
            .unwrap()
            .components()
            .count();
        let is_mod = file.ends_with("mod.rs");
        let up = match (depth, is_mod) {
            (1, _) | (2, true) => "use super::",
            (2, false) | (3, true) => "use super::super::",
            _ => "use super::super::super::",
        };
        let mut statements = use_statements(&code, up);
        statements.extend(use_statements(&code, "crate::control::"));
        for stmt in statements {
            let words: BTreeSet<&str> = stmt
                .split(|c: char| !(c.is_alphanumeric() || c == '_'))
                .collect();
            for name in &defined {
                if words.contains(name.as_str()) {
                    bad.push(format!("{}: {name} ({})", file.display(), stmt.trim()));
                }
            }
        }
    }
    assert!(
        bad.is_empty(),
        "items of control/mod.rs used by a kind (move them to control/registry.rs or \
         control/controller.rs):\n{}",
        bad.join("\n")
    );
}
