//! Marker files and result tables: the only handpose crate that knows file formats.
//!
//! Reading gives a [`MarkerSequence`] (names, rate, samples in mm, missing
//! samples explicit) from any of:
//!
//! | extension | module | format |
//! | --- | --- | --- |
//! | `.c3d` | [`c3d`] | C3D, Intel / DEC / MIPS, float or integer points (own reader) |
//! | `.tsv` | [`tsv`] | Qualisys QTM TSV export |
//! | `.trc` | [`trc`] | OpenSim TRC (`PathFileType 4`) |
//! | `.csv` | [`csv_long`] | the long CSV of the command-line contract |
//!
//! [`read_markers`] and [`write_markers`] dispatch on the extension
//! (case-insensitive); [`read_markers_with`] takes [`ReadOptions`] (a units
//! override for files whose numbers are not what they say, or say nothing).
//! Each module also has functions on bytes or text, without a path.
//! [`tables`] writes and reads `joints.csv` and `markers.csv`;
//! [`model_json`] writes and reads `MODEL.json` and `TRUTH.json` (the hand
//! model, its calibration and true joint angles); [`bvh`] writes the posture
//! sequence as a BVH animation. Every writer goes through [`write_atomically`]:
//! a failed write leaves no file behind.
//!
//! Bad input is an error, never a panic: path-level functions return
//! [`IoError`] (always with the path), text readers a [`ParseError`] (with the
//! 1-based line), the C3D reader a [`c3d::C3dError`] (with the byte offset),
//! the JSON readers a [`JsonError`] (with line and column).
//! No reader allocates from a count it has not checked against the bytes
//! present.
//!
//! # Example
//!
//! ```
//! use handpose_io::{read_markers, write_markers, tables::{JointTable, MarkerTable}};
//! use handpose_markers::MarkerSequence;
//!
//! let dir = tempfile::tempdir()?;
//! let mut seq = MarkerSequence::new(vec!["thumb_tip".into(), "index_tip".into()], 100.0)?;
//! seq.push_frame(&[Some([10.0, 20.0, 30.0]), None])?;
//! seq.push_frame(&[Some([10.5, 20.0, 30.0]), Some([1.0, 2.0, 3.0])])?;
//!
//! // Every format round-trips (C3D in float form stores f32: these values fit).
//! for ext in ["c3d", "tsv", "trc", "csv"] {
//!     let path = dir.path().join(format!("take.{ext}"));
//!     write_markers(&path, &seq)?;
//!     let back = read_markers(&path)?;
//!     assert_eq!(back.names(), seq.names());
//!     assert_eq!(back.samples(), seq.samples());
//! }
//!
//! // A result table.
//! let joints = JointTable { names: vec!["index_mcp_flex".into()], rate_hz: 100.0,
//!                           rows: vec![vec![12.5], vec![13.0]] };
//! joints.write_file(&dir.path().join("joints.csv"))?;
//! let text = std::fs::read_to_string(dir.path().join("joints.csv"))?;
//! assert_eq!(text, "frame,time_s,index_mcp_flex\n0,0.0,12.5\n1,0.01,13.0\n");
//!
//! // Bad input says where.
//! std::fs::write(dir.path().join("bad.csv"), "frame,time_s,marker,x_mm,y_mm,z_mm\n0,0,a,1,x,3\n")?;
//! let err = read_markers(&dir.path().join("bad.csv")).unwrap_err();
//! assert!(err.to_string().ends_with("bad.csv: line 2: column 5: expected a number, found \"x\""));
//! # let _ = MarkerTable { names: vec![], rate_hz: 1.0, frames: vec![] };
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![deny(missing_docs)]

pub mod atomic;
pub mod bvh;
pub mod c3d;
pub mod csv_long;
mod error;
pub mod model_json;
pub mod mot;
pub mod osim;
pub mod tables;
mod text;
pub mod trc;
pub mod tsv;

use std::path::Path;

pub use atomic::write_atomically;
pub use error::{IoError, ParseError, ParseErrorKind, WriteError};
pub use handpose_markers::{LengthUnit, MarkerSequence};
pub use model_json::JsonError;

/// The marker file formats, as chosen by extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Format {
    /// `.c3d`
    C3d,
    /// `.tsv` (Qualisys)
    Tsv,
    /// `.trc` (OpenSim)
    Trc,
    /// `.csv` (long format)
    Csv,
}

impl Format {
    /// The format of a path by its extension (case-insensitive), `None` if unknown.
    pub fn from_path(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "c3d" => Some(Self::C3d),
            "tsv" => Some(Self::Tsv),
            "trc" => Some(Self::Trc),
            "csv" => Some(Self::Csv),
            _ => None,
        }
    }

    /// The usual extension (lower case, no dot).
    pub fn extension(self) -> &'static str {
        match self {
            Self::C3d => "c3d",
            Self::Tsv => "tsv",
            Self::Trc => "trc",
            Self::Csv => "csv",
        }
    }
}

/// Options of [`read_markers_with`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ReadOptions {
    /// The unit of the file's coordinates, replacing what the file says (C3D
    /// `POINT:UNITS`, TRC `Units`) or assumes (mm for TSV and CSV). `None`:
    /// use the file's own unit.
    pub units: Option<LengthUnit>,
}

fn format_of(path: &Path) -> Result<Format, IoError> {
    Format::from_path(path).ok_or_else(|| IoError::UnknownFormat {
        path: path.to_path_buf(),
        extension: path
            .extension()
            .map(|e| e.to_string_lossy().into_owned())
            .unwrap_or_default(),
    })
}

/// Reads a marker file (format from the extension) into a sequence in mm.
pub fn read_markers(path: &Path) -> Result<MarkerSequence, IoError> {
    read_markers_with(path, &ReadOptions::default())
}

/// Reads a marker file with options (see [`ReadOptions`]).
pub fn read_markers_with(path: &Path, opts: &ReadOptions) -> Result<MarkerSequence, IoError> {
    let format = format_of(path)?;
    let bytes = std::fs::read(path).map_err(|error| IoError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    read_markers_from(&bytes, format, opts).map_err(|e| e.with_path(path))
}

/// An error of [`read_markers_from`]: the file's own error, without a path.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FormatError {
    /// A text format error.
    #[error("{0}")]
    Parse(ParseError),
    /// A C3D error.
    #[error("{0}")]
    C3d(c3d::C3dError),
}

impl FormatError {
    /// Attaches the file path.
    pub fn with_path(self, path: &Path) -> IoError {
        let path = path.to_path_buf();
        match self {
            Self::Parse(error) => IoError::Parse { path, error },
            Self::C3d(error) => IoError::C3d { path, error },
        }
    }
}

/// Reads marker data of a known format from memory.
pub fn read_markers_from(
    bytes: &[u8],
    format: Format,
    opts: &ReadOptions,
) -> Result<MarkerSequence, FormatError> {
    match format {
        Format::C3d => c3d::read(bytes)
            .and_then(|f| f.to_sequence(opts.units))
            .map_err(FormatError::C3d),
        Format::Tsv => text::utf8(bytes)
            .and_then(|t| tsv::parse_file(t, opts.units))
            .map(|f| f.sequence)
            .map_err(FormatError::Parse),
        Format::Trc => text::utf8(bytes)
            .and_then(|t| trc::parse_with(t, opts.units))
            .map_err(FormatError::Parse),
        Format::Csv => csv_long::parse_with(bytes, opts.units).map_err(FormatError::Parse),
    }
}

/// Writes a sequence (format from the extension) whole or not at all.
/// C3D files are written in Intel float form ([`c3d::WriteOptions::default`]).
pub fn write_markers(path: &Path, seq: &MarkerSequence) -> Result<(), IoError> {
    write_markers_c3d(path, seq, &c3d::WriteOptions::default())
}

/// Like [`write_markers`], with the C3D options used when the path is `.c3d`.
pub fn write_markers_c3d(
    path: &Path,
    seq: &MarkerSequence,
    c3d_opts: &c3d::WriteOptions,
) -> Result<(), IoError> {
    let format = format_of(path)?;
    let werr = |error: WriteError| IoError::Write {
        path: path.to_path_buf(),
        error,
    };
    // Encode fully in memory first so that a format error writes nothing.
    let mut bytes = Vec::new();
    match format {
        Format::C3d => bytes = c3d::encode(seq, c3d_opts).map_err(werr)?,
        Format::Tsv => tsv::write(&mut bytes, seq).map_err(werr)?,
        Format::Trc => {
            let name = path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            trc::write(&mut bytes, seq, &name).map_err(werr)?;
        }
        Format::Csv => csv_long::write(&mut bytes, seq).map_err(werr)?,
    }
    write_atomically(path, |w| w.write_all(&bytes))
}
