//! Bad input: the `tests/bad/` corpus (each file's expected error, or the
//! correct read, in `tests/bad/expected.txt`, each within 1 s) and property tests feeding arbitrary and mutated
//! files to every reader (no panic, no runaway allocation).

use std::collections::BTreeMap;
use std::path::Path;

use handpose_io::tables::{JointTable, MarkerTable};
use handpose_io::{Format, IoError, ReadOptions, c3d, csv_long, read_markers, read_markers_from};
use handpose_io::{trc, tsv};
use handpose_markers::MarkerSequence;
use proptest::prelude::*;

const BAD: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/bad");

fn expected() -> BTreeMap<String, String> {
    std::fs::read_to_string(Path::new(BAD).join("expected.txt"))
        .unwrap()
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let (f, m) = l.split_once('\t').expect("file<TAB>message");
            (f.to_string(), m.to_string())
        })
        .collect()
}

/// The one helper: reading `file` fails with an error naming the file and containing `message`.
fn check_bad(file: &Path, message: &str) {
    let e = match read_markers(file) {
        Ok(s) => panic!(
            "{}: read {} frames, expected an error",
            file.display(),
            s.frame_count()
        ),
        Err(e) => e,
    };
    let text = e.to_string();
    assert_eq!(e.path(), file);
    let (path_part, rest) = text.split_once(": ").unwrap();
    assert!(
        path_part.ends_with(file.file_name().unwrap().to_str().unwrap()),
        "{text}"
    );
    assert!(
        rest.contains(message),
        "{}:\n  got      {rest}\n  expected {message}",
        file.display()
    );
    assert!(!text.contains('\n'), "one line: {text}");
    // Lowercase messages (after the path and position).
    let first = rest.trim_start_matches(|c: char| !c.is_alphabetic());
    let first = first.split(": ").last().unwrap_or(first);
    assert!(
        !first.starts_with(char::is_uppercase)
            || first
                .split(' ')
                .next()
                .is_some_and(|w| w.chars().all(|c| !c.is_lowercase())),
        "{text}"
    );
}

/// A file of the corpus that must read correctly: `summary` is
/// `F frames, M markers` then, separated by `; `, each warning the reader gives
/// and `sample FRAME MARKER X Y Z` checks.
fn check_read(file: &Path, summary: &str) {
    let f = handpose_io::read_marker_file(file, &ReadOptions::default())
        .unwrap_or_else(|e| panic!("{}: expected a read, got {e}", file.display()));
    let mut parts = summary.split("; ");
    let counts = format!(
        "{} frames, {} markers",
        f.sequence.frame_count(),
        f.sequence.marker_count()
    );
    assert_eq!(parts.next(), Some(counts.as_str()), "{}", file.display());
    let mut warnings = Vec::new();
    for p in parts {
        if let Some(w) = p.strip_prefix("warning: ") {
            warnings.push(w.to_string());
        } else if let Some(s) = p.strip_prefix("sample ") {
            let v: Vec<f64> = s.split(' ').map(|x| x.parse().unwrap()).collect();
            let got = f.sequence.sample(v[0] as usize, v[1] as usize);
            assert_eq!(got, Some([v[2], v[3], v[4]]), "{}: {p}", file.display());
        } else {
            panic!("unknown check {p:?} in expected.txt");
        }
    }
    assert_eq!(f.warnings, warnings, "{}", file.display());
}

#[test]
fn bad_corpus_gives_the_expected_errors() {
    let want = expected();
    let mut seen = 0;
    for entry in std::fs::read_dir(BAD).unwrap() {
        let path = entry.unwrap().path();
        let name = path.file_name().unwrap().to_str().unwrap().to_string();
        if name == "expected.txt" {
            continue;
        }
        let message = want
            .get(&name)
            .unwrap_or_else(|| panic!("{name} has no line in tests/bad/expected.txt"));
        let start = std::time::Instant::now();
        match message.strip_prefix("ok: ") {
            Some(summary) => check_read(&path, summary),
            None => check_bad(&path, message),
        }
        let took = start.elapsed();
        assert!(
            took < std::time::Duration::from_secs(1),
            "{name} took {took:?} (at most 1 s per bad input)"
        );
        seen += 1;
    }
    assert_eq!(seen, want.len(), "expected.txt names files that are absent");
}

#[test]
fn missing_file_is_an_io_error_with_path() {
    let e = read_markers(Path::new("/no/such/file.tsv")).unwrap_err();
    assert!(matches!(e, IoError::Io { .. }));
    assert!(e.to_string().starts_with("/no/such/file.tsv: "), "{e}");
}

/// A directory given where a marker file is read (`handpose inspect trials/`) says so, with
/// or without a marker extension (session 16: `unknown marker file extension ""`, and
/// `Is a directory (os error 21)` for `takes.c3d/`).
#[test]
fn a_directory_is_not_a_marker_file() {
    let tmp = tempfile::tempdir().unwrap();
    for name in ["trials", "takes.c3d"] {
        let dir = tmp.path().join(name);
        std::fs::create_dir(&dir).unwrap();
        let e = read_markers(&dir).unwrap_err();
        let want = format!("{}: is a directory, not a marker file", dir.display());
        assert!(e.to_string().starts_with(&want), "{e}");
        assert_eq!(e.path(), dir);
    }
}

fn sample_sequence() -> MarkerSequence {
    let mut s = MarkerSequence::new(vec!["a".into(), "b".into(), "c".into()], 100.0).unwrap();
    for f in 0..20 {
        let v = f as f64 * 0.5;
        s.push_frame(&[
            Some([v, 1.0, 2.0]),
            if f % 4 == 0 {
                None
            } else {
                Some([3.0, v, 5.0])
            },
            Some([-v, 0.25, 8.0]),
        ])
        .unwrap();
    }
    s
}

/// One written file per format, plus tables.
fn written_files() -> Vec<(Format, Vec<u8>)> {
    let s = sample_sequence();
    let mut tsv_b = Vec::new();
    tsv::write(&mut tsv_b, &s).unwrap();
    let mut trc_b = Vec::new();
    trc::write(&mut trc_b, &s, "s.trc").unwrap();
    let mut csv_b = Vec::new();
    csv_long::write(&mut csv_b, &s).unwrap();
    let mut out = vec![
        (Format::Tsv, tsv_b),
        (Format::Trc, trc_b),
        (Format::Csv, csv_b),
    ];
    for p in c3d::Processor::ALL {
        for format in [
            c3d::PointFormat::Float,
            c3d::PointFormat::Integer { scale: 0.1 },
        ] {
            let opts = c3d::WriteOptions {
                processor: p,
                format,
            };
            out.push((Format::C3d, c3d::encode(&s, &opts).unwrap()));
        }
    }
    out
}

/// Runs every reader on the bytes; any result is fine, a panic is not.
fn read_all(bytes: &[u8]) {
    for f in [Format::C3d, Format::Tsv, Format::Trc, Format::Csv] {
        if let Ok(s) = read_markers_from(bytes, f, &ReadOptions::default()) {
            assert!(
                s.samples()
                    .iter()
                    .flatten()
                    .flatten()
                    .all(|v| v.is_finite())
            );
        }
    }
    if let Ok(f) = c3d::read(bytes) {
        assert_eq!(f.points.len(), f.residuals.len());
        assert!(f.points.len() <= bytes.len() / 8);
        let _ = f.to_sequence(None);
    }
    let _ = JointTable::parse(bytes);
    let _ = MarkerTable::parse(bytes);
}

fn real_c3d() -> Option<Vec<u8>> {
    let p = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/data/c3d-samples/Optotrak.c3d"
    ));
    std::fs::read(p).ok()
}

fn excerpt_head() -> Vec<u8> {
    let p = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/hand_embodiment/recording_excerpt.tsv"
    ));
    let text = std::fs::read(p).unwrap();
    // Header and 20 rows: enough structure, small enough to mutate quickly.
    let mut lines = 0;
    let end = text
        .iter()
        .position(|&b| {
            lines += usize::from(b == b'\n');
            lines == 32
        })
        .unwrap();
    let mut v = text[..=end].to_vec();
    // Keep NO_OF_FRAMES consistent so that unmutated input reads.
    let s =
        String::from_utf8(v.clone())
            .unwrap()
            .replacen("NO_OF_FRAMES\t800", "NO_OF_FRAMES\t20", 1);
    v = s.into_bytes();
    v
}

#[test]
fn unmutated_inputs_read() {
    for (f, b) in written_files() {
        read_markers_from(&b, f, &ReadOptions::default()).unwrap();
    }
    read_markers_from(&excerpt_head(), Format::Tsv, &ReadOptions::default()).unwrap();
    if let Some(b) = real_c3d() {
        read_markers_from(&b, Format::C3d, &ReadOptions::default()).unwrap();
    }
}

#[test]
fn every_truncation_of_written_files_is_handled() {
    for (f, b) in written_files() {
        // TSV and TRC state their frame count: a cut before the last row is an error.
        let last_row = b[..b.len() - 1]
            .iter()
            .rposition(|&c| c == b'\n')
            .unwrap_or(0);
        for cut in (0..b.len()).step_by(7) {
            read_all(&b[..cut]);
            let r = read_markers_from(&b[..cut], f, &ReadOptions::default());
            match f {
                Format::Tsv | Format::Trc if cut < last_row => {
                    assert!(r.is_err(), "{f:?} cut at {cut} of {} read", b.len());
                }
                Format::C3d => {
                    if let Ok(s) = r {
                        assert!(s.frame_count() <= 20);
                    }
                }
                _ => {}
            }
        }
    }
}

fn mutate(base: &[u8], flips: &[(usize, u8)], cut: Option<usize>) -> Vec<u8> {
    let mut b = base.to_vec();
    for &(i, v) in flips {
        if !b.is_empty() {
            let i = i % b.len();
            b[i] = v;
        }
    }
    if let Some(c) = cut {
        b.truncate(c % (b.len() + 1));
    }
    b
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..2048)) {
        read_all(&bytes);
    }

    #[test]
    fn arbitrary_c3d_like_bytes_never_panic(
        mut bytes in proptest::collection::vec(any::<u8>(), 1024..4096),
        proc in 84u8..=86,
    ) {
        // Make the header and parameter section plausible so the reader goes deep.
        bytes[0] = 2;
        bytes[1] = 0x50;
        bytes[512 + 3] = proc;
        read_all(&bytes);
    }

    #[test]
    fn mutated_written_files_never_panic(
        which in 0usize..9,
        flips in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..8),
        cut in proptest::option::of(any::<usize>()),
    ) {
        let files = written_files();
        let (_, base) = &files[which % files.len()];
        read_all(&mutate(base, &flips, cut));
    }

    #[test]
    fn mutated_real_files_never_panic(
        flips in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..8),
        cut in proptest::option::of(any::<usize>()),
        use_c3d in any::<bool>(),
    ) {
        let base = match (use_c3d, real_c3d()) {
            (true, Some(b)) => b,
            _ => excerpt_head(),
        };
        read_all(&mutate(&base, &flips, cut));
    }

    #[test]
    fn mutated_c3d_parameter_section_never_panics(
        flips in proptest::collection::vec((0usize..1024, any::<u8>()), 1..6),
        which in 0usize..6,
    ) {
        // Flips restricted to the header and parameter section, where counts live.
        let files = written_files();
        let c3ds: Vec<_> = files.iter().filter(|(f, _)| *f == Format::C3d).collect();
        let base = &c3ds[which % c3ds.len()].1;
        let mut b = base.clone();
        for (i, v) in flips {
            b[i] = v;
        }
        read_all(&b);
    }
}
