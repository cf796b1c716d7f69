//! `track`, `track_many` and their result `Tracked`: the streaming tracker over a whole
//! recording, as `handpose track` runs it.

use std::path::PathBuf;

use handpose::io::Format;
use handpose::io::tables::MarkerEstimate;
use handpose::kinematics::{DOF_NAMES, MarkerSet};
use handpose::markers::MarkerSequence;
use handpose::pipeline::{self, MarkerSetChoice, PipelineError, Report, TrackOptions};
use handpose::tracking::{Assignment, IkMode, TrackerParams};
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use rayon::prelude::*;

use crate::errors;
use crate::markers::{Markers, samples_array};
use crate::model::{Model, json_to_py};

/// The words of the codes in `Tracked.marker_status` (0, 1, 2), as `markers.csv` writes them.
pub const STATUS_WORDS: [&str; 3] = ["observed", "predicted", "missing"];

/// The tracker options a Python call can give (`**config` of `track`), as `handpose track`'s
/// flags of the same names.
struct Options {
    markerset: Option<String>,
    track: TrackOptions,
}

/// The options from `unlabeled`, `offline` and the keyword arguments.
fn options(
    unlabeled: bool,
    offline: bool,
    config: Option<&Bound<'_, PyDict>>,
) -> PyResult<Options> {
    let mut c = TrackerParams::default();
    let mut markerset = None;
    let mut smooth_hz: Option<f64> = None;
    let mut max_gap_s: Option<f64> = None;
    let mut tips_only = false;
    for (k, v) in config.into_iter().flat_map(|d| d.iter()) {
        let key: String = k.extract()?;
        let bad = |e: PyErr| errors::input(format!("{key}: {e}"));
        match key.as_str() {
            "markerset" => markerset = v.extract::<Option<String>>().map_err(bad)?,
            "seed" => c.seed = v.extract().map_err(bad)?,
            "paper" => {
                if v.extract::<bool>().map_err(bad)? {
                    c.mode = IkMode::Paper;
                }
            }
            "assignment" => {
                c.assignment = match v.extract::<String>().map_err(bad)?.as_str() {
                    "optimal" => Assignment::Optimal,
                    "greedy" => Assignment::Greedy,
                    other => {
                        return Err(errors::input(format!(
                            "assignment {other:?}: expected \"optimal\" or \"greedy\""
                        )));
                    }
                }
            }
            "gate_mm" => c.gate_mm = v.extract().map_err(bad)?,
            "ghost_cost_mm" => c.ghost_cost_mm = v.extract().map_err(bad)?,
            "tips_only" => tips_only = v.extract().map_err(bad)?,
            "smooth_hz" => smooth_hz = v.extract().map_err(bad)?,
            "max_gap_s" => max_gap_s = v.extract().map_err(bad)?,
            _ => {
                return Err(errors::input(format!(
                    "unknown option {key:?}; expected markerset, seed, paper, assignment, gate_mm, ghost_cost_mm, tips_only, smooth_hz, max_gap_s"
                )));
            }
        }
    }
    c.fit_link_markers = !tips_only;
    c.validate().map_err(|e| errors::input(e.to_string()))?;
    if offline && unlabeled {
        return Err(errors::input(
            "offline reads the file's labels: fill an unlabeled recording first, then track the filled one offline",
        ));
    }
    if let Some(hz) = smooth_hz
        && !(hz > 0.0 && hz.is_finite())
    {
        return Err(errors::input(format!(
            "smooth_hz must be positive, got {hz}"
        )));
    }
    if !offline && (smooth_hz.is_some() || max_gap_s.is_some()) {
        return Err(errors::input(
            "smooth_hz and max_gap_s apply to the offline estimate: pass offline=True",
        ));
    }
    if let Some(s) = max_gap_s
        && (s.is_nan() || s < 0.0)
    {
        return Err(errors::input(format!("max_gap_s must be >= 0, got {s}")));
    }
    Ok(Options {
        markerset,
        track: TrackOptions {
            unlabeled,
            config: c,
            offline,
            smooth_hz,
            max_gap_s,
        },
    })
}

/// One recording to track, prepared with the GIL held.
struct Job {
    markers: Py<Markers>,
    seq: MarkerSequence,
    set: MarkerSet,
    choice: MarkerSetChoice,
    warnings: Vec<String>,
}

fn prepare(markers: &Bound<'_, Markers>, model: &Model, opts: &Options) -> PyResult<Job> {
    let m = markers.get();
    let seq = pipeline::strip_prefixes(m.seq());
    let chosen = pipeline::choose_track_markerset(
        opts.markerset.as_deref(),
        model.markerset.as_ref(),
        seq.names(),
    )
    .map_err(|e| errors::at(m.path.as_deref(), e))?;
    Ok(Job {
        markers: markers.clone().unbind(),
        seq,
        set: chosen.set,
        choice: chosen.choice,
        warnings: chosen.warnings,
    })
}

/// Tracks a prepared recording (no Python object touched: runs detached; the error is
/// made lazily, without the interpreter).
fn run(job: Job, model: &Model, opts: &Options) -> PyResult<Tracked> {
    let m = job.markers.get();
    let mut warnings = job.warnings;
    warnings.extend(pipeline::hand_warning(
        &job.seq,
        &model.model,
        &job.set,
        &opts.track.config,
    ));
    let mut tracked = pipeline::track(&job.seq, &model.model, &job.set, &opts.track, &mut |_| {})
        .map_err(|e| errors::at(m.path.as_deref(), e))?;
    tracked.up_axis = m.format.and_then(pipeline::up_axis_of);
    let mut report = pipeline::report(&tracked, &job.seq);
    report.input = m.path.as_ref().map(|p| p.display().to_string());
    report.model = model_path(model);
    report.markerset = job.choice;
    report.warnings = m.file.warnings.clone();
    report.warnings.extend(warnings.iter().cloned());
    Ok(Tracked {
        markers: job.markers,
        seq: job.seq,
        tracked,
        report,
        warnings,
    })
}

/// `report.json`'s `model`: the file the model was loaded from (`None` in memory).
fn model_path(model: &Model) -> Option<String> {
    model.path.as_ref().map(|p| p.display().to_string())
}

/// Tracks every frame of `markers` with `model` (as `handpose track`): the 27 joint angles
/// per frame, every marker of the set observed, predicted or missing, the paper's fit
/// error, the identification events.
///
/// `unlabeled`: trust the labels of the first frame only; every later frame is the
/// anonymous set of all its points. `offline`: fill every gap from both sides first, then
/// track (needs labels). Keyword options, as the command's flags: `markerset` (a shipped
/// set or file; default the model's calibrated set), `seed`, `paper` (the paper's IK
/// instead of the exact one), `assignment` (`"optimal"` or `"greedy"`), `gate_mm`,
/// `ghost_cost_mm`, `tips_only`, `smooth_hz` and `max_gap_s` (with `offline`). Runs without holding the GIL.
#[pyfunction]
#[pyo3(signature = (markers, model, unlabeled=false, offline=false, **config))]
pub fn track(
    py: Python<'_>,
    markers: &Bound<'_, Markers>,
    model: PyRef<'_, Model>,
    unlabeled: bool,
    offline: bool,
    config: Option<&Bound<'_, PyDict>>,
) -> PyResult<Tracked> {
    let opts = options(unlabeled, offline, config)?;
    let job = prepare(markers, &model, &opts)?;
    let model = &*model;
    let t = py.detach(|| run(job, model, &opts))?;
    for w in &t.warnings {
        errors::warn(py, w)?;
    }
    Ok(t)
}

/// Tracks each recording of `markers` (a list of `Markers`) with `model`, in parallel on
/// all cores; the options are `track`'s. Returns one `Tracked` per recording, in order,
/// each equal to what `track` gives for it; the first failure raises.
#[pyfunction]
#[pyo3(signature = (markers, model, unlabeled=false, offline=false, **config))]
pub fn track_many(
    py: Python<'_>,
    markers: Vec<Bound<'_, Markers>>,
    model: PyRef<'_, Model>,
    unlabeled: bool,
    offline: bool,
    config: Option<&Bound<'_, PyDict>>,
) -> PyResult<Vec<Tracked>> {
    let opts = options(unlabeled, offline, config)?;
    let jobs = markers
        .iter()
        .map(|m| prepare(m, &model, &opts))
        .collect::<PyResult<Vec<Job>>>()?;
    let model = &*model;
    let results: Vec<_> =
        py.detach(|| jobs.into_par_iter().map(|j| run(j, model, &opts)).collect());
    let mut out = Vec::with_capacity(results.len());
    for r in results {
        let t = r?;
        for w in &t.warnings {
            errors::warn(py, w)?;
        }
        out.push(t);
    }
    Ok(out)
}

/// The result of `track`: per frame the 27 joint values and every marker's estimate.
#[pyclass(frozen, module = "handpose")]
pub struct Tracked {
    /// The recording tracked.
    markers: Py<Markers>,
    /// Its sequence with `Subject:` prefixes stripped (what was tracked).
    seq: MarkerSequence,
    tracked: pipeline::Tracked,
    report: Report,
    warnings: Vec<String>,
}

impl Tracked {
    fn frames(&self) -> usize {
        self.tracked.estimates.len()
    }

    /// The tracked markers' estimates, as `markers.csv` holds them.
    fn table(&self) -> handpose::io::tables::MarkerTable {
        pipeline::marker_table(&self.tracked)
    }

    /// The recording with the hand markers' gaps filled by the predictions, under the
    /// file's own labels.
    fn filled(&self) -> Result<MarkerSequence, PipelineError> {
        let names = self.markers.get().seq().names().to_vec();
        pipeline::filled_sequence(&self.tracked, &self.seq).and_then(|f| Ok(f.with_names(names)?))
    }
}

#[pymethods]
impl Tracked {
    /// The joint values, float64 frames x 27 in `dof_names` order: the wrist translation
    /// in mm, every angle in degrees (the numbers of `joints.csv`).
    #[getter]
    fn joints<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let flat: Vec<f64> = self
            .tracked
            .estimates
            .iter()
            .flat_map(|e| e.posture.to_dof_degrees())
            .collect();
        Array2::from_shape_vec((self.frames(), DOF_NAMES.len()), flat)
            .expect("frames x 27")
            .into_pyarray(py)
    }

    /// The 27 DOF names, the columns of `joints`.
    #[getter]
    fn dof_names(&self) -> Vec<&'static str> {
        DOF_NAMES.to_vec()
    }

    /// Each frame's time, s (`frame / rate_hz`, as `joints.csv`).
    #[getter]
    fn times_s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let r = self.tracked.rate_hz;
        Array1::from_iter((0..self.frames()).map(|k| k as f64 / r)).into_pyarray(py)
    }

    /// The frame rate, Hz.
    #[getter]
    fn rate_hz(&self) -> f64 {
        self.tracked.rate_hz
    }

    /// The marker set's marker names, the columns of `marker_status` and `marker_positions`.
    #[getter]
    fn marker_names(&self) -> Vec<String> {
        self.tracked
            .markerset
            .markers
            .iter()
            .map(|m| m.name.clone())
            .collect()
    }

    /// The name of the marker set tracked with.
    #[getter]
    fn markerset(&self) -> String {
        self.tracked.markerset.name.clone()
    }

    /// Per frame and marker of the set: 0 observed, 1 predicted, 2 missing (int8, frames x
    /// markers; the words are `handpose.MARKER_STATUS`).
    #[getter]
    fn marker_status<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<i8>> {
        let t = self.table();
        let m = t.names.len();
        let flat: Vec<i8> = t
            .frames
            .iter()
            .flatten()
            .map(|e| match e {
                MarkerEstimate::Observed(_) => 0,
                MarkerEstimate::Predicted(_) => 1,
                MarkerEstimate::Missing => 2,
            })
            .collect();
        Array2::from_shape_vec((t.frames.len(), m), flat)
            .expect("frames x markers")
            .into_pyarray(py)
    }

    /// Per frame and marker of the set: the estimated position, mm (observed or predicted;
    /// NaN where missing), float64 frames x markers x 3.
    #[getter]
    fn marker_positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f64>> {
        let t = self.table();
        let samples: Vec<_> = t.frames.iter().flatten().map(|e| e.position()).collect();
        let a: Array3<f64> = samples_array(&samples, t.frames.len(), t.names.len());
        a.into_pyarray(py)
    }

    /// Per frame, the paper's fit error `e(j) = sum d_i / sum L_i` (NaN when no tip was
    /// observed).
    #[getter]
    fn fit_error<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        Array1::from_iter(
            self.tracked
                .estimates
                .iter()
                .map(|e| e.fit_error.unwrap_or(f64::NAN)),
        )
        .into_pyarray(py)
    }

    /// The identification events (a marker disappeared, reappeared, re-identified, a
    /// ghost or glitch rejected...), each a dict as in `report.json`.
    #[getter]
    fn events<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &self.report.events)
    }

    /// The run's summary, the contents of `report.json` as a dict.
    #[getter]
    fn report<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json_to_py(py, &self.report)
    }

    /// The warnings of the run (also shown as `UserWarning`s).
    #[getter]
    fn warnings(&self) -> Vec<String> {
        self.warnings.clone()
    }

    /// The recording with the gaps of the hand markers filled by the run's predictions
    /// (flagged computed), under its own labels: `markers_filled.*` of `write`.
    fn filled_markers(&self) -> PyResult<Markers> {
        let seq = self.filled().map_err(errors::pipeline)?;
        Ok(Markers::from_sequence(seq))
    }

    /// The joint table as a pandas DataFrame, as `joints.csv`: columns `frame`, `time_s`,
    /// then the 27 DOF.
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        py.import("handpose._frames")?.call_method1(
            "joints_frame",
            (self.dof_names(), self.times_s(py), self.joints(py)),
        )
    }

    /// The marker estimates as a pandas DataFrame, as `markers.csv`: one row per frame and
    /// marker, columns `frame, time_s, marker, x_mm, y_mm, z_mm, status`.
    fn markers_to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let status = PyList::new(py, STATUS_WORDS)?;
        py.import("handpose._frames")?.call_method1(
            "markers_frame",
            (
                self.marker_names(),
                self.times_s(py),
                self.marker_positions(py),
                self.marker_status(py),
                status,
            ),
        )
    }

    /// Writes the outputs of `handpose track` into the directory `dir` (created if
    /// needed), whole or not at all: `joints.csv`, `joints.mot`, `markers.csv`,
    /// `report.json`, `pose.bvh`, the fit-error and posture pictures, and
    /// `markers_filled.<ext>` (the input's format; `.csv` for markers made in memory).
    /// Returns the paths written.
    fn write(&self, py: Python<'_>, dir: PathBuf) -> PyResult<Vec<PathBuf>> {
        py.detach(|| {
            let m = self.markers.get();
            let filled = self.filled()?;
            let format = m.format.unwrap_or(Format::Csv);
            let mut report = self.report.clone();
            pipeline::write_track_outputs(
                &dir,
                &self.tracked,
                &mut report,
                &filled,
                &m.file.metadata,
                format,
            )
        })
        .map_err(|e| errors::at(Some(&dir), e))
    }

    fn __len__(&self) -> usize {
        self.frames()
    }

    fn __repr__(&self) -> String {
        format!(
            "Tracked({} frames, marker set {}, fit error mean {:.4})",
            self.frames(),
            self.tracked.markerset.name,
            self.report.fit_error.mean
        )
    }
}
