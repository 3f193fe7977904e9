//! The `serde` feature through bincode 2 (`bincode::config::standard()`), as a SLAM crate
//! storing our values in its own map file would use it: every type round-trips to an equal
//! value with bit-identical floats and the whole input consumed, and hostile or damaged bytes
//! (unsorted or repeated word ids, a NaN weight, a descriptor of the wrong length, a direct
//! index or loop candidate that breaks its invariant, truncated input) are refused with an
//! error by the types' own validation: never an invalid value, never a panic.

use std::sync::Arc;

use serde::de::DeserializeOwned;
use serde::Serialize;
use thermal_vpr::bow::{BowVector, FeatureVector};
use thermal_vpr::database::ThresholdedResults;
use thermal_vpr::features::OrbParams;
use thermal_vpr::loop_closure::{
    Detection, DetectionStatus, GeometricModel, KeyframeInput, LoopCandidate, LoopDetector,
    LoopDetectorParams,
};
use thermal_vpr::vocabulary::{TrainParams, Vocabulary};
use thermal_vpr::{Database, Descriptor, DirectIndex, Features, KeyPoint, QueryResult};

fn encode<T: Serialize>(value: &T) -> Vec<u8> {
    bincode::serde::encode_to_vec(value, bincode::config::standard()).unwrap()
}

fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, bincode::error::DecodeError> {
    let (value, read) = bincode::serde::decode_from_slice(bytes, bincode::config::standard())?;
    assert_eq!(read, bytes.len(), "the decoder left bytes unread");
    Ok(value)
}

/// Encodes, decodes, and checks equality and that the bytes of the copy re-encode identically
/// (which `PartialEq` alone would not show for −0.0 against 0.0). Returns the bytes.
fn round_trip<T: Serialize + DeserializeOwned + PartialEq + std::fmt::Debug>(value: &T) -> Vec<u8> {
    let bytes = encode(value);
    let back: T = decode(&bytes).unwrap();
    assert_eq!(&back, value);
    assert_eq!(
        encode(&back),
        bytes,
        "the copy does not re-encode bit for bit"
    );
    bytes
}

/// Every strict prefix of `bytes` is refused (a map file cut short).
fn truncations_are_refused<T: DeserializeOwned + std::fmt::Debug>(bytes: &[u8]) {
    for n in 0..bytes.len() {
        assert!(
            decode::<T>(&bytes[..n]).is_err(),
            "prefix of {n} bytes accepted"
        );
    }
}

fn refused<T: DeserializeOwned + std::fmt::Debug>(bytes: &[u8], what: &str) -> String {
    match decode::<T>(bytes) {
        Ok(v) => panic!("{what}: accepted as {v:?}"),
        Err(e) => e.to_string(),
    }
}

struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
}

/// 400 random features on a 640 × 512 image.
fn features(rng: &mut Rng) -> Features {
    let mut f = Features::default();
    for i in 0..400 {
        f.descriptors
            .push(Descriptor(std::array::from_fn(|_| rng.next() as u8)));
        f.keypoints.push(KeyPoint {
            x: (rng.next() % 64_000) as f32 / 100.0,
            y: (rng.next() % 51_200) as f32 / 100.0,
            size: 31.0 * 1.2f32.powi(i % 8),
            angle: (rng.next() % 36_000) as f32 / 100.0,
            response: f32::from_bits(0x3a00_0000 | (rng.next() as u32 & 0x007f_ffff)),
            octave: (i % 8) as u8,
        });
    }
    f
}

fn vocabulary() -> Arc<Vocabulary> {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/vocab/thermal-k10L5.tvv");
    Arc::new(Vocabulary::load_any(path).unwrap())
}

#[test]
fn bow_and_feature_vectors_of_a_real_transform_round_trip() {
    let voc = vocabulary();
    let f = features(&mut Rng(1));
    let (bow, fv) = voc.transform_with_direct_index(&f.descriptors, 2);
    assert!(bow.len() > 100 && fv.len() > 10);
    let bytes = round_trip(&bow);
    truncations_are_refused::<BowVector>(&bytes);
    let bytes = round_trip(&fv);
    truncations_are_refused::<FeatureVector>(&bytes);
    round_trip(&BowVector::new());
    round_trip(&FeatureVector::new());
    // Floats that a lossy or text encoding would change: −0, a subnormal, the largest f64.
    let odd = BowVector::from_sorted(vec![(0, -0.0), (1, 5e-324), (7, f64::MAX), (9, 0.1 + 0.2)])
        .unwrap();
    let back: BowVector = decode(&round_trip(&odd)).unwrap();
    for (a, b) in odd.entries().iter().zip(back.entries()) {
        assert_eq!(a.1.to_bits(), b.1.to_bits());
    }
}

#[test]
fn bow_vectors_that_break_the_invariant_are_refused() {
    // A BowVector is encoded as its list of pairs, so these are what a hostile file holds.
    let unsorted = encode(&vec![(5u32, 0.5f64), (2, 0.5)]);
    let repeated = encode(&vec![(2u32, 0.5f64), (2, 0.5)]);
    assert!(refused::<BowVector>(&unsorted, "unsorted").contains("strictly increasing"));
    assert!(refused::<BowVector>(&repeated, "repeated").contains("strictly increasing"));
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let bytes = encode(&vec![(1u32, 0.5f64), (3, bad)]);
        assert!(refused::<BowVector>(&bytes, "non-finite").contains("non-finite"));
    }
    // The same encoding with valid pairs is accepted: the refusals above are the checks'.
    let good: BowVector = decode(&encode(&vec![(2u32, 0.5f64), (5, 0.5)])).unwrap();
    assert_eq!(good.entries(), &[(2, 0.5), (5, 0.5)]);
    // A length prefix claiming 2⁶⁰ pairs in a few bytes: an error, not an allocation.
    let mut huge = Vec::new();
    huge.push(255u8); // bincode's varint marker for a u64 length
    huge.extend_from_slice(&(1u64 << 60).to_le_bytes());
    huge.extend_from_slice(&[1, 0, 0, 0, 0, 0, 0, 0, 0]);
    refused::<BowVector>(&huge, "huge length");
}

#[test]
fn feature_vectors_that_break_the_invariant_are_refused() {
    for (entries, what) in [
        (vec![(9u32, vec![1u32]), (4, vec![2])], "nodes out of order"),
        (vec![(4, vec![1]), (4, vec![2])], "a node twice"),
        (vec![(5, vec![])], "a node without features"),
        (vec![(5, vec![2, 1])], "features out of order"),
        (vec![(5, vec![1, 1])], "a feature twice"),
        (
            vec![(4, vec![1]), (5, vec![1])],
            "a feature under two nodes",
        ),
    ] {
        let err = refused::<FeatureVector>(&encode(&entries), what);
        assert!(err.contains("FeatureVector"), "{what}: {err}");
    }
    let good: FeatureVector = decode(&encode(&vec![(4u32, vec![0u32]), (5, vec![1, 2])])).unwrap();
    assert_eq!(
        good,
        FeatureVector::from_pairs(vec![(5, 2), (4, 0), (5, 1)])
    );
}

#[test]
fn features_and_descriptors_round_trip_and_wrong_lengths_are_refused() {
    let f = features(&mut Rng(2));
    let bytes = round_trip(&f);
    truncations_are_refused::<Features>(&bytes[..200]);
    let d = f.descriptors[0];
    let bytes = round_trip(&d);
    assert_eq!(bytes.len(), 33, "a length byte and the 32 bytes");
    truncations_are_refused::<Descriptor>(&bytes);
    // A descriptor is encoded as bytes with their length: 32 is read, 31 and 33 are refused.
    assert_eq!(decode::<Descriptor>(&encode(&d.0.to_vec())).unwrap(), d);
    for n in [0, 31, 33, 64] {
        let err = refused::<Descriptor>(&encode(&vec![7u8; n]), "wrong length");
        assert!(err.contains("32"), "{n} bytes: {err}");
    }
    // Keypoints and descriptors that are not index-aligned.
    let mut short = f.clone();
    short.descriptors.pop();
    #[derive(Serialize)]
    struct Unchecked<'a> {
        keypoints: &'a [KeyPoint],
        descriptors: &'a [Descriptor],
    }
    let bytes = encode(&Unchecked {
        keypoints: &short.keypoints,
        descriptors: &short.descriptors,
    });
    assert!(refused::<Features>(&bytes, "misaligned").contains("400 keypoints but 399"));
    let bytes = round_trip(&f.keypoints[3]);
    let k: KeyPoint = decode(&bytes).unwrap();
    assert_eq!(k.response.to_bits(), f.keypoints[3].response.to_bits());
}

#[test]
fn query_results_round_trip() {
    let voc = vocabulary();
    let words = u32::try_from(voc.word_count()).unwrap();
    let mut db = Database::new(voc.scoring(), words, DirectIndex::None).unwrap();
    let mut rng = Rng(3);
    let bows: Vec<_> = (0..5)
        .map(|_| voc.transform(&features(&mut rng).descriptors))
        .collect();
    for b in &bows {
        db.add(b.clone(), None).unwrap();
    }
    let results = db.query(&bows[2], 5, None).unwrap();
    assert_eq!(results.len(), 5);
    assert_eq!(results[0].entry, 2);
    let bytes = round_trip(&results);
    truncations_are_refused::<Vec<QueryResult>>(&bytes);
    let at_least = db.query_at_least(&bows[2], 3, None, 0.0).unwrap();
    round_trip(&at_least);
    truncations_are_refused::<ThresholdedResults>(&encode(&at_least));
}

#[test]
fn loop_candidates_and_detections_round_trip_and_inconsistent_ones_are_refused() {
    let voc = vocabulary();
    let mut detector = LoopDetector::new(voc, LoopDetectorParams::default()).unwrap();
    let f = features(&mut Rng(4));
    // The same features seen again, 25 px to the right: a homography (translation) verifies.
    let mut moved = f.clone();
    for k in &mut moved.keypoints {
        k.x += 25.0;
    }
    detector.insert(KeyframeInput::new(0, 0.0, f)).unwrap();
    detector.insert(KeyframeInput::new(1, 1.0, moved)).unwrap();
    let candidate = detector.verify(1, 0).unwrap().expect("the pair verifies");
    assert!(candidate.inlier_count > 100);
    let bytes = round_trip(&candidate);
    truncations_are_refused::<LoopCandidate>(&bytes);
    let detection = Detection {
        status: DetectionStatus::LoopDetected,
        candidate: Some(candidate.clone()),
        best_match: Some(0),
    };
    round_trip(&detection);
    round_trip(&Detection {
        status: DetectionStatus::NoGroups,
        candidate: None,
        best_match: None,
    });

    let mut miscounted = candidate.clone();
    miscounted.inlier_count += 1;
    let err = refused::<LoopCandidate>(&encode(&miscounted), "miscounted");
    assert!(err.contains("inlier_count"), "{err}");
    let mut short = candidate.clone();
    short.inliers.pop();
    let err = refused::<LoopCandidate>(&encode(&short), "short inliers");
    assert!(err.contains("inlier flags"), "{err}");
    for (status, candidate) in [
        (DetectionStatus::LowScores, Some(candidate.clone())),
        (DetectionStatus::LoopDetected, None),
    ] {
        let bad = Detection {
            status,
            candidate,
            best_match: None,
        };
        let err = refused::<Detection>(&encode(&bad), "inconsistent detection");
        assert!(err.contains("Detection"), "{err}");
    }
    round_trip(&GeometricModel::Homography([
        [1.0, 0.0, -0.1],
        [0.0, 1.0, 0.0],
        [0.0, 0.0, 1.0],
    ]));
}

#[test]
fn parameter_structs_round_trip() {
    round_trip(&OrbParams::default());
    round_trip(&TrainParams::default());
    round_trip(&LoopDetectorParams::default());
    round_trip(&LoopDetectorParams::covisibility());
    round_trip(&DirectIndex::Levels(2));
}
