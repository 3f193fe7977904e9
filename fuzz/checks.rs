//! What each fuzz target does with one input, shared by the targets (`fuzz_targets/*.rs`,
//! each a one-line `fuzz_target!` around the function of its name) and by the stable corpus
//! test `tests/fuzz_corpus.rs`, which feeds every committed corpus file to the same function.
//!
//! Each function must not panic on any input: a loader refuses bad bytes with an error, and
//! whatever loads must keep the invariants asserted here (a panic is a finding).
//!

use std::io::Cursor;
use std::sync::{Arc, OnceLock};

use thermal_vpr::loop_closure::{KeyframeInput, LoopDetector};
use thermal_vpr::preprocess::Role;
use thermal_vpr::progress::NoProgress;
use thermal_vpr::vocabulary::{TrainParams, Vocabulary};
use thermal_vpr::{
    Database, Descriptor, KeyPoint, Pipeline, PipelineSpec, ThermalFrame, VocabularyFormat,
};

/// What a target does with one input.
pub type Check = fn(&[u8]);

/// The targets: name (as in `Cargo.toml` and `fuzz/corpus/<name>/`) and check.
pub const TARGETS: &[(&str, Check)] = &[
    ("database_load", database_load),
    ("vocabulary_native", vocabulary_native),
    ("vocabulary_orbvoc", vocabulary_orbvoc),
    ("vocabulary_any", vocabulary_any),
    ("loop_state_load", loop_state_load),
    ("image_decode", image_decode),
];

// ---------------------------------------------------------------------------------------
// database_load: `Database::from_bytes`.

const DB_HEADER_LEN: usize = 48;
const DB_CHECKSUM_LEN: usize = 8;

/// Each input is tried as is (mostly stopped by the checksum) and again with its payload
/// length field and checksum made consistent, so that mutations reach the parser behind them.
/// A file that loads must re-encode to a file that loads to the same entries and labels and
/// re-encodes to itself (not necessarily to the input's bytes: the manifest is JSON, read
/// with any whitespace and key order, written in one form), and answer queries.
pub fn database_load(data: &[u8]) {
    database_check(data);
    if data.len() >= DB_HEADER_LEN + DB_CHECKSUM_LEN {
        let mut fixed = data.to_vec();
        let payload = (fixed.len() - DB_HEADER_LEN - DB_CHECKSUM_LEN) as u64;
        fixed[40..48].copy_from_slice(&payload.to_le_bytes());
        let n = fixed.len() - DB_CHECKSUM_LEN;
        let sum = twox_hash::XxHash3_64::oneshot(&fixed[..n]);
        fixed[n..].copy_from_slice(&sum.to_le_bytes());
        database_check(&fixed);
    }
}

fn database_check(data: &[u8]) {
    let Ok(db) = Database::from_bytes(data, None) else {
        return;
    };
    let fingerprint = Database::fingerprint_of(data).expect("a loaded file has a valid header");
    let bytes = db.to_bytes(fingerprint);
    let again = Database::from_bytes(&bytes, None).expect("a re-encoded database loads");
    assert_eq!(
        again.to_bytes(fingerprint),
        bytes,
        "re-encoding is a fixed point"
    );
    let ids: Vec<_> = db.ids().collect();
    assert_eq!(again.ids().collect::<Vec<_>>(), ids, "the same entries");
    for &id in &ids {
        assert_eq!(again.entry_bow(id), db.entry_bow(id), "entry {id}");
        assert_eq!(again.label(id), db.label(id), "entry {id}");
    }
    for id in db.ids().take(4) {
        let q = db.entry_bow(id).expect("listed entry").clone();
        let results = db
            .query(&q, 3, None)
            .expect("a stored vector is a valid query");
        assert!(results.len() <= 3);
    }
}

// ---------------------------------------------------------------------------------------
// vocabulary_native: `Vocabulary::from_bytes`.

/// Besides the raw input (which the checksum almost always rejects), the input is also tried
/// with its length field and checksum repaired, so the header and structure validation
/// behind the checksum get fuzzed too. Whatever loads must transform without panicking and
/// survive a round trip.
pub fn vocabulary_native(data: &[u8]) {
    if let Ok(voc) = Vocabulary::from_bytes(data) {
        exercise_vocabulary(&voc);
    }
    if data.len() >= 72 {
        let mut fixed = data.to_vec();
        let len = fixed.len() as u64;
        fixed[32..40].copy_from_slice(&len.to_le_bytes());
        let body = fixed.len() - 8;
        let sum = twox_hash::XxHash3_64::oneshot(&fixed[..body]);
        fixed[body..].copy_from_slice(&sum.to_le_bytes());
        if let Ok(voc) = Vocabulary::from_bytes(&fixed) {
            exercise_vocabulary(&voc);
        }
    }
}

/// Descriptors a loaded vocabulary transforms in every vocabulary target (the native one
/// uses 0x5a instead of 0x0f as its third).
const PROBES: [Descriptor; 3] = [
    Descriptor([0; 32]),
    Descriptor([0xff; 32]),
    Descriptor([0x0f; 32]),
];

/// What every loaded vocabulary must do: transform `probes` into word ids below its word
/// count, and load back equal from its own native bytes.
fn transforms_and_round_trips(voc: &Vocabulary, probes: &[Descriptor]) {
    let v = voc.transform(probes);
    assert!(v
        .entries()
        .iter()
        .all(|&(w, _)| (w as usize) < voc.word_count()));
    let back = Vocabulary::from_bytes(&voc.to_bytes()).expect("own output loads");
    assert!(back == *voc);
}

fn exercise_vocabulary(voc: &Vocabulary) {
    let probes = [
        Descriptor([0; 32]),
        Descriptor([0xff; 32]),
        Descriptor([0x5a; 32]),
    ];
    transforms_and_round_trips(voc, &probes);
    let _ = voc.transform_with_direct_index(&probes, 1);
    let text = voc.to_orbvoc_string();
    if voc.k() <= 20 && voc.depth() <= 10 {
        let t = Vocabulary::from_orbvoc_str(&text).expect("own ORBvoc output loads");
        assert!(t == *voc);
    }
}

// ---------------------------------------------------------------------------------------
// vocabulary_orbvoc: `Vocabulary::from_orbvoc_bytes`.

/// ORBvoc.txt importer on arbitrary bytes; whatever loads must transform without panicking
/// and survive native and text round trips.
pub fn vocabulary_orbvoc(data: &[u8]) {
    if let Ok(voc) = Vocabulary::from_orbvoc_bytes(data) {
        transforms_and_round_trips(&voc, &PROBES);
        let text = Vocabulary::from_orbvoc_str(&voc.to_orbvoc_string()).expect("own text loads");
        assert!(text == voc);
    }
}

// ---------------------------------------------------------------------------------------
// loop_state_load: `LoopDetector::from_bytes`.

const LOOP_HEADER_LEN: usize = 32;
const LOOP_CHECKSUM_LEN: usize = 4;

/// The vocabulary of the loop-state files: the small one of `tests/loop_state_corpus.rs`
/// (same recipe), so the committed corpus files carry its fingerprint and mutations reach
/// the parser.
fn loop_vocabulary() -> Arc<Vocabulary> {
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
        Arc::new(Vocabulary::train(&images, &params, &NoProgress).expect("a valid recipe"))
    })
    .clone()
}

/// Each input is tried as is and again with its payload length and checksum made
/// consistent. A file that loads must re-encode stably and keep working (insert, detect,
/// remove).
pub fn loop_state_load(data: &[u8]) {
    loop_state_check(data);
    if data.len() >= LOOP_HEADER_LEN + LOOP_CHECKSUM_LEN {
        let mut fixed = data.to_vec();
        let payload = (fixed.len() - LOOP_HEADER_LEN - LOOP_CHECKSUM_LEN) as u64;
        fixed[24..32].copy_from_slice(&payload.to_le_bytes());
        let n = fixed.len() - LOOP_CHECKSUM_LEN;
        let crc = crc32fast::hash(&fixed[..n]);
        fixed[n..].copy_from_slice(&crc.to_le_bytes());
        loop_state_check(&fixed);
    }
}

fn loop_state_check(data: &[u8]) {
    let Ok(mut detector) = LoopDetector::from_bytes(data, loop_vocabulary()) else {
        return;
    };
    let once = detector.to_bytes();
    let again =
        LoopDetector::from_bytes(&once, loop_vocabulary()).expect("a re-encoded state loads");
    assert_eq!(again.to_bytes(), once, "re-encoding is stable");
    let last = detector.keyframe_ids().last();
    let next = last.map_or(0, |i| i.saturating_add(1));
    let t = last.and_then(|i| detector.timestamp(i)).unwrap_or(0.0);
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
    let first = detector.keyframe_ids().next();
    if let Some(first) = first {
        detector
            .remove_keyframe(first)
            .expect("a listed keyframe can be removed");
    }
}

// ---------------------------------------------------------------------------------------
// image_decode: `ThermalFrame::decode` (PNG and TIFF bytes).

/// Frames up to this many pixels also go through the default pipeline and CLAHE (min-max
/// AGC or CLAHE, then the native ORB), so that odd shapes reach the preprocessors and the
/// extractor; larger ones only decode (each run must stay fast).
const PIPELINE_MAX_PIXELS: usize = 128 * 128;

fn pipelines() -> &'static [Pipeline] {
    static PIPELINES: OnceLock<Vec<Pipeline>> = OnceLock::new();
    PIPELINES.get_or_init(|| {
        ["minmax", "clahe:2,4x4"]
            .iter()
            .map(|p| {
                PipelineSpec {
                    preprocess: (*p).into(),
                    features: 200,
                    ..PipelineSpec::default()
                }
                .build(&[], &Default::default())
                .expect("a valid spec")
            })
            .collect()
    })
}

/// A frame that decodes has `width × height` counts that fit its bit depth (8 or 16), and
/// its counts survive a 16-bit PNG round trip; small frames are preprocessed and described.
pub fn image_decode(data: &[u8]) {
    let Ok(frame) = ThermalFrame::decode(data, "fuzz-input") else {
        return;
    };
    let (w, h) = (frame.width(), frame.height());
    assert!(w > 0 && h > 0);
    assert_eq!(frame.counts().len(), w as usize * h as usize);
    assert!(matches!(frame.bit_depth(), 8 | 16), "{frame:?}");
    if frame.bit_depth() == 8 {
        assert!(frame.min_max().1 <= 255);
    }

    let mut png = Vec::new();
    image::ImageBuffer::<image::Luma<u16>, _>::from_raw(w, h, frame.counts().to_vec())
        .expect("counts fill the frame")
        .write_to(&mut Cursor::new(&mut png), image::ImageFormat::Png)
        .expect("a frame encodes as PNG");
    let back = ThermalFrame::decode(&png, "round-trip").expect("own PNG decodes");
    assert_eq!(
        back.counts(),
        frame.counts(),
        "counts survive a PNG round trip"
    );

    if frame.counts().len() <= PIPELINE_MAX_PIXELS {
        for pipeline in pipelines() {
            // A preprocessor or the extractor may refuse a frame (CLAHE's tiles on a tiny
            // one): an error is allowed, a panic is not.
            if let Ok(gray) = pipeline.preprocess(&frame, Role::Query) {
                assert_eq!(gray.dimensions(), (w, h));
            }
            if let Ok(features) = pipeline.features(&frame, Role::Query) {
                assert_eq!(features.keypoints.len(), features.descriptors.len());
                for k in &features.keypoints {
                    assert!(k.x >= 0.0 && k.y >= 0.0 && k.x < w as f32 && k.y < h as f32);
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// vocabulary_any: the any-format loader (content detection, gzip/tar unwrapping, the
// ORB-SLAM3, DBoW2 YAML, DBoW3 and fbow importers), detected and forced to each format.

/// Whatever loads must transform without panicking and survive a native and an ORB-SLAM3
/// `.bin` round trip.
pub fn vocabulary_any(data: &[u8]) {
    let forced = VocabularyFormat::ALL.map(|f| Vocabulary::from_bytes_as(data, Some(f)));
    for voc in std::iter::once(Vocabulary::from_bytes_any(data))
        .chain(forced)
        .flatten()
    {
        transforms_and_round_trips(&voc, &PROBES);
        let bin = Vocabulary::from_bytes_any(&voc.to_orbslam3_bin_bytes()).expect("own .bin loads");
        assert_eq!(bin.word_nodes(), voc.word_nodes());
    }
}
