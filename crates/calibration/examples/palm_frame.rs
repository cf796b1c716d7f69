//! Diagnostic (issue #10): is the palm frame the tracker takes from the three back-of-hand
//! markers off in the grasps where several digits misfit at once (the marker plate sliding
//! or tilting over the metacarpals)? Calibrates a glove13 file and tracks it labeled (as
//! `tests/real_angles.rs`); per frame of each `FROM-TO/STEP` range, in the tracker's palm
//! frame, refits every digit's angles (abduction, base and middle flexion, the last joint
//! coupled) to its tip and link markers alone (`rigid`), then with a correction of the palm
//! frame fitted jointly with all five digits (`all`, in-sample), and leave-one-digit-out:
//! the correction fitted with four digits, the fifth digit's angles then refitted alone in
//! the corrected frame (`loo`, held out). A real frame error improves the held-out digit;
//! a correction that only overfits does not.
//!
//! `MODE`: `mcp` a turn about the MCP line (index to little base joint centres) through
//! their centroid; `normal` a turn about the palm's dorsal normal through it; `rot3` any
//! rotation about it; `rigid6` a rotation and a translation. `SD_DEG` is the correction's
//! prior (residual mm² per sd², the translation's sd `SD_DEG` × 20 mm / rad;
//! `inf` for none). `LIMITS=1` clamps every fit into the joint limits. `PERTURB=X,Y,Z`
//! turns the observed digit markers by that rotation vector (degrees, palm axes) about the
//! centroid first: a known frame error the test should find.
//! `COUPLE=X,Y,Z` (degrees per degree; or five vectors separated by `;`, one per digit
//! scored) adds a fourth fit without per-frame freedom (`coupled`): the frame turned by that
//! vector × the fingers' mean MCP flexion of the rigid fits, each digit refitted alone.
//! Prints per frame the rms per digit (mm) of the fits, the in-sample correction and the mean
//! fingers' MCP flexion (rigid fit, degrees), the thumb's CMC abduction and the ring's MCP
//! flexion (rigid, coupled; the fitted parameters, which `LIMITS=1` clamps); then per range the pooled mean squares relative to `rigid`, the
//! medians, the corrections' slopes against that flexion (in sample, and each digit's from
//! the other four: what `COUPLE` takes), the mean correction, and the correlation of the
//! correction's angle about the MCP line with the flexion.
//!
//! ```text
//! cargo run --release -p handpose-calibration --example palm_frame -- PATH MODE SD_DEG FROM-TO/STEP...
//! ```
use handpose_kinematics::glam::{DQuat, DVec3};
use handpose_kinematics::{Digit, DigitAngles, Hand, MarkerSet};

mod search;
mod tracked;

use search::compass;

/// Angles (3 per digit) and up to six correction parameters.
type X = [f64; 21];

/// The palm-frame correction fitted.
#[derive(Clone, Copy, PartialEq)]
enum Mode {
    Mcp,
    Normal,
    Rot3,
    Rigid6,
}

impl Mode {
    fn parse(s: &str) -> Result<Mode, String> {
        match s {
            "mcp" => Ok(Mode::Mcp),
            "normal" => Ok(Mode::Normal),
            "rot3" => Ok(Mode::Rot3),
            "rigid6" => Ok(Mode::Rigid6),
            _ => Err(format!("unknown MODE {s} (mcp, normal, rot3, rigid6)")),
        }
    }
    fn dof(self) -> usize {
        match self {
            Mode::Mcp | Mode::Normal => 1,
            Mode::Rot3 => 3,
            Mode::Rigid6 => 6,
        }
    }
}

/// One frame's problem: the markers seen, the model and the correction's geometry.
struct Problem<'a> {
    hand: &'a Hand,
    ms: &'a MarkerSet,
    /// (digit, marker index, observed position in the palm frame).
    obs: Vec<(usize, usize, DVec3)>,
    mode: Mode,
    prior: f64,
    limits: bool,
    centre: DVec3,
    mcp_axis: DVec3,
    normal: DVec3,
    /// A fixed turn (scaled axis, radians) applied before the fitted correction.
    fixed: DVec3,
    /// Per digit scored, the fixed turn per degree of the mean fingers' MCP flexion
    /// (`COUPLE`, radians per degree).
    couple: [DVec3; 5],
}

impl Problem<'_> {
    /// The rotation (as a scaled axis) and translation of the correction at `x`.
    fn correction(&self, x: &X) -> (DVec3, DVec3) {
        let c = &x[15..21];
        match self.mode {
            Mode::Mcp => (self.mcp_axis * c[0], DVec3::ZERO),
            Mode::Normal => (self.normal * c[0], DVec3::ZERO),
            Mode::Rot3 => (DVec3::new(c[0], c[1], c[2]), DVec3::ZERO),
            Mode::Rigid6 => (
                DVec3::new(c[0], c[1], c[2]),
                DVec3::new(c[3], c[4], c[5]) * 20.0,
            ),
        }
    }
    fn digits(&self, x: &X) -> [DigitAngles; 5] {
        std::array::from_fn(|i| {
            let ch = self.hand.chain(Digit::ALL[i]);
            let a = DigitAngles::coupled(x[3 * i], x[3 * i + 1], x[3 * i + 2], ch.coupling());
            if self.limits { ch.clamp(&a) } else { a }
        })
    }
    /// Squared residual per digit at `x`, and the prior's cost.
    fn residuals(&self, x: &X) -> ([f64; 5], f64) {
        let digits = self.digits(x);
        let (rv, tr) = self.correction(x);
        let turn = |v: DVec3| {
            if v.length() > 0.0 {
                DQuat::from_scaled_axis(v)
            } else {
                DQuat::IDENTITY
            }
        };
        let rot = turn(rv) * turn(self.fixed);
        let mut per = [0.0; 5];
        for (di, mi, o) in &self.obs {
            let p = self.hand.marker_in_palm(&digits, &self.ms.markers[*mi]);
            let p = rot * (p - self.centre) + self.centre + tr;
            per[*di] += (p - *o).length_squared();
        }
        let pr = (rv.length_squared() + (tr / 20.0).length_squared()) * self.prior * self.prior;
        (per, pr)
    }
    /// Fits the parameters `free` (indices into `x`) to the digits in `fit`.
    fn fit(&self, x: &mut X, free: &[usize], fit: [bool; 5]) {
        let mut y = [0.0; 21];
        for (j, &i) in free.iter().enumerate() {
            y[j] = x[i];
        }
        let base = *x;
        let expand = |y: &X| {
            let mut z = base;
            for (j, &i) in free.iter().enumerate() {
                z[i] = y[j];
            }
            z
        };
        compass(&mut y, free.len(), 0.05, 1e-6, |y| {
            let (per, pr) = self.residuals(&expand(y));
            per.iter()
                .zip(fit)
                .filter(|(_, f)| *f)
                .map(|(v, _)| v)
                .sum::<f64>()
                + pr
        });
        *x = expand(&y);
    }
}

/// One frame's result: per digit rms (mm) rigid, in-sample corrected, held out; the
/// correction (deg, its part about the MCP line, deg); the mean fingers' MCP flexion (deg).
struct Row {
    rigid: [f64; 5],
    all: [f64; 5],
    loo: [f64; 5],
    coupled: [f64; 5],
    /// Thumb CMC abduction and ring MCP flexion (deg), rigid and coupled.
    stuck: [f64; 4],
    /// The leave-one-out corrections (scaled axis, deg).
    loo_rv: [DVec3; 5],
    turn: f64,
    rv: DVec3,
    about_mcp: f64,
    mcp_flex: f64,
}

fn solve(p: &mut Problem, x0: X, scored: [bool; 5]) -> Row {
    let n = |d: usize| p.obs.iter().filter(|o| o.0 == d).count() as f64;
    let rms = |per: [f64; 5]| {
        std::array::from_fn(|d| {
            if scored[d] {
                (per[d] / n(d)).sqrt()
            } else {
                f64::NAN
            }
        })
    };
    let corr: Vec<usize> = (15..15 + p.mode.dof()).collect();
    let angles = |d: usize| [3 * d, 3 * d + 1, 3 * d + 2];
    let mut rigid = x0;
    for d in 0..5 {
        let mut one = [false; 5];
        one[d] = true;
        p.fit(&mut rigid, &angles(d), one);
    }
    let mut all = rigid;
    let free: Vec<usize> = (0..15).chain(corr.iter().copied()).collect();
    p.fit(&mut all, &free, [true; 5]);
    let mut loo = [f64::NAN; 5];
    let mut loo_rv = [DVec3::NAN; 5];
    for d in (0..5).filter(|&d| scored[d]) {
        let mut x = rigid;
        let others: Vec<usize> = (0..5)
            .filter(|&e| e != d)
            .flat_map(angles)
            .chain(corr.iter().copied())
            .collect();
        let mut fit = [true; 5];
        fit[d] = false;
        p.fit(&mut x, &others, fit);
        let mut one = [false; 5];
        one[d] = true;
        p.fit(&mut x, &angles(d), one);
        loo[d] = rms(p.residuals(&x).0)[d];
        loo_rv[d] = p.correction(&x).0 * 1f64.to_degrees();
    }
    let (rv, _) = p.correction(&all);
    let mcp_flex = (1..5).map(|d| rigid[3 * d + 1]).sum::<f64>() / 4.0;
    let mut coupled = [f64::NAN; 5];
    let mut cx = rigid;
    for d in 0..5 {
        p.fixed = p.couple[d] * mcp_flex.to_degrees();
        let mut one = [false; 5];
        one[d] = true;
        p.fit(&mut cx, &angles(d), one);
        coupled[d] = rms(p.residuals(&cx).0)[d];
    }
    p.fixed = DVec3::ZERO;
    let deg = f64::to_degrees;
    let stuck = [deg(rigid[0]), deg(rigid[10]), deg(cx[0]), deg(cx[10])];
    Row {
        rigid: rms(p.residuals(&rigid).0),
        all: rms(p.residuals(&all).0),
        loo,
        coupled,
        stuck,
        loo_rv,
        turn: rv.length().to_degrees(),
        rv: rv * 1f64.to_degrees(),
        about_mcp: rv.dot(p.mcp_axis).to_degrees(),
        mcp_flex: mcp_flex.to_degrees(),
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite());
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn fmt5(v: [f64; 5]) -> String {
    v.iter()
        .map(|x| format!("{x:.2}"))
        .collect::<Vec<_>>()
        .join(" ")
}

fn summary(label: &str, rows: &[Row]) {
    let med = |f: &dyn Fn(&Row) -> f64| median(rows.iter().map(f).collect());
    let col = |f: &dyn Fn(&Row, usize) -> f64| std::array::from_fn(|d| med(&|r| f(r, d)));
    let (rigid, all, loo) = (
        col(&|r, d| r.rigid[d]),
        col(&|r, d| r.all[d]),
        col(&|r, d| r.loo[d]),
    );
    let gain = std::array::from_fn(|d| med(&|r| r.loo[d] / r.rigid[d]));
    let cgain: [f64; 5] = std::array::from_fn(|d| med(&|r| r.coupled[d] / r.rigid[d]));
    let ss = |f: &dyn Fn(&Row) -> [f64; 5]| {
        rows.iter()
            .flat_map(f)
            .filter(|v| v.is_finite())
            .map(|v| v * v)
            .sum::<f64>()
    };
    println!(
        "# {label}: pooled ms / rigid: all {:.4} loo {:.4} coupled {:.4}; coupled/rigid [{}]",
        ss(&|r| r.all) / ss(&|r| r.rigid),
        ss(&|r| r.loo) / ss(&|r| r.rigid),
        ss(&|r| r.coupled) / ss(&|r| r.rigid),
        fmt5(cgain)
    );
    let (xs, ys): (Vec<f64>, Vec<f64>) = rows.iter().map(|r| (r.mcp_flex, r.about_mcp)).unzip();
    let slope = |f: &dyn Fn(&Row) -> DVec3| {
        let ok: Vec<&Row> = rows.iter().filter(|r| f(r).is_finite()).collect();
        let s = ok.iter().map(|r| f(r) * r.mcp_flex).sum::<DVec3>()
            / ok.iter().map(|r| r.mcp_flex * r.mcp_flex).sum::<f64>();
        format!("{:.4},{:.4},{:.4}", s.x, s.y, s.z)
    };
    let loo_slopes: Vec<String> = (0..5).map(|d| slope(&|r| r.loo_rv[d])).collect();
    let mean = rows.iter().map(|r| r.rv).sum::<DVec3>() / rows.len() as f64;
    println!(
        "# {label}: slope deg/deg all {} loo {}; mean correction ({:.2} {:.2} {:.2})°",
        slope(&|r| r.rv),
        loo_slopes.join(";"),
        mean.x,
        mean.y,
        mean.z
    );
    println!(
        "# {label}: {} frames; median rms rigid [{}] all [{}] loo [{}]; loo/rigid [{}]; turn {:.1}°; r(about MCP line, MCP flex) {:.2}",
        rows.len(),
        fmt5(rigid),
        fmt5(all),
        fmt5(loo),
        fmt5(gain),
        med(&|r| r.turn),
        correlation(&xs, &ys)
    );
}

fn correlation(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
    let cov: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let vx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
    let vy: f64 = y.iter().map(|b| (b - my).powi(2)).sum();
    cov / (vx * vy).sqrt()
}

/// `COUPLE`: one `X,Y,Z` (degrees per degree) for every digit, or five separated by `;`.
fn couple_from_env() -> Result<[DVec3; 5], Box<dyn std::error::Error>> {
    let Ok(v) = std::env::var("COUPLE") else {
        return Ok([DVec3::ZERO; 5]);
    };
    let mut out = vec![];
    for part in v.split(';') {
        let c: Vec<f64> = part.split(',').map(str::parse).collect::<Result<_, _>>()?;
        let [x, y, z] = c[..] else {
            return Err("COUPLE is X,Y,Z[;X,Y,Z × 5] (degrees per degree)".into());
        };
        out.push(DVec3::new(x, y, z) * 1f64.to_radians());
    }
    match out.len() {
        1 => Ok([out[0]; 5]),
        5 => Ok(std::array::from_fn(|d| out[d])),
        _ => Err("COUPLE has one or five vectors".into()),
    }
}

fn parse_range(s: &str) -> Result<(usize, usize, usize), Box<dyn std::error::Error>> {
    let (r, step) = s.split_once('/').unwrap_or((s, "1"));
    let (a, b) = r.split_once('-').ok_or("a range is FROM-TO/STEP")?;
    Ok((a.parse()?, b.parse()?, step.parse::<usize>()?.max(1)))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 5 {
        return Err("usage: palm_frame PATH MODE SD_DEG FROM-TO/STEP...".into());
    }
    let mode = Mode::parse(&a[2])?;
    let sd: f64 = a[3].parse()?;
    let ranges = a[4..]
        .iter()
        .map(|s| parse_range(s))
        .collect::<Result<Vec<_>, _>>()?;
    let limits = std::env::var("LIMITS").is_ok_and(|v| v == "1");
    let perturb = match std::env::var("PERTURB") {
        Ok(v) => {
            let c: Vec<f64> = v.split(',').map(str::parse).collect::<Result<_, _>>()?;
            let [x, y, z] = c[..] else {
                return Err("PERTURB is X,Y,Z (degrees)".into());
            };
            DQuat::from_scaled_axis(DVec3::new(x, y, z) * 1f64.to_radians())
        }
        Err(_) => DQuat::IDENTITY,
    };
    let couple = couple_from_env()?;
    let t = tracked::tracked(&a[1], "thumb")?;
    let (seq, ms, hand, est) = (&t.seq, &t.cal.markerset, &t.hand, &t.est);
    let bases: Vec<DVec3> = Digit::ALL[1..]
        .iter()
        .map(|d| hand.chain(*d).base())
        .collect();
    let centre = bases.iter().copied().sum::<DVec3>() / 4.0;
    let mcp_axis = (bases[3] - bases[0]).normalize();
    let normal = hand.chain(Digit::ALL[2]).frame()[2];
    let v = |v: DVec3| format!("({:.3} {:.3} {:.3})", v.x, v.y, v.z);
    println!(
        "# palm axes: MCP line {}, dorsal normal {}, centre {} mm",
        v(mcp_axis),
        v(normal),
        v(centre)
    );
    let cols: Vec<Vec<(usize, usize)>> = Digit::ALL
        .iter()
        .map(|d| {
            ms.markers_of(*d)
                .into_iter()
                .filter_map(|mi| seq.marker_index(&ms.markers[mi].name).map(|c| (mi, c)))
                .collect()
        })
        .collect();
    for (f0, f1, step) in ranges {
        let mut rows = vec![];
        for k in (f0..f1.min(est.len())).step_by(step) {
            let e = &est[k];
            let mut obs = vec![];
            for (di, c) in cols.iter().enumerate() {
                for &(mi, ci) in c {
                    if let Some(q) = seq.sample(k, ci) {
                        let o = hand.world_to_palm(&e.posture.wrist, DVec3::from(q));
                        obs.push((di, mi, perturb * (o - centre) + centre));
                    }
                }
            }
            let scored: [bool; 5] =
                std::array::from_fn(|d| obs.iter().filter(|o| o.0 == d).count() >= 2);
            if scored.iter().filter(|s| **s).count() < 4 {
                continue;
            }
            let mut p = Problem {
                hand,
                ms,
                obs,
                mode,
                prior: 1.0 / sd.to_radians(),
                limits,
                centre,
                mcp_axis,
                normal,
                fixed: DVec3::ZERO,
                couple,
            };
            let mut x0 = [0.0; 21];
            for (d, g) in e.posture.digits.iter().enumerate() {
                x0[3 * d..3 * d + 3].copy_from_slice(&[g.abd, g.flex[0], g.flex[1]]);
            }
            let r = solve(&mut p, x0, scored);
            println!(
                "{k} rigid [{}] all [{}] loo [{}] coupled [{}] turn {:.1}° ({:.2} {:.2} {:.2}) about-MCP {:.1}° MCP-flex {:.1}° thumb-abd {:.1} ring-MCP {:.1} coupled {:.1} {:.1}",
                fmt5(r.rigid),
                fmt5(r.all),
                fmt5(r.loo),
                fmt5(r.coupled),
                r.turn,
                r.rv.x,
                r.rv.y,
                r.rv.z,
                r.about_mcp,
                r.mcp_flex,
                r.stuck[0],
                r.stuck[1],
                r.stuck[2],
                r.stuck[3]
            );
            rows.push(r);
        }
        summary(&format!("{f0}-{f1}/{step}"), &rows);
    }
    Ok(())
}
