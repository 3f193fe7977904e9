//! Fuzzes the loop-detector state loader (`LoopDetector::from_bytes`): see `loop_state_load` in
//! `../checks.rs`.
//!
//! Run with `scripts/fuzz loop_state_load` (or, from the crate root,
//! `cargo +nightly fuzz run loop_state_load fuzz/corpus/loop_state_load tests/corpus/loop_state`).
#![no_main]

#[allow(dead_code)]
#[path = "../checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::loop_state_load(data));
