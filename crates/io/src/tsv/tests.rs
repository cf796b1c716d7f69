//! Unit tests of the TSV reader and writer.

use super::*;
use crate::error::ParseErrorKind;
use handpose_markers::LengthUnit;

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
    // QTM numbers a take's frames from 1 (its Frame column starts there).
    assert_eq!(s.first_frame_in_file(), 1);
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

/// A file of `frames` rows of two markers, frames numbered from 7, CRLF line ends.
fn long_file(frames: usize, header: bool) -> String {
    let mut s = format!(
        "NO_OF_FRAMES\t{frames}\r\nNO_OF_MARKERS\t2\r\nFREQUENCY\t100\r\nMARKER_NAMES\ta\tb\t\r\n"
    );
    if header {
        s.push_str("Frame\tTime\ta X\ta Y\ta Z\tb X\tb Y\tb Z\t\r\n");
    }
    for k in 0..frames {
        let b = if k % 7 == 3 {
            "nan\tnan\tnan".to_string()
        } else {
            format!("{}.25\t-{}.5\t0.125", k % 13, k % 5)
        };
        s.push_str(&format!(
            "{}\t{:.5}\t{}.5\t2.0\t3.0\t{b}\t\r\n",
            k + 7,
            k as f64 / 100.0,
            k
        ));
    }
    s
}

/// What a parse gives, comparable: the sequence and the zero gaps, or the error's text.
fn outcome(r: Result<TsvFile, ParseError>) -> Result<(MarkerSequence, usize), String> {
    r.map(|f| (f.sequence, f.zero_gaps))
        .map_err(|e| e.to_string())
}

/// The text with line `line` (1-based) replaced by `by`.
fn with_line(text: &str, line: usize, by: &str) -> String {
    text.split('\n')
        .enumerate()
        .map(|(i, l)| {
            if i + 1 == line {
                by.to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// Files of 200 frames, good and with every kind of bad row early, in the middle and last.
fn row_cases() -> Vec<String> {
    let good = long_file(200, true);
    let bare: String = with_line(&long_file(200, true), 5, "\r");
    let mut cases = vec![good.clone(), bare, long_file(200, false)];
    // A gap-free file that says no nan: its 0 0 0 triples are gaps.
    cases.push(good.replace("nan", "0"));
    // Blank lines between rows and at the end.
    cases.push(with_line(&good, 40, "\r"));
    cases.push(format!("{good}\r\n\r\n"));
    // One bad row early, in the middle and last, of every kind the rows can have.
    for line in [6, 7, 50, 118, 205] {
        for bad in [
            "9999\t0.5\t1\t2\t3\t4\t5\t6", // a frame number out of turn
            "x\t0.5\t1\t2\t3\t4\t5\t6",    // not a frame number
            "60\t9.0\t1\t2\t3\t4\t5\t6",   // a time out of turn
            "60\t0.5\t1\t2\t3\t4\t5",      // a field short
            "60\t0.5\t1\t2\tabc\t4\t5\t6", // not a number
            "60\t0.5\t1\t2\t3\tnan\t5\t6", // a partial sample
        ] {
            cases.push(with_line(&good, line, bad));
        }
        // The first and a later row both wrong: the first one is the error.
        cases.push(with_line(
            &with_line(&good, line, "1\t2"),
            line + 60,
            "x\t0.5\t1\t2\t3\t4\t5\t6",
        ));
    }
    // NO_OF_FRAMES wrong (the message names the last row's line).
    cases.push(good.replacen("NO_OF_FRAMES\t200", "NO_OF_FRAMES\t201", 1));
    cases
}

#[test]
fn rows_read_in_chunks_are_the_rows_read_in_one_and_so_is_the_first_error() {
    for (i, text) in row_cases().iter().enumerate() {
        let serial = outcome(super::read::parse_file_in(text, None, |_| 1));
        for n in [2, 3, 4, 5, 8, 13, 64, 500] {
            let chunked = outcome(super::read::parse_file_in(text, None, |_| n));
            assert_eq!(chunked, serial, "case {i}, {n} chunks");
        }
    }
}

#[test]
fn rows_handed_over_as_read_are_the_file_and_so_is_the_first_error() {
    let mut cases = row_cases();
    // Header errors: before any row is counted.
    cases.push(String::new());
    cases.push(long_file(3, true).replace("FREQUENCY\t100\r\n", ""));
    cases.push(long_file(3, true).replace("a X", "c X"));
    cases.push(long_file(0, true));
    for (i, text) in cases.iter().enumerate() {
        let serial = outcome(super::read::parse_file_in(text, None, |_| 1));
        for every in [1, 7, 64, 1000] {
            let mut handed = Vec::new();
            let mut counted = None;
            let streamed = super::begin(text, None).and_then(|rows| {
                counted = Some(rows.frame_rows());
                rows.read(every, |s| handed.extend_from_slice(s))
            });
            let line = streamed.as_ref().err().map(|e| (e.line, e.kind.clone()));
            let streamed = outcome(streamed);
            assert_eq!(streamed, serial, "case {i}, every {every} lines");
            match (&streamed, line) {
                (Ok((seq, _)), _) => {
                    assert_eq!(handed, seq.samples(), "case {i}, every {every}");
                    assert_eq!(counted, Some(seq.frame_count()), "case {i}");
                }
                // NO_OF_FRAMES is checked after the last row.
                (Err(_), Some((_, ParseErrorKind::Inconsistent { .. }))) => {
                    assert_eq!(handed.len(), 2 * 200, "case {i}");
                }
                // Only rows before the bad line (the first row is line 6).
                (Err(_), Some((line, _))) => {
                    assert!(handed.len() % 2 == 0, "case {i}");
                    assert!(
                        handed.len() / 2 <= line.saturating_sub(6),
                        "case {i}, every {every}"
                    );
                }
                (Err(_), None) => unreachable!(),
            }
        }
    }
}

/// A QTM export without the `Frame` and `Time` columns ("Export time data for every frame"
/// off) read as first frame 0, where QTM numbers a take's frames from 1 and the same export
/// with the columns starts at `Frame` 1 (session 17): both read the same; an empty file has
/// no first frame (0).
#[test]
fn a_file_without_frame_numbers_starts_at_qtm_frame_1() {
    let without: String = SMALL
        .lines()
        .map(|l| {
            let f: Vec<&str> = l.split('\t').collect();
            if l.starts_with("Frame") || l.starts_with(|c: char| c.is_ascii_digit()) {
                format!("{}\r\n", f[2..].join("\t"))
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    assert!(!without.contains("0.01000"), "{without}");
    let s = parse(&without).unwrap();
    assert_eq!(s, parse(SMALL).unwrap());
    assert_eq!(s.first_frame_in_file(), 1);
    let empty = "FREQUENCY\t10\nMARKER_NAMES\ta\n";
    assert_eq!(parse(empty).unwrap().first_frame_in_file(), 0);
}
