//! Stage *identify* (unlabeled frames, paper §4.2): which anonymous point is which marker.

use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{DigitAngles, Posture, WristPose};

use crate::assign::{Hungarian, Sparse, greedy_into};
use crate::coherence::coherence_of_steps;
use crate::compiled::Compiled;
use crate::config::Assignment;
use crate::fit::RigidMemo;
use crate::state::{MarkerTrack, State};
use crate::wrist::TwoMarker;

/// Which identification of the frame a call of [`identify`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Pass {
    /// The frame's first (or only) identification.
    First,
    /// Another identification of the same frame's points (the second pass, in the wrist
    /// re-fit to the first's palm markers): a marker whose row of costs is the last
    /// call's keeps it, and with every row the same so does the assignment.
    Again,
}

/// Working memory of the identification.
#[derive(Debug, Clone, Default)]
pub(crate) struct IdentifyScratch {
    pub(crate) pred_world: Vec<DVec3>,
    /// Per marker that is not on its own world track: the model at the predicted digits
    /// plus its offset, palm frame (the same in every pass of a frame).
    pred_palm: Vec<Option<DVec3>>,
    costs: Vec<f64>,
    /// Per marker, where its finite costs are (`near_start`, `near_cols`: [`Sparse`]).
    near_start: Vec<usize>,
    near_cols: Vec<usize>,
    /// The last call's `pred_world`, `near_start` and `near_cols` (a pass [`Pass::Again`]
    /// compares its rows with them).
    last_pred: Vec<DVec3>,
    last_start: Vec<usize>,
    last_cols: Vec<usize>,
    /// The last call's assignment and digit angles.
    assigned: Vec<Option<usize>>,
    digits: [DigitAngles; 5],
    /// One row's finite costs ([`Costs::row`]).
    row: Vec<(usize, f64)>,
    pairs: Vec<(f64, usize, usize)>,
    point_used: Vec<bool>,
    hungarian: Hungarian,
    pub(crate) model_pts: Vec<DVec3>,
    pub(crate) world_pts: Vec<DVec3>,
}

/// Identifies `points` against the predictions at `digits` (whose markers `model` holds:
/// [`crate::markers::model_markers_at`]) in the palm frame `wrist` (the
/// predicted wrist, or in the second pass the wrist re-fit to the first pass's palm
/// markers, for every marker: predicting the markers seen in the last frame in the
/// predicted wrist while the hidden ones are in the re-fit one let a hidden marker take a
/// tracked neighbour's point whenever the wrist moved, 55 → 22 wrong labels on seeds 0–9 of
/// the real recording at 10 Hz). Reads the marker tracks of `st`; writes per marker the
/// index of its point (or `None`) into `out`. A pass [`Pass::Again`] (the same frame's
/// `points`, `st` and `now`) recomputes only the rows of costs whose prediction moved, and
/// when every row is the last call's, returns the last call's assignment: the same costs
/// give the same answer.
#[allow(clippy::too_many_arguments)]
pub(crate) fn identify(
    c: &Compiled,
    st: &State,
    wrist: &WristPose,
    digits: &[DigitAngles; 5],
    model: &[DVec3],
    now: f64,
    points: &[[f64; 3]],
    pass: Pass,
    s: &mut IdentifyScratch,
    out: &mut Vec<Option<usize>>,
) {
    let n = c.len();
    let m = points.len();
    let again = pass == Pass::Again
        && s.pred_world.len() == n
        && s.pred_palm.len() == n
        && s.costs.len() == n * m
        && s.near_start.len() == n + 1
        && s.assigned.len() == n
        && s.digits == *digits;
    std::mem::swap(&mut s.pred_world, &mut s.last_pred);
    std::mem::swap(&mut s.near_start, &mut s.last_start);
    std::mem::swap(&mut s.near_cols, &mut s.last_cols);
    if !again {
        model_palm(c, st, model, now, &mut s.pred_palm);
        s.digits = *digits;
    }
    predict_world(c, st, wrist, now, &s.pred_palm, &mut s.pred_world);
    let costs = Costs {
        c,
        st,
        points,
        pred_world: &s.pred_world,
    };
    if again {
        let same = costs.refill(
            &s.last_pred,
            &s.last_start,
            &s.last_cols,
            &mut s.costs,
            &mut s.near_start,
            &mut s.near_cols,
            &mut s.row,
        );
        if same {
            out.clone_from(&s.assigned);
            return;
        }
    } else {
        costs.fill(
            &mut s.costs,
            &mut s.near_start,
            &mut s.near_cols,
            &mut s.row,
        );
    }
    solve_assignment(c, st, n, m, s, out);
    out.truncate(n);
    s.assigned.clone_from(out);
}

/// The assignment of the `n` markers to the `m` points by the costs in `s` (optimal or
/// greedy, as configured), a marker left unassigned at its occlusion cost; written into
/// `out`.
fn solve_assignment(
    c: &Compiled,
    st: &State,
    n: usize,
    m: usize,
    s: &mut IdentifyScratch,
    out: &mut Vec<Option<usize>>,
) {
    let cfg = &c.config.params;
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
}

/// Whether marker track `t` is predicted on its own world track at `now` (seen in the last
/// frame, within
/// [`TrackerParams::world_track_max_interval_s`](crate::TrackerParams::world_track_max_interval_s)).
#[inline]
fn on_world_track(c: &Compiled, st: &State, t: &MarkerTrack, now: f64) -> bool {
    t.seen && now - st.time <= c.config.params.world_track_max_interval_s
}

/// Per marker not on its own world track ([`on_world_track`]): its model position `model`
/// (right-hand palm frame, [`Compiled::model_palm`] bit for bit) plus its offset, into `out`
/// (the part of its prediction that does not depend on the wrist).
fn model_palm(c: &Compiled, st: &State, model: &[DVec3], now: f64, out: &mut Vec<Option<DVec3>>) {
    out.clear();
    out.extend(
        st.markers
            .iter()
            .zip(model)
            .map(|(t, m)| (!on_world_track(c, st, t, now)).then(|| *m + t.offset)),
    );
}

/// Every marker's predicted world position for the identification into `out`: a marker
/// on its own world track ([`on_world_track`]) extrapolated along it, else its model
/// position `palm` ([`model_palm`]) in the palm frame `wrist`
/// ([`Compiled::predicted_world`], bit for bit).
fn predict_world(
    c: &Compiled,
    st: &State,
    wrist: &WristPose,
    now: f64,
    palm: &[Option<DVec3>],
    out: &mut Vec<DVec3>,
) {
    out.clear();
    out.extend(st.markers.iter().zip(palm).map(|(t, q)| match q {
        Some(q) => c.hand.palm_to_world(wrist, *q),
        None => t.world[1] + t.vel * (now - st.time),
    }));
}

/// The marker × point costs of a frame: the distance to the marker's prediction
/// `pred_world`, plus the path coherence of the step to the point times
/// [`TrackerParams::coherence_scale_mm`](crate::TrackerParams::coherence_scale_mm); `∞`
/// outside the gate.
struct Costs<'a> {
    c: &'a Compiled,
    st: &'a State,
    points: &'a [[f64; 3]],
    pred_world: &'a [DVec3],
}

impl Costs<'_> {
    /// Marker `i`'s finite costs, in increasing point order, into `row` (as `(point, cost)`).
    fn row(&self, i: usize, row: &mut Vec<(usize, f64)>) {
        let cfg = &self.c.config.params;
        let gate = cfg.gate_mm;
        // Squared distances above this have their distance above the gate (however it
        // rounds): those pairs are skipped without the square root.
        let far = (gate * (1.0 + 1e-9)).powi(2);
        let scale = cfg.coherence_scale_mm;
        let weights = cfg.coherence_weights;
        let t = &self.st.markers[i];
        let path = (t.valid >= 2).then_some((t.world[0], t.world[1]));
        let pred = self.pred_world[i];
        row.clear();
        for (j, p) in self.points.iter().enumerate() {
            let p = DVec3::from_array(*p);
            let d2 = (p - pred).length_squared();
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
            row.push((j, cost));
        }
    }

    /// Every cost (row-major, `∞` outside the gate) into `costs`, and per marker the points
    /// with a finite cost into `near_cols` (marker `i`'s from `near_start[i]` to
    /// `near_start[i + 1]`).
    fn fill(
        &self,
        costs: &mut Vec<f64>,
        near_start: &mut Vec<usize>,
        near_cols: &mut Vec<usize>,
        row: &mut Vec<(usize, f64)>,
    ) {
        let m = self.points.len();
        let n = self.st.markers.len();
        costs.clear();
        costs.resize(n * m, f64::INFINITY);
        near_start.clear();
        near_cols.clear();
        for i in 0..n {
            near_start.push(near_cols.len());
            self.row(i, row);
            for &(j, cost) in row.iter() {
                costs[i * m + j] = cost;
                near_cols.push(j);
            }
        }
        near_start.push(near_cols.len());
    }

    /// [`Costs::fill`] over the last call's matrix `costs` (of the same points, with the
    /// predictions `last_pred` and finite entries `last_start`, `last_cols`): only the rows
    /// whose prediction moved are computed again. Returns whether every row came out as
    /// the last call's (the same columns, the same costs bit for bit).
    #[allow(clippy::too_many_arguments)]
    fn refill(
        &self,
        last_pred: &[DVec3],
        last_start: &[usize],
        last_cols: &[usize],
        costs: &mut [f64],
        near_start: &mut Vec<usize>,
        near_cols: &mut Vec<usize>,
        row: &mut Vec<(usize, f64)>,
    ) -> bool {
        let m = self.points.len();
        let bits = |v: DVec3| v.to_array().map(f64::to_bits);
        near_start.clear();
        near_cols.clear();
        let mut same = true;
        for (i, (p, q)) in self.pred_world.iter().zip(last_pred).enumerate() {
            near_start.push(near_cols.len());
            let old = &last_cols[last_start[i]..last_start[i + 1]];
            if bits(*p) == bits(*q) {
                near_cols.extend_from_slice(old);
                continue;
            }
            self.row(i, row);
            let costs = &mut costs[i * m..(i + 1) * m];
            same &= row.len() == old.len()
                && row
                    .iter()
                    .zip(old)
                    .all(|(&(j, x), &k)| j == k && x.to_bits() == costs[j].to_bits());
            for &k in old {
                costs[k] = f64::INFINITY;
            }
            for &(j, x) in row.iter() {
                costs[j] = x;
                near_cols.push(j);
            }
        }
        near_start.push(near_cols.len());
        same
    }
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
            links: [None; 5],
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
