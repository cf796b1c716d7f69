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

mod joints;
mod markers;
#[cfg(test)]
mod tests;

pub use joints::JointTable;
pub use markers::{MARKERS_HEADER, MarkerEstimate, MarkerStatus, MarkerTable};

/// A table's `write_file`: `validate`, then `write` into `path` atomically (the file is
/// whole or not there), a refusal of `validate` reported with the path.
pub(super) fn write_file(
    path: &Path,
    validate: impl FnOnce() -> Result<(), WriteError>,
    write: impl FnOnce(&mut dyn Write) -> Result<(), WriteError>,
) -> Result<(), IoError> {
    validate().map_err(|error| IoError::Write {
        path: path.to_path_buf(),
        error,
    })?;
    crate::atomic::write_atomically(path, |w| write(w).map_err(into_io))
}

pub(super) fn check_rate(rate: f64) -> Result<(), WriteError> {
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

/// One CSV record as the csv crate writes it (fields quoted when they need it), `\n`-terminated.
pub(super) fn csv_record<'a>(
    fields: impl IntoIterator<Item = &'a str>,
) -> Result<Vec<u8>, WriteError> {
    let mut out = Vec::new();
    {
        let mut wtr = csv::WriterBuilder::new()
            .terminator(csv::Terminator::Any(b'\n'))
            .from_writer(&mut out);
        wtr.write_record(fields).map_err(csv_write_err)?;
        wtr.flush()?;
    }
    Ok(out)
}

pub(super) fn csv_write_err(e: csv::Error) -> WriteError {
    match e.into_kind() {
        csv::ErrorKind::Io(e) => WriteError::Io(e),
        other => WriteError::Io(std::io::Error::other(format!("{other:?}"))),
    }
}

fn into_io(e: WriteError) -> std::io::Error {
    match e {
        WriteError::Io(e) => e,
        other => std::io::Error::other(other.to_string()),
    }
}

pub(super) fn reader(bytes: &[u8]) -> csv::Reader<&[u8]> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(bytes)
}

/// The first record of `rdr`, the table's header; `expected` says what it should be in the
/// error of an empty file.
pub(super) fn header_record(
    rdr: &mut csv::Reader<&[u8]>,
    expected: &'static str,
) -> Result<csv::StringRecord, ParseError> {
    let mut rec = csv::StringRecord::new();
    if !rdr.read_record(&mut rec).map_err(|e| csv_err(e, 1))? {
        return Err(ParseError::new(0, ParseErrorKind::Empty { expected }));
    }
    Ok(rec)
}

/// Writes the rows rendered into `buf` to `w` once they are 64 KiB or more, and empties it
/// (the table writers' buffer).
pub(super) fn flush_full(w: &mut dyn Write, buf: &mut String) -> std::io::Result<()> {
    if buf.len() >= 1 << 16 {
        w.write_all(buf.as_bytes())?;
        buf.clear();
    }
    Ok(())
}

pub(super) fn csv_err(e: csv::Error, line: usize) -> ParseError {
    let line = e.position().map_or(line, |p| p.line() as usize);
    ParseError::new(
        line,
        ParseErrorKind::Unexpected {
            expected: "csv".into(),
            found: e.to_string(),
        },
    )
}

pub(super) fn check_frame(field: &str, expected: usize, line: usize) -> Result<(), ParseError> {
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
pub(super) fn rate_from_times(times: &[(f64, usize)]) -> Result<f64, ParseError> {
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
