//! `Hand`: the kinematics of one model — forward kinematics (posture to marker and joint
//! positions) and the single-frame inverse (labeled markers to posture).

use handpose::kinematics::{DOF_NAMES, Hand as RustHand, MarkerSet, Posture};
use handpose::pipeline;
use handpose::tracking::{Tracker, TrackerParams};
use numpy::ndarray::{Array1, Array3, ArrayView1};
use numpy::{IntoPyArray, PyArray1, PyArrayDyn, PyReadonlyArray2, PyReadonlyArrayDyn};
use pyo3::prelude::*;

use crate::errors;
use crate::model::Model;

/// The kinematics of a hand model with a marker set: `fk` places the markers and joints of
/// a posture, `ik` finds the posture of one frame of labeled markers.
#[pyclass(frozen, module = "handpose")]
pub struct Hand {
    hand: RustHand,
    set: MarkerSet,
}

/// A posture from 27 values in `DOF_NAMES` order (mm, degrees).
fn posture(v: ArrayView1<'_, f64>) -> PyResult<Posture> {
    let dof: [f64; 27] = v
        .iter()
        .copied()
        .collect::<Vec<_>>()
        .try_into()
        .map_err(|_| errors::input(format!("a posture has 27 values, got {}", v.len())))?;
    if let Some((name, x)) = DOF_NAMES.iter().zip(&dof).find(|(_, x)| !x.is_finite()) {
        return Err(errors::input(format!("posture {name} is {x}: not finite")));
    }
    Ok(Posture::from_dof_degrees(&dof))
}

/// The postures of a (27,) or (frames, 27) array.
fn postures(a: &PyReadonlyArrayDyn<'_, f64>) -> PyResult<(bool, Vec<Posture>)> {
    let a = a.as_array();
    match a.ndim() {
        1 => Ok((
            false,
            vec![posture(a.view().into_dimensionality().expect("1-D"))?],
        )),
        2 => {
            let a2 = a
                .view()
                .into_dimensionality::<numpy::ndarray::Ix2>()
                .expect("2-D");
            Ok((true, a2.outer_iter().map(posture).collect::<PyResult<_>>()?))
        }
        n => Err(errors::input(format!(
            "a posture array has shape (27,) or (frames, 27), got {n} dimensions"
        ))),
    }
}

#[pymethods]
impl Hand {
    /// The kinematics of `model` with its calibrated marker set, or with `markerset` (a
    /// shipped set name or a marker-set file) when given or when the model has none
    /// (`glove13` then).
    #[new]
    #[pyo3(signature = (model, markerset=None))]
    fn new(model: PyRef<'_, Model>, markerset: Option<String>) -> PyResult<Hand> {
        let set = match (markerset, &model.markerset) {
            (None, Some(s)) => s.clone(),
            (spec, _) => {
                pipeline::resolve_markerset(Some(spec.as_deref().unwrap_or("glove13")), &[])
                    .map_err(errors::pipeline)?
            }
        };
        let hand = RustHand::new(model.model.clone()).map_err(|e| errors::model(e.to_string()))?;
        Ok(Hand { hand, set })
    }

    /// The marker names, the rows of `fk`'s markers and of `ik`'s input.
    #[getter]
    fn marker_names(&self) -> Vec<String> {
        self.set.markers.iter().map(|m| m.name.clone()).collect()
    }

    /// Forward kinematics: the marker positions (mm) of a posture, 27 values in `DOF_NAMES`
    /// order (mm, degrees): shape (markers, 3), or (frames, markers, 3) for a (frames, 27)
    /// array of postures.
    fn fk<'py>(
        &self,
        py: Python<'py>,
        posture: PyReadonlyArrayDyn<'py, f64>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let (many, ps) = postures(&posture)?;
        let m = self.set.markers.len();
        let flat: Vec<f64> = ps
            .iter()
            .flat_map(|p| self.hand.markers(p, &self.set))
            .flat_map(|v| v.to_array())
            .collect();
        let a = Array3::from_shape_vec((ps.len(), m, 3), flat).expect("frames x markers x 3");
        let a = if many {
            a.into_dyn()
        } else {
            a.index_axis_move(numpy::ndarray::Axis(0), 0).into_dyn()
        };
        Ok(a.into_pyarray(py))
    }

    /// The joint centres (mm) of a posture: shape (21, 3): the wrist, then per digit
    /// (thumb ... little) its base joint, two middle joints and chain end.
    fn joints<'py>(
        &self,
        py: Python<'py>,
        posture: PyReadonlyArrayDyn<'py, f64>,
    ) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let (many, ps) = postures(&posture)?;
        let flat: Vec<f64> = ps
            .iter()
            .flat_map(|p| {
                let j = self.hand.joints(p);
                std::iter::once(j.wrist)
                    .chain(j.digits.into_iter().flatten())
                    .flat_map(|v| v.to_array())
                    .collect::<Vec<_>>()
            })
            .collect();
        let a = Array3::from_shape_vec((ps.len(), 21, 3), flat).expect("frames x 21 x 3");
        let a = if many {
            a.into_dyn()
        } else {
            a.index_axis_move(numpy::ndarray::Axis(0), 0).into_dyn()
        };
        Ok(a.into_pyarray(py))
    }

    /// Inverse kinematics of one frame: the posture (27 values, mm and degrees) of labeled
    /// marker positions, shape (markers, 3) in `marker_names` order, NaN rows for markers
    /// not seen (at least two palm markers are needed). This is the tracker's first-frame
    /// solve: the wrist from the palm markers, then each digit.
    fn ik<'py>(
        &self,
        py: Python<'py>,
        markers: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let a = markers.as_array();
        let m = self.set.markers.len();
        if a.shape() != [m, 3] {
            return Err(errors::input(format!(
                "markers has shape {:?}; expected ({m}, 3) for the set's {m} markers",
                a.shape()
            )));
        }
        let samples: Vec<Option<[f64; 3]>> = a
            .outer_iter()
            .map(|p| (!p.iter().any(|v| v.is_nan())).then(|| [p[0], p[1], p[2]]))
            .collect();
        let mut tracker = Tracker::new(
            self.hand.model().clone(),
            self.set.clone(),
            TrackerParams::default(),
        )
        .map_err(|e| errors::model(e.to_string()))?;
        let est = py
            .detach(|| tracker.push_labeled(0.0, &samples))
            .map_err(|e| errors::input(e.to_string()))?;
        Ok(Array1::from_vec(est.posture.to_dof_degrees().to_vec()).into_pyarray(py))
    }

    fn __repr__(&self) -> String {
        format!(
            "Hand({} hand, marker set {})",
            self.hand.side().name(),
            self.set.name
        )
    }
}
