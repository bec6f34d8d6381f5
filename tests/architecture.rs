//! The house rules of DESIGN.md §2, checked on the source text: imports only point down the
//! layers, the two executors never import each other, io never reaches the pictures, nothing
//! imports the job layer from below; and no file or function grows past what a reader can hold.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// The library's top-level modules, bottom layer first. A module may import modules of lower
/// rank only (and itself); equal ranks are siblings that must not import each other.
const LAYERS: &[(&str, u32)] = &[
    ("error", 0),
    ("geometry", 0),
    ("io", 1),
    ("measure", 1),
    ("plan", 2),
    ("report", 3),
    ("exec", 4),
    ("gpu", 5),
    ("reference", 5),
    ("pictures", 6),
    ("job", 7),
];

/// Re-exported at the crate root from the ground layer (`geometry::cubemap`, `error`).
const ROOT_REEXPORTS: &[&str] = &["CubeLevel", "Cubemap", "Error", "Result"];

fn rank(module: &str) -> Option<u32> {
    LAYERS.iter().find(|(m, _)| *m == module).map(|(_, r)| *r)
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).expect("readable source tree") {
        let path = entry.expect("directory entry").path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// The top-level library module a source file belongs to (`None` for lib.rs and the binary).
fn module_of(src: &Path, file: &Path) -> Option<String> {
    let rel = file.strip_prefix(src).ok()?;
    let first = rel
        .components()
        .next()?
        .as_os_str()
        .to_string_lossy()
        .into_owned();
    let name = first.trim_end_matches(".rs").to_string();
    rank(&name).map(|_| name)
}

/// The first path segment of every `crate::…` path in `text`, `crate::{a, b::c}` groups included.
fn crate_imports(text: &str) -> BTreeSet<String> {
    let mut found = BTreeSet::new();
    let mut rest = text;
    while let Some(at) = rest.find("crate::") {
        let after = &rest[at + "crate::".len()..];
        if let Some(group) = after.strip_prefix('{') {
            let mut depth = 0;
            let mut item = String::new();
            for c in group.chars() {
                match c {
                    '{' => depth += 1,
                    '}' if depth == 0 => break,
                    '}' => depth -= 1,
                    ',' if depth == 0 => {
                        found.insert(first_segment(&item));
                        item.clear();
                        continue;
                    }
                    _ => {}
                }
                item.push(c);
            }
            found.insert(first_segment(&item));
        } else {
            found.insert(first_segment(after));
        }
        rest = after;
    }
    found.remove("");
    found
}

fn first_segment(path: &str) -> String {
    path.trim()
        .chars()
        .take_while(|c| c.is_alphanumeric() || *c == '_')
        .collect()
}

#[test]
fn imports_only_point_down_the_layers() {
    let src = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut broken = Vec::new();
    for file in &files {
        let Some(module) = module_of(&src, file) else {
            continue;
        };
        let own = rank(&module).expect("known module");
        let text = std::fs::read_to_string(file).expect("readable source");
        for import in crate_imports(&text) {
            if import == module || ROOT_REEXPORTS.contains(&import.as_str()) {
                continue;
            }
            match rank(&import) {
                Some(r) if r < own => {}
                _ => broken.push(format!(
                    "{} ({module}, layer {own}) imports crate::{import}",
                    file.strip_prefix(&src).unwrap_or(file).display()
                )),
            }
        }
    }
    assert!(
        broken.is_empty(),
        "imports against the layers:\n{}",
        broken.join("\n")
    );
}

#[test]
fn the_import_check_sees_groups_and_nested_paths() {
    let found = crate_imports(
        "use crate::gpu::Gpu;\nuse crate::{CubeLevel, plan::{Plan, Source}, io};\nlet x = crate::reference::bake;",
    );
    let want: BTreeSet<String> = ["gpu", "CubeLevel", "plan", "io", "reference"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    assert_eq!(found, want);
}

/// (lines, name) of every `fn` item in `text`, measured from its signature to the closing brace
/// at its own indentation.
fn functions(text: &str) -> Vec<(usize, String)> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let trimmed = line.trim_start();
        let indent = line.len() - trimmed.len();
        let signature = [
            "fn ",
            "pub fn ",
            "pub(crate) fn ",
            "pub(super) fn ",
            "async fn ",
            "pub(crate) async fn ",
            "const fn ",
            "pub const fn ",
        ]
        .iter()
        .find_map(|p| trimmed.strip_prefix(p));
        let Some(sig) = signature else { continue };
        let name: String = sig
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect();
        // The body opens on the first line ending in `{`; a `;` first is a declaration.
        let Some(open) = (i..lines.len()).find(|&k| {
            let l = lines[k].trim_end();
            l.ends_with('{') || l.ends_with(';')
        }) else {
            continue;
        };
        if lines[open].trim_end().ends_with(';') {
            continue;
        }
        let close = (open + 1..lines.len()).find(|&k| {
            let l = lines[k];
            l.len() - l.trim_start().len() == indent && l.trim_start().starts_with('}')
        });
        if let Some(close) = close {
            out.push((close - i + 1, name));
        }
    }
    out
}

#[test]
fn no_file_over_700_lines_and_no_function_over_100() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let mut files = Vec::new();
    for dir in ["src", "tests", "examples"] {
        rust_files(&root.join(dir), &mut files);
    }
    let mut over = Vec::new();
    for file in &files {
        let text = std::fs::read_to_string(file).expect("readable source");
        let name = file
            .strip_prefix(&root)
            .unwrap_or(file)
            .display()
            .to_string();
        let count = text.lines().count();
        if count > 700 {
            over.push(format!("{name}: {count} lines"));
        }
        for (lines, f) in functions(&text) {
            if lines > 100 {
                over.push(format!("{name}: fn {f} is {lines} lines"));
            }
        }
    }
    assert!(over.is_empty(), "too long:\n{}", over.join("\n"));
}
