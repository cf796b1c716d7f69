//! A seeded, deterministic, real-coded **modified genetic algorithm** (modGA)
//! that minimises an objective over a box, and a bounded local refinement to
//! polish its result.
//!
//! # The modGA
//!
//! Michalewicz's modGA (Z. Michalewicz, *Genetic Algorithms + Data Structures =
//! Evolution Programs*, 3rd ed., Springer 1996, §4) replaces the classical
//! generational step by: keep `p − r` **distinct** survivors selected from the
//! population, and breed `r` offspring from selected parents. Survivors are
//! never duplicated, so the population keeps its diversity while the best
//! individuals persist. This crate's version (see [`Ga::step`]):
//!
//! * survivors: the best individual (elitism), then tournament winners drawn
//!   without replacement and kept only if distinct (every gene within
//!   `distinct_tolerance × width` means "the same"); a population that holds
//!   fewer distinct individuals is topped up with uniform random immigrants;
//! * offspring: tournament-selected parent pairs; with probability
//!   `crossover_rate` the first child is a BLX-0.5 blend and the second
//!   Michalewicz's heuristic crossover (a step beyond the better parent, away
//!   from the worse one; this is what walks curved valleys such as
//!   Rosenbrock's); then Gaussian mutation per gene, its standard deviation
//!   `mutation_scale × width` annealed by `(1 − t/T)²` as in Michalewicz's
//!   non-uniform mutation; every gene is reflected into the box;
//! * NaN from the objective counts as `+inf`; nothing the objective returns panics;
//! * all random numbers come from one ChaCha8 generator on the calling thread;
//!   with `parallel` only the evaluations run on rayon, so results are
//!   bit-identical for any thread count and to the sequential run.
//!
//! [`refine`] is a Hooke–Jeeves pattern search clamped into the box, for
//! polishing a GA result (it converges onto the boundary when the minimum lies
//! outside).
//!
//! # Principal types
//!
//! * [`Bounds`]: the search box;
//! * [`GaParams`] (unchecked, public fields, [`Default`]) →
//!   [`GaParams::validate`] → [`GaConfig`];
//! * [`minimize`] → [`GaResult`] with a [`StopReason`]; [`Ga`] runs the same
//!   algorithm step by step and exposes the population and survivors;
//! * [`refine`] with [`RefineParams`] → [`RefineResult`];
//! * [`GaError`] for every invalid input.
//!
//! # Example
//!
//! ```
//! use handpose_genetic::{Bounds, GaParams, RefineParams, minimize, refine};
//!
//! // Two scale factors in [0.6, 1.4], as in the calibration.
//! let bounds = Bounds::new(vec![0.6, 0.6], vec![1.4, 1.4])?;
//! let cost = |s: &[f64]| (s[0] - 1.1).powi(2) + 3.0 * (s[1] - 0.9).powi(2);
//! let config = GaParams { seed: 7, ..GaParams::default() }.validate(&bounds)?;
//! // Seed the population with a guess (e.g. the previous frame's solution).
//! let ga = minimize(cost, &bounds, &config, &[vec![1.0, 1.0]])?;
//! assert!(ga.best_value < 1e-6);
//! let polished = refine(cost, &bounds, &ga.best, &RefineParams::default())?;
//! assert!((polished.best[0] - 1.1).abs() < 1e-6 && (polished.best[1] - 0.9).abs() < 1e-6);
//! # Ok::<(), handpose_genetic::GaError>(())
//! ```
#![deny(missing_docs)]

mod bounds;
mod error;
mod ga;
mod operators;
mod params;
mod refine;

pub use bounds::Bounds;
pub use error::GaError;
pub use ga::{BLX_ALPHA, Ga, GaResult, MUTATION_DECAY, StopReason, minimize};
pub use params::{GaConfig, GaParams, MAX_GENES};
pub use refine::{RefineParams, RefineResult, refine};
