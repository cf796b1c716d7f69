//! The C3D writer.

use std::io::Write;

use handpose_markers::MarkerSequence;

use super::extras::{AnalogOut, merge_extras};
use super::options::{PointFormat, WriteOptions};
use super::parameters::{char_param, encode_parameters, float_param, int_param};
use super::{C3dExtras, Group, Parameter, ParameterData, Processor};
use crate::error::{WriteError, quote};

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
    let (scale, first) = check(seq, opts)?;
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
    let data_len = seq
        .frame_count()
        .checked_mul(seq.marker_count() * 4 * word + analog_per_frame * word)
        .ok_or(WriteError::TooLarge {
            what: "the c3d data section (bytes)",
            value: u64::MAX,
            max: usize::MAX as u64,
        })?;
    let mut out = Vec::with_capacity(512 + params.len() + data_len + 512);
    out.extend_from_slice(&header_block(
        seq,
        p,
        scale,
        first,
        data_block16,
        analog.as_ref(),
    ));
    out.extend_from_slice(&params);
    // The frames in consecutive parts, each on a thread of its own; the first error is the
    // first part's that has one, the serial loop's.
    let frame_bytes = data_len / seq.frame_count().max(1);
    let parts = crate::parts::map(seq.frame_count(), FRAMES_PER_PART, |frames| {
        let mut part = Vec::with_capacity(frames.len() * frame_bytes);
        write_frames(&mut part, seq, frames, opts, analog.as_ref()).map(|()| part)
    });
    for part in parts {
        out.extend_from_slice(&part?);
    }
    let padded = out.len().div_ceil(512) * 512;
    out.resize(padded, 0);
    Ok((out, dropped))
}

/// Checks what the file can hold: the marker count, the rate, the integer
/// scale and the first frame; returns `POINT:SCALE` and the first frame.
fn check(seq: &MarkerSequence, opts: &WriteOptions) -> Result<(f32, u32), WriteError> {
    let p = opts.processor;
    let n = seq.marker_count();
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
    Ok((scale, first))
}

/// The 512-byte header (frame numbers above 65535 are in the TRIAL group).
fn header_block(
    seq: &MarkerSequence,
    p: Processor,
    scale: f32,
    first: u32,
    data_block: u16,
    analog: Option<&AnalogOut<'_>>,
) -> [u8; 512] {
    let frames = seq.frame_count();
    let mut h = [0u8; 512];
    h[0] = 2;
    h[1] = 0x50;
    let put16 = |h: &mut [u8; 512], word: usize, v: u16| {
        h[2 * (word - 1)..2 * word].copy_from_slice(&p.i16_to(v as i16));
    };
    let last = u64::from(first) + frames as u64 - u64::from(frames > 0);
    put16(&mut h, 2, seq.marker_count() as u16);
    put16(&mut h, 3, analog.map_or(0, |a| a.per_frame) as u16);
    put16(&mut h, 4, first.min(65535) as u16);
    put16(&mut h, 5, last.min(65535) as u16);
    put16(&mut h, 6, 0);
    h[12..16].copy_from_slice(&p.f32_to(scale).unwrap_or([0; 4]));
    put16(&mut h, 9, data_block);
    put16(&mut h, 10, analog.map_or(0, |a| a.samples_per_frame as u16));
    h[20..24].copy_from_slice(&p.f32_to(seq.rate_hz() as f32).unwrap_or([0; 4]));
    h
}

/// Frames of the data section worth a thread of their own.
const FRAMES_PER_PART: usize = 512;

/// Appends the frames `frames`: each one's points (with their residual words), then its
/// analog samples.
fn write_frames(
    out: &mut Vec<u8>,
    seq: &MarkerSequence,
    frames: std::ops::Range<usize>,
    opts: &WriteOptions,
    analog: Option<&AnalogOut<'_>>,
) -> Result<(), WriteError> {
    let p = opts.processor;
    let names = seq.names();
    for f in frames {
        let frame = seq.frame(f);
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
        if let Some(a) = analog {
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
    Ok(())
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

#[cfg(test)]
mod tests {
    use super::*;

    /// 3000 frames of two markers, the second missing every 7th frame and computed every
    /// 5th; `big` (mm) at the frames `at`.
    fn long(big: f64, at: &[usize]) -> MarkerSequence {
        let mut s = MarkerSequence::new(vec!["a".into(), "b".into()], 100.0).unwrap();
        for f in 0..3000 {
            let v = f as f64 * 0.37;
            let a = if at.contains(&f) { big } else { v };
            let b = (f % 7 != 0).then_some([-v, 2.0 * v, 1.5]);
            s.push_frame_flagged(
                &[Some([a, 1.0, 2.0]), b],
                &[false, f % 5 == 0 && b.is_some()],
            )
            .unwrap();
        }
        s
    }

    #[test]
    fn frames_in_parts_are_the_serial_frames() {
        let s = long(0.0, &[]);
        for format in [PointFormat::Float, PointFormat::Integer { scale: 0.1 }] {
            let opts = WriteOptions {
                processor: Processor::Intel,
                format,
            };
            let bytes = encode(&s, &opts).unwrap();
            let block = u16::from_le_bytes([bytes[16], bytes[17]]) as usize;
            let mut serial = Vec::new();
            write_frames(&mut serial, &s, 0..s.frame_count(), &opts, None).unwrap();
            let start = (block - 1) * 512;
            assert_eq!(&bytes[start..start + serial.len()], &serial[..]);
            assert!(bytes[start + serial.len()..].iter().all(|&b| b == 0));
        }
    }

    #[test]
    fn the_first_frame_out_of_range_is_the_error_whatever_the_parts() {
        let opts = WriteOptions {
            processor: Processor::Intel,
            format: PointFormat::Integer { scale: 0.1 },
        };
        let e = encode(&long(1e9, &[2600, 2000, 2999]), &opts).unwrap_err();
        assert!(
            matches!(e, WriteError::OutOfRange { frame: 2000, .. }),
            "{e}"
        );
    }
}
