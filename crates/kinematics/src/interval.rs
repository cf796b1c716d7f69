//! [`Interval`]: a closed interval of reals, the one type of the crate for "from `min` to
//! `max`": a joint's range of motion ([`crate::model::DigitLimits`]) and the domain a
//! coefficient table was fit over ([`crate::tables::DigitTable`]).

/// The closed interval `[min, max]`. Nothing is checked on construction (a model's limits
/// are checked by [`crate::HandModel::validate`]); with the `serde` feature it is written as
/// the pair `(min, max)`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(from = "(f64, f64)", into = "(f64, f64)")
)]
pub struct Interval {
    /// The lower end.
    pub min: f64,
    /// The upper end.
    pub max: f64,
}

impl Interval {
    /// `[min, max]`.
    #[must_use]
    pub const fn new(min: f64, max: f64) -> Interval {
        Interval { min, max }
    }

    /// Whether `min ≤ x ≤ max` (false for NaN).
    #[must_use]
    pub fn contains(self, x: f64) -> bool {
        self.min <= x && x <= self.max
    }

    /// `max − min`.
    #[must_use]
    pub fn width(self) -> f64 {
        self.max - self.min
    }

    /// Both ends through `f` (degrees to radians, say).
    #[must_use]
    pub fn map(self, f: impl Fn(f64) -> f64) -> Interval {
        Interval::new(f(self.min), f(self.max))
    }
}

impl From<(f64, f64)> for Interval {
    fn from((min, max): (f64, f64)) -> Interval {
        Interval { min, max }
    }
}

impl From<Interval> for (f64, f64) {
    fn from(i: Interval) -> (f64, f64) {
        (i.min, i.max)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ends_belong_and_nan_does_not() {
        let i = Interval::new(-1.0, 2.0);
        assert!(i.contains(-1.0) && i.contains(2.0) && i.contains(0.5));
        assert!(!i.contains(2.0 + 1e-12) && !i.contains(f64::NAN));
        assert_eq!(i.width(), 3.0);
        assert_eq!(i.map(|x| 2.0 * x), Interval::new(-2.0, 4.0));
        assert_eq!(<(f64, f64)>::from(i), (-1.0, 2.0));
        assert_eq!(Interval::from((-1.0, 2.0)), i);
    }
}
