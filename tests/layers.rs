//! The layers of the crate, read from its own source: no import cycle
//! between files (other than a module and its own parent), and no import
//! that points up the layer list of the crate docs (`src/lib.rs`, "Layers").
//!
//! The test reads every `.rs` file under `src/` and `systems/`, strips
//! comments and literals, and resolves each `use` item and each inline
//! `crate::…` / `super::…` / `self::…` path to the file that defines it,
//! following `pub use` re-exports of a module to the child that holds the
//! item. `#[cfg(test)]` modules are left out: unit tests may set up what
//! they need from any layer.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// The layers, bottom up: (name, path prefixes). An import may point only
/// to its own layer or one below. `src/lib.rs` (the crate root, parent of
/// every module) is in none.
const LAYERS: [(&str, &[&str]); 6] = [
    (
        "numerics",
        &[
            "src/linalg.rs",
            "src/krylov.rs",
            "src/fluid/",
            "src/ib/",
            "src/membrane/",
            "src/rigid.rs",
        ],
    ),
    (
        "state",
        &[
            "src/error.rs",
            "src/units.rs",
            "src/state.rs",
            "src/components.rs",
            "src/resources.rs",
            "src/resources/",
            "src/setup.rs",
        ],
    ),
    (
        "engine",
        &[
            "src/pipeline.rs",
            "src/sim.rs",
            "src/registry.rs",
            "src/fluid_solve.rs",
            "src/coupling/",
            "src/prelude.rs",
            "src/query.rs",
        ],
    ),
    ("systems", &["systems/"]),
    ("scenario and output", &["src/scenario/", "src/output/"]),
    ("front end", &["src/cli/", "src/main.rs"]),
];

fn layer_of(file: &str) -> Option<usize> {
    LAYERS
        .iter()
        .position(|(_, prefixes)| prefixes.iter().any(|p| file.starts_with(p)))
}

/// Source with comments, string and char literals blanked (their line
/// breaks kept, so line numbers stay), and everything from the first
/// `#[cfg(test)]` on dropped.
fn code_of(src: &str) -> String {
    let b: Vec<char> = src.chars().collect();
    let mut out = String::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        let next = b.get(i + 1).copied();
        if c == '/' && next == Some('/') {
            while i < b.len() && b[i] != '\n' {
                i += 1;
            }
        } else if c == '/' && next == Some('*') {
            let mut depth = 0;
            while i < b.len() {
                if b[i] == '\n' {
                    out.push('\n');
                }
                if b[i] == '/' && b.get(i + 1) == Some(&'*') {
                    depth += 1;
                    i += 2;
                } else if b[i] == '*' && b.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
            out.push(' ');
        } else if c == 'r'
            && (next == Some('"') || next == Some('#'))
            && !word_char(b.get(i.wrapping_sub(1)))
        {
            // raw string r"…" or r#"…"#
            let mut j = i + 1;
            let mut hashes = 0;
            while b.get(j) == Some(&'#') {
                hashes += 1;
                j += 1;
            }
            if b.get(j) != Some(&'"') {
                out.push(c);
                i += 1;
                continue;
            }
            j += 1;
            loop {
                if j >= b.len() {
                    break;
                }
                if b[j] == '\n' {
                    out.push('\n');
                }
                if b[j] == '"' && (0..hashes).all(|k| b.get(j + 1 + k) == Some(&'#')) {
                    j += 1 + hashes;
                    break;
                }
                j += 1;
            }
            i = j;
            out.push_str("\"\"");
        } else if c == '"' {
            i += 1;
            while i < b.len() && b[i] != '"' {
                if b[i] == '\\' {
                    i += 1;
                }
                if b.get(i) == Some(&'\n') {
                    out.push('\n');
                }
                i += 1;
            }
            i += 1;
            out.push_str("\"\"");
        } else if c == '\'' && (b.get(i + 2) == Some(&'\'') || next == Some('\\')) {
            // a char literal ('x' or '\n'), not a lifetime
            i += 1;
            while i < b.len() && b[i] != '\'' {
                if b[i] == '\\' {
                    i += 1;
                }
                i += 1;
            }
            i += 1;
            out.push_str("' '");
        } else {
            out.push(c);
            i += 1;
        }
    }
    match out.find("#[cfg(test)]") {
        Some(k) => out[..k].to_string(),
        None => out,
    }
}

fn word_char(c: Option<&char>) -> bool {
    c.is_some_and(|c| c.is_alphanumeric() || *c == '_')
}

/// The module path of a file (`src/fluid/mesh.rs` → `["fluid", "mesh"]`).
fn module_of(file: &str) -> Vec<String> {
    let rel = if let Some(r) = file.strip_prefix("systems/") {
        format!("systems/{r}")
    } else {
        file.trim_start_matches("src/").to_string()
    };
    let mut parts: Vec<String> = rel
        .trim_end_matches(".rs")
        .split('/')
        .map(String::from)
        .collect();
    if parts
        .last()
        .is_some_and(|p| p == "mod" || p == "lib" || p == "main")
    {
        parts.pop();
    }
    parts
}

/// Expands a use tree (`a::{b::C, d}` → `a::b::C`, `a::d`) into paths.
fn expand(prefix: &[String], tree: &str, out: &mut Vec<Vec<String>>) {
    let tree = tree.trim();
    if let Some(open) = tree.find('{') {
        let head: Vec<String> = tree[..open]
            .split("::")
            .filter(|s| !s.trim().is_empty())
            .map(|s| s.trim().to_string())
            .collect();
        let inner = &tree[open + 1..tree.rfind('}').unwrap_or(tree.len())];
        let mut p = prefix.to_vec();
        p.extend(head);
        let (mut depth, mut start) = (0, 0);
        for (k, ch) in inner.char_indices() {
            match ch {
                '{' => depth += 1,
                '}' => depth -= 1,
                ',' if depth == 0 => {
                    expand(&p, &inner[start..k], out);
                    start = k + 1;
                }
                _ => {}
            }
        }
        expand(&p, &inner[start..], out);
    } else if !tree.is_empty() {
        let tree = tree.split(" as ").next().unwrap_or(tree);
        let mut p = prefix.to_vec();
        p.extend(
            tree.split("::")
                .map(|s| s.trim().to_string())
                .filter(|s| !s.is_empty()),
        );
        out.push(p);
    }
}

struct Crate {
    /// file → stripped code
    code: BTreeMap<String, String>,
    /// module path → file
    modules: BTreeMap<Vec<String>, String>,
    /// file → (re-exported name → full path it points to)
    reexports: BTreeMap<String, BTreeMap<String, Vec<String>>>,
}

impl Crate {
    fn read(root: &Path) -> Crate {
        let mut code = BTreeMap::new();
        for dir in ["src", "systems"] {
            walk(root, &root.join(dir), &mut code);
        }
        let mut modules = BTreeMap::new();
        for f in code.keys() {
            if f != "src/main.rs" {
                modules.insert(module_of(f), f.clone());
            }
        }
        let mut c = Crate {
            code,
            modules,
            reexports: BTreeMap::new(),
        };
        let mut reexports = BTreeMap::new();
        for (f, src) in &c.code {
            let mut map = BTreeMap::new();
            for stmt in use_statements(src)
                .into_iter()
                .filter(|(public, _)| *public)
            {
                for p in c.absolute(f, &stmt.1) {
                    if let Some(name) = p.last().cloned()
                        && name != "*"
                    {
                        map.insert(name, p);
                    }
                }
            }
            reexports.insert(f.clone(), map);
        }
        c.reexports = reexports;
        c
    }

    /// The absolute module paths of a use tree written in `file`.
    fn absolute(&self, file: &str, tree: &str) -> Vec<Vec<String>> {
        let me = module_of(file);
        let mut t = tree.trim();
        let mut base: Vec<String>;
        if let Some(r) = t.strip_prefix("crate::") {
            base = Vec::new();
            t = r;
        } else if t.starts_with("super::") {
            base = me.clone();
            while let Some(r) = t.strip_prefix("super::") {
                base.pop();
                t = r;
            }
        } else if let Some(r) = t.strip_prefix("self::") {
            base = me.clone();
            t = r;
        } else {
            // a child module of this file, or an external crate
            let first = t.split("::").next().unwrap_or("").trim();
            let mut child = me.clone();
            child.push(first.to_string());
            if !self.modules.contains_key(&child) {
                return Vec::new();
            }
            base = me.clone();
        }
        let mut out = Vec::new();
        expand(&base, t, &mut out);
        base.clear();
        out
    }

    /// The file that defines `path` (following re-exports).
    fn resolve(&self, path: &[String], depth: usize) -> String {
        for k in (0..=path.len()).rev() {
            if let Some(f) = self.modules.get(&path[..k]) {
                if k < path.len()
                    && depth < 8
                    && let Some(target) = self.reexports.get(f).and_then(|m| m.get(&path[k]))
                {
                    let mut full = target.clone();
                    full.extend_from_slice(&path[k + 1..]);
                    return self.resolve(&full, depth + 1);
                }
                return f.clone();
            }
        }
        "src/lib.rs".into()
    }

    /// file → the files it imports (itself left out).
    fn edges(&self) -> BTreeMap<String, BTreeSet<String>> {
        let mut edges: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
        for (f, src) in &self.code {
            let mut paths = Vec::new();
            for (_, tree) in use_statements(src) {
                paths.extend(self.absolute(f, &tree));
            }
            for p in inline_paths(src) {
                paths.extend(self.absolute(f, &p));
            }
            let set = edges.entry(f.clone()).or_default();
            for p in paths {
                let target = self.resolve(&p, 0);
                if &target != f {
                    set.insert(target);
                }
            }
        }
        edges
    }
}

fn walk(root: &Path, dir: &Path, out: &mut BTreeMap<String, String>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            walk(root, &p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            let rel = p
                .strip_prefix(root)
                .unwrap()
                .to_string_lossy()
                .replace('\\', "/");
            out.insert(rel, code_of(&std::fs::read_to_string(&p).unwrap()));
        }
    }
}

/// (is `pub use`, tree) of every use statement.
fn use_statements(code: &str) -> Vec<(bool, String)> {
    let mut out = Vec::new();
    let b = code.as_bytes();
    let mut i = 0;
    while let Some(k) = code[i..].find("use ") {
        let at = i + k;
        i = at + 4;
        if at > 0 && (b[at - 1].is_ascii_alphanumeric() || b[at - 1] == b'_') {
            continue;
        }
        let Some(end) = code[i..].find(';') else {
            break;
        };
        let before = code[..at].trim_end();
        let public = before.ends_with("pub") || before.ends_with(')') && before.contains("pub(");
        out.push((
            public,
            code[i..i + end]
                .split_whitespace()
                .collect::<Vec<_>>()
                .join(" "),
        ));
        i += end;
    }
    out
}

/// Inline `crate::a::b`, `super::a`, `self::a` paths outside use statements.
fn inline_paths(code: &str) -> Vec<String> {
    let mut out = Vec::new();
    let b = code.as_bytes();
    for start in ["crate::", "super::", "self::"] {
        let mut i = 0;
        while let Some(k) = code[i..].find(start) {
            let at = i + k;
            i = at + start.len();
            if at > 0
                && (b[at - 1].is_ascii_alphanumeric() || b[at - 1] == b'_' || b[at - 1] == b':')
            {
                continue;
            }
            let mut j = i;
            while j < b.len()
                && (b[j].is_ascii_alphanumeric()
                    || b[j] == b'_'
                    || (b[j] == b':' && b.get(j + 1) == Some(&b':')))
            {
                j += if b[j] == b':' { 2 } else { 1 };
            }
            out.push(code[at..j].trim_end_matches(':').to_string());
        }
    }
    out
}

fn is_parent_and_child(a: &str, b: &str) -> bool {
    let (ma, mb) = (module_of(a), module_of(b));
    let child_of = |c: &Vec<String>, p: &Vec<String>| c.len() == p.len() + 1 && c.starts_with(p);
    child_of(&ma, &mb) || child_of(&mb, &ma)
}

/// Strongly connected components of more than one file (Tarjan).
fn cycles(edges: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    struct T<'a> {
        edges: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on: BTreeSet<&'a str>,
        out: Vec<Vec<String>>,
    }
    fn visit<'a>(t: &mut T<'a>, v: &'a str) {
        let n = t.index.len();
        t.index.insert(v, n);
        t.low.insert(v, n);
        t.stack.push(v);
        t.on.insert(v);
        let edges = t.edges;
        for w in edges.get(v).into_iter().flatten() {
            if is_parent_and_child(v, w) {
                continue;
            }
            if !t.index.contains_key(w.as_str()) {
                visit(t, w);
                let lw = t.low[w.as_str()];
                let lv = t.low[v];
                t.low.insert(v, lv.min(lw));
            } else if t.on.contains(w.as_str()) {
                let iw = t.index[w.as_str()];
                let lv = t.low[v];
                t.low.insert(v, lv.min(iw));
            }
        }
        if t.low[v] == t.index[v] {
            let mut comp = Vec::new();
            while let Some(w) = t.stack.pop() {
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
        edges,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        out: Vec::new(),
    };
    for v in edges.keys() {
        if !t.index.contains_key(v.as_str()) {
            visit(&mut t, v);
        }
    }
    t.out
}

fn the_crate() -> (Crate, BTreeMap<String, BTreeSet<String>>) {
    let c = Crate::read(Path::new(env!("CARGO_MANIFEST_DIR")));
    let e = c.edges();
    (c, e)
}

#[test]
fn every_source_file_is_in_a_layer() {
    let (c, _) = the_crate();
    let loose: Vec<&String> = c
        .code
        .keys()
        .filter(|f| *f != "src/lib.rs" && layer_of(f).is_none())
        .collect();
    assert!(
        loose.is_empty(),
        "files in no layer (add them to LAYERS and the crate docs): {loose:?}"
    );
}

#[test]
fn no_import_cycle_between_files() {
    let (_, edges) = the_crate();
    let found = cycles(&edges);
    let text: Vec<String> = found
        .iter()
        .map(|comp| {
            let inner: Vec<String> = comp
                .iter()
                .flat_map(|a| {
                    edges[a]
                        .iter()
                        .filter(|b| comp.contains(b) && !is_parent_and_child(a, b))
                        .map(move |b| format!("    {a} -> {b}"))
                })
                .collect();
            format!(
                "a cycle through {} files:\n{}",
                comp.len(),
                inner.join("\n")
            )
        })
        .collect();
    assert!(found.is_empty(), "{}", text.join("\n"));
}

#[test]
fn imports_point_down_the_layers() {
    let (_, edges) = the_crate();
    let mut up = Vec::new();
    for (a, targets) in &edges {
        let Some(la) = layer_of(a) else { continue };
        for b in targets {
            if let Some(lb) = layer_of(b)
                && lb > la
            {
                up.push(format!(
                    "    {a} ({}) -> {b} ({})",
                    LAYERS[la].0, LAYERS[lb].0
                ));
            }
        }
    }
    assert!(
        up.is_empty(),
        "imports that point up the layers:\n{}",
        up.join("\n")
    );
}

/// I/O stays out of the core: below scenario/ and output/ no file reads or
/// writes the disk (`std::fs`, `File`), so the numerics, the state, the
/// engine and the systems run the same whether or not there is a disk.
#[test]
fn only_scenario_output_and_the_front_end_touch_the_disk() {
    let (c, _) = the_crate();
    let io: Vec<&String> = c
        .code
        .iter()
        .filter(|(f, code)| {
            layer_of(f).is_some_and(|l| l < 4)
                && (code.contains("fs::")
                    || code.contains("File::")
                    || code.contains("OpenOptions"))
        })
        .map(|(f, _)| f)
        .collect();
    assert!(
        io.is_empty(),
        "files below scenario/ and output/ that touch the disk: {io:?}"
    );
}

/// The longest a function may be, in lines (its signature to its closing
/// brace): past a screen or two it should be split into named stages.
const MAX_FUNCTION_LINES: usize = 150;

/// (name, first line, lines) of every function with a body in `code`.
fn functions(code: &str) -> Vec<(String, usize, usize)> {
    let b = code.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while let Some(k) = code[i..].find("fn ") {
        let at = i + k;
        i = at + 3;
        if at > 0 && (b[at - 1].is_ascii_alphanumeric() || b[at - 1] == b'_') {
            continue;
        }
        let name: String = code[i..]
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        if name.is_empty() {
            continue;
        }
        // the body opens at the first `{` outside parentheses and brackets;
        // a `;` there first is a declaration without a body
        let (mut depth, mut j) = (0i32, i);
        let open = loop {
            match b.get(j) {
                None => break None,
                Some(b'(' | b'[' | b'<') => depth += 1,
                Some(b')' | b']') => depth -= 1,
                Some(b'>') if b.get(j.wrapping_sub(1)) != Some(&b'-') => depth -= 1,
                Some(b';') if depth <= 0 => break None,
                Some(b'{') if depth <= 0 => break Some(j),
                _ => {}
            }
            j += 1;
        };
        let Some(open) = open else { continue };
        let mut level = 0;
        let mut close = open;
        for (k, c) in b[open..].iter().enumerate() {
            match c {
                b'{' => level += 1,
                b'}' => {
                    level -= 1;
                    if level == 0 {
                        close = open + k;
                        break;
                    }
                }
                _ => {}
            }
        }
        let first = code[..at].matches('\n').count() + 1;
        let lines = code[at..=close].matches('\n').count() + 1;
        out.push((name, first, lines));
    }
    out
}

#[test]
fn no_function_is_longer_than_150_lines() {
    let (c, _) = the_crate();
    let mut long = Vec::new();
    for (file, code) in &c.code {
        for (name, line, n) in functions(code) {
            if n > MAX_FUNCTION_LINES {
                long.push(format!("    {file}:{line} {name}: {n} lines"));
            }
        }
    }
    assert!(
        long.is_empty(),
        "functions over {MAX_FUNCTION_LINES} lines:\n{}",
        long.join("\n")
    );
}

/// The function reader: bodies counted from the signature to the closing
/// brace, declarations without a body skipped, closures inside not split.
#[test]
fn the_function_reader_counts_lines() {
    let code = code_of(
        "trait T {\n    fn f(&self) -> u8;\n}\nfn g(x: Vec<u8>) -> impl Fn() {\n    let y = || { 1 };\n    move || {}\n}\n",
    );
    assert_eq!(functions(&code), vec![("g".to_string(), 4, 4)]);
}

/// The reader itself: a use tree, a re-export and a comment.
#[test]
fn the_reader_resolves_trees_reexports_and_skips_comments() {
    let code = code_of(
        "// use crate::a;\nuse crate::{b::C, d::{E, F as G}};\nlet s = \"crate::x\"; /* crate::y */\n#[cfg(test)]\nuse crate::z;",
    );
    let uses = use_statements(&code);
    assert_eq!(uses.len(), 1, "{uses:?}");
    let mut paths = Vec::new();
    expand(&[], uses[0].1.trim_start_matches("crate::"), &mut paths);
    let joined: Vec<String> = paths.iter().map(|p| p.join("::")).collect();
    assert_eq!(joined, ["b::C", "d::E", "d::F"]);
    assert!(
        inline_paths(&code)
            .iter()
            .all(|p| !p.contains('x') && !p.contains('y') && !p.contains('z'))
    );
}
