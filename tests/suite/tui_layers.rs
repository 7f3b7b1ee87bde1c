//! The inspector's layers, read from its `use` lines (docs/inspector.md, "Which module may
//! import which"): no import cycle between the modules of `src/tui`, nothing but drawing
//! imports the draw code, and the state and input layers never import a panel.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The top-level module of `src/tui` a file belongs to (`app/update.rs` is `app`).
fn module_of(rel: &Path) -> String {
    let first = rel
        .components()
        .next()
        .unwrap()
        .as_os_str()
        .to_string_lossy();
    first.trim_end_matches(".rs").to_string()
}

/// The `tui` modules a file's `use` lines (and `crate::tui::…` paths) name.
fn imports(text: &str, own: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for (i, _) in text.match_indices("crate::") {
        let rest = &text[i + "crate::".len()..];
        let name: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        out.insert(name);
    }
    // `super::x` anywhere (a `use` line or a path inside the code).
    for (i, _) in text.match_indices("super::") {
        if text[..i].ends_with("self_::") || text[..i].ends_with("super::") {
            continue;
        }
        let rest = &text[i + "super::".len()..];
        let name: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        if name != "super" {
            out.insert(name);
        }
    }
    out.remove(own);
    // Names that are not modules of src/tui (items re-exported at its root).
    out.retain(|m| !m.is_empty() && m.chars().next().unwrap().is_lowercase());
    out
}

fn graph() -> BTreeMap<String, BTreeSet<String>> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/tui/src");
    let mut g: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut stack = vec![root.clone()];
    while let Some(dir) = stack.pop() {
        for e in std::fs::read_dir(&dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
                continue;
            }
            if p.extension().is_none_or(|x| x != "rs") {
                continue;
            }
            let rel = p.strip_prefix(&root).unwrap();
            if rel == Path::new("lib.rs") {
                continue; // the root wires the layers together
            }
            let own = module_of(rel);
            let text = std::fs::read_to_string(&p).unwrap();
            // `use super::` inside a sub-module's child names its siblings (in `X/mod.rs` it
            // is `tui` itself).
            let text = if rel.components().count() > 1 && rel.file_name().unwrap() != "mod.rs" {
                // In a child, `super::super::x` is `tui::x`, `super::x` a sibling.
                text.replace("super::super::", "crate::")
                    .replace("super::", "self_::")
            } else {
                text
            };
            g.entry(own.clone())
                .or_default()
                .extend(imports(&text, &own));
        }
    }
    let known: BTreeSet<String> = g.keys().cloned().collect();
    for deps in g.values_mut() {
        deps.retain(|d| known.contains(d));
    }
    g
}

#[test]
fn no_import_cycles_inside_tui() {
    let g = graph();
    // The reader sees the edges that are there.
    assert!(
        g["panels"].contains("app") && g["app"].contains("layout"),
        "{g:?}"
    );
    assert!(
        g["images"].contains("data") && g["event"].contains("images"),
        "{g:?}"
    );
    // Depth-first search for a back edge.
    fn visit(
        n: &str,
        g: &BTreeMap<String, BTreeSet<String>>,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(i) = path.iter().position(|p| p == n) {
            let mut c = path[i..].to_vec();
            c.push(n.to_string());
            return Some(c);
        }
        if done.contains(n) {
            return None;
        }
        path.push(n.to_string());
        for d in g.get(n).into_iter().flatten() {
            if let Some(c) = visit(d, g, path, done) {
                return Some(c);
            }
        }
        path.pop();
        done.insert(n.to_string());
        None
    }
    let mut done = BTreeSet::new();
    for n in g.keys() {
        if let Some(c) = visit(n, &g, &mut Vec::new(), &mut done) {
            panic!("import cycle in src/tui: {}", c.join(" → "));
        }
    }
}

#[test]
fn only_drawing_imports_the_draw_code() {
    let g = graph();
    for (m, deps) in &g {
        if m == "draw" || m == "panels" {
            continue;
        }
        assert!(
            !deps.contains("panels") && !deps.contains("draw"),
            "{m} imports the draw code: {deps:?}"
        );
    }
    // The state does not know how it is drawn or how keys reach it.
    for layer in [
        "mode",
        "layout",
        "domain",
        "data",
        "images",
        "live",
        "annotation",
    ] {
        let deps = &g[layer];
        for upper in ["app", "input", "draw", "panels"] {
            assert!(!deps.contains(upper), "{layer} imports {upper}: {deps:?}");
        }
    }
}
