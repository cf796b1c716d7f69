//! Beyond the paper: the palm frame placed functionally, and each digit's geometry fit.
//!
//! A real recording gives no anatomical frame. With three or more rigid palm markers and a
//! link marker on the fingers, the palm markers' mean shape gives a technical frame in every
//! frame (Kabsch); in it each finger's flexion plane (the principal plane of its tip and
//! link marker paths) and MCP centre (the link marker's circle in that plane) start the
//! chain fit of [`crate::functional`]; the anatomical palm frame is the similarity that puts
//! the average hand's MCP centres on the fitted ones, and the thumb's fit starts from the
//! average thumb placed by it. See the crate docs.

mod circle;
mod phalanges;
mod place;
mod thumb;
mod write;
mod zero;

use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{Digit, Digits, HandModel, MarkerSet};

pub use phalanges::PRIOR_DIGIT_SD;
pub(crate) use place::place;

/// Fewest frames for the mean shape and for a centre fit.
pub const MIN_PLACEMENT_FRAMES: usize = 10;
/// Smallest spread (principal standard deviation) of a phalanx marker's positions in the
/// technical frame for its centre to be fit, mm; also the out-of-plane spread above which a
/// sphere rather than a circle is fit.
pub const MIN_SPREAD_MM: f64 = 2.0;
/// Smallest arc the phalanx marker must sweep about the found centre, degrees.
pub const MIN_ARC_DEG: f64 = 20.0;
/// Largest RMS distance of the marker from the fitted sphere/circle, mm.
pub const MAX_CENTRE_RMS_MM: f64 = 3.0;

/// Frames the starts of the chain fit use (evenly spaced).
const START_FRAMES: usize = 150;

/// Blocks of contiguous frames whose separate fits give a length's standard error.
pub const BLOCKS: usize = 4;
/// A length is determined when the data pin it within this fraction (twice its standard
/// error).
pub const LENGTH_TOLERANCE: f64 = 0.02;

/// How a centre was fit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CentreShape {
    /// The positions span three dimensions (the abduction changed): a sphere (not used by
    /// the current placement, which fits the circle in the flexion plane and then the whole
    /// chain).
    Sphere,
    /// The positions lie in a plane (pure flexion): a circle in that plane, whose centre is
    /// the MCP centre because the marker sits in the flexion plane.
    Circle,
}

/// A finger's MCP centre found as the fixed point of its proximal-phalanx marker.
#[derive(Debug, Clone, PartialEq)]
pub struct CentreFit {
    /// The finger.
    pub digit: Digit,
    /// The phalanx marker.
    pub marker: String,
    /// The centre in the placed palm frame (right-hand coordinates), mm.
    pub centre_mm: DVec3,
    /// Distance of the marker from the centre, mm.
    pub radius_mm: f64,
    /// RMS distance of the positions from the fitted sphere/circle, mm.
    pub rms_mm: f64,
    /// Arc swept about the centre, degrees.
    pub arc_deg: f64,
    /// Frames used.
    pub frames: usize,
    /// Sphere or circle.
    pub shape: CentreShape,
}

/// The beyond-paper placement of the palm frame (see the module docs of the crate).
#[derive(Debug, Clone, PartialEq)]
pub struct PalmPlacement {
    /// The palm markers that defined the technical frame.
    pub palm_markers: Vec<String>,
    /// RMS of the palm markers about their mean shape over the frames, mm.
    pub shape_rms_mm: f64,
    /// Frames in which the whole palm shape was visible.
    pub shape_frames: usize,
    /// The found MCP centres.
    pub centres: Vec<CentreFit>,
    /// Fingers whose centre was not fit, with the reason.
    pub rejected: Vec<(Digit, String)>,
    /// The hand's scale for the fingers whose centre was found (their own `s1` is in
    /// [`GeometryFit::scales`]): [`PalmPlacement::hand_scale`].
    pub s1: Digits<Option<f64>>,
    /// The hand's scale relative to the average hand: the fingers' phalanx lengths over the
    /// average's, pooled as a random-effects mean (each finger weighs
    /// `1 / (se² + PRIOR_DIGIT_SD²)`, its standard error and the digit's own spread about
    /// the hand). The wrist (the palm
    /// frame's origin) is placed at this scale: the average hand's MCP centres scaled by it
    /// are fit rigidly onto the fitted ones, so the wrist–MCP segments (not observed by a
    /// glove without a wrist marker) are the average hand's at this scale.
    pub hand_scale: f64,
    /// RMS distance between the model's MCP centres and the found ones after placement, mm.
    pub placement_rms_mm: f64,
    /// The re-placed palm marker positions in the palm frame, mm, by name.
    pub palm_positions_mm: Vec<(String, DVec3)>,
    /// The digits whose geometry was fit functionally (in digit order).
    pub geometry: Vec<GeometryFit>,
}

/// A digit's geometry fit functionally (see the crate docs), in the placed palm frame
/// (right-hand coordinates).
#[derive(Debug, Clone, PartialEq)]
pub struct GeometryFit {
    /// The digit.
    pub digit: Digit,
    /// The base joint centre (finger MCP, thumb CMC), mm.
    pub base_mm: DVec3,
    /// The straight digit's direction at zero abduction.
    pub rest_direction: DVec3,
    /// The nail-side normal of the flexion plane (the abduction axis).
    pub dorsal_normal: DVec3,
    /// The three link lengths, mm.
    pub links_mm: [f64; 3],
    /// The tip marker on the distal link: mm along it from its proximal joint, mm dorsal.
    pub tip_offset_mm: (f64, f64),
    /// The link marker on its link: mm along it, mm dorsal.
    pub link_marker_offset_mm: (f64, f64),
    /// Mean residual of the link marker at the tip's inverse kinematics over the fit's
    /// frames, mm.
    pub link_mean_mm: f64,
    /// Mean tip residual (unreachable tips) over the fit's frames, mm.
    pub tip_mean_mm: f64,
    /// Frames with both markers.
    pub frames: usize,
    /// The scales of the fitted digit relative to the start model.
    pub scales: handpose_kinematics::Scales,
    /// Relative standard error of the phalanges' summed length (segment 2): the spread of
    /// the fits on [`BLOCKS`] contiguous blocks of the frames over √[`BLOCKS`].
    pub phalanx_rel_se: f64,
    /// `None` when the data pin the phalanges within [`LENGTH_TOLERANCE`] (twice the
    /// standard error); else why they were taken from the prior (the average hand's at the
    /// hand's scale, [`PalmPlacement::hand_scale`]).
    pub phalanges_from_prior: Option<String>,
    /// A finger's abduction zero and why (`None` for the thumb, whose zero is the average
    /// thumb's placed with the hand).
    pub zero: Option<ZeroChoice>,
}

/// Which zero a finger's abduction is measured from, and why (issue #10): the markers do not
/// observe it.
#[derive(Debug, Clone, PartialEq)]
pub struct ZeroChoice {
    /// The anatomical zero (the average hand's rest direction in the palm frame, used where
    /// the data show the average layout holds); otherwise the calibration sequence's open
    /// hand.
    pub anatomical: bool,
    /// Why, in words.
    pub reason: String,
}

pub(crate) struct Placed {
    pub(crate) markerset: MarkerSet,
    /// The start model with the functionally fit digits' geometry and scales.
    pub(crate) model: HandModel,
    pub(crate) along_mm: Vec<(usize, f64)>,
    pub(crate) placement: PalmPlacement,
}
