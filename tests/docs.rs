//! The documentation holds together: every relative link and image in
//! README.md and docs/*.md resolves to an existing file (and a `#anchor` to a
//! heading of the target page), and every section of docs/design.md that the
//! repository cites (`docs/design.md §N`, `§N.M`, ranges `§N–§M`) exists as a
//! heading there. Within docs/design.md, a bare `§N` also names one of its
//! headings. Plain std: the checks are string scans.

use std::collections::BTreeSet;
use std::fs;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `text` with fenced code blocks blanked (lines kept, so line numbers hold).
fn without_fences(text: &str) -> Vec<String> {
    let mut in_fence = false;
    text.lines()
        .map(|line| {
            if line.trim_start().starts_with("```") {
                in_fence = !in_fence;
                return String::new();
            }
            if in_fence { String::new() } else { line.to_string() }
        })
        .collect()
}

/// `line` with its inline code spans (`` `…` ``) removed.
fn without_code_spans(line: &str) -> String {
    let mut out = String::new();
    let mut in_code = false;
    for ch in line.chars() {
        if ch == '`' {
            in_code = !in_code;
        } else if !in_code {
            out.push(ch);
        }
    }
    out
}

/// The targets of the inline links and images `[text](target "title")` of a
/// Markdown text, with their line numbers (1-based), outside code.
fn link_targets(text: &str) -> Vec<(usize, String)> {
    let mut out = Vec::new();
    for (i, line) in without_fences(text).iter().enumerate() {
        let line = without_code_spans(line);
        let mut rest = line.as_str();
        while let Some(k) = rest.find("](") {
            let after = &rest[k + 2..];
            let Some(end) = after.find(')') else { break };
            let target = after[..end].trim().trim_start_matches('<').trim_end_matches('>');
            let target = target.split_whitespace().next().unwrap_or("");
            out.push((i + 1, target.to_string()));
            rest = &after[end..];
        }
    }
    out
}

/// GitHub's anchor of a heading's text: lower case, letters, digits, `_`
/// and `-` kept, spaces to `-`, everything else dropped.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .chars()
        .filter_map(|c| match c {
            ' ' => Some('-'),
            '-' | '_' => Some(c),
            c if c.is_alphanumeric() => Some(c),
            _ => None,
        })
        .flat_map(char::to_lowercase)
        .collect()
}

/// The headings' texts of a Markdown text (ATX headings outside code).
fn headings(text: &str) -> Vec<String> {
    without_fences(text)
        .iter()
        .filter_map(|l| {
            let t = l.trim_start();
            let hashes = t.chars().take_while(|&c| c == '#').count();
            (1..=6).contains(&hashes).then(|| t[hashes..].trim()).filter(|h| !h.is_empty()).map(str::to_string)
        })
        .collect()
}

/// The anchors of a Markdown text, duplicates numbered as GitHub does
/// (`name`, `name-1`, `name-2`, …).
fn anchors(text: &str) -> BTreeSet<String> {
    let mut seen = BTreeSet::new();
    for h in headings(text) {
        let base = slug(&h);
        let mut a = base.clone();
        let mut n = 0;
        while seen.contains(&a) {
            n += 1;
            a = format!("{base}-{n}");
        }
        seen.insert(a);
    }
    seen
}

/// What is wrong with the links of the Markdown file `file` (its text
/// `text`): one line per broken link. `read` gives the text of another
/// page for its anchors.
fn broken_links(file: &Path, text: &str, read: &dyn Fn(&Path) -> Option<String>) -> Vec<String> {
    let mut errors = Vec::new();
    let dir = file.parent().unwrap_or(Path::new(""));
    for (line, target) in link_targets(text) {
        let at = format!("{}:{line}: `{target}`", file.display());
        if target.is_empty() {
            errors.push(format!("{at}: empty link"));
            continue;
        }
        if target.contains("://") || target.starts_with("mailto:") {
            continue;
        }
        let (path, anchor) = match target.split_once('#') {
            Some((p, a)) => (p, Some(a)),
            None => (target.as_str(), None),
        };
        let page = if path.is_empty() { file.to_path_buf() } else { dir.join(path) };
        if !path.is_empty() && !page.exists() {
            errors.push(format!("{at}: no file {}", page.display()));
            continue;
        }
        if let Some(anchor) = anchor {
            let body = if path.is_empty() { Some(text.to_string()) } else { read(&page) };
            match body {
                Some(body) if anchors(&body).contains(anchor) => {}
                Some(_) => errors.push(format!("{at}: no heading #{anchor} in {}", page.display())),
                None => errors.push(format!("{at}: cannot read {} for its anchors", page.display())),
            }
        }
    }
    errors
}

/// A section number `N` or `N.M…` (digits and dots, ending in a digit) at
/// the start of `s`, and the rest.
fn section_number(s: &str) -> Option<(&str, &str)> {
    let end = s.char_indices().find(|&(_, c)| !(c.is_ascii_digit() || c == '.')).map_or(s.len(), |(i, _)| i);
    let n = s[..end].trim_end_matches('.');
    (!n.is_empty() && n.starts_with(|c: char| c.is_ascii_digit())).then(|| (n, &s[n.len()..]))
}

/// The sections cited after each `prefix` in `text` (`prefix` ends before
/// the `§`): `§N`, `§N.M`, and both ends of a range `§N–§M` (en or em dash
/// or hyphen, the second `§` optional), every whole number between the ends
/// of a range of top-level sections too.
fn cited_sections(text: &str, prefix: &str) -> Vec<String> {
    let mut out = Vec::new();
    let needle = format!("{prefix}§");
    let mut rest = text;
    while let Some(k) = rest.find(&needle) {
        rest = &rest[k + needle.len()..];
        let Some((first, tail)) = section_number(rest) else { continue };
        out.push(first.to_string());
        let tail = tail.strip_prefix(['–', '—', '-']).map(|t| t.strip_prefix('§').unwrap_or(t));
        if let Some((last, _)) = tail.and_then(section_number) {
            if let (Ok(a), Ok(b)) = (first.parse::<u32>(), last.parse::<u32>()) {
                out.extend((a + 1..b).map(|n| n.to_string()));
            }
            out.push(last.to_string());
        }
    }
    out
}

/// The section numbers that headings of docs/design.md define (`## §N …`,
/// `### §N.M …`).
fn design_sections(design: &str) -> BTreeSet<String> {
    headings(design)
        .iter()
        .filter_map(|h| h.strip_prefix('§'))
        .filter_map(|h| section_number(h).filter(|(_, rest)| rest.starts_with(' ')).map(|(n, _)| n.to_string()))
        .collect()
}

/// The text files under the repository's source, test, asset, script and
/// documentation folders, plus README.md (build outputs, virtual
/// environments and caches left out).
fn repository_text_files() -> Vec<PathBuf> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
        let Ok(entries) = fs::read_dir(dir) else { return };
        let mut entries: Vec<_> = entries.flatten().map(|e| e.path()).collect();
        entries.sort();
        for p in entries {
            let name = p.file_name().and_then(|n| n.to_str()).unwrap_or("");
            if p.is_dir() {
                if !matches!(name, "target" | "__pycache__" | ".venv" | "node_modules" | ".pytest_cache") {
                    walk(&p, out);
                }
            } else {
                out.push(p);
            }
        }
    }
    let root = root();
    let mut files = vec![root.join("README.md")];
    for dir in ["src", "tests", "shaders", "python", "examples", "benches", "assets", "scripts", ".ci", "docs"] {
        walk(&root.join(dir), &mut files);
    }
    files
}

fn markdown_pages() -> Vec<PathBuf> {
    let root = root();
    let mut pages = vec![root.join("README.md")];
    let mut docs: Vec<_> = fs::read_dir(root.join("docs"))
        .expect("docs/ exists")
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    docs.sort();
    pages.extend(docs);
    pages
}

#[test]
fn every_link_and_image_in_readme_and_docs_resolves() {
    let read = |p: &Path| fs::read_to_string(p).ok();
    let pages = markdown_pages();
    assert!(pages.len() > 1, "docs/*.md found: {pages:?}");
    let mut errors = Vec::new();
    let mut links = 0;
    for page in &pages {
        let text = fs::read_to_string(page).unwrap();
        links += link_targets(&text).len();
        errors.extend(broken_links(page, &text, &read));
    }
    assert!(links > 20, "only {links} links found: is the scanner blind?");
    assert!(errors.is_empty(), "broken links:\n{}", errors.join("\n"));
}

#[test]
fn every_cited_design_section_exists() {
    let root = root();
    let design = fs::read_to_string(root.join("docs/design.md")).expect("docs/design.md exists");
    let defined = design_sections(&design);
    for n in 1..=12 {
        assert!(defined.contains(&n.to_string()), "docs/design.md has no `## §{n}` heading");
    }
    let mut errors = Vec::new();
    for file in repository_text_files() {
        let Ok(bytes) = fs::read(&file) else { continue };
        let Ok(text) = String::from_utf8(bytes) else { continue };
        let name = file.strip_prefix(&root).unwrap_or(&file).display().to_string();
        let mut cited = cited_sections(&text, "design.md ");
        if file.ends_with("docs/design.md") {
            cited.extend(cited_sections(&text, ""));
        }
        for s in cited {
            if !defined.contains(&s) {
                errors.push(format!("{name}: cites §{s}, which docs/design.md has no heading for"));
            }
        }
    }
    assert!(errors.is_empty(), "{}", errors.join("\n"));
}

#[test]
fn the_link_scanner_finds_links_anchors_and_breaks() {
    let text = "# Top\n\nSee [a](other.md#part-two), ![img](pic.png \"title\"), [self](#top), \
                [web](https://example.com) and `[not](code.md)`.\n\n```\n[nor](fenced.md)\n```\n\
                ## Part two\n## Part two\n[dup](#part-two-1) [gone](#nowhere) [](missing.md)\n";
    let targets: Vec<String> = link_targets(text).into_iter().map(|(_, t)| t).collect();
    assert_eq!(
        targets,
        ["other.md#part-two", "pic.png", "#top", "https://example.com", "#part-two-1", "#nowhere", "missing.md"]
    );
    assert_eq!(slug("§2 The hyperbolic mirror and eq. 1"), "2-the-hyperbolic-mirror-and-eq-1");
    assert_eq!(slug("§9.1 The paper's `learner`"), "91-the-papers-learner");

    let dir = std::env::temp_dir().join(format!("omni-keeper-docs-test-{}", std::process::id()));
    fs::create_dir_all(&dir).unwrap();
    fs::write(dir.join("other.md"), "# Other\n## Part two\n").unwrap();
    fs::write(dir.join("pic.png"), b"").unwrap();
    let page = dir.join("page.md");
    let read = |p: &Path| fs::read_to_string(p).ok();
    let errors = broken_links(&page, text, &read);
    assert_eq!(errors.len(), 2, "{errors:?}");
    assert!(errors[0].contains("#nowhere") && errors[1].contains("missing.md"), "{errors:?}");
    // A target page that loses the heading breaks the anchor; a lost file breaks the link.
    fs::write(dir.join("other.md"), "# Other\n").unwrap();
    fs::remove_file(dir.join("pic.png")).unwrap();
    let errors = broken_links(&page, text, &read);
    assert_eq!(errors.len(), 4, "{errors:?}");
    fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn the_citation_scanner_reads_sections_and_ranges() {
    // Built at run time, so that this file itself cites nothing.
    let doc = |s: &str| format!("see {}.md {s}", "docs/design");
    let text = [doc("§2."), doc("§10.3, and"), doc("§2–§5"), doc("§7-8"), doc("§x"), "§4 alone".into()].join("\n");
    assert_eq!(cited_sections(&text, "design.md "), ["2", "10.3", "2", "3", "4", "5", "7", "8"]);
    assert_eq!(cited_sections("a §3.1 and §12", ""), ["3.1", "12"]);

    let design =
        "# Design\n## §1 Frames\n### §2.1 The focal property\n## §10 Optics\n```\n## §11 fenced\n```\n## §12x no\n";
    let defined = design_sections(design);
    assert_eq!(defined.into_iter().collect::<Vec<_>>(), ["1", "10", "2.1"]);
}
