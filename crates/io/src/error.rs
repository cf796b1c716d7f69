//! Error types shared by the readers and writers.
//!
//! Messages are lowercase and carry the inner detail themselves (no `source()`
//! chain), so a caller can print one line: `path: line 14: column 5: ...`.
//!
//! Every error type of the crate is defined here, so that this module is a leaf: the format
//! modules use it (and re-export their own type), it uses none of them.

use std::path::{Path, PathBuf};

use handpose_kinematics::KinematicsError;
use handpose_markers::SequenceError;

/// Longest excerpt of offending input quoted in an error message.
const QUOTE_MAX: usize = 40;

/// Shortens offending input for an error message.
pub(crate) fn quote(s: &str) -> String {
    if s.chars().count() <= QUOTE_MAX {
        s.to_string()
    } else {
        let mut out: String = s.chars().take(QUOTE_MAX).collect();
        out.push('…');
        out
    }
}

/// What is wrong with a marker-set document (the path is added by [`IoError::MarkerSet`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MarkerSetError {
    /// A JSON file that is not a marker set (serde_json's message and position).
    #[error("not a marker set: {0}")]
    Json(String),
    /// RON that does not parse as a marker set (ron's position and message).
    #[error("cannot parse marker set RON: {0}")]
    Ron(String),
    /// A marker set that does not validate.
    #[error("{0}")]
    Invalid(#[from] KinematicsError),
}

/// What is wrong with a model RON text (`fixtures/models/*.ron`, `handpose model`'s text).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ModelRonError {
    /// RON that does not parse as a model (ron's position and message).
    #[error("cannot parse model RON: {0}")]
    Syntax(String),
    /// A model that does not validate.
    #[error("{0}")]
    Invalid(#[from] KinematicsError),
}

/// An error in a C3D file, with the byte offset where it was found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("byte {offset}: {kind}")]
pub struct C3dError {
    /// Offset from the start of the file.
    pub offset: u64,
    /// What was wrong.
    pub kind: C3dErrorKind,
}

/// What was wrong in a C3D file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum C3dErrorKind {
    /// The file ends before something it announces.
    #[error("file ends early: {what} needs {needed} bytes, {available} present")]
    Truncated {
        /// What was being read.
        what: String,
        /// Bytes needed from the offset.
        needed: u64,
        /// Bytes present from the offset.
        available: u64,
    },
    /// The header's second byte is not the C3D key 0x50.
    #[error("not a c3d file: expected key 0x50 in the second header byte, found {0:#04x}")]
    NotC3d(u8),
    /// The header points to a parameter block that cannot be one.
    #[error("parameter section block {0} is invalid, expected 2 or more")]
    BadParameterBlock(u8),
    /// An unknown processor type.
    #[error("unknown processor type {0}, expected 84 (intel), 85 (dec) or 86 (mips)")]
    BadProcessor(u8),
    /// A parameter with an unknown data type.
    #[error("parameter {name:?} has data type {found}, expected -1, 1, 2 or 4")]
    BadParameterType {
        /// Parameter name.
        name: String,
        /// The type byte.
        found: i8,
    },
    /// A value that does not make sense (rate, frame count...).
    #[error("{what} is {found}, expected {expected}")]
    BadValue {
        /// Which value.
        what: String,
        /// Its value.
        found: String,
        /// What it should be.
        expected: &'static str,
    },
    /// A coordinate is infinite.
    #[error("frame {frame}, point {point}: coordinate {value} is not finite")]
    NonFinite {
        /// 0-based frame index.
        frame: usize,
        /// 0-based point index.
        point: usize,
        /// The value.
        value: f32,
    },
    /// `POINT:UNITS` is not a unit the reader knows.
    #[error("unknown POINT:UNITS {0:?}, expected mm, cm, m or in")]
    UnknownUnit(String),
    /// The points do not make a valid marker sequence.
    #[error("{0}")]
    Sequence(SequenceError),
}

/// What is wrong with a `MODEL.json` / `TRUTH.json` document (the path is added by
/// [`IoError::Json`]).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum JsonError {
    /// Not JSON, or not the schema (a missing field, a wrong type, an unknown DOF
    /// name, a number out of range): serde_json's message and position (1-based).
    #[error("line {line}, column {column}: {message}")]
    Syntax {
        /// 1-based line (0 when the error has no position).
        line: usize,
        /// 1-based column.
        column: usize,
        /// What serde_json found wrong.
        message: String,
    },
    /// `format` names another format or version.
    #[error("format {found:?} is not supported, expected {expected:?}")]
    UnsupportedFormat {
        /// The file's `format`.
        found: String,
        /// [`FORMAT`].
        expected: &'static str,
    },
    /// A section the reader needs is absent.
    #[error("missing {0}")]
    Missing(&'static str),
    /// The summary (`hand`, `digits`) disagrees with the model.
    #[error("{field} is {file}, but the model says {model}")]
    Disagrees {
        /// The summary field, e.g. `digits.index.scales`.
        field: String,
        /// Its value in the file.
        file: String,
        /// The model's value.
        model: String,
    },
    /// The model, the marker set or a scale factor is invalid.
    #[error("{0}")]
    Model(KinematicsError),
    /// `rate_hz` is not finite and positive.
    #[error("rate_hz must be finite and positive, got {0}")]
    BadRate(f64),
    /// A frame of `TRUTH.json` (or a posture to write) is inconsistent.
    #[error("frame {index}: {why}")]
    Frame {
        /// 0-based index in `frames` (or in the postures written).
        index: usize,
        /// What is wrong.
        why: String,
    },
    /// A value to write is NaN or infinite (JSON cannot hold it).
    #[error("frame {frame}, {name}: value {value} is not finite (json has no nan or infinity)")]
    NonFinite {
        /// 0-based frame index.
        frame: usize,
        /// The DOF name.
        name: &'static str,
        /// The value.
        value: f64,
    },
}

impl JsonError {
    /// Attaches the file path.
    pub fn with_path(self, path: &Path) -> IoError {
        IoError::Json {
            path: path.to_path_buf(),
            error: self,
        }
    }

    pub(crate) fn syntax(e: &serde_json::Error) -> Self {
        let full = e.to_string();
        let suffix = format!(" at line {} column {}", e.line(), e.column());
        let message = full.strip_suffix(&suffix).unwrap_or(&full).to_string();
        JsonError::Syntax {
            line: e.line(),
            column: e.column(),
            message,
        }
    }
}

/// An error while reading a text format (TSV, TRC, CSV, tables), with its line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{kind}", line_prefix(*.line))]
pub struct ParseError {
    /// 1-based line number in the file (0 when the file is empty).
    pub line: usize,
    /// What was wrong.
    pub kind: ParseErrorKind,
}

fn line_prefix(line: usize) -> String {
    if line == 0 {
        String::new()
    } else {
        format!("line {line}: ")
    }
}

impl ParseError {
    pub(crate) fn new(line: usize, kind: ParseErrorKind) -> Self {
        Self { line, kind }
    }
}

/// What was wrong in a text file.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ParseErrorKind {
    /// The file (or its data part) has no content.
    #[error("file is empty, expected {expected}")]
    Empty {
        /// What the reader expected to find.
        expected: &'static str,
    },
    /// Something other than what the format requires.
    #[error("expected {expected}, found {found:?}")]
    Unexpected {
        /// What the format requires here.
        expected: String,
        /// What the file has (shortened).
        found: String,
    },
    /// A field that should be a number is not one.
    #[error("column {column}: expected a number, found {found:?}")]
    BadNumber {
        /// 1-based column (field) number.
        column: usize,
        /// The field (shortened).
        found: String,
    },
    /// A coordinate or value is infinite (or NaN where NaN does not mean missing).
    #[error("column {column}: value is not finite ({found})")]
    NonFinite {
        /// 1-based column (field) number.
        column: usize,
        /// The field (shortened).
        found: String,
    },
    /// Some but not all of x, y, z of a sample are missing.
    #[error("marker {marker:?}: only some of x, y, z are missing, expected all three or none")]
    PartialSample {
        /// Marker name.
        marker: String,
    },
    /// A row has the wrong number of fields.
    #[error("expected {expected} fields, found {found}")]
    FieldCount {
        /// Fields the header implies.
        expected: usize,
        /// Fields on the line.
        found: usize,
    },
    /// A required header entry is absent.
    #[error("missing header entry {0}")]
    MissingKey(&'static str),
    /// The header says one thing and the data another.
    #[error("header says {key} is {claimed}, but {actual}")]
    Inconsistent {
        /// Header key.
        key: String,
        /// Value in the header.
        claimed: String,
        /// What the data shows.
        actual: String,
    },
    /// A unit label the reader does not know.
    #[error("unknown length unit {0:?}, expected mm, cm, m or in")]
    UnknownUnit(String),
    /// The samples do not make a valid marker sequence (bad rate, duplicate names...).
    #[error("{0}")]
    Sequence(SequenceError),
}

/// An error while writing a file (the values cannot be represented).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WriteError {
    /// The underlying writer failed.
    #[error("{0}")]
    Io(std::io::Error),
    /// A table row does not have one value per column.
    #[error("row {row}: expected {expected} values, found {found}")]
    RowWidth {
        /// 0-based row (frame) index.
        row: usize,
        /// Number of columns.
        expected: usize,
        /// Number of values in the row.
        found: usize,
    },
    /// A value is infinite (tables write NaN as an empty cell, but not infinity).
    #[error("row {row}, column {column:?}: value {} is not finite", crate::short_f64(*.value))]
    NonFinite {
        /// 0-based row (frame) index.
        row: usize,
        /// Column name.
        column: String,
        /// The value.
        value: f64,
    },
    /// A rate that is not finite and positive.
    #[error("rate must be finite and positive, got {}", crate::short_f64(*.0))]
    BadRate(f64),
    /// A column or marker name the format cannot hold.
    #[error("name {name:?} cannot be written: {reason}")]
    BadName {
        /// The name (shortened).
        name: String,
        /// Why.
        reason: &'static str,
    },
    /// A sample does not fit the chosen C3D point format.
    #[error("frame {frame}, marker {marker:?}: {} does not fit {format}", crate::short_f64(*.value))]
    OutOfRange {
        /// 0-based frame index.
        frame: usize,
        /// Marker name.
        marker: String,
        /// The value in mm.
        value: f64,
        /// The format that cannot hold it.
        format: String,
    },
    /// A size the format cannot hold (too many markers, frames...).
    #[error("{what} is {value}, but the format allows at most {max}")]
    TooLarge {
        /// What is too large.
        what: &'static str,
        /// Its value.
        value: u64,
        /// The limit.
        max: u64,
    },
    /// An invalid writer option.
    #[error("invalid option: {0}")]
    BadOption(String),
    /// A rotation that is not a unit quaternion (BVH: a posture's wrist rotation).
    #[error("row {row}: rotation is not a unit quaternion (norm {norm})")]
    NotUnitRotation {
        /// 0-based row (frame) index.
        row: usize,
        /// The quaternion's norm.
        norm: f64,
    },
}

impl From<std::io::Error> for WriteError {
    fn from(e: std::io::Error) -> Self {
        Self::Io(e)
    }
}

/// Any error of the path-level entry points, always with the file path.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IoError {
    /// The file could not be opened, read, created or renamed.
    #[error("{}: {error}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        error: std::io::Error,
    },
    /// The extension is not one of `.c3d`, `.tsv`, `.trc`, `.csv`.
    #[error("{}: unknown marker file extension {extension:?}, expected .c3d, .tsv, .trc or .csv", path.display())]
    UnknownFormat {
        /// The file.
        path: PathBuf,
        /// Its extension ("" when it has none).
        extension: String,
    },
    /// A text file (TSV, TRC, CSV, table) is malformed.
    #[error("{}: {error}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// Line and what was wrong.
        error: ParseError,
    },
    /// A C3D file is malformed.
    #[error("{}: {error}", path.display())]
    C3d {
        /// The file.
        path: PathBuf,
        /// Byte offset and what was wrong.
        error: C3dError,
    },
    /// A coordinate beyond ±[`MAX_COORDINATE_MM`](crate::MAX_COORDINATE_MM):
    /// not a marker position.
    #[error("{}: frame {frame}, marker {marker:?}: coordinate {} mm is beyond ±1e6 mm (1 km), not a marker position", path.display(), crate::short_f64(*.value))]
    Implausible {
        /// The file.
        path: PathBuf,
        /// 0-based frame index.
        frame: usize,
        /// Marker name.
        marker: String,
        /// The coordinate in mm.
        value: f64,
    },
    /// The data cannot be written in the requested format.
    #[error("{}: {error}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// What cannot be written.
        error: WriteError,
    },
    /// A `MODEL.json` / `TRUTH.json` cannot be read (malformed, not the schema,
    /// inconsistent) or written (invalid model, values JSON cannot hold).
    #[error("{}: {error}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// Where (line, column) and what was wrong.
        error: JsonError,
    },
    /// A marker-set file (RON or JSON) that is not a valid marker set.
    #[error("{}: {error}", path.display())]
    MarkerSet {
        /// The file.
        path: PathBuf,
        /// What was wrong.
        error: MarkerSetError,
    },
    /// An output directory that exists as something else.
    #[error("{}: exists and is not a directory; give a directory (new or existing) for the outputs", path.display())]
    NotADirectory {
        /// The path.
        path: PathBuf,
    },
    /// An output path without a file name (`..`, `/`).
    #[error("{}: not a file name", path.display())]
    NotAFileName {
        /// The path.
        path: PathBuf,
    },
    /// An output file whose name is taken by a directory.
    #[error("{}: is a directory; give a file name for this output (or remove the directory)", path.display())]
    IsADirectory {
        /// The path.
        path: PathBuf,
    },
}

impl IoError {
    /// The file the error is about.
    pub fn path(&self) -> &std::path::Path {
        match self {
            Self::Io { path, .. }
            | Self::UnknownFormat { path, .. }
            | Self::Parse { path, .. }
            | Self::C3d { path, .. }
            | Self::Write { path, .. }
            | Self::Implausible { path, .. }
            | Self::Json { path, .. }
            | Self::MarkerSet { path, .. }
            | Self::NotADirectory { path }
            | Self::IsADirectory { path }
            | Self::NotAFileName { path } => path,
        }
    }
}
