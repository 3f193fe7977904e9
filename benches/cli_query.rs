//! Batch queries through the command line against the library: `tvpr query` on many images
//! (one process: loading the vocabulary and the database, decoding, describing and querying
//! every image on the rayon pool, printing JSON lines) against the library doing the same
//! work in-process (decoding and describing every image with `Pipeline::describe_all`, then
//! `Database::query_batch`), on the same frames. Issue 19's target: the command's throughput
//! ≥ 0.9× the library's.
//!
//! Workload: the 100 real drive frames (`thermal/fieldscale-drive`, min-max AGC, native ORB in
//! ORB-SLAM mode, 1000 features), indexed with the k = 10, L = 5 drive vocabulary
//! (`common::native_drive`), queried three times over (300 queries per iteration), top 5.
//!
//! Run: `cargo bench --bench cli_query` (needs the drive frames, found through
//! `$THERMAL_VPR_DATA` or `../shared/data`). Prints the median ratio of alternating pairs.

mod common;

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use thermal_vpr::pipeline::PipelineSpec;
use thermal_vpr::preprocess::{Role, TranslatorOptions};
use thermal_vpr::progress::NoProgress;

/// Each frame is queried this many times per iteration.
const REPEAT: usize = 3;

fn bench(c: &mut Criterion) {
    if !common::have_data() {
        return;
    }
    let dir = common::native_drive::drive_dir();
    let frames: Vec<PathBuf> = (0..100).map(|i| dir.join(format!("{i:04}.png"))).collect();
    let work = tempfile::tempdir().unwrap();
    let vocab_path = work.path().join("drive.tvv");
    let vocabulary = Arc::new(common::native_drive::native_k10l5());
    vocabulary.save(&vocab_path).unwrap();
    // The database `tvpr index` would build: the default spec recorded in its manifest.
    let spec = PipelineSpec::default();
    let pipeline = spec
        .build(&[], &TranslatorOptions::default())
        .unwrap()
        .with_vocabulary(vocabulary.clone())
        .with_spec(spec.clone());
    let mut db = pipeline.index(&frames[..], &NoProgress).unwrap();
    for (id, f) in (0u32..).zip(&frames) {
        db.set_label(id, f.to_string_lossy()).unwrap();
    }
    let db_path = work.path().join("drive.tvdb");
    db.save(&db_path, vocabulary.fingerprint()).unwrap();
    let queries: Vec<PathBuf> = (0..REPEAT).flat_map(|_| frames.iter().cloned()).collect();

    let library = || {
        let bows = pipeline
            .describe_all(&queries[..], Role::Query, false, |_, _, d| {
                Ok(d.bow.expect("a vocabulary"))
            })
            .unwrap();
        let results = db.query_batch(&bows, 5, None).unwrap();
        assert_eq!(results.len(), queries.len());
    };
    let cli = || {
        let status = Command::new(env!("CARGO_BIN_EXE_tvpr"))
            .args(["query", "--vocab"])
            .arg(&vocab_path)
            .arg("--db")
            .arg(&db_path)
            .args(["--top", "5", "--json"])
            .args(&queries)
            .stdout(Stdio::null())
            .status()
            .unwrap();
        assert!(status.success());
    };

    let mut group = c.benchmark_group("batch_query_300");
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(20));
    group.bench_function("library_describe_all_query_batch", |b| b.iter(library));
    group.bench_function("tvpr_query", |b| b.iter(cli));
    group.finish();

    // The ratio, from alternating pairs: the machine is shared and its speed drifts by tens
    // of percent within a minute, so each pair (the library's batch, then the command's, back
    // to back) gives one ratio, and the median of the pairs' ratios is the figure. The CPU
    // time of each side (this process's for the library, the child's for the command) is
    // less sensitive to the drift than the wall time and is printed beside it.
    let mut walls = Vec::new();
    let mut cpus = Vec::new();
    let (mut lib_wall, mut cmd_wall) = (Vec::new(), Vec::new());
    // One pair in the test suite's smoke run of the bench (no `--bench`).
    let pairs = if std::env::args().any(|a| a == "--bench") {
        PAIRS
    } else {
        1
    };
    for _ in 0..pairs {
        let (t, c) = (Instant::now(), cpu_seconds(libc::RUSAGE_SELF));
        library();
        let (l, lc) = (
            t.elapsed().as_secs_f64(),
            cpu_seconds(libc::RUSAGE_SELF) - c,
        );
        let (t, c) = (Instant::now(), cpu_seconds(libc::RUSAGE_CHILDREN));
        cli();
        let (m, mc) = (
            t.elapsed().as_secs_f64(),
            cpu_seconds(libc::RUSAGE_CHILDREN) - c,
        );
        walls.push(l / m);
        cpus.push(lc / mc);
        lib_wall.push(l);
        cmd_wall.push(m);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (l, m) = (median(&mut lib_wall), median(&mut cmd_wall));
    let (ratio, cpu_ratio) = (median(&mut walls), median(&mut cpus));
    println!(
        "batch of {} queries, {pairs} alternating pairs: library {:.3} s ({:.0} queries/s), \
         tvpr query {:.3} s ({:.0} queries/s) (medians); the command's throughput is \
         {ratio:.3}x the library's (median of the pairs' wall-time ratios; range {:.3} to \
         {:.3}; target >= 0.9); CPU time ratio {cpu_ratio:.3}",
        queries.len(),
        l,
        queries.len() as f64 / l,
        m,
        queries.len() as f64 / m,
        walls[0],
        walls[walls.len() - 1],
    );
}

/// Alternating (library, command) pairs for the printed ratio.
const PAIRS: usize = 15;

/// User + system CPU seconds of `who` (`RUSAGE_SELF` or `RUSAGE_CHILDREN`, the waited-for
/// children).
fn cpu_seconds(who: libc::c_int) -> f64 {
    // SAFETY: getrusage writes a `rusage` into the pointer it is given; zeroed is a valid
    // value of that plain C struct.
    let usage = unsafe {
        let mut usage: libc::rusage = std::mem::zeroed();
        libc::getrusage(who, &mut usage);
        usage
    };
    let seconds = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    seconds(usage.ru_utime) + seconds(usage.ru_stime)
}

criterion_group!(benches, bench);
criterion_main!(benches);
