//! Query speed of the keyframe database: 10,000 entries of ~1000 features each, top 5, one
//! thread, every scoring, on two workloads: vectors from a real vocabulary and real ORB
//! descriptors (`real`), and the synthetic Zipf stress case (`zipf`).
//!
//! Run: `cargo bench --bench query` (criterion; the real workload needs the drive frames,
//! found through `$THERMAL_VPR_DATA` or `../shared/data`). Prints each workload's statistics
//! first. Measured twice: wall time (`query_<workload>_top5`) and the bench thread's CPU
//! time (`query_<workload>_top5_cpu`, `CLOCK_THREAD_CPUTIME_ID`: not inflated by other
//! processes waiting for the same cores).
//!
//! # The real workload
//!
//! - Descriptors: native ORB (ORB-SLAM selection, 1000 features) of the 100 drive frames
//!   after min-max AGC; vocabulary k = 10, L = 5, TF-IDF, L1 trained on them (seed 0). Both
//!   are cached under `target/bench-cache/` (see `common::native_drive`).
//! - Entry i (i = 0 … 9999) is a noisy re-observation of frame f = i mod 100, drawn with its
//!   own seed: each of the frame's descriptors is kept with probability 0.8, a kept one gets
//!   0–3 bits flipped (uniform count, uniform positions); then descriptors of a neighbouring
//!   frame (f − 1 or f + 1 at random, the other one at the ends of the drive), taken in a
//!   random order without repetition and also bit-flipped, fill the list back to the frame's
//!   descriptor count. The vector is the vocabulary's `transform` (TF-IDF, normalised as the
//!   scoring requires). So co-occurrence statistics are those of real images: words of the
//!   same structure appear together, and entries of nearby frames share many words.
//! - Queries: 64 more re-observations drawn the same way from random frames. Each has about
//!   100 near-duplicates among the entries (the other observations of its frame), which is
//!   what a SLAM revisit of a place seen 100 times looks like.
//!
//! # The synthetic Zipf workload (no vocabulary is needed)
//!
//! - Vocabulary: 100,000 words (k = 10, L = 5). Word popularity follows a Zipf–Mandelbrot law
//!   p(r) ∝ 1/(r + 30) over the popularity rank r = 1…100,000, and ranks are mapped to word
//!   ids through a fixed random permutation (popular words are spread over the id range as
//!   the leaves of a tree would be). With 1000 features per image this gives about 850
//!   distinct words per image, and the most popular words are in nearly every image.
//! - Images form a trajectory: each keeps a random half of the previous image's features
//!   (tracked points) and draws the other 500 features afresh from p.
//! - Weights are TF-IDF as DBoW2 computes them: vᵢ = nᵢ · ln(N / Nᵢ), with nᵢ the count of
//!   features on word i in the image, N = 10,000 images and Nᵢ those containing word i; words
//!   of weight 0 (present in every image) are dropped; the vector is then normalised as the
//!   scoring requires (L1 by default).
//! - Queries: 64 revisits: a random database image keeps a random half of its features and
//!   draws 500 new ones (so each query has a true match among the entries).
//!
//! "postings touched" below is Σ over a query's words of their posting-list lengths: what a
//! query that walks every list of its words reads.

mod common;

use std::hint::black_box;
use std::sync::OnceLock;

use criterion::measurement::Measurement;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;
use thermal_vpr::bow::BowVector;
use thermal_vpr::scoring::ScoringType;
use thermal_vpr::{Database, Descriptor, DirectIndex, Vocabulary};

const ENTRIES: usize = 10_000;
const QUERIES: usize = 64;
const TOP: usize = 5;

/// A workload's databases and queries, one pair per scoring (in `ScoringType::ALL` order).
struct Built {
    sets: Vec<(ScoringType, Database, Vec<BowVector>)>,
}

// ---------------------------------------------------------------------------------------
// The real workload.

/// Frames of the drive.
const FRAMES: usize = 100;

/// Flips 0–3 random bits of `d`.
fn flip_bits(d: &Descriptor, rng: &mut StdRng) -> Descriptor {
    let mut out = *d;
    for _ in 0..rng.random_range(0..=3u32) {
        let bit = rng.random_range(0..256usize);
        out.0[bit / 8] ^= 1 << (bit % 8);
    }
    out
}

/// A noisy re-observation of frame `f` (see the module docs).
fn observe(frames: &[Vec<Descriptor>], f: usize, rng: &mut StdRng) -> Vec<Descriptor> {
    let own = &frames[f];
    let neighbour = match f {
        0 => 1,
        _ if f + 1 == frames.len() => f - 1,
        _ if rng.random_bool(0.5) => f - 1,
        _ => f + 1,
    };
    let mut out = Vec::with_capacity(own.len());
    for d in own {
        if rng.random_bool(0.8) {
            out.push(flip_bits(d, rng));
        }
    }
    let mut pool = frames[neighbour].clone();
    let mut k = 0;
    while out.len() < own.len() && k < pool.len() {
        let j = rng.random_range(k..pool.len());
        pool.swap(k, j);
        out.push(flip_bits(&pool[k], rng));
        k += 1;
    }
    out
}

fn real_workload() -> Built {
    let frames = common::native_drive::native_orb1000();
    assert_eq!(frames.len(), FRAMES);
    let mut voc: Vocabulary = common::native_drive::native_k10l5();
    let entries: Vec<Vec<Descriptor>> = (0..ENTRIES)
        .into_par_iter()
        .map(|i| observe(&frames, i % FRAMES, &mut StdRng::seed_from_u64(i as u64)))
        .collect();
    let mut rng = StdRng::seed_from_u64(0x5eed_0000);
    let queries: Vec<Vec<Descriptor>> = (0..QUERIES)
        .map(|_| {
            let f = rng.random_range(0..FRAMES);
            observe(&frames, f, &mut rng)
        })
        .collect();
    let word_count = voc.word_count() as u32;
    let mut sets = Vec::new();
    for scoring in ScoringType::ALL {
        voc.set_scoring(scoring);
        let bows: Vec<BowVector> = entries.par_iter().map(|d| voc.transform(d)).collect();
        let mut db = Database::new(scoring, word_count, DirectIndex::None).unwrap();
        for bow in bows {
            db.add(bow, None).unwrap();
        }
        let qs: Vec<BowVector> = queries.iter().map(|d| voc.transform(d)).collect();
        if scoring == ScoringType::L1 {
            export_workload(&voc, &db, &qs);
        }
        sets.push((scoring, db, qs));
    }
    eprintln!(
        "real: {} frames, {:.0} descriptors per frame on average, vocabulary of {} words",
        frames.len(),
        frames.iter().map(Vec::len).sum::<usize>() as f64 / frames.len() as f64,
        word_count
    );
    Built { sets }
}

/// With `TVPR_BENCH_EXPORT=DIR`, writes the real L1 workload for the Python bench
/// (`python/benches/overhead.py`): the vocabulary (`query-real-l1.tvv`), the database
/// (`query-real-l1.tvdb`) and the queries, as the entries of a second database
/// (`query-real-l1-queries.tvdb`), in the order the bench cycles through them.
fn export_workload(voc: &Vocabulary, db: &Database, queries: &[BowVector]) {
    let Some(dir) = std::env::var_os("TVPR_BENCH_EXPORT") else {
        return;
    };
    let dir = std::path::PathBuf::from(dir);
    std::fs::create_dir_all(&dir).unwrap();
    voc.save(dir.join("query-real-l1.tvv")).unwrap();
    db.save(dir.join("query-real-l1.tvdb"), voc.fingerprint())
        .unwrap();
    let mut q = Database::new(ScoringType::L1, voc.word_count() as u32, DirectIndex::None).unwrap();
    for b in queries {
        q.add(b.clone(), None).unwrap();
    }
    q.save(dir.join("query-real-l1-queries.tvdb"), voc.fingerprint())
        .unwrap();
    eprintln!("real workload exported to {}", dir.display());
}

// ---------------------------------------------------------------------------------------
// The synthetic Zipf workload.

const WORDS: u32 = 100_000;
const FEATURES: usize = 1000;
const MANDELBROT_Q: f64 = 30.0;

/// Samples word ids from the Zipf–Mandelbrot popularity law (inverse CDF, binary search).
struct WordSampler {
    cdf: Vec<f64>,
    word_of_rank: Vec<u32>,
}

impl WordSampler {
    fn new(rng: &mut StdRng) -> Self {
        let mut cdf = Vec::with_capacity(WORDS as usize);
        let mut total = 0.0;
        for r in 1..=WORDS {
            total += 1.0 / (r as f64 + MANDELBROT_Q);
            cdf.push(total);
        }
        for c in &mut cdf {
            *c /= total;
        }
        let mut word_of_rank: Vec<u32> = (0..WORDS).collect();
        for i in (1..word_of_rank.len()).rev() {
            word_of_rank.swap(i, rng.random_range(0..=i));
        }
        Self { cdf, word_of_rank }
    }

    fn sample(&self, rng: &mut StdRng) -> u32 {
        let u: f64 = rng.random();
        let rank = self.cdf.partition_point(|&c| c < u).min(WORDS as usize - 1);
        self.word_of_rank[rank]
    }
}

/// Keeps a random half of `features` and redraws the rest.
fn revisit(features: &[u32], words: &WordSampler, rng: &mut StdRng) -> Vec<u32> {
    let mut out: Vec<u32> = features
        .iter()
        .copied()
        .filter(|_| rng.random_bool(0.5))
        .collect();
    while out.len() < FEATURES {
        out.push(words.sample(rng));
    }
    out
}

/// The images (as word lists) and the queries of the workload.
struct Workload {
    images: Vec<Vec<u32>>,
    queries: Vec<Vec<u32>>,
    idf: Vec<f64>,
}

impl Workload {
    fn new() -> Self {
        let mut rng = StdRng::seed_from_u64(2012);
        let words = WordSampler::new(&mut rng);
        let mut images: Vec<Vec<u32>> = Vec::with_capacity(ENTRIES);
        let mut previous: Vec<u32> = (0..FEATURES).map(|_| words.sample(&mut rng)).collect();
        for _ in 0..ENTRIES {
            previous = revisit(&previous, &words, &mut rng);
            images.push(previous.clone());
        }
        let mut df = vec![0u32; WORDS as usize];
        for image in &images {
            let mut ws = image.clone();
            ws.sort_unstable();
            ws.dedup();
            for w in ws {
                df[w as usize] += 1;
            }
        }
        // Words never seen get the idf of a word seen once (DBoW2's idf comes from training).
        let n = ENTRIES as f64;
        let idf = df.iter().map(|&d| (n / d.max(1) as f64).ln()).collect();
        let queries = (0..QUERIES)
            .map(|_| revisit(&images[rng.random_range(0..ENTRIES)], &words, &mut rng))
            .collect();
        Self {
            images,
            queries,
            idf,
        }
    }

    /// DBoW2's TF-IDF vector of an image: Σ of idf over its features, weight-0 words dropped.
    fn bow(&self, features: &[u32], scoring: ScoringType) -> BowVector {
        let pairs = features
            .iter()
            .map(|&w| (w, self.idf[w as usize]))
            .collect();
        let mut v = BowVector::from_unsorted(pairs);
        v.normalise(scoring.normalisation());
        v
    }

    fn database(&self, scoring: ScoringType) -> (Database, Vec<BowVector>) {
        let mut db = Database::new(scoring, WORDS, DirectIndex::None).unwrap();
        for image in &self.images {
            db.add(self.bow(image, scoring), None).unwrap();
        }
        let queries = self.queries.iter().map(|q| self.bow(q, scoring)).collect();
        (db, queries)
    }
}

fn zipf_workload() -> Built {
    let w = Workload::new();
    Built {
        sets: ScoringType::ALL
            .into_iter()
            .map(|s| {
                let (db, qs) = w.database(s);
                (s, db, qs)
            })
            .collect(),
    }
}

// ---------------------------------------------------------------------------------------
// Statistics and the benches.

fn print_statistics(name: &str, db: &Database, queries: &[BowVector]) {
    let words = db.word_count() as usize;
    let mut df = vec![0usize; words];
    for id in db.ids() {
        for &(word, _) in db.entry_bow(id).unwrap().entries() {
            df[word as usize] += 1;
        }
    }
    let touched: Vec<usize> = queries
        .iter()
        .map(|q| q.entries().iter().map(|&(w, _)| df[w as usize]).sum())
        .collect();
    let mean_touched = touched.iter().sum::<usize>() as f64 / touched.len() as f64;
    let distinct = db.postings() as f64 / db.len() as f64;
    let query_words = queries.iter().map(|q| q.len()).sum::<usize>() as f64 / queries.len() as f64;
    let in_most = df.iter().filter(|&&d| d * 10 >= 7 * db.len()).count();
    let answered = queries
        .iter()
        .filter(|q| db.query(q, 1, None).unwrap().len() == 1)
        .count();
    eprintln!(
        "{name} ({:?}): {} entries, {distinct:.0} distinct words per entry, {query_words:.0} \
         per query, {} postings, largest posting list {}, {in_most} words in >= 70 % of the \
         entries; postings touched per query: mean {mean_touched:.0}, min {}, max {}; \
         {answered}/{} queries answered",
        db.scoring(),
        db.len(),
        db.postings(),
        df.iter().max().unwrap(),
        touched.iter().min().unwrap(),
        touched.iter().max().unwrap(),
        queries.len(),
    );
}

fn real() -> &'static Built {
    static REAL: OnceLock<Built> = OnceLock::new();
    REAL.get_or_init(|| {
        let b = real_workload();
        let (_, db, qs) = &b.sets[0];
        print_statistics("real", db, qs);
        b
    })
}

fn zipf() -> &'static Built {
    static ZIPF: OnceLock<Built> = OnceLock::new();
    ZIPF.get_or_init(|| {
        let b = zipf_workload();
        let (_, db, qs) = &b.sets[0];
        print_statistics("zipf", db, qs);
        b
    })
}

fn bench<M: Measurement>(c: &mut Criterion<M>, suffix: &str) {
    let mut workloads = Vec::new();
    if common::have_data() {
        workloads.push(("real", real()));
    }
    workloads.push(("zipf", zipf()));
    for (name, built) in workloads {
        let mut group = c.benchmark_group(format!("query_{name}_top{TOP}{suffix}"));
        for (scoring, db, queries) in &built.sets {
            let mut k = 0;
            group.bench_function(format!("{scoring:?}/1_thread"), |b| {
                b.iter(|| {
                    k = (k + 1) % queries.len();
                    black_box(db.query(black_box(&queries[k]), TOP, None).unwrap())
                })
            });
            // Wall time only: thread CPU time means nothing for a pool.
            if *scoring == ScoringType::L1 && suffix.is_empty() {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(2)
                    .build()
                    .unwrap();
                group.throughput(Throughput::Elements(queries.len() as u64));
                group.bench_function(format!("{scoring:?}/batch_of_{QUERIES}_2_threads"), |b| {
                    b.iter(|| {
                        pool.install(|| black_box(db.query_batch(queries, TOP, None).unwrap()))
                    })
                });
                group.throughput(Throughput::Elements(1));
            }
        }
        group.finish();
    }
}

fn wall(c: &mut Criterion) {
    bench(c, "");
}

fn cpu(c: &mut Criterion<common::cpu_time::ThreadCpuTime>) {
    bench(c, "_cpu");
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = wall
}
criterion_group! {
    name = benches_cpu;
    config = Criterion::default().sample_size(30).with_measurement(common::cpu_time::ThreadCpuTime);
    targets = cpu
}
criterion_main!(benches, benches_cpu);
