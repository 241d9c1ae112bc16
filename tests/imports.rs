//! Data flows one way in the code too, at every level: the modules that
//! share a parent (the library's top-level modules, the files of one folder)
//! name each other without a circle. A reference is any `crate::`, `super::`
//! or `self::` path in non-test code, `use` trees included; a path through
//! a folder's `mod.rs` re-export counts as a reference to the file that
//! defines the item. Unit tests (`tests.rs`, code after `#[cfg(test)]`) may
//! reach anywhere, and a module may use its parent freely (the parent is
//! where its siblings' shared items live).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// A module path from the crate root, e.g. `["perception", "segment"]`.
type ModPath = Vec<String>;

/// Each source file of the library by its module path, with its non-test code.
fn library_files(src: &Path) -> BTreeMap<ModPath, (PathBuf, String)> {
    let mut files = BTreeMap::new();
    let mut stack = vec![src.to_path_buf()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
                continue;
            }
            if path.extension().is_none_or(|e| e != "rs") {
                continue;
            }
            let rel = path.strip_prefix(src).unwrap();
            let mut module: ModPath =
                rel.iter().map(|c| c.to_string_lossy().trim_end_matches(".rs").to_string()).collect();
            // The binary is another crate; unit-test files are test code.
            if module == ["main"] || module.last().is_some_and(|m| m == "tests") {
                continue;
            }
            if module.last().is_some_and(|m| m == "mod" || m == "lib") {
                module.pop();
            }
            let text = std::fs::read_to_string(&path).unwrap();
            // Unit tests come last in a file.
            let code = text.split("#[cfg(test)]").next().unwrap();
            files.insert(module, (path.clone(), strip_comments(code)));
        }
    }
    files
}

/// `code` with its comments (doc comments included) and the contents of its
/// string and character literals blanked, so that only code is scanned.
fn strip_comments(code: &str) -> String {
    let s: Vec<char> = code.chars().collect();
    let mut out = String::with_capacity(code.len());
    let mut i = 0;
    while i < s.len() {
        let c = s[i];
        let next = s.get(i + 1).copied();
        if c == '/' && next == Some('/') {
            while i < s.len() && s[i] != '\n' {
                i += 1;
            }
        } else if c == '/' && next == Some('*') {
            let mut depth = 0;
            while i < s.len() {
                if s[i] == '/' && s.get(i + 1) == Some(&'*') {
                    depth += 1;
                    i += 2;
                } else if s[i] == '*' && s.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    i += 1;
                }
            }
        } else if c == 'r' && (next == Some('"') || next == Some('#')) && (i == 0 || !is_ident(s[i - 1])) {
            // A raw string: r"…", r#"…"#, …
            let hashes = s[i + 1..].iter().take_while(|&&h| h == '#').count();
            if s.get(i + 1 + hashes) != Some(&'"') {
                out.push(c);
                i += 1;
                continue;
            }
            i += 2 + hashes;
            while i < s.len()
                && !(s[i] == '"' && s[i + 1..].iter().take(hashes).filter(|&&h| h == '#').count() == hashes)
            {
                i += 1;
            }
            i += 1 + hashes;
            out.push_str("\"\"");
        } else if c == '"' {
            i += 1;
            while i < s.len() && s[i] != '"' {
                i += if s[i] == '\\' { 2 } else { 1 };
            }
            i += 1;
            out.push_str("\"\"");
        } else if c == '\'' && (s.get(i + 2) == Some(&'\'') || next == Some('\\')) {
            // A character literal ('x', '\n', '\''); a lifetime has no closing quote.
            let mut j = if next == Some('\\') { i + 3 } else { i + 2 };
            while j < s.len() && s[j] != '\'' {
                j += 1;
            }
            i = j + 1;
            out.push_str("' '");
        } else {
            out.push(c);
            i += 1;
        }
    }
    out
}

fn is_ident(c: char) -> bool {
    c.is_ascii_alphanumeric() || c == '_'
}

/// A path's segments and the name it is imported as (`use a::b as c`).
type Leaf = (Vec<String>, Option<String>);

/// Parses the path (or `use` tree) that starts at `s[*i]` into its leaves.
fn parse_tree(s: &[char], i: &mut usize, prefix: &[String], out: &mut Vec<Leaf>) {
    let skip_ws = |i: &mut usize| {
        while *i < s.len() && s[*i].is_whitespace() {
            *i += 1;
        }
    };
    let mut path = prefix.to_vec();
    loop {
        skip_ws(i);
        if *i < s.len() && s[*i] == '{' {
            *i += 1;
            loop {
                while *i < s.len() && (s[*i].is_whitespace() || s[*i] == ',') {
                    *i += 1;
                }
                if *i >= s.len() || s[*i] == '}' {
                    *i += 1;
                    return;
                }
                let before = *i;
                parse_tree(s, i, &path, out);
                while *i < s.len() && s[*i] != ',' && s[*i] != '}' {
                    *i += 1;
                }
                if *i == before {
                    *i += 1;
                }
            }
        }
        let start = *i;
        while *i < s.len() && is_ident(s[*i]) {
            *i += 1;
        }
        if *i == start {
            // `*` or the end of the path.
            out.push((path, None));
            return;
        }
        let segment: String = s[start..*i].iter().collect();
        if segment != "self" || path.is_empty() {
            path.push(segment);
        }
        if s.get(*i) == Some(&':') && s.get(*i + 1) == Some(&':') {
            *i += 2;
            continue;
        }
        // `as name`?
        let mut j = *i;
        skip_ws(&mut j);
        let mut alias = None;
        if s.get(j) == Some(&'a') && s.get(j + 1) == Some(&'s') && s.get(j + 2).is_some_and(|c| c.is_whitespace()) {
            j += 2;
            skip_ws(&mut j);
            let st = j;
            while j < s.len() && is_ident(s[j]) {
                j += 1;
            }
            alias = Some(s[st..j].iter().collect());
            *i = j;
        }
        out.push((path, alias));
        return;
    }
}

/// Every `crate::`, `super::` and `self::` path in `code`, absolute from the
/// crate root, for the file of module `module`. A file `a/b.rs` is module
/// `a::b` as `a/b/mod.rs` would be: its `self` is `a::b`, its `super` `a`.
fn referenced_paths(code: &str, module: &[String]) -> Vec<ModPath> {
    let s: Vec<char> = code.chars().collect();
    let mut raw = Vec::new();
    let mut i = 0;
    while i < s.len() {
        let at_word = i == 0 || !(is_ident(s[i - 1]) || s[i - 1] == ':');
        let rest: String = s[i..(i + 7).min(s.len())].iter().collect();
        if at_word && (rest.starts_with("crate::") || rest.starts_with("super::") || rest.starts_with("self::")) {
            let mut j = i;
            parse_tree(&s, &mut j, &[], &mut raw);
            i = j.max(i + 1);
        } else {
            i += 1;
        }
    }
    raw.into_iter()
        .filter_map(|(p, _)| {
            let mut abs: ModPath = module.to_vec();
            let mut segs = p.into_iter().peekable();
            match segs.peek().map(String::as_str) {
                Some("crate") => {
                    abs.clear();
                    segs.next();
                }
                Some("self") => {
                    segs.next();
                }
                Some("super") => {}
                _ => return None,
            }
            for seg in segs {
                if seg == "super" {
                    abs.pop()?;
                } else {
                    abs.push(seg);
                }
            }
            Some(abs)
        })
        .collect()
}

/// `mod.rs`-style re-exports: for a module, each name it `pub use`s from a
/// child, and the child's path (so `super::ImageView` reaches `view.rs`).
fn reexports(files: &BTreeMap<ModPath, (PathBuf, String)>) -> BTreeMap<ModPath, BTreeMap<String, ModPath>> {
    let mut map: BTreeMap<ModPath, BTreeMap<String, ModPath>> = BTreeMap::new();
    for (module, (_, code)) in files {
        // Every `pub use` (any visibility), wherever it stands.
        let starts = code.match_indices("pub").filter(|&(i, _)| i == 0 || !is_ident(code[..i].chars().last().unwrap()));
        for (i, _) in starts {
            let rest = code[i + 3..].trim_start();
            let rest = match rest.strip_prefix('(') {
                Some(r) => r.split_once(')').map_or("", |(_, after)| after).trim_start(),
                None => rest,
            };
            let Some(body) = rest.strip_prefix("use ") else { continue };
            let body = body.split(';').next().unwrap_or_default();
            let s: Vec<char> = body.chars().collect();
            let mut leaves = Vec::new();
            parse_tree(&s, &mut 0, &[], &mut leaves);
            for (leaf, alias) in leaves {
                let Some(name) = alias.or_else(|| leaf.last().cloned()) else { continue };
                let mut abs = module.clone();
                let mut segs = leaf.into_iter().peekable();
                match segs.peek().map(String::as_str) {
                    Some("crate") => {
                        abs.clear();
                        segs.next();
                    }
                    Some("self") => {
                        segs.next();
                    }
                    _ => {}
                }
                let mut ok = true;
                for seg in segs {
                    if seg == "super" {
                        ok &= abs.pop().is_some();
                    } else {
                        abs.push(seg);
                    }
                }
                if ok {
                    map.entry(module.clone()).or_default().insert(name, abs);
                }
            }
        }
    }
    map
}

/// The file module that `path` names: its longest prefix that is a file,
/// followed through re-exports.
fn resolve(
    path: &[String],
    files: &BTreeMap<ModPath, (PathBuf, String)>,
    reexp: &BTreeMap<ModPath, BTreeMap<String, ModPath>>,
) -> Option<ModPath> {
    let mut path = path.to_vec();
    for _ in 0..8 {
        let k = (0..=path.len()).rev().find(|&k| files.contains_key(&path[..k]))?;
        let module = path[..k].to_vec();
        let next = path.get(k).and_then(|name| reexp.get(&module)?.get(name));
        match next {
            Some(target) if target.len() > module.len() && target.starts_with(&module) => {
                let mut p = target.clone();
                p.extend(path[k + 1..].iter().cloned());
                path = p;
            }
            _ => return Some(module),
        }
    }
    None
}

/// For every parent module, the graph between its children: child → the
/// children it names (through any of their descendants).
fn sibling_graphs(src: &Path) -> BTreeMap<ModPath, BTreeMap<String, BTreeSet<String>>> {
    let files = library_files(src);
    let reexp = reexports(&files);
    let mut graphs: BTreeMap<ModPath, BTreeMap<String, BTreeSet<String>>> = BTreeMap::new();
    for (module, (_, code)) in &files {
        for target in referenced_paths(code, module) {
            let Some(target) = resolve(&target, &files, &reexp) else { continue };
            let common = module.iter().zip(&target).take_while(|(a, b)| a == b).count();
            // A module using its parent (or a parent its child) is no circle.
            if common == module.len() || common == target.len() {
                continue;
            }
            graphs
                .entry(module[..common].to_vec())
                .or_default()
                .entry(module[common].clone())
                .or_default()
                .insert(target[common].clone());
        }
    }
    graphs
}

/// A cycle through `node`, if the depth-first search from it finds one.
fn cycle_from(
    node: &str,
    graph: &BTreeMap<String, BTreeSet<String>>,
    path: &mut Vec<String>,
    done: &mut BTreeSet<String>,
) -> Option<Vec<String>> {
    if let Some(k) = path.iter().position(|n| n == node) {
        return Some(path[k..].iter().cloned().chain([node.to_string()]).collect());
    }
    if done.contains(node) {
        return None;
    }
    path.push(node.to_string());
    for next in graph.get(node).into_iter().flatten() {
        if let Some(c) = cycle_from(next, graph, path, done) {
            return Some(c);
        }
    }
    path.pop();
    done.insert(node.to_string());
    None
}

/// The first circle among the children of any module, as `parent: a → b → a`.
fn first_circle(src: &Path) -> Option<String> {
    for (parent, graph) in sibling_graphs(src) {
        let mut done = BTreeSet::new();
        for node in graph.keys() {
            if let Some(c) = cycle_from(node, &graph, &mut Vec::new(), &mut done) {
                let at = if parent.is_empty() { "crate".to_string() } else { parent.join("::") };
                return Some(format!("{at}: {}", c.join(" → ")));
            }
        }
    }
    None
}

fn src_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

#[test]
fn modules_import_one_way_at_every_level() {
    let graphs = sibling_graphs(&src_dir());
    // The scan must see the pipeline and a folder's files, or it proves nothing.
    let top = &graphs[&Vec::new()];
    assert!(top["env"].contains("sim") && top["render"].contains("scene"), "{top:?}");
    let perception = &graphs[&vec!["perception".to_string()]];
    assert!(perception["segment"].contains("colour") && perception["segment"].contains("view"), "{perception:?}");
    if let Some(c) = first_circle(&src_dir()) {
        panic!("import circle in {c}");
    }
}

/// A copy of `src/` with each `(file, line)` of `extra` added to the file's
/// code, for checking that the scan sees a circle made on purpose.
fn src_with(extra: &[(&str, &str)]) -> tempfile::TempDir {
    fn copy(from: &Path, to: &Path) {
        std::fs::create_dir_all(to).unwrap();
        for entry in std::fs::read_dir(from).unwrap() {
            let p = entry.unwrap().path();
            let q = to.join(p.file_name().unwrap());
            if p.is_dir() {
                copy(&p, &q);
            } else {
                std::fs::copy(&p, &q).unwrap();
            }
        }
    }
    let dir = tempfile::tempdir().unwrap();
    copy(&src_dir(), dir.path());
    for (rel, line) in extra {
        let file = dir.path().join(rel);
        let text = std::fs::read_to_string(&file).unwrap();
        // Before any unit tests, which the scan skips.
        let (code, tests) = text.split_once("#[cfg(test)]").unwrap_or((&text, ""));
        let sep = if tests.is_empty() { "" } else { "#[cfg(test)]" };
        std::fs::write(&file, format!("{code}\n{line}\n{sep}{tests}")).unwrap();
    }
    dir
}

#[test]
fn a_circle_inside_a_folder_is_found_however_it_is_written() {
    // The perception folder's leaves name nothing of segment.rs; each of
    // these makes one do so, closing a circle with segment's own imports.
    let cases: [&[(&str, &str)]; 5] = [
        &[("perception/extent.rs", "use super::segment::Segmenter;")],
        &[("perception/features.rs", "fn f(_: &crate::perception::segment::Segmenter) {}")],
        // Through the folder's re-export of `Segmenter` in `mod.rs`.
        &[("perception/colour.rs", "fn f(_: &super::Segmenter) {}")],
        &[("perception/features.rs", "use super::{ImageView, segment::{self, Segmenter as S}};")],
        // A re-export written with `use self::`, under another name.
        &[
            ("perception/mod.rs", "pub(crate) use self::segment::Segmenter as Labeller;"),
            ("perception/runs.rs", "fn f(_: &super::Labeller) {}"),
        ],
    ];
    for extra in cases {
        let dir = src_with(extra);
        let found = first_circle(dir.path());
        assert!(
            found.as_deref().is_some_and(|c| c.starts_with("perception:") && c.contains("segment")),
            "{extra:?}: {found:?}"
        );
    }
    // Comments, strings and a module naming its own parent close no circle.
    let dir = src_with(&[
        ("perception/runs.rs", "// use super::segment::Segmenter;\nconst S: &str = \"super::segment\";"),
        ("oracle/rows/spans.rs", "use crate::oracle::rows::RowFrame as _;"),
    ]);
    assert_eq!(first_circle(dir.path()), None);
    // And between top-level modules.
    let dir = src_with(&[("sim/mod.rs", "use crate::env::VecEnv;")]);
    let found = first_circle(dir.path());
    assert!(found.as_deref().is_some_and(|c| c.starts_with("crate:") && c.contains("env")), "{found:?}");
}

/// Files split by concern: none of `src/` grows past this many lines, so
/// that each file can be read whole.
const MAX_LINES: usize = 700;

#[test]
fn no_source_file_is_over_the_limit() {
    let src = src_dir();
    let (mut stack, mut seen) = (vec![src], 0);
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                seen += 1;
                let n = std::fs::read_to_string(&path).unwrap().lines().count();
                assert!(n <= MAX_LINES, "{} has {n} lines (limit {MAX_LINES})", path.display());
            }
        }
    }
    assert!(seen > 20, "only {seen} source files found");
}
