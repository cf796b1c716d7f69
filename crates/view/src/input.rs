//! [`ViewInput`], what the page is made of, and the timeline's events.

use handpose_io::tables::{JointTable, MarkerTable};
use handpose_kinematics::{HandModel, MarkerSet};
use serde::Serialize;

/// A coordinate axis, for the "up" direction of the view.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    /// +x up.
    X,
    /// +y up (OpenSim, many TRC files).
    Y,
    /// +z up (Qualisys, Vicon, C3D labs).
    Z,
}

impl Axis {
    /// Parses `x`, `y` or `z`.
    pub fn from_name(name: &str) -> Option<Axis> {
        match name {
            "x" => Some(Axis::X),
            "y" => Some(Axis::Y),
            "z" => Some(Axis::Z),
            _ => None,
        }
    }
}

/// What kind of thing happened to a marker (or, for [`EventKind::Suspect`], to the fit).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum EventKind {
    /// Observed in the previous frame, not in this one.
    Disappeared,
    /// Not observed in the previous frame, observed in this one.
    Reappeared,
    /// The tracker gave the marker another point than path coherence would have.
    Reidentified,
    /// The marker's sample was rejected as a glitch for this frame (no hand posture puts it
    /// where it is, given the frame's other samples): not fitted, the marker reported as not
    /// observed. `report.json`'s events of kind `rejected` (since session 9); older files
    /// have none.
    Rejected,
    /// The marker's sample jumped away from its digit's predicted motion for this frame
    /// while the digit's other markers moved as predicted (a reconstruction artefact): the
    /// digit was fitted to the marker's predicted position. `report.json`'s events of kind
    /// `jumped` (since session 9); older files have none.
    Jumped,
    /// An interval whose fit or identification is doubtful.
    Suspect,
}

impl EventKind {
    /// Every kind, in the order of the page's timeline rows (top to bottom).
    pub const ALL: [EventKind; 6] = [
        EventKind::Disappeared,
        EventKind::Reappeared,
        EventKind::Reidentified,
        EventKind::Rejected,
        EventKind::Jumped,
        EventKind::Suspect,
    ];

    /// The kind's name (as in the page and `report.json`).
    pub fn name(self) -> &'static str {
        match self {
            EventKind::Disappeared => "disappeared",
            EventKind::Reappeared => "reappeared",
            EventKind::Reidentified => "reidentified",
            EventKind::Rejected => "rejected",
            EventKind::Jumped => "jumped",
            EventKind::Suspect => "suspect",
        }
    }

    /// Parses a kind's name.
    pub fn from_name(name: &str) -> Option<EventKind> {
        EventKind::ALL.into_iter().find(|k| k.name() == name)
    }
}

/// An event on the timeline: a frame (or an interval `frame..end`) and what happened.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ViewEvent {
    /// First frame (0-based).
    pub frame: usize,
    /// End of the interval (exclusive), for interval events.
    pub end: Option<usize>,
    /// What happened.
    pub kind: EventKind,
    /// The marker concerned, if one.
    pub marker: Option<String>,
    /// A short explanation shown in the page.
    pub note: Option<String>,
}

/// Points that belong to no hand marker (the other columns of the input), drawn as grey dots.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct OtherPoints {
    /// Column names.
    pub names: Vec<String>,
    /// Per frame, per name: the point, `None` when not seen.
    pub frames: Vec<Vec<Option<[f64; 3]>>>,
}

/// Everything [`html`](crate::html) needs. Build it with [`ViewInput::new`] and the `with_` methods.
#[derive(Debug, Clone)]
pub struct ViewInput<'a> {
    /// The page's title (e.g. the input file).
    pub title: &'a str,
    /// The model tracked with (its forward kinematics gives the skeleton).
    pub model: &'a HandModel,
    /// The marker set tracked with: gives the model's marker positions, the markers' digits
    /// (their colours) and, when [`ViewInput::fit_error`] is not given, the fit error.
    pub markerset: Option<&'a MarkerSet>,
    /// The joint table (degrees, mm).
    pub joints: &'a JointTable,
    /// The marker table.
    pub markers: &'a MarkerTable,
    /// The tracker's fit error per frame; recomputed with [`fit_errors`](crate::fit_errors) when `None`.
    pub fit_error: Option<&'a [Option<f64>]>,
    /// Events besides the disappearances and reappearances read from the marker table.
    pub events: Vec<ViewEvent>,
    /// Non-hand points.
    pub others: Option<&'a OtherPoints>,
    /// The up axis; chosen from the data by [`guess_up`](crate::guess_up) when `None`.
    pub up: Option<Axis>,
}

impl<'a> ViewInput<'a> {
    /// The input with only the required parts.
    pub fn new(
        title: &'a str,
        model: &'a HandModel,
        joints: &'a JointTable,
        markers: &'a MarkerTable,
    ) -> Self {
        ViewInput {
            title,
            model,
            markerset: None,
            joints,
            markers,
            fit_error: None,
            events: Vec::new(),
            others: None,
            up: None,
        }
    }

    /// With the marker set tracked with.
    pub fn with_markerset(mut self, set: &'a MarkerSet) -> Self {
        self.markerset = Some(set);
        self
    }

    /// With the tracker's fit error per frame.
    pub fn with_fit_error(mut self, fit: &'a [Option<f64>]) -> Self {
        self.fit_error = Some(fit);
        self
    }

    /// With extra events (re-identifications, rejected and jumped samples, suspect intervals).
    pub fn with_events(mut self, events: Vec<ViewEvent>) -> Self {
        self.events = events;
        self
    }

    /// With non-hand points.
    pub fn with_others(mut self, others: &'a OtherPoints) -> Self {
        self.others = Some(others);
        self
    }

    /// With an explicit up axis.
    pub fn with_up(mut self, up: Option<Axis>) -> Self {
        self.up = up;
        self
    }
}
