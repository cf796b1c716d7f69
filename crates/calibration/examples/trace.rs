//! Diagnostic of the real-recording angle checks (issue #10): calibrates a glove13 file,
//! tracks it labeled with link markers fitted (as `tests/real_angles.rs`), and prints per
//! frame of `FROM..TO` one digit's angles (degrees), the distances of its observed tip and
//! link marker from the fitted base joint in the palm frame, and their residuals (mm).
//!
//! With `TRACE_PALM=1` each frame also prints the observed and model tip and link markers
//! in the palm frame (mm) and the markers whose sample the jump check held.
//!
//! ```text
//! cargo run --release -p handpose-calibration --example trace -- PATH DIGIT FROM TO
//! ```
#![allow(clippy::needless_range_loop)]
use handpose_kinematics::glam::DVec3;

mod tracked;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() != 5 {
        return Err(
            "usage: trace PATH DIGIT FROM TO (DIGIT: thumb, index, middle, ring, little)".into(),
        );
    }
    let (f0, f1): (usize, usize) = (a[3].parse()?, a[4].parse()?);
    let t = tracked::tracked(&a[1], &a[2])?;
    let (seq, ms, hand, est, d) = (&t.seq, &t.cal.markerset, &t.hand, &t.est, t.digit);
    let (ti, li) = (t.tip, t.link);
    let chain = hand.chain(d);
    eprintln!(
        "links {:?} tip {:?} limits {:?} base {:?} top {:.4}",
        chain.links(),
        chain.tip_offset(),
        chain.limits(),
        chain.base(),
        chain.mid_solvable_min()
    );
    let palm = std::env::var_os("TRACE_PALM").is_some();
    for k in f0..f1.min(est.len()) {
        let e = &est[k];
        let g = e.posture.digit(d);
        let obs = |i: usize| {
            let c = seq.marker_index(&ms.markers[i].name)?;
            seq.sample(k, c)
                .map(|p| hand.world_to_palm(&e.posture.wrist, DVec3::from(p)))
        };
        let mt = hand.marker_in_palm(&e.posture.digits, &ms.markers[ti]);
        let ml = hand.marker_in_palm(&e.posture.digits, &ms.markers[li]);
        let (t, l) = (obs(ti), obs(li));
        println!(
            "{k} {:?} abd {:.2} f0 {:.2} f1 {:.2} | tip r {} res {} | link r {} res {}",
            e.wrist,
            g.abd.to_degrees(),
            g.flex[0].to_degrees(),
            g.flex[1].to_degrees(),
            t.map_or("-".into(), |t| format!(
                "{:.1}",
                (t - chain.base()).length()
            )),
            t.map_or("-".into(), |t| format!("{:.1}", (t - mt).length())),
            l.map_or("-".into(), |t| format!(
                "{:.1}",
                (t - chain.base()).length()
            )),
            l.map_or("-".into(), |t| format!("{:.1}", (t - ml).length())),
        );
        if palm {
            let xyz = |p: Option<DVec3>| {
                p.map_or("-".into(), |p| format!("{:.2} {:.2} {:.2}", p.x, p.y, p.z))
            };
            let held: Vec<String> = e
                .events
                .iter()
                .filter_map(|ev| match ev {
                    handpose_tracking::Event::Jumped { marker } => {
                        Some(ms.markers[*marker].name.clone())
                    }
                    _ => None,
                })
                .collect();
            println!(
                "    palm tip {} (model {}) | link {} (model {}) | jumped {held:?}",
                xyz(t),
                xyz(Some(mt)),
                xyz(l),
                xyz(Some(ml)),
            );
        }
    }
    Ok(())
}
