//! The `handpose` Python package (`import handpose`): the handpose crates with NumPy arrays
//! in and out, built with maturin (`crates/python/pyproject.toml`, `docs/python.md`).
//!
//! Every computation is a call into the Rust crates (mostly [`handpose::pipeline`], what the
//! `handpose` command calls); this crate converts arguments and results and nothing more:
//! arrays cross as one contiguous copy, never one Python object per element. Long calls
//! (calibration, tracking, filling, evaluation) run with the interpreter detached, so other
//! Python threads go on meanwhile; [`track::track_many`] tracks a list of recordings in
//! parallel on rayon's pool.
//!
//! Rust errors become Python exceptions carrying the Rust message ([`errors`]).

use pyo3::prelude::*;

mod errors;
mod kin;
mod markers;
mod model;
mod tools;
mod track;

/// The compiled module, `handpose._handpose` (re-exported by `handpose/__init__.py`).
#[pymodule(name = "_handpose")]
fn handpose_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("HandposeError", py.get_type::<errors::HandposeError>())?;
    m.add("FileError", py.get_type::<errors::FileError>())?;
    m.add("ModelError", py.get_type::<errors::ModelError>())?;
    m.add("InputError", py.get_type::<errors::InputError>())?;
    m.add(
        "DOF_NAMES",
        handpose::kinematics::DOF_NAMES
            .iter()
            .map(|s| s.to_string())
            .collect::<Vec<_>>(),
    )?;
    m.add(
        "MARKER_STATUS",
        vec![
            track::STATUS_WORDS[0],
            track::STATUS_WORDS[1],
            track::STATUS_WORDS[2],
        ],
    )?;
    m.add_class::<markers::Markers>()?;
    m.add_class::<model::Model>()?;
    m.add_class::<track::Tracked>()?;
    m.add_class::<kin::Hand>()?;
    m.add_function(wrap_pyfunction!(markers::read_markers, m)?)?;
    m.add_function(wrap_pyfunction!(model::calibrate, m)?)?;
    m.add_function(wrap_pyfunction!(track::track, m)?)?;
    m.add_function(wrap_pyfunction!(track::track_many, m)?)?;
    m.add_function(wrap_pyfunction!(tools::fill, m)?)?;
    m.add_function(wrap_pyfunction!(tools::evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(tools::synth, m)?)?;
    Ok(())
}
