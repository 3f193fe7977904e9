//! An ORBvoc-size vocabulary (issue 18, item 4): k = 10, L = 6 (up to 10⁶ words) trained on
//! 10⁷ descriptors bootstrapped from the real drive frames (`common::bootstrap`: one source
//! frame per image of 1000 descriptors, each bit flipped with probability 1/32), default
//! parameters otherwise (TF-IDF, L1, seed 0, at most 25 Lloyd updates per node), on a
//! 2-thread pool.
//!
//! Run: `cargo bench --bench train_scale` (needs the drive frames, through
//! `$THERMAL_VPR_DATA` or `../shared/data`). Environment:
//! - `TVPR_TRAIN_SCALE_N`: descriptors of the one-shot run (default 10⁷);
//! - `TVPR_TRAIN_SCALE_CRITERION_N`: descriptors of the criterion groups (default 10⁶; 0
//!   skips them);
//! - `TVPR_TRAIN_SCALE_THREADS`: threads of the pool (default 2);
//! - `TVPR_DBOW2_TRAIN`: path of the DBoW2 driver built by `scripts/build-dbow2`
//!   (`benches/dbow2/train_dbow2.cpp`); without it DBoW2 is skipped. `TVPR_DBOW2_N`: the
//!   size of its subset (the first descriptors of the bootstrapped set), on which ours is
//!   trained too for the side-by-side figure. Default 250,000: upstream DBoW2 (3924753)
//!   crashes (SIGSEGV in `FORB::distance` under `HKmeansStep` at depth 5, after 28 s and
//!   63 s) on the first 10⁶ and 5·10⁵ of these descriptors; it has no empty-cluster
//!   handling (DBoW2 PR #14).
//!
//! Printed once per bench run (a 10⁷ training takes minutes; criterion's ten samples would
//! not fit): wall time, the CPU time of the pool's threads (each worker's
//! `CLOCK_THREAD_CPUTIME_ID`, summed) and of the process (`CLOCK_PROCESS_CPUTIME_ID`), and
//! memory: the resident size with the input alone (VmRSS after generating it), the peak during
//! training (VmHWM, reset through `/proc/self/clear_refs` just before training), their
//! difference (what training needs over its input), and the whole process's peak. Then the
//! vocabulary's node and word counts and its fingerprint (XXH3 of its canonical content: two
//! builds that print the same fingerprint made the same tree, words and weights).
//!
//! Criterion then measures the same training on `TVPR_TRAIN_SCALE_CRITERION_N` descriptors:
//! `train_scale_k10L6/<n>/<threads>_threads` (wall) and `train_scale_k10L6_cpu/…` (process
//! CPU time).

mod common;

use std::hint::black_box;
use std::io::Write;
use std::time::Instant;

use common::cpu_time::{now_ns, process_ns, ProcessCpuTime};
use criterion::measurement::Measurement;
use criterion::Criterion;
use thermal_vpr::progress::NoProgress;
use thermal_vpr::vocabulary::{TrainParams, Vocabulary};
use thermal_vpr::Descriptor;

/// Seed of the bootstrapped descriptors.
const BOOTSTRAP_SEED: u64 = 18;

fn env_usize(name: &str, default: usize) -> usize {
    match std::env::var(name) {
        Ok(v) => v
            .trim()
            .parse()
            .unwrap_or_else(|_| panic!("{name}: not a number: {v}")),
        Err(_) => default,
    }
}

fn params() -> TrainParams {
    TrainParams {
        k: 10,
        depth: 6,
        ..TrainParams::default()
    }
}

/// A `/proc/self/status` field in bytes (`VmRSS`, `VmHWM`), where /proc tells it.
fn status_bytes(field: &str) -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with(field))?;
    Some(line.split_whitespace().nth(1)?.parse::<u64>().ok()? * 1024)
}

/// Resets VmHWM to the current VmRSS (Linux ≥ 4.0); false where that is not possible.
fn reset_peak() -> bool {
    std::fs::write("/proc/self/clear_refs", "5").is_ok()
}

fn gb(b: Option<u64>) -> String {
    b.map_or("?".into(), |b| format!("{:.3} GB", b as f64 / 1e9))
}

/// Sum of the CPU time of the pool's threads, in nanoseconds.
fn pool_cpu_ns(pool: &rayon::ThreadPool) -> u64 {
    pool.broadcast(|_| now_ns()).into_iter().sum()
}

fn one_shot(images: &[Vec<Descriptor>], pool: &rayon::ThreadPool) {
    let n: usize = images.iter().map(Vec::len).sum();
    let threads = pool.current_num_threads();
    let hwm_before = status_bytes("VmHWM:");
    let input_rss = status_bytes("VmRSS:");
    let reset = reset_peak();
    let (t, p, w) = (Instant::now(), process_ns(), pool_cpu_ns(pool));
    let voc = pool.install(|| Vocabulary::train(images, &params(), &NoProgress).unwrap());
    let wall = t.elapsed().as_secs_f64();
    let workers = (pool_cpu_ns(pool) - w) as f64 * 1e-9;
    let process = (process_ns() - p) as f64 * 1e-9;
    let hwm_train = status_bytes("VmHWM:");
    let peak = match (hwm_before, hwm_train) {
        (Some(a), Some(b)) => Some(a.max(b)),
        _ => None,
    };
    let over = match (hwm_train, input_rss) {
        (Some(h), Some(i)) if reset => Some(h.saturating_sub(i)),
        _ => None,
    };
    eprintln!(
        "train_scale k10L6 {n} descriptors ({} images), {threads} threads: {wall:.2} s wall, \
         {workers:.2} s CPU of the pool's threads, {process:.2} s process CPU; memory: input \
         resident {}, peak during training {}{}, increase over the input {}, whole process \
         peak {}; {} nodes, {} words, fingerprint {:016x}",
        images.len(),
        gb(input_rss),
        gb(hwm_train),
        if reset {
            ""
        } else {
            " (VmHWM not reset: process peak)"
        },
        gb(over),
        gb(peak),
        voc.node_count(),
        voc.word_count(),
        voc.fingerprint(),
    );
}

/// Runs the DBoW2 driver on the first `n` descriptors of `images`, if one is named.
fn dbow2(images: &[Vec<Descriptor>], n: usize) {
    let Some(bin) = std::env::var_os("TVPR_DBOW2_TRAIN") else {
        eprintln!(
            "train_scale DBoW2: skipped (set TVPR_DBOW2_TRAIN to the driver built by \
             scripts/build-dbow2)"
        );
        return;
    };
    // The subset keeps whole images (the driver groups descriptors into images too).
    let mut subset: Vec<&[Descriptor]> = Vec::new();
    let mut left = n;
    for im in images {
        if left == 0 {
            break;
        }
        let take = left.min(im.len());
        subset.push(&im[..take]);
        left -= take;
    }
    let path = common::cache_dir().join(format!("dbow2-train-{n}.bin"));
    {
        // Format: u32 images, then per image u32 count and count × 32 bytes.
        let mut f = std::io::BufWriter::new(std::fs::File::create(&path).unwrap());
        f.write_all(&(subset.len() as u32).to_le_bytes()).unwrap();
        for im in &subset {
            f.write_all(&(im.len() as u32).to_le_bytes()).unwrap();
            for d in im.iter() {
                f.write_all(&d.0).unwrap();
            }
        }
        f.flush().unwrap();
    }
    let t = Instant::now();
    let out = std::process::Command::new(&bin)
        .arg(&path)
        .output()
        .unwrap_or_else(|e| panic!("{}: {e}", std::path::Path::new(&bin).display()));
    let wall = t.elapsed().as_secs_f64();
    std::fs::remove_file(&path).ok();
    eprintln!(
        "train_scale DBoW2 k10L6 {} descriptors ({} images): driver exit {}, {wall:.2} s wall \
         (the driver's own figures: {})",
        n - left,
        subset.len(),
        out.status,
        String::from_utf8_lossy(&out.stdout).trim()
    );
    if !out.status.success() {
        eprintln!("{}", String::from_utf8_lossy(&out.stderr));
    }
    // Ours on the same subset (the same images, cut the same way).
    let subset: Vec<Vec<Descriptor>> = subset.iter().map(|im| im.to_vec()).collect();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let (t, c) = (Instant::now(), process_ns());
    let voc = pool.install(|| Vocabulary::train(&subset, &params(), &NoProgress).unwrap());
    eprintln!(
        "train_scale thermal-vpr k10L6 on the same {} descriptors, 1 thread: {:.2} s wall, \
         {:.2} s process CPU, {} words",
        n - left,
        t.elapsed().as_secs_f64(),
        (process_ns() - c) as f64 * 1e-9,
        voc.word_count()
    );
}

fn bench<M: Measurement>(
    c: &mut Criterion<M>,
    suffix: &str,
    images: &[Vec<Descriptor>],
    pool: &rayon::ThreadPool,
) {
    let n: usize = images.iter().map(Vec::len).sum();
    let threads = pool.current_num_threads();
    let mut g = c.benchmark_group(format!("train_scale_k10L6{suffix}"));
    g.sample_size(10);
    g.bench_function(format!("{n}/{threads}_threads"), |b| {
        b.iter(|| {
            pool.install(|| black_box(Vocabulary::train(images, &params(), &NoProgress).unwrap()))
        })
    });
    g.finish();
}

fn main() {
    if !common::have_data() {
        return;
    }
    // Under `cargo test --benches` (no `--bench` argument) each bench runs once: a small size
    // only, unless the sizes are given.
    let measuring = std::env::args().any(|a| a == "--bench");
    let small = !measuring && std::env::var_os("TVPR_TRAIN_SCALE_N").is_none();
    let n = if small {
        20_000
    } else {
        env_usize("TVPR_TRAIN_SCALE_N", 10_000_000)
    };
    let criterion_n = if small {
        0
    } else {
        env_usize("TVPR_TRAIN_SCALE_CRITERION_N", 1_000_000)
    };
    let threads = env_usize("TVPR_TRAIN_SCALE_THREADS", 2);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    let t = Instant::now();
    let images = common::bootstrap::bootstrap(n, BOOTSTRAP_SEED);
    eprintln!(
        "train_scale: bootstrapped {n} descriptors in {:.1} s",
        t.elapsed().as_secs_f64()
    );
    one_shot(&images, &pool);
    if !small {
        dbow2(&images, env_usize("TVPR_DBOW2_N", 250_000).min(n));
    }
    drop(images);
    if criterion_n > 0 {
        let images = common::bootstrap::bootstrap(criterion_n, BOOTSTRAP_SEED);
        let mut wall = Criterion::default().configure_from_args();
        let mut cpu = Criterion::default()
            .with_measurement(ProcessCpuTime)
            .configure_from_args();
        bench(&mut wall, "", &images, &pool);
        bench(&mut cpu, "_cpu", &images, &pool);
        wall.final_summary();
        cpu.final_summary();
    }
}
