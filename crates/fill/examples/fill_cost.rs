//! The fill's own cost on a recording, with and without the model's chains
//! ([`handpose_fill::FillParams::model`]): the fill alone, reading and writing excluded.
//!
//! ```text
//! cargo run --release -p handpose-fill --example fill_cost -- RECORDING MODEL.json [REPEATS] [with|without]
//! ```
//!
//! The last argument runs one of the two only (e.g. under `perf stat`).

use std::path::Path;
use std::sync::Arc;
use std::time::Instant;

use handpose_fill::{FillModel, FillParams, fill};
use handpose_kinematics::MarkerSet;
use handpose_markers::MarkerSequence;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 2 {
        return Err("usage: fill_cost RECORDING MODEL.json [REPEATS]".into());
    }
    let seq: MarkerSequence = handpose_io::read_markers(Path::new(&args[0]))?;
    let f = handpose_io::model_json::read_model(Path::new(&args[1]))?;
    let set = match f.markerset {
        Some(s) => s,
        None => MarkerSet::builtin("glove13")?,
    };
    let repeats: usize = args.get(2).map_or(Ok(5), |s| s.parse())?;
    let chains = Arc::new(FillModel::new(&f.model, &set)?);
    let only = args.get(3).map(String::as_str);
    for (name, model) in [
        ("without the model", None),
        ("with the model", Some(chains)),
    ] {
        if only.is_some_and(|o| name.split(' ').next() != Some(o)) {
            continue;
        }
        let params = FillParams {
            model,
            ..FillParams::default()
        };
        let mut times = Vec::new();
        let mut filled = 0;
        for _ in 0..repeats {
            let t = Instant::now();
            let out = fill(&seq, &set, &params)?;
            times.push(t.elapsed().as_secs_f64() * 1e3);
            filled = out.filled();
        }
        times.sort_by(f64::total_cmp);
        println!(
            "{name}: {filled} gaps filled, wall min {:.1} ms, median {:.1} ms",
            times[0],
            times[times.len() / 2]
        );
    }
    Ok(())
}
