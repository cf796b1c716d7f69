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

mod number;
#[cfg(test)]
mod tests;
mod write;

pub use number::Processor;
pub use write::{PointFormat, WriteOptions, encode, encode_with, write};

use handpose_markers::{LengthUnit, MarkerSequence, Sample};

pub use crate::error::{C3dError, C3dErrorKind};

fn err(offset: usize, kind: C3dErrorKind) -> C3dError {
    C3dError {
        offset: offset as u64,
        kind,
    }
}

/// The data of one parameter, by C3D type.
#[derive(Debug, Clone, PartialEq)]
pub enum ParameterData {
    /// Type -1: characters (bytes; text is usually ASCII).
    Char(Vec<u8>),
    /// Type 1: bytes.
    Byte(Vec<u8>),
    /// Type 2: 16-bit signed integers (many counts are meant as unsigned).
    Int16(Vec<i16>),
    /// Type 4: 32-bit floats (DEC floats already converted).
    Float(Vec<f32>),
}

impl ParameterData {
    /// The C3D type code (-1, 1, 2, 4).
    pub fn type_code(&self) -> i8 {
        match self {
            Self::Char(_) => -1,
            Self::Byte(_) => 1,
            Self::Int16(_) => 2,
            Self::Float(_) => 4,
        }
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        match self {
            Self::Char(v) | Self::Byte(v) => v.len(),
            Self::Int16(v) => v.len(),
            Self::Float(v) => v.len(),
        }
    }

    /// True when there are no elements.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// One parameter of a group.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    /// Name (as stored, usually upper case).
    pub name: String,
    /// Description.
    pub description: String,
    /// Stored with a negative name length ("locked").
    pub locked: bool,
    /// Dimensions, first varying fastest; empty for a scalar.
    pub dims: Vec<usize>,
    /// The values.
    pub data: ParameterData,
    /// Byte offset of the parameter's entry in the file (0 for built ones).
    pub offset: u64,
}

impl Parameter {
    /// A parameter built in memory (for writing).
    pub fn new(name: &str, dims: Vec<usize>, data: ParameterData) -> Self {
        Self {
            name: name.to_string(),
            description: String::new(),
            locked: false,
            dims,
            data,
            offset: 0,
        }
    }

    /// Numeric values as `f64` (int16 as signed, bytes as unsigned); empty for char data.
    pub fn as_f64s(&self) -> Vec<f64> {
        match &self.data {
            ParameterData::Char(_) => Vec::new(),
            ParameterData::Byte(v) => v.iter().map(|&b| f64::from(b)).collect(),
            ParameterData::Int16(v) => v.iter().map(|&b| f64::from(b)).collect(),
            ParameterData::Float(v) => v.iter().map(|&b| f64::from(b)).collect(),
        }
    }

    /// The first value as a count: int16 read as unsigned, floats rounded.
    /// `None` for char data, no elements, or a negative / non-finite float.
    pub fn first_count(&self) -> Option<u64> {
        match &self.data {
            ParameterData::Int16(v) => v.first().map(|&x| u64::from(x as u16)),
            ParameterData::Byte(v) => v.first().map(|&x| u64::from(x)),
            ParameterData::Float(v) => v
                .first()
                .filter(|x| x.is_finite() && **x >= 0.0 && **x < 1.8e19)
                .map(|&x| x.round() as u64),
            ParameterData::Char(_) => None,
        }
    }

    /// The first value as a float (`None` for char data or no elements).
    pub fn first_f64(&self) -> Option<f64> {
        self.as_f64s().first().copied()
    }

    /// Char data as strings, split by the first dimension, trimmed of
    /// surrounding spaces and NULs. A scalar or 1-D char parameter is one string.
    pub fn as_strings(&self) -> Vec<String> {
        let ParameterData::Char(bytes) = &self.data else {
            return Vec::new();
        };
        let text = |b: &[u8]| {
            String::from_utf8_lossy(b)
                .trim_matches(|c: char| c.is_whitespace() || c == '\0')
                .to_string()
        };
        if self.dims.len() <= 1 {
            return vec![text(bytes)];
        }
        let w = self.dims[0];
        if w == 0 {
            // Zero-width strings: nothing to read (callers pad as they need).
            return Vec::new();
        }
        bytes.chunks(w).map(text).collect()
    }

    /// A 2-word int16 parameter read as one unsigned 32-bit value (low word first),
    /// as `TRIAL:ACTUAL_START_FIELD` stores frame numbers.
    pub fn as_u32_pair(&self) -> Option<u32> {
        match &self.data {
            ParameterData::Int16(v) if v.len() >= 2 => {
                Some(u32::from(v[0] as u16) | (u32::from(v[1] as u16) << 16))
            }
            ParameterData::Int16(v) if v.len() == 1 => Some(u32::from(v[0] as u16)),
            _ => None,
        }
    }
}

/// A parameter group.
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    /// Group id (positive; parameters refer to it).
    pub id: u8,
    /// Name (as stored, usually upper case); empty for parameters whose group is absent.
    pub name: String,
    /// Description.
    pub description: String,
    /// Stored with a negative name length ("locked").
    pub locked: bool,
    /// Parameters in file order.
    pub parameters: Vec<Parameter>,
}

impl Group {
    /// A parameter by name (case-insensitive).
    pub fn parameter(&self, name: &str) -> Option<&Parameter> {
        self.parameters
            .iter()
            .find(|p| p.name.eq_ignore_ascii_case(name))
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

/// What a C3D file holds beyond its points, for writing it back
/// ([`encode_with`]): its parameter groups and its analog data.
#[derive(Debug, Clone, PartialEq)]
pub struct C3dExtras {
    /// The marker names the points were read as ([`C3dFile::to_sequence`]):
    /// parameters about the points are kept only for these same markers.
    pub labels: Vec<String>,
    /// 3-D frame rate of the source, in hertz.
    pub rate_hz: f64,
    /// Frames read from the source.
    pub frame_count: usize,
    /// Every parameter group of the source, in file order.
    pub groups: Vec<Group>,
    /// Analog channels.
    pub analog_channels: usize,
    /// Analog samples per 3-D frame and channel.
    pub analog_samples_per_frame: usize,
    /// The analog samples as stored (see [`C3dFile::analog`]).
    pub analog: Vec<f32>,
}

/// Groups the writer builds itself (their other parameters are carried).
pub(crate) const OWN_GROUPS: [&str; 3] = ["POINT", "ANALOG", "TRIAL"];

impl C3dExtras {
    /// One line per kind of content a format other than C3D cannot hold:
    /// analog channels, and parameter groups beyond POINT, ANALOG and TRIAL.
    pub fn contents(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.analog_channels > 0 {
            out.push(format!(
                "{} analog channels ({} samples each) not written",
                self.analog_channels,
                self.frame_count * self.analog_samples_per_frame
            ));
        }
        let names: Vec<&str> = self
            .groups
            .iter()
            .filter(|g| {
                !g.name.is_empty() && !OWN_GROUPS.iter().any(|o| g.name.eq_ignore_ascii_case(o))
            })
            .map(|g| g.name.as_str())
            .collect();
        if !names.is_empty() {
            out.push(format!(
                "c3d parameter groups not written: {}",
                names.join(", ")
            ));
        }
        out
    }
}

impl C3dFile {
    /// The groups and analog data of the file, for [`encode_with`], without copying them.
    pub fn into_extras(self) -> C3dExtras {
        let labels = unique_names(&self.labels);
        self.into_extras_named(labels)
    }

    /// [`into_extras`](Self::into_extras) with the marker names already made
    /// by [`to_sequence`](Self::to_sequence) (saves making them again).
    pub fn into_extras_named(self, labels: Vec<String>) -> C3dExtras {
        C3dExtras {
            labels,
            rate_hz: self.rate_hz,
            frame_count: self.frame_count,
            groups: self.groups,
            analog_channels: self.analog_channels,
            analog_samples_per_frame: self.analog_samples_per_frame,
            analog: self.analog,
        }
    }

    /// The groups and analog data of the file, for [`encode_with`].
    pub fn extras(&self) -> C3dExtras {
        C3dExtras {
            labels: unique_names(&self.labels),
            rate_hz: self.rate_hz,
            frame_count: self.frame_count,
            groups: self.groups.clone(),
            analog_channels: self.analog_channels,
            analog_samples_per_frame: self.analog_samples_per_frame,
            analog: self.analog.clone(),
        }
    }
}

fn unique_names(labels: &[String]) -> Vec<String> {
    use std::collections::{HashMap, HashSet};
    // The first occurrence of a name keeps it; a repeat gets the first free
    // `_2`, `_3`... suffix. Each base's suffix counter only moves forward, so
    // renaming n copies of one label is O(n), not O(n^2); one allocation per
    // name that keeps its label.
    let bases: Vec<std::borrow::Cow<'_, str>> = labels
        .iter()
        .enumerate()
        .map(|(i, l)| {
            if l.is_empty() {
                std::borrow::Cow::Owned(format!("point{}", i + 1))
            } else {
                std::borrow::Cow::Borrowed(l.as_str())
            }
        })
        .collect();
    let taken: HashSet<&str> = bases.iter().map(|b| b.as_ref()).collect();
    let mut first_seen: HashSet<&str> = HashSet::with_capacity(bases.len());
    let mut generated: HashSet<String> = HashSet::new();
    let mut next: HashMap<&str, usize> = HashMap::new();
    let mut out = Vec::with_capacity(bases.len());
    for b in &bases {
        let b = b.as_ref();
        if first_seen.insert(b) {
            out.push(b.to_string());
            continue;
        }
        let k = next.entry(b).or_insert(2);
        let name = loop {
            let candidate = format!("{b}_{k}");
            *k += 1;
            if !taken.contains(candidate.as_str()) && !generated.contains(&candidate) {
                break candidate;
            }
        };
        generated.insert(name.clone());
        out.push(name);
    }
    out
}

/// Bounds-checked reads in the file's processor format.
struct Bytes<'a> {
    b: &'a [u8],
    p: Processor,
}

impl Bytes<'_> {
    fn slice(&self, off: usize, n: usize, what: &str) -> Result<&[u8], C3dError> {
        let end = off.checked_add(n);
        match end {
            Some(e) if e <= self.b.len() => Ok(&self.b[off..e]),
            _ => Err(err(
                off,
                C3dErrorKind::Truncated {
                    what: what.to_string(),
                    needed: n as u64,
                    available: self.b.len().saturating_sub(off) as u64,
                },
            )),
        }
    }
    fn u8(&self, off: usize, what: &str) -> Result<u8, C3dError> {
        Ok(self.slice(off, 1, what)?[0])
    }
    fn i8(&self, off: usize, what: &str) -> Result<i8, C3dError> {
        Ok(self.u8(off, what)? as i8)
    }
    fn i16(&self, off: usize, what: &str) -> Result<i16, C3dError> {
        let s = self.slice(off, 2, what)?;
        Ok(self.p.i16_from([s[0], s[1]]))
    }
    fn u16(&self, off: usize, what: &str) -> Result<u16, C3dError> {
        Ok(self.i16(off, what)? as u16)
    }
    fn f32(&self, off: usize, what: &str) -> Result<f32, C3dError> {
        let s = self.slice(off, 4, what)?;
        Ok(self.p.f32_from([s[0], s[1], s[2], s[3]]))
    }
}

/// Reads the whole file from memory.
pub fn read(bytes: &[u8]) -> Result<C3dFile, C3dError> {
    if bytes.is_empty() {
        return Err(err(
            0,
            C3dErrorKind::Truncated {
                what: "the header".into(),
                needed: 512,
                available: 0,
            },
        ));
    }
    let raw = Bytes {
        b: bytes,
        p: Processor::Intel,
    };
    let param_block = raw.u8(0, "the header")?;
    let key = raw.u8(1, "the header")?;
    if key != 0x50 {
        return Err(err(1, C3dErrorKind::NotC3d(key)));
    }
    raw.slice(0, 512, "the header")?;
    if param_block < 2 {
        return Err(err(0, C3dErrorKind::BadParameterBlock(param_block)));
    }
    let param_off = (usize::from(param_block) - 1) * 512;
    let code = raw.u8(param_off + 3, "the parameter section header")?;
    let processor =
        Processor::from_code(code).ok_or(err(param_off + 3, C3dErrorKind::BadProcessor(code)))?;
    let b = Bytes {
        b: bytes,
        p: processor,
    };
    let header = Header {
        parameter_block: param_block,
        point_count: b.u16(2, "the header")?,
        analog_per_frame: b.u16(4, "the header")?,
        first_frame: b.u16(6, "the header")?,
        last_frame: b.u16(8, "the header")?,
        max_gap: b.u16(10, "the header")?,
        scale: b.f32(12, "the header")?,
        data_block: b.u16(16, "the header")?,
        analog_samples_per_frame: b.u16(18, "the header")?,
        frame_rate: b.f32(20, "the header")?,
    };
    let groups = read_parameters(&b, param_off + 4)?;
    let find = |g: &str, p: &str| {
        groups
            .iter()
            .find(|x| x.name.eq_ignore_ascii_case(g))
            .and_then(|x| x.parameter(p))
    };

    // Points per frame.
    let point_count = find("POINT", "USED")
        .and_then(Parameter::first_count)
        .unwrap_or(u64::from(header.point_count));
    if point_count > 65535 {
        let off = find("POINT", "USED").map_or(2, |p| p.offset as usize);
        return Err(err(
            off,
            C3dErrorKind::BadValue {
                what: "POINT:USED".into(),
                found: point_count.to_string(),
                expected: "at most 65535",
            },
        ));
    }
    let point_count = point_count as usize;
    // Scale.
    let scale = find("POINT", "SCALE")
        .and_then(Parameter::first_f64)
        .map_or(header.scale, |s| s as f32);
    if !scale.is_finite() {
        return Err(err(
            12,
            C3dErrorKind::BadValue {
                what: "POINT:SCALE".into(),
                found: scale.to_string(),
                expected: "a finite number",
            },
        ));
    }
    let is_float = scale < 0.0;
    let word = if is_float { 4usize } else { 2 };
    // Rate.
    let rate = find("POINT", "RATE")
        .and_then(Parameter::first_f64)
        .unwrap_or(f64::from(header.frame_rate));
    if !crate::plausible_rate(rate) {
        let off = find("POINT", "RATE").map_or(20, |p| p.offset as usize);
        return Err(err(
            off,
            C3dErrorKind::BadValue {
                what: "POINT:RATE".into(),
                found: format!("{} Hz", crate::short_f64(rate)),
                expected: crate::RATE_RANGE_TEXT,
            },
        ));
    }
    // Frames.
    let trial_start = find("TRIAL", "ACTUAL_START_FIELD").and_then(Parameter::as_u32_pair);
    let trial_end = find("TRIAL", "ACTUAL_END_FIELD").and_then(Parameter::as_u32_pair);
    let header_frames = if header.last_frame >= header.first_frame {
        u64::from(header.last_frame - header.first_frame) + 1
    } else {
        0
    };
    let frames_param = find("POINT", "FRAMES");
    let long_frames = find("POINT", "LONG_FRAMES").and_then(Parameter::first_count);
    let trial_frames = match (trial_start, trial_end) {
        (Some(s), Some(e)) if e >= s => Some(u64::from(e - s) + 1),
        _ => None,
    };
    let frames = match frames_param {
        Some(p) if matches!(p.data, ParameterData::Float(_)) => {
            p.first_count().unwrap_or(header_frames)
        }
        Some(p) if p.first_count().is_some_and(|f| f < 65535) => p.first_count().unwrap_or(0),
        other => match (long_frames, trial_frames) {
            // LONG_FRAMES is a float: above 2^24 it cannot hold every count,
            // the TRIAL fields (32-bit integers) can.
            (Some(l), Some(t)) if l.abs_diff(t) <= (t >> 23) => t,
            (l, t) => l
                .or(t)
                .or(other.and_then(Parameter::first_count))
                .unwrap_or(header_frames),
        },
    };
    let first_frame = match trial_start {
        Some(s) if s > 65535 => s,
        _ => u32::from(header.first_frame),
    };
    // Analog.
    let analog_channels = find("ANALOG", "USED").and_then(Parameter::first_count);
    let (analog_channels, analog_spf) = match analog_channels {
        Some(0) => (0u64, 0u64),
        Some(ch) => {
            let arate = find("ANALOG", "RATE").and_then(Parameter::first_f64);
            let spf = match arate {
                Some(a) if a.is_finite() && a > 0.0 => (a / rate).round().clamp(1.0, 1e9) as u64,
                _ => u64::from(header.analog_samples_per_frame).max(1),
            };
            (ch, spf)
        }
        None => {
            let spf = u64::from(header.analog_samples_per_frame);
            let total = u64::from(header.analog_per_frame);
            total.checked_div(spf).map_or((0, 0), |ch| (ch, spf))
        }
    };
    // Data start.
    let data_block = if header.data_block > 0 {
        u64::from(header.data_block)
    } else {
        find("POINT", "DATA_START")
            .and_then(Parameter::first_count)
            .unwrap_or(0)
    };
    if data_block < 2 {
        return Err(err(
            16,
            C3dErrorKind::BadValue {
                what: "the data start block".into(),
                found: data_block.to_string(),
                expected: "2 or more",
            },
        ));
    }
    let data_off = (data_block - 1) * 512;
    let too_big = |what: &str| {
        err(
            data_off.min(usize::MAX as u64) as usize,
            C3dErrorKind::Truncated {
                what: what.to_string(),
                needed: u64::MAX,
                available: (bytes.len() as u64).saturating_sub(data_off),
            },
        )
    };
    let point_bytes = (point_count as u64)
        .checked_mul(4 * word as u64)
        .ok_or_else(|| too_big("the point data"))?;
    let analog_bytes = analog_channels
        .checked_mul(analog_spf)
        .and_then(|x| x.checked_mul(word as u64))
        .ok_or_else(|| too_big("the analog data"))?;
    let stride = point_bytes
        .checked_add(analog_bytes)
        .ok_or_else(|| too_big("a frame"))?;
    let available = (bytes.len() as u64).saturating_sub(data_off);
    if data_off > bytes.len() as u64 && frames > 0 && stride > 0 {
        return Err(err(
            bytes.len(),
            C3dErrorKind::Truncated {
                what: format!("the data section at block {data_block}"),
                needed: stride,
                available: 0,
            },
        ));
    }
    // A data section shorter than the claim is read up to its last complete
    // frame, as ezc3d does (the Optotrak sample claims 1149 frames in both
    // header and POINT:FRAMES and holds 29).
    let frames_claimed = frames;
    let mut frames = available
        .checked_div(stride)
        .map_or(frames, |present| frames.min(present));
    if frames < frames_claimed && stride > 0 {
        if frames == 0 {
            return Err(err(
                data_off.min(usize::MAX as u64) as usize,
                C3dErrorKind::Truncated {
                    what: format!(
                        "one of the {frames_claimed} frames claimed ({point_count} points{})",
                        if analog_bytes > 0 {
                            " and analog data"
                        } else {
                            ""
                        }
                    ),
                    needed: stride,
                    available,
                },
            ));
        }
        // The zero bytes that pad the last 512-byte block are not frames:
        // when the data ends before the claim, complete frames made only of
        // zero bytes that start in the file's last block are padding.
        let file_len = bytes.len() as u64;
        let last_block = file_len.saturating_sub(1) / 512 * 512;
        while frames > 0 {
            let start = data_off + (frames - 1) * stride;
            let end = start + stride;
            let zero = bytes[start as usize..end as usize].iter().all(|&b| b == 0);
            if zero && start + stride > last_block {
                frames -= 1;
            } else {
                break;
            }
        }
    }
    // From here every count fits in the file.
    let frames = frames as usize;
    let data_off = data_off as usize;
    let stride = stride as usize;
    let labels = point_labels(&groups, point_count);
    let units = find("POINT", "UNITS")
        .map(|p| p.as_strings().into_iter().next().unwrap_or_default())
        .unwrap_or_default();

    // With no points there is nothing to read, however many frames are claimed.
    let frames_to_read = if point_count == 0 { 0 } else { frames };
    let n = frames_to_read * point_count;
    let mut points: Vec<Sample> = Vec::with_capacity(n);
    let mut residuals: Vec<f32> = Vec::with_capacity(n);
    let mut computed: Vec<bool> = Vec::with_capacity(n);
    let analog_unsigned = find("ANALOG", "FORMAT")
        .and_then(|p| p.as_strings().into_iter().next())
        .is_some_and(|f| f.eq_ignore_ascii_case("UNSIGNED"));
    let analog_per_frame = (analog_channels * analog_spf) as usize;
    let mut analog: Vec<f32> = Vec::with_capacity(frames * analog_per_frame);
    let abs_scale = f64::from(scale.abs());
    // With no bytes per frame there is nothing to read in any frame.
    let frames_with_data = if stride == 0 { 0 } else { frames };
    for f in 0..frames_with_data {
        let base = data_off + f * stride;
        let abase = base + point_count * 4 * word;
        for k in 0..analog_per_frame {
            let o = abase + k * word;
            analog.push(if is_float {
                b.f32(o, "analog data")?
            } else if analog_unsigned {
                f32::from(b.u16(o, "analog data")?)
            } else {
                f32::from(b.i16(o, "analog data")?)
            });
        }
        if f >= frames_to_read {
            continue;
        }
        for p in 0..point_count {
            let o = base + p * 4 * word;
            if is_float {
                let x = b.f32(o, "a point")?;
                let y = b.f32(o + 4, "a point")?;
                let z = b.f32(o + 8, "a point")?;
                let r = b.f32(o + 12, "a point")?;
                if r < 0.0 || r.is_nan() || x.is_nan() || y.is_nan() || z.is_nan() {
                    points.push(None);
                    residuals.push(-1.0);
                    computed.push(false);
                    continue;
                }
                for v in [x, y, z] {
                    if !v.is_finite() {
                        return Err(err(
                            o,
                            C3dErrorKind::NonFinite {
                                frame: f,
                                point: p,
                                value: v,
                            },
                        ));
                    }
                }
                points.push(Some([f64::from(x), f64::from(y), f64::from(z)]));
                let word4 = if r < 65536.0 { r as u32 } else { 0 };
                residuals.push(((word4 & 0xff) as f64 * abs_scale) as f32);
                computed.push(word4 & 0xff == 0);
            } else {
                let x = b.i16(o, "a point")?;
                let y = b.i16(o + 2, "a point")?;
                let z = b.i16(o + 4, "a point")?;
                let r = b.i16(o + 6, "a point")?;
                if r < 0 {
                    points.push(None);
                    residuals.push(-1.0);
                    computed.push(false);
                    continue;
                }
                let s = f64::from(scale);
                points.push(Some([f64::from(x) * s, f64::from(y) * s, f64::from(z) * s]));
                residuals.push(((r & 0xff) as f64 * abs_scale) as f32);
                computed.push(r & 0xff == 0);
            }
        }
    }
    Ok(C3dFile {
        processor,
        header,
        groups,
        labels,
        rate_hz: rate,
        first_frame,
        frame_count: frames,
        frames_claimed,
        units,
        scale,
        analog_channels: analog_channels as usize,
        analog_samples_per_frame: analog_spf as usize,
        points,
        residuals,
        computed,
        analog,
    })
}

/// Labels from `POINT:LABELS`, `LABELS2`, ...; padded with empty strings to `n`.
/// One pass over the group (a map by name), not one scan per `LABELSk`.
fn point_labels(groups: &[Group], n: usize) -> Vec<String> {
    let mut labels = Vec::with_capacity(n.min(1 << 16));
    if let Some(g) = groups.iter().find(|g| g.name.eq_ignore_ascii_case("POINT")) {
        let by_name: std::collections::HashMap<std::borrow::Cow<'_, str>, &Parameter> = g
            .parameters
            .iter()
            .rev() // the first of duplicated names wins, as `Group::parameter` finds it
            .map(|p| {
                let key = if p.name.bytes().any(|c| c.is_ascii_lowercase()) {
                    std::borrow::Cow::Owned(p.name.to_ascii_uppercase())
                } else {
                    std::borrow::Cow::Borrowed(p.name.as_str())
                };
                (key, p)
            })
            .collect();
        let mut k = 1;
        while labels.len() < n {
            let name = if k == 1 {
                "LABELS".to_string()
            } else {
                format!("LABELS{k}")
            };
            let Some(p) = by_name.get(name.as_str()) else {
                break;
            };
            for s in p.as_strings() {
                if labels.len() < n {
                    labels.push(s);
                }
            }
            k += 1;
        }
    }
    // `n` is bounded by the data section here, so this cannot be huge.
    labels.resize(n, String::new());
    labels
}

/// Parses the group/parameter chain starting at `start`.
fn read_parameters(b: &Bytes<'_>, start: usize) -> Result<Vec<Group>, C3dError> {
    let mut groups: Vec<Group> = Vec::new();
    let mut orphans: Vec<(u8, Parameter)> = Vec::new();
    let mut pos = start;
    loop {
        if pos >= b.b.len() {
            // Chains that run exactly to the end of the file just end.
            break;
        }
        let name_len = b.i8(pos, "a parameter entry")?;
        if name_len == 0 {
            break;
        }
        let gid = b.i8(pos + 1, "a parameter entry")?;
        if gid == 0 {
            break;
        }
        let len = usize::from(name_len.unsigned_abs());
        let name_bytes = b.slice(pos + 2, len, "a parameter name")?;
        let name = String::from_utf8_lossy(name_bytes).trim().to_string();
        let off_pos = pos + 2 + len;
        let next = b.u16(off_pos, "a parameter entry")?;
        let locked = name_len < 0;
        if gid < 0 {
            let dlen = usize::from(b.u8(off_pos + 2, "a group description")?);
            let desc = b.slice(off_pos + 3, dlen, "a group description")?;
            let id = gid.unsigned_abs();
            let description = String::from_utf8_lossy(desc).trim().to_string();
            if let Some(g) = groups.iter_mut().find(|g| g.id == id) {
                g.name = name.clone();
                g.description = description;
                g.locked = locked;
            } else {
                groups.push(Group {
                    id,
                    name: name.clone(),
                    description,
                    locked,
                    parameters: Vec::new(),
                });
            }
        } else {
            let ty = b.i8(off_pos + 2, "a parameter type")?;
            let elem = match ty {
                -1 | 1 => 1usize,
                2 => 2,
                4 => 4,
                _ => {
                    return Err(err(
                        off_pos + 2,
                        C3dErrorKind::BadParameterType {
                            name: name.clone(),
                            found: ty,
                        },
                    ));
                }
            };
            let ndims = usize::from(b.u8(off_pos + 3, "a parameter's dimensions")?);
            let dims: Vec<usize> = b
                .slice(off_pos + 4, ndims, "a parameter's dimensions")?
                .iter()
                .map(|&d| usize::from(d))
                .collect();
            // At most 255^255: use checked arithmetic, then check against the file.
            let count = dims
                .iter()
                .try_fold(1usize, |acc, &d| acc.checked_mul(d))
                .unwrap_or(usize::MAX);
            let data_pos = off_pos + 4 + ndims;
            let size = count.saturating_mul(elem);
            let raw = b.slice(data_pos, size, &format!("the data of parameter {name:?}"))?;
            let data = match ty {
                -1 => ParameterData::Char(raw.to_vec()),
                1 => ParameterData::Byte(raw.to_vec()),
                2 => ParameterData::Int16(
                    raw.chunks_exact(2)
                        .map(|c| b.p.i16_from([c[0], c[1]]))
                        .collect(),
                ),
                _ => ParameterData::Float(
                    raw.chunks_exact(4)
                        .map(|c| b.p.f32_from([c[0], c[1], c[2], c[3]]))
                        .collect(),
                ),
            };
            let dpos = data_pos + size;
            let dlen = usize::from(b.u8(dpos, "a parameter description")?);
            let desc = b.slice(dpos + 1, dlen, "a parameter description")?;
            let param = Parameter {
                name: name.clone(),
                description: String::from_utf8_lossy(desc).trim().to_string(),
                locked,
                dims,
                data,
                offset: pos as u64,
            };
            orphans.push((gid as u8, param));
        }
        if next == 0 {
            break;
        }
        // `next` is read unsigned, so the chain always moves forward and ends.
        pos = off_pos + usize::from(next);
    }
    for (gid, p) in orphans {
        match groups.iter_mut().find(|g| g.id == gid) {
            Some(g) => g.parameters.push(p),
            None => groups.push(Group {
                id: gid,
                name: String::new(),
                description: String::new(),
                locked: false,
                parameters: vec![p],
            }),
        }
    }
    Ok(groups)
}
