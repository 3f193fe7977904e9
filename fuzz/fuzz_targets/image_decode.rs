//! Fuzzes frame decoding (`ThermalFrame::decode`, PNG and TIFF bytes) and, for small frames, the
//! preprocessors and ORB behind it: see `image_decode` in `../checks.rs`.
//!
//! Run with `scripts/fuzz image_decode` (or, from the crate root,
//! `cargo +nightly fuzz run image_decode fuzz/corpus/image_decode tests/corpus/image`).
#![no_main]

#[allow(dead_code)]
#[path = "../checks.rs"]
mod checks;

libfuzzer_sys::fuzz_target!(|data: &[u8]| checks::image_decode(data));
