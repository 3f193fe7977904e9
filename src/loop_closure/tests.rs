//! Unit tests of the detector's bookkeeping: input checks, ordering, covisibility edges,
//! removal. The loop scenarios are in `tests/loop_closure.rs`.

use std::sync::Arc;

use super::*;
use crate::features::{Descriptor, KeyPoint};
use crate::progress::NoProgress;
use crate::rng::SplitMix64;
use crate::scoring::ScoringType;
use crate::vocabulary::TrainParams;

fn random_descriptors(rng: &mut SplitMix64, n: usize) -> Vec<Descriptor> {
    (0..n)
        .map(|_| {
            let mut d = [0u8; 32];
            for chunk in d.chunks_exact_mut(8) {
                chunk.copy_from_slice(&rng.next_u64().to_le_bytes());
            }
            Descriptor(d)
        })
        .collect()
}

fn vocabulary() -> Arc<Vocabulary> {
    let mut rng = SplitMix64::new(1);
    let images: Vec<Vec<Descriptor>> = (0..10).map(|_| random_descriptors(&mut rng, 100)).collect();
    let params = TrainParams {
        k: 4,
        depth: 3,
        ..TrainParams::default()
    };
    Arc::new(Vocabulary::train(&images, &params, &NoProgress).unwrap())
}

fn keyframe(id: u64, t: f64, n: usize, seed: u64) -> KeyframeInput {
    let mut rng = SplitMix64::new(seed);
    let descriptors = random_descriptors(&mut rng, n);
    let keypoints = (0..n)
        .map(|i| KeyPoint {
            x: (i * 7 % 640) as f32,
            y: (i * 13 % 480) as f32,
            angle: (i * 31 % 360) as f32,
            ..KeyPoint::default()
        })
        .collect();
    KeyframeInput {
        id,
        timestamp: t,
        keypoints,
        descriptors,
        covisible: None,
    }
}

fn assert_param_error(r: Result<impl std::fmt::Debug>, needle: &str) {
    match r {
        Err(Error::InvalidParameter { reason, .. }) => {
            assert!(
                reason.contains(needle),
                "{reason:?} does not mention {needle:?}"
            )
        }
        other => panic!("expected InvalidParameter mentioning {needle:?}, got {other:?}"),
    }
}

#[test]
fn detector_is_send_and_sync() {
    fn check<T: Send + Sync>() {}
    check::<LoopDetector>();
}

#[test]
fn inputs_are_validated_and_leave_the_detector_unchanged() {
    let mut d = LoopDetector::new(vocabulary(), LoopDetectorParams::default()).unwrap();
    d.insert(keyframe(5, 1.0, 30, 1)).unwrap();
    let before = d.to_bytes();

    let mut k = keyframe(6, 2.0, 30, 2);
    k.descriptors.pop();
    assert_param_error(d.insert(k), "29 descriptors");
    assert_param_error(d.insert(keyframe(5, 2.0, 30, 2)), "must increase");
    assert_param_error(d.insert(keyframe(4, 2.0, 30, 2)), "must increase");
    assert_param_error(d.insert(keyframe(6, 0.5, 30, 2)), "before the previous");
    assert_param_error(d.insert(keyframe(6, f64::NAN, 30, 2)), "not finite");
    let mut k = keyframe(6, 2.0, 30, 2);
    k.keypoints[3].x = f32::INFINITY;
    assert_param_error(d.insert(k), "keypoint 3");
    assert_param_error(
        d.insert(keyframe(6, 2.0, 30, 2).with_covisible(vec![9])),
        "not in the detector",
    );
    assert_param_error(
        d.insert(keyframe(6, 2.0, 30, 2).with_covisible(vec![5, 5])),
        "listed twice",
    );
    assert_eq!(d.to_bytes(), before, "a refused keyframe changed the state");
    assert_eq!(d.len(), 1);

    // Equal timestamps are fine; a keyframe without features too.
    d.insert(keyframe(6, 1.0, 30, 2).with_covisible(vec![5]))
        .unwrap();
    d.insert(keyframe(7, 1.0, 0, 3)).unwrap();
    assert_eq!(d.keyframe_ids().collect::<Vec<_>>(), vec![5, 6, 7]);
    assert_eq!(d.covisible(5), Some(vec![6]));
}

#[test]
fn detections_follow_insertion_order() {
    let mut d = LoopDetector::new(vocabulary(), LoopDetectorParams::default()).unwrap();
    for i in 0..4 {
        d.insert(keyframe(i, i as f64, 30, i)).unwrap();
    }
    assert_eq!(d.detect(2).unwrap().status, DetectionStatus::TooSoon);
    assert_param_error(d.detect(1), "not newer");
    assert_param_error(d.detect(2), "not newer");
    assert_param_error(d.detect(17), "no keyframe 17");
    d.detect(3).unwrap();
}

#[test]
fn divergence_and_unbounded_scorings_are_refused() {
    for scoring in [ScoringType::Kl, ScoringType::Dot] {
        let mut v = (*vocabulary()).clone();
        v.set_scoring(scoring);
        assert_param_error(
            LoopDetector::new(Arc::new(v), LoopDetectorParams::default()),
            "similarity scoring",
        );
    }
    let mut p = LoopDetectorParams::default();
    p.verification.min_matches = 3;
    assert!(LoopDetector::new(vocabulary(), p).is_err());
}

#[test]
fn direct_index_level_sets_levels_up() {
    let v = vocabulary(); // depth 3
    let d = LoopDetector::new(v.clone(), LoopDetectorParams::default()).unwrap();
    assert_eq!(d.levels_up(), 1);
    let p = LoopDetectorParams {
        direct_index_level: 7,
        ..LoopDetectorParams::default()
    };
    assert_eq!(LoopDetector::new(v, p).unwrap().levels_up(), 0);
}

/// Keyframe `i` holds features `10i .. 10i + 40` of a shared pool (same descriptor, position
/// and angle), so consecutive keyframes share 30 features, keyframes two apart 20, three
/// apart 10.
fn pooled(pool: &[Descriptor], id: u64, i: usize) -> KeyframeInput {
    let range = 10 * i..10 * i + 40;
    KeyframeInput {
        id,
        timestamp: i as f64,
        keypoints: range
            .clone()
            .map(|j| KeyPoint {
                x: (j * 37 % 640) as f32,
                y: (j * 11 % 480) as f32,
                angle: (j * 7 % 360) as f32,
                ..KeyPoint::default()
            })
            .collect(),
        descriptors: pool[range].to_vec(),
        covisible: None,
    }
}

#[test]
fn covisibility_is_derived_from_tracks_and_symmetric() {
    let pool = random_descriptors(&mut SplitMix64::new(9), 200);
    let mut d = LoopDetector::new(vocabulary(), LoopDetectorParams::covisibility()).unwrap();
    for i in 0..6usize {
        d.insert(pooled(&pool, 10 + i as u64, i)).unwrap();
    }
    // Keyframe 12 shares 30 tracks with 11 and 13, 20 with 10 and 14, 10 (< 15) with 15.
    assert_eq!(d.covisible(12), Some(vec![11, 13, 10, 14]));
    assert_eq!(d.covisible(10), Some(vec![11, 12]));
    d.update_covisibility(12, &[15]).unwrap();
    assert_eq!(d.covisible(12), Some(vec![15]));
    assert_eq!(d.covisible(10), Some(vec![11]));
    assert!(d.covisible(15).unwrap().contains(&12));
    d.remove_keyframe(15).unwrap();
    assert_eq!(d.covisible(12), Some(vec![]));
    assert!(!d.contains(15));
    assert_param_error(d.remove_keyframe(15), "no keyframe 15");
    // Removed ids are never accepted again.
    assert_param_error(d.insert(keyframe(15, 9.0, 20, 9)), "must increase");
    // A keyframe sharing nothing is connected to none; one sharing fewer than 15 tracks with
    // every other is connected to its best (ORB-SLAM's rule).
    d.insert(keyframe(16, 10.0, 20, 77)).unwrap();
    assert_eq!(d.covisible(16), Some(vec![]));
    let mut k = pooled(&pool, 17, 4);
    k.timestamp = 11.0;
    k.descriptors.truncate(10);
    k.keypoints.truncate(10);
    d.insert(k).unwrap();
    // It shares its 10 features' tracks with each of 11–14: the first of equal weights.
    assert_eq!(d.covisible(17), Some(vec![11]));
    // The islands strategy keeps no tracks and derives nothing.
    let mut d = LoopDetector::new(vocabulary(), LoopDetectorParams::default()).unwrap();
    d.insert(pooled(&pool, 0, 0)).unwrap();
    d.insert(pooled(&pool, 1, 1)).unwrap();
    assert_eq!(d.covisible(1), Some(vec![]));
}

#[test]
fn a_keyframe_with_the_callers_graph_starts_new_tracks() {
    let pool = random_descriptors(&mut SplitMix64::new(9), 200);
    let covisible_of_the_fourth = |graph: bool| {
        let mut d = LoopDetector::new(vocabulary(), LoopDetectorParams::covisibility()).unwrap();
        for i in 0..4usize {
            let mut k = pooled(&pool, i as u64, i);
            if graph && i == 2 {
                k.covisible = Some(vec![1]);
            }
            d.insert(k).unwrap();
        }
        d.covisible(3).unwrap()
    };
    // Derived throughout: keyframe 3 shares 30 tracks with 2, 20 with 1 (continued through
    // 2) and 10 with 0.
    assert_eq!(covisible_of_the_fourth(false), vec![2, 1]);
    // Keyframe 2 came with its graph, so it was not matched and its features started new
    // tracks: keyframe 3 continues those 30, and shares none with 1 or 0.
    assert_eq!(covisible_of_the_fourth(true), vec![2]);
}

#[test]
fn removal_keeps_lookups_right_through_compaction() {
    let mut d = LoopDetector::new(vocabulary(), LoopDetectorParams::default()).unwrap();
    for i in 0..100u64 {
        d.insert(keyframe(3 * i, i as f64, 10, i)).unwrap();
    }
    for i in (0..100u64).filter(|i| i % 4 != 1) {
        d.remove_keyframe(3 * i).unwrap();
    }
    assert_eq!(d.len(), 25);
    assert_eq!(d.database().len(), 25);
    for i in 0..100u64 {
        assert_eq!(d.contains(3 * i), i % 4 == 1, "keyframe {}", 3 * i);
        assert_eq!(d.timestamp(3 * i).is_some(), i % 4 == 1);
    }
    let ids: Vec<u64> = d.keyframe_ids().collect();
    assert_eq!(
        ids,
        (0..100u64)
            .filter(|i| i % 4 == 1)
            .map(|i| 3 * i)
            .collect::<Vec<_>>()
    );
}

/// The README's "Loop closure for SLAM" example is the doc test of `LoopDetector` without its
/// hidden lines, so the README's code compiles and runs.
#[test]
fn readme_example_is_the_doc_test() {
    let readme = include_str!("../../README.md");
    let section = readme
        .split_once("## Loop closure for SLAM")
        .expect("README has a \"Loop closure for SLAM\" section")
        .1;
    let section = section.split("\n## ").next().unwrap();
    let readme_code = section
        .split_once("```rust\n")
        .expect("the section has a rust block")
        .1
        .split_once("```")
        .unwrap()
        .0;
    let source = include_str!("mod.rs");
    let doc = source
        .split_once("/// # Example (the README's \"Loop closure for SLAM\")")
        .expect("LoopDetector's doc has the README example")
        .1;
    let doc = doc
        .split_once("/// ```\n")
        .unwrap()
        .1
        .split_once("/// ```\n")
        .unwrap()
        .0;
    let visible: String = doc
        .lines()
        .map(|l| {
            l.strip_prefix("///")
                .unwrap()
                .strip_prefix(' ')
                .unwrap_or("")
        })
        .filter(|l| *l != "#" && !l.starts_with("# "))
        .map(|l| format!("{l}\n"))
        .collect();
    assert_eq!(visible, readme_code);
}
