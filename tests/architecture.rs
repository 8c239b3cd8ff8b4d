//! The architecture of `src/`, checked from the source text (this test does not `use
//! solve::`; it reads the files): functions of at most 80 lines, no import cycle, layers
//! that only import the layers below them, no solver importing another solver or the
//! driver, no input error built outside the input layer, no two public types of one name.
//!
//! Each rule reads the non-test code of every module of the library (a file up to its first
//! line starting with `#[cfg(test)]`, as `fnlen.py` reads it) with comments, strings and
//! character literals blanked, line numbers kept. Where today's code breaks a rule, the
//! rule's allow-list (a ratchet) holds the exceptions, grouped by area: a change may delete
//! an entry or lower its number, never add or raise one. An entry that is no longer needed
//! fails the test too, so the lists only shrink.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

// --- the ratchets ----------------------------------------------------------------------

/// The functions longer than [`MAX_FN_LINES`] today: (file under `src/`, name, length).
const LONG: &[(&str, &str, usize)] = &[];

/// The import cycles today, each as the modules of one strongly connected component.
const CYCLES: &[&[&str]] = &[];

/// Imports against the layer table today: (importing module, imported module).
const LAYER_EXCEPTIONS: &[(&str, &str)] = &[];

/// Input errors built outside the input layer today, per area (a path prefix under
/// `src/`): `InputError { … }`, `.error(`, `key_error(`, `.require(`.
const INPUT_ERRORS: &[(&str, usize)] = &[
    // the driver
    ("solvers/mod.rs", 1),
];

/// Public types that share a name today.
const TWINS: &[&str] = &[];

// --- the rules --------------------------------------------------------------------------

/// The longest function allowed [lines, from `fn` to its closing brace].
const MAX_FN_LINES: usize = 80;

/// The layers, lowest first, and what each may import besides itself. `define` is the
/// quantity language of issue 13; `solver` is `solvers::<kind>`, `driver` the solver table
/// and the parametric probes (`solvers`, `solvers::parametric`).
const LAYERS: &[(&str, &[&str])] = &[
    ("error", &[]),
    ("numerics", &[]),
    ("symbolic", &["numerics"]),
    ("model", &["numerics", "symbolic"]),
    ("algorithms", &["model", "numerics", "symbolic"]),
    ("report", &["symbolic"]),
    ("problem", &["error", "model", "numerics", "symbolic"]),
    (
        "define",
        &["problem", "model", "algorithms", "numerics", "symbolic"],
    ),
    (
        "solver",
        &[
            "problem",
            "model",
            "algorithms",
            "numerics",
            "symbolic",
            "report",
            "error",
            "define",
        ],
    ),
    ("driver", &["solver", "problem", "report", "error"]),
    ("check", &["report", "problem", "symbolic", "error"]),
];

/// The layer of a top-level module (or of `solvers::parametric`).
const LAYER_OF: &[(&str, &str)] = &[
    ("error", "error"),
    ("numerics", "numerics"),
    ("symbolic", "symbolic"),
    ("model", "model"),
    ("algorithms", "algorithms"),
    ("report", "report"),
    ("problem", "problem"),
    ("define", "define"),
    ("solvers::parametric", "driver"),
    ("solvers", "driver"),
    ("check", "check"),
];

/// Tokens a compute file of a solver may not contain: it never sees the file, the
/// problem, input errors or the report.
const NOT_IN_COMPUTE: &[&str] = &[
    "InputError",
    "key_error",
    "Problem",
    "Env",
    "toml::",
    "Spanned",
    "crate::problem",
    "Report",
    "Section",
    "Value::",
    "crate::report",
];

#[test]
fn functions_are_at_most_80_lines() {
    let mut over = Vec::new();
    let mut seen = BTreeSet::new();
    let mut count = 0;
    for f in &every_file() {
        for (name, line, len) in functions(&f.code) {
            count += 1;
            if len <= MAX_FN_LINES {
                continue;
            }
            match LONG.iter().find(|e| e.0 == f.path && e.1 == name) {
                Some(e) => {
                    seen.insert((e.0, e.1));
                    if len > e.2 {
                        over.push(format!(
                            "src/{}:{line} {name}: {len} lines, longer than its allowance of {}",
                            f.path, e.2
                        ));
                    }
                }
                None => over.push(format!("src/{}:{line} {name}: {len} lines", f.path)),
            }
        }
    }
    for e in LONG {
        if !seen.contains(&(e.0, e.1)) {
            over.push(format!(
                "LONG holds `{}` in src/{}, which is no longer over {MAX_FN_LINES} lines (or \
                 gone): remove the entry",
                e.1, e.0
            ));
        }
    }
    println!(
        "{count} functions in src/, {} allowed over {MAX_FN_LINES} lines",
        LONG.len()
    );
    assert!(
        over.is_empty(),
        "functions over {MAX_FN_LINES} lines (split them into passes):\n{}",
        over.join("\n")
    );
}

#[test]
fn no_import_cycles() {
    let src = Source::read();
    let graph = src.graph();
    let mut bad = Vec::new();
    let mut used = BTreeSet::new();
    for comp in components(&graph) {
        let names: Vec<String> = comp.iter().map(|m| m.join("::")).collect();
        match CYCLES
            .iter()
            .position(|c| names.iter().all(|n| c.contains(&n.as_str())))
        {
            Some(k) => {
                used.insert(k);
            }
            None => bad.push(format!("cycle: {}", names.join(" → "))),
        }
    }
    for (k, c) in CYCLES.iter().enumerate() {
        if !used.contains(&k) {
            bad.push(format!(
                "CYCLES holds {:?}, which is no longer a cycle: remove it",
                c
            ));
        }
    }
    assert!(bad.is_empty(), "import cycles:\n{}", bad.join("\n"));
}

#[test]
fn layers_point_down() {
    let src = Source::read();
    let mut bad = Vec::new();
    let mut used = BTreeSet::new();
    for (from, tos) in src.graph() {
        for (to, line) in tos {
            // Imports between solvers and the driver are the next test's.
            if from.first().map(String::as_str) == Some("solvers")
                && to.first().map(String::as_str) == Some("solvers")
            {
                continue;
            }
            let (lf, lt) = (layer(&from), layer(&to));
            if lf == lt || allowed(lf, lt) {
                continue;
            }
            let pair = (from.join("::"), to.join("::"));
            if LAYER_EXCEPTIONS
                .iter()
                .any(|e| e.0 == pair.0 && e.1 == pair.1)
            {
                used.insert(pair);
                continue;
            }
            bad.push(format!(
                "{} ({lf}, src/{}:{line}) imports {} ({lt})",
                pair.0,
                src.file_of(&from),
                pair.1
            ));
        }
    }
    for e in LAYER_EXCEPTIONS {
        if !used.contains(&(e.0.to_string(), e.1.to_string())) {
            bad.push(format!(
                "LAYER_EXCEPTIONS holds {e:?}, which is gone: remove it"
            ));
        }
    }
    assert!(
        bad.is_empty(),
        "imports against the layer table:\n{}",
        bad.join("\n")
    );
}

#[test]
fn no_solver_imports_a_sibling() {
    let src = Source::read();
    let mut bad = Vec::new();
    for (from, tos) in src.graph() {
        let Some(kind) = solver_kind(&from) else {
            continue;
        };
        for (to, line) in tos {
            if to.first().map(String::as_str) != Some("solvers") || solver_kind(&to) == Some(kind) {
                continue;
            }
            bad.push(format!(
                "{} (src/{}:{line}) imports {}",
                from.join("::"),
                src.file_of(&from),
                to.join("::")
            ));
        }
    }
    assert!(
        bad.is_empty(),
        "solvers importing the driver or another solver:\n{}",
        bad.join("\n")
    );
}

#[test]
fn compute_never_sees_input_or_report() {
    let src = Source::read();
    let mut bad = Vec::new();
    for f in &src.files {
        let compute = f.path.starts_with("solvers/")
            && (f.path.ends_with("/compute.rs") || f.path.contains("/compute/"));
        if !compute {
            continue;
        }
        for token in NOT_IN_COMPUTE {
            if let Some(at) = find_token(&f.code, token) {
                bad.push(format!(
                    "src/{}:{} names `{token}`",
                    f.path,
                    line_of(&f.code, at)
                ));
            }
        }
    }
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for f in &src.files {
        let n = input_errors(&f.code);
        if n == 0 || input_layer(&f.path) {
            continue;
        }
        let area = INPUT_ERRORS
            .iter()
            .map(|e| e.0)
            .find(|a| f.path.starts_with(a))
            .map_or(f.path.clone(), str::to_string);
        *counts.entry(area).or_default() += n;
    }
    println!("input errors built outside the input layer: {counts:?}");
    for (area, n) in &counts {
        let allowed = INPUT_ERRORS.iter().find(|e| e.0 == area).map_or(0, |e| e.1);
        if *n > allowed {
            bad.push(format!(
                "src/{area} builds {n} input errors outside the input layer (allowed {allowed}): \
                 move the checks into the input pass"
            ));
        } else if *n < allowed {
            bad.push(format!(
                "src/{area} builds {n} input errors outside the input layer: lower its \
                 allowance in INPUT_ERRORS from {allowed} to {n}"
            ));
        }
    }
    for e in INPUT_ERRORS {
        if !counts.contains_key(e.0) {
            bad.push(format!(
                "INPUT_ERRORS holds {e:?}, which builds none now: remove it"
            ));
        }
    }
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

#[test]
fn no_twin_type_names() {
    let src = Source::read();
    let mut by_name: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for f in &src.files {
        for name in public_types(&f.code) {
            by_name.entry(name).or_default().push(f.path.clone());
        }
    }
    let mut bad = Vec::new();
    for (name, paths) in &by_name {
        if paths.len() > 1 && !TWINS.contains(&name.as_str()) {
            bad.push(format!("`{name}` is public in {}", paths.join(", ")));
        }
    }
    for t in TWINS {
        if by_name.get(*t).is_none_or(|p| p.len() < 2) {
            bad.push(format!(
                "TWINS holds `{t}`, which is no longer a twin: remove it"
            ));
        }
    }
    assert!(
        bad.is_empty(),
        "public types of one name:\n{}",
        bad.join("\n")
    );
}

#[test]
fn the_lexer_blanks_comments_strings_and_chars_but_not_lifetimes() {
    let code = blank(
        "fn a<'x>(s: &'x str) -> char { // c { \n let _ = \"{\\\"}\"; /* { /* } */ { */ '{' }\n\
         fn b() { let _ = r#\"}\"#; let _ = '\\u{7b}'; let _ = b'{'; }",
    );
    assert_eq!(code.lines().count(), 3);
    assert_eq!(code.matches('{').count(), code.matches('}').count());
    assert!(code.contains("'x"), "a lifetime stays");
    assert_eq!(
        functions(&code),
        vec![("a".to_string(), 1, 2), ("b".to_string(), 3, 1)]
    );
    let uses = paths(&blank(
        "use super::{a::{self, b}, c as d};\nfn f() { crate::x::y(); }",
    ));
    let uses: Vec<String> = uses.into_iter().map(|(p, _)| p.join("::")).collect();
    assert_eq!(uses, ["super::a", "super::a::b", "super::c", "crate::x::y"]);
}

// --- reading the source -----------------------------------------------------------------

/// One module of the library: its file under `src/`, its path, and its non-test code.
struct File {
    path: String,
    module: Vec<String>,
    code: String,
}

struct Source {
    files: Vec<File>,
}

impl Source {
    /// The library's modules, found from `src/lib.rs` through their `mod` declarations
    /// (the binary's `main.rs`, `cli.rs` and `streams.rs` are not part of it).
    fn read() -> Source {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
        let mut files = Vec::new();
        let mut todo = vec![(root.join("lib.rs"), Vec::<String>::new())];
        while let Some((path, module)) = todo.pop() {
            let text = std::fs::read_to_string(&path)
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            let code = blank(&non_test(&text));
            let dir = module_dir(&root, &path);
            for child in declared_modules(&code) {
                let flat = dir.join(format!("{child}.rs"));
                let nested = dir.join(&child).join("mod.rs");
                let file = if flat.exists() { flat } else { nested };
                let mut m = module.clone();
                m.push(child);
                todo.push((file, m));
            }
            let rel = path.strip_prefix(&root).unwrap();
            files.push(File {
                path: rel.to_string_lossy().replace('\\', "/"),
                module,
                code,
            });
        }
        files.sort_by(|a, b| a.path.cmp(&b.path));
        Source { files }
    }

    fn modules(&self) -> BTreeSet<Vec<String>> {
        self.files.iter().map(|f| f.module.clone()).collect()
    }

    fn file_of(&self, module: &[String]) -> &str {
        &self.files.iter().find(|f| f.module == module).unwrap().path
    }

    /// Module → the modules it imports (deepest existing module of each path, first line
    /// that names it), without edges to itself or to its own descendants.
    fn graph(&self) -> BTreeMap<Vec<String>, BTreeMap<Vec<String>, usize>> {
        let modules = self.modules();
        let mut graph: BTreeMap<Vec<String>, BTreeMap<Vec<String>, usize>> = BTreeMap::new();
        for f in &self.files {
            let edges = graph.entry(f.module.clone()).or_default();
            for (p, at) in paths(&f.code) {
                let Some(abs) = absolute(&f.module, &p, &modules) else {
                    continue;
                };
                let Some(target) = deepest(&abs, &modules) else {
                    continue;
                };
                if target.starts_with(&f.module) {
                    continue;
                }
                edges.entry(target).or_insert_with(|| line_of(&f.code, at));
            }
        }
        graph
    }
}

/// Every `.rs` file under `src/` (the binary's too), as `fnlen.py` reads them.
fn every_file() -> Vec<File> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut out = Vec::new();
    let mut dirs = vec![root.clone()];
    while let Some(dir) = dirs.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                dirs.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                let text = std::fs::read_to_string(&path).unwrap();
                let rel = path.strip_prefix(&root).unwrap();
                out.push(File {
                    path: rel.to_string_lossy().replace('\\', "/"),
                    module: Vec::new(),
                    code: blank(&non_test(&text)),
                });
            }
        }
    }
    out.sort_by(|a, b| a.path.cmp(&b.path));
    out
}

/// The text up to its first line starting with `#[cfg(test)]`.
fn non_test(text: &str) -> String {
    let mut out = String::new();
    for line in text.split_inclusive('\n') {
        if line.trim_start().starts_with("#[cfg(test)]") {
            break;
        }
        out.push_str(line);
    }
    out
}

/// Where the files of a module's children are.
fn module_dir(root: &Path, path: &Path) -> PathBuf {
    let stem = path.file_stem().unwrap().to_string_lossy();
    let parent = path.parent().unwrap_or(root).to_path_buf();
    if stem == "mod" || stem == "lib" {
        parent
    } else {
        parent.join(&*stem)
    }
}

/// The `mod name;` declarations of a file's code.
fn declared_modules(code: &str) -> Vec<String> {
    let t = tokens(code);
    let mut out = Vec::new();
    for k in 0..t.len() {
        if t[k].1 == "mod" && t.get(k + 2).is_some_and(|x| x.1 == ";") {
            out.push(t[k + 1].1.clone());
        }
    }
    out
}

/// A path as written (`crate::a::b`, `super::x`, `child::y`) made absolute; `None` for
/// paths into other crates.
fn absolute(me: &[String], p: &[String], modules: &BTreeSet<Vec<String>>) -> Option<Vec<String>> {
    let mut segs = p.iter().peekable();
    let mut base: Vec<String> = match segs.peek()?.as_str() {
        "crate" => {
            segs.next();
            Vec::new()
        }
        "self" => {
            segs.next();
            me.to_vec()
        }
        "super" => me.to_vec(),
        first => {
            let mut child = me.to_vec();
            child.push(first.to_string());
            if !modules.contains(&child) {
                return None;
            }
            me.to_vec()
        }
    };
    while segs.peek().is_some_and(|s| *s == "super") {
        segs.next();
        base.pop();
    }
    base.extend(segs.cloned());
    Some(base)
}

/// The longest prefix of `p` that is a module.
fn deepest(p: &[String], modules: &BTreeSet<Vec<String>>) -> Option<Vec<String>> {
    (1..=p.len())
        .rev()
        .map(|k| p[..k].to_vec())
        .find(|m| modules.contains(m))
}

fn layer(module: &[String]) -> &'static str {
    if solver_kind(module).is_some() {
        return "solver";
    }
    let joined = module.join("::");
    LAYER_OF
        .iter()
        .find(|(m, _)| joined == *m || joined.starts_with(&format!("{m}::")))
        .map(|(_, l)| *l)
        .unwrap_or_else(|| panic!("module `{joined}` has no layer: add it to LAYER_OF"))
}

fn allowed(from: &str, to: &str) -> bool {
    LAYERS
        .iter()
        .find(|l| l.0 == from)
        .unwrap_or_else(|| panic!("no layer `{from}` in LAYERS"))
        .1
        .contains(&to)
}

/// The solver a module belongs to (`solvers::<kind>::…`), not the driver.
fn solver_kind(module: &[String]) -> Option<&str> {
    match module {
        [s, kind, ..] if s == "solvers" && kind != "parametric" => Some(kind),
        _ => None,
    }
}

/// Files where input errors belong: the problem layer, `--check`, the binary and the
/// input pass of each solver.
fn input_layer(path: &str) -> bool {
    path.starts_with("problem/")
        || path == "check.rs"
        || path.starts_with("check/")
        || path == "main.rs"
        || (path.starts_with("solvers/") && path.ends_with("/input.rs"))
}

// --- the lexer --------------------------------------------------------------------------

/// The code with comments, string literals (their quotes kept) and character literals
/// blanked to spaces, newlines kept.
fn blank(src: &str) -> String {
    let c: Vec<char> = src.chars().collect();
    let mut out = String::with_capacity(src.len());
    let mut i = 0;
    let blank_to = |out: &mut String, from: usize, to: usize| {
        for ch in &c[from..to.min(c.len())] {
            out.push(if *ch == '\n' { '\n' } else { ' ' });
        }
    };
    let ident = |k: usize| k < c.len() && (c[k].is_alphanumeric() || c[k] == '_');
    while i < c.len() {
        let at = |k: usize, s: &str| s.chars().enumerate().all(|(j, x)| c.get(k + j) == Some(&x));
        if at(i, "//") {
            let end = (i..c.len()).find(|&k| c[k] == '\n').unwrap_or(c.len());
            blank_to(&mut out, i, end);
            i = end;
        } else if at(i, "/*") {
            let (mut depth, mut k) = (0, i);
            while k < c.len() {
                if at(k, "/*") {
                    depth += 1;
                    k += 2;
                } else if at(k, "*/") {
                    depth -= 1;
                    k += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    k += 1;
                }
            }
            blank_to(&mut out, i, k);
            i = k;
        } else if (c[i] == 'r' || at(i, "br")) && (i == 0 || !ident(i - 1)) && raw_start(&c, i) {
            let start = i + if c[i] == 'b' { 2 } else { 1 };
            let hashes = (start..c.len()).take_while(|&k| c[k] == '#').count();
            let body = start + hashes + 1;
            let close: String = std::iter::once('"')
                .chain("#".repeat(hashes).chars())
                .collect();
            let end = (body..c.len()).find(|&k| at(k, &close)).unwrap_or(c.len());
            out.push('"');
            blank_to(&mut out, i + 1, end + close.chars().count() - 1);
            out.push('"');
            i = end + close.chars().count();
        } else if c[i] == '"'
            || (c[i] == 'b' && c.get(i + 1) == Some(&'"') && !ident(i.wrapping_sub(1)))
        {
            let open = if c[i] == 'b' { i + 1 } else { i };
            let mut k = open + 1;
            while k < c.len() && c[k] != '"' {
                k += if c[k] == '\\' { 2 } else { 1 };
            }
            out.push('"');
            blank_to(&mut out, i + 1, k);
            out.push('"');
            i = k + 1;
        } else if c[i] == '\'' {
            let len = char_literal(&c, i);
            if len > 0 {
                out.push('\'');
                blank_to(&mut out, i + 1, i + len - 1);
                out.push('\'');
                i += len;
            } else {
                out.push('\'');
                i += 1;
            }
        } else {
            out.push(c[i]);
            i += 1;
        }
    }
    out
}

/// Whether `r"`, `r#"`, `br"` … starts at `i`.
fn raw_start(c: &[char], i: usize) -> bool {
    let k = i + if c[i] == 'b' { 2 } else { 1 };
    let hashes = c[k.min(c.len())..]
        .iter()
        .take_while(|x| **x == '#')
        .count();
    c.get(k + hashes) == Some(&'"')
}

/// The length of the character literal at `i` (`'x'`, `'\n'`, `'\u{7b}'`), 0 for a
/// lifetime or label (`'a`).
fn char_literal(c: &[char], i: usize) -> usize {
    match c.get(i + 1) {
        Some('\\') => (i + 3..c.len().min(i + 14))
            .find(|&k| c[k] == '\'')
            .map_or(0, |k| k - i + 1),
        Some(_) if c.get(i + 2) == Some(&'\'') => 3,
        _ => 0,
    }
}

/// Identifiers and single punctuation characters with their char offsets.
fn tokens(code: &str) -> Vec<(usize, String)> {
    let c: Vec<char> = code.chars().collect();
    let mut out = Vec::new();
    let mut i = 0;
    while i < c.len() {
        if c[i].is_alphanumeric() || c[i] == '_' {
            let start = i;
            while i < c.len() && (c[i].is_alphanumeric() || c[i] == '_') {
                i += 1;
            }
            out.push((start, c[start..i].iter().collect()));
        } else {
            if !c[i].is_whitespace() {
                out.push((i, c[i].to_string()));
            }
            i += 1;
        }
    }
    out
}

/// 1-based line of a char offset.
fn line_of(code: &str, at: usize) -> usize {
    code.chars().take(at).filter(|c| *c == '\n').count() + 1
}

/// Every function with a body: (name, first line, length in lines). From `fn name`, the
/// body is the first `{` outside parentheses and brackets (a `;` there first means a
/// declaration); the length runs to its matching `}`, nested functions included.
fn functions(code: &str) -> Vec<(String, usize, usize)> {
    let t = tokens(code);
    let mut out = Vec::new();
    for k in 0..t.len() {
        let named = t[k].1 == "fn"
            && t.get(k + 1)
                .is_some_and(|x| x.1.starts_with(|ch: char| ch.is_alphabetic() || ch == '_'));
        if !named {
            continue;
        }
        let mut depth = 0i32;
        let mut j = k + 2;
        let body = loop {
            match t.get(j).map(|x| x.1.as_str()) {
                None | Some(";") if depth == 0 => break None,
                None => break None,
                Some("(" | "[") => depth += 1,
                Some(")" | "]") => depth -= 1,
                Some("{") if depth == 0 => break Some(j),
                _ => {}
            }
            j += 1;
        };
        let Some(open) = body else { continue };
        let mut braces = 0i32;
        let close = (open..t.len()).find(|&j| {
            match t[j].1.as_str() {
                "{" => braces += 1,
                "}" => braces -= 1,
                _ => {}
            }
            braces == 0
        });
        let Some(close) = close else { continue };
        let first = line_of(code, t[k].0);
        let last = line_of(code, t[close].0);
        out.push((t[k + 1].1.clone(), first, last - first + 1));
    }
    out
}

/// Every path that starts with `crate`, `super`, `self` or an identifier inside a `use`
/// declaration, with its char offset; `use` trees expand to one path per leaf.
fn paths(code: &str) -> Vec<(Vec<String>, usize)> {
    let t = tokens(code);
    let mut out = Vec::new();
    let mut k = 0;
    while k < t.len() {
        if t[k].1 == "use" {
            let end = (k..t.len()).find(|&j| t[j].1 == ";").unwrap_or(t.len());
            let mut trees = Vec::new();
            use_tree(&t[k + 1..end], &[], &mut trees);
            out.extend(trees.into_iter().map(|p| (p, t[k].0)));
            k = end;
            continue;
        }
        let starts = matches!(t[k].1.as_str(), "crate" | "super" | "self")
            && !(k >= 2 && t[k - 1].1 == ":" && t[k - 2].1 == ":");
        if starts {
            let mut p = vec![t[k].1.clone()];
            let mut j = k + 1;
            while j + 2 < t.len() && t[j].1 == ":" && t[j + 1].1 == ":" && is_ident(&t[j + 2].1) {
                p.push(t[j + 2].1.clone());
                j += 3;
            }
            if p.len() > 1 {
                out.push((p, t[k].0));
            }
            k = j;
            continue;
        }
        k += 1;
    }
    out
}

fn is_ident(s: &str) -> bool {
    s.starts_with(|c: char| c.is_alphabetic() || c == '_')
}

/// Expands one `use` tree (`a::{b, c::{self, d}} as e`) into its leaf paths.
fn use_tree(t: &[(usize, String)], prefix: &[String], out: &mut Vec<Vec<String>>) {
    let mut path = prefix.to_vec();
    let mut k = 0;
    while k < t.len() {
        match t[k].1.as_str() {
            ":" => k += 1,
            "{" => {
                let mut depth = 0;
                let mut start = k + 1;
                for j in k..t.len() {
                    match t[j].1.as_str() {
                        "{" => depth += 1,
                        "}" => depth -= 1,
                        _ => {}
                    }
                    let split = (depth == 1 && t[j].1 == ",") || (depth == 0 && t[j].1 == "}");
                    if split {
                        use_tree(&t[start..j], &path, out);
                        start = j + 1;
                    }
                    if depth == 0 {
                        break;
                    }
                }
                return;
            }
            "as" => break,
            "*" => break,
            "self" if !path.is_empty() => k += 1,
            s if is_ident(s) => {
                path.push(s.to_string());
                k += 1;
            }
            _ => k += 1,
        }
    }
    if !path.is_empty() {
        out.push(path);
    }
}

/// The offset of `token` in code where it is not part of a longer identifier.
fn find_token(code: &str, token: &str) -> Option<usize> {
    let mut from = 0;
    while let Some(pos) = code[from..].find(token) {
        let at = from + pos;
        let before = code[..at].chars().next_back();
        let after = code[at + token.len()..].chars().next();
        let word = |c: Option<char>| c.is_some_and(|c| c.is_alphanumeric() || c == '_');
        let edge_ok = |c: Option<char>, t: Option<char>| {
            !(word(c) && t.is_some_and(|t| t.is_alphanumeric() || t == '_'))
        };
        if edge_ok(before, token.chars().next()) && edge_ok(after, token.chars().last()) {
            return Some(code[..at].chars().count());
        }
        from = at + token.len();
    }
    None
}

/// Input errors built in the code: `InputError {` literals, `.error(`, `.require(` and
/// `key_error(` calls (not their definitions or the type's impls).
fn input_errors(code: &str) -> usize {
    let t = tokens(code);
    let mut n = 0;
    for k in 0..t.len() {
        let next = |d: usize| t.get(k + d).map_or("", |x| x.1.as_str());
        let prev = |d: usize| if k >= d { t[k - d].1.as_str() } else { "" };
        let literal = t[k].1 == "InputError"
            && next(1) == "{"
            && !matches!(prev(1), "struct" | "for" | "impl" | "enum" | ">");
        let method =
            prev(1) == "." && matches!(t[k].1.as_str(), "error" | "require") && next(1) == "(";
        let call = t[k].1 == "key_error" && next(1) == "(" && prev(1) != "fn";
        if literal || method || call {
            n += 1;
        }
    }
    n
}

/// The names of `pub struct`, `pub enum`, `pub type` and `pub trait` items.
fn public_types(code: &str) -> Vec<String> {
    let t = tokens(code);
    let mut out = Vec::new();
    for k in 0..t.len() {
        if !matches!(t[k].1.as_str(), "struct" | "enum" | "type" | "trait") {
            continue;
        }
        let public =
            (k >= 1 && t[k - 1].1 == "pub") || (k >= 4 && t[k - 4].1 == "pub" && t[k - 1].1 == ")");
        if public && t.get(k + 1).is_some_and(|x| is_ident(&x.1)) {
            out.push(t[k + 1].1.clone());
        }
    }
    out
}

/// Tarjan's strongly connected components with more than one module.
fn components(
    graph: &BTreeMap<Vec<String>, BTreeMap<Vec<String>, usize>>,
) -> Vec<Vec<Vec<String>>> {
    struct State<'g> {
        graph: &'g BTreeMap<Vec<String>, BTreeMap<Vec<String>, usize>>,
        index: BTreeMap<&'g Vec<String>, usize>,
        low: BTreeMap<&'g Vec<String>, usize>,
        stack: Vec<&'g Vec<String>>,
        on: BTreeSet<&'g Vec<String>>,
        out: Vec<Vec<Vec<String>>>,
    }
    fn visit<'g>(s: &mut State<'g>, v: &'g Vec<String>) {
        let i = s.index.len();
        s.index.insert(v, i);
        s.low.insert(v, i);
        s.stack.push(v);
        s.on.insert(v);
        if let Some(ws) = s.graph.get(v) {
            for w in ws.keys() {
                if !s.index.contains_key(w) {
                    visit(s, w);
                    let lw = s.low[w];
                    let lv = s.low.get_mut(v).unwrap();
                    *lv = (*lv).min(lw);
                } else if s.on.contains(w) {
                    let iw = s.index[w];
                    let lv = s.low.get_mut(v).unwrap();
                    *lv = (*lv).min(iw);
                }
            }
        }
        if s.low[v] == s.index[v] {
            let mut comp = Vec::new();
            loop {
                let w = s.stack.pop().unwrap();
                s.on.remove(w);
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
        on: BTreeSet::new(),
        out: Vec::new(),
    };
    for v in graph.keys() {
        if !s.index.contains_key(v) {
            visit(&mut s, v);
        }
    }
    s.out
}
