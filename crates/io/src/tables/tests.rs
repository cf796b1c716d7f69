//! Unit tests of the result tables.

use super::*;
use crate::error::IoError;

#[test]
fn joints_round_trip_exact_and_header() {
    let t = JointTable {
        names: vec!["wrist_x".into(), "index_mcp_flex".into()],
        rate_hz: 30.0,
        rows: vec![
            vec![1.0 / 3.0, -0.0],
            vec![f64::NAN, 1e-300],
            vec![12.5, 90.0],
        ],
    };
    let mut out = Vec::new();
    t.write(&mut out).unwrap();
    let text = String::from_utf8(out.clone()).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("frame,time_s,wrist_x,index_mcp_flex"));
    // Floats as floats (issue #9): pandas types a column of `0` as integers.
    assert_eq!(lines.next(), Some("0,0.0,0.3333333333333333,-0.0"));
    assert!(lines.next().unwrap().starts_with("1,0.03333333333333333,,"));
    let back = JointTable::parse(&out).unwrap();
    assert_eq!(back.names, t.names);
    assert_eq!(back.rate_hz, 30.0);
    for (a, b) in back.rows.iter().flatten().zip(t.rows.iter().flatten()) {
        assert!(a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()));
    }
}

#[test]
fn joints_refuse_bad_tables() {
    let mut t = JointTable {
        names: vec!["a".into()],
        rate_hz: 100.0,
        rows: vec![vec![1.0, 2.0]],
    };
    assert!(matches!(
        t.validate(),
        Err(WriteError::RowWidth { row: 0, .. })
    ));
    t.rows = vec![vec![f64::INFINITY]];
    assert!(matches!(t.validate(), Err(WriteError::NonFinite { .. })));
    t.rows = vec![vec![1.0]];
    t.rate_hz = 0.0;
    assert!(matches!(t.validate(), Err(WriteError::BadRate(_))));
}

#[test]
fn markers_round_trip() {
    let t = MarkerTable {
        names: vec!["thumb_tip".into(), "index_tip".into()],
        rate_hz: 100.0,
        frames: vec![
            vec![
                MarkerEstimate::Observed([1.0, 2.0, 3.0]),
                MarkerEstimate::Missing,
            ],
            vec![
                MarkerEstimate::Predicted([1.5, 2.0, 3.25]),
                MarkerEstimate::Observed([0.1, 0.2, 0.3]),
            ],
        ],
    };
    let mut out = Vec::new();
    t.write(&mut out).unwrap();
    let text = String::from_utf8(out.clone()).unwrap();
    assert!(text.starts_with("frame,time_s,marker,x_mm,y_mm,z_mm,status\n"));
    assert!(text.contains("\n0,0,index_tip,,,,missing\n"), "{text}");
    assert!(
        text.contains("\n1,0.01,thumb_tip,1.5,2,3.25,predicted\n"),
        "{text}"
    );
    assert_eq!(MarkerTable::parse(&out).unwrap(), t);
}

#[test]
fn markers_parse_errors() {
    let h = "frame,time_s,marker,x_mm,y_mm,z_mm,status\n";
    let cases = [
        (format!("{h}0,0,a,1,2,3,seen\n"), 2),
        (format!("{h}0,0,a,,,,observed\n"), 2),
        (format!("{h}0,0,a,1,2,3,missing\n"), 2),
        (
            format!("{h}0,0,a,1,2,3,observed\n1,0.01,b,1,2,3,observed\n"),
            3,
        ),
        (
            format!("{h}0,0,a,1,2,3,observed\n0,0,b,1,2,3,observed\n1,0.01,a,1,2,3,observed\n"),
            4,
        ),
    ];
    for (text, line) in cases {
        let e = MarkerTable::parse(text.as_bytes()).unwrap_err();
        assert_eq!(e.line, line, "{text}: {e}");
    }
}

#[test]
fn write_file_is_atomic_on_bad_table() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("joints.csv");
    let t = JointTable {
        names: vec!["a".into()],
        rate_hz: 100.0,
        rows: vec![vec![f64::NEG_INFINITY]],
    };
    assert!(matches!(t.write_file(&p), Err(IoError::Write { .. })));
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}
