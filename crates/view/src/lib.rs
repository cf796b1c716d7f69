//! An interactive 3-D viewer of a tracked hand recording, as one self-contained HTML page.
//!
//! [`html`] turns the result of `handpose track` — the joint table (`joints.csv`), the
//! marker table (`markers.csv`) and the calibrated model — into a page that needs no network
//! and no other file: the renderer (a small canvas renderer of this crate, `assets/view.js`)
//! and the data are inside it. The page shows per frame the fitted skeleton (joint centres
//! from the model's forward kinematics), the observed markers, the predicted markers in
//! another mark, the missing ones listed, the model's marker positions and optionally
//! non-hand points as grey dots; a timeline with the fit error e(j), the predicted intervals
//! and the identification events; the 27 joint values of the current frame and a plot of a
//! chosen one over time.
//!
//! Every per-frame array is stored as little-endian `float32` (or `uint8`) in base64, so
//! 6000 frames of a 13-marker set make a page of about 6 MB (see [`encode_f32`]).
//!
//! The page's state is readable from JavaScript through `window.handposeView` (used by the
//! browser test in `tests/browser/`): `ready`, `frameCount`, `getFrame()`,
//! `setFrame(k)`, `counts(k)` → `{observed, predicted, missing}`, `play()`, `pause()`,
//! `setUp("x"|"y"|"z")`.
//!
//! # Example
//!
//! ```
//! use handpose_io::tables::{JointTable, MarkerEstimate, MarkerTable};
//! use handpose_kinematics::{DOF_NAMES, HandModel, MarkerSet, Side};
//! use handpose_view::{ViewInput, html};
//!
//! let model = HandModel::average(Side::Right);
//! let set = MarkerSet::builtin("lien7")?;
//! let joints = JointTable {
//!     names: DOF_NAMES.iter().map(|s| s.to_string()).collect(),
//!     rate_hz: 100.0,
//!     rows: vec![vec![0.0; 27]; 2],
//! };
//! let markers = MarkerTable {
//!     names: set.markers.iter().map(|m| m.name.clone()).collect(),
//!     rate_hz: 100.0,
//!     frames: vec![vec![MarkerEstimate::Observed([0.0, 0.0, 0.0]); set.markers.len()]; 2],
//! };
//! let page = html(&ViewInput::new("example", &model, &joints, &markers).with_markerset(&set))?;
//! assert!(page.starts_with("<!DOCTYPE html>"));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::path::Path;

use base64::Engine;
use base64::engine::general_purpose::STANDARD as BASE64;
use handpose_io::IoError;
use handpose_io::tables::{JointTable, MarkerEstimate, MarkerTable};
use handpose_kinematics::{DOF_NAMES, Digit, Hand, HandModel, KinematicsError, MarkerSet, Posture};
use serde::Serialize;

/// The page: HTML with `/*STYLE*/`, `/*SCRIPT*/` and `/*DATA*/` placeholders.
const TEMPLATE: &str = include_str!("../assets/view.html");
/// The renderer and user interface.
const SCRIPT: &str = include_str!("../assets/view.js");
/// The page's style.
const STYLE: &str = include_str!("../assets/view.css");

/// Version of the data embedded in the page (`data.version`).
pub const FORMAT_VERSION: u32 = 1;

/// Joint centres per frame: the wrist, then per digit (thumb, index, middle, ring, little)
/// its four joints from the palm out (CMC/MCP, MCP/PIP, IP/DIP, tip).
pub const JOINTS_PER_FRAME: usize = 21;

/// What [`html`] can refuse. Messages are one line.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ViewError {
    /// The tables have no frames.
    #[error("the recording has no frames")]
    Empty,
    /// The joint and marker tables disagree on the number of frames.
    #[error("joints.csv has {joints} frames but markers.csv has {markers}")]
    FrameCount {
        /// Frames of the joint table.
        joints: usize,
        /// Frames of the marker table.
        markers: usize,
    },
    /// The joint table lacks a DOF column.
    #[error("joints.csv has no column {0:?}")]
    MissingDof(String),
    /// The rate is not a positive number.
    #[error("the frame rate {0} Hz is not a positive number")]
    BadRate(f64),
    /// A per-frame input has the wrong length.
    #[error("{what} has {given} frames, the recording {frames}")]
    Length {
        /// Which input.
        what: &'static str,
        /// Its length.
        given: usize,
        /// Frames of the recording.
        frames: usize,
    },
    /// An event lies outside the recording.
    #[error("event {kind} at frame {frame} is outside the {frames} frames")]
    EventFrame {
        /// The event's kind.
        kind: &'static str,
        /// Its frame.
        frame: usize,
        /// Frames of the recording.
        frames: usize,
    },
    /// The page's data could not be encoded.
    #[error("cannot encode the page's data: {0}")]
    Encode(String),
    /// The model is invalid.
    #[error("{0}")]
    Kinematics(#[from] KinematicsError),
    /// Writing the page failed (the message starts with the path).
    #[error("{0}")]
    Io(#[from] IoError),
}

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
    /// An interval whose fit or identification is doubtful.
    Suspect,
}

impl EventKind {
    /// The kind's name (as in the page and `report.json`).
    pub fn name(self) -> &'static str {
        match self {
            EventKind::Disappeared => "disappeared",
            EventKind::Reappeared => "reappeared",
            EventKind::Reidentified => "reidentified",
            EventKind::Suspect => "suspect",
        }
    }

    /// Parses a kind's name.
    pub fn from_name(name: &str) -> Option<EventKind> {
        [
            EventKind::Disappeared,
            EventKind::Reappeared,
            EventKind::Reidentified,
            EventKind::Suspect,
        ]
        .into_iter()
        .find(|k| k.name() == name)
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

/// Everything [`html`] needs. Build it with [`ViewInput::new`] and the `with_` methods.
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
    /// The tracker's fit error per frame; recomputed with [`fit_errors`] when `None`.
    pub fit_error: Option<&'a [Option<f64>]>,
    /// Events besides the disappearances and reappearances read from the marker table.
    pub events: Vec<ViewEvent>,
    /// Non-hand points.
    pub others: Option<&'a OtherPoints>,
    /// The up axis; chosen from the data by [`guess_up`] when `None`.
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

    /// With extra events (re-identifications, suspect intervals).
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

/// Little-endian `float32` values in standard base64 (`NaN` stays `NaN`).
pub fn encode_f32(values: impl IntoIterator<Item = f64>) -> String {
    let bytes: Vec<u8> = values
        .into_iter()
        .flat_map(|v| (v as f32).to_le_bytes())
        .collect();
    BASE64.encode(bytes)
}

/// The values of [`encode_f32`]; `None` when the text is not base64 of whole `float32`s.
pub fn decode_f32(text: &str) -> Option<Vec<f32>> {
    let bytes = BASE64.decode(text).ok()?;
    if bytes.len() % 4 != 0 {
        return None;
    }
    Some(
        bytes
            .chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect(),
    )
}

/// The disappearances and reappearances of a marker table: a marker observed in frame
/// `k - 1` and not in `k` disappeared at `k`; one not observed in `k - 1` and observed in
/// `k` reappeared at `k` (the tracker's definition of its events).
pub fn marker_events(table: &MarkerTable) -> Vec<ViewEvent> {
    let mut out = Vec::new();
    for (k, w) in table.frames.windows(2).enumerate() {
        for (i, (a, b)) in w[0].iter().zip(&w[1]).enumerate() {
            let was = matches!(a, MarkerEstimate::Observed(_));
            let is = matches!(b, MarkerEstimate::Observed(_));
            let kind = match (was, is) {
                (true, false) => EventKind::Disappeared,
                (false, true) => EventKind::Reappeared,
                _ => continue,
            };
            out.push(ViewEvent {
                frame: k + 1,
                end: None,
                kind,
                marker: table.names.get(i).cloned(),
                note: None,
            });
        }
    }
    out
}

/// The postures of a joint table (columns found by name, degrees and mm).
pub fn postures(joints: &JointTable) -> Result<Vec<Posture>, ViewError> {
    let cols = DOF_NAMES
        .iter()
        .map(|n| {
            joints
                .names
                .iter()
                .position(|c| c == n)
                .ok_or_else(|| ViewError::MissingDof(n.to_string()))
        })
        .collect::<Result<Vec<usize>, _>>()?;
    Ok(joints
        .rows
        .iter()
        .map(|row| {
            let v: [f64; 27] =
                std::array::from_fn(|i| row.get(cols[i]).copied().unwrap_or(f64::NAN));
            Posture::from_dof_degrees(&v)
        })
        .collect())
}

/// The paper's fit error `e(j) = Σ d_i / Σ L_i` per frame, recomputed from the tables as the
/// tracker computes it: over the digits whose tip marker is observed, `d_i` the distance of
/// the model's tip marker from the observed one and `L_i` the digit's length (the sum of its
/// links); `None` in frames where no tip is observed. Markers are matched to the set by name.
pub fn fit_errors(
    hand: &Hand,
    set: &MarkerSet,
    postures: &[Posture],
    markers: &MarkerTable,
) -> Vec<Option<f64>> {
    let tips: Vec<(usize, usize, f64)> = Digit::ALL
        .iter()
        .filter_map(|&d| {
            let i = set.tip_of(d)?;
            let col = markers
                .names
                .iter()
                .position(|n| *n == set.markers[i].name)?;
            let length: f64 = hand.chain(d).links().iter().sum();
            Some((i, col, length))
        })
        .collect();
    postures
        .iter()
        .zip(&markers.frames)
        .map(|(p, row)| {
            let (mut num, mut den) = (0.0, 0.0);
            for &(i, col, length) in &tips {
                if let Some(MarkerEstimate::Observed(o)) = row.get(col) {
                    let m = hand.marker(p, &set.markers[i]);
                    num += (m - handpose_kinematics::glam::DVec3::from_array(*o)).length();
                    den += length;
                }
            }
            (den > 0.0).then(|| num / den)
        })
        .collect()
}

/// The up axis of the data: the axis along which the observed markers lie clearly highest
/// on average (a lab's origin is on the floor, the hand above it: more than 100 mm and more
/// than 1.5 times any other axis's mean); otherwise z, the convention of Qualisys, Vicon and
/// most C3D files.
pub fn guess_up(markers: &MarkerTable) -> Axis {
    let (mut sum, mut n) = ([0.0f64; 3], 0usize);
    for row in &markers.frames {
        for m in row {
            if let MarkerEstimate::Observed(p) = m
                && p.iter().all(|v| v.is_finite())
            {
                for a in 0..3 {
                    sum[a] += p[a];
                }
                n += 1;
            }
        }
    }
    if n == 0 {
        return Axis::Z;
    }
    let mean = sum.map(|s| s / n as f64);
    let best = (0..3)
        .max_by(|&a, &b| mean[a].total_cmp(&mean[b]))
        .unwrap_or(2);
    let second = (0..3)
        .filter(|&a| a != best)
        .map(|a| mean[a].abs())
        .fold(0.0, f64::max);
    if mean[best] > 100.0 && mean[best] > 1.5 * second {
        [Axis::X, Axis::Y, Axis::Z][best]
    } else {
        Axis::Z
    }
}

/// The bones of the skeleton as pairs of joint indices (see [`JOINTS_PER_FRAME`]): wrist to
/// each digit's first joint, along each digit, and the knuckle line of the four fingers.
pub fn bones() -> Vec<[u8; 2]> {
    let j = |d: usize, k: usize| (1 + 4 * d + k) as u8;
    let mut b = Vec::new();
    for d in 0..5 {
        b.push([0, j(d, 0)]);
        for k in 0..3 {
            b.push([j(d, k), j(d, k + 1)]);
        }
    }
    for d in 1..4 {
        b.push([j(d, 0), j(d + 1, 0)]);
    }
    b
}

#[derive(Serialize)]
struct Blobs {
    joints: String,
    markers: String,
    status: String,
    model_markers: Option<String>,
    dof: String,
    fit: String,
    others: Option<String>,
}

#[derive(Serialize)]
struct Payload<'a> {
    version: u32,
    title: &'a str,
    frames: usize,
    rate_hz: f64,
    hand: &'static str,
    up: Axis,
    up_from_data: bool,
    dof_names: Vec<&'static str>,
    marker_names: &'a [String],
    /// Per marker: the digit index (0 thumb … 4 little), or -1 for the palm/unknown.
    marker_digit: Vec<i8>,
    other_names: Vec<String>,
    bones: Vec<[u8; 2]>,
    events: Vec<ViewEvent>,
    fit_error_recomputed: bool,
    data: Blobs,
}

fn check_len(what: &'static str, given: usize, frames: usize) -> Result<(), ViewError> {
    if given == frames {
        Ok(())
    } else {
        Err(ViewError::Length {
            what,
            given,
            frames,
        })
    }
}

/// The page's data as JSON (what [`html`] embeds).
pub fn payload_json(input: &ViewInput) -> Result<String, ViewError> {
    let n = input.markers.frames.len();
    if n == 0 || input.joints.rows.is_empty() {
        return Err(ViewError::Empty);
    }
    if input.joints.rows.len() != n {
        return Err(ViewError::FrameCount {
            joints: input.joints.rows.len(),
            markers: n,
        });
    }
    let rate = input.markers.rate_hz;
    if !(rate.is_finite() && rate > 0.0) {
        return Err(ViewError::BadRate(rate));
    }
    let width = input.markers.names.len();
    for row in &input.markers.frames {
        check_len("a markers.csv frame", row.len(), width)?;
    }
    let hand = Hand::new(input.model.clone())?;
    let postures = postures(input.joints)?;

    let mut joints = Vec::with_capacity(n * JOINTS_PER_FRAME * 3);
    for p in &postures {
        let j = hand.joints(p);
        joints.extend(j.wrist.to_array());
        for d in &j.digits {
            for q in d {
                joints.extend(q.to_array());
            }
        }
    }
    let mut positions = Vec::with_capacity(n * width * 3);
    let mut status = Vec::with_capacity(n * width);
    for row in &input.markers.frames {
        for m in row {
            positions.extend(m.position().unwrap_or([f64::NAN; 3]));
            status.push(match m {
                MarkerEstimate::Observed(_) => 0u8,
                MarkerEstimate::Predicted(_) => 1,
                MarkerEstimate::Missing => 2,
            });
        }
    }
    // The set's markers in the table's column order.
    let set_index: Vec<Option<usize>> = input
        .markers
        .names
        .iter()
        .map(|n| input.markerset.and_then(|s| s.index_of(n)))
        .collect();
    let model_markers = input
        .markerset
        .filter(|_| set_index.iter().any(Option::is_some))
        .map(|set| {
            let mut v = Vec::with_capacity(n * width * 3);
            for p in &postures {
                for i in &set_index {
                    match i {
                        Some(i) => v.extend(hand.marker(p, &set.markers[*i]).to_array()),
                        None => v.extend([f64::NAN; 3]),
                    }
                }
            }
            encode_f32(v)
        });
    let marker_digit: Vec<i8> = set_index
        .iter()
        .map(|i| {
            i.and_then(|i| input.markerset?.markers[i].attach.digit())
                .map_or(-1, |d| d.index() as i8)
        })
        .collect();
    let (fit, recomputed): (Vec<Option<f64>>, bool) = match (input.fit_error, input.markerset) {
        (Some(f), _) => {
            check_len("the fit error", f.len(), n)?;
            (f.to_vec(), false)
        }
        (None, Some(set)) => (fit_errors(&hand, set, &postures, input.markers), true),
        (None, None) => (vec![None; n], true),
    };
    let dof: Vec<f64> = postures.iter().flat_map(|p| p.to_dof_degrees()).collect();

    let (other_names, others) = match input.others {
        Some(o) if !o.names.is_empty() => {
            check_len("the non-hand points", o.frames.len(), n)?;
            let mut v = Vec::with_capacity(n * o.names.len() * 3);
            for row in &o.frames {
                check_len("a frame of non-hand points", row.len(), o.names.len())?;
                for p in row {
                    v.extend(p.unwrap_or([f64::NAN; 3]));
                }
            }
            (o.names.clone(), Some(encode_f32(v)))
        }
        _ => (Vec::new(), None),
    };

    let mut events = marker_events(input.markers);
    for e in &input.events {
        if e.frame >= n {
            return Err(ViewError::EventFrame {
                kind: e.kind.name(),
                frame: e.frame,
                frames: n,
            });
        }
        let mut e = e.clone();
        e.end = e.end.map(|x| x.clamp(e.frame + 1, n));
        events.push(e);
    }
    events.sort_by_key(|e| e.frame);

    let (up, up_from_data) = match input.up {
        Some(a) => (a, false),
        None => (guess_up(input.markers), true),
    };
    let payload = Payload {
        version: FORMAT_VERSION,
        title: input.title,
        frames: n,
        rate_hz: rate,
        hand: input.model.side.name(),
        up,
        up_from_data,
        dof_names: DOF_NAMES.to_vec(),
        marker_names: &input.markers.names,
        marker_digit,
        other_names,
        bones: bones(),
        events,
        fit_error_recomputed: recomputed,
        data: Blobs {
            joints: encode_f32(joints),
            markers: encode_f32(positions),
            status: BASE64.encode(&status),
            model_markers,
            dof: encode_f32(dof),
            fit: encode_f32(fit.iter().map(|v| v.unwrap_or(f64::NAN))),
            others,
        },
    };
    // `</` is escaped so that no string can close the <script> element.
    let json = serde_json::to_string(&payload).map_err(|e| ViewError::Encode(e.to_string()))?;
    Ok(json.replace("</", "<\\/"))
}

/// The self-contained page of `input`.
pub fn html(input: &ViewInput) -> Result<String, ViewError> {
    let data = payload_json(input)?;
    let title = escape_html(input.title);
    // The placeholders in template order, each filled once: nothing inserted is searched again.
    let mut page = String::with_capacity(TEMPLATE.len() + STYLE.len() + SCRIPT.len() + data.len());
    let mut rest = TEMPLATE;
    for (mark, text) in [
        ("/*TITLE*/", title.as_str()),
        ("/*STYLE*/", STYLE),
        ("/*DATA*/", data.as_str()),
        ("/*SCRIPT*/", SCRIPT),
    ] {
        let (head, tail) = rest.split_once(mark).unwrap_or((rest, ""));
        page.push_str(head);
        page.push_str(text);
        rest = tail;
    }
    page.push_str(rest);
    Ok(page)
}

/// Writes the page of `input` to `path` (whole or not at all).
pub fn write_html(path: &Path, input: &ViewInput) -> Result<(), ViewError> {
    let page = html(input)?;
    Ok(handpose_io::write_atomically(path, |w| {
        w.write_all(page.as_bytes())
    })?)
}

fn escape_html(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    use super::*;
    use handpose_kinematics::Side;

    #[test]
    fn float32_base64_round_trip() {
        let values = [0.0, -1.5, 1234.5678, f64::NAN, 1e-3, -0.0];
        let text = encode_f32(values);
        // 6 values × 4 bytes = 24 bytes → 32 base64 characters, no padding.
        assert_eq!(text.len(), 32);
        let back = decode_f32(&text).unwrap();
        assert_eq!(back.len(), values.len());
        for (a, b) in values.iter().zip(&back) {
            if a.is_nan() {
                assert!(b.is_nan());
            } else {
                assert_eq!(*b, *a as f32);
            }
        }
        assert!(decode_f32("AAAA").is_none(), "3 bytes are not a float32");
        assert!(decode_f32("not base64!").is_none());
    }

    #[test]
    fn base64_size_is_four_thirds() {
        for n in [1usize, 2, 3, 100, 1001] {
            let text = encode_f32((0..n).map(|i| i as f64));
            assert_eq!(text.len(), (4 * n).div_ceil(3) * 4, "n = {n}");
        }
    }

    fn tables(frames: usize) -> (HandModel, MarkerSet, JointTable, MarkerTable) {
        let model = HandModel::average(Side::Right);
        let set = MarkerSet::builtin("glove13").unwrap();
        let hand = Hand::new(model.clone()).unwrap();
        let mut rows = Vec::new();
        let mut mrows = Vec::new();
        for k in 0..frames {
            let mut p = hand.rest_posture(Default::default());
            p.wrist.translation = handpose_kinematics::glam::DVec3::new(k as f64, 0.0, 400.0);
            rows.push(p.to_dof_degrees().to_vec());
            let m = hand.markers(&p, &set);
            mrows.push(
                m.iter()
                    .enumerate()
                    .map(|(i, q)| match (k, i) {
                        (1, 0) => MarkerEstimate::Predicted(q.to_array()),
                        (2, 0) => MarkerEstimate::Missing,
                        _ => MarkerEstimate::Observed(q.to_array()),
                    })
                    .collect(),
            );
        }
        let joints = JointTable {
            names: DOF_NAMES.iter().map(|s| s.to_string()).collect(),
            rate_hz: 100.0,
            rows,
        };
        let markers = MarkerTable {
            names: set.markers.iter().map(|m| m.name.clone()).collect(),
            rate_hz: 100.0,
            frames: mrows,
        };
        (model, set, joints, markers)
    }

    #[test]
    fn payload_sizes_and_contents() {
        let (model, set, joints, markers) = tables(5);
        let json =
            payload_json(&ViewInput::new("t", &model, &joints, &markers).with_markerset(&set))
                .unwrap();
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        let m = set.markers.len();
        let len = |k: &str| decode_f32(v["data"][k].as_str().unwrap()).unwrap().len();
        assert_eq!(v["frames"], 5);
        assert_eq!(len("joints"), 5 * JOINTS_PER_FRAME * 3);
        assert_eq!(len("markers"), 5 * m * 3);
        assert_eq!(len("model_markers"), 5 * m * 3);
        assert_eq!(len("dof"), 5 * 27);
        assert_eq!(len("fit"), 5);
        let status = BASE64
            .decode(v["data"]["status"].as_str().unwrap())
            .unwrap();
        assert_eq!(status.len(), 5 * m);
        assert_eq!(&status[m..m + 1], &[1], "frame 1, marker 0 predicted");
        assert_eq!(&status[2 * m..2 * m + 1], &[2], "frame 2, marker 0 missing");
        // The markers sit on the model: the recomputed fit error is ~0 (float32 of mm).
        let fit = decode_f32(v["data"]["fit"].as_str().unwrap()).unwrap();
        assert!(fit.iter().all(|e| e.abs() < 1e-6), "{fit:?}");
        // Marker 0 disappeared at frame 1 and reappeared at frame 3.
        let ev = v["events"].as_array().unwrap();
        assert_eq!(ev.len(), 2);
        assert_eq!(
            (ev[0]["frame"].as_u64(), ev[0]["kind"].as_str()),
            (Some(1), Some("disappeared"))
        );
        assert_eq!(
            (ev[1]["frame"].as_u64(), ev[1]["kind"].as_str()),
            (Some(3), Some("reappeared"))
        );
        // The wrist translation of frame 3 is the first joint.
        let j = decode_f32(v["data"]["joints"].as_str().unwrap()).unwrap();
        let f3 = 3 * JOINTS_PER_FRAME * 3;
        assert_eq!(&j[f3..f3 + 3], &[3.0, 0.0, 400.0]);
        assert_eq!(v["up"], "z");
    }

    #[test]
    fn guesses_z_up_for_a_hand_above_a_floor_at_z0() {
        let (_, _, _, markers) = tables(3);
        assert_eq!(guess_up(&markers), Axis::Z);
        let mut y_up = markers.clone();
        for row in &mut y_up.frames {
            for m in row {
                if let MarkerEstimate::Observed(p) = m {
                    *p = [p[0], p[2] + 600.0, p[1]];
                }
            }
        }
        assert_eq!(guess_up(&y_up), Axis::Y);
    }

    #[test]
    fn refuses_mismatched_tables_with_one_line() {
        let (model, _, joints, mut markers) = tables(4);
        markers.frames.pop();
        let e = html(&ViewInput::new("t", &model, &joints, &markers)).unwrap_err();
        assert_eq!(
            e.to_string(),
            "joints.csv has 4 frames but markers.csv has 3"
        );
        let (model, _, mut joints, markers) = tables(2);
        joints.names[5] = "other".into();
        let e = html(&ViewInput::new("t", &model, &joints, &markers)).unwrap_err();
        assert_eq!(e.to_string(), "joints.csv has no column \"wrist_rz\"");
        let bad = vec![ViewEvent {
            frame: 9,
            end: None,
            kind: EventKind::Suspect,
            marker: None,
            note: None,
        }];
        let e = html(&ViewInput::new("t", &model, &tables(2).2, &markers).with_events(bad))
            .unwrap_err();
        assert_eq!(
            e.to_string(),
            "event suspect at frame 9 is outside the 2 frames"
        );
    }

    #[test]
    fn the_page_cannot_be_closed_by_a_title_or_name() {
        let (model, _, joints, mut markers) = tables(2);
        markers.names[0] = "</script><b>".into();
        let page = html(&ViewInput::new("<i>&", &model, &joints, &markers)).unwrap();
        assert_eq!(
            page.matches("</script>").count(),
            TEMPLATE.matches("</script>").count()
        );
        assert!(page.contains("&lt;i&gt;&amp;"));
    }
}
