//! OpenSim Storage (`.mot`) tables: what OpenSim's `STOFileAdapter` writes and
//! `TimeSeriesTable` reads.
//!
//! ```text
//! joints
//! version=1
//! nRows=2
//! nColumns=3
//! inDegrees=yes
//! endheader
//! time  a  b
//! 0.0  1.5  2.0
//! 0.01  1.0  2.5
//! ```
//!
//! (columns separated by tabs). `nColumns` counts the `time` column; values are tab-separated and always written as
//! floats; a missing value (NaN) is written `NaN`, as OpenSim writes it.

use std::io::Write;
use std::path::Path;

use crate::tables::check_row;
use crate::{IoError, WriteError};

/// A table of one row per time: `time` then one column per name.
#[derive(Debug, Clone, PartialEq)]
pub struct MotTable {
    /// The table's name (the first header line).
    pub name: String,
    /// Column names after `time`.
    pub names: Vec<String>,
    /// Whether the rotational columns are in degrees (`inDegrees=yes`).
    pub in_degrees: bool,
    /// Time of each row, s.
    pub times: Vec<f64>,
    /// One row per time, one value per name.
    pub rows: Vec<Vec<f64>>,
}

impl MotTable {
    /// Checks the table can be written: names without tabs or line breaks, one row per
    /// time, every row as wide as the names, finite times increasing, no infinities.
    pub fn validate(&self) -> Result<(), WriteError> {
        for n in std::iter::once(&self.name).chain(&self.names) {
            if n.is_empty() || n.contains(['\t', '\n', '\r']) {
                return Err(WriteError::BadName {
                    name: n.clone(),
                    reason: "names must be non-empty, without tabs or line breaks",
                });
            }
        }
        if self.times.len() != self.rows.len() {
            return Err(WriteError::RowWidth {
                row: self.times.len().min(self.rows.len()),
                expected: self.times.len(),
                found: self.rows.len(),
            });
        }
        for (r, (t, row)) in self.times.iter().zip(&self.rows).enumerate() {
            if !t.is_finite() || (r > 0 && *t <= self.times[r - 1]) {
                return Err(WriteError::NonFinite {
                    row: r,
                    column: "time".into(),
                    value: *t,
                });
            }
            check_row(r, row, &self.names)?;
        }
        Ok(())
    }

    /// Writes the table (validating first, so nothing is written on error).
    pub fn write(&self, w: &mut dyn Write) -> Result<(), WriteError> {
        self.validate()?;
        self.write_header(self.rows.len(), w)?;
        self.write_rows(w)
    }

    /// Writes the header of [`MotTable::write`]'s text for a table of `rows` rows (up to
    /// and with the `time` line of column names).
    pub fn write_header(&self, rows: usize, w: &mut dyn Write) -> Result<(), WriteError> {
        let mut s = format!(
            "{}\nversion=1\nnRows={}\nnColumns={}\ninDegrees={}\nendheader\ntime",
            self.name,
            rows,
            self.names.len() + 1,
            if self.in_degrees { "yes" } else { "no" }
        );
        for n in &self.names {
            s.push('\t');
            s.push_str(n);
        }
        s.push('\n');
        w.write_all(s.as_bytes())?;
        Ok(())
    }

    /// Writes the rows of [`MotTable::write`]'s text (not validated): the header (of the
    /// whole table's row count) and the rows of consecutive parts of a table are the whole
    /// table's text.
    pub fn write_rows(&self, w: &mut dyn Write) -> Result<(), WriteError> {
        let mut s = String::with_capacity(self.rows.len() * (self.names.len() + 1) * 12);
        for (t, row) in self.times.iter().zip(&self.rows) {
            push_float(&mut s, *t);
            for v in row {
                s.push('\t');
                push_float(&mut s, *v);
            }
            s.push('\n');
        }
        w.write_all(s.as_bytes())?;
        Ok(())
    }

    /// Writes the table to `path`, whole or not at all.
    pub fn write_file(&self, path: &Path) -> Result<(), IoError> {
        self.validate().map_err(|error| IoError::Write {
            path: path.to_path_buf(),
            error,
        })?;
        crate::write_atomically(path, |w| {
            self.write(w).map_err(|e| match e {
                WriteError::Io(e) => e,
                e => std::io::Error::other(e.to_string()),
            })
        })
    }
}

/// A float that reads back as a float everywhere (`0.0`, not `0`); NaN as `NaN`.
fn push_float(s: &mut String, v: f64) {
    if v.is_nan() {
        s.push_str("NaN");
    } else {
        crate::float::push_debug(s, v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_the_storage_header_and_floats() {
        let t = MotTable {
            name: "joints".into(),
            names: vec!["a".into(), "b".into()],
            in_degrees: true,
            times: vec![0.0, 0.01],
            rows: vec![vec![1.5, 2.0], vec![0.0, f64::NAN]],
        };
        let mut out = Vec::new();
        t.write(&mut out).unwrap();
        assert_eq!(
            String::from_utf8(out).unwrap(),
            "joints\nversion=1\nnRows=2\nnColumns=3\ninDegrees=yes\nendheader\ntime\ta\tb\n0.0\t1.5\t2.0\n0.01\t0.0\tNaN\n"
        );
    }

    #[test]
    fn refuses_bad_tables() {
        let mut t = MotTable {
            name: "joints".into(),
            names: vec!["a".into()],
            in_degrees: true,
            times: vec![0.0, 0.0],
            rows: vec![vec![1.0], vec![2.0]],
        };
        assert!(t.validate().is_err(), "times must increase");
        t.times[1] = 0.1;
        t.rows[1].push(3.0);
        assert!(t.validate().is_err(), "row width");
        t.rows[1].pop();
        t.names[0] = "a\tb".into();
        assert!(t.validate().is_err(), "tab in a name");
    }
}
