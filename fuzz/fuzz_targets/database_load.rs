//! Fuzzes the database loader (`Database::from_bytes`): see `database_load` in `../checks.rs`.
//!
//! Run with `scripts/fuzz database_load` (or, from the crate root,
//! `cargo +nightly fuzz run database_load fuzz/corpus/database_load tests/corpus/database`).
#![no_main]

#[allow(dead_code)]
#[path = "../checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::database_load(data));
