//! The fuzz corpora on stable: every committed file of `fuzz/corpus/<target>/` and of the
//! target's seed corpus under `tests/corpus/` goes through the function the fuzz target
//! calls (`fuzz/checks.rs`, compiled into this test), which must not panic. So a finding
//! added to a corpus is a regression test here, and a change that breaks a loader's
//! invariants on a known input fails `cargo test` without a nightly toolchain.
//! `scripts/fuzz` runs the targets themselves (cargo-fuzz, nightly).

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

#[path = "../fuzz/checks.rs"]
mod checks;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The seed corpus of each target (the folders `scripts/fuzz` passes after the target's own).
fn seeds(target: &str) -> &'static str {
    match target {
        "database_load" => "tests/corpus/database",
        "vocabulary_native" => "tests/corpus/vocabulary/native",
        "vocabulary_orbvoc" => "tests/corpus/vocabulary/orbvoc",
        "vocabulary_any" => "tests/corpus/vocabulary/orbvoc",
        "loop_state_load" => "tests/corpus/loop_state",
        "image_decode" => "tests/corpus/image",
        other => {
            panic!("no seed corpus for the fuzz target {other}: add it here and in scripts/fuzz")
        }
    }
}

fn files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .collect();
    files.sort();
    files
}

/// Runs `check` on every file of `dirs`; returns the number of files, panics listing those
/// whose check panicked.
fn run(target: &str, check: fn(&[u8]), dirs: &[PathBuf]) -> usize {
    let mut count = 0;
    let mut failed = Vec::new();
    for dir in dirs {
        for path in files(dir) {
            let bytes = std::fs::read(&path).unwrap();
            count += 1;
            if catch_unwind(AssertUnwindSafe(|| check(&bytes))).is_err() {
                failed.push(path.display().to_string());
            }
        }
    }
    assert!(failed.is_empty(), "{target} panicked on {failed:#?}");
    count
}

#[test]
fn every_fuzz_target_has_a_committed_corpus_and_survives_it() {
    for &(target, check) in checks::TARGETS {
        let own = root().join("fuzz/corpus").join(target);
        let own_files = files(&own).len();
        assert!(own_files > 0, "{} is empty", own.display());
        let n = run(target, check, &[own, root().join(seeds(target))]);
        eprintln!("{target}: {n} files ({own_files} in fuzz/corpus/{target})");
    }
}

#[test]
fn every_fuzz_target_is_listed() {
    // Cargo.toml's [[bin]] targets of the fuzz crate are exactly checks::TARGETS.
    let manifest = std::fs::read_to_string(root().join("fuzz/Cargo.toml")).unwrap();
    let mut bins: Vec<&str> = manifest
        .lines()
        .filter_map(|l| l.strip_prefix("name = \""))
        .filter_map(|l| l.strip_suffix('"'))
        .filter(|n| *n != "thermal-vpr-fuzz")
        .collect();
    bins.sort_unstable();
    let mut listed: Vec<&str> = checks::TARGETS.iter().map(|t| t.0).collect();
    listed.sort_unstable();
    assert_eq!(bins, listed);
}

/// The harness fails on a check that panics (so the corpus test above can fail).
#[test]
fn a_panicking_check_fails_the_corpus_run() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("input"), b"any").unwrap();
    let dirs = [dir.path().to_path_buf()];
    assert_eq!(run("never_panics", |_| {}, &dirs), 1);
    let result = catch_unwind(|| run("always_panics", |_| panic!("a finding"), &dirs));
    assert!(result.is_err());
}
