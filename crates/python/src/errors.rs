//! Rust errors as Python exceptions: `HandposeError` and its three subclasses, each raised
//! with the Rust error's one-line message.
//!
//! * `FileError`: a file cannot be read or written, or is not what its extension says
//!   (the message starts with the path).
//! * `ModelError`: the hand model or a marker set is invalid, or a `MODEL.json` is wrong.
//! * `InputError`: the data or an argument is refused (empty sequence, no marker of the set,
//!   a bad option value, too few palm markers to calibrate...).

use std::path::Path;

use handpose::io::IoError;
use handpose::pipeline::PipelineError;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;

pyo3::create_exception!(
    handpose,
    HandposeError,
    PyException,
    "Every error of handpose; the message is the Rust error's."
);
pyo3::create_exception!(
    handpose,
    FileError,
    HandposeError,
    "A file cannot be read or written, or is not what its extension says."
);
pyo3::create_exception!(
    handpose,
    ModelError,
    HandposeError,
    "The hand model or a marker set is invalid (or a MODEL.json is wrong)."
);
pyo3::create_exception!(
    handpose,
    InputError,
    HandposeError,
    "The markers or an argument are refused."
);

/// An `InputError` with `msg`.
pub fn input(msg: impl Into<String>) -> PyErr {
    InputError::new_err(msg.into())
}

/// A `ModelError` with `msg`.
pub fn model(msg: impl Into<String>) -> PyErr {
    ModelError::new_err(msg.into())
}

/// The exception class of a pipeline error (see the module docs).
fn class_of(e: &PipelineError) -> fn(String) -> PyErr {
    match e {
        PipelineError::Io(_) | PipelineError::File { .. } | PipelineError::Plot(_) => {
            FileError::new_err
        }
        PipelineError::Kinematics(_) => ModelError::new_err,
        _ => InputError::new_err,
    }
}

/// A pipeline error as its exception, the message as the Rust error says it.
pub fn pipeline(e: PipelineError) -> PyErr {
    class_of(&e)(e.to_string())
}

/// A pipeline error about the file `path`: the message names the file once (as the
/// `handpose` command says it).
pub fn at(path: Option<&Path>, e: PipelineError) -> PyErr {
    match path {
        Some(p) if e.path().is_none() => class_of(&e)(format!("{}: {e}", p.display())),
        _ => pipeline(e),
    }
}

/// A `MODEL.json` that cannot be read: `FileError` when the file cannot be read at all,
/// `ModelError` when it is read but is not a valid model.
pub fn model_file(e: IoError) -> PyErr {
    match e {
        IoError::Io { .. } => FileError::new_err(e.to_string()),
        _ => ModelError::new_err(e.to_string()),
    }
}

/// Shows `msg` as a Python `UserWarning` (what the command prints as `warning:`).
pub fn warn(py: Python<'_>, msg: &str) -> PyResult<()> {
    py.import("warnings")?.call_method1("warn", (msg,))?;
    Ok(())
}
