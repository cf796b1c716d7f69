//! Diagnostic (issue #10): the base joints' slides a glove13 file's calibration fits, on the
//! whole file or on frames `FROM..TO` ([`handpose_calibration::SlideFit`]: `v` written,
//! the pooled estimate, its error over blocks in time, the verdict) and the joint limits it
//! widens to the subject's range of motion ([`handpose_calibration::RangeFit`]).
//!
//! ```text
//! cargo run --release -p handpose-calibration --example slide_fit -- PATH [FROM TO]
//! ```
use handpose_calibration::{CalibrationParams, calibrate};
use handpose_kinematics::{Digit, HandModel, MarkerSet};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() != 2 && a.len() != 4 {
        return Err("usage: slide_fit PATH [FROM TO]".into());
    }
    let mut seq = handpose_io::read_markers(std::path::Path::new(&a[1]))?;
    if a.len() == 4 {
        seq = seq.slice(a[2].parse()?..a[3].parse()?)?;
    }
    let cal = calibrate(
        &seq,
        &HandModel::average_right(),
        &MarkerSet::builtin("glove13")?,
        &CalibrationParams::default().validate()?,
    )?;
    for d in Digit::ALL {
        if let Some(r) = &cal.digits.get(d).range {
            println!(
                "{:<6} range: {} frames, usual rms {:.2} mm",
                d.name(),
                r.frames,
                r.usual_rms_mm
            );
            for line in r.describe() {
                println!("       {line}");
            }
        }
        let Some(s) = &cal.digits.get(d).slide else {
            println!("{:<6} not fitted", d.name());
            continue;
        };
        let (e, se) = (s.estimate_mm, s.se_mm);
        println!(
            "{:<6} {}  [estimate ({:.1}, {:.1}, {:.1}) se ({:.1}, {:.1}, {:.1})]",
            d.name(),
            s.describe(),
            e.0,
            e.1,
            e.2,
            se.0,
            se.1,
            se.2
        );
    }
    Ok(())
}
