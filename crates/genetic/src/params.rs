//! Unchecked parameters and their validated form.

use crate::{Bounds, GaError};

/// Upper limit on `population × dimension`, so that a wild parameter cannot
/// make the algorithm allocate without bound.
pub const MAX_GENES: usize = 1 << 24;

/// Unchecked parameters of the modGA; [`GaParams::validate`] turns them into a [`GaConfig`].
///
/// Build with struct update syntax: `GaParams { seed: 7, ..GaParams::default() }`.
#[derive(Debug, Clone, PartialEq)]
pub struct GaParams {
    /// Population size `p` (at least 2).
    pub population: usize,
    /// Offspring bred per generation `r`, in `[1, p − 1]`; the other `p − r` are distinct survivors.
    pub replaced: usize,
    /// Generation limit `T`; also the horizon over which the mutation step anneals to zero.
    pub max_generations: usize,
    /// Probability that a pair of parents is recombined (BLX-0.5), in `[0, 1]`.
    pub crossover_rate: f64,
    /// Probability that a gene of an offspring is mutated, in `[0, 1]`.
    pub mutation_rate: f64,
    /// Standard deviation of the Gaussian mutation at generation 0, as a fraction of the bound width.
    pub mutation_scale: f64,
    /// Tournament size for choosing parents and survivors (at least 1; 1 = uniform choice).
    pub tournament: usize,
    /// Stop after this many consecutive generations without an improvement greater than
    /// `stall_tolerance` (`None`: never; `Some(0)` is rejected).
    pub stall_generations: Option<usize>,
    /// Smallest decrease of the best value that counts as an improvement (finite, `>= 0`).
    pub stall_tolerance: f64,
    /// Stop as soon as the best value is `<= target` (NaN is rejected).
    pub target: Option<f64>,
    /// Seed of the ChaCha8 random number generator.
    pub seed: u64,
    /// Evaluate offspring with rayon (results are identical to the sequential ones).
    pub parallel: bool,
    /// Two individuals are the same when every gene differs by at most this fraction
    /// of its bound width (finite, `>= 0`).
    pub distinct_tolerance: f64,
}

impl Default for GaParams {
    /// `p = 40`, `r = 20`, 200 generations, crossover 0.9, mutation 0.2 per gene with
    /// scale 0.1, tournament 3, stall after 50 generations without any decrease,
    /// no target, seed 0, sequential, distinct tolerance 1e-9.
    fn default() -> Self {
        Self {
            population: 40,
            replaced: 20,
            max_generations: 200,
            crossover_rate: 0.9,
            mutation_rate: 0.2,
            mutation_scale: 0.1,
            tournament: 3,
            stall_generations: Some(50),
            stall_tolerance: 0.0,
            target: None,
            seed: 0,
            parallel: false,
            distinct_tolerance: 1e-9,
        }
    }
}

impl GaParams {
    /// Checks every parameter against `bounds` and returns the validated configuration.
    ///
    /// # Errors
    /// [`GaError::ZeroPopulation`], [`GaError::PopulationTooLarge`],
    /// [`GaError::ReplacedOutOfRange`], [`GaError::RateOutOfRange`],
    /// [`GaError::InvalidParameter`] or [`GaError::ZeroCount`], naming the first
    /// offending parameter.
    pub fn validate(&self, bounds: &Bounds) -> Result<GaConfig, GaError> {
        let p = self.population;
        if p == 0 {
            return Err(GaError::ZeroPopulation);
        }
        if p.checked_mul(bounds.dim()).is_none_or(|g| g > MAX_GENES) {
            return Err(GaError::PopulationTooLarge {
                population: p,
                dim: bounds.dim(),
                max: MAX_GENES,
            });
        }
        if self.replaced == 0 || self.replaced >= p {
            return Err(GaError::ReplacedOutOfRange {
                replaced: self.replaced,
                population: p,
            });
        }
        for (name, value) in [
            ("crossover_rate", self.crossover_rate),
            ("mutation_rate", self.mutation_rate),
        ] {
            if !(0.0..=1.0).contains(&value) {
                return Err(GaError::RateOutOfRange { name, value });
            }
        }
        for (name, value) in [
            ("mutation_scale", self.mutation_scale),
            ("stall_tolerance", self.stall_tolerance),
            ("distinct_tolerance", self.distinct_tolerance),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(GaError::InvalidParameter {
                    name,
                    value,
                    requirement: "finite and >= 0",
                });
            }
        }
        if let Some(t) = self.target
            && t.is_nan()
        {
            return Err(GaError::InvalidParameter {
                name: "target",
                value: t,
                requirement: "a number (not NaN)",
            });
        }
        if self.tournament == 0 {
            return Err(GaError::ZeroCount { name: "tournament" });
        }
        if self.stall_generations == Some(0) {
            return Err(GaError::ZeroCount {
                name: "stall_generations",
            });
        }
        Ok(GaConfig {
            params: self.clone(),
            dim: bounds.dim(),
        })
    }
}

/// Validated [`GaParams`] for bounds of one dimension; made by [`GaParams::validate`].
#[derive(Debug, Clone, PartialEq)]
pub struct GaConfig {
    params: GaParams,
    dim: usize,
}

impl GaConfig {
    /// The validated parameters.
    pub fn params(&self) -> &GaParams {
        &self.params
    }

    /// The dimension of the bounds this configuration was validated for.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// A copy with another random seed (no other check is needed).
    pub fn with_seed(&self, seed: u64) -> Self {
        let mut c = self.clone();
        c.params.seed = seed;
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid() {
        let b = Bounds::cube(3, -1.0, 1.0).unwrap();
        let c = GaParams::default().validate(&b).unwrap();
        assert_eq!(c.dim(), 3);
        assert_eq!(c.with_seed(9).params().seed, 9);
    }
}
