//! How the database's costs grow with its size (issue 18): 10⁴, 10⁵ and 10⁶ entries of real
//! word statistics (`common::scale`: the drive frames' document frequencies, entry sizes and
//! counts, resampled; L1 TF-IDF over the k = 10, L = 5 vocabulary of the drive frames).
//!
//! Run: `cargo bench --bench scale` (needs the drive frames, through `$THERMAL_VPR_DATA` or
//! `../shared/data`; about 20 GB of memory and 10 GB of disk at 10⁶). `TVPR_SCALE_SIZES`
//! overrides the sizes (comma-separated, e.g. `10000,100000`).
//!
//! For each size it first prints, measured once (one-shot: a 10⁶ build takes a minute, and
//! criterion's ten samples of it would not fit in memory):
//! - `build`: `Database::add_batch` of the entries, in chunks of 10⁵ (wall and thread CPU
//!   time; added one by one with `add`, the 10⁶ entries need more memory than the machine
//!   has: the lists' doubling leaves spare capacity and freed buffers behind);
//! - memory (`Database::memory_usage`) right after the build and after a save and reload
//!   (whose lists are allocated to their exact sizes), per entry: the inverted index, and the
//!   entries' f64 vectors apart (the forward store the exact re-scoring reads);
//! - `save`: the file size and time (`Database::save`, synced);
//! - `load`: `Database::load` (read, checksum, parse and rebuild the posting lists; files up
//!   to 4 GB, since the file and the database must fit in memory together) and
//!   `Database::load_mapped` (the same from a memory map), wall.
//!
//! Then criterion measures the top-5 query over 64 revisit queries:
//! `scale_query_top5/<n>/1_thread` (wall), `…/2_threads_split` (one query split across a
//! 2-thread pool, `Database::query_parallel`; wall), and `scale_query_top5_cpu/<n>/1_thread`
//! (the thread's CPU time).

mod common;

use std::hint::black_box;
use std::time::Instant;

use common::cpu_time::now_ns;
use common::scale::ScaleWorkload;
use criterion::measurement::Measurement;
use criterion::Criterion;
use thermal_vpr::bow::BowVector;
use thermal_vpr::scoring::ScoringType;
use thermal_vpr::{Database, DirectIndex};

const QUERIES: usize = 64;
const TOP: usize = 5;
const SCORING: ScoringType = ScoringType::L1;
/// Largest file `Database::load` (which reads it whole) is measured on.
const READ_LOAD_MAX_BYTES: usize = 4_000_000_000;
/// Entries generated and added at a time.
const CHUNK: usize = 100_000;

struct Sized {
    n: usize,
    db: Database,
    queries: Vec<BowVector>,
}

fn sizes() -> Vec<usize> {
    std::env::var("TVPR_SCALE_SIZES")
        .unwrap_or_else(|_| "10000,100000,1000000".into())
        .split(',')
        .map(|s| {
            s.trim()
                .parse()
                .expect("TVPR_SCALE_SIZES: comma-separated sizes")
        })
        .collect()
}

/// The process's resident memory (VmRSS), in GB, where /proc tells it.
fn rss_gb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmRSS:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<f64>().ok())
        })
        .map_or(f64::NAN, |kb| kb * 1024.0 / 1e9)
}

fn kib(bytes: usize, n: usize) -> String {
    format!("{:.2} KiB", bytes as f64 / n as f64 / 1024.0)
}

/// Builds, measures, saves and reloads the database of `n` entries.
fn build(w: &ScaleWorkload, n: usize) -> Sized {
    // Generated and added in chunks, so that the generated vectors never sit beside the
    // whole database; only the `add_batch` calls are timed.
    let queries = w.queries(n, QUERIES, SCORING, 0x9e37_79b9);
    let mut db = Database::new(SCORING, w.word_count, DirectIndex::None).unwrap();
    let (mut generate, mut wall, mut cpu, mut words) = (0.0, 0.0, 0.0, 0);
    for start in (0..n).step_by(CHUNK) {
        let t = Instant::now();
        let entries = w.entries_range(start..n.min(start + CHUNK), n, SCORING);
        generate += t.elapsed().as_secs_f64();
        words += entries.iter().map(BowVector::len).sum::<usize>();
        let (t, c) = (Instant::now(), now_ns());
        db.add_batch(entries.into_iter().map(|e| (e, None)).collect())
            .unwrap();
        wall += t.elapsed().as_secs_f64();
        cpu += (now_ns() - c) as f64 * 1e-9;
    }
    eprintln!(
        "scale {n}: generated {n} entries in {generate:.1} s, {:.0} distinct words per entry",
        words as f64 / n as f64
    );
    let built = db.memory_usage();
    eprintln!(
        "scale {n}: build {wall:.2} s wall, {cpu:.2} s thread CPU ({:.2} µs per entry); memory \
         after the build: inverted index {} per entry, entry vectors {} per entry (process \
         resident: {:.1} GB)",
        cpu * 1e6 / n as f64,
        kib(built.inverted_index, n),
        kib(built.entries, n),
        rss_gb(),
    );
    print_statistics(n, &db, &queries, w);
    eprintln!(
        "scale {n}: resident after the statistics: {:.1} GB",
        rss_gb()
    );

    let path = common::cache_dir().join(format!("scale-{n}.tvdb"));
    let t = Instant::now();
    db.save(&path, 0).unwrap();
    let save = t.elapsed().as_secs_f64();
    eprintln!("scale {n}: resident after the save: {:.1} GB", rss_gb());
    let size = std::fs::metadata(&path).unwrap().len() as usize;
    drop(db);
    // The entry vectors were allocated on rayon's threads (the generation), in glibc's
    // per-thread arenas, which keep freed memory for their own threads: hand it back to the
    // system, or the reload on this thread would need the 10⁶ database's memory twice.
    #[cfg(target_env = "gnu")]
    // SAFETY: malloc_trim only releases free memory; no allocation is in use by it.
    unsafe {
        libc::malloc_trim(0);
    }
    eprintln!(
        "scale {n}: resident after dropping the database: {:.1} GB",
        rss_gb()
    );
    // `load` holds the file and the database together: skipped where both would not fit.
    let read = if size < READ_LOAD_MAX_BYTES {
        let t = Instant::now();
        let db = Database::load(&path, Some(0)).unwrap();
        let load = t.elapsed().as_secs_f64();
        drop(db);
        format!("{load:.2} s")
    } else {
        format!(
            "not measured (the {:.1} GB file beside the database would not fit in memory)",
            size as f64 / 1e9
        )
    };
    let t = Instant::now();
    // SAFETY: the bench's own file in target/bench-cache, not changed while it loads.
    let db = unsafe { Database::load_mapped(&path, Some(0)) }.unwrap();
    let mapped = t.elapsed().as_secs_f64();
    let loaded = db.memory_usage();
    eprintln!(
        "scale {n}: file {:.1} MB ({} per entry), saved in {save:.2} s; load (read): {read}; \
         load (memory-mapped, parsed and rebuilt): {mapped:.2} s; memory after the load: \
         inverted index {} per entry, entry vectors {} per entry ({:.1} MB in all; process \
         resident: {:.1} GB)",
        size as f64 / 1e6,
        kib(size, n),
        kib(loaded.inverted_index, n),
        kib(loaded.entries, n),
        loaded.total() as f64 / 1e6,
        rss_gb(),
    );
    std::fs::remove_file(&path).unwrap();
    Sized { n, db, queries }
}

/// The workload's statistics: postings a query touches, and how the resampled document
/// frequencies compare with the real ones.
fn print_statistics(n: usize, db: &Database, queries: &[BowVector], w: &ScaleWorkload) {
    let mut df = vec![0usize; db.word_count() as usize];
    for id in db.ids() {
        for &(word, _) in db.entry_bow(id).unwrap().entries() {
            df[word as usize] += 1;
        }
    }
    let touched: f64 = queries
        .iter()
        .map(|q| {
            q.entries()
                .iter()
                .map(|&(w, _)| df[w as usize])
                .sum::<usize>() as f64
        })
        .sum::<f64>()
        / queries.len() as f64;
    let mut real: Vec<(u32, usize)> = (0..w.word_count)
        .map(|x| (w.df[x as usize], x as usize))
        .collect();
    real.sort_unstable_by(|a, b| b.cmp(a));
    let top: Vec<String> = real[..5]
        .iter()
        .map(|&(d, x)| {
            format!(
                "{:.2}/{:.2}",
                d as f64 / w.frames as f64,
                df[x] as f64 / n as f64
            )
        })
        .collect();
    eprintln!(
        "scale {n}: {} postings, {} words in use of {} seen in the real frames; postings \
         touched per query {touched:.0} ({:.1} % of all); the 5 commonest real words' \
         document frequency, real/resampled: {}",
        db.postings(),
        df.iter().filter(|&&d| d > 0).count(),
        w.words_seen,
        100.0 * touched / db.postings() as f64,
        top.join(", "),
    );
}

fn bench<M: Measurement>(c: &mut Criterion<M>, s: &Sized, pool: Option<&rayon::ThreadPool>) {
    let suffix = if pool.is_some() { "" } else { "_cpu" };
    let mut group = c.benchmark_group(format!("scale_query_top{TOP}{suffix}"));
    let mut k = 0;
    group.bench_function(format!("{}/1_thread", s.n), |b| {
        b.iter(|| {
            k = (k + 1) % s.queries.len();
            black_box(s.db.query(black_box(&s.queries[k]), TOP, None).unwrap())
        })
    });
    // Wall time only: a thread's CPU time means nothing for a query split across two.
    if let Some(pool) = pool {
        group.bench_function(format!("{}/2_threads_split", s.n), |b| {
            b.iter(|| {
                k = (k + 1) % s.queries.len();
                pool.install(|| {
                    black_box(
                        s.db.query_parallel(black_box(&s.queries[k]), TOP, None)
                            .unwrap(),
                    )
                })
            })
        });
    }
    group.finish();
}

fn main() {
    if !common::have_data() {
        return;
    }
    // Under `cargo test --benches` (no `--bench` argument) each bench runs once: the smallest
    // size only, unless the sizes are given.
    let measuring = std::env::args().any(|a| a == "--bench");
    let sizes = match (measuring, std::env::var_os("TVPR_SCALE_SIZES")) {
        (false, None) => vec![10_000],
        _ => sizes(),
    };
    let mut wall = Criterion::default().sample_size(20).configure_from_args();
    let mut cpu = Criterion::default()
        .sample_size(20)
        .with_measurement(common::cpu_time::ThreadCpuTime)
        .configure_from_args();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let w = ScaleWorkload::from_drive();
    eprintln!(
        "scale: {} real frames, {:.0} distinct words per frame, {} of {} words seen",
        w.frames,
        w.mean_frame_words(),
        w.words_seen,
        w.word_count
    );
    // One size at a time: the 10⁶ database takes ~20 GB, so the smaller ones are dropped
    // before it is built.
    for n in sizes {
        let s = build(&w, n);
        bench(&mut wall, &s, Some(&pool));
        bench(&mut cpu, &s, None);
    }
    wall.final_summary();
    cpu.final_summary();
}
