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
//! [`read_marker_file`] also returns the format's header [`Metadata`] and
//! the reader's warnings (a truncated C3D), and [`write_marker_file`] writes
//! the metadata back (TSV to TSV keeps every header field, C3D to C3D its
//! analog data and parameter groups), returning what it could not keep.
//!
//! A reader never invents, drops or moves a sample without saying so, and
//! its work is near-linear in the size of its input (see
//! docs/architecture.md). Rates outside [`MIN_RATE_HZ`]..=[`MAX_RATE_HZ`]
//! and coordinates beyond ±[`MAX_COORDINATE_MM`] are errors.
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
mod float;
pub mod markerset;
pub mod model_json;
pub mod model_ron;
pub mod mot;
pub mod osim;
mod parts;
pub mod report_json;
pub mod tables;
mod text;
pub mod trc;
pub mod tsv;

use std::path::Path;

use handpose_markers::Sample;

pub use atomic::write_atomically;
pub use error::{IoError, ParseError, ParseErrorKind, WriteError};
pub use handpose_markers::{LengthUnit, MarkerSequence};
pub use model_json::JsonError;

/// Lowest sampling rate a reader accepts, in hertz.
pub const MIN_RATE_HZ: f64 = 0.01;
/// Highest sampling rate a reader accepts, in hertz (motion capture runs
/// at up to some kHz; anything near this is a corrupt field).
pub const MAX_RATE_HZ: f64 = 1.0e6;
/// Largest coordinate magnitude a reader accepts, in mm (1 km): beyond it a
/// value is not a marker position but a corrupt or sentinel field.
pub const MAX_COORDINATE_MM: f64 = 1.0e6;

/// The accepted rate range, as error messages state it.
pub(crate) const RATE_RANGE_TEXT: &str = "a rate from 0.01 Hz to 1e6 Hz";

/// Whether a rate is inside [`MIN_RATE_HZ`, `MAX_RATE_HZ`].
pub fn plausible_rate(rate_hz: f64) -> bool {
    (MIN_RATE_HZ..=MAX_RATE_HZ).contains(&rate_hz)
}

/// A float for a message: shortest form, with an exponent when it is very
/// large or small (never a 300-digit decimal).
/// A value read from a 32-bit float is shown in its shortest `f32` form.
pub fn short_f64(v: f64) -> String {
    let exp = v != 0.0 && v.is_finite() && !(1e-4..1e9).contains(&v.abs());
    let f = v as f32;
    match (exp, f64::from(f) == v) {
        (true, true) => format!("{f:e}"),
        (true, false) => format!("{v:e}"),
        (false, true) => format!("{f}"),
        (false, false) => format!("{v}"),
    }
}

/// The first coordinate of a sequence beyond ±[`MAX_COORDINATE_MM`]: frame,
/// marker and value, or `None` when every coordinate is plausible.
pub fn implausible_coordinate(seq: &MarkerSequence) -> Option<(usize, usize, f64)> {
    let w = seq.marker_count().max(1);
    first_implausible(seq.samples()).map(|(i, v)| (i / w, i % w, v))
}

/// The index in `samples` and the value of the first coordinate beyond
/// ±[`MAX_COORDINATE_MM`].
fn first_implausible(samples: &[Sample]) -> Option<(usize, f64)> {
    samples.iter().enumerate().find_map(|(i, s)| {
        s.and_then(|p| p.into_iter().find(|v| v.abs() > MAX_COORDINATE_MM))
            .map(|v| (i, v))
    })
}

/// The bytes of the file at `path`, its error an [`IoError::Io`].
fn read_bytes(path: &Path) -> Result<Vec<u8>, IoError> {
    std::fs::read(path).map_err(|error| IoError::Io {
        path: path.to_path_buf(),
        error,
    })
}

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

/// The format of a marker file to read: [`format_of`], after refusing a directory.
fn input_format_of(path: &Path) -> Result<Format, IoError> {
    if path.is_dir() {
        return Err(IoError::Io {
            path: path.to_path_buf(),
            error: std::io::Error::new(
                std::io::ErrorKind::IsADirectory,
                "is a directory, not a marker file (.c3d, .tsv, .trc or .csv)",
            ),
        });
    }
    format_of(path)
}

/// Reads a marker file (format from the extension) into a sequence in mm.
pub fn read_markers(path: &Path) -> Result<MarkerSequence, IoError> {
    read_markers_with(path, &ReadOptions::default())
}

/// Reads a marker file with options (see [`ReadOptions`]).
pub fn read_markers_with(path: &Path, opts: &ReadOptions) -> Result<MarkerSequence, IoError> {
    read_marker_file(path, opts).map(|f| f.sequence)
}

/// A marker file as read: the format-agnostic sequence, the format's own
/// header metadata beside it, and what the reader could not read as claimed.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerFile {
    /// The marker data in mm.
    pub sequence: MarkerSequence,
    /// The format's header metadata, for writing the same format back.
    pub metadata: Metadata,
    /// One line per thing the file claims but does not hold (a truncated
    /// C3D: frames present of frames claimed); a caller should show them.
    pub warnings: Vec<String>,
}

/// Header metadata of a marker file that a [`MarkerSequence`] does not hold.
///
/// Writing a sequence with the metadata of its own format keeps every
/// header field ([`write_marker_file`]); writing it to another format drops
/// it, and says what was dropped.
#[derive(Debug, Clone, PartialEq, Default)]
#[non_exhaustive]
pub enum Metadata {
    /// Nothing beyond the sequence (TRC, long CSV, or a sequence made in memory).
    #[default]
    None,
    /// A QTM TSV header: every entry, in file order.
    Tsv(tsv::TsvHeader),
    /// A C3D file's parameter groups and analog data.
    C3d(Box<c3d::C3dExtras>),
}

/// Reads a marker file with its metadata and warnings.
pub fn read_marker_file(path: &Path, opts: &ReadOptions) -> Result<MarkerFile, IoError> {
    let format = input_format_of(path)?;
    let bytes = read_bytes(path)?;
    read_marker_file_from(&bytes, format, opts).map_err(|e| e.with_path(path))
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
    /// A coordinate beyond ±[`MAX_COORDINATE_MM`].
    #[error("frame {frame}, marker {marker:?}: coordinate {} mm is beyond ±1e6 mm (1 km), not a marker position", short_f64(*.value))]
    Implausible {
        /// 0-based frame index.
        frame: usize,
        /// Marker name.
        marker: String,
        /// The coordinate in mm.
        value: f64,
    },
}

impl FormatError {
    /// Attaches the file path.
    pub fn with_path(self, path: &Path) -> IoError {
        let path = path.to_path_buf();
        match self {
            Self::Parse(error) => IoError::Parse { path, error },
            Self::C3d(error) => IoError::C3d { path, error },
            Self::Implausible {
                frame,
                marker,
                value,
            } => IoError::Implausible {
                path,
                frame,
                marker,
                value,
            },
        }
    }
}

/// Reads marker data of a known format from memory.
pub fn read_markers_from(
    bytes: &[u8],
    format: Format,
    opts: &ReadOptions,
) -> Result<MarkerSequence, FormatError> {
    read_marker_file_from(bytes, format, opts).map(|f| f.sequence)
}

/// Reads marker data of a known format from memory, with its metadata.
/// Every reader's result is checked for coordinates beyond
/// ±[`MAX_COORDINATE_MM`] (an error).
pub fn read_marker_file_from(
    bytes: &[u8],
    format: Format,
    opts: &ReadOptions,
) -> Result<MarkerFile, FormatError> {
    let file = match format {
        Format::C3d => {
            let f = c3d::read(bytes).map_err(FormatError::C3d)?;
            let sequence = f.to_sequence(opts.units).map_err(FormatError::C3d)?;
            MarkerFile {
                warnings: f.warnings(),
                metadata: Metadata::C3d(Box::new(f.into_extras_named(sequence.names().to_vec()))),
                sequence,
            }
        }
        Format::Tsv => tsv_marker_file(
            text::utf8(bytes)
                .and_then(|t| tsv::parse_file(t, opts.units))
                .map_err(FormatError::Parse)?,
        ),
        Format::Trc => MarkerFile {
            sequence: text::utf8(bytes)
                .and_then(|t| trc::parse_with(t, opts.units))
                .map_err(FormatError::Parse)?,
            metadata: Metadata::None,
            warnings: Vec::new(),
        },
        Format::Csv => MarkerFile {
            sequence: csv_long::parse_with(bytes, opts.units).map_err(FormatError::Parse)?,
            metadata: Metadata::None,
            warnings: Vec::new(),
        },
    };
    plausible(file)
}

/// A TSV file as a [`MarkerFile`]: its header the metadata, its `0 0 0` gaps a warning.
fn tsv_marker_file(f: tsv::TsvFile) -> MarkerFile {
    let warnings = if f.zero_gaps > 0 {
        vec![format!(
            "{} samples at exactly (0, 0, 0) read as gaps: the file writes no gap as nan, \
             so 0 0 0 is taken for older QTM exports' gap code",
            f.zero_gaps
        )]
    } else {
        Vec::new()
    };
    MarkerFile {
        sequence: f.sequence,
        metadata: Metadata::Tsv(f.header),
        warnings,
    }
}

/// `file`, or the error of its first coordinate beyond ±[`MAX_COORDINATE_MM`].
fn plausible(file: MarkerFile) -> Result<MarkerFile, FormatError> {
    if let Some((frame, m, value)) = implausible_coordinate(&file.sequence) {
        return Err(FormatError::Implausible {
            frame,
            marker: file.sequence.names()[m].clone(),
            value,
        });
    }
    Ok(file)
}

/// What [`read_marker_file_streamed`] tells before the first frame: the sequence's marker
/// names, its rate (Hz) and its frame count (when the file reads without error).
#[derive(Debug, Clone, PartialEq)]
pub struct StreamHead {
    /// The marker names, as [`MarkerFile::sequence`] will have them.
    pub names: Vec<String>,
    /// The frame rate, Hz.
    pub rate_hz: f64,
    /// The frames the file holds.
    pub frames: usize,
}

/// [`read_marker_file`], handing the frames to `on_rows` as they are read: `on_head` is
/// called once the names, rate and frame count are known, then `on_rows` with the samples
/// of the next frames (one per marker and frame, frame after frame, in file order) until
/// every frame was given, and the file is returned as [`read_marker_file`] returns it — or
/// its error (the same), after `on_rows` may have been given some frames before the bad
/// one (never a frame with a coordinate beyond ±[`MAX_COORDINATE_MM`]). A QTM TSV file's
/// rows are handed over about `every` lines at a time while the rest is read, in this
/// thread; the other formats' all at once after the whole file is read.
pub fn read_marker_file_streamed(
    path: &Path,
    opts: &ReadOptions,
    every: usize,
    on_head: impl FnOnce(StreamHead),
    mut on_rows: impl FnMut(&[Sample]),
) -> Result<MarkerFile, IoError> {
    let format = input_format_of(path)?;
    if format != Format::Tsv {
        let file = read_marker_file(path, opts)?;
        let seq = &file.sequence;
        on_head(StreamHead {
            names: seq.names().to_vec(),
            rate_hz: seq.rate_hz(),
            frames: seq.frame_count(),
        });
        on_rows(seq.samples());
        return Ok(file);
    }
    let bytes = read_bytes(path)?;
    let read = || -> Result<MarkerFile, FormatError> {
        let rows = text::utf8(&bytes)
            .and_then(|t| tsv::begin(t, opts.units))
            .map_err(FormatError::Parse)?;
        on_head(StreamHead {
            names: rows.names().to_vec(),
            rate_hz: rows.rate_hz(),
            frames: rows.frame_rows(),
        });
        // After an implausible coordinate nothing more is handed over (the read's error).
        let mut plausible_so_far = true;
        let f = rows
            .read(every, |samples| {
                plausible_so_far &= first_implausible(samples).is_none();
                if plausible_so_far {
                    on_rows(samples);
                }
            })
            .map_err(FormatError::Parse)?;
        plausible(tsv_marker_file(f))
    };
    read().map_err(|e| e.with_path(path))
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
    write_marker_file(path, seq, &Metadata::None, c3d_opts).map(|_| ())
}

/// What a QTM TSV file of `seq` cannot hold: a file without a single gap has no `nan`, and
/// then readers take `0 0 0` for older QTM exports' gap code, so its samples at exactly
/// (0, 0, 0) would read as gaps ([`write_marker_file`]'s line saying so).
pub fn tsv_gap_code_loss(seq: &MarkerSequence) -> Option<String> {
    if !seq.samples().iter().all(Option::is_some) {
        return None;
    }
    let at_origin = seq
        .samples()
        .iter()
        .filter(|s| **s == Some([0.0; 3]))
        .count();
    (at_origin > 0).then(|| {
        format!(
            "{at_origin} samples at exactly (0, 0, 0): a TSV without gaps reads them \
             as older QTM exports' gaps (keep them with .c3d, .trc or .csv)"
        )
    })
}

/// [`write_marker_file`] of a QTM TSV file whose text was rendered already: `head`
/// ([`tsv::head`]) and `rows` ([`tsv::push_rows`] of every frame), written whole or not at
/// all, as [`write_marker_file`] writes the same text.
pub fn write_tsv_rendered(path: &Path, head: &str, rows: &str) -> Result<(), IoError> {
    write_atomically(path, |w| {
        w.write_all(head.as_bytes())?;
        w.write_all(rows.as_bytes())
    })
}

/// Writes a sequence with the metadata it was read with (format from the
/// extension), whole or not at all. Metadata of the same format is written
/// back (every TSV header field; C3D parameter groups and analog data, see
/// [`c3d::encode_with`]). Returns one line per thing that could not be
/// written: metadata of another format, or C3D data that no longer matches
/// the sequence (e.g. analog channels of a sliced take).
pub fn write_marker_file(
    path: &Path,
    seq: &MarkerSequence,
    metadata: &Metadata,
    c3d_opts: &c3d::WriteOptions,
) -> Result<Vec<String>, IoError> {
    let format = format_of(path)?;
    let werr = |error: WriteError| IoError::Write {
        path: path.to_path_buf(),
        error,
    };
    let mut dropped = Vec::new();
    match (metadata, format) {
        (Metadata::Tsv(h), f) if f != Format::Tsv => dropped.extend(tsv::header_dropped(h)),
        (Metadata::C3d(x), f) if f != Format::C3d => dropped.extend(x.contents()),
        _ => {}
    }
    // Written straight into the temporary file (the rows rendered in parts go to the file
    // as they are, not through one more copy in memory): a format error leaves nothing, as
    // any failure of `write_atomically`'s writer does.
    let mut refused = None;
    let mut refuse = |error: WriteError| match error {
        // The file's own error: `write_atomically` reports it with the path.
        WriteError::Io(e) => e,
        error => {
            refused = Some(error);
            std::io::Error::other("not written")
        }
    };
    let written = write_atomically(path, |w| match format {
        Format::C3d => {
            let extras = match metadata {
                Metadata::C3d(x) => Some(x.as_ref()),
                _ => None,
            };
            let (b, d) = c3d::encode_with(seq, c3d_opts, extras).map_err(&mut refuse)?;
            dropped.extend(d);
            w.write_all(&b)
        }
        Format::Tsv => {
            let header = match metadata {
                Metadata::Tsv(h) => Some(h.as_slice()),
                _ => None,
            };
            tsv::write_with_header(w, seq, header).map_err(&mut refuse)
        }
        Format::Trc => {
            let name = path
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            trc::write(w, seq, &name).map_err(&mut refuse)
        }
        Format::Csv => csv_long::write(w, seq).map_err(&mut refuse),
    });
    if let Some(error) = refused {
        return Err(werr(error));
    }
    written?;
    if format == Format::Tsv {
        dropped.extend(tsv_gap_code_loss(seq));
    }
    Ok(dropped)
}
