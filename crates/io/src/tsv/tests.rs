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
