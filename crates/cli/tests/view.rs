//! `handpose track --view` and `handpose view DIR` on the real excerpt: the page is written,
//! self-contained and the same data either way; bad arguments give one-line errors.

mod common;
use common::{excerpt, fails, ok};

/// The embedded data of a page.
fn data(page: &str) -> serde_json::Value {
    let start =
        page.find("type=\"application/json\">").unwrap() + "type=\"application/json\">".len();
    let end = start + page[start..].find("</script>").unwrap();
    serde_json::from_str(&page[start..end]).unwrap()
}

#[test]
fn track_view_and_view_dir_write_the_same_page() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let model = ok(dir, &["model", "--json"]);
    std::fs::write(dir.join("avg.json"), model).unwrap();
    let input = excerpt();
    let input = input.to_str().unwrap();
    ok(
        dir,
        &[
            "-q", "track", input, "--model", "avg.json", "-o", "out", "--view",
        ],
    );
    let tracked = std::fs::read_to_string(dir.join("out/view.html")).unwrap();
    let out = ok(
        dir,
        &["view", "out", "--model", "avg.json", "-o", "again.html"],
    );
    assert!(out.contains("again.html: 800 frames"), "{out}");
    let again = std::fs::read_to_string(dir.join("again.html")).unwrap();
    for page in [&tracked, &again] {
        assert!(page.starts_with("<!DOCTYPE html>"));
        assert!(
            !page.contains("http://") && !page.contains("https://"),
            "no network at view time"
        );
    }
    let (a, b) = (data(&tracked), data(&again));
    assert_eq!(a["frames"], 800);
    // The same frames, markers, skeleton and events; e(j) is the tracker's in one and
    // recomputed from the files in the other (equal to float32 precision, see crates/view).
    for key in [
        "frames",
        "marker_names",
        "marker_digit",
        "other_names",
        "events",
        "up",
    ] {
        assert_eq!(a[key], b[key], "{key}");
    }
    for key in ["joints", "markers", "status", "dof", "others"] {
        assert_eq!(a["data"][key], b["data"][key], "data.{key}");
    }
    // The excerpt's 8 non-hand columns (elbow, shoulder, pillow...) are the grey points.
    assert_eq!(a["other_names"].as_array().unwrap().len(), 8);
}

#[test]
fn view_refuses_bad_arguments_with_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    fails(dir, &["view", "nowhere"], "nowhere: not a directory");
    std::fs::create_dir(dir.join("empty")).unwrap();
    fails(dir, &["view", "empty", "--model", "m.json"], "joints.csv");
    let model = ok(dir, &["model", "--json"]);
    std::fs::write(dir.join("avg.json"), model).unwrap();
    let input = excerpt();
    ok(
        dir,
        &[
            "-q",
            "track",
            input.to_str().unwrap(),
            "--model",
            "avg.json",
            "-o",
            "out",
        ],
    );
    assert!(
        !dir.join("out/view.html").exists(),
        "no page without --view"
    );
    // report.json names the model tracked with: `view DIR` needs no --model ...
    ok(dir, &["-q", "view", "out", "-o", "from-report.html"]);
    assert!(dir.join("from-report.html").is_file());
    // ... and without a report.json naming one, it asks for --model.
    std::fs::create_dir(dir.join("bare")).unwrap();
    for f in ["joints.csv", "markers.csv"] {
        std::fs::copy(dir.join("out").join(f), dir.join("bare").join(f)).unwrap();
    }
    fails(dir, &["view", "bare"], "give --model");
    let short = dir.join("short.tsv");
    let text = std::fs::read_to_string(&input).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    std::fs::write(
        &short,
        lines[..lines.len() - 5]
            .join("\n")
            .replace("NO_OF_FRAMES\t800", "NO_OF_FRAMES\t795"),
    )
    .unwrap();
    fails(
        dir,
        &[
            "view",
            "out",
            "--model",
            "avg.json",
            "--markers",
            "short.tsv",
        ],
        "not the file tracked",
    );
    fails(
        dir,
        &["view", "out", "--model", "missing.json"],
        "missing.json",
    );
}

/// `view -o` never overwrites what the page is made from: DIR's tables, the model, the
/// tracked marker file, nor `-` (session 16, s16-newcomer: each was replaced by the page,
/// exit 0, and `-o -` wrote a file named `-`).
#[test]
fn view_refuses_an_output_that_is_one_of_its_inputs() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    std::fs::write(dir.join("avg.json"), ok(dir, &["model", "--json"])).unwrap();
    std::fs::copy(excerpt(), dir.join("take.tsv")).unwrap();
    let track = [
        "-q", "track", "take.tsv", "--model", "avg.json", "-o", "out",
    ];
    ok(dir, &track);
    for input in [
        "out/joints.csv",
        "out/markers.csv",
        "out/report.json",
        "avg.json",
        "take.tsv",
    ] {
        let before = std::fs::read(dir.join(input)).unwrap();
        common::exits(
            dir,
            &["-q", "view", "out", "-o", input],
            2,
            "the output is the input",
        );
        assert_eq!(std::fs::read(dir.join(input)).unwrap(), before, "{input}");
    }
    let before = std::fs::read(dir.join("take.tsv")).unwrap();
    let args = [
        "-q",
        "view",
        "out",
        "--markers",
        "take.tsv",
        "-o",
        "take.tsv",
    ];
    common::exits(dir, &args, 2, "the output is the input");
    assert_eq!(std::fs::read(dir.join("take.tsv")).unwrap(), before);
    // Nor is `-o -` a file named `-`.
    common::exits(dir, &["-q", "view", "out", "-o", "-"], 2, "stdout");
    assert!(!dir.join("-").exists());
}
