//! The front door holds: README.md stays at most 250 lines, and every relative link in it
//! and in `docs/*.md` names a file that exists and, for a Markdown page, a heading that
//! page has (GitHub's anchors: lower case, punctuation dropped, spaces as hyphens, a
//! repeated heading numbered).

use std::collections::HashSet;
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The anchors of the headings of Markdown page `path` (outside fenced code).
fn anchors(path: &Path) -> HashSet<String> {
    let text = std::fs::read_to_string(path).expect("a readable page");
    let (mut out, mut seen) = (HashSet::new(), std::collections::HashMap::<String, usize>::new());
    let mut code = false;
    for line in text.lines() {
        if line.starts_with("```") {
            code = !code;
        }
        let hashes = line.chars().take_while(|c| *c == '#').count();
        if code || hashes == 0 || hashes > 6 || !line[hashes..].starts_with(' ') {
            continue;
        }
        let slug: String = line[hashes..]
            .trim()
            .to_lowercase()
            .chars()
            .filter(|c| c.is_alphanumeric() || *c == '_' || *c == '-' || *c == ' ')
            .map(|c| if c == ' ' { '-' } else { c })
            .collect();
        let n = seen.entry(slug.clone()).or_insert(0);
        out.insert(if *n == 0 {
            slug.clone()
        } else {
            format!("{slug}-{n}")
        });
        *n += 1;
    }
    out
}

/// The targets of the Markdown links `[text](target)` in `text`, inline code left out.
fn link_targets(text: &str) -> Vec<String> {
    let mut plain = String::with_capacity(text.len());
    let mut in_code = false;
    for c in text.chars() {
        match c {
            '`' => in_code = !in_code,
            '\n' => {
                in_code = false;
                plain.push(c);
            }
            _ if !in_code => plain.push(c),
            _ => {}
        }
    }
    let mut out = Vec::new();
    let mut rest = plain.as_str();
    while let Some(at) = rest.find("](") {
        rest = &rest[at + 2..];
        if let Some(end) = rest.find([')', ' ', '\n']) {
            out.push(rest[..end].to_string());
        }
    }
    out
}

#[test]
fn the_readme_is_short_and_every_relative_link_resolves() {
    let r = root();
    let readme = std::fs::read_to_string(r.join("README.md")).expect("README.md");
    assert!(
        readme.lines().count() <= 250,
        "README.md has {} lines",
        readme.lines().count()
    );
    let mut pages = vec![r.join("README.md")];
    for e in std::fs::read_dir(r.join("docs")).expect("docs/") {
        let p = e.expect("an entry").path();
        if p.extension().is_some_and(|x| x == "md") {
            pages.push(p);
        }
    }
    let (mut broken, mut checked) = (Vec::new(), 0);
    for page in &pages {
        let text = std::fs::read_to_string(page).expect("a readable page");
        for target in link_targets(&text) {
            if target.contains("://") || target.starts_with("mailto:") {
                continue;
            }
            checked += 1;
            let (path, anchor) = target.split_once('#').unwrap_or((&target, ""));
            let file = if path.is_empty() {
                page.clone()
            } else {
                page.parent().expect("a folder").join(path)
            };
            if !file.exists() {
                broken.push(format!("{}: {target} (no such file)", page.display()));
            } else if !anchor.is_empty()
                && file.extension().is_some_and(|x| x == "md")
                && !anchors(&file).contains(anchor)
            {
                broken.push(format!("{}: {target} (no such heading)", page.display()));
            }
        }
    }
    assert!(checked > 50, "only {checked} links found: the reader is broken");
    assert!(
        broken.is_empty(),
        "{} broken links:\n{}",
        broken.len(),
        broken.join("\n")
    );
}
