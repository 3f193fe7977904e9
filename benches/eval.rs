//! The evaluation after loading: 480-odd evening queries against 950-odd morning + afternoon
//! database frames of the demo's synthetic world (640×512; the Valley split of the paper is
//! 466 × 944), one min-max row with the shipped thermal vocabulary (`vocab/thermal-k10L5.tvv`):
//! preprocessing, ORB extraction, BoW transform, indexing, top-10 queries, recall and PR.
//!
//! Run: `cargo bench --bench eval` (criterion, 10 samples of one study each; the world is
//! generated into `.cache/demo` by the first run, as `tvpr demo` does, and reused). Under
//! `cargo test` (one unmeasured run, to check the bench works) it uses the reduced demo world.
//! The measured time of a sample is the study's own clock minus its frame loading
//! (`total_s − load_frames_s`), through `iter_custom`; the stage breakdown of the last run
//! is printed after the bench.

use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use thermal_vpr::dataset::Dataset;
use thermal_vpr::eval::demo::{cached_world, EVAL_PREFIX};
use thermal_vpr::eval::{Study, StudyResult, VocabularySource};
use thermal_vpr::synth::{TimeOfDay, WorldParams};
use thermal_vpr::vocabulary::Vocabulary;
use thermal_vpr::NoProgress;

fn study(data: &Dataset, vocabulary: &Arc<Vocabulary>, threads: usize) -> Study {
    Study::builder()
        .dataset(data)
        .query(format!("{EVAL_PREFIX}_evening"))
        .database([
            format!("{EVAL_PREFIX}_morning"),
            format!("{EVAL_PREFIX}_afternoon"),
        ])
        .preprocessors(["minmax"])
        .vocabulary(VocabularySource::Given(vocabulary.clone()))
        .threads(threads)
        .build()
        .expect("study")
}

fn post_load(r: &StudyResult) -> Duration {
    Duration::from_secs_f64(r.timings.total_s - r.timings.load_frames_s)
}

/// Whether criterion is measuring: `cargo bench` passes `--bench` to the bench binary, while
/// `cargo test` (which runs every bench once, as a check that it works) does not.
fn measuring() -> bool {
    std::env::args().any(|a| a == "--bench")
}

fn bench(c: &mut Criterion) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut world = WorldParams::demo(1);
    if !measuring() {
        // Test mode runs the same code on the reduced demo world of `tests/demo.rs` (300 m at
        // 320×256): generating the full one takes 140 s of every test run on two cores, and
        // no figure is taken from this run (the measured figures are `cargo bench`'s).
        world.length_m = 300.0;
        world.camera = world.camera.scaled(320, 256);
    }
    let (dir, cached) = cached_world(
        &root.join(".cache/demo"),
        &world,
        &TimeOfDay::standard(),
        EVAL_PREFIX,
        &thermal_vpr::NoProgress,
    )
    .expect("demo world");
    let data = Dataset::open(&dir).expect("dataset");
    let vocabulary =
        Arc::new(Vocabulary::load_any(root.join("vocab/thermal-k10L5.tvv")).expect("vocabulary"));
    let threads = 2;
    let s = study(&data, &vocabulary, threads);
    eprintln!(
        "world {} ({}); {} queries × {} database frames, {threads} threads",
        dir.display(),
        if cached { "cached" } else { "generated" },
        s.num_queries(),
        s.num_database()
    );
    let mut last = None;
    let mut group = c.benchmark_group("eval");
    group.sample_size(10);
    group.warm_up_time(Duration::from_millis(1));
    group.measurement_time(Duration::from_secs(1));
    group.bench_function("minmax_post_load_2_threads", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                let r = s.run(&NoProgress).expect("study run");
                total += post_load(&r);
                last = Some(r);
            }
            total
        })
    });
    group.finish();
    if let Some(r) = last {
        let t = &r.rows[0].timings;
        eprintln!(
            "last run: load {:.2} s; features (preprocess + ORB + transform, wall) {:.2} s \
             (ORB {:.2} s thread time); index {:.3} s; query + metrics {:.3} s; post-load {:.2} s; \
             top-1/5/10 {:?}",
            r.timings.load_frames_s,
            t.features_s,
            t.extract_thread_s,
            t.index_s,
            t.query_s,
            post_load(&r).as_secs_f64(),
            r.rows[0].radii[0].recall.recall
        );
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
