//! The one error type of the crate.

/// Why a fit (or a polynomial) could not be made.
///
/// Every variant carries the offending values. Column indices of the
/// augmented matrix `[A | b]` run `0..n` for `A` and `n` for `b`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TlsError {
    /// Fewer rows than unknowns.
    #[error("too few rows: {rows} rows for {columns} unknowns")]
    TooFewRows {
        /// Rows given.
        rows: usize,
        /// Unknowns (columns of `A`).
        columns: usize,
    },
    /// The design matrix has no columns.
    #[error("no unknowns: the design matrix has {rows} rows and 0 columns")]
    NoColumns {
        /// Rows given.
        rows: usize,
    },
    /// A NaN or infinite entry.
    #[error("non-finite value {value} at row {row}, column {column}")]
    NonFinite {
        /// Row of the entry.
        row: usize,
        /// Column of the entry (`n` for `b`; 0, 1, 2 for x, y, z in [`poly`](crate::poly) fits).
        column: usize,
        /// The entry.
        value: f64,
    },
    /// The (weighted, scaled) `A` has numerical rank below its column count.
    #[error(
        "rank deficient: rank {rank} < {columns} columns (singular values {largest:e} .. {smallest:e}, tolerance {tolerance:e})"
    )]
    RankDeficient {
        /// Numerical rank: singular values above `tolerance`.
        rank: usize,
        /// Columns of `A`.
        columns: usize,
        /// Largest singular value.
        largest: f64,
        /// Smallest singular value.
        smallest: f64,
        /// Threshold used, see [`rank_tolerance`](crate::rank_tolerance).
        tolerance: f64,
    },
    /// A weight that is not finite and positive.
    #[error("bad weight {value} at row {row}: weights must be finite and > 0")]
    BadWeight {
        /// Row of the weight.
        row: usize,
        /// The weight.
        value: f64,
    },
    /// The number of weights differs from the number of rows.
    #[error("{weights} weights for {rows} rows")]
    WeightCount {
        /// Weights given.
        weights: usize,
        /// Rows of `A`.
        rows: usize,
    },
    /// The right singular vector of the smallest singular value has a zero last
    /// component: the TLS solution does not exist (Golub & Van Loan 1980).
    #[error(
        "degenerate: the smallest right singular vector has last component {last_component:e}, so the TLS solution does not exist"
    )]
    Degenerate {
        /// The last component of the (unit) singular vector.
        last_component: f64,
    },
    /// Lengths that must agree do not.
    #[error("shape mismatch: {what} has length {found}, expected {expected}")]
    ShapeMismatch {
        /// Which input.
        what: &'static str,
        /// Length required.
        expected: usize,
        /// Length given.
        found: usize,
    },
    /// An `exact_columns` index out of range or repeated.
    #[error("bad exact column {column}: out of range or repeated for {columns} columns")]
    BadColumn {
        /// The index.
        column: usize,
        /// Columns of `A`.
        columns: usize,
    },
    /// A polynomial degree above [`MAX_DEGREE`](crate::poly::MAX_DEGREE).
    #[error("bad degree {degree}: at most {max} is supported")]
    BadDegree {
        /// Degree asked for.
        degree: u32,
        /// Largest supported degree.
        max: u32,
    },
    /// A NaN or infinite polynomial coefficient.
    #[error("non-finite coefficient {value} at index {index}")]
    NonFiniteCoefficient {
        /// Index in coefficient order.
        index: usize,
        /// The coefficient.
        value: f64,
    },
    /// The SVD failed to converge or produced non-finite numbers (overflow).
    #[error("numerical failure: {0}")]
    Numerical(&'static str),
}
