//! Path coherence (Sethi & Jain 1987, as used by Huang & Wu 1992 and Lien §4.2, eq. 6).

/// The weights `(w1, w2)` of path coherence's direction and speed terms (eq. 6).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CoherenceWeights {
    /// `w1`, the weight of the direction change `φ_d`.
    pub direction: f64,
    /// `w2`, the weight of the speed change `φ_s`.
    pub speed: f64,
}

impl CoherenceWeights {
    /// Sethi & Jain's weights `w1 = 0.1`, `w2 = 0.9`, the tracker's default.
    pub const SETHI_JAIN: CoherenceWeights = CoherenceWeights {
        direction: 0.1,
        speed: 0.9,
    };

    /// `w1 + w2`, Ψ of a path that starts or stops.
    pub fn sum(self) -> f64 {
        self.direction + self.speed
    }
}

/// The path coherence Ψ of a marker moving `prev → cur → next` (paper eq. 6):
///
/// `Ψ = w1 · φ_d + w2 · φ_s`, with `l = cur − prev`, `m = next − cur`,
/// `φ_d = 1 − l·m / (|l||m|)` (direction change, in `[0, 2]`) and
/// `φ_s = 1 − 2√(|l||m|) / (|l| + |m|)` (speed change, in `[0, 1]`).
///
/// Degenerate cases (a marker at rest), decided here:
///
/// * both steps zero (`l = m = 0`): the marker stays at rest, a perfectly coherent path:
///   `φ_d = 0`, `φ_s = 0`, so `Ψ = 0`;
/// * exactly one step zero (the marker starts or stops): the direction is undefined, so
///   `φ_d = 1`, the mean of `1 − cos` over uniformly random directions (no evidence either
///   way); `φ_s = 1`, the formula's own limit (a speed change from or to zero is the largest
///   there is). So `Ψ = w1 + w2`.
///
/// A step counts as zero when its length is below `1e-12` times the larger step (or is exactly
/// zero), so the function is well defined for any finite input. Non-finite input gives NaN.
/// Ψ is invariant to translation, rotation and uniform scaling of the three points and is
/// zero on a straight path at constant speed. Weights are used as given (the tracker checks
/// that its weights are finite and non-negative, which makes Ψ ≥ 0).
pub fn path_coherence(
    prev: [f64; 3],
    cur: [f64; 3],
    next: [f64; 3],
    weights: CoherenceWeights,
) -> f64 {
    let l = [cur[0] - prev[0], cur[1] - prev[1], cur[2] - prev[2]];
    let m = [next[0] - cur[0], next[1] - cur[1], next[2] - cur[2]];
    coherence_of_steps(l, m, weights)
}

/// Ψ from the two steps `l` and `m` directly (see [`path_coherence`]).
#[inline]
pub(crate) fn coherence_of_steps(l: [f64; 3], m: [f64; 3], weights: CoherenceWeights) -> f64 {
    let CoherenceWeights {
        direction: w1,
        speed: w2,
    } = weights;
    let ll = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
    let lm = (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt();
    if !(ll.is_finite() && lm.is_finite()) {
        return f64::NAN;
    }
    let big = ll.max(lm);
    let tiny = 1e-12 * big;
    let l_zero = ll <= tiny;
    let m_zero = lm <= tiny;
    if big == 0.0 || (l_zero && m_zero) {
        return 0.0;
    }
    if l_zero || m_zero {
        return w1 + w2;
    }
    let cos = ((l[0] * m[0] + l[1] * m[1] + l[2] * m[2]) / (ll * lm)).clamp(-1.0, 1.0);
    let phi_d = 1.0 - cos;
    // 2√(ab)/(a+b) ≤ 1 (AM–GM); clamp against round-off.
    let phi_s = (1.0 - 2.0 * (ll * lm).sqrt() / (ll + lm)).max(0.0);
    w1 * phi_d + w2 * phi_s
}

#[cfg(test)]
mod tests {
    use super::*;

    const W: CoherenceWeights = CoherenceWeights::SETHI_JAIN;

    #[test]
    fn degenerate_cases_are_defined() {
        let p = [1.0, 2.0, 3.0];
        assert_eq!(path_coherence(p, p, p, W), 0.0);
        let q = [2.0, 2.0, 3.0];
        assert!((path_coherence(p, p, q, W) - 1.0).abs() < 1e-15);
        assert!((path_coherence(p, q, q, W) - 1.0).abs() < 1e-15);
        assert!(path_coherence(p, q, [f64::NAN, 0.0, 0.0], W).is_nan());
    }

    #[test]
    fn straight_constant_speed_is_zero_and_reversal_is_worst() {
        let a = [0.0, 0.0, 0.0];
        let b = [1.0, 1.0, 0.0];
        let c = [2.0, 2.0, 0.0];
        assert!(path_coherence(a, b, c, W).abs() < 1e-15);
        // reversal at the same speed: φ_d = 2, φ_s = 0
        assert!((path_coherence(a, b, a, W) - 0.2).abs() < 1e-15);
        // same direction, double speed: φ_s = 1 − 2√2/3
        let d = [3.0, 3.0, 0.0];
        let want = 0.9 * (1.0 - 2.0 * 2f64.sqrt() / 3.0);
        assert!((path_coherence(a, b, d, W) - want).abs() < 1e-12);
    }
}
