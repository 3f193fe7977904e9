//! The database's answers at scale equal brute-force scoring (issue 18): a database of
//! `TVPR_SCALE_EXACT_ENTRIES` entries (default 10⁶) of real word statistics (the workload of
//! `benches/scale.rs`, `benches/common/scale.rs`), 100 revisit queries, top 5 (and top 50 for
//! ten of them), each answer compared with every entry scored by `ScoringType::score`: the same
//! entries in the same order, the same scores to the last bit. Both the one-thread query
//! (early termination included) and the query split across two threads are checked.
//!
//! Ignored by default: it needs the real drive frames (`$THERMAL_VPR_DATA`) and, at 10⁶, about
//! 20 GB of memory and 10 minutes on 2 cores. `.ci/run` runs it at 10⁵ entries (about a minute):
//!
//! ```sh
//! THERMAL_VPR_DATA=/work/shared/data cargo test --release --test scale_exactness -- --ignored
//! ```

#[path = "../benches/common/mod.rs"]
mod common;

use rayon::prelude::*;
use thermal_vpr::scoring::ScoringType;
use thermal_vpr::{Database, DirectIndex, QueryResult};

const QUERIES: usize = 100;

#[test]
#[ignore = "needs the real drive frames and minutes; run by .ci/run at 10^5 entries"]
fn answers_at_scale_equal_brute_force_scoring() {
    let n: usize = std::env::var("TVPR_SCALE_EXACT_ENTRIES")
        .map(|v| v.parse().expect("TVPR_SCALE_EXACT_ENTRIES: a number"))
        .unwrap_or(1_000_000);
    let w = common::scale::ScaleWorkload::from_drive();
    let scoring = ScoringType::L1;
    let mut db = Database::new(scoring, w.word_count, DirectIndex::None).unwrap();
    db.add_batch(
        w.entries(n, scoring)
            .into_iter()
            .map(|e| (e, None))
            .collect(),
    )
    .unwrap();
    let queries = w.queries(n, QUERIES, scoring, 0x0e1a_c7ed);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    for (k, q) in queries.iter().enumerate() {
        // Every entry, scored; best first, ties by lower id (the database's order).
        let mut all: Vec<(f64, u32)> = db
            .ids()
            .collect::<Vec<_>>()
            .par_iter()
            .map(|&id| (scoring.score(q, db.entry_bow(id).unwrap()), id))
            .collect();
        all.sort_unstable_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
        let tops: &[usize] = if k % 10 == 0 { &[5, 50] } else { &[5] };
        for &top in tops {
            let want: Vec<(u64, u32)> = all[..top]
                .iter()
                .map(|&(s, id)| (s.to_bits(), id))
                .collect();
            let bits = |r: Vec<QueryResult>| -> Vec<(u64, u32)> {
                r.iter().map(|r| (r.score.to_bits(), r.entry)).collect()
            };
            let one = bits(db.query(q, top, None).unwrap());
            assert_eq!(one, want, "query {k}, top {top}, one thread");
            let split = bits(pool.install(|| db.query_parallel(q, top, None).unwrap()));
            assert_eq!(split, want, "query {k}, top {top}, split over 2 threads");
        }
    }
}
