//! The parameter section: groups and parameters of every C3D type, read
//! from and encoded to their byte entries.

use super::number::Bytes;
use super::{C3dError, C3dErrorKind, Processor, err};
use crate::error::{WriteError, quote};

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

pub(super) fn char_param(name: &str, strings: &[&str]) -> Parameter {
    let w = strings.iter().map(|s| s.len()).max().unwrap_or(0).max(1);
    let mut data = Vec::with_capacity(w * strings.len());
    for s in strings {
        data.extend_from_slice(s.as_bytes());
        data.extend(std::iter::repeat_n(b' ', w - s.len()));
    }
    Parameter::new(name, vec![w, strings.len()], ParameterData::Char(data))
}

pub(super) fn int_param(name: &str, v: Vec<i16>) -> Parameter {
    let dims = if v.len() == 1 { vec![] } else { vec![v.len()] };
    Parameter::new(name, dims, ParameterData::Int16(v))
}

pub(super) fn float_param(name: &str, v: f32) -> Parameter {
    Parameter::new(name, vec![], ParameterData::Float(vec![v]))
}

/// Parses the group/parameter chain starting at `start`.
pub(super) fn read_parameters(b: &Bytes<'_>, start: usize) -> Result<Vec<Group>, C3dError> {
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
            let param = read_parameter(b, pos, off_pos, name, locked)?;
            orphans.push((gid as u8, param));
        }
        if next == 0 {
            break;
        }
        // `next` is read unsigned, so the chain always moves forward and ends.
        pos = off_pos + usize::from(next);
    }
    attach(&mut groups, orphans);
    Ok(groups)
}

/// One parameter entry: `pos` is the entry's start, `off_pos` where its
/// "next" offset is (type, dimensions, data and description follow).
fn read_parameter(
    b: &Bytes<'_>,
    pos: usize,
    off_pos: usize,
    name: String,
    locked: bool,
) -> Result<Parameter, C3dError> {
    let ty = b.i8(off_pos + 2, "a parameter type")?;
    let elem = match ty {
        -1 | 1 => 1usize,
        2 => 2,
        4 => 4,
        _ => {
            return Err(err(
                off_pos + 2,
                C3dErrorKind::BadParameterType { name, found: ty },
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
    Ok(Parameter {
        name,
        description: String::from_utf8_lossy(desc).trim().to_string(),
        locked,
        dims,
        data,
        offset: pos as u64,
    })
}

/// Puts each parameter into its group (by id), in file order; parameters
/// of an absent group go to a nameless group of that id.
fn attach(groups: &mut Vec<Group>, orphans: Vec<(u8, Parameter)>) {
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
}

/// Encodes the parameter section (starting with its 4-byte header), padded to blocks.
pub(crate) fn encode_parameters(
    groups: &[Group],
    p: Processor,
    out: &mut Vec<u8>,
) -> Result<(), WriteError> {
    let start = out.len();
    out.extend_from_slice(&[1, 0x50, 0, p.code()]);
    let mut entries: Vec<Vec<u8>> = Vec::new();
    for g in groups {
        entries.push(group_entry(g)?);
        for prm in &g.parameters {
            entries.push(parameter_entry(prm, g.id, p)?);
        }
    }
    link_entries(entries, p, out)?;
    // Terminator, then pad to whole blocks.
    out.extend_from_slice(&[0, 0]);
    let len = out.len() - start;
    let blocks = len.div_ceil(512);
    if blocks > 255 {
        return Err(WriteError::TooLarge {
            what: "the c3d parameter section (blocks)",
            value: blocks as u64,
            max: 255,
        });
    }
    out.resize(start + blocks * 512, 0);
    out[start + 2] = blocks as u8;
    Ok(())
}

/// A group or parameter name as stored: 1 to 127 bytes.
fn name_bytes(name: &str) -> Result<Vec<u8>, WriteError> {
    let b = name.as_bytes();
    if b.is_empty() || b.len() > 127 {
        return Err(WriteError::BadName {
            name: quote(name),
            reason: "c3d group and parameter names have 1 to 127 bytes",
        });
    }
    Ok(b.to_vec())
}

/// A description as stored: its first 255 bytes.
fn desc_bytes(d: &str) -> Vec<u8> {
    d.as_bytes().iter().take(255).copied().collect()
}

/// A group's entry, its "next" offset left 0 for [`link_entries`].
fn group_entry(g: &Group) -> Result<Vec<u8>, WriteError> {
    if g.id == 0 || g.id > 127 {
        return Err(WriteError::BadOption(format!(
            "group id {} is not in 1..=127",
            g.id
        )));
    }
    let n = name_bytes(&g.name)?;
    let d = desc_bytes(&g.description);
    let mut e = Vec::new();
    let len = n.len() as i8;
    e.push(if g.locked { -len } else { len } as u8);
    e.push((-(g.id as i8)) as u8);
    e.extend_from_slice(&n);
    e.extend_from_slice(&[0, 0]); // next offset, patched by `link_entries`
    e.push(d.len() as u8);
    e.extend_from_slice(&d);
    Ok(e)
}

/// A parameter's entry in group `gid`, its "next" offset left 0 for
/// [`link_entries`].
fn parameter_entry(prm: &Parameter, gid: u8, p: Processor) -> Result<Vec<u8>, WriteError> {
    let n = name_bytes(&prm.name)?;
    if prm.dims.len() > 255 || prm.dims.iter().any(|&d| d > 255) {
        return Err(WriteError::TooLarge {
            what: "a c3d parameter dimension",
            value: prm.dims.iter().copied().max().unwrap_or(0) as u64,
            max: 255,
        });
    }
    let count: usize = prm.dims.iter().product();
    if count != prm.data.len() {
        return Err(WriteError::BadOption(format!(
            "parameter {} has dims {:?} but {} values",
            prm.name,
            prm.dims,
            prm.data.len()
        )));
    }
    let d = desc_bytes(&prm.description);
    let mut e = Vec::new();
    let len = n.len() as i8;
    e.push(if prm.locked { -len } else { len } as u8);
    e.push(gid);
    e.extend_from_slice(&n);
    e.extend_from_slice(&[0, 0]);
    e.push(prm.data.type_code() as u8);
    e.push(prm.dims.len() as u8);
    e.extend(prm.dims.iter().map(|&d| d as u8));
    match &prm.data {
        ParameterData::Char(v) | ParameterData::Byte(v) => e.extend_from_slice(v),
        ParameterData::Int16(v) => v.iter().for_each(|&x| e.extend(p.i16_to(x))),
        ParameterData::Float(v) => {
            for &x in v {
                let b = p.f32_to(x).ok_or_else(|| {
                    WriteError::BadOption(format!(
                        "parameter {} value {x} does not fit the processor format",
                        prm.name
                    ))
                })?;
                e.extend(b);
            }
        }
    }
    e.push(d.len() as u8);
    e.extend_from_slice(&d);
    Ok(e)
}

/// Sets each entry's "next" offset (0 for the last) and appends the entries.
fn link_entries(entries: Vec<Vec<u8>>, p: Processor, out: &mut Vec<u8>) -> Result<(), WriteError> {
    let last = entries.len().saturating_sub(1);
    for (i, mut e) in entries.into_iter().enumerate() {
        let len = usize::from((e[0] as i8).unsigned_abs());
        let off_pos = 2 + len;
        let next = if i == last { 0 } else { e.len() - off_pos };
        let next = i16::try_from(next).map_err(|_| WriteError::TooLarge {
            what: "a c3d parameter entry (bytes)",
            value: next as u64,
            max: i16::MAX as u64,
        })?;
        e[off_pos..off_pos + 2].copy_from_slice(&p.i16_to(next));
        out.extend_from_slice(&e);
    }
    Ok(())
}
