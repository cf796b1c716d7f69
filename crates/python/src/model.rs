//! `Model`: a (calibrated) hand model with its marker set, as `MODEL.json` holds it, and
//! `calibrate`.

use std::path::PathBuf;

use handpose::calibration::Calibration;
use handpose::kinematics::{Digit, HandModel, MarkerSet, Side};
use handpose::pipeline;
use handpose::tracking::TrackerParams;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors;
use crate::markers::Markers;

/// A hand model: the subject's scales and geometry, its side and, when calibrated, the
/// calibrated marker set and what the calibration found.
///
/// Made by `calibrate`, or read from a `MODEL.json` with `Model.load`.
#[pyclass(frozen, module = "handpose")]
pub struct Model {
    /// The model.
    pub model: HandModel,
    /// The calibrated marker set, when there is one.
    pub markerset: Option<MarkerSet>,
    /// The calibration that made the model (not kept in `MODEL.json`).
    pub calibration: Option<Calibration>,
    /// The `calibration` section of `MODEL.json`.
    pub section: Option<serde_json::Value>,
    /// The file it was loaded from (absolute where it can be), for `report.json`'s `model`.
    pub path: Option<PathBuf>,
}

/// A side from its name.
pub fn parse_side(hand: &str) -> PyResult<Side> {
    match hand {
        "right" => Ok(Side::Right),
        "left" => Ok(Side::Left),
        _ => Err(errors::input(format!(
            "hand {hand:?}: expected \"right\" or \"left\""
        ))),
    }
}

/// A JSON value as the Python object `json.loads` makes of it.
pub fn json_to_py<'py>(py: Python<'py>, v: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v)
        .map_err(|e| errors::input(format!("cannot encode the result as JSON: {e}")))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// `[a, b]`, the frame range `a..b` (0-based, `b` exclusive, `None`: that end of `len`).
pub fn frame_range(
    frames: Option<(Option<usize>, Option<usize>)>,
    len: usize,
) -> Option<std::ops::Range<usize>> {
    frames.map(|(a, b)| a.unwrap_or(0)..b.unwrap_or(len))
}

/// Scales the average hand of `hand` (`"right"` or `"left"`) to the subject in `markers`, a
/// grasping sequence (the paper's calibration, as `handpose calibrate`): per digit the two
/// scale factors, with the calibrated marker placement. `markerset` is a shipped set
/// (`lien7`, `dorsum3-tips`, `glove13`), a marker-set file, or `None` for the shipped set
/// that best matches the labels; `frames` a `(start, stop)` range (0-based, stop exclusive,
/// either may be `None`); `seed` seeds the search. Runs without holding the GIL.
#[pyfunction]
#[pyo3(signature = (markers, markerset=Some("glove13".to_string()), hand="right", frames=None, seed=0))]
pub fn calibrate(
    py: Python<'_>,
    markers: PyRef<'_, Markers>,
    markerset: Option<String>,
    hand: &str,
    frames: Option<(Option<usize>, Option<usize>)>,
    seed: u64,
) -> PyResult<Model> {
    let side = parse_side(hand)?;
    let path = markers.path.clone();
    let at = |e| errors::at(path.as_deref(), e);
    let seq = pipeline::strip_prefixes(markers.seq());
    let set = pipeline::resolve_markerset(markerset.as_deref(), seq.names()).map_err(at)?;
    let seq = match frame_range(frames, seq.frame_count()) {
        Some(r) => seq.slice(r).map_err(|e| at(e.into()))?,
        None => seq,
    };
    let (warning, cal) = py.detach(|| {
        let w = pipeline::hand_warning(
            &seq,
            &HandModel::average(side),
            &set,
            &TrackerParams::default(),
        );
        (w, pipeline::calibrate(&seq, &set, side, seed))
    });
    if let Some(w) = warning {
        errors::warn(py, &w)?;
    }
    let cal = cal.map_err(at)?;
    let section = serde_json::to_value(pipeline::calibration_section(&cal, None)).ok();
    Ok(Model {
        model: cal.model.clone(),
        markerset: Some(cal.markerset.clone()),
        calibration: Some(cal),
        section,
        path: None,
    })
}

impl Model {
    /// The `calibration` section's entry for each digit, by name.
    fn digit_section(&self, d: Digit) -> Option<&serde_json::Value> {
        self.section.as_ref()?.get("digits")?.get(d.name())
    }
}

#[pymethods]
impl Model {
    /// The average hand of `hand` (`"right"` or `"left"`), uncalibrated.
    #[staticmethod]
    #[pyo3(signature = (hand="right"))]
    fn average(hand: &str) -> PyResult<Model> {
        Ok(Model {
            model: HandModel::average(parse_side(hand)?),
            markerset: None,
            calibration: None,
            section: None,
            path: None,
        })
    }

    /// Reads a `MODEL.json` (as `calibrate` or `handpose calibrate` writes it), as the
    /// `handpose` command reads it (its marker set's names spelled as the shipped sets').
    #[staticmethod]
    fn load(py: Python<'_>, path: PathBuf) -> PyResult<Model> {
        let f = py
            .detach(|| pipeline::read_model_file(&path))
            .map_err(errors::model_file)?;
        Ok(Model {
            model: f.model,
            markerset: f.markerset,
            calibration: None,
            section: f.extra,
            path: Some(std::fs::canonicalize(&path).unwrap_or(path)),
        })
    }

    /// Writes `MODEL.json` to `path`, whole or not at all. A model from `calibrate` is
    /// written as `handpose calibrate` writes it, with the calibration pictures
    /// `NAME.calibration.png/.svg` beside it; a loaded model as it was read (its set's names
    /// spelled as [`Model::load`] read them).
    fn save(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.detach(|| match &self.calibration {
            Some(cal) => pipeline::write_calibration(&path, cal, None).map(|_| ()),
            None => handpose::io::model_json::write_model(
                &path,
                &self.model,
                self.markerset.as_ref(),
                self.section.as_ref(),
            )
            .map_err(Into::into),
        })
        .map_err(errors::pipeline)
    }

    /// `"right"` or `"left"`.
    #[getter]
    fn hand(&self) -> &'static str {
        self.model.side.name()
    }

    /// The name of the calibrated marker set (`None` without one).
    #[getter]
    fn markerset(&self) -> Option<String> {
        self.markerset.as_ref().map(|s| s.name.clone())
    }

    /// The marker names of the calibrated marker set, in order (`[]` without one).
    #[getter]
    fn marker_names(&self) -> Vec<String> {
        self.markerset
            .as_ref()
            .map(|s| s.markers.iter().map(|m| m.name.clone()).collect())
            .unwrap_or_default()
    }

    /// Per digit (`thumb`, `index`, `middle`, `ring`, `little`): the two scale factors
    /// `(s1, s2)` (below and above the MP joint).
    #[getter]
    fn scales<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for digit in Digit::ALL {
            d.set_item(digit.name(), self.model.scale(digit))?;
        }
        Ok(d)
    }

    /// Per digit: the two scaled segment lengths, mm.
    #[getter]
    fn segment_lengths_mm<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for digit in Digit::ALL {
            d.set_item(digit.name(), self.model.segment_lengths_mm(digit))?;
        }
        Ok(d)
    }

    /// Per digit: the calibration's verdict, `"determined"` or `"undetermined: REASON"`
    /// (empty for an uncalibrated model).
    #[getter]
    fn verdicts<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for digit in Digit::ALL {
            let Some(s) = self.digit_section(digit) else {
                continue;
            };
            let verdict = s.get("verdict").and_then(|v| v.as_str()).unwrap_or("");
            let text = match s.get("reason").and_then(|r| r.as_str()) {
                Some(r) => format!("{verdict}: {r}"),
                None => verdict.to_string(),
            };
            d.set_item(digit.name(), text)?;
        }
        Ok(d)
    }

    /// Per marker of the calibrated set: the calibrated fit's residuals, a dict
    /// `{name: {"mean_mm", "max_mm", "frames"}}` (empty for an uncalibrated model).
    #[getter]
    fn residuals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let list = self
            .section
            .as_ref()
            .and_then(|s| s.get("marker_residuals"))
            .and_then(|r| r.as_array());
        for r in list.into_iter().flatten() {
            let name = r.get("name").and_then(|n| n.as_str()).unwrap_or("");
            let mut entry = r.clone();
            if let Some(o) = entry.as_object_mut() {
                o.remove("name");
            }
            d.set_item(name, json_to_py(py, &entry)?)?;
        }
        Ok(d)
    }

    /// The whole `calibration` section of `MODEL.json` as a dict (`None` without one).
    #[getter]
    fn calibration<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyAny>>> {
        self.section.as_ref().map(|s| json_to_py(py, s)).transpose()
    }

    fn __repr__(&self) -> String {
        format!(
            "Model({} hand{})",
            self.model.side.name(),
            self.markerset
                .as_ref()
                .map(|s| format!(", marker set {}", s.name))
                .unwrap_or_default()
        )
    }
}
