//! [`Scales`]: a digit's two scale factors, the one named type of the workspace for the
//! pair `(s1, s2)` (paper §2: `s1` below the MP joint, `s2` above it).

/// The two scale factors of one digit relative to a model's geometry: `s1` scales the
/// segment below the MP joint (finger: wrist→MCP; thumb: CMC offset and metacarpal), `s2`
/// the phalanges above it. Nothing is checked on construction (a model's scales are checked
/// by [`crate::HandModel::set_scale`] and [`crate::HandModel::validate`] against
/// [`crate::model::SCALE_RANGE`]).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Scales {
    /// Scale of the segment below the MP joint.
    pub s1: f64,
    /// Scale of the phalanges above the MP joint.
    pub s2: f64,
}

impl Scales {
    /// `(s1, s2)`.
    #[must_use]
    pub const fn new(s1: f64, s2: f64) -> Scales {
        Scales { s1, s2 }
    }

    /// The pair `(s1, s2)` (the form [`crate::HandModel::scales`] stores).
    #[must_use]
    pub const fn pair(self) -> (f64, f64) {
        (self.s1, self.s2)
    }
}

impl From<(f64, f64)> for Scales {
    fn from((s1, s2): (f64, f64)) -> Scales {
        Scales { s1, s2 }
    }
}

impl From<Scales> for (f64, f64) {
    fn from(s: Scales) -> (f64, f64) {
        (s.s1, s.s2)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn converts_to_and_from_the_pair_in_order() {
        let s = Scales::from((0.9, 1.1));
        assert_eq!((s.s1, s.s2), (0.9, 1.1));
        assert_eq!(s.pair(), (0.9, 1.1));
        assert_eq!(<(f64, f64)>::from(Scales::new(1.2, 0.8)), (1.2, 0.8));
    }
}
