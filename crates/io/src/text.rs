//! Helpers shared by the text readers and writers (crate-private).

use std::fmt::Write as _;

use handpose_markers::Sample;

use crate::error::{ParseError, ParseErrorKind, quote};

/// Checks UTF-8 and strips a byte-order mark; the error names the line of the
/// first invalid byte.
pub(crate) fn utf8(bytes: &[u8]) -> Result<&str, ParseError> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    std::str::from_utf8(bytes).map_err(|e| {
        let good = &bytes[..e.valid_up_to()];
        let line = 1 + good.iter().filter(|&&b| b == b'\n').count();
        ParseError::new(
            line,
            ParseErrorKind::Unexpected {
                expected: "utf-8 text".into(),
                found: format!("invalid byte at offset {}", e.valid_up_to()),
            },
        )
    })
}

/// Lines with 1-based numbers, without their `\n` / `\r\n` ending.
pub(crate) fn lines(text: &str) -> impl Iterator<Item = (usize, &str)> + Clone {
    text.split('\n')
        .enumerate()
        .map(|(i, l)| (i + 1, l.strip_suffix('\r').unwrap_or(l)))
}

/// Drops empty fields at the end (the trailing tabs of QTM and TRC files).
pub(crate) fn trim_trailing_empty(fields: &mut Vec<&str>) {
    while fields.last().is_some_and(|f| f.trim().is_empty()) {
        fields.pop();
    }
}

/// A field that must be a finite number.
pub(crate) fn number(field: &str, line: usize, column: usize) -> Result<f64, ParseError> {
    let t = field.trim();
    match t.parse::<f64>() {
        Ok(v) if v.is_finite() => Ok(v),
        parsed => Err(not_finite(t, parsed.is_ok(), line, column)),
    }
}

/// The error of field `t` (trimmed), which is not a finite number: a number that is not
/// finite (`parsed`), or no number at all.
#[cold]
fn not_finite(t: &str, parsed: bool, line: usize, column: usize) -> ParseError {
    let found = quote(t);
    ParseError::new(
        line,
        if parsed {
            ParseErrorKind::NonFinite { column, found }
        } else {
            ParseErrorKind::BadNumber { column, found }
        },
    )
}

const POW10: [f64; 16] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
];

/// A plain decimal field (`-123.456`, at most 15 digits) as its sign, its digits as an
/// integer `m` (exact, below 2^53) and the count `k` of digits after the point: the value
/// is `±m / 10^k`. `None` for anything else (exponents, `nan`, a sign `+`, more digits).
fn plain_decimal(t: &str) -> Option<(bool, u64, usize)> {
    let b = t.as_bytes();
    let (neg, digits) = match b.first() {
        Some(b'-') => (true, &b[1..]),
        _ => (false, b),
    };
    let mut m: u64 = 0;
    let mut count = 0usize;
    let mut frac: Option<usize> = None;
    for (i, &c) in digits.iter().enumerate() {
        match c {
            b'0'..=b'9' if count < 15 => {
                m = m * 10 + u64::from(c - b'0');
                count += 1;
            }
            b'.' if frac.is_none() && i > 0 && i + 1 < digits.len() => frac = Some(i),
            _ => return None,
        }
    }
    (count > 0).then(|| (neg, m, frac.map_or(0, |i| digits.len() - i - 1)))
}

/// Parses a field as `str::parse::<f64>` does, quickly for the plain decimals of marker
/// files (`-123.456`): with at most 15 digits the digits are an exact integer `m` below
/// 2^53 and `10^k` is exact, so `m / 10^k` is the correctly rounded value that the parser
/// gives. Anything else (exponents, `nan`, a sign `+`, more digits) goes to `str::parse`.
pub(crate) fn parse_f64(t: &str) -> Result<f64, std::num::ParseFloatError> {
    parse_f64_scaled(t, 1.0)
}

/// [`parse_f64`] times `scale`; for a scale of 10, 100 or 1000 (cm, m to mm) the value
/// nearest the decimal with its point moved, as `str::parse` gives for the field written
/// in mm (`0.16139` m → `161.39`, not the product's `161.39000000000001`).
pub(crate) fn parse_f64_scaled(t: &str, scale: f64) -> Result<f64, std::num::ParseFloatError> {
    let shift = [1.0, 10.0, 100.0, 1000.0].iter().position(|&s| s == scale);
    let Some(shift) = shift else {
        return parse_f64(t).map(|v| v * scale);
    };
    if let Some((neg, m, k)) = plain_decimal(t) {
        // Both factors exact: one rounding of the exact decimal, as `str::parse` makes.
        let v = if k >= shift {
            m as f64 / POW10[k - shift]
        } else {
            m as f64 * POW10[shift - k]
        };
        return Ok(if neg { -v } else { v });
    }
    // Otherwise the shift goes into the field's exponent (`1.6139e-1` → `1.6139e2`).
    let v: f64 = t.parse()?;
    if shift == 0 || !v.is_finite() {
        return Ok(v * scale);
    }
    let (mantissa, exp) = match t.find(['e', 'E']) {
        Some(i) => (&t[..i], t[i + 1..].parse::<i32>().ok()),
        None => (t, Some(0)),
    };
    Ok(exp
        .and_then(|e| format!("{mantissa}e{}", e + shift as i32).parse().ok())
        .unwrap_or(v * scale))
}

/// A coordinate that may be missing: `Ok(None)` for NaN (or, with
/// `empty_is_missing`, an empty field); times `scale` ([`parse_f64_scaled`]).
fn coordinate(
    field: &str,
    line: usize,
    column: usize,
    empty_is_missing: bool,
    scale: f64,
) -> Result<Option<f64>, ParseError> {
    let t = field.trim();
    if empty_is_missing && t.is_empty() {
        return Ok(None);
    }
    match parse_f64_scaled(t, scale) {
        Ok(v) if v.is_finite() => Ok(Some(v)),
        Ok(v) if v.is_nan() => Ok(None),
        parsed => Err(not_finite(t, parsed.is_ok(), line, column)),
    }
}

/// Parses an x, y, z triple: all missing gives `None`, some missing is an error.
/// `first_column` is the 1-based column of x. Values are multiplied by `scale`.
pub(crate) fn triple(
    fields: [&str; 3],
    line: usize,
    first_column: usize,
    empty_is_missing: bool,
    zero_is_missing: bool,
    scale: f64,
    marker: &str,
) -> Result<Sample, ParseError> {
    let x = coordinate(fields[0], line, first_column, empty_is_missing, scale)?;
    let y = coordinate(fields[1], line, first_column + 1, empty_is_missing, scale)?;
    let z = coordinate(fields[2], line, first_column + 2, empty_is_missing, scale)?;
    match (x, y, z) {
        (Some(x), Some(y), Some(z)) => {
            if zero_is_missing && x == 0.0 && y == 0.0 && z == 0.0 {
                Ok(None)
            } else {
                Ok(Some([x, y, z]))
            }
        }
        (None, None, None) => Ok(None),
        _ => Err(ParseError::new(
            line,
            ParseErrorKind::PartialSample {
                marker: marker.to_string(),
            },
        )),
    }
}

/// Appends a float in Rust's shortest round-trip form.
pub(crate) fn push_f64(buf: &mut String, v: f64) {
    crate::float::push_display(buf, v);
}

/// How [`write_frame_rows`] writes a row.
pub(crate) struct RowStyle {
    /// Decimals of the time column, or `None` for shortest round-trip.
    pub time_decimals: Option<usize>,
    /// The cells written for a missing sample (with their leading separators).
    pub missing: &'static str,
    /// The line ending.
    pub eol: &'static str,
}

/// Frames of rows worth a thread of their own (about 0.1 MB of text).
pub(crate) const ROWS_PER_PART: usize = 256;

/// Writes one tab-separated row per frame after what `buf` already holds: the frame number
/// (`first` + index), the time, then x, y, z of every marker (full precision) or
/// `style.missing`. The rows are rendered in consecutive parts on threads of their own
/// ([`parts`](crate::parts)), each part the rows the serial loop renders for its frames;
/// then written in order.
pub(crate) fn write_frame_rows(
    w: &mut dyn std::io::Write,
    buf: String,
    seq: &handpose_markers::MarkerSequence,
    first: u64,
    style: &RowStyle,
) -> std::io::Result<()> {
    w.write_all(buf.as_bytes())?;
    let parts = crate::parts::map(seq.frame_count(), ROWS_PER_PART, |frames| {
        let mut part = String::with_capacity(frames.len() * row_bytes(seq.marker_count()));
        for f in frames {
            push_frame_row(
                &mut part,
                first + f as u64,
                seq.time_s(f),
                seq.frame(f),
                style,
            );
        }
        part
    });
    for part in &parts {
        w.write_all(part.as_bytes())?;
    }
    Ok(())
}

/// A guess at a frame row's length with `markers` markers (a reservation, not a bound).
pub(crate) fn row_bytes(markers: usize) -> usize {
    24 + 3 * 9 * markers
}

/// One row of [`write_frame_rows`]: the frame `number`, the time `time_s`, the samples of
/// `frame`.
pub(crate) fn push_frame_row(
    buf: &mut String,
    number: u64,
    time_s: f64,
    frame: &[handpose_markers::Sample],
    style: &RowStyle,
) {
    let _ = write!(buf, "{number}\t");
    match style.time_decimals {
        Some(d) => {
            let _ = write!(buf, "{:.*}", d, time_s);
        }
        None => push_f64(buf, time_s),
    }
    for s in frame {
        match s {
            Some(p) => {
                for v in p {
                    buf.push('\t');
                    push_f64(buf, *v);
                }
            }
            None => buf.push_str(style.missing),
        }
    }
    buf.push_str(style.eol);
}

/// Number of lines an input can hold at most (for bounded reservations).
pub(crate) fn line_bound(text: &str) -> usize {
    text.as_bytes().iter().filter(|&&b| b == b'\n').count() + 1
}

/// Checks that a row's frame number is the first one plus the row index.
pub(crate) fn check_frame_number(
    number: u64,
    first: u64,
    row: usize,
    line: usize,
) -> Result<(), ParseError> {
    let want = first.saturating_add(row as u64);
    if number != want {
        return Err(ParseError::new(
            line,
            ParseErrorKind::Unexpected {
                expected: format!(
                    "frame number {want} (frames follow each other; a skipped or repeated frame would shift the time base)"
                ),
                found: number.to_string(),
            },
        ));
    }
    Ok(())
}

/// Checks that a row's time is the first row's time plus `row / rate`, to
/// within half a frame period. `first` holds the first row's time once seen.
pub(crate) fn check_time(
    field: &str,
    row: usize,
    rate: f64,
    first: &mut Option<f64>,
    line: usize,
    column: usize,
) -> Result<(), ParseError> {
    let t = number(field, line, column)?;
    let t0 = *first.get_or_insert(t);
    let want = t0 + row as f64 / rate;
    if (t - want).abs() > 0.5 / rate {
        return Err(ParseError::new(
            line,
            ParseErrorKind::Unexpected {
                expected: format!("time {} (row {row} at {rate} Hz)", crate::short_f64(want)),
                found: quote(field.trim()),
            },
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{RowStyle, parse_f64, parse_f64_scaled, push_frame_row, write_frame_rows};
    use handpose_markers::MarkerSequence;
    use proptest::prelude::*;

    #[test]
    fn rows_rendered_in_parts_are_the_serial_rows() {
        let mut seq = MarkerSequence::new(vec!["a".into(), "b".into(), "c".into()], 120.0).unwrap();
        for f in 0..5001 {
            let v = f as f64 / 7.0;
            let b = (f % 11 != 0).then_some([v, -v * 1e-7, 1e17 + v]);
            seq.push_frame(&[Some([v, 0.1, -3.0]), b, None]).unwrap();
        }
        let style = RowStyle {
            time_decimals: None,
            missing: "\t\t\t",
            eol: "\t\n",
        };
        let mut serial = String::from("head\n");
        for (f, frame) in seq.frames().enumerate() {
            push_frame_row(&mut serial, 7 + f as u64, seq.time_s(f), frame, &style);
        }
        let mut out = Vec::new();
        write_frame_rows(&mut out, "head\n".into(), &seq, 7, &style).unwrap();
        assert!(
            crate::parts::count(seq.frame_count(), super::ROWS_PER_PART) > 1
                || crate::parts::threads() == 1
        );
        assert_eq!(String::from_utf8(out).unwrap(), serial);
    }

    fn same(t: &str) {
        let (a, b) = (parse_f64(t), t.parse::<f64>());
        match (a, b) {
            (Ok(a), Ok(b)) => assert_eq!(a.to_bits(), b.to_bits(), "{t:?}"),
            (Err(_), Err(_)) => {}
            (a, b) => panic!("{t:?}: {a:?} vs {b:?}"),
        }
    }

    #[test]
    fn a_field_in_metres_or_centimetres_reads_as_the_same_decimal_in_mm() {
        for (t, scale, mm) in [
            ("0.161390", 1000.0, "161.39"),
            ("-0.000001", 1000.0, "-0.001"),
            ("12", 1000.0, "12000"),
            ("1.5", 10.0, "15"),
            ("0.3", 100.0, "30"),
            ("1.61390e-1", 1000.0, "161.39"),
            ("+0.16139", 1000.0, "161.39"),
            ("123.456789012345", 1000.0, "123456.789012345"),
        ] {
            let v = parse_f64_scaled(t, scale).unwrap();
            assert_eq!(
                v.to_bits(),
                mm.parse::<f64>().unwrap().to_bits(),
                "{t} × {scale}"
            );
        }
        // Inches and millimetres multiply as before; NaN stays NaN.
        assert_eq!(parse_f64_scaled("2", 25.4).unwrap(), 50.8);
        assert_eq!(parse_f64_scaled("110.406", 1.0).unwrap(), 110.406);
        assert!(parse_f64_scaled("NaN", 1000.0).unwrap().is_nan());
        assert!(parse_f64_scaled("x1", 1000.0).is_err());
    }

    proptest! {
        #[test]
        fn metres_read_as_the_millimetre_decimal(m in 0u64..1_000_000_000_000, k in 0usize..10) {
            let t = format!("{}", m as f64 / 10f64.powi(k as i32));
            let mm: f64 = format!("{t}e3").parse().unwrap();
            prop_assert_eq!(parse_f64_scaled(&t, 1000.0).unwrap().to_bits(), mm.to_bits());
        }
    }

    #[test]
    fn plain_and_odd_fields_parse_as_str_parse_does() {
        for t in [
            "0",
            "-0",
            "-0.000",
            "110.406",
            "161.390",
            "-12.5",
            "1.",
            ".5",
            "-.5",
            ".",
            "-",
            "",
            "+1.5",
            "1e3",
            "nan",
            "NaN",
            "inf",
            "1.2.3",
            "12a",
            "0.000000000000001",
            "123456789012345",
            "1234567890123456",
            "99999999999999.9",
            "0.1",
            "9007199254740993",
            " 1.5",
            "1,5",
        ] {
            same(t);
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]

        /// Decimals of every length around the 15-digit fast path, both signs.
        #[test]
        fn decimals_parse_as_str_parse_does(int in 0u64..10_000_000_000, frac in 0u64..10_000_000_000, places in 0usize..11, neg in any::<bool>()) {
            let f = format!("{frac:010}");
            let t = if places == 0 {
                format!("{}{int}", if neg { "-" } else { "" })
            } else {
                format!("{}{int}.{}", if neg { "-" } else { "" }, &f[..places])
            };
            same(&t);
        }
    }
}
