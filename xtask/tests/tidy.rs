//! The architecture invariants of docs/architecture.md, checked by `cargo test` (after
//! rust-analyzer's `tidy`): dependency boundaries on the resolved graph, no printing in
//! library code, no `include_str!` reaching outside its crate, no bootstrapping of
//! `cargo xtask tables`, no module cycles in io, and no library file or function too long
//! (parsed with `syn`). `.ci/check-boundaries` runs the first of these.

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask lives in the workspace root")
        .to_path_buf()
}

/// `cargo tree -p krate` with `args`, one package name (or line) per line.
fn cargo_tree(krate: &str, args: &[&str]) -> Vec<String> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .current_dir(root())
        .args(["tree", "--offline", "-p", krate, "--prefix", "none"])
        .args(args)
        .output()
        .expect("cargo tree runs");
    assert!(
        out.status.success(),
        "cargo tree -p {krate}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(str::to_string)
        .collect()
}

/// (crate, forbidden normal dependencies, why): a pattern ends in `*` for a prefix.
const BOUNDARIES: &[(&str, &[&str], &str)] = &[
    (
        "handpose-markers",
        &[
            "handpose-*",
            "glam",
            "nalgebra",
            "rayon",
            "serde",
            "csv",
            "plotters",
            "clap",
            "indicatif",
            "anyhow",
        ],
        "the marker-sequence type stands alone",
    ),
    (
        "handpose-tls",
        &[
            "handpose-*",
            "rayon",
            "serde",
            "glam",
            "csv",
            "plotters",
            "clap",
            "anyhow",
        ],
        "regression knows no hand",
    ),
    (
        "handpose-genetic",
        &[
            "handpose-*",
            "serde",
            "glam",
            "nalgebra",
            "csv",
            "plotters",
            "clap",
            "anyhow",
        ],
        "the optimiser knows no hand",
    ),
    (
        "handpose-kinematics",
        &[
            "handpose-markers",
            "handpose-io",
            "handpose-genetic",
            "rayon",
            "csv",
            "plotters",
            "clap",
            "indicatif",
            "anyhow",
            "tempfile",
        ],
        "kinematics knows nothing of files, threads or marker data",
    ),
    (
        "handpose-synth",
        &["handpose-io", "rayon", "csv", "plotters", "clap", "anyhow"],
        "synthesis writes no files",
    ),
    (
        "handpose-calibration",
        &[
            "handpose-io",
            "handpose-tracking",
            "csv",
            "plotters",
            "clap",
            "indicatif",
            "anyhow",
        ],
        "calibration knows no file formats",
    ),
    (
        "handpose-tracking",
        &[
            "handpose-io",
            "handpose-calibration",
            "csv",
            "plotters",
            "clap",
            "indicatif",
            "anyhow",
        ],
        "tracking knows no file formats",
    ),
    (
        "handpose-evaluate",
        &[
            "handpose-io",
            "handpose-calibration",
            "handpose-plot",
            "handpose",
            "csv",
            "plotters",
            "clap",
            "indicatif",
            "anyhow",
        ],
        "evaluation measures the tracker, it reads no files",
    ),
    (
        "handpose-fill",
        &[
            "handpose-io",
            "handpose-tracking",
            "handpose-calibration",
            "handpose-plot",
            "handpose",
            "csv",
            "plotters",
            "clap",
            "indicatif",
            "anyhow",
        ],
        "filling reads no files and knows no tracker",
    ),
    (
        "handpose-io",
        &[
            "handpose-tracking",
            "handpose-calibration",
            "handpose-genetic",
            "plotters",
            "clap",
            "indicatif",
            "anyhow",
            "rayon",
        ],
        "io knows formats, not algorithms",
    ),
    (
        "handpose-view",
        &[
            "handpose-tracking",
            "handpose-calibration",
            "handpose-genetic",
            "handpose-synth",
            "plotters",
            "clap",
            "anyhow",
            "rayon",
        ],
        "the viewer takes tables and a model",
    ),
    (
        "handpose-plot",
        &["handpose-*", "clap", "anyhow"],
        "plots take plain data",
    ),
];

fn matches(pattern: &str, name: &str) -> bool {
    match pattern.strip_suffix('*') {
        Some(prefix) => name.starts_with(prefix),
        None => name == pattern,
    }
}

#[test]
fn dependency_boundaries() {
    let mut violations = Vec::new();
    for (krate, forbidden, why) in BOUNDARIES {
        let deps = cargo_tree(krate, &["-e", "normal", "--format", "{p}"]);
        let mut names: Vec<&str> = deps
            .iter()
            .filter_map(|l| l.split_whitespace().next())
            .filter(|n| n != krate)
            .collect();
        names.sort_unstable();
        names.dedup();
        let hits: Vec<&str> = names
            .into_iter()
            .filter(|n| forbidden.iter().any(|p| matches(p, n)))
            .collect();
        if !hits.is_empty() {
            violations.push(format!("{krate} depends on {}: {why}", hits.join(", ")));
        }
    }
    assert!(
        violations.is_empty(),
        "boundaries violated:\n{}",
        violations.join("\n")
    );
}

#[test]
fn xtask_builds_kinematics_without_the_file_it_regenerates() {
    let features = cargo_tree("xtask", &["-e", "features", "-i", "handpose-kinematics"]);
    assert!(
        !features.iter().any(|l| l.contains("\"embedded\"")),
        "xtask enables kinematics' embedded:\n{}",
        features.join("\n")
    );
}

/// Every `.rs` file under `dir`, recursively.
fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The workspace's crate directories (`crates/*` and `xtask`).
fn crate_dirs() -> Vec<PathBuf> {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(root().join("crates"))
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.join("Cargo.toml").is_file())
        .collect();
    dirs.push(root().join("xtask"));
    dirs.sort();
    dirs
}

#[test]
fn only_the_cli_and_xtask_print() {
    let mut offenders = Vec::new();
    for dir in crate_dirs() {
        let name = dir.file_name().unwrap().to_string_lossy().into_owned();
        if name == "cli" || name == "xtask" {
            continue;
        }
        let mut files = Vec::new();
        rust_files(&dir.join("src"), &mut files);
        for f in files {
            let text = std::fs::read_to_string(&f).unwrap();
            for (i, line) in text.lines().enumerate() {
                let code = line.trim_start();
                if code.starts_with("//") {
                    continue; // doc examples may print
                }
                if ["println!", "eprintln!", "print!(", "eprint!(", "dbg!("]
                    .iter()
                    .any(|m| code.contains(m))
                {
                    offenders.push(format!("{}:{}: {code}", f.display(), i + 1));
                }
            }
        }
    }
    assert!(
        offenders.is_empty(),
        "library code prints (return the text, let the CLI print it):\n{}",
        offenders.join("\n")
    );
}

/// `path` with its `.` and `..` components resolved lexically (links not followed).
fn normalize(path: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            std::path::Component::ParentDir => {
                out.pop();
            }
            std::path::Component::CurDir => {}
            other => out.push(other),
        }
    }
    out
}

#[test]
fn include_str_stays_inside_its_crate() {
    let mut offenders = Vec::new();
    let mut seen = 0;
    for dir in crate_dirs() {
        let crate_dir = normalize(&dir);
        let mut files = Vec::new();
        for sub in ["src", "tests", "examples", "benches"] {
            rust_files(&dir.join(sub), &mut files);
        }
        for f in files {
            let text = std::fs::read_to_string(&f).unwrap();
            for m in ["include_str!(\"", "include_bytes!(\""] {
                for (at, _) in text.match_indices(m) {
                    let rest = &text[at + m.len()..];
                    let Some(end) = rest.find('"') else { continue };
                    let target = f.parent().unwrap().join(&rest[..end]);
                    seen += 1;
                    // Lexically: a symbolic link into the crate does not make a file outside
                    // it part of the package.
                    let inside = normalize(&target).starts_with(&crate_dir);
                    if !inside {
                        offenders.push(format!("{}: {}", f.display(), &rest[..end]));
                    }
                }
            }
        }
    }
    assert!(seen > 0, "no include_str! found: the scan is broken");
    assert!(
        offenders.is_empty(),
        "include_str!/include_bytes! outside the crate (cargo package drops it):\n{}",
        offenders.join("\n")
    );
}

/// The modules of `src` (files and directories directly under it, the root excluded) and,
/// per module, the modules it names as `crate::NAME`.
fn module_graph(src: &Path) -> Vec<(String, Vec<String>)> {
    let mut modules: Vec<(String, Vec<PathBuf>)> = Vec::new();
    for e in std::fs::read_dir(src).unwrap().flatten() {
        let p = e.path();
        let stem = p.file_stem().unwrap().to_string_lossy().into_owned();
        if stem == "lib" || stem == "main" {
            continue;
        }
        let mut files = Vec::new();
        if p.is_dir() {
            rust_files(&p, &mut files);
        } else if p.extension().is_some_and(|x| x == "rs") {
            files.push(p.clone());
        }
        match modules.iter_mut().find(|(n, _)| *n == stem) {
            Some((_, f)) => f.extend(files),
            None => modules.push((stem, files)),
        }
    }
    let names: Vec<String> = modules.iter().map(|(n, _)| n.clone()).collect();
    modules
        .into_iter()
        .map(|(name, files)| {
            let text: String = files
                .iter()
                .filter(|f| !f.ends_with("tests.rs"))
                .map(|f| std::fs::read_to_string(f).unwrap())
                .collect();
            let uses = names
                .iter()
                .filter(|m| **m != name && text.contains(&format!("crate::{m}")))
                .cloned()
                .collect();
            (name, uses)
        })
        .collect()
}

#[test]
fn io_has_no_module_cycles() {
    let graph = module_graph(&root().join("crates/io/src"));
    assert!(graph.len() > 5, "the scan found {} modules", graph.len());
    // Depth-first search for a back edge.
    fn visit<'a>(
        g: &'a [(String, Vec<String>)],
        m: &'a str,
        path: &mut Vec<&'a str>,
        done: &mut Vec<&'a str>,
    ) -> Option<String> {
        if let Some(i) = path.iter().position(|p| *p == m) {
            return Some(format!("{} -> {m}", path[i..].join(" -> ")));
        }
        if done.contains(&m) {
            return None;
        }
        path.push(m);
        let (_, uses) = g.iter().find(|(n, _)| n == m)?;
        for u in uses {
            if let Some(c) = visit(g, u, path, done) {
                return Some(c);
            }
        }
        path.pop();
        done.push(m);
        None
    }
    let mut done = Vec::new();
    for (m, _) in &graph {
        let cycle = visit(&graph, m, &mut Vec::new(), &mut done);
        assert!(
            cycle.is_none(),
            "module cycle in handpose-io: {}",
            cycle.unwrap()
        );
    }
}

/// The longest library source file, in lines, not counting `#[cfg(test)]` modules.
const MAX_FILE_LINES: usize = 600;
/// The longest library function, in lines from `fn` to its closing brace.
const MAX_FN_LINES: usize = 100;

/// Items allowed over the limits, each with its length: `(path, Some(fn_name) or None for
/// the file, lines)`. An entry allows its item up to that length and no further; an entry
/// whose item is back under the limit fails the check until it is removed. Empty: every
/// library file and function is within the limits.
const SIZE_ALLOWLIST: &[(&str, Option<&str>, usize)] = &[];

/// Whether `attrs` contain `#[cfg(test)]` (or a `cfg` naming `test`, e.g. `all(test, ..)`).
fn is_cfg_test(attrs: &[syn::Attribute]) -> bool {
    attrs.iter().any(|a| {
        a.path().is_ident("cfg")
            && matches!(&a.meta, syn::Meta::List(l)
                if l.tokens.clone().into_iter().any(|t| t.to_string() == "test"))
    })
}

/// The first line of an item: its first attribute (doc comments included) or `start`.
fn first_line(attrs: &[syn::Attribute], start: proc_macro2::Span) -> usize {
    attrs
        .first()
        .map_or(start, |a| a.pound_token.span)
        .start()
        .line
}

/// Collects the functions over [`MAX_FN_LINES`] and the lines of `#[cfg(test)]` items.
#[derive(Default)]
struct SizeVisitor {
    /// `(line, name, lines)` of each function longer than the limit.
    long_fns: Vec<(usize, String, usize)>,
    /// Lines inside `#[cfg(test)]` items, which do not count towards the file's length.
    test_lines: usize,
}

impl SizeVisitor {
    fn function(&mut self, name: &syn::Ident, sig: &syn::Signature, block: &syn::Block) {
        let start = sig.fn_token.span.start().line;
        let lines = block.brace_token.span.close().end().line - start + 1;
        if lines > MAX_FN_LINES {
            self.long_fns.push((start, name.to_string(), lines));
        }
    }
}

impl<'ast> syn::visit::Visit<'ast> for SizeVisitor {
    fn visit_item(&mut self, item: &'ast syn::Item) {
        let (attrs, span) = match item {
            syn::Item::Mod(m) => match &m.content {
                Some((brace, _)) => (&m.attrs, Some((m.mod_token.span, brace.span.close()))),
                None => (&m.attrs, None),
            },
            syn::Item::Fn(f) => (
                &f.attrs,
                Some((f.sig.fn_token.span, f.block.brace_token.span.close())),
            ),
            syn::Item::Impl(i) => (
                &i.attrs,
                Some((i.impl_token.span, i.brace_token.span.close())),
            ),
            _ => return syn::visit::visit_item(self, item),
        };
        if is_cfg_test(attrs) {
            if let Some((start, end)) = span {
                self.test_lines += end.end().line - first_line(attrs, start) + 1;
            }
            return;
        }
        syn::visit::visit_item(self, item);
    }

    fn visit_item_fn(&mut self, f: &'ast syn::ItemFn) {
        self.function(&f.sig.ident, &f.sig, &f.block);
        syn::visit::visit_item_fn(self, f);
    }

    fn visit_impl_item_fn(&mut self, f: &'ast syn::ImplItemFn) {
        if is_cfg_test(&f.attrs) {
            return;
        }
        self.function(&f.sig.ident, &f.sig, &f.block);
        syn::visit::visit_impl_item_fn(self, f);
    }

    fn visit_trait_item_fn(&mut self, f: &'ast syn::TraitItemFn) {
        if let Some(block) = &f.default {
            self.function(&f.sig.ident, &f.sig, block);
        }
        syn::visit::visit_trait_item_fn(self, f);
    }
}

/// Whether `path` is test code or generated: a `tests.rs` file, a file under a `tests/`
/// directory, or a file whose first line says `@generated` (the coefficient tables).
fn exempt_from_size(path: &Path, text: &str) -> bool {
    path.file_stem().is_some_and(|s| s == "tests")
        || path.components().any(|c| c.as_os_str() == "tests")
        || text
            .lines()
            .next()
            .is_some_and(|l| l.contains("@generated"))
}

/// No library source file (`crates/*/src/**`) over [`MAX_FILE_LINES`] lines and no library
/// function over [`MAX_FN_LINES`] lines (issue 15). Tests do not count: `tests.rs` files,
/// files under a `tests/` directory and `#[cfg(test)]` items are skipped, and so are
/// generated files (`@generated` on the first line). A function's length runs from `fn` to
/// its closing brace, nested closures and items included; a file's length is its line count
/// less its `#[cfg(test)]` items. Offenders are listed as `path:line fn_name N lines`.
#[test]
fn library_files_and_functions_are_short() {
    let root = root();
    let mut offenders = Vec::new();
    let mut measured: Vec<(String, Option<String>, usize, usize)> = Vec::new();
    let mut parsed = 0;
    for dir in crate_dirs() {
        if dir.ends_with("xtask") {
            continue;
        }
        let mut files = Vec::new();
        rust_files(&dir.join("src"), &mut files);
        files.sort();
        for f in files {
            let text = std::fs::read_to_string(&f).unwrap();
            let rel = f.strip_prefix(&root).unwrap().display().to_string();
            if exempt_from_size(f.strip_prefix(&root).unwrap(), &text) {
                continue;
            }
            let file = syn::parse_file(&text).unwrap_or_else(|e| panic!("{rel}: {e}"));
            parsed += 1;
            let mut v = SizeVisitor::default();
            syn::visit::Visit::visit_file(&mut v, &file);
            let lines = text.lines().count() - v.test_lines;
            if lines > MAX_FILE_LINES {
                measured.push((rel.clone(), None, 1, lines));
            }
            for (line, name, n) in v.long_fns {
                measured.push((rel.clone(), Some(name), line, n));
            }
        }
    }
    assert!(parsed > 50, "the size check parsed only {parsed} files");
    for (path, name, line, n) in &measured {
        let allowed = SIZE_ALLOWLIST
            .iter()
            .find(|(p, f, _)| p == path && f.as_deref() == name.as_deref())
            .map(|&(_, _, max)| max);
        if allowed.is_some_and(|max| *n <= max) {
            continue;
        }
        let what = name.as_deref().unwrap_or("(file)");
        let limit = if name.is_some() {
            MAX_FN_LINES
        } else {
            MAX_FILE_LINES
        };
        let grew = allowed.map_or(String::new(), |max| format!(", grew from {max}"));
        offenders.push(format!(
            "{path}:{line} {what} {n} lines (limit {limit}{grew})"
        ));
    }
    for (path, name, max) in SIZE_ALLOWLIST {
        if !measured
            .iter()
            .any(|(p, f, _, _)| p == path && f.as_deref() == *name)
        {
            let what = name.unwrap_or("(file)");
            offenders.push(format!(
                "{path} {what}: allowlisted at {max} lines but now within the limit: remove the entry"
            ));
        }
    }
    assert!(
        offenders.is_empty(),
        "library code too long (split it into modules or functions named for their step):\n{}",
        offenders.join("\n")
    );
}

/// The units of the figures a crate's documentation must not state: accuracy (`%`),
/// residuals and distances (`mm`) and times (`s`, `ms`, `µs`). Measured figures live in
/// docs/results.md and docs/benchmarks.md only, where each stands beside the command that
/// gave it; a crate doc that restates one drifts (issue 15: "43 ms" against 25.9 ms, an
/// "asserted 99.99 %" where 99.9 % was asserted). A parameter's value is named by its field
/// or constant, whose own doc states it.
const FIGURE_UNITS: &[&str] = &["%", "ms", "µs", "mm", "s"];

/// The figures in one documentation line: a number, an optional space, then one of
/// [`FIGURE_UNITS`] not followed by a letter or digit (so `3 scales` and `s1` are not).
fn figures(line: &str) -> Vec<String> {
    let chars: Vec<char> = line.chars().collect();
    let mut out = Vec::new();
    for i in 0..chars.len() {
        let ends_number = chars[i].is_ascii_digit()
            && !chars.get(i + 1).is_some_and(|c| c.is_ascii_digit())
            && !(chars.get(i + 1) == Some(&'.')
                && chars.get(i + 2).is_some_and(|c| c.is_ascii_digit()));
        if !ends_number {
            continue;
        }
        let mut k = i + 1;
        if chars
            .get(k)
            .is_some_and(|c| [' ', '\u{a0}', '\u{202f}'].contains(c))
        {
            k += 1;
        }
        for unit in FIGURE_UNITS {
            let u: Vec<char> = unit.chars().collect();
            if chars.get(k..k + u.len()) == Some(&u[..])
                && !chars.get(k + u.len()).is_some_and(|c| c.is_alphanumeric())
            {
                let start = (0..=i)
                    .rev()
                    .take_while(|&j| chars[j].is_ascii_digit() || chars[j] == '.')
                    .last()
                    .unwrap_or(i);
                out.push(chars[start..k + u.len()].iter().collect());
            }
        }
    }
    out
}

#[test]
fn the_figure_scanner_finds_figures_and_only_figures() {
    assert_eq!(
        figures("43 ms for five digits, 99.99 % and 0.25 µs"),
        ["43 ms", "99.99 %", "0.25 µs"]
    );
    assert_eq!(
        figures("stays 1.7–3.1 mm off; about 1.4 s"),
        ["3.1 mm", "1.4 s"]
    );
    assert!(figures("glove13's 3 scales, s1 and s2 at 10 Hz; lien7 2 smoothing").is_empty());
}

/// No crate documentation (the `//!` lines of `crates/*/src/lib.rs` and `main.rs`, code
/// blocks aside) states a figure with a unit of [`FIGURE_UNITS`]; it links to
/// docs/results.md or docs/benchmarks.md instead.
#[test]
fn crate_docs_state_no_measured_figures() {
    let mut offenders = Vec::new();
    for dir in crate_dirs() {
        for root_file in ["src/lib.rs", "src/main.rs"] {
            let path = dir.join(root_file);
            let Ok(text) = std::fs::read_to_string(&path) else {
                continue;
            };
            let mut in_code = false;
            for (i, line) in text.lines().enumerate() {
                let Some(doc) = line.trim_start().strip_prefix("//!") else {
                    continue;
                };
                if doc.trim_start().starts_with("```") {
                    in_code = !in_code;
                    continue;
                }
                if in_code {
                    continue;
                }
                for f in figures(doc) {
                    offenders.push(format!("{}:{}: {f}", path.display(), i + 1));
                }
            }
        }
    }
    assert!(
        offenders.is_empty(),
        "crate docs state figures (say where they are measured: docs/results.md, docs/benchmarks.md; name a parameter by its field):\n{}",
        offenders.join("\n")
    );
}
