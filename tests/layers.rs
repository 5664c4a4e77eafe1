//! The house's one rule: every folder of `src/` (and the top-level `systems/` and `scenes/`)
//! is a layer that imports only from the layers below it, in the order the crate docs state
//! once (`src/lib.rs`, "Layers"), and no file imports another that imports it back, however
//! far round.
//!
//! The test reads every `crate::` path in code, in `use` lines and inline (types of fields,
//! calls), with comments, doc comments (so intra-doc links), string literals and
//! `#[cfg(test)]` items left out, resolves each to the file that defines it, and fails naming
//! the file, the line and the two layers of every import against the order, and the files of
//! every cycle.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The repository root.
fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The declared order, lowest layer first, read from the ```text block under "## Layers" in
/// the crate docs: each line's first word names a layer, the highest first.
fn declared_layers() -> Vec<String> {
    let lib = std::fs::read_to_string(root().join("src/lib.rs")).expect("src/lib.rs");
    let docs: Vec<&str> = lib
        .lines()
        .filter_map(|l| l.strip_prefix("//!"))
        .map(|l| l.strip_prefix(' ').unwrap_or(l))
        .collect();
    let start = docs
        .iter()
        .position(|l| l.trim() == "## Layers")
        .expect("the crate docs have a \"## Layers\" section");
    let fence = start
        + docs[start..]
            .iter()
            .position(|l| l.starts_with("```text"))
            .expect("a ```text block under \"## Layers\"");
    let mut layers: Vec<String> = docs[fence + 1..]
        .iter()
        .take_while(|l| !l.starts_with("```"))
        .filter_map(|l| l.split_whitespace().next())
        .filter(|w| w.chars().all(|c| c.is_ascii_lowercase() || c == '_' || c == '/'))
        .map(|w| w.trim_end_matches('/').to_string())
        .collect();
    layers.reverse();
    assert!(layers.len() >= 3, "too few layers declared: {layers:?}");
    layers
}

/// Every `.rs` file below `dir`.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("a readable source folder") {
        let p = entry.expect("a directory entry").path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// The layer of a source file (relative to the root): its folder under `src/`, or
/// `systems` / `scenes`; `None` for the crate root's own files (`lib.rs`, `main.rs`);
/// `Some("")` for any other file directly in `src/`, which is in no layer.
fn layer_of(rel: &Path) -> Option<String> {
    let parts: Vec<String> = rel.iter().map(|c| c.to_string_lossy().into_owned()).collect();
    match parts[0].as_str() {
        "systems" | "scenes" => Some(parts[0].clone()),
        "src" if parts.len() > 2 => Some(parts[1].clone()),
        "src" if parts[1] == "lib.rs" || parts[1] == "main.rs" => None,
        "src" => Some(String::new()),
        _ => None,
    }
}

/// `text` with comments, string and char literals blanked (newlines kept, so line numbers
/// hold), then every `#[cfg(test)]` item blanked too.
fn code_only(text: &str) -> String {
    let b = text.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    let blank = |out: &mut Vec<u8>, c: u8| out.push(if c == b'\n' { b'\n' } else { b' ' });
    while i < b.len() {
        if b[i..].starts_with(b"//") {
            while i < b.len() && b[i] != b'\n' {
                blank(&mut out, b[i]);
                i += 1;
            }
        } else if b[i..].starts_with(b"/*") {
            let mut depth = 0;
            while i < b.len() {
                if b[i..].starts_with(b"/*") {
                    depth += 1;
                    out.extend(b"  ");
                    i += 2;
                } else if b[i..].starts_with(b"*/") {
                    depth -= 1;
                    out.extend(b"  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    blank(&mut out, b[i]);
                    i += 1;
                }
            }
        } else if b[i] == b'r' && (b.get(i + 1) == Some(&b'"') || b.get(i + 1) == Some(&b'#')) && !ident(b, i)
        {
            // A raw string r"…" or r#"…"#.
            let mut j = i + 1;
            while b.get(j) == Some(&b'#') {
                j += 1;
            }
            if b.get(j) != Some(&b'"') {
                out.push(b[i]);
                i += 1;
                continue;
            }
            let hashes = j - i - 1;
            let mut end = j + 1;
            while end < b.len()
                && !(b[end] == b'"'
                    && b[end + 1..].iter().take(hashes).filter(|&&c| c == b'#').count() == hashes)
            {
                end += 1;
            }
            let end = (end + 1 + hashes).min(b.len());
            for &c in &b[i..end] {
                blank(&mut out, c);
            }
            i = end;
        } else if b[i] == b'"' {
            blank(&mut out, b[i]);
            i += 1;
            while i < b.len() && b[i] != b'"' {
                if b[i] == b'\\' {
                    blank(&mut out, b[i]);
                    i += 1;
                }
                if i < b.len() {
                    blank(&mut out, b[i]);
                    i += 1;
                }
            }
            if i < b.len() {
                blank(&mut out, b[i]);
                i += 1;
            }
        } else if b[i] == b'\'' {
            // A char literal ('a', '\n', '\u{..}'), not a lifetime ('a without a closing quote).
            let close = if b.get(i + 1) == Some(&b'\\') {
                b[i + 2..].iter().position(|&c| c == b'\'').map(|p| i + 2 + p)
            } else if b.get(i + 2) == Some(&b'\'') {
                Some(i + 2)
            } else {
                None
            };
            match close {
                Some(c) => {
                    for &ch in &b[i..=c] {
                        blank(&mut out, ch);
                    }
                    i = c + 1;
                }
                None => {
                    out.push(b[i]);
                    i += 1;
                }
            }
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    let mut code = String::from_utf8(out).expect("ASCII blanks keep UTF-8");
    while let Some(at) = code.find("#[cfg(test)]") {
        let end = item_end(code.as_bytes(), at + "#[cfg(test)]".len());
        let blanked: String = code[at..end]
            .chars()
            .map(|c| if c == '\n' { '\n' } else { ' ' })
            .collect();
        code.replace_range(at..end, &blanked);
    }
    code
}

/// Whether the byte before `i` continues an identifier (so `b[i]` is not a literal's start).
fn ident(b: &[u8], i: usize) -> bool {
    i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_')
}

/// The end of the item that starts at `from`: past its `;`, or its braced body.
fn item_end(b: &[u8], from: usize) -> usize {
    let mut depth = 0usize;
    let mut i = from;
    while i < b.len() {
        match b[i] {
            b'{' => depth += 1,
            b'}' => {
                depth -= 1;
                if depth == 0 {
                    return i + 1;
                }
            }
            b';' if depth == 0 => return i + 1,
            _ => {}
        }
        i += 1;
    }
    b.len()
}

/// Every `crate::` path in `code` with its line: `use` trees expanded (`crate::a::{b, c::d}`
/// gives `a::b` and `a::c::d`), inline paths as written.
fn crate_paths(code: &str) -> Vec<(usize, Vec<String>)> {
    let b = code.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while let Some(p) = code[i..].find("crate::") {
        let at = i + p;
        i = at + 7;
        if ident(b, at) {
            continue;
        }
        let line = code[..at].matches('\n').count() + 1;
        let (paths, end) = use_tree(code, at + 7, Vec::new());
        for path in paths {
            out.push((line, path));
        }
        i = end.max(i);
    }
    out
}

/// The paths of the use tree (or plain path) at `i`, each prefixed by `prefix`, and where
/// the tree ends.
fn use_tree(code: &str, mut i: usize, prefix: Vec<String>) -> (Vec<Vec<String>>, usize) {
    let b = code.as_bytes();
    let skip_ws = |i: &mut usize| {
        while *i < b.len() && b[*i].is_ascii_whitespace() {
            *i += 1;
        }
    };
    let mut path = prefix;
    loop {
        skip_ws(&mut i);
        if b.get(i) == Some(&b'{') {
            i += 1;
            let mut all = Vec::new();
            loop {
                skip_ws(&mut i);
                match b.get(i) {
                    Some(b'}') => return (all, i + 1),
                    Some(b',') => i += 1,
                    None => return (all, i),
                    _ => {
                        let (sub, end) = use_tree(code, i, path.clone());
                        all.extend(sub);
                        i = end;
                    }
                }
            }
        }
        let start = i;
        while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
            i += 1;
        }
        if start == i {
            return (vec![path], i);
        }
        path.push(code[start..i].to_string());
        let mut j = i;
        skip_ws(&mut j);
        if code[j..].starts_with("::") {
            i = j + 2;
        } else {
            return (vec![path], i);
        }
    }
}

/// The file that defines `path` (segments after `crate::`), relative to the root: the
/// longest prefix that names a module file; `None` for an item of the crate root.
fn resolve(path: &[String]) -> Option<PathBuf> {
    let r = root();
    let (mut dir, rest) = match path.first().map(String::as_str) {
        Some("systems") | Some("scenes") => (PathBuf::from(&path[0]), &path[1..]),
        _ => (PathBuf::from("src"), path),
    };
    let mut file = if dir == Path::new("src") {
        None
    } else {
        Some(dir.join("mod.rs"))
    };
    for seg in rest {
        let as_file = dir.join(format!("{seg}.rs"));
        let as_dir = dir.join(seg);
        if r.join(&as_file).is_file() {
            file = Some(as_file);
            dir = as_dir;
        } else if r.join(as_dir.join("mod.rs")).is_file() {
            file = Some(as_dir.join("mod.rs"));
            dir = as_dir;
        } else {
            break;
        }
    }
    file
}

#[test]
fn every_import_runs_down_the_declared_layers_and_none_closes_a_cycle() {
    let layers = declared_layers();
    let rank = |l: &str| layers.iter().position(|x| x == l);
    let r = root();
    let mut files = Vec::new();
    for dir in ["src", "systems", "scenes"] {
        rust_files(&r.join(dir), &mut files);
    }
    files.sort();
    let mut problems = Vec::new();
    let mut edges: BTreeMap<PathBuf, BTreeSet<PathBuf>> = BTreeMap::new();
    for file in &files {
        let rel = file.strip_prefix(&r).expect("below the root").to_path_buf();
        let Some(from) = layer_of(&rel) else {
            continue; // the crate root declares every module and may name any
        };
        if from.is_empty() {
            // Its imports still count towards cycles.
            problems.push(format!("{}: directly in src/, in no layer folder", rel.display()));
        } else if rank(&from).is_none() {
            problems.push(format!(
                "{}: layer `{from}` is not in the crate docs' list",
                rel.display()
            ));
            continue;
        }
        let code = code_only(&std::fs::read_to_string(file).expect("a readable source file"));
        for (line, path) in crate_paths(&code) {
            let target = resolve(&path);
            let to = match &target {
                Some(t) => layer_of(t),
                None if path.first().is_some_and(|s| s == "Spectrum") => continue,
                None => None,
            };
            let Some(to) = to else {
                problems.push(format!(
                    "{}:{line}: `crate::{}` names the crate root, not a layer",
                    rel.display(),
                    path.join("::")
                ));
                continue;
            };
            let target = target.expect("resolved");
            if target != rel {
                edges.entry(rel.clone()).or_default().insert(target.clone());
            }
            match (rank(&from), rank(&to)) {
                (Some(a), Some(b)) if b > a => problems.push(format!(
                    "{}:{line}: `crate::{}` imports layer `{to}` from layer `{from}`, which lies below it",
                    rel.display(),
                    path.join("::")
                )),
                (_, None) if !from.is_empty() => problems.push(format!(
                    "{}:{line}: `crate::{}` is in layer `{to}`, which the crate docs do not list",
                    rel.display(),
                    path.join("::")
                )),
                _ => {}
            }
        }
    }
    // Cycles: a depth-first search over the file graph, each back edge one cycle.
    fn visit(
        f: &PathBuf,
        edges: &BTreeMap<PathBuf, BTreeSet<PathBuf>>,
        state: &mut BTreeMap<PathBuf, u8>,
        stack: &mut Vec<PathBuf>,
        cycles: &mut Vec<Vec<PathBuf>>,
    ) {
        state.insert(f.clone(), 1);
        stack.push(f.clone());
        for g in edges.get(f).into_iter().flatten() {
            match state.get(g).copied().unwrap_or(0) {
                0 => visit(g, edges, state, stack, cycles),
                1 => {
                    let at = stack.iter().position(|s| s == g).expect("on the stack");
                    cycles.push(stack[at..].to_vec());
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(f.clone(), 2);
    }
    let mut state = BTreeMap::new();
    let mut cycles = Vec::new();
    for f in edges.keys() {
        if !state.contains_key(f) {
            visit(f, &edges, &mut state, &mut Vec::new(), &mut cycles);
        }
    }
    for c in &cycles {
        let names: Vec<String> = c
            .iter()
            .chain(c.first())
            .map(|p| p.display().to_string())
            .collect();
        problems.push(format!("cycle: {}", names.join(" → ")));
    }
    assert!(
        problems.is_empty(),
        "{} import(s) against the layers (lowest first: {}):\n{}",
        problems.len(),
        layers.join(" < "),
        problems.join("\n")
    );
}

#[test]
fn the_reader_sees_code_not_comments_strings_or_test_modules() {
    let text = "use crate::a::{b::C, d};\n// crate::x::y\n/// [`crate::z`]\nlet s = \"crate::q\";\n\
                fn f(x: crate::e::F) {}\n#[cfg(test)]\nmod tests {\n    use crate::t::T;\n}\nlet c = '\"'; crate::g::h();\n";
    let code = code_only(text);
    let paths: Vec<(usize, String)> = crate_paths(&code)
        .into_iter()
        .map(|(l, p)| (l, p.join("::")))
        .collect();
    assert_eq!(
        paths,
        vec![
            (1, "a::b::C".to_string()),
            (1, "a::d".to_string()),
            (5, "e::F".to_string()),
            (10, "g::h".to_string())
        ]
    );
}
