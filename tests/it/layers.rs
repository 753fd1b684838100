//! The layers of `src/` form no cycle, and the rules the book's layout
//! states hold: the study file is read at the edge (nothing below the
//! pipeline imports `study`), `dem` knows nothing of studies, scenes or
//! statistics, `fit` knows nothing of DEM, and inside `dem` the files import
//! each other without a cycle. The graph is read from the source: every
//! `crate::X` path in a file of module Y is an edge Y → X (tests excluded).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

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

/// The module a file belongs to: its top-level module, or `dem::file` for
/// the solver's own files.
fn module_of(rel: &Path) -> Option<String> {
    let parts: Vec<String> = rel
        .with_extension("")
        .iter()
        .map(|c| c.to_string_lossy().into_owned())
        .collect();
    match parts.as_slice() {
        [one] if one == "lib" || one == "main" => None,
        [top, sub, ..] if top == "dem" && sub != "mod" => Some(format!("dem::{sub}")),
        [top, ..] => Some(top.clone()),
        [] => None,
    }
}

/// Identifiers after `crate::` (and inside `crate::{...}`), two deep.
fn targets(text: &str, dem_files: &BTreeSet<String>) -> BTreeSet<String> {
    let code = match text.find("#[cfg(test)]") {
        Some(i) => &text[..i],
        None => text,
    };
    let code: String = code
        .lines()
        .filter(|l| !l.trim_start().starts_with("//"))
        .collect::<Vec<_>>()
        .join("\n");
    let ident = |s: &str| -> Vec<String> {
        s.split("::")
            .map(|p| {
                p.chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect::<String>()
            })
            .collect()
    };
    let mut out = BTreeSet::new();
    let mut add = |path: &str| {
        let p = ident(path);
        if let Some(top) = p.first().filter(|t| !t.is_empty()) {
            match p.get(1) {
                Some(sub) if top == "dem" && dem_files.contains(sub) => {
                    out.insert(format!("dem::{sub}"));
                }
                _ => {
                    out.insert(top.clone());
                }
            }
        }
    };
    let mut rest = code.as_str();
    while let Some(i) = rest.find("crate::") {
        rest = &rest[i + 7..];
        if let Some(group) = rest.strip_prefix('{') {
            let end = group.find('}').unwrap_or(group.len());
            for item in group[..end].split(',') {
                add(item.trim());
            }
        } else {
            add(rest);
        }
    }
    out
}

fn graph() -> BTreeMap<String, BTreeSet<String>> {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let dem_files: BTreeSet<String> = std::fs::read_dir(src.join("dem"))
        .unwrap()
        .map(|e| {
            e.unwrap()
                .path()
                .with_extension("")
                .file_name()
                .unwrap()
                .to_string_lossy()
                .into_owned()
        })
        .collect();
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for f in files {
        let rel = f.strip_prefix(&src).unwrap();
        let Some(m) = module_of(rel) else { continue };
        let text = std::fs::read_to_string(&f).unwrap();
        let mut t = targets(&text, &dem_files);
        t.remove(&m);
        // A dem file naming `crate::dem::X` items re-exported at the top
        // reaches `dem` itself, not another file.
        if m.starts_with("dem::") {
            t.remove("dem");
        }
        g.entry(m).or_default().extend(t);
    }
    g
}

/// A cycle through `start`, if any (depth-first search).
fn cycle(g: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        n: &str,
        g: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        path: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(n.to_string(), 1);
        path.push(n.to_string());
        for m in g.get(n).into_iter().flatten() {
            match state.get(m.as_str()).copied().unwrap_or(0) {
                1 => {
                    let i = path.iter().position(|p| p == m).unwrap();
                    let mut c = path[i..].to_vec();
                    c.push(m.clone());
                    return Some(c);
                }
                0 => {
                    if let Some(c) = visit(m, g, state, path) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        path.pop();
        state.insert(n.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in g.keys() {
        if state.get(n.as_str()).copied().unwrap_or(0) == 0 {
            let mut path = Vec::new();
            if let Some(c) = visit(n, g, &mut state, &mut path) {
                return Some(c);
            }
        }
    }
    None
}

#[test]
fn the_layers_form_no_cycle_and_keep_their_rules() {
    let g = graph();
    let listing: String = g
        .iter()
        .map(|(k, v)| {
            format!(
                "{k} -> {}\n",
                v.iter().cloned().collect::<Vec<_>>().join(", ")
            )
        })
        .collect();
    if let Some(c) = cycle(&g) {
        panic!("module cycle: {}\n{listing}", c.join(" -> "));
    }
    let imports = |m: &str, t: &str| g.get(m).is_some_and(|s| s.contains(t));
    for below in [
        "util",
        "factor",
        "dem",
        "scene",
        "fit",
        "design",
        "sim",
        "store",
        "report",
        "calibrate",
        "uncertainty",
        "layout",
        "observe",
    ] {
        assert!(
            !imports(below, "study"),
            "`{below}` imports `study`:\n{listing}"
        );
        assert!(
            !imports(below, "pipeline"),
            "`{below}` imports `pipeline`:\n{listing}"
        );
    }
    for (m, deps) in &g {
        if m == "dem" || m.starts_with("dem::") {
            for d in deps {
                assert!(
                    d.starts_with("dem") || d == "util",
                    "`{m}` imports `{d}`: the solver knows nothing above it\n{listing}"
                );
            }
        }
    }
    for forbidden in ["dem", "scene", "sim", "store", "study"] {
        assert!(
            !imports("fit", forbidden),
            "`fit` imports `{forbidden}`:\n{listing}"
        );
    }
    // The test reads real edges (it is not vacuous).
    assert!(
        imports("pipeline", "study") && imports("scene", "dem"),
        "{listing}"
    );
}

/// Each layer has its own error type (a `thiserror` enum); `anyhow`, which
/// erases them, is only for the command line, which prints and exits.
#[test]
fn anyhow_is_only_in_the_command_line() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut found = Vec::new();
    let mut in_cli = 0;
    for f in files {
        let rel = f.strip_prefix(&src).unwrap();
        let text = std::fs::read_to_string(&f).unwrap();
        let uses = text.lines().filter(|l| l.contains("anyhow")).count();
        let cli = rel.starts_with("cli") || rel == Path::new("main.rs");
        if cli {
            in_cli += uses;
        } else if uses > 0 {
            found.push(rel.display().to_string());
        }
    }
    assert!(found.is_empty(), "anyhow outside the CLI: {found:?}");
    // The test reads real files (it is not vacuous).
    assert!(in_cli > 0);
}
