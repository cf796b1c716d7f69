//! Fast float-to-text for the output writers, byte for byte what `core::fmt` writes.
//!
//! `core::fmt`'s shortest round-trip formatting was a quarter of the CPU of a `track` of the
//! real recording (docs/benchmarks.md). [`push_display`] and [`push_debug`] take the shortest
//! round-trip digits from the `ryu` crate and lay them out as Rust's `Display` (`{}`) and
//! `Debug` (`{:?}`) do; the tests pin the equality over arbitrary bit patterns.

use std::fmt::Write as _;

/// The shortest round-trip digits of a finite, non-zero `|v|` (no leading or trailing zero,
/// at most 17) and the decimal point's position: `|v| = 0.d₁d₂… × 10^point`.
struct Digits {
    bytes: [u8; 24],
    len: usize,
    point: i32,
}

impl Digits {
    fn of(v: f64) -> Self {
        let mut buf = ryu::Buffer::new();
        let s = buf.format_finite(v.abs()).as_bytes();
        // Ryu writes `int[.frac][e[-]exp]`: `0.000123`, `123.45`, `100.0`, `1.5e20`, `5e-324`.
        let (mantissa, exp) = match s.iter().position(|&b| b == b'e') {
            Some(i) => (&s[..i], parse_exp(&s[i + 1..])),
            None => (s, 0),
        };
        let int_len = mantissa
            .iter()
            .position(|&b| b == b'.')
            .unwrap_or(mantissa.len());
        let mut d = Digits {
            bytes: [0; 24],
            len: 0,
            point: exp + int_len as i32,
        };
        for &b in mantissa.iter().filter(|&&b| b != b'.') {
            if d.len == 0 && b == b'0' {
                // A leading zero (of `0.000123`) moves the point instead.
                d.point -= 1;
            } else {
                d.bytes[d.len] = b;
                d.len += 1;
            }
        }
        while d.len > 0 && d.bytes[d.len - 1] == b'0' {
            d.len -= 1;
        }
        d
    }

    /// Whether `|v|` may lie exactly halfway between these digits and their neighbour one
    /// unit in the last place away: the one case where ryu (ties to even) and `core::fmt`
    /// (ties away from zero) may pick different digits. With `|v| = m·2^e`, `m` odd, and
    /// the digits `D·10^k`, the halfway point `(2D ± 1)·5^k·2^(k−1)` has 2-adic valuation
    /// `k − 1`, so a tie needs `e = k − 1` — rare (e.g. 1262846880899946.25).
    fn may_be_a_tie(&self, v: f64) -> bool {
        odd_exponent(v) == self.point - self.len as i32 - 1
    }

    fn text(&self, range: std::ops::Range<usize>) -> &str {
        std::str::from_utf8(&self.bytes[range]).unwrap_or("")
    }

    /// Appends the digits in plain decimal, with at least `min_frac` fractional digits
    /// when the value is whole.
    fn push_plain(&self, buf: &mut String, min_frac: usize) {
        let n = self.len;
        if self.point <= 0 {
            buf.push_str("0.");
            push_zeros(buf, self.point.unsigned_abs() as usize);
            buf.push_str(self.text(0..n));
        } else if (self.point as usize) < n {
            let p = self.point as usize;
            buf.push_str(self.text(0..p));
            buf.push('.');
            buf.push_str(self.text(p..n));
        } else {
            buf.push_str(self.text(0..n));
            push_zeros(buf, self.point as usize - n);
            if min_frac > 0 {
                buf.push('.');
                push_zeros(buf, min_frac);
            }
        }
    }

    /// Appends the digits as `d[.ddd]e[-]x`, as `{:?}` writes very large or small values.
    fn push_exponent(&self, buf: &mut String) {
        buf.push_str(self.text(0..1));
        if self.len > 1 {
            buf.push('.');
            buf.push_str(self.text(1..self.len));
        }
        buf.push('e');
        push_i32(buf, self.point - 1);
    }
}

/// The exponent `e` of `|v| = m·2^e` with `m` odd (`v` finite, non-zero).
fn odd_exponent(v: f64) -> i32 {
    let bits = v.to_bits();
    let frac = bits & ((1 << 52) - 1);
    let biased = ((bits >> 52) & 0x7ff) as i32;
    let (m, e) = if biased == 0 {
        (frac, -1074)
    } else {
        (frac | (1 << 52), biased - 1075)
    };
    e + m.trailing_zeros() as i32
}

/// The fast path, for the usual magnitudes: from 1e-4 to below 1e16 ryu writes plain
/// decimal (`-123.45`, `0.00012`, `100.0`), which is already `{:?}`'s text, and `{}`'s
/// but for a final `.0`. `None` outside that range and for a possible tie (see
/// [`Digits::may_be_a_tie`]).
fn ryu_plain(v: f64, buf: &mut ryu::Buffer) -> Option<&str> {
    if !(1e-4..1e16).contains(&v.abs()) {
        return None;
    }
    let s = buf.format_finite(v);
    // The digits' last place, 10^k.
    let bytes = s.as_bytes();
    let frac_len = bytes.iter().rev().take_while(|&&b| b != b'.').count();
    let k = if frac_len == 1 && bytes[bytes.len() - 1] == b'0' {
        // `…00.0`: the last place is the integer part's last non-zero digit.
        let int = &bytes[..bytes.len() - 2];
        int.iter().rev().take_while(|&&b| b == b'0').count() as i32
    } else {
        -(frac_len as i32)
    };
    (odd_exponent(v) != k - 1).then_some(s)
}

/// The fastest path, for data with few decimals (a QTM export's `110.406`, a frame's time
/// `0.03`): `|v| = m / 10⁶` exactly as the reader would parse that decimal, with
/// `1e-4 ≤ |v| < 1e9`. Then the text is `m`'s digits with the point six places from the
/// right and the trailing zeros dropped: below 1e9 an ulp of `v` is under 10⁻⁶, so no other
/// decimal of six or fewer places reads back as `v`, and any shorter text that did would
/// be one of them — this is the shortest text, the one `core::fmt` and ryu write, and
/// there is no tie to break. Appends `-`, the integer part and, when the value is not
/// whole, `.` and the fraction; returns whether it did (`false`: nothing appended).
fn push_micro(buf: &mut String, v: f64) -> bool {
    let a = v.abs();
    if !(1e-4..1e9).contains(&a) {
        return false;
    }
    let m = (a * 1e6).round();
    // `m < 1e15 < 2^53` is exact, and the division rounds as parsing `m`e-6 does.
    if m / 1e6 != a {
        return false;
    }
    let m = m as u64;
    let (int, mut frac) = (m / 1_000_000, (m % 1_000_000) as u32);
    // 9 integer digits, the point and 6 fractional digits at most.
    let mut out = [0u8; 17];
    let mut n = 0;
    if v < 0.0 {
        out[n] = b'-';
        n += 1;
    }
    n += write_u64(&mut out[n..], int);
    if frac != 0 {
        out[n] = b'.';
        n += 1;
        let mut places = 6;
        while frac % 10 == 0 {
            frac /= 10;
            places -= 1;
        }
        for i in (0..places).rev() {
            out[n + i] = b'0' + (frac % 10) as u8;
            frac /= 10;
        }
        n += places;
    }
    buf.push_str(std::str::from_utf8(&out[..n]).unwrap_or(""));
    true
}

/// Writes `x` (below 10⁹) in decimal at the start of `out` and returns how many bytes.
fn write_u64(out: &mut [u8], mut x: u64) -> usize {
    let mut tmp = [0u8; 20];
    let mut i = tmp.len();
    loop {
        i -= 1;
        tmp[i] = b'0' + (x % 10) as u8;
        x /= 10;
        if x == 0 {
            break;
        }
    }
    let len = tmp.len() - i;
    out[..len].copy_from_slice(&tmp[i..]);
    len
}

fn parse_exp(s: &[u8]) -> i32 {
    let (neg, s) = match s.first() {
        Some(b'-') => (true, &s[1..]),
        _ => (false, s),
    };
    let e = s
        .iter()
        .fold(0i32, |acc, &b| acc * 10 + i32::from(b - b'0'));
    if neg { -e } else { e }
}

fn push_zeros(buf: &mut String, n: usize) {
    const ZEROS: &str = "0000000000000000000000000000000000000000000000000000000000000000";
    let mut n = n;
    while n > 0 {
        let k = n.min(ZEROS.len());
        buf.push_str(&ZEROS[..k]);
        n -= k;
    }
}

/// Appends a (small) exponent in decimal.
fn push_i32(buf: &mut String, e: i32) {
    if e < 0 {
        buf.push('-');
    }
    let u = e.unsigned_abs();
    if u >= 100 {
        buf.push(char::from(b'0' + (u / 100) as u8));
    }
    if u >= 10 {
        buf.push(char::from(b'0' + (u / 10 % 10) as u8));
    }
    buf.push(char::from(b'0' + (u % 10) as u8));
}

/// Appends `v` exactly as `write!(buf, "{}", v)` would: the shortest digits that read back
/// as `v`, in plain decimal (never an exponent), `-0` for negative zero, `NaN`, `inf`, `-inf`.
pub(crate) fn push_display(buf: &mut String, v: f64) {
    if !v.is_finite() {
        buf.push_str(if v.is_nan() {
            "NaN"
        } else if v > 0.0 {
            "inf"
        } else {
            "-inf"
        });
        return;
    }
    if push_micro(buf, v) {
        return;
    }
    if let Some(plain) = ryu_plain(v, &mut ryu::Buffer::new()) {
        buf.push_str(plain.strip_suffix(".0").unwrap_or(plain));
        return;
    }
    if v.is_sign_negative() {
        buf.push('-');
    }
    if v == 0.0 {
        buf.push('0');
        return;
    }
    let d = Digits::of(v);
    if d.may_be_a_tie(v) {
        let _ = write!(buf, "{}", v.abs());
    } else {
        d.push_plain(buf, 0);
    }
}

/// Appends `v` exactly as `write!(buf, "{:?}", v)` would: like [`push_display`] but with at
/// least one fractional digit (`1.0`, `-0.0`), and in exponent form (`1e16`, `1.5e-5`) when
/// `|v|` is below 1e-4 or from 1e16 on.
pub(crate) fn push_debug(buf: &mut String, v: f64) {
    if !v.is_finite() {
        push_display(buf, v);
        return;
    }
    if push_micro(buf, v) {
        if v.fract() == 0.0 {
            buf.push_str(".0");
        }
        return;
    }
    if let Some(plain) = ryu_plain(v, &mut ryu::Buffer::new()) {
        buf.push_str(plain);
        return;
    }
    if v.is_sign_negative() {
        buf.push('-');
    }
    if v == 0.0 {
        buf.push_str("0.0");
        return;
    }
    let d = Digits::of(v);
    if d.may_be_a_tie(v) {
        let _ = write!(buf, "{:?}", v.abs());
    } else if (1e-4..1e16).contains(&v.abs()) {
        d.push_plain(buf, 1);
    } else {
        d.push_exponent(buf);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn display(v: f64) -> String {
        let mut s = String::new();
        push_display(&mut s, v);
        s
    }

    fn debug(v: f64) -> String {
        let mut s = String::new();
        push_debug(&mut s, v);
        s
    }

    const EDGES: &[f64] = &[
        0.0,
        -0.0,
        1.0,
        -1.0,
        0.1,
        0.3,
        1.5,
        100.0,
        123.456,
        5e-324,
        -5e-324,
        f64::from_bits(0x000f_ffff_ffff_ffff), // the largest subnormal
        f64::MIN_POSITIVE,
        -f64::MIN_POSITIVE,
        1e-7,
        1e-5,
        1e-4,
        9.999999999999999e-5,
        0.001,
        1e15,
        9999999999999998.0,
        1e16,
        1.5e16,
        1e21,
        1e22,
        1e23,
        123456789012345680000.0,
        f64::MAX,
        f64::MIN,
        f64::EPSILON,
        f64::NAN,
        -f64::NAN,
        f64::INFINITY,
        f64::NEG_INFINITY,
        0.01,
        1.0 / 3.0,
        1152921504606846976.0,
        8.673617379884035e-19,
    ];

    #[test]
    fn edge_cases_match_core_fmt() {
        for &v in EDGES {
            assert_eq!(display(v), format!("{v}"), "{{}} of {v:e}");
            assert_eq!(debug(v), format!("{v:?}"), "{{:?}} of {v:e}");
        }
    }

    #[test]
    fn appends_after_what_the_buffer_holds() {
        let mut s = String::from("x\t");
        push_display(&mut s, 2.5);
        push_debug(&mut s, 3.0);
        assert_eq!(s, "x\t2.53.0");
    }

    #[test]
    fn powers_of_ten_and_their_neighbours_match() {
        for e in -325..=308 {
            let v: f64 = format!("1e{e}").parse().unwrap_or(0.0);
            for w in [
                v,
                f64::from_bits(v.to_bits() + 1),
                f64::from_bits(v.to_bits().saturating_sub(1)),
            ] {
                assert_eq!(display(w), format!("{w}"));
                assert_eq!(debug(w), format!("{w:?}"));
            }
        }
    }

    #[test]
    fn powers_of_two_and_their_neighbours_match() {
        for e in -1074..=1023 {
            let v = 2f64.powi(e.max(-1022)) * if e < -1022 { 2f64.powi(e + 1022) } else { 1.0 };
            for w in [
                v,
                f64::from_bits(v.to_bits() + 1),
                f64::from_bits(v.to_bits() - 1),
            ] {
                assert_eq!(display(w), format!("{w}"));
                assert_eq!(debug(w), format!("{w:?}"));
            }
        }
    }

    #[test]
    fn the_short_decimal_path_matches_core_fmt_at_its_edges() {
        for v in [
            1e-4f64,
            1.5e-4,
            0.000123,
            0.001,
            0.03,
            0.1,
            1.0,
            100.0,
            110.406,
            161.39,
            999_999_999.999_999,
            999_999_999.0,
            1e9,
            123_456.000_001,
            4_294_967_295.5,
            0.099_999_999_999_999_99,
        ] {
            for w in [
                v,
                -v,
                f64::from_bits(v.to_bits() + 1),
                f64::from_bits(v.to_bits() - 1),
            ] {
                assert_eq!(display(w), format!("{w}"), "{w:e}");
                assert_eq!(debug(w), format!("{w:?}"), "{w:e}");
            }
        }
    }

    #[test]
    fn exact_ties_match_core_fmt() {
        // Halfway between two 17-digit candidates: ryu alone would write ...946.2.
        let v = f64::from_bits(4_832_910_188_064_771_497); // 1262846880899946.25 exactly
        assert_eq!(display(v), "1262846880899946.3");
        assert_eq!(display(-v), format!("{}", -v));
        for v in [
            0.5,
            2.5,
            0.125,
            1e23,
            9007199254740993.0,
            4503599627370497.5,
        ] {
            assert_eq!(display(v), format!("{v}"));
            assert_eq!(debug(v), format!("{v:?}"));
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]

        #[test]
        fn any_bit_pattern_matches_core_fmt(bits in any::<u64>()) {
            let v = f64::from_bits(bits);
            prop_assert_eq!(display(v), format!("{}", v));
            prop_assert_eq!(debug(v), format!("{:?}", v));
        }

        /// Few-bit values (`n / 2^j`), where exact halfway cases are common.
        #[test]
        fn short_binary_fractions_match_core_fmt(n in 1u64..(1 << 53), j in 0i32..80) {
            let v = n as f64 / 2f64.powi(j);
            prop_assert_eq!(display(v), format!("{}", v));
            prop_assert_eq!(debug(-v), format!("{:?}", -v));
        }

        /// Decimals of up to six places (the fast path of `push_micro`) and their
        /// neighbours one ulp away, across its whole range and beyond.
        #[test]
        fn short_decimals_match_core_fmt(m in 0u64..2_000_000_000_000_000, d in 0i32..9, step in -1i64..=1) {
            let v = m as f64 / 10f64.powi(d);
            let v = f64::from_bits((v.to_bits() as i64 + step).max(0) as u64);
            prop_assert_eq!(display(v), format!("{}", v));
            prop_assert_eq!(display(-v), format!("{}", -v));
            prop_assert_eq!(debug(v), format!("{:?}", v));
            prop_assert_eq!(debug(-v), format!("{:?}", -v));
        }

        #[test]
        fn data_like_values_match_core_fmt(v in -1e6f64..1e6) {
            prop_assert_eq!(display(v), format!("{}", v));
            prop_assert_eq!(debug(v), format!("{:?}", v));
        }
    }
}
