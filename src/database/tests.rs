//! Unit tests of the database: queries against brute-force scoring, removal, `max_id`,
//! input validation, concurrency and the file format.

use super::*;
use crate::scoring::ScoringType;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

const WORDS: u32 = 300;

/// A random vector over `WORDS` words, skewed to low ids so that entries share words (many
/// share ≥ 5, so χ² and Bhattacharyya return results), normalised for `scoring`.
fn random_bow(rng: &mut StdRng, scoring: ScoringType) -> BowVector {
    let n = rng.random_range(1..60);
    let pairs = (0..n)
        .map(|_| {
            let u: f64 = rng.random();
            ((u * u * WORDS as f64) as u32, rng.random_range(0.01..1.0))
        })
        .collect();
    let mut v = BowVector::from_unsorted(pairs);
    v.normalise(scoring.normalisation());
    v
}

fn random_db(rng: &mut StdRng, scoring: ScoringType, n: usize) -> Database {
    let mut db = Database::new(scoring, WORDS, DirectIndex::None).unwrap();
    for _ in 0..n {
        db.add(random_bow(rng, scoring), None).unwrap();
    }
    db
}

fn common_words(a: &BowVector, b: &BowVector) -> u32 {
    a.entries()
        .iter()
        .filter(|&&(w, _)| b.get(w).is_some())
        .count() as u32
}

/// The query answer computed from `ScoringType::score` over every entry.
fn brute_force(
    db: &Database,
    q: &BowVector,
    max_results: usize,
    max_id: Option<EntryId>,
) -> Vec<QueryResult> {
    let s = db.scoring();
    let min_common = match s {
        ScoringType::ChiSquare | ScoringType::Bhattacharyya => MIN_COMMON_WORDS,
        _ => 1,
    };
    let mut all: Vec<QueryResult> = db
        .ids()
        .filter(|&id| max_id.is_none_or(|m| id < m))
        .filter_map(|id| {
            let bow = db.entry_bow(id).unwrap();
            let c = common_words(q, bow);
            (c >= min_common).then(|| QueryResult {
                entry: id,
                score: s.score(q, bow),
                common_words: c,
            })
        })
        .collect();
    all.sort_by(|a, b| {
        s.cmp_best_first(a.score, b.score)
            .then(a.entry.cmp(&b.entry))
    });
    if max_results > 0 {
        all.truncate(max_results);
    }
    all
}

fn assert_same(s: ScoringType, got: &[QueryResult], want: &[QueryResult]) {
    assert_eq!(got.len(), want.len(), "{s:?}: result count");
    for (g, w) in got.iter().zip(want) {
        assert_eq!(g.entry, w.entry, "{s:?}: {got:?} vs {want:?}");
        assert_eq!(g.common_words, w.common_words, "{s:?}");
        // Scores are ScoringType::score itself, to the last bit, for every scoring.
        assert_eq!(
            g.score.to_bits(),
            w.score.to_bits(),
            "{s:?}: {} vs {}",
            g.score,
            w.score
        );
    }
}

#[test]
fn database_is_send_and_sync() {
    fn check<T: Send + Sync>() {}
    check::<Database>();
}

#[test]
fn query_equals_brute_force_for_every_scoring() {
    let mut rng = StdRng::seed_from_u64(1);
    for s in ScoringType::ALL {
        let db = random_db(&mut rng, s, 150);
        for _ in 0..20 {
            let q = random_bow(&mut rng, s);
            for (n, max_id) in [(0, None), (5, None), (1, None), (7, Some(60)), (0, Some(0))] {
                let got = db.query(&q, n, max_id).unwrap();
                assert_same(s, &got, &brute_force(&db, &q, n, max_id));
            }
        }
        // χ² and Bhattacharyya must actually have dropped entries with < 5 common words.
        if matches!(s, ScoringType::ChiSquare | ScoringType::Bhattacharyya) {
            let q = random_bow(&mut rng, s);
            let all = db.query(&q, 0, None).unwrap();
            assert!(all.iter().all(|r| r.common_words >= MIN_COMMON_WORDS));
        }
    }
}

#[test]
fn query_at_least_is_the_query_cut_at_the_threshold_and_its_best_entry() {
    let mut rng = StdRng::seed_from_u64(11);
    for s in ScoringType::ALL {
        let mut db = random_db(&mut rng, s, 150);
        for id in (0..150).step_by(7) {
            db.remove(id).unwrap();
        }
        let worse_than_all = if s.higher_is_better() {
            f64::NEG_INFINITY
        } else {
            f64::INFINITY
        };
        for _ in 0..20 {
            let q = random_bow(&mut rng, s);
            for (n, max_id) in [(0, None), (5, None), (1, None), (7, Some(60)), (0, Some(0))] {
                let all = brute_force(&db, &q, 0, max_id);
                // Thresholds: every 5th exact score (equality keeps the entry), between two,
                // and beyond either end.
                let mut thresholds: Vec<f64> = all.iter().step_by(5).map(|r| r.score).collect();
                if all.len() >= 2 {
                    thresholds.push(0.5 * (all[0].score + all[1].score));
                }
                thresholds.extend([worse_than_all, -worse_than_all]);
                for m in thresholds {
                    let got = db.query_at_least(&q, n, max_id, m).unwrap();
                    let want: Vec<QueryResult> = brute_force(&db, &q, n, max_id)
                        .into_iter()
                        .filter(|r| s.cmp_best_first(r.score, m).is_le())
                        .collect();
                    assert_same(s, &got.results, &want);
                    let best = got.best.map(|b| vec![b]).unwrap_or_default();
                    assert_same(s, &best, &brute_force(&db, &q, 1, max_id));
                }
            }
        }
    }
    let db = random_db(&mut rng, ScoringType::L1, 10);
    assert!(db
        .query_at_least(&random_bow(&mut rng, ScoringType::L1), 5, None, f64::NAN)
        .is_err());
}

#[test]
fn an_entry_is_its_own_best_match() {
    let mut rng = StdRng::seed_from_u64(2);
    for s in ScoringType::ALL
        .into_iter()
        .filter(|s| s.self_score_is_best())
    {
        let db = random_db(&mut rng, s, 100);
        for id in db.ids().filter(|&id| db.entry_bow(id).unwrap().len() >= 5) {
            let q = db.entry_bow(id).unwrap().clone();
            let top = db.query(&q, 1, None).unwrap();
            let own = s.score(&q, &q);
            // The top score is the self-score (another entry may tie, e.g. under L2 rounding).
            assert!(
                s.cmp_best_first(own, top[0].score) != std::cmp::Ordering::Greater
                    || (own - top[0].score).abs() < 1e-7,
                "{s:?}: entry {id} self {own}, top {:?}",
                top[0]
            );
        }
    }
}

#[test]
fn max_id_keeps_ids_strictly_below() {
    let mut rng = StdRng::seed_from_u64(3);
    let db = random_db(&mut rng, ScoringType::L1, 50);
    let q = db.entry_bow(20).unwrap().clone();
    let r = db.query(&q, 0, Some(20)).unwrap();
    assert!(!r.is_empty() && r.iter().all(|x| x.entry < 20));
    assert_eq!(db.query(&q, 1, Some(21)).unwrap()[0].entry, 20);
    assert!(db.query(&q, 0, Some(0)).unwrap().is_empty());
}

#[test]
fn removed_entries_are_never_returned_and_ids_not_reused() {
    let mut rng = StdRng::seed_from_u64(4);
    for s in ScoringType::ALL {
        let mut db = random_db(&mut rng, s, 80);
        let mut removed = Vec::new();
        // Remove 60 of 80 (compaction runs along the way), querying after each removal.
        for step in 0..60 {
            let ids: Vec<_> = db.ids().collect();
            let id = ids[rng.random_range(0..ids.len())];
            db.remove(id).unwrap();
            removed.push(id);
            assert!(!db.contains(id) && db.entry_bow(id).is_none());
            let q = if step % 2 == 0 {
                random_bow(&mut rng, s)
            } else {
                BowVector::from_sorted(vec![]).unwrap()
            };
            let got = db.query(&q, 0, None).unwrap();
            assert!(got.iter().all(|r| !removed.contains(&r.entry)));
            assert_same(s, &got, &brute_force(&db, &q, 0, None));
        }
        assert_eq!(db.len(), 20);
        let id = db.add(random_bow(&mut rng, s), None).unwrap();
        assert_eq!(id, 80, "ids are never reused");
        assert!(db.remove(removed[0]).is_err(), "double removal");
        assert!(db.remove(1000).is_err(), "unknown id");
        assert_eq!(
            db.postings(),
            db.ids()
                .map(|i| db.entry_bow(i).unwrap().len())
                .sum::<usize>()
        );
    }
}

#[test]
fn remove_everything_then_add() {
    let mut rng = StdRng::seed_from_u64(5);
    let mut db = random_db(&mut rng, ScoringType::L1, 10);
    for id in 0..10 {
        db.remove(id).unwrap();
    }
    assert!(db.is_empty() && db.postings() == 0);
    let q = random_bow(&mut rng, ScoringType::L1);
    assert!(db.query(&q, 0, None).unwrap().is_empty());
    assert_eq!(db.add(q.clone(), None).unwrap(), 10);
    assert_eq!(db.query(&q, 0, None).unwrap()[0].entry, 10);
}

#[test]
fn direct_indexes_that_break_the_invariant_are_refused_and_valid_ones_round_trip() {
    let mut db = Database::new(ScoringType::L1, 10, DirectIndex::Levels(1)).unwrap();
    let bow = BowVector::from_sorted(vec![(3, 0.5), (7, 0.5)]).unwrap();
    // from_pairs of pairs that are not a transform's paths builds these; each would be saved
    // and then refused on load. (Deserialisation refuses them, and the other breaks of the
    // invariant, itself: see bow.rs.)
    for pairs in [
        vec![(5, 1), (5, 1)], // a feature twice
        vec![(4, 1), (5, 1)], // a feature under two nodes
    ] {
        let fv = FeatureVector::from_pairs(pairs.clone());
        assert!(
            matches!(
                db.add(bow.clone(), Some(fv)),
                Err(Error::InvalidParameter {
                    name: "features",
                    ..
                })
            ),
            "{pairs:?}"
        );
        assert!(db.is_empty(), "{pairs:?}: the database changed");
    }
    let good = FeatureVector::from_pairs(vec![(5, 2), (4, 0), (5, 1)]);
    good.check().unwrap();
    db.add(bow, Some(good.clone())).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("db.tvdb");
    db.save(&path, 7).unwrap();
    let loaded = Database::load(&path, Some(7)).unwrap();
    assert_eq!(loaded.feature_vector(0), Some(&good));
}

#[test]
fn an_l1_score_of_zero_is_positive_zero_and_meets_a_zero_threshold() {
    // |1e-17 − 1| − 1e-17 − 1 rounds to exactly 0: the score was −0, which sorts below +0.
    let mut db = Database::new(ScoringType::L1, 10, DirectIndex::None).unwrap();
    db.add(BowVector::from_sorted(vec![(7, 1.0)]).unwrap(), None)
        .unwrap();
    let q = BowVector::from_sorted(vec![(7, 1e-17), (8, 1.0)]).unwrap();
    let all = db.query(&q, 10, None).unwrap();
    assert_eq!(all.len(), 1);
    assert_eq!(all[0].score.to_bits(), 0.0f64.to_bits());
    let at_least = db.query_at_least(&q, 10, None, 0.0).unwrap();
    assert_eq!(at_least.results, all);
}

#[test]
fn invalid_vectors_are_typed_errors() {
    let mut db = Database::new(ScoringType::L1, 10, DirectIndex::None).unwrap();
    let bad_id = BowVector::from_sorted(vec![(3, 0.5), (10, 0.5)]).unwrap();
    let cases = [
        bad_id,
        BowVector::from_sorted(vec![(1, f64::NAN)]).unwrap(),
        BowVector::from_sorted(vec![(1, f64::INFINITY)]).unwrap(),
        BowVector::from_sorted(vec![(1, 0.0)]).unwrap(),
        BowVector::from_sorted(vec![(1, -0.5)]).unwrap(),
    ];
    for v in &cases {
        assert!(
            matches!(
                db.add(v.clone(), None),
                Err(Error::InvalidParameter { name: "bow", .. })
            ),
            "{v:?}"
        );
        assert!(
            matches!(
                db.query(v, 1, None),
                Err(Error::InvalidParameter { name: "query", .. })
            ),
            "{v:?}"
        );
        assert!(db.query_batch(std::slice::from_ref(v), 1, None).is_err());
    }
    assert!(
        db.is_empty(),
        "failed adds must leave the database unchanged"
    );
    let fv = FeatureVector::from_pairs(vec![(1, 0)]);
    let ok = BowVector::from_sorted(vec![(1, 1.0)]).unwrap();
    assert!(matches!(
        db.add(ok, Some(fv)),
        Err(Error::InvalidParameter {
            name: "features",
            ..
        })
    ));
    assert!(Database::new(ScoringType::L1, 0, DirectIndex::None).is_err());
}

#[test]
fn direct_index_is_kept() {
    let mut db = Database::new(ScoringType::L1, 10, DirectIndex::Levels(2)).unwrap();
    let fv = FeatureVector::from_pairs(vec![(4, 0), (4, 2), (9, 1)]);
    let a = db
        .add(
            BowVector::from_sorted(vec![(1, 1.0)]).unwrap(),
            Some(fv.clone()),
        )
        .unwrap();
    let b = db
        .add(BowVector::from_sorted(vec![(2, 1.0)]).unwrap(), None)
        .unwrap();
    assert_eq!(db.feature_vector(a), Some(&fv));
    assert_eq!(db.feature_vector(b), None);
    assert_eq!(db.direct_index(), DirectIndex::Levels(2));
}

#[test]
fn many_threads_query_at_once() {
    let mut rng = StdRng::seed_from_u64(6);
    let db = random_db(&mut rng, ScoringType::L1, 300);
    let queries: Vec<_> = (0..64)
        .map(|_| random_bow(&mut rng, ScoringType::L1))
        .collect();
    let expected: Vec<_> = queries
        .iter()
        .map(|q| db.query(q, 5, None).unwrap())
        .collect();
    std::thread::scope(|scope| {
        for t in 0..4 {
            let (db, queries, expected) = (&db, &queries, &expected);
            scope.spawn(move || {
                for round in 0..10 {
                    for (k, q) in queries.iter().enumerate().skip((t + round) % 3) {
                        assert_eq!(&db.query(q, 5, None).unwrap(), &expected[k]);
                    }
                }
            });
        }
    });
    assert_eq!(db.query_batch(&queries, 5, None).unwrap(), expected);
}

#[test]
fn save_load_round_trip_reproduces_queries() {
    let mut rng = StdRng::seed_from_u64(7);
    let dir = tempfile::tempdir().unwrap();
    for s in ScoringType::ALL {
        let mut db = Database::new(s, WORDS, DirectIndex::Levels(3)).unwrap();
        for k in 0..120u32 {
            let fv = (k % 3 != 0)
                .then(|| FeatureVector::from_pairs((0..k % 17).map(|f| (f % 5 * 11, f)).collect()));
            db.add(random_bow(&mut rng, s), fv).unwrap();
        }
        for id in [0, 7, 8, 50, 119] {
            db.remove(id).unwrap();
        }
        let path = dir.path().join(format!("{s:?}.tvdb"));
        db.save(&path, 0xfeed).unwrap();
        let back = Database::load(&path, Some(0xfeed)).unwrap();
        // SAFETY: nothing else touches the temporary folder's files.
        let mapped = unsafe { Database::load_mapped(&path, Some(0xfeed)) }.unwrap();
        assert_eq!(mapped.to_bytes(0xfeed), db.to_bytes(0xfeed));
        assert_eq!(std::fs::read(&path).unwrap(), db.to_bytes(0xfeed));
        assert_eq!(back.to_bytes(0xfeed), db.to_bytes(0xfeed));
        assert_eq!(back.ids().collect::<Vec<_>>(), db.ids().collect::<Vec<_>>());
        assert_eq!((back.next_id(), back.len(), back.scoring()), (120, 115, s));
        for id in db.ids() {
            assert_eq!(back.entry_bow(id), db.entry_bow(id));
            assert_eq!(back.feature_vector(id), db.feature_vector(id));
        }
        for _ in 0..10 {
            let q = random_bow(&mut rng, s);
            assert_eq!(
                back.query(&q, 0, None).unwrap(),
                db.query(&q, 0, None).unwrap()
            );
        }
        let err = Database::load(&path, Some(0xbeef)).unwrap_err();
        assert!(err.to_string().contains("fingerprint"), "{err}");
        // SAFETY: as above.
        let err = unsafe { Database::load_mapped(&path, Some(0xbeef)) }.unwrap_err();
        assert!(err.to_string().contains("fingerprint"), "{err}");
        let bytes = std::fs::read(&path).unwrap();
        for cut in [0, 20, bytes.len() - 1] {
            let short = dir.path().join("short.tvdb");
            std::fs::write(&short, &bytes[..cut]).unwrap();
            // SAFETY: as above.
            let err = unsafe { Database::load_mapped(&short, None) }.unwrap_err();
            assert!(matches!(err, Error::Format { .. }), "{cut} bytes: {err:?}");
        }
        assert_eq!(
            Database::fingerprint_of(&db.to_bytes(0xfeed)).unwrap(),
            0xfeed
        );
    }
}

#[test]
fn truncated_and_bit_flipped_files_are_typed_errors() {
    let mut rng = StdRng::seed_from_u64(8);
    let mut db = Database::new(ScoringType::L1, WORDS, DirectIndex::Levels(1)).unwrap();
    for k in 0..4u32 {
        let fv = FeatureVector::from_pairs((0..k).map(|f| (f, f)).collect());
        db.add(random_bow(&mut rng, ScoringType::L1), Some(fv))
            .unwrap();
    }
    let bytes = db.to_bytes(1);
    for len in 0..bytes.len() {
        assert!(
            matches!(
                Database::from_bytes(&bytes[..len], None),
                Err(Error::Format { .. })
            ),
            "truncated to {len}"
        );
    }
    for bit in (0..bytes.len() * 8).step_by(7) {
        let mut b = bytes.clone();
        b[bit / 8] ^= 1 << (bit % 8);
        assert!(
            matches!(
                Database::from_bytes(&b, None),
                Err(Error::Format { .. } | Error::Checksum { .. })
            ),
            "bit {bit} flipped"
        );
    }
    let mut padded = bytes.clone();
    padded.push(0);
    assert!(Database::from_bytes(&padded, None).is_err());
}

/// Rewrites the checksum of a modified file image so that the parser behind it is reached.
pub(crate) fn fix_checksum(bytes: &mut [u8]) {
    let n = bytes.len() - io::CHECKSUM_LEN;
    let sum = twox_hash::XxHash3_64::oneshot(&bytes[..n]);
    bytes[n..].copy_from_slice(&sum.to_le_bytes());
}

#[test]
fn hostile_fields_behind_a_valid_checksum_are_typed_errors() {
    let mut db = Database::new(ScoringType::L1, 100, DirectIndex::Levels(1)).unwrap();
    db.add(
        BowVector::from_sorted(vec![(3, 0.25), (7, 0.75)]).unwrap(),
        Some(FeatureVector::from_pairs(vec![(2, 0), (5, 1)])),
    )
    .unwrap();
    let good = db.to_bytes(9);
    assert!(Database::from_bytes(&good, None).is_ok());
    // Entry record at 48: id, n = 2, m = 2, words 3 7 at 60, values at 68, nodes at 84,
    // counts at 92, features at 100.
    let patches: &[(usize, &[u8], &str)] = &[
        (8, &1u32.to_le_bytes(), "version 1 (CRC-32)"),
        (8, &2u32.to_le_bytes(), "version 2 (no manifest)"),
        (8, &4u32.to_le_bytes(), "version 4"),
        (12, &[9], "scoring"),
        (13, &[7], "direct index kind"),
        (14, &[1], "reserved"),
        (20, &0u32.to_le_bytes(), "word count"),
        (20, &7u32.to_le_bytes(), "word id ≥ word count"),
        (24, &0u32.to_le_bytes(), "next id"),
        (28, &u32::MAX.to_le_bytes(), "huge entry count"),
        (28, &0u32.to_le_bytes(), "trailing bytes"),
        (48, &5u32.to_le_bytes(), "id ≥ next id"),
        (52, &u32::MAX.to_le_bytes(), "huge word count of entry"),
        (52, &3u32.to_le_bytes(), "misaligned entry"),
        (56, &u32::MAX.to_le_bytes(), "feature vector marker"),
        (56, &0x4000_0000u32.to_le_bytes(), "huge node count"),
        (60, &7u32.to_le_bytes(), "unsorted words"),
        (68, &f64::NAN.to_le_bytes(), "NaN value"),
        (68, &(-1.0f64).to_le_bytes(), "negative value"),
        (84, &5u32.to_le_bytes(), "unsorted nodes"),
        (92, &0u32.to_le_bytes(), "empty node"),
        (92, &u32::MAX.to_le_bytes(), "huge feature count"),
    ];
    for &(at, patch, what) in patches {
        let mut b = good.clone();
        b[at..at + patch.len()].copy_from_slice(patch);
        fix_checksum(&mut b);
        let r = Database::from_bytes(&b, None);
        assert!(matches!(r, Err(Error::Format { .. })), "{what}: {r:?}");
    }
    // A full database (every id below 2³² − 1 used) loads, and refuses to add.
    let mut b = good.clone();
    b[24..28].copy_from_slice(&u32::MAX.to_le_bytes());
    fix_checksum(&mut b);
    let mut full = Database::from_bytes(&b, None).unwrap();
    assert_eq!((full.next_id(), full.len()), (u32::MAX, 1));
    let err = full
        .add(
            BowVector::from_sorted(vec![(3, 1.0)]).unwrap(),
            Some(FeatureVector::from_pairs(vec![(2, 0)])),
        )
        .unwrap_err();
    assert!(
        err.to_string().contains("entry ids have been used"),
        "{err}"
    );
    // A huge entry count that the ids allow: refused by the room check before allocating.
    let mut b = good.clone();
    b[24..28].copy_from_slice(&(u32::MAX - 1).to_le_bytes());
    b[28..32].copy_from_slice(&(u32::MAX - 1).to_le_bytes());
    fix_checksum(&mut b);
    let err = Database::from_bytes(&b, None).unwrap_err();
    assert!(err.to_string().contains("needs more than"), "{err}");
    // A feature vector in a database without direct index.
    let mut b = good.clone();
    b[13] = 0;
    b[16..20].copy_from_slice(&0u32.to_le_bytes());
    fix_checksum(&mut b);
    assert!(matches!(
        Database::from_bytes(&b, None),
        Err(Error::Format { .. })
    ));
}

#[test]
fn near_ties_at_f32_resolution_are_ranked_exactly() {
    // Entries that differ from a base vector by relative perturbations around f32's
    // resolution (6e-8) on a few words: their f32 postings round up or down unpredictably,
    // so phase 1 misorders them and only the exact re-scoring of every candidate within the
    // error bound gets the ranking right.
    let mut rng = StdRng::seed_from_u64(9);
    for s in ScoringType::ALL {
        let base = random_bow(&mut rng, s);
        let base = if base.len() < 8 {
            let mut v =
                BowVector::from_unsorted((0..20).map(|w| (w * 7, 1.0 + w as f64)).collect());
            v.normalise(s.normalisation());
            v
        } else {
            base
        };
        let mut db = Database::new(s, WORDS, DirectIndex::None).unwrap();
        for _ in 0..200 {
            let mut pairs = base.entries().to_vec();
            for _ in 0..3 {
                let i = rng.random_range(0..pairs.len());
                pairs[i].1 *= 1.0 + rng.random_range(-3e-7..3e-7);
            }
            let mut v = BowVector::from_sorted(pairs).unwrap();
            v.normalise(s.normalisation());
            db.add(v, None).unwrap();
        }
        for n in [1, 2, 3, 5, 10, 0] {
            let got = db.query(&base, n, None).unwrap();
            assert_same(s, &got, &brute_force(&db, &base, n, None));
        }
    }
}

#[test]
fn dense_posting_lists_give_the_same_answers() {
    // 1500 entries over 300 skewed words: the most common words are in > 70 % of the
    // entries, so their lists turn dense; removals then thin them out again.
    let mut rng = StdRng::seed_from_u64(10);
    for s in ScoringType::ALL {
        let mut db = random_db(&mut rng, s, 1500);
        let dense = db.index.lists_dense();
        assert!(dense > 0, "{s:?}: no dense list");
        let queries: Vec<_> = (0..8).map(|_| random_bow(&mut rng, s)).collect();
        for q in &queries {
            for (n, max_id) in [(5, None), (3, Some(700)), (0, Some(1100))] {
                assert_same(
                    s,
                    &db.query(q, n, max_id).unwrap(),
                    &brute_force(&db, q, n, max_id),
                );
            }
        }
        for id in (0..1500).filter(|id| id % 3 != 0) {
            db.remove(id).unwrap();
        }
        for q in &queries {
            assert_same(
                s,
                &db.query(q, 5, None).unwrap(),
                &brute_force(&db, q, 5, None),
            );
        }
        let back = Database::from_bytes(&db.to_bytes(3), Some(3)).unwrap();
        for q in &queries {
            assert_eq!(
                back.query(q, 5, None).unwrap(),
                db.query(q, 5, None).unwrap()
            );
        }
    }
}

#[test]
fn a_query_split_across_threads_equals_the_sequential_query_and_brute_force() {
    // 140,000 entries: three blocks of 65,536 slots, so 2 and 3 threads split the query at
    // block boundaries (the third block is partial); removals leave dead slots in every part
    // and the common words turn dense.
    let mut rng = StdRng::seed_from_u64(18);
    for s in ScoringType::ALL {
        let mut db = Database::new(s, WORDS, DirectIndex::None).unwrap();
        for _ in 0..140_000 {
            let n = rng.random_range(1..12);
            let pairs = (0..n)
                .map(|_| {
                    let u: f64 = rng.random();
                    ((u * u * WORDS as f64) as u32, rng.random_range(0.01..1.0))
                })
                .collect();
            let mut v = BowVector::from_unsorted(pairs);
            v.normalise(s.normalisation());
            db.add(v, None).unwrap();
        }
        for id in (0..140_000).step_by(7) {
            db.remove(id).unwrap();
        }
        let queries: Vec<_> = (0..4).map(|_| random_bow(&mut rng, s)).collect();
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            for q in &queries {
                for (n, max_id) in [(5, None), (1, None), (20, Some(100_000)), (5, Some(60_000))] {
                    let split = pool.install(|| db.query_parallel(q, n, max_id).unwrap());
                    assert_same(s, &split, &db.query(q, n, max_id).unwrap());
                    if threads == 2 && n == 5 {
                        assert_same(s, &split, &brute_force(&db, q, n, max_id));
                    }
                }
            }
        }
        assert!(db
            .query_parallel(&BowVector::new(), 5, None)
            .unwrap()
            .is_empty());
    }
}

#[test]
fn memory_usage_counts_postings_and_shrink_to_fit_releases_spare_room() {
    let mut rng = StdRng::seed_from_u64(19);
    let mut db = random_db(&mut rng, ScoringType::L1, 2000);
    let before = db.memory_usage();
    // Every posting takes 4 bytes at least, every stored word 16.
    assert!(before.inverted_index >= 4 * db.postings(), "{before:?}");
    assert!(before.entries >= 16 * db.postings(), "{before:?}");
    assert_eq!(before.direct_index, 0);
    let q = random_bow(&mut rng, ScoringType::L1);
    let answer = db.query(&q, 5, None).unwrap();
    db.shrink_to_fit();
    let after = db.memory_usage();
    assert!(
        after.inverted_index <= before.inverted_index,
        "{after:?} vs {before:?}"
    );
    assert_eq!(db.query(&q, 5, None).unwrap(), answer);
    assert_eq!(after.total(), after.inverted_index + after.entries);
}

#[test]
fn early_terminated_l1_queries_equal_brute_force() {
    // Keyframes of a drive over 3000 words of skewed popularity: each keeps half of the
    // previous one's words and draws the rest, so the common words are in most entries
    // and a revisit query has a few near-duplicates: the case early termination is for.
    const VOCAB: u32 = 3000;
    let mut rng = StdRng::seed_from_u64(20);
    let draw = |rng: &mut StdRng| {
        let u: f64 = rng.random();
        (u * u * u * VOCAB as f64) as u32
    };
    let weigh = |words: &[u32]| {
        let mut v = BowVector::from_unsorted(
            words
                .iter()
                .map(|&w| (w, 1.0 + (w as f64 + 1.0).ln()))
                .collect(),
        );
        v.normalise(ScoringType::L1.normalisation());
        v
    };
    let mut db = Database::new(ScoringType::L1, VOCAB, DirectIndex::None).unwrap();
    let mut tracks: Vec<Vec<u32>> = Vec::new();
    let mut previous: Vec<u32> = Vec::new();
    for _ in 0..20_000 {
        let mut words: Vec<u32> = previous
            .iter()
            .copied()
            .filter(|_| rng.random_bool(0.5))
            .collect();
        while words.len() < 120 {
            words.push(draw(&mut rng));
        }
        db.add(weigh(&words), None).unwrap();
        tracks.push(words.clone());
        previous = words;
    }
    for id in (0..20_000).step_by(11) {
        db.remove(id).unwrap();
    }
    let before = super::early_termination::TAKEN.with(|t| t.get());
    for _ in 0..30 {
        let of = &tracks[rng.random_range(0..tracks.len())];
        let mut words: Vec<u32> = of
            .iter()
            .copied()
            .filter(|_| rng.random_bool(0.5))
            .collect();
        while words.len() < 120 {
            words.push(draw(&mut rng));
        }
        let q = weigh(&words);
        for (n, max_id) in [(1, None), (5, None), (50, None), (5, Some(12_345))] {
            let want = brute_force(&db, &q, n, max_id);
            let got = db.query(&q, n, max_id).unwrap();
            assert_same(ScoringType::L1, &got, &want);
            // With a threshold: the answer cut where it falls, and the best entry of all.
            let best = brute_force(&db, &q, 1, max_id);
            for m in [want[0].score * 0.5, want[want.len() - 1].score, 2.0] {
                let t = db.query_at_least(&q, n, max_id, m).unwrap();
                let cut: Vec<_> = want.iter().copied().filter(|r| r.score >= m).collect();
                assert_same(ScoringType::L1, &t.results, &cut);
                assert_same(ScoringType::L1, t.best.as_slice(), &best);
            }
        }
    }
    let taken = super::early_termination::TAKEN.with(|t| t.get()) - before;
    // (The top-50 queries are above EARLY_MAX_RESULTS; of the others, those whose probe
    // cannot set θ walk every list.)
    assert!(
        taken >= 30,
        "early termination answered only {taken} of 120 queries"
    );
}

#[test]
fn add_batch_builds_the_database_add_builds_and_refuses_a_bad_batch_whole() {
    let mut rng = StdRng::seed_from_u64(21);
    for s in ScoringType::ALL {
        let mut one = Database::new(s, WORDS, DirectIndex::Levels(2)).unwrap();
        let mut batch = one.clone();
        let first: Vec<_> = (0..900).map(|_| random_bow(&mut rng, s)).collect();
        let second: Vec<_> = (0..700).map(|_| random_bow(&mut rng, s)).collect();
        for b in first.iter().chain(&second) {
            one.add(b.clone(), Some(FeatureVector::from_pairs(vec![(3, 1)])))
                .unwrap();
        }
        let with_fv = |v: &[BowVector]| {
            v.iter()
                .map(|b| (b.clone(), Some(FeatureVector::from_pairs(vec![(3, 1)]))))
                .collect::<Vec<_>>()
        };
        assert_eq!(batch.add_batch(with_fv(&first)).unwrap(), 0..900);
        // A second batch onto a database with lists, some of them dense.
        assert_eq!(batch.add_batch(with_fv(&second)).unwrap(), 900..1600);
        assert_eq!(batch.to_bytes(1), one.to_bytes(1));
        let q = random_bow(&mut rng, s);
        assert_eq!(
            batch.query(&q, 0, None).unwrap(),
            one.query(&q, 0, None).unwrap()
        );
        // A bad entry anywhere refuses the whole batch and names its position.
        let before = batch.to_bytes(1);
        let mut bad = with_fv(&first[..10]);
        bad[7].0 = BowVector::from_unsorted(vec![(WORDS + 3, 1.0)]);
        let err = batch.add_batch(bad).unwrap_err().to_string();
        assert!(err.contains("entry 7 of the batch"), "{err}");
        assert_eq!(batch.to_bytes(1), before);
        assert_eq!(batch.next_id(), 1600);
    }
}
