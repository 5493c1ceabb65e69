//! The layout of the workspace: no module imports a module that imports it back, and the
//! core carries no presentation dependencies.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The top-level modules of one crate and the other top-level modules each one names by a
/// `crate::` path, outside comments and test modules, with where it does.
type Graph = BTreeMap<String, BTreeMap<String, String>>;

/// The crates of the workspace, by their folder in `crates/`.
const CRATES: [&str; 5] = ["core", "report", "describe", "cli", "python"];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// The lines of `file` before its test module (test modules come last in every file).
fn library_lines(file: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(file).unwrap();
    text.lines()
        .take_while(|l| !l.trim_start().starts_with("#[cfg(test)]"))
        .map(str::to_string)
        .collect()
}

/// The module graph of the crate whose sources are in `src`.
fn graph(src: &Path) -> Graph {
    let mut files = Vec::new();
    rust_files(src, &mut files);
    let mut g = Graph::new();
    for file in files {
        let rel = file.strip_prefix(src).unwrap();
        let top = rel.iter().next().unwrap().to_str().unwrap();
        let top = top.trim_end_matches(".rs").to_string();
        let edges = g.entry(top.clone()).or_default();
        for (n, line) in library_lines(&file).iter().enumerate() {
            let line = line.trim();
            if line.starts_with("//") {
                continue;
            }
            for (at, _) in line.match_indices("crate::") {
                let before = line[..at].chars().next_back();
                if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
                    continue; // `submerge_core::...`, not this crate
                }
                let name: String = line[at + 7..]
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                let is_module = name.chars().next().is_some_and(|c| c.is_lowercase());
                if is_module && name != top {
                    let place = format!("{}:{}", file.display(), n + 1);
                    edges.entry(name).or_insert(place);
                }
            }
        }
    }
    g
}

/// A cycle of `g`, as the modules around it, if there is one.
fn cycle(g: &Graph) -> Option<Vec<String>> {
    fn visit(
        g: &Graph,
        m: &str,
        path: &mut Vec<String>,
        done: &mut BTreeSet<String>,
    ) -> Option<Vec<String>> {
        if let Some(at) = path.iter().position(|x| x == m) {
            let mut c = path[at..].to_vec();
            c.push(m.to_string());
            return Some(c);
        }
        if !done.insert(m.to_string()) {
            return None;
        }
        path.push(m.to_string());
        for next in g.get(m).into_iter().flat_map(|e| e.keys()) {
            if let Some(c) = visit(g, next, path, done) {
                return Some(c);
            }
        }
        path.pop();
        None
    }
    let mut done = BTreeSet::new();
    g.keys()
        .find_map(|m| visit(g, m, &mut Vec::new(), &mut done))
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn no_module_imports_a_module_that_imports_it_back() {
    for krate in CRATES {
        let g = graph(&root().join("crates").join(krate).join("src"));
        if let Some(c) = cycle(&g) {
            let steps: Vec<String> = c
                .windows(2)
                .map(|w| format!("{} -> {} ({})", w[0], w[1], g[&w[0]][&w[1]]))
                .collect();
            panic!("crates/{krate}: an import circle:\n{}", steps.join("\n"));
        }
    }
}

#[test]
fn the_cycle_check_finds_a_circle() {
    let mut g = Graph::new();
    let edge = |g: &mut Graph, a: &str, b: &str| {
        g.entry(a.into())
            .or_default()
            .insert(b.into(), "here".into());
    };
    edge(&mut g, "a", "b");
    edge(&mut g, "b", "c");
    assert_eq!(cycle(&g), None);
    edge(&mut g, "c", "a");
    assert_eq!(cycle(&g).unwrap(), ["a", "b", "c", "a"]);
}

#[test]
fn the_core_has_no_presentation_dependencies() {
    let out = std::process::Command::new(env!("CARGO"))
        .args(["tree", "--offline", "-p", "submerge-core", "-e", "normal"])
        .args(["--prefix", "none", "--format", "{p}"])
        .current_dir(root())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let tree = String::from_utf8(out.stdout).unwrap();
    for line in tree.lines() {
        let name = line.split_whitespace().next().unwrap_or("");
        let banned = [
            "plotters", "resvg", "svg2pdf", "toml", "image", "clap", "pyo3",
        ];
        assert!(!banned.contains(&name), "submerge-core depends on {line}");
    }
    assert!(tree.contains("ndarray"), "{tree}");
}

/// The source files of every crate.
fn crate_sources() -> Vec<PathBuf> {
    let mut files = Vec::new();
    for krate in CRATES {
        rust_files(&root().join("crates").join(krate).join("src"), &mut files);
    }
    files
}

#[test]
fn errors_keep_their_type_in_library_code() {
    let mut invalid = Vec::new();
    let mut strings = Vec::new();
    for file in crate_sources() {
        for (n, line) in library_lines(&file).iter().enumerate() {
            let place = format!("{}:{}", file.display(), n + 1);
            if line.contains("Error::Invalid(") && !line.trim_start().starts_with("//") {
                invalid.push(place.clone());
            }
            let compact: String = line.chars().filter(|c| !c.is_whitespace()).collect();
            // `Result<T, String>` and `std::result::Result<T, String>`, not `Result<String>`
            if compact.contains("Result<") && compact.contains(",String>") {
                strings.push(place);
            }
        }
    }
    assert!(
        invalid.len() < 20,
        "{} uses of Error::Invalid:\n{}",
        invalid.len(),
        invalid.join("\n")
    );
    assert!(
        strings.is_empty(),
        "errors as strings:\n{}",
        strings.join("\n")
    );
}
