//! Bivariate polynomials `p(x, y)` of total degree `n`, and their fits.
//!
//! Coefficients are ordered by descending total degree, then by descending
//! power of `x`; for degree 2 that is `[x², xy, y², x, y, 1]`, the paper's
//! `a s² + b sθ + c θ² + d s + e θ + f` with `(x, y) = (s, θ)`.

use crate::{Fit, FitOptions, Method, TlsError, ols, tls};
use nalgebra::{DMatrix, DVector};

/// The largest supported total degree.
pub const MAX_DEGREE: u32 = 8;

/// A bivariate polynomial of total degree `degree` in `(x, y)`.
///
/// Build it with [`BivariatePoly::new`] or [`BivariatePoly::fit`]. The fields
/// are public for reading; the evaluators treat missing coefficients as zero
/// and clamp `degree` to [`MAX_DEGREE`], so they never panic.
#[derive(Debug, Clone, PartialEq)]
pub struct BivariatePoly {
    /// Total degree.
    pub degree: u32,
    /// One coefficient per term of [`BivariatePoly::terms`], in that order.
    pub coefficients: Vec<f64>,
}

impl BivariatePoly {
    /// The terms `(power of x, power of y)` in coefficient order
    /// (`degree` clamped to [`MAX_DEGREE`]).
    #[must_use]
    pub fn terms(degree: u32) -> Vec<(u32, u32)> {
        let degree = degree.min(MAX_DEGREE);
        (0..=degree)
            .rev()
            .flat_map(|t| (0..=t).rev().map(move |px| (px, t - px)))
            .collect()
    }

    /// The number of terms, `(n + 1)(n + 2) / 2` (`degree` clamped to [`MAX_DEGREE`]).
    #[must_use]
    pub fn term_count(degree: u32) -> usize {
        let n = degree.min(MAX_DEGREE) as usize;
        (n + 1) * (n + 2) / 2
    }

    /// A polynomial from its coefficients; checks the degree, the count and finiteness.
    pub fn new(degree: u32, coefficients: Vec<f64>) -> Result<Self, TlsError> {
        check_degree(degree)?;
        let expected = Self::term_count(degree);
        if coefficients.len() != expected {
            return Err(TlsError::ShapeMismatch {
                what: "coefficients",
                expected,
                found: coefficients.len(),
            });
        }
        if let Some((index, &value)) = coefficients
            .iter()
            .enumerate()
            .find(|(_, v)| !v.is_finite())
        {
            return Err(TlsError::NonFiniteCoefficient { index, value });
        }
        Ok(Self {
            degree,
            coefficients,
        })
    }

    /// `p(x, y)`, by nested Horner schemes (no allocation).
    #[must_use]
    pub fn eval(&self, x: f64, y: f64) -> f64 {
        let n = self.n();
        (0..=n).rev().fold(0.0, |acc, k| acc * y + self.in_y(x, k))
    }

    /// `∂p/∂x (x, y)`.
    #[must_use]
    pub fn d_dx(&self, x: f64, y: f64) -> f64 {
        let n = self.n();
        (0..=n).rev().fold(0.0, |acc, k| {
            let ck = (1..=n - k)
                .rev()
                .fold(0.0, |c, px| c * x + px as f64 * self.coef(px, k));
            acc * y + ck
        })
    }

    /// `∂p/∂y (x, y)`.
    #[must_use]
    pub fn d_dy(&self, x: f64, y: f64) -> f64 {
        let n = self.n();
        (1..=n)
            .rev()
            .fold(0.0, |acc, k| acc * y + k as f64 * self.in_y(x, k))
    }

    /// Writes `c` with `p(x, y) = Σ_k c[k] y^k`, `k = 0..=degree`, into `out`:
    /// the first `min(out.len(), degree + 1)` entries; any further entries are set to 0.
    pub fn coefficients_in_y(&self, x: f64, out: &mut [f64]) {
        let n = self.n();
        for (k, slot) in out.iter_mut().enumerate() {
            *slot = if k <= n { self.in_y(x, k) } else { 0.0 };
        }
    }

    /// Fits a polynomial of total degree `degree` to samples `z ≈ p(x, y)`.
    ///
    /// `Method::Tls` calls [`tls`] (mixed when `options.exact_columns` is set),
    /// `Method::Ols` calls [`ols`], and `Method::MixedTls` calls [`tls`] with
    /// the constant column exact unless `options.exact_columns` says otherwise.
    /// Non-finite samples are reported as [`TlsError::NonFinite`] with column
    /// 0, 1 or 2 for x, y or z.
    pub fn fit(
        xs: &[f64],
        ys: &[f64],
        zs: &[f64],
        degree: u32,
        method: Method,
        options: &FitOptions,
    ) -> Result<(Self, Fit), TlsError> {
        check_degree(degree)?;
        let m = xs.len();
        for (what, len) in [("ys", ys.len()), ("zs", zs.len())] {
            if len != m {
                return Err(TlsError::ShapeMismatch {
                    what,
                    expected: m,
                    found: len,
                });
            }
        }
        for (row, ((&x, &y), &z)) in xs.iter().zip(ys).zip(zs).enumerate() {
            if let Some((column, value)) = [x, y, z]
                .into_iter()
                .enumerate()
                .find(|(_, v)| !v.is_finite())
            {
                return Err(TlsError::NonFinite { row, column, value });
            }
        }
        let terms = Self::terms(degree);
        let a = DMatrix::from_fn(m, terms.len(), |i, j| {
            let (px, py) = terms[j];
            xs[i].powi(px as i32) * ys[i].powi(py as i32)
        });
        let b = DVector::from_column_slice(zs);
        let fit = match method {
            Method::Ols => ols(&a, &b, options)?,
            Method::Tls => tls(&a, &b, options)?,
            Method::MixedTls if options.exact_columns.is_empty() => {
                let options = FitOptions {
                    exact_columns: vec![terms.len() - 1],
                    ..options.clone()
                };
                tls(&a, &b, &options)?
            }
            Method::MixedTls => tls(&a, &b, options)?,
        };
        let poly = Self::new(degree, fit.coefficients.clone())?;
        Ok((poly, fit))
    }

    /// The effective degree.
    fn n(&self) -> usize {
        self.degree.min(MAX_DEGREE) as usize
    }

    /// The coefficient of `x^px y^py` (0 if missing).
    fn coef(&self, px: usize, py: usize) -> f64 {
        let n = self.n();
        let t = px + py;
        // Terms of total degree above t come first: T(n) - T(t) of them, T(d) = (d+1)(d+2)/2.
        let index = (n + 1) * (n + 2) / 2 - (t + 1) * (t + 2) / 2 + py;
        self.coefficients.get(index).copied().unwrap_or(0.0)
    }

    /// The coefficient of `y^k` at `x`: `Σ_px coef(px, k) x^px`.
    fn in_y(&self, x: f64, k: usize) -> f64 {
        (0..=self.n() - k)
            .rev()
            .fold(0.0, |acc, px| acc * x + self.coef(px, k))
    }
}

fn check_degree(degree: u32) -> Result<(), TlsError> {
    if degree > MAX_DEGREE {
        return Err(TlsError::BadDegree {
            degree,
            max: MAX_DEGREE,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Direct evaluation from the term list, for comparison.
    fn naive(p: &BivariatePoly, x: f64, y: f64) -> f64 {
        BivariatePoly::terms(p.degree)
            .iter()
            .zip(&p.coefficients)
            .map(|(&(px, py), c)| c * x.powi(px as i32) * y.powi(py as i32))
            .sum()
    }

    fn sample(degree: u32) -> BivariatePoly {
        let count = BivariatePoly::term_count(degree);
        let coefficients = (0..count)
            .map(|i| 0.3 * i as f64 - 1.1 + 0.07 * (i * i) as f64)
            .collect();
        BivariatePoly::new(degree, coefficients).unwrap()
    }

    #[test]
    fn term_order_matches_the_paper() {
        assert_eq!(
            BivariatePoly::terms(2),
            vec![(2, 0), (1, 1), (0, 2), (1, 0), (0, 1), (0, 0)]
        );
        assert_eq!(BivariatePoly::terms(0), vec![(0, 0)]);
        for d in 0..=MAX_DEGREE {
            assert_eq!(BivariatePoly::terms(d).len(), BivariatePoly::term_count(d));
        }
    }

    #[test]
    fn eval_and_derivatives_match_naive_forms() {
        let h = 1e-6;
        for degree in 0..=MAX_DEGREE {
            let p = sample(degree);
            for &(x, y) in &[(0.0, 0.0), (0.7, 1.3), (-1.2, 0.4), (1.1, -0.9)] {
                let want = naive(&p, x, y);
                assert!(
                    (p.eval(x, y) - want).abs() <= 1e-12 * (1.0 + want.abs()),
                    "degree {degree}"
                );
                let dx = (naive(&p, x + h, y) - naive(&p, x - h, y)) / (2.0 * h);
                let dy = (naive(&p, x, y + h) - naive(&p, x, y - h)) / (2.0 * h);
                assert!(
                    (p.d_dx(x, y) - dx).abs() <= 1e-6 * (1.0 + dx.abs()),
                    "d_dx degree {degree}"
                );
                assert!(
                    (p.d_dy(x, y) - dy).abs() <= 1e-6 * (1.0 + dy.abs()),
                    "d_dy degree {degree}"
                );
            }
        }
    }

    #[test]
    fn coefficients_in_y_reproduce_eval() {
        let p = sample(3);
        let mut c = [f64::NAN; 6];
        p.coefficients_in_y(0.8, &mut c);
        assert_eq!(&c[4..], &[0.0, 0.0]);
        let y: f64 = -0.6;
        let sum: f64 = c
            .iter()
            .enumerate()
            .map(|(k, ck)| ck * y.powi(k as i32))
            .sum();
        assert!((sum - p.eval(0.8, y)).abs() < 1e-12);
        // Quadratic [a, b, c, d, e, f]: c0 = a x² + d x + f, c1 = b x + e, c2 = c.
        let q = BivariatePoly::new(2, vec![1.0, 2.0, 3.0, 4.0, 5.0, 6.0]).unwrap();
        let mut short = [0.0; 2];
        q.coefficients_in_y(2.0, &mut short);
        assert_eq!(short, [4.0 + 8.0 + 6.0, 4.0 + 5.0]);
    }

    #[test]
    fn new_checks_count_finiteness_and_degree() {
        assert_eq!(
            BivariatePoly::new(2, vec![0.0; 5]),
            Err(TlsError::ShapeMismatch {
                what: "coefficients",
                expected: 6,
                found: 5
            })
        );
        assert_eq!(
            BivariatePoly::new(1, vec![0.0, f64::INFINITY, 0.0]),
            Err(TlsError::NonFiniteCoefficient {
                index: 1,
                value: f64::INFINITY
            })
        );
        assert_eq!(
            BivariatePoly::new(9, vec![]),
            Err(TlsError::BadDegree {
                degree: 9,
                max: MAX_DEGREE
            })
        );
    }

    #[test]
    fn malformed_struct_does_not_panic() {
        let p = BivariatePoly {
            degree: u32::MAX,
            coefficients: vec![1.0],
        };
        assert!(p.eval(1.0, 2.0).is_finite());
        assert!(p.d_dx(1.0, 2.0).is_finite() && p.d_dy(1.0, 2.0).is_finite());
        p.coefficients_in_y(1.0, &mut [0.0; 3]);
    }

    #[test]
    fn fit_rejects_bad_samples() {
        let o = FitOptions::default();
        let e = BivariatePoly::fit(&[1.0, 2.0], &[1.0], &[1.0, 2.0], 1, Method::Tls, &o);
        assert_eq!(
            e.unwrap_err(),
            TlsError::ShapeMismatch {
                what: "ys",
                expected: 2,
                found: 1
            }
        );
        let xs = [0.0, 1.0, 2.0, 3.0];
        let e = BivariatePoly::fit(&xs, &xs, &[0.0, 1.0, f64::NAN, 0.0], 1, Method::Ols, &o);
        assert!(matches!(
            e,
            Err(TlsError::NonFinite {
                row: 2,
                column: 2,
                ..
            })
        ));
    }

    #[test]
    fn mixed_fit_defaults_to_exact_constant_column() {
        let xs = [0.0, 1.0, 2.0, 0.5, 1.5, 2.5];
        let ys = [0.0, 0.3, 0.1, 1.0, 0.7, 0.2];
        let zs: Vec<f64> = xs.iter().zip(&ys).map(|(x, y)| 2.0 * x - y + 0.5).collect();
        let (p, fit) =
            BivariatePoly::fit(&xs, &ys, &zs, 1, Method::MixedTls, &FitOptions::default()).unwrap();
        assert_eq!(fit.method, Method::MixedTls);
        for (c, want) in p.coefficients.iter().zip([2.0, -1.0, 0.5]) {
            assert!((c - want).abs() < 1e-12);
        }
    }
}
