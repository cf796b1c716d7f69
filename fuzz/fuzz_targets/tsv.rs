//! The tsv reader (through the format dispatch, with its plausibility checks) on
//! arbitrary bytes: never panics.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = handpose_io::read_marker_file_from(
        data,
        handpose_io::Format::Tsv,
        &handpose_io::ReadOptions::default(),
    );
});
