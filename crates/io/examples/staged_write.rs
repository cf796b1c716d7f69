//! Times `atomic::write_dir_atomically` of the track job's ten output files at their sizes
//! for the real recording (docs/benchmarks.md, session 9): the file system's share of the
//! job (writes, syncs, renames, freeing the replaced files) without its computing.
//!
//! `cargo run --release -p handpose-io --example staged_write -- DIR [RUNS]`: writes the
//! set into `DIR` `RUNS` times (default 9; every run after the first replaces the previous
//! run's files, as a repeated `handpose track -o DIR` does), from two threads like the
//! job's two cores; six files through `write_atomically`, four by path (the plots'
//! writers). Prints each run's wall time and the median.

use std::path::Path;
use std::time::Instant;

use handpose_io::atomic::write_dir_atomically;
use handpose_io::{IoError, write_atomically};

/// The files of `handpose track REC -o DIR` for the real recording, with their sizes, and
/// whether the job writes them through `write_atomically` (else by path).
const FILES: [(&str, usize, bool); 10] = [
    ("joints.csv", 2_992_331, true),
    ("joints.mot", 2_982_316, true),
    ("markers.csv", 4_268_247, true),
    ("report.json", 4_505, true),
    ("pose.bvh", 5_836_345, true),
    ("fit_error.png", 75_045, false),
    ("fit_error.svg", 107_506, false),
    ("posture.png", 288_749, false),
    ("posture.svg", 86_565, false),
    ("markers_filled.tsv", 3_090_827, true),
];

fn write_set(dir: &Path, run: usize) -> Result<(), IoError> {
    write_dir_atomically(dir, |stage| -> Result<Vec<String>, IoError> {
        std::thread::scope(|s| -> Result<(), IoError> {
            let half = |parity: usize| {
                FILES
                    .iter()
                    .enumerate()
                    .filter(|(i, _)| i % 2 == parity)
                    .try_for_each(|(_, &(name, size, atomic))| {
                        let bytes = vec![b'0' + (run % 10) as u8; size];
                        let path = stage.join(name);
                        if atomic {
                            write_atomically(&path, |w| {
                                bytes.chunks(4096).try_for_each(|c| w.write_all(c))
                            })
                        } else {
                            std::fs::write(&path, &bytes)
                                .map_err(|error| IoError::Io { path, error })
                        }
                    })
            };
            let other = s.spawn(move || half(1));
            half(0)?;
            other.join().expect("writer thread")
        })?;
        Ok(FILES.iter().map(|f| f.0.to_string()).collect())
    })
    .map(|_| ())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let dir = Path::new(args.get(1).ok_or("usage: staged_write DIR [RUNS]")?);
    let runs: usize = args.get(2).map_or(Ok(9), |r| r.parse())?;
    let mut times = Vec::with_capacity(runs);
    for run in 0..runs {
        let t = Instant::now();
        write_set(dir, run)?;
        let ms = t.elapsed().as_secs_f64() * 1e3;
        println!("run {run}: {ms:.1} ms");
        times.push(ms);
    }
    // The first run may create the files; the median is of the replacing runs.
    let mut replacing = times[1.min(times.len() - 1)..].to_vec();
    replacing.sort_by(f64::total_cmp);
    println!(
        "median of the replacing runs: {:.1} ms",
        replacing[replacing.len() / 2]
    );
    Ok(())
}
