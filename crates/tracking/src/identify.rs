//! Stage *identify* (unlabeled frames, paper §4.2): which anonymous point is which marker.

use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{DigitAngles, Posture, WristPose};

use crate::assign::{Hungarian, Sparse, greedy_into};
use crate::coherence::coherence_of_steps;
use crate::compiled::Compiled;
use crate::config::Assignment;
use crate::fit::RigidMemo;
use crate::state::State;
use crate::wrist::TwoMarker;

/// Working memory of the identification.
#[derive(Debug, Clone, Default)]
pub(crate) struct IdentifyScratch {
    pub(crate) pred_world: Vec<DVec3>,
    costs: Vec<f64>,
    /// Per marker, where its finite costs are (`near_start`, `near_cols`: [`Sparse`]).
    near_start: Vec<usize>,
    near_cols: Vec<usize>,
    pairs: Vec<(f64, usize, usize)>,
    point_used: Vec<bool>,
    hungarian: Hungarian,
    pub(crate) model_pts: Vec<DVec3>,
    pub(crate) world_pts: Vec<DVec3>,
}

/// Identifies `points` against the predictions at `digits` in the palm frame `wrist` (the
/// predicted wrist, or in the second pass the wrist re-fit to the first pass's palm
/// markers, for every marker: predicting the markers seen in the last frame in the
/// predicted wrist while the hidden ones are in the re-fit one let a hidden marker take a
/// tracked neighbour's point whenever the wrist moved, 55 → 22 wrong labels on seeds 0–9 of
/// the real recording at 10 Hz). Reads the marker tracks of `st`; writes per marker the
/// index of its point (or `None`) into `out`.
#[allow(clippy::too_many_arguments)]
pub(crate) fn identify(
    c: &Compiled,
    st: &State,
    wrist: &WristPose,
    digits: &[DigitAngles; 5],
    now: f64,
    points: &[[f64; 3]],
    s: &mut IdentifyScratch,
    out: &mut Vec<Option<usize>>,
) {
    let n = c.len();
    let m = points.len();
    let cfg = &c.config.params;
    predict_world(c, st, wrist, digits, now, &mut s.pred_world);
    fill_costs(
        c,
        st,
        points,
        &s.pred_world,
        &mut s.costs,
        &mut s.near_start,
        &mut s.near_cols,
    );
    let gate = cfg.gate_mm;
    let ghost_cost = cfg.ghost_cost_mm;
    // A marker seen in the last frame costs `ghost_cost` to lose; one already hidden
    // `hidden_cost_mm` to stay hidden.
    let hidden_cost = cfg.hidden_cost_mm;
    let occluded = |i: usize| {
        if st.markers[i].seen {
            ghost_cost
        } else {
            hidden_cost
        }
    };
    let costs = &s.costs;
    match cfg.assignment {
        Assignment::Optimal => s.hungarian.solve(
            n,
            m,
            |i, j| costs[i * m + j],
            Some(Sparse {
                start: &s.near_start,
                cols: &s.near_cols,
            }),
            gate,
            occluded,
            ghost_cost,
            out,
        ),
        Assignment::Greedy => {
            // The same acceptance as the optimal assignment, pair by pair: a pair is
            // taken only if it is cheaper than leaving both unassigned.
            greedy_into(
                n,
                m,
                |i, j| {
                    let cost = costs[i * m + j];
                    if cost < occluded(i) + ghost_cost {
                        cost
                    } else {
                        f64::INFINITY
                    }
                },
                gate,
                &mut s.pairs,
                &mut s.point_used,
                out,
            );
        }
    }
    out.truncate(n);
}

/// Every marker's predicted world position for the identification into `out`: a marker
/// seen in the last frame on its own world track (within
/// [`TrackerParams::world_track_max_interval_s`](crate::TrackerParams::world_track_max_interval_s)), else the model at
/// `digits` in the palm frame `wrist`.
fn predict_world(
    c: &Compiled,
    st: &State,
    wrist: &WristPose,
    digits: &[DigitAngles; 5],
    now: f64,
    out: &mut Vec<DVec3>,
) {
    let cfg = &c.config.params;
    out.clear();
    for (i, t) in st.markers.iter().enumerate() {
        let p = if t.seen && now - st.time <= cfg.world_track_max_interval_s {
            t.world[1] + t.vel * (now - st.time)
        } else {
            c.predicted_world(i, wrist, digits, t.offset)
        };
        out.push(p);
    }
}

/// The marker × point costs (row-major, `∞` outside the gate) into `costs`: the distance
/// to the marker's prediction `pred_world`, plus the path coherence of the step to the
/// point times [`TrackerParams::coherence_scale_mm`](crate::TrackerParams::coherence_scale_mm).
/// Per marker, the points with a finite cost into `near_cols` (marker `i`'s from
/// `near_start[i]` to `near_start[i + 1]`).
fn fill_costs(
    c: &Compiled,
    st: &State,
    points: &[[f64; 3]],
    pred_world: &[DVec3],
    costs: &mut Vec<f64>,
    near_start: &mut Vec<usize>,
    near_cols: &mut Vec<usize>,
) {
    let cfg = &c.config.params;
    let m = points.len();
    costs.clear();
    costs.resize(c.len() * m, f64::INFINITY);
    let gate = cfg.gate_mm;
    // Squared distances above this have their distance above the gate (however it
    // rounds): those pairs are skipped without the square root.
    let far = (gate * (1.0 + 1e-9)).powi(2);
    let scale = cfg.coherence_scale_mm;
    let weights = cfg.coherence_weights;
    near_start.clear();
    near_cols.clear();
    for (i, t) in st.markers.iter().enumerate() {
        near_start.push(near_cols.len());
        let path = (t.valid >= 2).then_some((t.world[0], t.world[1]));
        for (j, p) in points.iter().enumerate() {
            let p = DVec3::from_array(*p);
            let d2 = (p - pred_world[i]).length_squared();
            if d2 > far {
                continue;
            }
            let d = d2.sqrt();
            if d > gate {
                continue;
            }
            let mut cost = d;
            if scale > 0.0
                && let Some((a, b)) = path
            {
                let psi = coherence_of_steps((b - a).to_array(), (p - b).to_array(), weights);
                if psi.is_finite() {
                    cost += scale * psi;
                }
            }
            costs[i * m + j] = cost;
            near_cols.push(j);
        }
    }
    near_start.push(near_cols.len());
}

/// After a first identification, the wrist fit to the identified palm markers (rigid
/// with three or more; with two, the prediction turned onto the marker axis).
pub(crate) fn refit_wrist(
    c: &Compiled,
    pred: &Posture,
    points: &[[f64; 3]],
    point_of: &[Option<usize>],
    s: &mut IdentifyScratch,
    rigid: &mut RigidMemo,
) -> Option<WristPose> {
    let (model, world) = (&mut s.model_pts, &mut s.world_pts);
    c.palm_pairs(
        |i| point_of[i].map(|j| DVec3::from_array(points[j])),
        model,
        world,
    );
    if model.len() >= 3 {
        rigid.fit(model, world, pred.wrist.rotation)
    } else if model.len() == 2 {
        TwoMarker {
            hand: &c.hand,
            mode: c.config.params.mode,
            model: [model[0], model[1]],
            world: [world[0], world[1]],
            tips: [None; 5],
            hints: pred.digits,
            reference: pred.wrist.rotation,
            has_reference: true,
            temporal_mm: 0.0,
            plane_normal: None,
        }
        .aligned_reference()
    } else {
        None
    }
}
