//! The long marker CSV of the command-line contract.
//!
//! ```text
//! frame,time_s,marker,x_mm,y_mm,z_mm
//! 0,0,tip,1.5,2,3
//! 0,0,base,,,
//! 1,0.01,tip,1.6,2,3
//! 1,0.01,base,4,5,6
//! ```
//!
//! One row per frame and marker, frames 0-based and in order, x, y, z empty
//! where the marker is missing (`nan` is accepted as missing too). An
//! optional seventh column `status` gives each sample's provenance:
//! `observed` (measured), `filled` (computed: gap-filled or predicted) or
//! `missing` (x, y, z empty); `predicted` is read as `filled`, so the
//! `markers.csv` that `handpose track` writes is a marker file too. Frame 0
//! lists every marker; every later frame lists the same markers (in any
//! order) exactly once. The rate is recovered from `time_s` (`frame / rate`)
//! and each row's time is checked against it to within half a frame; a file
//! with a single frame has no recoverable rate and reads at 100 Hz. Values
//! are mm (a units override rescales them). `first_frame_in_file` is the first
//! row's frame number (0).
//!
//! The writer writes exactly this, floats in Rust's shortest round-trip form,
//! with the `status` column when (and only when) some sample is computed.

use std::collections::HashMap;
use std::io::Write;

use handpose_markers::{LengthUnit, MarkerSequence, Sample};

use crate::error::{ParseError, ParseErrorKind, WriteError, quote};
use crate::text;

/// The header line, as the contract gives it.
pub const HEADER: [&str; 6] = ["frame", "time_s", "marker", "x_mm", "y_mm", "z_mm"];

/// The header with the provenance column.
pub const HEADER_WITH_STATUS: [&str; 7] = [
    "frame", "time_s", "marker", "x_mm", "y_mm", "z_mm", "status",
];

/// Rate used for a file with one frame (whose times cannot say the rate).
pub const SINGLE_FRAME_RATE_HZ: f64 = 100.0;

/// Parses long-CSV text into a marker sequence.
pub fn parse(text: &str) -> Result<MarkerSequence, ParseError> {
    parse_with(text.as_bytes(), None)
}

/// Parses long-CSV bytes into a marker sequence (mm).
pub fn from_bytes(bytes: &[u8]) -> Result<MarkerSequence, ParseError> {
    parse_with(bytes, None)
}

fn csv_error(e: csv::Error, line: usize) -> ParseError {
    let line = e.position().map_or(line, |p| p.line() as usize);
    let found = match e.kind() {
        csv::ErrorKind::Utf8 { .. } => "invalid utf-8".to_string(),
        _ => e.to_string(),
    };
    ParseError::new(
        line,
        ParseErrorKind::Unexpected {
            expected: "csv".into(),
            found,
        },
    )
}

/// Round a rate estimate to an integer when it is within rounding of one.
fn clean_rate(r: f64) -> f64 {
    let k = r.round();
    if k > 0.0 && (r - k).abs() <= 1e-6 * r {
        k
    } else {
        r
    }
}

/// Parses long-CSV bytes; `units` overrides the unit of the coordinates.
pub fn parse_with(bytes: &[u8], units: Option<LengthUnit>) -> Result<MarkerSequence, ParseError> {
    let scale = units.map_or(1.0, LengthUnit::to_mm);
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(bytes);
    let mut rec = csv::StringRecord::new();
    let mut line = 1usize;
    let with_status = read_header(&mut rdr, &mut rec)?;
    let width = if with_status { 7 } else { 6 };
    let mut take = Take {
        with_status,
        ..Take::default()
    };
    loop {
        let got = rdr.read_record(&mut rec).map_err(|e| csv_error(e, line))?;
        if !got {
            break;
        }
        line = rec.position().map_or(line + 1, |p| p.line() as usize);
        if rec.len() == 1 && rec[0].trim().is_empty() {
            continue;
        }
        if rec.len() != width {
            return Err(ParseError::new(
                line,
                ParseErrorKind::FieldCount {
                    expected: width,
                    found: rec.len(),
                },
            ));
        }
        let ftext = rec[0].trim();
        let frame: u64 = ftext.parse().map_err(|_| {
            ParseError::new(
                line,
                ParseErrorKind::Unexpected {
                    expected: "a 0-based frame number".into(),
                    found: quote(ftext),
                },
            )
        })?;
        let t = text::number(&rec[1], line, 2)?;
        let marker = rec[2].trim();
        let s = text::triple(
            [&rec[3], &rec[4], &rec[5]],
            line,
            4,
            true,
            false,
            scale,
            marker,
        )?;
        let is_filled = if with_status {
            status(&rec[6], s.is_some(), line)?
        } else {
            false
        };
        take.frame_row(frame, line)?;
        take.last_time = (frame, t, line);
        take.sample(marker, s, is_filled, line)?;
    }
    take.finish(line)
}

/// Reads the header row: `Ok(true)` when it has the `status` column.
fn read_header(
    rdr: &mut csv::Reader<&[u8]>,
    rec: &mut csv::StringRecord,
) -> Result<bool, ParseError> {
    let got = rdr.read_record(rec).map_err(|e| csv_error(e, 1))?;
    if !got {
        return Err(ParseError::new(
            0,
            ParseErrorKind::Empty {
                expected: "the header frame,time_s,marker,x_mm,y_mm,z_mm",
            },
        ));
    }
    let header: Vec<&str> = rec.iter().map(str::trim).collect();
    let with_status = header == HEADER_WITH_STATUS;
    if header != HEADER && !with_status {
        return Err(ParseError::new(
            1,
            ParseErrorKind::Unexpected {
                expected: format!("{} (and optionally ,status)", HEADER.join(",")),
                found: quote(&header.join(",")),
            },
        ));
    }
    Ok(with_status)
}

/// The take read so far: frame 0 names the markers, each later frame has
/// one row per marker in any order.
#[derive(Default)]
struct Take {
    with_status: bool,
    names: Vec<String>,
    index: HashMap<String, usize>,
    samples: Vec<Sample>,
    computed: Vec<bool>,
    /// Which markers the current frame has had a row for (frame >= 1).
    seen: Vec<bool>,
    seen_count: usize,
    current: Option<u64>,
    frame0_done: bool,
    /// Frame, time and line of the last row.
    last_time: (u64, f64, usize),
    /// The last row of every finished frame.
    times: Vec<(u64, f64, usize)>,
}

impl Take {
    /// A row of frame `frame`: frame 0 first, then the current frame or the
    /// next one once the current one has a row for every marker.
    fn frame_row(&mut self, frame: u64, line: usize) -> Result<(), ParseError> {
        match self.current {
            None => {
                if frame != 0 {
                    return Err(ParseError::new(
                        line,
                        ParseErrorKind::Unexpected {
                            expected: "frame 0 first".into(),
                            found: frame.to_string(),
                        },
                    ));
                }
                self.current = Some(0);
            }
            Some(c) if frame == c => {}
            Some(c) if frame == c + 1 => {
                if c == 0 {
                    self.frame0_done = true;
                    self.seen = vec![false; self.names.len()];
                } else if self.seen_count != self.names.len() {
                    let absent = self
                        .names
                        .iter()
                        .zip(&self.seen)
                        .find(|(_, s)| !**s)
                        .map_or(String::new(), |(n, _)| n.clone());
                    return Err(ParseError::new(
                        line,
                        ParseErrorKind::Unexpected {
                            expected: format!("a row for marker {absent:?} in frame {c}"),
                            found: format!("frame {frame}"),
                        },
                    ));
                }
                self.seen.iter_mut().for_each(|s| *s = false);
                self.seen_count = 0;
                self.current = Some(frame);
                let n = self.names.len();
                self.samples.extend(std::iter::repeat_n(None, n));
                if self.with_status {
                    self.computed.extend(std::iter::repeat_n(false, n));
                }
                self.times.push(self.last_time);
            }
            // A frame number going back: rows sorted by marker, or shuffled.
            Some(c) if frame < c => {
                return Err(ParseError::new(
                    line,
                    ParseErrorKind::Unexpected {
                        expected: format!("the rows in frame order (frame {c} or {} next)", c + 1),
                        found: format!("frame {frame} after frame {c}"),
                    },
                ));
            }
            Some(c) => {
                return Err(ParseError::new(
                    line,
                    ParseErrorKind::Unexpected {
                        expected: format!("frame {c} or {}", c + 1),
                        found: frame.to_string(),
                    },
                ));
            }
        }
        Ok(())
    }

    /// A marker's sample in the current frame: in frame 0 a new marker,
    /// later one listed in frame 0 and not seen yet in this frame.
    fn sample(
        &mut self,
        marker: &str,
        s: Sample,
        is_filled: bool,
        line: usize,
    ) -> Result<(), ParseError> {
        if !self.frame0_done {
            if marker.is_empty() || self.index.contains_key(marker) {
                let e = if marker.is_empty() {
                    handpose_markers::SequenceError::EmptyName(self.names.len())
                } else {
                    handpose_markers::SequenceError::DuplicateName(marker.to_string())
                };
                return Err(ParseError::new(line, ParseErrorKind::Sequence(e)));
            }
            self.index.insert(marker.to_string(), self.names.len());
            self.names.push(marker.to_string());
            self.samples.push(s);
            if self.with_status {
                self.computed.push(is_filled);
            }
            return Ok(());
        }
        let Some(&m) = self.index.get(marker) else {
            return Err(ParseError::new(
                line,
                ParseErrorKind::Unexpected {
                    expected: "a marker listed in frame 0".into(),
                    found: quote(marker),
                },
            ));
        };
        if self.seen[m] {
            return Err(ParseError::new(
                line,
                ParseErrorKind::Sequence(handpose_markers::SequenceError::DuplicateName(
                    marker.to_string(),
                )),
            ));
        }
        self.seen[m] = true;
        self.seen_count += 1;
        let base = self.samples.len() - self.names.len();
        self.samples[base + m] = s;
        if self.with_status {
            self.computed[base + m] = is_filled;
        }
        Ok(())
    }

    /// The sequence: the last frame complete, the rate from the last row's
    /// time, every frame's time on that rate.
    fn finish(mut self, line: usize) -> Result<MarkerSequence, ParseError> {
        let Some(last) = self.current else {
            return Err(ParseError::new(
                line,
                ParseErrorKind::Empty {
                    expected: "at least one frame row",
                },
            ));
        };
        if self.frame0_done && self.seen_count != self.names.len() {
            return Err(ParseError::new(
                line,
                ParseErrorKind::Unexpected {
                    expected: format!("a row for every marker in frame {last}"),
                    found: format!("{} of {}", self.seen_count, self.names.len()),
                },
            ));
        }
        self.times.push(self.last_time);
        let rate = rate_of(self.last_time)?;
        for &(f, t, l) in &self.times {
            if (t - f as f64 / rate).abs() > 0.5 / rate {
                return Err(ParseError::new(
                    l,
                    ParseErrorKind::Unexpected {
                        expected: format!("time_s {} (frame {f} at {rate} Hz)", f as f64 / rate),
                        found: t.to_string(),
                    },
                ));
            }
        }
        if self.with_status {
            MarkerSequence::from_samples_flagged(self.names, rate, self.samples, self.computed)
        } else {
            MarkerSequence::from_samples(self.names, rate, self.samples)
        }
        .map_err(|e| ParseError::new(1, ParseErrorKind::Sequence(e)))
    }
}

/// The rate from the last row (`time_s = frame / rate`): a plausible rate,
/// rounded to an integer within rounding of one; a single frame has
/// [`SINGLE_FRAME_RATE_HZ`].
fn rate_of((lf, lt, lline): (u64, f64, usize)) -> Result<f64, ParseError> {
    if lf == 0 {
        return Ok(SINGLE_FRAME_RATE_HZ);
    }
    let r = lf as f64 / lt;
    if !crate::plausible_rate(r) {
        return Err(ParseError::new(
            lline,
            ParseErrorKind::Unexpected {
                expected: format!(
                    "time_s increasing with frame (time_s = frame / rate, {})",
                    crate::RATE_RANGE_TEXT
                ),
                found: format!("time_s {} at frame {lf}", crate::short_f64(lt)),
            },
        ));
    }
    Ok(clean_rate(r))
}

/// The `status` cell: `Ok(true)` for a computed sample. `present`: x, y, z
/// are given (they must be for `observed` / `filled` and must not be for
/// `missing`).
fn status(cell: &str, present: bool, line: usize) -> Result<bool, ParseError> {
    let word = cell.trim();
    let (filled, wants_position) = match word {
        "observed" | "measured" => (false, true),
        "filled" | "predicted" | "computed" => (true, true),
        "missing" => (false, false),
        _ => {
            return Err(ParseError::new(
                line,
                ParseErrorKind::Unexpected {
                    expected: "status observed, filled, predicted or missing".into(),
                    found: quote(word),
                },
            ));
        }
    };
    if wants_position != present {
        return Err(ParseError::new(
            line,
            ParseErrorKind::Unexpected {
                expected: if present {
                    "empty x, y, z for status missing".into()
                } else {
                    format!("x, y, z for status {word}")
                },
                found: if present {
                    "a position".into()
                } else {
                    "empty cells".into()
                },
            },
        ));
    }
    Ok(filled)
}

/// Writes a sequence as long CSV (header, then one row per frame and marker).
pub fn write(w: &mut dyn Write, seq: &MarkerSequence) -> Result<(), WriteError> {
    let with_status = seq.any_computed();
    let mut head = csv_writer(Vec::new());
    let header: &[&str] = if with_status {
        &HEADER_WITH_STATUS
    } else {
        &HEADER
    };
    head.write_record(header).map_err(write_error)?;
    w.write_all(
        &head
            .into_inner()
            .map_err(|e| WriteError::Io(e.into_error()))?,
    )?;
    // The rows in consecutive parts of frames, each on a thread of its own: a record's
    // quoting depends on its fields alone, so the parts are the rows of one writer.
    let parts = crate::parts::map(seq.frame_count(), text::ROWS_PER_PART, |frames| {
        let mut wtr = csv_writer(Vec::with_capacity(frames.len() * seq.marker_count() * 48));
        write_rows(&mut wtr, seq, frames, with_status)?;
        wtr.into_inner().map_err(|e| WriteError::Io(e.into_error()))
    });
    for part in parts {
        w.write_all(&part?)?;
    }
    Ok(())
}

/// The writer of the long CSV's records (`\n` line ends).
fn csv_writer<W: Write>(w: W) -> csv::Writer<W> {
    csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(w)
}

/// A csv writer's error as a [`WriteError`].
fn write_error(e: csv::Error) -> WriteError {
    match e.into_kind() {
        csv::ErrorKind::Io(e) => WriteError::Io(e),
        other => WriteError::Io(std::io::Error::other(format!("{other:?}"))),
    }
}

/// The records of the frames `frames` of `seq`: one per marker and frame, with the
/// `status` column when `with_status`.
fn write_rows<W: Write>(
    wtr: &mut csv::Writer<W>,
    seq: &MarkerSequence,
    frames: std::ops::Range<usize>,
    with_status: bool,
) -> Result<(), WriteError> {
    let mut f_buf = String::new();
    let mut t_buf = String::new();
    let mut c = [String::new(), String::new(), String::new()];
    for f in frames {
        let frame = seq.frame(f);
        f_buf.clear();
        text::push_f64(&mut f_buf, f as f64);
        t_buf.clear();
        text::push_f64(&mut t_buf, seq.time_s(f));
        for (m, (name, s)) in seq.names().iter().zip(frame).enumerate() {
            for (k, cell) in c.iter_mut().enumerate() {
                cell.clear();
                if let Some(p) = s {
                    text::push_f64(cell, p[k]);
                }
            }
            let cells = [
                f_buf.as_bytes(),
                t_buf.as_bytes(),
                name.as_bytes(),
                c[0].as_bytes(),
                c[1].as_bytes(),
                c[2].as_bytes(),
            ];
            if with_status {
                let word: &[u8] = match (s, seq.is_computed(f, m)) {
                    (None, _) => b"missing",
                    (Some(_), true) => b"filled",
                    (Some(_), false) => b"observed",
                };
                let [a, b, c0, c1, c2, c3] = cells;
                wtr.write_record([a, b, c0, c1, c2, c3, word])
                    .map_err(write_error)?;
            } else {
                wtr.write_record(cells).map_err(write_error)?;
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_written_in_parts_are_one_writers_rows() {
        let names = vec!["a,b".to_string(), "c\"d".to_string(), "e".to_string()];
        let mut s = MarkerSequence::new(names, 100.0).unwrap();
        for f in 0..3001 {
            let v = f as f64 / 3.0;
            let b = (f % 13 != 0).then_some([v, -v, 1e-9 * v]);
            s.push_frame_flagged(&[Some([v, 1.0, 2.0]), b, None], &[f % 4 == 0, false, false])
                .unwrap();
        }
        let mut one = csv_writer(Vec::new());
        one.write_record(HEADER_WITH_STATUS).unwrap();
        write_rows(&mut one, &s, 0..s.frame_count(), true).unwrap();
        let serial = one.into_inner().unwrap();
        let mut out = Vec::new();
        write(&mut out, &s).unwrap();
        assert_eq!(
            String::from_utf8(out).unwrap(),
            String::from_utf8(serial).unwrap()
        );
    }

    const SMALL: &str = "frame,time_s,marker,x_mm,y_mm,z_mm\n\
        0,0,tip,1.5,2,3\n0,0,base,,,\n1,0.01,base,4,5,6\n1,0.01,tip,1.6,2,3\n";

    #[test]
    fn reads_small_file() {
        let s = parse(SMALL).unwrap();
        assert_eq!(s.names(), ["tip", "base"]);
        assert_eq!(s.rate_hz(), 100.0);
        assert_eq!(s.frame_count(), 2);
        assert_eq!(s.sample(0, 1), None);
        assert_eq!(s.sample(1, 1), Some([4.0, 5.0, 6.0]));
        assert_eq!(s.sample(1, 0), Some([1.6, 2.0, 3.0]));
    }

    #[test]
    fn round_trip_is_exact() {
        let names = vec!["a,b".to_string(), "c\"d".to_string()];
        let mut s = MarkerSequence::new(names, 30.0).unwrap();
        for f in 0..50 {
            let v = f as f64 / 7.0;
            s.push_frame(&[
                Some([v, -v, 1e-9 * v]),
                if f % 3 == 0 { None } else { Some([v; 3]) },
            ])
            .unwrap();
        }
        let mut out = Vec::new();
        write(&mut out, &s).unwrap();
        let back = from_bytes(&out).unwrap();
        assert_eq!(back, s);
    }

    #[test]
    fn status_column_carries_provenance() {
        let mut s = parse(SMALL).unwrap();
        let mut out = Vec::new();
        write(&mut out, &s).unwrap();
        assert!(out.starts_with(b"frame,time_s,marker,x_mm,y_mm,z_mm\n"));
        s.set_sample(0, 1, Some([4.0, 5.0, 6.5]), true).unwrap();
        out.clear();
        write(&mut out, &s).unwrap();
        let text = String::from_utf8(out.clone()).unwrap();
        assert!(text.starts_with("frame,time_s,marker,x_mm,y_mm,z_mm,status\n0,0,tip,1.5,2,3,observed\n0,0,base,4,5,6.5,filled\n"), "{text}");
        let back = from_bytes(&out).unwrap();
        assert_eq!(back, s);
        assert!(back.is_computed(0, 1) && !back.is_computed(1, 1));
        // The markers.csv of `track`.
        let track = "frame,time_s,marker,x_mm,y_mm,z_mm,status\n\
            0,0,tip,1,2,3,observed\n0,0,base,,,,missing\n\
            1,0.01,tip,1,2,3,predicted\n1,0.01,base,4,5,6,observed\n";
        let t = parse(track).unwrap();
        assert_eq!(t.sample(0, 1), None);
        assert!(t.is_computed(1, 0) && !t.is_computed(1, 1));
        for (bad, line) in [
            (track.replace("1,2,3,predicted", "1,2,3,guessed"), 4),
            (track.replace(",,,missing", ",,,observed"), 3),
            (track.replace("4,5,6,observed", "4,5,6,missing"), 5),
            (track.replace(",missing\n", "\n"), 3),
        ] {
            let e = parse(&bad).unwrap_err();
            assert_eq!(e.line, line, "{bad}: {e}");
        }
    }

    #[test]
    fn single_frame_reads_at_default_rate() {
        let s = parse("frame,time_s,marker,x_mm,y_mm,z_mm\n0,0,a,1,2,3\n").unwrap();
        assert_eq!(s.rate_hz(), SINGLE_FRAME_RATE_HZ);
        assert_eq!(s.frame_count(), 1);
    }

    #[test]
    fn errors() {
        let cases: [(&str, usize); 7] = [
            ("frame,time,marker,x,y,z\n", 1),
            ("frame,time_s,marker,x_mm,y_mm,z_mm\n1,0,a,1,2,3\n", 2),
            (
                "frame,time_s,marker,x_mm,y_mm,z_mm\n0,0,a,1,2,3\n0,0,a,1,2,3\n",
                3,
            ),
            (
                "frame,time_s,marker,x_mm,y_mm,z_mm\n0,0,a,1,2,3\n2,0.02,a,1,2,3\n",
                3,
            ),
            ("frame,time_s,marker,x_mm,y_mm,z_mm\n0,0,a,1,,3\n", 2),
            (
                "frame,time_s,marker,x_mm,y_mm,z_mm\n0,0,a,1,2,3\n0,0,b,1,2,3\n1,0.1,a,1,2,3\n2,0.2,a,1,2,3\n",
                5,
            ),
            ("frame,time_s,marker,x_mm,y_mm,z_mm\n0,0,a,1,2,inf\n", 2),
        ];
        for (text, line) in cases {
            let e = parse(text).unwrap_err();
            assert_eq!(e.line, line, "{text:?}: {e}");
        }
        let e = parse(
            "frame,time_s,marker,x_mm,y_mm,z_mm\n0,0,a,1,2,3\n1,0.01,a,1,2,3\n2,0.5,a,1,2,3\n",
        )
        .unwrap_err();
        assert!(matches!(e.kind, ParseErrorKind::Unexpected { .. }), "{e}");
    }
}
