//! Vocabulary tree: hand-checked trees and vectors, IDF, training edge cases, determinism
//! across thread counts, native and ORBvoc.txt round trips, properties of transform.
//!
//! Scores are not compared here (the scoring functions live in `scoring.rs`): vectors equal
//! bit for bit give equal scores under any scoring.

use proptest::prelude::*;
use thermal_vpr::bow::BowVector;
use thermal_vpr::progress::{NoProgress, ProgressEvent, Stage};
use thermal_vpr::scoring::ScoringType;
use thermal_vpr::vocabulary::{TrainParams, Vocabulary, WeightingType};
use thermal_vpr::{Descriptor, Error};

/// SplitMix64, for test data only.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn descriptor(&mut self) -> Descriptor {
        let mut d = [0u8; 32];
        for c in d.chunks_mut(8) {
            c.copy_from_slice(&self.next().to_le_bytes());
        }
        Descriptor(d)
    }
}

/// `images` images of `per_image` descriptors, each a noisy copy (about 20 flipped bits) of
/// one of `prototypes` random prototypes.
fn clustered(
    images: usize,
    per_image: usize,
    prototypes: usize,
    seed: u64,
) -> Vec<Vec<Descriptor>> {
    let mut r = Rng(seed);
    let protos: Vec<Descriptor> = (0..prototypes).map(|_| r.descriptor()).collect();
    (0..images)
        .map(|_| {
            (0..per_image)
                .map(|_| {
                    let mut d = protos[(r.next() % prototypes as u64) as usize];
                    for _ in 0..20 {
                        let bit = (r.next() % 256) as usize;
                        d.0[bit / 8] ^= 1 << (bit % 8);
                    }
                    d
                })
                .collect()
        })
        .collect()
}

fn d_with(first_byte: u8, rest: u8) -> Descriptor {
    let mut d = Descriptor([rest; 32]);
    d.0[0] = first_byte;
    d
}

// A = 0, B = A with byte 0 set, C = all ones, D = C with byte 0 cleared.
fn abcd() -> [Descriptor; 4] {
    [
        d_with(0, 0),
        d_with(0xff, 0),
        d_with(0xff, 0xff),
        d_with(0, 0xff),
    ]
}

fn toy_images() -> Vec<Vec<Descriptor>> {
    let [a, b, c, d] = abcd();
    vec![vec![a, a, b], vec![c, d, d], vec![a, c]]
}

fn toy(weighting: WeightingType, scoring: ScoringType) -> Vocabulary {
    let params = TrainParams {
        k: 2,
        depth: 2,
        weighting,
        scoring,
        ..TrainParams::default()
    };
    Vocabulary::train(&toy_images(), &params, &NoProgress).unwrap()
}

#[test]
fn hand_checked_k2_l2_tree() {
    let voc = toy(WeightingType::TfIdf, ScoringType::L1);
    let [a, b, c, d] = abcd();
    // Root → 2 groups {A, B} and {C, D}, each → 2 leaves: 7 nodes, 4 words, DBoW2 order.
    assert_eq!(voc.node_count(), 7);
    assert_eq!(voc.word_count(), 4);
    assert_eq!(voc.children(0), Some(1..3));
    assert_eq!(voc.children(1), Some(3..5));
    assert_eq!(voc.children(2), Some(5..7));
    for (node, word) in [(3, 0), (4, 1), (5, 2), (6, 3)] {
        assert_eq!(voc.word_of_node(node), Some(word));
    }
    assert_eq!(voc.word_of_node(1), None);
    assert_eq!(voc.word_nodes(), vec![3, 4, 5, 6]);
    // Group centres: majority of {A, A, B, A} is A; of {C, D, D, C} is C (tie → 1).
    let groups: Vec<Descriptor> = [1, 2].map(|n| *voc.node_descriptor(n).unwrap()).to_vec();
    assert!(groups.contains(&a) && groups.contains(&c), "{groups:?}");
    // Each of A, B, C, D is its own word; A and B under one group, C and D under the other.
    let words = [a, b, c, d].map(|x| voc.quantise(&x));
    let mut sorted = words.to_vec();
    sorted.sort();
    assert_eq!(sorted, vec![0, 1, 2, 3]);
    assert_eq!(words[0] / 2, words[1] / 2);
    assert_eq!(words[2] / 2, words[3] / 2);
    assert_eq!(voc.node_path(&b)[1], voc.node_path(&a)[1]);
    // IDF = ln(N / Nᵢ) with N = 3 images: A in images 1, 3; B in 1; C in 2, 3; D in 2.
    let (ln15, ln3) = ((3.0f64 / 2.0).ln(), (3.0f64).ln());
    let w = |x: &Descriptor| voc.word_weight(voc.quantise(x)).unwrap();
    assert_eq!([w(&a), w(&b), w(&c), w(&d)], [ln15, ln3, ln15, ln3]);
    // Image 1 = [A, A, B]: TF-IDF, L1.
    let v = voc.transform(&toy_images()[0]);
    let s = 2.0 * ln15 + ln3;
    assert_eq!(v.len(), 2);
    assert_eq!(v.get(words[0]), Some(2.0 * ln15 / s));
    assert_eq!(v.get(words[1]), Some(ln3 / s));
}

#[test]
fn every_weighting_and_normalisation_on_the_toy_tree() {
    let (ln15, ln3) = ((3.0f64 / 2.0).ln(), (3.0f64).ln());
    let [a, b, ..] = abcd();
    let image = toy_images()[0].clone(); // A, A, B
    let check = |weighting, scoring, want_a: f64, want_b: f64| {
        let voc = toy(weighting, scoring);
        let v = voc.transform(&image);
        let (wa, wb) = (voc.quantise(&a), voc.quantise(&b));
        assert_eq!(v.get(wa), Some(want_a), "{weighting:?} {scoring:?}");
        assert_eq!(v.get(wb), Some(want_b), "{weighting:?} {scoring:?}");
    };
    // TF: weights 1, counts 2 and 1.
    check(WeightingType::Tf, ScoringType::L1, 2.0 / 3.0, 1.0 / 3.0);
    check(
        WeightingType::Tf,
        ScoringType::L2,
        2.0 / 5f64.sqrt(),
        1.0 / 5f64.sqrt(),
    );
    // Dot does not normalise; TF and TF-IDF divide by the number of distinct words (2).
    check(WeightingType::Tf, ScoringType::Dot, 2.0 / 2.0, 1.0 / 2.0);
    check(
        WeightingType::TfIdf,
        ScoringType::Dot,
        (ln15 + ln15) / 2.0,
        ln3 / 2.0,
    );
    // IDF: each word once.
    check(
        WeightingType::Idf,
        ScoringType::L1,
        ln15 / (ln15 + ln3),
        ln3 / (ln15 + ln3),
    );
    check(WeightingType::Idf, ScoringType::Dot, ln15, ln3);
    // BINARY: presence.
    check(WeightingType::Binary, ScoringType::ChiSquare, 0.5, 0.5);
    check(WeightingType::Binary, ScoringType::Dot, 1.0, 1.0);
}

#[test]
fn direct_index_levels_and_zero_weight_words() {
    let voc = toy(WeightingType::TfIdf, ScoringType::L1);
    let [a, b, c, d] = abcd();
    let image = vec![a, c, b, a, d];
    let (v, fv) = voc.transform_with_direct_index(&image, 1);
    assert_eq!(v, voc.transform(&image));
    // Level L − 1 = 1: the two group nodes.
    let ga = voc.node_path(&a)[1];
    let gc = voc.node_path(&c)[1];
    assert_eq!(fv.len(), 2);
    assert_eq!(fv.get(ga), Some(&[0u32, 2, 3][..]));
    assert_eq!(fv.get(gc), Some(&[1u32, 4][..]));
    // levels_up 0 → the leaves; levels_up ≥ L → the root.
    let (_, leaves) = voc.transform_with_direct_index(&image, 0);
    assert_eq!(leaves.len(), 4);
    let (_, root) = voc.transform_with_direct_index(&image, 7);
    assert_eq!(root.get(0), Some(&[0u32, 1, 2, 3, 4][..]));
    // Words of weight 0 are skipped in both outputs: A's word after stopping weights < 0.5.
    let mut stopped = voc.clone();
    assert_eq!(
        stopped.stop_words(0.5),
        2,
        "ln 1.5 ≈ 0.405 < 0.5 for A and C"
    );
    let (v, fv) = stopped.transform_with_direct_index(&image, 1);
    assert_eq!(v.len(), 2);
    assert_eq!(v.get(voc.quantise(&a)), None);
    assert_eq!(fv.get(ga), Some(&[2u32][..]));
    assert_eq!(fv.get(gc), Some(&[4u32][..]));
    assert_ne!(stopped.fingerprint(), voc.fingerprint());
}

#[test]
fn idf_counts_images_not_features() {
    // Word of X appears 10 times in image 1 only; Y once in each of the 4 images.
    let x = d_with(0, 0);
    let y = d_with(0xff, 0xff);
    let mut images = vec![vec![y]; 4];
    images[0].extend(std::iter::repeat_n(x, 10));
    let params = TrainParams {
        k: 2,
        depth: 1,
        ..TrainParams::default()
    };
    let voc = Vocabulary::train(&images, &params, &NoProgress).unwrap();
    assert_eq!(voc.word_weight(voc.quantise(&x)), Some((4.0f64 / 1.0).ln()));
    assert_eq!(voc.word_weight(voc.quantise(&y)), Some(0.0), "ln(4/4)");
    // A word in every image weighs 0 and is skipped, as in DBoW2.
    assert_eq!(voc.transform(&[y]), BowVector::new());
}

#[test]
fn fewer_descriptors_than_k_and_duplicates() {
    let [a, b, c, _] = abcd();
    let voc = Vocabulary::train(&[vec![a, b, c]], &TrainParams::default(), &NoProgress).unwrap();
    // DBoW2: at most k descriptors → one child (word) per descriptor.
    assert_eq!(voc.word_count(), 3);
    assert_eq!(voc.node_count(), 4);
    assert_eq!([a, b, c].map(|x| voc.quantise(&x)), [0, 1, 2]);
    // Duplicates within a small node become separate words; a query always reaches the first,
    // so the second is never seen in training and gets weight 0 (DBoW2's value).
    let voc = Vocabulary::train(&[vec![a, a]], &TrainParams::default(), &NoProgress).unwrap();
    assert_eq!(voc.word_count(), 2);
    assert_eq!(voc.word_weights(), &[0.0, 0.0], "ln(1/1) and never seen");
    // Many duplicates with fewer distinct values than k: empty clusters must not appear.
    let images: Vec<Vec<Descriptor>> = (0..5).map(|_| [a, b, c].repeat(20)).collect();
    let voc = Vocabulary::train(&images, &TrainParams::default(), &NoProgress).unwrap();
    assert_eq!(
        voc.children(0),
        Some(1..4),
        "3 distinct values → 3 children"
    );
    for n in 1..4 {
        assert!(
            voc.word_of_node(n).is_some(),
            "identical members make a leaf"
        );
    }
}

#[test]
fn empty_inputs_and_bad_parameters_are_typed_errors() {
    let p = TrainParams::default();
    assert!(matches!(
        Vocabulary::train(&[], &p, &NoProgress),
        Err(Error::Empty(_))
    ));
    assert!(matches!(
        Vocabulary::train(&[vec![], vec![]], &p, &NoProgress),
        Err(Error::Empty(_))
    ));
    let one = vec![vec![Descriptor::default()]];
    for (k, depth) in [(1, 5), (256, 5), (10, 0), (10, 33)] {
        let p = TrainParams {
            k,
            depth,
            ..TrainParams::default()
        };
        assert!(matches!(
            Vocabulary::train(&one, &p, &NoProgress),
            Err(Error::InvalidParameter { .. })
        ));
    }
}

fn train_in_pool(threads: usize, images: &[Vec<Descriptor>], params: &TrainParams) -> Vec<u8> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(|| {
            Vocabulary::train(images, params, &NoProgress)
                .unwrap()
                .to_bytes()
        })
}

#[test]
fn same_seed_same_bytes_on_one_and_two_threads() {
    // Large enough for the data-parallel paths (≥ 8192 descriptors in a node).
    let images = clustered(40, 500, 300, 17);
    let params = TrainParams {
        k: 8,
        depth: 4,
        seed: 42,
        ..TrainParams::default()
    };
    let one = train_in_pool(1, &images, &params);
    let two = train_in_pool(2, &images, &params);
    assert!(one == two, "vocabulary differs between 1 and 2 threads");
    let other_seed = TrainParams {
        seed: 43,
        ..params.clone()
    };
    assert!(
        train_in_pool(2, &images, &other_seed) != two,
        "the seed has no effect"
    );
}

#[test]
fn progress_reaches_the_totals() {
    let images = clustered(10, 300, 50, 3);
    let last = std::sync::Mutex::new(Vec::<(Stage, u64, u64)>::new());
    let report = |e: &ProgressEvent<'_>| last.lock().unwrap().push((e.stage, e.done, e.total));
    Vocabulary::train(&images, &TrainParams::default(), &report).unwrap();
    let reports = last.into_inner().unwrap();
    let ends = |stage| {
        let r: Vec<_> = reports.iter().filter(|p| p.0 == stage).collect();
        assert!(r.iter().all(|p| p.1 <= p.2));
        r.iter().map(|p| (p.1, p.2)).max().unwrap()
    };
    assert_eq!(ends(Stage::Clustering), (3000, 3000));
    assert_eq!(ends(Stage::Weighting), (10, 10));
}

#[test]
fn native_round_trip_is_exact() {
    let images = clustered(12, 400, 120, 9);
    let params = TrainParams {
        k: 6,
        depth: 4,
        ..TrainParams::default()
    };
    let voc = Vocabulary::train(&images, &params, &NoProgress).unwrap();
    let bytes = voc.to_bytes();
    let back = Vocabulary::from_bytes(&bytes).unwrap();
    assert_eq!(back, voc);
    assert_eq!(back.to_bytes(), bytes);
    assert_eq!(back.fingerprint(), voc.fingerprint());
    let dir = tempfile::tempdir().unwrap();
    for name in ["voc.tvv", "voc.TVV"] {
        let path = dir.path().join(name);
        voc.save_any(&path).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), bytes);
        let loaded = Vocabulary::load_any(&path).unwrap();
        assert_eq!(loaded, voc);
        // SAFETY: nothing modifies the temporary file while it is mapped.
        let mapped = unsafe { Vocabulary::load_mapped(&path) }.unwrap();
        assert_eq!(mapped, voc);
        assert_eq!(mapped.to_bytes(), bytes);
        assert_eq!(mapped.fingerprint(), voc.fingerprint());
        let mut stopped = mapped.clone();
        stopped.stop_words(0.5);
        assert_eq!(
            mapped, voc,
            "stopping words in a clone changed the mapped original"
        );
        for im in &images {
            assert_eq!(mapped.transform(im), voc.transform(im));
        }
        for im in &images {
            assert_eq!(loaded.transform(im), voc.transform(im));
            assert_eq!(
                loaded.transform_with_direct_index(im, 2),
                voc.transform_with_direct_index(im, 2)
            );
        }
    }
}

#[test]
fn orbvoc_round_trip_is_exact() {
    let images = clustered(12, 400, 120, 10);
    for (weighting, scoring) in [
        (WeightingType::TfIdf, ScoringType::L1),
        (WeightingType::Binary, ScoringType::Dot),
    ] {
        let params = TrainParams {
            k: 5,
            depth: 4,
            weighting,
            scoring,
            ..TrainParams::default()
        };
        let voc = Vocabulary::train(&images, &params, &NoProgress).unwrap();
        let text = voc.to_orbvoc_string();
        assert!(text.starts_with(&format!("5 4  {} {}\n", scoring.code(), weighting.code())));
        assert!(text.ends_with('\n'));
        let back = Vocabulary::from_orbvoc_str(&text).unwrap();
        assert_eq!(back, voc, "tree or weights changed through ORBvoc.txt");
        assert_eq!(back.to_orbvoc_string(), text);
        assert_eq!(back.to_bytes(), voc.to_bytes());
        assert_eq!(back.fingerprint(), voc.fingerprint());
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("ORBvoc.TXT");
        voc.save_any(&path).unwrap();
        let loaded = Vocabulary::load_any(&path).unwrap();
        for im in &images {
            assert_eq!(loaded.transform(im), voc.transform(im));
        }
    }
}

#[test]
fn orbvoc_export_refuses_a_tree_orb_slam_cannot_read() {
    let images = clustered(4, 300, 60, 11);
    let params = TrainParams {
        k: 21,
        depth: 1,
        ..TrainParams::default()
    };
    let voc = Vocabulary::train(&images, &params, &NoProgress).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ORBvoc.txt");
    assert!(matches!(
        voc.save_any(&path),
        Err(Error::InvalidParameter { .. })
    ));
    assert!(!path.exists());
    assert!(voc.write_orbvoc(Vec::new()).is_err());
    // The native format has no such limit.
    voc.save_any(dir.path().join("v.tvv")).unwrap();
}

/// A small file in ORB-SLAM's own layout (6 significant digits, trailing newline).
const ORBVOC_SMALL: &str = "2 2  0 0
0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0  0
0 0 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255  0
1 1 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0  0.405465
1 1 255 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0  1.09861
2 1 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255  0.405465
2 1 0 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255 255  1.09861
";

#[test]
fn orbvoc_written_by_orb_slam_is_read_as_orb_slam_reads_it() {
    let voc = Vocabulary::from_orbvoc_str(ORBVOC_SMALL).unwrap();
    assert_eq!((voc.k(), voc.depth()), (2, 2));
    assert_eq!(
        (voc.weighting(), voc.scoring()),
        (WeightingType::TfIdf, ScoringType::L1)
    );
    // 7 nodes, not 8: the phantom node ORB-SLAM makes of the trailing newline is skipped.
    assert_eq!(voc.node_count(), 7);
    assert_eq!(voc.word_count(), 4);
    assert_eq!(voc.word_weights(), &[0.405465, 1.09861, 0.405465, 1.09861]);
    let [a, b, c, d] = abcd();
    assert_eq!([a, b, c, d].map(|x| voc.quantise(&x)), [0, 1, 2, 3]);
    // More blank lines at the end are skipped too; Windows line ends are accepted.
    let crlf = ORBVOC_SMALL.replace('\n', "\r\n") + "\n\n";
    assert_eq!(Vocabulary::from_orbvoc_str(&crlf).unwrap(), voc);
    // Exported: same layout, same numbers.
    assert_eq!(voc.to_orbvoc_string(), ORBVOC_SMALL);
}

#[test]
fn orbvoc_errors_name_the_line() {
    let lines: Vec<&str> = ORBVOC_SMALL.lines().collect();
    let with = |i: usize, new: &str| {
        let mut l = lines.clone();
        l[i] = new;
        l.join("\n") + "\n"
    };
    let cases = [
        (with(0, "21 2  0 0"), "line 1"),
        (with(0, "2 2 0"), "line 1"),
        (with(0, "2 2 0 4"), "line 1"),
        (
            with(
                3,
                "7 1 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0  1",
            ),
            "line 4",
        ),
        (
            with(
                3,
                "1 1 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0  1",
            ),
            "line 4",
        ),
        (
            with(
                3,
                "1 1 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0  1",
            ),
            "line 4",
        ),
        (
            with(
                3,
                "1 1 256 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0  1",
            ),
            "line 4",
        ),
        (
            with(
                3,
                "1 1 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0  nan",
            ),
            "line 4",
        ),
        (
            with(
                3,
                "1 2 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0  1",
            ),
            "line 4",
        ),
        (
            with(
                4,
                "2 1 255 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0  1",
            ),
            "line 7",
        ),
        (
            with(
                4,
                "2 1 255 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0  1",
            )
            .replacen("\n2 1 255 255", "\n1 1 255 255", 1),
            "line 6",
        ),
        (
            with(
                5,
                "3 1 255 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0  1",
            ),
            "line 6",
        ),
        (with(2, ""), "line 3"),
    ];
    for (text, loc) in cases {
        match Vocabulary::from_orbvoc_str(&text) {
            Err(Error::Format {
                location: Some(l), ..
            }) => assert_eq!(l, loc, "{text}"),
            other => panic!("expected a format error at {loc}, got {other:?}\n{text}"),
        }
    }
    // An internal node without children; a node deeper than L; more than k children.
    let no_children = lines[..3].join("\n") + "\n";
    assert!(matches!(
        Vocabulary::from_orbvoc_str(&no_children),
        Err(Error::Format { .. })
    ));
    let deeper = ORBVOC_SMALL.replacen("2 2  0 0", "2 1  0 0", 1);
    assert!(matches!(
        Vocabulary::from_orbvoc_str(&deeper),
        Err(Error::Format { .. })
    ));
    assert!(matches!(
        Vocabulary::from_orbvoc_str(""),
        Err(Error::Format { .. })
    ));
    assert!(matches!(
        Vocabulary::from_orbvoc_str("10 6  0 0\n"),
        Err(Error::Format { .. })
    ));
}

/// DBoW2's transform written from the description against the public accessors only:
/// descend by strict `<`, then weight, merge and normalise.
fn reference_transform(voc: &Vocabulary, descs: &[Descriptor]) -> BowVector {
    let mut map = std::collections::BTreeMap::<u32, f64>::new();
    for d in descs {
        let mut node = 0;
        let word = loop {
            let kids = voc.children(node).unwrap();
            let mut best = (u32::MAX, 0);
            for c in kids {
                let dist = d.hamming(voc.node_descriptor(c).unwrap());
                if dist < best.0 {
                    best = (dist, c);
                }
            }
            node = best.1;
            if let Some(w) = voc.word_of_node(node) {
                break w;
            }
        };
        let w = voc.word_weight(word).unwrap();
        if w > 0.0 {
            if voc.weighting().accumulates() {
                *map.entry(word).or_insert(0.0) += w;
            } else {
                map.entry(word).or_insert(w);
            }
        }
    }
    let mut v = BowVector::from_sorted(map.into_iter().collect()).unwrap();
    match voc.scoring().normalisation() {
        thermal_vpr::scoring::Normalisation::None => {
            if voc.weighting().accumulates() {
                let n = v.len() as f64;
                let e: Vec<_> = v.entries().iter().map(|&(w, x)| (w, x / n)).collect();
                v = BowVector::from_sorted(e).unwrap();
            }
        }
        norm => v.normalise(norm),
    }
    v
}

fn property_vocabulary() -> &'static Vocabulary {
    static VOC: std::sync::OnceLock<Vocabulary> = std::sync::OnceLock::new();
    VOC.get_or_init(|| {
        let params = TrainParams {
            k: 6,
            depth: 4,
            ..TrainParams::default()
        };
        Vocabulary::train(&clustered(20, 300, 100, 77), &params, &NoProgress).unwrap()
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn transform_is_sorted_normalised_in_range_and_matches_reference(
        seeds in proptest::collection::vec(any::<u64>(), 0..200),
        scoring in 0u8..6,
        weighting in 0u8..4,
    ) {
        let mut voc = property_vocabulary().clone();
        voc.set_scoring(ScoringType::from_code(scoring).unwrap());
        let descs: Vec<Descriptor> = seeds.iter().map(|&s| Rng(s).descriptor()).collect();
        let v = voc.transform(&descs);
        prop_assert!(v.entries().windows(2).all(|w| w[0].0 < w[1].0));
        prop_assert!(v.entries().iter().all(|&(w, x)| (w as usize) < voc.word_count() && x > 0.0));
        let norm: f64 = match voc.scoring().normalisation() {
            thermal_vpr::scoring::Normalisation::L1 => v.entries().iter().map(|e| e.1.abs()).sum(),
            thermal_vpr::scoring::Normalisation::L2 => v.entries().iter().map(|e| e.1 * e.1).sum::<f64>().sqrt(),
            thermal_vpr::scoring::Normalisation::None => 1.0,
        };
        if !v.is_empty() {
            prop_assert!((norm - 1.0).abs() < 1e-12, "norm {}", norm);
        }
        prop_assert_eq!(&v, &reference_transform(&voc, &descs));
        let (v2, fv) = voc.transform_with_direct_index(&descs, 2);
        prop_assert_eq!(&v2, &v);
        let indexed: usize = fv.entries().iter().map(|(_, f)| f.len()).sum();
        let positive = descs.iter().filter(|d| voc.word_weight(voc.quantise(d)).unwrap() > 0.0).count();
        prop_assert_eq!(indexed, positive);
        // Other weightings re-use the same tree through the ORBvoc header.
        let text = voc.to_orbvoc_string();
        let (head, rest) = text.split_once('\n').unwrap();
        let fields: Vec<&str> = head.split_whitespace().collect();
        let other = format!("{} {}  {} {}\n{}", fields[0], fields[1], fields[2], weighting, rest);
        let voc2 = Vocabulary::from_orbvoc_str(&other).unwrap();
        prop_assert_eq!(voc2.transform(&descs), reference_transform(&voc2, &descs));
    }
}

#[test]
fn round_trips_reproduce_scores_for_every_scoring() {
    let images = clustered(10, 300, 100, 11);
    for scoring in ScoringType::ALL {
        let params = TrainParams {
            k: 5,
            depth: 4,
            scoring,
            ..TrainParams::default()
        };
        let voc = Vocabulary::train(&images, &params, &NoProgress).unwrap();
        let native = Vocabulary::from_bytes(&voc.to_bytes()).unwrap();
        let text = Vocabulary::from_orbvoc_str(&voc.to_orbvoc_string()).unwrap();
        let bows = |v: &Vocabulary| images.iter().map(|im| v.transform(im)).collect::<Vec<_>>();
        let (original, native, text) = (bows(&voc), bows(&native), bows(&text));
        for i in 0..images.len() {
            for j in 0..images.len() {
                let s = scoring.score(&original[i], &original[j]).to_bits();
                assert_eq!(
                    s,
                    scoring.score(&native[i], &native[j]).to_bits(),
                    "{scoring:?}"
                );
                assert_eq!(
                    s,
                    scoring.score(&text[i], &text[j]).to_bits(),
                    "{scoring:?}"
                );
            }
        }
    }
}

/// The bytes the `thermal-vpr-vocab` crate ships (for crates.io users without a clone) load as
/// the repository's vocabulary file, with the fingerprint its docs state.
#[test]
fn the_vocabulary_crate_ships_the_repository_vocabulary() {
    let shipped = thermal_vpr::Vocabulary::from_bytes(thermal_vpr_vocab::THERMAL_K10L5).unwrap();
    let file = concat!(env!("CARGO_MANIFEST_DIR"), "/vocab/thermal-k10L5.tvv");
    assert_eq!(shipped, thermal_vpr::Vocabulary::load(file).unwrap());
    assert_eq!(
        format!("{:016x}", shipped.fingerprint()),
        "90aa57812f440bd5"
    );
}
