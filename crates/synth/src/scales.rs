//! Random subjects: plausible per-digit scale factors and the scaled model.

use handpose_kinematics::model::SCALE_RANGE;
use handpose_kinematics::{Digit, DigitChain, Digits, HandModel};

use crate::SynthError;
use crate::rng::{Gauss, Stream, stream};

/// The scale range `random_scales` is usually given: ±25 % around the average hand.
pub const DEFAULT_SCALE_RANGE: (f64, f64) = (0.75, 1.25);

/// Standard deviation of the common hand-size factor (adult hand length varies by about
/// 6 % around its mean in published surveys).
const SD_HAND: f64 = 0.06;
/// Standard deviation of a digit's own factor, relative to the hand.
const SD_DIGIT: f64 = 0.025;
/// Standard deviation of each segment's factor, relative to its digit.
const SD_SEGMENT: f64 = 0.025;

/// The range actually used: sorted, intersected with the kinematics' accepted
/// [`SCALE_RANGE`]; [`DEFAULT_SCALE_RANGE`] when not finite or empty.
fn sanitize(range: (f64, f64)) -> (f64, f64) {
    let (a, b) = range;
    if !(a.is_finite() && b.is_finite()) {
        return DEFAULT_SCALE_RANGE;
    }
    let (lo, hi) = (a.min(b).max(SCALE_RANGE.0), a.max(b).min(SCALE_RANGE.1));
    if lo <= hi {
        (lo, hi)
    } else {
        DEFAULT_SCALE_RANGE
    }
}

/// Random per-digit scale factors `(s1, s2)` of a plausible subject, seeded.
///
/// Each factor is `c · h · d · e` with `c` the centre of `range`, `h` a common hand-size
/// factor (normal, sd 6 %), `d` the digit's own factor (sd 2.5 %) and `e` the segment's
/// (sd 2.5 %), clamped into `range`. The range is sorted and intersected with the model's
/// accepted scale range (0.5, 2.0); a non-finite or empty range means
/// [`DEFAULT_SCALE_RANGE`]. The result is always accepted by [`subject`].
pub fn random_scales(seed: u64, range: (f64, f64)) -> Digits<(f64, f64)> {
    let (lo, hi) = sanitize(range);
    let centre = 0.5 * (lo + hi);
    let mut g = Gauss::new(stream(seed, Stream::Scales));
    let hand = 1.0 + SD_HAND * g.next();
    Digits::from_fn(|_| {
        let digit = hand * (1.0 + SD_DIGIT * g.next());
        let s1 = centre * digit * (1.0 + SD_SEGMENT * g.next());
        let s2 = centre * digit * (1.0 + SD_SEGMENT * g.next());
        (s1.clamp(lo, hi), s2.clamp(lo, hi))
    })
}

/// Standard deviation of the hand-size factor of [`realistic_scales`].
pub const REALISTIC_SD_HAND: f64 = 0.08;
/// Standard deviation of a digit's factor around the hand's in [`realistic_scales`].
pub const REALISTIC_SD_DIGIT: f64 = 0.03;
/// Standard deviation of a digit's `s1/s2` ratio in [`realistic_scales`].
pub const REALISTIC_SD_RATIO: f64 = 0.05;

/// Random per-digit scale factors `(s1, s2)` of a subject drawn like real people, seeded:
/// a hand-size factor `h` (normal about 1, sd [`REALISTIC_SD_HAND`]), each digit's
/// `d = h (1 + sd_digit · g)` ([`REALISTIC_SD_DIGIT`]) and its ratio
/// `s1/s2 = 1 + sd_ratio · g` ([`REALISTIC_SD_RATIO`]), with `s2 = d` and `s1 = d · ratio`;
/// each clamped into (0.6, 1.5), inside the model's accepted range. The result is always
/// accepted by [`subject`].
pub fn realistic_scales(seed: u64) -> Digits<(f64, f64)> {
    let mut g = Gauss::new(stream(seed, Stream::Scales));
    let hand = 1.0 + REALISTIC_SD_HAND * g.next();
    Digits::from_fn(|_| {
        let digit = hand * (1.0 + REALISTIC_SD_DIGIT * g.next());
        let ratio = 1.0 + REALISTIC_SD_RATIO * g.next();
        ((digit * ratio).clamp(0.6, 1.5), digit.clamp(0.6, 1.5))
    })
}

/// The base model with these scales, validated (every scale in range, every chain
/// invertible by the closed-form inverse kinematics).
pub fn subject(base: &HandModel, scales: &Digits<(f64, f64)>) -> Result<HandModel, SynthError> {
    let mut m = base.clone();
    for d in Digit::ALL {
        let (s1, s2) = *scales.get(d);
        m.set_scale(d, s1, s2)?;
    }
    m.validate()?;
    for d in Digit::ALL {
        let (s1, s2) = m.scale(d);
        DigitChain::new(d, m.digits.get(d), s1, s2)?.check_monotone()?;
    }
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn realistic_scales_spread_like_people() {
        // Over many subjects: the hand factor's spread near 8 %, the ratio's near 5 %.
        let n = 400;
        let (mut sum, mut sq, mut rsq) = (0.0, 0.0, 0.0);
        for seed in 0..n {
            let s = realistic_scales(seed);
            let m = Digit::ALL.iter().map(|&d| s.get(d).1).sum::<f64>() / 5.0;
            sum += m;
            sq += m * m;
            let (s1, s2) = s.index;
            rsq += (s1 / s2 - 1.0).powi(2);
            assert!(subject(&HandModel::average_right(), &s).is_ok());
        }
        let mean = sum / n as f64;
        let sd = (sq / n as f64 - mean * mean).sqrt();
        let rsd = (rsq / n as f64).sqrt();
        assert!((mean - 1.0).abs() < 0.02, "{mean}");
        assert!((sd - 0.08).abs() < 0.015, "{sd}");
        assert!((rsd - 0.05).abs() < 0.01, "{rsd}");
    }

    #[test]
    fn bad_ranges_fall_back() {
        assert_eq!(sanitize((f64::NAN, 1.0)), DEFAULT_SCALE_RANGE);
        assert_eq!(sanitize((1.2, 0.8)), (0.8, 1.2));
        assert_eq!(sanitize((0.1, 9.0)), SCALE_RANGE);
        assert_eq!(sanitize((3.0, 4.0)), DEFAULT_SCALE_RANGE);
    }

    #[test]
    fn subject_rejects_out_of_range_scales() {
        let mut s = random_scales(1, DEFAULT_SCALE_RANGE);
        s.ring.1 = 3.0;
        let e = subject(&HandModel::average_right(), &s).unwrap_err();
        assert!(e.to_string().contains("ring"), "{e}");
    }
}
