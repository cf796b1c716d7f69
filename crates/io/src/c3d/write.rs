//! The C3D writer.

use std::io::Write;

use handpose_markers::MarkerSequence;

use super::{C3dExtras, Group, OWN_GROUPS, Parameter, ParameterData, Processor};
use crate::error::{WriteError, quote};

/// How 3-D points are stored.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PointFormat {
    /// 32-bit floats (`POINT:SCALE` = -1): exact for values an `f32` holds.
    Float,
    /// 16-bit integers times `scale` mm (`POINT:SCALE` = scale > 0): within
    /// half a scale step; values beyond ±32767 steps are an error.
    Integer {
        /// Millimetres per integer step.
        scale: f32,
    },
}

/// Options of the C3D writer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WriteOptions {
    /// Processor format of the file.
    pub processor: Processor,
    /// Float or integer points.
    pub format: PointFormat,
}

impl Default for WriteOptions {
    /// Intel, float: what current software writes and reads everywhere.
    fn default() -> Self {
        Self {
            processor: Processor::Intel,
            format: PointFormat::Float,
        }
    }
}

fn char_param(name: &str, strings: &[&str]) -> Parameter {
    let w = strings.iter().map(|s| s.len()).max().unwrap_or(0).max(1);
    let mut data = Vec::with_capacity(w * strings.len());
    for s in strings {
        data.extend_from_slice(s.as_bytes());
        data.extend(std::iter::repeat_n(b' ', w - s.len()));
    }
    Parameter::new(name, vec![w, strings.len()], ParameterData::Char(data))
}

fn int_param(name: &str, v: Vec<i16>) -> Parameter {
    let dims = if v.len() == 1 { vec![] } else { vec![v.len()] };
    Parameter::new(name, dims, ParameterData::Int16(v))
}

fn float_param(name: &str, v: f32) -> Parameter {
    Parameter::new(name, vec![], ParameterData::Float(vec![v]))
}

/// Encodes the parameter section (starting with its 4-byte header), padded to blocks.
pub(crate) fn encode_parameters(
    groups: &[Group],
    p: Processor,
    out: &mut Vec<u8>,
) -> Result<(), WriteError> {
    let start = out.len();
    out.extend_from_slice(&[1, 0x50, 0, p.code()]);
    let name_bytes = |name: &str| -> Result<Vec<u8>, WriteError> {
        let b = name.as_bytes();
        if b.is_empty() || b.len() > 127 {
            return Err(WriteError::BadName {
                name: quote(name),
                reason: "c3d group and parameter names have 1 to 127 bytes",
            });
        }
        Ok(b.to_vec())
    };
    let desc_bytes = |d: &str| -> Vec<u8> { d.as_bytes().iter().take(255).copied().collect() };
    let mut entries: Vec<Vec<u8>> = Vec::new();
    for g in groups {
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
        e.extend_from_slice(&[0, 0]); // next offset, patched below
        e.push(d.len() as u8);
        e.extend_from_slice(&d);
        entries.push(e);
        for prm in &g.parameters {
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
            e.push(g.id);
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
            entries.push(e);
        }
    }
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

fn point_groups(
    seq: &MarkerSequence,
    scale: f32,
    data_start: u16,
    first: u32,
) -> Result<Vec<Group>, WriteError> {
    let n = seq.marker_count();
    let frames = seq.frame_count();
    for name in seq.names() {
        if name.len() > 255 {
            return Err(WriteError::BadName {
                name: quote(name),
                reason: "c3d labels have at most 255 bytes",
            });
        }
    }
    let mut point = vec![
        int_param("USED", vec![n as u16 as i16]),
        float_param("SCALE", scale),
        float_param("RATE", seq.rate_hz() as f32),
        int_param("DATA_START", vec![data_start as i16]),
        int_param("FRAMES", vec![frames.min(65535) as u16 as i16]),
        char_param("UNITS", &["mm"]),
    ];
    if frames > 65535 {
        point.push(float_param("LONG_FRAMES", frames as f32));
    }
    let names: Vec<&str> = seq.names().iter().map(String::as_str).collect();
    for (k, chunk) in names.chunks(255).enumerate() {
        let pname = if k == 0 {
            "LABELS".to_string()
        } else {
            format!("LABELS{}", k + 1)
        };
        point.push(char_param(&pname, chunk));
    }
    // One (empty) description per label, as readers such as the `c3d`
    // Python package expect.
    let blank = vec![""; names.len()];
    for (k, chunk) in blank.chunks(255).enumerate() {
        let pname = if k == 0 {
            "DESCRIPTIONS".to_string()
        } else {
            format!("DESCRIPTIONS{}", k + 1)
        };
        point.push(char_param(&pname, chunk));
    }
    if names.is_empty() {
        for pname in ["LABELS", "DESCRIPTIONS"] {
            point.push(Parameter::new(
                pname,
                vec![1, 0],
                ParameterData::Char(Vec::new()),
            ));
        }
    }
    let last = u64::from(first) + frames as u64 - u64::from(frames > 0);
    let last = u32::try_from(last).map_err(|_| WriteError::TooLarge {
        what: "the last frame number",
        value: last,
        max: u64::from(u32::MAX),
    })?;
    let pair = |v: u32| vec![(v & 0xffff) as u16 as i16, (v >> 16) as u16 as i16];
    Ok(vec![
        Group {
            id: 1,
            name: "POINT".into(),
            description: "3-D point parameters".into(),
            locked: false,
            parameters: point,
        },
        Group {
            id: 2,
            name: "ANALOG".into(),
            description: "analog data parameters".into(),
            locked: false,
            // No analog data: ANALOG:RATE 0, consistent with header word
            // 10 (analog samples per frame) = 0, which the `c3d` package checks.
            parameters: vec![int_param("USED", vec![0]), float_param("RATE", 0.0)],
        },
        Group {
            id: 3,
            name: "TRIAL".into(),
            description: "trial parameters".into(),
            locked: false,
            parameters: vec![
                int_param("ACTUAL_START_FIELD", pair(first)),
                int_param("ACTUAL_END_FIELD", pair(last)),
            ],
        },
    ])
}

/// Analog data to write after each frame's points.
struct AnalogOut<'a> {
    /// Values per frame (channels x samples per frame).
    per_frame: usize,
    samples_per_frame: usize,
    values: &'a [f32],
    unsigned: bool,
}

/// Whether a parameter name is one the writer makes for POINT.
fn own_point_parameter(name: &str) -> bool {
    let n = name.to_ascii_uppercase();
    let numbered = |base: &str| {
        n.strip_prefix(base)
            .is_some_and(|rest| rest.chars().all(|c| c.is_ascii_digit()))
    };
    matches!(
        n.as_str(),
        "USED" | "SCALE" | "RATE" | "DATA_START" | "FRAMES" | "LONG_FRAMES" | "UNITS"
    ) || numbered("LABELS")
        || numbered("DESCRIPTIONS")
}

/// Adds what `extras` holds to the writer's own groups; returns the analog
/// data to write and what could not be kept.
fn merge_extras<'a>(
    groups: &mut Vec<Group>,
    seq: &MarkerSequence,
    extras: &'a C3dExtras,
    opts: &WriteOptions,
) -> (Option<AnalogOut<'a>>, Vec<String>) {
    let mut dropped = Vec::new();
    let find = |name: &str| {
        extras
            .groups
            .iter()
            .find(|g| g.name.eq_ignore_ascii_case(name))
    };
    let same_points = extras.labels == seq.names();
    // POINT: parameters about the points, kept for the same points only.
    if let Some(src) = find("POINT") {
        let extra: Vec<&Parameter> = src
            .parameters
            .iter()
            .filter(|p| !own_point_parameter(&p.name))
            .collect();
        if same_points {
            let descriptions: Vec<&Parameter> = src
                .parameters
                .iter()
                .filter(|p| p.name.to_ascii_uppercase().starts_with("DESCRIPTIONS"))
                .collect();
            if !descriptions.is_empty() {
                groups[0]
                    .parameters
                    .retain(|p| !p.name.starts_with("DESCRIPTIONS"));
                groups[0]
                    .parameters
                    .extend(descriptions.into_iter().cloned());
            }
            groups[0].parameters.extend(extra.into_iter().cloned());
        } else if !extra.is_empty() {
            let names: Vec<&str> = extra.iter().map(|p| p.name.as_str()).collect();
            dropped.push(format!(
                "POINT parameters of the source's markers not written (the markers changed): {}",
                names.join(", ")
            ));
        }
    }
    // ANALOG: carried when the frames are the source's frames.
    let ch = extras.analog_channels;
    let spf = extras.analog_samples_per_frame;
    let mut analog = None;
    if ch > 0 {
        let per_frame = ch * spf;
        let unsigned = find("ANALOG")
            .and_then(|g| g.parameter("FORMAT"))
            .and_then(|p| p.as_strings().into_iter().next())
            .is_some_and(|f| f.eq_ignore_ascii_case("UNSIGNED"));
        let same_frames = extras.frame_count == seq.frame_count()
            && (extras.rate_hz as f32) == (seq.rate_hz() as f32)
            && extras.analog.len() == per_frame * seq.frame_count();
        let representable = match opts.format {
            PointFormat::Float => extras
                .analog
                .iter()
                .all(|&v| opts.processor.f32_to(v).is_some()),
            PointFormat::Integer { .. } => extras.analog.iter().all(|&v| {
                v.fract() == 0.0
                    && if unsigned {
                        (0.0..=65535.0).contains(&v)
                    } else {
                        (-32768.0..=32767.0).contains(&v)
                    }
            }),
        };
        let rate = (spf as f64 * seq.rate_hz()) as f32;
        if same_frames && representable && spf <= 65535 && per_frame <= 65535 {
            // ANALOG:USED and RATE describe the data written after each
            // frame's points, whether or not the source had an ANALOG group
            // (its channels may come from header words 3 and 10 alone):
            // without them a reader takes USED = 0, and every frame after the
            // first starts inside the previous one's analog samples.
            let mut params = vec![
                int_param("USED", vec![ch as u16 as i16]),
                float_param("RATE", rate),
            ];
            if let Some(src) = find("ANALOG") {
                params.extend(
                    src.parameters
                        .iter()
                        .filter(|p| {
                            !p.name.eq_ignore_ascii_case("USED")
                                && !p.name.eq_ignore_ascii_case("RATE")
                        })
                        .cloned(),
                );
                groups[1].description = src.description.clone();
            }
            groups[1].parameters = params;
            analog = Some(AnalogOut {
                per_frame,
                samples_per_frame: spf,
                values: &extras.analog,
                unsigned,
            });
        } else {
            dropped.push(format!(
                "{ch} analog channels ({} samples each) not written: {}",
                extras.frame_count * spf,
                if !same_frames {
                    "the frames are not the source's frames"
                } else {
                    "their values do not fit the output's number format"
                }
            ));
        }
    }
    // TRIAL: everything but the frame range, which is the sequence's.
    if let Some(src) = find("TRIAL") {
        groups[2].parameters.extend(
            src.parameters
                .iter()
                .filter(|p| {
                    !p.name.eq_ignore_ascii_case("ACTUAL_START_FIELD")
                        && !p.name.eq_ignore_ascii_case("ACTUAL_END_FIELD")
                })
                .cloned(),
        );
    }
    // Every other group, verbatim; force plates only with their analog data.
    let mut id = 4u8;
    for g in &extras.groups {
        if g.name.is_empty() || OWN_GROUPS.iter().any(|o| g.name.eq_ignore_ascii_case(o)) {
            continue;
        }
        if g.name.eq_ignore_ascii_case("FORCE_PLATFORM") && analog.is_none() && ch > 0 {
            dropped
                .push("c3d group FORCE_PLATFORM not written (its analog channels were not)".into());
            continue;
        }
        if id > 127 {
            dropped.push(format!(
                "c3d group {} not written (more than 127 groups)",
                g.name
            ));
            continue;
        }
        let mut g = g.clone();
        g.id = id;
        id += 1;
        groups.push(g);
    }
    (analog, dropped)
}

/// Encodes a sequence (mm) as a complete C3D file in memory.
///
/// The header's first frame is the sequence's `first_frame_in_file` (at
/// least 1, as C3D counts from 1). More than 65535 frames are recorded in
/// `POINT:LONG_FRAMES` and `TRIAL:ACTUAL_*_FIELD`.
pub fn encode(seq: &MarkerSequence, opts: &WriteOptions) -> Result<Vec<u8>, WriteError> {
    encode_with(seq, opts, None).map(|(bytes, _)| bytes)
}

/// Encodes a sequence with what its source C3D held beyond the points
/// ([`C3dExtras`], from [`C3dFile::extras`](super::C3dFile::extras)), as
/// ezc3d does when it rewrites a file: analog channels (when the sequence
/// has the source's frames and rate), every parameter group other than
/// POINT / ANALOG / TRIAL verbatim (events, subjects, force plates,
/// manufacturer...), TRIAL and POINT parameters other than those the writer
/// derives (POINT ones only while the markers are the source's). Returns the
/// bytes and one line per thing that could not be kept.
pub fn encode_with(
    seq: &MarkerSequence,
    opts: &WriteOptions,
    extras: Option<&C3dExtras>,
) -> Result<(Vec<u8>, Vec<String>), WriteError> {
    match (encode_inner(seq, opts, extras), extras) {
        // The source's parameters cannot be written back (an entry or the
        // section too large for the writer): write the points, and say so.
        (Err(WriteError::TooLarge { what, .. }), Some(x)) if what.contains("parameter") => {
            let (bytes, mut dropped) = encode_inner(seq, opts, None)?;
            dropped.extend(
                x.contents()
                    .into_iter()
                    .map(|c| format!("{c} ({what} too large)")),
            );
            Ok((bytes, dropped))
        }
        (r, _) => r,
    }
}

fn encode_inner(
    seq: &MarkerSequence,
    opts: &WriteOptions,
    extras: Option<&C3dExtras>,
) -> Result<(Vec<u8>, Vec<String>), WriteError> {
    let p = opts.processor;
    let n = seq.marker_count();
    let frames = seq.frame_count();
    if n > 65535 {
        return Err(WriteError::TooLarge {
            what: "the number of markers",
            value: n as u64,
            max: 65535,
        });
    }
    let rate = seq.rate_hz() as f32;
    if !(rate.is_finite() && rate > 0.0) || p.f32_to(rate).is_none() {
        return Err(WriteError::BadRate(seq.rate_hz()));
    }
    let scale = match opts.format {
        PointFormat::Float => -1.0f32,
        PointFormat::Integer { scale } => {
            if !(scale.is_finite() && scale > 0.0) || p.f32_to(scale).is_none() {
                return Err(WriteError::BadOption(format!(
                    "integer POINT:SCALE must be finite and positive, got {scale}"
                )));
            }
            scale
        }
    };
    let first =
        u32::try_from(seq.first_frame_in_file().max(1)).map_err(|_| WriteError::TooLarge {
            what: "the first frame number",
            value: seq.first_frame_in_file(),
            max: u64::from(u32::MAX),
        })?;
    // Parameter size does not depend on the data start value: measure, then build.
    let build = |data_start: u16| -> Result<_, WriteError> {
        let mut groups = point_groups(seq, scale, data_start, first)?;
        let (analog, dropped) = match extras {
            Some(x) => merge_extras(&mut groups, seq, x, opts),
            None => (None, Vec::new()),
        };
        Ok((groups, analog, dropped))
    };
    let mut params = Vec::new();
    encode_parameters(&build(0)?.0, p, &mut params)?;
    let data_block = 2 + params.len() / 512;
    let data_block16 = u16::try_from(data_block).map_err(|_| WriteError::TooLarge {
        what: "the c3d data start block",
        value: data_block as u64,
        max: 65535,
    })?;
    params.clear();
    let (groups, analog, dropped) = build(data_block16)?;
    encode_parameters(&groups, p, &mut params)?;

    let word = if scale < 0.0 { 4 } else { 2 };
    let analog_per_frame = analog.as_ref().map_or(0, |a| a.per_frame);
    let data_len = frames
        .checked_mul(n * 4 * word + analog_per_frame * word)
        .ok_or(WriteError::TooLarge {
            what: "the c3d data section (bytes)",
            value: u64::MAX,
            max: usize::MAX as u64,
        })?;
    let mut out = Vec::with_capacity(512 + params.len() + data_len + 512);
    // Header.
    let mut h = [0u8; 512];
    h[0] = 2;
    h[1] = 0x50;
    let put16 = |h: &mut [u8; 512], word: usize, v: u16| {
        h[2 * (word - 1)..2 * word].copy_from_slice(&p.i16_to(v as i16));
    };
    let last = u64::from(first) + frames as u64 - u64::from(frames > 0);
    put16(&mut h, 2, n as u16);
    put16(&mut h, 3, analog_per_frame as u16);
    put16(&mut h, 4, first.min(65535) as u16);
    put16(&mut h, 5, last.min(65535) as u16);
    put16(&mut h, 6, 0);
    h[12..16].copy_from_slice(&p.f32_to(scale).unwrap_or([0; 4]));
    put16(&mut h, 9, data_block16);
    put16(
        &mut h,
        10,
        analog.as_ref().map_or(0, |a| a.samples_per_frame as u16),
    );
    h[20..24].copy_from_slice(&p.f32_to(rate).unwrap_or([0; 4]));
    out.extend_from_slice(&h);
    out.extend_from_slice(&params);

    // Data.
    let names = seq.names();
    for (f, frame) in seq.frames().enumerate() {
        for (m, s) in frame.iter().enumerate() {
            // Residual word: 0 for computed (the C3D convention), 0x0101 for
            // measured: residual 1 in the low byte, as the C3D guide and the
            // `c3d` package read it, and in the high byte, where ezc3d 1.7
            // reads it (the other byte is the camera mask for each reader).
            let residual: i16 = if seq.is_computed(f, m) { 0 } else { 0x0101 };
            let out_of_range = |v: f64, what: &str| WriteError::OutOfRange {
                frame: f,
                marker: names[m].clone(),
                value: v,
                format: what.to_string(),
            };
            match (opts.format, s) {
                (PointFormat::Float, Some(xyz)) => {
                    for &v in xyz {
                        let b = p
                            .f32_to(v as f32)
                            .ok_or_else(|| out_of_range(v, "a c3d float"))?;
                        out.extend_from_slice(&b);
                    }
                    out.extend_from_slice(&p.f32_to(f32::from(residual)).unwrap_or([0; 4]));
                }
                (PointFormat::Float, None) => {
                    for _ in 0..3 {
                        out.extend_from_slice(&p.f32_to(0.0).unwrap_or([0; 4]));
                    }
                    out.extend_from_slice(&p.f32_to(-1.0).unwrap_or([0; 4]));
                }
                (PointFormat::Integer { scale }, Some(xyz)) => {
                    for &v in xyz {
                        let q = (v / f64::from(scale)).round();
                        if !(-32768.0..=32767.0).contains(&q) {
                            return Err(out_of_range(
                                v,
                                &format!("a c3d 16-bit integer at scale {scale}"),
                            ));
                        }
                        out.extend_from_slice(&p.i16_to(q as i16));
                    }
                    out.extend_from_slice(&p.i16_to(residual));
                }
                (PointFormat::Integer { .. }, None) => {
                    for _ in 0..3 {
                        out.extend_from_slice(&p.i16_to(0));
                    }
                    out.extend_from_slice(&p.i16_to(-1));
                }
            }
        }
        if let Some(a) = &analog {
            // Checked representable in `merge_extras`.
            for &v in &a.values[f * a.per_frame..(f + 1) * a.per_frame] {
                match opts.format {
                    PointFormat::Float => out.extend_from_slice(&p.f32_to(v).unwrap_or([0; 4])),
                    PointFormat::Integer { .. } if a.unsigned => {
                        out.extend_from_slice(&p.i16_to(v as u16 as i16));
                    }
                    PointFormat::Integer { .. } => out.extend_from_slice(&p.i16_to(v as i16)),
                }
            }
        }
    }
    let padded = out.len().div_ceil(512) * 512;
    out.resize(padded, 0);
    Ok((out, dropped))
}

/// Writes a sequence as C3D (see [`encode`]).
pub fn write(
    w: &mut dyn Write,
    seq: &MarkerSequence,
    opts: &WriteOptions,
) -> Result<(), WriteError> {
    let bytes = encode(seq, opts)?;
    w.write_all(&bytes)?;
    Ok(())
}
