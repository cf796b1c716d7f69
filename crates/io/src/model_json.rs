//! `MODEL.json` (the calibrated hand model) and `TRUTH.json` (a synthetic
//! subject's model plus its true joint angles), as the command-line contract
//! defines them; the full schema is in `docs/model-json.md`.
//!
//! ```text
//! { "format": "handpose-model/1",
//!   "hand": "right",                                  // or "left"
//!   "digits": {                                       // the contract's summary
//!     "thumb":  { "scales": [s1, s2], "segment_lengths_mm": [l1, l2] },
//!     "index":  { ... }, "middle": { ... }, "ring": { ... }, "little": { ... } },
//!   "model": { ... },          // the whole HandModel (io's schema.rs): rebuilds it exactly
//!   "markerset": { ... },      // optional: the MarkerSet (calibrated palm-marker placement)
//!   "calibration": { ... },    // optional: free-form (costs, verdicts, residuals)
//!   // TRUTH.json only:
//!   "rate_hz": 100.0,
//!   "frames": [ { "frame": 0, "time_s": 0.0,
//!                 "joints_deg": { "wrist_tx": ..., ..., "little_dip_flex": ... } }, ... ] }
//! ```
//!
//! * `scales` are the paper's two scale factors (s1 below, s2 above the MP
//!   joint), `segment_lengths_mm` the lengths of those two segments after
//!   scaling ([`HandModel::segment_lengths_mm`]). Both repeat what `model`
//!   holds, for scripts; reading checks that they agree with it.
//! * `joints_deg` has the 27 names of [`DOF_NAMES`], written in that order:
//!   wrist translation in mm, every angle in degrees, the wrist rotation as a
//!   rotation vector (axis × angle) in degrees ([`Posture::to_dof_degrees`]).
//!   `time_s` is `frame / rate_hz`.
//! * Floats are written in the shortest form that reads back to the same bits,
//!   and read back exactly (serde_json's `float_roundtrip`). JSON has no NaN or
//!   infinity: writing a non-finite value is an error, not a `null`.
//! * Unknown top-level keys are ignored (the contract lets files grow); a
//!   `format` other than [`FORMAT`] is refused.
//!
//! [`read_model`] needs `model` and validates it ([`HandModel::validate`],
//! [`MarkerSet::validate`]); [`read_scales`] needs only `digits.<name>.scales`
//! (what `synth --scales FILE.json` uses). A `TRUTH.json` is also a valid
//! `MODEL.json`: [`read_model`] ignores its frames.
//!
//! # Example
//!
//! ```
//! use handpose_io::model_json::{self, ModelFile};
//! use handpose_kinematics::{Digit, HandModel, MarkerSet, Side};
//!
//! let mut model = HandModel::average(Side::Left);
//! model.set_scale(Digit::Index, 0.95, 1.1)?;
//! let set = MarkerSet::builtin("lien7")?;
//! let extra = serde_json::json!({ "index": { "cost": 0.012 } });
//!
//! let text = model_json::to_json_string(&model, Some(&set), Some(&extra))?;
//! let back: ModelFile = model_json::from_json_str(&text)?;
//! assert_eq!(back.model, model);
//! assert_eq!(back.markerset.as_ref(), Some(&set));
//! assert_eq!(back.extra.as_ref(), Some(&extra));
//!
//! // `synth --scales` reads only the summary.
//! let s = model_json::scales_from_json_str(
//!     r#"{ "hand": "left", "digits": { "thumb": { "scales": [1, 1] },
//!          "index": { "scales": [0.95, 1.1] }, "middle": { "scales": [1, 1] },
//!          "ring": { "scales": [1, 1] }, "little": { "scales": [1, 1.2] } } }"#)?;
//! assert_eq!(s.side, Some(Side::Left));
//! assert_eq!(s.scales.index, (0.95, 1.1));
//!
//! // Errors say where.
//! let err = model_json::from_json_str("{ \"hand\": \"up\" }").unwrap_err();
//! assert_eq!(err.to_string(), "line 1, column 14: unknown variant `up`, expected `right` or `left`");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::fmt;
use std::path::Path;

use handpose_kinematics::{DOF_NAMES, Digit, Digits, HandModel, MarkerSet, Posture, Side};
use serde::de::{self, MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use serde_json::Value;

use crate::atomic::write_atomically;
use crate::error::IoError;

mod calibration;
mod schema;
pub use calibration::{
    CalibrationSection, CostSection, DigitSection, LimitSection, ResidualSection, SegmentSection,
    SlideSection, ZeroSection, finite,
};
pub(crate) use schema::MarkerSetSection as MarkerSetJson;
pub(crate) use schema::ModelSection as ModelSchema;
use schema::{MarkerSetSection, ModelSection, PerDigit};

/// The `format` string this module writes and accepts.
pub const FORMAT: &str = "handpose-model/1";

/// How far `segment_lengths_mm` may be from the model's own lengths, mm (room for
/// hand-written files; files written here agree exactly).
pub const SEGMENT_LENGTH_TOLERANCE_MM: f64 = 1e-6;

pub use crate::error::JsonError;

/// A `MODEL.json` as read: everything needed to rebuild the model exactly.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelFile {
    /// The hand model (validated).
    pub model: HandModel,
    /// The marker set with the calibrated palm-marker placement, when the file has one (validated).
    pub markerset: Option<MarkerSet>,
    /// The free-form `calibration` object, when present.
    pub extra: Option<Value>,
}

/// What [`read_scales`] reads: the side, when the file says it, and the scale factors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScalesFile {
    /// `hand`, when present.
    pub side: Option<Side>,
    /// `digits.<name>.scales` as `(s1, s2)`, each checked against the accepted range.
    pub scales: Digits<(f64, f64)>,
}

/// A `TRUTH.json` as read: the subject's model and the true DOF of every frame.
#[derive(Debug, Clone, PartialEq)]
pub struct TruthFile {
    /// The subject's model (validated).
    pub model: HandModel,
    /// The marker set, when the file has one (validated).
    pub markerset: Option<MarkerSet>,
    /// The free-form `calibration` object, when present.
    pub extra: Option<Value>,
    /// Frame rate, Hz.
    pub rate_hz: f64,
    /// Per frame, the 27 DOF in [`DOF_NAMES`] order exactly as in the file:
    /// translations mm, angles degrees (see [`Posture::to_dof_degrees`]).
    pub joints_deg: Vec<[f64; 27]>,
}

impl TruthFile {
    /// The postures of the frames ([`Posture::from_dof_degrees`]).
    pub fn postures(&self) -> Vec<Posture> {
        self.joints_deg
            .iter()
            .map(Posture::from_dof_degrees)
            .collect()
    }
}

// ---------------------------------------------------------------------------
// Schema types.

/// `"right"` / `"left"`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
enum HandName {
    Right,
    Left,
}

impl From<Side> for HandName {
    fn from(s: Side) -> Self {
        match s {
            Side::Right => HandName::Right,
            Side::Left => HandName::Left,
        }
    }
}

impl From<HandName> for Side {
    fn from(h: HandName) -> Self {
        match h {
            HandName::Right => Side::Right,
            HandName::Left => Side::Left,
        }
    }
}

#[derive(Serialize)]
struct DigitSummaryOut {
    scales: [f64; 2],
    segment_lengths_mm: [f64; 2],
}

#[derive(Serialize)]
struct DocOut<'a> {
    format: &'static str,
    hand: HandName,
    digits: PerDigit<DigitSummaryOut>,
    model: ModelSection,
    #[serde(skip_serializing_if = "Option::is_none")]
    markerset: Option<MarkerSetSection>,
    #[serde(skip_serializing_if = "Option::is_none")]
    calibration: Option<&'a Value>,
}

#[derive(Deserialize)]
struct DigitSummaryIn {
    scales: [f64; 2],
    segment_lengths_mm: Option<[f64; 2]>,
}

#[derive(Deserialize)]
struct DocIn {
    format: Option<String>,
    hand: HandName,
    digits: PerDigit<DigitSummaryIn>,
    model: Option<ModelSection>,
    markerset: Option<MarkerSetSection>,
    calibration: Option<Value>,
}

#[derive(Deserialize)]
struct ScalesOnly {
    scales: [f64; 2],
}

#[derive(Deserialize)]
struct ScalesDocIn {
    format: Option<String>,
    hand: Option<HandName>,
    digits: PerDigit<ScalesOnly>,
}

#[derive(Deserialize)]
struct FramesDocIn {
    rate_hz: f64,
    frames: Vec<FrameIn>,
}

#[derive(Deserialize)]
struct FrameIn {
    frame: usize,
    time_s: f64,
    joints_deg: JointsDeg,
}

/// The 27 DOF of a frame, as a JSON object keyed by [`DOF_NAMES`] (written in that order).
struct JointsDeg([f64; 27]);

#[derive(Serialize)]
struct FrameOut<'a> {
    frame: usize,
    time_s: f64,
    joints_deg: &'a JointsDeg,
}

impl Serialize for JointsDeg {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(Some(27))?;
        for (name, v) in DOF_NAMES.iter().zip(&self.0) {
            m.serialize_entry(name, v)?;
        }
        m.end()
    }
}

impl<'de> Deserialize<'de> for JointsDeg {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = JointsDeg;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("an object with the 27 DOF names as keys")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<JointsDeg, A::Error> {
                let mut out = [0.0; 27];
                let mut seen = [false; 27];
                while let Some(key) = map.next_key::<std::borrow::Cow<'de, str>>()? {
                    let Some(i) = DOF_NAMES.iter().position(|n| *n == key) else {
                        return Err(de::Error::unknown_field(&key, &DOF_NAMES));
                    };
                    if seen[i] {
                        return Err(de::Error::duplicate_field(DOF_NAMES[i]));
                    }
                    out[i] = map.next_value()?;
                    seen[i] = true;
                }
                if let Some(i) = seen.iter().position(|s| !s) {
                    return Err(de::Error::missing_field(DOF_NAMES[i]));
                }
                Ok(JointsDeg(out))
            }
        }
        d.deserialize_map(V)
    }
}

// ---------------------------------------------------------------------------
// Writing.

fn check_for_writing(model: &HandModel, markerset: Option<&MarkerSet>) -> Result<(), JsonError> {
    model.validate().map_err(JsonError::Model)?;
    if let Some(set) = markerset {
        set.validate().map_err(JsonError::Model)?;
    }
    Ok(())
}

fn doc_out<'a>(
    model: &'a HandModel,
    markerset: Option<&'a MarkerSet>,
    extra: Option<&'a Value>,
) -> DocOut<'a> {
    DocOut {
        format: FORMAT,
        hand: model.side.into(),
        digits: PerDigit::from_fn(|d| {
            let (s1, s2) = model.scale(d);
            let (l1, l2) = model.segment_lengths_mm(d);
            DigitSummaryOut {
                scales: [s1, s2],
                segment_lengths_mm: [l1, l2],
            }
        }),
        model: model.into(),
        markerset: markerset.map(MarkerSetSection::from),
        calibration: extra,
    }
}

fn pretty(doc: &DocOut) -> Result<String, JsonError> {
    // Serialising plain structs and a `Value` into a string cannot fail; map it anyway.
    serde_json::to_string_pretty(doc).map_err(|e| JsonError::syntax(&e))
}

/// The `MODEL.json` text of a model (validated first), with an optional marker set and
/// free-form `calibration` object. Pretty-printed, LF newlines, ends with a newline.
pub fn to_json_string(
    model: &HandModel,
    markerset: Option<&MarkerSet>,
    extra: Option<&Value>,
) -> Result<String, JsonError> {
    check_for_writing(model, markerset)?;
    let mut s = pretty(&doc_out(model, markerset, extra))?;
    s.push('\n');
    Ok(s)
}

/// Writes `MODEL.json` whole or not at all (see [`to_json_string`]).
pub fn write_model(
    path: &Path,
    model: &HandModel,
    markerset: Option<&MarkerSet>,
    extra: Option<&Value>,
) -> Result<(), IoError> {
    let text = to_json_string(model, markerset, extra).map_err(|e| e.with_path(path))?;
    write_atomically(path, |w| w.write_all(text.as_bytes()))
}

fn check_rate(rate_hz: f64) -> Result<(), JsonError> {
    if rate_hz.is_finite() && rate_hz > 0.0 {
        Ok(())
    } else {
        Err(JsonError::BadRate(rate_hz))
    }
}

/// The DOF of a posture for writing, checked: finite, unit wrist quaternion.
fn posture_dof(index: usize, p: &Posture) -> Result<[f64; 27], JsonError> {
    let q = p.wrist.rotation;
    let norm = q.length();
    if norm.is_finite() && (norm - 1.0).abs() > 1e-6 {
        return Err(JsonError::Frame {
            index,
            why: format!("wrist rotation is not a unit quaternion (norm {norm})"),
        });
    }
    let v = p.to_dof_degrees();
    // A non-finite input shows in its own DOF (the quaternion in the three rotation DOF).
    match DOF_NAMES.iter().zip(&v).find(|(_, x)| !x.is_finite()) {
        Some((name, &value)) => Err(JsonError::NonFinite {
            frame: index,
            name,
            value,
        }),
        None => Ok(v),
    }
}

/// The `TRUTH.json` text: the `MODEL.json` of the model plus `rate_hz` and one entry of
/// `frames` per posture (one line per frame).
pub fn truth_to_json_string(
    model: &HandModel,
    markerset: Option<&MarkerSet>,
    rate_hz: f64,
    postures: &[Posture],
) -> Result<String, JsonError> {
    check_for_writing(model, markerset)?;
    check_rate(rate_hz)?;
    let frames = postures
        .iter()
        .enumerate()
        .map(|(i, p)| posture_dof(i, p).map(JointsDeg))
        .collect::<Result<Vec<_>, _>>()?;
    let head = pretty(&doc_out(model, markerset, None))?;
    // The head is an object ending in "\n}": continue it with the frames, one per line.
    // (serde_json's pretty printer always ends an object so; the fallback is never taken.)
    let Some(body) = head.strip_suffix("\n}") else {
        return Err(JsonError::Missing("the end of the serialised model object"));
    };
    let mut s = String::with_capacity(body.len() + 64 + frames.len() * 800);
    s.push_str(body);
    s.push_str(",\n  \"rate_hz\": ");
    s.push_str(&serde_json::to_string(&rate_hz).map_err(|e| JsonError::syntax(&e))?);
    s.push_str(",\n  \"frames\": [");
    for (i, f) in frames.iter().enumerate() {
        let line = serde_json::to_string(&FrameOut {
            frame: i,
            time_s: i as f64 / rate_hz,
            joints_deg: f,
        })
        .map_err(|e| JsonError::syntax(&e))?;
        s.push_str(if i == 0 { "\n    " } else { ",\n    " });
        s.push_str(&line);
    }
    s.push_str(if frames.is_empty() {
        "]\n}\n"
    } else {
        "\n  ]\n}\n"
    });
    Ok(s)
}

/// Writes `TRUTH.json` whole or not at all (see [`truth_to_json_string`]).
pub fn write_truth(
    path: &Path,
    model: &HandModel,
    markerset: Option<&MarkerSet>,
    rate_hz: f64,
    postures: &[Posture],
) -> Result<(), IoError> {
    let text =
        truth_to_json_string(model, markerset, rate_hz, postures).map_err(|e| e.with_path(path))?;
    write_atomically(path, |w| w.write_all(text.as_bytes()))
}

// ---------------------------------------------------------------------------
// Reading.

fn parse<'a, T: Deserialize<'a>>(text: &'a str) -> Result<T, JsonError> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    serde_json::from_str(text).map_err(|e| JsonError::syntax(&e))
}

fn check_format(format: Option<&str>) -> Result<(), JsonError> {
    match format {
        None | Some(FORMAT) => Ok(()),
        Some(other) => Err(JsonError::UnsupportedFormat {
            found: other.to_string(),
            expected: FORMAT,
        }),
    }
}

fn pair(v: [f64; 2]) -> String {
    format!("[{}, {}]", v[0], v[1])
}

fn model_from_doc(doc: DocIn) -> Result<ModelFile, JsonError> {
    check_format(doc.format.as_deref())?;
    let digits = doc.digits.into_digits(|x| x);
    let markerset: Option<MarkerSet> = doc.markerset.map(MarkerSet::from);
    let Some(model) = doc.model.map(HandModel::from) else {
        return Err(JsonError::Missing(
            "\"model\" (the whole hand model; a file of only \"hand\" and \"digits\" is read by read_scales)",
        ));
    };
    model.validate().map_err(JsonError::Model)?;
    let side: Side = doc.hand.into();
    if side != model.side {
        return Err(JsonError::Disagrees {
            field: "hand".into(),
            file: side.name().into(),
            model: model.side.name().into(),
        });
    }
    for d in Digit::ALL {
        let s = digits.get(d);
        let (s1, s2) = model.scale(d);
        if s.scales != [s1, s2] {
            return Err(JsonError::Disagrees {
                field: format!("digits.{}.scales", d.name()),
                file: pair(s.scales),
                model: pair([s1, s2]),
            });
        }
        if let Some(l) = s.segment_lengths_mm {
            let (l1, l2) = model.segment_lengths_mm(d);
            let close = |a: f64, b: f64| (a - b).abs() <= SEGMENT_LENGTH_TOLERANCE_MM;
            if !(close(l[0], l1) && close(l[1], l2)) {
                return Err(JsonError::Disagrees {
                    field: format!("digits.{}.segment_lengths_mm", d.name()),
                    file: pair(l),
                    model: pair([l1, l2]),
                });
            }
        }
    }
    if let Some(set) = &markerset {
        set.validate().map_err(JsonError::Model)?;
    }
    Ok(ModelFile {
        model,
        markerset,
        extra: doc.calibration,
    })
}

/// Parses and checks a `MODEL.json` (or `TRUTH.json`, whose frames are ignored).
pub fn from_json_str(text: &str) -> Result<ModelFile, JsonError> {
    model_from_doc(parse(text)?)
}

/// Parses and checks a `TRUTH.json`: the model as [`from_json_str`], `rate_hz`, and per
/// frame `frame` = its index, `time_s` = `frame / rate_hz` (within 1e-9 relative), all 27
/// DOF names exactly once.
pub fn truth_from_json_str(text: &str) -> Result<TruthFile, JsonError> {
    let file = from_json_str(text)?;
    let frames: FramesDocIn = parse(text)?;
    check_rate(frames.rate_hz)?;
    let mut joints_deg = Vec::with_capacity(frames.frames.len());
    for (i, f) in frames.frames.into_iter().enumerate() {
        if f.frame != i {
            return Err(JsonError::Frame {
                index: i,
                why: format!("\"frame\" is {}, expected {i}", f.frame),
            });
        }
        let t = i as f64 / frames.rate_hz;
        if (f.time_s - t).abs() > 1e-9 * t.abs().max(1.0) {
            return Err(JsonError::Frame {
                index: i,
                why: format!("\"time_s\" is {}, expected frame / rate_hz = {t}", f.time_s),
            });
        }
        joints_deg.push(f.joints_deg.0);
    }
    Ok(TruthFile {
        model: file.model,
        markerset: file.markerset,
        extra: file.extra,
        rate_hz: frames.rate_hz,
        joints_deg,
    })
}

/// Parses only `hand` (optional) and `digits.<name>.scales` of a `MODEL.json`-schema
/// text, checking each scale factor against the accepted range
/// ([`handpose_kinematics::model::SCALE_RANGE`]). Everything else in the file is ignored.
pub fn scales_from_json_str(text: &str) -> Result<ScalesFile, JsonError> {
    let doc: ScalesDocIn = parse(text)?;
    check_format(doc.format.as_deref())?;
    let digits = doc.digits.into_digits(|x| x);
    for d in Digit::ALL {
        let [s1, s2] = digits.get(d).scales;
        handpose_kinematics::model::check_scale(d, s1, s2).map_err(JsonError::Model)?;
    }
    Ok(ScalesFile {
        side: doc.hand.map(Side::from),
        scales: Digits::from_fn(|d| {
            let [s1, s2] = digits.get(d).scales;
            (s1, s2)
        }),
    })
}

fn read_text(path: &Path) -> Result<String, IoError> {
    let bytes = std::fs::read(path).map_err(|error| IoError::Io {
        path: path.to_path_buf(),
        error,
    })?;
    String::from_utf8(bytes).map_err(|e| {
        let good = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        let line = 1 + good.iter().filter(|&&b| b == b'\n').count();
        let column = 1 + good.iter().rev().take_while(|&&b| b != b'\n').count();
        JsonError::Syntax {
            line,
            column,
            message: "invalid utf-8".into(),
        }
        .with_path(path)
    })
}

/// Reads a `MODEL.json` (see [`from_json_str`]).
pub fn read_model(path: &Path) -> Result<ModelFile, IoError> {
    from_json_str(&read_text(path)?).map_err(|e| e.with_path(path))
}

/// Reads a `TRUTH.json` (see [`truth_from_json_str`]).
pub fn read_truth(path: &Path) -> Result<TruthFile, IoError> {
    truth_from_json_str(&read_text(path)?).map_err(|e| e.with_path(path))
}

/// Reads the side and scale factors of a `MODEL.json`-schema file (see
/// [`scales_from_json_str`]): what `synth --scales FILE.json` uses.
pub fn read_scales(path: &Path) -> Result<ScalesFile, IoError> {
    scales_from_json_str(&read_text(path)?).map_err(|e| e.with_path(path))
}

#[cfg(test)]
mod tests;
