//! What every test of the `handpose` binary needs: the vendored real excerpt and a way to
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
