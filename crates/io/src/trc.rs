//! OpenSim TRC marker files (`PathFileType 4`).
//!
//! ```text
//! PathFileType<TAB>4<TAB>(X/Y/Z)<TAB>walk.trc
//! DataRate<TAB>CameraRate<TAB>NumFrames<TAB>NumMarkers<TAB>Units<TAB>OrigDataRate<TAB>OrigDataStartFrame<TAB>OrigNumFrames
//! 100<TAB>100<TAB>2<TAB>2<TAB>mm<TAB>100<TAB>1<TAB>2
//! Frame#<TAB>Time<TAB>tip<TAB><TAB><TAB>base
//! <TAB><TAB>X1<TAB>Y1<TAB>Z1<TAB>X2<TAB>Y2<TAB>Z2
//!
//! 1<TAB>0<TAB>1.5<TAB>2<TAB>3<TAB><TAB><TAB>
//! 2<TAB>0.01<TAB>1.6<TAB>2<TAB>3<TAB>4<TAB>5<TAB>6
//! ```
//!
//! Reading: the second and third lines are matched by key; `DataRate` (else
//! `CameraRate`) and `NumMarkers` are required, `NumFrames` is checked against
//! the rows, `Units` (mm when absent) is converted to mm unless overridden,
//! the first row's `Frame#` (else `OrigDataStartFrame`: OpenSim writes 0 there
//! and numbers its rows from 1) becomes `first_frame_in_file`. Marker names are the non-empty fields of the fourth
//! line after `Frame#` and `Time`. `DataRate` must be from 0.01 Hz to 1 MHz;
//! `Frame#` numbers must follow each other one by one and `Time` must advance
//! by one period per row (to within half a period), so a skipped frame is an
//! error, not a silently shorter time base. Blank lines are skipped; an empty cell or
//! `NaN` is missing (x, y, z together). Rows must have every column (trailing
//! empty cells may be absent only by trailing tabs being present, i.e. the row
//! is not cut short).
//!
//! Writing produces the layout above the way OpenSim's own `TRCFileAdapter`
//! writes it: every data row ends with a tab, so a missing sample is three
//! empty fields between tabs wherever it is (OpenSim's reader drops one
//! trailing empty field and then wants `2 + 3 NumMarkers` fields in every
//! row); mm, full round-trip precision, frames numbered from the sequence's
//! first frame (at least 1).

use std::io::Write;

use handpose_markers::{LengthUnit, MarkerSequence, Sample};

use crate::error::{ParseError, ParseErrorKind, WriteError, quote};
use crate::text;

/// Parses TRC text into a marker sequence (mm).
pub fn parse(text: &str) -> Result<MarkerSequence, ParseError> {
    parse_with(text, None)
}

/// Parses TRC bytes (UTF-8, optional BOM) into a marker sequence (mm).
pub fn from_bytes(bytes: &[u8]) -> Result<MarkerSequence, ParseError> {
    parse(text::utf8(bytes)?)
}

fn next_line<'a>(
    it: &mut impl Iterator<Item = (usize, &'a str)>,
    last: &mut usize,
    expected: &'static str,
) -> Result<(usize, Vec<&'a str>), ParseError> {
    match it.next() {
        Some((ln, l)) => {
            *last = ln;
            let mut f: Vec<&str> = l.split('\t').map(str::trim).collect();
            text::trim_trailing_empty(&mut f);
            Ok((ln, f))
        }
        None => Err(ParseError::new(
            *last,
            ParseErrorKind::Unexpected {
                expected: expected.to_string(),
                found: "end of file".into(),
            },
        )),
    }
}

/// Parses TRC text; `units` overrides the file's `Units`.
pub fn parse_with(text: &str, units: Option<LengthUnit>) -> Result<MarkerSequence, ParseError> {
    if text.trim().is_empty() {
        return Err(ParseError::new(
            0,
            ParseErrorKind::Empty {
                expected: "a trc header starting with PathFileType",
            },
        ));
    }
    let mut it = text::lines(text);
    let mut last = 0;
    let (ln, l1) = next_line(&mut it, &mut last, "PathFileType")?;
    if l1.first().copied() != Some("PathFileType") {
        return Err(ParseError::new(
            ln,
            ParseErrorKind::Unexpected {
                expected: "PathFileType".into(),
                found: quote(l1.first().copied().unwrap_or("")),
            },
        ));
    }
    let h = read_header_values(&mut it, &mut last, units)?;
    let (names, nln) = read_names(&mut it, &mut last, h.num_markers)?;
    let (samples, rows, first_frame) = read_rows(it, text, &names, &h, &mut last)?;
    if let Some(claimed) = h.num_frames
        && claimed != rows
    {
        return Err(ParseError::new(
            h.line,
            ParseErrorKind::Inconsistent {
                key: "NumFrames".into(),
                claimed: claimed.to_string(),
                actual: format!("the file has {rows} frame rows (up to line {last})"),
            },
        ));
    }
    let mut seq = MarkerSequence::from_samples(names, h.rate, samples)
        .map_err(|e| ParseError::new(nln, ParseErrorKind::Sequence(e)))?;
    seq.set_first_frame_in_file(first_frame.unwrap_or(0));
    Ok(seq)
}

/// The header's key and value lines (`DataRate`, `NumMarkers`, ...).
struct HeaderValues {
    /// The value line.
    line: usize,
    rate: f64,
    num_markers: usize,
    num_frames: Option<usize>,
    orig_start: Option<u64>,
    /// Millimetres per file unit.
    scale: f64,
}

/// Reads the key line and the value line under it.
fn read_header_values<'a>(
    it: &mut impl Iterator<Item = (usize, &'a str)>,
    last: &mut usize,
    units: Option<LengthUnit>,
) -> Result<HeaderValues, ParseError> {
    let (_, keys) = next_line(it, last, "the DataRate... key line")?;
    let (vln, values) = next_line(it, last, "the header value line")?;
    let get = |k: &str| -> Option<(usize, &str)> {
        keys.iter()
            .position(|x| x.eq_ignore_ascii_case(k))
            .and_then(|i| values.get(i).map(|v| (i + 1, *v)))
    };
    let rate_field = get("DataRate")
        .or_else(|| get("CameraRate"))
        .ok_or(ParseError::new(vln, ParseErrorKind::MissingKey("DataRate")))?;
    let rate = text::number(rate_field.1, vln, rate_field.0)?;
    if !crate::plausible_rate(rate) {
        return Err(ParseError::new(
            vln,
            ParseErrorKind::Unexpected {
                expected: format!("a DataRate {}", &crate::RATE_RANGE_TEXT[7..]),
                found: quote(rate_field.1),
            },
        ));
    }
    let count = |k: &'static str| -> Result<Option<usize>, ParseError> {
        match get(k) {
            None => Ok(None),
            Some((col, v)) => v.parse::<usize>().map(Some).map_err(|_| {
                ParseError::new(
                    vln,
                    ParseErrorKind::Unexpected {
                        expected: format!("a whole number for {k} (column {col})"),
                        found: quote(v),
                    },
                )
            }),
        }
    };
    let num_markers = count("NumMarkers")?.ok_or(ParseError::new(
        vln,
        ParseErrorKind::MissingKey("NumMarkers"),
    ))?;
    let num_frames = count("NumFrames")?;
    let orig_start = get("OrigDataStartFrame").and_then(|(_, v)| v.parse::<u64>().ok());
    let scale = match (units, get("Units")) {
        (Some(u), _) => u.to_mm(),
        (None, None) => 1.0,
        (None, Some((_, u))) => LengthUnit::from_label(u)
            .ok_or_else(|| ParseError::new(vln, ParseErrorKind::UnknownUnit(quote(u))))?
            .to_mm(),
    };

    Ok(HeaderValues {
        line: vln,
        rate,
        num_markers,
        num_frames,
        orig_start,
        scale,
    })
}

/// The `Frame#  Time  <names>` line (as many names as `NumMarkers` says)
/// and the `X1 Y1 Z1` line under it.
fn read_names<'a>(
    it: &mut impl Iterator<Item = (usize, &'a str)>,
    last: &mut usize,
    num_markers: usize,
) -> Result<(Vec<String>, usize), ParseError> {
    let (nln, name_fields) = next_line(it, last, "the Frame# Time <names> line")?;
    if name_fields.len() < 2 {
        return Err(ParseError::new(
            nln,
            ParseErrorKind::Unexpected {
                expected: "Frame#<tab>Time<tab><marker names>".into(),
                found: quote(&name_fields.join(" ")),
            },
        ));
    }
    let names: Vec<String> = name_fields[2..]
        .iter()
        .filter(|s| !s.is_empty())
        .map(|s| s.to_string())
        .collect();
    if names.len() != num_markers {
        return Err(ParseError::new(
            nln,
            ParseErrorKind::Inconsistent {
                key: "NumMarkers".into(),
                claimed: num_markers.to_string(),
                actual: format!("the name line lists {}", names.len()),
            },
        ));
    }
    // X1 Y1 Z1 line.
    next_line(it, last, "the X1 Y1 Z1 line")?;
    Ok((names, nln))
}

/// Reads the frame rows: the samples, the row count and the first frame
/// number (the first row's `Frame#`, else `OrigDataStartFrame`).
fn read_rows<'a>(
    it: impl Iterator<Item = (usize, &'a str)>,
    text: &str,
    names: &[String],
    h: &HeaderValues,
    last: &mut usize,
) -> Result<(Vec<Sample>, usize, Option<u64>), ParseError> {
    let (rate, scale) = (h.rate, h.scale);
    let n = names.len();
    let width = 2 + 3 * n;
    let mut samples: Vec<Sample> =
        Vec::with_capacity(text::line_bound(text).min(text.len() / (width + 1)) * n);
    let mut rows = 0usize;
    let mut first_row_frame: Option<u64> = None;
    let mut first_time: Option<f64> = None;
    let mut fields: Vec<&str> = Vec::with_capacity(width + 2);
    for (ln, line) in it {
        if line.trim().is_empty() {
            continue;
        }
        *last = ln;
        fields.clear();
        fields.extend(line.split('\t'));
        // Trailing tabs beyond the last column are allowed; empty cells inside are missing.
        while fields.len() > width && fields.last().is_some_and(|f| f.trim().is_empty()) {
            fields.pop();
        }
        if fields.len() != width {
            return Err(ParseError::new(
                ln,
                ParseErrorKind::FieldCount {
                    expected: width,
                    found: fields.len(),
                },
            ));
        }
        // Frame numbers follow each other, times advance one period per row.
        let number = fields[0].trim().parse::<u64>().ok();
        match (number, first_row_frame) {
            (Some(n), None) if rows == 0 => first_row_frame = Some(n),
            (Some(n), Some(first)) => text::check_frame_number(n, first, rows, ln)?,
            _ => {}
        }
        text::check_time(fields[1], rows, rate, &mut first_time, ln, 2)?;
        for (i, name) in names.iter().enumerate() {
            let c = 2 + 3 * i;
            let s = text::triple(
                [fields[c], fields[c + 1], fields[c + 2]],
                ln,
                c + 1,
                true,
                false,
                scale,
                name,
            )?;
            samples.push(s);
        }
        rows += 1;
    }
    Ok((samples, rows, first_row_frame.or(h.orig_start)))
}

/// Writes a sequence as TRC; `file_name` goes into the first line as OpenSim expects.
pub fn write(w: &mut dyn Write, seq: &MarkerSequence, file_name: &str) -> Result<(), WriteError> {
    use std::fmt::Write as _;
    for name in seq.names() {
        crate::tsv::check_tab_name(name)?;
    }
    let n = seq.frame_count();
    let m = seq.marker_count();
    let rate = seq.rate_hz();
    let first = seq.first_frame_in_file().max(1);
    let mut buf = String::with_capacity(1 << 16);
    let fname: String = file_name
        .chars()
        .map(|c| {
            if c == '\t' || c == '\n' || c == '\r' {
                ' '
            } else {
                c
            }
        })
        .collect();
    let _ = writeln!(buf, "PathFileType\t4\t(X/Y/Z)\t{fname}");
    buf.push_str(
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n",
    );
    let _ = writeln!(buf, "{rate}\t{rate}\t{n}\t{m}\tmm\t{rate}\t{first}\t{n}");
    buf.push_str("Frame#\tTime");
    for name in seq.names() {
        let _ = write!(buf, "\t{name}\t\t");
    }
    buf.push('\n');
    buf.push('\t');
    for i in 1..=m {
        let _ = write!(buf, "\tX{i}\tY{i}\tZ{i}");
    }
    buf.push_str("\n\n");
    text::write_frame_rows(
        w,
        buf,
        seq,
        first,
        &text::RowStyle {
            time_decimals: None,
            missing: "\t\t\t",
            // Every row ends with a tab, as OpenSim's TRCFileAdapter writes
            // it: its tokenizer drops one trailing empty field, so without
            // the tab a row whose last marker is missing loses a column.
            eol: "\t\n",
        },
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: &str = "PathFileType\t4\t(X/Y/Z)\tsmall.trc\n\
        DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n\
        100\t100\t2\t2\tm\t100\t7\t2\n\
        Frame#\tTime\ttip\t\t\tbase\t\t\t\n\
        \t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\
        \n\
        7\t0\t0.0015\t0.002\t0.003\t\t\t\n\
        8\t0.01\t0.16139\t0.002\t0.003\t0.004\tNaN\t0.006\n";

    #[test]
    fn reads_small_file_in_metres() {
        let e = parse(SMALL).unwrap_err();
        assert!(
            matches!(e.kind, ParseErrorKind::PartialSample { .. }),
            "{e}"
        );
        let ok = SMALL.replace("NaN", "0.005");
        let s = parse(&ok).unwrap();
        assert_eq!(s.names(), ["tip", "base"]);
        assert_eq!(s.first_frame_in_file(), 7);
        assert_eq!(s.sample(0, 1), None);
        // Each value the millimetre decimal itself, written back as it reads.
        assert_eq!(s.sample(1, 0), Some([161.39, 2.0, 3.0]));
        assert_eq!(s.sample(1, 1), Some([4.0, 5.0, 6.0]));
        let mut out = Vec::new();
        write(&mut out, &s, "x.trc").unwrap();
        let text = String::from_utf8(out).unwrap();
        assert!(text.contains("\t161.39\t2\t3\t4\t5\t6"), "{text}");
        let cm = parse_with(&ok, Some(LengthUnit::Centimetre)).unwrap();
        assert!((cm.sample(1, 1).unwrap()[0] - 0.04).abs() < 1e-12);
    }

    #[test]
    fn round_trip_is_exact() {
        let ok = SMALL.replace("NaN", "0.005");
        let s = parse(&ok).unwrap();
        let mut out = Vec::new();
        write(&mut out, &s, "x.trc").unwrap();
        let back = from_bytes(&out).unwrap();
        assert_eq!(back, s);
    }

    /// OpenSim's `FileAdapter::tokenize` (Common/FileAdapter.cpp): split at
    /// every delimiter, keep empty fields, but drop the empty one after a
    /// final delimiter.
    fn opensim_tokenize(line: &str) -> Vec<&str> {
        let mut t: Vec<&str> = line.split(['\t', '\r']).collect();
        if t.last() == Some(&"") {
            t.pop();
        }
        t
    }

    #[test]
    fn opensim_reads_every_row_whole_even_when_the_last_marker_is_missing() {
        let mut s = MarkerSequence::new(vec!["a".into(), "b".into(), "c".into()], 100.0).unwrap();
        s.push_frame(&[Some([1.0; 3]), Some([2.0; 3]), Some([3.0; 3])])
            .unwrap();
        s.push_frame(&[Some([1.0; 3]), Some([2.0; 3]), None])
            .unwrap();
        s.push_frame(&[None, None, None]).unwrap();
        s.push_frame(&[None, Some([2.0; 3]), None]).unwrap();
        let mut out = Vec::new();
        write(&mut out, &s, "gaps.trc").unwrap();
        let text = String::from_utf8(out).unwrap();
        let rows: Vec<&str> = text.lines().skip(6).collect();
        assert_eq!(rows.len(), 4);
        for row in rows {
            assert_eq!(opensim_tokenize(row).len(), 2 + 3 * 3, "{row:?}");
        }
        assert_eq!(parse(&text).unwrap().samples(), s.samples());
    }

    #[test]
    fn errors() {
        let ok = SMALL.replace("NaN", "0.005");
        let e = parse(&ok.replace("\t0.006\n", "\n")).unwrap_err();
        assert_eq!(e.line, 8);
        assert!(matches!(e.kind, ParseErrorKind::FieldCount { .. }), "{e}");
        let e = parse(&ok.replace("\tm\t", "\tfurlong\t")).unwrap_err();
        assert!(matches!(e.kind, ParseErrorKind::UnknownUnit(_)), "{e}");
        let e = parse(&ok.replace("\t2\t2\tm", "\t3\t2\tm")).unwrap_err();
        assert!(matches!(e.kind, ParseErrorKind::Inconsistent { .. }), "{e}");
        let e = parse(&ok.replace("0.16139", "Infinity")).unwrap_err();
        assert!(matches!(e.kind, ParseErrorKind::NonFinite { .. }), "{e}");
        let e = parse("DataRate\n").unwrap_err();
        assert_eq!(e.line, 1);
        let e = parse(&ok[..60]).unwrap_err();
        assert!(e.line >= 2, "{e}");
    }
}
