//! Sequential retrieval on the 100 real drive frames: with a vocabulary trained on the other
//! half of the drive (never on the queried frames), index every other frame of a half, query
//! the rest; the top-1 result must lie within ±2 frames for at least 90 % of the queries.
//! Reads real data: `#[ignore]`d, run in CI with `--include-ignored`.

mod common;

use rayon::prelude::*;
use thermal_vpr::database::{Database, DirectIndex};
use thermal_vpr::features::orb::{OrbExtractor, OrbParams};
use thermal_vpr::preprocess::{Preprocessor, Rescale};
use thermal_vpr::progress::NoProgress;
use thermal_vpr::vocabulary::{TrainParams, Vocabulary};
use thermal_vpr::{Descriptor, Extractor, ThermalFrame};

fn descriptors(paths: &[std::path::PathBuf]) -> Vec<Vec<Descriptor>> {
    let orb = OrbExtractor::new(OrbParams::orbslam_defaults().with_n_features(1000)).unwrap();
    paths
        .par_iter()
        .map(|p| {
            let frame = ThermalFrame::load(p).unwrap();
            orb.extract(&Rescale::MinMax.apply(&frame).unwrap())
                .unwrap()
                .descriptors
        })
        .collect()
}

/// Returns (correct, queries) for queries in `test` (frame indices `offset..offset+50`).
fn fold(train: &[Vec<Descriptor>], test: &[Vec<Descriptor>]) -> (usize, usize) {
    let vocabulary = Vocabulary::train(train, &TrainParams::default(), &NoProgress).unwrap();
    let mut db = Database::new(
        vocabulary.scoring(),
        vocabulary.word_count() as u32,
        DirectIndex::None,
    )
    .unwrap();
    let mut frame_of_entry = Vec::new();
    for (i, d) in test.iter().enumerate().step_by(2) {
        let id = db.add(vocabulary.transform(d), None).unwrap();
        assert_eq!(id as usize, frame_of_entry.len());
        frame_of_entry.push(i);
    }
    let mut correct = 0;
    let mut queries = 0;
    for (i, d) in test.iter().enumerate().skip(1).step_by(2) {
        let top = db.query(&vocabulary.transform(d), 1, None).unwrap();
        let retrieved = frame_of_entry[top[0].entry as usize];
        queries += 1;
        if retrieved.abs_diff(i) <= 2 {
            correct += 1;
        } else {
            eprintln!("query frame {i}: top-1 is frame {retrieved}");
        }
    }
    (correct, queries)
}

#[test]
#[ignore = "reads real data (set THERMAL_VPR_DATA)"]
fn drive_frames_retrieve_their_neighbours() {
    let frames = common::drive_frames();
    let all = descriptors(&frames);
    let (first, second) = all.split_at(50);
    let (c1, q1) = fold(second, first);
    let (c2, q2) = fold(first, second);
    let recall = (c1 + c2) as f64 / (q1 + q2) as f64;
    eprintln!(
        "top-1 within ±2 frames: {c1}/{q1} (first half), {c2}/{q2} (second half), {:.1} %",
        100.0 * recall
    );
    assert!(recall >= 0.90, "top-1 recall {recall:.3} < 0.90");
}
