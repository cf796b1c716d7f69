//! The modGA's operators on flat gene arrays: evaluation (NaN as `+inf`), ranking, tournament
//! selection, the distinctness test of survivors and Gaussian mutation. [`crate::Ga`]'s
//! generation step composes them; each draws its random numbers from the run's one stream.

use rand::RngExt;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::Bounds;

/// NaN becomes `+inf` (an objective's NaN ranks last).
#[inline]
fn sanitize(v: f64) -> f64 {
    if v.is_nan() { f64::INFINITY } else { v }
}

/// Evaluates `xs` (flat, `d` genes each) into `out`; NaN becomes `+inf`.
pub(crate) fn evaluate<F>(objective: &F, xs: &[f64], out: &mut [f64], d: usize, parallel: bool)
where
    F: Fn(&[f64]) -> f64 + Sync,
{
    if parallel {
        xs.par_chunks_exact(d)
            .zip(out.par_iter_mut())
            .for_each(|(x, v)| *v = sanitize(objective(x)));
    } else {
        for (x, v) in xs.chunks_exact(d).zip(out.iter_mut()) {
            *v = sanitize(objective(x));
        }
    }
}

/// `a` ranks before `b`: lower value, ties to the lower index.
#[inline]
pub(crate) fn better(values: &[f64], a: usize, b: usize) -> bool {
    values[a] < values[b] || (values[a] == values[b] && a < b)
}

/// Index of the lowest value (first on ties). `values` is never empty and has no NaN.
pub(crate) fn argmin(values: &[f64]) -> usize {
    let mut best = 0;
    for i in 1..values.len() {
        if values[i] < values[best] {
            best = i;
        }
    }
    best
}

/// Tournament of size `k` with replacement over `0..n`.
#[inline]
pub(crate) fn tournament(rng: &mut ChaCha8Rng, values: &[f64], n: usize, k: usize) -> usize {
    let mut win = rng.random_range(0..n);
    for _ in 1..k {
        let c = rng.random_range(0..n);
        if better(values, c, win) {
            win = c;
        }
    }
    win
}

/// Every gene within its tolerance.
#[inline]
pub(crate) fn same(a: &[f64], b: &[f64], tol: &[f64]) -> bool {
    a.iter()
        .zip(b)
        .zip(tol)
        .all(|((x, y), t)| (x - y).abs() <= *t)
}

/// A standard normal deviate (Box–Muller, one of the pair).
#[inline]
fn gaussian(rng: &mut ChaCha8Rng) -> f64 {
    let u1 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2: f64 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Gaussian mutation of `child`; forces one gene if the child equals a parent.
#[allow(clippy::too_many_arguments)]
#[inline]
pub(crate) fn mutate(
    rng: &mut ChaCha8Rng,
    bounds: &Bounds,
    child: &mut [f64],
    pa: &[f64],
    pb: &[f64],
    sigma0: &[f64],
    decay: f64,
    rate: f64,
) {
    for i in 0..child.len() {
        if rng.random::<f64>() < rate {
            child[i] = bounds.reflect_gene(i, child[i] + sigma0[i] * decay * gaussian(rng));
        }
    }
    if child == pa || child == pb {
        let i = rng.random_range(0..child.len());
        child[i] = bounds.reflect_gene(i, child[i] + sigma0[i] * decay * gaussian(rng));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn argmin_takes_first_of_ties() {
        assert_eq!(argmin(&[1.0, 0.0, 0.0]), 1);
        assert_eq!(argmin(&[f64::INFINITY, f64::INFINITY]), 0);
    }

    #[test]
    fn same_uses_tolerance() {
        assert!(same(&[0.0, 1.0], &[0.1, 1.0], &[0.1, 0.0]));
        assert!(!same(&[0.0, 1.0], &[0.1, 1.0 + 1e-12], &[0.1, 0.0]));
    }
}
