//! The crate's error type.

/// Everything that can be wrong with bounds, parameters, seeds or a start point.
///
/// Messages are lowercase and carry the offending values.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GaError {
    /// The bounds have no dimension.
    #[error("bounds are empty: at least one dimension is needed")]
    EmptyBounds,
    /// The lower and upper bound vectors differ in length.
    #[error("bounds have {lower} lower and {upper} upper values")]
    BoundsLength {
        /// Length of the lower bound vector.
        lower: usize,
        /// Length of the upper bound vector.
        upper: usize,
    },
    /// A bound is NaN or infinite, has `lower > upper`, or its width overflows.
    #[error(
        "invalid bound {index}: [{lower}, {upper}] (must be finite, lower <= upper, finite width)"
    )]
    InvalidBound {
        /// Index of the offending dimension.
        index: usize,
        /// Its lower bound.
        lower: f64,
        /// Its upper bound.
        upper: f64,
    },
    /// `population` is zero.
    #[error("population must be at least 2, got 0")]
    ZeroPopulation,
    /// `population × dimension` exceeds [`crate::MAX_GENES`].
    #[error("population {population} of dimension {dim} exceeds the limit of {max} genes")]
    PopulationTooLarge {
        /// Requested population.
        population: usize,
        /// Dimension of the bounds.
        dim: usize,
        /// The limit on `population × dim`.
        max: usize,
    },
    /// `replaced` is not in `[1, population − 1]` (at least one survivor and one offspring).
    #[error("replaced must be in [1, population - 1] = [1, {}], got {replaced}", .population.saturating_sub(1))]
    ReplacedOutOfRange {
        /// Requested number of offspring per generation.
        replaced: usize,
        /// Population size.
        population: usize,
    },
    /// A probability is NaN or outside `[0, 1]`.
    #[error("{name} must be in [0, 1], got {value}")]
    RateOutOfRange {
        /// Parameter name.
        name: &'static str,
        /// Offending value.
        value: f64,
    },
    /// A real parameter violates its requirement (for example NaN or negative).
    #[error("{name} must be {requirement}, got {value}")]
    InvalidParameter {
        /// Parameter name.
        name: &'static str,
        /// Offending value.
        value: f64,
        /// What the value must be.
        requirement: &'static str,
    },
    /// A count that must be at least 1 is zero.
    #[error("{name} must be at least 1, got 0")]
    ZeroCount {
        /// Parameter name.
        name: &'static str,
    },
    /// A [`crate::GaConfig`] validated for one dimension is used with bounds of another.
    #[error(
        "configuration was validated for dimension {config} but the bounds have dimension {bounds}"
    )]
    ConfigDimension {
        /// Dimension the configuration was validated for.
        config: usize,
        /// Dimension of the bounds passed.
        bounds: usize,
    },
    /// More seeds than individuals.
    #[error("{seeds} seeds given for a population of {population}")]
    TooManySeeds {
        /// Number of seeds given.
        seeds: usize,
        /// Population size.
        population: usize,
    },
    /// A seed has the wrong number of genes.
    #[error("seed {index} has {found} genes, expected {expected}")]
    SeedDimension {
        /// Index of the seed.
        index: usize,
        /// Dimension of the bounds.
        expected: usize,
        /// Length of the seed.
        found: usize,
    },
    /// A seed has a NaN or infinite gene.
    #[error("seed {index} has non-finite gene {gene} = {value}")]
    NonFiniteSeed {
        /// Index of the seed.
        index: usize,
        /// Index of the gene.
        gene: usize,
        /// Offending value.
        value: f64,
    },
    /// The start point of [`crate::refine`] has the wrong dimension.
    #[error("start point has {found} coordinates, expected {expected}")]
    StartDimension {
        /// Dimension of the bounds.
        expected: usize,
        /// Length of the start point.
        found: usize,
    },
    /// The start point of [`crate::refine`] has a NaN or infinite coordinate.
    #[error("start point has non-finite coordinate {index} = {value}")]
    NonFiniteStart {
        /// Index of the coordinate.
        index: usize,
        /// Offending value.
        value: f64,
    },
}
