//! The reader: header, parameters, the layout of the data section (which
//! field wins, see the module doc of `c3d`), then the frames.

use handpose_markers::Sample;

use super::labels::point_labels;
use super::number::Bytes;
use super::parameters::{Group, ParameterData, read_parameters};
use super::{C3dError, C3dErrorKind, C3dFile, Header, Parameter, Processor, err};

/// Reads the whole file from memory.
pub fn read(bytes: &[u8]) -> Result<C3dFile, C3dError> {
    let (processor, header) = read_header(bytes)?;
    let b = Bytes {
        b: bytes,
        p: processor,
    };
    let param_off = (usize::from(header.parameter_block) - 1) * 512;
    let groups = read_parameters(&b, param_off + 4)?;
    let layout = Layout::of(&header, &groups, bytes)?;
    let labels = point_labels(&groups, layout.point_count);
    let units = find(&groups, "POINT", "UNITS")
        .map(|p| p.as_strings().into_iter().next().unwrap_or_default())
        .unwrap_or_default();
    let analog_unsigned = find(&groups, "ANALOG", "FORMAT")
        .and_then(|p| p.as_strings().into_iter().next())
        .is_some_and(|f| f.eq_ignore_ascii_case("UNSIGNED"));
    let data = read_frames(&b, &layout, analog_unsigned)?;
    Ok(C3dFile {
        processor,
        header,
        groups,
        labels,
        rate_hz: layout.rate,
        first_frame: layout.first_frame,
        frame_count: layout.frames,
        frames_claimed: layout.frames_claimed,
        units,
        scale: layout.scale,
        analog_channels: layout.analog_channels,
        analog_samples_per_frame: layout.analog_spf,
        points: data.points,
        residuals: data.residuals,
        computed: data.computed,
        analog: data.analog,
    })
}

/// A parameter by group and name (case-insensitive; the first group of
/// that name).
fn find<'a>(groups: &'a [Group], group: &str, name: &str) -> Option<&'a Parameter> {
    groups
        .iter()
        .find(|x| x.name.eq_ignore_ascii_case(group))
        .and_then(|x| x.parameter(name))
}

/// The processor format (from the parameter section's header) and the
/// 512-byte header.
fn read_header(bytes: &[u8]) -> Result<(Processor, Header), C3dError> {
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
    Ok((processor, header))
}

/// Where the data section is and what each frame holds, every count
/// checked against the bytes present.
struct Layout {
    point_count: usize,
    scale: f32,
    /// Bytes per number: 4 for float data, 2 for integer data.
    word: usize,
    rate: f64,
    first_frame: u32,
    /// Frames present (at most the claim).
    frames: usize,
    frames_claimed: u64,
    analog_channels: usize,
    analog_spf: usize,
    /// Byte offset of the first frame.
    data_off: usize,
    /// Bytes per frame.
    stride: usize,
}

impl Layout {
    fn of(header: &Header, groups: &[Group], bytes: &[u8]) -> Result<Self, C3dError> {
        let point_count = point_count(header, groups)?;
        let scale = point_scale(header, groups)?;
        let word = if scale < 0.0 { 4usize } else { 2 };
        let rate = point_rate(header, groups)?;
        let (frames, first_frame) = claimed_frames(header, groups);
        let (analog_channels, analog_spf) = analog_layout(header, groups, rate);
        let data_off = (data_start_block(header, groups)? - 1) * 512;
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
        let present = frames_present(
            bytes,
            FrameClaim {
                data_off,
                stride,
                frames,
                point_count,
                analog_bytes,
            },
        )?;
        // From here every count fits in the file.
        Ok(Self {
            point_count,
            scale,
            word,
            rate,
            first_frame,
            frames: present as usize,
            frames_claimed: frames,
            analog_channels: analog_channels as usize,
            analog_spf: analog_spf as usize,
            data_off: data_off as usize,
            stride: stride as usize,
        })
    }
}

/// Points per frame: `POINT:USED`, else header word 2.
fn point_count(header: &Header, groups: &[Group]) -> Result<usize, C3dError> {
    let point_count = find(groups, "POINT", "USED")
        .and_then(Parameter::first_count)
        .unwrap_or(u64::from(header.point_count));
    if point_count > 65535 {
        let off = find(groups, "POINT", "USED").map_or(2, |p| p.offset as usize);
        return Err(err(
            off,
            C3dErrorKind::BadValue {
                what: "POINT:USED".into(),
                found: point_count.to_string(),
                expected: "at most 65535",
            },
        ));
    }
    Ok(point_count as usize)
}

/// `POINT:SCALE`, else the header's (negative: float data).
fn point_scale(header: &Header, groups: &[Group]) -> Result<f32, C3dError> {
    let scale = find(groups, "POINT", "SCALE")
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
    Ok(scale)
}

/// `POINT:RATE`, else the header's; a plausible rate.
fn point_rate(header: &Header, groups: &[Group]) -> Result<f64, C3dError> {
    let rate = find(groups, "POINT", "RATE")
        .and_then(Parameter::first_f64)
        .unwrap_or(f64::from(header.frame_rate));
    if !crate::plausible_rate(rate) {
        let off = find(groups, "POINT", "RATE").map_or(20, |p| p.offset as usize);
        return Err(err(
            off,
            C3dErrorKind::BadValue {
                what: "POINT:RATE".into(),
                found: format!("{} Hz", crate::short_f64(rate)),
                expected: crate::RATE_RANGE_TEXT,
            },
        ));
    }
    Ok(rate)
}

/// The frames the file claims and its first frame number (see the module
/// doc for which field wins).
fn claimed_frames(header: &Header, groups: &[Group]) -> (u64, u32) {
    let trial_start = find(groups, "TRIAL", "ACTUAL_START_FIELD").and_then(Parameter::as_u32_pair);
    let trial_end = find(groups, "TRIAL", "ACTUAL_END_FIELD").and_then(Parameter::as_u32_pair);
    let header_frames = if header.last_frame >= header.first_frame {
        u64::from(header.last_frame - header.first_frame) + 1
    } else {
        0
    };
    let frames_param = find(groups, "POINT", "FRAMES");
    let long_frames = find(groups, "POINT", "LONG_FRAMES").and_then(Parameter::first_count);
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
    (frames, first_frame)
}

/// Analog channels and samples per 3-D frame: `ANALOG:USED` and
/// `ANALOG:RATE / POINT:RATE`, else header words 3 and 10.
fn analog_layout(header: &Header, groups: &[Group], rate: f64) -> (u64, u64) {
    let analog_channels = find(groups, "ANALOG", "USED").and_then(Parameter::first_count);
    match analog_channels {
        Some(0) => (0u64, 0u64),
        Some(ch) => {
            let arate = find(groups, "ANALOG", "RATE").and_then(Parameter::first_f64);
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
    }
}

/// The data section's first block: header word 9, else `POINT:DATA_START`.
fn data_start_block(header: &Header, groups: &[Group]) -> Result<u64, C3dError> {
    let data_block = if header.data_block > 0 {
        u64::from(header.data_block)
    } else {
        find(groups, "POINT", "DATA_START")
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
    Ok(data_block)
}

/// What the file says its data section holds.
struct FrameClaim {
    data_off: u64,
    stride: u64,
    frames: u64,
    point_count: usize,
    analog_bytes: u64,
}

/// The frames present: the claim, or fewer when the data section ends
/// early, without the all-zero frames that pad the last block.
fn frames_present(bytes: &[u8], claim: FrameClaim) -> Result<u64, C3dError> {
    let FrameClaim {
        data_off,
        stride,
        frames,
        point_count,
        analog_bytes,
    } = claim;
    let available = (bytes.len() as u64).saturating_sub(data_off);
    if data_off > bytes.len() as u64 && frames > 0 && stride > 0 {
        return Err(err(
            bytes.len(),
            C3dErrorKind::Truncated {
                what: format!("the data section at block {}", data_off / 512 + 1),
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
    Ok(frames)
}

/// The data section, frame-major.
struct Frames {
    points: Vec<Sample>,
    residuals: Vec<f32>,
    computed: Vec<bool>,
    analog: Vec<f32>,
}

/// One point as read: the sample (`None` when invalid), its residual in
/// file units (`-1` when invalid) and whether it is computed.
type Point = (Sample, f32, bool);

const INVALID: Point = (None, -1.0, false);

/// Reads every frame's points and analog samples.
fn read_frames(b: &Bytes<'_>, l: &Layout, analog_unsigned: bool) -> Result<Frames, C3dError> {
    // With no points there is nothing to read, however many frames are claimed.
    let frames_to_read = if l.point_count == 0 { 0 } else { l.frames };
    let n = frames_to_read * l.point_count;
    let mut points: Vec<Sample> = Vec::with_capacity(n);
    let mut residuals: Vec<f32> = Vec::with_capacity(n);
    let mut computed: Vec<bool> = Vec::with_capacity(n);
    let is_float = l.scale < 0.0;
    let analog_per_frame = l.analog_channels * l.analog_spf;
    let mut analog: Vec<f32> = Vec::with_capacity(l.frames * analog_per_frame);
    // With no bytes per frame there is nothing to read in any frame.
    let frames_with_data = if l.stride == 0 { 0 } else { l.frames };
    for f in 0..frames_with_data {
        let base = l.data_off + f * l.stride;
        let abase = base + l.point_count * 4 * l.word;
        for k in 0..analog_per_frame {
            let o = abase + k * l.word;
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
        for p in 0..l.point_count {
            let o = base + p * 4 * l.word;
            let (sample, residual, is_computed) = if is_float {
                float_point(b, o, l.scale, f, p)?
            } else {
                integer_point(b, o, l.scale)?
            };
            points.push(sample);
            residuals.push(residual);
            computed.push(is_computed);
        }
    }
    Ok(Frames {
        points,
        residuals,
        computed,
        analog,
    })
}

/// A float point at `o`: invalid when its residual is negative or a
/// coordinate NaN; an infinite coordinate is an error.
fn float_point(b: &Bytes<'_>, o: usize, scale: f32, f: usize, p: usize) -> Result<Point, C3dError> {
    let x = b.f32(o, "a point")?;
    let y = b.f32(o + 4, "a point")?;
    let z = b.f32(o + 8, "a point")?;
    let r = b.f32(o + 12, "a point")?;
    if r < 0.0 || r.is_nan() || x.is_nan() || y.is_nan() || z.is_nan() {
        return Ok(INVALID);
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
    let word4 = if r < 65536.0 { r as u32 } else { 0 };
    Ok((
        Some([f64::from(x), f64::from(y), f64::from(z)]),
        ((word4 & 0xff) as f64 * f64::from(scale.abs())) as f32,
        word4 & 0xff == 0,
    ))
}

/// An integer point at `o`, in steps of `scale`: invalid when its residual
/// word is negative.
fn integer_point(b: &Bytes<'_>, o: usize, scale: f32) -> Result<Point, C3dError> {
    let x = b.i16(o, "a point")?;
    let y = b.i16(o + 2, "a point")?;
    let z = b.i16(o + 4, "a point")?;
    let r = b.i16(o + 6, "a point")?;
    if r < 0 {
        return Ok(INVALID);
    }
    let s = f64::from(scale);
    Ok((
        Some([f64::from(x) * s, f64::from(y) * s, f64::from(z) * s]),
        ((r & 0xff) as f64 * f64::from(scale.abs())) as f32,
        r & 0xff == 0,
    ))
}
