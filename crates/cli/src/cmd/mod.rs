//! The commands. Each is a few calls into `handpose::pipeline`; this file only adds the
//! paths to error messages, the progress bars and the summaries.

mod calibrate;
mod convert;
mod demo;
mod inspect;
mod model;
mod synth;
mod track;

use std::path::{Component, Path, PathBuf};

use anyhow::{Result, anyhow};
use handpose::markers::{LengthUnit, MarkerSequence};
use handpose::pipeline::{self, PipelineError};

use crate::ui::usage;

pub use calibrate::calibrate;
pub use convert::convert;
pub use demo::demo;
pub use inspect::inspect;
pub use model::{model, osim};
pub use synth::synth;
pub use track::track;

/// An error about `path`: the message names the file once.
pub(crate) fn at(path: &Path, e: PipelineError) -> anyhow::Error {
    if e.path().is_some() {
        anyhow!(e)
    } else {
        anyhow!("{}: {e}", path.display())
    }
}

/// Reads a marker file, printing the reader's warnings (a truncated C3D...).
pub(crate) fn load_file(
    path: &Path,
    units: Option<LengthUnit>,
) -> Result<handpose::io::MarkerFile> {
    let file = pipeline::load_marker_file(path, units).map_err(|e| at(path, e))?;
    for w in &file.warnings {
        crate::ui::warn(&format!("{}: {w}", path.display()));
    }
    Ok(file)
}

fn load(path: &Path, units: Option<LengthUnit>) -> Result<MarkerSequence> {
    Ok(load_file(path, units)?.sequence)
}

/// Refuses `-` as an output path: every output is a file (or a directory) of its own.
pub(crate) fn not_stdout(path: &Path, what: &str) -> Result<()> {
    if path.as_os_str() == "-" {
        return Err(usage(format!(
            "{what} -: writing to stdout is not supported; give a file name"
        )));
    }
    Ok(())
}

/// Whether `a` and `b` are the same existing file, through whatever paths (symbolic links,
/// `..`, hard links).
fn same_file(a: &Path, b: &Path) -> bool {
    let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) else {
        return false;
    };
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        ma.dev() == mb.dev() && ma.ino() == mb.ino()
    }
    #[cfg(not(unix))]
    {
        let _ = (ma, mb);
        matches!((a.canonicalize(), b.canonicalize()), (Ok(x), Ok(y)) if x == y)
    }
}

/// `path` absolute, `.` and `..` taken out, the symbolic links of its longest existing
/// ancestor followed: two spellings of one path compare equal, whether it exists or not.
fn resolved(path: &Path) -> PathBuf {
    let abs = std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf());
    let mut out = PathBuf::new();
    for c in abs.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => {
                out.pop();
            }
            c => out.push(c),
        }
    }
    let (mut head, mut rest) = (out.clone(), Vec::new());
    while let Some(name) = head.file_name().map(|n| n.to_os_string()) {
        if let Ok(mut real) = head.canonicalize() {
            real.extend(rest.iter().rev());
            return real;
        }
        rest.push(name);
        head.pop();
    }
    out
}

/// Whether `a` and `b` name the same file, existing or not (through whatever paths).
pub(crate) fn same_path(a: &Path, b: &Path) -> bool {
    same_file(a, b) || resolved(a) == resolved(b)
}

/// Refuses to write `output` when it is one of the `inputs`.
pub(crate) fn not_an_input(output: &Path, inputs: &[&Path]) -> Result<()> {
    if let Some(i) = inputs.iter().find(|i| same_file(output, i)) {
        return Err(usage(format!(
            "{}: the output is the input {}; give another output path",
            output.display(),
            i.display()
        )));
    }
    Ok(())
}
