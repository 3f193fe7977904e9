//! Fuzzes the any-format vocabulary loader (`Vocabulary::from_bytes_any`, `from_bytes_as`):
//! see `vocabulary_any` in `../checks.rs`.
//!
//! Run with `scripts/fuzz vocabulary_any` (or, from the crate root,
//! `cargo +nightly fuzz run vocabulary_any fuzz/corpus/vocabulary_any tests/corpus/vocabulary/orbvoc`).
#![no_main]

#[allow(dead_code)]
#[path = "../checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::vocabulary_any(data));
