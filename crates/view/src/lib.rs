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

mod derive;
mod encode;
mod error;
mod input;
mod payload;

pub use derive::{bones, fit_errors, guess_up, marker_events, postures};
pub use encode::{decode_f32, encode_f32};
pub use error::ViewError;
pub use input::{Axis, EventKind, OtherPoints, ViewEvent, ViewInput};
pub use payload::payload_json;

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
    use base64::Engine;
    use base64::engine::general_purpose::STANDARD as BASE64;
    use handpose_io::tables::{JointTable, MarkerEstimate, MarkerTable};
    use handpose_kinematics::Side;
    use handpose_kinematics::{DOF_NAMES, Hand, HandModel, MarkerSet};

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
    fn rejected_and_jumped_samples_reach_the_page_and_every_kind_has_a_timeline_row() {
        let (model, _, joints, markers) = tables(5);
        let name = markers.names[1].clone();
        let event = |frame, kind| ViewEvent {
            frame,
            end: None,
            kind,
            marker: Some(name.clone()),
            note: None,
        };
        let events = vec![event(4, EventKind::Jumped), event(2, EventKind::Rejected)];
        let input = ViewInput::new("t", &model, &joints, &markers).with_events(events);
        let v: serde_json::Value = serde_json::from_str(&payload_json(&input).unwrap()).unwrap();
        let kinds: Vec<(u64, &str, &str)> = v["events"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|e| e["marker"] == name.as_str())
            .map(|e| {
                let s = |k: &str| e[k].as_str().unwrap_or("");
                (e["frame"].as_u64().unwrap(), s("kind"), s("marker"))
            })
            .collect();
        assert!(kinds.contains(&(2, "rejected", name.as_str())), "{kinds:?}");
        assert!(kinds.contains(&(4, "jumped", name.as_str())), "{kinds:?}");
        // In frame order, whatever the order given.
        let frames: Vec<u64> = v["events"]
            .as_array()
            .unwrap()
            .iter()
            .map(|e| e["frame"].as_u64().unwrap())
            .collect();
        assert!(frames.is_sorted(), "{frames:?}");
        // The script draws a row of every kind, in ALL's order, and says what each means.
        let rows = SCRIPT
            .lines()
            .find(|l| l.trim_start().starts_with("const EV_ROWS = {"))
            .unwrap();
        for (i, kind) in EventKind::ALL.iter().enumerate() {
            assert_eq!(EventKind::from_name(kind.name()), Some(*kind));
            assert!(rows.contains(&format!("{}: {i}", kind.name())), "{rows}");
            let meaning = format!("\n    {}: ", kind.name());
            assert!(
                SCRIPT.contains(&meaning),
                "no EV_MEANING of {}",
                kind.name()
            );
        }
        assert_eq!(rows.matches(':').count(), EventKind::ALL.len(), "{rows}");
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
