//! Fuzzes the native vocabulary loader (`Vocabulary::from_bytes`): see `vocabulary_native` in
//! `../checks.rs`.
//!
//! Run with `scripts/fuzz vocabulary_native` (or, from the crate root,
//! `cargo +nightly fuzz run vocabulary_native fuzz/corpus/vocabulary_native tests/corpus/vocabulary/native`).
#![no_main]

#[allow(dead_code)]
#[path = "../checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::vocabulary_native(data));
