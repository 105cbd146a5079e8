//! The module graph has no circles: layers go one way (docs/architecture.md). Each
//! top-level module of the library (`src/<m>.rs` or `src/<m>/`) depends on the modules its
//! code names as `crate::<m>`; the command line's modules (`src/cli/<m>.rs`) on the
//! siblings they name as `super::<m>`. A circle between two modules fails here, naming
//! the files that close it.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// Every `.rs` file under `dir`.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir).unwrap().flatten().collect();
    entries.sort_by_key(|e| e.path());
    for e in entries {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The code of a file without its comments (doc links are not dependencies) and without
/// its test module (tests may reach across layers).
fn code(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap();
    let text = match text.find("#[cfg(test)]\nmod ") {
        Some(i) => &text[..i],
        None => &text[..],
    };
    let mut out = String::new();
    for line in text.lines() {
        let line = match line.find("//") {
            // A `//` inside a string literal is rare in this code base and harmless here:
            // at worst a dependency after it on the same line is missed.
            Some(i) => &line[..i],
            None => line,
        };
        out.push_str(line);
        out.push('\n');
    }
    out
}

/// Names `prefix::<name>` in `code` (a `use prefix::{a, b::c}` group counts each head).
fn named(code: &str, prefix: &str) -> BTreeSet<String> {
    let mut found = BTreeSet::new();
    let pat = format!("{prefix}::");
    let mut rest = code;
    while let Some(i) = rest.find(&pat) {
        let before = rest[..i].chars().next_back();
        rest = &rest[i + pat.len()..];
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue;
        }
        if let Some(group) = rest.strip_prefix('{') {
            let end = matching_brace(group);
            for item in split_top(&group[..end]) {
                if let Some(head) = ident(item.trim()) {
                    found.insert(head);
                }
            }
        } else if let Some(head) = ident(rest) {
            found.insert(head);
        }
    }
    found.retain(|n| n != "self" && n != "super");
    found
}

/// The index of the brace closing an opened group.
fn matching_brace(s: &str) -> usize {
    let mut depth = 0;
    for (i, c) in s.char_indices() {
        match c {
            '{' => depth += 1,
            '}' if depth == 0 => return i,
            '}' => depth -= 1,
            _ => {}
        }
    }
    s.len()
}

/// Items of a `use` group, split at commas outside nested braces.
fn split_top(s: &str) -> Vec<&str> {
    let (mut parts, mut depth, mut start) = (Vec::new(), 0, 0);
    for (i, c) in s.char_indices() {
        match c {
            '{' => depth += 1,
            '}' => depth -= 1,
            ',' if depth == 0 => {
                parts.push(&s[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    parts.push(&s[start..]);
    parts
}

/// The identifier at the start of `s`.
fn ident(s: &str) -> Option<String> {
    let n: String = s
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .collect();
    (!n.is_empty()).then_some(n)
}

/// The module graph: module → (dependency → a file that names it).
type Graph = BTreeMap<String, BTreeMap<String, PathBuf>>;

/// The library's top-level modules and what each names of the others.
fn library_graph() -> Graph {
    let root = src();
    let mut g = Graph::new();
    let mut files = Vec::new();
    rust_files(&root, &mut files);
    let modules: BTreeSet<String> = files
        .iter()
        .filter_map(|f| {
            let rel = f.strip_prefix(&root).unwrap();
            let first = rel
                .components()
                .next()?
                .as_os_str()
                .to_string_lossy()
                .into_owned();
            Some(first.trim_end_matches(".rs").to_string())
        })
        .filter(|m| !matches!(m.as_str(), "lib" | "main" | "cli"))
        .collect();
    for f in &files {
        let rel = f.strip_prefix(&root).unwrap();
        let first = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy();
        let m = first.trim_end_matches(".rs").to_string();
        if !modules.contains(&m) {
            continue;
        }
        let deps = g.entry(m.clone()).or_default();
        for d in named(&code(f), "crate") {
            if d != m && modules.contains(&d) {
                deps.entry(d).or_insert_with(|| f.clone());
            }
        }
    }
    g
}

/// The submodules of `dir` (one file each, `mod.rs` aside) and the siblings each names as
/// `super::<m>` or `crate::<parent>::<m>`.
fn submodule_graph(dir: &Path, parent: &str) -> Graph {
    let mut files = Vec::new();
    rust_files(dir, &mut files);
    let modules: BTreeSet<String> = files
        .iter()
        .map(|f| f.file_stem().unwrap().to_string_lossy().into_owned())
        .filter(|m| m != "mod")
        .collect();
    let mut g = Graph::new();
    for f in &files {
        let m = f.file_stem().unwrap().to_string_lossy().into_owned();
        if m == "mod" {
            continue;
        }
        let deps = g.entry(m.clone()).or_default();
        let text = code(f);
        let names = named(&text, "super")
            .into_iter()
            .chain(named(&text, &format!("crate::{parent}")));
        for d in names {
            if d != m && modules.contains(&d) {
                deps.entry(d).or_insert_with(|| f.clone());
            }
        }
    }
    g
}

/// The circles of `g`: its strongly connected components of more than one module
/// (Tarjan's algorithm), each as its modules.
fn circles(g: &Graph) -> Vec<Vec<String>> {
    struct T<'g> {
        g: &'g Graph,
        index: BTreeMap<&'g str, usize>,
        low: BTreeMap<&'g str, usize>,
        stack: Vec<&'g str>,
        on: BTreeSet<&'g str>,
        out: Vec<Vec<String>>,
    }
    fn visit<'g>(t: &mut T<'g>, v: &'g str) {
        let i = t.index.len();
        t.index.insert(v, i);
        t.low.insert(v, i);
        t.stack.push(v);
        t.on.insert(v);
        let deps: Vec<&str> =
            t.g.get(v)
                .map_or(Vec::new(), |d| d.keys().map(|s| s.as_str()).collect());
        for w in deps {
            if !t.index.contains_key(w) {
                visit(t, w);
                let lw = t.low[w];
                let lv = t.low.get_mut(v).unwrap();
                *lv = (*lv).min(lw);
            } else if t.on.contains(w) {
                let iw = t.index[w];
                let lv = t.low.get_mut(v).unwrap();
                *lv = (*lv).min(iw);
            }
        }
        if t.low[v] == t.index[v] {
            let mut comp = Vec::new();
            loop {
                let w = t.stack.pop().unwrap();
                t.on.remove(w);
                comp.push(w.to_string());
                if w == v {
                    break;
                }
            }
            if comp.len() > 1 {
                comp.sort();
                t.out.push(comp);
            }
        }
    }
    let mut t = T {
        g,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        out: Vec::new(),
    };
    for v in g.keys() {
        if !t.index.contains_key(v.as_str()) {
            visit(&mut t, v);
        }
    }
    t.out
}

/// One line per edge inside a circle: which file names which module.
fn describe(g: &Graph, circle: &[String]) -> String {
    let mut s = String::new();
    for a in circle {
        for (b, file) in &g[a] {
            if circle.contains(b) {
                s += &format!("\n  {a} -> {b} (in {})", file.display());
            }
        }
    }
    s
}

fn assert_no_circles(what: &str, g: &Graph) {
    let found = circles(g);
    let text: Vec<String> = found
        .iter()
        .map(|c| format!("{}:{}", c.join(" ⇄ "), describe(g, c)))
        .collect();
    assert!(
        found.is_empty(),
        "{what}: modules in a circle:\n{}",
        text.join("\n")
    );
}

#[test]
fn library_modules_form_no_circle() {
    let g = library_graph();
    // The scan sees the graph: the units depend on the arithmetic, the models on the
    // traversal.
    assert!(g["units"].contains_key("arith"));
    assert!(g["golden"].contains_key("traversal"));
    assert_no_circles("src/", &g);
}

#[test]
fn command_line_modules_form_no_circle() {
    assert_no_circles("src/cli/", &submodule_graph(&src().join("cli"), "cli"));
}

#[test]
fn arithmetic_modules_form_no_circle() {
    // The formats and counters at the bottom, the values above the registry, the named
    // statistics above both.
    let g = submodule_graph(&src().join("arith"), "arith");
    assert!(g["fixed"].contains_key("datapath"));
    assert!(g["stats"].contains_key("counters"));
    assert_no_circles("src/arith/", &g);
}

#[test]
fn a_circle_is_found() {
    // The detector itself: a ⇄ b is a circle, c → a is not part of it.
    let mut g = Graph::new();
    let f = PathBuf::from("x.rs");
    g.entry("a".into())
        .or_default()
        .insert("b".into(), f.clone());
    g.entry("b".into())
        .or_default()
        .insert("a".into(), f.clone());
    g.entry("c".into()).or_default().insert("a".into(), f);
    assert_eq!(circles(&g), vec![vec!["a".to_string(), "b".to_string()]]);
    // And the scanner reads a grouped `use`.
    let deps = named("use crate::{arith::Real, field::{Kind, x}, self};", "crate");
    assert_eq!(
        deps,
        BTreeSet::from(["arith".to_string(), "field".to_string()])
    );
}
