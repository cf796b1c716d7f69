//! Performance guard (issue 14): inputs that used to take quadratic time
//! read in well under a second of CPU time, also in the test profile (CPU
//! time of the reading thread, so that a loaded machine does not fail it).
//!
//! - 65 535 identical point labels (a 66 KB C3D): renaming them `A`, `A_2`,
//!   ... once took 161 s;
//! - 160 000 empty `POINT:LABELSk` parameters (a 3.3 MB C3D): looking each
//!   up by a scan of the group once took 82 s.

use std::time::{Duration, Instant};

use handpose_io::{Format, ReadOptions, read_markers_from};

/// Bytes of one parameter entry (Intel) of group `gid`, the last when `last`.
fn parameter(name: &str, gid: u8, ty: i8, dims: &[u8], data: &[u8], last: bool) -> Vec<u8> {
    let mut e = vec![name.len() as u8, gid];
    e.extend_from_slice(name.as_bytes());
    let next = 2 + 1 + 1 + dims.len() + data.len() + 1;
    e.extend_from_slice(&(if last { 0 } else { next as u16 }).to_le_bytes());
    e.push(ty as u8);
    e.push(dims.len() as u8);
    e.extend_from_slice(dims);
    e.extend_from_slice(data);
    e.push(0); // no description
    e
}

/// A C3D (Intel, float, no frames) of `point_count` points whose POINT
/// group holds `params` (built by `parameter` with group id 1).
fn c3d_with_point_parameters(point_count: u16, params: &[Vec<u8>]) -> Vec<u8> {
    let mut h = vec![0u8; 512];
    h[0] = 2;
    h[1] = 0x50;
    h[2..4].copy_from_slice(&point_count.to_le_bytes());
    h[6..8].copy_from_slice(&1u16.to_le_bytes()); // first frame 1
    h[8..10].copy_from_slice(&0u16.to_le_bytes()); // last frame 0: no frames
    h[12..16].copy_from_slice(&(-1.0f32).to_le_bytes());
    h[20..24].copy_from_slice(&100.0f32.to_le_bytes());
    let mut p = vec![1u8, 0x50, 0, 84];
    // Group POINT, id 1.
    p.extend_from_slice(&[5, (-1i8) as u8]);
    p.extend_from_slice(b"POINT");
    p.extend_from_slice(&3u16.to_le_bytes());
    p.push(0);
    p.extend_from_slice(&parameter(
        "USED",
        1,
        2,
        &[],
        &point_count.to_le_bytes(),
        false,
    ));
    p.extend_from_slice(&parameter("FRAMES", 1, 2, &[], &0u16.to_le_bytes(), false));
    p.extend_from_slice(&parameter(
        "RATE",
        1,
        4,
        &[],
        &100.0f32.to_le_bytes(),
        false,
    ));
    for e in params {
        p.extend_from_slice(e);
    }
    let blocks = p.len().div_ceil(512);
    p.resize(blocks * 512, 0);
    p[2] = blocks.min(255) as u8;
    let data_block = (2 + blocks) as u16;
    h[16..18].copy_from_slice(&data_block.to_le_bytes());
    h.extend_from_slice(&p);
    h.resize(h.len() + 512, 0);
    h
}

/// CPU time of the calling thread (Linux `/proc/thread-self/schedstat`), so
/// that the bound holds on a loaded machine; `None` elsewhere.
fn thread_cpu_time() -> Option<Duration> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: u64 = s.split_whitespace().next()?.parse().ok()?;
    Some(Duration::from_nanos(ns))
}

/// Time to read `bytes` as C3D: this thread's CPU time where the system
/// tells it, else wall-clock time.
fn time_read(bytes: &[u8]) -> (Duration, handpose_io::MarkerSequence) {
    let cpu = thread_cpu_time();
    let start = Instant::now();
    let seq = read_markers_from(bytes, Format::C3d, &ReadOptions::default()).unwrap();
    let took = match (cpu, thread_cpu_time()) {
        (Some(a), Some(b)) => b.saturating_sub(a),
        _ => start.elapsed(),
    };
    (took, seq)
}

#[test]
fn sixty_five_thousand_duplicate_labels_read_in_under_a_second() {
    let labels: Vec<u8> = vec![b'A'; 255];
    let n = 65535u16;
    let chunks = (usize::from(n)).div_ceil(255);
    let params: Vec<Vec<u8>> = (0..chunks)
        .map(|k| {
            let name = if k == 0 {
                "LABELS".to_string()
            } else {
                format!("LABELS{}", k + 1)
            };
            parameter(&name, 1, -1, &[1, 255], &labels, k + 1 == chunks)
        })
        .collect();
    let bytes = c3d_with_point_parameters(n, &params);
    assert!((60_000..80_000).contains(&bytes.len()), "{}", bytes.len());
    let (took, seq) = time_read(&bytes);
    assert_eq!(seq.marker_count(), 65535);
    assert_eq!(seq.names()[0], "A");
    assert_eq!(seq.names()[1], "A_2");
    assert_eq!(seq.names()[65534], "A_65535");
    println!("read in {took:?} of CPU time");
    assert!(took < Duration::from_secs(1), "took {took:?}");
}

#[test]
fn a_hundred_and_sixty_thousand_label_parameters_read_in_under_a_second() {
    let count = 160_000;
    let params: Vec<Vec<u8>> = (0..count)
        .map(|k| {
            let name = if k == 0 {
                "LABELS".to_string()
            } else {
                format!("LABELS{}", k + 1)
            };
            parameter(&name, 1, -1, &[1, 0], &[], k + 1 == count)
        })
        .collect();
    let bytes = c3d_with_point_parameters(1000, &params);
    assert!(bytes.len() > 3_000_000, "{}", bytes.len());
    let (took, seq) = time_read(&bytes);
    assert_eq!(seq.marker_count(), 1000);
    assert_eq!(seq.names()[999], "point1000");
    println!("read in {took:?} of CPU time");
    assert!(took < Duration::from_secs(1), "took {took:?}");
}
