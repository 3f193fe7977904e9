//! Fuzzes the ORBvoc.txt importer (`Vocabulary::from_orbvoc_bytes`): see `vocabulary_orbvoc` in
//! `../checks.rs`.
//!
//! Run with `scripts/fuzz vocabulary_orbvoc` (or, from the crate root,
//! `cargo +nightly fuzz run vocabulary_orbvoc fuzz/corpus/vocabulary_orbvoc tests/corpus/vocabulary/orbvoc`).
#![no_main]

#[allow(dead_code)]
#[path = "../checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::vocabulary_orbvoc(data));
