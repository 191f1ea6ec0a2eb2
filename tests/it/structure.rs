//! The code's structure, measured from the source text (no build needed):
//! module import cycles, file lengths, function lengths.
//!
//! - **Cycles.** Every `crate::` and `super::` path in `src/` (comments,
//!   strings and `#[cfg(test)]` modules left out) is resolved to the
//!   module it names (through `pub use` re-exports of a `mod.rs`). At each
//!   folder of the module tree, a path from inside child `a` to inside child
//!   `b` is an arrow `a → b`; a cycle is a strongly connected set of two or
//!   more children. The count must be 0.
//! - **Files** of `src/` are at most [`MAX_FILE_LINES`] lines.
//! - **Functions** are at most [`MAX_FUNCTION_LINES`] lines (the kernel's
//!   `step`, the model's one hot loop, aside).
//!
//! `IDMP_STRUCTURE_SRC=DIR cargo test --test it structure -- --nocapture`
//! measures another tree (an older checkout's `src/`) and prints the
//! numbers without failing.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// Longest file of `src/`, lines.
const MAX_FILE_LINES: usize = 700;
/// Longest function, lines.
const MAX_FUNCTION_LINES: usize = 120;
/// Files left longer, with the reason.
const LONG_FILES: &[(&str, &str)] = &[];
/// Functions left longer, with the reason.
const LONG_FUNCTIONS: &[(&str, &str, &str)] = &[(
    "sim/kernel/mod.rs",
    "step",
    "the coupled sample, one hot loop over the lanes",
)];

fn src_dir() -> (PathBuf, bool) {
    match std::env::var_os("IDMP_STRUCTURE_SRC") {
        Some(dir) => (PathBuf::from(dir), false),
        None => (Path::new(env!("CARGO_MANIFEST_DIR")).join("src"), true),
    }
}

/// Every `.rs` file under `dir`, relative, sorted.
fn rust_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "rs") {
                out.push(path.strip_prefix(dir).unwrap().to_path_buf());
            }
        }
    }
    out.sort();
    out
}

/// The module path of a file (`sweep/store/ledger.rs` → `sweep::store::ledger`;
/// `lib.rs` and `main.rs` → the root).
fn module_of(file: &Path) -> Vec<String> {
    let mut parts: Vec<String> = file
        .with_extension("")
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if matches!(
        parts.last().map(String::as_str),
        Some("mod" | "lib" | "main")
    ) {
        parts.pop();
    }
    parts
}

/// The text with comments, string and char literals blanked, and the
/// `#[cfg(test)]` modules cut.
fn code_of(text: &str) -> String {
    let bytes = text.as_bytes();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < bytes.len() {
        let rest = &text[i..];
        if rest.starts_with("//") {
            let end = rest.find('\n').map_or(bytes.len(), |n| i + n);
            i = end;
        } else if rest.starts_with("/*") {
            let end = rest.find("*/").map_or(bytes.len(), |n| i + n + 2);
            i = end;
        } else if rest.starts_with("r\"") || rest.starts_with("r#\"") {
            let hashes = rest[1..].chars().take_while(|&c| c == '#').count();
            let close = format!("\"{}", "#".repeat(hashes));
            let start = i + 2 + hashes;
            let end = text[start..]
                .find(&close)
                .map_or(bytes.len(), |n| start + n + close.len());
            out.push_str("\"\"");
            i = end;
        } else if bytes[i] == b'"' {
            let mut j = i + 1;
            while j < bytes.len() && bytes[j] != b'"' {
                j += if bytes[j] == b'\\' { 2 } else { 1 };
            }
            out.push_str("\"\"");
            i = j + 1;
        } else if bytes[i] == b'\'' && char_literal(rest).is_some() {
            // A char literal ('x', '…', '\n', '\''), not a lifetime.
            i += char_literal(rest).unwrap_or(1);
            out.push_str("' '");
        } else {
            let c = rest.chars().next().unwrap();
            out.push(c);
            i += c.len_utf8();
        }
    }
    match out.find("#[cfg(test)]\nmod ") {
        Some(cut) => out[..cut].to_string(),
        None => out,
    }
}

/// The length in bytes of the char literal `rest` starts with ('x', '…',
/// '\n', '\''), if it starts with one (not a lifetime).
fn char_literal(rest: &str) -> Option<usize> {
    let mut chars = rest.char_indices().skip(1);
    let (_, first) = chars.next()?;
    if first == '\\' {
        // An escape: up to the next quote after the escaped character.
        return rest.get(3..)?.find('\'').map(|n| 4 + n);
    }
    match chars.next() {
        Some((at, '\'')) => Some(at + 1),
        _ => None,
    }
}

/// A path tree: `a::b::{c, d::e}` gives `[a,b,c]`, `[a,b,d,e]`.
fn parse_tree(text: &str, mut i: usize, prefix: Vec<String>, out: &mut Vec<Vec<String>>) -> usize {
    let bytes = text.as_bytes();
    let mut path = prefix;
    loop {
        while i < bytes.len() && bytes[i].is_ascii_whitespace() {
            i += 1;
        }
        if i < bytes.len() && bytes[i] == b'{' {
            i += 1;
            loop {
                i = parse_tree(text, i, path.clone(), out);
                while i < bytes.len() && bytes[i].is_ascii_whitespace() {
                    i += 1;
                }
                match bytes.get(i) {
                    Some(b',') => i += 1,
                    Some(b'}') => return i + 1,
                    _ => return i,
                }
                while i < bytes.len() && bytes[i].is_ascii_whitespace() {
                    i += 1;
                }
                if bytes.get(i) == Some(&b'}') {
                    return i + 1;
                }
            }
        }
        let start = i;
        while i < bytes.len()
            && (bytes[i].is_ascii_alphanumeric() || bytes[i] == b'_' || bytes[i] == b'*')
        {
            i += 1;
        }
        if start == i {
            out.push(path);
            return i;
        }
        path.push(text[start..i].to_string());
        if text[i..].starts_with("::") {
            i += 2;
        } else {
            out.push(path);
            return i;
        }
    }
}

/// The `crate::`/`super::` paths of `code`, absolute from the crate root.
fn paths_of(code: &str, module: &[String], is_mod_rs: bool) -> Vec<Vec<String>> {
    let mut found = Vec::new();
    let bytes = code.as_bytes();
    for keyword in ["crate::", "super::"] {
        let mut from = 0;
        while let Some(n) = code[from..].find(keyword) {
            let at = from + n;
            from = at + keyword.len();
            let before = at.checked_sub(1).map(|b| bytes[b]);
            if before.is_some_and(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b':') {
                continue;
            }
            let mut raw = Vec::new();
            parse_tree(code, at, Vec::new(), &mut raw);
            for path in raw {
                let mut absolute: Vec<String> = Vec::new();
                let mut rest = path.as_slice();
                if rest.first().is_some_and(|s| s == "crate") {
                    rest = &rest[1..];
                } else {
                    // `super` of a file module is its parent module (of a
                    // mod.rs, the module's parent too).
                    absolute = module.to_vec();
                    let _ = is_mod_rs;
                    while rest.first().is_some_and(|s| s == "super") {
                        absolute.pop();
                        rest = &rest[1..];
                    }
                }
                absolute.extend(rest.iter().cloned());
                found.push(absolute);
            }
        }
    }
    found
}

struct Tree {
    /// Every module (by path).
    modules: BTreeSet<Vec<String>>,
    /// Per module, names re-exported from a child (`pub use child::…Name`).
    reexports: BTreeMap<Vec<String>, BTreeMap<String, Vec<String>>>,
}

impl Tree {
    /// The deepest module `path` names (re-exports followed).
    fn resolve(&self, path: &[String]) -> Vec<String> {
        let mut module: Vec<String> = Vec::new();
        for segment in path {
            let mut child = module.clone();
            child.push(segment.clone());
            if self.modules.contains(&child) {
                module = child;
                continue;
            }
            if let Some(target) = self.reexports.get(&module).and_then(|r| r.get(segment)) {
                return self.resolve(target);
            }
            break;
        }
        module
    }
}

/// The strongly connected sets of two or more nodes (Tarjan).
fn cycles(edges: &BTreeMap<String, BTreeSet<String>>) -> Vec<Vec<String>> {
    struct State<'a> {
        edges: &'a BTreeMap<String, BTreeSet<String>>,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on: BTreeSet<&'a str>,
        out: Vec<Vec<String>>,
    }
    fn visit<'a>(s: &mut State<'a>, v: &'a str) {
        let n = s.index.len();
        s.index.insert(v, n);
        s.low.insert(v, n);
        s.stack.push(v);
        s.on.insert(v);
        if let Some(next) = s.edges.get(v) {
            for w in next {
                let w = w.as_str();
                if !s.index.contains_key(w) {
                    visit(s, w);
                    let low = s.low[w].min(s.low[v]);
                    s.low.insert(v, low);
                } else if s.on.contains(w) {
                    let low = s.index[w].min(s.low[v]);
                    s.low.insert(v, low);
                }
            }
        }
        if s.low[v] == s.index[v] {
            let mut set = Vec::new();
            while let Some(w) = s.stack.pop() {
                s.on.remove(w);
                set.push(w.to_string());
                if w == v {
                    break;
                }
            }
            if set.len() > 1 {
                set.sort();
                s.out.push(set);
            }
        }
    }
    let mut s = State {
        edges,
        index: BTreeMap::new(),
        low: BTreeMap::new(),
        stack: Vec::new(),
        on: BTreeSet::new(),
        out: Vec::new(),
    };
    for v in edges.keys() {
        if !s.index.contains_key(v.as_str()) {
            visit(&mut s, v);
        }
    }
    s.out
}

/// The import cycles of `src`, each named by its folder and members.
fn import_cycles(src: &Path) -> Vec<String> {
    let files = rust_files(src);
    let mut tree = Tree {
        modules: BTreeSet::new(),
        reexports: BTreeMap::new(),
    };
    let mut codes = Vec::new();
    for file in &files {
        if file == Path::new("main.rs") || file.starts_with("cli") {
            // The binary crate: its own root, above the library.
            continue;
        }
        let module = module_of(file);
        for depth in 0..=module.len() {
            tree.modules.insert(module[..depth].to_vec());
        }
        let code = code_of(&std::fs::read_to_string(src.join(file)).unwrap());
        codes.push((module, file.ends_with("mod.rs"), code));
    }
    for (module, _, code) in &codes {
        let mut from = 0;
        while let Some(n) = code[from..].find("pub use ") {
            let at = from + n + "pub use ".len();
            from = at;
            let mut raw = Vec::new();
            parse_tree(code, at, Vec::new(), &mut raw);
            for path in raw {
                let Some(first) = path.first() else { continue };
                let (base, rest): (Vec<String>, &[String]) = match first.as_str() {
                    "crate" => (Vec::new(), &path[1..]),
                    "self" => (module.clone(), &path[1..]),
                    "super" => (
                        module[..module.len().saturating_sub(1)].to_vec(),
                        &path[1..],
                    ),
                    _ => (module.clone(), &path[..]),
                };
                let Some(name) = rest.last() else { continue };
                let mut target = base;
                target.extend(rest.iter().cloned());
                tree.reexports
                    .entry(module.clone())
                    .or_default()
                    .insert(name.clone(), target);
            }
        }
    }
    // Arrows between the children of each folder.
    let mut levels: BTreeMap<Vec<String>, BTreeMap<String, BTreeSet<String>>> = BTreeMap::new();
    for (module, is_mod_rs, code) in &codes {
        for path in paths_of(code, module, *is_mod_rs) {
            let target = tree.resolve(&path);
            let common = module
                .iter()
                .zip(&target)
                .take_while(|(a, b)| a == b)
                .count();
            if common == module.len() || common == target.len() {
                continue; // Into itself, a parent or a child.
            }
            levels
                .entry(module[..common].to_vec())
                .or_default()
                .entry(module[common].clone())
                .or_default()
                .insert(target[common].clone());
        }
    }
    let mut found = Vec::new();
    for (folder, edges) in &levels {
        for set in cycles(edges) {
            let folder = if folder.is_empty() {
                "crate".to_string()
            } else {
                folder.join("::")
            };
            found.push(format!("{folder}: {{{}}}", set.join(", ")));
        }
    }
    found
}

/// Functions longer than `limit` lines: (file, name, lines).
fn long_functions(src: &Path, limit: usize) -> Vec<(String, String, usize)> {
    let mut found = Vec::new();
    for file in rust_files(src) {
        let text = std::fs::read_to_string(src.join(&file)).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        for (i, line) in lines.iter().enumerate() {
            let trimmed = line.trim_start();
            let indent = line.len() - trimmed.len();
            let signature = trimmed
                .trim_start_matches("pub ")
                .trim_start_matches("pub(crate) ")
                .trim_start_matches("pub(super) ")
                .trim_start_matches("const ")
                .trim_start_matches("unsafe ");
            let Some(rest) = signature.strip_prefix("fn ") else {
                continue;
            };
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            // The signature ends at the first line ending in `{` or `;`.
            let Some(open) = (i..lines.len()).find(|&j| {
                let t = lines[j].trim_end();
                t.ends_with('{') || t.ends_with(';') || t.ends_with('}')
            }) else {
                continue;
            };
            if !lines[open].trim_end().ends_with('{') {
                continue;
            }
            let close = format!("{}}}", " ".repeat(indent));
            let Some(end) = (open + 1..lines.len()).find(|&j| lines[j].trim_end() == close) else {
                continue;
            };
            let length = end - i + 1;
            if length > limit {
                found.push((file.display().to_string(), name, length));
            }
        }
    }
    found
}

#[test]
fn structure() {
    let (src, enforce) = src_dir();
    let cycles = import_cycles(&src);
    let mut files: Vec<(usize, String)> = rust_files(&src)
        .iter()
        .map(|f| {
            let text = std::fs::read_to_string(src.join(f)).unwrap();
            (text.lines().count(), f.display().to_string())
        })
        .collect();
    files.sort();
    files.reverse();
    let functions = long_functions(&src, MAX_FUNCTION_LINES);
    println!("module import cycles: {}", cycles.len());
    for cycle in &cycles {
        println!("  {cycle}");
    }
    println!("largest files:");
    for (lines, file) in files.iter().take(5) {
        println!("  {lines:5} {file}");
    }
    println!(
        "functions over {MAX_FUNCTION_LINES} lines: {}",
        functions.len()
    );
    for (file, name, lines) in &functions {
        println!("  {lines:5} {file}: {name}");
    }
    if !enforce {
        return;
    }
    assert!(cycles.is_empty(), "module import cycles: {cycles:#?}");
    let long: Vec<_> = files
        .iter()
        .filter(|(lines, file)| {
            *lines > MAX_FILE_LINES && !LONG_FILES.iter().any(|(f, _)| f == file)
        })
        .collect();
    assert!(
        long.is_empty(),
        "files over {MAX_FILE_LINES} lines: {long:?}"
    );
    let long: Vec<_> = functions
        .iter()
        .filter(|(file, name, _)| {
            !LONG_FUNCTIONS
                .iter()
                .any(|(f, n, _)| f == file && n == name)
        })
        .collect();
    assert!(
        long.is_empty(),
        "functions over {MAX_FUNCTION_LINES} lines: {long:?}"
    );
    // An allowance for what is no longer long is stale: remove it.
    let stale: Vec<_> = LONG_FILES
        .iter()
        .filter(|(f, _)| {
            !files
                .iter()
                .any(|(lines, file)| file == f && *lines > MAX_FILE_LINES)
        })
        .map(|(f, _)| f)
        .chain(
            LONG_FUNCTIONS
                .iter()
                .filter(|(f, n, _)| {
                    !functions
                        .iter()
                        .any(|(file, name, _)| file == f && name == n)
                })
                .map(|(_, n, _)| n),
        )
        .collect();
    assert!(stale.is_empty(), "allowances no longer needed: {stale:?}");
}
