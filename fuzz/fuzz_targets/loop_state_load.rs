//! Fuzzes the loop-detector state loader (`LoopDetector::from_bytes`).
//!
//! The vocabulary is the small one of `tests/loop_state_corpus.rs` (same recipe), so the
//! committed corpus files carry its fingerprint and mutations reach the parser. Each input is
//! tried as is and again with its payload length and checksum made consistent. A file that
//! loads must re-encode stably and keep working (insert, detect, remove).
//!
//! Run from the crate root (the committed hostile files seed it; libFuzzer writes new inputs
//! to the first folder only):
//! `cargo +nightly fuzz run loop_state_load fuzz/corpus/loop_state_load tests/corpus/loop_state -- -max_total_time=120`
#![no_main]

use std::sync::{Arc, OnceLock};

use libfuzzer_sys::fuzz_target;
use thermal_vpr::loop_closure::{KeyframeInput, LoopDetector};
use thermal_vpr::progress::NoProgress;
use thermal_vpr::vocabulary::{TrainParams, Vocabulary};
use thermal_vpr::{Descriptor, KeyPoint};

const HEADER_LEN: usize = 32;
const CHECKSUM_LEN: usize = 4;

fn vocabulary() -> Arc<Vocabulary> {
    static VOC: OnceLock<Arc<Vocabulary>> = OnceLock::new();
    VOC.get_or_init(|| {
        let images: Vec<Vec<Descriptor>> = (0..4u8)
            .map(|i| {
                (0..64u8)
                    .map(|j| {
                        Descriptor(std::array::from_fn(|b| {
                            i.wrapping_mul(97) ^ j.wrapping_mul(29) ^ (b as u8).wrapping_mul(j | 1)
                        }))
                    })
                    .collect()
            })
            .collect();
        let params = TrainParams {
            k: 4,
            depth: 3,
            ..TrainParams::default()
        };
        Arc::new(Vocabulary::train(&images, &params, &NoProgress).unwrap())
    })
    .clone()
}

fuzz_target!(|data: &[u8]| {
    check(data);
    if data.len() >= HEADER_LEN + CHECKSUM_LEN {
        let mut fixed = data.to_vec();
        let payload = (fixed.len() - HEADER_LEN - CHECKSUM_LEN) as u64;
        fixed[24..32].copy_from_slice(&payload.to_le_bytes());
        let n = fixed.len() - CHECKSUM_LEN;
        let crc = crc32fast::hash(&fixed[..n]);
        fixed[n..].copy_from_slice(&crc.to_le_bytes());
        check(&fixed);
    }
});

fn check(data: &[u8]) {
    let Ok(mut detector) = LoopDetector::from_bytes(data, vocabulary()) else {
        return;
    };
    let once = detector.to_bytes();
    let again = LoopDetector::from_bytes(&once, vocabulary()).expect("a re-encoded state loads");
    assert_eq!(again.to_bytes(), once, "re-encoding is stable");
    let next = detector
        .keyframe_ids()
        .last()
        .map_or(0, |i| i.saturating_add(1));
    let t = detector
        .keyframe_ids()
        .last()
        .and_then(|i| detector.timestamp(i))
        .unwrap_or(0.0);
    let keyframe = KeyframeInput {
        id: next,
        timestamp: t,
        keypoints: vec![KeyPoint::default(); 2],
        descriptors: vec![Descriptor([7; 32]), Descriptor([200; 32])],
        covisible: None,
    };
    // The last inserted id may exceed the present ones (removed keyframes): then refused.
    if detector.insert(keyframe).is_ok() {
        let _ = detector.detect(next);
    }
    if let Some(first) = detector.keyframe_ids().next() {
        detector
            .remove_keyframe(first)
            .expect("a listed keyframe can be removed");
    }
}
