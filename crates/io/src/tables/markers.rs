//! `markers.csv`: marker estimates per frame and marker.

use std::io::Write;
use std::path::Path;

use super::{
    check_rate, csv_err, csv_record, flush_full, header_record, rate_from_times, reader, write_file,
};
use crate::error::{IoError, ParseError, ParseErrorKind, WriteError, quote};
use crate::text;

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
        self.write_header(w)?;
        self.write_rows(0, w)
    }

    /// Writes the header line of [`MarkerTable::write`]'s CSV.
    pub fn write_header(&self, w: &mut dyn Write) -> Result<(), WriteError> {
        let head = csv_record(MARKERS_HEADER.iter().copied())?;
        w.write_all(&head)?;
        Ok(())
    }

    /// Writes the rows of [`MarkerTable::write`]'s CSV (not validated), numbered from
    /// `first_frame`: the header and the rows of consecutive parts of a table, each
    /// numbered from its first frame, are the whole table's text.
    pub fn write_rows(&self, first_frame: usize, w: &mut dyn Write) -> Result<(), WriteError> {
        // Each marker name as the csv crate writes it (quoted when it needs it); the
        // numbers and statuses never need quotes, so the rows are laid out directly, with
        // every name's field made once rather than once per row.
        let mut names = Vec::with_capacity(self.names.len());
        for name in &self.names {
            // A second field so that an empty name is written as one of several.
            let mut field = csv_record([name.as_str(), ""])?;
            // `<name field>,\n`
            field.truncate(field.len().saturating_sub(2));
            names.push(String::from_utf8(field).map_err(std::io::Error::other)?);
        }
        let mut buf = String::with_capacity(1 << 17);
        let mut lead = String::new();
        for (f, row) in (first_frame..).zip(&self.frames) {
            lead.clear();
            let _ = std::fmt::Write::write_fmt(&mut lead, format_args!("{f},"));
            text::push_f64(&mut lead, f as f64 / self.rate_hz);
            lead.push(',');
            for (name, e) in names.iter().zip(row) {
                buf.push_str(&lead);
                buf.push_str(name);
                match e.position() {
                    Some(p) => {
                        for v in p {
                            buf.push(',');
                            text::push_f64(&mut buf, v);
                        }
                    }
                    None => buf.push_str(",,,"),
                }
                buf.push(',');
                buf.push_str(e.status().as_str());
                buf.push('\n');
            }
            flush_full(w, &mut buf)?;
        }
        w.write_all(buf.as_bytes())?;
        Ok(())
    }

    /// Writes the table to `path` atomically.
    pub fn write_file(&self, path: &Path) -> Result<(), IoError> {
        write_file(path, || self.validate(), |w| self.write(w))
    }

    /// Parses a `markers.csv`: frames in order, frame 0 naming every marker,
    /// each later frame the same markers in the same order.
    pub fn parse(bytes: &[u8]) -> Result<Self, ParseError> {
        let mut rdr = reader(bytes);
        let mut rec = header_record(&mut rdr, "the markers.csv header")?;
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
            if starts_frame(&rec[0], &frames, names.len(), line)? {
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
            let est = estimate(&rec, line)?;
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

/// Whether a row's frame number (`field`) starts a new frame: frame 0
/// first, then the current frame again or the next one once the current
/// one has every marker.
fn starts_frame(
    field: &str,
    frames: &[Vec<MarkerEstimate>],
    markers: usize,
    line: usize,
) -> Result<bool, ParseError> {
    let frame: usize = field.parse().map_err(|_| {
        ParseError::new(
            line,
            ParseErrorKind::BadNumber {
                column: 1,
                found: quote(field),
            },
        )
    })?;
    let in_frame = frames.last().map_or(0, Vec::len);
    match frames.len().checked_sub(1) {
        None if frame == 0 => Ok(true),
        Some(c) if frame == c => Ok(false),
        Some(c) if frame == c + 1 => {
            if in_frame != markers {
                return Err(incomplete(line, c, in_frame, markers));
            }
            Ok(true)
        }
        other => Err(ParseError::new(
            line,
            ParseErrorKind::Unexpected {
                expected: match other {
                    None => "frame 0".to_string(),
                    Some(c) => format!("frame {c} or {}", c + 1),
                },
                found: frame.to_string(),
            },
        )),
    }
}

/// A row's estimate: its status and x, y, z (empty exactly when missing).
fn estimate(rec: &csv::StringRecord, line: usize) -> Result<MarkerEstimate, ParseError> {
    let marker = &rec[2];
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
    match (status, pos) {
        (MarkerStatus::Observed, Some(p)) => Ok(MarkerEstimate::Observed(p)),
        (MarkerStatus::Predicted, Some(p)) => Ok(MarkerEstimate::Predicted(p)),
        (MarkerStatus::Missing, None) => Ok(MarkerEstimate::Missing),
        _ => Err(ParseError::new(
            line,
            ParseErrorKind::Unexpected {
                expected: "x, y, z empty exactly when status is missing".into(),
                found: rec[6].to_string(),
            },
        )),
    }
}
