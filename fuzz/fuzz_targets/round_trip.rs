//! Read -> write -> read is the identity: the first byte picks the format
//! (0 C3D, 1 TSV, 2 TRC, 3 long CSV), the rest is the file. Whatever reads
//! is written in the same format and must read back with the same names,
//! samples and computed flags (C3D: after one float write, which rounds the
//! coordinates to f32, a second trip is exact), and rate.
#![no_main]
use handpose_io::{Format, ReadOptions, read_marker_file_from};
use handpose_markers::MarkerSequence;
use libfuzzer_sys::fuzz_target;

fn flags(s: &MarkerSequence) -> Vec<bool> {
    (0..s.frame_count())
        .flat_map(|f| (0..s.marker_count()).map(move |m| s.is_computed(f, m)))
        .collect()
}

fn encode(seq: &MarkerSequence, format: Format, meta: &handpose_io::Metadata) -> Option<Vec<u8>> {
    let mut out = Vec::new();
    let ok = match format {
        Format::C3d => {
            let extras = match meta {
                handpose_io::Metadata::C3d(x) => Some(x.as_ref()),
                _ => None,
            };
            match handpose_io::c3d::encode_with(seq, &Default::default(), extras) {
                Ok((b, _)) => {
                    out = b;
                    true
                }
                Err(_) => false,
            }
        }
        Format::Tsv => {
            let h = match meta {
                handpose_io::Metadata::Tsv(h) => Some(h.as_slice()),
                _ => None,
            };
            handpose_io::tsv::write_with_header(&mut out, seq, h).is_ok()
        }
        Format::Trc => handpose_io::trc::write(&mut out, seq, "f.trc").is_ok(),
        Format::Csv => handpose_io::csv_long::write(&mut out, seq).is_ok(),
    };
    ok.then_some(out)
}

fn same(a: &MarkerSequence, b: &MarkerSequence, format: Format) {
    assert_eq!(a.names(), b.names());
    assert_eq!(a.samples(), b.samples());
    assert_eq!(flags(a), flags(b));
    let rel = ((a.rate_hz() - b.rate_hz()) / a.rate_hz()).abs();
    assert!(
        rel <= 1e-9 || (format == Format::C3d && a.rate_hz() as f32 == b.rate_hz() as f32),
        "rate {} vs {}",
        a.rate_hz(),
        b.rate_hz()
    );
}

fuzz_target!(|data: &[u8]| {
    let Some((&which, bytes)) = data.split_first() else {
        return;
    };
    let format = [Format::C3d, Format::Tsv, Format::Trc, Format::Csv][usize::from(which % 4)];
    let opts = ReadOptions::default();
    let Ok(first) = read_marker_file_from(bytes, format, &opts) else {
        return;
    };
    let Some(b1) = encode(&first.sequence, format, &first.metadata) else {
        return;
    };
    let second = read_marker_file_from(&b1, format, &opts).expect("what we write reads back");
    if format == Format::C3d {
        // C3D stores f32 (and may have been integer): compare the next trip exactly.
        let b2 = encode(&second.sequence, format, &second.metadata).expect("writes again");
        let third = read_marker_file_from(&b2, format, &opts).expect("reads again");
        same(&second.sequence, &third.sequence, format);
        assert_eq!(first.sequence.names(), second.sequence.names());
        // The first write stores each coordinate as the nearest f32.
        let rounded: Vec<_> = first
            .sequence
            .samples()
            .iter()
            .map(|s| s.map(|p| p.map(|v| f64::from(v as f32))))
            .collect();
        assert_eq!(rounded, second.sequence.samples());
        assert_eq!(flags(&first.sequence), flags(&second.sequence));
    } else {
        same(&first.sequence, &second.sequence, format);
    }
});
