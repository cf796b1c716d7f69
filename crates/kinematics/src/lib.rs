//! The scalable 27-DOF hand model of handpose: geometry, forward kinematics and the
//! closed-form inverse kinematics of C.-C. Lien's scalable hand posture analysis system.
//!
//! * [`HandModel`] is the model as data: per-digit geometry of the average hand
//!   (Buchholz et al. 1992), joint limits, couplings (DIP = 2/3 PIP after Lee & Kunii 1995)
//!   and the paper's two scale factors per digit. [`MarkerSet`] attaches markers to it.
//! * [`Hand`] compiles a model: one [`DigitChain`] per digit, with the solution-function
//!   tables ([`tables`]) fit by total least squares.
//!
//! # Features
//!
//! * `embedded` (default): what `cargo xtask tables` generated from `fixtures/` into
//!   `src/generated.rs`, compiled in as Rust: the default model ([`HandModel::average`],
//!   [`Hand::average`]), the shipped marker sets ([`BuiltinMarkerSet::load`],
//!   [`MarkerSet::builtin`]) and their coefficient tables. Without it those are absent and
//!   every table is fit at run time (xtask builds the crate so, and never needs the file it
//!   regenerates). Nothing is parsed at run time either way.
//! * `serde`: `Serialize`/`Deserialize` on the model data types. The workspace's file
//!   formats do not use it: handpose-io owns their serde structs (`io::model_ron`,
//!   `io::model_json`), so renaming a field here changes no file.
//! * Forward kinematics: [`Hand::joints`], [`Hand::markers`]. Inverse kinematics per digit
//!   and for the whole hand given the wrist pose: [`Hand::solve_digit`], [`Hand::solve`],
//!   in two modes ([`IkMode::Paper`]: the paper's quadratic solution functions; [`IkMode::Exact`]:
//!   the same closed form refined by Newton steps on the exact `r(θ)` to round-off).
//!
//! Units: millimetres and radians. Frames: see `docs/model.md`. This crate knows nothing of
//! files, threads or marker identification.
//!
//! How far paper mode is off (the tables' fit errors, made by `cargo xtask tables
//! --report`) is in `docs/model.md`; how fast FK and IK are, in `docs/benchmarks.md`
//! ("Kinematics"). This documentation states no figures of its own.
//!
//! # Example
//!
//! ```
//! use handpose_kinematics::{Digit, DigitAngles, Hand, IkMode, MarkerSet, Posture, Side, WristPose};
//!
//! // A subject with a long index finger.
//! let hand = Hand::average(Side::Right).with_scale(Digit::Index, 1.0, 1.15)?;
//! let set = MarkerSet::builtin("lien7")?;
//!
//! // Forward: bend the index finger and read its tip marker.
//! let mut posture = hand.rest_posture(WristPose::default());
//! posture.digits[Digit::Index.index()] = DigitAngles::coupled(0.1, 0.6, 0.8, 2.0 / 3.0);
//! let tip = hand.marker(&posture, &set.markers[set.tip_of(Digit::Index).unwrap()]);
//!
//! // Inverse: recover the angles from the tip marker alone.
//! let sol = hand.solve_digit(Digit::Index, &posture.wrist, tip, IkMode::Exact, None)?;
//! assert!(sol.residual_mm < 1e-6);
//! assert!((sol.angles.flex[1] - 0.8).abs() < 1e-6);
//! # Ok::<(), handpose_kinematics::KinematicsError>(())
//! ```

pub mod branches;
pub mod chain;
#[rustfmt::skip]
#[cfg(feature = "embedded")]
mod generated;
pub mod hand;
pub mod ik;
pub mod interval;
pub mod markerset;
pub mod model;
pub mod place;
pub mod posture;
pub mod rigid;
pub mod scales;
pub mod tables;
pub mod trig;

pub use chain::{ChainLimits, DigitChain};
pub use glam;
pub use hand::{Hand, HandJoints, HandSolution};
pub use ik::{ChainPolys, DigitSolution, ElevationCheck, IkMode, SLIDE_STEPS};
pub use interval::Interval;
pub use markerset::{Attachment, BuiltinMarkerSet, MarkerDef, MarkerSet};
pub use model::{Digit, DigitGeometry, Digits, HandModel, ScaleGroup, Side};
pub use place::{ChainPlace, MarkerPlace};
pub use posture::{DOF_NAMES, DigitAngles, Posture, WristPose};
pub use rigid::{RigidFit, fit_rigid, fit_rigid_near, fit_two_markers_and_plane};
pub use scales::Scales;

/// Errors of the kinematics crate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum KinematicsError {
    /// A model number is out of range.
    #[error("invalid model{}: {field} {why}", digit.map(|d| format!(" ({})", d.name())).unwrap_or_default())]
    InvalidModel {
        /// The digit, when the field belongs to one.
        digit: Option<Digit>,
        /// The field.
        field: String,
        /// What is wrong.
        why: String,
    },
    /// A marker set is inconsistent.
    #[error("invalid marker set {set:?}, marker {marker:?}: {why}")]
    InvalidMarkerSet {
        /// The set.
        set: String,
        /// The marker.
        marker: String,
        /// What is wrong.
        why: String,
    },
    /// No shipped marker set has this name.
    #[error("unknown marker set {:?} (shipped: {})", .0, BuiltinMarkerSet::names_list())]
    UnknownMarkerSet(String),
    /// A scale factor outside the accepted range.
    #[error("{} scale {which} must be in [{min}, {max}], got {value}", digit.name())]
    ScaleOutOfRange {
        /// The digit.
        digit: Digit,
        /// `s1` or `s2`.
        which: &'static str,
        /// The value given.
        value: f64,
        /// Lower end of the range.
        min: f64,
        /// Upper end of the range.
        max: f64,
    },
    /// The tip distance does not decrease over the middle-joint range, so the solution
    /// function cannot be inverted.
    #[error("{}: the tip-marker distance is not monotonic over the middle-joint range", digit.name())]
    NotMonotonic {
        /// The digit.
        digit: Digit,
    },
    /// A table fit failed.
    #[error("{}: table fit failed: {source}", digit.name())]
    TableFit {
        /// The digit.
        digit: Digit,
        /// The regression's error.
        source: handpose_tls::TlsError,
    },
    /// Paper mode needs tables the chain does not have.
    #[error("{}: paper mode needs the solution-function tables", digit.name())]
    NoTables {
        /// The digit.
        digit: Digit,
    },
    /// An IK target with a NaN or infinite coordinate.
    #[error("{}: target is not finite: {target:?}", digit.name())]
    NonFiniteTarget {
        /// The digit.
        digit: Digit,
        /// The target.
        target: [f64; 3],
    },
    /// A wrist pose with a NaN or infinite component, or a rotation that is not a unit quaternion.
    #[error("wrist pose is not finite or its rotation is not a unit quaternion")]
    InvalidWrist,
    /// A rigid fit could not be made.
    #[error("rigid fit: {0}")]
    RigidFit(String),
    /// An internal invariant failed (a bug: please report it).
    #[error("internal error: {0}")]
    Internal(&'static str),
}
