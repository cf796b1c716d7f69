//! Calibration under faults (issue #14, item 3): data that cannot determine a hand give a
//! clear error or a digit "from prior" / undetermined with the reason — never a confident
//! wrong model. On the real excerpt (`fixtures/hand_embodiment/recording_excerpt.tsv`):
//!
//! * static data (one frame of the excerpt held for 4 s),
//! * a single frame,
//! * a digit that never moves (its markers held fixed in the palm frame while the rest of
//!   the hand moves as recorded).

use std::path::Path;

use handpose_calibration::{Calibration, CalibrationError, CalibrationParams, calibrate};
use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{Digit, HandModel, MarkerSet, Side, fit_rigid};
use handpose_markers::MarkerSequence;

fn excerpt() -> MarkerSequence {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fixtures/hand_embodiment/recording_excerpt.tsv");
    handpose_io::read_markers(&p).unwrap()
}

fn run(seq: &MarkerSequence) -> Result<Calibration, CalibrationError> {
    calibrate(
        seq,
        &HandModel::average(Side::Right),
        &MarkerSet::builtin("glove13").unwrap(),
        &CalibrationParams::default().validate().unwrap(),
    )
}

/// `frame` of `seq` repeated `n` times, each coordinate jittered by up to ±0.5 mm (a
/// deterministic sequence: camera noise on a hand held still).
fn held(seq: &MarkerSequence, frame: usize, n: usize) -> MarkerSequence {
    let mut s = 0x2545_F491_4F6C_DD1Du64;
    let mut jitter = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let samples = (0..n)
        .flat_map(|_| seq.frame(frame).to_vec())
        .map(|p| p.map(|p| p.map(|v| v + jitter())))
        .collect();
    MarkerSequence::from_samples(seq.names().to_vec(), seq.rate_hz(), samples).unwrap()
}

/// Whether anything of the digit is claimed from the data.
fn confident(cal: &Calibration, d: Digit) -> bool {
    let c = cal.digits.get(d);
    c.verdict.is_determined() && c.segments.iter().any(|s| s.determined)
}

fn describe(cal: &Calibration, d: Digit) -> String {
    let c = cal.digits.get(d);
    format!(
        "{}: {:?}, segments {} / {}",
        d.name(),
        c.verdict,
        c.segments[0].describe(),
        c.segments[1].describe()
    )
}

/// No digit of a calibration from data without motion is determined: each says why.
fn nothing_claimed(r: Result<Calibration, CalibrationError>, what: &str) {
    match r {
        Err(e) => {
            let text = e.to_string();
            assert_eq!(text.lines().count(), 1, "{what}: one line: {text}");
            eprintln!("{what}: error: {text}");
        }
        Ok(cal) => {
            for d in Digit::ALL {
                eprintln!("{what}: {}", describe(&cal, d));
                assert!(!confident(&cal, d), "{what}: {}", describe(&cal, d));
                let c = cal.digits.get(d);
                if let handpose_calibration::Verdict::Undetermined(reason) = &c.verdict {
                    assert!(!reason.to_string().is_empty());
                    // The model keeps the start scales for it.
                    assert_eq!(
                        cal.model.scale(d),
                        HandModel::average(Side::Right).scale(d),
                        "{what}: {}",
                        d.name()
                    );
                }
            }
        }
    }
}

#[test]
fn static_data_determines_nothing() {
    let seq = excerpt();
    // An open hand (frame 0) and the most flexed frame of the excerpt, each held 4 s.
    for frame in [0, 300] {
        nothing_claimed(
            run(&held(&seq, frame, 400)),
            &format!("frame {frame} held 4 s"),
        );
    }
}

#[test]
fn one_frame_determines_nothing() {
    let seq = excerpt();
    nothing_claimed(run(&held(&seq, 0, 1)), "one frame");
}

/// The index finger's markers held where they are in frame 0's palm frame: the index is
/// not determined (its verdict or segments say why), while the digits that move keep
/// their verdicts.
#[test]
fn a_digit_that_never_moves_is_not_determined() {
    let seq = excerpt();
    let col = |n: &str| seq.marker_index(n).unwrap();
    let palm = [col("hand_top"), col("hand_left"), col("hand_right")];
    let frozen = [col("index_tip"), col("index_middle")];
    let at = |k: usize, c: usize| seq.sample(k, c).map(DVec3::from_array);
    let p0: Vec<DVec3> = palm.iter().map(|&c| at(0, c).unwrap()).collect();
    let mut samples = Vec::new();
    for k in 0..seq.frame_count() {
        let mut row = seq.frame(k).to_vec();
        let pk: Option<Vec<DVec3>> = palm.iter().map(|&c| at(k, c)).collect();
        for &c in &frozen {
            row[c] = pk.as_ref().and_then(|pk| {
                let fit = fit_rigid(&p0, pk, None).ok()?;
                let m = at(0, c)?;
                Some((fit.pose.rotation * m + fit.pose.translation).to_array())
            });
        }
        samples.extend(row);
    }
    let frozen_seq =
        MarkerSequence::from_samples(seq.names().to_vec(), seq.rate_hz(), samples).unwrap();
    let moving = run(&seq).unwrap();
    let cal = run(&frozen_seq).unwrap();
    for d in Digit::ALL {
        eprintln!("as recorded: {}", describe(&moving, d));
        eprintln!("index held:  {}", describe(&cal, d));
    }
    assert!(
        confident(&moving, Digit::Index),
        "{}",
        describe(&moving, Digit::Index)
    );
    assert!(
        !confident(&cal, Digit::Index),
        "{}",
        describe(&cal, Digit::Index)
    );
    assert_eq!(
        cal.model.scale(Digit::Index),
        HandModel::average(Side::Right).scale(Digit::Index),
        "the held index keeps the start model's scales"
    );
    for d in [Digit::Middle, Digit::Ring, Digit::Little] {
        assert_eq!(
            confident(&cal, d),
            confident(&moving, d),
            "{}",
            describe(&cal, d)
        );
    }
}
