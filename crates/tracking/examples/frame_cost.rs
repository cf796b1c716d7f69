//! The benches' per-frame work (crates/tracking/benches/tracking.rs) for a fixed number of
//! frames, so that instruction counts compare: one pass through the 2000-frame recording.
//!
//! ```sh
//! valgrind --tool=callgrind --toggle-collect='*Tracker*push_*' \
//!     target/release/examples/frame_cost labeled|tips|unlabeled [frames]
//! ```

#[path = "../benches/runner/mod.rs"]
mod runner;

use handpose_tracking::TrackerParams;
use runner::{Runner, recording};

fn main() {
    let which = std::env::args().nth(1).unwrap_or_else(|| "labeled".into());
    let frames: usize = std::env::args()
        .nth(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1999);
    let d = TrackerParams::default;
    let mut r = match which.as_str() {
        "labeled" => Runner::new(recording("glove13", 0), false, d()),
        "tips" => Runner::new(
            recording("glove13", 0),
            false,
            TrackerParams {
                fit_link_markers: false,
                ..d()
            },
        ),
        "unlabeled" => Runner::new(recording("glove13", 7), true, d()),
        _ => {
            eprintln!("frame_cost: expected labeled, tips or unlabeled, got {which:?}");
            std::process::exit(2);
        }
    };
    for _ in 0..frames {
        r.step();
    }
    println!("{which}: {frames} frames after the first");
}
