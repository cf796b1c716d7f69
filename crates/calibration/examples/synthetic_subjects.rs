//! Calibration accuracy on synthetic subjects drawn like real people
//! (`handpose_synth::realistic_scales`: hand size sd 8 %, each digit sd 3 % around it, its
//! `s1/s2` ratio sd 5 %), grasping at 100 Hz for 10 s with 0.3 mm noise, no occlusion (issue
//! #10, item 3). Prints per marker set and digit the mean and max over the subjects of the
//! paper's `E(i)` and of the relative error of segment 2 (the phalanges), and the digit joint
//! angles' mean absolute error (abduction, base and middle flexion, over the frames) when
//! the recording is tracked (labeled, link markers fitted) with the calibrated model and
//! with the true model.
//!
//! ```text
//! cargo run --release -p handpose-calibration --example synthetic_subjects [-- FIRST_SEED COUNT]
//! ```
//!
//! Seeds 0..10 are the ones the defaults were tuned on; report on others (e.g. `-- 100 10`).
//! `SYNTH_SETS=glove13` limits the marker sets; `ANGLE_DEBUG=1` prints each digit's signed
//! mean angle errors, `ZERO_DEBUG=1` each finger's abduction zero, `FRAME_DEBUG=1` each
//! digit's calibrated frame against the truth's ([`frame_errors`]), `E_DEBUG=1` each
//! subject's `E(i)`, its floor ([`ratio_floor`]) and segment errors, `RANGE_DEBUG=1` the
//! joint limits the calibration widened to the subject's range of motion.

use handpose_calibration::{CalibrationParams, calibrate, segment_length_error};
use handpose_kinematics::{Digit, HandModel, MarkerSet};
use handpose_synth::{Motion, SynthParams, Synthetic, generate, realistic_scales, subject};
use handpose_tracking::{TrackerParams, track_labeled};

/// Per digit, the mean absolute error (degrees) of its three driven angles over the frames,
/// tracked with `model` and `set`.
fn angle_errors(
    model: &HandModel,
    set: &MarkerSet,
    rec: &Synthetic,
) -> Result<[f64; 5], Box<dyn std::error::Error>> {
    let config = TrackerParams {
        fit_link_markers: true,
        ..TrackerParams::default()
    };
    let est = track_labeled(model, set, &rec.labeled, &config)?;
    let mut out = [0.0; 5];
    for d in Digit::ALL {
        let mut sum = 0.0;
        for (e, t) in est.iter().zip(&rec.truth) {
            let (a, b) = (e.posture.digit(d), t.digit(d));
            sum += (a.abd - b.abd).abs()
                + (a.flex[0] - b.flex[0]).abs()
                + (a.flex[1] - b.flex[1]).abs();
        }
        out[d.index()] = (sum / (3.0 * est.len() as f64)).to_degrees();
        if std::env::var_os("ANGLE_DEBUG").is_some() {
            let m = est.len() as f64;
            let signed = |j: usize| {
                est.iter()
                    .zip(&rec.truth)
                    .map(|(e, t)| {
                        let (a, b) = (e.posture.digit(d), t.digit(d));
                        [a.abd - b.abd, a.flex[0] - b.flex[0], a.flex[1] - b.flex[1]][j]
                    })
                    .sum::<f64>()
                    .to_degrees()
                    / m
            };
            eprintln!(
                "{d:?} signed mean error abd {:.2} base {:.2} mid {:.2}",
                signed(0),
                signed(1),
                signed(2)
            );
        }
    }
    Ok(out)
}

/// `FRAME_DEBUG=1`: each digit's calibrated frame against the truth's, both in the true
/// palm frame (the calibrated palm frame mapped onto it by the palm markers, which both
/// models hold): the rest direction's elevation (dorsal positive; a base-flexion zero
/// error of the opposite sign) and abduction (toward the thumb positive), the dorsal
/// normal's roll about the rest direction, degrees, and the base's error along the rest
/// direction, sideways and dorsal, mm.
fn frame_errors(
    seed: u64,
    cal: &HandModel,
    cal_set: &MarkerSet,
    truth: &HandModel,
    set: &MarkerSet,
) {
    use handpose_kinematics::glam::DVec3;
    use handpose_kinematics::{Attachment, fit_rigid};
    let palm = |ms: &MarkerSet| -> Vec<DVec3> {
        ms.markers
            .iter()
            .filter_map(|m| match m.attach {
                Attachment::Palm { position_mm: p } => Some(DVec3::new(p.0, p.1, p.2)),
                _ => None,
            })
            .collect()
    };
    let Ok(t) = fit_rigid(&palm(cal_set), &palm(set), None) else {
        return;
    };
    let v = |x: (f64, f64, f64)| DVec3::new(x.0, x.1, x.2).normalize();
    for d in Digit::ALL {
        let (gc, gt) = (cal.digits.get(d), truth.digits.get(d));
        let (uc, nc) = (
            t.pose.rotation * v(gc.rest_direction),
            t.pose.rotation * v(gc.dorsal_normal),
        );
        let (ut, nt) = (v(gt.rest_direction), v(gt.dorsal_normal));
        let wt = nt.cross(ut);
        let b = |g: &handpose_kinematics::DigitGeometry, s: f64| {
            DVec3::new(g.base_mm.0, g.base_mm.1, g.base_mm.2) * s
        };
        let db = t.pose.to_world(b(gc, cal.scale(d).0)) - b(gt, truth.scale(d).0);
        eprintln!(
            "seed {seed} {d:?} frame: elevation {:+.2} abduction {:+.2} roll {:+.2}°; base along {:+.2} side {:+.2} dorsal {:+.2} mm",
            uc.dot(nt).asin().to_degrees(),
            uc.dot(wt).asin().to_degrees(),
            nc.dot(wt).asin().to_degrees(),
            db.dot(ut),
            db.dot(wt),
            db.dot(nt)
        );
    }
}

/// The `E(i)` a calibration leaves that measures digit `d`'s whole reach exactly but
/// splits it between the two segments by the prior's ratio (the average hand's): both
/// segments at the one scale `s` with `s (L1 + L2) = s1 L1 + s2 L2` (`L` the average's
/// segment lengths). What a marker set that does not see the split can reach at best:
/// about half the subject's `s1/s2` deviation from the average's.
fn ratio_floor(average: &HandModel, truth: &HandModel, d: Digit) -> f64 {
    let (l1, l2) = average.segment_lengths_mm(d);
    let (s1, s2) = truth.scale(d);
    let s = (s1 * l1 + s2 * l2) / (l1 + l2);
    0.5 * ((s - s1).abs() / s1 + (s - s2).abs() / s2)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let first: u64 = std::env::args().nth(1).map_or(Ok(0), |s| s.parse())?;
    let count: u64 = std::env::args().nth(2).map_or(Ok(10), |s| s.parse())?;
    let average = HandModel::average_right();
    println!(
        "Seeds {first}..{}; mean / max over the subjects.\n",
        first + count
    );
    println!(
        "| set | measure | thumb | index | middle | ring | little |\n|---|---|---|---|---|---|---|"
    );
    // SYNTH_SETS=glove13,lien7 limits the marker sets (all three by default).
    let sets = std::env::var("SYNTH_SETS").unwrap_or_else(|_| "glove13,lien7,dorsum3-tips".into());
    for set_name in sets.split(',') {
        let set = MarkerSet::builtin(set_name)?;
        let mut e = [(0.0f64, 0.0f64); 5];
        let mut e2 = [(0.0f64, 0.0f64); 5];
        let mut floor = [(0.0f64, 0.0f64); 5];
        let mut ang_cal = [(0.0f64, 0.0f64); 5];
        let mut ang_true = [(0.0f64, 0.0f64); 5];
        for seed in first..first + count {
            let truth = subject(&average, &realistic_scales(seed))?;
            let rec = generate(
                &truth,
                &set,
                &SynthParams {
                    seed,
                    frames: 1000,
                    rate_hz: 100.0,
                    motion: Motion::Grasp,
                    noise_mm: 0.3,
                    ..SynthParams::default()
                },
            )?;
            let cal = calibrate(
                &rec.labeled,
                &average,
                &set,
                &CalibrationParams::default().validate()?,
            )?;
            if std::env::var_os("ZERO_DEBUG").is_some()
                && let Some(p) = &cal.palm
            {
                for g in &p.geometry {
                    if let Some(z) = &g.zero {
                        eprintln!(
                            "seed {seed} {}: anatomical {} ({})",
                            g.digit.name(),
                            z.anatomical,
                            z.reason
                        );
                    }
                }
            }
            if std::env::var_os("RANGE_DEBUG").is_some() {
                for d in Digit::ALL {
                    for line in cal.digits.get(d).range.iter().flat_map(|r| r.describe()) {
                        eprintln!("seed {seed} {}: {line}", set.name);
                    }
                }
            }
            if std::env::var_os("FRAME_DEBUG").is_some() {
                frame_errors(seed, &cal.model, &cal.markerset, &truth, &set);
            }
            let with_cal = angle_errors(&cal.model, &cal.markerset, &rec)?;
            let with_true = angle_errors(&truth, &set, &rec)?;
            for i in 0..5 {
                ang_cal[i] = (
                    ang_cal[i].0 + with_cal[i] / count as f64,
                    ang_cal[i].1.max(with_cal[i]),
                );
                ang_true[i] = (
                    ang_true[i].0 + with_true[i] / count as f64,
                    ang_true[i].1.max(with_true[i]),
                );
            }
            for d in Digit::ALL {
                let err = segment_length_error(&cal.model, &truth, d);
                let (a, b) = (
                    cal.model.segment_lengths_mm(d).1,
                    truth.segment_lengths_mm(d).1,
                );
                let err2 = (a - b).abs() / b;
                let i = d.index();
                e[i] = (e[i].0 + err / count as f64, e[i].1.max(err));
                e2[i] = (e2[i].0 + err2 / count as f64, e2[i].1.max(err2));
                let f = ratio_floor(&average, &truth, d);
                if std::env::var_os("E_DEBUG").is_some() {
                    let (c1, c2) = cal.model.segment_lengths_mm(d);
                    let (t1, t2) = truth.segment_lengths_mm(d);
                    eprintln!(
                        "{set_name} seed {seed} {d:?} E {err:.4} floor {f:.4} seg1 {:+.2}% seg2 {:+.2}% scales cal {:?} true {:?}",
                        100.0 * (c1 / t1 - 1.0),
                        100.0 * (c2 / t2 - 1.0),
                        cal.model.scale(d),
                        truth.scale(d)
                    );
                }
                floor[i] = (floor[i].0 + f / count as f64, floor[i].1.max(f));
            }
        }
        // The floor only where the set does not see the split (no phalanx marker).
        let sees_split = set
            .markers
            .iter()
            .any(|m| matches!(m.attach, handpose_kinematics::Attachment::Link { .. }));
        for (name, v) in [
            ("E(i)", Some(e)),
            ("segment 2", Some(e2)),
            (
                "E(i) of the ratio prior alone",
                (!sees_split).then_some(floor),
            ),
        ]
        .into_iter()
        .filter_map(|(n, v)| Some((n, v?)))
        {
            let cells: Vec<String> = v.iter().map(|(m, x)| format!("{m:.4} / {x:.4}")).collect();
            println!("| {set_name} | {name} | {} |", cells.join(" | "));
        }
        for (name, v) in [
            ("angles °, calibrated", ang_cal),
            ("angles °, true model", ang_true),
        ] {
            let cells: Vec<String> = v.iter().map(|(m, x)| format!("{m:.2} / {x:.2}")).collect();
            println!("| {set_name} | {name} | {} |", cells.join(" | "));
        }
    }
    Ok(())
}
