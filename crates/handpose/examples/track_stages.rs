//! Times each stage of `handpose track`'s job on one marker file, one after the other on
//! one thread (median of `RUNS` runs): reading, tracking, the report, the filled markers and
//! each output file rendered in memory, then each written through the staged writers.
//!
//! ```sh
//! cargo run --release -p handpose --example track_stages -- REC.tsv MODEL.json [--unlabeled]
//! ```

use std::path::Path;
use std::time::Instant;

use handpose::pipeline::{self, TrackOptions};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn time<T>(label: &str, runs: usize, mut f: impl FnMut() -> T) -> T {
    let mut out = None;
    let mut ts = Vec::new();
    for _ in 0..runs {
        let t = Instant::now();
        out = Some(f());
        ts.push(t.elapsed().as_secs_f64() * 1e3);
    }
    println!("{label:40} {:8.2} ms", median(ts));
    out.expect("at least one run")
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        return Err("usage: track_stages REC MODEL.json [--unlabeled]".into());
    }
    let runs = 5;
    let input = Path::new(&args[1]);
    let unlabeled = args.iter().any(|a| a == "--unlabeled");
    let (model, model_set) = time("load model", runs, || {
        pipeline::load_model(Path::new(&args[2]))
    })?;
    let file = time("read marker file", runs, || {
        pipeline::load_marker_file(input, None)
    })?;
    let seq = time("strip prefixes", runs, || {
        pipeline::strip_prefixes(&file.sequence)
    });
    let set = pipeline::choose_track_markerset(None, model_set.as_ref(), seq.names())?.set;
    let opts = TrackOptions {
        unlabeled,
        ..TrackOptions::default()
    };
    let tracked = time("track", runs, || {
        pipeline::track(&seq, &model, &set, &opts, &mut |_| {})
    })?;
    let report = time("report", runs, || pipeline::report(&tracked, &seq));
    let filled = time("filled sequence", runs, || {
        pipeline::filled_sequence(&tracked, &seq)
            .and_then(|f| Ok(f.with_names(file.sequence.names().to_vec())?))
    })?;
    let mut buf = Vec::new();
    time("joints.csv (table + text)", runs, || {
        buf.clear();
        pipeline::joint_table(&tracked).write(&mut buf)
    })?;
    time("joints.mot (table + text)", runs, || {
        buf.clear();
        pipeline::mot_table(&tracked).write(&mut buf)
    })?;
    time("markers.csv (table + text)", runs, || {
        buf.clear();
        pipeline::marker_table(&tracked).write(&mut buf)
    })?;
    let hand = time("Hand::new", runs, || {
        handpose::kinematics::Hand::new(tracked.hand.model().clone())
    })?;
    let postures: Vec<_> = tracked.estimates.iter().map(|e| e.posture).collect();
    time("pose.bvh (text)", runs, || {
        handpose::io::bvh::to_bvh_string(&hand, &postures, tracked.rate_hz)
    })?;
    time("markers_filled.tsv (text)", runs, || {
        buf.clear();
        handpose::io::tsv::write(&mut buf, &filled)
    })?;
    let dir = tempfile_dir()?;
    for name in pipeline::TRACK_FILES {
        let path = dir.join(name);
        let title = "fit error e(j)";
        let views = pipeline::posture_views(
            &hand,
            &tracked,
            &pipeline::posture_frames(&tracked.estimates),
        );
        time(
            &format!("write {name}"),
            runs,
            || -> Result<(), Box<dyn std::error::Error>> {
                match name {
                    "joints.csv" => pipeline::joint_table(&tracked).write_file(&path)?,
                    "joints.mot" => pipeline::mot_table(&tracked).write_file(&path)?,
                    "markers.csv" => pipeline::marker_table(&tracked).write_file(&path)?,
                    "report.json" => handpose::io::report_json::write(&path, &report)?,
                    "pose.bvh" => {
                        handpose::io::bvh::write_bvh(&path, &hand, &postures, tracked.rate_hz)?
                    }
                    "fit_error.png" | "fit_error.svg" => {
                        pipeline::fit_error_plot(&path, &tracked, title)?
                    }
                    _ => handpose::plot::posture_views(&path, &views)?,
                }
                Ok(())
            },
        )
        .map_err(|e| e.to_string())?;
    }
    let ext = handpose::io::Format::from_path(input).map_or("csv", |f| f.extension());
    let path = dir.join(format!("markers_filled.{ext}"));
    time("write markers_filled", runs, || {
        handpose::io::write_marker_file(
            &path,
            &filled,
            &file.metadata,
            &handpose::io::c3d::WriteOptions::default(),
        )
    })?;
    let mut report = report;
    time("write_track_outputs (all, parallel)", runs, || {
        pipeline::write_track_outputs(
            &dir.join("all"),
            &tracked,
            &mut report,
            &filled,
            &file.metadata,
            handpose::io::Format::from_path(input).unwrap_or(handpose::io::Format::Csv),
        )
    })?;
    std::fs::remove_dir_all(&dir)?;
    Ok(())
}

fn tempfile_dir() -> std::io::Result<std::path::PathBuf> {
    let d = std::env::temp_dir().join(format!("track_stages_{}", std::process::id()));
    std::fs::create_dir_all(&d)?;
    Ok(d)
}
