//! C3D, the biomechanics binary format: our own reader and writer.
//!
//! Reading ([`read`]) covers the 512-byte header, the parameter section
//! (groups and parameters of every type: char, byte, int16, float, with any
//! dimensions including zero ones such as Vicon's `EVENT:LABELS` `[32, 0]`,
//! locked entries with negative name lengths), and 3-D point data in float or
//! integer form (`POINT:SCALE`), in the Intel, DEC (VAX floats) and MIPS
//! processor formats. Analog data (`ANALOG:USED` channels, `ANALOG:RATE /
//! POINT:RATE` samples per frame) is kept as stored in [`C3dFile::analog`],
//! so that C3D to C3D carries it through ([`C3dExtras`]).
//!
//! Which field wins when they disagree:
//! - points: `POINT:USED`, else header word 2;
//! - frames: `POINT:FRAMES` (read as unsigned; float-typed accepted); when it
//!   is 65535 or absent, `POINT:LONG_FRAMES`, then `TRIAL:ACTUAL_END_FIELD -
//!   ACTUAL_START_FIELD + 1`, then the header's last - first + 1;
//! - rate: `POINT:RATE`, else header; scale: `POINT:SCALE`, else header;
//! - labels: `POINT:LABELS`, continued by `LABELS2`, `LABELS3`...;
//! - data start: header word 9, else `POINT:DATA_START`.
//!
//! A data section that ends before the claimed frames is read up to its last
//! complete frame, as ezc3d does ([`C3dFile::frames_claimed`] keeps the
//! claim, [`C3dFile::warnings`] says it): the Optotrak sample says 1149
//! frames in its header *and* in `POINT:FRAMES`, and holds 29. The zero bytes
//! padding the last 512-byte block never become frames (complete all-zero
//! frames in the last block of a short file are padding), and a data section
//! without one complete frame of a non-empty claim is an error. Rates outside
//! 0.01 Hz to 1 MHz are errors.
//!
//! A sample is missing when its residual word is negative (or a float
//! coordinate is NaN); a valid sample whose residual (the low byte of the
//! residual word) is 0 is *computed* (interpolated or gap-filled), any other
//! is measured. Every count is checked against the bytes present
//! before anything is allocated: a header claiming 2^31 frames in a 2 KB file
//! is a [`C3dError`], never an out-of-memory.
//!
//! Writing ([`write()`], [`encode`]) produces a file with `POINT`, `ANALOG` (no
//! channels) and `TRIAL` groups, in float or integer form, in any processor
//! format; missing samples are written with residual -1, computed samples
//! with residual word 0 and measured ones with residual word 0x0101 (a
//! residual of one `|POINT:SCALE|` unit in both bytes: the C3D guide and the
//! `c3d` Python package read the residual from the low byte, ezc3d 1.7 from
//! the high byte; the writer knows no real residual, and 0 would claim
//! "computed"). With no analog data, `ANALOG:RATE` is 0 like header word 10,
//! and `POINT:DESCRIPTIONS` holds one (blank) description per label.

mod extras;
mod labels;
mod number;
mod options;
mod parameters;
mod read;
#[cfg(test)]
mod tests;
mod write;

pub use extras::C3dExtras;
pub use number::Processor;
pub use options::{PointFormat, WriteOptions};
pub use parameters::{Group, Parameter, ParameterData};
pub use read::read;
pub use write::{encode, encode_with, write};

use handpose_markers::{LengthUnit, MarkerSequence, Sample};

use labels::unique_names;

pub use crate::error::{C3dError, C3dErrorKind};

fn err(offset: usize, kind: C3dErrorKind) -> C3dError {
    C3dError {
        offset: offset as u64,
        kind,
    }
}

/// The fixed fields of the 512-byte header.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Header {
    /// Block (1-based, 512 bytes) where the parameter section starts.
    pub parameter_block: u8,
    /// Word 2: number of 3-D points.
    pub point_count: u16,
    /// Word 3: analog measurements per 3-D frame (channels × samples per frame).
    pub analog_per_frame: u16,
    /// Word 4: first frame number.
    pub first_frame: u16,
    /// Word 5: last frame number.
    pub last_frame: u16,
    /// Word 6: maximum interpolation gap.
    pub max_gap: u16,
    /// Words 7-8: scale factor (negative for float data).
    pub scale: f32,
    /// Word 9: block where the data section starts.
    pub data_block: u16,
    /// Word 10: analog samples per 3-D frame.
    pub analog_samples_per_frame: u16,
    /// Words 11-12: 3-D frame rate.
    pub frame_rate: f32,
}

/// A C3D file as read: header, parameters and 3-D points (in file units).
#[derive(Debug, Clone, PartialEq)]
pub struct C3dFile {
    /// Processor format of the file.
    pub processor: Processor,
    /// The header.
    pub header: Header,
    /// Parameter groups in file order.
    pub groups: Vec<Group>,
    /// Point labels (trimmed; one per point, empty where the file has none).
    pub labels: Vec<String>,
    /// 3-D frame rate in hertz.
    pub rate_hz: f64,
    /// The file's first frame number (header word 4, or `TRIAL:ACTUAL_START_FIELD` above 65535).
    pub first_frame: u32,
    /// Number of frames read.
    pub frame_count: usize,
    /// Number of frames the file claims (more than `frame_count` when the
    /// data section ends early).
    pub frames_claimed: u64,
    /// `POINT:UNITS` as stored (trimmed), empty when absent.
    pub units: String,
    /// `POINT:SCALE` (negative: float data).
    pub scale: f32,
    /// Analog channels stepped over.
    pub analog_channels: usize,
    /// Analog samples per 3-D frame and channel.
    pub analog_samples_per_frame: usize,
    /// Frame-major point samples in file units; `None` where invalid.
    pub points: Vec<Sample>,
    /// Frame-major residuals in file units (`-1` where invalid).
    pub residuals: Vec<f32>,
    /// Frame-major provenance: `true` where a valid sample's residual byte is
    /// 0, the C3D mark of a computed (interpolated, gap-filled) point.
    pub computed: Vec<bool>,
    /// Analog samples as stored (not scaled by `ANALOG:SCALE` / `OFFSET`):
    /// per frame, `analog_samples_per_frame` sub-samples of
    /// `analog_channels` channels each (channel fastest), frame after frame.
    pub analog: Vec<f32>,
}

impl C3dFile {
    /// A group by name (case-insensitive).
    pub fn group(&self, name: &str) -> Option<&Group> {
        self.groups
            .iter()
            .find(|g| g.name.eq_ignore_ascii_case(name))
    }

    /// A parameter by group and name (case-insensitive).
    pub fn parameter(&self, group: &str, name: &str) -> Option<&Parameter> {
        self.group(group).and_then(|g| g.parameter(name))
    }

    /// Number of 3-D points per frame.
    pub fn point_count(&self) -> usize {
        self.labels.len()
    }

    /// One sample in file units; `None` if invalid or out of range.
    pub fn point(&self, frame: usize, point: usize) -> Sample {
        if point >= self.labels.len() || frame >= self.frame_count {
            return None;
        }
        self.points[frame * self.labels.len() + point]
    }

    /// What the reader could not read as the file claims, in one line each
    /// (a data section that ends before the claimed frames); empty for a
    /// whole file.
    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        if self.frames_claimed > self.frame_count as u64 {
            w.push(format!(
                "truncated c3d: the data section holds {} of the {} frames the file claims",
                self.frame_count, self.frames_claimed
            ));
        }
        w
    }

    /// Number of invalid (missing) samples over all frames and points.
    pub fn invalid_count(&self) -> usize {
        self.points.iter().filter(|p| p.is_none()).count()
    }

    /// The length unit of the points (`POINT:UNITS`, mm when absent).
    pub fn length_unit(&self) -> Result<LengthUnit, C3dError> {
        if self.units.is_empty() {
            return Ok(LengthUnit::Millimetre);
        }
        LengthUnit::from_label(&self.units).ok_or_else(|| {
            let off = self.parameter("POINT", "UNITS").map_or(0, |p| p.offset);
            C3dError {
                offset: off,
                kind: C3dErrorKind::UnknownUnit(self.units.clone()),
            }
        })
    }

    /// The points as a marker sequence in mm. `units` overrides `POINT:UNITS`.
    /// A valid sample whose residual is 0 is a computed sample.
    ///
    /// Marker names are the labels; an empty label becomes `point<N>` (1-based)
    /// and a repeated label gets the first free `_2`, `_3`... suffix (a label the file has keeps it), so that names are unique.
    pub fn to_sequence(&self, units: Option<LengthUnit>) -> Result<MarkerSequence, C3dError> {
        let f = match units {
            Some(u) => u.to_mm(),
            None => self.length_unit()?.to_mm(),
        };
        let names = unique_names(&self.labels);
        let samples = self
            .points
            .iter()
            .map(|s| s.map(|p| [p[0] * f, p[1] * f, p[2] * f]))
            .collect();
        let mut seq = MarkerSequence::from_samples_flagged(
            names,
            self.rate_hz,
            samples,
            self.computed.clone(),
        )
        .map_err(|e| err(0, C3dErrorKind::Sequence(e)))?;
        seq.set_first_frame_in_file(u64::from(self.first_frame));
        Ok(seq)
    }
}
