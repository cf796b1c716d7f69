//! `handpose evaluate --offline` on the real recording, 10 seeds × {100 Hz, 10 Hz}: handpose's
//! two-sided fill beside the two-sided baselines, aggregated into the table of docs/results.md
//! ("Offline filling (issue #12)").
//!
//! ```text
//! handpose calibrate ../shared/data/hand_embodiment/recording.tsv -o /tmp/real.json
//! cargo run --release -p handpose-evaluate --example offline_fill -- \
//!     ../shared/data/hand_embodiment/recording.tsv /tmp/real.json [FIRST_SEED] [VARIANT...]
//! ```
//!
//! FIRST_SEED defaults to 100 (seeds 100..110, not tuned on; the parameters were tuned on
//! 0..10). Each VARIANT (for tuning) is `key=value[,key=value]` over the fill's parameters
//! (`method=ridge|local-ridge|wide-local-ridge|ridge-blend|ridge-digit|pchip|pchip-digit|model-chain|spline-world|local-ridge-world|palm-rigid|auto`, `chain=true|false` (the model member; every run is given the model's chains), `wspline=true|false` (the world spline member), `worldmax=S`, `wridge=true|false` (the world local ridge member), `wlocal=S`, `mprior=F`, `reach=RAD`, `ridge=F`,
//! `local=F`, `wide=S`, `widemin=FRAMES`, `knots=N`, `cv=N`, `cvgap=S`, `end=linear|pchip`, `digit=MM`, `decay=S`, `decaymin=FRAMES`, `despike=F`, `despikelen=N`, `passes=N`, `distinct=true|false`, `median=true|false`, `partner=B`, `others=W`, `pmax=N`, ...); each prints one line of means instead of the tables.
//! The VARIANT `oracle` (100 Hz only) fills every gap with each single method too, and prints
//! each method's mean, the mean of the best single method per gap (what a perfect choice
//! would reach), the mean of the method with the least estimated error per gap, and the 25
//! gaps with the most error (frames × mean) with every method's error / estimate: how much
//! of the error a better choice among the methods could remove; and how much of the mix's
//! error lies in gaps whose truth holds a one-frame step of the recording (the distance
//! between the marker and its digit's other marker jumping by more than 1.5 mm from one
//! frame to the next). The VARIANT `members[:VARIANT]` prints, per gap at 100 Hz, each
//! member of the mix with its error on the gap, its stretch error, its estimate and weight.
//! The VARIANT `spread[:SETS]` runs SETS (12) sets of ten seeds from FIRST_SEED at 100 Hz and
//! prints each set's mean, for the fill and ridge + PCHIP, on all gaps and on those whose
//! truth holds no step, and how the mean of a set of ten seeds drawn from them spreads.
//! The VARIANT `palm[:SETS]` hides the back-of-hand markers instead (20 gaps a seed, at
//! 100 Hz and 10 Hz), filled as `handpose fill` fills, beside linear interpolation and the
//! cubic spline of the marker's world path.
//! The VARIANT `shape[:SETS]` (100 Hz, the same seeds) splits the fill's error into its
//! cubic-in-time part per gap and the rest, and rescores the fill with its departure from the
//! straight line between the gap's ends scaled (whether it under- or overshoots).

use std::path::Path;

use handpose_evaluate::{
    EvalOptions, FillParams, Method, OfflineEvaluation, TRUTH_STEP_MM, evaluate_offline,
    evaluate_offline_tracked,
};
use handpose_fill::{EndCorrection, Quadratic};
use handpose_kinematics::MarkerSet;
use handpose_kinematics::glam::DVec3;
use handpose_markers::MarkerSequence;

fn variant(spec: &str) -> Result<FillParams, String> {
    let mut p = FillParams::default();
    for kv in spec.split(',').filter(|s| !s.is_empty()) {
        let (k, v) = kv.split_once('=').ok_or(format!("{kv}: want key=value"))?;
        let bad = |e: &dyn std::fmt::Display| format!("{kv}: {e}");
        match k {
            "method" => {
                p.method = match v {
                    "auto" => None,
                    "ridge" => Some(Method::Ridge),
                    "ridge-frames" => Some(Method::RidgeFrames),
                    "local-ridge" => Some(Method::LocalRidge),
                    "wide-local-ridge" => Some(Method::WideLocalRidge),
                    "ridge-blend" => Some(Method::RidgeBlend),
                    "pchip" => Some(Method::Pchip),
                    "ridge-digit" => Some(Method::RidgeDigit),
                    "pchip-digit" => Some(Method::PchipDigit),
                    "spline-world" => Some(Method::SplineWorld),
                    "local-ridge-world" => Some(Method::LocalRidgeWorld),
                    "model-chain" => Some(Method::ModelChain),
                    "palm-rigid" => Some(Method::PalmRigid),
                    _ => return Err(format!("{kv}: unknown method")),
                }
            }
            "ridge" => p.ridge_mm2 = v.parse().map_err(|e| bad(&e))?,
            "local" => p.local_s = v.parse().map_err(|e| bad(&e))?,
            "knots" => p.knots = v.parse().map_err(|e| bad(&e))?,
            "cv" => p.cv_windows = v.parse().map_err(|e| bad(&e))?,
            "calib" => p.calibrate_estimates = v.parse().map_err(|e| bad(&e))?,
            "quad" => {
                p.quadratic = match v {
                    "off" => Quadratic::Off,
                    "digit" => Quadratic::SameDigit,
                    "all" => Quadratic::All,
                    _ => return Err(format!("{kv}: want off, digit or all")),
                }
            }
            "smooth" => p.smooth_s = v.parse().map_err(|e| bad(&e))?,
            "knotline" => p.knot_line_s = v.parse().map_err(|e| bad(&e))?,
            "knotspan" => p.knot_line_span_s = v.parse().map_err(|e| bad(&e))?,
            "localmin" => p.local_min_frames = v.parse().map_err(|e| bad(&e))?,
            "rows" => p.max_rows = v.parse().map_err(|e| bad(&e))?,
            "combine" => p.combine = v.parse().map_err(|e| bad(&e))?,
            "power" => p.combine_power = v.parse().map_err(|e| bad(&e))?,
            "distinct" => p.distinct_mix = v.parse().map_err(|e| bad(&e))?,
            "median" => p.median_member = v.parse().map_err(|e| bad(&e))?,
            "partner" => p.partner_weight = v.parse().map_err(|e| bad(&e))?,
            "pmax" => p.partner_max = v.parse().map_err(|e| bad(&e))?,
            "others" => p.partner_others = v.parse().map_err(|e| bad(&e))?,
            "wide" => p.wide_local_s = v.parse().map_err(|e| bad(&e))?,
            "widemin" => p.wide_local_min_frames = v.parse().map_err(|e| bad(&e))?,
            "cvgap" => p.cv_gap_s = v.parse().map_err(|e| bad(&e))?,
            "radius" => p.cv_radius_s = v.parse().map_err(|e| bad(&e))?,
            "everydigit" => p.every_fit_in_digit_frame = v.parse().map_err(|e| bad(&e))?,
            "chain" => p.model_member = v.parse().map_err(|e| bad(&e))?,
            "wspline" => p.world_spline = v.parse().map_err(|e| bad(&e))?,
            "wlocalmin" => p.world_local_min_frames = v.parse().map_err(|e| bad(&e))?,
            "wlocal" => p.world_local_s = v.parse().map_err(|e| bad(&e))?,
            "wridge" => p.world_ridge = v.parse().map_err(|e| bad(&e))?,
            "worldmax" => p.world_max_s = v.parse().map_err(|e| bad(&e))?,
            "mprior" => p.model_prior = v.parse().map_err(|e| bad(&e))?,
            "reach" => p.model_reach = v.parse().map_err(|e| bad(&e))?,
            "passes" => p.passes = v.parse().map_err(|e| bad(&e))?,
            "decay" => p.end_decay_s = v.parse().map_err(|e| bad(&e))?,
            "decaymin" => p.end_decay_min_frames = v.parse().map_err(|e| bad(&e))?,
            "despike" => p.despike = v.parse().map_err(|e| bad(&e))?,
            "despikelen" => p.despike_frames = v.parse().map_err(|e| bad(&e))?,
            "togglelen" => p.toggle_frames = v.parse().map_err(|e| bad(&e))?,
            "cotoggle" => p.co_toggle_r2 = v.parse().map_err(|e| bad(&e))?,
            "digit" => p.digit_frame_max_rms_mm = v.parse().map_err(|e| bad(&e))?,
            "end" => {
                p.end_correction = match v {
                    "linear" => EndCorrection::Linear,
                    "pchip" => EndCorrection::Pchip,
                    _ => return Err(format!("{kv}: unknown end correction")),
                }
            }
            _ => return Err(format!("{k}: unknown parameter")),
        }
    }
    Ok(p)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 2 {
        return Err("usage: offline_fill RECORDING MODEL.json [FIRST_SEED] [VARIANT...]".into());
    }
    let seq = handpose_io::read_markers(Path::new(&args[0]))?;
    let f = handpose_io::model_json::read_model(Path::new(&args[1]))?;
    let set = match f.markerset {
        Some(s) => s,
        None => MarkerSet::builtin("glove13")?,
    };
    let first: u64 = args.get(2).map_or(Ok(100), |s| s.parse())?;
    let seeds = first..first + 10;
    let rates = [("100 Hz", 1usize), ("10 Hz", 10)];
    let model = &f.model;
    // The model's chains for the fill's model member (`chain=false`: without it).
    let chains = std::sync::Arc::new(handpose_fill::FillModel::new(model, &set)?);
    // `tracked`: also the joints (the filled file tracked, against the file without gaps).
    let run = |fill: &FillParams,
               decimate: usize,
               tracked: bool|
     -> Result<Vec<OfflineEvaluation>, String> {
        seeds
            .clone()
            .map(|seed| {
                let opts = EvalOptions {
                    seed,
                    decimate,
                    fill: FillParams {
                        model: Some(chains.clone()),
                        ..fill.clone()
                    },
                    ..EvalOptions::default()
                };
                if tracked {
                    evaluate_offline_tracked(&seq, model, &set, &opts)
                } else {
                    evaluate_offline(&seq, &set, &opts)
                }
                .map_err(|e| e.to_string())
            })
            .collect()
    };
    let mean_of = |runs: &[OfflineEvaluation], which: Option<usize>| -> (f64, f64, f64) {
        // Pooled over every hidden frame of the 10 seeds: mean; and the seeds' mean median, p95.
        let get = |e: &OfflineEvaluation| match which {
            None => e.fill.error_mm.clone(),
            Some(b) => e.baselines[b].error_mm.clone(),
        };
        let (mut s, mut c, mut med, mut p95) = (0.0, 0usize, 0.0, 0.0);
        for e in runs {
            let g = get(e);
            s += g.all.mean * g.all.count as f64;
            c += g.all.count;
            med += g.all.median;
            p95 += g.all.p95;
        }
        let k = runs.len() as f64;
        (s / c as f64, med / k, p95 / k)
    };
    if args.len() > 3 {
        for spec in &args[3..] {
            if spec == "oracle" {
                oracle(&run)?;
                continue;
            }
            if let Some(rest) = spec.strip_prefix("spread") {
                let sets = sets_of(spec, rest, 12)?;
                spread(&seq, &set, &chains, first, sets)?;
                continue;
            }
            if let Some(rest) = spec.strip_prefix("palm") {
                let sets = sets_of(spec, rest, 2)?;
                palm(&seq, &set, &chains, first, sets)?;
                continue;
            }
            if let Some(rest) = spec.strip_prefix("shape") {
                let sets = sets_of(spec, rest, 12)?;
                shape(&seq, &set, &chains, first, sets)?;
                continue;
            }
            if let Some(rest) = spec.strip_prefix("members") {
                let runs = run(&variant(rest.trim_start_matches(':'))?, 1, false)?;
                members(&runs, &seq, &set);
                continue;
            }
            let p = variant(spec)?;
            let t = std::time::Instant::now();
            let mut line = format!("{spec:<40}");
            for &(name, d) in &rates {
                let runs = run(&p, d, false)?;
                let (m, _, p95) = mean_of(&runs, None);
                let bucket = |lo: usize| bucket_mean(&runs, None, lo);
                let missed: usize = runs.iter().map(|e| e.fill.error_mm.unpredicted).sum();
                line.push_str(&format!(
                    " | {name}: mean {m:.4} p95 {p95:.2} unpredicted {missed} buckets {:.3} {:.3} {:.3}",
                    bucket(3),
                    bucket(11),
                    bucket(21)
                ));
                if let Some((c, _)) = clean_mean(&runs, None) {
                    line.push_str(&format!(" clean {c:.4}"));
                }
                let (est, n) = runs.iter().fold((0.0, 0usize), |a, e| {
                    let s = &e.estimate_error_mm;
                    (a.0 + s.mean * s.count as f64, a.1 + s.count)
                });
                line.push_str(&format!(" |est-actual| {:.3}", est / n.max(1) as f64));
            }
            println!("{line} ({:.1} s)", t.elapsed().as_secs_f64());
        }
        return Ok(());
    }
    let fill = FillParams::default();
    println!(
        "Seeds {}..{} (gaps), 50 gaps of 3-30 frames each; mean pooled over all hidden frames of the 10 seeds, median and p95 the seeds' mean.\n",
        seeds.start,
        seeds.end - 1
    );
    let all: Vec<Vec<OfflineEvaluation>> = rates
        .iter()
        .map(|&(_, d)| run(&fill, d, true))
        .collect::<Result<_, _>>()?;
    println!("| predictor | 100 Hz mean / median / p95 mm | 10 Hz mean / median / p95 mm |");
    println!("|---|---|---|");
    let mut whichs: Vec<(String, Option<usize>)> = vec![(all[0][0].fill.name.clone(), None)];
    for (b, s) in all[0][0].baselines.iter().enumerate() {
        whichs.push((s.name.clone(), Some(b)));
    }
    for (name, w) in &whichs {
        let cells: Vec<String> = all
            .iter()
            .map(|runs| {
                let (m, med, p95) = mean_of(runs, *w);
                format!("{m:.3} / {med:.3} / {p95:.2}")
            })
            .collect();
        let bold = if w.is_none() { "**" } else { "" };
        println!("| {bold}{name}{bold} | {} |", cells.join(" | "));
    }
    if let Some((_, out)) = clean_mean(&all[0], None) {
        println!(
            "\n100 Hz, the gaps whose truth holds no reconstruction step (a one-frame change > {TRUTH_STEP_MM} mm of the marker's recorded distance from its digit's other marker; {:.1} % of the hidden frames left out), mean mm:\n",
            100.0 * out
        );
        println!("| predictor | 100 Hz, all gaps | 100 Hz, truth without a step |");
        println!("|---|---|---|");
        for (name, w) in &whichs {
            let (m, _, _) = mean_of(&all[0], *w);
            let c = clean_mean(&all[0], *w).map_or(f64::NAN, |c| c.0);
            println!("| {name} | {m:.3} | {c:.3} |");
        }
    }
    println!(
        "\nPer gap-length bucket (frames), mean error over the 10 seeds' hidden frames (mm):\n"
    );
    println!("| rate | predictor | 3–10 | 11–20 | 21–30 |");
    println!("|---|---|---|---|---|");
    for ((rate, _), runs) in rates.iter().zip(&all) {
        for (name, w) in &whichs {
            let cells: Vec<String> = [3, 11, 21]
                .iter()
                .map(|&lo| format!("{:.3}", bucket_mean(runs, *w, lo)))
                .collect();
            println!("| {rate} | {name} | {} |", cells.join(" | "));
        }
    }
    println!();
    for ((rate, _), runs) in rates.iter().zip(&all) {
        let mut counts: Vec<(Method, usize)> = Vec::new();
        let (mut est, mut n) = (0.0, 0usize);
        for e in runs {
            for &(m, c) in &e.methods {
                match counts.iter_mut().find(|(x, _)| *x == m) {
                    Some(x) => x.1 += c,
                    None => counts.push((m, c)),
                }
            }
            est += e.estimate_error_mm.mean * e.estimate_error_mm.count as f64;
            n += e.estimate_error_mm.count;
        }
        let c: Vec<String> = counts
            .iter()
            .map(|(m, c)| format!("{} {c}", m.name()))
            .collect();
        println!(
            "{rate}: methods chosen {}; |estimated − actual| gap error {:.3} mm (mean over {n} gaps)",
            c.join(", "),
            est / n as f64
        );
    }
    println!(
        "\nPer marker, the mean of the gaps' mean errors (mm), handpose fill / ridge + PCHIP:\n"
    );
    let mut names: Vec<String> = Vec::new();
    for e in all.iter().flatten() {
        for g in &e.gaps {
            if !names.contains(&g.marker) {
                names.push(g.marker.clone());
            }
        }
    }
    names.sort();
    println!("| marker | 100 Hz gaps | 100 Hz | 10 Hz gaps | 10 Hz |");
    println!("|---|---|---|---|---|");
    for m in &names {
        let cells: Vec<String> = all
            .iter()
            .map(|runs| {
                let last = runs[0].baselines.len() - 1;
                let gs: Vec<_> = runs
                    .iter()
                    .flat_map(|e| &e.gaps)
                    .filter(|g| &g.marker == m)
                    .collect();
                let k = gs.len() as f64;
                let fill = gs.iter().map(|g| g.fill_mm).sum::<f64>() / k;
                let base = gs.iter().map(|g| g.baselines_mm[last]).sum::<f64>() / k;
                format!("{} | {fill:.3} / {base:.3}", gs.len())
            })
            .collect();
        println!("| {m} | {} |", cells.join(" | "));
    }
    println!("\n| rate | joint deviation, mean | p95 (seeds' mean) | max | hidden frames |");
    println!("|---|---|---|---|---|");
    for ((rate, _), runs) in rates.iter().zip(&all) {
        let (mut sum, mut n, mut p95, mut max) = (0.0, 0usize, 0.0, 0.0f64);
        for j in runs.iter().filter_map(|e| e.joint_deviation_deg.as_ref()) {
            sum += j.mean * j.count as f64;
            n += j.count;
            p95 += j.p95 / runs.len() as f64;
            max = max.max(j.max);
        }
        println!(
            "| {rate} | {:.3}° | {p95:.2}° | {max:.2}° | {n} |",
            sum / n as f64
        );
    }
    Ok(())
}

/// The `spread[:SETS]` variant: the default fill and ridge + PCHIP at 100 Hz on `sets` sets
/// of ten seeds from `first` (12 unless given), each set's mean (pooled over its hidden
/// frames, all gaps and the gaps whose truth holds no step), then how a set of ten seeds drawn from them
/// spreads (20 000 draws without replacement) and the bootstrap 95 % interval of the
/// expected mean (20 000 resamples of the seeds); the draws are seeded (ChaCha8, 0).
fn spread(
    seq: &MarkerSequence,
    set: &MarkerSet,
    chains: &std::sync::Arc<handpose_fill::FillModel>,
    first: u64,
    sets: u64,
) -> Result<(), String> {
    use rand::{RngExt, SeedableRng};
    // Per seed: (error sum, frames) of the fill and of the best baseline (ridge + PCHIP,
    // the last), over all its gaps and over those with a clean truth.
    let mut per: Vec<[(f64, f64); 4]> = Vec::new();
    for seed in first..first + 10 * sets {
        let e =
            evaluate_offline(seq, set, &with_chains(seed, chains)).map_err(|e| e.to_string())?;
        let sum = |s: &handpose_evaluate::Summary| (s.mean * s.count as f64, s.count as f64);
        let clean = e
            .clean_truth
            .as_ref()
            .ok_or("no clean-truth scores below 50 Hz")?;
        let last = e.baselines.len() - 1;
        per.push([
            sum(&e.fill.error_mm.all),
            sum(&clean.fill_mm),
            sum(&e.baselines[last].error_mm.all),
            sum(&clean.baselines_mm[last]),
        ]);
    }
    let pooled = |idx: &[usize], c: usize| {
        let (s, n) = idx
            .iter()
            .fold((0.0, 0.0), |a, &i| (a.0 + per[i][c].0, a.1 + per[i][c].1));
        s / n
    };
    for (c, what) in [
        (0, "the fill, all gaps"),
        (1, "the fill, the gaps whose truth holds no step"),
        (2, "ridge + PCHIP, all gaps"),
        (3, "ridge + PCHIP, the gaps whose truth holds no step"),
    ] {
        let sets_mean: Vec<String> = (0..sets as usize)
            .map(|k| {
                format!(
                    "{:.4}",
                    pooled(&(10 * k..10 * k + 10).collect::<Vec<_>>(), c)
                )
            })
            .collect();
        let all: Vec<usize> = (0..per.len()).collect();
        println!(
            "100 Hz, {what}: the {} seeds {first}..{} pooled {:.4} mm; the sets of ten: {}",
            per.len(),
            first + per.len() as u64 - 1,
            pooled(&all, c),
            sets_mean.join(" ")
        );
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let mut draws: Vec<f64> = (0..20_000)
            .map(|_| {
                let idx = rand::seq::index::sample(&mut rng, per.len(), 10).into_vec();
                pooled(&idx, c)
            })
            .collect();
        draws.sort_by(f64::total_cmp);
        let mean = draws.iter().sum::<f64>() / draws.len() as f64;
        let sd =
            (draws.iter().map(|d| (d - mean).powi(2)).sum::<f64>() / draws.len() as f64).sqrt();
        let at = |q: f64| draws[((draws.len() - 1) as f64 * q).round() as usize];
        let met = draws.iter().filter(|&&d| d <= 0.3).count() as f64 / draws.len() as f64;
        let mut boot: Vec<f64> = (0..20_000)
            .map(|_| {
                let idx: Vec<usize> = (0..per.len())
                    .map(|_| rng.random_range(0..per.len()))
                    .collect();
                pooled(&idx, c)
            })
            .collect();
        boot.sort_by(f64::total_cmp);
        let b = |q: f64| boot[((boot.len() - 1) as f64 * q).round() as usize];
        println!(
            "  a set of ten drawn from them: mean {mean:.4} sd {sd:.4}, 5–95 % {:.3}–{:.3}, at most 0.3 mm in {:.0} % of draws; the expected mean's bootstrap 95 % interval {:.4}–{:.4}",
            at(0.05),
            at(0.95),
            100.0 * met,
            b(0.025),
            b(0.975)
        );
    }
    Ok(())
}

/// The `shape[:SETS]` variant: at 100 Hz on `sets` sets of ten seeds from `first` (12 unless
/// given), what the default fill's error is made of. Per gap, the error (truth − fill,
/// in the back-of-hand frame) is fitted by a cubic in time (least squares per axis): the mean
/// norm of that part and of the rest, beside the whole. Then the fill's departure from the
/// straight line between the truth's two observed ends (hand frame) is scaled by α (0.8 …
/// 1.2) and rescored, with the least-squares α: whether the fill undershoots (α > 1 would
/// help) or overshoots the motion in its gaps. Gaps at the file's ends, or whose end samples
/// are missing, are left out.
fn shape(
    seq: &MarkerSequence,
    set: &MarkerSet,
    chains: &std::sync::Arc<handpose_fill::FillModel>,
    first: u64,
    sets: u64,
) -> Result<(), String> {
    let (_, truth) = handpose_fill::set_samples(seq, set);
    let frames_of =
        handpose_evaluate::HandFrames::from_palm(&truth, &handpose_fill::split_markers(set).0);
    let names: Vec<&str> = set.markers.iter().map(|m| m.name.as_str()).collect();
    let alphas = [0.8, 0.9, 0.95, 1.0, 1.05, 1.1, 1.2];
    let (mut whole, mut smooth, mut rest, mut frames) = (0.0, 0.0, 0.0, 0usize);
    let mut scaled = [0.0; 7];
    let (mut de, mut dd) = (0.0, 0.0);
    for seed in first..first + 10 * sets {
        let e =
            evaluate_offline(seq, set, &with_chains(seed, chains)).map_err(|e| e.to_string())?;
        for g in &e.gaps {
            let Some(c) = names.iter().position(|n| *n == g.marker) else {
                continue;
            };
            // The truth in the hand frame.
            let at = |k: usize| {
                truth
                    .get(k)
                    .and_then(|r| r[c])
                    .map(|p| frames_of.to_hand(k, p))
            };
            let (Some(a), Some(b)) = (g.start.checked_sub(1).and_then(at), at(g.start + g.len))
            else {
                continue;
            };
            let rows: Option<Vec<(DVec3, DVec3, DVec3)>> = (0..g.len)
                .map(|j| {
                    let w = (j + 1) as f64 / (g.len + 1) as f64;
                    let fill =
                        frames_of.to_hand(g.start + j, g.positions.get(j).copied().flatten()?);
                    let t = at(g.start + j)?;
                    Some((t - fill, fill - a.lerp(b, w), t))
                })
                .collect();
            let Some(rows) = rows else { continue };
            // The error's cubic-in-time part (fewer terms for a short gap).
            let terms = 4.min(g.len - 1).max(1);
            let x = |j: usize| 2.0 * j as f64 / (g.len - 1).max(1) as f64 - 1.0;
            let v = nalgebra::DMatrix::from_fn(g.len, terms, |j, p| x(j).powi(p as i32));
            let y = nalgebra::DMatrix::from_fn(g.len, 3, |j, i| rows[j].0[i]);
            let fit = v.clone().svd(true, true).solve(&y, 1e-12)?;
            let part = &v * fit;
            for (j, (err, dev, _)) in rows.iter().enumerate() {
                let p = DVec3::new(part[(j, 0)], part[(j, 1)], part[(j, 2)]);
                whole += err.length();
                smooth += p.length();
                rest += (*err - p).length();
                for (s, &al) in scaled.iter_mut().zip(&alphas) {
                    *s += (*err - (al - 1.0) * *dev).length();
                }
                de += dev.dot(*err);
                dd += dev.length_squared();
            }
            frames += rows.len();
        }
    }
    let n = frames.max(1) as f64;
    println!(
        "seeds {first}..{}, 100 Hz, {frames} hidden frames: the fill's error {:.4} mm, its cubic-in-time part per gap {:.4}, the rest {:.4}",
        first + 10 * sets - 1,
        whole / n,
        smooth / n,
        rest / n
    );
    let line: Vec<String> = alphas
        .iter()
        .zip(&scaled)
        .map(|(a, s)| format!("{a}: {:.4}", s / n))
        .collect();
    println!(
        "the fill's departure from the straight line between the ends scaled by α: {}; least-squares α {:.4}",
        line.join(", "),
        1.0 + de / dd
    );
    Ok(())
}

/// `evaluate`'s default options for `seed`, the fill given the model's `chains`.
fn with_chains(seed: u64, chains: &std::sync::Arc<handpose_fill::FillModel>) -> EvalOptions {
    EvalOptions {
        seed,
        fill: FillParams {
            model: Some(chains.clone()),
            ..FillParams::default()
        },
        ..EvalOptions::default()
    }
}

/// The SETS of a `NAME[:SETS]` variant `spec` (`rest`: what follows NAME), `default`
/// without it.
fn sets_of(spec: &str, rest: &str, default: u64) -> Result<u64, String> {
    match rest.trim_start_matches(':') {
        "" => Ok(default),
        n => n.parse().map_err(|e| format!("{spec}: {e}")),
    }
}

/// The `palm[:SETS]` variant: gaps on the back-of-hand (palm) markers, which
/// `evaluate`'s protocol never hides. Per seed of `sets` sets of ten from `first` (2 unless
/// given), 20 gaps on random palm markers at 100 Hz (3–30 and 31–100 frames) and at 10 Hz
/// (3–10 frames, up to the fill's 1 s), placed as `evaluate` places its gaps
/// ([`handpose_evaluate::inject_gaps`]), the file filled as `handpose fill` fills it, its
/// mean error over the hidden samples beside linear interpolation and the natural cubic
/// spline of the marker's own world path through 5 seen frames either side.
fn palm(
    seq: &MarkerSequence,
    set: &MarkerSet,
    chains: &std::sync::Arc<handpose_fill::FillModel>,
    first: u64,
    sets: u64,
) -> Result<(), String> {
    use rand::SeedableRng;
    let params = FillParams {
        model: Some(chains.clone()),
        ..FillParams::default()
    };
    let palm_markers = handpose_fill::split_markers(set).0;
    for (decimate, lens) in [(1, 3..=30), (1, 31..=100), (10, 3..=10)] {
        let sampled = seq.decimate(decimate).map_err(|e| e.to_string())?;
        let (columns, truth) = handpose_fill::set_samples(&sampled, set);
        let mut sums = [0.0; 3];
        let mut n = 0usize;
        for seed in first..first + 10 * sets {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let gaps = handpose_evaluate::inject_gaps(
                &truth,
                &palm_markers,
                20,
                *lens.start(),
                *lens.end(),
                &mut rng,
            );
            let mut gapped = sampled.clone();
            for g in &gaps {
                let c = columns[g.marker].ok_or("a palm marker is not in the file")?;
                for k in g.frames() {
                    gapped
                        .set_sample(k, c, None, false)
                        .map_err(|e| e.to_string())?;
                }
            }
            let filled = handpose_fill::fill(&gapped, set, &params).map_err(|e| e.to_string())?;
            let hidden = handpose_evaluate::apply_gaps(&truth, &gaps);
            for g in &gaps {
                let c = columns[g.marker].ok_or("a palm marker is not in the file")?;
                let seen = |k: usize| hidden[k][g.marker];
                let (Some(a), Some(b)) = (seen(g.start - 1), seen(g.end())) else {
                    continue;
                };
                let knots: Vec<usize> = (0..g.start)
                    .rev()
                    .take_while(|&k| seen(k).is_some())
                    .take(5)
                    .chain(
                        (g.end()..truth.len())
                            .take_while(|&k| seen(k).is_some())
                            .take(5),
                    )
                    .collect();
                let mut knots = knots;
                knots.sort_unstable();
                let ts: Vec<f64> = knots.iter().map(|&k| k as f64).collect();
                let ps: Vec<DVec3> = knots.iter().filter_map(|&k| seen(k)).collect();
                let spline = handpose_fill::interp::spline3(&ts, &ps).ok_or("no spline")?;
                for (j, k) in g.frames().enumerate() {
                    let t = truth[k][g.marker].ok_or("no truth")?;
                    let f = filled.sequence.frame(k)[c].map(DVec3::from_array);
                    let w = (j + 1) as f64 / (g.len + 1) as f64;
                    sums[0] += f.map_or(f64::NAN, |f| (f - t).length());
                    sums[1] += (a.lerp(b, w) - t).length();
                    sums[2] += (spline.eval(k as f64) - t).length();
                    n += 1;
                }
            }
        }
        let m = |i: usize| sums[i] / n.max(1) as f64;
        println!(
            "palm gaps, {} Hz, {}–{} frames, seeds {first}..{}, {n} hidden samples: fill {:.4} mm, linear {:.4}, cubic spline (world) {:.4}",
            sampled.rate_hz(),
            lens.start(),
            lens.end(),
            first + 10 * sets - 1,
            m(0),
            m(1),
            m(2)
        );
    }
    Ok(())
}

/// The `members[:VARIANT]` variant: per gap of the 10 seeds at 100 Hz, one tab-separated
/// line (seed, marker, kind, first frame, length, whether its truth holds a step, the
/// fill's error, then per member of the mix `method:error:stretch error:estimate:weight:`
/// and its offset from the truth per hidden frame, `x,y,z;…`).
fn members(runs: &[OfflineEvaluation], seq: &MarkerSequence, set: &MarkerSet) {
    let (_, truth) = handpose_fill::set_samples(seq, set);
    let names: Vec<&str> = set.markers.iter().map(|m| m.name.as_str()).collect();
    for e in runs {
        for g in &e.gaps {
            let stepped = g.truth_step == Some(true);
            let cols: Vec<String> = g
                .members
                .iter()
                .map(|s| {
                    let m = &s.member;
                    // Per hidden frame, the member's offset from the truth.
                    let col = names.iter().position(|n| *n == g.marker);
                    let offsets: Vec<String> = m
                        .positions
                        .iter()
                        .enumerate()
                        .map(|(j, p)| match col.and_then(|c| truth[g.start + j][c]) {
                            Some(t) => {
                                let d = *p - t;
                                format!("{:.4},{:.4},{:.4}", d.x, d.y, d.z)
                            }
                            None => "nan,nan,nan".into(),
                        })
                        .collect();
                    format!(
                        "{}:{:.5}:{:.5}:{:.5}:{:.5}:{}",
                        m.method.name(),
                        s.fill_mm,
                        m.stretch_mm,
                        m.estimate_mm,
                        m.weight,
                        offsets.join(";")
                    )
                })
                .collect();
            println!(
                "{}\t{}\t{:?}\t{}\t{}\t{}\t{:.5}\t{}",
                e.seed,
                g.marker,
                g.kind,
                g.start,
                g.len,
                stepped,
                g.fill_mm,
                cols.join("\t")
            );
        }
    }
}

/// The mean error over the runs' gaps whose truth holds no reconstruction step (the fill:
/// `None`; `OfflineEvaluation::clean_truth`), pooled over their frames, and the share of the
/// hidden frames left out; `None` when the runs do not score them.
fn clean_mean(runs: &[OfflineEvaluation], which: Option<usize>) -> Option<(f64, f64)> {
    let (mut sum, mut n, mut kept, mut hidden) = (0.0, 0usize, 0usize, 0usize);
    for e in runs {
        let c = e.clean_truth.as_ref()?;
        let s = match which {
            None => &c.fill_mm,
            Some(b) => &c.baselines_mm[b],
        };
        sum += s.mean * s.count as f64;
        n += s.count;
        kept += c.fill_mm.count;
        hidden += e.fill.error_mm.all.count;
    }
    Some((
        sum / n.max(1) as f64,
        1.0 - kept as f64 / hidden.max(1) as f64,
    ))
}

/// Mean error of bucket `lo` over the runs' hidden frames (the fill: `None`).
fn bucket_mean(runs: &[OfflineEvaluation], which: Option<usize>, lo: usize) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for e in runs {
        let g = match which {
            None => &e.fill.error_mm,
            Some(b) => &e.baselines[b].error_mm,
        };
        if let Some(b) = g.buckets.iter().find(|b| b.min_len == lo) {
            sum += b.error_mm.mean * b.error_mm.count as f64;
            n += b.error_mm.count;
        }
    }
    sum / n as f64
}

/// The evaluation of the 10 seeds with some parameters: `run(params, decimate, tracked)`.
type Run<'a> = &'a dyn Fn(&FillParams, usize, bool) -> Result<Vec<OfflineEvaluation>, String>;

/// One gap's fill by one method: marker, first frame, length, error, estimated error (mm),
/// whether its truth holds a reconstruction step ([`OfflineGap::truth_step`]).
type GapRow = (String, usize, usize, f64, f64, bool);

/// The `oracle` variant (see the crate documentation).
fn oracle(run: Run<'_>) -> Result<(), String> {
    let mut methods: Vec<Option<Method>> = vec![None];
    methods.extend(Method::ALL.iter().map(|&m| Some(m)));
    // Per method (None: the default mix), per gap of the 10 seeds: (marker, start, len,
    // error, estimated error).
    let mut per: Vec<Vec<GapRow>> = Vec::new();
    for m in &methods {
        let p = FillParams {
            method: *m,
            ..FillParams::default()
        };
        let runs = run(&p, 1, false)?;
        per.push(
            runs.iter()
                .flat_map(|e| &e.gaps)
                .map(|g| {
                    let est = g.estimated_error_mm.unwrap_or(f64::NAN);
                    (
                        g.marker.clone(),
                        g.start,
                        g.len,
                        g.fill_mm,
                        est,
                        g.truth_step == Some(true),
                    )
                })
                .collect(),
        );
    }
    let name = |m: &Option<Method>| m.map_or("the mix (default)", Method::name);
    let frames: f64 = per[0].iter().map(|g| g.2 as f64).sum();
    for (m, v) in methods.iter().zip(&per) {
        let done = v.iter().filter(|g| g.3.is_finite());
        let s: f64 = done.clone().map(|g| g.3 * g.2 as f64).sum();
        let f: f64 = done.clone().map(|g| g.2 as f64).sum();
        let mix_there: f64 = v
            .iter()
            .zip(&per[0])
            .filter(|(g, _)| g.3.is_finite())
            .map(|(_, d)| d.3 * d.2 as f64)
            .sum();
        println!(
            "100 Hz {:<20} mean {:.4} mm over the {} of {} gaps it can fill (the mix there {:.4})",
            name(m),
            s / f.max(1.0),
            done.count(),
            v.len(),
            mix_there / f.max(1.0)
        );
    }
    let (mut best, mut picked) = (0.0, 0.0);
    for j in 0..per[0].len() {
        let l = per[0][j].2 as f64;
        let single = (1..per.len()).filter(|&i| per[i][j].3.is_finite());
        let b = single
            .clone()
            .map(|i| per[i][j].3)
            .fold(per[0][j].3, f64::min);
        let pick = single
            .filter(|&i| per[i][j].4.is_finite())
            .min_by(|&a, &b| per[a][j].4.total_cmp(&per[b][j].4))
            .map_or(per[0][j].3, |i| per[i][j].3);
        best += b * l;
        picked += pick * l;
    }
    println!(
        "100 Hz best single method per gap (oracle): mean {:.4} mm; the least estimated error per gap: {:.4} mm",
        best / frames,
        picked / frames
    );
    // The gaps whose truth has a step of the recording in it or at its end.
    let stepped = |g: &GapRow| g.5;
    let (mut n_in, mut frames_in, mut err_in, mut err_all) = (0, 0.0, 0.0, 0.0);
    for g in &per[0] {
        err_all += g.3 * g.2 as f64;
        if stepped(g) {
            n_in += 1;
            frames_in += g.2 as f64;
            err_in += g.3 * g.2 as f64;
        }
    }
    println!(
        "{n_in} of {} gaps hold a one-frame step > {TRUTH_STEP_MM} mm of the recorded distance between the marker and its digit's other marker (in the gap or at its end): {:.0} % of the mix's error; the mix there {:.3} mm, on the other gaps {:.3} mm",
        per[0].len(),
        100.0 * err_in / err_all.max(1e-12),
        err_in / frames_in.max(1.0),
        (err_all - err_in) / (frames - frames_in).max(1.0)
    );
    let mut order: Vec<usize> = (0..per[0].len()).collect();
    let cost = |j: usize| per[0][j].3 * per[0][j].2 as f64;
    order.sort_by(|&a, &b| cost(b).total_cmp(&cost(a)));
    let total: f64 = (0..per[0].len()).map(cost).sum();
    let top: f64 = order.iter().take(25).map(|&j| cost(j)).sum();
    println!(
        "the 25 worst gaps hold {:.0} % of the error; error / estimate mm, columns: {}",
        100.0 * top / total,
        methods.iter().map(name).collect::<Vec<_>>().join(", ")
    );
    for &j in order.iter().take(25) {
        let g = &per[0][j];
        let cols: Vec<String> = per
            .iter()
            .map(|v| format!("{:.2}/{:.2}", v[j].3, v[j].4))
            .collect();
        println!("{:<14} {:>5} {:>2}  {}", g.0, g.1, g.2, cols.join("  "));
    }
    Ok(())
}
