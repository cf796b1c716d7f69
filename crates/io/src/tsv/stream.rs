//! The TSV reader's rows handed over as they are read ([`begin`], [`TsvRows::read`]).

use handpose_markers::{LengthUnit, MarkerSequence, Sample};

use super::TsvFile;
use super::read::{
    Columns, Head, Rows, chunk_lines, read_column_header, read_header, read_rows, says_nan,
};
use crate::error::{ParseError, ParseErrorKind};
use crate::text;

/// A TSV file whose header lines are read and checked and whose frame rows are counted but
/// not yet read ([`begin`]): its marker names, rate and frame count are known before its
/// first frame, and [`TsvRows::read`] reads the rows in order, handing them over as it goes.
pub struct TsvRows<'a> {
    head: Head,
    columns: Columns,
    /// The data rows (the text after the column header) and their first line's number.
    rest: &'a str,
    first_line: usize,
    scale: f64,
    zero_is_missing: bool,
    frames: usize,
}

/// Reads the header (and the column header) of TSV `text` as [`parse_file`](super::parse_file) does, with its
/// errors, and counts the frame rows: [`TsvRows::read`] then reads them.
pub fn begin(text: &str, units: Option<LengthUnit>) -> Result<TsvRows<'_>, ParseError> {
    let scale = units.map_or(1.0, LengthUnit::to_mm);
    let mut lines = text::lines(text).peekable();
    let head = read_header(&mut lines, text)?;
    let columns = read_column_header(&mut lines, &head.names)?;
    let (rest, first_line) = match lines.peek() {
        Some(&(ln, line)) => (&text[line.as_ptr() as usize - text.as_ptr() as usize..], ln),
        None => ("", 0),
    };
    let frames = rest.split('\n').filter(|l| !l.trim().is_empty()).count();
    Ok(TsvRows {
        zero_is_missing: !says_nan(text::lines(rest)),
        head,
        columns,
        rest,
        first_line,
        scale,
        frames,
    })
}

impl TsvRows<'_> {
    /// The marker names (`MARKER_NAMES`).
    pub fn names(&self) -> &[String] {
        &self.head.names
    }

    /// The frame rate (`FREQUENCY`), Hz.
    pub fn rate_hz(&self) -> f64 {
        self.head.rate
    }

    /// The frame rows (the data lines that are not blank): the sequence's frame count when
    /// [`read`](Self::read) succeeds.
    pub fn frame_rows(&self) -> usize {
        self.frames
    }

    /// Reads the frame rows in file order in this thread, calling `on_rows` with the samples
    /// of each new frame rows (one per marker and frame, frame after frame) after every
    /// `every` lines and after the last: the file of [`parse_file`](super::parse_file), or its first error
    /// (`on_rows` has then been given the rows before the bad one).
    pub fn read(
        self,
        every: usize,
        mut on_rows: impl FnMut(&[Sample]),
    ) -> Result<TsvFile, ParseError> {
        let mut columns = self.columns;
        let mut rows = Rows {
            samples: Vec::with_capacity(self.frames * self.head.names.len()),
            count: 0,
            first_frame: super::read::UNNUMBERED_FIRST_FRAME,
            zero_gaps: 0,
            last_line: self.head.last_line,
        };
        let mut first_time = None;
        let mut lines = chunk_lines(self.rest, self.first_line).peekable();
        let mut sent = 0;
        while lines.peek().is_some() {
            read_rows(
                lines.by_ref().take(every.max(1)),
                &self.head,
                &mut columns,
                self.zero_is_missing,
                self.scale,
                &mut rows,
                &mut first_time,
            )?;
            if rows.samples.len() > sent {
                on_rows(&rows.samples[sent..]);
                sent = rows.samples.len();
            }
        }
        finish(self.head, rows)
    }
}

/// The file of `head` and its frame rows `rows`, all read: `NO_OF_FRAMES` checked.
pub(super) fn finish(head: Head, rows: Rows) -> Result<TsvFile, ParseError> {
    if let Some((claimed, ln)) = head.frames_claimed
        && claimed != rows.count
    {
        return Err(ParseError::new(
            ln,
            ParseErrorKind::Inconsistent {
                key: "NO_OF_FRAMES".into(),
                claimed: claimed.to_string(),
                actual: format!(
                    "the file has {} frame rows (up to line {})",
                    rows.count, rows.last_line
                ),
            },
        ));
    }
    let mut sequence = MarkerSequence::from_samples(head.names, head.rate, rows.samples)
        .map_err(|e| ParseError::new(head.names_line, ParseErrorKind::Sequence(e)))?;
    // A file without frame rows has no first frame.
    sequence.set_first_frame_in_file(if rows.count == 0 { 0 } else { rows.first_frame });
    Ok(TsvFile {
        header: head.entries,
        sequence,
        zero_gaps: rows.zero_gaps,
    })
}
