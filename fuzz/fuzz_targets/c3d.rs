//! The C3D reader on arbitrary bytes: never panics, and its result converts to
//! a marker sequence or a clear error.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(f) = handpose_io::c3d::read(data) {
        let _ = f.warnings();
        if let Ok(seq) = f.to_sequence(None) {
            if f.point_count() > 0 {
                assert_eq!(seq.frame_count(), f.frame_count);
            }
            let _ = f.into_extras();
        }
    }
});
