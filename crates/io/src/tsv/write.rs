//! The TSV writer.

use std::io::Write;

use handpose_markers::MarkerSequence;

use super::{DERIVED_KEYS, TsvHeader};
use crate::error::{WriteError, quote};
use crate::text;

/// Checks a marker name for the tab-separated formats.
pub(crate) fn check_tab_name(name: &str) -> Result<(), WriteError> {
    if name.contains(['\t', '\n', '\r']) {
        return Err(WriteError::BadName {
            name: quote(name),
            reason: "tab-separated files cannot hold tabs or line breaks in names",
        });
    }
    Ok(())
}

/// Writes a sequence in the QTM TSV dialect described in the module docs.
pub fn write(w: &mut dyn Write, seq: &MarkerSequence) -> Result<(), WriteError> {
    write_with_header(w, seq, None)
}

/// Writes a sequence with the header of the file it was read from: every
/// entry in its order and with its values, except those derived from the
/// data (`NO_OF_FRAMES`, `NO_OF_MARKERS`, `FREQUENCY`, `MARKER_NAMES`,
/// `TRAJECTORY_TYPES`). `TRAJECTORY_TYPES` keeps each marker's type from the
/// header (by name) and is `Mixed` for a marker with a computed sample.
/// Without a header, the 11 lines of a QTM export with neutral values.
pub fn write_with_header(
    w: &mut dyn Write,
    seq: &MarkerSequence,
    header: Option<&[(String, Vec<String>)]>,
) -> Result<(), WriteError> {
    let buf = head(
        seq.names(),
        seq.frame_count(),
        seq.rate_hz(),
        header,
        &|i| seq.computed_count(i) > 0,
    )?;
    let first = seq.first_frame_in_file().max(1);
    text::write_frame_rows(w, buf, seq, first, &row_style(seq.rate_hz()))?;
    Ok(())
}

/// The text of [`write_with_header`] before the first frame row: the header lines and the
/// column header of a sequence of the markers `names`, `frames` frames at `rate_hz`, whose
/// marker `i` has a computed sample when `computed(i)`.
pub fn head(
    names: &[String],
    frames: usize,
    rate_hz: f64,
    header: Option<&[(String, Vec<String>)]>,
    computed: &dyn Fn(usize) -> bool,
) -> Result<String, WriteError> {
    for name in names {
        check_tab_name(name)?;
    }
    let default_header = default_header();
    let header = header.unwrap_or(&default_header);
    let mut buf = String::with_capacity(1 << 16);
    let data = HeadData {
        names,
        frames,
        rate_hz,
        computed,
    };
    header_lines(&mut buf, &data, header)?;
    buf.push_str("Frame\tTime");
    for name in names {
        for axis in ["X", "Y", "Z"] {
            buf.push('\t');
            buf.push_str(name);
            buf.push(' ');
            buf.push_str(axis);
        }
    }
    buf.push_str("\t\r\n");
    Ok(buf)
}

/// The frame rows of [`write_with_header`] of the frames `frames` of a sequence at
/// `rate_hz`, the first of them the sequence's frame `index` and the file's frame `number`
/// (the sequence's [`MarkerSequence::first_frame_in_file`], at least 1, plus `index`),
/// appended to `buf`: a file's rows rendered part after part are its rows rendered whole.
pub fn push_rows<'s>(
    buf: &mut String,
    index: usize,
    number: u64,
    rate_hz: f64,
    frames: impl IntoIterator<Item = &'s [handpose_markers::Sample]>,
) {
    let style = row_style(rate_hz);
    for (f, frame) in frames.into_iter().enumerate() {
        // (MarkerSequence::time_s.)
        let time = (index + f) as f64 / rate_hz;
        text::push_frame_row(buf, number + f as u64, time, frame, &style);
    }
}

/// How a TSV file at `rate_hz` writes its rows.
fn row_style(rate_hz: f64) -> text::RowStyle {
    text::RowStyle {
        // QTM's 5 decimals, more when a period is shorter than 20 us (so
        // the times read back within the reader's half-period check).
        time_decimals: Some(5.max(rate_hz.log10().ceil().max(0.0) as usize + 2)),
        missing: "\tnan\tnan\tnan",
        eol: "\r\n",
    }
}

/// What [`header_lines`] derives its entries from (those of a sequence).
struct HeadData<'a> {
    names: &'a [String],
    frames: usize,
    rate_hz: f64,
    computed: &'a dyn Fn(usize) -> bool,
}

/// The 11 header lines of a QTM export, with neutral values (the derived
/// ones are filled in by [`header_lines`]).
fn default_header() -> TsvHeader {
    [
        ("NO_OF_FRAMES", vec![]),
        ("NO_OF_CAMERAS", vec!["0"]),
        ("NO_OF_MARKERS", vec![]),
        ("FREQUENCY", vec![]),
        ("NO_OF_ANALOG", vec!["0"]),
        ("ANALOG_FREQUENCY", vec!["0"]),
        ("DESCRIPTION", vec!["--"]),
        ("TIME_STAMP", vec!["1970-01-01, 00:00:00.000", "0.00000000"]),
        ("DATA_INCLUDED", vec!["3D"]),
        ("MARKER_NAMES", vec![]),
        ("TRAJECTORY_TYPES", vec![]),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v.into_iter().map(String::from).collect()))
    .collect()
}

/// Writes the header entries (the derived ones from the sequence), then the
/// derived entries the header lacks.
fn header_lines(
    buf: &mut String,
    seq: &HeadData,
    header: &[(String, Vec<String>)],
) -> Result<(), WriteError> {
    let n = seq.frames;
    let m = seq.names.len();
    let old_types: std::collections::HashMap<&str, &str> = header
        .iter()
        .find(|(k, _)| k == "MARKER_NAMES")
        .zip(header.iter().find(|(k, _)| k == "TRAJECTORY_TYPES"))
        .map(|((_, names), (_, types))| {
            names
                .iter()
                .map(String::as_str)
                .zip(types.iter().map(String::as_str))
                .collect()
        })
        .unwrap_or_default();
    let derived = |key: &str| -> Vec<String> {
        match key {
            "NO_OF_FRAMES" => vec![n.to_string()],
            "NO_OF_MARKERS" => vec![m.to_string()],
            "FREQUENCY" => vec![format!("{}", seq.rate_hz)],
            "MARKER_NAMES" => seq.names.to_vec(),
            _ => (0..m)
                .map(|i| {
                    if (seq.computed)(i) {
                        "Mixed".to_string()
                    } else {
                        old_types
                            .get(seq.names[i].as_str())
                            .map_or("Measured", |t| t)
                            .to_string()
                    }
                })
                .collect(),
        }
    };
    let line = |buf: &mut String, key: &str, values: &[String]| {
        buf.push_str(key);
        for v in values {
            buf.push('\t');
            buf.push_str(v);
        }
        buf.push_str("\r\n");
    };
    for (key, values) in header {
        if key.contains(['\t', '\n', '\r']) || values.iter().any(|v| v.contains(['\t', '\n', '\r']))
        {
            return Err(WriteError::BadName {
                name: quote(key),
                reason: "tsv header entries cannot hold tabs or line breaks",
            });
        }
        if DERIVED_KEYS.contains(&key.as_str()) {
            line(buf, key, &derived(key));
        } else {
            line(buf, key, values);
        }
    }
    // Derived entries the given header lacked (MARKER_NAMES and FREQUENCY
    // are always there in a header read from a file).
    for key in DERIVED_KEYS {
        if !header.iter().any(|(k, _)| k == key) {
            line(buf, key, &derived(key));
        }
    }
    Ok(())
}
