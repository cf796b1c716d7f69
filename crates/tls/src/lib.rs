//! Total least squares (errors-in-variables) and ordinary least squares fits.
//!
//! Both solve `A x ≈ b` for an `m × n` design matrix `A` with `m ≥ n`:
//!
//! * [`tls`] — total least squares: errors in `A` as well as in `b`. The
//!   solution comes from the SVD of the augmented matrix `C = [A | b]`: with
//!   `v` the right singular vector of the smallest singular value,
//!   `x = -v[..n] / v[n]` (Golub & Van Loan 1980). When
//!   [`FitOptions::exact_columns`] names columns known without error (the
//!   constant column of a polynomial design, say), the mixed LS–TLS problem is
//!   solved instead: a QR factorisation of `C`, with the exact columns first,
//!   eliminates them, TLS is applied to the remaining block of `R`, and the
//!   exact part follows by back substitution (the mixed LS–TLS problem of
//!   Golub & Van Loan 1980 and Van Huffel & Vandewalle 1991). The result then
//!   reports [`Method::MixedTls`].
//! * [`ols`] — ordinary least squares by the SVD of `A`.
//!
//! Before decomposing, rows are multiplied by `sqrt(w)` when weights are given,
//! and (by default) every column of `[A | b]` is divided by its root mean
//! square; the solution is unscaled afterwards. Column scaling makes TLS
//! independent of the units of each column (the fit then treats the errors of
//! each column as proportional to its RMS); switch it off
//! (`scale_columns: false`) for orthogonal regression in the data's own
//! metric, e.g. a rigid-motion invariant plane fit.
//!
//! Tolerances: `A` (weighted and scaled) is rank deficient when a singular
//! value falls below [`rank_tolerance`]`(m, n, σ_max) = max(m, n) · ε · σ_max`
//! (the LAPACK/NumPy convention), and the TLS solution does not exist when
//! `|v[n]| ≤` [`DEGENERATE_TOLERANCE`]. Every failure is a [`TlsError`]; no
//! input (NaN, infinities, empty or mismatched shapes) makes these functions
//! panic.
//!
//! The [`poly`] module fits bivariate polynomials such as the paper's
//! `r = a s² + b sθ + c θ² + d s + e θ + f` with either method.
//!
//! # References
//!
//! * G. H. Golub and C. F. Van Loan, "An analysis of the total least squares
//!   problem", *SIAM J. Numer. Anal.* 17(6), 883–893, 1980.
//! * S. Van Huffel and J. Vandewalle, *The Total Least Squares Problem:
//!   Computational Aspects and Analysis*, SIAM, 1991.
//!
//! # Example
//!
//! ```
//! use handpose_tls::nalgebra::{DMatrix, DVector};
//! use handpose_tls::poly::BivariatePoly;
//! use handpose_tls::{FitOptions, Method, tls};
//!
//! // Points on the line y = 2 x + 1; the intercept column is exact.
//! let xs = [0.0, 1.0, 2.0, 3.0, 4.0];
//! let a = DMatrix::from_fn(xs.len(), 2, |i, j| if j == 0 { xs[i] } else { 1.0 });
//! let b = DVector::from_fn(xs.len(), |i, _| 2.0 * xs[i] + 1.0);
//! let options = FitOptions { exact_columns: vec![1], ..FitOptions::default() };
//! let fit = tls(&a, &b, &options)?;
//! assert_eq!(fit.method, Method::MixedTls);
//! assert!((fit.coefficients[0] - 2.0).abs() < 1e-12);
//! assert!((fit.coefficients[1] - 1.0).abs() < 1e-12);
//!
//! // A bivariate quadratic z = x² - xy + 3 from samples on a grid.
//! let (mut xs, mut ys, mut zs) = (vec![], vec![], vec![]);
//! for i in 0..5 {
//!     for j in 0..5 {
//!         let (x, y) = (i as f64 * 0.5, j as f64 * 0.25);
//!         xs.push(x);
//!         ys.push(y);
//!         zs.push(x * x - x * y + 3.0);
//!     }
//! }
//! let (p, fit) = BivariatePoly::fit(&xs, &ys, &zs, 2, Method::Tls, &FitOptions::default())?;
//! assert!(fit.residuals.max_abs < 1e-10);
//! assert!((p.eval(1.5, 0.5) - 4.5).abs() < 1e-10);
//! # Ok::<(), handpose_tls::TlsError>(())
//! ```
#![deny(missing_docs)]

mod error;
pub mod poly;

pub use error::TlsError;
pub use nalgebra;

use nalgebra::{DMatrix, DVector, Dyn, QR, SVD};

/// `|v[n]|` at or below this (for the unit singular vector `v`) means the TLS
/// solution does not exist ([`TlsError::Degenerate`]).
pub const DEGENERATE_TOLERANCE: f64 = 1e-12;

/// Singular values at or below `max(rows, columns) · ε · largest` count as
/// zero in the rank check.
#[must_use]
pub fn rank_tolerance(rows: usize, columns: usize, largest: f64) -> f64 {
    rows.max(columns) as f64 * f64::EPSILON * largest
}

/// How a fit is made.
#[derive(Debug, Clone, PartialEq)]
pub struct FitOptions {
    /// One weight per row, finite and > 0; rows are multiplied by `sqrt(w)`.
    pub weights: Option<Vec<f64>>,
    /// Divide each column of `[A | b]` by its RMS before decomposing.
    pub scale_columns: bool,
    /// Columns of `A` known exactly (mixed LS–TLS); ignored by [`ols`].
    pub exact_columns: Vec<usize>,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            weights: None,
            scale_columns: true,
            exact_columns: Vec::new(),
        }
    }
}

/// Which solver produced a [`Fit`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Method {
    /// Total least squares.
    Tls,
    /// Ordinary least squares.
    Ols,
    /// Mixed LS–TLS: some columns exact, TLS on the rest.
    MixedTls,
}

/// Summary of the residuals `b - A x` (unweighted) over the rows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResidualStats {
    /// Root mean square.
    pub rms: f64,
    /// Largest absolute value.
    pub max_abs: f64,
    /// Mean (signed).
    pub mean: f64,
}

/// The result of [`tls`] or [`ols`].
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// The solution `x` of `A x ≈ b`, in the units of the input.
    pub coefficients: Vec<f64>,
    /// Residuals `b - A x` of the unweighted, unscaled data.
    pub residuals: ResidualStats,
    /// Singular values, descending, of the matrix that was decomposed: the
    /// scaled `[A | b]` (TLS), the scaled `A` (OLS), or the TLS block of `R`
    /// (mixed).
    pub singular_values: Vec<f64>,
    /// `σ_max / σ_min` of the weighted, scaled `A`.
    pub condition_number: f64,
    /// Rows of `A`.
    pub rows: usize,
    /// The solver used.
    pub method: Method,
}

/// Total least squares solution of `A x ≈ b` (mixed LS–TLS when
/// `options.exact_columns` is not empty). See the crate docs.
pub fn tls(a: &DMatrix<f64>, b: &DVector<f64>, options: &FitOptions) -> Result<Fit, TlsError> {
    let n = a.ncols();
    let prepared = Prepared::new(a, b, options, false)?;
    let exact = checked_columns(&options.exact_columns, n)?;
    let (x, singular_values, method) = if exact.is_empty() {
        let (x, sv) = tls_core(prepared.c.clone())?;
        (x, sv, Method::Tls)
    } else {
        let (x, sv) = mixed_tls(&prepared.c, &exact)?;
        (x, sv, Method::MixedTls)
    };
    prepared.finish(a, b, &x, singular_values, method)
}

/// Ordinary least squares solution of `A x ≈ b` by the SVD of `A`
/// (weighted and column-scaled as `options` says; `exact_columns` is ignored).
pub fn ols(a: &DMatrix<f64>, b: &DVector<f64>, options: &FitOptions) -> Result<Fit, TlsError> {
    let n = a.ncols();
    let prepared = Prepared::new(a, b, options, true)?;
    let svd = &prepared.a_svd.svd;
    let (Some(u), Some(v_t)) = (&svd.u, &svd.v_t) else {
        return Err(TlsError::Numerical("missing singular vectors"));
    };
    let rhs = prepared.c.column(n);
    let mut x = vec![0.0; n];
    for (i, &sigma) in svd.singular_values.iter().enumerate() {
        let weight = u.column(i).dot(&rhs) / sigma;
        for (xj, vij) in x.iter_mut().zip(v_t.row(i).iter()) {
            *xj += weight * vij;
        }
    }
    let singular_values = prepared.a_svd.sorted.clone();
    prepared.finish(a, b, &x, singular_values, Method::Ols)
}

/// A validated, weighted, scaled problem.
struct Prepared {
    /// `[A | b]` after weighting and scaling, `m × (n + 1)`.
    c: DMatrix<f64>,
    /// The divisor of each column of `c`.
    scales: Vec<f64>,
    /// SVD of the first `n` columns of `c`.
    a_svd: Decomposition,
}

impl Prepared {
    fn new(
        a: &DMatrix<f64>,
        b: &DVector<f64>,
        options: &FitOptions,
        vectors: bool,
    ) -> Result<Self, TlsError> {
        let (m, n) = a.shape();
        if b.len() != m {
            return Err(TlsError::ShapeMismatch {
                what: "b",
                expected: m,
                found: b.len(),
            });
        }
        if n == 0 {
            return Err(TlsError::NoColumns { rows: m });
        }
        if m < n {
            return Err(TlsError::TooFewRows {
                rows: m,
                columns: n,
            });
        }
        let entry = |i: usize, j: usize| if j < n { a[(i, j)] } else { b[i] };
        for i in 0..m {
            for j in 0..=n {
                let value = entry(i, j);
                if !value.is_finite() {
                    return Err(TlsError::NonFinite {
                        row: i,
                        column: j,
                        value,
                    });
                }
            }
        }
        let root_weights = match &options.weights {
            None => vec![1.0; m],
            Some(w) if w.len() != m => {
                return Err(TlsError::WeightCount {
                    weights: w.len(),
                    rows: m,
                });
            }
            Some(w) => {
                if let Some((row, &value)) = w
                    .iter()
                    .enumerate()
                    .find(|(_, v)| !(v.is_finite() && **v > 0.0))
                {
                    return Err(TlsError::BadWeight { row, value });
                }
                w.iter().map(|v| v.sqrt()).collect()
            }
        };
        let mut c = DMatrix::from_fn(m, n + 1, |i, j| entry(i, j) * root_weights[i]);
        let scales: Vec<f64> = (0..=n)
            .map(|j| {
                if options.scale_columns {
                    column_rms(c.column(j).as_slice())
                } else {
                    1.0
                }
            })
            .collect();
        for (j, &s) in scales.iter().enumerate() {
            c.column_mut(j).iter_mut().for_each(|v| *v /= s);
        }
        if c.iter().any(|v| !v.is_finite()) {
            return Err(TlsError::Numerical("overflow while weighting or scaling"));
        }
        let a_svd = Decomposition::new(c.columns(0, n).into_owned(), vectors, vectors)?;
        let largest = a_svd.sorted[0];
        let smallest = a_svd.sorted[n - 1];
        let tolerance = rank_tolerance(m, n, largest);
        let rank = a_svd.sorted.iter().filter(|&&s| s > tolerance).count();
        if rank < n {
            return Err(TlsError::RankDeficient {
                rank,
                columns: n,
                largest,
                smallest,
                tolerance,
            });
        }
        Ok(Self { c, scales, a_svd })
    }

    /// Unscales the solution `x` of the scaled problem and summarises it.
    fn finish(
        self,
        a: &DMatrix<f64>,
        b: &DVector<f64>,
        x: &[f64],
        singular_values: Vec<f64>,
        method: Method,
    ) -> Result<Fit, TlsError> {
        let n = a.ncols();
        let coefficients: Vec<f64> = x
            .iter()
            .zip(&self.scales)
            .map(|(xj, sj)| xj * self.scales[n] / sj)
            .collect();
        if coefficients.iter().any(|v| !v.is_finite()) {
            return Err(TlsError::Numerical("non-finite solution"));
        }
        let residuals = (0..a.nrows()).map(|i| {
            b[i] - a
                .row(i)
                .iter()
                .zip(&coefficients)
                .map(|(p, q)| p * q)
                .sum::<f64>()
        });
        let (mut sum, mut sum_sq, mut max_abs) = (0.0, 0.0, 0.0_f64);
        for r in residuals {
            sum += r;
            sum_sq += r * r;
            max_abs = max_abs.max(r.abs());
        }
        let rows = a.nrows();
        let sorted = &self.a_svd.sorted;
        Ok(Fit {
            coefficients,
            residuals: ResidualStats {
                rms: (sum_sq / rows as f64).sqrt(),
                max_abs,
                mean: sum / rows as f64,
            },
            singular_values,
            condition_number: sorted[0] / sorted[n - 1],
            rows,
            method,
        })
    }
}

/// An SVD with its singular values also sorted (descending).
struct Decomposition {
    svd: SVD<f64, Dyn, Dyn>,
    sorted: Vec<f64>,
    /// Index (in `svd`) of the smallest singular value.
    smallest: usize,
}

impl Decomposition {
    fn new(matrix: DMatrix<f64>, u: bool, v: bool) -> Result<Self, TlsError> {
        let max_iterations = 10_000 + 100 * matrix.ncols();
        let svd = SVD::try_new_unordered(matrix, u, v, 5.0 * f64::EPSILON, max_iterations)
            .ok_or(TlsError::Numerical("svd did not converge"))?;
        let values = svd.singular_values.as_slice();
        if values.is_empty() || values.iter().any(|s| !s.is_finite()) {
            return Err(TlsError::Numerical("non-finite singular values"));
        }
        let mut sorted = values.to_vec();
        sorted.sort_by(|p, q| q.total_cmp(p));
        let smallest = (0..values.len())
            .min_by(|&p, &q| values[p].total_cmp(&values[q]))
            .unwrap_or(0);
        Ok(Self {
            svd,
            sorted,
            smallest,
        })
    }
}

/// Root mean square of a column, without overflow; 1 for a zero column.
fn column_rms(column: &[f64]) -> f64 {
    let max = column.iter().fold(0.0_f64, |acc, v| acc.max(v.abs()));
    if max == 0.0 {
        return 1.0;
    }
    let mean_sq = column.iter().map(|v| (v / max).powi(2)).sum::<f64>() / column.len() as f64;
    let rms = max * mean_sq.sqrt();
    if rms > 0.0 && rms.is_finite() {
        rms
    } else {
        1.0
    }
}

/// Checks exact-column indices: in range and not repeated.
fn checked_columns(columns: &[usize], n: usize) -> Result<Vec<usize>, TlsError> {
    for (k, &column) in columns.iter().enumerate() {
        if column >= n || columns[..k].contains(&column) {
            return Err(TlsError::BadColumn { column, columns: n });
        }
    }
    Ok(columns.to_vec())
}

/// Plain TLS of `c = [A | b]`: the solution and the descending singular values of `c`.
fn tls_core(c: DMatrix<f64>) -> Result<(Vec<f64>, Vec<f64>), TlsError> {
    let n = c.ncols() - 1;
    // Zero rows change no singular vector, and make the thin SVD return all n + 1 of them.
    let c = if c.nrows() <= n {
        c.resize_vertically(n + 1, 0.0)
    } else {
        c
    };
    let d = Decomposition::new(c, false, true)?;
    let v_t = d
        .svd
        .v_t
        .as_ref()
        .ok_or(TlsError::Numerical("missing singular vectors"))?;
    let v = v_t.row(d.smallest);
    let last = v[n];
    // `v` has unit norm.
    if !last.is_finite() || last.abs() <= DEGENERATE_TOLERANCE {
        return Err(TlsError::Degenerate {
            last_component: last,
        });
    }
    Ok(((0..n).map(|j| -v[j] / last).collect(), d.sorted))
}

/// Mixed LS–TLS of `c = [A | b]` with the columns `exact` of `A` known exactly.
fn mixed_tls(c: &DMatrix<f64>, exact: &[usize]) -> Result<(Vec<f64>, Vec<f64>), TlsError> {
    let n = c.ncols() - 1;
    let n1 = exact.len();
    let order: Vec<usize> = exact
        .iter()
        .copied()
        .chain((0..n).filter(|j| !exact.contains(j)))
        .chain([n])
        .collect();
    let rows = c.nrows().max(n + 1);
    let permuted = DMatrix::from_fn(rows, n + 1, |i, j| {
        if i < c.nrows() { c[(i, order[j])] } else { 0.0 }
    });
    let r = QR::new(permuted).r();
    let (x2, singular_values) = if n1 < n {
        tls_core(r.view((n1, n1), (n + 1 - n1, n + 1 - n1)).into_owned())?
    } else {
        (Vec::new(), vec![r[(n, n)].abs()])
    };
    let rhs = DVector::from_fn(n1, |i, _| {
        r[(i, n)]
            - x2.iter()
                .enumerate()
                .map(|(k, xk)| r[(i, n1 + k)] * xk)
                .sum::<f64>()
    });
    let x1 = r
        .view((0, 0), (n1, n1))
        .solve_upper_triangular(&rhs)
        .ok_or(TlsError::Numerical("singular triangular factor"))?;
    let mut x = vec![0.0; n];
    for (k, &j) in order[..n].iter().enumerate() {
        x[j] = if k < n1 { x1[k] } else { x2[k - n1] };
    }
    Ok((x, singular_values))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn column_rms_is_robust() {
        assert_eq!(column_rms(&[0.0, 0.0]), 1.0);
        assert!((column_rms(&[3.0, -4.0]) - 12.5_f64.sqrt()).abs() < 1e-15);
        let huge = column_rms(&[1e200, 1e200]);
        assert!((huge / 1e200 - 1.0).abs() < 1e-15);
    }

    #[test]
    fn exact_columns_are_checked() {
        assert_eq!(checked_columns(&[1, 0], 2), Ok(vec![1, 0]));
        assert_eq!(
            checked_columns(&[2], 2),
            Err(TlsError::BadColumn {
                column: 2,
                columns: 2
            })
        );
        assert_eq!(
            checked_columns(&[0, 0], 2),
            Err(TlsError::BadColumn {
                column: 0,
                columns: 2
            })
        );
    }

    #[test]
    fn square_system_is_solved_exactly() {
        // rows == columns: [A | b] is padded so the null vector is available.
        let a = DMatrix::from_row_slice(2, 2, &[2.0, 1.0, 1.0, 3.0]);
        let b = DVector::from_column_slice(&[3.0, 5.0]);
        for fit in [
            tls(&a, &b, &FitOptions::default()).unwrap(),
            ols(&a, &b, &FitOptions::default()).unwrap(),
        ] {
            assert!((fit.coefficients[0] - 0.8).abs() < 1e-12, "{fit:?}");
            assert!((fit.coefficients[1] - 1.4).abs() < 1e-12, "{fit:?}");
        }
    }

    #[test]
    fn all_columns_exact_is_least_squares() {
        let a = DMatrix::from_row_slice(4, 2, &[0.0, 1.0, 1.0, 1.0, 2.0, 1.0, 3.0, 1.0]);
        let b = DVector::from_column_slice(&[0.1, 0.9, 2.2, 2.8]);
        let options = FitOptions {
            exact_columns: vec![0, 1],
            ..FitOptions::default()
        };
        let mixed = tls(&a, &b, &options).unwrap();
        let plain = ols(&a, &b, &FitOptions::default()).unwrap();
        assert_eq!(mixed.method, Method::MixedTls);
        for (p, q) in mixed.coefficients.iter().zip(&plain.coefficients) {
            assert!((p - q).abs() < 1e-12);
        }
    }

    #[test]
    fn fit_reports_singular_values_and_condition() {
        let a = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 2.0, 0.0, 0.0]);
        let b = DVector::from_column_slice(&[1.0, 2.0, 0.5]);
        let options = FitOptions {
            scale_columns: false,
            ..FitOptions::default()
        };
        let fit = ols(&a, &b, &options).unwrap();
        assert_eq!(fit.singular_values.len(), 2);
        assert!((fit.singular_values[0] - 2.0).abs() < 1e-15);
        assert!((fit.condition_number - 2.0).abs() < 1e-15);
        assert!((fit.residuals.max_abs - 0.5).abs() < 1e-15);
        let fit = tls(&a, &b, &options).unwrap();
        assert_eq!(fit.singular_values.len(), 3);
        assert!(fit.singular_values.windows(2).all(|w| w[0] >= w[1]));
    }
}
