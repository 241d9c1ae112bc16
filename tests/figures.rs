//! The results tables are not stale: each table of README.md and docs/*.md
//! (between `<!-- table: NAME -->` and `<!-- /table: NAME -->`) has an entry
//! in docs/figures.toml naming the commit its caption names, a watched set of
//! paths and the digest of that set when the table was measured. A table
//! fails when the digest of its watched set today is neither that digest nor
//! one of its `[[table.unaffected]]` digests (docs/reproducing.md).
//!
//! No training, no rendering and no git: the digest is computed from the
//! files on disk. `OMNIKEEPER_FIGURES_DIGEST=1 cargo test --test figures --
//! --nocapture` prints every table's and every set's digest today;
//! `OMNIKEEPER_FIGURES_ROOT=DIR` checks (or prints) the tree at DIR instead of
//! this checkout (a worktree of another commit, a copy with an edit).

use std::collections::{BTreeMap, BTreeSet};
use std::fs;
use std::path::{Path, PathBuf};

use serde::Deserialize;

const FIGURES: &str = "docs/figures.toml";

fn root() -> PathBuf {
    match std::env::var_os("OMNIKEEPER_FIGURES_ROOT") {
        Some(r) if !r.is_empty() => PathBuf::from(r),
        _ => PathBuf::from(env!("CARGO_MANIFEST_DIR")),
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Figures {
    sets: BTreeMap<String, Vec<String>>,
    #[serde(default)]
    table: Vec<Table>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Table {
    name: String,
    files: Vec<String>,
    source: Option<String>,
    commit: Option<String>,
    watch: Option<String>,
    digest: Option<String>,
    #[serde(default)]
    unaffected: Vec<Unaffected>,
    /// Why the table is not checked against the code (a speed table: a
    /// measurement of a machine, not a result of the images or learning).
    untracked: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Unaffected {
    digest: String,
    why: String,
}

fn load(root: &Path) -> Figures {
    let path = root.join(FIGURES);
    let text = fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    toml::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

// ---------------------------------------------------------------------------
// The digest

const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;
const FNV_PRIME: u64 = 0x0000_0100_0000_01b3;

fn fnv1a(mut h: u64, bytes: &[u8]) -> u64 {
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(FNV_PRIME);
    }
    h
}

/// A path component that names a hidden file or folder (`.git`, an editor's
/// swap file): left out of every watched set.
fn hidden(rel: &str) -> bool {
    rel.split('/').any(|c| c.starts_with('.'))
}

/// The files of the watched `paths` under `root`, as paths relative to it
/// with `/`; a folder contributes every file below it, a missing path nothing.
fn watched_files(root: &Path, paths: &[String]) -> BTreeSet<String> {
    fn walk(root: &Path, dir: &Path, out: &mut BTreeSet<String>) {
        let Ok(entries) = fs::read_dir(dir) else { return };
        for e in entries.flatten() {
            let p = e.path();
            let name = e.file_name();
            if name.to_string_lossy().starts_with('.') {
                continue;
            }
            if p.is_dir() {
                walk(root, &p, out);
            } else if p.is_file() {
                out.insert(relative(root, &p));
            }
        }
    }
    let mut out = BTreeSet::new();
    for p in paths {
        let rel = p.trim_end_matches('/');
        let full = root.join(rel);
        if full.is_file() {
            if !hidden(rel) {
                out.insert(rel.to_string());
            }
        } else if full.is_dir() {
            walk(root, &full, &mut out);
        }
    }
    out
}

fn relative(root: &Path, p: &Path) -> String {
    let rel = p.strip_prefix(root).expect("below the root");
    rel.components().map(|c| c.as_os_str().to_string_lossy().into_owned()).collect::<Vec<_>>().join("/")
}

/// FNV-1a 64 over the files in sorted order of their relative path, each
/// contributing its path bytes, a 0 byte, its content bytes, a 0 byte; 16
/// hex digits.
fn digest(root: &Path, paths: &[String]) -> String {
    let mut h = FNV_OFFSET;
    for rel in watched_files(root, paths) {
        let bytes = fs::read(root.join(&rel)).unwrap_or_else(|e| panic!("{rel}: {e}"));
        h = fnv1a(h, rel.as_bytes());
        h = fnv1a(h, &[0]);
        h = fnv1a(h, &bytes);
        h = fnv1a(h, &[0]);
    }
    format!("{h:016x}")
}

// ---------------------------------------------------------------------------
// The pages

/// README.md and docs/*.md, relative to the root.
fn pages(root: &Path) -> Vec<String> {
    let mut out = vec!["README.md".to_string()];
    let mut docs: Vec<String> = fs::read_dir(root.join("docs"))
        .expect("docs/ exists")
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".md"))
        .map(|n| format!("docs/{n}"))
        .collect();
    docs.sort();
    out.extend(docs);
    out
}

/// One table found in a page: its name and the lines between its markers.
#[derive(Debug)]
struct Found {
    name: String,
    line: usize,
    body: Vec<String>,
}

/// The tables of a Markdown text: markers are whole lines outside fenced
/// code. Also what is wrong with the markers (an opening without its close,
/// a close without its opening, a table opened inside another, a name twice).
fn tables_in(text: &str) -> (Vec<Found>, Vec<String>) {
    let (mut found, mut errors) = (Vec::new(), Vec::new());
    let mut open: Option<Found> = None;
    let mut fence = false;
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.starts_with("```") {
            fence = !fence;
        }
        let marker = (!fence).then(|| t.strip_prefix("<!-- ").and_then(|r| r.strip_suffix(" -->"))).flatten();
        if let Some(name) = marker.and_then(|m| m.strip_prefix("table: ")) {
            if let Some(o) = open.take() {
                errors.push(format!("line {}: table {name} opens inside table {} (line {})", i + 1, o.name, o.line));
            }
            if found.iter().any(|f: &Found| f.name == name) {
                errors.push(format!("line {}: a second table {name}", i + 1));
            }
            open = Some(Found { name: name.to_string(), line: i + 1, body: Vec::new() });
        } else if let Some(name) = marker.and_then(|m| m.strip_prefix("/table: ")) {
            match open.take() {
                Some(o) if o.name == name => found.push(o),
                Some(o) => {
                    errors.push(format!("line {}: /table {name} closes table {} (line {})", i + 1, o.name, o.line))
                }
                None => errors.push(format!("line {}: /table {name} without its opening", i + 1)),
            }
        } else if let Some(o) = open.as_mut() {
            o.body.push(line.to_string());
        }
    }
    if let Some(o) = open {
        errors.push(format!("line {}: table {} is never closed", o.line, o.name));
    }
    (found, errors)
}

/// The commit a table's caption (its first paragraph) names: `Measured on
/// commit X` or, for `commits A to B`, B. `None` when it names none.
fn caption_commit(body: &[String]) -> Option<String> {
    let para: Vec<&str> =
        body.iter().map(|l| l.trim()).skip_while(|l| l.is_empty()).take_while(|l| !l.is_empty()).collect();
    let para = para.join(" ");
    let rest = para.split_once("Measured on commit")?.1;
    let rest = rest.strip_prefix('s').unwrap_or(rest);
    let hash = |s: &str| -> Option<String> {
        let end = s.find(|c: char| !(c.is_ascii_hexdigit() || c == '-' || c.is_ascii_alphabetic())).unwrap_or(s.len());
        let w = &s[..end];
        let hex = w.strip_suffix("-dirty").unwrap_or(w);
        (hex.len() >= 7 && hex.chars().all(|c| c.is_ascii_digit() || ('a'..='f').contains(&c))).then(|| w.to_string())
    };
    let rest = rest.trim_start();
    let first = hash(rest)?;
    let after = rest[first.len()..].trim_start();
    Some(after.strip_prefix("to ").and_then(|r| hash(r.trim_start())).unwrap_or(first))
}

/// Two spellings of one commit: equal, or one the other's abbreviation
/// (`-dirty` must agree).
fn same_commit(a: &str, b: &str) -> bool {
    fn split(s: &str) -> (&str, bool) {
        s.strip_suffix("-dirty").map_or((s, false), |h| (h, true))
    }
    let ((a, da), (b, db)) = (split(a), split(b));
    da == db && a.len().min(b.len()) >= 7 && (a.starts_with(b) || b.starts_with(a))
}

// ---------------------------------------------------------------------------
// The checks, as functions of a tree so that the tests below can run them on
// a copy.

/// What is wrong with the entries and the pages, apart from staleness.
fn structure_errors(root: &Path, figures: &Figures) -> Vec<String> {
    let mut errors = Vec::new();
    let by_name: BTreeMap<&str, &Table> = figures.table.iter().map(|t| (t.name.as_str(), t)).collect();
    if by_name.len() != figures.table.len() {
        errors.push(format!("{FIGURES}: a table name appears twice"));
    }
    // The sets: each names existing paths only loosely (a missing path is
    // allowed), but every set must have files, and the oracle set is the
    // image set less the rendering, the speed set the image set plus the bench.
    for (name, paths) in &figures.sets {
        if watched_files(root, paths).is_empty() {
            errors.push(format!("{FIGURES}: watched set {name} holds no file"));
        }
    }
    let set = |n: &str| figures.sets.get(n).map(|v| v.iter().map(|p| p.trim_end_matches('/')).collect::<BTreeSet<_>>());
    if let (Some(image), Some(oracle)) = (set("image"), set("oracle"))
        && let Some(p) = oracle.difference(&image).next()
    {
        errors.push(format!("{FIGURES}: set oracle watches {p}, which set image does not"));
    }
    if let (Some(image), Some(speed)) = (set("image"), set("speed"))
        && let Some(p) = image.difference(&speed).next()
    {
        errors.push(format!("{FIGURES}: set speed lacks {p} of set image"));
    }
    // The entries.
    for t in &figures.table {
        let at = format!("{FIGURES}: table {}", t.name);
        match &t.source {
            Some(s) => {
                if t.commit.is_some() || t.watch.is_some() || t.digest.is_some() || !t.unaffected.is_empty() {
                    errors.push(format!("{at}: a view of {s} has no commit, watch, digest or unaffected of its own"));
                }
                match by_name.get(s.as_str()) {
                    None => errors.push(format!("{at}: its source {s} has no entry")),
                    Some(src) if src.source.is_some() => errors.push(format!("{at}: its source {s} is itself a view")),
                    Some(_) => {}
                }
            }
            None if t.untracked.is_some() => {
                let why = t.untracked.as_deref().unwrap_or_default();
                if t.watch.is_some() || t.digest.is_some() || !t.unaffected.is_empty() {
                    errors.push(format!("{at}: an untracked table has no watch, digest or unaffected"));
                }
                if t.commit.is_none() {
                    errors.push(format!("{at}: an untracked table names the commit it was measured on"));
                }
                if why.split_whitespace().count() < 3 {
                    errors.push(format!("{at}: `untracked` needs a reason"));
                }
            }
            None => {
                match t.watch.as_deref() {
                    None => errors.push(format!("{at}: no watch (the name of its watched set)")),
                    Some(w) if !figures.sets.contains_key(w) => errors.push(format!("{at}: no watched set {w}")),
                    Some(_) => {}
                }
                if t.commit.is_some() != t.digest.is_some() {
                    errors
                        .push(format!("{at}: commit and digest go together (both, or neither before it is measured)"));
                }
                let digests = t.digest.iter().chain(t.unaffected.iter().map(|u| &u.digest));
                for d in digests {
                    if d.len() != 16 || !d.chars().all(|c| c.is_ascii_digit() || ('a'..='f').contains(&c)) {
                        errors.push(format!("{at}: digest {d:?} is not 16 lower-case hex digits"));
                    }
                }
                for u in &t.unaffected {
                    if u.why.split_whitespace().count() < 3 || u.why.trim_start().starts_with('(') {
                        errors.push(format!("{at}: unaffected {} needs a reason in `why`", u.digest));
                    }
                }
            }
        }
        if t.files.is_empty() {
            errors.push(format!("{at}: no files"));
        }
    }
    // The pages against the entries.
    let mut seen: BTreeSet<(String, String)> = BTreeSet::new();
    for page in pages(root) {
        let text = fs::read_to_string(root.join(&page)).unwrap_or_else(|e| panic!("{page}: {e}"));
        let (found, marker_errors) = tables_in(&text);
        errors.extend(marker_errors.into_iter().map(|e| format!("{page}: {e}")));
        for f in found {
            let at = format!("{page}:{}: table {}", f.line, f.name);
            seen.insert((f.name.clone(), page.clone()));
            let Some(t) = by_name.get(f.name.as_str()) else {
                errors.push(format!("{at} has no entry in {FIGURES}"));
                continue;
            };
            if !t.files.contains(&page) {
                errors.push(format!("{at}: its entry in {FIGURES} does not list {page} in files"));
            }
            let measured =
                t.source.as_deref().and_then(|s| by_name.get(s)).map_or(t.commit.as_deref(), |s| s.commit.as_deref());
            match (caption_commit(&f.body), measured) {
                (Some(c), Some(m)) if !same_commit(&c, m) => {
                    errors.push(format!("{at}: its caption names commit {c}, its entry in {FIGURES} {m}"))
                }
                (Some(c), None) => errors.push(format!("{at}: its caption names commit {c}, its entry none")),
                (None, Some(m)) => errors.push(format!("{at}: its caption names no commit, its entry {m}")),
                _ => {}
            }
        }
    }
    for t in &figures.table {
        for f in &t.files {
            if !seen.contains(&(t.name.clone(), f.clone())) {
                errors.push(format!("{FIGURES}: table {} is not in {f}", t.name));
            }
        }
    }
    errors
}

/// One message per table whose watched set changed since it was measured.
fn stale_tables(root: &Path, figures: &Figures) -> Vec<String> {
    let mut out = Vec::new();
    for t in figures.table.iter().filter(|t| t.source.is_none() && t.untracked.is_none()) {
        let Some(paths) = t.watch.as_deref().and_then(|w| figures.sets.get(w)) else { continue };
        let now = digest(root, paths);
        let files = t.files.join(" and ");
        let views: Vec<String> = figures
            .table
            .iter()
            .filter(|v| v.source.as_deref() == Some(&t.name))
            .map(|v| format!("{} in {}", v.name, v.files.join(" and ")))
            .collect();
        let views = if views.is_empty() { String::new() } else { format!(" (and its view {})", views.join(", ")) };
        match (&t.commit, &t.digest) {
            (Some(commit), Some(d)) => {
                if d == &now || t.unaffected.iter().any(|u| u.digest == now) {
                    continue;
                }
                out.push(format!(
                    "table {} in {files}{views}, measured on commit {commit}, is stale: its watched set `{}` has \
                     digest {now} now, {d} then. Either regenerate it with `scripts/reproduce {}`, or, if the code \
                     change cannot alter it, add to its entry in {FIGURES}\n    [[table.unaffected]]\n    digest = \
                     \"{now}\"\n    why = \"(the reason, e.g. refactor; compare/render/dataset outputs checked \
                     byte-identical)\"",
                    t.name,
                    t.watch.as_deref().unwrap_or(""),
                    t.name
                ));
            }
            _ => out.push(format!(
                "table {} in {files}{views} has never been measured (its watched set `{}` has digest {now}): \
                 measure it with `scripts/reproduce {}`",
                t.name,
                t.watch.as_deref().unwrap_or(""),
                t.name
            )),
        }
    }
    out
}

// ---------------------------------------------------------------------------
// The tests

#[test]
fn every_table_has_an_entry_naming_its_caption_commit() {
    let root = root();
    let errors = structure_errors(&root, &load(&root));
    assert!(errors.is_empty(), "{}", errors.join("\n"));
}

#[test]
fn no_table_is_stale() {
    let root = root();
    let stale = stale_tables(&root, &load(&root));
    assert!(stale.is_empty(), "{} stale table(s):\n\n{}", stale.len(), stale.join("\n\n"));
}

/// `OMNIKEEPER_FIGURES_DIGEST=1 cargo test --test figures -- --nocapture`:
/// each table's watched set and its digest today (`TABLE SET DIGEST`), then
/// each set's (`set SET DIGEST`).
#[test]
fn print_digests_when_asked() {
    if std::env::var_os("OMNIKEEPER_FIGURES_DIGEST").is_none_or(|v| v.is_empty() || v == "0") {
        return;
    }
    let root = root();
    let figures = load(&root);
    let sets: BTreeMap<&String, String> = figures.sets.iter().map(|(n, p)| (n, digest(&root, p))).collect();
    let mut out = String::new();
    for t in figures.table.iter().filter(|t| t.source.is_none()) {
        if let Some(w) = &t.watch {
            out += &format!("{} {w} {}\n", t.name, sets.get(w).map_or("-", |d| d.as_str()));
        }
    }
    for (n, d) in &sets {
        out += &format!("set {n} {d}\n");
    }
    println!("{out}");
}

#[test]
fn the_digest_is_fnv1a_over_paths_and_contents() {
    // FNV-1a 64 reference values.
    assert_eq!(fnv1a(FNV_OFFSET, b""), 0xcbf2_9ce4_8422_2325);
    assert_eq!(fnv1a(FNV_OFFSET, b"a"), 0xaf63_dc4c_8601_ec8c);
    assert_eq!(fnv1a(FNV_OFFSET, b"foobar"), 0x8594_4171_f739_67e8);

    let dir = tempfile::tempdir().unwrap();
    let r = dir.path();
    fs::create_dir_all(r.join("shaders/sub")).unwrap();
    fs::write(r.join("shaders/omni.wgsl"), "fn main() {}\n").unwrap();
    fs::write(r.join("shaders/sub/b.wgsl"), "x").unwrap();
    fs::write(r.join("shaders/.omni.wgsl.swp"), "editor").unwrap();
    fs::write(r.join("one.rs"), "1").unwrap();
    let set = vec!["shaders/".to_string(), "one.rs".to_string(), "missing/".to_string(), "gone.rs".to_string()];
    assert_eq!(
        watched_files(r, &set).into_iter().collect::<Vec<_>>(),
        ["one.rs", "shaders/omni.wgsl", "shaders/sub/b.wgsl"]
    );
    // By hand: sorted paths, each path, 0, contents, 0.
    let mut h = FNV_OFFSET;
    for (p, c) in [("one.rs", "1"), ("shaders/omni.wgsl", "fn main() {}\n"), ("shaders/sub/b.wgsl", "x")] {
        for part in [p.as_bytes(), &[0], c.as_bytes(), &[0]] {
            h = fnv1a(h, part);
        }
    }
    let d = digest(r, &set);
    assert_eq!(d, format!("{h:016x}"));
    // One byte changed, a file renamed, a file added: each changes it.
    fs::write(r.join("shaders/omni.wgsl"), "fn main() {}\t").unwrap();
    let d1 = digest(r, &set);
    assert_ne!(d1, d);
    fs::rename(r.join("shaders/sub/b.wgsl"), r.join("shaders/sub/c.wgsl")).unwrap();
    let d2 = digest(r, &set);
    assert_ne!(d2, d1);
    fs::write(r.join("gone.rs"), "").unwrap();
    assert_ne!(digest(r, &set), d2);
    // The editor's file does not count, nor does the order of the set's paths.
    fs::write(r.join("shaders/.omni.wgsl.swp"), "changed").unwrap();
    let mut reversed = set.clone();
    reversed.reverse();
    assert_eq!(digest(r, &reversed), digest(r, &set));
}

#[test]
fn captions_and_markers_are_read() {
    let lines = |s: &str| s.lines().map(str::to_string).collect::<Vec<_>>();
    assert_eq!(caption_commit(&lines("*Measured on commit 140a029 (image mode).*")), Some("140a029".into()));
    assert_eq!(caption_commit(&lines("\n*Measured on\ncommit 4920c52, 2 cores.*\n\n| a |")), Some("4920c52".into()));
    assert_eq!(caption_commit(&lines("*Measured on commits c4815d5 to 140a029 (x).*")), Some("140a029".into()));
    assert_eq!(
        caption_commit(&lines("*Measured on commit abcdef0-dirty with `bench`.*")),
        Some("abcdef0-dirty".into())
    );
    assert_eq!(caption_commit(&lines("*To be measured.*")), None);
    assert_eq!(caption_commit(&lines("*To be measured.*\n\nMeasured on commit 1234567")), None);
    assert!(same_commit("140a029", "140a029aa01d8ce5d508e1dc01b9f84d97f14caf"));
    assert!(!same_commit("140a029", "140a029-dirty"));
    assert!(!same_commit("140a029", "140a02a"));

    let text = "# T\n<!-- table: a -->\n*Measured on commit 1234567.*\n<!-- /table: a -->\n```\n<!-- table: b -->\n```\n\
                <!-- table: c -->\n<!-- table: d -->\n<!-- /table: d -->\n`<!-- table: e -->` in a sentence\n";
    let (found, errors) = tables_in(text);
    assert_eq!(found.iter().map(|f| f.name.as_str()).collect::<Vec<_>>(), ["a", "d"]);
    assert_eq!(found[0].body, ["*Measured on commit 1234567.*"]);
    assert_eq!(errors.len(), 1, "{errors:?}");
    assert!(errors[0].contains("table d opens inside table c"), "{errors:?}");
}

/// A small tree with one page, its figures file and a watched shader: the
/// checks pass on it, fail on a one-byte edit, pass again with an
/// `unaffected` note, and catch an unlisted table and a wrong caption.
#[test]
fn the_check_fails_on_an_edit_and_passes_with_a_note() {
    let dir = tempfile::tempdir().unwrap();
    let r = dir.path();
    fs::create_dir_all(r.join("docs")).unwrap();
    fs::create_dir_all(r.join("shaders")).unwrap();
    fs::write(r.join("shaders/omni.wgsl"), "fn main() {}\n").unwrap();
    let page = |commit: &str| {
        format!(
            "# R\n<!-- table: t -->\n*Measured on commit {commit}.*\n\n| a |\n|---|\n<!-- /table: t -->\n\
             <!-- table: v -->\n*Measured on commit {commit}.*\n<!-- /table: v -->\n"
        )
    };
    fs::write(r.join("README.md"), page("1234567")).unwrap();
    let d = digest(r, &["shaders/".to_string()]);
    let toml = |extra: &str| {
        format!(
            "[sets]\nimage = [\"shaders/\"]\n\n[[table]]\nname = \"t\"\nfiles = [\"README.md\"]\ncommit = \"1234567\"\n\
             watch = \"image\"\ndigest = \"{d}\"\n{extra}\n[[table]]\nname = \"v\"\nfiles = [\"README.md\"]\nsource = \"t\"\n"
        )
    };
    fs::write(r.join(FIGURES), toml("")).unwrap();
    let check = || {
        let f = load(r);
        (structure_errors(r, &f), stale_tables(r, &f))
    };
    assert_eq!(check(), (vec![], vec![]));

    // One byte of the shader.
    fs::write(r.join("shaders/omni.wgsl"), "fn main() {}\t").unwrap();
    let now = digest(r, &["shaders/".to_string()]);
    let (errors, stale) = check();
    assert!(errors.is_empty(), "{errors:?}");
    assert_eq!(stale.len(), 1, "{stale:?}");
    for part in
        ["table t in README.md", "view v", "commit 1234567", &now, "scripts/reproduce t", "[[table.unaffected]]"]
    {
        assert!(stale[0].contains(part), "{part:?} not in {}", stale[0]);
    }
    let note =
        format!("\n[[table.unaffected]]\ndigest = \"{now}\"\nwhy = \"whitespace only; frames byte-identical\"\n");
    fs::write(r.join(FIGURES), toml(&note)).unwrap();
    assert_eq!(check(), (vec![], vec![]));

    // A caption naming another commit, a table without an entry, an entry
    // naming a table no page holds.
    fs::write(r.join("README.md"), page("7654321") + "<!-- table: w -->\n<!-- /table: w -->\n").unwrap();
    let (errors, _) = check();
    assert_eq!(errors.len(), 3, "{errors:?}");
    assert!(errors.iter().any(|e| e.contains("table t: its caption names commit 7654321")), "{errors:?}");
    assert!(errors.iter().any(|e| e.contains("table v: its caption names commit 7654321")), "{errors:?}");
    assert!(errors.iter().any(|e| e.contains("table w has no entry")), "{errors:?}");
    fs::write(r.join("README.md"), "# R\n").unwrap();
    let (errors, _) = check();
    assert!(errors.iter().any(|e| e.contains("table t is not in README.md")), "{errors:?}");
}
