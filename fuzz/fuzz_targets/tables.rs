//! The result-table readers (`joints.csv`, `markers.csv`) on arbitrary
//! bytes (first byte chooses): never panic; a table that reads writes and
//! reads back the same.
#![no_main]
use handpose_io::tables::{JointTable, MarkerTable};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&which, bytes)) = data.split_first() else {
        return;
    };
    if which % 2 == 0 {
        if let Ok(t) = JointTable::parse(bytes) {
            let mut out = Vec::new();
            if t.write(&mut out).is_ok() {
                let back = JointTable::parse(&out).expect("a written joints.csv reads back");
                assert_eq!(back.names, t.names);
                assert_eq!(back.rows.len(), t.rows.len());
            }
        }
    } else if let Ok(t) = MarkerTable::parse(bytes) {
        let mut out = Vec::new();
        if t.write(&mut out).is_ok() {
            let back = MarkerTable::parse(&out).expect("a written markers.csv reads back");
            assert_eq!(back.names, t.names);
            assert_eq!(back.frames, t.frames);
        }
    }
});
