//! The layers, read from the source of every crate (docs/inspector.md, "Which module may
//! import which"; docs/architecture.md for the crates): the crates form the intended order
//! and name only the crates their Cargo.toml lists; inside a crate no two top-level modules
//! import each other, in a circle; no two files do either, siblings under one folder
//! included; and inside `agrivln-tui` only drawing imports the draw code.
//!
//! The imports are read with a small parser of Rust paths, not by the compiler: `use` trees
//! (braced and nested groups, `self`, `as`, globs, `pub use`), `crate::`, `self::`,
//! `super::` (as often as written, from the module the file or an inline `mod` is), paths
//! through a name a `use` bound, a child module named without `self::`, and `agrivln_<x>::`.
//! Comments and string literals are blanked first (doc comments name paths). A path counts
//! for the longest prefix of it that is a file's module.

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::path::{Path, PathBuf};

/// One source file: its crate's short name (`tui`; `agrivln` for the root package), its
/// path under the crate's `src/`, where it is shown from and its text.
struct Source {
    krate: String,
    rel: String,
    shown: String,
    text: String,
}

/// One path a file names, resolved to the module it reaches (first segment: the crate).
#[derive(Clone, Debug)]
struct Ref {
    line: usize,
    written: String,
    target: Vec<String>,
}

/// Where an edge was seen first.
#[derive(Clone, Debug)]
struct Edge {
    at: String,
    written: String,
}

type Graph = BTreeMap<String, BTreeMap<String, Edge>>;

// ---------------------------------------------------------------------------------------
// Reading the text.

#[derive(Clone, Debug, PartialEq)]
enum Tok {
    Ident(String),
    /// `::`
    Sep,
    Open,
    Close,
    Comma,
    Star,
    Semi,
    Other,
}

fn is_ident(c: char) -> bool {
    c.is_alphanumeric() || c == '_'
}

/// The tokens that matter for paths, each with its line; comments, strings, characters and
/// lifetimes are left out. `$crate` becomes `crate`.
fn tokens(text: &str) -> Vec<(Tok, usize)> {
    let c: Vec<char> = text.chars().collect();
    let mut out = Vec::new();
    let mut line = 1;
    let mut i = 0;
    // Skips a quoted literal from `c[i] == '"'`, counting lines.
    let skip_string = |i: &mut usize, line: &mut usize| {
        *i += 1;
        while *i < c.len() && c[*i] != '"' {
            if c[*i] == '\\' {
                *i += 1;
            }
            if *i < c.len() && c[*i] == '\n' {
                *line += 1;
            }
            *i += 1;
        }
        *i += 1;
    };
    while i < c.len() {
        let ch = c[i];
        let prev_ident = i > 0 && is_ident(c[i - 1]);
        if ch == '\n' {
            line += 1;
            i += 1;
        } else if ch.is_whitespace() {
            i += 1;
        } else if ch == '/' && c.get(i + 1) == Some(&'/') {
            while i < c.len() && c[i] != '\n' {
                i += 1;
            }
        } else if ch == '/' && c.get(i + 1) == Some(&'*') {
            let mut depth = 0;
            while i < c.len() {
                if c[i] == '/' && c.get(i + 1) == Some(&'*') {
                    depth += 1;
                    i += 2;
                } else if c[i] == '*' && c.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    if c[i] == '\n' {
                        line += 1;
                    }
                    i += 1;
                }
            }
        } else if !prev_ident && (ch == 'r' || (ch == 'b' && c.get(i + 1) == Some(&'r'))) && {
            let mut j = i + if ch == 'b' { 2 } else { 1 };
            while c.get(j) == Some(&'#') {
                j += 1;
            }
            c.get(j) == Some(&'"')
        } {
            // A raw string: `r#"…"#` ends at a quote followed by as many hashes.
            let mut j = i + if ch == 'b' { 2 } else { 1 };
            let mut hashes = 0;
            while c[j] == '#' {
                hashes += 1;
                j += 1;
            }
            j += 1;
            loop {
                if j >= c.len() {
                    break;
                }
                if c[j] == '"' && (1..=hashes).all(|k| c.get(j + k) == Some(&'#')) {
                    j += 1 + hashes;
                    break;
                }
                if c[j] == '\n' {
                    line += 1;
                }
                j += 1;
            }
            i = j;
        } else if ch == '"' {
            skip_string(&mut i, &mut line);
        } else if ch == '\'' {
            // A character literal (`'a'`, `'\n'`, `'{'`) or a lifetime (`'a`).
            if c.get(i + 1) == Some(&'\\') {
                // The escaped character may itself be a quote (`'\''`).
                i += 3;
                while i < c.len() && c[i] != '\'' {
                    i += 1;
                }
                i += 1;
            } else if c.get(i + 2) == Some(&'\'') {
                i += 3;
            } else {
                i += 1;
                while i < c.len() && is_ident(c[i]) {
                    i += 1;
                }
            }
        } else if is_ident(ch) {
            let start = i;
            while i < c.len() && is_ident(c[i]) {
                i += 1;
            }
            let word: String = c[start..i].iter().collect();
            if word.chars().next().is_some_and(|d| d.is_ascii_digit()) {
                out.push((Tok::Other, line));
            } else {
                out.push((Tok::Ident(word), line));
            }
        } else if ch == '$' && c[i + 1..].starts_with(&['c', 'r', 'a', 't', 'e']) {
            // `$crate` in a macro is the crate the macro is defined in.
            i += 1;
        } else {
            let tok = match ch {
                ':' if c.get(i + 1) == Some(&':') => {
                    i += 1;
                    Tok::Sep
                }
                '{' => Tok::Open,
                '}' => Tok::Close,
                ',' => Tok::Comma,
                '*' => Tok::Star,
                ';' => Tok::Semi,
                _ => Tok::Other,
            };
            out.push((tok, line));
            i += 1;
        }
    }
    out
}

/// One leaf of a `use` tree: its segments, the name it binds (none for a glob) and its line.
type Leaf = (Vec<String>, Option<String>, usize);

/// Parses a use tree from `t[*i]` on, appending its leaves below `prefix`.
fn use_tree(t: &[(Tok, usize)], i: &mut usize, prefix: &[String], out: &mut Vec<Leaf>) {
    let mut path = prefix.to_vec();
    if t.get(*i).map(|x| &x.0) == Some(&Tok::Sep) {
        *i += 1; // a leading `::`
    }
    loop {
        match t.get(*i) {
            Some((Tok::Ident(s), line)) => {
                let line = *line;
                *i += 1;
                if t.get(*i).map(|x| &x.0) == Some(&Tok::Sep) {
                    path.push(s.clone());
                    *i += 1;
                    continue;
                }
                let mut bound = s.clone();
                if s == "self" {
                    bound = path.last().cloned().unwrap_or_default();
                } else {
                    path.push(s.clone());
                }
                if matches!(t.get(*i), Some((Tok::Ident(a), _)) if a == "as") {
                    if let Some((Tok::Ident(alias), _)) = t.get(*i + 1) {
                        bound = alias.clone();
                    }
                    *i += 2;
                }
                out.push((path, Some(bound), line));
                return;
            }
            Some((Tok::Star, line)) => {
                out.push((path, None, *line));
                *i += 1;
                return;
            }
            Some((Tok::Open, _)) => {
                *i += 1;
                loop {
                    match t.get(*i).map(|x| &x.0) {
                        Some(Tok::Close) => {
                            *i += 1;
                            return;
                        }
                        Some(Tok::Comma) => *i += 1,
                        None => return,
                        _ => {
                            let before = *i;
                            use_tree(t, i, &path, out);
                            if *i == before {
                                *i += 1;
                            }
                        }
                    }
                }
            }
            _ => return,
        }
    }
}

/// The Rust name of a crate (`agrivln_core`) to its short name (`core`).
fn crate_of(ident: &str) -> Option<String> {
    if ident == "agrivln" {
        return Some("agrivln".into());
    }
    // A hyphen in a package name is an underscore in Rust (`agrivln_claim_corpus`).
    ident.strip_prefix("agrivln_").map(|s| s.replace('_', "-"))
}

/// A file's module path from its place under `src/`: `panels/claims.rs` is
/// `[krate, panels, claims]`; `x/mod.rs` and `lib.rs` are the module itself. (`main.rs`, the
/// binary's root, is shown as a module `main` of its package.)
fn module_path(krate: &str, rel: &str) -> Vec<String> {
    let mut m = vec![krate.to_string()];
    let parts: Vec<&str> = rel.split('/').collect();
    for (k, p) in parts.iter().enumerate() {
        let last = k + 1 == parts.len();
        let p = if last { p.trim_end_matches(".rs") } else { p };
        if last && (p == "mod" || (p == "lib" && k == 0)) {
            break;
        }
        m.push(p.to_string());
    }
    m
}

/// The paths one file names, resolved. `modules` holds every file's module path.
fn refs(src: &Source, modules: &BTreeSet<Vec<String>>) -> Vec<Ref> {
    let own = module_path(&src.krate, &src.rel);
    let t = tokens(&src.text);
    // Use leaves and other paths, each with the module (inline `mod`s included) it is in.
    let mut leaves: Vec<(Leaf, Vec<String>)> = Vec::new();
    let mut paths: Vec<(Vec<String>, usize, Vec<String>)> = Vec::new();
    let mut inline: Vec<(usize, String)> = Vec::new();
    let mut depth = 0usize;
    let mut pending_mod: Option<String> = None;
    let mut i = 0;
    let current = |inline: &Vec<(usize, String)>| {
        let mut m = own.clone();
        m.extend(inline.iter().map(|(_, n)| n.clone()));
        m
    };
    while i < t.len() {
        match &t[i].0 {
            Tok::Open => {
                depth += 1;
                if let Some(name) = pending_mod.take() {
                    inline.push((depth, name));
                }
                i += 1;
            }
            Tok::Close => {
                if inline.last().is_some_and(|(d, _)| *d == depth) {
                    inline.pop();
                }
                depth = depth.saturating_sub(1);
                i += 1;
            }
            Tok::Ident(w) if w == "mod" => {
                if let (Some((Tok::Ident(name), _)), Some((Tok::Open, _))) =
                    (t.get(i + 1), t.get(i + 2))
                {
                    pending_mod = Some(name.clone());
                }
                i += 1;
            }
            Tok::Ident(w) if w == "use" => {
                i += 1;
                let mut out = Vec::new();
                use_tree(&t, &mut i, &[], &mut out);
                let here = current(&inline);
                leaves.extend(out.into_iter().map(|l| (l, here.clone())));
            }
            Tok::Ident(first)
                if t.get(i + 1).map(|x| &x.0) == Some(&Tok::Sep)
                    && (i == 0 || t[i - 1].0 != Tok::Sep) =>
            {
                let line = t[i].1;
                let mut segs = vec![first.clone()];
                i += 1;
                while t.get(i).map(|x| &x.0) == Some(&Tok::Sep) {
                    match t.get(i + 1) {
                        Some((Tok::Ident(s), _)) => {
                            segs.push(s.clone());
                            i += 2;
                        }
                        _ => break,
                    }
                }
                paths.push((segs, line, current(&inline)));
            }
            _ => i += 1,
        }
    }
    // Resolves a path written in module `at` to the absolute module path it reaches.
    let absolute = |segs: &[String], at: &[String], bound: &BTreeMap<String, Vec<String>>| {
        let first = segs.first()?.as_str();
        let mut base: Vec<String> = match first {
            "crate" => vec![src.krate.clone()],
            "self" => at.to_vec(),
            "super" => {
                let n = segs.iter().take_while(|s| *s == "super").count();
                let up = at.len().checked_sub(n).filter(|k| *k > 0)?;
                return Some([&at[..up], &segs[n..]].concat());
            }
            _ => {
                if let Some(k) = crate_of(first) {
                    vec![k]
                } else if let Some(b) = bound.get(first) {
                    b.clone()
                } else if modules.contains(&[at.to_vec(), vec![first.to_string()]].concat()) {
                    // A child module named from its parent without `self::`.
                    let mut b = at.to_vec();
                    b.push(first.to_string());
                    b
                } else {
                    return None;
                }
            }
        };
        base.extend(segs[1..].iter().cloned());
        Some(base)
    };
    let none = BTreeMap::new();
    let mut out = Vec::new();
    let mut bound: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for ((segs, name, line), at) in &leaves {
        if let Some(target) = absolute(segs, at, &none) {
            if let Some(n) = name {
                bound.insert(n.clone(), target.clone());
            }
            out.push(Ref {
                line: *line,
                written: segs.join("::"),
                target,
            });
        }
    }
    for (segs, line, at) in &paths {
        if let Some(target) = absolute(segs, at, &bound) {
            out.push(Ref {
                line: *line,
                written: segs.join("::"),
                target,
            });
        }
    }
    out.sort_by_key(|r| r.line);
    out
}

/// The longest prefix of `target` that is a file's module.
fn owner<'a>(target: &[String], modules: &'a BTreeSet<Vec<String>>) -> Option<&'a Vec<String>> {
    (1..=target.len())
        .rev()
        .find_map(|n| modules.get(&target[..n]))
}

// ---------------------------------------------------------------------------------------
// The three graphs.

struct Graphs {
    /// Crate → crate, from the source (the Cargo.toml edges are checked apart).
    crates: Graph,
    /// `krate::top` → `krate::top`, inside each crate.
    modules: Graph,
    /// File module → file module, inside each crate; edges to an ancestor not counted.
    files: Graph,
}

fn add(g: &mut Graph, from: &str, to: &str, src: &Source, r: &Ref) {
    g.entry(to.to_string()).or_default();
    g.entry(from.to_string())
        .or_default()
        .entry(to.to_string())
        .or_insert_with(|| Edge {
            at: format!("{}:{}", src.shown, r.line),
            written: r.written.clone(),
        });
}

fn graphs(sources: &[Source]) -> Graphs {
    let modules: BTreeSet<Vec<String>> = sources
        .iter()
        .map(|s| module_path(&s.krate, &s.rel))
        .collect();
    let mut g = Graphs {
        crates: Graph::new(),
        modules: Graph::new(),
        files: Graph::new(),
    };
    for src in sources {
        let own = module_path(&src.krate, &src.rel);
        g.crates.entry(src.krate.clone()).or_default();
        g.files.entry(own.join("::")).or_default();
        if own.len() > 1 {
            g.modules.entry(own[..2].join("::")).or_default();
        }
        for r in refs(src, &modules) {
            if r.target[0] != src.krate {
                add(&mut g.crates, &src.krate, &r.target[0], src, &r);
                continue;
            }
            let Some(to) = owner(&r.target, &modules) else {
                continue;
            };
            if *to == own {
                continue;
            }
            // Edges to the crate root (its re-exports) are not module edges.
            if own.len() > 1 && to.len() > 1 && own[1] != to[1] {
                add(
                    &mut g.modules,
                    &own[..2].join("::"),
                    &to[..2].join("::"),
                    src,
                    &r,
                );
            }
            // A child naming what its parent defines or re-exports is not a file edge.
            if !own.starts_with(to) {
                add(&mut g.files, &own.join("::"), &to.join("::"), src, &r);
            }
        }
    }
    g
}

/// One cycle for each group of nodes that reach each other (the shortest through the
/// group's first node), written `a → b → a` with where each edge is.
fn cycles(g: &Graph) -> Vec<String> {
    // Tarjan's strongly connected components.
    struct T<'a> {
        g: &'a Graph,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on: BTreeSet<&'a str>,
        groups: Vec<Vec<&'a str>>,
    }
    fn visit<'a>(t: &mut T<'a>, n: &'a str) {
        let k = t.index.len();
        t.index.insert(n, k);
        t.low.insert(n, k);
        t.stack.push(n);
        t.on.insert(n);
        for m in t.g.get(n).into_iter().flat_map(|e| e.keys()) {
            let m = m.as_str();
            if !t.index.contains_key(m) {
                visit(t, m);
                let l = t.low[m].min(t.low[n]);
                t.low.insert(n, l);
            } else if t.on.contains(m) {
                let l = t.index[m].min(t.low[n]);
                t.low.insert(n, l);
            }
        }
        if t.low[n] == t.index[n] {
            let mut group = Vec::new();
            while let Some(m) = t.stack.pop() {
                t.on.remove(m);
                group.push(m);
                if m == n {
                    break;
                }
            }
            t.groups.push(group);
        }
    }
    let mut t = T {
        g,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        groups: Vec::new(),
    };
    for n in g.keys() {
        if !t.index.contains_key(n.as_str()) {
            visit(&mut t, n);
        }
    }
    let mut out = Vec::new();
    for group in t.groups.iter().filter(|x| x.len() > 1) {
        let inside: BTreeSet<&str> = group.iter().copied().collect();
        let start = *inside.iter().next().unwrap();
        // Breadth-first from `start` back to it, inside the group.
        let mut from: BTreeMap<&str, &str> = BTreeMap::new();
        let mut queue = VecDeque::from([start]);
        let mut last = None;
        'search: while let Some(n) = queue.pop_front() {
            for m in g[n].keys().map(String::as_str) {
                if m == start {
                    last = Some(n);
                    break 'search;
                }
                if inside.contains(m) && !from.contains_key(m) {
                    from.insert(m, n);
                    queue.push_back(m);
                }
            }
        }
        let mut back = vec![start];
        let mut n = last.unwrap();
        while n != start {
            back.push(n);
            n = from[n];
        }
        back.push(start);
        let path: Vec<&str> = back.into_iter().rev().collect();
        let mut s = path.join(" → ");
        for w in path.windows(2) {
            let e = &g[w[0]][w[1]];
            s += &format!("\n    {} → {}: {} `{}`", w[0], w[1], e.at, e.written);
        }
        out.push(s);
    }
    out
}

// ---------------------------------------------------------------------------------------
// The workspace on disk.

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Every crate: its short name and its folder (the root package is `agrivln`, at the root).
fn crate_dirs() -> Vec<(String, PathBuf)> {
    let mut out = vec![("agrivln".to_string(), root())];
    for e in std::fs::read_dir(root().join("crates")).unwrap() {
        let p = e.unwrap().path();
        if p.join("Cargo.toml").exists() {
            out.push((p.file_name().unwrap().to_string_lossy().into_owned(), p));
        }
    }
    out.sort();
    out
}

fn read_sources() -> Vec<Source> {
    let mut out = Vec::new();
    for (krate, dir) in crate_dirs() {
        let src = dir.join("src");
        let mut stack = vec![src.clone()];
        while let Some(d) = stack.pop() {
            for e in std::fs::read_dir(&d).unwrap() {
                let p = e.unwrap().path();
                if p.is_dir() {
                    stack.push(p);
                } else if p.extension().is_some_and(|x| x == "rs") {
                    let rel = p.strip_prefix(&src).unwrap();
                    let rel = rel.to_string_lossy().replace('\\', "/");
                    let shown = p.strip_prefix(root()).unwrap();
                    out.push(Source {
                        krate: krate.clone(),
                        rel,
                        shown: shown.to_string_lossy().into_owned(),
                        text: std::fs::read_to_string(&p).unwrap(),
                    });
                }
            }
        }
    }
    out.sort_by(|a, b| a.shown.cmp(&b.shown));
    out
}

/// The `agrivln-*` crates a Cargo.toml's `[dependencies]` (and target-specific
/// dependencies) list, short names, with their lines.
fn cargo_deps(manifest: &Path) -> BTreeMap<String, usize> {
    let text = std::fs::read_to_string(manifest).unwrap();
    let mut out = BTreeMap::new();
    let mut on = false;
    for (k, line) in text.lines().enumerate() {
        let l = line.trim();
        if l.starts_with('[') {
            on = l == "[dependencies]"
                || (l.starts_with("[target.") && l.ends_with(".dependencies]"));
            continue;
        }
        if !on {
            continue;
        }
        let name: String = l
            .chars()
            .take_while(|c| is_ident(*c) || *c == '-')
            .collect();
        if let Some(short) = name.strip_prefix("agrivln-") {
            out.insert(short.to_string(), k + 1);
        }
    }
    out
}

/// The intended order of the crates: each one is directly above the ones listed (and so
/// above everything below those). A crate may depend only on crates below it.
const ABOVE: &[(&str, &[&str])] = &[
    ("core", &[]),
    ("depth", &["core"]),
    ("synth", &["depth"]),
    ("eval", &["core"]),
    ("agent", &["depth", "eval"]),
    ("claims", &["synth", "eval"]),
    ("claim-corpus", &["claims"]),
    ("figure", &["claims"]),
    ("tui", &["agent", "figure"]),
    ("agrivln", &["tui"]),
];

fn below(krate: &str) -> BTreeSet<&'static str> {
    let mut out = BTreeSet::new();
    let mut todo: Vec<&str> = vec![krate];
    while let Some(k) = todo.pop() {
        let direct = ABOVE.iter().find(|(c, _)| *c == k).map(|(_, d)| *d);
        for d in direct.unwrap_or(&[]) {
            if out.insert(*d) {
                todo.push(d);
            }
        }
    }
    out
}

#[test]
fn crates_keep_their_order() {
    let dirs = crate_dirs();
    let on_disk: BTreeSet<&str> = dirs.iter().map(|(k, _)| k.as_str()).collect();
    let placed: BTreeSet<&str> = ABOVE.iter().map(|(k, _)| *k).collect();
    assert_eq!(
        on_disk, placed,
        "every crate has its place in the order (ABOVE in tests/suite/layers.rs)"
    );
    let mut wrong = Vec::new();
    let mut cargo = Graph::new();
    for (krate, dir) in &dirs {
        let manifest = dir.join("Cargo.toml");
        let shown = manifest.strip_prefix(root()).unwrap().display().to_string();
        let ok = below(krate);
        let deps = cargo_deps(&manifest);
        for (d, line) in &deps {
            cargo.entry(krate.clone()).or_default().insert(
                d.clone(),
                Edge {
                    at: format!("{shown}:{line}"),
                    written: format!("agrivln-{d}"),
                },
            );
            if !ok.contains(d.as_str()) {
                wrong.push(format!(
                    "{shown}:{line} lists agrivln-{d}, but {d} is not below {krate}"
                ));
            }
        }
        // Only the root package's own [dependencies] count, not [workspace.dependencies].
        if krate == "agrivln" {
            assert!(deps.contains_key("tui"), "{shown}: {deps:?}");
        }
    }
    let g = graphs(&read_sources());
    for (from, tos) in &g.crates {
        let ok = below(from);
        let listed = cargo_deps(
            &dirs
                .iter()
                .find(|(k, _)| k == from)
                .unwrap()
                .1
                .join("Cargo.toml"),
        );
        for (to, e) in tos {
            if !listed.contains_key(to) {
                wrong.push(format!(
                    "{} names `{}`, but agrivln-{to} is not in the [dependencies] of {from}'s Cargo.toml",
                    e.at, e.written
                ));
            }
            if !ok.contains(to.as_str()) {
                wrong.push(format!(
                    "{} names `{}`: {to} is not below {from} (the order is ABOVE in tests/suite/layers.rs)",
                    e.at, e.written
                ));
            }
        }
    }
    // The reader sees the edges that are there.
    assert!(
        g.crates["tui"].contains_key("agent"),
        "{:?}",
        g.crates["tui"]
    );
    assert!(
        g.crates["agrivln"].contains_key("tui"),
        "{:?}",
        g.crates["agrivln"]
    );
    for c in cycles(&cargo).into_iter().chain(cycles(&g.crates)) {
        wrong.push(format!("a cycle of crates: {c}"));
    }
    assert!(wrong.is_empty(), "\n{}\n", wrong.join("\n"));
}

#[test]
fn no_module_or_file_cycles() {
    let g = graphs(&read_sources());
    // The reader sees the edges that are there, braced imports and siblings included.
    assert!(g.modules["tui::panels"].contains_key("tui::app"));
    assert!(g.modules["agent::batch"].contains_key("agent::episode_loop"));
    assert!(g.files["tui::panels::claims"].contains_key("tui::claims_view"));
    let mut found = Vec::new();
    found.extend(
        cycles(&g.modules)
            .into_iter()
            .map(|c| format!("a cycle of modules: {c}")),
    );
    found.extend(
        cycles(&g.files)
            .into_iter()
            .map(|c| format!("a cycle of files: {c}")),
    );
    assert!(found.is_empty(), "\n{}\n", found.join("\n"));
}

/// The top-level modules of `agrivln-tui` each one imports.
fn tui_modules() -> BTreeMap<String, BTreeMap<String, Edge>> {
    let g = graphs(&read_sources());
    g.modules
        .iter()
        .filter_map(|(m, deps)| {
            let m = m.strip_prefix("tui::")?;
            let deps = deps
                .iter()
                .filter_map(|(d, e)| Some((d.strip_prefix("tui::")?.to_string(), e.clone())))
                .collect();
            Some((m.to_string(), deps))
        })
        .collect()
}

#[test]
fn only_drawing_imports_the_draw_code() {
    let g = tui_modules();
    assert!(g["app"].contains_key("layout") && g["event"].contains_key("images"));
    let mut wrong = Vec::new();
    for (m, deps) in &g {
        if m == "draw" || m == "panels" {
            continue;
        }
        for upper in ["panels", "draw"] {
            if let Some(e) = deps.get(upper) {
                wrong.push(format!(
                    "{m} imports the draw code: {} `{}`",
                    e.at, e.written
                ));
            }
        }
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
        for upper in ["app", "input", "draw", "panels"] {
            if let Some(e) = g[layer].get(upper) {
                wrong.push(format!("{layer} imports {upper}: {} `{}`", e.at, e.written));
            }
        }
    }
    assert!(wrong.is_empty(), "\n{}\n", wrong.join("\n"));
}

// ---------------------------------------------------------------------------------------
// The finder on small made-up crates.

fn made_up(files: &[(&str, &str)]) -> Graphs {
    let sources: Vec<Source> = files
        .iter()
        .map(|(rel, text)| Source {
            krate: "x".into(),
            rel: rel.to_string(),
            shown: format!("crates/x/src/{rel}"),
            text: text.to_string(),
        })
        .collect();
    graphs(&sources)
}

#[test]
fn the_cycle_finder_bites() {
    // A braced import, nested: a → b → a at module and file level, with the lines.
    let g = made_up(&[
        ("lib.rs", "pub mod a;\npub mod b;\npub use a::A;\n"),
        (
            "a.rs",
            "// use crate::c::C;\nuse crate::{\n    b::{self as bee, B},\n};\n",
        ),
        (
            "b.rs",
            "/// [`crate::a`]\nfn f() -> String {\n    let s = \"crate::a\";\n    crate::a::A::new().0\n}\n",
        ),
    ]);
    assert_eq!(
        cycles(&g.modules),
        [
            "x::a → x::b → x::a\n    x::a → x::b: crates/x/src/a.rs:3 `crate::b`\n    x::b → x::a: crates/x/src/b.rs:4 `crate::a::A::new`"
        ]
    );
    assert_eq!(cycles(&g.files).len(), 1);

    // Siblings under one folder: no module cycle, a file cycle.
    let g = made_up(&[
        ("lib.rs", "mod p;\n"),
        ("p/mod.rs", "mod x;\nmod y;\n"),
        ("p/x.rs", "use super::y::Y;\npub struct X;\n"),
        ("p/y.rs", "pub struct Y;\nfn f() { let _ = super::x::X; }\n"),
    ]);
    assert!(cycles(&g.modules).is_empty());
    assert_eq!(
        cycles(&g.files),
        [
            "x::p::x → x::p::y → x::p::x\n    x::p::x → x::p::y: crates/x/src/p/x.rs:1 `super::y::Y`\n    x::p::y → x::p::x: crates/x/src/p/y.rs:2 `super::x::X`"
        ]
    );

    // `super::super::` from a grandchild (and from a test module inside a file), and a
    // path through a name a `use` bound.
    let g = made_up(&[
        ("lib.rs", "mod p;\n"),
        ("p/mod.rs", "mod q;\nmod r;\n"),
        ("p/q/mod.rs", "mod deep;\n"),
        (
            "p/q/deep.rs",
            "#[cfg(test)]\nmod tests {\n    use super::super::super::r::R;\n}\n",
        ),
        ("p/r.rs", "use crate::p::q;\nfn f() { q::deep::D; }\n"),
    ]);
    let c = cycles(&g.files);
    assert_eq!(c.len(), 1, "{c:?}");
    assert!(
        c[0].starts_with("x::p::q::deep → x::p::r → x::p::q::deep")
            && c[0].contains("deep.rs:3 `super::super::super::r::R`")
            && c[0].contains("r.rs:2 `q::deep::D`"),
        "{c:?}"
    );

    // A child naming what its parent defines or re-exports is no cycle; a parent naming its
    // child is an edge.
    let g = made_up(&[
        ("lib.rs", "mod p;\npub use p::Item;\n"),
        (
            "p/mod.rs",
            "mod x;\npub use self::x::X;\npub struct Item;\n",
        ),
        (
            "p/x.rs",
            "use super::{Item, X as _};\nuse crate::Item as I;\npub struct X;\n",
        ),
    ]);
    assert!(g.files["x::p"].contains_key("x::p::x"));
    assert!(g.files["x::p::x"].is_empty(), "{:?}", g.files);
    assert!(cycles(&g.files).is_empty() && cycles(&g.modules).is_empty());
}

#[test]
fn another_crate_is_named_by_its_rust_name() {
    let g = made_up(&[(
        "lib.rs",
        "use agrivln_core::{fsio, say};\nfn f() { agrivln_eval::run(); let _ = r#\"agrivln_tui::x\"#; }\n",
    )]);
    let named: Vec<&String> = g.crates["x"].keys().collect();
    assert_eq!(named, ["core", "eval"]);
}
