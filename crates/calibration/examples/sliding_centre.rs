//! Diagnostic (issue #10): does a finger's base joint centre that moves with its flexion
//! explain the fists a rigid palm cannot fit? Calibrates a glove13 file, tracks it labeled
//! (as `tests/real_angles.rs`), and refits the digit's angles (abduction, base and middle
//! flexion, the last joint coupled; no limits) to its tip and link markers in every
//! `STRIDE`th frame with both seen, twice: with the chain rigid in the palm frame, and with
//! the whole chain moved by `v · (1 − cos θ)` (θ the frame's base flexion; `v` one vector
//! in the palm frame for all the frames, fitted with the angles). The move is the one a
//! metacarpal head sliding under the back-of-hand markers (4th/5th CMC flexion, or the
//! dorsal skin carrying the palm markers as the fist closes) would make.
//!
//! Prints `v` fitted on the whole file and on each quarter (along the rest direction, the
//! flexion axis and the dorsal normal, mm: does the file determine it?), and per 15° bin of
//! the rigid fit's base flexion: frames, rms residual rigid and moved (the moved one with
//! `v` of the *other* quarters, so it is not fitted on the frames it is scored on), and the
//! share of frames whose base flexion exceeds the model's 90° limit in each fit.
//!
//! ```text
//! cargo run --release -p handpose-calibration --example sliding_centre -- PATH DIGIT [STRIDE]
//! ```
use handpose_kinematics::DigitAngles;
use handpose_kinematics::glam::DVec3;

mod search;
mod tracked;

use search::compass;

/// One frame: its index, the tip and link markers in the palm frame, the other digits'
/// tracked angles, the tracked (abduction, base, middle flexion).
struct Frame {
    k: usize,
    tip: DVec3,
    link: DVec3,
    digits: [DigitAngles; 5],
    start: [f64; 3],
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().collect();
    if !(3..=4).contains(&a.len()) {
        return Err("usage: sliding_centre PATH DIGIT [STRIDE]".into());
    }
    let stride: usize = a.get(3).map_or(Ok(10), |v| v.parse())?;
    let t = tracked::tracked(&a[1], &a[2])?;
    let (seq, ms, hand, est, d) = (&t.seq, &t.cal.markerset, &t.hand, &t.est, t.digit);
    let chain = hand.chain(d).clone();
    let [u0, w0, n0] = chain.frame();
    let frames: Vec<Frame> = est
        .iter()
        .enumerate()
        .step_by(stride.max(1))
        .filter_map(|(k, e)| {
            let obs = |i: usize| {
                let c = seq.marker_index(&ms.markers[i].name)?;
                seq.sample(k, c)
                    .map(|p| hand.world_to_palm(&e.posture.wrist, DVec3::from(p)))
            };
            let g = e.posture.digit(d);
            Some(Frame {
                k,
                tip: obs(t.tip)?,
                link: obs(t.link)?,
                digits: e.posture.digits,
                start: [g.abd, g.flex[0], g.flex[1]],
            })
        })
        .collect();
    // The digit's two markers at angles `x`, the chain moved by `v (1 − cos x[1])`.
    let markers = |x: &[f64; 3], v: DVec3, digits: &[DigitAngles; 5]| {
        let mut digits = *digits;
        digits[d.index()] = DigitAngles::coupled(x[0], x[1], x[2], chain.coupling());
        let shift = v * (1.0 - x[1].cos());
        (
            chain.tip_marker(&digits[d.index()]) + shift,
            hand.marker_in_palm(&digits, &ms.markers[t.link]) + shift,
        )
    };
    // One frame refitted with the move `v`: its angles and squared residual (mm², both markers).
    let refit = |f: &Frame, v: DVec3| {
        let sq = |x: &[f64; 3]| {
            let (mt, ml) = markers(x, v, &f.digits);
            (mt - f.tip).length_squared() + (ml - f.link).length_squared()
        };
        let mut x = f.start;
        compass(&mut x, 3, 0.05, 1e-5, sq);
        (x, sq(&x))
    };
    let total = |fs: &[&Frame], v: DVec3| fs.iter().map(|f| refit(f, v).1).sum::<f64>();
    // `v` fitted to `fs`, in the palm frame.
    let fit_v = |fs: &[&Frame]| {
        let mut c = [0.0; 3];
        compass(&mut c, 3, 4.0, 0.1, |c| {
            total(fs, u0 * c[0] + w0 * c[1] + n0 * c[2])
        });
        u0 * c[0] + w0 * c[1] + n0 * c[2]
    };
    let n = est.len();
    let quarter = |f: &Frame| (4 * f.k / n.max(1)).min(3);
    let all: Vec<&Frame> = frames.iter().collect();
    let show = |v: DVec3| format!("{:6.1} {:6.1} {:6.1}", v.dot(u0), v.dot(w0), v.dot(n0));
    println!(
        "{} frames of {} with tip and link seen (stride {stride})",
        frames.len(),
        d.name()
    );
    println!("v (mm; along, flexion axis, dorsal):");
    println!("  whole file  {}", show(fit_v(&all)));
    let mut held_out = [DVec3::ZERO; 4];
    for (q, h) in held_out.iter_mut().enumerate() {
        let own: Vec<&Frame> = frames.iter().filter(|f| quarter(f) == q).collect();
        let others: Vec<&Frame> = frames.iter().filter(|f| quarter(f) != q).collect();
        println!("  quarter {q}   {}", show(fit_v(&own)));
        *h = fit_v(&others);
    }
    // Per 15° bin of the rigid base flexion: frames, sum rigid, sum moved, > 90° rigid, moved.
    let mut bins = [(0usize, 0.0, 0.0, 0usize, 0usize); 8];
    for f in &frames {
        let (xr, cr) = refit(f, DVec3::ZERO);
        let (xm, cm) = refit(f, held_out[quarter(f)]);
        let b = ((xr[1].to_degrees() / 15.0).floor().max(0.0) as usize).min(7);
        let e = &mut bins[b];
        e.0 += 1;
        e.1 += cr;
        e.2 += cm;
        e.3 += usize::from(xr[1] > 90f64.to_radians());
        e.4 += usize::from(xm[1] > 90f64.to_radians());
    }
    println!(
        "base flexion (rigid) | frames | rms rigid | rms moved (held-out v) | > 90° rigid | > 90° moved"
    );
    for (b, e) in bins.iter().enumerate().filter(|(_, e)| e.0 > 0) {
        let m = e.0 as f64;
        println!(
            "{:>3}–{:<3}° | {:5} | {:6.2} | {:6.2} | {:5} | {:5}",
            15 * b,
            15 * b + 15,
            e.0,
            (e.1 / 2.0 / m).sqrt(),
            (e.2 / 2.0 / m).sqrt(),
            e.3,
            e.4
        );
    }
    Ok(())
}
