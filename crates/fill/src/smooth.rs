//! A zero-phase low-pass: a second-order Butterworth filter run forward and then backward
//! over the signal (as SciPy's `filtfilt`), so the result has no lag, a fourth-order
//! magnitude response and −6 dB at the cut-off frequency (−3 dB per pass).
//!
//! The ends: the chord between a run's first and last sample is taken out before filtering
//! and put back after (so a line passes exactly, ends included); the rest is padded as
//! `filtfilt` does, each end extended by its odd reflection (`2·x₀ − x_k`) of [`PAD`]
//! samples (fewer in a shorter run), each pass starting in the steady state of its first
//! padded sample. Non-finite samples split the signal into runs filtered apart
//! (they stay as they are); a run of fewer than 2 samples is left unchanged.
//!
//! Also the quadratic least-squares (Savitzky–Golay) smoother of a 3-D track with gaps.

use handpose_kinematics::glam::DVec3;

/// The weights of the centred quadratic least-squares smoother (Savitzky–Golay) of
/// half-width `h` (`2h + 1` samples; `h` 0 and 1: the sample itself): a sample's smoothed value is the weighted sum
/// of its window, exact for a quadratic; `w[j]` weighs the sample `j − h` frames away.
pub fn savitzky_golay_weights(h: usize) -> Vec<f64> {
    let m = h as f64;
    let den = (2.0 * m + 1.0) * (4.0 * m * m + 4.0 * m - 3.0);
    (0..=2 * h)
        .map(|j| {
            let d = j as f64 - m;
            3.0 * (3.0 * m * m + 3.0 * m - 1.0 - 5.0 * d * d) / den
        })
        .collect()
}

/// The quadratic Savitzky–Golay smoothing of sample `k` of a track (`at(j)`: sample `j`,
/// `None` where not seen; `n` samples in all) over the widest window about `k` of at most
/// `weights.len() − 1` samples each side in which every sample is seen (`weights[w]`: the
/// [`savitzky_golay_weights`] of half-width `w`); `None` when that window is under 2
/// samples each side (a neighbouring gap, the track's end) or `k` itself is not seen.
pub fn savitzky_golay_at(
    at: impl Fn(usize) -> Option<DVec3>,
    k: usize,
    n: usize,
    weights: &[Vec<f64>],
) -> Option<DVec3> {
    let h = weights.len().saturating_sub(1);
    at(k)?;
    let mut w = 0;
    while w < h && k > w && k + w + 1 < n && at(k - w - 1).is_some() && at(k + w + 1).is_some() {
        w += 1;
    }
    (w >= 2).then(|| {
        weights[w]
            .iter()
            .enumerate()
            .map(|(j, c)| at(k + j - w).unwrap_or_default() * *c)
            .sum()
    })
}

/// The [`savitzky_golay_weights`] of every half-width from 0 to `h` (what
/// [`savitzky_golay_at`] reads).
pub fn savitzky_golay_table(h: usize) -> Vec<Vec<f64>> {
    (0..=h).map(savitzky_golay_weights).collect()
}

/// Samples of odd reflection padded to each end of a run (SciPy's `3 · max(len(a), len(b))`
/// for a biquad).
pub const PAD: usize = 9;

/// A biquad's coefficients, `a0` normalised to 1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Biquad {
    b: [f64; 3],
    a: [f64; 2],
}

impl Biquad {
    /// The second-order Butterworth low-pass of cut-off `cutoff_hz` at sample rate
    /// `rate_hz` (bilinear transform with pre-warping); `None` unless
    /// `0 < cutoff_hz < rate_hz / 2`.
    pub fn butterworth_lowpass(cutoff_hz: f64, rate_hz: f64) -> Option<Biquad> {
        if !(cutoff_hz > 0.0 && rate_hz.is_finite() && cutoff_hz < rate_hz / 2.0) {
            return None;
        }
        let k = (std::f64::consts::PI * cutoff_hz / rate_hz).tan();
        let q = std::f64::consts::FRAC_1_SQRT_2;
        let norm = 1.0 / (1.0 + k / q + k * k);
        let b0 = k * k * norm;
        Some(Biquad {
            b: [b0, 2.0 * b0, b0],
            a: [2.0 * (k * k - 1.0) * norm, (1.0 - k / q + k * k) * norm],
        })
    }

    /// One causal pass over `x` in place, starting in the steady state of `x[0]`
    /// (transposed direct form II).
    fn pass(&self, x: &mut [f64]) {
        let Some(&x0) = x.first() else { return };
        let [b0, b1, b2] = self.b;
        let [a1, a2] = self.a;
        // Steady state for a constant input x0 (DC gain 1): y = x0.
        let mut z1 = x0 - b0 * x0;
        let mut z2 = b2 * x0 - a2 * x0;
        for v in x.iter_mut() {
            let input = *v;
            let y = b0 * input + z1;
            z1 = b1 * input - a1 * y + z2;
            z2 = b2 * input - a2 * y;
            *v = y;
        }
    }

    /// The zero-phase (forward, then backward) filtering of one finite run.
    fn filtfilt_run(&self, x: &mut [f64]) {
        let n = x.len();
        if n < 2 {
            return;
        }
        // Filter the departure from the chord x[0]–x[n−1] (a line passes the filter
        // unchanged away from the ends; this makes it pass unchanged at the ends too).
        let (x0, slope) = (x[0], (x[n - 1] - x[0]) / (n - 1) as f64);
        for (k, v) in x.iter_mut().enumerate() {
            *v -= x0 + slope * k as f64;
        }
        let pad = PAD.min(n - 1);
        let mut ext = Vec::with_capacity(n + 2 * pad);
        ext.extend((1..=pad).rev().map(|i| 2.0 * x[0] - x[i]));
        ext.extend_from_slice(x);
        ext.extend((1..=pad).map(|i| 2.0 * x[n - 1] - x[n - 1 - i]));
        self.pass(&mut ext);
        ext.reverse();
        self.pass(&mut ext);
        ext.reverse();
        for (k, (v, e)) in x.iter_mut().zip(&ext[pad..pad + n]).enumerate() {
            *v = e + x0 + slope * k as f64;
        }
    }

    /// Filters `x` zero-phase in place, each run of finite samples on its own.
    pub fn filtfilt(&self, x: &mut [f64]) {
        let mut start = 0;
        while start < x.len() {
            if !x[start].is_finite() {
                start += 1;
                continue;
            }
            let end = (start..x.len())
                .find(|&k| !x[k].is_finite())
                .unwrap_or(x.len());
            self.filtfilt_run(&mut x[start..end]);
            start = end;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn savitzky_golay_weights_keep_a_quadratic_and_match_the_table() {
        // The classic 5-point table: (−3, 12, 17, 12, −3) / 35.
        let w = savitzky_golay_weights(2);
        for (a, b) in w.iter().zip([-3.0, 12.0, 17.0, 12.0, -3.0]) {
            assert!((a - b / 35.0).abs() < 1e-15, "{w:?}");
        }
        for h in 1..6 {
            let w = savitzky_golay_weights(h);
            let q = |x: f64| 0.7 * x * x - 3.0 * x + 2.0;
            let s: f64 = (0..=2 * h)
                .map(|j| w[j] * q(10.0 + j as f64 - h as f64))
                .sum();
            assert!((s - q(10.0)).abs() < 1e-10, "h {h}: {s} vs {}", q(10.0));
        }
    }
    use approx::assert_abs_diff_eq;

    #[test]
    fn coefficients_match_scipy_butter() {
        // scipy.signal.butter(2, 10, fs=100): b = [0.06745527, 0.13491055, 0.06745527],
        // a = [1, -1.1429805, 0.4128016].
        let f = Biquad::butterworth_lowpass(10.0, 100.0).unwrap();
        assert_abs_diff_eq!(f.b[0], 0.067_455_27, epsilon = 1e-8);
        assert_abs_diff_eq!(f.b[1], 0.134_910_55, epsilon = 1e-8);
        assert_abs_diff_eq!(f.a[0], -1.142_980_5, epsilon = 1e-7);
        assert_abs_diff_eq!(f.a[1], 0.412_801_6, epsilon = 1e-7);
        assert!(Biquad::butterworth_lowpass(50.0, 100.0).is_none());
        assert!(Biquad::butterworth_lowpass(0.0, 100.0).is_none());
    }

    #[test]
    fn passes_ramps_removes_noise_has_no_lag_and_keeps_gaps() {
        let f = Biquad::butterworth_lowpass(5.0, 100.0).unwrap();
        let mut ramp: Vec<f64> = (0..50).map(|k| 3.0 + 0.5 * k as f64).collect();
        let orig = ramp.clone();
        f.filtfilt(&mut ramp);
        let worst = ramp
            .iter()
            .zip(&orig)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-9, "ramp moved by {worst}");
        // A 1 Hz sine plus 40 Hz noise: the noise is removed and the sine not delayed.
        let sine = |k: usize| (2.0 * std::f64::consts::PI * k as f64 / 100.0).sin();
        let mut x: Vec<f64> = (0..400)
            .map(|k| sine(k) + 0.3 * (2.0 * std::f64::consts::PI * 0.4 * k as f64).sin())
            .collect();
        x[200] = f64::NAN;
        f.filtfilt(&mut x);
        assert!(x[200].is_nan());
        for k in (20..180).chain(220..380) {
            assert!(
                (x[k] - sine(k)).abs() < 0.01,
                "{k}: {} vs {}",
                x[k],
                sine(k)
            );
        }
    }
}
