//! Stages *fit wrist* (paper §4.1) and *fit digits*: the frame's posture from its
//! observations, started from the prediction.

use handpose_kinematics::glam::{DQuat, DVec3};
use handpose_kinematics::{ChainPlace, Digit, DigitAngles, Posture, WristPose, fit_rigid_near};

use crate::compiled::{Compiled, Kind};
use crate::config::WristSearch;
use crate::digit::{
    MAX_DIGIT_MARKERS, Stop, Trig, UNUSED, fit_digit, fit_digit_flexed, positions, top_link,
};
use crate::error::TrackingError;
use crate::estimate::WristSource;
use crate::state::{State, offset_of};
use crate::tip::solve_tip;
use crate::wrist::{TEMPORAL_MM, TEMPORAL_PARTIAL_RIGID_MM, TwoMarker};

/// Prior of the partial-digit fit (seen link markers, hidden tip), mm per radian: how
/// strongly the angles the seen markers do not determine stay at the prediction.
pub const PARTIAL_PRIOR_MM: f64 = 2.0;

/// Distance (mm) within which a link marker agrees with the tip's IK solution (no least
/// squares needed). Zero: every frame with a seen link marker is fit to all the digit's
/// markers, so the posture does not switch between the tip's exact solution and the least
/// squares as the disagreement crosses a threshold (issue #10: 5° spikes and stuck values
/// on the real glove recording).
const LINK_AGREEMENT_MM: f64 = 0.0;

/// The weight of digit `d`'s flexed-abduction prior in the digit fits
/// ([`TrackerParams::abduction_flexed_mm`](crate::TrackerParams::abduction_flexed_mm); zero
/// for the thumb, whose CMC abduction has no collateral ligaments that close its range).
fn abd_flexed(c: &Compiled, d: Digit) -> f64 {
    if d == Digit::Thumb {
        0.0
    } else {
        c.config.params.abduction_flexed_mm
    }
}

/// Iterations of a seen-tip digit's least squares from the tip IK.
const SEEN_TIP_ITERATIONS: usize = 4;

/// How far a warm-started least squares' step may still move the markers when it stops
/// ([`fit_seen_tip`], [`Stop::Settled`]), as a fraction of their RMS residual: 1 % of it,
/// far below the markers' noise (which the residual measures); a noise-free fit converges.
const WARM_SETTLED: f64 = 0.01;

/// RMS residual (mm) of a partial-digit fit above which it is restarted from rest.
const PARTIAL_RESTART_MM: f64 = 2.0;

/// Working memory of the fits.
#[derive(Debug, Clone, Default)]
pub(crate) struct FitScratch {
    model_pts: Vec<DVec3>,
    world_pts: Vec<DVec3>,
    digit_pts: Vec<(ChainPlace, DVec3)>,
}

/// The last rigid fit of palm markers and its inputs: the identification's re-fit of the
/// wrist ([`crate::identify::refit_wrist`]) and the frame's wrist fit are usually given the
/// same points (every palm marker kept its point), and [`fit_rigid_near`] is a function of
/// them alone (to round-off: its start only decides how it gets there).
#[derive(Debug, Clone, Default)]
pub(crate) struct RigidMemo {
    model: Vec<DVec3>,
    world: Vec<DVec3>,
    pose: Option<WristPose>,
}

impl RigidMemo {
    /// The pose of the rigid fit of `model` onto `world` (unweighted Kabsch, by
    /// [`fit_rigid_near`] from the rotation `near`: the frame's predicted wrist), `None`
    /// when it fails; the last answer when the inputs are the last ones bit for bit.
    pub(crate) fn fit(
        &mut self,
        model: &[DVec3],
        world: &[DVec3],
        near: DQuat,
    ) -> Option<WristPose> {
        let same = |a: &[DVec3], b: &[DVec3]| {
            a.len() == b.len()
                && a.iter()
                    .zip(b)
                    .all(|(p, q)| p.to_array().map(f64::to_bits) == q.to_array().map(f64::to_bits))
        };
        if !(same(&self.model, model) && same(&self.world, world)) {
            self.pose = fit_rigid_near(model, world, near).ok().map(|f| f.pose);
            self.model.clear();
            self.model.extend_from_slice(model);
            self.world.clear();
            self.world.extend_from_slice(world);
        }
        self.pose
    }
}

/// Stage *fit wrist*: the wrist pose from the observed palm markers `obs` and its source
/// (rigid with three or more, the two-marker search with two, else the prediction `pred`,
/// translated to a single seen palm marker). Reads the offsets of `st` (`None`: the first
/// frame, which must have two palm markers).
pub(crate) fn fit_wrist(
    c: &Compiled,
    st: Option<&State>,
    frame: usize,
    obs: &[Option<DVec3>],
    pred: &Posture,
    s: &mut FitScratch,
    rigid: &mut RigidMemo,
) -> Result<(WristPose, WristSource), TrackingError> {
    let first = st.is_none();
    let (model, world) = (&mut s.model_pts, &mut s.world_pts);
    // Palm offsets are not used here: a common drift of them could not be observed.
    c.palm_pairs(|i| obs[i], model, world);
    let mut result = None;
    if model.len() >= 3
        && let Some(pose) = rigid.fit(model, world, pred.wrist.rotation)
    {
        result = Some((pose, WristSource::Rigid));
    }
    if result.is_none() && model.len() >= 2 {
        let tips: [Option<DVec3>; 5] = std::array::from_fn(|d| c.tip[d].and_then(|i| obs[i]));
        let links = std::array::from_fn(|d| {
            tips[d]?;
            c.digit_markers[d]
                .iter()
                .zip(&c.digit_points[d])
                .find_map(|(&i, place)| (!place.tip).then_some((*place, obs[i]?)))
        });
        let problem = TwoMarker {
            hand: &c.hand,
            mode: c.config.params.mode,
            model: [model[0], model[1]],
            world: [world[0], world[1]],
            tips,
            links,
            hints: pred.digits,
            reference: pred.wrist.rotation,
            has_reference: !first,
            temporal_mm: if c.palm.len() >= 3 {
                TEMPORAL_PARTIAL_RIGID_MM
            } else {
                TEMPORAL_MM
            },
            plane_normal: c.plane_normal,
        };
        let seed = c
            .config
            .params
            .seed
            .wrapping_mul(0x9E37_79B9_7F4A_7C15)
            .wrapping_add(frame as u64);
        let ga = c.config.wrist_ga.with_seed(seed);
        let closed_only = c.config.params.wrist_search == WristSearch::ClosedForm;
        if let Some(fit) = problem.solve(&ga, closed_only) {
            let src = if fit.closed_form {
                WristSource::TwoMarkerPlane
            } else {
                WristSource::Genetic
            };
            result = Some((fit.pose, src));
        }
    }
    let n_palm = model.len();
    let (w, src) = match result {
        Some(r) => r,
        None if first => {
            return Err(TrackingError::NoWrist {
                frame,
                why: crate::wrist::no_wrist_why(world),
            });
        }
        None => {
            // Predicted; one palm marker still pins the translation.
            let mut w = pred.wrist;
            if n_palm == 1
                && let Some(&i) = c.palm.iter().find(|&&i| obs[i].is_some())
                && let Some(o) = obs[i]
            {
                let p = c.predicted_world(i, &w, &pred.digits, offset_of(st, i));
                w.translation += o - p;
            }
            (w, WristSource::Predicted)
        }
    };
    if !(w.translation.is_finite() && w.rotation.is_finite()) {
        return Err(TrackingError::NoWrist {
            frame,
            why: "the wrist fit is not finite".into(),
        });
    }
    Ok((w, src))
}

/// The digits of a frame.
#[derive(Debug, Clone, Copy)]
pub(crate) struct DigitsFit {
    pub(crate) digits: [DigitAngles; 5],
    /// Per digit: any of its markers observed.
    pub(crate) seen: [bool; 5],
    /// Per digit and free angle (abd, base, middle): determined by the observations.
    pub(crate) dof_seen: [[bool; 3]; 5],
    /// Per digit: its markers at the final angles, when already computed.
    pub(crate) final_pos: [Option<[DVec3; MAX_DIGIT_MARKERS]>; 5],
}

/// Stage *fit digits*: each digit from its observed markers in the palm frame `obs_palm`
/// (tip IK, least squares over the link markers, or the partial fit), started from the
/// prediction `pred` (with its trigonometry `pred_trig`, [`crate::markers::model_markers_at`]);
/// a digit with nothing seen keeps its prediction. Reads the offsets of `st`.
pub(crate) fn fit_digits(
    c: &Compiled,
    st: Option<&State>,
    obs_palm: &[Option<DVec3>],
    pred: &[DigitAngles; 5],
    pred_trig: &[Option<Trig>; 5],
    s: &mut FitScratch,
) -> Result<DigitsFit, TrackingError> {
    let mut out = DigitsFit {
        digits: *pred,
        seen: [false; 5],
        dof_seen: [[false; 3]; 5],
        final_pos: [None; 5],
    };
    for d in Digit::ALL {
        let di = d.index();
        let pts = &mut s.digit_pts;
        pts.clear();
        for &i in &c.digit_markers[di] {
            if let (Kind::Digit(p), Some(w)) = (c.kinds[i], obs_palm[i]) {
                pts.push((p, w));
            }
        }
        let hint = pred[di];
        let tip = c.tip[di].and_then(|i| obs_palm[i]);
        if pts.is_empty() {
            continue;
        }
        out.seen[di] = true;
        // A tip, or a marker beyond the first link, determines all three angles; a
        // marker on the first link only the abduction and the base flexion.
        let all = c.digit_markers[di].iter().any(|&i| {
            obs_palm[i].is_some()
                && match c.kinds[i] {
                    Kind::Digit(p) => p.link >= 1,
                    _ => true,
                }
        });
        out.dof_seen[di] = [true, true, all];
        out.digits[di] = match tip {
            Some(t) => {
                let warm = refits_link_markers(c, pts)
                    && st.is_some_and(|st| same_markers_as_last(c, st, di, obs_palm));
                let trig = pred_trig[di].as_ref();
                let (a, pos) = fit_seen_tip(c, d, t, &hint, trig, warm, pts, obs_palm)?;
                out.final_pos[di] = pos;
                a
            }
            None => fit_hidden_tip(c, st, d, &hint, pred_trig[di].as_ref(), pts, obs_palm, &[]),
        };
    }
    Ok(out)
}

/// Whether a seen-tip digit with the seen markers `pts` is refit by least squares to its
/// link markers (the configuration fits them, and one is seen).
fn refits_link_markers(c: &Compiled, pts: &[(ChainPlace, DVec3)]) -> bool {
    c.config.params.fit_link_markers && pts.len() > 1
}

/// Whether digit `di` had, in the last frame, exactly the seen markers (digit-fit inputs)
/// it has in `obs_palm`: then its fitted angles, through the prediction, are a start for
/// this frame's least squares.
fn same_markers_as_last(c: &Compiled, st: &State, di: usize, obs_palm: &[Option<DVec3>]) -> bool {
    c.digit_markers[di]
        .iter()
        .all(|&i| obs_palm[i].is_some() == st.last_fit_palm.get(i).is_some_and(Option::is_some))
}

/// A digit whose tip `t` is seen: the tip IK (branch chosen), re-fit by least squares to
/// all seen markers `pts` when a link marker disagrees with it by more than the noise.
/// Returns the angles and, when not re-fit, the digit's markers at them.
///
/// `warm`: the digit is refit ([`refits_link_markers`]) and was fit to the same markers in
/// the last frame, so the prediction `hint` (its angles there, moved at their velocity)
/// starts the least squares instead of the tip IK, stopped once the markers have settled
/// to [`WARM_SETTLED`] of their residual (two steps at 100 Hz, the second one's point
/// evaluated without the Jacobian, [`Stop::Settled`]). The tip IK still runs where it decides something: a
/// digit that reappears or gains or loses a marker (not warm), and a warm fit with an RMS
/// residual above [`PARTIAL_RESTART_MM`], which is checked against the fit from the tip IK
/// (the smaller residual kept), so that a wrong posture, e.g. on the other branch of a
/// nearly straight digit, is not carried on by its own prediction. (On the real glove
/// recording every warm fit whose residual was worse than the tip IK's by more than 0.01 mm
/// had a residual above 3 mm; at or below 2 mm the two fits' angles differ by at most
/// 0.09°.) `hint_trig`: the chain's trigonometry at `hint`, which the warm fit's first
/// evaluation reuses; the markers at a least-squares fit come from its last evaluation's.
#[allow(clippy::too_many_arguments)]
fn fit_seen_tip(
    c: &Compiled,
    d: Digit,
    t: DVec3,
    hint: &DigitAngles,
    hint_trig: Option<&Trig>,
    warm: bool,
    pts: &[(ChainPlace, DVec3)],
    obs_palm: &[Option<DVec3>],
) -> Result<(DigitAngles, Option<[DVec3; MAX_DIGIT_MARKERS]>), TrackingError> {
    let di = d.index();
    let chain = c.hand.chain(d);
    let least_squares = refits_link_markers(c, pts);
    let points = &c.digit_points[di];
    // The digit's markers at a least-squares fit, from its last evaluation.
    let placed = |a: &DigitAngles, trig: Option<Trig>| {
        trig.filter(|t| t.is_at(a, top_link(points))).map(|t| {
            let mut pos = [DVec3::ZERO; MAX_DIGIT_MARKERS];
            t.place(chain, points, &mut pos);
            pos
        })
    };
    let fit = |start: &DigitAngles, trig: Option<&Trig>, stop: Stop| {
        let (a, rms, trig) = fit_digit_flexed(
            chain,
            pts,
            start,
            start,
            1e-3,
            abd_flexed(c, d),
            SEEN_TIP_ITERATIONS,
            stop,
            trig,
        );
        (a, rms, placed(&a, trig))
    };
    let mut warm_fit = None;
    if warm {
        let (a, rms, pos) = fit(hint, hint_trig, Stop::Settled(WARM_SETTLED));
        if rms <= PARTIAL_RESTART_MM {
            return Ok((a, pos));
        }
        warm_fit = Some((a, rms, pos));
    }
    let polys = Some(c.hand.chain_polys(d));
    let mut a = solve_tip(
        chain,
        &c.two_solutions[di],
        t,
        c.config.params.mode,
        polys,
        hint,
        pts,
    )?;
    a.mid_abd = hint.mid_abd;
    if least_squares && link_markers_disagree(c, di, &a, obs_palm) {
        let (cold, rms, pos) = fit(&a, None, Stop::Still);
        return Ok(match warm_fit {
            Some((w, rms_w, pos_w)) if rms_w <= rms => (w, pos_w),
            _ => (cold, pos),
        });
    }
    let mut pos = [DVec3::ZERO; MAX_DIGIT_MARKERS];
    positions(chain, &a, points, &mut pos);
    Ok((a, Some(pos)))
}

/// Whether a seen link marker of digit `di` is farther than [`LINK_AGREEMENT_MM`] from its
/// place at the angles `a`: only the link markers are placed ([`positions`] of a marker
/// depends on its own link alone; on the glove's first links, two `sin_cos` instead of
/// four).
fn link_markers_disagree(
    c: &Compiled,
    di: usize,
    a: &DigitAngles,
    obs_palm: &[Option<DVec3>],
) -> bool {
    let mut links = [UNUSED; MAX_DIGIT_MARKERS];
    let mut seen = [DVec3::ZERO; MAX_DIGIT_MARKERS];
    let mut n = 0;
    for (&i, p) in c.digit_markers[di].iter().zip(&c.digit_points[di]) {
        if !p.tip
            && n < MAX_DIGIT_MARKERS
            && let Some(t) = obs_palm[i]
        {
            links[n] = *p;
            seen[n] = t;
            n += 1;
        }
    }
    let mut pos = [DVec3::ZERO; MAX_DIGIT_MARKERS];
    positions(c.hand.chain(Digit::ALL[di]), a, &links[..n], &mut pos);
    pos[..n]
        .iter()
        .zip(&seen[..n])
        .any(|(m, t)| (*m - *t).length_squared() > LINK_AGREEMENT_MM * LINK_AGREEMENT_MM)
}

/// A digit whose tip is hidden: its seen markers and the predicted positions of its hidden
/// ones (`pts`, in that order), corrected by their model offsets (learned while the tip was
/// seen), the rest held at the prediction (`hint`, with its trigonometry `hint_trig` if at
/// hand).
#[allow(clippy::too_many_arguments)]
fn fit_hidden_tip(
    c: &Compiled,
    st: Option<&State>,
    d: Digit,
    hint: &DigitAngles,
    hint_trig: Option<&Trig>,
    pts: &mut [(ChainPlace, DVec3)],
    obs_palm: &[Option<DVec3>],
    hidden: &[Option<DVec3>],
) -> DigitAngles {
    let chain = c.hand.chain(d);
    let markers = &c.digit_markers[d.index()];
    let seen = markers.iter().filter(|&&i| obs_palm[i].is_some());
    let predicted = markers
        .iter()
        .filter(|&&i| hidden.get(i).is_some_and(Option::is_some));
    for (p, &i) in pts.iter_mut().zip(seen.chain(predicted)) {
        p.1 -= offset_of(st, i);
    }
    let (a, rms, _) = fit_digit_flexed(
        chain,
        pts,
        hint,
        hint,
        PARTIAL_PRIOR_MM,
        0.0,
        8,
        Stop::Still,
        hint_trig,
    );
    if rms > PARTIAL_RESTART_MM {
        // A wrong local solution (or a wrong prediction): try from rest.
        let rest = chain.rest();
        let (b, rms_b) = fit_digit(chain, pts, &rest, hint, PARTIAL_PRIOR_MM, 8);
        if rms_b < rms { b } else { a }
    } else {
        a
    }
}

/// Stage *refit digits to the predicted hidden markers*: each digit whose tip is hidden and
/// whose hidden markers have a predicted position (`hidden`, palm frame) is fit again to its
/// seen markers and those predictions, started from its first fit. Returns, per digit,
/// whether it was.
pub(crate) fn refit_hidden(
    c: &Compiled,
    st: Option<&State>,
    obs_palm: &[Option<DVec3>],
    hidden: &[Option<DVec3>],
    fit: &mut DigitsFit,
    s: &mut FitScratch,
) -> [bool; 5] {
    let mut refit = [false; 5];
    for d in Digit::ALL {
        let di = d.index();
        if c.tip[di].is_some_and(|i| obs_palm[i].is_some())
            || !c.digit_markers[di].iter().any(|&i| hidden[i].is_some())
        {
            continue;
        }
        let pts = &mut s.digit_pts;
        pts.clear();
        for source in [obs_palm, hidden] {
            for &i in &c.digit_markers[di] {
                if let (Kind::Digit(p), Some(w)) = (c.kinds[i], source[i]) {
                    pts.push((p, w));
                }
            }
        }
        let hint = fit.digits[di];
        fit.digits[di] = fit_hidden_tip(c, st, d, &hint, None, pts, obs_palm, hidden);
        fit.final_pos[di] = None;
        refit[di] = true;
    }
    refit
}
