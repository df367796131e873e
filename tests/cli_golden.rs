//! Golden outputs: a fixed-seed `bubble render` of the default scene and `bubble simulate
//! --stats` of `icosphere:4` must give the bytes stored in tests/golden/, on one thread
//! as on several. Issue 13's refactor promises both unchanged; any change to the
//! simulation's or the tracer's arithmetic, random streams, defaults, stats fields or
//! their order shows here.
//!
//! Timing fields (every stats field whose name ends in `_ms`) are dropped before
//! comparing; everything else is compared byte for byte (determinism checked when the
//! goldens were made: three runs each, and with RAYON_NUM_THREADS=1 and 2, gave the
//! same bytes).
//!
//! To accept a deliberate change of behaviour, regenerate the files and commit them
//! with the change that explains them:
//! `BUBBLE_UPDATE_GOLDEN=1 cargo test -p bubble-app --test cli_golden`.

mod common;
use common::*;
use std::fs;
use std::path::{Path, PathBuf};

const UPDATE: &str = "BUBBLE_UPDATE_GOLDEN";

fn golden_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/golden")
}

fn updating() -> bool {
    std::env::var_os(UPDATE).is_some_and(|v| v == "1")
}

/// Compares `got` with the stored golden `name`, or (with BUBBLE_UPDATE_GOLDEN=1)
/// stores it.
fn check_golden(name: &str, got: &[u8], what: &str) {
    let path = golden_dir().join(name);
    if updating() {
        fs::create_dir_all(path.parent().unwrap()).unwrap();
        fs::write(&path, got).unwrap();
        eprintln!("{UPDATE}=1: wrote {}", path.display());
        return;
    }
    let want = fs::read(&path).unwrap_or_else(|e| {
        panic!(
            "{}: {e}; make it with `{UPDATE}=1 cargo test -p bubble-app --test cli_golden`",
            path.display()
        )
    });
    if want != got {
        // Keep what this run made, for a viewer or a diff (outside the source tree).
        let new = Path::new(env!("CARGO_TARGET_TMPDIR"))
            .join("golden")
            .join(name);
        let _ = fs::create_dir_all(new.parent().unwrap());
        let _ = fs::write(&new, got);
        panic!(
            "{what} is not the stored golden {}: {}. This run's output is in {}. If the change \
             of behaviour is intended, regenerate with `{UPDATE}=1 cargo test -p bubble-app \
             --test cli_golden` and commit the new goldens with the change.",
            path.display(),
            first_difference(&want, got),
            new.display()
        );
    }
}

fn first_difference(want: &[u8], got: &[u8]) -> String {
    match want.iter().zip(got).position(|(a, b)| a != b) {
        Some(i) => {
            let line = want[..i].iter().filter(|&&b| b == b'\n').count() + 1;
            format!("first difference at byte {i} (line {line})")
        }
        None => format!("lengths {} (golden) vs {} (now)", want.len(), got.len()),
    }
}

/// One stats line without its timing fields: every `"…_ms":NUMBER` pair is cut out of
/// the text with its comma, so the other fields keep their order and their exact
/// printed digits (re-serialising through `serde_json::Value` would sort the keys).
fn without_timings(line: &str) -> String {
    // Stats lines hold numbers, booleans, short ASCII strings and nested objects; no
    // string value holds a quote, so each `"` opens or closes a key or a string.
    let mut out = String::with_capacity(line.len());
    let mut rest = line;
    while let Some(open) = rest.find('"') {
        let close = open + 1 + rest[open + 1..].find('"').expect("a closed string");
        let key = &rest[open + 1..close];
        let is_key = rest[close + 1..].starts_with(':');
        if is_key && key.ends_with("_ms") {
            // Drop `"key":value` up to the next `,` or `}`, and one comma: the one
            // after the pair, or the one before it when the pair ends an object.
            let value_end = close + 1 + rest[close + 1..].find([',', '}']).expect("a value ends");
            let mut head = &rest[..open];
            let mut tail = &rest[value_end..];
            if let Some(t) = tail.strip_prefix(',') {
                tail = t;
            } else if let Some(h) = head.strip_suffix(',') {
                head = h;
            }
            out.push_str(head);
            rest = tail;
        } else {
            out.push_str(&rest[..=close]);
            rest = &rest[close + 1..];
        }
    }
    out.push_str(rest);
    out
}

fn simulate_stats(dir: &Path, threads: Option<&str>) -> Vec<u8> {
    let stats = dir.join(format!("stats_{}.jsonl", threads.unwrap_or("all")));
    let mut cmd = bubble();
    cmd.args(["simulate", "icosphere:4", "--steps", "30", "--stats"])
        .arg(&stats);
    if let Some(n) = threads {
        cmd.env("RAYON_NUM_THREADS", n);
    }
    let o = cmd.output().expect("the bubble binary runs");
    assert!(o.status.success(), "{}", stderr(&o));
    let text = fs::read_to_string(&stats).unwrap();
    let mut out = String::new();
    for line in text.lines() {
        let kept = without_timings(line);
        let v: serde_json::Value = serde_json::from_str(&kept)
            .unwrap_or_else(|e| panic!("{e}: the line without timings is not JSON: {kept}"));
        assert!(
            v.as_object().unwrap().keys().all(|k| !k.ends_with("_ms")),
            "{kept}"
        );
        out.push_str(&kept);
        out.push('\n');
    }
    out.into_bytes()
}

fn render_frames(dir: &Path, threads: Option<&str>) -> Vec<Vec<u8>> {
    let out = dir.join(format!("frames_{}", threads.unwrap_or("all")));
    let mut cmd = bubble();
    cmd.args([
        "render",
        "--frames",
        "2",
        "--steps-per-frame",
        "2",
        "--spp",
        "4",
        "--width",
        "64",
        "--height",
        "48",
        "--backend",
        "cpu",
        "--seed",
        "7",
        "--format",
        "png",
        "--out",
    ])
    .arg(&out);
    if let Some(n) = threads {
        cmd.env("RAYON_NUM_THREADS", n);
    }
    let o = cmd.output().expect("the bubble binary runs");
    assert!(o.status.success(), "{}", stderr(&o));
    (0..2)
        .map(|f| fs::read(out.join(format!("frame_{f:05}.png"))).unwrap())
        .collect()
}

#[test]
fn timing_fields_are_dropped_and_nothing_else() {
    assert_eq!(
        without_timings(r#"{"step":1,"step_ms":0.25,"x":[{"a_ms":2,"b":3}],"c":"d","t_ms":4}"#),
        r#"{"step":1,"x":[{"b":3}],"c":"d"}"#
    );
    assert_eq!(without_timings(r#"{"only_ms":1}"#), "{}");
    assert_eq!(
        without_timings(r#"{"msg":"x_ms","v":1}"#),
        r#"{"msg":"x_ms","v":1}"#
    );
}

#[test]
fn simulate_icosphere4_stats_match_the_golden() {
    let dir = tempfile::tempdir().unwrap();
    let all = simulate_stats(dir.path(), None);
    check_golden(
        "simulate_icosphere4_30.jsonl",
        &all,
        "`bubble simulate icosphere:4 --steps 30 --stats` (timings dropped)",
    );
    let one = simulate_stats(dir.path(), Some("1"));
    assert!(
        one == all,
        "on one thread the stats differ from those on all threads: {}",
        first_difference(&all, &one)
    );
}

#[test]
fn render_default_scene_matches_the_golden() {
    let dir = tempfile::tempdir().unwrap();
    let all = render_frames(dir.path(), None);
    for (f, png) in all.iter().enumerate() {
        check_golden(
            &format!("render_default/frame_{f:05}.png"),
            png,
            &format!("frame {f} of the fixed-seed `bubble render` of the default scene"),
        );
    }
    let one = render_frames(dir.path(), Some("1"));
    assert!(
        one == all,
        "on one thread the frames differ from those on all threads"
    );
}
