//! `joints.csv`: joint values per frame.

use std::io::Write;
use std::path::Path;

use super::{
    check_frame, check_rate, check_row, csv_err, csv_record, flush_full, header_record,
    rate_from_times, reader, write_file,
};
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
        self.write_header(w)?;
        self.write_rows(0, w)
    }

    /// Writes the header line of [`JointTable::write`]'s CSV.
    pub fn write_header(&self, w: &mut dyn Write) -> Result<(), WriteError> {
        // The header as the csv crate writes it (names quoted when they need it); the rows
        // are numbers only, which never need quotes: laid out directly.
        let names = self.names.iter().map(String::as_str);
        let head = csv_record(["frame", "time_s"].into_iter().chain(names))?;
        w.write_all(&head)?;
        Ok(())
    }

    /// Writes the rows of [`JointTable::write`]'s CSV (not validated), numbered from
    /// `first_frame`: the header and the rows of consecutive parts of a table, each
    /// numbered from its first frame, are the whole table's text.
    pub fn write_rows(&self, first_frame: usize, w: &mut dyn Write) -> Result<(), WriteError> {
        let mut buf = String::with_capacity(1 << 17);
        for (f, row) in (first_frame..).zip(&self.rows) {
            let _ = std::fmt::Write::write_fmt(&mut buf, format_args!("{f},"));
            // Floats always as floats (`0.0`, not `0`): pandas and others type the column
            // from its text (issue #9).
            crate::float::push_debug(&mut buf, f as f64 / self.rate_hz);
            for v in row {
                buf.push(',');
                if !v.is_nan() {
                    crate::float::push_debug(&mut buf, *v);
                }
            }
            buf.push('\n');
            flush_full(w, &mut buf)?;
        }
        w.write_all(buf.as_bytes())?;
        Ok(())
    }

    /// Writes the table to `path` atomically.
    pub fn write_file(&self, path: &Path) -> Result<(), IoError> {
        write_file(path, || self.validate(), |w| self.write(w))
    }

    /// Parses a `joints.csv` (the rate is recovered from `time_s`; 100 Hz for one row).
    pub fn parse(bytes: &[u8]) -> Result<Self, ParseError> {
        let mut rdr = reader(bytes);
        let mut rec = header_record(&mut rdr, "the header frame,time_s,...")?;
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
