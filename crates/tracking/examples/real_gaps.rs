//! Gaps injected into the real recording (`../shared/data/hand_embodiment/recording.tsv`)
//! where the truth is known: identification (unlabeled, with the 8 non-hand markers as
//! distractors) and the error of the predicted hidden markers against holding the marker
//! in the frame of the three back-of-hand markers.
//!
//! `cargo run --release -p handpose-tracking --example real_gaps [seeds] [rate...]`
//! (seeds as `1-5` or `11-20`, rates as `100 10`; defaults `1-5`, both rates).
//!
//! Protocol (issue #11): the model calibrated on the full recording (default parameters,
//! seed 0); 50 gaps of 3–30 frames (at the tracked rate) on random finger markers at random
//! times; frame 0 labeled, every later frame the shuffled anonymous set of all points.

use std::path::Path;

use handpose_calibration::{CalibrationParams, calibrate};
use handpose_kinematics::glam::{DMat3, DVec3};
use handpose_kinematics::{HandModel, MarkerSet, Side};
use handpose_tracking::{PoseEstimate, Tracker, TrackerParams};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

type Frames = Vec<Vec<Option<[f64; 3]>>>;

struct Gap {
    marker: usize,
    start: usize,
    len: usize,
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seeds: Vec<u64> = match args.first() {
        Some(s) if s.contains('-') => {
            let (a, b) = s.split_once('-').unwrap_or(("1", "5"));
            (a.parse().unwrap_or(1)..=b.parse().unwrap_or(5)).collect()
        }
        Some(s) => vec![s.parse().unwrap_or(1)],
        None => (1..=5).collect(),
    };
    let rates: Vec<usize> = if args.len() > 1 {
        args[1..].iter().filter_map(|s| s.parse().ok()).collect()
    } else {
        vec![100, 10]
    };
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/data/hand_embodiment/recording.tsv");
    let seq = match handpose_io::read_markers(&path) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("cannot read {}: {e}", path.display());
            std::process::exit(1);
        }
    };
    let set0 = MarkerSet::builtin("glove13").expect("glove13");
    let cal = calibrate(
        &seq,
        &HandModel::average(Side::Right),
        &set0,
        &CalibrationParams::default().validate().unwrap(),
    )
    .expect("calibration of the recording");
    let (model, set) = (cal.model, cal.markerset);
    let n = set.markers.len();
    // Columns: the set's markers first, then the distractors.
    let mut cols: Vec<usize> = set
        .markers
        .iter()
        .map(|m| seq.marker_index(&m.name).expect("marker column"))
        .collect();
    for c in 0..seq.marker_count() {
        if !cols.contains(&c) {
            cols.push(c);
        }
    }
    let all: Frames = (0..seq.frame_count())
        .map(|k| cols.iter().map(|&c| seq.frame(k)[c]).collect())
        .collect();
    let finger: Vec<usize> = (0..n)
        .filter(|&i| {
            !matches!(
                set.markers[i].attach,
                handpose_kinematics::Attachment::Palm { .. }
            )
        })
        .collect();
    println!(
        "| rate | seed | ident % | wrong | longest wrong run | reapp. first frame | pred mean | median | p95 | hold mean | 3-10 | 11-20 | 21-30 | hold 3-10 | 11-20 | 21-30 |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for &rate in &rates {
        let step = 100 / rate;
        let frames: Frames = all.iter().step_by(step).cloned().collect();
        let mut sums = Summary::default();
        for &seed in &seeds {
            let r = run(&model, &set, &frames, &finger, rate as f64, seed);
            println!(
                "| {rate} Hz | {seed} | {:.3} | {} | {} | {}/{} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
                100.0 * r.correct as f64 / r.points as f64,
                r.points - r.correct,
                r.longest_wrong,
                r.reapp_ok,
                r.reapp,
                mean(&r.err),
                quantile(&r.err, 0.5),
                quantile(&r.err, 0.95),
                mean(&r.hold),
                mean(&r.bucket[0]),
                mean(&r.bucket[1]),
                mean(&r.bucket[2]),
                mean(&r.hold_bucket[0]),
                mean(&r.hold_bucket[1]),
                mean(&r.hold_bucket[2]),
            );
            sums.add(&r);
        }
        let r = &sums.0;
        println!(
            "{rate} Hz: tips {:.2} mm ({} samples), link markers {:.2} mm ({})",
            mean(&r.kind[0]),
            r.kind[0].len(),
            mean(&r.kind[1]),
            r.kind[1].len()
        );
        println!(
            "| {rate} Hz | all | {:.3} | {} | {} | {}/{} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
            100.0 * r.correct as f64 / r.points as f64,
            r.points - r.correct,
            r.longest_wrong,
            r.reapp_ok,
            r.reapp,
            mean(&r.err),
            quantile(&r.err, 0.5),
            quantile(&r.err, 0.95),
            mean(&r.hold),
            mean(&r.bucket[0]),
            mean(&r.bucket[1]),
            mean(&r.bucket[2]),
            mean(&r.hold_bucket[0]),
            mean(&r.hold_bucket[1]),
            mean(&r.hold_bucket[2]),
        );
    }
}

#[derive(Default)]
struct Result1 {
    points: usize,
    correct: usize,
    longest_wrong: usize,
    reapp: usize,
    reapp_ok: usize,
    err: Vec<f64>,
    hold: Vec<f64>,
    bucket: [Vec<f64>; 3],
    hold_bucket: [Vec<f64>; 3],
    /// Prediction error of tips and of link markers.
    kind: [Vec<f64>; 2],
}

#[derive(Default)]
struct Summary(Result1);

impl Summary {
    fn add(&mut self, r: &Result1) {
        let s = &mut self.0;
        s.points += r.points;
        s.correct += r.correct;
        s.longest_wrong = s.longest_wrong.max(r.longest_wrong);
        s.reapp += r.reapp;
        s.reapp_ok += r.reapp_ok;
        s.err.extend(&r.err);
        s.hold.extend(&r.hold);
        for b in 0..3 {
            s.bucket[b].extend(&r.bucket[b]);
            s.hold_bucket[b].extend(&r.hold_bucket[b]);
        }
        for b in 0..2 {
            s.kind[b].extend(&r.kind[b]);
        }
    }
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

fn quantile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[((s.len() - 1) as f64 * q).round() as usize]
}

/// The frame of the three back-of-hand markers (columns 0, 1, 2): origin and rotation.
fn hand_frame(f: &[Option<[f64; 3]>]) -> Option<(DVec3, DMat3)> {
    let a = DVec3::from_array(f[0]?);
    let b = DVec3::from_array(f[1]?);
    let c = DVec3::from_array(f[2]?);
    let x = (b - c).normalize();
    let z = x.cross(a - c).normalize();
    let y = z.cross(x);
    Some((c, DMat3::from_cols(x, y, z)))
}

fn run(
    model: &HandModel,
    set: &MarkerSet,
    frames: &Frames,
    finger: &[usize],
    rate: f64,
    seed: u64,
) -> Result1 {
    let n = set.markers.len();
    let nf = frames.len();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut gaps = Vec::new();
    while gaps.len() < 50 {
        let marker = finger[rng.random_range(0..finger.len())];
        let len = rng.random_range(3..=30usize);
        let start = rng.random_range(1..nf - len);
        gaps.push(Gap { marker, start, len });
    }
    let mut input = frames.clone();
    let mut hidden = vec![vec![false; n]; nf];
    for g in &gaps {
        for k in g.start..g.start + g.len {
            input[k][g.marker] = None;
            hidden[k][g.marker] = true;
        }
    }
    let config = TrackerParams {
        seed,
        ..TrackerParams::default()
    };
    let mut tracker = Tracker::new(model.clone(), set.clone(), config).expect("tracker");
    let mut out = Result1::default();
    let mut est: Vec<PoseEstimate> = Vec::with_capacity(nf);
    let first: Vec<Option<[f64; 3]>> = input[0][..n].to_vec();
    est.push(tracker.push_labeled(0.0, &first).expect("first frame"));
    let mut wrong_run = vec![0usize; n];
    let mut pts = Vec::new();
    let mut src = Vec::new();
    for k in 1..nf {
        pts.clear();
        src.clear();
        for (c, s) in input[k].iter().enumerate() {
            if let Some(p) = s {
                pts.push(*p);
                src.push(c);
            }
        }
        for i in (1..pts.len()).rev() {
            let j = rng.random_range(0..=i);
            pts.swap(i, j);
            src.swap(i, j);
        }
        let e = tracker
            .push_unlabeled(k as f64 / rate, &pts)
            .expect("unlabeled frame");
        // Identification: per point, the marker it was given to (none = distractor).
        let mut label = vec![None; pts.len()];
        for (i, m) in e.markers.iter().enumerate() {
            if let Some(j) = m.point {
                label[j] = Some(i);
            }
        }
        for (j, &c) in src.iter().enumerate() {
            out.points += 1;
            let truth = (c < n).then_some(c);
            if label[j] == truth {
                out.correct += 1;
            }
        }
        for i in 0..n {
            let truth_here = input[k][i].is_some();
            let got = e.markers[i].point.map(|j| src[j]);
            let wrong = got.is_some_and(|c| c != i);
            if std::env::var_os("REAL_GAPS_VERBOSE").is_some()
                && (wrong || (truth_here && got != Some(i)))
            {
                eprintln!(
                    "seed {seed} frame {k} marker {} got {:?} truth_here {truth_here} hidden_prev {} e {:?}",
                    set.markers[i].name,
                    got,
                    input[k - 1][i].is_none(),
                    e.fit_error
                );
            }
            wrong_run[i] = if wrong { wrong_run[i] + 1 } else { 0 };
            out.longest_wrong = out.longest_wrong.max(wrong_run[i]);
            if truth_here && input[k - 1][i].is_none() {
                out.reapp += 1;
                if got == Some(i) {
                    out.reapp_ok += 1;
                }
            }
        }
        est.push(e);
    }
    // Prediction error in the injected gaps (overlapping gaps merged), and the hand-frame
    // hold from the last frame the marker was seen.
    for i in 0..n {
        let mut k = 1;
        while k < nf {
            if !hidden[k][i] {
                k += 1;
                continue;
            }
            let start = k;
            while k < nf && hidden[k][i] {
                k += 1;
            }
            let len = k - start;
            let before = start - 1;
            let hold = input[before][i].and_then(|p| {
                hand_frame(&frames[before]).map(|(o, r)| r.transpose() * (DVec3::from_array(p) - o))
            });
            let b = match len {
                0..=10 => 0,
                11..=20 => 1,
                _ => 2,
            };
            for f in start..k {
                let Some(truth) = frames[f][i] else { continue };
                let truth = DVec3::from_array(truth);
                if let Some(p) = est[f].markers[i].position {
                    let d = (DVec3::from_array(p) - truth).length();
                    out.err.push(d);
                    out.bucket[b].push(d);
                    if std::env::var_os("REAL_GAPS_ERRORS").is_some() && d > 5.0 {
                        let others: Vec<&str> = (3..n)
                            .filter(|&m| input[f][m].is_none())
                            .map(|m| set.markers[m].name.as_str())
                            .collect();
                        eprintln!(
                            "err {d:.1} seed {seed} frame {f} {} gap {start}+{len} hidden {others:?}",
                            set.markers[i].name
                        );
                    }
                    let tip = matches!(
                        set.markers[i].attach,
                        handpose_kinematics::Attachment::Tip(_)
                    );
                    out.kind[usize::from(!tip)].push(d);
                }
                if let (Some(h), Some((o, r))) = (hold, hand_frame(&frames[f])) {
                    let d = (o + r * h - truth).length();
                    out.hold.push(d);
                    out.hold_bucket[b].push(d);
                }
            }
        }
    }
    out
}
