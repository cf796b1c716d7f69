//! What a run did: [`report`] fills `report.json`'s schema types
//! ([`handpose_io::report_json`]) from a run of [`track`](super::track), including the
//! identification of an unlabeled run checked against the file's labels (the README's
//! headline figure); [`chirality_warning`] says when the markers fit the other hand,
//! [`hand_warning`] that or the units.

use handpose_io::report_json::{
    FitErrorReport, Identification, MarkerReport, MarkerSetChoice, OfflineEstimate, Placement,
    Report, ReportEvent, Stat, Timings, WristCounts,
};
use handpose_kinematics::{Hand, HandModel, MarkerSet, Side};
use handpose_markers::MarkerSequence;
use handpose_tracking::{Event, MarkerStatus, PoseEstimate, TrackerParams, WristSource};

use super::Tracked;

/// `report.json`'s events of `est`: every re-identification, and each run of consecutive
/// suspect frames of one marker as one interval.
fn report_events<'a>(
    frames: impl IntoIterator<Item = &'a [Event]>,
    names: &[String],
) -> Vec<ReportEvent> {
    let mut out = Vec::new();
    // Open suspect interval per marker: (first frame, last frame).
    let mut open: Vec<Option<(usize, usize)>> = vec![None; names.len()];
    let close = |out: &mut Vec<ReportEvent>, m: usize, (a, b): (usize, usize)| {
        out.push(ReportEvent {
            frame: a,
            end: (b > a).then_some(b),
            kind: "suspect",
            marker: names[m].clone(),
        });
    };
    for (k, events) in frames.into_iter().enumerate() {
        let mut suspect_now = vec![false; names.len()];
        for ev in events {
            let (kind, marker) = match *ev {
                Event::Suspect { marker } if marker < names.len() => {
                    suspect_now[marker] = true;
                    continue;
                }
                Event::Reidentified { marker } => ("reidentified", marker),
                Event::Rejected { marker } => ("rejected", marker),
                Event::Jumped { marker } => ("jumped", marker),
                _ => continue,
            };
            if marker < names.len() {
                out.push(ReportEvent {
                    frame: k,
                    end: None,
                    kind,
                    marker: names[marker].clone(),
                });
            }
        }
        for (m, now) in suspect_now.into_iter().enumerate() {
            match (open[m], now) {
                (Some((a, _)), true) => open[m] = Some((a, k)),
                (None, true) => open[m] = Some((k, k)),
                (Some(iv), false) => {
                    close(&mut out, m, iv);
                    open[m] = None;
                }
                (None, false) => {}
            }
        }
    }
    for (m, iv) in open.into_iter().enumerate() {
        if let Some(iv) = iv {
            close(&mut out, m, iv);
        }
    }
    out.sort_by_key(|e| e.frame);
    out
}

/// Frames [`chirality_warning`] tracks (the first ones: a sequence of these frames gives
/// the warning of the whole).
pub const CHIRALITY_FRAMES: usize = 200;

/// A warning when the markers fit the other hand much better: the first frames of `seq`
/// (up to 200) are tracked, labeled, with `model` and with its mirror image, and the
/// warning is given when the mirror's mean fit error e(j) is below half of the model's.
/// A left hand processed as right (or the reverse) shows this way: the palm markers'
/// chirality does not match the model's. `None` when the hands agree or either run fails.
pub fn chirality_warning(
    seq: &MarkerSequence,
    model: &HandModel,
    set: &MarkerSet,
    config: &TrackerParams,
) -> Option<String> {
    chirality_check(seq, model, None, set, config)
}

/// [`chirality_warning`] with the model already compiled (`hand`, [`Hand::new`] of it):
/// only the mirror image is compiled.
pub fn chirality_warning_compiled(
    seq: &MarkerSequence,
    hand: &Hand,
    set: &MarkerSet,
    config: &TrackerParams,
) -> Option<String> {
    chirality_check(seq, hand.model(), Some(hand), set, config)
}

/// What the markers say against `model` before a run: numbers in another unit than they
/// were read in ([`units_warning`](super::units_warning)), else the other hand
/// ([`chirality_warning`]; meaningless with the units wrong).
pub fn hand_warning(
    seq: &MarkerSequence,
    model: &HandModel,
    set: &MarkerSet,
    config: &TrackerParams,
) -> Option<String> {
    super::units_warning(seq, set).or_else(|| chirality_warning(seq, model, set, config))
}

/// [`hand_warning`] with the model already compiled (`hand`).
pub fn hand_warning_compiled(
    seq: &MarkerSequence,
    hand: &Hand,
    set: &MarkerSet,
    config: &TrackerParams,
) -> Option<String> {
    super::units_warning(seq, set).or_else(|| chirality_warning_compiled(seq, hand, set, config))
}

/// [`chirality_warning`], with `model` compiled as `hand` if given.
fn chirality_check(
    seq: &MarkerSequence,
    model: &HandModel,
    hand: Option<&Hand>,
    set: &MarkerSet,
    config: &TrackerParams,
) -> Option<String> {
    let n = seq.frame_count().min(CHIRALITY_FRAMES);
    let head = seq.slice(0..n).ok()?;
    // Only the fit error is compared: the estimates' own, without the rest of a report.
    let fit = |m: &HandModel, hand: Option<&Hand>| -> Option<f64> {
        let compiled;
        let hand = match hand {
            Some(h) => h,
            None => {
                compiled = Hand::new(m.clone()).ok()?;
                &compiled
            }
        };
        let est = super::track::track_labeled_compiled(hand, set, &head, config).ok()?;
        let mean = fit_error_report(&est).mean;
        mean.is_finite().then_some(mean)
    };
    let mut mirrored = model.clone();
    mirrored.side = match model.side {
        Side::Right => Side::Left,
        Side::Left => Side::Right,
    };
    // The mirror compiled from `hand` (the same tables) when it is given.
    let mirror = hand.and_then(|h| h.with_side(mirrored.side).ok());
    // The two runs are independent: side by side.
    let (this, other) = rayon::join(|| fit(model, hand), || fit(&mirrored, mirror.as_ref()));
    let (this, other) = (this?, other?);
    (other < 0.5 * this).then(|| {
        format!(
            "the markers fit a {} hand better than the model's {} hand (fit error e(j) {other:.4} vs {this:.4} over the first {n} frames): is this the other hand? Then calibrate a {}-hand model (handpose calibrate --hand {}) and track with it",
            mirrored.side.name(),
            model.side.name(),
            mirrored.side.name(),
            mirrored.side.name()
        )
    })
}

/// Summarises a run of [`track`](super::track) on `seq`.
pub fn report(tracked: &Tracked, seq: &MarkerSequence) -> Report {
    let est = &tracked.estimates;
    let set = &tracked.markerset;
    let t = tally(est, set, &tracked.hand);
    let identification = tracked
        .sources
        .as_ref()
        .map(|sources| identification(tracked, sources, seq));
    let frames = est.len();
    let track_s = tracked.elapsed.as_secs_f64();
    let names: Vec<String> = set.markers.iter().map(|m| m.name.clone()).collect();
    let mut events = report_events(est.iter().map(|e| e.events.as_slice()), &names);
    if let Some(o) = &tracked.offline {
        events.extend(o.corrected.iter().map(|&(frame, m)| ReportEvent {
            frame,
            end: None,
            kind: "corrected",
            marker: names[m].clone(),
        }));
        events.sort_by_key(|e| e.frame);
    }
    Report {
        input: None,
        model: None,
        reidentified: events.iter().filter(|e| e.kind == "reidentified").count(),
        rejected: events.iter().filter(|e| e.kind == "rejected").count(),
        events,
        markerset: MarkerSetChoice {
            name: set.name.clone(),
            placement: Placement::Default,
        },
        warnings: Vec::new(),
        hand: tracked.hand.model().side,
        mode: tracked.mode,
        unlabeled: tracked.sources.is_some(),
        frames,
        rate_hz: tracked.rate_hz,
        fit_error: fit_error_report(est),
        observed: t.counts[0],
        predicted: t.counts[1],
        missing: t.counts[2],
        ghosts_rejected: t.ghosts,
        reappeared: t.reappeared,
        disappeared: t.disappeared,
        identification,
        wrist: t.wrist,
        markers: marker_reports(set, t.per_marker),
        timings: Timings {
            track_s,
            per_frame_us: if frames > 0 {
                track_s * 1e6 / frames as f64
            } else {
                0.0
            },
            ..Timings::default()
        },
        offline: tracked.offline.as_ref().map(|o| OfflineEstimate {
            estimate: o.estimate,
            gaps_filled: o.gaps_filled,
            samples_filled: o.samples_filled,
            gaps_left: o.gaps_left,
            samples_corrected: o.corrected.len(),
            smooth_hz: o.smooth_hz,
            max_gap_s: o.max_gap_s,
        }),
    }
}

/// The fit error's mean, max, median and count over the frames that have one.
fn fit_error_report(est: &[PoseEstimate]) -> FitErrorReport {
    let mut fits: Vec<f64> = est.iter().filter_map(|e| e.fit_error).collect();
    let fit = Stat::of(fits.iter().copied());
    fits.sort_by(f64::total_cmp);
    let median = if fits.is_empty() {
        f64::NAN
    } else {
        fits[fits.len() / 2]
    };
    FitErrorReport {
        mean: fit.mean,
        max: fit.max,
        median,
        frames: fit.count,
    }
}

/// What [`report`] counts over the frames.
struct Tally {
    /// Observed, predicted and missing marker samples.
    counts: [usize; 3],
    /// Per marker: the same counts and the residuals of its observed samples (mm).
    per_marker: Vec<([usize; 3], Vec<f64>)>,
    /// Ghost points rejected.
    ghosts: usize,
    /// Reappearance events.
    reappeared: usize,
    /// Disappearance events.
    disappeared: usize,
    /// Frames per wrist source.
    wrist: WristCounts,
}

/// Counts marker states, residuals, events and wrist sources over the frames.
fn tally(est: &[PoseEstimate], set: &MarkerSet, hand: &Hand) -> Tally {
    let mut counts = [0usize; 3];
    let mut per_marker: Vec<([usize; 3], Vec<f64>)> = vec![([0; 3], Vec::new()); set.markers.len()];
    let (mut ghosts, mut reappeared, mut disappeared) = (0, 0, 0);
    let mut wrist = WristCounts::default();
    for e in est {
        let model_markers = hand.markers(&e.posture, set);
        for (i, m) in e.markers.iter().enumerate() {
            let s = match m.status {
                MarkerStatus::Observed => 0,
                MarkerStatus::Predicted => 1,
                MarkerStatus::Missing => 2,
            };
            counts[s] += 1;
            per_marker[i].0[s] += 1;
            if let (MarkerStatus::Observed, Some(p)) = (m.status, m.position) {
                let d = model_markers[i] - handpose_kinematics::glam::DVec3::from_array(p);
                per_marker[i].1.push(d.length());
            }
        }
        for ev in &e.events {
            match ev {
                Event::GhostRejected { .. } => ghosts += 1,
                Event::Reappeared { .. } => reappeared += 1,
                Event::Disappeared { .. } => disappeared += 1,
                Event::Reidentified { .. }
                | Event::Suspect { .. }
                | Event::Rejected { .. }
                | Event::Jumped { .. } => {}
            }
        }
        match e.wrist {
            WristSource::Rigid => wrist.rigid += 1,
            WristSource::TwoMarkerPlane => wrist.two_marker_plane += 1,
            WristSource::Genetic => wrist.genetic += 1,
            WristSource::Predicted => wrist.predicted += 1,
        }
    }
    Tally {
        counts,
        per_marker,
        ghosts,
        reappeared,
        disappeared,
        wrist,
    }
}

/// The per-marker section of the report.
fn marker_reports(set: &MarkerSet, per_marker: Vec<([usize; 3], Vec<f64>)>) -> Vec<MarkerReport> {
    set.markers
        .iter()
        .zip(per_marker)
        .map(|(m, (c, r))| MarkerReport {
            name: m.name.clone(),
            observed: c[0],
            predicted: c[1],
            missing: c[2],
            residual_mm: Stat::of(r.into_iter()),
        })
        .collect()
}

/// Identification of an unlabeled run against the file's labels: for every frame after
/// the first, each marker's point is `correct` when it came from the column of the
/// marker's name and `wrong` otherwise; a labeled sample the tracker gave no point is
/// `missed`; points of the columns that are no hand marker are `other_points`, and those
/// given to no marker `other_rejected`. `accuracy` is `correct / labeled_samples` (`NaN`
/// without labeled samples).
fn identification(
    tracked: &Tracked,
    sources: &[Vec<usize>],
    seq: &MarkerSequence,
) -> Identification {
    let hand_columns: Vec<usize> = tracked.columns.iter().flatten().copied().collect();
    let mut id = Identification {
        labeled_samples: 0,
        correct: 0,
        wrong: 0,
        missed: 0,
        other_points: 0,
        other_rejected: 0,
        accuracy: f64::NAN,
    };
    for (k, e) in tracked.estimates.iter().enumerate().skip(1) {
        let src = &sources[k];
        let frame = seq.frame(k);
        let mut taken = vec![false; src.len()];
        for (i, m) in e.markers.iter().enumerate() {
            let col = tracked.columns[i];
            let labeled = col.is_some_and(|c| frame[c].is_some());
            if labeled {
                id.labeled_samples += 1;
            }
            match m.point.filter(|&p| p < src.len()) {
                Some(p) => {
                    taken[p] = true;
                    if Some(src[p]) == col {
                        id.correct += 1;
                    } else {
                        id.wrong += 1;
                    }
                }
                None if labeled => id.missed += 1,
                None => {}
            }
        }
        for (p, &c) in src.iter().enumerate() {
            if !hand_columns.contains(&c) {
                id.other_points += 1;
                if !taken[p] {
                    id.other_rejected += 1;
                }
            }
        }
    }
    if id.labeled_samples > 0 {
        id.accuracy = id.correct as f64 / id.labeled_samples as f64;
    }
    id
}

#[cfg(test)]
mod tests {
    use super::*;
    use handpose_kinematics::Posture;
    use handpose_tracking::{IkMode, MarkerEstimate, PoseEstimate};

    /// A run of two hand markers `a`, `b` (columns 0 and 1) in a file with a third,
    /// non-hand column `ghost`; `points[k][m]` is the point marker `m` was given in frame k.
    fn run(
        frames: &[[Option<[f64; 3]>; 3]],
        sources: Vec<Vec<usize>>,
        points: &[[Option<usize>; 2]],
    ) -> (Tracked, MarkerSequence) {
        let names = ["a", "b", "ghost"].map(String::from).to_vec();
        let mut seq = MarkerSequence::new(names, 10.0).unwrap();
        for f in frames {
            seq.push_frame(f).unwrap();
        }
        let estimates = points
            .iter()
            .enumerate()
            .map(|(k, p)| PoseEstimate {
                frame: k,
                time_s: k as f64 / 10.0,
                posture: Posture::default(),
                markers: p
                    .iter()
                    .map(|&point| MarkerEstimate {
                        status: if point.is_some() {
                            MarkerStatus::Observed
                        } else {
                            MarkerStatus::Missing
                        },
                        position: None,
                        point,
                    })
                    .collect(),
                fit_error: None,
                wrist: WristSource::Rigid,
                events: Vec::new(),
            })
            .collect();
        let tracked = Tracked {
            hand: Hand::new(HandModel::average(Side::Right)).unwrap(),
            markerset: MarkerSet::builtin("lien7").unwrap(),
            rate_hz: 10.0,
            estimates,
            columns: vec![Some(0), Some(1)],
            sources: Some(sources),
            mode: IkMode::Exact,
            elapsed: std::time::Duration::ZERO,
            up_axis: None,
            offline: None,
        };
        (tracked, seq)
    }

    const P: Option<[f64; 3]> = Some([1.0, 2.0, 3.0]);

    #[test]
    fn identification_counts_correct_wrong_missed_and_rejected_points() {
        let (t, seq) = run(
            &[[P, P, None], [P, P, P], [P, None, P]],
            // Frame 1: point 0 is the ghost column's, 1 is a's, 2 is b's.
            vec![vec![0, 1], vec![2, 0, 1], vec![0, 2]],
            &[
                [Some(0), Some(1)],
                // a gets a's point (correct), b gets the ghost (wrong); b's point is left.
                [Some(1), Some(0)],
                // a is labeled but gets nothing (missed); b is not labeled; the ghost is left.
                [None, None],
            ],
        );
        let id = identification(&t, t.sources.as_ref().unwrap(), &seq);
        assert_eq!(
            (id.labeled_samples, id.correct, id.wrong, id.missed),
            (3, 1, 1, 1)
        );
        assert_eq!((id.other_points, id.other_rejected), (2, 1));
        assert_eq!(id.accuracy, 1.0 / 3.0);
    }

    #[test]
    fn frame_zero_is_not_scored_and_no_labels_give_no_accuracy() {
        let (t, seq) = run(
            &[[P, P, None], [None, None, P]],
            vec![vec![0, 1], vec![2]],
            // Frame 0 is wrong on purpose: the labeled first frame is not identification.
            &[[Some(1), Some(0)], [None, None]],
        );
        let id = identification(&t, t.sources.as_ref().unwrap(), &seq);
        assert_eq!((id.labeled_samples, id.correct, id.wrong), (0, 0, 0));
        assert_eq!((id.other_points, id.other_rejected), (1, 1));
        assert!(id.accuracy.is_nan());
    }

    #[test]
    fn a_point_index_outside_the_frame_counts_as_no_point() {
        let (t, seq) = run(
            &[[P, P, None], [P, P, None]],
            vec![vec![0, 1], vec![0, 1]],
            &[[Some(0), Some(1)], [Some(0), Some(7)]],
        );
        let id = identification(&t, t.sources.as_ref().unwrap(), &seq);
        assert_eq!(
            (id.labeled_samples, id.correct, id.wrong, id.missed),
            (2, 1, 0, 1)
        );
        assert_eq!(id.accuracy, 0.5);
    }

    #[test]
    fn the_report_of_a_labeled_run_has_no_identification() {
        let (mut t, seq) = run(&[[P, P, None]], vec![vec![0, 1]], &[[Some(0), Some(1)]]);
        t.sources = None;
        let r = report(&t, &seq);
        assert!(r.identification.is_none());
        assert!(!r.unlabeled);
        assert_eq!(r.mode, IkMode::Exact);
        let (t, seq) = run(
            &[[P, P, None], [P, P, P]],
            vec![vec![0, 1], vec![1, 0, 2]],
            &[[Some(0), Some(1)], [Some(1), Some(0)]],
        );
        let id = report(&t, &seq).identification.unwrap();
        assert_eq!((id.correct, id.other_rejected, id.accuracy), (2, 1, 1.0));
    }

    #[test]
    fn suspect_frames_merge_into_intervals_and_reidentifications_stay_single() {
        let names = vec!["a".to_string(), "b".to_string()];
        let s = |marker| Event::Suspect { marker };
        let frames: Vec<Vec<Event>> = vec![
            vec![s(0)],
            vec![s(0), Event::Reidentified { marker: 1 }],
            vec![s(1)],
            vec![],
            vec![s(0), s(7)], // an index outside the set is ignored
        ];
        let ev = report_events(frames.iter().map(Vec::as_slice), &names);
        let got: Vec<_> = ev
            .iter()
            .map(|e| (e.frame, e.end, e.kind, e.marker.as_str()))
            .collect();
        assert_eq!(
            got,
            vec![
                (0, Some(1), "suspect", "a"),
                (1, None, "reidentified", "b"),
                (2, None, "suspect", "b"),
                (4, None, "suspect", "a"),
            ]
        );
    }
}
