//! Calibrates the real glove recording on disjoint windows and prints every digit's segment
//! lengths per window and their spread `(max − min) / mean` (issue #10, item 1).
//!
//! ```text
//! cargo run --release -p handpose-calibration --example windows [-- PATH [WINDOW_FRAMES]]
//! ```
//!
//! Without `PATH`: `../shared/data/hand_embodiment/recording.tsv` in windows of 1500 frames
//! (`0..1500`, `1500..3000`, `3000..4500`, `4500..6000`), else the vendored excerpt in two
//! halves.
//!
//! Then the whole file is tracked (labeled, link markers fitted) with each window's model,
//! and per digit the mean of each driven angle (abduction, base and middle flexion) over
//! the frames is compared between the models: its spread `max − min` in degrees says how
//! far one calibration's zero posture is from another's on the same subject and glove.

use std::path::PathBuf;
use std::time::Instant;

use handpose_calibration::{CalibrationParams, calibrate};
use handpose_kinematics::glam::DVec3;
use handpose_kinematics::{Digit, DigitAngles, DigitChain, HandModel, MarkerSet};
use handpose_tracking::{TrackerParams, track_labeled};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let full = root.join("../../../shared/data/hand_embodiment/recording.tsv");
    let (path, default_window) = match std::env::args().nth(1) {
        Some(p) => (PathBuf::from(p), 1500),
        None if full.exists() => (full, 1500),
        None => (
            root.join("../../fixtures/hand_embodiment/recording_excerpt.tsv"),
            400,
        ),
    };
    let window: usize = match std::env::args().nth(2) {
        Some(w) => w.parse()?,
        None => default_window,
    };
    let seq = handpose_io::read_markers(&path)?;
    let set = MarkerSet::builtin("glove13")?;
    let start = HandModel::average_right();
    let mut rows: Vec<[(f64, f64); 5]> = Vec::new();
    let mut means: Vec<[[f64; 3]; 5]> = Vec::new();
    println!("# Windows of {window} frames of `{}`\n", path.display());
    println!("| window | thumb | index | middle | ring | little | hand length | time |");
    println!("|---|---|---|---|---|---|---|---|");
    let mut a = 0;
    while a + window <= seq.frame_count() {
        let part = seq.slice(a..a + window)?;
        let t0 = Instant::now();
        let cal = calibrate(
            &part,
            &start,
            &set,
            &CalibrationParams::default().validate()?,
        )?;
        let secs = t0.elapsed().as_secs_f64();
        let mut row = [(0.0, 0.0); 5];
        let mut cells = Vec::new();
        for d in Digit::ALL {
            let c = cal.digits.get(d);
            row[d.index()] = c.segment_lengths_mm;
            cells.push(format!(
                "{:.1} / {:.1} {}",
                c.segment_lengths_mm.0,
                c.segment_lengths_mm.1,
                if c.verdict.is_determined() { "" } else { "(u)" }
            ));
        }
        println!(
            "| {a}..{} | {} | {:.0} mm | {secs:.2} s |",
            a + window,
            cells.join(" | "),
            hand_length(&cal.model)?
        );
        if std::env::var_os("WINDOWS_GEOMETRY").is_some()
            && let Some(p) = &cal.palm
        {
            for c in &p.centres {
                println!(
                    "|  | {} circle radius {:.1} rms {:.2} arc {:.0}° |",
                    c.digit.name(),
                    c.radius_mm,
                    c.rms_mm,
                    c.arc_deg
                );
            }
            println!("|  | hand scale {:.3} |", p.hand_scale);
            println!(
                "|  | average MCP layout on the fitted centres: rms {:.2} mm |",
                p.placement_rms_mm
            );
            // Each finger's fitted MCP centre against the average layout (at the hand's
            // scale, in the placed palm frame): the residual's component along the finger's
            // flexion axis (lateral, which the flexion of a marker in that plane does not
            // observe) and in the flexion plane; and the centre in a frame of the three
            // back-of-hand markers alone (the same on every window).
            let avg = HandModel::average_right();
            let dorsum = dorsum_frame(&p.palm_positions_mm);
            if let Some(f) = &dorsum {
                let w = f(DVec3::ZERO);
                println!(
                    "|  | wrist (palm-frame origin) in the back-of-hand frame ({:.1}, {:.1}, {:.1}) |",
                    w.x, w.y, w.z
                );
            }
            for g in p.geometry.iter().filter(|g| !g.digit.is_thumb()) {
                let b = avg.digits.get(g.digit).base_mm;
                let r = g.base_mm - DVec3::new(b.0, b.1, b.2) * p.hand_scale;
                let axis = g.dorsal_normal.cross(g.rest_direction).normalize();
                let lateral = r.dot(axis);
                let q = dorsum.as_ref().map(|f| f(g.base_mm));
                println!(
                    "|  | {} MCP − layout: along the flexion axis {lateral:+.1} mm, in the plane {:.1} mm; in the back-of-hand frame {} |",
                    g.digit.name(),
                    (r - axis * lateral).length(),
                    q.map_or("-".into(), |q| format!(
                        "({:.1}, {:.1}, {:.1})",
                        q.x, q.y, q.z
                    ))
                );
            }
            for g in &p.geometry {
                if let Some(z) = &g.zero {
                    println!(
                        "|  | {} zero: {} ({}) |",
                        g.digit.name(),
                        if z.anatomical {
                            "anatomical"
                        } else {
                            "open hand"
                        },
                        z.reason
                    );
                }
                println!(
                    "|  | {} phalanges ±{:.1} % {} |",
                    g.digit.name(),
                    200.0 * g.phalanx_rel_se,
                    if g.phalanges_from_prior.is_some() {
                        "from prior"
                    } else {
                        "determined"
                    }
                );
                println!(
                    "|  | {} base ({:.1}, {:.1}, {:.1}) links {:.1} {:.1} {:.1} tip {:.1},{:.1} link marker {:.1},{:.1} fit tip/link {:.2}/{:.2} |",
                    g.digit.name(),
                    g.base_mm.x,
                    g.base_mm.y,
                    g.base_mm.z,
                    g.links_mm[0],
                    g.links_mm[1],
                    g.links_mm[2],
                    g.tip_offset_mm.0,
                    g.tip_offset_mm.1,
                    g.link_marker_offset_mm.0,
                    g.link_marker_offset_mm.1,
                    g.tip_mean_mm,
                    g.link_mean_mm
                );
            }
        }
        rows.push(row);
        means.push(mean_angles(&cal.model, &cal.markerset, &seq)?);
        a += window;
    }
    let spread = |v: &[f64]| {
        let (lo, hi) = v
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| {
                (l.min(x), h.max(x))
            });
        100.0 * (hi - lo) / (v.iter().sum::<f64>() / v.len() as f64)
    };
    println!("\n| segment | thumb | index | middle | ring | little |\n|---|---|---|---|---|---|");
    for (s, name) in [(0, "1 (base → MP)"), (1, "2 (phalanges)")] {
        let cells: Vec<String> = Digit::ALL
            .iter()
            .map(|d| {
                let v: Vec<f64> = rows
                    .iter()
                    .map(|r| {
                        if s == 0 {
                            r[d.index()].0
                        } else {
                            r[d.index()].1
                        }
                    })
                    .collect();
                format!("{:.1} %", spread(&v))
            })
            .collect();
        println!("| {name} | {} |", cells.join(" | "));
    }
    println!(
        "\nMean angle over the whole file tracked with each window's model, spread max − min (°):\n"
    );
    println!("| angle | thumb | index | middle | ring | little |\n|---|---|---|---|---|---|");
    for (j, name) in ["abduction", "base flexion", "middle flexion"]
        .iter()
        .enumerate()
    {
        let cells: Vec<String> = (0..5)
            .map(|i| {
                let (lo, hi) = means
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), m| {
                        (l.min(m[i][j]), h.max(m[i][j]))
                    });
                format!("{:.1}", hi - lo)
            })
            .collect();
        println!("| {name} | {} |", cells.join(" | "));
    }
    Ok(())
}

/// Per digit, the mean over the frames of its abduction, base and middle flexion (degrees),
/// the whole of `seq` tracked labeled (link markers fitted) with `model` and `set`.
fn mean_angles(
    model: &HandModel,
    set: &MarkerSet,
    seq: &handpose_markers::MarkerSequence,
) -> Result<[[f64; 3]; 5], Box<dyn std::error::Error>> {
    let config = TrackerParams {
        fit_link_markers: true,
        ..TrackerParams::default()
    };
    let est = track_labeled(model, set, seq, &config)?;
    let mut out = [[0.0; 3]; 5];
    for d in Digit::ALL {
        for e in &est {
            let a = e.posture.digit(d);
            let o = &mut out[d.index()];
            o[0] += a.abd.to_degrees();
            o[1] += a.flex[0].to_degrees();
            o[2] += a.flex[1].to_degrees();
        }
        for v in &mut out[d.index()] {
            *v /= est.len().max(1) as f64;
        }
    }
    Ok(out)
}

/// Wrist (palm-frame origin) to the middle fingertip at the zero posture, mm.
fn hand_length(model: &HandModel) -> Result<f64, Box<dyn std::error::Error>> {
    let (s1, s2) = model.scale(Digit::Middle);
    let chain = DigitChain::new(Digit::Middle, model.digits.get(Digit::Middle), s1, s2)?;
    Ok(chain.joint_positions(&DigitAngles::default())[3].length())
}

/// A frame of the three back-of-hand markers (by name, sorted): origin their centroid, x
/// from the first to the second, z their plane's normal. `None` without three.
fn dorsum_frame(palm: &[(String, DVec3)]) -> Option<impl Fn(DVec3) -> DVec3> {
    let mut p: Vec<&(String, DVec3)> = palm.iter().collect();
    p.sort_by(|a, b| a.0.cmp(&b.0));
    if p.len() < 3 {
        return None;
    }
    let c = (p[0].1 + p[1].1 + p[2].1) / 3.0;
    let x = (p[1].1 - p[0].1).normalize();
    let z = x.cross(p[2].1 - p[0].1).normalize();
    let y = z.cross(x);
    Some(move |q: DVec3| {
        let v = q - c;
        DVec3::new(v.dot(x), v.dot(y), v.dot(z))
    })
}
