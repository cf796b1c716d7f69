//! The search box.

use crate::GaError;

/// A box `lower[i] <= x[i] <= upper[i]` of finite bounds (a dimension may have zero width).
#[derive(Debug, Clone, PartialEq)]
pub struct Bounds {
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl Bounds {
    /// Checks and builds a box.
    ///
    /// # Errors
    /// [`GaError::EmptyBounds`], [`GaError::BoundsLength`], or [`GaError::InvalidBound`]
    /// when a bound is NaN or infinite, `lower > upper`, or `upper − lower` overflows.
    pub fn new(lower: Vec<f64>, upper: Vec<f64>) -> Result<Self, GaError> {
        if lower.len() != upper.len() {
            return Err(GaError::BoundsLength {
                lower: lower.len(),
                upper: upper.len(),
            });
        }
        if lower.is_empty() {
            return Err(GaError::EmptyBounds);
        }
        for (index, (&lo, &hi)) in lower.iter().zip(&upper).enumerate() {
            if !(lo.is_finite() && hi.is_finite() && lo <= hi && (hi - lo).is_finite()) {
                return Err(GaError::InvalidBound {
                    index,
                    lower: lo,
                    upper: hi,
                });
            }
        }
        Ok(Self { lower, upper })
    }

    /// The cube `[lower, upper]^dim`.
    ///
    /// # Errors
    /// As [`Bounds::new`].
    pub fn cube(dim: usize, lower: f64, upper: f64) -> Result<Self, GaError> {
        Self::new(vec![lower; dim], vec![upper; dim])
    }

    /// Number of dimensions.
    pub fn dim(&self) -> usize {
        self.lower.len()
    }

    /// Lower bounds.
    pub fn lower(&self) -> &[f64] {
        &self.lower
    }

    /// Upper bounds.
    pub fn upper(&self) -> &[f64] {
        &self.upper
    }

    /// Width `upper[i] − lower[i]` of dimension `i`.
    ///
    /// # Panics
    /// If `i >= self.dim()`.
    pub fn width(&self, i: usize) -> f64 {
        self.upper[i] - self.lower[i]
    }

    /// Clamps `x` into the box; a NaN coordinate becomes the middle of its interval.
    /// Only the first `min(x.len(), dim)` coordinates are touched.
    pub fn clamp(&self, x: &mut [f64]) {
        for ((v, &lo), &hi) in x.iter_mut().zip(&self.lower).zip(&self.upper) {
            *v = if v.is_nan() {
                lo + 0.5 * (hi - lo)
            } else {
                v.clamp(lo, hi)
            };
        }
    }

    /// Whether `x` has the box's dimension and lies inside it (NaN is outside).
    pub fn contains(&self, x: &[f64]) -> bool {
        x.len() == self.dim()
            && x.iter()
                .zip(&self.lower)
                .zip(&self.upper)
                .all(|((&v, &lo), &hi)| lo <= v && v <= hi)
    }

    /// Reflects `v` into `[lower[i], upper[i]]` once, then clamps (for mutation steps).
    pub(crate) fn reflect_gene(&self, i: usize, v: f64) -> f64 {
        let (lo, hi) = (self.lower[i], self.upper[i]);
        let r = if v < lo {
            lo + (lo - v)
        } else if v > hi {
            hi - (v - hi)
        } else {
            v
        };
        if r.is_nan() {
            lo + 0.5 * (hi - lo)
        } else {
            r.clamp(lo, hi)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clamp_and_contains() {
        let b = Bounds::new(vec![0.0, -1.0], vec![1.0, 1.0]).unwrap();
        let mut x = [2.0, f64::NAN];
        assert!(!b.contains(&x));
        b.clamp(&mut x);
        assert_eq!(x, [1.0, 0.0]);
        assert!(b.contains(&x));
        assert!(!b.contains(&[0.5]));
    }

    #[test]
    fn reflection_stays_inside() {
        let b = Bounds::new(vec![0.0], vec![1.0]).unwrap();
        assert_eq!(b.reflect_gene(0, -0.25), 0.25);
        assert_eq!(b.reflect_gene(0, 1.25), 0.75);
        assert_eq!(b.reflect_gene(0, 5.0), 0.0);
        assert_eq!(b.reflect_gene(0, f64::NAN), 0.5);
    }

    #[test]
    fn overflowing_width_is_rejected() {
        let e = Bounds::new(vec![-f64::MAX], vec![f64::MAX]).unwrap_err();
        assert!(matches!(e, GaError::InvalidBound { index: 0, .. }));
    }
}
