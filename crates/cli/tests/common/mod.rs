//! What every test of the `handpose` binary needs: the vendored real excerpt and a way to
#![allow(dead_code)] // each test binary uses some of these
//! run the binary.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The vendored 800-frame excerpt of the real recording.
pub fn excerpt() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/hand_embodiment/recording_excerpt.tsv")
}

/// Runs `handpose` with `args` in `dir`.
pub fn run(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_handpose"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the handpose binary runs")
}

/// The standard output of a run, as text.
pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// The standard error of a run, as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Runs and requires exit status 0.
pub fn succeeds(dir: &Path, args: &[&str]) -> Output {
    let o = run(dir, args);
    assert!(
        o.status.success(),
        "handpose {args:?} failed with {:?}: {}",
        o.status.code(),
        stderr(&o)
    );
    o
}

/// Runs, requires exit status 0 and gives the standard output.
pub fn ok(dir: &Path, args: &[&str]) -> String {
    stdout(&succeeds(dir, args))
}

/// Runs and requires exit status 1 with exactly one `handpose: error:` line naming `what`;
/// gives that line.
pub fn fails(dir: &Path, args: &[&str], what: &str) -> String {
    let o = run(dir, args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "handpose {args:?}: {err}");
    let lines: Vec<&str> = err.lines().collect();
    assert_eq!(lines.len(), 1, "one line expected, got {err:?}");
    assert!(lines[0].starts_with("handpose: error: "), "{err:?}");
    assert!(lines[0].contains(what), "{err:?} should name {what:?}");
    err
}

/// Runs and requires exit status `code` with stderr naming `what`: for status 1 the one
/// `handpose: error:` line of [`fails`], for status 2 clap's usage error.
pub fn exits(dir: &Path, args: &[&str], code: i32, what: &str) {
    if code == 1 {
        fails(dir, args, what);
        return;
    }
    let o = run(dir, args);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(code), "handpose {args:?}: {err}");
    assert!(err.contains(what), "{err:?} should name {what:?}");
}

/// The names in `dir`, sorted.
pub fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}
