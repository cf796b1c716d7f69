//! The page's data: the checked input turned into JSON with base64 arrays.

use base64::Engine;
use base64::engine::general_purpose::STANDARD as BASE64;
use handpose_io::tables::{MarkerEstimate, MarkerTable};
use handpose_kinematics::{DOF_NAMES, Hand, Posture};
use serde::Serialize;

use crate::derive::{bones, fit_errors, guess_up, marker_events, postures};
use crate::{Axis, FORMAT_VERSION, JOINTS_PER_FRAME, ViewError, ViewEvent, ViewInput, encode_f32};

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

/// The page's data as JSON (what [`html`](crate::html) embeds).
pub fn payload_json(input: &ViewInput) -> Result<String, ViewError> {
    let n = check_tables(input)?;
    let rate = input.markers.rate_hz;
    let hand = Hand::new(input.model.clone())?;
    let postures = postures(input.joints)?;
    let joints = joint_centres(&hand, &postures);
    let (positions, status) = marker_positions(input.markers);
    let set_index = set_columns(input);
    let model_markers = model_markers(input, &hand, &postures, &set_index);
    let marker_digit = marker_digits(input, &set_index);
    let (fit, recomputed) = fit_error(input, &hand, &postures, n)?;
    let dof: Vec<f64> = postures.iter().flat_map(|p| p.to_dof_degrees()).collect();
    let (other_names, others) = other_points(input, n)?;
    let events = timeline_events(input, n)?;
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

/// The number of frames, after checking that the tables are not empty, agree on it, have a
/// positive rate and rows as wide as the marker names.
fn check_tables(input: &ViewInput) -> Result<usize, ViewError> {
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
    Ok(n)
}

/// The [`JOINTS_PER_FRAME`] joint centres of every frame, flattened to x, y, z.
fn joint_centres(hand: &Hand, postures: &[Posture]) -> Vec<f64> {
    let mut joints = Vec::with_capacity(postures.len() * JOINTS_PER_FRAME * 3);
    for p in postures {
        let j = hand.joints(p);
        joints.extend(j.wrist.to_array());
        for d in &j.digits {
            for q in d {
                joints.extend(q.to_array());
            }
        }
    }
    joints
}

/// The table's marker positions (NaN where missing), flattened, and per marker its status:
/// 0 observed, 1 predicted, 2 missing.
fn marker_positions(markers: &MarkerTable) -> (Vec<f64>, Vec<u8>) {
    let (n, width) = (markers.frames.len(), markers.names.len());
    let mut positions = Vec::with_capacity(n * width * 3);
    let mut status = Vec::with_capacity(n * width);
    for row in &markers.frames {
        for m in row {
            positions.extend(m.position().unwrap_or([f64::NAN; 3]));
            status.push(match m {
                MarkerEstimate::Observed(_) => 0u8,
                MarkerEstimate::Predicted(_) => 1,
                MarkerEstimate::Missing => 2,
            });
        }
    }
    (positions, status)
}

/// The set's markers in the table's column order.
fn set_columns(input: &ViewInput) -> Vec<Option<usize>> {
    input
        .markers
        .names
        .iter()
        .map(|n| input.markerset.and_then(|s| s.index_of(n)))
        .collect()
}

/// The model's marker positions in every frame (NaN for columns not in the set), encoded;
/// `None` without a set or when no column is in it.
fn model_markers(
    input: &ViewInput,
    hand: &Hand,
    postures: &[Posture],
    set_index: &[Option<usize>],
) -> Option<String> {
    input
        .markerset
        .filter(|_| set_index.iter().any(Option::is_some))
        .map(|set| {
            let mut v = Vec::with_capacity(postures.len() * set_index.len() * 3);
            for p in postures {
                for i in set_index {
                    match i {
                        Some(i) => v.extend(hand.marker(p, &set.markers[*i]).to_array()),
                        None => v.extend([f64::NAN; 3]),
                    }
                }
            }
            encode_f32(v)
        })
}

/// Per column: the digit index of its marker (0 thumb … 4 little), or -1 for the
/// palm/unknown.
fn marker_digits(input: &ViewInput, set_index: &[Option<usize>]) -> Vec<i8> {
    set_index
        .iter()
        .map(|i| {
            i.and_then(|i| input.markerset?.markers[i].attach.digit())
                .map_or(-1, |d| d.index() as i8)
        })
        .collect()
}

/// The fit error per frame: the given one (checked for length), else recomputed with the
/// set, else none; and whether it was recomputed.
fn fit_error(
    input: &ViewInput,
    hand: &Hand,
    postures: &[Posture],
    n: usize,
) -> Result<(Vec<Option<f64>>, bool), ViewError> {
    Ok(match (input.fit_error, input.markerset) {
        (Some(f), _) => {
            check_len("the fit error", f.len(), n)?;
            (f.to_vec(), false)
        }
        (None, Some(set)) => (fit_errors(hand, set, postures, input.markers), true),
        (None, None) => (vec![None; n], true),
    })
}

/// The non-hand points' names and positions (encoded; NaN when not seen), checked against
/// the recording's length.
fn other_points(input: &ViewInput, n: usize) -> Result<(Vec<String>, Option<String>), ViewError> {
    Ok(match input.others {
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
    })
}

/// The marker table's events and the input's (their intervals clamped to the recording),
/// sorted by frame.
fn timeline_events(input: &ViewInput, n: usize) -> Result<Vec<ViewEvent>, ViewError> {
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
    Ok(events)
}
