//! Seeded random streams: one ChaCha8 generator per purpose, so that changing one
//! parameter (say the ghost count) leaves the other streams (say the noise) unchanged.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The independent purposes a seed is split into.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Stream {
    Scales = 1,
    Variation = 2,
    Noise = 3,
    Occlusion = 4,
    Ghosts = 5,
    Shuffle = 6,
    GhostNoise = 7,
}

/// SplitMix64's finaliser: a bijective mix of 64 bits.
fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The generator of one stream of a seed.
pub(crate) fn stream(seed: u64, which: Stream) -> ChaCha8Rng {
    let derived = splitmix64(seed ^ splitmix64(which as u64));
    ChaCha8Rng::seed_from_u64(derived)
}

/// A uniform draw in `[lo, hi]` (`lo` when the interval is empty or degenerate).
pub(crate) fn uniform(rng: &mut ChaCha8Rng, lo: f64, hi: f64) -> f64 {
    let u: f64 = rng.random();
    if hi > lo { lo + (hi - lo) * u } else { lo }
}

/// A uniform index in `0..n` (`0` when `n == 0`).
pub(crate) fn index(rng: &mut ChaCha8Rng, n: usize) -> usize {
    if n == 0 { 0 } else { rng.random_range(0..n) }
}

/// Standard normal draws by the Box–Muller transform over uniform draws (both values of
/// each pair are used).
#[derive(Debug, Clone)]
pub(crate) struct Gauss {
    rng: ChaCha8Rng,
    spare: Option<f64>,
}

impl Gauss {
    pub(crate) fn new(rng: ChaCha8Rng) -> Gauss {
        Gauss { rng, spare: None }
    }

    /// One standard normal value.
    pub(crate) fn next(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        // u1 in (0, 1] so that ln(u1) is finite.
        let u1 = 1.0 - self.rng.random::<f64>();
        let u2: f64 = self.rng.random();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

/// Fisher–Yates shuffle of two parallel slices with the same permutation.
pub(crate) fn shuffle_pair<A, B>(rng: &mut ChaCha8Rng, a: &mut [A], b: &mut [B]) {
    debug_assert_eq!(a.len(), b.len());
    for i in (1..a.len()).rev() {
        let j = rng.random_range(0..=i);
        a.swap(i, j);
        b.swap(i, j);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gauss_has_unit_moments() {
        let mut g = Gauss::new(stream(7, Stream::Noise));
        let n = 20_000;
        let v: Vec<f64> = (0..n).map(|_| g.next()).collect();
        let mean = v.iter().sum::<f64>() / n as f64;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.03, "{mean}");
        assert!((var - 1.0).abs() < 0.05, "{var}");
    }

    #[test]
    fn streams_differ() {
        let a: u64 = stream(1, Stream::Noise).random();
        let b: u64 = stream(1, Stream::Ghosts).random();
        let c: u64 = stream(2, Stream::Noise).random();
        assert!(a != b && a != c);
    }
}
