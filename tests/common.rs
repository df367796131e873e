//! Helpers shared by the end-to-end tests: run the real binary, find shared test data.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

pub fn bubble() -> Command {
    Command::new(env!("CARGO_BIN_EXE_bubble"))
}

pub fn run(args: &[&str]) -> Output {
    bubble()
        .args(args)
        .output()
        .expect("the bubble binary runs")
}

/// `../shared/assets/models/NAME` beside the checkout (CI lays shared/ there).
pub fn model(name: &str) -> String {
    shared(&format!("assets/models/{name}"))
}

pub fn shared(rel: &str) -> String {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared")
        .join(rel);
    assert!(p.exists(), "missing test data {}", p.display());
    p.display().to_string()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A failed run must exit non-zero with exactly one line on stderr that names `needle`,
/// and must not have panicked.
pub fn assert_clean_failure(o: &Output, needle: &str) {
    let err = stderr(o);
    assert!(
        !o.status.success(),
        "expected failure, got success; stderr: {err}"
    );
    assert!(!err.contains("panicked"), "panicked: {err}");
    let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
    assert_eq!(lines.len(), 1, "expected one line, got: {err}");
    assert!(
        err.contains(needle),
        "error does not name {needle:?}: {err}"
    );
}
