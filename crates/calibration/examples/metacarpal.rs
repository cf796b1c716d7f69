//! Diagnostic (issue #10): does a flexion of the digit's metacarpal at its CMC joint explain
//! the frames a rigid palm cannot fit? Calibrates a glove13 file, tracks it labeled (as
//! `tests/real_angles.rs`), and per frame of `FROM..TO` with the digit's tip and link
//! markers seen refits the digit's angles (abduction, base and middle flexion, the last
//! joint coupled) to those two markers twice: with the palm rigid, and with the whole digit
//! also turned about its flexion axis through a CMC point at `CMC_FRACTION` of the way from
//! the palm frame's origin (the wrist) to the base joint centre, the turn held by a prior of
//! `SD_DEG` (residual mm² per sd²). Prints the tracked base and middle flexion, both fits
//! (degrees) and their rms residuals (mm; the CMC row's without the prior), and the mean.
//! The fits are unconstrained by the joint limits. A negative CMC angle flexes the
//! metacarpal toward the palm.
//!
//! ```text
//! cargo run --release -p handpose-calibration --example metacarpal -- PATH DIGIT FROM TO CMC_FRACTION [SD_DEG]
//! ```
use handpose_kinematics::DigitAngles;
use handpose_kinematics::glam::{DQuat, DVec3};

mod search;
mod tracked;

use search::compass;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().collect();
    if !(6..=7).contains(&a.len()) {
        return Err("usage: metacarpal PATH DIGIT FROM TO CMC_FRACTION [SD_DEG]".into());
    }
    let (f0, f1): (usize, usize) = (a[3].parse()?, a[4].parse()?);
    let fraction: f64 = a[5].parse()?;
    let sd_deg: f64 = a.get(6).map_or(Ok(f64::INFINITY), |v| v.parse())?;
    let prior = 1.0 / sd_deg.to_radians();
    let t = tracked::tracked(&a[1], &a[2])?;
    let (seq, ms, hand, est, d) = (&t.seq, &t.cal.markerset, &t.hand, &t.est, t.digit);
    let (ti, li) = (t.tip, t.link);
    let chain = hand.chain(d).clone();
    let flexion_axis = chain.frame()[1];
    let cmc = chain.base() * fraction;
    // The digit's two markers at `x` = (abd, base, mid, cmc turn), in the palm frame.
    let markers = |x: &[f64; 4], digits: &[DigitAngles; 5]| {
        let mut digits = *digits;
        digits[d.index()] = DigitAngles::coupled(x[0], x[1], x[2], chain.coupling());
        let turn = DQuat::from_axis_angle(flexion_axis, -x[3]);
        let tip = chain.tip_marker(&digits[d.index()]);
        let link = hand.marker_in_palm(&digits, &ms.markers[li]);
        (cmc + turn * (tip - cmc), cmc + turn * (link - cmc))
    };
    let (mut sum_rigid, mut sum_cmc, mut frames) = (0.0, 0.0, 0usize);
    for (k, e) in est.iter().enumerate().take(f1).skip(f0) {
        let obs = |i: usize| {
            let c = seq.marker_index(&ms.markers[i].name)?;
            seq.sample(k, c)
                .map(|p| hand.world_to_palm(&e.posture.wrist, DVec3::from(p)))
        };
        let (Some(tip), Some(link)) = (obs(ti), obs(li)) else {
            continue;
        };
        let sq = |x: &[f64; 4]| {
            let (mt, ml) = markers(x, &e.posture.digits);
            (mt - tip).length_squared() + (ml - link).length_squared()
        };
        let g = e.posture.digit(d);
        let start = [g.abd, g.flex[0], g.flex[1], 0.0];
        let (mut rigid, mut turned) = (start, start);
        compass(&mut rigid, 3, 0.05, 1e-6, sq);
        compass(&mut turned, 4, 0.05, 1e-6, |x| {
            sq(x) + (prior * x[3]).powi(2)
        });
        let (c_rigid, c_cmc) = (sq(&rigid), sq(&turned));
        sum_rigid += c_rigid;
        sum_cmc += c_cmc;
        frames += 1;
        let deg = f64::to_degrees;
        println!(
            "{k} track f0 {:.1} f1 {:.1} | rigid abd {:.1} f0 {:.1} f1 {:.1} rms {:.2} | cmc {:.1}° abd {:.1} f0 {:.1} f1 {:.1} rms {:.2}",
            deg(g.flex[0]),
            deg(g.flex[1]),
            deg(rigid[0]),
            deg(rigid[1]),
            deg(rigid[2]),
            (c_rigid / 2.0).sqrt(),
            deg(turned[3]),
            deg(turned[0]),
            deg(turned[1]),
            deg(turned[2]),
            (c_cmc / 2.0).sqrt()
        );
    }
    let n = frames.max(1) as f64;
    println!(
        "mean rms rigid {:.2} cmc {:.2} over {frames}",
        (sum_rigid / 2.0 / n).sqrt(),
        (sum_cmc / 2.0 / n).sqrt()
    );
    Ok(())
}
