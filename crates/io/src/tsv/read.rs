//! The TSV reader: header lines, the optional column header, the frame rows.

use handpose_markers::{LengthUnit, MarkerSequence, Sample};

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

/// Parses TSV text with its header; `units` overrides the unit of the
/// coordinates (QTM writes mm and does not say).
pub fn parse_file(text: &str, units: Option<LengthUnit>) -> Result<TsvFile, ParseError> {
    let scale = units.map_or(1.0, LengthUnit::to_mm);
    let mut lines = text::lines(text).peekable();
    let head = read_header(&mut lines, text)?;
    let width = 3 * head.names.len();
    let mut columns = read_column_header(&mut lines, &head.names)?;
    // Older exports' gap code (`0 0 0`) only where the data rows never say `nan`.
    // (A line without an `n` has no `nan`: most lines are skipped without splitting.)
    let zero_is_missing = !lines.clone().any(|(_, line)| {
        line.as_bytes().iter().any(|&b| b == b'n' || b == b'N')
            && line
                .split('\t')
                .any(|f| f.trim().eq_ignore_ascii_case("nan"))
    });
    let mut rows = Rows {
        samples: Vec::with_capacity(
            text::line_bound(text).min(text.len() / (2 * width + 1).max(1) + 1) * head.names.len(),
        ),
        count: 0,
        first_frame: 0,
        zero_gaps: 0,
        last_line: head.last_line,
    };
    read_rows(
        lines,
        &head,
        &mut columns,
        zero_is_missing,
        scale,
        &mut rows,
    )?;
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
    sequence.set_first_frame_in_file(rows.first_frame);
    Ok(TsvFile {
        header: head.entries,
        sequence,
        zero_gaps: rows.zero_gaps,
    })
}

/// The header lines, checked: `MARKER_NAMES` and `FREQUENCY` present,
/// `NO_OF_MARKERS` equal to the names listed.
struct Head {
    entries: TsvHeader,
    names: Vec<String>,
    names_line: usize,
    rate: f64,
    /// `NO_OF_FRAMES` and its line.
    frames_claimed: Option<(usize, usize)>,
    /// The last header line (or leading blank line).
    last_line: usize,
}

/// Reads the `KEY<TAB>values` lines at the top.
fn read_header<'a, I>(lines: &mut std::iter::Peekable<I>, text: &str) -> Result<Head, ParseError>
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
#[derive(Default)]
struct Columns {
    lead: Option<usize>,
    frame: Option<usize>,
    time: Option<usize>,
}

/// The optional column header (`Frame  Time  a X  a Y  a Z ...`), checked
/// against the marker names.
fn read_column_header<'a, I>(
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

/// The frame rows read so far.
struct Rows {
    samples: Vec<Sample>,
    count: usize,
    first_frame: u64,
    zero_gaps: usize,
    last_line: usize,
}

/// Reads every frame row: field count, frame number and time checked,
/// then the triples.
fn read_rows<'a>(
    lines: impl Iterator<Item = (usize, &'a str)>,
    head: &Head,
    columns: &mut Columns,
    zero_is_missing: bool,
    scale: f64,
    rows: &mut Rows,
) -> Result<(), ParseError> {
    let width = 3 * head.names.len();
    let mut first_time: Option<f64> = None;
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
                text::check_time(fields[t], rows.count, head.rate, &mut first_time, ln, t + 1)?;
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
