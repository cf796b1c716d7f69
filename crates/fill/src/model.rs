//! The calibrated hand model's digit chains as the fill reads them
//! ([`crate::Method::ModelChain`]): where each digit marker of the set sits on its chain,
//! and where the palm markers sit in the palm frame.

use handpose_kinematics::glam::{DMat3, DVec3};
use handpose_kinematics::{
    ChainPlace, Digit, DigitAngles, DigitChain, HandModel, KinematicsError, MarkerPlace, MarkerSet,
    Side,
};

/// The scaled digit chains of a calibrated model and the places of a marker set's markers
/// on them: the geometry of [`crate::Method::ModelChain`]. Made once per model and set
/// ([`FillModel::new`]); cheap (no solution tables).
#[derive(Debug, Clone, PartialEq)]
pub struct FillModel {
    chains: Vec<DigitChain>,
    side: Side,
    /// Per marker of the set: its place on a chain (`None`: a palm marker).
    places: Vec<Option<ChainPlace>>,
    /// Per marker of the set: its position in the palm frame, mirrored to the hand's side
    /// (`None`: a digit marker).
    palm: Vec<Option<DVec3>>,
}

impl crate::FillParams {
    /// The default parameters with `model`'s chains for `set` (the `model-chain` member):
    /// the fill of `handpose fill --model`, `track --offline` and the Python `fill`.
    ///
    /// # Errors
    /// The model's or the set's [`KinematicsError`].
    pub fn with_model(model: &HandModel, set: &MarkerSet) -> Result<Self, KinematicsError> {
        Ok(Self {
            model: Some(std::sync::Arc::new(FillModel::new(model, set)?)),
            ..Self::default()
        })
    }
}

impl FillModel {
    /// The chains of `model` and the places of `set`'s markers on them (the set's marker
    /// order is the fill's).
    pub fn new(model: &HandModel, set: &MarkerSet) -> Result<FillModel, KinematicsError> {
        model.validate()?;
        let chains = Digit::ALL
            .iter()
            .map(|&d| {
                let (s1, s2) = model.scale(d);
                DigitChain::new(d, model.digits.get(d), s1, s2)
            })
            .collect::<Result<Vec<_>, _>>()?;
        let placed: Vec<MarkerPlace> = set
            .markers
            .iter()
            .map(|m| m.attach.place(|d| &chains[d.index()]))
            .collect();
        let places = placed.iter().map(|p| p.chain()).collect();
        let palm = placed
            .iter()
            .map(|p| match *p {
                MarkerPlace::Palm(q) => Some(model.side.mirror(q)),
                MarkerPlace::Chain(_) => None,
            })
            .collect();
        Ok(FillModel {
            chains,
            side: model.side,
            places,
            palm,
        })
    }

    /// The digit ([`Digit::index`]) of marker `m`, `None` for a palm marker.
    pub fn digit_of(&self, m: usize) -> Option<usize> {
        self.places
            .get(m)
            .copied()
            .flatten()
            .map(|p| p.digit.index())
    }

    /// The chain of digit `d` ([`Digit::index`]).
    pub fn chain(&self, d: usize) -> &DigitChain {
        &self.chains[d]
    }

    /// Marker `m` (a digit marker) for its digit's angles `a`, in the palm frame mirrored
    /// to the hand's side (the frame of [`FillModel::palm_position`]).
    pub fn marker(&self, m: usize, a: &DigitAngles) -> Option<DVec3> {
        let p = self.places.get(m).copied().flatten()?;
        Some(
            self.side
                .mirror(p.position(&self.chains[p.digit.index()], a)),
        )
    }

    /// Marker `m` (a digit marker) for its digit's angles `a` with the frame of the link it
    /// is on (columns: along the link, toward the nail, across), in the same frame as
    /// [`FillModel::marker`]: a point fixed on the link is `position + frame · local`.
    pub fn marker_frame(&self, m: usize, a: &DigitAngles) -> Option<(DVec3, DMat3)> {
        let p = self.places.get(m).copied().flatten()?;
        let c = &self.chains[p.digit.index()];
        let at = |along: f64, dorsal: f64| self.side.mirror(c.link_point(a, p.link, along, dorsal));
        let q = at(p.along_mm, p.dorsal_mm);
        let o = at(0.0, 0.0);
        let ex = (at(1.0, 0.0) - o).normalize();
        let ey = (at(0.0, 1.0) - o).normalize();
        Some((q, DMat3::from_cols(ex, ey, ex.cross(ey))))
    }

    /// Palm marker `m`'s position in the palm frame, mirrored to the hand's side.
    pub fn palm_position(&self, m: usize) -> Option<DVec3> {
        self.palm.get(m).copied().flatten()
    }

    /// The palm markers (set indices).
    pub fn palm_markers(&self) -> Vec<usize> {
        (0..self.palm.len())
            .filter(|&m| self.palm[m].is_some())
            .collect()
    }
}
