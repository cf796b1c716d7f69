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
//! `METACARPAL_FOURTH` gives the second fit another fourth parameter instead of the CMC turn
//! (issue #10, the thumb's runs; `CMC_FRACTION` is then unused, `SD_DEG` still its prior):
//! `mcp_abd` the digit's MCP abduction (`mid_abd`, the thumb's distal plane turned about the
//! first link's dorsal normal); `roll` an axial rotation of the whole digit about its first
//! link; `ip` the last joint's offset from its coupling; `coupled:C:Z` no fourth parameter
//! but the MCP abduction tied to the abduction, `mid_abd = C (abd − Z°)`; `hinge:C:Z` the
//! same with `C max(0, abd − Z°)`.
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
    let fourth = Fourth::from_env()?;
    // The digit's two markers at `x` = (abd, base, mid, fourth), in the palm frame.
    let markers = |x: &[f64; 4], digits: &[DigitAngles; 5]| {
        let mut digits = *digits;
        let g = &mut digits[d.index()];
        *g = DigitAngles::coupled(x[0], x[1], x[2], chain.coupling());
        match fourth {
            Fourth::McpAbd => g.mid_abd = x[3],
            Fourth::Ip => g.flex[2] += x[3],
            Fourth::Coupled { c, zero, hinge } => {
                let e = x[0] - zero;
                g.mid_abd = c * if hinge { e.max(0.0) } else { e };
            }
            Fourth::CmcTurn | Fourth::Roll => {}
        }
        let a = digits[d.index()];
        let tip = chain.tip_marker(&a);
        let link = hand.marker_in_palm(&digits, &ms.markers[li]);
        let (centre, turn) = match fourth {
            Fourth::CmcTurn => (cmc, DQuat::from_axis_angle(flexion_axis, -x[3])),
            Fourth::Roll => {
                let [u0, w0, n] = chain.frame();
                let u = u0 * a.abd.cos() + w0 * a.abd.sin();
                let axis = u * a.flex[0].cos() - n * a.flex[0].sin();
                (chain.base(), DQuat::from_axis_angle(axis, x[3]))
            }
            _ => return (tip, link),
        };
        (
            centre + turn * (tip - centre),
            centre + turn * (link - centre),
        )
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

/// The second fit's fourth parameter (`METACARPAL_FOURTH`, see the module's documentation).
#[derive(Clone, Copy)]
enum Fourth {
    CmcTurn,
    McpAbd,
    Roll,
    Ip,
    Coupled { c: f64, zero: f64, hinge: bool },
}

impl Fourth {
    fn from_env() -> Result<Fourth, Box<dyn std::error::Error>> {
        let Ok(v) = std::env::var("METACARPAL_FOURTH") else {
            return Ok(Fourth::CmcTurn);
        };
        let parts: Vec<&str> = v.split(':').collect();
        Ok(match parts.as_slice() {
            ["cmc"] => Fourth::CmcTurn,
            ["mcp_abd"] => Fourth::McpAbd,
            ["roll"] => Fourth::Roll,
            ["ip"] => Fourth::Ip,
            [kind @ ("coupled" | "hinge"), c, z] => Fourth::Coupled {
                c: c.parse()?,
                zero: z.parse::<f64>()?.to_radians(),
                hinge: *kind == "hinge",
            },
            _ => return Err(format!("METACARPAL_FOURTH: unknown mode {v:?}").into()),
        })
    }
}
