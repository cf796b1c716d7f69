//! `Markers`: a marker recording (handpose's `MarkerSequence`) with NumPy views of it, and
//! `read_markers`.

use std::path::PathBuf;

use handpose::io::{Format, MarkerFile, Metadata};
use handpose::markers::{LengthUnit, MarkerSequence, Sample};
use handpose::pipeline;
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray3, PyUntypedArrayMethods};
use pyo3::prelude::*;

use crate::errors;

/// A marker recording: named markers sampled at a fixed rate, positions in mm, gaps
/// explicit (NaN in `positions`).
///
/// Read one with `read_markers`, or make one with `Markers.from_numpy`.
#[pyclass(frozen, module = "handpose")]
pub struct Markers {
    /// The sequence and the header metadata of the file it came from.
    pub file: MarkerFile,
    /// The format read from (`None`: made in memory).
    pub format: Option<Format>,
    /// The file read from.
    pub path: Option<PathBuf>,
}

impl Markers {
    /// The sequence.
    pub fn seq(&self) -> &MarkerSequence {
        &self.file.sequence
    }

    /// Markers made in memory from a sequence (no file metadata).
    pub fn from_sequence(seq: MarkerSequence) -> Markers {
        Markers {
            file: MarkerFile {
                sequence: seq,
                metadata: Metadata::None,
                warnings: Vec::new(),
            },
            format: None,
            path: None,
        }
    }
}

/// The samples of a sequence as a frames x markers x 3 array, NaN where missing.
pub fn samples_array(samples: &[Sample], frames: usize, markers: usize) -> Array3<f64> {
    let flat: Vec<f64> = samples
        .iter()
        .flat_map(|s| s.unwrap_or([f64::NAN; 3]))
        .collect();
    Array3::from_shape_vec((frames, markers, 3), flat).expect("frames x markers x 3 samples")
}

/// A length unit from its label (`mm`, `cm`, `m`, `in`...).
pub fn parse_units(units: Option<&str>) -> PyResult<Option<LengthUnit>> {
    units
        .map(|u| {
            LengthUnit::from_label(u).ok_or_else(|| {
                errors::input(format!("units {u:?}: not a length unit (mm, cm, m, in)"))
            })
        })
        .transpose()
}

/// Reads a marker file (C3D, Qualisys TSV, TRC or long CSV, from the extension) in mm;
/// `units` overrides the unit the file declares. What the reader could not read as the
/// file claims (a truncated C3D...) is shown as a `UserWarning`.
#[pyfunction]
#[pyo3(signature = (path, units=None))]
pub fn read_markers(py: Python<'_>, path: PathBuf, units: Option<&str>) -> PyResult<Markers> {
    let units = parse_units(units)?;
    let file = py
        .detach(|| pipeline::load_marker_file(&path, units))
        .map_err(|e| errors::at(Some(&path), e))?;
    for w in &file.warnings {
        errors::warn(py, &format!("{}: {w}", path.display()))?;
    }
    Ok(Markers {
        format: Format::from_path(&path),
        file,
        path: Some(path),
    })
}

#[pymethods]
impl Markers {
    /// Markers from a frames x markers x 3 array in mm (NaN: missing; a sample is missing
    /// when all three coordinates are NaN), their names and the frame rate in Hz.
    #[staticmethod]
    #[pyo3(signature = (names, positions, rate_hz))]
    fn from_numpy(
        py: Python<'_>,
        names: Vec<String>,
        positions: PyReadonlyArray3<'_, f64>,
        rate_hz: f64,
    ) -> PyResult<Markers> {
        let shape = positions.shape().to_vec();
        if shape[1] != names.len() || shape[2] != 3 {
            return Err(errors::input(format!(
                "positions has shape {shape:?}; expected (frames, {}, 3) for {} names",
                names.len(),
                names.len()
            )));
        }
        let view = positions.as_array();
        let mut samples = Vec::with_capacity(shape[0] * shape[1]);
        for (k, frame) in view.outer_iter().enumerate() {
            for (m, p) in frame.outer_iter().enumerate() {
                let p = [p[0], p[1], p[2]];
                samples.push(if p.iter().all(|v| v.is_nan()) {
                    None
                } else if p.iter().all(|v| v.is_finite()) {
                    Some(p)
                } else {
                    return Err(errors::input(format!(
                        "frame {k}, marker {:?}: position {p:?} is partly NaN or infinite; a missing sample is NaN in all three coordinates",
                        names[m]
                    )));
                });
            }
        }
        let seq = py
            .detach(|| MarkerSequence::from_samples(names, rate_hz, samples))
            .map_err(|e| errors::input(e.to_string()))?;
        Ok(Markers::from_sequence(seq))
    }

    /// The marker names, in column order.
    #[getter]
    fn names(&self) -> Vec<String> {
        self.seq().names().to_vec()
    }

    /// The frame rate, Hz.
    #[getter]
    fn rate_hz(&self) -> f64 {
        self.seq().rate_hz()
    }

    /// Number of frames.
    #[getter]
    fn frame_count(&self) -> usize {
        self.seq().frame_count()
    }

    /// The file's frame number of frame 0 (a C3D's first frame, a TSV's first row...).
    #[getter]
    fn first_frame_in_file(&self) -> u64 {
        self.seq().first_frame_in_file()
    }

    /// The positions, mm: float64, frames x markers x 3, NaN where a marker is missing.
    /// A new array each call (one copy).
    #[getter]
    fn positions<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray3<f64>> {
        let s = self.seq();
        samples_array(s.samples(), s.frame_count(), s.marker_count()).into_pyarray(py)
    }

    /// Each frame's time, s (float64, frames).
    #[getter]
    fn times_s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        let s = self.seq();
        Array1::from_iter((0..s.frame_count()).map(|k| s.time_s(k))).into_pyarray(py)
    }

    /// Which samples are computed (gap-filled or predicted) rather than measured: bool,
    /// frames x markers.
    #[getter]
    fn computed<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<bool>> {
        let s = self.seq();
        let (n, m) = (s.frame_count(), s.marker_count());
        Array2::from_shape_fn((n, m), |(k, c)| s.is_computed(k, c)).into_pyarray(py)
    }

    /// The file read from (`None` for markers made in memory).
    #[getter]
    fn path(&self) -> Option<PathBuf> {
        self.path.clone()
    }

    /// The long table of `handpose`'s marker CSV as a pandas DataFrame: one row per frame
    /// and marker, columns `frame, time_s, marker, x_mm, y_mm, z_mm` (NaN where missing),
    /// plus `status` (`observed`, `filled`, `missing`) when some sample is computed.
    fn to_pandas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let computed = self
            .seq()
            .any_computed()
            .then(|| self.computed(py).into_any());
        py.import("handpose._frames")?.call_method1(
            "markers_frame",
            (
                self.names(),
                self.times_s(py),
                self.positions(py),
                computed,
                "filled",
            ),
        )
    }

    /// Writes the markers to `path`, the format from the extension (.c3d, .tsv, .trc,
    /// .csv), whole or not at all. Markers read from a file of the same format keep its
    /// header; what another format cannot hold is shown as a `UserWarning`.
    fn write(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let dropped = py
            .detach(|| {
                handpose::io::write_marker_file(
                    &path,
                    self.seq(),
                    &self.file.metadata,
                    &handpose::io::c3d::WriteOptions::default(),
                )
            })
            .map_err(|e| errors::pipeline(e.into()))?;
        for d in dropped {
            errors::warn(py, &format!("{}: {d}", path.display()))?;
        }
        Ok(())
    }

    fn __len__(&self) -> usize {
        self.seq().frame_count()
    }

    fn __repr__(&self) -> String {
        let s = self.seq();
        format!(
            "Markers({} frames x {} markers at {} Hz{})",
            s.frame_count(),
            s.marker_count(),
            s.rate_hz(),
            self.path
                .as_ref()
                .map(|p| format!(", from {}", p.display()))
                .unwrap_or_default()
        )
    }
}
