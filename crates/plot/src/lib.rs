//! Pictures for handpose: fit error over time, calibration results and hand
//! posture views, written as PNG or SVG.
//!
//! The crate takes plain data (`f64` slices, `[f64; 3]` points, strings) and
//! knows nothing of the other handpose crates, so any crate or tool can use
//! it. The plots follow C.-C. Lien's scalable hand posture analysis paper:
//!
//! - [`fit_error_plot`]: the fit error e(j) over the frames of a sequence,
//!   occluded intervals shaded, predicted-marker counts below (Fig. 8);
//! - [`calibration_runs_plot`]: the calibration error E(i) of each run, with
//!   the paper's 0.05 bound as an optional reference line (Fig. 5);
//! - [`calibration_plot`] / [`calibration_plot_with_reference`]: per-digit
//!   bars of mean error with maximum whiskers;
//! - [`posture_views`]: front, side and top views of the fitted skeleton with
//!   observed and predicted markers, one row per [`HandView`];
//! - [`line_chart`]: any curves ([`Series`]) over x, with shaded intervals.
//!
//! The format comes from the path's extension (`png` or `svg`, any case).
//! Every writer draws into a temporary file in the target directory and
//! renames it, so a failed call leaves no partial file. Failures are a
//! [`PlotError`] carrying the path; the functions do not panic. Non-finite
//! values are skipped, and empty data, single points and identical values
//! give padded, non-degenerate axes.
//!
//! Text uses DejaVu Sans, embedded in the crate (Bitstream Vera licence, see
//! `assets/LICENSE-DejaVu.txt`) and registered with plotters' `ab_glyph`
//! support, so no system fonts or fontconfig are needed. Colours are the
//! Okabe–Ito colour-blind-safe palette.
//!
//! # Example
//!
//! ```
//! use handpose_plot::{Series, line_chart};
//!
//! let dir = tempfile::tempdir()?;
//! let path = dir.path().join("error.svg");
//! let series = Series::new(
//!     "fit error",
//!     (0..50).map(|j| (j as f64 * 0.1, 0.02 + 0.01 * (j as f64 * 0.3).sin())).collect(),
//! );
//! line_chart(&path, "Fit error", "time (s)", "e(j)", &[series], &[(1.0, 1.6)])?;
//! assert!(std::fs::read_to_string(&path)?.starts_with("<svg"));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![deny(missing_docs)]

mod calibration;
mod lines;
mod output;
mod posture;
mod style;

use std::path::PathBuf;

pub use calibration::{
    DigitBar, calibration_plot, calibration_plot_with_reference, calibration_runs_plot,
};
pub use lines::{Series, fit_error_plot, line_chart};
pub use posture::{HandView, posture_views};

/// Why a plot could not be written. Every variant names the target path;
/// when an error is returned the target has not been created or changed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// The path's extension is neither `png` nor `svg`.
    #[error("unsupported plot format for {}: expected a .png or .svg extension", path.display())]
    UnsupportedFormat {
        /// The requested output path.
        path: PathBuf,
    },
    /// Creating, writing or renaming the file failed (e.g. missing directory).
    #[error("cannot write plot {}: {source}", path.display())]
    Io {
        /// The requested output path.
        path: PathBuf,
        /// The underlying I/O error.
        #[source]
        source: std::io::Error,
    },
    /// plotters reported an error while drawing or encoding.
    #[error("cannot draw plot {}: {message}", path.display())]
    Draw {
        /// The requested output path.
        path: PathBuf,
        /// plotters' description of the failure.
        message: String,
    },
    /// The embedded font could not be registered with plotters.
    #[error("cannot load the embedded font for plot {}", path.display())]
    Font {
        /// The requested output path.
        path: PathBuf,
    },
    /// Per-frame inputs of [`fit_error_plot`] differ in length.
    #[error(
        "per-frame inputs differ in length for plot {}: {times} times, {fit_errors} fit errors, {predicted_counts} predicted-marker counts",
        path.display()
    )]
    LengthMismatch {
        /// The requested output path.
        path: PathBuf,
        /// Number of frame times.
        times: usize,
        /// Number of fit errors.
        fit_errors: usize,
        /// Number of predicted-marker counts.
        predicted_counts: usize,
    },
}

impl PlotError {
    /// The output path the failed call was asked to write.
    pub fn path(&self) -> &std::path::Path {
        match self {
            Self::UnsupportedFormat { path }
            | Self::Io { path, .. }
            | Self::Draw { path, .. }
            | Self::Font { path }
            | Self::LengthMismatch { path, .. } => path,
        }
    }
}
