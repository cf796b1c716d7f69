//! The marker-set RON reader on arbitrary text: never panics.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = handpose_io::markerset::parse(text, handpose_io::markerset::Syntax::Ron);
    }
});
