//! The TSV reader: header lines, the optional column header, the frame rows.

use handpose_markers::{LengthUnit, Sample};

use super::stream::finish;
use super::{TsvFile, TsvHeader};
use crate::error::{ParseError, ParseErrorKind, quote};
use crate::text;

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

/// Bytes of data rows worth a thread of their own: [`parse_file`] reads the rows of 1 MiB
/// or more in parallel chunks ([`crate::parts::count`]: two per thread, so that a thread
/// busy elsewhere — the model compiled beside the reading — leaves its second to the others).
const BYTES_PER_CHUNK: usize = 1 << 19;

/// Parses TSV text with its header; `units` overrides the unit of the
/// coordinates (QTM writes mm and does not say).
pub fn parse_file(text: &str, units: Option<LengthUnit>) -> Result<TsvFile, ParseError> {
    parse_file_in(text, units, |rows| {
        crate::parts::count(rows, BYTES_PER_CHUNK)
    })
}

/// [`parse_file`] with the data rows read in `chunks(row bytes)` chunks, each on a thread of
/// its own (1: in this thread). Any number of chunks reads the same file, or the same
/// first error.
pub(super) fn parse_file_in(
    text: &str,
    units: Option<LengthUnit>,
    chunks: impl FnOnce(usize) -> usize,
) -> Result<TsvFile, ParseError> {
    let scale = units.map_or(1.0, LengthUnit::to_mm);
    let mut lines = text::lines(text).peekable();
    let head = read_header(&mut lines, text)?;
    let mut columns = read_column_header(&mut lines, &head.names)?;
    // The data rows: the text from the next line on, and that line's number.
    let (rest, first_line) = match lines.peek() {
        Some(&(ln, line)) => (&text[line.as_ptr() as usize - text.as_ptr() as usize..], ln),
        None => ("", 0),
    };
    let n = chunks(rest.len()).max(1);
    let rows = if n > 1 {
        read_rows_parallel(rest, first_line, n, &head, &columns, scale)
    } else {
        None
    };
    let rows = match rows {
        Some(rows) => rows?,
        None => read_rows_serial(lines, text, &head, &mut columns, scale)?,
    };
    finish(head, rows)
}

/// The header lines, checked: `MARKER_NAMES` and `FREQUENCY` present,
/// `NO_OF_MARKERS` equal to the names listed.
pub(super) struct Head {
    pub(super) entries: TsvHeader,
    pub(super) names: Vec<String>,
    pub(super) names_line: usize,
    pub(super) rate: f64,
    /// `NO_OF_FRAMES` and its line.
    pub(super) frames_claimed: Option<(usize, usize)>,
    /// The last header line (or leading blank line).
    pub(super) last_line: usize,
}

/// Reads the `KEY<TAB>values` lines at the top.
pub(super) fn read_header<'a, I>(
    lines: &mut std::iter::Peekable<I>,
    text: &str,
) -> Result<Head, ParseError>
where
    I: Iterator<Item = (usize, &'a str)>,
{
    let mut header: TsvHeader = Vec::new();
    let mut names: Option<(Vec<String>, usize)> = None;
    let mut rate: Option<f64> = None;
    let mut frames_claimed: Option<(usize, usize)> = None;
    let mut markers_claimed: Option<(usize, usize)> = None;
    let mut last_line = 0;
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
            "FREQUENCY" => rate = Some(frequency(&values, ln)?),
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
    Ok(Head {
        entries: header,
        names,
        names_line,
        rate,
        frames_claimed,
        last_line,
    })
}

/// `FREQUENCY`'s value: a plausible rate.
fn frequency(values: &[String], ln: usize) -> Result<f64, ParseError> {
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
    Ok(r)
}

/// Where the coordinates start in a row and which leading columns are the
/// frame number and the time (from the column header, else from the first
/// row's field count).
#[derive(Default, Clone, Copy)]
pub(super) struct Columns {
    lead: Option<usize>,
    frame: Option<usize>,
    time: Option<usize>,
}

/// The optional column header (`Frame  Time  a X  a Y  a Z ...`), checked
/// against the marker names.
pub(super) fn read_column_header<'a, I>(
    lines: &mut std::iter::Peekable<I>,
    names: &[String],
) -> Result<Columns, ParseError>
where
    I: Iterator<Item = (usize, &'a str)>,
{
    let width = 3 * names.len();
    let mut columns = Columns::default();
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
            columns.frame = fields[..l].iter().position(|f| f.trim() == "Frame");
            columns.time = fields[..l].iter().position(|f| f.trim() == "Time");
            columns.lead = Some(l);
        }
    }
    Ok(columns)
}

/// Older exports' gap code (`0 0 0`) only where the data rows never say `nan`: whether
/// one of `lines` says it. (A line without an `n` has no `nan`: most lines are skipped
/// without splitting.)
pub(super) fn says_nan<'a>(mut lines: impl Iterator<Item = (usize, &'a str)>) -> bool {
    lines.any(|(_, line)| {
        line.as_bytes().iter().any(|&b| b == b'n' || b == b'N')
            && line
                .split('\t')
                .any(|f| f.trim().eq_ignore_ascii_case("nan"))
    })
}

/// Every frame row of `lines` (the lines after the column header of `text`), in this thread.
fn read_rows_serial<'a>(
    lines: impl Iterator<Item = (usize, &'a str)> + Clone,
    text: &str,
    head: &Head,
    columns: &mut Columns,
    scale: f64,
) -> Result<Rows, ParseError> {
    let zero_is_missing = !says_nan(lines.clone());
    let width = 3 * head.names.len();
    let mut rows = Rows {
        samples: Vec::with_capacity(
            text::line_bound(text).min(text.len() / (2 * width + 1).max(1) + 1) * head.names.len(),
        ),
        count: 0,
        first_frame: UNNUMBERED_FIRST_FRAME,
        zero_gaps: 0,
        last_line: head.last_line,
    };
    let mut first_time = None;
    read_rows(
        lines,
        head,
        columns,
        zero_is_missing,
        scale,
        &mut rows,
        &mut first_time,
    )?;
    Ok(rows)
}

/// The lines of a chunk of the data rows: its text (without the `\n` that ends it, but
/// the last chunk's) and its first line's number.
pub(super) fn chunk_lines(
    chunk: &str,
    first_line: usize,
) -> impl Iterator<Item = (usize, &str)> + Clone {
    text::lines(chunk).map(move |(i, l)| (first_line + i - 1, l))
}

/// `rest` cut into about `n` chunks of about equal size, each just after a `\n` and without
/// the `\n` that ends it (the last chunk: to the end); `None` when there is no cut.
fn split_rows(rest: &str, n: usize) -> Option<Vec<&str>> {
    // Chunk boundaries: just after a `\n`, at about every len / n bytes.
    let bytes = rest.as_bytes();
    let mut cuts = vec![0];
    for i in 1..n {
        let from = (rest.len() * i / n).max(*cuts.last()?);
        match bytes[from..].iter().position(|&b| b == b'\n') {
            Some(p) if from + p + 1 < rest.len() => cuts.push(from + p + 1),
            _ => break,
        }
    }
    cuts.dedup();
    let chunks: Vec<&str> = (0..cuts.len())
        .map(|i| match cuts.get(i + 1) {
            // Without its final `\n`: its lines are the file's.
            Some(&end) => &rest[cuts[i]..end - 1],
            None => &rest[cuts[i]..],
        })
        .collect();
    Some(chunks)
}

/// The serial reading's state after the first row of `rest` (from line `first_line`): the
/// leading columns, the first frame number and time; `None` when that row cannot be read.
fn first_row_state(
    rest: &str,
    first_line: usize,
    head: &Head,
    columns: &Columns,
) -> Option<(Columns, u64, Option<f64>)> {
    let width = 3 * head.names.len();
    let mut columns = *columns;
    let (ln, line) = chunk_lines(rest, first_line).find(|(_, l)| !l.trim().is_empty())?;
    let mut fields: Vec<&str> = line.split('\t').collect();
    text::trim_trailing_empty(&mut fields);
    let l = row_lead(&mut columns, fields.len(), width, ln).ok()?;
    if fields.len() != l + width {
        return None;
    }
    let (mut first_frame, mut first_time) = (UNNUMBERED_FIRST_FRAME, None);
    if let Some(c) = columns.frame {
        first_frame = fields[c].trim().parse::<u64>().ok()?;
        if let Some(t) = columns.time {
            first_time = Some(text::number(fields[t], ln, t + 1).ok()?);
        }
    }
    Some((columns, first_frame, first_time))
}

/// Every frame row of `rest` (the data rows, from line `first_line`) read in `n` chunks of
/// about equal size on threads of their own, each exactly as the serial loop reads it
/// after the rows before it: the chunks' rows, `nan`s and line numbers are counted first
/// (in parallel), and the first row's frame number, time and field count read here give
/// every chunk the state the serial loop would have at its start. The first error is the
/// first chunk's that has one (the rows before it read without error). `None` when the
/// first row cannot be read here (the serial loop then reports its error).
fn read_rows_parallel(
    rest: &str,
    first_line: usize,
    n: usize,
    head: &Head,
    columns: &Columns,
    scale: f64,
) -> Option<Result<Rows, ParseError>> {
    let chunks = split_rows(rest, n)?;
    if chunks.len() < 2 {
        return None;
    }
    // Per chunk: its lines, its frame rows and whether it says `nan`.
    let counts: Vec<(usize, usize, bool)> = crate::parts::map_items(&chunks, |c| {
        let lines = c.bytes().filter(|&b| b == b'\n').count() + 1;
        let rows = c.split('\n').filter(|l| !l.trim().is_empty()).count();
        (lines, rows, says_nan(text::lines(c)))
    });
    let zero_is_missing = !counts.iter().any(|c| c.2);
    let (columns, first_frame, first_time) = first_row_state(rest, first_line, head, columns)?;
    // Each chunk from its first line and row on.
    let mut starts = Vec::with_capacity(chunks.len());
    let (mut line_no, mut row) = (first_line, 0);
    for &(lines, rows, _) in &counts {
        starts.push((line_no, row));
        line_no += lines;
        row += rows;
    }
    let jobs: Vec<_> = chunks.iter().zip(&starts).zip(&counts).collect();
    let results: Vec<Result<Rows, ParseError>> =
        crate::parts::map_items(&jobs, |&((c, &(line_no, row)), &(_, rows_here, _))| {
            let mut columns = columns;
            let mut rows = Rows {
                samples: Vec::with_capacity(rows_here * head.names.len()),
                count: row,
                first_frame,
                zero_gaps: 0,
                last_line: 0,
            };
            // The serial loop's first time, once its first row was read.
            let mut t0 = if row > 0 { first_time } else { None };
            read_rows(
                chunk_lines(c, line_no),
                head,
                &mut columns,
                zero_is_missing,
                scale,
                &mut rows,
                &mut t0,
            )
            .map(|()| rows)
        });
    let mut all = Rows {
        samples: Vec::with_capacity(row * head.names.len()),
        count: 0,
        first_frame,
        zero_gaps: 0,
        last_line: head.last_line,
    };
    for r in results {
        let r = match r {
            Ok(r) => r,
            Err(e) => return Some(Err(e)),
        };
        if r.count > all.count {
            all.last_line = r.last_line;
        }
        all.count = r.count;
        all.zero_gaps += r.zero_gaps;
        all.samples.extend_from_slice(&r.samples);
    }
    if all.count == 0 {
        all.first_frame = 0;
    }
    Some(Ok(all))
}

/// The first frame number of a file whose rows have no `Frame` column (QTM's "Export time
/// data for every frame" off): QTM numbers a take's frames from 1, as its `Frame` column
/// does.
pub(super) const UNNUMBERED_FIRST_FRAME: u64 = 1;

/// The frame rows read so far.
pub(super) struct Rows {
    pub(super) samples: Vec<Sample>,
    pub(super) count: usize,
    pub(super) first_frame: u64,
    pub(super) zero_gaps: usize,
    pub(super) last_line: usize,
}

/// Reads every frame row: field count, frame number and time checked,
/// then the triples.
pub(super) fn read_rows<'a>(
    lines: impl Iterator<Item = (usize, &'a str)>,
    head: &Head,
    columns: &mut Columns,
    zero_is_missing: bool,
    scale: f64,
    rows: &mut Rows,
    first_time: &mut Option<f64>,
) -> Result<(), ParseError> {
    let width = 3 * head.names.len();
    let mut fields: Vec<&str> = Vec::with_capacity(width + 3);
    for (ln, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        fields.clear();
        fields.extend(line.split('\t'));
        text::trim_trailing_empty(&mut fields);
        let l = row_lead(columns, fields.len(), width, ln)?;
        if fields.len() != l + width {
            return Err(ParseError::new(
                ln,
                ParseErrorKind::FieldCount {
                    expected: l + width,
                    found: fields.len(),
                },
            ));
        }
        if let Some(c) = columns.frame {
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
            if rows.count == 0 {
                rows.first_frame = number;
            } else {
                text::check_frame_number(number, rows.first_frame, rows.count, ln)?;
            }
            // The Time column (when there is one) follows the frame numbers.
            if let Some(t) = columns.time {
                text::check_time(fields[t], rows.count, head.rate, first_time, ln, t + 1)?;
            }
        }
        for (i, name) in head.names.iter().enumerate() {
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
                rows.zero_gaps += 1;
            }
            rows.samples.push(s);
        }
        rows.count += 1;
        rows.last_line = ln;
    }
    Ok(())
}

/// The number of leading columns: from the column header, else from the
/// first row (0 or 2: frame and time).
fn row_lead(
    columns: &mut Columns,
    fields: usize,
    width: usize,
    ln: usize,
) -> Result<usize, ParseError> {
    if let Some(l) = columns.lead {
        return Ok(l);
    }
    let l = fields.saturating_sub(width);
    if fields < width || l > 2 {
        return Err(ParseError::new(
            ln,
            ParseErrorKind::FieldCount {
                expected: width + 2,
                found: fields,
            },
        ));
    }
    if l == 2 {
        columns.frame = Some(0);
        columns.time = Some(1);
    }
    columns.lead = Some(l);
    Ok(l)
}
