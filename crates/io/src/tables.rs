//! Result tables of `handpose track`: `joints.csv` and `markers.csv`.
//!
//! Both take plain data (no kinematics types) and follow the command-line
//! contract: `frame` is the 0-based row index, `time_s` is `frame / rate`,
//! floats are written in Rust's shortest round-trip form (reading gives back
//! the same bits).
//!
//! - `joints.csv`: `frame,time_s,<dof names...>`, one row per frame. A NaN
//!   value (no estimate) is written as an empty cell and read back as NaN;
//!   infinite values are refused.
//! - `markers.csv`: `frame,time_s,marker,x_mm,y_mm,z_mm,status`, one row per
//!   frame and marker, status `observed`, `predicted` or `missing` (x, y, z
//!   empty).

use std::io::Write;
use std::path::Path;

use crate::error::{IoError, ParseError, ParseErrorKind, WriteError, quote};
use crate::text;

/// Joint values per frame (degrees for angles, mm for translations).
#[derive(Debug, Clone, PartialEq)]
pub struct JointTable {
    /// Column (DOF) names, in order.
    pub names: Vec<String>,
    /// Frame rate in hertz (gives `time_s`).
    pub rate_hz: f64,
    /// One row per frame, one value per name.
    pub rows: Vec<Vec<f64>>,
}

/// How a marker position in `markers.csv` was obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MarkerStatus {
    /// The input point identified as this marker.
    Observed,
    /// Not observed: the model's prediction.
    Predicted,
    /// No estimate.
    Missing,
}

impl MarkerStatus {
    /// The word written in the `status` column.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Observed => "observed",
            Self::Predicted => "predicted",
            Self::Missing => "missing",
        }
    }

    /// Parses the `status` column word.
    pub fn from_label(s: &str) -> Option<Self> {
        match s {
            "observed" => Some(Self::Observed),
            "predicted" => Some(Self::Predicted),
            "missing" => Some(Self::Missing),
            _ => None,
        }
    }
}

/// One marker in one frame of `markers.csv`: a status and, unless missing, a position (mm).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MarkerEstimate {
    /// Observed at this position.
    Observed([f64; 3]),
    /// Predicted at this position.
    Predicted([f64; 3]),
    /// No estimate.
    Missing,
}

impl MarkerEstimate {
    /// The status of this estimate.
    pub fn status(&self) -> MarkerStatus {
        match self {
            Self::Observed(_) => MarkerStatus::Observed,
            Self::Predicted(_) => MarkerStatus::Predicted,
            Self::Missing => MarkerStatus::Missing,
        }
    }

    /// The position, `None` when missing.
    pub fn position(&self) -> Option<[f64; 3]> {
        match self {
            Self::Observed(p) | Self::Predicted(p) => Some(*p),
            Self::Missing => None,
        }
    }
}

/// Marker estimates per frame, as `markers.csv` holds them.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerTable {
    /// Marker names (the marker set), in order.
    pub names: Vec<String>,
    /// Frame rate in hertz (gives `time_s`).
    pub rate_hz: f64,
    /// One row per frame, one estimate per name.
    pub frames: Vec<Vec<MarkerEstimate>>,
}

/// The fixed header of `markers.csv`.
pub const MARKERS_HEADER: [&str; 7] = [
    "frame", "time_s", "marker", "x_mm", "y_mm", "z_mm", "status",
];

fn check_rate(rate: f64) -> Result<(), WriteError> {
    if rate.is_finite() && rate > 0.0 {
        Ok(())
    } else {
        Err(WriteError::BadRate(rate))
    }
}

/// Row `r` of a table of `names` columns can be written: as wide as the names, no
/// infinities (NaN is an empty field).
pub(crate) fn check_row(r: usize, row: &[f64], names: &[String]) -> Result<(), WriteError> {
    if row.len() != names.len() {
        return Err(WriteError::RowWidth {
            row: r,
            expected: names.len(),
            found: row.len(),
        });
    }
    if let Some((c, v)) = row.iter().enumerate().find(|(_, v)| v.is_infinite()) {
        return Err(WriteError::NonFinite {
            row: r,
            column: names[c].clone(),
            value: *v,
        });
    }
    Ok(())
}

fn csv_write_err(e: csv::Error) -> WriteError {
    match e.into_kind() {
        csv::ErrorKind::Io(e) => WriteError::Io(e),
        other => WriteError::Io(std::io::Error::other(format!("{other:?}"))),
    }
}

impl JointTable {
    /// Checks the table can be written (rate, row widths, no infinities).
    pub fn validate(&self) -> Result<(), WriteError> {
        check_rate(self.rate_hz)?;
        for name in &self.names {
            if name.is_empty() {
                return Err(WriteError::BadName {
                    name: String::new(),
                    reason: "column names must not be empty",
                });
            }
        }
        for (r, row) in self.rows.iter().enumerate() {
            check_row(r, row, &self.names)?;
        }
        Ok(())
    }

    /// Writes the table as CSV (validating first, so nothing is written on error).
    pub fn write(&self, w: &mut dyn Write) -> Result<(), WriteError> {
        self.validate()?;
        let mut wtr = csv::WriterBuilder::new()
            .terminator(csv::Terminator::Any(b'\n'))
            .from_writer(w);
        let mut header = vec!["frame", "time_s"];
        header.extend(self.names.iter().map(String::as_str));
        wtr.write_record(&header).map_err(csv_write_err)?;
        let mut cells: Vec<String> = vec![String::new(); self.names.len() + 2];
        for (f, row) in self.rows.iter().enumerate() {
            cells[0] = f.to_string();
            cells[1].clear();
            // Floats always as floats (`0.0`, not `0`): pandas and others type the column
            // from its text (issue #9).
            let _ = std::fmt::Write::write_fmt(
                &mut cells[1],
                format_args!("{:?}", f as f64 / self.rate_hz),
            );
            for (c, v) in row.iter().enumerate() {
                let cell = &mut cells[c + 2];
                cell.clear();
                if !v.is_nan() {
                    let _ = std::fmt::Write::write_fmt(cell, format_args!("{v:?}"));
                }
            }
            wtr.write_record(&cells).map_err(csv_write_err)?;
        }
        wtr.flush()?;
        Ok(())
    }

    /// Writes the table to `path` atomically.
    pub fn write_file(&self, path: &Path) -> Result<(), IoError> {
        self.validate().map_err(|error| IoError::Write {
            path: path.to_path_buf(),
            error,
        })?;
        crate::atomic::write_atomically(path, |w| self.write(w).map_err(into_io))
    }

    /// Parses a `joints.csv` (the rate is recovered from `time_s`; 100 Hz for one row).
    pub fn parse(bytes: &[u8]) -> Result<Self, ParseError> {
        let mut rdr = reader(bytes);
        let mut rec = csv::StringRecord::new();
        if !rdr.read_record(&mut rec).map_err(|e| csv_err(e, 1))? {
            return Err(ParseError::new(
                0,
                ParseErrorKind::Empty {
                    expected: "the header frame,time_s,...",
                },
            ));
        }
        if rec.len() < 2 || &rec[0] != "frame" || &rec[1] != "time_s" {
            return Err(ParseError::new(
                1,
                ParseErrorKind::Unexpected {
                    expected: "frame,time_s,<names>".into(),
                    found: quote(&rec.iter().collect::<Vec<_>>().join(",")),
                },
            ));
        }
        let names: Vec<String> = rec.iter().skip(2).map(str::to_string).collect();
        let mut rows = Vec::new();
        let mut times = Vec::new();
        let mut line = 1;
        while rdr.read_record(&mut rec).map_err(|e| csv_err(e, line))? {
            line = rec.position().map_or(line + 1, |p| p.line() as usize);
            if rec.len() != names.len() + 2 {
                return Err(ParseError::new(
                    line,
                    ParseErrorKind::FieldCount {
                        expected: names.len() + 2,
                        found: rec.len(),
                    },
                ));
            }
            check_frame(&rec[0], rows.len(), line)?;
            times.push((text::number(&rec[1], line, 2)?, line));
            let mut row = Vec::with_capacity(names.len());
            for c in 2..rec.len() {
                row.push(if rec[c].trim().is_empty() {
                    f64::NAN
                } else {
                    text::number(&rec[c], line, c + 1)?
                });
            }
            rows.push(row);
        }
        let rate_hz = rate_from_times(&times)?;
        Ok(Self {
            names,
            rate_hz,
            rows,
        })
    }
}

impl MarkerTable {
    /// Checks the table can be written (rate, row widths, finite positions).
    pub fn validate(&self) -> Result<(), WriteError> {
        check_rate(self.rate_hz)?;
        for (r, row) in self.frames.iter().enumerate() {
            if row.len() != self.names.len() {
                return Err(WriteError::RowWidth {
                    row: r,
                    expected: self.names.len(),
                    found: row.len(),
                });
            }
            for (m, e) in row.iter().enumerate() {
                if let Some(p) = e.position()
                    && let Some(v) = p.iter().find(|v| !v.is_finite())
                {
                    return Err(WriteError::NonFinite {
                        row: r,
                        column: self.names[m].clone(),
                        value: *v,
                    });
                }
            }
        }
        Ok(())
    }

    /// Writes the table as CSV (validating first).
    pub fn write(&self, w: &mut dyn Write) -> Result<(), WriteError> {
        self.validate()?;
        let mut wtr = csv::WriterBuilder::new()
            .terminator(csv::Terminator::Any(b'\n'))
            .from_writer(w);
        wtr.write_record(MARKERS_HEADER).map_err(csv_write_err)?;
        let mut t_buf = String::new();
        let mut c = [String::new(), String::new(), String::new()];
        for (f, row) in self.frames.iter().enumerate() {
            let f_buf = f.to_string();
            t_buf.clear();
            text::push_f64(&mut t_buf, f as f64 / self.rate_hz);
            for (name, e) in self.names.iter().zip(row) {
                for (k, cell) in c.iter_mut().enumerate() {
                    cell.clear();
                    if let Some(p) = e.position() {
                        text::push_f64(cell, p[k]);
                    }
                }
                wtr.write_record([
                    f_buf.as_str(),
                    t_buf.as_str(),
                    name.as_str(),
                    c[0].as_str(),
                    c[1].as_str(),
                    c[2].as_str(),
                    e.status().as_str(),
                ])
                .map_err(csv_write_err)?;
            }
        }
        wtr.flush()?;
        Ok(())
    }

    /// Writes the table to `path` atomically.
    pub fn write_file(&self, path: &Path) -> Result<(), IoError> {
        self.validate().map_err(|error| IoError::Write {
            path: path.to_path_buf(),
            error,
        })?;
        crate::atomic::write_atomically(path, |w| self.write(w).map_err(into_io))
    }

    /// Parses a `markers.csv`: frames in order, frame 0 naming every marker,
    /// each later frame the same markers in the same order.
    pub fn parse(bytes: &[u8]) -> Result<Self, ParseError> {
        let mut rdr = reader(bytes);
        let mut rec = csv::StringRecord::new();
        if !rdr.read_record(&mut rec).map_err(|e| csv_err(e, 1))? {
            return Err(ParseError::new(
                0,
                ParseErrorKind::Empty {
                    expected: "the markers.csv header",
                },
            ));
        }
        if rec.iter().ne(MARKERS_HEADER) {
            return Err(ParseError::new(
                1,
                ParseErrorKind::Unexpected {
                    expected: MARKERS_HEADER.join(","),
                    found: quote(&rec.iter().collect::<Vec<_>>().join(",")),
                },
            ));
        }
        let mut names: Vec<String> = Vec::new();
        let mut frames: Vec<Vec<MarkerEstimate>> = Vec::new();
        let mut times = Vec::new();
        let mut line = 1;
        while rdr.read_record(&mut rec).map_err(|e| csv_err(e, line))? {
            line = rec.position().map_or(line + 1, |p| p.line() as usize);
            if rec.len() != 7 {
                return Err(ParseError::new(
                    line,
                    ParseErrorKind::FieldCount {
                        expected: 7,
                        found: rec.len(),
                    },
                ));
            }
            let frame: usize = rec[0].parse().map_err(|_| {
                ParseError::new(
                    line,
                    ParseErrorKind::BadNumber {
                        column: 1,
                        found: quote(&rec[0]),
                    },
                )
            })?;
            let in_frame = frames.last().map_or(0, Vec::len);
            let new_frame = match frames.len().checked_sub(1) {
                None if frame == 0 => true,
                Some(c) if frame == c => false,
                Some(c) if frame == c + 1 => {
                    if in_frame != names.len() {
                        return Err(incomplete(line, c, in_frame, names.len()));
                    }
                    true
                }
                other => {
                    return Err(ParseError::new(
                        line,
                        ParseErrorKind::Unexpected {
                            expected: match other {
                                None => "frame 0".to_string(),
                                Some(c) => format!("frame {c} or {}", c + 1),
                            },
                            found: frame.to_string(),
                        },
                    ));
                }
            };
            if new_frame {
                frames.push(Vec::with_capacity(names.len()));
                times.push((text::number(&rec[1], line, 2)?, line));
            }
            let marker = &rec[2];
            let idx = frames.last().map_or(0, Vec::len);
            if frames.len() == 1 {
                if names.iter().any(|n| n == marker) || marker.is_empty() {
                    return Err(ParseError::new(
                        line,
                        ParseErrorKind::Unexpected {
                            expected: "a new non-empty marker name in frame 0".into(),
                            found: quote(marker),
                        },
                    ));
                }
                names.push(marker.to_string());
            } else if names.get(idx).map(String::as_str) != Some(marker) {
                return Err(ParseError::new(
                    line,
                    ParseErrorKind::Unexpected {
                        expected: format!("marker {:?}", names.get(idx).map_or("", |s| s)),
                        found: quote(marker),
                    },
                ));
            }
            let status = MarkerStatus::from_label(&rec[6]).ok_or_else(|| {
                ParseError::new(
                    line,
                    ParseErrorKind::Unexpected {
                        expected: "observed, predicted or missing".into(),
                        found: quote(&rec[6]),
                    },
                )
            })?;
            let pos = text::triple(
                [&rec[3], &rec[4], &rec[5]],
                line,
                4,
                true,
                false,
                1.0,
                marker,
            )?;
            let est = match (status, pos) {
                (MarkerStatus::Observed, Some(p)) => MarkerEstimate::Observed(p),
                (MarkerStatus::Predicted, Some(p)) => MarkerEstimate::Predicted(p),
                (MarkerStatus::Missing, None) => MarkerEstimate::Missing,
                _ => {
                    return Err(ParseError::new(
                        line,
                        ParseErrorKind::Unexpected {
                            expected: "x, y, z empty exactly when status is missing".into(),
                            found: rec[6].to_string(),
                        },
                    ));
                }
            };
            if let Some(f) = frames.last_mut() {
                f.push(est);
            }
        }
        if let Some(last) = frames.last()
            && last.len() != names.len()
        {
            return Err(incomplete(line, frames.len() - 1, last.len(), names.len()));
        }
        let rate_hz = rate_from_times(&times)?;
        Ok(Self {
            names,
            rate_hz,
            frames,
        })
    }
}

fn incomplete(line: usize, frame: usize, found: usize, expected: usize) -> ParseError {
    ParseError::new(
        line,
        ParseErrorKind::Unexpected {
            expected: format!("{expected} marker rows in frame {frame}"),
            found: found.to_string(),
        },
    )
}

fn into_io(e: WriteError) -> std::io::Error {
    match e {
        WriteError::Io(e) => e,
        other => std::io::Error::other(other.to_string()),
    }
}

fn reader(bytes: &[u8]) -> csv::Reader<&[u8]> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(bytes)
}

fn csv_err(e: csv::Error, line: usize) -> ParseError {
    let line = e.position().map_or(line, |p| p.line() as usize);
    ParseError::new(
        line,
        ParseErrorKind::Unexpected {
            expected: "csv".into(),
            found: e.to_string(),
        },
    )
}

fn check_frame(field: &str, expected: usize, line: usize) -> Result<(), ParseError> {
    if field.trim().parse::<usize>().ok() != Some(expected) {
        return Err(ParseError::new(
            line,
            ParseErrorKind::Unexpected {
                expected: format!("frame {expected}"),
                found: quote(field),
            },
        ));
    }
    Ok(())
}

/// Rate from `(time_s, line)` of frames 0, 1, ...: `(n - 1) / t_last`, rounded
/// to an integer when within 1e-6; 100 Hz for a single frame.
fn rate_from_times(times: &[(f64, usize)]) -> Result<f64, ParseError> {
    let Some(&(t, line)) = times.last() else {
        return Ok(100.0);
    };
    let f = (times.len() - 1) as f64;
    if f == 0.0 {
        return Ok(100.0);
    }
    let r = f / t;
    if !(r.is_finite() && r > 0.0) {
        return Err(ParseError::new(
            line,
            ParseErrorKind::Unexpected {
                expected: "time_s = frame / rate, increasing".into(),
                found: t.to_string(),
            },
        ));
    }
    let k = r.round();
    let r = if (r - k).abs() <= 1e-6 * r { k } else { r };
    for (i, &(t, line)) in times.iter().enumerate() {
        if (t - i as f64 / r).abs() > 0.5 / r {
            return Err(ParseError::new(
                line,
                ParseErrorKind::Unexpected {
                    expected: format!("time_s {} (frame {i} at {r} Hz)", i as f64 / r),
                    found: t.to_string(),
                },
            ));
        }
    }
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
