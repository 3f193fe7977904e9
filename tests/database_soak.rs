//! Concurrency soak of [`Database`] under the documented pattern (module docs of
//! `thermal_vpr::database`): the database in an `RwLock`, two threads querying through `&self`
//! under read guards while a third adds, removes and compacts under the write guard, 10⁶
//! operations in all. Every operation takes a global sequence number while it holds its
//! guard, so the numbers follow the lock order; the log is then replayed in that order on a
//! fresh database on one thread, and every answer (entry ids, scores bit for bit, common
//! words, added ids, removal outcomes) must equal the concurrent run's.
//!
//! `#[ignore]`d (18 s in release on the shared 2-core machine, 15 s of CPU); CI runs it with `--include-ignored`:
//! `cargo test --release --test database_soak -- --include-ignored`. `TVPR_SOAK_OPS` sets the
//! operation count.

use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::RwLock;
use std::time::Instant;

use thermal_vpr::bow::BowVector;
use thermal_vpr::scoring::ScoringType;
use thermal_vpr::{Database, DirectIndex, EntryId, QueryResult};

const WORDS: u32 = 2000;
/// Entries the writer keeps the database around (it adds below, removes above).
const TARGET_ENTRIES: usize = 400;

/// SplitMix64: a seeded generator without dependencies.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn below(&mut self, n: u64) -> u64 {
        self.next() % n
    }

    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// 10–30 distinct words of a 2000-word vocabulary, positive values, L1-normalised. Words
/// are drawn from a skewed range (a quarter from the first 300) so that entries share words.
fn random_bow(rng: &mut Rng) -> BowVector {
    let n = 10 + rng.below(21) as usize;
    let mut words: Vec<u32> = Vec::with_capacity(n);
    while words.len() < n {
        let w = if rng.below(4) == 0 {
            rng.below(300) as u32
        } else {
            rng.below(u64::from(WORDS)) as u32
        };
        if !words.contains(&w) {
            words.push(w);
        }
    }
    words.sort_unstable();
    let values: Vec<f64> = words.iter().map(|_| 0.05 + rng.unit()).collect();
    let sum: f64 = values.iter().sum();
    BowVector::from_sorted(
        words
            .into_iter()
            .zip(values.iter().map(|v| v / sum))
            .collect(),
    )
    .expect("strictly increasing words, positive values")
}

#[derive(Clone, Debug)]
enum Op {
    Query {
        bow: BowVector,
        max_results: usize,
        max_id: Option<EntryId>,
    },
    QueryAtLeast {
        bow: BowVector,
        max_results: usize,
        max_id: Option<EntryId>,
        min_score: f64,
    },
    QueryParallel {
        bow: BowVector,
        max_results: usize,
        max_id: Option<EntryId>,
    },
    QueryBatch {
        bows: Vec<BowVector>,
        max_results: usize,
    },
    Add(BowVector),
    Remove(EntryId),
    Compact,
}

/// A result as bits: entry id, score's bits, common words.
type Bits = Vec<(EntryId, u64, u32)>;

#[derive(Clone, Debug, PartialEq, Eq)]
enum Answer {
    Results(Bits),
    Thresholded(Bits, Option<(EntryId, u64, u32)>),
    Batch(Vec<Bits>),
    Added(EntryId),
    Removed(bool),
    Compacted(usize),
}

fn bits(r: &QueryResult) -> (EntryId, u64, u32) {
    (r.entry, r.score.to_bits(), r.common_words)
}

fn all_bits(rs: &[QueryResult]) -> Bits {
    rs.iter().map(bits).collect()
}

/// Runs the query `op` on `db` (through `&Database`, as under a read guard).
fn read(db: &Database, op: &Op) -> Answer {
    match op {
        Op::Query {
            bow,
            max_results,
            max_id,
        } => Answer::Results(all_bits(&db.query(bow, *max_results, *max_id).unwrap())),
        Op::QueryAtLeast {
            bow,
            max_results,
            max_id,
            min_score,
        } => {
            let t = db
                .query_at_least(bow, *max_results, *max_id, *min_score)
                .unwrap();
            Answer::Thresholded(all_bits(&t.results), t.best.as_ref().map(bits))
        }
        Op::QueryParallel {
            bow,
            max_results,
            max_id,
        } => Answer::Results(all_bits(
            &db.query_parallel(bow, *max_results, *max_id).unwrap(),
        )),
        Op::QueryBatch { bows, max_results } => Answer::Batch(
            db.query_batch(bows, *max_results, None)
                .unwrap()
                .iter()
                .map(|r| all_bits(r))
                .collect(),
        ),
        _ => unreachable!("a write is not run on a read guard"),
    }
}

/// Runs `op` on `db`, a write or a query.
fn write(db: &mut Database, op: &Op) -> Answer {
    match op {
        Op::Add(bow) => Answer::Added(db.add(bow.clone(), None).unwrap()),
        Op::Remove(id) => Answer::Removed(db.remove(*id).is_ok()),
        Op::Compact => {
            db.compact();
            Answer::Compacted(db.len())
        }
        query => read(db, query),
    }
}

fn new_database() -> Database {
    Database::new(ScoringType::L1, WORDS, DirectIndex::None).unwrap()
}

/// A reader's next query: a random vector or a stored entry's (an exact match), a result
/// count among 1, 4, 10 and 50 (now and then 0: all), and sometimes an id bound.
fn reader_op(rng: &mut Rng, db: &Database) -> Op {
    let next = db.next_id();
    let bow = match db.entry_bow(rng.below(u64::from(next.max(1))) as EntryId) {
        Some(b) if rng.below(3) == 0 => b.clone(),
        _ => random_bow(rng),
    };
    let max_results = match rng.below(33) {
        32 => 0,
        i => [1, 4, 10, 50][i as usize % 4],
    };
    let max_id = (rng.below(4) == 0).then(|| rng.below(u64::from(next) + 1) as EntryId);
    match rng.below(10) {
        0..=3 => Op::Query {
            bow,
            max_results,
            max_id,
        },
        4..=6 => Op::QueryAtLeast {
            bow,
            max_results,
            max_id,
            min_score: rng.unit() * 0.3,
        },
        7 | 8 => Op::QueryParallel {
            bow,
            max_results,
            max_id,
        },
        _ => Op::QueryBatch {
            bows: vec![bow, random_bow(rng)],
            max_results,
        },
    }
}

/// One logged operation: sequence number (lock order), operation, answer.
type Logged = (u64, Op, Answer);

#[test]
#[ignore = "10^6 operations (about 20 s in release); CI runs it with --include-ignored"]
fn concurrent_queries_and_writes_equal_a_sequential_replay() {
    let total: u64 = std::env::var("TVPR_SOAK_OPS")
        .ok()
        .map_or(1_000_000, |v| v.parse().expect("TVPR_SOAK_OPS is a count"));
    // Each reader runs 40 % of the operations, the writer 20 % (adds, removes, a compaction
    // now and then, and queries through the write guard).
    let reader_ops = total * 2 / 5;
    let writer_ops = total - 2 * reader_ops;

    let db = RwLock::new(new_database());
    let seq = AtomicU64::new(0);
    let started = Instant::now();
    let logs: Vec<Vec<Logged>> = std::thread::scope(|s| {
        let readers: Vec<_> = (0..2u64)
            .map(|r| {
                let (db, seq) = (&db, &seq);
                s.spawn(move || {
                    let mut rng = Rng(0x5eed_0000 + r);
                    let mut log = Vec::with_capacity(reader_ops as usize);
                    for _ in 0..reader_ops {
                        let guard = db.read().unwrap();
                        let op = reader_op(&mut rng, &guard);
                        let n = seq.fetch_add(1, Ordering::SeqCst);
                        let answer = read(&guard, &op);
                        drop(guard);
                        log.push((n, op, answer));
                    }
                    log
                })
            })
            .collect();
        let writer = s.spawn(|| {
            let mut rng = Rng(0xa11ce);
            let mut live: Vec<EntryId> = Vec::new();
            let mut log = Vec::with_capacity(writer_ops as usize);
            for _ in 0..writer_ops {
                // Prepared outside the lock (as a SLAM back end would), applied under it.
                let op = match rng.below(1000) {
                    0 => Op::Compact,
                    // A removal of an id never added (refused).
                    1..=9 => Op::Remove(rng.below(u64::from(WORDS)) as EntryId + 1_000_000),
                    10..=99 => {
                        let bow = random_bow(&mut rng);
                        Op::Query {
                            bow,
                            max_results: 10,
                            max_id: None,
                        }
                    }
                    _ if live.len() < TARGET_ENTRIES / 2
                        || (live.len() < 2 * TARGET_ENTRIES && rng.below(2) == 0) =>
                    {
                        Op::Add(random_bow(&mut rng))
                    }
                    _ => {
                        let i = rng.below(live.len() as u64) as usize;
                        Op::Remove(live.swap_remove(i))
                    }
                };
                let mut guard = db.write().unwrap();
                let n = seq.fetch_add(1, Ordering::SeqCst);
                let answer = write(&mut guard, &op);
                drop(guard);
                if let Answer::Added(id) = answer {
                    live.push(id);
                }
                log.push((n, op, answer));
            }
            log
        });
        let mut logs: Vec<_> = readers.into_iter().map(|h| h.join().unwrap()).collect();
        logs.push(writer.join().unwrap());
        logs
    });
    let concurrent = started.elapsed();

    let mut log: Vec<Logged> = logs.into_iter().flatten().collect();
    log.sort_unstable_by_key(|l| l.0);
    assert_eq!(log.len() as u64, total);
    assert!(
        log.iter().enumerate().all(|(i, l)| l.0 == i as u64),
        "sequence numbers are 0..{total}, each once"
    );

    let replay_started = Instant::now();
    let mut fresh = new_database();
    let mut mismatches = 0u64;
    let mut first = None;
    let (mut queries, mut writes, mut returned) = (0u64, 0u64, 0u64);
    for (n, op, answer) in &log {
        let again = write(&mut fresh, op);
        match &again {
            Answer::Results(r) => returned += r.len() as u64,
            Answer::Thresholded(r, _) => returned += r.len() as u64,
            Answer::Batch(b) => returned += b.iter().map(|r| r.len() as u64).sum::<u64>(),
            _ => {}
        }
        match op {
            Op::Add(_) | Op::Remove(_) | Op::Compact => writes += 1,
            _ => queries += 1,
        }
        if again != *answer {
            mismatches += 1;
            first.get_or_insert((*n, op.clone(), answer.clone(), again));
        }
    }
    let replay = replay_started.elapsed();
    let final_len = db.read().unwrap().len();
    eprintln!(
        "soak: {total} operations ({queries} queries returning {returned} results, {writes} \
         writes; {final_len} entries at the end): concurrent {concurrent:.2?}, replay \
         {replay:.2?}, {mismatches} mismatches"
    );
    assert_eq!(
        mismatches, 0,
        "first mismatch (seq, op, concurrent answer, replayed answer): {first:#?}"
    );
    assert!(
        returned > total / 2,
        "the queries found entries ({returned} results)"
    );
    assert!(writes > total / 10, "{writes} writes");
    assert_eq!(fresh.len(), final_len);
}
