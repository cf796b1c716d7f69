//! Shared test functions and helpers.
#![allow(dead_code)]

use handpose_genetic::{Bounds, GaConfig, GaParams, GaResult, minimize};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Σ x².
pub fn sphere(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum()
}

/// Σ 100 (x_{i+1} − x_i²)² + (1 − x_i)², minimum 0 at (1, …, 1).
pub fn rosenbrock(x: &[f64]) -> f64 {
    x.windows(2)
        .map(|w| 100.0 * (w[1] - w[0] * w[0]).powi(2) + (1.0 - w[0]).powi(2))
        .sum()
}

/// 10 n + Σ x² − 10 cos 2πx, minimum 0 at the origin.
pub fn rastrigin(x: &[f64]) -> f64 {
    10.0 * x.len() as f64
        + x.iter()
            .map(|v| v * v - 10.0 * (std::f64::consts::TAU * v).cos())
            .sum::<f64>()
}

/// Ackley's function, minimum 0 at the origin.
pub fn ackley(x: &[f64]) -> f64 {
    let n = x.len() as f64;
    let s2 = x.iter().map(|v| v * v).sum::<f64>() / n;
    let sc = x
        .iter()
        .map(|v| (std::f64::consts::TAU * v).cos())
        .sum::<f64>()
        / n;
    -20.0 * (-0.2 * s2.sqrt()).exp() - sc.exp() + 20.0 + std::f64::consts::E
}

/// A named test problem.
pub struct Problem {
    pub name: &'static str,
    pub f: fn(&[f64]) -> f64,
    pub dim: usize,
    pub half_width: f64,
}

impl Problem {
    pub fn bounds(&self) -> Bounds {
        Bounds::cube(self.dim, -self.half_width, self.half_width).unwrap()
    }
}

/// Runs `minimize` on `problem` with `params` and the seed replaced.
pub fn run(problem: &Problem, params: &GaParams, seed: u64) -> GaResult {
    let b = problem.bounds();
    let cfg: GaConfig = GaParams {
        seed,
        ..params.clone()
    }
    .validate(&b)
    .unwrap();
    minimize(problem.f, &b, &cfg, &[]).unwrap()
}

/// Best of `n` uniform random points in the box.
pub fn random_search(problem: &Problem, n: usize, seed: u64) -> f64 {
    let b = problem.bounds();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut x = vec![0.0; problem.dim];
    let mut best = f64::INFINITY;
    for _ in 0..n {
        for (i, v) in x.iter_mut().enumerate() {
            *v = rng.random_range(b.lower()[i]..=b.upper()[i]);
        }
        best = best.min((problem.f)(&x));
    }
    best
}

/// Median of a slice (upper median for even lengths).
pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[s.len() / 2]
}
