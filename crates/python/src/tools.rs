//! `fill`, `evaluate` and `synth`: what `handpose fill`, `handpose evaluate` and
//! `handpose synth` compute, returned instead of written.

use std::collections::HashMap;
use std::path::Path;

use handpose::evaluate::{EvalOptions, Kinds};
use handpose::fill::FillParams;
use handpose::kinematics::{Digit, Digits, HandModel};
use handpose::pipeline;
use handpose::synth::{DEFAULT_SCALE_RANGE, Motion, SynthParams, generate, random_scales, subject};
use handpose::tracking::TrackerParams;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray2};
use pyo3::prelude::*;

use crate::errors;
use crate::markers::Markers;
use crate::model::{Model, json_to_py, parse_side};

/// Fills every gap of the marker set's markers from both sides (as `handpose fill`): each
/// gap up to `max_gap_s` seconds from the other markers of its digit and the palm, the
/// filled samples flagged computed. `markerset` as in `track` (default: the model's
/// calibrated set when the file has its markers, else the best matching shipped set).
/// Returns `(filled, gaps)`: the filled `Markers` under the file's own labels (writing it
/// keeps the source file's header) and one dict per gap (`marker`, `first_frame`, `len`,
/// `method`, `estimated_error_mm`, `reason`, `time_s`; `method` is `None` for a gap left
/// missing). `unlabeled=True` trusts the labels of the first frame only: the markers are
/// identified by an unlabeled track (seeded by `seed`) first, then filled, the set's markers
/// written as identified and the file's other columns as they were (as `handpose fill
/// --unlabeled`). Runs without holding the GIL.
#[pyfunction]
#[pyo3(signature = (markers, model, max_gap_s=1.0, markerset=None, unlabeled=false, seed=0))]
pub fn fill<'py>(
    py: Python<'py>,
    markers: PyRef<'py, Markers>,
    model: PyRef<'py, Model>,
    max_gap_s: f64,
    markerset: Option<String>,
    unlabeled: bool,
    seed: u64,
) -> PyResult<(Markers, Bound<'py, PyAny>)> {
    if max_gap_s.is_nan() || max_gap_s < 0.0 {
        return Err(errors::input(format!(
            "max_gap_s must be >= 0, got {max_gap_s}"
        )));
    }
    let path = markers.path.clone();
    let at = |e| errors::at(path.as_deref(), e);
    let seq = pipeline::strip_prefixes(markers.seq());
    let chosen = pipeline::choose_track_markerset(
        markerset.as_deref(),
        model.markerset.as_ref(),
        seq.names(),
    )
    .map_err(at)?;
    for w in chosen
        .warnings
        .iter()
        .chain(&pipeline::units_warning(&seq, &chosen.set))
    {
        errors::warn(py, w)?;
    }
    let params = FillParams {
        max_gap_s,
        ..FillParams::with_model(&model.model, &chosen.set).map_err(|e| at(e.into()))?
    };
    let (input, names) = if unlabeled {
        let opts = pipeline::TrackOptions {
            unlabeled: true,
            config: TrackerParams {
                seed,
                ..TrackerParams::default()
            },
            ..pipeline::TrackOptions::default()
        };
        let hand: &HandModel = &model.model;
        let id = py
            .detach(|| {
                pipeline::track(&seq, hand, &chosen.set, &opts, &mut |_| {})
                    .map(|t| t.identified_sequence(&seq))
            })
            .map_err(at)?
            .map_err(|e| at(e.into()))?;
        let names = id.names().to_vec();
        (id, names)
    } else {
        (seq.clone(), markers.seq().names().to_vec())
    };
    let filled = py
        .detach(|| handpose::fill::fill(&input, &chosen.set, &params))
        .map_err(|e| at(e.into()))?;
    let out = filled
        .sequence
        .with_names(names)
        .map_err(|e| at(e.into()))?;
    let gaps = json_to_py(py, &filled.gaps)?;
    for (g, gap) in gaps.try_iter()?.zip(&filled.gaps) {
        g?.set_item("time_s", input.time_s(gap.first_frame))?;
    }
    let mut file = markers.file.clone();
    file.sequence = out;
    file.warnings.clear();
    Ok((
        Markers {
            file,
            format: markers.format,
            path: None,
        },
        gaps,
    ))
}

/// Hides `gaps` stretches of the recording's digit markers where the truth is known, tracks
/// the recording and scores the estimates beside simple baselines (as `handpose evaluate`);
/// returns what `handpose evaluate --json` prints, as a dict. `kinds`: which digit markers
/// may be hidden (`"tips"`, `"links"`); `offline=True` scores the two-sided fill instead
/// of tracking. Runs without holding the GIL.
#[pyfunction]
#[pyo3(signature = (markers, model, markerset=None, gaps=50, min_len=3, max_len=30, seed=0,
    decimate=1, unlabeled=false, distractors=false, kinds=vec!["tips".to_string(), "links".to_string()],
    baselines_offline=false, offline=false))]
#[allow(clippy::too_many_arguments)]
pub fn evaluate<'py>(
    py: Python<'py>,
    markers: PyRef<'py, Markers>,
    model: PyRef<'py, Model>,
    markerset: Option<String>,
    gaps: usize,
    min_len: usize,
    max_len: usize,
    seed: u64,
    decimate: usize,
    unlabeled: bool,
    distractors: bool,
    kinds: Vec<String>,
    baselines_offline: bool,
    offline: bool,
) -> PyResult<Bound<'py, PyAny>> {
    if let Some(k) = kinds
        .iter()
        .find(|k| !["tips", "links"].contains(&k.as_str()))
    {
        return Err(errors::input(format!(
            "kinds: {k:?} is not \"tips\" or \"links\""
        )));
    }
    if distractors && !unlabeled {
        return Err(errors::input("distractors needs unlabeled=True"));
    }
    if offline && (unlabeled || baselines_offline) {
        return Err(errors::input(
            "offline scores the two-sided fill on the file's labels: not with unlabeled or baselines_offline",
        ));
    }
    let path = markers.path.clone();
    let at = |e| errors::at(path.as_deref(), e);
    let named = |e: &dyn std::fmt::Display| match &path {
        Some(p) => errors::input(format!("{}: {e}", p.display())),
        None => errors::input(e.to_string()),
    };
    let seq = pipeline::strip_prefixes(markers.seq());
    let set = match (&markerset, &model.markerset) {
        (None, Some(m)) if pipeline::matching_markers(m, seq.names()) > 0 => m.clone(),
        (spec, _) => pipeline::resolve_markerset(spec.as_deref(), seq.names()).map_err(at)?,
    };
    let opts = EvalOptions {
        gaps,
        min_len,
        max_len,
        seed,
        decimate,
        unlabeled,
        distractors,
        kinds: Kinds {
            tips: kinds.iter().any(|k| k == "tips"),
            links: kinds.iter().any(|k| k == "links"),
        },
        offline_baselines: baselines_offline,
        tracker: TrackerParams {
            seed,
            ..TrackerParams::default()
        },
        ..EvalOptions::default()
    };
    let model = &model.model;
    if offline {
        let eval = py
            .detach(|| handpose::evaluate::evaluate_offline_tracked(&seq, model, &set, &opts))
            .map_err(|e| named(&e))?;
        return json_to_py(py, &eval);
    }
    let eval = py
        .detach(|| handpose::evaluate::evaluate(&seq, model, &set, &opts))
        .map_err(|e| named(&e))?;
    json_to_py(py, &eval)
}

/// The scales of `synth`: `"random"` (from the seed), a JSON file with per-digit `scales`,
/// or a dict `{digit: (s1, s2)}` naming every digit.
fn synth_scales(scales: &Bound<'_, PyAny>, seed: u64) -> PyResult<Digits<(f64, f64)>> {
    if let Ok(s) = scales.extract::<String>() {
        if s == "random" {
            return Ok(random_scales(seed, DEFAULT_SCALE_RANGE));
        }
        return handpose::io::model_json::read_scales(Path::new(&s))
            .map(|f| f.scales)
            .map_err(|e| errors::pipeline(e.into()));
    }
    let map: HashMap<String, (f64, f64)> = scales.extract().map_err(|_| {
        errors::input("scales: expected \"random\", a JSON file or a dict {digit: (s1, s2)}")
    })?;
    let mut out = Digits::from_fn(|_| (f64::NAN, f64::NAN));
    for d in Digit::ALL {
        *out.get_mut(d) = *map
            .get(d.name())
            .ok_or_else(|| errors::input(format!("scales: no entry for the {}", d.name())))?;
    }
    Ok(out)
}

/// A synthetic recording of a scaled subject (as `handpose synth`): `frames` frames at
/// `rate_hz` of `motion` (`grasp`, `fingers`, `abduction`, `wrist`, `mixed`) with
/// `noise_mm` of noise, `occlusions` hidden stretches and `ghosts` extra points. Returns
/// `(markers, truth, joints)`: the recording (the ghost columns after the set's markers,
/// as the command writes it), the subject's model with its marker set, and the true joint
/// values (frames x 27, mm and degrees).
#[pyfunction]
#[pyo3(signature = (markerset="glove13", hand="right", scales=None, seed=0, frames=1000,
    rate_hz=100.0, motion="grasp", noise_mm=SynthParams::default().noise_mm,
    occlusions=SynthParams::default().occlusions, ghosts=SynthParams::default().ghosts))]
#[allow(clippy::too_many_arguments)]
pub fn synth<'py>(
    py: Python<'py>,
    markerset: &str,
    hand: &str,
    scales: Option<&Bound<'py, PyAny>>,
    seed: u64,
    frames: usize,
    rate_hz: f64,
    motion: &str,
    noise_mm: f64,
    occlusions: usize,
    ghosts: usize,
) -> PyResult<(Markers, Model, Bound<'py, PyArray2<f64>>)> {
    let set = pipeline::resolve_markerset(Some(markerset), &[]).map_err(errors::pipeline)?;
    let side = parse_side(hand)?;
    let scales = match scales {
        Some(s) => synth_scales(s, seed)?,
        None => random_scales(seed, DEFAULT_SCALE_RANGE),
    };
    let motion = Motion::from_name(motion).ok_or_else(|| {
        errors::input(format!(
            "motion {motion:?}: expected grasp, fingers, abduction, wrist or mixed"
        ))
    })?;
    let model =
        subject(&HandModel::average(side), &scales).map_err(|e| errors::model(e.to_string()))?;
    let params = SynthParams {
        seed,
        frames,
        rate_hz,
        motion,
        noise_mm,
        occlusions,
        ghosts,
        ..SynthParams::default()
    };
    params
        .validate()
        .map_err(|e| errors::input(e.to_string()))?;
    let rec = py
        .detach(|| generate(&model, &set, &params))
        .map_err(|e| errors::input(format!("cannot synthesise: {e}")))?;
    let seq = rec
        .with_ghost_columns()
        .map_err(|e| errors::input(e.to_string()))?;
    let flat: Vec<f64> = rec.truth.iter().flat_map(|p| p.to_dof_degrees()).collect();
    let joints = Array2::from_shape_vec((rec.truth.len(), 27), flat).expect("frames x 27");
    let truth = Model {
        model: rec.model.clone(),
        markerset: Some(rec.markerset.clone()),
        calibration: None,
        section: None,
        path: None,
    };
    Ok((Markers::from_sequence(seq), truth, joints.into_pyarray(py)))
}
