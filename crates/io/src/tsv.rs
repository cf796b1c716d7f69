//! Qualisys QTM TSV export (3-D marker data).
//!
//! The dialect of QTM's "TSV export" of labelled trajectories:
//!
//! ```text
//! NO_OF_FRAMES<TAB>6000
//! NO_OF_CAMERAS<TAB>7
//! NO_OF_MARKERS<TAB>21
//! FREQUENCY<TAB>100
//! NO_OF_ANALOG<TAB>0
//! ANALOG_FREQUENCY<TAB>0
//! DESCRIPTION<TAB>--
//! TIME_STAMP<TAB>2021-08-26, 15:19:24.317<TAB>1483034.68525310
//! DATA_INCLUDED<TAB>3D
//! MARKER_NAMES<TAB>hand_top<TAB>hand_left ...
//! TRAJECTORY_TYPES<TAB>Measured<TAB>Mixed ...
//! Frame<TAB>Time<TAB>hand_top X<TAB>hand_top Y<TAB>hand_top Z ...<TAB>
//! 1<TAB>0.00000<TAB>110.406<TAB>135.075<TAB>460.584 ...
//! ```
//!
//! Reading: header lines are `KEY<TAB>value...` with an upper-case key, in any
//! order and number; `MARKER_NAMES` and `FREQUENCY` are required,
//! `NO_OF_MARKERS` and `NO_OF_FRAMES` are checked when present. The column
//! header line is optional (without it, rows of `3 n` fields are coordinates
//! only and rows of `3 n + 2` fields start with frame and time). Trailing
//! tabs and CRLF line ends are accepted everywhere. A missing sample is `nan`
//! for x, y and z together. Older QTM exports wrote a gap as `0 0 0`: a file
//! whose data rows hold no `nan` at all is read that way (an exact `0 0 0`
//! triple is missing, and [`TsvFile::zero_gaps`] counts them so that the caller
//! can say so); in a file that writes its gaps as `nan`, `0 0 0` is a sample
//! at the origin. Coordinates are millimetres unless an override says otherwise.
//! The `Frame` column of the first row becomes the sequence's
//! `first_frame_in_file`; later frame numbers must follow it one by one, and
//! the `Time` column must advance by one frame period per row (to within
//! half a period): a skipped frame is an error, not a shorter take.
//! `FREQUENCY` must be from 0.01 Hz to 1 MHz. [`parse_file`] keeps every
//! header entry ([`TsvHeader`]) so that [`write_with_header`] writes them
//! back.
//!
//! Writing produces the same 11 header lines (`TRAJECTORY_TYPES` `Mixed` for a
//! marker with any computed sample, `Measured` otherwise), the column header
//! and CRLF line ends; coordinates are written in Rust's shortest round-trip form (lossless),
//! missing samples as `nan nan nan`, frames numbered from the sequence's first
//! frame (at least 1, as QTM counts).

use std::io::Write;

use handpose_markers::{LengthUnit, MarkerSequence, Sample};

use crate::error::{ParseError, ParseErrorKind, quote};
use crate::text;

/// The header of a TSV file: every `KEY<TAB>values...` entry in file order
/// (trailing empty fields dropped; a key such as `EVENT` may repeat).
pub type TsvHeader = Vec<(String, Vec<String>)>;

/// The header keys the writer derives from the sequence itself.
const DERIVED_KEYS: [&str; 5] = [
    "NO_OF_FRAMES",
    "NO_OF_MARKERS",
    "FREQUENCY",
    "MARKER_NAMES",
    "TRAJECTORY_TYPES",
];

/// The entries of a header that another format cannot hold, one line
/// (`TSV header fields not written: TIME_STAMP, NO_OF_CAMERAS, ...`), or
/// nothing when all are derived from the data.
pub fn header_dropped(header: &[(String, Vec<String>)]) -> Option<String> {
    let mut keys: Vec<&str> = Vec::new();
    for (k, _) in header {
        if !DERIVED_KEYS.contains(&k.as_str()) && !keys.contains(&k.as_str()) {
            keys.push(k);
        }
    }
    let mixed = header
        .iter()
        .any(|(k, v)| k == "TRAJECTORY_TYPES" && v.iter().any(|t| t != "Measured"));
    if mixed {
        keys.push("TRAJECTORY_TYPES (gap-filled markers)");
    }
    (!keys.is_empty()).then(|| format!("TSV header fields not written: {}", keys.join(", ")))
}

/// A parsed TSV file: its header entries and its marker data.
#[derive(Debug, Clone, PartialEq)]
pub struct TsvFile {
    /// Header entries in file order: key and its values (trailing empty fields dropped).
    pub header: TsvHeader,
    /// The marker data in mm.
    pub sequence: MarkerSequence,
    /// Samples read as gaps because they were exactly `0 0 0` in a file that writes no
    /// gap as `nan` (older QTM exports' gap code).
    pub zero_gaps: usize,
}

impl TsvFile {
    /// The values of a header key, if present.
    pub fn header_values(&self, key: &str) -> Option<&[String]> {
        self.header
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.as_slice())
    }
}

/// Parses TSV text into a marker sequence (mm).
pub fn parse(text: &str) -> Result<MarkerSequence, ParseError> {
    parse_file(text, None).map(|f| f.sequence)
}

/// Parses TSV bytes (UTF-8, optional BOM) into a marker sequence (mm).
pub fn from_bytes(bytes: &[u8]) -> Result<MarkerSequence, ParseError> {
    parse(text::utf8(bytes)?)
}

fn is_header_key(s: &str) -> bool {
    let mut chars = s.chars();
    chars.next().is_some_and(|c| c.is_ascii_uppercase())
        && chars.all(|c| c.is_ascii_uppercase() || c.is_ascii_digit() || c == '_')
}

fn positive_count(values: &[String], key: &str, line: usize) -> Result<usize, ParseError> {
    let v = values.first().map(String::as_str).unwrap_or("");
    v.trim().parse::<usize>().map_err(|_| {
        ParseError::new(
            line,
            ParseErrorKind::Unexpected {
                expected: format!("a whole number after {key}"),
                found: quote(v),
            },
        )
    })
}

/// Parses TSV text with its header; `units` overrides the unit of the
/// coordinates (QTM writes mm and does not say).
pub fn parse_file(text: &str, units: Option<LengthUnit>) -> Result<TsvFile, ParseError> {
    let scale = units.map_or(1.0, LengthUnit::to_mm);
    let mut lines = text::lines(text).peekable();
    let mut header: Vec<(String, Vec<String>)> = Vec::new();
    let mut names: Option<(Vec<String>, usize)> = None;
    let mut rate: Option<f64> = None;
    let mut frames_claimed: Option<(usize, usize)> = None;
    let mut markers_claimed: Option<(usize, usize)> = None;
    let mut last_line = 0;

    // Header lines.
    while let Some(&(ln, line)) = lines.peek() {
        let mut fields: Vec<&str> = line.split('\t').collect();
        text::trim_trailing_empty(&mut fields);
        let key: &str = fields.first().map_or("", |k| k.trim());
        if !is_header_key(key) {
            if fields.is_empty() && header.is_empty() {
                // Leading blank lines.
                lines.next();
                last_line = ln;
                continue;
            }
            break;
        }
        lines.next();
        last_line = ln;
        let values: Vec<String> = fields[1..].iter().map(|s| s.trim().to_string()).collect();
        match key {
            "MARKER_NAMES" => names = Some((values.clone(), ln)),
            "FREQUENCY" => {
                let v = values.first().map(String::as_str).unwrap_or("");
                let r = text::number(v, ln, 2)?;
                if !crate::plausible_rate(r) {
                    return Err(ParseError::new(
                        ln,
                        ParseErrorKind::Unexpected {
                            expected: format!("a FREQUENCY {}", &crate::RATE_RANGE_TEXT[7..]),
                            found: quote(v),
                        },
                    ));
                }
                rate = Some(r);
            }
            "NO_OF_FRAMES" => frames_claimed = Some((positive_count(&values, key, ln)?, ln)),
            "NO_OF_MARKERS" => markers_claimed = Some((positive_count(&values, key, ln)?, ln)),
            _ => {}
        }
        header.push((key.to_string(), values));
    }
    if header.is_empty() {
        let found = lines.peek().map_or("", |&(_, l)| l);
        if text.trim().is_empty() {
            return Err(ParseError::new(
                0,
                ParseErrorKind::Empty {
                    expected: "a qualisys tsv header",
                },
            ));
        }
        return Err(ParseError::new(
            1,
            ParseErrorKind::Unexpected {
                expected: "a qualisys tsv header line such as NO_OF_FRAMES<tab>n".into(),
                found: quote(found),
            },
        ));
    }
    let (names, names_line) = names.ok_or(ParseError::new(
        last_line,
        ParseErrorKind::MissingKey("MARKER_NAMES"),
    ))?;
    let rate = rate.ok_or(ParseError::new(
        last_line,
        ParseErrorKind::MissingKey("FREQUENCY"),
    ))?;
    if let Some((n, ln)) = markers_claimed
        && n != names.len()
    {
        return Err(ParseError::new(
            ln,
            ParseErrorKind::Inconsistent {
                key: "NO_OF_MARKERS".into(),
                claimed: n.to_string(),
                actual: format!("MARKER_NAMES lists {}", names.len()),
            },
        ));
    }
    let n = names.len();
    let width = 3 * n;

    // Optional column header.
    let mut lead: Option<usize> = None;
    let mut frame_col: Option<usize> = None;
    let mut time_col: Option<usize> = None;
    let mut first_time: Option<f64> = None;
    if let Some(&(ln, line)) = lines.peek() {
        let mut fields: Vec<&str> = line.split('\t').collect();
        text::trim_trailing_empty(&mut fields);
        let looks_like_header = fields
            .first()
            .is_some_and(|f| f.trim().parse::<f64>().is_err());
        if looks_like_header {
            lines.next();
            if fields.len() < width {
                return Err(ParseError::new(
                    ln,
                    ParseErrorKind::FieldCount {
                        expected: width + 2,
                        found: fields.len(),
                    },
                ));
            }
            let l = fields.len() - width;
            for (i, name) in names.iter().enumerate() {
                for (k, axis) in ["X", "Y", "Z"].iter().enumerate() {
                    let got = fields[l + 3 * i + k].trim();
                    let want_ok = got
                        .strip_suffix(axis)
                        .is_some_and(|p| p.strip_suffix(' ') == Some(name.as_str()));
                    if !want_ok {
                        return Err(ParseError::new(
                            ln,
                            ParseErrorKind::Unexpected {
                                expected: format!("column \"{name} {axis}\""),
                                found: quote(got),
                            },
                        ));
                    }
                }
            }
            frame_col = fields[..l].iter().position(|f| f.trim() == "Frame");
            time_col = fields[..l].iter().position(|f| f.trim() == "Time");
            lead = Some(l);
        }
    }

    // Older exports' gap code (`0 0 0`) only where the data rows never say `nan`.
    let zero_is_missing = !lines.clone().any(|(_, line)| {
        line.split('\t')
            .any(|f| f.trim().eq_ignore_ascii_case("nan"))
    });
    let mut zero_gaps = 0usize;
    let mut samples: Vec<Sample> =
        Vec::with_capacity(text::line_bound(text).min(text.len() / (2 * width + 1).max(1) + 1) * n);
    let mut rows = 0usize;
    let mut first_frame = 0u64;
    let mut fields: Vec<&str> = Vec::with_capacity(width + 3);
    for (ln, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        fields.clear();
        fields.extend(line.split('\t'));
        text::trim_trailing_empty(&mut fields);
        let l = match lead {
            Some(l) => l,
            None => {
                let l = fields.len().saturating_sub(width);
                if fields.len() < width || l > 2 {
                    return Err(ParseError::new(
                        ln,
                        ParseErrorKind::FieldCount {
                            expected: width + 2,
                            found: fields.len(),
                        },
                    ));
                }
                if l == 2 {
                    frame_col = Some(0);
                    time_col = Some(1);
                }
                lead = Some(l);
                l
            }
        };
        if fields.len() != l + width {
            return Err(ParseError::new(
                ln,
                ParseErrorKind::FieldCount {
                    expected: l + width,
                    found: fields.len(),
                },
            ));
        }
        if let Some(c) = frame_col {
            let f = fields[c].trim();
            let number = f.parse::<u64>().map_err(|_| {
                ParseError::new(
                    ln,
                    ParseErrorKind::Unexpected {
                        expected: "a frame number".into(),
                        found: quote(f),
                    },
                )
            })?;
            if rows == 0 {
                first_frame = number;
            } else {
                text::check_frame_number(number, first_frame, rows, ln)?;
            }
            // The Time column (when there is one) follows the frame numbers.
            if let Some(t) = time_col {
                text::check_time(fields[t], rows, rate, &mut first_time, ln, t + 1)?;
            }
        }
        for (i, name) in names.iter().enumerate() {
            let c = l + 3 * i;
            let s = text::triple(
                [fields[c], fields[c + 1], fields[c + 2]],
                ln,
                c + 1,
                false,
                zero_is_missing,
                scale,
                name,
            )?;
            if zero_is_missing && s.is_none() {
                zero_gaps += 1;
            }
            samples.push(s);
        }
        rows += 1;
        last_line = ln;
    }
    if let Some((claimed, ln)) = frames_claimed
        && claimed != rows
    {
        return Err(ParseError::new(
            ln,
            ParseErrorKind::Inconsistent {
                key: "NO_OF_FRAMES".into(),
                claimed: claimed.to_string(),
                actual: format!("the file has {rows} frame rows (up to line {last_line})"),
            },
        ));
    }
    let mut sequence = MarkerSequence::from_samples(names, rate, samples)
        .map_err(|e| ParseError::new(names_line, ParseErrorKind::Sequence(e)))?;
    sequence.set_first_frame_in_file(first_frame);
    Ok(TsvFile {
        header,
        sequence,
        zero_gaps,
    })
}

/// Checks a marker name for the tab-separated formats.
pub(crate) fn check_tab_name(name: &str) -> Result<(), crate::error::WriteError> {
    if name.contains(['\t', '\n', '\r']) {
        return Err(crate::error::WriteError::BadName {
            name: quote(name),
            reason: "tab-separated files cannot hold tabs or line breaks in names",
        });
    }
    Ok(())
}

/// Writes a sequence in the QTM TSV dialect described in the module docs.
pub fn write(w: &mut dyn Write, seq: &MarkerSequence) -> Result<(), crate::error::WriteError> {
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
) -> Result<(), crate::error::WriteError> {
    for name in seq.names() {
        check_tab_name(name)?;
    }
    let n = seq.frame_count();
    let m = seq.marker_count();
    let default_header: TsvHeader = [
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
    .collect();
    let header = header.unwrap_or(&default_header);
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
            "FREQUENCY" => vec![format!("{}", seq.rate_hz())],
            "MARKER_NAMES" => seq.names().to_vec(),
            _ => (0..m)
                .map(|i| {
                    if seq.computed_count(i) > 0 {
                        "Mixed".to_string()
                    } else {
                        old_types
                            .get(seq.names()[i].as_str())
                            .map_or("Measured", |t| t)
                            .to_string()
                    }
                })
                .collect(),
        }
    };
    let mut buf = String::with_capacity(1 << 16);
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
            return Err(crate::error::WriteError::BadName {
                name: quote(key),
                reason: "tsv header entries cannot hold tabs or line breaks",
            });
        }
        if DERIVED_KEYS.contains(&key.as_str()) {
            line(&mut buf, key, &derived(key));
        } else {
            line(&mut buf, key, values);
        }
    }
    // Derived entries the given header lacked (MARKER_NAMES and FREQUENCY
    // are always there in a header read from a file).
    for key in DERIVED_KEYS {
        if !header.iter().any(|(k, _)| k == key) {
            line(&mut buf, key, &derived(key));
        }
    }
    buf.push_str("Frame\tTime");
    for name in seq.names() {
        for axis in ["X", "Y", "Z"] {
            buf.push('\t');
            buf.push_str(name);
            buf.push(' ');
            buf.push_str(axis);
        }
    }
    buf.push_str("\t\r\n");
    let first = seq.first_frame_in_file().max(1);
    text::write_frame_rows(
        w,
        buf,
        seq,
        first,
        &text::RowStyle {
            // QTM's 5 decimals, more when a period is shorter than 20 us (so
            // the times read back within the reader's half-period check).
            time_decimals: Some(5.max(seq.rate_hz().log10().ceil().max(0.0) as usize + 2)),
            missing: "\tnan\tnan\tnan",
            eol: "\r\n",
        },
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const SMALL: &str = "NO_OF_FRAMES\t3\r\nNO_OF_MARKERS\t2\r\nFREQUENCY\t100\r\n\
        MARKER_NAMES\ta\tb\t\r\n\
        Frame\tTime\ta X\ta Y\ta Z\tb X\tb Y\tb Z\t\r\n\
        1\t0.00000\t1.0\t2.0\t3.0\tnan\tnan\tnan\r\n\
        2\t0.01000\t1.5\t2.0\t3.0\t0.000\t0.000\t0.000\r\n\
        3\t0.02000\t1.5\t2.5\t3.0\t4\t5\t6\r\n";

    #[test]
    fn reads_small_file() {
        let s = parse(SMALL).unwrap();
        assert_eq!(s.names(), ["a", "b"]);
        assert_eq!(s.rate_hz(), 100.0);
        assert_eq!(s.frame_count(), 3);
        assert_eq!(s.first_frame_in_file(), 1);
        assert_eq!(s.sample(0, 0), Some([1.0, 2.0, 3.0]));
        assert_eq!(s.sample(0, 1), None);
        // The file writes its gaps as nan, so 0 0 0 is a sample at the origin (issue #14).
        assert_eq!(s.sample(1, 1), Some([0.0; 3]));
        assert_eq!(s.sample(2, 1), Some([4.0, 5.0, 6.0]));
    }

    #[test]
    fn zero_triples_are_gaps_only_in_files_that_never_say_nan() {
        let legacy = SMALL.replace("nan", "0.000");
        let f = parse_file(&legacy, None).unwrap();
        assert_eq!(f.sequence.sample(0, 1), None);
        assert_eq!(f.sequence.sample(1, 1), None);
        assert_eq!(f.zero_gaps, 2, "counted so that the reader can say so");
        let modern = parse_file(SMALL, None).unwrap();
        assert_eq!(modern.zero_gaps, 0);
    }

    #[test]
    fn reads_without_column_header() {
        let no_header: String = SMALL
            .lines()
            .filter(|l| !l.starts_with("Frame"))
            .map(|l| format!("{l}\n"))
            .collect();
        assert_eq!(parse(&no_header).unwrap(), parse(SMALL).unwrap());
        // Coordinates only.
        let bare = "FREQUENCY\t10\nMARKER_NAMES\ta\n1\t2\t3\n4\t5\t6\n";
        let s = parse(bare).unwrap();
        assert_eq!(s.frame_count(), 2);
        assert_eq!(s.first_frame_in_file(), 0);
        assert_eq!(s.sample(1, 0), Some([4.0, 5.0, 6.0]));
    }

    #[test]
    fn units_override_scales() {
        let f = parse_file(SMALL, Some(LengthUnit::Metre)).unwrap();
        assert_eq!(f.sequence.sample(0, 0), Some([1000.0, 2000.0, 3000.0]));
        assert_eq!(
            f.header_values("NO_OF_FRAMES"),
            Some(&["3".to_string()][..])
        );
    }

    #[test]
    fn write_then_read_is_exact() {
        let s = parse(SMALL).unwrap();
        let mut out = Vec::new();
        write(&mut out, &s).unwrap();
        let text = String::from_utf8(out).unwrap();
        assert_eq!(text.lines().count(), 12 + 3);
        assert!(text.starts_with("NO_OF_FRAMES\t3\r\n"));
        let back = parse(&text).unwrap();
        assert_eq!(back, s);
    }

    #[test]
    fn frames_and_times_are_checked_and_high_rates_round_trip() {
        let e = parse(&SMALL.replace("3\t0.02000", "4\t0.03000")).unwrap_err();
        assert_eq!(e.line, 8);
        assert!(e.to_string().contains("expected frame number 3"), "{e}");
        let e = parse(&SMALL.replace("3\t0.02000", "3\t0.05000")).unwrap_err();
        assert!(e.to_string().contains("expected time 0.02"), "{e}");
        for rate in [0.01, 1000.0, 250_000.0, 1e6] {
            let mut s = MarkerSequence::new(vec!["a".into()], rate).unwrap();
            for f in 0..30 {
                s.push_frame(&[Some([f as f64, 1.0, 2.0])]).unwrap();
            }
            let mut out = Vec::new();
            write(&mut out, &s).unwrap();
            assert_eq!(
                from_bytes(&out).unwrap().samples(),
                s.samples(),
                "{rate} Hz"
            );
        }
    }

    #[test]
    fn errors_say_line_and_what() {
        let bad = SMALL.replace("2.5", "2.x5");
        let e = parse(&bad).unwrap_err();
        assert_eq!(e.line, 8);
        assert!(
            matches!(e.kind, ParseErrorKind::BadNumber { column: 4, .. }),
            "{e}"
        );
        let e = parse(&SMALL.replace("NO_OF_FRAMES\t3", "NO_OF_FRAMES\t4")).unwrap_err();
        assert!(matches!(e.kind, ParseErrorKind::Inconsistent { .. }), "{e}");
        let e = parse(&SMALL.replace("1.0\t2.0", "inf\t2.0")).unwrap_err();
        assert!(matches!(e.kind, ParseErrorKind::NonFinite { .. }), "{e}");
        let e = parse(&SMALL.replace("1.0\t2.0", "nan\t2.0")).unwrap_err();
        assert!(
            matches!(e.kind, ParseErrorKind::PartialSample { .. }),
            "{e}"
        );
        let e = parse("").unwrap_err();
        assert!(matches!(e.kind, ParseErrorKind::Empty { .. }), "{e}");
        let e = parse(&SMALL.replace("b X", "c X")).unwrap_err();
        assert_eq!(e.line, 5);
        let e = parse(&SMALL.replace("\t4\t5\t6\r\n", "\t4\t5\r\n")).unwrap_err();
        assert!(matches!(e.kind, ParseErrorKind::FieldCount { .. }), "{e}");
    }
}
